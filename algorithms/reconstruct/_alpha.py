"""numba kernels of the alpha shapes: the sheet partner of every boundary edge (found by rotating around the
edge through the kept tetrahedra) and the union-find that groups the corners of the boundary triangles into
one vertex per local sheet.
"""
from __future__ import annotations

import numpy as np
from numba import njit

# outward faces of a positively oriented tetrahedron (0, 1, 2, 3): the face opposite vertex j, ordered so
# that its right-hand normal points away from vertex j ((x, y, z, j) is an odd permutation of (0, 1, 2, 3))
FACES_OUT = np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]], np.int64)


@njit(cache=True)
def _local(simplex, v):
    for i in range(4):
        if simplex[i] == v:
            return i
    return -1


@njit(cache=True)
def edge_partners(simplices, neighbors, kept, face_id, face_tet, face_j, faces_out):
    """For every boundary face f (tet ``face_tet[f]``, opposite local vertex ``face_j[f]``) and each of its
    three edges (edge c joins corners c and c + 1 of the outward face), the boundary face on the same
    local sheet: the first face reached by rotating around the edge through kept tetrahedra whose other
    side is not kept. Returns (F, 3) int64 (-1 never happens for a consistent tetrahedralization)."""
    nf = face_tet.shape[0]
    out = np.full((nf, 3), -1, np.int64)
    for f in range(nf):
        t0 = face_tet[f]
        j0 = face_j[f]
        s0 = simplices[t0]
        for c in range(3):
            la = faces_out[j0, c]
            lb = faces_out[j0, (c + 1) % 3]
            lx = faces_out[j0, (c + 2) % 3]
            a = s0[la]
            b = s0[lb]
            x = s0[lx]
            t = t0
            for _ in range(100000):
                s = simplices[t]
                ix = _local(s, x)
                t2 = neighbors[t, ix]
                if t2 < 0 or not kept[t2]:
                    out[f, c] = face_id[t, ix]
                    break
                # the vertex of t that is not a, b, x becomes the new x after crossing into t2
                y = -1
                for i in range(4):
                    v = s[i]
                    if v != a and v != b and v != x:
                        y = v
                x = y
                t = t2
    return out


@njit(cache=True)
def _find(parent, i):
    root = i
    while parent[root] != root:
        root = parent[root]
    while parent[i] != root:
        nxt = parent[i]
        parent[i] = root
        i = nxt
    return root


@njit(cache=True)
def sheet_corners(faces, partners):
    """Union-find over the corners (3 f + c) of the boundary triangles ``faces`` (F, 3) (global vertex ids):
    the corners of a vertex in two faces that are sheet partners across an edge through that vertex are one
    corner class. Returns the class root of every corner, (3F,) int64."""
    nf = faces.shape[0]
    parent = np.arange(3 * nf)
    for f in range(nf):
        for c in range(3):
            g = partners[f, c]
            if g < 0:
                continue
            a = faces[f, c]
            b = faces[f, (c + 1) % 3]
            for e in range(3):
                v = faces[g, e]
                if v == a or v == b:
                    cf = c if v == a else (c + 1) % 3
                    ra = _find(parent, 3 * f + cf)
                    rb = _find(parent, 3 * g + e)
                    if ra != rb:
                        parent[ra] = rb
    for i in range(3 * nf):
        parent[i] = _find(parent, i)
    return parent


@njit(cache=True)
def tet_circumradii(points, simplices):
    """Circumradius of each tetrahedron (inf when degenerate), (M,) float64."""
    m = simplices.shape[0]
    out = np.empty(m)
    for t in range(m):
        a = points[simplices[t, 0]]
        ux = points[simplices[t, 1], 0] - a[0]
        uy = points[simplices[t, 1], 1] - a[1]
        uz = points[simplices[t, 1], 2] - a[2]
        vx = points[simplices[t, 2], 0] - a[0]
        vy = points[simplices[t, 2], 1] - a[1]
        vz = points[simplices[t, 2], 2] - a[2]
        wx = points[simplices[t, 3], 0] - a[0]
        wy = points[simplices[t, 3], 1] - a[1]
        wz = points[simplices[t, 3], 2] - a[2]
        # v x w, w x u, u x v
        ax, ay, az = vy * wz - vz * wy, vz * wx - vx * wz, vx * wy - vy * wx
        bx, by, bz = wy * uz - wz * uy, wz * ux - wx * uz, wx * uy - wy * ux
        cx, cy, cz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
        d = 2.0 * (ux * ax + uy * ay + uz * az)
        uu = ux * ux + uy * uy + uz * uz
        vv = vx * vx + vy * vy + vz * vz
        ww = wx * wx + wy * wy + wz * wz
        nx = uu * ax + vv * bx + ww * cx
        ny = uu * ay + vv * by + ww * cy
        nz = uu * az + vv * bz + ww * cz
        if d == 0.0:
            out[t] = np.inf
        else:
            r = np.sqrt(nx * nx + ny * ny + nz * nz) / abs(d)
            out[t] = r if np.isfinite(r) else np.inf
    return out

"""numba kernels of the alpha shapes: circumradii of tetrahedra and faces, the sheet partner of every edge of a
wall side (found by rotating around the edge through empty space), the flood that keeps one side of two-sided
walls, and the union-find that groups triangle corners into one vertex per local sheet.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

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


@njit(cache=True, parallel=True)
def tet_circumradii(points, simplices):
    """Circumradius (inf when degenerate) and shape quality (volume over that of the regular tetrahedron
    with the same circumradius, in [0, 1]; 0 for a flat sliver) of each tetrahedron, both (M,) float64."""
    m = simplices.shape[0]
    out = np.empty(m)
    qual = np.zeros(m)
    for t in prange(m):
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
            if np.isfinite(r) and r > 0.0:
                qual[t] = (abs(d) / 12.0) / (0.5132002392796674 * r * r * r)
    return out, qual


@njit(cache=True)
def face_radii(points, simplices, neighbors):
    """For every face (t, j) (opposite local vertex j of tetrahedron t): the radius of its smallest
    circumsphere (the triangle's circumradius, symmetric across shared faces) and whether the apex of t
    (vertex j) lies strictly inside that sphere (the face is attached when either side's apex does).
    Both (M, 4)."""
    m = simplices.shape[0]
    rho = np.empty((m, 4))
    inside = np.zeros((m, 4), np.bool_)
    for t in range(m):
        for j in range(4):
            t2 = neighbors[t, j]
            if t2 >= 0 and t2 < t:
                continue
            i0, i1, i2 = (j + 1) % 4, (j + 2) % 4, (j + 3) % 4
            a = points[simplices[t, i0]]
            ux = points[simplices[t, i1], 0] - a[0]
            uy = points[simplices[t, i1], 1] - a[1]
            uz = points[simplices[t, i1], 2] - a[2]
            vx = points[simplices[t, i2], 0] - a[0]
            vy = points[simplices[t, i2], 1] - a[1]
            vz = points[simplices[t, i2], 2] - a[2]
            wx, wy, wz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
            ww = wx * wx + wy * wy + wz * wz
            uu = ux * ux + uy * uy + uz * uz
            vv = vx * vx + vy * vy + vz * vz
            # circumcentre offset (|u|^2 (v x w) + |v|^2 (w x u)) / (2 |w|^2)
            ox = uu * (vy * wz - vz * wy) + vv * (wy * uz - wz * uy)
            oy = uu * (vz * wx - vx * wz) + vv * (wz * ux - wx * uz)
            oz = uu * (vx * wy - vy * wx) + vv * (wx * uy - wy * ux)
            k2 = -1
            if t2 >= 0:
                for k in range(4):
                    if neighbors[t2, k] == t:
                        k2 = k
            if ww == 0.0:
                r2 = np.inf
            else:
                ox /= 2.0 * ww
                oy /= 2.0 * ww
                oz /= 2.0 * ww
                r2 = ox * ox + oy * oy + oz * oz
                cx, cy, cz = a[0] + ox, a[1] + oy, a[2] + oz
                q = points[simplices[t, j]]
                if (q[0] - cx) ** 2 + (q[1] - cy) ** 2 + (q[2] - cz) ** 2 < r2:
                    inside[t, j] = True
                if k2 >= 0:
                    q = points[simplices[t2, k2]]
                    if (q[0] - cx) ** 2 + (q[1] - cy) ** 2 + (q[2] - cz) ** 2 < r2:
                        inside[t2, k2] = True
            r = np.sqrt(r2) if np.isfinite(r2) else np.inf
            rho[t, j] = r
            if k2 >= 0:
                rho[t2, k2] = r
    return rho, inside


@njit(cache=True)
def _other(s, a, b, x):
    for i in range(4):
        v = s[i]
        if v != a and v != b and v != x:
            return v
    return -1


@njit(cache=True)
def _hull_end(simplices, neighbors, t, a, b, x):
    """Rotate around edge ab from tetrahedron t, entered through its face {a, b, x}, through every
    tetrahedron until the exit face is on the hull: (tetrahedron, local index of that hull face)."""
    for _ in range(100000):
        s = simplices[t]
        ix = _local(s, x)
        t2 = neighbors[t, ix]
        if t2 < 0:
            return t, ix
        x = _other(s, a, b, x)
        t = t2
    return -1, -1


@njit(cache=True, parallel=True)
def side_partners(simplices, neighbors, wall, side_in, side_out, side_tet, side_j, side_outer, faces_out):
    """The sheet partner of every side of a wall (a face of the alpha complex seen from one of its empty
    sides: an empty tetrahedron, or the outside of the hull) across each of its three edges: the next wall
    side reached by rotating around the edge through the empty space it faces. Edge c of side k joins
    corners c and c + 1 of its face (:func:`side_faces` order). Returns (S, 3) int64."""
    ns = side_tet.shape[0]
    out = np.full((ns, 3), -1, np.int64)
    for k in prange(ns):
        t0 = side_tet[k]
        j0 = side_j[k]
        s0 = simplices[t0]
        for c in range(3):
            if side_outer[k]:
                la, lb, lx = faces_out[j0, c], faces_out[j0, (c + 1) % 3], faces_out[j0, (c + 2) % 3]
            else:   # reversed outward face: (f0, f2, f1)
                r0, r1, r2 = faces_out[j0, 0], faces_out[j0, 2], faces_out[j0, 1]
                rr = (r0, r1, r2)
                la, lb, lx = rr[c], rr[(c + 1) % 3], rr[(c + 2) % 3]
            a, b, x = s0[la], s0[lb], s0[lx]
            t = t0
            if side_outer[k]:
                te, ie = _hull_end(simplices, neighbors, t0, a, b, x)
                if wall[te, ie]:
                    out[k, c] = side_out[te, ie]
                    continue
                t = te
                x = _other(simplices[te], a, b, simplices[te, ie])
            for _ in range(100000):
                s = simplices[t]
                ix = _local(s, x)
                if wall[t, ix]:
                    out[k, c] = side_in[t, ix]
                    break
                t2 = neighbors[t, ix]
                y = _other(s, a, b, x)
                if t2 >= 0:
                    t = t2
                    x = y
                    continue
                te, ie = _hull_end(simplices, neighbors, t, a, b, y)
                if wall[te, ie]:
                    out[k, c] = side_out[te, ie]
                    break
                t = te
                x = _other(simplices[te], a, b, simplices[te, ie])
    return out


@njit(cache=True)
def take_single_layer(partners, twin, order):
    """Keep one side of every two-sided wall: a breadth-first flood over the sheet partners, seeded in
    ``order`` (components of larger signed volume first), that does not take (nor cross) a side whose twin
    is taken, nor cross from a side to its own twin (around the rim of a hole). Breadth-first, the flood
    reaches the near side of a sheet before the far side reached round a rim. Returns (S,) bool."""
    ns = partners.shape[0]
    taken = np.zeros(ns, np.bool_)
    seen = np.zeros(ns, np.bool_)
    queue = np.empty(ns, np.int64)
    for i in range(ns):
        s0 = order[i]
        if seen[s0]:
            continue
        seen[s0] = True
        head = 0
        tail = 1
        queue[0] = s0
        while head < tail:
            s = queue[head]
            head += 1
            if twin[s] >= 0 and taken[twin[s]]:
                continue
            taken[s] = True
            for c in range(3):
                g = partners[s, c]
                if g >= 0 and not seen[g] and g != twin[s]:
                    seen[g] = True
                    queue[tail] = g
                    tail += 1
    return taken


@njit(cache=True)
def components(partners):
    """Connected components of the sides under the partner relation: (S,) int64 labels 0..C-1."""
    ns = partners.shape[0]
    label = np.full(ns, -1, np.int64)
    stack = np.empty(ns, np.int64)
    c = 0
    for s0 in range(ns):
        if label[s0] >= 0:
            continue
        label[s0] = c
        top = 1
        stack[0] = s0
        while top > 0:
            top -= 1
            s = stack[top]
            for e in range(3):
                g = partners[s, e]
                if g >= 0 and label[g] < 0:
                    label[g] = c
                    stack[top] = g
                    top += 1
        c += 1
    return label

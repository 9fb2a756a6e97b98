"""numba kernels of the local Delaunay fans: per point, the Voronoi cell of the point among its projected
neighbours (half-plane clipping of a box), whose edges name the Delaunay neighbours; and the breadth-first
orientation of a triangle set over its manifold edges.
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def local_fans(points, normals, nbr, box, start, stop):
    """The Delaunay fan of every point among its neighbours projected on its tangent plane.

    ``points`` (N, 3), ``normals`` (N, 3) unit, ``nbr`` (N, k) neighbour indices (nearest first, the point
    itself excluded, -1 = none), ``box`` (N,) half-size of the square the Voronoi cell is clipped to (a
    triangle whose circumcentre lies beyond it is not made), for the points ``start <= i < stop``. Returns
    (tris (T, 3) int64, first vertex the centre point, counter-clockwise about ``normals``)."""
    k = nbr.shape[1]
    cap = k + 8
    tris = np.empty(((stop - start) * cap, 3), np.int64)
    px = np.empty(2 * cap)
    py = np.empty(2 * cap)
    pl = np.empty(2 * cap, np.int64)
    qx = np.empty(2 * cap)
    qy = np.empty(2 * cap)
    ql = np.empty(2 * cap, np.int64)
    nt = 0
    for i in range(start, stop):
        nx, ny, nz = normals[i, 0], normals[i, 1], normals[i, 2]
        # tangent frame u, v with u x v = n
        if abs(nx) < 0.6:
            ex, ey, ez = 1.0, 0.0, 0.0
        else:
            ex, ey, ez = 0.0, 1.0, 0.0
        ux, uy, uz = ny * ez - nz * ey, nz * ex - nx * ez, nx * ey - ny * ex
        un = np.sqrt(ux * ux + uy * uy + uz * uz)
        ux, uy, uz = ux / un, uy / un, uz / un
        vx, vy, vz = ny * uz - nz * uy, nz * ux - nx * uz, nx * uy - ny * ux
        b = box[i]
        m = 4
        px[0], py[0], pl[0] = -b, -b, -1
        px[1], py[1], pl[1] = b, -b, -1
        px[2], py[2], pl[2] = b, b, -1
        px[3], py[3], pl[3] = -b, b, -1
        for jj in range(k):
            j = nbr[i, jj]
            if j < 0:
                break
            dx = points[j, 0] - points[i, 0]
            dy = points[j, 1] - points[i, 1]
            dz = points[j, 2] - points[i, 2]
            a0 = dx * ux + dy * uy + dz * uz
            a1 = dx * vx + dy * vy + dz * vz
            c = 0.5 * (a0 * a0 + a1 * a1)
            if c <= 1e-24 * b * b:
                continue
            # clip the convex polygon by a0 x + a1 y <= c
            mm = 0
            for t in range(m):
                t1 = t + 1 if t + 1 < m else 0
                s0 = a0 * px[t] + a1 * py[t] - c
                s1 = a0 * px[t1] + a1 * py[t1] - c
                if s0 <= 0.0:
                    qx[mm], qy[mm], ql[mm] = px[t], py[t], pl[t]
                    mm += 1
                    if s1 > 0.0:
                        f = s0 / (s0 - s1)
                        qx[mm] = px[t] + f * (px[t1] - px[t])
                        qy[mm] = py[t] + f * (py[t1] - py[t])
                        ql[mm] = jj
                        mm += 1
                elif s1 <= 0.0:
                    f = s0 / (s0 - s1)
                    qx[mm] = px[t] + f * (px[t1] - px[t])
                    qy[mm] = py[t] + f * (py[t1] - py[t])
                    ql[mm] = pl[t]
                    mm += 1
                if mm >= 2 * cap - 2:
                    break
            m = mm
            for t in range(m):
                px[t], py[t], pl[t] = qx[t], qy[t], ql[t]
            if m < 3:
                break
        for t in range(m):
            t1 = t + 1 if t + 1 < m else 0
            la, lb = pl[t], pl[t1]
            if la >= 0 and lb >= 0 and la != lb:
                tris[nt, 0] = i
                tris[nt, 1] = nbr[i, la]
                tris[nt, 2] = nbr[i, lb]
                nt += 1
    return tris[:nt]


@njit(cache=True)
def orient_bfs(nbr_face, flip_rel):
    """Consistent orientation by breadth-first search: ``nbr_face`` (F, 3) the face across each edge (-1 when
    the edge is not shared by exactly two faces), ``flip_rel`` (F, 3) True when that neighbour traverses the
    edge in the same direction (so one of the two must flip). Returns (flip (F,) bool, component (F,) int64,
    conflicts: neighbour pairs left inconsistent, i.e. non-orientable loops)."""
    nf = nbr_face.shape[0]
    flip = np.zeros(nf, np.bool_)
    comp = np.full(nf, -1, np.int64)
    queue = np.empty(nf, np.int64)
    c = 0
    conflicts = 0
    for f0 in range(nf):
        if comp[f0] >= 0:
            continue
        comp[f0] = c
        head, tail = 0, 1
        queue[0] = f0
        while head < tail:
            f = queue[head]
            head += 1
            for e in range(3):
                g = nbr_face[f, e]
                if g < 0:
                    continue
                want = flip[f] ^ flip_rel[f, e]
                if comp[g] < 0:
                    comp[g] = c
                    flip[g] = want
                    queue[tail] = g
                    tail += 1
                elif flip[g] != want:
                    conflicts += 1
        c += 1
    return flip, comp, conflicts // 2

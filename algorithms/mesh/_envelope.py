"""Numba kernels of the simplification envelopes: exact point-triangle distances and the acceptance test of
one vertex removal (the new triangles stay within the envelope and within epsilon of the input; every
input sample owned by the removed faces stays within its tolerance of the new patch or its border)."""
from __future__ import annotations

import numpy as np
from numba import njit

#: sub-triangle depth of the exact output -> input test
MAX_DEPTH = 7
#: pieces of one patch at most (a removal needing more is refused)
MAX_PIECES = 8192
_STACK = 128


@njit(cache=True)
def point_triangle_dist2(px, py, pz, V, a, b, c):
    """Squared distance from a point to triangle (a, b, c) of V."""
    return tri_dist2(px, py, pz, V[a, 0], V[a, 1], V[a, 2], V[b, 0], V[b, 1], V[b, 2], V[c, 0], V[c, 1], V[c, 2])


@njit(cache=True)
def tri_dist2(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Squared distance from a point to the triangle of corners a, b, c (Ericson's closest-point regions)."""
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return apx * apx + apy * apy + apz * apz
    bpx, bpy, bpz = px - bx, py - by, pz - bz
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return bpx * bpx + bpy * bpy + bpz * bpz
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        t = d1 / (d1 - d3) if d1 - d3 != 0.0 else 0.0
        qx, qy, qz = apx - t * abx, apy - t * aby, apz - t * abz
        return qx * qx + qy * qy + qz * qz
    cpx, cpy, cpz = px - cx, py - cy, pz - cz
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return cpx * cpx + cpy * cpy + cpz * cpz
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        t = d2 / (d2 - d6) if d2 - d6 != 0.0 else 0.0
        qx, qy, qz = apx - t * acx, apy - t * acy, apz - t * acz
        return qx * qx + qy * qy + qz * qz
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        den = (d4 - d3) + (d5 - d6)
        t = (d4 - d3) / den if den != 0.0 else 0.0
        qx = bpx - t * (cx - bx)
        qy = bpy - t * (cy - by)
        qz = bpz - t * (cz - bz)
        return qx * qx + qy * qy + qz * qz
    den = va + vb + vc
    if den == 0.0:          # degenerate triangle: its sides
        best = apx * apx + apy * apy + apz * apz
        return best
    v = vb / den
    w = vc / den
    qx = apx - abx * v - acx * w
    qy = apy - aby * v - acy * w
    qz = apz - abz * v - acz * w
    return qx * qx + qy * qy + qz * qz


@njit(cache=True)
def _box_d2(px, py, pz, box, nd):
    d = 0.0
    x = max(box[nd, 0] - px, px - box[nd, 3], 0.0)
    d += x * x
    x = max(box[nd, 1] - py, py - box[nd, 4], 0.0)
    d += x * x
    x = max(box[nd, 2] - pz, pz - box[nd, 5], 0.0)
    return d + x * x


@njit(cache=True)
def nearest(px, py, pz, bound, tri, box, left, right, start, count, snode, sd2):
    """The squared distance to the nearest input triangle and its position in ``tri`` (the BVH of
    :class:`~splatview.algorithms.reconstruct.metrics.TriangleBvh`); stops early at a distance <= bound."""
    best = np.inf
    bi = -1
    snode[0] = 0
    sd2[0] = _box_d2(px, py, pz, box, 0)
    sp = 1
    while sp > 0:
        sp -= 1
        nd = snode[sp]
        if sd2[sp] >= best:
            continue
        a = left[nd]
        if a < 0:
            for i in range(start[nd], start[nd] + count[nd]):
                d = tri_dist2(px, py, pz, tri[i, 0], tri[i, 1], tri[i, 2], tri[i, 3], tri[i, 4], tri[i, 5],
                              tri[i, 6], tri[i, 7], tri[i, 8])
                if d < best:
                    best = d
                    bi = i
            if best <= bound:
                return best, bi
            continue
        b = right[nd]
        da = _box_d2(px, py, pz, box, a)
        db = _box_d2(px, py, pz, box, b)
        if da > db:
            a, b, da, db = b, a, db, da
        if db < best and sp < len(snode):
            snode[sp] = b
            sd2[sp] = db
            sp += 1
        if da < best and sp < len(snode):
            snode[sp] = a
            sd2[sp] = da
            sp += 1
    return best, bi


@njit(cache=True)
def gather_samples(pfaces, npf, shead, snext, gs):
    """The samples owned by the removed faces, into gs; -1 when they do not fit."""
    ngs = 0
    for i in range(npf):
        s = shead[pfaces[i]]
        while s >= 0:
            if ngs >= len(gs):
                return -1
            gs[ngs] = s
            ngs += 1
            s = snext[s]
    return ngs


@njit(cache=True)
def _tri_d2(x0, y0, z0, x1, y1, z1, x2, y2, z2, tri, i):
    return (max(tri_dist2(x0, y0, z0, tri[i, 0], tri[i, 1], tri[i, 2], tri[i, 3], tri[i, 4], tri[i, 5], tri[i, 6],
                          tri[i, 7], tri[i, 8]),
                tri_dist2(x1, y1, z1, tri[i, 0], tri[i, 1], tri[i, 2], tri[i, 3], tri[i, 4], tri[i, 5], tri[i, 6],
                          tri[i, 7], tri[i, 8]),
                tri_dist2(x2, y2, z2, tri[i, 0], tri[i, 1], tri[i, 2], tri[i, 3], tri[i, 4], tri[i, 5], tri[i, 6],
                          tri[i, 7], tri[i, 8])))


@njit(cache=True)
def envelope_accepts(V, F, tris, ntri, border, nborder, gs, ngs, S, eps, tol_a, new_owner, pieces,
                     tri, box, left, right, start, count, snode, sd2):
    """Whether a patch of new triangles is admissible.

    (1) envelope: each new triangle's edge midpoints and centroid are within epsilon / 2 of the input;
    (3) input -> output: every sample owned by the removed faces is within ``tol_a`` of a new triangle or
    of a face on the patch's border (``new_owner``: -(q + 1) for new triangle q, else the border face);
    (2) output -> input, exact: each triangle is cut into pieces until each piece is within ``eps`` of the
    input, by convexity (its three corners within eps of one input triangle: the distance to a triangle is
    convex, so the whole piece is) or by the Lipschitz bound (the largest corner distance plus the
    longest side over sqrt 3, the farthest any point of a triangle is from its nearest corner)."""
    e2 = eps * eps
    h2 = 0.25 * e2
    for q in range(ntri):
        a, b, c = tris[q, 0], tris[q, 1], tris[q, 2]
        for m in range(4):
            if m == 0:
                px = (V[a, 0] + V[b, 0] + V[c, 0]) / 3.0
                py = (V[a, 1] + V[b, 1] + V[c, 1]) / 3.0
                pz = (V[a, 2] + V[b, 2] + V[c, 2]) / 3.0
            else:
                u = a if m == 1 else (b if m == 2 else c)
                w = b if m == 1 else (c if m == 2 else a)
                px = 0.5 * (V[u, 0] + V[w, 0])
                py = 0.5 * (V[u, 1] + V[w, 1])
                pz = 0.5 * (V[u, 2] + V[w, 2])
            d, _ = nearest(px, py, pz, h2, tri, box, left, right, start, count, snode, sd2)
            if d > h2:
                return False
    t2 = tol_a * tol_a
    for i in range(ngs):
        s = gs[i]
        px, py, pz = S[s, 0], S[s, 1], S[s, 2]
        best = np.inf
        who = 0
        for q in range(ntri):
            d = point_triangle_dist2(px, py, pz, V, tris[q, 0], tris[q, 1], tris[q, 2])
            if d < best:
                best = d
                who = -(q + 1)
        if best > t2:
            for j in range(nborder):
                f = border[j]
                d = point_triangle_dist2(px, py, pz, V, F[f, 0], F[f, 1], F[f, 2])
                if d < best:
                    best = d
                    who = f
        if best > t2:
            return False
        new_owner[i] = who
    used = 0
    r3 = 1.0 / np.sqrt(3.0)
    for q in range(ntri):
        a, b, c = tris[q, 0], tris[q, 1], tris[q, 2]
        for k in range(3):
            pieces[0, k * 3 + 0] = V[a, k]
            pieces[0, k * 3 + 1] = V[b, k]
            pieces[0, k * 3 + 2] = V[c, k]
        pieces[0, 9] = 0.0
        top = 1
        while top > 0:
            top -= 1
            used += 1
            if used > MAX_PIECES:
                return False
            depth = pieces[top, 9]
            x0, x1, x2 = pieces[top, 0], pieces[top, 1], pieces[top, 2]
            y0, y1, y2 = pieces[top, 3], pieces[top, 4], pieces[top, 5]
            z0, z1, z2 = pieces[top, 6], pieces[top, 7], pieces[top, 8]
            d0, g0 = nearest(x0, y0, z0, 0.0, tri, box, left, right, start, count, snode, sd2)
            d1, g1 = nearest(x1, y1, z1, 0.0, tri, box, left, right, start, count, snode, sd2)
            d2, g2 = nearest(x2, y2, z2, 0.0, tri, box, left, right, start, count, snode, sd2)
            if d0 > e2 or d1 > e2 or d2 > e2:
                return False
            l01 = (x1 - x0) ** 2 + (y1 - y0) ** 2 + (z1 - z0) ** 2
            l12 = (x2 - x1) ** 2 + (y2 - y1) ** 2 + (z2 - z1) ** 2
            l20 = (x0 - x2) ** 2 + (y0 - y2) ** 2 + (z0 - z2) ** 2
            if np.sqrt(max(d0, d1, d2)) + np.sqrt(max(l01, l12, l20)) * r3 <= eps:
                continue
            if (_tri_d2(x0, y0, z0, x1, y1, z1, x2, y2, z2, tri, g0) <= e2
                    or _tri_d2(x0, y0, z0, x1, y1, z1, x2, y2, z2, tri, g1) <= e2
                    or _tri_d2(x0, y0, z0, x1, y1, z1, x2, y2, z2, tri, g2) <= e2):
                continue
            if depth >= MAX_DEPTH:
                return False
            mx01, my01, mz01 = 0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (z0 + z1)
            mx12, my12, mz12 = 0.5 * (x1 + x2), 0.5 * (y1 + y2), 0.5 * (z1 + z2)
            mx20, my20, mz20 = 0.5 * (x2 + x0), 0.5 * (y2 + y0), 0.5 * (z2 + z0)
            for s in range(4):
                if s == 0:
                    p = (x0, mx01, mx20, y0, my01, my20, z0, mz01, mz20)
                elif s == 1:
                    p = (mx01, x1, mx12, my01, y1, my12, mz01, z1, mz12)
                elif s == 2:
                    p = (mx20, mx12, x2, my20, my12, y2, mz20, mz12, z2)
                else:
                    p = (mx01, mx12, mx20, my01, my12, my20, mz01, mz12, mz20)
                for k in range(9):
                    pieces[top, k] = p[k]
                pieces[top, 9] = depth + 1.0
                top += 1
    return True

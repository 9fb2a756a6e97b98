"""Numba kernels of the simplification envelopes: exact point-triangle distances and the acceptance test of
one vertex removal (the new triangles stay within the envelope and within epsilon of the input; every
input sample owned by the removed faces stays within its tolerance of the new patch or its border)."""
from __future__ import annotations

import numpy as np
from numba import njit

#: sub-triangle depth of the exact output -> input test (4^depth pieces per new triangle at most)
MAX_DEPTH = 5


@njit(cache=True)
def point_triangle_dist2(px, py, pz, V, a, b, c):
    """Squared distance from a point to triangle (a, b, c) of V (Ericson's closest-point regions)."""
    ax, ay, az = V[a, 0], V[a, 1], V[a, 2]
    abx, aby, abz = V[b, 0] - ax, V[b, 1] - ay, V[b, 2] - az
    acx, acy, acz = V[c, 0] - ax, V[c, 1] - ay, V[c, 2] - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return apx * apx + apy * apy + apz * apz
    bpx, bpy, bpz = px - V[b, 0], py - V[b, 1], pz - V[b, 2]
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return bpx * bpx + bpy * bpy + bpz * bpz
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        t = d1 / (d1 - d3) if d1 - d3 != 0.0 else 0.0
        qx, qy, qz = apx - t * abx, apy - t * aby, apz - t * abz
        return qx * qx + qy * qy + qz * qz
    cpx, cpy, cpz = px - V[c, 0], py - V[c, 1], pz - V[c, 2]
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
        qx = bpx - t * (V[c, 0] - V[b, 0])
        qy = bpy - t * (V[c, 1] - V[b, 1])
        qz = bpz - t * (V[c, 2] - V[b, 2])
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
def _within(px, py, pz, V, Fin, cand, nc, r2):
    for i in range(nc):
        g = cand[i]
        if point_triangle_dist2(px, py, pz, V, Fin[g, 0], Fin[g, 1], Fin[g, 2]) <= r2:
            return True
    return False


@njit(cache=True)
def _gather_candidates(loop, nloop, pfaces, npf, shead, snext, sface, Fin, in_off, in_ids, imark, stamp,
                       cand, gs, ngs_max):
    """The samples owned by the removed faces (into gs) and the input faces near the patch (into cand):
    the faces of those samples and of the loop vertices, grown by one ring of the input."""
    nc = 0
    ngs = 0
    for i in range(npf):
        s = shead[pfaces[i]]
        while s >= 0:
            if ngs >= ngs_max:
                return -1, -1
            gs[ngs] = s
            ngs += 1
            g = sface[s]
            if imark[g] != stamp:
                imark[g] = stamp
                cand[nc] = g
                nc += 1
            s = snext[s]
    for i in range(nloop):
        u = loop[i]
        for k in range(in_off[u], in_off[u + 1]):
            g = in_ids[k]
            if imark[g] != stamp:
                imark[g] = stamp
                cand[nc] = g
                nc += 1
    n0 = nc
    for i in range(n0):
        g = cand[i]
        for c in range(3):
            u = Fin[g, c]
            for k in range(in_off[u], in_off[u + 1]):
                h = in_ids[k]
                if imark[h] != stamp:
                    imark[h] = stamp
                    cand[nc] = h
                    nc += 1
    return nc, ngs


@njit(cache=True)
def envelope_accepts(V, F, Fin, tris, ntri, border, nborder, cand, nc, gs, ngs, S, eps, half, tol_a,
                     new_owner, pieces):
    """Whether a patch of new triangles is admissible.

    (1) envelope: each new triangle's edge midpoints and centroid are within ``half`` (epsilon / 2) of the
    input; (2) output -> input, exact: each triangle is cut into pieces until all three corners of a
    piece are within ``eps`` of one input triangle (the distance to a triangle is convex, so the whole
    piece is); (3) input -> output: every sample owned by the removed faces is within ``tol_a`` of a new
    triangle or of a face on the patch's border (``new_owner``: -(q + 1) for new triangle q, else the
    border face)."""
    e2 = eps * eps
    h2 = half * half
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
            if not _within(px, py, pz, V, Fin, cand, nc, h2):
                return False
    # (3) input -> output: the samples of the removed faces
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
    # (2) exact output -> input by convexity, pieces as barycentric corner triples on a stack
    for q in range(ntri):
        a, b, c = tris[q, 0], tris[q, 1], tris[q, 2]
        top = 0
        for k in range(3):
            pieces[top, k * 3 + 0] = V[a, k]
            pieces[top, k * 3 + 1] = V[b, k]
            pieces[top, k * 3 + 2] = V[c, k]
        pieces[top, 9] = 0.0
        top = 1
        while top > 0:
            top -= 1
            depth = pieces[top, 9]
            x0, x1, x2 = pieces[top, 0], pieces[top, 1], pieces[top, 2]
            y0, y1, y2 = pieces[top, 3], pieces[top, 4], pieces[top, 5]
            z0, z1, z2 = pieces[top, 6], pieces[top, 7], pieces[top, 8]
            ok = False
            for i in range(nc):
                g = cand[i]
                ia, ib, ic = Fin[g, 0], Fin[g, 1], Fin[g, 2]
                if (point_triangle_dist2(x0, y0, z0, V, ia, ib, ic) <= e2
                        and point_triangle_dist2(x1, y1, z1, V, ia, ib, ic) <= e2
                        and point_triangle_dist2(x2, y2, z2, V, ia, ib, ic) <= e2):
                    ok = True
                    break
            if not ok and (not _within(x0, y0, z0, V, Fin, cand, nc, e2)
                           or not _within(x1, y1, z1, V, Fin, cand, nc, e2)
                           or not _within(x2, y2, z2, V, Fin, cand, nc, e2)):
                return False
            if ok:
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
                pieces[top, 0] = p[0]
                pieces[top, 1] = p[1]
                pieces[top, 2] = p[2]
                pieces[top, 3] = p[3]
                pieces[top, 4] = p[4]
                pieces[top, 5] = p[5]
                pieces[top, 6] = p[6]
                pieces[top, 7] = p[7]
                pieces[top, 8] = p[8]
                pieces[top, 9] = depth + 1.0
                top += 1
    return True

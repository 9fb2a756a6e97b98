"""Numba kernels of the simplification envelopes: the nearest input triangle (exact point-triangle and box
distances of :mod:`splatview.algorithms.reconstruct._metrics`) and the acceptance test of one vertex removal
(the new triangles stay within the envelope and within epsilon of the input; every input sample owned by the
removed faces stays within its tolerance of the new patch or its border)."""
from __future__ import annotations

import numpy as np
from numba import njit

from splatview.algorithms.reconstruct._metrics import box_dist2, triangle_dist2

#: sub-triangle depth of the exact output -> input test
MAX_DEPTH = 7
#: pieces of one patch at most (a removal needing more is refused)
MAX_PIECES = 8192
#: splits of an input piece at most (a removal needing more is refused)
MAX_INPUT_DEPTH = 8
_STACK = 128


@njit(cache=True)
def point_triangle_dist2(px, py, pz, V, a, b, c):
    """Squared distance from a point to triangle (a, b, c) of V."""
    return triangle_dist2(px, py, pz, V[a, 0], V[a, 1], V[a, 2], V[b, 0], V[b, 1], V[b, 2], V[c, 0], V[c, 1], V[c, 2])


@njit(cache=True)
def nearest(px, py, pz, bound, tri, box, left, right, start, count, snode, sd2):
    """The squared distance to the nearest input triangle and its position in ``tri`` (the BVH of
    :class:`~splatview.algorithms.reconstruct.metrics.TriangleBvh`); stops early at a distance <= bound."""
    best = np.inf
    bi = -1
    snode[0] = 0
    sd2[0] = box_dist2(px, py, pz, box, 0)
    sp = 1
    while sp > 0:
        sp -= 1
        nd = snode[sp]
        if sd2[sp] >= best:
            continue
        a = left[nd]
        if a < 0:
            for i in range(start[nd], start[nd] + count[nd]):
                d = triangle_dist2(px, py, pz, tri[i, 0], tri[i, 1], tri[i, 2], tri[i, 3], tri[i, 4], tri[i, 5],
                              tri[i, 6], tri[i, 7], tri[i, 8])
                if d < best:
                    best = d
                    bi = i
            if best <= bound:
                return best, bi
            continue
        b = right[nd]
        da = box_dist2(px, py, pz, box, a)
        db = box_dist2(px, py, pz, box, b)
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
def gather_pieces(pfaces, npf, phead, pnext, gs):
    """The input pieces owned by the removed faces, into gs; -1 when they do not fit."""
    ngs = 0
    for i in range(npf):
        s = phead[pfaces[i]]
        while s >= 0:
            if ngs >= len(gs):
                return -1
            gs[ngs] = s
            ngs += 1
            s = pnext[s]
    return ngs


@njit(cache=True)
def _piece_within(PC, p, V, a, b, c, e2):
    """Whether all corners of input piece p are within sqrt(e2) of triangle (a, b, c) of V."""
    return (point_triangle_dist2(PC[p, 0], PC[p, 1], PC[p, 2], V, a, b, c) <= e2
            and point_triangle_dist2(PC[p, 3], PC[p, 4], PC[p, 5], V, a, b, c) <= e2
            and point_triangle_dist2(PC[p, 6], PC[p, 7], PC[p, 8], V, a, b, c) <= e2)


@njit(cache=True)
def _tri_d2(x0, y0, z0, x1, y1, z1, x2, y2, z2, tri, i):
    return (max(triangle_dist2(x0, y0, z0, tri[i, 0], tri[i, 1], tri[i, 2], tri[i, 3], tri[i, 4], tri[i, 5], tri[i, 6],
                          tri[i, 7], tri[i, 8]),
                triangle_dist2(x1, y1, z1, tri[i, 0], tri[i, 1], tri[i, 2], tri[i, 3], tri[i, 4], tri[i, 5], tri[i, 6],
                          tri[i, 7], tri[i, 8]),
                triangle_dist2(x2, y2, z2, tri[i, 0], tri[i, 1], tri[i, 2], tri[i, 3], tri[i, 4], tri[i, 5], tri[i, 6],
                          tri[i, 7], tri[i, 8])))


@njit(cache=True)
def cover_input(V, F, tris, ntri, border, nborder, gs, ngs, PC, pdepth, powner, st, eps, new_owner):
    """Input -> output: every input piece owned by the removed faces must lie within ``eps`` of one new
    triangle or one face on the patch's border, tested by convexity (its three corners within eps of that
    triangle); a piece no single triangle covers is split in four (up to :data:`MAX_INPUT_DEPTH` levels).
    New pieces go to the pool (st[5] pieces used) and to gs, owned as their parent until the caller commits.
    Returns (admissible, pieces in gs); ``new_owner[i]`` is -(q + 1) for new triangle q, else a face."""
    e2 = eps * eps
    i = 0
    last = 0
    while i < ngs:
        p = gs[i]
        who = 1 << 62
        if last < 0 and _piece_within(PC, p, V, tris[-last - 1, 0], tris[-last - 1, 1], tris[-last - 1, 2], e2):
            who = last                   # the triangle the previous piece took (pieces come by owner)
        if who == 1 << 62:
            for q in range(ntri):
                if _piece_within(PC, p, V, tris[q, 0], tris[q, 1], tris[q, 2], e2):
                    who = -(q + 1)
                    break
        if who == 1 << 62:
            for j in range(nborder):
                f = border[j]
                if _piece_within(PC, p, V, F[f, 0], F[f, 1], F[f, 2], e2):
                    who = f
                    break
        if who != 1 << 62:
            new_owner[i] = who
            if who < 0:
                last = who
            i += 1
            continue
        if pdepth[p] >= MAX_INPUT_DEPTH or ngs + 3 > len(gs) or st[5] + 3 > len(PC):
            return False, ngs
        x0, y0, z0 = PC[p, 0], PC[p, 1], PC[p, 2]
        x1, y1, z1 = PC[p, 3], PC[p, 4], PC[p, 5]
        x2, y2, z2 = PC[p, 6], PC[p, 7], PC[p, 8]
        m01 = (0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (z0 + z1))
        m12 = (0.5 * (x1 + x2), 0.5 * (y1 + y2), 0.5 * (z1 + z2))
        m20 = (0.5 * (x2 + x0), 0.5 * (y2 + y0), 0.5 * (z2 + z0))
        depth = pdepth[p] + 1
        owner = powner[p]
        for k in range(4):
            if k == 0:
                c = p
                a, b, cc = (x0, y0, z0), m01, m20
            else:
                c = st[5]
                st[5] += 1
                gs[ngs] = c
                ngs += 1
                if k == 1:
                    a, b, cc = m01, (x1, y1, z1), m12
                elif k == 2:
                    a, b, cc = m20, m12, (x2, y2, z2)
                else:
                    a, b, cc = m01, m12, m20
            PC[c, 0], PC[c, 1], PC[c, 2] = a
            PC[c, 3], PC[c, 4], PC[c, 5] = b
            PC[c, 6], PC[c, 7], PC[c, 8] = cc
            pdepth[c] = depth
            powner[c] = owner
    return True, ngs


@njit(cache=True)
def _cubic(c0, c1, c2, c3, t):
    return ((c3 * t + c2) * t + c1) * t + c0


@njit(cache=True)
def _cross_dot(ax, ay, az, bx, by, bz, cx, cy, cz):
    return (ay * bz - az * by) * cx + (az * bx - ax * bz) * cy + (ax * by - ay * bx) * cz


@njit(cache=True)
def in_prism(px, py, pz, V, Nh, i0, i1, i2):
    """Whether the point lies in the prism of input triangle (i0, i1, i2) between its offsets at -/+ one
    offset vector (``Nh``: the vertex normals times epsilon / 2): some t in [-1, 1] puts it inside the
    triangle of corners V_i + t Nh_i (the roots of a cubic, bracketed on 16 intervals and bisected)."""
    a0x, a0y, a0z = V[i0, 0] - px, V[i0, 1] - py, V[i0, 2] - pz
    a1x, a1y, a1z = V[i1, 0] - px, V[i1, 1] - py, V[i1, 2] - pz
    a2x, a2y, a2z = V[i2, 0] - px, V[i2, 1] - py, V[i2, 2] - pz
    b0x, b0y, b0z = Nh[i0, 0], Nh[i0, 1], Nh[i0, 2]
    b1x, b1y, b1z = Nh[i1, 0], Nh[i1, 1], Nh[i1, 2]
    b2x, b2y, b2z = Nh[i2, 0], Nh[i2, 1], Nh[i2, 2]
    c0 = _cross_dot(a0x, a0y, a0z, a1x, a1y, a1z, a2x, a2y, a2z)
    c1 = (_cross_dot(b0x, b0y, b0z, a1x, a1y, a1z, a2x, a2y, a2z)
          + _cross_dot(a0x, a0y, a0z, b1x, b1y, b1z, a2x, a2y, a2z)
          + _cross_dot(a0x, a0y, a0z, a1x, a1y, a1z, b2x, b2y, b2z))
    c2 = (_cross_dot(b0x, b0y, b0z, b1x, b1y, b1z, a2x, a2y, a2z)
          + _cross_dot(b0x, b0y, b0z, a1x, a1y, a1z, b2x, b2y, b2z)
          + _cross_dot(a0x, a0y, a0z, b1x, b1y, b1z, b2x, b2y, b2z))
    c3 = _cross_dot(b0x, b0y, b0z, b1x, b1y, b1z, b2x, b2y, b2z)
    n = 16
    lo = -1.0
    flo = _cubic(c0, c1, c2, c3, lo)
    for k in range(1, n + 1):
        hi = -1.0 + 2.0 * k / n
        fhi = _cubic(c0, c1, c2, c3, hi)
        if flo == 0.0 or flo * fhi < 0.0 or (k == n and fhi == 0.0):
            if flo == 0.0:
                t = lo
            elif fhi == 0.0:
                t = hi
            else:
                x0, f0, x1 = lo, flo, hi
                for _ in range(60):
                    xm = 0.5 * (x0 + x1)
                    fm = _cubic(c0, c1, c2, c3, xm)
                    if (fm < 0.0) == (f0 < 0.0):
                        x0, f0 = xm, fm
                    else:
                        x1 = xm
                t = 0.5 * (x0 + x1)
            q0x, q0y, q0z = a0x + t * b0x, a0y + t * b0y, a0z + t * b0z      # corners relative to the point
            q1x, q1y, q1z = a1x + t * b1x, a1y + t * b1y, a1z + t * b1z
            q2x, q2y, q2z = a2x + t * b2x, a2y + t * b2y, a2z + t * b2z
            ux, uy, uz = q1x - q0x, q1y - q0y, q1z - q0z
            wx, wy, wz = q2x - q0x, q2y - q0y, q2z - q0z
            nx, ny, nz = uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx
            nn = nx * nx + ny * ny + nz * nz
            if nn > 0.0:
                tol = -1e-9 * nn
                if (_cross_dot(q1x, q1y, q1z, q2x, q2y, q2z, nx, ny, nz) >= tol
                        and _cross_dot(q2x, q2y, q2z, q0x, q0y, q0z, nx, ny, nz) >= tol
                        and _cross_dot(q0x, q0y, q0z, q1x, q1y, q1z, nx, ny, nz) >= tol):
                    return True
        lo, flo = hi, fhi
    return False


@njit(cache=True)
def in_envelope(px, py, pz, V, Fin, Nh, in_off, in_ids, order, tri, box, left, right, start, count, snode, sd2):
    """Whether the point lies between the offsets: in the prism of its nearest input triangle or of one
    around that triangle's corners."""
    _, bi = nearest(px, py, pz, 0.0, tri, box, left, right, start, count, snode, sd2)
    if bi < 0:
        return False
    g = order[bi]
    for c in range(3):
        u = Fin[g, c]
        for k in range(in_off[u], in_off[u + 1]):
            h = in_ids[k]
            if in_prism(px, py, pz, V, Nh, Fin[h, 0], Fin[h, 1], Fin[h, 2]):
                return True
    return False


@njit(cache=True)
def envelope_accepts(V, tris, ntri, eps, pieces, tri, box, left, right, start, count, snode, sd2,
                     order, Fin, Nh, in_off, in_ids):
    """Whether a patch of new triangles stays in the envelope and within ``eps`` of the input.

    (1) envelope: each new triangle's edge midpoints and centroid lie between the offsets at -/+ epsilon / 2
    along the vertex normals (:func:`in_envelope`; such a point is within epsilon / 2 of the input);
    (2) output -> input, exact: each triangle is cut into pieces until each piece is within ``eps`` of the
    input, by convexity (its three corners within eps of one input triangle: the distance to a triangle is
    convex, so the whole piece is) or by the Lipschitz bound (the largest corner distance plus the
    longest side over sqrt 3, the farthest any point of a triangle is from its nearest corner). A piece
    carries its corners' distances and nearest triangles, so each split queries only the three midpoints;
    the distances are to a triangle found (the nearest, or one within 1e-3 eps), upper bounds."""
    e2 = eps * eps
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
            if not in_envelope(px, py, pz, V, Fin, Nh, in_off, in_ids, order, tri, box, left, right, start, count,
                               snode, sd2):
                return False
    used = 0
    r3 = 1.0 / np.sqrt(3.0)
    tiny = 1e-6 * e2            # a corner this near a triangle takes it (an upper bound of its distance)
    for q in range(ntri):
        for k in range(3):
            u = tris[q, k]
            pieces[0, k] = V[u, 0]
            pieces[0, 3 + k] = V[u, 1]
            pieces[0, 6 + k] = V[u, 2]
            d, g = nearest(V[u, 0], V[u, 1], V[u, 2], tiny, tri, box, left, right, start, count, snode, sd2)
            pieces[0, 10 + k] = d
            pieces[0, 13 + k] = g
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
            d0, d1, d2 = pieces[top, 10], pieces[top, 11], pieces[top, 12]
            g0, g1, g2 = int(pieces[top, 13]), int(pieces[top, 14]), int(pieces[top, 15])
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
            e01, h01 = nearest(mx01, my01, mz01, tiny, tri, box, left, right, start, count, snode, sd2)
            e12, h12 = nearest(mx12, my12, mz12, tiny, tri, box, left, right, start, count, snode, sd2)
            e20, h20 = nearest(mx20, my20, mz20, tiny, tri, box, left, right, start, count, snode, sd2)
            for s in range(4):
                if s == 0:
                    p = (x0, mx01, mx20, y0, my01, my20, z0, mz01, mz20)
                    dd = (d0, e01, e20, float(g0), float(h01), float(h20))
                elif s == 1:
                    p = (mx01, x1, mx12, my01, y1, my12, mz01, z1, mz12)
                    dd = (e01, d1, e12, float(h01), float(g1), float(h12))
                elif s == 2:
                    p = (mx20, mx12, x2, my20, my12, y2, mz20, mz12, z2)
                    dd = (e20, e12, d2, float(h20), float(h12), float(g2))
                else:
                    p = (mx01, mx12, mx20, my01, my12, my20, mz01, mz12, mz20)
                    dd = (e01, e12, e20, float(h01), float(h12), float(h20))
                for k in range(9):
                    pieces[top, k] = p[k]
                for k in range(6):
                    pieces[top, 10 + k] = dd[k]
                pieces[top, 9] = depth + 1.0
                top += 1
    return True

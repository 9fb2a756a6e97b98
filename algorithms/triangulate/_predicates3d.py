"""Adaptive exact 3-D predicates in numba: ``orient3d``, ``insphere`` and the symbolically perturbed
``insphere_sos`` used by the 3-D Delaunay engine, built on the expansion primitives of
:mod:`splatview.algorithms.triangulate._predicates`.

Strategy: a floating-point evaluation with Shewchuk's a-priori forward error bound; when the result is
smaller than the bound, the determinant is evaluated exactly with floating-point expansions, from the
coordinate differences written as two-component expansions (``two_diff``: value and rounding error),
so the sign returned is always the sign of the exact determinant of the given doubles (no overflow or
underflow assumed). When all differences are exact (lattices, nearby points) the expansions stay short.

Conventions (right-handed, the sign of the tetrahedron's volume):

* ``orient3d(a, b, c, d) = det[b - a, c - a, d - a]``: > 0 when d lies on the side of plane abc from
  which a, b, c appear counter-clockwise;
* ``insphere(a, b, c, d, e)`` > 0 when e lies inside the sphere through a, b, c, d, for positively
  oriented a, b, c, d (< 0 outside, 0 on it);
* ``insphere_sos``: the sign of ``insphere`` with the lifted coordinate ``|p|^2`` of every point raised by
  ``eps**(K - index)`` (larger indices perturbed more): never 0 for a non-degenerate tetrahedron, and
  consistent, so the Delaunay tetrahedralization it defines is unique and has no flat tetrahedra
  (the weighted-Delaunay perturbation of Devillers & Teillaud, 2011).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from splatview.algorithms.triangulate._predicates import (
    EPSILON,
    ISP_ERRBOUND_A,
    O3D_ERRBOUND_A,
    expansion_estimate,
    expansion_sign,
    expansion_sum,
    fast_two_sum,
    negate_expansion,
    scale_expansion,
    two_diff,
)

#: Shewchuk's stage-B bound of insphere: the rounded differences' exact determinant has the true sign when
#: its magnitude exceeds this times the permanent
ISP_ERRBOUND_B = (5.0 + 72.0 * EPSILON) * EPSILON

__all__ = ["orient3d", "insphere", "insphere_sos", "orient3d_pts", "insphere_pts", "orient3d_many"]


# ----------------------------------------------------------------------------- expansion helpers


@njit(cache=True)
def _emul(e, elen, f, flen, h, t1, t2):
    """h = e * f; returns its length. h, t2 need 2*elen*flen components, t1 2*elen."""
    h[0] = 0.0
    hlen = 1
    for j in range(flen):
        n1 = scale_expansion(e, elen, f[j], t1)
        n2 = expansion_sum(h, hlen, t1, n1, t2)
        for k in range(n2):
            h[k] = t2[k]
        hlen = n2
    return hlen


@njit(cache=True)
def _eadd(e, elen, f, flen, h):
    """h = e + f (h does not alias); returns its length."""
    return expansion_sum(e, elen, f, flen, h)


@njit(cache=True)
def _diff(a, b, out):
    """out = a - b as a 1- or 2-component expansion; returns its length."""
    x, y = two_diff(a, b)
    if y == 0.0:
        out[0] = x
        return 1
    out[0] = y
    out[1] = x
    return 2


@njit(cache=True)
def _minor2(m, ml, r0, c0, r1, c1, out, w1, w2, t1, t2):
    """out = m[r0,c0]*m[r1,c1] - m[r0,c1]*m[r1,c0]; returns its length (m: (R, C, 2) entries)."""
    n1 = _emul(m[r0, c0], ml[r0, c0], m[r1, c1], ml[r1, c1], w1, t1, t2)
    n2 = _emul(m[r0, c1], ml[r0, c1], m[r1, c0], ml[r1, c0], w2, t1, t2)
    negate_expansion(w2, n2)
    return expansion_sum(w1, n1, w2, n2, out)


@njit(cache=True)
def _det3(m, ml, r0, r1, r2, out, mi, s1, s2, w1, w2, t1, t2):
    """out = det of rows r0, r1, r2 (columns 0..2) of the entry table; returns its length."""
    # cofactor expansion along row r0
    n = _minor2(m, ml, r1, 1, r2, 2, mi, w1, w2, t1, t2)
    l1 = _emul(mi, n, m[r0, 0], ml[r0, 0], s1, t1, t2)
    n = _minor2(m, ml, r1, 0, r2, 2, mi, w1, w2, t1, t2)
    l2 = _emul(mi, n, m[r0, 1], ml[r0, 1], s2, t1, t2)
    negate_expansion(s2, l2)
    l3 = expansion_sum(s1, l1, s2, l2, out)
    n = _minor2(m, ml, r1, 0, r2, 1, mi, w1, w2, t1, t2)
    l1 = _emul(mi, n, m[r0, 2], ml[r0, 2], s1, t1, t2)
    l2 = expansion_sum(out, l3, s1, l1, s2)
    for k in range(l2):
        out[k] = s2[k]
    return l2


# ----------------------------------------------------------------------------- orient3d


@njit(cache=True)
def _orient3d_exact(ax, ay, az, bx, by, bz, cx, cy, cz, dx, dy, dz):
    m = np.empty((3, 3, 2))
    ml = np.empty((3, 3), np.int64)
    ml[0, 0] = _diff(bx, ax, m[0, 0])
    ml[0, 1] = _diff(by, ay, m[0, 1])
    ml[0, 2] = _diff(bz, az, m[0, 2])
    ml[1, 0] = _diff(cx, ax, m[1, 0])
    ml[1, 1] = _diff(cy, ay, m[1, 1])
    ml[1, 2] = _diff(cz, az, m[1, 2])
    ml[2, 0] = _diff(dx, ax, m[2, 0])
    ml[2, 1] = _diff(dy, ay, m[2, 1])
    ml[2, 2] = _diff(dz, az, m[2, 2])
    out = np.empty(256)
    mi = np.empty(32)
    s1 = np.empty(128)
    s2 = np.empty(256)
    w1 = np.empty(16)
    w2 = np.empty(16)
    t1 = np.empty(64)
    t2 = np.empty(128)
    n = _det3(m, ml, 0, 1, 2, out, mi, s1, s2, w1, w2, t1, t2)
    return expansion_sign(out, n)


@njit(cache=True)
def orient3d_pts(ax, ay, az, bx, by, bz, cx, cy, cz, dx, dy, dz):
    """``det[b - a, c - a, d - a]`` with an exact sign (magnitude approximate, or ±1 when refined)."""
    ux = bx - ax
    uy = by - ay
    uz = bz - az
    vx = cx - ax
    vy = cy - ay
    vz = cz - az
    wx = dx - ax
    wy = dy - ay
    wz = dz - az
    vywz = vy * wz
    vzwy = vz * wy
    vzwx = vz * wx
    vxwz = vx * wz
    vxwy = vx * wy
    vywx = vy * wx
    det = ux * (vywz - vzwy) + uy * (vzwx - vxwz) + uz * (vxwy - vywx)
    perm = (abs(ux) * (abs(vywz) + abs(vzwy)) + abs(uy) * (abs(vzwx) + abs(vxwz))
            + abs(uz) * (abs(vxwy) + abs(vywx)))
    err = O3D_ERRBOUND_A * perm
    if det > err or -det > err:
        return det
    return _orient3d_exact(ax, ay, az, bx, by, bz, cx, cy, cz, dx, dy, dz)


@njit(cache=True)
def orient3d(p, a, b, c, d):
    """:func:`orient3d_pts` of rows a, b, c, d of the (N, 3) array ``p``."""
    return orient3d_pts(p[a, 0], p[a, 1], p[a, 2], p[b, 0], p[b, 1], p[b, 2],
                        p[c, 0], p[c, 1], p[c, 2], p[d, 0], p[d, 1], p[d, 2])


@njit(cache=True)
def orient3d_many(p, a, b, c):
    """Exact-sign orient3d of (a, b, c, q) for every row q of ``p`` (a, b, c row indices)."""
    out = np.empty(len(p))
    for q in range(len(p)):
        out[q] = orient3d(p, a, b, c, q)
    return out


# ----------------------------------------------------------------------------- insphere


@njit(cache=True)
def _compress(e, elen):
    """Shewchuk's compress, in place: the same value in (usually far) fewer components; returns the length."""
    bottom = elen - 1
    q = e[bottom]
    for i in range(elen - 2, -1, -1):
        qnew, small = fast_two_sum(q, e[i])
        if small != 0.0:
            e[bottom] = qnew
            bottom -= 1
            q = small
        else:
            q = qnew
    top = 0
    for i in range(bottom + 1, elen):
        qnew, small = fast_two_sum(e[i], q)
        if small != 0.0:
            e[top] = small
            top += 1
        q = qnew
    e[top] = q
    return top + 1


@njit(cache=True)
def _insphere_det(m, ml, big):
    """The insphere determinant of the entry table (rows a, b, c, d relative to e) as (sign, estimate)."""
    lift = np.empty(32 * big)
    lw = np.empty(32 * big)
    sq = np.empty(16 * big)
    d3 = np.empty(32 * big)
    mi = np.empty(8 * big)
    s1 = np.empty(16 * big)
    s2 = np.empty(32 * big)
    w1 = np.empty(8 * big)
    w2 = np.empty(8 * big)
    t1 = np.empty(64 * big)
    t2 = np.empty(64 * big)
    acc = np.zeros(1)
    alen = 1
    # mine = la*D(bcd) - lb*D(acd) + lc*D(abd) - ld*D(abc)
    for r in range(4):
        ln = 1
        lift[0] = 0.0
        for k in range(3):
            ns = _emul(m[r, k], ml[r, k], m[r, k], ml[r, k], sq, t1, t2)
            ln2 = expansion_sum(lift, ln, sq, ns, lw)
            for q in range(ln2):
                lift[q] = lw[q]
            ln = ln2
        if r == 0:
            nd = _det3(m, ml, 1, 2, 3, d3, mi, s1, s2, w1, w2, t1, t2)
        elif r == 1:
            nd = _det3(m, ml, 0, 2, 3, d3, mi, s1, s2, w1, w2, t1, t2)
        elif r == 2:
            nd = _det3(m, ml, 0, 1, 3, d3, mi, s1, s2, w1, w2, t1, t2)
        else:
            nd = _det3(m, ml, 0, 1, 2, d3, mi, s1, s2, w1, w2, t1, t2)
        nd = _compress(d3, nd)
        ln = _compress(lift, ln)
        # buffers sized by the actual lengths
        nmax = 2 * nd * ln
        term = np.empty(nmax)
        u1 = np.empty(2 * nd)
        u2 = np.empty(nmax)
        nt = _emul(d3, nd, lift, ln, term, u1, u2)
        if r % 2 == 1:
            negate_expansion(term, nt)
        out = np.empty(alen + nt)
        n2 = expansion_sum(acc, alen, term, nt, out)
        alen = _compress(out, n2)
        acc = out
    return expansion_sign(acc, alen), expansion_estimate(acc, alen)


@njit(cache=True)
def _insphere_exact(p, ia, ib, ic, id_, ie, permanent):
    """Exact sign of the insphere determinant (rows a, b, c, d of p, relative to e)."""
    m = np.zeros((4, 3, 2))
    ml = np.ones((4, 3), np.int64)
    rows = (ia, ib, ic, id_)
    short = True
    for r in range(4):
        for k in range(3):
            x, y = two_diff(p[rows[r], k], p[ie, k])
            m[r, k, 0] = x
            if y != 0.0:
                short = False
    # stage B: the rounded differences' determinant, exactly (worst-case lengths: 3x3 dets 24, lifts 6)
    sg, est = _insphere_det(m, ml, 1)
    if short or abs(est) >= ISP_ERRBOUND_B * permanent:
        return sg
    # exact: the differences as two-component expansions (3x3 dets up to 192 components, lifts 24)
    for r in range(4):
        for k in range(3):
            ml[r, k] = _diff(p[rows[r], k], p[ie, k], m[r, k])
    sg, est = _insphere_det(m, ml, 8)
    return sg


@njit(cache=True)
def insphere(p, a, b, c, d, e):
    """> 0 when row e of ``p`` lies inside the sphere through rows a, b, c, d (positively oriented);
    < 0 outside; 0 on it. The sign is exact."""
    aex = p[a, 0] - p[e, 0]
    aey = p[a, 1] - p[e, 1]
    aez = p[a, 2] - p[e, 2]
    bex = p[b, 0] - p[e, 0]
    bey = p[b, 1] - p[e, 1]
    bez = p[b, 2] - p[e, 2]
    cex = p[c, 0] - p[e, 0]
    cey = p[c, 1] - p[e, 1]
    cez = p[c, 2] - p[e, 2]
    dex = p[d, 0] - p[e, 0]
    dey = p[d, 1] - p[e, 1]
    dez = p[d, 2] - p[e, 2]
    aexbey = aex * bey
    bexaey = bex * aey
    ab = aexbey - bexaey
    bexcey = bex * cey
    cexbey = cex * bey
    bc = bexcey - cexbey
    cexdey = cex * dey
    dexcey = dex * cey
    cd = cexdey - dexcey
    dexaey = dex * aey
    aexdey = aex * dey
    da = dexaey - aexdey
    aexcey = aex * cey
    cexaey = cex * aey
    ac = aexcey - cexaey
    bexdey = bex * dey
    dexbey = dex * bey
    bd = bexdey - dexbey
    abc = aez * bc - bez * ac + cez * ab
    bcd = bez * cd - cez * bd + dez * bc
    cda = cez * da + dez * ac + aez * cd
    dab = dez * ab + aez * bd + bez * da
    alift = aex * aex + aey * aey + aez * aez
    blift = bex * bex + bey * bey + bez * bez
    clift = cex * cex + cey * cey + cez * cez
    dlift = dex * dex + dey * dey + dez * dez
    # Shewchuk's determinant is positive inside for his (left-handed) orientation: negate it
    det = -((dlift * abc - clift * dab) + (blift * cda - alift * bcd))
    aezp = abs(aez)
    bezp = abs(bez)
    cezp = abs(cez)
    dezp = abs(dez)
    aexbeyp = abs(aexbey)
    bexaeyp = abs(bexaey)
    bexceyp = abs(bexcey)
    cexbeyp = abs(cexbey)
    cexdeyp = abs(cexdey)
    dexceyp = abs(dexcey)
    dexaeyp = abs(dexaey)
    aexdeyp = abs(aexdey)
    aexceyp = abs(aexcey)
    cexaeyp = abs(cexaey)
    bexdeyp = abs(bexdey)
    dexbeyp = abs(dexbey)
    permanent = (((cexdeyp + dexceyp) * bezp + (dexbeyp + bexdeyp) * cezp + (bexceyp + cexbeyp) * dezp) * alift
                 + ((dexaeyp + aexdeyp) * cezp + (aexceyp + cexaeyp) * dezp + (cexdeyp + dexceyp) * aezp) * blift
                 + ((aexbeyp + bexaeyp) * dezp + (bexdeyp + dexbeyp) * aezp + (dexaeyp + aexdeyp) * bezp) * clift
                 + ((bexceyp + cexbeyp) * aezp + (cexaeyp + aexceyp) * bezp + (aexbeyp + bexaeyp) * cezp) * dlift)
    err = ISP_ERRBOUND_A * permanent
    if det > err or -det > err:
        return det
    return _insphere_exact(p, a, b, c, d, e, permanent)


@njit(cache=True)
def insphere_pts(p, a, b, c, d, e):
    """Alias of :func:`insphere` (rows of ``p``)."""
    return insphere(p, a, b, c, d, e)


@njit(cache=True)
def insphere_sos(p, a, b, c, d, e):
    """+1 or -1: the sign of :func:`insphere` under the symbolic lift perturbation (module docstring);
    0 only when a, b, c, d are coplanar and the perturbation cannot decide."""
    s = insphere(p, a, b, c, d, e)
    if s > 0.0:
        return 1
    if s < 0.0:
        return -1
    # cospherical: the coefficient of eps_i is (up to a positive factor) the orientation below for
    # point i; larger indices carry larger perturbations, so test them first
    idx = np.array([a, b, c, d, e])
    for _ in range(5):
        best = -1
        bi = -1
        for k in range(5):
            if idx[k] > best:
                best = idx[k]
                bi = k
        idx[bi] = -1
        if bi == 4:
            o = -orient3d(p, a, b, c, d)
        elif bi == 0:
            o = orient3d(p, e, b, c, d)
        elif bi == 1:
            o = orient3d(p, a, e, c, d)
        elif bi == 2:
            o = orient3d(p, a, b, e, d)
        else:
            o = orient3d(p, a, b, c, e)
        if o > 0.0:
            return 1
        if o < 0.0:
            return -1
    return 0

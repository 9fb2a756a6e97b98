"""Adaptive exact geometric predicates (Shewchuk, "Adaptive Precision Floating-Point Arithmetic and Fast
Robust Geometric Predicates", 1997), in numba.

Strategy, for every predicate: a floating-point evaluation with Shewchuk's a-priori forward error bound
(stage A); when the result is smaller than the bound, the coordinate differences are recomputed with
their rounding errors (``two_diff``) and, when all those errors are zero (integer or otherwise exactly
representable differences: lattices, small offsets), the determinant is evaluated *exactly* from the
differences — in plain floating point when they are integers of magnitude <= 4096 (every intermediate
then stays an integer below 2^53), with floating-point expansions otherwise; otherwise the untranslated
determinant is evaluated exactly with expansions. The sign returned is therefore always the sign of the
exact determinant of the given doubles (assuming no overflow or underflow: |coordinates| below ~1e75 for incircle).

Expansions are arrays of doubles, least significant first, non-overlapping, zero components eliminated
(length >= 1). The primitives are public for the 3-D predicates:

* ``two_sum``, ``fast_two_sum``, ``two_diff``: a + b (a - b) as the rounded value and its error;
* ``split``, ``two_product``, ``two_product_presplit``: a * b exactly as a two-component expansion;
* ``two_two_diff``: (a1 + a0) - (b1 + b0) as a four-component expansion;
* ``product_diff``: a*b - c*d as a 4-array expansion;
* ``expansion_sum(e, elen, f, flen, h) -> hlen``: h = e + f (``fast_expansion_sum_zeroelim``);
* ``scale_expansion(e, elen, b, h) -> hlen``: h = b * e (``scale_expansion_zeroelim``);
* ``negate_expansion(e, elen)``, ``expansion_estimate(e, elen)``, ``expansion_sign(e, elen)``.

Conventions: ``orient2d(a, b, c) > 0`` when a, b, c are counter-clockwise; ``incircle(a, b, c, d) > 0``
when d lies inside the circle through counter-clockwise a, b, c. Both return a float whose sign is exact
(the magnitude is an approximation of the determinant). ``orient2d`` and ``incircle`` are inlined into
numba callers (only their floating-point filter; the exact stages stay calls).

Numba's on-disk cache keys a compiled function by its own source file only: after changing the code of
this module, touch the modules whose numba functions call it, or their caches keep the old code.
"""
from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "EPSILON", "SPLITTER", "CCW_ERRBOUND_A", "ICC_ERRBOUND_A", "O3D_ERRBOUND_A", "ISP_ERRBOUND_A",
    "two_sum", "fast_two_sum", "two_diff", "split", "two_product", "two_product_presplit", "two_two_diff",
    "product_diff", "expansion_sum", "scale_expansion", "negate_expansion", "expansion_estimate",
    "expansion_sign", "orient2d", "orient2d_exact", "incircle", "incircle_exact",
]

EPSILON = 2.0 ** -53            # half an ulp of 1: the unit roundoff of round-to-nearest doubles
SPLITTER = 2.0 ** 27 + 1.0       # Dekker's splitter for 53-bit mantissas
CCW_ERRBOUND_A = (3.0 + 16.0 * EPSILON) * EPSILON
ICC_ERRBOUND_A = (10.0 + 96.0 * EPSILON) * EPSILON
O3D_ERRBOUND_A = (7.0 + 56.0 * EPSILON) * EPSILON
ISP_ERRBOUND_A = (16.0 + 224.0 * EPSILON) * EPSILON


# ----------------------------------------------------------------------------- error-free transformations


@njit(cache=True, inline="always")
def two_sum(a, b):
    """(x, y) with x = fl(a + b) and x + y = a + b exactly."""
    x = a + b
    bvirt = x - a
    avirt = x - bvirt
    return x, (a - avirt) + (b - bvirt)


@njit(cache=True, inline="always")
def fast_two_sum(a, b):
    """(x, y) with x = fl(a + b), x + y = a + b exactly; requires |a| >= |b| (or a = 0)."""
    x = a + b
    return x, b - (x - a)


@njit(cache=True, inline="always")
def two_diff(a, b):
    """(x, y) with x = fl(a - b) and x + y = a - b exactly."""
    x = a - b
    bvirt = a - x
    avirt = x + bvirt
    return x, (a - avirt) + (bvirt - b)


@njit(cache=True, inline="always")
def split(a):
    """(hi, lo): a = hi + lo, each with at most 26 significant bits (Dekker)."""
    c = SPLITTER * a
    abig = c - a
    hi = c - abig
    return hi, a - hi


@njit(cache=True, inline="always")
def two_product_presplit(a, b, bhi, blo):
    """two_product(a, b) with b already split into (bhi, blo)."""
    x = a * b
    ahi, alo = split(a)
    err1 = x - ahi * bhi
    err2 = err1 - alo * bhi
    err3 = err2 - ahi * blo
    return x, alo * blo - err3


@njit(cache=True, inline="always")
def two_product(a, b):
    """(x, y) with x = fl(a * b) and x + y = a * b exactly."""
    x = a * b
    ahi, alo = split(a)
    bhi, blo = split(b)
    err1 = x - ahi * bhi
    err2 = err1 - alo * bhi
    err3 = err2 - ahi * blo
    return x, alo * blo - err3


@njit(cache=True, inline="always")
def two_two_diff(a1, a0, b1, b0):
    """(x0, x1, x2, x3), least significant first: the expansion of (a1 + a0) - (b1 + b0)."""
    i, x0 = two_diff(a0, b0)
    j, k = two_sum(a1, i)
    i, x1 = two_diff(k, b1)
    x3, x2 = two_sum(j, i)
    return x0, x1, x2, x3


@njit(cache=True)
def product_diff(a, b, c, d, out):
    """Write the 4-component expansion of a*b - c*d into ``out[:4]`` (zeros not eliminated); returns 4."""
    p1, p0 = two_product(a, b)
    q1, q0 = two_product(c, d)
    x0, x1, x2, x3 = two_two_diff(p1, p0, q1, q0)
    out[0] = x0
    out[1] = x1
    out[2] = x2
    out[3] = x3
    return 4


# ----------------------------------------------------------------------------- expansion arithmetic


@njit(cache=True)
def expansion_sum(e, elen, f, flen, h):
    """h = e + f (Shewchuk's fast_expansion_sum_zeroelim); returns the length of h (>= 1).

    ``h`` needs room for ``elen + flen`` components and must not alias ``e`` or ``f``.
    """
    enow = e[0]
    fnow = f[0]
    ei = 0
    fi = 0
    if (fnow > enow) == (fnow > -enow):
        q = enow
        ei += 1
        if ei < elen:
            enow = e[ei]
    else:
        q = fnow
        fi += 1
        if fi < flen:
            fnow = f[fi]
    hi = 0
    if ei < elen and fi < flen:
        if (fnow > enow) == (fnow > -enow):
            q, hh = fast_two_sum(enow, q)
            ei += 1
            if ei < elen:
                enow = e[ei]
        else:
            q, hh = fast_two_sum(fnow, q)
            fi += 1
            if fi < flen:
                fnow = f[fi]
        if hh != 0.0:
            h[hi] = hh
            hi += 1
        while ei < elen and fi < flen:
            if (fnow > enow) == (fnow > -enow):
                q, hh = two_sum(q, enow)
                ei += 1
                if ei < elen:
                    enow = e[ei]
            else:
                q, hh = two_sum(q, fnow)
                fi += 1
                if fi < flen:
                    fnow = f[fi]
            if hh != 0.0:
                h[hi] = hh
                hi += 1
    while ei < elen:
        q, hh = two_sum(q, enow)
        ei += 1
        if ei < elen:
            enow = e[ei]
        if hh != 0.0:
            h[hi] = hh
            hi += 1
    while fi < flen:
        q, hh = two_sum(q, fnow)
        fi += 1
        if fi < flen:
            fnow = f[fi]
        if hh != 0.0:
            h[hi] = hh
            hi += 1
    if q != 0.0 or hi == 0:
        h[hi] = q
        hi += 1
    return hi


@njit(cache=True)
def scale_expansion(e, elen, b, h):
    """h = b * e (Shewchuk's scale_expansion_zeroelim); returns the length of h (>= 1).

    ``h`` needs room for ``2 * elen`` components and must not alias ``e``.
    """
    bhi, blo = split(b)
    q, hh = two_product_presplit(e[0], b, bhi, blo)
    hi = 0
    if hh != 0.0:
        h[hi] = hh
        hi += 1
    for ei in range(1, elen):
        p1, p0 = two_product_presplit(e[ei], b, bhi, blo)
        s, hh = two_sum(q, p0)
        if hh != 0.0:
            h[hi] = hh
            hi += 1
        q, hh = fast_two_sum(p1, s)
        if hh != 0.0:
            h[hi] = hh
            hi += 1
    if q != 0.0 or hi == 0:
        h[hi] = q
        hi += 1
    return hi


@njit(cache=True)
def negate_expansion(e, elen):
    """e = -e in place; returns elen."""
    for i in range(elen):
        e[i] = -e[i]
    return elen


@njit(cache=True)
def expansion_estimate(e, elen):
    """The sum of the components: the expansion's value to within one rounding."""
    q = 0.0
    for i in range(elen):
        q += e[i]
    return q


@njit(cache=True)
def expansion_sign(e, elen):
    """-1.0, 0.0 or 1.0: the sign of the expansion (that of its most significant non-zero component)."""
    for i in range(elen - 1, -1, -1):
        if e[i] > 0.0:
            return 1.0
        if e[i] < 0.0:
            return -1.0
    return 0.0


# ----------------------------------------------------------------------------- orient2d


@njit(cache=True, inline="always")
def _small_integers(a, b, c, d, e, f):
    """All six values are integers of magnitude <= 4096 (lattice data: the determinants of such
    differences are exact in double precision)."""
    m = max(max(abs(a), abs(b)), max(max(abs(c), abs(d)), max(abs(e), abs(f))))
    return (m <= 4096.0 and a == np.floor(a) and b == np.floor(b) and c == np.floor(c) and d == np.floor(d)
            and e == np.floor(e) and f == np.floor(f))


@njit(cache=True)
def orient2d_exact(ax, ay, bx, by, cx, cy):
    """The exact orient2d determinant as ``sign * |estimate|`` (the sign exact)."""
    acx, acxt = two_diff(ax, cx)
    bcx, bcxt = two_diff(bx, cx)
    acy, acyt = two_diff(ay, cy)
    bcy, bcyt = two_diff(by, cy)
    if acxt == 0.0 and bcxt == 0.0 and acyt == 0.0 and bcyt == 0.0:
        if _small_integers(acx, acy, bcx, bcy, 0.0, 0.0):
            return acx * bcy - acy * bcx            # integers below 2^12: exact
        # the differences are exact: det = acx * bcy - acy * bcx, exactly
        p1, p0 = two_product(acx, bcy)
        q1, q0 = two_product(acy, bcx)
        x0, x1, x2, x3 = two_two_diff(p1, p0, q1, q0)
        est = x0 + x1 + x2 + x3
        for v in (x3, x2, x1, x0):
            if v != 0.0:
                return abs(est) if v > 0.0 else -abs(est)
        return 0.0
    # untranslated: det = ab + bc + ca with pq = px * qy - qx * py
    buf = np.empty(32)                 # one allocation, cut into views
    t1 = buf[0:4]
    t2 = buf[4:8]
    t3 = buf[8:12]
    s8 = buf[12:20]
    s12 = buf[20:32]
    product_diff(ax, by, bx, ay, t1)
    product_diff(bx, cy, cx, by, t2)
    product_diff(cx, ay, ax, cy, t3)
    n8 = expansion_sum(t1, 4, t2, 4, s8)
    n12 = expansion_sum(s8, n8, t3, 4, s12)
    sg = expansion_sign(s12, n12)
    return sg * abs(expansion_estimate(s12, n12)) if sg != 0.0 else 0.0


@njit(cache=True, inline="always")
def orient2d(ax, ay, bx, by, cx, cy):
    """Twice the signed area of triangle (a, b, c): > 0 counter-clockwise, < 0 clockwise, 0 collinear.

    The sign is exact (adaptive: floating point with an error bound, exact expansions when needed).
    """
    detleft = (ax - cx) * (by - cy)
    detright = (ay - cy) * (bx - cx)
    det = detleft - detright
    if detleft > 0.0:
        if detright <= 0.0:
            return det
        detsum = detleft + detright
    elif detleft < 0.0:
        if detright >= 0.0:
            return det
        detsum = -detleft - detright
    else:
        return det
    errbound = CCW_ERRBOUND_A * detsum
    if det >= errbound or -det >= errbound:
        return det
    return orient2d_exact(ax, ay, bx, by, cx, cy)


# ----------------------------------------------------------------------------- incircle


@njit(cache=True)
def _lift_term(o, olen, px, py, sgn, out, w1, w2, w3):
    """out = sgn * (px^2 + py^2) * o; returns its length (scratch w1 of 2 olen, w2 and w3 of 4 olen,
    out of 8 olen components)."""
    n1 = scale_expansion(o, olen, px, w1)
    nx = scale_expansion(w1, n1, px, w2)
    n1 = scale_expansion(o, olen, py, w1)
    ny = scale_expansion(w1, n1, py, w3)
    n = expansion_sum(w2, nx, w3, ny, out)
    if sgn < 0.0:
        negate_expansion(out, n)
    return n


@njit(cache=True)
def _orient_terms(pq, qr, rp, out, w):
    """out = pq + qr + rp (three 4-component expansions); returns its length."""
    n8 = expansion_sum(pq, 4, qr, 4, w)
    return expansion_sum(w, n8, rp, 4, out)


@njit(cache=True)
def incircle_exact(ax, ay, bx, by, cx, cy, dx, dy):
    """The exact incircle determinant as ``sign * |estimate|`` (the sign exact)."""
    adx, adxt = two_diff(ax, dx)
    bdx, bdxt = two_diff(bx, dx)
    cdx, cdxt = two_diff(cx, dx)
    ady, adyt = two_diff(ay, dy)
    bdy, bdyt = two_diff(by, dy)
    cdy, cdyt = two_diff(cy, dy)
    if adxt == 0.0 and bdxt == 0.0 and cdxt == 0.0 and adyt == 0.0 and bdyt == 0.0 and cdyt == 0.0:
        if _small_integers(adx, ady, bdx, bdy, cdx, cdy):
            # integers below 2^12: every product and sum below is exact in double precision (< 2^53)
            return ((adx * adx + ady * ady) * (bdx * cdy - cdx * bdy)
                    + (bdx * bdx + bdy * bdy) * (cdx * ady - adx * cdy)
                    + (cdx * cdx + cdy * cdy) * (adx * bdy - bdx * ady))
        # exact differences: det = alift * (bc) + blift * (ca) + clift * (ab), pq = pdx * qdy - qdx * pdy
        buf = np.empty(300)            # one allocation, cut into views
        o = buf[0:4]
        w1 = buf[4:12]
        w2 = buf[12:28]
        w3 = buf[28:44]
        ta = buf[44:76]
        tb = buf[76:108]
        tc = buf[108:140]
        s = buf[140:204]
        r = buf[204:300]
        product_diff(bdx, cdy, cdx, bdy, o)
        na = _lift_term(o, 4, adx, ady, 1.0, ta, w1, w2, w3)
        product_diff(cdx, ady, adx, cdy, o)
        nb = _lift_term(o, 4, bdx, bdy, 1.0, tb, w1, w2, w3)
        product_diff(adx, bdy, bdx, ady, o)
        nc = _lift_term(o, 4, cdx, cdy, 1.0, tc, w1, w2, w3)
        ns = expansion_sum(ta, na, tb, nb, s)
        nr = expansion_sum(s, ns, tc, nc, r)
        sg = expansion_sign(r, nr)
        return sg * abs(expansion_estimate(r, nr)) if sg != 0.0 else 0.0
    # untranslated 4x4 lifted determinant, expanded along the lift column:
    # incircle = la*O(bcd) - lb*O(acd) + lc*O(abd) - ld*O(abc) with O(pqr) = pq + qr + rp
    buf = np.empty(1308)               # one allocation, cut into views
    ab = buf[0:4]
    bc = buf[4:8]
    cd = buf[8:12]
    da = buf[12:16]
    ac = buf[16:20]
    bd = buf[20:24]
    product_diff(ax, by, bx, ay, ab)
    product_diff(bx, cy, cx, by, bc)
    product_diff(cx, dy, dx, cy, cd)
    product_diff(dx, ay, ax, dy, da)
    product_diff(ax, cy, cx, ay, ac)
    product_diff(bx, dy, dx, by, bd)
    o = buf[24:36]
    w = buf[36:44]
    w1 = buf[44:68]
    w2 = buf[68:116]
    w3 = buf[116:164]
    t1 = buf[164:260]
    t2 = buf[260:356]
    s1 = buf[356:548]
    s2 = buf[548:740]
    r = buf[740:1124]
    # O(bcd) = bc + cd + db = bc + cd - bd
    negate_expansion(bd, 4)
    no = _orient_terms(bc, cd, bd, o, w)
    n1 = _lift_term(o, no, ax, ay, 1.0, t1, w1, w2, w3)
    negate_expansion(bd, 4)
    # O(acd) = ac + cd + da
    no = _orient_terms(ac, cd, da, o, w)
    n2 = _lift_term(o, no, bx, by, -1.0, t2, w1, w2, w3)
    ns1 = expansion_sum(t1, n1, t2, n2, s1)
    # O(abd) = ab + bd + da
    no = _orient_terms(ab, bd, da, o, w)
    n1 = _lift_term(o, no, cx, cy, 1.0, t1, w1, w2, w3)
    # O(abc) = ab + bc + ca = ab + bc - ac
    negate_expansion(ac, 4)
    no = _orient_terms(ab, bc, ac, o, w)
    n2 = _lift_term(o, no, dx, dy, -1.0, t2, w1, w2, w3)
    ns2 = expansion_sum(t1, n1, t2, n2, s2)
    nr = expansion_sum(s1, ns1, s2, ns2, r)
    sg = expansion_sign(r, nr)
    return sg * abs(expansion_estimate(r, nr)) if sg != 0.0 else 0.0


@njit(cache=True, inline="always")
def incircle(ax, ay, bx, by, cx, cy, dx, dy):
    """> 0 when d lies inside the circle through counter-clockwise a, b, c; < 0 outside; 0 on it.

    The sign is exact (adaptive: floating point with an error bound, exact expansions when needed).
    """
    adx = ax - dx
    bdx = bx - dx
    cdx = cx - dx
    ady = ay - dy
    bdy = by - dy
    cdy = cy - dy
    bdxcdy = bdx * cdy
    cdxbdy = cdx * bdy
    alift = adx * adx + ady * ady
    cdxady = cdx * ady
    adxcdy = adx * cdy
    blift = bdx * bdx + bdy * bdy
    adxbdy = adx * bdy
    bdxady = bdx * ady
    clift = cdx * cdx + cdy * cdy
    det = alift * (bdxcdy - cdxbdy) + blift * (cdxady - adxcdy) + clift * (adxbdy - bdxady)
    permanent = ((abs(bdxcdy) + abs(cdxbdy)) * alift + (abs(cdxady) + abs(adxcdy)) * blift
                 + (abs(adxbdy) + abs(bdxady)) * clift)
    errbound = ICC_ERRBOUND_A * permanent
    if det > errbound or -det > errbound:
        return det
    return incircle_exact(ax, ay, bx, by, cx, cy, dx, dy)

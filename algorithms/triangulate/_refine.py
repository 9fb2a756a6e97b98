"""numba kernels of the quality triangulation: a mutable constrained triangulation, Bowyer-Watson insertion
that never crosses constrained edges, segment recovery by splitting, flood fills and Delaunay refinement
(Ruppert / Chew / Shewchuk with Üngör's off-centres and concentric-shell segment splitting).

State (arrays owned by the caller, grown there when a kernel returns ``NEED_SPACE`` / ``NEED_HEAP``):

* ``P`` (capP, 2) float64 points; ``PT`` (capP,) int8 kind (0 input, 1 on a segment, 2 free Steiner);
  ``PS`` (capP,) int32 input segment of a kind-1 point (-1 none);
* ``T`` (capT, 3) int32 counter-clockwise triangles; ``N`` neighbours (``N[t, j]`` across the edge opposite
  vertex j, -1 none); ``C`` constrained subsegment + 1 on that edge (0: unconstrained);
  ``TA`` (capT,) float64 area bound; ``TR`` (capT,) float64 region attribute;
* ``SA`` (capS, 2) int32 subsegment endpoints, ``SO`` (capS,) int32 input segment (-1: hull edge),
  ``ST`` (capS,) int32 a triangle having the subsegment as an edge (-1: dead);
* ``VT`` (capP,) int32 a triangle incident to each point;
* ``cnt`` int64 [n_points, n_triangles, n_subsegments, Steiner attempts, attempts beyond a segment,
  attempts encroaching a segment, 0, 0].

Edge j of triangle t runs from ``T[t, (j + 1) % 3]`` to ``T[t, (j + 2) % 3]``.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from splatview.algorithms.triangulate._predicates import incircle as _incircle_xy
from splatview.algorithms.triangulate._predicates import orient2d as _orient_xy

DONE = 0
NEED_SPACE = 1
CAP_REACHED = 2
BUDGET = 3
FAILED = 4
NEED_HEAP = 5
MAX_TRIES = 64
CAVITY_MAX = 1 << 16   # triangles one insertion may replace
QUEUE_BUCKETS = 8192   # bad-triangle queue: buckets of shortest edge, the last one for forced splits


@njit(cache=True, inline="always")
def _orient(P, a, b, c):
    return _orient_xy(P[a, 0], P[a, 1], P[b, 0], P[b, 1], P[c, 0], P[c, 1])


@njit(cache=True, inline="always")
def _incircle(P, a, b, c, d):
    return _incircle_xy(P[a, 0], P[a, 1], P[b, 0], P[b, 1], P[c, 0], P[c, 1], P[d, 0], P[d, 1])


@njit(cache=True, inline="always")
def locate(P, T, N, C, t, p, stop_at_segments, maxsteps):
    """Walk from triangle t toward point p. Returns (t, -1) when found; (-1, s) when blocked by subsegment s
    (stop_at_segments); (-2, -1) when the walk leaves the triangulation or does not end."""
    steps = 0
    while steps < maxsteps:
        steps += 1
        moved = False
        for jj in range(3):
            j = (jj + steps) % 3
            u = T[t, (j + 1) % 3]
            v = T[t, (j + 2) % 3]
            if _orient(P, u, v, p) < 0:
                if stop_at_segments and C[t, j] != 0:
                    return -1, C[t, j] - 1
                o = N[t, j]
                if o < 0:
                    return -2, -1
                t = o
                moved = True
                break
        if not moved:
            return t, -1
    return -2, -1


@njit(cache=True)
def locate_brute(P, T, nt, p):
    for t in range(nt):
        if T[t, 0] < 0:
            continue
        if _orient(P, T[t, 0], T[t, 1], p) >= 0 and _orient(P, T[t, 1], T[t, 2], p) >= 0 and \
                _orient(P, T[t, 2], T[t, 0], p) >= 0:
            return t
    return -1


@njit(cache=True)
def insert(P, T, N, C, TA, TR, SA, SO, ST, VT, cnt,
           mark, cav, bd, bf, vm, newt, stk, wcnt,
           es, ein, ecnt, p, seed, split_s, check_enc, lens2):
    """Insert point p (already in P) by Bowyer-Watson from triangle ``seed`` (which contains it). With
    ``split_s >= 0`` p splits that subsegment (``seed`` is a triangle on it). Returns the number of new
    triangles (listed in ``newt``), -2 when ``check_enc`` and p encroaches a subsegment on the cavity
    boundary (those are queued, nothing changed), -3 when the cavity is not star-shaped or larger than
    the scratch arrays (nothing changed), -4 when the triangle arrays are full (nothing changed)."""
    capT = T.shape[0]
    kmax = cav.shape[0]
    bu = bd[0]
    bv = bd[1]
    bn = bd[2]
    bnb = bd[3]
    bc = bd[4]
    bt = bd[5]
    breg = bf[0]
    barea = bf[1]
    vm1 = vm[0]
    vs1 = vm[1]
    vm2 = vm[2]
    vs2 = vm[3]
    wcnt[0] += 1
    stamp = wcnt[0]
    k = 0
    top = 0
    mark[seed] = stamp
    cav[k] = seed
    k += 1
    stk[top] = seed
    top += 1
    if split_s >= 0:
        for j in range(3):
            if C[seed, j] == split_s + 1:
                o = N[seed, j]
                if o >= 0:
                    mark[o] = stamp
                    cav[k] = o
                    k += 1
                    stk[top] = o
                    top += 1
    while top > 0:
        top -= 1
        t = stk[top]
        for j in range(3):
            if C[t, j] != 0:
                continue
            o = N[t, j]
            if o < 0 or mark[o] == stamp:
                continue
            if _incircle(P, T[o, 0], T[o, 1], T[o, 2], p) > 0:
                if k >= kmax:
                    return -3
                mark[o] = stamp
                cav[k] = o
                k += 1
                stk[top] = o
                top += 1
    nb = 0
    for ci in range(k):
        t = cav[ci]
        for j in range(3):
            o = N[t, j]
            if o >= 0 and mark[o] == stamp:
                continue
            if split_s >= 0 and C[t, j] == split_s + 1:
                continue
            u = T[t, (j + 1) % 3]
            v = T[t, (j + 2) % 3]
            bu[nb] = u
            bv[nb] = v
            bn[nb] = o
            bc[nb] = C[t, j]
            bt[nb] = t
            bnb[nb] = -1
            if o >= 0:
                for jj in range(3):
                    if N[o, jj] == t:
                        bnb[nb] = jj
            nb += 1
    if check_enc:
        enc = False
        for i in range(nb):
            if bc[i] > 0:
                s = bc[i] - 1
                if _encroaches(P, SA[s, 0], SA[s, 1], p, lens2):
                    enc = True
                    if ein[s] == 0:
                        es[ecnt[0]] = s
                        ecnt[0] += 1
                    ein[s] = 2
        if enc:
            return -2
    for i in range(nb):
        if _orient(P, bu[i], bv[i], p) <= 0:
            return -3
    nt = cnt[1]
    if nt + nb - k > capT:
        return -4
    for i in range(nb):
        newt[i] = cav[i] if i < k else nt + (i - k)
    if nb > k:
        cnt[1] = nt + nb - k
    for i in range(nb):
        vs1[bu[i]] = stamp
        vm1[bu[i]] = i
        vs2[bv[i]] = stamp
        vm2[bv[i]] = i
    for i in range(nb):
        breg[i] = TR[bt[i]]
        barea[i] = TA[bt[i]]
    for i in range(nb):
        ti = newt[i]
        u = bu[i]
        v = bv[i]
        T[ti, 0] = u
        T[ti, 1] = v
        T[ti, 2] = p
        N[ti, 2] = bn[i]
        C[ti, 2] = bc[i]
        if bn[i] >= 0:
            N[bn[i], bnb[i]] = ti
        if bc[i] > 0:
            ST[bc[i] - 1] = ti
        N[ti, 0] = newt[vm1[v]] if vs1[v] == stamp else -1
        N[ti, 1] = newt[vm2[u]] if vs2[u] == stamp else -1
        C[ti, 0] = 0
        C[ti, 1] = 0
        TR[ti] = breg[i]
        TA[ti] = barea[i]
        VT[u] = ti
        VT[v] = ti
        VT[p] = ti
    if split_s >= 0:
        a = SA[split_s, 0]
        b = SA[split_s, 1]
        s2 = cnt[2]
        cnt[2] += 1
        SA[split_s, 1] = p
        SA[s2, 0] = p
        SA[s2, 1] = b
        SO[s2] = SO[split_s]
        for i in range(nb):
            ti = newt[i]
            if bv[i] == a:
                C[ti, 0] = split_s + 1
                ST[split_s] = ti
            elif bv[i] == b:
                C[ti, 0] = s2 + 1
                ST[s2] = ti
            if bu[i] == a:
                C[ti, 1] = split_s + 1
                ST[split_s] = ti
            elif bu[i] == b:
                C[ti, 1] = s2 + 1
                ST[s2] = ti
    return nb


@njit(cache=True, inline="always")
def _encroaches(P, a, b, v, lens2):
    """v inside the diametral circle of a-b (lens2 = 0), or inside its diametral lens: the apex angle at v
    at least 180° - 2 * min_angle, where lens2 = (2 cos^2(min_angle) - 1)^2 (Triangle's default test)."""
    ux = P[a, 0] - P[v, 0]
    uy = P[a, 1] - P[v, 1]
    wx = P[b, 0] - P[v, 0]
    wy = P[b, 1] - P[v, 1]
    d = ux * wx + uy * wy
    if d >= 0:
        return False
    return d * d >= lens2 * (ux * ux + uy * uy) * (wx * wx + wy * wy)


@njit(cache=True, inline="always")
def _edge_index(C, t, s):
    for j in range(3):
        if C[t, j] == s + 1:
            return j
    return -1


@njit(cache=True, inline="always")
def encroached(P, T, N, C, SA, ST, s, lens2):
    """True when the apex of a triangle on subsegment s encroaches it (see ``_encroaches``)."""
    t = ST[s]
    if t < 0:
        return False
    a = SA[s, 0]
    b = SA[s, 1]
    j = _edge_index(C, t, s)
    if j < 0:
        return False
    for side in range(2):
        if side == 1:
            o = N[t, j]
            if o < 0:
                break
            jo = -1
            for jj in range(3):
                if N[o, jj] == t:
                    jo = jj
            if jo < 0:
                break
            t = o
            j = jo
        if _encroaches(P, a, b, T[t, j], lens2):
            return True
    return False


@njit(cache=True, inline="always")
def _shell_fraction(length, from_b):
    """Where a concentric-shell split cuts a segment of this length, as a fraction from its end a: at the
    power of two (in [length / 3, length / 1.5]) from the end at the sharp corner — a, or b when from_b."""
    pw = 1.0
    while length > 3.0 * pw:
        pw *= 2.0
    while length < 1.5 * pw:
        pw *= 0.5
    f = pw / length
    return 1.0 - f if from_b else f


@njit(cache=True)
def split_point(P, T, N, C, SA, ST, s, shells):
    """Where subsegment s is split: its midpoint, or with ``shells`` a power-of-two distance from the end
    where it meets another segment (Ruppert's concentric shells), when exactly one end does."""
    a = SA[s, 0]
    b = SA[s, 1]
    ax = P[a, 0]
    ay = P[a, 1]
    dx = P[b, 0] - ax
    dy = P[b, 1] - ay
    f = 0.5
    if shells:
        acute_a = False
        acute_b = False
        t = ST[s]
        j = _edge_index(C, t, s)
        for side in range(2):
            if side == 1:
                o = N[t, j]
                if o < 0:
                    break
                jo = -1
                for jj in range(3):
                    if N[o, jj] == t:
                        jo = jj
                t = o
                j = jo
                if j < 0:
                    break
            # the vertex T[j+1] has the edge opposite j+2 at it, T[j+2] the edge opposite j+1
            v1 = T[t, (j + 1) % 3]
            c1 = C[t, (j + 2) % 3] > 0
            c2 = C[t, (j + 1) % 3] > 0
            if v1 == a:
                acute_a = acute_a or c1
                acute_b = acute_b or c2
            else:
                acute_b = acute_b or c1
                acute_a = acute_a or c2
        if acute_a != acute_b:
            f = _shell_fraction(np.sqrt(dx * dx + dy * dy), acute_b)
    return ax + f * dx, ay + f * dy


@njit(cache=True, inline="always")
def tri_key(P, T, C, PT, PS, ISA, TA, t, cos2):
    """Badness of triangle t: -1 when good, else its priority bucket: shorter shortest edges first, buckets a
    factor sqrt(2) of squared length apart (Triangle's queue order)."""
    i0 = T[t, 0]
    i1 = T[t, 1]
    i2 = T[t, 2]
    e0x = P[i2, 0] - P[i1, 0]
    e0y = P[i2, 1] - P[i1, 1]
    e1x = P[i0, 0] - P[i2, 0]
    e1y = P[i0, 1] - P[i2, 1]
    e2x = P[i1, 0] - P[i0, 0]
    e2y = P[i1, 1] - P[i0, 1]
    l0 = e0x * e0x + e0y * e0y
    l1 = e1x * e1x + e1y * e1y
    l2 = e2x * e2x + e2y * e2y
    area = 0.5 * (e2x * (-e1y) - e2y * (-e1x))
    if l0 <= l1 and l0 <= l2:
        m = 0
        d = -(e1x * e2x + e1y * e2y)
        la = l1
        lb = l2
    elif l1 <= l2:
        m = 1
        d = -(e2x * e0x + e2y * e0y)
        la = l2
        lb = l0
    else:
        m = 2
        d = -(e0x * e1x + e0y * e1y)
        la = l0
        lb = l1
    key = min(max(0.0, np.floor(-2.0 * np.log2(min(l0, min(l1, l2)))) + 4096.0), QUEUE_BUCKETS - 2.0)
    if area > TA[t]:
        return key
    if not (d > 0 and d * d > cos2 * la * lb):
        return -1.0
    # Miller, Pav and Walkington: leave a skinny triangle whose shortest edge joins two points of different
    # segments that meet at a vertex, at equal distances from it (concentric shells), as it is
    b1 = T[t, (m + 1) % 3]
    b2 = T[t, (m + 2) % 3]
    if C[t, m] == 0 and PT[b1] == 1 and PT[b2] == 1 and PS[b1] != PS[b2] and PS[b1] >= 0 and PS[b2] >= 0:
        s1 = PS[b1]
        s2 = PS[b2]
        jv = -1
        if ISA[s1, 0] == ISA[s2, 0] or ISA[s1, 0] == ISA[s2, 1]:
            jv = ISA[s1, 0]
        elif ISA[s1, 1] == ISA[s2, 0] or ISA[s1, 1] == ISA[s2, 1]:
            jv = ISA[s1, 1]
        if jv >= 0:
            d1 = (P[b1, 0] - P[jv, 0]) ** 2 + (P[b1, 1] - P[jv, 1]) ** 2
            d2 = (P[b2, 0] - P[jv, 0]) ** 2 + (P[b2, 1] - P[jv, 1]) ** 2
            if d1 < 1.001 * d2 and d1 > 0.999 * d2:
                return -1.0
    return key


@njit(cache=True, inline="always")
def _steiner_location(P, T, t, offc):
    """Circumcentre of triangle t, or Üngör's off-centre when that is nearer its shortest edge."""
    i0 = T[t, 0]
    i1 = T[t, 1]
    i2 = T[t, 2]
    ox = P[i0, 0]
    oy = P[i0, 1]
    bx = P[i1, 0] - ox
    by = P[i1, 1] - oy
    cx = P[i2, 0] - ox
    cy = P[i2, 1] - oy
    den = 2.0 * (bx * cy - by * cx)
    bb = bx * bx + by * by
    cc = cx * cx + cy * cy
    ux = (cy * bb - by * cc) / den
    uy = (bx * cc - cx * bb) / den
    if offc > 0:
        l2 = bb                       # edge 0 -> 1
        l0 = (cx - bx) ** 2 + (cy - by) ** 2  # edge 1 -> 2
        l1 = cc                       # edge 2 -> 0
        if l2 <= l0 and l2 <= l1:
            px, py, qx, qy = 0.0, 0.0, bx, by
        elif l0 <= l1:
            px, py, qx, qy = bx, by, cx, cy
        else:
            px, py, qx, qy = cx, cy, 0.0, 0.0
        ex = qx - px
        ey = qy - py
        mx = px + 0.5 * ex
        my = py + 0.5 * ey
        fx = mx - offc * ey
        fy = my + offc * ex
        if (fx - mx) ** 2 + (fy - my) ** 2 < (ux - mx) ** 2 + (uy - my) ** 2:
            ux = fx
            uy = fy
    return ox + ux, oy + uy


@njit(cache=True, inline="always")
def _q_push(hq, he, hcnt, qb, t, a, b, c):
    """Append triangle t (vertices a, b, c) to bucket qb of the queue (the caller ensured room)."""
    i = hcnt[0]
    hcnt[0] += 1
    he[i, 0] = t
    he[i, 1] = a
    he[i, 2] = b
    he[i, 3] = c
    he[i, 4] = -1
    he[i, 5] = qb
    if hq[qb, 1] >= 0:
        he[hq[qb, 1], 4] = i
    else:
        hq[qb, 0] = i
    hq[qb, 1] = i
    if qb > hcnt[1]:
        hcnt[1] = qb


@njit(cache=True, inline="always")
def _q_pop(hq, he, hcnt):
    """The entry at the head of the highest non-empty bucket (removed), or -1 when the queue is empty."""
    qb = hcnt[1]
    while qb >= 0 and hq[qb, 0] < 0:
        qb -= 1
    hcnt[1] = qb
    if qb < 0:
        return -1
    i = hq[qb, 0]
    hq[qb, 0] = he[i, 4]
    if hq[qb, 0] < 0:
        hq[qb, 1] = -1
    return i


@njit(cache=True)
def _q_room(hq, he, hcnt, T, need):
    """Make room for ``need`` more entries by dropping stale ones (order kept); False when that fails."""
    cap = he.shape[0]
    if hcnt[0] + need <= cap:
        return True
    keep = np.empty((hcnt[0], 6), np.int32)
    n = 0
    for qb in range(hq.shape[0]):
        i = hq[qb, 0]
        while i >= 0:
            t = he[i, 0]
            if T[t, 0] == he[i, 1] and T[t, 1] == he[i, 2] and T[t, 2] == he[i, 3]:
                keep[n] = he[i]
                n += 1
            i = he[i, 4]
        hq[qb, 0] = -1
        hq[qb, 1] = -1
    hcnt[0] = 0
    hcnt[1] = -1
    for k in range(n):
        _q_push(hq, he, hcnt, keep[k, 5], keep[k, 0], keep[k, 1], keep[k, 2], keep[k, 3])
    return hcnt[0] + need <= cap


@njit(cache=True)
def scratch(capP, capT):
    m = min(capT, CAVITY_MAX)
    mark = np.zeros(capT, np.int32)
    cav = np.empty(m, np.int32)
    bd = np.empty((6, m + 2), np.int32)  # boundary: u, v, outer neighbour, back index, constraint, owner
    bf = np.empty((2, m + 2))                 # the owner's region attribute and area bound
    vm = np.zeros((4, capP), np.int32)        # boundary edge starting / ending at a vertex, with stamps
    newt = np.empty(m + 2, np.int32)
    stk = np.empty(m + 2, np.int32)
    return mark, cav, bd, bf, vm, newt, stk


@njit(cache=True)
def _find_edge(T, N, VT, a, b):
    """(t, j): a triangle with edge a-b in either direction (edge opposite its vertex j), or (-1, -1)."""
    t0 = VT[a]
    for direction in range(2):
        t = t0
        for _ in range(100000):
            i = 0
            for q in range(3):
                if T[t, q] == a:
                    i = q
            if T[t, (i + 1) % 3] == b:
                return t, (i + 2) % 3
            if T[t, (i + 2) % 3] == b:
                return t, (i + 1) % 3
            t = N[t, (i + 1) % 3] if direction == 0 else N[t, (i + 2) % 3]
            if t < 0 or t == t0:
                break
        if t == t0:
            break
    return -1, -1


@njit(cache=True)
def recover(P, T, N, C, TA, TR, SA, SO, ST, VT, PT, PS, cnt, pa, pb, po, npend, deg):
    """Make every pending segment (pa, pb, po: endpoints and input segment; npend of them) a union of
    constrained edges, splitting missing ones at their midpoint (or a concentric shell when exactly one end
    is an input vertex where segments meet). Returns (status, count still pending)."""
    capP = P.shape[0]
    capS = SA.shape[0]
    mark, cav, bd, bf, vm, newt, stk = scratch(capP, T.shape[0])
    wcnt = np.zeros(1, np.int64)
    es = np.empty(1, np.int32)
    ein = np.zeros(capS, np.int8)
    ecnt = np.zeros(1, np.int64)
    maxsteps = 10 * cnt[1] + 100
    while npend > 0:
        npend -= 1
        a = pa[npend]
        b = pb[npend]
        o = po[npend]
        t, j = _find_edge(T, N, VT, a, b)
        if t >= 0:
            if cnt[2] >= capS:
                return NEED_SPACE, npend + 1
            s = cnt[2]
            cnt[2] += 1
            SA[s, 0] = a
            SA[s, 1] = b
            SO[s] = o
            ST[s] = t
            C[t, j] = s + 1
            n = N[t, j]
            if n >= 0:
                for jj in range(3):
                    if N[n, jj] == t:
                        C[n, jj] = s + 1
            continue
        if cnt[0] >= capP or npend + 2 > pa.shape[0]:
            return NEED_SPACE, npend + 1
        dx = P[b, 0] - P[a, 0]
        dy = P[b, 1] - P[a, 1]
        f = 0.5
        ea = PT[a] == 0 and deg[a] >= 2
        eb = PT[b] == 0 and deg[b] >= 2
        if ea != eb:
            f = _shell_fraction(np.sqrt(dx * dx + dy * dy), eb)
        p = cnt[0]
        P[p, 0] = P[a, 0] + f * dx
        P[p, 1] = P[a, 1] + f * dy
        if (P[p, 0] == P[a, 0] and P[p, 1] == P[a, 1]) or (P[p, 0] == P[b, 0] and P[p, 1] == P[b, 1]):
            return FAILED, npend + 1
        t, _s = locate(P, T, N, C, VT[a], p, True, maxsteps)
        if t < 0:
            t = locate_brute(P, T, cnt[1], p)
            if t < 0:
                return FAILED, npend + 1
        r = insert(P, T, N, C, TA, TR, SA, SO, ST, VT, cnt, mark, cav, bd, bf, vm, newt, stk, wcnt,
                   es, ein, ecnt, p, t, -1, False, 0.0)
        if r == -4:
            return NEED_SPACE, npend + 1
        if r < 0:
            return FAILED, npend + 1
        cnt[0] += 1
        PT[p] = 1
        PS[p] = o
        pa[npend] = a
        pb[npend] = p
        po[npend] = o
        pa[npend + 1] = p
        pb[npend + 1] = b
        po[npend + 1] = o
        npend += 2
    return DONE, 0


@njit(cache=True)
def flood(T, N, C, nt, seeds, label, value):
    """Set ``label`` to ``value`` on the triangles reachable from ``seeds`` without crossing a constrained
    edge (a seed already carrying ``value`` is skipped)."""
    stk = np.empty(nt, np.int32)
    for q in range(len(seeds)):
        s = seeds[q]
        if s < 0 or label[s] == value:
            continue
        top = 0
        label[s] = value
        stk[top] = s
        top += 1
        while top > 0:
            top -= 1
            t = stk[top]
            for j in range(3):
                if C[t, j] != 0:
                    continue
                o = N[t, j]
                if o >= 0 and label[o] != value:
                    label[o] = value
                    stk[top] = o
                    top += 1


@njit(cache=True)
def locate_many(P, T, N, C, nt, q):
    """Triangle containing each query point (walking from triangle 0, any edge crossed), -1 outside."""
    m = len(q)
    out = np.full(m, -1, np.int32)
    n0 = P.shape[0]
    Q = np.empty((n0 + 1, 2))
    Q[:n0] = P
    for i in range(m):
        Q[n0, 0] = q[i, 0]
        Q[n0, 1] = q[i, 1]
        t, _s = locate(Q, T, N, C, 0, n0, False, 10 * nt + 100)
        if t == -2:
            t = locate_brute(Q, T, nt, n0)
        out[i] = t
    return out


@njit(cache=True)
def refine(P, T, N, C, TA, TR, SA, SO, ST, VT, PT, PS, cnt, ISA, hq, he, hcnt, es, ein, ecnt,
           cos2, offc, lens2, max_points, budget, rebuild, forced):
    """Delaunay refinement until no subsegment is encroached and no triangle is bad, or ``budget``
    insertions were made (BUDGET), or a capacity is exhausted (NEED_SPACE: grow the mesh arrays and call again,
    the queues are intact; NEED_HEAP: the bad-triangle queue is full, call again with a larger one and rebuild), or
    ``max_points`` points exist (CAP_REACHED). ``forced`` lists triangles to split whatever their shape.
    Returns (status, insertions made)."""
    capP = P.shape[0]
    capS = SA.shape[0]
    mark, cav, bd, bf, vm, newt, stk = scratch(capP, T.shape[0])
    wcnt = np.zeros(1, np.int64)
    tries = np.zeros(T.shape[0], np.int32)     # rejected attempts per triangle: a safety net against cycles
    if rebuild:
        hcnt[0] = 0
        hcnt[1] = -1
        hq[:, :] = -1
        ecnt[0] = 0
        ein[:] = 0
        for s in range(cnt[2]):
            if encroached(P, T, N, C, SA, ST, s, lens2):
                es[ecnt[0]] = s
                ecnt[0] += 1
                ein[s] = 1
        for t in range(cnt[1]):
            key = tri_key(P, T, C, PT, PS, ISA, TA, t, cos2)
            if key >= 0:
                if not _q_room(hq, he, hcnt, T, 1):
                    return NEED_HEAP, 0
                _q_push(hq, he, hcnt, int(key), t, T[t, 0], T[t, 1], T[t, 2])
        for q in range(len(forced)):
            t = forced[q]
            if not _q_room(hq, he, hcnt, T, 1):
                return NEED_HEAP, 0
            _q_push(hq, he, hcnt, QUEUE_BUCKETS - 1, t, T[t, 0], T[t, 1], T[t, 2])
    done = 0
    while True:
        if done >= budget:
            return BUDGET, done
        if ecnt[0] > 0:
            ecnt[0] -= 1
            s = es[ecnt[0]]
            forced_split = ein[s] == 2
            ein[s] = 0
            if ST[s] < 0:
                continue
            if not (forced_split or encroached(P, T, N, C, SA, ST, s, lens2)):
                continue
            if cnt[0] >= max_points:
                return CAP_REACHED, done
            if cnt[0] >= capP or cnt[2] >= capS:
                return NEED_SPACE, done
            p = cnt[0]
            x, y = split_point(P, T, N, C, SA, ST, s, True)
            P[p, 0] = x
            P[p, 1] = y
            a = SA[s, 0]
            b = SA[s, 1]
            if (x == P[a, 0] and y == P[a, 1]) or (x == P[b, 0] and y == P[b, 1]):
                continue          # too short to split in floating point
            r = insert(P, T, N, C, TA, TR, SA, SO, ST, VT, cnt, mark, cav, bd, bf, vm, newt, stk, wcnt,
                       es, ein, ecnt, p, ST[s], s, False, lens2)
            if r == -4:
                ein[s] = 1
                es[ecnt[0]] = s
                ecnt[0] += 1
                return NEED_SPACE, done
            if r < 0:
                continue
            cnt[0] += 1
            PT[p] = 1
            PS[p] = SO[s]
            done += 1
        else:
            qi = _q_pop(hq, he, hcnt)
            if qi < 0:
                return DONE, done
            t = he[qi, 0]
            a = he[qi, 1]
            b = he[qi, 2]
            c = he[qi, 3]
            qb = he[qi, 5]
            if not (T[t, 0] == a and T[t, 1] == b and T[t, 2] == c):
                continue
            x, y = _steiner_location(P, T, t, offc)
            if cnt[0] >= max_points:
                return CAP_REACHED, done
            if cnt[0] >= capP:
                if not _q_room(hq, he, hcnt, T, 1):
                    return NEED_HEAP, done
                _q_push(hq, he, hcnt, qb, t, a, b, c)
                return NEED_SPACE, done
            p = cnt[0]
            P[p, 0] = x
            P[p, 1] = y
            if not (np.isfinite(x) and np.isfinite(y)):
                continue
            cnt[3] += 1
            lt, ls = locate(P, T, N, C, t, p, True, 10 * cnt[1] + 100)
            if lt == -1:
                cnt[4] += 1
                if ein[ls] == 0:
                    es[ecnt[0]] = ls
                    ecnt[0] += 1
                ein[ls] = 2
                tries[t] += 1
                if tries[t] <= MAX_TRIES:
                    if not _q_room(hq, he, hcnt, T, 1):
                        return NEED_HEAP, done
                    _q_push(hq, he, hcnt, qb, t, a, b, c)
                continue
            if lt < 0:
                continue
            dup = False
            for q in range(3):
                v = T[lt, q]
                if P[v, 0] == x and P[v, 1] == y:
                    dup = True
            if dup:
                continue
            r = insert(P, T, N, C, TA, TR, SA, SO, ST, VT, cnt, mark, cav, bd, bf, vm, newt, stk, wcnt,
                       es, ein, ecnt, p, lt, -1, True, lens2)
            if r == -2:
                cnt[5] += 1
                tries[t] += 1
                if tries[t] <= MAX_TRIES:
                    if not _q_room(hq, he, hcnt, T, 1):
                        return NEED_HEAP, done
                    _q_push(hq, he, hcnt, qb, t, a, b, c)
                continue
            if r == -4:
                if not _q_room(hq, he, hcnt, T, 1):
                    return NEED_HEAP, done
                _q_push(hq, he, hcnt, qb, t, a, b, c)
                return NEED_SPACE, done
            if r < 0:
                continue
            cnt[0] += 1
            PT[p] = 2
            PS[p] = -1
            done += 1
        # queue what the insertion made
        for i in range(r):
            ti = newt[i]
            tries[ti] = 0
            key = tri_key(P, T, C, PT, PS, ISA, TA, ti, cos2)
            if key >= 0:
                if not _q_room(hq, he, hcnt, T, 1):
                    return NEED_HEAP, done
                _q_push(hq, he, hcnt, int(key), ti, T[ti, 0], T[ti, 1], T[ti, 2])
            for j in range(3):
                if C[ti, j] > 0:
                    s = C[ti, j] - 1
                    if ein[s] == 0 and encroached(P, T, N, C, SA, ST, s, lens2):
                        ein[s] = 1
                        es[ecnt[0]] = s
                        ecnt[0] += 1


@njit(cache=True, inline="always")
def _sgn(x):
    return 1 if x > 0 else (-1 if x < 0 else 0)


@njit(cache=True, inline="always")
def _inside_collinear(P, a, b, c):
    """c (collinear with a-b) strictly between a and b."""
    d1 = (P[c, 0] - P[a, 0]) * (P[b, 0] - P[a, 0]) + (P[c, 1] - P[a, 1]) * (P[b, 1] - P[a, 1])
    d2 = (P[c, 0] - P[b, 0]) * (P[a, 0] - P[b, 0]) + (P[c, 1] - P[b, 1]) * (P[a, 1] - P[b, 1])
    return d1 > 0 and d2 > 0


@njit(cache=True)
def check_segments(P, S):
    """First defect of a PSLG (distinct points, segments of distinct endpoints): (1, i, j) segments i and j
    cross or overlap; (2, i, v) vertex v lies inside segment i; (0, -1, -1) none."""
    n = P.shape[0]
    m = S.shape[0]
    x0 = np.empty(m)
    x1 = np.empty(m)
    for i in range(m):
        x0[i] = min(P[S[i, 0], 0], P[S[i, 1], 0])
        x1[i] = max(P[S[i, 0], 0], P[S[i, 1], 0])
    order = np.argsort(x0)
    for ii in range(m):
        i = order[ii]
        a = S[i, 0]
        b = S[i, 1]
        ylo = min(P[a, 1], P[b, 1])
        yhi = max(P[a, 1], P[b, 1])
        for jj in range(ii + 1, m):
            j = order[jj]
            if x0[j] > x1[i]:
                break
            c = S[j, 0]
            d = S[j, 1]
            if max(P[c, 1], P[d, 1]) < ylo or min(P[c, 1], P[d, 1]) > yhi:
                continue
            o1 = _sgn(_orient(P, a, b, c))
            o2 = _sgn(_orient(P, a, b, d))
            o3 = _sgn(_orient(P, c, d, a))
            o4 = _sgn(_orient(P, c, d, b))
            shared = a == c or a == d or b == c or b == d
            if not shared and o1 * o2 < 0 and o3 * o4 < 0:
                return 1, i, j
            if o1 == 0 and c != a and c != b and _inside_collinear(P, a, b, c):
                return (1, i, j) if (o2 == 0 and shared) else (2, i, c)
            if o2 == 0 and d != a and d != b and _inside_collinear(P, a, b, d):
                return (1, i, j) if (o1 == 0 and shared) else (2, i, d)
            if o3 == 0 and a != c and a != d and _inside_collinear(P, c, d, a):
                return (1, i, j) if (o4 == 0 and shared) else (2, j, a)
            if o4 == 0 and b != c and b != d and _inside_collinear(P, c, d, b):
                return (1, i, j) if (o3 == 0 and shared) else (2, j, b)
    vo = np.argsort(P[:, 0])
    vx = P[vo, 0].copy()
    for i in range(m):
        a = S[i, 0]
        b = S[i, 1]
        ylo = min(P[a, 1], P[b, 1])
        yhi = max(P[a, 1], P[b, 1])
        k = np.searchsorted(vx, x0[i])
        while k < n and vx[k] <= x1[i]:
            v = vo[k]
            k += 1
            if v == a or v == b or P[v, 1] < ylo or P[v, 1] > yhi:
                continue
            if _orient(P, a, b, v) == 0 and _inside_collinear(P, a, b, v):
                return 2, i, v
    return 0, -1, -1


@njit(cache=True)
def insert_points(P, T, N, C, TA, TR, SA, SO, ST, VT, cnt, which):
    """Insert existing points ``which`` (left out of the initial triangulation) by Bowyer-Watson.
    Returns the number that could not be placed."""
    mark, cav, bd, bf, vm, newt, stk = scratch(P.shape[0], T.shape[0])
    wcnt = np.zeros(1, np.int64)
    es = np.empty(1, np.int32)
    ein = np.zeros(1, np.int8)
    ecnt = np.zeros(1, np.int64)
    bad = 0
    for q in range(len(which)):
        p = which[q]
        t = locate_brute(P, T, cnt[1], p)
        if t < 0:
            bad += 1
            continue
        dup = False
        for k in range(3):
            v = T[t, k]
            if P[v, 0] == P[p, 0] and P[v, 1] == P[p, 1]:
                dup = True
        if dup:
            bad += 1
            continue
        r = insert(P, T, N, C, TA, TR, SA, SO, ST, VT, cnt, mark, cav, bd, bf, vm, newt, stk, wcnt,
                   es, ein, ecnt, p, t, -1, False, 0.0)
        if r < 0:
            bad += 1
    return bad


@njit(cache=True)
def measures(P, T, nt, bound):
    """(smallest angle, largest angle (degrees), largest area, triangles with an angle below ``bound``)."""
    cmax = -1.0          # cosine of the smallest angle
    cmin = 1.0           # cosine of the largest angle
    area_max = 0.0
    below = 0
    cb = np.cos(np.radians(bound))
    for t in range(nt):
        hi = -1.0
        for k in range(3):
            o = T[t, k]
            u = T[t, (k + 1) % 3]
            v = T[t, (k + 2) % 3]
            e1x = P[u, 0] - P[o, 0]
            e1y = P[u, 1] - P[o, 1]
            e2x = P[v, 0] - P[o, 0]
            e2y = P[v, 1] - P[o, 1]
            den = np.sqrt(e1x * e1x + e1y * e1y) * np.sqrt(e2x * e2x + e2y * e2y)
            c = (e1x * e2x + e1y * e2y) / den if den > 0 else 1.0
            hi = max(hi, c)
            cmin = min(cmin, c)
            if k == 0:
                area_max = max(area_max, 0.5 * (e1x * e2y - e1y * e2x))
        cmax = max(cmax, hi)
        if hi > cb:
            below += 1
    return (np.degrees(np.arccos(min(1.0, cmax))), np.degrees(np.arccos(max(-1.0, cmin))), area_max, below)


@njit(cache=True)
def left_bad(P, T, C, PT, PS, ISA, TA, nt, cos2):
    """Triangles still failing a bound the refinement was meant to meet (not exempted by the small-angle
    rule): what a dropped insertion or the Steiner cap left behind."""
    n = 0
    for t in range(nt):
        if tri_key(P, T, C, PT, PS, ISA, TA, t, cos2) >= 0:
            n += 1
    return n

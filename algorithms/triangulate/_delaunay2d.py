"""The 2-D Delaunay engine: incremental Bowyer-Watson insertion in numba.

* Spatial order: BRIO (biased randomized insertion order: each point draws a round, half of them the
  last one, a quarter the one before, ...) with the points of each round sorted along a Hilbert curve,
  the curve's direction alternating between rounds so each round starts near where the last one ended.
* Topology: one int32 array ``mesh (T, 6)``: the vertices of triangle t counter-clockwise in columns
  0..2, its neighbour across the edge opposite vertex j in column 3 + j (24 bytes per triangle, read
  together), over the points plus one *ghost vertex* ``g = n``: every hull edge ``u -> v`` (interior on
  its left) carries the ghost triangle ``(v, u, g)``, so the triangulation is a closed sphere of
  ``2 (n + 1) - 4`` triangles and the hull needs no special case (no super-triangle).
* Point location: a visibility walk from the last created triangle with exact ``orient2d``; a walk that
  crosses the hull ends in the ghost triangle of the crossed edge.
* Insertion: the cavity of triangles in conflict with the new point (exact ``incircle > 0``; a ghost
  triangle ``(u, v, g)`` is in conflict when the point lies strictly outside edge ``u v``, or on its
  line strictly between u and v) is found by a breadth-first search from the located triangle and
  replaced by the fan of its boundary edges to the point. Triangle slots of the cavity are reused.
* A point equal to a vertex of the located triangle is a duplicate: it is not inserted and ``dup``
  records its twin.

All predicates are the adaptive exact ones of :mod:`._predicates`, so the result is the exact Delaunay
triangulation of the given doubles (one of them where four or more points are cocircular).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ._predicates import incircle, orient2d

#: status codes of insert_range
OK = 0
ERR_WALK = 1        # the walk did not terminate (never expected: Delaunay walks are acyclic)
ERR_CAVITY = 2      # cavity boundary inconsistent (never expected)


def _hilbert_tables() -> np.ndarray:
    """Hilbert order as a state machine over 2 levels (4 bits) at a time: ``table[state, q]`` for
    ``q = (x1 x0 y1 y0)`` packs the 4-bit digit (low bits) and the next state (bits 4-5). The state is
    (swap, complement) of the coordinates below, as in the classic xy2d loop."""
    table = np.empty((4, 16), np.int64)
    for st in range(4):
        for q in range(16):
            sw, fl = st >> 1, st & 1
            digit = 0
            for lvl in (1, 0):
                bx, by = (q >> (2 + lvl)) & 1, (q >> lvl) & 1
                tx, ty = (by, bx) if sw else (bx, by)
                if fl:
                    tx, ty = tx ^ 1, ty ^ 1
                digit = (digit << 2) | ((3 * tx) ^ ty)
                if ty == 0:
                    if tx == 1:
                        fl ^= 1
                    sw ^= 1
            table[st, q] = digit | (((sw << 1) | fl) << 4)
    return table


HILBERT_TABLE = _hilbert_tables()


@njit(cache=True)
def hilbert_keys(xy, bits):
    """Hilbert-curve index of each point on a 2^bits x 2^bits grid over the bounding box (bits even);
    int64 (N,)."""
    n = xy.shape[0]
    keys = np.empty(n, np.int64)
    if n == 0:
        return keys
    x0 = xy[0, 0]
    x1 = x0
    y0 = xy[0, 1]
    y1 = y0
    for i in range(n):
        x = xy[i, 0]
        y = xy[i, 1]
        x0 = min(x0, x)
        x1 = max(x1, x)
        y0 = min(y0, y)
        y1 = max(y1, y)
    side = max(x1 - x0, y1 - y0)
    m = (1 << bits) - 1
    scale = m / side if side > 0 else 0.0
    table = HILBERT_TABLE
    for i in range(n):
        ix = min(int((xy[i, 0] - x0) * scale), m)
        iy = min(int((xy[i, 1] - y0) * scale), m)
        d = 0
        st = 0
        for sh in range(bits - 2, -1, -2):
            e = table[st, (((ix >> sh) & 3) << 2) | ((iy >> sh) & 3)]
            d = (d << 4) | (e & 15)
            st = e >> 4
        keys[i] = d
    return keys


@njit(cache=True)
def radix_argsort(keys, nbits):
    """Stable argsort of non-negative int64 keys below 2^nbits (LSD radix sort, digits of <= 14 bits)."""
    n = keys.shape[0]
    npass = max(1, (nbits + 13) // 14)
    w = (nbits + npass - 1) // npass
    mask = (1 << w) - 1
    idx = np.arange(n).astype(np.int64)
    tmp = np.empty(n, np.int64)
    k = keys.copy()
    ktmp = np.empty(n, np.int64)
    cnt = np.empty(mask + 2, np.int64)
    for p in range(npass):
        shift = p * w
        cnt[:] = 0
        for i in range(n):
            cnt[((k[i] >> shift) & mask) + 1] += 1
        for d in range(mask + 1):
            cnt[d + 1] += cnt[d]
        for i in range(n):
            d = (k[i] >> shift) & mask
            pos = cnt[d]
            cnt[d] = pos + 1
            tmp[pos] = idx[i]
            ktmp[pos] = k[i]
        idx, tmp = tmp, idx
        k, ktmp = ktmp, k
    return idx


@njit(cache=True)
def insertion_order(xy, seed):
    """BRIO rounds, each sorted along a Hilbert curve (alternating direction); int64 permutation (N,).

    Each point draws its round: the last with probability 1/2, the one before 1/4, ...; rounds of
    fewer than ~256 expected points are merged into the first.
    """
    n = xy.shape[0]
    bits = 4
    while bits < 16 and (1 << (2 * bits)) < 16 * n:
        bits += 2
    h = hilbert_keys(xy, bits)
    nround = 1
    while nround < 30 and (n >> nround) > 256:
        nround += 1
    hmax = (1 << (2 * bits)) - 1
    np.random.seed(seed)
    for i in range(n):
        r = 0
        u = np.random.random()
        while u < 0.5 and r < nround - 1:
            u *= 2.0
            r += 1
        first = nround - 1 - r          # round 0 goes first
        if first % 2 == 1:
            h[i] = (first << (2 * bits)) | (hmax - h[i])
        else:
            h[i] = (first << (2 * bits)) | h[i]
    rb = 0
    while (1 << rb) < nround:
        rb += 1
    return radix_argsort(h, 2 * bits + rb)


@njit(cache=True)
def gather_rows(xy, seq):
    """xy[seq] for a (N, 2) array, C-contiguous."""
    out = np.empty((seq.shape[0], 2))
    for i in range(seq.shape[0]):
        out[i, 0] = xy[seq[i], 0]
        out[i, 1] = xy[seq[i], 1]
    return out


@njit(cache=True)
def find_initial(P):
    """Positions (j, k) such that P[0], P[j], P[k] are not collinear; (-1, -1) when all points coincide,
    (j, -1) when all are collinear."""
    n = P.shape[0]
    j = -1
    for i in range(1, n):
        if P[i, 0] != P[0, 0] or P[i, 1] != P[0, 1]:
            j = i
            break
    if j < 0:
        return -1, -1
    ax = P[0, 0]
    ay = P[0, 1]
    bx = P[j, 0]
    by = P[j, 1]
    for i in range(j + 1, n):
        if orient2d(ax, ay, bx, by, P[i, 0], P[i, 1]) != 0.0:
            return j, i
    return j, -1


@njit(cache=True)
def init_mesh(P, mesh, state):
    """The first triangle (P[0], P[1], P[2], made counter-clockwise) and its three ghost triangles.

    ``mesh[t, 0:3]`` are the vertices of triangle t, ``mesh[t, 3 + j]`` its neighbour opposite vertex j.
    """
    g = P.shape[0]
    a, b, c = 0, 1, 2
    if orient2d(P[0, 0], P[0, 1], P[1, 0], P[1, 1], P[2, 0], P[2, 1]) < 0.0:
        a, b = 1, 0
    # 0: (a, b, c); 1: ghost of edge a->b = (b, a, g); 2: of b->c = (c, b, g); 3: of c->a = (a, c, g)
    rows = ((a, b, c, 2, 3, 1),     # opposite a: edge b-c (ghost 2); opposite b: c-a (3); opposite c: a-b (1)
            (b, a, g, 3, 2, 0),     # opposite b: edge (a, g) -> 3; opposite a: (g, b) -> 2; opposite g -> 0
            (c, b, g, 1, 3, 0),     # opposite c: (b, g) -> 1; opposite b: (g, c) -> 3
            (a, c, g, 2, 1, 0))     # opposite a: (c, g) -> 2; opposite c: (g, a) -> 1
    for t in range(4):
        for j in range(6):
            mesh[t, j] = rows[t][j]
    state[0] = 4      # triangles in use
    state[1] = 0      # last created real triangle


@njit(cache=True, inline="always")
def _in_conflict(P, tri, t, g, px, py):
    # tri: the mesh array (vertices in columns 0..2)
    a = tri[t, 0]
    b = tri[t, 1]
    c = tri[t, 2]
    if a == g:
        u = b
        v = c
    elif b == g:
        u = c
        v = a
    elif c == g:
        u = a
        v = b
    else:
        return incircle(P[a, 0], P[a, 1], P[b, 0], P[b, 1], P[c, 0], P[c, 1], px, py) > 0.0
    ux = P[u, 0]
    uy = P[u, 1]
    vx = P[v, 0]
    vy = P[v, 1]
    o = orient2d(ux, uy, vx, vy, px, py)
    if o > 0.0:
        return True
    if o < 0.0:
        return False
    if ux != vx:
        return (ux < px < vx) or (vx < px < ux)
    return (uy < py < vy) or (vy < py < uy)


@njit(cache=True)
def _grow(a, n):
    b = np.empty(2 * a.shape[0], a.dtype)
    b[:n] = a[:n]
    return b


@njit(cache=True)
def insert_range(P, mesh, mark, vstart, dup, state, lo, hi):
    """Insert points lo..hi-1 of P (in this order); returns a status code (OK when fine).

    ``mesh`` as in :func:`init_mesh`; ``mark[t]`` is 2 i while triangle t is in the cavity of point i,
    2 i + 1 once it was found not in conflict with it. ``state`` = [triangles in use, last created real
    triangle]; ``dup[i]`` is set to the twin of a duplicate point, left as it is (-1) otherwise.
    """
    g = P.shape[0]
    ntri = state[0]
    last = state[1]
    cav = np.empty(64, np.int32)
    bu = np.empty(64, np.int32)
    bv = np.empty(64, np.int32)
    bo = np.empty(64, np.int32)
    maxsteps = 4 * ntri + 1000
    for i in range(lo, hi):
        px = P[i, 0]
        py = P[i, 1]
        # ---- locate: visibility walk over real triangles (exits into a ghost triangle outside the hull)
        t = last
        prev = -1
        steps = 0
        while True:
            a = mesh[t, 0]
            b = mesh[t, 1]
            c = mesh[t, 2]
            if a == g or b == g or c == g:
                break
            ax = P[a, 0]
            ay = P[a, 1]
            bx = P[b, 0]
            by = P[b, 1]
            cx = P[c, 0]
            cy = P[c, 1]
            n0 = mesh[t, 3]
            n1 = mesh[t, 4]
            n2 = mesh[t, 5]
            if n0 != prev and orient2d(bx, by, cx, cy, px, py) < 0.0:
                nxt = n0
            elif n1 != prev and orient2d(cx, cy, ax, ay, px, py) < 0.0:
                nxt = n1
            elif n2 != prev and orient2d(ax, ay, bx, by, px, py) < 0.0:
                nxt = n2
            else:
                break
            prev = t
            t = nxt
            steps += 1
            if steps > maxsteps:
                state[0] = ntri
                state[1] = last
                return ERR_WALK
        a = mesh[t, 0]
        b = mesh[t, 1]
        c = mesh[t, 2]
        if a != g and b != g and c != g:
            if px == P[a, 0] and py == P[a, 1]:
                dup[i] = a
                continue
            if px == P[b, 0] and py == P[b, 1]:
                dup[i] = b
                continue
            if px == P[c, 0] and py == P[c, 1]:
                dup[i] = c
                continue
        # ---- cavity: breadth-first over triangles in conflict
        inm = 2 * i
        outm = inm + 1
        mark[t] = inm
        cav[0] = t
        ncav = 1
        nb = 0
        k = 0
        while k < ncav:
            t = cav[k]
            k += 1
            for j in range(3):
                o = mesh[t, 3 + j]
                mo = mark[o]
                if mo == inm:
                    continue
                if mo != outm:
                    if _in_conflict(P, mesh, o, g, px, py):
                        mark[o] = inm
                        if ncav == cav.shape[0]:
                            cav = _grow(cav, ncav)
                        cav[ncav] = o
                        ncav += 1
                        continue
                    mark[o] = outm
                if nb == bu.shape[0]:
                    bu = _grow(bu, nb)
                    bv = _grow(bv, nb)
                    bo = _grow(bo, nb)
                bu[nb] = mesh[t, 1 if j == 0 else (2 if j == 1 else 0)]
                bv[nb] = mesh[t, 2 if j == 0 else (0 if j == 1 else 1)]
                bo[nb] = o
                nb += 1
        if nb != ncav + 2:
            state[0] = ntri
            state[1] = last
            return ERR_CAVITY
        # ---- fan of the cavity boundary to the new point, reusing the cavity's slots
        for k in range(nb):
            if k < ncav:
                tn = cav[k]
            else:
                tn = ntri + (k - ncav)
            u = bu[k]
            v = bv[k]
            o = bo[k]
            mesh[tn, 0] = u
            mesh[tn, 1] = v
            mesh[tn, 2] = i
            mesh[tn, 5] = o
            # the slot of o across edge (v, u) is the one of its vertex that is neither u nor v
            if mesh[o, 0] != u and mesh[o, 0] != v:
                mesh[o, 3] = tn
            elif mesh[o, 1] != u and mesh[o, 1] != v:
                mesh[o, 4] = tn
            else:
                mesh[o, 5] = tn
            vstart[u] = tn
            if u != g and v != g:
                last = tn
            bo[k] = tn
        for k in range(nb):
            tn = bo[k]
            tm = vstart[mesh[tn, 1]]
            mesh[tn, 3] = tm      # across edge (v, p)
            mesh[tm, 4] = tn      # tm = (v, w, p): across edge (p, v)
        ntri += 2
    state[0] = ntri
    state[1] = last
    return OK


@njit(cache=True)
def extract(mesh, ntri, g, vid):
    """The real triangles (vertex ids mapped through ``vid``) and their neighbours (-1 across the hull)."""
    newid = np.full(ntri, -1, np.int32)
    m = 0
    for t in range(ntri):
        if mesh[t, 0] != g and mesh[t, 1] != g and mesh[t, 2] != g:
            newid[t] = m
            m += 1
    simp = np.empty((m, 3), np.int32)
    nb = np.empty((m, 3), np.int32)
    for t in range(ntri):
        s = newid[t]
        if s < 0:
            continue
        for j in range(3):
            simp[s, j] = vid[mesh[t, j]]
            nb[s, j] = newid[mesh[t, 3 + j]]
    return simp, nb

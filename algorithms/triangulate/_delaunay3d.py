"""Incremental Delaunay tetrahedralization in numba (Bowyer-Watson).

* Insertion order: a biased randomized insertion order (BRIO: rounds of doubling size drawn from a random
  permutation), each round sorted along a Hilbert curve, so consecutive points lie close together.
* Point location: a stochastic visibility walk from the last tetrahedron made (exact ``orient3d``).
* The hull: one infinite (ghost) vertex; every hull face carries a ghost tetrahedron, so points outside
  the hull are inserted like any other (a ghost is in conflict when the point sees its face, or lies in
  its plane inside the circumcircle — decided by the perturbed insphere of the solid tetrahedron behind).
* Cavity: depth-first search over the tetrahedra whose circumsphere contains the point
  (:func:`insphere_sos`: exact and symbolically perturbed, so cospherical input — lattices — gives one
  consistent Delaunay tetrahedralization with no flat tetrahedra); the cavity's boundary faces are joined
  to the point and the new tetrahedra's neighbours found through a small hash of the boundary edges.

Tetrahedra are stored as vertex rows ``tv`` (positively oriented; the ghost vertex is index ``n``) and
adjacency rows ``ta`` (``4 * t + f``: tetrahedron t, its face f), face j being the one opposite vertex j.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from splatview.algorithms.triangulate._predicates3d import insphere_sos, orient3d

# FACE[j]: the face opposite vertex j, ordered so that vertex j lies on its positive side
FACE = np.array([[1, 3, 2], [0, 2, 3], [0, 3, 1], [0, 1, 2]], np.int64)

# status codes of _insert
DONE = 0
NEED_SPACE = 1


@njit(cache=True)
def _grow_i64(a, n):
    b = np.empty(max(2 * len(a), n), np.int64)
    b[:len(a)] = a
    return b


@njit(cache=True)
def _is_ghost(tv, t, inf):
    return tv[t, 0] == inf or tv[t, 1] == inf or tv[t, 2] == inf or tv[t, 3] == inf


@njit(cache=True)
def _conflict(pts, tv, ta, t, p, inf, face):
    """Whether point p lies inside the circumsphere of tetrahedron t (perturbed; ghosts: see the module)."""
    k = -1
    for j in range(4):
        if tv[t, j] == inf:
            k = j
    if k < 0:
        return insphere_sos(pts, tv[t, 0], tv[t, 1], tv[t, 2], tv[t, 3], p) > 0
    o = orient3d(pts, tv[t, face[k, 0]], tv[t, face[k, 1]], tv[t, face[k, 2]], p)
    if o > 0.0:
        return True
    if o < 0.0:
        return False
    s = ta[t, k] >> 2
    return insphere_sos(pts, tv[s, 0], tv[s, 1], tv[s, 2], tv[s, 3], p) > 0


@njit(cache=True)
def _locate(pts, tv, ta, start, p, inf, face, seed):
    """Walk from tetrahedron ``start`` to one containing p, or to a ghost whose face p sees."""
    t = start
    if _is_ghost(tv, t, inf):
        for j in range(4):
            if tv[t, j] == inf:
                t = ta[t, j] >> 2
                break
    prev = -1
    steps = 0
    while True:
        seed = (seed * 1103515245 + 12345) & 0x7FFFFFFF
        r = (seed >> 16) & 3
        steps += 1
        moved = False
        for i in range(4):
            j = (r + i) & 3
            u = ta[t, j] >> 2
            if u == prev:
                continue
            if orient3d(pts, tv[t, face[j, 0]], tv[t, face[j, 1]], tv[t, face[j, 2]], p) < 0.0:
                prev = t
                t = u
                moved = True
                break
        if not moved:
            # the face back to ``prev`` was skipped: check it last
            if prev >= 0:
                for j in range(4):
                    if ta[t, j] >> 2 == prev:
                        if orient3d(pts, tv[t, face[j, 0]], tv[t, face[j, 1]], tv[t, face[j, 2]], p) < 0.0:
                            t, prev = prev, t
                            moved = True
                        break
            if not moved:
                return t, seed, steps
        if _is_ghost(tv, t, inf):
            return t, seed, steps


@njit(cache=True)
def _insert(pts, order, i0, i1, tv, ta, mark, freel, st, face):
    """Insert points ``order[i0:i1]``. ``st`` = [n_tets (high water), n_free, stamp, last tet, seed, walk
    steps, conflict tests, unused].

    Returns (index of the first point not inserted, status): status NEED_SPACE asks the caller to grow
    the tetrahedron arrays and call again from that index.
    """
    inf = len(pts) - 1
    cap = len(tv)
    ntet = st[0]
    nfree = st[1]
    stamp = st[2]
    last = st[3]
    seed = st[4]
    stack = np.empty(256, np.int64)
    cav = np.empty(256, np.int64)
    bf = np.empty((256, 4), np.int64)     # boundary faces: a, b, c, outside adjacency code
    hsize = 1024
    hkey = np.full(hsize, -1, np.int64)
    hval = np.empty(hsize, np.int64)
    touched = np.empty(hsize, np.int64)
    status = DONE
    i = i0
    while i < i1:
        p = order[i]
        t0, seed, steps = _locate(pts, tv, ta, last, p, inf, face, seed)
        st[5] += steps
        stamp += 1
        inmark = 2 * stamp
        outmark = 2 * stamp + 1
        mark[t0] = inmark
        ns = 1
        stack[0] = t0
        ncav = 1
        cav[0] = t0
        nb = 0
        while ns > 0:
            ns -= 1
            t = stack[ns]
            for j in range(4):
                code = ta[t, j]
                u = code >> 2
                if mark[u] == inmark:
                    continue
                inside = False
                if mark[u] != outmark:
                    st[6] += 1
                    if _conflict(pts, tv, ta, u, p, inf, face):
                        inside = True
                    else:
                        mark[u] = outmark
                if inside:
                    mark[u] = inmark
                    if ns >= len(stack):
                        stack = _grow_i64(stack, ns + 1)
                    stack[ns] = u
                    ns += 1
                    if ncav >= len(cav):
                        cav = _grow_i64(cav, ncav + 1)
                    cav[ncav] = u
                    ncav += 1
                else:
                    if nb >= len(bf):
                        nbf = np.empty((2 * len(bf), 4), np.int64)
                        nbf[:nb] = bf[:nb]
                        bf = nbf
                    bf[nb, 0] = tv[t, face[j, 0]]
                    bf[nb, 1] = tv[t, face[j, 1]]
                    bf[nb, 2] = tv[t, face[j, 2]]
                    bf[nb, 3] = code
                    nb += 1
        if nfree + ncav + (cap - ntet) < nb:
            status = NEED_SPACE
            break
        # free the cavity
        for k in range(ncav):
            tv[cav[k], 0] = -1
            freel[nfree] = cav[k]
            nfree += 1
        # hash of boundary edges -> (tet, face) waiting for its partner
        need = 4 * nb
        if need > hsize:
            while hsize < need:
                hsize *= 2
            hkey = np.full(hsize, -1, np.int64)
            hval = np.empty(hsize, np.int64)
            touched = np.empty(hsize, np.int64)
        mask = hsize - 1
        ntouch = 0
        for k in range(nb):
            if nfree > 0:
                nfree -= 1
                nt = freel[nfree]
            else:
                nt = ntet
                ntet += 1
            a = bf[k, 0]
            b = bf[k, 1]
            c = bf[k, 2]
            code = bf[k, 3]
            tv[nt, 0] = a
            tv[nt, 1] = b
            tv[nt, 2] = c
            tv[nt, 3] = p
            mark[nt] = 0
            ta[nt, 3] = code
            ta[code >> 2, code & 3] = 4 * nt + 3
            # faces opposite a, b, c hold the edges (b, c), (a, c), (a, b)
            for j in range(3):
                if j == 0:
                    e0 = b
                    e1 = c
                elif j == 1:
                    e0 = a
                    e1 = c
                else:
                    e0 = a
                    e1 = b
                if e0 > e1:
                    e0, e1 = e1, e0
                key = e0 * (inf + 1) + e1
                h = ((e0 * 73856093) ^ (e1 * 19349663)) & mask
                while True:
                    if hkey[h] == -1:
                        hkey[h] = key
                        hval[h] = 4 * nt + j
                        touched[ntouch] = h
                        ntouch += 1
                        break
                    if hkey[h] == key:
                        other = hval[h]
                        ta[nt, j] = other
                        ta[other >> 2, other & 3] = 4 * nt + j
                        hkey[h] = -2      # used: keep probing chains intact
                        break
                    h = (h + 1) & mask
            last = nt
        for k in range(ntouch):
            hkey[touched[k]] = -1
        i += 1
    st[0] = ntet
    st[1] = nfree
    st[2] = stamp
    st[3] = last
    st[4] = seed
    return i, status


@njit(cache=True)
def _init(pts, q, tv, ta, face):
    """The first tetrahedron (q[0..3], positively oriented) and its four ghosts; returns the tet count."""
    inf = len(pts) - 1
    a, b, c, d = q[0], q[1], q[2], q[3]
    if orient3d(pts, a, b, c, d) < 0.0:
        a, b = b, a
    tv[0, 0] = a
    tv[0, 1] = b
    tv[0, 2] = c
    tv[0, 3] = d
    for j in range(4):
        g = j + 1
        x = tv[0, face[j, 0]]
        y = tv[0, face[j, 1]]
        z = tv[0, face[j, 2]]
        tv[g, 0] = y
        tv[g, 1] = x
        tv[g, 2] = z
        tv[g, 3] = inf
        ta[0, j] = 4 * g + 3
        ta[g, 3] = 4 * 0 + j
    # ghost-ghost adjacency: ghosts g1, g2 share the edge (common vertices of their faces) and inf
    for g in range(1, 5):
        for j in range(3):
            # the face of ghost g opposite its vertex j holds the other two face vertices and inf
            e0 = tv[g, face[j, 0]]
            e1 = tv[g, face[j, 1]]
            e2 = tv[g, face[j, 2]]
            for h in range(1, 5):
                if h == g:
                    continue
                for jj in range(3):
                    f0 = tv[h, face[jj, 0]]
                    f1 = tv[h, face[jj, 1]]
                    f2 = tv[h, face[jj, 2]]
                    s1 = e0 + e1 + e2
                    if (f0 == e0 or f0 == e1 or f0 == e2) and (f1 == e0 or f1 == e1 or f1 == e2) and \
                            (f2 == e0 or f2 == e1 or f2 == e2) and f0 + f1 + f2 == s1:
                        ta[g, j] = 4 * h + jj
    return 5


@njit(cache=True)
def _extract(tv, ta, ntet, inf):
    """Compact the solid tetrahedra: (simplices (M, 4) int32, neighbors (M, 4) int32, -1 on the hull)."""
    newid = np.full(ntet, -1, np.int64)
    m = 0
    for t in range(ntet):
        if tv[t, 0] >= 0 and not _is_ghost(tv, t, inf):
            newid[t] = m
            m += 1
    simp = np.empty((m, 4), np.int32)
    nbr = np.empty((m, 4), np.int32)
    for t in range(ntet):
        k = newid[t]
        if k < 0:
            continue
        for j in range(4):
            simp[k, j] = tv[t, j]
            nbr[k, j] = newid[ta[t, j] >> 2]
    return simp, nbr


@njit(cache=True)
def _hilbert_keys(p, bits):
    """Hilbert-curve index of every point on a 2^bits grid over the bounding box (Skilling's transform)."""
    n = len(p)
    lo = np.empty(3)
    hi = np.empty(3)
    for k in range(3):
        lo[k] = p[:, k].min()
        hi[k] = p[:, k].max()
    side = 1 << bits
    keys = np.empty(n, np.int64)
    x = np.empty(3, np.int64)
    for i in range(n):
        for k in range(3):
            span = hi[k] - lo[k]
            v = int((p[i, k] - lo[k]) / span * side) if span > 0.0 else 0
            x[k] = min(max(v, 0), side - 1)
        m = 1 << (bits - 1)
        q = m
        while q > 1:
            pm = q - 1
            for k in range(3):
                if x[k] & q:
                    x[0] ^= pm
                else:
                    t = (x[0] ^ x[k]) & pm
                    x[0] ^= t
                    x[k] ^= t
            q >>= 1
        x[1] ^= x[0]
        x[2] ^= x[1]
        t = 0
        q = m
        while q > 1:
            if x[2] & q:
                t ^= q - 1
            q >>= 1
        for k in range(3):
            x[k] ^= t
        key = 0
        for b in range(bits - 1, -1, -1):
            for k in range(3):
                key = (key << 1) | ((x[k] >> b) & 1)
        keys[i] = key
    return keys


def brio_order(p: np.ndarray, skip: np.ndarray, seed: int = 0) -> np.ndarray:
    """Insertion order: BRIO rounds (random, doubling), each sorted along a Hilbert curve; ``skip`` left out."""
    n = len(p)
    keep = np.ones(n, bool)
    keep[skip] = False
    idx = np.flatnonzero(keep)
    rng = np.random.default_rng(seed)
    idx = idx[rng.permutation(len(idx))]
    keys = _hilbert_keys(p, 16)
    bounds = [len(idx)]
    while bounds[-1] > 64:
        bounds.append(bounds[-1] // 2)
    bounds.append(0)
    bounds = bounds[::-1]
    parts = []
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        r = idx[lo:hi]
        parts.append(r[np.argsort(keys[r], kind="stable")])
    return np.concatenate(parts).astype(np.int64) if parts else idx.astype(np.int64)


def tetrahedralize(p: np.ndarray, first: tuple[int, int, int, int], report=None, chunk: int = 1 << 15):
    """Delaunay tetrahedralization of distinct points ``p`` (K, 3) float64, given four of them that are not
    coplanar. ``report(fraction)`` is called between chunks (it may raise to cancel).

    Returns (simplices (M, 4) int32 positively oriented, neighbors (M, 4) int32).
    """
    n = len(p)
    q = np.asarray(first, np.int64)
    # vertices renumbered in insertion order, so that consecutive insertions touch nearby memory
    rank = np.concatenate([q, brio_order(p, q)])
    pts = np.zeros((n + 1, 3))
    pts[:n] = p[rank]
    q = np.arange(4, dtype=np.int64)
    order = np.arange(4, n, dtype=np.int64)
    cap = max(64, int(7.5 * n) + 64)
    tv = np.full((cap, 4), -1, np.int32)
    ta = np.full((cap, 4), -1, np.int32)
    mark = np.zeros(cap, np.int32)
    freel = np.zeros(cap, np.int32)
    ntet = _init(pts, q, tv, ta, FACE)
    st = np.array([ntet, 0, 0, 0, 12345, 0, 0, 0], np.int64)
    i = 0
    m = len(order)
    while i < m:
        j = min(m, i + chunk)
        i, status = _insert(pts, order, i, j, tv, ta, mark, freel, st, FACE)
        if status == NEED_SPACE:
            grow = len(tv)
            tv = np.concatenate([tv, np.full((grow, 4), -1, np.int32)])
            ta = np.concatenate([ta, np.full((grow, 4), -1, np.int32)])
            mark = np.concatenate([mark, np.zeros(grow, np.int32)])
            freel = np.concatenate([freel, np.zeros(grow, np.int32)])
        if report is not None:
            report(i / max(m, 1))
    simp, nbr = _extract(tv, ta, st[0], n)
    return rank.astype(np.int32)[simp], nbr

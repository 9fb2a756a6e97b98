"""numba kernels of :mod:`splatview.algorithms.reconstruct.metrics`: a bounding-volume hierarchy over
triangles and the exact closest point of a triangle to a point.

Every node of the hierarchy splits its triangles in half at the median centroid along its longest axis,
so the tree is balanced (depth about ``log2(M / LEAF) + 1``) and leaves hold ``LEAF / 2 .. LEAF`` triangles,
their corners stored contiguously. A query descends nearer child first and skips every node whose box is no
nearer than the best triangle found so far, which makes the search exact.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

LEAF = 4          # a node with more triangles than this is split
_STACK = 128      # traversal stack (the tree depth is at most ~log2(M) + 1 < 64)


def morton_codes(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """63-bit Morton codes of points quantized to 2^21 steps per axis of the box ``[lo, hi]``."""
    ext = np.maximum(hi - lo, 1e-300)
    q = np.clip((points - lo) / ext * 2097151.0, 0, 2097151).astype(np.uint64)
    code = np.zeros(len(points), np.uint64)
    for axis in range(3):
        x = q[:, axis].copy()
        x = (x | (x << np.uint64(32))) & np.uint64(0x1F00000000FFFF)
        x = (x | (x << np.uint64(16))) & np.uint64(0x1F0000FF0000FF)
        x = (x | (x << np.uint64(8))) & np.uint64(0x100F00F00F00F00F)
        x = (x | (x << np.uint64(4))) & np.uint64(0x10C30C30C30C30C3)
        x = (x | (x << np.uint64(2))) & np.uint64(0x1249249249249249)
        code |= x << np.uint64(axis)
    return code


@njit(cache=True, nogil=True)
def _select(idx, key, s, e, kth):
    """Reorder ``idx[s:e]`` so that ``idx[kth]`` has the key it would have sorted, smaller keys before it
    and larger after (quickselect, median-of-three pivots)."""
    lo, hi = s, e - 1
    while hi > lo:
        mid = (lo + hi) // 2
        a, b, c = key[idx[lo]], key[idx[mid]], key[idx[hi]]
        if a > b:
            a, b = b, a
        if b > c:
            b = c
        if a > b:
            b = a
        pivot = b
        i, j = lo, hi
        while i <= j:
            while key[idx[i]] < pivot:
                i += 1
            while key[idx[j]] > pivot:
                j -= 1
            if i <= j:
                t = idx[i]
                idx[i] = idx[j]
                idx[j] = t
                i += 1
                j -= 1
        if kth <= j:
            hi = j
        elif kth >= i:
            lo = i
        else:
            return


@njit(cache=True, nogil=True)
def build_bvh(V, F, leaf):
    """A hierarchy over the triangles: each node splits its triangles at the median centroid along the
    longest axis of their centroids' box. Returns (order (M,) triangle ids in leaf order, tri (M, 9) their
    corners in that order, box (K, 6) lo and hi of each node, left (K,), right (K,), start (K,), count (K,));
    ``left == -1`` marks a leaf over ``tri[start:start + count]``; children come after their parent."""
    m = F.shape[0]
    cent = np.empty((3, m))
    for t in range(m):
        for d in range(3):
            cent[d, t] = (V[F[t, 0], d] + V[F[t, 1], d] + V[F[t, 2], d]) / 3.0
    order = np.arange(m)
    cap = 2 * (m // ((leaf + 1) // 2) + 1)
    left = np.full(cap, -1, np.int64)
    right = np.full(cap, -1, np.int64)
    start = np.zeros(cap, np.int64)
    count = np.zeros(cap, np.int64)
    start[0], count[0] = 0, m
    k = 1
    stack = np.empty(_STACK, np.int64)
    stack[0] = 0
    sp = 1
    while sp > 0:
        sp -= 1
        nd = stack[sp]
        c = count[nd]
        if c <= leaf:
            continue
        s = start[nd]
        best_axis, best_ext = 0, -1.0
        for d in range(3):
            lo, hi = np.inf, -np.inf
            for i in range(s, s + c):
                x = cent[d, order[i]]
                lo = min(lo, x)
                hi = max(hi, x)
            if hi - lo > best_ext:
                best_axis, best_ext = d, hi - lo
        h = c // 2
        _select(order, cent[best_axis], s, s + c, s + h)
        left[nd], right[nd] = k, k + 1
        start[k], count[k] = s, h
        start[k + 1], count[k + 1] = s + h, c - h
        stack[sp] = k + 1
        stack[sp + 1] = k
        sp += 2
        k += 2
    tri = np.empty((m, 9))
    for i in range(m):
        t = order[i]
        for c3 in range(3):
            for d in range(3):
                tri[i, 3 * c3 + d] = V[F[t, c3], d]
    box = np.empty((k, 6))
    for nd in range(k - 1, -1, -1):          # children first
        if left[nd] >= 0:
            a, b = left[nd], right[nd]
            for d in range(3):
                box[nd, d] = min(box[a, d], box[b, d])
                box[nd, 3 + d] = max(box[a, 3 + d], box[b, 3 + d])
        else:
            for d in range(3):
                box[nd, d] = np.inf
                box[nd, 3 + d] = -np.inf
            for i in range(start[nd], start[nd] + count[nd]):
                for c3 in range(3):
                    for d in range(3):
                        x = tri[i, 3 * c3 + d]
                        box[nd, d] = min(box[nd, d], x)
                        box[nd, 3 + d] = max(box[nd, 3 + d], x)
    return order, tri, box, left[:k], right[:k], start[:k], count[:k]


@njit(cache=True, nogil=True, inline="always")
def _segment(px, py, pz, ax, ay, az, bx, by, bz):
    ux, uy, uz = bx - ax, by - ay, bz - az
    uu = ux * ux + uy * uy + uz * uz
    t = 0.0
    if uu > 0.0:
        t = ((px - ax) * ux + (py - ay) * uy + (pz - az) * uz) / uu
        t = min(max(t, 0.0), 1.0)
    return ax + t * ux, ay + t * uy, az + t * uz


@njit(cache=True, nogil=True)
def closest_on_triangle(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """The point of triangle abc nearest to p (Voronoi regions of the vertices, edges and face, after
    Ericson, *Real-Time Collision Detection* 5.1.5); degenerate triangles fall back to their three sides."""
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return ax, ay, az
    bpx, bpy, bpz = px - bx, py - by, pz - bz
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return bx, by, bz
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0 and d1 - d3 > 0.0:
        v = d1 / (d1 - d3)
        return ax + v * abx, ay + v * aby, az + v * abz
    cpx, cpy, cpz = px - cx, py - cy, pz - cz
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return cx, cy, cz
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0 and d2 - d6 > 0.0:
        w = d2 / (d2 - d6)
        return ax + w * acx, ay + w * acy, az + w * acz
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and d4 - d3 >= 0.0 and d5 - d6 >= 0.0 and (d4 - d3) + (d5 - d6) > 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return bx + w * (cx - bx), by + w * (cy - by), bz + w * (cz - bz)
    den = va + vb + vc
    if den > 0.0 and va >= 0.0 and vb >= 0.0 and vc >= 0.0:
        v = vb / den
        w = vc / den
        return ax + abx * v + acx * w, ay + aby * v + acy * w, az + abz * v + acz * w
    # degenerate (or round-off on a sliver): the nearest of the three sides
    qx, qy, qz = _segment(px, py, pz, ax, ay, az, bx, by, bz)
    best = (qx - px) ** 2 + (qy - py) ** 2 + (qz - pz) ** 2
    rx, ry, rz = _segment(px, py, pz, bx, by, bz, cx, cy, cz)
    d = (rx - px) ** 2 + (ry - py) ** 2 + (rz - pz) ** 2
    if d < best:
        qx, qy, qz, best = rx, ry, rz, d
    rx, ry, rz = _segment(px, py, pz, cx, cy, cz, ax, ay, az)
    d = (rx - px) ** 2 + (ry - py) ** 2 + (rz - pz) ** 2
    if d < best:
        qx, qy, qz = rx, ry, rz
    return qx, qy, qz


@njit(cache=True, nogil=True, inline="always")
def triangle_dist2(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """The squared distance from p to triangle abc (to its point :func:`closest_on_triangle` finds)."""
    qx, qy, qz = closest_on_triangle(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz)
    return (qx - px) ** 2 + (qy - py) ** 2 + (qz - pz) ** 2


@njit(cache=True, nogil=True, inline="always")
def box_dist2(px, py, pz, box, nd):
    """The squared distance from p to the box of node ``nd`` (rows of ``box``: lower corner, upper corner)."""
    d = 0.0
    x = max(box[nd, 0] - px, px - box[nd, 3], 0.0)
    d += x * x
    x = max(box[nd, 1] - py, py - box[nd, 4], 0.0)
    d += x * x
    x = max(box[nd, 2] - pz, pz - box[nd, 5], 0.0)
    return d + x * x


@njit(cache=True, nogil=True, parallel=True)
def query_bvh(P, order, tri, box, left, right, start, count, dist2, face, closest):
    """For every row of P: the squared distance to, index of and closest point on the nearest triangle."""
    n = P.shape[0]
    chunk = 256
    nchunks = (n + chunk - 1) // chunk
    for ch in prange(nchunks):
        snode = np.empty(_STACK, np.int64)
        sd2 = np.empty(_STACK)
        for q in range(ch * chunk, min(n, (ch + 1) * chunk)):
            px, py, pz = P[q, 0], P[q, 1], P[q, 2]
            best = np.inf
            bi = -1
            bx = by = bz = 0.0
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
                        cx, cy, cz = closest_on_triangle(px, py, pz, tri[i, 0], tri[i, 1], tri[i, 2], tri[i, 3],
                                                         tri[i, 4], tri[i, 5], tri[i, 6], tri[i, 7], tri[i, 8])
                        d = (cx - px) ** 2 + (cy - py) ** 2 + (cz - pz) ** 2
                        if d < best:
                            best, bi, bx, by, bz = d, i, cx, cy, cz
                    continue
                b = right[nd]
                da = box_dist2(px, py, pz, box, a)
                db = box_dist2(px, py, pz, box, b)
                if da > db:                      # push the farther child first: the nearer is popped next
                    a, b, da, db = b, a, db, da
                if db < best:
                    snode[sp] = b
                    sd2[sp] = db
                    sp += 1
                if da < best:
                    snode[sp] = a
                    sd2[sp] = da
                    sp += 1
            dist2[q] = best
            face[q] = order[bi]
            closest[q, 0], closest[q, 1], closest[q, 2] = bx, by, bz

"""numba kernels of vertex clustering and floating-cell clustering (:mod:`splatview.algorithms.mesh.cluster`).

Grids are sparse: an occupied cell's integer key ``(i * ny + j) * nz + k`` is found through an
open-addressing hash table (``tkeys`` / ``tvals``, ``2^bits`` slots, -1 free). For floating cells the
vertices are binned in cells of edge ``radius`` and renumbered in the order of their cells (each cell's
vertices contiguous, ``starts`` per cell), so the 27 cells around a vertex's cell hold every vertex within
``radius`` of it and are read from nearby memory.
"""
from __future__ import annotations

import numpy as np
from numba import njit

_MUL = np.uint64(0x9E3779B97F4A7C15)


@njit(cache=True)
def _bits(n):
    b = 4
    while (1 << b) < 2 * n:
        b += 1
    return b


@njit(cache=True)
def _slot(key, bits):
    return np.int64((np.uint64(key) * _MUL) >> np.uint64(64 - bits))


@njit(cache=True)
def _find(tkeys, tvals, bits, key):
    mask = (np.int64(1) << bits) - 1
    s = _slot(key, bits)
    while True:
        tk = tkeys[s]
        if tk == key:
            return tvals[s]
        if tk == -1:
            return -1
        s = (s + 1) & mask


@njit(cache=True)
def bin_points(p, lo, cell, dims):
    """Bin points ``p`` (N, 3) in cells of edge ``cell`` from ``lo``: per point its cell coordinates ``ijk``
    (N, 3) and cell number; the hash table of the occupied cells' keys; ``starts`` (C + 1) and ``order``
    (N,) listing the points cell by cell (stable)."""
    n = p.shape[0]
    bits = _bits(n)
    mask = (np.int64(1) << bits) - 1
    tkeys = np.full(1 << bits, -1, np.int64)
    tvals = np.empty(1 << bits, np.int64)
    ijk = np.empty((n, 3), np.int64)
    cid = np.empty(n, np.int64)
    inv = 1.0 / cell
    k = 0
    for i in range(n):
        key = np.int64(0)
        for d in range(3):
            q = np.int64(np.floor((p[i, d] - lo[d]) * inv))
            q = min(max(q, 0), dims[d] - 1)
            ijk[i, d] = q
            key = key * dims[d] + q
        s = _slot(key, bits)
        while True:
            tk = tkeys[s]
            if tk == key:
                cid[i] = tvals[s]
                break
            if tk == -1:
                tkeys[s] = key
                tvals[s] = k
                cid[i] = k
                k += 1
                break
            s = (s + 1) & mask
    starts = np.zeros(k + 1, np.int64)
    for i in range(n):
        starts[cid[i] + 1] += 1
    for c in range(k):
        starts[c + 1] += starts[c]
    fill = starts[:k].copy()
    order = np.empty(n, np.int64)
    for i in range(n):
        order[fill[cid[i]]] = i
        fill[cid[i]] += 1
    return ijk, tkeys, tvals, bits, starts, order


@njit(cache=True)
def floating_pass(points, visit, start, stop, ijk, dims, tkeys, tvals, bits, starts, r2, label, centres,
                  n_centres):
    """Visit ``visit[start:stop]`` (indices into ``points``, which are in cell order); each point not yet
    claimed becomes the centre of cluster ``n_centres`` and claims every unclaimed point within
    ``sqrt(r2)`` of it (itself included).

    ``label`` (N,) int64 (-1: unclaimed) and ``centres`` are written in place; returns the new number of
    clusters.
    """
    ny = dims[1]
    nz = dims[2]
    for t in range(start, stop):
        v = visit[t]
        if label[v] >= 0:
            continue
        c = n_centres
        centres[c] = v
        n_centres += 1
        label[v] = c
        px = points[v, 0]
        py = points[v, 1]
        pz = points[v, 2]
        i0 = ijk[v, 0]
        j0 = ijk[v, 1]
        k0 = ijk[v, 2]
        for i in range(max(i0 - 1, 0), min(i0 + 2, dims[0])):
            for j in range(max(j0 - 1, 0), min(j0 + 2, ny)):
                for k in range(max(k0 - 1, 0), min(k0 + 2, nz)):
                    cell = _find(tkeys, tvals, bits, (i * ny + j) * nz + k)
                    if cell < 0:
                        continue
                    for m in range(starts[cell], starts[cell + 1]):
                        if label[m] >= 0:
                            continue
                        dx = points[m, 0] - px
                        dy = points[m, 1] - py
                        dz = points[m, 2] - pz
                        if dx * dx + dy * dy + dz * dz <= r2:
                            label[m] = c
    return n_centres


@njit(cache=True)
def _angle(y, x):
    """atan2(y, x) for y >= 0, to about 1e-5 rad (a rational fit of atan on [0, 1])."""
    ax = abs(x)
    mx = max(ax, y)
    if mx == 0.0:
        return 0.0
    a = min(ax, y) / mx
    s = a * a
    r = ((-0.0464964749 * s + 0.15931422) * s - 0.327622764) * s * a + a
    if y > ax:
        r = 0.5 * np.pi - r
    if x < 0.0:
        r = np.pi - r
    return r


@njit(cache=True)
def importance(v, f, feature_weight):
    """Per vertex: a third of the incident area times ``1 + feature_weight (k_n + k_g)`` (normal spread
    and angle defect, see :func:`splatview.algorithms.mesh.cluster.vertex_importance`); also whether some
    face uses the vertex."""
    n = v.shape[0]
    acc = np.zeros((n, 5))                         # doubled area, doubled area vector (3), angle sum
    used = np.zeros(n, np.bool_)
    for t in range(f.shape[0]):
        i0 = f[t, 0]
        i1 = f[t, 1]
        i2 = f[t, 2]
        ax = v[i1, 0] - v[i0, 0]
        ay = v[i1, 1] - v[i0, 1]
        az = v[i1, 2] - v[i0, 2]
        bx = v[i2, 0] - v[i1, 0]
        by = v[i2, 1] - v[i1, 1]
        bz = v[i2, 2] - v[i1, 2]
        cx = v[i0, 0] - v[i2, 0]
        cy = v[i0, 1] - v[i2, 1]
        cz = v[i0, 2] - v[i2, 2]
        nx = cy * az - cz * ay                     # (p0 - p2) x (p1 - p0) = (p1 - p0) x (p2 - p0)
        ny = cz * ax - cx * az
        nz = cx * ay - cy * ax
        twice = np.sqrt(nx * nx + ny * ny + nz * nz)
        for c in range(3):
            i = i0 if c == 0 else (i1 if c == 1 else i2)
            if c == 0:
                d = -(ax * cx + ay * cy + az * cz)
            elif c == 1:
                d = -(bx * ax + by * ay + bz * az)
            else:
                d = -(cx * bx + cy * by + cz * bz)
            acc[i, 0] += twice
            acc[i, 1] += nx
            acc[i, 2] += ny
            acc[i, 3] += nz
            acc[i, 4] += _angle(twice, d)
            used[i] = True
    w = np.zeros(n)
    for i in range(n):
        area = acc[i, 0]
        if area > 0.0:
            spread = np.sqrt(acc[i, 1] * acc[i, 1] + acc[i, 2] * acc[i, 2] + acc[i, 3] * acc[i, 3]) / area
            kn = 1.0 - min(spread, 1.0)
            kg = min(abs(2.0 * np.pi - acc[i, 4]) / np.pi, 2.0)
            w[i] = area / 6.0 * (1.0 + feature_weight * (kn + kg))
    return w, used


@njit(cache=True)
def grid_cluster(v, used, w, lo, cell, dims):
    """Uniform-grid clusters of the used vertices: ``labels`` (N,) (-1 unused; clusters numbered in the
    order of their first vertex), their count, and per cluster the weighted coordinate sums, the weight
    sum, the plain coordinate sums and the vertex count (K, 8)."""
    n = v.shape[0]
    bits = _bits(n)
    mask = (np.int64(1) << bits) - 1
    tkeys = np.full(1 << bits, -1, np.int64)
    tvals = np.empty(1 << bits, np.int64)
    labels = np.full(n, -1, np.int64)
    sums = np.zeros((n, 8))
    k = 0
    inv = 1.0 / cell
    for i in range(n):
        if not used[i]:
            continue
        key = np.int64(0)
        for d in range(3):
            q = np.int64(np.floor((v[i, d] - lo[d]) * inv))
            q = min(max(q, 0), dims[d] - 1)
            key = key * dims[d] + q
        s = np.int64((np.uint64(key) * _MUL) >> np.uint64(64 - bits))
        while True:
            tk = tkeys[s]
            if tk == key:
                lab = tvals[s]
                break
            if tk == -1:
                tkeys[s] = key
                tvals[s] = k
                lab = k
                k += 1
                break
            s = (s + 1) & mask
        labels[i] = lab
        wi = w[i]
        for d in range(3):
            sums[lab, d] += wi * v[i, d]
            sums[lab, 4 + d] += v[i, d]
        sums[lab, 3] += wi
        sums[lab, 7] += 1.0
    return labels, k, sums[:k]


@njit(cache=True)
def cluster_faces(labels, f):
    """The faces over the clusters whose three labels differ, each set of three labels once (the first
    face, with its orientation); (L, 3) int64."""
    m = f.shape[0]
    bits = _bits(m)
    mask = (np.int64(1) << bits) - 1
    table = np.full(1 << bits, -1, np.int64)
    out = np.empty((m, 3), np.int64)
    srt = np.empty((m, 3), np.int64)
    cnt = 0
    for t in range(m):
        a = labels[f[t, 0]]
        b = labels[f[t, 1]]
        c = labels[f[t, 2]]
        if a == b or b == c or a == c:
            continue
        lo = min(a, min(b, c))
        hi = max(a, max(b, c))
        mid = a + b + c - lo - hi
        h = (np.uint64(lo) * _MUL + np.uint64(mid)) * _MUL + np.uint64(hi)
        s = np.int64((h * _MUL) >> np.uint64(64 - bits))
        while True:
            e = table[s]
            if e == -1:
                table[s] = cnt
                out[cnt, 0] = a
                out[cnt, 1] = b
                out[cnt, 2] = c
                srt[cnt, 0] = lo
                srt[cnt, 1] = mid
                srt[cnt, 2] = hi
                cnt += 1
                break
            if srt[e, 0] == lo and srt[e, 1] == mid and srt[e, 2] == hi:
                break
            s = (s + 1) & mask
    return out[:cnt].copy()


@njit(cache=True)
def cluster_quadrics(v, f, labels, k):
    """Sum of the area-weighted plane quadrics of the faces around each cluster (each face added once to
    each distinct cluster of its corners, as Lindstrom 2000): (K, 10) rows ``A_xx, A_xy, A_xz, A_yy, A_yz,
    A_zz, b_x, b_y, b_z, c`` of ``x^T A x + 2 b^T x + c``."""
    q = np.zeros((k, 10))
    for t in range(f.shape[0]):
        i0 = f[t, 0]
        i1 = f[t, 1]
        i2 = f[t, 2]
        ax = v[i1, 0] - v[i0, 0]
        ay = v[i1, 1] - v[i0, 1]
        az = v[i1, 2] - v[i0, 2]
        bx = v[i2, 0] - v[i0, 0]
        by = v[i2, 1] - v[i0, 1]
        bz = v[i2, 2] - v[i0, 2]
        nx = ay * bz - az * by
        ny = az * bx - ax * bz
        nz = ax * by - ay * bx
        twice = np.sqrt(nx * nx + ny * ny + nz * nz)
        if twice <= 0.0:
            continue
        w = 0.5 * twice
        nx /= twice
        ny /= twice
        nz /= twice
        d = -(nx * v[i0, 0] + ny * v[i0, 1] + nz * v[i0, 2])
        l0 = labels[i0]
        l1 = labels[i1]
        l2 = labels[i2]
        for c in range(3):
            lab = l0 if c == 0 else (l1 if c == 1 else l2)
            if (c == 1 and lab == l0) or (c == 2 and (lab == l0 or lab == l1)):
                continue
            q[lab, 0] += w * nx * nx
            q[lab, 1] += w * nx * ny
            q[lab, 2] += w * nx * nz
            q[lab, 3] += w * ny * ny
            q[lab, 4] += w * ny * nz
            q[lab, 5] += w * nz * nz
            q[lab, 6] += w * nx * d
            q[lab, 7] += w * ny * d
            q[lab, 8] += w * nz * d
            q[lab, 9] += w * d * d
    return q


@njit(cache=True)
def _jacobi3(a, v):
    """Diagonalise the symmetric 3x3 ``a`` in place by cyclic Jacobi rotations; ``v`` receives the
    eigenvectors as columns (``a_in = v diag(a) v^T``)."""
    for i in range(3):
        for j in range(3):
            v[i, j] = 1.0 if i == j else 0.0
    for _ in range(32):
        off = abs(a[0, 1]) + abs(a[0, 2]) + abs(a[1, 2])
        scale = abs(a[0, 0]) + abs(a[1, 1]) + abs(a[2, 2])
        if off <= 1e-15 * scale or off == 0.0:
            return
        for p in range(2):
            for r in range(p + 1, 3):
                apr = a[p, r]
                if apr == 0.0:
                    continue
                theta = (a[r, r] - a[p, p]) / (2.0 * apr)
                t = 1.0 / (abs(theta) + np.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                c = 1.0 / np.sqrt(t * t + 1.0)
                s = t * c
                for k in range(3):
                    akp = a[k, p]
                    akr = a[k, r]
                    a[k, p] = c * akp - s * akr
                    a[k, r] = s * akp + c * akr
                for k in range(3):
                    apk = a[p, k]
                    ark = a[r, k]
                    a[p, k] = c * apk - s * ark
                    a[r, k] = s * apk + c * ark
                for k in range(3):
                    vkp = v[k, p]
                    vkr = v[k, r]
                    v[k, p] = c * vkp - s * vkr
                    v[k, r] = s * vkp + c * vkr


@njit(cache=True)
def quadric_points(q, mean, corner, size, rcond):
    """Per cluster the minimiser of its quadric (rows of :func:`cluster_quadrics`) nearest ``mean``: the
    directions whose eigenvalue is below ``rcond`` times the largest are left at the mean (truncated
    pseudo-inverse, Lindstrom 2000); the point is clamped to the cell ``[corner, corner + size]``."""
    k = q.shape[0]
    out = np.empty((k, 3))
    a = np.empty((3, 3))
    v = np.empty((3, 3))
    r = np.empty(3)
    for c in range(k):
        a[0, 0] = q[c, 0]
        a[0, 1] = q[c, 1]
        a[0, 2] = q[c, 2]
        a[1, 1] = q[c, 3]
        a[1, 2] = q[c, 4]
        a[2, 2] = q[c, 5]
        a[1, 0] = a[0, 1]
        a[2, 0] = a[0, 2]
        a[2, 1] = a[1, 2]
        for i in range(3):
            r[i] = -(q[c, 6 + i] + a[i, 0] * mean[c, 0] + a[i, 1] * mean[c, 1] + a[i, 2] * mean[c, 2])
        _jacobi3(a, v)
        lmax = max(a[0, 0], max(a[1, 1], a[2, 2]))
        for d in range(3):
            out[c, d] = mean[c, d]
        if lmax > 0.0:
            for i in range(3):
                lam = a[i, i]
                if lam > rcond * lmax:
                    y = (v[0, i] * r[0] + v[1, i] * r[1] + v[2, i] * r[2]) / lam
                    for d in range(3):
                        out[c, d] += y * v[d, i]
        for d in range(3):
            out[c, d] = min(max(out[c, d], corner[c, d]), corner[c, d] + size)
    return out

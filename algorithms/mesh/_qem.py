"""Numba kernels of the quadric edge collapse (see :mod:`splatview.algorithms.mesh.qem`).

State of a run (all arrays, mutated in place by the kernels):

* ``X`` (N, d): each vertex's position followed by its scaled attributes; ``Q`` (N, nc) its quadric, packed
  as the upper triangle of the d x d matrix A (row by row), then b (d), then c: ``e(x) = x'Ax + 2b'x + c``.
* ``F`` (M, 3) faces, rewritten as vertices are replaced; ``falive`` (M,) bool.
* Vertex -> face lists in one buffer with slack: the faces of v are ``frefs[fstart[v]:fstart[v] + fcount[v]]``
  (dead faces are skipped when read); a collapse writes the kept vertex's new list at the buffer's end.
* Edges ``ends`` (E, 2) (-1 once gone), vertex -> edge lists the same way (``estart``, ``ecount``, ``erefs``).
* An indexed 8-ary min-heap of the edges: ``heap`` (edge ids) with their costs ``hkey`` beside them, and
  ``hpos`` (each edge's slot, -1: not queued), so that a cost changes in place. The placement is recomputed
  when an edge reaches the top (cheaper than storing it at every update).
* ``flags`` (N,) int8: 1 boundary vertex, 2 locked (on a non-manifold edge: never moved or removed).
* ``st`` (int64): faces alive, face target, collapses done, face buffer end, edge buffer end, heap size,
  stamp counter, record flag, optimal-placement flag; ``prm`` (float64): squared error bound (< 0: none),
  cosine of the largest normal rotation, least triangle quality, determinant tolerance, largest move.

Kernels compile with ``error_model="numpy"`` and the fastmath flags that keep NaN and infinity semantics
(contraction to FMA, reciprocal division, no signed zeros); the small helpers are inlined into the loops
(a call with array arguments costs reference counting, which was most of the time). An inlined helper
still pays an atomic incref/decref per array argument per call, so the helpers used in the collapse loop
take and return scalars (:func:`_eval3`, :func:`_face_ok`, :func:`_in3`) or are spelled out there (the
gather of a vertex's faces, the heap pop and cost update). The loop is otherwise bound by the latency of
scattered reads: the next edge on top of the heap has its data prefetched while the current one collapses.
"""
from __future__ import annotations

import numpy as np
from llvmlite import binding, ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

BOUNDARY = 1
LOCKED = 2
_LAST_SKIPS = 2000        # with one face to go, interior edges passed over while looking for a boundary one

ST_FACES, ST_TARGET, ST_DONE, ST_FEND, ST_EEND, ST_HSIZE, ST_STAMP, ST_RECORD, ST_OPTIMAL = range(9)
P_MAXERR2, P_COS, P_QUALITY, P_DET, P_MOVE = range(5)


# ----------------------------------------------------------------------------- set-up


# llvm.prefetch is named for opaque pointers ("p0") since LLVM 16; with an older LLVM the hint is left out
_PREFETCH = binding.llvm_version_info[0] >= 16


@intrinsic
def _prefetch(typingctx, arr, idx):
    """Hint the cache to fetch ``arr[idx]`` (the start of row idx of a 2-D array); no effect on results."""
    def codegen(context, builder, signature, args):
        if not _PREFETCH:
            return context.get_dummy_value()
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        zero = context.get_constant(types.intp, 0)
        index = context.cast(builder, args[1], signature.args[1], types.intp)
        ptr = cgutils.get_item_pointer(context, builder, aryty, ary, [index] + [zero] * (aryty.ndim - 1),
                                       wraparound=False)
        i32 = ir.IntType(32)
        i8p = ir.IntType(8).as_pointer()
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32]),
                                            "llvm.prefetch.p0")
        builder.call(fn, [builder.bitcast(ptr, i8p), i32(0), i32(3), i32(1)])     # read, all cache levels, data
        return context.get_dummy_value()
    return types.void(arr, idx), codegen


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"})
def build(F, falive, n):
    """Vertex -> face lists, the edges (face counts, one face each), vertex -> edge lists, vertex flags."""
    m = F.shape[0]
    fcount = np.zeros(n, np.int64)
    for f in range(m):
        if falive[f]:
            for c in range(3):
                fcount[F[f, c]] += 1
    fstart = np.empty(n, np.int64)
    acc = 0
    for v in range(n):
        fstart[v] = acc
        acc += fcount[v]
    frefs = np.empty(2 * acc + 1024, np.int32)
    fill = fstart.copy()
    for f in range(m):
        if falive[f]:
            for c in range(3):
                v = F[f, c]
                frefs[fill[v]] = f
                fill[v] += 1
    # edges (low, high) found from each low vertex's faces
    mark = np.full(n, -1, np.int64)
    slot = np.zeros(n, np.int64)
    cap = 3 * acc // 2 + 16
    ends = np.empty((cap, 2), np.int32)
    efaces = np.zeros(cap, np.int64)
    eface = np.zeros(cap, np.int64)
    ne = 0
    for u in range(n):
        for i in range(fstart[u], fstart[u] + fcount[u]):
            f = frefs[i]
            for c in range(3):
                w = F[f, c]
                if w <= u:
                    continue
                if mark[w] != u:
                    mark[w] = u
                    slot[w] = ne
                    ends[ne, 0] = u
                    ends[ne, 1] = w
                    eface[ne] = f
                    ne += 1
                efaces[slot[w]] += 1
    ends = ends[:ne].copy()
    efaces = efaces[:ne].copy()
    eface = eface[:ne].copy()
    ecount = np.zeros(n, np.int64)
    flags = np.zeros(n, np.int8)
    for e in range(ne):
        a, b = ends[e, 0], ends[e, 1]
        ecount[a] += 1
        ecount[b] += 1
        if efaces[e] == 1:
            flags[a] |= BOUNDARY
            flags[b] |= BOUNDARY
        elif efaces[e] > 2:
            flags[a] |= LOCKED
            flags[b] |= LOCKED
    estart = np.empty(n, np.int64)
    acc = 0
    for v in range(n):
        estart[v] = acc
        acc += ecount[v]
    erefs = np.empty(2 * acc + 1024, np.int32)
    fill = estart.copy()
    for e in range(ne):
        for j in range(2):
            v = ends[e, j]
            erefs[fill[v]] = e
            fill[v] += 1
    return fstart, fcount, frefs, ends, efaces, eface, estart, ecount, erefs, flags


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"}, inline="always")
def _qidx(i, j, d):
    return i * d - (i * (i - 1)) // 2 + (j - i)


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"})
def _add_plane(Q, v, nx, ny, nz, off, w, d):
    """Add w (n.x + off)^2 (a plane on the geometric coordinates) to Q[v]."""
    na = d * (d + 1) // 2
    nrm = (nx, ny, nz)
    for i in range(3):
        for j in range(i, 3):
            Q[v, _qidx(i, j, d)] += w * nrm[i] * nrm[j]
        Q[v, na + i] += w * off * nrm[i]
    Q[v, na + d] += w * off * off


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"})
def quadrics(X, F, falive, ends, efaces, eface, boundary_weight):
    """Area-weighted face quadrics (plane quadrics, or Garland-Heckbert 98 generalised quadrics over the
    attributes when d > 3) plus perpendicular planes along boundary edges (weight times squared length)."""
    n, d = X.shape
    na = d * (d + 1) // 2
    nc = na + d + 1
    Q = np.zeros((n, nc), np.float64)
    e1 = np.empty(d)
    e2 = np.empty(d)
    for f in range(F.shape[0]):
        if not falive[f]:
            continue
        a, b, c = F[f, 0], F[f, 1], F[f, 2]
        ux, uy, uz = X[b, 0] - X[a, 0], X[b, 1] - X[a, 1], X[b, 2] - X[a, 2]
        vx, vy, vz = X[c, 0] - X[a, 0], X[c, 1] - X[a, 1], X[c, 2] - X[a, 2]
        nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
        twice = np.sqrt(nx * nx + ny * ny + nz * nz)
        if twice <= 0.0:
            continue
        area = 0.5 * twice
        if d == 3:
            nx, ny, nz = nx / twice, ny / twice, nz / twice
            off = -(nx * X[a, 0] + ny * X[a, 1] + nz * X[a, 2])
            for v in (a, b, c):
                _add_plane(Q, v, nx, ny, nz, off, area, d)
            continue
        # generalised quadric: distance to the triangle's affine hull in R^d
        l1 = 0.0
        for i in range(d):
            e1[i] = X[b, i] - X[a, i]
            l1 += e1[i] * e1[i]
        l1 = np.sqrt(l1)
        if l1 <= 0.0:
            continue
        t = 0.0
        for i in range(d):
            e1[i] /= l1
            t += (X[c, i] - X[a, i]) * e1[i]
        l2 = 0.0
        for i in range(d):
            e2[i] = X[c, i] - X[a, i] - t * e1[i]
            l2 += e2[i] * e2[i]
        l2 = np.sqrt(l2)
        if l2 <= 1e-300:
            continue
        p1 = 0.0
        p2 = 0.0
        pp = 0.0
        for i in range(d):
            e2[i] /= l2
            p1 += X[a, i] * e1[i]
            p2 += X[a, i] * e2[i]
            pp += X[a, i] * X[a, i]
        for v in (a, b, c):
            for i in range(d):
                for j in range(i, d):
                    aij = -e1[i] * e1[j] - e2[i] * e2[j]
                    if i == j:
                        aij += 1.0
                    Q[v, _qidx(i, j, d)] += area * aij
                Q[v, na + i] += area * (p1 * e1[i] + p2 * e2[i] - X[a, i])
            Q[v, na + d] += area * (pp - p1 * p1 - p2 * p2)
    if boundary_weight > 0.0:
        for e in range(ends.shape[0]):
            if efaces[e] != 1:
                continue
            a, b = ends[e, 0], ends[e, 1]
            f = eface[e]
            p, q, r = F[f, 0], F[f, 1], F[f, 2]
            ux, uy, uz = X[q, 0] - X[p, 0], X[q, 1] - X[p, 1], X[q, 2] - X[p, 2]
            vx, vy, vz = X[r, 0] - X[p, 0], X[r, 1] - X[p, 1], X[r, 2] - X[p, 2]
            nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
            ex, ey, ez = X[b, 0] - X[a, 0], X[b, 1] - X[a, 1], X[b, 2] - X[a, 2]
            mx, my, mz = ey * nz - ez * ny, ez * nx - ex * nz, ex * ny - ey * nx
            lm = np.sqrt(mx * mx + my * my + mz * mz)
            if lm <= 0.0:
                continue
            mx, my, mz = mx / lm, my / lm, mz / lm
            off = -(mx * X[a, 0] + my * X[a, 1] + mz * X[a, 2])
            w = boundary_weight * (ex * ex + ey * ey + ez * ez)
            _add_plane(Q, a, mx, my, mz, off, w, d)
            _add_plane(Q, b, mx, my, mz, off, w, d)
    return Q


# ----------------------------------------------------------------------------- costs


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"}, inline="always")
def _qeval(q, x, d):
    na = d * (d + 1) // 2
    s = q[na + d]
    k = 0
    for i in range(d):
        xi = x[i]
        s += q[k] * xi * xi
        for j in range(i + 1, d):
            s += 2.0 * q[k + j - i] * xi * x[j]
        s += 2.0 * q[na + i] * xi
        k += d - i
    return s


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"})
def _solve(q, d, M, x, det_eps):
    """x = -A^-1 b; False when A is (nearly) singular."""
    na = d * (d + 1) // 2
    if d == 3:
        a00, a01, a02, a11, a12, a22 = q[0], q[1], q[2], q[3], q[4], q[5]
        c00 = a11 * a22 - a12 * a12
        c01 = a02 * a12 - a01 * a22
        c02 = a01 * a12 - a02 * a11
        det = a00 * c00 + a01 * c01 + a02 * c02
        tr = a00 + a11 + a22
        if not (abs(det) > det_eps * tr * tr * tr):
            return False
        c11 = a00 * a22 - a02 * a02
        c12 = a01 * a02 - a00 * a12
        c22 = a00 * a11 - a01 * a01
        b0, b1, b2 = q[6], q[7], q[8]
        inv = -1.0 / det
        x[0] = inv * (c00 * b0 + c01 * b1 + c02 * b2)
        x[1] = inv * (c01 * b0 + c11 * b1 + c12 * b2)
        x[2] = inv * (c02 * b0 + c12 * b1 + c22 * b2)
        return True
    w = d + 1
    scale = 0.0
    for i in range(d):
        for j in range(d):
            M[i * w + j] = q[_qidx(min(i, j), max(i, j), d)]
        M[i * w + d] = -q[na + i]
        scale = max(scale, abs(M[i * w + i]))
    if scale <= 0.0:
        return False
    tol = det_eps ** (1.0 / 3.0) * scale
    for col in range(d):
        piv = col
        big = abs(M[col * w + col])
        for r in range(col + 1, d):
            if abs(M[r * w + col]) > big:
                big = abs(M[r * w + col])
                piv = r
        if not (big > tol):
            return False
        if piv != col:
            for j in range(w):
                t = M[col * w + j]
                M[col * w + j] = M[piv * w + j]
                M[piv * w + j] = t
        inv = 1.0 / M[col * w + col]
        for r in range(col + 1, d):
            fct = M[r * w + col] * inv
            if fct != 0.0:
                for j in range(col, w):
                    M[r * w + j] -= fct * M[col * w + j]
    for i in range(d - 1, -1, -1):
        s = M[i * w + d]
        for j in range(i + 1, d):
            s -= M[i * w + j] * x[j]
        x[i] = s / M[i * w + i]
    return True


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"}, inline="always")
def _eval3(Q, X, a, b, optimal, det_eps, move):
    """Cost of collapsing edge (a, b) with plain 3-D quadrics, in scalars: (cost, kept end: 0 = a, 1 = b,
    placement x, y, z). Returning scalars rather than writing an array keeps reference counting out of the
    loops that inline it."""
    a00, a01, a02 = Q[a, 0] + Q[b, 0], Q[a, 1] + Q[b, 1], Q[a, 2] + Q[b, 2]
    a11, a12, a22 = Q[a, 3] + Q[b, 3], Q[a, 4] + Q[b, 4], Q[a, 5] + Q[b, 5]
    b0, b1, b2, cc = Q[a, 6] + Q[b, 6], Q[a, 7] + Q[b, 7], Q[a, 8] + Q[b, 8], Q[a, 9] + Q[b, 9]
    ax, ay, az = X[a, 0], X[a, 1], X[a, 2]
    bx, by, bz = X[b, 0], X[b, 1], X[b, 2]
    if optimal:
        c00 = a11 * a22 - a12 * a12
        c01 = a02 * a12 - a01 * a22
        c02 = a01 * a12 - a02 * a11
        det = a00 * c00 + a01 * c01 + a02 * c02
        tr = a00 + a11 + a22
        if abs(det) > det_eps * tr * tr * tr:
            c11 = a00 * a22 - a02 * a02
            c12 = a01 * a02 - a00 * a12
            c22 = a00 * a11 - a01 * a01
            inv = -1.0 / det
            px = inv * (c00 * b0 + c01 * b1 + c02 * b2)
            py = inv * (c01 * b0 + c11 * b1 + c12 * b2)
            pz = inv * (c02 * b0 + c12 * b1 + c22 * b2)
            mx, my, mz = px - 0.5 * (ax + bx), py - 0.5 * (ay + by), pz - 0.5 * (az + bz)
            dx, dy, dz = bx - ax, by - ay, bz - az
            if mx * mx + my * my + mz * mz <= move * move * (dx * dx + dy * dy + dz * dz):
                cost = (px * (a00 * px + 2.0 * (a01 * py + a02 * pz + b0)) + py * (a11 * py + 2.0 * (a12 * pz + b1))
                        + pz * (a22 * pz + 2.0 * b2) + cc)
                da = (px - ax) ** 2 + (py - ay) ** 2 + (pz - az) ** 2
                db = (px - bx) ** 2 + (py - by) ** 2 + (pz - bz) ** 2
                return max(cost, 0.0), (0 if da <= db else 1), px, py, pz
    ea = ax * (a00 * ax + 2.0 * (a01 * ay + a02 * az + b0)) + ay * (a11 * ay + 2.0 * (a12 * az + b1)) \
        + az * (a22 * az + 2.0 * b2) + cc
    eb = bx * (a00 * bx + 2.0 * (a01 * by + a02 * bz + b0)) + by * (a11 * by + 2.0 * (a12 * bz + b1)) \
        + bz * (a22 * bz + 2.0 * b2) + cc
    t = 0.0 if ea <= eb else 1.0
    if optimal:        # the quadric's minimum on the segment a + t (b - a)
        dx, dy, dz = bx - ax, by - ay, bz - az
        ux = a00 * dx + a01 * dy + a02 * dz
        uy = a01 * dx + a11 * dy + a12 * dz
        uz = a02 * dx + a12 * dy + a22 * dz
        h = dx * ux + dy * uy + dz * uz
        g = ax * ux + ay * uy + az * uz + b0 * dx + b1 * dy + b2 * dz
        if h > 0.0:
            t = min(max(-g / h, 0.0), 1.0)
            ce = ea + t * (2.0 * g + t * h)
            return max(ce, 0.0), (0 if t <= 0.5 else 1), ax + t * dx, ay + t * dy, az + t * dz
    if t == 0.0:
        return max(ea, 0.0), 0, ax, ay, az
    return max(eb, 0.0), 1, bx, by, bz


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"})
def _eval_general(Q, X, a, b, optimal, det_eps, move, q, M, x, tmp):
    """Cost of collapsing edge (a, b) with attributes (d > 3): (cost, kept end), the placement written to x;
    a call of its own (the cost of the solve dwarfs the call's)."""
    d = X.shape[1]
    nc = Q.shape[1]
    for i in range(nc):
        q[i] = Q[a, i] + Q[b, i]
    if optimal:
        if _solve(q, d, M, x, det_eps):
            l2 = 0.0
            m2 = 0.0
            for i in range(3):
                t = X[b, i] - X[a, i]
                l2 += t * t
                t = x[i] - 0.5 * (X[a, i] + X[b, i])
                m2 += t * t
            if m2 <= move * move * l2:
                for i in range(d):
                    if not np.isfinite(x[i]):
                        m2 = np.inf
                if m2 <= move * move * l2:
                    cost = _qeval(q, x, d)
                    da = 0.0
                    db = 0.0
                    for i in range(3):
                        da += (x[i] - X[a, i]) ** 2
                        db += (x[i] - X[b, i]) ** 2
                    return max(cost, 0.0), (0 if da <= db else 1)
        # the best point of the segment: e(a + t (b - a)), a quadratic in t
        na = d * (d + 1) // 2
        for i in range(d):
            tmp[i] = q[na + i]
            for j in range(d):
                tmp[i] += q[_qidx(min(i, j), max(i, j), d)] * X[a, j]
        g = 0.0
        h = 0.0
        for i in range(d):
            di = X[b, i] - X[a, i]
            g += tmp[i] * di
            s = 0.0
            for j in range(d):
                s += q[_qidx(min(i, j), max(i, j), d)] * (X[b, j] - X[a, j])
            h += s * di
        t = 0.0
        if h > 0.0:
            t = min(max(-g / h, 0.0), 1.0)
        else:
            for i in range(d):
                x[i] = X[b, i]
            if _qeval(q, x, d) < _qeval(q, X[a], d):
                t = 1.0
        for i in range(d):
            x[i] = X[a, i] + t * (X[b, i] - X[a, i])
        return max(_qeval(q, x, d), 0.0), (0 if t <= 0.5 else 1)
    ca = _qeval(q, X[a], d)
    cb = _qeval(q, X[b], d)
    if ca <= cb:
        for i in range(d):
            x[i] = X[a, i]
        return max(ca, 0.0), 0
    for i in range(d):
        x[i] = X[b, i]
    return max(cb, 0.0), 1


# ----------------------------------------------------------------------------- indexed heap
# An 8-ary min-heap of edge ids with the keys in a parallel array (the 8 children's keys fill one cache line);
# hpos[e] is edge e's slot, -1 when not queued.


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"}, inline="always")
def _up(heap, hkey, hpos, i, e, k):
    while i > 0:
        p = (i - 1) >> 3
        if hkey[p] <= k:
            break
        pe = heap[p]
        heap[i] = pe
        hkey[i] = hkey[p]
        hpos[pe] = i
        i = p
    heap[i] = e
    hkey[i] = k
    hpos[e] = i


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"}, inline="always")
def _down(heap, hkey, hpos, i, e, k, size):
    while True:
        c = 8 * i + 1
        if c >= size:
            break
        best = c
        bk = hkey[c]
        for j in range(c + 1, min(c + 8, size)):
            if hkey[j] < bk:
                bk = hkey[j]
                best = j
        if bk >= k:
            break
        be = heap[best]
        heap[i] = be
        hkey[i] = bk
        hpos[be] = i
        i = best
    heap[i] = e
    hkey[i] = k
    hpos[e] = i


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"}, inline="always")
def _heap_remove(heap, hkey, hpos, e, size):
    i = hpos[e]
    if i < 0:
        return size
    hpos[e] = -1
    size -= 1
    if i < size:
        le = heap[size]
        lk = hkey[size]
        if i > 0 and lk < hkey[(i - 1) >> 3]:
            _up(heap, hkey, hpos, i, le, lk)
        else:
            _down(heap, hkey, hpos, i, le, lk, size)
    return size


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"}, inline="always")
def _heap_set(heap, hkey, hpos, e, value, size):
    """Queue edge e with cost value (or change its cost); returns the new size."""
    i = hpos[e]
    if i < 0:
        _up(heap, hkey, hpos, size, e, value)
        return size + 1
    if value < hkey[i]:
        _up(heap, hkey, hpos, i, e, value)
    else:
        _down(heap, hkey, hpos, i, e, value, size)
    return size


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"})
def init_queue(Q, X, ends, flags, optimal, det_eps, move, hkey, heap, hpos):
    """Costs of every edge between unlocked vertices, heapified; returns the heap's size."""
    d = X.shape[1]
    nc = Q.shape[1]
    q = np.empty(nc)
    M = np.empty(d * (d + 1))
    x = np.empty(d)
    tmp = np.empty(d)
    size = 0
    for e in range(ends.shape[0]):
        a, b = ends[e, 0], ends[e, 1]
        hpos[e] = -1
        if (flags[a] | flags[b]) & LOCKED:
            continue
        if d == 3:
            cost, kb, t0, t1, t2 = _eval3(Q, X, a, b, optimal, det_eps, move)
        else:
            cost, kb = _eval_general(Q, X, a, b, optimal, det_eps, move, q, M, x, tmp)
        hkey[size] = cost
        heap[size] = e
        hpos[e] = size
        size += 1
    for i in range((size - 2) // 8, -1, -1):
        _down(heap, hkey, hpos, i, heap[i], hkey[i], size)
    return size


# ----------------------------------------------------------------------------- collapses


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"})
def _requeue(heap, hkey, hpos, edges, costs, count, size):
    """Put edges passed over back into the queue; returns the new size."""
    for i in range(count):
        size = _heap_set(heap, hkey, hpos, edges[i], costs[i], size)
    return size


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"})
def _compact(buf, start, count, alive, need):
    """Copy the live lists into a fresh buffer with room for ``need`` more; returns (buffer, end)."""
    live = 0
    for v in range(start.shape[0]):
        if alive[v]:
            live += count[v]
    nb = np.empty(max(2 * live + need + 1024, buf.shape[0]), buf.dtype)
    end = 0
    for v in range(start.shape[0]):
        if alive[v]:
            s = start[v]
            for i in range(count[v]):
                nb[end + i] = buf[s + i]
            start[v] = end
            end += count[v]
        else:
            count[v] = 0
    return nb, end


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"}, inline="always")
def _has(F, f, v):
    return F[f, 0] == v or F[f, 1] == v or F[f, 2] == v


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"}, inline="always")
def _tri(ax, ay, az, bx, by, bz, cx, cy, cz):
    """A triangle's normal (unnormalised, twice the area long), its squared length and the sum of the
    squared edge lengths."""
    ux, uy, uz = bx - ax, by - ay, bz - az
    vx, vy, vz = cx - ax, cy - ay, cz - az
    nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    s = ux * ux + uy * uy + uz * uz + vx * vx + vy * vy + vz * vz + (cx - bx) ** 2 + (cy - by) ** 2 + (cz - bz) ** 2
    return nx, ny, nz, nx * nx + ny * ny + nz * nz, s


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"}, inline="always")
def _face_ok(X, a, b, c, mv, px, py, pz, cos_min, q_min):
    """Whether face (a, b, c) (not on the collapsing edge) stays well shaped when vertex mv moves to
    (px, py, pz): its normal turns by less than acos(cos_min) and its quality (4 sqrt(3) area / sum of squared
    edges) is at least q_min or no worse than before. Compared in squares (no roots). (One array argument:
    each costs reference counting per call.)"""
    ox, oy, oz, o2, so = _tri(X[a, 0], X[a, 1], X[a, 2], X[b, 0], X[b, 1], X[b, 2], X[c, 0], X[c, 1], X[c, 2])
    if a == mv:
        nx, ny, nz, n2, sn = _tri(px, py, pz, X[b, 0], X[b, 1], X[b, 2], X[c, 0], X[c, 1], X[c, 2])
    elif b == mv:
        nx, ny, nz, n2, sn = _tri(X[a, 0], X[a, 1], X[a, 2], px, py, pz, X[c, 0], X[c, 1], X[c, 2])
    else:
        nx, ny, nz, n2, sn = _tri(X[a, 0], X[a, 1], X[a, 2], X[b, 0], X[b, 1], X[b, 2], px, py, pz)
    if not (n2 > 0.0):
        return False
    if o2 > 0.0:
        dot = nx * ox + ny * oy + nz * oz
        t = cos_min * cos_min * o2 * n2
        if cos_min >= 0.0:
            if dot < 0.0 or dot * dot < t:
                return False
        elif dot < 0.0 and dot * dot > t:
            return False
    if 12.0 * n2 < q_min * q_min * sn * sn:          # quality below q_min ...
        if so > 0.0 and n2 * so * so < o2 * sn * sn:  # ... and worse than before
            return False
    return True


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"}, inline="always")
def _in3(t0, t1, t2, v):
    """Whether v is one of the three corners (scalars: an inlined helper with array arguments costs reference
    counting on every call)."""
    return t0 == v or t1 == v or t2 == v


@njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "nsz"})
def collapse_chunk(X, Q, F, falive, fstart, fcount, frefs, ends, estart, ecount, erefs, flags, valive,
                   hkey, heap, hpos, mark, mark2, st, prm, rec_pair, rec_pos, budget):
    """Collapse edges cheapest first until the face target, an empty queue or ``budget`` collapses.

    Returns (frefs, erefs) (new buffers when they had to grow).
    """
    d = X.shape[1]
    nc = Q.shape[1]
    q = np.empty(nc)
    M = np.empty(d * (d + 1))
    x = np.empty(d)
    tmp = np.empty(d)
    kb_ = np.empty(64, np.int32)
    kv = np.empty((64, 3), np.int32)
    rb = np.empty(64, np.int32)
    rv = np.empty((64, 3), np.int32)
    optimal = st[ST_OPTIMAL] != 0
    record = st[ST_RECORD] != 0
    maxerr2 = prm[P_MAXERR2]
    cos_min = prm[P_COS]
    q_min = prm[P_QUALITY]
    det_eps = prm[P_DET]
    move = prm[P_MOVE]
    hsize = st[ST_HSIZE]
    stamp = st[ST_STAMP]
    fend = st[ST_FEND]
    eend = st[ST_EEND]
    nfaces = st[ST_FACES]
    target = st[ST_TARGET]
    done = 0
    skips = 0
    skipped = np.empty(_LAST_SKIPS, np.int64)
    skipped_cost = np.empty(_LAST_SKIPS)
    while nfaces > target and done < budget:
        if hsize == 0:
            if skips <= 0:
                break
            hsize = _requeue(heap, hkey, hpos, skipped, skipped_cost, skips, hsize)    # no boundary edge would do
            skips = -1
        e = heap[0]
        cost = hkey[0]
        # pop the root (spelled out, like the cost update below: arrays passed through inlined helpers cost
        # an atomic incref/decref per call): the last entry sinks from the root
        hpos[e] = -1
        hsize -= 1
        if hsize > 0:
            he = heap[hsize]
            hk = hkey[hsize]
            i = 0
            if True:
                while True:
                    c = 8 * i + 1
                    if c >= hsize:
                        break
                    best = c
                    bk = hkey[c]
                    for j in range(c + 1, min(c + 8, hsize)):
                        if hkey[j] < bk:
                            bk = hkey[j]
                            best = j
                    if bk >= hk:
                        break
                    be = heap[best]
                    heap[i] = be
                    hkey[i] = bk
                    hpos[be] = i
                    i = best
            heap[i] = he
            hkey[i] = hk
            hpos[he] = i
        a, b = ends[e, 0], ends[e, 1]
        if a < 0:
            continue
        # the next edge on top is most likely the next one collapsed: its data is fetched in stages while
        # this collapse runs (ends now, the ends' rows below, their lists after the apply, the faces and
        # edges on the lists at the end); the loop is bound by the latency of these scattered reads
        nxt = heap[0] if hsize > 0 else -1
        if nxt >= 0:
            _prefetch(ends, nxt)
        if maxerr2 >= 0.0:
            w = 0.0
            for i in range(3):
                ii = _qidx(i, i, d)
                w += Q[a, ii] + Q[b, ii]
            if w > 0.0 and cost > maxerr2 * w:
                continue
        if d == 3:                           # the placement again (scalars: fewer array arguments to count)
            cost, kb, x[0], x[1], x[2] = _eval3(Q, X, a, b, optimal, det_eps, move)
        else:
            cost, kb = _eval_general(Q, X, a, b, optimal, det_eps, move, q, M, x, tmp)
        if kb == 0:
            k, r = a, b
        else:
            k, r = b, a
        stamp += 1
        # the live faces of r and k and their corners (spelled out: arrays through an inlined helper cost
        # reference counting on every call)
        if fcount[r] > rb.shape[0]:
            rb = np.empty(2 * fcount[r], np.int32)
            rv = np.empty((2 * fcount[r], 3), np.int32)
        if fcount[k] > kb_.shape[0]:
            kb_ = np.empty(2 * fcount[k], np.int32)
            kv = np.empty((2 * fcount[k], 3), np.int32)
        nr = 0
        for i in range(fstart[r], fstart[r] + fcount[r]):
            f = frefs[i]
            if falive[f]:
                rb[nr] = f
                rv[nr, 0] = F[f, 0]
                rv[nr, 1] = F[f, 1]
                rv[nr, 2] = F[f, 2]
                nr += 1
        nk = 0
        for i in range(fstart[k], fstart[k] + fcount[k]):
            f = frefs[i]
            if falive[f]:
                kb_[nk] = f
                kv[nk, 0] = F[f, 0]
                kv[nk, 1] = F[f, 1]
                kv[nk, 2] = F[f, 2]
                nk += 1
        for i in range(nr):                  # the neighbours' positions and quadrics, read by the checks and
            for c in range(3):               # when k's edges are re-costed
                _prefetch(X, rv[i, c])
                _prefetch(Q, rv[i, c])
        for i in range(nk):
            for c in range(3):
                _prefetch(X, kv[i, c])
                _prefetch(Q, kv[i, c])
        pa = -1
        pb = -1
        if nxt >= 0:
            pa, pb = ends[nxt, 0], ends[nxt, 1]
            if pa >= 0:
                for p in (pa, pb):
                    _prefetch(Q, p)
                    _prefetch(X, p)
                    _prefetch(fstart, p)
                    _prefetch(fcount, p)
                    _prefetch(estart, p)
                    _prefetch(ecount, p)
        # -- link condition: the common neighbours of k and r are exactly the edge's opposite vertices
        nopp = 0
        o0 = -1
        o1 = -1
        ok = True
        for i in range(nr):
            shared = _in3(rv[i, 0], rv[i, 1], rv[i, 2], k)
            for c in range(3):
                w = rv[i, c]
                if w == r or w == k:
                    continue
                if shared:
                    if nopp == 0:
                        o0 = w
                    elif nopp == 1:
                        o1 = w
                    else:
                        ok = False
                    nopp += 1
                mark[w] = stamp
        if not ok or nopp == 0 or o0 == o1:
            continue
        if nopp == 2 and (flags[k] & BOUNDARY) and (flags[r] & BOUNDARY):
            continue
        if nopp == 2 and nfaces - target == 1 and skips >= 0:
            skipped[skips] = e                    # one face to go: look for a boundary edge first
            skipped_cost[skips] = cost
            skips += 1
            if skips == _LAST_SKIPS:
                hsize = _requeue(heap, hkey, hpos, skipped, skipped_cost, skips, hsize)
                skips = -1
            continue
        r_c = False                               # a face of r off the edge holds the first opposite vertex
        r_cd = False                              # ... holds both
        for i in range(nr):
            if _in3(rv[i, 0], rv[i, 1], rv[i, 2], k):
                continue
            if _in3(rv[i, 0], rv[i, 1], rv[i, 2], o0):
                r_c = True
                if nopp == 2 and _in3(rv[i, 0], rv[i, 1], rv[i, 2], o1):
                    r_cd = True
        k_c = False
        k_cd = False
        for i in range(nk):
            if _in3(kv[i, 0], kv[i, 1], kv[i, 2], r):
                continue
            for c in range(3):
                w = kv[i, c]
                if w != k and mark[w] == stamp:
                    if w == o0:
                        k_c = True
                    elif w != o1:
                        ok = False
            if nopp == 2 and _in3(kv[i, 0], kv[i, 1], kv[i, 2], o0) and _in3(kv[i, 0], kv[i, 1], kv[i, 2], o1):
                k_cd = True
        if not ok:
            continue
        if nopp == 2 and k_cd and r_cd:          # a tetrahedron
            continue
        if nopp == 1 and not k_c and not r_c:    # a lone triangle
            continue
        # -- no face turns over or becomes a sliver
        px, py, pz = x[0], x[1], x[2]
        if optimal:
            for i in range(nk):
                t0, t1, t2 = kv[i, 0], kv[i, 1], kv[i, 2]
                if not _in3(t0, t1, t2, r) and not _face_ok(X, t0, t1, t2, k, px, py, pz, cos_min, q_min):
                    ok = False
                    break
        if ok:
            for i in range(nr):
                t0, t1, t2 = rv[i, 0], rv[i, 1], rv[i, 2]
                if not _in3(t0, t1, t2, k) and not _face_ok(X, t0, t1, t2, r, px, py, pz, cos_min, q_min):
                    ok = False
                    break
        if not ok:
            continue
        # -- apply: faces
        need = nk + nr
        if fend + need > frefs.shape[0]:
            frefs, fend = _compact(frefs, fstart, fcount, valive, need)
        start = fend
        for i in range(nk):
            f = kb_[i]
            if _in3(kv[i, 0], kv[i, 1], kv[i, 2], r):
                falive[f] = False
                nfaces -= 1
            else:
                frefs[fend] = f
                fend += 1
        for i in range(nr):
            if _in3(rv[i, 0], rv[i, 1], rv[i, 2], k):
                continue
            f = rb[i]
            for c in range(3):
                if rv[i, c] == r:
                    F[f, c] = k
            frefs[fend] = f
            fend += 1
        fstart[k] = start
        fcount[k] = fend - start
        fcount[r] = 0
        valive[r] = False
        for i in range(d):
            X[k, i] = x[i]
        for i in range(nc):
            Q[k, i] += Q[r, i]
        flags[k] |= flags[r]
        # -- edges: r's edges move to k unless k has one to the same vertex
        need = ecount[k] + ecount[r]
        if eend + need > erefs.shape[0]:
            erefs, eend = _compact(erefs, estart, ecount, valive, need)
        start = eend
        for i in range(estart[k], estart[k] + ecount[k]):
            g = erefs[i]
            if ends[g, 0] < 0:
                continue
            w = ends[g, 0] + ends[g, 1] - k
            if w == r:
                hsize = _heap_remove(heap, hkey, hpos, g, hsize)
                ends[g, 0] = -1
                ends[g, 1] = -1
                continue
            mark2[w] = stamp
            erefs[eend] = g
            eend += 1
        for i in range(estart[r], estart[r] + ecount[r]):
            g = erefs[i]
            if ends[g, 0] < 0:
                continue
            w = ends[g, 0] + ends[g, 1] - r
            if mark2[w] == stamp:
                hsize = _heap_remove(heap, hkey, hpos, g, hsize)
                ends[g, 0] = -1
                ends[g, 1] = -1
                continue
            if ends[g, 0] == r:
                ends[g, 0] = k
            else:
                ends[g, 1] = k
            erefs[eend] = g
            eend += 1
        estart[k] = start
        ecount[k] = eend - start
        ecount[r] = 0
        if pa >= 0:
            for p in (pa, pb):
                if fcount[p] > 0:
                    _prefetch(frefs, fstart[p])
                    _prefetch(frefs, fstart[p] + fcount[p] - 1)
                if ecount[p] > 0:
                    _prefetch(erefs, estart[p])
                    _prefetch(erefs, estart[p] + ecount[p] - 1)
        if record:
            j = st[ST_DONE]
            rec_pair[j, 0] = k
            rec_pair[j, 1] = r
            for i in range(3):
                rec_pos[j, i] = x[i]
        st[ST_DONE] += 1
        done += 1
        # -- new costs of k's edges
        for i in range(estart[k], estart[k] + ecount[k]):
            g = erefs[i]
            u, w = ends[g, 0], ends[g, 1]
            if (flags[u] | flags[w]) & LOCKED:
                continue
            if d == 3:
                c2, kb, t0, t1, t2 = _eval3(Q, X, u, w, optimal, det_eps, move)
            else:
                c2, kb = _eval_general(Q, X, u, w, optimal, det_eps, move, q, M, x, tmp)
            i = hpos[g]
            if i < 0:
                i = hsize
                hsize += 1
            he = g
            hk = c2
            if i > 0 and hk < hkey[(i - 1) >> 3]:
                while i > 0:
                    p = (i - 1) >> 3
                    if hkey[p] <= hk:
                        break
                    pe = heap[p]
                    heap[i] = pe
                    hkey[i] = hkey[p]
                    hpos[pe] = i
                    i = p
            else:
                while True:
                    c = 8 * i + 1
                    if c >= hsize:
                        break
                    best = c
                    bk = hkey[c]
                    for j in range(c + 1, min(c + 8, hsize)):
                        if hkey[j] < bk:
                            bk = hkey[j]
                            best = j
                    if bk >= hk:
                        break
                    be = heap[best]
                    heap[i] = be
                    hkey[i] = bk
                    hpos[be] = i
                    i = best
            heap[i] = he
            hkey[i] = hk
            hpos[he] = i
        if pa >= 0:
            for p in (pa, pb):
                for i in range(fstart[p], fstart[p] + fcount[p]):
                    _prefetch(F, frefs[i])
                    _prefetch(falive, frefs[i])
                for i in range(estart[p], estart[p] + ecount[p]):
                    _prefetch(ends, erefs[i])
    st[ST_HSIZE] = hsize
    st[ST_STAMP] = stamp
    st[ST_FEND] = fend
    st[ST_EEND] = eend
    st[ST_FACES] = nfaces
    return frefs, erefs

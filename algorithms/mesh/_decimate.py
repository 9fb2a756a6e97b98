"""Numba kernels of vertex-removal decimation (Schroeder, Zarge and Lorensen 1992), shared with the
simplification envelopes: the dynamic mesh (faces with per-vertex face lists), vertex classification and
error, recursive loop splitting, the admissibility checks and the priority queue."""
from __future__ import annotations

import numpy as np
from numba import njit

from splatview.algorithms.mesh._envelope import cover_input, envelope_accepts, gather_pieces

#: faces per vertex at most (a removal that would give a vertex more is refused)
CAP = 40
MAXLOOP = CAP + 2
PBUF = 4 * MAXLOOP * MAXLOOP

SIMPLE, BOUNDARY, CREASE, FIXED = 0, 1, 2, 3


@njit(cache=True)
def _ring(v, F, vf, vfn, ra, rb, rf, loop, lfaces):
    """The ordered loop around v: (kind, size) with kind 0 a closed cycle, 1 a boundary chain (size faces + 1
    vertices), -1 not a manifold disk or half-disk."""
    n = vfn[v]
    if n == 0:
        return -1, 0
    for k in range(n):
        f = vf[v, k]
        a, b, c = F[f, 0], F[f, 1], F[f, 2]
        if a == v:
            x, y = b, c
        elif b == v:
            x, y = c, a
        else:
            x, y = a, b
        ra[k] = x
        rb[k] = y
        rf[k] = f
    for i in range(n):
        for j in range(i + 1, n):
            if ra[i] == ra[j] or rb[i] == rb[j]:
                return -1, 0
    start = -1
    cnt = 0
    for i in range(n):
        found = False
        for j in range(n):
            if rb[j] == ra[i]:
                found = True
                break
        if not found:
            start = i
            cnt += 1
    if cnt > 1:
        return -1, 0
    kind = 1 if cnt == 1 else 0
    if start < 0:
        start = 0
    cur = start
    for step in range(n):
        loop[step] = ra[cur]
        lfaces[step] = rf[cur]
        if step == n - 1:
            break
        nv = rb[cur]
        nxt = -1
        for j in range(n):
            if ra[j] == nv:
                nxt = j
                break
        if nxt < 0:
            return -1, 0
        cur = nxt
    size = n
    if kind == 1:
        loop[n] = rb[cur]
        size = n + 1
    elif rb[cur] != loop[0]:
        return -1, 0
    for i in range(size):
        for j in range(i + 1, size):
            if loop[i] == loop[j]:
                return -1, 0
    return kind, size


@njit(cache=True)
def _plane(V, F, v, lfaces, k0, cnt, nf, out):
    """Area-weighted normal (out[0:3], unit) and centre (out[3:6]) of ``cnt`` faces lfaces[k0...] (cyclic
    mod nf)."""
    nx = ny = nz = 0.0
    cx = cy = cz = 0.0
    area = 0.0
    k = k0
    for _ in range(cnt):
        f = lfaces[k % nf]
        a, b, c = F[f, 0], F[f, 1], F[f, 2]
        ux, uy, uz = V[b, 0] - V[a, 0], V[b, 1] - V[a, 1], V[b, 2] - V[a, 2]
        wx, wy, wz = V[c, 0] - V[a, 0], V[c, 1] - V[a, 1], V[c, 2] - V[a, 2]
        qx, qy, qz = uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx
        ar = 0.5 * np.sqrt(qx * qx + qy * qy + qz * qz)
        nx += qx
        ny += qy
        nz += qz
        cx += ar * (V[a, 0] + V[b, 0] + V[c, 0]) / 3.0
        cy += ar * (V[a, 1] + V[b, 1] + V[c, 1]) / 3.0
        cz += ar * (V[a, 2] + V[b, 2] + V[c, 2]) / 3.0
        area += ar
        k += 1
    ln = np.sqrt(nx * nx + ny * ny + nz * nz)
    if ln <= 0.0 or area <= 0.0:
        return False
    out[0], out[1], out[2] = nx / ln, ny / ln, nz / ln
    out[3], out[4], out[5] = cx / area, cy / area, cz / area
    return True


@njit(cache=True)
def _line_dist(V, v, a, b):
    dx, dy, dz = V[b, 0] - V[a, 0], V[b, 1] - V[a, 1], V[b, 2] - V[a, 2]
    px, py, pz = V[v, 0] - V[a, 0], V[v, 1] - V[a, 1], V[v, 2] - V[a, 2]
    ll = dx * dx + dy * dy + dz * dz
    if ll <= 0.0:
        return np.sqrt(px * px + py * py + pz * pz)
    t = (px * dx + py * dy + pz * dz) / ll
    qx, qy, qz = px - t * dx, py - t * dy, pz - t * dz
    return np.sqrt(qx * qx + qy * qy + qz * qz)


@njit(cache=True)
def _classify(v, V, F, vf, vfn, cosf, fixed, envelope, ra, rb, rf, loop, lfaces, pl, fpos, fn):
    """(class, error, loop kind, loop size): SIMPLE by the distance to the average plane, BOUNDARY and
    CREASE by the distance to the line through their boundary / feature neighbours; FIXED is never removed
    (corners, complex vertices). Feature edges are the vertex's current edges whose two faces' normals
    differ by more than the feature angle (``cosf`` its cosine). In envelope mode corners count as SIMPLE
    (the envelope decides)."""
    if fixed[v]:
        return FIXED, np.inf, -1, 0
    kind, size = _ring(v, F, vf, vfn, ra, rb, rf, loop, lfaces)
    if kind < 0:
        return FIXED, np.inf, kind, size
    nf = size if kind == 0 else size - 1
    for k in range(nf):
        f = lfaces[k]
        a, b, c = F[f, 0], F[f, 1], F[f, 2]
        ux, uy, uz = V[b, 0] - V[a, 0], V[b, 1] - V[a, 1], V[b, 2] - V[a, 2]
        wx, wy, wz = V[c, 0] - V[a, 0], V[c, 1] - V[a, 1], V[c, 2] - V[a, 2]
        qx, qy, qz = uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx
        ln = np.sqrt(qx * qx + qy * qy + qz * qz)
        if ln <= 0.0:
            return FIXED, np.inf, kind, size
        fn[k, 0], fn[k, 1], fn[k, 2] = qx / ln, qy / ln, qz / ln
    nfe = 0
    k0 = 0 if kind == 0 else 1
    k1 = size if kind == 0 else size - 1
    for k in range(k0, k1):
        h = (k - 1) % nf
        if fn[h, 0] * fn[k, 0] + fn[h, 1] * fn[k, 1] + fn[h, 2] * fn[k, 2] < cosf:
            if nfe < 2:
                fpos[nfe] = k
            nfe += 1
    if kind == 1:
        if size < 3 or (nfe > 0 and not envelope):
            return FIXED, np.inf, kind, size
        return BOUNDARY, _line_dist(V, v, loop[0], loop[size - 1]), kind, size
    if size < 3:
        return FIXED, np.inf, kind, size
    if nfe == 2:
        i, j = fpos[0], fpos[1]
        return CREASE, _line_dist(V, v, loop[i], loop[j]), kind, size
    if nfe != 0 and not envelope:
        return FIXED, np.inf, kind, size
    if not _plane(V, F, v, lfaces, 0, size, size, pl):
        return FIXED, np.inf, kind, size
    d = abs(pl[0] * (V[v, 0] - pl[3]) + pl[1] * (V[v, 1] - pl[4]) + pl[2] * (V[v, 2] - pl[5]))
    return SIMPLE, d, kind, size


@njit(cache=True)
def _triangulate(V, poly, m, nx, ny, nz, aspect_min, tris, ntri, pbuf, pst, plen):
    """Recursive loop splitting: the split line (i, j) whose plane (through it, perpendicular to the
    average plane) separates the two halves with the best aspect (least distance of a loop vertex to the
    plane over the split length); new triangles appended to tris; -1 when some loop has no valid split."""
    for k in range(m):
        pbuf[k] = poly[k]
    used = m
    pst[0] = 0
    plen[0] = m
    top = 1
    while top > 0:
        top -= 1
        s = pst[top]
        L = plen[top]
        if L == 3:
            tris[ntri, 0] = pbuf[s]
            tris[ntri, 1] = pbuf[s + 1]
            tris[ntri, 2] = pbuf[s + 2]
            ntri += 1
            continue
        best = -1.0
        bi = -1
        bj = -1
        for i in range(L):
            pi = pbuf[s + i]
            for j in range(i + 2, L):
                if i == 0 and j == L - 1:
                    continue
                pj = pbuf[s + j]
                dx, dy, dz = V[pj, 0] - V[pi, 0], V[pj, 1] - V[pi, 1], V[pj, 2] - V[pi, 2]
                sx, sy, sz = dy * nz - dz * ny, dz * nx - dx * nz, dx * ny - dy * nx
                ln = np.sqrt(sx * sx + sy * sy + sz * sz)
                dl = np.sqrt(dx * dx + dy * dy + dz * dz)
                if ln <= 0.0 or dl <= 0.0:
                    continue
                sx, sy, sz = sx / ln, sy / ln, sz / ln
                mn = np.inf
                ok = True
                for k in range(L):
                    if k == i or k == j:
                        continue
                    pk = pbuf[s + k]
                    dk = sx * (V[pk, 0] - V[pi, 0]) + sy * (V[pk, 1] - V[pi, 1]) + sz * (V[pk, 2] - V[pi, 2])
                    inside = k > i and k < j
                    if (inside and dk <= 0.0) or (not inside and dk >= 0.0):
                        ok = False
                        break
                    if abs(dk) < mn:
                        mn = abs(dk)
                if not ok:
                    # the same split with the halves on the other sides
                    ok = True
                    mn = np.inf
                    for k in range(L):
                        if k == i or k == j:
                            continue
                        pk = pbuf[s + k]
                        dk = sx * (V[pk, 0] - V[pi, 0]) + sy * (V[pk, 1] - V[pi, 1]) + sz * (V[pk, 2] - V[pi, 2])
                        inside = k > i and k < j
                        if (inside and dk >= 0.0) or (not inside and dk <= 0.0):
                            ok = False
                            break
                        if abs(dk) < mn:
                            mn = abs(dk)
                if not ok:
                    continue
                asp = mn / dl
                if asp > best:
                    best = asp
                    bi = i
                    bj = j
        if bi < 0 or best < aspect_min:
            return -1
        if used + L + 2 > len(pbuf) or top + 2 > len(pst):
            return -1
        # half one: bi..bj
        st1 = used
        for k in range(bi, bj + 1):
            pbuf[used] = pbuf[s + k]
            used += 1
        pst[top] = st1
        plen[top] = bj - bi + 1
        top += 1
        st2 = used
        for k in range(bj, L):
            pbuf[used] = pbuf[s + k]
            used += 1
        for k in range(0, bi + 1):
            pbuf[used] = pbuf[s + k]
            used += 1
        pst[top] = st2
        plen[top] = L - bj + bi + 1
        top += 1
    return ntri


@njit(cache=True)
def _tri_ok(V, a, b, c, nx, ny, nz):
    ux, uy, uz = V[b, 0] - V[a, 0], V[b, 1] - V[a, 1], V[b, 2] - V[a, 2]
    wx, wy, wz = V[c, 0] - V[a, 0], V[c, 1] - V[a, 1], V[c, 2] - V[a, 2]
    qx, qy, qz = uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx
    ln = np.sqrt(qx * qx + qy * qy + qz * qz)
    if ln <= 0.0:
        return False
    return (qx * nx + qy * ny + qz * nz) / ln > 1e-6


@njit(cache=True)
def _has_edge(v, p, q, F, vf, vfn):
    """Whether an existing face not on v has the edge (p, q)."""
    for k in range(vfn[p]):
        f = vf[p, k]
        a, b, c = F[f, 0], F[f, 1], F[f, 2]
        if a == v or b == v or c == v:
            continue
        if a == q or b == q or c == q:
            return True
    return False


@njit(cache=True)
def _has_face(v, a, b, c, F, vf, vfn):
    for k in range(vfn[a]):
        f = vf[a, k]
        x, y, z = F[f, 0], F[f, 1], F[f, 2]
        if x == v or y == v or z == v:
            continue
        if (x == b or y == b or z == b) and (x == c or y == c or z == c):
            return True
    return False


@njit(cache=True)
def _hpush(hk, hv, hver, st, key, v, ver, version, valive):
    n = st[0]
    if n >= len(hk):               # compact: keep the live entries, heapify
        m = 0
        for i in range(n):
            u = hv[i]
            if valive[u] and hver[i] == version[u]:
                hk[m] = hk[i]
                hv[m] = u
                hver[m] = hver[i]
                m += 1
        n = m
        for i in range(n // 2 - 1, -1, -1):
            _sift_down(hk, hv, hver, i, n)
        if n >= len(hk):
            return
    i = n
    hk[i] = key
    hv[i] = v
    hver[i] = ver
    while i > 0:
        p = (i - 1) // 2
        if hk[p] <= hk[i]:
            break
        hk[p], hk[i] = hk[i], hk[p]
        hv[p], hv[i] = hv[i], hv[p]
        hver[p], hver[i] = hver[i], hver[p]
        i = p
    st[0] = n + 1


@njit(cache=True)
def _sift_down(hk, hv, hver, i, n):
    while True:
        l = 2 * i + 1
        if l >= n:
            break
        r = l + 1
        c = l
        if r < n and hk[r] < hk[l]:
            c = r
        if hk[i] <= hk[c]:
            break
        hk[c], hk[i] = hk[i], hk[c]
        hv[c], hv[i] = hv[i], hv[c]
        hver[c], hver[i] = hver[i], hver[c]
        i = c


@njit(cache=True)
def _hpop(hk, hv, hver, st):
    n = st[0]
    key, v, ver = hk[0], hv[0], hver[0]
    n -= 1
    hk[0], hv[0], hver[0] = hk[n], hv[n], hver[n]
    st[0] = n
    _sift_down(hk, hv, hver, 0, n)
    return key, v, ver


@njit(cache=True)
def _remove_from(vf, vfn, u, f):
    for k in range(vfn[u]):
        if vf[u, k] == f:
            vfn[u] -= 1
            vf[u, k] = vf[u, vfn[u]]
            return


@njit(cache=True)
def init_queue(V, F, vf, vfn, cosf, fixed, valive, version, hk, hv, hver, st, envelope):
    """Push every removable vertex with its error."""
    ra = np.empty(CAP, np.int64)
    rb = np.empty(CAP, np.int64)
    rf = np.empty(CAP, np.int64)
    loop = np.empty(MAXLOOP, np.int64)
    lfaces = np.empty(MAXLOOP, np.int64)
    pl = np.empty(6)
    fpos = np.empty(2, np.int64)
    fn = np.empty((MAXLOOP, 3))
    for v in range(len(V)):
        if not valive[v]:
            continue
        cls, err, _, _ = _classify(v, V, F, vf, vfn, cosf, fixed, envelope, ra, rb, rf, loop, lfaces, pl,
                                   fpos, fn)
        if cls != FIXED:
            version[v] += 1
            _hpush(hk, hv, hver, st, err, v, version[v], version, valive)


@njit(cache=True)
def run(V, F, falive, vf, vfn, cosf, fixed, valive, version, hk, hv, hver, st,
        target_faces, max_error, aspect_min, budget, envelope,
        tri, box, left, right, start, count, PC, pdepth, powner, phead, pnext, gs, eps,
        order, Fin, Nh, in_off, in_ids):
    """Remove vertices in order of error until ``budget`` attempts, the face target, the error bound or an
    empty queue. st: [heap size, live faces, removals, rejections, envelope stamp, input pieces used].
    Returns 1 when finished, 0 when the budget ran out, 2 when the envelope's piece pool needs room."""
    ra = np.empty(CAP, np.int64)
    rb = np.empty(CAP, np.int64)
    rf = np.empty(CAP, np.int64)
    loop = np.empty(MAXLOOP, np.int64)
    lfaces = np.empty(MAXLOOP, np.int64)
    pl = np.empty(6)
    pl2 = np.empty(6)
    fpos = np.empty(2, np.int64)
    fn = np.empty((MAXLOOP, 3))
    poly = np.empty(MAXLOOP, np.int64)
    tris = np.empty((MAXLOOP, 3), np.int64)
    pbuf = np.empty(PBUF, np.int64)
    pst = np.empty(MAXLOOP * 2, np.int64)
    plen = np.empty(MAXLOOP * 2, np.int64)
    border = np.empty(CAP * MAXLOOP, np.int64)
    fmark = np.zeros(len(F), np.int64)
    new_owner = np.empty(len(gs), np.int64)
    pieces = np.empty((64, 16))
    snode = np.empty(128, np.int64)
    sd2 = np.empty(128)
    done = 0
    while done < budget:
        if st[1] <= target_faces or st[0] == 0:
            return 1
        if envelope and len(PC) - st[5] < len(gs):
            return 2
        key, v, ver = _hpop(hk, hv, hver, st)
        if not valive[v] or ver != version[v]:
            continue
        if key > max_error:
            return 1
        cls, err, kind, size = _classify(v, V, F, vf, vfn, cosf, fixed, envelope, ra, rb, rf, loop,
                                         lfaces, pl, fpos, fn)
        if cls == FIXED:
            continue
        done += 1                       # an attempt: the budget bounds the time between two reports
        nf = size if kind == 0 else size - 1
        ntri = 0
        if cls == CREASE:
            i, j = fpos[0], fpos[1]
            ok = True
            for half in range(2):
                if half == 0:
                    m = j - i + 1
                    for k in range(m):
                        poly[k] = loop[i + k]
                    good = _plane(V, F, v, lfaces, i, j - i, nf, pl2)
                else:
                    m = size - j + i + 1
                    for k in range(m):
                        poly[k] = loop[(j + k) % size]
                    good = _plane(V, F, v, lfaces, j, nf - (j - i), nf, pl2)
                if m < 3:
                    continue
                if not good:
                    ok = False
                    break
                t0 = ntri
                ntri = _triangulate(V, poly, m, pl2[0], pl2[1], pl2[2], aspect_min, tris, ntri, pbuf, pst, plen)
                if ntri < 0:
                    ok = False
                    break
                for q in range(t0, ntri):
                    if not _tri_ok(V, tris[q, 0], tris[q, 1], tris[q, 2], pl2[0], pl2[1], pl2[2]):
                        ok = False
                        break
                if not ok:
                    break
        else:
            if kind == 1:
                if not _plane(V, F, v, lfaces, 0, nf, nf, pl):
                    ok = False
                else:
                    ok = True
            else:
                ok = True
            if ok:
                for k in range(size):
                    poly[k] = loop[k]
                ntri = _triangulate(V, poly, size, pl[0], pl[1], pl[2], aspect_min, tris, 0, pbuf, pst, plen)
                if ntri < 0:
                    ok = False
                else:
                    for q in range(ntri):
                        if not _tri_ok(V, tris[q, 0], tris[q, 1], tris[q, 2], pl[0], pl[1], pl[2]):
                            ok = False
                            break
        if ok and ntri != nf - 2 + (1 if kind == 1 else 0):
            ok = False
        # topology: no new edge may exist already, no new face may duplicate one, valence cap
        if ok:
            for q in range(ntri):
                for e in range(3):
                    p = tris[q, e]
                    r = tris[q, (e + 1) % 3]
                    ip = -1
                    ir = -1
                    for k in range(size):
                        if loop[k] == p:
                            ip = k
                        if loop[k] == r:
                            ir = k
                    adjacent = abs(ip - ir) == 1 or (kind == 0 and abs(ip - ir) == size - 1)
                    if not adjacent and _has_edge(v, p, r, F, vf, vfn):
                        ok = False
                        break
                if not ok:
                    break
                if _has_face(v, tris[q, 0], tris[q, 1], tris[q, 2], F, vf, vfn):
                    ok = False
                    break
        if ok:
            for k in range(size):
                u = loop[k]
                cnt = vfn[u] - (2 if (kind == 0 or (k > 0 and k < size - 1)) else 1)
                for q in range(ntri):
                    if tris[q, 0] == u or tris[q, 1] == u or tris[q, 2] == u:
                        cnt += 1
                if cnt > CAP:
                    ok = False
                    break
        ngs = 0
        if ok and envelope:
            st[4] += 1
            ngs = gather_pieces(lfaces, nf, phead, pnext, gs)
            if ngs < 0:
                ok = False
            else:
                ok = envelope_accepts(V, tris, ntri, eps, pieces, tri, box, left, right, start, count, snode, sd2,
                                      order, Fin, Nh, in_off, in_ids)
            if ok:
                nb = 0
                for k in range(nf):
                    fmark[lfaces[k]] = st[4]
                for k in range(size):
                    u = loop[k]
                    for t in range(vfn[u]):
                        f = vf[u, t]
                        if fmark[f] != st[4]:
                            fmark[f] = st[4]
                            border[nb] = f
                            nb += 1
                ok, ngs = cover_input(V, F, tris, ntri, border, nb, gs, ngs, PC, pdepth, powner, st, eps, new_owner)
                if not ok:              # the pieces (some split) stay with their owners
                    for k in range(nf):
                        phead[lfaces[k]] = -1
                    for t in range(ngs):
                        g = gs[t]
                        pnext[g] = phead[powner[g]]
                        phead[powner[g]] = g
        if not ok:
            st[3] += 1
            continue
        # commit: the removed faces' slots take the new triangles
        for k in range(nf):
            f = lfaces[k]
            falive[f] = False
            for c in range(3):
                u = F[f, c]
                if u != v:
                    _remove_from(vf, vfn, u, f)
            if envelope:
                phead[f] = -1
        vfn[v] = 0
        for q in range(ntri):
            f = lfaces[q]
            falive[f] = True
            for c in range(3):
                u = tris[q, c]
                F[f, c] = u
                vf[u, vfn[u]] = f
                vfn[u] += 1
        if envelope:
            for t in range(ngs):
                g = gs[t]
                o = new_owner[t]
                f = lfaces[-o - 1] if o < 0 else o
                powner[g] = f
                pnext[g] = phead[f]
                phead[f] = g
        valive[v] = False
        st[1] -= nf - ntri
        st[2] += 1
        # the neighbours' errors
        nloop = size
        for k in range(nloop):
            poly[k] = loop[k]
        for k in range(nloop):
            u = poly[k]
            version[u] += 1
            c2, e2, _, _ = _classify(u, V, F, vf, vfn, cosf, fixed, envelope, ra, rb, rf, loop, lfaces, pl,
                                     fpos, fn)
            if c2 != FIXED:
                _hpush(hk, hv, hver, st, e2, u, version[u], version, valive)
    return 0

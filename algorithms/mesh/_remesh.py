"""Numba kernels of isotropic remeshing on a corner table: half-edge ``h = 3 f + c`` runs from corner c of
face f to corner (c + 1) % 3; ``fv[h]`` is its origin, ``opp[h]`` its twin or -1 on the boundary,
``hfeat[h]`` marks feature edges (both twins alike). ``vh[v]`` is one outgoing half-edge; for a boundary
vertex the one with no twin, so that rotating ``h -> opp[prev(h)]`` from it visits the whole fan.

Vertex types: 0 free, 1 on a feature line (two feature edges: slides along it), 2 fixed (a corner, or a
vertex added on a cut). ``hfeat`` bit 1: feature edge; bit 2: a cut (a non-manifold or inconsistently
oriented input edge, remeshed as a boundary of each sheet).
"""
from __future__ import annotations

import numpy as np
from numba import njit

MAX_RING = 128
FULL = 1


@njit(cache=True, inline="always")
def _nxt(h):
    return h - h % 3 + (h % 3 + 1) % 3


@njit(cache=True, inline="always")
def _prv(h):
    return h - h % 3 + (h % 3 + 2) % 3


@njit(cache=True)
def _ring(v, vh, fv, opp, outs, nbrs):
    """Outgoing half-edges and neighbours of v; returns (n_out, n_nbr), n_out = -1 on overflow."""
    h0 = vh[v]
    h = h0
    k = 0
    cap = outs.size
    while True:
        if k + 1 >= cap:
            return -1, -1
        outs[k] = h
        nbrs[k] = fv[_nxt(h)]
        k += 1
        p = _prv(h)
        h = opp[p]
        if h < 0:
            nbrs[k] = fv[p]
            return k, k + 1
        if h == h0:
            return k, k


@njit(cache=True)
def _fix_vh(v, vh, opp):
    """Rotate vh[v] backwards to the fan's first half-edge (boundary vertices)."""
    h0 = vh[v]
    h = h0
    for _ in range(100000):
        if opp[h] < 0:
            vh[v] = h
            return
        h = _nxt(opp[h])
        if h == h0:
            return


@njit(cache=True)
def split_fans(fv, opp, n, vh, weld):
    """Give each fan of a non-manifold vertex its own vertex. ``vh`` (len >= n + 3M) receives each vertex's
    first half-edge, ``weld`` (same length) the original of each copy (-1 elsewhere). Returns the vertex
    count after copying."""
    m3 = fv.size
    visited = np.zeros(m3, np.uint8)
    nfan = np.zeros(n, np.int64)
    nv = n
    for i in range(vh.size):
        vh[i] = -1
        weld[i] = -1
    for h0 in range(m3):
        if visited[h0]:
            continue
        v = fv[h0]
        # rotate backwards to the start of this fan
        h = h0
        for _ in range(m3):
            if opp[h] < 0:
                break
            h = _nxt(opp[h])
            if h == h0:
                break
        start = h
        target = v
        if nfan[v] > 0:
            target = nv
            weld[nv] = v
            nv += 1
        nfan[v] += 1
        vh[target] = start
        h = start
        for _ in range(m3):
            visited[h] = 1
            fv[h] = target
            p = _prv(h)
            h = opp[p]
            if h < 0 or h == start:
                break
    return nv


@njit(cache=True)
def _too_long(P, vsize, a, b, factor):
    s = min(vsize[a], vsize[b]) * factor
    dx = P[a, 0] - P[b, 0]
    dy = P[a, 1] - P[b, 1]
    dz = P[a, 2] - P[b, 2]
    return dx * dx + dy * dy + dz * dz > s * s


@njit(cache=True)
def split_pass(P, vh, vtype, vbnd, vsize, fv, opp, hfeat, fdel, nv, nf, forced):
    """One sweep splitting the edges longer than 4/3 of their target at their midpoints, longest first; or,
    when ``forced`` (per half-edge) is not empty, the marked edges instead (those of distinct faces). Returns
    (nv, nf, splits, full): ``full`` when the arrays ran out (grow them and call again)."""
    use_forced = forced.size > 0
    fmark = np.zeros(nf if use_forced else 0, np.uint8)
    capv = P.shape[0]
    capf = fdel.size
    nsplit = 0
    # the long edges present now, longest first
    cand = np.empty(3 * nf, np.int64)
    clen = np.empty(3 * nf)
    nc = 0
    for h in range(3 * nf):
        t = opp[h]
        if fdel[h // 3] or (t >= 0 and t < h):
            continue
        a = fv[h]
        b = fv[_nxt(h)]
        if use_forced:
            if not forced[h] or fmark[h // 3] or (t >= 0 and fmark[t // 3]):
                continue
            fmark[h // 3] = 1
            if t >= 0:
                fmark[t // 3] = 1
        if use_forced or _too_long(P, vsize, a, b, 4.0 / 3.0):
            cand[nc] = h
            d = 0.0
            for k in range(3):
                d += (P[a, k] - P[b, k]) ** 2
            clen[nc] = -d / min(vsize[a], vsize[b]) ** 2
            nc += 1
    order = np.argsort(clen[:nc])
    for i in range(nc):
        h = cand[order[i]]
        t = opp[h]
        a = fv[h]
        hn = _nxt(h)
        b = fv[hn]
        if not use_forced and not _too_long(P, vsize, a, b, 4.0 / 3.0):
            continue
        if nv + 1 > capv or nf + 2 > capf:
            return nv, nf, nsplit, True
        hp = _prv(h)
        c = fv[hp]
        m = nv
        nv += 1
        for k in range(3):
            P[m, k] = 0.5 * (P[a, k] + P[b, k])
        vsize[m] = 0.5 * (vsize[a] + vsize[b])
        vtype[m] = 2 if hfeat[h] & 2 else (1 if hfeat[h] else 0)     # on a cut: fixed, shared by the sheets
        vbnd[m] = 1 if t < 0 else 0
        fe = hfeat[h]
        g0 = nf
        nf += 1
        fdel[g0] = 0
        B = opp[hn]
        # f0 -> (a, m, c); g0 = (m, b, c)
        fv[hn] = m
        e0 = 3 * g0
        fv[e0] = m
        fv[e0 + 1] = b
        fv[e0 + 2] = c
        opp[hn] = e0 + 2
        opp[e0 + 2] = hn
        opp[e0 + 1] = B
        if B >= 0:
            opp[B] = e0 + 1
        hfeat[e0] = fe
        hfeat[e0 + 1] = hfeat[hn]
        hfeat[e0 + 2] = 0
        hfeat[hn] = 0
        if t >= 0:
            tp = _prv(t)
            d = fv[tp]
            g1 = nf
            nf += 1
            fdel[g1] = 0
            D = opp[tp]
            # f1 -> (m, a, d); g1 = (b, m, d)
            fv[t] = m
            e1 = 3 * g1
            fv[e1] = b
            fv[e1 + 1] = m
            fv[e1 + 2] = d
            opp[e0] = e1
            opp[e1] = e0
            opp[e1 + 1] = tp
            opp[tp] = e1 + 1
            opp[e1 + 2] = D
            if D >= 0:
                opp[D] = e1 + 2
            hfeat[e1] = fe
            hfeat[e1 + 1] = 0
            hfeat[e1 + 2] = hfeat[tp]
            hfeat[tp] = 0
            vh[d] = e1 + 2
            if vbnd[d]:
                _fix_vh(d, vh, opp)
        else:
            opp[e0] = -1
        vh[m] = e0
        vh[b] = e0 + 1
        if vbnd[b]:
            _fix_vh(b, vh, opp)
        if vbnd[a]:
            _fix_vh(a, vh, opp)
        if vbnd[c]:
            _fix_vh(c, vh, opp)
        nsplit += 1
    return nv, nf, nsplit, False


@njit(cache=True)
def _normal(P, a, b, c):
    ux = P[b, 0] - P[a, 0]
    uy = P[b, 1] - P[a, 1]
    uz = P[b, 2] - P[a, 2]
    wx = P[c, 0] - P[a, 0]
    wy = P[c, 1] - P[a, 1]
    wz = P[c, 2] - P[a, 2]
    return uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx


@njit(cache=True)
def _faces_ok(v, x, skip0, skip1, P, outs, n_out, fv, min_dot):
    """Whether the faces of v (its outgoing half-edges outs[:n_out]) other than skip0 and skip1 keep their
    orientation when v moves to x."""
    for i in range(n_out):
        o = outs[i]
        fo = o // 3
        if fo == skip0 or fo == skip1:
            continue
        p = fv[_nxt(o)]
        q = fv[_prv(o)]
        ox, oy, oz = _normal(P, v, p, q)
        ux = P[p, 0] - x[0]
        uy = P[p, 1] - x[1]
        uz = P[p, 2] - x[2]
        wx = P[q, 0] - x[0]
        wy = P[q, 1] - x[1]
        wz = P[q, 2] - x[2]
        nx = uy * wz - uz * wy
        ny = uz * wx - ux * wz
        nz = ux * wy - uy * wx
        lo = np.sqrt(ox * ox + oy * oy + oz * oz)
        ln = np.sqrt(nx * nx + ny * ny + nz * nz)
        if ln <= 1e-300 or lo <= 1e-300:
            return False
        if (ox * nx + oy * ny + oz * nz) < min_dot * lo * ln:
            return False
    return True


@njit(cache=True)
def _line_dev(v, skip, x, P, outs, nbrs, n_out, n_nbr, hfeat):
    """Largest distance of v's position from the new feature segments x - w, over v's feature neighbours
    w other than ``skip``."""
    worst = 0.0
    for i in range(n_nbr):
        if i < n_out:
            if not hfeat[outs[i]]:
                continue
        elif not hfeat[_prv(outs[n_out - 1])]:
            continue
        w = nbrs[i]
        if w == skip:
            continue
        dx = P[w, 0] - x[0]
        dy = P[w, 1] - x[1]
        dz = P[w, 2] - x[2]
        px = P[v, 0] - x[0]
        py = P[v, 1] - x[1]
        pz = P[v, 2] - x[2]
        dd = dx * dx + dy * dy + dz * dz
        t = 0.0 if dd <= 0.0 else min(1.0, max(0.0, (px * dx + py * dy + pz * dz) / dd))
        ex = px - t * dx
        ey = py - t * dy
        ez = pz - t * dz
        worst = max(worst, np.sqrt(ex * ex + ey * ey + ez * ez))
    return worst


@njit(cache=True)
def _can_collapse(h, P, vh, vtype, vbnd, vsize, fv, opp, hfeat, mark, stamp, outs, nbrs, min_dot, max_height, x):
    """Whether removing fv[h] into fv[next(h)] is allowed; the kept vertex goes to ``x`` (written: the
    midpoint when both ends are alike, else the kept end). Returns the removed vertex's valence or -1."""
    a = fv[h]
    hn = _nxt(h)
    hp = _prv(h)
    b = fv[hn]
    t = opp[h]
    if vtype[a] == 2:
        return -1
    if vtype[a] == 1 and not hfeat[h]:
        return -1
    if vbnd[a] and t >= 0:
        return -1
    if vbnd[a] and vbnd[b] and t >= 0:
        return -1
    if opp[hn] < 0 and opp[hp] < 0:
        return -1
    if t >= 0 and opp[_nxt(t)] < 0 and opp[_prv(t)] < 0:
        return -1
    if vtype[a] == vtype[b]:
        for k in range(3):
            x[k] = 0.5 * (P[a, k] + P[b, k])
    else:
        for k in range(3):
            x[k] = P[b, k]
    ao = outs[:MAX_RING]
    an = nbrs[:MAX_RING]
    na, nna = _ring(a, vh, fv, opp, ao, an)
    if na < 0:
        return -1
    # link condition: common neighbours of a and b are exactly the opposite vertices
    for i in range(nna):
        mark[an[i]] = stamp
    bo = outs[MAX_RING:]
    bn = nbrs[MAX_RING:]
    nb, nnb = _ring(b, vh, fv, opp, bo, bn)
    if nb < 0:
        return -1
    common = 0
    for i in range(nnb):
        if mark[bn[i]] == stamp:
            common += 1
    if common != (2 if t >= 0 else 1):
        return -1
    if t >= 0 and nna == 3 and nnb == 3:
        return -1                                   # a tetrahedron: nothing left to collapse
    # no new edge longer than 4/3 of its target
    for i in range(nna + nnb):
        w = an[i] if i < nna else bn[i - nna]
        if w == a or w == b:
            continue
        s = min(vsize[b], vsize[w]) * (4.0 / 3.0)
        dx = P[w, 0] - x[0]
        dy = P[w, 1] - x[1]
        dz = P[w, 2] - x[2]
        if dx * dx + dy * dy + dz * dz > s * s:
            return -1
    # no face turns over
    f0 = h // 3
    f1 = t // 3 if t >= 0 else -1
    if not _faces_ok(a, x, f0, f1, P, ao, na, fv, min_dot):
        return -1
    if not _faces_ok(b, x, f0, f1, P, bo, nb, fv, min_dot):
        return -1
    # along the boundary both old positions stay close to the new boundary segments
    if vbnd[a]:
        tol = max_height * min(vsize[a], vsize[b])
        if _line_dev(a, b, x, P, ao, an, na, nna, hfeat) > tol:
            return -1
        if vtype[b] == 1 and _line_dev(b, a, x, P, bo, bn, nb, nnb, hfeat) > tol:
            return -1
    # the removed vertex stays close to the new fan: its height over the fan's mean plane at x
    if vtype[a] == 0:
        sx = 0.0
        sy = 0.0
        sz = 0.0
        for i in range(na):
            o = ao[i]
            if o // 3 == f0 or o // 3 == f1:
                continue
            nx, ny, nz = _normal(P, a, fv[_nxt(o)], fv[_prv(o)])
            sx += nx
            sy += ny
            sz += nz
        for i in range(nb):
            o = bo[i]
            if o // 3 == f0 or o // 3 == f1:
                continue
            nx, ny, nz = _normal(P, b, fv[_nxt(o)], fv[_prv(o)])
            sx += nx
            sy += ny
            sz += nz
        ls = np.sqrt(sx * sx + sy * sy + sz * sz)
        if ls > 0.0:
            hgt = abs((P[a, 0] - x[0]) * sx + (P[a, 1] - x[1]) * sy + (P[a, 2] - x[2]) * sz) / ls
            if hgt > max_height * min(vsize[a], vsize[b]):
                return -1
    return nna


@njit(cache=True)
def _collapse(h, vh, vbnd, fv, opp, hfeat, fdel, vdel, outs, n_out):
    """Remove fv[h] into fv[next(h)]; ``outs[:n_out]`` holds the removed vertex's outgoing half-edges."""
    a = fv[h]
    hn = _nxt(h)
    hp = _prv(h)
    b = fv[hn]
    c = fv[hp]
    t = opp[h]
    B0 = opp[hn]
    A0 = opp[hp]
    feat0 = hfeat[hn] | hfeat[hp]
    for i in range(n_out):
        fv[outs[i]] = b
    if A0 >= 0:
        opp[A0] = B0
        hfeat[A0] = feat0
    if B0 >= 0:
        opp[B0] = A0
        hfeat[B0] = feat0
    d = -1
    A1 = -1
    D1 = -1
    if t >= 0:
        tn = _nxt(t)
        tp = _prv(t)
        d = fv[tp]
        A1 = opp[tn]
        D1 = opp[tp]
        feat1 = hfeat[tn] | hfeat[tp]
        if A1 >= 0:
            opp[A1] = D1
            hfeat[A1] = feat1
        if D1 >= 0:
            opp[D1] = A1
            hfeat[D1] = feat1
        fdel[t // 3] = 1
    fdel[h // 3] = 1
    vdel[a] = 1
    vh[b] = A0 if A0 >= 0 else _nxt(B0)
    vh[c] = B0 if B0 >= 0 else _nxt(A0)
    if vbnd[b]:
        _fix_vh(b, vh, opp)
    if vbnd[c]:
        _fix_vh(c, vh, opp)
    if t >= 0:
        vh[d] = A1 if A1 >= 0 else _nxt(D1)
        if vbnd[d]:
            _fix_vh(d, vh, opp)


@njit(cache=True)
def collapse_pass(P, vh, vtype, vbnd, vsize, vdel, fv, opp, hfeat, fdel, nf, mark, stamp0, budget, min_dot,
                  max_height):
    """One sweep collapsing edges shorter than 4/5 of their target (Botsch & Kobbelt's rules). Returns
    (collapses, next stamp)."""
    outs = np.empty(2 * MAX_RING, np.int64)
    nbrs = np.empty(2 * MAX_RING, np.int64)
    xa = np.empty(3)
    xb = np.empty(3)
    stamp = stamp0
    ncol = 0
    for h in range(3 * nf):
        if ncol >= budget:
            break
        if fdel[h // 3]:
            continue
        t = opp[h]
        if t >= 0 and t < h:
            continue
        a = fv[h]
        b = fv[_nxt(h)]
        s = min(vsize[a], vsize[b]) * 0.8
        dx = P[a, 0] - P[b, 0]
        dy = P[a, 1] - P[b, 1]
        dz = P[a, 2] - P[b, 2]
        if dx * dx + dy * dy + dz * dz >= s * s:
            continue
        # h removes a into b; the twin (or nothing on the boundary) removes b into a
        stamp += 1
        va = _can_collapse(h, P, vh, vtype, vbnd, vsize, fv, opp, hfeat, mark, stamp, outs, nbrs, min_dot,
                           max_height, xa)
        vb = -1
        if t >= 0:
            stamp += 1
            vb = _can_collapse(t, P, vh, vtype, vbnd, vsize, fv, opp, hfeat, mark, stamp, outs, nbrs, min_dot,
                               max_height, xb)
        if va < 0 and vb < 0:
            continue
        # keep the vertex of higher valence
        use = h if (vb < 0 or (va >= 0 and va <= vb)) else t
        rem = fv[use]
        keep = fv[_nxt(use)]
        x = xa if use == h else xb
        for k in range(3):
            P[keep, k] = x[k]
        n_out, _ = _ring(rem, vh, fv, opp, outs, nbrs)
        _collapse(use, vh, vbnd, fv, opp, hfeat, fdel, vdel, outs, n_out)
        ncol += 1
    return ncol, stamp


@njit(cache=True)
def valences(vh, vbnd, vdel, fv, fdel, nv, nf):
    """Neighbour count of each vertex."""
    val = np.zeros(nv, np.int64)
    for f in range(nf):
        if fdel[f]:
            continue
        for k in range(3):
            val[fv[3 * f + k]] += 1
    for v in range(nv):
        if vbnd[v] and not vdel[v]:
            val[v] += 1
    return val


@njit(cache=True)
def flip_pass(P, vh, vbnd, fv, opp, hfeat, fdel, nf, val, mark, stamp0, min_dot, max_height):
    """One sweep flipping interior non-feature edges that bring the valences of their four vertices closer
    to 6 (4 on the boundary), unless the surface would move by more than ``max_height`` times the new
    edge's length. Returns (flips, next stamp)."""
    outs = np.empty(MAX_RING, np.int64)
    nbrs = np.empty(MAX_RING, np.int64)
    stamp = stamp0
    nflip = 0
    for h in range(3 * nf):
        if fdel[h // 3]:
            continue
        t = opp[h]
        if t < h or hfeat[h]:
            continue
        hn = _nxt(h)
        hp = _prv(h)
        tn = _nxt(t)
        tp = _prv(t)
        a = fv[h]
        b = fv[hn]
        c = fv[hp]
        d = fv[tp]
        if c == d:
            continue
        ta = 4 if vbnd[a] else 6
        tb = 4 if vbnd[b] else 6
        tc = 4 if vbnd[c] else 6
        td = 4 if vbnd[d] else 6
        da = val[a] - ta
        db = val[b] - tb
        dc = val[c] - tc
        dd = val[d] - td
        before = da * da + db * db + dc * dc + dd * dd
        after = (da - 1) ** 2 + (db - 1) ** 2 + (dc + 1) ** 2 + (dd + 1) ** 2
        if after >= before:
            continue
        if val[a] <= (2 if vbnd[a] else 3) or val[b] <= (2 if vbnd[b] else 3):
            continue
        # geometry: the new triangles (a, d, c) and (b, c, d) face the old ones' way and do not fold
        n1x, n1y, n1z = _normal(P, a, d, c)
        n2x, n2y, n2z = _normal(P, b, c, d)
        o1x, o1y, o1z = _normal(P, a, b, c)
        o2x, o2y, o2z = _normal(P, b, a, d)
        l1 = np.sqrt(n1x * n1x + n1y * n1y + n1z * n1z)
        l2 = np.sqrt(n2x * n2x + n2y * n2y + n2z * n2z)
        if l1 <= 1e-300 or l2 <= 1e-300:
            continue
        if (n1x * n2x + n1y * n2y + n1z * n2z) < min_dot * l1 * l2:
            continue
        ox = o1x + o2x
        oy = o1y + o2y
        oz = o1z + o2z
        if n1x * ox + n1y * oy + n1z * oz <= 0.0 or n2x * ox + n2y * oy + n2z * oz <= 0.0:
            continue
        # the surface moves little: the two diagonals' midpoints are close along the normal
        lo = np.sqrt(ox * ox + oy * oy + oz * oz)
        if lo <= 1e-300:
            continue
        hx = 0.5 * (P[a, 0] + P[b, 0] - P[c, 0] - P[d, 0])
        hy = 0.5 * (P[a, 1] + P[b, 1] - P[c, 1] - P[d, 1])
        hz = 0.5 * (P[a, 2] + P[b, 2] - P[c, 2] - P[d, 2])
        ecd = (P[c, 0] - P[d, 0]) ** 2 + (P[c, 1] - P[d, 1]) ** 2 + (P[c, 2] - P[d, 2]) ** 2
        if abs(hx * ox + hy * oy + hz * oz) / lo > max_height * np.sqrt(ecd):
            continue
        # topology: c and d not yet joined
        nc, nnc = _ring(c, vh, fv, opp, outs, nbrs)
        if nc < 0:
            continue
        joined = False
        for i in range(nnc):
            if nbrs[i] == d:
                joined = True
                break
        if joined:
            continue
        A = opp[tn]
        B = opp[hn]
        fa = hfeat[tn]
        fb = hfeat[hn]
        # f0 -> (a, d, c) in slots h, hn, hp; f1 -> (b, c, d) in slots t, tn, tp
        fv[hn] = d
        fv[t] = b
        fv[tn] = c
        opp[h] = A
        if A >= 0:
            opp[A] = h
        opp[t] = B
        if B >= 0:
            opp[B] = t
        opp[hn] = tn
        opp[tn] = hn
        hfeat[h] = fa
        hfeat[t] = fb
        hfeat[hn] = 0
        hfeat[tn] = 0
        vh[a] = h
        vh[b] = t
        vh[c] = hp
        vh[d] = tp
        if vbnd[a]:
            _fix_vh(a, vh, opp)
        if vbnd[b]:
            _fix_vh(b, vh, opp)
        if vbnd[c]:
            _fix_vh(c, vh, opp)
        if vbnd[d]:
            _fix_vh(d, vh, opp)
        val[a] -= 1
        val[b] -= 1
        val[c] += 1
        val[d] += 1
        nflip += 1
    return nflip, stamp


@njit(cache=True)
def relax(P, vh, vtype, vdel, fv, opp, hfeat, fdel, nv, nf, out):
    """Tangential relaxation: free vertices move to the area-weighted centroid of their faces' centroids,
    projected onto the tangent plane; feature vertices to the midpoint of their two feature neighbours,
    along the feature line; corners stay. Writes the new positions into ``out``."""
    nrm = np.zeros((nv, 3))
    cen = np.zeros((nv, 3))
    area = np.zeros(nv)
    for f in range(nf):
        if fdel[f]:
            continue
        a = fv[3 * f]
        b = fv[3 * f + 1]
        c = fv[3 * f + 2]
        nx, ny, nz = _normal(P, a, b, c)
        ar = np.sqrt(nx * nx + ny * ny + nz * nz)
        for v in (a, b, c):
            nrm[v, 0] += nx
            nrm[v, 1] += ny
            nrm[v, 2] += nz
            area[v] += ar
            for k in range(3):
                cen[v, k] += ar * (P[a, k] + P[b, k] + P[c, k]) / 3.0
    outs = np.empty(MAX_RING, np.int64)
    nbrs = np.empty(MAX_RING, np.int64)
    for v in range(nv):
        for k in range(3):
            out[v, k] = P[v, k]
        if vdel[v] or vtype[v] == 2:
            continue
        if vtype[v] == 0:
            if area[v] <= 0.0:
                continue
            ln = np.sqrt(nrm[v, 0] ** 2 + nrm[v, 1] ** 2 + nrm[v, 2] ** 2)
            if ln <= 0.0:
                continue
            u0 = cen[v, 0] / area[v] - P[v, 0]
            u1 = cen[v, 1] / area[v] - P[v, 1]
            u2 = cen[v, 2] / area[v] - P[v, 2]
            n0 = nrm[v, 0] / ln
            n1 = nrm[v, 1] / ln
            n2 = nrm[v, 2] / ln
            dn = u0 * n0 + u1 * n1 + u2 * n2
            out[v, 0] += u0 - dn * n0
            out[v, 1] += u1 - dn * n1
            out[v, 2] += u2 - dn * n2
        else:
            n_out, n_nbr = _ring(v, vh, fv, opp, outs, nbrs)
            if n_out < 0:
                continue
            w0 = -1
            w1 = -1
            cnt = 0
            for i in range(n_out):
                if hfeat[outs[i]]:
                    if cnt == 0:
                        w0 = nbrs[i]
                    else:
                        w1 = nbrs[i]
                    cnt += 1
            if n_nbr > n_out and hfeat[_prv(outs[n_out - 1])]:
                if cnt == 0:
                    w0 = nbrs[n_out]
                else:
                    w1 = nbrs[n_out]
                cnt += 1
            if cnt != 2:
                continue
            t0 = P[w1, 0] - P[w0, 0]
            t1 = P[w1, 1] - P[w0, 1]
            t2 = P[w1, 2] - P[w0, 2]
            lt = np.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
            if lt <= 0.0:
                continue
            t0 /= lt
            t1 /= lt
            t2 /= lt
            u0 = 0.5 * (P[w0, 0] + P[w1, 0]) - P[v, 0]
            u1 = 0.5 * (P[w0, 1] + P[w1, 1]) - P[v, 1]
            u2 = 0.5 * (P[w0, 2] + P[w1, 2]) - P[v, 2]
            dt = u0 * t0 + u1 * t1 + u2 * t2
            out[v, 0] += dt * t0
            out[v, 1] += dt * t1
            out[v, 2] += dt * t2

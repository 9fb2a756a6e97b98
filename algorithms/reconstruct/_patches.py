"""numba kernels of :mod:`splatview.algorithms.reconstruct.patches`: robust local planes from triangles of a
point's neighbours, the node graph of agreeing planes, union-find, per-vertex Delaunay fans and the
consistent winding of the merged fans.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from splatview.algorithms.points._normals import smallest_eigen


@njit(cache=True)
def _pca(pts, idx, m, c, n):
    """Centroid (into c) and smallest-eigenvalue eigenvector (into n) of pts[idx[:m]] (Hoppe's tangent
    plane)."""
    c[:] = 0.0
    for t in range(m):
        for d in range(3):
            c[d] += pts[idx[t], d]
    for d in range(3):
        c[d] /= m
    a00 = a01 = a02 = a11 = a12 = a22 = 0.0
    for t in range(m):
        x0 = pts[idx[t], 0] - c[0]
        x1 = pts[idx[t], 1] - c[1]
        x2 = pts[idx[t], 2] - c[2]
        a00 += x0 * x0
        a01 += x0 * x1
        a02 += x0 * x2
        a11 += x1 * x1
        a12 += x1 * x2
        a22 += x2 * x2
    # the closed-form 3x3 eigensolver of the normals module (the one PCA-normal implementation)
    nx, ny, nz, _, _, _ = smallest_eigen(a00, a01, a02, a11, a12, a22)
    n[0] = nx
    n[1] = ny
    n[2] = nz


@njit(cache=True)
def _count_inliers(pts, av, nav, c, n, tau, out):
    """Indices (into out) of pts[av[:nav]] within tau of the plane (c, n); returns their number."""
    m = 0
    for t in range(nav):
        j = av[t]
        d = (pts[j, 0] - c[0]) * n[0] + (pts[j, 1] - c[1]) * n[1] + (pts[j, 2] - c[2]) * n[2]
        if abs(d) < tau:
            out[m] = j
            m += 1
    return m


@njit(cache=True)
def _fit_range(pts, nbr, kp, tau, tri_u, min_inliers, sep_cos, lo, hi, centers, normals, counts, dist, rms):
    """Up to two planes per point i in [lo, hi) from its kp nearest neighbours (i excluded).

    Each plane is the best of the triangles ``tri_u`` (M, 3) (fractions in [0, 1) picking three of the
    still unexplained neighbours) scored by how many neighbours lie within ``tau[i]`` of the triangle's plane,
    refitted twice by PCA of its inliers (their RMS distance from it: rms (N, 2)). The second plane is
    sought among the neighbours the first one does not explain and kept when it has ``min_inliers`` and
    makes an angle beyond ``acos(sep_cos)`` with the first. Writes centers (N, 2, 3), unit normals
    (N, 2, 3), inlier counts (N, 2) (0 = no plane) and the distance of point i to each plane, dist (N, 2).
    """
    npts = pts.shape[0]
    M = tri_u.shape[0]
    idx = np.empty(kp, np.int64)
    av = np.empty(kp, np.int64)
    inl = np.empty(kp, np.int64)
    best_inl = np.empty(kp, np.int64)
    used = np.zeros(kp, np.bool_)
    c = np.empty(3)
    n = np.empty(3)
    bc = np.empty(3)
    bn = np.empty(3)
    for i in range(lo, hi):
        m = 0
        for col in range(nbr.shape[1]):
            j = nbr[i, col]
            if j == i or j >= npts:
                continue
            idx[m] = j
            m += 1
            if m == kp:
                break
        used[:m] = False
        for p in range(2):
            counts[i, p] = 0
            nav = 0
            for t in range(m):
                if not used[t]:
                    av[nav] = idx[t]
                    nav += 1
            if nav < min_inliers or nav < 3:
                break
            best = 0
            for t in range(M):
                a = av[int(tri_u[t, 0] * nav)]
                b = av[int(tri_u[t, 1] * nav)]
                e = av[int(tri_u[t, 2] * nav)]
                if a == b or a == e or b == e:
                    continue
                u0 = pts[b, 0] - pts[a, 0]
                u1 = pts[b, 1] - pts[a, 1]
                u2 = pts[b, 2] - pts[a, 2]
                w0 = pts[e, 0] - pts[a, 0]
                w1 = pts[e, 1] - pts[a, 1]
                w2 = pts[e, 2] - pts[a, 2]
                n0 = u1 * w2 - u2 * w1
                n1 = u2 * w0 - u0 * w2
                n2 = u0 * w1 - u1 * w0
                ln = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
                e2 = max(u0 * u0 + u1 * u1 + u2 * u2, w0 * w0 + w1 * w1 + w2 * w2)
                if ln < 0.2 * e2 or ln == 0.0:      # sliver: its plane is ill-defined
                    continue
                n[0] = n0 / ln
                n[1] = n1 / ln
                n[2] = n2 / ln
                c[0] = pts[a, 0]
                c[1] = pts[a, 1]
                c[2] = pts[a, 2]
                k = _count_inliers(pts, av, nav, c, n, tau[i], inl)
                if k > best:
                    best = k
                    best_inl[:k] = inl[:k]
            if best < min_inliers or best < 3:
                break
            k = best
            for _ in range(2):
                _pca(pts, best_inl, k, bc, bn)
                k2 = _count_inliers(pts, av, nav, bc, bn, tau[i], inl)
                if k2 < 3:
                    break
                k = k2
                best_inl[:k] = inl[:k]
            _pca(pts, best_inl, k, bc, bn)
            if p == 1:
                dot = abs(bn[0] * normals[i, 0, 0] + bn[1] * normals[i, 0, 1] + bn[2] * normals[i, 0, 2])
                if dot > sep_cos:
                    break
            if k < min_inliers:
                break
            counts[i, p] = k
            ss = 0.0
            for t in range(k):
                j = best_inl[t]
                d = (pts[j, 0] - bc[0]) * bn[0] + (pts[j, 1] - bc[1]) * bn[1] + (pts[j, 2] - bc[2]) * bn[2]
                ss += d * d
            rms[i, p] = np.sqrt(ss / k)
            for d in range(3):
                centers[i, p, d] = bc[d]
                normals[i, p, d] = bn[d]
            dist[i, p] = abs((pts[i, 0] - bc[0]) * bn[0] + (pts[i, 1] - bc[1]) * bn[1] + (pts[i, 2] - bc[2]) * bn[2])
            # neighbours explained by this plane are not offered to the next one
            for t in range(m):
                j = idx[t]
                d = (pts[j, 0] - bc[0]) * bn[0] + (pts[j, 1] - bc[1]) * bn[1] + (pts[j, 2] - bc[2]) * bn[2]
                if abs(d) < tau[i]:
                    used[t] = True


@njit(cache=True)
def node_edges(pts, nbr, kp, valid, centers, normals, cos_max, tau, lo, hi, ea, eb, ew):
    """Edges between the plane nodes (node = 2 i + p) of neighbouring points whose planes agree: the
    normals within the angle ``acos(cos_max)`` and each point within ``tau`` (N,) of the other's plane. Writes
    into ea, eb (node ids) and ew (1 - |n_a . n_b|) from slot 0; returns the number written (at most the
    arrays' length)."""
    npts = pts.shape[0]
    cap = ea.shape[0]
    m = 0
    for i in range(lo, hi):
        cnt = 0
        for col in range(nbr.shape[1]):
            j = nbr[i, col]
            if j == i or j >= npts:
                continue
            cnt += 1
            if cnt > kp:
                break
            for p in range(2):
                if not valid[i, p]:
                    continue
                for q in range(2):
                    if not valid[j, q]:
                        continue
                    dot = (normals[i, p, 0] * normals[j, q, 0] + normals[i, p, 1] * normals[j, q, 1]
                           + normals[i, p, 2] * normals[j, q, 2])
                    dot = abs(dot)
                    if dot < cos_max:
                        continue
                    dj = ((pts[j, 0] - centers[i, p, 0]) * normals[i, p, 0] + (pts[j, 1] - centers[i, p, 1])
                          * normals[i, p, 1] + (pts[j, 2] - centers[i, p, 2]) * normals[i, p, 2])
                    di = ((pts[i, 0] - centers[j, q, 0]) * normals[j, q, 0] + (pts[i, 1] - centers[j, q, 1])
                          * normals[j, q, 1] + (pts[i, 2] - centers[j, q, 2]) * normals[j, q, 2])
                    if abs(dj) >= tau[i] or abs(di) >= tau[j]:
                        continue
                    if m < cap:
                        ea[m] = 2 * i + p
                        eb[m] = 2 * j + q
                        ew[m] = 1.0 - dot
                    m += 1
    return m


@njit(cache=True)
def _find(parent, a):
    r = a
    while parent[r] != r:
        r = parent[r]
    while parent[a] != r:
        nxt = parent[a]
        parent[a] = r
        a = nxt
    return r


@njit(cache=True)
def union_in_order(parent, size, ea, eb, order):
    """Kruskal-style agglomeration: the edges taken in ``order`` (most similar first) merge the clusters of
    their ends (union by size, path compression). Returns the number of merges."""
    merges = 0
    for t in range(order.shape[0]):
        e = order[t]
        ra = _find(parent, ea[e])
        rb = _find(parent, eb[e])
        if ra == rb:
            continue
        if size[ra] < size[rb]:
            ra, rb = rb, ra
        parent[rb] = ra
        size[ra] += size[rb]
        merges += 1
    return merges


@njit(cache=True)
def roots(parent):
    """The root of every element (compresses the paths)."""
    out = np.empty(parent.shape[0], np.int64)
    for a in range(parent.shape[0]):
        out[a] = _find(parent, a)
    return out


@njit(cache=True)
def _fans_range(vpos, vnrm, vrad, cand, lo, hi, out, nout):
    """The Delaunay fan of each vertex v in [lo, hi) among its candidates ``cand[v]`` (-1 = none), in the
    vertex's plane (normal ``vnrm[v]``): the Voronoi cell of v is clipped from the square of half-side
    ``vrad[v]`` by the bisectors of the projected candidates; consecutive cell edges that come from two
    candidates a, b give the triangle (v, a, b), counter-clockwise about vnrm[v]. Cell edges of the square
    (v's region reaches farther than vrad) give no triangle, so no triangle has a circumradius much beyond
    vrad. Writes the pairs (a, b) into out[v, :nout[v]]."""
    kc = cand.shape[1]
    cap = out.shape[1]
    maxp = kc + 8
    px = np.empty(maxp)
    py = np.empty(maxp)
    pl = np.empty(maxp, np.int64)
    qx = np.empty(maxp)
    qy = np.empty(maxp)
    ql = np.empty(maxp, np.int64)
    cx = np.empty(kc)
    cy = np.empty(kc)
    for v in range(lo, hi):
        nout[v] = 0
        n0, n1, n2 = vnrm[v, 0], vnrm[v, 1], vnrm[v, 2]
        # a tangent basis (e1, e2) with e1 x e2 = n
        if abs(n0) < 0.9:
            a0, a1, a2 = 1.0, 0.0, 0.0
        else:
            a0, a1, a2 = 0.0, 1.0, 0.0
        d = a0 * n0 + a1 * n1 + a2 * n2
        e10, e11, e12 = a0 - d * n0, a1 - d * n1, a2 - d * n2
        ln = np.sqrt(e10 * e10 + e11 * e11 + e12 * e12)
        e10 /= ln
        e11 /= ln
        e12 /= ln
        e20 = n1 * e12 - n2 * e11
        e21 = n2 * e10 - n0 * e12
        e22 = n0 * e11 - n1 * e10
        r = vrad[v]
        px[0], py[0], pl[0] = -r, -r, -1
        px[1], py[1], pl[1] = r, -r, -1
        px[2], py[2], pl[2] = r, r, -1
        px[3], py[3], pl[3] = -r, r, -1
        npoly = 4
        for t in range(kc):
            w = cand[v, t]
            if w < 0:
                continue
            x0 = vpos[w, 0] - vpos[v, 0]
            x1 = vpos[w, 1] - vpos[v, 1]
            x2 = vpos[w, 2] - vpos[v, 2]
            ux = x0 * e10 + x1 * e11 + x2 * e12
            uy = x0 * e20 + x1 * e21 + x2 * e22
            cx[t] = ux
            cy[t] = uy
            h = 0.5 * (ux * ux + uy * uy)
            if h <= 1e-24 * r * r:
                continue
            # keep {x : x . u <= |u|^2 / 2}
            nq = 0
            for s in range(npoly):
                s1 = s + 1 if s + 1 < npoly else 0
                fa = px[s] * ux + py[s] * uy - h
                fb = px[s1] * ux + py[s1] * uy - h
                ina = fa <= 0.0
                inb = fb <= 0.0
                if ina:
                    qx[nq], qy[nq], ql[nq] = px[s], py[s], pl[s]
                    nq += 1
                    if not inb:
                        tt = fa / (fa - fb)
                        qx[nq] = px[s] + tt * (px[s1] - px[s])
                        qy[nq] = py[s] + tt * (py[s1] - py[s])
                        ql[nq] = t
                        nq += 1
                elif inb:
                    tt = fa / (fa - fb)
                    qx[nq] = px[s] + tt * (px[s1] - px[s])
                    qy[nq] = py[s] + tt * (py[s1] - py[s])
                    ql[nq] = pl[s]
                    nq += 1
                if nq >= maxp - 1:
                    break
            npoly = nq
            for s in range(npoly):
                px[s], py[s], pl[s] = qx[s], qy[s], ql[s]
            if npoly < 3:
                break
        if npoly < 3:
            continue
        k = 0
        for s in range(npoly):
            s1 = s + 1 if s + 1 < npoly else 0
            la = pl[s]
            lb = pl[s1]
            if la < 0 or lb < 0 or la == lb:
                continue
            if k < cap:
                out[v, k, 0] = cand[v, la]
                out[v, k, 1] = cand[v, lb]
                k += 1
        nout[v] = k


@njit(cache=True)
def orient_faces(faces, start_of, adj):
    """Consistent winding by breadth-first search over faces sharing a manifold edge: ``adj`` lists, for the
    faces ``start_of[f]:start_of[f + 1]``, the neighbouring faces; a neighbour is flipped when it traverses
    the shared edge in the same direction as its (already fixed) parent. Flips ``faces`` in place; returns
    the component id of every face."""
    nf = faces.shape[0]
    comp = np.full(nf, -1, np.int64)
    queue = np.empty(nf, np.int64)
    ncomp = 0
    for s in range(nf):
        if comp[s] >= 0:
            continue
        comp[s] = ncomp
        head = 0
        tail = 0
        queue[tail] = s
        tail += 1
        while head < tail:
            f = queue[head]
            head += 1
            for t in range(start_of[f], start_of[f + 1]):
                g = adj[t]
                if comp[g] >= 0:
                    continue
                # the shared edge (u, v) as f traverses it
                same = False
                for a in range(3):
                    u = faces[f, a]
                    v = faces[f, (a + 1) % 3]
                    for b in range(3):
                        if faces[g, b] == u and faces[g, (b + 1) % 3] == v:
                            same = True
                if same:
                    tmp = faces[g, 1]
                    faces[g, 1] = faces[g, 2]
                    faces[g, 2] = tmp
                comp[g] = ncomp
                queue[tail] = g
                tail += 1
        ncomp += 1
    return comp


@njit(cache=True)
def vote_members(pts, nbr, kp, node_surf, centers, normals, tau, min_votes, fixed, member, anchor_out):
    """Surfaces of each point by the votes of its kp neighbours: a neighbour's node of surface S votes for S
    when its plane (``centers``/``normals`` (2 N, 3), the node's anchor plane; ``node_surf`` (2 N,), -1 =
    none) passes within ``tau[i]`` of the point. Where ``fixed[i]`` the first surface member[i, 0] stays and
    the best-voted other one (at least ``min_votes``) becomes member[i, 1]; elsewhere the two best-voted
    surfaces replace member[i] (when any has the votes). anchor_out (N, 2): the voting node whose plane is
    nearest (-1 where member[i] was not set here)."""
    npts = pts.shape[0]
    ks = np.empty(2 * kp, np.int64)
    kv = np.zeros(2 * kp, np.int64)
    kb = np.empty(2 * kp, np.int64)
    kd = np.empty(2 * kp)
    for i in range(npts):
        if fixed[i] and member[i, 1] >= 0:
            continue
        ns = 0
        cnt = 0
        for col in range(nbr.shape[1]):
            j = nbr[i, col]
            if j >= npts:
                continue
            if j != i:
                cnt += 1
                if cnt > kp:
                    break
            for q in range(2):
                node = 2 * j + q
                s = node_surf[node]
                if s < 0 or (fixed[i] and s == member[i, 0]):
                    continue
                d = abs((pts[i, 0] - centers[node, 0]) * normals[node, 0] + (pts[i, 1] - centers[node, 1])
                        * normals[node, 1] + (pts[i, 2] - centers[node, 2]) * normals[node, 2])
                if d >= tau[i]:
                    continue
                f = -1
                for t in range(ns):
                    if ks[t] == s:
                        f = t
                if f < 0:
                    f = ns
                    ks[f] = s
                    kv[f] = 0
                    kd[f] = np.inf
                    ns += 1
                kv[f] += 1
                if d < kd[f]:
                    kd[f] = d
                    kb[f] = node
        b1 = -1
        b2 = -1
        for t in range(ns):
            if kv[t] < min_votes:
                continue
            if b1 < 0 or kv[t] > kv[b1]:
                b2 = b1
                b1 = t
            elif b2 < 0 or kv[t] > kv[b2]:
                b2 = t
        if fixed[i]:
            if b1 >= 0:
                member[i, 1] = ks[b1]
                anchor_out[i, 1] = kb[b1]
        elif b1 >= 0:
            member[i, 0] = ks[b1]
            anchor_out[i, 0] = kb[b1]
            if b2 >= 0:
                member[i, 1] = ks[b2]
                anchor_out[i, 1] = kb[b2]
            else:
                member[i, 1] = -1


@njit(cache=True)
def orient_vertex_normals(vnrm, cand):
    """Flip the unit normals ``vnrm`` (V, 3) in place so that they agree in sign along the candidate graph
    ``cand`` (V, C) (-1 = none): a breadth-first walk from each unvisited vertex gives every reached
    neighbour the sign that makes its normal agree with the vertex it was reached from."""
    nv = vnrm.shape[0]
    seen = np.zeros(nv, np.bool_)
    queue = np.empty(nv, np.int64)
    for s in range(nv):
        if seen[s]:
            continue
        seen[s] = True
        head = 0
        tail = 1
        queue[0] = s
        while head < tail:
            v = queue[head]
            head += 1
            for t in range(cand.shape[1]):
                w = cand[v, t]
                if w < 0 or seen[w]:
                    continue
                seen[w] = True
                if vnrm[v, 0] * vnrm[w, 0] + vnrm[v, 1] * vnrm[w, 1] + vnrm[v, 2] * vnrm[w, 2] < 0.0:
                    vnrm[w, 0] = -vnrm[w, 0]
                    vnrm[w, 1] = -vnrm[w, 1]
                    vnrm[w, 2] = -vnrm[w, 2]
                queue[tail] = w
                tail += 1


@njit(cache=True)
def _has(table, key):
    cap = table.shape[0]
    h = (key * 0x5851F42D4C957F2D) & (cap - 1)
    while table[h] >= 0:
        if table[h] == key:
            return True
        h = (h + 1) & (cap - 1)
    return False


@njit(cache=True)
def select_faces(tris, nverts, need):
    """Greedy choice of the oriented triangles ``tris`` (F, 3), taken in the given order (most agreed
    first): a triangle is kept when none of its three directed edges is used by a kept one (so no edge has
    more than two triangles and the two traverse it in opposite directions) and at least ``need[f]`` of its
    edges are already used in the opposite direction (a triangle that only one fan proposes must close a
    notch of the kept ones, not start on its own). Returns the kept mask."""
    nf = tris.shape[0]
    cap = 1
    while cap < 8 * nf + 8:
        cap *= 2
    table = np.full(cap, -1, np.int64)
    keep = np.zeros(nf, np.bool_)
    for f in range(nf):
        ok = True
        twins = 0
        for a in range(3):
            u = tris[f, a]
            v = tris[f, (a + 1) % 3]
            if _has(table, u * nverts + v):
                ok = False
                break
            if _has(table, v * nverts + u):
                twins += 1
        if not ok or twins < need[f]:
            continue
        keep[f] = True
        for a in range(3):
            key = tris[f, a] * nverts + tris[f, (a + 1) % 3]
            h = (key * 0x5851F42D4C957F2D) & (cap - 1)
            while table[h] >= 0:
                h = (h + 1) & (cap - 1)
            table[h] = key
    return keep


@njit(cache=True)
def _sigma_range(pts, nbr, kp, lo, hi, out):
    """RMS distance of the neighbourhood (itself and its kp nearest) of each point in [lo, hi) from its PCA
    plane."""
    npts = pts.shape[0]
    idx = np.empty(kp + 1, np.int64)
    c = np.empty(3)
    n = np.empty(3)
    for i in range(lo, hi):
        m = 0
        for col in range(min(kp + 1, nbr.shape[1])):
            j = nbr[i, col]
            if j < npts:
                idx[m] = j
                m += 1
        _pca(pts, idx, m, c, n)
        ss = 0.0
        for t in range(m):
            j = idx[t]
            d = (pts[j, 0] - c[0]) * n[0] + (pts[j, 1] - c[1]) * n[1] + (pts[j, 2] - c[2]) * n[2]
            ss += d * d
        out[i] = np.sqrt(ss / m)


_BLOCK = 512


@njit(cache=True, nogil=True, parallel=True)
def fit_planes(pts, nbr, kp, tau, tri_u, min_inliers, sep_cos, lo, hi, centers, normals, counts, dist, rms):
    """Up to two planes per point i in [lo, hi) (see ``_fit_range``), blocks of points in parallel."""
    nb = (hi - lo + _BLOCK - 1) // _BLOCK
    for b in prange(nb):
        a = lo + b * _BLOCK
        _fit_range(pts, nbr, kp, tau, tri_u, min_inliers, sep_cos, a, min(hi, a + _BLOCK), centers, normals,
                   counts, dist, rms)


@njit(cache=True, nogil=True, parallel=True)
def fans(vpos, vnrm, vrad, cand, lo, hi, out, nout):
    """The Delaunay fans of the vertices in [lo, hi) (see ``_fans_range``), blocks in parallel."""
    nb = (hi - lo + _BLOCK - 1) // _BLOCK
    for b in prange(nb):
        a = lo + b * _BLOCK
        _fans_range(vpos, vnrm, vrad, cand, a, min(hi, a + _BLOCK), out, nout)


@njit(cache=True, nogil=True, parallel=True)
def local_sigma(pts, nbr, kp, out):
    """RMS distance of each point's neighbourhood (itself and its kp nearest) from its PCA plane."""
    n = pts.shape[0]
    nb = (n + _BLOCK - 1) // _BLOCK
    for b in prange(nb):
        a = b * _BLOCK
        _sigma_range(pts, nbr, kp, a, min(n, a + _BLOCK), out)

"""numba kernels of scattered-data interpolation: point location by a visibility walk in a 2-D or 3-D
Delaunay triangulation and Sibson's natural-neighbour coordinates in 2-D.

Point location starts at a simplex incident to the nearest site and walks across the facet of the most
negative barycentric coordinate; a facet on the hull crossed by more than ``tol`` means the query is
outside the convex hull (a hull facet lies on a supporting line/plane of the hull). A walk that has not
arrived after ``max_steps`` falls back to a scan of every simplex.

Sibson coordinates: the Bowyer-Watson cavity of the query (triangles whose circumcircle contains it) is
collected by a breadth-first search from the containing triangle. The area that the query's new Voronoi
cell steals from natural neighbour ``u`` is the polygon bounded by old Voronoi edges (dual to the cavity's
interior edges), the parts of old Voronoi edges between a cavity circumcentre and a new Voronoi vertex
(dual to the cavity's boundary edges) and the bisector of the query and ``u``. Every directed polygon edge
is added to its vertex's shoelace sum locally, so no sorting around a vertex is needed, and the new
Voronoi vertices of interior cavity edges (at infinity when the query lies on such an edge) never appear.
Coordinates are relative to the query for accuracy.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from splatview.algorithms.triangulate._predicates import incircle


@njit(cache=True)
def _bary2(points, simplices, t, qx, qy, lam):
    a, b, c = simplices[t, 0], simplices[t, 1], simplices[t, 2]
    ax, ay = points[a, 0], points[a, 1]
    bx, by = points[b, 0], points[b, 1]
    cx, cy = points[c, 0], points[c, 1]
    det = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    if det == 0.0:
        return False
    lam[0] = ((bx - qx) * (cy - qy) - (by - qy) * (cx - qx)) / det
    lam[1] = ((cx - qx) * (ay - qy) - (cy - qy) * (ax - qx)) / det
    lam[2] = ((ax - qx) * (by - qy) - (ay - qy) * (bx - qx)) / det
    return True


@njit(cache=True)
def _det3(ux, uy, uz, vx, vy, vz, wx, wy, wz):
    return ux * (vy * wz - vz * wy) - uy * (vx * wz - vz * wx) + uz * (vx * wy - vy * wx)


@njit(cache=True)
def _bary3(points, simplices, t, q, lam):
    # with q as origin: lam_j = orient(simplex with vertex j replaced by q) / orient(simplex)
    i0, i1, i2, i3 = simplices[t, 0], simplices[t, 1], simplices[t, 2], simplices[t, 3]
    ax, ay, az = points[i0, 0] - q[0], points[i0, 1] - q[1], points[i0, 2] - q[2]
    bx, by, bz = points[i1, 0] - q[0], points[i1, 1] - q[1], points[i1, 2] - q[2]
    cx, cy, cz = points[i2, 0] - q[0], points[i2, 1] - q[1], points[i2, 2] - q[2]
    dx, dy, dz = points[i3, 0] - q[0], points[i3, 1] - q[1], points[i3, 2] - q[2]
    v0 = _det3(bx, by, bz, cx, cy, cz, dx, dy, dz)
    v1 = -_det3(ax, ay, az, cx, cy, cz, dx, dy, dz)
    v2 = _det3(ax, ay, az, bx, by, bz, dx, dy, dz)
    v3 = -_det3(ax, ay, az, bx, by, bz, cx, cy, cz)
    det = v0 + v1 + v2 + v3
    if det == 0.0:
        return False
    lam[0] = v0 / det
    lam[1] = v1 / det
    lam[2] = v2 / det
    lam[3] = v3 / det
    return True


@njit(cache=True)
def _bary(points, simplices, t, q, lam):
    if simplices.shape[1] == 3:
        return _bary2(points, simplices, t, q[0], q[1], lam)
    return _bary3(points, simplices, t, q, lam)


@njit(cache=True)
def locate(points, simplices, neighbors, start, queries, tol, max_steps, out_simplex, out_bary):
    """Containing simplex and barycentric coordinates of each query (-1 and NaN outside the hull).

    points (K, d) float64, simplices / neighbors (M, d+1) int32, start (Q,) int64 (a simplex to start
    from, -1 for 0), queries (Q, d) float64; writes out_simplex (Q,) int64 and out_bary (Q, d+1).
    Returns the number of walks that fell back to the full scan.
    """
    m = simplices.shape[0]
    nv = simplices.shape[1]
    lam = np.empty(nv)
    n_scan = 0
    for qi in range(queries.shape[0]):
        q = queries[qi]
        t = start[qi]
        if t < 0:
            t = 0
        found = -1
        outside = False
        for _ in range(max_steps):
            if not _bary(points, simplices, t, q, lam):
                break
            jmin = 0
            for j in range(1, nv):
                if lam[j] < lam[jmin]:
                    jmin = j
            if lam[jmin] >= -tol:
                found = t
                break
            for j in range(nv):
                if lam[j] < -tol and neighbors[t, j] < 0:
                    outside = True
            if outside:
                break
            t = neighbors[t, jmin]
        if found < 0 and not outside:
            n_scan += 1
            for t2 in range(m):
                if _bary(points, simplices, t2, q, lam):
                    ok = True
                    for j in range(nv):
                        if lam[j] < -tol:
                            ok = False
                    if ok:
                        found = t2
                        break
        out_simplex[qi] = found
        if found >= 0:
            _bary(points, simplices, found, q, lam)
            for j in range(nv):
                out_bary[qi, j] = lam[j]
        else:
            for j in range(nv):
                out_bary[qi, j] = np.nan
    return n_scan


@njit(cache=True)
def _circumcenter_rel(ax, ay, bx, by, cx, cy):
    # circumcentre of a, b, c computed with a as origin; returns (x, y, ok)
    ux, uy = bx - ax, by - ay
    vx, vy = cx - ax, cy - ay
    d = 2.0 * (ux * vy - uy * vx)
    if d == 0.0:
        return 0.0, 0.0, False
    uu = ux * ux + uy * uy
    vv = vx * vx + vy * vy
    return ax + (vy * uu - uy * vv) / d, ay + (ux * vv - vx * uu) / d, True


@njit(cache=True)
def _sibson_one(points, simplices, neighbors, qi, qx, qy, t0, hull_tol,
                tmark, tpos, stack, cav, ccx, ccy, vmark, vin, weight,
                bsrc, bdst, bgx, bgy, out_idx, out_w):
    """Sibson coordinates of one query inside triangle t0: natural neighbours in out_idx[:n], their
    (unnormalised, positive) stolen areas in out_w[:n]; returns n, or -1 when the query lies on the hull
    (within hull_tol), where the coordinates are those of linear interpolation along the hull edge."""
    stamp_in = 2 * qi
    stamp_out = 2 * qi + 1
    ns = 0
    ncav = 0
    stack[ns] = t0
    ns += 1
    tmark[t0] = stamp_in
    while ns > 0:
        ns -= 1
        t = stack[ns]
        tpos[t] = ncav
        cav[ncav] = t
        ncav += 1
        for j in range(3):
            nb = neighbors[t, j]
            if nb < 0 or tmark[nb] == stamp_in or tmark[nb] == stamp_out:
                continue
            a, b, c = simplices[nb, 0], simplices[nb, 1], simplices[nb, 2]
            if incircle(points[a, 0], points[a, 1], points[b, 0], points[b, 1], points[c, 0], points[c, 1],
                        qx, qy) > 0.0:
                tmark[nb] = stamp_in
                stack[ns] = nb
                ns += 1
            else:
                tmark[nb] = stamp_out
    # circumcentres of the cavity triangles, relative to q
    for k in range(ncav):
        t = cav[k]
        a, b, c = simplices[t, 0], simplices[t, 1], simplices[t, 2]
        x, y, ok = _circumcenter_rel(points[a, 0] - qx, points[a, 1] - qy, points[b, 0] - qx,
                                     points[b, 1] - qy, points[c, 0] - qx, points[c, 1] - qy)
        ccx[k] = x
        ccy[k] = y
    nb_count = 0
    nbd = 0
    for k in range(ncav):
        t = cav[k]
        for e in range(3):
            u = simplices[t, e]
            w = simplices[t, (e + 1) % 3]
            for v in (u, w):
                if vmark[v] != qi:
                    vmark[v] = qi
                    weight[v] = 0.0
                    vin[v] = -1
            nb = neighbors[t, (e + 2) % 3]
            if nb >= 0 and tmark[nb] == stamp_in:
                kk = tpos[nb]
                weight[u] += ccx[kk] * ccy[k] - ccy[kk] * ccx[k]
                continue
            ux, uy = points[u, 0] - qx, points[u, 1] - qy
            wx, wy = points[w, 0] - qx, points[w, 1] - qy
            cr = ux * wy - uy * wx             # twice the signed area of (q, u, w); > 0 inside
            if nb < 0 and cr <= hull_tol * ((wx - ux) ** 2 + (wy - uy) ** 2):
                return -1
            gx, gy, ok = _circumcenter_rel(0.0, 0.0, ux, uy, wx, wy)
            if not ok:
                return -1
            weight[u] += gx * ccy[k] - gy * ccx[k]
            weight[w] += ccx[k] * gy - ccy[k] * gx
            bsrc[nbd] = u
            bdst[nbd] = w
            bgx[nbd] = gx
            bgy[nbd] = gy
            vin[w] = nbd
            nbd += 1
    for e in range(nbd):
        u = bsrc[e]
        ei = vin[u]
        if ei >= 0:
            weight[u] += bgx[ei] * bgy[e] - bgy[ei] * bgx[e]
        out_idx[nb_count] = u
        out_w[nb_count] = 0.5 * weight[u]
        nb_count += 1
    return nb_count


@njit(cache=True)
def sibson(points, simplices, neighbors, queries, tri, bary, values, hull_tol, snap_tol, out, counts,
           coords_idx, coords_w, offsets):
    """Natural-neighbour interpolation of ``values`` (K, C) at the located queries (tri (Q,) int64, -1 =
    outside; bary (Q, 3)). Writes out (Q, C) (NaN outside) and counts (Q,) (natural neighbours; 0 outside;
    -1 where the query is on the hull and linear coordinates were used, 1 when snapped to a site).
    When offsets has Q + 1 entries, the coordinates are also written to coords_idx / coords_w at
    offsets[qi] (offsets from a previous counting pass)."""
    k = points.shape[0]
    m = simplices.shape[0]
    nc = values.shape[1]
    tmark = np.full(m, -1, np.int64)
    tpos = np.zeros(m, np.int64)
    stack = np.zeros(m, np.int64)
    cav = np.zeros(m, np.int64)
    ccx = np.zeros(m)
    ccy = np.zeros(m)
    vmark = np.full(k, -1, np.int64)
    vin = np.full(k, -1, np.int64)
    weight = np.zeros(k)
    cap = m + 3
    bsrc = np.zeros(cap, np.int64)
    bdst = np.zeros(cap, np.int64)
    bgx = np.zeros(cap)
    bgy = np.zeros(cap)
    idx = np.zeros(cap, np.int64)
    wts = np.zeros(cap)
    write = offsets.shape[0] == queries.shape[0] + 1
    for qi in range(queries.shape[0]):
        t0 = tri[qi]
        if t0 < 0:
            counts[qi] = 0
            for c in range(nc):
                out[qi, c] = np.nan
            continue
        jmax = 0
        for j in range(1, 3):
            if bary[qi, j] > bary[qi, jmax]:
                jmax = j
        n = -2
        if bary[qi, jmax] >= 1.0 - snap_tol:
            n = 1
            idx[0] = simplices[t0, jmax]
            wts[0] = 1.0
        else:
            n = _sibson_one(points, simplices, neighbors, qi, queries[qi, 0], queries[qi, 1], t0, hull_tol,
                            tmark, tpos, stack, cav, ccx, ccy, vmark, vin, weight, bsrc, bdst, bgx, bgy, idx, wts)
        if n == -1:
            for j in range(3):
                idx[j] = simplices[t0, j]
                wts[j] = max(bary[qi, j], 0.0)
            n = 3
            counts[qi] = -1
        else:
            counts[qi] = n
        s = 0.0
        for i in range(n):
            s += wts[i]
        for c in range(nc):
            acc = 0.0
            for i in range(n):
                acc += wts[i] * values[idx[i], c]
            out[qi, c] = acc / s
        if write:
            o = offsets[qi]
            for i in range(n):
                coords_idx[o + i] = idx[i]
                coords_w[o + i] = wts[i] / s
    return 0


@njit(cache=True)
def rbf_eval(sites, coef, queries, kind, scale, out):
    """out[q, c] += sum_i phi(|queries[q] - sites[i]|) * coef[i, c] for the global kernels: kind 0 thin-plate
    r^2 log r, kind 1 Gaussian exp(-(scale r)^2). Fused distance, kernel and product (no Q x N matrix)."""
    n, d = sites.shape
    nc = coef.shape[1]
    s2 = scale * scale
    acc = np.empty(nc)
    for qi in range(queries.shape[0]):
        for c in range(nc):
            acc[c] = 0.0
        for i in range(n):
            r2 = 0.0
            for a in range(d):
                t = queries[qi, a] - sites[i, a]
                r2 += t * t
            if kind == 0:
                phi = 0.5 * r2 * np.log(r2) if r2 > 0.0 else 0.0
            else:
                phi = np.exp(-s2 * r2)
            for c in range(nc):
                acc[c] += phi * coef[i, c]
        for c in range(nc):
            out[qi, c] += acc[c]


@njit(cache=True)
def barycentric_values(simplices, simplex, bary, values, out):
    """out[q] = sum_j bary[q, j] * values[simplices[simplex[q], j]]; NaN where simplex[q] < 0."""
    nv = simplices.shape[1]
    nc = values.shape[1]
    for qi in range(simplex.shape[0]):
        t = simplex[qi]
        for c in range(nc):
            if t < 0:
                out[qi, c] = np.nan
                continue
            acc = 0.0
            for j in range(nv):
                acc += bary[qi, j] * values[simplices[t, j], c]
            out[qi, c] = acc

"""numba kernels of ball pivoting (:mod:`splatview.algorithms.reconstruct.ball_pivot`).

State shared by the kernels (arrays owned and grown by the Python driver):

* grid: a dense uniform grid (``dims``, x fastest, one empty cell of margin on every side); the points
  sorted by cell (``cell_pts``) and where each cell's run starts (``cell_start``, C + 1);
* faces ``F`` (Fcap, 3) int32, counted by ``cnt[0]``;
* edges ``EA, EB`` (directed as in their first triangle, whose third vertex is ``EO``), ``EC`` (Ecap, 3)
  the centre of that triangle's ball, ``ES`` status (``ACTIVE`` on the front, ``BOUNDARY`` given up,
  ``INTERIOR`` in two triangles), counted by ``cnt[1]``; a hash table ``ekeys``/``evals`` from the
  undirected key ``min * N + max`` to the edge number;
* the queue ``Q`` of front edges, ``cnt[2]`` (head) .. ``cnt[3]`` (tail);
* ``used`` (N,) uint8 (a vertex of some triangle), ``vfront`` (N,) int32 (front edges at each vertex:
  a used vertex with none is interior and takes no more triangles);
* ``cnt[4]`` the position in ``seed_order`` of the next point to try as a seed.
"""
from __future__ import annotations

import numpy as np
from numba import njit

ACTIVE, BOUNDARY, INTERIOR = 0, 1, 2
EMPTY_SLACK = 1e-7        # a point counts as inside a ball when d^2 < rho^2 (1 - EMPTY_SLACK)
THETA_ZERO = 1e-7         # pivot angles in (-THETA_ZERO, 0) count as 0 (cospherical points)
PATIENT = True            # pass over a point whose triangle does not fit the mesh (else: boundary edge)
SEED_NEIGHBOURS = 8      # a seed triangle is sought among this many nearest unused neighbours
TWO_PI = 2.0 * np.pi
_MUL = np.uint64(0x9E3779B97F4A7C15)


@njit(cache=True)
def _slot(key, bits):
    h = np.uint64(key) * _MUL
    return np.int64(h >> np.uint64(64 - bits))


@njit(cache=True)
def hash_insert(keys, vals, bits, key, val):
    """Insert ``key -> val`` (keys of -1 are free slots)."""
    mask = (np.int64(1) << bits) - 1
    s = _slot(key, bits)
    while keys[s] != -1:
        if keys[s] == key:
            vals[s] = val
            return
        s = (s + 1) & mask
    keys[s] = key
    vals[s] = val


@njit(cache=True)
def hash_find(keys, vals, bits, key):
    """The value of ``key``, -1 when absent."""
    mask = (np.int64(1) << bits) - 1
    s = _slot(key, bits)
    while keys[s] != -1:
        if keys[s] == key:
            return vals[s]
        s = (s + 1) & mask
    return -1


@njit(cache=True)
def rehash_edges(EA, EB, ne, n, bits):
    """The edge hash table, rebuilt for ``ne`` edges in a table of ``2**bits`` slots."""
    keys = np.full(np.int64(1) << bits, -1, np.int64)
    vals = np.full(np.int64(1) << bits, -1, np.int32)
    for e in range(ne):
        a, b = np.int64(EA[e]), np.int64(EB[e])
        hash_insert(keys, vals, bits, min(a, b) * n + max(a, b), e)
    return keys, vals


@njit(cache=True)
def _gather(qx, qy, qz, r2, P, origin, inv_cell, dims, cell_start, cell_pts, out):
    """Points within sqrt(r2) of q (r <= the cell edge) into ``out``; their count. The grid is dense with a
    margin of one cell, x fastest; the three cells of a row are one run of ``cell_pts``."""
    nx = dims[0]
    ny = dims[1]
    ci = min(max(np.int64((qx - origin[0]) * inv_cell) + 1, 1), nx - 2)
    cj = min(max(np.int64((qy - origin[1]) * inv_cell) + 1, 1), ny - 2)
    ck = min(max(np.int64((qz - origin[2]) * inv_cell) + 1, 1), dims[2] - 2)
    m = 0
    for dk in range(-1, 2):
        for dj in range(-1, 2):
            base = ci - 1 + nx * (cj + dj + ny * (ck + dk))
            for t in range(cell_start[base], cell_start[base + 3]):
                p = cell_pts[t]
                dx = P[p, 0] - qx
                dy = P[p, 1] - qy
                dz = P[p, 2] - qz
                if dx * dx + dy * dy + dz * dz <= r2:
                    out[m] = p
                    m += 1
    return m


@njit(cache=True)
def _ball(P, i0, i1, i2, rho2, out):
    """Centre of the ball of squared radius ``rho2`` through the three points on the side of the normal
    ``(p1 - p0) x (p2 - p0)`` into ``out``; False when the circumradius exceeds the radius or the
    triangle is degenerate."""
    ax = P[i1, 0] - P[i0, 0]
    ay = P[i1, 1] - P[i0, 1]
    az = P[i1, 2] - P[i0, 2]
    bx = P[i2, 0] - P[i0, 0]
    by = P[i2, 1] - P[i0, 1]
    bz = P[i2, 2] - P[i0, 2]
    nx = ay * bz - az * by
    ny = az * bx - ax * bz
    nz = ax * by - ay * bx
    nn = nx * nx + ny * ny + nz * nz
    a2 = ax * ax + ay * ay + az * az
    b2 = bx * bx + by * by + bz * bz
    if not nn > 1e-28 * a2 * b2:
        return False
    tx = a2 * bx - b2 * ax
    ty = a2 * by - b2 * ay
    tz = a2 * bz - b2 * az
    s = 0.5 / nn
    qx = (ty * nz - tz * ny) * s
    qy = (tz * nx - tx * nz) * s
    qz = (tx * ny - ty * nx) * s
    h2 = rho2 - (qx * qx + qy * qy + qz * qz)
    if h2 < 0.0:
        return False
    h = np.sqrt(h2 / nn)
    out[0] = P[i0, 0] + qx + h * nx
    out[1] = P[i0, 1] + qy + h * ny
    out[2] = P[i0, 2] + qz + h * nz
    return True


@njit(cache=True)
def _compatible(P, N, i0, i1, i2):
    """Whether the normal of the oriented triangle agrees (positive dot product) with its vertex normals."""
    ax = P[i1, 0] - P[i0, 0]
    ay = P[i1, 1] - P[i0, 1]
    az = P[i1, 2] - P[i0, 2]
    bx = P[i2, 0] - P[i0, 0]
    by = P[i2, 1] - P[i0, 1]
    bz = P[i2, 2] - P[i0, 2]
    nx = ay * bz - az * by
    ny = az * bx - ax * bz
    nz = ax * by - ay * bx
    return (nx * N[i0, 0] + ny * N[i0, 1] + nz * N[i0, 2] > 0.0
            and nx * N[i1, 0] + ny * N[i1, 1] + nz * N[i1, 2] > 0.0
            and nx * N[i2, 0] + ny * N[i2, 1] + nz * N[i2, 2] > 0.0)


@njit(cache=True)
def _above(P, i0, i1, i2, c):
    """Whether ``c`` is on the side of the normal ``(p1 - p0) x (p2 - p0)`` (or in the plane)."""
    ax = P[i1, 0] - P[i0, 0]
    ay = P[i1, 1] - P[i0, 1]
    az = P[i1, 2] - P[i0, 2]
    bx = P[i2, 0] - P[i0, 0]
    by = P[i2, 1] - P[i0, 1]
    bz = P[i2, 2] - P[i0, 2]
    nx = ay * bz - az * by
    ny = az * bx - ax * bz
    nz = ax * by - ay * bx
    return nx * (c[0] - P[i0, 0]) + ny * (c[1] - P[i0, 1]) + nz * (c[2] - P[i0, 2]) >= 0.0


@njit(cache=True)
def _empty(P, c, rho2, near, k, i0, i1, i2):
    """Whether no point of ``near[:k]`` other than the three lies inside the ball (with a relative slack,
    so that cospherical points count as on the sphere)."""
    lim = rho2 * (1.0 - EMPTY_SLACK)
    for t in range(k):
        p = near[t]
        if p == i0 or p == i1 or p == i2:
            continue
        dx = P[p, 0] - c[0]
        dy = P[p, 1] - c[1]
        dz = P[p, 2] - c[2]
        if dx * dx + dy * dy + dz * dz < lim:
            return False
    return True


@njit(cache=True)
def _new_edge(a, b, o, c, n, EA, EB, EO, EC, ES, ekeys, evals, ebits, Q, cnt, vfront):
    e = cnt[1]
    EA[e] = a
    EB[e] = b
    EO[e] = o
    EC[e, 0] = c[0]
    EC[e, 1] = c[1]
    EC[e, 2] = c[2]
    ES[e] = ACTIVE
    cnt[1] = e + 1
    aa, bb = np.int64(a), np.int64(b)
    hash_insert(ekeys, evals, ebits, min(aa, bb) * n + max(aa, bb), e)
    Q[cnt[3]] = e
    cnt[3] += 1
    vfront[a] += 1
    vfront[b] += 1


@njit(cache=True)
def _find_edge(a, b, n, ekeys, evals, ebits):
    aa, bb = np.int64(a), np.int64(b)
    return hash_find(ekeys, evals, ebits, min(aa, bb) * n + max(aa, bb))


@njit(cache=True)
def _try_seed(p, P, N, rho, origin, inv_cell, dims, cell_start, cell_pts, used, vfront, F,
              EA, EB, EO, EC, ES, ekeys, evals, ebits, Q, cnt, near, cand, dist, cbuf):
    """Look for a seed triangle at the unused point ``p``; add it and its three front edges."""
    n = P.shape[0]
    rho2 = rho * rho
    k = _gather(P[p, 0], P[p, 1], P[p, 2], 4.0 * rho2, P, origin, inv_cell, dims, cell_start,
                cell_pts, near)
    m = 0
    for t in range(k):
        y = near[t]
        if y == p or used[y]:
            continue
        dx = P[y, 0] - P[p, 0]
        dy = P[y, 1] - P[p, 1]
        dz = P[y, 2] - P[p, 2]
        # insertion into the sorted list of the SEED_NEIGHBOURS nearest
        d2 = dx * dx + dy * dy + dz * dz
        if m == SEED_NEIGHBOURS and d2 >= dist[m - 1]:
            continue
        j = m if m < SEED_NEIGHBOURS else m - 1
        while j > 0 and dist[j - 1] > d2:
            dist[j] = dist[j - 1]
            cand[j] = cand[j - 1]
            j -= 1
        dist[j] = d2
        cand[j] = y
        if m < SEED_NEIGHBOURS:
            m += 1
    for i in range(m):
        for j in range(i + 1, m):
            q = cand[i]
            r = cand[j]
            if not _compatible(P, N, p, q, r):
                q, r = r, q
                if not _compatible(P, N, p, q, r):
                    continue
            if not _ball(P, p, q, r, rho2, cbuf):
                continue
            if not _empty(P, cbuf, rho2, near, k, p, q, r):
                continue
            f = cnt[0]
            F[f, 0] = p
            F[f, 1] = q
            F[f, 2] = r
            cnt[0] = f + 1
            used[p] = 1
            used[q] = 1
            used[r] = 1
            _new_edge(p, q, r, cbuf, n, EA, EB, EO, EC, ES, ekeys, evals, ebits, Q, cnt, vfront)
            _new_edge(q, r, p, cbuf, n, EA, EB, EO, EC, ES, ekeys, evals, ebits, Q, cnt, vfront)
            _new_edge(r, p, q, cbuf, n, EA, EB, EO, EC, ES, ekeys, evals, ebits, Q, cnt, vfront)
            return True
    return False


@njit(cache=True)
def _pivot(e, P, N, rho, origin, inv_cell, dims, cell_start, cell_pts, used, vfront, F,
           EA, EB, EO, EC, ES, ekeys, evals, ebits, Q, cnt, near, cand, theta, cbuf):
    """Pivot the ball of front edge ``e`` around it; add the triangle it reaches (join or glue) or mark
    the edge a boundary edge. Returns whether a triangle was added."""
    n = P.shape[0]
    rho2 = rho * rho
    a = EA[e]
    b = EB[e]
    o = EO[e]
    mx = 0.5 * (P[a, 0] + P[b, 0])
    my = 0.5 * (P[a, 1] + P[b, 1])
    mz = 0.5 * (P[a, 2] + P[b, 2])
    ex = P[b, 0] - P[a, 0]
    ey = P[b, 1] - P[a, 1]
    ez = P[b, 2] - P[a, 2]
    el = np.sqrt(ex * ex + ey * ey + ez * ez)
    ex /= el
    ey /= el
    ez /= el
    ux = EC[e, 0] - mx
    uy = EC[e, 1] - my
    uz = EC[e, 2] - mz
    d = ux * ex + uy * ey + uz * ez
    ux -= d * ex
    uy -= d * ey
    uz -= d * ez
    ul = np.sqrt(ux * ux + uy * uy + uz * uz)
    if ul <= 1e-12 * el:
        # the ball's centre is on the edge (its length is the diameter): start from the triangle normal
        ox = P[o, 0] - P[a, 0]
        oy = P[o, 1] - P[a, 1]
        oz = P[o, 2] - P[a, 2]
        ux = ey * oz - ez * oy
        uy = ez * ox - ex * oz
        uz = ex * oy - ey * ox
        ul = np.sqrt(ux * ux + uy * uy + uz * uz)
    ux /= ul
    uy /= ul
    uz /= ul
    # rotation about +e moves the ball away from the opposite vertex: v = e x u
    vx = ey * uz - ez * uy
    vy = ez * ux - ex * uz
    vz = ex * uy - ey * ux
    # the centre runs on the circle m + rg (cos t u + sin t v); it first touches x where
    # |c(t) - x| = rho: cos(t - phi) = (rg^2 + |x - m|^2 - rho^2) / (2 rg R), R = distance of x from the axis
    rg2 = max(rho2 - 0.25 * el * el, 0.0)
    rg = np.sqrt(rg2)
    k = _gather(mx, my, mz, 4.0 * rho2, P, origin, inv_cell, dims, cell_start, cell_pts, near)
    nc = 0
    for t in range(k):
        x = near[t]
        if x == a or x == b or x == o:
            continue
        px = P[x, 0] - mx
        py = P[x, 1] - my
        pz = P[x, 2] - mz
        xu = px * ux + py * uy + pz * uz
        xv = px * vx + py * vy + pz * vz
        r2 = xu * xu + xv * xv
        num = rg2 + px * px + py * py + pz * pz - rho2
        if num > 0.0 and num * num > 4.0 * rg2 * r2:
            continue                    # the ball never reaches x
        den = 2.0 * rg * np.sqrt(r2)
        if not den > 0.0:
            continue
        cval = num / den
        if cval < -1.0:
            continue                    # x would be inside the ball all the way round
        th = np.arctan2(xv, xu) - np.arccos(cval)
        if th < 0.0:
            th = 0.0 if th > -THETA_ZERO else th + TWO_PI
            if th >= TWO_PI:
                th -= TWO_PI
        cand[nc] = x
        theta[nc] = th
        nc += 1
    x = -1
    for _ in range(nc):
        best = -1
        bt = np.inf
        for t in range(nc):
            if theta[t] < bt:
                bt = theta[t]
                best = t
        if best < 0:
            break
        y = cand[best]
        theta[best] = np.inf
        if not _compatible(P, N, b, a, y):
            continue
        ct = np.cos(bt) * rg
        st = np.sin(bt) * rg
        cbuf[0] = mx + ct * ux + st * vx
        cbuf[1] = my + ct * uy + st * vy
        cbuf[2] = mz + ct * uz + st * vz
        if not _above(P, b, a, y, cbuf):
            continue
        if not _empty(P, cbuf, rho2, near, k, a, b, y):
            continue
        # the ball rests on a, b, y: the triangle must fit the mesh (y not interior, no third triangle on an
        # edge, neighbours oriented alike); otherwise, as in the paper, the edge is a boundary edge, or
        # (PATIENT) the ball pivots on to the next point
        if used[y] and vfront[y] == 0:
            if PATIENT:
                continue
            break
        e1 = _find_edge(a, y, n, ekeys, evals, ebits)
        if e1 >= 0 and not (ES[e1] != INTERIOR and EA[e1] == y and EB[e1] == a):
            if PATIENT:
                continue
            break
        e2 = _find_edge(y, b, n, ekeys, evals, ebits)
        if e2 >= 0 and not (ES[e2] != INTERIOR and EA[e2] == b and EB[e2] == y):
            if PATIENT:
                continue
            break
        x = y
        break
    if x < 0:
        ES[e] = BOUNDARY
        return False
    f = cnt[0]
    F[f, 0] = b
    F[f, 1] = a
    F[f, 2] = x
    cnt[0] = f + 1
    used[x] = 1
    ES[e] = INTERIOR
    vfront[a] -= 1
    vfront[b] -= 1
    if e1 >= 0:
        ES[e1] = INTERIOR         # glue: the front edge x -> a is closed by this triangle
        vfront[a] -= 1
        vfront[x] -= 1
    else:
        _new_edge(a, x, b, cbuf, n, EA, EB, EO, EC, ES, ekeys, evals, ebits, Q, cnt, vfront)
    if e2 >= 0:
        ES[e2] = INTERIOR
        vfront[x] -= 1
        vfront[b] -= 1
    else:
        _new_edge(x, b, a, cbuf, n, EA, EB, EO, EC, ES, ekeys, evals, ebits, Q, cnt, vfront)
    return True


@njit(cache=True)
def advance(P, N, rho, origin, inv_cell, dims, cell_start, cell_pts, used, vfront, F,
            EA, EB, EO, EC, ES, ekeys, evals, ebits, Q, cnt, seed_order, budget, near, cand, theta, cbuf):
    """Run the front (and, when it is empty, the seeding) for at most ``budget`` steps; each step adds at
    most one triangle, three edges and three queue entries. Returns True when this radius is done."""
    steps = 0
    while steps < budget:
        if cnt[2] < cnt[3]:
            e = Q[cnt[2]]
            cnt[2] += 1
            if ES[e] != ACTIVE:
                continue
            steps += 1
            _pivot(e, P, N, rho, origin, inv_cell, dims, cell_start, cell_pts, used, vfront, F,
                   EA, EB, EO, EC, ES, ekeys, evals, ebits, Q, cnt, near, cand, theta, cbuf)
        else:
            if cnt[4] >= seed_order.shape[0]:
                return True
            p = seed_order[cnt[4]]
            cnt[4] += 1
            if used[p]:
                continue
            steps += 1
            _try_seed(p, P, N, rho, origin, inv_cell, dims, cell_start, cell_pts, used, vfront,
                      F, EA, EB, EO, EC, ES, ekeys, evals, ebits, Q, cnt, near, cand, theta, cbuf)
    return False


@njit(cache=True)
def reactivate(P, rho, origin, inv_cell, dims, cell_start, cell_pts, EA, EB, EO, EC, ES, Q, cnt,
               near, cbuf):
    """Put back on the front each boundary edge whose triangle has an empty ball of the new radius
    (its centre replaces the old one). Returns how many were put back."""
    rho2 = rho * rho
    back = 0
    for e in range(cnt[1]):
        if ES[e] != BOUNDARY:
            continue
        a = EA[e]
        b = EB[e]
        o = EO[e]
        if not _ball(P, a, b, o, rho2, cbuf):
            continue
        k = _gather(0.5 * (P[a, 0] + P[b, 0]), 0.5 * (P[a, 1] + P[b, 1]), 0.5 * (P[a, 2] + P[b, 2]), 4.0 * rho2,
                    P, origin, inv_cell, dims, cell_start, cell_pts, near)
        if not _empty(P, cbuf, rho2, near, k, a, b, o):
            continue
        EC[e, 0] = cbuf[0]
        EC[e, 1] = cbuf[1]
        EC[e, 2] = cbuf[2]
        ES[e] = ACTIVE
        Q[cnt[3]] = e
        cnt[3] += 1
        back += 1
    return back


@njit(cache=True)
def _unit_normal_ok(P, N, i0, i1, i2, min_dot):
    """Whether the oriented triangle is not degenerate and its unit normal has a dot product above
    ``min_dot`` with each vertex normal."""
    ax = P[i1, 0] - P[i0, 0]
    ay = P[i1, 1] - P[i0, 1]
    az = P[i1, 2] - P[i0, 2]
    bx = P[i2, 0] - P[i0, 0]
    by = P[i2, 1] - P[i0, 1]
    bz = P[i2, 2] - P[i0, 2]
    nx = ay * bz - az * by
    ny = az * bx - ax * bz
    nz = ax * by - ay * bx
    ln = np.sqrt(nx * nx + ny * ny + nz * nz)
    if not ln > 1e-14 * (ax * ax + ay * ay + az * az + bx * bx + by * by + bz * bz):
        return False
    for v in (i0, i1, i2):
        if (nx * N[v, 0] + ny * N[v, 1] + nz * N[v, 2]) < min_dot * ln:
            return False
    return True


@njit(cache=True)
def close_holes(P, N, F, EA, EB, EO, ES, ekeys, evals, ebits, cnt, max_len, max_perimeter, min_dot):
    """Close the simple boundary loops (no pinched vertex) of at most ``max_len`` edges and perimeter
    ``max_perimeter`` by ear clipping: the ear with the shortest new diagonal whose triangle agrees with
    the vertex normals (unit normal dot > ``min_dot``) and whose diagonal is not an edge already. A loop
    that runs out of such ears stays open where it is. Returns the number of triangles added."""
    n = P.shape[0]
    ne = cnt[1]
    nout = np.zeros(n, np.int32)
    outedge = np.full(n, -1, np.int32)
    for e in range(ne):
        if ES[e] == BOUNDARY:
            nout[EA[e]] += 1
            outedge[EA[e]] = e
    seen = np.zeros(ne, np.uint8)
    loop = np.empty(max_len + 1, np.int32)
    ledge = np.empty(max_len + 1, np.int32)
    added = 0
    for e0 in range(ne):
        if ES[e0] != BOUNDARY or seen[e0]:
            continue
        m = 0
        e = e0
        ok = True
        per = 0.0
        while True:
            seen[e] = 1
            a = EA[e]
            b = EB[e]
            if nout[a] != 1 or m >= max_len:
                ok = False
            if m < max_len:
                loop[m] = a
                ledge[m] = e
            m += 1
            dx = P[b, 0] - P[a, 0]
            dy = P[b, 1] - P[a, 1]
            dz = P[b, 2] - P[a, 2]
            per += np.sqrt(dx * dx + dy * dy + dz * dz)
            if b == EA[e0]:
                break
            e = outedge[b]
            if e < 0 or seen[e] or nout[b] != 1:
                ok = False
                break
        if not ok or m < 3 or per > max_perimeter:
            continue
        if m == 3 and (EO[ledge[0]] == loop[2] or EO[ledge[1]] == loop[0] or EO[ledge[2]] == loop[1]):
            continue                            # the loop is one triangle's own boundary
        # ear clipping; loop[i] -> loop[i + 1] are the remaining boundary edges (ledge their numbers)
        while m >= 3:
            best = -1
            bl = np.inf
            for i in range(m):
                p0 = loop[(i + m - 1) % m]
                p1 = loop[i]
                p2 = loop[(i + 1) % m]
                if m > 3 and _find_edge(p0, p2, n, ekeys, evals, ebits) >= 0:
                    continue
                if not _unit_normal_ok(P, N, p2, p1, p0, min_dot):
                    continue
                dx = P[p2, 0] - P[p0, 0]
                dy = P[p2, 1] - P[p0, 1]
                dz = P[p2, 2] - P[p0, 2]
                d2 = dx * dx + dy * dy + dz * dz
                if d2 < bl:
                    bl = d2
                    best = i
                if m == 3:
                    break
            if best < 0:
                break
            i = best
            ip = (i + m - 1) % m
            inx = (i + 1) % m
            p0 = loop[ip]
            p1 = loop[i]
            p2 = loop[inx]
            f = cnt[0]
            F[f, 0] = p2
            F[f, 1] = p1
            F[f, 2] = p0
            cnt[0] = f + 1
            added += 1
            ES[ledge[ip]] = INTERIOR
            ES[ledge[i]] = INTERIOR
            if m == 3:
                ES[ledge[inx]] = INTERIOR
                break
            # the diagonal p0 -> p2 replaces the two clipped edges
            d = cnt[1]
            EA[d] = p0
            EB[d] = p2
            EO[d] = p1
            ES[d] = BOUNDARY
            cnt[1] = d + 1
            hash_insert(ekeys, evals, ebits, min(np.int64(p0), np.int64(p2)) * n + max(np.int64(p0), np.int64(p2)), d)
            ledge[ip] = d
            for j in range(i, m - 1):
                loop[j] = loop[j + 1]
                ledge[j] = ledge[j + 1]
            m -= 1
    return added

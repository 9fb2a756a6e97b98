"""Numba kernels of screened Poisson reconstruction on a sparse brick grid (see ``poisson.py``).

A level ``l`` of the hierarchy has ``n = 2**l`` cells per side and nodes ``0..n``. Its nodes are stored by
*bricks* of 4x4x4 nodes: node (i, j, k) lives in brick ``T[i >> 2, j >> 2, k >> 2]`` (-1: not stored) at
slot ``(i & 3) + 4 (j & 3) + 16 (k & 3)``, so the flat index is ``brick * 64 + slot``. ``nbr[b, o]`` is the
brick at offset ``o = (dx + 1) + 3 (dy + 1) + 9 (dz + 1)`` of brick ``b`` (-1: none). Coordinates are in
units of the *finest* level's cell; a level-``l`` coordinate is that divided by ``2**(depth - l)``.

The basis is the trilinear hat function of each node (the degree-1 B-spline finite elements of
Kazhdan & Hoppe 2013); the 27-point stencils are tensor products of the 1-D mass ``h [1/6, 2/3, 1/6]``,
stiffness ``[-1, 2, -1] / h`` and gradient-mass ``[1/2, 0, -1/2]`` matrices (halved at the domain's ends:
Neumann boundary).
"""
from __future__ import annotations

import numpy as np
from numba import njit

BRICK = 4
SLOTS = 64


def stencil_table() -> np.ndarray:
    """(2, 2, 2, 27) float64 Laplacian stencil of a node (per axis: 0 interior, 1 on the domain's end),
    dimensionless (multiply by the level's cell size)."""
    m = np.array([[1 / 6, 2 / 3, 1 / 6], [1 / 6, 1 / 3, 1 / 6]])
    k = np.array([[-1.0, 2.0, -1.0], [-1.0, 1.0, -1.0]])
    w = np.zeros((2, 2, 2, 27))
    for cx in range(2):
        for cy in range(2):
            for cz in range(2):
                for dz in range(3):
                    for dy in range(3):
                        for dx in range(3):
                            w[cx, cy, cz, dx + 3 * dy + 9 * dz] = (
                                k[cx, dx] * m[cy, dy] * m[cz, dz] + m[cx, dx] * k[cy, dy] * m[cz, dz]
                                + m[cx, dx] * m[cy, dy] * k[cz, dz])
    return w


@njit(cache=True, inline="always")
def _node(T, i, j, k):
    b = T[i >> 2, j >> 2, k >> 2]
    if b < 0:
        return -1
    return b * 64 + (i & 3) + 4 * (j & 3) + 16 * (k & 3)


@njit(cache=True)
def apply_stencil(bricks, nbr, free, n, W, h, srow, sst, x, y):
    """y = (h W + S) x on the free nodes, 0 elsewhere: the Laplacian stencil plus, where ``srow[node] >= 0``,
    the node's 27-point screening stencil ``sst[srow[node]]``. Each brick and its neighbours' border nodes
    are gathered into a padded 6x6x6 block first (nodes that are not stored count as 0)."""
    nb = bricks.shape[0]
    loc = np.empty(216)
    pad_o = np.empty(6, np.int64)
    pad_l = np.empty(6, np.int64)
    for a in range(6):
        la = a - 1
        pad_o[a] = 0 if la < 0 else (2 if la > 3 else 1)
        pad_l[a] = la & 3
    w0 = np.empty(27)
    for o in range(27):
        w0[o] = h * W[0, 0, 0, o]
    rel = np.empty(27, np.int64)
    for dz in range(3):
        for dy in range(3):
            for dx in range(3):
                rel[dx + 3 * dy + 9 * dz] = (dx - 1) + 6 * (dy - 1) + 36 * (dz - 1)
    for bi in range(nb):
        anyfree = False
        for s in range(64):
            if free[bi * 64 + s]:
                anyfree = True
                break
        if not anyfree:
            for s in range(64):
                y[bi * 64 + s] = 0.0
            continue
        for c in range(6):
            oz = pad_o[c]
            lz = pad_l[c]
            for b in range(6):
                oy = pad_o[b]
                ly = pad_l[b]
                for a in range(6):
                    ob = nbr[bi, pad_o[a] + 3 * oy + 9 * oz]
                    loc[a + 6 * b + 36 * c] = x[ob * 64 + pad_l[a] + 4 * ly + 16 * lz] if ob >= 0 else 0.0
        bx = bricks[bi, 0] * 4
        by = bricks[bi, 1] * 4
        bz = bricks[bi, 2] * 4
        for s in range(64):
            node = bi * 64 + s
            if free[node] == 0:
                y[node] = 0.0
                continue
            li = s & 3
            lj = (s >> 2) & 3
            lk = s >> 4
            i = bx + li
            j = by + lj
            k = bz + lk
            centre = (li + 1) + 6 * (lj + 1) + 36 * (lk + 1)
            acc = 0.0
            if i == 0 or i == n or j == 0 or j == n or k == 0 or k == n:
                cx = 1 if (i == 0 or i == n) else 0
                cy = 1 if (j == 0 or j == n) else 0
                cz = 1 if (k == 0 or k == n) else 0
                for o in range(27):
                    acc += W[cx, cy, cz, o] * loc[centre + rel[o]]
                acc *= h
            else:
                for o in range(27):
                    acc += w0[o] * loc[centre + rel[o]]
            r = srow[node]
            if r >= 0:
                for o in range(27):
                    acc += sst[r, o] * loc[centre + rel[o]]
            y[node] = acc


@njit(cache=True)
def screen_stencil(ids, wts, sw, free, srow):
    """The screening term as a 27-point stencil per free node touched by a sample: fills ``srow`` (-1 for
    untouched nodes) and returns the (rows, 27) float32 stencils (row o = the offset of the other node)."""
    rows = 0
    for p in range(ids.shape[0]):
        for c in range(8):
            q = ids[p, c]
            if q >= 0 and free[q] and srow[q] < 0:
                srow[q] = rows
                rows += 1
    sst = np.zeros((rows, 27), np.float32)
    for p in range(ids.shape[0]):
        for c1 in range(8):
            q = ids[p, c1]
            if q < 0 or free[q] == 0:
                continue
            r = srow[q]
            w1 = sw[p] * wts[p, c1]
            for c2 in range(8):
                if ids[p, c2] < 0:
                    continue
                o = ((c2 & 1) - (c1 & 1) + 1) + 3 * (((c2 >> 1) & 1) - ((c1 >> 1) & 1) + 1) \
                    + 9 * ((c2 >> 2) - (c1 >> 2) + 1)
                sst[r, o] += w1 * wts[p, c2]
    return sst


@njit(cache=True)
def stencil_diagonal(bricks, free, n, W, h, d):
    """d = diagonal of h * W at the free nodes (1 elsewhere)."""
    nb = bricks.shape[0]
    for bi in range(nb):
        for s in range(64):
            node = bi * 64 + s
            if free[node] == 0:
                d[node] = 1.0
                continue
            i = bricks[bi, 0] * 4 + (s & 3)
            j = bricks[bi, 1] * 4 + ((s >> 2) & 3)
            k = bricks[bi, 2] * 4 + (s >> 4)
            cx = 1 if (i == 0 or i == n) else 0
            cy = 1 if (j == 0 or j == n) else 0
            cz = 1 if (k == 0 or k == n) else 0
            d[node] = h * W[cx, cy, cz, 13]


@njit(cache=True)
def sample_corners(pts, scale, T, n, ids, wts):
    """Trilinear corner nodes and weights of each sample at a level (coordinates ``pts / scale``).
    ids (N, 8) int64 (-1 where a corner is not stored), wts (N, 8) float32."""
    for p in range(pts.shape[0]):
        x = pts[p, 0] / scale
        y = pts[p, 1] / scale
        z = pts[p, 2] / scale
        i0 = min(max(int(np.floor(x)), 0), n - 1)
        j0 = min(max(int(np.floor(y)), 0), n - 1)
        k0 = min(max(int(np.floor(z)), 0), n - 1)
        fx = min(max(x - i0, 0.0), 1.0)
        fy = min(max(y - j0, 0.0), 1.0)
        fz = min(max(z - k0, 0.0), 1.0)
        c = 0
        for dz in range(2):
            wz = fz if dz else 1.0 - fz
            for dy in range(2):
                wy = fy if dy else 1.0 - fy
                for dx in range(2):
                    wx = fx if dx else 1.0 - fx
                    ids[p, c] = _node(T, i0 + dx, j0 + dy, k0 + dz)
                    wts[p, c] = wx * wy * wz
                    c += 1


@njit(cache=True)
def screen_add(ids, wts, sw, free, x, y):
    """y += sum over samples of sw * phi (phi . x), scattered only into free nodes."""
    for p in range(ids.shape[0]):
        v = 0.0
        for c in range(8):
            q = ids[p, c]
            if q >= 0:
                v += wts[p, c] * x[q]
        v *= sw[p]
        for c in range(8):
            q = ids[p, c]
            if q >= 0 and free[q]:
                y[q] += wts[p, c] * v


@njit(cache=True)
def screen_diagonal(ids, wts, sw, free, d):
    """d += the diagonal of the screening term."""
    for p in range(ids.shape[0]):
        for c in range(8):
            q = ids[p, c]
            if q >= 0 and free[q]:
                d[q] += sw[p] * wts[p, c] * wts[p, c]


@njit(cache=True)
def sample_values(ids, wts, x, out):
    """out = the field at the samples."""
    for p in range(ids.shape[0]):
        v = 0.0
        ws = 0.0
        for c in range(8):
            q = ids[p, c]
            if q >= 0:
                v += wts[p, c] * x[q]
                ws += wts[p, c]
        out[p] = v / ws if ws > 0 else 0.0


@njit(cache=True)
def splat_vectors(ids, wts, vec, V):
    """V[node] += phi_node(s) * vec[s] (the oriented normals as trilinear coefficients)."""
    for p in range(ids.shape[0]):
        for c in range(8):
            q = ids[p, c]
            if q >= 0:
                w = wts[p, c]
                V[q, 0] += w * vec[p, 0]
                V[q, 1] += w * vec[p, 1]
                V[q, 2] += w * vec[p, 2]


@njit(cache=True)
def divergence(bricks, nbr, n, V, b):
    """b_i = integral of grad(phi_i) . V over the finest level (cell size 1), at every stored node."""
    m = np.array([1 / 6, 2 / 3, 1 / 6])
    g = np.array([0.5, 0.0, -0.5])
    nb = bricks.shape[0]
    for bi in range(nb):
        for s in range(64):
            node = bi * 64 + s
            li = s & 3
            lj = (s >> 2) & 3
            lk = s >> 4
            i = bricks[bi, 0] * 4 + li
            j = bricks[bi, 1] * 4 + lj
            k = bricks[bi, 2] * 4 + lk
            if i > n or j > n or k > n:
                b[node] = 0.0
                continue
            acc = 0.0
            for dz in range(3):
                kk = k + dz - 1
                if kk < 0 or kk > n:
                    continue
                l2 = lk + dz - 1
                oz = 1
                if l2 < 0:
                    l2 += 4
                    oz = 0
                elif l2 > 3:
                    l2 -= 4
                    oz = 2
                for dy in range(3):
                    jj = j + dy - 1
                    if jj < 0 or jj > n:
                        continue
                    m2 = lj + dy - 1
                    oy = 1
                    if m2 < 0:
                        m2 += 4
                        oy = 0
                    elif m2 > 3:
                        m2 -= 4
                        oy = 2
                    for dx in range(3):
                        ii = i + dx - 1
                        if ii < 0 or ii > n:
                            continue
                        n2 = li + dx - 1
                        ox = 1
                        if n2 < 0:
                            n2 += 4
                            ox = 0
                        elif n2 > 3:
                            n2 -= 4
                            ox = 2
                        ob = nbr[bi, ox + 3 * oy + 9 * oz]
                        if ob < 0:
                            continue
                        q = ob * 64 + n2 + 4 * m2 + 16 * l2
                        acc += (g[dx] * m[dy] * m[dz] * V[q, 0] + m[dx] * g[dy] * m[dz] * V[q, 1]
                                + m[dx] * m[dy] * g[dz] * V[q, 2])
            b[node] = acc


@njit(cache=True)
def restrict(cbricks, cn, fT, fn, bf, bc):
    """bc = R bf: the coarse hat is the sum of the fine hats weighted (1/2, 1, 1/2) per axis."""
    nb = cbricks.shape[0]
    for bi in range(nb):
        for s in range(64):
            node = bi * 64 + s
            I = cbricks[bi, 0] * 4 + (s & 3)
            J = cbricks[bi, 1] * 4 + ((s >> 2) & 3)
            K = cbricks[bi, 2] * 4 + (s >> 4)
            if I > cn or J > cn or K > cn:
                bc[node] = 0.0
                continue
            acc = 0.0
            for dz in range(-1, 2):
                k = 2 * K + dz
                if k < 0 or k > fn:
                    continue
                wz = 1.0 if dz == 0 else 0.5
                for dy in range(-1, 2):
                    j = 2 * J + dy
                    if j < 0 or j > fn:
                        continue
                    wy = 1.0 if dy == 0 else 0.5
                    for dx in range(-1, 2):
                        i = 2 * I + dx
                        if i < 0 or i > fn:
                            continue
                        q = _node(fT, i, j, k)
                        if q >= 0:
                            acc += (1.0 if dx == 0 else 0.5) * wy * wz * bf[q]
            bc[node] = acc


@njit(cache=True)
def prolong(fbricks, fn, cT, xc, xf):
    """xf = P xc at every stored fine node (exact: the coarse trilinear function at the fine node)."""
    nb = fbricks.shape[0]
    for bi in range(nb):
        for s in range(64):
            node = bi * 64 + s
            i = fbricks[bi, 0] * 4 + (s & 3)
            j = fbricks[bi, 1] * 4 + ((s >> 2) & 3)
            k = fbricks[bi, 2] * 4 + (s >> 4)
            if i > fn or j > fn or k > fn:
                xf[node] = 0.0
                continue
            acc = 0.0
            ws = 0.0
            for cz in range(2):
                if cz == 1 and (k & 1) == 0:
                    break
                K = (k >> 1) + cz
                wz = 1.0 if (k & 1) == 0 else 0.5
                for cy in range(2):
                    if cy == 1 and (j & 1) == 0:
                        break
                    J = (j >> 1) + cy
                    wy = 1.0 if (j & 1) == 0 else 0.5
                    for cx in range(2):
                        if cx == 1 and (i & 1) == 0:
                            break
                        I = (i >> 1) + cx
                        wx = 1.0 if (i & 1) == 0 else 0.5
                        q = _node(cT, I, J, K)
                        if q >= 0:
                            w = wx * wy * wz
                            acc += w * xc[q]
                            ws += w
            xf[node] = acc / ws if ws > 0 else 0.0


@njit(cache=True)
def free_nodes(bricks, nbr, n, dense, free):
    """free[node] = 1 for the unknowns: every stored node inside the domain on a dense level; on a sparse
    level the stored nodes off the domain's faces whose 26 neighbours are all stored."""
    nb = bricks.shape[0]
    for bi in range(nb):
        full = True
        for o in range(27):
            if nbr[bi, o] < 0:
                full = False
                break
        for s in range(64):
            node = bi * 64 + s
            li = s & 3
            lj = (s >> 2) & 3
            lk = s >> 4
            i = bricks[bi, 0] * 4 + li
            j = bricks[bi, 1] * 4 + lj
            k = bricks[bi, 2] * 4 + lk
            if i > n or j > n or k > n:
                free[node] = 0
                continue
            if dense:
                free[node] = 1
                continue
            if i == 0 or j == 0 or k == 0 or i == n or j == n or k == n:
                free[node] = 0
                continue
            if full or (0 < li < 3 and 0 < lj < 3 and 0 < lk < 3):
                free[node] = 1
                continue
            ok = 1
            for dz in range(-1, 2):
                oz = 1 if 0 <= lk + dz <= 3 else (0 if lk + dz < 0 else 2)
                for dy in range(-1, 2):
                    oy = 1 if 0 <= lj + dy <= 3 else (0 if lj + dy < 0 else 2)
                    for dx in range(-1, 2):
                        ox = 1 if 0 <= li + dx <= 3 else (0 if li + dx < 0 else 2)
                        if nbr[bi, ox + 3 * oy + 9 * oz] < 0:
                            ok = 0
            free[node] = ok


@njit(cache=True)
def dot(a, b):
    """float64 sum of a * b."""
    n = a.shape[0]
    chunks = 64
    part = np.zeros(chunks)
    step = (n + chunks - 1) // chunks
    for c in range(chunks):
        s = 0.0
        for i in range(c * step, min(n, (c + 1) * step)):
            s += np.float64(a[i]) * b[i]
        part[c] = s
    return part.sum()


@njit(cache=True)
def axpy(a, x, y):
    """y += a x."""
    for i in range(x.shape[0]):
        y[i] += a * x[i]


@njit(cache=True)
def cg_step(alpha, p, ap, x, r, dinv, z):
    """x += alpha p; r -= alpha ap; z = dinv r; returns r . z."""
    n = x.shape[0]
    chunks = 64
    part = np.zeros(chunks)
    step = (n + chunks - 1) // chunks
    for c in range(chunks):
        s = 0.0
        for i in range(c * step, min(n, (c + 1) * step)):
            x[i] += alpha * p[i]
            r[i] -= alpha * ap[i]
            z[i] = dinv[i] * r[i]
            s += np.float64(r[i]) * z[i]
        part[c] = s
    return part.sum()


@njit(cache=True)
def cg_direction(beta, z, p):
    """p = z + beta p."""
    for i in range(p.shape[0]):
        p[i] = z[i] + beta * p[i]


@njit(cache=True)
def overlay(slab, off, f, bricks, T, n, x):
    """Overwrite the slab's finest nodes inside every cell of a level whose 8 corners are stored with that
    level's trilinear field (a dense level first fills the whole slab, then the sparse ones, coarse to fine)."""
    nx, ny, nz = slab.shape
    cv = np.empty(8)
    for bi in range(bricks.shape[0]):
        for s in range(64):
            i = bricks[bi, 0] * 4 + (s & 3)
            j = bricks[bi, 1] * 4 + ((s >> 2) & 3)
            k = bricks[bi, 2] * 4 + (s >> 4)
            if i >= n or j >= n or k >= n:
                continue
            a0 = i * f - off[0]
            b0 = j * f - off[1]
            c0 = k * f - off[2]
            if a0 > nx - 1 or b0 > ny - 1 or c0 > nz - 1 or a0 + f < 0 or b0 + f < 0 or c0 + f < 0:
                continue
            ok = True
            c = 0
            for dz in range(2):
                for dy in range(2):
                    for dx in range(2):
                        q = _node(T, i + dx, j + dy, k + dz)
                        if q < 0:
                            ok = False
                        else:
                            cv[c] = x[q]
                        c += 1
            if not ok:
                continue
            for cc in range(max(c0, 0), min(c0 + f, nz - 1) + 1):
                tz = (cc - c0) / f
                for bb in range(max(b0, 0), min(b0 + f, ny - 1) + 1):
                    ty = (bb - b0) / f
                    for aa in range(max(a0, 0), min(a0 + f, nx - 1) + 1):
                        tx = (aa - a0) / f
                        lo = (1 - ty) * ((1 - tx) * cv[0] + tx * cv[1]) + ty * ((1 - tx) * cv[2] + tx * cv[3])
                        up = (1 - ty) * ((1 - tx) * cv[4] + tx * cv[5]) + ty * ((1 - tx) * cv[6] + tx * cv[7])
                        slab[aa, bb, cc] = (1 - tz) * lo + tz * up


@njit(cache=True)
def splat_counts(ids, wts, out):
    """out[node] += phi_node(s) over the samples (the kernel sample count of each node)."""
    for p in range(ids.shape[0]):
        for c in range(8):
            q = ids[p, c]
            if q >= 0:
                out[q] += wts[p, c]


@njit(cache=True)
def interp_sum(ids, wts, x, out):
    """out = sum of phi x over the stored corners (a corner that is not stored counts as 0)."""
    for p in range(ids.shape[0]):
        v = 0.0
        for c in range(8):
            q = ids[p, c]
            if q >= 0:
                v += wts[p, c] * x[q]
        out[p] = v


@njit(cache=True)
def mark_tiles(bricks, T, n, x, iso, eps, f, S, cand):
    """cand[tile] = 1 for the tiles (S finest cells wide) holding a cell of this level whose 8 corners are
    stored and whose corner values reach both sides of iso (within eps)."""
    for bi in range(bricks.shape[0]):
        for s in range(64):
            i = bricks[bi, 0] * 4 + (s & 3)
            j = bricks[bi, 1] * 4 + ((s >> 2) & 3)
            k = bricks[bi, 2] * 4 + (s >> 4)
            if i >= n or j >= n or k >= n:
                continue
            lo = np.inf
            hi = -np.inf
            ok = True
            for dz in range(2):
                for dy in range(2):
                    for dx in range(2):
                        q = _node(T, i + dx, j + dy, k + dz)
                        if q < 0:
                            ok = False
                        else:
                            lo = min(lo, x[q])
                            hi = max(hi, x[q])
            if ok and lo <= iso + eps and hi > iso - eps:
                cand[(i * f) // S, (j * f) // S, (k * f) // S] = 1


@njit(cache=True)
def fill_tiles(batch, tiles, S, f, T, n, x):
    """Write into each tile of a batch (tile t occupies x-range [(S + 2) t, (S + 2) t + S] of ``batch``, its
    finest nodes ``tiles[t] * S + (0..S)``) the trilinear field of every cell of one level whose 8 corners
    are stored and that touches the tile; called for the levels from coarse to fine. Cells on both sides of a
    tile's border are used, so a node shared by two tiles gets the same value in both."""
    cv = np.empty(8)
    for t in range(tiles.shape[0]):
        ox = tiles[t, 0] * S
        oy = tiles[t, 1] * S
        oz = tiles[t, 2] * S
        xoff = t * (S + 2)
        i_lo = max(ox // f - 1, 0)
        j_lo = max(oy // f - 1, 0)
        k_lo = max(oz // f - 1, 0)
        i_hi = min((ox + S) // f, n - 1)
        j_hi = min((oy + S) // f, n - 1)
        k_hi = min((oz + S) // f, n - 1)
        for k in range(k_lo, k_hi + 1):
            c0 = k * f - oz
            for j in range(j_lo, j_hi + 1):
                b0 = j * f - oy
                for i in range(i_lo, i_hi + 1):
                    if T[i >> 2, j >> 2, k >> 2] < 0:
                        continue
                    a0 = i * f - ox
                    ok = True
                    c = 0
                    for dz in range(2):
                        for dy in range(2):
                            for dx in range(2):
                                q = _node(T, i + dx, j + dy, k + dz)
                                if q < 0:
                                    ok = False
                                else:
                                    cv[c] = x[q]
                                c += 1
                    if not ok:
                        continue
                    for cc in range(max(c0, 0), min(c0 + f, S) + 1):
                        tz = (cc - c0) / f
                        for bb in range(max(b0, 0), min(b0 + f, S) + 1):
                            ty = (bb - b0) / f
                            for aa in range(max(a0, 0), min(a0 + f, S) + 1):
                                tx = (aa - a0) / f
                                lo = (1 - ty) * ((1 - tx) * cv[0] + tx * cv[1]) + ty * ((1 - tx) * cv[2] + tx * cv[3])
                                up = (1 - ty) * ((1 - tx) * cv[4] + tx * cv[5]) + ty * ((1 - tx) * cv[6] + tx * cv[7])
                                batch[xoff + aa, bb, cc] = (1 - tz) * lo + tz * up

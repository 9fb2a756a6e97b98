"""numba kernels of the RBF implicit surface: thinning of the samples to a minimum separation, the rows of
the sparse Wendland matrix from a uniform bucket grid, and the Shepard-normalised evaluation on a grid."""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _bucket_run(keys, starts, key_lo, key_hi):
    """The run of sorted points in the buckets with keys in [key_lo, key_hi] (one row of up to three
    neighbouring buckets: their keys are consecutive, and so are their points)."""
    lo = 0
    hi = keys.shape[0]
    while lo < hi:
        mid = (lo + hi) >> 1
        if keys[mid] < key_lo:
            lo = mid + 1
        else:
            hi = mid
    e = lo
    while e < keys.shape[0] and keys[e] <= key_hi:
        e += 1
    return starts[lo], starts[e]


@njit(cache=True)
def thin(x, normals, cell_ijk, dims, keys, starts, sep, close, order, label):
    """Greedy maximal independent set, visited in ``order``, of the graph joining points (sorted by bucket,
    buckets of edge >= ``sep``) closer than ``sep`` whose normals agree (or closer than ``close``): an
    unclaimed point becomes a centre and claims its unclaimed neighbours. ``label[j]`` = the centre that
    claimed j (itself for a centre)."""
    label[:] = -1
    s2 = sep * sep
    c2 = close * close
    nx, ny, nz = dims[0], dims[1], dims[2]
    for o in range(order.shape[0]):
        r = order[o]
        if label[r] >= 0:
            continue
        label[r] = r
        gi, gj, gk = cell_ijk[r, 0], cell_ijk[r, 1], cell_ijk[r, 2]
        for dk in range(-1, 2):
            k = gk + dk
            if k < 0 or k >= nz:
                continue
            for dj in range(-1, 2):
                j = gj + dj
                if j < 0 or j >= ny:
                    continue
                row = (k * ny + j) * nx
                a, b = _bucket_run(keys, starts, row + max(gi - 1, 0), row + min(gi + 1, nx - 1))
                for q in range(a, b):
                    if label[q] >= 0:
                        continue
                    d0 = x[q, 0] - x[r, 0]
                    d1 = x[q, 1] - x[r, 1]
                    d2 = x[q, 2] - x[r, 2]
                    dd = d0 * d0 + d1 * d1 + d2 * d2
                    if dd < s2:
                        dot = (normals[q, 0] * normals[r, 0] + normals[q, 1] * normals[r, 1]
                               + normals[q, 2] * normals[r, 2])
                        if dot > 0.0 or dd <= c2:
                            label[q] = r


@njit(cache=True)
def wendland_rows(x, cell_ijk, dims, keys, starts, support, r0, r1, count_only, indptr, indices, data, counts):
    """Rows r0..r1 of the Wendland matrix of the points ``x`` (sorted by bucket): with ``count_only`` the
    number of points within ``support`` of each (itself included) into ``counts[r]``, else the entries
    ``phi(|x_r - x_j| / support)`` written from ``indptr[r]``. Buckets have edge >= ``support``."""
    inv = 1.0 / support
    s2 = support * support
    nx, ny, nz = dims[0], dims[1], dims[2]
    for r in range(r0, r1):
        xr0, xr1, xr2 = x[r, 0], x[r, 1], x[r, 2]
        gi, gj, gk = cell_ijk[r, 0], cell_ijk[r, 1], cell_ijk[r, 2]
        c = 0
        pos = 0 if count_only else indptr[r]
        for dk in range(-1, 2):
            k = gk + dk
            if k < 0 or k >= nz:
                continue
            for dj in range(-1, 2):
                j = gj + dj
                if j < 0 or j >= ny:
                    continue
                row = (k * ny + j) * nx
                a, b = _bucket_run(keys, starts, row + max(gi - 1, 0), row + min(gi + 1, nx - 1))
                for q in range(a, b):
                    d0 = x[q, 0] - xr0
                    d1 = x[q, 1] - xr1
                    d2 = x[q, 2] - xr2
                    dd = d0 * d0 + d1 * d1 + d2 * d2
                    if dd < s2:
                        if count_only:
                            c += 1
                        else:
                            t = np.sqrt(dd) * inv
                            u = 1.0 - t
                            u2 = u * u
                            indices[pos] = q
                            data[pos] = u2 * u2 * (4.0 * t + 1.0)
                            pos += 1
        if count_only:
            counts[r] = c


@njit(cache=True)
def splat(x, coef, support, origin, cell, num, den):
    """num += sum_i coef_i phi_i, den += sum_i phi_i at the grid points (``num[i, j, k]`` at
    ``origin + cell * (i, j, k)``) within ``support`` of each point ``x_i``."""
    nx, ny, nz = num.shape
    inv = 1.0 / support
    s2 = support * support
    for p in range(x.shape[0]):
        x0, x1, x2 = x[p, 0], x[p, 1], x[p, 2]
        j0 = max(int(np.ceil((x1 - support - origin[1]) / cell)), 0)
        j1 = min(int(np.floor((x1 + support - origin[1]) / cell)), ny - 1)
        k0 = max(int(np.ceil((x2 - support - origin[2]) / cell)), 0)
        k1 = min(int(np.floor((x2 + support - origin[2]) / cell)), nz - 1)
        c = coef[p]
        for k in range(k0, k1 + 1):
            dz = origin[2] + k * cell - x2
            for j in range(j0, j1 + 1):
                dy = origin[1] + j * cell - x1
                dyz = dy * dy + dz * dz
                if dyz >= s2:
                    continue
                half = np.sqrt(s2 - dyz)          # the row of grid points inside the ball
                i0 = max(int(np.ceil((x0 - half - origin[0]) / cell)), 0)
                i1 = min(int(np.floor((x0 + half - origin[0]) / cell)), nx - 1)
                for i in range(i0, i1 + 1):
                    dx = origin[0] + i * cell - x0
                    dd = dx * dx + dyz
                    if dd < s2:
                        t = np.sqrt(dd) * inv
                        u = 1.0 - t
                        u2 = u * u
                        w = u2 * u2 * (4.0 * t + 1.0)
                        num[i, j, k] += c * w
                        den[i, j, k] += w


@njit(cache=True)
def plane_shift(c, nrm, c_ijk, x, dims, keys, starts, radius, out):
    """out[i] = the Wendland-weighted mean of (x_j - c_i) . n_i over the points x (sorted by bucket, buckets
    of edge >= ``radius``) within ``radius`` of c_i: how far along its normal the weighted tangent plane
    of the points lies (0 when there are none)."""
    inv = 1.0 / radius
    r2 = radius * radius
    nx, ny, nz = dims[0], dims[1], dims[2]
    for r in range(c.shape[0]):
        c0, c1, c2 = c[r, 0], c[r, 1], c[r, 2]
        n0, n1, n2 = nrm[r, 0], nrm[r, 1], nrm[r, 2]
        gi, gj, gk = c_ijk[r, 0], c_ijk[r, 1], c_ijk[r, 2]
        num = 0.0
        den = 0.0
        for dk in range(-1, 2):
            k = gk + dk
            if k < 0 or k >= nz:
                continue
            for dj in range(-1, 2):
                j = gj + dj
                if j < 0 or j >= ny:
                    continue
                row = (k * ny + j) * nx
                a, b = _bucket_run(keys, starts, row + max(gi - 1, 0), row + min(gi + 1, nx - 1))
                for q in range(a, b):
                    d0 = x[q, 0] - c0
                    d1 = x[q, 1] - c1
                    d2 = x[q, 2] - c2
                    dd = d0 * d0 + d1 * d1 + d2 * d2
                    if dd < r2:
                        t = np.sqrt(dd) * inv
                        u = 1.0 - t
                        u2 = u * u
                        w = u2 * u2 * (4.0 * t + 1.0)
                        num += w * (d0 * n0 + d1 * n1 + d2 * n2)
                        den += w
        out[r] = num / den if den > 0.0 else 0.0

"""numba kernel of Hoppe's signed distance: the grid points near the data, marked in a flat (x fastest) mask
— those within a slab around some sample's tangent plane."""
from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def mark_slabs(p, n, ox, oy, oz, cell, hmax, tmax, nx, ny, nz, mask):
    """Set ``mask`` (flat, x fastest; grid point (i, j, k) at ``origin + (i, j, k) * cell``) at every grid
    point ``g`` with ``|(g − p_m)·n_m| <= hmax`` and a tangential offset ``<= tmax`` from some sample
    ``p_m`` with unit normal ``n_m``."""
    r = int(math.ceil(max(hmax, tmax) / cell)) + 1
    h2 = hmax * hmax
    t2 = tmax * tmax
    for m in range(p.shape[0]):
        px, py, pz = p[m, 0], p[m, 1], p[m, 2]
        ax, ay, az = n[m, 0], n[m, 1], n[m, 2]
        bi = int(round((px - ox) / cell))
        bj = int(round((py - oy) / cell))
        bk = int(round((pz - oz) / cell))
        for k in range(max(bk - r, 0), min(bk + r, nz - 1) + 1):
            dz = oz + k * cell - pz
            for j in range(max(bj - r, 0), min(bj + r, ny - 1) + 1):
                dy = oy + j * cell - py
                row = nx * (j + ny * k)
                for i in range(max(bi - r, 0), min(bi + r, nx - 1) + 1):
                    dx = ox + i * cell - px
                    h = dx * ax + dy * ay + dz * az
                    if h * h <= h2 and dx * dx + dy * dy + dz * dz - h * h <= t2:
                        mask[row + i] = 1

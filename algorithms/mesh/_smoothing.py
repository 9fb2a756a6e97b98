"""numba kernel of mesh smoothing (:mod:`splatview.algorithms.mesh.smoothing`): explicit diffusion passes
``y_i = x_i + s_i (sum_j w_ij x_j - x_i)`` over a compressed-row weight matrix whose rows sum to 1 (or are
empty: a vertex that does not move)."""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def diffuse(indptr, indices, weights, steps, x, y, n_passes, first):
    """Run ``n_passes`` passes alternating between the buffers ``x`` and ``y`` (N, 3) float64; pass p uses
    the per-vertex steps ``steps[(first + p) % len(steps)]`` (rows of an (S, N) array). Empty ``weights``
    mean uniform weights (the mean of the row's neighbours; a load and a multiply fewer per entry). Returns 0
    when the result is in ``x``, 1 when it is in ``y``."""
    n = x.shape[0]
    n_steps = steps.shape[0]
    uniform = weights.shape[0] == 0
    src = x
    dst = y
    for p in range(n_passes):
        s = steps[(first + p) % n_steps]
        for i in range(n):
            a = indptr[i]
            b = indptr[i + 1]
            xi0 = src[i, 0]
            xi1 = src[i, 1]
            xi2 = src[i, 2]
            si = s[i]
            if a == b or si == 0.0:
                dst[i, 0] = xi0
                dst[i, 1] = xi1
                dst[i, 2] = xi2
                continue
            m0 = 0.0
            m1 = 0.0
            m2 = 0.0
            if uniform:
                for q in range(a, b):
                    j = indices[q]
                    m0 += src[j, 0]
                    m1 += src[j, 1]
                    m2 += src[j, 2]
                inv = 1.0 / (b - a)
                m0 *= inv
                m1 *= inv
                m2 *= inv
            else:
                for q in range(a, b):
                    j = indices[q]
                    w = weights[q]
                    m0 += w * src[j, 0]
                    m1 += w * src[j, 1]
                    m2 += w * src[j, 2]
            dst[i, 0] = xi0 + si * (m0 - xi0)
            dst[i, 1] = xi1 + si * (m1 - xi1)
            dst[i, 2] = xi2 + si * (m2 - xi2)
        tmp = src
        src = dst
        dst = tmp
    return n_passes % 2


def warm_up() -> None:
    """Compile the kernel on a tiny input."""
    x = np.zeros((2, 3))
    diffuse(np.array([0, 1, 2], np.int64), np.array([1, 0], np.int64), np.ones(2), np.ones((1, 2)), x,
            np.zeros_like(x), 1, 0)

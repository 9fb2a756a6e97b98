"""numba kernels of mesh smoothing (:mod:`splatview.algorithms.mesh.smoothing`): explicit diffusion passes
``y_i = x_i + s_i (sum_j w_ij x_j - x_i)`` over a compressed-row weight matrix whose rows sum to 1 (or are
empty: a vertex that does not move); and the per-vertex sums of the discrete curvatures
(:mod:`splatview.algorithms.mesh.curvature`), which the curvature-weighted smoothing uses."""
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


@njit(cache=True)
def curvature_sums(v, f):
    """One pass over the faces for the discrete curvatures (:mod:`splatview.algorithms.mesh.curvature`):
    per vertex the cotangent Laplacian ``sum (cot a + cot b)(x_i - x_j)`` (N, 3), the area-weighted normal
    (N, 3), the mixed Voronoi area (N,) and the sum of the corner angles (N,). Degenerate faces are skipped."""
    n = v.shape[0]
    lap = np.zeros((n, 3))
    nrm = np.zeros((n, 3))
    area = np.zeros(n)
    angles = np.zeros(n)
    e = np.empty((3, 3))
    cot = np.empty(3)
    dot = np.empty(3)
    sq = np.empty(3)
    for t in range(f.shape[0]):
        i0 = f[t, 0]
        i1 = f[t, 1]
        i2 = f[t, 2]
        for d in range(3):
            e[0, d] = v[i2, d] - v[i1, d]       # opposite corner 0
            e[1, d] = v[i0, d] - v[i2, d]       # opposite corner 1
            e[2, d] = v[i1, d] - v[i0, d]       # opposite corner 2
        # cross = (p1 - p0) x (p2 - p0) = e2 x (-e1)
        c0 = -(e[2, 1] * e[1, 2] - e[2, 2] * e[1, 1])
        c1 = -(e[2, 2] * e[1, 0] - e[2, 0] * e[1, 2])
        c2 = -(e[2, 0] * e[1, 1] - e[2, 1] * e[1, 0])
        twice = np.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        if twice == 0.0:
            continue
        dot[0] = -(e[2, 0] * e[1, 0] + e[2, 1] * e[1, 1] + e[2, 2] * e[1, 2])
        dot[1] = -(e[2, 0] * e[0, 0] + e[2, 1] * e[0, 1] + e[2, 2] * e[0, 2])
        dot[2] = -(e[1, 0] * e[0, 0] + e[1, 1] * e[0, 1] + e[1, 2] * e[0, 2])
        obtuse = -1
        for c in range(3):
            cot[c] = dot[c] / twice
            sq[c] = e[c, 0] * e[c, 0] + e[c, 1] * e[c, 1] + e[c, 2] * e[c, 2]
            if dot[c] < 0.0:
                obtuse = c
        tri = 0.5 * twice
        for c in range(3):
            i = f[t, c]
            a = (c + 1) % 3
            b = (c + 2) % 3
            if obtuse < 0:
                area[i] += (sq[a] * cot[a] + sq[b] * cot[b]) / 8.0
            elif obtuse == c:
                area[i] += 0.5 * tri
            else:
                area[i] += 0.25 * tri
            angles[i] += np.arctan2(twice, dot[c])
            # corner c: cot_b (x_i - x_{c+1}) + cot_a (x_i - x_{c+2}) = cot_a e_a - cot_b e_b
            for d in range(3):
                lap[i, d] += cot[a] * e[a, d] - cot[b] * e[b, d]
            nrm[i, 0] += c0
            nrm[i, 1] += c1
            nrm[i, 2] += c2
    return lap, nrm, area, angles

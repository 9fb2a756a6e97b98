"""numba kernels of the PCA normals: the covariance of each neighbourhood and its smallest eigenvector by
a closed-form 3×3 symmetric eigensolver, and the sign propagation along a spanning tree.

The eigensolver is the non-iterative one of D. Eberly ("A Robust Eigensolver for 3×3 Symmetric
Matrices", Geometric Tools, 2014): the eigenvalues from the trigonometric solution of the characteristic
cubic of the scaled, shifted matrix; the eigenvector of the best separated eigenvalue from the largest cross
product of two rows of A − λI; the middle one within the orthogonal complement of the first; the last as
their cross product. It is accurate where the smallest eigenvalue is close to the middle one (the normal is
then ill-defined anyway, never NaN) and about 10× faster than ``numpy.linalg.eigh`` on (N, 3, 3) stacks.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

_TWO_THIRDS_PI = 2.0943951023931957


@njit(cache=True)
def _eigvec_for(a00, a01, a02, a11, a12, a22, lam):
    """Unit eigenvector of the (scaled) matrix for the eigenvalue ``lam`` of multiplicity 1: the largest
    cross product of two rows of A − lam I."""
    r0x, r0y, r0z = a00 - lam, a01, a02
    r1x, r1y, r1z = a01, a11 - lam, a12
    r2x, r2y, r2z = a02, a12, a22 - lam
    c0x, c0y, c0z = r0y * r1z - r0z * r1y, r0z * r1x - r0x * r1z, r0x * r1y - r0y * r1x
    c1x, c1y, c1z = r0y * r2z - r0z * r2y, r0z * r2x - r0x * r2z, r0x * r2y - r0y * r2x
    c2x, c2y, c2z = r1y * r2z - r1z * r2y, r1z * r2x - r1x * r2z, r1x * r2y - r1y * r2x
    d0 = c0x * c0x + c0y * c0y + c0z * c0z
    d1 = c1x * c1x + c1y * c1y + c1z * c1z
    d2 = c2x * c2x + c2y * c2y + c2z * c2z
    if d0 >= d1 and d0 >= d2:
        s = 1.0 / math.sqrt(d0) if d0 > 0.0 else 0.0
        return c0x * s, c0y * s, c0z * s
    if d1 >= d2:
        s = 1.0 / math.sqrt(d1)
        return c1x * s, c1y * s, c1z * s
    s = 1.0 / math.sqrt(d2)
    return c2x * s, c2y * s, c2z * s


@njit(cache=True)
def _eigvec_middle(a00, a01, a02, a11, a12, a22, wx, wy, wz, lam):
    """Unit eigenvector for ``lam`` orthogonal to the unit eigenvector ``w``: solved in the plane
    orthogonal to ``w`` (a 2×2 problem), robust when ``lam`` is a double eigenvalue."""
    if abs(wx) > abs(wy):
        s = 1.0 / math.sqrt(wx * wx + wz * wz)
        ux, uy, uz = -wz * s, 0.0, wx * s
    else:
        s = 1.0 / math.sqrt(wy * wy + wz * wz)
        ux, uy, uz = 0.0, wz * s, -wy * s
    vx, vy, vz = wy * uz - wz * uy, wz * ux - wx * uz, wx * uy - wy * ux
    # A u and A v
    aux = a00 * ux + a01 * uy + a02 * uz
    auy = a01 * ux + a11 * uy + a12 * uz
    auz = a02 * ux + a12 * uy + a22 * uz
    avx = a00 * vx + a01 * vy + a02 * vz
    avy = a01 * vx + a11 * vy + a12 * vz
    avz = a02 * vx + a12 * vy + a22 * vz
    m00 = ux * aux + uy * auy + uz * auz - lam
    m01 = ux * avx + uy * avy + uz * avz
    m11 = vx * avx + vy * avy + vz * avz - lam
    b00, b01, b11 = abs(m00), abs(m01), abs(m11)
    if b00 >= b11:
        if max(b00, b01) > 0.0:
            if b00 >= b01:
                m01 /= m00
                m00 = 1.0 / math.sqrt(1.0 + m01 * m01)
                m01 *= m00
            else:
                m00 /= m01
                m01 = 1.0 / math.sqrt(1.0 + m00 * m00)
                m00 *= m01
            return m01 * ux - m00 * vx, m01 * uy - m00 * vy, m01 * uz - m00 * vz
        return ux, uy, uz
    if max(b11, b01) > 0.0:
        if b11 >= b01:
            m01 /= m11
            m11 = 1.0 / math.sqrt(1.0 + m01 * m01)
            m01 *= m11
        else:
            m11 /= m01
            m01 = 1.0 / math.sqrt(1.0 + m11 * m11)
            m11 *= m01
        return m11 * ux - m01 * vx, m11 * uy - m01 * vy, m11 * uz - m01 * vz
    return ux, uy, uz


@njit(cache=True)
def smallest_eigen(a00, a01, a02, a11, a12, a22):
    """(nx, ny, nz, lam0, lam1, lam2) of a symmetric 3×3 matrix: the unit eigenvector of the smallest
    eigenvalue and the eigenvalues in ascending order. The zero matrix gives (0, 0, 1) and zeros."""
    big = max(abs(a00), abs(a01), abs(a02), abs(a11), abs(a12), abs(a22))
    if big == 0.0:
        return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0
    a00 /= big
    a01 /= big
    a02 /= big
    a11 /= big
    a12 /= big
    a22 /= big
    off = a01 * a01 + a02 * a02 + a12 * a12
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p2 = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * off
    if off == 0.0 or p2 <= 1e-300:
        # diagonal (or a multiple of the identity): the axis of the smallest diagonal entry
        if a00 <= a11 and a00 <= a22:
            lam0, nx, ny, nz = a00, 1.0, 0.0, 0.0
            lam1, lam2 = min(a11, a22), max(a11, a22)
        elif a11 <= a22:
            lam0, nx, ny, nz = a11, 0.0, 1.0, 0.0
            lam1, lam2 = min(a00, a22), max(a00, a22)
        else:
            lam0, nx, ny, nz = a22, 0.0, 0.0, 1.0
            lam1, lam2 = min(a00, a11), max(a00, a11)
        return nx, ny, nz, lam0 * big, lam1 * big, lam2 * big
    p = math.sqrt(p2 / 6.0)
    c00 = b11 * b22 - a12 * a12
    c01 = a01 * b22 - a12 * a02
    c02 = a01 * a12 - b11 * a02
    half_det = 0.5 * (b00 * c00 - a01 * c01 + a02 * c02) / (p * p * p)
    half_det = min(max(half_det, -1.0), 1.0)
    angle = math.acos(half_det) / 3.0
    beta2 = 2.0 * math.cos(angle)
    beta0 = 2.0 * math.cos(angle + _TWO_THIRDS_PI)
    beta1 = -(beta0 + beta2)
    lam0, lam1, lam2 = q + p * beta0, q + p * beta1, q + p * beta2
    if half_det >= 0.0:
        # the largest eigenvalue is the best separated: its eigenvector first, the smallest one last
        ex, ey, ez = _eigvec_for(a00, a01, a02, a11, a12, a22, lam2)
        fx, fy, fz = _eigvec_middle(a00, a01, a02, a11, a12, a22, ex, ey, ez, lam1)
        nx, ny, nz = fy * ez - fz * ey, fz * ex - fx * ez, fx * ey - fy * ex
    else:
        nx, ny, nz = _eigvec_for(a00, a01, a02, a11, a12, a22, lam0)
    s = math.sqrt(nx * nx + ny * ny + nz * nz)
    if not s > 0.0:
        return 0.0, 0.0, 1.0, lam0 * big, lam1 * big, lam2 * big
    return nx / s, ny / s, nz / s, lam0 * big, lam1 * big, lam2 * big


@njit(cache=True)
def _fit(p, nb, count, row, centers, normals, flat):
    cx = 0.0
    cy = 0.0
    cz = 0.0
    for j in range(count):
        q = nb[j]
        cx += p[q, 0]
        cy += p[q, 1]
        cz += p[q, 2]
    cx /= count
    cy /= count
    cz /= count
    s00 = 0.0
    s01 = 0.0
    s02 = 0.0
    s11 = 0.0
    s12 = 0.0
    s22 = 0.0
    for j in range(count):
        q = nb[j]
        dx = p[q, 0] - cx
        dy = p[q, 1] - cy
        dz = p[q, 2] - cz
        s00 += dx * dx
        s01 += dx * dy
        s02 += dx * dz
        s11 += dy * dy
        s12 += dy * dz
        s22 += dz * dz
    nx, ny, nz, lam0, lam1, lam2 = smallest_eigen(s00, s01, s02, s11, s12, s22)
    centers[row, 0] = cx
    centers[row, 1] = cy
    centers[row, 2] = cz
    normals[row, 0] = nx
    normals[row, 1] = ny
    normals[row, 2] = nz
    trace = s00 + s11 + s22
    if trace > 0.0:
        f = 1.0 - 3.0 * max(lam0, 0.0) / trace
        flat[row] = min(max(f, 0.0), 1.0)
    else:
        flat[row] = 0.0


@njit(cache=True)
def fit_rows(p, idx, rows, centers, normals, flat):
    """PCA plane of the neighbourhood ``idx[r]`` (indices into ``p``; entries >= len(p) are skipped) written
    to row ``rows[r]`` of ``centers``, ``normals``, ``flat``."""
    n = p.shape[0]
    kk = idx.shape[1]
    nb = np.empty(kk, np.int64)
    for r in range(idx.shape[0]):
        c = 0
        for j in range(kk):
            q = idx[r, j]
            if q < n:
                nb[c] = q
                c += 1
        if c == 0:
            nb[0] = rows[r]
            c = 1
        _fit(p, nb, c, rows[r], centers, normals, flat)


@njit(cache=True)
def fit_csr(p, indptr, indices, rows, centers, normals, flat):
    """PCA plane of the neighbourhood ``indices[indptr[r]:indptr[r + 1]]`` written to row ``rows[r]``."""
    for r in range(len(rows)):
        a, b = indptr[r], indptr[r + 1]
        _fit(p, indices[a:b], b - a, rows[r], centers, normals, flat)


@njit(cache=True)
def propagate_signs(order, pred, normals, n):
    """Signs (±1, int8) that make the normals agree along a spanning forest: ``order`` is a breadth-first
    order from a virtual root ``n`` whose children are the component roots (they keep their sign), ``pred``
    the predecessors."""
    sign = np.ones(n + 1, np.int8)
    for t in range(len(order)):
        i = order[t]
        if i == n:
            continue
        j = pred[i]
        if j < 0 or j == n:
            sign[i] = 1
            continue
        d = normals[i, 0] * normals[j, 0] + normals[i, 1] * normals[j, 1] + normals[i, 2] * normals[j, 2]
        sign[i] = sign[j] if d >= 0.0 else -sign[j]
    return sign[:n]

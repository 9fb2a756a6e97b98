"""A 3D Shepp–Logan head phantom as :class:`~splatview.algorithms.core.datasets.ImageData`.

Geometry: the ten ellipsoids of the standard 3D Shepp–Logan phantom (Kak & Slaney; the table used by
``phantom3d``), in normalized coordinates [-1, 1]^3: centre (x0, y0, z0), semi-axes (a, b, c), z-x-z Euler
angles (phi, theta, psi) in degrees. A point p lies in an ellipsoid when ``q = A (p - x0)`` satisfies
``sum((q / axes)**2) <= 1``, A being the Euler rotation matrix. The values of overlapping ellipsoids add up.

Intensities: the additive contributions are CT-like (about HU + 1000) instead of the original's tiny
contrasts, so the result has tissue bands: air 0, skull 2000, brain 1000, ventricles 800, small
features 1300 (all within 0..3000).

Size: the head's longest axis (y, 2 x 0.92 normalized units) is 200 mm; the grid is n^3 points, centred on
the origin, spacing ``2 * MM_PER_UNIT / (n - 1)`` mm.
"""
from __future__ import annotations

import numpy as np

from splatview.algorithms.core.datasets import DatasetError, ImageData

__all__ = ["head_phantom", "SHEPP_LOGAN_3D", "INTENSITIES", "MM_PER_UNIT", "euler_zxz", "phantom_value"]

#: rows: a, b, c, x0, y0, z0, phi, theta, psi  (standard 3D Shepp–Logan geometry)
SHEPP_LOGAN_3D = np.array([
    [0.6900, 0.920, 0.810, 0.00, 0.0000, 0.00, 0.0, 0.0, 0.0],     # skull (outer head)
    [0.6624, 0.874, 0.780, 0.00, -0.0184, 0.00, 0.0, 0.0, 0.0],    # brain
    [0.1100, 0.310, 0.220, 0.22, 0.0000, 0.00, -18.0, 0.0, 10.0],  # right ventricle
    [0.1600, 0.410, 0.280, -0.22, 0.0000, 0.00, 18.0, 0.0, 10.0],  # left ventricle
    [0.2100, 0.250, 0.410, 0.00, 0.3500, -0.15, 0.0, 0.0, 0.0],
    [0.0460, 0.046, 0.050, 0.00, 0.1000, 0.25, 0.0, 0.0, 0.0],
    [0.0460, 0.046, 0.050, 0.00, -0.1000, 0.25, 0.0, 0.0, 0.0],
    [0.0460, 0.023, 0.050, -0.08, -0.6050, 0.00, 0.0, 0.0, 0.0],
    [0.0230, 0.023, 0.020, 0.00, -0.6060, 0.00, 0.0, 0.0, 0.0],
    [0.0230, 0.046, 0.020, 0.06, -0.6050, 0.00, 0.0, 0.0, 0.0],
])

#: additive CT-like intensity of each ellipsoid (modified Shepp–Logan signs, tissue-like magnitudes)
INTENSITIES = np.array([2000.0, -1000.0, -200.0, -200.0, 300.0, 300.0, 300.0, 300.0, 300.0, 300.0])

#: millimetres per normalized unit: the head's y extent (1.84 units) becomes 200 mm
MM_PER_UNIT = 100.0 / 0.92


def euler_zxz(phi_deg: float, theta_deg: float, psi_deg: float) -> np.ndarray:
    """The z-x-z Euler rotation matrix of ``phantom3d`` (q = A p maps world to ellipsoid axes).

    Parameters
    ----------
    phi_deg, theta_deg, psi_deg : float
        The three angles in degrees.

    Returns
    -------
    ndarray, shape (3, 3), float64
        A rotation (orthonormal, determinant 1).
    """
    phi, theta, psi = np.radians([phi_deg, theta_deg, psi_deg])
    cph, sph, cth, sth, cps, sps = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    return np.array([
        [cps * cph - cth * sph * sps, cps * sph + cth * cph * sps, sps * sth],
        [-sps * cph - cth * sph * cps, -sps * sph + cth * cph * cps, cps * sth],
        [sth * sph, -sth * cph, cth],
    ])


def phantom_value(points_normalized) -> np.ndarray:
    """The phantom's intensity at points (k,3) in normalized coordinates (the reference evaluation).

    Parameters
    ----------
    points_normalized : array_like, shape (k, 3) or (3,)
        Points in the phantom's [-1, 1]^3 coordinates; one point is taken as k = 1.

    Returns
    -------
    ndarray, shape (k,), float64
        Sum of :data:`INTENSITIES` of the ellipsoids containing each point (0 outside the head).
    """
    p = np.atleast_2d(np.asarray(points_normalized, dtype=np.float64))
    out = np.zeros(len(p))
    for row, val in zip(SHEPP_LOGAN_3D, INTENSITIES):
        axes, x0, ang = row[:3], row[3:6], row[6:9]
        q = (p - x0) @ euler_zxz(*ang).T
        out += val * (((q / axes) ** 2).sum(axis=1) <= 1.0)
    return out


def head_phantom(n: int = 128) -> ImageData:
    """An ``n x n x n`` Shepp–Logan head (float32 point scalar ``"density"``), centred on the origin, ~200 mm
    long. Vectorized per ellipsoid over its bounding sub-box only (n = 128 takes well under a second).

    Parameters
    ----------
    n : int
        Grid points per axis, in [2, 1024].

    Returns
    -------
    ImageData
        dims (n, n, n), origin ``-MM_PER_UNIT`` on each axis, spacing ``2 * MM_PER_UNIT / (n - 1)`` mm;
        point data ``"density"`` of shape (n, n, n), float32.

    Raises
    ------
    DatasetError
        When ``n`` is not an integer in [2, 1024].
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 2 <= n <= 1024:
        raise DatasetError(f"head_phantom: n must be an integer in [2, 1024], got {n!r}")
    n = int(n)
    coords = np.linspace(-1.0, 1.0, n)
    step = 2.0 / (n - 1)
    vol = np.zeros((n, n, n), np.float32)
    for row, val in zip(SHEPP_LOGAN_3D, INTENSITIES):
        axes, x0, ang = row[:3], row[3:6], row[6:9]
        A = euler_zxz(*ang)
        # half extent along world axis k of {x0 + A^T (axes * u) : |u| <= 1}
        half = np.sqrt(((A * axes[:, None]) ** 2).sum(axis=0))
        lo = np.clip(np.floor((x0 - half + 1.0) / step).astype(int), 0, n - 1)
        hi = np.clip(np.ceil((x0 + half + 1.0) / step).astype(int) + 1, 0, n)
        if (hi <= lo).any():
            continue
        X = coords[lo[0]:hi[0]] - x0[0]
        Y = coords[lo[1]:hi[1]] - x0[1]
        Z = coords[lo[2]:hi[2]] - x0[2]
        s = np.zeros((len(X), len(Y), len(Z)))
        for r in range(3):
            q = (A[r, 0] * X[:, None, None] + A[r, 1] * Y[None, :, None] + A[r, 2] * Z[None, None, :]) / axes[r]
            s += q * q
        vol[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]] += np.float32(val) * (s <= 1.0)
    sp = step * MM_PER_UNIT
    origin = -MM_PER_UNIT
    return ImageData((n, n, n), origin=(origin,) * 3, spacing=(sp,) * 3, point_data={"density": vol})

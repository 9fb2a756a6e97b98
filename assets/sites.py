"""Procedural 2-D sites for triangulation, Voronoi diagrams and scattered-data interpolation.

* :func:`uniform_sites` — uniform in an axis-aligned box;
* :func:`centre_dense_sites` — density increasing toward the centre of the unit square (the text's
  Fig. 8.3): a point at distance ``r = R u**2`` from the centre (0.5, 0.5) in a uniform direction, with
  ``u`` uniform in [0, 1) and ``R = sqrt(2) / 2`` (the half-diagonal, so the corners are reached), points
  outside the square rejected and redrawn. The areal density falls off as ``r**-1.5`` from the centre;
* :func:`polygon_with_holes` — a planar straight-line graph: a concave outline with two holes and an
  interior constraint segment, as the arrays of a PSLG (vertices, segments, holes), or as a
  :class:`~splatview.algorithms.triangulate.pslg.PSLG` (:func:`polygon_with_holes_pslg`);
* :func:`franke` — Franke's test function for scattered-data interpolation, and :func:`sites_cloud`, which
  makes a PointCloud (z = 0) of sites carrying ``franke`` and a positive ``weight`` attribute.

Plain numpy; every generator is deterministic for a given ``seed``.
"""
from __future__ import annotations

import numpy as np

from splatview.algorithms.core.datasets import DatasetError, PointCloud
from splatview.algorithms.core.validate import count
from splatview.algorithms.triangulate.pslg import PSLG

__all__ = ["uniform_sites", "centre_dense_sites", "polygon_with_holes", "polygon_with_holes_pslg", "franke",
           "sites_cloud"]


def _bounds(bounds) -> tuple[float, float, float, float]:
    b = np.asarray(bounds, np.float64).reshape(-1)
    if b.shape != (4,) or not np.isfinite(b).all() or b[2] <= b[0] or b[3] <= b[1]:
        raise DatasetError(f"bounds: expected (x0, y0, x1, y1) with x0 < x1 and y0 < y1, got {bounds!r}")
    return tuple(float(v) for v in b)


def uniform_sites(n: int, seed: int = 0, bounds=(0.0, 0.0, 1.0, 1.0)) -> np.ndarray:
    """``n`` sites uniform in a box.

    Parameters
    ----------
    n : int
        Number of sites (>= 1).
    seed : int
        Random seed.
    bounds : (x0, y0, x1, y1)
        The box.

    Returns
    -------
    (n, 2) float64
    """
    n = count(n, "uniform_sites: n")
    x0, y0, x1, y1 = _bounds(bounds)
    u = np.random.default_rng(seed).random((n, 2))
    return np.c_[x0 + u[:, 0] * (x1 - x0), y0 + u[:, 1] * (y1 - y0)]


def centre_dense_sites(n: int, seed: int = 0) -> np.ndarray:
    """``n`` sites in the unit square whose density increases toward its centre (the text's Fig. 8.3).

    Recipe: ``r = R u**2`` with ``u`` uniform in [0, 1), ``R = sqrt(2) / 2``, angle uniform in [0, 2 pi),
    around (0.5, 0.5); points outside [0, 1]^2 are rejected and redrawn. The density at distance ``r`` from
    the centre is proportional to ``r**-1.5`` (inside the square).

    Parameters
    ----------
    n : int
        Number of sites (>= 1).
    seed : int
        Random seed.

    Returns
    -------
    (n, 2) float64
        In [0, 1]^2.
    """
    n = count(n, "centre_dense_sites: n")
    rng = np.random.default_rng(seed)
    R = np.sqrt(0.5)
    out = np.empty((0, 2))
    while len(out) < n:
        m = 2 * (n - len(out)) + 16           # about 3/4 of the draws land in the square
        r = R * rng.random(m) ** 2
        t = rng.random(m) * 2 * np.pi
        p = np.c_[0.5 + r * np.cos(t), 0.5 + r * np.sin(t)]
        p = p[np.all((p >= 0) & (p <= 1), axis=1)]
        out = np.concatenate([out, p])
    return out[:n]


def polygon_with_holes() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A planar straight-line graph in [0, 1]^2: a concave outline (a square with a V-shaped notch in its top
    side), a square hole and a triangular hole, and one interior constraint segment.

    Returns
    -------
    vertices : (16, 2) float64
        Outline 0..6 (counter-clockwise), square hole 7..10, triangular hole 11..13, segment 14..15.
    segments : (15, 2) int64
        Outline sides, hole sides and the interior segment (14, 15), as vertex index pairs.
    holes : (2, 2) float64
        A point inside each hole.
    """
    outline = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.6, 1.0), (0.5, 0.7), (0.4, 1.0), (0.0, 1.0)]
    square = [(0.15, 0.2), (0.35, 0.2), (0.35, 0.4), (0.15, 0.4)]
    triangle = [(0.65, 0.2), (0.85, 0.2), (0.75, 0.4)]
    segment = [(0.15, 0.65), (0.3, 0.85)]
    vertices = np.array(outline + square + triangle + segment, np.float64)
    segs = []
    start = 0
    for ring in (outline, square, triangle):
        k = len(ring)
        segs += [(start + i, start + (i + 1) % k) for i in range(k)]
        start += k
    segs.append((start, start + 1))
    holes = np.array([(0.25, 0.3), (0.75, 0.28)], np.float64)
    return vertices, np.array(segs, np.int64), holes


def polygon_with_holes_pslg() -> PSLG:
    """:func:`polygon_with_holes` as a :class:`~splatview.algorithms.triangulate.pslg.PSLG` (no regions).

    Returns
    -------
    PSLG
    """
    v, s, h = polygon_with_holes()
    return PSLG(v, s, h)


def franke(xy) -> np.ndarray:
    """Franke's test function on [0, 1]^2 (a sum of four Gaussians, values in about [0, 1.22]).

    Parameters
    ----------
    xy : (N, 2) array_like

    Returns
    -------
    (N,) float64
    """
    p = np.asarray(xy, np.float64).reshape(-1, 2)
    x, y = 9 * p[:, 0], 9 * p[:, 1]
    return (0.75 * np.exp(-((x - 2) ** 2 + (y - 2) ** 2) / 4) + 0.75 * np.exp(-(x + 1) ** 2 / 49 - (y + 1) / 10)
            + 0.5 * np.exp(-((x - 7) ** 2 + (y - 3) ** 2) / 4) - 0.2 * np.exp(-(x - 4) ** 2 - (y - 7) ** 2))


def sites_cloud(xy, seed: int = 0, z: float = 0.0) -> PointCloud:
    """Sites as a PointCloud in the plane z = ``z`` with point attributes ``franke`` (:func:`franke` of the
    site) and ``weight`` (uniform in [0.5, 1.5), for weighted diagrams).

    Parameters
    ----------
    xy : (N, 2) array_like
        The sites.
    seed : int
        Seed of the weights.
    z : float
        The plane.

    Returns
    -------
    PointCloud
    """
    p = np.asarray(xy, np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise DatasetError(f"sites_cloud: expected (N, 2) sites, got shape {p.shape}")
    w = 0.5 + np.random.default_rng(seed).random(len(p))
    return PointCloud(np.c_[p, np.full(len(p), float(z))],
                      point_data={"franke": franke(p).astype(np.float32), "weight": w.astype(np.float32)})

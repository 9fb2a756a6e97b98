"""Hoppe's signed distance to the nearest tangent plane (Hoppe, DeRose, Duchamp, McDonald, Stuetzle 1992)
and its zero set.

Each sample i has a tangent plane through the centroid ``c_i`` of its neighbourhood with the sample's
oriented unit normal ``n_i`` (:func:`~splatview.algorithms.points.normals.pca_tangent_planes`; normals from
:func:`~splatview.algorithms.reconstruct.normals.ensure_normals` when the cloud has none). The implicit
function is ``f(p) = (p − c_i)·n_i`` for the centre ``c_i`` nearest to ``p``: positive outside.

It is sampled on a uniform grid of cell ``cell`` (default :data:`CELL_FACTOR` = 1.5 × the median
nearest-neighbour spacing ``s`` — the zero set cannot resolve more than the samples do, and a finer grid only
follows the plane-to-plane steps of ``f``). ``f`` is **undefined** at a grid point

* where ``|f|`` exceeds ``max_distance`` (default :data:`MAX_DISTANCE_FACTOR` = 2 cells: every corner of a cell
  the surface crosses lies within √3 cells of it), or
* where its projection ``z = p − f n_i`` onto the plane lies farther than ``ρ + δ`` from every sample (Hoppe's
  test). ρ + δ is the radius of a disc on the surface that surely holds a sample: for a Poisson (uniformly
  random) sampling of median nearest-neighbour distance ``s``, ``s·√((ln N + 5) / ln 2)`` (an empty disc of
  that radius has probability ``e⁻⁵ / N``); about 4.6 s at 20k points, 4.9 s at 100k. Irregular random
  sampling needs that much: smaller values tear holes where the samples happen to leave a gap. At a hole or an
  open scan's border the zero set therefore stops within about ρ + δ of the last samples.

Only grid points in a slab around the samples' own planes are evaluated (numba marks them; one
nearest-centre KD-tree query each, and a nearest-sample query only where the cheap bound
``|z − c_i| + |c_i − p_i| <= ρ + δ`` does not already settle Hoppe's test) — never a dense distance query. The
zero isosurface comes from marching cubes with the undefined points masked, so no sheets appear where ``f``
is undefined (:func:`~splatview.algorithms.reconstruct.common.contour_implicit`).

Limitation (Hoppe's own): beside a sharp edge the nearest centre can belong to the other face, whose plane
extended past the edge gives ``f`` the wrong sign there; the surface then has short fins and slits along
sharp edges (at most ρ + δ long), while smooth parts and flat faces are exact to a fraction of a cell.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from splatview.algorithms.core.datasets import DatasetError, ImageData, TriangleMesh
from splatview.algorithms.core.progress import CancelToken, ProgressFn, report
from splatview.algorithms.core.validate import positive_number
from splatview.algorithms.points.normals import pca_tangent_planes
from splatview.algorithms.reconstruct._hoppe import mark_slabs
from splatview.algorithms.reconstruct.common import (
    cloud_arrays,
    contour_implicit,
    implicit_grid,
    mesh_from_arrays,
    spacing,
)
from splatview.algorithms.reconstruct.normals import ensure_normals

__all__ = ["hoppe_surface_arrays", "signed_distance_grid", "hoppe_surface", "hoppe_defaults", "CELL_FACTOR",
           "MAX_DISTANCE_FACTOR"]

CELL_FACTOR = 1.5            # default grid cell = this × the median nearest-neighbour spacing
MAX_DISTANCE_FACTOR = 2.0    # default max_distance (largest defined |f|) = this × the cell
K_PLANES = 10                # neighbours of each tangent plane's centroid
_QUERY_CHUNK = 1_000_000     # grid points per nearest-centre query
_MARK_CHUNK = 20_000         # samples per band-marking call (cancel latency)


def _reach(s: float, n: int) -> float:
    """ρ + δ: a disc of this radius on the surface holds a sample (module docstring)."""
    return s * math.sqrt((math.log(max(n, 2)) + 5.0) / math.log(2.0))


def hoppe_defaults(points) -> dict:
    """The data-derived parameters (module docstring).

    Parameters
    ----------
    points : (N, 3) array or PointCloud
        The samples (N >= 4).

    Returns
    -------
    dict
        ``{"cell": float, "max_distance": float, "reach": float, "spacing": float}``: the grid cell, the
        largest defined ``|f|``, Hoppe's ρ + δ and the median nearest-neighbour spacing.
    """
    p, _ = cloud_arrays(points, min_points=4, who="hoppe")
    s = spacing(p)
    cell = CELL_FACTOR * s
    return {"cell": cell, "max_distance": MAX_DISTANCE_FACTOR * cell, "reach": _reach(s, len(p)), "spacing": s}


def _sample(points, normals, cell, max_distance, progress, cancel) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                                            float]:
    """(values (nx, ny, nz) float32 F-order, valid (nx, ny, nz) bool, origin, cell)."""
    who = "hoppe"
    p, n = cloud_arrays(points, normals, need_normals=True, min_points=4, who=who)
    tree_p = cKDTree(p)
    s = spacing(p, tree=tree_p)
    reach = _reach(s, len(p))
    cell = CELL_FACTOR * s if cell is None else positive_number(f"{who}: cell", cell)
    max_distance = (MAX_DISTANCE_FACTOR * cell if max_distance is None
                    else positive_number(f"{who}: max_distance", max_distance))
    pad = int(math.ceil(max_distance / cell)) + 1
    origin, cell, dims = implicit_grid(p.min(axis=0), p.max(axis=0), cell, pad=pad, who=who)
    nx, ny, nz = dims
    if max(max_distance, reach) > 64 * cell:
        raise DatasetError(f"{who}: max_distance {max_distance:g} (or the sampling gap {reach:g}) is more than "
                           f"64 cells of {cell:g}; use a larger cell")
    report(progress, cancel, 0.05, "tangent planes")
    centers, _, _ = pca_tangent_planes(p, K_PLANES, tree=tree_p, cancel=cancel)
    offset = np.linalg.norm(centers - p, axis=1)          # centroid to its own sample
    report(progress, cancel, 0.2, "band near the data")
    mask = np.zeros(nx * ny * nz, np.uint8)
    # candidates: near some sample's own plane (a margin of one spacing over the tests below)
    for s0 in range(0, len(p), _MARK_CHUNK):
        report(progress, cancel, 0.2 + 0.05 * s0 / len(p), "band near the data")
        mark_slabs(p[s0:s0 + _MARK_CHUNK], n[s0:s0 + _MARK_CHUNK], origin[0], origin[1], origin[2], cell,
                   max_distance + s, reach + s, nx, ny, nz, mask)
    cand = np.flatnonzero(mask)
    del mask
    values = np.full(nx * ny * nz, np.float32(cell), np.float32)   # undefined points: any finite value
    valid = np.zeros(nx * ny * nz, bool)
    tree_c = cKDTree(centers)
    for s0 in range(0, len(cand), _QUERY_CHUNK):
        report(progress, cancel, 0.25 + 0.55 * s0 / max(len(cand), 1), "signed distance")
        ids = cand[s0:s0 + _QUERY_CHUNK]
        g = np.stack([ids % nx, (ids // nx) % ny, ids // (nx * ny)], axis=1) * cell + origin
        d, near = tree_c.query(g, k=1, workers=-1)
        f = np.einsum("ij,ij->i", g - centers[near], n[near])
        ok = np.abs(f) <= max_distance
        ids, g, d, near, f = ids[ok], g[ok], d[ok], near[ok], f[ok]
        # Hoppe's test: the projection z onto the plane lies within ρ + δ of a sample. |z − c_i| + |c_i − p_i|
        # bounds that distance; only the points where the bound exceeds ρ + δ need a query.
        tangential = np.sqrt(np.maximum(d * d - f * f, 0.0))
        ok = tangential + offset[near] <= reach
        check = np.flatnonzero(~ok)
        if check.size:
            z = g[check] - f[check, None] * n[near[check]]
            dz, _ = tree_p.query(z, k=1, distance_upper_bound=reach, workers=-1)
            ok[check] = np.isfinite(dz)
        values[ids[ok]] = f[ok]
        valid[ids[ok]] = True
    return values.reshape(dims, order="F"), valid.reshape(dims, order="F"), origin, cell


def signed_distance_grid(points, normals, *, cell: float | None = None,
                         max_distance: float | None = None) -> ImageData:
    """Hoppe's signed distance sampled on the grid :func:`hoppe_surface_arrays` contours.

    Parameters
    ----------
    points : (N, 3) array
        The samples (N >= 4, finite).
    normals : (N, 3) array
        Their oriented normals (non-zero).
    cell, max_distance : float, optional
        Grid cell and the largest defined ``|f|`` (default: from the spacing; see
        :func:`hoppe_surface_arrays`).

    Returns
    -------
    ImageData
        Point attributes ``distance`` (float32, NaN where undefined) and ``valid`` (uint8).
    """
    values, valid, origin, cell = _sample(points, normals, cell, max_distance, None, None)
    dist = np.where(valid, values, np.float32(np.nan))
    return ImageData(values.shape, origin=origin, spacing=(cell, cell, cell),
                     point_data={"distance": dist, "valid": valid.astype(np.uint8)})


def hoppe_surface_arrays(points, normals, *, cell: float | None = None, max_distance: float | None = None,
                         progress: ProgressFn | None = None,
                         cancel: CancelToken | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The zero set of Hoppe's signed distance (module docstring).

    Parameters
    ----------
    points : (N, 3) array
        The samples (N >= 4, finite).
    normals : (N, 3) array
        Their consistently oriented normals (outward; non-zero).
    cell : float, optional
        Grid cell (> 0; default 1.5 × the median nearest-neighbour spacing).
    max_distance : float, optional
        ``f`` is undefined where ``|f|`` (the distance to the nearest centre's plane) exceeds this (> 0, at
        most 64 cells; default 2 cells).
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    vertices : (V, 3) float64
    faces : (F, 3) int32
        Oriented outward (toward increasing ``f``).
    """
    values, valid, origin, cell = _sample(points, normals, cell, max_distance, progress, cancel)
    report(progress, cancel, 0.8, "contour")
    return contour_implicit(values, origin, cell, valid=valid, cancel=cancel)


def hoppe_surface(ds, *, cell: float | None = None, max_distance: float | None = None, k: int = 10,
                  progress: ProgressFn | None = None, cancel: CancelToken | None = None) -> TriangleMesh:
    """Hoppe's surface of a cloud: its normals (estimated from ``k`` neighbours and MST-oriented when it has
    none), then :func:`hoppe_surface_arrays`.

    Parameters
    ----------
    ds : PointCloud, TriangleMesh or (N, 3) array
        The samples (a mesh gives its vertices and vertex normals).
    cell, max_distance : float, optional
        See :func:`hoppe_surface_arrays`.
    k : int
        Neighbours of the normal estimate.
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    TriangleMesh
    """
    p, n = ensure_normals(ds, k=k, progress=_span(progress, 0.0, 0.3), cancel=cancel)
    v, f = hoppe_surface_arrays(p, n, cell=cell, max_distance=max_distance, progress=_span(progress, 0.3, 1.0),
                                cancel=cancel)
    return mesh_from_arrays(v, f)


def _span(progress: ProgressFn | None, a: float, b: float) -> ProgressFn | None:
    if progress is None:
        return None
    return lambda f, msg="": progress(a + (b - a) * f, msg)

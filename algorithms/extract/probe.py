"""Generalized cutting / probing: resample a source dataset's attributes on an arbitrary target.

``probe(source, target)`` interpolates every source attribute at the target's points (or cell
centers) and returns the target with the new attributes plus ``valid`` (uint8: 1 where the
location lies inside the source, 0 outside). Outside values are NaN, never silently zero.

Interpolation: trilinear on ImageData / RectilinearGrid; on StructuredGrid and UnstructuredGrid
volume cells, trilinear in hexahedra (their own parametric coordinates, found by Newton's method) and
barycentric in tetrahedra, the containing cell found by the source's cell locator
(:func:`~splatview.algorithms.core.locator.cell_locator`: uniform bins over the cells' bounding
boxes, built once per source and cached on it, so a probe costs per query point, not per source
cell). Source cell attributes are sampled as the value of the containing cell (piecewise constant).
"""
from __future__ import annotations

import numpy as np

from ..core.attributes import cell_centers, time_step, with_attributes
from ..core.datasets import (
    Dataset,
    DatasetError,
    Grid,
    ImageData,
    PointCloud,
    RectilinearGrid,
    StructuredGrid,
    UnstructuredGrid,
)
from ..core.locator import CellLocator, cell_locator
from ..core.progress import report
from ..core.validate import time_index as check_time_index

__all__ = ["probe", "cell_centers", "with_attributes", "locate_in_tets", "locate_on_axes"]

_EPS = 1e-6


# ----------------------------------------------------------------------------- helpers


def _nan_fill(vals: np.ndarray, valid: np.ndarray) -> np.ndarray:
    out = vals.astype(np.float64 if vals.dtype == np.float64 else np.float32, copy=True)
    out[~valid] = np.nan
    return out


# ----------------------------------------------------------------------------- grid sources


def _axis_locate(coords: np.ndarray, x: np.ndarray, uniform: tuple | None):
    """(i0, frac, valid) of coordinates x along one axis."""
    n = len(coords)
    if uniform is not None:
        o, s = uniform
        u = (x - o) / s
        tol = _EPS * max(n - 1, 1)
        valid = (u >= -tol) & (u <= (n - 1) + tol)
        if n == 1:
            return np.zeros(len(x), np.int64), np.zeros(len(x)), np.abs(u) <= tol
        i0 = np.clip(np.floor(u), 0, n - 2).astype(np.int64)
        return i0, np.clip(u - i0, 0.0, 1.0), valid
    span = coords[-1] - coords[0] if n > 1 else 1.0
    tol = _EPS * span
    valid = (x >= coords[0] - tol) & (x <= coords[-1] + tol)
    if n == 1:
        return np.zeros(len(x), np.int64), np.zeros(len(x)), valid
    i0 = np.clip(np.searchsorted(coords, x, side="right") - 1, 0, n - 2).astype(np.int64)
    f = (x - coords[i0]) / (coords[i0 + 1] - coords[i0])
    return i0, np.clip(f, 0.0, 1.0), valid


def locate_on_axes(axes, q: np.ndarray, *, origin=None, spacing=None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Locate query points in a rectilinear grid: the cell each lies in and its trilinear fractions
    (the array-level half of probing ImageData and RectilinearGrid sources).

    Parameters
    ----------
    axes : three 1-D arrays
        Increasing coordinates along x, y, z (lengths nx, ny, nz).
    q : (n, 3) array
        Query points.
    origin, spacing : (3,) arrays, optional
        For a uniform grid: located arithmetically instead of by search (same result).

    Returns
    -------
    i0 : (n, 3) int64
        Lower point index of the containing cell per axis (0 on axes of one point).
    frac : (n, 3) float64
        Fraction in [0, 1] along each axis from ``i0`` to ``i0 + 1``.
    valid : (n,) bool
        Inside the grid (within a relative tolerance of 1e-6 of its extent).
    """
    q = np.asarray(q, np.float64)
    locs = []
    for a in range(3):
        uni = None if origin is None else (float(origin[a]), float(spacing[a]))
        locs.append(_axis_locate(np.asarray(axes[a], np.float64), q[:, a], uni))
    return (np.stack([lc[0] for lc in locs], axis=1), np.stack([lc[1] for lc in locs], axis=1),
            locs[0][2] & locs[1][2] & locs[2][2])


def _probe_rect(src, q: np.ndarray, time_index):
    uniform = isinstance(src, ImageData)
    i0s, fracs, valid = locate_on_axes([src.axis_coords(a) for a in range(3)], q,
                                       origin=src.origin if uniform else None,
                                       spacing=src.spacing if uniform else None)
    locs = [(i0s[:, a], fracs[:, a]) for a in range(3)]
    dims = src.dims
    out = {}
    for nm, arr in src.point_data.items():
        a = time_step(src, arr, time_index)
        acc = None
        for c in range(8):
            idx, w = [], np.ones(len(q))
            for ax in range(3):
                i0, f = locs[ax]
                hi = (c >> ax) & 1
                if dims[ax] == 1:
                    if hi:
                        w = w * 0.0
                    idx.append(i0)
                else:
                    idx.append(i0 + hi)
                    w = w * (f if hi else 1.0 - f)
            v = a[idx[0], idx[1], idx[2]].astype(np.float64)
            term = v * w.reshape((-1,) + (1,) * (v.ndim - 1))
            acc = term if acc is None else acc + term
        out[nm] = _nan_fill(acc.astype(np.float32) if arr.dtype != np.float64 else acc, valid)
    cd = src.cell_dims
    for nm, arr in src.cell_data.items():
        a = time_step(src, arr, time_index)
        idx = []
        for ax in range(3):
            i0, f = locs[ax]
            ci = np.where(f >= 1.0, i0 + 1, i0) if dims[ax] > 1 else i0
            idx.append(np.clip(ci, 0, cd[ax] - 1))
        out.setdefault(nm, _nan_fill(a[idx[0], idx[1], idx[2]], valid))
    return out, valid


# ----------------------------------------------------------------------------- cell sources


def locate_in_tets(points: np.ndarray, tets: np.ndarray, q: np.ndarray, eps: float = 1e-7
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Locate query points in tetrahedra (array level), with a
    :class:`~splatview.algorithms.core.locator.CellLocator` built over them.

    Parameters
    ----------
    points : (N, 3) array
        Tet corner positions.
    tets : (T, 4) int array
        Tetrahedra.
    q : (n, 3) array
        Query points.
    eps : float
        Barycentric tolerance: a point at most ``eps`` outside its nearest tet still counts as inside.

    Returns
    -------
    tet : (n,) int64
        The containing tet per query point, -1 outside every tet.
    weights : (n, 4) float64
        Its barycentric weights (interpolate a point array ``a`` as ``(a[tets[tet]] * weights).sum(1)``).
    """
    tets = np.asarray(tets, np.int64)
    q = np.asarray(q, np.float64).reshape(-1, 3)
    if len(tets) == 0 or len(q) == 0:
        return np.full(len(q), -1, np.int64), np.zeros((len(q), 4))
    cells = np.concatenate([tets, np.repeat(tets[:, :1], 4, axis=1)], axis=1)
    loc = CellLocator(np.asarray(points, np.float64), cells, np.full(len(tets), 4, np.uint8))
    tet, w = loc.locate(q, eps)
    return tet, w[:, :4].copy()


def _probe_cells(src, q, time_index):
    """Values at q of a StructuredGrid / UnstructuredGrid source: trilinear in hexahedra, barycentric
    in tetrahedra, by the source's cached cell locator."""
    loc = cell_locator(src)
    row, w = loc.locate(q)
    valid = row >= 0
    rr = np.where(valid, row, 0)
    corners = loc.cells[rr]                          # (n, 8); a tet's padding has weight 0
    out = {}
    for nm, arr in src.point_data.items():
        a = time_step(src, arr, time_index)
        a = src.flat(a) if isinstance(src, Grid) else a
        v = a[corners].astype(np.float64)            # (n, 8[, C])
        r = (v * w.reshape(w.shape + (1,) * (v.ndim - 2))).sum(axis=1)
        out[nm] = _nan_fill(r.astype(np.float32) if arr.dtype != np.float64 else r, valid)
    cell = loc.cell_ids[rr]
    for nm, arr in src.cell_data.items():
        a = time_step(src, arr, time_index)
        a = src.flat(a) if isinstance(src, Grid) else a
        out.setdefault(nm, _nan_fill(a[cell], valid))
    return out, valid


# ----------------------------------------------------------------------------- entry point


def probe(source: Dataset, target: Dataset, *, at: str = "points", time_index: int | None = None, progress=None,
          cancel=None, valid_name: str = "valid") -> Dataset:
    """Resample every attribute of ``source`` at the points (``at='points'``: linear interpolation)
    or the cell centers (``at='cells'``: the interpolated value at the center, constant over the
    cell) of ``target``. Returns ``target`` with the new attributes (a source attribute replaces a
    target attribute of the same name) and ``valid`` (uint8 0/1); outside locations get NaN.

    Sources: ImageData, RectilinearGrid (trilinear); StructuredGrid, UnstructuredGrid with tetra /
    hexahedron cells (trilinear in hexahedra, barycentric in tets). Targets: any dataset (``at='cells'``
    needs cells).
    Time-dependent sources are sampled at ``time_index`` (default 0); a time-dependent grid target
    gets the sampled values repeated over its time steps.

    Parameters
    ----------
    source : ImageData, RectilinearGrid, StructuredGrid or UnstructuredGrid
    target : Dataset
    at : {'points', 'cells'}
        Sample at the target's points or at its cell centres.
    time_index : int, optional
        Time step of a time-dependent source (default 0).
    progress, cancel
        Progress callback and cancel token.
    valid_name : str
        Name of the inside/outside attribute.

    Returns
    -------
    Dataset
        ``target`` (same type and geometry) with every source attribute (float, NaN outside) and
        ``valid_name`` (uint8, 1 inside) as point (``at='points'``) or cell attributes.
    """
    if at not in ("points", "cells"):
        raise DatasetError(f"probe: at must be 'points' or 'cells', got {at!r}")
    for role, ds in (("source", source), ("target", target)):
        if not isinstance(ds, Dataset):
            raise DatasetError(f"probe: the {role} must be a dataset, got {type(ds).__name__}")
    time_index = check_time_index(source, time_index, "probe")
    if not isinstance(valid_name, str) or not valid_name:
        raise DatasetError(f"probe: valid_name must be a non-empty string, got {valid_name!r}")
    if valid_name in source.point_data or valid_name in source.cell_data:
        raise DatasetError(f"probe: the source already has an attribute {valid_name!r}; pass another valid_name")
    report(progress, cancel, 0.0, "locating target points")
    if at == "points":
        q = np.asarray(target.points, np.float64)
    else:
        if isinstance(target, PointCloud):
            raise DatasetError("probe: a PointCloud target has no cells; use at='points'")
        q = cell_centers(target)
    if isinstance(source, (ImageData, RectilinearGrid)):
        vals, valid = _probe_rect(source, q, time_index)
    elif isinstance(source, (StructuredGrid, UnstructuredGrid)):
        vals, valid = _probe_cells(source, q, time_index)
    else:
        raise DatasetError(f"probe: cannot interpolate from a {type(source).__name__} source "
                           "(use ImageData, RectilinearGrid, StructuredGrid or an UnstructuredGrid with volume cells)")
    report(progress, cancel, 0.9, "attaching attributes")
    vals[valid_name] = valid.astype(np.uint8)
    if isinstance(target, Grid):
        shape = target.dims if at == "points" else target.cell_dims
        new = {}
        for nm, v in vals.items():
            g = v.reshape(tuple(shape) + v.shape[1:], order="F")
            if target.times is not None:
                g = np.repeat(np.expand_dims(g, 3), target.n_times, axis=3)
            new[nm] = g
        vals = new
    if at == "points":
        out = with_attributes(target, point_data={**target.point_data, **vals})
    else:
        out = with_attributes(target, cell_data={**target.cell_data, **vals})
    report(progress, cancel, 1.0, "probe done")
    return out


"""Attribute helpers: one time step of a time-dependent grid attribute, linear interpolation along
edges, point → cell averaging on grids, cell centres, flat views of grid attributes, index maps that
compose, and a dataset with its attributes replaced.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np
from numba import njit

from .datasets import (
    Dataset,
    DatasetError,
    Grid,
    ImageData,
    PointCloud,
    RectilinearGrid,
    StructuredGrid,
    TriangleMesh,
    UnstructuredGrid,
)

__all__ = ["time_step", "lerp", "interpolate_attrs", "FlatView", "flat_point_data", "flat_cell_data",
           "point_to_cell", "cell_centers", "composed_index", "with_attributes"]


def time_step(ds: Dataset, a: np.ndarray, time_index: int | None = None) -> np.ndarray:
    """One time step of an attribute: ``a[:, :, :, t]`` for a time-dependent grid, ``a`` itself for
    anything else.

    Parameters
    ----------
    ds : Dataset
        The dataset ``a`` belongs to.
    a : array
        Its attribute: (nx, ny, nz, nt[, C]) on a grid with a time axis, any shape otherwise.
    time_index : int, optional
        The step; None means step 0 (validate user input with :func:`validate.time_index` first).

    Returns
    -------
    array
        (nx, ny, nz[, C]) for a time-dependent grid, else ``a``.
    """
    if not isinstance(ds, Grid) or ds.times is None:
        return a
    ti = 0 if time_index is None else int(time_index)
    if not 0 <= ti < ds.n_times:
        raise DatasetError(f"time_index {ti} out of range [0, {ds.n_times})")
    return a[:, :, :, ti]


class FlatView:
    """``grid.flat(a)[idx]`` without flattening a whole C-ordered grid array (a transposing copy): the
    picked flat ids (x fastest) are unravelled and read from the 3-D array directly.

    Parameters
    ----------
    a : (nx, ny, nz[, C]) array
        A grid attribute (one time step).
    """

    def __init__(self, a: np.ndarray):
        self.a = np.asarray(a)
        self.dtype = self.a.dtype

    def __getitem__(self, idx):
        a = self.a
        if a.flags.f_contiguous:
            return a.reshape((-1,) + a.shape[3:], order="F")[idx]
        return a[np.unravel_index(idx, a.shape[:3], order="F")]


def lerp(a, p0: np.ndarray, p1: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Linear interpolation of per-point values along edges: ``a[p0] + (a[p1] - a[p0]) * t``.

    Parameters
    ----------
    a : (N,) or (N, C) array, or a :class:`FlatView`
        Per-point values; integer data is interpolated in float32.
    p0, p1 : (V,) int arrays
        Edge end points.
    t : (V,) float array
        Fractions along the edges.

    Returns
    -------
    (V,) or (V, C) array
        Floating point (the dtype of ``a`` when it is floating).
    """
    a0 = a[p0]
    a1 = a[p1]
    if a.dtype.kind != "f":
        a0 = a0.astype(np.float32)
        a1 = a1.astype(np.float32)
    tt = t.reshape((-1,) + (1,) * (a0.ndim - 1)).astype(a0.dtype, copy=False)
    return a0 + (a1 - a0) * tt


def interpolate_attrs(attrs: Mapping[str, np.ndarray], p0: np.ndarray, p1: np.ndarray,
                      t: np.ndarray) -> dict[str, np.ndarray]:
    """:func:`lerp` of every flat attribute.

    Parameters
    ----------
    attrs : mapping name -> (N,) or (N, C) array
    p0, p1 : (V,) int arrays
    t : (V,) float array

    Returns
    -------
    dict name -> (V,) or (V, C) array
    """
    return {k: lerp(np.asarray(a), p0, p1, t) for k, a in attrs.items()}


def flat_point_data(ds: Dataset, time_index: int | None = None) -> dict[str, np.ndarray]:
    """Point attributes as flat (N[, C]) arrays (grids: x fastest, one time step).

    Parameters
    ----------
    ds : Dataset
    time_index : int, optional
        Step of a time-dependent grid (default 0).

    Returns
    -------
    dict name -> (N,) or (N, C) array
    """
    if isinstance(ds, Grid):
        return {k: ds.flat(time_step(ds, v, time_index)) for k, v in ds.point_data.items()}
    return dict(ds.point_data)


def flat_cell_data(ds: Dataset, time_index: int | None = None) -> dict[str, np.ndarray]:
    """Cell attributes as flat (M[, C]) arrays (grids: x fastest, one time step).

    Parameters
    ----------
    ds : Dataset
    time_index : int, optional
        Step of a time-dependent grid (default 0).

    Returns
    -------
    dict name -> (M,) or (M, C) array
    """
    if isinstance(ds, Grid):
        return {k: ds.flat(time_step(ds, v, time_index)) for k, v in ds.cell_data.items()}
    return dict(ds.cell_data)


def point_to_cell(grid: Grid, a: np.ndarray) -> np.ndarray:
    """Point attribute → cell attribute on a grid: the mean of each cell's corner values (axes of size 1
    are not averaged).

    Parameters
    ----------
    grid : Grid
        The grid (only its ``dims`` are used).
    a : (nx, ny, nz, ...) array
        A point attribute (extra trailing axes: time, components).

    Returns
    -------
    (cx, cy, cz, ...) array
        ``c = max(n - 1, 1)`` per axis; float, float32 for integer input.
    """
    out = np.asarray(a)
    if out.shape[:3] != tuple(grid.dims):
        raise DatasetError(f"point_to_cell: expected a point attribute of shape {tuple(grid.dims)}[+ extra axes], "
                           f"got {out.shape}")
    if out.dtype.kind != "f":
        out = out.astype(np.float32)
    for ax in range(3):
        n = grid.dims[ax]
        if n > 1:
            lo = np.take(out, np.arange(n - 1), axis=ax)
            hi = np.take(out, np.arange(1, n), axis=ax)
            out = 0.5 * (lo + hi)
    return out.astype(np.asarray(a).dtype if np.asarray(a).dtype.kind == "f" else np.float32)


def cell_centers(ds: Dataset) -> np.ndarray:
    """The centre (mean of the corners) of every cell.

    Parameters
    ----------
    ds : Grid, TriangleMesh or UnstructuredGrid

    Returns
    -------
    (M, 3) float64
        Grids: flat cell order, x fastest.
    """
    if isinstance(ds, Grid):
        if isinstance(ds, StructuredGrid):
            gp = ds.grid_points
        else:
            ax = [np.asarray(ds.axis_coords(a), np.float64) for a in range(3)]
            gp = np.stack(np.meshgrid(*ax, indexing="ij"), axis=-1)
        c = point_to_cell(ds, gp.astype(np.float64))
        return c.reshape(-1, 3, order="F")
    if isinstance(ds, TriangleMesh):
        return ds.points.astype(np.float64)[ds.faces].mean(axis=1)
    if isinstance(ds, UnstructuredGrid):
        return _run_centers(ds.points, ds.connectivity, ds.offsets)
    raise DatasetError(f"{type(ds).__name__} has no cells")


@njit(cache=True, nogil=True)
def _run_centers(points, conn, offsets):
    """Mean of each cell's points (float64) over a flat cell array, one pass."""
    m = offsets.shape[0] - 1
    out = np.zeros((m, 3))
    for c in range(m):
        n = offsets[c + 1] - offsets[c]
        for s in range(offsets[c], offsets[c + 1]):
            for a in range(3):
                out[c, a] += np.float64(points[conn[s], a])
        if n:
            for a in range(3):
                out[c, a] /= n
    return out


def composed_index(data: Mapping[str, np.ndarray], key: str, ids: np.ndarray) -> np.ndarray:
    """``ids`` mapped through an input's own index map ``data[key]`` when it has one, so that a selection
    of a selection maps back to the first source.

    Parameters
    ----------
    data : mapping name -> array
        The input's point or cell attributes.
    key : str
        The index map's name (``"source_index"``, ``"source_cell"``).
    ids : (K,) int array
        Indices into the input.

    Returns
    -------
    (K,) int64
    """
    prev = data.get(key)
    if prev is not None and np.ndim(prev) == 1 and np.issubdtype(np.asarray(prev).dtype, np.integer):
        return np.asarray(prev, np.int64)[ids]
    return ids


def with_attributes(ds: Dataset, point_data: Mapping | None = None, cell_data: Mapping | None = None) -> Dataset:
    """A copy of ``ds`` (same geometry) with its attributes replaced.

    Parameters
    ----------
    ds : Dataset
    point_data, cell_data : mapping name -> array, optional
        The new attributes (shaped as the dataset expects); None keeps the current ones.

    Returns
    -------
    Dataset
        Of the same type as ``ds``.
    """
    pd = ds.point_data if point_data is None else point_data
    cd = ds.cell_data if cell_data is None else cell_data
    if isinstance(ds, PointCloud):
        return ds.replace(point_data=pd)
    if isinstance(ds, TriangleMesh):
        return ds.replace(point_data=pd, cell_data=cd)
    if isinstance(ds, ImageData):
        return ds.replace(point_data=pd, cell_data=cd)
    if isinstance(ds, RectilinearGrid):
        return RectilinearGrid(*ds.coords, point_data=pd, cell_data=cd, times=ds.times)
    if isinstance(ds, StructuredGrid):
        return StructuredGrid(ds.grid_points, point_data=pd, cell_data=cd, times=ds.times)
    if isinstance(ds, UnstructuredGrid):
        return UnstructuredGrid(ds.points, ds.cell_types, ds.connectivity, ds.offsets, pd, cd)
    raise DatasetError(f"cannot attach attributes to a {type(ds).__name__}")

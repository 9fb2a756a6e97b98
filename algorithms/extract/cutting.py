"""Cutting (Telea, *Data Visualization*, ch. 8): bricks (VOI), axis slices, implicit-function cuts,
plus the helpers that turn their results into drawable geometry.

Every function returns a new dataset; none modifies its input. Long ones take ``progress`` /
``cancel`` (see :mod:`algorithms.progress`).

Index conventions: grid arrays are ``a[i, j, k]`` (i along x); index extents are inclusive. A brick's
arrays are strided views of the source's read-only arrays (no copy, see :func:`extract_brick`).
"""
from __future__ import annotations

from typing import Callable, Mapping, Sequence

import numpy as np

from ..core.attributes import flat_cell_data, flat_point_data, point_to_cell, time_step
from ..core.cells import CUBE_EDGES, boundary_faces, compact, grid_triangles, polygon_triangles
from ..core.datasets import (
    CellType,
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
from ..core.progress import Stepper, report
from ..core.validate import finite_number, integer
from ..core.validate import time_index as check_time_index
from .contour import contour

__all__ = [
    "brick_indices",
    "extract_brick",
    "slice_axis",
    "slice_axes",
    "point_to_cell",
    "grid_surface",
    "brick_outline",
    "outer_faces",
    "cut",
    "evaluate_implicit",
]

_AXES = {"x": 0, "y": 1, "z": 2, "i": 0, "j": 1, "k": 2, 0: 0, 1: 1, 2: 2}


# ----------------------------------------------------------------------------- brick / VOI


def _extent(name: str, ext, n: int, clamp: bool) -> tuple[int, int]:
    if ext is None:
        return 0, n - 1
    try:
        lo, hi = (integer("extent", e) for e in ext)
    except (TypeError, ValueError):
        raise DatasetError(f"extract_brick: extent {name} must be a pair (lo, hi) of integers, got {ext!r}") from None
    if lo > hi:
        raise DatasetError(f"extract_brick: extent {name}=({lo}, {hi}) is inverted (lo > hi)")
    if clamp:
        lo, hi = max(lo, 0), min(hi, n - 1)
        if lo > hi:
            raise DatasetError(f"extract_brick: extent {name} lies outside [0, {n - 1}]")
    elif lo < 0 or hi > n - 1:
        raise DatasetError(f"extract_brick: extent {name}=({lo}, {hi}) out of range [0, {n - 1}]")
    return lo, hi


def _strides(stride, dims) -> tuple[int, int, int]:
    """Per-axis strides, each an integer >= 1; strides beyond an axis's size act as its size (one point)."""
    try:
        s = (stride,) * 3 if np.isscalar(stride) else tuple(stride)
        s = tuple(integer("stride", v) for v in s)
    except (TypeError, ValueError):     # DatasetError is a ValueError
        s = ()
    if len(s) != 3 or any(v < 1 for v in s):
        raise DatasetError(f"extract_brick: stride must be a positive integer or three of them, got {stride!r}")
    return tuple(min(v, max(int(n), 1)) for v, n in zip(s, dims))


def brick_indices(dims, i=None, j=None, k=None, stride=1, *, clamp: bool = False
                  ) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The point and cell indices per axis of a brick (VOI) of a grid of ``dims`` points; see
    :func:`extract_brick` for the rules.

    Parameters
    ----------
    dims : (3,) ints
        Grid points per axis.
    i, j, k : (lo, hi) pairs of ints, optional
        Inclusive index extents; None is the whole axis.
    stride : int or (3,) ints
        Keep every ``stride``-th point from the low end.
    clamp : bool
        Clamp out-of-range extents instead of refusing them.

    Returns
    -------
    points : list of 3 int arrays
        Point indices kept along x, y, z (lengths: the brick's dims).
    cells : list of 3 int arrays
        Source cell index along x, y, z of each output cell.
    """
    dims = tuple(int(d) for d in dims)
    st = _strides(stride, dims)
    exts = [_extent(nm, e, n, clamp) for nm, e, n in zip("ijk", (i, j, k), dims)]
    pidx = [np.arange(lo, hi + 1, s) for (lo, hi), s in zip(exts, st)]
    ncell = tuple(max(d - 1, 1) for d in dims)
    cidx = []
    for ax, p in enumerate(pidx):
        if len(p) > 1:
            cidx.append(p[:-1])
        else:
            cidx.append(np.array([min(int(p[0]), ncell[ax] - 1)]))
    return pidx, cidx


def _brick_slices(pidx: Sequence[np.ndarray], cidx: Sequence[np.ndarray]) -> tuple[tuple, tuple]:
    """The point and cell index arrays of :func:`brick_indices` as strided slices (each is an arithmetic
    progression), so that indexing makes views."""
    ps, cs = [], []
    for p, c in zip(pidx, cidx):
        step = int(p[1] - p[0]) if len(p) > 1 else 1
        ps.append(slice(int(p[0]), int(p[-1]) + 1, step))
        cs.append(slice(int(c[0]), int(c[-1]) + 1, step))
    return tuple(ps), tuple(cs)


def extract_brick(grid: Grid, i=None, j=None, k=None, stride=1, *, clamp: bool = False, copy: bool = False) -> Grid:
    """The sub-grid of points ``i0..i1 × j0..j1 × k0..k1`` (inclusive; ``None`` = the whole axis),
    keeping every ``stride``-th point from the low end (``i1`` itself is kept only when
    ``(i1 - i0) % stride == 0``, as in VTK's extract-VOI).

    Same type and dimensionality out. ImageData: origin moves to point (i0, j0, k0), spacing is
    multiplied by the stride. Point attributes: the sampled points. Cell attributes: output cell
    ``a`` along an axis spans source points ``idx[a] .. idx[a+1]`` and takes the value of the first
    source cell of that span (cell ``idx[a]``); with stride 1 this is exactly the sub-block of cells
    ``i0 .. i1-1``. An axis reduced to one point keeps the cell layer ``min(i0, ncells-1)``.
    The time axis (if any) is kept whole. Out-of-range extents raise ``DatasetError`` unless
    ``clamp=True``; inverted extents always raise. The index arrays: :func:`brick_indices`.

    The brick's arrays (attributes, rectilinear coordinates, curvilinear nodes) are strided *views* of the
    source's read-only arrays: nothing is copied, whatever the extent and stride. A view keeps the whole
    source array alive; ``copy=True`` gives the brick arrays of its own (same memory order as the source's).

    Parameters
    ----------
    grid : Grid
    i, j, k : (lo, hi) pairs of ints, optional
        Inclusive point-index extents per axis; None is the whole axis.
    stride : int or (3,) ints
        Keep every ``stride``-th point.
    clamp : bool
        Clamp out-of-range extents to the grid instead of refusing them.
    copy : bool
        Copy the brick's arrays instead of viewing the source's.

    Returns
    -------
    Grid
        Of the same type, dims ``(len(points_x), len(points_y), len(points_z))``.
    """
    if not isinstance(grid, Grid):
        raise DatasetError("extract_brick: needs ImageData, RectilinearGrid or StructuredGrid, "
                           f"got {type(grid).__name__}")
    pidx, cidx = brick_indices(grid.dims, i, j, k, stride, clamp=clamp)
    st = _strides(stride, grid.dims)
    psl, csl = _brick_slices(pidx, cidx)
    take = (lambda a: np.array(a, order="K")) if copy else (lambda a: a)
    pd = {nm: take(a[psl]) for nm, a in grid.point_data.items()}
    cd = {nm: take(a[csl]) for nm, a in grid.cell_data.items()}
    if isinstance(grid, ImageData):
        origin = grid.origin + np.array([p[0] for p in pidx]) * grid.spacing
        return ImageData(tuple(len(p) for p in pidx), origin, grid.spacing * np.array(st), pd, cd, grid.times)
    if isinstance(grid, RectilinearGrid):
        return RectilinearGrid(*(take(grid.coords[a][psl[a]]) for a in range(3)), pd, cd, grid.times)
    return StructuredGrid(take(grid.grid_points[psl]), pd, cd, grid.times)


def _same_grid(grid, pidx, pd, cd, st=(1, 1, 1), times=None):
    if isinstance(grid, ImageData):
        origin = grid.origin + np.array([p[0] for p in pidx]) * grid.spacing
        return ImageData(tuple(len(p) for p in pidx), origin, grid.spacing * np.array(st), pd, cd, times)
    if isinstance(grid, RectilinearGrid):
        return RectilinearGrid(*(grid.coords[a][pidx[a]] for a in range(3)), pd, cd, times)
    return StructuredGrid(grid.grid_points[np.ix_(*pidx)], pd, cd, times)


# ----------------------------------------------------------------------------- slicing


def _index_for(spec, n: int, axis: str) -> int:
    if spec is None or (isinstance(spec, str) and spec == "middle"):
        return (n - 1) // 2
    if isinstance(spec, (bool, np.bool_)):
        raise DatasetError(f"slice: index for axis {axis!r} must be an integer or 'middle', got {spec!r}")
    try:
        v = int(spec)
    except (TypeError, ValueError):
        raise DatasetError(f"slice: index for axis {axis!r} must be an integer or 'middle', got {spec!r}") from None
    if v != spec and not isinstance(spec, str):
        raise DatasetError(f"slice: index for axis {axis!r} must be an integer, got {spec!r}")
    if not 0 <= v < n:
        raise DatasetError(f"slice: index {v} on axis {axis!r} out of range [0, {n - 1}]")
    return v


def slice_axes(grid: Grid, indices: Mapping[str, int | str | None]) -> Grid:
    """Fix one or more axes (``'x'``/``'y'``/``'z'`` point index, ``'t'`` time step; value an int or
    ``'middle'``): each fixed spatial axis leaves a grid with that dim = 1 (d → d−1; two axes → a
    curve), a fixed ``'t'`` leaves one time step (no time axis).

    Point attributes are copied. Cell attributes of the result are made from its point attributes
    (point → cell averaging, same names); a source cell attribute whose name is not a point
    attribute keeps the source cell layer next to the slice (index ``min(c, ncells-1)``).

    Parameters
    ----------
    grid : Grid
    indices : mapping axis -> index
        Keys ``'x'``, ``'y'``, ``'z'`` (or ``'i'``, ``'j'``, ``'k'``, 0, 1, 2) and ``'t'``; values a point
        (time step) index or ``'middle'``.

    Returns
    -------
    Grid
        Of the same type; every fixed spatial axis has dim 1.
    """
    if not isinstance(grid, Grid):
        raise DatasetError(f"slice: needs a structured grid, got {type(grid).__name__}")
    if not isinstance(indices, Mapping):
        raise DatasetError(f"slice: indices must be a mapping axis -> index such as {{'z': 3}}, got {indices!r}")
    if not indices:
        raise DatasetError("slice: give at least one axis")
    ext: list = [None, None, None]
    tsel = None
    for key, spec in indices.items():
        key_l = key.lower() if isinstance(key, str) else key
        if key_l == "t":
            if grid.times is None:
                raise DatasetError("slice: the grid has no time axis")
            tsel = _index_for(spec, grid.n_times, "t")
            continue
        if key_l not in _AXES:
            raise DatasetError(f"slice: unknown axis {key!r} (use x, y, z or t)")
        ax = _AXES[key_l]
        if ext[ax] is not None:
            raise DatasetError(f"slice: axis {'xyz'[ax]!r} given twice (keys {list(indices)})")
        c = _index_for(spec, grid.dims[ax], "xyz"[ax])
        ext[ax] = (c, c)
    out = extract_brick(grid, *ext)
    pd = dict(out.point_data)
    cd_src = dict(out.cell_data)
    times = out.times
    if tsel is not None:
        pd = {nm: time_step(out, a, tsel) for nm, a in pd.items()}
        cd_src = {nm: time_step(out, a, tsel) for nm, a in cd_src.items()}
        times = None
    tmp = _same_grid(out, [np.arange(d) for d in out.dims], pd, {}, times=times)
    cd = {nm: point_to_cell(tmp, a) for nm, a in pd.items()}
    for nm, a in cd_src.items():
        cd.setdefault(nm, a)
    return _same_grid(out, [np.arange(d) for d in out.dims], pd, cd, times=times)


def slice_axis(grid: Grid, axis: str = "z", index: int | str = "middle") -> Grid:
    """One axis slice (see :func:`slice_axes`).

    Parameters
    ----------
    grid : Grid
    axis : str
        ``'x'``, ``'y'``, ``'z'`` or ``'t'``.
    index : int or 'middle'
        ``'middle'`` takes ``(n - 1) // 2``.

    Returns
    -------
    Grid
    """
    return slice_axes(grid, {axis: index})


# ----------------------------------------------------------------------------- drawable geometry


def grid_surface(grid: Grid, *, time_index: int | None = None) -> TriangleMesh:
    """A grid with exactly one dim == 1 (a slice, or one face of a brick) as a TriangleMesh over its
    points (two triangles per cell, :func:`~splatview.algorithms.core.cells.grid_triangles`).

    Parameters
    ----------
    grid : Grid
        Exactly one dim of size 1.
    time_index : int, optional
        Time step of time-dependent attributes (default 0).

    Returns
    -------
    TriangleMesh
        ``n_points`` = the grid's; point attributes copied (flat, x fastest), each cell attribute copied
        onto the cell's two triangles (2Q faces for Q cells).
    """
    if not isinstance(grid, Grid):
        raise DatasetError(f"grid_surface: needs a structured grid, got {type(grid).__name__}")
    faces, tri_cell = grid_triangles(grid.dims)
    time_index = check_time_index(grid, time_index, "grid_surface")
    pd = flat_point_data(grid, time_index)
    cd = {nm: v[tri_cell] for nm, v in flat_cell_data(grid, time_index).items()}
    return TriangleMesh(grid.points, faces, point_data=pd, cell_data=cd)


def brick_outline(grid: Grid, i=None, j=None, k=None) -> UnstructuredGrid:
    """The wireframe of a grid's index extent (default: the whole grid): the 12 box edges as line
    cells (ImageData / RectilinearGrid: 8 corner points, 12 segments; StructuredGrid: each edge is
    the polyline through the grid points along it).

    Parameters
    ----------
    grid : Grid
    i, j, k : (lo, hi) pairs of ints, optional
        Inclusive index extents; None is the whole axis.

    Returns
    -------
    UnstructuredGrid
        Line cells, no attributes.
    """
    if not isinstance(grid, Grid):
        raise DatasetError(f"brick_outline: needs a structured grid, got {type(grid).__name__}")
    exts = [_extent(nm, e, n, False) for nm, e, n in zip("ijk", (i, j, k), grid.dims)]
    corners = np.array([[exts[0][c & 1], exts[1][(c >> 1) & 1], exts[2][(c >> 2) & 1]] for c in range(8)])
    if not isinstance(grid, StructuredGrid):
        coords = [grid.axis_coords(a) for a in range(3)]
        pts = np.array([[coords[a][corners[c, a]] for a in range(3)] for c in range(8)])
        return UnstructuredGrid.from_cells(pts, {"line": CUBE_EDGES.copy()})
    pts, lines = [], []
    off = 0
    for a, b in CUBE_EDGES:
        ca, cb = corners[a], corners[b]
        ax = int(np.flatnonzero(ca != cb)[0]) if np.any(ca != cb) else 0
        steps = np.arange(ca[ax], cb[ax] + 1)
        idx = np.repeat(ca[None, :], len(steps), axis=0)
        idx[:, ax] = steps
        pts.append(grid.grid_points[idx[:, 0], idx[:, 1], idx[:, 2]])
        n = len(steps)
        if n > 1:
            lines.append(np.stack([np.arange(n - 1), np.arange(1, n)], axis=1) + off)
        off += n
    segs = np.concatenate(lines) if lines else np.zeros((0, 2))
    return UnstructuredGrid.from_cells(np.concatenate(pts), {"line": segs})


def outer_faces(ug: UnstructuredGrid) -> TriangleMesh:
    """The boundary of the volume cells of ``ug``: faces of hexahedra / tetrahedra used by exactly one
    cell, as a TriangleMesh (quads split in two), outward oriented for positively oriented cells;
    triangle, quad and polygon cells (triangulated) are boundary by themselves. Point attributes are
    copied (points are compacted), each face carries its cell's attributes and ``source_cell``. The array-level half:
    :func:`~splatview.algorithms.core.cells.boundary_faces`.

    Parameters
    ----------
    ug : UnstructuredGrid

    Returns
    -------
    TriangleMesh
        The boundary triangles; cell data ``source_cell`` (F,) int64.
    """
    if not isinstance(ug, UnstructuredGrid):
        raise DatasetError(f"outer_faces: needs an UnstructuredGrid, got {type(ug).__name__}")
    blocks = {ct: ug.cells_of_type(ct) for ct in (CellType.HEXAHEDRON, CellType.TETRA, CellType.TRIANGLE,
                                                   CellType.QUAD)}
    pids, poff, pconn = ug.polygons()
    if len(pids):                              # polygons are boundary by themselves, triangulated
        ptris, powner = polygon_triangles(ug.points, poff, pconn)
        tid, tconn = blocks[CellType.TRIANGLE]
        blocks[CellType.TRIANGLE] = (np.concatenate([tid, pids[powner]]), np.concatenate([tconn, ptris]))
    faces, own = boundary_faces(blocks, ug.n_points)
    used, faces = compact(faces)
    pd = {nm: a[used] for nm, a in ug.point_data.items()}
    cd = {nm: a[own] for nm, a in ug.cell_data.items()}
    cd["source_cell"] = own
    return TriangleMesh(ug.points[used], faces, point_data=pd, cell_data=cd)


# ----------------------------------------------------------------------------- implicit cuts


def evaluate_implicit(dataset, phi: Callable) -> np.ndarray:
    """φ on the points of ``dataset``; ImageData / RectilinearGrid are evaluated from their axis vectors
    when φ supports it (:meth:`ImplicitFunction.on_axes`).

    Parameters
    ----------
    dataset : Dataset
    phi : callable (N, 3) -> (N,)
        The implicit function.

    Returns
    -------
    numpy.ndarray
        float64, grid-shaped (nx, ny, nz) for grids, flat (N,) otherwise.
    """
    if isinstance(dataset, (ImageData, RectilinearGrid)) and hasattr(phi, "on_axes"):
        return phi.on_axes(*(dataset.axis_coords(a) for a in range(3)))
    vals = np.asarray(phi(np.asarray(dataset.points, np.float64)), np.float64).reshape(-1)
    if len(vals) != dataset.n_points:
        raise DatasetError(f"cut: the implicit function returned {len(vals)} values for {dataset.n_points} points")
    if isinstance(dataset, Grid):
        return vals.reshape(dataset.dims, order="F")
    return vals


def cut(dataset: Dataset, phi: Callable, *, value: float = 0.0, time_index: int | None = None, progress=None,
        cancel=None) -> TriangleMesh | UnstructuredGrid:
    """Cut ``dataset`` with the implicit function ``phi`` (any callable (N,3) → (N,)): evaluate φ on
    the source points and contour φ = ``value``, resampling every source point attribute onto the
    cut by linear interpolation along the crossed edges (cell attributes: copied from the cut cell,
    plus ``source_cell``).

    * ImageData / RectilinearGrid / StructuredGrid → TriangleMesh (marching cubes)
    * UnstructuredGrid with tetra / hexahedra → TriangleMesh (marching hexahedra and tetrahedra)
    * UnstructuredGrid with only triangles / quads, TriangleMesh → UnstructuredGrid of line cells
      (marching triangles)

    The array-level halves: ``phi(points)`` and :func:`~.contour.marching_cubes`,
    :func:`~.contour.marching_hexahedra`, :func:`~.contour.marching_tetrahedra`, :func:`~.contour.marching_triangles`.

    Parameters
    ----------
    dataset : Grid, UnstructuredGrid or TriangleMesh
    phi : callable (N, 3) -> (N,)
        The implicit function, e.g. :class:`~.implicit.Plane`; finite on every point.
    value : float
        Cut at φ = ``value``.
    time_index : int, optional
        Time step of a time-dependent grid's attributes (default 0).
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    TriangleMesh or UnstructuredGrid
        See :func:`~.contour.contour`; the resampled attributes include every source point attribute.
    """
    if isinstance(dataset, PointCloud):
        raise DatasetError("cut: a PointCloud has no cells to cut; use probe or select_points instead")
    if not callable(phi):
        raise DatasetError(f"cut: phi must be a callable (N,3) -> (N,), e.g. implicit.Plane(0, 0, 1, 0), got {phi!r}")
    value = finite_number("cut: value", value)
    time_index = check_time_index(dataset, time_index, "cut")
    report(progress, cancel, 0.0, "evaluating the implicit function")
    vals = evaluate_implicit(dataset, phi)
    bad = ~np.isfinite(vals)
    if bad.any():
        raise DatasetError(f"cut: the implicit function {phi!r} is NaN or infinite at {int(bad.sum())} of "
                           f"{vals.size} points; φ must be finite everywhere on the data")
    report(progress, cancel, 0.2, "contouring")
    sub = Stepper(progress, cancel, 0.2, 1.0)
    return contour(dataset, vals, value, time_index=time_index, progress=sub, cancel=cancel, who="cut")

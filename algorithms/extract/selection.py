"""Selection (Telea, *Data Visualization*, ch. 8): keep the points or cells whose data meet a
criterion, and nonlocal selection by connected components.

* :func:`select_points` — predicate on a point scalar (≥, ≤, range, ≈ within a tolerance) → PointCloud
* :func:`select_by_gradient` — gradient magnitude of a grid scalar ≥ a threshold → PointCloud
* :func:`select_cells` — one-vertex (``any``), all-vertex (``all``) or cell-center (``center``)
  criterion → UnstructuredGrid (grids, unstructured grids) or TriangleMesh (meshes)
* :func:`connected_components` — components of a cell selection (vertex / edge / face connectivity),
  or of a boolean mask on an ImageData (6 / 18 / 26 neighbours)

Every output carries all attributes of what it keeps, plus an index map back to the source
(``source_index`` for points, ``source_cell`` for cells). Maps compose: selecting from a result that
already has one (a selection of a selection, components of a cell selection) maps back to the first
source, not to the intermediate. Nothing modifies its input.

No per-cell Python work: on structured grids the corner test is separable (one vectorized pass per
axis) and the kept hexahedra are built by index arithmetic in one numba pass
(:func:`~splatview.algorithms.core.cells.select_grid_cells`); on unstructured grids the cell test runs
over the flat connectivity and the kept cells are one gather
(:func:`~splatview.algorithms.core.cells.subset_connectivity`); components of cells are a union-find
(:func:`~splatview.algorithms.core.cells.cell_components`).

NaN values never satisfy a criterion (every comparison with NaN is false): a NaN point is not
selected, a cell with a NaN vertex fails ``'all'`` and ``'center'`` and passes ``'any'`` only through
its other vertices. Thresholds themselves must be numbers and not NaN (±inf is allowed).
"""
from __future__ import annotations

import numpy as np
from numba import njit
from scipy import ndimage

from ..core.attributes import cell_centers, composed_index, flat_point_data, time_step, with_attributes
from ..core.cells import cell_components, compact, grid_cells, select_grid_cells, subset_connectivity
from ..core.datasets import (
    CellType,
    Dataset,
    DatasetError,
    Grid,
    ImageData,
    PointCloud,
    RectilinearGrid,
    TriangleMesh,
    UnstructuredGrid,
)
from ..core.progress import report
from ..core.validate import threshold, vector
from ..core.validate import time_index as check_time_index

__all__ = [
    "point_mask",
    "select_points",
    "gradient_magnitude",
    "select_by_gradient",
    "cell_mask",
    "select_cells",
    "grid_cell_connectivity",
    "subset_cells",
    "connected_components",
]


# ----------------------------------------------------------------------------- helpers


def _threshold(who: str, name: str, v):
    return threshold(f"{who}: {name}", v)


def _scalar(ds, scalar, time_index):
    name = scalar or ds.default_scalar()
    kind, a = ds.attribute(name)
    a = time_step(ds, a, time_index)
    spatial = 3 if isinstance(ds, Grid) else 1
    if a.ndim != spatial:
        raise DatasetError(f"{type(ds).__name__}: attribute {name!r} has {a.shape[-1]} components; "
                           "selection needs a scalar")
    return name, kind, a


def _in_range(v: np.ndarray, lo, hi) -> np.ndarray:
    m = np.ones(v.shape, bool)
    if lo is not None:
        m &= v >= lo
    if hi is not None:
        m &= v <= hi
    return m


def _points_out(ds, idx: np.ndarray, time_index=None, extra: dict | None = None) -> PointCloud:
    idx = np.asarray(idx, np.int64)
    if isinstance(ds, PointCloud):
        pc = ds.subset(idx)
        return pc.replace(point_data={**pc.point_data, **(extra or {}),
                                      "source_index": composed_index(ds.point_data, "source_index", idx)})
    pd = {k: v[idx] for k, v in flat_point_data(ds, time_index).items()}
    pd.update(extra or {})
    pd["source_index"] = composed_index(ds.point_data, "source_index", idx) if not isinstance(ds, Grid) else idx
    return PointCloud(ds.points[idx], point_data=pd)


# ----------------------------------------------------------------------------- point selection


def point_mask(values: np.ndarray, op: str = ">=", value: float | None = None, *, lo: float | None = None,
               hi: float | None = None, tol: float | None = None) -> np.ndarray:
    """Which values satisfy a criterion (the array-level half of :func:`select_points`); NaN satisfies
    none.

    Parameters
    ----------
    values : (N,) array
    op : {'>=', '<=', 'range', 'approx'}
        ``v >= value``, ``v <= value``, ``lo <= v <= hi`` (either bound may be None) or
        ``|v - value| <= tol``.
    value, lo, hi, tol : float, optional
        The thresholds ``op`` needs (numbers, not NaN).

    Returns
    -------
    (N,) bool
    """
    v = np.asarray(values)
    value = _threshold("select_points", "value", value)
    lo = _threshold("select_points", "lo", lo)
    hi = _threshold("select_points", "hi", hi)
    tol = _threshold("select_points", "tol", tol)
    if op in (">=", "ge", "min"):
        if value is None:
            raise DatasetError("select_points: op '>=' needs value")
        return v >= value
    if op in ("<=", "le", "max"):
        if value is None:
            raise DatasetError("select_points: op '<=' needs value")
        return v <= value
    if op == "range":
        if lo is None and hi is None:
            raise DatasetError("select_points: op 'range' needs lo and/or hi")
        if lo is not None and hi is not None and lo > hi:
            raise DatasetError(f"select_points: empty range lo={lo} > hi={hi}")
        return _in_range(v, lo, hi)
    if op in ("approx", "~", "≈"):
        if value is None or tol is None or tol < 0:
            raise DatasetError("select_points: op 'approx' needs value and tol >= 0")
        return np.abs(v.astype(np.float64) - value) <= tol
    raise DatasetError(f"select_points: unknown op {op!r} (use '>=', '<=', 'range', 'approx')")


def select_points(dataset, scalar: str | None = None, op: str = ">=", value: float | None = None, *,
                  lo: float | None = None, hi: float | None = None, tol: float | None = None,
                  time_index: int | None = None, progress=None, cancel=None) -> PointCloud:
    """The points whose point scalar satisfies ``op``: ``'>='`` / ``'<='`` against ``value``,
    ``'range'`` (``lo <= v <= hi``; either bound may be None), ``'approx'`` (``|v - value| <= tol``).
    The array-level half: :func:`point_mask`.

    Parameters
    ----------
    dataset : Dataset
    scalar : str, optional
        A 1-component point attribute; default the dataset's only scalar.
    op : {'>=', '<=', 'range', 'approx'}
    value, lo, hi, tol : float, optional
        The thresholds ``op`` needs.
    time_index : int, optional
        Time step of a time-dependent grid (default 0).
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    PointCloud
        The selected points with every point attribute and ``source_index`` (K,) int64, the index map
        back to the source's points (composed with the source's own ``source_index``).
    """
    value = _threshold("select_points", "value", value)
    lo = _threshold("select_points", "lo", lo)
    hi = _threshold("select_points", "hi", hi)
    tol = _threshold("select_points", "tol", tol)
    time_index = check_time_index(dataset, time_index, "select_points")
    report(progress, cancel, 0.0, "selecting points")
    name, kind, a = _scalar(dataset, scalar, time_index)
    if kind != "point":
        raise DatasetError(f"select_points: {name!r} is a cell attribute; use select_cells")
    v = dataset.flat(a) if isinstance(dataset, Grid) else a
    m = point_mask(v, op, value, lo=lo, hi=hi, tol=tol)
    out = _points_out(dataset, np.flatnonzero(m), time_index)
    report(progress, cancel, 1.0, "selection done")
    return out


def gradient_magnitude(values: np.ndarray, spacing) -> np.ndarray:
    """``|∇f|`` of a grid scalar by central differences (one-sided at the borders, ``np.gradient``);
    axes of one point contribute nothing.

    Parameters
    ----------
    values : (nx, ny, nz) array
    spacing : three floats or three 1-D arrays
        Per axis the uniform spacing or the point coordinates (lengths nx, ny, nz).

    Returns
    -------
    (nx, ny, nz) float64
    """
    a = np.asarray(values).astype(np.float64)
    g2 = np.zeros(a.shape)
    for ax in range(3):
        if a.shape[ax] < 2:
            continue
        g = np.gradient(a, spacing[ax], axis=ax)
        g2 += g * g
    return np.sqrt(g2)


def select_by_gradient(grid: Grid, scalar: str | None = None, min_magnitude: float = 0.0, *,
                       time_index: int | None = None, progress=None, cancel=None) -> PointCloud:
    """Points of an ImageData / RectilinearGrid where ``|∇f| >= min_magnitude`` (central differences
    in world units, ``np.gradient`` with the grid spacing; one-sided at the borders). The output
    PointCloud carries every point attribute, ``gradient_magnitude`` and ``source_index``. The
    array-level half: :func:`gradient_magnitude`.

    Parameters
    ----------
    grid : ImageData or RectilinearGrid
    scalar : str, optional
        A 1-component point attribute; default the grid's only scalar.
    min_magnitude : float
        Threshold in attribute units per world unit.
    time_index : int, optional
        Time step of a time-dependent grid (default 0).
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    PointCloud
        The selected points; ``gradient_magnitude`` (K,) float32 and ``source_index`` (K,) int64 (flat
        grid point ids, x fastest) among their point attributes.
    """
    if not isinstance(grid, (ImageData, RectilinearGrid)):
        raise DatasetError(f"select_by_gradient: needs ImageData or RectilinearGrid, got {type(grid).__name__}")
    min_magnitude = _threshold("select_by_gradient", "min_magnitude", min_magnitude)
    if min_magnitude is None:
        raise DatasetError("select_by_gradient: min_magnitude must be a number, got None")
    time_index = check_time_index(grid, time_index, "select_by_gradient")
    report(progress, cancel, 0.0, "computing the gradient")
    name, kind, a = _scalar(grid, scalar, time_index)
    if kind != "point":
        raise DatasetError(f"select_by_gradient: {name!r} is a cell attribute")
    spacing = [float(grid.spacing[ax]) if isinstance(grid, ImageData) else grid.coords[ax] for ax in range(3)]
    mag = gradient_magnitude(a, spacing)
    report(progress, cancel, 0.8, "selecting points")
    flat = mag.reshape(-1, order="F")
    idx = np.flatnonzero(flat >= min_magnitude)
    return _points_out(grid, idx, time_index, {"gradient_magnitude": flat[idx].astype(np.float32)})


# ----------------------------------------------------------------------------- cell selection

def grid_cell_connectivity(grid: Grid, cell_ids: np.ndarray | None = None) -> tuple[str, np.ndarray]:
    """The grid's cells as explicit cells (:func:`~splatview.algorithms.core.cells.grid_cells`).

    Parameters
    ----------
    grid : Grid
    cell_ids : (M,) int array, optional
        Flat cell ids (x fastest); default every cell.

    Returns
    -------
    kind : str
        VTK type name: ``"hexahedron"`` for 3-D grids, ``"quad"`` for 2-D, ``"line"`` for 1-D.
    connectivity : (M, 8 | 4 | 2) int64
        Flat point ids of each cell's corners (VTK order).
    """
    return grid_cells(grid.dims, cell_ids)


def _corner_reduce(a: np.ndarray, op) -> np.ndarray:
    """Per cell, ``op`` over its corners' values of a point array (nx, ny, nz): separable, one pass per
    axis of more than one point (``a[:-1] op a[1:]``), so 3 vectorized passes instead of 7 over the
    cells. Returns the flat cell array, x fastest."""
    for ax in range(3):
        if a.shape[ax] > 1:
            lo = [slice(None)] * 3
            hi = [slice(None)] * 3
            lo[ax], hi[ax] = slice(None, -1), slice(1, None)
            a = op(a[tuple(lo)], a[tuple(hi)])
    return a.reshape(-1, order="F")


def _check_criterion(criterion):
    if criterion not in ("any", "all", "center"):
        raise DatasetError(f"select_cells: criterion must be 'any', 'all' or 'center', got {criterion!r}")


def _cell_mask_grid(grid, kind, a, lo, hi, criterion):
    if kind == "cell":
        return _in_range(grid.flat(a), lo, hi)
    if criterion == "center":
        n = 2 ** sum(d > 1 for d in grid.dims)
        return _in_range(_corner_reduce(a.astype(np.float64), np.add) / n, lo, hi)
    return _corner_reduce(_in_range(a, lo, hi), np.logical_and if criterion == "all" else np.logical_or)


def cell_mask(point_values: np.ndarray, connectivity: np.ndarray, lo: float | None = None, hi: float | None = None,
              criterion: str = "any") -> np.ndarray:
    """Which cells pass a range test on a point scalar (the array-level half of :func:`select_cells`).

    Parameters
    ----------
    point_values : (N,) array
    connectivity : (M, npts) int array
        Cells of one type.
    lo, hi : float, optional
        Inclusive range; a missing bound is open.
    criterion : {'any', 'all', 'center'}
        At least one vertex in range, every vertex, or the mean of the vertices.

    Returns
    -------
    (M,) bool
    """
    _check_criterion(criterion)
    a = np.asarray(point_values)
    conn = np.asarray(connectivity)
    if criterion == "center":
        return _in_range(a[conn].astype(np.float64).mean(axis=1), lo, hi)
    inr = _in_range(a, lo, hi)[conn]
    return inr.any(axis=1) if criterion == "any" else inr.all(axis=1)


@njit(cache=True, nogil=True)
def _run_test(conn, offsets, inr, want_all, out):
    """Per cell of a flat cell array: any / all of its points set in ``inr``."""
    for c in range(offsets.shape[0] - 1):
        r = want_all
        for s in range(offsets[c], offsets[c + 1]):
            if inr[conn[s]] != want_all:
                r = not want_all
                break
        out[c] = r


@njit(cache=True, nogil=True)
def _run_mean(conn, offsets, a, out):
    """Per cell of a flat cell array: the mean of its point values in float64."""
    for c in range(offsets.shape[0] - 1):
        s = 0.0
        for q in range(offsets[c], offsets[c + 1]):
            s += np.float64(a[conn[q]])
        out[c] = s / max(offsets[c + 1] - offsets[c], 1)


def _cell_mask_cells(ds, kind, a, lo, hi, criterion):
    if kind == "cell":
        return _in_range(a, lo, hi)
    if isinstance(ds, TriangleMesh):
        return cell_mask(a, ds.faces, lo, hi, criterion)
    out = np.empty(ds.n_cells, np.float64 if criterion == "center" else bool)
    if criterion == "center":
        _run_mean(ds.connectivity, ds.offsets, a, out)
        return _in_range(out, lo, hi)
    _run_test(ds.connectivity, ds.offsets, _in_range(a, lo, hi), criterion == "all", out)
    return out


def subset_cells(ds: TriangleMesh | UnstructuredGrid, cell_ids: np.ndarray,
                 extra_cell_data: dict | None = None) -> TriangleMesh | UnstructuredGrid:
    """The cells ``cell_ids`` of a TriangleMesh / UnstructuredGrid.

    Parameters
    ----------
    ds : TriangleMesh or UnstructuredGrid
    cell_ids : (K,) int array
        The cells to keep, in output order.
    extra_cell_data : mapping name -> (K,) array, optional
        More cell attributes for the output.

    Returns
    -------
    TriangleMesh or UnstructuredGrid
        Of the type of ``ds``; points compacted, attributes kept, ``source_cell`` (K,) int64 added
        (composed with the input's own ``source_cell`` when it has one) unless ``extra_cell_data`` has
        it.
    """
    ids = np.asarray(cell_ids, np.int64)
    extra = {"source_cell": composed_index(ds.cell_data, "source_cell", ids), **(extra_cell_data or {})}
    if isinstance(ds, TriangleMesh):
        used, faces = compact(ds.faces[ids])
        return TriangleMesh(ds.points[used], faces,
                            normals=None if ds.normals is None else ds.normals[used],
                            colors=None if ds.colors is None else ds.colors[used],
                            point_data={k: v[used] for k, v in ds.point_data.items()},
                            cell_data={**{k: v[ids] for k, v in ds.cell_data.items()}, **extra})
    if isinstance(ds, UnstructuredGrid):
        conn, new_off, used = subset_connectivity(ds.connectivity, ds.offsets, ids, ds.n_points)
        return UnstructuredGrid(ds.points[used], ds.cell_types[ids], conn, new_off,
                                {k: v[used] for k, v in ds.point_data.items()},
                                {**{k: v[ids] for k, v in ds.cell_data.items()}, **extra})
    raise DatasetError(f"cannot take cells of a {type(ds).__name__}")


@njit(cache=True, nogil=True)
def _axis_points(used, x, y, z):
    nx, ny = x.shape[0], y.shape[0]
    out = np.empty((used.shape[0], 3), np.float32)
    for u in range(used.shape[0]):
        p = used[u]
        out[u, 0] = x[p % nx]
        r = p // nx
        out[u, 1] = y[r % ny]
        out[u, 2] = z[r // ny]
    return out


def _grid_points(grid: Grid, used: np.ndarray) -> np.ndarray:
    """Positions (U, 3) float32 of the flat grid points ``used`` (x fastest), without making all points."""
    if isinstance(grid, (ImageData, RectilinearGrid)):
        return _axis_points(used, *(np.ascontiguousarray(grid.axis_coords(ax), np.float64) for ax in range(3)))
    nx, ny, _ = grid.dims
    return grid.grid_points[used % nx, (used // nx) % ny, used // (nx * ny)].astype(np.float32)


def _gather(a: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``a`` (nx, ny, nz[, C]) flattened x fastest, at ``idx``: no flattening copy of a C-ordered or strided
    array."""
    if a.flags.f_contiguous:
        return a.reshape((-1,) + a.shape[3:], order="F")[idx]
    nx, ny, _ = a.shape[:3]
    return a[idx % nx, (idx // nx) % ny, idx // (nx * ny)]


def _grid_cells_out(grid, mask, time_index) -> UnstructuredGrid:
    """The cells of ``grid`` that ``mask`` (flat, x fastest) keeps as an UnstructuredGrid: connectivity by
    index arithmetic (:func:`~splatview.algorithms.core.cells.select_grid_cells`), points and attributes by
    one gather each."""
    kind, ids, used, conn = select_grid_cells(grid.dims, mask)
    pts = _grid_points(grid, used)
    pd = {k: _gather(time_step(grid, v, time_index), used) for k, v in grid.point_data.items()}
    cd = {k: _gather(time_step(grid, v, time_index), ids) for k, v in grid.cell_data.items()}
    cd["source_cell"] = ids
    npts = conn.shape[1]
    ctype = {"hexahedron": CellType.HEXAHEDRON, "quad": CellType.QUAD, "line": CellType.LINE}[kind]
    return UnstructuredGrid(pts, np.full(len(ids), ctype, np.uint8), conn.reshape(-1),
                            np.arange(0, npts * len(ids) + 1, npts, dtype=np.int64), pd, cd)


def _type_blocks(ds) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """(cell type, ids, connectivity) of the cells of a TriangleMesh or UnstructuredGrid; a grid of one cell
    type is one block whose connectivity is a view of the grid's (no gather)."""
    if isinstance(ds, TriangleMesh):
        return [(CellType.TRIANGLE, np.arange(ds.n_faces), ds.faces)]
    ct = ds.cell_types
    if len(ct) and ct[0] == ct.min() == ct.max() and ct[0] != CellType.POLYGON:  # polygons vary in size
        t = int(ct[0])
        return [(t, np.arange(len(ct)), ds.connectivity.reshape(len(ct), -1))]
    return [(int(ds.cell_types[ids[0]]), ids, conn) for _, ids, conn in ds.cell_blocks()]


def select_cells(dataset: Dataset, scalar: str | None = None, lo: float | None = None, hi: float | None = None,
                 criterion: str = "any", *, time_index: int | None = None, progress=None,
                 cancel=None) -> TriangleMesh | UnstructuredGrid:
    """Cells whose scalar lies in ``[lo, hi]`` (a missing bound is open).

    ``criterion`` for a point scalar: ``'any'`` — at least one vertex in range (one-vertex
    criterion); ``'all'`` — every vertex in range; ``'center'`` — the cell-center value (mean of the
    vertices) in range. For a cell scalar all three test the cell's value.

    Output: ImageData / RectilinearGrid / StructuredGrid → UnstructuredGrid of hexahedra (VTK order;
    quads / lines for 2-D / 1-D grids); UnstructuredGrid → UnstructuredGrid; TriangleMesh →
    TriangleMesh. Points are compacted, the copied cells keep their attributes, points theirs, and
    ``source_cell`` maps each output cell to its source cell (flat, x fastest for grids). The
    array-level half: :func:`cell_mask`.

    Parameters
    ----------
    dataset : Grid, UnstructuredGrid or TriangleMesh
    scalar : str, optional
        A 1-component point or cell attribute; default the dataset's only scalar.
    lo, hi : float, optional
        Inclusive range (at least one); ±inf allowed, NaN not.
    criterion : {'any', 'all', 'center'}
    time_index : int, optional
        Time step of a time-dependent grid (default 0).
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    TriangleMesh or UnstructuredGrid
        The selected cells with ``source_cell`` (K,) int64.
    """
    _check_criterion(criterion)
    lo = _threshold("select_cells", "lo", lo)
    hi = _threshold("select_cells", "hi", hi)
    time_index = check_time_index(dataset, time_index, "select_cells")
    if lo is None and hi is None:
        raise DatasetError("select_cells: give lo and/or hi")
    if lo is not None and hi is not None and lo > hi:
        raise DatasetError(f"select_cells: empty range lo={lo} > hi={hi}")
    if isinstance(dataset, PointCloud):
        raise DatasetError("select_cells: a PointCloud has no cells; use select_points")
    report(progress, cancel, 0.0, "testing cells")
    name, kind, a = _scalar(dataset, scalar, time_index)
    if isinstance(dataset, Grid):
        m = _cell_mask_grid(dataset, kind, a, lo, hi, criterion)
        report(progress, cancel, 0.5, "copying cells")
        out = _grid_cells_out(dataset, m, time_index)
    else:
        m = _cell_mask_cells(dataset, kind, a, lo, hi, criterion)
        report(progress, cancel, 0.5, "copying cells")
        out = subset_cells(dataset, np.flatnonzero(m))
    report(progress, cancel, 1.0, "selection done")
    return out


# ----------------------------------------------------------------------------- connected components

def _relabel_by_size(labels: np.ndarray, n: int):
    sizes = np.bincount(labels, minlength=n)
    order = np.argsort(-sizes, kind="stable")
    rank = np.empty(n, np.int64)
    rank[order] = np.arange(n)
    return rank[labels].astype(np.int32), sizes[order]


_IMG_CONN = {"face": 1, "edge": 2, "vertex": 3, 6: 1, 18: 2, 26: 3}


def connected_components(dataset: Dataset, connectivity="vertex", mode: str = "all", *, min_size: int | None = None,
                         seed_point=None, mask=None, progress=None, cancel=None) -> Dataset:
    """Connected components.

    * UnstructuredGrid / TriangleMesh (e.g. a :func:`select_cells` result): cells are connected when
      they share at least one vertex (``'vertex'``), an edge (``'edge'``) or a face (``'face'``; for
      2-D cells a face is an edge, for lines and vertices a vertex). Labels go to the cell attribute
      ``component``, numbered by decreasing size (0 = largest).
    * ImageData with ``mask`` (a boolean grid array, or the name of a point attribute, nonzero = in):
      ``connectivity`` 6 / 18 / 26 (or ``'face'`` / ``'edge'`` / ``'vertex'``); labels go to the point
      attribute ``component`` (0 = background, 1 = largest, ...).

    ``mode``: ``'all'`` (label everything), ``'largest'``, ``'min_size'`` (components with at least
    ``min_size`` cells / points) or ``'seed'`` (the component of the cell whose center is nearest to
    ``seed_point``; on images, of the nearest in-mask point). Non-``all`` modes return only the kept
    cells (images: the others set to background). The array-level half:
    :func:`~splatview.algorithms.core.cells.cell_components`.

    Parameters
    ----------
    dataset : UnstructuredGrid, TriangleMesh or ImageData
    connectivity : {'vertex', 'edge', 'face'} or {6, 18, 26}
    mode : {'all', 'largest', 'min_size', 'seed'}
    min_size : int, optional
        For ``mode='min_size'``.
    seed_point : (3,) floats, optional
        For ``mode='seed'``.
    mask : (nx, ny, nz) bool array or str, optional
        ImageData only: the in-mask points, or the name of a point attribute (nonzero = in).
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    Dataset
        ``mode='all'``: ``dataset`` with cell attribute ``component`` (M,) int32 (images: point attribute,
        0 = background). Other modes: the kept cells (:func:`subset_cells`, with ``component`` and
        ``source_cell``); images: the same grid with the other components set to 0.
    """
    if mode not in ("all", "largest", "min_size", "seed"):
        raise DatasetError(f"connected_components: unknown mode {mode!r} (use all, largest, min_size, seed)")
    if mode == "min_size":
        ok = isinstance(min_size, (int, np.integer)) and not isinstance(min_size, (bool, np.bool_))
        if not ok or min_size < 1:
            raise DatasetError("connected_components: mode 'min_size' needs an integer min_size >= 1, "
                               f"got {min_size!r}")
    if mode == "seed":
        if seed_point is None:
            raise DatasetError("connected_components: mode 'seed' needs seed_point")
        seed_point = vector("connected_components: seed_point", seed_point)
    report(progress, cancel, 0.0, "labelling components")
    if isinstance(dataset, ImageData):
        return _image_components(dataset, connectivity, mode, min_size, seed_point, mask)
    if not isinstance(dataset, (UnstructuredGrid, TriangleMesh)):
        raise DatasetError(f"connected_components: needs an UnstructuredGrid, TriangleMesh or ImageData + mask, "
                           f"got {type(dataset).__name__}")
    if connectivity not in ("vertex", "edge", "face"):
        raise DatasetError(f"connected_components: connectivity must be vertex, edge or face, got {connectivity!r}")
    m = dataset.n_cells
    report(progress, cancel, 0.5, "connected components")
    lab = cell_components(m, _type_blocks(dataset), connectivity)
    ncomp = int(lab.max()) + 1 if m else 0
    labels, sizes = _relabel_by_size(lab, ncomp) if m else (np.zeros(0, np.int32), np.zeros(0, np.int64))
    if mode == "all":
        return with_attributes(dataset, cell_data={**dataset.cell_data, "component": labels})
    if mode == "largest":
        keep = labels == 0
    elif mode == "min_size":
        keep = sizes[labels] >= min_size
    else:
        if m == 0:
            raise DatasetError("connected_components: no cells to seed from")
        c = cell_centers(dataset)
        d = np.linalg.norm(c - np.asarray(seed_point, np.float64).reshape(1, 3), axis=1)
        keep = labels == labels[int(np.argmin(d))]
    return subset_cells(dataset, np.flatnonzero(keep), {"component": labels[keep]})


def _image_components(img, connectivity, mode, min_size, seed_point, mask):
    if mask is None:
        raise DatasetError("connected_components: an ImageData needs mask= (boolean grid array or attribute name)")
    if isinstance(mask, str):
        kind, a = img.attribute(mask)
        if kind != "point":
            raise DatasetError(f"connected_components: mask {mask!r} must be a point attribute")
        mask = time_step(img, a, None) != 0
    mask = np.asarray(mask, bool)
    if mask.shape != tuple(img.dims):
        raise DatasetError(f"connected_components: mask shape {mask.shape} != dims {img.dims}")
    if connectivity not in _IMG_CONN:
        raise DatasetError(f"connected_components: image connectivity must be 6, 18, 26 (or face, edge, vertex), "
                         f"got {connectivity!r}")
    st = ndimage.generate_binary_structure(3, _IMG_CONN[connectivity])
    lab, n = ndimage.label(mask, structure=st)
    if n:
        lab0, sizes = _relabel_by_size(lab[mask] - 1, n)
        out = np.zeros(img.dims, np.int32)
        out[mask] = lab0 + 1
    else:
        out, sizes = np.zeros(img.dims, np.int32), np.zeros(0, np.int64)
    if mode == "largest":
        out[out > 1] = 0
    elif mode == "min_size":
        small = np.concatenate([[False], sizes < min_size])
        out[small[out]] = 0
    elif mode == "seed":
        if not n:
            raise DatasetError("connected_components: the mask is empty")
        pts = img.points.astype(np.float64)
        flat = out.reshape(-1, order="F")
        inside = np.flatnonzero(flat > 0)
        d = np.linalg.norm(pts[inside] - np.asarray(seed_point, np.float64).reshape(1, 3), axis=1)
        keep = flat[inside[int(np.argmin(d))]]
        out[out != keep] = 0
    out_f = np.asfortranarray(out)
    pd = {**img.point_data, "component": out_f if img.times is None else
          np.repeat(out_f[..., None], img.n_times, axis=3)}
    return img.replace(point_data=pd)

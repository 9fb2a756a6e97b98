"""The data model: numpy-backed datasets validated on construction.

Every dataset owns its arrays; algorithms never modify a dataset in place, they return a new one.
Validation checks shapes, dtypes, finiteness of coordinates and index ranges, and raises
:class:`DatasetError` naming the array, what was expected and what was found.

Types
-----
``PointCloud``       positions (N,3) float32; optional normals (N,3), radii (N,), colors (N,3|4)
``TriangleMesh``     vertices (N,3) float32, faces (M,3) int32; point and cell attributes
``ImageData``        uniform grid: dims (nx,ny,nz), origin, spacing; optional time axis
``RectilinearGrid``  axis-aligned grid with per-axis coordinate arrays
``StructuredGrid``   curvilinear grid: points (nx,ny,nz,3)
``UnstructuredGrid`` points (N,3) and cells of VTK types (vertex, line, triangle, polygon, quad, tetra,
                     hexahedron; a polygon has any number >= 3 of corners)

Grid arrays are indexed ``a[i, j, k]`` with i along x (x varies fastest in files, i.e. the arrays
are Fortran-ordered views of the file data). A point attribute of a grid has shape
``dims`` (scalar) or ``dims + (c,)`` (c components); with a time axis of nt steps the time index
comes after the spatial ones: ``dims + (nt,)`` or ``dims + (nt, c)``.

Read-only arrays and derived data
---------------------------------
After validation every array a dataset stores (coordinates, indices, normals, radii, colors, attributes,
time values) is read-only (``flags.writeable`` is False), so data derived from them can be computed once
and cached on the dataset: :attr:`Dataset.bounds` and :meth:`Dataset.value_range` are O(N) the first
time and free afterwards. An array handed in with the right dtype and shape is not copied: the dataset
keeps a read-only *view* of it, and the caller's own array object stays writable. Writing into that
array afterwards would change the dataset behind its caches' back and is not supported; to change data,
copy it (``a.copy()``) and build a new dataset (``replace()``), which starts with fresh caches.
"""
from __future__ import annotations

from typing import Callable, Iterable, Mapping

import numpy as np

__all__ = [
    "DatasetError",
    "Dataset",
    "PointCloud",
    "TriangleMesh",
    "Grid",
    "ImageData",
    "RectilinearGrid",
    "StructuredGrid",
    "UnstructuredGrid",
    "CellType",
    "CELL_NPOINTS",
    "CELL_NAMES",
    "CELL_MIN_POINTS",
    "describe",
    "to_unstructured",
    "colors_to_float",
]


class DatasetError(ValueError):
    """Invalid data or a bad argument: names the array, argument (or file, line, offset) and the fault.

    The one exception type of the library for bad input: readers, the data model and every algorithm's
    argument checks (:mod:`~splatview.algorithms.core.validate`) raise it. A ``ValueError`` subclass.
    """


# ----------------------------------------------------------------------------- helpers


def _as_array(name: str, a, dtype, shape: tuple, *, finite: bool = False, copy: bool = False) -> np.ndarray:
    """Convert ``a`` to ``dtype`` and check its shape. ``-1`` in ``shape`` matches any size;
    ``None`` means any number of trailing dims is not allowed (exact rank)."""
    try:
        arr = np.array(a, dtype=dtype, copy=True) if copy else np.asarray(a, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise DatasetError(f"{name}: cannot convert to {np.dtype(dtype).name} array ({exc})") from None
    if arr.ndim != len(shape) or any(s != -1 and s != d for s, d in zip(shape, arr.shape)):
        want = "(" + ", ".join("N" if s == -1 else str(s) for s in shape) + ")"
        raise DatasetError(f"{name}: expected shape {want}, got {arr.shape}")
    if finite and arr.size and not np.isfinite(arr).all():
        bad = int(np.flatnonzero(~np.isfinite(arr.reshape(len(arr), -1)).all(axis=1))[0]) if arr.ndim else 0
        raise DatasetError(f"{name}: non-finite value (NaN or inf) at row {bad}")
    return arr


def _check_attr(owner: str, kind: str, name: str, a, n: int) -> np.ndarray:
    if not isinstance(name, str) or not name:
        raise DatasetError(f"{owner}.{kind}: attribute names must be non-empty strings, got {name!r}")
    arr = np.asarray(a)
    if arr.dtype == object or arr.dtype.kind not in "biuf":
        raise DatasetError(f"{owner}.{kind}[{name!r}]: expected a numeric array, got dtype {arr.dtype}")
    if arr.ndim not in (1, 2) or arr.shape[0] != n:
        raise DatasetError(f"{owner}.{kind}[{name!r}]: expected shape ({n},) or ({n}, C), got {arr.shape}")
    return arr


def _check_attrs(owner: str, kind: str, attrs: Mapping | None, n: int) -> dict[str, np.ndarray]:
    if attrs is None:
        return {}
    if not isinstance(attrs, Mapping):
        raise DatasetError(f"{owner}.{kind}: expected a mapping name -> array, got {type(attrs).__name__}")
    return {k: _check_attr(owner, kind, k, v, n) for k, v in attrs.items()}


def _check_indices(name: str, idx: np.ndarray, n: int) -> None:
    if idx.size == 0:
        return
    lo, hi = int(idx.min()), int(idx.max())
    if lo < 0 or hi >= n:
        bad = int(np.flatnonzero((idx < 0) | (idx >= n))[0])
        row = bad // idx.shape[1] if idx.ndim == 2 else bad
        val = int(idx.reshape(-1)[bad])
        raise DatasetError(f"{name}: index {val} at row {row} is out of range [0, {n}) ")


def _index_array(name: str, a, ncols: int | None) -> np.ndarray:
    arr = np.asarray(a)
    if arr.size == 0:
        arr = arr.reshape(0, ncols) if ncols else arr.reshape(0)
    if arr.dtype.kind == "f":
        if arr.size and not np.all(np.isfinite(arr)) or arr.size and np.any(arr != np.round(arr)):
            raise DatasetError(f"{name}: expected integer indices, got non-integer floats")
    elif arr.dtype.kind not in "iub":
        raise DatasetError(f"{name}: expected integer indices, got dtype {arr.dtype}")
    if arr.size and (arr.max() > np.iinfo(np.int32).max or arr.min() < np.iinfo(np.int32).min):
        raise DatasetError(f"{name}: index values exceed the int32 range")
    arr = arr.astype(np.int32, copy=False)
    if ncols is not None and (arr.ndim != 2 or arr.shape[1] != ncols):
        raise DatasetError(f"{name}: expected shape (M, {ncols}), got {arr.shape}")
    return arr


def _bounds(p: np.ndarray) -> np.ndarray:
    if len(p) == 0:
        return np.zeros((2, 3))
    return np.stack([p.min(axis=0), p.max(axis=0)]).astype(np.float64)


def _frozen(a: np.ndarray) -> np.ndarray:
    """A read-only view of ``a`` (no copy; ``a`` itself keeps its flags)."""
    v = a.view()
    v.flags.writeable = False
    return v


def _seal(ds: "Dataset") -> None:
    """Make every array a dataset stores read-only: plain array attributes, the arrays of attribute
    mappings and of lists (a rectilinear grid's coordinates). Called at the end of construction."""
    for key, val in list(vars(ds).items()):
        if key.startswith("_"):
            continue
        if isinstance(val, np.ndarray):
            setattr(ds, key, _frozen(val))
        elif isinstance(val, dict):
            for k, a in val.items():
                if isinstance(a, np.ndarray):
                    val[k] = _frozen(a)
        elif isinstance(val, list):
            val[:] = [_frozen(a) if isinstance(a, np.ndarray) else a for a in val]


def _finite_min_max(a: np.ndarray) -> tuple[float, float] | None:
    """Min and max of the finite values of ``a`` (any shape); None when there is none."""
    if a.size == 0:
        return None
    if a.dtype.kind == "f":
        ok = np.isfinite(a)
        if not ok.all():
            a = a[ok]
            if a.size == 0:
                return None
    return float(a.min()), float(a.max())


class Dataset:
    """Common interface of every dataset.

    Arrays are read-only after construction (see the module notes); derived data is cached on the
    dataset: :attr:`bounds` and :meth:`value_range` are computed once.

    Attributes
    ----------
    points : ndarray, shape (N, 3)
        The one name of every dataset's point array (float32; computed on access for uniform and
        rectilinear grids).
    point_data : dict of str to ndarray
        Point attributes, first axis N (grids: ``dims`` leading axes).
    cell_data : dict of str to ndarray
        Cell attributes, first axis M (grids: ``cell_dims`` leading axes).
    """

    points: np.ndarray            # (N, 3): the one name of every dataset's point array
    point_data: dict[str, np.ndarray]
    cell_data: dict[str, np.ndarray]
    _spatial_axes = 1             # leading axes of an attribute array that index points or cells

    @property
    def n_points(self) -> int:  # pragma: no cover - overridden
        """Number of points N."""
        raise NotImplementedError

    @property
    def n_cells(self) -> int:
        """Number of cells M (faces of a mesh, cells of a grid; 0 for a point cloud)."""
        return 0

    def cached(self, key, compute: Callable[[], object]) -> object:
        """Derived data computed once and kept with the dataset (datasets are immutable, so it never
        goes stale): bounds, value ranges, a cell locator, k-NN splat estimates.

        Parameters
        ----------
        key : hashable
            Names what is cached; use a tuple with the parameters it depends on (``("radii", k)``).
        compute : callable
            Called with no arguments the first time ``key`` is asked for.

        Returns
        -------
        object
            The cached value.
        """
        cache = self.__dict__.setdefault("_derived", {})
        if key not in cache:
            cache[key] = compute()
        return cache[key]

    def _compute_bounds(self) -> np.ndarray:
        return _bounds(self.points)

    @property
    def bounds(self) -> np.ndarray:
        """Axis-aligned bounds, shape (2, 3) float64: ``[min xyz, max xyz]`` of the points (zeros when there
        are none). Computed once and cached; the returned array is read-only."""
        return self.cached("bounds", lambda: _frozen(np.asarray(self._compute_bounds(), np.float64)))

    def attribute(self, name: str) -> tuple[str, np.ndarray]:
        """Find an attribute by name (point attributes first).

        Parameters
        ----------
        name : str
            Attribute name.

        Returns
        -------
        association : {'point', 'cell'}
            Where the attribute lives.
        values : ndarray, shape (N, ...) or (M, ...)
            The stored (read-only) array.

        Raises
        ------
        DatasetError
            When there is no attribute of that name (the message lists those there are).
        """
        if name in self.point_data:
            return "point", self.point_data[name]
        if name in self.cell_data:
            return "cell", self.cell_data[name]
        have = sorted(self.point_data) + sorted(self.cell_data)
        raise DatasetError(f"{type(self).__name__}: no attribute {name!r} (have: {', '.join(have) or 'none'})")

    def value_range(self, name: str, component: int | None = None,
                    time_step: int | None = None) -> tuple[float, float] | None:
        """Finite minimum and maximum of a point or cell attribute, cached per (name, component, time step).

        NaN and infinite values are ignored. A vector attribute gives the range of its Euclidean
        magnitude unless ``component`` picks one component. Unlike a color map's display range, a
        constant attribute gives ``(v, v)``: widening it is the caller's choice.

        Parameters
        ----------
        name : str
            A point or cell attribute (point attributes first, as :meth:`attribute`).
        component : int, optional
            Component index in ``[0, C)`` of a C-component attribute; None: the values of a scalar,
            the magnitude of a vector.
        time_step : int, optional
            For grids with a time axis: the step in ``[0, n_times)`` to range over; None: all steps.
            Must be None for datasets without a time axis.

        Returns
        -------
        tuple of (float, float) or None
            ``(min, max)``; None when the attribute holds no finite value (empty, or all NaN/inf).

        Raises
        ------
        DatasetError
            Unknown attribute, component or time step out of range, or a time step on data without
            a time axis.
        """
        _, arr = self.attribute(name)
        key = ("value_range", name, component, time_step)
        cache = self.__dict__.setdefault("_derived", {})
        hit = cache.get(key)
        if hit is not None and hit[0] is arr:       # the same array object: still valid (arrays are read-only)
            return hit[1]
        out = _finite_min_max(self._range_values(name, arr, component, time_step))
        cache[key] = (arr, out)
        return out

    def _range_values(self, name: str, a: np.ndarray, component: int | None, time_step: int | None) -> np.ndarray:
        """The values :meth:`value_range` reduces: one time step, one component or the magnitude."""
        owner = type(self).__name__
        times = getattr(self, "times", None)
        lead = self._spatial_axes + (times is not None)     # axes before the component axis
        if time_step is not None:
            if times is None:
                raise DatasetError(f"{owner}.value_range({name!r}): time_step given, but the data has no time axis")
            t = int(time_step)
            if not 0 <= t < len(times):
                raise DatasetError(f"{owner}.value_range({name!r}): time_step {t} out of range [0, {len(times)})")
            a = a[(slice(None),) * (lead - 1) + (t,)]
            lead -= 1
        ncomp = 1 if a.ndim == lead else a.shape[-1]
        if component is not None:
            c = int(component)
            if not 0 <= c < ncomp:
                raise DatasetError(f"{owner}.value_range({name!r}): component {c} out of range [0, {ncomp})")
            return a if a.ndim == lead else a[..., c]
        if a.ndim == lead:
            return a
        if ncomp == 1:
            return a[..., 0]
        f = a if a.dtype.kind == "f" else a.astype(np.float64)
        return np.linalg.norm(f, axis=-1)

    def default_scalar(self) -> str:
        """The name of the only scalar (1-component) attribute.

        Returns
        -------
        str
            The attribute name.

        Raises
        ------
        DatasetError
            When there is not exactly one scalar attribute.
        """
        names = [k for k, v in {**self.point_data, **self.cell_data}.items() if _ncomp(self, v) == 1]
        if len(names) != 1:
            raise DatasetError(
                f"{type(self).__name__}: choose a scalar with --scalar; scalar attributes: {', '.join(names) or 'none'}"
            )
        return names[0]


def _ncomp(ds: Dataset, a: np.ndarray) -> int:
    if isinstance(ds, Grid):
        extra = a.ndim - 3 - (1 if ds.times is not None else 0)
        return 1 if extra == 0 else a.shape[-1]
    return 1 if a.ndim == 1 else a.shape[1]


# ----------------------------------------------------------------------------- point cloud


class PointCloud(Dataset):
    """Scattered points with optional normals, radii, colors and named attributes.

    Parameters
    ----------
    points : array_like, shape (N, 3)
        Positions, finite; stored as float32.
    normals : array_like, shape (N, 3), optional
        Per-point normals, finite; float32.
    radii : array_like, shape (N,), optional
        Per-point radii >= 0; float32.
    colors : array_like, shape (N, 3) or (N, 4), optional
        uint8 (or integers in [0, 255]) or floats (clipped to [0, 1], float32).
    point_data : mapping of str to array_like, optional
        Named attributes of shape (N,) or (N, C).

    Attributes
    ----------
    points : ndarray, shape (N, 3) float32
    normals, radii, colors : ndarray or None
        As above, read-only.
    point_data : dict of str to ndarray
    cell_data : dict
        Always empty.

    Raises
    ------
    DatasetError
        Naming the array and the fault (shape, dtype, non-finite value, negative radius, ...).

    Examples
    --------
    >>> pc = PointCloud(np.zeros((4, 3)), radii=np.ones(4))
    >>> pc.n_points
    4
    """

    def __init__(self, points, normals=None, radii=None, colors=None, point_data: Mapping | None = None):
        self.points = _as_array("PointCloud.points", points, np.float32, (-1, 3), finite=True)
        n = len(self.points)
        self.normals = None if normals is None else _as_array("PointCloud.normals", normals, np.float32, (n, 3),
                                                              finite=True)
        self.radii = None if radii is None else _as_array("PointCloud.radii", radii, np.float32, (n,), finite=True)
        if self.radii is not None and n and self.radii.min() < 0:
            raise DatasetError("PointCloud.radii: radii must be >= 0, found a negative value")
        self.colors = None if colors is None else _check_colors("PointCloud.colors", colors, n)
        self.point_data = _check_attrs("PointCloud", "point_data", point_data, n)
        self.cell_data = {}
        _seal(self)

    @property
    def n_points(self) -> int:
        """Number of points N."""
        return len(self.points)

    @property
    def bounds_with_radii(self) -> np.ndarray:
        """Bounds of the spheres ``points ± radii``, shape (2, 3) float64 (:attr:`bounds` when the cloud has
        no radii or no points). Computed once and cached; read-only."""
        def compute():
            if self.radii is None or not self.n_points:
                return self.bounds
            r = self.radii.astype(np.float64)[:, None]
            p = self.points.astype(np.float64)
            return _frozen(np.stack([(p - r).min(axis=0), (p + r).max(axis=0)]))
        return self.cached("bounds_with_radii", compute)

    def subset(self, idx) -> "PointCloud":
        """A new cloud of some of the points, every attribute kept (fresh caches).

        Parameters
        ----------
        idx : array_like, shape (K,) int or (N,) bool
            Point indices or a mask.

        Returns
        -------
        PointCloud
            K points.
        """
        idx = np.asarray(idx)
        take = (lambda a: None if a is None else a[idx])
        return PointCloud(
            self.points[idx], take(self.normals), take(self.radii), take(self.colors),
            {k: v[idx] for k, v in self.point_data.items()},
        )

    def replace(self, **kw) -> "PointCloud":
        """A new cloud with some constructor arguments replaced (validated again, fresh caches).

        Parameters
        ----------
        **kw
            Any of ``points``, ``normals``, ``radii``, ``colors``, ``point_data``; the others are shared
            (read-only, not copied).

        Returns
        -------
        PointCloud
        """
        d = dict(points=self.points, normals=self.normals, radii=self.radii, colors=self.colors,
                 point_data=self.point_data)
        d.update(kw)
        return PointCloud(**d)

    def __repr__(self) -> str:
        extras = [k for k in ("normals", "radii", "colors") if getattr(self, k) is not None]
        return f"PointCloud(n={self.n_points}, {', '.join(extras + list(self.point_data)) or 'no attributes'})"


def _check_colors(name: str, c, n: int) -> np.ndarray:
    arr = np.asarray(c)
    if arr.ndim != 2 or arr.shape[0] != n or arr.shape[1] not in (3, 4):
        raise DatasetError(f"{name}: expected shape ({n}, 3) or ({n}, 4), got {arr.shape}")
    if arr.dtype == np.uint8:
        return arr
    if arr.dtype.kind in "iu":
        if arr.size and (arr.min() < 0 or arr.max() > 255):
            raise DatasetError(f"{name}: integer colors must lie in [0, 255]")
        return arr.astype(np.uint8)
    if arr.dtype.kind == "f":
        if arr.size and not np.isfinite(arr).all():
            raise DatasetError(f"{name}: non-finite color value")
        return np.clip(arr, 0.0, 1.0).astype(np.float32)
    raise DatasetError(f"{name}: unsupported color dtype {arr.dtype}")


def colors_to_float(colors: np.ndarray) -> np.ndarray:
    """Colors as float32 in [0, 1].

    Parameters
    ----------
    colors : ndarray, shape (N, 3) or (N, 4)
        uint8 (divided by 255) or float colors.

    Returns
    -------
    ndarray, shape (N, 3) or (N, 4) float32
        A new array.
    """
    if colors.dtype == np.uint8:
        return colors.astype(np.float32) / 255.0
    return colors.astype(np.float32)


# ----------------------------------------------------------------------------- triangle mesh


class TriangleMesh(Dataset):
    """Triangles over vertices, with point and cell attributes.

    Parameters
    ----------
    points : array_like, shape (N, 3)
        Vertex positions, finite; float32.
    faces : array_like, shape (M, 3)
        Vertex indices in [0, N) (integers, or integral floats); int32.
    normals : array_like, shape (N, 3), optional
        Per-vertex normals; float32.
    colors : array_like, shape (N, 3) or (N, 4), optional
        Per-vertex colors (as :class:`PointCloud`).
    point_data : mapping of str to array_like, optional
        Attributes of shape (N,) or (N, C).
    cell_data : mapping of str to array_like, optional
        Per-face attributes of shape (M,) or (M, C).

    Attributes
    ----------
    points : ndarray, shape (N, 3) float32
    faces : ndarray, shape (M, 3) int32
    normals, colors : ndarray or None
    point_data, cell_data : dict of str to ndarray
        All read-only.

    Raises
    ------
    DatasetError
        Naming the array and the fault (index out of range, shape, dtype, non-finite value, ...).
    """

    def __init__(self, points, faces, normals=None, colors=None,
                 point_data: Mapping | None = None, cell_data: Mapping | None = None):
        self.points = _as_array("TriangleMesh.points", points, np.float32, (-1, 3), finite=True)
        n = len(self.points)
        self.faces = _index_array("TriangleMesh.faces", faces, 3)
        _check_indices("TriangleMesh.faces", self.faces, n)
        self.normals = None if normals is None else _as_array("TriangleMesh.normals", normals, np.float32, (n, 3),
                                                              finite=True)
        self.colors = None if colors is None else _check_colors("TriangleMesh.colors", colors, n)
        self.point_data = _check_attrs("TriangleMesh", "point_data", point_data, n)
        self.cell_data = _check_attrs("TriangleMesh", "cell_data", cell_data, len(self.faces))
        _seal(self)

    @property
    def n_points(self) -> int:
        """Number of vertices N."""
        return len(self.points)

    @property
    def n_cells(self) -> int:
        """Number of faces M."""
        return len(self.faces)

    @property
    def n_faces(self) -> int:
        """Number of faces M."""
        return len(self.faces)

    def face_normals(self, normalize: bool = True) -> np.ndarray:
        """Per-face normals (counter-clockwise faces point toward the viewer).

        Parameters
        ----------
        normalize : bool
            Unit normals (zero for degenerate faces); False: the cross products, of length twice the
            face area.

        Returns
        -------
        ndarray, shape (M, 3) float64
        """
        v = self.points.astype(np.float64)
        f = self.faces
        n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
        if normalize:
            ln = np.linalg.norm(n, axis=1, keepdims=True)
            n = np.divide(n, ln, out=np.zeros_like(n), where=ln > 0)
        return n

    def face_areas(self) -> np.ndarray:
        """Face areas.

        Returns
        -------
        ndarray, shape (M,) float64
        """
        return 0.5 * np.linalg.norm(self.face_normals(normalize=False), axis=1)

    def vertex_normals(self) -> np.ndarray:
        """Vertex normals: the stored ones when present, else area-weighted face normals.

        Returns
        -------
        ndarray, shape (N, 3) float32
            Unit normals (zero at vertices of no or only degenerate faces); the stored array is read-only.
        """
        if self.normals is not None:
            return self.normals
        fn = self.face_normals(normalize=False)
        vn = np.zeros((self.n_points, 3))
        for c in range(3):
            np.add.at(vn, self.faces[:, c], fn)
        ln = np.linalg.norm(vn, axis=1, keepdims=True)
        vn = np.divide(vn, ln, out=np.zeros_like(vn), where=ln > 0)
        return vn.astype(np.float32)

    def replace(self, **kw) -> "TriangleMesh":
        """A new mesh with some constructor arguments replaced (validated again, fresh caches).

        Parameters
        ----------
        **kw
            Any of ``points``, ``faces``, ``normals``, ``colors``, ``point_data``, ``cell_data``.

        Returns
        -------
        TriangleMesh
        """
        d = dict(points=self.points, faces=self.faces, normals=self.normals, colors=self.colors,
                 point_data=self.point_data, cell_data=self.cell_data)
        d.update(kw)
        return TriangleMesh(**d)

    def __repr__(self) -> str:
        return f"TriangleMesh(vertices={self.n_points}, faces={self.n_faces})"


# ----------------------------------------------------------------------------- grids


def _check_dims(name: str, dims) -> tuple[int, int, int]:
    try:
        d = tuple(int(x) for x in dims)
    except (TypeError, ValueError):
        raise DatasetError(f"{name}: dims must be 3 integers, got {dims!r}") from None
    if len(d) != 3 or min(d) < 1:
        raise DatasetError(f"{name}: dims must be 3 integers >= 1, got {d}")
    if d[0] * d[1] * d[2] > 2**31:
        raise DatasetError(f"{name}: dims {d} exceed the supported grid size")
    return d


class Grid(Dataset):
    """Base class of the structured grids (:class:`ImageData`, :class:`RectilinearGrid`,
    :class:`StructuredGrid`): ``dims`` (nx, ny, nz) points, attributes shaped ``(nx, ny, nz[, nt][, C])``
    (x fastest in flat form, see :meth:`flat`), an optional time axis ``times`` (nt,).

    Attributes
    ----------
    dims : tuple of 3 int
        Points per axis (nx, ny, nz).
    times : ndarray, shape (nt,) float64, or None
        Time values of the time axis (read-only).
    point_data : dict of str to ndarray
        Shapes ``dims``, ``dims + (C,)``, or with a time axis ``dims + (nt,)``, ``dims + (nt, C)``.
    cell_data : dict of str to ndarray
        As ``point_data`` with :attr:`cell_dims`.
    """

    dims: tuple[int, int, int]
    times: np.ndarray | None
    _spatial_axes = 3

    def _init_attrs(self, point_data, cell_data, times):
        name = type(self).__name__
        self.times = None if times is None else _as_array(f"{name}.times", times, np.float64, (-1,), finite=True)
        tshape = () if self.times is None else (len(self.times),)
        cdims = tuple(max(d - 1, 1) for d in self.dims)
        self.point_data = {k: self._check_grid_attr("point_data", k, v, self.dims + tshape)
                           for k, v in (point_data or {}).items()}
        self.cell_data = {k: self._check_grid_attr("cell_data", k, v, cdims + tshape)
                          for k, v in (cell_data or {}).items()}
        _seal(self)

    def _check_grid_attr(self, kind, key, a, shape):
        name = type(self).__name__
        arr = np.asarray(a)
        if arr.dtype.kind not in "biuf":
            raise DatasetError(f"{name}.{kind}[{key!r}]: expected a numeric array, got dtype {arr.dtype}")
        if arr.ndim == len(shape) - 0 and arr.shape == shape:
            return arr
        if arr.ndim == len(shape) + 1 and arr.shape[:-1] == shape:
            return arr
        if arr.ndim == 1 and arr.size == int(np.prod(shape)):  # flat, x fastest
            return arr.reshape(shape, order="F")
        raise DatasetError(f"{name}.{kind}[{key!r}]: expected shape {shape} or {shape + ('C',)}, got {arr.shape}")

    @property
    def n_points(self) -> int:
        """Number of grid points ``nx * ny * nz``."""
        return int(np.prod(self.dims))

    @property
    def n_cells(self) -> int:
        """Number of cells (a flat axis counts as one cell layer; 0 for a single point)."""
        return int(np.prod([max(d - 1, 1) for d in self.dims])) if self.n_points > 1 else 0

    @property
    def n_times(self) -> int:
        """Number of time steps nt (0 without a time axis)."""
        return 0 if self.times is None else len(self.times)

    @property
    def cell_dims(self) -> tuple[int, ...]:
        """Cells per axis ``(max(nx-1, 1), max(ny-1, 1), max(nz-1, 1))``."""
        return tuple(max(d - 1, 1) for d in self.dims)

    def flat(self, a: np.ndarray) -> np.ndarray:
        """A grid attribute flattened with x fastest (the file / VTK order).

        Parameters
        ----------
        a : ndarray, shape (nx, ny, nz, ...)
            A point or cell attribute of this grid.

        Returns
        -------
        ndarray, shape (nx * ny * nz, ...)
            A view where the memory layout allows (Fortran-ordered arrays), else a copy.
        """
        rest = a.shape[3:]
        return a.reshape((-1,) + rest, order="F")


class ImageData(Grid):
    """Uniform grid: point (i,j,k) sits at ``origin + (i,j,k) * spacing``.

    Parameters
    ----------
    dims : sequence of 3 int
        Points per axis (nx, ny, nz), each >= 1.
    origin, spacing : sequence of 3 float
        Position of point (0,0,0) and the step per axis (> 0).
    point_data : mapping of str to array_like, optional
        Arrays of shape ``dims`` or ``dims + (C,)`` (with a time axis ``dims + (nt,)`` or
        ``dims + (nt, C)``), or flat (nx*ny*nz,) arrays in file order (x fastest).
    cell_data : mapping of str to array_like, optional
        As ``point_data`` with ``cell_dims`` in place of ``dims``.
    times : array_like, shape (nt,), optional
        Time values of a time axis.

    Attributes
    ----------
    dims : tuple of 3 int
    origin, spacing : ndarray, shape (3,) float64
    times : ndarray, shape (nt,) float64, or None
    point_data, cell_data : dict of str to ndarray
        All arrays read-only.
    """

    def __init__(self, dims, origin=(0, 0, 0), spacing=(1, 1, 1), point_data: Mapping | None = None,
                 cell_data: Mapping | None = None, times=None):
        self.dims = _check_dims("ImageData.dims", dims)
        self.origin = _as_array("ImageData.origin", origin, np.float64, (3,), finite=True)
        self.spacing = _as_array("ImageData.spacing", spacing, np.float64, (3,), finite=True)
        if (self.spacing <= 0).any():
            raise DatasetError(f"ImageData.spacing: must be > 0, got {[float(v) for v in self.spacing]}")
        self._init_attrs(point_data, cell_data, times)

    def _compute_bounds(self) -> np.ndarray:
        return np.stack([self.origin, self.origin + (np.array(self.dims) - 1) * self.spacing])

    def axis_coords(self, axis: int) -> np.ndarray:
        """Coordinates of the grid points along one axis.

        Parameters
        ----------
        axis : {0, 1, 2}

        Returns
        -------
        ndarray, shape (dims[axis],) float64
        """
        return self.origin[axis] + np.arange(self.dims[axis]) * self.spacing[axis]

    @property
    def points(self) -> np.ndarray:
        """All grid points, shape (nx*ny*nz, 3) float32, x fastest (computed on each access)."""
        g = np.meshgrid(*[self.axis_coords(a) for a in range(3)], indexing="ij")
        return np.stack([x.reshape(-1, order="F") for x in g], axis=1).astype(np.float32)

    def replace(self, **kw) -> "ImageData":
        """A new grid with some constructor arguments replaced (validated again, fresh caches).

        Parameters
        ----------
        **kw
            Any of ``dims``, ``origin``, ``spacing``, ``point_data``, ``cell_data``, ``times``.

        Returns
        -------
        ImageData
        """
        d = dict(dims=self.dims, origin=self.origin, spacing=self.spacing, point_data=self.point_data,
                 cell_data=self.cell_data, times=self.times)
        d.update(kw)
        return ImageData(**d)

    def __repr__(self) -> str:
        t = f", nt={self.n_times}" if self.times is not None else ""
        sp = tuple(float(s) for s in self.spacing)
        return f"ImageData(dims={self.dims}{t}, spacing={sp}, {list(self.point_data)})"


class RectilinearGrid(Grid):
    """Axis-aligned grid with strictly increasing coordinates per axis.

    Parameters
    ----------
    x, y, z : array_like, shape (nx,), (ny,), (nz,)
        Coordinates per axis, finite and strictly increasing.
    point_data, cell_data, times
        As :class:`ImageData`.

    Attributes
    ----------
    coords : list of 3 ndarray, shapes (nx,), (ny,), (nz,) float64
    dims : tuple of 3 int
    times : ndarray, shape (nt,) float64, or None
    point_data, cell_data : dict of str to ndarray
        All arrays read-only.
    """

    def __init__(self, x, y, z, point_data: Mapping | None = None, cell_data: Mapping | None = None, times=None):
        self.coords = []
        for nm, c in zip("xyz", (x, y, z)):
            arr = _as_array(f"RectilinearGrid.{nm}", c, np.float64, (-1,), finite=True)
            if len(arr) < 1 or (len(arr) > 1 and np.any(np.diff(arr) <= 0)):
                raise DatasetError(f"RectilinearGrid.{nm}: coordinates must be non-empty and strictly increasing")
            self.coords.append(arr)
        self.dims = tuple(len(c) for c in self.coords)
        self._init_attrs(point_data, cell_data, times)

    def axis_coords(self, axis: int) -> np.ndarray:
        """Coordinates of the grid points along one axis.

        Parameters
        ----------
        axis : {0, 1, 2}

        Returns
        -------
        ndarray, shape (dims[axis],) float64
            The stored (read-only) array.
        """
        return self.coords[axis]

    @property
    def points(self) -> np.ndarray:
        """All grid points, shape (nx*ny*nz, 3) float32, x fastest (computed on each access)."""
        g = np.meshgrid(*self.coords, indexing="ij")
        return np.stack([a.reshape(-1, order="F") for a in g], axis=1).astype(np.float32)

    def _compute_bounds(self) -> np.ndarray:
        return np.array([[c[0] for c in self.coords], [c[-1] for c in self.coords]])


class StructuredGrid(Grid):
    """Curvilinear grid: ``grid_points[i, j, k]`` is the position of node (i, j, k).

    Parameters
    ----------
    grid_points : array_like, shape (nx, ny, nz, 3)
        Node positions, finite; float64.
    point_data, cell_data, times
        As :class:`ImageData`.

    Attributes
    ----------
    grid_points : ndarray, shape (nx, ny, nz, 3) float64
    dims : tuple of 3 int
    times : ndarray, shape (nt,) float64, or None
    point_data, cell_data : dict of str to ndarray
        All arrays read-only.
    """

    def __init__(self, grid_points, point_data: Mapping | None = None, cell_data: Mapping | None = None, times=None):
        gp = np.asarray(grid_points, dtype=np.float64)
        if gp.ndim != 4 or gp.shape[3] != 3:
            raise DatasetError(f"StructuredGrid.grid_points: expected shape (nx, ny, nz, 3), got {gp.shape}")
        if gp.size and not np.isfinite(gp).all():
            raise DatasetError("StructuredGrid.grid_points: non-finite coordinate")
        self.grid_points = gp
        self.dims = _check_dims("StructuredGrid.dims", gp.shape[:3])
        self._init_attrs(point_data, cell_data, times)

    @property
    def points(self) -> np.ndarray:
        """All nodes, shape (nx*ny*nz, 3) float32, x fastest (a new array on each access)."""
        return self.grid_points.reshape(-1, 3, order="F").astype(np.float32)

    def _compute_bounds(self) -> np.ndarray:
        # min/max of the float64 nodes rounded to float32 equal those of the float32 points (rounding is
        # monotonic), without making the float32 copy
        gp = self.grid_points.reshape(-1, 3)
        return np.stack([gp.min(axis=0), gp.max(axis=0)]).astype(np.float32).astype(np.float64)


# ----------------------------------------------------------------------------- unstructured grid


class CellType:
    """VTK cell type codes (the values of :attr:`UnstructuredGrid.cell_types`).

    Attributes
    ----------
    VERTEX, LINE, TRIANGLE, POLYGON, QUAD, TETRA, HEXAHEDRON : int
        1, 3, 5, 7, 9, 10, 12. A polygon is a planar cell of any number >= 3 of corners in order around it
        (VTK_POLYGON); the other types have a fixed number of points (:data:`CELL_NPOINTS`).
    """

    VERTEX = 1
    LINE = 3
    TRIANGLE = 5
    POLYGON = 7
    QUAD = 9
    TETRA = 10
    HEXAHEDRON = 12


#: points per cell of each fixed-size :class:`CellType` code (not the polygon: see :data:`CELL_MIN_POINTS`)
CELL_NPOINTS = {CellType.VERTEX: 1, CellType.LINE: 2, CellType.TRIANGLE: 3, CellType.QUAD: 4,
                CellType.TETRA: 4, CellType.HEXAHEDRON: 8}
#: the fewest points of each variable-size :class:`CellType` code
CELL_MIN_POINTS = {CellType.POLYGON: 3}
#: the name of each supported :class:`CellType` code (the keys :meth:`UnstructuredGrid.from_cells` takes)
CELL_NAMES = {CellType.VERTEX: "vertex", CellType.LINE: "line", CellType.TRIANGLE: "triangle",
              CellType.POLYGON: "polygon", CellType.QUAD: "quad", CellType.TETRA: "tetra",
              CellType.HEXAHEDRON: "hexahedron"}
_NAME_TO_TYPE = {v: k for k, v in CELL_NAMES.items()}
#: points per cell indexed by the uint8 type code (0 for unsupported and variable-size codes)
_NPOINTS_BY_CODE = np.zeros(256, np.int64)
_NPOINTS_BY_CODE[list(CELL_NPOINTS)] = list(CELL_NPOINTS.values())


def _polygon_block(name: str, arr) -> tuple[np.ndarray, np.ndarray]:
    """Connectivity (K,) int32 and counts (M,) int64 of polygons given as an (M, k) array or a sequence of
    index sequences of varying lengths (each >= 3)."""
    if isinstance(arr, np.ndarray) and arr.dtype != object:
        if arr.ndim != 2:
            raise DatasetError(f"{name}: expected shape (M, k) or a list of index lists, got {arr.shape}")
        a = _index_array(name, arr, arr.shape[1])
        counts, conn = np.full(len(a), a.shape[1], np.int64), a.reshape(-1)
    else:
        rows = [_index_array(f"{name}[{i}]", np.asarray(r).reshape(-1), None) for i, r in enumerate(arr)]
        counts = np.array([len(r) for r in rows], np.int64)
        conn = np.concatenate(rows) if rows else np.zeros(0, np.int32)
    if np.any(counts < CELL_MIN_POINTS[CellType.POLYGON]):
        bad = int(np.flatnonzero(counts < CELL_MIN_POINTS[CellType.POLYGON])[0])
        raise DatasetError(f"{name}: polygon {bad} has {counts[bad]} points, expected at least 3")
    return conn, counts


class UnstructuredGrid(Dataset):
    """Points and cells of mixed VTK types stored VTK-style.

    Build from homogeneous blocks with :meth:`from_cells`.
    Hexahedra use VTK's vertex order (bottom quad counter-clockwise, then the top quad).

    Parameters
    ----------
    points : array_like, shape (N, 3)
        Finite positions; float32.
    cell_types : array_like, shape (M,) int
        :class:`CellType` codes.
    connectivity : array_like, shape (K,) int
        Point indices in [0, N) of every cell, cell after cell.
    offsets : array_like, shape (M + 1,) int
        Cell i is ``connectivity[offsets[i]:offsets[i + 1]]``; ``offsets[0] == 0``, ``offsets[-1] == K``.
    point_data : mapping of str to array_like, optional
        Attributes of shape (N,) or (N, C).
    cell_data : mapping of str to array_like, optional
        Attributes of shape (M,) or (M, C).

    Attributes
    ----------
    points : ndarray, shape (N, 3) float32
    cell_types : ndarray, shape (M,) uint8
    connectivity : ndarray, shape (K,) int32
    offsets : ndarray, shape (M + 1,) int64
    point_data, cell_data : dict of str to ndarray
        All arrays read-only.

    Raises
    ------
    DatasetError
        Unknown cell type, wrong point count of a cell, offsets not matching, index out of range, ...
    """

    def __init__(self, points, cell_types, connectivity, offsets, point_data: Mapping | None = None,
                 cell_data: Mapping | None = None):
        self.points = _as_array("UnstructuredGrid.points", points, np.float32, (-1, 3), finite=True)
        n = len(self.points)
        ct = np.asarray(cell_types)
        if ct.ndim != 1 or (ct.size and ct.dtype.kind not in "iu"):
            raise DatasetError(f"UnstructuredGrid.cell_types: expected (M,) integers, got {ct.shape} {ct.dtype}")
        unknown = set(np.unique(ct).tolist()) - set(CELL_NAMES)
        if unknown:
            raise DatasetError(f"UnstructuredGrid.cell_types: unsupported VTK cell types {sorted(unknown)}")
        self.cell_types = ct.astype(np.uint8)
        self.connectivity = _index_array("UnstructuredGrid.connectivity", connectivity, None).reshape(-1)
        self.offsets = np.asarray(offsets, dtype=np.int64).reshape(-1)
        m = len(self.cell_types)
        if len(self.offsets) != m + 1 or (m + 1 and self.offsets[0] != 0) or self.offsets[-1] != len(self.connectivity):
            raise DatasetError(
                f"UnstructuredGrid.offsets: expected {m + 1} offsets from 0 to {len(self.connectivity)}, got "
                f"{len(self.offsets)} ending at {self.offsets[-1] if len(self.offsets) else 'nothing'}")
        counts = np.diff(self.offsets)
        want = _NPOINTS_BY_CODE[self.cell_types]
        poly = self.cell_types == CellType.POLYGON
        wrong = (counts != want) & ~poly | (counts < CELL_MIN_POINTS[CellType.POLYGON]) & poly
        if m and np.any(wrong):
            bad = int(np.flatnonzero(wrong)[0])
            expect = "at least 3" if poly[bad] else str(want[bad])
            raise DatasetError(f"UnstructuredGrid: cell {bad} of type {CELL_NAMES[int(self.cell_types[bad])]} has "
                               f"{counts[bad]} points, expected {expect}")
        _check_indices("UnstructuredGrid.connectivity", self.connectivity, n)
        self.point_data = _check_attrs("UnstructuredGrid", "point_data", point_data, n)
        self.cell_data = _check_attrs("UnstructuredGrid", "cell_data", cell_data, m)
        _seal(self)

    @classmethod
    def from_cells(cls, points, cells: Mapping[str, np.ndarray] | Iterable[tuple[str, np.ndarray]],
                   point_data=None, cell_data=None) -> "UnstructuredGrid":
        """Build from homogeneous blocks of cells (cells numbered in block order).

        Parameters
        ----------
        points : array_like, shape (N, 3)
        cells : mapping or iterable of (str, array_like)
            ``{"tetra": (M1, 4), "hexahedron": (M2, 8), ...}``; names are those of :data:`CELL_NAMES`.
            Polygons: an (M, k) array (k >= 3) or a sequence of index sequences of varying lengths >= 3.
        point_data, cell_data : mapping of str to array_like, optional
            As the constructor (cell attributes of length M1 + M2 + ...).

        Returns
        -------
        UnstructuredGrid
        """
        items = list(cells.items()) if isinstance(cells, Mapping) else list(cells)
        types, conn, counts = [], [], []
        for name, arr in items:
            if name not in _NAME_TO_TYPE:
                raise DatasetError(f"UnstructuredGrid: unknown cell type {name!r} (known: {', '.join(_NAME_TO_TYPE)})")
            t = _NAME_TO_TYPE[name]
            if t == CellType.POLYGON:
                c, cnt = _polygon_block(f"UnstructuredGrid.cells[{name!r}]", arr)
                types.append(np.full(len(cnt), t, np.uint8))
                conn.append(c)
                counts.append(cnt)
                continue
            a = _index_array(f"UnstructuredGrid.cells[{name!r}]", arr, CELL_NPOINTS[t])
            types.append(np.full(len(a), t, np.uint8))
            conn.append(a.reshape(-1))
            counts.append(np.full(len(a), CELL_NPOINTS[t], np.int64))
        types = np.concatenate(types) if types else np.zeros(0, np.uint8)
        conn = np.concatenate(conn) if conn else np.zeros(0, np.int32)
        cnt = np.concatenate(counts) if counts else np.zeros(0, np.int64)
        offsets = np.concatenate([[0], np.cumsum(cnt)])
        return cls(points, types, conn, offsets, point_data, cell_data)

    @property
    def n_points(self) -> int:
        """Number of points N."""
        return len(self.points)

    @property
    def n_cells(self) -> int:
        """Number of cells M."""
        return len(self.cell_types)

    def cells_of_type(self, cell_type: int) -> tuple[np.ndarray, np.ndarray]:
        """The cells of one type.

        Parameters
        ----------
        cell_type : int
            A fixed-size :class:`CellType` code (polygons: :meth:`polygons`).

        Returns
        -------
        ids : ndarray, shape (k,) int64
            Their cell ids.
        connectivity : ndarray, shape (k, npts) int32
            Their point indices (npts from :data:`CELL_NPOINTS`).

        Raises
        ------
        DatasetError
            For :attr:`CellType.POLYGON`, whose cells have varying sizes.
        """
        if cell_type not in CELL_NPOINTS:
            raise DatasetError(f"UnstructuredGrid.cells_of_type: {CELL_NAMES.get(cell_type, cell_type)} cells have "
                               f"no fixed size; use polygons()")
        ids = np.flatnonzero(self.cell_types == cell_type)
        npts = CELL_NPOINTS[cell_type]
        if len(ids) == 0:
            return ids, np.zeros((0, npts), np.int32)
        idx = self.offsets[ids][:, None] + np.arange(npts)[None, :]
        return ids, self.connectivity[idx]

    def polygons(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The polygon cells.

        Returns
        -------
        ids : ndarray, shape (k,) int64
            Their cell ids, ascending.
        offsets : ndarray, shape (k + 1,) int64
            Polygon ``i`` is ``connectivity[offsets[i]:offsets[i + 1]]``.
        connectivity : ndarray, shape (K,) int32
            Their corners in order around each polygon.
        """
        ids = np.flatnonzero(self.cell_types == CellType.POLYGON)
        counts = self.offsets[ids + 1] - self.offsets[ids]
        offs = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        idx = np.repeat(self.offsets[ids] - offs[:-1], counts) + np.arange(offs[-1])
        return ids, offs, self.connectivity[idx]

    def cell_blocks(self) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """The cells grouped by type, in type-code order; polygons grouped by their number of corners
        (ascending), one block per size.

        Returns
        -------
        list of (str, ndarray, ndarray)
            ``(type name, cell ids (k,), connectivity (k, npts))`` for each type (polygon size) present.
        """
        out = []
        for t in sorted(set(np.unique(self.cell_types).tolist())):
            if t == CellType.POLYGON:
                ids = np.flatnonzero(self.cell_types == t)
                counts = self.offsets[ids + 1] - self.offsets[ids]
                for k in np.unique(counts).tolist():
                    sel = ids[counts == k]
                    out.append((CELL_NAMES[t], sel, self.connectivity[self.offsets[sel][:, None] + np.arange(k)]))
                continue
            ids, c = self.cells_of_type(t)
            out.append((CELL_NAMES[t], ids, c))
        return out

    def __repr__(self) -> str:
        types, counts = np.unique(self.cell_types, return_counts=True)
        kinds = ", ".join(f"{n} {CELL_NAMES[int(t)]}" for t, n in zip(types, counts))
        return f"UnstructuredGrid(points={self.n_points}, cells={self.n_cells}: {kinds or 'none'})"


def to_unstructured(ds: Dataset) -> UnstructuredGrid:
    """A dataset as an unstructured grid, for formats that store those (.vtu).

    Parameters
    ----------
    ds : Dataset
        A TriangleMesh (becomes triangle cells), a PointCloud (vertex cells; normals, radii and colors
        become point attributes) or an UnstructuredGrid (returned as is).

    Returns
    -------
    UnstructuredGrid

    Raises
    ------
    DatasetError
        For the structured grids.
    """
    if isinstance(ds, UnstructuredGrid):
        return ds
    if isinstance(ds, TriangleMesh):
        pd = dict(ds.point_data)
        if ds.normals is not None:
            pd.setdefault("normals", ds.normals)
        if ds.colors is not None:
            pd.setdefault("colors", ds.colors)
        return UnstructuredGrid.from_cells(ds.points, {"triangle": ds.faces}, pd, ds.cell_data)
    if isinstance(ds, PointCloud):
        pd = dict(ds.point_data)
        for name in ("normals", "radii", "colors"):
            a = getattr(ds, name)
            if a is not None:
                pd.setdefault(name, a)
        cells = {"vertex": np.arange(ds.n_points).reshape(-1, 1)}
        return UnstructuredGrid.from_cells(ds.points, cells, pd)
    raise DatasetError(f"cannot store a {type(ds).__name__} as an unstructured grid")


def describe(ds: Dataset) -> dict:
    """A JSON-ready summary (used by ``splatview info``).

    Parameters
    ----------
    ds : Dataset

    Returns
    -------
    dict
        ``type``, ``points``, ``faces``, ``cells``, ``bounds`` ([[x, y, z], [x, y, z]]), ``dims`` (with nt
        appended for a time axis) and ``spacing``/``origin`` (uniform grids), and ``attributes``: one dict
        per array (``name``, ``association``, ``dtype``, ``components``, ``range`` = finite [min, max]
        over all components, None when there is no finite value).
    """
    b = ds.bounds
    out: dict = {
        "type": type(ds).__name__,
        "points": int(ds.n_points),
        "faces": int(ds.n_faces) if isinstance(ds, TriangleMesh) else 0,
        "cells": int(ds.n_cells),
        "bounds": [[float(x) for x in b[0]], [float(x) for x in b[1]]],
        "dims": None,
        "spacing": None,
        "attributes": [],
    }
    if isinstance(ds, Grid):
        out["dims"] = list(ds.dims) + ([ds.n_times] if ds.times is not None else [])
        if isinstance(ds, ImageData):
            out["spacing"] = [float(s) for s in ds.spacing]
            out["origin"] = [float(s) for s in ds.origin]
    attrs = []
    named = []
    if isinstance(ds, (PointCloud, TriangleMesh)):
        for nm in ("normals", "radii", "colors"):
            a = getattr(ds, nm, None)
            if a is not None:
                named.append(("point", nm, a))
    named += [("point", k, v) for k, v in ds.point_data.items()]
    named += [("cell", k, v) for k, v in ds.cell_data.items()]
    for assoc, k, v in named:
        fin = v[np.isfinite(v)] if v.dtype.kind == "f" else v
        attrs.append({
            "name": k, "association": assoc, "dtype": str(v.dtype), "components": _ncomp(ds, v),
            "range": [float(fin.min()), float(fin.max())] if fin.size else None,
        })
    out["attributes"] = attrs
    return out

"""Transforms of any dataset's points (Telea 8.1): affine maps (a 4x4 matrix built from a translation,
rotation and scaling about a centre), and Barr's (1984) global deformations taper, twist and bend along an
axis, and data-driven warping (displacement along the normals by a scalar, or by a vector attribute).

Array functions map (N, 3) points to (N, 3) float64 points; the Dataset wrappers (:func:`transform`,
:func:`taper`, :func:`twist`, :func:`bend`, :func:`warp`) return a new dataset of the same kind with the same
cells, point and cell attributes, colors and radii, except:

* **ImageData / RectilinearGrid**: under a translation and positive scalings along the axes (a diagonal
  linear part with positive entries) they stay what they are (new origin and spacing, or coordinates);
  under any other map they become a :class:`StructuredGrid` of the same dimensions (attributes and time
  axis carried over unchanged, same point order).
* **Normals** (of a PointCloud or TriangleMesh) under an affine map with linear part A: multiplied by the
  inverse transpose ``A^-T`` and normalised again (so a mirror keeps them pointing outward from the
  mirrored surface only if the faces are reoriented too — faces are never changed, so a mirrored mesh's
  winding is reversed against its normals' sense; its stored normals stay geometrically correct). A
  singular A is refused when the dataset has normals. Under the non-affine maps a TriangleMesh's normals
  are recomputed from the moved faces; a PointCloud's are multiplied by ``J^-T`` of the map's Jacobian
  (central differences), normalised.
* **Vector attributes**: point_data arrays named in ``vectors=`` (3 components) are multiplied by A (by the
  Jacobian J under the non-affine maps); every other attribute is left as it is.
* **Radii** of a PointCloud: scaled by ``|det A|^(1/3)`` under an affine map, unchanged otherwise.

The deformations work along an axis ("x", "y", "z" or 0, 1, 2) with ``lo, hi`` the extent of the points
along it and ``t = (h - lo) / (hi - lo)`` (t = 0 everywhere for data flat along the axis, which is then
unchanged); the axis line passes through the centre of the points' bounding box across it:

* taper: the offset from the axis line is scaled by ``1 + (factor - 1) t``;
* twist: points rotate about the axis line by ``angle * t`` degrees (right-handed about +axis);
* bend: the axis segment is bent into a circular arc of ``angle`` degrees and the same length, in the
  plane of the axis and ``toward`` (the next axis cyclically by default: z bends toward +x, x toward +y,
  y toward +z); a point at offset u toward ``toward`` from the axis line goes to radius ``R - u`` from the
  arc's centre (``R = (hi - lo) / angle`` in radians), at the arc angle ``(h - lo) / R``; the third
  coordinate is unchanged. The axis keeps its arc length.
"""
from __future__ import annotations

import numpy as np

from splatview.algorithms.core.datasets import (
    Dataset,
    DatasetError,
    ImageData,
    PointCloud,
    RectilinearGrid,
    StructuredGrid,
    TriangleMesh,
    UnstructuredGrid,
)
from splatview.algorithms.core.validate import finite_number, positive_number
from splatview.algorithms.mesh.common import vertex_normals

__all__ = ["affine_matrix", "affine_points", "taper_points", "twist_points", "bend_points", "warp_points",
           "transform", "taper", "twist", "bend", "warp", "axis_index", "rotation_matrix"]

_AXES = {"x": 0, "y": 1, "z": 2}


# ----------------------------------------------------------------------------- arguments


def axis_index(axis, who: str = "transform") -> int:
    """An axis as 0, 1 or 2.

    Parameters
    ----------
    axis : {"x", "y", "z", 0, 1, 2}
    who : str
        The operation, as error messages name it.

    Returns
    -------
    int
    """
    if isinstance(axis, str) and axis.lower() in _AXES:
        return _AXES[axis.lower()]
    if isinstance(axis, (int, np.integer)) and not isinstance(axis, bool) and 0 <= int(axis) <= 2:
        return int(axis)
    raise DatasetError(f"{who}: axis must be 'x', 'y', 'z' or 0, 1, 2, got {axis!r}")


def _vec(name: str, value, n: int) -> np.ndarray:
    try:
        a = np.asarray(value, np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise DatasetError(f"{name} must be {n} numbers, got {value!r}") from None
    if a.size != n:
        raise DatasetError(f"{name} must be {n} numbers, got {a.size}")
    if not np.isfinite(a).all():
        raise DatasetError(f"{name} must be finite, got {[float(x) for x in a]}")
    return a


def _points(name: str, points) -> np.ndarray:
    try:
        p = np.asarray(points, np.float64)
    except (TypeError, ValueError):
        raise DatasetError(f"{name}: points must be a numeric (N, 3) array") from None
    if p.ndim != 2 or p.shape[1] != 3:
        raise DatasetError(f"{name}: expected points of shape (N, 3), got {p.shape}")
    if not np.isfinite(p).all():
        bad = int(np.flatnonzero(~np.isfinite(p).all(axis=1))[0])
        raise DatasetError(f"{name}: point {bad} has a non-finite coordinate")
    return p


def _matrix(matrix, who: str = "transform") -> np.ndarray:
    try:
        m = np.asarray(matrix, np.float64)
    except (TypeError, ValueError):
        raise DatasetError(f"{who}: the matrix must be a numeric 4x4 array") from None
    if m.shape == (3, 4):
        m = np.vstack([m, [0.0, 0.0, 0.0, 1.0]])
    if m.shape != (4, 4):
        raise DatasetError(f"{who}: expected a 4x4 (or 3x4) matrix, got shape {m.shape}")
    if not np.isfinite(m).all():
        raise DatasetError(f"{who}: the matrix has a non-finite entry")
    if np.abs(m[3] - [0.0, 0.0, 0.0, 1.0]).max() > 1e-12:
        raise DatasetError(f"{who}: the matrix's last row must be (0, 0, 0, 1) (an affine map), got {m[3].tolist()}")
    return m


# ----------------------------------------------------------------------------- affine


def rotation_matrix(axis, degrees: float) -> np.ndarray:
    """The rotation by ``degrees`` about ``axis`` (right-handed; Rodrigues' formula).

    Parameters
    ----------
    axis : (3,) float or {"x", "y", "z"}
        Direction of the axis (not necessarily unit; not zero).
    degrees : float

    Returns
    -------
    (3, 3) float64
    """
    if isinstance(axis, str):
        a = np.eye(3)[axis_index(axis, "rotate")]
    else:
        a = _vec("rotate: axis", axis, 3)
    length = np.linalg.norm(a)
    if length == 0:
        raise DatasetError("rotate: the rotation axis must not be zero")
    a = a / length
    t = np.radians(finite_number("rotate: angle", degrees))
    c, s = np.cos(t), np.sin(t)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return c * np.eye(3) + s * k + (1.0 - c) * np.outer(a, a)


def affine_matrix(*, translate=None, rotate=None, scale=None, center=None) -> np.ndarray:
    """The 4x4 matrix that scales, then rotates (both about ``center``), then translates.

    ``M = T(translate) T(center) R S T(-center)``; applied to column vectors ``(x, y, z, 1)``.

    Parameters
    ----------
    translate : (3,) float, optional
    rotate : (4,) float ``(axis_x, axis_y, axis_z, degrees)`` or (3, 3) rotation matrix, optional
        A matrix must be orthonormal with determinant +1 (to 1e-9).
    scale : float or (3,) float, optional
        Per-axis factors (one number: the same on each axis), none zero (negative factors mirror).
    center : (3,) float, optional
        The fixed point of the rotation and scaling (default the origin).

    Returns
    -------
    (4, 4) float64

    Raises
    ------
    DatasetError
        Wrong sizes, non-finite values, a zero scale, a zero rotation axis, a 3x3 that is not a rotation.
    """
    m = np.eye(4)
    c = np.zeros(3) if center is None else _vec("affine_matrix: center", center, 3)
    lin = np.eye(3)
    if scale is not None:
        if np.ndim(scale) == 0:
            s = np.full(3, finite_number("affine_matrix: scale", scale))
        else:
            s = _vec("affine_matrix: scale", scale, np.size(scale) if np.size(scale) == 1 else 3)
            s = np.broadcast_to(s, 3).copy()
        if (s == 0).any():
            raise DatasetError(f"affine_matrix: scale factors must not be zero, got {s.tolist()}")
        lin = np.diag(s)
    if rotate is not None:
        r = np.asarray(rotate, np.float64) if not isinstance(rotate, str) else None
        if r is not None and r.shape == (3, 3):
            if not np.isfinite(r).all():
                raise DatasetError("affine_matrix: the rotation matrix has a non-finite entry")
            if np.abs(r.T @ r - np.eye(3)).max() > 1e-9 or np.linalg.det(r) <= 0:
                raise DatasetError("affine_matrix: rotate must be a rotation matrix (orthonormal, determinant +1)")
        elif r is not None and r.size == 4:
            r = _vec("affine_matrix: rotate", r, 4)
            r = rotation_matrix(r[:3], r[3])
        else:
            raise DatasetError(f"affine_matrix: rotate must be (axis_x, axis_y, axis_z, degrees) or a 3x3 rotation, "
                               f"got {rotate!r}")
        lin = r @ lin
    m[:3, :3] = lin
    m[:3, 3] = c - lin @ c
    if translate is not None:
        m[:3, 3] += _vec("affine_matrix: translate", translate, 3)
    return m


def affine_points(points, matrix) -> np.ndarray:
    """Points mapped by a 4x4 affine matrix (column-vector convention: ``p' = A p + b``).

    Parameters
    ----------
    points : (N, 3) float array
    matrix : (4, 4) or (3, 4) float array
        Last row (0, 0, 0, 1).

    Returns
    -------
    (N, 3) float64

    Raises
    ------
    DatasetError
        Non-finite points or matrix, a projective last row, wrong shapes.
    """
    p = _points("affine_points", points)
    m = _matrix(matrix, "affine_points")
    return p @ m[:3, :3].T + m[:3, 3]


# ----------------------------------------------------------------------------- deformations


def _frame(p: np.ndarray, axis, extent=None, center=None, who: str = "transform"
           ) -> tuple[int, np.ndarray, float, float]:
    """The axis index, the centre of the points' box and their extent along the axis; ``extent`` and
    ``center``, when given, replace the measured ones."""
    ax = axis_index(axis)
    if len(p) == 0:
        c, lo, hi = np.zeros(3), 0.0, 0.0
    else:
        lo, hi = float(p[:, ax].min()), float(p[:, ax].max())
        c = 0.5 * (p.min(axis=0) + p.max(axis=0))
    if extent is not None:
        e = _vec(f"{who}: extent", extent, 2)
        if not e[1] > e[0]:
            raise DatasetError(f"{who}: extent must be (lo, hi) with lo < hi, got {e.tolist()}")
        lo, hi = float(e[0]), float(e[1])
    if center is not None:
        c = _vec(f"{who}: center", center, 3)
    return ax, c, lo, hi


def _param(h: np.ndarray, lo: float, hi: float) -> np.ndarray:
    return (h - lo) / (hi - lo) if hi > lo else np.zeros_like(h)


def taper_points(points, axis="z", factor: float = 1.0, *, extent=None, center=None) -> np.ndarray:
    """Scale the cross-section linearly along an axis: by 1 at the low end, by ``factor`` at the high end.

    Parameters
    ----------
    points : (N, 3) float array
    axis : {"x", "y", "z", 0, 1, 2}
    factor : float
        > 0.
    extent : (lo, hi), optional
        The range along the axis over which t goes from 0 to 1 (default the points' extent).
    center : (3,) float, optional
        A point of the axis line (default the centre of the points' bounding box).

    Returns
    -------
    (N, 3) float64

    Raises
    ------
    DatasetError
        Non-finite points, unknown axis, a factor that is not a finite number > 0.
    """
    p = _points("taper", points)
    f = positive_number("taper: factor", factor)
    ax, c, lo, hi = _frame(p, axis, extent, center, "taper")
    s = 1.0 + (f - 1.0) * _param(p[:, ax], lo, hi)
    out = c + (p - c) * s[:, None]
    out[:, ax] = p[:, ax]
    return out


def twist_points(points, axis="z", angle: float = 0.0, *, extent=None, center=None) -> np.ndarray:
    """Rotate about the axis line by an angle growing linearly along it: 0 at the low end, ``angle`` degrees
    at the high end (right-handed about the positive axis).

    Parameters
    ----------
    points : (N, 3) float array
    axis : {"x", "y", "z", 0, 1, 2}
    angle : float
        Degrees over the extent.
    extent : (lo, hi), optional
        As :func:`taper_points`.
    center : (3,) float, optional
        As :func:`taper_points`.

    Returns
    -------
    (N, 3) float64

    Raises
    ------
    DatasetError
        Non-finite points or angle, unknown axis.
    """
    p = _points("twist", points)
    a = np.radians(finite_number("twist: angle", angle))
    ax, c, lo, hi = _frame(p, axis, extent, center, "twist")
    i, j = (ax + 1) % 3, (ax + 2) % 3
    th = a * _param(p[:, ax], lo, hi)
    co, si = np.cos(th), np.sin(th)
    u, v = p[:, i] - c[i], p[:, j] - c[j]
    out = p.copy()
    out[:, i] = c[i] + co * u - si * v
    out[:, j] = c[j] + si * u + co * v
    return out


def bend_points(points, axis="z", angle: float = 0.0, *, toward=None, extent=None, center=None) -> np.ndarray:
    """Bend the axis into a circular arc of ``angle`` degrees (Barr 1984; see the module notes).

    Parameters
    ----------
    points : (N, 3) float array
    axis : {"x", "y", "z", 0, 1, 2}
        The axis that is bent.
    angle : float
        Degrees the arc turns through, in [-360, 360] (negative: bend toward ``-toward``).
    toward : {"x", "y", "z", 0, 1, 2}, optional
        The direction the axis bends to (not ``axis``); default the next axis cyclically.
    extent : (lo, hi), optional
        As :func:`taper_points`.
    center : (3,) float, optional
        As :func:`taper_points`.

    Returns
    -------
    (N, 3) float64

    Raises
    ------
    DatasetError
        Non-finite points or angle, an angle beyond one turn, unknown axes, ``toward`` equal to ``axis``.
    """
    p = _points("bend", points)
    deg = finite_number("bend: angle", angle)
    if abs(deg) > 360.0:
        raise DatasetError(f"bend: angle must lie in [-360, 360] degrees, got {angle!r}")
    ax, c, lo, hi = _frame(p, axis, extent, center, "bend")
    to = (ax + 1) % 3 if toward is None else axis_index(toward, "bend")
    if to == ax:
        raise DatasetError("bend: toward must be another axis than the bent one")
    theta = np.radians(deg)
    if theta == 0.0 or hi <= lo:
        return p.copy()
    r = (hi - lo) / theta
    s = p[:, ax] - lo
    u = p[:, to] - c[to]
    phi = s / r
    rad = r - u
    out = p.copy()
    out[:, to] = c[to] + r - rad * np.cos(phi)
    out[:, ax] = lo + rad * np.sin(phi)
    return out


def warp_points(points, displacement, factor: float = 1.0) -> np.ndarray:
    """Points moved by ``factor`` times a displacement.

    Parameters
    ----------
    points : (N, 3) float array
    displacement : (N, 3) float array
        E.g. a vector attribute, or unit normals times a scalar.
    factor : float

    Returns
    -------
    (N, 3) float64

    Raises
    ------
    DatasetError
        Non-finite points, displacements or factor, mismatched shapes.
    """
    p = _points("warp", points)
    d = _points("warp: displacement", displacement)
    if d.shape != p.shape:
        raise DatasetError(f"warp: displacement of shape {d.shape} does not match the points {p.shape}")
    return p + finite_number("warp: factor", factor) * d


# ----------------------------------------------------------------------------- datasets


def _dataset_points(ds: Dataset) -> np.ndarray:
    """The points of any dataset as float64 (grids: x fastest, computed in float64)."""
    if isinstance(ds, ImageData | RectilinearGrid):
        g = np.meshgrid(*[np.asarray(ds.axis_coords(a), np.float64) for a in range(3)], indexing="ij")
        return np.stack([x.reshape(-1, order="F") for x in g], axis=1)
    if isinstance(ds, StructuredGrid):
        return np.asarray(ds.grid_points, np.float64).reshape(-1, 3, order="F")
    if isinstance(ds, PointCloud | TriangleMesh | UnstructuredGrid):
        return np.asarray(ds.points, np.float64)
    raise DatasetError(f"transform: expected a dataset, got {type(ds).__name__}")


def _vector_fields(ds: Dataset, vectors, who: str) -> dict[str, np.ndarray]:
    names = (vectors,) if isinstance(vectors, str) else tuple(vectors or ())
    out = {}
    for name in names:
        if name not in ds.point_data:
            have = ", ".join(sorted(ds.point_data)) or "none"
            raise DatasetError(f"{who}: no point attribute {name!r} (have: {have})")
        a = np.asarray(ds.point_data[name])
        if isinstance(ds, StructuredGrid | ImageData | RectilinearGrid):
            if ds.times is not None or a.ndim != 4 or a.shape[-1] != 3:
                raise DatasetError(f"{who}: point attribute {name!r} is not a 3-component vector without a time axis")
            a = ds.flat(a)
        elif a.ndim != 2 or a.shape[1] != 3:
            raise DatasetError(f"{who}: point attribute {name!r} is not a 3-component vector (shape {a.shape})")
        out[name] = a.astype(np.float64)
    return out


def _unit(a: np.ndarray) -> np.ndarray:
    ln = np.linalg.norm(a, axis=-1, keepdims=True)
    return np.divide(a, ln, out=np.zeros_like(a), where=ln > 0)


def _rebuild(ds: Dataset, p: np.ndarray, *, normals=None, vectors=None, radii=None, keep_grid=None) -> Dataset:
    """The dataset of the same kind with new points; ``keep_grid`` (origin, spacing) or coordinate arrays keep
    an ImageData / RectilinearGrid axis-aligned."""
    vectors = vectors or {}
    if isinstance(ds, ImageData | RectilinearGrid | StructuredGrid):
        pd = dict(ds.point_data)
        for name, a in vectors.items():
            pd[name] = a.astype(ds.point_data[name].dtype).reshape(ds.dims + (3,), order="F")
        if keep_grid is not None and isinstance(ds, ImageData):
            return ImageData(ds.dims, keep_grid[0], keep_grid[1], point_data=pd, cell_data=ds.cell_data,
                             times=ds.times)
        if keep_grid is not None and isinstance(ds, RectilinearGrid):
            return RectilinearGrid(*keep_grid, point_data=pd, cell_data=ds.cell_data, times=ds.times)
        return StructuredGrid(p.reshape(ds.dims + (3,), order="F"), point_data=pd, cell_data=ds.cell_data,
                              times=ds.times)
    pd = dict(ds.point_data)
    for name, a in vectors.items():
        pd[name] = a.astype(ds.point_data[name].dtype)
    if isinstance(ds, PointCloud):
        return ds.replace(points=p, normals=normals if normals is not None else ds.normals,
                          radii=radii if radii is not None else ds.radii, point_data=pd)
    if isinstance(ds, TriangleMesh):
        return ds.replace(points=p, normals=normals if normals is not None else ds.normals, point_data=pd)
    return UnstructuredGrid(p, ds.cell_types, ds.connectivity, ds.offsets, point_data=pd, cell_data=ds.cell_data)


def transform(ds: Dataset, matrix, *, vectors=()) -> Dataset:
    """A dataset with its points mapped by a 4x4 affine matrix (see the module notes for what happens to
    grids, normals, vector attributes and radii).

    Parameters
    ----------
    ds : Dataset
        Any dataset.
    matrix : (4, 4) or (3, 4) float array
        E.g. from :func:`affine_matrix`.
    vectors : str or sequence of str
        Names of 3-component point attributes to multiply by the linear part.

    Returns
    -------
    Dataset
        The same kind, except an ImageData or RectilinearGrid under a map that is not a translation with
        positive axis scalings: a StructuredGrid.

    Raises
    ------
    DatasetError
        A bad matrix, a singular one when the dataset has normals, unknown vector attributes.
    """
    m = _matrix(matrix)
    a, b = m[:3, :3], m[:3, 3]
    vec = {k: v @ a.T for k, v in _vector_fields(ds, vectors, "transform").items()}
    diag = np.abs(a - np.diag(np.diag(a))).max() == 0 and (np.diag(a) > 0).all()
    if isinstance(ds, ImageData) and diag:
        return _rebuild(ds, None, vectors=vec, keep_grid=(np.diag(a) * ds.origin + b, np.diag(a) * ds.spacing))
    if isinstance(ds, RectilinearGrid) and diag:
        coords = [np.asarray(ds.axis_coords(k), np.float64) * a[k, k] + b[k] for k in range(3)]
        return _rebuild(ds, None, vectors=vec, keep_grid=coords)
    p = _dataset_points(ds) @ a.T + b
    normals = radii = None
    if getattr(ds, "normals", None) is not None:
        det = np.linalg.det(a)
        if abs(det) <= 1e-12 * max(np.abs(a).max(), 1e-300) ** 3:
            raise DatasetError("transform: the matrix is singular, so the normals cannot be transformed "
                               "(they need its inverse)")
        normals = _unit(np.asarray(ds.normals, np.float64) @ np.linalg.inv(a))
    if isinstance(ds, PointCloud) and ds.radii is not None:
        radii = np.asarray(ds.radii, np.float64) * abs(np.linalg.det(a)) ** (1.0 / 3.0)
    return _rebuild(ds, p, normals=normals, vectors=vec, radii=radii)


def _deform(ds: Dataset, fn, vectors, who: str) -> Dataset:
    """Apply a point map ``fn(P) -> P'`` to a dataset; normals and vectors by the Jacobian where needed."""
    p0 = _dataset_points(ds)
    p = fn(p0)
    fields = _vector_fields(ds, vectors, who)
    need_j = bool(fields) or (isinstance(ds, PointCloud) and ds.normals is not None)
    normals = None
    if need_j and len(p0):
        ext = p0.max(axis=0) - p0.min(axis=0)
        h = 1e-6 * max(float(ext.max()), 1e-12)
        jac = np.empty((len(p0), 3, 3))
        for k in range(3):
            e = np.zeros(3)
            e[k] = h
            jac[:, :, k] = (fn(p0 + e) - fn(p0 - e)) / (2 * h)
        fields = {k: np.einsum("nij,nj->ni", jac, v) for k, v in fields.items()}
        if isinstance(ds, PointCloud) and ds.normals is not None:
            det = np.linalg.det(jac)
            ok = np.abs(det) > 1e-300
            n = np.zeros((len(p0), 3))
            # J^-T n = solve(J^T, n)
            jt = np.transpose(jac[ok], (0, 2, 1))
            n[ok] = np.linalg.solve(jt, np.asarray(ds.normals, np.float64)[ok][..., None])[..., 0]
            normals = _unit(n)
    if isinstance(ds, TriangleMesh) and ds.normals is not None:
        normals = vertex_normals(p, np.asarray(ds.faces, np.int64)) if ds.n_faces else np.asarray(ds.normals)
    return _rebuild(ds, p, normals=normals, vectors=fields)


def taper(ds: Dataset, axis="z", factor: float = 1.0, *, vectors=()) -> Dataset:
    """A dataset tapered along an axis (:func:`taper_points`).

    Parameters
    ----------
    ds : Dataset
    axis : {"x", "y", "z", 0, 1, 2}
    factor : float
        Cross-section scale at the high end of the axis (> 0).
    vectors : str or sequence of str
        3-component point attributes to map by the Jacobian.

    Returns
    -------
    Dataset
        Grids become StructuredGrids.
    """
    axis_index(axis, "taper")
    positive_number("taper: factor", factor)
    return _deform(ds, lambda p: _fixed(taper_points, p, ds, axis, factor), vectors, "taper")


def twist(ds: Dataset, axis="z", angle: float = 0.0, *, vectors=()) -> Dataset:
    """A dataset twisted about an axis (:func:`twist_points`).

    Parameters
    ----------
    ds : Dataset
    axis : {"x", "y", "z", 0, 1, 2}
    angle : float
        Degrees at the high end of the axis.
    vectors : str or sequence of str
        3-component point attributes to map by the Jacobian.

    Returns
    -------
    Dataset
        Grids become StructuredGrids.
    """
    axis_index(axis, "twist")
    finite_number("twist: angle", angle)
    return _deform(ds, lambda p: _fixed(twist_points, p, ds, axis, angle), vectors, "twist")


def bend(ds: Dataset, axis="z", angle: float = 0.0, *, toward=None, vectors=()) -> Dataset:
    """A dataset bent along an axis (:func:`bend_points`).

    Parameters
    ----------
    ds : Dataset
    axis : {"x", "y", "z", 0, 1, 2}
    angle : float
        Degrees the axis turns through, in [-360, 360].
    toward : {"x", "y", "z", 0, 1, 2}, optional
        Direction of the bend (default the next axis).
    vectors : str or sequence of str
        3-component point attributes to map by the Jacobian.

    Returns
    -------
    Dataset
        Grids become StructuredGrids.
    """
    axis_index(axis, "bend")
    finite_number("bend: angle", angle)
    return _deform(ds, lambda p: _fixed(bend_points, p, ds, axis, angle, toward=toward), vectors, "bend")


def _frame_of(ds: Dataset, axis):
    """The frame (centre, extent) of the dataset's own points, so that the Jacobian's shifted copies of the
    points use the same map."""
    return ds.cached(("transform_frame", axis_index(axis)), lambda: _frame(_dataset_points(ds), axis)[1:])


def _fixed(fn, p, ds, axis, amount, **kw):
    c, lo, hi = _frame_of(ds, axis)
    ext = (lo, hi) if hi > lo else None
    if ext is None:
        return p.copy()
    return fn(p, axis, amount, extent=ext, center=c, **kw)


def warp(ds: Dataset, scalar: str | None = None, vector: str | None = None, factor: float = 1.0, *,
         normal=None) -> Dataset:
    """A dataset with its points displaced by ``factor`` times a scalar attribute along the normals, or by
    ``factor`` times a vector point attribute.

    Parameters
    ----------
    ds : Dataset
    scalar : str, optional
        A 1-component point attribute; the points move along the vertex normals of a TriangleMesh (stored,
        else area-weighted from the faces), the normals of a PointCloud, or ``normal`` when given (the only
        choice for grids and clouds without normals).
    vector : str, optional
        A 3-component point attribute (exactly one of ``scalar`` and ``vector``).
    factor : float
    normal : (3,) float, optional
        A fixed direction for the scalar warp (normalised).

    Returns
    -------
    Dataset
        Grids become StructuredGrids; a TriangleMesh's stored normals are recomputed from the moved faces,
        a PointCloud's are kept.

    Raises
    ------
    DatasetError
        Neither or both of scalar and vector, unknown or wrongly shaped attributes, non-finite values, a scalar
        warp of a dataset without normals and no ``normal`` given.
    """
    f = finite_number("warp: factor", factor)
    if (scalar is None) == (vector is None):
        raise DatasetError("warp: give exactly one of scalar (along the normals) and vector")
    p = _dataset_points(ds)
    grid = isinstance(ds, ImageData | RectilinearGrid | StructuredGrid)
    if vector is not None:
        d = _vector_fields(ds, vector, "warp")[vector]
    else:
        if scalar not in ds.point_data:
            have = ", ".join(sorted(ds.point_data)) or "none"
            raise DatasetError(f"warp: no point attribute {scalar!r} (have: {have})")
        s = np.asarray(ds.point_data[scalar], np.float64)
        if grid:
            if ds.times is not None or s.ndim != 3:
                raise DatasetError(f"warp: point attribute {scalar!r} is not a scalar without a time axis")
            s = ds.flat(s)
        elif s.ndim == 2 and s.shape[1] == 1:
            s = s[:, 0]
        if s.ndim != 1:
            raise DatasetError(f"warp: point attribute {scalar!r} is not a scalar (shape {s.shape})")
        if normal is not None:
            nv = _vec("warp: normal", normal, 3)
            if not np.linalg.norm(nv) > 0:
                raise DatasetError("warp: normal must not be zero")
            nrm = np.broadcast_to(nv / np.linalg.norm(nv), p.shape)
        elif isinstance(ds, TriangleMesh):
            nrm = (np.asarray(ds.normals, np.float64) if ds.normals is not None
                   else vertex_normals(p, np.asarray(ds.faces, np.int64)))
        elif isinstance(ds, PointCloud) and ds.normals is not None:
            nrm = np.asarray(ds.normals, np.float64)
        else:
            raise DatasetError(f"warp: a {type(ds).__name__} without normals needs normal=(x, y, z) for a scalar warp")
        d = nrm * s[:, None]
    if not np.isfinite(d).all():
        raise DatasetError(f"warp: attribute {scalar or vector!r} has non-finite values")
    out = warp_points(p, d, f)
    normals = None
    if isinstance(ds, TriangleMesh) and ds.normals is not None and ds.n_faces:
        normals = vertex_normals(out, np.asarray(ds.faces, np.int64))
    return _rebuild(ds, out, normals=normals)

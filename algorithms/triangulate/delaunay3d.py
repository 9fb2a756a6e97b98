"""Delaunay tetrahedralization of scattered 3-D points.

:func:`delaunay_3d_arrays` takes (N, 3) points and returns a
:class:`~splatview.algorithms.triangulate.sites.Triangulation`; :func:`delaunay_3d` wraps it for datasets
and returns an :class:`~splatview.algorithms.core.datasets.UnstructuredGrid` of tetrahedra with the point
attributes carried over.

Input handling (both engines):

* NaN / inf coordinates, fewer than 4 distinct points, all points collinear or coplanar: a
  :class:`DatasetError` with one line (coplanarity is decided by the exact orientation predicate, so
  points that are coplanar only up to rounding still get a tetrahedralization).
* Coordinates of magnitude beyond 2^±40 are scaled by a power of two before the predicates run (exact,
  unless much smaller coordinates of the same set underflow).
* Exact duplicates are merged into their first occurrence (``Triangulation.inverse``,
  ``n_duplicates``).
* Tetrahedra come out positively oriented (``det[b - a, c - a, d - a] > 0``: seen from ``d``, ``a, b, c``
  turn counter-clockwise; VTK's convention); ``neighbors[i, j]`` is the tetrahedron across the face
  opposite vertex ``j``, -1 on the hull.

Engines:

``"numba"`` (the default, ``"auto"``)
    Our incremental Bowyer-Watson engine (:mod:`._delaunay3d`) with exact adaptive predicates and a
    symbolic perturbation of the insphere test (:mod:`._predicates3d`): every input point (after merging
    exact duplicates) is a vertex, every tetrahedron has positive volume, and cospherical input (grids)
    gets one consistent Delaunay tetrahedralization (ties between cospherical points broken by a fixed,
    seeded order of the points, so the same input always gives the same output).
``"qhull"``
    scipy's ``scipy.spatial.Delaunay`` (options ``Qbb Qc Qz Q12 Qt``). On degenerate input (grids,
    cospherical points) Qhull's triangulated output may contain flat tetrahedra of zero volume; they are
    kept, because dropping them would leave faces unmatched. Points Qhull considers coplanar with a facet
    (nearly coincident points) may be left out of every tetrahedron.
"""
from __future__ import annotations

import numpy as np

from splatview.algorithms.core.attributes import composed_index, flat_point_data
from splatview.algorithms.core.datasets import Dataset, DatasetError, UnstructuredGrid
from splatview.algorithms.core.progress import CancelToken, ProgressFn, report
from splatview.algorithms.triangulate._delaunay3d import tetrahedralize
from splatview.algorithms.triangulate._predicates3d import orient3d_many
from splatview.algorithms.triangulate.sites import Triangulation, merge_duplicates, prepare_sites

__all__ = ["delaunay_3d_arrays", "delaunay_3d", "ENGINES"]

#: the engines :func:`delaunay_3d_arrays` accepts ("auto" picks the default)
ENGINES = ("auto", "numba", "qhull")
QHULL_OPTIONS = "Qbb Qc Qz Q12 Qt"
#: the numba engine numbers tetrahedra and their faces in 32 bits (about 7 tetrahedra per point)
MAX_POINTS = 50_000_000


def _check_spread(p: np.ndarray, name: str) -> tuple[int, int, int, int]:
    """Four of the distinct points ``p`` (K >= 4) spanning a tetrahedron, far apart; DatasetError when they
    are all collinear or all coplanar (exact test)."""
    k = len(p)
    c = p.mean(axis=0)
    i0 = int(np.argmax(((p - c) ** 2).sum(axis=1)))
    d0 = p - p[i0]
    i1 = int(np.argmax((d0 ** 2).sum(axis=1)))
    u = p[i1] - p[i0]
    cr = np.cross(d0, u)
    i2 = int(np.argmax((cr ** 2).sum(axis=1)))
    # orientation of every point against the triangle (i0, i1, i2); all exactly zero = coplanar
    o = orient3d_many(p, i0, i1, i2)
    if np.any(o != 0):
        return i0, i1, i2, int(np.argmax(np.abs(o)))
    # collinear points are coplanar too; name them so when the (rounded) cross products all vanish
    what = "collinear" if not np.any(cr) else "coplanar"
    raise DatasetError(f"{name}: all {k} distinct points are {what}")


def _scaled(p: np.ndarray) -> np.ndarray:
    """``p`` times a power of two bringing its largest magnitude into [0.5, 1) when that is beyond 2^±40,
    so the predicates' products neither overflow nor underflow (exact unless tiny coordinates underflow)."""
    m = float(np.abs(p).max())
    if m == 0.0 or 2.0 ** -40 <= m <= 2.0 ** 40:
        return p
    return np.ldexp(p, -np.frexp(m)[1])


def _qhull(p: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray]:
    from scipy.spatial import Delaunay, QhullError  # scipy is a dependency; imported here to keep import light

    try:
        d = Delaunay(p, qhull_options=QHULL_OPTIONS)
    except QhullError as exc:
        first = next((ln.strip() for ln in str(exc).splitlines() if ln.strip()), "Qhull failed")
        raise DatasetError(f"{name}: Qhull could not tetrahedralize the points ({first})") from None
    return np.ascontiguousarray(d.simplices, np.int32), np.ascontiguousarray(d.neighbors, np.int32)


def _orient_positive(p: np.ndarray, simplices: np.ndarray, neighbors: np.ndarray) -> None:
    """Swap vertices 0 and 1 (and their neighbors) of negatively oriented tetrahedra, in place."""
    if len(simplices) == 0:
        return
    a, b, c, d = (p[simplices[:, j]] for j in range(4))
    vol = np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a)
    neg = vol < 0
    simplices[neg, 0], simplices[neg, 1] = simplices[neg, 1], simplices[neg, 0].copy()
    neighbors[neg, 0], neighbors[neg, 1] = neighbors[neg, 1], neighbors[neg, 0].copy()


def delaunay_3d_arrays(points, *, engine: str = "auto", progress: ProgressFn | None = None,
                       cancel: CancelToken | None = None) -> Triangulation:
    """Delaunay tetrahedralization of 3-D points.

    Parameters
    ----------
    points : array_like, shape (N, 3)
        Finite coordinates; exact duplicates are merged.
    engine : {"auto", "numba", "qhull"}
        Which implementation runs (see the module docstring); "auto" is "numba".
    progress : callable (fraction, message) -> None, optional
        Progress callback.
    cancel : CancelToken, optional
        Checked between the steps.

    Returns
    -------
    Triangulation
        ``points`` (K, 3) float64, ``simplices`` (M, 4) int32 positively oriented, ``neighbors`` (M, 4)
        int32, ``point_index`` (K,) int64, ``inverse`` (N,) int64, ``n_duplicates``.

    Raises
    ------
    DatasetError
        Bad shape, NaN/inf, fewer than 4 distinct points, all points collinear or coplanar, unknown engine,
        more than :data:`MAX_POINTS` distinct points for the numba engine.
    """
    name = "delaunay_3d: points"
    if engine not in ENGINES:
        raise DatasetError(f"delaunay_3d: engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    p, _ = prepare_sites(points, dims=3, name=name)
    report(progress, cancel, 0.0, "merging duplicates")
    uniq, point_index, inverse = merge_duplicates(p)
    k = len(uniq)
    if k < 4:
        raise DatasetError(f"{name}: need at least 4 distinct points, got {k}"
                           + (f" ({len(p)} before merging duplicates)" if len(p) != k else ""))
    if engine != "qhull" and k > MAX_POINTS:
        raise DatasetError(f"{name}: at most {MAX_POINTS:,} distinct points (32-bit tetrahedron ids), got {k:,}")
    work = _scaled(uniq)
    first = _check_spread(work, name)
    report(progress, cancel, 0.05, "tetrahedralizing")
    if engine == "qhull":
        simplices, neighbors = _qhull(work, name)
        report(progress, cancel, 0.95, "orienting")
        _orient_positive(work, simplices, neighbors)
    else:
        simplices, neighbors = tetrahedralize(
            work, first, report=lambda f: report(progress, cancel, 0.05 + 0.9 * f, "inserting points"))
    report(progress, cancel, 1.0, "done")
    return Triangulation(uniq, simplices, neighbors, point_index, inverse, int(len(p) - k))


def delaunay_3d(ds: Dataset, *, engine: str = "auto", progress: ProgressFn | None = None,
                cancel: CancelToken | None = None) -> UnstructuredGrid:
    """Delaunay tetrahedralization of a dataset's points.

    Parameters
    ----------
    ds : Dataset
        Any dataset with points (a point cloud, a mesh, a grid); its point attributes are carried over.
    engine : {"auto", "numba", "qhull"}
        As :func:`delaunay_3d_arrays`.
    progress : callable (fraction, message) -> None, optional
        Progress callback.
    cancel : CancelToken, optional
        Cancellation token.

    Returns
    -------
    UnstructuredGrid
        Tetra cells over the distinct points of ``ds`` (positively oriented); point attributes subset to
        the kept points, plus ``source_index`` (K,) int64: each kept point's index in ``ds`` (composed with
        ``ds``'s own ``source_index`` when it has one); cell attribute ``neighbors`` (M, 4) int32: the
        tetrahedron across the face opposite each vertex, -1 on the hull.

    Raises
    ------
    DatasetError
        As :func:`delaunay_3d_arrays`.
    """
    tri = delaunay_3d_arrays(np.asarray(ds.points, np.float64), engine=engine, progress=progress, cancel=cancel)
    src = flat_point_data(ds)
    pd = {k: np.asarray(v)[tri.point_index] for k, v in src.items()}
    pd["source_index"] = composed_index(src, "source_index", tri.point_index)
    return UnstructuredGrid.from_cells(tri.points, {"tetra": tri.simplices}, point_data=pd,
                                       cell_data={"neighbors": tri.neighbors})

"""2-D Delaunay triangulation of scattered points.

Our own engine (:mod:`._delaunay2d`): incremental Bowyer-Watson insertion in a biased randomized order
sorted along a Hilbert curve, a ghost vertex for the hull, and adaptive exact predicates, so the result
is exactly Delaunay for the given doubles, whatever the degeneracies (cocircular lattices, collinear
runs, points 1e-12 apart). Where four or more points are cocircular the triangulation is one of the
valid ones. Exact duplicates are merged into their first occurrence and counted.
"""
from __future__ import annotations

import numpy as np

from splatview.algorithms.core.datasets import Dataset, DatasetError, TriangleMesh
from splatview.algorithms.core.progress import CancelToken, ProgressFn, report

from . import _delaunay2d as _d
from .sites import Triangulation, merge_duplicates, prepare_sites

__all__ = ["delaunay_2d_arrays", "delaunay_2d"]

#: insertions between two progress reports
CHUNK = 1 << 16
#: the engine's int32 triangle and mark arrays hold up to this many points
MAX_POINTS = 1 << 29


def _triangulate(xy: np.ndarray, progress, cancel, who: str) -> Triangulation:
    n = len(xy)
    if n < 3:
        raise DatasetError(f"{who}: needs at least 3 distinct points, got {n} point{'s' * (n != 1)}")
    if n > MAX_POINTS:
        raise DatasetError(f"{who}: at most {MAX_POINTS:,} points, got {n:,}")
    report(progress, cancel, 0.0, "sorting sites")
    seq = _d.insertion_order(xy, 0)
    P = _d.gather_rows(xy, seq)
    # the predicates are exact while their products neither overflow nor underflow: bring far-out or
    # tiny coordinates near 1 by a power of two (exact, so the triangulation is that of the input)
    big = float(np.abs(P).max())
    if big > 2.0 ** 100 or 0 < big < 2.0 ** -100:
        P *= 2.0 ** -np.frexp(big)[1]
    j, k = _d.find_initial(P)
    if j < 0:
        raise DatasetError(f"{who}: needs at least 3 distinct points, got 1 distinct point ({n} given)")
    if k < 0:
        if len(merge_duplicates(P)[0]) < 3:
            raise DatasetError(f"{who}: needs at least 3 distinct points, got 2 distinct points ({n} given)")
        raise DatasetError(f"{who}: all {n} points are collinear")
    if (j, k) != (1, 2):                                # the first non-degenerate triangle goes first
        front = np.array([0, j, k])
        rest = np.ones(n, bool)
        rest[front] = False
        perm = np.concatenate([front, np.flatnonzero(rest)])
        seq = seq[perm]
        P = np.ascontiguousarray(P[perm])
    cap = 2 * n + 2
    mesh = np.empty((cap, 6), np.int32)
    mark = np.full(cap, -1, np.int32)
    vstart = np.zeros(n + 1, np.int32)
    dup = np.full(n, -1, np.int32)
    state = np.zeros(2, np.int64)
    _d.init_mesh(P, mesh, state)
    lo = 3
    while lo < n:
        hi = min(n, lo + CHUNK)
        status = _d.insert_range(P, mesh, mark, vstart, dup, state, lo, hi)
        if status != _d.OK:
            raise RuntimeError(f"{who}: internal error {status} while inserting point {lo}..{hi}")
        lo = hi
        report(progress, cancel, lo / n, f"inserted {lo:,} of {n:,} sites")
    # kept vertices numbered in input order; each represented by the first occurrence of its coordinates
    isdup = dup >= 0
    n_dup = int(isdup.sum())
    vid = np.empty(n + 1, np.int64)
    vid[n] = -1
    if n_dup == 0:
        point_index = np.arange(n, dtype=np.int64)
        vid[:n] = seq
        inverse = point_index.copy()
    else:
        rep = seq.copy()                                # input index representing each P slot
        np.minimum.at(rep, dup[isdup], seq[isdup])
        kept = np.flatnonzero(~isdup)
        keep_in = np.zeros(n, bool)
        keep_in[rep[kept]] = True
        point_index = np.flatnonzero(keep_in).astype(np.int64)
        rank = np.cumsum(keep_in) - 1
        vid[kept] = rank[rep[kept]]
        vid[:n][isdup] = vid[dup[isdup]]
        inverse = np.empty(n, np.int64)
        inverse[seq] = vid[:n]
    simplices, neighbors = _d.extract(mesh, int(state[0]), n, vid.astype(np.int32))
    report(progress, cancel, 1.0, f"{len(simplices):,} triangles")
    return Triangulation(points=xy if n_dup == 0 else xy[point_index], simplices=simplices, neighbors=neighbors,
                         point_index=point_index, inverse=inverse, n_duplicates=n_dup)


def delaunay_2d_arrays(points, *, progress: ProgressFn | None = None,
                       cancel: CancelToken | None = None) -> Triangulation:
    """Delaunay triangulation of 2-D points.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        Site coordinates, finite.
    progress : callable (fraction, message) -> None, optional
        Called about every 65,536 insertions.
    cancel : CancelToken, optional
        Checked at the same moments; raises :class:`~splatview.algorithms.core.progress.Cancelled`.

    Returns
    -------
    Triangulation
        ``points`` (K, 2) float64 the distinct sites in input order, ``simplices`` (M, 3) int32
        counter-clockwise, ``neighbors`` (M, 3) int32 (opposite each vertex, -1 on the hull),
        ``point_index`` (K,) and ``inverse`` (N,) int64, ``n_duplicates``. M = 2K - 2 - h for h hull
        vertices (collinear hull points included).

    Raises
    ------
    DatasetError
        Wrong shape, NaN/inf (naming the row), fewer than 3 distinct points, all points collinear.
    """
    p = np.asarray(points)
    if p.ndim != 2 or p.shape[1] != 2:
        raise DatasetError(f"delaunay_2d: points: expected shape (N, 2), got {p.shape}")
    xy, _ = prepare_sites(p, 2, name="delaunay_2d: points")
    return _triangulate(xy, progress, cancel, "delaunay_2d")


def delaunay_2d(ds: Dataset, *, dims: int | None = None, progress: ProgressFn | None = None,
                cancel: CancelToken | None = None) -> TriangleMesh:
    """Delaunay triangulation of a dataset's points in the xy plane, as a triangle mesh.

    Parameters
    ----------
    ds : Dataset
        Any dataset with points; their z must be constant unless ``dims=2``.
    dims : {None, 2}
        2 drops z (the mesh lies at z = 0); None requires a constant z (kept in the mesh).
    progress : callable (fraction, message) -> None, optional
        Progress callback.
    cancel : CancelToken, optional
        Cancellation token.

    Returns
    -------
    TriangleMesh
        The distinct points (duplicates merged into their first occurrence), counter-clockwise faces
        seen from +z, the point attributes and colors of the kept points and ``cell_data["neighbors"]`` (M, 3)
        int32 (-1 on the hull).

    Raises
    ------
    DatasetError
        Non-constant z without ``dims=2``, ``dims`` not None or 2, and the errors of
        :func:`delaunay_2d_arrays`.
    """
    if dims not in (None, 2):
        raise DatasetError(f"delaunay_2d: dims must be None or 2, got {dims!r}")
    pts = np.asarray(ds.points, dtype=np.float64)
    xy, z0 = prepare_sites(pts, dims, name="delaunay_2d: points")
    if xy.shape[1] != 2 and len(xy) >= 3:
        raise DatasetError("delaunay_2d: the points' z is not constant; pass dims=2 to drop it")
    xy = np.ascontiguousarray(xy[:, :2])
    tr = _triangulate(xy, progress, cancel, "delaunay_2d")
    z = np.full((len(tr.points), 1), 0.0 if z0 is None else z0)
    point_data = {k: np.asarray(v)[tr.point_index] for k, v in ds.point_data.items()}
    colors = getattr(ds, "colors", None)
    return TriangleMesh(np.hstack([tr.points, z]), tr.simplices, point_data=point_data,
                        colors=None if colors is None else np.asarray(colors)[tr.point_index],
                        cell_data={"neighbors": tr.neighbors})

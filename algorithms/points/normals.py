"""PCA tangent planes and normals of point clouds, and their consistent orientation (Hoppe et al. 1992).

The one implementation of PCA normals: splat rendering (:mod:`.splats`) and the reconstruction methods
both use it.

* :func:`pca_tangent_planes` fits a plane to each point's neighbourhood — the point and its ``k`` nearest
  others, or every point within ``radius`` — through the neighbourhood's centroid, with the normal along
  the eigenvector of the smallest eigenvalue λ0 of the 3×3 covariance (closed-form eigensolver, numba).
  Its **flatness** is ``1 − 3·λ0 / (λ0 + λ1 + λ2)``: 1 for points on a plane, 0 for an isotropic blob
  (and for coincident points); sharp edges and corners, noise and outliers score lower. A neighbourhood
  on a line also reads as flat (λ0 = λ1 = 0): its normal is any direction across the line.
* :func:`pca_normals` orients them toward a viewpoint or away from the centroid (the renderer's estimate).
* :func:`orient_normals_mst` makes the signs consistent by propagation along a minimum spanning tree of
  the symmetric k-nearest-neighbour graph weighted by ``1 − |ni·nj|``, per connected component, then turns
  each component **outward** by the divergence theorem: the sum of ``ni·(pi − c)·ai`` over the component
  (``c`` its centroid, ``ai`` ∝ the squared k-th-neighbour distance, the area a sample stands for) estimates
  three times the enclosed volume, positive when the normals point out. For open scans this points them
  away from the surface's centroid (toward a scanner that saw a convex side); a ``viewpoint`` instead
  turns each component to face it.

Neighbour queries run on scipy's KD-tree in the tree's own order (cache-friendly), in chunks that bound
the memory and the cancel latency.
"""
from __future__ import annotations

import itertools
from typing import Iterator

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import breadth_first_order, connected_components, minimum_spanning_tree
from scipy.spatial import cKDTree

from ..core.datasets import DatasetError
from ..core.progress import CancelToken, ProgressFn, report
from ..core.validate import integer, point_array, positive_number, vector
from ._normals import fit_csr, fit_rows, propagate_signs

__all__ = ["pca_tangent_planes", "pca_normals", "orient_normals_mst", "estimate_normals_arrays", "fit_planes",
           "orient_towards", "knn_chunks", "check_k", "ORIENT_MODES", "MAX_K"]

MAX_K = 256                      # most neighbours of one fit
MAX_RADIUS_NEIGHBOURS = 2000     # a radius holding more neighbours per point (on average) is refused
ORIENT_MODES = ("mst", "centroid", "viewpoint", "none")
_CHUNK_NEIGHBOURS = 4_000_000    # neighbour entries per KD-tree query chunk: bounds memory and cancel latency
_WEIGHT_EPS = 1e-6               # added to 1 − |ni·nj| so parallel normals keep their edge in the sparse graph


def check_k(k, n: int, *, lo: int = 1, who: str = "k") -> int:
    """A neighbour count checked (an integer in 1..256) and capped at ``n - 1``.

    Parameters
    ----------
    k : object
        The requested count.
    n : int
        Number of points.
    lo : int
        Smallest count the caller can use (raised to it when there are enough points).
    who : str
        The argument, as messages name it.

    Returns
    -------
    int
    """
    k = integer(who, k, lo=1)
    if k > MAX_K:
        raise DatasetError(f"{who} = {k} is too large (at most {MAX_K} neighbours)")
    return int(min(max(k, min(lo, n - 1)), max(n - 1, 1)))


def knn_chunks(tree: cKDTree, points: np.ndarray, k: int, *, progress: ProgressFn | None = None,
               cancel: CancelToken | None = None, message: str = "neighbours",
               span: tuple[float, float] = (0.0, 1.0)) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The ``k + 1`` nearest neighbours (the point itself included) of every point, in chunks that follow the
    tree's own order (neighbouring queries touch neighbouring memory: about 1.5× faster than data order).

    Parameters
    ----------
    tree : scipy.spatial.cKDTree
        A tree over ``points``.
    points : (N, 3) float64 array
    k : int
        Neighbours besides the point (``k + 1 <= N``).
    progress, cancel
        Progress callback and cancel token (checked before each chunk).
    message : str
        Progress message.
    span : (float, float)
        The progress fractions the chunks run between.

    Returns
    -------
    iterator of (rows, distances, indices)
        ``rows`` (m,) int64 the queried points, ``distances`` (m, k + 1) float64 ascending, ``indices``
        (m, k + 1) int64.
    """
    n = len(points)
    order = np.asarray(tree.indices, np.int64)
    step = max(1024, _CHUNK_NEIGHBOURS // (k + 1))
    for s in range(0, n, step):
        report(progress, cancel, span[0] + (span[1] - span[0]) * s / n, message)
        rows = order[s:s + step]
        d, idx = tree.query(points[rows], k=k + 1, workers=-1)
        yield rows, d.reshape(len(rows), k + 1), idx.reshape(len(rows), k + 1).astype(np.int64, copy=False)


def fit_planes(points, neighbours) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """PCA planes of given neighbourhoods: centroid, unit normal (smallest principal axis, unoriented) and
    flatness ``1 − 3·λ0 / (λ0 + λ1 + λ2)``.

    Parameters
    ----------
    points : (N, 3) float64 array
        Finite coordinates.
    neighbours : (M, K) int array
        Each row indexes one neighbourhood in ``points`` (entries >= N are ignored).

    Returns
    -------
    centers : (M, 3) float64
    normals : (M, 3) float64
    flatness : (M,) float32
    """
    p = np.ascontiguousarray(points, np.float64)
    idx = np.ascontiguousarray(neighbours, np.int64)
    if idx.ndim != 2 or idx.shape[1] < 1:
        raise DatasetError(f"fit_planes: expected an (M, K) neighbour index array, got shape {idx.shape}")
    if idx.size and (idx.min() < 0):
        raise DatasetError("fit_planes: negative neighbour index")
    m = len(idx)
    centers = np.empty((m, 3))
    normals = np.empty((m, 3))
    flat = np.empty(m, np.float32)
    fit_rows(p, idx, np.arange(m, dtype=np.int64), centers, normals, flat)
    return centers, normals, flat


def _check_points(points, who: str, min_points: int = 3) -> np.ndarray:
    p = np.ascontiguousarray(point_array(f"{who}: points", points), np.float64)
    if not np.isfinite(p).all():
        bad = int(np.flatnonzero(~np.isfinite(p).all(axis=1))[0])
        raise DatasetError(f"{who}: point {bad} has a non-finite coordinate")
    if len(p) < min_points:
        raise DatasetError(f"{who}: need at least {min_points} points, got {len(p)}")
    return p


def _check_normals(normals, n: int, who: str) -> np.ndarray:
    nrm = np.asarray(normals, np.float64)
    if nrm.shape != (n, 3):
        raise DatasetError(f"{who}: expected normals of shape ({n}, 3), got {nrm.shape}")
    if not np.isfinite(nrm).all():
        raise DatasetError(f"{who}: normal {int(np.flatnonzero(~np.isfinite(nrm).all(axis=1))[0])} is not finite")
    length = np.linalg.norm(nrm, axis=1)
    if (length < 1e-12).any():
        raise DatasetError(f"{who}: normal {int(np.flatnonzero(length < 1e-12)[0])} has zero length")
    return nrm / length[:, None]


def pca_tangent_planes(points, k: int = 10, *, radius: float | None = None, tree: cKDTree | None = None,
                       progress: ProgressFn | None = None,
                       cancel: CancelToken | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hoppe's tangent plane of every point: centroid and smallest principal axis of its neighbourhood.

    The neighbourhood is the point and its ``k`` nearest others, or with ``radius`` every point within that
    distance (points with fewer than 3 there use their ``k`` nearest instead).

    Parameters
    ----------
    points : (N, 3) array
        Finite coordinates, N >= 3.
    k : int
        Neighbours per fit, 1..256 (raised to 3, capped at N - 1).
    radius : float, optional
        Fixed-radius neighbourhoods instead (> 0; refused when it holds more than 2000 neighbours per point).
    tree : scipy.spatial.cKDTree, optional
        A tree over ``points`` to reuse.
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    centers : (N, 3) float64
        Neighbourhood centroids.
    normals : (N, 3) float64
        Unit normals, unoriented.
    flatness : (N,) float32
        ``1 − 3·λ0 / (λ0 + λ1 + λ2)`` in [0, 1] (1 = planar neighbourhood, 0 = isotropic or coincident).
    """
    who = "pca_tangent_planes"
    p = _check_points(points, who)
    n = len(p)
    k = check_k(k, n, lo=3)
    if radius is not None:
        radius = positive_number(f"{who}: radius", radius)
    tree = tree or cKDTree(p)
    centers = np.empty((n, 3))
    normals = np.empty((n, 3))
    flat = np.empty(n, np.float32)
    if radius is None:
        for rows, _, idx in knn_chunks(tree, p, k, progress=progress, cancel=cancel, message="normals"):
            fit_rows(p, idx, rows, centers, normals, flat)
        return centers, normals, flat
    few = _radius_planes(p, tree, radius, centers, normals, flat, progress, cancel, who)
    if few.size:
        _, idx = tree.query(p[few], k=k + 1, workers=-1)
        fit_rows(p, idx.reshape(len(few), k + 1).astype(np.int64), few, centers, normals, flat)
    return centers, normals, flat


def _radius_planes(p, tree, radius, centers, normals, flat, progress, cancel, who) -> np.ndarray:
    """Fixed-radius fits; returns the points with fewer than 3 neighbours (left for a k-NN fit)."""
    n = len(p)
    sample = p if n <= 2000 else p[np.random.default_rng(0).choice(n, 2000, replace=False)]
    mean = float(np.mean(tree.query_ball_point(sample, radius, return_length=True, workers=-1)))
    if mean > MAX_RADIUS_NEIGHBOURS:
        raise DatasetError(f"{who}: radius {radius:g} holds about {mean:.0f} neighbours per point "
                           f"(at most {MAX_RADIUS_NEIGHBOURS}); use a smaller radius or k")
    order = np.asarray(tree.indices, np.int64)
    step = int(max(256, _CHUNK_NEIGHBOURS // max(mean, 1.0)))
    few = []
    for s in range(0, n, step):
        report(progress, cancel, s / n, "normals")
        rows = order[s:s + step]
        lists = tree.query_ball_point(p[rows], radius, workers=-1, return_sorted=False)
        counts = np.fromiter((len(v) for v in lists), np.int64, count=len(rows))
        indptr = np.zeros(len(rows) + 1, np.int64)
        np.cumsum(counts, out=indptr[1:])
        indices = np.fromiter(itertools.chain.from_iterable(lists), np.int64, count=int(indptr[-1]))
        fit_csr(p, indptr, indices, rows, centers, normals, flat)
        few.append(rows[counts < 3])
    return np.concatenate(few)


def orient_towards(normals, points, viewpoint=None) -> np.ndarray:
    """Flip each normal to face ``viewpoint`` (or, without one, to point away from the points' centroid).

    Parameters
    ----------
    normals : (N, 3) array
        Modified in place when it is a writable array.
    points : (N, 3) array
    viewpoint : (3,) floats, optional

    Returns
    -------
    (N, 3) array
        ``normals``, flipped.
    """
    p = np.asarray(points, np.float64)
    ref = np.asarray(viewpoint, np.float64)[None, :] - p if viewpoint is not None else p - p.mean(axis=0)
    flip = np.einsum("ij,ij->i", normals, ref) < 0
    normals[flip] *= -1
    return normals


def pca_normals(points, k: int = 10, *, viewpoint=None, tree: cKDTree | None = None,
                progress: ProgressFn | None = None, cancel: CancelToken | None = None) -> np.ndarray:
    """Unit normals from the smallest principal axis of each k-neighbourhood (:func:`pca_tangent_planes`).

    Orientation: toward ``viewpoint`` when given, else away from the cloud's centroid (per point; for a
    consistent orientation of non-convex shapes use :func:`orient_normals_mst`).

    Parameters
    ----------
    points : (N, 3) array
        Finite coordinates, N >= 3.
    k : int
        Neighbours per fit, 1..256 (at least 3).
    viewpoint : (3,) floats, optional
        Normals are flipped to face it.
    tree : scipy.spatial.cKDTree, optional
        A tree over ``points`` to reuse.
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    (N, 3) float32
    """
    p = _check_points(points, "pca_normals")
    if viewpoint is not None:
        viewpoint = vector("pca_normals: viewpoint", viewpoint)
    _, normals, _ = pca_tangent_planes(p, k, tree=tree, progress=progress, cancel=cancel)
    return orient_towards(normals, p, viewpoint).astype(np.float32)


def orient_normals_mst(points, normals, *, k: int = 10, tree: cKDTree | None = None, viewpoint=None,
                       progress: ProgressFn | None = None,
                       cancel: CancelToken | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Consistent orientation by sign propagation along a minimum spanning tree (Hoppe et al. 1992).

    The graph joins each point to its ``k`` nearest neighbours (symmetric), weighted by ``1 − |ni·nj|``
    (+1e-6), so the tree crosses between nearly parallel planes first. Along it each normal takes the sign
    that agrees with its parent; then each connected component is turned outward (module docstring: the
    divergence-theorem vote), or to face ``viewpoint`` when one is given.

    Parameters
    ----------
    points : (N, 3) array
        Finite coordinates, N >= 3.
    normals : (N, 3) array
        Unoriented normals (non-zero; they are normalised).
    k : int
        Neighbours per point in the graph, 1..256.
    tree : scipy.spatial.cKDTree, optional
        A tree over ``points`` to reuse.
    viewpoint : (3,) floats, optional
        Each component faces it (on the whole) instead of pointing outward.
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    normals : (N, 3) float64
        Unit normals, consistently oriented.
    component : (N,) int32
        Connected component of the neighbour graph of each point (0..C-1).
    """
    who = "orient_normals_mst"
    p = _check_points(points, who)
    nrm = _check_normals(normals, len(p), who)
    k = check_k(k, len(p), who="k")
    if viewpoint is not None:
        viewpoint = vector(f"{who}: viewpoint", viewpoint)
    tree = tree or cKDTree(p)
    rows, dist, idx = _knn_all(tree, p, k, progress, cancel, (0.0, 0.4))
    return _orient_graph(p, nrm, rows, dist, idx, viewpoint, progress, cancel)


def _knn_all(tree, p, k, progress, cancel, span) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    parts = list(knn_chunks(tree, p, k, progress=progress, cancel=cancel, message="neighbour graph", span=span))
    return (np.concatenate([a for a, _, _ in parts]), np.concatenate([b for _, b, _ in parts]),
            np.concatenate([c for _, _, c in parts]))


def _orient_graph(p, nrm, rows, dist, idx, viewpoint, progress, cancel) -> tuple[np.ndarray, np.ndarray]:
    n = len(p)
    kk = idx.shape[1]
    i = np.repeat(rows, kk)
    j = idx.reshape(-1)
    keep = (j != i) & (j < n)
    i, j = i[keep], j[keep]
    report(progress, cancel, 0.45, "minimum spanning tree")
    w = 1.0 - np.abs(np.einsum("ij,ij->i", nrm[i], nrm[j])) + _WEIGHT_EPS
    graph = coo_matrix((w, (i, j)), shape=(n, n)).tocsr()
    del i, j, w
    tree = minimum_spanning_tree(graph).tocoo()
    del graph
    report(progress, cancel, 0.7, "components")
    n_comp, comp = connected_components(tree, directed=False)
    comp = comp.astype(np.int32)
    _, roots = np.unique(comp, return_index=True)
    # one breadth-first pass from a virtual root joined to every component's root
    a = np.concatenate([tree.row, np.full(n_comp, n)]).astype(np.int64)
    b = np.concatenate([tree.col, roots]).astype(np.int64)
    forest = csr_matrix((np.ones(len(a)), (a, b)), shape=(n + 1, n + 1))
    report(progress, cancel, 0.8, "propagating signs")
    order, pred = breadth_first_order(forest, n, directed=False, return_predecessors=True)
    sign = propagate_signs(order.astype(np.int64), pred.astype(np.int64), nrm, n)
    out = nrm * sign[:, None]
    # the sign of each component: outward by the divergence theorem, or toward the viewpoint
    if viewpoint is None:
        cnt = np.bincount(comp, minlength=n_comp).astype(np.float64)
        centroid = np.stack([np.bincount(comp, p[:, d], n_comp) for d in range(3)], axis=1) / cnt[:, None]
        ref = p - centroid[comp]
    else:
        ref = viewpoint[None, :] - p
    area = np.zeros(n)
    area[rows] = dist[:, -1] ** 2
    if not (area > 0).any():
        area[:] = 1.0
    vote = np.bincount(comp, area * np.einsum("ij,ij->i", out, ref), n_comp)
    out[vote[comp] < 0] *= -1
    report(progress, cancel, 1.0, "oriented")
    return out, comp


def estimate_normals_arrays(points, k: int = 10, *, radius: float | None = None, orient: str = "mst",
                            viewpoint=None, progress: ProgressFn | None = None,
                            cancel: CancelToken | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """PCA normals, oriented: the array level of ``splatview normals``.

    Parameters
    ----------
    points : (N, 3) array
        Finite coordinates, N >= 3.
    k : int
        Neighbours of each fit (and of the orientation graph), 1..256.
    radius : float, optional
        Fixed-radius fits instead (see :func:`pca_tangent_planes`); the orientation graph still uses k.
    orient : {"mst", "centroid", "viewpoint", "none"}
        ``"mst"``: :func:`orient_normals_mst` (outward per component, or toward ``viewpoint`` when given);
        ``"centroid"``: each normal away from the centroid; ``"viewpoint"``: each toward ``viewpoint``
        (required); ``"none"``: as the eigensolver left them.
    viewpoint : (3,) floats, optional
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    normals : (N, 3) float64
        Unit normals.
    flatness : (N,) float32
        See :func:`pca_tangent_planes`.
    component : (N,) int32
        Component of the orientation graph (all 0 unless ``orient="mst"``).
    """
    who = "estimate_normals"
    p = _check_points(points, who)
    if orient not in ORIENT_MODES:
        raise DatasetError(f"{who}: orient must be one of {', '.join(ORIENT_MODES)}, got {orient!r}")
    if viewpoint is not None:
        viewpoint = vector(f"{who}: viewpoint", viewpoint)
    if orient == "viewpoint" and viewpoint is None:
        raise DatasetError(f"{who}: orient='viewpoint' needs a viewpoint")
    n = len(p)
    k = check_k(k, n, lo=3)
    tree = cKDTree(p)
    comp = np.zeros(n, np.int32)
    if orient != "mst" or radius is not None:
        span = (0.0, 0.5) if orient == "mst" else (0.0, 1.0)
        _, normals, flat = pca_tangent_planes(p, k, radius=radius, tree=tree, progress=_sub(progress, span),
                                              cancel=cancel)
        if orient == "mst":
            normals, comp = orient_normals_mst(p, normals, k=k, tree=tree, viewpoint=viewpoint,
                                               progress=_sub(progress, (0.5, 1.0)), cancel=cancel)
        elif orient in ("centroid", "viewpoint"):
            orient_towards(normals, p, viewpoint if orient == "viewpoint" else None)
        return normals, flat, comp
    # k-NN fits and the orientation graph share one query
    rows, dist, idx = _knn_all(tree, p, k, progress, cancel, (0.0, 0.4))
    centers = np.empty((n, 3))
    normals = np.empty((n, 3))
    flat = np.empty(n, np.float32)
    fit_rows(p, idx, rows, centers, normals, flat)
    normals, comp = _orient_graph(p, normals, rows, dist, idx, viewpoint, progress, cancel)
    return normals, flat, comp


def _sub(progress: ProgressFn | None, span: tuple[float, float]) -> ProgressFn | None:
    if progress is None:
        return None
    a, b = span
    return lambda f, msg="": progress(a + (b - a) * f, msg)

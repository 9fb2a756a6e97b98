"""Scattered-data interpolation: values known at sites, evaluated at arbitrary query points or resampled
onto an :class:`~splatview.algorithms.core.datasets.ImageData`, and drawn as a height field.

Methods
-------
``linear``
    Barycentric interpolation on the Delaunay triangulation of the sites (2-D triangles, 3-D tetrahedra);
    C0, exact for affine data, NaN outside the convex hull.
``nearest``
    The value of the nearest site (piecewise constant on the Voronoi cells); ties go to the lower index.
``natural``
    Sibson's natural-neighbour interpolation (2-D): the weight of a site is the area the query's Voronoi
    cell would steal from the site's cell. C1 away from the sites, exact at them, exact for affine data,
    NaN outside the convex hull; on the hull itself it reduces to linear interpolation along the hull edge.
``rbf``
    Radial basis functions plus a linear polynomial: ``thin_plate`` (r² log r), ``gaussian``
    (exp(-(εr)²)) — a dense solve, at most :data:`MAX_DENSE_SITES` sites — and ``wendland``, the C2
    compactly supported (1 - r/ρ)⁴₊ (4r/ρ + 1), whose sparse system is solved by a sparse LU
    factorisation (multilevel by default, see :func:`interpolate`; at most :data:`MAX_SPARSE_NNZ` matrix
    entries, about 10^5 sites at the default supports, in 3-D :data:`MAX_SPARSE_NNZ_3D`, about 3·10^4).
    Every kernel reproduces affine data; ``smoothing`` λ > 0 adds λ·I to the kernel matrix (a smoothing
    spline instead of an interpolant; for the multilevel Wendland, at every level).

Duplicate sites (bit-equal coordinates): ``linear`` and ``natural`` merge them and use the mean of their
values; ``nearest`` uses the one of lowest index; ``rbf`` merges duplicates whose values agree and refuses
duplicates with different values unless ``smoothing > 0`` (the interpolation system would be singular).
"""
from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist

from splatview.algorithms.core.datasets import Dataset, DatasetError, Grid, ImageData, TriangleMesh
from splatview.algorithms.core.progress import CancelToken, ProgressFn, Stepper, report
from splatview.algorithms.triangulate import _natural
from splatview.algorithms.triangulate.delaunay2d import delaunay_2d_arrays
from splatview.algorithms.triangulate.delaunay3d import delaunay_3d_arrays
from splatview.algorithms.triangulate.sites import Triangulation, merge_duplicates

__all__ = ["METHODS", "KERNELS", "MAX_DENSE_SITES", "MAX_SPARSE_NNZ", "MAX_SPARSE_NNZ_3D", "interpolate",
           "natural_coordinates", "interpolate_to_image", "height_field"]

#: interpolation methods of :func:`interpolate`
METHODS = ("linear", "nearest", "natural", "rbf")
#: radial basis function kernels
KERNELS = ("thin_plate", "gaussian", "wendland")
#: most sites of the dense (global-kernel) RBF solve (``wendland`` is sparse, bounded by its matrix entries)
MAX_DENSE_SITES = 8000
#: most non-zeros of the sparse Wendland matrices (all levels) for 2-D sites; the LU fill is about ten times this
MAX_SPARSE_NNZ = 12_000_000
#: the same for 3-D sites, whose factorisation fills in far more (2·10^4 sites: about 40 s and 0.7 GB)
MAX_SPARSE_NNZ_3D = 2_500_000

_CHUNK = 1 << 16          # queries per kernel call between progress reports
_EVAL_ELEMENTS = 1 << 22  # query x site distances per dense RBF evaluation chunk
_LOCATE_TOL = 1e-10       # barycentric tolerance of point location (queries on edges / the hull)
_HULL_TOL = 1e-10         # natural: distance to a hull edge (relative to its length) treated as on the hull
_SNAP_TOL = 1e-12         # natural: barycentric coordinate this close to 1 means the query is the site


# ----------------------------------------------------------------------------------------------- input


def _sites(sites, name="interpolate: sites") -> np.ndarray:
    try:
        p = np.array(sites, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as exc:
        raise DatasetError(f"{name}: cannot convert to a float64 array ({exc})") from None
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise DatasetError(f"{name}: expected shape (N, 2) or (N, 3), got {p.shape}")
    bad = ~np.isfinite(p).all(axis=1)
    if bad.any():
        raise DatasetError(f"{name}: non-finite coordinate (NaN or inf) at row {int(np.flatnonzero(bad)[0])}")
    if len(p) == 0:
        raise DatasetError(f"{name}: no sites given")
    return p


def _values(values, n: int) -> tuple[np.ndarray, bool]:
    try:
        v = np.array(values, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as exc:
        raise DatasetError(f"interpolate: values: cannot convert to a float64 array ({exc})") from None
    if v.ndim not in (1, 2) or len(v) != n:
        raise DatasetError(f"interpolate: values must have shape ({n},) or ({n}, C) to match the sites, "
                           f"got {v.shape}")
    bad = ~np.isfinite(v.reshape(n, -1)).all(axis=1)
    if bad.any():
        raise DatasetError(f"interpolate: values: non-finite value (NaN or inf) at row {int(np.flatnonzero(bad)[0])}")
    scalar = v.ndim == 1
    return v.reshape(n, -1), scalar


def _queries(queries, d: int) -> np.ndarray:
    try:
        q = np.array(queries, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as exc:
        raise DatasetError(f"interpolate: queries: cannot convert to a float64 array ({exc})") from None
    if q.ndim != 2 or q.shape[1] != d:
        raise DatasetError(f"interpolate: queries must have shape (Q, {d}) like the sites, got {q.shape}")
    bad = ~np.isfinite(q).all(axis=1)
    if bad.any():
        raise DatasetError(f"interpolate: queries: non-finite coordinate (NaN or inf) at row "
                           f"{int(np.flatnonzero(bad)[0])}")
    return q


def _positive_or_none(name: str, value) -> float | None:
    if value is None:
        return None
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise DatasetError(f"interpolate: {name} must be a positive number or None, got {value!r}") from None
    if not np.isfinite(x) or x <= 0:
        raise DatasetError(f"interpolate: {name} must be a positive number or None, got {value!r}")
    return x


# ---------------------------------------------------------------------------------------- triangulation


def _delaunay(sites: np.ndarray, progress=None, cancel=None) -> Triangulation:
    """The Delaunay triangulation of the sites (the one place that names the engines)."""
    d = sites.shape[1]
    unique, _, _ = merge_duplicates(sites)
    if len(unique) < d + 1:
        raise DatasetError(f"interpolate: {d}-D triangulation needs at least {d + 1} distinct sites, "
                           f"got {len(unique)}")
    span = float((unique.max(axis=0) - unique.min(axis=0)).max())
    centred = (unique - unique.mean(axis=0))[:200_000] / max(span, 1e-300)
    sv = np.linalg.svd(centred, compute_uv=False)
    if sv[-1] <= 1e-12 * sv[0]:
        raise DatasetError("interpolate: the sites are collinear; 2-D interpolation needs them to span the plane"
                           if d == 2 else "interpolate: the sites are coplanar; use their 2-D coordinates")
    if d == 2:
        return delaunay_2d_arrays(sites, progress=progress, cancel=cancel)
    return delaunay_3d_arrays(sites, progress=progress, cancel=cancel)


def _merged_values(values: np.ndarray, tri: Triangulation) -> np.ndarray:
    """Per kept vertex: the mean of the values of the input sites merged into it."""
    k = len(tri.points)
    if tri.n_duplicates == 0:
        out = np.empty((k, values.shape[1]))
        out[tri.inverse] = values
        return out
    out = np.zeros((k, values.shape[1]))
    np.add.at(out, tri.inverse, values)
    return out / np.bincount(tri.inverse, minlength=k)[:, None]


def _bucket_sites(points: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """A site near each query, from a uniform grid of buckets (about two sites per bucket) over the sites'
    box: the last site in the query's bucket, or for an empty bucket the site nearest its centre."""
    k, d = points.shape
    lo, hi = points.min(axis=0), points.max(axis=0)
    ext = np.maximum(hi - lo, 1e-300)
    side = max(float(np.prod(ext) / max(k / 2, 1)) ** (1.0 / d), float(ext.max()) / 4096)
    shape = np.maximum(np.ceil(ext / side).astype(np.int64), 1)
    while np.prod(shape) > k + 64:          # flat boxes: thin axes get one bucket, the others grow
        side *= 1.25
        shape = np.maximum(np.ceil(ext / side).astype(np.int64), 1)

    def cell(x):
        ijk = np.clip(((x - lo) / ext * shape).astype(np.int64), 0, shape - 1)
        return np.ravel_multi_index(tuple(ijk.T), tuple(shape))

    bucket = np.full(int(np.prod(shape)), -1, np.int64)
    bucket[cell(points)] = np.arange(k)
    empty = np.flatnonzero(bucket < 0)
    if len(empty):
        centres = lo + (np.column_stack(np.unravel_index(empty, tuple(shape))) + 0.5) / shape * ext
        bucket[empty] = cKDTree(points).query(centres, k=1)[1]
    return bucket[cell(queries)]


def _locate(tri: Triangulation, queries: np.ndarray, progress, cancel, lo=0.0, hi=1.0):
    """Containing simplex (-1 outside the hull) and barycentric coordinates of each query."""
    m, nv = tri.simplices.shape
    vert_tri = np.full(len(tri.points), -1, np.int64)
    vert_tri[tri.simplices.ravel()] = np.repeat(np.arange(m, dtype=np.int64), nv)
    start = vert_tri[_bucket_sites(tri.points, queries)]
    out_s = np.empty(len(queries), np.int64)
    out_b = np.empty((len(queries), nv))
    for s in range(0, len(queries), _CHUNK):
        e = min(s + _CHUNK, len(queries))
        report(progress, cancel, lo + (hi - lo) * s / max(len(queries), 1), "locating queries")
        _natural.locate(tri.points, tri.simplices, tri.neighbors, start[s:e], queries[s:e], _LOCATE_TOL,
                        10_000, out_s[s:e], out_b[s:e])
    return out_s, out_b


# ---------------------------------------------------------------------------------------------- methods


def _linear(sites, values, queries, progress, cancel) -> np.ndarray:
    tri = _delaunay(sites, Stepper(progress, cancel, 0.0, 0.3))
    vals = _merged_values(values, tri)
    simplex, bary = _locate(tri, queries, progress, cancel, 0.3, 0.95)
    out = np.empty((len(queries), values.shape[1]))
    _natural.barycentric_values(tri.simplices, simplex, bary, vals, out)
    return out


def _nearest(sites, values, queries, progress, cancel) -> np.ndarray:
    n = len(sites)
    tree = cKDTree(sites)
    out_idx = np.empty(len(queries), np.int64)
    for s in range(0, len(queries), _CHUNK):
        report(progress, cancel, s / max(len(queries), 1), "nearest sites")
        q = queries[s:s + _CHUNK]
        pick = out_idx[s:s + len(q)]
        if n == 1:
            pick[:] = 0
            continue
        dist, cand = tree.query(q, k=2)
        pick[:] = cand[:, 0]
        # a second site within rounding of the first may tie exactly: re-rank those queries exactly
        close = np.flatnonzero(dist[:, 1] <= dist[:, 0] * (1 + 1e-9) + 1e-300)
        if len(close) == 0:
            continue
        k = min(8, n)
        qc = q[close]
        _, cand = tree.query(qc, k=k)
        d2 = ((qc[:, None, :] - sites[cand]) ** 2).sum(axis=2)
        best = d2.min(axis=1)
        tie = d2 == best[:, None]
        pick[close] = np.where(tie, cand, n).min(axis=1)
        if k < n:
            # every candidate ties: more sites may tie than were fetched
            for i in np.flatnonzero(tie.all(axis=1)):
                r = np.sqrt(best[i])
                near = np.asarray(tree.query_ball_point(qc[i], r * (1 + 1e-9) + 1e-300), dtype=np.int64)
                dd = ((qc[i] - sites[near]) ** 2).sum(axis=1)
                pick[close[i]] = near[dd == dd.min()].min()
    return values[out_idx]


def _natural_setup(sites, queries, progress, cancel):
    if sites.shape[1] != 2:
        raise DatasetError("interpolate: natural-neighbour interpolation is 2-D only; use 'linear' or 'rbf' for "
                           "3-D sites")
    tri = _delaunay(sites, Stepper(progress, cancel, 0.0, 0.2))
    simplex, bary = _locate(tri, queries, progress, cancel, 0.2, 0.4)
    return tri, simplex, bary


def _natural_values(sites, values, queries, progress, cancel) -> np.ndarray:
    tri, simplex, bary = _natural_setup(sites, queries, progress, cancel)
    vals = _merged_values(values, tri)
    out = np.empty((len(queries), values.shape[1]))
    counts = np.empty(len(queries), np.int64)
    empty_i, empty_w, no_offsets = np.zeros(0, np.int64), np.zeros(0), np.zeros(0, np.int64)
    for s in range(0, len(queries), _CHUNK):
        e = min(s + _CHUNK, len(queries))
        report(progress, cancel, 0.4 + 0.6 * s / max(len(queries), 1), "natural-neighbour coordinates")
        _natural.sibson(tri.points, tri.simplices, tri.neighbors, queries[s:e], simplex[s:e], bary[s:e], vals,
                        _HULL_TOL, _SNAP_TOL, out[s:e], counts[s:e], empty_i, empty_w, no_offsets)
    return out


def natural_coordinates(sites, queries, *, progress: ProgressFn | None = None,
                        cancel: CancelToken | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sibson's natural-neighbour coordinates of 2-D query points.

    Parameters
    ----------
    sites : array_like, shape (N, 2)
        Site coordinates, finite, not all collinear.
    queries : array_like, shape (Q, 2)
        Query points, finite.
    progress, cancel : optional
        Progress callback ``(fraction, message)`` and cancel token.

    Returns
    -------
    offsets : ndarray, shape (Q + 1,) int64
        Query ``i``'s natural neighbours are ``index[offsets[i]:offsets[i + 1]]`` (none outside the hull).
    index : ndarray, shape (offsets[-1],) int64
        Input site indices (of duplicate sites, the first).
    weights : ndarray, shape (offsets[-1],) float64
        The coordinates: non-negative, summing to 1 per query, and ``sum(weights * sites[index])`` equals
        the query (linear precision). A query on a site has the single coordinate 1; one on the hull has
        the two linear coordinates along its hull edge.
    """
    p = _sites(sites, "natural_coordinates: sites")
    q = _queries(queries, p.shape[1])
    tri, simplex, bary = _natural_setup(p, q, progress, cancel)
    dummy = np.zeros((len(tri.points), 1))
    out = np.empty((len(q), 1))
    counts = np.empty(len(q), np.int64)
    e_i, e_w, e_o = np.zeros(0, np.int64), np.zeros(0), np.zeros(0, np.int64)
    _natural.sibson(tri.points, tri.simplices, tri.neighbors, q, simplex, bary, dummy, _HULL_TOL, _SNAP_TOL, out,
                    counts, e_i, e_w, e_o)
    n_per = np.where(counts < 0, 3, counts)
    offsets = np.zeros(len(q) + 1, np.int64)
    np.cumsum(n_per, out=offsets[1:])
    idx = np.zeros(offsets[-1], np.int64)
    w = np.zeros(offsets[-1])
    _natural.sibson(tri.points, tri.simplices, tri.neighbors, q, simplex, bary, dummy, _HULL_TOL, _SNAP_TOL, out,
                    counts, idx, w, offsets)
    return offsets, tri.point_index[idx], w


# -------------------------------------------------------------------------------------------------- rbf


def _phi(kernel: str, r: np.ndarray, scale: float) -> np.ndarray:
    if kernel == "thin_plate":
        with np.errstate(divide="ignore", invalid="ignore"):
            out = r * r * np.log(r)
        out[r == 0] = 0.0
        return out
    if kernel == "gaussian":
        return np.exp(-(scale * r) ** 2)
    t = np.clip(1.0 - r / scale, 0.0, None)
    return t ** 4 * (4.0 * r / scale + 1.0)


def _poly(x: np.ndarray, centre: np.ndarray, size: float) -> np.ndarray:
    return np.column_stack([np.ones(len(x)), (x - centre) / size])


def _rbf(sites, values, queries, kernel, epsilon, support, smoothing, progress, cancel) -> np.ndarray:
    if kernel not in KERNELS:
        raise DatasetError(f"interpolate: kernel must be one of {', '.join(KERNELS)}, got {kernel!r}")
    epsilon = _positive_or_none("epsilon", epsilon)
    support = _positive_or_none("support", support)
    lam = float(smoothing)
    unique, point_index, inverse = merge_duplicates(sites)
    if len(unique) < len(sites):
        spread = np.abs(values - values[point_index][inverse]).max(axis=1)
        if lam == 0 and (spread > 0).any():
            i = int(np.flatnonzero(spread > 0)[0])
            j = int(point_index[inverse[i]])
            raise DatasetError(f"interpolate: sites {j} and {i} coincide but have different values; rbf needs "
                               "distinct sites (merge them, or give smoothing > 0)")
        if lam == 0:
            sites, values = unique, values[point_index]
    n, d = sites.shape
    if n < d + 1:
        raise DatasetError(f"interpolate: rbf with a linear term needs at least {d + 1} distinct sites, got {n}")
    centre = sites.mean(axis=0)
    size = float(np.abs(sites - centre).max()) or 1.0
    P = _poly(sites, centre, size)
    if np.linalg.matrix_rank(P) < d + 1:
        raise DatasetError(f"interpolate: the sites are {'collinear' if d == 2 else 'coplanar'}; rbf with a linear "
                           "term needs them to span the space")
    tree = cKDTree(sites)
    if kernel == "wendland":
        if support is None:
            return _rbf_multilevel(sites, values, queries, lam, P, centre, size, progress, cancel)
        return _rbf_sparse(sites, values, queries, tree, support, lam, P, centre, size, progress, cancel)
    if n > MAX_DENSE_SITES:
        raise DatasetError(f"interpolate: {kernel} rbf solves a dense system, at most {MAX_DENSE_SITES} sites, "
                           f"got {n}; use kernel='wendland' (sparse) or method='natural'")
    scale = 0.0
    if kernel == "gaussian":
        if epsilon is None:
            h = float(np.mean(tree.query(sites, k=2)[0][:, 1]))
            if h <= 0:
                raise DatasetError("interpolate: cannot derive a Gaussian epsilon from the site spacing; give "
                                   "epsilon")
            epsilon = 0.25 / h
        scale = epsilon
    report(progress, cancel, 0.05, f"rbf: dense {kernel} system of {n} sites")
    m = d + 1
    A = np.zeros((n + m, n + m))
    A[:n, :n] = _phi(kernel, cdist(sites, sites), scale)
    A[:n, :n] += lam * np.eye(n)
    A[:n, n:] = P
    A[n:, :n] = P.T
    rhs = np.zeros((n + m, values.shape[1]))
    rhs[:n] = values
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", scipy.linalg.LinAlgWarning)
            coef = scipy.linalg.lu_solve(scipy.linalg.lu_factor(A, check_finite=False), rhs, check_finite=False)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DatasetError(f"interpolate: the {kernel} rbf system is singular ({exc}); try smoothing > 0") from None
    residual = np.abs(A @ coef - rhs).max() if np.isfinite(coef).all() else np.inf
    if not residual <= 1e-6 * max(float(np.ptp(values)), float(np.abs(values).max()), 1e-300):
        hint = "a larger epsilon or " if kernel == "gaussian" else ""
        raise DatasetError(f"interpolate: the {kernel} rbf system is too ill-conditioned to solve (residual "
                           f"{residual:.2g}); try {hint}smoothing > 0")
    report(progress, cancel, 0.5, "rbf: evaluating")
    out = _poly(queries, centre, size) @ coef[n:]
    weights = np.ascontiguousarray(coef[:n])
    step = max(1, _EVAL_ELEMENTS // n)
    for s in range(0, len(queries), step):
        report(progress, cancel, 0.5 + 0.5 * s / max(len(queries), 1), "rbf: evaluating")
        _natural.rbf_eval(sites, weights, queries[s:s + step], 0 if kernel == "thin_plate" else 1, scale,
                          out[s:s + step])
    return out


def _wendland_factor(tree, rho: float, lam: float, n: int):
    """Sparse LU factors of the Wendland matrix (+ lam I) of the sites in ``tree`` for support ``rho``."""
    sd = tree.sparse_distance_matrix(tree, rho, output_type="ndarray")
    A = scipy.sparse.csc_matrix((_phi("wendland", sd["v"], rho), (sd["i"], sd["j"])), shape=(n, n))
    del sd
    if lam:
        A = A + lam * scipy.sparse.identity(n, format="csc")
    try:
        # symmetric positive definite: a symmetric ordering and no pivoting keep the fill low
        return scipy.sparse.linalg.splu(A.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                        options=dict(SymmetricMode=True))
    except RuntimeError as exc:
        raise DatasetError(f"interpolate: the Wendland rbf system is singular ({exc}); try smoothing > 0") from None


def _wendland_add(tree, coef: np.ndarray, rho: float, x: np.ndarray, out: np.ndarray, per_row: float) -> None:
    """out += sum_i phi(|x - site_i|) coef_i, in chunks of bounded memory."""
    step = int(max(1024, _EVAL_ELEMENTS / max(per_row, 1.0)))
    for s in range(0, len(x), step):
        q = x[s:s + step]
        sd = tree.sparse_distance_matrix(cKDTree(q), rho, output_type="ndarray")
        phi = _phi("wendland", sd["v"], rho)
        for ch in range(coef.shape[1]):
            out[s:s + len(q), ch] += np.bincount(sd["j"], weights=phi * coef[sd["i"], ch], minlength=len(q))


def _check_pairs(pairs: int, rho: float, d: int, given: bool) -> None:
    cap = MAX_SPARSE_NNZ if d == 2 else MAX_SPARSE_NNZ_3D
    if pairs > cap:
        hint = "give a smaller support" if given else "use fewer sites, or method='linear' / 'natural'"
        raise DatasetError(f"interpolate: a Wendland support of {rho:g} gives {pairs} matrix entries (at most "
                           f"{cap} for {d}-D sites); {hint}")


def _rbf_sparse(sites, values, queries, tree, rho, lam, P, centre, size, progress, cancel) -> np.ndarray:
    """One Wendland level with the support given, the linear term through the Schur complement."""
    n = len(sites)
    pairs = int(tree.count_neighbors(tree, rho))
    _check_pairs(pairs, rho, sites.shape[1], True)
    report(progress, cancel, 0.05, f"rbf: sparse Wendland system, {pairs} entries")
    lu = _wendland_factor(tree, rho, lam, n)
    # saddle point [[A, P], [P^T, 0]] by the Schur complement of A
    Ainv_f = lu.solve(values)
    Ainv_P = lu.solve(P)
    try:
        b = np.linalg.solve(P.T @ Ainv_P, P.T @ Ainv_f)
    except np.linalg.LinAlgError:
        raise DatasetError("interpolate: the Wendland rbf system is singular; try smoothing > 0") from None
    c = Ainv_f - Ainv_P @ b
    if not (np.isfinite(c).all() and np.isfinite(b).all()):
        raise DatasetError("interpolate: the Wendland rbf system is singular; try smoothing > 0")
    report(progress, cancel, 0.5, "rbf: evaluating")
    out = _poly(queries, centre, size) @ b
    _wendland_add(tree, c, rho, queries, out, pairs / n)
    return out


def _rbf_multilevel(sites, values, queries, lam, P, centre, size, progress, cancel) -> np.ndarray:
    """Multilevel Wendland interpolation (Floater & Iske): a least-squares linear term, then the residual
    interpolated on nested random subsets of 1/4^k of the sites, coarse to fine, each level with a support of
    twice its median distance to the 10th neighbour; the finest level holds every site, so the sum
    interpolates the data."""
    n = len(sites)
    b = np.linalg.lstsq(P, values, rcond=None)[0]
    residual = values - P @ b
    out = _poly(queries, centre, size) @ b
    order = np.random.default_rng(0).permutation(n)
    sizes = [n]
    while sizes[-1] // 4 >= 256:
        sizes.append(sizes[-1] // 4)
    sizes = sizes[::-1]
    levels, total = [], 0
    for m in sizes:
        sub = sites[order[:m]]
        tree = cKDTree(sub)
        k = min(m, 11)
        rho = 2.0 * float(np.median(np.asarray(tree.query(sub, k=k)[0]).reshape(m, k)[:, -1]))
        if rho <= 0:
            raise DatasetError("interpolate: cannot derive a Wendland support from the site spacing; give support")
        pairs = int(tree.count_neighbors(tree, rho))
        total += pairs
        levels.append((m, tree, rho, pairs))
    _check_pairs(total, levels[-1][2], sites.shape[1], False)
    for li, (m, tree, rho, pairs) in enumerate(levels):
        report(progress, cancel, 0.05 + 0.9 * li / len(levels), f"rbf: Wendland level {li + 1} of {len(levels)}, "
               f"{m} sites")
        lu = _wendland_factor(tree, rho, lam, m)
        c = lu.solve(np.ascontiguousarray(residual[order[:m]]))
        if not np.isfinite(c).all():
            raise DatasetError("interpolate: the Wendland rbf system is singular; try smoothing > 0")
        if m < n:
            corr = np.zeros_like(residual)
            _wendland_add(tree, c, rho, sites, corr, pairs / m)
            residual -= corr
        _wendland_add(tree, c, rho, queries, out, pairs / m)
    return out


# ------------------------------------------------------------------------------------------- public API


def interpolate(sites, values, queries, *, method: str = "linear", kernel: str = "thin_plate", epsilon=None,
                support=None, smoothing=0.0, progress: ProgressFn | None = None,
                cancel: CancelToken | None = None) -> np.ndarray:
    """Interpolate values given at scattered sites at query points.

    Parameters
    ----------
    sites : array_like, shape (N, d), d in {2, 3}
        Site coordinates, finite.
    values : array_like, shape (N,) or (N, C)
        Values at the sites, finite.
    queries : array_like, shape (Q, d)
        Where to evaluate, finite.
    method : {"linear", "nearest", "natural", "rbf"}
        See the module docstring; ``natural`` is 2-D only.
    kernel : {"thin_plate", "gaussian", "wendland"}
        RBF kernel (``method="rbf"`` only).
    epsilon : float, optional
        Gaussian shape parameter ε of exp(-(εr)²); default 0.25 / (mean nearest-neighbour distance).
        Smaller values are flatter and more accurate until the system becomes too ill-conditioned, which
        is refused (the solution misses the values at the sites by more than 1e-6 of their range).
    support : float, optional
        Wendland support radius ρ of a single-level interpolant (one sparse system, linear term exact).
        Its error saturates at a level set by ρ over the site spacing (no convergence under refinement at
        a fixed ratio; on uniform sites about 1e-2 of a smooth function's range at twice the distance to
        the 10th neighbour, 1.5e-3 at three times) and the cost of the factorisation grows about with the
        cube of that ratio. None (default): multilevel interpolation — the residual of a least-squares
        linear term fitted on nested subsets of 1/4^k of the sites, coarse to fine, each level with ρ twice
        its median 10th-neighbour distance — which converges under refinement at the cost of about one
        level of that ratio.
    smoothing : float
        λ >= 0 added to the diagonal of the RBF kernel matrix (0 interpolates).
    progress, cancel : optional
        Progress callback ``(fraction, message)`` and cancel token.

    Returns
    -------
    ndarray, shape (Q,) or (Q, C) float64
        Interpolated values, the shape of ``values`` per query; NaN outside the convex hull of the sites
        for ``linear`` and ``natural``.

    Raises
    ------
    DatasetError
        On non-finite or mismatched input, too few or collinear (coplanar) sites, an unknown method or
        kernel, an RBF problem too large for a dense solve, or duplicate sites with different values (rbf).
    """
    if method not in METHODS:
        raise DatasetError(f"interpolate: method must be one of {', '.join(METHODS)}, got {method!r}")
    p = _sites(sites)
    v, scalar = _values(values, len(p))
    q = _queries(queries, p.shape[1])
    try:
        lam = float(smoothing)
    except (TypeError, ValueError):
        raise DatasetError(f"interpolate: smoothing must be a number >= 0, got {smoothing!r}") from None
    if not np.isfinite(lam) or lam < 0:
        raise DatasetError(f"interpolate: smoothing must be a number >= 0, got {smoothing!r}")
    report(progress, cancel, 0.0, f"interpolate ({method})")
    if method == "linear":
        out = _linear(p, v, q, progress, cancel)
    elif method == "nearest":
        out = _nearest(p, v, q, progress, cancel)
    elif method == "natural":
        out = _natural_values(p, v, q, progress, cancel)
    else:
        out = _rbf(p, v, q, kernel, epsilon, support, lam, progress, cancel)
    report(progress, cancel, 1.0, "interpolated")
    return out[:, 0] if scalar else out


def _bounds_dims(bounds, dims, sites: np.ndarray) -> tuple[np.ndarray, tuple[int, int]]:
    if bounds is None:
        lo, hi = sites.min(axis=0), sites.max(axis=0)
        b = np.array([lo[0], lo[1], hi[0], hi[1]], dtype=np.float64)
    else:
        try:
            b = np.asarray(bounds, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            raise DatasetError(f"interpolate_to_image: bounds must be (x0, y0, x1, y1), got {bounds!r}") from None
        if b.shape != (4,) or not np.isfinite(b).all():
            raise DatasetError(f"interpolate_to_image: bounds must be 4 finite numbers (x0, y0, x1, y1), got "
                               f"{bounds!r}")
    if not (b[2] > b[0] and b[3] > b[1]):
        raise DatasetError(f"interpolate_to_image: bounds need x1 > x0 and y1 > y0, got {tuple(float(x) for x in b)}")
    try:
        dd = np.asarray(dims).reshape(-1)
        ok = dd.shape == (2,) and all(float(x) == int(x) for x in dd)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise DatasetError(f"interpolate_to_image: dims must be two integers (nx, ny), got {dims!r}")
    nx, ny = int(dd[0]), int(dd[1])
    if nx < 2 or ny < 2 or nx * ny > 10**8:
        raise DatasetError(f"interpolate_to_image: dims must be >= 2 per axis and at most 1e8 points, got {(nx, ny)}")
    return b, (nx, ny)


def _scalar_of(ds: Dataset, scalar: str) -> np.ndarray:
    if scalar in ds.point_data:
        a = np.asarray(ds.point_data[scalar])
        if isinstance(ds, Grid):
            a = ds.flat(a[:, :, :, 0] if ds.n_times else a)          # (nx, ny, nz[, nt][, C]) -> (N[, C])
        return a
    if scalar in ("x", "y", "z"):
        return np.asarray(ds.points[:, "xyz".index(scalar)])
    names = ", ".join(sorted(ds.point_data)) or "none"
    raise DatasetError(f"interpolate_to_image: no point attribute {scalar!r} (point attributes: {names}; "
                       "or x, y, z)")


def interpolate_to_image(ds: Dataset, scalar: str, *, method: str = "linear", bounds=None, dims=(256, 256),
                         dims_in: int | None = None, z=None, kernel: str = "thin_plate", epsilon=None,
                         support=None, smoothing=0.0, progress: ProgressFn | None = None,
                         cancel: CancelToken | None = None) -> ImageData:
    """Resample a point attribute, interpolated over the points, onto a 2-D grid in a plane z = const.

    Grid point (i, j) lies at (x0 + i·(x1 − x0)/(nx − 1), y0 + j·(y1 − y0)/(ny − 1), z).

    Parameters
    ----------
    ds : Dataset
        Any dataset with points.
    scalar : str
        A point attribute of ``ds`` (shape (N,) or (N, C); of a grid, its first time step), or ``"x"``,
        ``"y"``, ``"z"`` for a coordinate when no attribute has that name.
    method, kernel, epsilon, support, smoothing : optional
        As :func:`interpolate`.
    bounds : sequence of 4 float, optional
        (x0, y0, x1, y1); default the bounding box of the points' x, y.
    dims : sequence of 2 int
        Grid points (nx, ny), each >= 2.
    dims_in : {None, 2, 3}
        The sites' dimension: None or 2 interpolates over the points' x, y (z ignored: 2.5-D data such as
        a range scan or terrain); 3 interpolates over x, y, z and samples the plane z = ``z``.
    z : float, optional
        The grid's plane (its origin z). Default: 0 for 2-D sites, the middle of the points' z range for 3-D.
    progress, cancel : optional
        Progress callback ``(fraction, message)`` and cancel token.

    Returns
    -------
    ImageData
        dims (nx, ny, 1); point data ``scalar`` (float64, NaN where undefined, e.g. outside the hull) and
        ``valid`` (uint8: 1 where the value is finite).
    """
    if dims_in not in (None, 2, 3):
        raise DatasetError(f"interpolate_to_image: dims_in must be None, 2 or 3, got {dims_in!r}")
    d = 3 if dims_in == 3 else 2
    pts = np.asarray(ds.points, dtype=np.float64)
    sites = pts[:, :d]
    values = _scalar_of(ds, scalar)
    b, (nx, ny) = _bounds_dims(bounds, dims, sites[:, :2])
    if z is None:
        z0 = 0.5 * (float(pts[:, 2].min()) + float(pts[:, 2].max())) if d == 3 and len(pts) else 0.0
    else:
        try:
            z0 = float(z)
        except (TypeError, ValueError):
            raise DatasetError(f"interpolate_to_image: z must be a finite number, got {z!r}") from None
        if not np.isfinite(z0):
            raise DatasetError(f"interpolate_to_image: z must be a finite number, got {z!r}")
    xs = b[0] + np.arange(nx) * ((b[2] - b[0]) / (nx - 1))
    ys = b[1] + np.arange(ny) * ((b[3] - b[1]) / (ny - 1))
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    cols = [gx.ravel(order="F"), gy.ravel(order="F")]                 # x fastest
    if d == 3:
        cols.append(np.full(nx * ny, z0))
    queries = np.column_stack(cols)
    out = interpolate(sites, values, queries, method=method, kernel=kernel, epsilon=epsilon, support=support,
                      smoothing=smoothing, progress=progress, cancel=cancel)
    valid = np.isfinite(out.reshape(len(queries), -1)).all(axis=1).astype(np.uint8)
    grid = out.reshape((nx, ny, 1) + out.shape[1:], order="F") if out.ndim == 1 else \
        out.reshape(ny, nx, 1, -1).transpose(1, 0, 2, 3)
    return ImageData((nx, ny, 1), origin=(b[0], b[1], z0),
                     spacing=((b[2] - b[0]) / (nx - 1), (b[3] - b[1]) / (ny - 1), 1.0),
                     point_data={scalar: grid, "valid": valid.reshape((nx, ny, 1), order="F")})


def height_field(image: ImageData, scalar: str, scale: float = 1.0) -> TriangleMesh:
    """A 2-D grid's scalar as a surface z = scale · value, two triangles per grid quad.

    Parameters
    ----------
    image : ImageData
        dims (nx, ny, 1) with nx, ny >= 2.
    scalar : str
        A one-component point attribute of ``image``.
    scale : float
        Height per unit of the scalar (finite, non-zero).

    Returns
    -------
    TriangleMesh
        Vertices at the grid points whose value is finite, (x, y, scale · value); quads with a non-finite
        corner are skipped; point data ``scalar`` (float32) for colour mapping, named ``<scalar>_value``
        when ``scalar`` is ``x``, ``y`` or ``z`` (names that mesh formats such as PLY keep for coordinates).
    """
    if not isinstance(image, ImageData):
        raise DatasetError(f"height_field: expected an ImageData, got {type(image).__name__}")
    nx, ny, nz = image.dims
    if nz != 1 or nx < 2 or ny < 2:
        raise DatasetError(f"height_field: needs a 2-D grid, dims (nx >= 2, ny >= 2, 1), got {image.dims}")
    if scalar not in image.point_data:
        names = ", ".join(sorted(image.point_data)) or "none"
        raise DatasetError(f"height_field: no point attribute {scalar!r} (point attributes: {names})")
    a = np.asarray(image.point_data[scalar], dtype=np.float64)
    if a.shape != (nx, ny, 1):
        raise DatasetError(f"height_field: {scalar!r} must have one component, got shape {a.shape}")
    try:
        s = float(scale)
    except (TypeError, ValueError):
        raise DatasetError(f"height_field: scale must be a finite non-zero number, got {scale!r}") from None
    if not np.isfinite(s) or s == 0:
        raise DatasetError(f"height_field: scale must be a finite non-zero number, got {scale!r}")
    v = a[:, :, 0].ravel(order="F")                       # point (i, j) at i + nx * j
    ok = np.isfinite(v)
    new = np.full(nx * ny, -1, np.int64)
    new[ok] = np.arange(int(ok.sum()))
    i, j = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), indexing="ij")
    p00 = (i + nx * j).ravel()
    p10, p01, p11 = p00 + 1, p00 + nx, p00 + nx + 1
    quad_ok = ok[p00] & ok[p10] & ok[p01] & ok[p11]
    p00, p10, p01, p11 = p00[quad_ok], p10[quad_ok], p01[quad_ok], p11[quad_ok]
    faces = np.concatenate([np.column_stack([p00, p10, p11]), np.column_stack([p00, p11, p01])])
    x = image.origin[0] + np.arange(nx) * image.spacing[0]
    y = image.origin[1] + np.arange(ny) * image.spacing[1]
    gx, gy = np.meshgrid(x, y, indexing="ij")
    pts = np.column_stack([gx.ravel(order="F"), gy.ravel(order="F"), s * np.where(ok, v, 0.0)])[ok]
    key = f"{scalar}_value" if scalar in ("x", "y", "z") else scalar
    return TriangleMesh(pts, new[faces].reshape(-1, 3), point_data={key: v[ok].astype(np.float32)})

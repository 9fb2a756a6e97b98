"""Implicit surface from compactly supported radial basis functions (the text's first reconstruction method;
Carr et al. 2001, Turk & O'Brien 2002, Morse et al. 2001) and its zero set.

Constraints
    The samples are thinned to a minimum separation ``q = support / 3`` (a greedy maximal independent set
    of the graph joining samples closer than ``q`` whose normals agree, visited bucket by bucket);
    each kept sample becomes a centre at the mean of the samples it absorbed, with their mean normal (Carr
    et al. reduce the centres too). Without the thinning, the clumps of a random sampling make the matrix
    nearly singular. Every centre ``c`` carries the constraint ``f(c) = 0`` and two off-surface
    constraints ``f(c ± ε n) = ±ε`` along its normal (so f is not trivially zero; positive outside). An
    off-surface point whose nearest centre is not its own (a thin part, a concave fold) is retried at
    ε/2 and otherwise dropped. With ``smoothing`` > 0 each centre is first moved along its normal onto the
    Wendland-weighted tangent plane of the samples within :data:`DENOISE_FACTOR` × s (the weighted mean of
    their offsets along the normal, as a moving-least-squares projection does): on noisy samples this
    removes most of the noise across the surface, at the cost of a slight shrinkage where it is curved.
Basis
    Wendland's C2 function φ(r) = (1 − r/s)⁴₊ (4r/s + 1) of support ``s`` centred at every constraint
    point, **rescaled** (Deparis, Forti & Quarteroni 2014): f(x) = Σ cᵢ φᵢ(x) / Σ φᵢ(x). A plain
    compactly supported sum decays to zero between centres and at the edge of the support, which puts
    spurious zero crossings next to the data; the Shepard normalisation keeps f near the values of the
    closest constraints. Interpolation f(xⱼ) = yⱼ is the sparse symmetric positive definite system
    (Φ + λI) c = D y with Φ the Wendland matrix and D its row sums (λ = ``smoothing``, in units of
    φ(0) = 1: 0 interpolates, larger values trade exactness for smoothness on noisy data).
Solve
    Conjugate gradients from c = y (the solution of the rescaled system where the data are locally
    constant), to a relative residual of :data:`CG_RTOL`. The diagonal of Φ is constant, so a Jacobi
    preconditioner would be the identity; the thinning bounds the condition number instead (about 20
    iterations at the default support). The matrix is built from a bucket grid (numba), and refused
    beyond :data:`MAX_NONZEROS` entries before it is allocated.
Contour
    f is evaluated on a uniform grid of cell ``cell`` only within the support of the constraints (each
    adds to the grid points of its ball), is **undefined** where the Shepard weight Σ φᵢ is below
    :data:`MIN_WEIGHT` (about one constraint at 0.8 of its support: a band of about ε + 0.8 s on either
    side of the samples, which the cells the surface crosses must fit in — hence cell <= s), and the
    zero set comes from marching cubes with the undefined points masked
    (:func:`~splatview.algorithms.reconstruct.common.contour_implicit`), so there are no sheets away from
    the data: every output vertex lies within ``s + ε`` of a centre. Holes in the sampling wider than
    about the support stay open.

Defaults (:func:`rbf_defaults`) come from ``L``, the median distance from a sample to its 4th nearest
neighbour (:func:`~splatview.algorithms.reconstruct.common.spacing`, k = 4, robust to the clumps of a
random sampling): support ``s`` = :data:`SUPPORT_FACTOR` × L (gaps of a random sampling stay within it),
offset ε = :data:`OFFSET_FACTOR` × L (the separation of the centres), cell = :data:`CELL_FACTOR` × L,
enlarged where needed to keep the grid within :data:`DEFAULT_GRID_POINTS` points (the default support then
grows to at least :data:`CELL_SUPPORT_RATIO` cells). A cell larger than the support is refused.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.sparse
from scipy.spatial import cKDTree

from splatview.algorithms.core.datasets import DatasetError, TriangleMesh
from splatview.algorithms.core.progress import CancelToken, ProgressFn, Stepper, report
from splatview.algorithms.core.validate import nonnegative_number, positive_number
from splatview.algorithms.reconstruct import _rbf
from splatview.algorithms.reconstruct.common import (
    cloud_arrays,
    contour_implicit,
    implicit_grid,
    mesh_from_arrays,
    spacing,
)
from splatview.algorithms.reconstruct.normals import ensure_normals

__all__ = ["rbf_surface_arrays", "rbf_surface", "rbf_defaults", "SUPPORT_FACTOR", "OFFSET_FACTOR", "CELL_FACTOR",
           "SEPARATION_RATIO", "DENOISE_FACTOR", "CELL_SUPPORT_RATIO", "MIN_WEIGHT", "MAX_NONZEROS", "MAX_GRID_POINTS",
           "DEFAULT_GRID_POINTS", "CG_RTOL"]

SPACING_K = 4                   # the length L of the defaults: median distance to the 4th nearest neighbour
SUPPORT_FACTOR = 3.0            # default support s = this × L
OFFSET_FACTOR = 1.0             # default off-surface offset ε = this × L
CELL_FACTOR = 0.75              # default grid cell = this × L
SEPARATION_RATIO = 3.0          # centres are thinned to a separation of support / this
CELL_SUPPORT_RATIO = 2.0        # a default cell enlarged for the grid limit keeps the support >= this × cell
MIN_WEIGHT = 0.005              # f is undefined where the Shepard weight sum φ is below this
DENOISE_FACTOR = 2.0            # smoothing > 0: centres move onto the tangent plane of the samples within this × s
MAX_NONZEROS = 60_000_000       # most entries of the Wendland matrix (about 0.7 GB with its CSR indices)
MAX_GRID_POINTS = 80_000_000    # most points of the evaluation grid (13 bytes each)
DEFAULT_GRID_POINTS = 30_000_000  # the default cell is enlarged to keep the grid within this
CG_RTOL = 1e-3                  # relative residual of the conjugate-gradient solve
CG_MAXITER = 2000
_ROWS_CHUNK = 50_000            # matrix rows per kernel call between progress reports
_SPLAT_CHUNK = 20_000           # centres per evaluation call between progress reports


def _lengths(p: np.ndarray, tree: cKDTree | None = None) -> float:
    return spacing(p, SPACING_K, tree=tree)


def _resolve(p: np.ndarray, s, eps, h, tree: cKDTree | None = None) -> tuple[float, float, float, float]:
    """(support, offset, cell, L) with the ``None`` ones derived from the data (module docstring)."""
    L = _lengths(p, tree) if None in (s, eps, h) else 0.0
    s_given = s is not None
    s = SUPPORT_FACTOR * L if s is None else s
    eps = OFFSET_FACTOR * L if eps is None else eps
    if h is None:
        h = CELL_FACTOR * L
        ext = p.max(axis=0) - p.min(axis=0) + 2.0 * (s + eps)
        vol = float(np.prod(np.maximum(ext, h)))
        h = max(h, (vol / DEFAULT_GRID_POINTS) ** (1.0 / 3.0))
        if not s_given:
            s = max(s, CELL_SUPPORT_RATIO * h)   # an enlarged cell takes the support along
    if h > s:
        raise DatasetError(f"rbf: the cell {h:g} is larger than the support {s:g}; the band where f is defined "
                           "would not hold the cells the surface crosses (use a cell of at most half the support)")
    return s, eps, h, L


def rbf_defaults(points) -> dict:
    """The data-derived parameters of :func:`rbf_surface_arrays` (module docstring).

    Parameters
    ----------
    points : (N, 3) array, PointCloud or TriangleMesh
        The samples (N >= 8).

    Returns
    -------
    dict
        ``{"support": s, "offset": ε, "cell": float, "smoothing": 0.0, "separation": float, "spacing": L}``:
        the Wendland support, the off-surface offset, the grid cell, the smoothing (interpolation), the
        separation the centres are thinned to and the median distance to the 4th nearest neighbour they
        all come from.
    """
    p, _ = cloud_arrays(points, min_points=8, who="rbf")
    s, eps, h, L = _resolve(p, None, None, None)
    return {"support": s, "offset": eps, "cell": h, "smoothing": 0.0, "separation": s / SEPARATION_RATIO, "spacing": L}


# ------------------------------------------------------------------------------------------- constraints


def _buckets(x: np.ndarray, edge: float, lo: np.ndarray | None = None, dims: np.ndarray | None = None):
    """The points sorted into a uniform grid of buckets of the given edge from ``lo`` (default: their
    minimum): (order, sorted points, their bucket coordinates, grid dims, the occupied bucket keys and where
    each starts in the sorted points)."""
    ijk = np.floor((x - (x.min(axis=0) if lo is None else lo)) / edge).astype(np.int64)
    dims = ijk.max(axis=0) + 1 if dims is None else dims
    if float(np.prod(dims.astype(np.float64))) >= 2.0 ** 62:
        raise DatasetError(f"rbf: a length of {edge:g} is too small for the extent of the data")
    key = (ijk[:, 2] * dims[1] + ijk[:, 1]) * dims[0] + ijk[:, 0]
    order = np.argsort(key, kind="stable")
    keys, starts = np.unique(key[order], return_index=True)
    return (order, np.ascontiguousarray(x[order]), np.ascontiguousarray(ijk[order]), dims, keys,
            np.append(starts, len(x)).astype(np.int64))


def _thin(p, n, sep):
    """Centres (mean of the samples each kept sample absorbed) and their unit mean normals."""
    order, x, ijk, dims, keys, starts = _buckets(p, sep)
    nrm = np.ascontiguousarray(n[order])
    m = len(p)
    label = np.empty(m, np.int64)
    # coincident samples always merge (their rows would be equal), whatever their normals
    _rbf.thin(x, nrm, ijk, dims, keys, starts, sep, 1e-3 * sep,
              np.arange(m, dtype=np.int64), label)
    heads, lab = np.unique(label, return_inverse=True)
    cnt = np.bincount(lab).astype(np.float64)
    centres = np.stack([np.bincount(lab, x[:, a]) for a in range(3)], axis=1) / cnt[:, None]
    nsum = np.stack([np.bincount(lab, nrm[:, a]) for a in range(3)], axis=1)
    length = np.linalg.norm(nsum, axis=1)
    weak = length < 1e-6 * cnt           # opposite normals merged at one spot: keep the head's own normal
    nsum[weak] = nrm[heads[weak]]
    length[weak] = 1.0
    return centres, nsum / length[:, None]


def _denoise(centres, normals, p, radius):
    """The centres moved along their normals onto the Wendland-weighted tangent plane of the samples within
    ``radius`` (smoothing > 0)."""
    lo = np.minimum(p.min(axis=0), centres.min(axis=0))
    dims = np.floor((np.maximum(p.max(axis=0), centres.max(axis=0)) - lo) / radius).astype(np.int64) + 1
    _, x, _, dims, keys, starts = _buckets(p, radius, lo, dims)
    c_ijk = np.floor((centres - lo) / radius).astype(np.int64)
    shift = np.empty(len(centres))
    _rbf.plane_shift(np.ascontiguousarray(centres), np.ascontiguousarray(normals), c_ijk, x, dims, keys, starts,
                     radius, shift)
    return centres + shift[:, None] * normals


def _constraints(centres, normals, eps):
    """Constraint points and values: the centres (0), then the accepted points c ± ε n (± ε)."""
    m = len(centres)
    tree = cKDTree(centres)
    own = np.arange(m)
    pts, vals = [centres], [np.zeros(m)]
    for sign in (1.0, -1.0):
        e = np.full(m, eps)
        todo = own
        for _ in range(2):               # ε, then ε/2 for the rejected
            q = centres[todo] + sign * e[todo, None] * normals[todo]
            d, near = tree.query(q, k=1, workers=-1)
            ok = (near == todo) | (d >= 0.999 * e[todo])
            pts.append(q[ok])
            vals.append(sign * e[todo][ok])
            todo = todo[~ok]
            e[todo] *= 0.5
            if not len(todo):
                break
    return np.concatenate(pts), np.concatenate(vals)


# ------------------------------------------------------------------------------------------------ system


def _matrix(x, s, progress, cancel):
    """The Wendland matrix of the points ``x`` for support ``s`` and the bucket order the points were
    sorted into (the matrix rows follow that order)."""
    order, x, ijk, dims, keys, starts = _buckets(x, s)
    n = len(x)
    counts = np.zeros(n, np.int64)
    dummy_i, dummy_f, dummy_p = np.zeros(0, np.int32), np.zeros(0), np.zeros(1, np.int64)
    for r0 in range(0, n, _ROWS_CHUNK):
        report(progress, cancel, 0.5 * r0 / n, "rbf: counting matrix entries")
        _rbf.wendland_rows(x, ijk, dims, keys, starts, s, r0, min(r0 + _ROWS_CHUNK, n), True, dummy_p, dummy_i,
                           dummy_f, counts)
    nnz = int(counts.sum())
    if nnz > MAX_NONZEROS:  # (also keeps the CSR indices within int32)
        raise DatasetError(f"rbf: a support of {s:g} gives {nnz} matrix entries ({nnz / n:.0f} per constraint; at "
                           f"most {MAX_NONZEROS}); use a smaller support")
    indptr = np.zeros(n + 1, np.int64)
    np.cumsum(counts, out=indptr[1:])
    indices = np.empty(nnz, np.int32)
    data = np.empty(nnz, np.float64)
    for r0 in range(0, n, _ROWS_CHUNK):
        report(progress, cancel, 0.5 + 0.5 * r0 / n, "rbf: matrix entries")
        _rbf.wendland_rows(x, ijk, dims, keys, starts, s, r0, min(r0 + _ROWS_CHUNK, n), False, indptr, indices,
                           data, counts)
    # one index dtype (scipy would convert mixed index arrays at every product)
    return scipy.sparse.csr_matrix((data, indices, indptr.astype(np.int32)), shape=(n, n)), order


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    # einsum, not BLAS: a threaded BLAS dot of 10^5 numbers can cost more than the sparse product on a busy machine
    return float(np.einsum("i,i->", a, b))


def _cg(A, b, x, progress, cancel):
    """Conjugate gradients on the SPD matrix A from x, to a relative residual of CG_RTOL."""
    r = b - A @ x
    p = r.copy()
    rr = _dot(r, r)
    goal = CG_RTOL ** 2 * _dot(b, b)
    for it in range(CG_MAXITER):
        if rr <= goal:
            return x, it
        report(progress, cancel, min(0.95, it / 200), f"rbf: conjugate gradients, iteration {it}")
        Ap = A @ p
        pAp = _dot(p, Ap)
        if not pAp > 0:
            break
        alpha = rr / pAp
        x += alpha * p
        r -= alpha * Ap
        rr_new = _dot(r, r)
        p *= rr_new / rr
        p += r
        rr = rr_new
    if rr <= goal:
        return x, CG_MAXITER
    raise DatasetError(f"rbf: the system did not converge in {CG_MAXITER} conjugate-gradient iterations (relative "
                       f"residual {math.sqrt(rr / max(goal, 1e-300)) * CG_RTOL:.2g}); give smoothing > 0")


# ---------------------------------------------------------------------------------------------- public API


def rbf_surface_arrays(points, normals, *, support: float | None = None, offset: float | None = None,
                       cell: float | None = None, smoothing: float = 0.0, progress: ProgressFn | None = None,
                       cancel: CancelToken | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The zero set of the rescaled compactly supported RBF interpolant of the samples and their
    off-surface constraints (module docstring).

    Parameters
    ----------
    points : (N, 3) array
        The samples (N >= 8, finite).
    normals : (N, 3) array
        Their consistently oriented normals (outward; non-zero).
    support : float, optional
        Wendland support radius s (> 0; default 3 × the median 4th-neighbour distance L, and at least 2
        cells when the default cell is enlarged). The centres are thinned to a separation of s / 3; larger
        supports bridge wider gaps, smooth more and resolve less.
    offset : float, optional
        Off-surface offset ε (> 0; default L).
    cell : float, optional
        Grid cell of the contour (> 0, at most the support; default 0.75 L, enlarged to keep the grid
        within 3·10⁷ points).
    smoothing : float
        λ >= 0 added to the diagonal of the Wendland matrix, whose diagonal is 1 and whose row sums are about 3
        at the default support (0 interpolates; 1 to 10 smooths noisy samples); > 0 also moves the centres
        onto the local tangent planes of the samples (module docstring).
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    vertices : (V, 3) float64
    faces : (F, 3) int32
        Oriented outward (toward increasing f).

    Raises
    ------
    DatasetError
        Non-finite, coincident or too few points, missing or zero normals, a non-positive support, offset
        or cell, a cell larger than the support, a negative smoothing, a grid above :data:`MAX_GRID_POINTS`
        points or a matrix above :data:`MAX_NONZEROS` entries (both before they are allocated), a solve that
        does not converge.
    """
    who = "rbf"
    p, n = cloud_arrays(points, normals, need_normals=True, min_points=8, who=who)
    if not float(np.ptp(p, axis=0).max()) > 0:
        raise DatasetError(f"{who}: all {len(p)} points coincide; there is no surface to fit")
    lam = nonnegative_number(f"{who}: smoothing", smoothing)
    s = None if support is None else positive_number(f"{who}: support", support)
    eps = None if offset is None else positive_number(f"{who}: offset", offset)
    h = None if cell is None else positive_number(f"{who}: cell", cell)
    report(progress, cancel, 0.0, "rbf: spacing")
    s, eps, h, _ = _resolve(p, s, eps, h)
    lo, hi = p.min(axis=0), p.max(axis=0)
    pad = int(math.ceil((s + eps) / h)) + 1
    origin, h, dims = implicit_grid(lo, hi, h, pad=pad, max_points=MAX_GRID_POINTS, who=who)

    report(progress, cancel, 0.02, "rbf: thinning the samples")
    centres, cn = _thin(p, n, s / SEPARATION_RATIO)
    if lam:
        report(progress, cancel, 0.04, "rbf: moving the centres onto the local tangent planes")
        centres = _denoise(centres, cn, p, DENOISE_FACTOR * s)
    x, y = _constraints(centres, cn, eps)
    if len(x) == len(centres):
        raise DatasetError(f"{who}: no off-surface point could be placed at offset {eps:g}; use a smaller offset")
    A, order = _matrix(x, s, Stepper(progress, cancel, 0.05, 0.2), cancel)
    x, y = x[order], y[order]
    w = np.asarray(A.sum(axis=1)).ravel()
    if lam:
        A = A + lam * scipy.sparse.identity(len(x), format="csr")
    coef, _ = _cg(A, w * y, y.copy(), Stepper(progress, cancel, 0.2, 0.55), cancel)
    del A

    num = np.zeros(dims, np.float32, order="F")
    den = np.zeros(dims, np.float32, order="F")
    for s0 in range(0, len(x), _SPLAT_CHUNK):
        report(progress, cancel, 0.55 + 0.3 * s0 / len(x), "rbf: evaluating on the grid")
        _rbf.splat(x[s0:s0 + _SPLAT_CHUNK], coef[s0:s0 + _SPLAT_CHUNK], s, origin, h, num, den)
    valid = den >= MIN_WEIGHT
    np.divide(num, den, out=num, where=valid)
    num[~valid] = 0.0
    del den
    report(progress, cancel, 0.85, "rbf: contour")
    return contour_implicit(num, origin, h, valid=valid, progress=Stepper(progress, cancel, 0.85, 1.0),
                            cancel=cancel)


def rbf_surface(ds, *, support: float | None = None, offset: float | None = None, cell: float | None = None,
                smoothing: float = 0.0, k: int = 10, progress: ProgressFn | None = None,
                cancel: CancelToken | None = None) -> TriangleMesh:
    """The RBF implicit surface of a cloud: its normals (estimated from ``k`` neighbours and MST-oriented
    when it has none), then :func:`rbf_surface_arrays`.

    Parameters
    ----------
    ds : PointCloud, TriangleMesh or (N, 3) array
        The samples (a mesh gives its vertices and vertex normals).
    support, offset, cell, smoothing
        See :func:`rbf_surface_arrays`.
    k : int
        Neighbours of the normal estimate.
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    TriangleMesh
        Outward oriented.
    """
    p, n = ensure_normals(ds, k=k, progress=Stepper(progress, cancel, 0.0, 0.2), cancel=cancel)
    v, f = rbf_surface_arrays(p, n, support=support, offset=offset, cell=cell, smoothing=smoothing,
                              progress=Stepper(progress, cancel, 0.2, 1.0), cancel=cancel)
    return mesh_from_arrays(v, f)

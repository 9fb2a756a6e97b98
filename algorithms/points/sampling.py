"""Surface sampling: points on a triangle mesh, area-uniform, with exact face normals.

:func:`sample_surface` draws ``n`` points from a :class:`~algorithms.datasets.TriangleMesh`:

1. a face is chosen with probability proportional to its area (times an optional density weight);
2. a point is drawn uniformly inside the face with the square-root trick
   (``s = sqrt(r1)``; ``p = (1 - s) a + s (1 - r2) b + s r2 c``);
3. its normal is the face's exact unit normal, oriented by the face winding (``(b - a) x (c - a)``);
4. optionally Gaussian noise is added along the normal, and a fraction of the points is replaced
   by outliers drawn uniformly in the enlarged bounding box.

The helpers :func:`add_noise_and_outliers` and :func:`rejection_sample` are shared with the
procedural generators in ``assets/``.

>>> from splatview.algorithms.core.datasets import TriangleMesh
>>> m = TriangleMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
>>> pc = sample_surface(m, 100, seed=1)
>>> pc.n_points, bool((pc.normals[:, 2] == 1).all())
(100, True)
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from ..core.datasets import DatasetError, PointCloud, TriangleMesh
from ..core.progress import CancelToken, ProgressFn, report
from ..core.validate import MAX_COUNT, count

__all__ = ["sample_surface", "sample_triangles", "add_noise_and_outliers", "rejection_sample", "check_fractions",
           "random_unit_vectors", "MAX_SAMPLES", "OUTLIER_MARGIN"]

MAX_SAMPLES = MAX_COUNT
#: outliers are drawn in the bounding box enlarged by this fraction of its diagonal on every side
OUTLIER_MARGIN = 0.1
_CHUNK = 1 << 22


def check_fractions(noise, outliers) -> tuple[float, float]:
    """Validate ``noise >= 0`` and ``0 <= outliers < 1`` (both finite numbers).

    Parameters
    ----------
    noise : float
        Std as a fraction of the bounding-box diagonal.
    outliers : float
        Fraction of points replaced.

    Returns
    -------
    (noise, outliers) : (float, float)
    """
    try:
        noise_f, out_f = float(noise), float(outliers)
    except (TypeError, ValueError):
        raise DatasetError(f"noise/outliers: expected numbers, got {noise!r}, {outliers!r}") from None
    if not np.isfinite(noise_f) or noise_f < 0:
        raise DatasetError(f"noise: must be a finite number >= 0 (std as a fraction of the bounding-box "
                           f"diagonal), got {noise!r}")
    if not np.isfinite(out_f) or not 0.0 <= out_f < 1.0:
        raise DatasetError(f"outliers: must be a fraction in [0, 1), got {outliers!r}")
    return noise_f, out_f


def random_unit_vectors(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` directions uniform on the unit sphere (normalized Gaussian vectors).

    Parameters
    ----------
    rng : numpy.random.Generator
    n : int

    Returns
    -------
    (n, 3) float64
    """
    v = rng.standard_normal((n, 3))
    ln = np.linalg.norm(v, axis=1, keepdims=True)
    bad = ln[:, 0] < 1e-12
    while bad.any():  # practically never
        v[bad] = rng.standard_normal((int(bad.sum()), 3))
        ln = np.linalg.norm(v, axis=1, keepdims=True)
        bad = ln[:, 0] < 1e-12
    return v / ln


def rejection_sample(rng: np.random.Generator, n: int, propose: Callable[[int], tuple],
                     accept_prob: Callable[..., np.ndarray], *, max_rounds: int = 1000) -> tuple:
    """Draw ``n`` accepted samples: ``propose(m)`` returns a tuple of arrays of length m,
    ``accept_prob(*arrays)`` the acceptance probability in [0, 1] of each (an error if above 1,
    which would bias the result).

    Parameters
    ----------
    rng : numpy.random.Generator
    n : int
        Samples wanted.
    propose : callable m -> tuple of (m, ...) arrays
    accept_prob : callable (*arrays) -> (m,) probabilities
    max_rounds : int
        Proposal rounds before giving up.

    Returns
    -------
    tuple of arrays
        The accepted samples, each of length n.
    """
    got: list[tuple] = []
    have = 0
    for _ in range(max_rounds):
        need = n - have
        if need <= 0:
            break
        m = min(max(int(need * 1.3) + 64, 1024), _CHUNK)
        cand = propose(m)
        p = np.asarray(accept_prob(*cand), dtype=np.float64)
        if p.size and p.max() > 1.0 + 1e-9:
            raise AssertionError(f"rejection_sample: acceptance probability {p.max()} > 1")
        keep = rng.random(m) < p
        sel = tuple(np.asarray(a)[keep] for a in cand)
        got.append(sel)
        have += int(keep.sum())
    else:
        raise DatasetError("rejection sampling did not converge (density too concentrated)")
    out = tuple(np.concatenate([g[k] for g in got])[:n] for k in range(len(got[0])))
    return out


def add_noise_and_outliers(rng: np.random.Generator, positions: np.ndarray, normals: np.ndarray,
                           noise: float, outliers: float,
                           bounds: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Offset each point along its normal by N(0, (noise * diag)^2) and replace ``round(outliers * n)``
    randomly chosen points by points uniform in ``bounds`` (2,3) enlarged by ``OUTLIER_MARGIN * diag``
    on every side, with random unit normals. ``diag`` is the diagonal of ``bounds``.

    Parameters
    ----------
    rng : numpy.random.Generator
    positions, normals : (n, 3) arrays
    noise : float
        Std as a fraction of the diagonal.
    outliers : float
        Fraction in [0, 1).
    bounds : (2, 3) array
        Bounding box (min, max).

    Returns
    -------
    positions : (n, 3) float64
    normals : (n, 3) float64
    outlier : (n,) bool
        New arrays; the inputs are untouched.
    """
    pos = np.array(positions, dtype=np.float64)
    nrm = np.array(normals, dtype=np.float64)
    n = len(pos)
    lo, hi = np.asarray(bounds, dtype=np.float64)
    diag = float(np.linalg.norm(hi - lo))
    mask = np.zeros(n, dtype=bool)
    if noise > 0:
        pos += nrm * (rng.standard_normal(n) * (noise * diag))[:, None]
    k = int(round(outliers * n))
    if k > 0:
        idx = rng.choice(n, size=k, replace=False)
        margin = OUTLIER_MARGIN * diag if diag > 0 else 1.0
        elo, ehi = lo - margin, hi + margin
        pos[idx] = elo + rng.random((k, 3)) * (ehi - elo)
        nrm[idx] = random_unit_vectors(rng, k)
        mask[idx] = True
    return pos, nrm, mask


def _rng(seed) -> np.random.Generator:
    """``seed``: a Generator, None (fresh entropy) or an integer >= 0."""
    if seed is None or isinstance(seed, np.random.Generator):
        return np.random.default_rng(seed)
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise DatasetError(f"seed: expected an integer >= 0 (or a numpy Generator), got {seed!r}")
    return np.random.default_rng(int(seed))


def _face_weights(mesh: TriangleMesh, areas: np.ndarray, density) -> np.ndarray:
    if density is None:
        return areas
    if callable(density):
        v = mesh.points.astype(np.float64)
        cent = v[mesh.faces].mean(axis=1)
        try:
            w = np.asarray(density(cent), dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise DatasetError(f"density: the callable failed on face centroids (M,3): {exc}") from None
        what = "density(centroids)"
    else:
        try:
            w = np.asarray(density, dtype=np.float64)
        except (TypeError, ValueError):
            raise DatasetError("density: expected a callable or a per-face array, "
                               f"got {type(density).__name__}") from None
        what = "density"
    if w.ndim == 0:
        w = np.full(len(areas), float(w))
    if w.shape != areas.shape:
        raise DatasetError(f"{what}: expected one weight per face, shape ({len(areas)},), got {w.shape}")
    if not np.isfinite(w).all() or (w < 0).any():
        raise DatasetError(f"{what}: weights must be finite and >= 0")
    return areas * w


def _interp(attr: np.ndarray, faces: np.ndarray, fidx: np.ndarray, bary: np.ndarray) -> np.ndarray:
    a = attr.astype(np.float64)
    tri = a[faces[fidx]]  # (k, 3) or (k, 3, C)
    if a.ndim == 1:
        return (tri * bary).sum(axis=1)
    return (tri * bary[:, :, None]).sum(axis=1)


def _cast_like(vals: np.ndarray, like: np.ndarray) -> np.ndarray:
    if like.dtype.kind in "iub":
        info = np.iinfo(like.dtype) if like.dtype.kind != "b" else None
        r = np.rint(vals)
        if info is not None:
            r = np.clip(r, info.min, info.max)
        return r.astype(like.dtype)
    return vals.astype(like.dtype)


def sample_triangles(points: np.ndarray, faces: np.ndarray, n: int, rng: np.random.Generator, *,
                     weights: np.ndarray | None = None, progress: ProgressFn | None = None,
                     cancel: CancelToken | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Draw ``n`` points on triangles: a face with probability proportional to its weight, a point
    uniformly inside it (square-root trick).

    Parameters
    ----------
    points : (N, 3) array
        Vertex positions.
    faces : (M, 3) int array
        Triangles.
    n : int
        Number of samples.
    rng : numpy.random.Generator
    weights : (M,) float array, optional
        Face weights >= 0 with a positive sum (default: the face areas).

    Returns
    -------
    positions : (n, 3) float64
    face_index : (n,) int64
        The face each sample lies on (an index map into ``faces``).
    bary : (n, 3) float64
        Barycentric coordinates of each sample in its face.
    """
    v = np.asarray(points, np.float64)
    f = np.asarray(faces)
    if weights is None:
        weights = 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
    w = np.asarray(weights, np.float64)
    cdf = np.cumsum(w)
    cdf /= cdf[-1]
    pos = np.empty((n, 3), np.float64)
    fidx = np.empty(n, np.int64)
    bary = np.empty((n, 3), np.float64)
    for start in range(0, n, _CHUNK):
        report(progress, cancel, start / n, "sampling surface")
        m = min(_CHUNK, n - start)
        fi = np.searchsorted(cdf, rng.random(m), side="right")
        fi = np.minimum(fi, len(cdf) - 1)
        # guard against float round-off picking a zero-weight face at a cdf plateau
        zero = w[fi] <= 0
        if zero.any():
            nz = np.flatnonzero(w > 0)
            fi[zero] = nz[np.searchsorted(nz, fi[zero]).clip(max=len(nz) - 1)]
        s = np.sqrt(rng.random(m))
        r2 = rng.random(m)
        b = np.stack([1.0 - s, s * (1.0 - r2), s * r2], axis=1)
        tri = v[f[fi]]  # (m,3,3)
        pos[start:start + m] = np.einsum("mk,mkd->md", b, tri)
        fidx[start:start + m] = fi
        bary[start:start + m] = b
    return pos, fidx, bary


def sample_surface(mesh: TriangleMesh, n: int, seed=0, *, noise: float = 0.0, outliers: float = 0.0,
                   density=None, progress: ProgressFn | None = None,
                   cancel: CancelToken | None = None) -> PointCloud:
    """Sample ``n`` points on the surface of ``mesh``, area-uniform.

    Parameters
    ----------
    mesh : TriangleMesh with positive total area.
    n : int in [1, 10**8].
    seed : seed for ``np.random.default_rng`` (or a ``np.random.Generator``).
    noise : std of a Gaussian offset along the normal, as a fraction of the mesh bounding-box diagonal.
    outliers : fraction in [0, 1) of the points replaced by points uniform in the bounding box enlarged by
        ``OUTLIER_MARGIN`` (10 %) of its diagonal on every side; their normals are random unit vectors.
    density : non-uniform density, multiplying the area weights: a per-face array (M,) of weights >= 0,
        or a callable ``density(centroids (M,3)) -> (M,)`` evaluated at the face centroids.

    Returns
    -------
    PointCloud with ``normals`` (exact unit face normals, oriented as the face winding), ``point_data``
    ``"face_index"`` (int32; -1 for outliers), ``"outlier"`` (uint8, only when ``outliers > 0``), the mesh's
    vertex ``colors`` and ``point_data`` interpolated barycentrically (dtype kept; outliers keep the values of
    the sample they replaced) and its ``cell_data`` copied from the sampled face.
    """
    if not isinstance(mesh, TriangleMesh):
        raise DatasetError(f"sample_surface: expected a TriangleMesh, got {type(mesh).__name__}")
    n = count(n)
    noise, outliers = check_fractions(noise, outliers)
    areas = mesh.face_areas()
    if mesh.n_faces == 0 or not np.isfinite(areas).all() or areas.sum() <= 0:
        raise DatasetError(f"sample_surface: the mesh has no surface to sample (total area "
                           f"{float(areas.sum()) if len(areas) else 0.0}, {mesh.n_faces} faces)")
    w = _face_weights(mesh, areas, density)
    total = w.sum()
    if not total > 0:
        raise DatasetError("density: the weighted area is zero (all weights zero on faces with area)")
    rng = _rng(seed)

    f = mesh.faces
    fn = mesh.face_normals(normalize=True)
    pos, fidx, bary = sample_triangles(mesh.points, f, n, rng, weights=w, progress=progress, cancel=cancel)
    nrm = fn[fidx]

    pd: dict[str, np.ndarray] = {}
    colors = None
    if mesh.colors is not None:
        colors = _cast_like(_interp(mesh.colors, f, fidx, bary), mesh.colors)
    for k, a in mesh.point_data.items():
        pd[k] = _cast_like(_interp(a, f, fidx, bary), a)
    for k, a in mesh.cell_data.items():
        if k not in pd:
            pd[k] = a[fidx]

    mask = np.zeros(n, bool)
    if noise > 0 or outliers > 0:
        pos, nrm, mask = add_noise_and_outliers(rng, pos, nrm, noise, outliers, mesh.bounds)
    face_index = fidx.astype(np.int32)
    face_index[mask] = -1
    pd["face_index"] = face_index
    if outliers > 0:
        pd["outlier"] = mask.astype(np.uint8)
    report(progress, cancel, 1.0, "sampling surface")
    return PointCloud(pos, normals=nrm, colors=colors, point_data=pd)

"""The medial point cloud (surface skeleton) of an oriented point cloud by shrinking balls (Ma, Bae and
Choi 2012; Telea, ch. 8).

**Shrinking balls.** For each sample ``p`` with unit normal ``n`` (pointing outward) the ball tangent at
``p`` on the inner side, centre ``c = p - r n``, starts with the radius :data:`INITIAL_RADIUS` times the
bounding-box diagonal. Each round finds the sample ``q`` nearest to ``c`` (a KD-tree query of all balls
not yet settled at once); when ``q`` lies strictly inside the ball (``|c - q| < r - tol``, ``tol`` =
:data:`TOLERANCE` times the diagonal) the ball shrinks to the one tangent at ``p`` through ``q``,

    r = |p - q|^2 / (2 n . (p - q)),

and the next round tests it again; a ball with no sample strictly inside has settled. ``q`` is its
*partner*: the second sample the maximal ball touches. The outer skeleton (``outer=True``) uses ``-n``:
balls outside the surface; those that never shrink below the initial bound (outside a convex part they
touch nothing) are unbounded and dropped, as are balls that have not settled after :data:`MAX_ROUNDS`
rounds.

**Speed.** Instead of the bound, each ball starts from a guess: the balls of every eighth sample are found
first (recursively, down to about ``_COARSEST`` samples), and a ball starts at ``_GUESS`` times the largest
radius of the four nearest coarse balls. A ball at least as large as the maximal one shrinks onto it (each
shrink passes through a sample outside the maximal ball); a guess that touches no sample, or whose first
shrink the guard refuses, may be too small, so it grows by ``_GROW`` (at most to the bound) and is tried
again. Each round queries the unsettled balls in chunks sorted by radius, each chunk's query bounded by its
largest radius. Queries from the centre of a ball that touches very many samples at once (a sampled
perfect sphere: every sample is on the centre's ball) visit every leaf of the tree: such shapes are slow
at 10^5 samples and more.

**Stability guard** (Ma, Bae and Choi's denoising). The separation angle ``theta`` between ``p`` and
``q`` seen from the centre, with ``|p - q| = 2 r sin(theta / 2)``, is small when ``q`` is a neighbour of
``p`` that noise (or a normal slightly off the true one) put inside the ball. A shrink whose new partner is
seen under less than ``min_angle`` degrees is refused: the ball stops at the previous radius with the
previous partner, so noise does not cut balls down to specks at the surface. A ball whose very first
partner is refused keeps the initial radius: unbounded, dropped (all balls of a noisy flat patch).

**Importance** of a centre: the feature span ``|p - q| = 2 r sin(theta / 2)``, the chord between the two
samples its ball touches. It grows with both the radius and the separation angle, so the centres of large
balls touching opposite sides of a part rank first and the centres near the ends of the skeleton's sheets
(small angle, small balls: the ones noise creates) rank last; :func:`simplify_indices` keeps the
``keep`` fraction ranked highest.

Input handling: a cloud without normals (estimate them first), non-finite points or normals, a zero
normal, fewer than :data:`MIN_POINTS` samples, ``min_angle`` outside [0, 180) or ``keep`` outside (0, 1]:
a :class:`DatasetError`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from splatview.algorithms.core.datasets import DatasetError, PointCloud, TriangleMesh
from splatview.algorithms.core.progress import CancelToken, ProgressFn, report
from splatview.algorithms.core.validate import finite_number
from splatview.algorithms.mesh.common import compact, vertex_normals

__all__ = ["MedialResult", "oriented_cloud", "medial_arrays", "simplify_indices", "skeleton",
           "INITIAL_RADIUS", "TOLERANCE", "MAX_ROUNDS", "MIN_POINTS"]

#: balls start with this times the bounding-box diagonal as radius; a ball still that large is unbounded
INITIAL_RADIUS = 1.0
#: a sample counts as inside a ball when it is nearer the centre than the radius minus this times the diagonal
TOLERANCE = 1e-7
#: balls that still shrink after this many rounds are dropped
MAX_ROUNDS = 64
#: fewest samples
MIN_POINTS = 4
_CHUNK = 1 << 14          # balls per KD-tree query (sorted by radius: each chunk's bound is tight)
_LEVEL = 8                # the coarser level has every eighth sample
_COARSEST = 4096          # no coarser level below this many samples
_GUESS = 1.05             # a ball starts at this times the largest radius of the nearest coarse balls
_GROW = 1.5               # a guessed ball that touches nothing grows by this factor


@dataclass(frozen=True)
class MedialResult:
    """The settled, stable maximal balls of a shrinking-ball run (K of them).

    Attributes
    ----------
    centers : (K, 3) float64
    radius : (K,) float64
    source : (K,) int64
        The sample each ball is tangent at.
    partner : (K,) int64
        The sample that stopped the ball.
    angle : (K,) float64
        Separation angle in degrees between source and partner seen from the centre.
    importance : (K,) float64
        Feature span ``|p - q|``; larger is more significant.
    """

    centers: np.ndarray
    radius: np.ndarray
    source: np.ndarray
    partner: np.ndarray
    angle: np.ndarray
    importance: np.ndarray

    def __len__(self) -> int:
        return len(self.radius)


# ----------------------------------------------------------------------------- input


def _oriented(source) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points, unit normals and the index of each in ``source``'s points."""
    if isinstance(source, TriangleMesh):
        if source.n_faces == 0:
            raise DatasetError("skeleton: the mesh has no faces")
        v = np.asarray(source.points, np.float64)
        f = np.asarray(source.faces, np.int64)
        vn = vertex_normals(v, f)
        _, _, kept = compact(v, f)
        kept = kept[np.linalg.norm(vn[kept], axis=1) > 0.5]   # vertices on degenerate faces only: no normal
        return v[kept], vn[kept], kept
    if isinstance(source, PointCloud):
        if source.normals is None:
            raise DatasetError("skeleton: the point cloud has no normals; estimate them first")
        p = np.asarray(source.points, np.float64)
        n = np.asarray(source.normals, np.float64)
        return p, n, np.arange(len(p), dtype=np.int64)
    raise DatasetError(f"skeleton: expected a PointCloud with normals or a TriangleMesh, got {type(source).__name__}")


def oriented_cloud(source) -> tuple[np.ndarray, np.ndarray]:
    """The oriented samples a skeleton is computed from.

    Parameters
    ----------
    source : PointCloud or TriangleMesh
        A cloud with normals (taken as they are, normalised), or a mesh: its vertices that faces use, with
        the area-weighted average of their faces' normals (vertices only on degenerate faces are left out).

    Returns
    -------
    points : (N, 3) float64
    normals : (N, 3) float64
        Unit vectors (pointing outward when the mesh is wound counter-clockwise seen from outside).
    """
    p, n, _ = _oriented(source)
    return p, _unit_normals(n, len(p))


def _unit_normals(normals: np.ndarray, n_points: int) -> np.ndarray:
    n = np.asarray(normals, np.float64)
    if n.shape != (n_points, 3):
        raise DatasetError(f"skeleton: expected normals of shape ({n_points}, 3), got {n.shape}")
    if not np.isfinite(n).all():
        bad = int(np.flatnonzero(~np.isfinite(n).all(axis=1))[0])
        raise DatasetError(f"skeleton: normal {bad} has a non-finite component")
    length = np.linalg.norm(n, axis=1)
    if n_points and length.min() < 1e-12:
        raise DatasetError(f"skeleton: normal {int(np.argmin(length))} is zero; every sample needs a direction")
    return n / length[:, None]


def _check_points(points) -> np.ndarray:
    try:
        p = np.asarray(points, np.float64)
    except (TypeError, ValueError):
        raise DatasetError("skeleton: points must be a numeric array") from None
    if p.ndim != 2 or p.shape[1] != 3:
        raise DatasetError(f"skeleton: expected points of shape (N, 3), got {p.shape}")
    if not np.isfinite(p).all():
        bad = int(np.flatnonzero(~np.isfinite(p).all(axis=1))[0])
        raise DatasetError(f"skeleton: point {bad} has a non-finite coordinate")
    if len(p) < MIN_POINTS:
        raise DatasetError(f"skeleton: need at least {MIN_POINTS} samples, got {len(p)}")
    return p


def _min_angle(value) -> float:
    a = finite_number("skeleton: min_angle", value)
    if not 0.0 <= a < 180.0:
        raise DatasetError(f"skeleton: min_angle must lie in [0, 180) degrees, got {a:g}")
    return a


def _keep(value) -> float:
    k = finite_number("skeleton: keep", value)
    if not 0.0 < k <= 1.0:
        raise DatasetError(f"skeleton: keep must be a fraction in (0, 1], got {k:g}")
    return k


# ----------------------------------------------------------------------------- shrinking balls


def _shrink(tree, p, inward, radius, r_cap, tol, cos_min, prog, lo_frac, hi_frac):
    """Shrink every ball from ``radius`` (in place). A ball that starts below ``r_cap`` (a guess) and finds
    no sample inside, or whose first shrink the guard refuses, grows by ``_GROW`` (at most to ``r_cap``)
    and is tried again.

    Returns ``partner`` (-1: never shrank) and ``settled``."""
    n = len(p)
    partner = np.full(n, -1, np.int64)
    active = np.arange(n, dtype=np.int64)
    for rnd in range(MAX_ROUNDS):
        if not len(active):
            break
        frac = lo_frac + (hi_frac - lo_frac) * (1.0 - 0.75 ** rnd)
        prog(frac, f"skeleton: shrinking balls, round {rnd + 1}, {len(active)} of {n} left")
        order = active[np.argsort(radius[active], kind="stable")]
        still = []
        for lo in range(0, len(order), _CHUNK):
            if lo:
                prog(frac, f"skeleton: shrinking balls, round {rnd + 1}, {len(active)} of {n} left")
            idx = order[lo:lo + _CHUNK]
            r = radius[idx]
            pi = p[idx]
            d = inward[idx]
            c = pi + r[:, None] * d
            # only samples within the largest radius of the chunk matter (sorted by radius: a tight bound)
            dist, q = tree.query(c, k=1, distance_upper_bound=float(r[-1]), workers=-1)
            inside = (dist < r - tol) & (q != idx)
            grow = idx[~inside & (partner[idx] < 0) & (radius[idx] < r_cap)]   # a guess too small: grow it
            radius[grow] = np.minimum(r_cap, _GROW * radius[grow])
            still.append(grow)
            idx, q, pi, d = idx[inside], q[inside], pi[inside], d[inside]
            pq = p[q] - pi
            den = 2.0 * np.einsum("ij,ij->i", d, pq)
            num = np.einsum("ij,ij->i", pq, pq)
            ok = den > 1e-300
            new_r = np.where(ok, num / np.where(ok, den, 1.0), 0.0)
            # a sample strictly inside lies on the ball's side of the tangent plane, so the new ball is smaller;
            # the guard: a partner seen under less than min_angle from the new centre stops the shrinking
            # and the previous ball stays (a ball still at the initial radius is then unbounded: dropped)
            cos_half = np.sqrt(np.maximum(0.0, 1.0 - num / np.maximum(4.0 * new_r * new_r, 1e-300)))
            shrink = ok & (new_r < r[inside]) & (cos_half <= cos_min)
            grow = idx[~shrink & (partner[idx] < 0) & (radius[idx] < r_cap)]  # first shrink refused: grow
            radius[grow] = np.minimum(r_cap, _GROW * radius[grow])
            still.append(grow)
            idx, q, new_r = idx[shrink], q[shrink], new_r[shrink]
            radius[idx] = new_r
            partner[idx] = q
            still.append(idx)
        active = np.concatenate(still) if still else active[:0]
    settled = np.ones(n, bool)
    settled[active] = False
    return partner, settled


def _shrink_levels(p, inward, r0, tol, cos_min, progress, cancel):
    """Shrinking balls from guessed radii: the balls of every ``_LEVEL``-th sample first (recursively), then
    each ball starts at :data:`_GUESS` times the largest radius among the nearest coarse balls."""
    n = len(p)
    radius = np.full(n, r0)
    if n >= 4 * _COARSEST:
        sub = np.random.default_rng(0).permutation(n)[: n // _LEVEL]
        r_sub, part_sub, ok_sub = _shrink_levels(p[sub], inward[sub], r0, tol, cos_min, None, cancel)
        bounded = ok_sub & (part_sub >= 0) & (r_sub < r0)
        if bounded.sum() >= 8:
            good = sub[bounded]
            tree_sub = cKDTree(p[good])
            _, nn = tree_sub.query(p, k=min(4, len(good)), workers=-1)
            radius = np.minimum(r0, _GUESS * r_sub[bounded][nn].max(axis=1))
    def prog(fraction, message):
        report(progress, cancel, fraction, message)

    prog(0.05, "skeleton: KD-tree")
    tree = cKDTree(p)
    partner, settled = _shrink(tree, p, inward, radius, r0, tol, cos_min, prog, 0.1, 0.95)
    return radius, partner, settled


def medial_arrays(points, normals, *, outer: bool = False, min_angle: float = 10.0,
                  progress: ProgressFn | None = None, cancel: CancelToken | None = None) -> MedialResult:
    """Maximal balls tangent at each sample by shrinking balls, kept when stable (module docstring).

    Parameters
    ----------
    points : (N, 3) float array
        The samples, N >= :data:`MIN_POINTS`, finite.
    normals : (N, 3) float array
        Their normals, pointing outward (any non-zero length; normalised here).
    outer : bool
        Balls outside the surface (along ``+n``) instead of inside.
    min_angle : float
        Stability guard: the smallest separation angle in degrees, in [0, 180).
    progress, cancel
        Progress callback and cancel token, reported once per round and query chunk.

    Returns
    -------
    MedialResult
        K <= N balls, ordered by their source sample.
    """
    p = _check_points(points)
    nrm = _unit_normals(normals, len(p))
    min_angle = _min_angle(min_angle)
    inward = nrm if outer else -nrm
    diag = float(np.linalg.norm(p.max(axis=0) - p.min(axis=0)))
    if not diag > 0:
        raise DatasetError("skeleton: all samples coincide")
    r0 = INITIAL_RADIUS * diag
    tol = TOLERANCE * diag
    report(progress, cancel, 0.0, "skeleton: KD-tree")
    cos_min = math.cos(math.radians(min_angle) / 2.0)   # half the separation angle: |p - q| = 2 r sin(a / 2)
    radius, partner, settled = _shrink_levels(p, inward, r0, tol, cos_min, progress, cancel)
    report(progress, cancel, 0.97, "skeleton: stability guard")
    good = settled & (partner >= 0) & (radius > 0) & (radius < r0)
    src = np.flatnonzero(good).astype(np.int64)
    r = radius[src]
    q = partner[src]
    chord = np.linalg.norm(p[q] - p[src], axis=1)
    angle = np.degrees(2.0 * np.arcsin(np.clip(chord / (2.0 * r), 0.0, 1.0)))
    stable = angle >= min_angle
    src, r, q, chord, angle = src[stable], r[stable], q[stable], chord[stable], angle[stable]
    centers = p[src] + r[:, None] * inward[src]
    report(progress, cancel, 1.0, "skeleton: done")
    return MedialResult(centers=centers, radius=r, source=src, partner=q, angle=angle, importance=chord)


def simplify_indices(result: MedialResult, keep: float) -> np.ndarray:
    """The rows of the most important centres.

    Parameters
    ----------
    result : MedialResult
        K centres.
    keep : float
        Fraction in (0, 1] to keep: ``round(keep * K)`` rows, at least one when K > 0.

    Returns
    -------
    (M,) int64
        Ascending row indices into ``result``; ties in importance go to the lower row.
    """
    keep = _keep(keep)
    k = len(result.importance)
    m = min(k, max(1, int(round(keep * k)))) if k else 0
    order = np.argsort(-np.asarray(result.importance, np.float64), kind="stable")
    return np.sort(order[:m]).astype(np.int64)


def skeleton(source, *, outer: bool = False, min_angle: float = 10.0, keep: float | None = None,
             progress: ProgressFn | None = None, cancel: CancelToken | None = None) -> PointCloud:
    """The medial point cloud of an oriented cloud or a mesh, ready to render as a union of spheres.

    Parameters
    ----------
    source : PointCloud with normals or TriangleMesh
        See :func:`oriented_cloud`.
    outer : bool
        The outer skeleton (balls outside the surface).
    min_angle : float
        Stability guard in degrees, in [0, 180).
    keep : float, optional
        Keep only this fraction in (0, 1] of the centres, the most important (:func:`simplify_indices`).
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    PointCloud
        The centres (K points) with ``radii`` = ball radius (written to PLY as the ``radius`` property, so
        the sphere render mode draws the union of spheres); point_data ``"source"`` (int64: the point of
        ``source`` each ball is tangent at), ``"angle"`` (degrees, float32),
        ``"importance"`` (float32); colors of the source samples when ``source`` has colors.
    """
    p, n, index = _oriented(source)
    min_angle = _min_angle(min_angle)
    if keep is not None:
        keep = _keep(keep)
    res = medial_arrays(p, n, outer=outer, min_angle=min_angle, progress=progress, cancel=cancel)
    rows = np.arange(len(res), dtype=np.int64) if keep is None else simplify_indices(res, keep)
    src = index[res.source[rows]]
    colors = None if source.colors is None else np.asarray(source.colors)[src]
    r = res.radius[rows]
    return PointCloud(res.centers[rows], radii=r, colors=colors,
                      point_data={"source": src,
                                  "angle": res.angle[rows].astype(np.float32),
                                  "importance": res.importance[rows].astype(np.float32)})


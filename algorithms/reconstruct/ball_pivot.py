"""Ball pivoting (Bernardini, Mittleman, Rushmeier, Silva and Taubin 1999): a triangle mesh through the
points of a cloud with oriented normals, grown by rolling a ball of radius rho over the samples.

:func:`ball_pivot_arrays` takes (N, 3) points and unit normals and returns faces (F, 3) into the points
(every vertex is an input point); :func:`ball_pivot` wraps it for datasets; :func:`suggest_radii` derives
radii from the sampling spacing.

The algorithm, per radius in increasing order:

* **Neighbours** come from a dense uniform grid of cell 2 rho over the points (coarsened when it would
  have more than ``max(16 N, 2^22)`` cells), the points renumbered in the order of its cells so that
  neighbours are near in memory: the 27 cells around a query hold every point within 2 rho of it.
* **Seed**: an unused point p and pairs of its unused neighbours (the 8 nearest, in order of
  distance) form a triangle whose normal agrees with the three vertex normals (positive dot products),
  whose rho-ball lies on the normals' side and contains no other point.
* **Front**: the seed's three edges, each directed as in its triangle and remembering the triangle's ball,
  processed first in, first out. An edge's ball is pivoted about it, away from the triangle's third
  vertex: its centre runs on the circle of centres equidistant (rho) from the edge's ends, and each point
  within 2 rho of the edge's midpoint is ranked by the angle at which the ball first touches it (in closed
  form, ``cos(t - phi) = (r^2 + |x - m|^2 - rho^2) / (2 r R)``). Points are taken in that order: the first
  whose triangle agrees with the normals, whose ball lies on the triangle's normal side and holds no
  other point (up to a relative slack of 1e-7, so that cospherical points such as a grid's count as on
  the sphere and tie at the same angle) and whose triangle fits the mesh is used:

  - the point is unused: *join* — a triangle and two new front edges;
  - the point is on the front: *glue* — the triangle, and each new edge that coincides with an existing
    front edge of opposite direction closes it instead of being added;
  - no such point: the edge becomes a *boundary* edge. A point that does not fit the mesh (an interior
    point, a used point with no front edge; or a new edge that would be an edge's third triangle or run
    against its neighbour's orientation) is passed over and the ball pivots on (the paper gives up the
    edge there).

  Triangles are oriented (counter-clockwise seen from the side the normals point to) by construction:
  every new triangle runs along its pivot edge in the direction opposite to that edge's triangle.
* When the front is empty the remaining unused points are tried as seeds.
* With the next, larger radius every boundary edge whose triangle has an empty ball of the new radius is
  put back on the front, and unused points may seed again.
* Finally small holes are closed: each simple boundary loop (no pinched vertex) of perimeter at most
  ``hole_size`` (:data:`HOLE_SIZE`) times the largest radius and at most :data:`MAX_HOLE_EDGES` edges
  is triangulated by ear clipping — the ear with the shortest new diagonal among those whose triangle
  agrees with the vertex normals (unit normal dot > :data:`HOLE_MIN_DOT`) and whose diagonal is not an
  edge yet. Holes across sharp creases (where no ear agrees) and the surface's real holes stay open.

Every edge is in at most two triangles and they are consistently oriented; a vertex may still be pinched
(two fans meeting at it) where fronts met and did not zip up.

Input handling: NaN / inf, fewer than 3 points, missing or zero normals, radii that are not positive
finite numbers, more than :data:`MAX_RADII` radii, a radius above the bounding-box diagonal, radii all
below half the median spacing (no ball rests on three points), a radius for which a neighbourhood
query would visit more than :data:`MAX_NEIGHBOURHOOD` points on average (a radius far too large, or one
so small against the cloud's extent that the grid had to be coarsened to fit in memory): a
:class:`DatasetError`. Exact duplicate points take part once (the first occurrence).
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from splatview.algorithms.core.attributes import composed_index, flat_point_data
from splatview.algorithms.core.datasets import Dataset, DatasetError, TriangleMesh
from splatview.algorithms.core.progress import CancelToken, ProgressFn, Stepper, report
from splatview.algorithms.reconstruct import _ball_pivot as _k
from splatview.algorithms.reconstruct.common import cloud_arrays, mesh_from_arrays, spacing
from splatview.algorithms.reconstruct.normals import ensure_normals

__all__ = ["ball_pivot_arrays", "ball_pivot", "suggest_radii", "RADIUS_FACTORS", "MAX_RADII", "MAX_NEIGHBOURHOOD",
           "HOLE_SIZE"]

#: the radii :func:`suggest_radii` proposes, as multiples of the median nearest-neighbour spacing
RADIUS_FACTORS = (2.5, 3.25, 4.0)
#: the further radii of a non-uniform sampling grow by this factor ...
RADIUS_STEP = 1.3
#: ... up to this many radii in all
MAX_SUGGESTED = 8
#: at most this many radii
MAX_RADII = 16
#: a radius whose 27-cell neighbourhood holds more points than this on average is refused
MAX_NEIGHBOURHOOD = 200_000
#: boundary loops with a perimeter of at most this many times the largest radius are closed at the end
HOLE_SIZE = 10.0
#: ... and at most this many edges
MAX_HOLE_EDGES = 64
#: a triangle closing a hole has a unit normal with a dot product above this with its vertex normals
HOLE_MIN_DOT = 0.3
_WORK_PER_CHUNK = 4_000_000     # point visits between two progress reports (about 10-30 ms)


def suggest_radii(points) -> tuple[float, ...]:
    """Ball radii for :func:`ball_pivot_arrays` derived from the sampling: :data:`RADIUS_FACTORS` times the
    median distance ``s`` from a point to its nearest neighbour (:func:`~.common.spacing`), followed, where
    the density varies, by radii growing by :data:`RADIUS_STEP` up to ``4 s q``, ``q`` the 95th percentile
    of the local spacing (mean distance to the 6 nearest neighbours) over its median (at most
    :data:`MAX_SUGGESTED` radii; none above the bounding-box diagonal).

    Why these factors: for a random (Poisson) sampling of density ``l`` the median nearest-neighbour
    distance is ``s = sqrt(ln 2 / (pi l))`` and a Delaunay triangle of the samples has a circumradius
    above ``rho`` with probability ``(1 + pi l rho^2) exp(-pi l rho^2)``: 23 % for ``rho = 2 s``, 7 % for
    ``2.5 s`` and 0.02 % for ``4 s``. The first radius 2.5 s meshes most of the surface cheaply (the work
    grows with ``rho^2``), 3.25 s and 4 s fill the larger gaps from the boundary edges left behind, and
    the larger radii the sparser parts of a non-uniform sampling.

    Parameters
    ----------
    points : (N, 3) array, PointCloud or TriangleMesh
        The samples (N >= 2).

    Returns
    -------
    tuple of float
        Increasing radii.
    """
    p, _ = cloud_arrays(points, min_points=2, who="suggest_radii")
    tree = cKDTree(p)
    s = spacing(p, tree=tree)
    radii = [f * s for f in RADIUS_FACTORS]
    k = min(7, len(p))
    if k >= 3:
        q = p if len(p) <= 20_000 else p[np.random.default_rng(0).choice(len(p), 20_000, replace=False)]
        d, _ = tree.query(q, k=k, workers=-1)
        local = d[:, 1:].mean(axis=1)
        local = local[local > 0]
        if local.size:
            top = 4.0 * s * float(np.percentile(local, 95) / np.median(local))
            while radii[-1] * RADIUS_STEP <= top * 1.05 and len(radii) < MAX_SUGGESTED:
                radii.append(radii[-1] * RADIUS_STEP)
    diag = float(np.linalg.norm(p.max(axis=0) - p.min(axis=0)))
    if diag > 0:                                # a tiny cloud: no ball larger than the cloud itself
        radii = [r for r in radii if r <= diag] or [diag]
    return tuple(float(r) for r in radii)


def _check_radii(radii, p: np.ndarray) -> np.ndarray:
    if radii is None:
        return np.asarray(suggest_radii(p), np.float64)
    try:
        r = np.asarray(radii, np.float64).ravel()
    except (TypeError, ValueError):
        raise DatasetError(f"ball_pivot: radii must be numbers, got {radii!r}") from None
    if r.size == 0:
        raise DatasetError("ball_pivot: need at least one radius")
    if r.size > MAX_RADII:
        raise DatasetError(f"ball_pivot: at most {MAX_RADII} radii, got {r.size}")
    bad = ~(np.isfinite(r) & (r > 0))
    if bad.any():
        raise DatasetError(f"ball_pivot: radii must be positive finite numbers, got {float(r[bad][0])}")
    r = np.unique(r)
    diag = float(np.linalg.norm(p.max(axis=0) - p.min(axis=0)))
    if r[-1] > diag:
        raise DatasetError(f"ball_pivot: radius {float(r[-1]):.6g} is too large: larger than the cloud "
                           f"(bounding-box diagonal {diag:.6g})")
    s = spacing(p)
    if r[-1] < 0.5 * s:
        raise DatasetError(f"ball_pivot: radii up to {float(r[-1]):.6g} are too small for this sampling (median "
                           f"spacing {s:.6g}): no ball would rest on three points; use a few spacings")
    return r


def _check_hole_size(h) -> float:
    try:
        h = float(h)
    except (TypeError, ValueError):
        raise DatasetError(f"ball_pivot: hole_size must be a number, got {h!r}") from None
    if not (np.isfinite(h) and h >= 0):
        raise DatasetError(f"ball_pivot: hole_size must be a finite number >= 0, got {h}")
    return h


def _distinct(p: np.ndarray) -> np.ndarray:
    """Indices of the first occurrence of each distinct point, increasing."""
    order = np.lexsort((p[:, 2], p[:, 1], p[:, 0]))
    s = p[order]
    first = np.ones(len(p), bool)
    first[1:] = (s[1:] != s[:-1]).any(axis=1)
    return np.sort(order[first])


class _Grid:
    """A dense uniform grid of cell 2 rho (coarser when that would exceed ``max_cells``) over the points."""

    def __init__(self, p: np.ndarray, rho: float, max_cells: int):
        lo, hi = p.min(axis=0), p.max(axis=0)
        ext = np.maximum(hi - lo, 0.0)
        cell = 2.0 * rho
        while np.prod(np.floor(ext / cell) + 3.0) > max_cells:
            cell *= 1.25
        self.coarse = cell > 2.0 * rho
        self.origin = lo.astype(np.float64)
        self.inv_cell = 1.0 / cell
        self.dims = (np.floor(ext * self.inv_cell).astype(np.int64) + 3)
        c = (np.floor((p - lo) * self.inv_cell).astype(np.int64) + 1)
        np.minimum(c, self.dims - 2, out=c)
        self.keys = c[:, 0] + self.dims[0] * (c[:, 1] + self.dims[1] * c[:, 2])
        counts = np.bincount(self.keys, minlength=int(np.prod(self.dims)))
        self.neighbourhood = 27.0 * float((counts.astype(np.float64) ** 2).sum()) / len(p)
        if self.neighbourhood > MAX_NEIGHBOURHOOD:
            why = ("too small for the cloud's extent" if self.coarse else "too large for this cloud")
            raise DatasetError(f"ball_pivot: radius {rho:.6g} is {why} (a neighbourhood would hold about "
                               f"{self.neighbourhood:.3g} points; at most {MAX_NEIGHBOURHOOD})")
        self.start = np.zeros(len(counts) + 1, np.int32 if len(p) < 2**31 else np.int64)
        np.cumsum(counts, out=self.start[1:])
        self.pts = np.argsort(self.keys, kind="stable").astype(np.int32)

    def args(self) -> tuple:
        return self.origin, self.inv_cell, self.dims, self.start, self.pts


class _Front:
    """Growable arrays of the mesh, its edges, their hash table and the queue of front edges."""

    def __init__(self, n: int):
        self.n = n
        self.F = np.empty((2 * n + 64, 3), np.int32)
        ecap = 3 * n + 64
        self.EA = np.empty(ecap, np.int32)
        self.EB = np.empty(ecap, np.int32)
        self.EO = np.empty(ecap, np.int32)
        self.EC = np.empty((ecap, 3), np.float64)
        self.ES = np.empty(ecap, np.int8)
        self.Q = np.empty(ecap, np.int32)
        self.ebits = int(np.ceil(np.log2(2 * ecap)))
        self.ekeys = np.full(1 << self.ebits, -1, np.int64)
        self.evals = np.full(1 << self.ebits, -1, np.int32)
        self.cnt = np.zeros(5, np.int64)        # faces, edges, queue head, queue tail, seed position
        self.used = np.zeros(n, np.uint8)
        self.vfront = np.zeros(n, np.int32)

    @staticmethod
    def _grow(a: np.ndarray, size: int) -> np.ndarray:
        out = np.empty((size,) + a.shape[1:], a.dtype)
        out[:len(a)] = a
        return out

    def reserve(self, steps: int, queue: int = 0) -> None:
        """Room for ``steps`` more steps (one face, three edges, three queue entries each) and ``queue``
        more queue entries."""
        nf, ne, qh, qt = (int(v) for v in self.cnt[:4])
        if nf + steps > len(self.F):
            self.F = self._grow(self.F, max(2 * len(self.F), nf + steps))
        if ne + 3 * steps > len(self.EA):
            size = max(2 * len(self.EA), ne + 3 * steps)
            for name in ("EA", "EB", "EO", "EC", "ES"):
                setattr(self, name, self._grow(getattr(self, name), size))
        if 2 * (ne + 3 * steps) > (1 << self.ebits):
            self.ebits = int(np.ceil(np.log2(4 * (ne + 3 * steps))))
            self.ekeys, self.evals = _k.rehash_edges(self.EA, self.EB, ne, self.n, self.ebits)
        need = 3 * steps + queue
        if qt + need > len(self.Q):
            live = self.Q[qh:qt].copy()
            self.Q = np.empty(max(len(self.Q), 2 * (len(live) + need)), np.int32)
            self.Q[:len(live)] = live
            self.cnt[2], self.cnt[3] = 0, len(live)

    def edge_args(self) -> tuple:
        return (self.used, self.vfront, self.F, self.EA, self.EB, self.EO, self.EC, self.ES, self.ekeys, self.evals,
                self.ebits, self.Q, self.cnt)


def ball_pivot_arrays(points: np.ndarray, normals: np.ndarray, radii=None, *, hole_size: float = HOLE_SIZE,
                      progress: ProgressFn | None = None,
                      cancel: CancelToken | None = None) -> np.ndarray:
    """Ball-pivoting triangulation of oriented points.

    Parameters
    ----------
    points : (N, 3) float array
        The samples (N >= 3, finite).
    normals : (N, 3) float array
        Their normals, consistently oriented (outwards for a closed surface); normalized here.
    radii : float or sequence of float, optional
        Ball radii (> 0), used in increasing order; default :func:`suggest_radii`.
    hole_size : float
        Boundary loops left by the front whose perimeter is at most ``hole_size`` times the largest radius
        (and that have at most :data:`MAX_HOLE_EDGES` edges and no pinched vertex) are closed by ear
        clipping; 0 keeps every hole.
    progress : callable (fraction, message) -> None, optional
        Progress callback.
    cancel : CancelToken, optional
        Cancellation token (checked between chunks of a few thousand pivots).

    Returns
    -------
    faces : (F, 3) int32
        Triangles into ``points``, counter-clockwise seen from the side the normals point to.

    Raises
    ------
    DatasetError
        For bad input (see the module docstring).
    Cancelled
        When ``cancel`` was set.
    """
    p, nrm = cloud_arrays(points, normals, need_normals=True, min_points=3, who="ball_pivot")
    idx = _distinct(p)
    if len(idx) < 3:
        raise DatasetError(f"ball_pivot: need at least 3 distinct points, got {len(idx)}")
    r = _check_radii(radii, p[idx])
    hole_size = _check_hole_size(hole_size)
    # the distinct points, in the order of the first grid's cells (neighbours are near in memory)
    max_cells = max(16 * len(idx), 1 << 22)
    first = _Grid(p[idx], float(r[0]), max_cells)
    order = idx[first.pts]
    first.pts = np.arange(len(idx), dtype=np.int32)        # the same grid over the renumbered points
    p = np.ascontiguousarray(p[order])
    nrm = np.ascontiguousarray(nrm[order])
    n = len(p)
    seeds = np.arange(n, dtype=np.int32)
    front = _Front(n)
    near = np.empty(n, np.int32)
    cand = np.empty(n, np.int32)
    theta = np.empty(n, np.float64)
    cbuf = np.empty(3, np.float64)
    for ri, rho in enumerate(r):
        rho = float(rho)
        grid = first if ri == 0 else _Grid(p, rho, max_cells)
        report(progress, cancel, ri / len(r), f"ball pivoting: radius {rho:.4g}")
        if ri > 0:
            front.reserve(0, queue=int(front.cnt[1]))
            _k.reactivate(p, rho, *grid.args(), front.EA, front.EB, front.EO, front.EC, front.ES, front.Q,
                          front.cnt, near, cbuf)
        front.cnt[4] = 0
        budget = int(np.clip(_WORK_PER_CHUNK / max(grid.neighbourhood, 1.0), 64, 50_000))
        while True:
            front.reserve(budget)
            done = _k.advance(p, nrm, rho, *grid.args(), *front.edge_args(), seeds, budget, near, cand, theta, cbuf)
            frac = min(float(front.cnt[0]) / max(2.0 * n, 1.0), 1.0)
            report(progress, cancel, (ri + (1.0 if done else 0.95 * frac)) / len(r),
                   f"ball pivoting: radius {rho:.4g}, {int(front.cnt[0])} triangles")
            if done:
                break
    if hole_size > 0:
        nb = int((front.ES[:int(front.cnt[1])] == _k.BOUNDARY).sum())
        front.reserve(nb)
        _k.close_holes(p, nrm, front.F, front.EA, front.EB, front.EO, front.ES, front.ekeys, front.evals, front.ebits,
                       front.cnt, MAX_HOLE_EDGES, hole_size * float(r[-1]), HOLE_MIN_DOT)
    report(progress, cancel, 1.0, "ball pivoting")
    return order[front.F[:int(front.cnt[0])]].astype(np.int32)


def ball_pivot(ds: Dataset, radii=None, *, hole_size: float = HOLE_SIZE, k: int = 10,
               progress: ProgressFn | None = None, cancel: CancelToken | None = None) -> TriangleMesh:
    """Ball-pivoting mesh of a cloud.

    Parameters
    ----------
    ds : PointCloud or TriangleMesh
        The samples; their normals (consistently oriented) when they have any, else normals estimated and
        oriented by :func:`~splatview.algorithms.reconstruct.normals.ensure_normals`.
    radii : float or sequence of float, optional
        Ball radii, as :func:`ball_pivot_arrays` (default :func:`suggest_radii`).
    hole_size : float
        As :func:`ball_pivot_arrays`.
    k : int
        Neighbours of the normal estimate when the cloud has no normals.
    progress : callable (fraction, message) -> None, optional
        Progress callback.
    cancel : CancelToken, optional
        Cancellation token.

    Returns
    -------
    TriangleMesh
        The input points used by some triangle (float32), their normals and point attributes, plus
        point attribute ``source_index`` (K,) int64: each vertex's index in ``ds``.

    Raises
    ------
    DatasetError
        As :func:`ball_pivot_arrays`.
    """
    if not isinstance(ds, Dataset):
        raise DatasetError(f"ball_pivot: expected a PointCloud or TriangleMesh, got {type(ds).__name__}")
    p, _ = cloud_arrays(ds, min_points=3, who="ball_pivot")
    split = 0.3 if getattr(ds, "normals", None) is None else 0.0     # estimating normals takes the first 30 %
    p, nrm = ensure_normals(ds, k=k, progress=Stepper(progress, cancel, 0.0, split), cancel=cancel)
    faces = ball_pivot_arrays(p, nrm, radii, hole_size=hole_size, progress=Stepper(progress, cancel, split, 1.0),
                              cancel=cancel)
    used = np.zeros(len(p), bool)
    used[faces.ravel()] = True
    keep = np.flatnonzero(used)
    remap = np.full(len(p), -1, np.int64)
    remap[keep] = np.arange(len(keep))
    src = flat_point_data(ds)
    pd = {key: np.asarray(v)[keep] for key, v in src.items() if len(v) == len(p)}
    pd["source_index"] = composed_index(src, "source_index", keep)
    return mesh_from_arrays(p[keep], remap[faces], point_data=pd, normals=nrm[keep].astype(np.float32))

"""Quality triangulation: constrained Delaunay triangulation of a planar straight-line graph and Delaunay
refinement with Steiner points (Ruppert / Chew / Shewchuk), our own engine.

Pipeline of :func:`quality_triangulate_arrays`:

1. the vertices are checked (finite; exact duplicates merged) and the segments too (in range, no zero
   length, no two crossing or overlapping, no vertex inside a segment: each a :class:`DatasetError`
   naming what is wrong);
2. Delaunay triangulation of the vertices; every segment missing from it is split at its midpoint (at a
   power-of-two distance from an input vertex where segments meet: Ruppert's concentric shells) until its
   pieces are edges — a missing segment has a vertex in its diametral circle, so Ruppert's original algorithm
   would split it anyway;
3. the triangles outside the outline (reached from the convex hull without crossing a segment) and in the
   holes (reached from a hole point) are removed; regions are flood-filled with their attribute and area
   bound. A point set without segments is meshed inside its convex hull, whose edges act as segments;
4. refinement: an encroached subsegment (a vertex in its diametral lens — apex angle at least
   180° - 2 ``min_angle``, Triangle's default test; the diametral circle when ``min_angle`` is 0) is split at its
   midpoint, or at a concentric shell when exactly one end meets another segment; a bad triangle (smallest
   angle below ``min_angle``, or area above its bound) gets its circumcentre, or Üngör's off-centre when
   that lies nearer its shortest edge (the same off-centre constant as Triangle); a point that would
   encroach a subsegment, or that lies beyond one, is not inserted: the subsegment is split instead.
   Encroached subsegments go first; bad triangles are taken in Triangle's order (shortest shortest edge
   first, in buckets a factor sqrt(2) apart, first in first out within a bucket), which matters for the
   Steiner count. Skinny triangles at a small input angle whose shortest edge joins points on two
   segments (or convex hull edges) at equal distances from the apex are left as they are (Miller, Pav and
   Walkington's rule), which lets refinement terminate for any input; those angles are reported
   (``n_unimproved`` and a warning), not improved. ``max_steiner`` is the last safety net;
5. a per-point ``size`` function (maximum area at a point) is enforced in rounds: after each refinement
   the triangles whose area exceeds ``size`` at their centroid are split and refinement runs again.

Predicates are the adaptive exact ``orient2d`` / ``incircle`` of ``_predicates``; the mutable triangulation
and the insertion kernels are in ``_refine`` (numba).
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from splatview.algorithms.core.datasets import Dataset, DatasetError, TriangleMesh
from splatview.algorithms.core.progress import report
from splatview.algorithms.triangulate import _refine as K
from splatview.algorithms.triangulate.delaunay2d import delaunay_2d_arrays
from splatview.algorithms.triangulate.pslg import PSLG, pslg_from_dataset
from splatview.algorithms.triangulate.sites import merge_duplicates, prepare_sites

__all__ = ["QualityResult", "quality_triangulate_arrays", "quality_triangulate"]

MAX_MIN_ANGLE = 34.0
DEFAULT_MAX_STEINER = 5_000_000


@dataclass(frozen=True)
class QualityResult:
    """The refined constrained Delaunay triangulation and its measures.

    Attributes
    ----------
    points : ndarray, shape (P, 2) float64
        The kept input vertices (duplicates merged) followed by the Steiner points. Input vertices that
        end up in a hole or outside the outline are kept here but belong to no triangle.
    triangles : ndarray, shape (M, 3) int32
        Counter-clockwise triangles of the domain.
    segments : ndarray, shape (E, 2) int32
        The constraint edges of the output (input segments split into pieces; for a point set without
        segments, the convex hull's edges).
    segment_origin : ndarray, shape (E,) int64
        Input segment of each constraint edge; -1 for a convex hull edge that was no input segment.
    region : ndarray, shape (M,) float64
        Regional attribute of each triangle (0 outside every region).
    point_index : ndarray, shape (P,) int64
        Input index of each point; -1 for a Steiner point.
    n_steiner : int
        Steiner points added (``P`` minus the kept input vertices).
    min_angle, max_angle : float
        Smallest and largest angle of the triangles, degrees.
    max_area : float
        Largest triangle area.
    n_duplicates : int
        Input vertices merged into an identical earlier one.
    n_unimproved : int
        Triangles left with an angle below the bound because they sit in a small angle between input
        segments (those cannot be improved).
    n_left_bad : int
        Triangles still failing the angle or area bound otherwise (0 unless ``max_steiner`` stopped the
        refinement or a Steiner point could not be placed).
    complete : bool
        False when ``max_steiner`` stopped the refinement before every bound was met.
    """

    points: np.ndarray
    triangles: np.ndarray
    segments: np.ndarray
    segment_origin: np.ndarray
    region: np.ndarray
    point_index: np.ndarray
    n_steiner: int
    min_angle: float
    max_angle: float
    max_area: float
    n_duplicates: int = 0
    n_unimproved: int = 0
    n_left_bad: int = 0
    complete: bool = True


# ----------------------------------------------------------------------------- helpers


def _delaunay_initial(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Delaunay triangles (counter-clockwise) and neighbours of distinct points."""
    try:
        tri = delaunay_2d_arrays(points)
    except DatasetError as exc:
        raise DatasetError(f"vertices: {str(exc).removeprefix('delaunay_2d: ')}") from None
    if tri.n_duplicates or len(tri.points) != len(points):
        raise DatasetError("vertices: the Delaunay engine merged vertices that were distinct")
    return tri.simplices.astype(np.int32), tri.neighbors.astype(np.int32)


def _int_pairs(name: str, a, n: int) -> np.ndarray:
    if a is None:
        return np.zeros((0, 2), np.int32)
    try:
        s = np.asarray(a)
    except (TypeError, ValueError) as exc:
        raise DatasetError(f"{name}: cannot convert to an array ({exc})") from None
    if s.size == 0:
        return np.zeros((0, 2), np.int32)
    if s.ndim != 2 or s.shape[1] != 2:
        raise DatasetError(f"{name}: expected shape (S, 2) vertex index pairs, got {s.shape}")
    if s.dtype.kind == "f":
        if not np.isfinite(s).all() or (s != np.round(s)).any():
            raise DatasetError(f"{name}: vertex indices must be integers")
    elif s.dtype.kind not in "iu":
        raise DatasetError(f"{name}: vertex indices must be integers, got dtype {s.dtype}")
    s = s.astype(np.int64)
    bad = np.flatnonzero(((s < 0) | (s >= n)).any(axis=1))
    if len(bad):
        raise DatasetError(f"{name}: segment {bad[0]} = {s[bad[0]].tolist()} refers to a vertex outside [0, {n})")
    return s


def _xy_rows(name: str, a, cols: tuple[int, ...]) -> np.ndarray:
    if a is None:
        return np.zeros((0, cols[0]))
    try:
        v = np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise DatasetError(f"{name}: cannot convert to a float64 array ({exc})") from None
    if v.size == 0:
        return np.zeros((0, cols[-1]))
    if v.ndim != 2 or v.shape[1] not in cols:
        raise DatasetError(f"{name}: expected shape (K, {' or '.join(map(str, cols))}), got {v.shape}")
    bad = np.flatnonzero(~np.isfinite(v).all(axis=1))
    if len(bad):
        raise DatasetError(f"{name}: non-finite value (NaN or inf) in row {bad[0]}")
    return v


class _Mesh:
    """The kernels' state arrays, grown on demand."""

    def __init__(self, P0: np.ndarray, capP: int, capS: int):
        n = len(P0)
        capP = max(capP, n + 16)
        capT = 2 * capP + 16
        self.P = np.zeros((capP, 2))
        self.P[:n] = P0
        self.T = np.full((capT, 3), -1, np.int32)
        self.N = np.full((capT, 3), -1, np.int32)
        self.C = np.zeros((capT, 3), np.int32)
        self.TA = np.full(capT, np.inf)
        self.TR = np.zeros(capT)
        self.SA = np.zeros((capS, 2), np.int32)
        self.SO = np.full(capS, -1, np.int32)
        self.ST = np.full(capS, -1, np.int32)
        self.VT = np.full(capP, -1, np.int32)
        self.PT = np.zeros(capP, np.int8)
        self.PS = np.full(capP, -1, np.int32)
        self.cnt = np.array([n, 0, 0, 0, 0, 0, 0, 0], np.int64)

    @staticmethod
    def _grow(a: np.ndarray, n: int, fill) -> np.ndarray:
        out = np.full((n,) + a.shape[1:], fill, a.dtype)
        out[:len(a)] = a
        return out

    def grow(self, points: bool = True, segments: bool = True) -> None:
        if points:
            capP = 2 * len(self.P)
            capT = 2 * capP + 16
            self.P = self._grow(self.P, capP, 0.0)
            self.VT = self._grow(self.VT, capP, -1)
            self.PT = self._grow(self.PT, capP, 0)
            self.PS = self._grow(self.PS, capP, -1)
            self.T = self._grow(self.T, capT, -1)
            self.N = self._grow(self.N, capT, -1)
            self.C = self._grow(self.C, capT, 0)
            self.TA = self._grow(self.TA, capT, np.inf)
            self.TR = self._grow(self.TR, capT, 0.0)
        if segments:
            capS = 2 * len(self.SA)
            self.SA = self._grow(self.SA, capS, 0)
            self.SO = self._grow(self.SO, capS, -1)
            self.ST = self._grow(self.ST, capS, -1)

    def state(self) -> tuple:
        return (self.P, self.T, self.N, self.C, self.TA, self.TR, self.SA, self.SO, self.ST, self.VT)

    def compact(self, keep: np.ndarray) -> None:
        """Keep the triangles ``keep`` (mask over the first cnt[1]); subsegments lose their dead sides."""
        nt = int(self.cnt[1])
        new = np.full(nt, -1, np.int32)
        new[keep] = np.arange(int(keep.sum()), dtype=np.int32)
        m = int(keep.sum())
        T, N, C = self.T[:nt][keep], self.N[:nt][keep], self.C[:nt][keep]
        N = np.where(N >= 0, new[np.maximum(N, 0)], -1)
        self.T[:m], self.N[:m], self.C[:m] = T, N, C
        self.TA[:m], self.TR[:m] = self.TA[:nt][keep], self.TR[:nt][keep]
        self.T[m:nt], self.N[m:nt], self.C[m:nt] = -1, -1, 0
        self.cnt[1] = m
        self.reindex()

    def reindex(self) -> None:
        nt = int(self.cnt[1])
        self.ST[:] = -1
        t, j = np.nonzero(self.C[:nt] > 0)
        self.ST[self.C[t, j] - 1] = t
        self.VT[:] = -1
        for k in range(3):
            self.VT[self.T[:nt, k]] = np.arange(nt, dtype=np.int32)


def _segment_name(i: int, seg_index: np.ndarray, segs: np.ndarray) -> str:
    return f"segment {int(seg_index[i])} ({int(segs[i, 0])}-{int(segs[i, 1])})"


# ----------------------------------------------------------------------------- array level


def quality_triangulate_arrays(vertices, segments=None, holes=None, regions=None, *, min_angle: float = 20.0,
                               max_area: float | None = None, size=None, max_steiner: int | None = None,
                               convex_hull: bool = False, progress=None, cancel=None) -> QualityResult:
    """Constrained Delaunay triangulation of a planar straight-line graph refined to a quality bound.

    Parameters
    ----------
    vertices : array_like, shape (N, 2)
        Input vertices (finite). Exact duplicates are merged into the first of them.
    segments : array_like, shape (S, 2) int, optional
        Constraint segments as vertex index pairs: the outline, hole boundaries and interior constraints.
        Without segments the convex hull of the vertices is meshed.
    holes : array_like, shape (H, 2), optional
        A point inside each hole: the triangles reachable from it without crossing a segment are removed.
        A hole point outside the domain is ignored with a warning.
    regions : array_like, shape (R, 3) or (R, 4), optional
        ``x, y, attribute[, max_area]``: the triangles reachable from (x, y) without crossing a segment get
        the attribute and (when ``max_area > 0``) that area bound.
    min_angle : float
        Minimum angle in degrees, 0 to 34 (up to about 33 refinement is known to terminate; 0 turns the
        angle bound off).
    max_area : float, optional
        Maximum triangle area everywhere.
    size : callable, optional
        ``size(xy) -> max_area``: ``xy`` (K, 2) float64 points, returns (K,) positive areas; a triangle
        whose area exceeds ``size`` at its centroid is split.
    max_steiner : int, optional
        Safety net on the Steiner points (default 5,000,000); reaching it warns and returns the mesh with
        ``complete=False``.
    convex_hull : bool
        Mesh the convex hull (its edges become constraints) even when segments are given (Triangle's -c).
    progress, cancel : optional
        Progress callback and cancel token (:func:`splatview.algorithms.core.progress.report`).

    Returns
    -------
    QualityResult
        Points, triangles, constraint edges, their input segments, regions, the input index of every
        point and the measures (Steiner points, angle range, largest area).

    Raises
    ------
    DatasetError
        On bad input: non-finite or too few vertices, all vertices collinear, segment indices out of range,
        a zero-length segment, crossing or overlapping segments, a vertex inside a segment, bad bounds, or
        segments that enclose no region.
    """
    v0, _ = prepare_sites(vertices, None, name="vertices")
    if v0.shape[1] != 2:
        raise DatasetError(f"vertices: expected shape (N, 2), got {v0.shape}")
    if len(v0) < 3:
        raise DatasetError(f"vertices: need at least 3, got {len(v0)}")
    try:
        min_angle = float(min_angle)
    except (TypeError, ValueError):
        raise DatasetError(f"min_angle: expected a number of degrees, got {min_angle!r}") from None
    if not (0.0 <= min_angle <= MAX_MIN_ANGLE):
        raise DatasetError(f"min_angle: expected 0 to {MAX_MIN_ANGLE:g} degrees, got {min_angle!r}")
    if max_area is not None:
        try:
            max_area = float(max_area)
        except (TypeError, ValueError):
            raise DatasetError(f"max_area: expected a positive number, got {max_area!r}") from None
        if not (max_area > 0 and math.isfinite(max_area)):
            raise DatasetError(f"max_area: expected a positive finite number, got {max_area!r}")
    if size is not None and not callable(size):
        raise DatasetError(f"size: expected a callable size(xy) -> max area, got {type(size).__name__}")
    if max_steiner is None:
        max_steiner = DEFAULT_MAX_STEINER
    if not isinstance(max_steiner, (int, np.integer)) or max_steiner < 0:
        raise DatasetError(f"max_steiner: expected a non-negative integer, got {max_steiner!r}")
    segs_in = _int_pairs("segments", segments, len(v0))
    holes = _xy_rows("holes", holes, (2,))
    regions = _xy_rows("regions", regions, (3, 4))
    if len(regions) and regions.shape[1] == 3:
        regions = np.c_[regions, np.zeros(len(regions))]

    # 1. duplicates, segment checks
    pts, point_index, inverse = merge_duplicates(v0)
    n_in = len(pts)
    if n_in < 3:
        raise DatasetError(f"vertices: need at least 3 distinct, got {n_in}")
    segs = inverse[segs_in] if len(segs_in) else np.zeros((0, 2), np.int64)
    seg_index = np.arange(len(segs), dtype=np.int64)
    zero = np.flatnonzero(segs[:, 0] == segs[:, 1]) if len(segs) else np.zeros(0, np.int64)
    if len(zero):
        i = int(zero[0])
        raise DatasetError(f"segments: segment {i} ({segs_in[i, 0]}-{segs_in[i, 1]}) has zero length "
                           f"(its end points coincide)")
    if len(segs):
        key = np.sort(segs, axis=1)
        _, first = np.unique(key, axis=0, return_index=True)
        first = np.sort(first)
        segs, seg_index = segs[first], seg_index[first]
        kind, i, j = K.check_segments(pts, segs.astype(np.int32))
        if kind == 1:
            raise DatasetError(f"segments: {_segment_name(i, seg_index, segs_in[seg_index])} and "
                               f"{_segment_name(j, seg_index, segs_in[seg_index])} intersect")
        if kind == 2:
            raise DatasetError(f"segments: vertex {int(point_index[j])} lies inside "
                               f"{_segment_name(i, seg_index, segs_in[seg_index])}")
    report(progress, cancel, 0.02, "Delaunay triangulation")

    # 2. Delaunay triangulation and segment recovery
    tris, nbrs = _delaunay_initial(pts)
    mesh = _Mesh(pts, 4 * n_in + 8 * len(segs) + 256, 8 * len(segs) + n_in // 8 + 1024)
    m0 = len(tris)
    if 2 * m0 + 16 > len(mesh.T):
        mesh.grow(True, False)
    mesh.T[:m0], mesh.N[:m0] = tris, nbrs
    mesh.cnt[1] = m0
    mesh.reindex()
    missing = np.flatnonzero(mesh.VT[:n_in] < 0).astype(np.int32)
    if len(missing):
        K.insert_points(*mesh.state(), mesh.cnt, missing)
        mesh.reindex()
    if len(segs):
        deg = np.bincount(segs.ravel(), minlength=n_in).astype(np.int32)
        deg = np.r_[deg, np.zeros(len(mesh.P) - n_in, np.int32)]
        ns = len(segs)
        pa = np.zeros(2 * ns + 64, np.int32)
        pb, po = pa.copy(), pa.copy()
        pa[:ns], pb[:ns], po[:ns] = segs[::-1, 0], segs[::-1, 1], np.arange(ns)[::-1]
        npend = ns
        while True:
            status, npend = K.recover(*mesh.state(), mesh.PT, mesh.PS, mesh.cnt, pa, pb, po, npend,
                                      np.r_[deg, np.zeros(max(0, len(mesh.P) - len(deg)), np.int32)])
            if status == K.DONE:
                break
            if status == K.FAILED:
                raise DatasetError("segments: could not be recovered (nearly touching segments?)")
            if mesh.cnt[0] + 1 >= len(mesh.P):
                mesh.grow(True, False)
            if mesh.cnt[2] + 1 >= len(mesh.SA):
                mesh.grow(False, True)
            if npend + 2 > len(pa):
                pa, pb, po = (np.r_[x, np.zeros(len(x), np.int32)] for x in (pa, pb, po))
            report(progress, cancel, 0.05, "recovering segments")
    nt = int(mesh.cnt[1])

    # 3. hull, exterior, holes, regions
    if len(segs) == 0 or convex_hull:
        t, j = np.nonzero((mesh.N[:nt] < 0) & (mesh.C[:nt] == 0))
        need = int(mesh.cnt[2]) + len(t)
        while need > len(mesh.SA):
            mesh.grow(False, True)
        s0 = int(mesh.cnt[2])
        ids = np.arange(s0, s0 + len(t), dtype=np.int32)
        mesh.SA[ids, 0] = mesh.T[t, (j + 1) % 3]
        mesh.SA[ids, 1] = mesh.T[t, (j + 2) % 3]
        mesh.SO[ids] = len(segs) + np.arange(len(t))       # hull edges get ids after the input segments
        mesh.C[t, j] = ids + 1
        mesh.cnt[2] = s0 + len(t)
        hull = np.c_[mesh.T[t, (j + 1) % 3], mesh.T[t, (j + 2) % 3]]
    else:
        hull = np.zeros((0, 2), np.int64)
    label = np.zeros(nt, np.int32)
    ext = np.flatnonzero(((mesh.N[:nt] < 0) & (mesh.C[:nt] == 0)).any(axis=1)).astype(np.int32)
    K.flood(mesh.T, mesh.N, mesh.C, nt, ext, label, 1)
    if len(holes):
        where = K.locate_many(mesh.P[:int(mesh.cnt[0])], mesh.T, mesh.N, mesh.C, nt, holes)
        for h, t in enumerate(where):
            if t < 0 or label[t] == 1:
                warnings.warn(f"hole {h} at ({holes[h, 0]:g}, {holes[h, 1]:g}) lies outside the domain; ignored",
                              stacklevel=2)
                continue
            K.flood(mesh.T, mesh.N, mesh.C, nt, np.array([t], np.int32), label, 1)
    keep = label == 0
    if not keep.any():
        raise DatasetError("segments: they enclose no region (every triangle lies outside the outline or in a "
                           "hole)")
    mesh.TA[:nt] = np.inf if max_area is None else max_area
    mesh.TR[:nt] = 0.0
    if len(regions):
        where = K.locate_many(mesh.P[:int(mesh.cnt[0])], mesh.T, mesh.N, mesh.C, nt, regions[:, :2])
        for r, t in enumerate(where):
            if t < 0 or not keep[t]:
                warnings.warn(f"region {r} at ({regions[r, 0]:g}, {regions[r, 1]:g}) lies outside the domain; "
                              "ignored", stacklevel=2)
                continue
            rl = np.zeros(nt, np.int32)
            K.flood(mesh.T, mesh.N, mesh.C, nt, np.array([t], np.int32), rl, 1)
            sel = rl == 1
            mesh.TR[:nt][sel] = regions[r, 2]
            if regions[r, 3] > 0:
                mesh.TA[:nt][sel] = np.minimum(mesh.TA[:nt][sel], regions[r, 3])
    mesh.compact(keep)
    report(progress, cancel, 0.1, "refining")

    # 4. refinement
    cos_b = math.cos(math.radians(min_angle))
    cos2 = cos_b * cos_b if min_angle > 0 else 1.0
    offc = 0.475 * math.sqrt((1.0 + cos_b) / (1.0 - cos_b)) if min_angle > 0 else 0.0
    lens2 = (2.0 * cos2 - 1.0) ** 2 if min_angle > 0 else 0.0
    isa = np.r_[segs.reshape(-1, 2), hull].astype(np.int32)     # the segments of the small-angle rule
    if not len(isa):
        isa = np.zeros((1, 2), np.int32)
    max_points = n_in + int(max_steiner)
    complete = True
    forced = np.zeros(0, np.int32)
    hcap = len(mesh.T) // 2 + 1024
    for _round in range(64):
        hq, he = np.full((K.QUEUE_BUCKETS, 2), -1, np.int32), np.zeros((hcap, 6), np.int32)
        hcnt, ecnt = np.array([0, -1], np.int64), np.zeros(1, np.int64)
        es, ein = np.zeros(len(mesh.SA), np.int32), np.zeros(len(mesh.SA), np.int8)
        rebuild = True
        while True:
            status, done = K.refine(*mesh.state(), mesh.PT, mesh.PS, mesh.cnt, isa, hq, he, hcnt, es, ein,
                                    ecnt, cos2, offc, lens2, max_points, 50_000, rebuild, forced)
            if not (status == K.NEED_HEAP and done == 0 and rebuild):
                forced = np.zeros(0, np.int32)      # queued (an interrupted rebuild queues them again)
            rebuild = False
            if status == K.DONE:
                break
            if status == K.CAP_REACHED:
                complete = False
                warnings.warn(f"quality triangulation stopped at max_steiner={max_steiner} Steiner points before "
                              "every bound was met", stacklevel=2)
                break
            if status == K.NEED_SPACE:
                if mesh.cnt[0] + 2 >= len(mesh.P) or mesh.cnt[1] + 4 >= len(mesh.T):
                    mesh.grow(True, False)
                if mesh.cnt[2] + 2 >= len(mesh.SA):
                    mesh.grow(False, True)
                    es, ein = _Mesh._grow(es, len(mesh.SA), 0), _Mesh._grow(ein, len(mesh.SA), 0)
            elif status == K.NEED_HEAP:
                hcap = max(2 * hcap, len(mesh.T) // 2 + 1024)
                he = np.zeros((hcap, 6), np.int32)
                rebuild = True
            elif status == K.FAILED:
                raise DatasetError("quality triangulation: internal failure of the refinement kernel")
            n_now = int(mesh.cnt[0])
            report(progress, cancel, 0.1 + 0.85 * (1 - 1 / (1 + (n_now - n_in) / (10 * n_in + 1000))),
                   f"refining: {n_now - n_in} Steiner points")
        forced = np.zeros(0, np.int32)
        if size is None or not complete:
            break
        nt = int(mesh.cnt[1])
        T = mesh.T[:nt]
        P = mesh.P
        cen = (P[T[:, 0]] + P[T[:, 1]] + P[T[:, 2]]) / 3.0
        try:
            bound = np.asarray(size(cen.copy()), dtype=np.float64).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise DatasetError(f"size: the size function failed on (K, 2) centroids ({exc})") from None
        if bound.shape != (nt,):
            raise DatasetError(f"size: expected {nt} areas for {nt} centroids, got shape {bound.shape}")
        if not (np.isfinite(bound) & (bound > 0)).all():
            raise DatasetError("size: returned a non-positive or non-finite area")
        area = 0.5 * ((P[T[:, 1], 0] - P[T[:, 0], 0]) * (P[T[:, 2], 1] - P[T[:, 0], 1])
                      - (P[T[:, 1], 1] - P[T[:, 0], 1]) * (P[T[:, 2], 0] - P[T[:, 0], 0]))
        forced = np.flatnonzero(area > bound).astype(np.int32)
        if not len(forced):
            break
    report(progress, cancel, 0.97, "measuring")

    # 5. output
    npts, nt = int(mesh.cnt[0]), int(mesh.cnt[1])
    P = mesh.P[:npts].copy()
    T = mesh.T[:nt].copy()
    alive = np.flatnonzero(mesh.ST[:int(mesh.cnt[2])] >= 0)
    E = mesh.SA[alive].copy()
    so = mesh.SO[alive].astype(np.int64)
    inner = (so >= 0) & (so < len(segs))
    origin = np.full(len(so), -1, np.int64)
    origin[inner] = seg_index[so[inner]]
    pidx = np.full(npts, -1, np.int64)
    pidx[:n_in] = point_index
    amin, amax, area_max, below = K.measures(P, T, nt, min_angle - 1e-7)
    n_left = int(K.left_bad(mesh.P, mesh.T, mesh.C, mesh.PT, mesh.PS, isa, mesh.TA, nt, cos2 * (1 + 1e-9)))
    n_unimproved = max(int(below) - n_left, 0)
    if n_unimproved:
        warnings.warn(f"{n_unimproved} triangles keep an angle below {min_angle:g}° next to small angles between "
                      f"input segments (these cannot be improved)", stacklevel=2)
    if n_left and complete:
        warnings.warn(f"{n_left} triangles still miss the angle or area bound: their Steiner points could not be "
                      "placed", stacklevel=2)
    return QualityResult(points=P, triangles=T, segments=E, segment_origin=origin, region=mesh.TR[:nt].copy(),
                         point_index=pidx, n_steiner=npts - n_in, min_angle=float(amin),
                         max_angle=float(amax), max_area=float(area_max), n_duplicates=len(v0) - n_in,
                         n_unimproved=n_unimproved, n_left_bad=n_left, complete=complete)


# ----------------------------------------------------------------------------- dataset level


def quality_triangulate(source: Dataset | PSLG, *, min_angle: float = 20.0, max_area: float | None = None,
                        size=None, boundary: PSLG | None = None, dims: int | None = None, max_steiner=None,
                        progress=None, cancel=None) -> tuple[TriangleMesh, QualityResult]:
    """Quality triangulation of a dataset's points (and line cells) or of a PSLG, as a TriangleMesh.

    Parameters
    ----------
    source : Dataset or PSLG
        A PointCloud / any dataset with points (their x, y; z must be constant unless ``dims=2``), an
        UnstructuredGrid whose line cells become segments, or a :class:`PSLG`.
    min_angle, max_area, size, max_steiner :
        As in :func:`quality_triangulate_arrays`.
    boundary : PSLG, optional
        An outline (with holes and constraint segments) added to the source's points; points outside it
        are kept as vertices but belong to no triangle.
    dims : {None, 2}
        2 drops z of the source points; None requires constant z.
    progress, cancel : optional
        Progress callback and cancel token.

    Returns
    -------
    mesh : TriangleMesh
        Points (P, 3) float32 at the source's constant z (0 with ``dims=2`` or a PSLG); point data
        ``input_index`` (-1 for Steiner points) and the source's point attributes carried to the kept
        input vertices (Steiner points get 0); cell data ``region``.
    result : QualityResult
    """
    if dims not in (None, 2):
        raise DatasetError(f"dims: expected None or 2, got {dims!r}")
    z0 = 0.0
    attrs: dict = {}
    if isinstance(source, PSLG):
        g = source
    elif isinstance(source, Dataset):
        pts = np.asarray(source.points, np.float64)
        if dims is None and len(pts) and pts.shape[1] == 3:
            if pts[:, 2].min() != pts[:, 2].max():
                raise DatasetError("quality_triangulate: the points' z is not constant; pass dims=2 to drop z")
            z0 = float(pts[0, 2])
        g = pslg_from_dataset(source)
        attrs = {k: np.asarray(v) for k, v in source.point_data.items()}
    else:
        raise DatasetError(f"quality_triangulate: expected a Dataset or a PSLG, got {type(source).__name__}")
    n_src = len(g.vertices)
    if boundary is not None:
        if not isinstance(boundary, PSLG):
            raise DatasetError(f"boundary: expected a PSLG, got {type(boundary).__name__}")
        g = PSLG(np.r_[g.vertices, boundary.vertices], np.r_[g.segments, boundary.segments + n_src],
                 np.r_[g.holes, boundary.holes], np.r_[g.regions, boundary.regions])
    res = quality_triangulate_arrays(g.vertices, g.segments, g.holes, g.regions, min_angle=min_angle,
                                     max_area=max_area, size=size, max_steiner=max_steiner, progress=progress,
                                     cancel=cancel)
    P = np.c_[res.points, np.full(len(res.points), z0)]
    point_data = {"input_index": res.point_index.astype(np.int64)}
    src = np.where((res.point_index >= 0) & (res.point_index < n_src), res.point_index, -1)
    for k, v in attrs.items():
        if len(v) != n_src:
            continue
        out = np.zeros((len(P),) + v.shape[1:], v.dtype)
        ok = src >= 0
        out[ok] = v[src[ok]]
        point_data.setdefault(k, out)
    mesh = TriangleMesh(P, res.triangles, point_data=point_data, cell_data={"region": res.region})
    return mesh, res

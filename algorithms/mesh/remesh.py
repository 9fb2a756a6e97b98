"""Isotropic remeshing toward a target edge length or a size field (Botsch and Kobbelt 2004, as in MeshLab,
CGAL and pmp): near-equilateral triangles that stay on the input surface.

:func:`remesh_arrays` works on ``(V, F)``; :func:`remesh` wraps it for a
:class:`~splatview.algorithms.core.datasets.TriangleMesh` and transfers the point attributes (and colors)
onto the result by closest point on the input and barycentric interpolation.

Each iteration:

* **split** every edge longer than 4/3 of its target at its midpoint (repeated until none is);
* **collapse** every edge shorter than 4/5 of its target, into the endpoint of higher valence, unless the
  collapse would make an edge longer than 4/3 of its target, break the link condition (the endpoints'
  common neighbours must be the two opposite vertices only), turn a face's normal by more than ~37°,
  leave the removed vertex more than 0.1 target lengths off the new fan (a boundary vertex: off the new
  boundary segments, so that the jagged boundary of a scan is followed), or move a feature or boundary
  vertex off its line (such a vertex collapses only along its feature edge; corners never); two free or
  two feature vertices meet at the midpoint, else at the feature end;
* **flip** interior non-feature edges where that brings the valences of the four vertices closer to 6
  (4 on the boundary), unless the two new triangles would fold (dihedral above ~53°), the surface would
  move by more than 0.1 of the new edge's length, or the new edge exists already;
* **refine** where the mesh leaves the surface: an edge whose midpoint lies more than 0.2 of its target
  length from the input is split (edges of distinct faces, once per iteration), so that thin or sharply
  bent parts keep a few more vertices;
* **relax** tangentially: a free vertex moves to the area-weighted centroid of its faces' centroids,
  projected onto its tangent plane; a vertex on a feature line to the midpoint of its two feature
  neighbours, along the line through them;
* **project** back onto the input: free vertices to the exact closest point of the input's triangles
  (one bounding-volume hierarchy built up front), feature vertices to the closest point of the input's
  feature lines.

Feature edges are those of dihedral angle above ``feature_angle`` plus the boundary (and the cuts made
at non-manifold edges): they are split along themselves and never flipped, so creases and boundaries are
kept. A vertex with one or with three or more feature edges is a corner and stays where it is. With a
size field the target of an edge is the smaller of its endpoints' targets, and a vertex's target is
interpolated from the input's per-vertex targets at its projection.

The mesh is a corner table in numba arrays (half-edge ``3 f + c``, twins, one outgoing half-edge per
vertex); capacities grow in Python between sweeps and deleted elements are compacted once per
iteration.

Input handling: NaN / inf, no faces, indices out of range, an edge length or size field that is not
positive and finite, one so small that the result would have more than :data:`MAX_FACES` faces, negative
iterations or a feature angle outside (0, 180]: a :class:`DatasetError`. Faces with a repeated vertex are
dropped and unused vertices ignored; non-manifold edges (and edges whose two faces disagree in
orientation) are cut into boundaries, each sheet remeshed along its own copy, and pinched vertices split
into one corner per fan; the vertices along a cut are fixed once made (the same splits in every sheet),
and the output welds the copies again, so a non-manifold edge stays one.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from splatview.algorithms.core.datasets import DatasetError, TriangleMesh
from splatview.algorithms.core.progress import CancelToken, ProgressFn, report
from splatview.algorithms.mesh import _remesh as _k
from splatview.algorithms.mesh.common import (
    barycentric_weights,
    carry_attributes,
    edge_table,
    face_normals,
    feature_edges,
    mesh_arrays,
    result_mesh,
)
from splatview.algorithms.mesh.curvature import curvature_arrays
from splatview.algorithms.reconstruct.metrics import TriangleBvh

__all__ = ["remesh_arrays", "remesh", "MAX_FACES", "SIZE_RANGE", "CURVATURE_RANGE"]

#: an edge length or size field whose estimated face count (area / (0.433 L^2)) exceeds this is refused
MAX_FACES = 10_000_000
#: a scalar size field maps linearly onto [SIZE_RANGE[0] L, SIZE_RANGE[1] L]
SIZE_RANGE = (0.5, 2.0)
#: the curvature size field is clamped to [CURVATURE_RANGE[0] L, CURVATURE_RANGE[1] L]
CURVATURE_RANGE = (1.0 / 3.0, 3.0)
#: sweeps of splits, collapses and flips per iteration, at most
_MAX_SWEEPS = 12
#: collapses per kernel call (cancel is checked between calls)
_COLLAPSE_BUDGET = 200_000
#: a collapse may turn a face's normal by at most arccos(_COLLAPSE_DOT); a flip may fold two faces by at
#: most arccos(_FLIP_DOT)
_COLLAPSE_DOT = 0.8
_FLIP_DOT = 0.6
#: a collapse may leave the removed free vertex at most this many target lengths off the new fan's plane;
#: a flip may move the surface (between the diagonals' midpoints, along the normal) by at most this many
#: times the new edge's length
_COLLAPSE_HEIGHT = 0.1
_FLIP_HEIGHT = 0.1
#: relaxation steps (each followed by projection) per iteration
_RELAX_STEPS = 1
#: edges whose midpoint lies farther than this many target lengths from the input are split (0: never)
_FAR = 0.2
_NONE = np.zeros(0, np.uint8)


def _number(x, what: str) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise DatasetError(f"remesh: {what} must be a number, got {x!r}") from None
    return v


def _check_iterations(iterations) -> int:
    if isinstance(iterations, bool) or not isinstance(iterations, (int, np.integer)) or iterations < 0:
        raise DatasetError(f"remesh: iterations must be a non-negative integer, got {iterations!r}")
    if iterations > 1000:
        raise DatasetError(f"remesh: iterations must be at most 1000, got {iterations!r}")
    return int(iterations)


def _opposites(f: np.ndarray, table) -> np.ndarray:
    """Twin of each half-edge 3 f + c: the other half-edge of an edge on exactly two faces that run it in
    opposite directions; -1 elsewhere (boundary, non-manifold or inconsistently oriented edges)."""
    a = f.ravel()
    b = f[:, [1, 2, 0]].ravel()
    fe = table.face_edges.ravel()
    order = np.argsort(fe, kind="stable")
    first = np.searchsorted(fe[order], np.arange(len(table.edges)))
    two = np.flatnonzero(table.face_count == 2)
    i, j = order[first[two]], order[first[two] + 1]
    ok = a[j] == b[i]
    opp = np.full(len(a), -1, np.int64)
    opp[i[ok]] = j[ok]
    opp[j[ok]] = i[ok]
    return opp


class _Lines:
    """Closest points on a set of segments: candidates from a k-d tree of points sampled along them at
    ``spacing``, then exact point-segment distances."""

    def __init__(self, a: np.ndarray, b: np.ndarray, spacing: float):
        self.a, self.b = a, b
        length = np.linalg.norm(b - a, axis=1)
        spacing = max(spacing, float(length.sum()) / 2_000_000, 1e-300)
        counts = np.ceil(length / spacing).astype(np.int64) + 1
        seg = np.repeat(np.arange(len(a)), counts)
        start = np.repeat(np.cumsum(counts) - counts, counts)
        t = (np.arange(len(seg)) - start) / np.maximum(counts[seg] - 1, 1)
        self.seg = seg
        self.tree = cKDTree(a[seg] + t[:, None] * (b - a)[seg])

    def project(self, q: np.ndarray) -> np.ndarray:
        if len(q) == 0:
            return q
        k = min(8, self.tree.n)
        _, idx = self.tree.query(q, k=k)
        idx = np.asarray(idx).reshape(len(q), k)
        s = self.seg[idx]                                         # (n, k)
        a, d = self.a[s], self.b[s] - self.a[s]                   # (n, k, 3)
        dd = np.einsum("nki,nki->nk", d, d)
        t = np.einsum("nki,nki->nk", q[:, None, :] - a, d) / np.where(dd > 0, dd, 1.0)
        c = a + np.clip(t, 0.0, 1.0)[..., None] * d
        d2 = np.einsum("nki,nki->nk", c - q[:, None, :], c - q[:, None, :])
        return c[np.arange(len(q)), np.argmin(d2, axis=1)]


class _Mesh:
    """The corner table and per-vertex arrays, with spare capacity."""

    def __init__(self, p, fv, opp, hfeat, vh, vtype, vbnd, vsize, weld):
        self.nv, self.nf = len(p), len(fv) // 3
        self.p, self.vh, self.vtype, self.vbnd, self.vsize, self.weld = p, vh, vtype, vbnd, vsize, weld
        self.vdel = np.zeros(self.nv, np.uint8)
        self.fv, self.opp, self.hfeat = fv, opp, hfeat
        self.fdel = np.zeros(self.nf, np.uint8)

    def grow(self, nv: int, nf: int) -> None:
        def pad(a, n, fill=0):
            if len(a) >= n:
                return a
            out = np.full((n,) + a.shape[1:], fill, a.dtype)
            out[:len(a)] = a
            return out
        nv, nf = max(nv, 2 * len(self.p)), max(nf, 2 * len(self.fdel))
        self.p, self.vh, self.vtype = pad(self.p, nv), pad(self.vh, nv), pad(self.vtype, nv)
        self.vbnd, self.vsize, self.vdel = pad(self.vbnd, nv), pad(self.vsize, nv), pad(self.vdel, nv)
        self.weld = pad(self.weld, nv, -1)
        self.fv, self.opp, self.hfeat = pad(self.fv, 3 * nf), pad(self.opp, 3 * nf), pad(self.hfeat, 3 * nf)
        self.fdel = pad(self.fdel, nf)

    def compact(self) -> None:
        nv, nf = self.nv, self.nf
        live_f = self.fdel[:nf] == 0
        live_v = self.vdel[:nv] == 0
        fmap = np.cumsum(live_f) - 1
        vmap = np.cumsum(live_v) - 1
        slots = (3 * np.flatnonzero(live_f)[:, None] + np.arange(3)).ravel()
        hmap = np.full(3 * nf, -1, np.int64)
        hmap[slots] = (3 * fmap[slots // 3] + slots % 3)
        opp = self.opp[slots]
        self.opp = np.where(opp >= 0, hmap[np.maximum(opp, 0)], -1)
        self.fv = vmap[self.fv[slots]]
        self.hfeat = self.hfeat[slots]
        self.vh = hmap[self.vh[:nv][live_v]]
        weld = self.weld[:nv][live_v]
        self.weld = np.where(weld >= 0, vmap[np.maximum(weld, 0)], -1)
        self.p = self.p[:nv][live_v]
        self.vtype, self.vbnd, self.vsize = self.vtype[:nv][live_v], self.vbnd[:nv][live_v], self.vsize[:nv][live_v]
        self.nv, self.nf = len(self.p), len(slots) // 3
        self.vdel = np.zeros(self.nv, np.uint8)
        self.fdel = np.zeros(self.nf, np.uint8)

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        self.compact()
        f = self.fv.reshape(-1, 3)
        weld = self.weld.copy()
        # the vertices along a cut coincide in every sheet (fixed, made by the same splits): weld them
        cut = np.flatnonzero(self.hfeat & 2)
        if len(cut):
            ends = np.unique(np.concatenate([self.fv[cut], self.fv[_next(cut)]]))
            ends = ends[weld[ends] < 0]
            _, first, inv = np.unique(self.p[ends], axis=0, return_index=True, return_inverse=True)
            rep = ends[first[inv.ravel()]]
            dup = rep != ends
            weld[ends[dup]] = rep[dup]
        keep = weld < 0
        target = np.where(keep, np.arange(self.nv), weld)
        remap = np.cumsum(keep) - 1
        return self.p[keep], remap[target[f]]


def _prepare(v: np.ndarray, f: np.ndarray, size, edge_length, feature_angle):
    """Checked inputs: compacted arrays, per-vertex targets, the corner table."""
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 2] != f[:, 0])]
    if len(f) == 0:
        raise DatasetError("remesh: every face has a repeated vertex")
    used = np.zeros(len(v), bool)
    used[f.ravel()] = True
    kept = np.flatnonzero(used)
    remap = np.full(len(v), -1, np.int64)
    remap[kept] = np.arange(len(kept))
    v0, f0 = v[kept], remap[f]
    n = len(v0)
    ang = _number(feature_angle, "feature_angle")
    if not (0.0 < ang <= 180.0):
        raise DatasetError(f"remesh: feature_angle must lie in (0, 180] degrees, got {feature_angle!r}")
    table = edge_table(f0, n)
    if size is not None:
        s = np.asarray(size, np.float64).ravel()[kept]
    else:
        if edge_length is None:
            e = table.edges
            L = float(np.linalg.norm(v0[e[:, 0]] - v0[e[:, 1]], axis=1).mean())
            if not L > 0:
                raise DatasetError("remesh: the mesh has no edge of positive length")
        else:
            L = _number(edge_length, "edge_length")
            if not (np.isfinite(L) and L > 0):
                raise DatasetError(f"remesh: edge_length must be a positive finite number, got {edge_length!r}")
        s = np.full(n, L)
    _, areas = face_normals(v0, f0)
    est = float((areas / (0.433 * s[f0].mean(axis=1) ** 2)).sum())
    if not est <= MAX_FACES:
        raise DatasetError(f"remesh: the target edge length is too small for this mesh: about {est:.3g} faces "
                           f"(at most {MAX_FACES})")
    feat_e = feature_edges(v0, f0, ang, table)
    fv = f0.ravel().copy()
    opp = _opposites(f0, table)
    hfeat = (feat_e[table.face_edges].ravel() | (opp < 0)).astype(np.uint8)
    hfeat[(opp < 0) & (table.face_count[table.face_edges.ravel()] != 1)] |= 2
    cap = n + 3 * len(f0)
    vh = np.empty(cap, np.int64)
    weld = np.empty(cap, np.int64)
    nv = _k.split_fans(fv, opp, n, vh, weld)
    vh, weld = vh[:nv].copy(), weld[:nv].copy()
    orig = np.where(weld >= 0, weld, np.arange(nv))
    p = v0[orig].copy()
    dst = fv[_next(np.arange(len(fv)))]
    fh = hfeat.astype(bool)
    cnt = np.bincount(fv[fh], minlength=nv) + np.bincount(dst[fh & (opp < 0)], minlength=nv)
    vtype = np.where(cnt == 0, 0, np.where(cnt == 2, 1, 2)).astype(np.int8)
    vtype[weld >= 0] = 2
    vtype[weld[weld >= 0]] = 2
    vbnd = (opp[vh] < 0).astype(np.uint8)
    mesh = _Mesh(p, fv, opp, hfeat, vh, vtype, vbnd, s[orig].copy(), weld)
    # the input's feature lines, for projecting feature vertices
    fe = table.edges[feat_e]
    lines = None
    if len(fe):
        seg_len = np.linalg.norm(v0[fe[:, 0]] - v0[fe[:, 1]], axis=1)
        lines = _Lines(v0[fe[:, 0]], v0[fe[:, 1]], 0.5 * min(float(np.median(seg_len)), float(s.min())))
    return v0, f0, kept, s, mesh, lines


def _next(h: np.ndarray) -> np.ndarray:
    return h - h % 3 + (h % 3 + 1) % 3


def _project(mesh: _Mesh, bvh: TriangleBvh, v0, f0, s, lines, adaptive: bool, cancel) -> None:
    nv = mesh.nv
    movable = np.flatnonzero(mesh.vtype[:nv] != 2)
    if len(movable) == 0:
        return
    q = mesh.p[movable]
    _, face, closest = bvh.query(q, None, cancel)
    free = mesh.vtype[movable] == 0
    mesh.p[movable[free]] = closest[free]
    if adaptive:
        tri = f0[face]
        w = barycentric_weights(closest, v0[tri[:, 0]], v0[tri[:, 1]], v0[tri[:, 2]])
        mesh.vsize[movable] = np.einsum("ij,ij->i", w, s[tri])
    on_line = movable[~free]
    if lines is not None and len(on_line):
        mesh.p[on_line] = lines.project(mesh.p[on_line])


def _split_far(mesh: _Mesh, bvh: TriangleBvh) -> None:
    """Split the edges whose midpoint lies farther than _FAR target lengths from the input."""
    nf = mesh.nf
    h = np.arange(3 * nf)
    opp = mesh.opp[:3 * nf]
    h = h[(mesh.fdel[h // 3] == 0) & ((opp < 0) | (h < opp))]
    a, b = mesh.fv[h], mesh.fv[_next(h)]
    d2, _, _ = bvh.query(0.5 * (mesh.p[a] + mesh.p[b]))
    far = d2 > (_FAR * np.minimum(mesh.vsize[a], mesh.vsize[b])) ** 2
    if not far.any():
        return
    forced = np.zeros(3 * nf, np.uint8)
    forced[h[far]] = 1
    mesh.grow(mesh.nv + int(far.sum()) + 16, mesh.nf + 2 * int(far.sum()) + 16)
    nv, nf, _, _ = _k.split_pass(mesh.p, mesh.vh, mesh.vtype, mesh.vbnd, mesh.vsize, mesh.fv, mesh.opp, mesh.hfeat,
                                 mesh.fdel, mesh.nv, mesh.nf, forced)
    mesh.nv, mesh.nf = nv, nf


def _run(v, f, *, edge_length, size_field, iterations, feature_angle, progress, cancel):
    iterations = _check_iterations(iterations)
    size = None
    if size_field is not None:
        try:
            size = np.asarray(size_field, np.float64)
        except (TypeError, ValueError):
            raise DatasetError("remesh: size_field must be an array of lengths, one per vertex") from None
        if size.ndim != 1 or len(size) != len(v):
            raise DatasetError(f"remesh: size_field must hold one target length per vertex ({len(v)}), "
                               f"got shape {np.shape(size_field)}")
        if not np.isfinite(size).all() or (size <= 0).any():
            raise DatasetError("remesh: size_field must hold positive finite lengths")
    v0, f0, kept, s, mesh, lines = _prepare(v, f, size, edge_length, feature_angle)
    bvh = TriangleBvh(v0, f0)
    adaptive = size is not None
    mark = np.zeros(0, np.int64)
    stamp = 0
    for it in range(iterations):
        base = it / iterations
        report(progress, cancel, base, f"remeshing: iteration {it + 1} of {iterations}")
        for _ in range(_MAX_SWEEPS):
            while True:
                nv, nf, nsplit, full = _k.split_pass(mesh.p, mesh.vh, mesh.vtype, mesh.vbnd, mesh.vsize, mesh.fv,
                                                     mesh.opp, mesh.hfeat, mesh.fdel, mesh.nv, mesh.nf, _NONE)
                mesh.nv, mesh.nf = nv, nf
                if not full:
                    break
                report(progress, cancel, base, "remeshing: splitting")
                mesh.grow(nv + 1024, nf + 2048)
            if nsplit == 0:
                break
        report(progress, cancel, base + 0.3 / iterations, "remeshing: collapsing")
        if len(mark) < mesh.nv:
            mark = np.zeros(len(mesh.p), np.int64)
            stamp = 0
        for _ in range(4 * _MAX_SWEEPS):
            ncol, stamp = _k.collapse_pass(mesh.p, mesh.vh, mesh.vtype, mesh.vbnd, mesh.vsize, mesh.vdel, mesh.fv,
                                           mesh.opp, mesh.hfeat, mesh.fdel, mesh.nf, mark, stamp, _COLLAPSE_BUDGET,
                                           _COLLAPSE_DOT, _COLLAPSE_HEIGHT)
            report(progress, cancel, base + 0.5 / iterations, "remeshing: collapsing")
            if ncol == 0:
                break
        mesh.compact()
        mark = np.zeros(mesh.nv, np.int64)
        stamp = 0
        val = _k.valences(mesh.vh, mesh.vbnd, mesh.vdel, mesh.fv, mesh.fdel, mesh.nv, mesh.nf)
        for _ in range(_MAX_SWEEPS):
            nflip, stamp = _k.flip_pass(mesh.p, mesh.vh, mesh.vbnd, mesh.fv, mesh.opp, mesh.hfeat, mesh.fdel,
                                        mesh.nf, val, mark, stamp, _FLIP_DOT, _FLIP_HEIGHT)
            if nflip == 0:
                break
        if _FAR > 0:
            _split_far(mesh, bvh)
        report(progress, cancel, base + 0.7 / iterations, "remeshing: relaxing")
        for _ in range(_RELAX_STEPS):
            out = np.empty((mesh.nv, 3))
            _k.relax(mesh.p, mesh.vh, mesh.vtype, mesh.vdel, mesh.fv, mesh.opp, mesh.hfeat, mesh.fdel, mesh.nv,
                     mesh.nf, out)
            mesh.p = out
            _project(mesh, bvh, v0, f0, s, lines, adaptive, cancel)
    report(progress, cancel, 1.0, "remeshing: done")
    vo, fo = mesh.arrays()
    return vo, fo, bvh, v0, f0, kept


def remesh_arrays(vertices: np.ndarray, faces: np.ndarray, *, edge_length: float | None = None,
                  size_field: np.ndarray | None = None, iterations: int = 10, feature_angle: float = 45.0,
                  progress: ProgressFn | None = None,
                  cancel: CancelToken | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Remesh a triangle mesh toward a target edge length or a per-vertex size field.

    Parameters
    ----------
    vertices : (N, 3) float array
    faces : (M, 3) int array
    edge_length : float, optional
        Target edge length (default: the input's mean edge length). Ignored with ``size_field``.
    size_field : (N,) float array, optional
        Target edge length at each input vertex, interpolated over the surface.
    iterations : int
        Split-collapse-flip-relax-project rounds.
    feature_angle : float
        Edges with a dihedral angle above this (degrees) are kept as creases, like the boundary.
    progress, cancel
        Progress callback and cancel token (checked between sweeps).

    Returns
    -------
    vertices : (K, 3) float64
    faces : (L, 3) int64
        Consistently oriented as the input.
    """
    v, f = mesh_arrays((vertices, faces), who="remesh")
    vo, fo, *_ = _run(v, f, edge_length=edge_length, size_field=size_field, iterations=iterations,
                      feature_angle=feature_angle, progress=progress, cancel=cancel)
    return vo, fo


def _curvature_sizes(v: np.ndarray, f: np.ndarray, L: float) -> np.ndarray:
    """Target lengths L sqrt(k_ref / k) from each vertex's largest absolute principal curvature
    k = |H| + sqrt(max(H^2 - K, 0)) (mean and Gaussian curvature of :func:`curvature_arrays`, averaged over
    the one-ring three times against noise), k_ref its median; clamped to CURVATURE_RANGE times L."""
    n = len(v)
    mean, gauss = curvature_arrays(v, f)
    kmax = np.abs(mean) + np.sqrt(np.maximum(mean * mean - gauss, 0.0))
    kmax = np.where(np.isfinite(kmax), kmax, 0.0)
    e = edge_table(f, n).edges
    deg = np.bincount(e.ravel(), minlength=n).astype(np.float64)
    for _ in range(3):
        acc = kmax + np.bincount(e[:, 0], kmax[e[:, 1]], n) + np.bincount(e[:, 1], kmax[e[:, 0]], n)
        kmax = acc / (deg + 1.0)
    used = deg > 0
    ref = float(np.median(kmax[used])) if used.any() else 0.0
    if not ref > 0:
        return np.full(n, L)
    size = L * np.sqrt(ref / np.maximum(kmax, 1e-300))
    return np.clip(size, CURVATURE_RANGE[0] * L, CURVATURE_RANGE[1] * L)


def _mean_edge(v: np.ndarray, f: np.ndarray) -> float:
    e = edge_table(f, len(v)).edges
    return float(np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1).mean()) if len(e) else 0.0


def remesh(mesh: TriangleMesh, edge_length: float | None = None, size_field=None, iterations: int = 10,
           feature_angle: float = 45.0, progress: ProgressFn | None = None,
           cancel: CancelToken | None = None) -> TriangleMesh:
    """Isotropic remeshing of a TriangleMesh; point attributes and colors are interpolated from the input
    at each output vertex's closest point.

    Parameters
    ----------
    mesh : TriangleMesh
        The input surface.
    edge_length : float, optional
        Target edge length (default: the input's mean edge length); with a named size field the length
        at the median curvature, or the middle of the scalar's range.
    size_field : None, "curvature", str or (N,) float array
        None: uniform; ``"curvature"``: shorter edges where the surface bends (L proportional to
        1/sqrt(max |curvature|), clamped to :data:`CURVATURE_RANGE` times ``edge_length``); the name of a
        point scalar: mapped linearly onto :data:`SIZE_RANGE` times ``edge_length`` (smallest value,
        shortest edges); an array: target lengths per vertex.
    iterations : int
        Rounds of split, collapse, flip, relax and project.
    feature_angle : float
        Dihedral angle in degrees above which an edge is a crease to keep.
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    TriangleMesh
        The remeshed surface, normals recomputed when the input had normals.
    """
    if not isinstance(mesh, TriangleMesh):
        raise DatasetError(f"remesh: expected a TriangleMesh, got {type(mesh).__name__}")
    v, f = mesh_arrays(mesh, who="remesh")
    field = None
    if size_field is not None:
        if isinstance(size_field, str):
            if edge_length is None:
                L = _mean_edge(v, f)
            else:
                L = _number(edge_length, "edge_length")
                if not (np.isfinite(L) and L > 0):
                    raise DatasetError(f"remesh: edge_length must be a positive finite number, got {edge_length!r}")
            if size_field == "curvature":
                field = _curvature_sizes(v, f, L)
            else:
                if size_field not in mesh.point_data:
                    names = ", ".join(sorted(mesh.point_data)) or "none"
                    raise DatasetError(f"remesh: no point scalar named {size_field!r} (have: {names}); "
                                       f"or use 'curvature'")
                a = np.asarray(mesh.point_data[size_field], np.float64)
                if a.ndim != 1:
                    raise DatasetError(f"remesh: point attribute {size_field!r} is not a scalar (shape {a.shape})")
                if not np.isfinite(a).all():
                    raise DatasetError(f"remesh: point scalar {size_field!r} has non-finite values")
                lo, hi = float(a.min()), float(a.max())
                t = (a - lo) / (hi - lo) if hi > lo else np.full(len(a), 0.5)
                field = L * (SIZE_RANGE[0] + t * (SIZE_RANGE[1] - SIZE_RANGE[0]))
        else:
            field = size_field
    vo, fo, bvh, v0, f0, kept = _run(v, f, edge_length=edge_length, size_field=field, iterations=iterations,
                                     feature_angle=feature_angle, progress=progress, cancel=cancel)
    attrs = None
    if mesh.point_data or mesh.colors is not None:
        _, face, closest = bvh.query(vo, None, cancel)
        tri = f0[face]
        w = barycentric_weights(closest, v0[tri[:, 0]], v0[tri[:, 1]], v0[tri[:, 2]])
        attrs = carry_attributes(mesh, index=kept[tri], weights=w)
    return result_mesh(mesh, vo, fo, attributes=attrs)

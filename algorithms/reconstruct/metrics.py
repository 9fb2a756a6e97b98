"""How good a reconstructed surface is: the topology and triangle quality of one mesh, and its distance to
a reference (the true mesh, or the cloud it came from).

* :func:`mesh_metrics` — counts, boundary and non-manifold edges, non-manifold vertices, watertightness,
  genus, connected components, orientation consistency, angles and the aspect-ratio histogram;
* :func:`point_mesh_distance` — the exact distance from points to a triangle mesh (the closest point on
  the nearest triangle, found through a bounding-volume hierarchy whose pruning is exact);
* :func:`compare` — symmetric Chamfer and Hausdorff distances between a mesh and a reference on
  area-uniform surface samples, exact to the other surface's triangles, and the normal consistency.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from splatview.algorithms.core.cells import face_edges
from splatview.algorithms.core.datasets import Dataset, DatasetError, PointCloud, TriangleMesh
from splatview.algorithms.core.progress import CancelToken, ProgressFn, report
from splatview.algorithms.points.sampling import sample_triangles

from . import _metrics

__all__ = ["mesh_metrics", "point_mesh_distance", "compare", "TriangleBvh", "ASPECT_BIN_EDGES", "MAX_SAMPLES"]

#: bin edges of the aspect-ratio histogram (1 = equilateral); the last bin is open
ASPECT_BIN_EDGES = (1.0, 1.5, 2.0, 3.0, 5.0, 10.0, 100.0, math.inf)
#: most surface samples :func:`compare` draws per surface
MAX_SAMPLES = 20_000_000
#: a face whose doubled area is at most this times its longest edge squared counts as degenerate
_DEGENERATE = 1e-12
_QUERY_CHUNK = 262_144     # points per BVH query call between progress reports


def _mesh_arrays(mesh, who: str) -> tuple[np.ndarray, np.ndarray]:
    """float64 vertices and int64 faces of a TriangleMesh or a ``(V, F)`` pair, checked."""
    if isinstance(mesh, TriangleMesh):
        return np.asarray(mesh.points, np.float64), np.asarray(mesh.faces, np.int64)
    if isinstance(mesh, Dataset):
        raise DatasetError(f"{who}: expected a triangle mesh, got a {type(mesh).__name__}")
    if not isinstance(mesh, (tuple, list)) or len(mesh) != 2:
        raise DatasetError(f"{who}: expected a TriangleMesh or a (vertices, faces) pair, got {type(mesh).__name__}")
    return _vertex_face_arrays(mesh[0], mesh[1], who)


def _vertex_face_arrays(vertices, faces, who: str) -> tuple[np.ndarray, np.ndarray]:
    try:
        v = np.asarray(vertices, np.float64)
    except (TypeError, ValueError):
        raise DatasetError(f"{who}: vertices are not numbers") from None
    if v.ndim != 2 or v.shape[1] != 3:
        raise DatasetError(f"{who}: expected vertices of shape (N, 3), got {v.shape}")
    if not np.isfinite(v).all():
        raise DatasetError(f"{who}: vertex {int(np.flatnonzero(~np.isfinite(v).all(axis=1))[0])} is not finite")
    f = np.asarray(faces)
    if f.size == 0:
        f = f.reshape(0, 3)
    if f.ndim != 2 or f.shape[1] != 3:
        raise DatasetError(f"{who}: expected faces of shape (M, 3), got {f.shape}")
    if f.dtype.kind not in "iu":
        if f.dtype.kind != "f" or not np.isfinite(f).all() or (f != np.round(f)).any():
            raise DatasetError(f"{who}: face indices must be integers, got {f.dtype}")
    f = f.astype(np.int64)
    if len(f) and (f.min() < 0 or f.max() >= len(v)):
        raise DatasetError(f"{who}: face index {int(f.min() if f.min() < 0 else f.max())} out of range for "
                           f"{len(v)} vertices")
    return v, f


def _nonempty(v: np.ndarray, f: np.ndarray, who: str) -> None:
    if len(f) == 0:
        raise DatasetError(f"{who}: the mesh has no triangles")


def _face_geometry(v: np.ndarray, f: np.ndarray):
    """Edge vectors, lengths, doubled areas and the degenerate mask of every face."""
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    ab, bc, ca = b - a, c - b, a - c
    lens = np.stack([np.linalg.norm(ab, axis=1), np.linalg.norm(bc, axis=1), np.linalg.norm(ca, axis=1)], 1)
    area2 = np.linalg.norm(np.cross(ab, -ca), axis=1)
    repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])
    degenerate = repeated | (area2 <= _DEGENERATE * lens.max(axis=1) ** 2)
    return (ab, bc, ca), lens, area2, repeated, degenerate


def mesh_metrics(mesh) -> dict:
    """Topology and triangle quality of a triangle mesh.

    Topology is computed over the faces with three distinct vertex ids (faces repeating an id are only
    counted as degenerate). An edge is *boundary* when one face uses it, *non-manifold* when more than two
    do. A vertex is *non-manifold* when its faces form more than one fan (faces joined through shared
    edges around the vertex), as two cones touching at their tips do; faces on a non-manifold edge count
    as joined there (that fault is the edge's). The mesh is *oriented* when each edge shared by exactly two
    faces is traversed in opposite directions by them. The genus comes from the Euler characteristic
    ``V - E + F = 2 - 2 g`` of each vertex-connected component (summed over components), only when the
    mesh is closed and manifold (edges and vertices).

    Parameters
    ----------
    mesh : TriangleMesh or (vertices (N, 3), faces (M, 3)) pair
        At least one triangle; vertices finite.

    Returns
    -------
    dict
        ``triangles``, ``vertices`` (all, used or not), ``unused_vertices`` (in no face with three
        distinct ids), ``edges`` (distinct), ``boundary_edges``, ``nonmanifold_edges``,
        ``nonmanifold_vertices``, ``closed`` (no boundary edge), ``watertight`` (closed and
        edge-manifold), ``euler_characteristic``, ``genus`` (int, or None when not closed and manifold, or
        when a component's Euler characteristic is odd: non-orientable), ``components``, ``oriented``,
        ``misoriented_edges``, ``degenerate_faces`` (repeated vertex id or a doubled area at most 1e-12
        times the longest edge squared), ``area``, ``min_angle`` and ``max_angle`` (degrees, over the
        non-degenerate faces; None when there are none) and ``aspect_histogram``: ``{"counts": [...],
        "edges": [...]}`` of the aspect ratio ``l_max (l_0 + l_1 + l_2) / (4 sqrt(3) A)`` (1 for an
        equilateral triangle) over :data:`ASPECT_BIN_EDGES` (``counts[i]`` in ``[edges[i], edges[i + 1])``,
        the last edge infinite).
        Counts are Python ints, lengths Python floats.
    """
    v, f = _mesh_arrays(mesh, "mesh_metrics")
    _nonempty(v, f, "mesh_metrics")
    n = len(v)
    (ab, bc, ca), lens, area2, repeated, degenerate = _face_geometry(v, f)

    ft = f[~repeated]
    m = len(ft)
    used = np.zeros(n, bool)
    used[ft.ravel()] = True
    out: dict = {"triangles": int(len(f)), "vertices": int(n), "unused_vertices": int(n - used.sum())}

    if m:
        he = face_edges(ft)                             # half-edge h = k * m + f: corner k -> corner k + 1
        lo_v, hi_v = np.minimum(he[:, 0], he[:, 1]), np.maximum(he[:, 0], he[:, 1])
        order = np.argsort(lo_v * n + hi_v, kind="stable")
        key = (lo_v * n + hi_v)[order]
        new = np.ones(len(key), bool)
        new[1:] = key[1:] != key[:-1]
        gid = np.cumsum(new) - 1
        n_edges = int(gid[-1]) + 1
        cnt = np.bincount(gid, minlength=n_edges)
        forward = (he[order, 0] < he[order, 1]).astype(np.float64)
        n_forward = np.bincount(gid, weights=forward, minlength=n_edges)
        misoriented = int(((cnt == 2) & (n_forward != 1)).sum())
        boundary = int((cnt == 1).sum())
        nonmanifold = int((cnt > 2).sum())

        # fans: corners (face, vertex) joined across every shared edge; corner id k * m + f like the half-edges
        h = np.arange(3 * m, dtype=np.int64)
        c_start, c_end = h, ((h // m + 1) % 3) * m + h % m
        fwd = he[:, 0] < he[:, 1]
        c_low, c_high = np.where(fwd, c_start, c_end), np.where(fwd, c_end, c_start)
        pair = ~new[1:]                                 # sorted neighbours on the same edge
        h1, h2 = order[:-1][pair], order[1:][pair]
        rows = np.concatenate([c_low[h1], c_high[h1]])
        cols = np.concatenate([c_low[h2], c_high[h2]])
        graph = coo_matrix((np.ones(len(rows), np.int8), (rows, cols)), shape=(3 * m, 3 * m))
        nlab, lab = connected_components(graph, directed=False)
        corner_vertex = ft.T.ravel()
        fan_key = np.unique(corner_vertex * np.int64(nlab) + lab)
        fans = np.bincount(fan_key // nlab, minlength=n)
        nonmanifold_vertices = int((fans > 1).sum())

        # vertex-connected components and their Euler characteristics
        e_lo, e_hi = key[new] // n, key[new] % n
        vg = coo_matrix((np.ones(n_edges, np.int8), (e_lo, e_hi)), shape=(n, n))
        _, vlab = connected_components(vg, directed=False)
        comp_ids, vlab_used = np.unique(vlab[used], return_inverse=True)
        n_comp = len(comp_ids)
        remap = np.full(n, -1, np.int64)
        remap[np.flatnonzero(used)] = vlab_used
        chi = (np.bincount(vlab_used, minlength=n_comp)
               - np.bincount(remap[e_lo], minlength=n_comp)
               + np.bincount(remap[ft[:, 0]], minlength=n_comp))
        euler = int(chi.sum())
        genus = None
        if boundary == 0 and nonmanifold == 0 and nonmanifold_vertices == 0 and not (chi % 2).any():
            genus = int(((2 - chi) // 2).sum())
    else:
        n_edges = boundary = nonmanifold = nonmanifold_vertices = misoriented = n_comp = euler = 0
        genus = None

    good = ~degenerate
    min_angle = max_angle = None
    counts = [0] * (len(ASPECT_BIN_EDGES) - 1)
    if good.any():
        def angle(u, w):                                # angle between u and w, robustly
            return np.degrees(np.arctan2(np.linalg.norm(np.cross(u, w), axis=1), np.einsum("ij,ij->i", u, w)))

        ang = np.stack([angle(ab[good], -ca[good]), angle(bc[good], -ab[good]), angle(ca[good], -bc[good])], 1)
        min_angle, max_angle = float(ang.min()), float(ang.max())
        lg = lens[good]
        aspect = lg.max(axis=1) * lg.sum(axis=1) / (2.0 * math.sqrt(3.0) * area2[good])
        idx = np.searchsorted(np.asarray(ASPECT_BIN_EDGES[1:-1]), np.maximum(aspect, 1.0), side="right")
        counts = np.bincount(idx, minlength=len(ASPECT_BIN_EDGES) - 1).astype(int).tolist()

    out.update({
        "edges": int(n_edges),
        "boundary_edges": boundary,
        "nonmanifold_edges": nonmanifold,
        "nonmanifold_vertices": nonmanifold_vertices,
        "closed": bool(m > 0 and boundary == 0),
        "watertight": bool(m > 0 and boundary == 0 and nonmanifold == 0),
        "euler_characteristic": euler,
        "genus": genus,
        "components": int(n_comp),
        "oriented": bool(misoriented == 0),
        "misoriented_edges": misoriented,
        "degenerate_faces": int(degenerate.sum()),
        "area": float(0.5 * area2.sum()),
        "min_angle": min_angle,
        "max_angle": max_angle,
        "aspect_histogram": {"counts": counts, "edges": list(ASPECT_BIN_EDGES)},
    })
    return out


class TriangleBvh:
    """A bounding-volume hierarchy over the triangles of one mesh, queried for exact closest points; build
    it once and query it many times (remeshing projects onto the same input every iteration).

    Parameters
    ----------
    v : (V, 3) float array
        Vertices (finite).
    f : (M, 3) int array
        Triangles (M >= 1).
    """

    def __init__(self, v: np.ndarray, f: np.ndarray):
        self.v = np.ascontiguousarray(v, np.float64)
        self.f = np.ascontiguousarray(f, np.int64)
        self.nodes = _metrics.build_bvh(self.v, self.f, _metrics.LEAF)
        box = self.nodes[2]
        self.box_lo, self.box_hi = box[0, :3], box[0, 3:]

    def query(self, points: np.ndarray, progress=None, cancel=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Closest points on the mesh.

        Parameters
        ----------
        points : (N, 3) float64 array
            Query points (finite).
        progress, cancel
            Progress callback and cancel token.

        Returns
        -------
        dist2 : (N,) float64
            Squared distances.
        face : (N,) int64
            Nearest triangle.
        closest : (N, 3) float64
            Closest point on it.
        """
        points = np.asarray(points, np.float64)
        n = len(points)
        dist2 = np.empty(n)
        face = np.empty(n, np.int64)
        closest = np.empty((n, 3))
        if n == 0:
            return dist2, face, closest
        # queries in Morton order: neighbouring queries visit the same nodes
        lo = np.minimum(points.min(axis=0), self.box_lo)
        hi = np.maximum(points.max(axis=0), self.box_hi)
        qorder = np.argsort(_metrics.morton_codes(points, lo, hi), kind="stable")
        p = np.ascontiguousarray(points[qorder])
        d_s, f_s, c_s = np.empty(n), np.empty(n, np.int64), np.empty((n, 3))
        for s in range(0, n, _QUERY_CHUNK):
            report(progress, cancel, s / n, "distance to the surface")
            e = min(n, s + _QUERY_CHUNK)
            _metrics.query_bvh(p[s:e], *self.nodes, d_s[s:e], f_s[s:e], c_s[s:e])
        dist2[qorder], face[qorder], closest[qorder] = d_s, f_s, c_s
        return dist2, face, closest


def point_mesh_distance(points, vertices, faces, *, progress: ProgressFn | None = None,
                        cancel: CancelToken | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact distance from each point to a triangle mesh: the closest point on the nearest triangle (on its
    face, an edge or a vertex), not the nearest vertex.

    The triangles are held in a bounding-volume hierarchy (Morton-ordered, balanced); each query descends
    nearer child first and skips every node whose box is no nearer than the best triangle found, so the
    result is the true minimum over all triangles. Degenerate triangles act as their sides.

    Parameters
    ----------
    points : (N, 3) array
        Query points (finite; N may be 0).
    vertices : (V, 3) array
        Mesh vertices (finite).
    faces : (M, 3) int array
        Triangles (M >= 1).
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    distance : (N,) float64
    face : (N,) int64
        The nearest triangle (a row of ``faces``).
    closest : (N, 3) float64
        The closest point on that triangle.
    """
    p = _query_points(points, "point_mesh_distance")
    v, f = _vertex_face_arrays(vertices, faces, "point_mesh_distance")
    _nonempty(v, f, "point_mesh_distance")
    d2, face, closest = TriangleBvh(v, f).query(p, progress, cancel)
    report(progress, cancel, 1.0, "distance to the surface")
    return np.sqrt(d2), face, closest


def _query_points(points, who: str) -> np.ndarray:
    try:
        p = np.asarray(points, np.float64)
    except (TypeError, ValueError):
        raise DatasetError(f"{who}: points are not numbers") from None
    if p.size == 0:
        p = p.reshape(0, 3)
    if p.ndim != 2 or p.shape[1] != 3:
        raise DatasetError(f"{who}: expected points of shape (N, 3), got {p.shape}")
    if not np.isfinite(p).all():
        raise DatasetError(f"{who}: point {int(np.flatnonzero(~np.isfinite(p).all(axis=1))[0])} is not finite")
    return p


def _unit_face_normals(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    ln = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, ln, out=np.zeros_like(n), where=ln > 0)


def _surface_samples(v, f, n, rng, who):
    area = 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
    if not area.sum() > 0:
        raise DatasetError(f"{who}: the mesh has no surface to sample (total area 0)")
    pos, face, _ = sample_triangles(v, f, n, rng, weights=area)
    return pos, face


def _mean_abs_dot(a: np.ndarray, b: np.ndarray) -> float | None:
    ok = (np.abs(a).sum(axis=1) > 0) & (np.abs(b).sum(axis=1) > 0)
    return float(np.abs(np.einsum("ij,ij->i", a[ok], b[ok])).mean()) if ok.any() else None


def compare(mesh, reference, *, samples: int = 100_000, seed=0, progress: ProgressFn | None = None,
            cancel: CancelToken | None = None) -> dict:
    """Distances between a mesh and a reference surface (or cloud).

    ``samples`` points are drawn area-uniformly on each surface; each sample's distance is exact to the
    other surface's triangles (:func:`point_mesh_distance`). Chamfer is the mean of the two directed mean
    distances, Hausdorff the larger of the two directed maxima, taken over the samples and every vertex of
    each surface (a lower bound of the true Hausdorff distance, tight to about the sample spacing; the
    vertices catch spikes too small to be sampled).

    A :class:`PointCloud` reference is used as its points, all of them: reference → mesh distances are
    exact to the mesh's triangles, but mesh → reference distances go to the nearest cloud point, since a
    cloud has no surface between its points; that direction therefore includes up to about half the
    cloud's spacing even for a perfect mesh.

    Normal consistency is the mean ``|n_a . n_b|`` over the closest-point pairs of both directions, with
    the unit face normals of the two faces (a cloud's point normals; None for a cloud without normals).

    Parameters
    ----------
    mesh : TriangleMesh or (vertices, faces) pair
        The surface to assess (positive area).
    reference : TriangleMesh, (vertices, faces) pair or PointCloud
        The truth (a mesh of positive area, or a non-empty cloud).
    samples : int
        Samples per surface, in [1, :data:`MAX_SAMPLES`].
    seed : int or numpy.random.Generator
        Seed of the sampling.
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    dict
        ``chamfer``, ``hausdorff`` (fractions of the reference's bounding-box diagonal), ``chamfer_abs``,
        ``hausdorff_abs``, ``mean_to_reference``, ``mean_from_reference``, ``max_to_reference``,
        ``max_from_reference`` (directed, absolute), ``normal_consistency`` (float in [0, 1] or None),
        ``diagonal`` (of the reference's box), ``samples`` (per mesh surface) and ``reference``
        (``"mesh"`` or ``"cloud"``).
    """
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or not 1 <= samples <= MAX_SAMPLES:
        raise DatasetError(f"compare: samples must be an integer in [1, {MAX_SAMPLES}], got {samples!r}")
    va, fa = _mesh_arrays(mesh, "compare (mesh)")
    _nonempty(va, fa, "compare (mesh)")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    sa, sfa = _surface_samples(va, fa, int(samples), rng, "compare (mesh)")
    na = _unit_face_normals(va, fa)

    def sub(a, b):
        if progress is None:
            return None
        return lambda fr, msg: progress(a + (b - a) * fr, msg)

    if isinstance(reference, PointCloud):
        pc = np.asarray(reference.points, np.float64)
        if len(pc) == 0:
            raise DatasetError("compare (reference): the cloud has no points")
        kind = "cloud"
        ref_pts = pc
        report(progress, cancel, 0.0, "distance to the cloud")
        tree = cKDTree(pc)
        d_ab, idx = tree.query(sa, workers=-1)
        max_ab = max(float(d_ab.max()), float(tree.query(va[np.unique(fa)], workers=-1)[0].max()))
        d2_ba, f_ba, _ = TriangleBvh(va, fa).query(pc, sub(0.3, 1.0), cancel)
        d_ba = np.sqrt(d2_ba)
        max_ba = float(d_ba.max())
        nc = None
        if reference.normals is not None:
            pn = np.asarray(reference.normals, np.float64)
            pn = pn / np.maximum(np.linalg.norm(pn, axis=1, keepdims=True), 1e-300)
            nc = _mean_abs_dot(np.concatenate([na[sfa], na[f_ba]]), np.concatenate([pn[idx], pn]))
        n_ref_samples = len(pc)
    else:
        vb, fb = _mesh_arrays(reference, "compare (reference)")
        _nonempty(vb, fb, "compare (reference)")
        kind = "mesh"
        ref_pts = vb[np.unique(fb)]
        sb, sfb = _surface_samples(vb, fb, int(samples), rng, "compare (reference)")
        nb = _unit_face_normals(vb, fb)
        bvh_a, bvh_b = TriangleBvh(va, fa), TriangleBvh(vb, fb)
        d2_ab, f_ab, _ = bvh_b.query(sa, sub(0.0, 0.4), cancel)
        d2_ba, f_ba, _ = bvh_a.query(sb, sub(0.4, 0.8), cancel)
        d_ab, d_ba = np.sqrt(d2_ab), np.sqrt(d2_ba)
        vert_ab = bvh_b.query(va[np.unique(fa)], sub(0.8, 0.9), cancel)[0]
        vert_ba = bvh_a.query(ref_pts, sub(0.9, 1.0), cancel)[0]
        max_ab = math.sqrt(max(float(d2_ab.max()), float(vert_ab.max())))
        max_ba = math.sqrt(max(float(d2_ba.max()), float(vert_ba.max())))
        nc = _mean_abs_dot(np.concatenate([na[sfa], nb[sfb]]), np.concatenate([nb[f_ab], na[f_ba]]))
        n_ref_samples = len(sb)
    diag = float(np.linalg.norm(ref_pts.max(axis=0) - ref_pts.min(axis=0)))
    if not diag > 0:
        raise DatasetError("compare (reference): the reference has a zero bounding-box diagonal")
    report(progress, cancel, 1.0, "compare")
    chamfer_abs = 0.5 * (float(d_ab.mean()) + float(d_ba.mean()))
    hausdorff_abs = max(max_ab, max_ba)
    return {
        "chamfer": chamfer_abs / diag,
        "hausdorff": hausdorff_abs / diag,
        "chamfer_abs": chamfer_abs,
        "hausdorff_abs": hausdorff_abs,
        "mean_to_reference": float(d_ab.mean()),
        "mean_from_reference": float(d_ba.mean()),
        "max_to_reference": max_ab,
        "max_from_reference": max_ba,
        "normal_consistency": nc,
        "diagonal": diag,
        "samples": int(samples),
        "reference_samples": int(n_ref_samples),
        "reference": kind,
    }

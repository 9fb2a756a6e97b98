"""Quadric error edge collapse (Garland and Heckbert 1997), with boundary quadrics and optional
attribute-aware quadrics (Garland and Heckbert 1998; Hoppe 1999).

:func:`qem_arrays` simplifies (V, F) arrays and returns a :class:`QemResult` (vertices, faces, the input
vertex kept at each output vertex, optimised attributes, and optionally the record of the collapses);
:func:`simplify_qem` wraps it for a :class:`~splatview.algorithms.core.datasets.TriangleMesh`.

The algorithm:

* **Quadrics.** Each face adds its area times the squared distance to its plane to each of its three
  vertices' quadrics; each boundary edge adds a plane through the edge perpendicular to its face, weighted
  by ``boundary_weight`` times the edge's squared length, to both ends (so the boundary keeps its course).
  With attributes (a per-vertex vector scaled to length units by ``attribute_weight``) every vertex is a
  point of R^(3+k) and each face's quadric measures the squared distance to the triangle's affine hull
  there (the generalised quadric of Garland and Heckbert 1998): the attributes are optimised together with
  the position.
* **Placement.** ``"optimal"``: the minimiser of the summed quadric (a 3x3, or (3+k)x(3+k), linear system);
  where that is ill-conditioned, or lands more than :data:`MAX_MOVE` edge lengths from the edge's midpoint,
  the best point of the edge (the quadric's minimum on the segment, which includes the endpoints and
  midpoint). ``"endpoint"``: the better endpoint (a half-edge collapse; every output vertex is an input
  vertex, unmoved).
* **Queue.** Every edge's cost in an indexed 8-ary min-heap (keys beside the edge ids); a collapse
  recomputes only the edges around the kept vertex and moves them in place (no stale duplicates). Vertex ->
  face and vertex -> edge lists live in flat buffers with slack (the kept vertex's new list is appended,
  the buffer compacted when full); the loop allocates nothing and runs in chunks of collapses between
  progress reports.
* **Checks.** A collapse is refused when it would change the topology (the link condition: the two ends'
  common neighbours are exactly the vertices opposite the edge; an interior edge joining two boundary
  vertices, a tetrahedron and a lone triangle are refused) and when a face around it would turn by more
  than :data:`MAX_NORMAL_TURN` degrees or become a sliver (quality below :data:`MIN_QUALITY` and worse than
  before). A refused edge leaves the queue until a collapse next to it recomputes it. Edges on a vertex of
  a non-manifold edge (more than two faces, duplicate faces included) are never collapsed.
* **Stop** at the face target (each collapse removes the one or two faces on the edge; with one face to go
  a boundary edge is looked for, so an open mesh meets the count exactly unless every boundary collapse is
  refused, and a closed mesh, whose face count stays even, ends one below an odd target), when the queue is
  empty; with ``max_error`` collapses whose error exceeds it are skipped.

A closed manifold input keeps its Euler characteristic and stays manifold. Degenerate input faces (a
repeated vertex) are dropped, vertices on no face do not appear in the output.

The record (``record=True``) lists each collapse as (kept, removed) input vertex indices: replaying it on
the input faces (replacing ``removed`` by ``kept`` everywhere and dropping faces that repeat a vertex)
gives ``vertex_map[result.faces]``, face for face in the same order.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from splatview.algorithms.core.datasets import DatasetError, TriangleMesh
from splatview.algorithms.core.progress import CancelToken, ProgressFn, report
from splatview.algorithms.mesh import _qem as _k
from splatview.algorithms.mesh.common import carry_attributes, mesh_arrays, result_mesh, target_face_count

__all__ = ["QemResult", "qem_arrays", "simplify_qem", "PLACEMENTS", "MAX_NORMAL_TURN", "MIN_QUALITY", "MAX_MOVE",
           "MAX_ATTRIBUTES"]

#: vertex placements of :func:`qem_arrays`
PLACEMENTS = ("optimal", "endpoint")
#: a collapse may turn no face's normal by more than this (degrees)
MAX_NORMAL_TURN = 78.0
#: a changed face must keep at least this quality (4 sqrt(3) area / sum of squared edges: 1 equilateral),
#: or not get worse
MIN_QUALITY = 0.05
#: an optimal placement farther than this many edge lengths from the edge's midpoint falls back to the edge
MAX_MOVE = 1.0
#: at most this many attribute columns
MAX_ATTRIBUTES = 16
_DET_EPS = 1e-10                  # relative determinant below which the optimal placement is ill-conditioned
_CHUNK = 50_000                   # collapses between two progress reports (about 50 ms)


@dataclass(frozen=True)
class QemResult:
    """What :func:`qem_arrays` returns.

    Attributes
    ----------
    vertices : (K, 3) float64
    faces : (L, 3) int64
        Into ``vertices``, in the order of the input faces they come from.
    vertex_map : (K,) int64
        The input vertex kept at each output vertex (ascending).
    attributes : (K, k) float64 or None
        The optimised attributes (in their input units) when attributes were given.
    collapses : (C, 2) int64 or None
        With ``record``: (kept, removed) input vertex indices of each collapse, in order.
    positions : (C, 3) float64 or None
        With ``record``: the kept vertex's position after each collapse.
    """

    vertices: np.ndarray
    faces: np.ndarray
    vertex_map: np.ndarray
    attributes: np.ndarray | None = None
    collapses: np.ndarray | None = None
    positions: np.ndarray | None = None


def _finite_nonneg(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise DatasetError(f"qem: {name} must be a number, got {value!r}") from None
    if not (np.isfinite(v) and v >= 0):
        raise DatasetError(f"qem: {name} must be a finite number >= 0, got {value!r}")
    return v


def _attribute_matrix(attributes, weight, n: int) -> np.ndarray | None:
    if attributes is None:
        return None
    try:
        a = np.asarray(attributes, np.float64)
    except (TypeError, ValueError):
        raise DatasetError("qem: attributes must be a numeric array") from None
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2 or a.shape[0] != n:
        raise DatasetError(f"qem: attributes must have shape ({n}, k), got {a.shape}")
    if a.shape[1] == 0:
        return None
    if a.shape[1] > MAX_ATTRIBUTES:
        raise DatasetError(f"qem: at most {MAX_ATTRIBUTES} attribute columns, got {a.shape[1]}")
    if not np.isfinite(a).all():
        raise DatasetError("qem: attributes must be finite")
    try:
        w = np.broadcast_to(np.asarray(weight, np.float64), (a.shape[1],))
    except (TypeError, ValueError):
        raise DatasetError(f"qem: attribute_weight must be a number or one per column ({a.shape[1]}), "
                           f"got {weight!r}") from None
    if not (np.isfinite(w).all() and (w >= 0).all()):
        raise DatasetError(f"qem: attribute_weight must be finite and >= 0, got {weight!r}")
    return a, w.copy()


def qem_arrays(vertices, triangles, *, target: float | None = None, faces: int | None = None,
               max_error: float | None = None, attributes=None, attribute_weight=1.0,
               boundary_weight: float = 10.0, placement: str = "optimal", record: bool = False,
               progress: ProgressFn | None = None, cancel: CancelToken | None = None) -> QemResult:
    """Simplify a triangle mesh by quadric-error edge collapses (see the module docstring).

    Parameters
    ----------
    vertices : (N, 3) float array
    triangles : (M, 3) int array
    target : float, optional
        Fraction of the (non-degenerate) input faces to keep, in (0, 1].
    faces : int, optional
        Face count to reach instead. Neither: half, or with ``max_error`` alone as far as the error allows.
    max_error : float, optional
        Skip collapses whose error exceeds this: the root of the quadric error over the summed plane
        weights, a distance (RMS distance to the merged region's planes, boundary planes included).
    attributes : (N, k) float array, optional
        Per-vertex attributes optimised with the positions (k <= :data:`MAX_ATTRIBUTES`).
    attribute_weight : float or (k,) float array
        Scale taking the attributes to length units (0: attributes ride along without affecting the cost).
    boundary_weight : float
        Weight of the boundary planes (>= 0; 0: none).
    placement : {"optimal", "endpoint"}
        Where the kept vertex goes (:data:`PLACEMENTS`).
    record : bool
        Return the collapses and positions.
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    QemResult
    """
    v, f = mesh_arrays((vertices, triangles), who="qem")
    n = len(v)
    if placement not in PLACEMENTS:
        raise DatasetError(f"qem: placement must be one of {', '.join(PLACEMENTS)}, got {placement!r}")
    bw = _finite_nonneg("boundary_weight", boundary_weight)
    maxerr = None if max_error is None else _finite_nonneg("max_error", max_error)
    attr = _attribute_matrix(attributes, attribute_weight, n)
    if 3 * len(f) >= 2**31 - 2048 or n >= 2**31:
        raise DatasetError(f"qem: at most {(2**31 - 2048) // 3} faces and 2^31 vertices, got {len(f)} faces")
    good = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 2] != f[:, 0])
    m = int(good.sum())
    if m == 0:
        raise DatasetError("qem: the mesh has no faces with three distinct vertices")
    if maxerr is not None and target is None and faces is None:
        goal = 0
    else:
        goal = target_face_count(m, target=target, faces=faces, who="qem")
    report(progress, cancel, 0.0, "quadrics")

    cols = v.T.copy()                                  # (column reductions: much faster than axis=0 on (N, 3))
    center = np.array([0.5 * (c.min() + c.max()) for c in cols])   # quadrics about the box centre: less cancellation
    active = None if attr is None else attr[1] > 0      # columns with weight 0 ride along (carried)
    if attr is None or not active.any():
        X = v - center
    else:
        X = np.concatenate([v - center, attr[0][:, active] * attr[1][active]], axis=1)
    F = f.astype(np.int32)
    falive = good.copy()
    fstart, fcount, frefs, ends, efaces, eface, estart, ecount, erefs, flags = _k.build(F, falive, n)
    Q = _k.quadrics(X, F, falive, ends, efaces, eface, bw)
    ne = len(ends)
    hkey = np.empty(ne)
    heap = np.empty(ne, np.int32)
    hpos = np.empty(ne, np.int32)
    optimal = placement == "optimal"
    hsize = _k.init_queue(Q, X, ends, flags, optimal, _DET_EPS, MAX_MOVE, hkey, heap, hpos)
    st = np.zeros(9, np.int64)
    st[_k.ST_FACES], st[_k.ST_TARGET], st[_k.ST_HSIZE] = m, goal, hsize
    st[_k.ST_FEND], st[_k.ST_EEND] = fstart[-1] + fcount[-1] if n else 0, estart[-1] + ecount[-1] if n else 0
    st[_k.ST_RECORD], st[_k.ST_OPTIMAL] = int(bool(record)), int(optimal)
    prm = np.array([-1.0 if maxerr is None else maxerr * maxerr, np.cos(np.radians(MAX_NORMAL_TURN)),
                    MIN_QUALITY, _DET_EPS, MAX_MOVE])
    valive = np.ones(n, bool)
    mark = np.full(n, -1, np.int64)
    mark2 = np.full(n, -1, np.int64)
    rec_pair = np.empty((n if record else 0, 2), np.int64)
    rec_pos = np.empty((n if record else 0, 3), np.float64)
    span = max(m - goal, 1)
    while True:
        report(progress, cancel, 0.05 + 0.9 * (m - st[_k.ST_FACES]) / span, "collapsing edges")
        before = st[_k.ST_DONE]
        frefs, erefs = _k.collapse_chunk(X, Q, F, falive, fstart, fcount, frefs, ends, estart, ecount, erefs,
                                         flags, valive, hkey, heap, hpos, mark, mark2, st, prm,
                                         rec_pair, rec_pos, _CHUNK)
        if st[_k.ST_DONE] - before < _CHUNK:
            break
    report(progress, cancel, 0.97, "output")
    out_f = F[falive]
    used = np.zeros(n, bool)
    used[out_f.ravel()] = True
    vmap = np.flatnonzero(used)
    remap = np.full(n, -1, np.int64)
    remap[vmap] = np.arange(len(vmap))
    attrs = None
    if attr is not None:
        attrs = attr[0][vmap]
        if active.any():
            attrs[:, active] = X[vmap, 3:] / attr[1][active]
    k = int(st[_k.ST_DONE])
    res = QemResult(X[vmap, :3] + center, remap[out_f], vmap, attrs,
                    rec_pair[:k].copy() if record else None, rec_pos[:k] + center if record else None)
    report(progress, cancel, 1.0, "done")
    return res


def _named_attributes(mesh: TriangleMesh, names, weight) -> tuple[list, np.ndarray | None, np.ndarray | None]:
    """(name, columns, dtype) per requested attribute, the stacked matrix and per-column weights."""
    if isinstance(names, str):
        names = (names,)
    try:
        names = tuple(names)
    except TypeError:
        raise DatasetError(f"simplify_qem: attributes must be names, got {names!r}") from None
    if not names:
        return [], None, None
    p = np.asarray(mesh.points, np.float64)
    diag = float(np.linalg.norm(p.max(axis=0) - p.min(axis=0))) if len(p) else 1.0
    wv = _finite_nonneg("attribute_weight", weight)
    cols, weights, spec = [], [], []
    for name in names:
        if name == "normals":
            a = mesh.normals
        elif name == "colors":
            a = mesh.colors
        else:
            a = mesh.point_data.get(name) if isinstance(name, str) else None
        if a is None:
            have = ", ".join(["normals"] * (mesh.normals is not None) + ["colors"] * (mesh.colors is not None)
                             + list(mesh.point_data))
            raise DatasetError(f"simplify_qem: the mesh has no point attribute {name!r} (it has: {have or 'none'})")
        a = np.asarray(a)
        a2 = a.reshape(len(a), -1).astype(np.float64)
        rng = float(a2.max() - a2.min()) if a2.size else 0.0
        scale = wv * diag / rng if rng > 0 else 0.0
        spec.append((name, a2.shape[1], a.dtype, a.shape))
        cols.append(a2)
        weights.extend([scale] * a2.shape[1])
    return spec, np.concatenate(cols, axis=1), np.asarray(weights)


def simplify_qem(mesh: TriangleMesh, target: float | None = None, faces: int | None = None,
                 max_error: float | None = None, attributes=(), attribute_weight: float = 1.0,
                 boundary_weight: float = 10.0, placement: str = "optimal",
                 progress: ProgressFn | None = None, cancel: CancelToken | None = None) -> TriangleMesh:
    """Quadric edge-collapse simplification of a mesh, its point attributes kept.

    Attributes named in ``attributes`` are optimised with the positions (attribute-aware quadrics): each is
    scaled so that its range over the input counts as ``attribute_weight`` times the bounding-box diagonal.
    The other point attributes and colors are those of the input vertex kept at each output vertex.

    Parameters
    ----------
    mesh : TriangleMesh
    target : float, optional
        Fraction of the faces to keep, in (0, 1].
    faces : int, optional
        Face count to reach instead.
    max_error : float, optional
        Error bound (a distance; see :func:`qem_arrays`).
    attributes : sequence of str
        Names of point_data arrays, ``"normals"`` or ``"colors"`` to make the quadrics attribute-aware.
    attribute_weight : float
        Weight of those attributes (>= 0).
    boundary_weight : float
        Weight of the boundary planes.
    placement : {"optimal", "endpoint"}
        Where the kept vertex goes.
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    TriangleMesh
        With vertex normals recomputed when the input had normals (normals as an attribute: the optimised
        ones, normalised).
    """
    if not isinstance(mesh, TriangleMesh):
        raise DatasetError(f"simplify_qem: expected a TriangleMesh, got {type(mesh).__name__}")
    v, f = mesh_arrays(mesh, who="simplify_qem")
    spec, amat, aw = _named_attributes(mesh, attributes, attribute_weight)
    res = qem_arrays(v, f, target=target, faces=faces, max_error=max_error, attributes=amat, attribute_weight=aw
                     if aw is not None else 1.0, boundary_weight=boundary_weight, placement=placement,
                     progress=progress, cancel=cancel)
    carried = carry_attributes(mesh, res.vertex_map)
    out = result_mesh(mesh, res.vertices, res.faces, attributes=carried)
    if not spec:
        return out
    pd = dict(out.point_data)
    colors, normals = out.colors, out.normals
    col = 0
    for name, width, dtype, shape in spec:
        vals = res.attributes[:, col:col + width]
        col += width
        if name == "normals":
            length = np.linalg.norm(vals, axis=1, keepdims=True)
            normals = np.divide(vals, length, out=np.zeros_like(vals), where=length > 0).astype(np.float32)
            continue
        if np.issubdtype(dtype, np.integer):
            info = np.iinfo(dtype)
            vals = np.clip(np.rint(vals), info.min, info.max)
        elif np.issubdtype(dtype, np.bool_):
            vals = vals > 0.5
        vals = vals.astype(dtype).reshape((len(vals),) + tuple(shape[1:]))
        if name == "colors":
            colors = vals
        else:
            pd[name] = vals
    return TriangleMesh(out.points, out.faces, normals=normals, colors=colors, point_data=pd,
                        cell_data=out.cell_data)

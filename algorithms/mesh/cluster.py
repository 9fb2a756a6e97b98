"""Vertex clustering (Rossignac and Borrel 1993) and floating-cell clustering (Low and Tan 1997): the
vertices are grouped into clusters, each cluster becomes one output vertex, and a triangle survives when
its three corners fall in three different clusters.

**Importance.** Each vertex gets a weight from its incident area and its curvature,

    w = A (1 + K (k_n + k_g)),

with ``A`` a third of the area of its faces, ``k_n = 1 - |sum A_f n_f| / sum A_f`` the spread of its face
normals (0 where flat, 0.29 on a right-angled crease, 0.42 at a cube corner) and ``k_g = |2 pi - sum of
its corner angles| / pi`` (clipped to 2) its angle defect, a discrete Gaussian curvature (0.5 at a cube
corner; a boundary vertex, whose angles sum to about pi, counts 1, so boundaries weigh like sharp
corners, as Rossignac and Borrel favour them). ``K`` is :data:`FEATURE_WEIGHT`. Both terms are sums
over the face corners: one numba pass over the faces (the corner angles from a rational arctangent
accurate to 1e-5 rad). Rossignac and Borrel weigh a vertex by its longest incident edge and the largest
angle between its incident edges, which needs every pair of edges around each vertex; the terms here
likewise rank corners above creases above flat parts, and boundaries high.

**Uniform clustering** (:func:`cluster_arrays`): a grid of cubic cells of edge ``cell`` (or ``divisions``
cells along the longest side of the bounding box; default: the diagonal / 64) anchored at the box's
minimum corner; one output vertex per occupied cell, placed at the importance-weighted mean of the
cell's vertices (a cell whose weights are all zero takes the plain mean). The mean lies in the cell, so
every input vertex is within one cell diagonal of its representative. With ``placement="quadric"`` the
vertex is instead the point of least quadric error (Lindstrom 2000: the area-weighted plane quadrics of
the faces around the cell, each face counted once per distinct cell of its corners), found by a truncated
pseudo-inverse around the mean (eigenvalues below :data:`QUADRIC_RCOND` times the largest dropped, so
flat cells keep the mean in the plane's directions; cells with no area keep the mean) and clamped to the
cell: corners and creases of flat-sided shapes exactly, and a lower mean distance to the input, for
about 1.5 times the time.

**Floating cells** (:func:`floating_cluster_arrays`): the vertices in order of decreasing importance;
each vertex not yet claimed becomes a cluster centre and claims every unclaimed vertex within
``radius`` (ball queries on a grid of cell ``radius``, in a numba pass). The representative is the
centre vertex itself, so the output vertices are a subset of the input (attributes are copied, not
blended) and every input vertex lies within ``radius`` of its representative.

In both, triangles whose corners fall into fewer than three clusters are dropped, and of triangles over
the same three clusters (either orientation) only the first is kept. A cluster whose triangles all
degenerate stays as an isolated output vertex (a collapsed small part). Vertices that no face uses take
no part: their label is -1.

Input handling: non-finite vertices, out-of-range indices, no faces, a cell or radius that is not a
finite number > 0, ``divisions`` not an integer in [1, :data:`MAX_DIVISIONS`], both ``cell`` and
``divisions``, or a cell or radius so small that the grid would have more than :data:`MAX_DIVISIONS`
cells along an axis: a :class:`DatasetError`.
"""
from __future__ import annotations

import numpy as np

from splatview.algorithms.core.datasets import DatasetError, TriangleMesh
from splatview.algorithms.core.progress import CancelToken, ProgressFn, report
from splatview.algorithms.core.validate import integer, positive_number
from splatview.algorithms.mesh import _cluster as _k
from splatview.algorithms.mesh.common import mesh_arrays, result_mesh

__all__ = ["cluster_arrays", "floating_cluster_arrays", "vertex_cluster", "floating_cluster", "vertex_importance",
           "FEATURE_WEIGHT", "DEFAULT_DIVISIONS", "MAX_DIVISIONS", "PLACEMENTS", "QUADRIC_RCOND"]

#: weight of the curvature terms against the area in the importance
FEATURE_WEIGHT = 10.0
#: without ``cell`` or ``divisions`` the cell edge is the bounding-box diagonal over this
DEFAULT_DIVISIONS = 64
#: at most this many cells along an axis (integer cell keys stay exact)
MAX_DIVISIONS = 1 << 20
#: representatives of uniform clustering: the importance-weighted mean, or the quadric-optimal point
PLACEMENTS = ("mean", "quadric")
#: quadric placement drops the directions whose eigenvalue is below this times the largest
QUADRIC_RCOND = 1e-3
_CHUNK = 1 << 16          # floating-cell centres tried between two progress reports


def vertex_importance(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The clustering weight of each vertex: incident area times one plus :data:`FEATURE_WEIGHT` times its
    curvature (normal spread plus angle defect), as the module describes.

    Parameters
    ----------
    vertices : (N, 3) float array
    faces : (M, 3) int array

    Returns
    -------
    (N,) float64
        >= 0; zero for vertices on no face of positive area.
    """
    v = np.ascontiguousarray(vertices, np.float64)
    f = np.ascontiguousarray(faces, np.int64)
    return _k.importance(v, f, FEATURE_WEIGHT)[0]


# ----------------------------------------------------------------------------- shared steps


def _dims(ext: np.ndarray, cell: float, who: str, what: str) -> np.ndarray:
    """Cells along each axis of a grid of edge ``cell`` over a box of extent ``ext``, checked."""
    dims_f = np.floor(ext / cell) + 1.0
    if dims_f.max() > MAX_DIVISIONS:
        raise DatasetError(f"{who}: {what} {cell:g} is too small for this mesh: it would make "
                           f"{dims_f.max():.3g} cells along an axis (at most {MAX_DIVISIONS})")
    return dims_f.astype(np.int64)


def _blend(source: TriangleMesh, labels: np.ndarray, weights: np.ndarray, k: int) -> dict:
    """Point attributes and colors as weighted means over each cluster (integers rounded)."""
    sel = labels >= 0
    lab = labels[sel]
    w = weights[sel]
    wsum = np.bincount(lab, w, minlength=k)
    wsum[wsum <= 0] = 1.0

    def mean(a):
        a = np.asarray(a)
        flat = a[sel].reshape(len(lab), -1).astype(np.float64)
        out = np.empty((k, flat.shape[1]))
        for j in range(flat.shape[1]):
            out[:, j] = np.bincount(lab, w * flat[:, j], minlength=k) / wsum
        out = out.reshape((k,) + a.shape[1:])
        if np.issubdtype(a.dtype, np.integer) or a.dtype == bool:
            return np.rint(out).astype(a.dtype)
        return out.astype(a.dtype)

    pd = {name: mean(a) for name, a in source.point_data.items()}
    colors = None if source.colors is None else mean(source.colors)
    return {"point_data": pd, "colors": colors}


def _carry(source: TriangleMesh, index: np.ndarray) -> dict:
    pd = {name: np.asarray(a)[index] for name, a in source.point_data.items()}
    colors = None if source.colors is None else np.asarray(source.colors)[index]
    return {"point_data": pd, "colors": colors}


# ----------------------------------------------------------------------------- uniform grid


def _uniform(vertices, faces, cell, divisions, placement, progress, cancel):
    who = "vertex clustering"
    v, f = mesh_arrays((vertices, faces), who=who)
    if placement not in PLACEMENTS:
        raise DatasetError(f"{who}: placement must be one of {', '.join(PLACEMENTS)}, got {placement!r}")
    if cell is not None and divisions is not None:
        raise DatasetError(f"{who}: give a cell size or a number of divisions, not both")
    if cell is not None:
        size = positive_number(f"{who}: cell", cell)
    elif divisions is not None:
        d = integer(f"{who}: divisions", divisions, lo=1, hi=MAX_DIVISIONS)
    report(progress, cancel, 0.0, "importance")
    v = np.ascontiguousarray(v)
    f = np.ascontiguousarray(f)
    w, used = _k.importance(v, f, FEATURE_WEIGHT)
    p = v[used]
    lo, hi = p.min(axis=0), p.max(axis=0)
    ext = hi - lo
    if cell is None:
        if divisions is None:
            size = float(np.linalg.norm(ext)) / DEFAULT_DIVISIONS
        else:
            size = float(ext.max()) / d * (1.0 + 1e-12)         # the far side falls in cell d - 1
        if size <= 0:                                           # every vertex at one point
            size = 1.0
    dims = _dims(ext, size, who, "the cell")
    report(progress, cancel, 0.3, "cells")
    labels, k, sums = _k.grid_cluster(v, used, w, lo, size, dims)
    wsum = sums[:, 3]
    flat = wsum <= 0                                    # all weights zero: the plain mean
    out = sums[:, :3] / np.where(flat, 1.0, wsum)[:, None]
    weights = w
    if flat.any():
        out[flat] = sums[flat, 4:7] / sums[flat, 7:8]
        weights = np.where(flat[labels] & used, 1.0, w)
    if placement == "quadric":
        report(progress, cancel, 0.5, "quadrics")
        box = np.empty((k, 3))
        box[labels[used]] = np.clip(np.floor((p - lo) / size), 0, dims - 1)
        out = _k.quadric_points(_k.cluster_quadrics(v, f, labels, k), out, lo + box * size, size, QUADRIC_RCOND)
    report(progress, cancel, 0.7, "triangles")
    nf = _k.cluster_faces(labels, f)
    report(progress, cancel, 1.0, "done")
    return out, nf, labels, weights


def cluster_arrays(vertices: np.ndarray, faces: np.ndarray, *, cell: float | None = None,
                   divisions: int | None = None, placement: str = "mean", progress: ProgressFn | None = None,
                   cancel: CancelToken | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Uniform-grid vertex clustering (Rossignac and Borrel): one importance-weighted vertex per occupied
    cell, the triangles over three distinct cells.

    Parameters
    ----------
    vertices : (N, 3) float array
    faces : (M, 3) int array
    cell : float, optional
        Edge of the cubic cells (> 0).
    divisions : int, optional
        Cells along the longest side of the bounding box, in [1, :data:`MAX_DIVISIONS`] (not with
        ``cell``). Neither: the cell edge is the bounding-box diagonal / :data:`DEFAULT_DIVISIONS`.
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    vertices : (K, 3) float64
        One per occupied cell (cells holding a vertex of some face), in the order of each cell's first vertex.
    faces : (L, 3) int64
        Into the output vertices; no repeated index, no two over the same three vertices.
    labels : (N,) int64
        The output vertex of each input vertex; -1 for vertices no face uses.
    """
    out, nf, labels, _ = _uniform(vertices, faces, cell, divisions, placement, progress, cancel)
    return out, nf, labels


def vertex_cluster(mesh: TriangleMesh, cell: float | None = None, divisions: int | None = None, *,
                   placement: str = "mean", progress: ProgressFn | None = None,
                   cancel: CancelToken | None = None) -> TriangleMesh:
    """:func:`cluster_arrays` on a mesh; point attributes and colors are blended with the clustering weights.

    Parameters
    ----------
    mesh : TriangleMesh
        The input (or a (vertices, faces) pair).
    cell : float, optional
        Edge of the cubic cells.
    divisions : int, optional
        Cells along the longest side (not with ``cell``).
    placement : {"mean", "quadric"}
        The representative of a cell (see :func:`cluster_arrays`); attributes are blended with the
        clustering weights either way.
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    TriangleMesh
        The clustered mesh; cell attributes are not carried.
    """
    v, f = mesh_arrays(mesh, who="vertex clustering")
    out, nf, labels, weights = _uniform(v, f, cell, divisions, placement, progress, cancel)
    attrs = _blend(mesh, labels, weights, len(out)) if isinstance(mesh, TriangleMesh) else None
    return result_mesh(mesh if isinstance(mesh, TriangleMesh) else None, out, nf, attributes=attrs)


# ----------------------------------------------------------------------------- floating cells


def _floating(vertices, faces, radius, progress, cancel):
    who = "floating-cell clustering"
    v, f = mesh_arrays((vertices, faces), who=who)
    r = positive_number(f"{who}: radius", radius)
    n = len(v)
    report(progress, cancel, 0.0, "importance")
    w, used = _k.importance(np.ascontiguousarray(v), np.ascontiguousarray(f), FEATURE_WEIGHT)
    ids = np.flatnonzero(used)
    p = np.ascontiguousarray(v[ids])
    lo = p.min(axis=0)
    dims = _dims(p.max(axis=0) - lo, r, who, "the radius")
    report(progress, cancel, 0.05, "cells")
    ijk, tkeys, tvals, bits, starts, by_cell = _k.bin_points(p, lo, r, dims)
    rank = np.empty(len(p), np.int64)                       # position of each used vertex in cell order
    rank[by_cell] = np.arange(len(p))
    visit = rank[np.argsort(-w[ids], kind="stable")]         # decreasing importance, ties by index
    ps = np.ascontiguousarray(p[by_cell])
    ijk = np.ascontiguousarray(ijk[by_cell])
    lab_sorted = np.full(len(p), -1, np.int64)
    centres = np.empty(len(p), np.int64)
    k = 0
    for start in range(0, len(p), _CHUNK):
        report(progress, cancel, 0.1 + 0.8 * start / len(p), "floating cells")
        k = _k.floating_pass(ps, visit, start, min(start + _CHUNK, len(p)), ijk, dims, tkeys, tvals, bits, starts,
                             r * r, lab_sorted, centres, k)
    lab_used = np.empty(len(p), np.int64)
    lab_used[by_cell] = lab_sorted
    centres = ids[by_cell[centres[:k]]]
    labels = np.full(n, -1, np.int64)
    labels[ids] = lab_used
    report(progress, cancel, 0.9, "triangles")
    nf = _k.cluster_faces(labels, np.ascontiguousarray(f))
    report(progress, cancel, 1.0, "done")
    return v[centres], nf, labels, centres


def floating_cluster_arrays(vertices: np.ndarray, faces: np.ndarray, *, radius: float,
                            progress: ProgressFn | None = None,
                            cancel: CancelToken | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Floating-cell clustering (Low and Tan): centres taken in order of decreasing importance, each
    claiming the unclaimed vertices within ``radius``; the centres are the output vertices.

    Parameters
    ----------
    vertices : (N, 3) float array
    faces : (M, 3) int array
    radius : float
        Radius of the cells (> 0).
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    vertices : (K, 3) float64
        The centres (input vertices), in the order they were chosen (decreasing importance).
    faces : (L, 3) int64
        Into the output vertices; no repeated index, no two over the same three vertices.
    labels : (N,) int64
        The output vertex of each input vertex; -1 for vertices no face uses.
    """
    out, nf, labels, _ = _floating(vertices, faces, radius, progress, cancel)
    return out, nf, labels


def floating_cluster(mesh: TriangleMesh, radius: float, *, progress: ProgressFn | None = None,
                     cancel: CancelToken | None = None) -> TriangleMesh:
    """:func:`floating_cluster_arrays` on a mesh; point attributes and colors are those of the centres.

    Parameters
    ----------
    mesh : TriangleMesh
        The input (or a (vertices, faces) pair).
    radius : float
        Radius of the cells (> 0).
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    TriangleMesh
        The clustered mesh, its vertices a subset of the input's; cell attributes are not carried.
    """
    v, f = mesh_arrays(mesh, who="floating-cell clustering")
    out, nf, _, centres = _floating(v, f, radius, progress, cancel)
    attrs = _carry(mesh, centres) if isinstance(mesh, TriangleMesh) else None
    return result_mesh(mesh if isinstance(mesh, TriangleMesh) else None, out, nf, attributes=attrs)

"""What the mesh operations share: the checked arrays of a mesh, face and vertex normals, the edge table
with its face counts, vertex rings, feature edges, and carrying point attributes (and colors) from the
input onto a result through an index map or blending weights.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from splatview.algorithms.core.datasets import DatasetError, TriangleMesh

__all__ = ["mesh_arrays", "face_normals", "vertex_normals", "EdgeTable", "edge_table", "vertex_rings",
           "vertex_faces", "boundary_vertices", "dihedral_angles", "feature_edges", "compact",
           "carry_attributes", "result_mesh", "target_face_count", "barycentric_weights"]


def mesh_arrays(source, *, who: str = "mesh", min_faces: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """The float64 vertices and int64 faces of a mesh, checked.

    Parameters
    ----------
    source : TriangleMesh or (vertices, faces)
        The mesh.
    who : str
        The operation, as error messages name it.
    min_faces : int
        Fewest faces the operation can use.

    Returns
    -------
    vertices : (N, 3) float64
    faces : (M, 3) int64
        Every index in [0, N).
    """
    if isinstance(source, TriangleMesh):
        return np.asarray(source.points, np.float64), np.asarray(source.faces, np.int64)
    if not (isinstance(source, tuple | list) and len(source) == 2):
        raise DatasetError(f"{who}: expected a TriangleMesh or a (vertices, faces) pair, got {type(source).__name__}")
    try:
        v = np.asarray(source[0], np.float64)
        f = np.asarray(source[1])
    except (TypeError, ValueError):
        raise DatasetError(f"{who}: vertices and faces must be numeric arrays") from None
    if v.ndim != 2 or v.shape[1] != 3:
        raise DatasetError(f"{who}: expected vertices of shape (N, 3), got {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3:
        raise DatasetError(f"{who}: expected faces of shape (M, 3), got {f.shape}")
    if f.size and not np.issubdtype(f.dtype, np.integer):
        if not np.isfinite(f).all() or (f != np.round(f)).any():
            raise DatasetError(f"{who}: face indices must be integers")
    f = f.astype(np.int64)
    if not np.isfinite(v).all():
        bad = int(np.flatnonzero(~np.isfinite(v).all(axis=1))[0])
        raise DatasetError(f"{who}: vertex {bad} has a non-finite coordinate")
    if f.size and (int(f.min()) < 0 or int(f.max()) >= len(v)):
        raise DatasetError(f"{who}: face indices must lie in [0, {len(v)}); found {int(f.min())}..{int(f.max())}")
    if len(f) < min_faces:
        raise DatasetError(f"{who}: need at least {min_faces} face{'s' if min_faces != 1 else ''}, got {len(f)}")
    return v, f


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit face normals (right-handed corner order) and face areas.

    Parameters
    ----------
    vertices : (N, 3) float array
    faces : (M, 3) int array

    Returns
    -------
    normals : (M, 3) float64
        Zero for degenerate faces.
    areas : (M,) float64
    """
    v = np.asarray(vertices, np.float64)
    f = np.asarray(faces, np.int64)
    c = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    twice = np.linalg.norm(c, axis=1)
    n = np.divide(c, twice[:, None], out=np.zeros_like(c), where=twice[:, None] > 0)
    return n, 0.5 * twice


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted average of the incident faces' normals, normalised.

    Parameters
    ----------
    vertices : (N, 3) float array
    faces : (M, 3) int array

    Returns
    -------
    (N, 3) float64
        Unit vectors; zero for vertices on no face of positive area.
    """
    v = np.asarray(vertices, np.float64)
    f = np.asarray(faces, np.int64)
    c = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])   # area-weighted (twice the area)
    acc = np.zeros_like(v)
    for k in range(3):
        np.add.at(acc, f[:, k], c)
    length = np.linalg.norm(acc, axis=1)
    return np.divide(acc, length[:, None], out=np.zeros_like(acc), where=length[:, None] > 0)


@dataclass(frozen=True)
class EdgeTable:
    """The distinct edges of a triangle mesh and how faces use them.

    Attributes
    ----------
    edges : (E, 2) int64
        Each edge once as (low, high), sorted lexicographically.
    face_edges : (M, 3) int64
        ``face_edges[f, c]`` is the edge from corner c to corner (c + 1) % 3 of face f.
    face_count : (E,) int64
        Faces on each edge: 1 on the boundary, 2 inside a manifold, more where non-manifold.
    """

    edges: np.ndarray
    face_edges: np.ndarray
    face_count: np.ndarray

    @property
    def boundary(self) -> np.ndarray:
        """Mask of boundary edges (one face)."""
        return self.face_count == 1

    @property
    def nonmanifold(self) -> np.ndarray:
        """Mask of edges on more than two faces."""
        return self.face_count > 2


def edge_table(faces: np.ndarray, n_vertices: int) -> EdgeTable:
    """Build the :class:`EdgeTable` of triangles over ``n_vertices`` vertices.

    Parameters
    ----------
    faces : (M, 3) int array
    n_vertices : int

    Returns
    -------
    EdgeTable
    """
    f = np.asarray(faces, np.int64)
    m = len(f)
    a = f.ravel()
    b = f[:, [1, 2, 0]].ravel()
    key = np.minimum(a, b) * np.int64(n_vertices) + np.maximum(a, b)
    uniq, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
    edges = np.stack([uniq // n_vertices, uniq % n_vertices], axis=1)
    return EdgeTable(edges, inv.reshape(m, 3).astype(np.int64), cnt.astype(np.int64))


def vertex_rings(faces: np.ndarray, n_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    """Each vertex's distinct edge neighbours, in compressed rows.

    Parameters
    ----------
    faces : (M, 3) int array
    n_vertices : int

    Returns
    -------
    offsets : (N + 1,) int64
    neighbours : (offsets[-1],) int64
        The neighbours of vertex i are ``neighbours[offsets[i]:offsets[i + 1]]``, ascending.
    """
    e = edge_table(faces, n_vertices).edges
    both = np.concatenate([e, e[:, ::-1]])
    order = np.lexsort((both[:, 1], both[:, 0]))
    both = both[order]
    offsets = np.zeros(n_vertices + 1, np.int64)
    np.cumsum(np.bincount(both[:, 0], minlength=n_vertices), out=offsets[1:])
    return offsets, both[:, 1].copy()


def vertex_faces(faces: np.ndarray, n_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    """The faces around each vertex, in compressed rows.

    Parameters
    ----------
    faces : (M, 3) int array
    n_vertices : int

    Returns
    -------
    offsets : (N + 1,) int64
    face_ids : (3M,) int64
        The faces on vertex i are ``face_ids[offsets[i]:offsets[i + 1]]``, ascending.
    """
    f = np.asarray(faces, np.int64)
    corner_vertex = f.ravel()
    order = np.argsort(corner_vertex, kind="stable")
    offsets = np.zeros(n_vertices + 1, np.int64)
    np.cumsum(np.bincount(corner_vertex, minlength=n_vertices), out=offsets[1:])
    return offsets, order // 3


def boundary_vertices(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """Vertices on a boundary edge.

    Parameters
    ----------
    faces : (M, 3) int array
    n_vertices : int

    Returns
    -------
    (N,) bool
    """
    t = edge_table(faces, n_vertices)
    mask = np.zeros(n_vertices, bool)
    mask[t.edges[t.boundary].ravel()] = True
    return mask


def dihedral_angles(vertices: np.ndarray, faces: np.ndarray, table: EdgeTable | None = None) -> np.ndarray:
    """The angle between the normals of the two faces on each edge, in degrees (0 = flat).

    Parameters
    ----------
    vertices : (N, 3) float array
    faces : (M, 3) int array
    table : EdgeTable, optional
        Reused when given.

    Returns
    -------
    (E,) float64
        Per row of ``table.edges``; NaN on boundary and non-manifold edges.
    """
    f = np.asarray(faces, np.int64)
    t = table or edge_table(f, len(vertices))
    n, _ = face_normals(vertices, f)
    fe = t.face_edges.ravel()
    fid = np.repeat(np.arange(len(f)), 3)
    order = np.argsort(fe, kind="stable")
    fe, fid = fe[order], fid[order]
    first = np.searchsorted(fe, np.arange(len(t.edges)))
    out = np.full(len(t.edges), np.nan)
    two = t.face_count == 2
    f0 = fid[first[two]]
    f1 = fid[first[two] + 1]
    out[two] = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", n[f0], n[f1]), -1.0, 1.0)))
    return out


def feature_edges(vertices: np.ndarray, faces: np.ndarray, angle: float = 30.0,
                  table: EdgeTable | None = None) -> np.ndarray:
    """Edges to keep sharp: a dihedral angle above ``angle`` degrees, the boundary, and non-manifold edges.

    Parameters
    ----------
    vertices : (N, 3) float array
    faces : (M, 3) int array
    angle : float
        Dihedral threshold in degrees.
    table : EdgeTable, optional
        Reused when given.

    Returns
    -------
    (E,) bool
        Per row of ``table.edges``.
    """
    t = table or edge_table(faces, len(vertices))
    d = dihedral_angles(vertices, faces, t)
    return (t.face_count != 2) | (d > float(angle))


def compact(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Drop the vertices no face uses.

    Parameters
    ----------
    vertices : (N, 3) array
    faces : (M, 3) int array

    Returns
    -------
    vertices : (K, 3) array
    faces : (M, 3) int64
        Renumbered.
    kept : (K,) int64
        The input vertex of each output vertex (ascending).
    """
    f = np.asarray(faces, np.int64)
    used = np.zeros(len(vertices), bool)
    used[f.ravel()] = True
    kept = np.flatnonzero(used)
    remap = np.full(len(vertices), -1, np.int64)
    remap[kept] = np.arange(len(kept))
    return np.asarray(vertices)[kept], remap[f], kept


def carry_attributes(source: TriangleMesh, index: np.ndarray | None = None,
                     weights: np.ndarray | None = None) -> dict:
    """The input mesh's point attributes and colors on the vertices of a result.

    With ``index`` of shape (K,) each output vertex copies input vertex ``index[k]`` (a subset or a vertex
    map); with ``index`` and ``weights`` of shape (K, m) it takes the weighted sum over m input vertices
    (weights of each row sum to 1: barycentric, subdivision stencils, cluster means). Integer attributes
    are blended and rounded; colors are blended in float and cast back.

    Parameters
    ----------
    source : TriangleMesh
        The input.
    index : (K,) or (K, m) int array, optional
        Input vertices of each output vertex (None: the same vertices).
    weights : (K, m) float array, optional
        Blending weights.

    Returns
    -------
    dict
        ``{"point_data": {...}, "colors": array or None}``, ready for :func:`result_mesh`.
    """
    def take(a):
        if index is None:
            return a
        if weights is None:
            return a[index]
        w = np.asarray(weights, np.float64)
        vals = a[np.asarray(index, np.int64)].astype(np.float64)      # (K, m[, C])
        blended = np.einsum("km,km...->k...", w, vals)
        if np.issubdtype(a.dtype, np.integer) or a.dtype == bool:
            return np.rint(blended).astype(a.dtype)
        return blended.astype(a.dtype)

    pd = {name: take(np.asarray(a)) for name, a in source.point_data.items()}
    colors = None if source.colors is None else take(np.asarray(source.colors))
    return {"point_data": pd, "colors": colors}


def result_mesh(source: TriangleMesh | None, vertices: np.ndarray, faces: np.ndarray, *,
                attributes: dict | None = None, point_data=None, cell_data=None) -> TriangleMesh:
    """The TriangleMesh of an operation's arrays: attributes from :func:`carry_attributes` (or given), vertex
    normals recomputed when the input had normals.

    Parameters
    ----------
    source : TriangleMesh or None
        The input (decides whether normals are stored).
    vertices : (K, 3) array
    faces : (L, 3) int array
    attributes : dict, optional
        The output of :func:`carry_attributes`.
    point_data, cell_data : mapping, optional
        Extra attributes (point_data is merged over the carried ones).

    Returns
    -------
    TriangleMesh
    """
    v = np.asarray(vertices, np.float64)
    f = np.asarray(faces, np.int64).reshape(-1, 3)
    pd = dict((attributes or {}).get("point_data", {}))
    pd.update(point_data or {})
    colors = (attributes or {}).get("colors")
    normals = None
    if source is not None and source.normals is not None and len(f):
        normals = vertex_normals(v, f)
    return TriangleMesh(v.astype(np.float32), f.astype(np.int32), normals=normals, colors=colors,
                        point_data=pd, cell_data=cell_data)


def target_face_count(n_faces: int, *, target: float | None = None, faces: int | None = None,
                      who: str = "simplify") -> int:
    """The face count a simplification aims for, from a fraction or a count (exactly one may be given;
    neither means half).

    Parameters
    ----------
    n_faces : int
        Faces of the input.
    target : float, optional
        Fraction of the input's faces, in (0, 1].
    faces : int, optional
        Face count, in [1, n_faces].
    who : str
        The operation, as error messages name it.

    Returns
    -------
    int
    """
    if target is not None and faces is not None:
        raise DatasetError(f"{who}: give a target fraction or a face count, not both")
    if faces is not None:
        try:
            k = int(faces)
        except (TypeError, ValueError):
            raise DatasetError(f"{who}: the face count must be an integer, got {faces!r}") from None
        if k != faces or k < 1:
            raise DatasetError(f"{who}: the face count must be a positive integer, got {faces!r}")
        return min(k, n_faces)
    t = 0.5 if target is None else target
    try:
        t = float(t)
    except (TypeError, ValueError):
        raise DatasetError(f"{who}: the target fraction must be a number, got {target!r}") from None
    if not (0.0 < t <= 1.0):
        raise DatasetError(f"{who}: the target fraction must lie in (0, 1], got {target!r}")
    return max(1, int(round(t * n_faces)))


def barycentric_weights(points: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Barycentric weights of points in their triangles, clipped to the triangle and normalised; a degenerate
    triangle gives all weight to its nearest corner.

    Parameters
    ----------
    points : (K, 3) float array
        E.g. closest points on the triangles.
    a, b, c : (K, 3) float arrays
        The corners of each point's triangle.

    Returns
    -------
    (K, 3) float64
        Non-negative, each row summing to 1.
    """
    p = np.asarray(points, np.float64)
    v0, v1, v2 = b - a, c - a, p - a
    d00 = np.einsum("ij,ij->i", v0, v0)
    d01 = np.einsum("ij,ij->i", v0, v1)
    d11 = np.einsum("ij,ij->i", v1, v1)
    d20 = np.einsum("ij,ij->i", v2, v0)
    d21 = np.einsum("ij,ij->i", v2, v1)
    den = d00 * d11 - d01 * d01
    scale = np.maximum(d00 * d11, 1e-300)
    ok = den > 1e-12 * scale
    safe = np.where(ok, den, 1.0)
    wv = (d11 * d20 - d01 * d21) / safe
    ww = (d00 * d21 - d01 * d20) / safe
    w = np.stack([1.0 - wv - ww, wv, ww], axis=1)
    w = np.clip(w, 0.0, None)
    w /= np.maximum(w.sum(axis=1, keepdims=True), 1e-300)
    if not ok.all():
        bad = np.flatnonzero(~ok)
        d = np.stack([np.linalg.norm(p[bad] - q[bad], axis=1) for q in (a, b, c)], axis=1)
        w[bad] = 0.0
        w[bad, np.argmin(d, axis=1)] = 1.0
    return w

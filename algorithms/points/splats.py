"""Splat attributes for point-based rendering: radii from k nearest neighbours and PCA normals.

``knn_radii`` gives each point the distance to its k-th nearest neighbour (times ``scale``) — with
k ≈ 8 the discs overlap enough to close the surface without excessive blur. ``pca_normals`` fits a
plane to the k nearest neighbours (smallest eigenvector of the covariance) and orients normals
toward a viewpoint or away from the centroid. The reconstruction family brings consistent
(MST-propagated) orientation; this is the simple estimate the renderer needs.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..core.cells import face_edges
from ..core.datasets import DatasetError, PointCloud, TriangleMesh
from ..core.progress import CancelToken, ProgressFn, report
from ..core.validate import integer, point_array, positive_number, vector

__all__ = ["knn_radii", "pca_normals", "normals_and_radii", "splat_attributes", "mesh_vertex_radii", "edge_radii"]

_CHUNK_NEIGHBOURS = 4_000_000   # neighbour rows per KD-tree query chunk: bounds memory and cancel latency


def _chunk(k: int) -> int:
    return max(1024, _CHUNK_NEIGHBOURS // (k + 1))


def _check_points(points) -> np.ndarray:
    return point_array("points", points, finite=True)


def _check_k(k, n: int) -> int:
    k = integer("k", k, lo=1)
    if k > 256:
        raise DatasetError(f"k = {k} is too large (at most 256 neighbours)")
    return int(min(k, max(n - 1, 1)))


def knn_radii(points, k: int = 8, scale: float = 1.0, *, tree: cKDTree | None = None,
              progress: ProgressFn | None = None, cancel: CancelToken | None = None) -> np.ndarray:
    """Radius per point: ``scale`` × distance to the k-th nearest neighbour.

    Duplicated points (zero distance) get the median radius so that no splat vanishes (0.05 when every
    point coincides).

    Parameters
    ----------
    points : (N, 3) array
        Finite coordinates.
    k : int
        Neighbour rank, 1..256 (capped at N - 1).
    scale : float
        Factor > 0.
    tree : scipy.spatial.cKDTree, optional
        A tree over ``points`` to reuse.
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    (N,) float32
    """
    p = _check_points(points)
    n = len(p)
    scale = positive_number("knn_radii: scale", scale)
    if n == 0:
        return np.zeros(0, np.float32)
    if n == 1:
        return np.ones(1, np.float32) * float(scale)
    k = _check_k(k, n)
    tree = tree or cKDTree(p)
    out = np.empty(n, np.float32)
    step = _chunk(k)
    for s in range(0, n, step):
        report(progress, cancel, s / n, "splat radii")
        d, _ = tree.query(p[s:s + step], k=k + 1, workers=-1)
        out[s:s + step] = d[:, -1]
    pos = out[out > 0]
    fill = np.median(pos) if pos.size else 0.05   # all points coincide: 1/20 of the unit box the app frames
    out[out <= 0] = fill
    return out * np.float32(scale)


def pca_normals(points, k: int = 10, *, viewpoint=None, tree: cKDTree | None = None,
                progress: ProgressFn | None = None, cancel: CancelToken | None = None) -> np.ndarray:
    """Unit normals from the smallest principal axis of each k-neighbourhood.

    Orientation: toward ``viewpoint`` when given, else away from the cloud's centroid.

    Parameters
    ----------
    points : (N, 3) array
        Finite coordinates, N >= 3.
    k : int
        Neighbours per fit, 1..256 (at least 3).
    viewpoint : (3,) floats, optional
        Normals are flipped to face it.
    tree : scipy.spatial.cKDTree, optional
        A tree over ``points`` to reuse.
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    (N, 3) float32
    """
    p = _check_points(points)
    n = len(p)
    if n < 3:
        raise DatasetError(f"pca_normals: need at least 3 points, got {n}")
    k = max(_check_k(k, n), min(3, n - 1))
    if viewpoint is not None:
        viewpoint = vector("pca_normals: viewpoint", viewpoint)
    tree = tree or cKDTree(p)
    normals = np.empty((n, 3), np.float32)
    step = _chunk(k)
    for s in range(0, n, step):
        report(progress, cancel, s / n, "normals")
        _, idx = tree.query(p[s:s + step], k=k + 1, workers=-1)
        normals[s:s + step] = _pca_normal(p, idx)
    return _orient(normals, p, viewpoint)


def _pca_normal(p: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Smallest principal axis of each neighbourhood ``p[idx[m]]`` (m, k+1)."""
    nb = p[idx]                                        # (m, k+1, 3)
    nb = nb - nb.mean(axis=1, keepdims=True)
    cov = np.matmul(nb.transpose(0, 2, 1), nb)         # (m, 3, 3)
    _, vec = np.linalg.eigh(cov)                       # ascending eigenvalues
    return vec[:, :, 0]


def _orient(normals: np.ndarray, p: np.ndarray, viewpoint=None) -> np.ndarray:
    ref = np.asarray(viewpoint, np.float64)[None, :] - p if viewpoint is not None else p - p.mean(axis=0)
    flip = np.einsum("ij,ij->i", normals, ref) < 0
    normals[flip] *= -1
    return normals


def normals_and_radii(points, k_normals: int = 10, k_radii: int = 8, *, progress: ProgressFn | None = None,
                      cancel: CancelToken | None = None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`pca_normals` and :func:`knn_radii` (scale 1) from one KD-tree query per point.

    Parameters
    ----------
    points : (N, 3) array
        Finite coordinates, N >= 3.
    k_normals, k_radii : int
        Neighbours for the normal fit and the radius rank.
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    normals : (N, 3) float32
        Oriented away from the centroid.
    radii : (N,) float32
    """
    p = _check_points(points)
    n = len(p)
    if n < 3:
        raise DatasetError(f"normals_and_radii: need at least 3 points, got {n}")
    kn = max(_check_k(k_normals, n), min(3, n - 1))
    kr = _check_k(k_radii, n)
    k = max(kn, kr)
    tree = cKDTree(p)
    normals = np.empty((n, 3), np.float32)
    radii = np.empty(n, np.float32)
    step = _chunk(k)
    for s in range(0, n, step):
        report(progress, cancel, s / n, "normals and radii")
        d, idx = tree.query(p[s:s + step], k=k + 1, workers=-1)
        normals[s:s + step] = _pca_normal(p, idx[:, : kn + 1])
        radii[s:s + step] = d[:, kr]
    pos = radii[radii > 0]
    radii[radii <= 0] = np.median(pos) if pos.size else 0.05
    return _orient(normals, p), radii


def mesh_vertex_radii(mesh: TriangleMesh, factor: float = 0.65) -> np.ndarray:
    """Splat radius per mesh vertex: ``factor`` × its longest incident edge (0 for unreferenced vertices).

    0.65 exceeds the circumradius of an equilateral triangle (edge / √3 ≈ 0.577 edge), so the discs of a
    well-shaped mesh's vertices cover every triangle, while overhanging the silhouette far less than
    radii from the k-th neighbour.

    Parameters
    ----------
    mesh : TriangleMesh
    factor : float
        Factor > 0.

    Returns
    -------
    (N,) float32
    """
    return edge_radii(mesh.points, mesh.faces, positive_number("mesh_vertex_radii: factor", factor))


def edge_radii(points: np.ndarray, faces: np.ndarray, factor: float = 0.65) -> np.ndarray:
    """``factor`` × the longest edge incident to each vertex (the array-level half of
    :func:`mesh_vertex_radii`).

    Parameters
    ----------
    points : (N, 3) array
    faces : (M, 3) int array
    factor : float
        Factor > 0.

    Returns
    -------
    (N,) float32
        0 for vertices no face uses.
    """
    factor = positive_number("edge_radii: factor", factor)
    v = np.asarray(points, np.float64)
    e = face_edges(faces)
    length = np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1)
    out = np.zeros(len(v))
    np.maximum.at(out, e[:, 0], length)
    np.maximum.at(out, e[:, 1], length)
    return (out * factor).astype(np.float32)


def splat_attributes(ds, k: int = 8, *, progress: ProgressFn | None = None,
                     cancel: CancelToken | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(positions, normals, radii, index) to splat a PointCloud or a mesh's vertices.

    Stored normals and radii are kept; missing ones are estimated (mesh normals from its faces, mesh
    radii from :func:`mesh_vertex_radii`, cloud radii from :func:`knn_radii`).
    ``index`` maps each splat to its source point (a mesh's unreferenced vertices are left out).

    Parameters
    ----------
    ds : PointCloud or TriangleMesh
    k : int
        Neighbour rank for estimated cloud radii.
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    positions : (S, 3) float32
    normals : (S, 3) float32
    radii : (S,) float32
    index : (S,) int64
        Source point of each splat.
    """
    if isinstance(ds, TriangleMesh):
        pos = ds.points
        used = np.zeros(len(pos), bool)
        used[ds.faces.reshape(-1)] = True
        nrm = ds.vertex_normals()
        index = np.flatnonzero(used)
        rad = mesh_vertex_radii(ds)[index]
        pos, nrm = pos[index], nrm[index]
    elif isinstance(ds, PointCloud):
        pos, nrm, rad = ds.points, ds.normals, ds.radii
        index = np.arange(len(pos))
    else:
        raise DatasetError(f"cannot splat a {type(ds).__name__}")
    if nrm is None and rad is None and len(pos) >= 3:
        nrm, rad = normals_and_radii(pos, 10, k, progress=progress, cancel=cancel)   # one query for both
    tree = cKDTree(pos) if (rad is None or nrm is None) and len(pos) > 1 else None
    if nrm is None:
        nrm = pca_normals(pos, tree=tree, progress=progress, cancel=cancel) if len(pos) >= 3 else \
            np.tile(np.float32([0, 0, 1]), (len(pos), 1))
    else:
        bad = ~(np.linalg.norm(nrm, axis=1) > 1e-12)       # zero-length normals: estimate those
        if bad.any() and len(pos) >= 3:
            nrm = nrm.copy()
            nrm[bad] = pca_normals(pos, tree=tree or cKDTree(pos), progress=progress, cancel=cancel)[bad]
    if rad is None:
        rad = knn_radii(pos, k=k, tree=tree, progress=progress, cancel=cancel)
    return pos, nrm, rad, index

"""Splat attributes for point-based rendering: radii from k nearest neighbours and PCA normals.

``knn_radii`` gives each point the distance to its k-th nearest neighbour (times ``scale``) — with
k ≈ 8 the discs overlap enough to close the surface without excessive blur. ``pca_normals`` (from
:mod:`.normals`, the one PCA implementation, re-exported here) fits a plane to the k nearest neighbours
and orients normals toward a viewpoint or away from the centroid; ``normals_and_radii`` gets both from one
neighbour query. Consistent (MST-propagated) orientation is :func:`.normals.orient_normals_mst`.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..core.cells import face_edges
from ..core.datasets import DatasetError, PointCloud, TriangleMesh
from ..core.progress import CancelToken, ProgressFn
from ..core.validate import point_array, positive_number
from .normals import check_k, fit_planes, knn_chunks, orient_towards, pca_normals

__all__ = ["knn_radii", "pca_normals", "normals_and_radii", "splat_attributes", "mesh_vertex_radii", "edge_radii"]


def _check_points(points) -> np.ndarray:
    return point_array("points", points, finite=True)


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
    k = check_k(k, n)
    tree = tree or cKDTree(p)
    out = np.empty(n, np.float32)
    for rows, d, _ in knn_chunks(tree, p, k, progress=progress, cancel=cancel, message="splat radii"):
        out[rows] = d[:, -1]
    pos = out[out > 0]
    fill = np.median(pos) if pos.size else 0.05   # all points coincide: 1/20 of the unit box the app frames
    out[out <= 0] = fill
    return out * np.float32(scale)


def normals_and_radii(points, k_normals: int = 10, k_radii: int = 8, *, progress: ProgressFn | None = None,
                      cancel: CancelToken | None = None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`~.normals.pca_normals` and :func:`knn_radii` (scale 1) from one KD-tree query per point.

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
    kn = check_k(k_normals, n, lo=3, who="k")
    kr = check_k(k_radii, n, who="k")
    tree = cKDTree(p)
    normals = np.empty((n, 3))
    radii = np.empty(n, np.float32)
    for rows, d, idx in knn_chunks(tree, p, max(kn, kr), progress=progress, cancel=cancel,
                                   message="normals and radii"):
        normals[rows] = fit_planes(p, idx[:, : kn + 1])[1]
        radii[rows] = d[:, kr]
    pos = radii[radii > 0]
    radii[radii <= 0] = np.median(pos) if pos.size else 0.05
    return orient_towards(normals, p).astype(np.float32), radii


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

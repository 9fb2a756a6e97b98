"""Normals of a cloud for the reconstruction methods: PCA tangent planes oriented consistently along a
minimum spanning tree (Hoppe et al. 1992; the machinery is :mod:`splatview.algorithms.points.normals`, the
same that splat rendering uses).

:func:`estimate_normals` is the Dataset wrapper of ``splatview normals``; :func:`ensure_normals` is what every
method that needs normals calls: the cloud's own normals when it has them (a file's normals are used when
present), else estimated and MST-oriented ones.
"""
from __future__ import annotations

import numpy as np

from splatview.algorithms.core.datasets import Dataset, DatasetError, PointCloud, TriangleMesh
from splatview.algorithms.core.progress import CancelToken, ProgressFn
from splatview.algorithms.core.validate import point_array, vector
from splatview.algorithms.points.normals import (
    ORIENT_MODES,
    estimate_normals_arrays,
    orient_normals_mst,
    orient_towards,
    pca_tangent_planes,
)

__all__ = ["estimate_normals", "ensure_normals"]


def _raw(source, normals, who: str) -> tuple[np.ndarray, np.ndarray | None]:
    """Points (checked finite, N >= 3) and the given or stored normals (unchecked lengths)."""
    if isinstance(source, Dataset):
        if not isinstance(source, (PointCloud, TriangleMesh)):
            raise DatasetError(f"{who}: needs a point cloud or a triangle mesh, got {type(source).__name__}")
        pts = np.asarray(source.points, np.float64)
        if normals is None:
            normals = source.normals
    else:
        pts = point_array(f"{who}: points", source)
    if not np.isfinite(pts).all():
        raise DatasetError(f"{who}: point {int(np.flatnonzero(~np.isfinite(pts).all(axis=1))[0])} has a "
                           "non-finite coordinate")
    if len(pts) < 3:
        raise DatasetError(f"{who}: need at least 3 points, got {len(pts)}")
    if normals is None:
        return pts, None
    nrm = np.asarray(normals, np.float64)
    if nrm.shape != pts.shape:
        raise DatasetError(f"{who}: expected normals of shape {pts.shape}, got {nrm.shape}")
    if not np.isfinite(nrm).all():
        raise DatasetError(f"{who}: normal {int(np.flatnonzero(~np.isfinite(nrm).all(axis=1))[0])} is not finite")
    return pts, nrm


def _complete(p: np.ndarray, given: np.ndarray, k: int, progress, cancel) -> np.ndarray:
    """Unit normals: the given ones, with zero-length ones replaced by MST-oriented estimates turned (per
    orientation component) to agree with the given normals around them."""
    length = np.linalg.norm(given, axis=1)
    ok = length > 1e-12
    out = np.zeros_like(given)
    out[ok] = given[ok] / length[ok, None]
    if ok.all():
        return out
    est, _, comp = estimate_normals_arrays(p, k, orient="mst", progress=progress, cancel=cancel)
    agree = np.bincount(comp[ok], np.einsum("ij,ij->i", est[ok], out[ok]), comp.max() + 1)
    est[agree[comp] < 0] *= -1
    out[~ok] = est[~ok]
    return out


def ensure_normals(ds_or_points, normals=None, *, k: int = 10, progress: ProgressFn | None = None,
                   cancel: CancelToken | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The points and unit normals a method needs: the cloud's own (or the given) normals when present,
    else PCA normals from ``k`` neighbours oriented along a minimum spanning tree (outward per component).
    Zero-length stored normals are replaced by estimates that agree with their neighbours'.

    Parameters
    ----------
    ds_or_points : PointCloud, TriangleMesh or (N, 3) array
        The samples (a mesh gives its vertices and its stored vertex normals, else the area-weighted normals
        of its faces), N >= 3.
    normals : (N, 3) array, optional
        Normals for an array input (override the dataset's).
    k : int
        Neighbours of the estimate, 1..256 (at least 3).
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    points : (N, 3) float64
    normals : (N, 3) float64
        Unit vectors.
    """
    if normals is None and isinstance(ds_or_points, TriangleMesh) and ds_or_points.normals is None \
            and ds_or_points.n_faces:
        normals = ds_or_points.vertex_normals()        # a mesh's faces orient its vertices
    p, given = _raw(ds_or_points, normals, "normals")
    if given is not None:
        return p, _complete(p, given, k, progress, cancel)
    est, _, _ = estimate_normals_arrays(p, k, orient="mst", progress=progress, cancel=cancel)
    return p, est


def estimate_normals(ds, k: int = 10, *, radius: float | None = None, orient: str | None = None,
                     viewpoint=None, keep_existing: bool = True, progress: ProgressFn | None = None,
                     cancel: CancelToken | None = None) -> PointCloud:
    """A copy of the cloud with PCA normals and their flatness.

    Parameters
    ----------
    ds : PointCloud or TriangleMesh
        The samples (a mesh gives its vertices; colors and point attributes are carried over), N >= 3.
    k : int
        Neighbours of each fit and of the orientation graph, 1..256 (at least 3).
    radius : float, optional
        Fixed-radius neighbourhoods instead of the k nearest (> 0).
    orient : {"mst", "centroid", "viewpoint", "none"}, optional
        ``"mst"``: consistent along a minimum spanning tree, each component outward (toward ``viewpoint``
        when one is given); ``"centroid"``: each away from the centroid; ``"viewpoint"``: each toward
        ``viewpoint``; ``"none"``: unoriented. None (default) is ``"mst"`` for estimated normals and leaves
        kept normals as they are; an explicit value re-orients kept normals too.
    viewpoint : (3,) floats, optional
    keep_existing : bool
        Keep the normals the cloud already has (zero-length ones are estimated); False replaces them.
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    PointCloud
        With unit ``normals`` and point attributes ``flatness`` (N,) float32 (``1 − 3·λ0/(λ0+λ1+λ2)`` of the
        neighbourhood covariance; 1 = flat) and ``normal_component`` (N,) int32 (the connected component of
        the MST orientation; 0 everywhere when it did not run).
    """
    who = "normals"
    if not isinstance(ds, (PointCloud, TriangleMesh)):
        raise DatasetError(f"{who}: needs a point cloud or a triangle mesh, got {type(ds).__name__}")
    if orient is not None and orient not in ORIENT_MODES:
        raise DatasetError(f"{who}: orient must be one of {', '.join(ORIENT_MODES)}, got {orient!r}")
    if viewpoint is not None:
        viewpoint = vector(f"{who}: viewpoint", viewpoint)
    if orient == "viewpoint" and viewpoint is None:
        raise DatasetError(f"{who}: orient='viewpoint' needs a viewpoint")
    p, given = _raw(ds, None, who)
    if given is not None and keep_existing:
        nrm = _complete(p, given, k, progress, cancel)
        _, _, flat = pca_tangent_planes(p, k, radius=radius, cancel=cancel)
        comp = np.zeros(len(p), np.int32)
        if orient == "mst":
            nrm, comp = orient_normals_mst(p, nrm, k=k, viewpoint=viewpoint, progress=progress, cancel=cancel)
        elif orient in ("centroid", "viewpoint"):
            orient_towards(nrm, p, viewpoint if orient == "viewpoint" else None)
    else:
        nrm, flat, comp = estimate_normals_arrays(p, k, radius=radius, orient=orient or "mst",
                                                  viewpoint=viewpoint, progress=progress, cancel=cancel)
    pd = {**ds.point_data, "flatness": flat.astype(np.float32), "normal_component": comp.astype(np.int32)}
    if isinstance(ds, PointCloud):
        return ds.replace(normals=nrm, point_data=pd)
    return PointCloud(ds.points, normals=nrm, colors=ds.colors, point_data=pd)

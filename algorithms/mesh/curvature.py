"""Discrete mean and Gaussian curvature of a triangle mesh (Meyer, Desbrun, Schröder and Barr 2003,
"Discrete differential-geometry operators for triangulated 2-manifolds"), as point attributes for
colormapping (Telea, Fig. 8.21b).

* **Mixed area** ``A_i`` of each vertex: per triangle, the Voronoi area of the corner,
  ``(|x_i - x_k|^2 cot theta_j + |x_i - x_j|^2 cot theta_k) / 8``, when the triangle is not obtuse; half
  the triangle's area at an obtuse corner, a quarter at the other two corners of an obtuse triangle. The
  mixed areas tile the surface: they sum to its area.
* **Mean curvature** from the cotangent Laplacian, ``K(x_i) = 1 / (2 A_i) sum_j (cot a_ij + cot b_ij)
  (x_i - x_j)`` (the mean-curvature normal, ``2 H n``): ``H = |K| / 2``, negative where ``K`` points
  against the area-weighted vertex normal. With outward normals a sphere of radius r has ``H = 1 / r``.
* **Gaussian curvature** by the angle defect, ``K_G = (2 pi - sum of the corner angles at i) / A_i``. The
  angle defects of a closed mesh sum to ``2 pi chi`` exactly (discrete Gauss–Bonnet), so
  ``sum(K_G * A) = 2 pi chi`` with ``A`` from :func:`mixed_areas`.

Boundary vertices: there the cotangent sum and the angle defect measure the boundary curve (its geodesic
curvature), not the surface, so both curvatures of a boundary vertex are the mean of those of its interior
ring neighbours (zero when it has none, e.g. a single triangle). Vertices on a non-manifold edge are
treated the same way. Vertices on no face of positive area get zero.
"""
from __future__ import annotations

import numpy as np

from splatview.algorithms.core.datasets import DatasetError, TriangleMesh
from splatview.algorithms.mesh import _smoothing as _k
from splatview.algorithms.mesh.common import edge_table, mesh_arrays

__all__ = ["curvature_arrays", "curvature", "mixed_areas", "cotangent_weights", "corner_cotangents"]


def _corner_geometry(v: np.ndarray, f: np.ndarray):
    """Per face: cotangent of each corner's angle (M, 3), the angle itself (M, 3), the squared length of the
    edge opposite each corner (M, 3) and the face area (M,); degenerate faces get zero cotangents."""
    p0, p1, p2 = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    e0 = p2 - p1            # opposite corner 0
    e1 = p0 - p2            # opposite corner 1
    e2 = p1 - p0            # opposite corner 2
    cross = np.cross(e2, -e1)
    twice = np.linalg.norm(cross, axis=1)
    dots = np.stack([np.einsum("ij,ij->i", e2, -e1),      # at corner 0: (p1 - p0) . (p2 - p0)
                     np.einsum("ij,ij->i", -e2, e0),      # at corner 1: (p0 - p1) . (p2 - p1)
                     np.einsum("ij,ij->i", e1, -e0)], 1)  # at corner 2: (p0 - p2) . (p1 - p2)
    ok = twice > 0
    cot = np.zeros_like(dots)
    cot[ok] = dots[ok] / twice[ok, None]
    ang = np.arctan2(twice[:, None], dots)
    ang[~ok] = 0.0
    sq = np.stack([np.einsum("ij,ij->i", e, e) for e in (e0, e1, e2)], 1)
    return cot, ang, sq, 0.5 * twice, ok, (e0, e1, e2, cross)


def _mixed(f: np.ndarray, n: int, cot, ang, sq, area, ok) -> np.ndarray:
    """Mixed Voronoi areas (N,) from the corner geometry."""
    obtuse = ang > 0.5 * np.pi
    any_obtuse = obtuse.any(axis=1)
    # Voronoi part of corner c: (|edge opposite c+1|^2 cot(c+1) + |edge opposite c+2|^2 cot(c+2)) / 8
    vor = np.empty_like(cot)
    for c in range(3):
        a, b = (c + 1) % 3, (c + 2) % 3
        vor[:, c] = (sq[:, a] * cot[:, a] + sq[:, b] * cot[:, b]) / 8.0
    part = np.where(any_obtuse[:, None], np.where(obtuse, 0.5, 0.25) * area[:, None], vor)
    part[~ok] = 0.0
    return np.bincount(f.ravel(), weights=part.ravel(), minlength=n)


def mixed_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The mixed Voronoi area of each vertex (Meyer et al. 2003); they sum to the surface area.

    Parameters
    ----------
    vertices : (N, 3) float array
    faces : (M, 3) int array

    Returns
    -------
    (N,) float64
        Zero for vertices on no face of positive area.
    """
    v, f = mesh_arrays((vertices, faces), who="mixed_areas")
    cot, ang, sq, area, ok, _ = _corner_geometry(v, f)
    return _mixed(f, len(v), cot, ang, sq, area, ok)


def corner_cotangents(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The cotangent of each corner's angle.

    Parameters
    ----------
    vertices : (N, 3) float64 array
    faces : (M, 3) int64 array
        Indices in range (not checked here).

    Returns
    -------
    (M, 3) float64
        ``[f, c]`` at corner c of face f; zero on degenerate faces.
    """
    return _corner_geometry(np.asarray(vertices, np.float64), np.asarray(faces, np.int64))[0]


def cotangent_weights(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The cotangent weight ``(cot a_ij + cot b_ij) / 2`` of every edge (summed over its faces).

    Parameters
    ----------
    vertices : (N, 3) float array
    faces : (M, 3) int array

    Returns
    -------
    edges : (E, 2) int64
        As :func:`~splatview.algorithms.mesh.common.edge_table` (low, high).
    weights : (E,) float64
        May be negative (opposite angles summing to more than 180 degrees) or zero (degenerate faces).
    """
    v, f = mesh_arrays((vertices, faces), who="cotangent_weights")
    t = edge_table(f, len(v))
    cot, *_ = _corner_geometry(v, f)
    # the edge from corner c to c+1 is opposite corner c+2
    w = np.bincount(t.face_edges.ravel(), weights=0.5 * cot[:, [2, 0, 1]].ravel(), minlength=len(t.edges))
    return t.edges, w


def curvature_arrays(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and Gaussian curvature at each vertex (see the module notes for the discretisation and the
    boundary rule).

    Parameters
    ----------
    vertices : (N, 3) float array
    faces : (M, 3) int array
        M >= 1.

    Returns
    -------
    mean : (N,) float64
        Signed mean curvature: positive where the surface bends away from the vertex normal (a sphere
        with outward normals: ``1 / r``).
    gaussian : (N,) float64
        Angle defect over the mixed area (a sphere: ``1 / r^2``).

    Raises
    ------
    DatasetError
        Non-finite vertices, bad face indices, no faces.
    """
    v, f = mesh_arrays((vertices, faces), who="curvature")
    n = len(v)
    lap, nrm, a, angle_sum = _k.curvature_sums(np.ascontiguousarray(v), np.ascontiguousarray(f))
    has = a > 0
    kn = np.zeros((n, 3))
    kn[has] = lap[has] / (2.0 * a[has, None])
    sign = np.where(np.einsum("ij,ij->i", kn, nrm) < 0, -1.0, 1.0)
    mean = 0.5 * np.linalg.norm(kn, axis=1) * sign
    gauss = np.zeros(n)
    gauss[has] = (2.0 * np.pi - angle_sum[has]) / a[has]
    # edges and the faces on each: one sort of the undirected keys
    lo = np.minimum(f, f[:, [1, 2, 0]]).ravel()
    hi = np.maximum(f, f[:, [1, 2, 0]]).ravel()
    keys = np.sort(lo * n + hi)
    first = np.ones(len(keys), bool)
    first[1:] = keys[1:] != keys[:-1]
    starts = np.flatnonzero(first)
    count = np.diff(np.append(starts, len(keys)))
    if (count != 2).any():
        uk = keys[starts]
        edges = np.stack([uk // n, uk % n], 1)
        rim = np.zeros(n, bool)
        rim[edges[count != 2].ravel()] = True
        mean, gauss = _fill_rim(edges, rim, mean, gauss)
    return mean, gauss


def _fill_rim(edges: np.ndarray, rim: np.ndarray, mean: np.ndarray, gauss: np.ndarray):
    """Replace the values at rim (boundary / non-manifold) vertices by the mean over their interior
    neighbours; rim vertices without one get zero."""
    a, b = edges[:, 0], edges[:, 1]
    src = np.concatenate([a, b])
    dst = np.concatenate([b, a])
    use = rim[dst] & ~rim[src]
    cnt = np.bincount(dst[use], minlength=len(rim))
    out = []
    for val in (mean, gauss):
        s = np.bincount(dst[use], weights=val[src[use]], minlength=len(rim))
        val = val.copy()
        val[rim] = np.divide(s[rim], cnt[rim], out=np.zeros(int(rim.sum())), where=cnt[rim] > 0)
        out.append(val)
    return out[0], out[1]


def curvature(mesh: TriangleMesh) -> TriangleMesh:
    """The mesh with point attributes ``"mean_curvature"`` and ``"gaussian_curvature"`` (float32) added;
    points, faces and the other attributes unchanged.

    Parameters
    ----------
    mesh : TriangleMesh
        At least one face.

    Returns
    -------
    TriangleMesh

    Raises
    ------
    DatasetError
        No faces, or not a TriangleMesh.
    """
    if not isinstance(mesh, TriangleMesh):
        raise DatasetError(f"curvature: expected a TriangleMesh, got {type(mesh).__name__}")
    v, f = mesh_arrays(mesh, who="curvature")
    if len(f) == 0:
        raise DatasetError("curvature: the mesh has no faces")
    mean, gauss = curvature_arrays(v, f)
    return mesh.replace(point_data={**mesh.point_data, "mean_curvature": mean.astype(np.float32),
                                    "gaussian_curvature": gauss.astype(np.float32)})

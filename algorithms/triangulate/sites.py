"""Sites of a triangulation: the result type shared by the 2-D and 3-D Delaunay engines, the checks
every engine runs on its input points, exact-duplicate merging and triangle angles.

A :class:`Triangulation` keeps only distinct vertices: exact duplicates (bit-equal coordinates) are
merged into the first of them, and ``inverse`` maps every input point to its kept twin.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from splatview.algorithms.core.datasets import DatasetError

__all__ = ["Triangulation", "prepare_sites", "merge_duplicates", "triangle_angles"]


@dataclass(frozen=True)
class Triangulation:
    """A simplicial complex covering the convex hull of its (distinct) vertices.

    Attributes
    ----------
    points : ndarray, shape (K, d) float64
        The kept, de-duplicated vertices, in the order of their first occurrence in the input.
    simplices : ndarray, shape (M, d + 1) int32
        Vertex indices into ``points``; triangles counter-clockwise in 2-D, tetrahedra positively
        oriented in 3-D.
    neighbors : ndarray, shape (M, d + 1) int32
        ``neighbors[i, j]`` is the simplex across the facet opposite vertex ``j`` of simplex ``i``; -1 on
        the hull.
    point_index : ndarray, shape (K,) int64
        Input index of each kept vertex.
    inverse : ndarray, shape (N,) int64
        Kept vertex of each input point (a duplicate maps to its twin).
    n_duplicates : int
        Input points merged into an earlier identical point (``N - K``).
    """

    points: np.ndarray
    simplices: np.ndarray
    neighbors: np.ndarray
    point_index: np.ndarray
    inverse: np.ndarray
    n_duplicates: int


def _first_bad_row(p: np.ndarray) -> int:
    return int(np.flatnonzero(~np.isfinite(p).all(axis=1))[0])


def prepare_sites(points, dims: int | None = None, *, name: str = "points") -> tuple[np.ndarray, float | None]:
    """Check and convert input sites to float64 coordinates of the triangulation's dimension.

    Parameters
    ----------
    points : array_like, shape (N, 2) or (N, 3)
        Site coordinates.
    dims : {None, 2, 3}
        2 drops z of (N, 3) input; 3 requires (N, 3) input; None keeps (N, 2) input as it is and turns
        (N, 3) input whose z is constant into (N, 2) (returning that z), otherwise keeps it 3-D.
    name : str
        The argument, as messages name it.

    Returns
    -------
    sites : ndarray, shape (N, 2) or (N, 3) float64
        A new array (never a view of the input).
    z0 : float or None
        The constant z of (N, 3) input reduced to 2-D by ``dims=None``; None otherwise.

    Raises
    ------
    DatasetError
        On a wrong shape, a non-numeric array, a bad ``dims`` or a NaN/inf coordinate (naming its row).
    """
    if dims not in (None, 2, 3):
        raise DatasetError(f"{name}: dims must be None, 2 or 3, got {dims!r}")
    try:
        p = np.array(points, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as exc:
        raise DatasetError(f"{name}: cannot convert to a float64 array ({exc})") from None
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise DatasetError(f"{name}: expected shape (N, 2) or (N, 3), got {p.shape}")
    if p.size and not (np.isfinite(p.min()) and np.isfinite(p.max())):
        raise DatasetError(f"{name}: non-finite coordinate (NaN or inf) at row {_first_bad_row(p)}")
    z0 = None
    if dims == 2:
        p = np.ascontiguousarray(p[:, :2])
    elif dims == 3:
        if p.shape[1] != 3:
            raise DatasetError(f"{name}: dims=3 needs (N, 3) points, got {p.shape}")
    elif p.shape[1] == 3 and len(p) and p[:, 2].min() == p[:, 2].max():
        z0 = float(p[0, 2])
        p = np.ascontiguousarray(p[:, :2])
    return p, z0


def merge_duplicates(points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Merge exactly equal points (bit-equal coordinates; -0.0 equals 0.0).

    Parameters
    ----------
    points : array_like, shape (N, d)
        Coordinates (finite).

    Returns
    -------
    unique : ndarray, shape (K, d) float64
        The distinct points, in the order of their first occurrence.
    point_index : ndarray, shape (K,) int64
        Input index of each kept point (its first occurrence).
    inverse : ndarray, shape (N,) int64
        Kept point of each input point; ``unique[inverse]`` equals the input.
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2:
        raise DatasetError(f"merge_duplicates: expected shape (N, d), got {p.shape}")
    n = len(p)
    if n == 0:
        return p.copy(), np.zeros(0, np.int64), np.zeros(0, np.int64)
    order = np.lexsort(p.T[::-1])          # stable: within a group the lowest input index comes first
    s = p[order]
    start = np.ones(n, bool)
    start[1:] = (s[1:] != s[:-1]).any(axis=1)
    group = np.cumsum(start) - 1           # group of each sorted point
    first = order[start]                   # input index of each group's first occurrence
    rank = np.argsort(first, kind="stable")
    point_index = first[rank].astype(np.int64)
    new_of_group = np.empty(len(first), np.int64)
    new_of_group[rank] = np.arange(len(first))
    inverse = np.empty(n, np.int64)
    inverse[order] = new_of_group[group]
    return p[point_index].copy(), point_index, inverse


def triangle_angles(points, triangles) -> np.ndarray:
    """Interior angles of triangles.

    Parameters
    ----------
    points : array_like, shape (N, 2) or (N, 3)
        Vertex coordinates.
    triangles : array_like, shape (M, 3) int
        Vertex indices.

    Returns
    -------
    ndarray, shape (M, 3) float64
        ``angles[i, j]``: the angle in degrees at vertex ``j`` of triangle ``i`` (0 for a degenerate
        corner); each row sums to 180.
    """
    p = np.asarray(points, dtype=np.float64)
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    if p.shape[1] == 2:
        p = np.column_stack([p, np.zeros(len(p))])
    a, b, c = p[t[:, 0]], p[t[:, 1]], p[t[:, 2]]
    out = np.empty((len(t), 3))
    for j, (o, u, v) in enumerate(((a, b, c), (b, c, a), (c, a, b))):
        e1, e2 = u - o, v - o
        out[:, j] = np.arctan2(np.linalg.norm(np.cross(e1, e2), axis=1), (e1 * e2).sum(axis=1))
    return np.degrees(out)

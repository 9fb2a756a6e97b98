"""What the reconstruction methods share: reading a cloud's arrays, the sampling spacing that their
data-derived defaults come from, the sampling grid of implicit methods and the contour of an implicit
function that is defined only near the data.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from splatview.algorithms.core.datasets import Dataset, DatasetError, TriangleMesh
from splatview.algorithms.core.progress import CancelToken, ProgressFn, report
from splatview.algorithms.core.validate import point_array, positive_number
from splatview.algorithms.extract.contour import marching_cubes

__all__ = ["cloud_arrays", "spacing", "implicit_grid", "contour_implicit", "mesh_from_arrays", "MAX_GRID_POINTS"]

MAX_GRID_POINTS = 200_000_000   # an implicit sampling grid larger than this is refused before allocation


def cloud_arrays(source, normals=None, *, need_normals: bool = False, min_points: int = 4,
                 who: str = "reconstruct") -> tuple[np.ndarray, np.ndarray | None]:
    """The float64 points (and unit normals, when there are any) of a cloud, checked.

    Parameters
    ----------
    source : PointCloud, TriangleMesh or (N, 3) array
        The samples; a mesh gives its vertices (and vertex normals).
    normals : (N, 3) array, optional
        Normals for an array ``source`` (overrides the dataset's).
    need_normals : bool
        Raise when there are none.
    min_points : int
        Fewest points the method can use.
    who : str
        The method, as error messages name it.

    Returns
    -------
    points : (N, 3) float64
    normals : (N, 3) float64 unit vectors, or None
    """
    if isinstance(source, Dataset):
        pts = np.asarray(source.points, np.float64)
        if normals is None:
            normals = getattr(source, "normals", None)
    else:
        pts = point_array(f"{who}: points", source)
    if not np.isfinite(pts).all():
        bad = int(np.flatnonzero(~np.isfinite(pts).all(axis=1))[0])
        raise DatasetError(f"{who}: point {bad} has a non-finite coordinate")
    if len(pts) < min_points:
        raise DatasetError(f"{who}: need at least {min_points} points, got {len(pts)}")
    if normals is None:
        if need_normals:
            raise DatasetError(f"{who}: the cloud has no normals; estimate them first (splatview normals)")
        return pts, None
    nrm = np.asarray(normals, np.float64)
    if nrm.shape != pts.shape:
        raise DatasetError(f"{who}: expected normals of shape {pts.shape}, got {nrm.shape}")
    if not np.isfinite(nrm).all():
        raise DatasetError(f"{who}: normal {int(np.flatnonzero(~np.isfinite(nrm).all(axis=1))[0])} is not finite")
    length = np.linalg.norm(nrm, axis=1)
    if (length < 1e-12).any():
        raise DatasetError(f"{who}: normal {int(np.flatnonzero(length < 1e-12)[0])} has zero length")
    return pts, nrm / length[:, None]


def spacing(points: np.ndarray, k: int = 1, *, sample: int = 20_000, seed: int = 0,
            tree: cKDTree | None = None) -> float:
    """Median distance from a point to its k-th nearest other point: the sampling density that
    grid resolutions, radii and alphas are derived from.

    Parameters
    ----------
    points : (N, 3) array
        The samples (N >= 2).
    k : int
        Neighbour rank (1 = nearest).
    sample : int
        At most this many points are queried (a seeded random subset).
    seed : int
        Seed of the subset.
    tree : scipy.spatial.cKDTree, optional
        A tree over ``points`` to reuse.

    Returns
    -------
    float
        > 0 (duplicated points are skipped; 1.0 when every point coincides).
    """
    p = np.asarray(points, np.float64)
    if len(p) < 2:
        raise DatasetError(f"spacing: need at least 2 points, got {len(p)}")
    k = int(min(max(k, 1), len(p) - 1))
    tree = tree or cKDTree(p)
    q = p if len(p) <= sample else p[np.random.default_rng(seed).choice(len(p), sample, replace=False)]
    d, _ = tree.query(q, k=min(k + 4, len(p)), workers=-1)
    d = d.reshape(len(q), -1)
    pos = np.where(d > 0, d, np.inf)
    pos.sort(axis=1)
    col = pos[:, min(k - 1, pos.shape[1] - 1)]
    col = col[np.isfinite(col)]
    return float(np.median(col)) if col.size else 1.0


def implicit_grid(lo, hi, cell: float, *, pad: int = 3, max_points: int = MAX_GRID_POINTS,
                  who: str = "reconstruct") -> tuple[np.ndarray, float, tuple[int, int, int]]:
    """A uniform sampling grid over the box ``[lo, hi]`` with cubic cells of edge ``cell`` and ``pad``
    extra cells on every side.

    Parameters
    ----------
    lo, hi : (3,) arrays
        The data's bounds.
    cell : float
        Cell edge (> 0).
    pad : int
        Cells added on each side.
    max_points : int
        Refuse grids with more points than this (a clear error instead of a huge allocation).
    who : str
        The method, as error messages name it.

    Returns
    -------
    origin : (3,) float64
        The first grid point.
    cell : float
        The cell edge.
    dims : (nx, ny, nz)
        Grid points per axis (each >= 2).
    """
    cell = positive_number(f"{who}: cell size", cell)
    lo = np.asarray(lo, np.float64)
    hi = np.asarray(hi, np.float64)
    n = np.maximum(np.ceil((hi - lo) / cell).astype(np.int64), 0) + 1 + 2 * pad
    n = np.maximum(n, 2)
    total = float(np.prod(n.astype(np.float64)))
    if total > max_points:
        raise DatasetError(f"{who}: a {n[0]}×{n[1]}×{n[2]} sampling grid ({total:.3g} points) is too large "
                           f"(at most {max_points:.3g}); use a larger cell size")
    origin = lo - pad * cell
    return origin, float(cell), (int(n[0]), int(n[1]), int(n[2]))


def contour_implicit(values: np.ndarray, origin, cell: float, *, valid: np.ndarray | None = None,
                     iso: float = 0.0, progress: ProgressFn | None = None,
                     cancel: CancelToken | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The ``iso`` contour of an implicit function sampled on a uniform grid, by marching cubes, without
    the spurious sheets where the function is undefined: triangles from cells with an invalid corner are
    dropped.

    Parameters
    ----------
    values : (nx, ny, nz) float array
        The function at the grid points (invalid points may hold anything finite).
    origin : (3,) floats
        Position of grid point (0, 0, 0).
    cell : float
        Cell edge.
    valid : (nx, ny, nz) bool array, optional
        Where the function is defined (default: everywhere).
    iso : float
        Contour value.
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    vertices : (V, 3) float64
        Only vertices some kept triangle uses.
    faces : (F, 3) int32
        Oriented with normals towards increasing value (outwards for a signed distance that is
        positive outside).
    """
    v = np.asarray(values)
    if v.ndim != 3:
        raise DatasetError(f"contour_implicit: expected a 3-D array of values, got shape {v.shape}")
    if not np.isfinite(v).all():
        raise DatasetError("contour_implicit: the sampled function has non-finite values; mark them invalid")
    faces, p0, p1, t, cells, _ = marching_cubes(np.asfortranarray(v), iso, progress, cancel)
    nx, ny, nz = v.shape
    if valid is not None:
        ok = np.asarray(valid, bool)
        if ok.shape != v.shape:
            raise DatasetError(f"contour_implicit: expected a valid mask of shape {v.shape}, got {ok.shape}")
        okf = ok.ravel(order="F")
        ci, cj, ck = cells % (nx - 1), (cells // (nx - 1)) % (ny - 1), cells // ((nx - 1) * (ny - 1))
        base = ci + nx * (cj + ny * ck)
        keep = np.ones(len(cells), bool)
        for dz in (0, 1):
            for dy in (0, 1):
                for dx in (0, 1):
                    keep &= okf[base + dx + nx * (dy + ny * dz)]
        faces = faces[keep]
    report(progress, cancel, 1.0, "contour")
    used = np.zeros(len(p0), bool)
    used[faces.ravel()] = True
    remap = np.cumsum(used) - 1
    faces = remap[faces].astype(np.int32)
    p0, p1, t = p0[used], p1[used], t[used].astype(np.float64)

    def ijk(p):
        return np.stack([p % nx, (p // nx) % ny, p // (nx * ny)], axis=1).astype(np.float64)

    pos = ijk(p0) * (1.0 - t)[:, None] + ijk(p1) * t[:, None]
    return np.asarray(origin, np.float64) + pos * float(cell), faces


def mesh_from_arrays(vertices: np.ndarray, faces: np.ndarray, *, point_data=None, cell_data=None,
                     normals=None) -> TriangleMesh:
    """A TriangleMesh of a method's arrays (float64 vertices are stored as float32).

    Parameters
    ----------
    vertices : (V, 3) array
    faces : (F, 3) int array
    point_data, cell_data : mapping, optional
        Attributes.
    normals : (V, 3) array, optional
        Vertex normals.

    Returns
    -------
    TriangleMesh
    """
    return TriangleMesh(np.asarray(vertices, np.float32), np.asarray(faces, np.int32).reshape(-1, 3),
                        normals=normals, point_data=point_data, cell_data=cell_data)

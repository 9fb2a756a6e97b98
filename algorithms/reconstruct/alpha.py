"""Alpha shapes in 2-D and 3-D from the Delaunay complex (Edelsbrunner & Mücke 1994).

2-D: the union of the Delaunay triangles of circumradius below ``alpha`` (the regularized alpha shape) and its
boundary edges, oriented with the kept triangles on their left. ``alpha = inf`` gives the convex hull.

3-D: the alpha complex, with the alpha-complex rule for faces: a tetrahedron is in it when its circumradius
is below ``alpha``; a triangle when it bounds such a tetrahedron, or when its own smallest circumsphere
(the diametral sphere of its circumcircle) is empty (no apex of its two tetrahedra inside) and of radius
below ``alpha``. On a surface sample these lone ("singular") triangles are the surface itself: the
tetrahedra of such a sample have large circumspheres, so the regularized (tetrahedra only) shape that
Open3D returns is mostly holes until alpha is of the order of the shape's thickness.
``alpha = inf`` keeps every tetrahedron and gives the convex hull. With a finite alpha, flat slivers below
alpha (shape quality under ``sliver_quality``, :data:`SLIVER_QUALITY` by default) are not kept as solid: on a
sampled surface they are four nearly coplanar samples, and of their faces only the two on the shorter
diagonal may enter, as lone triangles — otherwise both pairs would stack two layers of the surface.

Boundary extraction (manifold by construction). The complex's triangles ("walls") are seen from the empty
space: each side of a wall that faces an empty tetrahedron or the outside of the hull is a candidate
triangle, oriented with its normal into that empty space (so outward from the kept tetrahedra). Every edge
of a side is paired with the next wall side reached by rotating around the edge through the same empty
space, which makes the sides a closed, oriented 2-manifold once each vertex is given one copy per group of
corners connected by such pairings (vertices duplicated per local sheet where the shape pinches). A lone
triangle has two sides: a breadth-first flood over the pairings, seeded from the layers of largest signed
volume and from hull sides first, keeps one side of each (never crossing round the rim of a hole onto the
far side), layers of which less than :data:`MIN_LAYER_SHARE` survived (the inside of a closed sheet) are
dropped, and so are loose pieces under :data:`SMALL_PIECE` triangles (and 1% of the largest piece). The
kept sides are re-split into vertex fans. Where one vertex fan passes twice through an edge (two wedges
meeting along an edge whose ends are not otherwise pinched; a few dozen edges on a 100k-point bunny), the
triangles on that edge are left out and the vertices re-split (:attr:`AlphaShape.n_dropped`). The output
never has an edge in more than two triangles and is consistently oriented; it may have boundary edges where
lone triangles end (holes in a sheet that alpha does not close).

Suggested alpha: :func:`suggest_alpha` is :data:`ALPHA_FACTOR` = 5 median nearest-neighbour spacings
(common.spacing) for 3-D points and :data:`ALPHA_FACTOR_2D` = 5 for 2-D sites: on a uniform random
sampling the largest empty circles are 3–4 spacings across, so 5 spacings closes a sampled sphere
(closed, Euler characteristic 2) and torus (0) while leaving holes wider than that open.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from splatview.algorithms.core.attributes import composed_index, flat_point_data
from splatview.algorithms.core.datasets import Dataset, DatasetError, TriangleMesh, UnstructuredGrid
from splatview.algorithms.core.progress import CancelToken, ProgressFn, report
from splatview.algorithms.reconstruct._alpha import (
    FACES_OUT,
    components,
    face_radii,
    sheet_corners,
    side_partners,
    take_single_layer,
    tet_circumradii,
)
from splatview.algorithms.reconstruct.common import spacing
from splatview.algorithms.triangulate.delaunay2d import delaunay_2d_arrays
from splatview.algorithms.triangulate.delaunay3d import delaunay_3d_arrays
from splatview.algorithms.triangulate.sites import prepare_sites

__all__ = ["AlphaShape", "alpha_shape_arrays", "alpha_shape", "suggest_alpha", "circumradii", "ALPHA_FACTOR",
           "ALPHA_FACTOR_2D"]

#: :func:`suggest_alpha` is this many median nearest-neighbour spacings for 3-D points (surface samples)
ALPHA_FACTOR = 5.0
#: ... and this many for 2-D sites (area samples)
ALPHA_FACTOR_2D = 5.0
#: with a finite alpha, tetrahedra of lower shape quality (volume / volume of the regular tetrahedron of the
#: same circumradius) are not kept as solid: flat slivers on a sampled surface; their faces still enter the
#: complex when their own smallest circumsphere is empty and below alpha (for the two faces on the sliver's
#: shorter diagonal its own fourth vertex is not counted). 0 keeps every tetrahedron below alpha as solid.
#: Measured at the suggested alpha: bunny (100k samples) boundary edges 2.5% -> 1.2% of the edges; a
#: sampled torus (20k) goes from closed to 0.15% open edges
SLIVER_QUALITY = 0.05
#: a layer (connected component of wall sides) keeps its taken sides only if at least this share of them
#: was taken (drops the flaps of solid left on the inside of a closed two-sided sheet)
MIN_LAYER_SHARE = 0.25
#: connected pieces of the output with fewer triangles than this, and under 1% of the largest piece, are
#: dropped: on a sampled surface they are the far sides of thin solid bits of the sheet (flat tetrahedra
#: below alpha), lying on the near side already kept
SMALL_PIECE = 50


@dataclass(frozen=True)
class AlphaShape:
    """The alpha shape of a point set (2-D: regularized; 3-D: the alpha complex) and its outward boundary.

    Attributes
    ----------
    points : ndarray, shape (V, d) float64
        The boundary's vertices (d = 2 or 3). In 3-D a point where the shape pinches appears once per
        local sheet through it.
    faces : ndarray, shape (F, 3) int32 in 3-D, (E, 2) int32 in 2-D
        Boundary triangles (right-hand normals away from the kept tetrahedra) or boundary edges (kept
        triangles on their left); indices into ``points``.
    vertex_index : ndarray, shape (V,) int64
        Input index of each vertex of ``points``.
    simplices : ndarray, shape (M, d + 1) int32
        The kept Delaunay simplices, as indices into the input points (positively oriented tetrahedra,
        counter-clockwise triangles).
    radius : ndarray, shape (M,) float64
        Circumradius of each kept simplex.
    alpha : float
        The alpha used.
    n_split : int
        Vertices added by splitting pinched points into one copy per sheet (0 in 2-D).
    n_dropped : int
        Boundary triangles left out on the edges that splitting alone leaves crowded (0 in 2-D).
    """

    points: np.ndarray
    faces: np.ndarray
    vertex_index: np.ndarray
    simplices: np.ndarray
    radius: np.ndarray
    alpha: float
    n_split: int
    n_dropped: int


def circumradii(points: np.ndarray, simplices: np.ndarray) -> np.ndarray:
    """Circumradius of each triangle (2-D) or tetrahedron (3-D).

    Parameters
    ----------
    points : (N, d) float array, d = 2 or 3
    simplices : (M, d + 1) int array

    Returns
    -------
    (M,) float64
        inf for a degenerate simplex.
    """
    p = np.asarray(points, np.float64)
    s = np.asarray(simplices)
    if len(s) == 0:
        return np.zeros(0)
    a = p[s[:, 0]]
    if p.shape[1] == 2:
        u, v = p[s[:, 1]] - a, p[s[:, 2]] - a
        d = 2.0 * (u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
        uu, vv = (u * u).sum(1), (v * v).sum(1)
        cx = v[:, 1] * uu - u[:, 1] * vv
        cy = u[:, 0] * vv - v[:, 0] * uu
        num = np.hypot(cx, cy)
    else:
        return tet_circumradii(np.ascontiguousarray(p), np.ascontiguousarray(s, np.int64))[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        r = num / np.abs(d)
    r[~np.isfinite(r)] = np.inf
    return r


def suggest_alpha(points) -> float:
    """A data-derived alpha: :data:`ALPHA_FACTOR` (3-D) or :data:`ALPHA_FACTOR_2D` (2-D sites: (N, 2) points
    or (N, 3) points with one z) times the median nearest-neighbour spacing.

    Parameters
    ----------
    points : (N, 2) or (N, 3) array
        The samples (N >= 2, finite).

    Returns
    -------
    float
        > 0; proportional to the scale of ``points``.
    """
    p, _ = prepare_sites(points, None, name="suggest_alpha: points")
    if len(p) < 2:
        raise DatasetError(f"suggest_alpha: need at least 2 points, got {len(p)}")
    return (ALPHA_FACTOR if p.shape[1] == 3 else ALPHA_FACTOR_2D) * spacing(p)


def _check_alpha(alpha, points) -> float:
    if alpha is None:
        return suggest_alpha(points)
    try:
        a = float(alpha)
    except (TypeError, ValueError):
        raise DatasetError(f"alpha_shape: alpha must be a positive number or inf, got {alpha!r}") from None
    if not a > 0:     # also NaN
        raise DatasetError(f"alpha_shape: alpha must be a positive number or inf, got {alpha!r}")
    return a


def _sliver_faces(points: np.ndarray, simplices: np.ndarray, sliver: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(tetrahedron, local face) index pairs of the two faces on the shorter diagonal of each sliver: of the
    three pairs of opposite edges the longest pair are the diagonals of the flat quadrilateral."""
    t = np.flatnonzero(sliver)
    s = simplices[t]
    pairs = np.array([[0, 1, 2, 3], [0, 2, 1, 3], [0, 3, 1, 2]])
    q = points[s]

    def length(i, j):
        return np.linalg.norm(q[:, i] - q[:, j], axis=1)

    lens = np.stack([np.stack([length(a, b), length(c, d)], 1) for a, b, c, d in pairs], 1)   # (T, 3, 2)
    best = np.argmax(lens.sum(axis=2), axis=1)
    rows = np.arange(len(t))
    short = np.argmin(lens[rows, best], axis=1)                 # which of the two diagonals
    others = pairs[best].reshape(-1, 2, 2)[rows, 1 - short]     # the faces opposite these contain the diagonal
    return np.repeat(t, 2), others.reshape(-1)


def _boundary_2d(tri, kept: np.ndarray) -> np.ndarray:
    s, nb = tri.simplices, tri.neighbors
    nbk = np.where(nb >= 0, kept[np.maximum(nb, 0)], False)
    t, j = np.nonzero(kept[:, None] & ~nbk)
    a = s[t, (j + 1) % 3]
    b = s[t, (j + 2) % 3]
    return np.stack([a, b], axis=1)


def _split_sheets(tri, kept: np.ndarray, single: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The sides of the alpha complex's walls facing empty space, one layer of each two-sided wall, with one
    vertex per local sheet: (faces (F, 3) int32 into the returned vertex list, vertex (V,) int64 Delaunay
    vertex of each)."""
    s, nb = tri.simplices, tri.neighbors
    nbk = np.where(nb >= 0, kept[np.maximum(nb, 0)], False)
    wall = kept[:, None] | nbk | single
    inner = ~kept[:, None] & wall
    outer = (nb < 0) & wall
    it, ij = np.nonzero(inner)
    ot, oj = np.nonzero(outer)
    n_in, n_side = len(it), len(it) + len(ot)
    if n_side == 0:
        return np.zeros((0, 3), np.int32), np.zeros(0, np.int64)
    side_in = np.full(s.shape, -1, np.int64)
    side_in[it, ij] = np.arange(n_in)
    side_out = np.full(s.shape, -1, np.int64)
    side_out[ot, oj] = np.arange(n_in, n_side)
    st = np.concatenate([it, ot]).astype(np.int64)
    sj = np.concatenate([ij, oj]).astype(np.int64)
    souter = np.arange(n_side) >= n_in
    local = np.where(souter[:, None], FACES_OUT[sj], FACES_OUT[sj][:, [0, 2, 1]])
    faces = s[st[:, None], local].astype(np.int64)
    partners = side_partners(s, nb, wall, side_in, side_out, st, sj, souter, FACES_OUT)
    # the other side of a two-sided wall: the empty neighbour's inner side, or the outer side of a hull face
    twin = np.full(n_side, -1, np.int64)
    t2 = nb[it, ij]
    has = t2 >= 0
    back = np.argmax(nb[t2[has]] == it[has, None], axis=1)
    twin[np.flatnonzero(has)] = side_in[t2[has], back]
    twin[np.flatnonzero(~has)] = side_out[it[~has], ij[~has]]
    twin[n_in:] = side_in[ot, oj]
    # layers of larger signed volume first (the outside of a closed sheet before its inside)
    label = components(partners)
    p = tri.points - tri.points.mean(axis=0)
    det = np.einsum("ij,ij->i", p[faces[:, 0]], np.cross(p[faces[:, 1]], p[faces[:, 2]]))
    volume = np.bincount(label, det)
    order = np.lexsort((~souter, -volume[label]))     # and within a layer, from the outside of the hull
    taken = take_single_layer(partners, twin, order)
    share = np.bincount(label, taken) / np.bincount(label)
    taken &= share[label] >= MIN_LAYER_SHARE
    keep = np.flatnonzero(taken)
    new_id = np.full(n_side, -1, np.int64)
    new_id[keep] = np.arange(len(keep))
    faces = faces[keep]
    part = partners[keep]
    part = np.where(part >= 0, new_id[np.maximum(part, 0)], -1)
    # small loose pieces (the far side of thin solid bits of a sheet) go
    piece = components(part)
    size = np.bincount(piece)
    small = (size < SMALL_PIECE) & (size < 0.01 * size.max())
    if small.any():
        keep = np.flatnonzero(~small[piece])
        new_id = np.full(len(faces), -1, np.int64)
        new_id[keep] = np.arange(len(keep))
        faces = faces[keep]
        part = part[keep]
        part = np.where(part >= 0, new_id[np.maximum(part, 0)], -1)
    root = sheet_corners(faces, part)
    uniq, inv = np.unique(root, return_inverse=True)
    return inv.reshape(-1, 3).astype(np.int32), faces.reshape(-1)[uniq]


def _crowded_edges(faces: np.ndarray, n: int) -> np.ndarray:
    """Edges (K, 2) of the triangles ``faces`` (vertices < n) shared by more than two of them."""
    e = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2).astype(np.int64), axis=1)
    key, count = np.unique(e[:, 0] * n + e[:, 1], return_counts=True)
    key = key[count > 2]
    return np.stack([key // n, key % n], axis=1)


def _fan_split(faces: np.ndarray, vertex: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Give every vertex one copy per fan of its triangles (fans joined across edges of exactly two
    triangles): (faces (F, 3) int32, vertex (V,) int64)."""
    n = max(len(vertex), 1)
    key = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2).astype(np.int64), axis=1)
    key = key[:, 0] * n + key[:, 1]
    order = np.argsort(key, kind="stable")
    ks = key[order]
    start = np.r_[0, np.flatnonzero(ks[1:] != ks[:-1]) + 1]
    cnt = np.diff(np.r_[start, len(ks)])
    pair = start[cnt == 2]
    e1, e2 = order[pair], order[pair + 1]
    partners = np.full(len(key), -1, np.int64)
    partners[e1], partners[e2] = e2 // 3, e1 // 3
    root = sheet_corners(faces.astype(np.int64), partners.reshape(-1, 3))
    uniq, inv = np.unique(root, return_inverse=True)
    return inv.reshape(-1, 3).astype(np.int32), vertex[faces.reshape(-1)[uniq]]


def _boundary_3d(tri, kept: np.ndarray, single: np.ndarray, progress,
                 cancel) -> tuple[np.ndarray, np.ndarray, int, int]:
    """The manifold outward boundary: (faces (F, 3) int32, vertex (V,) int64 Delaunay vertex of each, copies
    added by splitting, triangles dropped on crowded edges).

    Splitting gives every edge two triangles except where one fan of a vertex passes through the same edge
    twice (a few dozen edges on a 100k-point bunny); the triangles on such edges are left out and the
    vertices re-split into fans."""
    report(progress, cancel, 0.75, "boundary sheets")
    faces, vertex = _split_sheets(tri, kept, single)
    crowded = _crowded_edges(faces, len(vertex))
    dropped = 0
    if len(crowded):
        report(progress, cancel, 0.95, "crowded edges")
        key = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2).astype(np.int64), axis=1)
        key = key[:, 0] * len(vertex) + key[:, 1]
        bad = np.isin(key, crowded[:, 0] * len(vertex) + crowded[:, 1]).reshape(-1, 3).any(axis=1)
        dropped = int(bad.sum())
        faces, vertex = _fan_split(faces[~bad], vertex)
    n_split = int(len(vertex) - len(np.unique(vertex)))
    return faces, vertex, n_split, dropped


def alpha_shape_arrays(points, alpha: float | None = None, *, sliver_quality: float | None = None,
                       progress: ProgressFn | None = None, cancel: CancelToken | None = None) -> AlphaShape:
    """The alpha shape of 2-D or 3-D points (see the module docstring) and its outward, manifold boundary.

    Parameters
    ----------
    points : array_like, shape (N, 2) or (N, 3)
        Finite coordinates (exact duplicates are merged). 3-D points must not all be coplanar.
    alpha : float, optional
        Keep the Delaunay simplices of circumradius below ``alpha`` (> 0; ``inf`` gives the convex hull);
        default :func:`suggest_alpha`.
    sliver_quality : float, optional
        3-D: tetrahedra below alpha of lower shape quality than this are not kept as solid (their shorter-
        diagonal faces may enter as lone triangles instead); default :data:`SLIVER_QUALITY`, 0 keeps them all.
    progress : callable (fraction, message) -> None, optional
        Progress callback.
    cancel : CancelToken, optional
        Cancellation token.

    Returns
    -------
    AlphaShape
        Boundary vertices and faces (triangles in 3-D, edges in 2-D), the kept simplices in input
        indices, their circumradii, alpha and the number of split vertices.

    Raises
    ------
    DatasetError
        Wrong shape, NaN/inf, alpha <= 0 or not a number, too few distinct points, collinear (2-D) or
        coplanar (3-D) points.
    """
    p = np.asarray(points)
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise DatasetError(f"alpha_shape: expected points of shape (N, 2) or (N, 3), got {p.shape}")
    p, _ = prepare_sites(p, p.shape[1], name="alpha_shape: points")
    if p.shape[1] == 3 and len(p) >= 4:
        c = p - p.mean(axis=0)
        sv = np.linalg.svd(c[:: max(1, len(c) // 20000)], compute_uv=False)
        if sv[0] > 0 and sv[2] <= 1e-9 * sv[0]:     # thickness below 1e-9 of the extent
            raise DatasetError("alpha_shape: the 3-D points are coplanar (up to rounding); pass 2-D sites")
    a = _check_alpha(alpha, p)
    sq = SLIVER_QUALITY if sliver_quality is None else float(sliver_quality)
    if not 0.0 <= sq <= 1.0:
        raise DatasetError(f"alpha_shape: sliver_quality must be in [0, 1], got {sliver_quality!r}")
    report(progress, cancel, 0.0, "Delaunay")
    sub = (lambda f, m="": report(progress, cancel, 0.6 * f, m)) if (progress or cancel) else None
    engine = delaunay_2d_arrays if p.shape[1] == 2 else delaunay_3d_arrays
    tri = engine(p, progress=sub, cancel=cancel)
    report(progress, cancel, 0.6, "circumradii")
    if p.shape[1] == 3:
        r, quality = tet_circumradii(tri.points, tri.simplices.astype(np.int64))
        kept = r < a
        sliver = np.zeros_like(kept)
        if np.isfinite(a) and sq > 0:
            sliver = kept & (quality < sq)
            kept &= ~sliver
    else:
        r = circumradii(tri.points, tri.simplices)
        kept = r < a
    report(progress, cancel, 0.7, "boundary")
    if p.shape[1] == 2:
        edges = _boundary_2d(tri, kept)
        used, inv = np.unique(edges, return_inverse=True)
        faces = inv.reshape(-1, 2).astype(np.int32)
        vertex, n_split, n_dropped = used.astype(np.int64), 0, 0
    else:
        rho, inside = face_radii(tri.points, tri.simplices, tri.neighbors)
        # attached: the apex of a neighbouring tetrahedron inside the face's smallest circumsphere; for a
        # sliver that is left out, its own fourth vertex does not count for the two faces on its shorter
        # diagonal (the pair a 2-D Delaunay of its four nearly coplanar points would choose)
        inside[_sliver_faces(tri.points, tri.simplices, sliver)] = False
        nb = tri.neighbors
        back = np.zeros_like(inside)
        t, j = np.nonzero(nb >= 0)
        t2 = nb[t, j]
        jj = np.argmax(nb[t2] == t[:, None], axis=1)
        back[t, j] = inside[t2, jj]
        single = ~(inside | back) & (rho < a)
        faces, vertex, n_split, n_dropped = _boundary_3d(tri, kept, single, progress, cancel)
    report(progress, cancel, 1.0, "done")
    return AlphaShape(points=tri.points[vertex], faces=faces, vertex_index=tri.point_index[vertex],
                      simplices=tri.point_index[tri.simplices[kept]].astype(np.int32), radius=r[kept],
                      alpha=a, n_split=n_split, n_dropped=n_dropped)


def alpha_shape(ds: Dataset, alpha: float | None = None, *, dims: int | None = None,
                progress: ProgressFn | None = None,
                cancel: CancelToken | None = None) -> TriangleMesh | UnstructuredGrid:
    """The alpha shape of a dataset's points.

    Parameters
    ----------
    ds : Dataset
        A point cloud (or any dataset with points); point attributes are carried over.
    alpha : float, optional
        As :func:`alpha_shape_arrays` (default :func:`suggest_alpha`).
    dims : {None, 2, 3}
        2 treats the points as 2-D sites (z dropped); None does so when every z is equal.
    progress : callable (fraction, message) -> None, optional
        Progress callback.
    cancel : CancelToken, optional
        Cancellation token.

    Returns
    -------
    TriangleMesh or UnstructuredGrid
        3-D: the outward, edge-manifold boundary mesh (point_data ``source_index``: input point of each
        vertex, plus the input's point attributes). 2-D: an UnstructuredGrid over the input points (at their
        z) with the kept triangles and then the boundary edges as ``line`` cells (cell_data ``boundary``:
        1 for the lines), point_data ``source_index`` and the input's attributes.

    Raises
    ------
    DatasetError
        As :func:`alpha_shape_arrays`; also a dataset without points.
    """
    pts = np.asarray(ds.points, np.float64)
    if pts.ndim != 2 or len(pts) == 0:
        raise DatasetError("alpha_shape: the dataset has no points")
    sites, _ = prepare_sites(pts, dims, name="alpha_shape: points")
    shape = alpha_shape_arrays(sites, alpha, progress=progress, cancel=cancel)
    src = flat_point_data(ds)
    if sites.shape[1] == 3:
        pd = {k: np.asarray(v)[shape.vertex_index] for k, v in src.items() if k != "normals"}
        pd["source_index"] = composed_index(src, "source_index", shape.vertex_index)
        return TriangleMesh(shape.points.astype(np.float32), shape.faces, point_data=pd,
                            cell_data={})
    tris = shape.simplices
    lines = shape.vertex_index[shape.faces].astype(np.int32)
    pd = {k: np.asarray(v) for k, v in src.items()}
    pd["source_index"] = composed_index(src, "source_index", np.arange(len(pts)))
    boundary = np.concatenate([np.zeros(len(tris), np.int32), np.ones(len(lines), np.int32)])
    return UnstructuredGrid.from_cells(pts, [("triangle", tris), ("line", lines)], point_data=pd,
                                       cell_data={"boundary": boundary})

"""Voronoi diagrams as the dual of the Delaunay triangulation, in 2-D (polygons clipped to a box) and 3-D
(the bounded cells as polyhedra), nearest-site lookup, and the duality exposed.

Duality: the Voronoi vertices are the circumcentres of the Delaunay simplices (:func:`circumcenters`), and
every Delaunay edge (i, j) is dual to the Voronoi edge (2-D) or face (3-D) of points equidistant from
sites i and j, perpendicular to it (:func:`voronoi_edges`).

2-D cells (:func:`voronoi_2d_arrays`): the cell of a site is the ring of circumcentres of the triangles
around it (counter-clockwise, walked through the neighbours); the open fan of a hull site is closed by three
far points along and between its two rays (perpendicular to its hull edges), far enough that the box clip
removes them. Each ring is clipped to the box by Sutherland–Hodgman in one numba kernel; a crossing is the
intersection of the Voronoi edge's bisector with the box side (exact to rounding, however far the
circumcentres). Vertices are shared between cells: circumcentres by triangle (cocircular neighbours merged
into one), crossings by the bisector and side meeting there, corners by their two sides.

3-D cells (:func:`voronoi_3d_arrays`): only bounded cells are built — those of the sites not on the convex
hull (a hull site's cell is unbounded); no clipping to a box.

Exact duplicates are merged into their first occurrence and reported; 1 or 2 sites and collinear sites get
strips (the box clipped by the bisectors of the sites' neighbours along their line).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from splatview.algorithms.core.datasets import CellType, Dataset, DatasetError, UnstructuredGrid
from splatview.algorithms.core.progress import Stepper, report
from splatview.algorithms.triangulate.delaunay2d import delaunay_2d_arrays
from splatview.algorithms.triangulate.delaunay3d import delaunay_3d_arrays
from splatview.algorithms.triangulate.sites import Triangulation, merge_duplicates, prepare_sites

__all__ = ["Voronoi2D", "Voronoi3D", "VoronoiEdges", "voronoi_2d_arrays", "voronoi_2d", "voronoi_3d_arrays",
           "voronoi_3d", "nearest_site", "circumcenters", "voronoi_edges", "default_bounds"]

_POLYGON = getattr(CellType, "POLYGON", None)


# ----------------------------------------------------------------------------- Delaunay adapters
def _delaunay_2d(points: np.ndarray, progress=None, cancel=None) -> Triangulation:
    """The 2-D Delaunay triangulation used here (one adapter: the engine can be switched in one place)."""
    return delaunay_2d_arrays(points, progress=progress, cancel=cancel)


def _delaunay_3d(points: np.ndarray, progress=None, cancel=None) -> Triangulation:
    """The 3-D Delaunay triangulation used here (one adapter: the engine can be switched in one place)."""
    return delaunay_3d_arrays(points, progress=progress, cancel=cancel)


# ----------------------------------------------------------------------------- duality
def circumcenters(points, simplices) -> np.ndarray:
    """Circumcentres of triangles (2-D) or tetrahedra (3-D): the Voronoi vertices of a Delaunay grid.

    Parameters
    ----------
    points : array_like, shape (N, 2) or (N, 3)
        Vertex coordinates.
    simplices : array_like, shape (M, 3) or (M, 4) int
        Vertex indices (d + 1 per simplex).

    Returns
    -------
    ndarray, shape (M, d) float64
        The point equidistant from the simplex's vertices (inf/NaN for a degenerate simplex).
    """
    p = np.asarray(points, dtype=np.float64)
    s = np.asarray(simplices, dtype=np.int64)
    d = p.shape[1] if p.ndim == 2 else 0
    if d not in (2, 3) or s.ndim != 2 or s.shape[1] != d + 1:
        raise DatasetError(f"circumcenters: expected (N, 2) points with (M, 3) triangles or (N, 3) points with "
                           f"(M, 4) tetrahedra, got {p.shape} and {s.shape}")
    a = p[s[:, 0]]
    e = p[s[:, 1:]] - a[:, None, :]                      # (M, d, d) edge vectors from vertex 0
    rhs = 0.5 * (e * e).sum(axis=2)                       # e_k . c = |e_k|^2 / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        if d == 2:
            det = e[:, 0, 0] * e[:, 1, 1] - e[:, 0, 1] * e[:, 1, 0]
            cx = (rhs[:, 0] * e[:, 1, 1] - rhs[:, 1] * e[:, 0, 1]) / det
            cy = (e[:, 0, 0] * rhs[:, 1] - e[:, 1, 0] * rhs[:, 0]) / det
            c = np.column_stack([cx, cy])
        else:
            u, v, w = e[:, 0], e[:, 1], e[:, 2]
            vw, wu, uv = np.cross(v, w), np.cross(w, u), np.cross(u, v)
            det = (u * vw).sum(axis=1)
            c = (rhs[:, 0, None] * vw + rhs[:, 1, None] * wu + rhs[:, 2, None] * uv) / det[:, None]
    return a + c


@dataclass(frozen=True)
class VoronoiEdges:
    """The Voronoi edge dual to each Delaunay edge of a 2-D triangulation.

    Attributes
    ----------
    edges : ndarray, shape (E, 2) int64
        Delaunay edges (i < j) as vertex indices of the triangulation.
    start : ndarray, shape (E, 2) float64
        Circumcentre of a triangle on the edge (the hull triangle for a hull edge).
    end : ndarray, shape (E, 2) float64
        Circumcentre of the other triangle; NaN for a hull edge.
    ray : ndarray, shape (E, 2) float64
        For a hull edge the unit direction of the Voronoi ray from ``start`` (the edge's outward normal);
        zero for an interior edge.
    hull : ndarray, shape (E,) bool
        The edge lies on the convex hull.
    """

    edges: np.ndarray
    start: np.ndarray
    end: np.ndarray
    ray: np.ndarray
    hull: np.ndarray


def _edge_table(simplices: np.ndarray, neighbors: np.ndarray):
    """Every Delaunay edge once: (E, 2) vertex pairs i < j, the triangle on one side, the one on the other
    (-1 on the hull) and, for hull edges, the triangle's third vertex."""
    m = len(simplices)
    t = np.repeat(np.arange(m), 3)
    k = np.tile(np.arange(3), m)
    a = simplices[t, (k + 1) % 3].astype(np.int64)        # the edge opposite corner k
    b = simplices[t, (k + 2) % 3].astype(np.int64)
    other = neighbors[t, k].astype(np.int64)
    keep = (other < 0) | (t < other)                       # each interior edge from its lower triangle
    a, b, t, k, other = a[keep], b[keep], t[keep], k[keep], other[keep]
    third = simplices[t, k].astype(np.int64)
    return np.column_stack([np.minimum(a, b), np.maximum(a, b)]), t, other, third


def voronoi_edges(tri) -> VoronoiEdges:
    """The Voronoi edges of a 2-D Delaunay triangulation: each Delaunay edge's two circumcentres, or a ray
    for a hull edge. Each is perpendicular to its Delaunay edge and its points are equidistant from the
    edge's two sites.

    Parameters
    ----------
    tri : Triangulation
        A 2-D triangulation (anything with ``points`` (K, 2), ``simplices`` (M, 3) counter-clockwise and
        ``neighbors`` (M, 3), -1 on the hull).

    Returns
    -------
    VoronoiEdges
    """
    p = np.asarray(tri.points, dtype=np.float64)
    s = np.asarray(tri.simplices, dtype=np.int64)
    nb = np.asarray(tri.neighbors, dtype=np.int64)
    if p.ndim != 2 or p.shape[1] != 2 or s.ndim != 2 or s.shape[1] != 3:
        raise DatasetError(f"voronoi_edges: expected a 2-D triangulation, got points {p.shape}, simplices {s.shape}")
    cc = circumcenters(p, s)
    edges, t, other, third = _edge_table(s, nb)
    hull = other < 0
    start = cc[t]
    end = np.full_like(start, np.nan)
    end[~hull] = cc[other[~hull]]
    ray = np.zeros_like(start)
    if hull.any():
        a, b = p[edges[hull, 0]], p[edges[hull, 1]]
        d = b - a
        n = np.column_stack([d[:, 1], -d[:, 0]])
        n /= np.linalg.norm(n, axis=1)[:, None]
        inward = ((p[third[hull]] - a) * n).sum(axis=1) > 0
        n[inward] *= -1
        ray[hull] = n
    return VoronoiEdges(edges, start, end, ray, hull)


# ----------------------------------------------------------------------------- nearest site
def nearest_site(sites, queries) -> tuple[np.ndarray, np.ndarray]:
    """The nearest site of each query point (Euclidean), through a KD-tree.

    Ties — query points whose distances (float64) to two or more sites are equal — go to the lower site
    index: candidates are compared by (distance, index), and a query whose candidates are all tied is
    resolved by a ball query.

    Parameters
    ----------
    sites : array_like, shape (N, d)
        N >= 1 finite sites.
    queries : array_like, shape (Q, d)
        Finite query points.

    Returns
    -------
    index : ndarray, shape (Q,) int64
        Index into ``sites`` of the nearest site.
    distance : ndarray, shape (Q,) float64
        The distance to it.
    """
    s = np.asarray(sites, dtype=np.float64)
    q = np.asarray(queries, dtype=np.float64)
    if s.ndim != 2 or len(s) == 0 or q.ndim != 2 or q.shape[1] != s.shape[1]:
        raise DatasetError(f"nearest_site: expected (N >= 1, d) sites and (Q, d) queries, got {s.shape}, {q.shape}")
    if not (np.isfinite(s).all() and np.isfinite(q).all()):
        raise DatasetError("nearest_site: non-finite coordinate (NaN or inf)")
    return _nearest(cKDTree(s), s, q, 2.0)


def _exact_dist(s: np.ndarray, q: np.ndarray, idx: np.ndarray, p: float) -> np.ndarray:
    diff = np.abs(q[:, None, :] - s[idx])
    return np.sqrt((diff * diff).sum(axis=2)) if p == 2.0 else diff.sum(axis=2)


def _nearest(tree: cKDTree, s: np.ndarray, q: np.ndarray, p: float) -> tuple[np.ndarray, np.ndarray]:
    """Nearest site under the Minkowski p-norm (1 or 2), ties to the lower index (see nearest_site)."""
    n = len(s)
    k = min(8, n)
    if len(q) == 0:
        return np.zeros(0, np.int64), np.zeros(0)
    _, idx = tree.query(q, k=k, p=p)
    idx = idx.reshape(len(q), k).astype(np.int64)
    dist = _exact_dist(s, q, idx, p)                      # recomputed by one formula: ties compare exactly
    dmin = dist.min(axis=1)
    tie = dist == dmin[:, None]
    best = np.where(tie, idx, np.iinfo(np.int64).max).min(axis=1)
    # when even the k-th candidate is (nearly) as close, a tied site may be missing: ask the ball
    unsure = np.flatnonzero(dist.max(axis=1) <= dmin * (1 + 1e-12) + 1e-300) if k < n else np.zeros(0, int)
    for i in unsure:
        cand = np.asarray(tree.query_ball_point(q[i], dmin[i] * (1 + 1e-9) + 1e-300, p=p), np.int64)
        d = _exact_dist(s, q[i:i + 1], cand[None, :], p)[0]
        best[i] = cand[d == d.min()].min()
        dmin[i] = d.min()
    return best, dmin


# ----------------------------------------------------------------------------- 2-D cells
@dataclass(frozen=True)
class Voronoi2D:
    """Voronoi cells of 2-D sites clipped to a box, as polygons over one shared vertex array.

    Attributes
    ----------
    sites : ndarray, shape (K, 2) float64
        The distinct sites (duplicates merged into their first occurrence).
    vertices : ndarray, shape (V, 2) float64
        Cell vertices: Voronoi vertices (circumcentres) inside the box, where Voronoi edges cross the box,
        and box corners; each shared by the cells meeting there.
    offsets : ndarray, shape (K + 1,) int64
        Cell k is ``vertices[indices[offsets[k]:offsets[k + 1]]]``, counter-clockwise; an empty cell (a
        site outside the box) has no vertices.
    indices : ndarray, shape (offsets[-1],) int64
    unbounded : ndarray, shape (K,) bool
        The unclipped cell is unbounded (a convex-hull site; every site when they are collinear or fewer
        than 3).
    area : ndarray, shape (K,) float64
        Area of the clipped cell.
    bounds : ndarray, shape (4,) float64
        The box (x0, y0, x1, y1).
    point_index : ndarray, shape (K,) int64
        Input index of each site.
    inverse : ndarray, shape (N,) int64
        The site (cell) of each input point.
    n_duplicates : int
        Input points merged into another (exact duplicates, and any the Delaunay engine merged).
    """

    sites: np.ndarray
    vertices: np.ndarray
    offsets: np.ndarray
    indices: np.ndarray
    unbounded: np.ndarray
    area: np.ndarray
    bounds: np.ndarray
    point_index: np.ndarray
    inverse: np.ndarray
    n_duplicates: int

    def cell(self, k: int) -> np.ndarray:
        """The polygon of cell ``k``.

        Parameters
        ----------
        k : int
            Site index (into :attr:`sites`).

        Returns
        -------
        ndarray, shape (m, 2) float64
            Its vertices, counter-clockwise (m = 0 for an empty cell).
        """
        return self.vertices[self.indices[self.offsets[k]:self.offsets[k + 1]]]


def default_bounds(sites, pad: float = 0.1) -> np.ndarray:
    """The sites' bounding box padded by ``pad`` of its size on every side (a flat side is padded by ``pad``
    of the other side's size, or by ``pad`` when every site is the same point).

    Parameters
    ----------
    sites : array_like, shape (N, 2)
        N >= 1 sites.
    pad : float
        Fraction of the box size added on each side.

    Returns
    -------
    ndarray, shape (4,) float64
        (x0, y0, x1, y1).
    """
    s = np.asarray(sites, dtype=np.float64)[:, :2]
    lo, hi = s.min(axis=0), s.max(axis=0)
    size = hi - lo
    big = float(size.max())
    size = np.where(size > 0, size, big if big > 0 else 1.0)
    return np.concatenate([lo - pad * size, hi + pad * size])


def _check_bounds(bounds, who: str) -> np.ndarray:
    try:
        b = np.asarray(bounds, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise DatasetError(f"{who}: bounds must be four numbers x0, y0, x1, y1, got {bounds!r}") from None
    if b.shape != (4,) or not np.isfinite(b).all():
        raise DatasetError(f"{who}: bounds must be four finite numbers x0, y0, x1, y1, got {bounds!r}")
    if not (b[0] < b[2] and b[1] < b[3]):
        raise DatasetError(f"{who}: bounds need x0 < x1 and y0 < y1, got {tuple(float(x) for x in b)}")
    return b


_FAKE = -100          # label of the edges between the far points of an unbounded cell (always clipped away)


@njit(cache=True)
def _plane(h, i, sites, box):
    """Line n . x = c of label h for cell i, the cell on the side n . x <= c: h >= 0 the bisector with site h
    (n unit), -1-s box side s (0 bottom, 1 right, 2 top, 3 left)."""
    if h >= 0:
        nx = sites[h, 0] - sites[i, 0]
        ny = sites[h, 1] - sites[i, 1]
        ln = np.sqrt(nx * nx + ny * ny)
        nx /= ln
        ny /= ln
        return nx, ny, nx * 0.5 * (sites[h, 0] + sites[i, 0]) + ny * 0.5 * (sites[h, 1] + sites[i, 1])
    s = -1 - h
    if s == 0:
        return 0.0, -1.0, -box[1]
    if s == 1:
        return 1.0, 0.0, box[2]
    if s == 2:
        return 0.0, 1.0, box[3]
    return -1.0, 0.0, -box[0]


@njit(cache=True)
def _cross_point(ax, ay, bx, by, dp, dq, e, h, i, sites, box):
    """Where the edge a -> b (on the line of label e) crosses the line of label h: the two lines intersected
    (exact to rounding whatever the length of the edge), or interpolated when e is no line or parallel."""
    if e != _FAKE:
        n1x, n1y, c1 = _plane(e, i, sites, box)
        n2x, n2y, c2 = _plane(h, i, sites, box)
        det = n1x * n2y - n1y * n2x
        if abs(det) > 1e-12:
            return (c1 * n2y - c2 * n1y) / det, (n1x * c2 - n2x * c1) / det
    t = dp / (dp - dq)
    return ax + t * (bx - ax), ay + t * (by - ay)


@njit(cache=True)
def _push(px, py, pl, pid, n, x, y, lab, vid, tol):
    """Append a vertex with its outgoing-edge label and id (a triangle, or -1 when made by a clip); a vertex
    on the previous one merges into it (keeping the triangle's id and position) and relabels it."""
    if n > 0 and abs(px[n - 1] - x) <= tol and abs(py[n - 1] - y) <= tol:
        pl[n - 1] = lab
        if vid >= 0 and pid[n - 1] < 0:
            px[n - 1], py[n - 1], pid[n - 1] = x, y, vid
        return n
    px[n], py[n], pl[n], pid[n] = x, y, lab, vid
    return n + 1


@njit(cache=True)
def _clip_cells(sites, box, ring_off, ring_xy, ring_lab, ring_id, clip_off, clip_lab, out_off, tol):
    """Sutherland–Hodgman per cell: the initial polygon (its ring, or the box when the ring is empty)
    clipped by each of the cell's half-planes. Every vertex carries the label of the line its outgoing
    edge lies on and its id (ring ids; -1 for a vertex a clip made). Returns the output vertices, their
    outgoing and incoming labels and ids, cell after cell (used[i] for cell i); out_off bounds each cell's
    size."""
    k = len(sites)
    cap = out_off[k]
    ox = np.empty(cap)
    oy = np.empty(cap)
    ol = np.empty(cap, np.int64)
    oid = np.empty(cap, np.int64)
    olin = np.empty(cap, np.int64)
    used = np.zeros(k, np.int64)
    pos = 0
    width = 4
    for i in range(k):
        width = max(width, out_off[i + 1] - out_off[i])
    ax = np.empty(width + 2)
    ay = np.empty(width + 2)
    al = np.empty(width + 2, np.int64)
    ai = np.empty(width + 2, np.int64)
    bx = np.empty(width + 2)
    by = np.empty(width + 2)
    bl = np.empty(width + 2, np.int64)
    bi = np.empty(width + 2, np.int64)
    for i in range(k):
        n = 0
        r0, r1 = ring_off[i], ring_off[i + 1]
        if r1 > r0:
            for r in range(r0, r1):
                ax[n], ay[n], al[n], ai[n] = ring_xy[r, 0], ring_xy[r, 1], ring_lab[r], ring_id[r]
                n += 1
        else:
            ax[0], ay[0], al[0], ai[0] = box[0], box[1], -1, -1
            ax[1], ay[1], al[1], ai[1] = box[2], box[1], -2, -1
            ax[2], ay[2], al[2], ai[2] = box[2], box[3], -3, -1
            ax[3], ay[3], al[3], ai[3] = box[0], box[3], -4, -1
            n = 4
        inside = r1 > r0 and clip_off[i + 1] - clip_off[i] == 4 and clip_lab[clip_off[i]] == -1
        for v in range(n if inside else 0):        # a ring inside the box (most cells): nothing to clip
            if not (box[0] <= ax[v] <= box[2] and box[1] <= ay[v] <= box[3]):
                inside = False
                break
        for c in range(clip_off[i], clip_off[i + 1] if not inside else clip_off[i]):
            if n < 3:
                break
            h = clip_lab[c]
            nx, ny, cc = _plane(h, i, sites, box)
            m = 0
            for v in range(n):
                w = v + 1 if v + 1 < n else 0
                dp = nx * ax[v] + ny * ay[v] - cc
                dq = nx * ax[w] + ny * ay[w] - cc
                if dp <= 0.0:
                    m = _push(bx, by, bl, bi, m, ax[v], ay[v], al[v], ai[v], tol)
                    if dq > 0.0:
                        x, y = _cross_point(ax[v], ay[v], ax[w], ay[w], dp, dq, al[v], h, i, sites, box)
                        m = _push(bx, by, bl, bi, m, x, y, h, -1, tol)
                elif dq <= 0.0:
                    x, y = _cross_point(ax[v], ay[v], ax[w], ay[w], dp, dq, al[v], h, i, sites, box)
                    m = _push(bx, by, bl, bi, m, x, y, al[v], -1, tol)
            while m > 1 and abs(bx[m - 1] - bx[0]) <= tol and abs(by[m - 1] - by[0]) <= tol:
                if bi[m - 1] >= 0 and bi[0] < 0:
                    bx[0], by[0], bi[0] = bx[m - 1], by[m - 1], bi[m - 1]
                m -= 1
            for v in range(m):
                ax[v], ay[v], al[v], ai[v] = bx[v], by[v], bl[v], bi[v]
            n = m
        if n < 3:
            n = 0
        for v in range(n):
            ox[pos + v], oy[pos + v], ol[pos + v], oid[pos + v] = ax[v], ay[v], al[v], ai[v]
            olin[pos + v] = al[v - 1] if v > 0 else al[n - 1]
        pos += n
        used[i] = n
    return ox[:pos], oy[:pos], ol[:pos], olin[:pos], oid[:pos], used


@njit(cache=True)
def _rings(p, s, nb, cc, alias, hull, ring_off, far):
    """The initial polygon of every cell, counter-clockwise: the circumcentres of the site's triangles walked
    through the neighbours (ids: the triangles' aliases; labels: the vertex across the edge to the next
    triangle, whose bisector the Voronoi edge lies on). A hull site's fan is open: it is closed by three far
    points — along the ray of its last hull edge, further out between the two rays, along the ray of its
    first hull edge — ``far`` away from the box, so the box clip removes them (ids -2)."""
    k = len(ring_off) - 1
    first_t = np.full(k, -1, np.int64)
    first_c = np.zeros(k, np.int64)
    for t in range(len(s)):
        for c in range(3):
            v = s[t, c]
            if first_t[v] < 0 or (hull[v] and nb[t, (c + 2) % 3] < 0):
                first_t[v] = t
                first_c[v] = c
    ring_xy = np.empty((ring_off[k], 2))
    ring_t = np.empty(ring_off[k], np.int64)
    ring_lab = np.empty(ring_off[k], np.int64)
    for v in range(k):
        t, c = first_t[v], first_c[v]
        b = s[t, (c + 1) % 3]                   # the first hull edge is (v, b) when v is on the hull
        fx, fy = p[b, 1] - p[v, 1], -(p[b, 0] - p[v, 0])
        end = ring_off[v + 1] - (3 if hull[v] else 0)
        for pos in range(ring_off[v], end):
            ta = alias[t]                       # cocircular neighbours: one circumcentre
            ring_t[pos] = ta
            ring_xy[pos, 0], ring_xy[pos, 1] = cc[ta, 0], cc[ta, 1]
            w = s[t, (c + 2) % 3]
            ring_lab[pos] = w
            tn = nb[t, (c + 1) % 3]             # across the edge (v, w): the next triangle counter-clockwise
            if tn < 0:
                break
            t = tn
            for j in range(3):
                if s[t, j] == v:
                    c = j
        if hull[v]:
            w = ring_lab[end - 1]               # the last hull edge is (v, w)
            lx, ly = p[v, 1] - p[w, 1], -(p[v, 0] - p[w, 0])
            ln = np.sqrt(lx * lx + ly * ly)
            fn = np.sqrt(fx * fx + fy * fy)
            lx, ly, fx, fy = lx / ln, ly / ln, fx / fn, fy / fn
            mx, my = lx + fx, ly + fy
            mn = np.sqrt(mx * mx + my * my)
            if mn < 1e-3:                        # rays almost opposite: a quarter turn from the last one
                mx, my = -ly, lx
            else:
                mx, my = mx / mn, my / mn
            r0, r1 = ring_off[v], end - 1
            ring_xy[end, 0], ring_xy[end, 1] = ring_xy[r1, 0] + far * lx, ring_xy[r1, 1] + far * ly
            ring_xy[end + 1, 0], ring_xy[end + 1, 1] = p[v, 0] + 2.0 * far * mx, p[v, 1] + 2.0 * far * my
            ring_xy[end + 2, 0], ring_xy[end + 2, 1] = ring_xy[r0, 0] + far * fx, ring_xy[r0, 1] + far * fy
            ring_lab[end], ring_lab[end + 1], ring_lab[end + 2] = _FAKE, _FAKE, b
            ring_t[end] = ring_t[end + 1] = ring_t[end + 2] = -2
    return ring_xy, ring_lab, ring_t


@njit(cache=True)
def _shoelace(vertices, indices, offsets, cx, cy):
    """Signed area of each polygon (vertices[indices[offsets[i]:offsets[i + 1]]]), about (cx, cy)."""
    k = len(offsets) - 1
    area = np.zeros(k)
    for i in range(k):
        a = 0.0
        for r in range(offsets[i], offsets[i + 1]):
            q = r + 1 if r + 1 < offsets[i + 1] else offsets[i]
            x0, y0 = vertices[indices[r], 0] - cx, vertices[indices[r], 1] - cy
            x1, y1 = vertices[indices[q], 0] - cx, vertices[indices[q], 1] - cy
            a += x0 * y1 - x1 * y0
        area[i] = 0.5 * a
    return area


def _ragged(counts: np.ndarray) -> np.ndarray:
    off = np.zeros(len(counts) + 1, np.int64)
    np.cumsum(counts, out=off[1:])
    return off


def _within(counts: np.ndarray) -> np.ndarray:
    """0, 1, ..., c - 1 for each count c, concatenated."""
    counts = np.asarray(counts, np.int64)
    start = np.repeat(np.cumsum(counts) - counts, counts)
    return np.arange(int(counts.sum()), dtype=np.int64) - start


def _share_vertices(cell_of: np.ndarray, lab_in: np.ndarray, lab_out: np.ndarray, xy: np.ndarray):
    """One vertex per distinct pair of lines meeting there: two bisectors name their Delaunay triangle
    (three sites), a bisector and a box side name the edge and the side, two box sides the corner."""
    i = cell_of.astype(np.int64)
    a, b = np.minimum(lab_in, lab_out), np.maximum(lab_in, lab_out)
    key = np.zeros((len(i), 4), np.int64)
    tri = a >= 0                                     # both bisectors: sites (i, a, b) sorted
    trip = np.sort(np.column_stack([i[tri], a[tri], b[tri]]), axis=1)
    key[tri, 1:] = trip
    side = (a < 0) & (b >= 0)                        # a box side (a) and a bisector (b)
    key[side, 0] = 1
    key[side, 1] = np.minimum(i[side], b[side])
    key[side, 2] = np.maximum(i[side], b[side])
    key[side, 3] = a[side]
    corner = b < 0
    key[corner, 0] = 2
    key[corner, 1] = a[corner]
    key[corner, 2] = b[corner]
    if len(key) == 0:
        return np.zeros((0, 2)), np.zeros(0, np.int64)
    if int(key.max()) + 4 < 2**20:                  # pack the four fields into one int64
        packed = ((key[:, 0] * 2**20 + key[:, 1] + 4) * 2**20 + key[:, 2] + 4) * 2**20 + key[:, 3] + 4
        _, first, inv = np.unique(packed, return_index=True, return_inverse=True)
    else:
        _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return xy[first], inv.reshape(-1).astype(np.int64)


def _merge_close(vertices, indices, cell_of, k, tol, among=None):
    """Merge vertices within ``tol`` of each other (cocircular sites, Voronoi vertices on the box) — only
    those in ``among`` (indices; default all) — and drop the repeats this leaves in a cell; cells left with
    fewer than 3 vertices become empty."""
    among = np.arange(len(vertices)) if among is None else among
    pairs = cKDTree(vertices[among]).query_pairs(tol, output_type="ndarray") if len(among) \
        else np.zeros((0, 2), np.int64)
    pairs = among[pairs]
    if len(pairs):
        g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(vertices),) * 2)
        _, comp = connected_components(g, directed=False)
        vertices, indices = vertices[_first_of(comp)], comp[indices]
    if len(indices):
        counts = np.bincount(cell_of, minlength=k)
        offs = _ragged(counts)
        nxt = np.arange(1, len(indices) + 1)
        nxt[offs[1:][counts > 0] - 1] = offs[:-1][counts > 0]
        keep = indices != indices[nxt]
        if not len(pairs) and keep.all():
            return vertices, indices, cell_of, offs          # nothing merged, no repeats
        indices, cell_of = indices[keep], cell_of[keep]
    counts = np.bincount(cell_of, minlength=k)
    if (counts < 3).any() and (counts > 0).any():
        ok = counts[cell_of] >= 3
        indices, cell_of = indices[ok], cell_of[ok]
        counts = np.bincount(cell_of, minlength=k)
    mark = np.zeros(len(vertices), bool)
    mark[indices] = True
    return vertices[mark], (np.cumsum(mark) - 1)[indices], cell_of, _ragged(counts)


def _first_of(labels: np.ndarray) -> np.ndarray:
    """The lowest index carrying each label 0, 1, ..., max (component labels)."""
    order = np.argsort(labels, kind="stable")
    start = np.ones(len(order), bool)
    start[1:] = labels[order][1:] != labels[order][:-1]
    return order[start]


def _cocircular_alias(cc: np.ndarray, nb: np.ndarray, tol: float) -> np.ndarray:
    """The representative simplex of each simplex's circumcentre: neighbours whose circumcentres coincide
    within ``tol`` (cocircular or cospherical sites) share one vertex."""
    t = np.repeat(np.arange(len(nb)), nb.shape[1])
    o = nb.ravel()
    ok = o > t
    t, o = t[ok], o[ok]
    same = np.abs(cc[t] - cc[o]).max(axis=1) <= tol
    alias = np.arange(len(nb))
    if same.any():
        g = coo_matrix((np.ones(int(same.sum())), (t[same], o[same])), shape=(len(nb),) * 2)
        _, comp = connected_components(g, directed=False)
        alias = _first_of(comp)[comp]
    return alias


def _collinear(p: np.ndarray) -> tuple[bool, np.ndarray]:
    """Whether the (distinct) sites lie on one line (relative tolerance 1e-10), and a unit direction of it."""
    d = p - p[0]
    far = int(np.argmax((d * d).sum(axis=1)))
    u = d[far] / np.linalg.norm(d[far]) if far else np.array([1.0, 0.0])
    cross = np.abs(d[:, 0] * u[1] - d[:, 1] * u[0])
    scale = float(np.sqrt((d * d).sum(axis=1).max())) if len(p) > 1 else 1.0
    return bool(cross.max() <= 1e-10 * scale), u


def _neighbour_lists(pairs: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """CSR lists of each vertex's neighbours from unique undirected pairs."""
    both = np.concatenate([pairs, pairs[:, ::-1]])
    order = np.argsort(both[:, 0], kind="stable")
    both = both[order]
    return _ragged(np.bincount(both[:, 0], minlength=k)), both[:, 1].astype(np.int64)


def voronoi_2d_arrays(sites, bounds=None, *, progress=None, cancel=None) -> Voronoi2D:
    """Voronoi cells of 2-D sites, clipped to a box, from their Delaunay triangulation.

    Parameters
    ----------
    sites : array_like, shape (N, 2)
        N >= 1 finite sites; exact duplicates are merged (``n_duplicates`` reports how many).
    bounds : sequence of 4 float, optional
        The clip box (x0, y0, x1, y1), x0 < x1, y0 < y1; default :func:`default_bounds` (the sites' box
        padded by 10%).
    progress, cancel : optional
        Progress callback and cancel token (``splatview.algorithms.core.progress``).

    Returns
    -------
    Voronoi2D
        Counter-clockwise cells, one per distinct site, their areas and the unbounded mask.

    Raises
    ------
    DatasetError
        No sites, a NaN/inf coordinate, bad bounds.
    """
    pts, _ = prepare_sites(sites, dims=2, name="voronoi_2d: sites")
    if len(pts) == 0:
        raise DatasetError("voronoi_2d: needs at least 1 site, got 0")
    box = default_bounds(pts) if bounds is None else _check_bounds(bounds, "voronoi_2d")
    uniq, point_index, inverse = merge_duplicates(pts)
    k = len(uniq)
    diag = float(np.hypot(box[2] - box[0], box[3] - box[1]))
    tol = 1e-12 * diag
    collinear, u = _collinear(uniq) if k >= 2 else (True, np.array([1.0, 0.0]))
    if k <= 2 or collinear:
        # strips: the box clipped by the bisectors with the previous and next site along the line
        order = np.argsort(uniq @ u, kind="stable")
        pairs = np.column_stack([order[:-1], order[1:]])
        clip_off, clip_lab = _neighbour_lists(pairs, k)
        ring_off, ring_xy = np.zeros(k + 1, np.int64), np.zeros((0, 2))
        ring_lab, ring_id = np.zeros(0, np.int64), np.zeros(0, np.int64)
        unbounded = np.ones(k, bool)
        cc = np.zeros((0, 2))
        alias = np.zeros(0, np.int64)
    else:
        step = Stepper(progress, cancel)
        tri = _delaunay_2d(uniq, step.sub(0.0, 0.6), cancel)
        if tri.n_duplicates:                       # points the engine merged: they join their twin
            point_index = point_index[tri.point_index]
            inverse = tri.inverse[inverse]
            uniq = tri.points
            k = len(uniq)
        s = tri.simplices.astype(np.int64)
        nb = tri.neighbors.astype(np.int64)
        ht, hc = np.nonzero(nb < 0)
        unbounded = np.zeros(k, bool)
        unbounded[s[ht, (hc + 1) % 3]] = True
        unbounded[s[ht, (hc + 2) % 3]] = True
        cc = circumcenters(uniq, s)
        alias = _cocircular_alias(cc, nb, 1e-10 * diag)
        centre = 0.5 * (box[:2] + box[2:])
        far = 4.0 * (float(np.abs(cc - centre).max()) + diag)
        counts = np.bincount(s.ravel(), minlength=k) + np.where(unbounded, 3, 0)
        ring_off = _ragged(counts)
        ring_xy, ring_lab, ring_id = _rings(uniq, s, nb, cc, alias, unbounded, ring_off, far)
        clip_off = _ragged(np.full(k, 4))
        clip_lab = np.tile(-1 - np.arange(4, dtype=np.int64), k)
        report(progress, cancel, 0.75, "Voronoi cells")
    cap = np.where(np.diff(ring_off) > 0, np.diff(ring_off), 4) + np.diff(clip_off)
    out_off = _ragged(cap)
    ox, oy, lab_out, lab_in, ids, used = _clip_cells(uniq, box, ring_off, ring_xy, ring_lab, ring_id, clip_off,
                                                     clip_lab, out_off, tol)
    offsets = _ragged(used)
    cell_of = np.repeat(np.arange(k), used)
    if (ids == -2).any() or (lab_out == _FAKE).any():
        raise DatasetError("voronoi_2d: internal error: an unbounded cell was not closed outside the box")
    # vertices: the circumcentres kept, then those the box clip made (shared by the lines meeting there)
    made = ids < 0
    mxy, mind = _share_vertices(cell_of[made], lab_in[made], lab_out[made], np.column_stack([ox[made], oy[made]]))
    mark = np.zeros(len(cc), bool)
    mark[ids[~made]] = True
    kept = np.flatnonzero(mark)
    indices = np.empty(len(ids), np.int64)
    indices[~made] = (np.cumsum(mark) - 1)[ids[~made]]
    indices[made] = len(kept) + mind
    vertices = np.concatenate([cc[kept].reshape(-1, 2), mxy])
    if made.any() and len(kept):       # a clip vertex on a circumcentre (a Voronoi vertex on the box)
        near = np.minimum(np.abs(vertices - box[:2]), np.abs(vertices - box[2:])).min(axis=1) <= 2e-10 * diag
        vertices, indices, cell_of, offsets = _merge_close(vertices, indices, cell_of, k, 1e-10 * diag,
                                                           np.flatnonzero(near))
    centre = 0.5 * (box[:2] + box[2:])                 # shoelace about the box centre: no cancellation
    area = _shoelace(vertices, indices, offsets, centre[0], centre[1])
    report(progress, cancel, 1.0, "Voronoi cells")
    return Voronoi2D(uniq, vertices, offsets, indices, unbounded, area, box, point_index, inverse,
                     int(len(pts) - k))


def _site_points(ds, who: str, dims):
    if not isinstance(ds, Dataset):
        raise DatasetError(f"{who}: expected a dataset, got {type(ds).__name__}")
    return prepare_sites(np.asarray(ds.points, np.float64), dims, name=f"{who}: points")


def _carry(ds, index: np.ndarray, reserved) -> dict:
    """The sites' point attributes as cell attributes of their cells (those not named in ``reserved``)."""
    out = {}
    for name, a in ds.point_data.items():
        a = np.asarray(a)
        if name not in reserved and a.ndim in (1, 2) and len(a) == ds.n_points:
            out[name] = a[index]
    return out


def voronoi_2d(ds, bounds=None, dims=None, *, progress=None, cancel=None) -> UnstructuredGrid:
    """Voronoi cells of a dataset's points as polygon cells clipped to a box.

    Parameters
    ----------
    ds : Dataset
        The sites (its points): (N, 3) with constant z, or any z with ``dims=2``.
    bounds : sequence of 4 float, optional
        (x0, y0, x1, y1); default the sites' box padded by 10%.
    dims : {None, 2}
        2 drops z; None needs a constant z (see ``prepare_sites``).
    progress, cancel : optional
        Progress callback and cancel token.

    Returns
    -------
    UnstructuredGrid
        One polygon cell per distinct site whose clipped cell is not empty (points at the sites' z, or 0),
        with cell data ``site`` (int64 input index), ``unbounded`` (uint8) and ``area`` (float64), and the
        sites' point attributes carried to their cells.

    Raises
    ------
    DatasetError
        Sites that are not 2-D (a varying z without ``dims=2``), NaN/inf, bad bounds.
    """
    if _POLYGON is None:
        raise DatasetError("voronoi_2d: this version of the data model has no polygon cells")
    pts, z0 = _site_points(ds, "voronoi_2d", dims)
    if pts.shape[1] != 2:
        raise DatasetError("voronoi_2d: the sites' z varies; pass dims=2 to drop it")
    v = voronoi_2d_arrays(pts, bounds, progress=progress, cancel=cancel)
    counts = np.diff(v.offsets)
    keep = counts > 0
    z = 0.0 if z0 is None else z0
    points = np.column_stack([v.vertices, np.full(len(v.vertices), z)])
    site = v.point_index[keep]
    cell_data = _carry(ds, site, ("site", "unbounded", "area"))
    cell_data.update(site=site, unbounded=v.unbounded[keep].astype(np.uint8), area=v.area[keep])
    offsets = _ragged(counts[keep])
    return UnstructuredGrid(points, np.full(int(keep.sum()), _POLYGON, np.uint8), v.indices, offsets,
                            cell_data=cell_data)


# ----------------------------------------------------------------------------- 3-D cells
_TET_EDGES = np.array([[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]])


@dataclass(frozen=True)
class Voronoi3D:
    """The bounded Voronoi cells of 3-D sites (those of the sites inside the convex hull) as convex
    polyhedra over one shared vertex array.

    Attributes
    ----------
    sites : ndarray, shape (K, 3) float64
        The distinct sites (duplicates merged).
    vertices : ndarray, shape (V, 3) float64
        Voronoi vertices: circumcentres of Delaunay tetrahedra (neighbours' coinciding within 1e-10 of the
        sites' extent, as cospherical sites give, merged).
    cells : ndarray, shape (C,) int64
        The site (index into :attr:`sites`) of each bounded cell.
    face_offsets : ndarray, shape (F + 1,) int64
        Face f is ``vertices[face_indices[face_offsets[f]:face_offsets[f + 1]]]``, counter-clockwise seen
        from outside its cell (the normal points away from the cell's site).
    face_indices : ndarray, shape (face_offsets[-1],) int64
    face_cell : ndarray, shape (F,) int64
        The cell (index into :attr:`cells`) of each face; faces are grouped by cell.
    face_site : ndarray, shape (F,) int64
        The neighbouring site across each face (its Delaunay edge's other end).
    cell_faces : ndarray, shape (C + 1,) int64
        Cell c owns faces ``cell_faces[c]:cell_faces[c + 1]``.
    volume : ndarray, shape (C,) float64
    point_index : ndarray, shape (K,) int64
        Input index of each site.
    inverse : ndarray, shape (N,) int64
        The site of each input point.
    n_duplicates : int
    """

    sites: np.ndarray
    vertices: np.ndarray
    cells: np.ndarray
    face_offsets: np.ndarray
    face_indices: np.ndarray
    face_cell: np.ndarray
    face_site: np.ndarray
    cell_faces: np.ndarray
    volume: np.ndarray
    point_index: np.ndarray
    inverse: np.ndarray
    n_duplicates: int

    def fan_triangles(self) -> tuple[np.ndarray, np.ndarray]:
        """Every face as a fan of triangles from its first vertex.

        Returns
        -------
        triangles : ndarray, shape (T, 3) int64
            Vertex indices, counter-clockwise seen from outside the cell.
        face : ndarray, shape (T,) int64
            The face of each triangle.
        """
        n = np.diff(self.face_offsets)
        face = np.repeat(np.arange(len(n)), n - 2)
        k = _within(n - 2)
        base = self.face_offsets[face]
        tris = np.column_stack([self.face_indices[base], self.face_indices[base + k + 1],
                                self.face_indices[base + k + 2]])
        return tris, face


_LOCAL_EDGE = np.array([[-1, 0, 1, 2], [0, -1, 3, 4], [1, 3, -1, 5], [2, 4, 5, -1]], np.int64)
_EVEN = np.zeros((4, 4, 4, 4), np.bool_)          # whether (i, j, k, l) is an even permutation of (0, 1, 2, 3)
for _perm in ((0, 1, 2, 3), (0, 2, 3, 1), (0, 3, 1, 2), (1, 0, 3, 2), (1, 2, 0, 3), (1, 3, 2, 0),
              (2, 0, 1, 3), (2, 1, 3, 0), (2, 3, 0, 1), (3, 0, 2, 1), (3, 1, 0, 2), (3, 2, 1, 0)):
    _EVEN[_perm] = True


@njit(cache=True)
def _edge_rings(s, nb, wanted, tet_edges, local_edge, even):
    """Every Delaunay edge (lo < hi) with a wanted end and its tetrahedra counter-clockwise around lo -> hi,
    walked through the neighbours (the tetrahedra are positively oriented, so the sense of each step
    follows from the parity of the vertex order). Returns edges (E, 2), ring offsets (E + 1), ring tets."""
    m = len(s)
    seen = np.zeros((m, 6), np.bool_)
    ring = np.empty(6 * m, np.int64)
    edges = np.empty((6 * m, 2), np.int64)
    off = np.zeros(6 * m + 1, np.int64)
    ne = 0
    nr = 0
    for t0 in range(m):
        for e in range(6):
            if seen[t0, e]:
                continue
            i, j = tet_edges[e, 0], tet_edges[e, 1]
            a, b = s[t0, i], s[t0, j]
            if not (wanted[a] or wanted[b]):
                continue
            k = 0
            while k == i or k == j:
                k += 1
            ll = 6 - i - j - k
            ccw = even[i, j, k, ll] != (a > b)      # turning from s[k] to s[l] is counter-clockwise about lo->hi
            x = s[t0, k] if ccw else s[t0, ll]
            t = t0
            for _ in range(m):
                ia = ib = ix = -1
                for q in range(4):
                    v = s[t, q]
                    if v == a:
                        ia = q
                    elif v == b:
                        ib = q
                    elif v == x:
                        ix = q
                seen[t, local_edge[ia, ib]] = True
                ring[nr] = t
                nr += 1
                y = s[t, 6 - ia - ib - ix]
                t = nb[t, ix]                        # across the face (a, b, y), away from x
                x = y
                if t == t0 or t < 0:
                    break
            edges[ne, 0], edges[ne, 1] = min(a, b), max(a, b)
            ne += 1
            off[ne] = nr
    return edges[:ne], off[:ne + 1], ring[:nr]


@njit(cache=True)
def _assemble_3d(p, cc, edges, ring_off, ring, inner):
    """Faces of the bounded cells from the edge rings: each ring without its cyclic repeats (merged
    circumcentres), dropped below 3 vertices, as it is for the edge's lower site and reversed for the other;
    faces grouped by site; volumes from fans of tetrahedra from the site. Returns per-site face offsets
    (K + 1), face vertex offsets, face vertices (circumcentre ids), the site across each face, volumes (K)."""
    k = len(p)
    ne = len(edges)
    length = np.zeros(ne, np.int64)
    nfaces = np.zeros(k + 1, np.int64)
    nverts = np.zeros(k + 1, np.int64)
    for e in range(ne):
        r0, r1 = ring_off[e], ring_off[e + 1]
        n = 0
        for r in range(r0, r1):
            nx = r + 1 if r + 1 < r1 else r0
            if ring[r] != ring[nx]:
                n += 1
        length[e] = n
        if n >= 3:
            for q in range(2):
                v = edges[e, q]
                if inner[v]:
                    nfaces[v + 1] += 1
                    nverts[v + 1] += n
    for v in range(k):
        nfaces[v + 1] += nfaces[v]
        nverts[v + 1] += nverts[v]
    nf, nv = nfaces[k], nverts[k]
    face_offsets = np.zeros(nf + 1, np.int64)
    face_indices = np.empty(nv, np.int64)
    face_site = np.empty(nf, np.int64)
    volume = np.zeros(k)
    fcur = nfaces[:k].copy()
    vcur = nverts[:k].copy()
    longest = 1
    for e in range(ne):
        longest = max(longest, ring_off[e + 1] - ring_off[e])
    buf = np.empty(longest, np.int64)
    for e in range(ne):
        n = length[e]
        if n < 3:
            continue
        r0, r1 = ring_off[e], ring_off[e + 1]
        m = 0
        for r in range(r0, r1):
            nx = r + 1 if r + 1 < r1 else r0
            if ring[r] != ring[nx]:
                buf[m] = ring[r]
                m += 1
        for q in range(2):
            v = edges[e, q]
            if not inner[v]:
                continue
            f = fcur[v]
            fcur[v] += 1
            face_site[f] = edges[e, 1 - q]
            base = vcur[v]
            vcur[v] += n
            for j in range(n):
                face_indices[base + j] = buf[j] if q == 0 else buf[n - 1 - j]
            face_offsets[f + 1] = base + n
            a = face_indices[base]
            for j in range(1, n - 1):
                b, c = face_indices[base + j], face_indices[base + j + 1]
                ax, ay, az = cc[a, 0] - p[v, 0], cc[a, 1] - p[v, 1], cc[a, 2] - p[v, 2]
                bx, by, bz = cc[b, 0] - p[v, 0], cc[b, 1] - p[v, 1], cc[b, 2] - p[v, 2]
                cx, cy, cz = cc[c, 0] - p[v, 0], cc[c, 1] - p[v, 1], cc[c, 2] - p[v, 2]
                volume[v] += ((ay * bz - az * by) * cx + (az * bx - ax * bz) * cy + (ax * by - ay * bx) * cz) / 6.0
    return nfaces, face_offsets, face_indices, face_site, volume


def voronoi_3d_arrays(sites, bounds=None, *, progress=None, cancel=None) -> Voronoi3D:
    """The bounded Voronoi cells of 3-D sites: the cells of the sites not on the convex hull (a hull site's
    cell is unbounded and is left out), as polyhedra built from the Delaunay tetrahedralization — a face
    per Delaunay edge, its vertices the circumcentres of the tetrahedra around that edge. Cells are not
    clipped.

    Parameters
    ----------
    sites : array_like, shape (N, 3)
        Finite sites, at least 4 not coplanar; exact duplicates are merged.
    bounds : array_like, shape (2, 3), optional
        Keep only the cells whose vertices all lie inside this box (min corner, max corner).
    progress, cancel : optional
        Progress callback and cancel token.

    Returns
    -------
    Voronoi3D
        Faces of degenerate (zero) area — cospherical sites — are dropped and coincident vertices merged.

    Raises
    ------
    DatasetError
        Fewer than 4 distinct sites, all coplanar, NaN/inf, a bad box.
    """
    pts, _ = prepare_sites(sites, dims=3, name="voronoi_3d: sites")
    uniq, point_index, inverse = merge_duplicates(pts)
    if len(uniq) < 4:
        raise DatasetError(f"voronoi_3d: needs at least 4 distinct sites, got {len(uniq)}")
    box = None
    if bounds is not None:
        try:
            box = np.asarray(bounds, dtype=np.float64)
        except (TypeError, ValueError):
            box = np.zeros(0)
        if box.shape != (2, 3) or not np.isfinite(box).all() or not (box[0] < box[1]).all():
            raise DatasetError(f"voronoi_3d: bounds must be a (2, 3) box with min < max, got {bounds!r}")
    tri = _delaunay_3d(uniq, Stepper(progress, cancel).sub(0.0, 0.7), cancel)
    if tri.n_duplicates:
        point_index = point_index[tri.point_index]
        inverse = tri.inverse[inverse]
        uniq = tri.points
    k = len(uniq)
    s = tri.simplices.astype(np.int64)
    nb = tri.neighbors
    hull = np.zeros(k, bool)
    ht, hk = np.nonzero(nb < 0)
    for j in range(1, 4):
        hull[s[ht, (hk + j) % 4]] = True
    inner = ~hull
    cc = circumcenters(uniq, s)
    diag = float(np.linalg.norm(uniq.max(axis=0) - uniq.min(axis=0)))
    a0 = uniq[s[:, 0]]
    vol6 = np.einsum("ij,ij->i", np.cross(uniq[s[:, 1]] - a0, uniq[s[:, 2]] - a0), uniq[s[:, 3]] - a0)
    flat = ~np.isfinite(cc).all(axis=1) | (np.abs(vol6) <= 1e-12 * diag ** 3)
    for _ in range(len(s)):       # a flat tetrahedron of cospherical sites: its neighbours' sphere centre
        if not flat.any():
            break
        nbt = nb[flat]
        good = (nbt >= 0) & ~flat[np.maximum(nbt, 0)]
        has = good.any(axis=1)
        if not has.any():
            raise DatasetError("voronoi_3d: the sites are degenerate (all coplanar or cospherical)")
        fi = np.flatnonzero(flat)[has]
        cc[fi] = cc[nbt[has, np.argmax(good[has], axis=1)]]
        flat[fi] = False
    report(progress, cancel, 0.75, "Voronoi faces")
    edges, ring_off, ring_tet = _edge_rings(s, nb.astype(np.int64), inner, _TET_EDGES, _LOCAL_EDGE, _EVEN)
    # merge coincident circumcentres (cospherical sites), then drop the repeats in each ring
    ring = _cocircular_alias(cc, nb, 1e-10 * diag)[ring_tet]
    cell_faces, face_offsets, face_indices, face_site, volume = _assemble_3d(uniq, cc, edges, ring_off, ring, inner)
    n_f = np.diff(face_offsets)
    has = np.diff(cell_faces) > 0
    cells = np.flatnonzero(has)
    cell_faces = np.concatenate([[0], cell_faces[1:][has]])
    face_cell = np.repeat(np.arange(len(cells)), np.diff(cell_faces))
    used = np.zeros(len(s), bool)
    used[face_indices] = True
    vertices = cc[used]
    face_indices = (np.cumsum(used) - 1)[face_indices]
    vor = Voronoi3D(uniq, vertices, cells, face_offsets, face_indices, face_cell, face_site, cell_faces,
                    volume[cells], point_index, inverse, int(len(pts) - k))
    report(progress, cancel, 1.0, "Voronoi faces")
    if box is not None:
        inside = ((vertices >= box[0]) & (vertices <= box[1])).all(axis=1)
        bad = np.zeros(len(cells), bool)
        np.logical_or.at(bad, np.repeat(face_cell, n_f), ~inside[face_indices])
        vor = _keep_cells(vor, ~bad)
    return vor


def _keep_cells(v: Voronoi3D, keep: np.ndarray) -> Voronoi3D:
    fkeep = keep[v.face_cell]
    n_f = np.diff(v.face_offsets)
    new_cell = np.cumsum(keep) - 1
    idx = v.face_indices[np.repeat(fkeep, n_f)]
    face_cell = new_cell[v.face_cell[fkeep]]
    return Voronoi3D(v.sites, v.vertices, v.cells[keep], _ragged(n_f[fkeep]), idx, face_cell, v.face_site[fkeep],
                     _ragged(np.bincount(face_cell, minlength=int(keep.sum()))), v.volume[keep], v.point_index,
                     v.inverse, v.n_duplicates)


def voronoi_3d(ds, bounds=None, *, progress=None, cancel=None) -> UnstructuredGrid:
    """The bounded Voronoi cells of a dataset's points as tetrahedra: each cell a fan of tetrahedra from its
    site to its triangulated faces.

    Parameters
    ----------
    ds : Dataset
        The sites (its points, 3-D).
    bounds : array_like, shape (2, 3), optional
        Keep only the cells inside this box (see :func:`voronoi_3d_arrays`).
    progress, cancel : optional
        Progress callback and cancel token.

    Returns
    -------
    UnstructuredGrid
        Points: the cells' sites, then the Voronoi vertices; positively oriented tetra cells (flat ones of
        degenerate faces left out) with cell data ``site`` (int64 input index of the cell's site) and
        ``volume`` (float64, the whole cell's volume), and the sites' point attributes carried to their
        cells' tetrahedra.

    Raises
    ------
    DatasetError
        As :func:`voronoi_3d_arrays`.
    """
    pts, _ = _site_points(ds, "voronoi_3d", 3)
    v = voronoi_3d_arrays(pts, bounds, progress=progress, cancel=cancel)
    tris, tface = v.fan_triangles()
    cell = v.face_cell[tface]
    nc = len(v.cells)
    points = np.concatenate([v.sites[v.cells], v.vertices])
    tets = np.column_stack([cell, tris + nc])
    a, b, c = (points[tets[:, j]] - points[tets[:, 0]] for j in (1, 2, 3))
    vol = np.einsum("ij,ij->i", np.cross(a, b), c) / 6.0
    scale = float(np.abs(v.volume).max()) if nc else 1.0
    keep = vol > 1e-12 * scale
    tets, cell = tets[keep], cell[keep]
    site = v.point_index[v.cells[cell]]
    cell_data = _carry(ds, site, ("site", "volume"))
    cell_data.update(site=site, volume=v.volume[cell])
    return UnstructuredGrid.from_cells(points, {"tetra": tets}, cell_data=cell_data)

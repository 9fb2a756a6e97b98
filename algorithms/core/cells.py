"""Cell tables and topology: corner, edge and face tables of the VTK cell types, the cells of a structured
grid, shared-face pairing, boundary facets, edges and cell adjacency, and the triangulation of polygon
cells (fans of convex ones, ear clipping of concave ones).

Tables use local corner ids of VTK's vertex order; a *cube* numbering (``c = dx + 2 dy + 4 dz``) is used by
marching cubes and box outlines. Everything here is arrays in, arrays out.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np
from numba import njit

from .datasets import CELL_NPOINTS, CellType, DatasetError, UnstructuredGrid

__all__ = [
    "CUBE_CORNERS", "CUBE_EDGES", "HEX_CORNERS", "HEX_FACES", "HEX_EDGES", "TET_FACES", "TET_EDGES",
    "CELL_EDGES", "CELL_FACES", "CELL_DIM", "EAR_CLIP_MAX_CORNERS",
    "paired_rows", "unshared_rows", "boundary_faces", "compact", "grid_cell_offsets", "grid_cells",
    "grid_triangles", "select_grid_cells", "subset_connectivity", "face_edges", "unique_edges", "cell_entity_keys",
    "cell_components", "polygon_fans", "polygon_triangles", "polygon_edges", "triangulate_polygons",
]

#: (8, 3) cube corner ``c`` at offset (c & 1, c >> 1 & 1, c >> 2 & 1)
CUBE_CORNERS = np.array([[c & 1, (c >> 1) & 1, (c >> 2) & 1] for c in range(8)])
#: (12, 2) cube edges between cube corners: 4 along x, 4 along y, 4 along z (the marching-cubes order)
CUBE_EDGES = np.array([(0, 1), (2, 3), (4, 5), (6, 7),
                       (0, 2), (1, 3), (4, 6), (5, 7),
                       (0, 4), (1, 5), (2, 6), (3, 7)])
#: (8, 3) VTK hexahedron corner → (dx, dy, dz): bottom quad counter-clockwise, then the top quad
HEX_CORNERS = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]])
#: (6, 4) VTK hexahedron faces, corners counter-clockwise seen from outside (positively oriented hex)
HEX_FACES = np.array([[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]])
#: (12, 2) VTK hexahedron edges
HEX_EDGES = np.array([(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4),
                      (0, 4), (1, 5), (2, 6), (3, 7)])
#: (4, 3) VTK tetrahedron faces, outward for a positively oriented tet
TET_FACES = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
#: (6, 2) VTK tetrahedron edges
TET_EDGES = np.array([(0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3)])

#: edges (local corner pairs) of each cell type that has edges
CELL_EDGES = {
    CellType.LINE: np.array([(0, 1)]),
    CellType.TRIANGLE: np.array([(0, 1), (1, 2), (2, 0)]),
    CellType.QUAD: np.array([(0, 1), (1, 2), (2, 3), (3, 0)]),
    CellType.TETRA: TET_EDGES,
    CellType.HEXAHEDRON: HEX_EDGES,
}
#: faces (local corners) of the volume cell types
CELL_FACES = {CellType.TETRA: TET_FACES, CellType.HEXAHEDRON: HEX_FACES}
#: topological dimension of each cell type
CELL_DIM = {CellType.VERTEX: 0, CellType.LINE: 1, CellType.TRIANGLE: 2, CellType.POLYGON: 2, CellType.QUAD: 2,
            CellType.TETRA: 3, CellType.HEXAHEDRON: 3}


def _ring_edges(k: int) -> np.ndarray:
    """(k, 2) local corner pairs around a k-gon: (0, 1), (1, 2), ..., (k - 1, 0)."""
    a = np.arange(k)
    return np.stack([a, (a + 1) % k], axis=1)


def polygon_fans(offsets: np.ndarray, connectivity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fan triangulation of polygons from their first corner: polygon ``(p0, ..., p(k-1))`` becomes the
    ``k - 2`` triangles ``(p0, p(i), p(i+1))``, in the polygon's orientation. Exact for convex polygons
    (Voronoi cells) and for polygons star-shaped from their first corner; other concave polygons get
    overlapping triangles.

    Parameters
    ----------
    offsets : (P + 1,) int array
        Polygon ``i`` is ``connectivity[offsets[i]:offsets[i + 1]]`` (each of at least 3 corners).
    connectivity : (K,) int array
        The corners of every polygon, polygon after polygon.

    Returns
    -------
    triangles : (T, 3) int64
        ``T = K - 2 P`` triangles, polygon after polygon.
    owner : (T,) int64
        The polygon (row of ``offsets``) each triangle comes from.
    """
    off = np.asarray(offsets, np.int64).reshape(-1)
    conn = np.asarray(connectivity).reshape(-1)
    counts = np.diff(off)
    if len(counts) and int(counts.min()) < 3:
        raise DatasetError(f"polygon_fans: polygon {int(np.argmin(counts))} has fewer than 3 corners")
    ntri = np.maximum(counts - 2, 0)
    owner = np.repeat(np.arange(len(counts), dtype=np.int64), ntri)
    start = np.concatenate([[0], np.cumsum(ntri)])
    local = np.arange(int(start[-1]), dtype=np.int64) - start[:-1][owner]   # triangle i of its polygon
    first = off[:-1][owner]
    tris = np.stack([conn[first], conn[first + local + 1], conn[first + local + 2]], axis=1).astype(np.int64)
    return tris.reshape(-1, 3), owner


#: concave polygons with more corners than this are fanned, not ear-clipped (ear clipping is quadratic to
#: cubic in the corner count; no real cell is that large, a malformed file should not hang)
EAR_CLIP_MAX_CORNERS = 2048


@njit(cache=True, nogil=True)
def _cross2(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@njit(cache=True, nogil=True)
def _ear_clip(points, offsets, conn, out):
    """Triangles of every polygon into ``out`` (K - 2P, 3): a fan when the polygon, projected onto the plane
    of its Newell normal, is convex; else ear clipping (an ear: a convex corner whose triangle holds no
    other remaining corner); a fan of what is left when no ear is found (self-intersecting input)."""
    t = 0
    for c in range(offsets.shape[0] - 1):
        s, e = offsets[c], offsets[c + 1]
        k = e - s
        nx = ny = nz = 0.0
        for i in range(k):                     # Newell normal
            p, q = conn[s + i], conn[s + (i + 1) % k]
            nx += (points[p, 1] - points[q, 1]) * (points[p, 2] + points[q, 2])
            ny += (points[p, 2] - points[q, 2]) * (points[p, 0] + points[q, 0])
            nz += (points[p, 0] - points[q, 0]) * (points[p, 1] + points[q, 1])
        ax = 0 if abs(nx) >= abs(ny) and abs(nx) >= abs(nz) else (1 if abs(ny) >= abs(nz) else 2)
        u, v = (ax + 1) % 3, (ax + 2) % 3      # (u, v, ax) right-handed: counter-clockwise seen along +n
        sgn = 1.0 if (nx, ny, nz)[ax] >= 0 else -1.0
        x = np.empty(k)
        y = np.empty(k)
        for i in range(k):
            x[i] = points[conn[s + i], u]
            y[i] = sgn * points[conn[s + i], v]
        ext = max(x.max() - x.min(), y.max() - y.min())
        tiny = 1e-12 * ext * ext               # corners turning less than this are straight (no flat ears)
        convex = True
        for i in range(k):
            if _cross2(x[i - 1], y[i - 1], x[i], y[i], x[(i + 1) % k], y[(i + 1) % k]) < 0:
                convex = False
                break
        if convex or k > EAR_CLIP_MAX_CORNERS:
            for i in range(1, k - 1):
                out[t, 0], out[t, 1], out[t, 2] = conn[s], conn[s + i], conn[s + i + 1]
                t += 1
            continue
        nxt = np.empty(k, np.int64)
        prv = np.empty(k, np.int64)
        for i in range(k):
            nxt[i], prv[i] = (i + 1) % k, (i - 1) % k
        left, i, misses = k, 0, 0
        while left > 3:
            a, b = prv[i], nxt[i]
            ear = _cross2(x[a], y[a], x[i], y[i], x[b], y[b]) > tiny
            if ear:
                j = nxt[b]
                while j != a:                  # no remaining corner inside (or on) the triangle a, i, b
                    if (_cross2(x[a], y[a], x[i], y[i], x[j], y[j]) >= 0
                            and _cross2(x[i], y[i], x[b], y[b], x[j], y[j]) >= 0
                            and _cross2(x[b], y[b], x[a], y[a], x[j], y[j]) >= 0):
                        ear = False
                        break
                    j = nxt[j]
            if ear or misses > left:           # misses > left: no ear left (degenerate input), clip anyway
                out[t, 0], out[t, 1], out[t, 2] = conn[s + a], conn[s + i], conn[s + b]
                t += 1
                nxt[a], prv[b] = b, a
                left -= 1
                misses = 0
                i = b
            else:
                misses += 1
                i = nxt[i]
        a, b = prv[i], nxt[i]
        out[t, 0], out[t, 1], out[t, 2] = conn[s + a], conn[s + i], conn[s + b]
        t += 1
    return t


def polygon_triangles(points: np.ndarray, offsets: np.ndarray, connectivity: np.ndarray) -> tuple[np.ndarray,
                                                                                                  np.ndarray]:
    """Triangulation of planar polygons, convex or not: each polygon is projected onto the plane of its
    Newell normal; a convex one becomes the fan from its first corner (:func:`polygon_fans`), a concave one
    is ear-clipped (fanned beyond :data:`EAR_CLIP_MAX_CORNERS` corners, where ear clipping would take too
    long). Triangles keep the polygon's orientation. Every edge of a polygon's triangles that only
    one of them has is a side of the polygon (the others are inner diagonals, shared by two).

    Parameters
    ----------
    points : (N, 3) float array
        The points the connectivity indexes.
    offsets : (P + 1,) int array
        Polygon ``i`` is ``connectivity[offsets[i]:offsets[i + 1]]`` (each of at least 3 corners, in order
        around it, without self-intersections; self-intersecting polygons get triangles that cover them
        only roughly).
    connectivity : (K,) int array

    Returns
    -------
    triangles : (K - 2 P, 3) int64
        Polygon after polygon.
    owner : (K - 2 P,) int64
        The polygon (row of ``offsets``) each triangle comes from.
    """
    off = np.asarray(offsets, np.int64).reshape(-1)
    conn = np.ascontiguousarray(np.asarray(connectivity, np.int64).reshape(-1))
    counts = np.diff(off)
    if len(counts) and int(counts.min()) < 3:
        raise DatasetError(f"polygon_triangles: polygon {int(np.argmin(counts))} has fewer than 3 corners")
    ntri = np.maximum(counts - 2, 0)
    out = np.empty((int(ntri.sum()), 3), np.int64)
    if len(out):
        _ear_clip(np.ascontiguousarray(points, np.float64), off, conn, out)
    return out, np.repeat(np.arange(len(counts), dtype=np.int64), ntri)


def polygon_edges(offsets: np.ndarray, connectivity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The sides of polygons (each polygon's closed ring of corners).

    Parameters
    ----------
    offsets : (P + 1,) int array
    connectivity : (K,) int array
        As :func:`polygon_fans`.

    Returns
    -------
    edges : (K, 2) int64
        ``(p(i), p(i+1 mod k))`` of every polygon, polygon after polygon (shared sides appear twice).
    owner : (K,) int64
        The polygon each side belongs to.
    """
    off = np.asarray(offsets, np.int64).reshape(-1)
    conn = np.asarray(connectivity, np.int64).reshape(-1)
    counts = np.diff(off)
    owner = np.repeat(np.arange(len(counts), dtype=np.int64), counts)
    nxt = np.arange(len(conn), dtype=np.int64) + 1
    if len(counts):
        nxt[off[1:] - 1] = off[:-1]                    # the last corner closes the ring
    return np.stack([conn, conn[nxt]], axis=1), owner


def triangulate_polygons(ug: UnstructuredGrid) -> UnstructuredGrid:
    """The grid with every polygon cell replaced by its triangles (:func:`polygon_triangles`: fans of convex
    polygons, ear clipping of concave ones); other cells are kept as they are, in order.

    Parameters
    ----------
    ug : UnstructuredGrid

    Returns
    -------
    UnstructuredGrid
        Same points and point data; cell data gathered from the source cells, plus ``source_cell``
        (M',) int64, the input cell of each output cell. ``ug`` itself when it has no polygons.
    """
    poly = ug.cell_types == CellType.POLYGON
    if not poly.any():
        return ug
    pids, poff, pconn = ug.polygons()
    tris, owner = polygon_triangles(ug.points, poff, pconn)
    tri_src = pids[owner]
    keep = np.flatnonzero(~poly)
    counts = np.diff(ug.offsets)
    # source cell of every output cell, in input order: kept cells once, polygons once per fan triangle
    src = np.concatenate([keep, tri_src])
    order = np.argsort(src, kind="stable")
    src = src[order]
    kept_conn = ug.connectivity[np.repeat(ug.offsets[keep], counts[keep])
                                + np.arange(int(counts[keep].sum())) - np.repeat(
                                    np.concatenate([[0], np.cumsum(counts[keep])[:-1]]), counts[keep])]
    kept_off = np.concatenate([[0], np.cumsum(counts[keep])])
    pieces_n = np.concatenate([counts[keep], np.full(len(tris), 3)])[order]
    # gather the connectivity of every output cell from the two pools (kept cells, fan triangles)
    pool = np.concatenate([kept_conn.astype(np.int64), tris.reshape(-1)])
    pool_start = np.concatenate([kept_off[:-1], len(kept_conn) + 3 * np.arange(len(tris))])[order]
    out_off = np.concatenate([[0], np.cumsum(pieces_n)]).astype(np.int64)
    idx = np.repeat(pool_start - out_off[:-1], pieces_n) + np.arange(int(out_off[-1]))
    types = np.where(ug.cell_types[src] == CellType.POLYGON, CellType.TRIANGLE, ug.cell_types[src]).astype(np.uint8)
    cd = {k: v[src] for k, v in ug.cell_data.items() if k != "source_cell"}
    cd["source_cell"] = np.asarray(ug.cell_data["source_cell"], np.int64)[src] if "source_cell" in ug.cell_data \
        else src.astype(np.int64)
    return UnstructuredGrid(ug.points, types, pool[idx], out_off, ug.point_data, cd)


def paired_rows(keys: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Sort rows of small non-negative ints so that equal rows are adjacent.

    Two int64 sort keys per row instead of a row-wise ``np.unique`` (several times faster for 10^6 rows).

    Parameters
    ----------
    keys : (R, 2..4) int array
        Each row sorted (a face or edge as sorted point ids), values in ``[0, n)``.
    n : int
        Upper bound of the values.

    Returns
    -------
    order : (R,) int64
        Row order that makes equal rows adjacent.
    same : (R - 1,) bool
        ``same[i]``: rows ``order[i]`` and ``order[i + 1]`` are equal.
    """
    keys = np.asarray(keys, np.int64)
    if n >= 3_000_000_000:                         # pragma: no cover - ids too large to pair in int64
        order = np.lexsort(keys.T[::-1])
        k = keys[order]
        return order, np.all(k[1:] == k[:-1], axis=1)
    pad = np.zeros(len(keys), np.int64)
    cols = [keys[:, c] if c < keys.shape[1] else pad for c in range(4)]
    ka, kb = cols[0] * n + cols[1], cols[2] * n + cols[3]
    order = np.lexsort((kb, ka))
    ka, kb = ka[order], kb[order]
    return order, (ka[1:] == ka[:-1]) & (kb[1:] == kb[:-1])


def unshared_rows(keys: np.ndarray, n: int) -> np.ndarray:
    """Which rows occur exactly once (faces used by one cell only: the boundary).

    Parameters
    ----------
    keys : (R, 2..4) int array
        Sorted point ids per row, values in ``[0, n)``.
    n : int
        Upper bound of the values.

    Returns
    -------
    (R,) bool
    """
    if len(keys) == 0:
        return np.zeros(0, bool)
    order, same = paired_rows(keys, n)
    dup = np.zeros(len(keys), bool)
    dup[1:] |= same
    dup[:-1] |= same
    out = np.empty(len(keys), bool)
    out[order] = ~dup
    return out


def boundary_faces(blocks: Mapping[int, tuple[np.ndarray, np.ndarray]], n_points: int) -> tuple[np.ndarray, np.ndarray]:
    """The boundary facets of cells as triangles: faces of hexahedra (and, separately, of tetrahedra) used
    by exactly one cell, outward for positively oriented cells, quads split in two; triangle and quad cells
    are boundary by themselves.

    Parameters
    ----------
    blocks : mapping CellType -> (ids (M,), connectivity (M, npts))
        The cells of each type and their ids (as :meth:`UnstructuredGrid.cells_of_type` gives them);
        vertices and lines are ignored.
    n_points : int
        Number of points the connectivity refers to.

    Returns
    -------
    faces : (F, 3) int64
        Boundary triangles, grouped by owning cell (ascending).
    owner : (F,) int64
        The id of the cell each triangle comes from.
    """
    tris, owner = [], []
    hid, hconn = blocks.get(CellType.HEXAHEDRON, (np.zeros(0, np.int64), np.zeros((0, 8), np.int64)))
    if len(hid):
        q = hconn[:, HEX_FACES].reshape(-1, 4)
        qo = np.repeat(hid, 6)
        keep = unshared_rows(np.sort(q, axis=1), n_points)
        q, qo = q[keep], qo[keep]
        tris += [q[:, [0, 1, 2]], q[:, [0, 2, 3]]]
        owner += [qo, qo]
    tid, tconn = blocks.get(CellType.TETRA, (np.zeros(0, np.int64), np.zeros((0, 4), np.int64)))
    if len(tid):
        f = tconn[:, TET_FACES].reshape(-1, 3)
        fo = np.repeat(tid, 4)
        keep = unshared_rows(np.sort(f, axis=1), n_points)
        tris.append(f[keep])
        owner.append(fo[keep])
    sid, sconn = blocks.get(CellType.TRIANGLE, (np.zeros(0, np.int64), np.zeros((0, 3), np.int64)))
    if len(sid):
        tris.append(sconn)
        owner.append(sid)
    qid, qconn = blocks.get(CellType.QUAD, (np.zeros(0, np.int64), np.zeros((0, 4), np.int64)))
    if len(qid):
        tris += [qconn[:, [0, 1, 2]], qconn[:, [0, 2, 3]]]
        owner += [qid, qid]
    if not tris:
        return np.zeros((0, 3), np.int64), np.zeros(0, np.int64)
    faces = np.concatenate(tris).astype(np.int64)
    own = np.concatenate(owner).astype(np.int64)
    order = np.argsort(own, kind="stable")
    return faces[order], own[order]


def grid_cell_offsets(dims) -> tuple[str, np.ndarray]:
    """The kind of a structured grid's cells and their corner offsets in index space.

    Parameters
    ----------
    dims : (3,) ints
        Grid points per axis (nx, ny, nz).

    Returns
    -------
    kind : str
        ``"hexahedron"`` (3-D grids), ``"quad"`` (2-D) or ``"line"`` (1-D).
    offsets : (8 | 4 | 2, 3) int
        (di, dj, dk) of each corner from the cell's lowest point, in VTK corner order.
    """
    dims = tuple(int(d) for d in dims)
    live = [a for a in range(3) if dims[a] > 1]
    if len(live) == 3:
        return "hexahedron", HEX_CORNERS.copy()
    if len(live) == 2:
        a, b = live
        offs = np.zeros((4, 3), np.int64)
        for q, (da, db) in enumerate(((0, 0), (1, 0), (1, 1), (0, 1))):
            offs[q, a], offs[q, b] = da, db
        return "quad", offs
    if len(live) == 1:
        offs = np.zeros((2, 3), np.int64)
        offs[1, live[0]] = 1
        return "line", offs
    raise DatasetError(f"grid with dims {dims} has no cells")


def grid_cells(dims, cell_ids: np.ndarray | None = None) -> tuple[str, np.ndarray]:
    """The cells of a structured grid as explicit cells: hexahedra (VTK order) for 3-D grids, quads for
    2-D, lines for 1-D.

    Parameters
    ----------
    dims : (3,) ints
        Grid points per axis (nx, ny, nz).
    cell_ids : (M,) int array, optional
        Flat cell ids (x fastest); default every cell.

    Returns
    -------
    kind : str
        ``"hexahedron"``, ``"quad"`` or ``"line"``.
    connectivity : (M, 8 | 4 | 2) int64
        Flat point ids (x fastest) of each cell's corners.
    """
    dims = tuple(int(d) for d in dims)
    kind, offs = grid_cell_offsets(dims)
    cdims = tuple(max(d - 1, 1) for d in dims)
    nx, ny, _ = dims
    if cell_ids is None:
        cell_ids = np.arange(int(np.prod(cdims)))
    c = np.asarray(cell_ids, np.int64)
    i = c % cdims[0]
    r = c // cdims[0]
    j = r % cdims[1]
    k = r // cdims[1]
    conn = np.stack([(i + o[0]) + nx * ((j + o[1]) + ny * (k + o[2])) for o in offs], axis=1)
    return kind, conn


def grid_triangles(dims) -> tuple[np.ndarray, np.ndarray]:
    """Two triangles per cell of a grid with exactly one dim of size 1 (a slice), wound so every slice
    faces its +axis.

    Parameters
    ----------
    dims : (3,) ints
        Grid points per axis, exactly one of them 1.

    Returns
    -------
    faces : (2Q, 3) int64
        Flat point ids (x fastest); triangles ``2q`` and ``2q + 1`` cover cell ``q``.
    cell : (2Q,) int64
        The flat cell id (x fastest) of each triangle.
    """
    dims = tuple(int(d) for d in dims)
    flat_axes = [a for a in range(3) if dims[a] == 1]
    if len(flat_axes) != 1:
        raise DatasetError(f"grid_surface: needs a grid with exactly one dim of size 1, got dims {dims}")
    ids = np.arange(int(np.prod(dims))).reshape(dims, order="F").squeeze(axis=flat_axes[0])  # (na, nb)
    q00, q10, q11, q01 = ids[:-1, :-1], ids[1:, :-1], ids[1:, 1:], ids[:-1, 1:]
    quads = np.stack([x.reshape(-1, order="F") for x in (q00, q10, q11, q01)], axis=1)
    faces = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]], axis=0)
    if flat_axes[0] == 1:          # in-plane axes (x, z): x × z = −y; wind so every slice faces +axis
        faces = faces[:, ::-1]
    nq = len(quads)
    tri_cell = np.concatenate([np.arange(nq), np.arange(nq)])
    order = np.argsort(tri_cell, kind="stable")
    return faces[order], tri_cell[order]


@njit(cache=True, nogil=True)
def _grid_select(mask, nx, ny, nz, cx, cy, cz, offs):
    """Cells of a structured grid where ``mask`` (flat cell ids, x fastest) is set: their ids, the used
    points (ascending) and the corners renumbered over them, by index arithmetic in one pass."""
    nc = offs.shape[0]
    d = np.empty(nc, np.int64)
    for q in range(nc):
        d[q] = offs[q, 0] + nx * (offs[q, 1] + ny * offs[q, 2])
    npts = nx * ny * nz
    mark = np.zeros(npts, np.uint8)
    k_sel = 0
    for c in range(mask.shape[0]):
        if mask[c]:
            k_sel += 1
    ids = np.empty(k_sel, np.int64)
    t = 0
    c = 0
    for k in range(cz):
        for j in range(cy):
            base = nx * (j + ny * k)
            for i in range(cx):
                if mask[c]:
                    ids[t] = c
                    t += 1
                    p = base + i
                    for q in range(nc):
                        mark[p + d[q]] = 1
                c += 1
    new = np.empty(npts, np.int32)
    u = 0
    for p in range(npts):
        if mark[p]:
            new[p] = u
            u += 1
        else:
            new[p] = -1
    used = np.empty(u, np.int64)
    u = 0
    for p in range(npts):
        if mark[p]:
            used[u] = p
            u += 1
    conn = np.empty((k_sel, nc), np.int32)
    for t in range(k_sel):
        c = ids[t]
        i = c % cx
        r = c // cx
        j = r % cy
        k = r // cy
        p = i + nx * (j + ny * k)
        for q in range(nc):
            conn[t, q] = new[p + d[q]]
    return ids, used, conn


def select_grid_cells(dims, cell_mask: np.ndarray) -> tuple[str, np.ndarray, np.ndarray, np.ndarray]:
    """The cells of a structured grid that ``cell_mask`` keeps, as explicit cells over the points they use:
    what :func:`grid_cells` followed by :func:`compact` gives, by index arithmetic in one pass (no sort,
    no per-cell Python work).

    Parameters
    ----------
    dims : (3,) ints
        Grid points per axis (nx, ny, nz).
    cell_mask : (C,) bool
        Per flat cell id (x fastest), whether to keep the cell; ``C = prod(max(d - 1, 1))``.

    Returns
    -------
    kind : str
        ``"hexahedron"``, ``"quad"`` or ``"line"``.
    ids : (K,) int64
        The kept flat cell ids, ascending.
    used : (U,) int64
        The flat point ids (x fastest) the kept cells use, ascending: output point ``u`` is grid point
        ``used[u]``.
    connectivity : (K, 8 | 4 | 2) int32
        The kept cells' corners (VTK order) over the output points.
    """
    dims = tuple(int(d) for d in dims)
    kind, offs = grid_cell_offsets(dims)
    cdims = tuple(max(d - 1, 1) for d in dims)
    m = np.asarray(cell_mask)
    if m.shape != (int(np.prod(cdims)),):
        raise DatasetError(f"select_grid_cells: cell_mask must have shape ({int(np.prod(cdims))},) for dims {dims}, "
                           f"got {m.shape}")
    if int(np.prod(dims)) >= 2**31:           # pragma: no cover - beyond the supported grid size
        raise DatasetError(f"select_grid_cells: dims {dims} exceed the supported grid size")
    ids, used, conn = _grid_select(m.view(np.uint8) if m.dtype == np.bool_ else m.astype(np.uint8), *dims,
                                   *cdims, offs.astype(np.int64))
    return kind, ids, used, conn


def compact(connectivity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Renumber the points that cells use to ``0 .. U-1`` (drop the unused ones).

    A mark-and-count pass over the ids (O(K + max id), no sort) when the ids are dense enough, else
    ``np.unique``; both give the same answer.

    Parameters
    ----------
    connectivity : int array, any shape
        Point ids of cells (non-negative).

    Returns
    -------
    used : (U,) int64
        The used point ids, ascending: new point ``u`` is old point ``used[u]`` (an index map).
    connectivity : int array, the input's shape
        The same cells over the new point ids (int32 when U fits, else int64).
    """
    c = np.asarray(connectivity)
    flat = c.reshape(-1)
    if flat.size == 0:
        return np.zeros(0, np.int64), np.zeros(c.shape, np.int32)
    hi = int(flat.max())
    if int(flat.min()) < 0 or hi >= 4 * flat.size + 1024:
        used, inv = np.unique(flat, return_inverse=True)
        return used.astype(np.int64), inv.reshape(c.shape)
    mark = np.zeros(hi + 1, bool)
    mark[flat] = True
    used = np.flatnonzero(mark)
    new = np.full(hi + 1, -1, np.int32 if len(used) < 2**31 else np.int64)
    new[used] = np.arange(len(used), dtype=new.dtype)
    return used, new[c]


@njit(cache=True, nogil=True)
def _subset(conn, offsets, ids, n_points):
    k = ids.shape[0]
    new_off = np.empty(k + 1, np.int64)
    new_off[0] = 0
    for t in range(k):
        c = ids[t]
        new_off[t + 1] = new_off[t] + offsets[c + 1] - offsets[c]
    out = np.empty(new_off[k], np.int32)
    mark = np.zeros(n_points, np.uint8)
    for t in range(k):
        c = ids[t]
        o = new_off[t]
        for s in range(offsets[c], offsets[c + 1]):
            p = conn[s]
            out[o] = p
            mark[p] = 1
            o += 1
    new = np.empty(n_points, np.int32)
    u = 0
    for p in range(n_points):
        new[p] = u
        u += mark[p]
    used = np.empty(u, np.int64)
    for p in range(n_points):
        if mark[p]:
            used[new[p]] = p
    for s in range(out.shape[0]):
        out[s] = new[out[s]]
    return out, new_off, used


def subset_connectivity(connectivity: np.ndarray, offsets: np.ndarray, cell_ids: np.ndarray,
                        n_points: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Some cells of a VTK-style cell array (flat connectivity and offsets), over the points they use: one
    gather of the cells' point runs and a mark-and-count renumbering, in one numba pass each.

    Parameters
    ----------
    connectivity : (K,) int array
        Point ids of every cell, cell after cell, in ``[0, n_points)``.
    offsets : (M + 1,) int array
        Cell ``c`` is ``connectivity[offsets[c]:offsets[c + 1]]``.
    cell_ids : (C,) int array
        The cells to keep, in output order (ids in ``[0, M)``).
    n_points : int
        Number of points the connectivity refers to.

    Returns
    -------
    connectivity : (K',) int32
        The kept cells' point ids over the used points.
    offsets : (C + 1,) int64
    used : (U,) int64
        The used point ids, ascending: new point ``u`` is old point ``used[u]``.
    """
    ids = np.asarray(cell_ids, np.int64)
    off = np.asarray(offsets, np.int64)
    if len(ids) and (int(ids.min()) < 0 or int(ids.max()) >= len(off) - 1):
        raise DatasetError(f"subset_connectivity: cell ids must lie in [0, {len(off) - 1})")
    return _subset(np.asarray(connectivity), off, ids, int(n_points))


def face_edges(faces: np.ndarray) -> np.ndarray:
    """Every edge of every triangle, as drawn (each interior edge twice).

    Parameters
    ----------
    faces : (M, 3) int array

    Returns
    -------
    (3M, 2) int array
        Edges ``(f0, f1)`` of all faces, then ``(f1, f2)``, then ``(f2, f0)``.
    """
    f = np.asarray(faces)
    return np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])


def unique_edges(faces: np.ndarray) -> np.ndarray:
    """The distinct edges of triangles (a wireframe).

    Parameters
    ----------
    faces : (M, 3) int array

    Returns
    -------
    (E, 2) int64
        Each edge once, as (low id, high id), sorted.
    """
    e = np.sort(face_edges(faces).astype(np.int64), axis=1)
    if len(e) == 0:
        return np.zeros((0, 2), np.int64)
    return np.unique(e, axis=0)


def cell_entity_keys(blocks, connectivity: str) -> tuple[np.ndarray, np.ndarray]:
    """The entities (vertices, edges or faces) through which cells connect.

    Parameters
    ----------
    blocks : iterable of (cell type, ids (M,), connectivity (M, npts))
        Homogeneous cell blocks (a polygon block: polygons of one corner count).
    connectivity : {'vertex', 'edge', 'face'}
        What two cells must share to be adjacent; for 2-D cells a face is an edge, for lines and vertices
        a vertex.

    Returns
    -------
    cell : (E,) int64
        The cell each entity belongs to.
    key : (E, 4) int64
        The entity's sorted point ids, padded with -1.
    """
    cells_out, keys_out = [], []
    for ct, ids, conn in blocks:
        conn = np.asarray(conn, np.int64)
        for e in _entities(ct, conn.shape[1], connectivity):
            k = np.full((len(ids), 4), -1, np.int64)
            k[:, :len(e)] = np.sort(conn[:, list(e)], axis=1)
            keys_out.append(k)
            cells_out.append(np.asarray(ids, np.int64))
    if not keys_out:
        return np.zeros(0, np.int64), np.zeros((0, 4), np.int64)
    return np.concatenate(cells_out), np.concatenate(keys_out)


@njit(cache=True, nogil=True)
def _find(parent, x):
    while parent[x] != x:
        parent[x] = parent[parent[x]]          # path halving
        x = parent[x]
    return x


@njit(cache=True, nogil=True)
def _union(parent, a, b):
    ra = _find(parent, a)
    rb = _find(parent, b)
    if ra < rb:                                # the root is the component's lowest cell id
        parent[rb] = ra
    elif rb < ra:
        parent[ra] = rb


@njit(cache=True, nogil=True)
def _labels(parent):
    """Labels 0.. in order of each component's lowest cell id (its root)."""
    m = parent.shape[0]
    lab = np.empty(m, np.int64)
    n = 0
    for c in range(m):
        r = _find(parent, c)
        if r == c:
            lab[c] = n
            n += 1
        else:
            lab[c] = lab[r]
    return lab


@njit(cache=True, nogil=True)
def _components_by_vertex(cells, n_points):
    """Union-find over the cells (rows of ``cells``, corners padded with -1): the first cell seen at a
    point owns it, every later cell at that point joins the owner's component."""
    m = cells.shape[0]
    parent = np.arange(m)
    owner = np.full(n_points, -1, np.int64)
    for c in range(m):
        for q in range(cells.shape[1]):
            p = cells[c, q]
            if p < 0:
                break
            o = owner[p]
            if o < 0:
                owner[p] = c
            else:
                _union(parent, o, c)
    return _labels(parent)


@njit(cache=True, nogil=True)
def _entity_key(cells, c, ent, n, key):
    """Sorted point ids of local entity ``ent[:n]`` of cell ``c`` into ``key[:n]``."""
    for t in range(n):
        v = cells[c, ent[t]]
        u = t
        while u > 0 and key[u - 1] > v:        # insertion sort, n <= 4
            key[u] = key[u - 1]
            u -= 1
        key[u] = v


@njit(cache=True, nogil=True)
def _components_by_entity(cells, tcode, ents, ent_len, n_ent, n_points):
    """Union-find over the cells joined through shared entities (edges or faces): a vertex -> cell
    incidence (CSR) is built once; for each entity of a cell, the cells at its lowest vertex are the
    candidates, and a candidate joins when it has the same entity."""
    m = cells.shape[0]
    w = cells.shape[1]
    start = np.zeros(n_points + 1, np.int64)
    for c in range(m):
        for q in range(w):
            p = cells[c, q]
            if p < 0:
                break
            start[p + 1] += 1
    for p in range(n_points):
        start[p + 1] += start[p]
    fill = start[:-1].copy()
    inc = np.empty(start[n_points], np.int64)
    for c in range(m):                         # each point's list ascends
        for q in range(w):
            p = cells[c, q]
            if p < 0:
                break
            inc[fill[p]] = c
            fill[p] += 1
    parent = np.arange(m)
    key = np.empty(4, np.int64)
    key2 = np.empty(4, np.int64)
    for c in range(m):
        tc = tcode[c]
        if tc < 0:
            continue
        for e in range(n_ent[tc]):
            n = ent_len[tc, e]
            _entity_key(cells, c, ents[tc, e], n, key)
            v = key[0]
            last = -1
            for s in range(start[v], start[v + 1]):
                c2 = inc[s]
                if c2 <= c or c2 == last:      # pairs are seen from their lower cell
                    continue
                last = c2
                if _find(parent, c2) == _find(parent, c):
                    continue
                t2 = tcode[c2]
                hit = False
                for e2 in range(n_ent[t2]):
                    if ent_len[t2, e2] != n:
                        continue
                    _entity_key(cells, c2, ents[t2, e2], n, key2)
                    same = True
                    for t in range(n):
                        if key2[t] != key[t]:
                            same = False
                            break
                    if same:
                        hit = True
                        break
                if hit:
                    _union(parent, c, c2)
    return _labels(parent)


def _entities(ct: int, width: int, connectivity: str) -> list[tuple[int, ...]]:
    """Local entities of a cell type; ``width`` is the number of corners (that of a polygon block)."""
    d = CELL_DIM[ct]
    if connectivity == "vertex" or d <= 1:
        return [(q,) for q in range(CELL_NPOINTS.get(ct, width))]
    if connectivity == "edge" or d == 2:
        edges = _ring_edges(width) if ct == CellType.POLYGON else CELL_EDGES[ct]
        return [tuple(int(v) for v in e) for e in edges]
    return [tuple(int(v) for v in f) for f in CELL_FACES[ct]]


def cell_components(n_cells: int, blocks, connectivity: str) -> np.ndarray:
    """Connected components of cells that share a vertex, an edge or a face.

    Union-find over the cells in numba, no per-cell Python work: with ``'vertex'`` the first cell seen
    at a point owns it and every later cell there joins the owner; with ``'edge'`` / ``'face'`` a vertex
    -> cell incidence is built once and a cell joins the cells at the lowest vertex of each of its
    entities that have the same entity. Cells in no block are components of their own.

    Parameters
    ----------
    n_cells : int
        Number of cells (ids in ``blocks`` lie in ``[0, n_cells)``).
    blocks : iterable of (cell type, ids (M,), connectivity (M, npts))
    connectivity : {'vertex', 'edge', 'face'}
        See :func:`cell_entity_keys`.

    Returns
    -------
    (n_cells,) int64
        Component label per cell, ``0 .. n_components - 1`` in order of first appearance of the
        component's lowest cell id.
    """
    if connectivity not in ("vertex", "edge", "face"):
        raise DatasetError(f"cell_components: connectivity must be vertex, edge or face, got {connectivity!r}")
    m = int(n_cells)
    blocks = [(int(ct), np.asarray(ids, np.int64), np.asarray(conn)) for ct, ids, conn in blocks]
    blocks = [b for b in blocks if len(b[1])]
    if m == 0:
        return np.zeros(0, np.int64)
    types = sorted({(ct, conn.shape[1]) for ct, _, conn in blocks})   # a polygon block per corner count
    tindex = {key: t for t, key in enumerate(types)}
    if len(blocks) == 1 and len(blocks[0][1]) == m and np.array_equal(blocks[0][1], np.arange(m)):
        cells = blocks[0][2]                   # one block in cell order: its connectivity as it is
        tcode = np.zeros(m, np.int64)
    else:
        width = max((w for _, w in types), default=1)
        cells = np.full((m, width), -1, np.int64)
        tcode = np.full(m, -1, np.int64)
        for ct, ids, conn in blocks:
            cells[ids, :conn.shape[1]] = conn
            tcode[ids] = tindex[(ct, conn.shape[1])]
    n_points = int(cells.max()) + 1 if cells.size else 0
    if cells.size and int(cells.min()) < -1:
        raise DatasetError("cell_components: negative point ids in the connectivity")
    if n_points == 0:
        return np.arange(m, dtype=np.int64)
    if connectivity == "vertex":
        return _components_by_vertex(cells, n_points)
    tables = [_entities(ct, w, connectivity) for ct, w in types]
    n_max = max(len(tb) for tb in tables)
    ents = np.zeros((len(types), n_max, 4), np.int64)
    ent_len = np.zeros((len(types), n_max), np.int64)
    n_ent = np.array([len(tb) for tb in tables], np.int64)
    for t, tb in enumerate(tables):
        for e, ent in enumerate(tb):
            ents[t, e, :len(ent)] = ent
            ent_len[t, e] = len(ent)
    return _components_by_entity(cells, tcode, ents, ent_len, n_ent, n_points)

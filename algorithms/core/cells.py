"""Cell tables and topology: corner, edge and face tables of the VTK cell types, the cells of a structured
grid, shared-face pairing, boundary facets, edges and cell adjacency.

Tables use local corner ids of VTK's vertex order; a *cube* numbering (``c = dx + 2 dy + 4 dz``) is used by
marching cubes and box outlines. Everything here is arrays in, arrays out.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components as _scipy_components

from .datasets import CELL_NPOINTS, CellType, DatasetError

__all__ = [
    "CUBE_CORNERS", "CUBE_EDGES", "HEX_CORNERS", "HEX_FACES", "HEX_EDGES", "TET_FACES", "TET_EDGES",
    "CELL_EDGES", "CELL_FACES", "CELL_DIM",
    "paired_rows", "unshared_rows", "boundary_faces", "compact", "grid_cell_offsets", "grid_cells",
    "grid_triangles", "face_edges", "unique_edges", "cell_entity_keys", "cell_components",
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
CELL_DIM = {CellType.VERTEX: 0, CellType.LINE: 1, CellType.TRIANGLE: 2, CellType.QUAD: 2,
            CellType.TETRA: 3, CellType.HEXAHEDRON: 3}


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


def compact(connectivity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Renumber the points that cells use to ``0 .. U-1`` (drop the unused ones).

    Parameters
    ----------
    connectivity : int array, any shape
        Point ids of cells.

    Returns
    -------
    used : (U,) int
        The used point ids, ascending: new point ``u`` is old point ``used[u]`` (an index map).
    connectivity : int array, the input's shape
        The same cells over the new point ids.
    """
    c = np.asarray(connectivity)
    used, inv = np.unique(c.reshape(-1), return_inverse=True)
    return used, inv.reshape(c.shape)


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
        Homogeneous cell blocks.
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
        d = CELL_DIM[ct]
        if connectivity == "vertex" or d <= 1:
            ents = [(q,) for q in range(CELL_NPOINTS[ct])]
        elif connectivity == "edge" or d == 2:
            ents = [tuple(e) for e in CELL_EDGES[ct]]
        else:
            ents = [tuple(f) for f in CELL_FACES[ct]]
        for e in ents:
            k = np.full((len(ids), 4), -1, np.int64)
            k[:, :len(e)] = np.sort(conn[:, list(e)], axis=1)
            keys_out.append(k)
            cells_out.append(np.asarray(ids, np.int64))
    if not keys_out:
        return np.zeros(0, np.int64), np.zeros((0, 4), np.int64)
    return np.concatenate(cells_out), np.concatenate(keys_out)


def cell_components(n_cells: int, blocks, connectivity: str) -> np.ndarray:
    """Connected components of cells that share a vertex, an edge or a face.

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
    m = int(n_cells)
    cid, keys = cell_entity_keys(blocks, connectivity)
    if len(keys):
        _, kid = np.unique(keys, axis=0, return_inverse=True)
        kid = kid.reshape(-1)
        nk = int(kid.max()) + 1
    else:
        kid, nk = np.zeros(0, np.int64), 0
    g = coo_matrix((np.ones(len(cid), np.int8), (cid, m + kid)), shape=(m + nk, m + nk)).tocsr()
    _, lab = _scipy_components(g, directed=False)
    _, lab = np.unique(lab[:m], return_inverse=True)
    return lab.reshape(-1).astype(np.int64)

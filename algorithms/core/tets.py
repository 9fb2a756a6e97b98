"""Tetrahedra from volume cells: the 6-tet (Kuhn) split of hexahedra, the check whether it conforms across
shared faces, the always-conforming 24-tet split, and extending point arrays to the centre points the
latter adds, and the grids' cell blocks cached per type (:func:`cell_block`). Contouring and probing
no longer split hexahedra (marching hexahedra, trilinear probing); the splits remain for users who need
tetrahedra.
"""
from __future__ import annotations

import itertools

import numpy as np

from .cells import HEX_CORNERS, HEX_FACES, paired_rows
from .datasets import CELL_NPOINTS, CellType, UnstructuredGrid

__all__ = ["HEX_TETS", "hex_tets", "cells_to_tets", "hex_split_conforms", "conforming_hex_tets", "volume_tets",
           "extend_to_centres", "cell_block"]


def _hex_to_tets_table() -> np.ndarray:
    """The 6 tetrahedra of the Kuhn split of a VTK hexahedron along its diagonal 0–6 (each face is cut
    along the diagonal through its corner nearest corner 0, so face-sharing hexes of a structured
    grid agree); tets are positively oriented."""
    lookup = {tuple(c): i for i, c in enumerate(HEX_CORNERS)}
    tets = []
    for perm in itertools.permutations(range(3)):
        p = np.zeros(3, int)
        ids = [lookup[tuple(p)]]
        for ax in perm:
            p = p.copy()
            p[ax] = 1
            ids.append(lookup[tuple(p)])
        a, b, c, d = (HEX_CORNERS[i] for i in ids)
        if np.dot(np.cross(b - a, c - a), d - a) < 0:
            ids[1], ids[2] = ids[2], ids[1]
        tets.append(ids)
    return np.array(tets)


#: (6, 4) local corners of the 6 positively oriented tets of the 0–6 split of a VTK hexahedron
HEX_TETS = _hex_to_tets_table()


def hex_tets(hexes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The 0–6 split of hexahedra.

    Parameters
    ----------
    hexes : (H, 8) int array
        VTK-ordered corner point ids.

    Returns
    -------
    tets : (6H, 4) int64
        Point ids, positively oriented for positively oriented hexes.
    parent : (6H,) int64
        Row of ``hexes`` each tet comes from.
    """
    hexes = np.asarray(hexes, np.int64)
    return hexes[:, HEX_TETS].reshape(-1, 4), np.repeat(np.arange(len(hexes)), 6)


def cells_to_tets(ug: UnstructuredGrid) -> tuple[np.ndarray, np.ndarray]:
    """Tetrahedra of the tetra and hexahedron cells of an UnstructuredGrid (hexahedra split by
    :func:`hex_tets`).

    Parameters
    ----------
    ug : UnstructuredGrid

    Returns
    -------
    tets : (T, 4) int64
        Point ids.
    parent : (T,) int64
        Cell id each tet comes from.
    """
    tets, parent = [], []
    ids, conn = ug.cells_of_type(CellType.TETRA)
    tets.append(conn)
    parent.append(ids)
    ids, conn = ug.cells_of_type(CellType.HEXAHEDRON)
    if len(ids):
        tets.append(conn[:, HEX_TETS].reshape(-1, 4))
        parent.append(np.repeat(ids, 6))
    return np.concatenate(tets).astype(np.int64), np.concatenate(parent).astype(np.int64)


def _kuhn_face_diagonals() -> np.ndarray:
    """(6, 2): the diagonal the 0–6 split cuts each hex face along (local corner ids)."""
    edges = {tuple(sorted((int(a), int(b)))) for t in HEX_TETS for a in t for b in t if a != b}
    out = []
    for f in HEX_FACES:
        d = (f[0], f[2]) if tuple(sorted((int(f[0]), int(f[2])))) in edges else (f[1], f[3])
        out.append(d)
    return np.array(out)


_HEX_FACE_DIAG = _kuhn_face_diagonals()


def hex_split_conforms(hexes: np.ndarray) -> bool:
    """Whether the 0–6 split cuts each face shared by two hexahedra along the same diagonal in both
    (true for hexes from structured grids; hexes numbered independently, e.g. by a mesher, may disagree,
    and the split would then leave cracks).

    Parameters
    ----------
    hexes : (H, 8) int array
        VTK-ordered corner point ids.

    Returns
    -------
    bool
    """
    hexes = np.asarray(hexes, np.int64)
    if len(hexes) < 2:
        return True
    keys = np.sort(hexes[:, HEX_FACES], axis=2).reshape(-1, 4)
    diag = np.sort(hexes[:, _HEX_FACE_DIAG], axis=2).reshape(-1, 2)
    order, same = paired_rows(keys, int(hexes.max()) + 1)
    d = diag[order]
    return bool(np.all(d[1:][same] == d[:-1][same]))


def conforming_hex_tets(points: np.ndarray, hexes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                                         np.ndarray]:
    """A split of hexahedra into tetrahedra that conforms across shared faces whatever their numbering:
    each face is cut into 4 triangles around its centre (shared by both hexes), each joined to the hex
    centre (24 tets per hex).

    Parameters
    ----------
    points : (N, 3) array
        The points ``hexes`` refers to (only their count is used).
    hexes : (H, 8) int array
        VTK-ordered corner point ids.

    Returns
    -------
    tets : (24H, 4) int64
        Point ids; ids ``>= N`` are added centre points: ``N + f`` the mean of ``face_corners[f]``,
        ``N + F + h`` the mean of ``cell_corners[h]``.
    parent : (24H,) int64
        Row of ``hexes`` each tet comes from.
    face_corners : (F, 4) int64
        The distinct hex faces.
    cell_corners : (H, 8) int64
        The hexes.
    """
    hexes = np.asarray(hexes, np.int64)
    n, H = len(points), len(hexes)
    fc = hexes[:, HEX_FACES]                                     # (H, 6, 4)
    keys = np.sort(fc, axis=2).reshape(-1, 4)
    _, first, inv = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    inv = inv.reshape(H, 6)
    face_corners = fc.reshape(-1, 4)[first]
    F = len(face_corners)
    fid = n + inv                                                # (H, 6) face-centre point ids
    cid = n + F + np.arange(H)                                   # (H,) cell-centre point ids
    a = fc
    b = np.roll(fc, -1, axis=2)
    tets = np.stack([a, b, np.repeat(fid[:, :, None], 4, axis=2), np.broadcast_to(cid[:, None, None], a.shape)],
                    axis=3).reshape(-1, 4)
    parent = np.repeat(np.arange(H), 24)
    return tets.astype(np.int64), parent, face_corners, hexes


def volume_tets(ug: UnstructuredGrid) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray] | None]:
    """Tetrahedra of the volume cells of an UnstructuredGrid for contouring and probing, conforming across
    shared faces: hexahedra take the 0–6 split when it conforms (:func:`hex_split_conforms`), else the
    24-tet split of :func:`conforming_hex_tets`.

    Parameters
    ----------
    ug : UnstructuredGrid

    Returns
    -------
    tets : (T, 4) int64
        Point ids (ids ``>= ug.n_points`` are added centre points, see ``ext``).
    parent : (T,) int64
        Cell id each tet comes from.
    ext : (face_corners (F, 4), cell_corners (H, 8)) or None
        How to extend point arrays to the added centre points (:func:`extend_to_centres`); None when no
        points were added.
    """
    tets, parent = cells_to_tets(ug)
    hex_ids, hexes = ug.cells_of_type(CellType.HEXAHEDRON)
    if not len(hex_ids) or hex_split_conforms(np.asarray(hexes, np.int64)):
        return tets, parent, None
    tet_ids, tet_conn = ug.cells_of_type(CellType.TETRA)
    htets, hpar, fcor, ccor = conforming_hex_tets(ug.points, np.asarray(hexes, np.int64))
    tets = np.concatenate([np.asarray(tet_conn, np.int64).reshape(-1, 4), htets])
    parent = np.concatenate([tet_ids, hex_ids[hpar]]).astype(np.int64)
    return tets, parent, (fcor, ccor)


def extend_to_centres(a: np.ndarray, face_corners: np.ndarray, cell_corners: np.ndarray) -> np.ndarray:
    """A point array extended to the centre points of :func:`conforming_hex_tets`: the face centres'
    values (mean of their 4 corners), then the cell centres' (mean of 8).

    Parameters
    ----------
    a : (N,) or (N, C) array
        Per-point values (coordinates, attributes).
    face_corners : (F, 4) int array
    cell_corners : (H, 8) int array

    Returns
    -------
    (N + F + H,) or (N + F + H, C) float64
    """
    a = np.asarray(a)
    f = a[face_corners].astype(np.float64).mean(axis=1)
    c = a[cell_corners].astype(np.float64).mean(axis=1)
    return np.concatenate([a.astype(np.float64), f, c])


def cell_block(ug: UnstructuredGrid, cell_type: int) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`UnstructuredGrid.cells_of_type`, computed once per grid and cached on it (a read-only view of
    the connectivity when every cell has that type, no copy).

    Parameters
    ----------
    ug : UnstructuredGrid
    cell_type : int
        A :class:`~splatview.algorithms.core.datasets.CellType` code.

    Returns
    -------
    ids : (k,) int64
        The cells' ids.
    connectivity : (k, npts) int array
        Their point ids (read-only).
    """
    def compute():
        npts = CELL_NPOINTS[cell_type]
        ct = ug.cell_types
        if len(ct) and ct[0] == cell_type and ct[-1] == cell_type and bool((ct == cell_type).all()):
            ids = np.arange(len(ct), dtype=np.int64)
            ids.setflags(write=False)
            return ids, ug.connectivity.reshape(-1, npts)
        ids, conn = ug.cells_of_type(cell_type)
        ids = ids.astype(np.int64)
        ids.setflags(write=False)
        conn.setflags(write=False)
        return ids, conn
    return ug.cached(("cell_block", int(cell_type)), compute)

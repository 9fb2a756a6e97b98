"""A static cell locator: which volume cell (tetrahedron or hexahedron) contains a point, and its
interpolation weights there.

The index is built once per source (O(cells)) and cached on the dataset (:func:`cell_locator`; datasets
are immutable): a uniform bin grid over the cells' bounding boxes in CSR layout (``starts`` per bin,
``items`` the cells whose box touches it). A query looks only at the cells listed in its bin, rejects
those whose box misses it, and tests the rest by their own parametric inverse: barycentric coordinates
for tetrahedra, trilinear coordinates by Newton's method for hexahedra (VTK corner order). The cost of
a query is the number of cells in its bin, not the number of cells.
"""
from __future__ import annotations

import numpy as np

from .cells import grid_cells
from .datasets import CellType, DatasetError, StructuredGrid, UnstructuredGrid
from .tets import cell_block

try:
    from numba import njit
except ImportError:  # pragma: no cover
    njit = None

__all__ = ["CellLocator", "cell_locator"]

#: entries (cell, bin) the index may hold: 16 per cell plus a floor; boxes spanning many bins (slivers)
#: coarsen the bin grid instead of growing the index
_ENTRIES_PER_CELL = 16


if njit is not None:

    @njit(cache=True, nogil=True)
    def _boxes(points, conn, nvert, tol, out):
        for c in range(conn.shape[0]):
            p = points[conn[c, 0]]
            x0 = x1 = np.float64(p[0])
            y0 = y1 = np.float64(p[1])
            z0 = z1 = np.float64(p[2])
            for k in range(1, nvert[c]):
                p = points[conn[c, k]]
                x0 = min(x0, p[0])
                x1 = max(x1, p[0])
                y0 = min(y0, p[1])
                y1 = max(y1, p[1])
                z0 = min(z0, p[2])
                z1 = max(z1, p[2])
            out[c, 0] = x0 - tol
            out[c, 1] = y0 - tol
            out[c, 2] = z0 - tol
            out[c, 3] = x1 + tol
            out[c, 4] = y1 + tol
            out[c, 5] = z1 + tol

    @njit(cache=True, nogil=True)
    def _entries(boxes, lo, inv, nb):
        tot = 0
        for c in range(boxes.shape[0]):
            m = 1
            for a in range(3):
                i0 = min(max(int(np.floor((boxes[c, a] - lo[a]) * inv[a])), 0), nb[a] - 1)
                i1 = min(max(int(np.floor((boxes[c, 3 + a] - lo[a]) * inv[a])), 0), nb[a] - 1)
                m *= i1 - i0 + 1
            tot += m
        return tot

    @njit(cache=True, nogil=True)
    def _bin_cells(boxes, lo, inv, nb):
        C = boxes.shape[0]
        nbins = nb[0] * nb[1] * nb[2]
        starts = np.zeros(nbins + 1, np.int64)
        rng = np.empty((C, 6), np.int32)
        for c in range(C):
            for a in range(3):
                rng[c, a] = min(max(int(np.floor((boxes[c, a] - lo[a]) * inv[a])), 0), nb[a] - 1)
                rng[c, 3 + a] = min(max(int(np.floor((boxes[c, 3 + a] - lo[a]) * inv[a])), 0), nb[a] - 1)
            for k in range(rng[c, 2], rng[c, 5] + 1):
                for j in range(rng[c, 1], rng[c, 4] + 1):
                    for i in range(rng[c, 0], rng[c, 3] + 1):
                        starts[1 + i + nb[0] * (j + nb[1] * k)] += 1
        for b in range(nbins):
            starts[b + 1] += starts[b]
        fill = starts[:-1].copy()
        items = np.empty(starts[nbins], np.int32)
        for c in range(C):
            for k in range(rng[c, 2], rng[c, 5] + 1):
                for j in range(rng[c, 1], rng[c, 4] + 1):
                    for i in range(rng[c, 0], rng[c, 3] + 1):
                        b = i + nb[0] * (j + nb[1] * k)
                        items[fill[b]] = c
                        fill[b] += 1
        return starts, items

    @njit(cache=True, nogil=True)
    def _det3(j):
        return (j[0, 0] * (j[1, 1] * j[2, 2] - j[1, 2] * j[2, 1])
                - j[0, 1] * (j[1, 0] * j[2, 2] - j[1, 2] * j[2, 0])
                + j[0, 2] * (j[1, 0] * j[2, 1] - j[1, 1] * j[2, 0]))

    @njit(cache=True, nogil=True)
    def _solve3(j, r, out):
        """out = j^-1 r by Cramer's rule; False when j is singular relative to its size."""
        d = _det3(j)
        s = 0.0
        for a in range(3):
            for b in range(3):
                s = max(s, abs(j[a, b]))
        if not (abs(d) > 1e-13 * s * s * s) or s == 0.0:
            return False
        for col in range(3):
            m00 = r[0] if col == 0 else j[0, 0]
            m10 = r[1] if col == 0 else j[1, 0]
            m20 = r[2] if col == 0 else j[2, 0]
            m01 = r[0] if col == 1 else j[0, 1]
            m11 = r[1] if col == 1 else j[1, 1]
            m21 = r[2] if col == 1 else j[2, 1]
            m02 = r[0] if col == 2 else j[0, 2]
            m12 = r[1] if col == 2 else j[1, 2]
            m22 = r[2] if col == 2 else j[2, 2]
            out[col] = (m00 * (m11 * m22 - m12 * m21) - m01 * (m10 * m22 - m12 * m20)
                        + m02 * (m10 * m21 - m11 * m20)) / d
        return True

    @njit(cache=True, nogil=True)
    def _hex_inverse(points, cell, q, w, j, r, d):
        """Trilinear coordinates of q in a VTK hexahedron by Newton's method (from the centre); writes
        the 8 weights into w and returns how far inside it is (min of the coordinates and their
        complements, negative outside; -inf when Newton fails)."""
        u = 0.5
        v = 0.5
        s = 0.5
        ok = False
        for _ in range(30):
            for a in range(3):
                r[a] = -q[a]
                j[a, 0] = 0.0
                j[a, 1] = 0.0
                j[a, 2] = 0.0
            for c in range(8):
                cx = 1.0 if (c == 1 or c == 2 or c == 5 or c == 6) else 0.0
                cy = 1.0 if (c == 2 or c == 3 or c == 6 or c == 7) else 0.0
                cz = 1.0 if c >= 4 else 0.0
                fx = u if cx > 0 else 1.0 - u
                fy = v if cy > 0 else 1.0 - v
                fz = s if cz > 0 else 1.0 - s
                gx = 1.0 if cx > 0 else -1.0
                gy = 1.0 if cy > 0 else -1.0
                gz = 1.0 if cz > 0 else -1.0
                p = points[cell[c]]
                nn = fx * fy * fz
                du = gx * fy * fz
                dv = fx * gy * fz
                ds = fx * fy * gz
                for a in range(3):
                    x = np.float64(p[a])
                    r[a] += nn * x
                    j[a, 0] += du * x
                    j[a, 1] += dv * x
                    j[a, 2] += ds * x
            if not _solve3(j, r, d):
                return -np.inf
            u -= d[0]
            v -= d[1]
            s -= d[2]
            if abs(u) > 1e3 or abs(v) > 1e3 or abs(s) > 1e3:
                return -np.inf
            if max(abs(d[0]), max(abs(d[1]), abs(d[2]))) < 1e-12:
                ok = True
                break
        if not ok:
            return -np.inf
        for c in range(8):
            cx = c == 1 or c == 2 or c == 5 or c == 6
            cy = c == 2 or c == 3 or c == 6 or c == 7
            cz = c >= 4
            w[c] = (u if cx else 1.0 - u) * (v if cy else 1.0 - v) * (s if cz else 1.0 - s)
        return min(min(min(u, 1.0 - u), min(v, 1.0 - v)), min(s, 1.0 - s))

    @njit(cache=True, nogil=True)
    def _tet_inverse(points, cell, q, w, j, r, d):
        """Barycentric coordinates of q in a tetrahedron into w[:4] (w[4:] = 0); returns the smallest
        (negative outside, -inf for a flat tet)."""
        p0 = points[cell[0]]
        for a in range(3):
            r[a] = q[a] - p0[a]
            for b in range(3):
                j[a, b] = np.float64(points[cell[b + 1], a]) - p0[a]
        if not _solve3(j, r, d):
            return -np.inf
        w[1] = d[0]
        w[2] = d[1]
        w[3] = d[2]
        w[0] = 1.0 - d[0] - d[1] - d[2]
        for c in range(4, 8):
            w[c] = 0.0
        return min(min(w[0], w[1]), min(w[2], w[3]))

    @njit(cache=True, nogil=True)
    def _locate(q, points, conn, nvert, boxes, lo, inv, nb, starts, items, eps, cell_out, w_out):
        j = np.empty((3, 3))
        r = np.empty(3)
        d = np.empty(3)
        w = np.empty(8)
        qq = np.empty(3)
        bi = np.empty(3, np.int64)
        for p in range(q.shape[0]):
            cell_out[p] = -1
            inside = True
            for a in range(3):
                qq[a] = q[p, a]
                c = int(np.floor((qq[a] - lo[a]) * inv[a]))
                if c < 0 or c >= nb[a]:
                    inside = False
                bi[a] = c
            if not inside:
                continue
            b = bi[0] + nb[0] * (bi[1] + nb[1] * bi[2])
            best = -np.inf
            for k in range(starts[b], starts[b + 1]):
                c = items[k]
                if (qq[0] < boxes[c, 0] or qq[0] > boxes[c, 3] or qq[1] < boxes[c, 1] or qq[1] > boxes[c, 4]
                        or qq[2] < boxes[c, 2] or qq[2] > boxes[c, 5]):
                    continue
                if nvert[c] == 8:
                    m = _hex_inverse(points, conn[c], qq, w, j, r, d)
                else:
                    m = _tet_inverse(points, conn[c], qq, w, j, r, d)
                if m > best:                       # keep the cell the point is most inside
                    best = m
                    cell_out[p] = c
                    for u in range(8):
                        w_out[p, u] = w[u]
                    if m >= 0.0:
                        break
            if best < -eps:
                cell_out[p] = -1


class CellLocator:
    """A uniform-bin index over the bounding boxes of tetrahedra and hexahedra (CSR layout), queried
    by each candidate cell's parametric inverse.

    Parameters
    ----------
    points : (N, 3) float array
        Corner positions.
    cells : (C, 8) int array
        Corner point ids: hexahedra in VTK order; a tetrahedron uses its first 4 entries.
    n_vertices : (C,) int array
        4 (tetrahedron) or 8 (hexahedron) per cell.
    cell_ids : (C,) int array, optional
        The dataset's id of each row (default ``arange(C)``).

    Attributes
    ----------
    points, cells, n_vertices, cell_ids : the arrays above (not copied)
    boxes : (C, 6) float64
        Per cell ``(xmin, ymin, zmin, xmax, ymax, zmax)``, widened by 1e-9 of the extent.
    origin, inverse_bin : (3,) float64
        Bin ``i`` along axis ``a`` covers ``origin[a] + [i, i + 1) / inverse_bin[a]``.
    bins : (3,) int64
        Bins per axis.
    starts : (B + 1,) int64, items : (E,) int32
        Bin ``b`` lists the cells ``items[starts[b]:starts[b + 1]]``.
    """

    def __init__(self, points: np.ndarray, cells: np.ndarray, n_vertices: np.ndarray,
                 cell_ids: np.ndarray | None = None):
        if njit is None:  # pragma: no cover
            raise RuntimeError("CellLocator needs numba")
        self.points = np.asarray(points)
        if self.points.dtype not in (np.float32, np.float64):
            self.points = self.points.astype(np.float64)
        self.cells = np.asarray(cells)
        if self.cells.dtype not in (np.int32, np.int64):
            self.cells = self.cells.astype(np.int64)
        if self.cells.ndim != 2 or self.cells.shape[1] != 8:
            raise DatasetError(f"CellLocator: expected cells of shape (C, 8), got {self.cells.shape}")
        self.n_vertices = np.ascontiguousarray(n_vertices, np.uint8)
        if len(self.n_vertices) != len(self.cells) or not np.isin(self.n_vertices, (4, 8)).all():
            raise DatasetError("CellLocator: n_vertices must be 4 or 8 for each of the cells")
        self.cell_ids = np.arange(len(self.cells)) if cell_ids is None else np.asarray(cell_ids, np.int64)
        C = len(self.cells)
        if C == 0 or C >= 2 ** 31:
            raise DatasetError(f"CellLocator: expected 1 to 2**31 - 1 cells, got {C}")
        ext = self.points.max(axis=0).astype(np.float64) - self.points.min(axis=0)
        tol = 1e-9 * max(float(ext.max()), 1e-300)
        self.boxes = np.empty((C, 6))
        _boxes(self.points, self.cells, self.n_vertices, tol, self.boxes)
        lo = self.boxes[:, :3].min(axis=0)
        hi = self.boxes[:, 3:].max(axis=0)
        ext = np.maximum(hi - lo, tol)
        nper = max(1, int(round(C ** (1 / 3) / 2.0)))      # bins ~2 cells wide: ~4 entries a cell
        nb = np.maximum(1, np.minimum(512, np.round(nper * ext / ext.max()))).astype(np.int64)
        budget = _ENTRIES_PER_CELL * C + 4_000_000
        while True:
            inv = nb / ext
            if _entries(self.boxes, lo, inv, nb) <= budget or nb.max() == 1:
                break
            nb = np.maximum(1, nb // 2)
        self.origin, self.inverse_bin, self.bins = lo, inv, nb
        self.starts, self.items = _bin_cells(self.boxes, lo, inv, nb)

    def locate(self, q: np.ndarray, eps: float = 1e-7) -> tuple[np.ndarray, np.ndarray]:
        """The cell containing each query point and its interpolation weights there.

        Parameters
        ----------
        q : (n, 3) array
            Query points.
        eps : float
            Tolerance in parametric (barycentric / trilinear) coordinates: a point at most ``eps``
            outside its nearest cell still counts as inside.

        Returns
        -------
        cell : (n,) int64
            Row of ``cells`` containing each point, -1 outside every cell.
        weights : (n, 8) float64
            Weights of the cell's corners (a point array ``a`` interpolates as
            ``(a[cells[cell]] * weights).sum(1)``; a tetrahedron's last 4 weights are 0).
        """
        q = np.ascontiguousarray(q, np.float64).reshape(-1, 3)
        cell = np.full(len(q), -1, np.int64)
        w = np.zeros((len(q), 8))
        if len(q):
            _locate(q, self.points, self.cells, self.n_vertices, self.boxes, self.origin, self.inverse_bin,
                    self.bins, self.starts, self.items, float(eps), cell, w)
        return cell, w


def _build(ds) -> CellLocator:
    if isinstance(ds, StructuredGrid):
        if min(ds.dims) < 2:
            raise DatasetError(f"probe: a StructuredGrid source needs every dim ≥ 2, got {ds.dims}")
        _, hexes = grid_cells(ds.dims)
        return CellLocator(ds.points, hexes, np.full(len(hexes), 8, np.uint8))
    tet_ids, tets = cell_block(ds, CellType.TETRA)
    hex_ids, hexes = cell_block(ds, CellType.HEXAHEDRON)
    if len(tet_ids) + len(hex_ids) == 0:
        raise DatasetError("probe: the UnstructuredGrid source has no tetra or hexahedron cells")
    if not len(tet_ids):
        return CellLocator(ds.points, hexes, np.full(len(hexes), 8, np.uint8), hex_ids)
    padded = np.concatenate([tets, np.repeat(tets[:, :1], 4, axis=1)], axis=1)
    if not len(hex_ids):
        return CellLocator(ds.points, padded, np.full(len(tets), 4, np.uint8), tet_ids)
    cells = np.concatenate([np.asarray(hexes, np.int64), padded.astype(np.int64)])
    nv = np.repeat(np.array([8, 4], np.uint8), [len(hex_ids), len(tet_ids)])
    return CellLocator(ds.points, cells, nv, np.concatenate([hex_ids, tet_ids]))


def cell_locator(ds: StructuredGrid | UnstructuredGrid) -> CellLocator:
    """The cell locator of a StructuredGrid (its hexahedra) or an UnstructuredGrid (its tetrahedra and
    hexahedra), built on first use and cached on the dataset.

    Parameters
    ----------
    ds : StructuredGrid or UnstructuredGrid

    Returns
    -------
    CellLocator
        ``cell_ids`` are the dataset's cell ids (flat, x fastest, for a StructuredGrid).
    """
    if not isinstance(ds, (StructuredGrid, UnstructuredGrid)):
        raise DatasetError(f"cell_locator: expected a StructuredGrid or UnstructuredGrid, got {type(ds).__name__}")
    return ds.cached("cell_locator", lambda: _build(ds))

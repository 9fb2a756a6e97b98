"""Contouring: marching cubes (structured grids), marching hexahedra and marching tetrahedra (unstructured
volume cells) and marching triangles (surfaces → polylines).

All of them emit one vertex per crossed edge, shared by every cell that uses the edge (vertices are
merged by edge id, so the output is watertight wherever the input is), and return, per output
vertex, the two source points of its edge and the interpolation weight ``t``; every source point
attribute is then resampled by linear interpolation along the edge (:func:`interpolate_attrs`).

Conventions
-----------
* A point is *above* when ``value > iso``; a vertex exactly at the iso value counts as below. Edges
  from an above point to a below point are crossed; ``t = (iso - v0) / (v1 - v0)``.
* The contoured values must be finite: NaN has no side of the iso value, so a NaN (or inf) in the
  contoured scalar or implicit function raises :class:`DatasetError` (fill it, or cut it away first);
  NaN in *other* attributes is just interpolated (NaN in, NaN out). The iso value must be finite too.
* Triangles are oriented with their normal (right-hand rule) pointing towards increasing value
  (outwards for a signed distance field).
* Marching-cubes table: generated here (:func:`_build_tables`) by walking the cube faces: each face
  contributes segments between its crossed edges; faces with four crossings (ambiguous) always
  separate the *below* corners, a rule that depends only on the face's four values, so the two cells
  sharing a face make the same choice and the surface stays closed. The segments close into loops,
  triangulated as fans.
* Marching cubes runs in three numba passes (``cache=True``): (1) classify points, count crossed
  edges per x-row; (2) emit one vertex per crossed edge at indices fixed by prefix sums of the
  counts; (3) walk only the cell rows that touch a crossing, within their first/last crossing, and
  emit triangles, with edge ids kept by running counters along the row (flying-edges style).
* Marching hexahedra use the same table, VTK's hexahedron corners mapped onto the cube's. Because the
  face rule depends on the face's values only, not on which corner a cell numbers first, neighbours
  numbered independently (a mesher's output) still agree on every shared face. Unstructured cells run
  in numba passes too: case per cell and triangle count, triangles as point-pair edge keys, then one
  hash pass that gives every distinct edge its vertex.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..core.attributes import FlatView, flat_cell_data, flat_point_data, interpolate_attrs, lerp, time_step
from ..core.cells import CUBE_CORNERS, CUBE_EDGES, grid_triangles, polygon_triangles
from ..core.datasets import (
    CellType,
    Dataset,
    DatasetError,
    Grid,
    ImageData,
    StructuredGrid,
    TriangleMesh,
    UnstructuredGrid,
)
from ..core.progress import report
from ..core.tets import cell_block
from ..core.validate import finite_number, finite_values
from ..core.validate import time_index as check_time_index

__all__ = [
    "marching_cubes",
    "marching_tetrahedra",
    "marching_hexahedra",
    "marching_triangles",
    "interpolate_attrs",
    "contour",
    "contour_grid",
    "contour_cells",
    "contour_mesh",
    "contour_kind",
    "isosurface",
    "mc_tables",
]

try:  # numba is a hard requirement in practice; keep import errors readable
    from numba import njit
except ImportError:  # pragma: no cover
    njit = None


# ----------------------------------------------------------------------------- marching-cubes tables



def _face_cycles() -> list[list[int]]:
    """The 6 cube faces, corners counter-clockwise seen from outside."""
    faces = []
    for axis in range(3):
        for side in (0, 1):
            cs = [c for c in range(8) if CUBE_CORNERS[c, axis] == side]
            normal = np.zeros(3)
            normal[axis] = 1.0 if side else -1.0
            u = np.zeros(3)
            u[(axis + 1) % 3] = 1.0
            v = np.cross(normal, u)
            ctr = CUBE_CORNERS[cs].mean(axis=0)
            ang = [np.arctan2((CUBE_CORNERS[c] - ctr) @ v, (CUBE_CORNERS[c] - ctr) @ u) for c in cs]
            faces.append([cs[i] for i in np.argsort(ang)])
    return faces


@lru_cache(maxsize=1)
def mc_tables() -> tuple[np.ndarray, np.ndarray]:
    """The marching-cubes case table (built once, cached).

    Returns
    -------
    tri_table : (256, 16) int8
        Per case (bit ``c`` set: cube corner ``c`` above), up to 5 triangles as cube-edge ids
        (:data:`~splatview.algorithms.core.cells.CUBE_EDGES`), -1 padded.
    n_tri : (256,) int8
        Triangles per case.
    """
    return _build_tables()


def _fan(loop: list[int], share_face: np.ndarray) -> list[tuple[int, int, int]]:
    """Fan-triangulate a loop of edge ids from a root whose diagonals never join two vertices of one
    cube face (such a diagonal could also be made by the neighbour cell → an edge in 4 triangles)."""
    m = len(loop)
    for r in range(m):
        lp = loop[r:] + loop[:r]
        if all(not share_face[lp[0], lp[i]] for i in range(2, m - 1)):
            return [(lp[0], lp[i], lp[i + 1]) for i in range(1, m - 1)]
    raise AssertionError(f"no valid fan for loop {loop}")  # pragma: no cover - checked at import


def _build_tables():
    edge_of = {}
    for e, (a, b) in enumerate(CUBE_EDGES):
        edge_of[(a, b)] = edge_of[(b, a)] = e
    faces = _face_cycles()
    share_face = np.zeros((12, 12), bool)
    for f in faces:
        fe = [edge_of[(f[k], f[(k + 1) % 4])] for k in range(4)]
        for a in fe:
            for b in fe:
                share_face[a, b] = True
    tri = -np.ones((256, 16), np.int8)
    ntri = np.zeros(256, np.int8)
    for case in range(256):
        above = [(case >> c) & 1 for c in range(8)]
        nxt = {}
        for f in faces:
            order = []  # crossed edges in CCW order: exits (above -> below) 'x', entries 'n'
            for k in range(4):
                a, b = f[k], f[(k + 1) % 4]
                if above[a] != above[b]:
                    order.append((edge_of[(a, b)], "x" if above[a] else "n"))
            if len(order) == 2:
                (e1, k1), (e2, k2) = order
                if k1 == "x":
                    nxt[e1] = e2
                else:
                    nxt[e2] = e1
            elif len(order) == 4:
                # pair every exit with the entry that follows it CCW: cuts off each below corner
                for q in range(4):
                    e, kind = order[q]
                    if kind == "x":
                        nxt[e] = order[(q + 1) % 4][0]
        loops, seen = [], set()
        for start in sorted(nxt):
            if start in seen:
                continue
            loop, e = [], start
            while e not in seen:
                seen.add(e)
                loop.append(e)
                e = nxt[e]
            loops.append(loop)
        tris = []
        for loop in loops:
            tris += _fan(loop, share_face)
        # orientation: make the normal of case 1 (corner 0 above) point towards corner 0 → flip
        # globally below if needed (checked once with edge midpoints)
        ntri[case] = len(tris)
        for t, (a, b, c) in enumerate(tris):
            tri[case, 3 * t:3 * t + 3] = (a, b, c)
    # orientation check on case 254 (only corner 0 below): normal must point away from corner 0
    mid = CUBE_CORNERS[CUBE_EDGES].mean(axis=1)
    a, b, c = tri[254, :3]
    n = np.cross(mid[b] - mid[a], mid[c] - mid[a])
    if n @ (mid[a] - CUBE_CORNERS[0]) < 0:  # points towards the below corner: flip everything
        for case in range(256):
            for t in range(ntri[case]):
                tri[case, 3 * t + 1], tri[case, 3 * t + 2] = tri[case, 3 * t + 2], tri[case, 3 * t + 1]
    return tri, ntri


# ----------------------------------------------------------------------------- numba kernels

if njit is not None:

    _ONES = np.uint64(0x0101010101010101)

    @njit(cache=True, nogil=True)
    def _bytesum(w):
        # bytes of w are 0/1: their sum sits in the top byte of w * 0x0101..01
        return np.int64((w * np.uint64(0x0101010101010101)) >> np.uint64(56))

    @njit(cache=True, nogil=True)
    def _mc_classify(v, iso, B, W, A, maskx, masky, cnt, roff, p0x, p0y, p0z, tx, ty, tz):
        """One pass over the volume (rows in descending order, so the +y / +z neighbour rows are
        already classified and still in cache).

        B[k, j, i] = v > iso (rows padded to 8 bytes with their last value), W its uint64 view;
        A[k, j, w]: per position, 1 in its byte when any edge from it (+x, +y, +z) is crossed;
        cnt[k, j, axis]: crossed edges per row and axis; roff[k, j, axis]: where the row's vertices
        of that axis start in (p0*, t*), which receive one vertex per crossed edge (ascending i in a row).
        Returns the vertex counts per axis, or -1 when a vertex buffer is too small."""
        nz, ny, nx = v.shape
        nw = W.shape[2]
        nxp = B.shape[2]
        cap = len(tx)
        sh8 = np.uint64(8)
        sh56 = np.uint64(56)
        one = np.uint64(1)
        nvx = 0
        nvy = 0
        nvz = 0
        sy = nx
        sz = nx * ny
        for k in range(nz - 1, -1, -1):
            for j in range(ny - 1, -1, -1):
                b = B[k, j]
                vr = v[k, j]
                for i in range(nx):
                    b[i] = vr[i] > iso
                lastb = b[nx - 1]
                for i in range(nx, nxp):
                    b[i] = lastb
                w = W[k, j]
                cx = 0
                cy = 0
                cz = 0
                hy = j < ny - 1
                hz = k < nz - 1
                anyact = np.uint64(0)
                for q in range(nw):
                    a = w[q]
                    nxt = w[q + 1] if q + 1 < nw else np.uint64(0)
                    ex = (a ^ ((a >> sh8) | (nxt << sh56))) & maskx[q]
                    act = ex
                    cx += _bytesum(ex)
                    if hy:
                        ey = (a ^ W[k, j + 1, q]) & masky[q]
                        cy += _bytesum(ey)
                        act |= ey
                    if hz:
                        ez = (a ^ W[k + 1, j, q]) & masky[q]
                        cz += _bytesum(ez)
                        act |= ez
                    A[k, j, q] = act
                    anyact |= act
                cnt[k, j, 0] = cx
                cnt[k, j, 1] = cy
                cnt[k, j, 2] = cz
                roff[k, j, 0] = nvx
                roff[k, j, 1] = nvy
                roff[k, j, 2] = nvz
                if anyact == 0:
                    continue
                if nvx + cx > cap or nvy + cy > cap or nvz + cz > cap:
                    return -1, -1, -1
                rowp = j * sy + k * sz
                for q in range(nw):
                    a = A[k, j, q]
                    if a == 0:
                        continue
                    for r in range(8):
                        if ((a >> np.uint64(8 * r)) & one) == 0:
                            continue
                        i = 8 * q + r
                        bi = b[i]
                        v0 = vr[i]
                        if i < nx - 1 and bi != b[i + 1]:
                            t = (iso - v0) / (vr[i + 1] - v0)
                            if not (t >= 0.0 and t <= 1.0):
                                t = 0.5
                            p0x[nvx] = rowp + i
                            tx[nvx] = t
                            nvx += 1
                        if hy and bi != B[k, j + 1, i]:
                            t = (iso - v0) / (v[k, j + 1, i] - v0)
                            if not (t >= 0.0 and t <= 1.0):
                                t = 0.5
                            p0y[nvy] = rowp + i
                            ty[nvy] = t
                            nvy += 1
                        if hz and bi != B[k + 1, j, i]:
                            t = (iso - v0) / (v[k + 1, j, i] - v0)
                            if not (t >= 0.0 and t <= 1.0):
                                t = 0.5
                            p0z[nvz] = rowp + i
                            tz[nvz] = t
                            nvz += 1
        return nvx, nvy, nvz

    @njit(cache=True, nogil=True)
    def _mc_triangles(B, A, nx, cnt, base, tri_table, ntri, faces, cells):
        nz, ny, _ = B.shape
        nw = A.shape[2]
        nt = 0
        ev = np.empty(12, np.int64)
        sh8 = np.uint64(8)
        sh56 = np.uint64(56)
        one = np.uint64(1)
        for k in range(nz - 1):
            for j in range(ny - 1):
                s = (cnt[k, j, 0] + cnt[k, j + 1, 0] + cnt[k + 1, j, 0] + cnt[k + 1, j + 1, 0]
                     + cnt[k, j, 1] + cnt[k + 1, j, 1] + cnt[k, j, 2] + cnt[k, j + 1, 2])
                if s == 0:
                    continue
                cx00 = base[k, j, 0]
                cx10 = base[k, j + 1, 0]
                cx01 = base[k + 1, j, 0]
                cx11 = base[k + 1, j + 1, 0]
                cy0 = base[k, j, 1]
                cy1 = base[k + 1, j, 1]
                cz0 = base[k, j, 2]
                cz1 = base[k, j + 1, 2]
                r00 = B[k, j]
                r10 = B[k, j + 1]
                r01 = B[k + 1, j]
                r11 = B[k + 1, j + 1]
                a00 = A[k, j]
                a10 = A[k, j + 1]
                a01 = A[k + 1, j]
                a11 = A[k + 1, j + 1]
                cellrow = (j + (ny - 1) * k) * (nx - 1)
                m = a00[0] | a10[0] | a01[0] | a11[0]
                for q in range(nw):
                    mn = (a00[q + 1] | a10[q + 1] | a01[q + 1] | a11[q + 1]) if q + 1 < nw else np.uint64(0)
                    mc = m | (m >> sh8) | (mn << sh56)  # cell x: position x or x + 1 active
                    m = mn
                    if mc == 0:
                        continue
                    for r in range(8):
                        if ((mc >> np.uint64(8 * r)) & one) == 0:
                            continue
                        x = 8 * q + r
                        if x > nx - 2:
                            break
                        b0 = r00[x]
                        b1 = r00[x + 1]
                        b2 = r10[x]
                        b3 = r10[x + 1]
                        b4 = r01[x]
                        b5 = r01[x + 1]
                        b6 = r11[x]
                        b7 = r11[x + 1]
                        case = (b0 | (b1 << 1) | (b2 << 2) | (b3 << 3) | (b4 << 4) | (b5 << 5)
                                | (b6 << 6) | (b7 << 7))
                        if case != 0 and case != 255:
                            ev[0] = cx00
                            ev[1] = cx10
                            ev[2] = cx01
                            ev[3] = cx11
                            ev[4] = cy0
                            ev[5] = cy0 + (b0 ^ b2)
                            ev[6] = cy1
                            ev[7] = cy1 + (b4 ^ b6)
                            ev[8] = cz0
                            ev[9] = cz0 + (b0 ^ b4)
                            ev[10] = cz1
                            ev[11] = cz1 + (b2 ^ b6)
                            n = ntri[case]
                            for u in range(n):
                                faces[nt, 0] = ev[tri_table[case, 3 * u]]
                                faces[nt, 1] = ev[tri_table[case, 3 * u + 1]]
                                faces[nt, 2] = ev[tri_table[case, 3 * u + 2]]
                                cells[nt] = cellrow + x
                                nt += 1
                        # every edge counted here belongs to cell x, so skipped cells cross none
                        cx00 += b0 ^ b1
                        cx10 += b2 ^ b3
                        cx01 += b4 ^ b5
                        cx11 += b6 ^ b7
                        cy0 += b0 ^ b2
                        cy1 += b4 ^ b6
                        cz0 += b0 ^ b4
                        cz1 += b2 ^ b6
        return nt

    @njit(cache=True, nogil=True)
    def _image_positions(p0, axis, tt, nx, ny, origin, spacing, out):
        for q in range(len(p0)):
            p = p0[q]
            i = p % nx
            r = p // nx
            j = r % ny
            k = r // ny
            fi = float(i)
            fj = float(j)
            fk = float(k)
            a = axis[q]
            if a == 0:
                fi += tt[q]
            elif a == 1:
                fj += tt[q]
            else:
                fk += tt[q]
            out[q, 0] = origin[0] + fi * spacing[0]
            out[q, 1] = origin[1] + fj * spacing[1]
            out[q, 2] = origin[2] + fk * spacing[2]

    # ------------------------------------------------------------------ marching hexahedra / tetrahedra

    @njit(cache=True, nogil=True)
    def _cell_cases(cells, values, iso, corner_of_bit, ntri, case_out):
        """Case (bit b set: corner ``corner_of_bit[b]`` above) of every cell; returns the triangle total."""
        nb = corner_of_bit.shape[0]
        tot = 0
        for h in range(cells.shape[0]):
            c = 0
            for b in range(nb):
                if values[cells[h, corner_of_bit[b]]] > iso:
                    c |= 1 << b
            case_out[h] = c
            tot += ntri[c]
        return tot

    @njit(cache=True, nogil=True)
    def _cell_triangles(cells, points, case, tri_table, ntri, edge_a, edge_b, hexahedra, lo, hi, src, start):
        """Triangles of every cell as (lo, hi) point pairs of their three vertices' edges, written from
        row ``start`` of lo/hi/src. The tables are oriented for positively oriented cells; a cell with a
        negative Jacobian (at its centre for hexahedra, its volume for tets) gets its triangles reversed."""
        nt = start
        j = np.empty((3, 3))
        for h in range(cells.shape[0]):
            c = case[h]
            n = ntri[c]
            if n == 0:
                continue
            if hexahedra:
                # Jacobian at the centre: differences of opposite face centres (VTK corner order)
                j[:] = 0.0
                for a in range(3):
                    for cc in range(8):
                        p = points[cells[h, cc]]
                        # parametric coordinates of VTK corner cc: x = 1 for 1,2,5,6; y = 1 for 2,3,6,7; z >= 4
                        if a == 0:
                            s = 1.0 if (cc == 1 or cc == 2 or cc == 5 or cc == 6) else -1.0
                        elif a == 1:
                            s = 1.0 if (cc == 2 or cc == 3 or cc == 6 or cc == 7) else -1.0
                        else:
                            s = 1.0 if cc >= 4 else -1.0
                        j[a, 0] += s * p[0]
                        j[a, 1] += s * p[1]
                        j[a, 2] += s * p[2]
            else:
                p0 = points[cells[h, 0]]
                for a in range(3):
                    p = points[cells[h, a + 1]]
                    j[a, 0] = p[0] - p0[0]
                    j[a, 1] = p[1] - p0[1]
                    j[a, 2] = p[2] - p0[2]
            det = (j[0, 0] * (j[1, 1] * j[2, 2] - j[1, 2] * j[2, 1])
                   - j[0, 1] * (j[1, 0] * j[2, 2] - j[1, 2] * j[2, 0])
                   + j[0, 2] * (j[1, 0] * j[2, 1] - j[1, 1] * j[2, 0]))
            for u in range(n):
                for w in range(3):
                    e = tri_table[c, 3 * u + (w if det >= 0 or w == 0 else 3 - w)]
                    a = cells[h, edge_a[e]]
                    b = cells[h, edge_b[e]]
                    if a < b:
                        lo[nt, w] = a
                        hi[nt, w] = b
                    else:
                        lo[nt, w] = b
                        hi[nt, w] = a
                src[nt] = h
                nt += 1
        return nt

    @njit(cache=True, nogil=True)
    def _weld_edges(lo, hi, n_points, values, iso, faces, p0, p1, t):
        """One vertex per distinct (lo, hi) edge (open-addressing hash on the pair, vertices in order of
        first use): ``faces`` gets the vertex of every triangle corner, p0/p1/t the vertices' edges.
        Returns the vertex count."""
        r = lo.size
        size = 1
        while size < 2 * r + 16:
            size *= 2
        mask = np.uint64(size - 1)
        shift = np.uint64(64 - int(np.log2(size)))
        table = np.full(size, -1, np.int64)
        keys = np.empty(size, np.int64)
        flo = lo.reshape(-1)
        fhi = hi.reshape(-1)
        ff = faces.reshape(-1)
        nv = 0
        mult = np.uint64(0x9E3779B97F4A7C15)
        for q in range(r):
            key = flo[q] * n_points + fhi[q]
            s = (np.uint64(key) * mult) >> shift
            while True:
                v = table[s]
                if v < 0:
                    table[s] = nv
                    keys[s] = key
                    a = flo[q]
                    b = fhi[q]
                    p0[nv] = a
                    p1[nv] = b
                    v0 = values[a]
                    tt = (iso - v0) / (values[b] - v0)
                    if not (tt >= 0.0 and tt <= 1.0):
                        tt = 0.5
                    t[nv] = tt
                    ff[q] = nv
                    nv += 1
                    break
                if keys[s] == key:
                    ff[q] = v
                    break
                s = (s + np.uint64(1)) & mask
        return nv


@lru_cache(maxsize=8)
def _byte_masks(nx: int, nw: int):
    """uint64 words with byte 0x01 at every valid position: x-edges (i < nx-1) and y/z-edges (i < nx)."""
    def mk(limit):
        m = np.zeros(nw * 8, np.uint8)
        m[:limit] = 1
        return m.view(np.uint64).copy()
    return mk(nx - 1), mk(nx)


def marching_cubes(values: np.ndarray, iso: float, progress=None, cancel=None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Contour a grid scalar at ``iso`` in index space (the array-level half of :func:`contour_grid`).

    Parameters
    ----------
    values : (nx, ny, nz) real array
        The scalar, ``values[i, j, k]`` with i along x (Fortran order is fastest).
    iso : float
        The contour value (finite).
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    faces : (M, 3) int32
        Triangles over the contour vertices, normals towards increasing value.
    p0, p1 : (V,) int64
        Vertex ``q`` lies on the grid edge from flat point ``p0[q]`` to ``p1[q]`` (x fastest) ...
    t : (V,) float32
        ... at fraction ``t[q]``.
    cells : (M,) int64
        Flat (x fastest) index of the cell each triangle came from.
    axis : (V,) int8
        Axis (0, 1, 2) of each vertex's edge.
    """
    if njit is None:  # pragma: no cover
        raise RuntimeError("marching_cubes needs numba")
    a = np.asarray(values)
    if a.ndim != 3:
        raise DatasetError(f"marching_cubes: expected a 3-D scalar array, got shape {a.shape}")
    if a.dtype.kind not in "biuf":
        raise DatasetError(f"marching_cubes: expected a real numeric array, got dtype {a.dtype}")
    if a.dtype not in (np.float32, np.float64):
        # float32 holds integers exactly only up to 2**24: wider integer data are contoured in float64
        a = a.astype(np.float64 if a.dtype.kind in "iu" and a.dtype.itemsize >= 4 else np.float32)
    nx, ny, nz = a.shape
    v = a.T  # (nz, ny, nx); C-contiguous when a is Fortran-ordered (the grid convention)
    if not v.flags.c_contiguous:
        v = np.ascontiguousarray(v)
    iso = finite_number("marching_cubes: iso", iso)
    report(progress, cancel, 0.0, "classifying points")
    nxp = ((nx + 7) // 8) * 8
    nw = nxp // 8
    B = np.empty((nz, ny, nxp), np.uint8)
    W = B.view(np.uint64)
    A = np.empty((nz, ny, nw), np.uint64)
    cnt = np.zeros((nz, ny, 3), np.int64)   # zeros: a pass that overflows leaves later rows unwritten
    roff = np.empty((nz, ny, 3), np.int64)
    maskx, masky = _byte_masks(nx, nw)
    tdt = np.float32 if v.dtype == np.float32 else np.float64
    cap = max(1 << 16, 2 * (nx * ny + ny * nz + nx * nz))
    while True:
        bufs = [np.empty(cap, np.int64) for _ in range(3)] + [np.empty(cap, tdt) for _ in range(3)]
        nvs = _mc_classify(v, v.dtype.type(iso), B, W, A, maskx, masky, cnt, roff, *bufs)
        if nvs[0] >= 0:
            break
        cap = max(cap * 4, int(cnt.reshape(-1, 3).sum(axis=0).max()))  # counts are partial: grow fast
    report(progress, cancel, 0.5, "collecting vertices")
    nvx, nvy, nvz = (int(n) for n in nvs)
    nv = nvx + nvy + nvz
    p0 = np.concatenate([bufs[0][:nvx], bufs[1][:nvy], bufs[2][:nvz]])
    tt = np.concatenate([bufs[3][:nvx], bufs[4][:nvy], bufs[5][:nvz]])
    axis = np.repeat(np.array([0, 1, 2], np.int8), [nvx, nvy, nvz])
    base = roff
    base[:, :, 1] += nvx
    base[:, :, 2] += nvx + nvy
    report(progress, cancel, 0.6, "emitting triangles")
    tri_table, ntri = mc_tables()
    max_cells = (4 * nv) // 3 + 1
    faces = np.empty((int(ntri.max()) * max_cells, 3), np.int32)
    cells = np.empty(len(faces), np.int64)
    m = _mc_triangles(B, A, nx, cnt, base, tri_table, ntri, faces, cells)
    faces = faces[:m].copy()
    cells = cells[:m].copy()
    stride = np.array([1, nx, nx * ny], np.int64)
    p1 = p0 + stride[axis]
    report(progress, cancel, 1.0, "contour done")
    return faces, p0, p1, tt.astype(np.float32, copy=False), cells, axis


# ----------------------------------------------------------------------------- attribute resampling


_SNAP_T = 1e-6     # edge fraction under which a contour vertex is taken to sit on the edge's end point


def _merge_endpoint_vertices(faces, p0, p1, t, n_points):
    """Vertices that sit on a source point (t within ``_SNAP_T`` of 0 or 1) are snapped and merged into
    one; triangles or segments that collapse are dropped, and so are pairs of coincident ones (where the
    contour runs along a shared cell face or edge, both cells emit it, with opposite orientation: a
    zero-width fin). Returns (faces, p0, p1, t, keep_faces_mask)."""
    on0 = t <= _SNAP_T
    on1 = (t >= 1 - _SNAP_T) & ~on0
    if not (on0.any() or on1.any()):
        return faces, p0, p1, t, None
    snapped = on0 | on1
    t = np.where(on0, 0, np.where(on1, 1, t)).astype(t.dtype)
    key = np.where(on0, p0, np.where(on1, p1, n_points + np.arange(len(p0))))
    uniq, first_idx, inv = np.unique(key, return_index=True, return_inverse=True)
    touched = snapped[faces].any(axis=1)
    faces = inv[faces].astype(np.int32)
    if faces.shape[1] == 3:
        ok = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    else:
        ok = faces[:, 0] != faces[:, 1]
    cand = np.flatnonzero(ok & touched)
    if len(cand) > 1:
        keys = np.sort(faces[cand], axis=1)
        _, grp, cnt = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
        grp = grp.reshape(-1)
        dup = cnt[grp] > 1
        if dup.any():
            # even groups cancel out; an odd group keeps its first member
            order = np.argsort(grp, kind="stable")
            first = np.zeros(len(cand), bool)
            first[order[np.r_[True, grp[order][1:] != grp[order][:-1]]]] = True
            drop = dup & ~((cnt[grp] % 2 == 1) & first)
            ok[cand[drop]] = False
    return faces[ok], p0[first_idx], p1[first_idx], t[first_idx], ok


# ----------------------------------------------------------------------------- grids


def _edge_axis(p0, p1, dims) -> np.ndarray:
    d = p1 - p0
    return np.where(d == 1, 0, np.where(d == dims[0], 1, 2)).astype(np.int8)


def _grid_positions(grid: Grid, p0, p1, t, axis) -> np.ndarray:
    """World positions of edge points without building every grid point."""
    nx, ny, _ = grid.dims
    if isinstance(grid, ImageData):
        verts = np.empty((len(p0), 3), np.float32)
        _image_positions(p0, axis, t.astype(np.float32), nx, ny, grid.origin.astype(np.float64),
                         grid.spacing.astype(np.float64), verts)
        return verts
    def ijk(p):
        return p % nx, (p // nx) % ny, p // (nx * ny)
    i0, j0, k0 = ijk(p0)
    i1, j1, k1 = ijk(p1)
    tt = t.astype(np.float64)[:, None]
    if isinstance(grid, StructuredGrid):
        a, b = grid.grid_points[i0, j0, k0], grid.grid_points[i1, j1, k1]
    else:
        c = grid.coords
        a = np.stack([c[0][i0], c[1][j0], c[2][k0]], axis=1)
        b = np.stack([c[0][i1], c[1][j1], c[2][k1]], axis=1)
    return (a + (b - a) * tt).astype(np.float32)


def contour_grid(grid: Grid, values: np.ndarray, iso: float = 0.0, *, time_index: int | None = None,
                 progress=None, cancel=None, extra_point_data: dict | None = None,
                 _checked: bool = False) -> TriangleMesh | UnstructuredGrid:
    """Marching cubes on any structured grid (ImageData, RectilinearGrid, StructuredGrid); a 2-D grid
    gives contour lines (marching triangles over its cells split in two).

    Parameters
    ----------
    grid : Grid
        At least two dims > 1.
    values : (nx, ny, nz) array
        The contoured scalar (finite).
    iso : float
        The contour value.
    time_index : int, optional
        Time step of time-dependent attributes to resample (default 0).
    progress, cancel
        Progress callback and cancel token.
    extra_point_data : mapping name -> (N,) or (N, C) array, optional
        More flat per-point arrays to resample (e.g. the implicit function).

    Returns
    -------
    TriangleMesh or UnstructuredGrid
        3-D grids: a TriangleMesh; 2-D grids: line cells. Every point attribute is interpolated onto the
        contour vertices, every cell attribute copied from the cell each element was cut from, and
        ``source_cell`` (M,) int64 is that cell's flat (x fastest) id.
    """
    vals = np.asarray(values)
    if vals.shape != tuple(grid.dims):
        raise DatasetError(f"contour: expected values of shape {grid.dims}, got {vals.shape}")
    if sum(d > 1 for d in grid.dims) < 2:
        raise DatasetError(f"contour: needs a 2-D or 3-D grid (at least two dims > 1), got dims {grid.dims}")
    iso = finite_number("contour: iso value", iso)
    time_index = check_time_index(grid, time_index, "contour")
    if not _checked:
        finite_values("contour: the contoured values", vals)
    if sum(d > 1 for d in grid.dims) == 2:
        return _contour_flat_grid(grid, vals, iso, time_index, progress, cancel, extra_point_data)
    if vals.flags.c_contiguous and not vals.flags.f_contiguous:
        # a C-ordered array (z fastest): contour its transpose, which is x-fastest as the kernel wants,
        # instead of paying for a transposing copy (8x the contour time at 256^3), then map back
        faces, p0, p1, t, cells, axis = _mc_transposed(vals, iso, progress, cancel)
    else:
        faces, p0, p1, t, cells, axis = marching_cubes(vals, iso, progress=progress, cancel=cancel)
    n = grid.n_points
    faces, p0, p1, t, ok = _merge_endpoint_vertices(faces, p0, p1, t, n)
    if ok is not None:
        cells = cells[ok]
        axis = _edge_axis(p0, p1, grid.dims)
    verts = _grid_positions(grid, p0, p1, t, axis)
    if isinstance(grid, StructuredGrid) and len(faces):
        faces = _world_orientation(grid, faces, cells)
    pd = {}
    for k, a in grid.point_data.items():
        pd[k] = lerp(FlatView(time_step(grid, a, time_index)), p0, p1, t)
    for k, a in (extra_point_data or {}).items():
        pd[k] = lerp(np.asarray(a), p0, p1, t)
    cd = {k: FlatView(time_step(grid, a, time_index))[cells] for k, a in grid.cell_data.items()}
    cd["source_cell"] = cells.astype(np.int64)
    return TriangleMesh(verts, faces, point_data=pd, cell_data=cd)


def _contour_flat_grid(grid, vals, iso, time_index, progress, cancel, extra_point_data):
    """A 2-D grid (a slice): contour lines by marching triangles over its cells split in two; an
    UnstructuredGrid of line cells whose ``source_cell`` is the grid cell (x fastest) each segment
    crossed."""
    faces, tri_cell = grid_triangles(grid.dims)
    mesh = TriangleMesh(grid.points, faces, point_data=flat_point_data(grid, time_index),
                        cell_data={k: v[tri_cell] for k, v in flat_cell_data(grid, time_index).items()})
    out = contour_mesh(mesh, vals.reshape(-1, order="F"), iso, progress=progress, cancel=cancel,
                       extra_point_data=extra_point_data)
    cd = dict(out.cell_data)
    cd["source_cell"] = np.asarray(cd["source_cell"], np.int64) // 2      # two triangles per grid cell
    return UnstructuredGrid(out.points, out.cell_types, out.connectivity, out.offsets, out.point_data, cd)


def _mc_transposed(vals: np.ndarray, iso, progress, cancel):
    """:func:`marching_cubes` of a C-ordered (nx, ny, nz) array through its (nz, ny, nx) transpose:
    point and cell ids are renumbered x-fastest, edge axes swapped x <-> z, and the winding reversed
    (swapping two axes mirrors index space)."""
    nx, ny, nz = vals.shape
    faces, p0, p1, t, cells, axis = marching_cubes(vals.T, iso, progress=progress, cancel=cancel)

    def pts(idx):                       # transposed flat id k + nz*(j + ny*i) -> i + nx*(j + ny*k)
        k, j, i = idx % nz, (idx // nz) % ny, idx // (nz * ny)
        return i + nx * (j + ny * k)

    def cls(idx):
        cz, cy, cx = nz - 1, ny - 1, nx - 1
        k, j, i = idx % cz, (idx // cz) % cy, idx // (cz * cy)
        return i + cx * (j + cy * k)

    return (faces[:, ::-1].copy(), pts(p0), pts(p1), t, cls(cells),
            np.array([2, 1, 0], axis.dtype)[axis] if len(axis) else axis)


def _world_orientation(grid, faces: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Marching cubes orients triangles in index space; where a curvilinear grid maps index space to
    world space with a negative Jacobian (a mirrored grid), flip the triangles cut from those cells so
    that normals still point toward increasing values."""
    nx, ny, nz = grid.dims
    i, j, k = np.unravel_index(cells, (nx - 1, ny - 1, nz - 1), order="F")
    P = grid.points
    base = i + nx * (j + ny * k)
    o = P[base]
    J = np.stack([P[base + 1] - o, P[base + nx] - o, P[base + nx * ny] - o], axis=2)
    flip = np.linalg.det(J) < 0
    if flip.any():
        faces = faces.copy()
        faces[flip] = faces[flip][:, ::-1]
    return faces


# ----------------------------------------------------------------------------- marching tetrahedra


def _edge_vertices(ea, eb, values, iso):
    """Unique crossed edges among (ea, eb) pairs; returns (inverse index per input, p0, p1, t)."""
    lo = np.minimum(ea, eb)
    hi = np.maximum(ea, eb)
    n = int(max(lo.max(initial=0), hi.max(initial=0))) + 1
    key = lo * n + hi
    uniq, inv = np.unique(key, return_inverse=True)
    p0 = uniq // n
    p1 = uniq % n
    v0 = values[p0].astype(np.float64)
    v1 = values[p1].astype(np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (iso - v0) / (v1 - v0)
    t = np.where(np.isfinite(t), np.clip(t, 0.0, 1.0), 0.5)
    return inv.reshape(ea.shape), p0, p1, t


#: cube corner (bit ``b`` of a marching-cubes case) -> VTK hexahedron corner: the cube numbers corners
#: x + 2y + 4z, VTK runs around the bottom quad then the top one (an involution)
_CUBE_TO_VTK = np.array([0, 1, 3, 2, 4, 5, 7, 6])
#: tet edges (local corner pairs) of the marching-tetrahedra table
_TET_EDGE_PAIRS = np.array([(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)])


@lru_cache(maxsize=1)
def _hex_tables():
    """The marching-cubes table on VTK hexahedra: (corner of each case bit, tri_table, n_tri, edge end
    corners a, b), so a hexahedron is contoured exactly as the grid cell it would be."""
    tri, ntri = mc_tables()
    ea = _CUBE_TO_VTK[CUBE_EDGES[:, 0]].astype(np.int64)
    eb = _CUBE_TO_VTK[CUBE_EDGES[:, 1]].astype(np.int64)
    return _CUBE_TO_VTK.astype(np.int64), tri.astype(np.int64), ntri.astype(np.int64), ea, eb


@lru_cache(maxsize=1)
def _tet_tables():
    """The 16-case marching-tetrahedra table in the same form as :func:`_hex_tables`, triangles oriented
    towards the above corners for a positively oriented tet."""
    ref = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    edge_of = {}
    for e, (u, w) in enumerate(_TET_EDGE_PAIRS):
        edge_of[(u, w)] = edge_of[(w, u)] = e
    tri = -np.ones((16, 6), np.int64)
    ntri = np.zeros(16, np.int64)
    for case in range(1, 15):
        up = [c for c in range(4) if (case >> c) & 1]
        dn = [c for c in range(4) if not (case >> c) & 1]
        if len(up) == 1 or len(dn) == 1:
            lone, others = (up[0], dn) if len(up) == 1 else (dn[0], up)
            tris = [[(lone, others[0]), (lone, others[1]), (lone, others[2])]]
        else:
            a, b = up
            c, d = dn
            tris = [[(a, c), (a, d), (b, d)], [(a, c), (b, d), (b, c)]]  # the quad a-c, a-d, b-d, b-c
        direction = ref[up].mean(axis=0) - ref[dn].mean(axis=0)
        for u, t in enumerate(tris):
            m = [ref[list(pair)].mean(axis=0) for pair in t]
            if np.cross(m[1] - m[0], m[2] - m[0]) @ direction < 0:
                t = [t[0], t[2], t[1]]
            tri[case, 3 * u:3 * u + 3] = [edge_of[pair] for pair in t]
        ntri[case] = len(tris)
    return (np.arange(4, dtype=np.int64), tri, ntri, _TET_EDGE_PAIRS[:, 0].astype(np.int64),
            _TET_EDGE_PAIRS[:, 1].astype(np.int64))


def _march_cells(points, blocks, values, iso):
    """Contour blocks of cells ``[(kind, cells (k, npts), parent (k,))]`` (kind ``"hex"`` or ``"tet"``)
    with one vertex per crossed edge, shared by every cell using that edge whatever its type. Returns
    (faces (M, 3) int32, p0, p1 (V,) int64, t (V,) float64, parent cell (M,) int64)."""
    values = np.asarray(values)
    if values.dtype not in (np.float32, np.float64):
        values = values.astype(np.float64)
    values = np.ascontiguousarray(values)
    iso_v = values.dtype.type(iso)
    pts = np.ascontiguousarray(points)
    counted = []
    total = 0
    for kind, cells, parent in blocks:
        if len(cells) == 0:
            continue
        tables = _hex_tables() if kind == "hex" else _tet_tables()
        cells = np.asarray(cells)
        if cells.dtype not in (np.int32, np.int64):
            cells = cells.astype(np.int64)
        case = np.empty(len(cells), np.uint8)
        n = _cell_cases(cells, values, iso_v, tables[0], tables[2], case)
        counted.append((kind, cells, parent, tables, case, total))
        total += n
    lo = np.empty((total, 3), np.int64)
    hi = np.empty((total, 3), np.int64)
    src = np.empty(total, np.int64)
    for kind, cells, parent, tables, case, start in counted:
        end = _cell_triangles(cells, pts, case, tables[1], tables[2], tables[3], tables[4], kind == "hex",
                              lo, hi, src, start)
        src[start:end] = np.asarray(parent, np.int64)[src[start:end]]
    faces = np.empty((total, 3), np.int64)
    p0 = np.empty(3 * total, np.int64)
    p1 = np.empty(3 * total, np.int64)
    t = np.empty(3 * total, np.float64)
    nv = _weld_edges(lo, hi, np.int64(len(values)), values, iso_v, faces, p0, p1, t)
    return faces.astype(np.int32), p0[:nv].copy(), p1[:nv].copy(), t[:nv].copy(), src


def _check_cells(who, cells, npts, n_values):
    cells = np.asarray(cells)
    if cells.ndim != 2 or cells.shape[1] != npts or (cells.size and cells.dtype.kind not in "iu"):
        raise DatasetError(f"{who}: expected {'tets' if npts == 4 else 'hexes'} of shape (M, {npts}) integers, "
                           f"got {cells.shape} {cells.dtype}")
    if cells.size and (cells.min() < 0 or cells.max() >= n_values):
        raise DatasetError(f"{who}: {'tet' if npts == 4 else 'hex'} indices must lie in [0, {n_values}), "
                           f"got {int(cells.min())}..{int(cells.max())}")
    return cells if cells.dtype in (np.int32, np.int64) else cells.astype(np.int64)


def marching_tetrahedra(points: np.ndarray, tets: np.ndarray, values: np.ndarray, iso: float = 0.0
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Contour linear tetrahedra (the array-level half of :func:`contour_cells` for tets), one numba
    pass over the tets.

    Parameters
    ----------
    points : (N, 3) array
        Point positions (a tet of negative volume gets its triangles reversed).
    tets : (T, 4) int array
        Tetrahedra.
    values : (N,) array
        The contoured scalar.
    iso : float
        The contour value.

    Returns
    -------
    faces : (M, 3) int32
        Triangles over the contour vertices, normals towards increasing value.
    p0, p1 : (V,) int64
        Vertex ``q`` lies on the edge from point ``p0[q]`` to ``p1[q]`` (``p0 < p1``) ...
    t : (V,) float64
        ... at fraction ``t[q]``.
    tet : (M,) int64
        The tet each triangle was cut from (an index map into ``tets``).
    """
    values = np.asarray(values).reshape(-1)
    tets = _check_cells("marching_tetrahedra", tets, 4, len(values))
    return _march_cells(np.asarray(points), [("tet", tets, np.arange(len(tets)))], values, iso)


def marching_hexahedra(points: np.ndarray, hexes: np.ndarray, values: np.ndarray, iso: float = 0.0
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Contour VTK-ordered hexahedra with the marching-cubes case table (the array-level half of
    :func:`contour_cells` for hexahedra), one numba pass over the cells.

    Each hexahedron is contoured as the grid cell it maps to (VTK corner order mapped onto the cube's),
    so a structured grid's hexes give marching cubes' triangles. Ambiguous faces are resolved by a rule
    of the face's four values alone (the *below* corners are separated), and vertices are shared by
    edge (point pair), so the surface is closed across neighbours whatever their numbering.

    Parameters
    ----------
    points : (N, 3) array
        Point positions (a hexahedron with a negative Jacobian at its centre gets its triangles reversed).
    hexes : (H, 8) int array
        VTK-ordered corner point ids.
    values : (N,) array
        The contoured scalar.
    iso : float
        The contour value.

    Returns
    -------
    faces : (M, 3) int32
        Triangles over the contour vertices, normals towards increasing value.
    p0, p1 : (V,) int64
        Vertex ``q`` lies on the edge from point ``p0[q]`` to ``p1[q]`` (``p0 < p1``) ...
    t : (V,) float64
        ... at fraction ``t[q]``.
    hex : (M,) int64
        The hexahedron each triangle was cut from (an index map into ``hexes``).
    """
    values = np.asarray(values).reshape(-1)
    hexes = _check_cells("marching_hexahedra", hexes, 8, len(values))
    return _march_cells(np.asarray(points), [("hex", hexes, np.arange(len(hexes)))], values, iso)


def marching_triangles(tris: np.ndarray, values: np.ndarray, iso: float = 0.0
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Contour linear triangles into segments (the array-level half of :func:`contour_mesh`).

    Parameters
    ----------
    tris : (T, 3) int array
        Triangles.
    values : (N,) array
        The contoured scalar.
    iso : float
        The contour value.

    Returns
    -------
    segments : (M, 2) int32
        Segments over the contour vertices, grouped by triangle.
    p0, p1 : (V,) int64
        Vertex ``q`` lies on the edge from point ``p0[q]`` to ``p1[q]`` ...
    t : (V,) float64
        ... at fraction ``t[q]``.
    tri : (M,) int64
        The triangle each segment was cut from (an index map into ``tris``).
    """
    tris = np.asarray(tris, np.int64)
    values = np.asarray(values)
    if tris.ndim != 2 or tris.shape[1] != 3:
        raise DatasetError(f"marching_triangles: expected triangles of shape (M, 3), got {tris.shape}")
    if tris.size and (tris.min() < 0 or tris.max() >= len(values)):
        raise DatasetError(f"marching_triangles: triangle indices must lie in [0, {len(values)}), "
                           f"got {int(tris.min())}..{int(tris.max())}")
    up = values[tris] > iso
    ea, eb, src = [], [], []
    for (u, w, z) in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        # vertex u alone on its side: segment between edges (u,w) and (u,z)
        sel = np.flatnonzero((up[:, u] != up[:, w]) & (up[:, u] != up[:, z]))
        if len(sel):
            ea.append(np.stack([tris[sel, u], tris[sel, u]], axis=1))
            eb.append(np.stack([tris[sel, w], tris[sel, z]], axis=1))
            src.append(sel)
    if not ea:
        return (np.zeros((0, 2), np.int32), np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0),
                np.zeros(0, np.int64))
    ea = np.concatenate(ea)
    eb = np.concatenate(eb)
    src = np.concatenate(src)
    order = np.argsort(src, kind="stable")
    ea, eb, src = ea[order], eb[order], src[order]
    segs, p0, p1, t = _edge_vertices(ea, eb, values, iso)
    return segs.astype(np.int32), p0, p1, t, src


def contour_cells(ug: UnstructuredGrid, values: np.ndarray, iso: float = 0.0, *, progress=None, cancel=None,
                  extra_point_data: dict | None = None) -> TriangleMesh | UnstructuredGrid:
    """Contour an UnstructuredGrid: hexahedra by marching hexahedra (:func:`marching_hexahedra`, the
    marching-cubes table per cell), tetrahedra by marching tetrahedra, with vertices shared across both;
    when it has no volume cells, its triangle/quad cells by marching triangles.

    Parameters
    ----------
    ug : UnstructuredGrid
    values : (N,) array
        The contoured scalar (finite).
    iso : float
        The contour value.
    progress, cancel
        Progress callback and cancel token.
    extra_point_data : mapping name -> (N,) or (N, C) array, optional
        More per-point arrays to resample.

    Returns
    -------
    TriangleMesh or UnstructuredGrid
        A TriangleMesh from volume cells, else an UnstructuredGrid of line cells; point attributes
        interpolated, cell attributes copied from the source cell, ``source_cell`` (M,) int64.
    """
    values = np.asarray(values).reshape(-1)
    if len(values) != ug.n_points:
        raise DatasetError(f"contour: expected {ug.n_points} values, got {len(values)}")
    iso = finite_number("contour: iso value", iso)
    finite_values("contour: the contoured values", values)
    report(progress, cancel, 0.0, "marching hexahedra / tetrahedra")
    tet_ids, tets = cell_block(ug, CellType.TETRA)
    hex_ids, hexes = cell_block(ug, CellType.HEXAHEDRON)
    extra = extra_point_data or {}
    if len(tet_ids) or len(hex_ids):
        pts = ug.points
        faces, p0, p1, t, cells = _march_cells(pts, [("hex", hexes, hex_ids), ("tet", tets, tet_ids)], values, iso)
        faces, p0, p1, t, ok = _merge_endpoint_vertices(faces, p0, p1, t, len(pts))
        if ok is not None:
            cells = cells[ok]
        report(progress, cancel, 0.8, "resampling attributes")
        verts = lerp(pts, p0, p1, t)
        pd = interpolate_attrs({**ug.point_data, **extra}, p0, p1, t)
        cd = {k: a[cells] for k, a in ug.cell_data.items()}
        cd["source_cell"] = cells
        report(progress, cancel, 1.0, "contour done")
        return TriangleMesh(verts, faces, point_data=pd, cell_data=cd)
    tris, tparent = [], []
    ids, conn = ug.cells_of_type(CellType.TRIANGLE)
    tris.append(conn)
    tparent.append(ids)
    ids, conn = ug.cells_of_type(CellType.QUAD)
    if len(ids):
        tris.append(conn[:, [[0, 1, 2], [0, 2, 3]]].reshape(-1, 3))
        tparent.append(np.repeat(ids, 2))
    pids, poff, pconn = ug.polygons()
    if len(pids):                              # polygons: fans if convex, else ear-clipped
        ptris, powner = polygon_triangles(ug.points, poff, pconn)
        tris.append(ptris)
        tparent.append(pids[powner])
    tris = np.concatenate(tris)
    tparent = np.concatenate(tparent).astype(np.int64)
    if len(tris) == 0:
        raise DatasetError("contour: the UnstructuredGrid has no tetra, hexahedron, triangle, polygon or quad cells")
    return _lines_from_triangles(ug.points, tris, tparent, values, iso, ug.point_data, ug.cell_data, extra)


def _lines_from_triangles(points, tris, parent, values, iso, point_data, cell_data, extra):
    segs, p0, p1, t, src = marching_triangles(tris, values, iso)
    segs, p0, p1, t, ok = _merge_endpoint_vertices(segs, p0, p1, t, len(points))
    if ok is not None:
        src = src[ok]
    cells = parent[src]
    verts = lerp(np.asarray(points), p0, p1, t)
    pd = interpolate_attrs({**point_data, **extra}, p0, p1, t)
    cd = {k: a[cells] for k, a in cell_data.items()}
    cd["source_cell"] = cells
    return UnstructuredGrid.from_cells(verts, {"line": segs}, point_data=pd, cell_data=cd)


def contour_kind(ds) -> str | None:
    """What contouring ``ds`` (an iso-value or an implicit cut) yields.

    Parameters
    ----------
    ds : Dataset

    Returns
    -------
    str or None
        ``"surface"`` (a TriangleMesh, from 3-D grids and tetra/hexahedron cells), ``"lines"`` (line cells,
        from 2-D grids, meshes and triangle/quad cells) or None when it has nothing to contour (point
        clouds, lines, vertices, 1-D grids).
    """
    if isinstance(ds, Grid):
        n = sum(d > 1 for d in ds.dims)
        return "surface" if n == 3 else "lines" if n == 2 else None
    if isinstance(ds, TriangleMesh):
        return "lines" if ds.n_faces else None
    if isinstance(ds, UnstructuredGrid):
        if np.isin(ds.cell_types, (CellType.TETRA, CellType.HEXAHEDRON)).any():
            return "surface"
        return "lines" if np.isin(ds.cell_types, (CellType.TRIANGLE, CellType.QUAD, CellType.POLYGON)).any() \
            else None
    return None


def contour_mesh(mesh: TriangleMesh, values: np.ndarray, iso: float = 0.0, *, progress=None, cancel=None,
                 extra_point_data: dict | None = None) -> UnstructuredGrid:
    """Marching triangles on a TriangleMesh: contour curves.

    Parameters
    ----------
    mesh : TriangleMesh
    values : (N,) array
        The contoured scalar (finite).
    iso : float
        The contour value.
    progress, cancel
        Progress callback and cancel token.
    extra_point_data : mapping name -> (N,) or (N, C) array, optional
        More per-point arrays to resample.

    Returns
    -------
    UnstructuredGrid
        Line cells; point attributes interpolated, cell attributes copied from the cut triangle,
        ``source_cell`` (M,) int64.
    """
    values = np.asarray(values).reshape(-1)
    if len(values) != mesh.n_points:
        raise DatasetError(f"contour: expected {mesh.n_points} values, got {len(values)}")
    iso = finite_number("contour: iso value", iso)
    finite_values("contour: the contoured values", values)
    report(progress, cancel, 0.0, "marching triangles")
    out = _lines_from_triangles(mesh.points, mesh.faces, np.arange(mesh.n_faces), values, iso,
                                mesh.point_data, mesh.cell_data, extra_point_data or {})
    report(progress, cancel, 1.0, "contour done")
    return out


def isosurface(dataset: Dataset, scalar: str | None = None, value: float = 0.0, *, time_index: int | None = None,
               progress=None, cancel=None) -> TriangleMesh | UnstructuredGrid:
    """Contour a point scalar at ``value``: grids → TriangleMesh (marching cubes; 2-D grids → lines),
    UnstructuredGrid volume cells → TriangleMesh (marching tetrahedra), TriangleMesh → UnstructuredGrid
    of lines (marching triangles).

    Parameters
    ----------
    dataset : Grid, UnstructuredGrid or TriangleMesh
    scalar : str, optional
        A 1-component point attribute; default the dataset's only scalar.
    value : float
        The iso value (finite).
    time_index : int, optional
        Time step of a time-dependent grid (default 0).
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    TriangleMesh or UnstructuredGrid
        See :func:`contour`.
    """
    value = finite_number("isosurface: value", value)
    time_index = check_time_index(dataset, time_index, "isosurface")
    name = scalar or dataset.default_scalar()
    kind, a = dataset.attribute(name)
    if kind != "point":
        raise DatasetError(f"isosurface: {name!r} is a cell attribute; contouring needs a point attribute")
    if isinstance(dataset, Grid):
        a = time_step(dataset, a, time_index)
        if a.ndim != 3:
            raise DatasetError(f"isosurface: {name!r} has {a.shape[-1]} components; need a scalar")
    elif a.ndim != 1:
        raise DatasetError(f"isosurface: {name!r} has {a.shape[1]} components; need a scalar")
    finite_values(f"isosurface: scalar {name!r}", a)
    return contour(dataset, a, value, time_index=time_index, progress=progress, cancel=cancel, who="isosurface",
                   _checked=True)


def contour(dataset: Dataset, values: np.ndarray, iso: float = 0.0, *, time_index: int | None = None,
            progress=None, cancel=None, extra_point_data: dict | None = None, who: str = "contour",
            _checked: bool = False) -> Dataset:
    """Contour per-point ``values`` of any dataset with cells at ``iso``: the one dispatch from a dataset
    type to its contouring algorithm (used by :func:`isosurface` and :func:`~.cutting.cut`).

    Parameters
    ----------
    dataset : Grid, UnstructuredGrid or TriangleMesh
    values : array
        Per-point values: grid-shaped (nx, ny, nz) for grids, (N,) otherwise.
    iso : float
        The contour value.
    time_index : int, optional
        Time step of a time-dependent grid's attributes to resample (default 0).
    progress, cancel
        Progress callback and cancel token (:mod:`~splatview.algorithms.core.progress`).
    extra_point_data : mapping name -> (N,) or (N, C) array, optional
        More flat per-point arrays to resample onto the contour (e.g. the implicit function).
    who : str
        The technique, for messages.

    Returns
    -------
    TriangleMesh or UnstructuredGrid
        3-D grids and tetra/hexahedron cells: a TriangleMesh (marching cubes / tetrahedra); 2-D grids,
        triangle/quad cells and meshes: an UnstructuredGrid of line cells (marching triangles). Every
        point attribute is interpolated, every cell attribute copied, plus ``source_cell`` (M,) int64.
    """
    if isinstance(dataset, Grid):
        return contour_grid(dataset, values, iso, time_index=time_index, progress=progress, cancel=cancel,
                            extra_point_data=extra_point_data, _checked=_checked)
    if isinstance(dataset, UnstructuredGrid):
        return contour_cells(dataset, values, iso, progress=progress, cancel=cancel,
                             extra_point_data=extra_point_data)
    if isinstance(dataset, TriangleMesh):
        return contour_mesh(dataset, values, iso, progress=progress, cancel=cancel,
                            extra_point_data=extra_point_data)
    raise DatasetError(f"{who}: cannot contour a {type(dataset).__name__}")

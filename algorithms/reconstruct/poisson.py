"""Screened Poisson surface reconstruction (Kazhdan, Bolitho & Hoppe 2006; Kazhdan & Hoppe 2013).

The oriented samples define a vector field ``V`` (each normal, weighted by the surface area its sample
stands for, splatted trilinearly onto the finest grid); the indicator function ``chi`` minimizes

    E(chi) = integral |grad chi - V|^2  +  2 screening * sum_s A_s chi(s)^2

(``A_s`` the area a sample stands for, in finest cells squared, from the kernel density of the samples two
levels above the finest; the screening pulls ``chi`` to zero at the samples with a weight that does not
depend on the depth), i.e. it solves the screened Poisson equation
``(L + S) chi = b`` with ``L`` the Laplacian (Neumann boundary), ``b_i = integral grad(phi_i) . V`` and
``S = 2 screening * sum_s A_s phi(s) phi(s)^T``, discretized with trilinear (degree-1 B-spline) finite
elements as in the reference implementation.

Adaptive grid. The domain is a cube 1.1 times the data's largest extent, of ``2**depth`` cells per side.
Levels up to ``DENSE_DEPTH`` (5) are stored entirely; every finer level stores only the 4x4x4-node bricks
within ``BAND`` cells of a cell holding a sample (an adaptive octree in brick form: memory grows with the
surface area, not the volume), plus the bricks that the prolongation to the finer band reads. The solve
is cascadic: each level is solved by Jacobi-preconditioned conjugate gradients, starting from the coarser
solution prolonged (exactly: the hat spaces are nested); on a sparse level the nodes on the border of the
stored band keep the coarser solution (Dirichlet data), so the finer levels correct the function only
near the samples, where the detail is. Right-hand sides of the coarser levels are the restriction of the
finest one (exact Galerkin: the same continuous ``V``).

Surface. The isovalue is the area-weighted mean of ``chi`` at the samples. The contour is extracted by
our marching cubes on the finest grid, by tiles (one per cell of the densest fully stored level) that hold
a straddling cell of some level, filled with the composite function (the finest level that stores a cell
defines it there; coarser levels, trilinearly interpolated, elsewhere) and welded by grid edge, so the
surface is closed (watertight) wherever it does not leave the domain; no dense finest grid is allocated.
Triangles are oriented outwards (towards increasing ``chi``, along the normals).

Density and trimming. Each output vertex gets ``density``: the kernel density of the samples at the vertex
(``rho(x) = sum_s sum_j phi_j(x) phi_j(s)`` over the hat functions of the level ``DENSITY_DEPTH`` above the
finest, i.e. a smooth sample count over about 4 finest cells around ``x``) divided by the median of the
same at the samples: ~1 where the surface is sampled, -> 0 on the parts that Poisson invents far from
any data (the "balloons" that close an open scan). ``trim = t`` removes the triangles with a vertex of
density below ``t`` (e.g. 0.1-0.3 for a raw range scan); ``None`` keeps the closed surface.

Noise. The samples' thickness across the surface is estimated first (RMS distance of 24 neighbours from
their PCA plane, median over 2000 samples, in finest cells: ~0.1 on a clean sampling). Thick (noisy)
data get the normals splatted with the trilinear kernel of a coarser level (one level up from half a
cell, two from two cells) and the screening divided by ``1 + 3 noise^2``, so that the surface follows the
mean of the samples rather than each one.

Departures from the reference implementation: one depth everywhere near the data (no per-sample depth
from the sampling density; the noise rule above is global), trilinear normal splatting, and a cascadic
solve without V-cycles (the coarse levels are not corrected afterwards by the finer residuals).

Memory. :func:`poisson_memory` estimates the peak bytes from the number of points and the depth (assuming a
surface area of a few times the square of the domain's side); :func:`poisson_arrays` refuses a depth whose
estimate exceeds the memory available, and checks again with the actual band once the bricks are known.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from splatview.algorithms.core.datasets import Dataset, DatasetError, TriangleMesh
from splatview.algorithms.core.progress import CancelToken, ProgressFn, report
from splatview.algorithms.core.validate import finite_number, integer
from splatview.algorithms.extract.contour import marching_cubes
from splatview.algorithms.reconstruct import _poisson as K
from splatview.algorithms.reconstruct.common import cloud_arrays, mesh_from_arrays
from splatview.algorithms.reconstruct.normals import ensure_normals

__all__ = ["PoissonResult", "poisson_arrays", "poisson_surface", "poisson_memory",
           "DENSE_DEPTH", "BAND", "SCALE", "MAX_DEPTH"]

#: levels up to this depth are stored entirely
DENSE_DEPTH = 5
#: a sparse level stores the bricks within this many of its cells of a cell holding a sample
BAND = 2
#: the domain cube's side, as a multiple of the data's largest extent
SCALE = 1.1
#: depths above this are refused outright
MAX_DEPTH = 16
#: the sample density is estimated this many levels above the finest (cells 2**DENSITY_DEPTH finer cells wide)
DENSITY_DEPTH = 2
#: conjugate-gradient iterations at most, and relative tolerance, per level (dense, sparse)
CG_ITERS = (200, 40)
CG_TOL = (1e-4, 1e-3)
#: samples and neighbours of the noise estimate
NOISE_SAMPLES = 2000
NOISE_K = 24
#: the screening is divided by 1 + NOISE_SCREEN (noise / cell)^2 (noisy samples pull the surface less)
NOISE_SCREEN = 3.0
#: the screening term's weight is SCREEN_SCALE * screening * (area per sample)
SCREEN_SCALE = 2.0
#: levels with more stored nodes than this apply the screening per sample, not as per-node stencils
STENCIL_NODES = 8_000_000
#: finest-grid nodes per contour batch
CONTOUR_NODES = 10_000_000

_BYTES_PER_SAMPLE = 420        # points, normals, grid coordinates, weights, sort keys, corner ids and weights
_BYTES_PER_NODE = 38           # field, right-hand side, mask + the five CG vectors of the level being solved
_AREA_FACTOR = 3.0             # assumed surface area / domain side^2 of the a priori estimate
_BAND_BRICKS = 2.5             # bricks across the band, per brick of surface


@dataclass(frozen=True)
class PoissonResult:
    """The reconstructed surface.

    Attributes
    ----------
    vertices : ndarray, shape (V, 3) float64
    faces : ndarray, shape (F, 3) int32
        Oriented outwards (along the sample normals).
    density : ndarray, shape (V,) float32
        Sample density around each vertex relative to the median at the samples (~1 on the data, -> 0 far
        from it).
    iso : float
        The isovalue (area-weighted mean of the indicator function at the samples).
    depth : int
        The octree depth solved.
    """

    vertices: np.ndarray
    faces: np.ndarray
    density: np.ndarray
    iso: float
    depth: int


class _Level:
    """One level of the brick hierarchy."""

    def __init__(self, level: int, depth: int, bricks: np.ndarray, dense: bool):
        self.level = level
        self.n = 1 << level
        self.scale = float(1 << (depth - level))   # finest cells per cell of this level
        self.dense = dense
        nbs = self.n // 4 + 1
        self.T = np.full((nbs, nbs, nbs), -1, np.int32)
        self.bricks = np.ascontiguousarray(bricks, np.int32)
        self.T[self.bricks[:, 0], self.bricks[:, 1], self.bricks[:, 2]] = np.arange(len(bricks), dtype=np.int32)
        off = np.stack(np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1], indexing="ij"), -1).reshape(-1, 3)
        off = off[np.lexsort((off[:, 0], off[:, 1], off[:, 2]))]       # o = (dx+1) + 3(dy+1) + 9(dz+1)
        nb = np.empty((len(bricks), 27), np.int32)
        for o, d in enumerate(off):
            q = self.bricks + d
            ok = ((q >= 0) & (q < nbs)).all(axis=1)
            col = np.full(len(bricks), -1, np.int32)
            col[ok] = self.T[q[ok, 0], q[ok, 1], q[ok, 2]]
            nb[:, o] = col
        self.nbr = nb
        self.free = np.zeros(len(bricks) * 64, np.uint8)
        K.free_nodes(self.bricks, self.nbr, self.n, dense, self.free)
        self.x = np.zeros(len(bricks) * 64, np.float32)
        self.b = np.zeros(len(bricks) * 64, np.float32)

    @property
    def nodes(self) -> int:
        """int: stored nodes."""
        return len(self.bricks) * 64

    def corners(self, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Trilinear corner nodes and weights of the samples (finest-grid coordinates ``g``).

        Parameters
        ----------
        g : (N, 3) float64

        Returns
        -------
        ids : (N, 8) int64
        wts : (N, 8) float32
        """
        ids = np.empty((len(g), 8), np.int64)
        wts = np.empty((len(g), 8), np.float32)
        K.sample_corners(g, self.scale, self.T, self.n, ids, wts)
        return ids, wts


def _available_memory() -> int:
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_AVPHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 8 << 30


def _bricks_estimate(level: int) -> float:
    nbs = (1 << level) // 4 + 1
    return float(min(float(nbs) ** 3, _AREA_FACTOR * _BAND_BRICKS * 1.5 * float(nbs) ** 2))


def _memory(n_points: int, depth: int, sparse_bricks: dict[int, float] | None = None) -> int:
    """Peak bytes: samples, every level's stored nodes and brick tables, the finest level's vector field,
    a contour slab and the output."""
    total = float(n_points) * _BYTES_PER_SAMPLE
    finest = 0.0
    for lv in range(min(2, depth), depth + 1):
        nbs = float((1 << lv) // 4 + 1)
        if lv <= DENSE_DEPTH:
            nb = nbs ** 3
        elif sparse_bricks is not None and lv in sparse_bricks:
            nb = float(sparse_bricks[lv])
        else:
            nb = _bricks_estimate(lv)
        total += nb * 64 * 9 + nbs ** 3 * 4 + nb * 27 * 4
        finest = nb * 64
    total += finest * (_BYTES_PER_NODE - 9 + 12)          # CG vectors of the finest level + its vector field
    side = float((1 << depth) + 1)
    total += min(side ** 3, 2 * CONTOUR_NODES) * 8              # batch values and marching-cubes masks
    total += _AREA_FACTOR * float(4 ** depth) * 2.0 * 60   # output vertices, faces, welding keys
    return int(total)


def poisson_memory(n_points: int, depth: int) -> int:
    """Estimated peak memory of :func:`poisson_arrays` in bytes.

    Parameters
    ----------
    n_points : int
        Number of samples (>= 1).
    depth : int
        Octree depth (>= 1).

    Returns
    -------
    int
        Bytes (an a priori estimate that assumes a surface area of about three squared domain sides; the
        solver checks again with the actual band before it solves).
    """
    n_points = integer("poisson: n_points", n_points, lo=1)
    depth = integer("poisson: depth", depth, lo=1)
    return _memory(n_points, depth)


def _check_memory(need: int, depth: int, n: int) -> None:
    avail = _available_memory()
    if need > 0.75 * avail:
        raise DatasetError(f"poisson: depth {depth} on {n} points needs about {need / 2**30:.3g} GiB, more than "
                           f"the {avail / 2**30:.3g} GiB of memory available; use a smaller depth")


def _band_bricks(g: np.ndarray, scale: float, n: int) -> np.ndarray:
    """Bricks (M, 3) int32 of a level holding the nodes within BAND cells of a cell that holds a sample."""
    nbs = n // 4 + 1
    cell = np.clip(np.floor(g / scale).astype(np.int64), 0, n - 1)
    key = np.unique(cell[:, 0] + (n + 1) * (cell[:, 1] + (n + 1) * cell[:, 2]))
    c = np.stack([key % (n + 1), (key // (n + 1)) % (n + 1), key // ((n + 1) * (n + 1))], axis=1)
    lo = np.clip(c - BAND, 0, n) >> 2
    hi = np.clip(c + 1 + BAND, 0, n) >> 2
    keys = []
    for dz in range(3):
        for dy in range(3):
            for dx in range(3):
                q = lo + np.array([dx, dy, dz])
                ok = (q <= hi).all(axis=1)
                q = q[ok]
                keys.append(np.unique(q[:, 0] + nbs * (q[:, 1] + nbs * q[:, 2])))
    key = np.unique(np.concatenate(keys))
    return np.stack([key % nbs, (key // nbs) % nbs, key // (nbs * nbs)], axis=1).astype(np.int32)


def _covering_bricks(bricks: np.ndarray, finer: np.ndarray, n: int) -> np.ndarray:
    """``bricks`` plus the bricks of this level holding every node that the trilinear prolongation to the
    finer level's stored nodes reads, with one node to spare (so the finer band's Dirichlet values and the
    composite function agree)."""
    nbs = n // 4 + 1
    f = finer.astype(np.int64)
    lo = np.clip(2 * f - 1, 0, n) >> 2               # a fine brick holds fine nodes 4b..4b+3
    hi = np.clip(2 * f + 3, 0, n) >> 2               # ... read from coarse nodes 2b-1 .. 2b+3 (margin 1)
    keys = [bricks[:, 0].astype(np.int64) + nbs * (bricks[:, 1] + nbs * bricks[:, 2].astype(np.int64))]
    for dz in range(2):
        for dy in range(2):
            for dx in range(2):
                q = np.minimum(lo + np.array([dx, dy, dz]), hi)
                keys.append(q[:, 0] + nbs * (q[:, 1] + nbs * q[:, 2]))
    key = np.unique(np.concatenate(keys))
    return np.stack([key % nbs, (key // nbs) % nbs, key // (nbs * nbs)], axis=1).astype(np.int32)


def _noise_cells(g: np.ndarray) -> float:
    """Median thickness of the samples across their surface (the RMS distance of NOISE_K neighbours from
    their PCA plane, at NOISE_SAMPLES seeded samples), in finest cells."""
    if len(g) < NOISE_K + 1:
        return 0.0
    tree = cKDTree(g)
    m = min(NOISE_SAMPLES, len(g))
    q = g[np.random.default_rng(0).choice(len(g), m, replace=False)]
    _, nb = tree.query(q, k=NOISE_K, workers=-1)
    nbp = g[nb]
    d = nbp - nbp.mean(axis=1, keepdims=True)
    lam = np.linalg.eigvalsh(np.einsum("mki,mkj->mij", d, d) / NOISE_K)[:, 0]
    return float(np.sqrt(max(np.median(lam), 0.0)))


def _dense_bricks(n: int) -> np.ndarray:
    nbs = n // 4 + 1
    k, j, i = np.meshgrid(np.arange(nbs), np.arange(nbs), np.arange(nbs), indexing="ij")
    return np.stack([i.ravel(), j.ravel(), k.ravel()], axis=1).astype(np.int32)


def _solve_level(lv: _Level, W: np.ndarray, ids, wts, sw, progress, cancel, f0: float, f1: float) -> int:
    """Jacobi-preconditioned CG on the free nodes of one level (x holds the initial guess and the
    Dirichlet values). Returns the iterations run."""
    h = lv.scale
    free = lv.free
    freef = free.astype(np.float32)
    dg = np.empty(lv.nodes, np.float32)
    K.stencil_diagonal(lv.bricks, free, lv.n, W, h, dg)
    K.screen_diagonal(ids, wts, sw, free, dg)
    dinv = (1.0 / np.maximum(dg, 1e-30)).astype(np.float32) * freef
    del dg
    ap = np.empty(lv.nodes, np.float32)
    srow = np.full(lv.nodes, -1, np.int32)
    per_sample = len(ids) * 16 < 27 * lv.nodes // 4 or lv.nodes > STENCIL_NODES
    if per_sample:
        sst = np.zeros((1, 27), np.float32)
    else:
        sst = K.screen_stencil(ids, wts, sw, free, srow)

    def apply(v, out):
        K.apply_stencil(lv.bricks, lv.nbr, free, lv.n, W, h, srow, sst, v, out)
        if per_sample:
            K.screen_add(ids, wts, sw, free, v, out)

    apply(lv.x, ap)
    r = (lv.b - ap) * freef
    z = dinv * r
    p = z.copy()
    rz = K.dot(r, z)
    rz0 = rz
    dense = 0 if lv.dense else 1
    iters, tol = CG_ITERS[dense], CG_TOL[dense]
    it = 0
    while it < iters and rz > (tol * tol) * rz0 and rz > 0:
        apply(p, ap)
        pap = K.dot(p, ap)
        if not pap > 0:
            break
        alpha = rz / pap
        rz_new = K.cg_step(alpha, p, ap, lv.x, r, dinv, z)
        K.cg_direction(rz_new / rz, z, p)
        rz = rz_new
        it += 1
        report(progress, cancel, f0 + (f1 - f0) * it / iters, f"level {lv.level}: CG iteration {it}")
    return it


def _weld(side: int, keys: list, ts: list, faces_all: list) -> tuple[np.ndarray, np.ndarray]:
    """One vertex per finest-grid edge (key = 3 * flat node + axis): positions in finest-grid units."""
    if not keys:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int32)
    key = np.concatenate(keys)
    t = np.concatenate(ts)
    faces = np.concatenate(faces_all)
    uniq, first, inv = np.unique(key, return_index=True, return_inverse=True)
    faces = inv.reshape(-1)[faces].astype(np.int32)
    t = t[first].astype(np.float64)
    ax = (uniq % 3).astype(np.int64)
    node = uniq // 3
    ijk = np.stack([node % side, (node // side) % side, node // (side * side)], axis=1).astype(np.float64)
    ijk[np.arange(len(uniq)), ax] += t
    return ijk, faces


def _contour(levels: list[_Level], depth: int, iso: float, progress, cancel, f0: float, f1: float):
    """Marching cubes of the composite function on the finest grid, welded by grid edge.

    With sparse levels the finest grid is contoured by *tiles*, one per cell of the densest fully stored
    level: only the tiles holding a cell, of any level, whose corner values straddle the isovalue (the
    composite is continuous and trilinear on each cell of the finest level that stores it, so it crosses
    the isovalue only in such cells). Tiles are
    batched side by side along x with a gap column whose triangles are dropped."""
    side = (1 << depth) + 1
    base = [lv for lv in levels if lv.dense][-1]
    sparse = [lv for lv in levels if not lv.dense]
    keys, ts, faces_all = [], [], []
    if not sparse:
        grid = np.zeros((side, side, side), np.float32, order="F")
        K.overlay(grid, np.zeros(3, np.int64), int(base.scale), base.bricks, base.T, base.n, base.x)
        faces, p0, _p1, t, _cells, axis = marching_cubes(grid, iso)
        return _weld(side, [p0 * 3 + axis], [t], [faces.astype(np.int64)])
    S = int(base.scale)
    nt = base.n
    cand = np.zeros((nt, nt, nt), np.uint8)
    eps = 1e-6 * max(1.0, abs(iso))
    for lv in [base] + sparse:
        K.mark_tiles(lv.bricks, lv.T, lv.n, lv.x, iso, eps, int(lv.scale), S, cand)
    tiles = np.argwhere(cand.transpose(2, 1, 0))[:, ::-1].astype(np.int64)   # z-major order
    per = max(1, CONTOUR_NODES // ((S + 2) * (S + 1) * (S + 1)))
    nv = 0
    for bi, a in enumerate(range(0, len(tiles), per)):
        tb = np.ascontiguousarray(tiles[a:a + per])
        batch = np.zeros((len(tb) * (S + 2), S + 1, S + 1), np.float32, order="F")
        for lv in [base] + sparse:
            K.fill_tiles(batch, tb, S, int(lv.scale), lv.T, lv.n, lv.x)
        report(progress, cancel, f0 + (f1 - f0) * min(1.0, (a + per) / len(tiles)), "contouring")
        faces, p0, _p1, t, cells, axis = marching_cubes(batch, iso)
        nxb = batch.shape[0]
        keep = (cells % (nxb - 1)) % (S + 2) < S
        faces = faces[keep]
        used = np.zeros(len(p0), bool)
        used[faces.ravel()] = True
        remap = np.cumsum(used) - 1
        faces = remap[faces]
        p0, t, axis = p0[used], t[used], axis[used]
        ix = p0 % nxb
        tile = ix // (S + 2)
        g = tb[tile] * S
        gx = g[:, 0] + ix % (S + 2)
        gy = g[:, 1] + (p0 // nxb) % (S + 1)
        gz = g[:, 2] + p0 // (nxb * (S + 1))
        keys.append((gx + side * (gy + side * gz)) * 3 + axis)
        ts.append(t)
        faces_all.append(faces.astype(np.int64) + nv)
        nv += len(p0)
        del batch
    return _weld(side, keys, ts, faces_all)


def poisson_arrays(points, normals, *, depth: int = 8, screening: float = 4.0, trim: float | None = None,
                   progress: ProgressFn | None = None, cancel: CancelToken | None = None) -> PoissonResult:
    """Screened Poisson reconstruction of oriented samples.

    Parameters
    ----------
    points : (N, 3) array
        The samples (N >= 4, finite).
    normals : (N, 3) array
        Their oriented normals (pointing out of the surface; need not be unit length, but nonzero).
    depth : int
        Octree depth: the finest grid has ``2**depth`` cells along the domain cube (1 <= depth; the memory
        estimate decides how deep is possible: 10 on 10**6 points takes a few GiB).
    screening : float
        Weight (>= 0) of the screening term that pulls the surface through the samples (0: the unscreened
        2006 method, smoother and farther from the samples).
    trim : float, optional
        Remove the triangles with a vertex whose relative sample density is below this (0 <= trim; ~0.1-0.3
        removes the surface invented far from the data of an open scan). None keeps the closed surface.
    progress, cancel
        Progress callback (per level, CG iteration and contour batch) and cancel token.

    Returns
    -------
    PoissonResult
        vertices (V, 3) float64, faces (F, 3) int32, density (V,) float32, iso, depth.
    """
    pts, nrm = cloud_arrays(points, normals, need_normals=True, who="poisson")
    depth = integer("poisson: depth", depth, lo=1, hi=MAX_DEPTH)
    screening = finite_number("poisson: screening", screening)
    if screening < 0:
        raise DatasetError(f"poisson: screening must be >= 0, got {screening}")
    if trim is not None:
        trim = finite_number("poisson: trim", trim)
        if trim < 0:
            raise DatasetError(f"poisson: trim must be >= 0 (a relative density), got {trim}")
    n_pts = len(pts)
    _check_memory(_memory(n_pts, depth), depth, n_pts)
    report(progress, cancel, 0.0, "poisson: sample weights")

    lo, hi = pts.min(axis=0), pts.max(axis=0)
    ext = float((hi - lo).max())
    if not ext > 0:
        raise DatasetError("poisson: the points all coincide")
    side = SCALE * ext
    origin = 0.5 * (lo + hi) - 0.5 * side
    nfine = 1 << depth
    hcell = side / nfine
    g = (pts - origin) / hcell
    cell = np.clip(np.floor(g).astype(np.int64), 0, nfine - 1) >> 2
    nbs = nfine // 4 + 1
    order = np.argsort(cell[:, 0] + nbs * (cell[:, 1] + nbs * cell[:, 2]), kind="stable")
    g = np.ascontiguousarray(g[order])
    nrm = nrm[order]
    del cell

    report(progress, cancel, 0.05, "poisson: octree")

    lmin = min(2, depth)
    levels: list[_Level] = []
    finer = None
    for lv in range(depth, lmin - 1, -1):            # fine to coarse: each band covers the finer one
        n = 1 << lv
        dense = lv <= DENSE_DEPTH
        if dense:
            bricks = _dense_bricks(n)
        else:
            bricks = _band_bricks(g, float(1 << (depth - lv)), n)
            if finer is not None:
                bricks = _covering_bricks(bricks, finer, n)
        levels.insert(0, _Level(lv, depth, bricks, dense))
        finer = bricks
        report(progress, cancel, 0.05 + 0.05 * (depth - lv + 1) / (depth - lmin + 1), f"poisson: level {lv}")
    _check_memory(_memory(n_pts, depth, {lv.level: len(lv.bricks) for lv in levels if not lv.dense}), depth, n_pts)

    # kernel density at the level DENSITY_DEPTH above the finest: rho(x) = sum_s K(x, s), K(x, s) =
    # sum_j phi_j(x) phi_j(s); the area a sample stands for is (2/3) h^2 / rho(s) (2/3: the mean of
    # sum_j phi_j^2 across a cell, which a plane through the samples integrates to)
    klev = levels[max(0, len(levels) - 1 - DENSITY_DEPTH)]
    kids, kwts = klev.corners(g)
    rho = np.zeros(klev.nodes)
    K.splat_counts(kids, kwts, rho)
    rho_s = np.empty(n_pts)
    K.interp_sum(kids, kwts, rho, rho_s)
    del kids, kwts
    rho_med = float(np.median(rho_s))
    area = (2.0 / 3.0) * klev.scale ** 2 / np.maximum(rho_s, 1e-12)
    med = float(np.median(area))
    area = np.clip(area, 0.1 * med, 10.0 * med)

    fine = levels[-1]
    ids, wts = fine.corners(g)
    noise = _noise_cells(g)
    up = min(0 if noise < 0.5 else 1 if noise < 2.0 else 2, len(levels) - 1)
    slev = levels[-1 - up]
    sids, swts = (ids, wts) if up == 0 else slev.corners(g)
    V = np.zeros((slev.nodes, 3), np.float32)
    K.splat_vectors(sids, swts, (nrm * area[:, None] / slev.scale ** 3).astype(np.float64), V)
    del sids, swts
    for a, b in zip(levels[len(levels) - 1 - up:-1], levels[len(levels) - up:]):
        Vf = np.empty((b.nodes, 3), np.float32)
        for c in range(3):
            comp = np.empty(b.nodes, np.float32)
            K.prolong(b.bricks, b.n, a.T, np.ascontiguousarray(V[:, c]), comp)
            Vf[:, c] = comp
        V = Vf
    K.divergence(fine.bricks, fine.nbr, fine.n, V, fine.b)
    del V
    for a, b in zip(levels[::-1][:-1], levels[::-1][1:]):
        K.restrict(b.bricks, b.n, a.T, a.n, a.b, b.b)
    report(progress, cancel, 0.12, "poisson: solving")

    W = K.stencil_table()
    sw = (SCREEN_SCALE * screening / (1.0 + NOISE_SCREEN * noise * noise) * area).astype(np.float64)
    work = np.array([float(lv.nodes) * (4.0 if lv.dense else 1.0) for lv in levels])
    acc = 0.12 + 0.63 * np.concatenate([[0.0], np.cumsum(work) / work.sum()])
    for i, lv in enumerate(levels):
        if i > 0:
            prev = levels[i - 1]
            K.prolong(lv.bricks, lv.n, prev.T, prev.x, lv.x)
        lids, lwts = (ids, wts) if lv is fine else lv.corners(g)
        _solve_level(lv, W, lids, lwts, sw, progress, cancel, float(acc[i]), float(acc[i + 1]))
        if lv is not fine:
            del lids, lwts
        lv.b = None
    vals = np.empty(n_pts)
    K.sample_values(ids, wts, fine.x, vals)
    iso = float(np.sum(area * vals) / np.sum(area))
    del ids, wts
    report(progress, cancel, 0.75, "poisson: contouring")

    ijk, faces = _contour(levels, depth, iso, progress, cancel, 0.75, 0.93)
    del levels
    report(progress, cancel, 0.93, "poisson: density")
    density = np.empty(len(ijk), np.float32)
    chunk = 1 << 20
    for a in range(0, len(ijk), chunk):
        vids, vwts = klev.corners(np.ascontiguousarray(ijk[a:a + chunk]))
        out = np.empty(len(vids))
        K.interp_sum(vids, vwts, rho, out)
        density[a:a + chunk] = out / rho_med
    del rho, klev
    if trim is not None and len(faces):
        keep = (density[faces] >= trim).all(axis=1)
        faces = faces[keep]
        used = np.zeros(len(ijk), bool)
        used[faces.ravel()] = True
        remap = np.cumsum(used) - 1
        faces = remap[faces].astype(np.int32)
        ijk, density = ijk[used], density[used]
    verts = origin + ijk * hcell
    report(progress, cancel, 1.0, "poisson: done")
    return PoissonResult(verts, np.ascontiguousarray(faces, np.int32), density, iso, depth)


def poisson_surface(ds, *, depth: int = 8, screening: float = 4.0, trim: float | None = None, k: int = 10,
                    progress: ProgressFn | None = None, cancel: CancelToken | None = None) -> TriangleMesh:
    """Screened Poisson surface of a cloud (its normals, or normals estimated and oriented when it has none).

    Parameters
    ----------
    ds : PointCloud, TriangleMesh or (N, 3) array
        The samples.
    depth, screening, trim
        As :func:`poisson_arrays`.
    k : int
        Neighbours of the normal estimate when the cloud has no normals.
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    TriangleMesh
        Outward-oriented triangles, point_data ``density`` (float32, relative sample density).
    """
    if not isinstance(ds, (Dataset, np.ndarray, list, tuple)):
        raise DatasetError(f"poisson: expected a PointCloud, a mesh or an (N, 3) array, got {type(ds).__name__}")
    pts, nrm = ensure_normals(ds, k=k, progress=progress, cancel=cancel)
    res = poisson_arrays(pts, nrm, depth=depth, screening=screening, trim=trim, progress=progress, cancel=cancel)
    return mesh_from_arrays(res.vertices, res.faces, point_data={"density": res.density})


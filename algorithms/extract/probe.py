"""Generalized cutting / probing: resample a source dataset's attributes on an arbitrary target.

``probe(source, target)`` interpolates every source attribute at the target's points (or cell
centers) and returns the target with the new attributes plus ``valid`` (uint8: 1 where the
location lies inside the source, 0 outside). Outside values are NaN, never silently zero.

Interpolation: trilinear on ImageData / RectilinearGrid; on StructuredGrid and UnstructuredGrid
volume cells, barycentric (linear) in tetrahedra (hexahedra split into 6 tets), found with a
uniform bin grid over the tets' bounding boxes. Source cell attributes are sampled as the value of
the containing cell (piecewise constant).
"""
from __future__ import annotations

import numpy as np

from ..core.attributes import cell_centers, time_step, with_attributes
from ..core.cells import grid_cells
from ..core.datasets import (
    Dataset,
    DatasetError,
    Grid,
    ImageData,
    PointCloud,
    RectilinearGrid,
    StructuredGrid,
    UnstructuredGrid,
)
from ..core.progress import report
from ..core.tets import extend_to_centres, hex_tets, volume_tets
from ..core.validate import time_index as check_time_index

try:
    from numba import njit
except ImportError:  # pragma: no cover
    njit = None

__all__ = ["probe", "cell_centers", "with_attributes", "locate_in_tets", "locate_on_axes"]

_EPS = 1e-6


# ----------------------------------------------------------------------------- helpers


def _nan_fill(vals: np.ndarray, valid: np.ndarray) -> np.ndarray:
    out = vals.astype(np.float64 if vals.dtype == np.float64 else np.float32, copy=True)
    out[~valid] = np.nan
    return out


# ----------------------------------------------------------------------------- grid sources


def _axis_locate(coords: np.ndarray, x: np.ndarray, uniform: tuple | None):
    """(i0, frac, valid) of coordinates x along one axis."""
    n = len(coords)
    if uniform is not None:
        o, s = uniform
        u = (x - o) / s
        tol = _EPS * max(n - 1, 1)
        valid = (u >= -tol) & (u <= (n - 1) + tol)
        if n == 1:
            return np.zeros(len(x), np.int64), np.zeros(len(x)), np.abs(u) <= tol
        i0 = np.clip(np.floor(u), 0, n - 2).astype(np.int64)
        return i0, np.clip(u - i0, 0.0, 1.0), valid
    span = coords[-1] - coords[0] if n > 1 else 1.0
    tol = _EPS * span
    valid = (x >= coords[0] - tol) & (x <= coords[-1] + tol)
    if n == 1:
        return np.zeros(len(x), np.int64), np.zeros(len(x)), valid
    i0 = np.clip(np.searchsorted(coords, x, side="right") - 1, 0, n - 2).astype(np.int64)
    f = (x - coords[i0]) / (coords[i0 + 1] - coords[i0])
    return i0, np.clip(f, 0.0, 1.0), valid


def locate_on_axes(axes, q: np.ndarray, *, origin=None, spacing=None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Locate query points in a rectilinear grid: the cell each lies in and its trilinear fractions
    (the array-level half of probing ImageData and RectilinearGrid sources).

    Parameters
    ----------
    axes : three 1-D arrays
        Increasing coordinates along x, y, z (lengths nx, ny, nz).
    q : (n, 3) array
        Query points.
    origin, spacing : (3,) arrays, optional
        For a uniform grid: located arithmetically instead of by search (same result).

    Returns
    -------
    i0 : (n, 3) int64
        Lower point index of the containing cell per axis (0 on axes of one point).
    frac : (n, 3) float64
        Fraction in [0, 1] along each axis from ``i0`` to ``i0 + 1``.
    valid : (n,) bool
        Inside the grid (within a relative tolerance of 1e-6 of its extent).
    """
    q = np.asarray(q, np.float64)
    locs = []
    for a in range(3):
        uni = None if origin is None else (float(origin[a]), float(spacing[a]))
        locs.append(_axis_locate(np.asarray(axes[a], np.float64), q[:, a], uni))
    return (np.stack([lc[0] for lc in locs], axis=1), np.stack([lc[1] for lc in locs], axis=1),
            locs[0][2] & locs[1][2] & locs[2][2])


def _probe_rect(src, q: np.ndarray, time_index):
    uniform = isinstance(src, ImageData)
    i0s, fracs, valid = locate_on_axes([src.axis_coords(a) for a in range(3)], q,
                                       origin=src.origin if uniform else None,
                                       spacing=src.spacing if uniform else None)
    locs = [(i0s[:, a], fracs[:, a]) for a in range(3)]
    dims = src.dims
    out = {}
    for nm, arr in src.point_data.items():
        a = time_step(src, arr, time_index)
        acc = None
        for c in range(8):
            idx, w = [], np.ones(len(q))
            for ax in range(3):
                i0, f = locs[ax]
                hi = (c >> ax) & 1
                if dims[ax] == 1:
                    if hi:
                        w = w * 0.0
                    idx.append(i0)
                else:
                    idx.append(i0 + hi)
                    w = w * (f if hi else 1.0 - f)
            v = a[idx[0], idx[1], idx[2]].astype(np.float64)
            term = v * w.reshape((-1,) + (1,) * (v.ndim - 1))
            acc = term if acc is None else acc + term
        out[nm] = _nan_fill(acc.astype(np.float32) if arr.dtype != np.float64 else acc, valid)
    cd = src.cell_dims
    for nm, arr in src.cell_data.items():
        a = time_step(src, arr, time_index)
        idx = []
        for ax in range(3):
            i0, f = locs[ax]
            ci = np.where(f >= 1.0, i0 + 1, i0) if dims[ax] > 1 else i0
            idx.append(np.clip(ci, 0, cd[ax] - 1))
        out.setdefault(nm, _nan_fill(a[idx[0], idx[1], idx[2]], valid))
    return out, valid


# ----------------------------------------------------------------------------- tetrahedral sources

if njit is not None:

    @njit(cache=True, nogil=True)
    def _bin_tets(bmin, bmax, lo, inv, nb):
        T = bmin.shape[0]
        counts = np.zeros(nb[0] * nb[1] * nb[2] + 1, np.int64)
        rng = np.empty((T, 6), np.int64)
        for t in range(T):
            for a in range(3):
                i0 = int(np.floor((bmin[t, a] - lo[a]) * inv[a]))
                i1 = int(np.floor((bmax[t, a] - lo[a]) * inv[a]))
                rng[t, a] = min(max(i0, 0), nb[a] - 1)
                rng[t, 3 + a] = min(max(i1, 0), nb[a] - 1)
            for k in range(rng[t, 2], rng[t, 5] + 1):
                for j in range(rng[t, 1], rng[t, 4] + 1):
                    for i in range(rng[t, 0], rng[t, 3] + 1):
                        counts[1 + i + nb[0] * (j + nb[1] * k)] += 1
        for b in range(1, len(counts)):
            counts[b] += counts[b - 1]
        fill = counts[:-1].copy()
        items = np.empty(counts[-1], np.int64)
        for t in range(T):
            for k in range(rng[t, 2], rng[t, 5] + 1):
                for j in range(rng[t, 1], rng[t, 4] + 1):
                    for i in range(rng[t, 0], rng[t, 3] + 1):
                        b = i + nb[0] * (j + nb[1] * k)
                        items[fill[b]] = t
                        fill[b] += 1
        return counts, items

    @njit(cache=True, nogil=True)
    def _query_tets(q, v0, minv, cmap, counts, items, lo, inv, nb, eps, tet_out, w_out):
        bi = np.empty(3, np.int64)
        for p in range(q.shape[0]):
            tet_out[p] = -1
            ok = True
            for a in range(3):
                c = int(np.floor((q[p, a] - lo[a]) * inv[a]))
                if c < 0 or c >= nb[a]:
                    # allow points on the far boundary
                    if c == nb[a] and (q[p, a] - lo[a]) * inv[a] <= nb[a] + 1e-9:
                        c = nb[a] - 1
                    elif c == -1 and (q[p, a] - lo[a]) * inv[a] >= -1e-9:
                        c = 0
                    else:
                        ok = False
                bi[a] = c
            if not ok:
                continue
            b = bi[0] + nb[0] * (bi[1] + nb[1] * bi[2])
            best = -1.0e300
            for s in range(counts[b], counts[b + 1]):
                t = items[s]
                c = cmap[t]                # compact index: inverses exist only for candidate tets
                dx = q[p, 0] - v0[c, 0]
                dy = q[p, 1] - v0[c, 1]
                dz = q[p, 2] - v0[c, 2]
                l1 = minv[c, 0, 0] * dx + minv[c, 0, 1] * dy + minv[c, 0, 2] * dz
                l2 = minv[c, 1, 0] * dx + minv[c, 1, 1] * dy + minv[c, 1, 2] * dz
                l3 = minv[c, 2, 0] * dx + minv[c, 2, 1] * dy + minv[c, 2, 2] * dz
                l0 = 1.0 - l1 - l2 - l3
                m = min(min(l0, l1), min(l2, l3))
                if m > best:  # keep the tet the point is "most inside"
                    best = m
                    tet_out[p] = t
                    w_out[p, 0] = l0
                    w_out[p, 1] = l1
                    w_out[p, 2] = l2
                    w_out[p, 3] = l3
                    if m >= 0.0:
                        break
            if best < -eps:
                tet_out[p] = -1


def locate_in_tets(points: np.ndarray, tets: np.ndarray, q: np.ndarray, eps: float = 1e-7
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Locate query points in tetrahedra (the array-level half of probing StructuredGrid and
    UnstructuredGrid sources), with a uniform bin grid over the tets' bounding boxes.

    Parameters
    ----------
    points : (N, 3) array
        Tet corner positions.
    tets : (T, 4) int array
        Tetrahedra.
    q : (n, 3) array
        Query points.
    eps : float
        Barycentric tolerance: a point at most ``eps`` outside its nearest tet still counts as inside.

    Returns
    -------
    tet : (n,) int64
        The containing tet per query point, -1 outside every tet.
    weights : (n, 4) float64
        Its barycentric weights (interpolate a point array ``a`` as ``(a[tets[tet]] * weights).sum(1)``).
    """
    pts = np.asarray(points, np.float64)
    tets = np.asarray(tets, np.int64)
    q = np.ascontiguousarray(q, np.float64)
    tet_out = np.full(len(q), -1, np.int64)
    w_out = np.zeros((len(q), 4))
    if len(tets) == 0 or len(q) == 0:
        return tet_out, w_out
    T = len(tets)
    bmin = np.empty((T, 3))
    bmax = np.empty((T, 3))
    for s in range(0, T, 1 << 20):                 # boxes in chunks: no (T, 4, 3) array of corners
        tv = pts[tets[s:s + (1 << 20)]]
        bmin[s:s + len(tv)] = tv.min(axis=1)
        bmax[s:s + len(tv)] = tv.max(axis=1)
    lo = bmin.min(axis=0)
    hi = bmax.max(axis=0)
    ext = np.maximum(hi - lo, 1e-12)
    nper = max(1, int(round(len(tets) ** (1 / 3) / 1.5)))
    nb = np.maximum(1, np.minimum(256, np.round(nper * ext / ext.max()))).astype(np.int64)
    # bin entries = sum over tets of the bins their boxes touch; long slivers can touch thousands, so
    # coarsen the bin grid until the index stays within a memory budget (int64 entries)
    budget = 16 * len(tets) + 4_000_000
    while True:
        inv = nb / ext
        i0 = np.clip(np.floor((bmin - lo) * inv), 0, nb - 1)
        i1 = np.clip(np.floor((bmax - lo) * inv), 0, nb - 1)
        entries = float(np.prod(i1 - i0 + 1, axis=1).sum())
        if entries <= budget or nb.max() == 1:
            break
        nb = np.maximum(1, nb // 2)
    counts, items = _bin_tets(bmin, bmax, lo, inv, nb)
    del bmin, bmax
    # candidate tets: those listed in the bins the queries fall in (all of them when the queries cover
    # the source); barycentric inverses only for these
    qb = np.clip(np.floor((q - lo) * inv), 0, nb - 1).astype(np.int64)
    bins = np.unique(qb[:, 0] + nb[0] * (qb[:, 1] + nb[1] * qb[:, 2]))
    starts, ends = counts[bins], counts[bins + 1]
    lens = ends - starts
    gather = np.repeat(starts - np.concatenate([[0], np.cumsum(lens)[:-1]]), lens) + np.arange(int(lens.sum()))
    cand = np.unique(items[gather])
    cmap = np.full(T, -1, np.int64)
    cmap[cand] = np.arange(len(cand))
    tv = pts[tets[cand]]
    v0 = np.ascontiguousarray(tv[:, 0])
    M = np.stack([tv[:, 1] - v0, tv[:, 2] - v0, tv[:, 3] - v0], axis=2)  # columns
    del tv
    det = np.linalg.det(M)
    # degenerate (flat) tets, relative to the tet's own size: an absolute threshold would drop every tet
    # of a grid in nanometre units
    edge = np.abs(M).max(axis=(1, 2))
    good = (np.abs(det) > 1e-12 * edge ** 3) & (edge > 0)
    minv = np.full_like(M, np.nan)
    minv[good] = np.linalg.inv(M[good])
    minv = np.ascontiguousarray(minv)
    _query_tets(q, v0, minv, cmap, counts, items, lo, inv, nb, eps, tet_out, w_out)
    return tet_out, w_out


def _source_tets(src):
    """(points, tets, parent cell) of a StructuredGrid or UnstructuredGrid source."""
    if isinstance(src, StructuredGrid):
        if min(src.dims) < 2:
            raise DatasetError(f"probe: a StructuredGrid source needs every dim ≥ 2, got {src.dims}")
        _, hexes = grid_cells(src.dims)
        tets, parent = hex_tets(hexes)
        return src.points, tets, parent
    tets, parent, ext = volume_tets(src)   # conforming: the interpolant stays continuous across faces
    if len(tets) == 0:
        raise DatasetError("probe: the UnstructuredGrid source has no tetra or hexahedron cells")
    if ext is not None:
        return extend_to_centres(src.points, *ext), tets, parent, ext
    return src.points, tets, parent


def _probe_tets(src, q, time_index):
    pts, tets, parent, *ext = _source_tets(src)
    tet, w = locate_in_tets(pts, tets, q)
    valid = tet >= 0
    tt = np.where(valid, tet, 0)
    corners = tets[tt]  # (n, 4)
    out = {}
    for nm, arr in src.point_data.items():
        a = time_step(src, arr, time_index)
        a = src.flat(a) if isinstance(src, Grid) else a
        if ext:
            a = extend_to_centres(a, *ext[0])
        v = a[corners].astype(np.float64)  # (n, 4[, C])
        r = (v * w.reshape(w.shape + (1,) * (v.ndim - 2))).sum(axis=1)
        out[nm] = _nan_fill(r.astype(np.float32) if arr.dtype != np.float64 else r, valid)
    cell = parent[tt]
    for nm, arr in src.cell_data.items():
        a = time_step(src, arr, time_index)
        a = src.flat(a) if isinstance(src, Grid) else a
        out.setdefault(nm, _nan_fill(a[cell], valid))
    return out, valid


# ----------------------------------------------------------------------------- entry point


def probe(source: Dataset, target: Dataset, *, at: str = "points", time_index: int | None = None, progress=None,
          cancel=None, valid_name: str = "valid") -> Dataset:
    """Resample every attribute of ``source`` at the points (``at='points'``: linear interpolation)
    or the cell centers (``at='cells'``: the interpolated value at the center, constant over the
    cell) of ``target``. Returns ``target`` with the new attributes (a source attribute replaces a
    target attribute of the same name) and ``valid`` (uint8 0/1); outside locations get NaN.

    Sources: ImageData, RectilinearGrid (trilinear); StructuredGrid, UnstructuredGrid with tetra /
    hexahedron cells (barycentric in tets). Targets: any dataset (``at='cells'`` needs cells).
    Time-dependent sources are sampled at ``time_index`` (default 0); a time-dependent grid target
    gets the sampled values repeated over its time steps.

    Parameters
    ----------
    source : ImageData, RectilinearGrid, StructuredGrid or UnstructuredGrid
    target : Dataset
    at : {'points', 'cells'}
        Sample at the target's points or at its cell centres.
    time_index : int, optional
        Time step of a time-dependent source (default 0).
    progress, cancel
        Progress callback and cancel token.
    valid_name : str
        Name of the inside/outside attribute.

    Returns
    -------
    Dataset
        ``target`` (same type and geometry) with every source attribute (float, NaN outside) and
        ``valid_name`` (uint8, 1 inside) as point (``at='points'``) or cell attributes.
    """
    if at not in ("points", "cells"):
        raise DatasetError(f"probe: at must be 'points' or 'cells', got {at!r}")
    for role, ds in (("source", source), ("target", target)):
        if not isinstance(ds, Dataset):
            raise DatasetError(f"probe: the {role} must be a dataset, got {type(ds).__name__}")
    time_index = check_time_index(source, time_index, "probe")
    if not isinstance(valid_name, str) or not valid_name:
        raise DatasetError(f"probe: valid_name must be a non-empty string, got {valid_name!r}")
    if valid_name in source.point_data or valid_name in source.cell_data:
        raise DatasetError(f"probe: the source already has an attribute {valid_name!r}; pass another valid_name")
    report(progress, cancel, 0.0, "locating target points")
    if at == "points":
        q = np.asarray(target.points, np.float64)
    else:
        if isinstance(target, PointCloud):
            raise DatasetError("probe: a PointCloud target has no cells; use at='points'")
        q = cell_centers(target)
    if isinstance(source, (ImageData, RectilinearGrid)):
        vals, valid = _probe_rect(source, q, time_index)
    elif isinstance(source, (StructuredGrid, UnstructuredGrid)):
        vals, valid = _probe_tets(source, q, time_index)
    else:
        raise DatasetError(f"probe: cannot interpolate from a {type(source).__name__} source "
                           "(use ImageData, RectilinearGrid, StructuredGrid or an UnstructuredGrid with volume cells)")
    report(progress, cancel, 0.9, "attaching attributes")
    vals[valid_name] = valid.astype(np.uint8)
    if isinstance(target, Grid):
        shape = target.dims if at == "points" else target.cell_dims
        new = {}
        for nm, v in vals.items():
            g = v.reshape(tuple(shape) + v.shape[1:], order="F")
            if target.times is not None:
                g = np.repeat(np.expand_dims(g, 3), target.n_times, axis=3)
            new[nm] = g
        vals = new
    if at == "points":
        out = with_attributes(target, point_data={**target.point_data, **vals})
    else:
        out = with_attributes(target, cell_data={**target.cell_data, **vals})
    report(progress, cancel, 1.0, "probe done")
    return out


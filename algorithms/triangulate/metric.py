"""Diagrams of sites under other distances, on a raster: Euclidean, Manhattan (L1), additively weighted
(d = |x - s| - w: hyperbolic boundaries, Johnson–Mehl-like) and multiplicatively weighted
(d = |x - s| / w, w > 0: circular boundaries, Apollonius circles).

Grid point (i, j) lies at (x0 + i (x1 - x0) / (nx - 1), y0 + j (y1 - y0) / (ny - 1)); its label is the
index of the site at the smallest distance, ties to the lower index. Distances are evaluated in float64
exactly as written above (Euclidean as sqrt(dx^2 + dy^2), Manhattan as |dx| + |dy|). Euclidean and
Manhattan labels come from a KD-tree (candidates re-ranked with these formulas); the weighted metrics
compare every site, in a compiled loop or in vectorized chunks whose (points x sites) distance block stays
under ~64 MB.
"""
from __future__ import annotations

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from splatview.algorithms.core.datasets import Dataset, DatasetError, ImageData, UnstructuredGrid
from splatview.algorithms.core.progress import report
from splatview.algorithms.triangulate.sites import prepare_sites
from splatview.algorithms.triangulate.voronoi import default_bounds

__all__ = ["METRICS", "metric_labels", "metric_diagram", "label_boundaries", "grid_points"]

METRICS = ("euclidean", "manhattan", "additive", "multiplicative")
_BLOCK_BYTES = 64 * 2**20
_MAX_PIXELS = 2**28


def _check(sites, bounds, dims, metric, weights, who):
    s, _ = prepare_sites(sites, dims=2, name=f"{who}: sites")
    if len(s) == 0:
        raise DatasetError(f"{who}: needs at least 1 site, got 0")
    if metric not in METRICS:
        raise DatasetError(f"{who}: metric must be one of {', '.join(METRICS)}, got {metric!r}")
    try:
        b = np.asarray(bounds, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise DatasetError(f"{who}: bounds must be four numbers x0, y0, x1, y1, got {bounds!r}") from None
    if b.shape != (4,) or not np.isfinite(b).all() or not (b[0] < b[2] and b[1] < b[3]):
        raise DatasetError(f"{who}: bounds must be four finite numbers x0 < x1, y0 < y1, got {bounds!r}")
    try:
        d = np.asarray(dims).reshape(-1)
        ok = d.shape == (2,) and d.dtype.kind in "iu" or (d.shape == (2,) and np.all(d == np.round(d)))
    except (TypeError, ValueError):
        ok = False
    if not ok or not (d >= 2).all():
        raise DatasetError(f"{who}: dims must be two integers nx, ny >= 2, got {dims!r}")
    nx, ny = int(d[0]), int(d[1])
    if nx * ny > _MAX_PIXELS:
        raise DatasetError(f"{who}: dims {nx} x {ny} exceed {_MAX_PIXELS} grid points")
    w = None
    if metric in ("additive", "multiplicative"):
        if weights is None:
            raise DatasetError(f"{who}: the {metric} metric needs weights (one per site)")
        w = np.asarray(weights, dtype=np.float64).reshape(-1)
        if w.shape != (len(s),):
            raise DatasetError(f"{who}: expected {len(s)} weights, got shape {np.shape(weights)}")
        if not np.isfinite(w).all():
            raise DatasetError(f"{who}: weights must be finite (weight {int(np.flatnonzero(~np.isfinite(w))[0])})")
        if metric == "multiplicative" and (w <= 0).any():
            bad = int(np.flatnonzero(w <= 0)[0])
            raise DatasetError(f"{who}: multiplicative weights must be > 0, got {w[bad]:g} at site {bad}")
    return s, b, (nx, ny), w


def grid_points(bounds, dims) -> tuple[np.ndarray, np.ndarray]:
    """The axis coordinates of the raster.

    Parameters
    ----------
    bounds : sequence of 4 float
        (x0, y0, x1, y1).
    dims : sequence of 2 int
        (nx, ny), each >= 2.

    Returns
    -------
    xs : ndarray, shape (nx,) float64
        x0 + i (x1 - x0) / (nx - 1).
    ys : ndarray, shape (ny,) float64
        y0 + j (y1 - y0) / (ny - 1).
    """
    x0, y0, x1, y1 = (float(v) for v in bounds)
    nx, ny = int(dims[0]), int(dims[1])
    return x0 + np.arange(nx) * ((x1 - x0) / (nx - 1)), y0 + np.arange(ny) * ((y1 - y0) / (ny - 1))


def _distance(dx, dy, metric, w):
    if metric == "manhattan":
        return np.abs(dx) + np.abs(dy)
    d = np.sqrt(dx * dx + dy * dy)
    if metric == "additive":
        return d - w
    if metric == "multiplicative":
        return d / w
    return d


def _brute(s, xs, ys, metric, w, progress, cancel):
    nx, ny = len(xs), len(ys)
    out = np.empty((nx, ny), np.int32)
    rows = max(1, _BLOCK_BYTES // (8 * 3 * ny * len(s)))        # three (rows, ny, N) float64 temporaries
    sx, sy = s[:, 0], s[:, 1]
    for i0 in range(0, nx, rows):
        report(progress, cancel, i0 / nx, "metric labels")
        xb = xs[i0:i0 + rows]
        if rows * ny * len(s) * 24 > _BLOCK_BYTES and ny > 1:
            for i in range(len(xb)):                            # one row is still too big: chunk the columns
                cols = max(1, _BLOCK_BYTES // (24 * len(s)))
                for j0 in range(0, ny, cols):
                    yb = ys[j0:j0 + cols]
                    d = _distance(xb[i] - sx[None, :], yb[:, None] - sy[None, :], metric, w)
                    out[i0 + i, j0:j0 + cols] = np.argmin(d, axis=1)
            continue
        dx = xb[:, None, None] - sx[None, None, :]
        dy = ys[None, :, None] - sy[None, None, :]
        out[i0:i0 + len(xb)] = np.argmin(_distance(dx, dy, metric, w), axis=2)
    return out


@njit(cache=True)
def _loop_rows(xs, ys, sx, sy, w, code, out, i0, i1):
    """Labels of grid rows i0..i1 by a loop over every site (strict <: the first minimum), distances as in
    _distance (code 0..3 in METRICS order)."""
    for i in range(i0, i1):
        for j in range(len(ys)):
            best = np.inf
            lab = 0
            for k in range(len(sx)):
                dx = xs[i] - sx[k]
                dy = ys[j] - sy[k]
                if code == 1:
                    d = abs(dx) + abs(dy)
                else:
                    d = np.sqrt(dx * dx + dy * dy)
                    if code == 2:
                        d = d - w[k]
                    elif code == 3:
                        d = d / w[k]
                if d < best:
                    best = d
                    lab = k
            out[i, j] = lab


def _loop(s, xs, ys, metric, w, progress, cancel):
    out = np.empty((len(xs), len(ys)), np.int32)
    wk = np.zeros(len(s)) if w is None else np.ascontiguousarray(w, np.float64)
    rows = max(1, 2**24 // max(1, len(ys) * len(s)))
    sx, sy = np.ascontiguousarray(s[:, 0]), np.ascontiguousarray(s[:, 1])
    for i0 in range(0, len(xs), rows):
        report(progress, cancel, i0 / len(xs), "metric labels")
        _loop_rows(xs, ys, sx, sy, wk, METRICS.index(metric), out, i0, min(len(xs), i0 + rows))
    return out


def _tree(s, xs, ys, metric, progress, cancel):
    p = 1.0 if metric == "manhattan" else 2.0
    tree = cKDTree(s)
    n = len(s)
    k = min(8, n)
    nx, ny = len(xs), len(ys)
    out = np.empty((nx, ny), np.int32)
    rows = max(1, 2**20 // ny)
    for i0 in range(0, nx, rows):
        report(progress, cancel, i0 / nx, "metric labels")
        xb = xs[i0:i0 + rows]
        q = np.column_stack([np.repeat(xb, ny), np.tile(ys, len(xb))])
        _, idx = tree.query(q, k=k, p=p)
        idx = idx.reshape(len(q), k).astype(np.int64)
        d = _distance(q[:, 0, None] - s[idx, 0], q[:, 1, None] - s[idx, 1], metric, None)
        dmin = d.min(axis=1)
        best = np.where(d == dmin[:, None], idx, np.iinfo(np.int64).max).min(axis=1)
        if k < n:       # all k candidates (nearly) tied: a tied site may be beyond them, rank every site
            unsure = np.flatnonzero(d.max(axis=1) <= dmin * (1 + 1e-12) + 1e-300)
            if len(unsure):
                dd = _distance(q[unsure, 0, None] - s[None, :, 0], q[unsure, 1, None] - s[None, :, 1], metric, None)
                best[unsure] = np.argmin(dd, axis=1)
        out[i0:i0 + len(xb)] = best.reshape(len(xb), ny)
    return out


def metric_labels(sites, bounds, dims, metric: str = "euclidean", weights=None, *, method: str = "auto",
                  progress=None, cancel=None) -> np.ndarray:
    """The index of the nearest site at every grid point under a metric.

    Parameters
    ----------
    sites : array_like, shape (N, 2)
        N >= 1 finite sites ((N, 3) input: z is dropped).
    bounds : sequence of 4 float
        (x0, y0, x1, y1), x0 < x1, y0 < y1.
    dims : sequence of 2 int
        (nx, ny), each >= 2; grid point (i, j) lies at (x0 + i (x1 - x0) / (nx - 1), y0 + j (y1 - y0) / (ny - 1)).
    metric : {"euclidean", "manhattan", "additive", "multiplicative"}
        Additive d = |x - s| - w, multiplicative d = |x - s| / w (w > 0).
    weights : array_like, shape (N,), optional
        Site weights (the weighted metrics need them; the others ignore them).
    method : {"auto", "brute", "loop", "tree"}
        "tree" (Euclidean and Manhattan only) ranks KD-tree candidates, "brute" compares every site in
        vectorized chunks, "loop" compares every site in a compiled loop (no temporaries); "auto" takes the
        tree for those two metrics when N > 32, else the loop.
    progress, cancel : optional
        Progress callback and cancel token (see ``splatview.algorithms.core.progress``).

    Returns
    -------
    ndarray, shape (nx, ny) int32
        ``labels[i, j]``: the winning site of grid point (i, j), ties to the lower index.

    Raises
    ------
    DatasetError
        No sites, NaN/inf, an unknown metric, missing or non-finite weights, a weight <= 0 for the
        multiplicative metric, bad bounds or dims.
    """
    s, b, (nx, ny), w = _check(sites, bounds, dims, metric, weights, "metric_labels")
    if method not in ("auto", "brute", "loop", "tree"):
        raise DatasetError(f"metric_labels: method must be auto, brute, loop or tree, got {method!r}")
    xs, ys = grid_points(b, (nx, ny))
    unweighted = metric in ("euclidean", "manhattan")
    if method == "tree" and not unweighted:
        raise DatasetError(f"metric_labels: method 'tree' serves the euclidean and manhattan metrics, not {metric}")
    if method == "tree" or (method == "auto" and unweighted and len(s) > 32):
        out = _tree(s, xs, ys, metric, progress, cancel)
    elif method == "brute":
        out = _brute(s, xs, ys, metric, w, progress, cancel)
    else:
        out = _loop(s, xs, ys, metric, w, progress, cancel)
    report(progress, cancel, 1.0, "metric labels")
    return out


def _runs(mask: np.ndarray, key: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Maximal runs along axis 1 of True entries of ``mask`` with a constant ``key``: (row, first, last)."""
    prev_same = np.zeros_like(mask)
    prev_same[:, 1:] = mask[:, :-1] & (key[:, 1:] == key[:, :-1])
    next_same = np.zeros_like(mask)
    next_same[:, :-1] = prev_same[:, 1:]
    r0, c0 = np.nonzero(mask & ~prev_same)
    _, c1 = np.nonzero(mask & ~next_same)
    return r0, c0, c1


def label_boundaries(labels, bounds) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The boundaries between differently labelled pixels as straight segments: the dual edges between
    neighbouring grid points of different labels (each pixel is the square of half a step around its grid
    point, clipped to the bounds), merged along each straight run with the same pair of labels.

    Parameters
    ----------
    labels : array_like, shape (nx, ny) int
        ``labels[i, j]`` of grid point (i, j).
    bounds : sequence of 4 float
        (x0, y0, x1, y1) of the grid.

    Returns
    -------
    points : ndarray, shape (P, 2) float64
        Segment end points (pixel corners), each once.
    segments : ndarray, shape (S, 2) int64
        End point indices of each segment.
    sites : ndarray, shape (S, 2) int32
        The labels on the two sides (lower i or j first).
    """
    lab = np.asarray(labels)
    nx, ny = lab.shape
    x0, y0, x1, y1 = (float(v) for v in bounds)
    key_base = np.int64(int(lab.max()) + 1 if lab.size else 1)
    ends, pairs = [], []
    # vertical segments between (i, j) and (i + 1, j): at corner column i + 1, from corner row j to j + 1
    m = lab[1:, :] != lab[:-1, :]
    key = lab[:-1, :].astype(np.int64) * key_base + lab[1:, :]
    r, a, b = _runs(m, key)
    ends.append(np.column_stack([r + 1, a, r + 1, b + 1]))
    pairs.append(np.column_stack([lab[r, a], lab[r + 1, a]]))
    # horizontal segments between (i, j) and (i, j + 1): at corner row j + 1, from corner column i to i + 1
    m = (lab[:, 1:] != lab[:, :-1]).T
    key = (lab[:, :-1].astype(np.int64) * key_base + lab[:, 1:]).T
    r, a, b = _runs(m, key)
    ends.append(np.column_stack([a, r + 1, b + 1, r + 1]))
    pairs.append(np.column_stack([lab[a, r], lab[a, r + 1]]))
    e = np.concatenate(ends).astype(np.int64)
    corner = np.concatenate([e[:, 0] * (ny + 1) + e[:, 1], e[:, 2] * (ny + 1) + e[:, 3]])
    uniq, inv = np.unique(corner, return_inverse=True)
    ci, cj = uniq // (ny + 1), uniq % (ny + 1)
    hx, hy = (x1 - x0) / (nx - 1), (y1 - y0) / (ny - 1)
    pts = np.column_stack([np.clip(x0 + (ci - 0.5) * hx, x0, x1), np.clip(y0 + (cj - 0.5) * hy, y0, y1)])
    return pts, inv.reshape(2, -1).T.astype(np.int64), np.concatenate(pairs).astype(np.int32)


def metric_diagram(ds, *, metric: str = "euclidean", weight: str | None = None, bounds=None, dims=(256, 256),
                   progress=None, cancel=None) -> tuple[ImageData, UnstructuredGrid]:
    """The diagram of a dataset's points under a metric, on a raster, with its cell boundaries.

    Parameters
    ----------
    ds : Dataset
        The sites (z is dropped; the outputs sit at the sites' z when it is constant, else at 0).
    metric : {"euclidean", "manhattan", "additive", "multiplicative"}
    weight : str, optional
        The point attribute holding the weights (needed by the weighted metrics).
    bounds : sequence of 4 float, optional
        (x0, y0, x1, y1); default the sites' box padded by 10%.
    dims : sequence of 2 int
        Grid points (nx, ny), each >= 2.
    progress, cancel : optional
        Progress callback and cancel token.

    Returns
    -------
    labels : ImageData
        dims (nx, ny, 1), point data ``site`` (int32): the winning site's input index at grid point (i, j),
        ties to the lower index.
    boundaries : UnstructuredGrid
        Line cells along the boundaries between different labels (straight runs merged), cell data
        ``sites`` (S, 2) int32: the labels on the two sides.

    Raises
    ------
    DatasetError
        As :func:`metric_labels`; a missing or non-scalar weight attribute.
    """
    if not isinstance(ds, Dataset):
        raise DatasetError(f"metric_diagram: expected a dataset, got {type(ds).__name__}")
    pts = np.asarray(ds.points, np.float64)
    z = float(pts[0, 2]) if len(pts) and pts.ndim == 2 and pts.shape[1] == 3 and np.ptp(pts[:, 2]) == 0 else 0.0
    w = None
    if weight is not None:
        if weight not in ds.point_data:
            have = ", ".join(ds.point_data) or "none"
            raise DatasetError(f"metric_diagram: no point attribute {weight!r} (has {have})")
        w = np.asarray(ds.point_data[weight])
        if w.ndim != 1:
            raise DatasetError(f"metric_diagram: weight {weight!r} must be a scalar attribute, got shape {w.shape}")
    elif metric in ("additive", "multiplicative"):
        raise DatasetError(f"metric_diagram: the {metric} metric needs a weight attribute")
    if bounds is None and len(pts) and np.isfinite(pts).all():
        bounds = default_bounds(pts)
    labels = metric_labels(pts, bounds, dims, metric, w, progress=progress, cancel=cancel)
    b = np.asarray(bounds, np.float64).reshape(-1)
    nx, ny = labels.shape
    spacing = ((b[2] - b[0]) / (nx - 1), (b[3] - b[1]) / (ny - 1), 1.0)
    image = ImageData((nx, ny, 1), origin=(b[0], b[1], z), spacing=spacing, point_data={"site": labels[:, :, None]})
    bp, seg, sides = label_boundaries(labels, b)
    lines = UnstructuredGrid.from_cells(np.column_stack([bp, np.full(len(bp), z)]), {"line": seg},
                                        cell_data={"sites": sides})
    return image, lines

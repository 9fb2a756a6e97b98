"""Benchmark section of ``bench/triangulate.py``: scattered-data interpolation, ours next to
``scipy.interpolate.griddata`` (linear, nearest, cubic) and ``scipy.interpolate.RBFInterpolator`` on the same
sites, values and queries: time and RMS error against Franke's function.

    .venv/bin/python bench/_interpolate.py [--quick]

Sites are uniform in the unit square; queries a regular grid over [0.05, 0.95]² (inside the hull, so every
method answers everywhere). Sizes: linear / nearest / natural 10^5 sites and 10^6 queries, Wendland 2·10^4
sites, the dense RBFs 2,000 sites, both with 250,000 queries (``--quick``: 5,000 / 5,000 / 1,000 sites,
40,000 queries). Times are the best of a few runs after a warm-up run (numba compilation and
cache loading excluded) and include building the triangulation / solving the RBF system.
"""
from __future__ import annotations

import sys
import time

import numpy as np
from scipy.interpolate import RBFInterpolator, griddata
from scipy.spatial import cKDTree

from splatview.algorithms.triangulate.interpolate import interpolate
from splatview.assets.sites import franke, uniform_sites


def _best(fn, repeat: int) -> tuple[float, np.ndarray]:
    t = time.perf_counter()
    out = fn()                              # warm-up (compilation, caches)
    first = time.perf_counter() - t
    best = np.inf
    for _ in range(1 if first > 5 else repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def _rms(got, truth) -> float:
    ok = np.isfinite(got)
    return float(np.sqrt(np.mean((got[ok] - truth[ok]) ** 2))) if ok.any() else float("nan")


def _quality(got, truth) -> str:
    return f"RMS {_rms(got, truth):.2e}"


def rows(quick: bool = False) -> list[dict]:
    """Benchmark rows.

    Parameters
    ----------
    quick : bool
        Small sizes only.

    Returns
    -------
    list of dict
        Keys ``case``, ``ours_s``, ``scipy_s``, ``triangle_s`` (None), ``ours_quality``, ``anchor_quality``,
        ``note``.
    """
    n_big, n_wend, n_rbf = (5_000, 5_000, 1_000) if quick else (100_000, 20_000, 2_000)
    side_big, side_rbf = (200, 200) if quick else (1000, 500)
    repeat = 2 if quick else 3
    out = []

    def grid(side):
        g = np.linspace(0.05, 0.95, side)
        gx, gy = np.meshgrid(g, g, indexing="ij")
        return np.column_stack([gx.ravel(), gy.ravel()])

    def row(case, q, ours, anchor, note):
        truth = franke(q)
        t_o, v_o = _best(ours, repeat)
        t_a, v_a = _best(anchor, repeat)
        out.append(dict(case=case, ours_s=t_o, scipy_s=t_a, triangle_s=None, ours_quality=_quality(v_o, truth),
                        anchor_quality=_quality(v_a, truth), note=note))
        print(f"  {case}: ours {t_o:.3f} s, scipy {t_a:.3f} s", file=sys.stderr, flush=True)

    q = grid(side_big)
    s = uniform_sites(n_big, seed=1)
    v = franke(s)
    nq = f"{len(q):,} queries"
    row(f"linear, {n_big:,} sites, {nq}", q, lambda: interpolate(s, v, q, method="linear"),
        lambda: griddata(s, v, q, method="linear"), "scipy: griddata linear (Qhull + find_simplex)")
    row(f"nearest, {n_big:,} sites, {nq}", q, lambda: interpolate(s, v, q, method="nearest"),
        lambda: griddata(s, v, q, method="nearest"), "scipy: griddata nearest (cKDTree)")
    row(f"natural (Sibson), {n_big:,} sites, {nq}", q, lambda: interpolate(s, v, q, method="natural"),
        lambda: griddata(s, v, q, method="cubic"), "scipy has no natural neighbours: griddata cubic (Clough-Tocher)")
    q = grid(side_rbf)
    nq = f"{len(q):,} queries"
    sw = uniform_sites(n_wend, seed=3)
    vw = franke(sw)
    row(f"rbf Wendland, {n_wend:,} sites, {nq}", q, lambda: interpolate(sw, vw, q, method="rbf", kernel="wendland"),
        lambda: RBFInterpolator(sw, vw, kernel="thin_plate_spline", neighbors=30)(q),
        "ours: multilevel sparse LU (default support); scipy: local thin-plate, 30 neighbours")
    sr = uniform_sites(n_rbf, seed=2)
    vr = franke(sr)
    row(f"rbf thin-plate, {n_rbf:,} sites, {nq}", q,
        lambda: interpolate(sr, vr, q, method="rbf", kernel="thin_plate"),
        lambda: RBFInterpolator(sr, vr, kernel="thin_plate_spline")(q), "both: dense solve, linear term")
    eps = 0.25 / float(cKDTree(sr).query(sr, k=2)[0][:, 1].mean())
    row(f"rbf Gaussian, {n_rbf:,} sites, {nq}", q, lambda: interpolate(sr, vr, q, method="rbf", kernel="gaussian"),
        lambda: RBFInterpolator(sr, vr, kernel="gaussian", epsilon=eps)(q),
        f"both: dense solve, linear term, epsilon {eps:.3g} (ours' default)")
    return out


if __name__ == "__main__":
    sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
    from triangulate import table

    print(table(rows(quick="--quick" in sys.argv)))

"""Benchmark section: 3-D Delaunay of 10^5 and 10^6 uniform points in the unit cube — ours (the numba
engine of ``delaunay_3d_arrays``) next to scipy (``scipy.spatial.Delaunay``, Qhull), same points, same run.
Triangle is 2-D only (n/a).

Ours: a warm-up call on 1,000 points (numba compilation and cache loading excluded), then the best of
3 runs (10^5) or 2 runs (10^6). scipy: best of 2 runs at 10^5, one run at 10^6 (about 40 s).
Quality columns: the tetrahedron count (the Delaunay tetrahedralization of points in general position is
unique, so the counts must be equal) and whether the tetrahedra's volumes add up to the hull's.

    .venv/bin/python bench/_triangulate_3d.py [--quick]
"""
from __future__ import annotations

import sys
import time

import numpy as np

from splatview.algorithms.triangulate.delaunay3d import delaunay_3d_arrays


def _best(fn, repeat: int) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _volume(p: np.ndarray, s: np.ndarray) -> float:
    a, b, c, d = (p[s[:, j]] for j in range(4))
    return float(np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a).sum() / 6.0)


def rows(quick: bool = False) -> list[dict]:
    """Rows of the 3-D Delaunay section.

    Parameters
    ----------
    quick : bool
        Only 10^5 points.

    Returns
    -------
    list of dict
        Keys ``case``, ``ours_s``, ``scipy_s``, ``triangle_s``, ``ours_quality``, ``anchor_quality``, ``note``.
    """
    from scipy.spatial import ConvexHull, Delaunay

    delaunay_3d_arrays(np.random.default_rng(1).random((1000, 3)))      # warm-up
    out = []
    for n in (10**5,) if quick else (10**5, 10**6):
        p = np.random.default_rng(0).random((n, 3))
        ours_s, tr = _best(lambda: delaunay_3d_arrays(p), 3 if n <= 10**5 else 2)
        scipy_s, sd = _best(lambda: Delaunay(p), 2 if n <= 10**5 else 1)
        hull = ConvexHull(p).volume
        vol_ok = abs(_volume(p, tr.simplices) - hull) <= 1e-9 * hull
        same = len(tr.simplices) == len(sd.simplices)
        out.append({"case": f"Delaunay 3D, {n:,} uniform points", "ours_s": ours_s, "scipy_s": scipy_s,
                    "triangle_s": None, "ours_quality": f"{len(tr.simplices):,} tetrahedra",
                    "anchor_quality": f"scipy {len(sd.simplices):,}",
                    "note": ("counts equal" if same else "COUNTS DIFFER")
                    + ("; volumes sum to the hull's" if vol_ok else "; VOLUME DIFFERS FROM THE HULL'S")
                    + "; triangle: n/a (2-D only)"})
    return out


if __name__ == "__main__":
    sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
    from triangulate import table
    print(table(rows(quick="--quick" in sys.argv)))

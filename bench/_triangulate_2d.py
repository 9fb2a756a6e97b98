"""Benchmark section: 2-D Delaunay of 10^5 and 10^6 uniform points — ours, scipy (Qhull) and Shewchuk's
Triangle (``triangle.triangulate({'vertices': p}, 'Q')``: plain Delaunay, quiet), same points, same run.

Each time is the best of a few runs after a warm-up run (numba compilation and cache loading excluded).
Quality column: the triangle count, which must equal 2N - 2 - h for every engine.

    .venv/bin/python bench/_triangulate_2d.py [--quick]
"""
from __future__ import annotations

import sys
import time

import numpy as np

from splatview.algorithms.triangulate.delaunay2d import delaunay_2d_arrays


def _best(fn, repeat: int) -> tuple[float, object]:
    out = fn()                                  # warm-up
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def rows(quick: bool = False) -> list[dict]:
    """Rows of the 2-D Delaunay section.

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
    try:
        import triangle
    except ImportError:                         # the bench extra is optional
        triangle = None
    out = []
    for n in (10**5,) if quick else (10**5, 10**6):
        p = np.random.default_rng(0).random((n, 2))
        repeat = 5 if n <= 10**5 else 3
        ours_s, tr = _best(lambda: delaunay_2d_arrays(p), repeat)
        scipy_s, sd = _best(lambda: Delaunay(p), 2 if n > 10**5 else 3)
        tri_s, td = _best(lambda: triangle.triangulate({"vertices": p}, "Q"), repeat) if triangle else (None, None)
        h = len(ConvexHull(p).vertices)
        counts = {"ours": len(tr.simplices), "scipy": len(sd.simplices)}
        if td is not None:
            counts["triangle"] = len(td["triangles"])
        same = len(set(counts.values())) == 1 and counts["ours"] == 2 * n - 2 - h
        anchor = ", ".join(f"{k} {v:,}" for k, v in counts.items() if k != "ours")
        out.append({"case": f"Delaunay 2D, {n:,} uniform points", "ours_s": ours_s, "scipy_s": scipy_s,
                    "triangle_s": tri_s, "ours_quality": f"{counts['ours']:,} triangles",
                    "anchor_quality": anchor,
                    "note": ("counts equal (2N-2-h)" if same else "COUNTS DIFFER")
                    + ("" if triangle else "; triangle not installed")})
    return out


if __name__ == "__main__":
    sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
    from triangulate import table
    print(table(rows(quick="--quick" in sys.argv)))

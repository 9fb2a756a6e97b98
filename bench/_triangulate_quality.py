"""Benchmark section: quality meshing (Delaunay refinement with Steiner points) — ours next to Shewchuk's
Triangle on the same input, same run, same bound.

Cases:

* the 600-point centre-dense cloud (``assets.sites.centre_dense_sites(600, seed=0)``) at 30°, its convex
  hull as the domain — Triangle ``q30`` (Triangle's ``pq30`` on a bare point set has no segments to stop
  its hull-eating and returns no triangles, so ``q30`` is its convex-hull equivalent);
* a 2 x 1 plate with two circular holes (24-gons) and an interior constraint segment at 30° —
  Triangle ``pq30``; and the same with a maximum area — ``pq30a<area>``;
* the concave outline with a square and a triangular hole of ``assets.sites.polygon_with_holes`` at 33°.

Each time is the best of a few runs after a warm-up run (numba compilation and cache loading excluded).
Quality columns: Steiner points added, smallest and largest angle, largest area where bounded.

    .venv/bin/python bench/_triangulate_quality.py [--quick]
"""
from __future__ import annotations

import sys
import time

import numpy as np

from splatview.algorithms.triangulate.quality import quality_triangulate_arrays
from splatview.algorithms.triangulate.sites import triangle_angles
from splatview.assets.sites import centre_dense_sites, polygon_with_holes


def _best(fn, repeat: int) -> tuple[float, object]:
    out = fn()                                  # warm-up
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def plate_with_two_holes(n: int = 24):
    """A 2 x 1 plate with two circular holes (n-gons) and one interior constraint segment."""
    outline = [(0, 0), (2, 0), (2, 1), (0, 1)]
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    h1 = np.c_[0.5 + 0.2 * np.cos(t), 0.5 + 0.2 * np.sin(t)]
    h2 = np.c_[1.5 + 0.25 * np.cos(t), 0.5 + 0.25 * np.sin(t)]
    v = np.r_[outline, h1, h2, [(0.9, 0.2), (1.1, 0.8)]].astype(float)
    s = [(i, (i + 1) % 4) for i in range(4)]
    s += [(4 + i, 4 + (i + 1) % n) for i in range(n)]
    s += [(4 + n + i, 4 + n + (i + 1) % n) for i in range(n)]
    s += [(4 + 2 * n, 5 + 2 * n)]
    return v, np.array(s), np.array([[0.5, 0.5], [1.5, 0.5]])


def _measure(points, triangles, n_input: int) -> tuple[int, float, float, float]:
    ang = triangle_angles(points, triangles)
    p, t = points, triangles
    area = 0.5 * np.abs((p[t[:, 1], 0] - p[t[:, 0], 0]) * (p[t[:, 2], 1] - p[t[:, 0], 1])
                        - (p[t[:, 1], 1] - p[t[:, 0], 1]) * (p[t[:, 2], 0] - p[t[:, 0], 0]))
    return len(points) - n_input, float(ang.min()), float(ang.max()), float(area.max())


def _fmt(steiner: int, amin: float, amax: float, area: float, with_area: bool) -> str:
    s = f"{steiner:,} Steiner, min {amin:.2f}°, max {amax:.1f}°"
    return s + (f", max area {area:.3g}" if with_area else "")


def rows(quick: bool = False) -> list[dict]:
    """Rows of the quality-meshing section.

    Parameters
    ----------
    quick : bool
        Skip the large maximum-area case.

    Returns
    -------
    list of dict
        Keys ``case``, ``ours_s``, ``scipy_s``, ``triangle_s``, ``ours_quality``, ``anchor_quality``, ``note``.
    """
    try:
        import triangle
    except ImportError:                         # the bench extra is optional
        triangle = None
    cloud = centre_dense_sites(600, seed=0)
    pv, ps, ph = plate_with_two_holes()
    av, as_, ah = polygon_with_holes()
    cases = [
        ("600-point centre-dense cloud, 30°", cloud, None, None, 30.0, None, "q30Q", 20),
        ("plate with 2 holes + segment, 30°", pv, ps, ph, 30.0, None, "pq30Q", 20),
        ("plate with 2 holes + segment, 30°, area 1e-4", pv, ps, ph, 30.0, 1e-4, "pq30a0.0001Q", 5),
        ("concave outline, 2 holes (asset), 33°", av, as_, ah, 33.0, None, "pq33Q", 20),
    ]
    if not quick:
        cases.append(("plate with 2 holes + segment, 30°, area 1e-5", pv, ps, ph, 30.0, 1e-5, "pq30a0.00001Q", 2))
    out = []
    for name, v, s, h, angle, area, opts, repeat in cases:
        ours_s, r = _best(lambda: quality_triangulate_arrays(v, s, h, min_angle=angle, max_area=area), repeat)
        ours = _measure(r.points, r.triangles, len(v))
        row = {"case": f"quality: {name}", "ours_s": ours_s, "scipy_s": None, "triangle_s": None,
               "ours_quality": _fmt(*ours, area is not None), "anchor_quality": "", "note": ""}
        if triangle is not None:
            inp = {"vertices": v}
            if s is not None:
                inp["segments"] = s
                inp["holes"] = h
            tri_s, td = _best(lambda: triangle.triangulate(inp, opts), repeat)
            anchor = _measure(td["vertices"], td["triangles"], len(v))
            row["triangle_s"] = tri_s
            row["anchor_quality"] = _fmt(*anchor, area is not None) + f" (triangle '{opts[:-1]}')"
            row["note"] = f"Steiner ratio {ours[0] / max(anchor[0], 1):.2f}"
        else:
            row["note"] = "triangle not installed"
        out.append(row)
    return out


if __name__ == "__main__":
    sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
    from triangulate import table
    print(table(rows(quick="--quick" in sys.argv)))

"""The built-in demo scene: what ``splatview`` shows with no arguments (no downloaded data needed).

All layers are in millimetres around the origin: the Shepp–Logan head phantom (~200 mm) in the middle,
a coloured torus cloud on its left and a trefoil-knot tube cloud on its right. Generation takes well
under a second.
"""
from __future__ import annotations

import numpy as np

from algorithms.datasets import Dataset

from .phantom import head_phantom
from .surfaces import knot_cloud, torus_cloud

__all__ = ["demo_scene", "scalar_colors"]

# a compact viridis-like ramp (5 control colours, linearly interpolated)
_RAMP = np.array([[0.267, 0.005, 0.329], [0.230, 0.322, 0.546], [0.128, 0.567, 0.551],
                  [0.369, 0.789, 0.383], [0.993, 0.906, 0.144]])


def scalar_colors(values: np.ndarray) -> np.ndarray:
    """Map a scalar to uint8 RGB with a viridis-like ramp over its min..max."""
    v = np.asarray(values, dtype=np.float64)
    lo, hi = float(v.min()), float(v.max())
    x = (v - lo) / (hi - lo) if hi > lo else np.zeros_like(v)
    pos = x * (len(_RAMP) - 1)
    i = np.minimum(pos.astype(int), len(_RAMP) - 2)
    f = (pos - i)[:, None]
    rgb = _RAMP[i] * (1 - f) + _RAMP[i + 1] * f
    return np.rint(rgb * 255).astype(np.uint8)


def demo_scene(n_torus: int = 200_000, n_knot: int = 60_000, phantom_n: int = 128) -> list[tuple[str, Dataset]]:
    """``[(name, dataset)]``: ``"torus"`` (PointCloud coloured by its tube angle), ``"trefoil knot"``
    (PointCloud) and ``"head phantom"`` (ImageData, scalar ``"density"``)."""
    torus = torus_cloud(n_torus, major_radius=70.0, minor_radius=25.0, center=(-220.0, 0.0, 0.0), seed=1)
    torus = torus.replace(colors=scalar_colors(torus.point_data["v"]), radii=np.full(torus.n_points, 0.8, np.float32))
    knot = knot_cloud(n_knot, scale=25.0, tube_radius=9.0, center=(220.0, 0.0, 0.0), seed=2)
    knot = knot.replace(colors=scalar_colors(knot.point_data["t"]), radii=np.full(knot.n_points, 0.8, np.float32))
    return [("torus", torus), ("trefoil knot", knot), ("head phantom", head_phantom(phantom_n))]

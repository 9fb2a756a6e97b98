"""The built-in demo scene: what ``splatview`` shows with no arguments (no downloaded data needed).

All layers are in millimetres around the origin: the Shepp–Logan head phantom (~200 mm) in the middle,
a coloured torus cloud on its left and a trefoil-knot tube cloud on its right. Generation takes well
under a second.
"""
from __future__ import annotations

import numpy as np

from splatview.algorithms.core.datasets import Dataset

from .phantom import head_phantom
from .surfaces import knot_cloud, torus_cloud

__all__ = ["demo_scene", "scalar_colors"]

def scalar_colors(values: np.ndarray, cmap: str = "viridis") -> np.ndarray:
    """Map a scalar to uint8 RGB through matplotlib's colormap ``cmap`` over its min..max.

    Parameters
    ----------
    values : array_like, shape (N,)
        Finite numbers (a constant array maps to the colormap's first color).
    cmap : str
        A matplotlib colormap name.

    Returns
    -------
    ndarray, shape (N, 3), uint8
    """
    from matplotlib import colormaps
    v = np.asarray(values, dtype=np.float64)
    lo, hi = float(v.min()), float(v.max())
    x = (v - lo) / (hi - lo) if hi > lo else np.zeros_like(v)
    return np.rint(colormaps[cmap](x)[:, :3] * 255).astype(np.uint8)


def demo_scene(n_torus: int = 200_000, n_knot: int = 60_000, phantom_n: int = 128) -> list[tuple[str, Dataset]]:
    """``[(name, dataset)]``: ``"torus"`` (PointCloud coloured by height), ``"trefoil knot"`` (PointCloud
    coloured by the cosine of its curve parameter: no seam) and ``"head phantom"`` (ImageData, scalar
    ``"density"``).

    Parameters
    ----------
    n_torus : int
        Points of the torus cloud.
    n_knot : int
        Points of the trefoil-knot tube cloud.
    phantom_n : int
        Grid points per axis of the head phantom (``phantom_n**3`` in all).

    Returns
    -------
    list of (str, Dataset)
        The three layers' names and datasets, in that order.
    """
    torus = torus_cloud(n_torus, major_radius=70.0, minor_radius=25.0, center=(-220.0, 0.0, 0.0), seed=1)
    torus = torus.replace(colors=scalar_colors(torus.points[:, 2]))
    knot = knot_cloud(n_knot, scale=25.0, tube_radius=9.0, center=(220.0, 0.0, 0.0), seed=2)
    knot = knot.replace(colors=scalar_colors(np.cos(knot.point_data["t"]), "plasma"))
    return [("torus", torus), ("trefoil knot", knot), ("head phantom", head_phantom(phantom_n))]

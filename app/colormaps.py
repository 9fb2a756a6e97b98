"""Colormaps from matplotlib's maintained registry (no hand-typed tables), as 256×3 float32 tables."""
from __future__ import annotations

import functools

import numpy as np

DEFAULT = "viridis"
COMMON = ["viridis", "plasma", "inferno", "magma", "cividis", "turbo", "coolwarm", "gray", "bone", "jet"]


@functools.lru_cache(maxsize=64)
def table(name: str, n: int = 256) -> np.ndarray:
    """A colormap as a lookup table sampled from matplotlib's colormap ``name``.

    Parameters
    ----------
    name : str
        A matplotlib colormap name (``viridis``, ``coolwarm``, ``gray_r``, ...).
    n : int
        Number of entries.

    Returns
    -------
    numpy.ndarray, shape (n, 3), float32
        RGB in [0, 1] (cached: do not modify).
    """
    try:
        from matplotlib import colormaps
    except ImportError as exc:  # pragma: no cover - matplotlib is a runtime dependency
        raise RuntimeError(f"matplotlib is needed for colormaps ({exc})") from None
    try:
        cmap = colormaps[name]
    except KeyError:
        raise ValueError(f"unknown colormap {name!r} (e.g. {', '.join(COMMON)})") from None
    return cmap(np.linspace(0.0, 1.0, n))[:, :3].astype(np.float32)


def names() -> list[str]:
    """The colormap names matplotlib knows.

    Returns
    -------
    list of str
        Sorted.
    """
    from matplotlib import colormaps
    return sorted(colormaps)


def apply(values: np.ndarray, name: str, lo: float, hi: float) -> np.ndarray:
    """Map values to colors on the CPU (legends, thumbnails) by the shaders' rule: ``(v - lo) / (hi - lo)``
    clamped to [0, 1], then the nearest of 256 table entries.

    Parameters
    ----------
    values : array_like, shape (...)
        The values.
    name : str
        Colormap name (see :func:`table`).
    lo, hi : float
        The range mapped to the ends of the colormap (``hi <= lo``: the range is 1 wide).

    Returns
    -------
    numpy.ndarray, shape (..., 3), uint8
        RGB.
    """
    t = np.clip((np.asarray(values, np.float64) - lo) / (hi - lo if hi > lo else 1.0), 0, 1)
    idx = np.minimum((t * 256).astype(int), 255)
    return (table(name)[idx] * 255 + 0.5).astype(np.uint8)

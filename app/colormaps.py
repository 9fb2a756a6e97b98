"""Colormaps from matplotlib's maintained registry (no hand-typed tables), as 256×3 float32 tables."""
from __future__ import annotations

import functools

import numpy as np

DEFAULT = "viridis"
COMMON = ["viridis", "plasma", "inferno", "magma", "cividis", "turbo", "coolwarm", "gray", "bone", "jet"]


@functools.lru_cache(maxsize=64)
def table(name: str, n: int = 256) -> np.ndarray:
    """(n, 3) float32 RGB in [0, 1] sampled from matplotlib's colormap ``name``."""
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
    from matplotlib import colormaps
    return sorted(colormaps)


def apply(values: np.ndarray, name: str, lo: float, hi: float) -> np.ndarray:
    """Map values to uint8 RGB on the CPU (legends, thumbnails), same rule as the shaders."""
    t = np.clip((np.asarray(values, np.float64) - lo) / (hi - lo if hi > lo else 1.0), 0, 1)
    idx = np.minimum((t * 256).astype(int), 255)
    return (table(name)[idx] * 255 + 0.5).astype(np.uint8)

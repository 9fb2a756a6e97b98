"""Helpers shared by the panels."""
from __future__ import annotations

import weakref

import numpy as np

_RANGES: dict = {}


def attribute_range(ds, name) -> tuple[float, float]:
    """Finite range of a point (or cell) attribute, cached per array: panels ask every frame, and a
    big cloud or volume costs an O(N) pass each time. Only weak references are kept, so a deleted
    layer's arrays are freed."""
    arr = ds.point_data.get(name, ds.cell_data.get(name))
    hit = _RANGES.get((id(arr), name))
    if hit is not None and hit[0]() is arr:
        return hit[1]
    a = np.asarray(arr, np.float64)
    a = a[np.isfinite(a)]
    rng = (float(a.min()), float(a.max())) if a.size else (0.0, 1.0)
    if len(_RANGES) > 64:
        _RANGES.clear()
    _RANGES[(id(arr), name)] = (weakref.ref(arr), rng)
    return rng

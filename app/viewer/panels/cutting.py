"""Cutting panel: plane cuts (algorithms.cutting.cut with an implicit Plane), half-space clipping of point
clouds, axis slices of grids, and a live clip plane in the renderer. Shown only when the cutting module
exists (see :func:`available`)."""
from __future__ import annotations

import numpy as np
from imgui_bundle import imgui

from algorithms.datasets import PointCloud

AXES = ["x", "y", "z"]


class _Opts:
    axis = 2
    offset = 0.5          # fraction of the bounds along the axis
    flip = False
    live = False
    slice_axis = 2
    slice_frac = 0.5


OPTS = _Opts()


def available() -> bool:
    try:
        from algorithms import cutting, implicit  # noqa: F401
        return hasattr(cutting, "cut") and hasattr(implicit, "Plane")
    except Exception:  # noqa: BLE001 - being written by someone else; no panel then
        return False


def plane_of(bounds, axis: int, frac: float, flip: bool):
    """(point, normal) of the cutting plane at fraction ``frac`` of ``bounds`` along ``axis``."""
    b = np.asarray(bounds, np.float64)
    point = (b[0] + b[1]) / 2
    point[axis] = b[0, axis] + frac * (b[1, axis] - b[0, axis])
    normal = np.zeros(3)
    normal[axis] = -1.0 if flip else 1.0
    return point, normal


def cut_layer(state, layer, axis: int, frac: float, flip: bool = False):
    from algorithms.cutting import cut
    from algorithms.implicit import Plane
    point, normal = plane_of(layer.dataset.bounds, axis, frac, flip)
    plane = Plane.from_point_normal(point, normal)
    ds = layer.dataset
    label = f"{AXES[axis]}={point[axis]:.4g}"
    if isinstance(ds, PointCloud):
        def job(progress, cancel):
            progress(0.0, "clipping")
            keep = plane(ds.positions) >= 0
            return ds.subset(np.flatnonzero(keep))
        return state.run_job(f"clip {label}", job, layer_name=f"{layer.name} clip {label}")

    def job(progress, cancel):
        return cut(ds, plane, progress=progress, cancel=cancel)
    return state.run_job(f"cut {label}", job, layer_name=f"{layer.name} cut {label}")


def slice_layer(state, layer, axis: int, frac: float):
    from algorithms.cutting import slice_axis
    from algorithms.datasets import _GridBase
    ds = layer.dataset
    if not isinstance(ds, _GridBase):
        state.error(f"slice: {layer.name} is not a structured grid")
        return None
    idx = int(round(frac * (ds.dims[axis] - 1)))

    def job(progress, cancel):
        progress(0.0, "slicing")
        return slice_axis(ds, AXES[axis], idx)
    return state.run_job(f"slice {AXES[axis]}={idx}", job, layer_name=f"{layer.name} slice {AXES[axis]}={idx}")


def draw_cutting_panel(state) -> None:
    from algorithms.datasets import _GridBase
    ly = state.current
    if ly is None:
        imgui.text_disabled("select a layer in the Scene panel")
        return
    imgui.text(f"input: {ly.name}")
    imgui.separator()
    imgui.text("Plane cut (a cloud is clipped to the positive side)")
    _, OPTS.axis = imgui.combo("normal axis", OPTS.axis, AXES)
    _, OPTS.offset = imgui.slider_float("position", OPTS.offset, 0.0, 1.0, "%.3f")
    _, OPTS.flip = imgui.checkbox("flip normal", OPTS.flip)
    if imgui.button("Cut"):
        cut_layer(state, ly, OPTS.axis, OPTS.offset, OPTS.flip)
    changed, OPTS.live = imgui.checkbox("live clip plane (renderer)", OPTS.live)
    if OPTS.live:
        p, n = plane_of(state.bounds(), OPTS.axis, OPTS.offset, OPTS.flip)
        state.settings.clip_planes = ((float(n[0]), float(n[1]), float(n[2]), float(-n @ p)),)
    elif changed:
        state.settings.clip_planes = ()
    if isinstance(ly.dataset, _GridBase):
        imgui.separator()
        imgui.text("Axis slice")
        _, OPTS.slice_axis = imgui.combo("slice axis", OPTS.slice_axis, AXES)
        _, OPTS.slice_frac = imgui.slider_float("slice position", OPTS.slice_frac, 0.0, 1.0, "%.3f")
        if imgui.button("Slice"):
            slice_layer(state, ly, OPTS.slice_axis, OPTS.slice_frac)

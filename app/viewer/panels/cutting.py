"""Cutting panel (Telea ch. 8 cutting): implicit-function cuts (plane with an interactive widget, sphere,
cylinder, quadric, box), iso-surfaces, brick / VOI extraction, axis slices (live in 3D, with a slider
per axis) and probing onto another layer. Each operation runs as a background job on the selected layer
(commands.py) and adds its result as new layers; the input layer is kept. The choices live in
``state.options.cutting``."""
from __future__ import annotations

import numpy as np
from imgui_bundle import imgui

from splatview.algorithms.core.datasets import Grid, ImageData, PointCloud, UnstructuredGrid

from .. import commands
from ..options import AXES, FUNCTIONS, PROBE_AT
from ._util import combo_value, float3, value_range


def _scalars(ds) -> list[str]:
    return [k for k, v in ds.point_data.items()
            if (v.ndim == (3 + (ds.times is not None) if isinstance(ds, Grid) else 1))]


def _reset_for(state, view, layer) -> None:
    """Defaults from the selected layer (bounds, extents, middle slices, the iso value mid-range)."""
    o, ds = state.options.cutting, layer.dataset
    b = ds.bounds
    c = (b[0] + b[1]) / 2
    r = float(np.linalg.norm(b[1] - b[0])) / 4 or 1.0
    o.center, o.radius = [float(x) for x in c], r
    o.box_min, o.box_max = [float(x) for x in c - r], [float(x) for x in c + r]
    if isinstance(ds, Grid):
        o.brick = [[d // 4, (3 * d) // 4] for d in ds.dims]
        o.slice_idx = [(d - 1) // 2 for d in ds.dims]
    scal = _scalars(ds)
    o.iso_scalar = scal[0] if scal else ""
    if o.iso_scalar:
        lo, hi = value_range(ds, o.iso_scalar)
        o.iso_value = 0.5 * (lo + hi)
    o.for_uid = layer.uid


def _draw_plane(state, view, bounds) -> None:
    o, w = state.options.cutting, state.plane_widget
    ch1, o.normal = float3("normal", o.normal, 0.01)
    ch2, o.offset = imgui.slider_float("position", o.offset, 0.0, 1.0, "%.3f")
    for i, nm in enumerate(AXES):
        if i:
            imgui.same_line()
        if imgui.small_button(f"{nm}-normal"):
            o.normal = [1.0 if k == i else 0.0 for k in range(3)]
            ch1 = True
    if ch1 or ch2 or not w.enabled:
        w.set(*commands.plane_from_offset(bounds, o.normal, o.offset))
    w.enabled = True
    w.shown_frame = view.frame_index
    imgui.text_disabled("right-drag in the view moves the plane")
    _, o.live_clip = imgui.checkbox("live clip (renderer)", o.live_clip)


def _draw_function_parameters(o, speed: float) -> None:
    if o.function in ("sphere", "cylinder"):
        _, o.center = float3("center" if o.function == "sphere" else "point", o.center, speed)
        if o.function == "cylinder":
            _, o.axis = float3("axis", o.axis, 0.01)
        _, o.radius = imgui.drag_float("radius", o.radius, speed, 0.0, 0.0, "%.4g")
    elif o.function == "quadric":
        imgui.text_disabled("a0x²+a1y²+a2z²+a3xy+a4yz+a5xz+a6x+a7y+a8z+a9")
        for i in range(10):
            if i % 5:
                imgui.same_line()
            imgui.set_next_item_width(56)
            _, o.quadric[i] = imgui.drag_float(f"##a{i}", o.quadric[i], 0.01, 0.0, 0.0, "%.3g")
    else:
        _, o.box_min = float3("min", o.box_min, speed)
        _, o.box_max = float3("max", o.box_max, speed)


def _draw_implicit_cut(state, view, ly, bounds, speed: float) -> None:
    o, w = state.options.cutting, state.plane_widget
    imgui.separator_text("Implicit cut  phi = 0")
    _, o.function = combo_value("function", o.function, FUNCTIONS)
    if o.function == "plane":
        _draw_plane(state, view, bounds)
    else:
        w.enabled = False
        _draw_function_parameters(o, speed)
    commands.update_live_clip(state)
    if not (commands.can_contour(ly.dataset) or isinstance(ly.dataset, PointCloud)):   # a cloud keeps phi >= 0
        imgui.text_disabled("no cells to contour (needs volume or surface cells, or a 2-D/3-D grid)")
    elif imgui.button("Cut"):
        commands.cut_with_options(state, ly)


def _draw_iso(state, view, ly) -> None:
    o, ds = state.options.cutting, ly.dataset
    scal = _scalars(ds)
    if not (scal and commands.can_contour(ds)):
        return
    imgui.separator_text("Iso-surface")
    if o.iso_scalar not in scal:
        o.iso_scalar = scal[0]
    _, o.iso_scalar = combo_value("scalar##iso", o.iso_scalar, scal)
    lo, hi = value_range(ds, o.iso_scalar)
    _, o.iso_value = imgui.slider_float("value##iso", o.iso_value, lo, hi, "%.4g")
    if imgui.button("Iso-surface"):
        commands.isosurface(state, ly, o.iso_scalar, o.iso_value)


def _draw_brick(state, ly) -> None:
    o, ds = state.options.cutting, ly.dataset
    imgui.separator_text("Brick (index extents, inclusive)")
    for a in range(3):
        n = ds.dims[a] - 1
        _, lo_i, hi_i = imgui.drag_int_range2(f"{AXES[a]} extent", o.brick[a][0], o.brick[a][1], 0.2, 0, n)
        o.brick[a] = [min(lo_i, hi_i), max(lo_i, hi_i)]
    _, o.stride = imgui.input_int("stride", o.stride)
    o.stride = max(1, o.stride)
    if imgui.button("Extract brick"):
        commands.brick(state, ly, o.brick, o.stride)


def _draw_slices(state, ly) -> None:
    o, ds = state.options.cutting, ly.dataset
    imgui.separator_text("Axis slices (sagittal x / coronal y / axial z)")
    for a in range(3):
        _, o.slice_on[a] = imgui.checkbox(f"##on{a}", o.slice_on[a])
        imgui.same_line()
        _, o.slice_idx[a] = imgui.slider_int(f"{AXES[a]} index", o.slice_idx[a], 0, ds.dims[a] - 1)
    if ds.times is not None:
        _, o.slice_time = imgui.slider_int("time step", o.slice_time, 0, ds.n_times - 1)
    if isinstance(ds, ImageData) and ly.effective_mode(state.settings) == "slices":
        commands.show_live_slices(state, ly)     # the volume's own slices follow the sliders
    on = [a for a in range(3) if o.slice_on[a]]
    if imgui.button("Extract slices") and on:
        commands.slices(state, ly, on, o.slice_idx, o.slice_time if ds.times is not None else None)
    if len(on) == 2:
        imgui.same_line()
        if imgui.button("Extract curve"):
            commands.curve(state, ly, on, o.slice_idx)


def _draw_probe(state, ly) -> None:
    o = state.options.cutting
    others = [x for x in state.layers if x is not ly]
    if not others or not isinstance(ly.dataset, (Grid, UnstructuredGrid)):
        return
    imgui.separator_text("Probe (resample onto another layer)")
    uids = [x.uid for x in others]
    if o.probe_target not in uids:
        o.probe_target = uids[0]
    _, o.probe_target = combo_value("target", o.probe_target, uids, [x.name for x in others])
    _, o.probe_at = combo_value("at", o.probe_at, PROBE_AT)
    if imgui.button("Probe"):
        commands.probe(state, ly, others[uids.index(o.probe_target)], o.probe_at)


def draw_cutting_panel(state, view) -> None:
    """The Cutting panel on the selected layer (defaults taken from it when it changes).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    view : ViewRuntime
        The window's runtime.
    """
    o, ly = state.options.cutting, state.current
    if ly is None:
        imgui.text_disabled("select a layer in the Scene panel")
        commands.update_live_clip(state)
        return
    if o.for_uid != ly.uid or o.center is None:
        _reset_for(state, view, ly)
    b = ly.dataset.bounds
    speed = (float(np.linalg.norm(b[1] - b[0])) or 1.0) / 500
    imgui.text(f"input: {ly.name}")
    _draw_implicit_cut(state, view, ly, b, speed)
    _draw_iso(state, view, ly)
    if isinstance(ly.dataset, Grid):
        _draw_brick(state, ly)
        _draw_slices(state, ly)
    _draw_probe(state, ly)

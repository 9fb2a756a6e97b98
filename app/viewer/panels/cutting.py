"""Cutting panel (Telea ch. 8 cutting): implicit-function cuts (plane with an interactive widget, sphere,
cylinder, quadric, box), iso-surfaces, brick / VOI extraction, axis slices (live in 3D, with a slider
per axis) and probing onto another layer. Each operation runs as a background job on the selected layer
and adds its result as new layers; the input layer is kept."""
from __future__ import annotations

import numpy as np
from imgui_bundle import imgui

from ._util import attribute_range

from splatview.algorithms.core.datasets import Grid, ImageData, PointCloud, UnstructuredGrid

AXES = ["x", "y", "z"]
FUNCTIONS = ["plane", "sphere", "cylinder", "quadric", "box"]


class _Opts:
    function = 0
    normal = [0.0, 0.0, 1.0]
    offset = 0.5                      # plane position: fraction of the bounds along the normal
    live_clip = False
    center = None                     # sphere / cylinder: defaults to the bounds' center
    radius = None
    axis = [0.0, 0.0, 1.0]
    quadric = [1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0]
    box_min = None
    box_max = None
    for_uid = -1
    iso_scalar = ""
    iso_value = 0.0
    brick = None                      # [[i0, i1], [j0, j1], [k0, k1]]
    stride = 1
    slice_idx = None                  # per axis
    slice_on = [True, True, True]
    slice_time = 0
    probe_target = 0
    probe_at = 0


OPTS = _Opts()


def _reset_for(state, layer) -> None:
    """Defaults from the selected layer (bounds, extents, middle slices)."""
    ds = layer.dataset
    b = state.dataset_bounds(ds)
    c = (b[0] + b[1]) / 2
    r = float(np.linalg.norm(b[1] - b[0])) / 4 or 1.0
    OPTS.center, OPTS.radius = [float(x) for x in c], r
    OPTS.box_min = [float(x) for x in c - r]
    OPTS.box_max = [float(x) for x in c + r]
    if isinstance(ds, Grid):
        OPTS.brick = [[d // 4, (3 * d) // 4] for d in ds.dims]
        OPTS.slice_idx = [(d - 1) // 2 for d in ds.dims]
    scal = _scalars(ds)
    OPTS.iso_scalar = scal[0] if scal else ""
    if OPTS.iso_scalar:
        lo, hi = attribute_range(ds, OPTS.iso_scalar)
        OPTS.iso_value = 0.5 * (lo + hi)
    OPTS.for_uid = layer.uid


def _scalars(ds) -> list[str]:
    return [k for k, v in ds.point_data.items()
            if (v.ndim == (3 + (ds.times is not None) if isinstance(ds, Grid) else 1))]




def plane_from_offset(bounds, normal, frac: float):
    """(point, unit normal) of the plane with ``normal`` through fraction ``frac`` of ``bounds`` along it."""
    b = np.asarray(bounds, np.float64)
    n = np.asarray(normal, np.float64)
    n = n / (np.linalg.norm(n) or 1.0)
    corners = np.array([[x, y, z] for x in b[:, 0] for y in b[:, 1] for z in b[:, 2]])
    d = corners @ n
    t = d.min() + frac * (d.max() - d.min())
    c = (b[0] + b[1]) / 2
    return c + (t - c @ n) * n, n


def implicit_function(kind: str):
    from splatview.algorithms.extract import implicit
    if kind == "plane":
        return implicit.Plane.from_point_normal(OPTS.widget_point, OPTS.widget_normal)
    if kind == "sphere":
        return implicit.Sphere(OPTS.center, OPTS.radius)
    if kind == "cylinder":
        return implicit.Cylinder(OPTS.center, OPTS.axis, OPTS.radius)
    if kind == "quadric":
        return implicit.Quadric(*OPTS.quadric)
    return implicit.Box(OPTS.box_min, OPTS.box_max)


def cut_layer(state, layer, phi, label: str):
    from splatview.algorithms.extract.cutting import cut
    ds = layer.dataset
    if isinstance(ds, PointCloud):      # a cloud has no cells to contour: keep the side where phi >= 0
        def job(progress, cancel):
            progress(0.0, "clipping")
            return ds.subset(np.flatnonzero(phi(ds.points) >= 0))
        return state.run_job(f"clip {label}", job, layer_name=f"{layer.name} clip {label}")

    def job(progress, cancel):
        return cut(ds, phi, progress=progress, cancel=cancel)
    return state.run_job(f"cut {label}", job, layer_name=f"{layer.name} cut {label}")


def iso_layer(state, layer, scalar: str, value: float):
    from splatview.algorithms.extract.contour import isosurface
    ds = layer.dataset

    def job(progress, cancel):
        return isosurface(ds, scalar, value, progress=progress, cancel=cancel)
    return state.run_job(f"iso {scalar}={value:.4g}", job, layer_name=f"{layer.name} iso {scalar}={value:.4g}")


def brick_layer(state, layer, extents, stride: int):
    """The brick as its color-mapped boundary surface, inside the wireframe of the source extent."""
    from splatview.algorithms.extract.cutting import brick_outline, extract_brick
    ds = layer.dataset
    (i, j, k) = [tuple(int(v) for v in e) for e in extents]
    label = f"{i[0]}:{i[1]},{j[0]}:{j[1]},{k[0]}:{k[1]}" + (f",{stride}" if stride != 1 else "")

    def job(progress, cancel):
        progress(0.0, "brick")
        brick = extract_brick(ds, i, j, k, stride)
        return [(f"{layer.name} brick {label}", brick), (f"{layer.name} extent", brick_outline(ds))]
    return state.run_job(f"brick {label}", job, volume_style="surface")


def slice_layers(state, layer, axes: list[int], indices, time_index=None):
    """One slice per axis in ``axes`` (or, with ``curve``, one curve through two axes)."""
    from splatview.algorithms.extract.cutting import slice_axes, slice_axis
    ds = layer.dataset

    def job(progress, cancel):
        out = []
        for n, ax in enumerate(axes):
            progress(n / max(len(axes), 1), f"slice {AXES[ax]}")
            out.append((f"{layer.name} slice {AXES[ax]}={indices[ax]}", slice_axis(ds, AXES[ax], int(indices[ax]))))
        if time_index is not None and ds.times is not None:
            out = [(nm, slice_axes(s, {"t": int(time_index)})) for nm, s in out]
        return out
    return state.run_job("slices", job)


def curve_layer(state, layer, axes: list[int], indices):
    from splatview.algorithms.extract.cutting import slice_axes
    ds = layer.dataset
    spec = {AXES[a]: int(indices[a]) for a in axes}

    def job(progress, cancel):
        return slice_axes(ds, spec)
    label = ",".join(f"{k}={v}" for k, v in spec.items())
    return state.run_job(f"curve {label}", job, layer_name=f"{layer.name} curve {label}")


def probe_layer(state, source, target, at: str):
    from splatview.algorithms.extract.probe import probe

    def job(progress, cancel):
        return probe(source.dataset, target.dataset, at=at, progress=progress, cancel=cancel)
    return state.run_job(f"probe {source.name} -> {target.name}", job,
                         layer_name=f"{target.name} probed from {source.name}")


def can_contour(ds) -> bool:
    """Whether cuts and iso-contours apply (see :func:`algorithms.contour.contour_kind`)."""
    from splatview.algorithms.extract.contour import contour_kind
    return contour_kind(ds) is not None


def _float3(label: str, values, speed: float):
    changed, v = imgui.drag_float3(label, list(values), speed, 0.0, 0.0, "%.4g")
    return changed, [float(x) for x in v]


def draw_cutting_panel(state) -> None:
    ly = state.current
    if ly is None:
        imgui.text_disabled("select a layer in the Scene panel")
        if state.settings.clip_planes and OPTS.live_clip:
            state.settings.clip_planes = ()          # the plane it came from is gone with the layer
        return
    ds = ly.dataset
    if OPTS.for_uid != ly.uid or OPTS.center is None:
        _reset_for(state, ly)
    b = state.dataset_bounds(ds)
    size = float(np.linalg.norm(b[1] - b[0])) or 1.0
    speed = size / 500
    w = state.plane_widget
    imgui.text(f"input: {ly.name}")

    # ---- implicit-function cut
    imgui.separator_text("Implicit cut  phi = 0")
    _, OPTS.function = imgui.combo("function", OPTS.function, FUNCTIONS)
    kind = FUNCTIONS[OPTS.function]
    if kind == "plane":
        ch1, OPTS.normal = _float3("normal", OPTS.normal, 0.01)
        ch2, OPTS.offset = imgui.slider_float("position", OPTS.offset, 0.0, 1.0, "%.3f")
        for i, nm in enumerate(AXES):
            if i:
                imgui.same_line()
            if imgui.small_button(f"{nm}-normal"):
                OPTS.normal = [1.0 if k == i else 0.0 for k in range(3)]
                ch1 = True
        if ch1 or ch2 or not w.enabled:
            p, n = plane_from_offset(b, OPTS.normal, OPTS.offset)
            w.set(p, n)
        w.enabled = True
        w.shown_frame = state.frame_index
        imgui.text_disabled("right-drag in the view moves the plane")
        changed, OPTS.live_clip = imgui.checkbox("live clip (renderer)", OPTS.live_clip)
        OPTS.widget_point, OPTS.widget_normal = w.point.copy(), w.normal.copy()
    else:
        w.enabled = False
        if kind in ("sphere", "cylinder"):
            _, OPTS.center = _float3("center" if kind == "sphere" else "point", OPTS.center, speed)
            if kind == "cylinder":
                _, OPTS.axis = _float3("axis", OPTS.axis, 0.01)
            _, OPTS.radius = imgui.drag_float("radius", OPTS.radius, speed, 0.0, 0.0, "%.4g")
        elif kind == "quadric":
            imgui.text_disabled("a0x²+a1y²+a2z²+a3xy+a4yz+a5xz+a6x+a7y+a8z+a9")
            for i in range(10):
                if i % 5:
                    imgui.same_line()
                imgui.set_next_item_width(56)
                _, OPTS.quadric[i] = imgui.drag_float(f"##a{i}", OPTS.quadric[i], 0.01, 0.0, 0.0, "%.3g")
        else:
            _, OPTS.box_min = _float3("min", OPTS.box_min, speed)
            _, OPTS.box_max = _float3("max", OPTS.box_max, speed)
    if OPTS.live_clip and kind == "plane":
        state.settings.clip_planes = (w.clip_plane(),)
    elif state.settings.clip_planes:       # live clip off, or another function chosen: no stale clip
        state.settings.clip_planes = ()
    contourable = can_contour(ds)
    if not (contourable or isinstance(ds, PointCloud)):       # a cloud is cut by keeping phi >= 0
        imgui.text_disabled("no cells to contour (needs volume or surface cells, or a 2-D/3-D grid)")
    elif imgui.button("Cut"):
        try:
            phi = implicit_function(kind)
        except ValueError as exc:
            state.error(f"cut: {exc}")
        else:
            cut_layer(state, ly, phi, kind)

    # ---- iso-surface
    scal = _scalars(ds)
    if scal and contourable:
        imgui.separator_text("Iso-surface")
        if OPTS.iso_scalar not in scal:
            OPTS.iso_scalar = scal[0]
        idx = scal.index(OPTS.iso_scalar)
        changed, idx = imgui.combo("scalar##iso", idx, scal)
        OPTS.iso_scalar = scal[idx]
        lo, hi = attribute_range(ds, OPTS.iso_scalar)
        _, OPTS.iso_value = imgui.slider_float("value##iso", OPTS.iso_value, lo, hi, "%.4g")
        if imgui.button("Iso-surface"):
            iso_layer(state, ly, OPTS.iso_scalar, OPTS.iso_value)

    if isinstance(ds, Grid):
        # ---- brick / VOI
        imgui.separator_text("Brick (index extents, inclusive)")
        for a in range(3):
            n = ds.dims[a] - 1
            _, lo_i, hi_i = imgui.drag_int_range2(f"{AXES[a]} extent", OPTS.brick[a][0], OPTS.brick[a][1], 0.2, 0, n)
            OPTS.brick[a] = [min(lo_i, hi_i), max(lo_i, hi_i)]
        _, OPTS.stride = imgui.input_int("stride", OPTS.stride)
        OPTS.stride = max(1, OPTS.stride)
        if imgui.button("Extract brick"):
            brick_layer(state, ly, OPTS.brick, OPTS.stride)

        # ---- slices
        imgui.separator_text("Axis slices (sagittal x / coronal y / axial z)")
        live = isinstance(ds, ImageData) and ly.effective_mode(state.settings) == "slices"
        for a in range(3):
            _, OPTS.slice_on[a] = imgui.checkbox(f"##on{a}", OPTS.slice_on[a])
            imgui.same_line()
            _, OPTS.slice_idx[a] = imgui.slider_int(f"{AXES[a]} index", OPTS.slice_idx[a], 0, ds.dims[a] - 1)
        if ds.times is not None:
            _, OPTS.slice_time = imgui.slider_int("time step", OPTS.slice_time, 0, ds.n_times - 1)
        if live:   # the volume's own slices follow the sliders, drawn color-mapped in place
            ly.slice_position = tuple(OPTS.slice_idx[a] / max(ds.dims[a] - 1, 1) for a in range(3))
            ly.slice_show = tuple(OPTS.slice_on)
        on = [a for a in range(3) if OPTS.slice_on[a]]
        if imgui.button("Extract slices") and on:
            slice_layers(state, ly, on, OPTS.slice_idx, OPTS.slice_time if ds.times is not None else None)
        if len(on) == 2:
            imgui.same_line()
            if imgui.button("Extract curve"):
                curve_layer(state, ly, on, OPTS.slice_idx)

    # ---- probing
    others = [x for x in state.layers if x is not ly]
    if others and (isinstance(ds, (Grid, UnstructuredGrid))):
        imgui.separator_text("Probe (resample onto another layer)")
        names = [x.name for x in others]
        OPTS.probe_target = min(OPTS.probe_target, len(names) - 1)
        _, OPTS.probe_target = imgui.combo("target", OPTS.probe_target, names)
        _, OPTS.probe_at = imgui.combo("at", OPTS.probe_at, ["points", "cells"])
        if imgui.button("Probe"):
            probe_layer(state, ly, others[OPTS.probe_target], ["points", "cells"][OPTS.probe_at])

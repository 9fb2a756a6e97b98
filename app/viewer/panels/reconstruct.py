"""Reconstruct panel (Telea ch. 8, surfaces from scattered points): on the selected cloud (or a mesh's
vertices), PCA normals oriented along a minimum spanning tree, then one of the reconstruction methods
(Poisson, ball pivoting, alpha shapes, Hoppe's signed distance, RBF, local Delaunay fans, surface patches)
with its parameters. "Defaults from data" fills them from the points' spacing in a job; a parameter not
filled is derived from the data when Run starts (and shown afterwards). Run / Cancel is a background job
(commands.py); the result arrives as a new layer beside the cloud (patches: the cloud coloured by
``surface`` and one mesh per surface) and its metrics show here and in the Log. The choices live in
``state.options.reconstruct``."""
from __future__ import annotations

from imgui_bundle import imgui

from splatview.algorithms.core.datasets import PointCloud, TriangleMesh
from splatview.algorithms.reconstruct.methods import METHODS

from .. import commands
from ..options import NORMAL_ORIENTATIONS, RECONSTRUCT_METHODS
from ._util import combo_value, run_controls


def _input(state):
    ly = state.current
    if ly is None or not isinstance(ly.dataset, (PointCloud, TriangleMesh)):
        imgui.text_disabled("select a point cloud or mesh in the Scene panel")
        return None
    has = ly.dataset.normals is not None
    imgui.text(f"input: {ly.name} ({ly.dataset.n_points:,} points, {'with' if has else 'no'} normals)")
    return ly


def _draw_normals(state, o, ly) -> None:
    imgui.separator_text("Normals")
    _, o.normals_k = imgui.slider_int("k##reconstruct normals", o.normals_k, 3, 64)
    _, o.orient = combo_value("orientation", o.orient, NORMAL_ORIENTATIONS,
                              ("minimum spanning tree", "away from the centroid", "none"))
    if imgui.button("Estimate normals##reconstruct"):
        commands.estimate_normals(state, ly, o.normals_k, o.orient)


def _draw_value(o, spec, p, values: dict) -> None:
    """One parameter's widget (the value changes only when the user edits it); a value not set yet shows as
    derived from the data."""
    v = values.get(p.name)
    label = f"{p.name}##{spec.name}"
    changed, new = False, v
    if v is None:
        imgui.text_disabled(f"{p.name}: {p.none if p.optional else 'from the data'}")
    elif p.kind == "int":
        changed, new = imgui.input_int(label, int(v))
    elif p.kind == "floats":
        changed, text = imgui.input_text(label, ",".join(f"{x:.5g}" for x in v))
        try:
            new = tuple(float(x) for x in text.split(",") if x.strip()) or v
        except ValueError:
            changed = False             # half-typed: keep the last good value
    elif p.name == "alpha" and o.suggested.get(spec.name, {}).get("alpha"):
        s = float(o.suggested[spec.name]["alpha"])
        changed, new = imgui.slider_float(f"α##{spec.name}", float(min(v, 20 * s)), 0.1 * s, 20 * s, "%.5g",
                                          int(imgui.SliderFlags_.logarithmic))
    else:
        changed, new = imgui.input_float(label, float(v), 0.0, 0.0, "%.5g")
    if changed:
        values[p.name] = new
    if imgui.is_item_hovered() and p.help:
        imgui.set_tooltip(p.help)
    if p.optional:
        _draw_optional(spec, p, values)


def _draw_optional(spec, p, values: dict) -> None:
    """An optional parameter: "set" starts from the parameter's typical value, "auto" lets the method choose."""
    imgui.same_line()
    if values.get(p.name) is None:
        if p.hint is not None and imgui.small_button(f"set##{spec.name}.{p.name}"):
            values[p.name] = p.hint
    elif imgui.small_button(f"{p.none}##{spec.name}.{p.name}"):
        values[p.name] = None


def _draw_method(state, o, ly) -> None:
    imgui.separator_text("Method")
    _, o.method = combo_value("method", o.method, [m for m in RECONSTRUCT_METHODS if m in METHODS])
    spec = METHODS.get(o.method)
    if spec is None:
        return
    imgui.text_wrapped(spec.summary + (" (needs normals: estimated when missing)" if spec.needs_normals else ""))
    if o.for_uid != ly.uid:                 # another layer: its own values and defaults
        o.values, o.suggested, o.for_uid = {}, {}, ly.uid
    values = o.values.setdefault(o.method, {})
    for p in spec.params:
        if p.name not in values and p.fixed is not None:
            values[p.name] = p.fixed        # a fixed default needs no data
        _draw_value(o, spec, p, values)
    busy = any(j.name.startswith("reconstruct defaults") for j in state.jobs.running)
    imgui.begin_disabled(busy)
    if imgui.button("Defaults from data"):
        commands.reconstruct_defaults(state, ly, o.method)
    imgui.end_disabled()
    _, o.compare = imgui.checkbox("distance to the input points", o.compare)


def _draw_run(state, o, ly) -> None:
    imgui.separator()
    running = [j for j in state.jobs.running if j.name.startswith("reconstruct ") and "defaults" not in j.name]
    if run_controls("reconstruct", running, ly is not None):
        commands.reconstruct(state, ly)
    if o.report:
        imgui.text_wrapped(o.report.replace(" | ", "\n"))


def draw_reconstruct_panel(state, view) -> None:
    """The Reconstruct panel: input, normals, method and its parameters, Run / Cancel and the last metrics.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    view : ViewRuntime
        The window's runtime.
    """
    o = state.options.reconstruct
    ly = _input(state)
    if ly is not None:
        _draw_normals(state, o, ly)
        _draw_method(state, o, ly)
    _draw_run(state, o, ly)

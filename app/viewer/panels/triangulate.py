"""Triangulate panel (Telea ch. 8, grids from scattered points): sites from the selected layer or a
generator (uniform, centre-dense as in the text's Fig. 8.3, a polygon outline with holes), then Delaunay
2D / 3D, Voronoi cells, quality triangulation with Steiner points, a diagram under another metric, or
scattered-data interpolation. Run starts a cancellable background job (commands.py); the results arrive as
new layers drawn over the sites (a metric diagram draws the sites layer in the ``"diagram"`` mode, 3-D
results are clipped by the Cutting panel's plane) and the report shows here. The choices live in
``state.options.triangulate``."""
from __future__ import annotations

from imgui_bundle import imgui

from splatview.algorithms.core.datasets import ImageData, UnstructuredGrid

from .. import commands
from ..options import (
    DIAGRAM_METRICS,
    INTERPOLATION_METHODS,
    RBF_KERNELS,
    SITE_SOURCES,
    TRIANGULATE_LABELS,
    TRIANGULATE_METHODS,
)
from ._util import combo_value

SOURCE_LABELS = ("selected layer", "uniform", "centre-dense (Fig. 8.3)", "polygon with holes")
GENERATED_ATTRIBUTES = ("franke", "weight")      # what assets.sites.sites_cloud gives its sites


def _attributes(state, o) -> list[str]:
    """Scalar point attributes of the sites (those generated sites will have, for a generator)."""
    if o.source in ("uniform", "centre_dense"):
        return list(GENERATED_ATTRIBUTES)
    ly = state.current
    if ly is None or o.source != "layer" or isinstance(ly.dataset, ImageData):
        return []
    return [k for k, v in ly.dataset.point_data.items() if v.ndim == 1]


def _draw_sites(state, o) -> None:
    imgui.separator_text("Sites")
    _, o.source = combo_value("sites", o.source, SITE_SOURCES, SOURCE_LABELS)
    if o.source == "layer":
        ly = state.current
        imgui.text_disabled(f"input: {ly.name}" if ly is not None else "select a layer in the Scene panel")
    elif o.source != "polygon":
        _, o.n = imgui.drag_int("count", o.n, 10, 3, 5_000_000)
        _, o.seed = imgui.input_int("seed", o.seed)
    else:
        imgui.text_disabled("concave outline, two holes, one constraint segment")


def _draw_raster(o) -> None:
    _, dims = imgui.drag_int2("raster NX, NY", list(o.dims), 1, 2, 4096)
    o.dims = [max(2, int(d)) for d in dims]


def _draw_method(state, o) -> None:
    imgui.separator_text("Method")
    _, o.method = combo_value("method", o.method, TRIANGULATE_METHODS, TRIANGULATE_LABELS)
    attrs = _attributes(state, o)
    if o.method == "delaunay_2d":
        _, o.lift = imgui.checkbox("vertices keep the sites' z (2.5-D)", o.lift)
    elif o.method in ("delaunay_3d", "voronoi"):
        _, o.clip = imgui.checkbox("clip 3-D results by the Cutting plane", o.clip)
        ly = state.current
        tets = ly is not None and isinstance(ly.dataset, UnstructuredGrid) and commands.can_contour(ly.dataset)
        imgui.begin_disabled(not tets)
        if imgui.button("Cut the selected grid by the plane"):     # the cross-section through its cells
            commands.cut_with_options(state, ly)
        imgui.end_disabled()
    elif o.method == "quality":
        _, o.min_angle = imgui.slider_float("min angle (°)", o.min_angle, 0.0, 33.0, "%.1f")
        _, o.max_area = imgui.drag_float("max area (0: none)", o.max_area, 1e-4, 0.0, 1e9, "%.5g")
    elif o.method == "diagram":
        _, o.metric = combo_value("metric", o.metric, DIAGRAM_METRICS)
        if o.metric in ("additive", "multiplicative") and o.weight not in attrs and attrs:
            o.weight = "weight" if "weight" in attrs else attrs[0]      # a weighted metric needs one
        _, o.weight = combo_value("weight", o.weight, [""] + attrs, ["(none)"] + attrs)
        _draw_raster(o)
    else:
        names = attrs + ["x", "y", "z"]
        if o.scalar not in names:
            o.scalar = names[0]                 # what the combo shows is what Run takes
        _, o.scalar = combo_value("scalar", o.scalar, names)
        _, o.interpolation = combo_value("interpolation", o.interpolation, INTERPOLATION_METHODS)
        if o.interpolation == "rbf":
            _, o.kernel = combo_value("kernel", o.kernel, RBF_KERNELS)
        _draw_raster(o)


def _draw_run(state, o) -> None:
    imgui.separator()
    running = [j for j in state.jobs.running if j.name.startswith("triangulate")]
    imgui.begin_disabled(bool(running))
    if imgui.button("Run"):
        commands.triangulate(state)
    imgui.end_disabled()
    if running:
        imgui.same_line()
        if imgui.small_button("Cancel##triangulate"):
            running[0].cancel()
        imgui.progress_bar(running[0].fraction, imgui.ImVec2(-1, 0), running[0].message[:40])
    if o.report:
        imgui.text_wrapped(o.report.replace(" | ", "\n"))


def draw_triangulate_panel(state, view) -> None:
    """The Triangulate panel: sites, method and its parameters, Run / Cancel and the last report.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    view : ViewRuntime
        The window's runtime.
    """
    o = state.options.triangulate
    _draw_sites(state, o)
    _draw_method(state, o)
    _draw_run(state, o)

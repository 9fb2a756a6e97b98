"""Selection panel (Telea ch. 8 selection): points by a predicate on an attribute (>=, <=, range, approx)
or by gradient magnitude, cells by the one-vertex / all-vertex / cell-center criteria, and connected
components of a selection (all labelled, the largest, those above a size, or the one at the picked
point). Each runs as a background job on the selected layer (commands.py); results are new layers.
The choices live in ``state.options.selection``."""
from __future__ import annotations

from imgui_bundle import imgui

from splatview.algorithms.core.datasets import ImageData, PointCloud, RectilinearGrid, TriangleMesh, UnstructuredGrid

from .. import commands
from ..options import CONNECTIVITY, CRITERIA, CRITERIA_LABELS, KEEP, PREDICATES
from ._util import combo_value, value_range


def _scalar_names(ds) -> list[str]:
    return sorted(set(ds.point_data) | set(ds.cell_data))


def _take_attribute(o, ds, name: str, *, tolerance: bool) -> None:
    """Select attribute ``name``: the range and the value (and tolerance) start from its value range."""
    o.scalar = name
    o.lo, o.hi = value_range(ds, name)
    o.value = 0.5 * (o.lo + o.hi)
    if tolerance:
        o.tol = 0.01 * (o.hi - o.lo)


def _draw_points(state, ly, speed: float) -> None:
    o = state.options.selection
    imgui.separator_text("Points")
    _, o.op = combo_value("predicate", o.op, PREDICATES)
    if o.op == "range":
        _, o.lo, o.hi = imgui.drag_float_range2("range##pts", o.lo, o.hi, speed, 0.0, 0.0, "%.4g")
    else:
        _, o.value = imgui.drag_float("value", o.value, speed, 0.0, 0.0, "%.4g")
        if o.op == "approx":
            _, o.tol = imgui.drag_float("tolerance", o.tol, speed, 0.0, 0.0, "%.4g")
    if imgui.button("Select points"):
        commands.select_points_with_options(state, ly)
    ds = ly.dataset
    if isinstance(ds, (ImageData, RectilinearGrid)) and o.scalar in ds.point_data:
        _, o.grad_min = imgui.drag_float("min |gradient|", o.grad_min, speed, 0.0, 0.0, "%.4g")
        if imgui.button("Select by gradient"):
            commands.select_by_gradient(state, ly, o.scalar, o.grad_min)


def _draw_cells(state, ly, speed: float) -> None:
    o = state.options.selection
    imgui.separator_text("Cells (range above)")
    if o.op != "range":
        _, o.lo, o.hi = imgui.drag_float_range2("range##cells", o.lo, o.hi, speed, 0.0, 0.0, "%.4g")
    _, o.criterion = combo_value("criterion", o.criterion, CRITERIA, CRITERIA_LABELS)
    if imgui.button("Select cells"):
        commands.select_cells(state, ly, o.scalar, o.lo, o.hi, o.criterion)


def _draw_components(state, ly) -> None:
    o = state.options.selection
    imgui.separator_text("Connected components")
    _, o.connectivity = combo_value("connectivity", o.connectivity, CONNECTIVITY)
    _, o.mode = combo_value("keep", o.mode, KEEP)
    if o.mode == "min_size":
        _, o.min_size = imgui.input_int("min size (cells)", o.min_size)
        o.min_size = max(1, o.min_size)
    seed = state.pick["position"] if state.pick else None
    if o.mode == "seed":
        imgui.text_disabled("seed: " + (", ".join(f"{v:.4g}" for v in seed) if seed is not None
                                        else "pick a point (double-click)"))
    if imgui.button("Connected components"):
        commands.components(state, ly, o.connectivity, o.mode, o.min_size, seed)


def draw_selection_panel(state, view) -> None:
    """The Selection panel on the selected layer (attribute and range taken from it when it changes).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    view : ViewRuntime
        The window's runtime.
    """
    ly = state.current
    if ly is None:
        imgui.text_disabled("select a layer in the Scene panel")
        return
    ds, o = ly.dataset, state.options.selection
    imgui.text(f"input: {ly.name}")
    names = _scalar_names(ds)
    if not names:
        imgui.text_disabled("this layer has no attributes to select on")
    else:
        if o.scalar not in names or o.for_uid != ly.uid:
            _take_attribute(o, ds, names[0], tolerance=True)
            o.for_uid = ly.uid
        changed, name = combo_value("attribute", o.scalar, names)
        if changed:
            _take_attribute(o, ds, name, tolerance=False)
        lo, hi = value_range(ds, o.scalar)
        speed = max(hi - lo, 1e-9) / 300
        imgui.text_disabled(f"range {lo:.4g} .. {hi:.4g}")
        _draw_points(state, ly, speed)
        if not isinstance(ds, PointCloud):
            _draw_cells(state, ly, speed)
    if isinstance(ds, (UnstructuredGrid, TriangleMesh)):
        _draw_components(state, ly)

"""Selection panel (Telea ch. 8 selection): points by a predicate on an attribute (>=, <=, range, approx)
or by gradient magnitude, cells by the one-vertex / all-vertex / cell-center criteria, and connected
components of a selection (all labelled, the largest, those above a size, or the one at the picked
point). Each runs as a background job on the selected layer; results are new layers."""
from __future__ import annotations

import numpy as np
from imgui_bundle import imgui

from ._util import attribute_range

from splatview.algorithms.core.datasets import ImageData, PointCloud, RectilinearGrid, TriangleMesh, UnstructuredGrid

CRITERIA = ["any", "all", "center"]
CRITERIA_LABELS = ["one vertex (any)", "all vertices", "cell center"]
OPS = [">=", "<=", "range", "approx"]
CONNECTIVITY = ["vertex", "edge", "face"]
MODES = ["all", "largest", "min_size", "seed"]


class _Opts:
    scalar = ""
    for_uid = -1
    op = 2
    value = 0.0
    lo = 0.0
    hi = 1.0
    tol = 0.0
    criterion = 0
    grad_min = 0.0
    connectivity = 0
    mode = 0
    min_size = 10


OPTS = _Opts()


def _scalar_names(ds) -> list[str]:
    return sorted(set(ds.point_data) | set(ds.cell_data))




def select_points_layer(state, layer, scalar: str, op: str, *, value=None, lo=None, hi=None, tol=None):
    from splatview.algorithms.extract import selection
    ds = layer.dataset
    desc = f"in [{lo:.4g}, {hi:.4g}]" if op == "range" else f"{'~' if op == 'approx' else op} {value:.4g}"

    def job(progress, cancel):
        return selection.select_points(ds, scalar, op, value, lo=lo, hi=hi, tol=tol, progress=progress, cancel=cancel)
    return state.run_job("select points", job, layer_name=f"{layer.name} points {scalar} {desc}")


def select_cells_layer(state, layer, scalar: str, lo, hi, criterion: str):
    from splatview.algorithms.extract import selection
    ds = layer.dataset

    def job(progress, cancel):
        return selection.select_cells(ds, scalar, lo, hi, criterion, progress=progress, cancel=cancel)
    return state.run_job("select cells", job,
                         layer_name=f"{layer.name} cells {scalar} in [{lo:.4g}, {hi:.4g}] ({criterion})")


def gradient_layer(state, layer, scalar: str, min_magnitude: float):
    from splatview.algorithms.extract import selection
    ds = layer.dataset

    def job(progress, cancel):
        return selection.select_by_gradient(ds, scalar, min_magnitude, progress=progress, cancel=cancel)
    return state.run_job("select by gradient", job, layer_name=f"{layer.name} |grad {scalar}| >= {min_magnitude:.4g}")


def components_layer(state, layer, connectivity: str = "vertex", mode: str = "all", min_size: int | None = None,
                     seed_point=None):
    from splatview.algorithms.extract import selection
    ds = layer.dataset
    kw = {}
    if mode == "min_size":
        kw["min_size"] = int(min_size)
    if mode == "seed":
        if seed_point is None:
            state.error("components: pick a point first (double-click or Ctrl+click in the view)")
            return None
        kw["seed_point"] = np.asarray(seed_point, np.float64)

    def job(progress, cancel):
        return selection.connected_components(ds, connectivity, mode, progress=progress, cancel=cancel, **kw)
    return state.run_job(f"components ({mode})", job, layer_name=f"{layer.name} components {mode}")


def draw_selection_panel(state) -> None:
    ly = state.current
    if ly is None:
        imgui.text_disabled("select a layer in the Scene panel")
        return
    ds = ly.dataset
    imgui.text(f"input: {ly.name}")
    names = _scalar_names(ds)
    if not names:
        imgui.text_disabled("this layer has no attributes to select on")
    else:
        if OPTS.scalar not in names or OPTS.for_uid != ly.uid:
            OPTS.scalar, OPTS.for_uid = names[0], ly.uid
            OPTS.lo, OPTS.hi = attribute_range(ds, OPTS.scalar)
            OPTS.value = 0.5 * (OPTS.lo + OPTS.hi)
            OPTS.tol = 0.01 * (OPTS.hi - OPTS.lo)
        cur = names.index(OPTS.scalar)
        changed, cur = imgui.combo("attribute", cur, names)
        if changed:
            OPTS.scalar = names[cur]
            OPTS.lo, OPTS.hi = attribute_range(ds, OPTS.scalar)
            OPTS.value = 0.5 * (OPTS.lo + OPTS.hi)
        lo, hi = attribute_range(ds, OPTS.scalar)
        speed = max(hi - lo, 1e-9) / 300
        imgui.text_disabled(f"range {lo:.4g} .. {hi:.4g}")

        imgui.separator_text("Points")
        _, OPTS.op = imgui.combo("predicate", OPTS.op, OPS)
        op = OPS[OPTS.op]
        if op == "range":
            _, OPTS.lo, OPTS.hi = imgui.drag_float_range2("range##pts", OPTS.lo, OPTS.hi, speed, 0.0, 0.0, "%.4g")
        else:
            _, OPTS.value = imgui.drag_float("value", OPTS.value, speed, 0.0, 0.0, "%.4g")
            if op == "approx":
                _, OPTS.tol = imgui.drag_float("tolerance", OPTS.tol, speed, 0.0, 0.0, "%.4g")
        if imgui.button("Select points"):
            if op == "range":
                select_points_layer(state, ly, OPTS.scalar, op, lo=OPTS.lo, hi=OPTS.hi)
            else:
                select_points_layer(state, ly, OPTS.scalar, op, value=OPTS.value,
                                    tol=OPTS.tol if op == "approx" else None)
        if isinstance(ds, (ImageData, RectilinearGrid)) and OPTS.scalar in ds.point_data:
            _, OPTS.grad_min = imgui.drag_float("min |gradient|", OPTS.grad_min, speed, 0.0, 0.0, "%.4g")
            if imgui.button("Select by gradient"):
                gradient_layer(state, ly, OPTS.scalar, OPTS.grad_min)

        if not isinstance(ds, PointCloud):
            imgui.separator_text("Cells (range above)")
            if op != "range":
                _, OPTS.lo, OPTS.hi = imgui.drag_float_range2("range##cells", OPTS.lo, OPTS.hi, speed, 0.0, 0.0, "%.4g")
            _, OPTS.criterion = imgui.combo("criterion", OPTS.criterion, CRITERIA_LABELS)
            if imgui.button("Select cells"):
                select_cells_layer(state, ly, OPTS.scalar, OPTS.lo, OPTS.hi, CRITERIA[OPTS.criterion])

    if isinstance(ds, (UnstructuredGrid, TriangleMesh)):
        imgui.separator_text("Connected components")
        _, OPTS.connectivity = imgui.combo("connectivity", OPTS.connectivity, CONNECTIVITY)
        _, OPTS.mode = imgui.combo("keep", OPTS.mode, MODES)
        mode = MODES[OPTS.mode]
        if mode == "min_size":
            _, OPTS.min_size = imgui.input_int("min size (cells)", OPTS.min_size)
            OPTS.min_size = max(1, OPTS.min_size)
        seed = state.pick["position"] if state.pick else None
        if mode == "seed":
            imgui.text_disabled("seed: " + (", ".join(f"{v:.4g}" for v in seed) if seed is not None
                                            else "pick a point (double-click)"))
        if imgui.button("Connected components"):
            components_layer(state, ly, CONNECTIVITY[OPTS.connectivity], mode, OPTS.min_size, seed)

"""Selection panel: threshold selection of points or cells on a scalar (algorithms.selection), and
connected components of a mesh or cell selection. Shown only when the selection module exists."""
from __future__ import annotations

import numpy as np
from imgui_bundle import imgui

CRITERIA = ["any", "all", "center"]


class _Opts:
    scalar = ""
    lo = 0.0
    hi = 1.0
    criterion = 0
    for_uid = -1


OPTS = _Opts()


def available() -> bool:
    try:
        from algorithms import selection
        return hasattr(selection, "select_points") and hasattr(selection, "select_cells")
    except Exception:  # noqa: BLE001
        return False


def _scalar_names(ds) -> list[str]:
    return sorted(set(ds.point_data) | set(ds.cell_data))


def _range_of(ds, name):
    a = np.asarray(ds.point_data.get(name, ds.cell_data.get(name)), np.float64)
    a = a[np.isfinite(a)]
    return (float(a.min()), float(a.max())) if a.size else (0.0, 1.0)


def select_layer(state, layer, scalar: str, lo: float, hi: float, cells: bool, criterion: str = "any"):
    from algorithms import selection
    ds = layer.dataset
    if cells:
        def job(progress, cancel):
            return selection.select_cells(ds, scalar, lo, hi, criterion, progress=progress, cancel=cancel)
        name = f"{layer.name} cells {scalar} in [{lo:.3g}, {hi:.3g}]"
    else:
        def job(progress, cancel):
            return selection.select_points(ds, scalar, "range", lo=lo, hi=hi, progress=progress, cancel=cancel)
        name = f"{layer.name} points {scalar} in [{lo:.3g}, {hi:.3g}]"
    return state.run_job("select " + ("cells" if cells else "points"), job, layer_name=name)


def components_layer(state, layer):
    from algorithms import selection
    ds = layer.dataset

    def job(progress, cancel):
        return selection.connected_components(ds, progress=progress, cancel=cancel)
    return state.run_job("components", job, layer_name=f"{layer.name} components")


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
            OPTS.lo, OPTS.hi = _range_of(ds, OPTS.scalar)
        cur = names.index(OPTS.scalar)
        changed, cur = imgui.combo("attribute", cur, names)
        if changed:
            OPTS.scalar = names[cur]
            OPTS.lo, OPTS.hi = _range_of(ds, OPTS.scalar)
        lo, hi = _range_of(ds, OPTS.scalar)
        speed = max(hi - lo, 1e-9) / 300
        _, OPTS.lo = imgui.drag_float("min", OPTS.lo, speed, 0.0, 0.0, "%.4g")
        _, OPTS.hi = imgui.drag_float("max", OPTS.hi, speed, 0.0, 0.0, "%.4g")
        if imgui.button("Select points"):
            select_layer(state, ly, OPTS.scalar, OPTS.lo, OPTS.hi, cells=False)
        imgui.same_line()
        _, OPTS.criterion = imgui.combo("##criterion", OPTS.criterion, CRITERIA)
        if imgui.button("Select cells"):
            select_layer(state, ly, OPTS.scalar, OPTS.lo, OPTS.hi, cells=True, criterion=CRITERIA[OPTS.criterion])
    if hasattr(__import__("algorithms.selection", fromlist=["x"]), "connected_components"):
        imgui.separator()
        if imgui.button("Connected components"):
            components_layer(state, ly)

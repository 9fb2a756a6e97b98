"""Scene panel: layers (visibility, rename, delete, duplicate, reorder, per-layer mode / color / scalar),
file open (portable file dialog, or a typed path), save a layer to any writable format."""
from __future__ import annotations

from pathlib import Path

from imgui_bundle import imgui

from splatview.algorithms.core.datasets import PointCloud
from ...scene import MODES, PALETTE

_MODE_ITEMS = ["(global)"] + list(MODES)


def open_file_dialog(state) -> None:
    from splatview.algorithms import io
    try:
        from imgui_bundle import portable_file_dialogs as pfd
        pats = " ".join("*" + e for e in io.readable_extensions())
        state.open_dialog = pfd.open_file("Open datasets", str(Path.cwd()), ["Datasets", pats, "All files", "*"],
                                          pfd.opt.multiselect)
    except Exception as exc:  # noqa: BLE001 - no dialog backend (zenity/kdialog) on this machine
        state.error(f"file dialog unavailable ({exc}): type a path in the Scene panel's path field")


def save_file_dialog(state, index: int) -> None:
    from splatview.algorithms import io
    try:
        from imgui_bundle import portable_file_dialogs as pfd
        ly = state.layers[index]
        pats = " ".join("*" + e for e in io.writable_extensions())
        default = str(Path.cwd() / (Path(ly.name).stem + (".ply" if ".ply" in io.writable_extensions() else "")))
        state.save_dialog = pfd.save_file("Save layer", default, ["Datasets", pats], pfd.opt.none)
        state.save_layer_uid = ly.uid          # not the index: layers may move while the dialog is open
    except Exception as exc:  # noqa: BLE001
        state.error(f"file dialog unavailable ({exc}): type a path in the Scene panel's path field")


def poll_dialogs(state) -> None:
    """Non-blocking: a dialog's result is read once it is ready."""
    if state.open_dialog is not None:
        try:
            if state.open_dialog.ready(0):
                files = list(state.open_dialog.result())
                state.open_dialog = None
                if files:
                    state.open_files(files)
        except Exception as exc:  # noqa: BLE001
            state.open_dialog = None
            state.error(f"open dialog failed: {exc}")
    if state.save_dialog is not None:
        try:
            if state.save_dialog.ready(0):
                path = state.save_dialog.result()
                state.save_dialog = None
                if path:
                    idx = next((i for i, x in enumerate(state.layers) if x.uid == state.save_layer_uid), None)
                    if idx is None:
                        state.error("save: the layer was deleted while the dialog was open")
                    else:
                        state.save_layer(idx, path)
        except Exception as exc:  # noqa: BLE001
            state.save_dialog = None
            state.error(f"save dialog failed: {exc}")


def draw_path_field(state) -> None:
    """A typed path, for machines without a file-dialog backend: open it, or save the selected layer to
    it (the format follows the extension)."""
    imgui.set_next_item_width(-150)
    _, state.path_text = imgui.input_text("##path", state.path_text)
    imgui.same_line()
    if imgui.button("Open path"):
        paths = [p for p in state.path_text.split(";") if p.strip()]
        missing = [p for p in paths if not Path(p.strip()).expanduser().exists()]
        if missing:
            state.error(f"open: no such file: {missing[0]}")
        elif paths:
            state.open_files([str(Path(p.strip()).expanduser()) for p in paths])
    imgui.same_line()
    if imgui.button("Save to path") and state.path_text.strip():
        if state.current is None:
            state.error("save: select a layer first")
        else:
            state.save_layer(state.selected, str(Path(state.path_text.strip()).expanduser()))


def _attribute_names(ds) -> list[str]:
    return sorted(set(ds.point_data) | set(ds.cell_data))


def draw_scene_panel(state) -> None:
    if imgui.button("Open..."):
        open_file_dialog(state)
    imgui.same_line()
    if imgui.button("Fit view"):
        state.fit_view()
    imgui.same_line()
    imgui.text_disabled(f"{len(state.layers)} layers")
    draw_path_field(state)
    imgui.separator()
    remove = dup = None
    for i, ly in enumerate(state.layers):
        imgui.push_id(str(ly.uid))
        _, ly.visible = imgui.checkbox("##visible", ly.visible)
        if imgui.is_item_hovered():
            imgui.set_tooltip("visible")
        imgui.same_line()
        ds = ly.dataset
        label = f"{ly.name}  [{type(ds).__name__}, {ds.n_points:,} pts]"
        if imgui.selectable(label, state.selected == i)[0]:
            state.selected = i
        imgui.pop_id()
    ly = state.current
    if ly is not None:
        imgui.separator()
        i = state.selected
        imgui.push_id(f"sel{ly.uid}")
        changed, name = imgui.input_text("name", ly.name)
        if changed and name.strip():
            ly.name = name
            if state.pick and state.pick.get("uid") == ly.uid:
                state.pick["layer"] = name
        cur = _MODE_ITEMS.index(ly.mode) if ly.mode in MODES else 0
        changed, cur = imgui.combo("layer mode", cur, _MODE_ITEMS)
        if changed:
            ly.mode = None if cur == 0 else _MODE_ITEMS[cur]
            ly.as_spheres = ly.mode == "sphere" and isinstance(ly.dataset, PointCloud) and ly.dataset.radii is not None
        uniform = ly.color is not None
        changed, uniform = imgui.checkbox("uniform color", uniform)
        if changed:
            # start from the color the layer is drawn in now (the renderer's default is by list position)
            ly.color = tuple(PALETTE[state.layers.index(ly) % len(PALETTE)]) if uniform else None
        if ly.color is not None:
            imgui.same_line()
            changed, col = imgui.color_edit3("##layercolor", list(ly.color), imgui.ColorEditFlags_.no_inputs)
            if changed:
                ly.color = tuple(col)
        names = ["(global)"] + _attribute_names(ly.dataset)
        cur = names.index(ly.scalar) if ly.scalar in names else 0
        changed, cur = imgui.combo("layer scalar", cur, names)
        if changed:
            ly.scalar = None if cur == 0 else names[cur]
        n_t = getattr(ly.dataset, "n_times", 0)
        if n_t > 1:
            _, ly.time_index = imgui.slider_int("time step", ly.time_index, 0, n_t - 1)
        if imgui.button("Duplicate"):
            dup = i
        imgui.same_line()
        if imgui.button("Delete"):
            remove = i
        imgui.same_line()
        if imgui.button("Save as..."):
            save_file_dialog(state, i)
        imgui.same_line()
        if imgui.arrow_button("##up", imgui.Dir.up):
            state.move_layer(i, -1)
        imgui.same_line()
        if imgui.arrow_button("##down", imgui.Dir.down):
            state.move_layer(i, +1)
        b = state.dataset_bounds(ly.dataset)
        imgui.text_disabled(f"bounds {b[0].round(3).tolist()}\n       {b[1].round(3).tolist()}")
        imgui.pop_id()
    if dup is not None:
        state.duplicate_layer(dup)
    if remove is not None:
        state.delete_layer(remove)
    if state.pick:
        imgui.separator()
        p = state.pick
        imgui.text(f"picked: {p['layer']} #{p['index']}")
        imgui.text(f"  at {[round(v, 4) for v in p['position']]}")
        for k, v in p["attributes"].items():
            imgui.text(f"  {k}: {v}")

"""Scene panel: layers (visibility, rename, delete, duplicate, reorder, per-layer mode / color / scalar),
file open (portable file dialog, or a typed path), save a layer to any writable format."""
from __future__ import annotations

from imgui_bundle import imgui

from ...scene import MODES
from .. import commands
from ..dialogs import open_file_dialog, save_file_dialog
from ._util import combo_value


def draw_path_field(state) -> None:
    """A typed path, for machines without a file-dialog backend: open it, or save the selected layer to
    it (the format follows the extension).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    """
    imgui.set_next_item_width(-150)
    _, state.path_text = imgui.input_text("##path", state.path_text)
    imgui.same_line()
    if imgui.button("Open path"):
        commands.open_typed_paths(state, state.path_text)
    imgui.same_line()
    if imgui.button("Save to path") and state.path_text.strip():
        if state.current is None:
            state.error("save: select a layer first")
        else:
            commands.save_layer(state, state.selected, state.path_text.strip())


def _attribute_names(ds) -> list[str]:
    return sorted(set(ds.point_data) | set(ds.cell_data))


def _draw_layer_list(state) -> None:
    for i, ly in enumerate(state.layers):
        imgui.push_id(str(ly.uid))
        _, ly.visible = imgui.checkbox("##visible", ly.visible)
        if imgui.is_item_hovered():
            imgui.set_tooltip("visible")
        imgui.same_line()
        ds = ly.dataset
        if imgui.selectable(f"{ly.name}  [{type(ds).__name__}, {ds.n_points:,} pts]", state.selected == i)[0]:
            state.selected = i
        imgui.pop_id()


def _draw_display_options(state, ly) -> None:
    changed, name = imgui.input_text("name", ly.name)
    if changed:
        state.rename_layer(ly, name)
    changed, mode = combo_value("layer mode", ly.mode, (None,) + tuple(MODES), ("(global)",) + tuple(MODES))
    if changed:
        commands.set_layer_mode(state, ly, mode)
    changed, uniform = imgui.checkbox("uniform color", ly.color is not None)
    if changed:
        commands.set_uniform_color(state, ly, uniform)
    if ly.color is not None:
        imgui.same_line()
        changed, col = imgui.color_edit3("##layercolor", list(ly.color), imgui.ColorEditFlags_.no_inputs)
        if changed:
            ly.color = tuple(col)
    names = [None] + _attribute_names(ly.dataset)
    _, ly.scalar = combo_value("layer scalar", ly.scalar if ly.scalar in names else None, names,
                               ["(global)"] + names[1:])
    n_t = getattr(ly.dataset, "n_times", 0)
    if n_t > 1:
        _, ly.time_index = imgui.slider_int("time step", ly.time_index, 0, n_t - 1)


def _draw_layer_actions(state, view, i: int):
    """Duplicate / Delete / Save as / move buttons of layer ``i``; returns the deferred action or None."""
    action = None
    if imgui.button("Duplicate"):
        action = "duplicate"
    imgui.same_line()
    if imgui.button("Delete"):
        action = "delete"
    imgui.same_line()
    if imgui.button("Save as..."):
        save_file_dialog(state, view, i)
    imgui.same_line()
    if imgui.arrow_button("##up", imgui.Dir.up):
        state.move_layer(i, -1)
    imgui.same_line()
    if imgui.arrow_button("##down", imgui.Dir.down):
        state.move_layer(i, +1)
    return action


def _draw_pick(state) -> None:
    p = state.pick
    imgui.separator()
    imgui.text(f"picked: {p['layer']} #{p['index']}")
    imgui.text(f"  at {[round(v, 4) for v in p['position']]}")
    for k, v in p["attributes"].items():
        imgui.text(f"  {k}: {v}")


def draw_scene_panel(state, view) -> None:
    """The Scene panel: open, fit, the path field, the layer list, the selected layer's options.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    view : ViewRuntime
        The window's runtime.
    """
    if imgui.button("Open..."):
        open_file_dialog(state, view)
    imgui.same_line()
    if imgui.button("Fit view"):
        commands.fit_view(state)
    imgui.same_line()
    imgui.text_disabled(f"{len(state.layers)} layers")
    draw_path_field(state)
    imgui.separator()
    _draw_layer_list(state)
    ly, i, action = state.current, state.selected, None
    if ly is not None:
        imgui.separator()
        imgui.push_id(f"sel{ly.uid}")
        _draw_display_options(state, ly)
        action = _draw_layer_actions(state, view, i)
        b = ly.dataset.bounds
        imgui.text_disabled(f"bounds {b[0].round(3).tolist()}\n       {b[1].round(3).tolist()}")
        imgui.pop_id()
    if action == "duplicate":
        commands.duplicate_layer(state, i)
    elif action == "delete":
        state.delete_layer(i)
    if state.pick:
        _draw_pick(state)

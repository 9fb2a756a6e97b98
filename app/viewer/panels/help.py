"""Help panel (shortcuts, GL info) and the Log panel (messages, errors, job history)."""
from __future__ import annotations

from imgui_bundle import imgui

from .. import commands
from ..input import SHORTCUTS

RED = (1.0, 0.45, 0.4, 1.0)


def draw_help_panel(state, view) -> None:
    """The Help panel: shortcuts, standard views, GL info.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    view : ViewRuntime
        The window's runtime.
    """
    imgui.text("Mouse and keys (over the scene)")
    if imgui.begin_table("shortcuts", 2, imgui.TableFlags_.row_bg | imgui.TableFlags_.borders_inner_v):
        for key, what in SHORTCUTS:
            imgui.table_next_row()
            imgui.table_next_column()
            imgui.text(key)
            imgui.table_next_column()
            imgui.text_wrapped(what)
        imgui.end_table()
    imgui.separator()
    imgui.text("Views")
    for i, axis in enumerate(("+x", "-x", "+y", "-y", "+z", "-z")):
        if i:
            imgui.same_line()
        if imgui.button(axis.upper() + "##view"):
            commands.standard_view(state, axis)
    cam = state.camera
    if cam is not None and imgui.button("Orthographic" if not cam.ortho else "Perspective"):
        commands.toggle_ortho(state)
    imgui.separator()
    imgui.text_wrapped(f"GL: {view.gl_renderer}")


def draw_log_panel(state, view) -> None:
    """The Log panel: messages, newest first.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    view : ViewRuntime
        The window's runtime.
    """
    if imgui.small_button("Clear"):
        state.messages.clear()
    for _, level, text in reversed(state.messages[-100:]):
        if level == "error":
            imgui.text_colored(imgui.ImVec4(*RED), text)
        else:
            imgui.text_wrapped(text)

"""Help panel (shortcuts, GL info) and the Log panel (messages, errors, job history)."""
from __future__ import annotations

from imgui_bundle import imgui

from ..input import SHORTCUTS

RED = imgui.ImVec4(1.0, 0.45, 0.4, 1.0)


def draw_help_panel(state) -> None:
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
            state.standard_view(axis)
    cam = state.camera
    if cam is not None and imgui.button("Orthographic" if not cam.ortho else "Perspective"):
        state.toggle_ortho()
    imgui.separator()
    imgui.text_wrapped(f"GL: {state.gl_renderer}")


def draw_log_panel(state) -> None:
    if imgui.small_button("Clear"):
        state.messages.clear()
    for _, level, text in reversed(state.messages[-100:]):
        if level == "error":
            imgui.text_colored(RED, text)
        else:
            imgui.text_wrapped(text)

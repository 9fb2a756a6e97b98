"""The status bar: frame time, splat / triangle counts, GL renderer, the running job (progress + Cancel),
the latest message."""
from __future__ import annotations

from imgui_bundle import imgui

RED = (1.0, 0.45, 0.4, 1.0)


def draw_status_bar(state, view) -> None:
    """The status bar: timings, counts, GL renderer, the running job with Cancel, the last message.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    view : ViewRuntime
        The window's runtime.
    """
    st = view.renderer.last_stats if view.renderer is not None else {}
    imgui.text(f"{view.frame_ms:5.1f} ms/frame (render {view.render_ms:5.1f} ms) | "
               f"{st.get('splats', 0):,} splats | {st.get('triangles', 0):,} triangles | "
               f"{view.gl_renderer.split('|')[0].strip()[:32]}")
    running = state.jobs.running
    if running:
        job = running[0]
        imgui.same_line()
        imgui.text(f"| {job.name}" + (f" (+{len(running) - 1})" if len(running) > 1 else ""))
        imgui.same_line()
        imgui.progress_bar(job.fraction, imgui.ImVec2(140, 0), f"{job.fraction:.0%} {job.message[:18]}")
        imgui.same_line()
        if job.cancel_token.cancelled:
            imgui.text_disabled("cancelling...")
        elif imgui.small_button("Cancel"):
            job.cancel()
            state.log(f"cancel requested {job.name!r}")
    elif state.messages:
        _, level, text = state.messages[-1]
        imgui.same_line()
        if level == "error":
            imgui.text_colored(imgui.ImVec4(*RED), "| " + text[:100])
        else:
            imgui.text_disabled("| " + text[:100])

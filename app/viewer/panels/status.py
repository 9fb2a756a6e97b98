"""The status bar: frame time, splat / triangle counts, GL renderer, the running job (progress + Cancel),
the latest message."""
from __future__ import annotations

from imgui_bundle import imgui

RED = imgui.ImVec4(1.0, 0.45, 0.4, 1.0)


def draw_status_bar(state) -> None:
    st = state.renderer.last_stats if state.renderer is not None else {}
    imgui.text(f"{state.frame_ms:5.1f} ms/frame (render {state.render_ms:5.1f} ms) | "
               f"{st.get('splats', 0):,} splats | {st.get('triangles', 0):,} triangles | "
               f"{state.gl_renderer.split('|')[0].strip()[:32]}")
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
            imgui.text_colored(RED, "| " + text[:100])
        else:
            imgui.text_disabled("| " + text[:100])

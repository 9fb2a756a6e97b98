"""Camera path panel: record keyframes from the view, edit times, delete, reorder, play back on a fake
clock (t += 1/fps per drawn frame: deterministic), save/load nerfstudio camera_path.json, orbit paths.
What the buttons do is in commands.py (record_keyframe, generate_orbit, advance_playback, ...)."""
from __future__ import annotations

from imgui_bundle import imgui

from .. import commands


def _draw_play_row(state) -> None:
    ps = state.path
    has_path = bool(ps.keyframes) or ps.explicit is not None
    if imgui.button("Pause" if ps.playing else "Play") and has_path:
        ps.toggle_play()
    imgui.same_line()
    if imgui.button("Stop"):
        commands.stop_playback(state)
    dur = max(ps.duration, 1e-3)
    changed, t = imgui.slider_float("time", ps.t, 0.0, dur, "%.2f s")
    if changed and has_path:
        commands.seek_path(state, t)


def _draw_file_row(state) -> None:
    ps = state.path
    _, ps.file = imgui.input_text("file", ps.file)
    if imgui.button("Save path"):
        commands.save_path(state)
    imgui.same_line()
    if imgui.button("Load path"):
        commands.load_path(state)


def _draw_settings(state) -> None:
    ps = state.path
    _, ps.step = imgui.drag_float("key spacing (s)", ps.step, 0.05, 0.05, 60.0, "%.2f")
    changed, fps = imgui.drag_float("fps", ps.fps, 0.5, 1.0, 240.0, "%.1f")
    if changed:
        ps.fps = max(1.0, fps)
    _, ps.orbit_frames = imgui.drag_int("orbit frames", ps.orbit_frames, 1, 2, 10000)
    _, ps.loop = imgui.checkbox("loop", ps.loop)


def _draw_key_row(state, i: int, key):
    """One keyframe: time, view, set, up/down, delete. Returns ('swap', (i, j)), ('remove', i) or None."""
    n = len(state.path.keyframes)
    action = None
    imgui.push_id(f"key{id(key)}")          # by identity: rows re-sort while a time is dragged
    imgui.set_next_item_width(90)
    changed, t = imgui.drag_float("##t", key.t, 0.02, 0.0, 1e6, "t=%.2f")
    if changed:
        commands.set_keyframe_time(state, key, t)
    imgui.same_line()
    if imgui.small_button("view"):
        commands.view_keyframe(state, key)
    imgui.same_line()
    if imgui.small_button("set"):
        commands.set_keyframe_view(state, key)
    imgui.same_line()
    if imgui.arrow_button("##up", imgui.Dir.up) and i > 0:
        action = ("swap", (i - 1, i))
    imgui.same_line()
    if imgui.arrow_button("##dn", imgui.Dir.down) and i + 1 < n:
        action = ("swap", (i, i + 1))
    imgui.same_line()
    if imgui.small_button("x"):
        action = ("remove", i)
    imgui.pop_id()
    return action


def draw_camera_path_panel(state, view) -> None:
    """The Camera path panel: record, orbit, clear, play, save/load, settings and the key rows.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    view : ViewRuntime
        The window's runtime.
    """
    ps = state.path
    if imgui.button("Record keyframe"):
        commands.record_keyframe(state)
    imgui.same_line()
    if imgui.button("Orbit path"):
        commands.generate_orbit(state)
    imgui.same_line()
    if imgui.button("Clear"):
        commands.clear_path(state)
    _draw_play_row(state)
    _draw_file_row(state)
    _draw_settings(state)
    imgui.separator()
    actions = [_draw_key_row(state, i, k) for i, k in enumerate(list(ps.keyframes))]
    for act in actions:
        if act is not None and act[0] == "swap":
            commands.swap_keyframes(state, *act[1])
        elif act is not None:
            commands.remove_keyframe(state, act[1])
    ps.keyframes.sort(key=lambda q: q.t)
    if ps.explicit is not None and not ps.keyframes:
        imgui.text(f"loaded path: {ps.explicit.frame_count} frames at {ps.explicit.fps:g} fps")

"""Camera path panel: record keyframes from the view, edit times, delete, reorder, play back on a fake
clock (t += 1/fps per drawn frame: deterministic), save/load nerfstudio camera_path.json, orbit paths."""
from __future__ import annotations

import numpy as np
from imgui_bundle import imgui

from ...camera_path import Keyframe, orbit_path, read_camera_path, write_camera_path


def record_keyframe(state) -> Keyframe | None:
    cam = state.camera
    if cam is None:
        return None
    ps = state.path
    ps.explicit = None
    t = 0.0 if not ps.keyframes else max(k.t for k in ps.keyframes) + ps.step
    key = Keyframe(t, cam.position.copy(), cam.target.copy(), cam.true_up.copy(), cam.fov_y)
    ps.keyframes.append(key)
    state.info(f"keyframe {len(ps.keyframes)} at t={t:.2f}s")
    return key


def _sorted_ok(keys) -> bool:
    ts = [k.t for k in keys]
    return all(b > a for a, b in zip(ts, ts[1:]))


def advance_playback(state) -> None:
    """Called once per frame before rendering: move the fake clock and set the camera."""
    ps = state.path
    if not ps.playing:
        return
    try:
        path = ps.path(state.viewport[2:])
        if path.frame_count == 0:
            ps.playing = False
            return
        if path.keyframes:
            cam = path.camera_at_time(ps.t)
        else:
            i = int(round(ps.t * path.fps))
            cam = path.camera_at(i % path.frame_count if ps.loop else min(i, path.frame_count - 1))
    except ValueError as exc:
        ps.playing = False
        state.error(f"camera path: {exc}")
        return
    cam.ortho = False
    _keep_world_up(state, cam)
    state.camera = cam
    ps.t += 1.0 / ps.fps
    if ps.t > ps.duration + 1e-9 and not ps.loop:   # a looping path wraps inside the interpolation
        ps.t = ps.duration
        ps.playing = False


def _keep_world_up(state, cam) -> None:
    """A camera from the path turns about the scene's up axis afterwards, as the one it replaces did."""
    if state.camera is not None:
        cam.world_up = state.camera.world_up.copy()


def generate_orbit(state) -> None:
    ps = state.path
    b = state.bounds()
    n_keys = 12
    seconds = ps.orbit_frames / ps.fps
    cp = orbit_path(b, frames=n_keys, fps=ps.fps, fov=state.camera.fov_y if state.camera else 45.0,
                    up=state.up_axis)
    center = (b[0] + b[1]) / 2
    keys = []
    for i, (c2w, fov, _) in enumerate(cp.cameras):
        pos = np.asarray(c2w)[:3, 3]
        keys.append(Keyframe(i * seconds / n_keys, pos, center, np.asarray(c2w)[:3, 1], fov))
    ps.keyframes, ps.explicit, ps.loop, ps.t = keys, None, True, 0.0
    ps.seconds = None
    state.info(f"orbit path: {n_keys} keys, {seconds:.1f} s")


def _draw_play_row(state) -> None:
    ps = state.path
    has_path = bool(ps.keyframes) or ps.explicit is not None
    if imgui.button("Pause" if ps.playing else "Play") and has_path:
        ps.toggle_play()
    imgui.same_line()
    if imgui.button("Stop"):
        ps.playing, ps.t = False, 0.0
    dur = max(ps.duration, 1e-3)
    changed, t = imgui.slider_float("time", ps.t, 0.0, dur, "%.2f s")
    if changed and has_path:
        ps.t = t
        try:
            path = ps.path(state.viewport[2:])
            state.camera = path.camera_at_time(t) if path.keyframes else \
                path.camera_at(min(int(round(t * path.fps)), path.frame_count - 1))
        except ValueError as exc:
            state.error(f"camera path: {exc}")


def _draw_file_row(state) -> None:
    ps = state.path
    _, ps.file = imgui.input_text("file", ps.file)
    if imgui.button("Save path"):
        if not ps.keyframes and ps.explicit is None:
            state.error("save path: no keyframes yet (Record keyframe or Orbit path first)")
            return
        try:
            out = write_camera_path(ps.file, ps.path(state.viewport[2:]))
            state.info(f"camera path saved: {out}")
        except (ValueError, OSError) as exc:
            state.error(f"save path: {exc}")
    imgui.same_line()
    if imgui.button("Load path"):
        try:
            cp = read_camera_path(ps.file)
            ps.fps = cp.fps
            ps.loop = cp.loop
            ps.seconds = cp.seconds if cp.seconds_given else None
            ps.render_size = (cp.render_width, cp.render_height)
            keys = cp.extra.get("splatview_keyframes") if isinstance(cp.extra, dict) else None
            if cp.keyframes:
                ps.keyframes, ps.explicit = list(cp.keyframes), None
            else:
                ps.keyframes, ps.explicit = [], cp
            ps.t = 0.0
            state.info(f"camera path loaded: {cp.frame_count} frames" + (" (keyframes)" if keys else ""))
        except (ValueError, OSError) as exc:
            state.error(f"load path: {exc}")


def draw_camera_path_panel(state) -> None:
    ps = state.path
    if imgui.button("Record keyframe"):
        record_keyframe(state)
    imgui.same_line()
    if imgui.button("Orbit path"):
        generate_orbit(state)
    imgui.same_line()
    if imgui.button("Clear"):
        ps.keyframes.clear()
        ps.explicit = None
        ps.playing = False
        ps.seconds = ps.render_size = None
    _draw_play_row(state)
    _draw_file_row(state)
    _, ps.step = imgui.drag_float("key spacing (s)", ps.step, 0.05, 0.05, 60.0, "%.2f")
    changed, fps = imgui.drag_float("fps", ps.fps, 0.5, 1.0, 240.0, "%.1f")
    if changed:
        ps.fps = max(1.0, fps)
    _, ps.orbit_frames = imgui.drag_int("orbit frames", ps.orbit_frames, 1, 2, 10000)
    _, ps.loop = imgui.checkbox("loop", ps.loop)
    imgui.separator()
    remove = swap = None
    for i, k in enumerate(ps.keyframes):
        imgui.push_id(f"key{id(k)}")          # by identity: rows re-sort while a time is dragged
        imgui.set_next_item_width(90)
        changed, t = imgui.drag_float("##t", k.t, 0.02, 0.0, 1e6, "t=%.2f")
        if changed:
            old = k.t
            k.t = max(0.0, t)
            if not _sorted_ok(sorted(ps.keyframes, key=lambda q: q.t)) or len({q.t for q in ps.keyframes}) < len(ps.keyframes):
                k.t = old
        imgui.same_line()
        if imgui.small_button("view"):
            from ...camera import Camera
            cam = Camera(position=k.position, target=k.look_at, up=k.up, fov_y=k.fov)
            _keep_world_up(state, cam)
            state.camera = cam
        imgui.same_line()
        if imgui.small_button("set"):
            cam = state.camera
            k.position, k.look_at, k.up, k.fov = cam.position.copy(), cam.target.copy(), cam.true_up.copy(), cam.fov_y
        imgui.same_line()
        if imgui.arrow_button("##up", imgui.Dir.up) and i > 0:
            swap = (i - 1, i)
        imgui.same_line()
        if imgui.arrow_button("##dn", imgui.Dir.down) and i + 1 < len(ps.keyframes):
            swap = (i, i + 1)
        imgui.same_line()
        if imgui.small_button("x"):
            remove = i
        imgui.pop_id()
    if swap is not None:      # reorder: the two keys exchange their views, the time slots stay
        a, b = ps.keyframes[swap[0]], ps.keyframes[swap[1]]
        a.t, b.t = b.t, a.t
        ps.keyframes[swap[0]], ps.keyframes[swap[1]] = b, a
    if remove is not None:
        ps.keyframes.pop(remove)
    ps.keyframes.sort(key=lambda q: q.t)
    if ps.explicit is not None and not ps.keyframes:
        imgui.text(f"loaded path: {ps.explicit.frame_count} frames at {ps.explicit.fps:g} fps")

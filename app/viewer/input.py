"""Mouse and keyboard navigation of the scene (called once per frame from the GUI callback).

Left drag: orbit around the pivot · middle drag or Shift+left drag: pan · wheel: zoom toward the point
under the cursor · double-click or Ctrl+click: pick a point (sets the pivot, shows its attributes) ·
F: fit · 1..6: views along +X −X +Y −Y +Z −Z · O: perspective/orthographic · P or F12: screenshot ·
Space: play/pause the camera path. Nothing happens while imgui wants the mouse or keyboard.
"""
from __future__ import annotations

import time

import numpy as np
from imgui_bundle import imgui

from . import commands, picking

ORBIT_DEG_PER_PX = 0.4
ZOOM_STEP = 1.15

SHORTCUTS = (
    ("Left drag", "orbit around the pivot (turntable or arcball: Camera menu)"),
    ("Middle drag / Shift+left drag", "pan"),
    ("Wheel", "zoom toward the point under the cursor"),
    ("Double-click / Ctrl+click", "pick a point: pivot + its attributes"),
    ("Right drag", "move the cutting plane along its normal (Cutting panel, plane)"),
    ("F", "fit the scene in view"),
    ("R", "reset the view"),
    ("1 2 3 4 5 6", "look along +X -X +Y -Y +Z -Z"),
    ("O", "perspective / orthographic"),
    ("P or F12", "screenshot (PNG in the current folder)"),
    ("Space", "play / pause the camera path"),
    ("K", "record a camera keyframe"),
)

_VIEW_KEYS = ((imgui.Key._1, "+x"), (imgui.Key._2, "-x"), (imgui.Key._3, "+y"), (imgui.Key._4, "-y"),
              (imgui.Key._5, "+z"), (imgui.Key._6, "-z"))


def move_plane(state, dx: float, dy: float) -> None:
    """Move the plane widget along its normal by the mouse motion projected on the normal's screen
    direction (vertical motion when the normal points at the viewer).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    dx, dy : float
        Mouse motion in framebuffer pixels.
    """
    cam, w = state.camera, state.plane_widget
    wpp = cam.world_per_pixel(max(state.viewport[3], 1))
    n_eye = cam.rotation().T @ w.normal               # camera axes: x right, y up
    nxy = np.array([n_eye[0], n_eye[1]])
    ln = np.linalg.norm(nxy)
    along = (dx * nxy[0] - dy * nxy[1]) / ln if ln > 0.2 else -dy
    w.move(along * wpp)


class Navigator:
    def __init__(self):
        self.drag: str | None = None
        self.drag_button = 0
        self._last_click = (-1e9, -100, 0.0, 0.0)   # time, frame, x, y

    def _double_click(self, view, fx, fy) -> bool:
        """A second left click close in time (or, on slow software GL, within a few frames) and place."""
        now = time.monotonic()
        t, f, x, y = self._last_click
        self._last_click = (now, view.frame_index, fx, fy)
        near = abs(fx - x) < 6 and abs(fy - y) < 6
        if near and (now - t < imgui.get_io().mouse_double_click_time or view.frame_index - f <= 3):
            self._last_click = (-1e9, -100, 0.0, 0.0)
            return True
        return False

    def _in_viewport(self, state, fx, fy) -> bool:
        x, y, w, h = state.viewport
        return x <= fx < x + w and y <= fy < y + h

    def handle(self, state, view) -> None:
        """Mouse and keys of this frame over the scene: navigation, picking, the plane widget, shortcuts.

        Parameters
        ----------
        state : AppState
            The viewer's model.
        view : ViewRuntime
            The window's runtime.
        """
        if state.camera is None:
            return
        io = imgui.get_io()
        s = view.fb_scale
        fx, fy = io.mouse_pos.x * s, io.mouse_pos.y * s
        vx, vy = state.viewport[0], state.viewport[1]
        lx, ly = fx - vx, fy - vy                        # pixel in the scene frame
        cam = state.camera
        if not io.want_capture_mouse and self._in_viewport(state, fx, fy):
            clicked = imgui.is_mouse_clicked(0)
            double = clicked and self._double_click(view, fx, fy)
            if double or (clicked and io.key_ctrl):
                info = picking.pick(state, view, lx, ly)
                if info is not None:
                    commands.set_pivot(state, info["position"])
                    state.info(f"picked {info['layer']} #{info['index']}")
                self.drag = None
            elif clicked:
                self.drag, self.drag_button = ("pan" if io.key_shift else "orbit"), 0
            elif imgui.is_mouse_clicked(2):
                self.drag, self.drag_button = "pan", 2
            elif imgui.is_mouse_clicked(1) and state.plane_widget.enabled \
                    and view.frame_index - state.plane_widget.shown_frame <= 2:
                self.drag, self.drag_button = "plane", 1
            wheel = io.mouse_wheel
            if wheel:
                toward = picking.world_at(view.frame, lx, ly, fallback_point=cam.target)
                cam.zoom(ZOOM_STEP ** float(wheel), toward=toward)
        if self.drag is not None:
            if not imgui.is_mouse_down(self.drag_button):
                self.drag = None
            else:
                dx, dy = io.mouse_delta.x * s, io.mouse_delta.y * s
                if dx or dy:
                    if self.drag == "orbit" and state.orbit_style == "arcball":
                        vw, vh = max(state.viewport[2], 1), max(state.viewport[3], 1)
                        half = 0.5 * min(vw, vh)
                        def ndc(px, py):
                            return ((px - vx - vw / 2) / half, -(py - vy - vh / 2) / half)
                        cam.arcball(ndc(fx - dx, fy - dy), ndc(fx, fy))
                    elif self.drag == "orbit":
                        cam.orbit(-dx * ORBIT_DEG_PER_PX, dy * ORBIT_DEG_PER_PX)
                    elif self.drag == "plane":
                        move_plane(state, dx, dy)
                    else:
                        wpp = cam.world_per_pixel(max(state.viewport[3], 1))
                        cam.pan(-dx * wpp, dy * wpp)
        if not io.want_capture_keyboard:
            _shortcuts(state)


def _shortcuts(state) -> None:
    if imgui.is_key_pressed(imgui.Key.f, False):
        commands.fit_view(state)
    if imgui.is_key_pressed(imgui.Key.r, False):
        commands.reset_view(state)
    if imgui.is_key_pressed(imgui.Key.o, False):
        commands.toggle_ortho(state)
    for key, axis in _VIEW_KEYS:
        if imgui.is_key_pressed(key, False):
            commands.standard_view(state, axis)
    if imgui.is_key_pressed(imgui.Key.p, False) or imgui.is_key_pressed(imgui.Key.f12, False):
        commands.request_screenshot(state)
    if imgui.is_key_pressed(imgui.Key.space, False):
        state.path.toggle_play()
    if imgui.is_key_pressed(imgui.Key.k, False):
        commands.record_keyframe(state)

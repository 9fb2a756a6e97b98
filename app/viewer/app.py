"""The runner: an imgui-bundle hello_imgui window (GLFW + OpenGL 3.3) with a moderngl context attached in
``post_init``. Each frame: the GUI callback handles input, polls jobs and dialogs and notes the scene area
(the dock space's central node); ``custom_background`` renders the layers with :class:`Renderer` into its
offscreen framebuffer at the scene area's pixel size and draws that texture into the window; imgui then draws
the docked panels over it; ``before_swap`` reads the finished window (scene + panels) for screenshots.

:class:`ViewerApp` holds the model (:class:`AppState`) and the window's runtime (:class:`ViewRuntime`: GL
handles, dialogs, caches); panels get both, commands (commands.py) only the model."""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..scene import RenderSettings
from . import commands
from .dialogs import open_file_dialog, poll_dialogs, save_file_dialog
from .input import Navigator
from .runtime import ViewRuntime
from .state import AppState

if TYPE_CHECKING:
    from imgui_bundle import hello_imgui

__all__ = ["ViewerApp", "run_viewer"]

_BLIT_VS = """#version 330
in vec2 in_pos; out vec2 v_uv;
void main() { v_uv = in_pos * 0.5 + 0.5; gl_Position = vec4(in_pos, 0.0, 1.0); }"""
_BLIT_FS = """#version 330
uniform sampler2D tex; in vec2 v_uv; out vec4 color;
void main() { color = vec4(texture(tex, v_uv).rgb, 1.0); }"""


def guarded_panel(label: str, fn, state, view):
    """A panel function that never takes the viewer down: an exception is shown in the log (once per
    message) and imgui's begin/end stack is restored to where the panel started."""
    from imgui_bundle import imgui

    def draw():
        rec = imgui.internal.ErrorRecoveryState()
        imgui.internal.error_recovery_store_state(rec)
        try:
            fn(state, view)
        except Exception as exc:  # noqa: BLE001 - a panel bug must not close the app
            imgui.internal.error_recovery_try_to_recover_state(rec)
            msg = f"{label} panel: {type(exc).__name__}: {str(exc).strip().splitlines()[0] if str(exc).strip() else ''}"
            if not state.messages or state.messages[-1][2] != msg:
                state.error(msg)
            imgui.text_colored(imgui.ImVec4(1, 0.4, 0.4, 1), "panel error (see Log)")
    return draw


def save_png(path, img: np.ndarray) -> Path:
    from PIL import Image

    from splatview.algorithms.io import atomic_write
    path = Path(path)
    if path.parent and not path.parent.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path) as f:
        Image.fromarray(img).save(f, format="PNG")
    return path


class ViewerApp:
    def __init__(self, state: AppState, size=(1280, 800), screenshot: str | None = None, frames: int = 10,
                 scenario: str | None = None, scenario_args: dict | None = None, log_path: str | None = None,
                 title: str = "splatview"):
        self.state = state
        self.view = ViewRuntime()
        self.size = (int(size[0]), int(size[1]))
        self.screenshot = screenshot
        self.frames = max(1, int(frames))
        self.scenario = scenario
        self.scenario_args = scenario_args or {}
        self.log_path = log_path
        self.title = title
        self.nav = Navigator()
        self.rp = None
        self._screen = None
        self._blit = None
        self._last_t = None
        self._last_error = None
        self._auto_shot_requested = False
        self._auto_view = None           # (scene size, camera position, target) of the automatic framing
        self._prev_drop = None
        self._start = time.monotonic()
        self.scenario_done = scenario is None
        self.exit_code = 0

    # ------------------------------------------------------------------ callbacks
    def post_init(self) -> None:
        from ..gpu.context import attach_current_context, gl_info
        from ..gpu.renderer import Renderer
        st, view = self.state, self.view
        view.ctx = ctx = attach_current_context()
        view.renderer = Renderer(ctx)
        view.gl_renderer = gl_info(ctx)
        self._screen = ctx.detect_framebuffer(0)
        prog = ctx.program(vertex_shader=_BLIT_VS, fragment_shader=_BLIT_FS)
        quad = ctx.buffer(np.array([-1, -1, 1, -1, -1, 1, 1, 1], np.float32).tobytes())
        self._blit = (prog, quad, ctx.vertex_array(prog, [(quad, "2f", "in_pos")]))
        st.log(f"gl {view.gl_renderer}")
        try:
            import glfw
            from imgui_bundle.glfw_utils import glfw_window_hello_imgui
            win = glfw_window_hello_imgui()
            self._prev_drop = glfw.set_drop_callback(win, self.on_drop)
        except Exception as exc:  # noqa: BLE001 - drag and drop is a convenience
            st.info(f"drag and drop unavailable: {exc}")

    def on_drop(self, window, paths) -> None:
        """GLFW file drop: open the files (chained to any previous drop callback).

        Parameters
        ----------
        window : GLFW window
        paths : list of str
        """
        paths = [str(p) for p in paths]
        self.state.log(f"drop {len(paths)} file(s)")
        commands.open_files(self.state, paths)
        if callable(self._prev_drop):
            try:
                self._prev_drop(window, paths)
            except Exception:  # noqa: BLE001 - another drop handler's failure must not lose our drop
                pass

    def _scene_rect(self):
        """The central node of the dock space (logical pixels), or the whole display."""
        from imgui_bundle import hello_imgui, imgui
        io = imgui.get_io()
        rect = (0.0, 0.0, float(io.display_size.x), float(io.display_size.y))
        try:
            dock_id = hello_imgui.get_runner_params().docking_params.dock_space_id_from_name("MainDockSpace")
            if dock_id is not None:
                node = imgui.internal.dock_builder_get_central_node(dock_id)
                if node is not None and node.size.x > 4 and node.size.y > 4:
                    rect = (float(node.pos.x), float(node.pos.y), float(node.size.x), float(node.size.y))
        except Exception:  # noqa: BLE001 - no dock layout yet: the whole window is the scene
            pass
        return rect

    def show_gui(self) -> None:
        from imgui_bundle import imgui

        from .panels import draw_legend_overlay
        st, view = self.state, self.view
        io = imgui.get_io()
        view.fb_scale = float(io.display_framebuffer_scale.x) or 1.0
        x, y, w, h = self._scene_rect()
        s = view.fb_scale
        st.viewport = (int(round(x * s)), int(round(y * s)), max(1, int(round(w * s))), max(1, int(round(h * s))))
        st.jobs.poll()
        poll_dialogs(st, view)
        view.forget(st.layers)
        self._frame_scene(st)
        self.nav.handle(st, view)
        commands.advance_playback(st)
        draw_legend_overlay(st, view)
        busy = st.jobs.busy or st.path.playing or self.scenario is not None or self.screenshot is not None
        self.rp.fps_idling.enable_idling = not busy

    def _frame_scene(self, st: AppState) -> None:
        """The default framing once the first layer is visible; done again while the scene area changes
        size (the dock layout settles over the first frames, a window resize) until the user moves the camera."""
        auto = self._auto_view
        if st.pending_fit and st.visible_layers():
            st.pending_fit = False
        elif st.camera is None:
            pass
        elif auto is None or auto[0] == st.viewport[2:]:
            return
        elif not (np.array_equal(auto[1], st.camera.position) and np.array_equal(auto[2], st.camera.target)):
            self._auto_view = None              # the user moved the camera: keep their view
            return
        commands.reset_view(st)
        self._auto_view = (st.viewport[2:], st.camera.position.copy(), st.camera.target.copy())

    def show_menus(self) -> None:
        from imgui_bundle import imgui

        st = self.state
        if imgui.begin_menu("File"):
            if imgui.menu_item("Open...", "", False)[0]:
                open_file_dialog(st, self.view)
            if imgui.menu_item("Save layer as...", "", False, st.current is not None)[0]:
                save_file_dialog(st, self.view, st.selected)
            if imgui.menu_item("Screenshot", "P", False)[0]:
                commands.request_screenshot(st)
            imgui.end_menu()
        if imgui.begin_menu("Camera"):
            if imgui.menu_item("Fit", "F", False)[0]:
                commands.fit_view(st)
            if imgui.menu_item("Reset", "R", False)[0]:
                commands.reset_view(st)
            for i, axis in enumerate(("+x", "-x", "+y", "-y", "+z", "-z")):
                if imgui.menu_item(f"Look along {axis.upper()}", str(i + 1), False)[0]:
                    commands.standard_view(st, axis)
            ortho = st.camera is not None and st.camera.ortho
            if imgui.menu_item("Orthographic", "O", ortho)[0]:
                commands.toggle_ortho(st)
            if imgui.menu_item("Arcball rotation", "", st.orbit_style == "arcball")[0]:
                st.orbit_style = "turntable" if st.orbit_style == "arcball" else "arcball"
            if imgui.begin_menu("Up axis"):
                for axis in ("z", "y", "x", "-z", "-y", "-x"):
                    if imgui.menu_item(f"{axis} up", "", st.up_axis == axis)[0]:
                        commands.set_up_axis(st, axis)
                imgui.end_menu()
            imgui.end_menu()

    def show_status(self) -> None:
        from .panels import draw_status_bar
        draw_status_bar(self.state, self.view)

    def background(self) -> None:
        import moderngl
        from imgui_bundle import imgui
        st, view = self.state, self.view
        now = time.perf_counter()
        if self._last_t is not None:
            view.frame_ms = 0.9 * view.frame_ms + 0.1 * (now - self._last_t) * 1000 if view.frame_ms else \
                (now - self._last_t) * 1000
        self._last_t = now
        ctx = view.ctx
        if ctx is None:
            return
        io = imgui.get_io()
        fbw = max(1, int(io.display_size.x * io.display_framebuffer_scale.x))
        fbh = max(1, int(io.display_size.y * io.display_framebuffer_scale.y))
        bg = st.settings.background
        screen = self._screen
        screen.use()
        ctx.viewport = (0, 0, fbw, fbh)
        ctx.scissor = None
        screen.clear(bg[0], bg[1], bg[2], 1.0)
        vx, vy, vw, vh = st.viewport
        if st.camera is not None:
            t0 = time.perf_counter()
            try:
                view.frame = view.renderer.render(view.scene_layers(st), st.camera, st.settings, (vw, vh),
                                                  isolate_errors=True)
                self._last_error = None
                for uid, msg in view.renderer.layer_errors.items():     # a layer that cannot be drawn
                    if view.layer_error_shown.get(uid) != msg:
                        name = next((ly.name for ly in st.layers if ly.uid == uid), f"layer {uid}")
                        st.error(f"cannot draw {name}: {msg}")
                        view.layer_error_shown[uid] = msg
            except Exception as exc:  # noqa: BLE001 - the viewer never dies from a bad layer or setting
                view.frame = None
                msg = f"render failed: {type(exc).__name__}: {exc}"
                if msg != self._last_error:
                    st.error(msg)
                    self._last_error = msg
            view.render_ms = (time.perf_counter() - t0) * 1000
            screen.use()
            if view.frame is not None:
                prog, _, vao = self._blit
                ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND | moderngl.CULL_FACE)
                ctx.viewport = (vx, fbh - vy - vh, vw, vh)
                view.frame.target.color.use(location=0)
                prog["tex"].value = 0
                vao.render(moderngl.TRIANGLE_STRIP)
                ctx.viewport = (0, 0, fbw, fbh)

    def before_swap(self) -> None:
        st = self.state
        if not st.screenshot_requests or self.view.ctx is None:
            return
        from imgui_bundle import imgui
        io = imgui.get_io()
        fbw = max(1, int(io.display_size.x * io.display_framebuffer_scale.x))
        fbh = max(1, int(io.display_size.y * io.display_framebuffer_scale.y))
        try:
            data = self._screen.read(viewport=(0, 0, fbw, fbh), components=3, alignment=1)
            img = np.frombuffer(data, np.uint8).reshape(fbh, fbw, 3)[::-1].copy()
        except Exception as exc:  # noqa: BLE001 - a failed screenshot is reported, the viewer goes on
            st.error(f"screenshot failed: {exc}")
            st.screenshot_requests.clear()
            return
        for p in st.screenshot_requests:
            try:
                out = save_png(p, img)
                st.screenshots_saved.append(str(out))
                st.info(f"screenshot saved: {out}")
                st.log(f"screenshot {out}")
            except Exception as exc:  # noqa: BLE001 - a failed screenshot is reported, the viewer goes on
                st.error(f"screenshot {p}: {exc}")
        st.screenshot_requests.clear()

    def after_swap(self) -> None:
        st = self.state
        self.view.frame_index += 1
        if self.screenshot and not self._auto_shot_requested and self.scenario_done:
            waited = time.monotonic() - self._start
            if self.view.frame_index >= self.frames and (not st.jobs.busy or waited > 300):
                commands.request_screenshot(st, self.screenshot)
                self._auto_shot_requested = True
                st.exit_requested = True
        if st.exit_requested and not st.screenshot_requests:
            self.rp.app_shall_exit = True

    def before_exit(self) -> None:
        st = self.state
        st.jobs.shutdown(timeout=2.0)
        if self.log_path:
            self.write_log()
        if self.view.renderer is not None:
            try:
                self.view.renderer.release()
            except Exception:  # noqa: BLE001 - best-effort GL release while closing
                pass

    def write_log(self) -> None:
        st = self.state
        doc = dict(self.scenario_args.get("result", {}))
        doc.update({"layers": [ly.name for ly in st.layers], "n_layers": len(st.layers),
                    "screenshots": st.screenshots_saved, "viewport": list(st.viewport),
                    "errors": [m[2] for m in st.messages if m[1] == "error"], "log": st.log_lines,
                    "frames": self.view.frame_index, "gl": self.view.gl_renderer})
        Path(self.log_path).write_text(json.dumps(doc, indent=1))

    def register_tests(self) -> None:
        if self.scenario:
            from .scenario import register
            register(self, self.scenario)

    # ------------------------------------------------------------------ setup
    def params(self) -> hello_imgui.RunnerParams:
        """The hello_imgui runner parameters: window, dock layout, panels and callbacks.

        Returns
        -------
        hello_imgui.RunnerParams
        """
        from imgui_bundle import hello_imgui, imgui

        from .panels import BOTTOM, TOP, panel_specs
        rp = hello_imgui.RunnerParams()
        rp.app_window_params.window_title = self.title
        rp.app_window_params.window_geometry.size = self.size
        rp.app_window_params.restore_previous_geometry = False
        rp.imgui_window_params.default_imgui_window_type = \
            hello_imgui.DefaultImGuiWindowType.provide_full_screen_dock_space
        rp.imgui_window_params.show_menu_bar = True
        rp.imgui_window_params.show_menu_app = False
        rp.imgui_window_params.show_status_bar = True
        rp.imgui_window_params.show_status_fps = False
        rp.imgui_window_params.enable_viewports = False
        rp.ini_disable = bool(self.scenario or self.screenshot) or os.environ.get("SPLATVIEW_NO_INI") == "1"
        rp.ini_folder_type = hello_imgui.IniFolderType.app_user_config_folder
        rp.fps_idling.enable_idling = False
        splits = [hello_imgui.DockingSplit("MainDockSpace", TOP, imgui.Dir.left, 0.34),
                  hello_imgui.DockingSplit(TOP, BOTTOM, imgui.Dir.down, 0.55)]
        windows = []
        for label, fn, space in panel_specs():
            w = hello_imgui.DockableWindow(label, space, guarded_panel(label, fn, self.state, self.view))
            windows.append(w)
        rp.docking_params.docking_splits = splits
        rp.docking_params.dockable_windows = windows
        cb = rp.callbacks
        cb.post_init = self.post_init
        cb.show_gui = self.show_gui
        cb.show_menus = self.show_menus
        cb.show_status = self.show_status
        cb.custom_background = self.background
        cb.before_swap = self.before_swap
        cb.after_swap = self.after_swap
        cb.before_exit = self.before_exit
        if self.scenario:
            rp.use_imgui_test_engine = True
            cb.register_tests = self.register_tests
        self.rp = rp
        return rp

    def focus(self, label: str) -> None:
        """Bring a docked panel's tab to the front at the next frame.

        Parameters
        ----------
        label : str
            The panel's label (:func:`panels.panel_specs`).
        """
        self.rp.docking_params.focus_dockable_window(label)

    def run(self) -> int:
        """Open the window and run until it closes.

        Returns
        -------
        int
            The exit code.
        """
        from imgui_bundle import hello_imgui
        hello_imgui.run(self.params())
        return self.exit_code


def run_viewer(files=(), *, layers=(), demo: bool = True, size=(1280, 800), screenshot=None, frames: int = 10,
               scenario=None, scenario_args=None, log_path=None, up: str = "z", settings=None) -> int:
    """Open the viewer window and return when it closes.

    Parameters
    ----------
    files : sequence of str or Path
        Files read in background jobs, one layer each.
    layers : sequence of Layer
        In-memory layers (their display options kept).
    demo : bool
        The demo scene when neither files nor layers are given.
    size : (int, int)
        Window size.
    screenshot : str, optional
        Save a screenshot of the window after ``frames`` frames (and the jobs) and exit.
    frames : int
    scenario : str, optional
        A scripted run (scenario.py) under the imgui test engine.
    scenario_args : dict, optional
    log_path : str, optional
        Where a scripted run writes its JSON log.
    up : str
        The world axis shown upward.
    settings : RenderSettings, optional
        The render settings to start from.

    Returns
    -------
    int
        The exit code.
    """
    state = AppState(settings=settings or RenderSettings(), up_axis=up)
    for ly in layers:
        commands.add_layer(state, ly.name, ly.dataset, mode=ly.mode, color=ly.color, scalar=ly.scalar,
                           colormap=ly.colormap, scalar_range=ly.scalar_range, as_spheres=ly.as_spheres)
    if files:
        commands.open_files(state, files)
    elif demo and not layers:
        from ..demo import demo_layers
        for ly in demo_layers():
            commands.add_layer(state, ly.name, ly.dataset, mode=ly.mode, colormap=ly.colormap)
        state.selected = 0
    app = ViewerApp(state, size=size, screenshot=screenshot, frames=frames, scenario=scenario,
                    scenario_args=scenario_args, log_path=log_path)
    code = app.run()
    sys.stdout.flush()
    return code

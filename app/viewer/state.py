"""The viewer's model: :class:`AppState` holds the layers, render settings, camera, the panels' options
(options.py), the camera-path editor, messages and the job runner. It holds no GL handle, cache or dialog
(those are the window's :class:`~splatview.app.viewer.runtime.ViewRuntime`), so it works without a window.
Panels edit it and call commands (commands.py); long work goes through :attr:`AppState.jobs` (app/jobs.py)."""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from splatview.algorithms.core.datasets import Dataset

from ..camera import Camera
from ..camera_path import CameraPath, Keyframe
from ..jobs import Job, JobRunner
from ..scene import Layer, RenderSettings, scene_bounds
from .options import PanelOptions
from .widgets import PlaneWidget

__all__ = ["AppState", "PathState"]


@dataclass
class PathState:
    """Camera-path editor: keyframes with times, playback on a fake clock (``t += 1/fps`` per frame)."""

    keyframes: list[Keyframe] = field(default_factory=list)
    fps: float = 30.0
    step: float = 1.0              # seconds between recorded keys
    playing: bool = False
    loop: bool = False
    t: float = 0.0
    file: str = "camera_path.json"
    orbit_frames: int = 120
    explicit: CameraPath | None = None    # a loaded nerfstudio path without keyframes (per-frame cameras)
    selected: int = -1
    seconds: float | None = None          # a loaded path's own duration (kept when saved again)
    render_size: tuple[int, int] | None = None   # a loaded path's render_width x render_height

    def path(self, size=(1280, 720)) -> CameraPath:
        """The camera path to play or save: the keyframes sorted by time, or the loaded per-frame path.

        Parameters
        ----------
        size : (int, int)
            Render width and height unless the loaded path has its own.

        Returns
        -------
        CameraPath
        """
        if self.explicit is not None and not self.keyframes:
            return self.explicit
        keys = sorted(self.keyframes, key=lambda k: k.t)
        w, h = self.render_size or (int(size[0]), int(size[1]))
        seconds = self.seconds if self.seconds is not None and keys and self.seconds >= keys[-1].t else None
        return CameraPath(keyframes=keys, fps=self.fps, loop=self.loop, render_width=int(w), render_height=int(h),
                          seconds=seconds)

    def toggle_play(self) -> None:
        """Play (from the start once the end was reached) or pause."""
        if not self.keyframes and self.explicit is None:
            return
        if not self.playing and self.t >= self.duration:
            self.t = 0.0
        self.playing = not self.playing

    @property
    def duration(self) -> float:
        """Returns
        -------
        float
            Seconds from the first to the last frame's time (a loaded path may hold its last key).
        """
        if self.explicit is not None and not self.keyframes:
            return self.explicit.frame_count / self.explicit.fps
        last = max((k.t for k in self.keyframes), default=0.0)
        if self.seconds is not None and self.keyframes:
            last = max(last, self.seconds - 1.0 / self.fps)     # a loaded path may hold its last key
        return last


@dataclass(eq=False)
class AppState:
    """The viewer's model and options (see the module docstring); ``AppState(layers, settings)``."""

    layers: list[Layer] = field(default_factory=list)
    settings: RenderSettings = field(default_factory=RenderSettings)
    camera: Camera | None = None
    up_axis: str = "z"                      # world axis shown upward; orbits turn about it
    orbit_style: str = "turntable"          # turntable (about the up axis) | arcball (free rotation)
    selected: int = -1                      # index of the current layer (-1: none)
    pick: dict | None = None                # the picked point's info (picking.point_info)
    path: PathState = field(default_factory=PathState)
    options: PanelOptions = field(default_factory=PanelOptions)
    plane_widget: PlaneWidget = field(default_factory=PlaneWidget)   # the Cutting panel's plane
    path_text: str = ""                     # the Scene panel's typed path (open / save without a dialog)
    viewport: tuple[int, int, int, int] = (0, 0, 1, 1)   # scene area in framebuffer pixels (x, y, w, h), top-left
    pending_fit: bool = True                # frame the scene once its first layer is visible
    jobs: JobRunner = field(default_factory=JobRunner)
    splat_jobs: dict[int, Job] = field(default_factory=dict)   # layer uid -> its splat-attribute estimate
    messages: list[tuple[float, str, str]] = field(default_factory=list)   # (time, level, text)
    log_lines: list[str] = field(default_factory=list)         # machine-readable lines (scripted runs)
    screenshot_requests: list[str] = field(default_factory=list)
    screenshots_saved: list[str] = field(default_factory=list)
    exit_requested: bool = False

    def __post_init__(self):
        self.layers = list(self.layers)
        if self.layers and self.selected < 0:
            self.selected = 0

    # ------------------------------------------------------------------ messages
    def info(self, text: str) -> None:
        """Add an info message (status bar, Log).

        Parameters
        ----------
        text : str
        """
        self.messages.append((time.time(), "info", str(text)))
        del self.messages[:-200]

    def error(self, text: str) -> None:
        """Add an error message (status bar in red, Log).

        Parameters
        ----------
        text : str
        """
        self.messages.append((time.time(), "error", str(text)))
        del self.messages[:-200]

    def log(self, text: str) -> None:
        """Add a machine-readable line (written to a scripted run's log).

        Parameters
        ----------
        text : str
        """
        self.log_lines.append(str(text))

    # ------------------------------------------------------------------ layers
    @property
    def current(self) -> Layer | None:
        """Returns
        -------
        Layer or None
            The selected layer.
        """
        return self.layers[self.selected] if 0 <= self.selected < len(self.layers) else None

    def layer_index(self, uid: int) -> int | None:
        """Index of the layer with ``uid`` (layers move; uids stay).

        Parameters
        ----------
        uid : int

        Returns
        -------
        int or None
            None when that layer is gone.
        """
        return next((i for i, ly in enumerate(self.layers) if ly.uid == uid), None)

    def add_layer(self, name: str, ds: Dataset, **kw) -> Layer:
        """Append a layer (a unique name: ``name (2)``, ...) and select it. The viewer adds layers through
        :func:`commands.add_layer`, which also starts the splat-attribute estimate of big clouds.

        Parameters
        ----------
        name : str
        ds : Dataset
        **kw
            Display options (:class:`~splatview.app.scene.Layer` fields).

        Returns
        -------
        Layer
        """
        names = {ly.name for ly in self.layers}
        base, n = str(name), 2
        while name in names:
            name = f"{base} ({n})"
            n += 1
        ly = Layer(name, ds, **kw)
        first = not any(x.visible for x in self.layers)
        self.layers.append(ly)
        self.selected = len(self.layers) - 1
        if first:
            self.pending_fit = True
        return ly

    def delete_layer(self, i: int) -> None:
        """Remove layer ``i``; its splat-attribute job is cancelled and its picked point cleared.

        Parameters
        ----------
        i : int
        """
        if 0 <= i < len(self.layers):
            ly = self.layers.pop(i)
            job = self.splat_jobs.pop(ly.uid, None)
            if job is not None and job.active:
                job.cancel()                      # nobody will draw its result
            if self.pick and self.pick.get("uid") == ly.uid:
                self.pick = None
            self.selected = min(self.selected, len(self.layers) - 1)

    def move_layer(self, i: int, d: int) -> None:
        """Move layer ``i`` by ``d`` places (it stays selected).

        Parameters
        ----------
        i, d : int
        """
        j = i + d
        if 0 <= i < len(self.layers) and 0 <= j < len(self.layers):
            self.layers[i], self.layers[j] = self.layers[j], self.layers[i]
            self.selected = j

    def rename_layer(self, ly: Layer, name: str) -> None:
        """Rename ``ly`` (a blank name is ignored); the picked-point line follows.

        Parameters
        ----------
        ly : Layer
        name : str
        """
        if name.strip():
            ly.name = name
            if self.pick and self.pick.get("uid") == ly.uid:
                self.pick["layer"] = name

    def visible_layers(self) -> list[Layer]:
        """Returns
        -------
        list of Layer
            The visible layers that have points.
        """
        return [ly for ly in self.layers if ly.visible and ly.dataset.n_points]

    def bounds(self) -> np.ndarray:
        """Bounds of the visible layers (radii included; cached on each dataset).

        Returns
        -------
        ndarray, shape (2, 3)
        """
        return scene_bounds(self.layers)

    @property
    def aspect(self) -> float:
        """Returns
        -------
        float
            Width / height of the scene area: the camera's aspect.
        """
        return max(self.viewport[2], 1) / max(self.viewport[3], 1)

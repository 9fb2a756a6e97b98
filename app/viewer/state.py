"""The viewer's single state object. Panels read and edit it and call its methods (commands); only the
runner (app.py) makes GL calls. Long work goes through :attr:`AppState.jobs` (app/jobs.py); a job's result
(a dataset or a list of ``(name, dataset)``) is appended as new layers on the render thread."""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from splatview.algorithms.core.datasets import Dataset

from ..camera import Camera
from ..camera_path import CameraPath, Keyframe
from ..jobs import Job, JobRunner
from ..scene import Layer, RenderSettings, scene_bounds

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
        if self.explicit is not None and not self.keyframes:
            return self.explicit.frame_count / self.explicit.fps
        last = max((k.t for k in self.keyframes), default=0.0)
        if self.seconds is not None and self.keyframes:
            last = max(last, self.seconds - 1.0 / self.fps)     # a loaded path may hold its last key
        return last


class AppState:
    def __init__(self, layers: list[Layer] | None = None, settings: RenderSettings | None = None):
        self.layers: list[Layer] = list(layers or [])
        self.settings = settings or RenderSettings()
        self.camera: Camera | None = None
        self.up_axis = "z"                      # world axis shown upward; orbits turn about it
        self.path_text = ""                     # the Scene panel's typed path (open / save without a dialog)
        self.layer_error_shown: dict[int, str] = {}   # renderer errors already in the Log, per layer
        self.orbit_style = "turntable"          # turntable (about the up axis) | arcball (free rotation)
        from .widgets import PlaneWidget
        self.plane_widget = PlaneWidget()       # the cutting plane (shown while the Cutting panel uses it)
        self.selected = 0 if self.layers else -1
        self.jobs = JobRunner()
        self._splat_jobs: dict[int, Job] = {}   # layer uid -> its background splat-attribute job
        self.messages: list[tuple[float, str, str]] = []     # (time, level, text)
        self.pick: dict | None = None
        self.path = PathState()
        # runtime (set by the runner)
        self.ctx = None
        self.renderer = None
        self.frame = None
        self.gl_renderer = "?"
        self.viewport = (0, 0, 1, 1)          # scene area in framebuffer pixels, top-left origin (x, y, w, h)
        self.fb_scale = 1.0
        self.frame_ms = 0.0
        self.render_ms = 0.0
        self.frame_index = 0
        self.screenshot_requests: list[str] = []
        self.screenshots_saved: list[str] = []
        self.exit_requested = False
        self.open_dialog = None               # pending pfd dialogs
        self.save_dialog = None
        self.save_layer_uid: int | None = None
        self.pending_fit = True
        self._kd: dict[int, tuple[int, object, np.ndarray]] = {}
        self._bounds: dict[int, tuple] = {}   # id(dataset) -> (dataset, bounds, layer bounds or None)
        self.log_lines: list[str] = []        # machine-readable lines (scripted runs print them)

    # ------------------------------------------------------------------ messages
    def info(self, text: str) -> None:
        self.messages.append((time.time(), "info", str(text)))
        del self.messages[:-200]

    def error(self, text: str) -> None:
        self.messages.append((time.time(), "error", str(text)))
        del self.messages[:-200]

    def log(self, text: str) -> None:
        self.log_lines.append(str(text))

    # ------------------------------------------------------------------ layers
    @property
    def current(self) -> Layer | None:
        return self.layers[self.selected] if 0 <= self.selected < len(self.layers) else None

    def add_layer(self, name: str, ds: Dataset, **kw) -> Layer:
        names = {ly.name for ly in self.layers}
        base, n = str(name), 2
        while name in names:
            name = f"{base} ({n})"
            n += 1
        ly = Layer(name, ds, **kw)
        first = not any(x.visible for x in self.layers)
        self.layers.append(ly)
        self._estimate_splats(ly)
        self.selected = len(self.layers) - 1
        if first:
            self.pending_fit = True
        return ly

    def delete_layer(self, i: int) -> None:
        if 0 <= i < len(self.layers):
            ly = self.layers.pop(i)
            job = self._splat_jobs.pop(ly.uid, None)
            if job is not None and job.active:
                job.cancel()                      # nobody will draw its result
            self._kd.pop(ly.uid, None)
            if not any(x.dataset is ly.dataset for x in self.layers):
                self._bounds.pop(id(ly.dataset), None)
            if self.pick and self.pick.get("uid") == ly.uid:
                self.pick = None
            self.selected = min(self.selected, len(self.layers) - 1)

    def duplicate_layer(self, i: int) -> Layer | None:
        if not 0 <= i < len(self.layers):
            return None
        src = self.layers[i]
        return self.add_layer(src.name + " copy", src.dataset, visible=src.visible, mode=src.mode, color=src.color,
                              scalar=src.scalar, colormap=src.colormap, scalar_range=src.scalar_range,
                              as_spheres=src.as_spheres, splat_attrs=src.splat_attrs, volume_style=src.volume_style,
                              slice_position=src.slice_position, slice_show=src.slice_show,
                              time_index=src.time_index)

    def move_layer(self, i: int, d: int) -> None:
        j = i + d
        if 0 <= i < len(self.layers) and 0 <= j < len(self.layers):
            self.layers[i], self.layers[j] = self.layers[j], self.layers[i]
            self.selected = j

    # ------------------------------------------------------------------ jobs
    def run_job(self, name: str, fn: Callable, *, on_result: Callable | None = None, layer_name: str | None = None,
                on_end: Callable | None = None, **layer_kw) -> Job:
        """Run ``fn(progress, cancel)`` off the render thread. Its result (a dataset, a list of datasets or of
        ``(name, dataset)``) becomes new layers unless ``on_result(result)`` handles it."""

        def done(job: Job):
            if job.state == "done":
                try:
                    if on_result is not None:
                        on_result(job.result)
                    else:
                        added = self._add_result(job.result, layer_name or name, **layer_kw)
                        self.info(f"{name}: done in {job.elapsed:.2f} s" + (f" -> {', '.join(added)}" if added else ""))
                except Exception as exc:  # noqa: BLE001 - a bad result is reported like a failed job
                    text = str(exc).strip()
                    job.state = "error"
                    job.error = f"{type(exc).__name__}: {text.splitlines()[0]}" if text else type(exc).__name__
            if job.state == "cancelled":
                self.info(f"{name}: cancelled")
            elif job.state != "done":
                self.error(f"{name} failed: {job.error}")
            self.log(f"job {name!r} {job.state}" + (f" ({job.error})" if job.error else ""))
            if on_end is not None:
                on_end(job)

        return self.jobs.submit(name, fn, done)

    def _add_result(self, result, name: str, **kw) -> list[str]:
        if result is None:
            return []
        items = result if isinstance(result, (list, tuple)) and not isinstance(result, Dataset) else [result]
        pairs = []
        for it in items:       # check every item first: a bad one adds nothing
            nm, ds = it if isinstance(it, tuple) and len(it) == 2 else (name, it)
            if not isinstance(ds, Dataset):
                raise TypeError(f"job result is not a dataset: {type(ds).__name__}")
            pairs.append((nm, ds))
        return [self.add_layer(str(nm), ds, **kw).name for nm, ds in pairs]

    def open_files(self, paths) -> list[Job]:
        """Read files in background jobs; each becomes a layer (the file dialog, drop and CLI use this)."""
        from splatview.algorithms import io
        jobs = []
        for p in paths:
            p = Path(str(p))

            def read(progress, cancel, p=p):
                progress(0.0, f"reading {p.name}")
                return io.read(p)
            jobs.append(self.run_job(f"open {p.name}", read, layer_name=p.name))
        return jobs

    def save_layer(self, i: int, path) -> Job | None:
        from splatview.algorithms import io
        if not 0 <= i < len(self.layers):
            self.error("save: no layer selected")
            return None
        ds, path = self.layers[i].dataset, Path(str(path))

        def write(progress, cancel):
            progress(0.0, f"writing {path.name}")
            io.write(path, ds)
            return path

        return self.run_job(f"save {path.name}", write, on_result=lambda p: self.info(f"saved {p}"))

    # ------------------------------------------------------------------ camera
    SPLAT_JOB_MIN_POINTS = 20_000

    def _estimate_splats(self, ly: Layer) -> None:
        """Big clouds without normals or radii get them estimated in a background job (the render thread
        would otherwise stall on the KD-tree); until then the layer is previewed as points."""
        from splatview.algorithms.core.datasets import PointCloud
        from splatview.algorithms.points.splats import splat_attributes
        ds = ly.dataset
        if not isinstance(ds, PointCloud) or ly.as_spheres or ly.splat_attrs is not None \
                or ds.n_points < self.SPLAT_JOB_MIN_POINTS:
            return
        if ds.normals is not None and ds.radii is not None:
            return
        ly.splats_pending = True
        k = self.settings.splat_k

        def job(progress, cancel):
            return splat_attributes(ds, k=k, progress=progress, cancel=cancel)

        def done(attrs):
            ly.splat_attrs = attrs
            ly.splats_pending = False

        def finished(j):
            self._splat_jobs.pop(ly.uid, None)
            if j.state == "cancelled":
                # stay a points preview: estimating on the render thread now would freeze the window
                self.info(f"{ly.name}: shown as points until its normals/radii are estimated (Processing panel)")
            elif j.state != "done":
                ly.splats_pending = False          # fall back to estimating on the render thread
        self._splat_jobs[ly.uid] = self.run_job(f"splat attributes {ly.name}", job, on_result=done, on_end=finished)

    def render_layers(self) -> list[Layer]:
        """The layers to draw this frame: the scene's plus the 3D widgets."""
        w = self.plane_widget
        active = w.enabled and self.frame_index - w.shown_frame <= 2    # only while the Cutting panel shows it
        extra = w.layer(self.bounds()) if active else None
        return self.layers + ([extra] if extra is not None else [])

    def visible_layers(self) -> list[Layer]:
        return [ly for ly in self.layers if ly.visible and ly.dataset.n_points]

    def dataset_bounds(self, ds: Dataset) -> np.ndarray:
        """``ds.bounds``, cached per dataset (datasets are never changed in place): panels and the plane
        widget ask every frame, and a cloud's bounds are an O(N) reduction."""
        hit = self._bounds.get(id(ds))
        if hit is None or hit[0] is not ds:
            live = {id(ly.dataset) for ly in self.layers}     # drop deleted layers' datasets (no leak)
            for k in [k for k in self._bounds if k not in live]:
                del self._bounds[k]
            hit = self._bounds[id(ds)] = [ds, ds.bounds, None]
        return hit[1]

    def layer_bounds(self, ly: Layer) -> np.ndarray:
        """``ly.bounds()`` (radii included), cached per dataset like :meth:`dataset_bounds`."""
        self.dataset_bounds(ly.dataset)
        hit = self._bounds[id(ly.dataset)]
        if hit[2] is None:
            hit[2] = ly.bounds()
        return hit[2]

    def bounds(self) -> np.ndarray:
        return scene_bounds(self.layers, self.layer_bounds)

    @property
    def aspect(self) -> float:
        return max(self.viewport[2], 1) / max(self.viewport[3], 1)

    def fit_view(self) -> None:
        if self.camera is None:
            self.camera = Camera.default_for_bounds(self.bounds(), aspect=self.aspect, up=self.up_axis)
        else:
            self.camera.fit(self.bounds(), self.aspect)

    def reset_view(self) -> None:
        ortho = self.camera.ortho if self.camera is not None else False
        self.camera = Camera.default_for_bounds(self.bounds(), aspect=self.aspect, up=self.up_axis)
        self.camera.ortho = ortho

    def set_up_axis(self, axis: str) -> None:
        """Show world axis ``axis`` ('x', '-x', 'y', ...) upward and reset the view."""
        self.up_axis = axis
        self.reset_view()

    def standard_view(self, axis: str) -> None:
        if self.camera is None:
            self.reset_view()
        self.camera.standard_view(axis, self.bounds(), self.aspect)

    def toggle_ortho(self) -> None:
        if self.camera is None:
            self.reset_view()
        cam = self.camera
        if not cam.ortho:   # keep the apparent size at the target
            cam.ortho_height = 2.0 * cam.distance * np.tan(np.radians(cam.fov_y) / 2.0)
        cam.ortho = not cam.ortho

    def set_pivot(self, point) -> None:
        """Make ``point`` the orbit pivot: the camera keeps its orientation and looks at the point."""
        cam = self.camera
        p = np.asarray(point, np.float64)
        fwd = cam.forward
        d = float(np.dot(p - cam.position, fwd))
        if d <= 1e-9 * max(cam.distance, 1e-12):
            d = cam.distance
        cam.position = p - fwd * d
        cam.target = p

    def kdtree(self, layer: Layer):
        """A cKDTree over the layer's points, cached per layer version."""
        from scipy.spatial import cKDTree
        hit = self._kd.get(layer.uid)
        if hit is not None and hit[0] == layer.version and hit[3] is layer.dataset:
            return hit[1], hit[2]
        pts = np.asarray(layer.dataset.points, np.float64)
        tree = cKDTree(pts)
        self._kd[layer.uid] = (layer.version, tree, pts, layer.dataset)
        return tree, pts

    # ------------------------------------------------------------------ screenshots
    def request_screenshot(self, path=None) -> None:
        """Queue a window screenshot; without a path: ``splatview-YYYYmmdd-HHMMSS[-N].png``, never one that
        exists or is already queued (two shots in one second get -2, -3, ...)."""
        if path is None:
            stem = time.strftime("splatview-%Y%m%d-%H%M%S")
            path, n = f"{stem}.png", 2
            while Path(path).exists() or path in self.screenshot_requests:
                path, n = f"{stem}-{n}.png", n + 1
        self.screenshot_requests.append(str(path))

"""The viewer's commands: everything the panels, the keyboard shortcuts, the menus and the scripted
scenarios do to the model beyond editing one value. Each is a function of an
:class:`~splatview.app.viewer.state.AppState` (no window, no GL, no imgui), so it is unit-tested headless.

Long work runs as a background job (:func:`run_job`): the command returns the :class:`~splatview.app.jobs.Job`
at once, and the job's result (a dataset, or a list of datasets or ``(name, dataset)`` pairs) is added as new
layers when the runner's poll delivers it (on the render thread); the input layer stays. A command that
cannot run on its input reports why in the Log (``state.error``) and returns None.

Groups: layers and jobs (add, duplicate, open, save), camera (fit, reset, views, ortho, pivot, screenshot),
camera path (record, orbit, playback, save, load), cutting (cut, iso-surface, brick, slices, curve, probe),
selection (points, cells, gradient, connected components), processing (normals, radii, surface samples) and
triangulate (generated sites, Delaunay 2D / 3D, Voronoi cells, quality meshing, metric diagrams, interpolation)
and reconstruct (a method's data-derived defaults, a surface from a cloud with its metrics) and skeleton (medial
balls of an oriented cloud or a mesh, the simplification slider, spheres or points, the source over it).
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np

from splatview.algorithms.core.datasets import (
    Dataset,
    DatasetError,
    ImageData,
    PointCloud,
    TriangleMesh,
    UnstructuredGrid,
)

from ..api import framing_points
from ..camera import Camera
from ..camera_path import Keyframe, orbit_path, read_camera_path, write_camera_path
from ..jobs import Job
from ..scene import PALETTE, Layer
from .options import AXES

if TYPE_CHECKING:
    from splatview.algorithms.extract.implicit import ImplicitFunction

    from .state import AppState

SPLAT_JOB_MIN_POINTS = 20_000     # clouds this big get normals/radii estimated in a job, not when drawn


# ============================================================================ layers and jobs

def run_job(state: AppState, name: str, fn: Callable, *, on_result: Callable | None = None,
            layer_name: str | None = None, on_end: Callable | None = None, **layer_kw) -> Job:
    """Run ``fn(progress, cancel)`` off the render thread.

    Parameters
    ----------
    state : AppState
    name : str
        The job's name (status bar, Log).
    fn : callable
        ``fn(progress, cancel) -> result``: a dataset, a list of datasets or of ``(name, dataset)``.
    on_result : callable, optional
        ``on_result(result)`` handles the result instead of adding it as layers.
    layer_name : str, optional
        Name of the new layers (default: ``name``).
    on_end : callable, optional
        ``on_end(job)`` after the job ended in any state.
    **layer_kw
        Display options of the new layers (:class:`~splatview.app.scene.Layer` fields).

    Returns
    -------
    Job
        Already started; a result that is not a dataset turns it into an error (nothing is added).
    """

    def done(job: Job):
        if job.state == "done":
            try:
                if on_result is not None:
                    on_result(job.result)
                else:
                    added = _add_result(state, job.result, layer_name or name, **layer_kw)
                    state.info(f"{name}: done in {job.elapsed:.2f} s" + (f" -> {', '.join(added)}" if added else ""))
            except Exception as exc:  # noqa: BLE001 - a bad result is reported like a failed job
                text = str(exc).strip()
                job.state = "error"
                job.error = f"{type(exc).__name__}: {text.splitlines()[0]}" if text else type(exc).__name__
        if job.state == "cancelled":
            state.info(f"{name}: cancelled")
        elif job.state != "done":
            state.error(f"{name} failed: {job.error}")
        state.log(f"job {name!r} {job.state}" + (f" ({job.error})" if job.error else ""))
        if on_end is not None:
            on_end(job)

    return state.jobs.submit(name, fn, done)


def _add_result(state: AppState, result, name: str, **kw) -> list[str]:
    if result is None:
        return []
    items = result if isinstance(result, (list, tuple)) and not isinstance(result, Dataset) else [result]
    pairs = []
    for it in items:       # check every item first: a bad one adds nothing
        nm, ds = it if isinstance(it, tuple) and len(it) == 2 else (name, it)
        if not isinstance(ds, Dataset):
            raise TypeError(f"job result is not a dataset: {type(ds).__name__}")
        pairs.append((nm, ds))
    return [add_layer(state, str(nm), ds, **kw).name for nm, ds in pairs]


def add_layer(state: AppState, name: str, ds: Dataset, **kw) -> Layer:
    """Add ``ds`` as a new, selected layer (:meth:`AppState.add_layer`); a cloud of at least
    :data:`SPLAT_JOB_MIN_POINTS` points without normals or radii gets them estimated in a background job,
    previewed as points until then (the render thread would stall on the KD-tree).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    name : str
        Layer name (made unique: ``name (2)``, ...).
    ds : Dataset
        The data.
    **kw
        Display options (:class:`~splatview.app.scene.Layer` fields).

    Returns
    -------
    Layer
    """
    ly = state.add_layer(name, ds, **kw)
    estimate_splats(state, ly)
    return ly


def estimate_splats(state: AppState, ly: Layer) -> Job | None:
    """Start the splat-attribute (normals, radii) job of a big cloud that lacks them. A cancelled
    estimate leaves the layer a points preview (the Processing panel can estimate them).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    ly : Layer

    Returns
    -------
    Job or None
        None when the layer needs no estimate (not a cloud, small, or normals and radii present).
    """
    from splatview.algorithms.points.splats import splat_attributes
    ds = ly.dataset
    if not isinstance(ds, PointCloud) or ly.as_spheres or ly.splat_attrs is not None \
            or ds.n_points < SPLAT_JOB_MIN_POINTS or (ds.normals is not None and ds.radii is not None):
        return None
    ly.splats_pending = True
    k = state.settings.splat_k

    def job(progress, cancel):
        return splat_attributes(ds, k=k, progress=progress, cancel=cancel)

    def done(attrs):
        ly.splat_attrs = attrs
        ly.splats_pending = False

    def finished(j):
        state.splat_jobs.pop(ly.uid, None)
        if j.state == "cancelled":
            # stay a points preview: estimating on the render thread now would freeze the window
            state.info(f"{ly.name}: shown as points until its normals/radii are estimated (Processing panel)")
        elif j.state != "done":
            ly.splats_pending = False          # fall back to estimating on the render thread
    state.splat_jobs[ly.uid] = job_ = run_job(state, f"splat attributes {ly.name}", job, on_result=done,
                                              on_end=finished)
    return job_


def duplicate_layer(state: AppState, i: int) -> Layer | None:
    """A copy of layer ``i`` with its display options (the dataset is shared: datasets are immutable).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    i : int
        Layer index.

    Returns
    -------
    Layer or None
        None when ``i`` is out of range.
    """
    if not 0 <= i < len(state.layers):
        return None
    src = state.layers[i]
    return add_layer(state, src.name + " copy", src.dataset, visible=src.visible, mode=src.mode, color=src.color,
                     scalar=src.scalar, colormap=src.colormap, scalar_range=src.scalar_range,
                     as_spheres=src.as_spheres, splat_attrs=src.splat_attrs, volume_style=src.volume_style,
                     slice_position=src.slice_position, slice_show=src.slice_show, time_index=src.time_index)


def open_files(state: AppState, paths) -> list[Job]:
    """Read files in background jobs; each becomes a layer named after the file (dialog, drop, CLI).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    paths : iterable of str or Path

    Returns
    -------
    list of Job
        One per file.
    """
    from splatview.algorithms import io
    jobs = []
    for p in paths:
        p = Path(str(p))

        def read(progress, cancel, p=p):
            progress(0.0, f"reading {p.name}")
            return io.read(p)
        jobs.append(run_job(state, f"open {p.name}", read, layer_name=p.name))
    return jobs


def open_typed_paths(state: AppState, text: str) -> list[Job]:
    """Open the ``;``-separated paths of the Scene panel's path field (``~`` expanded).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    text : str

    Returns
    -------
    list of Job
        Empty when a file does not exist (reported in the Log; nothing is opened).
    """
    paths = [Path(p.strip()).expanduser() for p in text.split(";") if p.strip()]
    missing = [p for p in paths if not p.exists()]
    if missing:
        state.error(f"open: no such file: {missing[0]}")
        return []
    return open_files(state, [str(p) for p in paths])


def save_layer(state: AppState, i: int, path) -> Job | None:
    """Write layer ``i``'s dataset to ``path`` in a job (the format follows the extension, ``~`` expanded).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    i : int
        Layer index.
    path : str or Path

    Returns
    -------
    Job or None
        None when ``i`` is out of range (reported in the Log).
    """
    from splatview.algorithms import io
    if not 0 <= i < len(state.layers):
        state.error("save: no layer selected")
        return None
    ds, path = state.layers[i].dataset, Path(str(path)).expanduser()

    def write(progress, cancel):
        progress(0.0, f"writing {path.name}")
        io.write(path, ds)
        return path

    return run_job(state, f"save {path.name}", write, on_result=lambda p: state.info(f"saved {p}"))


# ============================================================================ display

def set_render_mode(state: AppState, mode: str | None) -> None:
    """The global render mode (Render panel); in ``sphere`` mode clouds that have radii are drawn as spheres.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    mode : str or None
        One of :data:`splatview.app.scene.MODES`, or None (each layer's own / automatic).

    Returns
    -------
    None
    """
    state.settings.mode = mode
    for ly in state.layers:
        ly.as_spheres = mode == "sphere" and getattr(ly.dataset, "radii", None) is not None
    state.log(f"mode {'auto' if mode is None else mode}")


def set_layer_mode(state: AppState, layer: Layer, mode: str | None) -> None:
    """A layer's own render mode (Scene panel); a cloud with radii in ``sphere`` mode is drawn as spheres.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer
    mode : str or None
        One of :data:`splatview.app.scene.MODES`, or None (the global mode).

    Returns
    -------
    None
    """
    layer.mode = mode
    layer.as_spheres = mode == "sphere" and isinstance(layer.dataset, PointCloud) and layer.dataset.radii is not None


def set_uniform_color(state: AppState, layer: Layer, on: bool) -> None:
    """Draw ``layer`` in one color, starting from the color it is drawn in now (the renderer's default is by
    list position), or in its own colors again.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer
    on : bool

    Returns
    -------
    None
    """
    layer.color = tuple(PALETTE[state.layers.index(layer) % len(PALETTE)]) if on else None


def update_live_clip(state: AppState) -> None:
    """Called while the Cutting panel is drawn: clip the scene by the plane widget while live clip is on and
    the function is the plane; otherwise clear the clip (no stale clip once the layer or the plane is gone).

    Parameters
    ----------
    state : AppState
        The viewer's model.

    Returns
    -------
    None
    """
    o, st = state.options.cutting, state.settings
    if state.current is None:
        if o.live_clip:
            st.clip_planes = ()                 # the plane it came from is gone with the layer
    elif o.live_clip and o.function == "plane":
        st.clip_planes = (state.plane_widget.clip_plane(),)
    elif st.clip_planes:
        st.clip_planes = ()


def show_live_slices(state: AppState, layer: Layer) -> None:
    """A volume drawn as slices shows the Cutting panel's slice indices and which axes are on.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer
        A uniform grid layer.

    Returns
    -------
    None
    """
    o, dims = state.options.cutting, layer.dataset.dims
    layer.slice_position = tuple(o.slice_idx[a] / max(dims[a] - 1, 1) for a in range(3))
    layer.slice_show = tuple(o.slice_on)


# ============================================================================ camera

def fit_view(state: AppState) -> None:
    """Frame the visible layers, keeping the view direction (F).

    Parameters
    ----------
    state : AppState
        The viewer's model.

    Returns
    -------
    None
    """
    pts, rad = framing_points(state.layers, state.settings)
    if state.camera is None:
        state.camera = Camera.default_for_bounds(state.bounds(), aspect=state.aspect, up=state.up_axis, points=pts,
                                                 radii=rad)
    else:
        state.camera.fit(state.bounds(), state.aspect, points=pts, radii=rad)


def reset_view(state: AppState) -> None:
    """The default camera for the visible layers (R); orthographic stays orthographic.

    Parameters
    ----------
    state : AppState
        The viewer's model.

    Returns
    -------
    None
    """
    ortho = state.camera.ortho if state.camera is not None else False
    pts, rad = framing_points(state.layers, state.settings)
    state.camera = Camera.default_for_bounds(state.bounds(), aspect=state.aspect, up=state.up_axis, points=pts,
                                             radii=rad, ortho=ortho)


def set_up_axis(state: AppState, axis: str) -> None:
    """Show world axis ``axis`` upward and reset the view.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    axis : str
        'x', '-x', 'y', '-y', 'z' or '-z'.

    Returns
    -------
    None
    """
    state.up_axis = axis
    reset_view(state)


def standard_view(state: AppState, axis: str) -> None:
    """Look along ``axis``, framing the scene (keys 1-6).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    axis : str
        The view direction: '+x', '-x', '+y', '-y', '+z' or '-z'.

    Returns
    -------
    None
    """
    if state.camera is None:
        reset_view(state)
    state.camera.standard_view(axis, state.bounds(), state.aspect)


def toggle_ortho(state: AppState) -> None:
    """Perspective <-> orthographic, keeping the apparent size at the target (O).

    Parameters
    ----------
    state : AppState
        The viewer's model.

    Returns
    -------
    None
    """
    if state.camera is None:
        reset_view(state)
    cam = state.camera
    if not cam.ortho:
        cam.ortho_height = 2.0 * cam.distance * np.tan(np.radians(cam.fov_y) / 2.0)
    cam.ortho = not cam.ortho


def set_pivot(state: AppState, point) -> None:
    """Make ``point`` the orbit pivot: the camera keeps its orientation and looks at the point.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    point : array_like, shape (3,)

    Returns
    -------
    None
    """
    cam = state.camera
    p = np.asarray(point, np.float64)
    fwd = cam.forward
    d = float(np.dot(p - cam.position, fwd))
    if d <= 1e-9 * max(cam.distance, 1e-12):
        d = cam.distance
    cam.position = p - fwd * d
    cam.target = p


def request_screenshot(state: AppState, path=None) -> str:
    """Queue a window screenshot (P); without a path: ``splatview-YYYYmmdd-HHMMSS[-N].png``, never one that
    exists or is already queued (two shots in one second get -2, -3, ...).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    path : str or Path, optional

    Returns
    -------
    str
        The path queued.
    """
    if path is None:
        stem = time.strftime("splatview-%Y%m%d-%H%M%S")
        path, n = f"{stem}.png", 2
        while Path(path).exists() or path in state.screenshot_requests:
            path, n = f"{stem}-{n}.png", n + 1
    state.screenshot_requests.append(str(path))
    return str(path)


# ============================================================================ camera path

def _keep_world_up(state: AppState, cam: Camera) -> Camera:
    """A camera from the path turns about the scene's up axis afterwards, as the one it replaces did."""
    if state.camera is not None:
        cam.world_up = state.camera.world_up.copy()
    return cam


def record_keyframe(state: AppState) -> Keyframe | None:
    """Append the current view as a keyframe, ``path.step`` seconds after the last one (K).

    Parameters
    ----------
    state : AppState
        The viewer's model.

    Returns
    -------
    Keyframe or None
        None without a camera.
    """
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


def generate_orbit(state: AppState, n_keys: int = 12) -> None:
    """Replace the keyframes by a looping orbit around the scene about the up axis, ``path.orbit_frames``
    frames long.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    n_keys : int
        Keyframes around the circle.

    Returns
    -------
    None
    """
    ps = state.path
    b = state.bounds()
    seconds = ps.orbit_frames / ps.fps
    cp = orbit_path(b, frames=n_keys, fps=ps.fps, fov=state.camera.fov_y if state.camera else 45.0, up=state.up_axis)
    center = (b[0] + b[1]) / 2
    keys = []
    for i, (c2w, fov, _) in enumerate(cp.cameras):
        pos = np.asarray(c2w)[:3, 3]
        keys.append(Keyframe(i * seconds / n_keys, pos, center, np.asarray(c2w)[:3, 1], fov))
    ps.keyframes, ps.explicit, ps.loop, ps.t = keys, None, True, 0.0
    ps.seconds = None
    state.info(f"orbit path: {n_keys} keys, {seconds:.1f} s")


def _path_camera(state: AppState, t: float) -> Camera:
    path = state.path.path(state.viewport[2:])
    if path.keyframes:
        return path.camera_at_time(t)
    i = int(round(t * path.fps))
    return path.camera_at(i % path.frame_count if state.path.loop else min(i, path.frame_count - 1))


def advance_playback(state: AppState) -> None:
    """Called once per frame before rendering: move the fake clock (t += 1/fps) and set the camera;
    playback stops at the end unless the path loops.

    Parameters
    ----------
    state : AppState
        The viewer's model.

    Returns
    -------
    None
    """
    ps = state.path
    if not ps.playing:
        return
    try:
        if ps.path(state.viewport[2:]).frame_count == 0:
            ps.playing = False
            return
        cam = _path_camera(state, ps.t)
    except ValueError as exc:
        ps.playing = False
        state.error(f"camera path: {exc}")
        return
    cam.ortho = False
    state.camera = _keep_world_up(state, cam)
    ps.t += 1.0 / ps.fps
    if ps.t > ps.duration + 1e-9 and not ps.loop:   # a looping path wraps inside the interpolation
        ps.t = ps.duration
        ps.playing = False


def seek_path(state: AppState, t: float) -> None:
    """Show the path's view at time ``t`` (the time slider).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    t : float
        Seconds.

    Returns
    -------
    None
    """
    ps = state.path
    if not ps.keyframes and ps.explicit is None:
        return
    ps.t = float(t)
    try:
        state.camera = _keep_world_up(state, _path_camera(state, ps.t))
    except ValueError as exc:
        state.error(f"camera path: {exc}")


def view_keyframe(state: AppState, key: Keyframe) -> None:
    """Look from keyframe ``key`` (turning about the scene's up axis afterwards).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    key : Keyframe

    Returns
    -------
    None
    """
    state.camera = _keep_world_up(state, Camera(position=key.position, target=key.look_at, up=key.up, fov_y=key.fov))


def set_keyframe_view(state: AppState, key: Keyframe) -> None:
    """Store the current view in keyframe ``key`` (its time stays).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    key : Keyframe

    Returns
    -------
    None
    """
    cam = state.camera
    if cam is not None:
        key.position, key.look_at = cam.position.copy(), cam.target.copy()
        key.up, key.fov = cam.true_up.copy(), cam.fov_y


def set_keyframe_time(state: AppState, key: Keyframe, t: float) -> bool:
    """Move ``key`` to time ``t`` (clamped to >= 0) unless another key has that time; the keys stay
    sorted by time.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    key : Keyframe
    t : float
        Seconds.

    Returns
    -------
    bool
        Whether the key moved.
    """
    ps = state.path
    t = max(0.0, float(t))
    if any(k is not key and k.t == t for k in ps.keyframes):
        return False
    key.t = t
    ps.keyframes.sort(key=lambda q: q.t)
    return True


def swap_keyframes(state: AppState, i: int, j: int) -> None:
    """Exchange the views of keys ``i`` and ``j``; the time slots stay (reordering in the list).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    i, j : int
        Key indices.

    Returns
    -------
    None
    """
    keys = state.path.keyframes
    if 0 <= i < len(keys) and 0 <= j < len(keys) and i != j:
        a, b = keys[i], keys[j]
        a.t, b.t = b.t, a.t
        keys[i], keys[j] = b, a


def stop_playback(state: AppState) -> None:
    """Stop playback and rewind to the start.

    Parameters
    ----------
    state : AppState
        The viewer's model.

    Returns
    -------
    None
    """
    state.path.playing, state.path.t = False, 0.0


def remove_keyframe(state: AppState, i: int) -> None:
    """Delete key ``i`` (the others keep their times).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    i : int
        Key index.

    Returns
    -------
    None
    """
    if 0 <= i < len(state.path.keyframes):
        state.path.keyframes.pop(i)


def clear_path(state: AppState) -> None:
    """Remove every keyframe and a loaded path (with its duration and render size); stop playback.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    """
    ps = state.path
    ps.keyframes.clear()
    ps.explicit = None
    ps.playing = False
    ps.seconds = ps.render_size = None


def save_path(state: AppState, path=None) -> Path | None:
    """Write the path as nerfstudio ``camera_path.json``.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    path : str or Path, optional
        Default: the panel's file field (``state.path.file``).

    Returns
    -------
    Path or None
        The file written; None when there is no path yet or writing failed (reported in the Log).
    """
    ps = state.path
    if not ps.keyframes and ps.explicit is None:
        state.error("save path: no keyframes yet (Record keyframe or Orbit path first)")
        return None
    try:
        out = write_camera_path(ps.file if path is None else path, ps.path(state.viewport[2:]))
    except (ValueError, OSError) as exc:
        state.error(f"save path: {exc}")
        return None
    state.info(f"camera path saved: {out}")
    return out


def load_path(state: AppState, path=None) -> bool:
    """Read a camera path; it keeps its fps, loop, seconds and render size.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    path : str or Path, optional
        Default: the panel's file field (``state.path.file``).

    Returns
    -------
    bool
        Whether it was read (a failure is reported in the Log).
    """
    ps = state.path
    try:
        cp = read_camera_path(ps.file if path is None else path)
    except (ValueError, OSError) as exc:
        state.error(f"load path: {exc}")
        return False
    ps.fps, ps.loop = cp.fps, cp.loop
    ps.seconds = cp.seconds if cp.seconds_given else None
    ps.render_size = (cp.render_width, cp.render_height)
    keys = cp.extra.get("splatview_keyframes") if isinstance(cp.extra, dict) else None
    if cp.keyframes:
        ps.keyframes, ps.explicit = list(cp.keyframes), None
    else:
        ps.keyframes, ps.explicit = [], cp
    ps.t = 0.0
    state.info(f"camera path loaded: {cp.frame_count} frames" + (" (keyframes)" if keys else ""))
    return True


# ============================================================================ cutting

def can_contour(ds) -> bool:
    """Whether cuts and iso-contours apply (see :func:`splatview.algorithms.extract.contour.contour_kind`).

    Parameters
    ----------
    ds : Dataset

    Returns
    -------
    bool
    """
    from splatview.algorithms.extract.contour import contour_kind
    return contour_kind(ds) is not None


def plane_from_offset(bounds, normal, frac: float) -> tuple[np.ndarray, np.ndarray]:
    """The plane with ``normal`` through fraction ``frac`` of ``bounds`` along it.

    Parameters
    ----------
    bounds : array_like, shape (2, 3)
    normal : array_like, shape (3,)
    frac : float
        0: the box corner lowest along the normal, 1: the highest.

    Returns
    -------
    point : ndarray, shape (3,)
    normal : ndarray, shape (3,), unit length
    """
    b = np.asarray(bounds, np.float64)
    n = np.asarray(normal, np.float64)
    n = n / (np.linalg.norm(n) or 1.0)
    corners = np.array([[x, y, z] for x in b[:, 0] for y in b[:, 1] for z in b[:, 2]])
    d = corners @ n
    t = d.min() + frac * (d.max() - d.min())
    c = (b[0] + b[1]) / 2
    return c + (t - c @ n) * n, n


def implicit_function(state: AppState) -> ImplicitFunction:
    """The Cutting panel's implicit function (``state.options.cutting.function``); the plane is the
    plane widget's.

    Parameters
    ----------
    state : AppState
        The viewer's model.

    Returns
    -------
    ImplicitFunction
        ``phi(points (N, 3)) -> (N,)``.

    Raises
    ------
    ValueError
        An unknown function or bad parameters (a zero normal, a negative radius).
    """
    from splatview.algorithms.extract import implicit
    o, w = state.options.cutting, state.plane_widget
    if o.function == "plane":
        return implicit.Plane.from_point_normal(w.point, w.normal)
    if o.function == "sphere":
        return implicit.Sphere(o.center, o.radius)
    if o.function == "cylinder":
        return implicit.Cylinder(o.center, o.axis, o.radius)
    if o.function == "quadric":
        return implicit.Quadric(*o.quadric)
    if o.function == "box":
        return implicit.Box(o.box_min, o.box_max)
    raise ValueError(f"implicit function must be one of plane, sphere, cylinder, quadric, box, got {o.function!r}")


def cut(state: AppState, layer: Layer, phi, label: str) -> Job:
    """The surface phi = 0 through ``layer``; of a cloud, its points where phi >= 0.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer
        The input layer (kept).
    phi : ImplicitFunction
        ``phi(points (N, 3)) -> (N,)``.
    label : str
        Names the job and the new layer.

    Returns
    -------
    Job
        The started job; its result arrives as new layers when the runner is polled.
    """
    from splatview.algorithms.extract.cutting import cut as cut_dataset
    ds = layer.dataset
    if isinstance(ds, PointCloud):      # a cloud has no cells to contour: keep the side where phi >= 0
        def clip(progress, cancel):
            progress(0.0, "clipping")
            return ds.subset(np.flatnonzero(phi(ds.points) >= 0))
        return run_job(state, f"clip {label}", clip, layer_name=f"{layer.name} clip {label}")

    def job(progress, cancel):
        return cut_dataset(ds, phi, progress=progress, cancel=cancel)
    return run_job(state, f"cut {label}", job, layer_name=f"{layer.name} cut {label}")


def cut_with_options(state: AppState, layer: Layer) -> Job | None:
    """:func:`cut` by the Cutting panel's function.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer
        The input layer (kept).

    Returns
    -------
    Job or None
        None when the function's parameters are bad (reported in the Log).
    """
    try:
        phi = implicit_function(state)
    except ValueError as exc:
        state.error(f"cut: {exc}")
        return None
    return cut(state, layer, phi, state.options.cutting.function)


def isosurface(state: AppState, layer: Layer, scalar: str, value: float) -> Job:
    """The iso-surface (iso-lines of a 2-D grid) ``scalar = value`` of ``layer``.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer
        The input layer (kept).
    scalar : str
        A point attribute.
    value : float

    Returns
    -------
    Job
        The started job; its result arrives as new layers when the runner is polled.
    """
    from splatview.algorithms.extract.contour import isosurface as iso
    ds = layer.dataset

    def job(progress, cancel):
        return iso(ds, scalar, value, progress=progress, cancel=cancel)
    return run_job(state, f"iso {scalar}={value:.4g}", job, layer_name=f"{layer.name} iso {scalar}={value:.4g}")


def brick(state: AppState, layer: Layer, extents, stride: int = 1) -> Job:
    """The grid's brick ``extents`` every ``stride`` points, drawn as its color-mapped boundary surface,
    plus the wireframe of the source extent (two layers).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer
        The input layer (kept).
    extents : sequence of three (lo, hi)
        Inclusive index ranges along i, j, k.
    stride : int

    Returns
    -------
    Job
        The started job; its result arrives as new layers when the runner is polled.
    """
    from splatview.algorithms.extract.cutting import brick_outline, extract_brick
    ds = layer.dataset
    (i, j, k) = [tuple(int(v) for v in e) for e in extents]
    label = f"{i[0]}:{i[1]},{j[0]}:{j[1]},{k[0]}:{k[1]}" + (f",{stride}" if stride != 1 else "")

    def job(progress, cancel):
        progress(0.0, "brick")
        out = extract_brick(ds, i, j, k, stride)
        return [(f"{layer.name} brick {label}", out), (f"{layer.name} extent", brick_outline(ds))]
    return run_job(state, f"brick {label}", job, volume_style="surface")


def slices(state: AppState, layer: Layer, axes, indices, time_index: int | None = None) -> Job:
    """One slice layer per axis in ``axes``.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer
        The input layer (kept).
    axes : sequence of int
        Axes 0, 1, 2 (x, y, z).
    indices : sequence of three int
        The grid index of each axis' slice.
    time_index : int, optional
        Of a grid with a time axis: the step the slices take.

    Returns
    -------
    Job
        The started job; its result arrives as new layers when the runner is polled.
    """
    from splatview.algorithms.extract.cutting import slice_axes, slice_axis
    ds = layer.dataset

    def job(progress, cancel):
        out = []
        for n, ax in enumerate(axes):
            progress(n / max(len(axes), 1), f"slice {AXES[ax]}")
            out.append((f"{layer.name} slice {AXES[ax]}={indices[ax]}", slice_axis(ds, AXES[ax], int(indices[ax]))))
        if time_index is not None and ds.times is not None:
            out = [(nm, slice_axes(s, {"t": int(time_index)})) for nm, s in out]
        return out
    return run_job(state, "slices", job)


def curve(state: AppState, layer: Layer, axes, indices) -> Job:
    """The grid line along the third axis through two fixed ones.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer
        The input layer (kept).
    axes : sequence of two int
        The fixed axes.
    indices : sequence of three int
        Grid index per axis.

    Returns
    -------
    Job
        The started job; its result arrives as new layers when the runner is polled.
    """
    from splatview.algorithms.extract.cutting import slice_axes
    ds = layer.dataset
    spec = {AXES[a]: int(indices[a]) for a in axes}
    label = ",".join(f"{k}={v}" for k, v in spec.items())

    def job(progress, cancel):
        return slice_axes(ds, spec)
    return run_job(state, f"curve {label}", job, layer_name=f"{layer.name} curve {label}")


def probe(state: AppState, source: Layer, target: Layer, at: str = "points") -> Job:
    """``source``'s attributes resampled at ``target``'s points or cell centres.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    source : Layer
        A grid or unstructured grid.
    target : Layer
        Where to sample.
    at : {'points', 'cells'}

    Returns
    -------
    Job
        The started job; its result arrives as new layers when the runner is polled.
    """
    from splatview.algorithms.extract.probe import probe as probe_dataset

    def job(progress, cancel):
        return probe_dataset(source.dataset, target.dataset, at=at, progress=progress, cancel=cancel)
    return run_job(state, f"probe {source.name} -> {target.name}", job,
                   layer_name=f"{target.name} probed from {source.name}")


# ============================================================================ selection

def select_points(state: AppState, layer: Layer, scalar: str, op: str, *, value=None, lo=None, hi=None,
                  tol=None) -> Job:
    """The points whose ``scalar`` satisfies ``op``, as a point cloud.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer
        The input layer (kept).
    scalar : str
    op : {'>=', '<=', 'approx', 'range'}
        Compare with ``value`` (``approx``: within ``tol``), or ``range``: lo <= scalar <= hi.
    value, lo, hi, tol : float, optional

    Returns
    -------
    Job
        The started job; its result arrives as new layers when the runner is polled.
    """
    from splatview.algorithms.extract import selection
    ds = layer.dataset
    desc = f"in [{lo:.4g}, {hi:.4g}]" if op == "range" else f"{'~' if op == 'approx' else op} {value:.4g}"

    def job(progress, cancel):
        return selection.select_points(ds, scalar, op, value, lo=lo, hi=hi, tol=tol, progress=progress, cancel=cancel)
    return run_job(state, "select points", job, layer_name=f"{layer.name} points {scalar} {desc}")


def select_points_with_options(state: AppState, layer: Layer) -> Job:
    """:func:`select_points` by the Selection panel's attribute and predicate.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer
        The input layer (kept).

    Returns
    -------
    Job
        The started job; its result arrives as new layers when the runner is polled.
    """
    o = state.options.selection
    if o.op == "range":
        return select_points(state, layer, o.scalar, o.op, lo=o.lo, hi=o.hi)
    return select_points(state, layer, o.scalar, o.op, value=o.value, tol=o.tol if o.op == "approx" else None)


def select_cells(state: AppState, layer: Layer, scalar: str, lo: float, hi: float, criterion: str = "any") -> Job:
    """The cells with ``scalar`` in [lo, hi] by ``criterion``.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer
        The input layer (kept).
    scalar : str
    lo, hi : float
    criterion : {'any', 'all', 'center'}
        At one vertex, at all vertices, or at the cell centre.

    Returns
    -------
    Job
        The started job; its result arrives as new layers when the runner is polled.
    """
    from splatview.algorithms.extract import selection
    ds = layer.dataset

    def job(progress, cancel):
        return selection.select_cells(ds, scalar, lo, hi, criterion, progress=progress, cancel=cancel)
    return run_job(state, "select cells", job,
                   layer_name=f"{layer.name} cells {scalar} in [{lo:.4g}, {hi:.4g}] ({criterion})")


def select_by_gradient(state: AppState, layer: Layer, scalar: str, min_magnitude: float) -> Job:
    """The grid points where ``|grad scalar| >= min_magnitude``.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer
        The input layer (kept).
    scalar : str
        A point attribute of a uniform or rectilinear grid.
    min_magnitude : float

    Returns
    -------
    Job
        The started job; its result arrives as new layers when the runner is polled.
    """
    from splatview.algorithms.extract import selection
    ds = layer.dataset

    def job(progress, cancel):
        return selection.select_by_gradient(ds, scalar, min_magnitude, progress=progress, cancel=cancel)
    return run_job(state, "select by gradient", job, layer_name=f"{layer.name} |grad {scalar}| >= {min_magnitude:.4g}")


def components(state: AppState, layer: Layer, connectivity: str = "vertex", mode: str = "all",
               min_size: int | None = None, seed_point=None) -> Job | None:
    """Connected components of ``layer``'s cells.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer
        The input layer (kept).
    connectivity : {'vertex', 'edge', 'face'}
        What neighbouring cells share.
    mode : {'all', 'largest', 'min_size', 'seed'}
        All labelled, the largest, those of ``min_size`` cells or more, or the one containing ``seed_point``.
    min_size : int, optional
    seed_point : array_like, shape (3,), optional
        The picked point (mode ``seed``).

    Returns
    -------
    Job or None
        The started job; None when the input cannot be used (the reason is in the Log).
    """
    from splatview.algorithms.extract import selection
    ds = layer.dataset
    kw = {}
    if mode == "min_size":
        kw["min_size"] = int(min_size)
    if mode == "seed":
        if seed_point is None:
            state.error("components: pick a point first (double-click or Ctrl+click in the view)")
            return None
        kw["seed_point"] = np.asarray(seed_point, np.float64)

    def job(progress, cancel):
        return selection.connected_components(ds, connectivity, mode, progress=progress, cancel=cancel, **kw)
    return run_job(state, f"components ({mode})", job, layer_name=f"{layer.name} components {mode}")


# ============================================================================ processing

def _cloud_of(ds) -> PointCloud | None:
    if isinstance(ds, PointCloud):
        return ds
    if isinstance(ds, TriangleMesh):
        return PointCloud(ds.points, colors=ds.colors, point_data=ds.point_data)
    return None


def estimate_normals(state: AppState, layer: Layer, k: int, orient: str = "mst") -> Job | None:
    """PCA normals from ``k`` neighbours, oriented consistently along a minimum spanning tree (``orient``
    ``"mst"``, :func:`splatview.algorithms.reconstruct.normals.estimate_normals`): a copy of the cloud (of a
    mesh's vertices) with normals and the point attributes ``flatness`` and ``normal_component``.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer
        The input layer (kept).
    k : int
    orient : {"mst", "centroid", "none"}
        How the normals are oriented (existing normals are replaced).

    Returns
    -------
    Job or None
        The started job; None when the input cannot be used (the reason is in the Log).
    """
    from splatview.algorithms.reconstruct.normals import estimate_normals as estimate
    src = _cloud_of(layer.dataset)
    if src is None:
        state.error(f"normals: {layer.name} is not a point cloud or mesh")
        return None

    def job(progress, cancel):
        return estimate(src, k=k, orient=orient, keep_existing=False, progress=progress, cancel=cancel)
    suffix = "" if orient == "mst" else f" {orient}"
    return run_job(state, f"normals k={k}{suffix}", job, layer_name=f"{layer.name} normals k={k}{suffix}")


def estimate_radii(state: AppState, layer: Layer, k: int, scale: float = 1.0) -> Job | None:
    """Splat radii: ``scale`` times the distance to the ``k``-th neighbour.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer
        The input layer (kept).
    k : int
    scale : float

    Returns
    -------
    Job or None
        The started job; None when the input cannot be used (the reason is in the Log).
    """
    from splatview.algorithms.points.splats import knn_radii
    src = _cloud_of(layer.dataset)
    if src is None:
        state.error(f"radii: {layer.name} is not a point cloud or mesh")
        return None

    def job(progress, cancel):
        return src.replace(radii=knn_radii(src.points, k=k, scale=scale, progress=progress, cancel=cancel))
    return run_job(state, f"radii k={k}", job, layer_name=f"{layer.name} radii k={k}")


def sample_surface(state: AppState, layer: Layer, n: int, noise: float = 0.0) -> Job | None:
    """``n`` points sampled uniformly on a triangle mesh (seed 0), displaced by ``noise`` along the normal.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer
        The input layer (kept).
    n : int
    noise : float
        Gaussian displacement along the normal, std as a fraction of the bounding-box diagonal.

    Returns
    -------
    Job or None
        The started job; None when the input cannot be used (the reason is in the Log).
    """
    from splatview.algorithms.points.sampling import sample_surface as sample
    if not isinstance(layer.dataset, TriangleMesh):
        state.error(f"sampling: {layer.name} is not a triangle mesh")
        return None
    mesh = layer.dataset

    def job(progress, cancel):
        return sample(mesh, n, seed=0, noise=noise, progress=progress, cancel=cancel)
    return run_job(state, f"sample {n}", job, layer_name=f"{layer.name} samples {n}")


# ============================================================================ triangulate

def generate_sites(state: AppState, source: str, n: int = 600, seed: int = 0) -> Layer | None:
    """A layer of generated sites (:mod:`splatview.assets.sites`) in the plane z = 0, selected, drawn as
    points (fixed pixel size: the results drawn with them stay visible); the layer made by an earlier call
    with the same arguments is reused while it exists.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    source : {"uniform", "centre_dense", "polygon"}
        Uniform in the unit square, denser toward its centre (the text's Fig. 8.3), or the polygon outline
        with two holes and a constraint segment (its segments as line cells).
    n, seed : int
        Number of sites and random seed (the polygon takes neither).

    Returns
    -------
    Layer or None
        None for an unknown source or a bad count (reported in the Log).
    """
    from splatview.assets import sites
    name = "polygon with holes" if source == "polygon" else f"{source} sites {n} seed {seed}"
    for i, ly in enumerate(state.layers):
        if ly.name == name:
            state.selected = i
            return ly
    try:
        if source == "polygon":
            v, s, _ = sites.polygon_with_holes()
            ds = UnstructuredGrid.from_cells(np.c_[v, np.zeros(len(v))], {"line": s})
        else:
            make = {"uniform": sites.uniform_sites, "centre_dense": sites.centre_dense_sites}[source]
            ds = sites.sites_cloud(make(n, seed=seed), seed=seed)
    except (KeyError, DatasetError) as exc:
        state.error(f"sites: {exc if isinstance(exc, DatasetError) else f'unknown source {source!r}'}")
        return None
    return add_layer(state, name, ds, mode="points" if isinstance(ds, PointCloud) else None)


def _angle_report(points, triangles) -> str:
    from splatview.algorithms.triangulate.sites import triangle_angles
    if len(triangles) == 0:
        return "no triangles"
    a = triangle_angles(np.asarray(points, np.float64), np.asarray(triangles))
    return f"angles {a.min():.2f}°..{a.max():.2f}°"


def _delaunay_2d_job(ds, lift: bool, progress, cancel):
    """Delaunay 2D of the sites' x, y; with ``lift`` and a varying z the vertices keep their z (2.5-D)."""
    from splatview.algorithms.triangulate.delaunay2d import delaunay_2d, delaunay_2d_arrays
    from splatview.algorithms.triangulate.sites import prepare_sites
    pts = np.asarray(ds.points, np.float64)
    flat = prepare_sites(pts, None)[0].shape[1] == 2
    if flat or not lift:
        mesh = delaunay_2d(ds, dims=None if flat else 2, progress=progress, cancel=cancel)
    else:
        tr = delaunay_2d_arrays(pts[:, :2], progress=progress, cancel=cancel)
        mesh = TriangleMesh(pts[tr.point_index], tr.simplices,
                            point_data={k: np.asarray(v)[tr.point_index] for k, v in ds.point_data.items()})
    return [("delaunay 2D", mesh, {})], (f"{mesh.n_faces:,} triangles | Steiner points 0 | "
                                         f"{_angle_report(mesh.points, mesh.faces)} | "
                                         f"duplicates {ds.n_points - mesh.n_points}")


def _delaunay_3d_job(ds, progress, cancel):
    from splatview.algorithms.core.cells import TET_FACES
    from splatview.algorithms.core.datasets import CellType
    from splatview.algorithms.triangulate.delaunay3d import delaunay_3d
    ug = delaunay_3d(ds, progress=progress, cancel=cancel)
    tets = ug.cells_of_type(CellType.TETRA)[1]
    return [("delaunay 3D", ug, {})], (f"{ug.n_cells:,} tetrahedra | Steiner points 0 | face "
                                       f"{_angle_report(ug.points, tets[:, TET_FACES].reshape(-1, 3))} | "
                                       f"duplicates {ds.n_points - ug.n_points}")


def _voronoi_job(ds, progress, cancel):
    from splatview.algorithms.triangulate.sites import prepare_sites
    from splatview.algorithms.triangulate.voronoi import voronoi_2d, voronoi_3d
    progress(0.0, "voronoi")
    if prepare_sites(np.asarray(ds.points, np.float64), None)[0].shape[1] == 2:
        ug = voronoi_2d(ds)
        n_sites = len(np.unique(ug.cell_data["site"]))
        return [("voronoi 2D", ug, {"scalar": "area"})], (
            f"{ug.n_cells:,} cells, {int(np.count_nonzero(ug.cell_data['unbounded']))} unbounded (clipped) | "
            f"duplicates {ds.n_points - n_sites}")
    ug = voronoi_3d(ds)
    return [("voronoi 3D", ug, {"scalar": "volume"})], (
        f"{len(np.unique(ug.cell_data['site'])):,} bounded cells as {ug.n_cells:,} tetrahedra")


def _quality_job(ds, o, progress, cancel):
    from splatview.algorithms.triangulate.quality import quality_triangulate
    from splatview.algorithms.triangulate.sites import prepare_sites
    from splatview.assets.sites import polygon_with_holes_pslg
    if o.source == "polygon":
        src, dims, n_in = polygon_with_holes_pslg(), None, None
    else:
        flat = prepare_sites(np.asarray(ds.points, np.float64), None)[0].shape[1] == 2
        src, dims, n_in = ds, None if flat else 2, ds.n_points
    mesh, res = quality_triangulate(src, min_angle=o.min_angle, max_area=o.max_area if o.max_area > 0 else None,
                                    dims=dims, progress=progress, cancel=cancel)
    kept = int(np.count_nonzero(np.asarray(res.point_index) >= 0))
    dup = f" | duplicates {n_in - kept}" if n_in is not None else ""
    return [(f"quality {o.min_angle:g}°", mesh, {})], (
        f"{mesh.n_faces:,} triangles | Steiner points {res.n_steiner:,} | angles {res.min_angle:.2f}°.."
        f"{res.max_angle:.2f}°{dup}")


def _diagram_job(ds, o, progress, cancel):
    from splatview.algorithms.triangulate.metric import metric_diagram
    image, lines = metric_diagram(ds, metric=o.metric, weight=o.weight or None, dims=tuple(o.dims),
                                  progress=progress, cancel=cancel)
    n = len(np.unique(np.asarray(image.point_data["site"])))
    return [(f"{o.metric} labels", image, {"scalar": "site", "visible": False}),
            (f"{o.metric} boundaries", lines, {})], (
        f"{o.metric} diagram {image.dims[0]}x{image.dims[1]} | {n} of {ds.n_points} sites own grid points")


def _interpolate_job(ds, o, progress, cancel):
    from splatview.algorithms.triangulate.interpolate import height_field, interpolate_to_image
    image = interpolate_to_image(ds, o.scalar, method=o.interpolation, kernel=o.kernel, dims=tuple(o.dims),
                                 progress=progress, cancel=cancel)
    valid = np.asarray(image.point_data["valid"]).astype(bool)
    vals = np.asarray(image.point_data[o.scalar])[valid]
    b = image.bounds
    span = float(np.ptp(vals)) if vals.size else 0.0
    scale = 0.25 * float(max(b[1, 0] - b[0, 0], b[1, 1] - b[0, 1])) / span if span > 0 else 1.0
    mesh = height_field(image, o.scalar, scale=scale)
    label = o.interpolation if o.interpolation != "rbf" else f"rbf {o.kernel}"
    return [(f"{o.scalar} {label}", image, {"visible": False}),
            (f"{o.scalar} {label} height", mesh,
             {"scalar": o.scalar if o.scalar in mesh.point_data else f"{o.scalar}_value"})], (
        f"{int(valid.sum()):,} of {valid.size:,} grid points defined | height scale {scale:.3g}")


def _triangulate_checks(state: AppState, ly: Layer, o) -> str | None:
    """Why the Triangulate panel's run cannot start on ``ly`` (None when it can)."""
    ds = ly.dataset
    if o.method not in ("delaunay_2d", "delaunay_3d", "voronoi", "quality", "diagram", "interpolate"):
        return f"unknown method {o.method!r}"
    if isinstance(ds, ImageData) or ds.n_points == 0:
        return f"{ly.name} has no scattered points"
    if o.method == "diagram" and o.metric in ("additive", "multiplicative") and not o.weight:
        return f"the {o.metric} metric needs a weight attribute"
    for name in ((o.weight,) if o.method == "diagram" and o.weight else ()) + \
            ((o.scalar,) if o.method == "interpolate" else ()):
        if name not in ds.point_data and name not in ("x", "y", "z"):
            return f"{ly.name} has no point attribute {name!r}"
    return None


def _show_diagram(state: AppState, ly: Layer, o, labels: Layer | None) -> None:
    """Draw the sites layer as the metric diagram (the GPU ``"diagram"`` mode: regions under the metric); a
    layer that mode cannot draw (not a cloud, too many sites) shows the CPU labels layer instead."""
    from ..render_geometry import MAX_DIAGRAM_SITES
    if isinstance(ly.dataset, PointCloud) and ly.dataset.n_points <= MAX_DIAGRAM_SITES:
        set_layer_mode(state, ly, "diagram")
        ly.diagram_metric = o.metric
        ly.diagram_weight = o.weight or None
    elif labels is not None:
        labels.visible = True
        state.info(f"triangulate: {ly.name} is drawn by its raster labels (the diagram mode draws clouds of at "
                   f"most {MAX_DIAGRAM_SITES:,} sites)")


def clip_layer(state: AppState, layer: Layer) -> None:
    """Clip the view through the middle of ``layer`` by the Cutting panel's plane (live clip on; the plane
    keeps the panel's normal): the inside of a tetrahedral grid shows.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer

    Returns
    -------
    None
    """
    o, w = state.options.cutting, state.plane_widget
    o.function, o.offset, o.live_clip = "plane", 0.5, True
    w.set(*plane_from_offset(layer.dataset.bounds, o.normal, 0.5))
    state.settings.clip_planes = (w.clip_plane(),)


def triangulate(state: AppState, layer: Layer | None = None) -> Job | None:
    """The Triangulate panel's run (``state.options.triangulate``): on ``layer`` (default the selected one),
    or on a new layer of generated sites when the source is a generator. The results arrive as new layers
    drawn over the sites (a metric diagram also draws the sites layer in the ``"diagram"`` mode, 3-D results
    get the live clip plane); the report (Steiner points, angle range, duplicates) goes to
    ``options.triangulate.report`` and the Log.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer, optional
        The sites (ignored for generated sites).

    Returns
    -------
    Job or None
        The started, cancellable job; None when it cannot start (the reason is in the Log).
    """
    o = state.options.triangulate
    ly = generate_sites(state, o.source, o.n, o.seed) if o.source != "layer" else (layer or state.current)
    if ly is None:
        if o.source == "layer":
            state.error("triangulate: select a layer of sites, or pick a generator")
        return None
    why = _triangulate_checks(state, ly, o)
    if why:
        state.error(f"triangulate: {why}")
        return None
    ds = ly.dataset
    opts = type(o)(**{**o.__dict__, "dims": list(o.dims)})     # the values at the click, not later edits
    work = {"delaunay_2d": lambda p, c: _delaunay_2d_job(ds, opts.lift, p, c),
            "delaunay_3d": lambda p, c: _delaunay_3d_job(ds, p, c),
            "voronoi": lambda p, c: _voronoi_job(ds, p, c),
            "quality": lambda p, c: _quality_job(ds, opts, p, c),
            "diagram": lambda p, c: _diagram_job(ds, opts, p, c),
            "interpolate": lambda p, c: _interpolate_job(ds, opts, p, c)}[opts.method]

    def on_result(result):
        layers, report = result
        added = [add_layer(state, f"{ly.name} {nm}", res, **kw) for nm, res, kw in layers]
        o.report = report
        state.info(f"triangulate: {report}")
        if opts.method == "diagram":
            _show_diagram(state, ly, opts, next((a for a in added if isinstance(a.dataset, ImageData)), None))
        if opts.clip and added and isinstance(added[-1].dataset, UnstructuredGrid) and \
                opts.method in ("delaunay_3d", "voronoi") and float(np.ptp(added[-1].dataset.points[:, 2])) > 0:
            clip_layer(state, added[-1])

    o.report = ""
    return run_job(state, f"triangulate {opts.method}", work, on_result=on_result)


# ============================================================================ reconstruct

def _reconstruct_input(state: AppState, layer: Layer | None, who: str) -> Layer | None:
    ly = layer or state.current
    if ly is None:
        state.error(f"{who}: select a point cloud or mesh layer")
        return None
    if not isinstance(ly.dataset, (PointCloud, TriangleMesh)) or ly.dataset.n_points == 0:
        state.error(f"{who}: {ly.name} is not a point cloud or mesh with points")
        return None
    return ly


def _keep_defaults(o, ly: Layer, method: str, derived: dict, used: dict | None = None) -> None:
    """Record the data-derived defaults of ``method`` for ``ly`` (and the values a run used) in the options."""
    if o.for_uid != ly.uid:
        o.values, o.suggested, o.for_uid = {}, {}, ly.uid
    o.suggested[method] = dict(derived)
    o.values[method] = dict(used if used is not None else derived)


def reconstruct_defaults(state: AppState, layer: Layer | None = None, method: str | None = None) -> Job | None:
    """Fill the Reconstruct panel's parameters of ``method`` (default ``options.reconstruct.method``) with the
    defaults derived from ``layer``'s points (:func:`~splatview.algorithms.reconstruct.methods.method_defaults`,
    in a job: the spacing of 10^6 points takes a moment; cached with the dataset).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer, optional
        Default the selected layer.
    method : str, optional
        A reconstruction method name.

    Returns
    -------
    Job or None
        None when the input cannot be used (the reason is in the Log).
    """
    from splatview.algorithms.reconstruct.methods import METHODS, method_defaults
    o = state.options.reconstruct
    method = method or o.method
    ly = _reconstruct_input(state, layer, "reconstruct defaults")
    if ly is None:
        return None
    if method not in METHODS:
        state.error(f"reconstruct: unknown method {method!r} (choices: {', '.join(METHODS)})")
        return None
    ds = ly.dataset

    def on_result(derived):
        _keep_defaults(o, ly, method, derived)
        state.info(f"reconstruct {method} defaults for {ly.name}: " + ", ".join(
            f"{k}={_param_text(v)}" for k, v in derived.items()))
    return run_job(state, f"reconstruct defaults {method}", lambda p, c: method_defaults(ds, method),
                   on_result=on_result)


def _param_text(v) -> str:
    if v is None:
        return "auto"
    if isinstance(v, (tuple, list)):
        return ",".join(_param_text(x) for x in v)
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _reconstruct_report(results, cloud, compare: bool, step) -> str:
    """The metrics of each mesh result (and, for a single mesh, its distance to the input points)."""
    from splatview.algorithms.reconstruct.methods import summarize
    meshes = [(nm, ds) for nm, ds in results if isinstance(ds, TriangleMesh)]
    parts = []
    for i, (nm, mesh) in enumerate(meshes):
        step(i / max(len(meshes), 1), f"metrics {nm}")
        lines = summarize(mesh, cloud if compare and len(meshes) == 1 else None,
                          progress=step.sub(i / len(meshes), (i + 1) / len(meshes)))
        parts.append((f"{nm}: " if len(meshes) > 1 else "") + ", ".join(lines))
    labelled = next((ds for _, ds in results if isinstance(ds, PointCloud)), None)
    if labelled is not None and "surface" in labelled.point_data:
        lab = np.asarray(labelled.point_data["surface"])
        parts.append(f"{len(meshes)} surfaces, {int(np.count_nonzero(lab < 0)):,} outliers of {len(lab):,} points")
    return " | ".join(parts) if parts else "no result"


def reconstruct(state: AppState, layer: Layer | None = None) -> Job | None:
    """The Reconstruct panel's Run (``state.options.reconstruct``): the method on ``layer`` (default the
    selected one) with the panel's parameters (those not set come from the data,
    :func:`~splatview.algorithms.reconstruct.methods.run_method`). The result arrives as new layers beside the
    cloud, which stays selected: one mesh, or for ``patches`` one mesh per surface and the cloud coloured by
    ``surface``; the metrics (triangles, boundary and non-manifold edges, genus, minimum angle, Chamfer /
    Hausdorff distance to the input points as fractions of the diagonal) go to ``options.reconstruct.report``
    and the Log, and the values used to the panel's parameters.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer, optional
        The cloud (or mesh, whose vertices are used).

    Returns
    -------
    Job or None
        The started, cancellable job; None when it cannot start (the reason is in the Log).
    """
    from splatview.algorithms.core.progress import Stepper
    from splatview.algorithms.reconstruct.methods import METHODS, check_params, input_cloud, method_defaults, run_method
    o = state.options.reconstruct
    ly = _reconstruct_input(state, layer, "reconstruct")
    if ly is None:
        return None
    method, ds, compare = o.method, ly.dataset, o.compare
    if method not in METHODS:
        state.error(f"reconstruct: unknown method {method!r} (choices: {', '.join(METHODS)})")
        return None
    try:
        given = check_params(method, o.values.get(method) if o.for_uid == ly.uid else None)
    except DatasetError as exc:
        state.error(f"reconstruct: {exc}")
        return None

    def work(progress, cancel):
        step = Stepper(progress, cancel)
        derived = method_defaults(ds, method)
        results = run_method(ds, method, given, progress=step.sub(0.0, 0.9), cancel=cancel)
        report = _reconstruct_report(results, input_cloud(ds), compare, step.sub(0.9, 1.0))
        return results, derived, {**derived, **given}, report

    def on_result(result):
        results, derived, used, report = result
        for nm, res in results:
            labelled = isinstance(res, PointCloud) and "surface" in res.point_data
            add_layer(state, f"{ly.name} {nm}", res, **({"scalar": "surface", "mode": "points"} if labelled else {}))
        _keep_defaults(o, ly, method, derived, used)
        if ly in state.layers:              # the input stays selected: the panel shows what was used
            state.selected = state.layers.index(ly)
        o.report = report
        state.info(f"reconstruct {method}: {report}")

    o.report = ""
    return run_job(state, f"reconstruct {method}", work, on_result=on_result)


# ============================================================================ mesh processing

def _mesh_layer(state: AppState, layer: Layer | None, who: str, any_dataset: bool = False) -> Layer | None:
    ly = layer or state.current
    if ly is None:
        state.error(f"{who}: select a {'layer' if any_dataset else 'triangle mesh layer'}")
        return None
    if any_dataset:
        if ly.dataset.n_points == 0:
            state.error(f"{who}: {ly.name} has no points")
            return None
    elif not isinstance(ly.dataset, TriangleMesh) or ly.dataset.n_faces == 0:
        state.error(f"{who}: {ly.name} is not a triangle mesh with triangles")
        return None
    return ly


def _transform_request(o) -> dict:
    """The keyword arguments of :func:`~splatview.algorithms.mesh.operations.run_transform` for the panel's
    transform."""
    kind = o.transform
    if kind in ("translate", "rotate", "matrix"):
        return {kind: list(getattr(o, kind))}
    if kind == "scale":
        return {"scale": list(o.scale)}
    if kind == "taper":
        return {"axis": o.axis, "factor": float(o.factor)}
    if kind in ("twist", "bend"):
        return {"axis": o.axis, "angle": float(o.angle)}
    return {"attribute": o.warp_attribute or None, "factor": float(o.warp_factor)}


def _mesh_run(o, ds, op: str):
    """``(label, spec name or None, run(progress, cancel) -> OperationResult)`` of the panel's operation."""
    from splatview.algorithms.mesh import operations as ops
    if op == "transform":
        kind, kw = o.transform, _transform_request(o)
        return kind, None, lambda p, c: ops.run_transform(ds, kind, **kw)
    if op == "simplify":
        method = o.simplify_method
        spec = ops.SIMPLIFY_METHODS.get(method)
        if spec is None:
            raise DatasetError(f"unknown simplification method {method!r} (choices: {', '.join(ops.SIMPLIFY_METHODS)})")
        params = {k: spec.param(k).check(v, method) for k, v in o.values.get(method, {}).items() if v is not None}
        aim = {"target": float(o.target)} if o.aim == "target" else {"faces": int(o.faces)} \
            if o.aim == "faces" else {"epsilon": o.epsilon if o.epsilon is not None
                                      else ops.ENVELOPE_FRACTION * ops.diagonal(ds)}
        for key in ("target", "faces", "epsilon"):
            params.pop(key, None)
        return method, method, lambda p, c: ops.run_simplify(method, ds, **aim, **params, progress=p, cancel=c)
    name = {"smooth": f"smooth:{o.smooth_method}", "subdivide": "adaptive" if o.adaptive else "subdivide"}.get(op, op)
    spec = ops.operation_spec(name)           # unknown names and bad values: in the Log before any job
    params = {k: spec.param(k).check(v, spec.name) for k, v in o.values.get(name, {}).items() if v is not None}
    label = {"smooth": o.smooth_method, "subdivide": "adaptive" if o.adaptive else "loop"}.get(op, op)
    return label, name, lambda p, c: ops.run_operation(name, ds, params, progress=p, cancel=c)


def curvature_range(values) -> tuple[float, float]:
    """A symmetric colormap range for a curvature attribute: +- its 98th percentile of absolute values (the
    few extreme values at creases and spikes do not wash the map out).

    Parameters
    ----------
    values : (N,) array

    Returns
    -------
    (float, float)
        ``(-a, a)`` with ``a > 0``.
    """
    a = np.abs(np.asarray(values, np.float64))
    a = a[np.isfinite(a)]
    m = float(np.percentile(a, 98)) if len(a) else 0.0
    return (-m, m) if m > 0 else (-1.0, 1.0)


def color_by_curvature(state: AppState, layer: Layer | None = None, kind: str | None = None) -> bool:
    """Colour a mesh layer that carries ``mean_curvature`` / ``gaussian_curvature`` by one of them, on a
    diverging colormap with a symmetric range (:func:`curvature_range`).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer, optional
        Default the selected layer.
    kind : str, optional
        ``"mean"`` or ``"gaussian"`` (default ``options.mesh.curvature``).

    Returns
    -------
    bool
        False when the layer has no such attribute (the reason is in the Log).
    """
    ly = layer or state.current
    kind = kind or state.options.mesh.curvature
    name = f"{kind}_curvature"
    if ly is None or name not in getattr(ly.dataset, "point_data", {}):
        state.error(f"curvature: {'no layer selected' if ly is None else ly.name + ' has no ' + name} "
                    f"(run the curvature operation first)")
        return False
    ly.scalar, ly.colormap = name, "coolwarm"
    ly.scalar_range = curvature_range(ly.dataset.point_data[name])
    ly.touch()
    return True


def mesh_process(state: AppState, layer: Layer | None = None, operation: str | None = None) -> Job | None:
    """The Mesh processing panel's Run (``state.options.mesh``): the operation (default ``options.mesh.operation``:
    simplify, smooth, curvature, subdivide, remesh or transform) on ``layer`` (default the selected one) with
    the panel's parameters (those not set come from the data, :mod:`splatview.algorithms.mesh.operations`),
    then the before/after metrics (faces, vertices, boundary and non-manifold edges, minimum angle, Hausdorff
    distance). The result arrives as a new layer beside the input, which stays selected (a progressive mesh's
    level is selected instead, for its LOD slider); curvature is shown as a colormap; the metrics go to
    ``options.mesh.report`` and the Log.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer, optional
        A triangle mesh (any dataset for transform).
    operation : str, optional
        One of :data:`~splatview.app.viewer.options.MESH_OPERATIONS`.

    Returns
    -------
    Job or None
        The started, cancellable job; None when it cannot start (the reason is in the Log).
    """
    from splatview.algorithms.core.progress import Stepper
    from splatview.algorithms.mesh.operations import describe_values, summarize, summary_lines
    o = state.options.mesh
    op = operation or o.operation
    ly = _mesh_layer(state, layer, f"mesh {op}", any_dataset=op == "transform")
    if ly is None:
        return None
    ds, hausdorff = ly.dataset, o.hausdorff and op not in ("transform", "curvature")
    try:
        label, _, run = _mesh_run(o, ds, op)
    except DatasetError as exc:
        state.error(f"mesh {op}: {exc}")
        return None

    def work(progress, cancel):
        step = Stepper(progress, cancel)
        res = run(step.sub(0.0, 0.85), cancel)
        summary = summarize(ds, res.mesh, hausdorff=hausdorff, progress=step.sub(0.85, 1.0), cancel=cancel)
        return res, summary

    def on_result(result):
        res, summary = result
        kw = {}
        if op == "curvature":
            name = f"{o.curvature}_curvature"
            kw = {"scalar": name, "colormap": "coolwarm", "scalar_range": curvature_range(res.mesh.point_data[name])}
        new = add_layer(state, f"{ly.name} {label}", res.mesh, **kw)
        for uid in [u for u in o.lod if state.layer_index(u) is None]:
            del o.lod[uid]                  # progressive meshes of deleted layers
        if res.progressive is not None:
            o.lod[new.uid] = {"pm": res.progressive, "cursor": res.progressive.cursor(new.dataset.n_faces),
                              "faces": new.dataset.n_faces, "source": ds}
        elif ly in state.layers:            # the input stays selected
            state.selected = state.layers.index(ly)
        o.summary = summary
        o.report = f"{label}: {describe_values(res)} | " + ", ".join(summary_lines(summary)) + \
            f" | {res.seconds:.2f} s"
        state.info(f"mesh {label}: {o.report}")

    o.report = ""
    return run_job(state, f"mesh {op} {label}", work, on_result=on_result)


def set_lod(state: AppState, layer: Layer | None, n_faces: int) -> int | None:
    """Move a progressive-mesh layer (made by the simplify operation's ``progressive`` method) to the level
    nearest ``n_faces`` on the render thread: the cursor splits or collapses only the vertices between the two
    levels and only this layer's geometry is rebuilt (interactive while dragging the LOD slider); the point
    attributes and colors of the input follow the level's vertices.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer or None
        Default the selected layer.
    n_faces : int
        The wanted face count (clamped to the progressive mesh's range).

    Returns
    -------
    int or None
        The level's face count; None when the layer has no progressive mesh (the reason is in the Log).
    """
    ly = layer or state.current
    entry = state.options.mesh.lod.get(ly.uid) if ly is not None else None
    if entry is None:
        state.error("LOD: the layer has no progressive mesh (simplify it with the progressive method)")
        return None
    pm = entry["pm"]
    n = int(min(max(int(n_faces), pm.n_faces_min), pm.n_faces_max))
    if n == entry["faces"] and ly.dataset.n_faces == n:
        return n
    v, f = entry["cursor"].move_to(n)
    src, ids = entry.get("source"), pm.vertex_ids[:len(v)]     # the input vertex of each level vertex
    colors = None if src is None or src.colors is None else np.asarray(src.colors)[ids]
    pd = {} if src is None else {k: np.asarray(a)[ids] for k, a in src.point_data.items()}
    ly.dataset = TriangleMesh(v, f, colors=colors, point_data=pd)
    if ly.scalar is not None and ly.scalar not in ly.dataset.point_data:
        ly.scalar = None
    ly.touch()
    entry["faces"] = len(f)
    return len(f)


# ============================================================================ skeleton

def _skeleton_entry(state: AppState, layer: Layer | None):
    ly = layer or state.current
    return ly, (state.options.skeleton.results.get(ly.uid) if ly is not None else None)


def _skeleton_report(entry: dict, n_kept: int, radius) -> str:
    from splatview.app.commands.skeleton import describe
    side = "outer" if entry["outer"] else "inner"
    return (f"{side}, min angle {entry['min_angle']:g}°, keep {entry['keep']:.3g}: "
            + describe(entry["samples"], entry["full"].n_points, n_kept, radius) + f" | {entry['seconds']:.2f} s")


def show_skeleton(state: AppState, layer: Layer | None = None, show: str | None = None) -> bool:
    """Draw a skeleton layer as its union of spheres (sphere mode: the balls' radii) or as its centres (points).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer, optional
        A layer made by :func:`skeleton` (default the selected one).
    show : str, optional
        ``"spheres"`` or ``"points"`` (default ``options.skeleton.show``).

    Returns
    -------
    bool
        False when the layer is not a skeleton (the reason is in the Log).
    """
    ly, entry = _skeleton_entry(state, layer)
    if entry is None:
        state.error("skeleton: the layer is not a skeleton (run the Skeleton panel first)")
        return False
    show = show or state.options.skeleton.show
    set_layer_mode(state, ly, "sphere" if show == "spheres" else "points")
    return True


def overlay_source(state: AppState, layer: Layer | None = None, on: bool | None = None) -> bool:
    """Show a skeleton's source over it or hide it. The renderer has no layer transparency, so the source is
    drawn as its samples (points mode, one light colour) over the union of spheres instead of a half-transparent
    surface; off hides the source.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer, optional
        A skeleton layer (default the selected one).
    on : bool, optional
        Default ``options.skeleton.overlay``.

    Returns
    -------
    bool
        False when the layer is not a skeleton or its source is gone (the reason is in the Log).
    """
    ly, entry = _skeleton_entry(state, layer)
    src = None if entry is None else next((x for x in state.layers if x.uid == entry["source_uid"]), None)
    if src is None:
        state.error("skeleton: no source layer to show over the skeleton")
        return False
    on = state.options.skeleton.overlay if on is None else bool(on)
    src.visible = on
    if on:
        set_layer_mode(state, src, "points")
        src.color = (0.92, 0.92, 0.95)
    else:
        src.mode, src.color = entry["source_display"]
    return True


def skeleton(state: AppState, layer: Layer | None = None) -> Job | None:
    """The Skeleton panel's Run (``state.options.skeleton``): the inner (or outer) surface skeleton of ``layer``
    (default the selected one; a cloud with normals or a triangle mesh) by the shrinking-ball method, balls below
    the stability angle dropped. The full result is kept so the simplification slider (:func:`set_skeleton_keep`)
    re-subsets it without recomputing; the kept centres arrive as a new layer drawn as spheres (or points), the
    source drawn over it (:func:`overlay_source`); the counts go to ``options.skeleton.report`` and the Log.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer, optional

    Returns
    -------
    Job or None
        The started, cancellable job; None when it cannot start (the reason is in the Log).
    """
    from splatview.app.commands.skeleton import check_keep, check_min_angle, check_source, compute, kept_rows
    o = state.options.skeleton
    ly = layer or state.current
    try:
        if ly is None:
            raise DatasetError("skeleton: select a point cloud with normals or a triangle mesh")
        check_source(ly.dataset, ly.name)
        min_angle = check_min_angle(o.min_angle, "stability angle")
        keep = check_keep(o.keep, "kept fraction")
    except DatasetError as exc:
        state.error(str(exc) if str(exc).startswith("skeleton") else f"skeleton: {exc}")
        return None
    ds, outer = ly.dataset, bool(o.outer)

    def work(progress, cancel):
        t0 = time.perf_counter()
        n, res, full = compute(ds, outer=outer, min_angle=min_angle, progress=progress, cancel=cancel)
        rows = kept_rows(res, keep)
        return n, res, full, rows, time.perf_counter() - t0

    def on_result(result):
        n, res, full, rows, seconds = result
        if full.n_points == 0:
            raise DatasetError("no centre passed the stability guard; try a smaller stability angle")
        new = add_layer(state, f"{ly.name} {'outer ' if outer else ''}skeleton", full.subset(rows),
                        mode="sphere", as_spheres=True)
        for uid in [u for u in o.results if state.layer_index(u) is None]:
            del o.results[uid]              # skeletons of deleted layers
        entry = {"result": res, "full": full, "samples": n, "outer": outer, "min_angle": min_angle,
                 "keep": keep, "seconds": seconds, "source_uid": ly.uid, "source_display": (ly.mode, ly.color)}
        o.results[new.uid] = entry
        show_skeleton(state, new, o.show)
        if o.overlay and ly in state.layers:
            overlay_source(state, new, True)
        o.report = _skeleton_report(entry, new.dataset.n_points, new.dataset.radii)
        state.info(f"skeleton: {o.report}")

    o.report = ""
    return run_job(state, f"skeleton {ly.name}", work, on_result=on_result)


def set_skeleton_keep(state: AppState, layer: Layer | None, keep: float) -> int | None:
    """Keep the fraction ``keep`` of the most important centres of a skeleton layer, re-subsetting its full
    result (no recomputation; on the render thread, so the slider is interactive).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    layer : Layer or None
        A layer made by :func:`skeleton` (default the selected one).
    keep : float
        In (0, 1].

    Returns
    -------
    int or None
        The layer's number of centres now; None when the layer is not a skeleton or ``keep`` is out of range
        (the reason is in the Log).
    """
    from splatview.app.commands.skeleton import check_keep, kept_rows
    ly, entry = _skeleton_entry(state, layer)
    if entry is None:
        state.error("skeleton: the layer is not a skeleton (run the Skeleton panel first)")
        return None
    try:
        keep = check_keep(keep, "kept fraction")
    except DatasetError as exc:
        state.error(f"skeleton: {exc}")
        return None
    if keep == entry["keep"]:
        return ly.dataset.n_points
    rows = kept_rows(entry["result"], keep)
    ly.dataset = entry["full"].subset(rows)
    ly.as_spheres = ly.mode == "sphere"
    ly.touch()
    entry["keep"] = keep
    state.options.skeleton.report = _skeleton_report(entry, ly.dataset.n_points, ly.dataset.radii)
    return ly.dataset.n_points

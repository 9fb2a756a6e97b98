"""Scripted scenarios for the imgui test engine (``splatview view --test-script NAME``, hidden option).

``algorithms``: opens the ``--test-file`` volume and clicks through the Cutting panel (plane cut,
iso-surface, brick, slices, the plane widget moved by a right drag) and the Selection panel (cells,
points, connected components), logging each result layer's type and counts.

``triangulate``: clicks Run in the Triangulate panel for Delaunay 2D, a metric diagram and quality meshing of
generated sites and for Delaunay 3D of a cube cloud (clipped by the plane), logging the layers and reports;
then starts a slow natural-neighbour interpolation and clicks the panel's Cancel.

``reconstruct``: on a sphere cloud without normals, clicks the Reconstruct panel's "Estimate normals", then on
the new layer "Defaults from data" and Run for Poisson (its trim set by the panel's button), ball pivoting and
the alpha shape, and on two crossing
planes with outliers Run for surface patches, logging the layers that arrive and the reports; then starts a
slow Poisson run and clicks the panel's Cancel.

``mesh``: on a torus mesh, draws the Mesh processing panel with every operation chosen, clicks its Run for
curvature (colormap), Taubin smoothing, Loop subdivision, remeshing, vertex clustering to a face target and a
rotation, logging the layers that arrive and the reports, and recolours the curvature layer by its Gaussian
curvature; then builds a progressive mesh and moves its LOD slider through a few levels (typed values and a
drag), logging the layer's face count and the triangles drawn at each; then starts a slow smoothing run and
clicks the panel's Cancel.

``skeleton``: on a torus mesh, clicks the Skeleton panel's Run, logging the skeleton layer (its centres, radii
and mode) and the source drawn over it; moves the simplification slider to a few typed fractions, logging the
layer's point count at each; switches to points and back; then starts a slow skeleton of a big oriented cloud
and clicks the panel's Cancel.

``smoke``: opens the ``--test-file`` through the drop callback (the path the file dialog and drag-and-drop
take), clicks every render mode in the Render panel, runs "Estimate normals" from the Processing panel as a
job and waits for its layer, starts a slow normals job (k = 256, 300k points) and clicks the status bar's Cancel, then
saves a screenshot and exits. Results go to ``--test-log`` as JSON (see ``ViewerApp.write_log``) and are
printed as ``scenario: ...`` lines.
"""
from __future__ import annotations

import time

import numpy as np

from . import commands

SCENARIOS = ("smoke", "algorithms", "triangulate", "reconstruct", "mesh", "skeleton")


def _wait(ctx, cond, timeout_s: float = 60.0) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if cond():
            return True
        if ctx.is_error():          # a failed action: later waits would only time out
            break
        ctx.yield_(1)
    return bool(cond())


def _click(ctx, ref: str, result) -> bool:
    """Click an item; a failed action is recorded (the test engine skips every later action after one)."""
    if ctx.is_error():
        return False
    ctx.item_click(ref)
    if ctx.is_error():
        result.setdefault("failed_clicks", []).append(ref)
        print(f"scenario: click failed: {ref}", flush=True)
        return False
    return True


def register(app, name: str) -> None:
    """Register scenario ``name`` with the imgui test engine and queue it (``register_tests`` callback).

    Parameters
    ----------
    app : ViewerApp
    name : str
        One of :data:`SCENARIOS`.
    """
    from imgui_bundle import hello_imgui, imgui
    if name not in SCENARIOS:
        raise ValueError(f"unknown test script {name!r} (have: {', '.join(SCENARIOS)})")
    engine = hello_imgui.get_imgui_test_engine()
    eio = imgui.test_engine.get_io(engine)
    eio.config_run_speed = imgui.test_engine.TestRunSpeed.fast    # teleport the mouse: few frames per click
    eio.config_log_to_tty = True
    eio.config_watchdog_warning = 120.0
    eio.config_watchdog_kill_test = 240.0
    test = imgui.test_engine.register_test(engine, "splatview", name)
    state, view = app.state, app.view
    result = app.scenario_args.setdefault("result", {})

    def say(msg):
        print(f"scenario: {msg}", flush=True)
        state.log(f"scenario {msg}")

    def run(ctx):
        try:
            {"smoke": _smoke, "algorithms": _algorithms, "triangulate": _triangulate, "reconstruct": _reconstruct,
             "mesh": _mesh, "skeleton": _skeleton}[name](ctx, app, state, view, result, say)
        except Exception as exc:  # noqa: BLE001 - report, then let the app exit normally
            import traceback
            result["exception"] = f"{type(exc).__name__}: {exc}"
            traceback.print_exc()
        finally:
            result["finished"] = True
            app.scenario_done = True
            if not app.screenshot:
                state.exit_requested = True

    test.test_func = run
    imgui.test_engine.queue_test(engine, test)


def _smoke(ctx, app, state, view, result, say):
    ctx.yield_(3)
    files = app.scenario_args.get("files") or []
    if not files:
        raise ValueError("smoke: needs --test-file")
    n0 = len(state.layers)
    app.on_drop(None, files[:1])                       # the drop callback's code path
    ok = _wait(ctx, lambda: len(state.layers) > n0 and not state.jobs.busy, 60)
    result["opened"] = ok
    say(f"opened {ok} layers={len(state.layers)}")
    ctx.yield_(3)

    app.focus("Render")
    ctx.yield_(2)
    modes = []
    for m in ("points", "gaussian", "sphere", "mesh", "disc"):
        _click(ctx, f"**/{m}##mode", result)
        ctx.yield_(3)
        stats = dict(view.renderer.last_stats)
        modes.append({"clicked": m, "mode": state.settings.mode, "splats": stats.get("splats", 0),
                      "triangles": stats.get("triangles", 0)})
        say(f"mode {m} -> {state.settings.mode} splats={stats.get('splats', 0)}")
    result["modes"] = modes

    app.focus("Processing")
    ctx.yield_(2)
    n1 = len(state.layers)
    _click(ctx, "**/Estimate normals", result)
    ok = _wait(ctx, lambda: len(state.layers) > n1 and not state.jobs.busy, 60)
    hist = [j for j in state.jobs.history if not j.name.startswith("splat attributes")]   # the panel's job
    result["job"] = {"ok": ok, "name": hist[-1].name if hist else None, "state": hist[-1].state if hist else None}
    result["layers_after_job"] = len(state.layers)
    say(f"job done {ok} layers={len(state.layers)}")

    # a slow job, cancelled from the status bar: normals with k = 256 on a hidden 300k-point cloud (~20 s of
    # work here, so it is certainly still running when the click lands, on any machine this runs on)
    from splatview.algorithms.core.datasets import PointCloud
    rng = np.random.default_rng(5)
    big = rng.normal(size=(300_000, 3)).astype(np.float32)
    big /= np.linalg.norm(big, axis=1, keepdims=True)
    keep_selected = state.selected
    commands.add_layer(state, "slow-input", PointCloud(big, normals=big, radii=np.full(len(big), 0.01, np.float32)),
                       visible=False)
    state.options.processing.normals_k = 256
    ctx.yield_(1)
    n2 = len(state.layers)
    _click(ctx, "**/Estimate normals", result)
    started = _wait(ctx, lambda: state.jobs.busy, 10)
    job = state.jobs.jobs[-1] if state.jobs.jobs else None
    frames_while_running = view.frame_index
    ctx.yield_(2)
    running = job is not None and job.active
    _click(ctx, "**/Cancel", result)
    t0 = time.monotonic()
    _wait(ctx, lambda: job is None or job in state.jobs.history, 60)   # finished and delivered
    frames_while_running = view.frame_index - frames_while_running
    last = job
    cancelled = bool(started and running and last is not None and last.state == "cancelled")
    result["cancel"] = {"started": started, "running_at_click": running, "state": last.state if last else None,
                        "seconds_to_stop": round(time.monotonic() - t0, 3), "frames_drawn": frames_while_running}
    result["cancelled"] = cancelled
    result["layers_after_cancel"] = len(state.layers)
    result["no_layer_from_cancel"] = len(state.layers) == n2
    say(f"cancelled={cancelled} layers={len(state.layers)}")
    state.options.processing.normals_k = 10
    state.delete_layer(n2 - 1)
    state.selected = keep_selected

    # camera path: record two keys around an orbit, play back on the fake clock, save as nerfstudio json
    app.focus("Camera path")
    ctx.yield_(2)
    state.path.fps = 10.0
    state.path.file = str(app.scenario_args.get("path_file", "scenario_camera_path.json"))
    _click(ctx, "**/Record keyframe", result)
    state.camera.orbit(90.0, 0.0)
    ctx.yield_(1)
    _click(ctx, "**/Record keyframe", result)
    keys = len(state.path.keyframes)
    state.camera = state.camera.copy().orbit(45.0, 20.0)     # somewhere else: playback must move it
    seen = []

    def playing_done():
        seen.append(state.camera.position.copy())
        return not state.path.playing
    _click(ctx, "**/Play", result)
    _wait(ctx, playing_done, 30)
    k0, k1 = state.path.keyframes[0].position, state.path.keyframes[-1].position
    dist = [float(((p - k0) ** 2).sum() ** 0.5) for p in seen]
    _click(ctx, "**/Save path", result)
    ctx.yield_(1)
    import os as _os
    result["camera_path"] = {"keys": keys, "played_to": state.path.t,
        "end_at_last_key": float(((state.camera.position - k1) ** 2).sum() ** 0.5),
        "distinct_positions": len({tuple(p.round(6)) for p in seen}),
        "monotone_from_first_key": all(b >= a - 1e-9 for a, b in zip(dist[1:], dist[2:])),
        "key_distance": float(((k1 - k0) ** 2).sum() ** 0.5), "file": state.path.file,
        "saved": _os.path.exists(state.path.file)}
    say(f"camera path {result['camera_path']}")
    app.focus("Scene")

    # navigation and picking with synthesized mouse input over the scene
    from imgui_bundle import imgui
    state.selected = 0
    commands.reset_view(state)   # the default framing (its view direction is what the test expects)
    ctx.yield_(3)
    s = view.fb_scale or 1.0
    vx, vy, vw, vh = (v / s for v in state.viewport)
    center = imgui.ImVec2(vx + vw / 2, vy + vh / 2)
    nav = {}
    if not ctx.is_error():
        ctx.mouse_move_to_pos(center)
        ctx.mouse_double_click(0)
        ctx.yield_(2)
        nav["pick_double_click"] = state.pick is not None
        if state.pick is None:           # ctrl+click, the other way to pick
            ctx.key_down(imgui.Key.mod_ctrl)
            ctx.mouse_click(0)
            ctx.key_up(imgui.Key.mod_ctrl)
            ctx.yield_(2)
        nav["pick"] = state.pick
        nav["pivot"] = [float(v) for v in state.camera.target]
        pos0, d0 = state.camera.position.copy(), state.camera.distance
        ctx.mouse_drag_with_delta(imgui.ImVec2(60, 0))
        ctx.yield_(2)
        nav["orbit_moved"] = float(((state.camera.position - pos0) ** 2).sum() ** 0.5)
        nav["orbit_distance_kept"] = abs(state.camera.distance - d0) < 1e-6 * max(d0, 1)
        d1 = state.camera.distance
        ctx.mouse_move_to_pos(center)
        ctx.mouse_wheel_y(2)
        ctx.yield_(2)
        nav["zoom_ratio"] = state.camera.distance / d1
        say(f"nav {nav}")
    result["nav"] = nav
    state.pick = None
    _finish(ctx, app, state, result)


def _finish(ctx, app, state, result) -> None:
    """Reset the view (so the screenshot shows the scene), save the screenshot and ask to exit."""
    commands.reset_view(state)
    ctx.yield_(5)
    shot = app.screenshot or "splatview-scenario.png"
    commands.request_screenshot(state, shot)
    app._auto_shot_requested = True
    ctx.yield_(3)
    result["screenshot"] = shot
    state.exit_requested = True


def _describe(ly) -> dict:
    ds = ly.dataset
    return {"name": ly.name, "type": type(ds).__name__, "points": int(ds.n_points), "cells": int(ds.n_cells),
            "volume_style": ly.volume_style}


def _click_and_wait(ctx, state, ref, result, timeout_s=60.0) -> list:
    """Click a panel button that starts a job; wait until it is delivered; the layers it added."""
    n = len(state.layers)
    h = len(state.jobs.history)
    _click(ctx, ref, result)
    _wait(ctx, lambda: len(state.jobs.history) > h and not state.jobs.busy, timeout_s)
    ctx.yield_(2)
    return [_describe(ly) for ly in state.layers[n:]]


def _algorithms(ctx, app, state, view, result, say):
    from imgui_bundle import imgui
    cutting, selection = state.options.cutting, state.options.selection
    ctx.yield_(3)
    files = app.scenario_args.get("files") or []
    if not files:
        raise ValueError("algorithms: needs --test-file")
    app.focus("Scene")                                  # open through the typed-path field
    ctx.yield_(2)
    state.path_text = files[0]
    _click(ctx, "//Scene/Open path", result)
    _wait(ctx, lambda: len(state.layers) >= 1 and not state.jobs.busy, 60)
    vol = state.layers[0]
    state.selected = 0
    app.focus("Cutting")
    ctx.yield_(3)
    out = {}
    cutting.function = "plane"                  # z normal through the middle (the panel's default)
    cutting.normal, cutting.offset = [0.0, 0.0, 1.0], 0.5
    ctx.yield_(2)
    out["widget_enabled"] = state.plane_widget.enabled
    p0 = state.plane_widget.point.copy()
    out["plane_cut"] = _click_and_wait(ctx, state, "//Cutting/Cut", result)
    state.selected = 0
    ctx.yield_(2)
    cutting.iso_value = 0.5
    out["iso"] = _click_and_wait(ctx, state, "//Cutting/Iso-surface", result)
    state.selected = 0
    ctx.yield_(2)
    out["brick"] = _click_and_wait(ctx, state, "//Cutting/Extract brick", result)
    state.selected = 0
    ctx.yield_(2)
    out["slices"] = _click_and_wait(ctx, state, "//Cutting/Extract slices", result)
    # the plane widget follows a right drag over the scene
    state.selected = 0
    ctx.yield_(2)
    commands.reset_view(state)
    ctx.yield_(2)
    s = view.fb_scale or 1.0
    vx, vy, vw, vh = (v / s for v in state.viewport)
    if not ctx.is_error():
        ctx.mouse_move_to_pos(imgui.ImVec2(vx + vw / 2, vy + vh / 2))
        ctx.mouse_down(1)
        ctx.mouse_move_to_pos(imgui.ImVec2(vx + vw / 2, vy + vh / 2 - 40))
        ctx.mouse_up(1)
        ctx.yield_(2)
    out["widget_moved"] = float(np.linalg.norm(state.plane_widget.point - p0))
    out["widget_moved_along_normal"] = float(abs(np.dot(state.plane_widget.point - p0, state.plane_widget.normal)))

    app.focus("Selection")
    state.selected = 0
    ctx.yield_(3)
    selection.scalar, selection.for_uid = "density", vol.uid
    selection.op = "range"
    selection.lo, selection.hi = 0.5, 10.0
    selection.criterion = "all"
    ctx.yield_(2)
    out["cells"] = _click_and_wait(ctx, state, "//Selection/Select cells", result)
    state.selected = 0
    ctx.yield_(2)
    selection.scalar, selection.for_uid, selection.op = "density", vol.uid, "range"
    selection.lo, selection.hi = 0.5, 10.0
    ctx.yield_(1)
    out["points"] = _click_and_wait(ctx, state, "//Selection/Select points", result)
    # components of the cell selection
    idx = next((i for i, ly in enumerate(state.layers) if " cells " in ly.name), None)
    if idx is not None:
        state.selected = idx
        ctx.yield_(3)
        selection.mode = "all"
        out["components"] = _click_and_wait(ctx, state, "//Selection/Connected components", result)
    # save the volume back through the path field
    import os as _os
    app.focus("Scene")
    state.selected = 0
    ctx.yield_(2)
    saved = _os.path.abspath("saved_from_viewer.vti")
    state.path_text = saved
    h = len(state.jobs.history)
    _click(ctx, "//Scene/Save to path", result)
    _wait(ctx, lambda: len(state.jobs.history) > h and not state.jobs.busy, 30)
    out["saved"] = saved if _os.path.exists(saved) else None
    result["algorithms"] = out
    say(f"algorithms {out}")
    _finish(ctx, app, state, result)


def _run_and_cancel(ctx, state, result, run: str, cancel: str, job_prefix: str) -> dict:
    """Click ``run``, wait for the job named ``job_prefix...`` to start, click ``cancel``, wait for it to
    end; whether it started and was running at the click, its final state and the layers that arrived."""
    n, h = len(state.layers), len(state.jobs.history)
    _click(ctx, run, result)
    started = _wait(ctx, lambda: any(j.name.startswith(job_prefix) for j in state.jobs.running), 20)
    ctx.yield_(2)
    job = next((j for j in state.jobs.running if j.name.startswith(job_prefix)), None)
    running = job is not None and job.active
    _click(ctx, cancel, result)
    _wait(ctx, lambda: len(state.jobs.history) > h and not any(j.name.startswith(job_prefix)
                                                                  for j in state.jobs.running), 60)
    return {"started": started, "running_at_click": running, "state": job.state if job else None,
            "new_layers": [ly.name for ly in state.layers[n:]]}


def _triangulate_run(ctx, state, view, result, **opts) -> dict:
    """Set the Triangulate panel's options like a user, click Run, wait; what came out."""
    o = state.options.triangulate
    for k, v in opts.items():
        setattr(o, k, v)
    ctx.yield_(2)
    added = _click_and_wait(ctx, state, "//Triangulate/Run", result, 120)
    ctx.yield_(3)
    return {"added": added, "report": o.report, "triangles_drawn": int(view.renderer.last_stats.get("triangles", 0))}


def _triangulate(ctx, app, state, view, result, say):
    from splatview.algorithms.core.datasets import PointCloud
    app.focus("Triangulate")
    ctx.yield_(3)
    out = {"delaunay_2d": _triangulate_run(ctx, state, view, result, source="uniform", n=300, seed=1,
                                           method="delaunay_2d")}
    out["diagram"] = _triangulate_run(ctx, state, view, result, method="diagram", metric="manhattan", weight="")
    out["diagram_mode"] = state.layers[0].mode
    out["quality"] = _triangulate_run(ctx, state, view, result, source="centre_dense", n=200, method="quality",
                                      min_angle=25.0)
    commands.add_layer(state, "cube", PointCloud(np.random.default_rng(0).random((400, 3)).astype(np.float32)))
    out["delaunay_3d"] = _triangulate_run(ctx, state, view, result, source="layer", method="delaunay_3d", clip=True)
    out["clip_planes"] = len(state.settings.clip_planes)
    # a slow run (natural neighbours on a 2048^2 raster: seconds), cancelled from the panel
    o = state.options.triangulate
    o.source, o.n, o.method, o.scalar, o.interpolation, o.dims = "uniform", 2000, "interpolate", "franke", \
        "natural", [2048, 2048]
    ctx.yield_(2)
    out["cancel"] = _run_and_cancel(ctx, state, result, "//Triangulate/Run", "//Triangulate/Cancel##triangulate",
                                    "triangulate")
    result["triangulate"] = out
    say(f"triangulate {out}")
    _finish(ctx, app, state, result)


def _reconstruct_run(ctx, state, view, result, method: str, clicks=(), **values) -> dict:
    """Pick ``method`` in the Reconstruct panel, click "Defaults from data", edit ``values`` like a user and
    click the parameter buttons ``clicks``, click Run, wait; what came out."""
    o = state.options.reconstruct
    o.method = method
    ctx.yield_(2)
    _click_and_wait(ctx, state, "//Reconstruct/Defaults from data", result, 60)
    derived = dict(o.values.get(method, {}))
    o.values.setdefault(method, {}).update(values)
    ctx.yield_(2)
    for ref in clicks:
        _click(ctx, ref, result)
        ctx.yield_(2)
    added = _click_and_wait(ctx, state, "//Reconstruct/Run##reconstruct", result, 180)
    ctx.yield_(3)
    return {"added": added, "report": o.report, "derived": {k: v for k, v in derived.items()},
            "used": dict(o.values.get(method, {})), "scalar": state.layers[-1].scalar if added else None,
            "triangles_drawn": int(view.renderer.last_stats.get("triangles", 0))}


def _reconstruct(ctx, app, state, view, result, say):
    from splatview.algorithms.core.datasets import PointCloud
    from splatview.assets.surfaces import crossing_planes_cloud, sphere_cloud
    app.focus("Reconstruct")
    ctx.yield_(3)
    ball = sphere_cloud(3000, seed=1)
    commands.add_layer(state, "ball", PointCloud(ball.points))
    ctx.yield_(2)
    out = {"normals": _click_and_wait(ctx, state, "//Reconstruct/Estimate normals##reconstruct", result, 60)}
    cloud = state.layers[-1]
    out["normals_inputs"] = {"has_normals": cloud.dataset.normals is not None,
                             "outward": float(np.mean(np.einsum("ij,ij->i", cloud.dataset.normals,
                                                                cloud.dataset.points) > 0))
                             if cloud.dataset.normals is not None else 0.0}
    for method, clicks, values in (("poisson", ("//Reconstruct/set##poisson.trim",), {"depth": 6}),
                                   ("ball-pivot", (), {}), ("alpha", (), {})):
        state.selected = state.layers.index(cloud)
        ctx.yield_(2)
        out[method] = _reconstruct_run(ctx, state, view, result, method, clicks, **values)
    from splatview.algorithms.reconstruct.methods import METHODS
    if "patches" in METHODS:
        commands.add_layer(state, "planes", crossing_planes_cloud(4000, seed=2, outliers=0.02))
        ctx.yield_(2)
        out["patches"] = _reconstruct_run(ctx, state, view, result, "patches")
    # a slow run (Poisson depth 9 on 150k points: seconds), cancelled from the panel
    big = sphere_cloud(150_000, seed=3)
    commands.add_layer(state, "big ball", big.replace(radii=np.full(big.n_points, 0.01, np.float32)), visible=False)
    o = state.options.reconstruct
    o.method = "poisson"
    o.for_uid, o.values = state.layers[-1].uid, {"poisson": {"depth": 9}}
    ctx.yield_(2)
    out["cancel"] = _run_and_cancel(ctx, state, result, "//Reconstruct/Run##reconstruct",
                                    "//Reconstruct/Cancel##reconstruct", "reconstruct poisson")
    result["reconstruct"] = out
    say(f"reconstruct {out}")
    _finish(ctx, app, state, result)


def _mesh_run(ctx, state, view, result, source, **opts) -> dict:
    """Select ``source``, set the Mesh processing panel's options like a user, click Run, wait; what came out."""
    o = state.options.mesh
    _wait(ctx, lambda: not any(j.name.startswith("mesh ") for j in state.jobs.running), 120)
    state.selected = state.layers.index(source)
    for k, v in opts.items():
        setattr(o, k, v)
    ctx.yield_(2)
    added = _click_and_wait(ctx, state, "//Mesh processing/Run##mesh", result, 120)
    ctx.yield_(1)
    new = state.layers[-1] if added else None
    out = {"added": added, "report": o.report, "scalar": new.scalar if new else None,
           "scalar_range": list(new.scalar_range) if new is not None and new.scalar_range else None,
           "triangles_drawn": int(view.renderer.last_stats.get("triangles", 0))}
    source.visible = False                  # later frames draw only the newest result (llvmpipe is slow)
    for ly in state.layers[:-1]:
        ly.visible = False
    return out


def _mesh_lod(ctx, state, view, result) -> dict:
    """Move the selected progressive mesh's LOD slider to a few typed levels and by a drag; the layer's face
    count after each."""
    o = state.options.mesh
    ly = state.current
    entry = o.lod.get(ly.uid) if ly is not None else None
    if entry is None:
        return {"levels": [], "error": "no progressive mesh selected"}
    pm = entry["pm"]
    lo, hi = int(pm.n_faces_min), int(pm.n_faces_max)
    levels = []
    for n in (lo + (hi - lo) // 4, lo, hi):
        ctx.item_input_value("//Mesh processing/faces##lod", int(n))
        ctx.yield_(2)
        levels.append({"asked": int(n), "faces": int(ly.dataset.n_faces), "vertices": int(ly.dataset.n_points),
                       "triangles_drawn": int(view.renderer.last_stats.get("triangles", 0))})
    before = int(ly.dataset.n_faces)
    if not ctx.is_error():
        ctx.item_drag_with_delta("//Mesh processing/faces##lod", _vec(-60.0, 0.0))
        ctx.yield_(2)
    return {"levels": levels, "range": [lo, hi], "drag": [before, int(ly.dataset.n_faces)]}


def _vec(x: float, y: float):
    from imgui_bundle import imgui
    return imgui.ImVec2(x, y)


def _mesh_widgets(ctx, state) -> int:
    """Draw the panel once with every operation, method and transform kind chosen (each branch's widgets);
    how many were drawn."""
    from .options import MESH_OPERATIONS, SIMPLIFY_AIMS, SIMPLIFY_METHODS, SMOOTH_METHODS, TRANSFORM_KINDS
    o = state.options.mesh
    choices = [{"operation": "simplify", "simplify_method": m, "aim": a} for m in SIMPLIFY_METHODS
               for a in SIMPLIFY_AIMS]
    choices += [{"operation": "smooth", "smooth_method": m} for m in SMOOTH_METHODS]
    choices += [{"operation": "subdivide", "adaptive": a} for a in (False, True)]
    choices += [{"operation": "transform", "transform": k} for k in TRANSFORM_KINDS]
    choices += [{"operation": op} for op in MESH_OPERATIONS]
    for c in choices:
        for k, v in c.items():
            setattr(o, k, v)
        ctx.yield_(1)
    o.values.clear()
    return len(choices)


def _mesh(ctx, app, state, view, result, say):
    from splatview.algorithms.core.datasets import DatasetError
    from splatview.algorithms.mesh import operations as ops
    from splatview.assets.surfaces import sphere_mesh, torus_mesh
    app.focus("Mesh processing")
    ctx.yield_(3)
    torus = commands.add_layer(state, "torus", torus_mesh(nu=96, nv=48))
    ctx.yield_(2)
    out = {"widgets": _mesh_widgets(ctx, state)}
    runs = [("curvature", "curvature", {"operation": "curvature", "curvature": "mean"}),
            ("smooth", "smooth:taubin", {"operation": "smooth", "smooth_method": "taubin"}),
            ("subdivide", "subdivide", {"operation": "subdivide", "adaptive": False}),
            ("remesh", "remesh", {"operation": "remesh"}),
            ("cluster", "cluster", {"operation": "simplify", "simplify_method": "cluster", "aim": "target",
                                    "target": 0.2}),
            ("transform", None, {"operation": "transform", "transform": "rotate", "rotate": [0.0, 0.0, 1.0, 90.0]})]
    for key, name, opts in runs:
        try:
            if name is not None:
                ops.operation_spec(name)
        except DatasetError:
            continue                        # not installed
        out[key] = _mesh_run(ctx, state, view, result, torus, **opts)
    k = next((ly for ly in state.layers if ly.name == "torus curvature"), None)
    if k is not None:                       # the curvature layer recoloured by its Gaussian curvature
        state.selected = state.layers.index(k)
        state.options.mesh.curvature = "gaussian"
        ctx.yield_(2)
        _click(ctx, "//Mesh processing/colour by it##curvature", result)
        ctx.yield_(2)
        out["recolour"] = {"scalar": k.scalar, "range": list(k.scalar_range or ())}
    if "progressive" in ops.SIMPLIFY_METHODS:
        out["progressive"] = _mesh_run(ctx, state, view, result, torus, operation="simplify",
                                       simplify_method="progressive", aim="target", target=1.0)
        out["lod"] = _mesh_lod(ctx, state, view, result)
    # a slow run (cotangent smoothing, 10^5 iterations of an 82k-face sphere), cancelled from the panel
    big = commands.add_layer(state, "big sphere", sphere_mesh(6), visible=False)
    o = state.options.mesh
    o.operation, o.smooth_method = "smooth", "cotan"
    o.values["smooth:cotan"] = {"iterations": 100_000}
    state.selected = state.layers.index(big)
    ctx.yield_(2)
    out["cancel"] = _run_and_cancel(ctx, state, result, "//Mesh processing/Run##mesh",
                                    "//Mesh processing/Cancel##mesh", "mesh smooth")
    result["mesh"] = out
    say(f"mesh {out}")
    _finish(ctx, app, state, result)


def _skeleton(ctx, app, state, view, result, say):
    from splatview.assets.surfaces import sphere_cloud, torus_mesh
    app.focus("Skeleton")
    ctx.yield_(3)
    torus = commands.add_layer(state, "torus", torus_mesh(nu=48, nv=24))
    o = state.options.skeleton
    o.outer, o.min_angle, o.keep, o.show, o.overlay = False, 10.0, 1.0, "spheres", True
    ctx.yield_(2)
    added = _click_and_wait(ctx, state, "//Skeleton/Run##skeleton", result, 120)
    ctx.yield_(2)
    sk = state.layers[-1] if added else None
    out = {"added": added, "report": o.report, "source_points": int(torus.dataset.n_points)}
    if sk is not None and sk.uid in o.results:
        r = sk.dataset.radii
        out["skeleton"] = {"mode": sk.mode, "as_spheres": bool(sk.as_spheres), "has_radii": r is not None,
                           "radius": [float(r.min()), float(r.max())] if r is not None and len(r) else None,
                           "centres": sk.dataset.points.astype(float).tolist()[:2000],
                           "source_mode": torus.mode, "source_visible": bool(torus.visible),
                           "splats_drawn": int(view.renderer.last_stats.get("splats", 0))}
        sk.visible = torus.visible = False  # later frames draw nothing (big overlapping spheres: slow on llvmpipe)
        full = sk.dataset.n_points
        levels = []
        for keep in (0.5, 0.1, 1.0):
            ctx.item_input_value("//Skeleton/kept fraction##skeleton", float(keep))
            ctx.yield_(2)
            levels.append({"keep": keep, "points": int(sk.dataset.n_points), "full": full})
        out["levels"] = levels
        o.show = "points"
        commands.show_skeleton(state, sk)
        ctx.yield_(2)
        out["as_points"] = {"mode": sk.mode, "as_spheres": bool(sk.as_spheres)}
        o.show = "spheres"
        commands.show_skeleton(state, sk)
        ctx.yield_(2)
        _click(ctx, "//Skeleton/source over it (as points)##skeleton", result)
        ctx.yield_(2)
        out["overlay_off"] = {"overlay": o.overlay, "source_visible": bool(torus.visible)}
    # a slow run (the skeleton of 800k oriented samples), cancelled from the panel
    for ly in state.layers:
        ly.visible = False
    big = sphere_cloud(800_000, seed=3)
    big = commands.add_layer(state, "big ball", big.replace(radii=np.full(big.n_points, 0.01, np.float32)),
                             visible=False)
    state.selected = state.layers.index(big)
    ctx.yield_(2)
    out["cancel"] = _run_and_cancel(ctx, state, result, "//Skeleton/Run##skeleton", "//Skeleton/Cancel##skeleton",
                                    "skeleton")
    result["skeleton"] = out
    say(f"skeleton {dict((k, v) for k, v in out.items() if k != 'skeleton')}")
    _finish(ctx, app, state, result)

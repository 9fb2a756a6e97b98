"""The interactive viewer under Xvfb: a scripted run through the imgui test engine (``--test-script smoke``).

The scenario opens a file through the drop callback, clicks each render mode in the Render panel, runs
"Estimate normals" from the Processing panel as a job, starts a slow one and clicks Cancel in the status
bar, and saves a screenshot of the window. We check the scenario's JSON log and the screenshot's pixels:
the red test sphere where the camera framing puts it, and the docked panels at the left.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
W, H = 1024, 700
N_POINTS = 50_000
RED = (230, 40, 40)

pytestmark = pytest.mark.skipif(shutil.which("xvfb-run") is None and not os.environ.get("DISPLAY"),
                                reason="needs xvfb-run (apt install xvfb) or a DISPLAY to open the viewer window")


def _viewer_cmd(args):
    base = [sys.executable, "-m", "splatview", "view", *args]
    if shutil.which("xvfb-run"):
        return ["xvfb-run", "-a", "-s", "-screen 0 1280x800x24", *base]
    return base


def _run_smoke(tmp, src):
    shot, log = tmp / "shot.png", tmp / "log.json"
    env = dict(os.environ, SPLATVIEW_NO_INI="1")
    proc = subprocess.run(_viewer_cmd(["--size", f"{W}x{H}", "--test-script", "smoke", "--test-file", str(src),
                                       "--test-log", str(log), "--screenshot", str(shot)]),
                          cwd=tmp, env=env, capture_output=True, text=True, timeout=240)
    out = proc.stdout + proc.stderr
    if proc.returncode != 0 and ("cannot open display" in out.lower() or "glfw" in out.lower() and not log.exists()):
        pytest.skip(f"no usable X display for the viewer: {out.strip().splitlines()[-1:]}")
    assert proc.returncode == 0, out[-3000:]
    assert log.exists(), out[-3000:]
    return json.loads(log.read_text()), shot, out


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    from splatview.algorithms import io
    from splatview.assets.surfaces import sphere_cloud

    tmp = tmp_path_factory.mktemp("viewer")
    cloud = sphere_cloud(N_POINTS, radius=1.0, seed=3)
    cloud = cloud.replace(colors=np.tile(np.uint8(RED), (N_POINTS, 1)))
    src = io.write(tmp / "ball.ply", cloud)
    return _run_smoke(tmp, src)


def test_scenario_log_reports_modes_job_and_cancel(smoke_run):
    doc, _, out = smoke_run
    assert doc.get("finished") and "exception" not in doc, doc.get("exception")
    assert not doc.get("failed_clicks"), doc.get("failed_clicks")
    assert doc["opened"] is True
    # every render-mode click reached the Render panel and the renderer drew all points in that mode
    clicked = [m["clicked"] for m in doc["modes"]]
    assert clicked == ["points", "gaussian", "sphere", "mesh", "disc"]
    for m in doc["modes"]:
        assert m["mode"] == m["clicked"]
        assert m["splats"] == N_POINTS       # a cloud in "mesh" mode is drawn as splats
    # the normals job added exactly one layer and kept its input
    assert doc["job"]["state"] == "done" and doc["job"]["name"].startswith("normals")
    assert doc["layers_after_job"] == 2
    assert doc["layers"][0] == "ball.ply" and "normals" in doc["layers"][1]
    # the slow job was running when Cancel was clicked, ended cancelled and left no layer
    assert doc["cancel"]["running_at_click"] is True
    assert doc["cancelled"] is True and doc["cancel"]["state"] == "cancelled"
    assert doc["no_layer_from_cancel"] is True and doc["n_layers"] == 2
    assert doc["cancel"]["frames_drawn"] >= 3          # the window kept drawing while the job ran
    assert doc["cancel"]["seconds_to_stop"] < 5.0      # the worker noticed the cancel within a few chunks
    assert doc["errors"] == []
    assert "scenario: cancelled=True" in out


def test_screenshot_contains_object_and_panels(smoke_run):
    from PIL import Image

    doc, shot, _ = smoke_run
    assert shot.exists()
    img = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    assert img.shape == (H, W, 3)
    vx, vy, vw, vh = doc["viewport"]
    assert 0.2 * W < vx < 0.5 * W and vw > 0.4 * W and vh > 0.7 * H     # panels docked at the left
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    red = (r > 90) & (r > 2 * g) & (r > 2 * b)
    scene = red[vy:vy + vh, vx:vx + vw]
    panels = red[:, :vx]
    assert panels.mean() < 0.002, "object pixels in the panel column"
    ys, xs = np.nonzero(scene)
    assert len(xs) > 1000, "no object in the scene area"
    # the default framing fills 80-95% of the scene area's limiting dimension with the sphere's silhouette,
    # a disc: its area matches the bounding box's inscribed circle
    fill = max(np.ptp(xs) + 1, np.ptp(ys) + 1) / min(vw, vh)
    assert 0.80 <= fill <= 0.95, fill
    half_extent = (np.ptp(xs) + np.ptp(ys) + 2) / 4
    area_r = math.sqrt(len(xs) / math.pi)
    assert abs(area_r - half_extent) < 0.05 * half_extent, (area_r, half_extent)
    assert abs(xs.mean() - vw / 2) < 0.05 * vw and abs(ys.mean() - vh / 2) < 0.05 * vh
    # the panels: imgui window background over most of the column, with text (bright pixels) on it
    col = img[30:H - 40, 5:vx - 5]
    bright = (col.min(axis=2) > 180).sum()
    assert bright > 500, "no text in the panel column"
    bg = np.array([0.12, 0.12, 0.14]) * 255
    not_scene_bg = (np.abs(col - bg).sum(axis=2) > 12).mean()
    assert not_scene_bg > 0.5, "the panel column looks like the scene background"
    # the status bar at the bottom has text too
    assert (img[H - 22:H, :, :].min(axis=2) > 180).sum() > 100


def test_view_without_display_renders_headless(tmp_path):
    """`splatview view FILE` with no display falls back to a headless PNG and says so."""
    from splatview.algorithms import io
    from splatview.assets.surfaces import sphere_cloud
    src = io.write(tmp_path / "s.ply", sphere_cloud(2000, seed=1))
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    out = tmp_path / "out.png"
    proc = subprocess.run([sys.executable, "-m", "splatview", "view", str(src), "--screenshot", str(out),
                           "--size", "160x120"], cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    if proc.returncode != 0 and "headless OpenGL" in proc.stderr:
        pytest.skip("no headless OpenGL here")
    assert proc.returncode == 0, proc.stderr
    assert f"no display: rendered {out.resolve()}" in proc.stdout
    from PIL import Image
    assert Image.open(out).size == (160, 120)


def test_navigation_and_picking(smoke_run):
    """Double-click at the centre of the view picks the sphere point facing the default camera and makes it
    the pivot; a left drag orbits at constant distance; the wheel zooms in."""
    from splatview.app.camera import DEFAULT_AZIMUTH, DEFAULT_ELEVATION
    doc, _, _ = smoke_run
    nav = doc["nav"]
    assert nav["pick_double_click"] is True
    pick = nav["pick"]
    assert pick["layer"] in doc["layers"] and 0 <= pick["index"] < N_POINTS
    p = np.array(pick["position"])
    assert abs(np.linalg.norm(p) - 1.0) < 1e-3                 # a point of the unit-sphere cloud
    az, el = np.radians(DEFAULT_AZIMUTH), np.radians(DEFAULT_ELEVATION)
    facing = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    assert np.linalg.norm(p - facing) < 0.05
    assert pick["attributes"]["color"] == list(map(float, RED))
    assert np.allclose(nav["pivot"], p)
    assert nav["orbit_moved"] > 0.1 and nav["orbit_distance_kept"] is True
    assert 0.5 < nav["zoom_ratio"] < 0.95


def test_camera_path_record_play_save(smoke_run):
    """Two keys recorded 1 s apart at 10 fps play back through distinct interpolated views, end on the last
    key, and save as a nerfstudio file with 11 frames (t = 0, 0.1, ..., 1.0)."""
    from splatview.app.camera_path import read_camera_path
    doc, shot, _ = smoke_run
    cp = doc["camera_path"]
    assert cp["keys"] == 2 and cp["saved"] is True
    assert cp["end_at_last_key"] < 1e-6
    assert cp["distinct_positions"] >= 8 and cp["monotone_from_first_key"] is True
    path = read_camera_path(shot.parent / cp["file"])
    assert path.frame_count == 11 and path.fps == 10.0
    c0 = np.asarray(path.cameras[0][0])[:3, 3]
    c1 = np.asarray(path.cameras[-1][0])[:3, 3]
    assert abs(np.linalg.norm(c1 - c0) - cp["key_distance"]) < 1e-4


def test_shared_bunny_modes_job_path_and_mp4(shared_data, tmp_path):
    """The issue's acceptance run on the real Stanford bunny: open it in the viewer, switch through every
    render mode, run normals as a job and cancel a slow one, record and replay a camera path and save it;
    then render that path headless to MP4 and read the video back."""
    import imageio.v2 as imageio

    from splatview.algorithms import io
    src = shared_data / "stanford-bunny.obj"
    mesh = io.read(src)
    used = np.unique(mesh.faces).size            # the file has vertices no face references: they get no splat
    assert used < mesh.n_points
    doc, _, out = _run_smoke(tmp_path, src)
    assert doc.get("finished") and "exception" not in doc, doc.get("exception")
    assert not doc.get("failed_clicks"), doc.get("failed_clicks")
    assert [m["clicked"] for m in doc["modes"]] == ["points", "gaussian", "sphere", "mesh", "disc"]
    for m in doc["modes"]:
        assert m["mode"] == m["clicked"]
        if m["mode"] == "mesh":
            assert m["triangles"] == mesh.n_faces
        else:                                   # splat modes splat the mesh's (referenced) vertices
            assert m["splats"] == used
    assert doc["job"]["state"] == "done" and doc["cancelled"] is True and doc["errors"] == []
    cp = doc["camera_path"]
    assert cp["saved"] is True and cp["end_at_last_key"] < 1e-6 and cp["distinct_positions"] >= 8

    video = tmp_path / "bunny.mp4"
    r = subprocess.run([sys.executable, "-m", "splatview", "render", str(src), "--up", "y", "--camera-path",
                        str(tmp_path / cp["file"]), "--size", "160x120", "-o", str(video)],
                       cwd=REPO, capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stderr[-2000:]
    frames = [f.astype(float) for f in imageio.get_reader(video)]
    assert len(frames) == 11 and frames[0].shape[:2] == (120, 160)
    assert np.abs(frames[0] - frames[-1]).mean() > 2.0          # the camera moved between the two keys

"""Camera math and camera paths: projection, framing, navigation, keyframe interpolation, nerfstudio I/O,
turntable orbits and the ``splatview path`` command."""
from __future__ import annotations

import json

import numpy as np
import pytest

from splatview.app.camera import Camera, bounding_sphere
from splatview.app.camera_path import (
    CameraPath,
    Keyframe,
    orbit_path,
    quat_from_matrix,
    quat_slerp,
    quat_to_matrix,
    read_camera_path,
    write_camera_path,
)

BOUNDS = np.array([[-1.0, -2.0, 0.0], [3.0, 1.0, 0.5]])


def sphere_points(c, r, n=4000, seed=0):
    g = np.random.default_rng(seed).standard_normal((n, 3))
    return c + r * g / np.linalg.norm(g, axis=1, keepdims=True)


def check_rotation(R, tol=1e-9):
    assert np.allclose(R.T @ R, np.eye(3), atol=tol)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=tol)


# ----------------------------------------------------------------------------- camera


@pytest.mark.parametrize("ortho", [False, True])
def test_target_projects_to_screen_center(ortho):
    rng = np.random.default_rng(1)
    for _ in range(20):
        pos, tgt = rng.normal(size=3) * 5, rng.normal(size=3)
        cam = Camera(position=pos, target=tgt, up=rng.normal(size=3), fov_y=rng.uniform(20, 90), ortho=ortho)
        for aspect in (0.5, 1.0, 16 / 9):
            ndc = cam.project(tgt, aspect)[0]
            assert np.allclose(ndc[:2], 0, atol=1e-9)
            assert -1 < ndc[2] < 1
            P = cam.projection_matrix(aspect) @ cam.view_matrix() @ np.r_[tgt, 1.0]
            assert cam.projection_matrix(aspect).dtype == np.float32 and np.allclose(P[:2] / P[3], 0, atol=1e-4)


def test_matrices_conventions():
    cam = Camera(position=[0, -5, 0], target=[0, 0, 0], up=[0, 0, 1], fov_y=90)
    V = cam.view_matrix()
    assert V.dtype == np.float32 and V.shape == (4, 4)
    # the camera looks along its -z: the target is at (0, 0, -5) in camera space, world +x is camera +x
    assert np.allclose(V @ [0, 0, 0, 1], [0, 0, -5, 1], atol=1e-6)
    assert np.allclose(V[:3, :3] @ [1, 0, 0], [1, 0, 0], atol=1e-6)
    assert np.allclose(V[:3, :3] @ [0, 0, 1], [0, 1, 0], atol=1e-6)
    assert np.allclose(np.linalg.inv(cam.camera_to_world()), V, atol=1e-6)
    # 90° fov, aspect 1: a point at 45° above the axis lands on the top edge
    assert cam.project([0, 0, 5], 1.0)[0][1] == pytest.approx(1.0)
    # near plane maps to -1, far to +1
    n, f = cam.near_far()
    assert cam.project([0, -5 + n, 0], 1.0)[0][2] == pytest.approx(-1.0, abs=1e-6)
    assert cam.project([0, -5 + f, 0], 1.0)[0][2] == pytest.approx(1.0, abs=1e-6)


def box_corners_of(b):
    return np.array([[x, y, z] for x in b[:, 0] for y in b[:, 1] for z in b[:, 2]], float)


def check_fills(ndc, fill=0.9):
    """Every point in view at most ``fill`` from the centre; on the limiting axis the extremes are at ±fill
    (the data fills that share of the image, centred); the other axis no further out than fill."""
    xy = ndc[:, :2]
    assert (np.abs(xy) <= fill + 1e-9).all() and (np.abs(ndc[:, 2]) < 1).all()
    lim = int(np.argmax(np.abs(xy).max(axis=0)))
    assert xy[:, lim].max() == pytest.approx(fill, abs=1e-9)
    assert xy[:, lim].min() == pytest.approx(-fill, abs=1e-9)


@pytest.mark.parametrize("aspect", [0.4, 1.0, 16 / 9, 3.0])
@pytest.mark.parametrize("fov", [30.0, 45.0, 70.0])
def test_default_framing_fills_the_view(aspect, fov):
    """The box's projected corners reach 90% of the limiting image dimension, centred, in perspective and
    orthographic views; the framing depends only on the bounds (and fov/aspect)."""
    corners = box_corners_of(BOUNDS)
    for ortho in (False, True):
        cam = Camera.default_for_bounds(BOUNDS, fov=fov, aspect=aspect, ortho=ortho)
        assert cam.ortho is ortho
        check_fills(cam.project(corners, aspect))
        again = Camera.default_for_bounds(BOUNDS.copy(), fov=fov, aspect=aspect, ortho=ortho)
        assert np.allclose(again.view_matrix(), cam.view_matrix())
        # the default view direction: azimuth -60°, elevation 25° from the target
        back = -cam.forward
        assert np.degrees(np.arcsin(back[2])) == pytest.approx(25.0)
        assert np.degrees(np.arctan2(back[1], back[0])) == pytest.approx(-60.0)


@pytest.mark.parametrize("aspect", [0.5, 1.0, 2.5])
def test_framing_fits_the_points_not_the_box(aspect):
    """Given the data's points (a sphere of points), the points fill the view and the box corners fall
    outside it: the fit is tighter than the bounding box."""
    c, r = np.array([1.0, -2.0, 0.5]), 3.0
    pts = sphere_points(c, r, n=20000)
    b = np.stack([pts.min(axis=0), pts.max(axis=0)])
    for ortho in (False, True):
        cam = Camera.default_for_bounds(b, aspect=aspect, points=pts, ortho=ortho)
        check_fills(cam.project(pts, aspect))
        assert np.abs(cam.project(box_corners_of(b), aspect)[:, :2]).max() > 1.0
        # a point cloud with radii: the spheres fit (their rims reach 0.9 at most)
        rad = np.full(len(pts), 0.2)
        cam = Camera.default_for_bounds(b, aspect=aspect, points=pts, radii=rad, ortho=ortho)
        ndc = cam.project(pts, aspect)
        assert np.abs(ndc[:, :2]).max() < 0.9 * (1 - 0.2 / (r + 0.2)) + 0.02


def test_framing_single_point_uses_the_box():
    """Points that all coincide cannot set a scale: the bounds' box is framed instead."""
    b = np.array([[-1.0, -1, -1], [1, 1, 1]])
    cam = Camera.default_for_bounds(b, points=np.zeros((5, 3)))
    check_fills(cam.project(box_corners_of(b), 1.0))


def test_from_orbit_and_c2w_round_trip():
    cam = Camera.from_orbit(BOUNDS, 30, 40, 3.0, 50)
    c, r = bounding_sphere(BOUNDS)
    off = cam.position - c
    assert np.linalg.norm(off) == pytest.approx(3.0 * r)
    assert np.degrees(np.arctan2(off[1], off[0])) == pytest.approx(30)
    assert np.degrees(np.arcsin(off[2] / np.linalg.norm(off))) == pytest.approx(40)
    top = Camera.from_orbit(BOUNDS, 10, 90, 2.0)  # the pole is well defined
    check_rotation(top.rotation())
    M = cam.camera_to_world()
    check_rotation(M[:3, :3])
    back = Camera.from_camera_to_world(M, 50, focus_distance=cam.distance)
    assert np.allclose(back.camera_to_world(), M, atol=1e-12)
    assert np.allclose(back.target, cam.target)


def test_orbit_pan_zoom_fit_standard_views():
    cam = Camera.default_for_bounds(BOUNDS)
    d0, t0 = cam.distance, cam.target.copy()
    cam.orbit(30, 10)
    assert cam.distance == pytest.approx(d0) and np.allclose(cam.target, t0)
    check_rotation(cam.rotation())
    cam.orbit(0, 500)  # clamps short of the pole, never flips
    el = np.degrees(np.arcsin((cam.position - t0)[2] / cam.distance))
    assert 88 < el < 90
    check_rotation(cam.rotation())
    before = cam.copy()
    cam.pan(0.5, -0.25)
    assert np.allclose(cam.target - before.target, 0.5 * before.right - 0.25 * before.true_up)
    assert np.allclose(cam.forward, before.forward)
    # zoom toward a point keeps that point's screen position (perspective and ortho)
    for ortho in (False, True):
        cam = Camera.default_for_bounds(BOUNDS)
        cam.ortho = ortho
        p = np.array([2.0, 0.5, 0.3])
        s0 = cam.project(p, 1.5)[0][:2]
        cam.zoom(2.0, toward=p)
        assert np.allclose(cam.project(p, 1.5)[0][:2], s0, atol=1e-9)
    cam = Camera.default_for_bounds(BOUNDS)
    cam.zoom(2.0)
    assert cam.distance == pytest.approx(Camera.default_for_bounds(BOUNDS).distance / 2)
    cam = Camera(position=[10, 10, 10], target=[5, 5, 5])
    cam.fit(BOUNDS, aspect=2.0)
    assert np.allclose(cam.forward, -np.ones(3) / np.sqrt(3))
    check_fills(cam.project(box_corners_of(BOUNDS), 2.0))
    cam.ortho = True
    cam.fit(BOUNDS, aspect=0.5)
    assert np.allclose(cam.forward, -np.ones(3) / np.sqrt(3))
    check_fills(cam.project(box_corners_of(BOUNDS), 0.5))
    for axis, d in {"+x": [1, 0, 0], "-y": [0, -1, 0], "+z": [0, 0, 1], "-z": [0, 0, -1]}.items():
        cam.standard_view(axis)
        assert np.allclose(cam.forward, d)
        check_rotation(cam.rotation())
    with pytest.raises(ValueError, match="axis"):
        cam.standard_view("x")


def test_auto_near_far_encloses_scene():
    for az in range(0, 360, 45):
        cam = Camera.from_orbit(BOUNDS, az, -30, 1.5)
        c, r = bounding_sphere(BOUNDS)
        n, f = cam.near_far()
        depth = (sphere_points(c, r) - cam.position) @ cam.forward
        assert 0 < n <= depth.min() and depth.max() <= f


# ----------------------------------------------------------------------------- quaternions


def test_quaternion_helpers():
    rng = np.random.default_rng(0)
    for _ in range(50):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        R = quat_to_matrix(q)
        check_rotation(R)
        assert np.allclose(quat_to_matrix(quat_from_matrix(R)), R, atol=1e-12)
    # slerp halfway between identity and 90° about z is 45° about z
    qz = quat_from_matrix(np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]]))
    half = quat_to_matrix(quat_slerp([1, 0, 0, 0], qz, 0.5))
    a = np.radians(45)
    assert np.allclose(half, [[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]], atol=1e-12)


# ----------------------------------------------------------------------------- keyframe paths


def make_keys():
    return [
        Keyframe(0.0, [4, 0, 1], [0, 0, 0], [0, 0, 1], 40),
        Keyframe(1.0, [0, 4, 2], [0, 0, 0.5], [0, 0, 1], 50),
        Keyframe(2.5, [-4, 0, 1], [0, 0, 0], [0, 0, 1], 45),
        Keyframe(3.0, [-3, -3, 0], [1, 0, 0], [0, 0.2, 1], 60),
    ]


def test_keyframes_hit_exactly():
    keys = make_keys()
    cp = CameraPath(keyframes=keys, fps=10)
    for k in keys:
        cam = cp.camera_at_time(k.t)
        assert np.allclose(cam.position, k.position, atol=1e-12)
        assert cam.fov_y == pytest.approx(k.fov)
        assert np.allclose(cam.forward, (k.look_at - k.position) / np.linalg.norm(k.look_at - k.position), atol=1e-9)
        assert np.allclose(cam.target, k.look_at, atol=1e-9)
        assert np.allclose(cam.rotation(), k.rotation(), atol=1e-9)
    # the frame clock: key times on the 10 fps grid are frames 0, 10, 25, 30
    assert cp.frame_count == 31
    for k, f in zip(keys, (0, 10, 25, 30)):
        assert np.allclose(cp.camera_at(f).position, k.position, atol=1e-9)
    with pytest.raises(IndexError):
        cp.camera_at(31)


def test_velocity_continuous_at_keyframes():
    keys = make_keys()
    cp = CameraPath(keyframes=keys, fps=10)
    h = 1e-5
    for k in keys[1:-1]:
        p0 = cp.camera_at_time(k.t).position
        left = (p0 - cp.camera_at_time(k.t - h).position) / h
        right = (cp.camera_at_time(k.t + h).position - p0) / h
        assert np.linalg.norm(left) > 0.1
        assert np.allclose(left, right, rtol=1e-3, atol=1e-3 * np.linalg.norm(left))
        f0 = cp.camera_at_time(k.t).fov_y
        fl = (f0 - cp.camera_at_time(k.t - h).fov_y) / h
        fr = (cp.camera_at_time(k.t + h).fov_y - f0) / h
        assert fl == pytest.approx(fr, rel=1e-3, abs=1e-2)


def test_orientation_orthonormal_along_path():
    cp = CameraPath(keyframes=make_keys(), fps=60)
    for t in np.linspace(0, 3, 301):
        cam = cp.camera_at_time(t)
        check_rotation(cam.rotation(), tol=1e-9)
        check_rotation(cam.camera_to_world()[:3, :3], tol=1e-9)
        assert 1.0 <= cam.fov_y <= 179.0


def test_uniform_keys_reduce_to_catmull_rom():
    """Equally spaced keys: the midpoint of an interior segment is the uniform Catmull-Rom value
    (-p0 + 9 p1 + 9 p2 - p3) / 16."""
    pts = np.array([[0, 0, 0], [1, 2, 0], [3, 3, 1], [4, 1, 2]], float)
    keys = [Keyframe(i, p, p + [0, 0, -1] + [1, 0, 0], [0, 0, 1], 45) for i, p in enumerate(pts)]
    cam = CameraPath(keyframes=keys).camera_at_time(1.5)
    assert np.allclose(cam.position, (-pts[0] + 9 * pts[1] + 9 * pts[2] - pts[3]) / 16, atol=1e-12)


def test_loop_closes_smoothly():
    keys = [Keyframe(i, [np.cos(a), np.sin(a), 0.3], [0, 0, 0]) for i, a in enumerate(np.radians([0, 90, 180, 270]))]
    cp = CameraPath(keyframes=keys, fps=4, loop=True)
    assert cp.frame_count == 16  # 4 s: the fifth key closes the loop at t = 4
    assert np.allclose(cp.camera_at_time(4.0).position, keys[0].position)
    h = 1e-5
    v_end = (cp.camera_at_time(4.0 - 1e-9).position - cp.camera_at_time(4.0 - h).position) / (h - 1e-9)
    v_start = (cp.camera_at_time(h).position - cp.camera_at_time(0.0).position) / h
    assert np.allclose(v_end, v_start, atol=1e-3)


# ----------------------------------------------------------------------------- files


def test_nerfstudio_round_trip(tmp_path):
    cp = CameraPath(keyframes=make_keys(), fps=12, render_width=640, render_height=480)
    p = write_camera_path(tmp_path / "camera_path.json", cp)
    doc = json.loads(p.read_text())
    assert doc["render_width"] == 640 and doc["render_height"] == 480 and doc["fps"] == 12
    assert len(doc["camera_path"]) == cp.frame_count == round(doc["seconds"] * doc["fps"])
    e = doc["camera_path"][0]
    assert len(e["camera_to_world"]) == 16 and e["aspect"] == pytest.approx(640 / 480)
    # row-major: the translation is elements 3, 7, 11
    assert np.allclose(np.array(e["camera_to_world"])[[3, 7, 11]], make_keys()[0].position)
    back = read_camera_path(p)
    assert back.frame_count == cp.frame_count and back.fps == 12
    for i in range(cp.frame_count):
        a, b = cp.camera_at(i), back.camera_at(i)
        assert np.allclose(a.camera_to_world(), b.camera_to_world(), atol=1e-9)
        assert a.fov_y == pytest.approx(b.fov_y)
    assert len(back.keyframes) == 4  # kept for editing
    # writing what was read gives the same matrices again, and foreign fields survive
    doc["keyframes"] = [{"matrix": "[1,0,0,0]", "fov": 50}]
    doc["crop"] = None
    (tmp_path / "ns.json").write_text(json.dumps(doc))
    p2 = write_camera_path(tmp_path / "ns2.json", read_camera_path(tmp_path / "ns.json"))
    doc2 = json.loads(p2.read_text())
    assert doc2["keyframes"] == doc["keyframes"] and "crop" in doc2
    assert np.allclose([c["camera_to_world"] for c in doc2["camera_path"]],
                       [c["camera_to_world"] for c in doc["camera_path"]], atol=1e-12)


def test_read_keyframe_json(tmp_path):
    doc = {"keyframes": [k.to_json() for k in make_keys()], "fps": 10, "render_width": 320, "render_height": 200}
    del doc["keyframes"][0]["up"], doc["keyframes"][0]["fov"]  # optional fields
    f = tmp_path / "keys.json"
    f.write_text(json.dumps(doc))
    cp = read_camera_path(f)
    assert len(cp.keyframes) == 4 and cp.fps == 10 and (cp.render_width, cp.render_height) == (320, 200)
    assert cp.keyframes[0].fov == 45.0 and np.allclose(cp.keyframes[0].up, [0, 0, 1])
    assert np.allclose(cp.camera_at(25).position, [-4, 0, 1], atol=1e-9)
    out = write_camera_path(tmp_path / "ns.json", cp)
    assert len(json.loads(out.read_text())["camera_path"]) == 31


@pytest.mark.parametrize("doc, field", [
    ({"keyframes": [{"t": 0, "position": [0, 0], "look_at": [1, 0, 0]}]}, "keyframes[0].position"),
    ({"keyframes": [{"t": 0, "position": [0, 0, 0]}]}, "keyframes[0].look_at"),
    ({"keyframes": [{"t": 1, "position": [0, 0, 0], "look_at": [1, 0, 0]},
                    {"t": 0.5, "position": [0, 1, 0], "look_at": [1, 0, 0]}]}, "keyframes[1].t"),
    ({"keyframes": [{"t": 0, "position": [0, 0, 0], "look_at": [1, 0, 0], "fov": 200}]}, "keyframes[0].fov"),
    ({"keyframes": [{"t": 0, "position": [0, 0, 0], "look_at": [0, 0, 1]}]}, "keyframes[0].up"),
    ({"keyframes": []}, "keyframes"),
    ({"camera_path": [{"camera_to_world": [1] * 15, "fov": 50}]}, "camera_path[0].camera_to_world"),
    ({"camera_path": [{"camera_to_world": np.diag([2, 1, 1, 1.0]).ravel().tolist(), "fov": 50}]},
     "camera_path[0].camera_to_world"),
    ({"camera_path": [{"camera_to_world": np.eye(4).ravel().tolist(), "fov": "wide"}]}, "camera_path[0].fov"),
    ({"camera_path": [{"camera_to_world": np.eye(4).ravel().tolist(), "fov": 50}], "fps": 0}, "fps"),
    ({"camera_path": [{"camera_to_world": np.eye(4).ravel().tolist(), "fov": 50}], "render_width": -4},
     "render_width"),
    ({"cameras": []}, "camera_path"),
    ([1, 2], "top level"),
])
def test_malformed_files_name_file_and_field(tmp_path, doc, field):
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(doc))
    with pytest.raises(ValueError) as ei:
        read_camera_path(f)
    msg = str(ei.value)
    assert str(f) in msg and field in msg


def test_invalid_json_and_missing_file(tmp_path):
    f = tmp_path / "broken.json"
    f.write_text('{"fps": 30,\n "camera_path": [')
    with pytest.raises(ValueError, match=r"broken\.json.*line 2"):
        read_camera_path(f)
    with pytest.raises(ValueError, match="no such file"):
        read_camera_path(tmp_path / "none.json")


def test_atomic_write_leaves_target_on_failure(tmp_path):
    target = tmp_path / "p.json"
    target.write_text("old")
    cp = CameraPath(keyframes=make_keys())
    cp.extra["bad"] = object()  # not JSON-serializable: the write fails midway
    with pytest.raises(TypeError):
        write_camera_path(target, cp)
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.json"]


# ----------------------------------------------------------------------------- orbit


@pytest.mark.parametrize("frames", [1, 7, 36])
def test_orbit_path(frames):
    cp = orbit_path(BOUNDS, frames=frames, elevation=25, distance=3.0, fps=24, size=(800, 600))
    assert cp.frame_count == frames and cp.seconds == pytest.approx(frames / 24)
    assert (cp.render_width, cp.render_height) == (800, 600)
    c = (BOUNDS[0] + BOUNDS[1]) / 2
    r = np.linalg.norm(BOUNDS[1] - BOUNDS[0]) / 2
    az = []
    for i in range(frames):
        cam = cp.camera_at(i)
        off = cam.position - c
        assert np.linalg.norm(off) == pytest.approx(3.0 * r)
        assert np.allclose(cam.forward, -off / np.linalg.norm(off), atol=1e-9)  # looking at the centre
        assert np.degrees(np.arcsin(off[2] / np.linalg.norm(off))) == pytest.approx(25)
        assert np.allclose(cam.project(c, 800 / 600)[0][:2], 0, atol=1e-9)
        check_rotation(cam.rotation())
        az.append(np.degrees(np.arctan2(off[1], off[0])))
    if frames > 1:
        steps = np.mod(np.diff(az + [az[0]]), 360)
        assert np.allclose(steps, 360 / frames, atol=1e-9)


def test_orbit_path_errors():
    with pytest.raises(ValueError, match="frames"):
        orbit_path(BOUNDS, frames=0)
    with pytest.raises(ValueError, match="elevation"):
        orbit_path(BOUNDS, frames=3, elevation=100)


def test_cli_path_orbit_and_convert(tmp_path, monkeypatch, capsys):
    from splatview.algorithms import io
    from splatview.algorithms.core.datasets import PointCloud
    from splatview.app.cli import main

    monkeypatch.setitem(io.READERS, ".boundsjson",
                        lambda path, **kw: PointCloud(np.array(json.loads(path.read_text()))))
    data = tmp_path / "d.boundsjson"
    data.write_text(json.dumps(BOUNDS.tolist()))
    out = tmp_path / "orbit.json"
    rc = main(["path", "orbit", str(data), "-o", str(out), "--frames", "12", "--elevation", "30",
               "--distance", "2", "--fps", "24", "--size", "640x360"])
    assert rc == 0
    cp = read_camera_path(out)
    assert cp.frame_count == 12 and cp.fps == 24 and (cp.render_width, cp.render_height) == (640, 360)
    r = np.linalg.norm(BOUNDS[1] - BOUNDS[0]) / 2
    assert np.linalg.norm(cp.camera_at(5).position - BOUNDS.mean(axis=0)) == pytest.approx(2 * r)
    assert main(["path", "orbit", str(data), "-o", str(out), "--frames", "12", "--size", "640by360"]) != 0
    keys = tmp_path / "keys.json"
    keys.write_text(json.dumps({"keyframes": [k.to_json() for k in make_keys()], "fps": 10}))
    out2 = tmp_path / "ns.json"
    assert main(["path", "convert", str(keys), "-o", str(out2), "--fps", "20"]) == 0
    assert len(json.loads(out2.read_text())["camera_path"]) == read_camera_path(out2).frame_count == 61
    capsys.readouterr()
    assert main(["path", "convert", str(tmp_path / "missing.json"), "-o", str(out2)]) == 1
    assert "missing.json" in capsys.readouterr().err


def test_camera_modules_import_no_gl():
    import subprocess
    import sys
    code = ("import sys, app.camera, app.camera_path, assets; "
            "bad = [m for m in ('moderngl', 'glfw', 'imgui_bundle') if m in sys.modules]; print(bad); "
            "sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


@pytest.mark.parametrize("loop", [False, True])
def test_keys_sharing_a_target_keep_it_centred(loop):
    """Three keys around (and one above) the origin, all looking at it: every in-between camera looks at
    the origin (slerping the key rotations alone would aim up to ~40 degrees away from it)."""
    keys = [Keyframe(0.0, (3, 0, 0), (0, 0, 0), up=(0, 0, 1)), Keyframe(1.0, (0, 3, 0.5), (0, 0, 0), up=(0, 0, 1)),
            Keyframe(2.0, (0, 0.3, 3), (0, 0, 0), up=(0, 1, 0)), Keyframe(3.0, (-3, 0, 0), (0, 0, 0), up=(0, 0, 1))]
    path = CameraPath(keyframes=keys, fps=20.0, loop=loop)
    worst = 0.0
    for i in range(path.frame_count):
        cam = path.camera_at(i)
        to_origin = -cam.position / np.linalg.norm(cam.position)
        worst = max(worst, float(np.degrees(np.arccos(np.clip(np.dot(cam.forward, to_origin), -1, 1)))))
        R = cam.rotation()
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-9)
    assert worst < 1e-4, worst          # degrees (arccos near 1 amplifies round-off)

"""The world up axis: default framing, orbits and standard views follow it (y-up data such as the
Stanford scans)."""
import numpy as np
import pytest

from splatview.app.camera import Camera, up_rotation

B = np.array([[-1.0, -2.0, -0.5], [1.0, 2.0, 0.5]])


@pytest.mark.parametrize("up", ["x", "-x", "y", "-y", "z", "-z"])
def test_up_rotation_maps_z_to_axis(up):
    R = up_rotation(up)
    axis = {"x": [1, 0, 0], "y": [0, 1, 0], "z": [0, 0, 1]}[up.strip("-")]
    axis = -np.array(axis) if up.startswith("-") else np.array(axis)
    assert np.allclose(R @ [0, 0, 1], axis)
    assert np.allclose(R.T @ R, np.eye(3)) and np.isclose(np.linalg.det(R), 1)


def test_default_framing_with_y_up():
    cam = Camera.default_for_bounds(B, aspect=1.5, up="y")
    assert np.allclose(cam.world_up, [0, 1, 0])
    assert cam.true_up[1] > 0.85                        # elevation 25°: up tilts, mostly +y
    # elevation above the y-up "ground": the camera sits 25° above the xz plane seen from the target
    off = (cam.position - cam.target) / cam.distance
    assert np.isclose(np.degrees(np.arcsin(off[1])), 25.0, atol=1e-6)
    # the box is in view and fills 90% of the limiting image dimension
    corners = np.array([[x, y, z] for x in B[:, 0] for y in B[:, 1] for z in B[:, 2]])
    ndc = cam.project(corners, 1.5)
    assert np.abs(ndc[:, :2]).max() == pytest.approx(0.9, abs=1e-9) and (np.abs(ndc[:, 2]) < 1).all()


def test_orbit_turns_about_world_up_and_keeps_elevation():
    cam = Camera.default_for_bounds(B, up="y")
    c = cam.target.copy()
    el0 = np.degrees(np.arcsin((cam.position - c)[1] / cam.distance))
    d0 = cam.distance
    for _ in range(7):
        cam.orbit(37.0, 0.0)
    el1 = np.degrees(np.arcsin((cam.position - c)[1] / cam.distance))
    assert np.isclose(el0, el1, atol=1e-9) and np.isclose(cam.distance, d0)
    cam.orbit(0.0, 10.0)
    el2 = np.degrees(np.arcsin((cam.position - c)[1] / cam.distance))
    assert np.isclose(el2, el0 + 10.0, atol=1e-6)


def test_standard_views_keep_world_up():
    cam = Camera.default_for_bounds(B, up="y")
    cam.standard_view("+x")
    assert np.allclose(cam.forward, [1, 0, 0]) and np.allclose(cam.true_up, [0, 1, 0])
    cam.standard_view("-y")                             # looking down the up axis: some other up
    assert np.allclose(cam.forward, [0, -1, 0]) and abs(np.dot(cam.true_up, [0, 1, 0])) < 1e-9


def test_arcball_keeps_distance_and_undoes():
    """An arcball drag keeps the distance to the target and an orthonormal frame; the reverse drag
    restores the camera; a small horizontal drag through the center turns about the view's up axis."""
    cam = Camera.default_for_bounds(B)
    start = cam.copy()
    d0 = cam.distance
    cam.arcball((-0.2, 0.1), (0.3, -0.25))
    assert np.isclose(cam.distance, d0)
    R = cam.rotation()
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-9)
    assert not np.allclose(cam.position, start.position)
    cam.arcball((0.3, -0.25), (-0.2, 0.1))
    assert np.allclose(cam.position, start.position, atol=1e-9) and np.allclose(cam.true_up, start.true_up, atol=1e-9)
    c2 = start.copy()
    c2.arcball((0.0, 0.0), (0.1, 0.0))
    assert np.allclose(c2.true_up, start.true_up, atol=1e-9)          # rotation about the up axis
    # the scene turns with the cursor: the camera moves to the left (toward -right)
    assert np.dot(c2.position - start.position, start.right) < 0


def test_orbit_path_rejects_bad_fps():
    from splatview.app.camera_path import CameraPath, orbit_path
    for fps in (0, -1, float("nan"), 1e-8, 1e6):
        with pytest.raises(ValueError, match=r"fps must be in \[0.001, 1000\]"):
            orbit_path(B, frames=4, fps=fps)
        with pytest.raises(ValueError, match=r"fps: must be in \[0.001, 1000\]"):
            CameraPath(fps=fps)

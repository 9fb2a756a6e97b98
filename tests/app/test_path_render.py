"""Headless camera-path rendering: one PNG per path frame, a video with the path's frame count, and the
motion the path implies (a turntable moves an off-center object's image exactly as projected)."""
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from splatview.algorithms import io
from splatview.algorithms.core.datasets import TriangleMesh
from splatview.app.camera_path import orbit_path, read_camera_path, write_camera_path
from splatview.assets.surfaces import sphere_mesh


def _two_spheres() -> TriangleMesh:
    a, b = sphere_mesh(3, 0.3, center=(1.0, 0.0, 0.0)), sphere_mesh(3, 0.3, center=(-1.0, 0.0, 0.0))
    col = np.concatenate([np.tile([255, 0, 0], (a.n_points, 1)),
                          np.tile([0, 0, 255], (b.n_points, 1))]).astype(np.uint8)
    return TriangleMesh(np.concatenate([a.points, b.points]), np.concatenate([a.faces, b.faces + a.n_points]),
                        colors=col)


def sv(*args):
    return subprocess.run([sys.executable, "-m", "splatview", *map(str, args)], capture_output=True, text=True,
                          timeout=300)


def test_turntable_frames_follow_the_projection(tmp_path):
    mesh = _two_spheres()
    f = tmp_path / "two.ply"
    io.write(f, mesh)
    cp = orbit_path(mesh.bounds, frames=12, elevation=15, distance=3.0, size=(160, 120))
    path = write_camera_path(tmp_path / "orbit.json", cp)
    out = tmp_path / "frames"
    r = sv("render", f, "--camera-path", path, "-o", str(out) + "/", "--lighting", "off", "--background", "0,0,0")
    assert r.returncode == 0, r.stderr
    files = sorted(out.glob("*.png"))
    assert len(files) == cp.frame_count == 12
    cp2 = read_camera_path(path)
    moved = []
    for i, fn in enumerate(files):
        img = np.asarray(Image.open(fn)).astype(int)
        assert img.shape == (120, 160, 3)
        red = (img[..., 0] > 100) & (img[..., 2] < 60)
        cam = cp2.camera_at(i)
        ndc = cam.project([[1.0, 0.0, 0.0]], 160 / 120)[0]
        px = np.array([(ndc[0] + 1) / 2 * 160, (1 - ndc[1]) / 2 * 120])
        if red.sum() < 30:      # hidden behind the blue sphere in this frame
            continue
        ys, xs = np.nonzero(red)
        centroid = np.array([xs.mean() + 0.5, ys.mean() + 0.5])
        assert np.linalg.norm(centroid - px) < 2.0, (i, centroid, px)
        moved.append(px)
    assert len(moved) >= 8
    steps = np.linalg.norm(np.diff(np.array(moved), axis=0), axis=1)
    assert steps.max() > 5          # the object really moves across frames


@pytest.mark.parametrize("ext", [".gif", ".mp4"])
def test_video_has_the_path_frame_count(tmp_path, ext):
    import imageio.v2 as imageio
    mesh = _two_spheres()
    f = tmp_path / "two.ply"
    io.write(f, mesh)
    path = write_camera_path(tmp_path / "p.json", orbit_path(mesh.bounds, frames=10, size=(96, 64)))
    out = tmp_path / f"turn{ext}"
    r = sv("render", f, "--camera-path", path, "-o", out)
    assert r.returncode == 0, r.stderr
    reader = imageio.get_reader(out)
    n = reader.count_frames() if ext == ".mp4" else len(list(reader))
    assert n == 10
    assert not list(tmp_path.glob(".*partial*"))       # the temporary file was renamed into place


def test_thumbnails_one_per_file(tmp_path):
    mesh = _two_spheres()
    a, b = tmp_path / "a.ply", tmp_path / "b.obj"
    io.write(a, mesh)
    io.write(b, sphere_mesh(2))
    r = sv("render", a, b, "--thumbnails", tmp_path / "thumbs", "--size", "64x64")
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in (tmp_path / "thumbs").glob("*.png")) == ["a.ply.png", "b.obj.png"]

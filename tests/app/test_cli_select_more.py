"""`splatview select` with --approx/--tol, --gradient, and components of point selections, checked
against independent numpy / scipy computations on a two-blob volume."""
import subprocess
import sys

import numpy as np
from scipy import ndimage

from splatview.algorithms import io
from splatview.algorithms.core.datasets import ImageData


def sv(*args):
    return subprocess.run([sys.executable, "-m", "splatview", *map(str, args)], capture_output=True, text=True,
                          timeout=120)


def blobs(tmp_path):
    n = 24
    h = 2 / (n - 1)
    c = -1 + h * np.arange(n)
    x, y, z = np.meshgrid(c, c, c, indexing="ij")
    f = np.exp(-((x - 0.5) ** 2 + y ** 2 + z ** 2) / 0.05) + np.exp(-((x + 0.5) ** 2 + y ** 2 + z ** 2) / 0.05)
    im = ImageData((n, n, n), origin=(-1, -1, -1), spacing=(h, h, h), point_data={"f": f.astype(np.float32)})
    return io.write(tmp_path / "blobs.vti", im), f.astype(np.float32), h


def test_select_approx_gradient_and_point_components(tmp_path):
    src, f, h = blobs(tmp_path)
    r = sv("select", src, "-o", tmp_path / "a.ply", "--approx", 0.5, "--tol", 0.1)
    assert r.returncode == 0, r.stderr
    assert io.read(tmp_path / "a.ply").n_points == int((np.abs(f - 0.5) <= 0.1).sum()) > 0
    r = sv("select", src, "-o", tmp_path / "g.ply", "--gradient", 2.0)
    assert r.returncode == 0, r.stderr
    gx, gy, gz = np.gradient(f.astype(np.float64), h, h, h)
    assert io.read(tmp_path / "g.ply").n_points == int((np.sqrt(gx ** 2 + gy ** 2 + gz ** 2) >= 2.0).sum()) > 0
    r = sv("select", src, "-o", tmp_path / "c.ply", "--min", 0.3, "--points", "--components", "all")
    assert r.returncode == 0, r.stderr
    out = io.read(tmp_path / "c.ply")
    lab, n = ndimage.label(f >= 0.3, structure=np.ones((3, 3, 3)))
    assert n == 2 and out.n_points == int((f >= 0.3).sum())
    assert sorted(np.unique(out.point_data["component"]).tolist()) == [0, 1]
    r = sv("select", src, "-o", tmp_path / "l.ply", "--min", 0.3, "--points", "--components", "largest")
    sizes = np.bincount(lab.ravel())[1:]
    assert io.read(tmp_path / "l.ply").n_points == int(sizes.max())
    r = sv("select", src, "-o", tmp_path / "x.ply", "--approx", 0.5)
    assert r.returncode != 0 and "--tol" in r.stderr

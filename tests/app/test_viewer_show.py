"""``splatview.show`` with a display (Xvfb): the viewer opens on in-memory datasets, and the call returns
when the window closes (here after ``screenshot=`` saved it)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

pytestmark = pytest.mark.skipif(shutil.which("xvfb-run") is None and not os.environ.get("DISPLAY"),
                                reason="needs xvfb-run (apt install xvfb) or a DISPLAY to open the viewer window")

CODE = """
import numpy as np, splatview
from splatview.assets.surfaces import sphere_cloud
c = sphere_cloud(20000, seed=2)
c = c.replace(colors=np.tile(np.uint8([230, 40, 40]), (c.n_points, 1)))
r = splatview.show(c, size=(800, 600), screenshot="shown.png", mode="disc")
print("returned", r)
"""


def test_show_opens_the_viewer_on_in_memory_data_and_returns(tmp_path):
    """A reviewer sees the viewer window: panels docked at the left, the red disc-splatted sphere in the
    scene area."""
    cmd = [sys.executable, "-c", CODE]
    if shutil.which("xvfb-run"):
        cmd = ["xvfb-run", "-a", "-s", "-screen 0 1280x800x24", *cmd]
    env = dict(os.environ, SPLATVIEW_NO_INI="1")
    r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    out = r.stdout + r.stderr
    if r.returncode != 0 and "cannot open display" in out.lower():
        pytest.skip(f"no usable X display: {out.strip().splitlines()[-1:]}")
    assert r.returncode == 0, out[-3000:]
    assert "returned None" in r.stdout, out[-3000:]
    from PIL import Image
    img = np.asarray(Image.open(tmp_path / "shown.png").convert("RGB")).astype(int)
    red = (img[..., 0] > 150) & (img[..., 1] < 110) & (img[..., 2] < 110)
    assert red.mean() > 0.02, f"red sphere covers {red.mean():.4f} of the window"
    ys, xs = np.nonzero(red)
    assert xs.mean() > img.shape[1] * 0.3          # in the scene area, right of the docked panels

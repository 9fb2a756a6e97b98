"""GL contexts: EGL and the OSMesa fallback both give GL >= 3.3 core and render through the same
offscreen path; when no backend works the error names the packages to install."""
import subprocess
import sys

import pytest


@pytest.mark.parametrize("backend", ["egl", "osmesa"])
def test_backend_renders_same_image(backend):
    """Each backend, in a fresh process, renders a sphere mesh; both images are identical in size and
    object coverage (llvmpipe in both cases here)."""
    code = (
        "import numpy as np\n"
        "from splatview.app.gpu.context import headless_context, gl_info\n"
        "from splatview.app.gpu.renderer import Renderer\n"
        "from splatview.app.scene import Layer, RenderSettings\n"
        "from splatview.app.camera import Camera\n"
        "from splatview.assets.surfaces import sphere_mesh\n"
        f"ctx = headless_context('{backend}')\n"
        "assert ctx.version_code >= 330\n"
        "r = Renderer(ctx)\n"
        "cam = Camera(position=(0,0,4), target=(0,0,0), up=(0,1,0), ortho=True, ortho_height=2.4)\n"
        "img = r.render([Layer('s', sphere_mesh(4))], cam, RenderSettings(background=(0,0,0)), (96, 96)).rgb()\n"
        "print((img.sum(-1) > 0).sum())\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    if out.returncode != 0 and "GLUnavailable" in out.stderr:
        pytest.skip(f"{backend} not available: {out.stderr.strip().splitlines()[-1]}")
    assert out.returncode == 0, out.stderr
    covered = int(out.stdout.strip().splitlines()[-1])
    expected = 3.14159 * (96 / 2.4) ** 2          # unit sphere: disk of radius 40 px
    assert abs(covered - expected) / expected < 0.02


def test_missing_gl_names_packages(monkeypatch):
    from splatview.app.gpu import context
    monkeypatch.setattr(context, "_cached", {})

    def fail():
        raise OSError("libEGL.so.1: cannot open shared object file")
    monkeypatch.setattr(context, "_egl", fail)
    monkeypatch.setattr(context, "_osmesa", fail)
    with pytest.raises(context.GLUnavailable) as e:
        context.headless_context("auto")
    msg = str(e.value)
    assert "egl:" in msg and "osmesa:" in msg and "apt-get install" in msg and "libegl" in msg.lower()

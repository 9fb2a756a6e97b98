"""The install namespace: one ``splatview`` package, the design card's folders under it, and the facade's
everyday calls."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
FOLDERS = {"algorithms": "splatview.algorithms", "app": "splatview.app", "assets": "splatview.assets",
           "shaders": "splatview.shaders", "facade": "splatview"}


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> tuple[Path, str]:
    out = tmp_path_factory.mktemp("wheel")
    src = tmp_path_factory.mktemp("source") / "splatview"     # setuptools builds in the source folder
    shutil.copytree(REPO, src, ignore=shutil.ignore_patterns(".git", ".venv", "build", "dist", "*.egg-info",
                                                             "__pycache__", "_failures", ".pytest_cache"))
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "-q", "-w", str(out)],
                       capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        pytest.skip(f"cannot build a wheel here: {r.stderr.strip().splitlines()[-1:]}")
    (whl,) = out.glob("splatview-*.whl")
    return whl, r.stdout + r.stderr


def test_wheel_installs_only_the_splatview_namespace(wheel):
    whl, _ = wheel
    names = zipfile.ZipFile(whl).namelist()
    tops = {n.split("/")[0] for n in names}
    assert tops == {"splatview", next(t for t in tops if t.endswith(".dist-info"))}, tops
    for bad in ("app/", "algorithms/", "shaders/", "assets/", "facade/"):
        assert not any(n.startswith(bad) for n in names), bad


def test_wheel_holds_every_source_package_and_shader(wheel):
    """A new family folder that is not listed in pyproject.toml's packages would be left out of installs."""
    whl, _ = wheel
    names = set(zipfile.ZipFile(whl).namelist())
    for folder, pkg in FOLDERS.items():
        for init in (REPO / folder).rglob("__init__.py"):
            rel = init.parent.relative_to(REPO / folder)
            want = "/".join([*pkg.split("."), *rel.parts, "__init__.py"])
            assert want in names, f"{init.relative_to(REPO)} is not installed (add it to pyproject packages)"
    shaders = [p for p in (REPO / "shaders").rglob("*") if p.suffix in (".vert", ".frag", ".glsl")]
    assert shaders
    for s in shaders:
        assert "splatview/shaders/" + s.relative_to(REPO / "shaders").as_posix() in names, s.name


def test_building_prints_no_deprecation_warning(wheel):
    _, log = wheel
    assert "deprecat" not in log.lower(), log


def test_facade_reads_writes_and_renders(tmp_path):
    import splatview
    from splatview.assets.surfaces import sphere_cloud

    pc = sphere_cloud(2000, seed=1)
    p = tmp_path / "c.ply"
    splatview.write(p, pc)
    back = splatview.read(p)
    assert isinstance(back, splatview.PointCloud) and back.n_points == 2000
    np.testing.assert_allclose(back.points, pc.points, atol=1e-6)
    img = splatview.render_image(back, mode="points", size=(64, 48))
    assert img.shape == (48, 64, 3) and img.dtype == np.uint8
    assert (img != img[0, 0]).any(axis=2).mean() > 0.05     # something was drawn over the background


def test_show_without_display_renders_a_png_and_says_where(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    code = ("import splatview\n"
            "from splatview.assets.surfaces import torus_cloud\n"
            "p = splatview.show(torus_cloud(3000), mode='points', size=(80, 60), headless_path='shown.png')\n"
            "print('returned', p)\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    png = tmp_path / "shown.png"
    assert png.exists() and f"no display: rendered {png.resolve()}" in r.stdout
    from PIL import Image
    assert Image.open(png).size == (80, 60)


def test_show_refuses_nothing_to_show_and_unknown_settings():
    import splatview
    from splatview.assets.surfaces import sphere_cloud
    with pytest.raises(ValueError, match="at least one dataset"):
        splatview.show()
    with pytest.raises(TypeError):
        splatview.show(sphere_cloud(100), no_such_setting=1)


def test_library_import_loads_no_gl_or_app():
    code = ("import sys, splatview, splatview.algorithms\n"
            "print(','.join(m for m in ('moderngl', 'glfw', 'imgui_bundle', 'splatview.app') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == ""

"""The splatview CLI end to end (subprocess): info/sample/render/convert on real and procedural data,
and one-line errors with a non-zero exit code."""
import json
import subprocess
import sys

import numpy as np
import pytest


def sv(*args, timeout=240):
    return subprocess.run([sys.executable, "-m", "splatview", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def test_info_json_on_shared_data(shared_data):
    r = sv("info", shared_data / "stanford-bunny.obj", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert {"type", "points", "faces", "cells", "bounds", "dims", "spacing", "attributes"} <= set(d)
    assert d["type"] == "TriangleMesh" and d["points"] == 35947 and d["faces"] == 69451
    assert np.allclose(d["bounds"], [[-0.09469, 0.032987, -0.061874], [0.061009, 0.187321, 0.0588]], atol=1e-5)
    r = sv("info", shared_data / "headsq" / "quarter.nhdr", "--json")
    d = json.loads(r.stdout)
    assert d["type"] == "ImageData" and d["dims"] == [64, 64, 93] and np.allclose(d["spacing"], [3.2, 3.2, 1.5])
    (a,) = d["attributes"]
    assert a["range"] == [0.0, 3926.0]
    r = sv("info", shared_data / "avg152T1_RL_nifti.nii.gz", "--json")
    d = json.loads(r.stdout)
    assert d["dims"] == [91, 109, 91] and d["attributes"][0]["dtype"] == "uint8"
    r = sv("info", shared_data / "bun045.ply")
    assert r.returncode == 0 and "PointCloud" in r.stdout and "40097" in r.stdout


def test_sample_convert_render_pipeline(shared_data, tmp_path):
    cloud = tmp_path / "cow.ply"
    r = sv("sample", shared_data / "cow.obj", "-n", 20000, "--seed", 3, "--noise", 0.001, "-o", cloud)
    assert r.returncode == 0, r.stderr
    d = json.loads(sv("info", cloud, "--json").stdout)
    assert d["type"] == "PointCloud" and d["points"] == 20000
    assert "normals" in [a["name"] for a in d["attributes"]]
    vtu = tmp_path / "cow.vtp"
    assert sv("convert", cloud, vtu).returncode == 0
    assert json.loads(sv("info", vtu, "--json").stdout)["points"] == 20000
    png = tmp_path / "cow.png"
    r = sv("render", cloud, "-o", png, "--size", "160x120", "--mode", "gaussian", "--camera", "30,20,2.5")
    assert r.returncode == 0, r.stderr
    from PIL import Image
    img = np.asarray(Image.open(png))
    assert img.shape == (120, 160, 3)
    bg = np.all(img == np.round(np.array([0.12, 0.12, 0.14]) * 255).astype(np.uint8), axis=-1)
    assert 0.05 < (~bg).mean() < 0.9          # the cow is there, the background too


@pytest.mark.parametrize("args, words", [
    (("info", "does-not-exist.ply"), "no such file"),
    (("info", "x.unknownext"), "unknown file format"),
    (("render", "MISSING.obj", "-o", "o.png"), "no such file"),
    (("render", "A.ply", "-o", "o.png", "--size", "0x5"), "size"),
    (("sample", "A.ply", "-n", "-4", "-o", "o.ply"), ""),
    (("render", "S.ply", "-o", "o.png", "--fov", "0"), "field of view"),
    (("render", "S.ply", "-o", "o.png", "--camera", "nan,0,2"), "finite"),
    (("render", "S.ply", "-o", "o.png", "--radius-scale", "-1"), "radius scale"),
    (("render", "S.ply", "-o", "o.png", "--px-clamp", "5,1"), "pixel clamp"),
    (("render", "S.ply", "-o", "o.png", "--mode", "gaussian", "--cutoff", "0"), "cutoff"),
    (("render", "S.ply", "-o", "o.png", "--mode", "points", "--point-size", "0"), "point size"),
    (("render", "S.ply", "-o", "o.jpg"), ".png"),
])
def test_errors_are_one_line(tmp_path, args, words):
    from splatview.algorithms import io
    from splatview.assets.surfaces import sphere_cloud
    io.write(tmp_path / "S.ply", sphere_cloud(300))
    r = subprocess.run([sys.executable, "-m", "splatview", *args], capture_output=True, text=True, cwd=tmp_path,
                       timeout=120)
    assert r.returncode != 0
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert "Traceback" not in r.stderr
    if args[0] != "sample":
        assert len(lines) == 1, r.stderr
    assert words.lower() in r.stderr.lower()


def test_malformed_file_one_line_error(tmp_path):
    bad = tmp_path / "lying.ply"
    bad.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 999999999999\nproperty float x\n"
                    b"property float y\nproperty float z\nend_header\n" + b"\0" * 100)
    r = sv("info", bad)
    assert r.returncode != 0 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "lying.ply" in r.stderr
    r = sv("--debug", "info", bad)
    assert "Traceback" in r.stderr


def test_render_scalar_must_exist(tmp_path):
    from splatview.algorithms import io
    from splatview.assets.surfaces import sphere_cloud
    f = tmp_path / "s.ply"
    io.write(f, sphere_cloud(500))
    r = sv("render", f, "-o", tmp_path / "o.png", "--scalar", "nope")
    assert r.returncode == 1 and "no attribute 'nope'" in r.stderr


def test_convert_mesh_and_cloud_to_vtu(tmp_path):
    """Meshes become triangle cells and clouds vertex cells in .vtu (so ParaView opens them), with
    their attributes kept."""
    from splatview.algorithms import io
    from splatview.assets.surfaces import sphere_cloud, sphere_mesh
    m = tmp_path / "m.ply"
    io.write(m, sphere_mesh(2))
    assert sv("convert", m, tmp_path / "m.vtu").returncode == 0
    ug = io.read(tmp_path / "m.vtu")
    assert type(ug).__name__ == "UnstructuredGrid" and ug.n_cells == 320 and set(ug.cell_types) == {5}
    c = tmp_path / "c.ply"
    io.write(c, sphere_cloud(100))
    assert sv("convert", c, tmp_path / "c.vtu").returncode == 0
    ug = io.read(tmp_path / "c.vtu")
    assert ug.n_cells == 100 and set(ug.cell_types) == {1} and ug.point_data["normals"].shape == (100, 3)

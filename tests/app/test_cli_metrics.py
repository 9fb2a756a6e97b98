"""``splatview metrics`` end to end: meshes written with the project's writers, the printed and JSON
results checked against independently known values (closed sphere, torus genus, a hole's three boundary
edges, the offset of a scaled copy, a cloud on the surface), and bad input as one-line errors."""
from __future__ import annotations

import json

import numpy as np
import pytest

from splatview.algorithms import io
from splatview.algorithms.points.sampling import sample_surface
from splatview.app.cli import main
from splatview.assets.surfaces import sphere_mesh, torus_mesh


def _write(tmp_path, ds, name):
    path = tmp_path / name
    io.write(path, ds)
    return path


def _json(capsys) -> dict:
    return json.loads(capsys.readouterr().out)


def _one_line_error(capsys, *words):
    lines = capsys.readouterr().err.strip().splitlines()
    err = lines[-1] if lines else ""
    assert [ln for ln in lines if ln.startswith("splatview:")] == [err] and err.startswith("splatview: error:"), lines
    for w in words:
        assert w in err, err


def test_metrics_of_a_torus_as_json(tmp_path, capsys):
    path = _write(tmp_path, torus_mesh(nu=32, nv=16), "t.ply")
    assert main(["metrics", str(path), "--json"]) == 0
    d = _json(capsys)
    m = d["metrics"]
    assert m["triangles"] == 2 * 32 * 16 and m["genus"] == 1 and m["watertight"] and m["oriented"]
    assert m["aspect_histogram"]["edges"][-1] is None            # the open last bin, JSON-safe
    assert sum(m["aspect_histogram"]["counts"]) == m["triangles"]
    assert "compare" not in d


def test_metrics_table_names_a_hole(tmp_path, capsys):
    s = sphere_mesh(2)
    path = _write(tmp_path, s.replace(faces=s.faces[1:]), "holed.ply")
    assert main(["metrics", str(path)]) == 0
    out = capsys.readouterr().out
    rows = {ln.split("  ")[1].strip(): ln.split("  ")[-1].strip() for ln in out.splitlines()
            if ln.startswith("  ") and not ln.startswith("   ") and "  " in ln.strip()}
    assert rows["boundary edges"] == "3" and rows["watertight"] == "no" and rows["genus"].startswith("n/a")
    assert "aspect ratio" in out


def test_metrics_against_a_scaled_copy(tmp_path, capsys):
    s = sphere_mesh(4)
    a = _write(tmp_path, s, "a.ply")
    b = _write(tmp_path, s.replace(points=s.points * 1.02), "b.ply")
    assert main(["metrics", str(a), str(b), "--json", "--samples", "20000"]) == 0
    r = _json(capsys)["compare"]
    assert r["chamfer_abs"] == pytest.approx(0.02, rel=0.01) and r["hausdorff_abs"] == pytest.approx(0.02, rel=0.02)
    assert r["chamfer"] == pytest.approx(0.02 / (2 * 1.02 * np.sqrt(3)), rel=0.03)   # diagonal of the +-1.02 box
    assert r["samples"] == 20000 and r["reference"] == "mesh"


def test_metrics_against_a_cloud_on_the_surface(tmp_path, capsys):
    s = sphere_mesh(3)
    a = _write(tmp_path, s, "a.ply")
    c = _write(tmp_path, sample_surface(s, 5000, seed=2), "c.ply")
    assert main(["metrics", str(a), str(c), "--samples", "5000"]) == 0
    out = capsys.readouterr().out
    assert "cloud" in out and "all 5000 cloud points" in out
    line = [ln for ln in out.splitlines() if "mean reference -> mesh" in ln][0]
    assert float(line.split()[-1]) < 1e-6


def test_metrics_rejects_bad_input(tmp_path, capsys):
    cloud = _write(tmp_path, sample_surface(sphere_mesh(1), 100, seed=0), "c.ply")
    assert main(["metrics", str(cloud)]) == 1
    _one_line_error(capsys, "expected a triangle mesh")
    mesh = _write(tmp_path, sphere_mesh(1), "m.ply")
    assert main(["metrics", str(mesh), str(mesh), "--samples", "0"]) == 2
    assert "--samples" in capsys.readouterr().err
    assert main(["metrics", str(tmp_path / "missing.ply")]) == 1
    _one_line_error(capsys)

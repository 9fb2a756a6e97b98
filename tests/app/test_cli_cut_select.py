"""``splatview cut`` and ``splatview select`` end to end on procedural volumes (written with the
project's own writers) and on the MRI volume; results checked with ``info --json`` and counts
worked out by hand."""
import json
import subprocess
import sys

import numpy as np
import pytest

from splatview.algorithms import io
from splatview.algorithms.core.datasets import ImageData
from splatview.app.cli import main


def _ramp_file(tmp_path, dims=(10, 4, 3)):
    i = np.meshgrid(*[np.arange(d) for d in dims], indexing="ij")[0].astype(np.float32)
    path = tmp_path / "ramp.vti"
    io.write(path, ImageData(dims, origin=(1, 2, 3), spacing=(0.5, 1, 2), point_data={"f": i}))
    return path


def _info(path, capsys):
    capsys.readouterr()
    assert main(["info", str(path), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_cut_brick_and_slice(tmp_path, capsys):
    src = _ramp_file(tmp_path)
    out = tmp_path / "b.vti"
    assert main(["cut", str(src), "-o", str(out), "--brick", "1:9,0:3,1:2,2"]) == 0
    d = _info(out, capsys)
    assert d["dims"] == [5, 2, 1]
    assert np.allclose(d["spacing"], [1.0, 2.0, 4.0]) and np.allclose(d["origin"], [1.5, 2, 5])
    (a,) = [x for x in d["attributes"] if x["association"] == "point"]
    assert a["range"] == [1.0, 9.0]
    out2 = tmp_path / "s.vti"
    assert main(["cut", str(src), "-o", str(out2), "--slice", "x=4"]) == 0
    d = _info(out2, capsys)
    assert d["dims"] == [1, 4, 3] and d["bounds"][0][0] == 3.0
    assert main(["cut", str(src), "-o", str(tmp_path / "c.vti"), "--slice", "x=4,y=middle"]) == 0
    assert _info(tmp_path / "c.vti", capsys)["dims"] == [1, 1, 3]


def test_cut_errors_are_one_line(tmp_path, capsys):
    src = _ramp_file(tmp_path)
    assert main(["cut", str(src), "-o", str(tmp_path / "x.vti"), "--brick", "5:2,0:3,0:2"]) == 1
    err = capsys.readouterr().err
    assert "inverted" in err and len(err.strip().splitlines()) == 1
    assert main(["cut", str(src), "-o", str(tmp_path / "x.vti"), "--brick", "0:10,0:3,0:2"]) == 1
    assert "out of range" in capsys.readouterr().err
    assert main(["cut", str(src), "-o", str(tmp_path / "x.vti"), "--slice", "q=1"]) != 0
    assert main(["cut", str(src), "-o", str(tmp_path / "x.ply"), "--plane", "1,2"]) != 0


def test_cut_plane_sphere_probe(tmp_path, capsys):
    src = _ramp_file(tmp_path, (12, 12, 12))
    plane = tmp_path / "p.ply"
    assert main(["cut", str(src), "-o", str(plane), "--plane", "1,0,0,-3.3"]) == 0  # x = 3.3 in world units
    m = io.read(plane)
    assert np.allclose(m.points[:, 0], 3.3, atol=1e-5)
    assert np.allclose(m.face_areas().sum(), 11 * 1 * 11 * 2)  # the y-z extent of the volume
    assert np.allclose(m.point_data["f"], (3.3 - 1) / 0.5, atol=1e-4)  # f = i = (x - 1) / 0.5
    sph = tmp_path / "s.vtu"
    assert main(["cut", str(src), "-o", str(sph), "--sphere", "4,8,14,2.2"]) == 0
    d = _info(sph, capsys)
    assert d["type"] == "UnstructuredGrid" and d["cells"] > 0
    for flag, val in (("--cylinder", "4,8,14,0,0,1,1.5"), ("--quadric", "1,1,1,0,0,0,-8,-16,-28,260"),
                      ("--box", "2,5,8,5,10,20"), ("--iso", "5.5")):
        assert main(["cut", str(src), "-o", str(tmp_path / "q.ply"), flag, val]) == 0, flag
    pr = tmp_path / "pr.ply"
    assert main(["cut", str(src), "-o", str(pr), "--probe", str(plane)]) == 0
    out = io.read(pr)
    assert np.allclose(out.point_data["f"], 4.6, atol=1e-4) and out.point_data["valid"].min() == 1


def test_select_cells_points_components(tmp_path, capsys):
    src = _ramp_file(tmp_path)  # cells 9 x 3 x 2 = 54, cell i spans f = i .. i+1
    for crit, n in (("any", 24), ("all", 12), ("center", 18)):
        out = tmp_path / f"{crit}.vtu"
        assert main(["select", str(src), "-o", str(out), "--range", "3.5:6.2", "--criterion", crit]) == 0
        assert _info(out, capsys)["cells"] == n, crit
    assert main(["select", str(src), "-o", str(tmp_path / "m.vtu"), "--min", "8.5"]) == 0
    assert _info(tmp_path / "m.vtu", capsys)["cells"] == 6
    assert main(["select", str(src), "-o", str(tmp_path / "pts.ply"), "--max", "1", "--points"]) == 0
    assert _info(tmp_path / "pts.ply", capsys)["points"] == 2 * 12
    assert main(["select", str(src), "-o", str(tmp_path / "cc.vtu"), "--range", "3.5:6.2", "--criterion", "all",
                 "--components", "largest", "--connectivity", "face"]) == 0
    assert _info(tmp_path / "cc.vtu", capsys)["cells"] == 12
    assert main(["select", str(src), "-o", str(tmp_path / "bad.vtu"), "--range", "5:1"]) != 0
    assert main(["select", str(src), "-o", str(tmp_path / "bad.vtu"), "--min", "1", "--components", "nope"]) != 0


def test_select_two_blobs_components(tmp_path, capsys):
    p = np.zeros((16, 14, 12), np.float32)
    p[2:6, 2:6, 2:6] = 1
    p[9:12, 9:12, 8:11] = 1
    src = tmp_path / "blobs.vti"
    io.write(src, ImageData(p.shape, point_data={"p": p}))
    out = tmp_path / "b.vtu"
    assert main(["select", str(src), "-o", str(out), "--min", "0.5", "--criterion", "all", "--components", "all"]) == 0
    ug = io.read(out)
    assert sorted(np.bincount(ug.cell_data["component"].astype(int)).tolist()) == [8, 27]
    assert main(["select", str(src), "-o", str(out), "--min", "0.5", "--criterion", "all",
                 "--components", "seed=10,10,9"]) == 0
    assert io.read(out).n_cells == 8
    assert main(["select", str(src), "-o", str(out), "--min", "0.5", "--criterion", "all",
                 "--components", "min-size=10"]) == 0
    assert io.read(out).n_cells == 27


def test_mri_select_subprocess(shared_data, tmp_path):
    import gzip

    path = shared_data / "avg152T1_RL_nifti.nii.gz"
    raw = np.frombuffer(gzip.open(path).read()[352:], np.uint8)[:91 * 109 * 91].reshape((91, 109, 91), order="F")
    corners = [raw[a:a + 90, b:b + 108, c:c + 90] >= 50 for a in (0, 1) for b in (0, 1) for c in (0, 1)]
    want = int(np.logical_or.reduce(corners).sum())
    out = tmp_path / "mri.vtu"
    r = subprocess.run([sys.executable, "-m", "splatview", "select", str(path), "-o", str(out), "--min", "50",
                        "--criterion", "any"], capture_output=True, text=True, timeout=300)
    if r.returncode != 0 and "unknown file format" in r.stderr:
        pytest.skip(f"NIfTI reader not available: {r.stderr.strip()}")
    assert r.returncode == 0, r.stderr
    r = subprocess.run([sys.executable, "-m", "splatview", "info", str(out), "--json"], capture_output=True, text=True,
                       timeout=300)
    assert json.loads(r.stdout)["cells"] == want

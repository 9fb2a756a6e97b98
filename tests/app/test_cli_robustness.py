"""The CLI with hostile arguments: one ``splatview: error:`` line and exit 1 (argparse: exit 2), never
``internal error``; nothing is written when the command fails; empty results are written and
explained by a ``note:`` line."""
import json

import numpy as np
import pytest

from splatview.algorithms import io
from splatview.algorithms.core.datasets import ImageData, PointCloud, TriangleMesh
from splatview.app.cli import main


@pytest.fixture()
def vol(tmp_path):
    x = np.linspace(-1, 1, 8)
    r = np.sqrt(sum(g ** 2 for g in np.meshgrid(x, x, x, indexing="ij"))).astype(np.float32)
    p = tmp_path / "ball.vti"
    io.write(p, ImageData((8, 8, 8), (-1, -1, -1), (2 / 7,) * 3, point_data={"r": r}))
    return p


@pytest.fixture()
def tri(tmp_path):
    p = tmp_path / "tri.ply"
    io.write(p, TriangleMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], point_data={"s": np.array([0.0, 1, 2])}))
    return p


def _fails(argv, capsys, fragment, code=1):
    capsys.readouterr()
    assert main([str(a) for a in argv]) == code
    err = capsys.readouterr().err
    assert "internal error" not in err and "Traceback" not in err
    assert fragment in err, err
    return err


@pytest.mark.parametrize("args, fragment", [
    (["--sphere", "0,0,0,inf"], "radius must be a finite number > 0"),
    (["--sphere", "0,0,0,nan"], "radius must be a finite number > 0"),
    (["--quadric", "0,0,0,0,0,0,0,0,0,0"], "a0..a8 are all zero"),
    (["--plane", "1,0,0,inf"], "Plane offset D"),
    (["--iso", "nan"], "isosurface: value must be a finite number"),
    (["--iso", "0.5", "--time", "3"], "time_index 3 given, but the ImageData has no time axis"),
    (["--brick", "0:3,0:3,0:3,0"], "stride must be a positive integer"),
])
def test_cut_absurd_parameters(vol, tmp_path, capsys, args, fragment):
    out = tmp_path / ("o.vti" if "--brick" in args else "o.ply")
    _fails(["cut", vol, "-o", out] + args, capsys, fragment)
    assert not out.exists()


def test_cut_slice_axis_twice_is_an_argument_error(vol, tmp_path, capsys):
    _fails(["cut", vol, "-o", tmp_path / "o.vti", "--slice", "x=1,x=2"], capsys, "axis 'x' given twice", code=2)


def test_cut_missing_the_volume_writes_an_empty_mesh_and_says_why(vol, tmp_path, capsys):
    out = tmp_path / "o.ply"
    capsys.readouterr()
    assert main(["cut", str(vol), "-o", str(out), "--plane", "0,0,1,100"]) == 0
    err = capsys.readouterr().err
    # φ = z + 100 on z in [-1, 1]: [99, 101]
    assert "note: the cut is empty" in err and "[99, 101]" in err
    assert io.read(out).n_points == 0
    assert main(["cut", str(vol), "-o", str(out), "--iso", "7"]) == 0
    err = capsys.readouterr().err
    assert "never crosses 7" in err and "1.73205]" in err   # max r = sqrt(3)


def test_mesh_cut_to_ply_refuses_to_drop_the_lines(tri, tmp_path, capsys):
    out = tmp_path / "c.ply"
    # refused before cutting: the curves are line cells, which PLY cannot hold
    _fails(["cut", tri, "-o", out, "--plane", "1,0,0,-0.5"], capsys, "which .ply cannot store (use .vtu)")
    assert not out.exists()
    ok = tmp_path / "c.vtu"
    assert main(["cut", str(tri), "-o", str(ok), "--plane", "1,0,0,-0.5"]) == 0
    back = io.read(ok)
    # x = 0.5 crosses the triangle's edges (0,1) at (0.5,0,0) and (1,2) at (0.5,0.5,0): one segment
    assert back.n_cells == 1 and np.allclose(sorted(back.points[:, 1].tolist()), [0.0, 0.5])


def test_probe_outside_says_every_value_is_nan(vol, tmp_path, capsys):
    far = tmp_path / "far.ply"
    io.write(far, PointCloud([[50, 50, 50], [60, 60, 60]]))
    capsys.readouterr()
    assert main(["cut", str(vol), "-o", str(tmp_path / "p.ply"), "--probe", str(far)]) == 0
    assert "no location of" in capsys.readouterr().err


@pytest.mark.parametrize("args, fragment", [
    (["--min", "nan"], "lo is NaN"),
    (["--range", "nan:1"], "lo is NaN"),
    (["--min", "0.5", "--components", "seed=nan,0,0"], "seed_point must be 3 finite numbers"),
    (["--min", "0.5", "--time", "2"], "no time axis"),
])
def test_select_absurd_parameters(vol, tmp_path, capsys, args, fragment):
    out = tmp_path / "s.vtu"
    _fails(["select", vol, "-o", out] + args, capsys, fragment)
    assert not out.exists()


def test_select_nothing_writes_empty_and_says_why(vol, tmp_path, capsys):
    out = tmp_path / "s.vtu"
    capsys.readouterr()
    assert main(["select", str(vol), "-o", str(out), "--min", "100"]) == 0
    err = capsys.readouterr().err
    assert "note: nothing selected" in err and "value >= 100" in err
    assert io.read(out).n_cells == 0
    for extra, says in ((["--gradient", "1e9"], "|gradient| >= 1e+09"), (["--approx", "100", "--tol", "0.5"],
                                                                          "|value - 100| <= 0.5")):
        pts = tmp_path / "p.ply"
        assert main(["select", str(vol), "-o", str(pts), *extra]) == 0
        err = capsys.readouterr().err
        assert "note: nothing selected" in err and says in err, err
        assert io.read(pts).n_points == 0


def test_select_mesh_to_vtu(tri, tmp_path, capsys):
    out = tmp_path / "s.vtu"
    assert main(["select", str(tri), "-o", str(out), "--min", "1"]) == 0
    assert io.read(out).n_cells == 1


def test_convert_and_info_errors(vol, tri, tmp_path, capsys):
    _fails(["convert", vol, tmp_path / "v.ply"], capsys, "would lose its grid")
    _fails(["convert", tri, tmp_path / "nope" / "t.ply"], capsys, "does not exist")
    _fails(["convert", tri, tmp_path / "noext"], capsys, "no file extension")
    _fails(["info", tmp_path], capsys, "is a directory")
    for ext in (".ply", ".obj", ".stl", ".vti", ".nrrd", ".nii", ".mhd", ".xyz", ".off"):
        z = tmp_path / f"zero{ext}"
        z.write_bytes(b"")
        _fails(["info", z], capsys, "empty file")


def test_empty_cloud_round_trips_through_info(tmp_path, capsys):
    p = tmp_path / "e.ply"
    io.write(p, PointCloud(np.zeros((0, 3))))
    capsys.readouterr()
    assert main(["info", str(p), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["type"] == "PointCloud" and d["points"] == 0


def test_sample_and_path_bad_numbers(tri, tmp_path, capsys):
    _fails(["sample", tri, "-n", "10", "--seed", "-1", "-o", tmp_path / "s.ply"], capsys, "seed: expected an integer")
    _fails(["path", "orbit", tri, "-o", tmp_path / "p.json", "--frames", "10", "--fps", "0"], capsys,
           "--fps must be a finite number > 0")


def test_mri_select_all_and_ct_iso_are_sane(shared_data, tmp_path, capsys):
    """MRI: cells with all 8 corners >= 50, counted from the raw gzip bytes; CT: every iso-500 vertex
    carries the value 500 and lies inside the volume's bounds (64x64x93, spacing 3.2, 3.2, 1.5)."""
    import gzip

    path = shared_data / "avg152T1_RL_nifti.nii.gz"
    raw = np.frombuffer(gzip.open(path).read()[352:], np.uint8)[:91 * 109 * 91].reshape((91, 109, 91), order="F")
    corners = [raw[a:a + 90, b:b + 108, c:c + 90] >= 50 for a in (0, 1) for b in (0, 1) for c in (0, 1)]
    want = int(np.logical_and.reduce(corners).sum())
    out = tmp_path / "mri.vtu"
    assert main(["select", str(path), "-o", str(out), "--min", "50", "--criterion", "all"]) == 0
    ug = io.read(out)
    assert ug.n_cells == want and ug.point_data["scalars"].min() >= 50
    ct = tmp_path / "ct.ply"
    assert main(["cut", str(shared_data / "headsq" / "quarter.nhdr"), "-o", str(ct), "--iso", "500"]) == 0
    m = io.read(ct)
    assert m.n_faces > 1000
    assert np.allclose(m.point_data["scalars"], 500, atol=1e-2)
    lo, hi = m.bounds
    assert (lo >= -1e-4).all() and (hi <= np.array([63 * 3.2, 63 * 3.2, 92 * 1.5]) + 1e-4).all()


# ----------------------------------------------------------------------------- review (second round)

def test_fifo_is_refused_not_read(tmp_path):
    """A FIFO would block the reader forever: refused at once (in a subprocess, so a regression fails
    by timeout instead of hanging the suite)."""
    import os
    import subprocess
    import sys
    fifo = tmp_path / "pipe.ply"
    os.mkfifo(fifo)
    r = subprocess.run([sys.executable, "-m", "splatview", "info", str(fifo)], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 1 and "not a regular file" in r.stderr, r.stderr


def test_long_file_name_is_writable(tmp_path):
    pc = PointCloud(np.random.default_rng(0).random((20, 3)))
    target = tmp_path / ("a" * 246 + ".ply")           # 250 bytes: a valid name; the temp name must fit too
    io.write(target, pc)
    assert io.read(target).n_points == 20


def test_nrrd_infinite_origin_is_an_error(tmp_path, capsys):
    p = tmp_path / "inf.nrrd"
    p.write_bytes(b"NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\nspace: left-posterior-superior\n"
                  b"space directions: (1,0,0) (0,1,0) (0,0,1)\nspace origin: (inf,0,0)\n\n" + bytes(8))
    _fails(["info", p], capsys, "infinite component")


def test_vtk_ascii_integer_overflow_is_an_error(tmp_path, capsys):
    p = tmp_path / "o.vti"
    p.write_text('<?xml version="1.0"?>\n<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian">\n'
                 '<ImageData WholeExtent="0 1 0 1 0 1" Origin="0 0 0" Spacing="1 1 1">\n'
                 '<Piece Extent="0 1 0 1 0 1"><PointData>\n'
                 '<DataArray type="UInt8" Name="f" format="ascii">1 2 3 4 5 6 7 300</DataArray>\n'
                 '</PointData><CellData/></Piece></ImageData></VTKFile>\n')
    _fails(["info", p], capsys, "300 does not fit uint8")


def test_select_checks_the_output_format_before_working(vol, tmp_path, capsys):
    """Cells of a volume cannot go to PLY: refused up front (no progress lines, one error line)."""
    out = tmp_path / "s.ply"
    err = _fails(["select", vol, "-o", out, "--min", "0.5"], capsys, "which .ply cannot store (use .vtu)")
    assert len(err.strip().splitlines()) == 1 and "select:" not in err
    assert not out.exists()


def test_camera_path_to_unknown_video_extension(vol, tmp_path, capsys):
    path = tmp_path / "p.json"
    assert main(["path", "orbit", str(vol), "-o", str(path), "--frames", "3", "--size", "16x16"]) == 0
    _fails(["render", vol, "--camera-path", path, "-o", tmp_path / "movie.avi"], capsys, "'.avi' is none of these")
    assert not (tmp_path / "movie.avi").exists()


def test_thumbnail_error_names_the_file_once(vol, tmp_path, capsys):
    bad = tmp_path / "bad.ply"
    bad.write_text("not a ply\n")
    capsys.readouterr()
    assert main(["render", str(vol), str(bad), "--thumbnails", str(tmp_path / "th")]) == 1
    err = capsys.readouterr().err
    assert err.count(str(bad)) == 1, err


def test_inapplicable_options_are_not_silently_ignored(vol, tmp_path, capsys):
    _fails(["cut", vol, "-o", tmp_path / "c.ply", "--plane", "1,0,0,0", "--scalar", "nope"], capsys,
           "--scalar only applies to --iso")
    _fails(["select", vol, "-o", tmp_path / "s.vtu", "--min", "0.5", "--tol", "5"], capsys, "--tol only applies")
    capsys.readouterr()
    assert main(["select", str(vol), "-o", str(tmp_path / "p.ply"), "--min", "0.5", "--points",
                 "--criterion", "all"]) == 0
    assert "note: --criterion all applies to cells" in capsys.readouterr().err


def test_obj_huge_index_names_the_line(tmp_path, capsys):
    p = tmp_path / "h.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999\n")
    _fails(["info", p], capsys, "line 4: face 0: bad vertex index")


def test_nifti_scale_overflow_is_an_error(tmp_path, capsys):
    import struct

    from splatview.algorithms.core.datasets import ImageData
    p = tmp_path / "v.nii"
    io.write(p, ImageData((4, 4, 4), point_data={"f": np.full((4, 4, 4), 200, np.uint8)}))
    raw = bytearray(p.read_bytes())
    raw[112:116] = struct.pack("<f", 3e38)          # scl_slope: 200 * 3e38 overflows float32
    p.write_bytes(bytes(raw))
    err = _fails(["info", p], capsys, "overflow float32")
    assert len(err.strip().splitlines()) == 1

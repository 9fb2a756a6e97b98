"""``splatview skeleton`` end to end on a sampled sphere written to a file and read back: the inner skeleton
collapses to the centre with radii equal to the sphere's radius (distances computed here), the ``radius``
column survives the PLY round trip, a torus mesh's inner balls on its tube's centre circle and its outer ones
outside the solid torus, ``--simplify 0.1`` keeps at
most 10% of the centres (counted against the unsimplified run), the printed counts, ``splatview render
SKELETON.ply --mode sphere`` drawing the union of the balls where the sphere is (coverage counted in the image
here), and bad input as one line with the exit status (argparse's 2 for a non-number, 1 for values and inputs
the command refuses)."""
from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest

from splatview.algorithms import io
from splatview.algorithms.core.datasets import PointCloud
from splatview.app.cli import main
from splatview.assets.surfaces import sphere_cloud, sphere_mesh, torus_mesh

pytest.importorskip("splatview.algorithms.skeleton.medial")

R = 1.5
CENTRE = np.array([0.3, -0.2, 0.1])


def _one_line_error(capsys, *words):
    lines = capsys.readouterr().err.strip().splitlines()     # progress lines may come first
    err = lines[-1] if lines else ""
    errors = [ln for ln in lines if ln.startswith("splatview") and " error: " in ln]
    assert errors == [err] and err.startswith("splatview"), lines
    for w in words:
        assert w in err, err


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A sampled sphere of radius R about CENTRE with outward normals, the same points without normals, a
    triangulated sphere and a torus mesh (R = 1, r = 0.35)."""
    d = tmp_path_factory.mktemp("skeleton")
    ball = sphere_cloud(4000, radius=R, center=CENTRE, seed=4)
    p = np.asarray(ball.points, np.float64)
    n = (p - CENTRE) / np.linalg.norm(p - CENTRE, axis=1)[:, None]      # exact outward normals, computed here
    paths = {"cloud": d / "ball.ply", "bare": d / "bare.ply", "mesh": d / "sphere.ply", "torus": d / "torus.ply"}
    io.write(paths["torus"], torus_mesh(nu=96, nv=48))
    io.write(paths["cloud"], PointCloud(p, normals=n))
    io.write(paths["bare"], PointCloud(p))
    io.write(paths["mesh"], sphere_mesh(3))
    return paths


def _counts(text):
    m = re.search(r"([\d,]+) samples -> ([\d,]+) centres \(([\d,]+) dropped by the stability guard\), ([\d,]+) kept",
                  text)
    assert m, text
    return [int(g.replace(",", "")) for g in m.groups()]


def test_inner_skeleton_of_a_sphere_is_its_centre_with_radius_r(files, tmp_path, capsys):
    out = tmp_path / "skel.ply"
    assert main(["skeleton", str(files["cloud"]), "-o", str(out)]) == 0
    text = capsys.readouterr().out
    n, k, dropped, kept = _counts(text)
    assert n == 4000 and k + dropped == n and kept == k and k > 0
    assert "radius" in text and "time" in text
    back = io.read(out)
    assert isinstance(back, PointCloud) and back.n_points == k
    header = out.read_bytes().split(b"end_header")[0].decode("ascii").splitlines()
    assert sum(ln.split()[-1] == "radius" for ln in header if ln.startswith("property")) == 1
    assert back.radii is not None                                            # the PLY column read back
    c = np.asarray(back.points, np.float64)
    dist = np.linalg.norm(c - CENTRE, axis=1)
    assert np.median(dist) < 0.05 * R and np.percentile(dist, 90) < 0.15 * R
    r = np.asarray(back.radii, np.float64)
    assert abs(np.median(r) - R) < 0.05 * R


def _tube_distance(points):
    p = np.asarray(points, np.float64)
    return np.hypot(np.hypot(p[:, 0], p[:, 1]) - 1.0, p[:, 2])      # to the torus's centre circle (R = 1)


def test_inner_and_outer_skeletons_of_a_torus_mesh(files, tmp_path, capsys):
    """A mesh input: the inner balls sit on the tube's centre circle with the tube radius; the outer ones
    (``--outer``) all lie outside the solid torus and fill its hole (radius at least R - r there)."""
    inner, outer = tmp_path / "inner.ply", tmp_path / "outer.ply"
    assert main(["skeleton", str(files["torus"]), "-o", str(inner)]) == 0
    assert "inner" in capsys.readouterr().out
    back = io.read(inner)
    assert back.n_points > 0 and np.percentile(_tube_distance(back.points), 95) < 0.03
    assert abs(np.median(back.radii) - 0.35) < 0.02
    assert main(["skeleton", str(files["torus"]), "-o", str(outer), "--outer"]) == 0
    assert "outer" in capsys.readouterr().out
    back = io.read(outer)
    assert back.n_points > 0 and np.all(_tube_distance(back.points) > 0.35)
    p = np.asarray(back.points, np.float64)
    hole = np.hypot(p[:, 0], p[:, 1]) < 0.65
    assert hole.any() and np.all(np.asarray(back.radii)[hole] >= 0.65 - 0.02)


def test_simplify_keeps_at_most_the_fraction(files, tmp_path, capsys):
    full, part = tmp_path / "full.ply", tmp_path / "part.ply"
    assert main(["skeleton", str(files["mesh"]), "-o", str(full)]) == 0
    capsys.readouterr()
    assert main(["skeleton", str(files["mesh"]), "-o", str(part), "--simplify", "0.1"]) == 0
    _, k, _, kept = _counts(capsys.readouterr().out)
    n_full, n_part = io.read(full).n_points, io.read(part).n_points
    assert n_full == k and n_part == kept and 1 <= n_part <= 0.1 * n_full + 1e-9
    full_pts = {tuple(p) for p in np.asarray(io.read(full).points).tolist()}
    assert all(tuple(p) in full_pts for p in np.asarray(io.read(part).points).tolist())    # a subset


def test_render_sphere_mode_draws_the_union_of_balls(files, tmp_path):
    """``splatview render SKELETON.ply --mode sphere`` straight from the written file: the balls cover the disc
    the sphere projects to and not the corners (camera along -y at 3 bounding radii, the image counted here)."""
    from PIL import Image
    skel, png = tmp_path / "skel.ply", tmp_path / "skel.png"
    run = [sys.executable, "-m", "splatview"]
    r = subprocess.run([*run, "skeleton", str(files["cloud"]), "-o", str(skel)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([*run, "render", str(skel), "-o", str(png), "--mode", "sphere", "--size", "160x160",
                        "--background", "0,0,0", "--no-legend"], capture_output=True, text=True, timeout=300)
    if r.returncode != 0 and ("context" in r.stderr.lower() or "opengl" in r.stderr.lower()):
        pytest.skip(f"no OpenGL context for rendering: {r.stderr.strip().splitlines()[-1:]}")
    assert r.returncode == 0, r.stderr
    img = np.asarray(Image.open(png).convert("RGB")).astype(np.int32)
    fg = img.sum(axis=-1) > 0
    h, w = fg.shape
    assert fg[h // 2 - 8:h // 2 + 8, w // 2 - 8:w // 2 + 8].mean() > 0.9       # the middle is covered
    assert not fg[:8, :8].any() and not fg[-8:, -8:].any()                      # the corners are not
    assert 0.05 < fg.mean() < 0.9


def test_a_cloud_without_normals_is_one_line(files, tmp_path, capsys):
    assert main(["skeleton", str(files["bare"]), "-o", str(tmp_path / "x.ply")]) == 1
    _one_line_error(capsys, "no normals", "splatview normals")
    assert not (tmp_path / "x.ply").exists()


@pytest.mark.parametrize("args, code, words", [
    (("--simplify", "0"), 1, ("--simplify", "(0, 1]")),
    (("--simplify", "1.5"), 1, ("--simplify", "(0, 1]")),
    (("--simplify", "nan"), 1, ("--simplify",)),
    (("--simplify", "ten"), 2, ("--simplify", "number")),
    (("--min-angle", "-5"), 1, ("--min-angle",)),
    (("--min-angle", "200"), 1, ("--min-angle",)),
])
def test_bad_values_are_one_line(files, tmp_path, capsys, args, code, words):
    assert main(["skeleton", str(files["cloud"]), "-o", str(tmp_path / "x.ply"), *args]) == code
    _one_line_error(capsys, *words)


def test_an_output_that_cannot_hold_points_is_refused(files, tmp_path, capsys):
    assert main(["skeleton", str(files["cloud"]), "-o", str(tmp_path / "x.png")]) == 1
    _one_line_error(capsys)


def test_each_ball_is_tangent_at_its_source_vertex_and_carries_its_colour(tmp_path, capsys):
    """A mesh with an unreferenced vertex first and per-vertex colours: ``source`` indexes the mesh's vertices
    (each ball's centre is its radius away from that vertex, measured here) and the colour is that vertex's."""
    from splatview.algorithms.core.datasets import TriangleMesh
    t = torus_mesh(nu=48, nv=24)
    v = np.vstack([[[5.0, 5.0, 5.0]], np.asarray(t.points, np.float64)])
    colors = np.random.default_rng(1).integers(0, 256, (len(v), 3)).astype(np.uint8)
    src_file, out = tmp_path / "t.ply", tmp_path / "s.ply"
    io.write(src_file, TriangleMesh(v, np.asarray(t.faces) + 1, colors=colors))
    assert main(["skeleton", str(src_file), "-o", str(out)]) == 0
    back = io.read(out)
    src = np.asarray(back.point_data["source"], np.int64)
    assert back.n_points > 0 and src.min() >= 1
    d = np.linalg.norm(v[src] - np.asarray(back.points, np.float64), axis=1)
    assert np.allclose(d, np.asarray(back.radii, np.float64), rtol=1e-3, atol=1e-5)
    assert np.array_equal(np.asarray(back.colors)[:, :3], colors[src])

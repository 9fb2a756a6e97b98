"""``splatview normals`` and ``splatview reconstruct`` end to end on procedural clouds (written with the
project's own writers) and read back: normals against the sphere's analytic outward normals, each method's
mesh vertices against the true sphere, Poisson closed (boundary edges counted here), the patches' files
one per plane with the outliers labelled, the printed parameters and metrics, and bad arguments as one line."""
from __future__ import annotations

import numpy as np
import pytest

from splatview.algorithms import io
from splatview.algorithms.core.datasets import PointCloud, TriangleMesh
from splatview.algorithms.reconstruct.methods import METHODS
from splatview.app.cli import main
from splatview.assets.surfaces import crossing_planes_cloud, sphere_cloud


def _write(tmp_path, cloud, name="c.ply"):
    path = tmp_path / name
    io.write(path, cloud)
    return path


def _one_line_error(capsys, *words):
    lines = capsys.readouterr().err.strip().splitlines()     # progress lines may come first
    err = lines[-1] if lines else ""
    errors = [ln for ln in lines if ln.startswith("splatview") and " error: " in ln]   # ours or argparse's
    assert errors == [err] and err.startswith(("splatview: error:", "splatview reconstruct: error:",
                                               "splatview normals: error:")), lines
    for w in words:
        assert w in err, err


def _registered(method, *rest):
    return pytest.param(method, *rest, marks=pytest.mark.skipif(method not in METHODS,
                                                                reason=f"{method} is not registered yet"))


def _boundary_edges(faces) -> int:
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return int(np.count_nonzero(counts == 1))


@pytest.fixture(scope="module")
def ball(tmp_path_factory):
    """4000 points on the unit sphere with their exact outward normals, and the same without normals."""
    d = tmp_path_factory.mktemp("ball")
    c = sphere_cloud(4000, seed=3)
    return _write(d, c, "with.ply"), _write(d, PointCloud(c.points), "without.ply")


# ----------------------------------------------------------------------------- normals

def test_normals_of_a_sphere_point_outward_with_flatness(ball, tmp_path, capsys):
    out = tmp_path / "n.ply"
    assert main(["normals", str(ball[1]), "-o", str(out), "--k", "12"]) == 0
    text = capsys.readouterr().out
    assert "oriented by mst" in text and "1 orientation component" in text
    c = io.read(out)
    p = c.points.astype(np.float64)
    n = c.normals.astype(np.float64)
    cos = np.einsum("ij,ij->i", n, p / np.linalg.norm(p, axis=1, keepdims=True))
    assert np.mean(cos > 0.9) > 0.99                   # outward and close to the truth
    f = np.asarray(c.point_data["flatness"])
    assert f.min() >= 0 and f.max() <= 1 and np.median(f) > 0.9


def test_normals_towards_a_viewpoint_given_with_negative_coordinates(ball, tmp_path, capsys):
    out = tmp_path / "n.ply"
    assert main(["normals", str(ball[1]), "-o", str(out), "--orient", "viewpoint", "--viewpoint", "-5,0,0"]) == 0
    c = io.read(out)
    to_view = np.array([-5.0, 0, 0]) - c.points.astype(np.float64)
    assert (np.einsum("ij,ij->i", c.normals.astype(np.float64), to_view) >= 0).all()


@pytest.mark.parametrize("argv, words", [
    (["--k", "1"], ["--k", "1"]),
    (["--radius", "-0.5"], ["--radius", "-0.5"]),
    (["--viewpoint", "1,2,3", "--orient", "centroid"], ["--viewpoint", "centroid"]),
    (["--orient", "viewpoint"], ["--viewpoint"]),
])
def test_normals_bad_arguments_are_one_line(ball, tmp_path, capsys, argv, words):
    assert main(["normals", str(ball[1]), "-o", str(tmp_path / "n.ply"), *argv]) == 1
    _one_line_error(capsys, *words)
    assert not (tmp_path / "n.ply").exists()


# ----------------------------------------------------------------------------- reconstruct

# method, options, tolerance of | |v| - 1 | for the vertices, whether the mesh must be closed
CASES = [
    ("poisson", ["--depth", "6"], 0.03, True),
    ("ball-pivot", [], 1e-5, False),
    ("alpha", [], 1e-5, False),
    ("hoppe", [], 0.03, False),
    ("rbf", [], 0.03, False),
    ("local-delaunay", ["--k", "16"], 1e-5, False),
]


@pytest.mark.parametrize("method, options, tol, closed", [_registered(*c) for c in CASES], ids=[c[0] for c in CASES])
def test_each_method_writes_a_mesh_on_the_sphere(ball, tmp_path, capsys, method, options, tol, closed):
    out = tmp_path / "m.ply"
    assert main(["reconstruct", str(ball[0]), "-o", str(out), "--method", method, *options]) == 0
    text = capsys.readouterr().out
    assert text.startswith(f"{method}: ") and ("(from the data)" in text or options)
    assert "triangles" in text and "boundary edges" in text and "of the diagonal" in text
    m = io.read(out)
    assert isinstance(m, TriangleMesh) and m.n_faces > 1000
    r = np.linalg.norm(m.points.astype(np.float64), axis=1)
    assert np.abs(r - 1).max() < tol
    if closed:
        assert _boundary_edges(m.faces) == 0 and f"{m.n_faces:,} triangles" in text


def test_reconstruct_estimates_missing_normals(ball, tmp_path, capsys):
    out = tmp_path / "m.ply"
    assert main(["reconstruct", str(ball[1]), "-o", str(out), "--method", "poisson", "--depth", "6"]) == 0
    m = io.read(out)
    r = np.linalg.norm(m.points.astype(np.float64), axis=1)
    assert np.abs(r - 1).max() < 0.03 and _boundary_edges(m.faces) == 0
    # outward: the signed volume of a closed mesh wound counter-clockwise from outside is positive
    p = m.points.astype(np.float64)[m.faces]
    vol = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6
    assert vol == pytest.approx(4 / 3 * np.pi, rel=0.05)


def test_alpha_given_on_the_command_line_is_printed_and_used(ball, tmp_path, capsys):
    out = tmp_path / "hull.ply"
    assert main(["reconstruct", str(ball[0]), "-o", str(out), "--method", "alpha", "--alpha", "inf"]) == 0
    text = capsys.readouterr().out
    assert "alpha=inf" in text and "alpha=inf (from the data)" not in text
    from scipy.spatial import ConvexHull
    m = io.read(out)
    hull = ConvexHull(io.read(ball[0]).points.astype(np.float64))
    assert m.n_faces == len(hull.simplices) and _boundary_edges(m.faces) == 0


@pytest.mark.skipif("patches" not in METHODS, reason="patches is not registered yet")
def test_patches_write_one_mesh_per_plane_and_the_labelled_cloud(tmp_path, capsys):
    cloud = crossing_planes_cloud(6000, seed=2, outliers=0.02, angle=60.0)
    src = _write(tmp_path, cloud, "planes.ply")
    out = tmp_path / "p.ply"
    assert main(["reconstruct", str(src), "-o", str(out), "--method", "patches"]) == 0
    text = capsys.readouterr().out
    files = sorted(tmp_path.glob("p_surface*.ply"))
    assert [f.name for f in files] == ["p_surface0.ply", "p_surface1.ply"], text
    a = np.radians(60.0)
    normals = np.array([[0, 0, 1.0], [-np.sin(a), 0, np.cos(a)]])
    planes = []
    for f in files:
        v = io.read(f).points.astype(np.float64)
        on = np.abs(v @ normals.T) < 1e-4                  # on each true plane (both: the crossing line)
        planes.append(int(np.argmax(on.mean(axis=0))))
        assert on[:, planes[-1]].mean() > 0.95 and on.any(axis=1).mean() > 0.97   # a few unflagged outliers
    assert sorted(planes) == [0, 1]                         # one file per true plane
    lab = io.read(out)
    surface = np.asarray(lab.point_data["surface"])
    truth_out = np.asarray(cloud.point_data["is_outlier"]).astype(bool)
    assert lab.n_points == cloud.n_points
    assert np.mean(surface[truth_out] < 0) > 0.8          # most outliers flagged


@pytest.mark.parametrize("argv, code, words", [
    (["--method", "poisson", "--alpha", "0.1"], 1, ["--alpha", "--method poisson", "--depth"]),
    (["--method", "poisson", "--depth", "0"], 1, ["depth", "0"]),
    (["--method", "poisson", "--depth", "20"], 1, ["depth", "20"]),
    (["--method", "ball-pivot", "--radii", "-0.1,0.2"], 1, ["radii", "-0.1"]),
    (["--method", "ball-pivot", "--radii", "0.2,0.1"], 1, ["radii", "increase"]),
    (["--method", "alpha", "--alpha", "-1"], 1, ["alpha", "-1"]),
    (["--method", "alpha", "--alpha", "nan"], 1, ["alpha", "nan"]),
    (["--method", "alpha", "--alpha", "x"], 2, ["--alpha", "'x'"]),
    (["--method", "made-up"], 2, ["--method", "made-up"]),
    (["--depth", "6"], 2, ["--method"]),
])
def test_reconstruct_bad_arguments_are_one_line(ball, tmp_path, capsys, argv, code, words):
    out = tmp_path / "m.ply"
    assert main(["reconstruct", str(ball[0]), "-o", str(out), *argv]) == code
    _one_line_error(capsys, *words)
    assert not out.exists()


def test_reconstruct_refuses_an_image_input_and_an_output_that_cannot_hold_a_mesh(tmp_path, capsys):
    from splatview.algorithms.core.datasets import ImageData
    img = tmp_path / "v.vti"
    io.write(img, ImageData((4, 4, 4), point_data={"f": np.zeros(64)}))
    assert main(["reconstruct", str(img), "-o", str(tmp_path / "m.ply"), "--method", "alpha"]) == 1
    _one_line_error(capsys, "point cloud", "ImageData")
    src = _write(tmp_path, sphere_cloud(200, seed=0))
    assert main(["reconstruct", str(src), "-o", str(tmp_path / "m.vti"), "--method", "alpha"]) == 1
    _one_line_error(capsys, "m.vti")

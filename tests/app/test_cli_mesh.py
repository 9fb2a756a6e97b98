"""``splatview simplify / lod / subdivide / smooth / transform / remesh / curvature`` end to end on procedural
meshes written to files and read back: face counts against the target (each simplifier), closedness counted
here (boundary edges of the torus), decimation's vertices a subset of the input's, progressive files whose
levels have the asked face counts and whose full level is the input, Loop's exact x4 faces and V + E vertices,
smoothing moving vertices but not faces, transforms exact on analytic points, the sphere's curvature, the
printed report, and bad arguments as one line with the exit status (argparse's 2 for misuse of the options,
1 for values and inputs the command refuses)."""
from __future__ import annotations

import numpy as np
import pytest

from splatview.algorithms import io
from splatview.algorithms.core.datasets import PointCloud, TriangleMesh
from splatview.algorithms.mesh import operations as ops
from splatview.app.cli import main
from splatview.assets.surfaces import sphere_cloud, sphere_mesh, torus_mesh


def _one_line_error(capsys, *words):
    lines = capsys.readouterr().err.strip().splitlines()     # progress lines may come first
    err = lines[-1] if lines else ""
    errors = [ln for ln in lines if ln.startswith("splatview") and " error: " in ln]
    assert errors == [err] and err.startswith("splatview"), lines
    for w in words:
        assert w in err, err


def _edges(faces) -> tuple[np.ndarray, np.ndarray]:
    f = np.asarray(faces, np.int64)
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    return np.unique(e, axis=0, return_counts=True)


def _boundary_edges(faces) -> int:
    return int(np.count_nonzero(_edges(faces)[1] == 1))


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A closed torus (4096 faces) with a height scalar, an icosphere, and a point cloud."""
    d = tmp_path_factory.mktemp("mesh")
    t = torus_mesh(nu=64, nv=32)
    torus = TriangleMesh(t.points, t.faces, point_data={"height": t.points[:, 2].copy()})
    paths = {"torus": d / "torus.ply", "sphere": d / "sphere.ply", "cloud": d / "cloud.ply"}
    io.write(paths["torus"], torus)
    io.write(paths["sphere"], sphere_mesh(3))
    io.write(paths["cloud"], PointCloud(sphere_cloud(300).points))
    return paths


# ----------------------------------------------------------------------------- simplify

# method, relative tolerance of the face count against the target, whether the closed torus stays closed
TARGETS = [("decimate", 0.01, True), ("qem", 0.01, True), ("progressive", 0.01, True),
           ("cluster", 0.05, False), ("floating", 0.08, False)]


@pytest.mark.parametrize("method, tol, closed", TARGETS, ids=[t[0] for t in TARGETS])
def test_simplify_meets_the_face_target(files, tmp_path, capsys, method, tol, closed):
    out = tmp_path / "s.ply"
    assert main(["simplify", str(files["torus"]), "-o", str(out), "--method", method, "--target", "0.25"]) == 0
    text = capsys.readouterr().out
    m = io.read(out)
    assert isinstance(m, TriangleMesh) and abs(m.n_faces - 1024) <= tol * 1024, m.n_faces
    assert f"faces 4,096 -> {m.n_faces:,}" in text and "Hausdorff" in text and "time" in text
    if closed:
        assert _boundary_edges(m.faces) == 0
    assert "height" in m.point_data                          # the scalar is carried


def test_simplify_by_a_face_count_and_decimation_keeps_input_vertices(files, tmp_path, capsys):
    out = tmp_path / "d.ply"
    assert main(["simplify", str(files["torus"]), "-o", str(out), "--method", "decimate", "--faces", "1500"]) == 0
    m, src = io.read(out), io.read(files["torus"])
    assert abs(m.n_faces - 1500) <= 15
    rows = {tuple(p) for p in src.points.tolist()}
    assert all(tuple(p) in rows for p in m.points.tolist())  # a subset of the input's vertices
    i = {tuple(p): k for k, p in enumerate(src.points.tolist())}
    idx = np.array([i[tuple(p)] for p in m.points.tolist()])
    assert np.array_equal(m.point_data["height"], src.point_data["height"][idx])   # attributes follow them


def test_attribute_aware_qem_keeps_a_scalar_better(files, tmp_path, capsys):
    """A scalar varying across the torus's tube (cos of the tube angle: steep everywhere) is reproduced more
    closely at the output vertices when the quadrics include it (errors measured against the analytic
    scalar of each output vertex's position)."""
    t = io.read(files["torus"])
    p = t.points.astype(np.float64)
    rho = np.hypot(p[:, 0], p[:, 1]) - 1.0                    # tube coordinates of the unit torus
    truth = np.cos(8 * np.arctan2(p[:, 2], rho))               # 8 waves around the tube
    src = tmp_path / "w.ply"
    io.write(src, TriangleMesh(t.points, t.faces, point_data={"w": truth.astype(np.float32)}))
    errors = {}
    for extra in ([], ["--attributes", "w", "--attribute-weight", "2"]):
        out = tmp_path / "q.ply"
        assert main(["simplify", str(src), "-o", str(out), "--method", "qem", "--target", "0.3", *extra]) == 0
        m = io.read(out)
        q = m.points.astype(np.float64)
        exact = np.cos(8 * np.arctan2(q[:, 2], np.hypot(q[:, 0], q[:, 1]) - 1.0))
        errors[bool(extra)] = float(np.mean(np.abs(np.asarray(m.point_data["w"]) - exact)))
    assert "attributes=w" in capsys.readouterr().out
    assert errors[True] < 0.5 * errors[False], errors


def test_cluster_epsilon_is_the_cell_size_and_defaults_come_from_the_data(files, tmp_path, capsys):
    out = tmp_path / "c.ply"
    assert main(["simplify", str(files["torus"]), "-o", str(out), "--method", "cluster"]) == 0
    assert "(from the data)" in capsys.readouterr().out
    coarse = io.read(out).n_faces
    assert main(["simplify", str(files["torus"]), "-o", str(out), "--method", "cluster", "--epsilon", "0.3"]) == 0
    assert "cell=0.3" in capsys.readouterr().out
    assert io.read(out).n_faces < coarse                     # larger cells than diag/64: fewer faces


def test_envelope_stays_within_epsilon_of_the_input(files, tmp_path, capsys):
    from splatview.algorithms.reconstruct.metrics import point_mesh_distance
    out = tmp_path / "e.ply"
    assert main(["simplify", str(files["torus"]), "-o", str(out), "--method", "envelope", "--epsilon", "0.02"]) == 0
    m, src = io.read(out), io.read(files["torus"])
    assert m.n_faces < src.n_faces and _boundary_edges(m.faces) == 0
    # the output's vertices and face centroids lie within epsilon of the input surface
    c = m.points.astype(np.float64)[m.faces].mean(axis=1)
    d = point_mesh_distance(np.concatenate([m.points.astype(np.float64), c]), src.points, src.faces)
    assert float(np.max(d[0] if isinstance(d, tuple) else d)) <= 0.02 * (1 + 1e-6)


def test_progressive_writes_a_pmesh_whose_levels_lod_extracts(files, tmp_path, capsys):
    out = tmp_path / "p.ply"
    assert main(["simplify", str(files["torus"]), "-o", str(out), "--method", "progressive"]) == 0
    text = capsys.readouterr().out
    pm_file = tmp_path / "p.pmesh"
    assert pm_file.exists() and "p.pmesh" in text
    base = io.read(out)
    assert base.n_faces < 4096 and _boundary_edges(base.faces) == 0
    for n in (base.n_faces + 200, 2000, 3000):
        lod = tmp_path / f"l{n}.ply"
        assert main(["lod", str(pm_file), "--faces", str(n), "-o", str(lod)]) == 0
        m = io.read(lod)
        assert abs(m.n_faces - n) <= 2 and _boundary_edges(m.faces) == 0, (n, m.n_faces)   # one split: +2 faces
    full = tmp_path / "full.ply"
    assert main(["lod", str(pm_file), "--target", "1", "-o", str(full)]) == 0
    m, src = io.read(full), io.read(files["torus"])
    assert m.n_faces == src.n_faces and m.n_points == src.n_points
    # the full level is the input: the same triangles over the same positions
    tri = np.sort(m.points[m.faces].reshape(len(m.faces), -1), axis=0)
    assert np.array_equal(tri, np.sort(src.points[src.faces].reshape(len(src.faces), -1), axis=0))


@pytest.mark.parametrize("argv, code, words", [
    (["--method", "qem", "--target", "0.5", "--faces", "10"], 2, ["--faces", "--target"]),
    (["--method", "nonsense"], 2, ["--method", "nonsense"]),
    (["--method", "cluster", "--target", "abc"], 2, ["--target", "abc"]),
    (["--method", "cluster", "--target", "0"], 1, ["target"]),
    (["--method", "cluster", "--target", "2"], 1, ["target"]),
    (["--method", "cluster", "--epsilon", "-1"], 1, ["epsilon"]),
    (["--method", "cluster", "--feature-angle", "20"], 1, ["--feature-angle"]),
    (["--method", "cluster", "--attributes", "height"], 1, ["--attributes", "--method cluster"]),
    (["--method", "cluster", "--placement", "middle"], 2, ["--placement"]),
])
def test_simplify_bad_arguments_are_one_line(files, tmp_path, capsys, argv, code, words):
    out = tmp_path / "x.ply"
    assert main(["simplify", str(files["torus"]), "-o", str(out), *argv]) == code
    _one_line_error(capsys, *words)
    assert not out.exists()


def test_simplify_refuses_a_point_cloud_in_one_line(files, tmp_path, capsys):
    out = tmp_path / "x.ply"
    method = next(iter(ops.SIMPLIFY_METHODS))
    assert main(["simplify", str(files["cloud"]), "-o", str(out), "--method", method]) == 1
    _one_line_error(capsys, "PointCloud", "triangle mesh")
    assert not out.exists()


def test_lod_refuses_a_file_that_is_not_a_progressive_mesh(files, tmp_path, capsys):
    assert main(["lod", str(files["torus"]), "--faces", "100", "-o", str(tmp_path / "x.ply")]) == 1
    _one_line_error(capsys)
    assert main(["lod", str(files["torus"]), "-o", str(tmp_path / "x.ply")]) == 2    # --faces or --target needed
    _one_line_error(capsys, "--faces")


# ----------------------------------------------------------------------------- subdivide

def test_loop_subdivision_multiplies_faces_by_four_per_level(files, tmp_path, capsys):
    src = io.read(files["torus"])
    out = tmp_path / "l.ply"
    assert main(["subdivide", str(files["torus"]), "-o", str(out), "--levels", "2"]) == 0
    assert "faces 4,096 -> 65,536" in capsys.readouterr().out
    m = io.read(out)
    n_edges = len(_edges(src.faces)[0])
    e1 = 2 * n_edges + 3 * src.n_faces                        # edges after one level: split ones and new ones
    assert m.n_faces == 16 * src.n_faces and m.n_points == src.n_points + n_edges + e1
    assert _boundary_edges(m.faces) == 0 and "height" in m.point_data


def test_adaptive_refinement_splits_only_part_and_stays_conforming(files, tmp_path, capsys):
    out = tmp_path / "a.ply"
    assert main(["subdivide", str(files["torus"]), "-o", str(out), "--adaptive", "height", "--threshold",
                 "0.2"]) == 0
    text = capsys.readouterr().out
    m = io.read(out)
    assert 4096 < m.n_faces < 4 * 4096 and _boundary_edges(m.faces) == 0      # no T-junctions: still closed
    assert "threshold=0.2" in text
    assert main(["subdivide", str(files["torus"]), "-o", str(out), "--adaptive", "curvature"]) == 0
    assert "(from the data)" in capsys.readouterr().out


@pytest.mark.parametrize("argv, code, words", [
    (["--threshold", "1"], 1, ["--threshold", "--adaptive"]),
    (["--levels", "0"], 1, ["levels"]),
    (["--levels", "x"], 2, ["--levels"]),
    (["--adaptive", "nope"], 1, ["nope"]),
])
def test_subdivide_bad_arguments_are_one_line(files, tmp_path, capsys, argv, code, words):
    out = tmp_path / "x.ply"
    assert main(["subdivide", str(files["torus"]), "-o", str(out), *argv]) == code
    _one_line_error(capsys, *words)
    assert not out.exists()


# ----------------------------------------------------------------------------- smooth, curvature, remesh

@pytest.mark.parametrize("method", ["laplacian", "cotan", "taubin", "curvature"])
def test_smoothing_moves_vertices_but_keeps_faces_and_attributes(files, tmp_path, capsys, method):
    out = tmp_path / "s.ply"
    assert main(["smooth", str(files["torus"]), "-o", str(out), "--method", method, "--iterations", "20",
                 "--k", "0.4"]) == 0
    text = capsys.readouterr().out
    m, src = io.read(out), io.read(files["torus"])
    assert np.array_equal(m.faces, src.faces) and m.n_points == src.n_points
    moved = np.linalg.norm(m.points.astype(np.float64) - src.points, axis=1)
    assert moved.max() > 1e-4
    assert np.array_equal(m.point_data["height"], src.point_data["height"])
    assert "iterations=20" in text and "k=0.4" in text and "boundary=fixed (default)" in text


@pytest.mark.parametrize("argv, code, words", [
    (["--method", "taubin", "--iterations", "-1"], 1, ["iterations"]),
    (["--method", "laplacian", "--k", "0"], 1, ["k"]),
    (["--method", "laplacian", "--mu", "-0.5"], 1, ["--mu"]),
    (["--method", "blur"], 2, ["--method"]),
])
def test_smooth_bad_arguments_are_one_line(files, tmp_path, capsys, argv, code, words):
    out = tmp_path / "x.ply"
    assert main(["smooth", str(files["torus"]), "-o", str(out), *argv]) == code
    _one_line_error(capsys, *words)
    assert not out.exists()


def test_curvature_of_the_unit_sphere_is_one(files, tmp_path, capsys):
    out = tmp_path / "k.ply"
    assert main(["curvature", str(files["sphere"]), "-o", str(out)]) == 0
    m = io.read(out)
    mean, gauss = np.asarray(m.point_data["mean_curvature"]), np.asarray(m.point_data["gaussian_curvature"])
    assert np.allclose(np.abs(mean), 1.0, atol=0.05) and np.allclose(gauss, 1.0, atol=0.1)
    assert "mean_curvature" in capsys.readouterr().out


def test_remesh_toward_an_edge_length(files, tmp_path, capsys):
    out = tmp_path / "r.ply"
    assert main(["remesh", str(files["torus"]), "-o", str(out), "--edge-length", "0.12"]) == 0
    assert "edge_length=0.12" in capsys.readouterr().out
    m = io.read(out)
    e = _edges(m.faces)[0]
    lengths = np.linalg.norm(m.points[e[:, 0]].astype(np.float64) - m.points[e[:, 1]], axis=1)
    assert abs(lengths.mean() / 0.12 - 1) < 0.2 and _boundary_edges(m.faces) == 0
    assert main(["remesh", str(files["torus"]), "-o", str(out), "--edge-length", "0"]) == 1
    _one_line_error(capsys, "edge length")


# ----------------------------------------------------------------------------- transform

def _transformed(files, tmp_path, *argv, src="torus"):
    out = tmp_path / "t.ply"
    assert main(["transform", str(files[src]), "-o", str(out), *argv]) == 0
    return io.read(files[src]), io.read(out)


def test_translate_rotate_scale_and_matrix_are_exact(files, tmp_path, capsys):
    src, m = _transformed(files, tmp_path, "--translate", "-1", "0", "2.5")
    p = src.points.astype(np.float64)
    assert np.allclose(m.points, p + [-1, 0, 2.5], atol=1e-6) and np.array_equal(m.faces, src.faces)
    _, m = _transformed(files, tmp_path, "--rotate=0,0,1,90")
    assert np.allclose(m.points, np.stack([-p[:, 1], p[:, 0], p[:, 2]], 1), atol=1e-6)       # (x, y) -> (-y, x)
    _, m = _transformed(files, tmp_path, "--scale", "2", "1", "0.5")
    assert np.allclose(m.points, p * [2, 1, 0.5], atol=1e-6)
    _, m = _transformed(files, tmp_path, "--scale", "3", "--center", "1", "0", "0")
    assert np.allclose(m.points, (p - [1, 0, 0]) * 3 + [1, 0, 0], atol=1e-5)
    _, m = _transformed(files, tmp_path, "--matrix", "0", "-1", "0", "5", "1", "0", "0", "0", "0", "0", "1", "-2",
                        "0", "0", "0", "1")
    assert np.allclose(m.points, np.stack([-p[:, 1] + 5, p[:, 0], p[:, 2] - 2], 1), atol=1e-5)
    assert np.array_equal(m.point_data["height"], src.point_data["height"])
    assert "points moved" in capsys.readouterr().out


def test_twist_and_warp_on_analytic_points(files, tmp_path, capsys):
    src, m = _transformed(files, tmp_path, "--twist", "z", "0")
    assert np.allclose(m.points, src.points, atol=1e-6)                      # zero twist: nothing moves
    src, m = _transformed(files, tmp_path, "--warp", "one", "--factor", "0.5", src="sphere_one")
    r = np.linalg.norm(m.points.astype(np.float64), axis=1)
    assert np.allclose(r, 1.5, atol=1e-5)                    # the unit sphere pushed out along its normals


def test_transform_takes_any_dataset(files, tmp_path, capsys):
    src, m = _transformed(files, tmp_path, "--translate", "0", "0", "1", src="cloud")
    assert isinstance(m, PointCloud) and np.allclose(m.points, src.points.astype(np.float64) + [0, 0, 1], atol=1e-6)


@pytest.mark.parametrize("argv, code, words", [
    (["--scale", "1", "2"], 1, ["--scale"]),
    (["--translate", "1", "2"], 1, ["--translate", "3"]),
    (["--rotate", "0,0,1"], 1, ["--rotate", "4"]),
    (["--taper", "z"], 1, ["--taper"]),
    (["--translate", "1", "2", "3", "--scale", "2"], 2, ["--scale"]),
    (["--twist", "w", "10"], 1, ["axis"]),
    (["--warp", "missing"], 1, ["missing"]),
    (["--factor", "2", "--translate", "1", "1", "1"], 1, ["--factor"]),
    ([], 2, ["--matrix"]),
])
def test_transform_bad_arguments_are_one_line(files, tmp_path, capsys, argv, code, words):
    out = tmp_path / "x.ply"
    assert main(["transform", str(files["torus"]), "-o", str(out), *argv]) == code
    _one_line_error(capsys, *words)
    assert not out.exists()


@pytest.fixture(scope="module", autouse=True)
def _sphere_with_a_unit_scalar(files):
    s = sphere_mesh(3)
    path = files["sphere"].with_name("sphere_one.ply")
    io.write(path, TriangleMesh(s.points, s.faces, normals=s.normals,
                                point_data={"one": np.ones(s.n_points, np.float32)}))
    files["sphere_one"] = path

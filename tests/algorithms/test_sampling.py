"""sample_surface: area weighting, uniformity, exact normals, noise, outliers, density, attributes, errors."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from splatview.algorithms.core.datasets import DatasetError, PointCloud, TriangleMesh
from splatview.algorithms.points.sampling import OUTLIER_MARGIN, sample_surface

Z5 = 5.0  # sigmas allowed in proportion checks (fixed seeds; false failure odds ~ 1e-6)


def two_triangles():
    """Triangle A (area 1.5) in the z=0 plane, triangle B (area 0.5) in the z=1 plane."""
    v = [[0, 0, 0], [3, 0, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [0, 1, 1]]
    return TriangleMesh(v, [[0, 1, 2], [3, 4, 5]])


def unit_square():
    return TriangleMesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]])


def test_area_ratio_3_to_1():
    n = 200_000
    pc = sample_surface(two_triangles(), n, seed=3)
    assert isinstance(pc, PointCloud) and pc.n_points == n
    on_a = np.abs(pc.points[:, 2]) < 1e-6  # independent of face_index: the plane tells
    frac = on_a.mean()
    sd = np.sqrt(0.75 * 0.25 / n)
    assert abs(frac - 0.75) < Z5 * sd
    ratio = on_a.sum() / (~on_a).sum()
    assert 2.9 < ratio < 3.1
    fi = pc.point_data["face_index"]
    assert fi.dtype == np.int32
    assert np.array_equal(fi == 0, on_a)


def test_uniform_inside_triangle_chi_square():
    a, b, c = np.array([0.0, 0, 0]), np.array([4.0, 0, 0]), np.array([1.0, 3, 0])
    n = 120_000
    pc = sample_surface(TriangleMesh([a, b, c], [[0, 1, 2]]), n, seed=5)
    p = pc.points[:, :2].astype(np.float64)
    # barycentric coordinates computed from the positions (independent of the sampler)
    T = np.array([b[:2] - a[:2], c[:2] - a[:2]]).T
    lam = np.linalg.solve(T, (p - a[:2]).T).T
    l1, l2 = lam[:, 0], lam[:, 1]
    l0 = 1 - l1 - l2
    assert (np.stack([l0, l1, l2]) > -1e-5).all(), "points outside the triangle"
    # 16 equal-area sub-triangles: the 4x4 midpoint subdivision; a point's cell from floor(4*lambda)
    k = 4
    i, j = np.floor(k * l1).clip(0, k - 1), np.floor(k * l2).clip(0, k - 1)
    up = (k * l1 - i) + (k * l2 - j) > 1  # upper (inverted) triangle of the rhombus cell
    cell = (i * k + j) * 2 + up
    # lower cells need i + j <= k-1, upper cells i + j <= k-2
    assert np.where(up, i + j <= k - 2, i + j <= k - 1).all()
    counts = np.bincount(cell.astype(int), minlength=2 * k * k)
    counts = counts[counts > 0]
    assert len(counts) == k * k
    chi2 = ((counts - n / k**2) ** 2 / (n / k**2)).sum()
    assert chi2 < stats.chi2.ppf(0.9999, k * k - 1)


def test_normals_exact_and_winding():
    # seen from +z this triangle is clockwise, so its winding normal is -z
    m = TriangleMesh([[0, 0, 0], [0, 1, 0], [1, 0, 0], [0, 0, 2], [0, 1, 2], [0, 0, 3]], [[0, 1, 2], [3, 4, 5]])
    pc = sample_surface(m, 5000, seed=1)
    z0 = np.abs(pc.points[:, 2]) < 1e-6
    assert np.allclose(pc.normals[z0], [0, 0, -1], atol=1e-7)
    # second face: x = 0 plane, (b-a) x (c-a) = (0,1,0) x (0,0,1) = +x
    assert np.allclose(pc.normals[~z0], [1, 0, 0], atol=1e-7)
    assert np.allclose(np.linalg.norm(pc.normals, axis=1), 1, atol=1e-6)
    assert np.allclose(pc.points[~z0, 0], 0, atol=1e-6)


def test_noise_std_along_normal():
    n, noise = 100_000, 0.01
    pc = sample_surface(unit_square(), n, seed=2, noise=noise)
    z = pc.points[:, 2].astype(np.float64)
    want = noise * np.sqrt(2.0)  # bounding-box diagonal of the unit square
    assert abs(z.std() - want) / want < 0.02
    assert abs(z.mean()) < 5 * want / np.sqrt(n)
    # in-plane coordinates untouched: still inside the square
    assert (pc.points[:, :2] >= -1e-6).all() and (pc.points[:, :2] <= 1 + 1e-6).all()


def test_outliers_fraction_and_box():
    n, f = 50_000, 0.1
    m = unit_square()
    pc = sample_surface(m, n, seed=4, outliers=f)
    fi = pc.point_data["face_index"]
    mask = pc.point_data["outlier"].astype(bool)
    assert mask.sum() == round(f * n) and np.array_equal(mask, fi == -1)
    diag = np.sqrt(2.0)
    lo, hi = np.array([0, 0, 0]) - OUTLIER_MARGIN * diag, np.array([1, 1, 0]) + OUTLIER_MARGIN * diag
    o = pc.points[mask]
    assert (o >= lo - 1e-6).all() and (o <= hi + 1e-6).all()
    # uniform in the enlarged box: almost none lie on the square's plane, z spread ~ uniform over the margin
    assert (np.abs(o[:, 2]) > 1e-3).mean() > 0.98
    assert abs(o[:, 2].mean()) < 0.01
    assert np.allclose(np.linalg.norm(pc.normals[mask], axis=1), 1, atol=1e-5)
    assert np.allclose(pc.points[~mask, 2], 0, atol=1e-7)


def test_density_weights_array_and_callable():
    m = unit_square()  # two faces of equal area
    n = 100_000
    pc = sample_surface(m, n, seed=7, density=np.array([1.0, 3.0]))
    # face 1 ([0,2,3]) lies above the diagonal y > x
    above = pc.points[:, 1] > pc.points[:, 0]
    assert abs(above.mean() - 0.75) < Z5 * np.sqrt(0.75 * 0.25 / n)
    pc2 = sample_surface(m, n, seed=7, density=lambda c: np.where(c[:, 1] > c[:, 0], 0.0, 1.0))
    assert (pc2.points[:, 1] <= pc2.points[:, 0] + 1e-6).all()


def test_interpolates_colors_and_point_data():
    v = np.array([[0, 0, 0], [2, 0, 0], [0, 2, 0], [2, 2, 0]], np.float64)
    f = [[0, 1, 2], [1, 3, 2]]
    colors = np.rint(np.c_[v[:, 0] * 100, v[:, 1] * 100, np.full(4, 50)]).astype(np.uint8)
    m = TriangleMesh(v, f, colors=colors, point_data={"s": v[:, 0] + 2 * v[:, 1]},
                     cell_data={"label": np.array([7, 9], np.int32)})
    pc = sample_surface(m, 4000, seed=0)
    p = pc.points.astype(np.float64)
    assert pc.colors.dtype == np.uint8
    assert np.abs(pc.colors[:, 0].astype(float) - p[:, 0] * 100).max() <= 0.51
    assert np.abs(pc.colors[:, 1].astype(float) - p[:, 1] * 100).max() <= 0.51
    assert np.allclose(pc.point_data["s"], p[:, 0] + 2 * p[:, 1], atol=1e-5)
    lab = pc.point_data["label"]
    off_diag = np.abs(p[:, 0] + p[:, 1] - 2) > 1e-5
    assert np.array_equal(lab[off_diag], np.where(p[:, 0] + p[:, 1] < 2, 7, 9)[off_diag])


def test_deterministic_seed():
    m = two_triangles()
    a, b, c = (sample_surface(m, 1000, seed=s) for s in (11, 11, 12))
    assert np.array_equal(a.points, b.points)
    assert not np.array_equal(a.points, c.points)


def test_degenerate_faces_never_sampled():
    v = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 5], [6, 6, 6], [7, 7, 7]]  # face 1 is collinear
    pc = sample_surface(TriangleMesh(v, [[0, 1, 2], [3, 4, 5]]), 20_000, seed=0)
    assert (pc.point_data["face_index"] == 0).all()


@pytest.mark.parametrize("kw, match", [
    (dict(n=0), "n"), (dict(n=-3), "n"), (dict(n=1.5), "n"), (dict(n=True), "n"), (dict(n="10"), "n"),
    (dict(n=10**8 + 1), "n"), (dict(n=10, noise=-0.1), "noise"), (dict(n=10, noise=float("nan")), "noise"),
    (dict(n=10, outliers=1.0), "outliers"), (dict(n=10, outliers=-0.01), "outliers"),
    (dict(n=10, density=np.ones(3)), "density"), (dict(n=10, density=np.array([-1.0, 1.0])), "density"),
    (dict(n=10, density=np.zeros(2)), "density"),
])
def test_argument_errors(kw, match):
    with pytest.raises(ValueError, match=match):
        sample_surface(two_triangles(), **kw)


def test_mesh_errors():
    with pytest.raises(DatasetError, match="area"):
        sample_surface(TriangleMesh([[0, 0, 0], [1, 1, 1], [2, 2, 2]], [[0, 1, 2]]), 10)
    with pytest.raises(DatasetError, match="area"):
        sample_surface(TriangleMesh(np.zeros((3, 3)), np.zeros((0, 3), int)), 10)
    with pytest.raises(DatasetError, match="TriangleMesh"):
        sample_surface(PointCloud(np.zeros((3, 3))), 10)


def test_cli_sample(tmp_path, monkeypatch):
    """The CLI reads the mesh and writes the cloud through algorithms.io (stub format registered here)."""
    from splatview.algorithms import io
    from splatview.app.cli import main

    def read_npzmesh(path, **kw):
        d = np.load(path)
        return TriangleMesh(d["v"], d["f"])

    written = {}

    def write_npzcloud(path, ds, **kw):
        written["ds"] = ds
        with open(path, "wb") as fh:
            np.savez(fh, p=ds.points)

    monkeypatch.setitem(io.READERS, ".npzmesh", read_npzmesh)
    monkeypatch.setitem(io.WRITERS, ".npzcloud", write_npzcloud)
    mesh = tmp_path / "m.npzmesh"
    m = two_triangles()
    with open(mesh, "wb") as fh:
        np.savez(fh, v=m.points, f=m.faces)
    out = tmp_path / "c.npzcloud"
    rc = main(["sample", str(mesh), "-n", "500", "--seed", "3", "--noise", "0.001", "--outliers", "0.1",
               "-o", str(out)])
    assert rc == 0 and out.exists()
    ds = written["ds"]
    assert ds.n_points == 500 and (ds.point_data["face_index"] == -1).sum() == 50
    assert main(["sample", str(mesh), "-n", "0", "-o", str(out)]) == 1

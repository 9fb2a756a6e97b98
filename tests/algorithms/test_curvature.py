"""Discrete mean and Gaussian curvature: a sphere (H = 1/r, K = 1/r^2), a torus against its analytic
curvatures at each vertex, discrete Gauss-Bonnet with the Euler characteristic counted here, mixed areas
tiling the surface, boundary vertices, the Dataset wrapper and bad input."""
from __future__ import annotations

import numpy as np
import pytest

from splatview.algorithms.core.datasets import DatasetError, PointCloud, TriangleMesh
from splatview.algorithms.io import read
from splatview.algorithms.mesh.curvature import curvature, curvature_arrays, mixed_areas
from splatview.assets.surfaces import sphere_mesh, torus_mesh


def _euler(v, f) -> int:
    e = np.unique(np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1), axis=0)
    used = np.unique(f).size
    return used - len(e) + len(f)


def _area(v, f) -> float:
    return 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1).sum()


def _arrays(mesh):
    return mesh.points.astype(np.float64), mesh.faces.astype(np.int64)


def test_sphere_has_mean_curvature_one_over_r_and_gaussian_one_over_r_squared():
    r = 2.0
    v, f = _arrays(sphere_mesh(5, radius=r))
    h, k = curvature_arrays(v, f)
    assert np.abs(h * r - 1).max() < 0.01
    assert np.abs(k * r * r - 1).max() < 0.01
    # reversed faces: the vertex normals point inward and the mean curvature changes sign; K does not
    h2, k2 = curvature_arrays(v, f[:, ::-1])
    np.testing.assert_allclose(h2, -h, atol=1e-12)
    np.testing.assert_allclose(k2, k, atol=1e-12)


def test_torus_gaussian_curvature_changes_sign_and_matches_the_analytic_values():
    big, small = 1.0, 0.35
    v, f = _arrays(torus_mesh(big, small, nu=128, nv=64))
    h, k = curvature_arrays(v, f)
    rho = np.hypot(v[:, 0], v[:, 1])
    cos_v = (rho - big) / small
    k_true = cos_v / (small * (big + small * cos_v))
    h_true = (big + 2 * small * cos_v) / (2 * small * (big + small * cos_v))
    assert np.abs(k - k_true).max() < 0.01 * np.abs(k_true).max()
    assert np.abs(h - h_true).max() < 0.01 * np.abs(h_true).max()
    outside, inside = cos_v > 0.2, cos_v < -0.2
    assert (k[outside] > 0).all() and (k[inside] < 0).all()


@pytest.mark.parametrize("make", [lambda: sphere_mesh(3), lambda: torus_mesh(1.0, 0.3, nu=24, nv=12)])
def test_gauss_bonnet_holds_exactly_on_closed_meshes(make):
    v, f = _arrays(make())
    _, k = curvature_arrays(v, f)
    a = mixed_areas(v, f)
    assert abs((k * a).sum() - 2 * np.pi * _euler(v, f)) < 1e-9
    assert abs(a.sum() - _area(v, f)) < 1e-12 * _area(v, f)


def test_gauss_bonnet_on_a_real_genus_one_scan(shared_data):
    mesh = read(shared_data / "rocker-arm.obj")
    v, f = _arrays(mesh)
    chi = _euler(v, f)
    assert chi == 0
    _, k = curvature_arrays(v, f)
    a = mixed_areas(v, f)
    assert abs((k * a).sum() - 2 * np.pi * chi) < 1e-7
    assert abs(a.sum() - _area(v, f)) < 1e-9 * _area(v, f)


def test_mixed_areas_of_an_obtuse_triangle_split_half_and_quarters():
    v = np.array([[0.0, 0, 0], [2, 0, 0], [1, 0.2, 0]])          # obtuse at vertex 2
    a = mixed_areas(v, np.array([[0, 1, 2]]))
    np.testing.assert_allclose(a, [0.05, 0.05, 0.1])              # triangle area 0.2


def _disc(n_rings=6, n_around=24):
    pts = [[0.0, 0.0, 0.0]]
    for i in range(1, n_rings + 1):
        t = np.linspace(0, 2 * np.pi, n_around, endpoint=False)
        pts += np.stack([i / n_rings * np.cos(t), i / n_rings * np.sin(t), np.zeros_like(t)], 1).tolist()
    faces = [[0, 1 + j, 1 + (j + 1) % n_around] for j in range(n_around)]
    for i in range(1, n_rings):
        a, b = 1 + (i - 1) * n_around, 1 + i * n_around
        for j in range(n_around):
            j1 = (j + 1) % n_around
            faces += [[a + j, b + j, b + j1], [a + j, b + j1, a + j1]]
    return np.array(pts), np.array(faces)


def test_boundary_vertices_take_the_interior_values():
    v, f = _disc()
    h, k = curvature_arrays(v, f)
    np.testing.assert_allclose(h, 0.0, atol=1e-12)
    np.testing.assert_allclose(k, 0.0, atol=1e-12)
    # an open hemisphere: the boundary ring gets values near the sphere's, not the boundary curve's
    sv, sf = _arrays(sphere_mesh(4))
    keep = (sv[sf][:, :, 2] > 0.05).all(axis=1)
    h, k = curvature_arrays(sv, sf[keep])
    rim = np.zeros(len(sv), bool)
    e = np.sort(np.concatenate([sf[keep][:, [0, 1]], sf[keep][:, [1, 2]], sf[keep][:, [2, 0]]]), axis=1)
    uniq, cnt = np.unique(e, axis=0, return_counts=True)
    rim[uniq[cnt == 1].ravel()] = True
    assert rim.sum() > 20
    assert np.abs(h[rim] - 1).max() < 0.05 and np.abs(k[rim] - 1).max() < 0.1
    used = np.zeros(len(sv), bool)
    used[sf[keep].ravel()] = True
    np.testing.assert_array_equal(h[~used], 0.0)                  # vertices on no face


def test_the_wrapper_adds_the_attributes_and_keeps_the_rest():
    sph = sphere_mesh(3)
    mesh = sph.replace(point_data={"s": np.arange(sph.n_points, dtype=np.float32)})
    out = curvature(mesh)
    assert set(out.point_data) == {"s", "mean_curvature", "gaussian_curvature"}
    np.testing.assert_array_equal(out.point_data["s"], mesh.point_data["s"])
    np.testing.assert_array_equal(out.points, mesh.points)
    np.testing.assert_array_equal(out.faces, mesh.faces)
    assert out.point_data["mean_curvature"].dtype == np.float32
    assert np.abs(out.point_data["mean_curvature"] - 1).max() < 0.02


def test_bad_input_is_refused():
    v, f = _arrays(sphere_mesh(1))
    bad = v.copy()
    bad[3, 1] = np.nan
    for case in (lambda: curvature_arrays(bad, f), lambda: curvature_arrays(v, np.zeros((0, 3), int)),
                 lambda: curvature_arrays(v, f + len(v)), lambda: curvature(PointCloud(v)),
                 lambda: curvature(TriangleMesh(v, np.zeros((0, 3), int)))):
        with pytest.raises(DatasetError):
            case()
    # degenerate faces do not produce NaN
    dv = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0]])
    h, k = curvature_arrays(dv, np.array([[0, 1, 2], [0, 1, 3]]))
    assert np.isfinite(h).all() and np.isfinite(k).all()

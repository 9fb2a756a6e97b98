"""Mesh smoothing: volumes by the divergence theorem (Taubin keeps them, the Laplacian shrinks), creases of
fandisk measured by their dihedral angles, noise measured against the true sphere and the clean surface,
one pass checked against the formula, boundary rules, attributes kept, cancel, and bad input."""
from __future__ import annotations

import numpy as np
import pytest

from splatview.algorithms.core.datasets import DatasetError, PointCloud, TriangleMesh
from splatview.algorithms.core.progress import Cancelled, CancelToken
from splatview.algorithms.io import read
from splatview.algorithms.mesh.smoothing import smooth, smooth_arrays
from splatview.algorithms.reconstruct.metrics import point_mesh_distance
from splatview.assets.surfaces import sphere_mesh


def _volume(v, f) -> float:
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def _edges(f):
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    return np.unique(e, axis=0, return_counts=True)


def _dihedral(v, f, edges):
    """Angle between the normals of the two faces on each of ``edges`` (a closed manifold), degrees."""
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    key = {}
    for fi, tri in enumerate(f):
        for c in range(3):
            a, b = sorted((tri[c], tri[(c + 1) % 3]))
            key.setdefault((a, b), []).append(fi)
    pairs = np.array([key[(a, b)] for a, b in edges])
    return np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", n[pairs[:, 0]], n[pairs[:, 1]]), -1, 1)))


def _noisy_sphere(subdiv=4, sigma=0.01, seed=0):
    s = sphere_mesh(subdiv)
    v = s.points.astype(np.float64)
    v = v * (1.0 + np.random.default_rng(seed).normal(0, sigma, len(v)))[:, None]
    return v, s.faces.astype(np.int64)


def _fandisk(shared_data):
    m = read(shared_data / "fandisk.obj")
    return m.points.astype(np.float64), m.faces.astype(np.int64)


def test_taubin_keeps_the_volume_where_the_laplacian_shrinks_a_noisy_sphere():
    v, f = _noisy_sphere()
    v0 = _volume(v, f)
    taubin = smooth_arrays(v, f, method="taubin", iterations=100)
    lap = smooth_arrays(v, f, method="laplacian", iterations=100)
    assert abs(_volume(taubin, f) / v0 - 1) < 0.01
    assert _volume(lap, f) / v0 < 0.95
    # and Taubin still removes the noise: the radii are closer to their mean
    r0, r1 = np.linalg.norm(v, axis=1), np.linalg.norm(taubin, axis=1)
    assert r1.std() < 0.5 * r0.std()


def test_taubin_keeps_fandisks_volume_where_the_laplacian_shrinks_it(shared_data):
    v, f = _fandisk(shared_data)
    v0 = _volume(v, f)
    assert abs(_volume(smooth_arrays(v, f, method="taubin", iterations=100), f) / v0 - 1) < 0.01
    assert _volume(smooth_arrays(v, f, method="laplacian", iterations=100), f) / v0 < 0.95


def test_curvature_weighted_smoothing_keeps_fandisks_creases(shared_data):
    v, f = _fandisk(shared_data)
    edges, cnt = _edges(f)
    assert (cnt == 2).all()
    d0 = _dihedral(v, f, edges)
    sharp = edges[d0 > 60]
    assert len(sharp) > 100
    d0 = d0[d0 > 60]
    ell = np.linalg.norm(v[edges[:, 0]] - v[edges[:, 1]], axis=1).mean()
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    vn = np.zeros_like(v)
    for c in range(3):
        np.add.at(vn, f[:, c], n)
    vn /= np.linalg.norm(vn, axis=1, keepdims=True)
    noisy = v + vn * np.random.default_rng(1).normal(0, 0.1 * ell, len(v))[:, None]

    def rms(x):
        return float(np.sqrt(np.mean(point_mesh_distance(x, v, f)[0] ** 2)))

    lap = smooth_arrays(noisy, f, method="laplacian", iterations=10)
    cur = smooth_arrays(noisy, f, method="curvature", iterations=10)
    err_lap = np.abs(_dihedral(lap, f, sharp) - d0).mean()
    err_cur = np.abs(_dihedral(cur, f, sharp) - d0).mean()
    assert err_cur < 0.5 * err_lap
    assert err_cur < 20.0
    assert rms(cur) < 0.8 * rms(noisy)           # the added noise is reduced


def test_cotan_smoothing_brings_a_noisy_sphere_closer_to_its_radius():
    v, f = _noisy_sphere(sigma=0.02)

    def dev(x):
        return float(np.sqrt(np.mean((np.linalg.norm(x, axis=1) - 1.0) ** 2)))

    out = smooth_arrays(v, f, method="cotan", iterations=3)
    assert dev(out) < 0.5 * dev(v)


def test_one_laplacian_pass_moves_each_vertex_toward_its_ring_centroid():
    v, f = _noisy_sphere(subdiv=1, sigma=0.1)
    k = 0.3
    out = smooth_arrays(v, f, method="laplacian", iterations=1, k=k)
    edges, _ = _edges(f)
    want = v.copy()
    for i in range(len(v)):
        ring = np.concatenate([edges[edges[:, 0] == i, 1], edges[edges[:, 1] == i, 0]])
        want[i] = v[i] + k * (v[ring].mean(axis=0) - v[i])
    np.testing.assert_allclose(out, want, atol=1e-14)
    # Taubin: the lambda pass, then mu = 1 / (0.03 - 1 / lambda) on the result
    t1 = smooth_arrays(v, f, method="taubin", iterations=1, k=k)
    mu = 1.0 / (0.03 - 1.0 / k)
    want2 = want.copy()
    for i in range(len(v)):
        ring = np.concatenate([edges[edges[:, 0] == i, 1], edges[edges[:, 1] == i, 0]])
        want2[i] = want[i] + mu * (want[ring].mean(axis=0) - want[i])
    np.testing.assert_allclose(t1, want2, atol=1e-14)


def _disc(n_rings=8, n_around=32, seed=0, rim_noise=0.02):
    """A flat unit disc in z = 0, its boundary ring's radii perturbed by ``rim_noise``, interior heights noisy."""
    rng = np.random.default_rng(seed)
    pts = [[0.0, 0.0, 0.0]]
    for i in range(1, n_rings + 1):
        t = np.linspace(0, 2 * np.pi, n_around, endpoint=False)
        r = i / n_rings * (1 + (rng.normal(0, rim_noise, n_around) if i == n_rings else 0))
        z = np.zeros(n_around) if i == n_rings else rng.normal(0, 0.02, n_around)
        pts += np.stack([r * np.cos(t), r * np.sin(t), z], 1).tolist()
    faces = [[0, 1 + j, 1 + (j + 1) % n_around] for j in range(n_around)]
    for i in range(1, n_rings):
        a, b = 1 + (i - 1) * n_around, 1 + i * n_around
        for j in range(n_around):
            j1 = (j + 1) % n_around
            faces += [[a + j, b + j, b + j1], [a + j, b + j1, a + j1]]
    rim = np.arange(1 + (n_rings - 1) * n_around, 1 + n_rings * n_around)
    return np.array(pts), np.array(faces), rim


def test_fixed_boundary_vertices_do_not_move():
    v, f, rim = _disc()
    for method in ("laplacian", "cotan", "taubin", "curvature"):
        out = smooth_arrays(v, f, method=method, iterations=20)
        np.testing.assert_array_equal(out[rim], v[rim])
        assert np.abs(out[:, 2]).max() < np.abs(v[:, 2]).max()


def test_smoothed_boundary_stays_on_the_boundary_curve_in_plane():
    v, f, rim = _disc()
    out = smooth_arrays(v, f, method="laplacian", iterations=3, boundary="smooth")
    assert not np.array_equal(out[rim], v[rim])
    np.testing.assert_array_equal(out[rim, 2], 0.0)                   # the flat disc's boundary stays in-plane
    r0 = np.linalg.norm(v[rim, :2], axis=1)
    r1 = np.linalg.norm(out[rim, :2], axis=1)
    assert r1.std() < 0.6 * r0.std()                                  # the boundary's own noise is smoothed
    # a regular boundary polygon moves by the 1-D Laplacian only: by symmetry each pass scales its radius by
    # exactly 1 - k (1 - cos(2 pi / n)), and the vertices keep their angles
    v, f, rim = _disc(rim_noise=0.0)
    k, n_it = 0.5, 4
    out = smooth_arrays(v, f, method="laplacian", iterations=n_it, k=k, boundary="smooth")
    want = (1 - k * (1 - np.cos(2 * np.pi / len(rim)))) ** n_it
    np.testing.assert_allclose(np.linalg.norm(out[rim, :2], axis=1), want, atol=1e-12)
    np.testing.assert_allclose(np.arctan2(out[rim, 1], out[rim, 0]), np.arctan2(v[rim, 1], v[rim, 0]), atol=1e-12)
    np.testing.assert_array_equal(out[rim, 2], 0.0)
    # interior vertices' heights are smoothed too
    assert np.abs(out[:, 2]).max() < np.abs(v[:, 2]).max()


def test_the_wrapper_keeps_attributes_and_faces_and_never_changes_its_input():
    s = sphere_mesh(2)
    n = s.n_points
    mesh = TriangleMesh(s.points, s.faces, normals=s.normals, colors=np.full((n, 3), 200, np.uint8),
                        point_data={"s": np.arange(n, dtype=np.float32)},
                        cell_data={"c": np.arange(s.n_faces, dtype=np.int32)})
    out = smooth(mesh, method="taubin", iterations=5)
    np.testing.assert_array_equal(out.point_data["s"], mesh.point_data["s"])
    np.testing.assert_array_equal(out.cell_data["c"], mesh.cell_data["c"])
    np.testing.assert_array_equal(out.colors, mesh.colors)
    np.testing.assert_array_equal(out.faces, mesh.faces)
    assert out.normals is not None and not np.array_equal(out.points, mesh.points)
    v, f = _noisy_sphere(subdiv=2)
    v_copy, f_copy = v.copy(), f.copy()
    smooth_arrays(v, f, method="curvature", iterations=3)
    np.testing.assert_array_equal(v, v_copy)
    np.testing.assert_array_equal(f, f_copy)
    np.testing.assert_array_equal(smooth_arrays(v, f, iterations=0), v)


def test_non_manifold_edges_and_unused_vertices_stay_put():
    v = np.array([[0.0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0], [0.5, 0, 1], [9, 9, 9]])
    f = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])                  # edge 0-1 on three faces; vertex 5 unused
    out = smooth_arrays(v, f, method="taubin", iterations=10, boundary="smooth")
    np.testing.assert_array_equal(out[[0, 1, 5]], v[[0, 1, 5]])
    assert np.isfinite(out).all()


def test_progress_and_cancel():
    v, f = _noisy_sphere(subdiv=2)
    seen = []
    smooth_arrays(v, f, iterations=5, progress=lambda x, msg: seen.append(x))
    assert seen[-1] == 1.0
    token = CancelToken()
    token.cancel()
    with pytest.raises(Cancelled):
        smooth_arrays(v, f, iterations=5, cancel=token)


def test_bad_input_is_refused():
    v, f = _noisy_sphere(subdiv=1)
    bad = v.copy()
    bad[2, 0] = np.nan
    cases = [dict(iterations=-1), dict(iterations=1.5), dict(method="gauss"), dict(boundary="free"), dict(k=0.0),
             dict(k=1.5), dict(k=np.nan), dict(method="taubin", mu=0.5), dict(method="laplacian", mu=-0.5)]
    for kw in cases:
        with pytest.raises(DatasetError):
            smooth_arrays(v, f, **kw)
    with pytest.raises(DatasetError):
        smooth_arrays(bad, f)
    with pytest.raises(DatasetError):
        smooth_arrays(v, f + len(v))
    with pytest.raises(DatasetError):
        smooth_arrays(v, np.zeros((0, 3), int))
    with pytest.raises(DatasetError):
        smooth(PointCloud(v))


def test_uniform_laplacian_and_taubin_match_trimesh():
    trimesh = pytest.importorskip("trimesh")
    v, f = _noisy_sphere(subdiv=3, sigma=0.02)
    t = trimesh.Trimesh(v.copy(), f, process=False)
    trimesh.smoothing.filter_laplacian(t, lamb=0.5, iterations=10, volume_constraint=False)
    np.testing.assert_allclose(smooth_arrays(v, f, method="laplacian", k=0.5, iterations=10), t.vertices, atol=1e-12)
    # trimesh counts single passes, alternating lambda and -nu: 10 of them are 5 Taubin iterations here
    t = trimesh.Trimesh(v.copy(), f, process=False)
    trimesh.smoothing.filter_taubin(t, lamb=0.5, nu=0.6, iterations=10)
    np.testing.assert_allclose(smooth_arrays(v, f, method="taubin", k=0.5, mu=-0.6, iterations=5), t.vertices,
                               atol=1e-12)

"""Segmentation of noisy, intersecting surfaces into patches (surface_patches): outliers flagged against the
truth mask, one surface per true plane continuing through the intersection line, mesh vertices near the
true planes; the crossing-planes asset itself."""
from __future__ import annotations

import numpy as np
import pytest

from splatview.algorithms.core.datasets import DatasetError, TriangleMesh
from splatview.algorithms.core.progress import Cancelled, CancelToken
from splatview.algorithms.io import read
from splatview.algorithms.points.sampling import sample_surface
from splatview.algorithms.reconstruct.common import spacing
from splatview.algorithms.reconstruct.metrics import point_mesh_distance
from splatview.algorithms.reconstruct.patches import surface_patches, surface_patches_arrays
from splatview.assets.surfaces import box_cloud, crossing_planes_cloud, sphere_cloud


def _plane_normals(angle_deg):
    a = np.radians(angle_deg)
    return np.array([[0.0, 0.0, 1.0], [-np.sin(a), 0.0, np.cos(a)]])


# ----------------------------------------------------------------------------- the asset


def test_crossing_planes_clean_points_lie_on_their_planes_inside_the_squares():
    angle = 50.0
    pc = crossing_planes_cloud(20_000, seed=3, angle=angle, size=3.0)
    p = pc.points.astype(np.float64)
    lab = pc.point_data["plane"]
    nt = _plane_normals(angle)
    assert set(np.unique(lab)) == {0, 1}
    assert not pc.point_data["is_outlier"].any()
    for k in (0, 1):
        q = p[lab == k]
        assert np.abs(q @ nt[k]).max() < 1e-5
        assert np.abs(pc.normals[lab == k] - nt[k]).max() < 1e-6
        assert np.abs(q[:, 1]).max() <= 1.5 + 1e-6
        u = np.array([1.0, 0, 0]) if k == 0 else np.array([np.cos(np.radians(angle)), 0, np.sin(np.radians(angle))])
        assert np.abs(q @ u).max() <= 1.5 + 1e-6 and (q @ u).min() < -1.45 and (q @ u).max() > 1.45
    # equal areas: a fair coin per point (binomial std of the count is sqrt(n)/2 = 71)
    assert abs(int((lab == 0).sum()) - 10_000) < 400


def test_crossing_planes_noise_is_a_fraction_of_the_side_and_outliers_are_marked():
    pc = crossing_planes_cloud(40_000, seed=1, noise=0.02, outliers=0.05, size=2.0)
    lab, out = pc.point_data["plane"], pc.point_data["is_outlier"].astype(bool)
    assert out.sum() == 2000 and (lab[out] == -1).all() and (lab[~out] >= 0).all()
    p = pc.points.astype(np.float64)
    nt = _plane_normals(60.0)
    for k in (0, 1):
        d = p[lab == k] @ nt[k]
        assert abs(d.std() / 2.0 - 0.02) < 0.001 and abs(d.mean()) < 0.002
    # outliers fill the bounding box (enlarged by 10 % of its diagonal)
    q = p[out]
    assert q[:, 0].min() < -1.0 and q[:, 0].max() > 1.0 and np.abs(q).max() < 1.0 + 0.1 * np.sqrt(4 + 4 + 3) + 1e-6


@pytest.mark.parametrize("kwargs", [{"angle": 0.0}, {"angle": 95.0}, {"angle": float("nan")}, {"noise": -0.1},
                                    {"outliers": 1.0}, {"size": 0.0}, {"n": 0}])
def test_crossing_planes_rejects_bad_arguments(kwargs):
    args = {"n": 100} | kwargs
    with pytest.raises(DatasetError):
        crossing_planes_cloud(**args)


# ----------------------------------------------------------------------------- segmentation


def _truth_mapping(res, truth):
    """Surface id -> truth plane by majority (surfaces 0 and 1)."""
    s0 = int(np.bincount(truth[res.labels == 0] + 1, minlength=3)[1:].argmax())
    return {0: s0, 1: 1 - s0}


def _surface_vertices(res, s):
    on = res.member == s
    return res.projected[on]


def _edge_lengths(V, F):
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    return np.linalg.norm(V[e[:, 0]] - V[e[:, 1]], axis=1)


@pytest.mark.parametrize("noise, k", [(0.01, 16), (0.02, 64)])
def test_crossing_planes_with_noise_and_outliers_give_two_surfaces_and_flag_the_outliers(noise, k):
    angle = 60.0
    pc = crossing_planes_cloud(5000, seed=1, noise=noise, outliers=0.05, angle=angle)
    res = surface_patches_arrays(pc, k=k)
    p = pc.points.astype(np.float64)
    truth = pc.point_data["plane"]
    true_out = pc.point_data["is_outlier"].astype(bool)
    nt = _plane_normals(angle)
    sigma = noise * 2.0                                   # the side is 2
    plane_dist = np.abs(p @ nt.T)                         # distances to both (infinite) planes
    line_dist = np.hypot(p[:, 0], p[:, 2])                # distance to the intersection line (the y axis)

    assert res.n_surfaces == 2
    # outliers: nearly every flagged point is a true outlier; every outlier farther than 6 sigma from both
    # planes is found (closer ones are indistinguishable from the noise)
    precision = (res.outlier & true_out).sum() / res.outlier.sum()
    far = plane_dist.min(axis=1) > 6 * sigma
    recall_far = (res.outlier & true_out & far).sum() / (true_out & far).sum()
    assert precision >= 0.97, precision
    assert recall_far >= 0.95, recall_far
    assert np.array_equal(res.outlier, res.labels < 0)

    # labels against the truth plane: off the intersection line almost all agree
    to_truth = _truth_mapping(res, truth)
    mapped = np.where(res.labels >= 0, np.vectorize(lambda s: to_truth.get(s, -2))(res.labels), -1)
    on = truth >= 0
    assert (mapped[on] == truth[on]).mean() >= 0.93
    off_line = on & (line_dist > 0.2)
    assert (mapped[off_line] == truth[off_line]).mean() >= 0.99

    # points on both surfaces lie along the intersection line
    dual = (res.member >= 0).all(axis=1)
    assert dual.sum() > 50
    assert np.quantile(line_dist[dual], 0.95) < 3 * res.tau

    spacing_ = 2.0 / np.sqrt(2500)                        # sqrt(area / points) of one square
    for s in (0, 1):
        t = to_truth[s]
        # denoised vertices: closer to the true plane than the raw noise
        dv = np.abs(_surface_vertices(res, s) @ nt[t])
        assert np.median(dv) < 0.4 * sigma and np.quantile(dv, 0.99) < 2.5 * sigma
        # the surface continues through the line: triangles cross it (in the plane's own x direction)
        f = res.faces[res.face_surface == s]
        slot = np.where(res.member[:, 0] == s, 0, 1)
        P = res.projected[np.arange(len(p)), slot]
        ux = np.array([1.0, 0, 0]) if t == 0 else np.array([np.cos(np.radians(angle)), 0, np.sin(np.radians(angle))])
        fu = P[f] @ ux
        assert ((fu.min(axis=1) < 0) & (fu.max(axis=1) > 0)).sum() > 50
        assert (res.member[f] == s).any(axis=2).all()    # a surface's triangles use only its points
        # small triangles
        assert np.quantile(_edge_lengths(P, f), 0.99) < 3 * spacing_
        assert len(f) > 1.5 * 2500 * 0.8


def test_clean_crossing_planes_labels_agree_with_the_truth():
    pc = crossing_planes_cloud(8000, seed=4, angle=40.0)
    res = surface_patches_arrays(pc.points)
    truth = pc.point_data["plane"]
    assert res.n_surfaces == 2
    assert res.outlier.sum() <= 8
    to_truth = _truth_mapping(res, truth)
    mapped = np.array([to_truth.get(s, -1) for s in res.labels])
    assert (mapped == truth).mean() >= 0.995


@pytest.mark.parametrize("noise", [0.0, 0.003])
def test_sphere_is_one_closed_outward_surface_without_outliers(noise):
    pc = sphere_cloud(10_000, seed=2, noise=noise)
    res = surface_patches_arrays(pc)
    assert res.n_surfaces == 1
    assert res.outlier.sum() <= 10
    V = res.projected[:, 0]
    h = np.sqrt(4 * np.pi / 10_000)
    r = np.linalg.norm(V, axis=1)
    raw = np.abs(np.linalg.norm(pc.points.astype(np.float64), axis=1) - 1)
    assert np.abs(r - 1).max() < 0.25 * h + 3 * raw.max()
    if noise > 0:
        assert np.median(np.abs(r - 1)) < 0.5 * np.median(raw)     # denoised
    F = res.faces
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    _, cnt = np.unique(e, axis=0, return_counts=True)
    assert cnt.max() <= 2
    assert (cnt == 1).sum() < 0.01 * len(cnt)                      # nearly closed
    if noise == 0:                                                 # closed, genus 0
        assert (cnt == 1).sum() == 0 and len(np.unique(F)) - len(cnt) + len(F) == 2
    assert len(F) > 0.97 * (2 * 10_000 - 4)
    fn = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    assert ((fn * V[F].mean(axis=1)).sum(axis=1) > 0).mean() > 0.99  # outward


def test_box_comes_out_as_its_six_faces_with_edge_points_on_both():
    pc = box_cloud(12_000, seed=3)
    res = surface_patches_arrays(pc)
    face = pc.point_data["face"]
    assert res.n_surfaces == 6
    assert res.outlier.sum() <= 12
    seen = set()
    for s in range(6):
        counts = np.bincount(face[res.labels == s], minlength=6)
        assert counts.max() >= 0.97 * counts.sum()
        seen.add(int(counts.argmax()))
    assert seen == set(range(6))
    # points on two faces lie along an edge of the box (cube of side 2): within a spacing of it
    dual = (res.member >= 0).all(axis=1)
    q = np.abs(pc.points.astype(np.float64))
    edge_dist = np.sort(1.0 - q, axis=1)[:, 1]            # second-smallest distance to a face plane
    h = 0.5 * np.sqrt(24.0 / 12_000)                      # mean nearest-neighbour distance
    assert dual.sum() > 50 and edge_dist[dual].max() < h and np.median(edge_dist[dual]) < 0.3 * h


def test_min_patch_above_the_cloud_size_makes_every_point_an_outlier():
    pc = crossing_planes_cloud(2000, seed=0)
    res = surface_patches_arrays(pc, min_patch=3000)
    assert res.n_surfaces == 0 and res.outlier.all() and len(res.faces) == 0


def test_surface_patches_wrapper_gives_one_mesh_per_surface_and_labels_the_cloud():
    pc = crossing_planes_cloud(4000, seed=5, noise=0.005, outliers=0.03)
    meshes, cloud = surface_patches(pc)
    res = surface_patches_arrays(pc)
    assert len(meshes) == res.n_surfaces == 2
    assert np.array_equal(cloud.point_data["surface"], res.labels)
    assert np.array_equal(cloud.point_data["outlier"].astype(bool), res.outlier)
    assert "plane" in cloud.point_data                    # the input's attributes are kept
    for s, m in enumerate(meshes):
        assert isinstance(m, TriangleMesh)
        src = m.point_data["source_index"]
        assert ((res.member[src] == s).any(axis=1)).all()
        assert len(m.faces) == (res.face_surface == s).sum()
        assert np.allclose(np.linalg.norm(m.normals, axis=1), 1, atol=1e-5)


@pytest.mark.parametrize("noise", [0.0, 0.005])
def test_bunny_sampling_is_one_dominant_surface_and_noise_is_reduced(shared_data, noise):
    mesh = read(shared_data / "stanford-bunny.obj")
    pc = sample_surface(mesh, 30_000, seed=1, noise=noise)
    res = surface_patches_arrays(pc)
    sizes = np.bincount(res.labels[res.labels >= 0])
    assert sizes.max() >= 0.98 * len(res.labels)
    assert res.outlier.sum() <= 0.005 * len(res.labels)
    V0, F0 = mesh.points.astype(np.float64), mesh.faces
    h = spacing(pc.points.astype(np.float64))
    d, _, _ = point_mesh_distance(res.projected[res.member >= 0], V0, F0)
    if noise == 0:
        # clean: the projection onto the local planes moves points by a fraction of a spacing
        assert np.median(d) < 0.2 * h and np.quantile(d, 0.99) < 1.5 * h
    else:
        d0, _, _ = point_mesh_distance(pc.points.astype(np.float64), V0, F0)
        assert np.median(d) < 0.75 * np.median(d0) and np.quantile(d, 0.99) < np.quantile(d0, 0.99)


# ----------------------------------------------------------------------------- bad input, cancel


@pytest.mark.parametrize("kwargs", [{"k": 3}, {"k": 500}, {"angle": 0.0}, {"angle": 90.0}, {"angle": float("nan")},
                                    {"min_patch": 0}])
def test_surface_patches_rejects_bad_parameters(kwargs):
    pc = crossing_planes_cloud(1000, seed=0)
    with pytest.raises(DatasetError):
        surface_patches_arrays(pc, **kwargs)


def test_surface_patches_rejects_bad_points():
    p = np.random.default_rng(0).random((100, 3))
    p[7, 1] = np.nan
    with pytest.raises(DatasetError):
        surface_patches_arrays(p)
    with pytest.raises(DatasetError):
        surface_patches_arrays(np.zeros((10, 3)))         # fewer than k + 1 points
    with pytest.raises(DatasetError):
        surface_patches_arrays(np.zeros((100, 2)))
    with pytest.raises(DatasetError):
        surface_patches(np.zeros((100, 3)))               # not a dataset


def test_surface_patches_cancel_and_progress():
    pc = crossing_planes_cloud(20_000, seed=0, noise=0.002)
    token = CancelToken()
    seen = []

    def progress(f, msg):
        seen.append(f)
        if f > 0.3:
            token.cancel()

    with pytest.raises(Cancelled):
        surface_patches_arrays(pc, progress=progress, cancel=token)
    assert max(seen) < 0.6                                # stopped at the next report
    fr = []
    surface_patches_arrays(crossing_planes_cloud(3000, seed=0), progress=lambda f, m: fr.append(f))
    assert fr[-1] == 1.0 and all(b >= a for a, b in zip(fr, fr[1:]))


def test_auto_k_raises_the_neighbourhood_for_noisy_data_only():
    pc = crossing_planes_cloud(12_000, seed=6, noise=0.01, outliers=0.05)
    res = surface_patches_arrays(pc)                      # k = 16 neighbourhoods are ~3 noise levels wide
    assert res.k > 16 and res.n_surfaces == 2
    truth = pc.point_data["plane"]
    p = pc.points.astype(np.float64)
    to_truth = _truth_mapping(res, truth)
    mapped = np.array([to_truth.get(s, -1) for s in res.labels])
    off_line = (truth >= 0) & (np.hypot(p[:, 0], p[:, 2]) > 0.2)
    assert (mapped[off_line] == truth[off_line]).mean() >= 0.99
    assert surface_patches_arrays(crossing_planes_cloud(4000, seed=6, noise=0.002)).k == 16

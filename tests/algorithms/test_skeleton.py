"""Shrinking-ball medial point clouds on shapes whose medial axis is known analytically."""
from __future__ import annotations

import numpy as np
import pytest

from splatview.algorithms.core.datasets import DatasetError, PointCloud
from splatview.algorithms.core.progress import Cancelled, CancelToken
from splatview.algorithms.io import read, write
from splatview.algorithms.skeleton import medial
from splatview.algorithms.skeleton.medial import medial_arrays, oriented_cloud, simplify_indices, skeleton
from splatview.assets.surfaces import box_cloud, sphere_cloud, sphere_mesh, torus_cloud


def _capsule(n: int, a: float, h: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Area-uniform points and exact outward normals on a capsule: the cylinder of radius ``a`` around the
    z axis for |z| <= h, capped by two hemispheres."""
    rng = np.random.default_rng(seed)
    side, cap = 2 * np.pi * a * 2 * h, 4 * np.pi * a * a
    on_side = rng.random(n) < side / (side + cap)
    m = int(on_side.sum())
    phi = rng.random(m) * 2 * np.pi
    nrm_s = np.stack([np.cos(phi), np.sin(phi), np.zeros(m)], axis=1)
    pts_s = a * nrm_s + np.stack([np.zeros(m), np.zeros(m), rng.uniform(-h, h, m)], axis=1)
    g = rng.standard_normal((n - m, 3))
    nrm_c = g / np.linalg.norm(g, axis=1, keepdims=True)
    pts_c = a * nrm_c
    pts_c[:, 2] += np.where(nrm_c[:, 2] >= 0, h, -h)
    return np.vstack([pts_s, pts_c]), np.vstack([nrm_s, nrm_c])


def test_sphere_collapses_to_its_centre_with_its_radius():
    centre, r = np.array([1.0, -2.0, 0.5]), 1.5
    pc = sphere_cloud(3000, radius=r, center=centre, seed=1)
    res = medial_arrays(pc.points, pc.normals)
    assert len(res) > 0.9 * pc.n_points
    assert np.linalg.norm(res.centers - centre, axis=1).max() < 1e-3 * r
    assert np.abs(res.radius - r).max() < 1e-3 * r
    # each ball is tangent at its source sample: the sample lies on its boundary
    d = np.linalg.norm(np.asarray(pc.points, np.float64)[res.source] - res.centers, axis=1)
    assert np.abs(d - res.radius).max() < 1e-5
    assert (res.angle >= 10.0).all() and res.angle.max() <= 180.0


def test_capsule_centres_lie_on_the_axis_with_the_tube_radius():
    a, h = 0.4, 1.0
    p, n = _capsule(6000, a, h)
    res = medial_arrays(p, n)
    assert len(res) > 0.8 * len(p)
    c = res.centers
    assert np.hypot(c[:, 0], c[:, 1]).max() < 0.02 * a
    assert np.abs(c[:, 2]).max() < h + 0.02 * a
    assert np.abs(res.radius - a).max() < 0.02 * a


def test_box_centres_lie_on_its_medial_planes():
    half = np.array([1.0, 1.5, 2.0])
    pc = box_cloud(8000, size=2 * half, seed=2)
    res = medial_arrays(pc.points, pc.normals)
    assert len(res) > 0.8 * pc.n_points
    c = res.centers
    assert (np.abs(c) <= half + 1e-9).all()
    # distances to the six faces; a medial point is nearest to two of them at once, at its ball's radius.
    # Between samples a ball can reach past a face: by up to about the sample spacing, near the edges
    area = 8 * (half[0] * half[1] + half[0] * half[2] + half[1] * half[2])
    spacing = np.sqrt(area / pc.n_points)
    d = np.sort(np.hstack([half - c, half + c]), axis=1)
    off = d[:, 1] - d[:, 0]
    assert np.median(off) < 0.05 * spacing
    assert np.percentile(off, 90) < 0.25 * spacing
    assert off.max() < 1.5 * spacing
    assert np.percentile(np.abs(res.radius - d[:, 0]), 90) < 0.25 * spacing


def test_outer_skeleton_of_a_sphere_is_empty():
    pc = sphere_cloud(2000, seed=3)
    assert len(medial_arrays(pc.points, pc.normals, outer=True)) == 0


def test_outer_skeleton_of_a_torus_lies_on_its_axis():
    big, small = 1.0, 0.35
    pc = torus_cloud(6000, major_radius=big, minor_radius=small, seed=4)
    res = medial_arrays(pc.points, pc.normals, outer=True)
    assert len(res) > 0.1 * pc.n_points           # the hole's side
    c = res.centers
    assert np.percentile(np.hypot(c[:, 0], c[:, 1]), 99) < 0.02
    # the distance from an axis point (0, 0, z) to the torus is sqrt(R^2 + z^2) - r
    expect = np.sqrt(big * big + c[:, 2] ** 2) - small
    assert np.percentile(np.abs(res.radius - expect), 99) < 0.01
    # inner balls of the same torus sit on its core circle with the tube radius
    inner = medial_arrays(pc.points, pc.normals)
    ci = inner.centers
    assert np.percentile(np.abs(np.hypot(ci[:, 0], ci[:, 1]) - big), 99) < 0.01
    assert np.percentile(np.abs(inner.radius - small), 99) < 0.01


def test_union_of_spheres_reproduces_the_sampled_surface():
    pc = torus_cloud(5000, seed=5)
    x = np.asarray(pc.points, np.float64)
    res = medial_arrays(x, pc.normals)
    # signed distance of every sample to the union of the balls, brute force
    gap = np.full(len(x), np.inf)
    for lo in range(0, len(res), 500):
        c, r = res.centers[lo:lo + 500], res.radius[lo:lo + 500]
        gap = np.minimum(gap, (np.linalg.norm(x[:, None, :] - c[None], axis=2) - r[None]).min(axis=1))
    assert np.abs(gap).max() < 0.01 * 0.35         # on some ball's boundary, deep inside none


def test_stability_guard_drops_the_balls_of_a_noisy_flat_patch():
    rng = np.random.default_rng(6)
    # sample spacing about 0.016; noise 2e-4 lets balls through neighbouring samples only at tiny angles
    p = np.column_stack([rng.random((4000, 2)), 2e-4 * rng.standard_normal(4000)])
    n = np.tile([0.0, 0.0, 1.0], (4000, 1))
    loose = medial_arrays(p, n, min_angle=0.0)
    guarded = medial_arrays(p, n, min_angle=10.0)
    assert len(loose) > 0.5 * len(p)
    assert len(guarded) < 0.05 * len(p)
    assert (guarded.angle >= 10.0).all()


def test_simplification_keeps_the_most_important_fraction():
    pc = box_cloud(4000, seed=7)
    res = medial_arrays(pc.points, pc.normals)
    rows = simplify_indices(res, 0.1)
    assert len(rows) == round(0.1 * len(res))
    assert (np.diff(rows) > 0).all()
    dropped = np.setdiff1d(np.arange(len(res)), rows)
    assert res.importance[rows].min() >= res.importance[dropped].max()
    # importance is the chord between the two samples the ball touches
    pts = np.asarray(pc.points, np.float64)
    chord = np.linalg.norm(pts[res.source] - pts[res.partner], axis=1)
    assert np.allclose(res.importance, chord)
    assert len(simplify_indices(res, 1.0)) == len(res)


def test_skeleton_of_a_mesh_is_a_point_cloud_of_spheres():
    mesh = sphere_mesh(3, radius=2.0)
    p, n = oriented_cloud(mesh)
    assert len(p) == mesh.n_points
    assert np.abs(np.einsum("ij,ij->i", n, p / np.linalg.norm(p, axis=1, keepdims=True)) - 1).max() < 1e-3
    skel = skeleton(mesh)
    assert skel.n_points > 0.9 * mesh.n_points
    # area-weighted vertex normals of an icosphere are nearly radial: big balls near the centre, inside it
    off = np.linalg.norm(skel.points.astype(np.float64), axis=1)
    assert np.median(off) < 0.05 * 2.0 and off.max() < 0.12 * 2.0
    assert (skel.radii + off <= 2.0 * (1 + 1e-3)).all()
    assert np.median(skel.radii) > 0.95 * 2.0 and skel.radii.min() > 0.85 * 2.0
    assert set(skel.point_data) >= {"source", "angle", "importance"}
    src = skel.point_data["source"]
    d = np.linalg.norm(mesh.points[src].astype(np.float64) - skel.points, axis=1)
    assert np.abs(d - skel.radii).max() < 1e-3
    few = skeleton(mesh, keep=0.1)
    assert few.n_points == round(0.1 * skel.n_points)


def test_skeleton_written_to_ply_reads_back_with_its_radii(tmp_path):
    skel = skeleton(sphere_mesh(2, radius=2.0))
    write(tmp_path / "s.ply", skel)
    back = read(tmp_path / "s.ply")
    assert np.array_equal(back.radii, skel.radii)
    assert np.array_equal(back.points, skel.points)
    assert np.array_equal(back.point_data["source"], skel.point_data["source"])


def test_skeleton_carries_the_colors_of_the_source_samples():
    pc = sphere_cloud(1000, seed=8)
    colors = np.random.default_rng(8).integers(0, 256, (1000, 3)).astype(np.uint8)
    cloud = PointCloud(pc.points, normals=pc.normals, colors=colors)
    skel = skeleton(cloud)
    assert np.array_equal(skel.colors, colors[skel.point_data["source"]])


def test_progress_and_cancel():
    pc = sphere_cloud(1000, seed=9)
    seen = []
    medial_arrays(pc.points, pc.normals, progress=lambda f, m: seen.append(f))
    assert seen and seen[-1] == 1.0 and all(0.0 <= f <= 1.0 for f in seen)
    token = CancelToken()
    token.cancel()
    with pytest.raises(Cancelled):
        medial_arrays(pc.points, pc.normals, cancel=token)


def test_bad_input():
    pc = sphere_cloud(100, seed=10)
    p, n = np.asarray(pc.points, np.float64), np.asarray(pc.normals, np.float64)
    with pytest.raises(DatasetError, match="estimate them first"):
        skeleton(PointCloud(pc.points))
    bad = p.copy()
    bad[3, 1] = np.nan
    with pytest.raises(DatasetError, match="non-finite"):
        medial_arrays(bad, n)
    zero = n.copy()
    zero[5] = 0.0
    with pytest.raises(DatasetError, match="zero"):
        medial_arrays(p, zero)
    with pytest.raises(DatasetError, match="non-finite"):
        medial_arrays(p, np.where(np.arange(100)[:, None] == 7, np.inf, n))
    with pytest.raises(DatasetError, match="at least 4"):
        medial_arrays(p[:3], n[:3])
    with pytest.raises(DatasetError, match="shape"):
        medial_arrays(p, n[:50])
    for angle in (-1.0, 180.0, np.nan):
        with pytest.raises(DatasetError, match="min_angle"):
            medial_arrays(p, n, min_angle=angle)
    res = medial_arrays(p, n)
    for keep in (0.0, 1.5, -0.1):
        with pytest.raises(DatasetError, match="keep"):
            simplify_indices(res, keep)
    with pytest.raises(DatasetError, match="keep"):
        skeleton(pc, keep=0.0)
    with pytest.raises(DatasetError, match="expected"):
        skeleton(p)


def test_coarse_level_start_finds_the_same_balls(monkeypatch):
    pc = torus_cloud(6000, seed=11)
    direct = medial_arrays(pc.points, pc.normals)           # every ball starts at the bound
    monkeypatch.setattr(medial, "_COARSEST", 200)            # now from guesses of coarser levels
    leveled = medial_arrays(pc.points, pc.normals)
    common, ia, ib = np.intersect1d(direct.source, leveled.source, return_indices=True)
    assert len(common) > 0.98 * len(direct)
    assert np.mean(np.abs(direct.radius[ia] - leveled.radius[ib]) < 1e-6) > 0.97
    assert np.abs(leveled.radius - 0.35).max() < 0.01

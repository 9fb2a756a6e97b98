"""Procedural assets: analytic clouds lie on their surfaces with analytic normals and area-uniform density;
meshes are closed and outward; the head phantom has the Shepp–Logan ellipsoids."""
from __future__ import annotations

import time

import numpy as np
import pytest
from scipy import stats

from splatview.algorithms.core.datasets import DatasetError, ImageData, PointCloud, TriangleMesh
from splatview.algorithms.points.sampling import sample_surface
from splatview.assets import (
    box_cloud,
    box_mesh,
    demo_scene,
    head_phantom,
    knot_cloud,
    sphere_cloud,
    sphere_mesh,
    torus_cloud,
    torus_mesh,
)

P_MIN = 1e-4  # chi-square p-value floor (fixed seeds)


def chi2_ok(counts, expected_frac):
    counts = np.asarray(counts, float)
    exp = np.asarray(expected_frac, float) * counts.sum()
    chi2 = ((counts - exp) ** 2 / exp).sum()
    return chi2 < stats.chi2.ppf(1 - P_MIN, len(counts) - 1), chi2


# ----------------------------------------------------------------------------- sphere


def test_sphere_on_surface_normals_and_equal_area_bands():
    c, r, n = np.array([1.0, -2.0, 0.5]), 2.0, 200_000
    pc = sphere_cloud(n, radius=r, center=c, seed=1)
    assert isinstance(pc, PointCloud) and pc.n_points == n
    d = pc.points.astype(np.float64) - c
    assert np.abs(np.linalg.norm(d, axis=1) - r).max() < 1e-5
    assert np.abs(pc.normals - d / r).max() < 1e-5
    assert np.allclose(np.linalg.norm(pc.normals, axis=1), 1, atol=1e-6)
    # Archimedes: equal-height z bands have equal area; equal longitude sectors too
    ok, chi2 = chi2_ok(np.histogram(d[:, 2], bins=20, range=(-r, r))[0], np.full(20, 1 / 20))
    assert ok, chi2
    counts = np.histogram(np.arctan2(d[:, 1], d[:, 0]), bins=16, range=(-np.pi, np.pi))[0]
    ok, chi2 = chi2_ok(counts, np.full(16, 1 / 16))
    assert ok, chi2


def test_sphere_nonuniform_density_follows_height():
    a, n = 3.0, 200_000
    pc = sphere_cloud(n, seed=2, nonuniform=a)
    z = pc.points[:, 2].astype(np.float64)
    edges = np.linspace(-1, 1, 11)
    h0, h1 = (edges[:-1] + 1) / 2, (edges[1:] + 1) / 2
    w = (h1 - h0) + a * (h1**2 - h0**2) / 2  # integral of 1 + a h over each band (area uniform in z)
    ok, chi2 = chi2_ok(np.histogram(z, bins=edges)[0], w / w.sum())
    assert ok, chi2
    top = (z > 0).mean()
    assert abs(top - (1 + 0.75 * a) / (2 + a)) < 0.005


def test_sphere_noise_std_and_outliers():
    n, noise = 100_000, 0.005
    pc = sphere_cloud(n, radius=1.0, seed=3, noise=noise)
    dr = np.linalg.norm(pc.points.astype(np.float64), axis=1) - 1.0
    want = noise * 2 * np.sqrt(3)  # bounding-box diagonal of the unit sphere
    assert abs(dr.std() - want) / want < 0.02
    f = 0.05
    pc = sphere_cloud(n, seed=4, outliers=f)
    mask = pc.point_data["outlier"].astype(bool)
    assert mask.mean() == pytest.approx(f, abs=1 / n)
    dr = np.abs(np.linalg.norm(pc.points.astype(np.float64), axis=1) - 1.0)
    assert dr[~mask].max() < 1e-5
    # uniform in the box [-1.1*sqrt(3)... ]: expected fraction within 1e-3 of the sphere is ~ 4*pi*2e-3/V tiny
    assert (dr[mask] > 1e-3).mean() > 0.99
    lim = 1 + 0.1 * 2 * np.sqrt(3)
    assert np.abs(pc.points[mask]).max() <= lim + 1e-5


# ----------------------------------------------------------------------------- torus


def test_torus_surface_normals_and_area_element():
    R, r, n = 2.0, 0.7, 200_000
    pc = torus_cloud(n, major_radius=R, minor_radius=r, seed=5)
    p = pc.points.astype(np.float64)
    rho = np.hypot(p[:, 0], p[:, 1])
    assert np.abs(np.hypot(rho - R, p[:, 2]) - r).max() < 1e-5
    ring = np.c_[p[:, 0] / rho * R, p[:, 1] / rho * R, np.zeros(n)]
    assert np.abs(pc.normals - (p - ring) / r).max() < 1e-5
    # tube angle from the position; band [v1, v2] has area fraction (R dv + r (sin v2 - sin v1)) / (2 pi R)
    v = np.arctan2(p[:, 2], rho - R)
    e = np.linspace(-np.pi, np.pi, 25)
    frac = (R * np.diff(e) + r * np.diff(np.sin(e))) / (2 * np.pi * R)
    ok, chi2 = chi2_ok(np.histogram(v, bins=e)[0], frac)
    assert ok, chi2
    # the outer half (rho > R) holds (pi R + 2 r) / (2 pi R) of the area
    assert abs((rho > R).mean() - (np.pi * R + 2 * r) / (2 * np.pi * R)) < 5 * np.sqrt(0.25 / n)
    counts = np.histogram(np.arctan2(p[:, 1], p[:, 0]), bins=12, range=(-np.pi, np.pi))[0]
    ok, chi2 = chi2_ok(counts, np.full(12, 1 / 12))
    assert ok, chi2


def test_torus_errors():
    with pytest.raises(DatasetError, match="minor_radius"):
        torus_cloud(10, major_radius=1, minor_radius=1.5)
    with pytest.raises(DatasetError, match="nonuniform"):
        torus_cloud(10, nonuniform=-1)


# ----------------------------------------------------------------------------- knot


def _trefoil(t):  # the curve written out independently of assets.surfaces
    return np.stack([np.sin(t) + 2 * np.sin(2 * t), np.cos(t) - 2 * np.cos(2 * t), -np.sin(3 * t)], -1)


def _trefoil_d(t):
    return np.stack([np.cos(t) + 4 * np.cos(2 * t), -np.sin(t) + 4 * np.sin(2 * t), -3 * np.cos(3 * t)], -1)


def _trefoil_dd(t):
    return np.stack([-np.sin(t) - 8 * np.sin(2 * t), -np.cos(t) + 8 * np.cos(2 * t), 9 * np.sin(3 * t)], -1)


def _closest_t(p):
    from scipy.spatial import cKDTree
    tg = np.linspace(0, 2 * np.pi, 20000, endpoint=False)
    _, idx = cKDTree(_trefoil(tg)).query(p)
    t = tg[idx]
    for _ in range(6):  # Newton on g(t) = (c(t) - p) . c'(t)
        c, d1, d2 = _trefoil(t), _trefoil_d(t), _trefoil_dd(t)
        g = ((c - p) * d1).sum(1)
        dg = (d1 * d1).sum(1) + ((c - p) * d2).sum(1)
        t = t - g / dg
    return np.mod(t, 2 * np.pi)


def test_knot_tube_surface_normals_and_arclength_density():
    rho, n = 0.3, 60_000
    pc = knot_cloud(n, scale=1.0, tube_radius=rho, seed=6)
    p = pc.points.astype(np.float64)
    t = _closest_t(p)
    off = p - _trefoil(t)
    assert np.abs(np.linalg.norm(off, axis=1) - rho).max() < 1e-5
    assert np.abs(pc.normals - off / rho).max() < 1e-5
    # integrating the area element over the tube angle leaves 2 pi rho |c'(t)|: counts per t bin follow arc length
    e = np.linspace(0, 2 * np.pi, 31)
    tf = np.linspace(0, 2 * np.pi, 30001)
    s = np.linalg.norm(_trefoil_d(tf), axis=1)
    cum = np.concatenate([[0], np.cumsum((s[1:] + s[:-1]) / 2 * np.diff(tf))])
    arc = np.diff(np.interp(e, tf, cum))
    ok, chi2 = chi2_ok(np.histogram(t, bins=e)[0], arc / arc.sum())
    assert ok, chi2
    # the side facing the centre of curvature is smaller: fraction (pi S - 2 rho K) / (2 pi S),
    # S = int |c'| dt, K = int kappa |c'| dt
    d1, d2 = _trefoil_d(tf), _trefoil_dd(tf)
    kap = np.linalg.norm(np.cross(d1, d2), axis=1) / s**3
    S, K = np.trapezoid(s, tf), np.trapezoid(kap * s, tf)
    tt = t
    d1t, d2t = _trefoil_d(tt), _trefoil_dd(tt)
    T = d1t / np.linalg.norm(d1t, axis=1, keepdims=True)
    Nf = d2t - (d2t * T).sum(1, keepdims=True) * T
    inner = ((off * Nf).sum(1) > 0).mean()
    assert abs(inner - (np.pi * S - 2 * rho * K) / (2 * np.pi * S)) < 5 * np.sqrt(0.25 / n)


def test_knot_rejects_self_intersecting_tube():
    with pytest.raises(DatasetError, match="tube_radius"):
        knot_cloud(10, tube_radius=0.9)


# ----------------------------------------------------------------------------- box


def test_box_faces_normals_and_uniformity():
    size, c, n = np.array([2.0, 1.0, 0.5]), np.array([0.5, 0.0, -1.0]), 120_000
    pc = box_cloud(n, size=size, center=c, seed=7)
    q = (pc.points.astype(np.float64) - c) / (size / 2)
    assert np.abs(np.abs(q).max(axis=1) - 1).max() < 1e-6
    axis = np.abs(q).argmax(axis=1)
    want = np.zeros((n, 3))
    want[np.arange(n), axis] = np.sign(q[np.arange(n), axis])
    assert np.array_equal(pc.normals, want)
    face = axis * 2 + (q[np.arange(n), axis] > 0)
    areas = np.array([size[1] * size[2]] * 2 + [size[0] * size[2]] * 2 + [size[0] * size[1]] * 2)
    ok, chi2 = chi2_ok(np.bincount(face, minlength=6), areas / areas.sum())
    assert ok, chi2
    top = face == 5  # uniform on the +z face: 4x4 grid
    cnt = np.histogram2d(q[top, 0], q[top, 1], bins=4, range=[[-1, 1], [-1, 1]])[0].ravel()
    ok, chi2 = chi2_ok(cnt, np.full(16, 1 / 16))
    assert ok, chi2


# ----------------------------------------------------------------------------- meshes


def _edges_manifold(m: TriangleMesh) -> tuple[int, bool]:
    f = m.faces
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, cnt = np.unique(e, axis=0, return_counts=True)
    return len(cnt), bool((cnt == 2).all())


def _outward(m: TriangleMesh, center) -> bool:
    fn = m.face_normals()
    cen = m.points[m.faces].mean(axis=1) - center
    return bool((np.einsum("ij,ij->i", fn, cen) > 0).all())


@pytest.mark.parametrize("k", [0, 1, 3])
def test_icosphere(k):
    m = sphere_mesh(k, radius=1.5, center=(1, 1, 1))
    assert m.n_faces == 20 * 4**k
    assert np.abs(np.linalg.norm(m.points - 1.0, axis=1) - 1.5).max() < 1e-5
    ne, closed = _edges_manifold(m)
    assert closed and m.n_points - ne + m.n_faces == 2
    assert _outward(m, np.ones(3))


def test_icosphere_area_converges():
    m = sphere_mesh(4)
    assert abs(m.face_areas().sum() / (4 * np.pi) - 1) < 0.01


def test_torus_and_box_meshes():
    t = torus_mesh(2.0, 0.5, 48, 24)
    ne, closed = _edges_manifold(t)
    assert closed and t.n_points - ne + t.n_faces == 0
    # outward: normal points away from the tube's centre circle
    fn = t.face_normals()
    cen = t.points[t.faces].mean(1).astype(np.float64)
    ring = cen.copy()
    ring[:, 2] = 0
    ring[:, :2] *= 2.0 / np.linalg.norm(ring[:, :2], axis=1, keepdims=True)
    assert (np.einsum("ij,ij->i", fn, cen - ring) > 0).all()
    b = box_mesh((2, 3, 4), center=(0, 0, 1))
    assert b.n_points == 24 and b.n_faces == 12
    assert abs(b.face_areas().sum() - 2 * (6 + 8 + 12)) < 1e-5
    assert _outward(b, np.array([0, 0, 1.0]))
    # sampling the box mesh gives points on the box with the face's axis normal
    pc = sample_surface(b, 20_000, seed=0)
    q = (pc.points - [0, 0, 1]) / [1, 1.5, 2]
    assert np.abs(np.abs(q).max(axis=1) - 1).max() < 1e-5
    ax = np.abs(q).argmax(axis=1)
    assert np.allclose(np.abs(pc.normals[np.arange(len(ax)), ax]), 1)


# ----------------------------------------------------------------------------- phantom


def _voxel(img: ImageData, p_norm):
    """Index of the voxel nearest a point given in Shepp–Logan normalized units (head y half-axis 0.92 = 100 mm)."""
    mm = np.asarray(p_norm) * (100.0 / 0.92)
    return tuple(np.rint((mm - img.origin) / img.spacing).astype(int))


def test_head_phantom_shape_range_and_size():
    img = head_phantom(128)
    d = img.point_data["density"]
    assert img.dims == (128, 128, 128) and d.shape == (128, 128, 128) and d.dtype == np.float32
    assert d.min() == 0 and 1500 <= d.max() <= 3000
    assert d[0, 0, 0] == 0 and d[-1, -1, -1] == 0
    # the head's y extent (longest axis) is ~200 mm, centred on the origin
    ys = img.axis_coords(1)[np.flatnonzero(d.any(axis=(0, 2)))]
    assert abs((ys[-1] - ys[0]) - 200) < 2 * img.spacing[1] + 1e-6
    assert abs(ys[-1] + ys[0]) < 2 * img.spacing[1]
    assert np.allclose(img.bounds.mean(axis=0), 0)


@pytest.mark.parametrize("point, value", [
    ((0.0, 0.0, 0.0), 1000.0),        # brain: skull 2000 - 1000
    ((0.0, 0.0, 0.795), 2000.0),      # inside the skull shell, above the brain (brain top at 0.78)
    ((0.0, 0.0, 0.9), 0.0),           # air above the head (head top at 0.81)
    ((0.22, 0.0, 0.0), 800.0),        # centre of a ventricle: 2000 - 1000 - 200
    ((-0.22, 0.0, 0.0), 800.0),
    ((0.0, 0.1, 0.25), 1300.0),       # small ellipsoid: 2000 - 1000 + 300
    ((0.0, 0.35, -0.15), 1300.0),     # the large central ellipsoid
    ((0.0, -0.606, 0.0), 1300.0),
])
def test_head_phantom_ellipsoid_values(point, value):
    img = head_phantom(128)
    assert img.point_data["density"][_voxel(img, point)] == value


def test_head_phantom_errors():
    with pytest.raises(DatasetError):
        head_phantom(1)


# ----------------------------------------------------------------------------- demo


def test_demo_scene_quick_and_complete():
    t0 = time.perf_counter()
    layers = demo_scene()
    dt = time.perf_counter() - t0
    assert dt < 5.0  # ~0.3 s alone; generous for a shared machine
    names = [n for n, _ in layers]
    assert len(set(names)) == len(names) >= 3
    kinds = {type(ds) for _, ds in layers}
    assert PointCloud in kinds and ImageData in kinds
    torus = dict(layers)["torus"]
    assert torus.n_points >= 100_000 and torus.colors is not None and torus.normals is not None

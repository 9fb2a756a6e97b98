"""Scattered-data interpolation: exactness at the sites and for affine data, nearest against brute force,
NaN outside the hull, convergence order under refinement, Sibson coordinates, the sparse Wendland system,
the image and height-field wrappers, bad input, and a real range scan."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull, Voronoi, cKDTree

from splatview.algorithms.core.datasets import DatasetError, ImageData, PointCloud
from splatview.algorithms.core.progress import Cancelled, CancelToken
from splatview.algorithms.io import read, write
from splatview.algorithms.triangulate import interpolate as interp
from splatview.algorithms.triangulate.interpolate import (
    height_field,
    interpolate,
    interpolate_to_image,
    natural_coordinates,
)

RBF_KERNELS = ("thin_plate", "gaussian", "wendland")
ALL = [("linear", None), ("nearest", None), ("natural", None)] + [("rbf", k) for k in RBF_KERNELS]


def _run(sites, values, queries, method, kernel, **kw):
    return interpolate(sites, values, queries, method=method, kernel=kernel or "thin_plate", **kw)


def _smooth(p):
    return np.sin(3 * p[:, 0]) * np.cos(2 * p[:, 1])


def _jittered_grid(n, rng, jitter=0.3):
    h = 1.0 / (n - 1)
    g = np.stack(np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="ij"), -1).reshape(-1, 2)
    inner = ((g > 0) & (g < 1)).all(axis=1)
    g[inner] += rng.uniform(-jitter * h, jitter * h, (int(inner.sum()), 2))
    return g, h


def _inside_hull(sites, q):
    hull = ConvexHull(sites)
    return (hull.equations[:, :2] @ q.T + hull.equations[:, 2:3] <= 1e-12).all(axis=0)


@pytest.fixture(scope="module")
def cloud():
    rng = np.random.default_rng(1)
    return rng.random((400, 2)), rng


@pytest.mark.parametrize("method,kernel", ALL)
def test_every_method_is_exact_at_the_sites(cloud, method, kernel):
    sites, _ = cloud
    v = _smooth(sites) + 0.3 * sites[:, 0] ** 2
    got = _run(sites, v, sites, method, kernel)
    assert np.abs(got - v).max() < 1e-9


@pytest.mark.parametrize("method,kernel", [("linear", None), ("natural", None)] + [("rbf", k) for k in RBF_KERNELS])
def test_affine_data_is_reproduced(cloud, method, kernel):
    sites, rng = cloud
    f = lambda p: 0.7 - 1.3 * p[:, 0] + 2.1 * p[:, 1]
    q = rng.uniform(-0.1, 1.1, (3000, 2))
    got = _run(sites, f(sites), q, method, kernel)
    ok = np.isfinite(got)
    if method in ("linear", "natural"):
        np.testing.assert_array_equal(ok, _inside_hull(sites, q))
    else:
        assert ok.all()
    assert np.abs(got[ok] - f(q[ok])).max() < 1e-9


def test_linear_3d_reproduces_affine_data_and_is_nan_outside():
    rng = np.random.default_rng(2)
    sites = rng.random((300, 3))
    f = lambda p: 1.0 + p @ np.array([0.5, -2.0, 3.0])
    q = rng.uniform(-0.2, 1.2, (2000, 3))
    got = interpolate(sites, f(sites), q, method="linear")
    hull = ConvexHull(sites)
    inside = (hull.equations[:, :3] @ q.T + hull.equations[:, 3:4] <= 1e-12).all(axis=0)
    np.testing.assert_array_equal(np.isfinite(got), inside)
    assert np.abs(got[inside] - f(q[inside])).max() < 1e-9
    assert np.abs(interpolate(sites, f(sites), sites, method="linear") - f(sites)).max() < 1e-12


def test_vector_values_keep_their_components(cloud):
    sites, rng = cloud
    v = np.column_stack([sites[:, 0], 2 * sites[:, 1], np.ones(len(sites))])
    q = rng.uniform(0.3, 0.7, (50, 2))
    for method in ("linear", "natural", "nearest"):
        got = interpolate(sites, v, q, method=method)
        assert got.shape == (50, 3)
        np.testing.assert_allclose(got[:, 2], 1.0)
    np.testing.assert_allclose(interpolate(sites, v, q, method="natural")[:, :2], q * [1, 2], atol=1e-12)


def test_nearest_equals_brute_force_including_ties():
    rng = np.random.default_rng(3)
    sites = rng.random((300, 3))
    q = rng.random((2000, 3))
    v = np.arange(300, dtype=float)
    truth = ((q[:, None, :] - sites[None]) ** 2).sum(axis=2).argmin(axis=1)
    np.testing.assert_array_equal(interpolate(sites, v, q, method="nearest"), v[truth])
    # a lattice and queries at cell centres and edge midpoints: 4-way and 2-way ties go to the lower index
    g = np.stack(np.meshgrid(np.arange(6.0), np.arange(6.0), indexing="ij"), -1).reshape(-1, 2)
    perm = rng.permutation(len(g))
    g = g[perm]
    low = g[(g < 5).all(axis=1)]
    qs = np.concatenate([low + 0.5, low + [0.5, 0.0]])
    d2 = ((qs[:, None, :] - g[None]) ** 2).sum(axis=2)
    truth = np.array([np.flatnonzero(row == row.min()).min() for row in d2])
    assert (np.sort(d2, axis=1)[:, 1] == d2.min(axis=1)).all()      # every query really is a tie
    np.testing.assert_array_equal(interpolate(g, np.arange(36.0), qs, method="nearest"), truth)


def _rms_slope(method, kernel=None, ns=(9, 17, 33, 65)):
    rng = np.random.default_rng(4)
    q = rng.uniform(0.1, 0.9, (4000, 2))
    hs, errs = [], []
    for n in ns:
        sites, h = _jittered_grid(n, rng)
        got = _run(sites, _smooth(sites), q, method, kernel)
        errs.append(np.sqrt(np.mean((got - _smooth(q)) ** 2)))
        hs.append(h)
    return np.polyfit(np.log(hs), np.log(errs), 1)[0], errs


@pytest.mark.parametrize("method", ["linear", "natural"])
def test_linear_and_natural_converge_at_second_order(method):
    slope, errs = _rms_slope(method)
    assert np.all(np.diff(errs) < 0)
    assert slope > 1.6, (slope, errs)


def test_nearest_converges_at_first_order():
    slope, errs = _rms_slope("nearest")
    assert np.all(np.diff(errs) < 0)
    assert 0.8 < slope < 1.5, (slope, errs)


@pytest.mark.parametrize("kernel", ["thin_plate", "wendland"])
def test_thin_plate_and_multilevel_wendland_converge(kernel):
    slope, errs = _rms_slope("rbf", kernel, ns=(9, 17, 33) if kernel == "thin_plate" else (9, 17, 33, 65))
    assert np.all(np.diff(errs) < 0)
    assert slope > 1.6, (slope, errs)


def test_natural_coordinates_are_a_partition_of_unity_with_linear_precision(cloud):
    sites, rng = cloud
    q = rng.uniform(-0.05, 1.05, (3000, 2))
    offsets, idx, w = natural_coordinates(sites, q)
    n = np.diff(offsets)
    inside = _inside_hull(sites, q)
    np.testing.assert_array_equal(n > 0, inside)
    assert (n[inside] >= 2).all()
    assert w.min() >= -1e-12
    seg = np.repeat(np.arange(len(q)), n)
    np.testing.assert_allclose(np.bincount(seg, w, len(q))[inside], 1.0, atol=1e-12)
    recon = np.stack([np.bincount(seg, w * sites[idx, a], len(q)) for a in range(2)], 1)
    np.testing.assert_allclose(recon[inside], q[inside], atol=1e-10)
    # the query lies in the Voronoi cell of its nearest site, so that site is always a natural neighbour
    nearest = cKDTree(sites).query(q[inside])[1]
    owners = [set(idx[offsets[i]:offsets[i + 1]]) for i in np.flatnonzero(inside)]
    assert all(int(nn) in o for nn, o in zip(nearest, owners))


def test_natural_coordinates_on_sites_edges_and_lattices():
    g = np.stack(np.meshgrid(np.arange(5.0), np.arange(5.0), indexing="ij"), -1).reshape(-1, 2)
    # queries on sites, on lattice edges (the Delaunay edges of a lattice are ambiguous), cell centres
    q = np.array([[1.0, 1.0], [1.5, 1.0], [2.0, 2.5], [1.5, 1.5], [0.0, 2.5], [4.0, 4.0], [2.3, 1.7]])
    offsets, idx, w = natural_coordinates(g, q)
    seg = np.repeat(np.arange(len(q)), np.diff(offsets))
    assert w.min() >= -1e-12
    np.testing.assert_allclose(np.bincount(seg, w), 1.0, atol=1e-12)
    recon = np.stack([np.bincount(seg, w * g[idx, a]) for a in range(2)], 1)
    np.testing.assert_allclose(recon, q, atol=1e-10)
    assert list(idx[offsets[0]:offsets[1]]) == [6] and w[offsets[0]] == 1.0
    # by symmetry, the centre of a lattice cell takes a quarter of each corner
    c = w[offsets[3]:offsets[4]]
    np.testing.assert_allclose(np.sort(c), 0.25, atol=1e-12)
    # a query on the hull edge x = 0 interpolates between the two edge sites
    k = slice(offsets[4], offsets[5])
    nz = w[k] > 0
    np.testing.assert_allclose(np.sort(g[idx[k][nz]], axis=0), [[0, 2], [0, 3]])


def test_natural_is_continuous_across_triangle_edges(cloud):
    # C0 (indeed C1) away from the sites: nearby queries have nearby values, unlike a wrong stolen-area sum
    sites, rng = cloud
    v = _smooth(sites)
    q = rng.uniform(0.2, 0.8, (500, 2))
    d = rng.normal(size=(500, 2))
    d /= np.linalg.norm(d, axis=1)[:, None]
    a = interpolate(sites, v, q, method="natural")
    b = interpolate(sites, v, q + 1e-7 * d, method="natural")
    assert np.abs(a - b).max() < 1e-5


def test_outside_the_hull_is_nan_for_linear_and_natural(cloud):
    sites, _ = cloud
    far = np.array([[-1.0, 0.5], [2.0, 2.0], [0.5, 5.0]])
    for method in ("linear", "natural"):
        assert np.isnan(interpolate(sites, sites[:, 0], far, method=method)).all()
    for method, kernel in [("nearest", None), ("rbf", "thin_plate")]:
        assert np.isfinite(_run(sites, sites[:, 0], far, method, kernel)).all()


def test_wendland_matrix_is_sparse_and_matches_a_dense_solve(monkeypatch):
    rng = np.random.default_rng(5)
    sites = rng.random((600, 2))
    v = _smooth(sites)
    rho = 0.12
    tree = cKDTree(sites)
    sd = tree.sparse_distance_matrix(tree, rho, output_type="ndarray")
    nnz = len(sd)
    assert nnz < 0.1 * 600 ** 2 and nnz <= 600 * (np.pi * (rho * 1.5) ** 2 * 600 + 1)
    q = rng.random((500, 2))
    got = interpolate(sites, v, q, method="rbf", kernel="wendland", support=rho)
    # independent dense solve of [[Phi, P], [P^T, 0]] with the C2 Wendland function
    r = np.linalg.norm(sites[:, None] - sites[None], axis=2)
    phi = lambda r: np.clip(1 - r / rho, 0, None) ** 4 * (4 * r / rho + 1)
    P = np.column_stack([np.ones(600), sites])
    A = np.block([[phi(r), P], [P.T, np.zeros((3, 3))]])
    coef = np.linalg.solve(A, np.concatenate([v, np.zeros(3)]))
    rq = np.linalg.norm(q[:, None] - sites[None], axis=2)
    dense = phi(rq) @ coef[:600] + np.column_stack([np.ones(500), q]) @ coef[600:]
    assert np.abs(got - dense).max() < 1e-8
    # the system holds only the pairs within the support: a cap just above that count is enough
    monkeypatch.setattr(interp, "MAX_SPARSE_NNZ", int(1.2 * nnz))
    np.testing.assert_allclose(interpolate(sites, v, q, method="rbf", kernel="wendland", support=rho), got)
    with pytest.raises(DatasetError, match="matrix entries"):
        interpolate(sites, v, q, method="rbf", kernel="wendland", support=2 * rho)


def test_smoothing_trades_exactness_for_smoothness():
    rng = np.random.default_rng(6)
    sites = rng.random((300, 2))
    noisy = _smooth(sites) + rng.normal(0, 0.05, 300)
    exact = interpolate(sites, noisy, sites, method="rbf", kernel="thin_plate")
    smooth = interpolate(sites, noisy, sites, method="rbf", kernel="thin_plate", smoothing=1e-3)
    assert np.abs(exact - noisy).max() < 1e-9
    assert np.abs(smooth - noisy).max() > 1e-3
    assert np.sqrt(np.mean((smooth - _smooth(sites)) ** 2)) < np.sqrt(np.mean((noisy - _smooth(sites)) ** 2))


def test_duplicate_sites():
    sites = np.array([[0, 0], [1, 0], [0, 1], [1, 1], [0.5, 0.5], [0.5, 0.5]], dtype=float)
    v = np.array([0, 1, 1, 2, 1.0, 3.0])
    q = np.array([[0.5, 0.5]])
    assert interpolate(sites, v, q, method="linear")[0] == pytest.approx(2.0)     # the mean of the twins
    assert interpolate(sites, v, q, method="natural")[0] == pytest.approx(2.0)
    assert interpolate(sites, v, q, method="nearest")[0] == 1.0                    # the lower index
    with pytest.raises(DatasetError, match="sites 4 and 5 coincide"):
        interpolate(sites, v, q, method="rbf")
    v[5] = 1.0
    assert interpolate(sites, v, q, method="rbf")[0] == pytest.approx(1.0)
    v[5] = 3.0
    assert np.isfinite(interpolate(sites, v, q, method="rbf", smoothing=0.1)).all()


@pytest.mark.parametrize("kwargs,match", [
    (dict(method="cubic"), "method must be one of"),
    (dict(method="rbf", kernel="multiquadric"), "kernel must be one of"),
    (dict(method="rbf", kernel="gaussian", epsilon=-1), "epsilon must be a positive"),
    (dict(method="rbf", kernel="wendland", support=0), "support must be a positive"),
    (dict(method="rbf", smoothing=-1), "smoothing must be a number >= 0"),
    (dict(method="rbf", smoothing=np.nan), "smoothing must be a number >= 0"),
])
def test_bad_parameters(cloud, kwargs, match):
    sites, _ = cloud
    with pytest.raises(DatasetError, match=match):
        interpolate(sites, sites[:, 0], sites[:3], **kwargs)


def test_bad_input():
    rng = np.random.default_rng(7)
    s = rng.random((20, 2))
    v = s[:, 0]
    with pytest.raises(DatasetError, match="queries: non-finite coordinate .* row 1"):
        interpolate(s, v, [[0.5, 0.5], [np.nan, 0.1]])
    with pytest.raises(DatasetError, match="values: non-finite value .* row 3"):
        interpolate(s, np.where(np.arange(20) == 3, np.inf, v), s[:2])
    with pytest.raises(DatasetError, match="sites: non-finite coordinate .* row 0"):
        interpolate(np.where(np.arange(20)[:, None] == 0, np.nan, s), v, s[:2])
    with pytest.raises(DatasetError, match=r"values must have shape \(20,\)"):
        interpolate(s, v[:19], s[:2])
    with pytest.raises(DatasetError, match=r"queries must have shape \(Q, 2\)"):
        interpolate(s, v, np.zeros((3, 3)))
    line = np.column_stack([np.linspace(0, 1, 10), np.linspace(0, 2, 10)])
    for method, kernel in [("linear", None), ("natural", None), ("rbf", "thin_plate"), ("rbf", "wendland")]:
        with pytest.raises(DatasetError, match="collinear"):
            _run(line, line[:, 0], line[:2], method, kernel)
    assert np.isfinite(interpolate(line, line[:, 0], line[:2], method="nearest")).all()
    with pytest.raises(DatasetError, match="at least 3 distinct sites"):
        interpolate(s[:2], v[:2], s[:2])
    with pytest.raises(DatasetError, match="2-D only"):
        interpolate(rng.random((20, 3)), v, rng.random((2, 3)), method="natural")
    with pytest.raises(DatasetError, match="coplanar"):
        interpolate(np.column_stack([s, np.zeros(20)]), v, np.zeros((1, 3)))


def test_multilevel_wendland_refuses_systems_beyond_the_entry_cap(monkeypatch):
    rng = np.random.default_rng(13)
    s = rng.random((2000, 2))
    monkeypatch.setattr(interp, "MAX_SPARSE_NNZ", 2000 * 20)
    with pytest.raises(DatasetError, match=r"matrix entries \(at most 40000 for 2-D sites\); use fewer sites"):
        interpolate(s, s[:, 0], s[:2], method="rbf", kernel="wendland")


def test_dense_rbf_refuses_too_many_sites(monkeypatch):
    monkeypatch.setattr(interp, "MAX_DENSE_SITES", 50)
    rng = np.random.default_rng(8)
    s = rng.random((60, 2))
    with pytest.raises(DatasetError, match="at most 50 sites.*wendland"):
        interpolate(s, s[:, 0], s[:2], method="rbf", kernel="gaussian")
    assert np.isfinite(interpolate(s, s[:, 0], s[:2], method="rbf", kernel="wendland")).all()


@pytest.mark.parametrize("method,kernel", ALL)
def test_cancel_and_progress(cloud, method, kernel):
    sites, _ = cloud
    seen = []
    _run(sites, sites[:, 0], sites, method, kernel, progress=lambda f, m: seen.append(f))
    assert seen[0] == 0.0 and seen[-1] == 1.0 and seen == sorted(seen) and len(seen) >= 3
    tok = CancelToken()
    tok.cancel()
    with pytest.raises(Cancelled):
        _run(sites, sites[:, 0], sites, method, kernel, cancel=tok)


def test_interpolate_to_image_grid_and_valid_mask(cloud):
    sites, _ = cloud
    pc = PointCloud(np.column_stack([sites, np.zeros(len(sites))]),
                    point_data={"f": 1 + 2 * sites[:, 0] - sites[:, 1]})
    img = interpolate_to_image(pc, "f", method="linear", bounds=(-0.5, 0.0, 1.5, 1.0), dims=(41, 11))
    assert isinstance(img, ImageData) and img.dims == (41, 11, 1)
    np.testing.assert_allclose(img.origin, [-0.5, 0.0, 0.0])
    np.testing.assert_allclose(img.spacing, [2.0 / 40, 1.0 / 10, 1.0])
    f, valid = img.point_data["f"], img.point_data["valid"]
    assert f.shape == (41, 11, 1) and valid.dtype == np.uint8
    # grid point (i, j) at (x0 + i (x1 - x0) / (nx - 1), y0 + j (y1 - y0) / (ny - 1))
    i, j = np.meshgrid(np.arange(41), np.arange(11), indexing="ij")
    x, y = -0.5 + i * 2.0 / 40, j * 1.0 / 10
    inside = _inside_hull(sites, np.column_stack([x.ravel(), y.ravel()])).reshape(41, 11)
    np.testing.assert_array_equal(valid[..., 0] == 1, inside)
    np.testing.assert_array_equal(np.isnan(f[..., 0]), ~inside)
    np.testing.assert_allclose(f[..., 0][inside], (1 + 2 * x - y)[inside], atol=1e-12)
    # default bounds: the sites' box
    img2 = interpolate_to_image(pc, "f", method="nearest", dims=(5, 7))
    np.testing.assert_allclose(img2.bounds[:, :2], [sites.min(0), sites.max(0)])
    assert img2.point_data["valid"].all()
    # a coordinate as the scalar, and vector attributes
    img3 = interpolate_to_image(PointCloud(np.column_stack([sites, sites[:, 0] * 3])), "z", method="natural",
                                bounds=(0.3, 0.3, 0.6, 0.6), dims=(4, 4))
    np.testing.assert_allclose(img3.point_data["z"][:, 0, 0], 3 * np.linspace(0.3, 0.6, 4), atol=1e-6)
    pcv = PointCloud(pc.points, point_data={"v": np.column_stack([sites[:, 0], sites[:, 1]])})
    img4 = interpolate_to_image(pcv, "v", method="linear", bounds=(0.3, 0.3, 0.6, 0.6), dims=(4, 3))
    assert img4.point_data["v"].shape == (4, 3, 1, 2)
    np.testing.assert_allclose(img4.point_data["v"][2, 1, 0], [0.5, 0.45], atol=1e-6)


def test_interpolate_to_image_bad_arguments(cloud):
    sites, _ = cloud
    pc = PointCloud(np.column_stack([sites, np.zeros(len(sites))]), point_data={"f": sites[:, 0]})
    with pytest.raises(DatasetError, match="no point attribute 'g'"):
        interpolate_to_image(pc, "g", dims=(4, 4))
    with pytest.raises(DatasetError, match="x1 > x0"):
        interpolate_to_image(pc, "f", bounds=(1, 0, 0, 1), dims=(4, 4))
    with pytest.raises(DatasetError, match="dims must be >= 2"):
        interpolate_to_image(pc, "f", bounds=(0, 0, 1, 1), dims=(1, 4))
    with pytest.raises(DatasetError, match="dims must be two integers"):
        interpolate_to_image(pc, "f", bounds=(0, 0, 1, 1), dims=(4.5, 4))


def test_height_field_triangles_heights_and_holes():
    nx, ny = 6, 4
    x = np.arange(nx) * 0.5
    y = 1.0 + np.arange(ny) * 0.25
    val = np.add.outer(x, 2 * y)[:, :, None]
    img = ImageData((nx, ny, 1), origin=(0, 1, 0), spacing=(0.5, 0.25, 1), point_data={"h": val})
    mesh = height_field(img, "h", scale=2.0)
    assert mesh.n_cells == 2 * (nx - 1) * (ny - 1) and mesh.n_points == nx * ny
    p = mesh.points.astype(float)
    np.testing.assert_allclose(p[:, 2], 2.0 * (p[:, 0] + 2 * p[:, 1]), atol=1e-5)
    np.testing.assert_allclose(mesh.point_data["h"], p[:, 0] + 2 * p[:, 1], atol=1e-5)
    tri = p[mesh.faces]
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    area = 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    np.testing.assert_allclose(area, 0.5 * 0.5 * 0.25)           # every triangle counter-clockwise in xy
    # a NaN grid point removes the (up to) four quads around it
    holed = val.copy()
    holed[2, 1, 0] = np.nan
    mesh2 = height_field(img.replace(point_data={"h": holed}), "h")
    assert mesh2.n_points == nx * ny - 1 and mesh2.n_cells == 2 * ((nx - 1) * (ny - 1) - 4)
    with pytest.raises(DatasetError, match="no point attribute"):
        height_field(img, "q")
    with pytest.raises(DatasetError, match="scale must be"):
        height_field(img, "h", scale=0)
    with pytest.raises(DatasetError, match="2-D grid"):
        height_field(ImageData((3, 3, 2), point_data={"h": np.zeros((3, 3, 2))}), "h")


def test_range_scan_heights_from_half_the_points(shared_data):
    scan = read(shared_data / "bun045.ply")
    p = np.asarray(scan.points, dtype=np.float64)
    rng = np.random.default_rng(9)
    perm = rng.permutation(len(p))
    a, b = perm[: len(p) // 2], perm[len(p) // 2:]
    zr = np.ptp(p[:, 2])
    for method in ("linear", "natural", "nearest"):
        got = interpolate(p[a, :2], p[a, 2], p[b, :2], method=method)
        ok = np.isfinite(got)
        assert ok.mean() > 0.95
        err = np.median(np.abs(got[ok] - p[b, 2][ok]))
        assert err < 0.005 * zr, (method, err, zr)
    # the whole scan resampled as a height field: defined inside the scan's hull only
    img = interpolate_to_image(scan, "z", method="natural", dims=(64, 48))
    valid = img.point_data["valid"][..., 0].astype(bool)
    assert 0.3 < valid.mean() < 1.0
    z = img.point_data["z"][..., 0]
    assert np.nanmin(z) >= p[:, 2].min() - 1e-9 and np.nanmax(z) <= p[:, 2].max() + 1e-9   # a convex combination
    mesh = height_field(img, "z")
    full_quads = (valid[:-1, :-1] & valid[1:, :-1] & valid[:-1, 1:] & valid[1:, 1:]).sum()
    assert mesh.n_cells == 2 * full_quads


def _clip(poly, a, b):
    """Part of convex polygon ``poly`` (K, 2) with a . x <= b (Sutherland-Hodgman, one half-plane)."""
    out = []
    for k in range(len(poly)):
        p, q = poly[k], poly[(k + 1) % len(poly)]
        fp, fq = a @ p - b, a @ q - b
        if fp <= 0:
            out.append(p)
        if fp * fq < 0:
            out.append(p + fp / (fp - fq) * (q - p))
    return np.array(out).reshape(-1, 2)


def _area(poly):
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def test_natural_coordinates_equal_stolen_voronoi_areas_by_polygon_clipping():
    # independent truth: the query's Voronoi cell among sites + query (scipy / Qhull), split among the old
    # cells by clipping it with the bisector half-planes of every pair of sites
    rng = np.random.default_rng(10)
    sites = rng.random((80, 2))
    q = rng.uniform(0.3, 0.7, (15, 2))
    offsets, idx, w = natural_coordinates(sites, q)
    for i, x in enumerate(q):
        vor = Voronoi(np.vstack([sites, x]))
        region = vor.regions[vor.point_region[-1]]
        assert -1 not in region
        cell = vor.vertices[region]
        cell = cell[np.argsort(np.arctan2(*(cell - cell.mean(0)).T[::-1]))]
        truth = np.zeros(len(sites))
        for s in range(len(sites)):
            part = cell
            for t in range(len(sites)):
                if t != s and len(part):
                    # |p - s|^2 <= |p - t|^2  <=>  2 (t - s) . p <= |t|^2 - |s|^2
                    part = _clip(part, 2 * (sites[t] - sites[s]), sites[t] @ sites[t] - sites[s] @ sites[s])
            truth[s] = _area(part) if len(part) >= 3 else 0.0
        truth /= _area(cell)
        got = np.zeros(len(sites))
        got[idx[offsets[i]:offsets[i + 1]]] = w[offsets[i]:offsets[i + 1]]
        np.testing.assert_allclose(got, truth, atol=1e-9)


def test_gaussian_too_flat_is_refused():
    rng = np.random.default_rng(11)
    s = rng.random((200, 2))
    with pytest.raises(DatasetError, match="ill-conditioned"):
        interpolate(s, _smooth(s), s[:3], method="rbf", kernel="gaussian", epsilon=0.01)
    assert np.isfinite(interpolate(s, _smooth(s), s[:3], method="rbf", kernel="gaussian", epsilon=0.01,
                                   smoothing=1e-6)).all()


@pytest.mark.parametrize("method", ["linear", "natural"])
def test_queries_on_the_hull_edges_vertices_and_lattice_edges_are_inside(method):
    rng = np.random.default_rng(12)
    # a lattice: every cell is cocircular, queries on its edges, diagonals, vertices and the hull
    g = np.stack(np.meshgrid(np.arange(7.0), np.arange(5.0), indexing="ij"), -1).reshape(-1, 2)
    t = rng.random(400)
    q = np.concatenate([
        np.column_stack([6 * t, np.zeros(400)]), np.column_stack([6 * t, np.full(400, 4.0)]),      # hull edges
        np.column_stack([np.zeros(400), 4 * t]), np.column_stack([np.full(400, 6.0), 4 * t]),
        np.column_stack([np.floor(6 * t) + t, np.floor(4 * t)]),                                  # lattice edges
        np.column_stack([np.floor(5 * t) + t, np.floor(3 * t) + t]),                              # diagonals
        g,                                                                                        # vertices
    ])
    f = 0.5 + 1.5 * g[:, 0] - 0.25 * g[:, 1]
    got = interpolate(g, f, q, method=method)
    assert np.isfinite(got).all()
    np.testing.assert_allclose(got, 0.5 + 1.5 * q[:, 0] - 0.25 * q[:, 1], atol=1e-10)
    # a query a hair outside the hull is outside
    assert np.isnan(interpolate(g, f, [[3.0, -1e-6], [6 + 1e-6, 2.0]], method=method)).all()


def test_height_field_of_an_interpolated_scan_is_drawable(cloud, tmp_path):
    sites, _ = cloud
    pc = PointCloud(np.column_stack([sites, _smooth(sites)]))
    img = interpolate_to_image(pc, "z", method="natural", dims=(30, 20))
    mesh = height_field(img, "z", scale=0.5)
    valid = img.point_data["valid"][..., 0].astype(bool)
    full_quads = (valid[:-1, :-1] & valid[1:, :-1] & valid[:-1, 1:] & valid[1:, 1:]).sum()
    assert mesh.n_points == valid.sum() and mesh.n_cells == 2 * full_quads > 0
    p = mesh.points.astype(float)
    np.testing.assert_allclose(p[:, 2], 0.5 * mesh.point_data["z_value"], atol=1e-6)
    np.testing.assert_allclose(mesh.point_data["z_value"], _smooth(p), atol=0.05)
    path = write(tmp_path / "height.ply", mesh)                 # a coordinate name would clash in PLY
    assert read(path).n_cells == mesh.n_cells


def test_interpolate_to_image_of_3d_sites_samples_a_plane():
    rng = np.random.default_rng(14)
    p = rng.random((800, 3))
    f = 1 + p[:, 0] + 2 * p[:, 1] + 3 * p[:, 2]
    pc = PointCloud(p, point_data={"f": f})
    img = interpolate_to_image(pc, "f", method="linear", dims_in=3, z=0.4, bounds=(0.3, 0.3, 0.7, 0.7), dims=(5, 5))
    np.testing.assert_allclose(img.origin, [0.3, 0.3, 0.4])
    pts = img.points.astype(float)
    np.testing.assert_allclose(img.flat(img.point_data["f"]), 1 + pts @ [1, 2, 3], atol=1e-5)
    # default plane: the middle of the z range; 2-D interpolation of the same cloud ignores z
    img2 = interpolate_to_image(pc, "f", method="rbf", dims_in=3, bounds=(0.3, 0.3, 0.7, 0.7), dims=(3, 3))
    assert img2.origin[2] == pytest.approx(0.5 * (p[:, 2].min() + p[:, 2].max()))
    assert interpolate_to_image(pc, "f", method="nearest", dims=(3, 3)).origin[2] == 0.0
    # a grid's attribute as the scalar
    grid = ImageData((4, 3, 2), origin=(0, 0, 0), spacing=(1, 1, 1), point_data={"g": np.arange(24.0)})
    img3 = interpolate_to_image(grid, "g", method="linear", dims_in=3, z=0.5, bounds=(0, 0, 3, 2), dims=(4, 3))
    np.testing.assert_allclose(img3.point_data["g"][..., 0], grid.point_data["g"].mean(axis=2), atol=1e-12)
    with pytest.raises(DatasetError, match="dims_in must be None, 2 or 3"):
        interpolate_to_image(pc, "f", dims_in=4, dims=(3, 3))

"""Screened Poisson reconstruction: closed surfaces of the right topology near the analytic truth, sharp
box edges, density trimming of open patches, the memory check, bad input and cancel."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from splatview import read
from splatview.algorithms.core.datasets import DatasetError, PointCloud, TriangleMesh
from splatview.algorithms.core.progress import Cancelled, CancelToken
from splatview.algorithms.reconstruct import poisson as P
from splatview.algorithms.reconstruct.poisson import poisson_arrays, poisson_memory, poisson_surface
from splatview.assets.surfaces import box_cloud, sphere_cloud, torus_cloud


def _edges(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Undirected edges with their use counts, and the directed edges."""
    f = np.asarray(faces, np.int64)
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    und = np.sort(directed, axis=1)
    _, counts = np.unique(und, axis=0, return_counts=True)
    return counts, directed


def _check_closed(v: np.ndarray, f: np.ndarray) -> int:
    """Assert every edge is shared by exactly two triangles traversing it in opposite directions; return
    the Euler characteristic V - E + F over the vertices the faces use."""
    counts, directed = _edges(f)
    assert len(f) > 100
    assert (counts == 2).all(), f"{int((counts == 1).sum())} boundary and {int((counts > 2).sum())} non-manifold edges"
    # consistently oriented: each directed edge occurs once (its twin runs the other way)
    assert len(np.unique(directed, axis=0)) == len(directed)
    n_used = len(np.unique(f))
    return n_used - len(counts) + len(f)


@pytest.fixture(scope="module")
def sphere_result():
    c = sphere_cloud(20_000, radius=1.0, seed=1)
    return c, poisson_arrays(c.points, c.normals, depth=6)


def test_sphere_is_closed_genus_zero_and_on_the_sphere(sphere_result):
    c, r = sphere_result
    assert r.depth == 6 and r.faces.dtype == np.int32 and r.vertices.shape[1] == 3
    assert _check_closed(r.vertices, r.faces) == 2
    radial = np.linalg.norm(r.vertices, axis=1) - 1.0
    # the finest cell is 2.2 / 64 = 0.034: every vertex within a third of a cell of the true sphere
    assert np.abs(radial).max() < 0.012
    assert np.abs(radial).mean() < 0.002


def test_sphere_faces_point_outwards(sphere_result):
    _, r = sphere_result
    v, f = r.vertices, r.faces
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    centre = v[f].mean(axis=1)
    assert (np.einsum("ij,ij->i", n, centre) > 0).mean() > 0.999


def test_sphere_density_is_about_one_on_a_uniform_sampling(sphere_result):
    _, r = sphere_result
    assert r.density.shape == (len(r.vertices),) and r.density.dtype == np.float32
    assert 0.6 < np.median(r.density) < 1.6
    assert r.density.min() > 0.2          # closed, well-sampled surface: no vertex far from the data


def test_iso_is_the_mean_indicator_at_the_samples(sphere_result):
    _, r = sphere_result
    # the screening pulls chi to 0 at the samples: the isovalue is near 0 on a clean sphere
    assert abs(r.iso) < 0.05


def test_torus_has_genus_one_and_lies_on_the_torus():
    c = torus_cloud(20_000, major_radius=1.0, minor_radius=0.35, seed=2)
    r = poisson_arrays(c.points, c.normals, depth=7)
    assert _check_closed(r.vertices, r.faces) == 0          # Euler characteristic 0: genus 1
    v = r.vertices
    d = np.abs(np.hypot(np.hypot(v[:, 0], v[:, 1]) - 1.0, v[:, 2]) - 0.35)
    # finest cell 2.97 / 128 = 0.023
    assert d.max() < 0.012
    assert d.mean() < 0.002


def test_box_keeps_its_sharp_edges_within_a_cell():
    c = box_cloud(30_000, size=(2.0, 2.0, 2.0), seed=3)
    r = poisson_arrays(c.points, c.normals, depth=7)
    assert _check_closed(r.vertices, r.faces) == 2
    q = np.abs(r.vertices) - 1.0
    sdf = np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)
    # finest cell 2.2 / 128 = 0.017: the edges and corners are rounded by at most about 1.5 cells
    assert np.abs(sdf).max() < 0.03
    assert np.percentile(np.abs(sdf), 99) < 0.008
    # the corners are reached: some vertex within 0.05 of every corner
    corners = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    dc, _ = cKDTree(r.vertices).query(corners)
    assert dc.max() < 0.05


def test_screening_zero_is_the_unscreened_method_still_closed():
    c = sphere_cloud(10_000, radius=1.0, seed=5)
    r = poisson_arrays(c.points, c.normals, depth=6, screening=0.0)
    assert _check_closed(r.vertices, r.faces) == 2
    assert np.abs(np.linalg.norm(r.vertices, axis=1) - 1.0).max() < 0.05


def _hemisphere(n=20_000, seed=4):
    c = sphere_cloud(n, radius=1.0, seed=seed)
    keep = np.asarray(c.points)[:, 2] > 0.0
    return np.asarray(c.points, np.float64)[keep], np.asarray(c.normals, np.float64)[keep]


def test_trim_removes_the_balloon_of_an_open_hemisphere():
    p, n = _hemisphere()
    tree = cKDTree(p)
    full = poisson_arrays(p, n, depth=6)
    d_full, _ = tree.query(full.vertices)
    assert d_full.max() > 0.3                          # untrimmed: the surface closes far below the data
    assert full.density.min() < 0.05                   # ... where no sample is near
    trimmed = poisson_arrays(p, n, depth=6, trim=0.3)
    d_trim, _ = tree.query(trimmed.vertices)
    assert d_trim.max() < 0.08                         # trimmed: nothing farther than ~2 cells from the data
    assert (trimmed.density >= 0.3).all()
    # and the kept part is still the hemisphere, not eaten away: its area is about 2 pi
    v, f = trimmed.vertices, trimmed.faces
    area = 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1).sum()
    assert 0.9 * 2 * np.pi < area < 1.1 * 2 * np.pi


def test_untrimmed_open_surface_has_no_cracks_only_the_domain_cut():
    # the balloon of an open hemisphere leaves the reconstruction cube (1.1x the data's extent around its
    # centre); every boundary edge must lie on the cube's faces: none between tiles or octree levels
    p, n = _hemisphere()
    r = poisson_arrays(p, n, depth=7)
    counts, _ = _edges(r.faces)
    assert (counts <= 2).all()
    f = r.faces.astype(np.int64)
    und = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    u, c = np.unique(und, axis=0, return_counts=True)
    v = r.vertices[u[c == 1].ravel()]
    assert len(v) > 0
    lo, hi = p.min(axis=0), p.max(axis=0)
    half = 0.55 * float((hi - lo).max())
    centre = 0.5 * (lo + hi)
    cell = 2 * half / 128
    on_face = (np.abs(np.abs(v - centre) - half) < 1e-3 * cell).any(axis=1)
    assert on_face.all()


def test_noisy_sphere_is_one_closed_surface_near_the_truth():
    c = sphere_cloud(20_000, radius=1.0, seed=5, noise=0.005)       # sigma = 0.017 (half a cell)
    r = poisson_arrays(c.points, c.normals, depth=7)
    f = r.faces.astype(np.int64)
    n = len(r.vertices)
    graph = coo_matrix((np.ones(2 * len(f)), (np.r_[f[:, 0], f[:, 1]], np.r_[f[:, 1], f[:, 2]])), shape=(n, n))
    _, lab = connected_components(graph, directed=False)
    flab = lab[f[:, 0]]
    big = np.bincount(flab).argmax()
    assert (flab == big).mean() > 0.99                 # a few specks at most
    main = f[flab == big]
    assert _check_closed(r.vertices, main) == 2
    rr = np.abs(np.linalg.norm(r.vertices[np.unique(main)], axis=1) - 1.0)
    assert rr.max() < 0.06 and rr.mean() < 0.008


def test_trim_of_a_sampled_plane_keeps_only_the_square():
    rng = np.random.default_rng(0)
    p = np.c_[rng.uniform(-1, 1, (10_000, 2)), np.zeros(10_000)]
    n = np.tile([0.0, 0.0, 1.0], (10_000, 1))
    r = poisson_arrays(p, n, depth=6, trim=0.3)
    d, _ = cKDTree(p).query(r.vertices)
    assert d.max() < 0.08
    assert np.abs(r.vertices[:, 2]).max() < 0.08
    counts, _ = _edges(r.faces)
    assert (counts <= 2).all()                          # an open but manifold sheet


def test_poisson_surface_wraps_a_cloud_with_density_point_data():
    c = sphere_cloud(8_000, radius=2.0, center=(1.0, 0.0, -1.0), seed=6)
    m = poisson_surface(c, depth=6)
    assert isinstance(m, TriangleMesh)
    assert m.point_data["density"].shape == (m.n_points,)
    r = np.linalg.norm(np.asarray(m.points, np.float64) - [1.0, 0.0, -1.0], axis=1)
    assert np.abs(r - 2.0).max() < 0.03
    _check_closed(np.asarray(m.points), m.faces)


def test_poisson_surface_estimates_normals_when_the_cloud_has_none():
    c = sphere_cloud(8_000, radius=1.0, seed=7)
    bare = PointCloud(c.points)
    m = poisson_surface(bare, depth=6)
    v = np.asarray(m.points, np.float64)
    assert np.abs(np.linalg.norm(v, axis=1) - 1.0).max() < 0.03
    f = m.faces
    nrm = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    assert (np.einsum("ij,ij->i", nrm, v[f].mean(axis=1)) > 0).mean() > 0.99     # oriented outwards


def test_memory_estimate_grows_with_depth_and_refuses_absurd_depths():
    small = poisson_memory(10**5, 6)
    assert 0 < small < poisson_memory(10**5, 8) < poisson_memory(10**5, 10)
    assert poisson_memory(10**6, 10) < 6 * 2**30          # depth 10 on a million points fits a few GiB
    assert poisson_memory(10**6, 20) > 1e15
    c = sphere_cloud(1_000, seed=8)
    with pytest.raises(DatasetError, match="depth"):
        poisson_arrays(c.points, c.normals, depth=20)
    with pytest.raises(DatasetError, match="depth"):
        poisson_arrays(c.points, c.normals, depth=0)
    with pytest.raises(DatasetError, match="depth"):
        poisson_memory(1000, 0)


def test_a_depth_that_will_not_fit_is_refused_before_solving(monkeypatch):
    c = sphere_cloud(1_000, seed=8)
    monkeypatch.setattr(P, "_available_memory", lambda: 64 << 20)
    with pytest.raises(DatasetError, match="GiB"):
        poisson_arrays(c.points, c.normals, depth=9)


@pytest.mark.parametrize("bad, match", [
    (lambda p, n: (np.where(np.arange(len(p))[:, None] == 3, np.nan, p), n), "non-finite"),
    (lambda p, n: (p, n[:-1]), "shape"),
    (lambda p, n: (p, np.where(np.arange(len(p))[:, None] == 5, 0.0, n)), "zero length"),
    (lambda p, n: (p, None), "no normals"),
    (lambda p, n: (p[:3], n[:3]), "at least"),
    (lambda p, n: (np.zeros_like(p), n), "coincide"),
])
def test_bad_input_raises_dataset_error(bad, match):
    c = sphere_cloud(500, seed=9)
    p, n = bad(np.asarray(c.points, np.float64), np.asarray(c.normals, np.float64))
    with pytest.raises(DatasetError, match=match):
        poisson_arrays(p, n, depth=5)


@pytest.mark.parametrize("kw, match", [
    ({"screening": -1.0}, "screening"), ({"screening": np.nan}, "screening"),
    ({"trim": -0.5}, "trim"), ({"depth": 2.5}, "depth"), ({"depth": "8"}, "depth"),
])
def test_bad_parameters_raise_dataset_error(kw, match):
    c = sphere_cloud(500, seed=9)
    with pytest.raises(DatasetError, match=match):
        poisson_arrays(c.points, c.normals, **kw)


def test_cancel_before_start_raises_cancelled():
    c = sphere_cloud(2_000, seed=10)
    tok = CancelToken()
    tok.cancel()
    with pytest.raises(Cancelled):
        poisson_arrays(c.points, c.normals, depth=6, cancel=tok)


def test_cancel_during_the_solve_stops_it():
    c = sphere_cloud(10_000, seed=11)
    tok = CancelToken()
    seen = []

    def progress(f, msg):
        seen.append((f, msg))
        if "CG" in msg:
            tok.cancel()

    with pytest.raises(Cancelled):
        poisson_arrays(c.points, c.normals, depth=7, progress=progress, cancel=tok)
    assert not any("contour" in m for _, m in seen)
    fractions = [f for f, _ in seen]
    assert fractions == sorted(fractions) and all(0.0 <= f <= 1.0 for f in fractions)


def test_range_scan_trimmed_without_balloons(shared_data):
    scan = read(shared_data / "bun045.ply")
    p = np.asarray(scan.points, np.float64)
    m = poisson_surface(scan, depth=7, trim=0.3)
    d, _ = cKDTree(p).query(np.asarray(m.points, np.float64))
    diag = float(np.linalg.norm(p.max(axis=0) - p.min(axis=0)))
    assert m.n_faces > 10_000
    assert d.max() < 0.03 * diag        # no vertex farther than 3 % of the scan's diagonal from a sample

"""Hoppe's signed distance and its zero set, measured against analytic spheres and tori: distance to the true
surface, closedness and genus (Euler characteristic), no sheets where the function is undefined (open
surfaces, a raw scan), and bad input."""
import numpy as np
import pytest
from surface_helpers import face_normals, sphere_distance, topology, torus_distance

from splatview.algorithms.core.datasets import DatasetError, ImageData, TriangleMesh
from splatview.algorithms.reconstruct.hoppe import (
    hoppe_defaults,
    hoppe_surface,
    hoppe_surface_arrays,
    signed_distance_grid,
)
from splatview.assets.surfaces import box_cloud, sphere_cloud, torus_cloud


def test_sphere_surface_is_closed_genus_0_and_near_the_truth():
    ds = sphere_cloud(20000, seed=1)
    v, f = hoppe_surface_arrays(ds.points, ds.normals)
    assert f.dtype == np.int32 and v.dtype == np.float64 and len(f) > 10000
    assert topology(v, f) == (2, 0, 0)                       # closed, manifold, Euler characteristic 2
    assert sphere_distance(v).max() < 0.005                  # ~0.3 grid cells
    centroid = v[f].mean(axis=1)
    assert (np.einsum("ij,ij->i", face_normals(v, f), centroid) > 0).mean() > 0.99   # outward


def test_torus_surface_has_genus_1():
    ds = torus_cloud(20000, seed=2)
    v, f = hoppe_surface_arrays(ds.points, ds.normals)
    assert topology(v, f) == (0, 0, 0)                       # closed, manifold, genus 1
    assert torus_distance(v).max() < 0.008


def test_surface_from_estimated_normals():
    """A cloud without normals: PCA + MST normals first (ensure_normals), then the same closed surface."""
    ds = sphere_cloud(12000, seed=3).replace(normals=None)
    mesh = hoppe_surface(ds)
    assert isinstance(mesh, TriangleMesh)
    v = mesh.points.astype(np.float64)
    assert topology(v, mesh.faces) == (2, 0, 0)
    assert sphere_distance(v).max() < 0.008


def test_box_surface_stays_near_the_faces_and_is_only_torn_at_the_sharp_edges():
    """Sharp edges are Hoppe's weak spot: beside an edge the nearest tangent plane may be the other face's,
    which leaves short fins and slits there (at most ρ + δ long); the faces themselves are exact."""
    ds = box_cloud(20000, seed=4)
    p = ds.points.astype(np.float64)
    v, f = hoppe_surface_arrays(p, ds.normals)
    d = hoppe_defaults(p)
    _, boundary, nonmanifold = topology(v, f)
    assert nonmanifold == 0
    off = np.abs(np.abs(v).max(axis=1) - 1.0)                # distance to the box surface |x|∞ = 1 (outside)
    assert np.quantile(off, 0.9) < 0.25 * d["cell"]                # the faces (the edges are bevelled)
    assert off.max() < d["reach"] + d["cell"]                 # nothing farther: no sheets in the undefined region
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    u, c = np.unique(e, axis=0, return_counts=True)
    rim = v[np.unique(u[c == 1])]
    edge_gap = np.sort(np.abs(np.abs(rim) - 1.0), axis=1)[:, 1]   # to the nearest box edge
    assert boundary < 0.01 * len(u) and edge_gap.max() < d["reach"] + d["cell"]


def test_open_surface_ends_near_the_data_without_sheets():
    """A hemisphere: f is undefined past its rim, so the zero set stops within Hoppe's ρ + δ of the last
    samples instead of closing up or extending along the undefined region."""
    ds = sphere_cloud(16000, seed=5)
    keep = ds.points[:, 2] > 0
    p, n = ds.points[keep].astype(np.float64), ds.normals[keep].astype(np.float64)
    v, f = hoppe_surface_arrays(p, n)
    d = hoppe_defaults(p)
    _, boundary, nonmanifold = topology(v, f)
    assert boundary > 0 and nonmanifold == 0
    assert sphere_distance(v).max() < 0.01                   # on the sphere, also beyond the rim
    assert v[:, 2].min() > -d["reach"] - d["cell"]           # the rim extends less than ρ + δ
    from scipy.spatial import cKDTree
    gap, _ = cKDTree(p).query(v)
    assert gap.max() < d["reach"] + d["cell"]


def test_signed_distance_grid_matches_the_true_distance_where_defined():
    ds = sphere_cloud(8000, seed=6)
    grid = signed_distance_grid(ds.points, ds.normals)
    assert isinstance(grid, ImageData)
    valid = grid.point_data["valid"].astype(bool)
    dist = grid.point_data["distance"]
    g = grid.origin + np.stack(np.meshgrid(*[np.arange(n) for n in grid.dims], indexing="ij"), -1) * grid.spacing
    truth = np.linalg.norm(g, axis=-1) - 1.0
    cell = grid.spacing[0]
    assert valid.sum() > 10000 and not valid[0, 0, 0] and not valid[grid.dims[0] // 2, grid.dims[1] // 2, 0]
    assert np.isnan(dist[~valid]).all()
    assert np.abs(dist[valid] - truth[valid]).max() < 0.01
    assert np.abs(truth[valid]).max() <= 2 * cell + 0.01      # undefined beyond max_distance (2 cells)
    assert not (np.abs(truth) > 0.3)[valid].any()             # nothing defined at the centre


def test_parameters_change_the_resolution():
    ds = sphere_cloud(6000, seed=7)
    coarse = hoppe_surface(ds, cell=0.08)
    fine = hoppe_surface(ds, cell=0.04)
    assert 2.5 < fine.n_faces / coarse.n_faces < 6             # faces ~ 1 / cell²
    assert topology(coarse.points, coarse.faces)[:2] == (2, 0)


def test_bad_input_is_refused():
    ds = sphere_cloud(500, seed=8)
    p, n = ds.points.astype(np.float64), ds.normals.astype(np.float64)
    bad = p.copy()
    bad[5, 0] = np.inf
    with pytest.raises(DatasetError, match="point 5 has a non-finite coordinate"):
        hoppe_surface_arrays(bad, n)
    with pytest.raises(DatasetError, match="need at least 4 points"):
        hoppe_surface_arrays(p[:3], n[:3])
    with pytest.raises(DatasetError, match="no normals"):
        hoppe_surface_arrays(p, None)
    for cell in (0, -0.1, np.nan):
        with pytest.raises(DatasetError, match="cell"):
            hoppe_surface_arrays(p, n, cell=cell)
    with pytest.raises(DatasetError, match="max_distance"):
        hoppe_surface_arrays(p, n, max_distance=-1)
    with pytest.raises(DatasetError, match="too large"):
        hoppe_surface_arrays(p, n, cell=1e-3, max_distance=2e-3)    # a 2000³ grid
    with pytest.raises(DatasetError, match="more than 64 cells"):
        hoppe_surface_arrays(p, n, cell=0.05, max_distance=10.0)
    with pytest.raises(DatasetError, match="non-finite"):
        hoppe_surface(np.full((10, 3), np.nan))


def test_raw_scan_without_normals_has_no_balloons(shared_data):
    """The raw range scan (no normals, one side of the bunny): every vertex lies within Hoppe's ρ + δ of the
    scan points — no closing sheets or balloons over the unseen side."""
    from scipy.spatial import cKDTree

    from splatview import read
    scan = read(shared_data / "bun045.ply")
    p = scan.points.astype(np.float64)
    mesh = hoppe_surface(scan)
    d = hoppe_defaults(p)
    gap, _ = cKDTree(p).query(mesh.points.astype(np.float64))
    assert mesh.n_faces > 50000
    assert gap.max() < d["reach"] + d["cell"]
    assert np.median(gap) < d["spacing"]

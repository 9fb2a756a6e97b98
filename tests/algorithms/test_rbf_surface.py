"""The RBF implicit surface measured against analytic spheres and tori: distance of the output vertices to the
true surface, closedness and genus (Euler characteristic), outward orientation, smoothing of noisy samples,
no sheets away from the data (an open hemisphere), the real bunny, progress/cancel and bad input."""
import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from surface_helpers import face_normals, sphere_distance, topology, torus_distance

from splatview import read
from splatview.algorithms.core.datasets import DatasetError, PointCloud, TriangleMesh
from splatview.algorithms.core.progress import Cancelled, CancelToken
from splatview.algorithms.points.sampling import sample_surface
from splatview.algorithms.reconstruct import rbf
from splatview.algorithms.reconstruct.metrics import point_mesh_distance
from splatview.algorithms.reconstruct.rbf import rbf_defaults, rbf_surface, rbf_surface_arrays
from splatview.assets.surfaces import box_cloud, sphere_cloud, torus_cloud


def _components(v, f):
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]]])
    g = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(len(v), len(v)))
    return connected_components(g, directed=False)[0]


def test_sphere_surface_is_closed_genus_0_outward_and_near_the_sphere():
    ds = sphere_cloud(10000, seed=1)
    v, f = rbf_surface_arrays(ds.points, ds.normals)
    assert v.dtype == np.float64 and f.dtype == np.int32 and len(f) > 5000
    assert topology(v, f) == (2, 0, 0)
    assert _components(v, f) == 1
    d = sphere_distance(v)
    assert d.max() < 0.01 and d.mean() < 1e-3      # the default cell is about 0.03
    centroid = v[f].mean(axis=1)
    outward = np.einsum("ij,ij->i", face_normals(v, f), centroid / np.linalg.norm(centroid, axis=1)[:, None])
    assert (outward > 0.5).mean() > 0.99


def test_torus_surface_has_genus_1_and_is_near_the_torus():
    ds = torus_cloud(10000, seed=2)
    v, f = rbf_surface_arrays(ds.points, ds.normals)
    assert topology(v, f) == (0, 0, 0)             # closed, one handle
    assert _components(v, f) == 1
    d = torus_distance(v)
    assert d.max() < 0.02 and d.mean() < 2e-3


def test_smoothing_follows_the_true_sphere_closer_than_the_noisy_samples():
    ds = sphere_cloud(10000, seed=5, noise=0.003)
    data_error = sphere_distance(np.asarray(ds.points, np.float64)).mean()
    v0, f0 = rbf_surface_arrays(ds.points, ds.normals, smoothing=0.0)
    v, f = rbf_surface_arrays(ds.points, ds.normals, smoothing=5.0)
    assert topology(v, f) == (2, 0, 0)
    d, d0 = sphere_distance(v), sphere_distance(v0)
    assert d.mean() < 0.6 * data_error
    assert d.mean() < d0.mean() and d.max() < d0.max() and d.max() < 0.02


def test_box_faces_are_flat_and_deviations_stay_at_the_sharp_edges():
    ds = box_cloud(20000, seed=2)
    v, f = rbf_surface_arrays(ds.points, ds.normals)
    q = np.abs(v) - 1.0
    d = np.abs(np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0))
    assert d.mean() < 2e-3 and (d < 0.02).mean() > 0.98 and d.max() < 0.1   # spacing L is about 0.037
    near_edge = (np.abs(v) > 0.9).sum(axis=1) >= 2
    assert d[~near_edge].max() < 0.03                   # away from the edges the faces come out flat
    _, _, nonmanifold = topology(v, f)
    assert nonmanifold == 0


def test_two_spheres_give_two_closed_surfaces_and_nothing_between():
    a, b = sphere_cloud(6000, seed=11), sphere_cloud(6000, seed=12, center=(3.0, 0.0, 0.0))
    v, f = rbf_surface_arrays(np.vstack([a.points, b.points]), np.vstack([a.normals, b.normals]))
    assert topology(v, f) == (4, 0, 0) and _components(v, f) == 2
    left = v[:, 0] < 1.5
    assert sphere_distance(v[left]).max() < 0.01
    assert sphere_distance(v[~left] - [3.0, 0.0, 0.0]).max() < 0.01


def test_open_hemisphere_has_no_sheets_away_from_the_data():
    ds = sphere_cloud(20000, seed=4)
    p, n = np.asarray(ds.points, np.float64), np.asarray(ds.normals, np.float64)
    keep = p[:, 2] > 0
    p, n = p[keep], n[keep]
    v, f = rbf_surface_arrays(p, n)
    d = rbf_defaults(p)
    chi, boundary, nonmanifold = topology(v, f)
    assert chi == 1 and boundary > 0 and nonmanifold == 0          # one disc: not closed into a balloon
    assert sphere_distance(v).max() < 0.01                         # no sheet off the sphere
    near, _ = cKDTree(p).query(v)
    assert near.max() <= d["support"] + d["offset"]                 # nothing beyond the support of the data
    assert v[:, 2].min() > -(d["support"] + d["offset"])


def test_wrapper_estimates_missing_normals_and_returns_an_outward_mesh():
    ds = sphere_cloud(8000, seed=6)
    bare = PointCloud(ds.points)
    mesh = rbf_surface(bare, k=12)
    assert isinstance(mesh, TriangleMesh)
    v, f = np.asarray(mesh.points, np.float64), np.asarray(mesh.faces)
    assert topology(v, f) == (2, 0, 0)
    assert sphere_distance(v).max() < 0.015
    centroid = v[f].mean(axis=1)
    assert (np.einsum("ij,ij->i", face_normals(v, f), centroid) > 0).mean() > 0.99


def test_defaults_follow_the_fourth_neighbour_spacing():
    ds = sphere_cloud(6000, seed=7)
    p = np.asarray(ds.points, np.float64)
    d4 = np.median(cKDTree(p).query(p, k=5)[0][:, 4])
    got = rbf_defaults(p)
    assert got["spacing"] == pytest.approx(d4, rel=0.02)
    assert got["support"] == pytest.approx(3 * d4, rel=0.02)
    assert got["offset"] == pytest.approx(d4, rel=0.02)
    assert got["cell"] == pytest.approx(0.75 * d4, rel=0.02)
    # a coarser explicit cell gives fewer triangles and still a closed sphere
    v, f = rbf_surface_arrays(ds.points, ds.normals, cell=2 * got["cell"])
    v1, f1 = rbf_surface_arrays(ds.points, ds.normals)
    assert len(f) < 0.5 * len(f1) and topology(v, f) == (2, 0, 0)


def test_progress_is_monotone_and_cancel_is_prompt():
    ds = sphere_cloud(6000, seed=8)
    seen = []
    rbf_surface_arrays(ds.points, ds.normals, progress=lambda x, m: seen.append(x))
    assert len(seen) > 5 and seen == sorted(seen) and seen[0] == 0.0 and seen[-1] == 1.0
    for stop_after in (1, 4, 12):
        token, calls = CancelToken(), []

        def prog(x, m, token=token, calls=calls, stop_after=stop_after):
            calls.append(x)
            if len(calls) >= stop_after:
                token.cancel()

        with pytest.raises(Cancelled):
            rbf_surface_arrays(ds.points, ds.normals, progress=prog, cancel=token)
        assert len(calls) <= stop_after + 1


def test_bunny_surface_stays_on_the_mesh(shared_data):
    mesh = read(shared_data / "stanford-bunny.obj")
    cloud = sample_surface(mesh, 30000, seed=0)
    v, f = rbf_surface_arrays(cloud.points, cloud.normals)
    ref_v, ref_f = np.asarray(mesh.points, np.float64), np.asarray(mesh.faces)
    diag = float(np.linalg.norm(ref_v.max(axis=0) - ref_v.min(axis=0)))
    dist, _, _ = point_mesh_distance(v, ref_v, ref_f)
    assert dist.mean() < 5e-4 * diag and dist.max() < 0.02 * diag
    chi, boundary, nonmanifold = topology(v, f)
    assert nonmanifold == 0 and boundary < 0.01 * len(f)    # open only where the bunny's base is


@pytest.mark.parametrize("kwargs, match", [
    (dict(support=0.0), "support"),
    (dict(support=-1.0), "support"),
    (dict(offset=0.0), "offset"),
    (dict(cell=-0.1), "cell"),
    (dict(smoothing=-1.0), "smoothing"),
    (dict(cell=1e-4), "grid"),
    (dict(support=0.05, cell=0.1), "larger than the support"),
])
def test_bad_parameters_raise_dataset_error(kwargs, match):
    ds = sphere_cloud(3000, seed=9)
    with pytest.raises(DatasetError, match=match):
        rbf_surface_arrays(ds.points, ds.normals, **kwargs)


def test_a_matrix_over_the_limit_is_refused_before_allocation(monkeypatch):
    ds = sphere_cloud(3000, seed=9)
    monkeypatch.setattr(rbf, "MAX_NONZEROS", 10_000)
    with pytest.raises(DatasetError, match="matrix entries"):
        rbf.rbf_surface_arrays(ds.points, ds.normals)


def test_bad_points_and_normals_raise_dataset_error():
    ds = sphere_cloud(2000, seed=10)
    p, n = np.array(ds.points, np.float64), np.array(ds.normals, np.float64)
    bad = p.copy()
    bad[17, 1] = np.nan
    with pytest.raises(DatasetError, match="non-finite"):
        rbf_surface_arrays(bad, n)
    with pytest.raises(DatasetError, match="normals"):
        rbf_surface_arrays(p, None)                       # the array API needs normals
    with pytest.raises(DatasetError, match="normals"):
        rbf_surface_arrays(p, n[:-1])
    zero = n.copy()
    zero[3] = 0.0
    with pytest.raises(DatasetError, match="zero length"):
        rbf_surface_arrays(p, zero)
    with pytest.raises(DatasetError, match="coincide"):
        rbf_surface_arrays(np.ones((50, 3)), n[:50])
    with pytest.raises(DatasetError):
        rbf_surface(PointCloud(p[:2]))                    # too few points to estimate normals from
    with pytest.raises(DatasetError, match="at least 8"):
        rbf_surface_arrays(p[:5], n[:5])


def test_raw_scan_without_normals_has_no_balloons(shared_data):
    scan = read(shared_data / "bun045.ply")
    p = np.asarray(scan.points, np.float64)[::3]
    assert scan.normals is None
    mesh = rbf_surface(PointCloud(p))
    v, f = np.asarray(mesh.points, np.float64), np.asarray(mesh.faces)
    d = rbf_defaults(p)
    reach = d["support"] + d["offset"]
    near, _ = cKDTree(p).query(v)
    assert near.max() <= reach * 1.001
    assert (near < 2 * d["spacing"]).mean() > 0.95                 # the surface runs through the samples
    assert (v.min(axis=0) >= p.min(axis=0) - reach).all() and (v.max(axis=0) <= p.max(axis=0) + reach).all()
    _, boundary, nonmanifold = topology(v, f)
    assert boundary > 0 and nonmanifold == 0                        # an open scan stays open

"""Local Delaunay fans: manifold, consistently and outwardly oriented meshes of small triangles over sampled
spheres and tori (against the analytic normals and Euler characteristics), open patches, bad input."""
import numpy as np
import pytest

from splatview.algorithms.core.datasets import DatasetError, PointCloud, TriangleMesh
from splatview.algorithms.core.progress import Cancelled, CancelToken
from splatview.algorithms.reconstruct.common import spacing
from splatview.algorithms.reconstruct.local_delaunay import local_delaunay, local_delaunay_arrays
from splatview.assets.surfaces import sphere_cloud, torus_cloud


def _edge_stats(faces):
    d = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2).astype(np.int64)
    e = np.sort(d, axis=1)
    uniq, inv, count = np.unique(e, axis=0, return_inverse=True, return_counts=True)
    # an edge of two faces is consistently oriented when they traverse it in opposite directions
    fwd = d[:, 0] < d[:, 1]
    two = count[inv] == 2
    s = np.bincount(inv[two], fwd[two].astype(int), len(uniq))
    consistent = (s[count == 2] == 1).mean()
    return uniq, count, consistent


def _check_surface(points, faces, normals, chi_true, *, max_boundary=0.02, chi_tol=0.01):
    uniq, count, consistent = _edge_stats(faces)
    assert (count > 2).sum() == 0                              # no non-manifold edge
    assert (count == 1).mean() < max_boundary                  # few boundary edges
    assert consistent > 0.999                                  # consistently oriented
    fn = np.cross(points[faces[:, 1]] - points[faces[:, 0]], points[faces[:, 2]] - points[faces[:, 0]])
    agree = np.einsum("ij,ij->i", fn, normals[faces].sum(axis=1)) > 0
    assert agree.mean() > 0.995                                # outward, against the analytic normals
    length = np.linalg.norm(points[uniq[:, 0]] - points[uniq[:, 1]], axis=1)
    assert length.max() < 10 * spacing(points)                # small triangles only
    v = len(np.unique(faces))
    assert v > 0.99 * len(points)
    assert abs(v - len(uniq) + len(faces) - chi_true) < chi_tol * len(points)


def test_sphere_sampling_closed_manifold_outward():
    cloud = sphere_cloud(20000, radius=1.5, seed=2)
    p = np.asarray(cloud.points, np.float64)
    faces = local_delaunay_arrays(p, k=20)
    assert faces.dtype == np.int32 and faces.shape[1] == 3
    _check_surface(p, faces, np.asarray(cloud.normals, np.float64), 2)


def test_torus_sampling_genus1_outward():
    cloud = torus_cloud(20000, seed=1)
    p = np.asarray(cloud.points, np.float64)
    faces = local_delaunay_arrays(p, k=20)
    _check_surface(p, faces, np.asarray(cloud.normals, np.float64), 0)


@pytest.mark.parametrize("k, max_boundary, chi_tol", [(15, 0.04, 0.04), (40, 0.01, 0.01)])
def test_other_neighbourhood_sizes(k, max_boundary, chi_tol):
    cloud = torus_cloud(10000, seed=4)
    p = np.asarray(cloud.points, np.float64)
    faces = local_delaunay_arrays(p, k=k)
    _check_surface(p, faces, np.asarray(cloud.normals, np.float64), 0, max_boundary=max_boundary, chi_tol=chi_tol)


def test_given_normals_decide_the_side():
    cloud = sphere_cloud(5000, seed=3)
    p = np.asarray(cloud.points, np.float64)
    inward = -np.asarray(cloud.normals, np.float64)
    faces = local_delaunay_arrays(p, inward, k=20)
    fn = np.cross(p[faces[:, 1]] - p[faces[:, 0]], p[faces[:, 2]] - p[faces[:, 0]])
    assert (np.einsum("ij,ij->i", fn, p[faces].mean(axis=1)) < 0).mean() > 0.995


def test_open_patch_boundary_on_the_rim():
    rng = np.random.default_rng(0)
    xy = rng.uniform(-1, 1, size=(8000, 2))
    p = np.c_[xy, 0.05 * np.sin(2 * xy[:, 0])]
    faces = local_delaunay_arrays(p, k=20)
    uniq, count, consistent = _edge_stats(faces)
    assert (count > 2).sum() == 0 and consistent > 0.999
    h = spacing(p)
    far = np.abs(p[uniq, :2]).max(axis=2).min(axis=1)           # nearer end's distance to the border
    on_rim = far > 1 - 4 * h
    assert (count[~on_rim] == 1).mean() < 0.015                  # few holes inside
    rim_edges = (count[on_rim] == 1).sum()
    assert rim_edges > 8 / (4 * h)                               # the rim (length 8) is open
    v = len(np.unique(faces))
    assert abs(v - len(uniq) + len(faces) - 1) < 0.01 * len(p)       # a disc


def test_wrapper_mesh_keeps_the_points():
    cloud = sphere_cloud(3000, seed=5)
    mesh = local_delaunay(cloud, k=16)
    assert isinstance(mesh, TriangleMesh)
    assert np.array_equal(mesh.points, cloud.points) and mesh.n_faces > 5000
    bare = local_delaunay(PointCloud(cloud.points))
    assert bare.n_faces > 5000


def test_cancel_is_honoured():
    tok = CancelToken()
    tok.cancel()
    with pytest.raises(Cancelled):
        local_delaunay_arrays(np.asarray(sphere_cloud(500).points), cancel=tok)


def test_bad_input_raises():
    p = np.asarray(sphere_cloud(200, seed=0).points, np.float64)
    bad = p.copy()
    bad[3, 2] = np.inf
    with pytest.raises(DatasetError, match="3"):
        local_delaunay_arrays(bad)
    for k in (2, 1000, 2.5, True):
        with pytest.raises(DatasetError, match="k"):
            local_delaunay_arrays(p, k=k)
    with pytest.raises(DatasetError):
        local_delaunay_arrays(p[:3])
    with pytest.raises(DatasetError):
        local_delaunay_arrays(p, np.zeros_like(p))
    with pytest.raises(DatasetError):
        local_delaunay_arrays(p, np.ones((5, 3)))
    with pytest.raises(DatasetError):
        local_delaunay_arrays(p[:, :2])


def test_bunny_sample_manifold(shared_data):
    from splatview import read
    from splatview.algorithms.points.sampling import sample_surface

    pts = np.asarray(sample_surface(read(shared_data / "stanford-bunny.obj"), 20000, seed=0).points, np.float64)
    faces = local_delaunay_arrays(pts, k=20)
    uniq, count, consistent = _edge_stats(faces)
    assert (count > 2).sum() == 0
    assert (count == 1).mean() < 0.03
    assert consistent > 0.995

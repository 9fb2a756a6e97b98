"""Alpha shapes: closed, edge-manifold, outward boundaries on analytic surfaces; the convex hull at alpha = inf
(against scipy's Qhull); 2-D boundary loops; the suggested alpha; bad input."""
import numpy as np
import pytest
from scipy.spatial import ConvexHull

from splatview.algorithms.core.datasets import DatasetError, PointCloud, TriangleMesh, UnstructuredGrid
from splatview.algorithms.core.progress import Cancelled, CancelToken
from splatview.algorithms.reconstruct.alpha import alpha_shape, alpha_shape_arrays, suggest_alpha
from splatview.algorithms.reconstruct.common import spacing
from splatview.assets.surfaces import sphere_cloud, torus_cloud


def _edges(faces):
    e = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2).astype(np.int64), axis=1)
    return np.unique(e, axis=0, return_counts=True)


def _directed_edges_unique(faces) -> bool:
    d = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2).astype(np.int64)
    return len(np.unique(d, axis=0)) == len(d)


def _signed_volume(points, faces):
    a, b, c = (points[faces[:, i]] for i in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def _check_closed_manifold(shape, chi):
    edges, count = _edges(shape.faces)
    assert count.min() == 2 and count.max() == 2                 # closed and edge-manifold
    assert _directed_edges_unique(shape.faces)                     # consistently oriented
    assert len(shape.points) - len(edges) + len(shape.faces) == chi


def test_sphere_sample_closed_manifold_genus0_outward():
    pts = np.asarray(sphere_cloud(5000, radius=2.0, seed=4).points, np.float64)
    shape = alpha_shape_arrays(pts, 5 * spacing(pts))
    _check_closed_manifold(shape, 2)
    assert np.abs(np.linalg.norm(shape.points, axis=1) - 2.0).max() < 1e-5    # vertices on the sphere
    assert len(np.unique(shape.vertex_index)) == 5000                          # every sample used
    n = np.cross(shape.points[shape.faces[:, 1]] - shape.points[shape.faces[:, 0]],
                 shape.points[shape.faces[:, 2]] - shape.points[shape.faces[:, 0]])
    centre = shape.points[shape.faces].mean(axis=1)
    assert (np.einsum("ij,ij->i", n, centre) > 0).mean() > 0.999              # normals away from the centre
    assert _signed_volume(shape.points, shape.faces) == pytest.approx(4 / 3 * np.pi * 8, rel=0.02)


def test_torus_sample_all_solid_closed_genus1():
    cloud = torus_cloud(20000, major_radius=1.0, minor_radius=0.35, seed=1)
    pts = np.asarray(cloud.points, np.float64)
    shape = alpha_shape_arrays(pts, sliver_quality=0.0)
    assert shape.alpha == pytest.approx(suggest_alpha(pts))
    _check_closed_manifold(shape, 0)
    q = shape.points
    tube = np.hypot(np.hypot(q[:, 0], q[:, 1]) - 1.0, q[:, 2])
    assert np.abs(tube - 0.35).max() < 1e-5
    assert _signed_volume(q, shape.faces) == pytest.approx(2 * np.pi ** 2 * 1.0 * 0.35 ** 2, rel=0.03)


def test_torus_sample_default_manifold_nearly_closed():
    cloud = torus_cloud(20000, major_radius=1.0, minor_radius=0.35, seed=1)
    pts = np.asarray(cloud.points, np.float64)
    shape = alpha_shape_arrays(pts)
    edges, count = _edges(shape.faces)
    assert count.max() == 2 and (count == 1).mean() < 0.005
    assert _directed_edges_unique(shape.faces)
    assert abs(len(shape.points) - len(edges) + len(shape.faces)) < 0.005 * len(pts)
    n = np.cross(shape.points[shape.faces[:, 1]] - shape.points[shape.faces[:, 0]],
                 shape.points[shape.faces[:, 2]] - shape.points[shape.faces[:, 0]])
    truth = np.asarray(cloud.normals, np.float64)[shape.vertex_index[shape.faces]].sum(axis=1)
    assert (np.einsum("ij,ij->i", n, truth) > 0).mean() > 0.999        # outward


def test_infinite_alpha_is_the_convex_hull():
    pts = np.random.default_rng(2).normal(size=(2000, 3))
    shape = alpha_shape_arrays(pts, np.inf)
    hull = ConvexHull(pts)
    ours = {tuple(sorted(f)) for f in shape.vertex_index[shape.faces]}
    theirs = {tuple(sorted(f)) for f in hull.simplices}
    assert ours == theirs
    assert shape.n_split == 0
    assert _signed_volume(shape.points, shape.faces) == pytest.approx(hull.volume, rel=1e-9)


def test_tiny_alpha_gives_nothing():
    pts = np.random.default_rng(3).uniform(size=(3000, 3))
    shape = alpha_shape_arrays(pts, 0.05 * spacing(pts))
    assert len(shape.faces) == 0 and len(shape.simplices) == 0


def test_pinched_solids_are_split_into_manifold_sheets():
    # two solid cubes of (jittered) grid points sharing one corner point: the solid pinches there
    g = np.stack(np.meshgrid(*[np.arange(5.0)] * 3, indexing="ij"), -1).reshape(-1, 3)
    pts = np.unique(np.concatenate([g, g + 4.0]), axis=0)
    pts = pts + np.random.default_rng(5).normal(scale=1e-3, size=pts.shape)
    shape = alpha_shape_arrays(pts, 1.0)
    edges, count = _edges(shape.faces)
    assert count.max() == 2 and count.min() == 2
    assert _directed_edges_unique(shape.faces)
    assert 2 * 64.0 * 0.98 < _signed_volume(shape.points, shape.faces) < 2 * 64.0 * 1.05


def test_annulus_2d_boundary_is_two_loops():
    rng = np.random.default_rng(7)
    r = np.sqrt(rng.uniform(0.25, 1.0, 6000))
    t = rng.uniform(0, 2 * np.pi, 6000)
    # the boundary circles sampled densely so the loops lie on them
    k = np.arange(400) * 2 * np.pi / 400
    xy = np.concatenate([np.c_[r * np.cos(t), r * np.sin(t)], np.c_[np.cos(k), np.sin(k)],
                         0.5 * np.c_[np.cos(k[::2]), np.sin(k[::2])]])
    shape = alpha_shape_arrays(xy)
    e = shape.faces
    assert np.bincount(e[:, 0], minlength=len(shape.points)).max() == 1      # each vertex starts one edge
    assert np.bincount(e[:, 1], minlength=len(shape.points)).max() == 1      # and ends one: simple loops
    # loops: follow next edges
    nxt = np.full(len(shape.points), -1)
    nxt[e[:, 0]] = e[:, 1]
    seen = np.zeros(len(shape.points), bool)
    loops = []
    for v in e[:, 0]:
        if seen[v]:
            continue
        n = 0
        while not seen[v]:
            seen[v] = True
            v = nxt[v]
            n += 1
        loops.append(n)
    assert len(loops) == 2
    rad = np.linalg.norm(shape.points, axis=1)
    assert np.all((np.abs(rad - 1.0) < 0.01) | (np.abs(rad - 0.5) < 0.01))
    p = xy[shape.simplices]
    area = 0.5 * ((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
                  - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0]))
    assert (area > 0).all()
    assert area.sum() == pytest.approx(np.pi * 0.75, rel=0.01)


def test_suggest_alpha_is_scale_covariant():
    pts = np.asarray(torus_cloud(5000, seed=3).points, np.float64)
    a = suggest_alpha(pts)
    assert a > 0
    assert suggest_alpha(pts * 3.0 + 7.0) == pytest.approx(3.0 * a, rel=1e-6)
    assert suggest_alpha(pts[:, :2] * 0.5) > 0


def test_wrappers_3d_mesh_and_2d_grid():
    cloud = sphere_cloud(3000, seed=1)
    mesh = alpha_shape(cloud)
    assert isinstance(mesh, TriangleMesh) and mesh.n_faces > 0
    src = mesh.point_data["source_index"]
    assert np.allclose(mesh.points, np.asarray(cloud.points)[src])
    flat = np.random.default_rng(0).uniform(size=(500, 3))
    flat[:, 2] = 0.25
    grid = alpha_shape(PointCloud(flat))
    assert isinstance(grid, UnstructuredGrid)
    assert set(np.unique(grid.cell_data["boundary"])) == {0, 1}
    grid2 = alpha_shape(PointCloud(np.c_[flat[:, :2], np.random.default_rng(1).uniform(size=500)]), dims=2)
    assert isinstance(grid2, UnstructuredGrid)


def test_cancel_is_honoured():
    tok = CancelToken()
    tok.cancel()
    with pytest.raises(Cancelled):
        alpha_shape_arrays(np.random.default_rng(0).uniform(size=(500, 3)), 0.3, cancel=tok)


def test_bad_sliver_quality_raises():
    with pytest.raises(DatasetError, match="sliver_quality"):
        alpha_shape_arrays(np.random.default_rng(0).uniform(size=(100, 3)), 1.0, sliver_quality=2.0)


@pytest.mark.parametrize("alpha", [0.0, -1.0, float("nan"), "big"])
def test_bad_alpha_raises(alpha):
    with pytest.raises(DatasetError, match="alpha"):
        alpha_shape_arrays(np.random.default_rng(0).uniform(size=(100, 3)), alpha)


def test_bad_points_raise():
    pts = np.random.default_rng(0).uniform(size=(100, 3))
    pts[7, 1] = np.nan
    with pytest.raises(DatasetError, match="7"):
        alpha_shape_arrays(pts, 1.0)
    plane = np.random.default_rng(0).uniform(size=(100, 2))
    tilted = np.c_[plane, plane @ [0.3, -0.2] + 1.0]
    with pytest.raises(DatasetError, match="coplanar"):
        alpha_shape_arrays(tilted, 1.0)
    with pytest.raises(DatasetError):
        alpha_shape_arrays(np.zeros((10, 4)), 1.0)
    with pytest.raises(DatasetError):
        alpha_shape_arrays(np.zeros((3, 3)), 1.0)


def test_bunny_no_nonmanifold_edges(shared_data):
    from splatview import read
    from splatview.algorithms.points.sampling import sample_surface

    pts = np.asarray(sample_surface(read(shared_data / "stanford-bunny.obj"), 20000, seed=0).points, np.float64)
    shape = alpha_shape_arrays(pts)
    edges, count = _edges(shape.faces)
    assert count.max() == 2                              # no edge in more than two triangles
    assert _directed_edges_unique(shape.faces)
    # the same faces on the input points (what Open3D returns) are not manifold: the splitting mattered
    _, raw = _edges(shape.vertex_index[shape.faces])
    assert (raw > 2).any()
    assert len(np.unique(shape.vertex_index)) > 0.9 * len(pts)

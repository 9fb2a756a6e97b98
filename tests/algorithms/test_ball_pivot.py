"""Ball pivoting: closed manifold meshes of analytic samplings (sphere, torus of genus 1), orientation
against the analytic normals, cospherical grids, several radii over a density change, bad input, cancel."""
from __future__ import annotations

import numpy as np
import pytest

from splatview.algorithms.core.datasets import DatasetError, PointCloud, TriangleMesh
from splatview.algorithms.core.progress import Cancelled, CancelToken
from splatview.algorithms.reconstruct.ball_pivot import MAX_RADII, ball_pivot, ball_pivot_arrays, suggest_radii
from splatview.assets.surfaces import sphere_cloud, torus_cloud


def _edges(faces):
    """Undirected edges with their triangle counts, and the number of repeated directed edges."""
    f = np.asarray(faces, np.int64)
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    und, count = np.unique(np.sort(directed, axis=1), axis=0, return_counts=True)
    _, dcount = np.unique(directed, axis=0, return_counts=True)
    return und, count, int((dcount > 1).sum())


def _euler(faces):
    und, _, _ = _edges(faces)
    return len(np.unique(faces)) - len(und) + len(faces)


def _arrays(cloud):
    return np.asarray(cloud.points, np.float64), np.asarray(cloud.normals, np.float64)


def test_uniform_sphere_sampling_gives_a_closed_manifold_outward_mesh():
    p, n = _arrays(sphere_cloud(15_000, radius=1.0, seed=4))
    radii = suggest_radii(p)
    faces = ball_pivot_arrays(p, n, radii)
    assert faces.dtype == np.int32 and faces.shape[1] == 3
    und, count, repeated = _edges(faces)
    assert (count == 2).all()                       # closed, edge-manifold
    assert repeated == 0                            # neighbours traverse their shared edge oppositely
    assert _euler(faces) == 2                       # a sphere
    assert len(np.unique(faces)) == len(p)          # every sample is a vertex
    a, b, c = p[faces[:, 0]], p[faces[:, 1]], p[faces[:, 2]]
    normal = np.cross(b - a, c - a)
    centroid = (a + b + c) / 3.0
    assert (np.einsum("ij,ij->i", normal, centroid) > 0).all()   # outward, as the analytic normals
    lengths = np.linalg.norm(p[und[:, 0]] - p[und[:, 1]], axis=1)
    assert lengths.max() <= 2.0 * max(radii) * (1 + 1e-9)       # an edge is a chord of a ball
    assert np.median(lengths) < 0.05                             # about the sampling's spacing (~0.015)


def test_torus_closes_with_genus_one():
    p, n = _arrays(torus_cloud(20_000, major_radius=1.0, minor_radius=0.35, seed=3))
    faces = ball_pivot_arrays(p, n)
    _, count, repeated = _edges(faces)
    assert (count == 2).all() and repeated == 0
    assert _euler(faces) == 0                       # genus 1
    # orientation against the analytic normal at the centroid
    c = p[faces].mean(axis=1)
    ring = c.copy()
    ring[:, 2] = 0
    ring *= 1.0 / np.linalg.norm(ring, axis=1)[:, None]
    outward = c - ring
    normal = np.cross(p[faces[:, 1]] - p[faces[:, 0]], p[faces[:, 2]] - p[faces[:, 0]])
    assert (np.einsum("ij,ij->i", normal, outward) > 0).all()


def test_cospherical_grid_is_triangulated_completely():
    # a 40 x 40 unit grid: every square's four corners are cospherical for every ball through three of them
    g = np.stack(np.meshgrid(np.arange(40.0), np.arange(40.0), [0.0]), axis=-1).reshape(-1, 3)
    up = np.tile([0.0, 0.0, 1.0], (len(g), 1))
    faces = ball_pivot_arrays(g, up, [1.0])
    assert len(faces) == 2 * 39 * 39
    und, count, repeated = _edges(faces)
    assert (count <= 2).all() and repeated == 0
    assert int((count == 1).sum()) == 4 * 39        # only the square's outline is open
    normal = np.cross(g[faces[:, 1]] - g[faces[:, 0]], g[faces[:, 2]] - g[faces[:, 0]])
    assert (normal[:, 2] > 0).all()                 # counter-clockwise seen from the normals' side
    lengths = np.linalg.norm(g[und[:, 0]] - g[und[:, 1]], axis=1)
    assert lengths.max() <= np.sqrt(2) + 1e-9


def test_several_radii_fill_a_sampling_with_a_density_change():
    # density grows 9x from the south pole to the north pole
    p, n = _arrays(sphere_cloud(15_000, seed=5, nonuniform=8.0))
    radii = suggest_radii(p)
    assert len(radii) > 3 and all(b > a for a, b in zip(radii, radii[1:]))
    one = ball_pivot_arrays(p, n, radii[:1], hole_size=0)
    _, count1, _ = _edges(one)
    several = ball_pivot_arrays(p, n, radii, hole_size=0)
    _, count, repeated = _edges(several)
    open1 = (count1 == 1).mean()
    assert open1 > 0.03                             # one small radius leaves the sparse half open
    assert (count == 1).mean() < 0.1 * open1
    assert (count <= 2).all() and repeated == 0
    # the holes that one radius leaves are in the sparse (southern) half
    und1, _, _ = _edges(one)
    z = p[und1[count1 == 1]].mean(axis=1)[:, 2]
    assert np.mean(z < 0) > 0.7


def test_hole_closing_closes_small_holes_only():
    p, n = _arrays(sphere_cloud(8_000, seed=6))
    cut = p[:, 2] < 0.9                             # a cap removed: a hole of perimeter ~2.7
    p, n = p[cut], n[cut]
    faces = ball_pivot_arrays(p, n)
    und, count, repeated = _edges(faces)
    assert (count <= 2).all() and repeated == 0
    rim = und[count == 1]
    # what stays open is the cut's rim
    assert len(rim) > 30 and np.abs(p[rim].mean(axis=1)[:, 2] - 0.9).max() < 0.05


def test_wrapper_keeps_input_points_attributes_and_estimates_missing_normals():
    cloud = sphere_cloud(6_000, radius=2.0, seed=7)
    mesh = ball_pivot(cloud)
    assert isinstance(mesh, TriangleMesh)
    src = np.asarray(mesh.point_data["source_index"])
    np.testing.assert_array_equal(mesh.points, cloud.points[src])   # vertices are the input points exactly
    np.testing.assert_array_equal(mesh.point_data["u"], cloud.point_data["u"][src])
    assert np.abs(np.linalg.norm(mesh.points.astype(np.float64), axis=1) - 2.0).max() < 1e-5
    bare = ball_pivot(PointCloud(cloud.points))                    # normals estimated and oriented
    _, count, repeated = _edges(bare.faces)
    assert repeated == 0 and (count == 1).mean() < 0.01
    v = bare.points.astype(np.float64)
    normal = np.cross(v[bare.faces[:, 1]] - v[bare.faces[:, 0]], v[bare.faces[:, 2]] - v[bare.faces[:, 0]])
    assert (np.einsum("ij,ij->i", normal, v[bare.faces].mean(axis=1)) > 0).mean() > 0.99


def test_duplicates_are_used_once():
    p, n = _arrays(sphere_cloud(3_000, seed=8))
    faces = ball_pivot_arrays(np.vstack([p, p[:500]]), np.vstack([n, n[:500]]))
    assert faces.max() < len(p)
    _, count, _ = _edges(faces)
    assert (count == 2).all()


@pytest.mark.parametrize("radii, match", [
    ([0.0], "positive"), ([-1.0], "positive"), ([np.nan], "positive"), ([np.inf], "positive"), ([], "at least"),
    (list(np.linspace(0.1, 0.2, MAX_RADII + 1)), "at most"), (["a"], "numbers"),
    ([1e-12], "too small"), ([50.0], "too large"),
])
def test_bad_radii_are_refused(radii, match):
    p, n = _arrays(sphere_cloud(2_000, seed=9))
    with pytest.raises(DatasetError, match=match):
        ball_pivot_arrays(p, n, radii)


def test_bad_input_is_refused():
    p, n = _arrays(sphere_cloud(500, seed=10))
    bad = p.copy()
    bad[3, 1] = np.nan
    with pytest.raises(DatasetError, match="non-finite"):
        ball_pivot_arrays(bad, n)
    with pytest.raises(DatasetError, match="no normals"):
        ball_pivot_arrays(p, None)
    with pytest.raises(DatasetError, match="shape"):
        ball_pivot_arrays(p, n[:-1])
    with pytest.raises(DatasetError, match="at least 3"):
        ball_pivot_arrays(p[:2], n[:2], [0.1])
    with pytest.raises(DatasetError, match="hole_size"):
        ball_pivot_arrays(p, n, hole_size=-1)


def test_progress_and_cancel():
    p, n = _arrays(sphere_cloud(20_000, seed=11))
    seen = []
    ball_pivot_arrays(p, n, progress=lambda f, m: seen.append(f))
    assert len(seen) > 3 and seen[-1] == 1.0 and all(b >= a for a, b in zip(seen, seen[1:]))
    token = CancelToken()
    calls = []

    def stop(f, m):
        calls.append(f)
        if len(calls) == 2:
            token.cancel()

    with pytest.raises(Cancelled):
        ball_pivot_arrays(p, n, progress=stop, cancel=token)
    assert len(calls) == 2                          # stopped at the next report


def test_bunny_sampling_is_nearly_closed_and_oriented_as_its_normals(shared_data):
    from splatview import read
    from splatview.algorithms.points.sampling import sample_surface

    cloud = sample_surface(read(shared_data / "stanford-bunny.obj"), 60_000, seed=0)
    p, n = _arrays(cloud)
    faces = ball_pivot_arrays(p, n)
    und, count, repeated = _edges(faces)
    assert (count <= 2).all() and repeated == 0
    assert (count == 1).mean() < 0.005             # the scan's own holes in the base are most of it
    normal = np.cross(p[faces[:, 1]] - p[faces[:, 0]], p[faces[:, 2]] - p[faces[:, 0]])
    agree = np.einsum("ij,ij->i", normal, n[faces].sum(axis=1)) > 0
    assert agree.all()


def test_fewer_open_edges_than_open3d_on_a_closed_mesh_sampling():
    o3d = pytest.importorskip("open3d")
    from splatview.algorithms.points.sampling import sample_surface
    from splatview.assets.surfaces import torus_mesh

    cloud = sample_surface(torus_mesh(nu=128, nv=64), 15_000, seed=1)
    p, n = _arrays(cloud)
    radii = suggest_radii(p)
    _, ours, _ = _edges(ball_pivot_arrays(p, n, radii))
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(p))
    pcd.normals = o3d.utility.Vector3dVector(n)
    ref = o3d.geometry.TriangleMesh.create_from_point_cloud_ball_pivoting(pcd, o3d.utility.DoubleVector(radii))
    _, theirs, _ = _edges(np.asarray(ref.triangles))
    assert (ours == 1).mean() < 0.5 * (theirs == 1).mean()


def test_coincident_points_are_refused():
    p = np.repeat([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], 10, axis=0)
    with pytest.raises(DatasetError, match="distinct"):
        ball_pivot_arrays(p, np.tile([0.0, 0.0, 1.0], (len(p), 1)))


def test_tiny_clouds_get_their_triangles():
    tri = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    up = np.tile([0.0, 0.0, 1.0], (3, 1))
    np.testing.assert_array_equal(np.sort(ball_pivot_arrays(tri, up), axis=None), [0, 1, 2])
    f = ball_pivot_arrays(tri, -up)                 # seen from below: the other orientation
    n = np.cross(tri[f[0, 1]] - tri[f[0, 0]], tri[f[0, 2]] - tri[f[0, 0]])
    assert n[2] < 0
    square = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    faces = ball_pivot_arrays(square, np.tile([0.0, 0.0, 1.0], (4, 1)))
    assert len(faces) == 2 and len(np.unique(faces)) == 4

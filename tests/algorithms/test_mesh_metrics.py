"""Mesh metrics against independent truth: Euler characteristics of known surfaces, hand-built faults
(holes, bowties, fins, flipped faces), distances against a brute-force point-triangle formula written here
(projection onto the plane, else the nearest side) and analytic offsets, Chamfer of scaled copies."""
from __future__ import annotations

import numpy as np
import pytest

from splatview.algorithms.core.datasets import DatasetError, PointCloud, TriangleMesh
from splatview.algorithms.points.sampling import sample_surface
from splatview.algorithms.reconstruct.metrics import compare, mesh_metrics, point_mesh_distance
from splatview.assets.surfaces import sphere_mesh, torus_mesh

# ----------------------------------------------------------------------------- independent truth


def _segment_closest(p, a, b):
    """(P, T, 3) closest points on segments a-b (T,) to points p (P,)."""
    u = b - a                                                    # (T, 3)
    uu = np.einsum("ij,ij->i", u, u)
    t = np.einsum("ptj,tj->pt", p[:, None, :] - a[None], u) / np.where(uu > 0, uu, 1.0)
    t = np.clip(np.where(uu > 0, t, 0.0), 0.0, 1.0)
    return a[None] + t[..., None] * u[None]


def _brute_force(p, v, f):
    """Distance from every point to every triangle (P, T) and the closest points (P, T, 3): the projection
    onto the triangle's plane when its barycentric coordinates are all >= 0, else the nearest of the sides."""
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    cands = [_segment_closest(p, a, b), _segment_closest(p, b, c), _segment_closest(p, c, a)]
    n = np.cross(b - a, c - a)
    nn = np.einsum("ij,ij->i", n, n)
    ok = nn > 1e-30
    nu = n / np.sqrt(np.where(ok, nn, 1.0))[:, None]
    h = np.einsum("ptj,tj->pt", p[:, None, :] - a[None], nu)
    q = p[:, None, :] - h[..., None] * nu[None]                  # projection onto the plane
    # barycentric coordinates of q by sub-triangle areas along n
    def area(x, y, z):
        return np.einsum("ptj,tj->pt", np.cross(y - x, z - x), n) / np.where(ok, nn, 1.0)
    A, B, C = (np.broadcast_to(x[None], q.shape) for x in (a, b, c))
    inside = (area(q, B, C) >= 0) & (area(A, q, C) >= 0) & (area(A, B, q) >= 0) & ok[None]
    cands.append(np.where(inside[..., None], q, np.inf))
    stack = np.stack(cands)                                      # (4, P, T, 3)
    d = np.linalg.norm(stack - p[None, :, None, :], axis=-1)
    d = np.where(np.isfinite(d), d, np.inf)
    k = d.argmin(axis=0)
    best = np.take_along_axis(d, k[None], 0)[0]
    pts = np.take_along_axis(stack, k[None, ..., None], 0)[0]
    return best, pts


def _grid_mesh(n=4, z=0.0):
    """An n x n grid of unit-square quads split into triangles on the plane at height z, counter-clockwise
    seen from +z; (n+1)^2 vertices, 2 n^2 faces, 4 n boundary edges."""
    x, y = np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0), indexing="ij")
    v = np.stack([x.ravel() / n, y.ravel() / n, np.full(x.size, z)], 1)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    p00 = (i * (n + 1) + j).ravel()
    p10, p01, p11 = p00 + n + 1, p00 + 1, p00 + n + 2
    f = np.concatenate([np.stack([p00, p10, p11], 1), np.stack([p00, p11, p01], 1)])
    return v, f


# ----------------------------------------------------------------------------- topology


def test_closed_sphere_has_no_boundary_and_genus_zero():
    m = mesh_metrics(sphere_mesh(3))
    assert m["triangles"] == 20 * 4**3 and m["vertices"] == 10 * 4**3 + 2
    assert m["edges"] == 3 * m["triangles"] // 2
    assert m["boundary_edges"] == 0 and m["nonmanifold_edges"] == 0 and m["nonmanifold_vertices"] == 0
    assert m["closed"] and m["watertight"] and m["oriented"] and m["misoriented_edges"] == 0
    assert m["euler_characteristic"] == 2 and m["genus"] == 0 and m["components"] == 1
    assert m["degenerate_faces"] == 0


def test_torus_has_genus_one_and_its_area():
    t = torus_mesh(1.0, 0.35, nu=64, nv=32)
    m = mesh_metrics(t)
    assert m["genus"] == 1 and m["euler_characteristic"] == 0 and m["watertight"] and m["oriented"]
    assert m["area"] == pytest.approx(4 * np.pi**2 * 1.0 * 0.35, rel=0.01)   # inscribed grid: slightly less


def test_genus_is_summed_over_components():
    s, t = sphere_mesh(1), torus_mesh(nu=12, nv=8, center=5.0)
    v = np.concatenate([s.points, t.points])
    f = np.concatenate([s.faces, t.faces + s.n_points])
    m = mesh_metrics((v, f))
    assert m["components"] == 2 and m["genus"] == 1 and m["euler_characteristic"] == 2


def test_removed_face_leaves_three_boundary_edges():
    s = sphere_mesh(2)
    m = mesh_metrics((s.points, s.faces[1:]))
    assert m["boundary_edges"] == 3 and not m["closed"] and not m["watertight"]
    assert m["genus"] is None and m["oriented"] and m["nonmanifold_vertices"] == 0


def test_open_grid_counts_boundary_and_euler():
    v, f = _grid_mesh(5)
    m = mesh_metrics((v, f))
    assert m["boundary_edges"] == 20 and m["euler_characteristic"] == 1 and m["components"] == 1
    assert m["min_angle"] == pytest.approx(45.0) and m["max_angle"] == pytest.approx(90.0)


def test_bowtie_of_two_fans_has_one_nonmanifold_vertex():
    # two fans of two triangles each around vertex 0, touching only there
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [-1, 0, 0], [-1, -1, 0], [0, -1, 0]], float)
    f = np.array([[0, 1, 2], [0, 2, 3], [0, 4, 5], [0, 5, 6]])
    m = mesh_metrics((v, f))
    assert m["nonmanifold_vertices"] == 1 and m["nonmanifold_edges"] == 0 and m["components"] == 1
    # one fan alone is manifold
    assert mesh_metrics((v, f[:2]))["nonmanifold_vertices"] == 0


def test_two_closed_cones_touching_at_their_tips():
    # two tetrahedra sharing one vertex: closed and edge-manifold, but the shared vertex has two fans
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, 0, 0], [0, -1, 0], [0, 0, -1]], float)
    tet = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    f = np.concatenate([tet, np.where(tet == 0, 0, tet + 3)])
    m = mesh_metrics((v, f))
    assert m["boundary_edges"] == 0 and m["nonmanifold_edges"] == 0 and m["watertight"]
    assert m["nonmanifold_vertices"] == 1 and m["genus"] is None


def test_three_faces_on_one_edge_make_one_nonmanifold_edge():
    v = np.array([[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0], [0.5, 0, 1]], float)
    f = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    m = mesh_metrics((v, f))
    assert m["nonmanifold_edges"] == 1 and m["boundary_edges"] == 6 and m["nonmanifold_vertices"] == 0
    assert not m["watertight"]


def test_flipped_face_is_not_oriented_but_keeps_the_topology():
    s = sphere_mesh(2)
    f = s.faces.copy()
    f[7] = f[7, ::-1]
    m = mesh_metrics((s.points, f))
    assert not m["oriented"] and m["misoriented_edges"] == 3
    assert m["watertight"] and m["genus"] == 0


def test_angles_aspect_histogram_and_degenerate_faces():
    # an equilateral triangle, a right isosceles one, a 1 x 20 sliver, a collinear and a repeated-id face
    h = np.sqrt(3) / 2
    v = np.array([[0, 0, 0], [1, 0, 0], [0.5, h, 0],
                  [0, 0, 1], [1, 0, 1], [0, 1, 1],
                  [0, 0, 2], [20, 0, 2], [0, 1, 2],
                  [0, 0, 3], [1, 0, 3], [2, 0, 3]], float)
    f = np.array([[0, 1, 2], [3, 4, 5], [6, 7, 8], [9, 10, 11], [0, 0, 1]])
    m = mesh_metrics((v, f))
    assert m["degenerate_faces"] == 2
    assert m["min_angle"] == pytest.approx(np.degrees(np.arctan(1 / 20)))
    assert m["max_angle"] == pytest.approx(90.0)
    # aspect l_max (l0 + l1 + l2) / (4 sqrt 3 A): 1; (sqrt2 + 1) / sqrt3 = 1.39; sliver ~ 2 * 20 * 20 / (4 sqrt3 * 10)
    sl = np.hypot(20, 1)
    sliver = sl * (sl + 21) / (4 * np.sqrt(3) * 10)
    assert 10 < sliver < 100
    hist = m["aspect_histogram"]
    edges = hist["edges"]
    assert len(hist["counts"]) == len(edges) - 1 and edges[-1] == np.inf
    expect = np.zeros(len(edges) - 1, int)
    for r in (1.0, (np.sqrt(2) + 1) / np.sqrt(3), sliver):
        expect[np.searchsorted(edges, r, side="right") - 1] += 1
    assert hist["counts"] == expect.tolist()


@pytest.mark.parametrize("bad, words", [
    ((np.zeros((3, 3)), np.zeros((0, 3), int)), "no triangles"),
    ((np.array([[0, 0, 0], [1, 0, np.nan], [0, 1, 0]]), np.array([[0, 1, 2]])), "not finite"),
    ((np.eye(3), np.array([[0, 1, 3]])), "out of range"),
    ((np.eye(3), np.array([[0, 1]])), "shape"),
    (PointCloud(np.eye(3)), "triangle mesh"),
    ("mesh.ply", "TriangleMesh"),
])
def test_mesh_metrics_rejects_bad_input(bad, words):
    with pytest.raises(DatasetError, match=words):
        mesh_metrics(bad)


# ----------------------------------------------------------------------------- point-mesh distance


def test_point_mesh_distance_matches_brute_force_on_random_triangles():
    rng = np.random.default_rng(4)
    s = sphere_mesh(2)
    v = s.points.astype(np.float64) + 0.05 * rng.standard_normal((s.n_points, 3))   # a bumpy closed mesh
    f = np.concatenate([s.faces, [[0, 1, 1]], [[2, 3, 4]]])                          # + degenerate faces
    v[4] = 0.5 * (v[2] + v[3])                                                       # face 2,3,4: collinear
    p = np.concatenate([rng.normal(size=(300, 3)) * 0.8, rng.normal(size=(300, 3)) * 2.0,
                        s.points[:50] + 1e-3 * rng.standard_normal((50, 3))])
    d, face, closest = point_mesh_distance(p, v, f)
    bd, bp = _brute_force(p, v, f)
    truth = bd.min(axis=1)
    np.testing.assert_allclose(d, truth, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(closest - p, axis=1), d, rtol=1e-9, atol=1e-12)
    # the closest point lies on the reported face
    on_face = np.linalg.norm(_brute_force(closest, v, f)[0][np.arange(len(p)), face], axis=-1)
    assert on_face.max() < 1e-9


def test_distance_to_a_plane_at_known_offsets():
    v, f = _grid_mesh(8)
    rng = np.random.default_rng(1)
    xy = rng.random((3000, 2))
    z = rng.uniform(-2, 2, 3000)
    d, face, closest = point_mesh_distance(np.column_stack([xy, z]), v, f)
    np.testing.assert_allclose(d, np.abs(z), atol=1e-12)
    np.testing.assert_allclose(closest[:, :2], xy, atol=1e-12)
    # beyond the edge x = 1: the distance to that side
    q = np.column_stack([1 + rng.random(500), rng.random(500), rng.uniform(-1, 1, 500)])
    d, _, closest = point_mesh_distance(q, v, f)
    np.testing.assert_allclose(d, np.hypot(q[:, 0] - 1, q[:, 2]), atol=1e-12)
    np.testing.assert_allclose(closest[:, 0], 1.0, atol=1e-12)


def test_distance_to_a_sphere_mesh_is_bounded_by_the_facet_depth():
    s = sphere_mesh(4)
    v, f = s.points.astype(np.float64), s.faces
    # each face plane's distance from the centre: the facets lie between that and the unit sphere
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    depth = 1.0 - np.abs(np.einsum("ij,ij->i", n / np.linalg.norm(n, axis=1)[:, None], v[f[:, 0]])).min()
    rng = np.random.default_rng(2)
    u = rng.normal(size=(20000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    r = rng.uniform(1.01, 1.5, len(u))
    d, _, _ = point_mesh_distance(u * r[:, None], v, f)
    assert np.all(d >= r - 1 - 1e-6) and np.all(d <= r - 1 + depth + 1e-6)
    r_in = rng.uniform(0.7, 0.95, 2000)
    d, _, _ = point_mesh_distance(u[:2000] * r_in[:, None], v, f)
    assert np.all(d >= 1 - r_in - depth - 1e-6) and np.all(d <= 1 - r_in + 1e-6)


def test_point_mesh_distance_edge_cases_and_errors():
    v, f = _grid_mesh(2)
    d, face, closest = point_mesh_distance(np.zeros((0, 3)), v, f)
    assert d.shape == (0,) and face.shape == (0,) and closest.shape == (0, 3)
    with pytest.raises(DatasetError, match="no triangles"):
        point_mesh_distance(np.zeros((2, 3)), v, np.zeros((0, 3), int))
    with pytest.raises(DatasetError, match="not finite"):
        point_mesh_distance(np.array([[0, 0, np.inf]]), v, f)
    with pytest.raises(DatasetError, match="shape"):
        point_mesh_distance(np.zeros((4, 2)), v, f)


# ----------------------------------------------------------------------------- compare


def test_chamfer_of_a_mesh_with_itself_is_zero():
    s = sphere_mesh(3)
    r = compare(s, s, samples=20000, seed=3)
    assert r["chamfer_abs"] < 1e-7 and r["hausdorff_abs"] < 1e-6
    assert r["normal_consistency"] == pytest.approx(1.0, abs=1e-9)


def test_chamfer_against_a_scaled_copy_is_the_offset():
    s = sphere_mesh(4)
    big = s.replace(points=s.points * 1.02)
    r = compare(s, big, samples=30000, seed=1)
    # facets sit between radius cos(facet angle) and 1: the offset is 0.02 times about 1
    assert r["chamfer_abs"] == pytest.approx(0.02, rel=0.01)
    assert r["hausdorff_abs"] == pytest.approx(0.02, rel=0.02)
    p = big.points.astype(np.float64)
    diag = np.linalg.norm(p.max(0) - p.min(0))
    assert r["chamfer"] == pytest.approx(r["chamfer_abs"] / diag) and r["diagonal"] == pytest.approx(diag)
    assert r["normal_consistency"] > 0.999


def test_compare_to_a_shifted_plane_is_the_shift():
    v, f = _grid_mesh(4)
    w = v.copy()
    w[:, 2] += 0.1
    r = compare((v, f), (w, f), samples=5000, seed=0)
    assert r["mean_to_reference"] == pytest.approx(0.1) and r["mean_from_reference"] == pytest.approx(0.1)
    assert r["hausdorff_abs"] == pytest.approx(0.1)


def test_hausdorff_catches_a_spike_too_thin_to_be_sampled():
    v, f = _grid_mesh(4)
    spike_v = np.concatenate([v, [[0.5, 0.5, 1.0], [0.5 + 1e-7, 0.5, 0.0]]])
    spike_f = np.concatenate([f, [[12, len(v), len(v) + 1]]])      # vertex 12 = (0.5, 0.5, 0), area 5e-8
    r = compare((spike_v, spike_f), (v, f), samples=2000, seed=0)
    assert r["max_to_reference"] == pytest.approx(1.0) and r["hausdorff_abs"] == pytest.approx(1.0)
    assert r["mean_to_reference"] < 1e-3 and r["max_from_reference"] < 1e-12


def test_compare_to_a_cloud_on_the_surface():
    s = sphere_mesh(3)
    cloud = sample_surface(s, 20000, seed=5)
    r = compare(s, cloud, samples=20000, seed=0)
    assert r["reference"] == "cloud" and r["reference_samples"] == 20000
    assert r["mean_from_reference"] < 1e-6                    # the cloud lies on the mesh
    pts = cloud.points.astype(np.float64)
    # mesh -> cloud goes to the nearest cloud point: positive, below the cloud's spacing
    assert 0 < r["mean_to_reference"] < 2 * np.sqrt(s.face_areas().sum() / len(pts))
    # cloud -> mesh pairs share the face; mesh -> cloud pairs may take a neighbouring face's point
    assert 0.99 < r["normal_consistency"] <= 1 + 1e-9
    assert compare(s, PointCloud(pts), samples=1000)["normal_consistency"] is None


def test_compare_rejects_bad_input():
    s = sphere_mesh(1)
    with pytest.raises(DatasetError, match="samples"):
        compare(s, s, samples=0)
    with pytest.raises(DatasetError, match="no triangles"):
        compare((np.eye(3), np.zeros((0, 3), int)), s)
    with pytest.raises(DatasetError, match="no surface"):
        compare(s, (np.zeros((3, 3)), np.array([[0, 1, 2]])))
    with pytest.raises(DatasetError, match="no points"):
        compare(s, PointCloud(np.zeros((0, 3))))
    with pytest.raises(DatasetError, match="triangle mesh"):
        compare(PointCloud(np.eye(3)), s)
    with pytest.raises(DatasetError, match="not finite"):
        compare(s, (np.array([[0, 0, 0], [1, 0, 0], [0, np.nan, 0]]), np.array([[0, 1, 2]])))
    assert isinstance(s, TriangleMesh)


def test_bunny_distance_matches_brute_force_on_a_subset(shared_data):
    from splatview.algorithms import io

    bunny = io.read(shared_data / "stanford-bunny.obj")
    v, f = bunny.points.astype(np.float64), bunny.faces
    cloud = sample_surface(bunny, 100_000, seed=0, noise=0.005)
    d, face, _ = point_mesh_distance(cloud.points, v, f)
    rng = np.random.default_rng(0)
    pick = rng.choice(len(d), 8, replace=False)
    truth = np.concatenate([_brute_force(cloud.points[[i]].astype(np.float64), v, f)[0].min(axis=1) for i in pick])
    np.testing.assert_allclose(d[pick], truth, rtol=1e-9, atol=1e-12)
    m = mesh_metrics(bunny)     # the data set's published counts
    assert m["triangles"] == 69451 and m["unused_vertices"] == 1113 and m["boundary_edges"] == 223
    assert m["nonmanifold_edges"] == 0 and m["euler_characteristic"] == -3 and m["components"] == 1
    assert m["genus"] is None and not m["watertight"]


def test_point_mesh_distance_agrees_with_open3d_raycasting():
    o3d = pytest.importorskip("open3d")
    s = torus_mesh(nu=48, nv=24)
    v, f = s.points.astype(np.float64), s.faces
    rng = np.random.default_rng(7)
    p = rng.uniform(-1.6, 1.6, (20000, 3))
    d, _, _ = point_mesh_distance(p, v, f)
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(v.astype(np.float32)), o3d.core.Tensor(f.astype(np.uint32)))
    ref = scene.compute_distance(o3d.core.Tensor(p.astype(np.float32))).numpy()
    np.testing.assert_allclose(d, ref, atol=1e-5)           # Open3D computes in float32


def test_compare_reports_progress_and_cancels():
    from splatview.algorithms.core.progress import Cancelled, CancelToken

    s = sphere_mesh(2)
    seen = []
    compare(s, s, samples=1000, progress=lambda fr, msg: seen.append(fr))
    assert seen and seen[-1] == 1.0 and all(0.0 <= x <= 1.0 for x in seen)
    assert seen == sorted(seen)
    token = CancelToken()
    token.cancel()
    with pytest.raises(Cancelled):
        compare(s, s, samples=1000, cancel=token)
    with pytest.raises(Cancelled):
        point_mesh_distance(np.zeros((10, 3)), s.points, s.faces, cancel=token)

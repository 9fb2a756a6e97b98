"""Quality triangulation: angle, area and size bounds, constraint segments kept, holes empty, constrained
Delaunay by brute force, domain area, input vertices kept, small input angles, degenerate input."""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from splatview.algorithms.core.datasets import DatasetError, PointCloud, UnstructuredGrid
from splatview.algorithms.core.progress import Cancelled, CancelToken
from splatview.algorithms.triangulate.pslg import PSLG
from splatview.algorithms.triangulate.quality import quality_triangulate, quality_triangulate_arrays
from splatview.assets.sites import centre_dense_sites, polygon_with_holes

# ----------------------------------------------------------------------------- independent measures


def angles_deg(P, T):
    """(M, 3) angles by the law of cosines (independent of the library's helpers)."""
    a, b, c = P[T[:, 0]], P[T[:, 1]], P[T[:, 2]]
    la, lb, lc = np.linalg.norm(b - c, axis=1), np.linalg.norm(c - a, axis=1), np.linalg.norm(a - b, axis=1)
    A = np.arccos(np.clip((lb ** 2 + lc ** 2 - la ** 2) / (2 * lb * lc), -1, 1))
    B = np.arccos(np.clip((la ** 2 + lc ** 2 - lb ** 2) / (2 * la * lc), -1, 1))
    return np.degrees(np.c_[A, B, np.pi - A - B])


def signed_areas(P, T):
    a, b, c = P[T[:, 0]], P[T[:, 1]], P[T[:, 2]]
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def shoelace(poly):
    x, y = np.asarray(poly, float).T
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def inside_polygon(q, poly):
    """Even-odd ray casting of points q (K, 2) against a polygon (V, 2)."""
    x, y = q[:, 0][:, None], q[:, 1][:, None]
    px, py = poly[:, 0][None], poly[:, 1][None]
    qx, qy = np.roll(px, -1, axis=1), np.roll(py, -1, axis=1)
    cross = ((py > y) != (qy > y)) & (x < (qx - px) * (y - py) / np.where(qy == py, 1, qy - py) + px)
    return cross.sum(axis=1) % 2 == 1


def triangle_edges(T):
    e = np.sort(np.r_[T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]], axis=1)
    return {tuple(x) for x in e}


def assert_segments_are_edges(P, T, V, S):
    """Every input segment is a chain of triangle edges through points lying on it, from end to end."""
    edges = triangle_edges(T)
    scale = np.ptp(P, axis=0).max()
    for a, b in S:
        pa, pb = V[a], V[b]
        d = pb - pa
        L2 = d @ d
        rel = P - pa
        t = rel @ d / L2
        off = np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0]) / np.sqrt(L2)
        on = np.flatnonzero((off < 1e-9 * scale) & (t > -1e-12) & (t < 1 + 1e-12))
        chain = on[np.argsort(t[on])]
        assert np.allclose(P[chain[0]], pa) and np.allclose(P[chain[-1]], pb)
        for u, v in zip(chain[:-1], chain[1:]):
            assert (min(u, v), max(u, v)) in edges, f"segment {a}-{b}: piece {u}-{v} is not an edge"


def circumcircles(P, T):
    a, b, c = P[T[:, 0]], P[T[:, 1]], P[T[:, 2]]
    bx, by = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
    cx, cy = c[:, 0] - a[:, 0], c[:, 1] - a[:, 1]
    d = 2 * (bx * cy - by * cx)
    ux = (cy * (bx ** 2 + by ** 2) - by * (cx ** 2 + cy ** 2)) / d
    uy = (bx * (cx ** 2 + cy ** 2) - cx * (bx ** 2 + by ** 2)) / d
    return a + np.c_[ux, uy], np.hypot(ux, uy)


def segments_cross(p, q, a, b):
    """Proper crossing of segment p-q with each segment a[i]-b[i]."""
    def orient(u, v, w):
        return (v[..., 0] - u[..., 0]) * (w[..., 1] - u[..., 1]) - (v[..., 1] - u[..., 1]) * (w[..., 0] - u[..., 0])
    o1, o2 = orient(a, b, p), orient(a, b, q)
    o3, o4 = orient(p, q, a), orient(p, q, b)
    return (o1 * o2 < 0) & (o3 * o4 < 0)


def assert_constrained_delaunay(P, T, E):
    """Brute force: no vertex of the mesh strictly inside a triangle's circumcircle is visible from the
    triangle's centroid (a sight line that crosses no constraint edge)."""
    used = np.unique(T)
    Q = P[used]
    cen, rad = circumcircles(P, T)
    centroid = P[T].mean(axis=1)
    ea, eb = P[E[:, 0]], P[E[:, 1]]
    for i in range(len(T)):
        d = np.hypot(*(Q - cen[i]).T)
        inside = np.flatnonzero(d < rad[i] * (1 - 1e-9))
        for k in inside:
            assert segments_cross(centroid[i], Q[k], ea, eb).any(), \
                f"triangle {i} {T[i]}: vertex {used[k]} inside its circumcircle and visible"


# ----------------------------------------------------------------------------- domains


def plate_with_two_holes(n=24):
    """A 2 x 1 plate with two circular holes and one interior constraint segment."""
    outline = [(0, 0), (2, 0), (2, 1), (0, 1)]
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    h1 = np.c_[0.5 + 0.2 * np.cos(t), 0.5 + 0.2 * np.sin(t)]
    h2 = np.c_[1.5 + 0.25 * np.cos(t), 0.5 + 0.25 * np.sin(t)]
    seg = [(0.9, 0.2), (1.1, 0.8)]
    V = np.r_[outline, h1, h2, seg].astype(float)
    S = [(i, (i + 1) % 4) for i in range(4)]
    S += [(4 + i, 4 + (i + 1) % n) for i in range(n)]
    S += [(4 + n + i, 4 + n + (i + 1) % n) for i in range(n)]
    S += [(4 + 2 * n, 5 + 2 * n)]
    return V, np.array(S), np.array([[0.5, 0.5], [1.5, 0.5]]), (np.array(outline, float), h1, h2)


@pytest.fixture(scope="module")
def plate_30():
    V, S, H, polys = plate_with_two_holes()
    return V, S, H, polys, quality_triangulate_arrays(V, S, H, min_angle=30.0)


def test_plate_angles_at_least_bound(plate_30):
    *_, r = plate_30
    ang = angles_deg(r.points, r.triangles)
    assert ang.min() >= 30.0 - 1e-6
    assert r.n_unimproved == 0 and r.n_left_bad == 0 and r.complete
    assert abs(r.min_angle - ang.min()) < 1e-6 and abs(r.max_angle - ang.max()) < 1e-6


def test_plate_triangles_counter_clockwise_and_area_matches_domain(plate_30):
    *_, polys, r = plate_30
    a = signed_areas(r.points, r.triangles)
    assert (a > 0).all()
    outline, h1, h2 = polys
    assert a.sum() == pytest.approx(shoelace(outline) - shoelace(h1) - shoelace(h2), rel=1e-12)
    assert r.max_area == pytest.approx(a.max())


def test_plate_no_triangle_in_a_hole(plate_30):
    *_, polys, r = plate_30
    cen = r.points[r.triangles].mean(axis=1)
    for hole in polys[1:]:
        assert not inside_polygon(cen, hole).any()
    assert inside_polygon(cen, polys[0]).all()


def test_plate_segments_kept_and_vertices_kept(plate_30):
    V, S, _, _, r = plate_30
    assert_segments_are_edges(r.points, r.triangles, V, S)
    assert np.array_equal(r.points[:len(V)], V)
    assert np.array_equal(r.point_index[:len(V)], np.arange(len(V)))
    assert (r.point_index[len(V):] == -1).all() and r.n_steiner == len(r.points) - len(V)
    assert set(range(len(V))) <= set(np.unique(r.triangles))
    # the output constraint edges are triangle edges and cover every input segment once
    edges = triangle_edges(r.triangles)
    assert all((min(a, b), max(a, b)) in edges for a, b in r.segments)
    assert set(r.segment_origin.tolist()) == set(range(len(S)))


def test_plate_is_constrained_delaunay(plate_30):
    *_, r = plate_30
    assert_constrained_delaunay(r.points, r.triangles, r.segments)


@pytest.mark.parametrize("angle", [20.0, 30.0, 33.0])
def test_centre_dense_cloud_meets_angle_bound(angle):
    p = centre_dense_sites(600, seed=0)
    r = quality_triangulate_arrays(p, min_angle=angle)
    ang = angles_deg(r.points, r.triangles)
    assert ang.min() >= angle - 1e-6 and r.complete
    # convex hull domain: the triangle areas sum to the hull's area
    from scipy.spatial import ConvexHull
    assert signed_areas(r.points, r.triangles).sum() == pytest.approx(ConvexHull(p).volume, rel=1e-12)
    assert set(range(600)) <= set(np.unique(r.triangles))
    assert (r.segment_origin == -1).all()


def test_centre_dense_cloud_constrained_delaunay():
    p = centre_dense_sites(300, seed=1)
    r = quality_triangulate_arrays(p, min_angle=25.0)
    assert_constrained_delaunay(r.points, r.triangles, r.segments)


def test_max_area_bound():
    V, S, H, polys = plate_with_two_holes()
    r = quality_triangulate_arrays(V, S, H, min_angle=20.0, max_area=2e-3)
    a = signed_areas(r.points, r.triangles)
    assert a.max() <= 2e-3 and (a > 0).all()
    assert angles_deg(r.points, r.triangles).min() >= 20.0 - 1e-6
    outline, h1, h2 = polys
    assert a.sum() == pytest.approx(shoelace(outline) - shoelace(h1) - shoelace(h2), rel=1e-12)
    assert_segments_are_edges(r.points, r.triangles, V, S)


def test_size_function_respected():
    V, S, H, _ = plate_with_two_holes()

    def size(xy):
        return 2e-4 + 5e-3 * np.abs(xy[:, 0] - 1.0)

    r = quality_triangulate_arrays(V, S, H, min_angle=25.0, size=size)
    cen = r.points[r.triangles].mean(axis=1)
    a = signed_areas(r.points, r.triangles)
    assert (a <= size(cen)).all()
    # and it grades: triangles near x = 1 are much smaller than near the ends
    near, far = np.abs(cen[:, 0] - 1) < 0.1, np.abs(cen[:, 0] - 1) > 0.8
    assert a[near].mean() * 3 < a[far].mean()


def test_region_attribute_and_area():
    # a square split in two by an interior segment; the right half has an area bound and attribute 7
    V = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [1, 1], [0, 1]], float)
    S = np.array([[0, 1], [1, 2], [2, 3], [3, 4], [4, 5], [5, 0], [1, 4]])
    R = np.array([[1.5, 0.5, 7.0, 1e-3], [0.5, 0.5, 3.0, 0.0]])
    r = quality_triangulate_arrays(V, S, regions=R, min_angle=20.0)
    cen = r.points[r.triangles].mean(axis=1)
    a = signed_areas(r.points, r.triangles)
    right = cen[:, 0] > 1
    assert (r.region[right] == 7.0).all() and (r.region[~right] == 3.0).all()
    assert a[right].max() <= 1e-3
    assert a[~right].max() > 1e-2      # the left half has no area bound


def test_small_input_angles_terminate_and_only_there_below_bound():
    # a fan of segments from the origin with 3, 5 and 10 degree wedges, and wide ones
    deg = np.r_[0, np.cumsum([3, 5, 10, 40, 60, 30, 50, 40, 20, 62])]   # the last wedge (40) closes the fan
    ang = np.radians(deg)
    k = len(ang)
    V = np.r_[[[0.0, 0.0]], np.c_[np.cos(ang), np.sin(ang)]]
    S = np.r_[[[0, i] for i in range(1, k + 1)], [[i, i % k + 1] for i in range(1, k + 1)]]
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        r = quality_triangulate_arrays(V, S, min_angle=30.0, max_steiner=20_000)
    assert r.complete and r.n_unimproved > 0 and r.n_left_bad == 0
    assert any("cannot be improved" in str(x.message) for x in w)
    assert_segments_are_edges(r.points, r.triangles, V, S)
    a = angles_deg(r.points, r.triangles)
    bad = np.flatnonzero(a.min(axis=1) < 30.0 - 1e-6)
    # each triangle below the bound is one the refinement must leave (Miller, Pav and Walkington): its
    # shortest edge joins points on two different segments that meet at a vertex, at equal distances from it
    P = r.points
    for b in bad:
        t = r.triangles[b]
        e = [np.linalg.norm(P[t[(k + 1) % 3]] - P[t[(k + 2) % 3]]) for k in range(3)]
        m = int(np.argmin(e))
        u, v = P[t[(m + 1) % 3]], P[t[(m + 2) % 3]]

        def on(q):
            d = V[S[:, 1]] - V[S[:, 0]]
            rel = q - V[S[:, 0]]
            par = (rel * d).sum(axis=1) / (d * d).sum(axis=1)
            off = np.abs(rel[:, 0] * d[:, 1] - rel[:, 1] * d[:, 0]) / np.linalg.norm(d, axis=1)
            return set(np.flatnonzero((off < 1e-9) & (par > 1e-9) & (par < 1 - 1e-9)).tolist())

        pairs = [(i, j) for i in on(u) for j in on(v) if i != j and set(S[i]) & set(S[j])]
        assert pairs, f"triangle {t} with angles {a[b]} is below the bound outside a small-angle wedge"
        i, j = pairs[0]
        apex = V[list(set(S[i]) & set(S[j]))[0]]
        assert np.linalg.norm(u - apex) == pytest.approx(np.linalg.norm(v - apex), rel=2e-3)
    assert r.n_unimproved == len(bad)


def test_max_steiner_cap_warns_and_returns_a_valid_mesh():
    V, S, H, _ = plate_with_two_holes()
    with pytest.warns(UserWarning, match="max_steiner"):
        r = quality_triangulate_arrays(V, S, H, min_angle=30.0, max_area=1e-5, max_steiner=500)
    assert not r.complete and r.n_steiner <= 500 and r.n_left_bad > 0
    assert (signed_areas(r.points, r.triangles) > 0).all()
    assert_segments_are_edges(r.points, r.triangles, V, S)


@pytest.mark.parametrize("angle", [30.0, 33.0])
def test_polygon_with_holes_asset(angle):
    V, S, H = polygon_with_holes()
    r = quality_triangulate_arrays(V, S, H, min_angle=angle, max_area=2e-3)
    assert angles_deg(r.points, r.triangles).min() >= angle - 1e-6
    assert signed_areas(r.points, r.triangles).max() <= 2e-3
    assert_segments_are_edges(r.points, r.triangles, V, S)
    outline, square, tri = V[:7], V[7:11], V[11:14]
    assert signed_areas(r.points, r.triangles).sum() == pytest.approx(
        shoelace(outline) - shoelace(square) - shoelace(tri), rel=1e-12)
    cen = r.points[r.triangles].mean(axis=1)
    assert not inside_polygon(cen, square).any() and not inside_polygon(cen, tri).any()
    assert_constrained_delaunay(r.points, r.triangles, r.segments)


# ----------------------------------------------------------------------------- degenerate input


def square_pslg():
    V = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    return V, np.array([[0, 1], [1, 2], [2, 3], [3, 0]])


def test_intersecting_segments_named():
    V, S = square_pslg()
    S = np.r_[S, [[0, 2], [1, 3]]]
    with pytest.raises(DatasetError, match=r"segment 4 \(0-2\) and segment 5 \(1-3\) intersect"):
        quality_triangulate_arrays(V, S)


def test_overlapping_collinear_segments_named():
    V = np.array([[0, 0], [2, 0], [1, 0], [3, 0], [1, 1]], float)
    with pytest.raises(DatasetError, match="intersect|lies inside"):
        quality_triangulate_arrays(V, [[0, 1], [2, 3]])


def test_vertex_inside_segment_named():
    V, S = square_pslg()
    V = np.r_[V, [[0.5, 0.0]]]
    with pytest.raises(DatasetError, match=r"vertex 4 lies inside segment 0"):
        quality_triangulate_arrays(V, S)


def test_zero_length_segment():
    V, S = square_pslg()
    with pytest.raises(DatasetError, match=r"segment 4 \(2-2\) has zero length"):
        quality_triangulate_arrays(V, np.r_[S, [[2, 2]]])
    V2 = np.r_[V, [[1.0, 1.0]]]     # a duplicate of vertex 2
    with pytest.raises(DatasetError, match="zero length"):
        quality_triangulate_arrays(V2, np.r_[S, [[2, 4]]])


def test_duplicate_vertices_merged():
    V, S = square_pslg()
    V2 = np.r_[V, [[1.0, 0.0], [0.5, 0.5]]]    # vertex 4 duplicates vertex 1
    S2 = np.array([[0, 4], [4, 2], [2, 3], [3, 0]])   # segments through the duplicate
    r = quality_triangulate_arrays(V2, S2, min_angle=25.0)
    assert r.n_duplicates == 1
    kept = r.point_index[r.point_index >= 0]
    assert sorted(kept.tolist()) == [0, 1, 2, 3, 5]
    assert signed_areas(r.points, r.triangles).sum() == pytest.approx(1.0, rel=1e-12)
    assert_segments_are_edges(r.points, r.triangles, V, S)


def test_hole_point_outside_domain_warns_and_is_ignored():
    V, S = square_pslg()
    with pytest.warns(UserWarning, match="hole 0 .* outside the domain"):
        r = quality_triangulate_arrays(V, S, holes=[[5.0, 5.0]], min_angle=20.0)
    assert signed_areas(r.points, r.triangles).sum() == pytest.approx(1.0, rel=1e-12)


def test_hole_swallowing_everything_is_an_error():
    V, S = square_pslg()
    with pytest.raises(DatasetError, match="enclose no region"):
        quality_triangulate_arrays(V, S, holes=[[0.5, 0.5]])


@pytest.mark.parametrize("kwargs, match", [
    ({"min_angle": 40.0}, "min_angle"), ({"min_angle": -1.0}, "min_angle"), ({"min_angle": "x"}, "min_angle"),
    ({"max_area": 0.0}, "max_area"), ({"max_area": np.nan}, "max_area"), ({"size": 3.0}, "size"),
    ({"max_steiner": -5}, "max_steiner"),
])
def test_bad_parameters(kwargs, match):
    V, S = square_pslg()
    with pytest.raises(DatasetError, match=match):
        quality_triangulate_arrays(V, S, **kwargs)


def test_bad_vertices():
    with pytest.raises(DatasetError, match="at least 3"):
        quality_triangulate_arrays([[0, 0], [1, 1]])
    with pytest.raises(DatasetError, match="collinear"):
        quality_triangulate_arrays([[0, 0], [1, 1], [2, 2], [3, 3]])
    with pytest.raises(DatasetError, match="non-finite"):
        quality_triangulate_arrays([[0, 0], [1, 0], [np.nan, 1]])
    with pytest.raises(DatasetError, match="outside"):
        quality_triangulate_arrays([[0, 0], [1, 0], [0, 1]], [[0, 3]])


def test_size_function_bad_output():
    V, S = square_pslg()
    with pytest.raises(DatasetError, match="size"):
        quality_triangulate_arrays(V, S, size=lambda xy: -np.ones(len(xy)))


def test_cancel():
    tok = CancelToken()
    tok.cancel()
    with pytest.raises(Cancelled):
        quality_triangulate_arrays(centre_dense_sites(100), cancel=tok)


# ----------------------------------------------------------------------------- dataset level


def test_dataset_wrapper_point_cloud_attributes_and_z():
    p = centre_dense_sites(200, seed=2)
    pc = PointCloud(np.c_[p, np.full(200, 0.25)], point_data={"h": np.arange(200, dtype=np.float32)})
    mesh, r = quality_triangulate(pc, min_angle=25.0)
    assert mesh.n_points == len(r.points)
    assert np.allclose(mesh.points[:, 2], 0.25)
    idx = mesh.point_data["input_index"]
    h = mesh.point_data["h"]
    assert np.array_equal(h[idx >= 0], idx[idx >= 0].astype(np.float32))
    with pytest.raises(DatasetError, match="dims=2"):
        quality_triangulate(PointCloud(np.c_[p, p[:, 0]]))
    mesh2, _ = quality_triangulate(PointCloud(np.c_[p, p[:, 0]]), dims=2, min_angle=20.0)
    assert np.allclose(mesh2.points[:, 2], 0.0)


def test_dataset_wrapper_line_cells_and_boundary():
    V, S, H, polys = plate_with_two_holes()
    grid = UnstructuredGrid.from_cells(np.c_[V, np.zeros(len(V))], {"line": S})
    mesh, r = quality_triangulate(grid, min_angle=25.0)
    # without holes every hole is meshed: the area is the plate's
    assert signed_areas(r.points, r.triangles).sum() == pytest.approx(2.0, rel=1e-12)
    # a point cloud inside a PSLG boundary with holes
    pts = np.random.default_rng(3).random((100, 2)) * [2, 1]
    mesh, r = quality_triangulate(PointCloud(np.c_[pts, np.zeros(100)]), boundary=PSLG(V, S, H), min_angle=25.0)
    cen = r.points[r.triangles].mean(axis=1)
    assert not inside_polygon(cen, polys[1]).any() and not inside_polygon(cen, polys[2]).any()
    assert angles_deg(r.points, r.triangles).min() >= 25.0 - 1e-6


# ----------------------------------------------------------------------------- real data


def test_range_scan_points_at_25_degrees(shared_data):
    from splatview.algorithms.io.ply import read_ply
    ds = read_ply(shared_data / "bun045.ply")
    xy = np.asarray(ds.points, np.float64)[::20, :2]
    r = quality_triangulate_arrays(xy, min_angle=25.0)
    assert r.complete
    ang = angles_deg(r.points, r.triangles)
    assert ang.min() >= 25.0 - 1e-6
    from scipy.spatial import ConvexHull
    uniq = np.unique(xy, axis=0)
    assert signed_areas(r.points, r.triangles).sum() == pytest.approx(ConvexHull(uniq).volume, rel=1e-9)
    assert r.n_duplicates == len(xy) - len(uniq)
    assert set(range(len(uniq))) <= set(np.unique(r.triangles))


@pytest.mark.parametrize("seed", range(6))
def test_random_star_domains_with_a_hole(seed):
    """Random star-shaped outlines with a random star-shaped hole: every invariant at once."""
    rng = np.random.default_rng(seed)

    def star(n, r0, jitter, c=(0.0, 0.0)):
        t = (np.arange(n) + 0.8 * rng.random(n)) / n * 2 * np.pi     # gaps < 180 degrees: the centre is inside
        rad = r0 * (1 + jitter * (rng.random(n) - 0.5))
        return np.c_[c[0] + rad * np.cos(t), c[1] + rad * np.sin(t)]

    outer = star(int(rng.integers(8, 40)), 1.0, 0.5)
    inner = star(int(rng.integers(4, 12)), 0.2, 0.4, c=(0.05, -0.02))
    V = np.r_[outer, inner]
    no, ni = len(outer), len(inner)
    S = np.r_[np.c_[np.arange(no), (np.arange(no) + 1) % no], no + np.c_[np.arange(ni), (np.arange(ni) + 1) % ni]]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = quality_triangulate_arrays(V, S, holes=[[0.05, -0.02]], min_angle=28.0, max_area=0.01)
    P, T = r.points, r.triangles
    a = signed_areas(P, T)
    assert (a > 0).all() and a.max() <= 0.01
    assert a.sum() == pytest.approx(shoelace(outer) - shoelace(inner), rel=1e-10)
    cen = P[T].mean(axis=1)
    assert not inside_polygon(cen, inner).any() and inside_polygon(cen, outer).all()
    assert_segments_are_edges(P, T, V, S)
    assert_constrained_delaunay(P, T, r.segments)
    assert (angles_deg(P, T).min(axis=1) < 28.0 - 1e-6).sum() == r.n_unimproved


def test_point_set_with_a_sharp_hull_corner_terminates():
    # the convex hull has a 2.9 degree corner at the origin: hull edges act as segments there too
    V = np.array([[0, 0], [1, 0], [1, 0.05], [0.6, 0.01], [0.8, 0.02]])
    with pytest.warns(UserWarning, match="cannot be improved"):
        r = quality_triangulate_arrays(V, min_angle=30.0)
    assert r.complete and 0 < r.n_unimproved <= 10 and r.n_steiner < 500
    ang = angles_deg(r.points, r.triangles)
    bad = np.flatnonzero(ang.min(axis=1) < 30.0 - 1e-6)
    # they sit in the corner's wedge: each has a vertex on each of the two hull edges from the origin
    P = r.points[r.triangles[bad]]
    on_bottom = np.abs(P[..., 1]) < 1e-12
    on_top = np.abs(P[..., 1] - 0.05 * P[..., 0]) < 1e-12
    assert ((on_bottom & ~on_top).any(axis=1) & (on_top & ~on_bottom).any(axis=1)).all()
    from scipy.spatial import ConvexHull
    assert signed_areas(r.points, r.triangles).sum() == pytest.approx(ConvexHull(V).volume, rel=1e-12)


def test_progress_increases_and_cancel_during_refinement():
    V, S, H, _ = plate_with_two_holes()
    seen = []
    r = quality_triangulate_arrays(V, S, H, min_angle=30.0, max_area=1e-4,
                                   progress=lambda f, m: seen.append((f, m)))
    fr = [f for f, _ in seen]
    assert fr == sorted(fr) and 0 <= fr[0] and fr[-1] <= 1 and r.n_steiner > 10_000
    assert any(m.startswith("refining:") for _, m in seen)
    tok = CancelToken()

    def cancel_when_refining(f, m):
        if m.startswith("refining:"):
            tok.cancel()

    with pytest.raises(Cancelled):
        quality_triangulate_arrays(V, S, H, min_angle=30.0, max_area=1e-4, progress=cancel_when_refining,
                                   cancel=tok)

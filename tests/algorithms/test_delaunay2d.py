"""2-D Delaunay triangulation: the empty-circumcircle property checked by brute force with exact
arithmetic (Fraction where floating point cannot decide), hull coverage against scipy's ConvexHull,
counts, Euler characteristic, neighbours, duplicates, degenerate input and the dataset wrapper.

Predicate strategy under test: adaptive exact predicates (floating-point filter, exact expansions when
the filter cannot decide), so the triangulation must be exactly Delaunay for the given doubles.
"""
from __future__ import annotations

from fractions import Fraction as F

import numpy as np
import pytest
from scipy.spatial import ConvexHull, Delaunay, cKDTree

import splatview
from splatview.algorithms.core.datasets import DatasetError, PointCloud
from splatview.algorithms.core.progress import Cancelled, CancelToken
from splatview.algorithms.triangulate.delaunay2d import delaunay_2d, delaunay_2d_arrays
from splatview.algorithms.triangulate.sites import merge_duplicates, prepare_sites, triangle_angles

EPS = 2.0 ** -53


# ----------------------------------------------------------------------------- independent checks


def _incircle_fraction(a, b, c, d) -> F:
    ax, ay, bx, by, cx, cy, dx, dy = map(F, (*a, *b, *c, *d))
    adx, ady, bdx, bdy, cdx, cdy = ax - dx, ay - dy, bx - dx, by - dy, cx - dx, cy - dy
    return ((adx * adx + ady * ady) * (bdx * cdy - cdx * bdy) + (bdx * bdx + bdy * bdy) * (cdx * ady - adx * cdy)
            + (cdx * cdx + cdy * cdy) * (adx * bdy - bdx * ady))


def _orient_fraction(a, b, c) -> F:
    ax, ay, bx, by, cx, cy = map(F, (*a, *b, *c))
    return (ax - cx) * (by - cy) - (ay - cy) * (bx - cx)


def _incircle_float(a, b, c, d):
    """Vectorized floating-point incircle and a safe bound on its error (4x Shewchuk's bound)."""
    adx, ady = a[:, 0] - d[:, 0], a[:, 1] - d[:, 1]
    bdx, bdy = b[:, 0] - d[:, 0], b[:, 1] - d[:, 1]
    cdx, cdy = c[:, 0] - d[:, 0], c[:, 1] - d[:, 1]
    al, bl, cl = adx * adx + ady * ady, bdx * bdx + bdy * bdy, cdx * cdx + cdy * cdy
    det = al * (bdx * cdy - cdx * bdy) + bl * (cdx * ady - adx * cdy) + cl * (adx * bdy - bdx * ady)
    perm = (al * (np.abs(bdx * cdy) + np.abs(cdx * bdy)) + bl * (np.abs(cdx * ady) + np.abs(adx * cdy))
            + cl * (np.abs(adx * bdy) + np.abs(bdx * ady)))
    return det, 4 * (10 + 96 * EPS) * EPS * perm + 1e-300


def empty_circle_violations(points: np.ndarray, tris: np.ndarray, candidates: np.ndarray | None = None) -> int:
    """Number of (triangle, point) pairs with the point strictly inside the triangle's circumcircle,
    over ``candidates`` (default: all points), found with a KD-tree and decided exactly."""
    p = np.asarray(points, np.float64)
    p = p * 2.0 ** -np.frexp(np.abs(p).max())[1]      # power-of-two scaling keeps every sign
    cand = p if candidates is None else p[candidates]
    a, b, c = p[tris[:, 0]], p[tris[:, 1]], p[tris[:, 2]]
    # circumcentres (float); the KD-tree only proposes candidates, exact arithmetic decides
    ba, ca = b - a, c - a
    d = 2 * (ba[:, 0] * ca[:, 1] - ba[:, 1] * ca[:, 0])
    bl, cl = (ba ** 2).sum(1), (ca ** 2).sum(1)
    ux = (ca[:, 1] * bl - ba[:, 1] * cl) / d
    uy = (ba[:, 0] * cl - ca[:, 0] * bl) / d
    centre = a + np.column_stack([ux, uy])
    r = np.hypot(ux, uy)
    tree = cKDTree(cand)
    lists = tree.query_ball_point(centre, r * (1 + 1e-6) + 1e-9 * (np.abs(centre).max(1) + 1))
    ti = np.repeat(np.arange(len(tris)), [len(x) for x in lists])
    qi = np.concatenate([np.asarray(x, np.int64) for x in lists]) if len(ti) else np.zeros(0, np.int64)
    q = cand[qi]
    own = (q == a[ti]).all(1) | (q == b[ti]).all(1) | (q == c[ti]).all(1)
    ti, q = ti[~own], q[~own]
    det, err = _incircle_float(a[ti], b[ti], c[ti], q)
    bad = int((det > err).sum())
    for k in np.flatnonzero(~(np.abs(det) > err)):      # undecided (NaN included): exactly
        bad += _incircle_fraction(a[ti[k]], b[ti[k]], c[ti[k]], q[k]) > 0
    return bad


def local_violations(points: np.ndarray, tris: np.ndarray, nbrs: np.ndarray) -> int:
    """Exact local Delaunay test: across every interior edge, the opposite vertex must not lie strictly
    inside the triangle's circumcircle (for a valid triangulation this local property is equivalent to the
    global empty-circle property, the Delaunay lemma). Small-integer coordinates are decided in int64,
    others by floating point where it is certain and by Fraction where it is not."""
    p = np.asarray(points, np.float64)
    if not ((p == np.round(p)).all() and np.abs(p).max() < 2000):
        p = p * 2.0 ** -np.frexp(np.abs(p).max())[1]  # power-of-two scaling keeps every sign
    t, j = np.nonzero(nbrs >= 0)
    s = nbrs[t, j]
    in_t = (tris[s][:, :, None] == tris[t][:, None, :]).any(2)   # vertices of s shared with t
    assert (in_t.sum(1) == 2).all()
    d = tris[s][~in_t]
    if (p == np.round(p)).all() and np.abs(p).max() < 2000:
        ip = p.astype(np.int64)
        q = ip[d]
        a, b, c = ip[tris[t, 0]] - q, ip[tris[t, 1]] - q, ip[tris[t, 2]] - q
        adx, ady, bdx, bdy, cdx, cdy = a[:, 0], a[:, 1], b[:, 0], b[:, 1], c[:, 0], c[:, 1]
        det = ((adx * adx + ady * ady) * (bdx * cdy - cdx * bdy) + (bdx * bdx + bdy * bdy) * (cdx * ady - adx * cdy)
               + (cdx * cdx + cdy * cdy) * (adx * bdy - bdx * ady))
        return int((det > 0).sum())
    a, b, c, q = p[tris[t, 0]], p[tris[t, 1]], p[tris[t, 2]], p[d]
    det, err = _incircle_float(a, b, c, q)
    bad = int((det > err).sum())
    for k in np.flatnonzero(~(np.abs(det) > err)):      # undecided (NaN included): exactly
        bad += _incircle_fraction(a[k], b[k], c[k], q[k]) > 0
    return bad


def assert_ccw(p: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Assert every triangle is counter-clockwise (exactly, for the nearly flat ones); returns twice the
    signed areas."""
    e1, e2 = p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]]   # translation-free edge vectors
    area2 = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    tiny = area2 <= 1e-9 * np.abs(area2).max()
    assert (area2[~tiny] > 0).all()
    assert all(_orient_fraction(*p[t[i]]) > 0 for i in np.flatnonzero(tiny))
    return area2


def check_mesh(tr, *, hull_vertices: int | None = None) -> None:
    """Structural invariants: CCW triangles, every vertex used, neighbours consistent and sharing the
    edge opposite the vertex, Euler characteristic of a disc, 2K - 2 - h triangles, hull area, and the
    exact local Delaunay property of every interior edge."""
    p, t, nb = tr.points, tr.simplices, tr.neighbors
    p = p * 2.0 ** -np.frexp(np.abs(p).max())[1]      # exact: areas neither overflow nor underflow
    k, m = len(p), len(t)
    assert t.dtype == np.int32 and nb.dtype == np.int32 and t.shape == nb.shape == (m, 3)
    area2 = assert_ccw(p, t)
    assert np.array_equal(np.unique(t), np.arange(k))
    # neighbours: s = nb[i, j] lists i, and shares the two vertices other than t[i, j]
    i, j = np.nonzero(nb >= 0)
    s = nb[i, j]
    assert ((nb[s] == i[:, None]).sum(1) == 1).all()
    edge = np.sort(np.stack([t[i, (j + 1) % 3], t[i, (j + 2) % 3]], 1), 1)
    shared = (t[s][:, :, None] == edge[:, None, :]).any(1).all(1)
    assert shared.all()
    # Euler: V - E + F = 1 for a triangulated disc
    edges = np.unique(np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), 1), axis=0)
    assert k - len(edges) + m == 1
    h = int((nb < 0).sum())          # boundary edges = boundary vertices of a disc
    if hull_vertices is not None:
        assert h == hull_vertices
    assert m == 2 * k - 2 - h
    hull = ConvexHull(p - p[0])        # translated: Qhull loses the hull of far-offset sets otherwise
    assert np.isclose(0.5 * area2.sum(), hull.volume, rtol=1e-9, atol=0)
    assert local_violations(tr.points, t, nb) == 0


# ----------------------------------------------------------------------------- random input


def test_random_points_are_delaunay_and_cover_the_hull():
    rng = np.random.default_rng(0)
    p = rng.random((3000, 2))
    tr = delaunay_2d_arrays(p)
    assert tr.n_duplicates == 0 and np.array_equal(tr.points, p)
    check_mesh(tr, hull_vertices=len(ConvexHull(p).vertices))
    assert empty_circle_violations(tr.points, tr.simplices) == 0


def test_random_points_in_general_position_match_scipy_triangles():
    """The Delaunay triangulation of points in general position is unique: same triangle set as Qhull."""
    rng = np.random.default_rng(1)
    p = rng.standard_normal((2000, 2))
    tr = delaunay_2d_arrays(p)
    ours = {tuple(sorted(x)) for x in tr.simplices.tolist()}
    theirs = {tuple(sorted(x)) for x in Delaunay(p).simplices.tolist()}
    assert ours == theirs


@pytest.mark.parametrize("n", [3, 4, 5, 10])
def test_few_points(n):
    rng = np.random.default_rng(n)
    p = rng.random((n, 2))
    tr = delaunay_2d_arrays(p)
    check_mesh(tr, hull_vertices=len(ConvexHull(p).vertices))
    assert empty_circle_violations(tr.points, tr.simplices) == 0


def test_large_uniform_set_counts_and_sampled_empty_circles():
    rng = np.random.default_rng(2)
    p = rng.random((200_000, 2))
    tr = delaunay_2d_arrays(p)
    h = len(ConvexHull(p).vertices)
    assert len(tr.simplices) == 2 * len(p) - 2 - h
    assert (tr.neighbors < 0).sum() == h
    assert local_violations(tr.points, tr.simplices, tr.neighbors) == 0
    sample = rng.choice(len(tr.simplices), 20_000, replace=False)
    assert empty_circle_violations(tr.points, tr.simplices[sample]) == 0


# ----------------------------------------------------------------------------- near-degenerate input


def test_cocircular_integer_lattice_300x300():
    g = np.mgrid[0:300, 0:300].reshape(2, -1).T.astype(np.float64)
    tr = delaunay_2d_arrays(np.random.default_rng(3).permutation(g))
    check_mesh(tr, hull_vertices=4 * 299)
    assert len(tr.simplices) == 2 * 299 * 299           # every unit square split in two
    assert local_violations(tr.points, tr.simplices, tr.neighbors) == 0


def test_cocircular_lattice_brute_force_empty_circle():
    g = np.mgrid[0:60, 0:60].reshape(2, -1).T * 0.1 + 1e3    # not exactly representable spacing
    tr = delaunay_2d_arrays(g)
    check_mesh(tr)
    assert empty_circle_violations(tr.points, tr.simplices) == 0


def test_points_within_1e_12_of_each_other():
    rng = np.random.default_rng(4)
    centres = rng.random((40, 2))
    p = (centres[:, None, :] + rng.integers(-4, 5, (40, 30, 2)) * 1e-12).reshape(-1, 2)
    p = np.concatenate([p, rng.random((300, 2))])
    tr = delaunay_2d_arrays(p)
    assert len(tr.points) == len(np.unique(p, axis=0)) and tr.n_duplicates == len(p) - len(tr.points)
    check_mesh(tr)
    assert empty_circle_violations(tr.points, tr.simplices) == 0


def test_collinear_points_plus_one():
    x = np.arange(200) / 64.0                                   # exactly collinear: y = 2x + 1
    p = np.concatenate([np.column_stack([x, 2 * x + 1]), [[1.0, -3.0]]])
    tr = delaunay_2d_arrays(np.random.default_rng(5).permutation(p))
    check_mesh(tr, hull_vertices=201)
    assert len(tr.simplices) == 199                             # a fan from the apex
    assert empty_circle_violations(tr.points, tr.simplices) == 0


def test_points_on_a_circle_with_centre_and_far_offset():
    """Nearly cocircular points (every circumcircle passes near all of them): decided edge by edge."""
    rng = np.random.default_rng(6)
    th = rng.random(1500) * 2 * np.pi
    ring = np.column_stack([np.cos(th), np.sin(th)])
    for p, h in ((ring, 1500), (np.concatenate([ring, [[0.0, 0.0]]]), 1500), (ring * 1e-3 + 1e8, None)):
        tr = delaunay_2d_arrays(p)
        check_mesh(tr, hull_vertices=h)
        assert local_violations(tr.points, tr.simplices, tr.neighbors) == 0
    small = ring[:60]
    tr = delaunay_2d_arrays(small)
    assert empty_circle_violations(tr.points, tr.simplices) == 0


def test_uniform_points_with_collinear_runs_on_the_hull_and_inside():
    rng = np.random.default_rng(7)
    k = np.arange(65) / 64.0
    border = np.concatenate([np.column_stack([k, 0 * k]), np.column_stack([k, 0 * k + 1]),
                             np.column_stack([0 * k, k]), np.column_stack([0 * k + 1, k])])
    inner = np.column_stack([k, k])                              # the diagonal
    p = np.concatenate([border, inner, rng.random((2000, 2))])
    tr = delaunay_2d_arrays(p)
    assert tr.n_duplicates == len(p) - len(np.unique(p, axis=0))
    check_mesh(tr, hull_vertices=4 * 64)
    assert empty_circle_violations(tr.points, tr.simplices) == 0


def test_extreme_coordinate_scales_give_the_same_triangulation():
    """Coordinates near the overflow and underflow limits of the predicates' products: a power-of-two
    scaling changes no orientation or incircle sign, so the triangles must be the same."""
    rng = np.random.default_rng(12)
    p = rng.random((2000, 2))
    ref = {tuple(sorted(x)) for x in delaunay_2d_arrays(p).simplices.tolist()}
    for e in (-1000, -600, 600, 1000):
        tr = delaunay_2d_arrays(np.ldexp(p, e))
        assert {tuple(sorted(x)) for x in tr.simplices.tolist()} == ref
        assert np.array_equal(tr.points, np.ldexp(p, e))
    g = np.mgrid[0:20, 0:20].reshape(2, -1).T.astype(np.float64)
    for e in (-900, 900):
        tr = delaunay_2d_arrays(np.ldexp(g, e))
        check_mesh(tr, hull_vertices=4 * 19)
        assert local_violations(tr.points, tr.simplices, tr.neighbors) == 0


# ----------------------------------------------------------------------------- duplicates and errors


def test_duplicates_are_merged_into_their_first_occurrence_and_counted():
    rng = np.random.default_rng(8)
    base = rng.random((500, 2))
    pick = rng.integers(0, 500, 300)
    p = np.concatenate([base, base[pick], [[-0.0, 0.5], [0.0, 0.5]]])
    tr = delaunay_2d_arrays(p)
    n_unique = len(np.unique(p, axis=0))
    assert tr.n_duplicates == len(p) - n_unique and len(tr.points) == n_unique
    assert np.array_equal(tr.points[tr.inverse], p)
    assert np.array_equal(tr.point_index, np.sort(tr.point_index))
    first = {}
    for i, row in enumerate(map(tuple, p.tolist())):
        first.setdefault((row[0] + 0.0, row[1] + 0.0), i)
    assert sorted(first.values()) == tr.point_index.tolist()
    check_mesh(tr)


@pytest.mark.parametrize("pts, message", [
    (np.zeros((0, 2)), "at least 3 distinct points, got 0 points"),
    (np.array([[0.0, 0.0], [1.0, 1.0]]), "at least 3 distinct points, got 2 points"),
    (np.array([[0.0, 0.0]] * 5), "got 1 distinct point"),
    (np.array([[0.0, 0.0], [1.0, 1.0]] * 4), "got 2 distinct points"),
    (np.column_stack([np.arange(50.0), 3 * np.arange(50.0) - 2]), "all 50 points are collinear"),
    (np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [np.nan, 2.0]]), "row 3"),
    (np.array([[0.0, 0.0], [np.inf, 0.0], [0.0, 1.0]]), "row 1"),
    (np.zeros((5, 3)), "expected shape (N, 2)"),
])
def test_bad_input_raises_one_line_dataset_error(pts, message):
    with pytest.raises(DatasetError) as exc:
        delaunay_2d_arrays(pts)
    assert message in str(exc.value) and "\n" not in str(exc.value)


def test_progress_is_reported_and_cancel_stops_the_insertion():
    rng = np.random.default_rng(9)
    p = rng.random((150_000, 2))
    seen = []
    delaunay_2d_arrays(p, progress=lambda f, msg: seen.append(f))
    assert seen[-1] == 1.0 and len(seen) >= 4 and seen == sorted(seen)
    token = CancelToken()

    def stop_after_first_chunk(f, msg):
        if f > 0:
            token.cancel()
    with pytest.raises(Cancelled):
        delaunay_2d_arrays(p, progress=stop_after_first_chunk, cancel=token)


# ----------------------------------------------------------------------------- dataset wrapper


def test_dataset_wrapper_carries_attributes_and_restores_z():
    rng = np.random.default_rng(10)
    xy = rng.random((400, 2)).astype(np.float32)
    xy = np.concatenate([xy, xy[:7]])                           # 7 duplicates
    height = np.arange(len(xy), dtype=np.float64) * 0.5
    colors = rng.integers(0, 256, (len(xy), 3)).astype(np.uint8)
    cloud = PointCloud(np.column_stack([xy, np.full(len(xy), 2.5)]), colors=colors, point_data={"height": height})
    mesh = delaunay_2d(cloud)
    assert np.array_equal(mesh.colors, cloud.colors[:400])
    assert mesh.n_points == 400 and np.all(mesh.points[:, 2] == 2.5)
    assert np.array_equal(mesh.point_data["height"], height[:400])     # first occurrences kept
    assert np.array_equal(mesh.points[:, :2], xy[:400])
    assert mesh.cell_data["neighbors"].shape == mesh.faces.shape
    assert_ccw(np.asarray(mesh.points[:, :2], np.float64), mesh.faces)
    # varying z needs dims=2, which drops it
    wavy = PointCloud(np.column_stack([xy[:400], rng.random(400)]), point_data={"height": height[:400]})
    with pytest.raises(DatasetError, match="dims=2"):
        delaunay_2d(wavy)
    flat = delaunay_2d(wavy, dims=2)
    assert np.all(flat.points[:, 2] == 0) and flat.n_cells == mesh.n_cells
    with pytest.raises(DatasetError, match="dims"):
        delaunay_2d(wavy, dims=3)
    with pytest.raises(DatasetError, match="at least 3 distinct points, got 2 points"):
        delaunay_2d(PointCloud(rng.random((2, 3))))


def test_range_scan_projected_to_xy(shared_data):
    """bun045.ply, a raw range scan: 2.5-D data whose xy projection triangulates as a height field."""
    cloud = splatview.read(shared_data / "bun045.ply")
    mesh = delaunay_2d(cloud, dims=2)
    xy = np.asarray(cloud.points[:, :2], np.float64)
    n_unique = len(np.unique(xy, axis=0))
    assert mesh.n_points == n_unique
    tri = mesh.faces
    pts = np.asarray(mesh.points[:, :2], np.float64)
    hull = ConvexHull(pts)
    area2 = assert_ccw(pts, tri)
    assert np.isclose(0.5 * area2.sum(), hull.volume, rtol=1e-9)
    assert local_violations(pts, tri, mesh.cell_data["neighbors"]) == 0
    sample = np.random.default_rng(11).choice(len(tri), 5000, replace=False)
    assert empty_circle_violations(pts, tri[sample]) == 0


# ----------------------------------------------------------------------------- sites helpers


def test_prepare_sites_dims_and_constant_z():
    p3 = np.column_stack([np.arange(4.0), np.arange(4.0) ** 2, np.full(4, -1.5)])
    xy, z0 = prepare_sites(p3)
    assert xy.shape == (4, 2) and z0 == -1.5 and np.array_equal(xy, p3[:, :2])
    p3[1, 2] = 0.0
    xyz, z0 = prepare_sites(p3)
    assert xyz.shape == (4, 3) and z0 is None
    xy, z0 = prepare_sites(p3, 2)
    assert xy.shape == (4, 2) and z0 is None
    xy[0, 0] = 99.0
    assert p3[0, 0] == 0.0                          # a copy, never a view of the input
    with pytest.raises(DatasetError, match="dims=3"):
        prepare_sites(p3[:, :2], 3)
    with pytest.raises(DatasetError, match="row 2"):
        prepare_sites([[0, 0], [1, 1], [np.inf, 0]])
    with pytest.raises(DatasetError, match="shape"):
        prepare_sites(np.zeros((3, 4)))


def test_merge_duplicates_matches_numpy_unique():
    rng = np.random.default_rng(13)
    p = rng.integers(0, 6, (500, 3)).astype(np.float64)
    unique, index, inverse = merge_duplicates(p)
    assert len(unique) == len(np.unique(p, axis=0))
    assert np.array_equal(unique[inverse], p) and np.array_equal(p[index], unique)
    _, first = np.unique(p, axis=0, return_index=True)
    assert np.array_equal(index, np.sort(first))     # first occurrences, in input order


def test_triangle_angles_of_known_triangles():
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.5, np.sqrt(3) / 2], [2.0, 0.0]])
    ang = triangle_angles(pts, [[0, 1, 2], [0, 1, 3], [0, 1, 4]])
    assert np.allclose(ang[0], [90, 45, 45]) and np.allclose(ang[1], [60, 60, 60])
    assert np.allclose(ang[2], [0, 180, 0])          # degenerate: collinear
    rng = np.random.default_rng(14)
    p3 = rng.standard_normal((50, 3))
    t = rng.integers(0, 50, (40, 3))
    t = t[(t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 0] != t[:, 2])]
    assert np.allclose(triangle_angles(p3, t).sum(1), 180.0)

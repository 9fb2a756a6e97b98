"""Delaunay 3-D: the empty-circumsphere property checked by brute force (KD-tree candidates, exact rational
arithmetic near the sphere), hull coverage against scipy's ConvexHull volume, orientation, face matching,
the Euler characteristic of the ball, duplicates, attributes, degenerate input and bad input.

Predicate strategy under test: the engine decides with exact adaptive predicates and a symbolic
perturbation of the insphere test; these checks use their own float64 / ``fractions.Fraction`` code.
"""
from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from scipy.spatial import ConvexHull, cKDTree

from splatview.algorithms.core.datasets import CellType, DatasetError, PointCloud, UnstructuredGrid
from splatview.algorithms.core.progress import Cancelled, CancelToken
from splatview.algorithms.io import read
from splatview.algorithms.triangulate._predicates3d import insphere, insphere_sos, orient3d
from splatview.algorithms.triangulate.delaunay3d import delaunay_3d, delaunay_3d_arrays

# ----------------------------------------------------------------------------- independent checks


def _det(m):
    """Exact determinant of a small square matrix of Fractions (Laplace expansion)."""
    if len(m) == 1:
        return m[0][0]
    return sum((-1) ** j * m[0][j] * _det([r[:j] + r[j + 1:] for r in m[1:]]) for j in range(len(m)) if m[0][j])


def _exact_volume_sign(p, t):
    a, b, c, d = ([Fraction(float(x)) for x in p[i]] for i in t)
    return np.sign(_det([[u[k] - a[k] for k in range(3)] for u in (b, c, d)]))


def _exact_inside(p, t, q):
    """> 0 when q is strictly inside the circumsphere of the positively oriented tetrahedron t (exact)."""
    e = [Fraction(float(x)) for x in q]
    rows = []
    for i in t:
        r = [Fraction(float(x)) - e[k] for k, x in enumerate(p[i])]
        rows.append(r + [r[0] ** 2 + r[1] ** 2 + r[2] ** 2])
    # det[rows] > 0 means inside for the left-handed orientation: negate for the right-handed one
    return -_det(rows)


def _signed_volumes(p, s):
    a, b, c, d = (p[s[:, j]] for j in range(4))
    return np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) / 6.0


def _assert_positive(p, s):
    vol = _signed_volumes(p, s)
    scale = np.ptp(p, axis=0).max() ** 3
    small = np.flatnonzero(vol <= 1e-9 * scale)
    for t in small:
        assert _exact_volume_sign(p, s[t]) > 0, f"tetrahedron {t} {s[t]} is not positively oriented"
    return vol


def _assert_empty_circumspheres(p, s, max_exact=200_000):
    """No point strictly inside any circumsphere: float test with a wide margin, exact near the sphere;
    flat slivers (ill-conditioned circumcentres) are checked exactly against every point."""
    a = p[s[:, 0]]
    m = np.stack([p[s[:, j]] - a for j in (1, 2, 3)], axis=1)
    rhs = 0.5 * (m ** 2).sum(axis=2)
    norm = np.linalg.norm(m, axis=2)
    m, rhs = m / norm[..., None], rhs / norm      # row scaling: the same circumcentre, better conditioned
    with np.errstate(all="ignore"):
        flat = ~(np.linalg.cond(m) < 1e8)
    n_exact = 0
    for t in np.flatnonzero(flat):
        for q in range(len(p)):
            if q not in s[t]:
                n_exact += 1
                assert _exact_inside(p, s[t], p[q]) <= 0, f"point {q} inside the circumsphere of sliver {t}"
    s, a, m, rhs = s[~flat], a[~flat], m[~flat], rhs[~flat]
    cen = a + np.linalg.solve(m, rhs[..., None])[..., 0]
    rad = np.linalg.norm(p[s[:, 0]] - cen, axis=1)
    tree = cKDTree(p)
    for t, cand in enumerate(tree.query_ball_point(cen, rad * (1 + 1e-7) + 1e-300)):
        for q in cand:
            if q in s[t]:
                continue
            d = np.linalg.norm(p[q] - cen[t]) - rad[t]
            if d < -1e-6 * rad[t]:
                raise AssertionError(f"point {q} lies inside the circumsphere of tetrahedron {t}")
            n_exact += 1
            assert n_exact <= max_exact
            assert _exact_inside(p, s[t], p[q]) <= 0, f"point {q} inside the circumsphere of tetrahedron {t}"


def _assert_faces_matched(s, nb):
    """Every face is on one or two tetrahedra; interior ones match the neighbour table both ways."""
    m = len(s)
    faces = np.sort(np.concatenate([np.delete(s, j, axis=1) for j in range(4)]), axis=1)
    owner = np.tile(np.arange(m), 4)
    opp = np.repeat(np.arange(4), m)
    _, inv, cnt = np.unique(faces, axis=0, return_inverse=True, return_counts=True)
    assert cnt.max() <= 2, "a face is shared by more than two tetrahedra"
    nbr = nb[owner, opp]
    on_hull = cnt[inv] == 1
    assert np.all(nbr[on_hull] == -1)
    assert np.all(nbr[~on_hull] >= 0)
    # the neighbour shares the face: the face's three vertices are all in it
    inner = np.flatnonzero(~on_hull)
    for k in range(3):
        assert np.all((s[nbr[inner]] == faces[inner, k][:, None]).any(axis=1))
    return faces[np.unique(inv, return_index=True)[1]], int(on_hull.sum())


def _euler(s):
    edges = {tuple(e) for t in np.sort(s, axis=1) for e in
             ((t[0], t[1]), (t[0], t[2]), (t[0], t[3]), (t[1], t[2]), (t[1], t[3]), (t[2], t[3]))}
    faces = np.unique(np.sort(np.concatenate([np.delete(s, j, axis=1) for j in range(4)]), axis=1), axis=0)
    v = len(np.unique(s))
    return v - len(edges) + len(faces) - len(s)


def _check_all(p, tri, *, empty=True):
    s, nb = tri.simplices, tri.neighbors
    assert s.dtype == np.int32 and nb.dtype == np.int32 and s.shape == nb.shape
    vol = _assert_positive(p, s)
    assert vol.sum() == pytest.approx(ConvexHull(p).volume, rel=1e-9)
    _assert_faces_matched(s, nb)
    assert _euler(s) == 1
    assert len(np.unique(s)) == len(p), "a point is not a vertex"
    if empty:
        _assert_empty_circumspheres(p, s)


# ----------------------------------------------------------------------------- random and degenerate sets


def test_random_points_empty_circumspheres_and_hull_coverage():
    p = np.random.default_rng(1).random((3000, 3))
    tri = delaunay_3d_arrays(p)
    np.testing.assert_array_equal(tri.points, p)
    _check_all(p, tri)
    hull_faces = int((tri.neighbors == -1).sum())
    assert hull_faces == len(ConvexHull(p).simplices)


def test_gaussian_cloud_matches_qhull_tetrahedra():
    p = np.random.default_rng(2).normal(size=(2000, 3))
    ours = delaunay_3d_arrays(p, engine="numba")
    qh = delaunay_3d_arrays(p, engine="qhull")
    # points in general position: the Delaunay tetrahedralization is unique
    assert {tuple(t) for t in np.sort(ours.simplices, 1)} == {tuple(t) for t in np.sort(qh.simplices, 1)}
    assert np.all(_signed_volumes(p, qh.simplices) > 0)
    _assert_faces_matched(qh.simplices, qh.neighbors)


def test_integer_lattice_is_cospherical_but_gives_valid_tetrahedra():
    g = np.arange(12.0)
    p = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    tri = delaunay_3d_arrays(p)
    _check_all(p, tri)
    six_vol = _signed_volumes(p, tri.simplices) * 6.0     # integers, exactly
    assert six_vol.min() >= 1.0   # no flat sliver from the perturbation
    assert six_vol.sum() == 6 * 11 ** 3


def test_lattice_with_qhull_engine_covers_the_hull():
    g = np.arange(5.0)
    p = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    tri = delaunay_3d_arrays(p, engine="qhull")
    vol = _signed_volumes(p, tri.simplices)
    assert vol.min() >= 0 and vol.sum() == pytest.approx(64.0)
    _assert_faces_matched(tri.simplices, tri.neighbors)


def test_points_within_1e12_of_each_other():
    rng = np.random.default_rng(3)
    base = rng.random((40, 3))
    near = base + rng.uniform(-1e-12, 1e-12, base.shape)
    p = np.concatenate([base, near])
    tri = delaunay_3d_arrays(p)
    assert tri.n_duplicates == 0 and len(tri.points) == 80
    _check_all(p, tri)


def test_points_on_a_sphere_and_its_centre():
    rng = np.random.default_rng(4)
    v = rng.normal(size=(800, 3))
    p = np.concatenate([v / np.linalg.norm(v, axis=1)[:, None], [[0.0, 0.0, 0.0]]])
    tri = delaunay_3d_arrays(p)
    _check_all(p, tri)


def test_nearly_coplanar_points_with_one_apex():
    rng = np.random.default_rng(5)
    xy = rng.random((120, 2))
    plane = np.column_stack([xy, 0.3 * xy[:, 0] + 0.7 * xy[:, 1]])    # coplanar only up to rounding
    p = np.concatenate([plane, [[0.5, 0.5, 2.0]]])
    tri = delaunay_3d_arrays(p)
    _check_all(p, tri)


def test_cube_corners_and_face_centres():
    c = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    f = np.array([[0.5, 0.5, 0], [0.5, 0.5, 1], [0.5, 0, 0.5], [0.5, 1, 0.5], [0, 0.5, 0.5], [1, 0.5, 0.5]])
    p = np.concatenate([c, f, [[0.5, 0.5, 0.5]]])
    tri = delaunay_3d_arrays(p)
    _check_all(p, tri)


# ----------------------------------------------------------------------------- duplicates and bad input


def test_duplicates_are_merged_and_counted():
    rng = np.random.default_rng(6)
    u = rng.random((200, 3))
    p = np.concatenate([u, u[:50], u[10:20]])
    tri = delaunay_3d_arrays(p)
    assert tri.n_duplicates == 60 and len(tri.points) == 200
    np.testing.assert_array_equal(tri.points[tri.inverse], p)
    np.testing.assert_array_equal(tri.point_index, np.arange(200))
    _check_all(u, tri)


@pytest.mark.parametrize("pts, msg", [
    (np.zeros((0, 3)), "at least 4 distinct"),
    (np.random.default_rng(0).random((3, 3)), "at least 4 distinct"),
    (np.repeat([[1.0, 2.0, 3.0]], 10, axis=0), "at least 4 distinct"),
    (np.column_stack([np.random.default_rng(0).random((20, 2)), np.full(20, 0.5)]), "20 distinct points are coplanar"),
    (np.random.default_rng(0).random((20, 1)) * [[1.0, 1.0, 1.0]], "collinear"),
    ([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, np.nan], [1, 1, 1]], "row 3"),
    ([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, np.inf], [1, 1, 1]], "non-finite"),
    (np.zeros((5, 2)), "(N, 3)"),
    ("points", "float64"),
])
def test_bad_input_one_line_error(pts, msg):
    with pytest.raises(DatasetError) as ei:
        delaunay_3d_arrays(pts)
    assert msg in str(ei.value) and "\n" not in str(ei.value)


def test_tilted_plane_is_coplanar_exactly():
    # points on z = x + y with small integers: coplanar exactly
    rng = np.random.default_rng(7)
    xy = rng.integers(0, 50, (100, 2)).astype(float)
    p = np.column_stack([xy, xy.sum(axis=1)])
    with pytest.raises(DatasetError, match="coplanar"):
        delaunay_3d_arrays(p, engine="qhull")


def test_unknown_engine():
    with pytest.raises(DatasetError, match="engine"):
        delaunay_3d_arrays(np.random.default_rng(0).random((10, 3)), engine="cgal")


def test_progress_and_cancel():
    p = np.random.default_rng(8).random((5000, 3))
    seen = []
    delaunay_3d_arrays(p, progress=lambda f, m: seen.append(f))
    assert seen[-1] == 1.0 and all(0.0 <= f <= 1.0 for f in seen)
    tok = CancelToken()
    tok.cancel()
    with pytest.raises(Cancelled):
        delaunay_3d_arrays(p, cancel=tok)


# ----------------------------------------------------------------------------- dataset wrapper


def test_dataset_wrapper_carries_point_attributes():
    rng = np.random.default_rng(9)
    u = rng.random((300, 3)).astype(np.float32)
    pts = np.concatenate([u, u[:5]])
    temp = np.arange(len(pts), dtype=np.float32) * 0.5
    vec = rng.random((len(pts), 3))
    grid = delaunay_3d(PointCloud(pts, point_data={"temp": temp, "vec": vec}))
    assert isinstance(grid, UnstructuredGrid) and grid.n_points == 300
    assert np.all(grid.cell_types == CellType.TETRA)
    src = grid.point_data["source_index"]
    np.testing.assert_array_equal(grid.point_data["temp"], temp[src])
    np.testing.assert_array_equal(grid.point_data["vec"], vec[src])
    np.testing.assert_array_equal(grid.points, pts[src])
    _, tets = grid.cells_of_type(CellType.TETRA)
    p64 = grid.points.astype(np.float64)
    assert _signed_volumes(p64, tets).sum() == pytest.approx(ConvexHull(p64).volume, rel=1e-6)
    _assert_faces_matched(tets, grid.cell_data["neighbors"])
    # a selection of a selection maps back to the first source
    again = delaunay_3d(PointCloud(pts[::-1], point_data={"source_index": np.arange(len(pts))[::-1].copy()}))
    np.testing.assert_array_equal(pts[again.point_data["source_index"]], again.points)


def test_stanford_bunny_vertices(shared_data):
    mesh = read(shared_data / "stanford-bunny.obj")
    p = np.asarray(mesh.points, np.float64)
    tri = delaunay_3d_arrays(p)
    k = len(tri.points)
    assert k + tri.n_duplicates == len(p)
    vol = _assert_positive(tri.points, tri.simplices)
    assert vol.sum() == pytest.approx(ConvexHull(tri.points).volume, rel=1e-9)
    _assert_faces_matched(tri.simplices, tri.neighbors)
    assert _euler(tri.simplices) == 1
    assert len(np.unique(tri.simplices)) == k
    sub = np.random.default_rng(0).choice(len(tri.simplices), 3000, replace=False)
    _assert_empty_circumspheres(tri.points, tri.simplices[sub])
    grid = delaunay_3d(mesh)
    assert grid.n_cells == len(tri.simplices)


@pytest.mark.parametrize("scale", [1e-150, 1e150])
def test_extreme_coordinate_scales_give_the_unit_scale_tetrahedra(scale):
    p = np.random.default_rng(10).random((500, 3))
    unit = delaunay_3d_arrays(p)
    big = delaunay_3d_arrays(p * scale)
    assert {tuple(t) for t in np.sort(big.simplices, 1)} == {tuple(t) for t in np.sort(unit.simplices, 1)}
    assert np.all(_signed_volumes(p, big.simplices) > 0)


# ----------------------------------------------------------------------------- the predicates


def test_orient3d_and_insphere_signs_are_exact():
    rng = np.random.default_rng(11)
    for it in range(600):
        if it % 3 == 0:
            q = rng.integers(-3, 4, (5, 3)).astype(float)              # exact zeros are common
        elif it % 3 == 1:
            q = rng.random((5, 3))
            q[4] = q[0] + (q[1] - q[0]) * 0.5 + 1e-17 * rng.random(3)   # nearly on an edge
        else:
            v = rng.normal(size=(5, 3))
            q = v / np.linalg.norm(v, axis=1)[:, None] * 0.7 + 0.1       # cospherical up to rounding
        assert np.sign(orient3d(q, 0, 1, 2, 3)) == _exact_volume_sign(q, (0, 1, 2, 3))
        assert np.sign(insphere(q, 0, 1, 2, 3, 4)) == np.sign(_exact_inside(q, (0, 1, 2, 3), q[4]))


def test_perturbed_insphere_is_the_limit_of_raised_lifts():
    """insphere_sos equals the sign of the lifted 5x5 determinant with |p_i|^2 + eps^(30 - i), eps -> 0."""
    lat = np.array([[x, y, z] for x in range(3) for y in range(3) for z in range(3)], float)
    eps = Fraction(1, 10**30)
    rng = np.random.default_rng(12)
    checked = 0
    for _ in range(800):
        ids = rng.choice(27, 5, replace=False)
        o = _exact_volume_sign(lat, ids[:4])
        if o == 0:
            continue
        if o < 0:
            ids[[0, 1]] = ids[[1, 0]]
        rows = [[Fraction(float(x)) for x in lat[i]] for i in ids]
        m = [r + [r[0] ** 2 + r[1] ** 2 + r[2] ** 2 + eps ** (30 - int(i)), Fraction(1)] for r, i in zip(rows, ids)]
        # the 5x5 lifted determinant is negative inside for positively oriented a, b, c, d
        want = -np.sign(_det(m))
        assert insphere_sos(lat, *ids) == want
        checked += 1
    assert checked > 500

"""The library core: validation, cell tables and topology, tetrahedra, attribute helpers, and the
array-level halves of the techniques."""
from __future__ import annotations

import numpy as np
import pytest

from splatview.algorithms.core import attributes, cells, tets, validate
from splatview.algorithms.core.datasets import CellType, DatasetError, ImageData, RectilinearGrid, UnstructuredGrid
from splatview.algorithms.extract.cutting import brick_indices
from splatview.algorithms.extract.probe import locate_on_axes
from splatview.algorithms.extract.selection import cell_mask, gradient_magnitude, point_mask
from splatview.algorithms.points.sampling import sample_triangles
from splatview.algorithms.points.splats import edge_radii

# ----------------------------------------------------------------------------- validation


@pytest.mark.parametrize("call, message", [
    (lambda: validate.finite_number("cut: value", "x"), "cut: value must be a number, got 'x'"),
    (lambda: validate.finite_number("cut: value", np.inf), "cut: value must be a finite number, got inf"),
    (lambda: validate.positive_number("scale", 0), "scale must be a finite number > 0, got 0"),
    (lambda: validate.positive_number("scale", None), "scale must be a number > 0, got None"),
    (lambda: validate.nonnegative_number("noise", -1), "noise must be a finite number >= 0, got -1"),
    (lambda: validate.threshold("lo", np.nan), "lo is NaN"),
    (lambda: validate.threshold("lo", "a"), "lo must be a number, got 'a'"),
    (lambda: validate.integer("k", True, lo=1), "k must be an integer >= 1, got True"),
    (lambda: validate.integer("k", 0.5), "k must be an integer, got 0.5"),
    (lambda: validate.integer("k", "3"), "k must be an integer, got '3'"),
    (lambda: validate.integer("k", 9, lo=1, hi=8), r"k must be an integer in \[1, 8\], got 9"),
    (lambda: validate.count(0), r"n: number of points must be in \[1, "),
    (lambda: validate.count(2.5), "n: expected an integer number of points, got 2.5"),
    (lambda: validate.vector("center", (0, 1)), r"center must be 3 finite numbers, got \(0, 1\)"),
    (lambda: validate.vector("D", (np.nan,), 1), r"D must be a finite number, got \(nan\)"),
    (lambda: validate.point_array("points", np.zeros((4, 2))), r"points: expected shape \(N, 3\), got \(4, 2\)"),
    (lambda: validate.point_array("points", [[0, 0, np.nan]], finite=True), "points: non-finite coordinate"),
    (lambda: validate.time_index(ImageData((2, 2, 2)), 1, "probe"), "probe: time_index 1 given, but the ImageData"),
    (lambda: validate.time_index(ImageData((2, 2, 2)), 1.5, "probe"), "probe: time_index must be an integer"),
    (lambda: validate.finite_values("iso: scalar 'a'", [0.0, np.nan, np.inf]), "iso: scalar 'a': 2 of 3 values"),
])
def test_every_validator_raises_the_one_documented_error(call, message):
    with pytest.raises(DatasetError, match=message) as info:
        call()
    assert isinstance(info.value, ValueError)


def test_validators_return_the_checked_values():
    assert validate.finite_number("v", "2.5") == 2.5
    assert validate.positive_number("r", np.float32(0.5)) == 0.5
    assert validate.threshold("lo", None) is None and validate.threshold("lo", -np.inf) == -np.inf
    assert validate.integer("k", 3.0) == 3 and validate.integer("k", np.int64(7), lo=1) == 7
    assert validate.count(1e3) == 1000
    assert validate.vector("p", [[1, 2, 3]]).tolist() == [1.0, 2.0, 3.0]
    timed = ImageData((2, 2, 2), point_data={"a": np.zeros((2, 2, 2, 3))}, times=[0, 1, 2])
    assert validate.time_index(timed, 2.0, "x") == 2 and validate.time_index(timed, None, "x") is None
    validate.finite_values("ints", np.arange(5))          # integers cannot be NaN


# ----------------------------------------------------------------------------- cells


def test_cube_edges_join_corners_one_axis_apart():
    d = cells.CUBE_CORNERS[cells.CUBE_EDGES[:, 1]] - cells.CUBE_CORNERS[cells.CUBE_EDGES[:, 0]]
    assert (np.abs(d).sum(axis=1) == 1).all()
    assert np.argmax(np.abs(d), axis=1).tolist() == [0] * 4 + [1] * 4 + [2] * 4
    assert len({tuple(e) for e in cells.CUBE_EDGES}) == 12


def test_hex_faces_point_outward_and_cover_every_edge_twice():
    c = cells.HEX_CORNERS.astype(float)
    for f in cells.HEX_FACES:
        n = np.cross(c[f[1]] - c[f[0]], c[f[2]] - c[f[0]])
        assert n @ (c[f].mean(axis=0) - c.mean(axis=0)) > 0
    face_edges = [tuple(sorted((f[q], f[(q + 1) % 4]))) for f in cells.HEX_FACES for q in range(4)]
    assert sorted(set(face_edges)) == sorted(tuple(sorted(e)) for e in cells.HEX_EDGES)
    assert all(face_edges.count(e) == 2 for e in set(face_edges))


def test_paired_rows_puts_equal_rows_next_to_each_other():
    keys = np.array([[3, 5, 7], [1, 2, 3], [3, 5, 7], [0, 1, 2], [1, 2, 3], [1, 2, 4]])
    order, same = cells.paired_rows(keys, 8)
    k = keys[order]
    assert (same == (k[1:] == k[:-1]).all(axis=1)).all() and same.sum() == 2
    assert cells.unshared_rows(keys, 8).tolist() == [False, False, False, True, False, True]


def _two_hexes():
    pts = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1, 2)], float)
    idx = lambda x, y, z: x + 3 * y + 6 * z
    hexes = np.array([[idx(x, 0, 0), idx(x + 1, 0, 0), idx(x + 1, 1, 0), idx(x, 1, 0),
                       idx(x, 0, 1), idx(x + 1, 0, 1), idx(x + 1, 1, 1), idx(x, 1, 1)] for x in (0, 1)])
    return pts, hexes


def test_boundary_faces_of_two_hexes_leave_out_the_shared_face_and_point_outward():
    pts, hexes = _two_hexes()
    faces, owner = cells.boundary_faces({CellType.HEXAHEDRON: (np.arange(2), hexes)}, len(pts))
    assert faces.shape == (20, 3) and np.bincount(owner).tolist() == [10, 10]
    tri = pts[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    centre = np.array([1.0, 0.5, 0.5])
    assert (np.einsum("ij,ij->i", n, tri.mean(axis=1) - centre) > 0).all()
    assert np.isclose(0.5 * np.linalg.norm(n, axis=1).sum(), 10.0)        # surface of a 2x1x1 box
    assert not np.any(np.all(np.isclose(tri[:, :, 0], 1.0), axis=1))      # nothing on the shared face x = 1


def test_grid_cells_and_triangles_cover_the_grid():
    kind, conn = cells.grid_cells((3, 2, 2))
    assert kind == "hexahedron" and conn.shape == (2, 8)
    img = ImageData((3, 2, 2))
    p = img.points.astype(float)
    assert np.allclose(p[conn] - p[conn[:, :1]], cells.HEX_CORNERS[None])
    assert cells.grid_cells((4, 1, 3))[0] == "quad" and cells.grid_cells((4, 1, 1))[1].shape == (3, 2)
    for dims, axis in (((4, 3, 1), 2), ((4, 1, 3), 1), ((1, 4, 3), 0)):
        faces, cell = cells.grid_triangles(dims)
        p = ImageData(dims).points.astype(float)
        t = p[faces]
        n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
        assert (n[:, axis] > 0).all() and np.isclose(0.5 * n[:, axis].sum(), 6.0)   # 3 x 2 cells of area 1
        assert np.bincount(cell).tolist() == [2] * 6
    with pytest.raises(DatasetError, match="exactly one dim of size 1"):
        cells.grid_triangles((2, 2, 2))


def test_edges_of_a_tetrahedron_surface():
    faces = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    assert len(cells.face_edges(faces)) == 12
    assert cells.unique_edges(faces).tolist() == [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]]


def test_cell_components_by_vertex_edge_and_face():
    tris = np.array([[0, 1, 2], [1, 3, 2], [2, 4, 5], [6, 7, 8]])     # 0-1 share an edge, 1-2 a vertex
    blocks = [(CellType.TRIANGLE, np.arange(4), tris)]
    assert cells.cell_components(4, blocks, "vertex").tolist() == [0, 0, 0, 1]
    assert cells.cell_components(4, blocks, "edge").tolist() == [0, 0, 1, 2]
    pts, hexes = _two_hexes()
    hb = [(CellType.HEXAHEDRON, np.arange(2), hexes)]
    assert cells.cell_components(2, hb, "face").tolist() == [0, 0]
    key_cells, keys = cells.cell_entity_keys(hb, "face")
    assert len(keys) == 12 and (np.sort(keys, axis=1) == keys).all()


# ----------------------------------------------------------------------------- tetrahedra


def _tet_volumes(p, t):
    a, b, c, d = (p[t[:, q]] for q in range(4))
    return np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) / 6


def test_hex_splits_fill_the_hex_with_positive_tets():
    pts, hexes = _two_hexes()
    t6, parent = tets.hex_tets(hexes)
    v = _tet_volumes(pts, t6)
    assert (v > 0).all() and np.isclose(v.sum(), 2.0) and np.bincount(parent).tolist() == [6, 6]
    assert tets.hex_split_conforms(hexes)
    t24, parent, fc, cc = tets.conforming_hex_tets(pts, hexes)
    ext = tets.extend_to_centres(pts, fc, cc)
    assert len(fc) == 11 and len(ext) == len(pts) + 11 + 2
    assert np.allclose(ext[len(pts) + 11:], [[0.5, 0.5, 0.5], [1.5, 0.5, 0.5]])
    v = _tet_volumes(ext, t24)
    assert np.isclose(np.abs(v).sum(), 2.0) and (np.abs(v) > 0).all()


def test_hex_split_conformity_detects_a_renumbered_neighbour():
    pts, hexes = _two_hexes()
    turned = hexes.copy()
    turned[1] = turned[1][[2, 3, 0, 1, 6, 7, 4, 5]]              # same hex, numbered from the opposite corner
    assert not tets.hex_split_conforms(turned)
    ug = UnstructuredGrid.from_cells(pts, {"hexahedron": turned})
    t, parent, ext = tets.volume_tets(ug)
    assert ext is not None and len(t) == 48


# ----------------------------------------------------------------------------- attributes


def test_time_step_and_flat_views():
    a = np.arange(2 * 3 * 2 * 4, dtype=float).reshape(2, 3, 2, 4)
    img = ImageData((2, 3, 2), point_data={"a": a}, times=[0, 1, 2, 3])
    assert np.array_equal(attributes.time_step(img, a, 2), a[:, :, :, 2])
    assert np.array_equal(attributes.time_step(img, a, None), a[:, :, :, 0])
    with pytest.raises(DatasetError, match=r"time_index 4 out of range \[0, 4\)"):
        attributes.time_step(img, a, 4)
    flat = attributes.flat_point_data(img, 1)["a"]
    assert np.array_equal(flat, a[:, :, :, 1].reshape(-1, order="F"))
    c = np.ascontiguousarray(a[:, :, :, 1])
    assert np.array_equal(attributes.FlatView(c)[np.arange(12)], flat)


def test_lerp_hits_the_end_points_and_the_middle():
    a = np.array([[0.0, 10.0], [2.0, 20.0], [4.0, 40.0]])
    out = attributes.lerp(a, np.array([0, 1, 0]), np.array([1, 2, 2]), np.array([0.0, 1.0, 0.5]))
    assert out.tolist() == [[0.0, 10.0], [4.0, 40.0], [2.0, 25.0]]
    ints = attributes.lerp(np.array([0, 3], np.int16), np.array([0]), np.array([1]), np.array([0.5]))
    assert ints.dtype == np.float32 and ints.tolist() == [1.5]


def test_point_to_cell_and_cell_centres():
    g = RectilinearGrid([0, 1, 3], [0, 2], [0, 1, 2, 4])
    x = np.broadcast_to(np.array([0.0, 1, 3])[:, None, None], g.dims)
    assert np.allclose(attributes.point_to_cell(g, x)[:, 0, 0], [0.5, 2.0])
    cc = attributes.cell_centers(g)
    assert cc.shape == (g.n_cells, 3) and np.allclose(cc[:2], [[0.5, 1, 0.5], [2, 1, 0.5]])


def test_composed_index_maps_back_through_the_input_map():
    ids = np.array([2, 0])
    assert attributes.composed_index({"source_index": np.array([7, 8, 9])}, "source_index", ids).tolist() == [9, 7]
    assert attributes.composed_index({}, "source_index", ids) is ids


# ----------------------------------------------------------------------------- array-level halves


def test_point_mask_ops_and_nan():
    v = np.array([0.0, 1.0, np.nan, 3.0])
    assert point_mask(v, ">=", 1).tolist() == [False, True, False, True]
    assert point_mask(v, "<=", 1).tolist() == [True, True, False, False]
    assert point_mask(v, "range", lo=0.5, hi=3).tolist() == [False, True, False, True]
    assert point_mask(v, "approx", 3.2, tol=0.25).tolist() == [False, False, False, True]
    with pytest.raises(DatasetError, match="unknown op"):
        point_mask(v, "==", 1)


def test_cell_mask_criteria():
    v = np.array([0.0, 1.0, 2.0, 3.0])
    conn = np.array([[0, 1], [1, 2], [2, 3]])
    assert cell_mask(v, conn, lo=1.5, criterion="any").tolist() == [False, True, True]
    assert cell_mask(v, conn, lo=1.5, criterion="all").tolist() == [False, False, True]
    assert cell_mask(v, conn, hi=1.5, criterion="center").tolist() == [True, True, False]


def test_gradient_magnitude_of_a_linear_field():
    x, y = np.meshgrid(np.arange(5.0), np.arange(4.0), indexing="ij")
    f = (3 * x + 4 * 0.5 * y)[:, :, None] * np.ones((1, 1, 3))
    g = gradient_magnitude(f, (1.0, np.arange(4.0) * 0.5, 1.0))
    assert np.allclose(g, np.hypot(3, 4))          # d/dy in world units: 4 * 0.5 per 0.5 -> 4


def test_locate_on_axes_reconstructs_the_query_points():
    axes = [np.array([0.0, 1, 3]), np.array([0.0, 2]), np.array([-1.0, 0, 5])]
    q = np.array([[0.5, 1.0, 2.5], [3.0, 2.0, -1.0], [3.5, 0, 0]])
    i0, frac, valid = locate_on_axes(axes, q)
    assert valid.tolist() == [True, True, False]
    back = np.stack([axes[a][i0[:, a]] + frac[:, a] * (axes[a][i0[:, a] + 1] - axes[a][i0[:, a]])
                     for a in range(3)], axis=1)
    assert np.allclose(back[:2], q[:2])
    u = locate_on_axes([np.arange(4.0)] * 3, q, origin=np.zeros(3), spacing=np.ones(3))
    s = locate_on_axes([np.arange(4.0)] * 3, q)
    assert all(np.allclose(a, b) for a, b in zip(u, s))


def test_sample_triangles_lie_on_their_faces_in_proportion_to_area():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [3, 0, 1], [5, 0, 1], [3, 3, 1]], float)
    faces = np.array([[0, 1, 2], [3, 4, 5]])                     # areas 0.5 and 3
    p, f, b = sample_triangles(pts, faces, 20000, np.random.default_rng(3))
    assert (b >= 0).all() and np.allclose(b.sum(axis=1), 1)
    assert np.allclose(p, np.einsum("nk,nkd->nd", b, pts[faces[f]]))
    assert abs(np.mean(f == 1) - 3 / 3.5) < 0.01
    _, f, _ = sample_triangles(pts, faces, 100, np.random.default_rng(3), weights=np.array([1.0, 0.0]))
    assert (f == 0).all()


def test_brick_indices_stride_and_clamp():
    pidx, cidx = brick_indices((10, 5, 1), (2, 8), None, None, stride=3)
    assert [p.tolist() for p in pidx] == [[2, 5, 8], [0, 3], [0]]
    assert [c.tolist() for c in cidx] == [[2, 5], [0], [0]]
    pidx, _ = brick_indices((10, 5, 1), (-4, 20), None, None, clamp=True)
    assert pidx[0].tolist() == list(range(10))
    with pytest.raises(DatasetError, match=r"extent i=\(-4, 20\) out of range"):
        brick_indices((10, 5, 1), (-4, 20))


def test_compact_renumbers_only_the_used_points():
    used, conn = cells.compact(np.array([[7, 3, 9], [3, 9, 12]]))
    assert used.tolist() == [3, 7, 9, 12] and conn.tolist() == [[1, 0, 2], [0, 2, 3]]
    assert np.array_equal(used[conn], [[7, 3, 9], [3, 9, 12]])


def test_edge_radii_are_the_longest_incident_edge():
    pts = np.array([[0, 0, 0], [3, 0, 0], [0, 4, 0], [9, 9, 9]], float)
    r = edge_radii(pts, np.array([[0, 1, 2]]), 1.0)
    assert r.tolist() == [4.0, 5.0, 5.0, 0.0]

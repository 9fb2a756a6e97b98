"""Polygon cells (VTK type 7, any number >= 3 of corners): construction, fan triangulation, the .vtu round
trip, and the grid algorithms (contour, cut, outer faces, selection, components) on them (drawing them:
tests/render/test_polygon_cells_drawn.py).

Truth: shoelace areas and hand-counted sides of small hand-made polygon grids, brute-force geometry.
"""
from __future__ import annotations

import numpy as np
import pytest

from splatview.algorithms import io
from splatview.algorithms.core.cells import polygon_edges, polygon_fans, polygon_triangles, triangulate_polygons
from splatview.algorithms.core.datasets import CellType, DatasetError, UnstructuredGrid
from splatview.algorithms.extract import implicit
from splatview.algorithms.extract.contour import contour
from splatview.algorithms.extract.cutting import cut, outer_faces
from splatview.algorithms.extract.selection import connected_components, select_cells


def _hexagon_grid():
    """A unit hexagon around the origin split by nothing, a quad-shaped polygon to its right sharing one
    side, a triangle cell, and a detached pentagon far away (x > 10)."""
    a = np.linspace(0, 2 * np.pi, 7)[:-1]
    hexa = np.c_[np.cos(a), np.sin(a), np.zeros(6)]          # 0..5; side 0-5 lies at x ~ 0.5..1
    extra = np.array([[2.0, -0.5, 0], [2.0, 0.5, 0]])       # 6, 7
    b = np.linspace(0, 2 * np.pi, 6)[:-1]
    pent = np.c_[12 + np.cos(b), np.sin(b), np.zeros(5)]    # 8..12
    tri = np.array([[0.0, 3.0, 0], [1.0, 3.0, 0], [0.0, 4.0, 0]])  # 13..15
    pts = np.concatenate([hexa, extra, pent, tri])
    cells = [("polygon", [[0, 1, 2, 3, 4, 5], [5, 6, 7, 0], list(range(8, 13))]), ("triangle", [[13, 14, 15]])]
    return UnstructuredGrid.from_cells(pts, cells, point_data={"x": pts[:, 0].copy()},
                                       cell_data={"id": np.array([10.0, 11.0, 12.0, 13.0])})


def _shoelace(p):
    x, y = p[:, 0], p[:, 1]
    return 0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def test_polygon_cells_of_varying_size_are_stored_with_offsets():
    g = _hexagon_grid()
    assert g.cell_types.tolist() == [CellType.POLYGON] * 3 + [CellType.TRIANGLE]
    assert np.diff(g.offsets).tolist() == [6, 4, 5, 3]
    ids, off, conn = g.polygons()
    assert ids.tolist() == [0, 1, 2]
    assert conn[off[1]:off[2]].tolist() == [5, 6, 7, 0]
    blocks = {(nm, c.shape[1]): i.tolist() for nm, i, c in g.cell_blocks()}
    assert blocks == {("triangle", 3): [3], ("polygon", 4): [1], ("polygon", 5): [2], ("polygon", 6): [0]}
    assert "3 polygon" in repr(g)


@pytest.mark.parametrize("cells", [[[0, 1]], [[0, 1, 2], [0]]])
def test_polygon_with_fewer_than_three_corners_is_refused(cells):
    with pytest.raises(DatasetError, match="at least 3"):
        UnstructuredGrid.from_cells(np.eye(3), {"polygon": cells})


def test_raw_polygon_cell_with_two_points_is_refused():
    with pytest.raises(DatasetError, match="polygon has 2 points, expected at least 3"):
        UnstructuredGrid(np.eye(3), [CellType.POLYGON], [0, 1], [0, 2])


def test_cells_of_type_refuses_polygons_by_name():
    with pytest.raises(DatasetError, match="polygon.*polygons()"):
        _hexagon_grid().cells_of_type(CellType.POLYGON)


def test_polygon_fans_cover_each_convex_polygon_with_its_area_and_orientation():
    g = _hexagon_grid()
    ids, off, conn = g.polygons()
    tris, owner = polygon_fans(off, conn)
    assert len(tris) == len(conn) - 2 * len(ids)
    p = g.points.astype(np.float64)
    e1, e2 = p[tris[:, 1]] - p[tris[:, 0]], p[tris[:, 2]] - p[tris[:, 0]]
    signed = 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    assert np.all(signed > 0)                                # counter-clockwise like the polygons
    for i in range(len(ids)):
        ring = p[conn[off[i]:off[i + 1]]]
        assert np.isclose(signed[owner == i].sum(), _shoelace(ring))


#: a U shape whose first corner (5, 1) sees outside the polygon: its fan would cover the notch
U_SHAPE = np.array([[5, 1], [5, 5], [4, 5], [4, 2], [1, 2], [1, 5], [0, 5], [0, 0], [5, 0]], float)


def _inside(poly, q):
    """Even-odd point in polygon."""
    x, y = q
    c = False
    for i in range(len(poly)):
        (x0, y0), (x1, y1) = poly[i], poly[(i + 1) % len(poly)]
        if (y0 > y) != (y1 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
            c = not c
    return c


def _comb(teeth=5):
    """A comb: the bottom side, then ``teeth`` trapezoid teeth from right to left (counter-clockwise)."""
    top = [(float(teeth), 1.0)]
    for i in reversed(range(teeth)):
        top += [(i + 0.75, 3.0), (i + 0.25, 3.0), (float(i), 1.0)]
    return np.array([(0.0, 0.0), (float(teeth), 0.0)] + top, float)


def _check_triangulation(ring2d, points3d=None):
    k = len(ring2d)
    pts = np.c_[ring2d, np.zeros(k)] if points3d is None else points3d
    tris, owner = polygon_triangles(pts, [0, k], np.arange(k))
    assert tris.shape == (k - 2, 3) and np.all(owner == 0)
    a, b, c = (ring2d[tris[:, i]] for i in range(3))
    signed = 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))
    area = _shoelace(ring2d)
    assert np.all(np.sign(signed) == np.sign(area))           # the polygon's orientation, no flat triangles
    assert np.isclose(signed.sum(), area)
    cen = (a + b + c) / 3
    assert all(_inside(ring2d, q) for q in cen)               # no triangle outside the polygon
    return tris


@pytest.mark.parametrize("ring", [U_SHAPE, U_SHAPE[::-1], _comb()[1:], _comb(9)[::-1]],
                         ids=["U", "U-cw", "comb", "comb9-cw"])
def test_concave_polygons_are_ear_clipped_inside_themselves(ring):
    fan_area_outside = any(not _inside(ring, (ring[0] + ring[i] + ring[i + 1]) / 3) for i in range(1, len(ring) - 1))
    assert fan_area_outside                                   # the fan would be wrong on these
    _check_triangulation(ring)


def test_concave_polygon_in_a_tilted_plane():
    rot = np.linalg.qr(np.random.default_rng(0).normal(size=(3, 3)))[0]
    pts = np.c_[U_SHAPE, np.zeros(len(U_SHAPE))] @ rot.T + [3.0, -1.0, 2.0]
    tris = _check_triangulation(U_SHAPE, pts)
    area = 0.5 * np.linalg.norm(np.cross(pts[tris[:, 1]] - pts[tris[:, 0]], pts[tris[:, 2]] - pts[tris[:, 0]]), axis=1)
    assert np.isclose(area.sum(), abs(_shoelace(U_SHAPE)))


def test_convex_polygons_get_the_fan():
    g = _hexagon_grid()
    ids, off, conn = g.polygons()
    t1, o1 = polygon_triangles(g.points, off, conn)
    t2, o2 = polygon_fans(off, conn)
    assert np.array_equal(t1, t2) and np.array_equal(o1, o2)


def test_polygon_edges_close_each_ring():
    edges, owner = polygon_edges([0, 3, 7], [4, 5, 6, 0, 1, 2, 3])
    assert edges.tolist() == [[4, 5], [5, 6], [6, 4], [0, 1], [1, 2], [2, 3], [3, 0]]
    assert owner.tolist() == [0, 0, 0, 1, 1, 1, 1]


def test_triangulate_polygons_keeps_other_cells_and_maps_cell_data():
    g = _hexagon_grid()
    t = triangulate_polygons(g)
    assert set(t.cell_types.tolist()) == {CellType.TRIANGLE}
    assert t.cell_data["source_cell"].tolist() == [0, 0, 0, 0, 1, 1, 2, 2, 2, 3]
    assert t.cell_data["id"].tolist() == [10.0] * 4 + [11.0] * 2 + [12.0] * 3 + [13.0]
    assert np.array_equal(t.connectivity[-3:], [13, 14, 15])
    assert triangulate_polygons(t) is t


@pytest.mark.parametrize("encoding", ["appended", "ascii", "binary"])
def test_vtu_round_trip_keeps_polygon_cells(tmp_path, encoding):
    g = _hexagon_grid()
    path = tmp_path / "poly.vtu"
    io.write(path, g, encoding=encoding)
    r = io.read(path)
    assert r.cell_types.tolist() == g.cell_types.tolist()
    assert np.array_equal(r.offsets, g.offsets) and np.array_equal(r.connectivity, g.connectivity)
    assert np.array_equal(r.cell_data["id"], g.cell_data["id"])


def test_vtu_written_by_hand_with_a_polygon_cell_reads(tmp_path):
    path = tmp_path / "hand.vtu"
    path.write_text(
        '<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="0.1"><UnstructuredGrid>'
        '<Piece NumberOfPoints="5" NumberOfCells="1"><Points>'
        '<DataArray type="Float32" NumberOfComponents="3" format="ascii">0 0 0 1 0 0 1.5 1 0 0.5 1.5 0 -0.5 1 0'
        '</DataArray></Points><Cells>'
        '<DataArray type="Int32" Name="connectivity" format="ascii">0 1 2 3 4</DataArray>'
        '<DataArray type="Int32" Name="offsets" format="ascii">5</DataArray>'
        '<DataArray type="UInt8" Name="types" format="ascii">7</DataArray>'
        '</Cells></Piece></UnstructuredGrid></VTKFile>\n')
    r = io.read(path)
    assert r.cell_types.tolist() == [7] and r.connectivity.tolist() == [0, 1, 2, 3, 4]


def test_polygon_grid_cannot_be_written_as_a_triangle_mesh_format(tmp_path):
    with pytest.raises(DatasetError, match="3 polygon"):
        io.write(tmp_path / "x.ply", _hexagon_grid())


def test_contour_of_x_on_polygons_is_the_line_x_equals_iso():
    g = _hexagon_grid()
    out = contour(g, g.point_data["x"], 0.25)
    p = out.points.astype(np.float64)
    assert len(p) and np.allclose(p[:, 0], 0.25, atol=1e-6)
    segs = out.connectivity.reshape(-1, 2)
    length = np.linalg.norm(p[segs[:, 0]] - p[segs[:, 1]], axis=1).sum()
    # x = 0.25 crosses the hexagon from y = -sqrt(3)/2 to sqrt(3)/2 (its top and bottom sides) and the
    # triangle cell from y = 3 to 3.75
    assert np.isclose(length, np.sqrt(3) + 0.75, atol=1e-5)
    assert set(out.cell_data["source_cell"].tolist()) == {0, 3}


def test_plane_cut_through_polygons_crosses_the_shared_side_cells():
    g = _hexagon_grid()
    out = cut(g, implicit.Plane(1, 0, 0, -1.5))
    assert set(out.cell_data["source_cell"].tolist()) == {1}
    assert np.allclose(out.points[:, 0], 1.5, atol=1e-6)


def test_outer_faces_of_polygons_have_the_polygon_areas():
    g = _hexagon_grid()
    m = outer_faces(g)
    area = np.bincount(m.cell_data["source_cell"], weights=m.face_areas(), minlength=4)
    a = 3 * np.sqrt(3) / 2
    assert np.allclose(area[[0, 2, 3]], [a, 5 / 2 * np.sin(2 * np.pi / 5), 0.5], atol=1e-5)
    ring = g.points[[5, 6, 7, 0]].astype(np.float64)
    assert np.isclose(area[1], _shoelace(ring), atol=1e-5)


def test_select_cells_keeps_polygons_of_every_size():
    g = _hexagon_grid()
    out = select_cells(g, "id", 10.5, 12.5)
    assert out.cell_types.tolist() == [CellType.POLYGON, CellType.POLYGON]
    assert np.diff(out.offsets).tolist() == [4, 5]
    assert out.cell_data["source_cell"].tolist() == [1, 2]


@pytest.mark.parametrize("connectivity", ["vertex", "edge"])
def test_connected_components_of_polygons(connectivity):
    g = _hexagon_grid()
    out = connected_components(g, connectivity)
    lab = out.cell_data["component"]
    assert lab[0] == lab[1] and len({int(lab[0]), int(lab[2]), int(lab[3])}) == 3


def test_polygon_only_grid_with_one_polygon_size_per_cell_has_components():
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0], [2, 1, 0], [5, 5, 0], [6, 5, 0],
                    [6, 6, 0]], float)
    g = UnstructuredGrid.from_cells(pts, {"polygon": [[0, 1, 2, 3], [1, 4, 5, 2], [6, 7, 8]]})
    lab = connected_components(g, "edge").cell_data["component"]
    assert lab[0] == lab[1] != lab[2]

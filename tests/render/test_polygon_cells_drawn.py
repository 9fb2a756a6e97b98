"""Polygon cells on screen: the mesh pass fills a regular hexagon cell (its fan triangles cover exactly its
area) and the wireframe draws its six sides, not the diagonals of the fan; the render geometry's edges of a
mixed polygon grid are the polygons' sides."""
import numpy as np
from render_helpers import render

from splatview.algorithms.core.datasets import UnstructuredGrid
from splatview.app import render_geometry as rg
from splatview.app.camera import Camera
from splatview.app.scene import Layer, RenderSettings

S = 256


def _hexagon():
    a = np.linspace(0, 2 * np.pi, 7)[:-1]
    return UnstructuredGrid.from_cells(np.c_[np.cos(a), np.sin(a), np.zeros(6)], {"polygon": [list(range(6))]})


def _grid():
    """A hexagon and a quad-shaped polygon sharing a side, a detached pentagon, and a triangle cell."""
    a = np.linspace(0, 2 * np.pi, 7)[:-1]
    b = np.linspace(0, 2 * np.pi, 6)[:-1]
    pts = np.concatenate([np.c_[np.cos(a), np.sin(a), np.zeros(6)], [[2.0, -0.5, 0], [2.0, 0.5, 0]],
                          np.c_[12 + np.cos(b), np.sin(b), np.zeros(5)], [[0.0, 3.0, 0], [1.0, 3.0, 0], [0.0, 4.0, 0]]])
    return UnstructuredGrid.from_cells(pts, [("polygon", [[0, 1, 2, 3, 4, 5], [5, 6, 7, 0], list(range(8, 13))]),
                                             ("triangle", [[13, 14, 15]])])


def _front():
    return Camera(position=(0, 0, 4), target=(0, 0, 0), up=(0, 1, 0), fov_y=40, ortho=True, ortho_height=2.4)


def test_hexagon_cell_is_filled_over_its_area(renderer):
    img = render(renderer, _hexagon(), _front(), (S, S), lighting=False, background=(0, 0, 0),
                 color=(1.0, 1.0, 1.0)).rgb().astype(int)
    covered = (img.sum(-1) > 300).sum()
    px = (S / 2.4) ** 2                         # pixels per unit area
    assert abs(covered / px - 3 * np.sqrt(3) / 2) < 0.03 * 3 * np.sqrt(3) / 2


def test_hexagon_wireframe_has_its_sides_and_no_fan_diagonals(renderer):
    kw = dict(lighting=False, background=(1, 1, 1), color=(0.9, 0.9, 0.9))
    plain = render(renderer, _hexagon(), _front(), (S, S), **kw).rgb().astype(int)
    wf = render(renderer, _hexagon(), _front(), (S, S), wireframe=True, **kw).rgb().astype(int)
    changed = np.abs(wf - plain).sum(-1) > 30
    c = S // 2
    # the fan from corner 0 = (1, 0) has the diagonal 0-3 through the centre along y = 0: no line there
    assert not changed[c - 2:c + 3, c - 40:c + 40].any()
    # the side between corners 0 = (1, 0) and 1 = (1/2, sqrt(3)/2) is drawn: its midpoint (3/4, sqrt(3)/4)
    mx, my = int(round(c + 0.75 * S / 2.4)), int(round(c - np.sqrt(3) / 4 * S / 2.4))
    assert changed[my - 2:my + 3, mx - 2:mx + 3].any()


def test_render_geometry_draws_polygons_as_fans_with_their_sides_as_wireframe():
    g = _grid()
    geo = rg.render_geometry(Layer("p", g), RenderSettings(mode="mesh"))
    tri = geo.triangles
    assert tri.count == 4 + 2 + 3 + 1
    e = tri.edges
    pts = tri.edge_points.astype(np.float64)
    got = {tuple(sorted((tuple(np.round(pts[a], 5)), tuple(np.round(pts[b], 5))))) for a, b in e}
    rings = [[0, 1, 2, 3, 4, 5], [5, 6, 7, 0], [8, 9, 10, 11, 12], [13, 14, 15]]
    p = g.points.astype(np.float64)
    want = {tuple(sorted((tuple(np.round(p[r[i]], 5)), tuple(np.round(p[r[(i + 1) % len(r)]], 5)))))
            for r in rings for i in range(len(r))}
    assert len(e) == len(got) == 17 and got == want      # 6 + 4 - 1 shared + 5 + 3 sides, no fan diagonals


def test_concave_polygon_is_filled_over_its_area_only_with_its_sides_as_wireframe(renderer):
    # a U whose first corner (0.9, -0.7) sees outside it: a fan from there would also fill the notch
    u = np.array([[5, 1], [5, 5], [4, 5], [4, 2], [1, 2], [1, 5], [0, 5], [0, 0], [5, 0]], float) * 0.4 - 1.0
    g = UnstructuredGrid.from_cells(np.c_[u, np.zeros(9)], {"polygon": [list(range(9))]})
    img = render(renderer, g, _front(), (S, S), lighting=False, background=(0, 0, 0),
                 color=(1.0, 1.0, 1.0)).rgb().astype(int)
    covered = (img.sum(-1) > 300).sum()
    area = 16 * 0.4 ** 2
    assert abs(covered / (S / 2.4) ** 2 - area) < 0.03 * area
    c = S // 2                                   # the notch's centre (0, 0.3) stays background
    assert img[int(round(c - 0.3 * S / 2.4)), c].sum() == 0
    tri = rg.render_geometry(Layer("u", g), RenderSettings(mode="mesh")).triangles
    assert tri.count == 7 and len(tri.edges) == 9

"""Cells and per-cell attributes in every mode: cell scalars averaged onto splats, one color per line
segment, vertex cells and meshes without faces drawn as points, per-face colors keeping smooth normals,
zero-length normals still shaded."""
import numpy as np
import pytest
from render_helpers import BLACK, background_mask, colormap_ends, framed, has_color, render, shot

from splatview.algorithms.core.datasets import TriangleMesh, UnstructuredGrid

BG = BLACK
PTS = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], float)


@pytest.mark.parametrize("mode", ["disc", "points", "gaussian"])
def test_unstructured_cell_scalar_on_splats(renderer, mode):
    """Splatting an unstructured grid colored by a cell scalar averages the cells onto their points:
    the point only in cell 0 gets the low end, the one only in cell 1 the high end of the colormap."""
    ug = UnstructuredGrid.from_cells(PTS, {"tetra": [[0, 1, 2, 3], [1, 2, 3, 4]]},
                                     cell_data={"c": np.array([0.0, 10.0])})
    img = shot(renderer, ug, mode=mode, scalar="c", point_size=6.0)
    lo, hi = colormap_ends()
    tol = 3 if mode != "gaussian" else 12
    assert has_color(img, lo, tol) and has_color(img, hi, tol)


def test_line_cells_cell_scalar(renderer):
    """Line cells colored by a cell scalar: one colormap end per segment (used to show the palette)."""
    ug = UnstructuredGrid.from_cells(PTS, {"line": [[0, 1], [2, 4]]}, cell_data={"c": np.array([0.0, 10.0])})
    img = shot(renderer, ug, scalar="c")
    lo, hi = colormap_ends()
    assert has_color(img, lo) and has_color(img, hi)


def test_vertex_cells_and_faceless_mesh_are_drawn(renderer):
    """A .vtu point set (vertex cells) and a mesh without faces show their points in the default mode
    (they used to render nothing)."""
    rng = np.random.default_rng(0)
    p = rng.random((50, 3))
    ug = UnstructuredGrid.from_cells(p, {"vertex": np.arange(50)[:, None]}, point_data={"s": p[:, 0]})
    img = shot(renderer, ug, scalar="s", point_size=3.0)
    lo, hi = colormap_ends()
    assert (~background_mask(img, BG)).sum() > 50
    assert has_color(img, lo, 40) and has_color(img, hi, 40)
    mesh = TriangleMesh(p, np.zeros((0, 3), np.int32))
    assert (~background_mask(shot(renderer, mesh, point_size=3.0), BG)).sum() > 50
    for mode in ("disc", "points"):
        assert (~background_mask(shot(renderer, mesh, mode=mode), BG)).sum() > 50, mode


def test_cell_scalar_keeps_smooth_normals(renderer):
    """A constant cell scalar and the same constant as a point scalar give the same Phong image: coloring
    per face must not replace the smooth vertex normals by face normals (faceted spheres)."""
    from splatview.assets.surfaces import sphere_mesh
    m = sphere_mesh(3)
    a = m.replace(cell_data={"v": np.full(m.n_faces, 0.5)})
    b = m.replace(point_data={"v": np.full(m.n_points, 0.5)})
    kw = dict(lighting=True, background=BG, legend=False, scalar="v", scalar_range=(0.0, 1.0), shading="phong")
    cam = framed(a, size=(128, 128))
    ia = render(renderer, a, cam, (128, 128), **kw).rgb().astype(int)
    ib = render(renderer, b, cam, (128, 128), **kw).rgb().astype(int)
    assert np.abs(ia - ib).max() <= 2


def test_zero_length_normals_do_not_give_black_pixels():
    """A mesh whose stored normals are all zero still shades (Phong / Gouraud) instead of NaN-black."""
    from splatview.algorithms.core.datasets import TriangleMesh as _TM
    from splatview.app.api import render_image as _ri
    from splatview.app.camera import Camera as _C
    m = _TM([[-1, -1, 0], [1, -1, 0], [0, 1, 0]], [[0, 1, 2]], normals=np.zeros((3, 3)))
    cam = _C(position=(0, 0, 4), target=(0, 0, 0), up=(0, 1, 0))
    for shading in ("phong", "gouraud"):
        img = _ri(m, camera=cam, size=(64, 64), background=(0, 0, 0), color=(0.8, 0.8, 0.8), shading=shading)
        center = img[32, 32].astype(int)
        assert center.min() > 100, (shading, center)

"""Grids and line cells in the renderer: a brick's boundary surface colored by its scalar, volume
slices through a 3D texture, unstructured line cells drawn where they project, curves and single points
of sliced grids, grids with only cell attributes, and time steps."""
import numpy as np
from render_helpers import BLACK, background_mask, colormap_ends, has_color, render, shot

from splatview.algorithms.core.datasets import ImageData, RectilinearGrid, UnstructuredGrid
from splatview.app.camera import Camera
from splatview.app.scene import Layer

BG = BLACK

S = 128


def cam():
    return Camera(position=(0, 0, 5), target=(0, 0, 0), up=(0, 1, 0), ortho=True, ortho_height=3.0)


def linear_volume():
    n = 21
    im = ImageData((n, n, n), origin=(-1, -1, -1), spacing=(0.1, 0.1, 0.1))
    x = im.axis_coords(0)[:, None, None] * np.ones((n, n, n))
    return im.replace(point_data={"x": x.astype(np.float32)})


def _expected(cols, cmap):
    from matplotlib import colormaps
    xw = (cols + 0.5 - S / 2) * 3.0 / S
    return colormaps[cmap](np.clip((xw + 1) / 2, 0, 1))[:, :3] * 255


def test_brick_surface_and_slices_show_the_scalar():
    """A volume with f = x seen down -z, unlit, gray colormap over [-1, 1]: in both the boundary-surface
    and the slices styles the pixel intensity along the middle row follows x (within 4/255)."""
    from splatview.app.api import headless_renderer
    r = headless_renderer()
    cols = np.arange(S // 2 - 36, S // 2 + 36, 6)
    for style in ("surface", "slices"):
        img = render(r, linear_volume(), cam(), (S, S), lighting=False, colormap="gray",
                     scalar_range=(-1.0, 1.0), volume_style=style).rgb().astype(float)
        got = img[S // 2, cols]
        err = np.abs(got - _expected(cols, "gray")).max()
        assert err <= 4.5, (style, err)


def test_line_cells_draw_on_their_projection():
    """A unit square outline of four line cells: the pixels on its projected edges are drawn, the
    interior and the outside stay background."""
    from splatview.app.api import headless_renderer
    pts = [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]]
    ug = UnstructuredGrid.from_cells(pts, {"line": [[0, 1], [1, 2], [2, 3], [3, 0]]})
    img = render(headless_renderer(), ug, cam(), (S, S), background=(0, 0, 0), color=(1, 1, 1)).rgb()
    on = img.sum(-1) > 0
    e0, e1 = int(S / 2 - S / 3), int(S / 2 + S / 3)      # the square spans 2 of 3 world units
    assert on[S // 2, e0 - 1:e0 + 2].any() and on[S // 2, e1 - 2:e1 + 1].any()
    assert on[e0 - 1:e0 + 2, S // 2].any() and on[e1 - 2:e1 + 1, S // 2].any()
    assert not on[e0 + 4:e1 - 4, e0 + 4:e1 - 4].any()
    assert not on[:e0 - 4].any() and not on[e1 + 4:].any()


def test_curve_and_point_grids_render(renderer):
    """A curve through two slice axes (dims n×1×1, what the Cutting panel's "Extract curve" makes) is
    drawn as a colored polyline; a single-point grid as one point. Both used to raise in grid_surface
    and blank the whole frame."""
    from splatview.algorithms.extract.cutting import slice_axes
    from splatview.assets.phantom import head_phantom
    curve = slice_axes(head_phantom(16), {"x": 8, "y": 8})
    assert sorted(curve.dims) == [1, 1, 16]
    img = shot(renderer, curve)
    assert (~background_mask(img, BG)).sum() > 10
    one = ImageData((1, 1, 1), point_data={"s": np.array([2.0])})
    img = shot(renderer, one, point_size=4.0)
    assert 0 < (~background_mask(img, BG)).sum() <= 64


def test_imagedata_without_point_data_uses_surface(renderer):
    """An ImageData with only a cell attribute (or none) has nothing to put in a 3D texture: it is drawn
    as its boundary surface, colored by the cell scalar, instead of failing the frame."""
    c = np.zeros((3, 3, 3))
    c[0] = 1.0
    grid = ImageData((4, 4, 4), cell_data={"c": c})
    img = shot(renderer, grid, scalar="c")
    lo, hi = colormap_ends()
    assert has_color(img, lo) and has_color(img, hi)
    bare = ImageData((4, 4, 4))
    assert (~background_mask(shot(renderer, bare), BG)).sum() > 100


def test_grid_surface_shows_cell_scalar(renderer):
    """The surface style of a RectilinearGrid colors by a cell attribute (it used to drop cell data and
    fall back to the palette color)."""
    c = np.zeros((2, 2, 2))
    c[1] = 1.0
    g = RectilinearGrid([0, 1, 3], [0, 1, 2], [0, 1, 2], cell_data={"c": c})
    img = shot(renderer, Layer("g", g, volume_style="surface"), scalar="c")
    lo, hi = colormap_ends()
    assert has_color(img, lo) and has_color(img, hi)


def test_time_step_of_a_grid_is_drawn():
    """An ImageData with a time axis whose scalar is 0 at step 0 and 1 at step 1: with the gray colormap
    over [0, 1], unlit, the drawn surface is black at time 0 and white at time 1."""
    from splatview.app.api import render_image as _ri
    im = ImageData((4, 4, 4), origin=(-1, -1, -1), spacing=(2 / 3,) * 3,
                   point_data={"f": np.stack([np.zeros((4, 4, 4)), np.ones((4, 4, 4))], axis=3)}, times=[0.0, 1.0])
    cam = Camera(position=(0, 0, 5), target=(0, 0, 0), up=(0, 1, 0))
    vals = []
    for t in (0, 1):
        img = _ri(Layer("v", im, time_index=t), camera=cam, size=(64, 64), lighting=False, colormap="gray",
                  scalar_range=(0.0, 1.0), background=(0.5, 0.0, 0.0), legend=False)
        vals.append(img[32, 32].astype(int))
    assert vals[0].max() <= 2 and vals[1].min() >= 253, vals

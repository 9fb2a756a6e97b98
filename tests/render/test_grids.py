"""Grids and line cells in the renderer: a brick's boundary surface colored by its scalar, volume
slices through a 3D texture, and unstructured line cells drawn where they project."""
import numpy as np

from splatview.algorithms.core.datasets import ImageData, UnstructuredGrid
from splatview.app.camera import Camera

from render_helpers import render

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

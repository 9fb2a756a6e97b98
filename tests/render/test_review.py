"""Review regressions: grids that used to fail or lose their attributes, cell scalars on every kind of
cell, point sets without faces, per-frame bounds and GL object counts."""
import numpy as np
import pytest

from algorithms.datasets import ImageData, RectilinearGrid, TriangleMesh, UnstructuredGrid
from app import colormaps
from app.camera import Camera
from app.scene import Layer, RenderSettings

from render_helpers import background_mask, render

BG = (0.0, 0.0, 0.0)
FLAT = dict(lighting=False, background=BG, legend=False)
PTS = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], float)


def _cam(layers, size=(96, 96)):
    from app.api import make_camera
    from app.scene import as_layers
    return make_camera(None, as_layers(layers), size)


def _shot(renderer, data, **kw):
    size = kw.pop("size", (96, 96))
    st = dict(FLAT)
    st.update(kw)
    return render(renderer, data, _cam(data, size), size, **st).rgb()


def _has_color(img, rgb, tol=3):
    return bool((np.abs(img.astype(int) - np.asarray(rgb, int)).max(axis=-1) <= tol).any())


def _ends(cmap="viridis"):
    return colormaps.apply(np.array([0.0, 1.0]), cmap, 0.0, 1.0)


def test_curve_and_point_grids_render(renderer):
    """A curve through two slice axes (dims n×1×1, what the Cutting panel's "Extract curve" makes) is
    drawn as a colored polyline; a single-point grid as one point. Both used to raise in grid_surface
    and blank the whole frame."""
    from algorithms.cutting import slice_axes
    from assets.phantom import head_phantom
    curve = slice_axes(head_phantom(16), {"x": 8, "y": 8})
    assert sorted(curve.dims) == [1, 1, 16]
    img = _shot(renderer, curve)
    assert (~background_mask(img, BG)).sum() > 10
    one = ImageData((1, 1, 1), point_data={"s": np.array([2.0])})
    img = _shot(renderer, one, point_size=4.0)
    assert 0 < (~background_mask(img, BG)).sum() <= 64


def test_imagedata_without_point_data_uses_surface(renderer):
    """An ImageData with only a cell attribute (or none) has nothing to put in a 3D texture: it is drawn
    as its boundary surface, colored by the cell scalar, instead of failing the frame."""
    c = np.zeros((3, 3, 3))
    c[0] = 1.0
    img = ImageData((4, 4, 4), cell_data={"c": c})
    shot = _shot(renderer, img, scalar="c")
    lo, hi = _ends()
    assert _has_color(shot, lo) and _has_color(shot, hi)
    bare = ImageData((4, 4, 4))
    assert (~background_mask(_shot(renderer, bare), BG)).sum() > 100


def test_grid_surface_shows_cell_scalar(renderer):
    """The surface style of a RectilinearGrid colors by a cell attribute (it used to drop cell data and
    fall back to the palette color)."""
    c = np.zeros((2, 2, 2))
    c[1] = 1.0
    g = RectilinearGrid([0, 1, 3], [0, 1, 2], [0, 1, 2], cell_data={"c": c})
    shot = _shot(renderer, Layer("g", g, volume_style="surface"), scalar="c")
    lo, hi = _ends()
    assert _has_color(shot, lo) and _has_color(shot, hi)


@pytest.mark.parametrize("mode", ["disc", "points", "gaussian"])
def test_unstructured_cell_scalar_on_splats(renderer, mode):
    """Splatting an unstructured grid colored by a cell scalar averages the cells onto their points:
    the point only in cell 0 gets the low end, the one only in cell 1 the high end of the colormap."""
    ug = UnstructuredGrid.from_cells(PTS, {"tetra": [[0, 1, 2, 3], [1, 2, 3, 4]]}, cell_data={"c": np.array([0.0, 10.0])})
    shot = _shot(renderer, ug, mode=mode, scalar="c", point_size=6.0)
    lo, hi = _ends()
    tol = 3 if mode != "gaussian" else 12
    assert _has_color(shot, lo, tol) and _has_color(shot, hi, tol)


def test_line_cells_cell_scalar(renderer):
    """Line cells colored by a cell scalar: one colormap end per segment (used to show the palette)."""
    ug = UnstructuredGrid.from_cells(PTS, {"line": [[0, 1], [2, 4]]}, cell_data={"c": np.array([0.0, 10.0])})
    shot = _shot(renderer, ug, scalar="c")
    lo, hi = _ends()
    assert _has_color(shot, lo) and _has_color(shot, hi)


def test_vertex_cells_and_faceless_mesh_are_drawn(renderer):
    """A .vtu point set (vertex cells) and a mesh without faces show their points in the default mode
    (they used to render nothing)."""
    rng = np.random.default_rng(0)
    p = rng.random((50, 3))
    ug = UnstructuredGrid.from_cells(p, {"vertex": np.arange(50)[:, None]}, point_data={"s": p[:, 0]})
    shot = _shot(renderer, ug, scalar="s", point_size=3.0)
    lo, hi = _ends()
    assert (~background_mask(shot, BG)).sum() > 50
    assert _has_color(shot, lo, 40) and _has_color(shot, hi, 40)
    mesh = TriangleMesh(p, np.zeros((0, 3), np.int32))
    assert (~background_mask(_shot(renderer, mesh, point_size=3.0), BG)).sum() > 50
    for mode in ("disc", "points"):
        assert (~background_mask(_shot(renderer, mesh, mode=mode), BG)).sum() > 50, mode


def test_cell_scalar_keeps_smooth_normals(renderer):
    """A constant cell scalar and the same constant as a point scalar give the same Phong image: coloring
    per face must not replace the smooth vertex normals by face normals (faceted spheres)."""
    from assets.surfaces import sphere_mesh
    m = sphere_mesh(3)
    a = m.replace(cell_data={"v": np.full(m.n_faces, 0.5)})
    b = m.replace(point_data={"v": np.full(m.n_points, 0.5)})
    kw = dict(lighting=True, background=BG, legend=False, scalar="v", scalar_range=(0.0, 1.0), shading="phong")
    cam = _cam(a, (128, 128))
    ia = render(renderer, a, cam, (128, 128), **kw).rgb().astype(int)
    ib = render(renderer, b, cam, (128, 128), **kw).rgb().astype(int)
    assert np.abs(ia - ib).max() <= 2


def test_bounds_not_recomputed_every_frame(renderer, monkeypatch):
    """Frame bounds come from a per-layer cache: a 10^6-point cloud's O(N) bounds run once per layer
    version, not once per frame."""
    from algorithms.datasets import PointCloud
    ly = Layer("c", PointCloud(np.random.default_rng(1).random((200, 3)), radii=np.full(200, 0.01)))
    calls = []
    orig = Layer.bounds
    monkeypatch.setattr(Layer, "bounds", lambda self: calls.append(1) or orig(self))
    cam = Camera.default_for_bounds(orig(ly))
    st = RenderSettings(mode="points")
    for _ in range(4):
        renderer.render([ly], cam, st, (32, 32))
    assert len(calls) == 1
    ly.touch()
    renderer.render([ly], cam, st, (32, 32))
    assert len(calls) == 2


def test_line_and_vertex_rebuilds_do_not_leak(renderer):
    """Rebuilding a layer with line and vertex cells (touch) frees its old buffers and vertex arrays."""
    ug = UnstructuredGrid.from_cells(PTS, {"line": [[0, 1], [1, 2]], "vertex": [[3], [4]]},
                                     cell_data={"c": np.arange(4.0)})
    ly = Layer("u", ug, scalar="c")
    cam = Camera.default_for_bounds(ug.bounds)
    st = RenderSettings()
    renderer.render([ly], cam, st, (32, 32))
    before = renderer.t.total
    for _ in range(3):
        ly.touch()
        renderer.render([ly], cam, st, (32, 32))
    assert renderer.t.total == before


@pytest.mark.parametrize("mode", ["disc", "gaussian"])
def test_sphere_layer_in_surfel_mode_is_drawn(renderer, mode):
    """A cloud with radii flagged as spheres (the Render panel's global sphere mode sets the flag) but
    shown in a surfel mode by its own layer mode gets real normals: it used to get zero normals and
    vanish."""
    from algorithms.datasets import PointCloud
    p = np.random.default_rng(0).random((300, 3))
    ds = PointCloud(p, radii=np.full(300, 0.03))
    a = _shot(renderer, Layer("a", ds, mode=mode, as_spheres=True), lighting=True)
    b = _shot(renderer, Layer("b", ds, mode=mode), lighting=True)
    assert (~background_mask(a, BG)).sum() > 100
    assert np.abs(a.astype(int) - b.astype(int)).max() <= 2

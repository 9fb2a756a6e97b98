"""Review regressions: grids that used to fail or lose their attributes, cell scalars on every kind of
cell, point sets without faces, per-frame bounds and GL object counts."""
import numpy as np
import pytest

from splatview.algorithms.core.datasets import ImageData, RectilinearGrid, TriangleMesh, UnstructuredGrid
from splatview.app import colormaps
from splatview.app.camera import Camera
from splatview.app.scene import Layer, RenderSettings

from render_helpers import background_mask, render

BG = (0.0, 0.0, 0.0)
FLAT = dict(lighting=False, background=BG, legend=False)
PTS = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], float)


def _cam(layers, size=(96, 96)):
    from splatview.app.api import make_camera
    from splatview.app.scene import as_layers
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
    from splatview.algorithms.extract.cutting import slice_axes
    from splatview.assets.phantom import head_phantom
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
    from splatview.assets.surfaces import sphere_mesh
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
    from splatview.algorithms.core.datasets import PointCloud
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
    from splatview.algorithms.core.datasets import PointCloud
    p = np.random.default_rng(0).random((300, 3))
    ds = PointCloud(p, radii=np.full(300, 0.03))
    a = _shot(renderer, Layer("a", ds, mode=mode, as_spheres=True), lighting=True)
    b = _shot(renderer, Layer("b", ds, mode=mode), lighting=True)
    assert (~background_mask(a, BG)).sum() > 100
    assert np.abs(a.astype(int) - b.astype(int)).max() <= 2


def test_degenerate_bounds_are_widened_and_identical_points_render():
    """All points at one place: the scene bounds become a unit box around it, so the default camera
    frames it and the splats show."""
    from splatview.algorithms.core.datasets import PointCloud as _PC
    from splatview.app.api import render_image as _ri
    from splatview.app.scene import combine_bounds
    b = combine_bounds([np.array([[2.0, 3, 4], [2.0, 3, 4]])])
    assert np.allclose(b, [[1.5, 2.5, 3.5], [2.5, 3.5, 4.5]])
    pc = _PC(np.tile([2.0, 3.0, 4.0], (50, 1)), normals=np.tile([0, 0, 1.0], (50, 1)))
    for mode in ("points", "disc", "sphere"):
        img = _ri(pc, mode=mode, size=(64, 64), background=(0, 0, 0), color=(1, 1, 1), lighting=False)
        assert (img.sum(-1) > 0).sum() > 0, mode


def test_one_bad_layer_is_isolated_only_when_asked(monkeypatch):
    """With isolate_errors the renderer skips a layer whose GPU data cannot be built and records why;
    the other layers still draw. Without it the error propagates."""
    from splatview.app.api import headless_renderer, make_camera
    from splatview.app.gpu import layers as gl_layers
    from splatview.app.scene import Layer as _L, RenderSettings as _RS
    from splatview.assets.surfaces import sphere_mesh as _sm
    r = headless_renderer()
    good, bad = _L("good", _sm(2)), _L("bad", _sm(2, center=(3, 0, 0)))
    orig = gl_layers.GpuLayer._build_mesh

    def boom(self, ds, scalar):
        if ds is bad.dataset:
            raise ValueError("broken on purpose")
        return orig(self, ds, scalar)
    monkeypatch.setattr(gl_layers.GpuLayer, "_build_mesh", boom)
    cam = make_camera(None, [good, bad], (96, 96))
    f = r.render([good, bad], cam, _RS(background=(0, 0, 0)), (96, 96), isolate_errors=True)
    assert r.layer_errors == {bad.uid: "ValueError: broken on purpose"}
    assert (f.rgb().sum(-1) > 0).sum() > 100
    with pytest.raises(ValueError, match="broken on purpose"):
        r.render([good, bad], cam, _RS(), (96, 96))


def test_overlay_layers_do_not_change_the_scene_bounds():
    from splatview.app.scene import Layer as _L, scene_bounds
    from splatview.assets.surfaces import sphere_mesh as _sm
    a = _L("a", _sm(1))
    w = _L("widget", _sm(1, center=(10, 0, 0)), overlay=True)
    assert np.allclose(scene_bounds([a, w]), scene_bounds([a]))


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

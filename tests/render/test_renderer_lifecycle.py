"""The renderer's caches and GL objects over many frames: bounds computed once per layer version, rebuilt
layers and light changes leak no GL objects, a stale Frame refuses to read, and a layer that cannot be
drawn is skipped (and reported) only when the caller asks for it."""
import numpy as np
import pytest
from render_helpers import framed, render

from splatview.algorithms.core.datasets import UnstructuredGrid
from splatview.app.camera import Camera
from splatview.app.scene import Layer, RenderSettings
from splatview.assets.surfaces import sphere_cloud

S = 96
PTS = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], float)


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


def test_sphere_texture_cache_is_bounded(renderer):
    """Dragging the light in texture-sphere mode makes a new half-sphere texture per direction; only the
    last few are kept."""
    c = sphere_cloud(300, seed=5)
    ly = Layer("c", c.replace(radii=np.full(300, 0.05, np.float32)), as_spheres=True)
    cam = framed([ly])
    totals = []
    for i in range(12):
        a = 0.3 * i
        render(renderer, [ly], cam, (32, 32), mode="sphere", sphere_variant="texture",
               light_dir=(float(np.cos(a)), float(np.sin(a)), 1.0))
        totals.append(renderer.t.total)
    assert totals[-1] == totals[5], totals


def test_stale_frame_refuses_to_read(renderer):
    c = sphere_cloud(500, seed=3)
    layers = [Layer("c", c)]
    f1 = render(renderer, layers, framed(layers), (S, S), mode="points")
    img1 = f1.rgb()
    f2 = render(renderer, layers, framed(layers, (90, 0, 3)), (S, S), mode="points")
    assert f1.stale and not f2.stale
    with pytest.raises(RuntimeError, match="later render"):
        f1.rgb()
    with pytest.raises(RuntimeError, match="later render"):
        f1.depth()
    assert f2.rgb().shape == img1.shape


def test_one_bad_layer_is_isolated_only_when_asked(monkeypatch):
    """With isolate_errors the renderer skips a layer whose GPU data cannot be built and records why;
    the other layers still draw. Without it the error propagates."""
    from splatview.app import render_geometry
    from splatview.app.api import headless_renderer, make_camera
    from splatview.app.scene import Layer as _L
    from splatview.app.scene import RenderSettings as _RS
    from splatview.assets.surfaces import sphere_mesh as _sm
    r = headless_renderer()
    good, bad = _L("good", _sm(2)), _L("bad", _sm(2, center=(3, 0, 0)))
    orig = render_geometry._build_mesh

    def boom(ds, scalar, geo):
        if ds is bad.dataset:
            raise ValueError("broken on purpose")
        return orig(ds, scalar, geo)
    monkeypatch.setattr(render_geometry, "_build_mesh", boom)
    cam = make_camera(None, [good, bad], (96, 96))
    f = r.render([good, bad], cam, _RS(background=(0, 0, 0)), (96, 96), isolate_errors=True)
    assert r.layer_errors == {bad.uid: "ValueError: broken on purpose"}
    assert (f.rgb().sum(-1) > 0).sum() > 100
    with pytest.raises(ValueError, match="broken on purpose"):
        r.render([good, bad], cam, _RS(), (96, 96))


def test_a_failed_frame_leaves_no_gaussian_layer_behind(monkeypatch):
    """A frame that raises while drawing after queueing a Gaussian layer: the next frame draws only its
    own layers (here none: the image stays background)."""
    from splatview.app.api import headless_renderer
    from splatview.app.gpu.passes import DiscPass
    r = headless_renderer()
    cloud = sphere_cloud(3000, seed=7)
    gauss, disc = Layer("g", cloud, mode="gaussian"), Layer("d", cloud, mode="disc")

    def boom(self, frame, item):
        raise ValueError("broken on purpose")
    monkeypatch.setattr(DiscPass, "draw", boom)
    cam = framed([gauss], size=(64, 64))
    st = RenderSettings(background=(0, 0, 0), legend=False)
    with pytest.raises(ValueError, match="broken on purpose"):
        r.render([gauss, disc], cam, st, (64, 64))
    gauss.visible = False                   # kept (its GPU data too), but not drawn
    assert r.render([gauss], cam, st, (64, 64)).rgb().max() == 0

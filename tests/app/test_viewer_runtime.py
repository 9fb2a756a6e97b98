"""The window's runtime (app/viewer/runtime.py) without a window: the derived data it caches for the panels
and picking (bounds, attribute ranges, KD-trees, the plane widget's geometry) is computed once and let go
with its layer; the layers a frame draws."""
from __future__ import annotations

import gc
import weakref

import numpy as np
import pytest

from splatview.algorithms.core.datasets import ImageData, PointCloud
from splatview.app.viewer import commands
from splatview.app.viewer.runtime import ViewRuntime
from splatview.app.viewer.state import AppState


def _cloud(n=100, seed=0):
    return PointCloud(np.random.default_rng(seed).random((n, 3)), radii=np.full(n, 0.01),
                      point_data={"s": np.arange(n, dtype=float)})


def test_scene_bounds_computed_once_per_dataset_and_released(monkeypatch):
    """The panels, the plane widget and the camera ask for bounds every frame: they come from the dataset's
    own cache (an O(N) reduction once), and nothing in the viewer keeps a deleted layer's dataset alive."""
    st, view = AppState(), ViewRuntime()
    calls = []
    orig = PointCloud._compute_bounds
    monkeypatch.setattr(PointCloud, "_compute_bounds", lambda self: calls.append(1) or orig(self))
    ly = commands.add_layer(st, "c", _cloud().replace(radii=None))
    sphere = commands.add_layer(st, "r", _cloud(seed=1))
    for _ in range(5):
        b = st.bounds()
        view.scene_layers(st)
    assert len(calls) == 1                                   # the cloud without radii: its bounds, once
    p, r = sphere.dataset.points, sphere.dataset.radii[:, None]
    want = np.minimum(ly.dataset.points.min(0), (p - r).min(0)), np.maximum(ly.dataset.points.max(0), (p + r).max(0))
    assert np.allclose(b, want)
    ref = weakref.ref(ly.dataset)
    view.kdtree(ly)
    st.delete_layer(0)
    view.forget(st.layers)
    del ly
    gc.collect()
    assert ref() is None


def test_panel_value_range_falls_back_for_non_finite_attributes():
    pytest.importorskip("imgui_bundle")
    from splatview.app.viewer.panels._util import value_range
    ds = _cloud().replace(point_data={"s": np.arange(100.0), "nan": np.full(100, np.nan)})
    assert value_range(ds, "s") == (0.0, 99.0)
    assert value_range(ds, "nan") == (0.0, 1.0)


def test_kdtree_rebuilt_only_when_the_layer_changes():
    st, view = AppState(), ViewRuntime()
    ly = commands.add_layer(st, "c", _cloud())
    t1, pts = view.kdtree(ly)
    assert view.kdtree(ly)[0] is t1 and pts.dtype == np.float64
    ly.touch()
    assert view.kdtree(ly)[0] is not t1
    assert view.kdtree(ly)[0].query(ly.dataset.points[7])[1] == 7


def test_plane_widget_drawn_only_while_the_cutting_panel_shows_it():
    st, view = AppState(), ViewRuntime()
    commands.add_layer(st, "c", _cloud())
    w = st.plane_widget
    w.enabled, w.shown_frame = True, 0
    w.set([0.5, 0.5, 0.5], [0, 0, 1])
    layers = view.scene_layers(st)
    assert len(layers) == 2 and layers[-1].overlay
    assert view.scene_layers(st)[-1] is layers[-1]             # unchanged plane and bounds: the same geometry
    w.move(0.1)
    assert view.scene_layers(st)[-1] is not layers[-1]
    z = view.scene_layers(st)[-1].dataset.points[:4, 2]
    assert np.allclose(z, 0.6)
    view.frame_index = 10                                       # the panel has not been drawn for a while
    assert view.scene_layers(st) == st.layers


def test_curve_result_renders_with_the_scene():
    """A curve through two slice axes (Cutting panel "Extract curve") arrives as a layer and the frame
    with it still renders."""
    from splatview.algorithms.extract.cutting import slice_axes
    from splatview.app.api import headless_renderer, make_camera
    from splatview.app.gpu.context import GLUnavailable
    try:
        r = headless_renderer()
    except GLUnavailable as exc:
        pytest.skip(f"no headless OpenGL: {exc}")
    st, view = AppState(), ViewRuntime()
    vol = ImageData((8, 8, 8), point_data={"s": np.arange(512.0)})
    commands.add_layer(st, "vol", vol)
    commands.add_layer(st, "curve", slice_axes(vol, {"x": 3, "y": 4}))
    cam = make_camera(None, st.layers, (64, 64))
    frame = r.render(view.scene_layers(st), cam, st.settings, (64, 64))
    assert frame.rgb().shape == (64, 64, 3)


def test_default_framing_follows_the_scene_area_until_the_camera_moves():
    """The dock layout settles over the first frames (the scene area starts as the whole window): the
    automatic framing is redone for the final size, so the scene fits; once the user moves the camera, a
    resize keeps their view."""
    pytest.importorskip("imgui_bundle")
    from splatview.app.viewer.app import ViewerApp
    st = AppState(viewport=(0, 0, 900, 600))
    wide_cloud = PointCloud(np.random.default_rng(0).random((2000, 3)) * [4.0, 4.0, 1.0])
    commands.add_layer(st, "c", wide_cloud)
    app = ViewerApp(st)
    app._frame_scene(st)                                     # first frame: the whole window
    wide = st.camera.copy()
    st.viewport = (300, 20, 600, 550)                        # the dock's central node
    app._frame_scene(st)
    pts = st.layers[0].dataset.points
    assert (np.abs(st.camera.project(pts, st.aspect)[:, :2]) <= 1).all()
    assert not (np.abs(wide.project(pts, st.aspect)[:, :2]) <= 1).all()      # the first framing crops
    st.camera.orbit(20.0, 0.0)
    moved = st.camera.position.copy()
    st.viewport = (300, 20, 700, 550)
    app._frame_scene(st)
    assert np.array_equal(st.camera.position, moved)

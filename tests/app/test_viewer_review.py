"""Review regressions in the viewer state and panels' helpers (no window)."""
import gc
import weakref

import numpy as np
import pytest

pytest.importorskip("imgui_bundle")

from splatview.algorithms.core.datasets import ImageData, PointCloud  # noqa: E402
from splatview.app.scene import Layer  # noqa: E402
from splatview.app.viewer.state import AppState  # noqa: E402


def _cloud(n=100, seed=0):
    return PointCloud(np.random.default_rng(seed).random((n, 3)), radii=np.full(n, 0.01),
                      point_data={"s": np.arange(n, dtype=float)})


def test_state_bounds_cached_and_released(monkeypatch):
    """The panels, plane widget and camera ask for bounds every frame: AppState computes a layer's
    (O(N)) bounds once, and drops the cached dataset when its layer is deleted (no memory kept)."""
    st = AppState()
    ly = st.add_layer("c", _cloud())
    calls = []
    orig = Layer.bounds
    monkeypatch.setattr(Layer, "bounds", lambda self: calls.append(1) or orig(self))
    b = [st.bounds() for _ in range(5)]
    assert len(calls) == 1
    assert np.allclose(b[0], orig(ly))
    assert st.dataset_bounds(ly.dataset) is st.dataset_bounds(ly.dataset)
    ref = weakref.ref(ly.dataset)
    st.delete_layer(0)
    del ly
    gc.collect()
    assert ref() is None
    assert np.allclose(st.bounds(), [[-1, -1, -1], [1, 1, 1]])


def test_duplicate_keeps_volume_display():
    """Duplicating a volume layer keeps its volume style and slice placement."""
    st = AppState()
    vol = ImageData((4, 4, 4), point_data={"s": np.arange(64.0)})
    ly = st.add_layer("v", vol, volume_style="surface", slice_position=(0.1, 0.2, 0.3), slice_show=(True, False, True))
    dup = st.duplicate_layer(0)
    assert (dup.volume_style, dup.slice_position, dup.slice_show) == (ly.volume_style, ly.slice_position, ly.slice_show)


def test_panel_ranges_cached_without_keeping_arrays():
    """Selection / Cutting panels' attribute ranges (asked every frame) are cached per array and hold no
    reference to it."""
    from splatview.app.viewer.panels import _util
    ds = _cloud()
    assert _util.attribute_range(ds, "s") == (0.0, 99.0)
    assert _util.attribute_range(ds, "s") == (0.0, 99.0)
    arr = ds.point_data["s"]
    assert _util._RANGES[(id(arr), "s")][1] == (0.0, 99.0)
    ref = weakref.ref(arr)
    del ds, arr
    gc.collect()
    assert ref() is None


def test_curve_result_renders_with_the_scene():
    """A curve through two slice axes (Cutting panel "Extract curve") arrives as a layer and the frame
    with it still renders (it used to fail, blanking the whole scene)."""
    from splatview.algorithms.extract.cutting import slice_axes
    from splatview.app.api import headless_renderer, make_camera
    from splatview.app.gpu.context import GLUnavailable
    try:
        r = headless_renderer()
    except GLUnavailable as exc:
        pytest.skip(f"no headless OpenGL: {exc}")
    st = AppState()
    vol = ImageData((8, 8, 8), point_data={"s": np.arange(512.0)})
    st.add_layer("vol", vol)
    st.add_layer("curve", slice_axes(vol, {"x": 3, "y": 4}))
    cam = make_camera(None, st.layers, (64, 64))
    frame = r.render(st.render_layers(), cam, st.settings, (64, 64))
    assert frame.rgb().shape == (64, 64, 3)


def test_bad_job_result_is_reported_and_adds_nothing():
    """A job whose result is not a dataset shows an error in the Log (it used to be swallowed by the
    job runner without a message) and adds none of its items."""
    st = AppState()
    job = st.run_job("bad", lambda progress, cancel: [("ok", _cloud()), ("bad", 42)])
    job.wait(10)
    st.jobs.poll()
    assert job.state == "error"
    assert st.layers == []
    assert st.messages and st.messages[-1][1] == "error" and "not a dataset" in st.messages[-1][2]
    assert any("'bad' error" in line for line in st.log_lines)


# ----------------------------------------------------------------------------- second review round

def _big_cloud(n=60_000, seed=1):
    return PointCloud(np.random.default_rng(seed).random((n, 3)))        # no normals/radii: a splat job


def test_deleting_a_layer_cancels_its_splat_job():
    st = AppState()
    st.add_layer("big", _big_cloud(400_000))
    job = st._splat_jobs[st.layers[0].uid]
    assert job.active
    st.delete_layer(0)
    assert job.cancel_token.cancelled
    assert job.wait(30) and job.state == "cancelled"
    st.jobs.poll()
    assert st._splat_jobs == {}


def test_cancelled_splat_job_leaves_a_points_preview():
    """Cancelling must not hand the estimate to the render thread (a 1M-point cloud froze it for 7 s)."""
    st = AppState()
    ly = st.add_layer("big", _big_cloud(400_000))
    job = st._splat_jobs[ly.uid]
    job.cancel()
    assert job.wait(30) and job.state == "cancelled"
    st.jobs.poll()
    assert ly.splats_pending is True and ly.splat_attrs is None


def test_save_dialog_saves_the_layer_it_was_opened_for(tmp_path):
    from splatview.algorithms import io
    from splatview.app.viewer.panels import scene

    class Dialog:
        def __init__(self, path):
            self.path = path

        def ready(self, _):
            return True

        def result(self):
            return self.path

    st = AppState()
    st.add_layer("A", _cloud(1))
    st.add_layer("B", _cloud(5, seed=2))
    st.save_layer_uid = st.layers[0].uid            # what save_file_dialog records for layer A
    st.move_layer(1, -1)                             # B moves in front while the dialog is open
    st.save_dialog = Dialog(str(tmp_path / "a.ply"))
    scene.poll_dialogs(st)
    for _ in range(100):
        st.jobs.poll()
        if (tmp_path / "a.ply").exists() and not st.jobs.busy:
            break
        import time
        time.sleep(0.05)
    assert io.read(tmp_path / "a.ply").n_points == 1


def test_loaded_path_keeps_its_duration_and_size(tmp_path):
    from splatview.app.camera_path import CameraPath, Keyframe, read_camera_path, write_camera_path
    keys = [Keyframe(float(t), (3, 0, t), (0, 0, 0)) for t in (0, 1, 2)]
    src = tmp_path / "p.json"
    write_camera_path(src, CameraPath(keyframes=keys, fps=30, seconds=10.0, render_width=1920, render_height=1080))
    st = AppState()
    cp = read_camera_path(src)
    ps = st.path
    ps.fps, ps.loop, ps.keyframes = cp.fps, cp.loop, list(cp.keyframes)
    ps.seconds, ps.render_size = cp.seconds, (cp.render_width, cp.render_height)   # as "Load path" does
    again = ps.path((800, 600))
    assert again.frame_count == 300 and (again.render_width, again.render_height) == (1920, 1080)


def test_space_after_the_end_replays_from_the_start():
    from splatview.app.camera_path import Keyframe
    st = AppState()
    st.path.keyframes = [Keyframe(0.0, (3, 0, 0), (0, 0, 0)), Keyframe(1.0, (0, 3, 0), (0, 0, 0))]
    st.path.t = st.path.duration
    st.path.toggle_play()
    assert st.path.playing and st.path.t == 0.0


def test_path_cameras_keep_the_scene_up_axis():
    from splatview.app.viewer.panels import camera_path as panel
    st = AppState()
    st.add_layer("c", _cloud())
    st.set_up_axis("y")
    panel.generate_orbit(st)
    pos = np.array([k.position for k in st.path.keyframes])
    assert np.ptp(pos[:, 1]) < 1e-9 and np.ptp(pos[:, 0]) > 0.1      # a turntable about y
    st.path.playing, st.path.t = True, 0.0
    panel.advance_playback(st)
    assert np.allclose(st.camera.world_up, [0, 1, 0])


def test_screenshots_in_one_second_get_distinct_names(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    st = AppState()
    (tmp_path / "x").write_text("")
    for _ in range(3):
        st.request_screenshot()
    assert len(set(st.screenshot_requests)) == 3


def test_cutting_panel_offers_contours_only_where_they_can_work():
    from splatview.algorithms.core.datasets import TriangleMesh, UnstructuredGrid
    from splatview.app.viewer.panels.cutting import can_contour
    pts = np.random.default_rng(0).random((6, 3))
    assert can_contour(ImageData((4, 4, 4))) and can_contour(ImageData((4, 4, 1)))
    assert not can_contour(ImageData((4, 1, 1)))
    assert can_contour(TriangleMesh(pts, [[0, 1, 2]])) and not can_contour(TriangleMesh(pts, np.zeros((0, 3), int)))
    assert can_contour(UnstructuredGrid.from_cells(pts, {"tetra": [[0, 1, 2, 3]]}))
    assert not can_contour(UnstructuredGrid.from_cells(pts, {"line": [[0, 1], [1, 2]], "vertex": [[3]]}))
    assert not can_contour(_cloud())

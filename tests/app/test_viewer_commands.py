"""The viewer's commands (app/viewer/commands.py) on a headless AppState: no window, no GL. Each job
command's result arrives as layers when the job runner is polled; the expected datasets are computed here
with the library API on the same data and parameters."""
from __future__ import annotations

import time

import numpy as np
import pytest

from splatview.algorithms.core.datasets import ImageData, PointCloud, TriangleMesh, UnstructuredGrid
from splatview.app.viewer import commands
from splatview.app.viewer.state import AppState


def _cloud(n=100, seed=0):
    return PointCloud(np.random.default_rng(seed).random((n, 3)), radii=np.full(n, 0.01),
                      point_data={"s": np.arange(n, dtype=float)})


def _volume(n=12):
    im = ImageData((n, n, n), origin=(-1, -1, -1), spacing=(2 / (n - 1),) * 3)
    x, y, z = np.meshgrid(*[im.axis_coords(a) for a in range(3)], indexing="ij")
    return im.replace(point_data={"r": np.sqrt(x ** 2 + y ** 2 + z ** 2).astype(np.float32)})


def _deliver(st, job, timeout=60.0):
    """Wait for ``job`` and poll the runner (what the viewer does each frame); the job's final state."""
    assert job is not None
    end = time.monotonic() + timeout
    while job not in st.jobs.history and time.monotonic() < end:
        st.jobs.poll()
        time.sleep(0.01)
    assert job in st.jobs.history, f"{job.name} did not finish"
    return job.state


# ----------------------------------------------------------------------------- layers and jobs

def test_job_result_becomes_layers_and_keeps_the_input():
    st = AppState()
    src = commands.add_layer(st, "vol", _volume())
    job = commands.isosurface(st, src, "r", 0.5)
    assert _deliver(st, job) == "done"
    from splatview.algorithms.extract.contour import isosurface
    want = isosurface(_volume(), "r", 0.5)
    assert [ly.name for ly in st.layers] == ["vol", "vol iso r=0.5"]
    assert st.layers[0] is src and st.selected == 1
    assert st.layers[1].dataset.n_cells == want.n_cells > 50


def test_bad_job_result_is_reported_and_adds_nothing():
    """A job whose result is not a dataset shows an error in the Log and adds none of its items."""
    st = AppState()
    job = commands.run_job(st, "bad", lambda progress, cancel: [("ok", _cloud()), ("bad", 42)])
    assert _deliver(st, job) == "error"
    assert st.layers == []
    assert st.messages[-1][1] == "error" and "not a dataset" in st.messages[-1][2]
    assert any("'bad' error" in line for line in st.log_lines)


def test_duplicate_keeps_volume_display():
    st = AppState()
    vol = ImageData((4, 4, 4), point_data={"s": np.arange(64.0)})
    ly = commands.add_layer(st, "v", vol, volume_style="surface", slice_position=(0.1, 0.2, 0.3),
                            slice_show=(True, False, True))
    dup = commands.duplicate_layer(st, 0)
    assert dup.name == "v copy" and dup.dataset is ly.dataset
    assert (dup.volume_style, dup.slice_position, dup.slice_show) == (ly.volume_style, ly.slice_position, ly.slice_show)
    assert commands.duplicate_layer(st, 5) is None


def test_open_and_save_round_trip(tmp_path):
    from splatview.algorithms import io
    st = AppState()
    commands.add_layer(st, "c", _cloud(7))
    assert _deliver(st, commands.save_layer(st, 0, tmp_path / "c.ply")) == "done"
    assert commands.open_typed_paths(st, f"{tmp_path / 'nope.ply'};{tmp_path / 'c.ply'}") == []
    assert "no such file" in st.messages[-1][2]
    (job,) = commands.open_typed_paths(st, f" {tmp_path / 'c.ply'} ")
    assert _deliver(st, job) == "done"
    assert st.layers[-1].name == "c.ply" and st.layers[-1].dataset.n_points == io.read(tmp_path / "c.ply").n_points == 7
    assert commands.save_layer(st, 9, tmp_path / "x.ply") is None and st.messages[-1][1] == "error"


def test_save_dialog_saves_the_layer_it_was_opened_for(tmp_path):
    from splatview.algorithms import io
    from splatview.app.viewer.dialogs import poll_dialogs
    from splatview.app.viewer.runtime import ViewRuntime

    class Dialog:
        def __init__(self, path):
            self.path = path

        def ready(self, _):
            return True

        def result(self):
            return self.path

    st, view = AppState(), ViewRuntime()
    commands.add_layer(st, "A", _cloud(1))
    commands.add_layer(st, "B", _cloud(5, seed=2))
    view.save_layer_uid = st.layers[0].uid            # what save_file_dialog records for layer A
    st.move_layer(1, -1)                               # B moves in front while the dialog is open
    view.save_dialog = Dialog(str(tmp_path / "a.ply"))
    poll_dialogs(st, view)
    assert view.save_dialog is None
    _deliver(st, st.jobs.jobs[-1])
    assert io.read(tmp_path / "a.ply").n_points == 1


# ----------------------------------------------------------------------------- camera

def _in_view(st, pts) -> bool:
    ndc = st.camera.project(pts, st.aspect)
    return bool((np.abs(ndc[:, :2]) <= 1.0 + 1e-6).all())


def test_camera_commands_frame_the_scene():
    st = AppState(viewport=(0, 0, 400, 200))
    pts = np.array([[0, 0, 0], [2, 0, 0], [0, 4, 0], [0, 0, 6.0]])
    commands.add_layer(st, "c", PointCloud(pts))
    corners = np.array([[x, y, z] for x in (0, 2) for y in (0, 4) for z in (0, 6)], float)
    commands.reset_view(st)
    assert _in_view(st, pts) and not st.camera.ortho
    st.camera.zoom(20.0)                                 # zoomed far in: the data leaves the view
    assert not _in_view(st, pts)
    commands.fit_view(st)
    assert _in_view(st, pts)
    commands.toggle_ortho(st)
    assert st.camera.ortho
    commands.standard_view(st, "+z")
    assert st.camera.ortho and np.allclose(st.camera.forward, [0, 0, 1]) and _in_view(st, corners)
    commands.set_up_axis(st, "y")
    assert st.up_axis == "y" and np.allclose(st.camera.world_up, [0, 1, 0]) and st.camera.ortho
    commands.set_pivot(st, [2.0, 0.0, 0.0])
    assert np.allclose(st.camera.target, [2, 0, 0])


def test_screenshots_in_one_second_get_distinct_names(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    st = AppState()
    first = commands.request_screenshot(st)
    (tmp_path / first).write_text("")                 # one already on disk is not overwritten either
    for _ in range(3):
        commands.request_screenshot(st)
    assert len(set(st.screenshot_requests)) == 4
    assert commands.request_screenshot(st, "x.png") == "x.png" and st.screenshot_requests[-1] == "x.png"


# ----------------------------------------------------------------------------- cutting

def test_cutting_offers_contours_only_where_they_can_work():
    pts = np.random.default_rng(0).random((6, 3))
    assert commands.can_contour(ImageData((4, 4, 4))) and commands.can_contour(ImageData((4, 4, 1)))
    assert not commands.can_contour(ImageData((4, 1, 1)))
    assert commands.can_contour(TriangleMesh(pts, [[0, 1, 2]]))
    assert not commands.can_contour(TriangleMesh(pts, np.zeros((0, 3), int)))
    assert commands.can_contour(UnstructuredGrid.from_cells(pts, {"tetra": [[0, 1, 2, 3]]}))
    assert not commands.can_contour(UnstructuredGrid.from_cells(pts, {"line": [[0, 1], [1, 2]], "vertex": [[3]]}))
    assert not commands.can_contour(_cloud())


def test_plane_from_offset_spans_the_bounds_along_the_normal():
    b = np.array([[0.0, 0, 0], [2, 4, 6]])
    p, n = commands.plane_from_offset(b, [0, 0, 2], 0.25)
    assert np.allclose(n, [0, 0, 1]) and np.isclose(p[2], 1.5)
    p, n = commands.plane_from_offset(b, [1, 1, 0], 1.0)
    assert np.isclose(p @ n, (np.array([2, 4, 0]) @ n))          # the farthest corner along the normal


def test_cut_by_the_panel_options_uses_the_widget_plane():
    from splatview.algorithms.extract.cutting import cut
    from splatview.algorithms.extract.implicit import Plane, Sphere
    st = AppState()
    vol = commands.add_layer(st, "vol", _volume())
    st.plane_widget.set([0, 0, 0.2], [0, 0, 1])
    job = commands.cut_with_options(st, vol)
    assert _deliver(st, job) == "done"
    assert st.layers[-1].name == "vol cut plane"
    assert st.layers[-1].dataset.n_cells == cut(_volume(), Plane.from_point_normal([0, 0, 0.2], [0, 0, 1])).n_cells
    o = st.options.cutting
    o.function, o.center, o.radius = "sphere", [0.0, 0.0, 0.0], 0.6
    assert _deliver(st, commands.cut_with_options(st, vol)) == "done"
    assert st.layers[-1].dataset.n_cells == cut(_volume(), Sphere([0, 0, 0], 0.6)).n_cells
    o.function = "torus"
    assert commands.cut_with_options(st, vol) is None and "torus" in st.messages[-1][2]


def test_a_cloud_is_clipped_to_the_positive_side():
    st = AppState()
    ly = commands.add_layer(st, "c", _cloud(500))
    st.plane_widget.set([0.5, 0, 0], [1, 0, 0])
    assert _deliver(st, commands.cut_with_options(st, ly)) == "done"
    kept = st.layers[-1].dataset
    assert kept.n_points == int((_cloud(500).points[:, 0] >= 0.5).sum()) and (kept.points[:, 0] >= 0.5).all()


def test_brick_slices_curve_and_probe():
    from splatview.algorithms.extract.cutting import extract_brick
    st = AppState()
    vol = commands.add_layer(st, "vol", _volume())
    _deliver(st, commands.brick(st, vol, [[2, 8], [2, 8], [3, 9]], 2))
    brick, outline = st.layers[-2:]
    assert brick.dataset.dims == extract_brick(_volume(), (2, 8), (2, 8), (3, 9), 2).dims == (4, 4, 4)
    assert brick.volume_style == "surface" and outline.dataset.n_cells == 12
    _deliver(st, commands.slices(st, vol, [0, 2], [3, 0, 5]))
    assert [ly.name for ly in st.layers[-2:]] == ["vol slice x=3", "vol slice z=5"]
    assert [ly.dataset.dims for ly in st.layers[-2:]] == [(1, 12, 12), (12, 12, 1)]
    _deliver(st, commands.curve(st, vol, [0, 1], [3, 4, 0]))
    assert st.layers[-1].name == "vol curve x=3,y=4" and st.layers[-1].dataset.n_points == 12
    from splatview.algorithms.extract.probe import probe
    at = PointCloud(np.array([[0.0, 0, 0], [0.5, 0, 0]]))
    target = commands.add_layer(st, "pts", at)
    _deliver(st, commands.probe(st, vol, target, "points"))
    r = st.layers[-1].dataset.point_data["r"]
    assert st.layers[-1].name == "pts probed from vol" and np.allclose(r, probe(_volume(), at).point_data["r"])
    assert np.allclose(r, [0.0, 0.5], atol=0.2)            # the distance from the centre, linearly interpolated


# ----------------------------------------------------------------------------- selection

def test_selection_commands_match_the_api():
    from splatview.algorithms.extract import selection
    st = AppState()
    vol = commands.add_layer(st, "vol", _volume())
    o = st.options.selection
    o.scalar, o.op, o.lo, o.hi = "r", "range", 0.0, 0.5
    _deliver(st, commands.select_points_with_options(st, vol))
    want = selection.select_points(_volume(), "r", "range", lo=0.0, hi=0.5)
    assert isinstance(st.layers[-1].dataset, PointCloud) and st.layers[-1].dataset.n_points == want.n_points > 0
    o.op, o.value = ">=", 1.5
    _deliver(st, commands.select_points_with_options(st, vol))
    assert st.layers[-1].dataset.n_points == selection.select_points(_volume(), "r", ">=", 1.5).n_points
    _deliver(st, commands.select_cells(st, vol, "r", 0.0, 0.5, "all"))
    cells = st.layers[-1]
    assert cells.dataset.n_cells == selection.select_cells(_volume(), "r", 0.0, 0.5, "all").n_cells > 0
    _deliver(st, commands.components(st, cells, "vertex", "largest"))
    assert st.layers[-1].name == f"{cells.name} components largest"
    n = len(st.layers)
    assert commands.components(st, cells, mode="seed") is None and len(st.layers) == n
    assert "pick a point" in st.messages[-1][2]
    _deliver(st, commands.select_by_gradient(st, vol, "r", 0.5))
    assert st.layers[-1].dataset.n_points == selection.select_by_gradient(_volume(), "r", 0.5).n_points


# ----------------------------------------------------------------------------- processing

def test_processing_commands():
    from splatview.assets.surfaces import sphere_cloud
    st = AppState()
    cloud = commands.add_layer(st, "ball", sphere_cloud(2000, seed=4).replace(normals=None, radii=None))
    _deliver(st, commands.estimate_normals(st, cloud, 10))
    nrm = st.layers[-1].dataset.normals
    assert st.layers[-1].name == "ball normals k=10"
    assert np.median(np.abs(np.einsum("ij,ij->i", nrm, cloud.dataset.points))) > 0.99
    _deliver(st, commands.estimate_radii(st, cloud, 8, 2.0))
    assert (st.layers[-1].dataset.radii > 0).all()
    assert commands.sample_surface(st, cloud, 10) is None and "not a triangle mesh" in st.messages[-1][2]
    mesh = commands.add_layer(st, "tri", TriangleMesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]), [[0, 1, 2]]))
    _deliver(st, commands.sample_surface(st, mesh, 300))
    pts = st.layers[-1].dataset.points
    assert len(pts) == 300 and np.allclose(pts[:, 2], 0) and (pts[:, 0] + pts[:, 1] <= 1 + 1e-6).all()
    assert commands.estimate_normals(st, commands.add_layer(st, "v", _volume()), 5) is None


@pytest.mark.parametrize("k", [3, 12])
def test_normals_of_a_mesh_use_its_vertices(k):
    st = AppState()
    pts = np.random.default_rng(1).random((40, 3)) * [1, 1, 0]
    mesh = commands.add_layer(st, "m", TriangleMesh(pts, [[0, 1, 2]]))
    _deliver(st, commands.estimate_normals(st, mesh, k))
    nrm = st.layers[-1].dataset.normals
    assert st.layers[-1].dataset.n_points == 40 and np.allclose(np.abs(nrm[:, 2]), 1, atol=1e-5)


# ----------------------------------------------------------------------------- display

def test_sphere_mode_draws_clouds_with_radii_as_spheres():
    st = AppState()
    with_r = commands.add_layer(st, "r", _cloud())
    without = commands.add_layer(st, "n", _cloud().replace(radii=None))
    commands.set_render_mode(st, "sphere")
    assert st.settings.mode == "sphere" and with_r.as_spheres and not without.as_spheres
    assert st.log_lines[-1] == "mode sphere"
    commands.set_render_mode(st, None)
    assert st.settings.mode is None and not with_r.as_spheres and st.log_lines[-1] == "mode auto"
    commands.set_layer_mode(st, with_r, "sphere")
    assert with_r.mode == "sphere" and with_r.as_spheres
    commands.set_layer_mode(st, with_r, "disc")
    assert not with_r.as_spheres


def test_uniform_color_starts_from_the_drawn_color():
    from splatview.app.scene import PALETTE
    st = AppState()
    commands.add_layer(st, "a", _cloud())
    b = commands.add_layer(st, "b", _cloud(seed=1))
    commands.set_uniform_color(st, b, True)
    assert b.color == tuple(PALETTE[1])
    commands.set_uniform_color(st, b, False)
    assert b.color is None


def test_live_clip_follows_the_plane_and_never_goes_stale():
    st = AppState()
    commands.add_layer(st, "c", _cloud())
    o = st.options.cutting
    st.plane_widget.set([0, 0, 0.5], [0, 0, 1])
    commands.update_live_clip(st)
    assert st.settings.clip_planes == ()                      # live clip off
    o.live_clip = True
    commands.update_live_clip(st)
    assert st.settings.clip_planes == ((0.0, 0.0, 1.0, -0.5),)
    o.function = "sphere"                                     # another function: the clip goes
    commands.update_live_clip(st)
    assert st.settings.clip_planes == ()
    o.function = "plane"
    commands.update_live_clip(st)
    st.delete_layer(0)                                        # the layer it came from is gone
    commands.update_live_clip(st)
    assert st.settings.clip_planes == ()


def test_live_slices_follow_the_panel_indices():
    st = AppState()
    vol = commands.add_layer(st, "vol", _volume(11))
    o = st.options.cutting
    o.slice_idx, o.slice_on = [0, 5, 10], [True, False, True]
    commands.show_live_slices(st, vol)
    assert vol.slice_position == (0.0, 0.5, 1.0) and vol.slice_show == (True, False, True)

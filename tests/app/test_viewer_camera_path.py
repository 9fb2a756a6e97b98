"""The Camera path panel's commands on a headless AppState: recording keys, editing their times and views,
playback on the fake clock, orbit paths about the scene's up axis, saving and loading nerfstudio files."""
from __future__ import annotations

import numpy as np

from splatview.algorithms.core.datasets import PointCloud
from splatview.app.camera_path import CameraPath, Keyframe, read_camera_path, write_camera_path
from splatview.app.viewer import commands
from splatview.app.viewer.state import AppState


def _state(up="z"):
    st = AppState(viewport=(0, 0, 320, 240), up_axis=up)
    commands.add_layer(st, "c", PointCloud(np.random.default_rng(0).random((100, 3))))
    commands.reset_view(st)
    return st


def test_loaded_path_keeps_its_duration_and_size(tmp_path):
    keys = [Keyframe(float(t), (3, 0, t), (0, 0, 0)) for t in (0, 1, 2)]
    src = tmp_path / "p.json"
    write_camera_path(src, CameraPath(keyframes=keys, fps=30, seconds=10.0, render_width=1920, render_height=1080))
    st = AppState()
    assert commands.load_path(st, src)
    assert len(st.path.keyframes) == 3 and st.path.seconds == 10.0
    again = st.path.path((800, 600))
    assert again.frame_count == 300 and (again.render_width, again.render_height) == (1920, 1080)
    assert not commands.load_path(st, tmp_path / "missing.json") and st.messages[-1][1] == "error"


def test_space_after_the_end_replays_from_the_start():
    st = AppState()
    st.path.keyframes = [Keyframe(0.0, (3, 0, 0), (0, 0, 0)), Keyframe(1.0, (0, 3, 0), (0, 0, 0))]
    st.path.t = st.path.duration
    st.path.toggle_play()
    assert st.path.playing and st.path.t == 0.0


def test_path_cameras_keep_the_scene_up_axis():
    st = _state()
    commands.set_up_axis(st, "y")
    commands.generate_orbit(st)
    pos = np.array([k.position for k in st.path.keyframes])
    assert np.ptp(pos[:, 1]) < 1e-9 and np.ptp(pos[:, 0]) > 0.1      # a turntable about y
    st.path.playing, st.path.t = True, 0.0
    commands.advance_playback(st)
    assert np.allclose(st.camera.world_up, [0, 1, 0])
    commands.view_keyframe(st, st.path.keyframes[3])
    assert np.allclose(st.camera.world_up, [0, 1, 0]) and np.allclose(st.camera.position, pos[3])


def test_record_play_to_the_last_key_and_save(tmp_path):
    st = _state()
    st.path.fps = 10.0
    k0 = commands.record_keyframe(st)
    st.camera.orbit(90.0, 0.0)
    k1 = commands.record_keyframe(st)
    assert (k0.t, k1.t) == (0.0, 1.0)
    st.path.toggle_play()
    seen = []
    for _ in range(30):
        commands.advance_playback(st)
        seen.append(st.camera.position.copy())
        if not st.path.playing:
            break
    assert not st.path.playing and len(seen) == 11
    assert np.allclose(seen[0], k0.position) and np.allclose(seen[-1], k1.position)
    out = commands.save_path(st, tmp_path / "p.json")
    assert read_camera_path(out).frame_count == 11
    commands.clear_path(st)
    assert commands.save_path(st, tmp_path / "q.json") is None and not (tmp_path / "q.json").exists()


def test_keyframe_times_stay_distinct_and_sorted():
    st = _state()
    a, b, c = (commands.record_keyframe(st) for _ in range(3))
    assert not commands.set_keyframe_time(st, c, 1.0) and c.t == 2.0      # b is at 1.0 already
    assert commands.set_keyframe_time(st, c, 0.5)
    assert st.path.keyframes == [a, c, b]
    commands.swap_keyframes(st, 0, 1)                                    # views swap, the time slots stay
    assert st.path.keyframes == [c, a, b] and (c.t, a.t) == (0.0, 0.5)
    st.camera.orbit(30.0, 10.0)
    commands.set_keyframe_view(st, b)
    assert np.allclose(b.position, st.camera.position) and b.t == 1.0


def test_seek_shows_the_view_at_that_time():
    st = _state()
    k0 = commands.record_keyframe(st)
    st.camera.orbit(60.0, 0.0)
    k1 = commands.record_keyframe(st)
    commands.seek_path(st, 1.0)
    assert np.allclose(st.camera.position, k1.position) and st.path.t == 1.0
    commands.seek_path(st, 0.0)
    assert np.allclose(st.camera.position, k0.position)


def test_stop_rewinds_and_remove_keeps_the_other_times():
    st = _state()
    keys = [commands.record_keyframe(st) for _ in range(3)]
    st.path.toggle_play()
    commands.advance_playback(st)
    commands.stop_playback(st)
    assert not st.path.playing and st.path.t == 0.0
    commands.remove_keyframe(st, 1)
    commands.remove_keyframe(st, 7)                          # out of range: nothing
    assert st.path.keyframes == [keys[0], keys[2]] and [k.t for k in st.path.keyframes] == [0.0, 2.0]

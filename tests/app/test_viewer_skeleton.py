"""The Skeleton panel's commands on a headless AppState: a torus mesh's skeleton as a new sphere-mode layer
beside the input (centres on the tube's centre circle, radii the tube radius, both computed here), the
simplification slider's command re-subsetting the kept result without recomputing (point counts against the
fraction, a subset of the full skeleton, back to all), spheres or points, the source drawn over it, bad
requests in the Log; then the panel itself driven through the imgui test engine."""
from __future__ import annotations

import time

import numpy as np
import pytest

from splatview.algorithms.core.datasets import PointCloud
from splatview.app.viewer import commands
from splatview.app.viewer.state import AppState
from splatview.assets.surfaces import sphere_cloud, torus_mesh

pytest.importorskip("splatview.algorithms.skeleton.medial")


def _deliver(st, job, timeout=120.0):
    assert job is not None
    end = time.monotonic() + timeout
    while job not in st.jobs.history and time.monotonic() < end:
        st.jobs.poll()
        time.sleep(0.01)
    assert job in st.jobs.history, f"{job.name} did not finish"
    return job.state


def _tube_distance(points):
    p = np.asarray(points, np.float64)
    return np.hypot(np.hypot(p[:, 0], p[:, 1]) - 1.0, p[:, 2])


def test_skeleton_layer_and_the_simplification_slider():
    st = AppState()
    src = commands.add_layer(st, "torus", torus_mesh(nu=64, nv=32))
    assert _deliver(st, commands.skeleton(st, src)) == "done"
    assert len(st.layers) == 2 and st.layers[0] is src
    sk = st.layers[1]
    full = sk.dataset.n_points
    assert sk.name == "torus skeleton" and sk.mode == "sphere" and sk.as_spheres and full > 0
    assert np.percentile(_tube_distance(sk.dataset.points), 95) < 0.03
    assert abs(np.median(sk.dataset.radii) - 0.35) < 0.02
    assert src.visible and src.mode == "points"                 # the source drawn over the spheres
    o = st.options.skeleton
    assert f"{full:,} kept" in o.report and o.report in st.messages[-1][2]
    all_pts = {tuple(p) for p in np.asarray(sk.dataset.points).tolist()}
    result = o.results[sk.uid]["result"]
    for keep in (0.5, 0.1, 0.013):
        n = commands.set_skeleton_keep(st, sk, keep)
        assert n == sk.dataset.n_points == max(1, round(keep * full))
        assert o.results[sk.uid]["result"] is result            # not recomputed
        assert all(tuple(p) in all_pts for p in np.asarray(sk.dataset.points).tolist())
        assert sk.as_spheres and len(sk.dataset.radii) == n
    assert commands.set_skeleton_keep(st, sk, 1.0) == full
    assert commands.show_skeleton(st, sk, "points") and sk.mode == "points" and not sk.as_spheres
    assert commands.show_skeleton(st, sk, "spheres") and sk.as_spheres
    assert commands.overlay_source(st, sk, False) and not src.visible and src.mode is None


def test_bad_requests_go_to_the_log():
    st = AppState()
    bare = commands.add_layer(st, "bare", PointCloud(sphere_cloud(200).points))
    assert commands.skeleton(st, bare) is None and "no normals" in st.messages[-1][2]
    ball = commands.add_layer(st, "ball", sphere_cloud(500))
    st.options.skeleton.min_angle = 200.0
    assert commands.skeleton(st, ball) is None and "stability angle" in st.messages[-1][2]
    st.options.skeleton.min_angle, st.options.skeleton.keep = 10.0, 0.0
    assert commands.skeleton(st, ball) is None and "(0, 1]" in st.messages[-1][2]
    assert commands.set_skeleton_keep(st, ball, 0.5) is None and "not a skeleton" in st.messages[-1][2]
    assert len(st.layers) == 2 and not st.jobs.busy


# ----------------------------------------------------------------------------- the panel in the window

def test_skeleton_panel_through_the_imgui_test_engine(viewer_script):
    """``--test-script skeleton``: Run on a torus mesh, the simplification slider typed to a few fractions,
    points and back, the source overlay switched off, then Cancel of a slow run."""
    doc, shot = viewer_script("skeleton", size="640x480")
    r = doc["skeleton"]
    (added,) = r["added"]
    s = r["skeleton"]
    assert added["type"] == "PointCloud" and s["mode"] == "sphere" and s["as_spheres"] and s["has_radii"]
    assert np.percentile(_tube_distance(np.array(s["centres"])), 95) < 0.03
    assert s["source_mode"] == "points" and s["source_visible"]
    full = added["points"]
    for level in r["levels"]:
        assert level["full"] == full and level["points"] == max(1, round(level["keep"] * full)), level
    assert r["as_points"] == {"mode": "points", "as_spheres": False}
    assert r["overlay_off"] == {"overlay": False, "source_visible": False}
    c = r["cancel"]
    assert c["started"] and c["state"] in ("cancelled", "done")
    if c["state"] == "cancelled":
        assert c["new_layers"] == []
    assert shot.exists()

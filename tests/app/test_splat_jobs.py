"""Big clouds without normals/radii get their splat attributes in a background job (the viewer's render
thread never runs the KD-tree for them); meanwhile the layer previews as points."""
import time

import numpy as np

from splatview.algorithms.core.datasets import PointCloud
from splatview.app.scene import Layer, RenderSettings
from splatview.app.viewer import commands
from splatview.app.viewer.state import AppState
from splatview.assets.surfaces import sphere_cloud


def test_pending_layer_previews_as_points():
    ly = Layer("c", sphere_cloud(1000).replace(normals=None), splats_pending=True)
    st = RenderSettings(mode="gaussian")
    assert ly.effective_mode(st) == "points"
    ly.splats_pending = False
    assert ly.effective_mode(st) == "gaussian"


def test_viewer_state_estimates_splats_in_a_job():
    state = AppState()
    cloud = sphere_cloud(60_000, seed=2).replace(normals=None)
    ly = commands.add_layer(state, "big", cloud)
    assert ly.splats_pending and ly.splat_attrs is None
    assert state.jobs.busy
    end = time.monotonic() + 60
    while (ly.splat_attrs is None) and time.monotonic() < end:
        state.jobs.poll()
        time.sleep(0.01)
    assert ly.splat_attrs is not None and not ly.splats_pending
    pos, nrm, rad, idx = ly.splat_attrs
    # estimated normals of a unit sphere point along the position (outward), radii positive
    assert np.median(np.abs(np.einsum("ij,ij->i", nrm, pos))) > 0.99
    assert (rad > 0).all() and len(idx) == 60_000
    small = commands.add_layer(state, "small", sphere_cloud(500).replace(normals=None))
    assert not small.splats_pending          # small clouds are estimated on the spot when drawn


def _big_cloud(n=400_000, seed=1):
    return PointCloud(np.random.default_rng(seed).random((n, 3)))        # no normals/radii: a splat job


def test_deleting_a_layer_cancels_its_splat_job():
    st = AppState()
    commands.add_layer(st, "big", _big_cloud())
    job = st.splat_jobs[st.layers[0].uid]
    assert job.active
    st.delete_layer(0)
    assert job.cancel_token.cancelled
    assert job.wait(30) and job.state == "cancelled"
    st.jobs.poll()
    assert st.splat_jobs == {}


def test_cancelled_splat_job_leaves_a_points_preview():
    """Cancelling must not hand the estimate to the render thread (a 1M-point cloud froze it for 7 s)."""
    st = AppState()
    ly = commands.add_layer(st, "big", _big_cloud())
    job = st.splat_jobs[ly.uid]
    job.cancel()
    assert job.wait(30) and job.state == "cancelled"
    st.jobs.poll()
    assert ly.splats_pending is True and ly.splat_attrs is None
    assert "shown as points" in st.messages[-1][2]


def test_a_duplicate_of_a_pending_layer_gets_its_own_estimate():
    st = AppState()
    commands.add_layer(st, "big", _big_cloud(30_000))
    dup = commands.duplicate_layer(st, 0)
    assert dup.splats_pending and dup.uid in st.splat_jobs
    for j in list(st.splat_jobs.values()):
        j.cancel()
        j.wait(30)
    st.jobs.poll()

"""Big clouds without normals/radii get their splat attributes in a background job (the viewer's render
thread never runs the KD-tree for them); meanwhile the layer previews as points."""
import time

import numpy as np

from splatview.app.scene import Layer, RenderSettings
from splatview.assets.surfaces import sphere_cloud


def test_pending_layer_previews_as_points():
    ly = Layer("c", sphere_cloud(1000).replace(normals=None), splats_pending=True)
    st = RenderSettings(mode="gaussian")
    assert ly.effective_mode(st) == "points"
    ly.splats_pending = False
    assert ly.effective_mode(st) == "gaussian"


def test_viewer_state_estimates_splats_in_a_job():
    from splatview.app.viewer.state import AppState
    state = AppState()
    cloud = sphere_cloud(60_000, seed=2).replace(normals=None)
    ly = state.add_layer("big", cloud)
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
    small = state.add_layer("small", sphere_cloud(500).replace(normals=None))
    assert not small.splats_pending          # small clouds are estimated on the spot when drawn

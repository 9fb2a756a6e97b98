"""Scene bounds: all points at one place give a unit box the default camera frames; 3D widgets
(overlay layers) never change the bounds."""
import numpy as np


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


def test_overlay_layers_do_not_change_the_scene_bounds():
    from splatview.app.scene import Layer as _L
    from splatview.app.scene import scene_bounds
    from splatview.assets.surfaces import sphere_mesh as _sm
    a = _L("a", _sm(1))
    w = _L("widget", _sm(1, center=(10, 0, 0)), overlay=True)
    assert np.allclose(scene_bounds([a, w]), scene_bounds([a]))

"""What a Frame holds in every mode: depth on the surface itself (Gaussian splats included, so picking
lands on it), orthographic views that never cut the scene, and alpha = coverage."""
import numpy as np
import pytest
from render_helpers import framed, render

from splatview.app.scene import Layer
from splatview.assets.surfaces import sphere_cloud, sphere_mesh

S = 96


@pytest.mark.parametrize("mode", ["disc", "gaussian", "mesh"])
def test_depth_unprojects_onto_the_surface(renderer, mode):
    """The depth buffer holds the surface in every mode: the Gaussian visibility pass's epsilon offset
    is replaced by the splats' mean depth, so picking lands on the unit sphere."""
    data = sphere_mesh(5) if mode == "mesh" else sphere_cloud(40_000, seed=4)
    layers = [Layer("s", data)]
    fr = render(renderer, layers, framed(layers), (S, S), mode=mode, gauss_eps=3.0)
    d = fr.depth()
    ys, xs = np.nonzero(d < 1.0)
    sel = np.linspace(0, len(xs) - 1, 200).astype(int)
    r = np.array([np.linalg.norm(fr.unproject(xs[i], ys[i], d[ys[i], xs[i]])) for i in sel])
    assert np.median(np.abs(r - 1.0)) < 0.004, np.median(np.abs(r - 1.0))


@pytest.mark.parametrize("mode", ["mesh", "disc", "gaussian", "sphere", "points+edl"])
def test_orthographic_distance_never_cuts(renderer, mode):
    """In an orthographic view the camera distance only zooms: a camera inside the bounding sphere gives
    the same picture as the same view from 10 units further back (eye-dome lighting included)."""
    edl = mode.endswith("+edl")
    mode = mode.split("+")[0]
    data = sphere_mesh(4)
    layers = [Layer("s", data)]
    cam = framed(layers, (30, 10, 0.3), ortho=True)
    far = cam.copy()
    far.position = cam.position - 10 * cam.forward
    far.target = cam.target - 10 * cam.forward
    a = render(renderer, layers, cam, (S, S), mode=mode, edl=edl).rgb().astype(int)
    b = render(renderer, layers, far, (S, S), mode=mode, edl=edl).rgb().astype(int)
    assert (np.abs(a - b).max(axis=-1) > 2).mean() < 0.005


def test_alpha_is_coverage(renderer):
    from splatview.app.api import render_image
    c = sphere_cloud(20_000, seed=6)
    for mode in ("points", "disc", "gaussian", "mesh"):
        img = render_image(c if mode != "mesh" else sphere_mesh(4), mode=mode, size=(64, 64), alpha=True,
                           legend=False)
        a = img[:, :, 3]
        assert a[0, 0] == 0 and a[32, 32] == 255, mode
        assert set(np.unique(a).tolist()) <= {0, 255}, mode
        assert 0.2 < (a == 255).mean() < 0.8, mode

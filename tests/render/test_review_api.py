"""Review regressions of the rendering API: one scalar range (and legend) for every layer colored by the
same scalar, explicit ranges validated, stale Frames refused, Gaussian depth at the surface (not pushed
back), orthographic views that never cut the scene, a bounded sphere-texture cache, coverage alpha."""
import numpy as np
import pytest

from splatview.algorithms.core.datasets import PointCloud
from splatview.app.scene import Layer, RenderSettings
from splatview.assets.surfaces import sphere_cloud, sphere_mesh

from render_helpers import render

S = 96


def _cam(layers, camera=None, size=(S, S), **kw):
    from splatview.app.api import make_camera
    return make_camera(camera, layers, size, **kw)


def test_layers_colored_by_one_scalar_share_its_range(renderer):
    """Layer A holds s in {0, 1}, layer B s in {5, 10}: with the automatic range both are mapped over
    0..10 (the legend's range), so B is brighter than all of A under the gray map."""
    a = sphere_cloud(3000, seed=1)
    b = sphere_cloud(3000, seed=2)
    a = a.replace(points=a.points - np.float32([1.3, 0, 0]), point_data={"s": (a.points[:, 2] > 0).astype(np.float32)})
    b = b.replace(points=b.points + np.float32([1.3, 0, 0]), point_data={"s": np.where(b.points[:, 2] > 0, 10, 5).astype(np.float32)})
    layers = [Layer("a", a), Layer("b", b)]
    cam = _cam(layers, (-90, 0, 1.6), size=(192, 96))
    fr = render(renderer, layers, cam, (192, 96), mode="disc", scalar="s", colormap="gray", lighting=False,
                background=(1.0, 0.0, 0.0))
    assert tuple(fr.legend[1]) == (0.0, 10.0)
    img = fr.rgb().astype(int)
    obj = ~((img[:, :, 0] > 200) & (img[:, :, 1] < 60))
    left, right = img[:, :96, 1][obj[:, :96]], img[:, 96:, 1][obj[:, 96:]]
    assert left.size > 500 and right.size > 500
    assert left.max() < 40                        # 0 and 1 of 0..10: near black
    assert right.min() > 110                      # 5 and 10: mid gray to white
    # a layer with its own range keeps it
    layers[1].scalar_range = (5.0, 10.0)
    img2 = render(renderer, layers, cam, (192, 96), mode="disc", scalar="s", colormap="gray", lighting=False,
                  background=(1.0, 0.0, 0.0)).rgb().astype(int)
    assert img2[:, 96:, 1][obj[:, 96:]].min() < 20


@pytest.mark.parametrize("rng", [(1.5, -1.5), (0.0, 0.0), (0.0, float("inf")), (float("nan"), 1.0), ("a", 1)])
def test_explicit_scalar_ranges_are_validated(rng):
    with pytest.raises(ValueError, match="range"):
        RenderSettings(scalar_range=rng)
    with pytest.raises(ValueError, match="range"):
        Layer("x", sphere_cloud(10), scalar_range=rng)


def test_stale_frame_refuses_to_read(renderer):
    c = sphere_cloud(500, seed=3)
    layers = [Layer("c", c)]
    f1 = render(renderer, layers, _cam(layers), (S, S), mode="points")
    img1 = f1.rgb()
    f2 = render(renderer, layers, _cam(layers, (90, 0, 3)), (S, S), mode="points")
    assert f1.stale and not f2.stale
    with pytest.raises(RuntimeError, match="later render"):
        f1.rgb()
    with pytest.raises(RuntimeError, match="later render"):
        f1.depth()
    assert f2.rgb().shape == img1.shape


@pytest.mark.parametrize("mode", ["disc", "gaussian", "mesh"])
def test_depth_unprojects_onto_the_surface(renderer, mode):
    """The depth buffer holds the surface in every mode: the Gaussian visibility pass's epsilon offset
    is replaced by the splats' mean depth, so picking lands on the unit sphere."""
    data = sphere_mesh(5) if mode == "mesh" else sphere_cloud(40_000, seed=4)
    layers = [Layer("s", data)]
    fr = render(renderer, layers, _cam(layers), (S, S), mode=mode, gauss_eps=3.0)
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
    cam = _cam(layers, (30, 10, 0.3), ortho=True)
    far = cam.copy()
    far.position = cam.position - 10 * cam.forward
    far.target = cam.target - 10 * cam.forward
    a = render(renderer, layers, cam, (S, S), mode=mode, edl=edl).rgb().astype(int)
    b = render(renderer, layers, far, (S, S), mode=mode, edl=edl).rgb().astype(int)
    assert (np.abs(a - b).max(axis=-1) > 2).mean() < 0.005


def test_sphere_texture_cache_is_bounded(renderer):
    """Dragging the light in texture-sphere mode makes a new half-sphere texture per direction; only the
    last few are kept."""
    c = sphere_cloud(300, seed=5)
    ly = Layer("c", c.replace(radii=np.full(300, 0.05, np.float32)), as_spheres=True)
    cam = _cam([ly])
    totals = []
    for i in range(12):
        a = 0.3 * i
        render(renderer, [ly], cam, (32, 32), mode="sphere", sphere_variant="texture",
               light_dir=(float(np.cos(a)), float(np.sin(a)), 1.0))
        totals.append(renderer.t.total)
    assert totals[-1] == totals[5], totals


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

"""Golden images of each render mode (256×256, llvmpipe, fixed seed) plus measured checks of the
mesh shading, colormaps, EDL, points and GL-object lifetime.

Golden files live in tests/render/golden/; on a mismatch the actual image and an amplified diff are
written to tests/render/_failures/. Regenerate only with ``pytest --regenerate-golden``.
Tolerance: a pixel differs when a channel is off by more than 10/255; at most 0.5% of pixels may differ.
"""
from pathlib import Path

import numpy as np
import pytest
from render_helpers import background_mask, render

from splatview.algorithms.core.datasets import PointCloud, TriangleMesh
from splatview.app.camera import Camera
from splatview.app.imagecompare import compare_to_golden
from splatview.app.scene import Layer, RenderSettings
from splatview.assets.surfaces import sphere_cloud, torus_cloud, torus_mesh

GOLDEN = Path(__file__).parent / "golden"
S = 256


def _scene(mode):
    if mode == "sphere":
        rng = np.random.default_rng(3)
        c = rng.uniform(-1, 1, (40, 3))
        return PointCloud(c, radii=rng.uniform(0.15, 0.35, 40), colors=rng.integers(60, 255, (40, 3)).astype(np.uint8))
    if mode == "mesh":
        return torus_mesh()
    cloud = torus_cloud(60_000, seed=2)
    return cloud.replace(point_data={"height": cloud.points[:, 2].astype(np.float32)})


@pytest.mark.parametrize("mode", ["points", "disc", "gaussian", "sphere", "mesh"])
def test_golden_mode(renderer, mode, regenerate_golden):
    """Each mode on a fixed scene: a torus colored by height (viridis) for the cloud modes, 40 random
    colored spheres for sphere mode, a Phong torus mesh for mesh mode, default framing."""
    from splatview.app.api import make_camera
    ds = _scene(mode)
    layer = Layer(mode, ds)
    cam = make_camera((-60, 35, 2.6), [layer], (S, S))
    scalar = "height" if mode in ("points", "disc", "gaussian") else None
    f = render(renderer, [layer], cam, (S, S), mode=mode, scalar=scalar, point_size=3.0)
    img = f.rgb()
    assert (~background_mask(img, RenderSettings().background)).mean() > 0.08   # the object is there
    compare_to_golden(img, GOLDEN / f"{mode}.png", max_channel_diff=10, max_fraction=0.005,
                      regenerate=regenerate_golden)


def front(ortho=False):
    return Camera(position=(0, 0, 4), target=(0, 0, 0), up=(0, 1, 0), fov_y=40, ortho=ortho, ortho_height=2.4)


def test_colormap_matches_matplotlib(renderer):
    """An unlit plane colored by x through 'plasma': pixel colors equal matplotlib's colormap at the
    pixel's x (within 3/255), independently computed from matplotlib."""
    from matplotlib import colormaps
    n = 64
    xs, ys = np.meshgrid(np.linspace(-1.5, 1.5, n), np.linspace(-1.5, 1.5, n))
    v = np.c_[xs.ravel(), ys.ravel(), np.zeros(n * n)]
    faces = []
    for j in range(n - 1):
        for i in range(n - 1):
            a = j * n + i
            faces += [[a, a + 1, a + n + 1], [a, a + n + 1, a + n]]
    mesh = TriangleMesh(v, faces, point_data={"x": v[:, 0]})
    f = render(renderer, mesh, front(ortho=True), (S, S), lighting=False, scalar="x", colormap="plasma",
               scalar_range=(-1.0, 1.0))
    img = f.rgb().astype(int)
    cols = np.arange(16, S - 16, 8)
    x_world = (cols + 0.5 - S / 2) * 2.4 / S
    expect = colormaps["plasma"](np.clip((x_world + 1) / 2, 0, 1))[:, :3] * 255
    got = img[S // 2, cols]
    assert np.abs(got - expect).max() <= 3.5, np.abs(got - expect).max()


def test_mesh_shading_modes_differ_and_wireframe_draws_edges(renderer):
    """Flat shading is piecewise constant over the facets (most neighbouring pixels exactly equal),
    Phong and Gouraud vary smoothly (few exactly equal neighbours); the wireframe overlay adds dark
    edge pixels."""
    from splatview.assets.surfaces import sphere_mesh
    m = sphere_mesh(2)
    imgs = {s: render(renderer, m, front(), (S, S), shading=s, background=(1, 1, 1)).rgb().astype(int)
            for s in ("flat", "gouraud", "phong")}
    def equal_fraction(img):
        return float((np.diff(img.sum(-1), axis=1)[100:156, 100:156] == 0).mean())
    eq = {k: equal_fraction(v) for k, v in imgs.items()}
    assert eq["flat"] > 0.7 and eq["phong"] < 0.4 and eq["gouraud"] < 0.4, eq
    wf = render(renderer, m, front(), (S, S), wireframe=True, background=(1, 1, 1)).rgb().astype(int)
    dark_extra = ((wf.sum(-1) < 60) & (imgs["phong"].sum(-1) >= 60)).sum()
    assert dark_extra > 500


def test_edl_darkens_depth_edges_only(renderer):
    """Two unlit parallel squares at different depths: with EDL the far square's pixels next to the
    near square's edge darken; the interior of each square keeps its color."""
    a = TriangleMesh([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], [[0, 1, 2], [0, 2, 3]])
    b = TriangleMesh([[-0.4, -0.4, 0.5], [0.4, -0.4, 0.5], [0.4, 0.4, 0.5], [-0.4, 0.4, 0.5]], [[0, 1, 2], [0, 2, 3]])
    layers = [Layer("a", a, color=(0.8, 0.8, 0.8)), Layer("b", b, color=(0.8, 0.8, 0.8))]
    plain = render(renderer, layers, front(), (S, S), lighting=False).rgb().astype(int)
    edl = render(renderer, layers, front(), (S, S), lighting=False, edl=True, edl_radius=2.0).rgb().astype(int)
    assert np.array_equal(edl[128, 128], plain[128, 128])        # near square interior
    assert np.array_equal(edl[128, 30], plain[128, 30])          # far square interior
    diff = np.abs(edl - plain).sum(-1)
    assert diff.max() > 30 and 0 < (diff > 0).mean() < 0.05


def test_points_mode_fixed_pixel_size(renderer):
    """A single GL point of size 7 covers a 7x7 block of pixels."""
    pc = PointCloud([[0.0, 0.0, 0.0]], normals=[[0, 0, 1]])
    f = render(renderer, pc, front(), (64, 64), mode="points", point_size=7.0, background=(0, 0, 0),
               color=(1, 1, 1), lighting=False)
    assert (f.rgb().sum(-1) > 0).sum() == 49


def test_no_gl_object_leaks_across_renders(renderer):
    """Rendering new layers repeatedly keeps the number of live GL objects constant: data of layers no
    longer rendered is released."""
    cloud = sphere_cloud(5000, seed=4)
    cam = front()
    counts = []
    for i in range(6):
        layers = [Layer(f"c{i}", cloud), Layer(f"m{i}", torus_mesh())]
        for mode in ("disc", "gaussian", "points", "sphere"):
            render(renderer, layers, cam, (128, 128), mode=mode)
        counts.append(renderer.t.total)
    assert len(set(counts[1:])) == 1, counts
    renderer.forget([])
    assert renderer.t.total < counts[-1]


def test_renderer_release_frees_everything():
    """A private renderer releases every GL object it created."""
    from splatview.app.gpu.context import GLUnavailable, headless_context
    from splatview.app.gpu.renderer import Renderer
    try:
        ctx = headless_context()
    except GLUnavailable as exc:
        pytest.skip(str(exc))
    r = Renderer(ctx)
    r.render([Layer("s", sphere_cloud(2000))], front(), RenderSettings(mode="gaussian", edl=True, bbox=True), (64, 64))
    assert r.t.total > 5
    r.release()
    assert r.t.total == 0

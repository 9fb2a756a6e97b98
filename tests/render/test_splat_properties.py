"""Measured properties of the splat passes: hole-free coverage, partition of unity, true depth of
sphere impostors, agreement with the mesh, and object pixels where the projection says."""
import numpy as np
import pytest
from render_helpers import BLACK, background_mask, disk_mask, render, shot

from splatview.algorithms.core.datasets import PointCloud
from splatview.app.camera import Camera
from splatview.app.scene import Layer
from splatview.assets.surfaces import sphere_cloud, sphere_mesh

BG = (1.0, 1.0, 1.0)
S = 256


def front_camera(dist=4.0, fov=40.0, ortho=False, height=2.4):
    # looking down -z at the origin, +y up on screen
    return Camera(position=(0, 0, dist), target=(0, 0, 0), up=(0, 1, 0), fov_y=fov, ortho=ortho, ortho_height=height)


def silhouette_radius_px(R, d, fov, h):
    """Pixel radius of the perspective silhouette of a sphere of radius R centered on the axis at distance d."""
    return np.tan(np.arcsin(R / d)) / np.tan(np.radians(fov) / 2) * h / 2


def test_mesh_pixels_where_projection_says(renderer):
    """An icosphere mesh, orthographic: object pixels fill its projected disk, background outside.
    A reviewer sees a shaded sphere centered in a white square."""
    cam = front_camera(ortho=True, height=2.4)
    f = render(renderer, sphere_mesh(5), cam, (S, S), background=BG)
    img = f.rgb()
    bg = background_mask(img, BG)
    r_px = 1.0 / 2.4 * S      # unit sphere, 2.4 world units over S pixels
    inside = disk_mask(S, S, S / 2, S / 2, r_px - 2)
    outside = ~disk_mask(S, S, S / 2, S / 2, r_px + 2)
    assert not bg[inside].any(), f"{bg[inside].sum()} background pixels inside the projected sphere"
    assert bg[outside].all(), f"{(~bg[outside]).sum()} object pixels outside the projected sphere"
    # depth at the center: the sphere's front point z = 1 lies at distance 3 from the camera
    d = f.depth()[S // 2, S // 2]
    p = f.unproject(S // 2 - 0.5, S // 2 - 0.5, d)
    assert abs(p[2] - 1.0) < 0.01


@pytest.mark.parametrize("mode", ["disc", "gaussian"])
def test_dense_sphere_is_hole_free(renderer, mode):
    """200k surfels on a unit sphere in perspective: no background pixel inside the analytic
    silhouette eroded by 2 px (and none of the object outside it dilated by 2 px)."""
    cloud = sphere_cloud(200_000, seed=1)
    fov, d = 40.0, 4.0
    f = render(renderer, cloud, front_camera(d, fov), (S, S), mode=mode, background=BG)
    bg = background_mask(f.rgb(), BG)
    r = silhouette_radius_px(1.0, d, fov, S)
    inside = disk_mask(S, S, S / 2, S / 2, r - 2)
    holes = int(bg[inside].sum())
    assert holes == 0, f"{mode}: {holes} background pixels inside the silhouette"
    outside = ~disk_mask(S, S, S / 2, S / 2, r + 2)
    assert bg[outside].all()


def test_gaussian_partition_of_unity_under_4to1_density(renderer):
    """Unlit, uniformly colored splats on a plane whose left half is sampled 4x denser than its right
    half: every covered pixel has exactly the splat color (within 1/255) in gaussian mode."""
    rng = np.random.default_rng(7)
    n_right = 30_000
    left = np.c_[rng.uniform(-1.5, 0, 4 * n_right), rng.uniform(-1.5, 1.5, 4 * n_right)]
    right = np.c_[rng.uniform(0, 1.5, n_right), rng.uniform(-1.5, 1.5, n_right)]
    xy = np.concatenate([left, right])
    pos = np.c_[xy, np.zeros(len(xy))]
    nrm = np.tile([0.0, 0.0, 1.0], (len(pos), 1))
    color = (0.2, 0.6, 0.4)
    cam = front_camera(4.0, 30.0)
    f = render(renderer, PointCloud(pos, nrm), cam, (S, S), mode="gaussian", lighting=False, color=color,
               background=(0, 0, 0))
    img = f.rgb().astype(int)
    # the plane spans [-1.5, 1.5]^2; at distance 4 with fov 30 the view spans +-1.07: all pixels covered
    expect = np.round(np.array(color) * 255).astype(int)
    err = np.abs(img - expect).max(axis=-1)
    assert err.max() <= 1, f"max deviation {err.max()}/255 at {np.unravel_index(err.argmax(), err.shape)}"


def _two_spheres(ortho=True):
    c = np.array([[-0.4, 0.0, 0.0], [0.45, 0.1, 0.0]])
    r = np.array([0.8, 0.6])
    cols = np.array([[255, 0, 0], [0, 0, 255]], np.uint8)
    return PointCloud(c, radii=r, colors=cols), c, r


def _analytic_labels(c, r, h, w, height):
    """Per pixel: 0 background, 1 or 2 the nearer sphere, for an orthographic view down -z."""
    ys, xs = np.mgrid[0:h, 0:w]
    x = (xs + 0.5 - w / 2) * height / h
    y = -(ys + 0.5 - h / 2) * height / h
    zs = []
    for ci, ri in zip(c, r):
        q = ri ** 2 - (x - ci[0]) ** 2 - (y - ci[1]) ** 2
        zs.append(np.where(q >= 0, ci[2] + np.sqrt(np.clip(q, 0, None)), -np.inf))
    z = np.stack(zs)
    lab = np.where(np.isinf(z).all(axis=0), 0, np.argmax(z, axis=0) + 1)
    return lab


def _labels(img):
    lab = np.zeros(img.shape[:2], int)
    lab[(img[..., 0] > 40) & (img[..., 2] < 40)] = 1
    lab[(img[..., 2] > 40) & (img[..., 0] < 40)] = 2
    return lab


def _near_boundary(lab, px=1):
    from scipy import ndimage
    edge = np.zeros_like(lab, bool)
    for v in np.unique(lab):
        m = lab == v
        edge |= ndimage.binary_dilation(m, iterations=px) & ~m
    return ndimage.binary_dilation(edge, iterations=px - 1) if px > 1 else edge


@pytest.mark.parametrize("variant", ["analytic", "texture"])
def test_sphere_impostors_meet_on_intersection_curve(renderer, variant):
    """Two interpenetrating sphere impostors (red R=0.8, blue R=0.6), orthographic: each pixel shows
    the sphere whose analytic front surface is nearer, except within 1 px of the analytic
    intersection curve and silhouettes."""
    cloud, c, r = _two_spheres()
    height = 2.4
    cam = front_camera(4.0, ortho=True, height=height)
    f = render(renderer, cloud, cam, (S, S), mode="sphere", lighting=False, background=(0, 0, 0),
               sphere_variant=variant)
    lab = _labels(f.rgb())
    truth = _analytic_labels(c, r, S, S, height)
    wrong = (lab != truth) & ~_near_boundary(truth, 1)
    assert wrong.sum() == 0, f"{variant}: {wrong.sum()} pixels disagree more than 1 px from the curve"
    # the curve exists: both spheres visible
    assert (lab == 1).sum() > 1000 and (lab == 2).sum() > 1000


def test_sphere_texture_variant_agrees_with_analytic(renderer):
    """Lit spheres: the texture variant (128x128 half-sphere texture) matches the analytic
    ray-cast within 3/255 mean and 8/255 at the 99th percentile over the common interior
    (stated tolerance; orthographic view where both are exact up to texture resolution)."""
    cloud, c, r = _two_spheres()
    cloud = cloud.replace(colors=np.array([[230, 200, 180], [180, 200, 230]], np.uint8))
    cam = front_camera(4.0, ortho=True, height=2.4)
    a = render(renderer, cloud, cam, (S, S), mode="sphere", background=(0, 0, 0)).rgb().astype(int)
    t = render(renderer, cloud, cam, (S, S), mode="sphere", background=(0, 0, 0),
               sphere_variant="texture").rgb().astype(int)
    truth = _analytic_labels(c, r, S, S, 2.4)
    interior = (truth > 0) & ~_near_boundary(truth, 2)
    d = np.abs(a - t).max(axis=-1)[interior]
    assert d.mean() <= 3 and np.percentile(d, 99) <= 8, (d.mean(), np.percentile(d, 99))
    # depth agrees too: orthographic window depth is linear in eye depth, so convert to world units;
    # tolerance 1.5 texels of the 128² texture over the larger sphere (2 * 0.8 / 128 * 1.5 = 0.019)
    fa = render(renderer, cloud, cam, (S, S), mode="sphere")
    da = fa.depth()
    dt = render(renderer, cloud, cam, (S, S), mode="sphere", sphere_variant="texture").depth()
    dz = np.abs(da - dt)[interior] * (fa.far - fa.near)
    assert dz.max() < 0.019 and dz.mean() < 0.002, (dz.max(), dz.mean())


def test_bunny_gaussian_splats_agree_with_phong_mesh(renderer, shared_data, record_property):
    """The Stanford bunny as Gaussian splats of its vertices vs the mesh with Phong shading, same
    camera and light: PSNR over the mesh's silhouette >= 28 dB, and the splat silhouette differs from
    the mesh's in under 3% of its area (splats overhang edges by up to their radius)."""
    from splatview.algorithms import io
    from splatview.app.api import make_camera
    from splatview.app.scene import Layer
    mesh = io.read(shared_data / "stanford-bunny.obj")
    size = (320, 320)
    cam = make_camera((30, 10, 2.2), [Layer("b", mesh)], size)
    col = (0.8, 0.7, 0.6)
    m = render(renderer, mesh, cam, size, mode="mesh", shading="phong", color=col, background=(0, 0, 0)).rgb()
    g = render(renderer, mesh, cam, size, mode="gaussian", color=col, background=(0, 0, 0)).rgb()
    from splatview.app.imagecompare import psnr
    sil_m, sil_g = m.sum(axis=-1) > 0, g.sum(axis=-1) > 0
    value = psnr(m, g, sil_m)
    differ = float((sil_m != sil_g).sum() / sil_m.sum())
    record_property("bunny_psnr_db", value)
    print(f"bunny gaussian-vs-phong PSNR over the mesh silhouette: {value:.2f} dB; "
          f"silhouettes differ in {differ:.2%}; PSNR over the union {psnr(m, g, sil_m | sil_g):.2f} dB")
    assert value >= 28.0, f"PSNR {value:.2f} dB"
    assert differ < 0.03, f"silhouettes differ in {differ:.2%} of the mesh's area"


def test_disc_depth_is_true_ray_disc_hit(renderer):
    """One large tilted disc: the depth buffer unprojects to points on the disc's plane (perspective)."""
    n = np.array([0.3, 0.2, 1.0])
    n /= np.linalg.norm(n)
    cloud = PointCloud([[0.0, 0.0, 0.0]], normals=[n], radii=[1.0])
    f = render(renderer, cloud, front_camera(4.0, 40.0), (128, 128), mode="disc", px_clamp=(0, 1e4))
    d = f.depth()
    ys, xs = np.nonzero(d < 1.0)
    assert len(xs) > 2000
    pts = np.array([f.unproject(x, y, d[y, x]) for x, y in zip(xs[::37], ys[::37])])
    dist = np.abs(pts @ n)
    assert dist.max() < 5e-3, dist.max()
    assert (np.linalg.norm(pts, axis=1) <= 1.0 + 2e-2).all()


def test_backface_culling_is_selectable(renderer):
    """A disc facing away from the camera is drawn two-sided (lit with the flipped normal) and
    disappears with back-face culling."""
    cloud = PointCloud([[0.0, 0.0, 0.0]], normals=[[0.0, 0.0, -1.0]], radii=[0.5])
    two = render(renderer, cloud, front_camera(), (64, 64), mode="disc", background=(0, 0, 0)).rgb()
    cull = render(renderer, cloud, front_camera(), (64, 64), mode="disc", background=(0, 0, 0),
                  two_sided=False).rgb()
    assert (two.sum(-1) > 0).sum() > 200
    assert (cull.sum(-1) > 0).sum() == 0


def test_pixel_clamps_bound_splat_size(renderer):
    """Splat radii are clamped in pixels: a tiny far splat still covers about pi*min^2 pixels, a huge
    splat at most pi*max^2."""
    tiny = PointCloud([[0.0, 0.0, 0.0]], normals=[[0.0, 0.0, 1.0]], radii=[1e-5])
    f = render(renderer, tiny, front_camera(), (128, 128), mode="disc", background=(0, 0, 0), px_clamp=(4.0, 10.0))
    n = int((f.rgb().sum(-1) > 0).sum())
    assert abs(n - np.pi * 16) < 12, n
    huge = PointCloud([[0.0, 0.0, 0.0]], normals=[[0.0, 0.0, 1.0]], radii=[10.0])
    f = render(renderer, huge, front_camera(), (128, 128), mode="disc", background=(0, 0, 0), px_clamp=(1.0, 10.0))
    n = int((f.rgb().sum(-1) > 0).sum())
    assert abs(n - np.pi * 100) < 30, n


def test_gaussian_blends_attributes_where_discs_do_not(renderer):
    """Splats on a plane colored by a linear ramp f = x (gray colormap over [-1.5, 1.5], unlit,
    orthographic): the Gaussian pass interpolates between splats, so its per-pixel error against the
    exact ramp is small and well below that of opaque discs, whose pixels take one splat's value."""
    from matplotlib import colormaps
    rng = np.random.default_rng(11)
    n = 40_000
    xy = rng.uniform(-1.6, 1.6, (n, 2))
    pos = np.c_[xy, np.zeros(n)]
    cloud = PointCloud(pos, np.tile([0.0, 0.0, 1.0], (n, 1)), point_data={"f": xy[:, 0].astype(np.float32)})
    cam = front_camera(ortho=True, height=2.4)
    errs = {}
    xs = (np.arange(S) + 0.5 - S / 2) * 2.4 / S
    expect = colormaps["gray"](np.clip((xs + 1.5) / 3.0, 0, 1))[:, 0] * 255
    for mode in ("disc", "gaussian"):
        img = render(renderer, cloud, cam, (S, S), mode=mode, lighting=False, scalar="f", colormap="gray",
                     scalar_range=(-1.5, 1.5)).rgb().astype(float)
        errs[mode] = np.abs(img[16:-16, 16:-16, 0] - expect[None, 16:-16])
    g, d = errs["gaussian"], errs["disc"]
    assert g.mean() < 0.5 * d.mean(), (g.mean(), d.mean())
    assert np.percentile(g, 99) <= 2.0, np.percentile(g, 99)


@pytest.mark.parametrize("mode", ["disc", "gaussian"])
def test_point_sprites_and_quads_give_the_same_image(renderer, mode):
    """Splats drawn as GL point sprites (one vertex each) and as instanced quads ray-cast the same discs:
    the images agree, also for big tilted splats near the corners of a wide perspective view (the
    sprite must cover every disc's projection)."""
    from splatview.app.api import make_camera
    from splatview.app.scene import Layer as _L
    rng = np.random.default_rng(5)
    pos = rng.uniform(-1, 1, (400, 3))
    nrm = rng.normal(size=(400, 3))
    cloud = PointCloud(pos, nrm / np.linalg.norm(nrm, axis=1, keepdims=True), radii=rng.uniform(0.02, 0.12, 400),
                       colors=rng.integers(0, 255, (400, 3)).astype(np.uint8))
    layer = _L("c", cloud)
    cam = make_camera((30, 20, 1.6), [layer], (S, S), fov=70)
    imgs = {}
    for prim in ("points", "quads"):
        f = render(renderer, [layer], cam, (S, S), mode=mode, splat_primitive=prim, px_clamp=(0.5, 40))
        assert renderer.last_primitive[layer.uid] == prim
        imgs[prim] = f.rgb().astype(int)
    diff = np.abs(imgs["points"] - imgs["quads"]).max(axis=-1)
    assert (diff > 1).mean() < 0.001, (diff > 1).sum()


def test_auto_primitive_uses_sprites_far_and_quads_close(renderer):
    """auto: a distant view of small splats uses point sprites; flying into the cloud switches to quads."""
    from splatview.app.api import make_camera
    from splatview.app.scene import Layer as _L
    cloud = sphere_cloud(20_000, seed=6)
    layer = _L("s", cloud)
    render(renderer, [layer], make_camera((0, 0, 3.0), [layer], (S, S)), (S, S), mode="disc", splat_primitive="auto")
    assert renderer.last_primitive[layer.uid] == "points"
    inside = Camera(position=(0, 0, 0.2), target=(0, 0, 1), up=(0, 1, 0))
    render(renderer, [layer], inside, (S, S), mode="disc", splat_primitive="auto")
    assert renderer.last_primitive[layer.uid] == "quads"
    render(renderer, [layer], make_camera((0, 0, 3.0), [layer], (S, S)), (S, S), mode="disc")
    assert renderer.last_primitive[layer.uid] == "quads"            # the default


@pytest.mark.parametrize("mode", ["disc", "gaussian"])
def test_sphere_layer_in_surfel_mode_is_drawn(renderer, mode):
    """A cloud with radii flagged as spheres (the Render panel's global sphere mode sets the flag) but
    shown in a surfel mode by its own layer mode gets real normals: it used to get zero normals and
    vanish."""
    from splatview.algorithms.core.datasets import PointCloud
    p = np.random.default_rng(0).random((300, 3))
    ds = PointCloud(p, radii=np.full(300, 0.03))
    a = shot(renderer, Layer("a", ds, mode=mode, as_spheres=True), lighting=True)
    b = shot(renderer, Layer("b", ds, mode=mode), lighting=True)
    assert (~background_mask(a, BLACK)).sum() > 100
    assert np.abs(a.astype(int) - b.astype(int)).max() <= 2

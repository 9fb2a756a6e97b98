"""Default framing in rendered images: with ``camera=None`` the data's silhouette spans 80-95% of the
limiting image dimension (the width or the height, whichever the data reaches first), for perspective and
orthographic views, wide and tall images, in the points, disc and mesh modes, for a sphere cloud, an
elongated box, a flat plane and a scanned mesh (the Stanford bunny)."""
from __future__ import annotations

import numpy as np
import pytest

from splatview.algorithms.core.datasets import PointCloud, TriangleMesh
from splatview.assets.surfaces import sphere_cloud

SIZES = {"wide": (176, 96), "tall": (96, 160)}


def grid_plane(size=(3.0, 1.0), n=24) -> TriangleMesh:
    """A flat rectangle in the z = 0 plane, ``n x n`` vertices."""
    u, v = np.meshgrid(np.linspace(-size[0] / 2, size[0] / 2, n), np.linspace(-size[1] / 2, size[1] / 2, n),
                       indexing="ij")
    pts = np.stack([u.ravel(), v.ravel(), np.zeros(n * n)], axis=1)
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij")
    a = (i * n + j).ravel()
    faces = np.concatenate([np.stack([a, a + n, a + n + 1], 1), np.stack([a, a + n + 1, a + 1], 1)])
    return TriangleMesh(pts, faces)


def grid_box(size=(4.0, 0.6, 0.8), n=16) -> TriangleMesh:
    """An axis-aligned box whose six faces are ``n x n`` vertex grids (dense enough to draw as points)."""
    h = np.asarray(size, float) / 2
    pts, faces = [], []
    for axis in range(3):
        for sgn in (-1.0, 1.0):
            a1, a2 = (axis + 1) % 3, (axis + 2) % 3
            face = grid_plane((2 * h[a1], 2 * h[a2]), n)
            p = np.zeros((n * n, 3))
            p[:, a1], p[:, a2], p[:, axis] = face.points[:, 0], face.points[:, 1], sgn * h[axis]
            f = face.faces if sgn > 0 else face.faces[:, ::-1]
            faces.append(f + sum(len(q) for q in pts))
            pts.append(p)
    return TriangleMesh(np.concatenate(pts), np.concatenate(faces))


def silhouette_fill(img: np.ndarray) -> float:
    """Measured: the covered pixels' (alpha > 0) bounding box as a share of the image, on the axis where the
    share is larger."""
    ys, xs = np.nonzero(img[:, :, 3] > 0)
    assert len(xs), "nothing drawn"
    h, w = img.shape[:2]
    return max((xs.max() - xs.min() + 1) / w, (ys.max() - ys.min() + 1) / h)


def shapes(shared_data=None):
    out = {"sphere cloud": (sphere_cloud(20000, radius=2.0, seed=1), "z"),
           "elongated box": (grid_box(), "z"),
           "flat plane": (grid_plane(), "z")}
    if shared_data is not None:
        from splatview.algorithms import io
        out["bunny"] = (io.read(shared_data / "stanford-bunny.obj"), "y")
    return out


def render(ds, mode, size, ortho, up):
    from splatview.app.api import render_image
    return render_image(ds, mode=mode, size=size, ortho=ortho, up=up, alpha=True, legend=False)


@pytest.mark.parametrize("mode", ["points", "disc", "mesh"])
@pytest.mark.parametrize("ortho", [False, True], ids=["perspective", "ortho"])
@pytest.mark.parametrize("shape", ["sphere cloud", "elongated box", "flat plane"])
def test_default_framing_fills_the_image(shape, ortho, mode):
    """The silhouette of each procedural shape spans 80-95% of the limiting dimension, wide and tall."""
    ds, up = shapes()[shape]
    for name, size in SIZES.items():
        fill = silhouette_fill(render(ds, mode, size, ortho, up))
        assert 0.80 <= fill <= 0.95, f"{shape} {mode} {'ortho' if ortho else 'perspective'} {name}: {fill:.3f}"


@pytest.mark.parametrize("mode", ["points", "disc", "mesh"])
def test_default_framing_fills_the_image_bunny(shared_data, mode):
    """The scanned bunny (y up) fills 80-95% of the limiting dimension (the bounding-sphere framing it
    replaces gave 57-71%), perspective and orthographic, wide and tall."""
    ds, up = shapes(shared_data)["bunny"]
    for ortho in (False, True):
        for name, size in SIZES.items():
            fill = silhouette_fill(render(ds, mode, size, ortho, up))
            assert 0.80 <= fill <= 0.95, f"bunny {mode} {'ortho' if ortho else 'perspective'} {name}: {fill:.3f}"


def test_framing_is_tighter_than_the_bounding_sphere():
    """For a sphere cloud the fitted camera is closer than one that frames the bounding sphere of its box
    (which left the sphere at about half the image)."""
    from splatview.app.api import make_camera
    from splatview.app.camera import Camera, bounding_sphere
    from splatview.app.scene import Layer
    ds = sphere_cloud(5000, radius=2.0, seed=1)
    cam = make_camera(None, [Layer("s", ds)], (128, 128))
    _, r = bounding_sphere(ds.bounds)
    assert cam.distance < 0.75 * Camera.fit_distance_radii(45.0, 1.0) * r


def test_framing_keeps_a_grid_box_whole_beside_big_clouds():
    """The demo scene: two clouds of 260,000 points (subsampled for the fit) beside a volume whose box
    corners must all be fitted — every cloud point and every corner of the volume's box lies inside the
    image, and the limiting extent is still about 90%."""
    from splatview.app.api import framing_points, make_camera
    from splatview.app.camera import box_corners
    from splatview.app.demo import demo_layers

    layers = demo_layers()
    cam = make_camera(None, layers, (1280, 800))
    vp = cam.view_projection(1280 / 800)
    lo, hi = np.full(2, np.inf), np.full(2, -np.inf)
    for ly in layers:
        ds = ly.dataset
        p = ds.points if isinstance(ds, PointCloud) else box_corners(ds.bounds)
        h = np.c_[p, np.ones(len(p))] @ vp.T
        ndc = h[:, :2] / h[:, 3:]
        assert np.abs(ndc).max() <= 1.0, (ly.name, ndc)
        lo, hi = np.minimum(lo, ndc.min(axis=0)), np.maximum(hi, ndc.max(axis=0))
    pts, _ = framing_points(layers, max_points=50_000)
    assert len(pts) <= 50_000
    assert (hi - lo).max() / 2 >= 0.85          # the fit still fills the limiting dimension

"""Headless rendering for scripts, notebooks and other projects' screenshot tests.

>>> from splatview.assets.surfaces import sphere_cloud              # doctest: +SKIP
>>> img = render_image(sphere_cloud(50_000), mode="gaussian", size=(256, 256))   # doctest: +SKIP
>>> img.shape                                              # doctest: +SKIP
(256, 256, 3)
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import numpy as np

from .camera import FRAME_MARGIN, Camera, bounding_sphere, rotated_bounds, up_rotation
from .scene import Layer, RenderSettings, as_layers, scene_bounds

if TYPE_CHECKING:                       # the GL modules load on first render, not on import
    from .gpu.renderer import Frame, Renderer

__all__ = ["render_image", "render_frame", "make_camera", "framing_points", "headless_renderer", "draw_legend"]

_renderer = None
MAX_SIZE = 8192    # per side; a Gaussian frame at 8192² needs ~2.3 GB of float targets


def headless_renderer() -> Renderer:
    """The process-wide headless renderer (EGL, or OSMesa as fallback), created on first use.

    Returns
    -------
    Renderer
        The same renderer on every call.
    """
    global _renderer
    if _renderer is None:
        from .gpu.context import headless_context
        from .gpu.renderer import Renderer
        _renderer = Renderer(headless_context())
    return _renderer


#: at most this many of the data's points are projected to frame it (a regular subsample beyond)
FRAMING_MAX_POINTS = 200_000


def framing_points(layers: Sequence[Layer], settings: RenderSettings | None = None,
                   max_points: int = FRAMING_MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """The points the default framing fits, with a radius each: every visible, non-overlay layer's points
    (a cloud's with its radii), the eight corners of a uniform or rectilinear grid's box; a regular subsample
    when there are more than ``max_points``. With ``settings``, layers drawn as splats also count their
    splats' overhang where it is cheap to know: a mesh's (0.65 of its long edges, as the splat radii are), a
    cloud's radii already estimated; both scaled by ``radius_scale``.

    Parameters
    ----------
    layers : sequence of Layer
        The scene.
    settings : RenderSettings, optional
        The render settings (mode, radius scale) the layers are drawn with.
    max_points : int
        Upper bound on the number of points returned (>= 8).

    Returns
    -------
    points : numpy.ndarray, shape (K, 3), float64
        K = 0 when no layer has points.
    radii : numpy.ndarray, shape (K,), float64
        Zero where a point has no radius.
    """
    from splatview.algorithms.core.datasets import ImageData, PointCloud, RectilinearGrid, TriangleMesh

    from .camera import box_corners

    parts, total = [], 0
    for ly in layers:
        ds = ly.dataset
        if not ly.visible or ly.overlay or not ds.n_points:
            continue
        if isinstance(ds, (ImageData, RectilinearGrid)):
            parts.append((box_corners(ds.bounds), 0.0, False))     # never subsampled: all 8 corners count
            continue
        rad = ds.radii if isinstance(ds, PointCloud) and ds.radii is not None else 0.0
        mode = ly.effective_mode(settings) if settings is not None else None
        if mode in ("disc", "gaussian", "sphere"):
            if isinstance(ds, TriangleMesh) and mode != "sphere" and len(ds.faces):
                f = ds.faces[:: max(1, len(ds.faces) // 100_000)]          # a sample of the edges
                e = ds.points[f] - ds.points[np.roll(f, 1, axis=1)]
                rad = 0.65 * float(np.percentile(np.linalg.norm(e.reshape(-1, 3), axis=1), 90))
            elif ly.splat_attrs is not None and np.isscalar(rad) and len(ly.splat_attrs[0]) == ds.n_points:
                rad = ly.splat_attrs[2]
            rad = rad * settings.radius_scale
        parts.append((ds.points, rad, True))
        total += ds.n_points
    if not parts:
        return np.zeros((0, 3)), np.zeros(0)
    step = max(1, -(-total // max(int(max_points) - 8 * len(parts), 8)))
    pts = [np.asarray(p[::step] if sub else p, dtype=np.float64) for p, _, sub in parts]
    rad = [np.broadcast_to(np.asarray(r if np.isscalar(r) else r[::step], dtype=np.float64), (len(q),))
           for q, (_, r, _) in zip(pts, parts)]
    return np.concatenate(pts), np.concatenate(rad)


def make_camera(camera, layers: Sequence[Layer], size, fov: float = 45.0, ortho: bool = False,
                up: str = "z", settings: RenderSettings | None = None) -> Camera:
    """The camera a render uses.

    Parameters
    ----------
    camera : None, (azimuth, elevation, distance) or Camera
        None: the default framing (:meth:`Camera.default_for_bounds` fitted to :func:`framing_points`: the
        data's projected extent takes :data:`~splatview.app.camera.FRAME_FILL` of the limiting image
        dimension); ``(az, el, dist)``: degrees about the world axis ``up`` and bounding-sphere radii
        (:meth:`Camera.from_orbit`); a Camera is returned as is.
    layers : sequence of Layer
        The visible layers (their bounds and points).
    size : (int, int)
        Image width and height in pixels.
    fov : float
        Vertical field of view in degrees, in (0, 180).
    ortho : bool
        Orthographic projection.
    up : str
        The world axis shown upward (``"y"`` for y-up data such as the Stanford scans); azimuth turns about it.
    settings : RenderSettings, optional
        The settings the layers are drawn with (the default framing then counts the splats' size).

    Returns
    -------
    Camera
    """
    if isinstance(camera, Camera):
        return camera
    if not (np.isfinite(fov) and 0.0 < fov < 180.0):
        raise ValueError(f"field of view must be in (0, 180) degrees, got {fov}")
    aspect = size[0] / size[1]
    if camera is None:
        points, radii = framing_points(layers, settings)
        return Camera.default_for_bounds(scene_bounds(layers), fov=fov, aspect=aspect, up=up, points=points,
                                         radii=radii, ortho=ortho)
    R = up_rotation(up)
    bounds = rotated_bounds(scene_bounds(layers), R.T)    # the bounds in the camera module's z-up frame
    try:
        az, el, dist = (float(x) for x in camera)
    except (TypeError, ValueError):
        raise ValueError(f"camera must be a Camera, None or (azimuth, elevation, distance), got {camera!r}") from None
    if not np.isfinite([az, el, dist]).all():
        raise ValueError(f"camera azimuth, elevation and distance must be finite, got {az}, {el}, {dist}")
    if dist <= 0:
        raise ValueError(f"camera distance must be a positive number of radii, got {dist}")
    cam = Camera.from_orbit(bounds, az, el, dist, fov)
    if ortho:
        _, r = bounding_sphere(bounds)       # the sphere's apparent size at this distance in perspective
        fit = Camera.fit_distance_radii(fov, aspect)
        cam.ortho_height = 2.0 * r * FRAME_MARGIN * max(1.0, 1.0 / aspect) * dist / fit
    cam.ortho = bool(ortho)
    return cam.rotated(R) if up != "z" else cam


def render_frame(data, *, mode: str | None = None, camera=None, size=(512, 512), settings: RenderSettings | None = None,
                 fov: float = 45.0, ortho: bool = False, up: str = "z", **options) -> Frame:
    """Render headless and return the renderer's frame.

    Parameters
    ----------
    data : Dataset, Layer, or a list of them (or of ``(name, dataset)`` pairs)
        What to draw.
    mode, camera, size, settings, fov, ortho, up, **options
        As in :func:`render_image`.

    Returns
    -------
    Frame
        Read it with ``.rgb()`` (H, W, 3) uint8, ``.rgba()`` (H, W, 4) uint8, ``.depth()`` (H, W) float32;
        ``.legend`` is the colorbar to draw, or None.
    """
    layers = as_layers(data)
    st = (settings or RenderSettings()).copy(**options)
    if mode is not None:
        st.mode = mode
    st.validate()
    w, h = _size(size)
    cam = make_camera(camera, [ly for ly in layers if ly.visible], (w, h), fov=fov, ortho=ortho, up=up, settings=st)
    return headless_renderer().render(layers, cam, st, (w, h))


def render_image(data, *, mode: str | None = None, camera=None, size=(512, 512), settings: RenderSettings | None = None,
                 fov: float = 45.0, ortho: bool = False, up: str = "z", alpha: bool = False,
                 legend: bool | None = None, **options) -> np.ndarray:
    """Render datasets or layers headless to an image.

    Parameters
    ----------
    data : Dataset, Layer, or a list of them (or of ``(name, dataset)`` pairs)
        What to draw.
    mode : str, optional
        points | disc | gaussian | sphere | mesh (None: by dataset type).
    camera : None, (azimuth, elevation, distance) or Camera
        None: the default framing (the data fills 90% of the limiting image dimension); degrees and
        bounding-sphere radii; or a :class:`~splatview.app.camera.Camera` (see :func:`make_camera`).
    size : (int, int)
        Width and height in pixels, each in [1, 8192].
    settings : RenderSettings, optional
        Base settings; ``options`` override their fields.
    fov : float
        Vertical field of view in degrees.
    ortho : bool
        Orthographic projection.
    up : str
        World axis shown upward (``"y"`` for y-up scans).
    alpha : bool
        Return RGBA with alpha = coverage.
    legend : bool, optional
        Draw the colorbar when coloring by a scalar (None: whenever there is one).
    **options
        :class:`~splatview.app.scene.RenderSettings` fields (``radius_scale``, ``lighting``, ``color``,
        ``background``, ``scalar``, ``colormap``, ``edl``, ...).

    Returns
    -------
    numpy.ndarray, shape (H, W, 3) or (H, W, 4), uint8
        The image (RGBA with ``alpha``).
    """
    frame = render_frame(data, mode=mode, camera=camera, size=size, settings=settings, fov=fov, ortho=ortho, up=up,
                         **options)
    img = frame.rgba() if alpha else frame.rgb()
    show_legend = frame.legend is not None if legend is None else (legend and frame.legend is not None)
    if show_legend:
        img = draw_legend(img, *frame.legend)
    return img


def _size(size) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in size)
    except (TypeError, ValueError):
        raise ValueError(f"size must be (width, height), got {size!r}") from None
    if not (1 <= w <= MAX_SIZE and 1 <= h <= MAX_SIZE):
        raise ValueError(f"image size must be between 1x1 and {MAX_SIZE}x{MAX_SIZE}, got {w}x{h}")
    return w, h


def draw_legend(img: np.ndarray, cmap: str, rng, title: str | None = None) -> np.ndarray:
    """Composite a vertical colorbar with its range (and the scalar's name) at the right edge.

    Parameters
    ----------
    img : numpy.ndarray, shape (H, W, 3) or (H, W, 4), uint8
        The image; returned unchanged when smaller than 96x64.
    cmap : str
        Colormap name.
    rng : (float, float)
        The scalar range the colormap spans.
    title : str, optional
        The scalar's name, shown above the bar (16 characters at most).

    Returns
    -------
    numpy.ndarray, same shape as ``img``, uint8
        A new image (RGBA keeps its alpha, opaque where the legend was drawn).
    """
    from PIL import Image, ImageDraw

    from . import colormaps

    h, w = img.shape[:2]
    if h < 64 or w < 96:
        return img
    bar_h, bar_w = int(h * 0.5), max(8, w // 40)
    x0, y0 = w - bar_w - max(40, w // 10), (h - bar_h) // 2
    vals = np.linspace(rng[1], rng[0], bar_h)
    bar = colormaps.apply(vals, cmap, rng[0], rng[1])[:, None, :].repeat(bar_w, axis=1)
    pil = Image.fromarray(img[:, :, :3].copy())
    pil.paste(Image.fromarray(bar), (x0, y0))
    d = ImageDraw.Draw(pil)
    bg = img[:, :, :3].reshape(-1, 3).mean(axis=0).mean()
    fg = (20, 20, 20) if bg > 127 else (235, 235, 235)
    d.rectangle([x0 - 1, y0 - 1, x0 + bar_w, y0 + bar_h], outline=fg)
    d.text((x0 + bar_w + 4, y0 - 6), f"{rng[1]:.4g}", fill=fg)
    d.text((x0 + bar_w + 4, y0 + bar_h - 6), f"{rng[0]:.4g}", fill=fg)
    if title:
        d.text((x0 - 10, y0 - 20), str(title)[:16], fill=fg)
    out = np.asarray(pil)
    if img.shape[2] == 4:            # the legend is opaque where it was drawn
        a = img[:, :, 3].copy()
        a[np.any(out != img[:, :, :3], axis=2)] = 255
        a[y0 - 1:y0 + bar_h + 1, x0 - 1:x0 + bar_w + 1] = 255
        out = np.concatenate([out, a[:, :, None]], axis=2)
    return out

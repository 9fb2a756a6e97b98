"""Helpers for render tests."""
import numpy as np


def render(renderer, layers, camera, size, **settings):
    from splatview.app.scene import RenderSettings, as_layers
    st = RenderSettings(**settings)
    return renderer.render(as_layers(layers), camera, st, size)


def background_mask(img, bg):
    """Pixels exactly equal to the background color (uint8 compare)."""
    bg8 = np.round(np.asarray(bg) * 255).astype(np.int16)
    return np.all(img.astype(np.int16) == bg8, axis=-1)


def disk_mask(h, w, cx, cy, r):
    """Pixels whose centers lie within radius r of (cx, cy) (pixel coordinates, top-left origin)."""
    yy, xx = np.mgrid[0:h, 0:w]
    return (xx + 0.5 - cx) ** 2 + (yy + 0.5 - cy) ** 2 <= r * r


def framed(layers, camera=None, size=(96, 96), **kw):
    """The default framing (or ``(az, el, dist)``) of ``layers`` for an image of ``size``."""
    from splatview.app.api import make_camera
    from splatview.app.scene import as_layers
    return make_camera(camera, as_layers(layers), size, **kw)


BLACK = (0.0, 0.0, 0.0)
UNLIT_BLACK = dict(lighting=False, background=BLACK, legend=False)


def shot(renderer, data, **kw):
    """RGB of ``data`` at its default framing, unlit on black without legend unless ``kw`` says otherwise."""
    size = kw.pop("size", (96, 96))
    st = dict(UNLIT_BLACK)
    st.update(kw)
    return render(renderer, data, framed(data, size=size), size, **st).rgb()


def has_color(img, rgb, tol=3):
    """Whether some pixel is within ``tol`` of ``rgb`` in every channel."""
    return bool((np.abs(img.astype(int) - np.asarray(rgb, int)).max(axis=-1) <= tol).any())


def colormap_ends(cmap="viridis"):
    """The colors of a colormap's two ends (uint8, (2, 3))."""
    from splatview.app import colormaps
    return colormaps.apply(np.array([0.0, 1.0]), cmap, 0.0, 1.0)

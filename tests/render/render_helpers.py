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

"""splatview: GPU splat rendering and the domain-modeling techniques of scientific visualization.

The everyday calls::

    import splatview
    mesh = splatview.read("bunny.obj")                        # any readable format
    img = splatview.render_image(mesh, mode="gaussian")       # (H, W, 3) uint8, headless
    splatview.show(mesh, cloud, mode="disc")                  # the viewer; returns when it closes
    splatview.write("bunny.ply", mesh)                        # atomic

The library lives in :mod:`splatview.algorithms` (numpy/scipy/numba, no GL), the renderer, viewer
and command line in :mod:`splatview.app`, procedural sample data in :mod:`splatview.assets`.
Importing ``splatview`` or ``splatview.algorithms`` loads no GL, window or imgui module; the renderer
is imported on the first render.
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from .algorithms import (
    Cancelled,
    CancelToken,
    CellType,
    Dataset,
    DatasetError,
    ImageData,
    PointCloud,
    RectilinearGrid,
    StructuredGrid,
    TriangleMesh,
    UnstructuredGrid,
)
from .algorithms.io import read, write

if TYPE_CHECKING:                       # the renderer loads on the first render, not on import
    import numpy as np

    from .app.gpu.renderer import Frame

__version__ = "0.1.0"

__all__ = [
    "read", "write", "show", "render_image", "render_frame",
    "Dataset", "DatasetError", "PointCloud", "TriangleMesh", "ImageData", "RectilinearGrid",
    "StructuredGrid", "UnstructuredGrid", "CellType", "CancelToken", "Cancelled",
]


def render_image(data, **kw) -> np.ndarray:
    """Render datasets headless to an (H, W, 3) uint8 image: :func:`splatview.app.api.render_image`.

    Parameters
    ----------
    data : Dataset, Layer, or a list of them (or of ``(name, dataset)`` pairs)
        What to draw.
    **kw
        The keyword arguments of :func:`splatview.app.api.render_image` (``mode``, ``camera``, ``size``,
        ``alpha``, ``legend``, render-settings fields, ...).

    Returns
    -------
    numpy.ndarray
        ``(H, W, 3)`` uint8, ``(H, W, 4)`` with ``alpha=True``.
    """
    from .app.api import render_image as _render_image
    return _render_image(data, **kw)


def render_frame(data, **kw) -> Frame:
    """Render datasets headless and return the Frame: :func:`splatview.app.api.render_frame`.

    Parameters
    ----------
    data : Dataset, Layer, or a list of them (or of ``(name, dataset)`` pairs)
        What to draw.
    **kw
        The keyword arguments of :func:`splatview.app.api.render_frame` (``mode``, ``camera``, ``size``,
        render-settings fields, ...).

    Returns
    -------
    Frame
        ``.rgb()`` ``(H, W, 3)`` uint8, ``.rgba()`` ``(H, W, 4)`` uint8, ``.depth()`` ``(H, W)`` float32,
        ``.legend`` the colorbar or None.
    """
    from .app.api import render_frame as _render_frame
    return _render_frame(data, **kw)


def show(*data, size: tuple[int, int] = (1280, 800), up: str = "z", screenshot: str | Path | None = None,
         headless_path: str | Path = "splatview-show.png", **settings) -> Path | None:
    """Open the viewer on in-memory datasets and return when its window closes.

    Parameters
    ----------
    *data : Dataset, Layer or (name, Dataset)
        What to show; each becomes a layer (named ``layer 1``, ``layer 2``, ... unless a name is given).
    size : (int, int)
        Window size in pixels.
    up : str
        World axis shown upward (``"y"`` for the Stanford scans).
    screenshot : path, optional
        Save the window after a few frames and close it (for scripts and tests).
    headless_path : path
        Where the scene is rendered when no display is available.
    **settings
        :class:`splatview.app.scene.RenderSettings` fields (``mode``, ``radius_scale``, ``scalar``, ...).

    Returns
    -------
    Path or None
        With no display (no ``$DISPLAY``, or GLFW cannot start) the scene is rendered headless to
        ``headless_path``, the path is printed and returned; otherwise None once the window closes.
    """
    from .app.commands.view import display_available
    from .app.scene import RenderSettings, as_layers

    if not data:
        raise ValueError("show() needs at least one dataset")
    layers = as_layers(list(data))
    st = RenderSettings().copy(**settings)
    st.validate()
    ok, _why = display_available()
    if not ok:
        out = Path(headless_path)
        img = render_image(layers, settings=st, size=size, up=up)
        from .app.commands.render import _save_png
        _save_png(out, img)
        print(f"no display: rendered {out.resolve()}")
        return out.resolve()
    from .app.viewer import run_viewer
    run_viewer(layers=layers, demo=False, size=size, up=up, settings=st,
               screenshot=None if screenshot is None else str(screenshot))
    return None

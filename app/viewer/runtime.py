"""What the running window holds besides the model: GL handles (context, renderer, the last frame), frame
timings, pending file dialogs and the caches of derived data the window alone needs (KD-trees for picking,
the plane widget's geometry); bounds and attribute ranges are cached on the datasets themselves.
:class:`ViewRuntime` is owned by :class:`~splatview.app.viewer.app.ViewerApp`; the model
(:class:`~splatview.app.viewer.state.AppState`) never refers to it, so commands and tests work on an
``AppState`` without a window. Constructing one makes no GL call: the runner fills in the handles."""
from __future__ import annotations

import numpy as np

from ..scene import Layer
from .widgets import widget_layer

__all__ = ["ViewRuntime"]


class ViewRuntime:
    def __init__(self):
        # GL handles (set by the runner's post_init)
        self.ctx = None
        self.renderer = None
        self.frame = None                      # the last rendered frame (depth for picking, the legend)
        self.gl_renderer = "?"
        # frame clock and timings
        self.fb_scale = 1.0
        self.frame_ms = 0.0
        self.render_ms = 0.0
        self.frame_index = 0
        self.layer_error_shown: dict[int, str] = {}   # renderer errors already in the Log, per layer uid
        # pending portable-file-dialogs
        self.open_dialog = None
        self.save_dialog = None
        self.save_layer_uid: int | None = None  # the layer the save dialog was opened for
        # caches of derived data
        self._kd: dict[int, tuple] = {}           # layer uid -> (version, dataset, tree, points)
        self._widget: tuple | None = None         # (key, widget layer or None)

    # ------------------------------------------------------------------ derived data
    def kdtree(self, layer: Layer) -> tuple:
        """A cKDTree over ``layer``'s points, cached per layer version.

        Parameters
        ----------
        layer : Layer

        Returns
        -------
        tree : scipy.spatial.cKDTree
        points : ndarray, shape (N, 3), float64
        """
        from scipy.spatial import cKDTree
        hit = self._kd.get(layer.uid)
        if hit is not None and hit[0] == layer.version and hit[1] is layer.dataset:
            return hit[2], hit[3]
        pts = np.asarray(layer.dataset.points, np.float64)
        tree = cKDTree(pts)
        self._kd[layer.uid] = (layer.version, layer.dataset, tree, pts)
        return tree, pts

    def forget(self, layers) -> None:
        """Drop the KD-trees of layers that are gone (so their arrays are freed).

        Parameters
        ----------
        layers : iterable of Layer
            The layers still in the scene.
        """
        live = {ly.uid for ly in layers}
        for uid in [u for u in self._kd if u not in live]:
            del self._kd[uid]

    def scene_layers(self, state) -> list[Layer]:
        """The layers to draw this frame: the scene's plus the plane widget while the Cutting panel shows it
        (its outline layer is rebuilt only when the plane or the scene bounds change).

        Parameters
        ----------
        state : AppState

        Returns
        -------
        list of Layer
        """
        w = state.plane_widget
        if not (w.enabled and self.frame_index - w.shown_frame <= 2):
            return list(state.layers)
        bounds = state.bounds()
        key = (tuple(np.round(w.point, 12)), tuple(np.round(w.normal, 12)), tuple(np.round(bounds.ravel(), 12)))
        if self._widget is None or self._widget[0] != key:
            self._widget = (key, widget_layer(w.point, w.normal, bounds))
        extra = self._widget[1]
        return list(state.layers) + ([extra] if extra is not None else [])

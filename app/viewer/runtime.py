"""What the running window holds besides the model: GL handles (context, renderer, the last frame), frame
timings, pending file dialogs and the caches of derived data (KD-trees for picking, the plane widget's
geometry). :class:`ViewRuntime` is owned by :class:`~splatview.app.viewer.app.ViewerApp`; the model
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
        self._bounds: dict[int, list] = {}        # id(dataset) -> [dataset, bounds, layer bounds or None]
        self._ranges: dict[tuple, tuple] = {}     # (id(array), name) -> (array, (lo, hi))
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

    def dataset_bounds(self, ds) -> np.ndarray:
        """``ds.bounds``, cached per dataset (datasets are never changed in place): panels and the plane
        widget ask every frame, and a cloud's bounds are an O(N) reduction.

        Parameters
        ----------
        ds : Dataset

        Returns
        -------
        ndarray, shape (2, 3)
            Min and max corner.
        """
        hit = self._bounds.get(id(ds))
        if hit is None or hit[0] is not ds:
            hit = self._bounds[id(ds)] = [ds, ds.bounds, None]
        return hit[1]

    def layer_bounds(self, ly: Layer) -> np.ndarray:
        """``ly.bounds()`` (radii included), cached per dataset like :meth:`dataset_bounds`.

        Parameters
        ----------
        ly : Layer

        Returns
        -------
        ndarray, shape (2, 3)
        """
        self.dataset_bounds(ly.dataset)
        hit = self._bounds[id(ly.dataset)]
        if hit[2] is None:
            hit[2] = ly.bounds()
        return hit[2]

    def bounds(self, state) -> np.ndarray:
        """The scene bounds of ``state`` (:meth:`AppState.bounds`) from the cached layer bounds.

        Parameters
        ----------
        state : AppState

        Returns
        -------
        ndarray, shape (2, 3)
        """
        return state.bounds(self.layer_bounds)

    def attribute_range(self, ds, name: str) -> tuple[float, float]:
        """Finite (min, max) of a point (or cell) attribute over all its components, cached per array (the
        Selection and Cutting panels ask every frame, and a big volume costs an O(N) pass).

        Parameters
        ----------
        ds : Dataset
        name : str

        Returns
        -------
        (float, float)
            (0, 1) when no value is finite.
        """
        arr = ds.point_data.get(name, ds.cell_data.get(name))
        hit = self._ranges.get((id(arr), name))
        if hit is not None and hit[0] is arr:
            return hit[1]
        a = np.asarray(arr, np.float64)
        a = a[np.isfinite(a)]
        rng = (float(a.min()), float(a.max())) if a.size else (0.0, 1.0)
        self._ranges[(id(arr), name)] = (arr, rng)
        return rng

    def forget(self, layers) -> None:
        """Drop cached data of layers and datasets that are gone (so their arrays are freed).

        Parameters
        ----------
        layers : iterable of Layer
            The layers still in the scene.
        """
        layers = list(layers)
        live = {ly.uid for ly in layers}
        for uid in [u for u in self._kd if u not in live]:
            del self._kd[uid]
        datasets = {id(ly.dataset) for ly in layers}
        for k in [k for k in self._bounds if k not in datasets]:
            del self._bounds[k]
        arrays = {id(a) for ly in layers for d in (ly.dataset.point_data, ly.dataset.cell_data) for a in d.values()}
        for k in [k for k in self._ranges if k[0] not in arrays]:
            del self._ranges[k]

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
        bounds = self.bounds(state)
        key = (tuple(np.round(w.point, 12)), tuple(np.round(w.normal, 12)), tuple(np.round(bounds.ravel(), 12)))
        if self._widget is None or self._widget[0] != key:
            self._widget = (key, widget_layer(w.point, w.normal, bounds))
        extra = self._widget[1]
        return list(state.layers) + ([extra] if extra is not None else [])

"""3D widgets drawn over the scene: the cutting plane (its outline inside the scene bounds and its normal).

The plane widget is moved with the mouse (right drag over the scene moves it along its normal) or the
Cutting panel's controls; its geometry is an extra layer of line cells that the renderer draws with the
scene, rebuilt only when the plane or the bounds change.
"""
from __future__ import annotations

import numpy as np

from splatview.algorithms.core.datasets import UnstructuredGrid
from splatview.algorithms.extract.implicit import Plane

from ..scene import Layer

_BOX_EDGES = [(0, 1), (2, 3), (4, 5), (6, 7), (0, 2), (1, 3), (4, 6), (5, 7), (0, 4), (1, 5), (2, 6), (3, 7)]


def plane_polygon(bounds, point, normal) -> np.ndarray:
    """Vertices (k, 3) of the plane's intersection with the box ``bounds``, in order around the polygon
    (k = 0 when the plane misses the box)."""
    b = np.asarray(bounds, np.float64)
    n = np.asarray(normal, np.float64)
    n = n / np.linalg.norm(n)
    p0 = np.asarray(point, np.float64)
    corners = np.array([[x, y, z] for x in b[:, 0] for y in b[:, 1] for z in b[:, 2]])
    d = (corners - p0) @ n
    pts = []
    for a, c in _BOX_EDGES:
        if (d[a] < 0) != (d[c] < 0):
            t = d[a] / (d[a] - d[c])
            pts.append(corners[a] + t * (corners[c] - corners[a]))
        elif d[a] == 0:
            pts.append(corners[a])
    if len(pts) < 3:
        return np.zeros((0, 3))
    pts = np.unique(np.round(np.asarray(pts), 12), axis=0)
    c = pts.mean(axis=0)
    u = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    ang = np.arctan2((pts - c) @ v, (pts - c) @ u)
    return pts[np.argsort(ang)]


class PlaneWidget:
    """The interactive cutting plane: a point and a unit normal."""

    def __init__(self):
        self.enabled = False
        self.shown_frame = -10            # the last frame the Cutting panel used the widget
        self.point = np.zeros(3)
        self.normal = np.array([0.0, 0.0, 1.0])
        self._layer: Layer | None = None
        self._key = None

    def set(self, point=None, normal=None) -> None:
        if point is not None:
            self.point = np.asarray(point, np.float64).copy()
        if normal is not None:
            n = np.asarray(normal, np.float64)
            ln = np.linalg.norm(n)
            if ln > 0 and np.isfinite(ln):
                self.normal = n / ln

    def move(self, distance: float) -> None:
        self.point = self.point + self.normal * float(distance)

    def plane(self) -> Plane:
        return Plane.from_point_normal(self.point, self.normal)

    def clip_plane(self) -> tuple[float, float, float, float]:
        """(a, b, c, d) keeping the positive side: a x + b y + c z + d >= 0."""
        n = self.normal
        return float(n[0]), float(n[1]), float(n[2]), float(-n @ self.point)

    def layer(self, bounds) -> Layer | None:
        """The widget's geometry as a layer of line cells, or None when disabled or off the scene."""
        if not self.enabled:
            return None
        key = (tuple(np.round(self.point, 12)), tuple(np.round(self.normal, 12)),
               tuple(np.round(np.asarray(bounds).ravel(), 12)))
        if key == self._key and self._layer is not None:
            return self._layer
        poly = plane_polygon(bounds, self.point, self.normal)
        if len(poly) == 0:
            self._layer, self._key = None, key
            return None
        c = poly.mean(axis=0)
        size = np.linalg.norm(np.asarray(bounds)[1] - np.asarray(bounds)[0])
        tip = c + self.normal * 0.15 * size
        pts = np.vstack([poly, c, tip])
        k = len(poly)
        lines = [[i, (i + 1) % k] for i in range(k)] + [[k, k + 1]]
        ug = UnstructuredGrid.from_cells(pts, {"line": lines})
        self._layer = Layer("plane widget", ug, color=(1.0, 0.85, 0.1), overlay=True)
        self._key = key
        return self._layer

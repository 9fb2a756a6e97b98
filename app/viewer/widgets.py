"""3D widgets drawn over the scene: the cutting plane (its outline inside the scene bounds and its normal).

The plane widget is moved with the mouse (right drag over the scene moves it along its normal) or the
Cutting panel's controls; its geometry (:func:`widget_layer`) is an extra layer of line cells that the
renderer draws with the scene (the runtime rebuilds it only when the plane or the bounds change).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from splatview.algorithms.core.datasets import UnstructuredGrid
from splatview.algorithms.extract.implicit import Plane

from ..scene import Layer

_BOX_EDGES = ((0, 1), (2, 3), (4, 5), (6, 7), (0, 2), (1, 3), (4, 6), (5, 7), (0, 4), (1, 5), (2, 6), (3, 7))


def plane_polygon(bounds, point, normal) -> np.ndarray:
    """The plane's intersection with the box ``bounds``, its vertices in order around the polygon.

    Parameters
    ----------
    bounds : array_like, shape (2, 3)
    point : array_like, shape (3,)
    normal : array_like, shape (3,)

    Returns
    -------
    ndarray, shape (k, 3)
        k = 0 when the plane misses the box.
    """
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


@dataclass
class PlaneWidget:
    """The interactive cutting plane: a point and a unit normal; ``enabled`` while the Cutting panel's
    function is the plane, drawn while that panel was shown in the last frames (``shown_frame``)."""

    enabled: bool = False
    shown_frame: int = -10
    point: np.ndarray = field(default_factory=lambda: np.zeros(3))
    normal: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))

    def set(self, point=None, normal=None) -> None:
        """Place the plane (a zero or non-finite normal is ignored).

        Parameters
        ----------
        point : array_like, shape (3,), optional
        normal : array_like, shape (3,), optional
            Normalized.
        """
        if point is not None:
            self.point = np.asarray(point, np.float64).copy()
        if normal is not None:
            n = np.asarray(normal, np.float64)
            ln = np.linalg.norm(n)
            if ln > 0 and np.isfinite(ln):
                self.normal = n / ln

    def move(self, distance: float) -> None:
        """Move the plane along its normal.

        Parameters
        ----------
        distance : float
            World units.
        """
        self.point = self.point + self.normal * float(distance)

    def plane(self) -> Plane:
        """Returns
        -------
        Plane
            The implicit function of the plane.
        """
        return Plane.from_point_normal(self.point, self.normal)

    def clip_plane(self) -> tuple[float, float, float, float]:
        """Returns
        -------
        (float, float, float, float)
            (a, b, c, d) keeping the positive side: a x + b y + c z + d >= 0.
        """
        n = self.normal
        return float(n[0]), float(n[1]), float(n[2]), float(-n @ self.point)


def widget_layer(point, normal, bounds) -> Layer | None:
    """The plane widget's geometry as an overlay layer of line cells: the plane's outline inside ``bounds``
    and its normal from the outline's centre.

    Parameters
    ----------
    point : array_like, shape (3,)
    normal : array_like, shape (3,)
    bounds : array_like, shape (2, 3)

    Returns
    -------
    Layer or None
        None when the plane misses the box.
    """
    poly = plane_polygon(bounds, point, normal)
    if len(poly) == 0:
        return None
    n = np.asarray(normal, np.float64)
    n = n / np.linalg.norm(n)
    c = poly.mean(axis=0)
    size = np.linalg.norm(np.asarray(bounds)[1] - np.asarray(bounds)[0])
    tip = c + n * 0.15 * size
    pts = np.vstack([poly, c, tip])
    k = len(poly)
    lines = [[i, (i + 1) % k] for i in range(k)] + [[k, k + 1]]
    ug = UnstructuredGrid.from_cells(pts, {"line": lines})
    return Layer("plane widget", ug, color=(1.0, 0.85, 0.1), overlay=True)

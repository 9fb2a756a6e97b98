"""Picking: the depth under the cursor (read from the last frame), unprojected to a world point, then the
nearest point of the visible layers (a cKDTree per layer, cached per layer version in the runtime)."""
from __future__ import annotations

import numpy as np

from splatview.algorithms.core.datasets import PointCloud, TriangleMesh

__all__ = ["depth_at", "world_at", "pick", "point_info"]


def depth_at(frame, x: float, y: float, radius: int = 3) -> float | None:
    """The nearest window depth (< 1) in a (2 radius + 1)² window around pixel (x, y) (top-left origin).

    Parameters
    ----------
    frame : Frame or None
        The last rendered frame.
    x, y : float
        Pixel in the frame.
    radius : int

    Returns
    -------
    float or None
        None over the background or outside the frame.
    """
    if frame is None:
        return None
    w, h = frame.size
    xi, yi = int(x), int(y)
    if not (0 <= xi < w and 0 <= yi < h):
        return None
    x0, x1 = max(0, xi - radius), min(w, xi + radius + 1)
    y0, y1 = max(0, yi - radius), min(h, yi + radius + 1)
    try:   # read only the small window (bottom-left origin in GL)
        data = frame.target.fbo.read(viewport=(x0, h - y1, x1 - x0, y1 - y0), attachment=-1, components=1, dtype="f4",
                                     alignment=1)
        d = np.frombuffer(data, np.float32)
    except Exception:  # noqa: BLE001 - fall back to the whole depth buffer
        d = frame.depth()[y0:y1, x0:x1].reshape(-1)
    d = d[d < 1.0]
    return float(d.min()) if d.size else None


def world_at(frame, x: float, y: float, fallback_point=None) -> np.ndarray | None:
    """World point under pixel (x, y): on the surface when there is one, else on the plane through
    ``fallback_point`` parallel to the image.

    Parameters
    ----------
    frame : Frame or None
    x, y : float
        Pixel in the frame (top-left origin).
    fallback_point : array_like, shape (3,), optional

    Returns
    -------
    ndarray, shape (3,), or None
    """
    d = depth_at(frame, x, y)
    if d is None:
        if fallback_point is None or frame is None:
            return None
        p = frame.proj @ frame.view @ np.r_[np.asarray(fallback_point, np.float64), 1.0]
        if p[3] == 0:
            return None
        d = float(np.clip(p[2] / p[3] * 0.5 + 0.5, 0.0, 1.0))
    return frame.unproject(x, y, d)


def point_info(layer, index: int) -> dict:
    """What the Scene panel shows of a picked point: layer, index, position and attribute values.

    Parameters
    ----------
    layer : Layer
    index : int
        Point index.

    Returns
    -------
    dict
        ``layer``, ``uid``, ``index``, ``position`` (3 floats), ``attributes`` (name -> float or list).
    """
    ds = layer.dataset
    pts = ds.points
    info = {"layer": layer.name, "uid": layer.uid, "index": int(index),
            "position": [float(v) for v in pts[index]], "attributes": {}}
    attrs = info["attributes"]
    if isinstance(ds, PointCloud):
        if ds.normals is not None:
            attrs["normal"] = [round(float(v), 4) for v in ds.normals[index]]
        if ds.radii is not None:
            attrs["radius"] = float(ds.radii[index])
        if ds.colors is not None:
            attrs["color"] = [float(v) for v in ds.colors[index]]
    elif isinstance(ds, TriangleMesh) and ds.colors is not None:
        attrs["color"] = [float(v) for v in ds.colors[index]]
    for name, a in ds.point_data.items():
        arr = np.asarray(a)
        if arr.ndim >= 1 and arr.shape[0] == len(pts):
            v = arr[index]
        else:   # grid attributes (dims[, c]) in flat order
            try:
                v = ds.flat(arr)[index]
            except Exception:  # noqa: BLE001 - an attribute that cannot be shown is skipped in the pick readout
                continue
        v = np.asarray(v)
        attrs[name] = float(v) if v.ndim == 0 else [float(x) for x in v.reshape(-1)[:8]]
    return info


def pick(state, view, x: float, y: float) -> dict | None:
    """Pick at pixel (x, y) of ``view``'s last frame: the nearest visible point to the surface point under
    the cursor, stored in ``state.pick``.

    Parameters
    ----------
    state : AppState
    view : ViewRuntime
    x, y : float
        Pixel in the frame (top-left origin).

    Returns
    -------
    dict or None
        :func:`point_info` plus ``distance`` and ``surface_point``; None over the background.
    """
    frame = view.frame
    d = depth_at(frame, x, y)
    if d is None:
        return None
    world = frame.unproject(x, y, d)
    best = None
    for ly in state.visible_layers():
        tree, _ = view.kdtree(ly)
        dist, idx = tree.query(world)
        if best is None or dist < best[0]:
            best = (float(dist), ly, int(idx))
    if best is None:
        return None
    info = point_info(best[1], best[2])
    info["distance"] = best[0]
    info["surface_point"] = [float(v) for v in world]
    state.pick = info
    return info

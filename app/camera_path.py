"""Camera paths: keyframes, interpolation, nerfstudio ``camera_path.json`` I/O and turntable orbits.

numpy and pyrr (no GL). A :class:`CameraPath` holds either keyframes (interpolated) or explicit per-frame cameras
(as read from a nerfstudio ``camera_path[]``), plus ``fps``, ``seconds``, ``render_width``, ``render_height``.
Frame ``i`` is shown at time ``i / fps`` (a fake clock, never wall time): ``frame_count = round(seconds * fps)``.

Interpolation of keyframes ``(t, position, look_at, up, fov)``:

* positions: a cubic Hermite spline whose tangents are the non-uniform Catmull-Rom tangents in *time*
  (Barry–Goldman form with the keyframe times as knots); it passes through every keyframe and its velocity
  dP/dt is continuous (C1) at interior keyframes. With equally spaced key times this is the uniform
  Catmull-Rom spline. We do not use the centripetal knot spacing because it ignores the key times and the
  velocity in time would jump at keys. End tangents are one-sided differences. With ``loop`` the path is
  closed (the first keyframe is repeated after the last, ``loop_seconds`` later).
* look-at points: the same C1 Hermite spline as positions; the camera between keys looks from the
  interpolated position at the interpolated look-at point, so keys that share a target (an orbit, a
  fly-around) keep it centred all the way. The roll (up vector) comes from slerping the keys' rotations
  (unit quaternions, shortest arc), orthogonalized against that view direction. Where position and
  look-at point would meet, the slerped rotation is used as is.
* fov: the same C1 Hermite spline as positions, clamped to [1, 179] degrees.

Files: :func:`read_camera_path` reads nerfstudio files (``camera_path[]`` with ``camera_to_world`` 16 numbers
row-major, ``fov`` vertical degrees, ``aspect``) and the simple keyframe format
``{"keyframes": [{"t", "position", "look_at", "up"?, "fov"?}], "fps"?, "seconds"?, "render_width"?,
"render_height"?, "loop"?}``; :func:`write_camera_path` always writes nerfstudio form (atomically). Other
top-level fields of a nerfstudio file (its own ``"keyframes"``, ``"camera_type"``, ``"crop"``, ...) are kept and
written back; simple keyframes are written under ``"splatview_keyframes"`` so they can be edited again.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import numpy as np
from pyrr import matrix33, quaternion

from splatview.algorithms.io import atomic_write

from .camera import Camera, bounding_sphere, look_at_rotation, rotated_bounds, up_rotation

__all__ = ["Keyframe", "CameraPath", "read_camera_path", "write_camera_path", "orbit_path",
           "quat_from_matrix", "quat_to_matrix", "quat_slerp"]


# ----------------------------------------------------------------------------- quaternions (w, x, y, z)


def quat_from_matrix(R) -> np.ndarray:
    """The unit quaternion of a rotation matrix (pyrr's conversion, re-ordered to (w, x, y, z)).

    Parameters
    ----------
    R : array_like, shape (3, 3)
        A rotation matrix (column vectors: ``R @ v``).

    Returns
    -------
    numpy.ndarray, shape (4,), float64
        ``(w, x, y, z)``, unit length, ``w >= 0``.
    """
    x, y, z, w = quaternion.create_from_matrix(np.asarray(R, dtype=np.float64))
    q = np.array([w, x, y, z])
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def quat_to_matrix(q) -> np.ndarray:
    """The rotation matrix of a quaternion (pyrr's conversion).

    Parameters
    ----------
    q : array_like, shape (4,)
        ``(w, x, y, z)``, any non-zero length (normalized first).

    Returns
    -------
    numpy.ndarray, shape (3, 3), float64
        The rotation for column vectors (``R @ v``).
    """
    w, x, y, z = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return matrix33.create_from_quaternion(np.array([x, y, z, w]), dtype=np.float64)


def quat_slerp(q0, q1, u: float) -> np.ndarray:
    """Spherical linear interpolation along the shorter arc.

    Not pyrr's ``quaternion.slerp``: for quaternions closer than ``dot >= 0.95`` (rotations up to 36° apart)
    it returns an unnormalized linear blend, toward ``q1`` even where it chose ``-q1`` for the shorter arc,
    so keys about 180° of quaternion angle apart interpolate through a near-zero quaternion.

    Parameters
    ----------
    q0, q1 : array_like, shape (4,)
        Unit quaternions ``(w, x, y, z)``.
    u : float
        Interpolation parameter in [0, 1] (0 gives ``q0``).

    Returns
    -------
    numpy.ndarray, shape (4,), float64
        A unit quaternion at angle fraction ``u`` from ``q0`` toward ``q1`` (or ``-q1``).
    """
    q0 = np.asarray(q0, dtype=np.float64)
    q1 = np.asarray(q1, dtype=np.float64)
    d = float(np.dot(q0, q1))
    if d < 0:
        q1, d = -q1, -d
    if d > 0.9995:                    # nearly equal: the linear blend, normalized, is exact to round-off
        q = q0 + u * (q1 - q0)
        return q / np.linalg.norm(q)
    th = math.acos(min(d, 1.0))
    s = math.sin(th)
    return (math.sin((1 - u) * th) * q0 + math.sin(u * th) * q1) / s


# ----------------------------------------------------------------------------- keyframes


@dataclass
class Keyframe:
    """A camera key at time ``t`` seconds."""

    t: float
    position: np.ndarray
    look_at: np.ndarray
    up: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    fov: float = 45.0

    def __post_init__(self):
        self.t = float(self.t)
        self.position = np.asarray(self.position, dtype=np.float64).reshape(3)
        self.look_at = np.asarray(self.look_at, dtype=np.float64).reshape(3)
        self.up = np.asarray(self.up, dtype=np.float64).reshape(3)
        self.fov = float(self.fov)

    def rotation(self) -> np.ndarray:
        """The key's camera-to-world rotation.

        Returns
        -------
        numpy.ndarray, shape (3, 3), float64
            Columns (right, up, back).
        """
        return look_at_rotation(self.look_at - self.position, self.up)

    def to_json(self) -> dict:
        """The key as a JSON object.

        Returns
        -------
        dict
            ``t``, ``position``, ``look_at``, ``up``, ``fov``.
        """
        return {"t": self.t, "position": self.position.tolist(), "look_at": self.look_at.tolist(),
                "up": self.up.tolist(), "fov": self.fov}


def _hermite_tangents(t: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Non-uniform Catmull-Rom (Barry–Goldman) tangents dP/dt at the knots; one-sided at the ends."""
    k = len(t)
    m = np.zeros_like(p)
    if k < 2:
        return m
    dt = np.diff(t)
    slope = np.diff(p, axis=0) / dt.reshape((-1,) + (1,) * (p.ndim - 1))
    m[0], m[-1] = slope[0], slope[-1]
    for i in range(1, k - 1):
        m[i] = slope[i - 1] - (p[i + 1] - p[i - 1]) / (t[i + 1] - t[i - 1]) + slope[i]
    return m


def _hermite(t: np.ndarray, p: np.ndarray, m: np.ndarray, i: int, tt: float) -> np.ndarray:
    h = t[i + 1] - t[i]
    u = (tt - t[i]) / h
    u2, u3 = u * u, u * u * u
    h00, h10, h01, h11 = 2 * u3 - 3 * u2 + 1, u3 - 2 * u2 + u, -2 * u3 + 3 * u2, u3 - u2
    return h00 * p[i] + h10 * h * m[i] + h01 * p[i + 1] + h11 * h * m[i + 1]


class _KeyInterp:
    """Precomputed spline data for a keyframe list."""

    def __init__(self, keys: list[Keyframe], loop: bool, loop_seconds: float | None):
        ks = list(keys)
        t = np.array([k.t for k in ks])
        if loop and len(ks) >= 2:
            period = loop_seconds if loop_seconds is not None else (t[-1] - t[0]) + (t[-1] - t[0]) / (len(ks) - 1)
            first = ks[0]
            ks = ks + [Keyframe(first.t + period, first.position, first.look_at, first.up, first.fov)]
            t = np.append(t, first.t + period)
        self.loop = loop and len(keys) >= 2
        self.t = t
        self.pos = np.array([k.position for k in ks])
        self.look = np.array([k.look_at for k in ks])
        self.fov = np.array([k.fov for k in ks])
        self.dist = np.array([np.linalg.norm(k.look_at - k.position) for k in ks])
        self.quat = [quat_from_matrix(k.rotation()) for k in ks]
        if self.loop:
            # periodic tangents: neighbours wrap around
            tp = np.concatenate([[t[-2] - (t[-1] - t[0])], t, [t[1] + (t[-1] - t[0])]])
            pp = np.concatenate([self.pos[-2:-1], self.pos, self.pos[1:2]])
            fp = np.concatenate([self.fov[-2:-1], self.fov, self.fov[1:2]])
            lp = np.concatenate([self.look[-2:-1], self.look, self.look[1:2]])
            self.mpos = _hermite_tangents(tp, pp)[1:-1]
            self.mfov = _hermite_tangents(tp, fp)[1:-1]
            self.mlook = _hermite_tangents(tp, lp)[1:-1]
        else:
            self.mpos = _hermite_tangents(t, self.pos)
            self.mfov = _hermite_tangents(t, self.fov)
            self.mlook = _hermite_tangents(t, self.look)

    def at(self, tt: float) -> Camera:
        t = self.t
        if len(t) == 1:
            i, u = 0, 0.0
            pos, fov, q, dist = self.pos[0], self.fov[0], self.quat[0], self.dist[0]
        else:
            if self.loop:
                tt = t[0] + (tt - t[0]) % (t[-1] - t[0])
            tt = min(max(tt, t[0]), t[-1])
            i = int(np.clip(np.searchsorted(t, tt, side="right") - 1, 0, len(t) - 2))
            u = (tt - t[i]) / (t[i + 1] - t[i])
            if u == 0.0:  # exactly on a key: no round-off
                pos, fov, q, dist = self.pos[i], self.fov[i], self.quat[i], self.dist[i]
            elif u == 1.0:
                pos, fov, q, dist = self.pos[i + 1], self.fov[i + 1], self.quat[i + 1], self.dist[i + 1]
            else:
                pos = _hermite(t, self.pos, self.mpos, i, tt)
                fov = float(_hermite(t, self.fov, self.mfov, i, tt))
                q = quat_slerp(self.quat[i], self.quat[i + 1], u)
                dist = (1 - u) * self.dist[i] + u * self.dist[i + 1]
                R = quat_to_matrix(q)
                look = _hermite(t, self.look, self.mlook, i, tt)
                fwd = look - pos
                d = float(np.linalg.norm(fwd))
                if d > 1e-3 * max(dist, 1e-12) and abs(float(np.dot(fwd / d, R[:, 1]))) < 0.999:
                    R = look_at_rotation(fwd, R[:, 1])
                    dist = d
                fov = float(np.clip(fov, 1.0, 179.0))
                return Camera(position=pos, target=pos - R[:, 2] * dist, up=R[:, 1], fov_y=fov)
        R = quat_to_matrix(q)
        fov = float(np.clip(fov, 1.0, 179.0))
        return Camera(position=pos, target=pos - R[:, 2] * dist, up=R[:, 1], fov_y=fov)


# ----------------------------------------------------------------------------- the path


@dataclass
class CameraPath:
    """A camera path. ``keyframes`` are interpolated unless explicit ``cameras`` (per-frame
    ``(c2w 4x4, fov, aspect)``) are given; those take precedence in :meth:`camera_at`."""

    keyframes: list[Keyframe] = field(default_factory=list)
    fps: float = 30.0
    seconds: float | None = None
    render_width: int = 1280
    render_height: int = 720
    cameras: list[tuple[np.ndarray, float, float]] = field(default_factory=list)
    loop: bool = False
    extra: dict = field(default_factory=dict)

    def __post_init__(self):
        self.fps = float(self.fps)
        if not (math.isfinite(self.fps) and 1e-3 <= self.fps <= 1000):
            raise ValueError(f"CameraPath.fps: must be in [0.001, 1000] frames per second, got {self.fps}")
        for nm in ("render_width", "render_height"):
            v = getattr(self, nm)
            if isinstance(v, bool) or int(v) != v or int(v) < 1:
                raise ValueError(f"CameraPath.{nm}: must be a positive integer, got {v!r}")
            setattr(self, nm, int(v))
        ts = [k.t for k in self.keyframes]
        if any(b <= a for a, b in zip(ts, ts[1:])):
            raise ValueError(f"CameraPath.keyframes: times must be strictly increasing, got {ts}")
        self.seconds_given = self.seconds is not None   # the file / caller fixed the duration
        if self.seconds is None:
            if self.cameras:
                self.seconds = len(self.cameras) / self.fps
            elif self.keyframes:
                # the last key is the last frame when key times lie on the frame grid
                span = ts[-1] if not self.loop or len(ts) < 2 else ts[-1] + (ts[-1] - ts[0]) / (len(ts) - 1)
                self.seconds = span + (0.0 if self.loop and len(ts) >= 2 else 1.0 / self.fps)
            else:
                self.seconds = 0.0
        self.seconds = float(self.seconds)
        if not (math.isfinite(self.seconds) and self.seconds >= 0):
            raise ValueError(f"CameraPath.seconds: must be >= 0, got {self.seconds}")
        self._interp = None

    @property
    def aspect(self) -> float:
        """float: render width / height."""
        return self.render_width / self.render_height

    @property
    def frame_count(self) -> int:
        """int: number of frames (explicit cameras, else ``round(seconds * fps)``, at least 1 with keys)."""
        if self.cameras:
            return len(self.cameras)
        if not self.keyframes:
            return 0
        return max(1, int(round(self.seconds * self.fps)))

    def time_of(self, frame_index: int) -> float:
        """The time of a frame on the path's clock.

        Parameters
        ----------
        frame_index : int

        Returns
        -------
        float
            ``frame_index / fps`` seconds.
        """
        return frame_index / self.fps

    def camera_at_time(self, t: float) -> Camera:
        """The interpolated keyframe camera at a time.

        Parameters
        ----------
        t : float
            Seconds (clamped to the key range; looping paths wrap).

        Returns
        -------
        Camera
        """
        if not self.keyframes:
            raise ValueError("CameraPath: no keyframes to interpolate")
        key = (self.loop, self.seconds, tuple((k.t, *k.position, *k.look_at, *k.up, k.fov) for k in self.keyframes))
        if self._interp is None or self._interp[0] != key:
            loop_s = None
            if self.loop and len(self.keyframes) >= 2 and self.seconds_given:
                loop_s = self.seconds - self.keyframes[0].t
                if loop_s <= self.keyframes[-1].t - self.keyframes[0].t:
                    raise ValueError(f"CameraPath.seconds: a looping path must end after its last key "
                                     f"(t={self.keyframes[-1].t}), got {self.seconds}")
            self._interp = (key, _KeyInterp(self.keyframes, self.loop, loop_s))
        return self._interp[1].at(float(t))

    def camera_at(self, frame_index: int) -> Camera:
        """The camera of a frame (at time ``frame_index / fps``, or the frame's explicit camera).

        Parameters
        ----------
        frame_index : int
            In ``[0, frame_count)``.

        Returns
        -------
        Camera
        """
        n = self.frame_count
        i = int(frame_index)
        if not 0 <= i < n:
            raise IndexError(f"CameraPath: frame {frame_index} out of range [0, {n})")
        if self.cameras:
            c2w, fov, _ = self.cameras[i]
            return Camera.from_camera_to_world(c2w, fov)
        return self.camera_at_time(self.time_of(i))

    def frames(self) -> Iterator[Camera]:
        """Every frame's camera in order.

        Returns
        -------
        iterator of Camera
            A generator of :attr:`frame_count` cameras, ``camera_at(0)``, ``camera_at(1)``, ...
        """
        for i in range(self.frame_count):
            yield self.camera_at(i)

    # ------------------------------------------------------------------ nerfstudio form

    def to_nerfstudio(self) -> dict:
        """The path as a nerfstudio ``camera_path.json`` document.

        Returns
        -------
        dict
            ``camera_path`` (one ``camera_to_world`` row-major 16-list, ``fov``, ``aspect`` per frame),
            ``render_width``, ``render_height``, ``fps``, ``seconds``, foreign fields kept, and the keys
            under ``splatview_keyframes``.
        """
        out = dict(self.extra)
        cams = []
        for i in range(self.frame_count):
            if self.cameras:
                c2w, fov, aspect = self.cameras[i]
                c2w = np.asarray(c2w, dtype=np.float64)
            else:
                cam = self.camera_at(i)
                c2w, fov, aspect = cam.camera_to_world(), cam.fov_y, self.aspect
            cams.append({"camera_to_world": [float(x) for x in c2w.reshape(-1)], "fov": float(fov),
                         "aspect": float(aspect)})
        out.update({"camera_type": out.get("camera_type", "perspective"), "render_width": self.render_width,
                    "render_height": self.render_height, "fps": self.fps, "seconds": self.seconds,
                    "camera_path": cams})
        if self.keyframes:
            out["splatview_keyframes"] = [k.to_json() for k in self.keyframes]
            if self.loop:
                out["splatview_loop"] = True
        return out


# ----------------------------------------------------------------------------- reading


class _Fields:
    """Field checks that name the file and the field."""

    def __init__(self, path):
        self.path = path

    def err(self, fld: str, msg: str) -> ValueError:
        from splatview.algorithms.core.datasets import DatasetError
        return DatasetError(f"{self.path}: {fld}: {msg}")

    def num(self, d: dict, key: str, where: str, *, default=None, lo=None, lo_open=False, hi=None, hi_open=False):
        fld = f"{where}{key}" if where else key
        if key not in d or d[key] is None:
            if default is None:
                raise self.err(fld, "missing")
            return default
        v = d[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.err(fld, f"expected a finite number, got {v!r}")
        if lo is not None and (v <= lo if lo_open else v < lo):
            raise self.err(fld, f"must be {'>' if lo_open else '>='} {lo}, got {v}")
        if hi is not None and (v >= hi if hi_open else v > hi):
            raise self.err(fld, f"must be {'<' if hi_open else '<='} {hi}, got {v}")
        return float(v)

    def vec(self, d: dict, key: str, where: str, n: int, default=None) -> np.ndarray:
        fld = f"{where}{key}"
        if key not in d or d[key] is None:
            if default is None:
                raise self.err(fld, "missing")
            return np.asarray(default, dtype=np.float64)
        v = d[key]
        if (not isinstance(v, list) or len(v) != n
                or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v)):
            raise self.err(fld, f"expected a list of {n} numbers, got {_short(v)}")
        a = np.asarray(v, dtype=np.float64)
        if not np.isfinite(a).all():
            raise self.err(fld, "non-finite value")
        return a

    def size(self, d: dict, key: str, default: int) -> int:
        if key not in d:
            return default
        v = d[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or v != int(v) or v < 1 or v > 65536:
            raise self.err(key, f"expected a positive integer, got {v!r}")
        return int(v)


def _short(v) -> str:
    s = json.dumps(v) if not isinstance(v, str) else repr(v)
    return s if len(s) < 60 else s[:57] + "..."


def camera_path_from_dict(doc, path="<camera path>") -> CameraPath:
    """A camera path from an already-loaded JSON document (nerfstudio or simple keyframe form).

    Parameters
    ----------
    doc : dict
        The document.
    path : str or Path
        Named in error messages.

    Returns
    -------
    CameraPath

    Raises
    ------
    DatasetError
        Naming the file and the field that is wrong.
    """
    F = _Fields(path)
    if not isinstance(doc, dict):
        raise F.err("top level", f"expected a JSON object, got {type(doc).__name__}")
    fps = F.num(doc, "fps", "", default=30.0, lo=0, lo_open=True)
    w = F.size(doc, "render_width", 1280)
    h = F.size(doc, "render_height", 720)
    seconds = doc.get("seconds")
    if seconds is not None:
        seconds = F.num(doc, "seconds", "", lo=0)
    loop = doc.get("loop", doc.get("splatview_loop", False))
    if not isinstance(loop, bool):
        raise F.err("loop", f"expected true or false, got {loop!r}")

    def parse_keys(lst, key):
        if not isinstance(lst, list) or not lst:
            raise F.err(key, "expected a non-empty list of keyframes")
        keys = []
        for i, k in enumerate(lst):
            where = f"{key}[{i}]."
            if not isinstance(k, dict):
                raise F.err(f"{key}[{i}]", f"expected an object, got {_short(k)}")
            pos = F.vec(k, "position", where, 3)
            look = F.vec(k, "look_at", where, 3)
            up = F.vec(k, "up", where, 3, default=(0.0, 0.0, 1.0))
            if np.linalg.norm(look - pos) == 0:
                raise F.err(f"{where}look_at", "equals the position")
            if np.linalg.norm(np.cross(look - pos, up)) < 1e-12 * max(1.0, np.linalg.norm(look - pos)):
                raise F.err(f"{where}up", "is parallel to the view direction (or zero)")
            keys.append(Keyframe(F.num(k, "t", where), pos, look, up,
                                 F.num(k, "fov", where, default=45.0, lo=0, lo_open=True, hi=180, hi_open=True)))
        ts = [k.t for k in keys]
        for i in range(1, len(ts)):
            if ts[i] <= ts[i - 1]:
                raise F.err(f"{key}[{i}].t", f"times must be strictly increasing ({ts[i - 1]} then {ts[i]})")
        return keys

    extra: dict = {}
    if "camera_path" in doc:
        cp = doc["camera_path"]
        if not isinstance(cp, list) or not cp:
            raise F.err("camera_path", "expected a non-empty list of cameras")
        cams = []
        for i, c in enumerate(cp):
            where = f"camera_path[{i}]."
            if not isinstance(c, dict):
                raise F.err(f"camera_path[{i}]", f"expected an object, got {_short(c)}")
            m = c.get("camera_to_world")
            if isinstance(m, list) and len(m) in (3, 4) and all(isinstance(r, list) for r in m):
                m = [x for r in m for x in r]  # nested rows: accept
                c = dict(c, camera_to_world=m)
            if isinstance(m, list) and len(m) == 12:
                c = dict(c, camera_to_world=list(m) + [0.0, 0.0, 0.0, 1.0])
            M = F.vec(c, "camera_to_world", where, 16).reshape(4, 4)
            R = M[:3, :3]
            if not np.allclose(M[3], [0, 0, 0, 1], atol=1e-6):
                raise F.err(f"{where}camera_to_world", f"last row must be 0 0 0 1, got {M[3].tolist()}")
            if not np.allclose(R.T @ R, np.eye(3), atol=1e-3) or np.linalg.det(R) <= 0:
                raise F.err(f"{where}camera_to_world", "rotation part is not a proper rotation (orthonormal, det +1)")
            fov = F.num(c, "fov", where, default=None if "fov" in c else 50.0, lo=0, lo_open=True, hi=180, hi_open=True)
            aspect = F.num(c, "aspect", where, default=w / h, lo=0, lo_open=True)
            cams.append((M, fov, aspect))
        for k, v in doc.items():
            if k not in ("camera_path", "fps", "seconds", "render_width", "render_height", "splatview_keyframes",
                         "splatview_loop"):
                extra[k] = v
        keys = parse_keys(doc["splatview_keyframes"], "splatview_keyframes") if "splatview_keyframes" in doc else []
        return CameraPath(keyframes=keys, fps=fps, seconds=seconds, render_width=w, render_height=h, cameras=cams,
                          loop=loop, extra=extra)
    if "keyframes" in doc:
        keys = parse_keys(doc["keyframes"], "keyframes")
        return CameraPath(keyframes=keys, fps=fps, seconds=seconds, render_width=w, render_height=h, loop=loop,
                          extra=extra)
    raise F.err("camera_path", "missing (expected a nerfstudio 'camera_path' list or a 'keyframes' list)")


def read_camera_path(path) -> CameraPath:
    """Read a nerfstudio ``camera_path.json`` or a simple keyframe JSON file.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    CameraPath

    Raises
    ------
    DatasetError
        When the file is missing, unreadable, not JSON or has a bad field.
    """
    from splatview.algorithms.core.datasets import DatasetError
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DatasetError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DatasetError(f"{path}: cannot read ({exc})") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise DatasetError(f"{path}: invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}") from None
    return camera_path_from_dict(doc, path)


def write_camera_path(path, cp: CameraPath) -> Path:
    """Write a camera path in nerfstudio form, atomically.

    Parameters
    ----------
    path : str or Path
        The JSON file.
    cp : CameraPath

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    doc = cp.to_nerfstudio()
    with atomic_write(path, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    return path


# ----------------------------------------------------------------------------- orbit


def orbit_path(bounds, frames: int = 120, elevation: float = 20.0, distance: float = 2.5, fps: float = 30.0,
               size: tuple[int, int] = (1280, 720), fov: float = 45.0, start_azimuth: float = -90.0,
               up: str = "z") -> CameraPath:
    """A turntable: ``frames`` cameras at ``distance`` bounding-sphere radii from the centre of ``bounds``,
    elevation ``elevation`` degrees, azimuth ``start_azimuth + 360 * i / frames`` (counter-clockwise about +z),
    all looking at the centre. Seamless when looped (the last frame is one step before the first).

    Parameters
    ----------
    bounds : array_like, shape (2, 3)
        The scene's bounds.
    frames : int
        Number of cameras, in [1, 1000000].
    elevation : float
        Degrees in [-90, 90].
    distance : float
        Bounding-sphere radii, > 0.
    fps : float
        Frame rate in [0.001, 1000].
    size : (int, int)
        Render width and height.
    fov : float
        Vertical field of view in degrees.
    start_azimuth : float
        Azimuth of the first camera in degrees.
    up : str
        The world axis the turntable turns about (``"y"`` for y-up data).

    Returns
    -------
    CameraPath
        With explicit per-frame cameras.
    """
    if isinstance(frames, bool) or int(frames) != frames or not 1 <= int(frames) <= 1_000_000:
        raise ValueError(f"orbit_path: frames must be an integer in [1, 1000000], got {frames!r}")
    frames = int(frames)
    if not -90.0 <= float(elevation) <= 90.0:
        raise ValueError(f"orbit_path: elevation must be in [-90, 90] degrees, got {elevation}")
    if not float(distance) > 0:
        raise ValueError(f"orbit_path: distance must be > 0 radii, got {distance}")
    if not (math.isfinite(float(fps)) and 1e-3 <= float(fps) <= 1000):
        raise ValueError(f"orbit_path: fps must be in [0.001, 1000], got {fps}")
    w, h = (int(x) for x in size)
    bounding_sphere(bounds)  # validates
    R = up_rotation(up)
    local = rotated_bounds(bounds, R.T)
    cams = []
    for i in range(frames):
        cam = Camera.from_orbit(local, start_azimuth + 360.0 * i / frames, elevation, distance, fov).rotated(R)
        cams.append((cam.camera_to_world(), float(fov), w / h))
    return CameraPath(fps=fps, seconds=frames / float(fps), render_width=w, render_height=h, cameras=cams,
                      extra={"camera_type": "perspective"})

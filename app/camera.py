"""The camera: position / target / up, perspective or orthographic, and the viewer's navigation.

numpy and pyrr (no GL): pyrr builds the look-at, perspective and orthographic matrices and the axis
rotations. Conventions:

* OpenGL: the camera looks along its -z axis, +y is up, +x right; clip space z in [-1, 1].
* Matrices are float32 4x4 numpy arrays for column-vector math (``M @ p``); upload them to GL
  transposed (or with ``transpose=True``) since GL expects column-major memory. (pyrr's own matrices
  are for row vectors: this module transposes them.)
* World up is +z (:data:`WORLD_UP`). ``camera_to_world()`` is the nerfstudio / OpenGL c2w matrix with
  columns (right, up, back, position).
* Navigation methods (:meth:`Camera.orbit`, :meth:`pan`, :meth:`zoom`, :meth:`fit`, :meth:`standard_view`)
  change the camera in place and return it.

>>> cam = Camera.default_for_bounds([[-1, -1, -1], [1, 1, 1]])
>>> p = cam.projection_matrix(1.0) @ cam.view_matrix() @ np.r_[cam.target, 1]
>>> bool(np.allclose(p[:2] / p[3], 0, atol=1e-6))
True
"""
from __future__ import annotations

import copy as _copy
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from pyrr import matrix33, matrix44

__all__ = ["Camera", "Framing", "WORLD_UP", "FRAME_FILL", "bounding_sphere", "box_corners", "frame_points",
           "look_at_rotation", "STANDARD_VIEWS", "up_rotation", "rotated_bounds"]

WORLD_UP = np.array([0.0, 0.0, 1.0])
#: default view direction angles of :meth:`Camera.default_for_bounds`
DEFAULT_AZIMUTH = -60.0
DEFAULT_ELEVATION = 25.0
#: slack around the bounding sphere of :meth:`Camera.from_orbit`'s orthographic height (1.0 = touching the frame)
FRAME_MARGIN = 1.05
#: the share of the limiting image dimension the data's projected extent takes in :meth:`Camera.fit` and
#: :meth:`Camera.default_for_bounds`
FRAME_FILL = 0.9

#: ``standard_view`` axes: the direction the camera LOOKS along (ParaView's "view direction"), and its up
STANDARD_VIEWS = {
    "+x": ((1, 0, 0), (0, 0, 1)), "-x": ((-1, 0, 0), (0, 0, 1)),
    "+y": ((0, 1, 0), (0, 0, 1)), "-y": ((0, -1, 0), (0, 0, 1)),
    "+z": ((0, 0, 1), (0, 1, 0)), "-z": ((0, 0, -1), (0, 1, 0)),
}


def _vec3(name: str, v) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    if a.shape != (3,) or not np.isfinite(a).all():
        raise ValueError(f"Camera.{name}: expected 3 finite numbers, got {v!r}")
    return a


def _normalize(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else v


def bounding_sphere(bounds) -> tuple[np.ndarray, float]:
    """The sphere through the corners of a box.

    Parameters
    ----------
    bounds : array_like, shape (2, 3)
        ``[[xmin, ymin, zmin], [xmax, ymax, zmax]]``, finite.

    Returns
    -------
    center : numpy.ndarray, shape (3,), float64
    radius : float
        Half the box diagonal; a small positive value for an empty box, so it still frames.
    """
    b = np.asarray(bounds, dtype=np.float64).reshape(2, 3)
    if not np.isfinite(b).all():
        raise ValueError(f"bounds: expected finite (2,3) bounds, got {bounds!r}")
    c = (b[0] + b[1]) / 2.0
    r = float(np.linalg.norm(b[1] - b[0])) / 2.0
    if r <= 0:
        r = max(1e-3 * float(np.abs(c).max()), 1e-3) if np.abs(c).max() > 0 else 1.0
    return c, r


def look_at_rotation(forward, up) -> np.ndarray:
    """The rotation of a camera looking along ``forward`` (pyrr's OpenGL look-at).

    Parameters
    ----------
    forward : array_like, shape (3,)
        View direction, non-zero (need not be unit length).
    up : array_like, shape (3,)
        Up hint, orthogonalized against ``forward``; when parallel to it (or zero) another axis is used.

    Returns
    -------
    numpy.ndarray, shape (3, 3), float64
        Columns (right, up', back): the camera-to-world rotation.
    """
    f = _normalize(np.asarray(forward, dtype=np.float64))
    if not np.linalg.norm(f) > 0:
        raise ValueError("Camera: view direction is zero (position equals target)")
    u = np.asarray(up, dtype=np.float64)
    if np.linalg.norm(np.cross(f, u)) < 1e-9 * max(1.0, float(np.linalg.norm(u))):
        for alt in ((0, 0, 1), (0, 1, 0), (1, 0, 0)):
            u = np.array(alt, dtype=np.float64)
            if np.linalg.norm(np.cross(f, u)) > 1e-6:
                break
    # pyrr's look-at is row-major (row vectors): its upper 3x3 holds (right, up', -forward) as columns
    return matrix44.create_look_at(np.zeros(3), f, u, dtype=np.float64)[:3, :3].copy()


def _rotation(axis, angle_rad: float) -> np.ndarray:
    """Rotation (3, 3) by ``angle_rad`` about ``axis`` (right-handed, column vectors; pyrr's is for row vectors)."""
    return matrix33.create_from_axis_rotation(np.asarray(axis, dtype=np.float64), float(angle_rad)).T


_UP = {"z": (0, 0, 1), "-z": (0, 0, -1), "y": (0, 1, 0), "-y": (0, -1, 0), "x": (1, 0, 0), "-x": (-1, 0, 0)}


def up_rotation(up: str) -> np.ndarray:
    """The rotation taking +z (the camera module's world up) to the axis ``up`` (a quarter or half turn,
    exact: its entries are 0 and ±1).

    Parameters
    ----------
    up : str
        ``"x"``, ``"-x"``, ``"y"``, ``"-y"``, ``"z"`` or ``"-z"``.

    Returns
    -------
    numpy.ndarray, shape (3, 3), float64
    """
    if up not in _UP:
        raise ValueError(f"up must be one of {', '.join(_UP)}, got {up!r}")
    u = np.array(_UP[up], float)
    z = np.array([0.0, 0.0, 1.0])
    if np.allclose(u, z):
        return np.eye(3)
    if np.allclose(u, -z):
        return np.diag([1.0, -1.0, -1.0])
    axis = np.cross(z, u)
    axis /= np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + k + k @ k          # 90° rotation (Rodrigues with sin = 1, cos = 0)


def box_corners(bounds) -> np.ndarray:
    """The eight corners of an axis-aligned box.

    Parameters
    ----------
    bounds : array_like, shape (2, 3)
        ``[[xmin, ymin, zmin], [xmax, ymax, zmax]]``.

    Returns
    -------
    numpy.ndarray, shape (8, 3), float64
        The corners, x slowest.
    """
    b = np.asarray(bounds, dtype=np.float64).reshape(2, 3)
    return np.array([[x, y, z] for x in b[:, 0] for y in b[:, 1] for z in b[:, 2]])


def rotated_bounds(bounds, R) -> np.ndarray:
    """The axis-aligned bounds of a rotated box.

    Parameters
    ----------
    bounds : array_like, shape (2, 3)
        The box.
    R : array_like, shape (3, 3)
        Rotation (column vectors: ``R @ p``).

    Returns
    -------
    numpy.ndarray, shape (2, 3), float64
        Bounds of the box's rotated corners.
    """
    corners = box_corners(bounds) @ np.asarray(R).T
    return np.stack([corners.min(axis=0), corners.max(axis=0)])


class Framing(NamedTuple):
    """Where a camera looking along a given direction stands to frame a set of points (see
    :func:`frame_points`)."""

    target: np.ndarray          #: (3,) look-at point of the perspective framing
    distance: float             #: perspective: distance from ``target`` back along the view direction
    ortho_target: np.ndarray    #: (3,) look-at point of the orthographic framing
    ortho_height: float         #: orthographic: full visible height in world units


def frame_points(points, forward, up, fov: float = 45.0, aspect: float = 1.0, fill: float = FRAME_FILL,
                 radii=None) -> Framing:
    """Framing of ``points`` seen along ``forward``: their projected extent takes ``fill`` of the limiting
    image dimension (width or height, whichever the data reaches first), centred, for a perspective camera
    with vertical field of view ``fov`` and for an orthographic one.

    Perspective: the smallest distance at which every point lies inside the frustum shrunk by ``fill``; the
    conditions ``|x_i - c| <= s (d + z_i)`` (``x`` lateral, ``z`` depth, ``s = fill * tan(half fov)``) for
    every point give the distance and the lateral centre in closed form per image axis, so the extreme
    points of the limiting axis land at exactly ``±fill`` in normalized device coordinates. Orthographic:
    the bounding rectangle of the projected points, centred.

    Parameters
    ----------
    points : array_like, shape (N, 3)
        World points, N >= 1 (for a box, its :func:`box_corners`).
    forward : array_like, shape (3,)
        View direction (need not be unit length).
    up : array_like, shape (3,)
        Up hint, orthogonalized against ``forward``.
    fov : float
        Vertical field of view in degrees, in (0, 180).
    aspect : float
        Image width / height, > 0.
    fill : float
        Share of the limiting image dimension, in (0, 1].
    radii : array_like, shape (N,), optional
        Radius of a sphere around each point that must fit too (splats, spheres).

    Returns
    -------
    Framing
        ``target`` (3,), ``distance``, ``ortho_target`` (3,), ``ortho_height``.
    """
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if not len(P) or not np.isfinite(P).all():
        raise ValueError(f"frame_points: expected finite (N, 3) points with N >= 1, got shape {P.shape}")
    if not (0.0 < float(fov) < 180.0 and float(aspect) > 0 and 0.0 < float(fill) <= 1.0):
        raise ValueError(f"frame_points: need fov in (0, 180), aspect > 0, fill in (0, 1]; got {fov}, {aspect}, {fill}")
    rad = 0.0
    if radii is not None:
        rad = np.abs(np.asarray(radii, dtype=np.float64).reshape(-1))
        if rad.shape != (len(P),) or not np.isfinite(rad).all():
            raise ValueError(f"frame_points: radii must be {len(P)} finite numbers, got shape {rad.shape}")
        rad = rad if rad.any() else 0.0
    R = look_at_rotation(forward, up)             # columns: right, up, back
    Pt = np.ascontiguousarray(P.T)                # (3, N): fast per-coordinate passes
    lo, hi = Pt.min(axis=1), Pt.max(axis=1)
    c0 = (lo + hi) / 2.0
    Pt -= c0[:, None]
    x, y, z = (R[0, k] * Pt[0] + R[1, k] * Pt[1] + R[2, k] * Pt[2] for k in range(3))
    z = -z                                        # depth beyond the plane through c0
    size = float(np.linalg.norm(hi - lo)) + 2.0 * float(np.max(rad))
    tiny = 1e-9 * max(size, float(np.abs(c0).max()), 1e-30)
    # orthographic: the projected bounding rectangle
    lo_x, hi_x, lo_y, hi_y = (x - rad).min(), (x + rad).max(), (y - rad).min(), (y + rad).max()
    half = max((hi_y - lo_y) / 2.0, (hi_x - lo_x) / 2.0 / float(aspect), tiny)
    ortho_target = c0 + R[:, 0] * (lo_x + hi_x) / 2.0 + R[:, 1] * (lo_y + hi_y) / 2.0
    # perspective: per image axis, the distance d and centre c with |v_i - c| + r_i <= s (d + z_i) for all i
    ty = float(fill) * np.tan(np.radians(float(fov)) / 2.0)
    dist, centre = [], []
    for v, s in ((x, ty * float(aspect)), (y, ty)):
        a = ((v + rad) / s - z).max()
        b = ((rad - v) / s - z).max()
        dist.append((a + b) / 2.0)
        centre.append(s * (a - b) / 2.0)
    d = max(dist[0], dist[1], float((rad - z).max()) + max(tiny, 1e-3 * size))   # every point in front
    target = c0 + R[:, 0] * centre[0] + R[:, 1] * centre[1]
    return Framing(target, float(d), ortho_target, float(2.0 * half / float(fill)))


@dataclass
class Camera:
    """A pinhole (or orthographic) camera.

    ``position``, ``target`` (look-at point) and ``up`` (a hint, orthogonalized) in world units;
    ``fov_y`` vertical field of view in degrees; ``ortho`` with ``ortho_height`` the full visible height in
    world units. ``near`` / ``far``: explicit clip distances, or None for automatic ones from
    ``scene_bounds`` (see :meth:`near_far`).
    """

    position: np.ndarray = field(default_factory=lambda: np.array([0.0, -5.0, 0.0]))
    target: np.ndarray = field(default_factory=lambda: np.zeros(3))
    up: np.ndarray = field(default_factory=lambda: WORLD_UP.copy())
    fov_y: float = 45.0
    ortho: bool = False
    ortho_height: float = 2.0
    near: float | None = None
    far: float | None = None
    scene_bounds: np.ndarray | None = None
    world_up: np.ndarray = field(default_factory=lambda: WORLD_UP.copy())   # the axis orbits turn about

    def __post_init__(self):
        self.world_up = _normalize(_vec3("world_up", self.world_up))
        self.position = _vec3("position", self.position)
        self.target = _vec3("target", self.target)
        self.up = _vec3("up", self.up)
        self.fov_y = float(self.fov_y)
        if not 0.0 < self.fov_y < 180.0:
            raise ValueError(f"Camera.fov_y: expected degrees in (0, 180), got {self.fov_y}")
        if not float(self.ortho_height) > 0:
            raise ValueError(f"Camera.ortho_height: must be > 0, got {self.ortho_height}")
        self.ortho_height = float(self.ortho_height)
        if self.scene_bounds is not None:
            self.scene_bounds = np.asarray(self.scene_bounds, dtype=np.float64).reshape(2, 3)
        if np.linalg.norm(self.position - self.target) == 0:
            raise ValueError("Camera: position equals target")

    def rotated(self, R) -> "Camera":
        """A copy with position, target, up and world up rotated about the origin (and the scene bounds'
        box too).

        Parameters
        ----------
        R : array_like, shape (3, 3)
            World rotation (column vectors).

        Returns
        -------
        Camera
            A new camera.
        """
        R = np.asarray(R, dtype=np.float64)
        cam = self.copy()
        cam.position, cam.target, cam.up = R @ self.position, R @ self.target, R @ self.up
        cam.world_up = R @ self.world_up
        cam.scene_bounds = None if self.scene_bounds is None else rotated_bounds(self.scene_bounds, R)
        return cam

    def copy(self) -> "Camera":
        """A deep copy.

        Returns
        -------
        Camera
        """
        return _copy.deepcopy(self)

    # ------------------------------------------------------------------ frames

    @property
    def forward(self) -> np.ndarray:
        """numpy.ndarray, shape (3,): the unit view direction (position toward target)."""
        return _normalize(self.target - self.position)

    @property
    def distance(self) -> float:
        """float: the distance from the position to the target."""
        return float(np.linalg.norm(self.target - self.position))

    def rotation(self) -> np.ndarray:
        """The camera-to-world rotation.

        Returns
        -------
        numpy.ndarray, shape (3, 3), float64
            Columns (right, up, back).
        """
        return look_at_rotation(self.target - self.position, self.up)

    @property
    def right(self) -> np.ndarray:
        """numpy.ndarray, shape (3,): the view's unit right vector."""
        return self.rotation()[:, 0]

    @property
    def true_up(self) -> np.ndarray:
        """numpy.ndarray, shape (3,): the orthogonalized up vector actually used."""
        return self.rotation()[:, 1]

    def camera_to_world(self) -> np.ndarray:
        """The camera-to-world matrix (OpenGL / nerfstudio c2w).

        Returns
        -------
        numpy.ndarray, shape (4, 4), float64
            Columns right, up, back, position.
        """
        m = np.eye(4)
        m[:3, :3] = self.rotation()
        m[:3, 3] = self.position
        return m

    def _ortho_backoff(self) -> float:
        """Orthographic views only: how far the view's origin moves back along the view axis so that the
        whole scene lies in front of the near plane (in ortho the distance is a zoom, never a cut)."""
        if not self.ortho or self.scene_bounds is None or self.near is not None:
            return 0.0
        c, r = bounding_sphere(self.scene_bounds)
        depth = float(np.dot(c - self.position, self.forward))
        return max(0.0, 1.02 * r - depth + 1e-3 * max(r, 1e-9))

    def view_matrix(self, dtype=np.float32) -> np.ndarray:
        """The world-to-camera matrix (``v_cam = V @ p``); orthographic views move its origin back so that
        the whole scene lies in front of the near plane.

        Parameters
        ----------
        dtype : numpy dtype
            Of the result.

        Returns
        -------
        numpy.ndarray, shape (4, 4)
        """
        R = self.rotation()
        eye = self.position - self._ortho_backoff() * self.forward
        return matrix44.create_look_at(eye, eye - R[:, 2], R[:, 1], dtype=np.float64).T.astype(dtype)

    def near_far(self) -> tuple[float, float]:
        """Clip distances: explicit ones, else from ``scene_bounds`` (the bounding sphere's extent along the
        view axis, with slack), else from the target distance. Orthographic views measure them from the
        view origin of :meth:`view_matrix`, moved back when the camera sits inside the scene.

        Returns
        -------
        near, far : float
            ``0 < near < far``.
        """
        d = self.distance
        if self.scene_bounds is not None:
            c, r = bounding_sphere(self.scene_bounds)
            depth = float(np.dot(c - self.position, self.forward)) + self._ortho_backoff()
            far = depth + 1.01 * r
            near = depth - 1.01 * r
            far = max(far, 1e-3 * r)
            near = max(near, far * 1e-4)
        else:
            near, far = d * 1e-3, d * 1e3
        if self.near is not None:
            near = float(self.near)
        if self.far is not None:
            far = float(self.far)
        if not 0 < near < far:
            raise ValueError(f"Camera: invalid clip range near={near}, far={far}")
        return near, far

    def projection_matrix(self, aspect: float, dtype=np.float32) -> np.ndarray:
        """The camera-to-clip matrix (OpenGL, clip z in [-1, 1]), perspective or orthographic.

        Parameters
        ----------
        aspect : float
            Width / height, > 0.
        dtype : numpy dtype
            Of the result.

        Returns
        -------
        numpy.ndarray, shape (4, 4)
        """
        aspect = float(aspect)
        if not aspect > 0:
            raise ValueError(f"Camera.projection_matrix: aspect must be > 0, got {aspect}")
        n, f = self.near_far()
        if self.ortho:
            h = self.ortho_height / 2.0
            w = h * aspect
            m = matrix44.create_orthogonal_projection(-w, w, -h, h, n, f, dtype=np.float64)
        else:
            m = matrix44.create_perspective_projection(self.fov_y, aspect, n, f, dtype=np.float64)
        return m.T.astype(dtype)          # pyrr's matrices are for row vectors

    def view_projection(self, aspect: float) -> np.ndarray:
        """Projection times view, computed in float64.

        Parameters
        ----------
        aspect : float
            Width / height.

        Returns
        -------
        numpy.ndarray, shape (4, 4), float32
        """
        return (self.projection_matrix(aspect, np.float64) @ self.view_matrix(np.float64)).astype(np.float32)

    def project(self, points, aspect: float) -> np.ndarray:
        """World points to normalized device coordinates (float64 math).

        Parameters
        ----------
        points : array_like, shape (K, 3) or (3,)
            World points.
        aspect : float
            Width / height.

        Returns
        -------
        numpy.ndarray, shape (K, 3), float64
            x, y in [-1, 1] inside the view; z in [-1, 1] between the near and far planes.
        """
        p = np.atleast_2d(np.asarray(points, dtype=np.float64))
        M = self.projection_matrix(aspect, np.float64) @ self.view_matrix(np.float64)
        h = np.c_[p, np.ones(len(p))] @ M.T
        return h[:, :3] / h[:, 3:4]

    def world_per_pixel(self, viewport_height_px: float) -> float:
        """World units per pixel in the plane through the target (for pan).

        Parameters
        ----------
        viewport_height_px : float
            The view's height in pixels.

        Returns
        -------
        float
        """
        if self.ortho:
            return self.ortho_height / float(viewport_height_px)
        return 2.0 * self.distance * np.tan(np.radians(self.fov_y) / 2.0) / float(viewport_height_px)

    # ------------------------------------------------------------------ constructors

    @classmethod
    def from_orbit(cls, bounds, az_deg: float, el_deg: float, dist_radii: float = 2.5, fov: float = 45.0,
                   **kw) -> "Camera":
        """A camera looking at the centre of ``bounds`` from a direction on its bounding sphere. The up vector
        is the elevation tangent, so it is well defined at the poles. (``--camera AZ,EL,DIST``.)

        Parameters
        ----------
        bounds : array_like, shape (2, 3)
            The scene's bounds.
        az_deg : float
            Azimuth in degrees, counter-clockwise from +x about +z.
        el_deg : float
            Elevation in degrees above the xy plane.
        dist_radii : float
            Distance from the centre in bounding-sphere radii, > 0.
        fov : float
            Vertical field of view in degrees.
        **kw
            Other :class:`Camera` fields (``ortho``, ``ortho_height``, ``near``, ...).

        Returns
        -------
        Camera
        """
        c, r = bounding_sphere(bounds)
        if not float(dist_radii) > 0:
            raise ValueError(f"dist_radii: must be > 0, got {dist_radii}")
        az, el = np.radians(float(az_deg)), np.radians(float(el_deg))
        d = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        up = np.array([-np.sin(el) * np.cos(az), -np.sin(el) * np.sin(az), np.cos(el)])
        dist = float(dist_radii) * r
        return cls(position=c + dist * d, target=c, up=up, fov_y=fov,
                   ortho_height=kw.pop("ortho_height", 2.0 * r * FRAME_MARGIN), scene_bounds=np.asarray(bounds, float),
                   **kw)

    @staticmethod
    def fit_distance_radii(fov: float = 45.0, aspect: float = 1.0, margin: float = FRAME_MARGIN) -> float:
        """The distance at which a sphere fits both the vertical and the horizontal field of view.

        Parameters
        ----------
        fov : float
            Vertical field of view in degrees.
        aspect : float
            Width / height.
        margin : float
            Slack factor (1: the sphere touches the frame).

        Returns
        -------
        float
            In sphere radii.
        """
        half_y = np.radians(float(fov)) / 2.0
        half_x = np.arctan(float(aspect) * np.tan(half_y))
        return float(margin / np.sin(min(half_y, half_x)))

    @classmethod
    def default_for_bounds(cls, bounds, fov: float = 45.0, aspect: float = 1.0, up: str = "z", points=None,
                           radii=None, ortho: bool = False) -> "Camera":
        """The default framing: a fixed oblique view direction (azimuth -60°, elevation 25° about the world
        axis ``up``) and the view fitted to the data by :meth:`fit` (its projected extent takes
        :data:`FRAME_FILL` of the limiting image dimension). Depends only on its arguments.

        Parameters
        ----------
        bounds : array_like, shape (2, 3)
            The scene's bounds (the automatic near/far planes and the framing when ``points`` is None).
        fov : float
            Vertical field of view in degrees.
        aspect : float
            Image width / height.
        up : str
            World axis shown upward: ``"x"``, ``"-x"``, ``"y"``, ``"-y"``, ``"z"`` or ``"-z"``.
        points : array_like, shape (N, 3), optional
            The data's points to frame (tighter than the bounds' corners); None: the box corners.
        radii : array_like, shape (N,), optional
            Radius around each of ``points`` that must fit too.
        ortho : bool
            Orthographic camera (framed for the orthographic projection).

        Returns
        -------
        Camera
            A new camera.
        """
        R = up_rotation(up)
        az, el = np.radians(DEFAULT_AZIMUTH), np.radians(DEFAULT_ELEVATION)
        back = R @ np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        cam_up = R @ np.array([-np.sin(el) * np.cos(az), -np.sin(el) * np.sin(az), np.cos(el)])
        c, r = bounding_sphere(bounds)
        cam = cls(position=c + back * r, target=c, up=cam_up, fov_y=fov, ortho=ortho, world_up=R @ WORLD_UP)
        return cam.fit(bounds, aspect, points=points, radii=radii)

    @classmethod
    def from_camera_to_world(cls, c2w, fov: float = 45.0, focus_distance: float = 1.0, **kw) -> "Camera":
        """A camera from an OpenGL camera-to-world matrix; the up vector is the matrix's y column (roll kept).

        Parameters
        ----------
        c2w : array_like, shape (4, 4) or (3, 4)
            Columns right, up, back, position.
        fov : float
            Vertical field of view in degrees.
        focus_distance : float
            Distance of the target along the view axis.
        **kw
            Other :class:`Camera` fields.

        Returns
        -------
        Camera
        """
        m = np.asarray(c2w, dtype=np.float64)
        if m.shape not in ((4, 4), (3, 4)) or not np.isfinite(m).all():
            raise ValueError(f"camera_to_world: expected a finite 4x4 or 3x4 matrix, got shape {m.shape}")
        R = m[:3, :3]
        if abs(np.linalg.det(R)) < 1e-9:
            raise ValueError("camera_to_world: rotation part is singular")
        pos = m[:3, 3]
        fwd = -_normalize(R[:, 2])
        return cls(position=pos, target=pos + float(focus_distance) * fwd, up=_normalize(R[:, 1]), fov_y=fov, **kw)

    # ------------------------------------------------------------------ navigation (in place)

    def orbit(self, dx_deg: float, dy_deg: float) -> "Camera":
        """Turntable orbit around the target, stopping 0.5° short of the poles; the distance is kept.

        Parameters
        ----------
        dx_deg : float
            Degrees about the world up axis (positive: counter-clockwise seen from above).
        dy_deg : float
            Degrees of elevation (positive: up).

        Returns
        -------
        Camera
            This camera, changed in place.
        """
        off = self.position - self.target
        up = self.true_up
        if dx_deg:
            Rz = _rotation(self.world_up, np.radians(dx_deg))
            off, up = Rz @ off, Rz @ up
        if dy_deg:
            dist = np.linalg.norm(off)
            cur = np.degrees(np.arccos(np.clip(np.dot(off / dist, self.world_up), -1, 1)))  # polar angle
            new = np.clip(cur - dy_deg, min(cur, 0.5), max(cur, 179.5))
            step = cur - new
            if step:
                right = np.cross(-off, up)
                R = _rotation(right, -np.radians(step))
                off, up = R @ off, R @ up
        self.position = self.target + off
        self.up = up
        return self

    def arcball(self, p0, p1) -> "Camera":
        """Arcball (Shoemake) rotation around the target for a drag from ``p0`` to ``p1``, both in
        normalized viewport coordinates (x right, y up, [-1, 1] across the shorter side). The scene turns
        with the cursor; distance to the target is kept. Points outside the ball map onto its rim.

        Parameters
        ----------
        p0, p1 : (float, float)
            Drag start and end.

        Returns
        -------
        Camera
            This camera, changed in place.
        """
        def on_ball(p):
            x, y = float(p[0]), float(p[1])
            d = x * x + y * y
            return np.array([x, y, np.sqrt(1.0 - d)]) if d <= 1.0 else np.array([x, y, 0.0]) / np.sqrt(d)
        a, b = on_ball(p0), on_ball(p1)
        axis = np.cross(a, b)
        if np.linalg.norm(axis) < 1e-12:
            return self
        angle = float(np.arctan2(np.linalg.norm(axis), np.dot(a, b)))
        R = _rotation(self.rotation() @ axis, -angle)    # the camera turns opposite to the scene
        up = self.true_up
        self.position = self.target + R @ (self.position - self.target)
        self.up = R @ up
        return self

    def pan(self, dx: float, dy: float) -> "Camera":
        """Move position and target in the view plane (see :meth:`world_per_pixel`).

        Parameters
        ----------
        dx, dy : float
            World units along the view's right and up.

        Returns
        -------
        Camera
            This camera, changed in place.
        """
        R = self.rotation()
        delta = float(dx) * R[:, 0] + float(dy) * R[:, 1]
        self.position = self.position + delta
        self.target = self.target + delta
        return self

    def zoom(self, factor: float, toward=None) -> "Camera":
        """Zoom in by ``factor`` (> 1 closer, < 1 away). Without ``toward`` the camera moves toward the target;
        with a world point ``toward`` (e.g. the point under the cursor) the view is scaled about that point,
        so it stays at the same place on screen. Orthographic cameras also scale ``ortho_height``.

        Parameters
        ----------
        factor : float
            Zoom factor, > 0.
        toward : array_like, shape (3,), optional
            World point to zoom about.

        Returns
        -------
        Camera
            This camera, changed in place.
        """
        f = float(factor)
        if not (np.isfinite(f) and f > 0):
            raise ValueError(f"zoom: factor must be > 0, got {factor}")
        p = self.target if toward is None else _vec3("zoom.toward", toward)
        self.position = p + (self.position - p) / f
        self.target = p + (self.target - p) / f
        if self.ortho:
            self.ortho_height /= f
        return self

    def fit(self, bounds, aspect: float = 1.0, points=None, radii=None, fill: float = FRAME_FILL) -> "Camera":
        """Keep the view direction and frame the data: its projected extent takes ``fill`` of the limiting image
        dimension, centred (:func:`frame_points`), for this camera's projection. Also sets ``ortho_height``
        (for perspective cameras: the orthographic framing's) and ``scene_bounds``.

        Parameters
        ----------
        bounds : array_like, shape (2, 3)
            The scene's bounds; framed by its eight corners when ``points`` is None.
        aspect : float
            Image width / height.
        points : array_like, shape (N, 3), optional
            The data's points to frame instead of the box corners (N >= 1).
        radii : array_like, shape (N,), optional
            Radius around each of ``points`` that must fit too.
        fill : float
            Share of the limiting image dimension, in (0, 1].

        Returns
        -------
        Camera
            This camera, changed in place.
        """
        b = np.asarray(bounds, dtype=np.float64).reshape(2, 3)
        bounding_sphere(b)                                    # validates
        fwd, up = self.forward, self.true_up
        fr = None
        if points is not None and len(np.asarray(points).reshape(-1, 3)):
            fr = frame_points(points, fwd, up, self.fov_y, aspect, fill, radii)
            if fr.ortho_height * fill <= 1e-6 * bounding_sphere(b)[1]:   # all points in one spot: the box
                fr = None
        if fr is None:
            fr = frame_points(box_corners(b), fwd, up, self.fov_y, aspect, fill)
        self.target = fr.ortho_target if self.ortho else fr.target
        self.position = self.target - fwd * fr.distance
        self.ortho_height = fr.ortho_height
        self.scene_bounds = b
        return self

    def standard_view(self, axis: str, bounds=None, aspect: float = 1.0) -> "Camera":
        """Look along ``axis`` ('+x', '-x', '+y', '-y', '+z', '-z'; the view direction, as in ParaView),
        keeping the target and distance (or fitting ``bounds`` when given). Up is the world up axis, or for
        views along it +y (z up) / -z (other up axes).

        Parameters
        ----------
        axis : str
            The view direction.
        bounds : array_like, shape (2, 3), optional
            Frame this box (see :meth:`fit`).
        aspect : float
            Width / height (with ``bounds``).

        Returns
        -------
        Camera
            This camera, changed in place.
        """
        if axis not in STANDARD_VIEWS:
            raise ValueError(f"standard_view: axis must be one of {', '.join(STANDARD_VIEWS)}, got {axis!r}")
        d, up = (np.asarray(x, dtype=np.float64) for x in STANDARD_VIEWS[axis])
        if not np.allclose(self.world_up, WORLD_UP):
            up = self.world_up.copy()
            if abs(np.dot(up, d)) > 0.99:
                up = np.array([0.0, 0.0, -1.0]) if abs(d[2]) < 0.99 else np.array([0.0, 1.0, 0.0])
        dist = self.distance
        self.position = self.target - d * dist
        self.up = up
        if bounds is not None:
            self.fit(bounds, aspect)
        return self

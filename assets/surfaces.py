"""Analytic surfaces as point clouds (sampled from their parametrization) and as triangle meshes.

Every ``*_cloud`` generator draws ``n`` points area-uniformly on the exact surface with the exact analytic
normal, then optionally

* ``nonuniform = a >= 0``: the density becomes proportional to ``1 + a * h`` where
  ``h = (z - zmin) / (zmax - zmin)`` in [0, 1] over the shape's z extent (before ``center`` is added), so
  the top is ``1 + a`` times denser than the bottom (done by rejection, still exact);
* ``noise``: Gaussian offset along the normal, std = ``noise`` x bounding-box diagonal;
* ``outliers``: that fraction of the points replaced by uniform points in the bounding box enlarged by 10 %
  of its diagonal, with random normals (marked in ``point_data["outlier"]``).

Noise and outliers are the same as :func:`splatview.algorithms.points.sampling.sample_surface`. Clouds carry the
surface parameters as point attributes (e.g. ``"u"``, ``"v"``) for colouring.

Meshes: :func:`sphere_mesh` (icosphere), :func:`torus_mesh`, :func:`box_mesh` (24 vertices, sharp edges),
all wound counter-clockwise seen from outside (outward face normals).
"""
from __future__ import annotations

import numpy as np

from splatview.algorithms.core.datasets import DatasetError, PointCloud, TriangleMesh
from splatview.algorithms.core.validate import count, nonnegative_number, positive_number
from splatview.algorithms.points.sampling import add_noise_and_outliers, check_fractions, rejection_sample

__all__ = ["sphere_cloud", "torus_cloud", "knot_cloud", "box_cloud", "sphere_mesh", "torus_mesh", "box_mesh",
           "trefoil", "trefoil_frame", "crossing_planes_cloud"]

TAU = 2.0 * np.pi


def _center(center) -> np.ndarray:
    c = np.asarray(center, dtype=np.float64)
    if c.ndim == 0:
        c = np.full(3, float(c))
    if c.shape != (3,) or not np.isfinite(c).all():
        raise DatasetError(f"center: expected a number or 3 finite numbers, got {center!r}")
    return c


def _height_factor(z, zmin, zmax, a):
    """Acceptance probability (1 + a h) / (1 + a) for the z-based density."""
    if a == 0:
        return np.ones_like(z)
    h = np.clip((z - zmin) / (zmax - zmin), 0.0, 1.0)
    return (1.0 + a * h) / (1.0 + a)


def _finish(rng, pos, nrm, center, noise, outliers, bounds, point_data) -> PointCloud:
    """Shift to ``center``, add noise/outliers, build the cloud."""
    pos = pos + center
    b = np.asarray(bounds, dtype=np.float64) + center
    mask = None
    if noise > 0 or outliers > 0:
        pos, nrm, mask = add_noise_and_outliers(rng, pos, nrm, noise, outliers, b)
    pd = dict(point_data)
    if outliers > 0:
        pd["outlier"] = mask.astype(np.uint8)
    return PointCloud(pos, normals=nrm, point_data={k: np.asarray(v, np.float32) if np.asarray(v).dtype.kind == "f"
                                                     else v for k, v in pd.items()})


def _prep(n, seed, noise, outliers, nonuniform, center):
    n = count(n)
    noise, outliers = check_fractions(noise, outliers)
    a = nonnegative_number("nonuniform", nonuniform)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    return n, noise, outliers, a, rng, _center(center)


# ----------------------------------------------------------------------------- sphere


def sphere_cloud(n: int, radius: float = 1.0, center=0.0, seed=0, noise: float = 0.0, outliers: float = 0.0,
                 nonuniform: float = 0.0) -> PointCloud:
    """Points on the sphere ``|p - center| = radius`` (normalized Gaussian vectors: exactly uniform),
    normals pointing outward. Attributes ``"u"`` (longitude, radians in [-pi, pi]), ``"v"`` (latitude).
    Parameters
    ----------
    n : int
        Number of points, in [1, ``MAX_COUNT``] of :mod:`splatview.algorithms.core.validate`.
    radius : float
        Sphere radius (> 0).
    center : float or array_like, shape (3,)
        Added to every point (a number: the same on each axis).
    seed : int, None or numpy.random.Generator
        Seed of the generator, or the generator itself.
    noise : float
        Std of the Gaussian offset along the normal, as a fraction of the bounding-box diagonal (>= 0).
    outliers : float
        Fraction of points replaced by uniform outliers, in [0, 1).
    nonuniform : float
        Density factor ``a >= 0`` (see the module docstring); 0 is uniform.

    Returns
    -------
    PointCloud
        n points (float32) with unit normals (N, 3) float32; point attributes ``"u"``, ``"v"`` (N,) float32, plus
        ``"outlier"`` (N,) uint8 when ``outliers > 0``.

    Raises
    ------
    DatasetError
        For an argument out of its range.
    """
    n, noise, outliers, a, rng, c = _prep(n, seed, noise, outliers, nonuniform, center)
    r = positive_number("radius", radius)

    def propose(m):
        g = rng.standard_normal((m, 3))
        ln = np.linalg.norm(g, axis=1)
        ok = ln > 1e-12
        g, ln = g[ok], ln[ok]
        return (g / ln[:, None],)

    (d,) = rejection_sample(rng, n, propose, lambda d: _height_factor(d[:, 2], -1.0, 1.0, a))
    pd = {"u": np.arctan2(d[:, 1], d[:, 0]), "v": np.arcsin(np.clip(d[:, 2], -1, 1))}
    return _finish(rng, r * d, d, c, noise, outliers, [[-r] * 3, [r] * 3], pd)


# ----------------------------------------------------------------------------- torus


def _check_torus(R, r):
    R = positive_number("major_radius", R)
    r = positive_number("minor_radius", r)
    if r >= R:
        raise DatasetError(f"minor_radius: must be smaller than major_radius ({R}), got {r}")
    return R, r


def torus_cloud(n: int, major_radius: float = 1.0, minor_radius: float = 0.35, center=0.0, seed=0,
                noise: float = 0.0, outliers: float = 0.0, nonuniform: float = 0.0) -> PointCloud:
    """Points on the torus around the z axis,
    ``p(u, v) = ((R + r cos v) cos u, (R + r cos v) sin u, r sin v)``, area-uniform: ``u`` uniform and ``v``
    accepted with probability ``(R + r cos v) / (R + r)`` (the area element is ``r (R + r cos v) du dv``).
    Normal ``(cos v cos u, cos v sin u, sin v)``. Attributes ``"u"``, ``"v"`` (radians in [0, 2 pi)).
    Parameters
    ----------
    n : int
        Number of points, in [1, ``MAX_COUNT``] of :mod:`splatview.algorithms.core.validate`.
    major_radius : float
        R, distance of the tube's center line from the z axis (> 0).
    minor_radius : float
        r, tube radius (0 < r < R).
    center : float or array_like, shape (3,)
        Added to every point (a number: the same on each axis).
    seed : int, None or numpy.random.Generator
        Seed of the generator, or the generator itself.
    noise : float
        Std of the Gaussian offset along the normal, as a fraction of the bounding-box diagonal (>= 0).
    outliers : float
        Fraction of points replaced by uniform outliers, in [0, 1).
    nonuniform : float
        Density factor ``a >= 0`` (see the module docstring); 0 is uniform.

    Returns
    -------
    PointCloud
        n points (float32) with unit normals (N, 3) float32; point attributes ``"u"``, ``"v"`` (N,) float32, plus
        ``"outlier"`` (N,) uint8 when ``outliers > 0``.

    Raises
    ------
    DatasetError
        For an argument out of its range.
    """
    n, noise, outliers, a, rng, c = _prep(n, seed, noise, outliers, nonuniform, center)
    R, r = _check_torus(major_radius, minor_radius)

    def propose(m):
        return rng.random(m) * TAU, rng.random(m) * TAU

    def accept(u, v):
        return (R + r * np.cos(v)) / (R + r) * _height_factor(r * np.sin(v), -r, r, a)

    u, v = rejection_sample(rng, n, propose, accept)
    cu, su, cv, sv = np.cos(u), np.sin(u), np.cos(v), np.sin(v)
    pos = np.stack([(R + r * cv) * cu, (R + r * cv) * su, r * sv], axis=1)
    nrm = np.stack([cv * cu, cv * su, sv], axis=1)
    return _finish(rng, pos, nrm, c, noise, outliers, [[-R - r, -R - r, -r], [R + r, R + r, r]], {"u": u, "v": v})


# ----------------------------------------------------------------------------- trefoil knot tube


def trefoil(t: np.ndarray, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The trefoil curve ``c(t) = (sin t + 2 sin 2t, cos t - 2 cos 2t, -sin 3t) * scale`` and its first two
    derivatives, each (len(t), 3) float64.

    Parameters
    ----------
    t : array_like, shape (M,)
        Curve parameters (period 2 pi).
    scale : float

    Returns
    -------
    c, dc, d2c : ndarray, each shape (M, 3), float64
        Points, first and second derivatives with respect to ``t``.
    """
    t = np.asarray(t, dtype=np.float64)
    c = np.stack([np.sin(t) + 2 * np.sin(2 * t), np.cos(t) - 2 * np.cos(2 * t), -np.sin(3 * t)], axis=-1)
    d1 = np.stack([np.cos(t) + 4 * np.cos(2 * t), -np.sin(t) + 4 * np.sin(2 * t), -3 * np.cos(3 * t)], axis=-1)
    d2 = np.stack([-np.sin(t) - 8 * np.sin(2 * t), -np.cos(t) + 8 * np.cos(2 * t), 9 * np.sin(3 * t)], axis=-1)
    return c * scale, d1 * scale, d2 * scale


def trefoil_frame(t: np.ndarray, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Frenet frame (T, N, B) of the trefoil (its curvature never vanishes: kappa >= 0.2 / scale).

    Parameters
    ----------
    t : array_like, shape (M,)
        Curve parameters.
    scale : float

    Returns
    -------
    T, N, B : ndarray, each shape (M, 3), float64
        Unit tangent, principal normal and binormal ``T x N``.
    """
    _, d1, d2 = trefoil(t, scale)
    T = d1 / np.linalg.norm(d1, axis=-1, keepdims=True)
    Np = d2 - (d2 * T).sum(axis=-1, keepdims=True) * T
    N = Np / np.linalg.norm(Np, axis=-1, keepdims=True)
    return T, N, np.cross(T, N)


# max curvature of the unit trefoil is ~0.777 (radius of curvature ~1.287); strands stay > 1.0 apart
_KNOT_MAX_TUBE = 0.5


def knot_cloud(n: int, scale: float = 1.0, tube_radius: float = 0.35, center=0.0, seed=0, noise: float = 0.0,
               outliers: float = 0.0, nonuniform: float = 0.0) -> PointCloud:
    """Points on a tube of radius ``tube_radius`` around the trefoil knot :func:`trefoil` (``scale`` times the
    unit curve, extent about +-3 scale in x, y and +-scale in z). The surface is
    ``p(t, th) = c(t) + rho (cos th N(t) + sin th B(t))`` with the Frenet frame (T, N, B); the exact normal is
    ``cos th N + sin th B``. Area-uniform by rejection on the area element
    ``rho |c'| (1 - rho kappa cos th)``. Attributes ``"t"`` (curve parameter) and ``"theta"``.
    Parameters
    ----------
    n : int
        Number of points, in [1, ``MAX_COUNT``] of :mod:`splatview.algorithms.core.validate`.
    scale : float
        Size of the curve (> 0).
    tube_radius : float
        rho, in (0, 0.5 * scale] (larger tubes would intersect themselves).
    center : float or array_like, shape (3,)
        Added to every point (a number: the same on each axis).
    seed : int, None or numpy.random.Generator
        Seed of the generator, or the generator itself.
    noise : float
        Std of the Gaussian offset along the normal, as a fraction of the bounding-box diagonal (>= 0).
    outliers : float
        Fraction of points replaced by uniform outliers, in [0, 1).
    nonuniform : float
        Density factor ``a >= 0`` (see the module docstring); 0 is uniform.

    Returns
    -------
    PointCloud
        n points (float32) with unit normals (N, 3) float32; point attributes ``"t"``, ``"theta"`` (N,) float32, plus
        ``"outlier"`` (N,) uint8 when ``outliers > 0``.

    Raises
    ------
    DatasetError
        For an argument out of its range.
    """
    n, noise, outliers, a, rng, c0 = _prep(n, seed, noise, outliers, nonuniform, center)
    s = positive_number("scale", scale)
    rho = positive_number("tube_radius", tube_radius)
    if rho > _KNOT_MAX_TUBE * s:
        raise DatasetError(f"tube_radius: must be <= {_KNOT_MAX_TUBE} * scale = {_KNOT_MAX_TUBE * s} "
                           f"(else the tube self-intersects), got {rho}")
    # bound of the area element over a dense grid (smooth, so a 2 % margin is ample)
    tg = np.linspace(0, TAU, 4096, endpoint=False)
    _, d1g, d2g = trefoil(tg, s)
    sg = np.linalg.norm(d1g, axis=1)
    kg = np.linalg.norm(np.cross(d1g, d2g), axis=1) / sg**3
    amax = 1.02 * float((sg * (1 + rho * kg)).max())
    zmin, zmax = -s - rho, s + rho

    def surface(t, th):
        cc, d1, d2 = trefoil(t, s)
        _, N, B = trefoil_frame(t, s)
        nrm = np.cos(th)[:, None] * N + np.sin(th)[:, None] * B
        return cc + rho * nrm, nrm, d1, d2

    def propose(m):
        return rng.random(m) * TAU, rng.random(m) * TAU

    def accept(t, th):
        p, nrm, d1, d2 = surface(t, th)
        sp = np.linalg.norm(d1, axis=1)
        # dA = rho * (|c'| - rho (n . c'') / |c'|) dt dth
        area = sp - rho * (nrm * d2).sum(axis=1) / sp
        return area / amax * _height_factor(p[:, 2], zmin, zmax, a)

    t, th = rejection_sample(rng, n, propose, accept)
    pos, nrm, _, _ = surface(t, th)
    half = 3.0 * s + rho
    return _finish(rng, pos, nrm, c0, noise, outliers, [[-half, -half, zmin], [half, half, zmax]],
                   {"t": t, "theta": th})


# ----------------------------------------------------------------------------- box


def _size3(size) -> np.ndarray:
    s = np.asarray(size, dtype=np.float64)
    if s.ndim == 0:
        s = np.full(3, float(s))
    if s.shape != (3,) or not np.isfinite(s).all() or (s <= 0).any():
        raise DatasetError(f"size: expected a positive number or 3 positive edge lengths, got {size!r}")
    return s


def box_cloud(n: int, size=(2.0, 2.0, 2.0), center=0.0, seed=0, noise: float = 0.0, outliers: float = 0.0,
              nonuniform: float = 0.0) -> PointCloud:
    """Points on the surface of an axis-aligned box with edge lengths ``size`` (sharp edges): a face is
    chosen by area, the point is uniform on it, the normal is the face's outward axis direction.
    Attribute ``"face"``: 0..5 for -x, +x, -y, +y, -z, +z.
    Parameters
    ----------
    n : int
        Number of points, in [1, ``MAX_COUNT``] of :mod:`splatview.algorithms.core.validate`.
    size : float or array_like, shape (3,)
        Edge lengths (> 0; a number: a cube).
    center : float or array_like, shape (3,)
        Added to every point (a number: the same on each axis).
    seed : int, None or numpy.random.Generator
        Seed of the generator, or the generator itself.
    noise : float
        Std of the Gaussian offset along the normal, as a fraction of the bounding-box diagonal (>= 0).
    outliers : float
        Fraction of points replaced by uniform outliers, in [0, 1).
    nonuniform : float
        Density factor ``a >= 0`` (see the module docstring); 0 is uniform.

    Returns
    -------
    PointCloud
        n points (float32) with unit normals (N, 3) float32; point attributes ``"face"`` (N,) int32, plus
        ``"outlier"`` (N,) uint8 when ``outliers > 0``.

    Raises
    ------
    DatasetError
        For an argument out of its range.
    """
    n, noise, outliers, a, rng, c = _prep(n, seed, noise, outliers, nonuniform, center)
    h = _size3(size) / 2.0
    area = np.array([h[1] * h[2], h[1] * h[2], h[0] * h[2], h[0] * h[2], h[0] * h[1], h[0] * h[1]])
    cdf = np.cumsum(area) / area.sum()

    def propose(m):
        face = np.minimum(np.searchsorted(cdf, rng.random(m), side="right"), 5)
        p = (rng.random((m, 3)) * 2 - 1) * h
        axis = face // 2
        sign = np.where(face % 2 == 1, 1.0, -1.0)
        p[np.arange(m), axis] = sign * h[axis]
        return face, p

    face, pos = rejection_sample(rng, n, propose, lambda f, p: _height_factor(p[:, 2], -h[2], h[2], a))
    nrm = np.zeros((n, 3))
    nrm[np.arange(n), face // 2] = np.where(face % 2 == 1, 1.0, -1.0)
    return _finish(rng, pos, nrm, c, noise, outliers, [-h, h], {"face": face.astype(np.int32)})


# ----------------------------------------------------------------------------- meshes


def sphere_mesh(subdiv: int = 3, radius: float = 1.0, center=0.0) -> TriangleMesh:
    """Icosphere: an icosahedron subdivided ``subdiv`` times (20 * 4**subdiv faces), vertices projected onto
    the sphere; vertex normals are the exact radial directions.

    Parameters
    ----------
    subdiv : int
        Subdivisions, in [0, 8].
    radius : float
        > 0.
    center : float or array_like, shape (3,)
        Added to every vertex (a number: the same on each axis).

    Returns
    -------
    TriangleMesh
        ``20 * 4**subdiv`` faces, ``10 * 4**subdiv + 2`` vertices, with unit vertex normals.

    Raises
    ------
    DatasetError
        For ``subdiv`` not an integer in [0, 8], a radius <= 0 or a bad ``center``.
    """
    if isinstance(subdiv, bool) or not isinstance(subdiv, (int, np.integer)) or not 0 <= subdiv <= 8:
        raise DatasetError(f"subdiv: expected an integer in [0, 8], got {subdiv!r}")
    r = positive_number("radius", radius)
    c = _center(center)
    p = (1 + 5**0.5) / 2
    v = np.array([[-1, p, 0], [1, p, 0], [-1, -p, 0], [1, -p, 0], [0, -1, p], [0, 1, p], [0, -1, -p], [0, 1, -p],
                  [p, 0, -1], [p, 0, 1], [-p, 0, -1], [-p, 0, 1]], dtype=np.float64)
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
                  [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5],
                  [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]], dtype=np.int64)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    for _ in range(int(subdiv)):
        edges = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        key = np.sort(edges, axis=1)
        uniq, inv = np.unique(key, axis=0, return_inverse=True)
        inv = inv.reshape(-1)
        mid = v[uniq[:, 0]] + v[uniq[:, 1]]
        mid /= np.linalg.norm(mid, axis=1, keepdims=True)
        base = len(v)
        v = np.concatenate([v, mid])
        m = len(f)
        a, b, cc = inv[:m] + base, inv[m:2 * m] + base, inv[2 * m:] + base  # midpoints of 01, 12, 20
        f = np.concatenate([np.stack([f[:, 0], a, cc], 1), np.stack([f[:, 1], b, a], 1),
                            np.stack([f[:, 2], cc, b], 1), np.stack([a, b, cc], 1)])
    return TriangleMesh(v * r + c, f, normals=v)


def torus_mesh(major_radius: float = 1.0, minor_radius: float = 0.35, nu: int = 64, nv: int = 32,
               center=0.0) -> TriangleMesh:
    """Torus around the z axis on an ``nu x nv`` grid of (u, v) (see :func:`torus_cloud`), exact vertex
    normals, outward winding.

    Parameters
    ----------
    major_radius : float
        R, distance of the tube's center line from the z axis (> 0).
    minor_radius : float
        r, tube radius (0 < r < R).
    nu, nv : int
        Grid steps around the z axis and around the tube (each >= 3).
    center : float or array_like, shape (3,)
        Added to every vertex (a number: the same on each axis).

    Returns
    -------
    TriangleMesh
        ``nu * nv`` vertices with unit normals, ``2 * nu * nv`` faces.

    Raises
    ------
    DatasetError
        For radii out of range, ``nu`` or ``nv`` not an integer >= 3, or a bad ``center``.
    """
    R, r = _check_torus(major_radius, minor_radius)
    for nm, k in (("nu", nu), ("nv", nv)):
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 3:
            raise DatasetError(f"{nm}: expected an integer >= 3, got {k!r}")
    c = _center(center)
    u = np.arange(nu) * TAU / nu
    v = np.arange(nv) * TAU / nv
    U, V = np.meshgrid(u, v, indexing="ij")
    cu, su, cv, sv = np.cos(U), np.sin(U), np.cos(V), np.sin(V)
    pos = np.stack([(R + r * cv) * cu, (R + r * cv) * su, r * sv], -1).reshape(-1, 3)
    nrm = np.stack([cv * cu, cv * su, sv], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    i1, j1 = (i + 1) % nu, (j + 1) % nv
    idx = lambda a, b: (a * nv + b).reshape(-1)
    # d/du x d/dv points outward for this parametrization, so (u,v) -> (u+1,v) -> (u+1,v+1) is CCW from outside
    f = np.concatenate([np.stack([idx(i, j), idx(i1, j), idx(i1, j1)], 1),
                        np.stack([idx(i, j), idx(i1, j1), idx(i, j1)], 1)])
    return TriangleMesh(pos + c, f, normals=nrm)


def box_mesh(size=(2.0, 2.0, 2.0), center=0.0) -> TriangleMesh:
    """Axis-aligned box with sharp edges: 24 vertices (4 per face, each with its face's outward normal),
    12 triangles wound counter-clockwise seen from outside. ``cell_data["face"]``: 0..5 for -x, +x, -y, +y,
    -z, +z.

    Parameters
    ----------
    size : float or array_like, shape (3,)
        Edge lengths (> 0; a number: a cube).
    center : float or array_like, shape (3,)
        The box's center (a number: the same on each axis).

    Returns
    -------
    TriangleMesh
        24 vertices with unit normals, 12 faces, cell attribute ``"face"`` (12,) int32.

    Raises
    ------
    DatasetError
        For a non-positive edge length or a bad ``center``.
    """
    h = _size3(size) / 2.0
    c = _center(center)

    verts, norms, faces, fid = [], [], [], []
    for axis in range(3):
        for sgn in (-1.0, 1.0):
            a1, a2 = (axis + 1) % 3, (axis + 2) % 3
            nrm = np.zeros(3)
            nrm[axis] = sgn
            quad = []
            for s1, s2 in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                p = np.zeros(3)
                p[axis] = sgn * h[axis]
                p[a1] = s1 * h[a1]
                p[a2] = s2 * h[a2]
                quad.append(p)
            base = len(verts)
            verts += quad
            norms += [nrm] * 4
            # e_a1 x e_a2 = e_axis, so the order above is CCW for +axis; reverse for -axis
            tri = [[0, 1, 2], [0, 2, 3]] if sgn > 0 else [[0, 2, 1], [0, 3, 2]]
            faces += [[base + t[0], base + t[1], base + t[2]] for t in tri]
            fid += [2 * axis + (sgn > 0)] * 2
    return TriangleMesh(np.array(verts) + c, np.array(faces), normals=np.array(norms),
                        cell_data={"face": np.array(fid, np.int32)})


# ----------------------------------------------------------------------------- two crossing planes


def crossing_planes_cloud(n: int, seed=0, noise: float = 0.0, outliers: float = 0.0, angle: float = 60.0,
                          size: float = 2.0) -> PointCloud:
    """Points on two squares of side ``size`` centred at the origin that cross along the y axis at ``angle``
    degrees: plane 0 is ``z = 0`` (normal +z), plane 1 is plane 0 turned by ``angle`` about the y axis
    (spanned by ``(cos a, 0, sin a)`` and +y, normal ``(-sin a, 0, cos a)``). Each point picks a plane with
    probability 1/2 (equal areas) and is uniform on it; each plane continues through the intersection line.

    Unlike the other generators, ``noise`` is a fraction of ``size`` (the side), not of the bounding-box
    diagonal. Outliers replace ``round(outliers * n)`` points, uniform in the bounding box enlarged by 10 % of
    its diagonal (as :func:`~splatview.algorithms.points.sampling.add_noise_and_outliers` draws them), with
    random normals.

    Parameters
    ----------
    n : int
        Number of points, in [1, ``MAX_COUNT``] of :mod:`splatview.algorithms.core.validate`.
    seed : int, None or numpy.random.Generator
        Seed of the generator, or the generator itself.
    noise : float
        Std of the Gaussian offset along the normal, as a fraction of ``size`` (>= 0).
    outliers : float
        Fraction of points replaced by uniform outliers, in [0, 1).
    angle : float
        Angle between the planes in degrees, in (0, 90].
    size : float
        Side of each square (> 0).

    Returns
    -------
    PointCloud
        n points (float32) with the planes' unit normals (N, 3) float32; point attributes ``"plane"`` (N,)
        int32 (0 or 1, -1 for an outlier) and ``"is_outlier"`` (N,) uint8.

    Raises
    ------
    DatasetError
        For an argument out of its range.
    """
    n = count(n)
    noise, outliers = check_fractions(noise, outliers)
    s = positive_number("size", size)
    try:
        a_deg = float(angle)
    except (TypeError, ValueError):
        raise DatasetError(f"angle: expected a number of degrees, got {angle!r}") from None
    if not np.isfinite(a_deg) or not 0.0 < a_deg <= 90.0:
        raise DatasetError(f"angle: must be in (0, 90] degrees, got {angle!r}")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    a = np.radians(a_deg)
    h = s / 2.0
    plane = (rng.random(n) < 0.5).astype(np.int32)
    uv = (rng.random((n, 2)) * 2.0 - 1.0) * h
    axis_u = np.where(plane[:, None] == 1, np.array([np.cos(a), 0.0, np.sin(a)]), np.array([1.0, 0.0, 0.0]))
    nrm = np.where(plane[:, None] == 1, np.array([-np.sin(a), 0.0, np.cos(a)]), np.array([0.0, 0.0, 1.0]))
    pos = axis_u * uv[:, :1] + np.array([0.0, 1.0, 0.0]) * uv[:, 1:]
    if noise > 0:
        pos = pos + nrm * (rng.standard_normal(n) * (noise * s))[:, None]
    mask = np.zeros(n, bool)
    if outliers > 0:
        zmax = h * np.sin(a)
        lo = np.array([-h, -h, -zmax])
        hi = np.array([h, h, zmax])
        pos, nrm, mask = add_noise_and_outliers(rng, pos, nrm, 0.0, outliers, np.stack([lo, hi]))
        plane[mask] = -1
    return PointCloud(pos, normals=nrm, point_data={"plane": plane, "is_outlier": mask.astype(np.uint8)})

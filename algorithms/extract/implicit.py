"""Implicit functions φ(x, y, z) for cutting: the cut surface is φ = 0.

Each is a callable ``phi(points (N,3)) -> (N,) float64``, vectorized. Plane, sphere, cylinder and box
are signed distances (negative inside / below), so linear interpolation along grid edges places the
cut accurately; the quadric is the raw polynomial (VTK's coefficient order).
"""
from __future__ import annotations

import numpy as np

from ..core.datasets import DatasetError
from ..core.validate import fmt_numbers as _fmt
from ..core.validate import point_array, positive_number, vector

__all__ = ["ImplicitFunction", "Plane", "Sphere", "Cylinder", "Quadric", "Box"]


class ImplicitFunction:
    """Base class: subclasses implement :meth:`eval_xyz` on broadcastable coordinate arrays, so a
    uniform or rectilinear grid is evaluated from its three axis vectors without building every point."""

    def eval_xyz(self, x, y, z) -> np.ndarray:  # pragma: no cover - overridden
        """φ at coordinates given per axis (what a subclass implements).

        Parameters
        ----------
        x, y, z : arrays
            Broadcastable float64 coordinate arrays.

        Returns
        -------
        numpy.ndarray
            φ, of the broadcast shape.
        """
        raise NotImplementedError

    def __call__(self, points) -> np.ndarray:
        """φ at points: ``phi(points (N, 3)) -> (N,) float64``."""
        p = point_array("implicit function: points", points)
        return np.asarray(self.eval_xyz(p[:, 0], p[:, 1], p[:, 2]), np.float64)

    def on_axes(self, x, y, z) -> np.ndarray:
        """φ on the tensor grid of axis coordinates, without building every point.

        Parameters
        ----------
        x, y, z : 1-D arrays
            Axis coordinates (lengths nx, ny, nz).

        Returns
        -------
        (nx, ny, nz) float64
            Fortran-ordered.
        """
        # evaluate on (nz, ny, nx) C-ordered broadcasts: the transpose is the Fortran-ordered result
        X = np.asarray(x, np.float64)[None, None, :]
        Y = np.asarray(y, np.float64)[None, :, None]
        Z = np.asarray(z, np.float64)[:, None, None]
        shape = (Z.shape[0], Y.shape[1], X.shape[2])
        out = np.asarray(self.eval_xyz(X, Y, Z), np.float64)
        if out.shape != shape:
            out = np.broadcast_to(out, shape)
        return np.ascontiguousarray(out).T


class Plane(ImplicitFunction):
    """φ = (A x + B y + C z + D) / |(A, B, C)|: the signed distance to the plane (positive on the
    normal's side)."""

    def __init__(self, A: float, B: float, C: float, D: float = 0.0):
        n = vector("Plane normal (A, B, C)", (A, B, C))
        d = vector("Plane offset D", (D,), 1)[0]
        scale = float(np.abs(n).max())
        if scale == 0:
            raise DatasetError("Plane: the normal (A, B, C) must not be zero")
        n, d = n / scale, d / scale  # |n| computed without overflow for huge coefficients
        ln = float(np.linalg.norm(n))
        self.coeffs = np.array([A, B, C, D], np.float64)
        self.normal = n / ln
        self.offset = float(d) / ln

    @classmethod
    def from_point_normal(cls, point, normal) -> "Plane":
        """The plane through ``point`` with normal ``normal``.

        Parameters
        ----------
        point, normal : (3,) floats
            ``normal`` not zero.

        Returns
        -------
        Plane
        """
        p, n = vector("point", point), vector("normal", normal)
        return cls(n[0], n[1], n[2], -float(n @ p))

    def eval_xyz(self, x, y, z) -> np.ndarray:
        """φ at coordinates given per axis (:meth:`ImplicitFunction.eval_xyz`).

        Parameters
        ----------
        x, y, z : arrays
            Broadcastable float64 coordinate arrays.

        Returns
        -------
        numpy.ndarray
            φ, of the broadcast shape.
        """
        n = self.normal
        return n[0] * x + n[1] * y + n[2] * z + self.offset

    def __repr__(self) -> str:
        return f"Plane({', '.join(f'{c:g}' for c in self.coeffs)})"


class Sphere(ImplicitFunction):
    """φ = |x − c| − R."""

    def __init__(self, center, radius: float):
        self.center = vector("Sphere center", center)
        self.radius = positive_number("Sphere: radius", radius)

    def eval_xyz(self, x, y, z) -> np.ndarray:
        """φ at coordinates given per axis (:meth:`ImplicitFunction.eval_xyz`).

        Parameters
        ----------
        x, y, z : arrays
            Broadcastable float64 coordinate arrays.

        Returns
        -------
        numpy.ndarray
            φ, of the broadcast shape.
        """
        c = self.center
        return np.sqrt((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2) - self.radius

    def __repr__(self) -> str:
        return f"Sphere(center={_fmt(self.center)}, R={self.radius:g})"


class Cylinder(ImplicitFunction):
    """Infinite cylinder: φ = distance to the axis line (through ``point`` along ``axis``) − R."""

    def __init__(self, point, axis, radius: float):
        self.point = vector("Cylinder point", point)
        a = vector("Cylinder axis", axis)
        scale = float(np.abs(a).max())
        if scale == 0:
            raise DatasetError("Cylinder: the axis must not be zero")
        a = a / scale  # |a| computed without overflow for huge components
        self.axis = a / float(np.linalg.norm(a))
        self.radius = positive_number("Cylinder: radius", radius)

    def eval_xyz(self, x, y, z) -> np.ndarray:
        """φ at coordinates given per axis (:meth:`ImplicitFunction.eval_xyz`).

        Parameters
        ----------
        x, y, z : arrays
            Broadcastable float64 coordinate arrays.

        Returns
        -------
        numpy.ndarray
            φ, of the broadcast shape.
        """
        dx, dy, dz = x - self.point[0], y - self.point[1], z - self.point[2]
        a = self.axis
        along = dx * a[0] + dy * a[1] + dz * a[2]
        rx, ry, rz = dx - along * a[0], dy - along * a[1], dz - along * a[2]
        return np.sqrt(rx * rx + ry * ry + rz * rz) - self.radius

    def __repr__(self) -> str:
        return f"Cylinder(point={_fmt(self.point)}, axis={_fmt(self.axis)}, R={self.radius:g})"


class Quadric(ImplicitFunction):
    """φ = a0 x² + a1 y² + a2 z² + a3 xy + a4 yz + a5 xz + a6 x + a7 y + a8 z + a9 (VTK's order)."""

    def __init__(self, *coeffs):
        if len(coeffs) == 1 and np.ndim(coeffs[0]) == 1:
            coeffs = tuple(coeffs[0])
        self.coeffs = vector("Quadric coefficients", coeffs, 10)
        if not np.any(self.coeffs[:9]):
            raise DatasetError(f"Quadric: a0..a8 are all zero, so φ is the constant {self.coeffs[9]:g} and has no "
                             "surface φ = 0")

    def eval_xyz(self, x, y, z) -> np.ndarray:
        """φ at coordinates given per axis (:meth:`ImplicitFunction.eval_xyz`).

        Parameters
        ----------
        x, y, z : arrays
            Broadcastable float64 coordinate arrays.

        Returns
        -------
        numpy.ndarray
            φ, of the broadcast shape.
        """
        a = self.coeffs
        return (a[0] * x * x + a[1] * y * y + a[2] * z * z + a[3] * x * y + a[4] * y * z + a[5] * x * z
                + a[6] * x + a[7] * y + a[8] * z + a[9])

    def __repr__(self) -> str:
        return f"Quadric({', '.join(f'{c:g}' for c in self.coeffs)})"


class Box(ImplicitFunction):
    """Signed distance to the axis-aligned box [min, max] (negative inside)."""

    def __init__(self, bmin, bmax):
        self.min = vector("Box min", bmin)
        self.max = vector("Box max", bmax)
        if np.any(self.max <= self.min):
            raise DatasetError(f"Box: max {_fmt(self.max)} must exceed min {_fmt(self.min)} on every axis")

    def eval_xyz(self, x, y, z) -> np.ndarray:
        """φ at coordinates given per axis (:meth:`ImplicitFunction.eval_xyz`).

        Parameters
        ----------
        x, y, z : arrays
            Broadcastable float64 coordinate arrays.

        Returns
        -------
        numpy.ndarray
            φ, of the broadcast shape.
        """
        c = 0.5 * (self.min + self.max)
        h = 0.5 * (self.max - self.min)
        qx, qy, qz = np.abs(x - c[0]) - h[0], np.abs(y - c[1]) - h[1], np.abs(z - c[2]) - h[2]
        outside = np.sqrt(np.maximum(qx, 0) ** 2 + np.maximum(qy, 0) ** 2 + np.maximum(qz, 0) ** 2)
        inside = np.minimum(np.maximum(np.maximum(qx, qy), qz), 0.0)
        return outside + inside

    def __repr__(self) -> str:
        return f"Box(min={_fmt(self.min)}, max={_fmt(self.max)})"

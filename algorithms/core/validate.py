"""Argument validation shared by every technique family.

One rule: a bad argument raises :class:`~splatview.algorithms.core.datasets.DatasetError` (a
``ValueError`` subclass, so ``except ValueError`` catches it too) whose message names the argument,
what was expected and what was given, e.g. ``"cut: value must be a finite number, got nan"``. Callers
pass the argument's name already prefixed with the technique (``"isosurface: value"``).
"""
from __future__ import annotations

import numbers

import numpy as np

from .datasets import DatasetError, Grid

__all__ = [
    "DatasetError",
    "finite_number",
    "positive_number",
    "nonnegative_number",
    "threshold",
    "integer",
    "count",
    "vector",
    "point_array",
    "time_index",
    "finite_values",
    "fmt_numbers",
]

#: upper bound of :func:`count` (points drawn by a sampler)
MAX_COUNT = 10**8


def fmt_numbers(v) -> str:
    """Numbers for messages and reprs: ``(1, 0.5, 2)``, never ``np.float64(...)``.

    Parameters
    ----------
    v : array_like
        Any number or sequence of numbers (anything else is shown with ``repr``).

    Returns
    -------
    str
    """
    try:
        a = np.asarray(v, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        return repr(v)
    return "(" + ", ".join(f"{x:g}" for x in a) + ")"


def _float(name: str, value, expected: str) -> float:
    if isinstance(value, (str, bytes)):
        raise DatasetError(f"{name} must be {expected}, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise DatasetError(f"{name} must be {expected}, got {value!r}") from None


def finite_number(name: str, value) -> float:
    """``value`` as a finite float.

    Parameters
    ----------
    name : str
        The argument, as the message should name it (``"cut: value"``).
    value : object
        A real number (int, float, numpy scalar, or a numeric string).

    Returns
    -------
    float

    Raises
    ------
    DatasetError
        ``"<name> must be a number, got ..."`` or ``"<name> must be a finite number, got ..."``.
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise DatasetError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(v):
        raise DatasetError(f"{name} must be a finite number, got {value!r}")
    return v


def positive_number(name: str, value) -> float:
    """``value`` as a finite float > 0 (a radius, a scale factor).

    Parameters
    ----------
    name : str
        The argument, as the message should name it (``"Sphere: radius"``).
    value : object
        A real number.

    Returns
    -------
    float

    Raises
    ------
    DatasetError
        ``"<name> must be a number > 0, got ..."`` or ``"<name> must be a finite number > 0, got ..."``.
    """
    v = _float(name, value, "a number > 0")
    if not (np.isfinite(v) and v > 0):
        raise DatasetError(f"{name} must be a finite number > 0, got {value!r}")
    return v


def nonnegative_number(name: str, value) -> float:
    """``value`` as a finite float >= 0.

    Parameters
    ----------
    name : str
        The argument, as the message should name it.
    value : object
        A real number.

    Returns
    -------
    float
    """
    v = _float(name, value, "a number >= 0")
    if not (np.isfinite(v) and v >= 0):
        raise DatasetError(f"{name} must be a finite number >= 0, got {value!r}")
    return v


def threshold(name: str, value) -> float | None:
    """A comparison threshold as float: ``None`` stays ``None``, ±inf is allowed, NaN is refused (no
    value compares with NaN, so a NaN threshold would select nothing).

    Parameters
    ----------
    name : str
        The argument, as the message should name it (``"select_cells: lo"``).
    value : object or None

    Returns
    -------
    float or None
    """
    if value is None:
        return None
    f = _float(name, value, "a number")
    if np.isnan(f):
        raise DatasetError(f"{name} is NaN; no value compares with NaN, so nothing would be selected")
    return f


def integer(name: str, value, *, lo: int | None = None, hi: int | None = None) -> int:
    """An integral number as ``int`` (``3``, ``np.int64(3)`` and ``3.0`` pass; ``0.5``, NaN, ``'3'``
    and booleans do not), optionally within ``[lo, hi]``.

    Parameters
    ----------
    name : str
        The argument, as the message should name it (``"k"``).
    value : object
    lo, hi : int, optional
        Inclusive bounds.

    Returns
    -------
    int

    Raises
    ------
    DatasetError
        ``"<name> must be an integer[ >= lo | in [lo, hi]], got ..."``.
    """
    rng = (f" in [{lo}, {hi}]" if lo is not None and hi is not None else f" >= {lo}" if lo is not None
           else f" <= {hi}" if hi is not None else "")
    bad = DatasetError(f"{name} must be an integer{rng}, got {value!r}")
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise bad
    if isinstance(value, numbers.Integral):
        v = int(value)
    else:
        try:
            f = float(value)
        except (TypeError, ValueError):
            raise bad from None
        if not f.is_integer():
            raise bad
        v = int(f)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise bad
    return v


def count(n, name: str = "n", *, limit: int = MAX_COUNT) -> int:
    """A number of points to draw, as an int in ``[1, limit]``.

    Parameters
    ----------
    n : object
        An integer (``1000.0`` passes).
    name : str
        The argument, as the message should name it.
    limit : int
        Largest accepted count.

    Returns
    -------
    int
    """
    if isinstance(n, bool) or not isinstance(n, numbers.Integral):
        if isinstance(n, float) and n.is_integer():
            n = int(n)
        else:
            raise DatasetError(f"{name}: expected an integer number of points, got {n!r}")
    n = int(n)
    if n < 1 or n > limit:
        raise DatasetError(f"{name}: number of points must be in [1, {limit}], got {n}")
    return n


def _count_words(n: int) -> str:
    return "a finite number" if n == 1 else f"{n} finite numbers"


def vector(name: str, value, n: int = 3) -> np.ndarray:
    """``n`` finite numbers as a float64 array (a point, a direction, coefficients).

    Parameters
    ----------
    name : str
        The argument, as the message should name it (``"Sphere center"``).
    value : array_like
        ``n`` numbers (any shape holding exactly ``n`` values).
    n : int
        How many.

    Returns
    -------
    numpy.ndarray
        (n,) float64.
    """
    try:
        a = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise DatasetError(f"{name} must be {_count_words(n)}, got {value!r}") from None
    if a.shape != (n,) or not np.isfinite(a).all():
        raise DatasetError(f"{name} must be {_count_words(n)}, got {fmt_numbers(value)}")
    return a


def point_array(name: str, points, *, finite: bool = False) -> np.ndarray:
    """Points as a float64 (N, 3) array.

    Parameters
    ----------
    name : str
        The argument, as the message should name it (``"points"``).
    points : array_like
        (N, 3) coordinates.
    finite : bool
        Refuse NaN and ±inf coordinates too.

    Returns
    -------
    numpy.ndarray
        (N, 3) float64.
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise DatasetError(f"{name}: expected shape (N, 3), got {p.shape}")
    if finite and p.size and not np.isfinite(p).all():
        raise DatasetError(f"{name}: non-finite coordinate")
    return p


def time_index(dataset, value, who: str) -> int | None:
    """A ``time_index`` argument: ``None`` (step 0 of time-dependent data) or an integer in
    ``[0, n_times)``; a dataset without a time axis accepts only ``None`` or 0.

    Parameters
    ----------
    dataset : Dataset
        The dataset the index refers to (only a :class:`Grid` has a time axis).
    value : int, float or None
        The index (``1.0`` passes, ``1.5`` does not).
    who : str
        The technique, for the message (``"probe"``).

    Returns
    -------
    int or None
    """
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        if not (isinstance(value, (float, np.floating)) and float(value).is_integer()):
            raise DatasetError(f"{who}: time_index must be an integer, got {value!r}")
    ti = int(value)
    nt = dataset.n_times if isinstance(dataset, Grid) else 0
    if nt == 0:
        if ti != 0:
            raise DatasetError(f"{who}: time_index {ti} given, but the {type(dataset).__name__} has no time axis")
        return ti
    if not 0 <= ti < nt:
        raise DatasetError(f"{who}: time_index {ti} out of range [0, {nt})")
    return ti


def _all_finite(v: np.ndarray) -> bool:
    """All values finite. min and max propagate NaN and expose ±inf without a boolean mask of the
    array's size: two vectorized passes over 16M floats take ~6 ms, ``isfinite(v).all()`` ~8 ms."""
    return bool(np.isfinite(v.min()) and np.isfinite(v.max()))


def finite_values(name: str, values) -> None:
    """Refuse NaN or ±inf in an array that an algorithm needs everywhere (a contoured scalar: NaN has no
    side of the iso value).

    Parameters
    ----------
    name : str
        The array, as the message should name it (``"isosurface: scalar 'r'"``).
    values : array_like
        Any shape; only floating-point arrays can hold NaN.

    Returns
    -------
    None
    """
    v = np.asarray(values)
    if v.dtype.kind == "f" and v.size and not _all_finite(v):
        bad = ~np.isfinite(v)
        if bad.any():
            raise DatasetError(f"{name}: {int(bad.sum())} of {v.size} values are NaN or infinite; contouring "
                               "needs finite values (fill them, or cut a brick / selection without them)")

"""Argument parsing helpers shared by the subcommands."""
from __future__ import annotations

import argparse
import math
import sys
from typing import Callable

from splatview.algorithms.core.datasets import Dataset, DatasetError


def parse_size(text: str) -> tuple[int, int]:
    """An image size option, ``WIDTHxHEIGHT``.

    Parameters
    ----------
    text : str
        Such as ``"640x480"`` (``X`` also accepted).

    Returns
    -------
    (int, int)
        Width and height, each in [1, ``MAX_SIZE``] of :mod:`splatview.app.api`.

    Raises
    ------
    argparse.ArgumentTypeError
        For another form or a size out of range.
    """
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must look like 640x480, got {text!r}") from None
    from ..api import MAX_SIZE
    if not (1 <= w <= MAX_SIZE and 1 <= h <= MAX_SIZE):
        raise argparse.ArgumentTypeError(f"size must be between 1x1 and {MAX_SIZE}x{MAX_SIZE}, got {text!r}")
    return w, h


def parse_floats(n: int, what: str) -> Callable[[str], tuple[float, ...]]:
    """An argparse ``type`` reading ``n`` comma-separated numbers.

    Parameters
    ----------
    n : int
        How many numbers the option takes.
    what : str
        How error messages name the option.

    Returns
    -------
    callable
        ``parse(text) -> tuple of n float``, raising ``argparse.ArgumentTypeError`` for anything else.
    """
    def parse(text: str) -> tuple[float, ...]:
        try:
            vals = tuple(float(x) for x in text.split(","))
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what} must be {n} comma-separated numbers, got {text!r}") from None
        if len(vals) != n:
            raise argparse.ArgumentTypeError(f"{what} must be {n} comma-separated numbers, got {text!r}")
        return vals
    return parse


def parse_dims2(text: str) -> tuple[int, int]:
    """A raster size option, ``NX,NY``.

    Parameters
    ----------
    text : str
        Two comma-separated integers, each >= 2.

    Returns
    -------
    (int, int)

    Raises
    ------
    argparse.ArgumentTypeError
        For anything else.
    """
    try:
        nx, ny = (int(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--dims must be two comma-separated integers NX,NY, got {text!r}") from None
    if nx < 2 or ny < 2:
        raise argparse.ArgumentTypeError(f"--dims needs at least 2 grid points per axis, got {text!r}")
    return nx, ny


def parse_bounds2(text: str) -> tuple[float, float, float, float]:
    """A 2-D box option, ``X0,Y0,X1,Y1`` (finite, X0 < X1, Y0 < Y1; negative numbers allowed).

    Parameters
    ----------
    text : str

    Returns
    -------
    (float, float, float, float)

    Raises
    ------
    argparse.ArgumentTypeError
        For anything else.
    """
    b = parse_floats(4, "--bounds")(text)
    if not all(math.isfinite(x) for x in b) or not (b[0] < b[2] and b[1] < b[3]):
        raise argparse.ArgumentTypeError(f"--bounds needs finite X0 < X1 and Y0 < Y1, got {text!r}")
    return b


def parse_color(text: str) -> tuple[float, float, float]:
    """A color option, ``R,G,B`` in [0, 1], or in [0, 255] when any component exceeds 1.

    Parameters
    ----------
    text : str

    Returns
    -------
    (float, float, float)
        Components in [0, 1].

    Raises
    ------
    argparse.ArgumentTypeError
        For anything but three numbers, or components out of range.
    """
    vals = parse_floats(3, "color")(text)
    if any(v > 1.0 for v in vals):          # 0..255 given
        vals = tuple(v / 255.0 for v in vals)
    if any(not (0.0 <= v <= 1.0) for v in vals):
        raise argparse.ArgumentTypeError(f"color components must lie in [0, 1] or [0, 255], got {text!r}")
    return vals


def on_off(text: str) -> bool:
    """A switch option: ``on/1/true/yes`` or ``off/0/false/no`` (any case).

    Parameters
    ----------
    text : str

    Returns
    -------
    bool

    Raises
    ------
    argparse.ArgumentTypeError
        For any other word.
    """
    t = text.lower()
    if t in ("on", "1", "true", "yes"):
        return True
    if t in ("off", "0", "false", "no"):
        return False
    raise argparse.ArgumentTypeError(f"expected on or off, got {text!r}")


class TerminalProgress:
    """A one-line progress bar on stderr (only when stderr is a terminal, else a few plain lines)."""

    def __init__(self, label: str, stream=None):
        self.label = label
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self._last = -1

    def __call__(self, fraction: float, message: str = "") -> None:
        pct = int(fraction * 100)
        if pct == self._last:
            return
        if self.tty:
            bar = "#" * (pct // 4) + "-" * (25 - pct // 4)
            self.stream.write(f"\r{self.label} [{bar}] {pct:3d}% {message[:30]:30s}")
            self.stream.flush()
        elif pct // 25 != self._last // 25 or pct == 100:
            self.stream.write(f"{self.label}: {pct}% {message}\n")
        self._last = pct

    def done(self) -> None:
        """End the progress line (a newline on a terminal; nothing otherwise)."""
        if self.tty:
            self.stream.write("\n")


def read_dataset(path) -> Dataset:
    """Read a data file with :func:`splatview.algorithms.io.read` (imported on first use).

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    Dataset
    """
    from splatview.algorithms import io
    return io.read(path)


def require(cond: bool, msg: str) -> None:
    """Raise ``DatasetError(msg)`` unless ``cond``.

    Parameters
    ----------
    cond : bool
    msg : str
        The error message, naming what is wrong.
    """
    if not cond:
        raise DatasetError(msg)

"""Argument parsing helpers shared by the subcommands."""
from __future__ import annotations

import argparse
import sys

from splatview.algorithms.core.datasets import DatasetError


def parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must look like 640x480, got {text!r}") from None
    from ..api import MAX_SIZE
    if not (1 <= w <= MAX_SIZE and 1 <= h <= MAX_SIZE):
        raise argparse.ArgumentTypeError(f"size must be between 1x1 and {MAX_SIZE}x{MAX_SIZE}, got {text!r}")
    return w, h


def parse_floats(n: int, what: str):
    def parse(text: str) -> tuple[float, ...]:
        try:
            vals = tuple(float(x) for x in text.split(","))
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what} must be {n} comma-separated numbers, got {text!r}") from None
        if len(vals) != n:
            raise argparse.ArgumentTypeError(f"{what} must be {n} comma-separated numbers, got {text!r}")
        return vals
    return parse


def parse_color(text: str) -> tuple[float, float, float]:
    vals = parse_floats(3, "color")(text)
    if any(v > 1.0 for v in vals):          # 0..255 given
        vals = tuple(v / 255.0 for v in vals)
    if any(not (0.0 <= v <= 1.0) for v in vals):
        raise argparse.ArgumentTypeError(f"color components must lie in [0, 1] or [0, 255], got {text!r}")
    return vals


def on_off(text: str) -> bool:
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
        if self.tty:
            self.stream.write("\n")


def read_dataset(path):
    from splatview.algorithms import io
    return io.read(path)


def require(cond: bool, msg: str) -> None:
    if not cond:
        raise DatasetError(msg)

"""Progress reporting and cooperative cancellation for long algorithms.

Long algorithms take ``progress: Callable[[float, str], None] | None`` and ``cancel: CancelToken | None``.
They call :func:`report` often; it raises :class:`Cancelled` promptly once the token is set.
Only ``app/jobs.py`` makes threads; this module only carries the signals.
"""
from __future__ import annotations

import threading
from typing import Callable

ProgressFn = Callable[[float, str], None]

__all__ = ["Cancelled", "CancelToken", "report", "ProgressFn", "Stepper"]


class Cancelled(Exception):
    """Raised inside an algorithm when its cancel token was set."""


class CancelToken:
    """A thread-safe flag. ``cancel()`` from any thread; algorithms call ``check()``."""

    def __init__(self) -> None:
        self._event = threading.Event()

    def cancel(self) -> None:
        """Ask the algorithm holding this token to stop (any thread)."""
        self._event.set()

    @property
    def cancelled(self) -> bool:
        """Whether :meth:`cancel` was called.

        Returns
        -------
        bool
        """
        return self._event.is_set()

    def check(self) -> None:
        """Raise :class:`Cancelled` when :meth:`cancel` was called."""
        if self._event.is_set():
            raise Cancelled("cancelled")


def report(progress: ProgressFn | None, cancel: CancelToken | None, fraction: float, message: str = "") -> None:
    """Report ``fraction`` in [0, 1] and raise :class:`Cancelled` when cancellation was asked for.

    Parameters
    ----------
    progress : callable (fraction, message) -> None, optional
        Receives ``fraction`` clamped to [0, 1].
    cancel : CancelToken, optional
        Checked first.
    fraction : float
        How far the algorithm is.
    message : str
        What it is doing.
    """
    if cancel is not None:
        cancel.check()
    if progress is not None:
        progress(min(max(float(fraction), 0.0), 1.0), message)


class Stepper:
    """Maps sub-steps of an algorithm onto a slice [lo, hi] of the caller's progress range."""

    def __init__(self, progress: ProgressFn | None, cancel: CancelToken | None, lo: float = 0.0, hi: float = 1.0):
        self.progress, self.cancel, self.lo, self.hi = progress, cancel, lo, hi

    def __call__(self, fraction: float, message: str = "") -> None:
        report(self.progress, self.cancel, self.lo + (self.hi - self.lo) * fraction, message)

    def sub(self, lo: float, hi: float) -> "Stepper":
        """A Stepper for the part ``[lo, hi]`` (fractions of this one's range).

        Parameters
        ----------
        lo, hi : float
            Within [0, 1].

        Returns
        -------
        Stepper
        """
        span = self.hi - self.lo
        return Stepper(self.progress, self.cancel, self.lo + span * lo, self.lo + span * hi)

"""Background jobs: the only module of the project that makes threads.

A :class:`Job` runs ``fn(progress, cancel)`` on a worker thread. The function reports progress through
``progress(fraction, message)`` (see :func:`splatview.algorithms.core.progress.report`) and stops with
:class:`~splatview.algorithms.core.progress.Cancelled` when its
:class:`~splatview.algorithms.core.progress.CancelToken` is set. The job's
``state`` is one of ``"queued" | "running" | "done" | "cancelled" | "error"``; an exception never escapes
the worker: it becomes ``job.error`` (a one-line message) and ``job.traceback``.

:class:`JobRunner` is polled once per frame by the viewer (on the render thread): :meth:`JobRunner.poll`
returns the jobs that finished since the last poll and calls their ``on_done`` callback there, on the
polling thread, so results are turned into layers (and GPU data) where the GL context lives. Jobs
themselves never touch GL.
"""
from __future__ import annotations

import itertools
import threading
import time
import traceback
from typing import Any, Callable

from splatview.algorithms.core.progress import Cancelled, CancelToken

__all__ = ["Job", "JobRunner", "Cancelled", "CancelToken"]

_ids = itertools.count(1)

STATES = ("queued", "running", "done", "cancelled", "error")


class Job:
    """One background computation. Read ``fraction``, ``message``, ``state``, ``result``, ``error``
    from any thread (single attribute reads are atomic); only the worker writes them."""

    def __init__(self, name: str, fn: Callable[[Callable[[float, str], None], CancelToken], Any],
                 on_done: Callable[["Job"], None] | None = None):
        self.id = next(_ids)
        self.name = str(name)
        self.fn = fn
        self.on_done = on_done
        self.cancel_token = CancelToken()
        self.fraction = 0.0
        self.message = ""
        self.state = "queued"
        self.result: Any = None
        self.error: str | None = None
        self.traceback: str | None = None
        self.started: float | None = None
        self.finished: float | None = None
        self._thread: threading.Thread | None = None
        self._done = threading.Event()

    # ------------------------------------------------------------------ worker side
    def _progress(self, fraction: float, message: str = "") -> None:
        self.fraction = min(max(float(fraction), 0.0), 1.0)
        if message:
            self.message = str(message)

    def _run(self) -> None:
        self.state = "running"
        self.started = time.monotonic()
        try:
            self.cancel_token.check()
            self.result = self.fn(self._progress, self.cancel_token)
            if self.cancel_token.cancelled:
                raise Cancelled("cancelled")
            self.fraction = 1.0
            self.state = "done"
        except Cancelled:
            self.result = None
            self.state = "cancelled"
            self.message = "cancelled"
        except BaseException as exc:  # noqa: BLE001 - an algorithm's failure must never kill the viewer
            self.result = None
            text = str(exc).strip()
            self.error = f"{type(exc).__name__}: {text.splitlines()[0]}" if text else type(exc).__name__
            self.traceback = traceback.format_exc()
            self.state = "error"
        finally:
            self.finished = time.monotonic()
            self._done.set()

    def start(self) -> "Job":
        """Run the job on a new daemon thread.

        Returns
        -------
        Job
            ``self``.

        Raises
        ------
        RuntimeError
            When the job was started before.
        """
        if self._thread is not None:
            raise RuntimeError(f"job {self.name!r} already started")
        self._thread = threading.Thread(target=self._run, name=f"job-{self.id}-{self.name}", daemon=True)
        self._thread.start()
        return self

    # ------------------------------------------------------------------ any thread
    def cancel(self) -> None:
        """Ask the job to stop: its cancel token is set, and the function raises ``Cancelled`` at its next
        check (the job ends ``"cancelled"``, also when the function returns without checking)."""
        self.cancel_token.cancel()

    @property
    def finished_flag(self) -> bool:
        """bool: the worker has ended (done, cancelled or error)."""
        return self._done.is_set()

    @property
    def active(self) -> bool:
        """bool: queued or running (not yet ended)."""
        return not self._done.is_set()

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the job ends (tests and the CLI only; the viewer polls).

        Parameters
        ----------
        timeout : float, optional
            Seconds to wait at most; None waits without limit.

        Returns
        -------
        bool
            Whether the job ended within ``timeout``.
        """
        return self._done.wait(timeout)

    @property
    def elapsed(self) -> float:
        """float: seconds since the worker started, up to its end (0.0 before it started)."""
        if self.started is None:
            return 0.0
        return (self.finished or time.monotonic()) - self.started

    def __repr__(self) -> str:
        return f"Job({self.id}, {self.name!r}, {self.state}, {self.fraction:.0%})"


class JobRunner:
    """Starts jobs and hands back finished ones from :meth:`poll` (call it once per frame)."""

    def __init__(self, max_history: int = 50):
        self.jobs: list[Job] = []          # active jobs, in start order
        self.history: list[Job] = []       # finished jobs, newest last
        self.max_history = max_history

    def submit(self, name: str, fn, on_done=None) -> Job:
        """Create a :class:`Job` and start it.

        Parameters
        ----------
        name : str
            Shown in the viewer's job list and the thread name.
        fn : callable
            ``fn(progress, cancel) -> result``, run on the worker thread.
        on_done : callable, optional
            ``on_done(job)``, called by :meth:`poll` on the polling thread once the job ended.

        Returns
        -------
        Job
            Started, and listed in :attr:`jobs` until a poll collects it.
        """
        job = Job(name, fn, on_done)
        self.jobs.append(job)
        job.start()
        return job

    @property
    def running(self) -> list[Job]:
        """list of Job: the not yet ended jobs, in start order."""
        return [j for j in self.jobs if j.active]

    @property
    def busy(self) -> bool:
        """bool: some job has not ended yet."""
        return any(j.active for j in self.jobs)

    def cancel_all(self) -> None:
        """Cancel every job not yet collected by :meth:`poll`."""
        for j in self.jobs:
            j.cancel()

    def poll(self) -> list[Job]:
        """Collect finished jobs; call each one's ``on_done(job)`` here (the caller's thread). An exception
        in ``on_done`` turns the job into an error instead of propagating.

        Returns
        -------
        list of Job
            The jobs that ended since the last poll, in start order; they move from :attr:`jobs` to
            :attr:`history` (the last ``max_history`` kept).
        """
        done = [j for j in self.jobs if j.finished_flag]
        if not done:
            return []
        self.jobs = [j for j in self.jobs if not j.finished_flag]
        for j in done:
            if j.on_done is not None:
                try:
                    j.on_done(j)
                except Exception as exc:  # noqa: BLE001 - a result callback's failure is the job's error, never the viewer's
                    j.state = "error"
                    j.error = f"{type(exc).__name__}: {str(exc).strip().splitlines()[0] if str(exc).strip() else ''}"
                    j.traceback = traceback.format_exc()
            self.history.append(j)
        del self.history[:-self.max_history]
        return done

    def shutdown(self, timeout: float = 2.0) -> None:
        """Cancel everything and wait a little for the workers to stop.

        Parameters
        ----------
        timeout : float
            Seconds to wait for all workers together.
        """
        self.cancel_all()
        end = time.monotonic() + timeout
        for j in self.jobs:
            j.wait(max(0.0, end - time.monotonic()))

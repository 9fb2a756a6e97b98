"""Background jobs: results, progress, cancellation, errors, and a responsive polling thread."""
from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from splatview.algorithms.core.progress import Cancelled, report
from splatview.app.jobs import Job, JobRunner


def _wait_poll(runner: JobRunner, timeout: float = 10.0):
    end = time.monotonic() + timeout
    out = []
    while time.monotonic() < end:
        out += runner.poll()
        if not runner.jobs:
            return out
        time.sleep(0.005)
    raise AssertionError(f"jobs still running after {timeout}s: {runner.jobs}")


def test_job_finishes_with_result_and_on_done_runs_on_polling_thread():
    runner = JobRunner()
    seen = {}

    def fn(progress, cancel):
        seen["worker"] = threading.get_ident()
        return sum(range(1000))

    def on_done(job):
        seen["done_thread"] = threading.get_ident()
        seen["result"] = job.result

    job = runner.submit("sum", fn, on_done)
    done = _wait_poll(runner)
    assert done == [job]
    assert job.state == "done" and job.result == 499500 and job.error is None
    assert job.fraction == 1.0
    assert seen["result"] == 499500
    assert seen["worker"] != threading.get_ident()          # ran off this thread
    assert seen["done_thread"] == threading.get_ident()     # delivered on the polling thread
    assert runner.history[-1] is job and not runner.busy


def test_progress_is_reported_while_running():
    gate = threading.Event()
    reached = threading.Event()

    def fn(progress, cancel):
        report(progress, cancel, 0.25, "quarter")
        reached.set()
        gate.wait(5)
        report(progress, cancel, 0.75, "three quarters")
        return "ok"

    job = Job("p", fn).start()
    assert reached.wait(5)
    assert job.state == "running" and job.active
    assert job.fraction == pytest.approx(0.25) and job.message == "quarter"
    gate.set()
    assert job.wait(5)
    assert job.state == "done" and job.result == "ok" and job.message == "three quarters"


def test_cancel_raises_cancelled_promptly_and_is_reported():
    hit = {}

    def slow(progress, cancel):
        try:
            for i in range(100_000):
                report(progress, cancel, i / 100_000, "working")
                time.sleep(0.001)
        except Cancelled:
            hit["raised"] = True
            raise
        return "finished"

    job = Job("slow", slow).start()
    while job.fraction == 0.0:
        time.sleep(0.001)
    t0 = time.monotonic()
    job.cancel()
    assert job.wait(2.0), "cancelled job did not stop"
    assert time.monotonic() - t0 < 0.5
    assert hit.get("raised") is True
    assert job.state == "cancelled" and job.result is None and job.error is None


def test_cancelled_before_start_and_ignoring_token_still_cancelled():
    def ignores_token(progress, cancel):
        time.sleep(0.05)
        return 1

    job = Job("ignore", ignores_token)
    job.start()
    job.cancel()
    job.wait(2)
    assert job.state == "cancelled" and job.result is None


def test_exception_becomes_error_message_not_crash():
    runner = JobRunner()

    def bad(progress, cancel):
        raise ValueError("k must be >= 1\nsecond line")

    job = runner.submit("bad", bad)
    done = _wait_poll(runner)
    assert done == [job]
    assert job.state == "error"
    assert job.error == "ValueError: k must be >= 1"
    assert "Traceback" in job.traceback
    # an exception in the delivery callback is an error too, not a crash of poll()
    job2 = runner.submit("ok", lambda p, c: 3, on_done=lambda j: 1 / 0)
    _wait_poll(runner)
    assert job2.state == "error" and job2.error.startswith("ZeroDivisionError")


def test_polling_loop_stays_responsive_during_slow_job():
    """The 'render loop' keeps iterating at a high rate while a CPU-heavy numpy job runs."""
    runner = JobRunner()

    def heavy(progress, cancel):
        rng = np.random.default_rng(0)
        a = rng.random((400, 400))
        for i in range(40):
            report(progress, cancel, i / 40, "matmul")
            a = np.tanh(a @ a.T / 400)
        return float(a.sum())

    job = runner.submit("heavy", heavy)
    iterations, gaps = 0, []
    last = time.monotonic()
    end = last + 30
    while runner.jobs and time.monotonic() < end:
        runner.poll()
        now = time.monotonic()
        gaps.append(now - last)
        last = now
        iterations += 1
        time.sleep(0.002)      # a "frame"
    assert job.state == "done", job.error
    assert iterations >= 10
    assert max(gaps) < 0.5, f"polling loop stalled for {max(gaps):.3f}s"


def test_shutdown_cancels_running_jobs():
    runner = JobRunner()

    def forever(progress, cancel):
        while True:
            report(progress, cancel, 0.5, "spin")
            time.sleep(0.001)

    job = runner.submit("forever", forever)
    runner.shutdown(timeout=2)
    assert job.state == "cancelled"

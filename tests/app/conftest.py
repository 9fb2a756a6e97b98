"""Fixtures of the app tests: running the viewer window on a test script under Xvfb."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest


@pytest.fixture
def viewer_script(tmp_path):
    """``run(script, *args, size="1024x700", timeout=400) -> (log document, screenshot path)``: the viewer
    run on one of its test scripts (``--test-script``) under ``xvfb-run`` (or the current DISPLAY); skips
    when no X display can be opened, fails with the output's tail when the run fails."""
    if shutil.which("xvfb-run") is None and not os.environ.get("DISPLAY"):
        pytest.skip("needs xvfb-run (apt install xvfb) or a DISPLAY to open the viewer window")

    def run(script: str, *args: str, size: str = "1024x700", timeout: float = 400):
        log, shot = tmp_path / "log.json", tmp_path / "shot.png"
        cmd = [sys.executable, "-m", "splatview", "view", "--size", size, "--test-script", script,
               "--test-log", str(log), "--screenshot", str(shot), *args]
        if shutil.which("xvfb-run"):
            cmd = ["xvfb-run", "-a", "-s", "-screen 0 1280x800x24", *cmd]
        proc = subprocess.run(cmd, cwd=tmp_path, env=dict(os.environ, SPLATVIEW_NO_INI="1"), capture_output=True,
                              text=True, timeout=timeout)
        out = proc.stdout + proc.stderr
        if proc.returncode != 0 and ("cannot open display" in out.lower()
                                     or "glfw" in out.lower() and not log.exists()):
            pytest.skip(f"no usable X display for the viewer: {out.strip().splitlines()[-1:]}")
        assert proc.returncode == 0 and log.exists(), out[-3000:]
        doc = json.loads(log.read_text())
        assert doc.get("finished") and "exception" not in doc, doc.get("exception")
        assert not doc.get("failed_clicks") and doc["errors"] == [], (doc.get("failed_clicks"), doc["errors"])
        return doc, shot

    return run

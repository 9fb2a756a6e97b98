"""The interactive viewer: an imgui-bundle window with the scene and docked panels.

``run_viewer(files)`` opens it (see app.py); :class:`AppState` (state.py) is the single state object;
panels (panels/) draw from and edit it; navigation is in input.py, picking in picking.py; long work runs as
jobs (app/jobs.py). Importing this package does not import imgui; its modules do.
"""
from __future__ import annotations

__all__ = ["run_viewer", "AppState"]


def run_viewer(*args, **kw):
    from .app import run_viewer as _run
    return _run(*args, **kw)


def __getattr__(name):
    if name == "AppState":
        from .state import AppState
        return AppState
    raise AttributeError(name)

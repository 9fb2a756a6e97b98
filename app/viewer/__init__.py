"""The interactive viewer: an imgui-bundle window with the scene and docked panels.

``run_viewer(files)`` opens it (see app.py). :class:`AppState` (state.py) is the model: layers, settings,
camera, the panels' options (options.py: dataclasses of values), the camera path, messages and jobs.
The window's GL handles, dialogs and caches are a separate :class:`ViewRuntime` (runtime.py) owned by the
runner. Everything the panels (panels/), the keyboard shortcuts (input.py) and the scripted scenarios
(scenario.py) do beyond editing a value is a command (commands.py: open, save, cut, iso-surface, select,
estimate normals, record keyframe, ...), a plain function of the AppState that runs without a window;
long work runs as jobs (app/jobs.py). Importing this package does not import imgui; the GUI modules do.
"""
from __future__ import annotations

__all__ = ["run_viewer", "AppState"]


def run_viewer(*args, **kw) -> int:
    """Open the viewer window and return when it closes: :func:`splatview.app.viewer.app.run_viewer`
    (imported on the call, so importing this package loads no imgui).

    Parameters
    ----------
    *args, **kw
        Those of :func:`splatview.app.viewer.app.run_viewer` (``files``, ``layers``, ``demo``, ``size``,
        ``screenshot``, ``up``, ``settings``, ...).

    Returns
    -------
    int
        The exit code.
    """
    from .app import run_viewer as _run
    return _run(*args, **kw)


def __getattr__(name):
    if name == "AppState":
        from .state import AppState
        return AppState
    raise AttributeError(name)

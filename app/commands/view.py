"""``splatview view [FILE...] [--size WxH] [--screenshot OUT.png] [--frames N]``: the interactive viewer.

With no files it shows the built-in demo scene. With no display (no ``$DISPLAY`` / ``$WAYLAND_DISPLAY``, or
GLFW cannot initialise) it renders the files (or the demo) headless to a PNG instead and prints
``no display: rendered <path>`` (default ``./splatview-demo.png``, or ``--screenshot``'s path).
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ..cli import CLIError
from ._common import parse_size

DEFAULT_FALLBACK = "splatview-demo.png"


def register(sub) -> None:
    """Add the ``view`` subcommand.

    Parameters
    ----------
    sub : argparse subparsers action
        What ``ArgumentParser.add_subparsers()`` returned.
    """
    p = sub.add_parser("view", help="open the interactive viewer (no files: the demo scene)")
    p.add_argument("files", nargs="*", help="datasets to open (any readable format)")
    p.add_argument("--size", type=parse_size, default=(1280, 800), help="window size WxH (default 1280x800)")
    p.add_argument("--screenshot", metavar="OUT.png",
                   help="save the window (scene and panels) after --frames frames and exit")
    p.add_argument("--frames", type=int, default=10, help="frames drawn before --screenshot (default 10)")
    p.add_argument("--up", choices=("x", "-x", "y", "-y", "z", "-z"), default="z",
                   help="world axis shown upward (y for the Stanford scans)")
    p.add_argument("--test-script", help=argparse.SUPPRESS)
    p.add_argument("--test-file", action="append", default=[], help=argparse.SUPPRESS)
    p.add_argument("--test-log", help=argparse.SUPPRESS)
    p.set_defaults(func=run)


def display_available() -> tuple[bool, str]:
    """Whether a window can be opened: on Linux ``$DISPLAY`` or ``$WAYLAND_DISPLAY`` must be set, and GLFW
    must initialise.

    Returns
    -------
    (bool, str)
        The answer and, when it is False, why (empty when True).
    """
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return False, "no $DISPLAY"
    try:
        import glfw
        if not glfw.init():
            return False, "glfw cannot initialise"
        glfw.terminate()
    except Exception as exc:  # noqa: BLE001 - any glfw failure means no display: render headless
        return False, f"glfw unavailable ({exc})"
    return True, ""


def headless_fallback(args) -> int:
    """Render the files (or the demo scene without files) headless to a PNG and print its absolute path.

    Parameters
    ----------
    args : argparse.Namespace
        ``files``, ``size``, ``up`` and ``screenshot`` (the PNG path; default ``splatview-demo.png`` in
        the current folder).

    Returns
    -------
    int
        0.
    """
    from ..api import render_image
    from ..scene import Layer
    from ._common import read_dataset
    from .render import _save_png
    if args.files:
        layers = [Layer(Path(f).name, read_dataset(f)) for f in args.files]
    else:
        from ..demo import demo_layers
        layers = demo_layers()
    out = Path(args.screenshot or DEFAULT_FALLBACK)
    img = render_image(layers, size=args.size, up=args.up)
    _save_png(out, img)
    print(f"no display: rendered {out.resolve()}")
    return 0


def run(args) -> int:
    """Open the interactive viewer on the files (the demo scene without files), or render headless when no
    display is available (:func:`headless_fallback`).

    Parameters
    ----------
    args : argparse.Namespace
        ``files``, ``size``, ``screenshot``, ``frames``, ``up`` and the hidden test options.

    Returns
    -------
    int
        The viewer's exit status, or the fallback's 0.

    Raises
    ------
    CLIError
        For ``--frames`` below 1, a ``--screenshot`` that is not a ``.png``, or a file that does not exist.
    """
    if args.frames < 1:
        raise CLIError(f"--frames must be >= 1, got {args.frames}")
    if args.screenshot and Path(args.screenshot).suffix.lower() != ".png":
        raise CLIError(f"{args.screenshot}: --screenshot must be a .png")
    for f in args.files:
        if not Path(f).exists():
            raise CLIError(f"{f}: no such file")
    ok, why = display_available()
    if not ok:
        return headless_fallback(args)
    from ..viewer.app import run_viewer
    scenario_args = {"files": list(args.test_file)} if args.test_script else None
    return run_viewer(args.files, demo=not args.test_script, size=args.size, screenshot=args.screenshot,
                      frames=args.frames, scenario=args.test_script, scenario_args=scenario_args,
                      log_path=args.test_log, up=args.up)

"""The ``splatview`` command line.

``splatview`` with no arguments opens the viewer on the built-in demo scene (with no display it renders
the demo headless to a PNG and prints where). Errors print one line to stderr and exit non-zero;
``--debug`` shows the traceback.
"""
from __future__ import annotations

import argparse
import importlib
import re
import sys

from splatview.algorithms.core.datasets import DatasetError
from splatview.algorithms.core.progress import Cancelled


class CLIError(Exception):
    """A user-facing error from a command (bad arguments, missing files)."""


#: an argument that starts like a negative number (``-5``, ``-.5``, ``-1e3``, ``-60,25,2.6``, ``-1:4``) is a value,
#: never an option: no option of this command line starts with a dash and a digit
_NEGATIVE_NUMBER = re.compile(r"^-\.?\d")


class _Parser(argparse.ArgumentParser):
    """Argument errors print one line (no usage block) and exit with code 2. Values may start with a minus
    sign: ``--camera -60,25,2.6`` and ``--plane -1,0,0,-5`` read like ``--camera=-60,25,2.6`` (argparse alone
    takes only a single plain negative number such as ``-5`` for a value)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER     # also used by the subcommands' parsers

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``splatview`` parser with one subcommand per module of
    :data:`splatview.app.commands.MODULES` (each module's ``register`` adds it; a module not present is
    left out).

    Returns
    -------
    argparse.ArgumentParser
        Argument errors print one line and exit with code 2; values may start with a minus sign.
    """
    from .commands import MODULES

    p = _Parser(prog="splatview", description="GPU splat viewer and scientific-visualization toolkit")
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for name in MODULES:
        try:
            mod = importlib.import_module(f"splatview.app.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"splatview.app.commands.{name}":
                continue  # command not built yet
            raise
        mod.register(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    """Run the command line: parse ``argv``, run the subcommand (``view`` when there are no arguments
    besides ``--debug``) and turn errors into one line on stderr.

    Parameters
    ----------
    argv : list of str, optional
        The arguments without the program name; None reads ``sys.argv[1:]``.

    Returns
    -------
    int
        The exit status: the subcommand's (0 when it returns None), argparse's (2 for argument errors, 0
        for ``--help``), 2 for no command, 1 for a data, value, file or runtime error, 130 when interrupted
        or cancelled, 3 for any other exception. With ``--debug`` errors other than those of argparse,
        interruption and cancellation propagate with their traceback.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    if not debug:       # library and numpy warnings as one line each, without the source line
        import warnings
        def one_line(message, category, *a, **k) -> str:
            text = str(message).strip()
            return f"splatview: warning: {text.splitlines()[0] if text else category.__name__}\n"
        warnings.formatwarning = one_line
    try:
        parser = build_parser()
        if not [a for a in argv if a != "--debug"]:
            argv = argv + ["view"]
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help()
            return 2
        return int(args.func(args) or 0)
    except SystemExit as exc:  # argparse
        return int(exc.code or 0) if isinstance(exc.code, int) else 2
    except KeyboardInterrupt:
        print("splatview: interrupted", file=sys.stderr)
        return 130
    except Cancelled:
        print("splatview: cancelled", file=sys.stderr)
        return 130
    except (DatasetError, CLIError, ValueError, OSError, RuntimeError) as exc:
        if debug:
            raise
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        print(f"splatview: error: {msg}", file=sys.stderr)
        return 1
    except Exception as exc:
        if debug:
            raise
        print(f"splatview: internal error: {type(exc).__name__}: {exc} (run with --debug for details)", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())

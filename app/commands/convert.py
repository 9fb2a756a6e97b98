"""``splatview convert IN OUT``: read any supported format and write another (by extension)."""
from __future__ import annotations

from splatview.algorithms import io

from ._common import read_dataset


def register(sub) -> None:
    """Add the ``convert`` subcommand.

    Parameters
    ----------
    sub : argparse subparsers action
        What ``ArgumentParser.add_subparsers()`` returned.
    """
    p = sub.add_parser("convert", help="convert between file formats")
    p.add_argument("input")
    p.add_argument("output")
    p.set_defaults(func=run)


def run(args) -> int:
    """Read ``args.input``, write it to ``args.output`` (format by extension) and print what was written.

    Parameters
    ----------
    args : argparse.Namespace
        ``input`` and ``output`` paths.

    Returns
    -------
    int
        0.
    """
    ds = read_dataset(args.input)

    io.write(args.output, ds)
    print(f"wrote {args.output} ({type(ds).__name__}, {ds.n_points} points)")
    return 0

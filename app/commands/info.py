"""``splatview info FILE [--json]``: type, counts, bounds, grid dims/spacing and attributes."""
from __future__ import annotations

import json

from splatview.algorithms.core.datasets import describe

from ._common import read_dataset


def register(sub) -> None:
    """Add the ``info`` subcommand.

    Parameters
    ----------
    sub : argparse subparsers action
        What ``ArgumentParser.add_subparsers()`` returned.
    """
    p = sub.add_parser("info", help="describe a dataset file")
    p.add_argument("file")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    """Print :func:`~splatview.algorithms.core.datasets.describe` of ``args.file``: one JSON object with
    ``args.json``, else readable lines (type, counts, bounds, dims, spacing, attributes with ranges).

    Parameters
    ----------
    args : argparse.Namespace
        ``file`` and the ``json`` flag.

    Returns
    -------
    int
        0.
    """
    ds = read_dataset(args.file)

    d = describe(ds)
    if args.json:
        print(json.dumps(d))
        return 0
    print(f"{args.file}: {d['type']}")
    print(f"  points: {d['points']}")
    if d["faces"]:
        print(f"  faces:  {d['faces']}")
    if d["cells"] and not d["faces"]:
        print(f"  cells:  {d['cells']}")
    lo, hi = d["bounds"]
    print("  bounds: " + ", ".join(f"{a:.6g}..{b:.6g}" for a, b in zip(lo, hi)))
    if d["dims"]:
        print(f"  dims:   {' x '.join(str(x) for x in d['dims'])}")
    if d["spacing"]:
        print(f"  spacing: {', '.join(f'{s:.6g}' for s in d['spacing'])}")
    for a in d["attributes"]:
        rng = "" if a["range"] is None else f" range {a['range'][0]:.6g}..{a['range'][1]:.6g}"
        print(f"  {a['association']} attribute {a['name']!r}: {a['dtype']} x{a['components']}{rng}")
    return 0

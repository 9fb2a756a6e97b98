"""``splatview cut VOLUME -o OUT`` with one of ``--brick``, ``--slice``, ``--plane``, ``--sphere``,
``--cylinder``, ``--quadric``, ``--box``, ``--iso`` or ``--probe``.

Index extents are inclusive point indices; implicit functions are in world units. The output
format follows the extension of OUT (``.vti`` / ``.nrrd`` for grids, ``.vtu`` for unstructured grids,
``.ply`` / ``.vtp`` for triangle meshes, ...).
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from splatview.algorithms import io
from splatview.algorithms.core.datasets import DatasetError, Grid

from ._common import TerminalProgress, parse_floats, read_dataset


def _parse_brick(text: str):
    parts = text.split(",")
    if len(parts) not in (3, 4):
        raise argparse.ArgumentTypeError(f"--brick must look like I0:I1,J0:J1,K0:K1[,STRIDE], got {text!r}")
    ext = []
    try:
        for p in parts[:3]:
            lo, hi = p.split(":")
            ext.append((int(lo), int(hi)))
        stride = 1
        if len(parts) == 4:
            s = [int(x) for x in parts[3].split(":")]
            if len(s) not in (1, 3):
                raise ValueError
            stride = s[0] if len(s) == 1 else tuple(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--brick must look like I0:I1,J0:J1,K0:K1[,STRIDE], got {text!r}") from None
    return ext, stride


def _parse_slice(text: str):
    out = {}
    for part in text.split(","):
        if "=" not in part:
            raise argparse.ArgumentTypeError(f"--slice must look like x=I (or y=J, z=K, t=T), got {text!r}")
        ax, val = part.split("=", 1)
        ax = ax.strip().lower()
        if ax not in ("x", "y", "z", "t"):
            raise argparse.ArgumentTypeError(f"--slice axis must be x, y, z or t, got {ax!r}")
        if ax in out:
            raise argparse.ArgumentTypeError(f"--slice: axis {ax!r} given twice in {text!r}")
        val = val.strip()
        if val != "middle":
            try:
                val = int(val)
            except ValueError:
                raise argparse.ArgumentTypeError(f"--slice index must be an integer or 'middle', got {val!r}") from None
        out[ax] = val
    return out


def register(sub) -> None:
    """Add the ``cut`` subcommand (exactly one of the cut options is required).

    Parameters
    ----------
    sub : argparse subparsers action
        What ``ArgumentParser.add_subparsers()`` returned.
    """
    p = sub.add_parser("cut", help="brick, slice, implicit-function cut, iso-contour or probe of a dataset")
    p.add_argument("input", metavar="VOLUME")
    p.add_argument("-o", "--output", required=True, metavar="OUT")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--brick", type=_parse_brick, metavar="I0:I1,J0:J1,K0:K1[,STRIDE]",
                   help="inclusive index extents, optional stride (S or SX:SY:SZ)")
    g.add_argument("--slice", type=_parse_slice, metavar="x=I|y=J|z=K|t=T",
                   help="fix one axis (two, comma-separated, give a curve); index or 'middle'")
    g.add_argument("--plane", type=parse_floats(4, "--plane"), metavar="A,B,C,D", help="cut by Ax+By+Cz+D = 0")
    g.add_argument("--sphere", type=parse_floats(4, "--sphere"), metavar="CX,CY,CZ,R")
    g.add_argument("--cylinder", type=parse_floats(7, "--cylinder"), metavar="CX,CY,CZ,AX,AY,AZ,R")
    g.add_argument("--quadric", type=parse_floats(10, "--quadric"), metavar="a0,...,a9",
                   help="a0x²+a1y²+a2z²+a3xy+a4yz+a5xz+a6x+a7y+a8z+a9 = 0")
    g.add_argument("--box", type=parse_floats(6, "--box"), metavar="X0,Y0,Z0,X1,Y1,Z1")
    g.add_argument("--iso", type=float, metavar="VALUE", help="iso-contour of --scalar at VALUE")
    g.add_argument("--probe", metavar="TARGET_FILE", help="resample VOLUME's attributes on TARGET_FILE")
    p.add_argument("--scalar", help="scalar for --iso (default: the only scalar)")
    p.add_argument("--at", choices=("points", "cells"), default="points",
                   help="--probe at target points or cell centers")
    p.add_argument("--time", type=int, default=None, metavar="T", help="time step for time-dependent data")
    p.add_argument("--clamp", action="store_true", help="clamp --brick extents into the grid instead of failing")
    p.set_defaults(func=run)


def _empty_note(ds, out, args, fn) -> str | None:
    """Why an iso-contour / implicit cut / probe came out empty (None when it did not)."""
    from splatview.algorithms.extract import cutting

    if args.probe is not None:
        v = out.point_data.get("valid", out.cell_data.get("valid"))
        if v is not None and v.size and not np.any(v):
            return f"no location of {args.probe} lies inside {args.input}: every value is NaN (valid = 0)"
        return None
    if out.n_cells or (args.iso is None and fn is None):
        return None
    if args.iso is not None:
        name = args.scalar or ds.default_scalar()
        a = ds.attribute(name)[1]
        return (f"the contour is empty: {name!r} ranges over [{float(np.min(a)):.6g}, {float(np.max(a)):.6g}] "
                f"and never crosses {args.iso:g}")
    phi = cutting.evaluate_implicit(ds, fn)
    return (f"the cut is empty: {fn!r} ranges over [{float(phi.min()):.6g}, {float(phi.max()):.6g}] on the data "
            "and never crosses 0 (the surface misses the dataset)")


def run(args) -> int:
    """Run the chosen cut on ``args.input`` and write the result to ``args.output``; an empty result is
    written too, with a note on stderr saying why it is empty.

    Parameters
    ----------
    args : argparse.Namespace
        ``input``, ``output``, one of ``brick``, ``slice``, ``plane``, ``sphere``, ``cylinder``,
        ``quadric``, ``box``, ``iso``, ``probe``, and ``scalar``, ``at``, ``time``, ``clamp``.

    Returns
    -------
    int
        0.

    Raises
    ------
    DatasetError
        For ``--scalar`` without ``--iso``, ``--brick`` / ``--slice`` on a dataset that is not a structured
        grid, an output format that cannot hold the result (checked before the work), and the
        algorithms' own input errors.
    """
    from splatview.algorithms.extract import cutting, implicit
    from splatview.algorithms.extract.contour import isosurface
    from splatview.algorithms.extract.probe import probe

    if args.scalar is not None and args.iso is None:
        raise DatasetError("--scalar only applies to --iso (implicit cuts, bricks, slices and probes carry "
                           "every attribute)")
    ds = read_dataset(args.input)
    target = read_dataset(args.probe) if args.probe is not None else None
    if args.brick is not None or args.slice is not None:
        kind = io.kind_of(ds)
    elif target is not None:
        kind = io.kind_of(target)
    else:     # contours: surfaces of volumes, curves (line cells) of surfaces and slices
        from splatview.algorithms.extract.contour import contour_kind
        kind = "cells" if contour_kind(ds) == "lines" else "surface"
    io.check_output(args.output, kind)         # before the work, not after it
    bar = TerminalProgress("cut")
    fn = None
    if args.brick is not None or args.slice is not None:
        if not isinstance(ds, Grid):
            raise DatasetError(f"{args.input}: --brick and --slice need a structured grid, got {type(ds).__name__}")
        if args.brick is not None:
            ext, stride = args.brick
            out = cutting.extract_brick(ds, *ext, stride=stride, clamp=args.clamp)
        else:
            out = cutting.slice_axes(ds, args.slice)
    elif target is not None:
        out = probe(ds, target, at=args.at, time_index=args.time, progress=bar)
    elif args.iso is not None:
        out = isosurface(ds, args.scalar, args.iso, time_index=args.time, progress=bar)
    else:
        if args.plane is not None:
            fn = implicit.Plane(*args.plane)
        elif args.sphere is not None:
            fn = implicit.Sphere(args.sphere[:3], args.sphere[3])
        elif args.cylinder is not None:
            fn = implicit.Cylinder(args.cylinder[:3], args.cylinder[3:6], args.cylinder[6])
        elif args.quadric is not None:
            fn = implicit.Quadric(*args.quadric)
        else:
            fn = implicit.Box(args.box[:3], args.box[3:])
        out = cutting.cut(ds, fn, time_index=args.time, progress=bar)
    bar.done()
    io.write(args.output, out)
    extra = f", dims {'x'.join(map(str, out.dims))}" if isinstance(out, Grid) else ""
    print(f"wrote {args.output} ({type(out).__name__}, {out.n_points} points, {out.n_cells} cells{extra})")
    note = _empty_note(ds, out, args, fn)
    if note:
        print(f"splatview: note: {note}", file=sys.stderr)
    return 0

"""``splatview transform IN -o OUT (--matrix M00 .. M33 | --translate X Y Z | --rotate AX AY AZ DEG |
--scale S | --scale SX SY SZ | --taper AXIS FACTOR | --twist AXIS DEG | --bend AXIS DEG |
--warp ATTRIBUTE [--factor F]) [--center X Y Z]`` (numbers separated by spaces or commas): move the points of
any dataset (cells and attributes untouched): an affine map (a row-major 4x4 matrix, a translation, a rotation
about an axis through ``--center``, a uniform or per-axis scale), a taper, twist or bend along an axis, or a
warp along the vertex normals by a scalar attribute (or by a 3-vector attribute) times ``--factor``. An image
rotated off its axes becomes a structured grid. Prints the transform, the counts and how far the points moved.
See :mod:`splatview.algorithms.mesh.transforms`."""
from __future__ import annotations

import argparse

import numpy as np

from splatview.algorithms import io
from splatview.algorithms.core.datasets import DatasetError

from ._common import read_dataset
from ._mesh import number

AXES = ("x", "y", "z")


def _numbers(option: str):
    """An argparse ``type`` for one token of a multi-number option: numbers separated by commas (the
    tokens of ``--translate -1 0 2.5`` and of ``--translate=-1,0,2.5`` alike)."""
    def parse(text: str) -> tuple[float, ...]:
        try:
            return tuple(float(x) for x in text.split(",") if x.strip())
        except ValueError:
            raise argparse.ArgumentTypeError(f"{option} takes numbers, got {text!r}") from None
    return parse


def _flat(values, option: str, counts: tuple[int, ...]) -> list[float]:
    """The numbers of a multi-number option's tokens, checked against the counts it takes."""
    flat = [float(x) for token in values for x in token]
    if len(flat) not in counts:
        want = " or ".join(str(c) for c in counts)
        raise DatasetError(f"{option} takes {want} numbers, got {len(flat)}")
    return flat


def _axis_and(values, what: str) -> tuple[str, float]:
    """``AXIS VALUE`` (two tokens, or one ``AXIS,VALUE``) of --taper / --twist / --bend."""
    words = [w for token in values for w in token.split(",") if w.strip()]
    if len(words) != 2:
        raise DatasetError(f"--{what} takes an axis and a number (e.g. --{what} z 0.5), got {' '.join(values)!r}")
    axis, value = words
    if axis.lower() not in AXES:
        raise DatasetError(f"--{what}: the axis must be x, y or z, got {axis!r}")
    try:
        return axis.lower(), float(value)
    except ValueError:
        raise DatasetError(f"--{what}: expected an axis and a number, got {value!r}") from None


def register(sub) -> None:
    """Add the ``transform`` subcommand.

    Parameters
    ----------
    sub : argparse subparsers action
        What ``ArgumentParser.add_subparsers()`` returned.
    """
    p = sub.add_parser("transform", help="move the points of any dataset: affine, taper, twist, bend, warp",
                       description="Transforms move points only; cells and attributes are kept.")
    p.add_argument("input", metavar="IN", help="any dataset")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="output file")
    kind = p.add_mutually_exclusive_group(required=True)
    for option, metavar, text in (
            ("--matrix", "M", "a 4x4 matrix, row by row (16 numbers)"),
            ("--translate", "X", "X Y Z"),
            ("--rotate", "AX", "AX AY AZ DEG: rotation by DEG degrees about the axis (AX, AY, AZ) through --center"),
            ("--scale", "S", "one factor, or three (SX SY SZ), about --center")):
        kind.add_argument(option, nargs="+", type=_numbers(option), metavar=metavar,
                          help=text + " (spaces or commas between the numbers)")
    kind.add_argument("--taper", nargs="+", metavar="AXIS FACTOR",
                      help="cross-sections scaled linearly along AXIS, by FACTOR at its far end")
    kind.add_argument("--twist", nargs="+", metavar="AXIS DEG", help="rotation about AXIS growing to DEG over the "
                                                                      "extent")
    kind.add_argument("--bend", nargs="+", metavar="AXIS DEG", help="bend along AXIS by DEG over the extent")
    kind.add_argument("--warp", metavar="ATTRIBUTE", help="displace by a scalar (along the normals) or 3-vector "
                                                          "point attribute times --factor")
    p.add_argument("--factor", type=number("--factor"), default=None, metavar="F", help="with --warp (default 1)")
    p.add_argument("--center", nargs="+", type=_numbers("--center"), default=None, metavar="X",
                   help="X Y Z: with --rotate / --scale, the fixed point (default the origin)")
    p.set_defaults(func=run)


def _request(args) -> tuple[str, dict]:
    if args.factor is not None and args.warp is None:
        raise DatasetError("--factor goes with --warp (the taper factor is --taper AXIS FACTOR)")
    if args.center is not None and args.rotate is None and args.scale is None:
        raise DatasetError("--center goes with --rotate or --scale")
    center = None if args.center is None else tuple(_flat(args.center, "--center", (3,)))
    if args.matrix is not None:
        return "matrix", {"matrix": _flat(args.matrix, "--matrix", (16,))}
    if args.translate is not None:
        return "translate", {"translate": _flat(args.translate, "--translate", (3,))}
    if args.rotate is not None:
        return "rotate", {"rotate": _flat(args.rotate, "--rotate", (4,)), "center": center}
    if args.scale is not None:
        return "scale", {"scale": _flat(args.scale, "--scale", (1, 3)), "center": center}
    if args.warp is not None:
        return "warp", {"attribute": args.warp, "factor": args.factor}
    for kind in ("taper", "twist", "bend"):
        values = getattr(args, kind)
        if values is not None:
            axis, value = _axis_and(values, kind)
            return kind, {"axis": axis, ("factor" if kind == "taper" else "angle"): value}
    raise argparse.ArgumentTypeError("give one transform")       # unreachable: the group is required


def run(args) -> int:
    """Transform ``args.input`` and write it to ``args.output``.

    Parameters
    ----------
    args : argparse.Namespace
        ``input``, ``output`` and one of ``matrix``, ``translate``, ``rotate``, ``scale``, ``taper``,
        ``twist``, ``bend``, ``warp`` (with ``factor``), and ``center``.

    Returns
    -------
    int
        0.

    Raises
    ------
    DatasetError
        For bad values, an unknown attribute, an output format that cannot hold the result.
    """
    from splatview.algorithms.mesh.operations import describe_values, run_transform
    kind, values = _request(args)
    ds = read_dataset(args.input)
    result = run_transform(ds, kind, **values)
    out = result.mesh
    io.check_output(args.output, io.kind_of(out))
    print(f"transform {kind}: {describe_values(result)}")
    io.write(args.output, out)
    print(f"wrote {args.output} ({type(out).__name__}, {out.n_points:,} points, {out.n_cells:,} cells)")
    moved = np.linalg.norm(np.asarray(out.points, np.float64) - np.asarray(ds.points, np.float64), axis=1) \
        if out.n_points == ds.n_points else np.zeros(0)
    if len(moved):
        print(f"points moved by {moved.min():.4g} .. {moved.max():.4g} (mean {moved.mean():.4g})")
    print(f"time {result.seconds:.2f} s")
    return 0

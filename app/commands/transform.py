"""``splatview transform IN -o OUT (--matrix M00 .. M33 | --translate X Y Z | --rotate AX AY AZ DEG |
--scale S | --scale SX SY SZ | --taper AXIS FACTOR | --twist AXIS DEG | --bend AXIS DEG |
--warp ATTRIBUTE [--factor F]) [--center X Y Z]``: move the points of any dataset (cells and attributes
untouched): an affine map (a row-major 4x4 matrix, a translation, a rotation about an axis through
``--center``, a uniform or per-axis scale), a taper, twist or bend along an axis, or a warp along the vertex
normals by a scalar attribute (or by a 3-vector attribute) times ``--factor``. An image rotated off its axes
becomes a structured grid. Prints the transform, the counts and how far the points moved. See
:mod:`splatview.algorithms.mesh.transforms`."""
from __future__ import annotations

import argparse

import numpy as np

from splatview.algorithms import io
from splatview.algorithms.core.datasets import DatasetError

from ._common import read_dataset
from ._mesh import number

AXES = ("x", "y", "z")


def _axis_and(what: str):
    def parse(values: list[str]) -> tuple[str, float]:
        axis, value = values
        if axis.lower() not in AXES:
            raise DatasetError(f"--{what}: the axis must be x, y or z, got {axis!r}")
        try:
            return axis.lower(), float(value)
        except ValueError:
            raise DatasetError(f"--{what}: expected AXIS and a number, got {value!r}") from None
    return parse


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
    f = number
    kind.add_argument("--matrix", nargs=16, type=f("--matrix"), metavar="M", help="a 4x4 matrix, row by row")
    kind.add_argument("--translate", nargs=3, type=f("--translate"), metavar=("X", "Y", "Z"))
    kind.add_argument("--rotate", nargs=4, type=f("--rotate"), metavar=("AX", "AY", "AZ", "DEG"),
                      help="rotation by DEG degrees about the axis (AX, AY, AZ) through --center")
    kind.add_argument("--scale", nargs="+", type=f("--scale"), metavar="S",
                      help="one factor, or three (SX SY SZ), about --center")
    kind.add_argument("--taper", nargs=2, metavar=("AXIS", "FACTOR"),
                      help="cross-sections scaled linearly along AXIS, by FACTOR at its far end")
    kind.add_argument("--twist", nargs=2, metavar=("AXIS", "DEG"), help="rotation about AXIS growing to DEG over "
                                                                         "the extent")
    kind.add_argument("--bend", nargs=2, metavar=("AXIS", "DEG"), help="bend along AXIS by DEG over the extent")
    kind.add_argument("--warp", metavar="ATTRIBUTE", help="displace by a scalar (along the normals) or 3-vector "
                                                          "point attribute times --factor")
    p.add_argument("--factor", type=f("--factor"), default=None, metavar="F", help="with --warp (default 1)")
    p.add_argument("--center", nargs=3, type=f("--center"), default=None, metavar=("X", "Y", "Z"),
                   help="with --rotate / --scale: the fixed point (default the origin)")
    p.set_defaults(func=run)


def _request(args) -> tuple[str, dict]:
    if args.factor is not None and args.warp is None:
        raise DatasetError("--factor goes with --warp (the taper factor is --taper AXIS FACTOR)")
    if args.center is not None and args.rotate is None and args.scale is None:
        raise DatasetError("--center goes with --rotate or --scale")
    center = None if args.center is None else tuple(args.center)
    if args.matrix is not None:
        return "matrix", {"matrix": args.matrix}
    if args.translate is not None:
        return "translate", {"translate": args.translate}
    if args.rotate is not None:
        return "rotate", {"rotate": args.rotate, "center": center}
    if args.scale is not None:
        if len(args.scale) not in (1, 3):
            raise DatasetError(f"--scale takes one factor or three (SX SY SZ), got {len(args.scale)}")
        return "scale", {"scale": args.scale, "center": center}
    if args.warp is not None:
        return "warp", {"attribute": args.warp, "factor": args.factor}
    for kind in ("taper", "twist", "bend"):
        values = getattr(args, kind)
        if values is not None:
            axis, value = _axis_and(kind)(values)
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

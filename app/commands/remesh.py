"""``splatview remesh IN -o OUT (--edge-length L | --size-field curvature|SCALAR) [--iterations N]
[--feature-angle DEG]``: isotropic remeshing toward a target edge length (default: the input's mean edge
length, printed) or a size field from the curvature or a point attribute: long edges split, short ones
collapsed, flips toward valence 6, tangential relaxation and projection back onto the input, feature edges
kept. Prints the values used, the counts and metrics before and after (minimum angle, Hausdorff distance) and
the time. See :mod:`splatview.algorithms.mesh.remesh`."""
from __future__ import annotations

from ._mesh import number, run_and_report


def register(sub) -> None:
    """Add the ``remesh`` subcommand.

    Parameters
    ----------
    sub : argparse subparsers action
        What ``ArgumentParser.add_subparsers()`` returned.
    """
    p = sub.add_parser("remesh", help="isotropic remeshing of a triangle mesh toward an edge length or size field",
                       description="Split, collapse, flip, relax and project toward near-equilateral triangles.")
    p.add_argument("input", metavar="IN", help="a triangle mesh")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="output mesh (e.g. .ply)")
    size = p.add_mutually_exclusive_group()
    size.add_argument("--edge-length", type=number("--edge-length"), default=None, metavar="L",
                      help="target edge length (default: the input's mean edge length)")
    size.add_argument("--size-field", default=None, metavar="curvature|SCALAR",
                      help="target lengths from the curvature or a point attribute")
    p.add_argument("--iterations", type=number("--iterations", int), default=None, metavar="N",
                   help="remeshing rounds (default 10)")
    p.add_argument("--feature-angle", type=number("--feature-angle"), default=None, metavar="DEG",
                   help="dihedral angle above which an edge is kept (default 45)")
    p.set_defaults(func=run)


def run(args) -> int:
    """Remesh ``args.input`` and write it to ``args.output``.

    Parameters
    ----------
    args : argparse.Namespace
        ``input``, ``output``, ``edge_length``, ``size_field``, ``iterations``, ``feature_angle``.

    Returns
    -------
    int
        0.

    Raises
    ------
    DatasetError
        For an input that is not a triangle mesh, bad values or a result too large, an unknown attribute.
    """
    return run_and_report(args, "remesh", "remesh", {
        "edge_length": args.edge_length, "size_field": args.size_field, "iterations": args.iterations,
        "feature_angle": args.feature_angle})

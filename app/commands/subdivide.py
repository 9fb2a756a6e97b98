"""``splatview subdivide IN -o OUT --levels N [--adaptive curvature|SCALAR --threshold T]``: Loop subdivision
(every face split in four per level, point attributes interpolated by the Loop stencils), or adaptive
refinement where the curvature (largest absolute principal curvature) or a point attribute exceeds
``--threshold`` (default: its 75th percentile, printed), kept conforming. Prints the values used, the counts and
metrics before and after and the time. See :mod:`splatview.algorithms.mesh.subdivide`."""
from __future__ import annotations

from splatview.algorithms.core.datasets import DatasetError

from ._mesh import number, run_and_report


def register(sub) -> None:
    """Add the ``subdivide`` subcommand.

    Parameters
    ----------
    sub : argparse subparsers action
        What ``ArgumentParser.add_subparsers()`` returned.
    """
    p = sub.add_parser("subdivide", help="Loop subdivision or adaptive refinement of a triangle mesh",
                       description="Loop subdivision (x4 faces per level) or adaptive refinement by curvature "
                                   "or a point attribute.")
    p.add_argument("input", metavar="IN", help="a triangle mesh")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="output mesh (e.g. .ply)")
    p.add_argument("--levels", type=number("--levels", int), default=1, metavar="N", help="levels (default 1)")
    p.add_argument("--adaptive", default=None, metavar="curvature|SCALAR",
                   help="refine only where the curvature (largest |principal curvature|) or this point "
                        "attribute exceeds --threshold")
    p.add_argument("--threshold", type=number("--threshold"), default=None, metavar="T",
                   help="with --adaptive: the value above which faces are split (default: its 75th percentile)")
    p.set_defaults(func=run)


def run(args) -> int:
    """Subdivide ``args.input`` and write it to ``args.output``.

    Parameters
    ----------
    args : argparse.Namespace
        ``input``, ``output``, ``levels``, ``adaptive``, ``threshold``.

    Returns
    -------
    int
        0.

    Raises
    ------
    DatasetError
        For an input that is not a triangle mesh, levels out of range or a result too large, an unknown
        attribute, ``--threshold`` without ``--adaptive``.
    """
    if args.threshold is not None and args.adaptive is None:
        raise DatasetError("subdivide: --threshold needs --adaptive curvature|SCALAR")
    if args.adaptive is None:
        return run_and_report(args, "subdivide", "subdivide", {"levels": args.levels})
    return run_and_report(args, "subdivide", "adaptive",
                          {"by": args.adaptive, "threshold": args.threshold, "levels": args.levels},
                          label="subdivide adaptive")

"""``splatview smooth IN -o OUT --method laplacian|cotan|taubin|curvature --iterations N [--k K] [--mu MU]
[--boundary fixed|smooth]``: mesh smoothing that moves vertices only (faces and attributes kept): Laplacian
with uniform or cotangent weights, Taubin's non-shrinking lambda|mu, or curvature-weighted diffusion that keeps
creases. Prints the values used, the counts and metrics before and after (with the Hausdorff distance the
vertices moved) and the time. See :mod:`splatview.algorithms.mesh.smoothing`."""
from __future__ import annotations

from splatview.algorithms.core.datasets import DatasetError

from ._mesh import number, run_and_report

METHODS = ("laplacian", "cotan", "taubin", "curvature")


def register(sub) -> None:
    """Add the ``smooth`` subcommand.

    Parameters
    ----------
    sub : argparse subparsers action
        What ``ArgumentParser.add_subparsers()`` returned.
    """
    p = sub.add_parser("smooth", help="smooth a triangle mesh (Laplacian, cotangent, Taubin, curvature-weighted)",
                       description="Smoothing moves the vertices; faces and attributes are kept.")
    p.add_argument("input", metavar="IN", help="a triangle mesh")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="output mesh (e.g. .ply)")
    p.add_argument("--method", choices=METHODS, required=True)
    p.add_argument("--iterations", type=number("--iterations", int), default=None, metavar="N",
                   help="smoothing steps (default 10)")
    p.add_argument("--k", type=number("--k"), default=None, metavar="K", help="diffusivity per step (default 0.5)")
    p.add_argument("--mu", type=number("--mu"), default=None, metavar="MU",
                   help="taubin: the negative step (default from k)")
    p.add_argument("--boundary", choices=("fixed", "smooth"), default=None,
                   help="boundary vertices fixed (default) or smoothed along the boundary")
    p.set_defaults(func=run)


def run(args) -> int:
    """Smooth ``args.input`` and write it to ``args.output``.

    Parameters
    ----------
    args : argparse.Namespace
        ``input``, ``output``, ``method``, ``iterations``, ``k``, ``mu``, ``boundary``.

    Returns
    -------
    int
        0.

    Raises
    ------
    DatasetError
        For an input that is not a triangle mesh, bad values, ``--mu`` with another method than taubin.
    """
    from splatview.algorithms.mesh.operations import SMOOTH_METHODS
    if args.method not in SMOOTH_METHODS:
        raise DatasetError(f"smooth: --method {args.method} is not available in this installation")
    if args.mu is not None and args.method != "taubin":
        raise DatasetError(f"--mu: not a parameter of --method {args.method} (only taubin)")
    return run_and_report(args, "smooth", f"smooth:{args.method}",
                          {"iterations": args.iterations, "k": args.k, "mu": args.mu, "boundary": args.boundary},
                          label=f"smooth {args.method}")

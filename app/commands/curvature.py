"""``splatview curvature IN -o OUT``: the mesh with its discrete mean and Gaussian curvature as point
attributes ``mean_curvature`` and ``gaussian_curvature`` (for colour-mapping). Prints their ranges. See
:mod:`splatview.algorithms.mesh.curvature`."""
from __future__ import annotations

import numpy as np

from splatview.algorithms import io

from ._mesh import read_mesh


def register(sub) -> None:
    """Add the ``curvature`` subcommand.

    Parameters
    ----------
    sub : argparse subparsers action
        What ``ArgumentParser.add_subparsers()`` returned.
    """
    p = sub.add_parser("curvature", help="mean and Gaussian curvature of a triangle mesh as point attributes")
    p.add_argument("input", metavar="IN", help="a triangle mesh")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="output mesh (e.g. .ply, .vtp)")
    p.set_defaults(func=run)


def run(args) -> int:
    """Write ``args.input`` with its curvature attributes to ``args.output``.

    Parameters
    ----------
    args : argparse.Namespace
        ``input``, ``output``.

    Returns
    -------
    int
        0.

    Raises
    ------
    DatasetError
        For an input that is not a triangle mesh or an output format that cannot hold one.
    """
    from splatview.algorithms.mesh.operations import run_operation
    io.check_output(args.output, "surface")
    mesh = read_mesh(args.input, "curvature")
    result = run_operation("curvature", mesh)
    io.write(args.output, result.mesh)
    for name in ("mean_curvature", "gaussian_curvature"):
        a = np.asarray(result.mesh.point_data[name], np.float64)
        print(f"{name}: {a.min():.4g} .. {a.max():.4g} (median {np.median(a):.4g})")
    print(f"wrote {args.output} (TriangleMesh, {result.mesh.n_points:,} points, {result.mesh.n_cells:,} cells)")
    print(f"time {result.seconds:.2f} s")
    return 0

"""``splatview sample MESH -n N [--seed S] [--noise F] [--outliers F] -o CLOUD.ply``: area-uniform surface
sampling of a triangle mesh (see :func:`splatview.algorithms.points.sampling.sample_surface`)."""
from __future__ import annotations

from splatview.algorithms import io
from splatview.algorithms.core.datasets import TriangleMesh
from splatview.algorithms.points.sampling import sample_surface


def register(subparsers) -> None:
    """Add the ``sample`` subcommand.

    Parameters
    ----------
    subparsers : argparse subparsers action
        What ``ArgumentParser.add_subparsers()`` returned.
    """
    p = subparsers.add_parser("sample", help="sample points on a triangle mesh's surface",
                              description="Area-uniform random points on a mesh, with exact face normals.")
    p.add_argument("mesh", metavar="MESH", help="input triangle mesh (any readable format)")
    p.add_argument("-n", "--points", dest="n", type=int, required=True, metavar="N", help="number of points")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--noise", type=float, default=0.0, metavar="F",
                   help="Gaussian noise along the normal, std as a fraction of the bounding-box diagonal")
    p.add_argument("--outliers", type=float, default=0.0, metavar="F",
                   help="fraction of points replaced by uniform outliers in the enlarged bounding box")
    p.add_argument("-o", "--output", required=True, metavar="CLOUD", help="output point cloud (e.g. .ply)")
    p.set_defaults(func=run)


def run(args) -> int:
    """Sample ``args.n`` points on the mesh ``args.mesh`` and write the cloud to ``args.output``.

    Parameters
    ----------
    args : argparse.Namespace
        ``mesh``, ``n``, ``seed``, ``noise``, ``outliers`` and ``output``.

    Returns
    -------
    int
        0.

    Raises
    ------
    CLIError
        When the input is not a triangle mesh.
    """
    from splatview.app.cli import CLIError

    ds = io.read(args.mesh)
    if not isinstance(ds, TriangleMesh):
        raise CLIError(f"{args.mesh}: expected a triangle mesh, got {type(ds).__name__}")
    cloud = sample_surface(ds, args.n, seed=args.seed, noise=args.noise, outliers=args.outliers)
    out = io.write(args.output, cloud)
    print(f"wrote {cloud.n_points} points to {out}")
    return 0

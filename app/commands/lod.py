"""``splatview lod PM_FILE (--faces N | --target FRACTION) -o OUT``: one level of a progressive mesh written by
``splatview simplify --method progressive`` (the level closest to N faces, from the base mesh to the full
input). Prints the level's counts and the progressive mesh's range."""
from __future__ import annotations

import time

from splatview.algorithms import io
from splatview.algorithms.core.datasets import DatasetError
from splatview.algorithms.core.validate import integer

from ._mesh import number


def register(sub) -> None:
    """Add the ``lod`` subcommand.

    Parameters
    ----------
    sub : argparse subparsers action
        What ``ArgumentParser.add_subparsers()`` returned.
    """
    p = sub.add_parser("lod", help="extract a level of detail from a progressive mesh (.pmesh)",
                       description="A level of a progressive mesh (simplify --method progressive): the base "
                                   "mesh plus vertex splits up to the level closest to the asked face count.")
    p.add_argument("input", metavar="PM_FILE", help="a progressive mesh (.pmesh)")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="output mesh (e.g. .ply)")
    aim = p.add_mutually_exclusive_group(required=True)
    aim.add_argument("--faces", type=number("--faces", int), metavar="N", help="faces of the level")
    aim.add_argument("--target", type=number("--target"), metavar="FRACTION",
                     help="faces of the level as a fraction of the full mesh's, in (0, 1]")
    p.set_defaults(func=run)


def run(args) -> int:
    """Write the level of ``args.input`` closest to ``args.faces`` faces to ``args.output``.

    Parameters
    ----------
    args : argparse.Namespace
        ``input``, ``output``, ``faces``, ``target``.

    Returns
    -------
    int
        0.

    Raises
    ------
    DatasetError
        For a file that is not a progressive mesh, a face count < 1, a fraction outside (0, 1], an output
        format that cannot hold a mesh.
    """
    from splatview.algorithms.mesh.operations import load_progressive
    io.check_output(args.output, "surface")
    if args.faces is not None:
        n = integer("lod: --faces", args.faces, lo=1)
    elif not 0.0 < args.target <= 1.0:
        raise DatasetError(f"lod: --target must lie in (0, 1], got {args.target:g}")
    t0 = time.perf_counter()
    pm = load_progressive(args.input)
    if args.faces is None:
        n = max(1, round(args.target * pm.n_faces_max))
    mesh = pm.mesh(faces=n)
    seconds = time.perf_counter() - t0
    io.write(args.output, mesh)
    print(f"lod: asked for {n:,} faces, level has {mesh.n_faces:,} faces and {mesh.n_points:,} vertices "
          f"(progressive mesh: {pm.n_faces_min:,}..{pm.n_faces_max:,} faces)")
    print(f"wrote {args.output} (TriangleMesh, {mesh.n_points:,} points, {mesh.n_cells:,} cells)")
    print(f"time {seconds:.2f} s")
    return 0

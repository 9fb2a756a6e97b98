"""``splatview normals IN -o OUT.ply [--k K] [--radius R] [--orient mst|centroid|viewpoint|none]
[--viewpoint X,Y,Z] [--keep-existing]``: PCA normals of a point cloud (or a mesh's vertices) from its ``k``
nearest neighbours or the neighbours within ``--radius``, oriented consistently along a minimum spanning
tree of the neighbour graph (``mst``, each connected component outward), away from the centroid, towards a
viewpoint, or not at all. The output cloud has the normals and the point attributes ``flatness`` (in [0, 1],
1 for a perfectly flat neighbourhood) and ``normal_component`` (the orientation's connected components).
See :func:`splatview.algorithms.reconstruct.normals.estimate_normals`.
"""
from __future__ import annotations

import argparse

import numpy as np

from splatview.algorithms import io
from splatview.algorithms.core.datasets import DatasetError, PointCloud, TriangleMesh

from ._common import TerminalProgress, parse_floats, read_dataset

ORIENTATIONS = ("mst", "centroid", "viewpoint", "none")


def _number(what: str, cast=float):
    def parse(text: str):
        try:
            return cast(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what} must be a number, got {text!r}") from None
    return parse


def register(sub) -> None:
    """Add the ``normals`` subcommand.

    Parameters
    ----------
    sub : argparse subparsers action
        What ``ArgumentParser.add_subparsers()`` returned.
    """
    p = sub.add_parser("normals", help="estimate consistently oriented PCA normals of a point cloud",
                       description="PCA tangent planes of each point's neighbours, oriented by a minimum "
                                   "spanning tree (Hoppe 92); writes normals, flatness and orientation components.")
    p.add_argument("input", metavar="IN", help="a point cloud or mesh (its vertices are used)")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="output cloud (e.g. .ply)")
    p.add_argument("--k", type=_number("--k", int), default=10, help="nearest neighbours (default 10)")
    p.add_argument("--radius", type=_number("--radius"), default=None, metavar="R",
                   help="neighbours within this distance instead of the k nearest")
    p.add_argument("--orient", choices=ORIENTATIONS, default=None,
                   help="mst: propagate along a minimum spanning tree, each component outward (towards "
                        "--viewpoint when given; the default); centroid: away from the centroid; viewpoint: "
                        "towards --viewpoint; none: unoriented")
    p.add_argument("--viewpoint", type=parse_floats(3, "--viewpoint"), default=None, metavar="X,Y,Z",
                   help="with --orient viewpoint: the scanner position")
    p.add_argument("--keep-existing", action="store_true",
                   help="keep normals already in the file (re-oriented only when --orient is given explicitly)")
    p.set_defaults(func=run)


def _cloud(ds) -> PointCloud:
    if isinstance(ds, PointCloud):
        return ds
    if isinstance(ds, TriangleMesh):
        return PointCloud(ds.points, normals=ds.normals, colors=ds.colors, point_data=ds.point_data)
    raise DatasetError(f"normals: needs a point cloud or a triangle mesh, got {type(ds).__name__}")


def run(args) -> int:
    """Estimate the normals of ``args.input`` and write the cloud to ``args.output``.

    Parameters
    ----------
    args : argparse.Namespace
        ``input``, ``output``, ``k``, ``radius``, ``orient``, ``viewpoint``, ``keep_existing``.

    Returns
    -------
    int
        0.

    Raises
    ------
    DatasetError
        For a bad ``k`` or radius, ``--viewpoint`` without ``--orient viewpoint`` (or the reverse), an input
        that is not a cloud or mesh, too few or non-finite points, an output format that cannot hold points.
    """
    from splatview.algorithms.reconstruct.normals import estimate_normals

    if args.k < 3:
        raise DatasetError(f"--k must be an integer >= 3, got {args.k}")
    if args.radius is not None and not (np.isfinite(args.radius) and args.radius > 0):
        raise DatasetError(f"--radius must be a finite number > 0, got {args.radius:g}")
    if args.orient == "viewpoint" and args.viewpoint is None:
        raise DatasetError("--orient viewpoint needs --viewpoint X,Y,Z")
    if args.viewpoint is not None and args.orient not in (None, "mst", "viewpoint"):
        raise DatasetError(f"--viewpoint only applies to --orient mst or viewpoint, not {args.orient}")
    cloud = _cloud(read_dataset(args.input))
    io.check_output(args.output, "points")
    bar = TerminalProgress("normals")
    out = estimate_normals(cloud, k=args.k, radius=args.radius, orient=args.orient,
                           viewpoint=args.viewpoint, keep_existing=args.keep_existing, progress=bar)
    bar.done()
    io.write(args.output, out)
    flat = np.asarray(out.point_data["flatness"], np.float64)
    comp = out.point_data.get("normal_component")
    n_comp = len(np.unique(comp)) if comp is not None and len(comp) else 0
    how = args.orient or ("mst" if not (args.keep_existing and cloud.normals is not None) else "the file's normals")
    print(f"wrote {args.output} ({out.n_points} points with normals, oriented by {how})")
    print(f"flatness median {np.median(flat):.3f}, {np.mean(flat < 0.5):.1%} of the points below 0.5; "
          f"{n_comp} orientation component{'s' if n_comp != 1 else ''}")
    return 0

"""``splatview voronoi POINTS -o LABELS.vti --metric euclidean|manhattan|additive|multiplicative
[--weight ATTR] --bounds X0,Y0,X1,Y1 --dims NX,NY [--boundaries LINES.vtu]``.

The diagram of the points' x, y on a raster: grid point (i, j) lies at (X0 + i·(X1−X0)/(NX−1),
Y0 + j·(Y1−Y0)/(NY−1)) and gets the index of its nearest site under the metric (ties to the lower
index) as the point attribute ``site``. ``additive``: distance ‖x−s‖ − w; ``multiplicative``: ‖x−s‖ / w,
with w the point attribute ``--weight`` (positive for multiplicative). ``--boundaries`` also writes the
cell boundaries as polylines (line cells).
"""
from __future__ import annotations

import numpy as np

from splatview.algorithms import io
from splatview.algorithms.core.datasets import DatasetError

from ._common import TerminalProgress, parse_bounds2, parse_dims2, read_dataset

METRICS = ("euclidean", "manhattan", "additive", "multiplicative")


def register(sub) -> None:
    """Add the ``voronoi`` subcommand.

    Parameters
    ----------
    sub : argparse subparsers action
        What ``ArgumentParser.add_subparsers()`` returned.
    """
    p = sub.add_parser("voronoi", help="a Voronoi diagram under a metric on a raster (labels as an image)")
    p.add_argument("input", metavar="POINTS")
    p.add_argument("-o", "--output", required=True, metavar="LABELS.vti")
    p.add_argument("--metric", choices=METRICS, default="euclidean")
    p.add_argument("--weight", metavar="ATTR", help="point attribute of the weights (additive, multiplicative)")
    p.add_argument("--bounds", required=True, type=parse_bounds2, metavar="X0,Y0,X1,Y1")
    p.add_argument("--dims", required=True, type=parse_dims2, metavar="NX,NY")
    p.add_argument("--boundaries", metavar="LINES.vtu", help="also write the cell boundaries as polylines")
    p.set_defaults(func=run)


def run(args) -> int:
    """Label the raster of ``args.bounds`` / ``args.dims`` by nearest site and write it.

    Parameters
    ----------
    args : argparse.Namespace
        ``input``, ``output``, ``metric``, ``weight``, ``bounds``, ``dims``, ``boundaries``.

    Returns
    -------
    int
        0.

    Raises
    ------
    DatasetError
        A weighted metric without ``--weight`` (or weights with an unweighted metric), a missing
        attribute, output formats that cannot hold the results (checked before the work), the engine's
        own input errors.
    """
    from splatview.algorithms.triangulate.metric import metric_diagram

    weighted = args.metric in ("additive", "multiplicative")
    if weighted and args.weight is None:
        raise DatasetError(f"--metric {args.metric} needs --weight ATTR (a point attribute of the weights)")
    if not weighted and args.weight is not None:
        raise DatasetError(f"--weight only applies to the additive and multiplicative metrics, not {args.metric}")
    ds = read_dataset(args.input)
    if args.weight is not None and args.weight not in ds.point_data:
        names = ", ".join(sorted(ds.point_data)) or "none"
        raise DatasetError(f"{args.input}: no point attribute {args.weight!r} for --weight (point attributes: "
                           f"{names})")
    io.check_output(args.output, "image")
    if args.boundaries:
        io.check_output(args.boundaries, "cells")
    bar = TerminalProgress("voronoi")
    image, lines = metric_diagram(ds, metric=args.metric, weight=args.weight, bounds=args.bounds, dims=args.dims,
                                  progress=bar)
    bar.done()
    io.write(args.output, image)
    labels = np.asarray(image.point_data["site"])
    print(f"wrote {args.output} (ImageData, dims {'x'.join(map(str, image.dims))}, "
          f"{len(np.unique(labels))} of {ds.n_points} sites own grid points)")
    if args.boundaries:
        io.write(args.boundaries, lines)
        print(f"wrote {args.boundaries} ({lines.n_cells} boundary segments)")
    return 0

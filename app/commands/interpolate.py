"""``splatview interpolate POINTS --scalar NAME --method linear|nearest|natural|rbf
[--kernel thin_plate|gaussian|wendland] [--epsilon E] [--support R] [--smoothing L] -o GRID.vti
--bounds X0,Y0,X1,Y1 --dims NX,NY [--height-field MESH]``.

Scattered-data interpolation of a point attribute over the points' x, y, resampled onto a 2-D grid:
grid point (i, j) lies at (X0 + i·(X1−X0)/(NX−1), Y0 + j·(Y1−Y0)/(NY−1)). ``linear`` (barycentric on the
Delaunay triangulation) and ``natural`` (Sibson) are NaN outside the points' convex hull (``valid`` = 0
there); ``nearest`` and ``rbf`` cover the whole grid. ``--height-field`` also writes the surface
z = value (a triangle mesh carrying the scalar; an interpolated coordinate x, y or z is named ``z_value``
there, so that it does not clash with the point columns of mesh formats).
"""
from __future__ import annotations

import numpy as np

from splatview.algorithms import io
from splatview.algorithms.core.datasets import DatasetError

from ._common import TerminalProgress, parse_bounds2, parse_dims2, read_dataset

METHODS = ("linear", "nearest", "natural", "rbf")
KERNELS = ("thin_plate", "gaussian", "wendland")


def register(sub) -> None:
    """Add the ``interpolate`` subcommand.

    Parameters
    ----------
    sub : argparse subparsers action
        What ``ArgumentParser.add_subparsers()`` returned.
    """
    p = sub.add_parser("interpolate", help="scattered-data interpolation of a point attribute onto a 2-D grid")
    p.add_argument("input", metavar="POINTS")
    p.add_argument("-o", "--output", required=True, metavar="GRID.vti")
    p.add_argument("--scalar", required=True, metavar="NAME", help="the point attribute (or x, y, z)")
    p.add_argument("--method", choices=METHODS, default="linear")
    p.add_argument("--kernel", choices=KERNELS, default=None, help="rbf: the radial basis (default thin_plate)")
    p.add_argument("--epsilon", type=float, default=None, metavar="E", help="rbf: the Gaussian's shape width")
    p.add_argument("--support", type=float, default=None, metavar="R", help="rbf: Wendland's support radius")
    p.add_argument("--smoothing", type=float, default=None, metavar="L", help="rbf: regularization (default 0)")
    p.add_argument("--bounds", type=parse_bounds2, default=None, metavar="X0,Y0,X1,Y1",
                   help="the grid's box (default: the points' x, y box)")
    p.add_argument("--dims", required=True, type=parse_dims2, metavar="NX,NY")
    p.add_argument("--height-field", metavar="MESH", help="also write the surface z = value (.ply, .vtp, ...)")
    p.set_defaults(func=run)


def run(args) -> int:
    """Interpolate ``args.scalar`` onto the grid and write it (and the height field).

    Parameters
    ----------
    args : argparse.Namespace
        ``input``, ``output``, ``scalar``, ``method``, ``kernel``, ``epsilon``, ``support``, ``smoothing``,
        ``bounds``, ``dims``, ``height_field``.

    Returns
    -------
    int
        0.

    Raises
    ------
    DatasetError
        RBF options with another method, output formats that cannot hold the results (checked before the
        work), the engine's own input errors (unknown attribute, too few points, ...).
    """
    from splatview.algorithms.triangulate.interpolate import height_field, interpolate_to_image

    rbf = {"kernel": args.kernel, "epsilon": args.epsilon, "support": args.support, "smoothing": args.smoothing}
    given = [f"--{k}" for k, v in rbf.items() if v is not None]
    if args.method != "rbf" and given:
        raise DatasetError(f"{', '.join(given)}: only with --method rbf")
    ds = read_dataset(args.input)
    io.check_output(args.output, "image")
    if args.height_field:
        io.check_output(args.height_field, "surface")
    bar = TerminalProgress("interpolate")
    kw = {k: v for k, v in rbf.items() if v is not None}
    image = interpolate_to_image(ds, args.scalar, method=args.method, bounds=args.bounds, dims=args.dims,
                                 progress=bar, **kw)
    bar.done()
    io.write(args.output, image)
    valid = np.asarray(image.point_data["valid"]).astype(bool)
    vals = np.asarray(image.point_data[args.scalar])[valid]
    rng = f", values {float(vals.min()):.6g}..{float(vals.max()):.6g}" if vals.size else ""
    print(f"wrote {args.output} (ImageData, dims {'x'.join(map(str, image.dims))}, "
          f"{int(valid.sum())} of {valid.size} grid points defined{rng})")
    if args.height_field:
        mesh = height_field(image, args.scalar)   # a coordinate scalar (x, y, z) is carried as <name>_value
        io.write(args.height_field, mesh)
        print(f"wrote {args.height_field} (TriangleMesh, {mesh.n_points} points, {mesh.n_faces} triangles)")
    return 0

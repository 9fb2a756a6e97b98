"""``splatview select FILE -o OUT [--scalar NAME] (--min V | --max V | --range LO:HI | --approx V --tol T |
--gradient G) --criterion any|all|center [--points] [--components all|largest|min-size=N|seed=X,Y,Z]``.

Cells (default): the one-vertex (``any``), all-vertex (``all``) or cell-center (``center``) criterion;
grids give an UnstructuredGrid of hexahedra (write ``.vtu``), meshes a TriangleMesh. ``--points``
selects points instead (a PointCloud, e.g. ``.ply``); ``--approx`` (value within ``--tol``) and
``--gradient`` (gradient magnitude of a grid scalar) always select points. ``--components`` then keeps
connected components of the selected cells (``--connectivity vertex|edge|face``), or of the selected
grid points (26-, 18- or 6-connected).
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from splatview.algorithms import io
from splatview.algorithms.core.datasets import DatasetError, TriangleMesh

from ._common import TerminalProgress, read_dataset


def _parse_range(text: str):
    try:
        lo, hi = (float(x) for x in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--range must look like LO:HI, got {text!r}") from None
    if lo > hi:
        raise argparse.ArgumentTypeError(f"--range: LO {lo:g} exceeds HI {hi:g}")
    return lo, hi


def _parse_components(text: str):
    t = text.strip().lower()
    if t in ("all", "largest"):
        return t, None
    if t.startswith("min-size="):
        try:
            n = int(t.split("=", 1)[1])
        except ValueError:
            n = 0
        if n < 1:
            raise argparse.ArgumentTypeError(f"--components min-size=N needs an integer N >= 1, got {text!r}")
        return "min_size", n
    if t.startswith("seed="):
        try:
            xyz = tuple(float(v) for v in t.split("=", 1)[1].split(","))
        except ValueError:
            xyz = ()
        if len(xyz) != 3:
            raise argparse.ArgumentTypeError(f"--components seed=X,Y,Z needs three numbers, got {text!r}")
        return "seed", xyz
    raise argparse.ArgumentTypeError(f"--components must be all, largest, min-size=N or seed=X,Y,Z, got {text!r}")


def _point_components(ds, pts, args):
    """Connected components of a point selection on an ImageData: the selected grid points form a mask,
    labelled with 26- (vertex), 18- (edge) or 6- (face) connectivity; the kept points get ``component``."""
    from splatview.algorithms.core.datasets import ImageData
    from splatview.algorithms.extract.selection import connected_components
    if not isinstance(ds, ImageData):
        raise DatasetError("--components with --points needs an ImageData input (cells: leave out --points)")
    mode, val = args.components
    idx = np.asarray(pts.point_data["source_index"], np.int64)
    mask = np.zeros(ds.n_points, bool)
    mask[idx] = True
    lab = connected_components(ds, args.connectivity, mode, mask=mask.reshape(ds.dims, order="F"),
                               min_size=val if mode == "min_size" else None,
                               seed_point=val if mode == "seed" else None)
    comp = lab.flat(lab.point_data["component"] if ds.times is None else lab.point_data["component"][..., 0])[idx]
    keep = comp > 0
    out = pts.subset(np.flatnonzero(keep))
    return out.replace(point_data={**out.point_data, "component": (comp[keep] - 1).astype(np.int32)})


def register(sub) -> None:
    """Add the ``select`` subcommand (exactly one criterion option is required).

    Parameters
    ----------
    sub : argparse subparsers action
        What ``ArgumentParser.add_subparsers()`` returned.
    """
    p = sub.add_parser("select", help="select points or cells by a scalar criterion (threshold), components")
    p.add_argument("input", metavar="FILE")
    p.add_argument("-o", "--output", required=True, metavar="OUT")
    p.add_argument("--scalar", help="attribute to test (default: the dataset's only scalar)")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--min", type=float, metavar="V", help="keep value >= V")
    g.add_argument("--max", type=float, metavar="V", help="keep value <= V")
    g.add_argument("--range", type=_parse_range, metavar="LO:HI", help="keep LO <= value <= HI")
    g.add_argument("--approx", type=float, metavar="V", help="points with |value - V| <= --tol (implies --points)")
    g.add_argument("--gradient", type=float, metavar="G",
                   help="grid points with |grad value| >= G, world units (implies --points)")
    p.add_argument("--tol", type=float, default=None, metavar="T", help="tolerance of --approx")
    p.add_argument("--criterion", choices=("any", "all", "center"), default=None,
                   help="cells: one vertex in range, all vertices, or the cell-center value (default any)")
    p.add_argument("--points", action="store_true", help="select points (PointCloud out) instead of cells")
    p.add_argument("--components", type=_parse_components, metavar="all|largest|min-size=N|seed=X,Y,Z")
    p.add_argument("--connectivity", choices=("vertex", "edge", "face"), default="vertex",
                   help="what selected cells must share to be connected (default vertex)")
    p.add_argument("--time", type=int, default=None, metavar="T", help="time step for time-dependent data")
    p.set_defaults(func=run)


def run(args) -> int:
    """Select cells or points of ``args.input`` by the criterion, optionally keep connected components,
    and write the result to ``args.output``; an empty selection is written too, with a note on stderr
    naming the scalar's range and the criterion.

    Parameters
    ----------
    args : argparse.Namespace
        ``input``, ``output``, ``scalar``, one of ``min``, ``max``, ``range``, ``approx``, ``gradient``,
        and ``tol``, ``criterion``, ``points``, ``components``, ``connectivity``, ``time``. ``points`` and
        ``criterion`` are updated in place (``--approx`` / ``--gradient`` imply ``--points``; the
        criterion defaults to ``"any"``).

    Returns
    -------
    int
        0.

    Raises
    ------
    DatasetError
        For ``--approx`` without ``--tol`` or ``--tol`` without ``--approx``, point components on a dataset
        that is not an ImageData, an output format that cannot hold the result (checked before the work),
        and the algorithms' own input errors.
    """
    from splatview.algorithms.extract.selection import (
        connected_components,
        select_by_gradient,
        select_cells,
        select_points,
    )

    ds = read_dataset(args.input)
    lo, hi = (args.min, None) if args.min is not None else (None, args.max) if args.max is not None \
        else args.range or (None, None)
    if args.approx is not None or args.gradient is not None:
        args.points = True
    io.check_output(args.output, "points" if args.points else
                    "surface" if isinstance(ds, TriangleMesh) else "cells")    # before the work
    bar = TerminalProgress("select")
    if args.approx is not None and args.tol is None:
        raise DatasetError("--approx needs --tol T (the accepted distance from the value)")
    if args.tol is not None and args.approx is None:
        raise DatasetError("--tol only applies to --approx")
    if args.criterion is not None and args.points:
        print(f"splatview: note: --criterion {args.criterion} applies to cells; a point selection tests each "
              f"point's own value", file=sys.stderr)
    args.criterion = args.criterion or "any"
    if args.points:
        if args.gradient is not None:
            out = select_by_gradient(ds, args.scalar, args.gradient, time_index=args.time, progress=bar)
        elif args.approx is not None:
            out = select_points(ds, args.scalar, "approx", args.approx, tol=args.tol, time_index=args.time,
                                progress=bar)
        else:
            out = select_points(ds, args.scalar, "range", lo=lo, hi=hi, time_index=args.time, progress=bar)
        if args.components is not None:
            out = _point_components(ds, out, args)
    else:
        out = select_cells(ds, args.scalar, lo, hi, args.criterion, time_index=args.time, progress=bar)
        if args.components is not None:
            mode, val = args.components
            out = connected_components(out, args.connectivity, mode,
                                       min_size=val if mode == "min_size" else None,
                                       seed_point=val if mode == "seed" else None)
    bar.done()

    io.write(args.output, out)
    what = f"{out.n_points} points" if args.points else \
        f"{out.n_cells} {'triangles' if isinstance(out, TriangleMesh) else 'cells'}, {out.n_points} points"
    comps = ""
    if "component" in out.cell_data and out.n_cells:
        comps = f", {len(set(out.cell_data['component'].tolist()))} components"
    elif "component" in out.point_data and out.n_points:
        comps = f", {len(set(out.point_data['component'].tolist()))} components"
    print(f"wrote {args.output} ({type(out).__name__}, {what}{comps})")
    if (out.n_points if args.points else out.n_cells) == 0:
        name = args.scalar or ds.default_scalar()
        a = np.asarray(ds.attribute(name)[1], np.float64)
        fin = a[np.isfinite(a)]
        rng = f"[{fin.min():.6g}, {fin.max():.6g}]" if fin.size else "no finite values"
        if args.gradient is not None:
            crit = f"|gradient| >= {args.gradient:g}"
        elif args.approx is not None:
            crit = f"|value - {args.approx:g}| <= {args.tol:g}"
        elif hi is None:
            crit = f"value >= {lo:g}"
        elif lo is None:
            crit = f"value <= {hi:g}"
        else:
            crit = f"{lo:g} <= value <= {hi:g}"
        print(f"splatview: note: nothing selected: {name!r} ranges over {rng}; no "
              f"{'point' if args.points else 'cell'} meets {crit}"
              + ("" if args.points or args.components is None else " (or the components filter removed all)"),
              file=sys.stderr)
    return 0

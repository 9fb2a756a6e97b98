"""``splatview triangulate POINTS -o OUT --method delaunay|voronoi|quality [--dims 2|3] [--min-angle A]
[--max-area S] [--boundary PSLG_FILE] [--bounds X0,Y0,X1,Y1] [--keep-z]``.

2-D input is a point file whose z is constant (``.xyz``, PLY, ...) or any points with ``--dims 2`` (z
dropped); other points are 3-D (``--dims 3`` insists). Results:

* ``delaunay``: 2-D → a triangle mesh (``.ply``, ``.vtp``, ``.vtu``, ...; with ``--dims 2 --keep-z`` the
  vertices keep their z: the 2.5-D surface of a range scan); 3-D → tetrahedra (``.vtu``);
* ``voronoi``: 2-D → the cells as polygons clipped to ``--bounds`` (default the sites' box padded by 10%,
  ``.vtu``); 3-D → each bounded cell as a fan of tetrahedra from its site (``.vtu``);
* ``quality``: 2-D Delaunay refinement with Steiner points, every angle >= ``--min-angle`` (default 20°,
  at most 33°) and every triangle <= ``--max-area``, optionally inside the planar straight-line graph of
  ``--boundary`` (Triangle's ``.poly`` or a PLY with an edge element); POINTS may itself be a ``.poly``.

Prints the counts, the Steiner points added, the angle range and the duplicate points merged.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from splatview.algorithms import io
from splatview.algorithms.core.datasets import DatasetError, TriangleMesh, UnstructuredGrid

from ._common import TerminalProgress, parse_bounds2, read_dataset

METHODS = ("delaunay", "voronoi", "quality")


def _positive(what: str):
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what} must be a number, got {text!r}") from None
        if not np.isfinite(v) or v <= 0:
            raise argparse.ArgumentTypeError(f"{what} must be a positive number, got {text!r}")
        return v
    return parse


def register(sub) -> None:
    """Add the ``triangulate`` subcommand.

    Parameters
    ----------
    sub : argparse subparsers action
        What ``ArgumentParser.add_subparsers()`` returned.
    """
    p = sub.add_parser("triangulate", help="Delaunay triangulation / tetrahedralization, Voronoi cells or "
                                           "quality triangulation of scattered points")
    p.add_argument("input", metavar="POINTS", help="a point file (or a .poly for --method quality)")
    p.add_argument("-o", "--output", required=True, metavar="OUT")
    p.add_argument("--method", choices=METHODS, default="delaunay")
    p.add_argument("--dims", type=int, choices=(2, 3), default=None,
                   help="2 drops z, 3 keeps it (default: 2 when z is constant)")
    p.add_argument("--min-angle", type=float, default=None, metavar="A",
                   help="quality: smallest angle in degrees (default 20, at most 33)")
    p.add_argument("--max-area", type=_positive("--max-area"), default=None, metavar="S",
                   help="quality: largest triangle area")
    p.add_argument("--boundary", metavar="PSLG_FILE", help="quality: the domain as a .poly or a PLY with edges")
    p.add_argument("--bounds", type=parse_bounds2, default=None, metavar="X0,Y0,X1,Y1",
                   help="voronoi (2-D): the box the cells are clipped to (default: the sites' box padded by 10%%)")
    p.add_argument("--keep-z", action="store_true",
                   help="delaunay with --dims 2: the vertices keep their z (a 2.5-D surface of a range scan)")
    p.set_defaults(func=run)


def _angle_range(points: np.ndarray, triangles: np.ndarray) -> tuple[float, float] | None:
    from splatview.algorithms.triangulate.sites import triangle_angles

    if len(triangles) == 0:
        return None
    a = triangle_angles(np.asarray(points, np.float64), np.asarray(triangles))
    return float(a.min()), float(a.max())


def _tet_faces(ug: UnstructuredGrid) -> np.ndarray:
    from splatview.algorithms.core.cells import TET_FACES
    from splatview.algorithms.core.datasets import CellType

    _, tets = ug.cells_of_type(CellType.TETRA)
    return tets[:, TET_FACES].reshape(-1, 3)


def _is_2d(ds, dims) -> bool:
    from splatview.algorithms.triangulate.sites import prepare_sites

    return prepare_sites(np.asarray(ds.points, np.float64), dims, name=f"{type(ds).__name__} points")[0].shape[1] == 2


def _check_options(args) -> None:
    if args.method != "quality":
        given = [o for o, v in (("--min-angle", args.min_angle), ("--max-area", args.max_area),
                                ("--boundary", args.boundary)) if v is not None]
        if given:
            raise DatasetError(f"{', '.join(given)}: only with --method quality")
    elif args.dims == 3:
        raise DatasetError("--method quality meshes 2-D domains; leave out --dims 3")
    if args.bounds is not None and args.method != "voronoi":
        raise DatasetError("--bounds only applies to --method voronoi")
    if args.keep_z and not (args.method == "delaunay" and args.dims == 2):
        raise DatasetError("--keep-z only applies to --method delaunay with --dims 2")
    if args.min_angle is not None and not (0 <= args.min_angle <= 33):
        raise DatasetError(f"--min-angle must lie in [0, 33] degrees, got {args.min_angle:g}")


def _quality(args, bar) -> tuple[TriangleMesh, dict]:
    from splatview.algorithms.triangulate.pslg import read_pslg
    from splatview.algorithms.triangulate.quality import quality_triangulate

    boundary = read_pslg(args.boundary) if args.boundary else None
    if Path(args.input).suffix.lower() == ".poly":
        source = read_pslg(args.input)
        n_in = len(source.vertices)
    else:
        source = read_dataset(args.input)
        n_in = source.n_points
        if not _is_2d(source, args.dims):
            raise DatasetError(f"{args.input}: --method quality needs 2-D points (constant z, or --dims 2)")
    io.check_output(args.output, "surface")
    kw = {} if args.min_angle is None else {"min_angle": args.min_angle}
    mesh, res = quality_triangulate(source, max_area=args.max_area, boundary=boundary, dims=args.dims,
                                    progress=bar, **kw)
    if boundary is not None:
        n_in += len(boundary.vertices)
    kept = int(np.count_nonzero(np.asarray(res.point_index) >= 0))
    return mesh, {"steiner": int(res.n_steiner), "angles": (float(res.min_angle), float(res.max_angle)),
                  "duplicates": max(n_in - kept, 0)}


def _delaunay_or_voronoi(args, bar):
    ds = read_dataset(args.input)
    two = _is_2d(ds, args.dims)
    kind = "surface" if two and args.method == "delaunay" else "cells"
    io.check_output(args.output, kind)         # before the work, not after it
    info = {"steiner": 0, "angles": None, "duplicates": None}
    if args.method == "delaunay" and two:
        from splatview.algorithms.triangulate.delaunay2d import delaunay_2d, delaunay_2d_arrays
        if args.keep_z:
            pts = np.asarray(ds.points, np.float64)
            tr = delaunay_2d_arrays(pts[:, :2], progress=bar)
            out = TriangleMesh(pts[tr.point_index], tr.simplices,
                               point_data={k: np.asarray(v)[tr.point_index] for k, v in ds.point_data.items()})
        else:
            out = delaunay_2d(ds, dims=args.dims, progress=bar)
        info["angles"] = _angle_range(out.points, out.faces)
        info["duplicates"] = ds.n_points - out.n_points
    elif args.method == "delaunay":
        from splatview.algorithms.triangulate.delaunay3d import delaunay_3d
        out = delaunay_3d(ds, progress=bar)
        info["angles"] = _angle_range(out.points, _tet_faces(out))
        info["duplicates"] = ds.n_points - out.n_points
    elif two:
        from splatview.algorithms.triangulate.voronoi import voronoi_2d
        out = voronoi_2d(ds, bounds=args.bounds, dims=args.dims)
        info["duplicates"] = ds.n_points - len(np.unique(out.cell_data["site"]))
        info["unbounded"] = int(np.count_nonzero(out.cell_data["unbounded"]))
    else:
        from splatview.algorithms.triangulate.voronoi import voronoi_3d
        if args.bounds is not None:
            raise DatasetError("--bounds clips 2-D Voronoi cells; 3-D cells are the bounded ones")
        out = voronoi_3d(ds)
        info["bounded"] = len(np.unique(out.cell_data["site"]))
    return out, info


def _report(args, out, info) -> str:
    parts = [f"Steiner points: {info['steiner']}"]
    if info.get("angles"):
        lo, hi = info["angles"]
        parts.append(f"angles {'of the faces ' if isinstance(out, UnstructuredGrid) else ''}{lo:.2f}°..{hi:.2f}°")
    if info.get("duplicates") is not None:
        parts.append(f"duplicates merged: {info['duplicates']}")
    if "unbounded" in info:
        parts.append(f"unbounded cells (clipped to the box): {info['unbounded']}")
    if "bounded" in info:
        parts.append(f"bounded cells: {info['bounded']}")
    return "; ".join(parts)


def run(args) -> int:
    """Triangulate ``args.input`` by ``args.method``, write ``args.output`` and print a report.

    Parameters
    ----------
    args : argparse.Namespace
        ``input``, ``output``, ``method``, ``dims``, ``min_angle``, ``max_area``, ``boundary``, ``bounds``,
        ``keep_z``.

    Returns
    -------
    int
        0.

    Raises
    ------
    DatasetError
        For quality options with another method, 3-D input to quality meshing, an output format that
        cannot hold the result (checked before the work) and the engines' own input errors (too few
        points, collinear or coplanar sets, NaN / inf, a malformed boundary file).
    """
    _check_options(args)
    bar = TerminalProgress("triangulate")
    if args.method == "quality":
        out, info = _quality(args, bar)
    else:
        out, info = _delaunay_or_voronoi(args, bar)
    bar.done()
    io.write(args.output, out)
    print(f"wrote {args.output} ({type(out).__name__}, {out.n_points} points, {out.n_cells} cells)")
    print(_report(args, out, info))
    return 0

"""``splatview path``: make and convert camera paths (nerfstudio ``camera_path.json``).

* ``splatview path orbit FILE -o path.json --frames N [--elevation DEG] [--distance R] [--fps F] [--size WxH]``
  a turntable around the bounds of FILE (distance in bounding-sphere radii).
* ``splatview path convert IN.json -o OUT.json [--fps F] [--size WxH]``: a keyframe file (or nerfstudio file)
  written out in nerfstudio form.
"""
from __future__ import annotations

import math

from ._common import parse_size as _size


def register(subparsers) -> None:
    """Add the ``path`` subcommand with its ``orbit`` and ``convert`` actions (``path`` alone prints its
    help and returns 2).

    Parameters
    ----------
    subparsers : argparse subparsers action
        What ``ArgumentParser.add_subparsers()`` returned.
    """
    p = subparsers.add_parser("path", help="make camera paths (nerfstudio camera_path.json)",
                              description="Make or convert camera paths.")
    sub = p.add_subparsers(dest="path_command", metavar="ACTION")
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])

    o = sub.add_parser("orbit", help="turntable path around a dataset")
    o.add_argument("file", metavar="FILE", help="dataset whose bounds the orbit frames")
    o.add_argument("-o", "--output", required=True, metavar="PATH_JSON")
    o.add_argument("--frames", type=int, required=True, metavar="N")
    o.add_argument("--elevation", type=float, default=20.0, metavar="DEG")
    o.add_argument("--distance", type=float, default=2.5, metavar="R", help="distance in bounding-sphere radii")
    o.add_argument("--fps", type=float, default=30.0)
    o.add_argument("--fov", type=float, default=45.0, metavar="DEG", help="vertical field of view")
    o.add_argument("--size", type=_size, default=(1280, 720), metavar="WxH")
    o.add_argument("--up", choices=("x", "-x", "y", "-y", "z", "-z"), default="z",
                   help="world axis the turntable turns about (y for the Stanford scans)")
    o.set_defaults(func=run_orbit)

    c = sub.add_parser("convert", help="write a keyframe (or nerfstudio) path file in nerfstudio form")
    c.add_argument("input", metavar="IN_JSON")
    c.add_argument("-o", "--output", required=True, metavar="OUT_JSON")
    c.add_argument("--fps", type=float, default=None, help="override the frame rate")
    c.add_argument("--size", type=_size, default=None, metavar="WxH", help="override the render size")
    c.set_defaults(func=run_convert)


def run_orbit(args) -> int:
    """Write a turntable camera path around the bounds of ``args.file`` to ``args.output``.

    Parameters
    ----------
    args : argparse.Namespace
        ``file``, ``output``, ``frames``, ``elevation`` (degrees), ``distance`` (bounding-sphere radii),
        ``fps``, ``fov`` (degrees), ``size`` (width, height) and ``up`` (axis name).

    Returns
    -------
    int
        0.

    Raises
    ------
    CLIError
        When ``fps`` is not a finite positive number or the dataset is empty.
    """
    from splatview.algorithms import io
    from splatview.app.camera_path import orbit_path, write_camera_path
    from splatview.app.cli import CLIError

    if not (math.isfinite(args.fps) and args.fps > 0):  # orbit_path divides by fps before checking it
        raise CLIError(f"--fps must be a finite number > 0, got {args.fps:g}")
    ds = io.read(args.file)
    if ds.n_points == 0:
        raise CLIError(f"{args.file}: dataset is empty, no bounds to orbit")
    cp = orbit_path(ds.bounds, frames=args.frames, elevation=args.elevation, distance=args.distance,
                    fps=args.fps, size=args.size, fov=args.fov, up=args.up)
    write_camera_path(args.output, cp)
    print(f"wrote {cp.frame_count} cameras ({cp.seconds:g} s at {cp.fps:g} fps) to {args.output}")
    return 0


def run_convert(args) -> int:
    """Read a keyframe or nerfstudio camera path and write it in nerfstudio form, with the frame rate and
    render size replaced where given.

    Parameters
    ----------
    args : argparse.Namespace
        ``input``, ``output``, ``fps`` (None keeps the file's) and ``size`` (None keeps the file's).

    Returns
    -------
    int
        0.
    """
    import dataclasses

    from splatview.app.camera_path import read_camera_path, write_camera_path

    cp = read_camera_path(args.input)
    kw = {}
    if args.fps is not None:
        kw["fps"] = args.fps
        if not cp.cameras:
            kw["seconds"] = cp.seconds if cp.seconds_given else None
    if args.size is not None:
        kw["render_width"], kw["render_height"] = args.size
    if kw:
        cp = dataclasses.replace(cp, **kw)
    write_camera_path(args.output, cp)
    print(f"wrote {cp.frame_count} cameras to {args.output}")
    return 0

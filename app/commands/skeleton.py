"""``splatview skeleton IN -o SKELETON.ply [--outer] [--min-angle DEG] [--simplify T]``: the surface skeleton
(medial point cloud) of an oriented cloud or a triangle mesh by the shrinking-ball method: one maximal ball
per surface sample, tangent there on the inner side of its normal (the outer side with ``--outer``), balls
whose two touching samples are separated by less than ``--min-angle`` seen from the centre dropped as
unstable, and with ``--simplify T`` only the fraction ``T`` of the most important centres kept. The output
cloud carries ``radius`` (so ``splatview render SKELETON.ply --mode sphere`` draws the union of the balls, a
reconstruction of the surface) and the point attributes ``source``, ``angle`` and ``importance``. Prints the
counts (input samples, centres kept, dropped by the stability guard, kept after simplification), the radius
range and the time. See :mod:`splatview.algorithms.skeleton.medial`."""
from __future__ import annotations

import time

import numpy as np

from splatview.algorithms import io
from splatview.algorithms.core.datasets import DatasetError, PointCloud, TriangleMesh

from ._common import TerminalProgress, read_dataset
from ._mesh import number

DEFAULT_MIN_ANGLE = 10.0


def register(sub) -> None:
    """Add the ``skeleton`` subcommand.

    Parameters
    ----------
    sub : argparse subparsers action
        What ``ArgumentParser.add_subparsers()`` returned.
    """
    p = sub.add_parser("skeleton", help="surface skeleton (medial balls) of an oriented cloud or a mesh",
                       description="Shrinking-ball medial points with their radii; render the output with "
                                   "--mode sphere for the union of the balls.")
    p.add_argument("input", metavar="IN", help="a point cloud with normals (see 'splatview normals') or a "
                                               "triangle mesh (its vertices, area-weighted normals)")
    p.add_argument("-o", "--output", required=True, metavar="SKELETON.ply", help="output cloud (e.g. .ply)")
    p.add_argument("--outer", action="store_true", help="the outer skeleton (balls on the side the normals "
                                                        "point to)")
    p.add_argument("--min-angle", type=number("--min-angle"), default=DEFAULT_MIN_ANGLE, metavar="DEG",
                   help="stability guard: drop balls whose two touching samples are less than DEG degrees "
                        f"apart seen from the centre (default {DEFAULT_MIN_ANGLE:g})")
    p.add_argument("--simplify", type=number("--simplify"), default=None, metavar="T",
                   help="keep only the fraction T in (0, 1] of the centres, the most important ones "
                        "(e.g. 0.1 keeps 10%%; default: all)")
    p.set_defaults(func=run)


def check_keep(keep, who: str = "--simplify") -> float | None:
    """Check a fraction of centres kept.

    Parameters
    ----------
    keep : float or None
    who : str
        How the message names the value.

    Returns
    -------
    float or None
        ``keep`` as a float (None stays None).

    Raises
    ------
    DatasetError
        Unless ``keep`` is a finite number in (0, 1].
    """
    if keep is None:
        return None
    if isinstance(keep, bool) or not isinstance(keep, (int, float, np.floating, np.integer)) \
            or not np.isfinite(keep) or not 0.0 < float(keep) <= 1.0:
        raise DatasetError(f"{who} must be a fraction in (0, 1] of the centres kept, got {keep!r}")
    return float(keep)


def check_min_angle(angle, who: str = "--min-angle") -> float:
    """Check a stability angle.

    Parameters
    ----------
    angle : float
    who : str

    Returns
    -------
    float

    Raises
    ------
    DatasetError
        Unless ``angle`` is a finite number in [0, 180).
    """
    if isinstance(angle, bool) or not isinstance(angle, (int, float, np.floating, np.integer)) \
            or not np.isfinite(angle) or not 0.0 <= float(angle) < 180.0:
        raise DatasetError(f"{who} must be an angle in degrees in [0, 180), got {angle!r}")
    return float(angle)


def check_source(ds, name: str = "the input", who: str = "skeleton") -> None:
    """Refuse what the skeleton cannot start from, in one line.

    Parameters
    ----------
    ds : Dataset
    name : str
        How the message names the input (a path, a layer).
    who : str

    Returns
    -------
    None

    Raises
    ------
    DatasetError
        For a point cloud without normals (run ``splatview normals`` first), a mesh without triangles, any
        other dataset type.
    """
    if isinstance(ds, PointCloud):
        if ds.normals is None:
            raise DatasetError(f"{who}: {name} has no normals; estimate them first (splatview normals IN -o "
                               f"ORIENTED.ply, or the Reconstruct panel's Estimate normals)")
        return
    if isinstance(ds, TriangleMesh):
        if ds.n_faces == 0:
            raise DatasetError(f"{who}: {name} has no triangles")
        return
    raise DatasetError(f"{who}: {name} is a {type(ds).__name__}; {who} needs a point cloud with normals or a "
                       f"triangle mesh")


def sample_index(ds, points) -> np.ndarray:
    """The point of ``ds`` each oriented sample is (a cloud's samples are its points; a mesh's are its vertices
    that faces use, in order, less any only on degenerate faces).

    Parameters
    ----------
    ds : PointCloud or TriangleMesh
    points : (N, 3) array
        What :func:`~splatview.algorithms.skeleton.medial.oriented_cloud` returned for ``ds``.

    Returns
    -------
    (N,) int64
        Indices into ``ds.points``.
    """
    n = len(points)
    if not isinstance(ds, TriangleMesh):
        return np.arange(n, dtype=np.int64)
    used = np.unique(np.asarray(ds.faces, np.int64))
    if len(used) == n:
        return used
    from scipy.spatial import cKDTree
    return used[cKDTree(np.asarray(ds.points, np.float64)[used]).query(np.asarray(points, np.float64))[1]]


def skeleton_cloud(ds, result, index) -> PointCloud:
    """The full skeleton of ``result`` as a cloud: centres as points, ``radii`` (written to PLY as the
    ``radius`` property, read back as the radii) and the point attributes ``source`` (the point of ``ds`` each
    ball is tangent at), ``partner``, ``angle``, ``importance``; colours carried from the source points.

    Parameters
    ----------
    ds : Dataset
        The input of :func:`~splatview.algorithms.skeleton.medial.oriented_cloud`.
    result : MedialResult
        What :func:`~splatview.algorithms.skeleton.medial.medial_arrays` returned.
    index : (N,) int array
        The point of ``ds`` of each oriented sample (:func:`sample_index`).

    Returns
    -------
    PointCloud
    """
    index = np.asarray(index, np.int64)
    src = index[np.asarray(result.source, np.int64)]
    colors = getattr(ds, "colors", None)
    colors = None if colors is None else np.asarray(colors)[src]
    pd = {"source": src, "partner": index[np.asarray(result.partner, np.int64)],
          "angle": np.asarray(result.angle, np.float32), "importance": np.asarray(result.importance, np.float32)}
    return PointCloud(np.asarray(result.centers, np.float64).reshape(-1, 3),
                      radii=np.asarray(result.radius, np.float32), colors=colors, point_data=pd)


def compute(ds, *, outer: bool, min_angle: float, progress=None, cancel=None) -> tuple:
    """The oriented samples of ``ds``, their medial balls and the full skeleton cloud.

    Parameters
    ----------
    ds : PointCloud or TriangleMesh
    outer : bool
    min_angle : float
    progress, cancel : optional
        As :func:`~splatview.algorithms.core.progress.report` takes them.

    Returns
    -------
    (int, MedialResult, PointCloud)
        The number of samples, the result, the cloud of every kept centre (:func:`skeleton_cloud`).
    """
    from splatview.algorithms.skeleton.medial import medial_arrays, oriented_cloud
    pts, nrm = oriented_cloud(ds)
    res = medial_arrays(pts, nrm, outer=outer, min_angle=min_angle, progress=progress, cancel=cancel)
    return len(pts), res, skeleton_cloud(ds, res, sample_index(ds, pts))


def kept_rows(result, keep: float | None) -> np.ndarray:
    """The rows of the skeleton kept at the fraction ``keep`` (all for None).

    Parameters
    ----------
    result : MedialResult
    keep : float or None

    Returns
    -------
    (M,) int64
    """
    from splatview.algorithms.skeleton.medial import simplify_indices
    if keep is None or keep >= 1.0:
        return np.arange(len(result.radius), dtype=np.int64)
    return np.asarray(simplify_indices(result, keep), np.int64)


def describe(n_samples: int, n_centres: int, n_kept: int, radius) -> str:
    """The report line of a skeleton: counts and radius range.

    Parameters
    ----------
    n_samples, n_centres, n_kept : int
        Input samples, centres passing the stability guard, centres kept after simplification.
    radius : (M,) array
        The kept centres' radii.

    Returns
    -------
    str
    """
    r = np.asarray(radius, np.float64)
    rng = f"radius {r.min():.4g}..{r.max():.4g}" if len(r) else "no radius"
    return (f"{n_samples:,} samples -> {n_centres:,} centres ({n_samples - n_centres:,} dropped by the stability "
            f"guard), {n_kept:,} kept after simplification; {rng}")


def run(args) -> int:
    """Compute the skeleton of ``args.input`` and write it to ``args.output``.

    Parameters
    ----------
    args : argparse.Namespace
        ``input``, ``output``, ``outer``, ``min_angle``, ``simplify``.

    Returns
    -------
    int
        0.

    Raises
    ------
    DatasetError
        For a cloud without normals, another dataset type, a bad angle or fraction, an output format that
        cannot hold points, an empty skeleton.
    """
    keep = check_keep(args.simplify)
    min_angle = check_min_angle(args.min_angle)
    io.check_output(args.output, "points")
    ds = read_dataset(args.input)
    check_source(ds, str(args.input))
    t0 = time.perf_counter()
    bar = TerminalProgress("skeleton")
    n, res, full = compute(ds, outer=args.outer, min_angle=min_angle, progress=bar)
    rows = kept_rows(res, keep)
    out = full.subset(rows)
    bar.done()
    seconds = time.perf_counter() - t0
    if out.n_points == 0:
        raise DatasetError("skeleton: no centre passed the stability guard (nothing written); try a smaller "
                           "--min-angle")
    io.write(args.output, out)
    side = "outer" if args.outer else "inner"
    print(f"skeleton ({side}, min angle {min_angle:g}°{'' if keep is None else f', keep {keep:g}'}): "
          + describe(n, full.n_points, out.n_points, out.radii))
    print(f"wrote {args.output} ({out.n_points:,} centres with radius)")
    print(f"time {seconds:.2f} s")
    return 0

"""``splatview metrics MESH [REFERENCE] [--json] [--samples N] [--seed S]``.

For MESH (any triangle-mesh file): triangles, vertices, boundary and non-manifold edges, non-manifold
vertices, watertightness, genus, components, orientation consistency, degenerate faces, the angle range and
the aspect-ratio histogram. With REFERENCE (a mesh or a point cloud): the symmetric Chamfer and Hausdorff
distances (exact to the triangles, on ``--samples`` area-uniform samples per surface; as fractions of the
reference's bounding-box diagonal and absolute) and the normal consistency.
"""
from __future__ import annotations

import argparse
import json
import math

from splatview.algorithms.core.datasets import DatasetError, PointCloud, TriangleMesh
from splatview.algorithms.reconstruct.metrics import MAX_SAMPLES, compare, mesh_metrics

from ._common import TerminalProgress, read_dataset


def _samples(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--samples must be an integer, got {text!r}") from None
    if not 1 <= n <= MAX_SAMPLES:
        raise argparse.ArgumentTypeError(f"--samples must be in [1, {MAX_SAMPLES}], got {text!r}")
    return n


def register(sub) -> None:
    """Add the ``metrics`` subcommand.

    Parameters
    ----------
    sub : argparse subparsers action
        What ``ArgumentParser.add_subparsers()`` returned.
    """
    p = sub.add_parser("metrics", help="topology and quality of a triangle mesh; Chamfer/Hausdorff distances "
                                       "and normal consistency against a reference mesh or cloud")
    p.add_argument("mesh", metavar="MESH", help="a triangle-mesh file")
    p.add_argument("reference", metavar="REFERENCE", nargs="?", default=None,
                   help="a mesh or point-cloud file to compare with (optional)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--samples", type=_samples, default=100_000, metavar="N",
                   help="surface samples per mesh for the distances (default 100000)")
    p.add_argument("--seed", type=int, default=0, help="seed of the surface sampling (default 0)")
    p.set_defaults(func=run)


def _finite(x):
    """JSON-safe copy: infinities and NaN as null."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    return x


def _yes(b: bool) -> str:
    return "yes" if b else "no"


def _print_metrics(name: str, m: dict) -> None:
    print(f"{name}: triangle mesh")
    rows = [
        ("triangles", m["triangles"]),
        ("vertices", f"{m['vertices']} ({m['unused_vertices']} unused)"),
        ("edges", m["edges"]),
        ("boundary edges", m["boundary_edges"]),
        ("non-manifold edges", m["nonmanifold_edges"]),
        ("non-manifold vertices", m["nonmanifold_vertices"]),
        ("watertight", _yes(m["watertight"])),
        ("components", m["components"]),
        ("Euler characteristic", m["euler_characteristic"]),
        ("genus", "n/a (not closed and manifold)" if m["genus"] is None else m["genus"]),
        ("oriented", _yes(m["oriented"]) + ("" if m["oriented"] else f" ({m['misoriented_edges']} edges disagree)")),
        ("degenerate faces", m["degenerate_faces"]),
        ("area", f"{m['area']:.6g}"),
        ("angles", "n/a" if m["min_angle"] is None else f"{m['min_angle']:.2f}° .. {m['max_angle']:.2f}°"),
    ]
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"  {k:<{width}}  {v}")
    h = m["aspect_histogram"]
    e = h["edges"]
    print("  aspect ratio (1 = equilateral):")
    for i, c in enumerate(h["counts"]):
        hi = "inf" if not math.isfinite(e[i + 1]) else f"{e[i + 1]:g}"
        label = f"[{e[i]:g}, {hi})"
        print(f"    {label:<12} {c}")


def _print_compare(name: str, r: dict) -> None:
    what = (f"{r['samples']} samples per surface" if r["reference"] == "mesh" else
            f"{r['samples']} mesh samples, all {r['reference_samples']} cloud points")
    print(f"against {name} ({r['reference']}, {what}, bounding-box diagonal {r['diagonal']:.6g}):")
    nc = "n/a (the cloud has no normals)" if r["normal_consistency"] is None else f"{r['normal_consistency']:.6f}"
    rows = [
        ("Chamfer", f"{r['chamfer']:.6g} of the diagonal ({r['chamfer_abs']:.6g})"),
        ("Hausdorff", f"{r['hausdorff']:.6g} of the diagonal ({r['hausdorff_abs']:.6g})"),
        ("mean mesh -> reference", f"{r['mean_to_reference']:.6g}"),
        ("mean reference -> mesh", f"{r['mean_from_reference']:.6g}"),
        ("max mesh -> reference", f"{r['max_to_reference']:.6g}"),
        ("max reference -> mesh", f"{r['max_from_reference']:.6g}"),
        ("normal consistency", nc),
    ]
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"  {k:<{width}}  {v}")
    if r["reference"] == "cloud":
        print("  (mesh -> cloud distances go to the nearest cloud point: a cloud has no surface)")


def run(args) -> int:
    """Print the metrics of ``args.mesh`` and, with ``args.reference``, the distances between the two.

    Parameters
    ----------
    args : argparse.Namespace
        ``mesh``, ``reference`` (or None), ``json``, ``samples``, ``seed``.

    Returns
    -------
    int
        0.
    """
    mesh = read_dataset(args.mesh)
    if not isinstance(mesh, TriangleMesh):
        raise DatasetError(f"{args.mesh}: expected a triangle mesh, got a {type(mesh).__name__}")
    m = mesh_metrics(mesh)
    out = {"file": str(args.mesh), "metrics": m}
    if args.reference is not None:
        ref = read_dataset(args.reference)
        if not isinstance(ref, (TriangleMesh, PointCloud)):
            raise DatasetError(f"{args.reference}: expected a triangle mesh or a point cloud, got a "
                               f"{type(ref).__name__}")
        progress = None if args.json else TerminalProgress("comparing")
        r = compare(mesh, ref, samples=args.samples, seed=args.seed, progress=progress)
        if progress is not None:
            progress.done()
        out["reference"] = str(args.reference)
        out["compare"] = r
    if args.json:
        print(json.dumps(_finite(out)))
        return 0
    _print_metrics(args.mesh, m)
    if args.reference is not None:
        _print_compare(args.reference, out["compare"])
    return 0

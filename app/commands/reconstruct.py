"""``splatview reconstruct IN -o OUT.ply --method hoppe|rbf|local-delaunay|patches|alpha|ball-pivot|poisson``
with each method's parameters (``--alpha``, ``--radii R1,R2,..``, ``--depth``, ``--screening``, ``--trim``,
``--cell``, ``--k``, ``--support``, ``--angle``, ...; see :data:`splatview.algorithms.reconstruct.methods.METHODS`).

A triangle mesh from a point cloud (or a mesh's vertices). Parameters left out are derived from the data
(the sampling spacing, the methods' suggested radii and alpha) and printed with the ones given, so the
user sees what was used. Methods that need normals use the file's, or estimate and orient them (k nearest
neighbours, minimum spanning tree). After writing, one line of metrics of the result (triangles, boundary
and non-manifold edges, watertightness, genus, minimum angle) and its Chamfer / Hausdorff distance to the
input points as fractions of their bounding-box diagonal.

``patches`` segments the cloud into surfaces: OUT gets the labelled cloud (point attributes ``surface``,
-1 for outliers, and ``outlier``) and ``OUT_surface0.ply``, ``OUT_surface1.ply``, ... one mesh per surface
(same extension as OUT).
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

from splatview.algorithms import io
from splatview.algorithms.core.datasets import DatasetError, TriangleMesh

from ._common import TerminalProgress, read_dataset


def _parser(kind: str, option: str):
    def parse(text: str):
        try:
            if kind == "int":
                return int(text)
            if kind == "float":
                return float(text)
            vals = tuple(float(v) for v in text.split(","))
        except ValueError:
            what = {"int": "an integer", "float": "a number"}.get(kind, "comma-separated numbers")
            raise argparse.ArgumentTypeError(f"{option} must be {what}, got {text!r}") from None
        return vals
    return parse


def _options() -> dict:
    """Option name -> (kind, help text naming the methods) over all methods' parameters."""
    from splatview.algorithms.reconstruct.methods import METHODS
    opts: dict[str, tuple[str, dict]] = {}
    for spec in METHODS.values():
        for p in spec.params:
            helps = opts.setdefault(p.name, (p.kind, {}))[1]
            helps.setdefault(p.help, []).append(spec.name)
    return {name: (kind, "; ".join(f"{', '.join(ms)}: {h}" for h, ms in helps.items()))
            for name, (kind, helps) in opts.items()}


def register(sub) -> None:
    """Add the ``reconstruct`` subcommand.

    Parameters
    ----------
    sub : argparse subparsers action
        What ``ArgumentParser.add_subparsers()`` returned.
    """
    from splatview.algorithms.reconstruct.methods import METHODS
    p = sub.add_parser("reconstruct", help="triangle mesh from a point cloud (Poisson, ball pivoting, alpha "
                                           "shapes, Hoppe, RBF, local Delaunay, surface patches)",
                       description="Surface reconstruction; parameters left out are derived from the data "
                                   "and printed. Methods: " + "; ".join(f"{s.name}: {s.summary}"
                                                                        for s in METHODS.values()))
    p.add_argument("input", metavar="IN", help="a point cloud or mesh (its vertices are used)")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="output mesh (e.g. .ply)")
    p.add_argument("--method", choices=tuple(METHODS), required=True)
    for name, (kind, text) in _options().items():
        option = "--" + name.replace("_", "-")
        metavar = "R1,R2,.." if kind == "floats" else name.upper()
        p.add_argument(option, dest=name, type=_parser(kind, option), default=None, metavar=metavar,
                       help=text.replace("%", "%%"))
    p.set_defaults(func=run)


def _fmt(v) -> str:
    if v is None:
        return "auto"
    if isinstance(v, tuple):
        return ",".join(_fmt(x) for x in v)
    if isinstance(v, float):
        return "inf" if v == math.inf else f"{v:.4g}"
    return str(v)


def _given(args) -> dict:
    """The method's parameters given on the command line (DatasetError for another method's)."""
    from splatview.algorithms.reconstruct.methods import METHODS
    own = {p.name for p in METHODS[args.method].params}
    given = {name: getattr(args, name) for name in _options() if getattr(args, name, None) is not None}
    wrong = ["--" + n.replace("_", "-") for n in given if n not in own]
    if wrong:
        takes = ", ".join("--" + n.replace("_", "-") for n in own) or "no options"
        raise DatasetError(f"{', '.join(wrong)}: not a parameter of --method {args.method} (it takes {takes})")
    return given


def _outputs(out: str, results: list) -> list[tuple[Path, object]]:
    path = Path(out)
    if len(results) == 1:
        return [(path, results[0][1])]
    files = []
    for name, ds in results:
        if isinstance(ds, TriangleMesh):
            files.append((path.with_name(f"{path.stem}_{name.replace(' ', '')}{path.suffix}"), ds))
        else:
            files.append((path, ds))
    return files


def run(args) -> int:
    """Reconstruct a surface from ``args.input`` by ``args.method`` and write it to ``args.output``.

    Parameters
    ----------
    args : argparse.Namespace
        ``input``, ``output``, ``method`` and the methods' parameters (None: from the data).

    Returns
    -------
    int
        0.

    Raises
    ------
    DatasetError
        For another method's option, a value out of range, an input that is not a cloud or mesh (or too
        small, or not finite), an output format that cannot hold a mesh, and the method's own refusals
        (a Poisson depth that does not fit memory, a grid too large).
    """
    from splatview.algorithms.reconstruct.methods import (
        METHODS,
        check_params,
        default_source,
        input_cloud,
        method_defaults,
        run_method,
        summarize,
    )

    given = check_params(args.method, _given(args))
    cloud = input_cloud(read_dataset(args.input))
    io.check_output(args.output, "surface")
    if args.method == "patches":
        io.check_output(args.output, "points")
    values = {**method_defaults(cloud, args.method), **given}
    spec = METHODS[args.method]
    words = {"auto": " (default)", "default": " (default)", "data": " (from the data)"}
    print(f"{args.method}: " + ", ".join(
        f"{k}={spec.param(k).none if v is None else _fmt(v)}{'' if k in given else words[default_source(spec, k, v)]}"
        for k, v in values.items()))
    bar = TerminalProgress("reconstruct")
    results = run_method(cloud, args.method, given, progress=bar)
    bar.done()
    empty = [nm for nm, ds in results if isinstance(ds, TriangleMesh) and ds.n_faces == 0]
    if empty and len(empty) == sum(isinstance(ds, TriangleMesh) for _, ds in results):
        raise DatasetError(f"{args.method}: the result has no triangles (nothing written); try other parameters")
    for path, ds in _outputs(args.output, results):
        io.write(path, ds)
        print(f"wrote {path} ({type(ds).__name__}, {ds.n_points} points, {ds.n_cells} cells)")
    meshes = [(nm, ds) for nm, ds in results if isinstance(ds, TriangleMesh)]
    for nm, mesh in meshes:
        line = ", ".join(summarize(mesh, cloud if len(meshes) == 1 else None))
        print(f"{nm}: {line}" if len(meshes) > 1 else line)
    return 0

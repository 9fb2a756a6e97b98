"""``splatview simplify IN -o OUT --method decimate|cluster|floating|qem|envelope|progressive
(--target FRACTION | --faces N | --epsilon E)``: a coarser triangle mesh.

``decimate`` (Schroeder's vertex removal) keeps a subset of the input vertices; ``cluster`` and ``floating``
(vertex clustering on a grid or floating cells) take the cell size or radius as ``--epsilon`` (default 1/64 of
the diagonal; with ``--target`` / ``--faces`` it is searched); ``qem`` (quadric edge collapse) and
``decimate`` read ``--epsilon`` as their error bound; ``envelope`` keeps the result within ``--epsilon`` of
the input (default 0.5% of the diagonal). ``qem --attributes NAMES`` makes the quadrics attribute-aware.
``progressive`` builds a progressive mesh, writes its vertex-split records to OUT with the suffix ``.pmesh``
(``splatview lod`` extracts any level) and OUT the level at the target (default: the base mesh). Prints the
values used, the counts and metrics before and after (boundary and non-manifold edges, watertightness, minimum
angle, Hausdorff distance) and the time. See :mod:`splatview.algorithms.mesh.operations`.
"""
from __future__ import annotations

from pathlib import Path

from splatview.algorithms import io
from splatview.algorithms.core.datasets import DatasetError

from ._mesh import number, progress_bar, read_mesh, write_and_report

METHODS = ("decimate", "cluster", "floating", "qem", "envelope", "progressive")


def register(sub) -> None:
    """Add the ``simplify`` subcommand.

    Parameters
    ----------
    sub : argparse subparsers action
        What ``ArgumentParser.add_subparsers()`` returned.
    """
    from splatview.algorithms.mesh.operations import SIMPLIFY_METHODS
    p = sub.add_parser("simplify", help="simplify a triangle mesh (decimation, clustering, quadrics, envelopes, "
                                        "progressive meshes)",
                       description="Mesh simplification toward a face target or an error bound. Methods: " +
                                   "; ".join(f"{s.name}: {s.summary}" for s in SIMPLIFY_METHODS.values()))
    p.add_argument("input", metavar="IN", help="a triangle mesh")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="output mesh (e.g. .ply)")
    p.add_argument("--method", required=True, choices=tuple(m for m in METHODS if m in SIMPLIFY_METHODS))
    aim = p.add_mutually_exclusive_group()
    aim.add_argument("--target", type=number("--target"), metavar="FRACTION",
                     help="fraction of the faces to keep, in (0, 1] (default 0.5; progressive: the base mesh)")
    aim.add_argument("--faces", type=number("--faces", int), metavar="N", help="number of faces to keep")
    aim.add_argument("--epsilon", type=number("--epsilon"), metavar="E",
                     help="error bound in the mesh's units: decimate/qem maximum error, envelope width, "
                          "cluster cell size, floating cell radius")
    p.add_argument("--feature-angle", type=number("--feature-angle"), default=None, metavar="DEG",
                   help="decimate: dihedral angle above which an edge is a kept feature (default 30)")
    p.add_argument("--attributes", default=None, metavar="NAME,..",
                   help="qem: point attributes (or normals, colors) the quadrics also preserve")
    p.add_argument("--attribute-weight", type=number("--attribute-weight"), default=None, metavar="W",
                   help="qem: weight of those attributes (their range counts as W diagonals; default 1)")
    p.add_argument("--placement", choices=("optimal", "endpoint"), default=None,
                   help="qem, progressive: the kept vertex at the quadric's minimum (default) or at an input "
                        "position")
    p.set_defaults(func=run)


#: method options -> the parameter they set
OPTIONS = {"feature_angle": "--feature-angle", "attributes": "--attributes", "attribute_weight": "--attribute-weight",
           "placement": "--placement"}


def pmesh_path(output) -> Path:
    """Where ``simplify --method progressive`` writes the progressive mesh: OUT with the suffix ``.pmesh``.

    Parameters
    ----------
    output : str or path-like

    Returns
    -------
    Path
    """
    return Path(output).with_suffix(".pmesh")


def run(args) -> int:
    """Simplify ``args.input`` by ``args.method`` and write it to ``args.output``.

    Parameters
    ----------
    args : argparse.Namespace
        ``input``, ``output``, ``method``, ``target``, ``faces``, ``epsilon`` and the methods' options
        (``feature_angle``, ``attributes``, ``attribute_weight``, ``placement``).

    Returns
    -------
    int
        0.

    Raises
    ------
    DatasetError
        For an input that is not a triangle mesh, bad values, an option the method does not take, an output
        format that cannot hold a mesh.
    """
    from splatview.algorithms.mesh.operations import SIMPLIFY_METHODS, run_simplify
    own = {p.name for p in SIMPLIFY_METHODS[args.method].params}
    params = {k: getattr(args, k) for k in OPTIONS if getattr(args, k, None) is not None}
    wrong = [OPTIONS[k] for k in params if k not in own]
    if wrong:
        takes = ", ".join(OPTIONS[k] for k in OPTIONS if k in own) or "none of them"
        raise DatasetError(f"{', '.join(wrong)}: not a parameter of --method {args.method} (it takes {takes})")
    io.check_output(args.output, "surface")
    mesh = read_mesh(args.input, "simplify")
    bar = progress_bar(f"simplify {args.method}")
    result = run_simplify(args.method, mesh, target=args.target, faces=args.faces, epsilon=args.epsilon,
                          progress=bar, **params)
    bar.done()
    extra = []
    if result.progressive is not None:
        pm = result.progressive
        path = pmesh_path(args.output)
        pm.save(path)
        extra.append(f"wrote {path} (progressive mesh, {pm.n_faces_min:,}..{pm.n_faces_max:,} faces, "
                     f"{pm.n_vertices_min:,}..{pm.n_vertices_max:,} vertices; splatview lod {path} --faces N "
                     f"-o OUT extracts a level)")
    asked = args.faces if args.faces is not None else (
        round(args.target * mesh.n_faces) if args.target is not None else None)
    if asked is not None:
        extra.insert(0, f"asked for {asked:,} faces, got {result.mesh.n_faces:,}")
    write_and_report(args, f"simplify {args.method}", mesh, result, extra=extra)
    return 0

"""What the mesh-processing commands share (``simplify``, ``lod``, ``subdivide``, ``smooth``, ``transform``,
``remesh``, ``curvature``): reading a triangle mesh, number options, and printing what an operation did
(the values used, marked "(from the data)" where derived, the counts and metrics before and after, the time)
after writing the result."""
from __future__ import annotations

import argparse
import time

from splatview.algorithms import io
from splatview.algorithms.core.datasets import DatasetError, TriangleMesh

from ._common import TerminalProgress, read_dataset


def number(option: str, cast=float):
    """An argparse ``type`` reading one number (negative values allowed).

    Parameters
    ----------
    option : str
        How error messages name the option.
    cast : type
        ``float`` or ``int``.

    Returns
    -------
    callable
        ``parse(text) -> number``, raising ``argparse.ArgumentTypeError`` otherwise.
    """
    def parse(text: str):
        try:
            return cast(text)
        except ValueError:
            what = "an integer" if cast is int else "a number"
            raise argparse.ArgumentTypeError(f"{option} must be {what}, got {text!r}") from None
    return parse


def read_mesh(path, who: str) -> TriangleMesh:
    """Read ``path`` and check it is a triangle mesh with triangles.

    Parameters
    ----------
    path : str or path-like
    who : str
        The command, as the error names it.

    Returns
    -------
    TriangleMesh

    Raises
    ------
    DatasetError
        For another dataset type or a mesh without triangles.
    """
    ds = read_dataset(path)
    if not isinstance(ds, TriangleMesh):
        raise DatasetError(f"{who}: {path} holds a {type(ds).__name__}; {who} needs a triangle mesh")
    if ds.n_faces == 0:
        raise DatasetError(f"{who}: {path} has no triangles")
    return ds


def progress_bar(who: str) -> TerminalProgress:
    """The progress bar of a command (stderr).

    Parameters
    ----------
    who : str

    Returns
    -------
    TerminalProgress
    """
    return TerminalProgress(who)


def write_and_report(args, who: str, before, result, *, hausdorff: bool = True, extra: list[str] | None = None) -> None:
    """Write ``result.mesh`` to ``args.output`` (atomically, through the io layer) and print the values used,
    what was written, the before/after metrics (:func:`~splatview.algorithms.mesh.operations.summarize`) and
    the time.

    Parameters
    ----------
    args : argparse.Namespace
        ``output``.
    who : str
        The command and method (``"simplify qem"``).
    before : Dataset
        The input.
    result : OperationResult
        What the operation made.
    hausdorff : bool
        Whether to measure the Hausdorff distance between input and result.
    extra : list of str, optional
        More lines printed after the metrics.
    """
    from splatview.algorithms.mesh.operations import describe_values, summarize, summary_lines
    ds = result.mesh
    if isinstance(ds, TriangleMesh) and ds.n_faces == 0:
        raise DatasetError(f"{who}: the result has no triangles (nothing written); try other parameters")
    print(f"{who}: {describe_values(result)}")
    io.write(args.output, ds)
    print(f"wrote {args.output} ({type(ds).__name__}, {ds.n_points:,} points, {ds.n_cells:,} cells)")
    t0 = time.perf_counter()
    summary = summarize(before, ds, hausdorff=hausdorff)
    print(", ".join(summary_lines(summary)))
    for line in extra or ():
        print(line)
    print(f"time {result.seconds:.2f} s (metrics {time.perf_counter() - t0:.2f} s)")


def run_and_report(args, who: str, name: str, params: dict, *, label: str | None = None) -> int:
    """Read ``args.input`` as a triangle mesh, run the operation ``name`` on it with a progress bar, then write
    and report the result (:func:`write_and_report`).

    Parameters
    ----------
    args : argparse.Namespace
        ``input``, ``output``.
    who : str
        The command, as messages about the input name it.
    name : str
        The operation (:func:`~splatview.algorithms.mesh.operations.run_operation`).
    params : dict
        Its parameters; None values are left to the operation (derived from the data or its default).
    label : str, optional
        The command and method as the progress bar and the report name them (default ``who``).

    Returns
    -------
    int
        0.
    """
    from splatview.algorithms.mesh.operations import run_operation
    io.check_output(args.output, "surface")
    mesh = read_mesh(args.input, who)
    bar = progress_bar(label or who)
    result = run_operation(name, mesh, {k: v for k, v in params.items() if v is not None}, progress=bar)
    bar.done()
    write_and_report(args, label or who, mesh, result)
    return 0

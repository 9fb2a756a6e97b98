"""File I/O: ``read(path, **options)`` and ``write(path, dataset, **options)`` dispatch on the extension.

Format modules register themselves in :data:`READERS` / :data:`WRITERS` (keyed by lower-case
extension including the dot, e.g. ``".ply"``, ``".nii.gz"``). Every reader raises
:class:`~splatview.algorithms.core.datasets.DatasetError` naming the file, the line or byte offset and
the fault (any other exception is a bug); readers warn through :func:`._util.warn`, held back until the
read succeeds. Every writer writes atomically through :func:`atomic_write`.
"""
from __future__ import annotations

import warnings
from pathlib import Path
from typing import Callable

import numpy as np

from ..core.datasets import Dataset, DatasetError, ImageData, PointCloud, RectilinearGrid, StructuredGrid, TriangleMesh
from ._atomic import atomic_write  # noqa: F401 - re-exported for format modules
from ._util import MAX_ALLOC_BYTES, check_alloc, held_warnings  # noqa: F401 - re-exported for format modules

READERS: dict[str, Callable[..., Dataset]] = {}
WRITERS: dict[str, Callable[..., None]] = {}


def register_reader(*exts: str) -> Callable[[Callable[..., Dataset]], Callable[..., Dataset]]:
    """Decorator registering a reader function in :data:`READERS` for each extension.

    Parameters
    ----------
    *exts : str
        Extensions including the dot (``".ply"``, ``".nii.gz"``); stored lower-case.

    Returns
    -------
    callable
        The decorator; it returns the reader unchanged.
    """
    def deco(fn):
        for e in exts:
            READERS[e.lower()] = fn
        return fn
    return deco


def register_writer(*exts: str) -> Callable[[Callable[..., None]], Callable[..., None]]:
    """Decorator registering a writer function in :data:`WRITERS` for each extension.

    Parameters
    ----------
    *exts : str
        Extensions including the dot (``".ply"``, ``".nii.gz"``); stored lower-case.

    Returns
    -------
    callable
        The decorator; it returns the writer unchanged.
    """
    def deco(fn):
        for e in exts:
            WRITERS[e.lower()] = fn
        return fn
    return deco


def _ext(path: Path, table: dict) -> str:
    name = path.name.lower()
    for e in sorted(table, key=len, reverse=True):  # longest match first: .nii.gz before .gz
        if name.endswith(e):
            return e
    return path.suffix.lower()


def read(path, **options) -> Dataset:
    """Read a dataset; the format follows the extension (``format=".ply"`` overrides).

    Parameters
    ----------
    path : str or Path
        The file.
    **options
        ``format`` (an extension such as ``".ply"``) and the reader's own options.

    Returns
    -------
    Dataset
        A PointCloud, TriangleMesh, UnstructuredGrid, ImageData, RectilinearGrid or StructuredGrid whose
        extent lies within the float32 range.

    Raises
    ------
    DatasetError
        For every problem with the file, naming the file (and the line or byte offset where known). The
        reader's warnings (``"<file>: ... ignored"``) are emitted only when the read succeeds.
    """
    path = Path(path)
    if path.is_dir():
        raise DatasetError(f"{path}: is a directory, not a file")
    ext = options.pop("format", None) or _ext(path, READERS)
    if not ext.startswith("."):
        ext = "." + ext
    reader = READERS.get(ext.lower())
    if reader is None:
        what = "no file extension" if ext == "." else f"unknown file format {ext!r}"
        raise DatasetError(f"{path}: {what} (readable: {', '.join(sorted(READERS))})")
    if not path.exists():
        raise DatasetError(f"{path}: no such file")
    if not path.is_file():         # a FIFO, socket or device would block or never end
        raise DatasetError(f"{path}: not a regular file")
    try:
        # numpy's floating-point warnings (overflow in a cast, ...) say nothing a reader's own checks do not;
        # the reader's warnings are held back and emitted only when the read succeeds
        with held_warnings() as pending, np.errstate(all="ignore"):
            ds = reader(path, **options)
            _check_extent(path, ds)
    except DatasetError:
        raise
    except (MemoryError, OverflowError) as exc:
        raise DatasetError(f"{path}: data too large or header inconsistent ({type(exc).__name__}: {exc})") from None
    except (ValueError, IndexError, KeyError, UnicodeDecodeError, EOFError, OSError) as exc:
        raise DatasetError(f"{path}: malformed {ext[1:].upper()} file ({type(exc).__name__}: {exc})") from None
    for message in pending:
        warnings.warn(message, UserWarning, stacklevel=2)
    return ds


_F32MAX = float(np.finfo(np.float32).max)


def _check_extent(path, ds) -> None:
    """Every later step (framing, rendering) works in float32: refuse an extent beyond its range."""
    if ds.n_points:
        b = np.asarray(ds.bounds, np.float64)
        if not (np.isfinite(b).all() and np.abs(b).max() <= _F32MAX):
            raise DatasetError(f"{path}: the data's extent {b.tolist()} is beyond the float32 range")


def write(path, dataset: Dataset, **options) -> Path:
    """Write ``dataset``; the format follows the extension. Atomic: temp file + rename.

    Parameters
    ----------
    path : str or Path
        The file to write.
    dataset : Dataset
        The dataset; the format must be able to hold its kind.
    **options
        ``format`` (an extension such as ``".ply"``, overriding the file's) and the writer's own options.

    Returns
    -------
    Path
        ``path`` as a :class:`~pathlib.Path`.

    Raises
    ------
    DatasetError
        For an unknown or missing extension, a directory as ``path``, or something that is not a dataset.
    """
    path = Path(path)
    ext = options.pop("format", None) or _ext(path, WRITERS)
    if not ext.startswith("."):
        ext = "." + ext
    writer = WRITERS.get(ext.lower())
    if writer is None:
        what = "no file extension to choose a format by" if ext == "." else f"cannot write format {ext!r}"
        raise DatasetError(f"{path}: {what} (writable: {', '.join(sorted(WRITERS))})")
    if path.is_dir():
        raise DatasetError(f"{path}: is a directory; give a file name")
    if not isinstance(dataset, Dataset):
        raise DatasetError(f"{path}: expected a dataset, got {type(dataset).__name__}")
    writer(path, dataset, **options)
    return path


# what each writable extension can hold, by result kind: "points" (PointCloud), "surface" (TriangleMesh),
# "cells" (UnstructuredGrid with volume / mixed cells), "image", "rectilinear", "structured"
_HOLDS = {
    ".ply": {"points", "surface"}, ".obj": {"points", "surface"}, ".off": {"points", "surface"},
    ".stl": {"surface"}, ".xyz": {"points", "surface"}, ".vtp": {"points", "surface"},
    ".vtu": {"points", "surface", "cells"}, ".vti": {"image"}, ".nrrd": {"image"}, ".nii": {"image"},
    ".nii.gz": {"image"}, ".mhd": {"image"}, ".mha": {"image"}, ".raw": {"image"},
    ".vtr": {"rectilinear"}, ".vts": {"structured"},
}
_KIND_NAMES = {"points": "a point cloud", "surface": "a triangle mesh", "cells": "an unstructured grid of cells",
               "image": "image data (a uniform grid)", "rectilinear": "a rectilinear grid",
               "structured": "a structured grid"}


def kind_of(ds) -> str:
    """The ``check_output`` kind of a dataset.

    Parameters
    ----------
    ds : Dataset
        Any dataset.

    Returns
    -------
    str
        ``"points"``, ``"surface"``, ``"image"``, ``"rectilinear"``, ``"structured"``, or ``"cells"`` for
        anything else (an unstructured grid).
    """
    for cls, k in ((PointCloud, "points"), (TriangleMesh, "surface"), (ImageData, "image"),
                   (RectilinearGrid, "rectilinear"), (StructuredGrid, "structured")):
        if isinstance(ds, cls):
            return k
    return "cells"


def check_output(path, kind: str) -> None:
    """Before a long computation: raise DatasetError when ``path``'s format cannot hold a result of
    ``kind`` (see ``_HOLDS``), naming the formats that can. Unknown extensions are left to :func:`write`.

    Parameters
    ----------
    path : str or Path
        The output file the result will be written to.
    kind : str
        The result's kind as :func:`kind_of` names it (``"points"``, ``"surface"``, ``"cells"``, ``"image"``,
        ``"rectilinear"``, ``"structured"``).
    """
    path = Path(path)
    ext = _ext(path, WRITERS)
    holds = _HOLDS.get(ext)
    if holds is None or kind in holds:
        return
    fits = [e for e, h in _HOLDS.items() if kind in h]
    raise DatasetError(f"{path}: the result will be {_KIND_NAMES.get(kind, kind)}, which {ext} cannot store "
                       f"(use {', '.join(fits)})")


def readable_extensions() -> list[str]:
    """The extensions :func:`read` dispatches on.

    Returns
    -------
    list of str
        Lower-case extensions with the dot, sorted.
    """
    return sorted(READERS)


def writable_extensions() -> list[str]:
    """The extensions :func:`write` dispatches on.

    Returns
    -------
    list of str
        Lower-case extensions with the dot, sorted.
    """
    return sorted(WRITERS)


# Format modules register on import.
from . import formats  # noqa: E402,F401 - imported last: format modules register themselves with this module

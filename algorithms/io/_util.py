"""Shared helpers for readers: allocation guards against lying headers."""
from __future__ import annotations

import contextlib
import contextvars
import re
import warnings
from typing import Iterator

from ..core.datasets import (
    CellType,
    DatasetError,
    Grid,
    ImageData,
    PointCloud,
    RectilinearGrid,
    TriangleMesh,
    UnstructuredGrid,
)

MAX_ALLOC_BYTES = 8 * 1024**3  # never allocate more than this for one array from a header's claim


_PENDING: contextvars.ContextVar[list | None] = contextvars.ContextVar("splatview_read_warnings", default=None)


def warn(message: str) -> None:
    """A reader's warning. Inside :func:`~splatview.algorithms.io.read` it is held back and emitted only when
    the read succeeds, so a read that ends in an error reports the error alone; outside a read it is emitted
    at once as a :class:`UserWarning`.

    Parameters
    ----------
    message : str
        ``"<file>: what was ignored"``.
    """
    pending = _PENDING.get()
    if pending is None:
        warnings.warn(message, UserWarning, stacklevel=3)
    else:
        pending.append(message)


@contextlib.contextmanager
def held_warnings() -> Iterator[list[str]]:
    """Collect :func:`warn` messages for the duration of one read (per thread / task, via a context
    variable).

    Returns
    -------
    context manager yielding list of str
        The messages held back; the caller emits them when the read succeeds.
    """
    token = _PENDING.set([])
    try:
        yield _PENDING.get()
    finally:
        _PENDING.reset(token)


def check_alloc(path, what: str, count: int, itemsize: int, available: int | None = None) -> None:
    """Refuse a header's element count that cannot be backed by the file (``available`` bytes)
    or would exceed :data:`MAX_ALLOC_BYTES`."""
    if count < 0:
        raise DatasetError(f"{path}: {what}: negative count {count}")
    need = count * itemsize
    if need > MAX_ALLOC_BYTES:
        raise DatasetError(f"{path}: {what}: header claims {count} elements ({need} bytes), over the limit")
    if available is not None and need > available:
        raise DatasetError(f"{path}: {what}: header claims {count} elements ({need} bytes) "
                           f"but only {available} bytes remain in the file")


def _grid_formats(ds) -> str:
    if isinstance(ds, ImageData):
        return ".vti, .nrrd, .nii or .mhd"
    if isinstance(ds, RectilinearGrid):
        return ".vtr"
    return ".vts"


def points_or_surface(path, ds, fmt: str, *, faces: bool = True):
    """The dataset as the writer of a point / surface format ``fmt`` can store it, or a
    :class:`DatasetError` when writing would silently drop structure: a PointCloud or TriangleMesh
    as is; an UnstructuredGrid without cells as a PointCloud, one of only triangle cells as a
    TriangleMesh (``faces=True``); structured grids and other cells are refused, naming formats
    that keep them."""
    if isinstance(ds, (PointCloud, TriangleMesh)):
        return ds
    if isinstance(ds, Grid):
        raise DatasetError(f"{path}: {fmt} stores {'point clouds and triangle meshes' if faces else 'points'}; "
                           f"this {type(ds).__name__} "
                           f"with dims {ds.dims} would lose its grid (write {_grid_formats(ds)})")
    if isinstance(ds, UnstructuredGrid):
        if ds.n_cells == 0:
            return PointCloud(ds.points, point_data=ds.point_data)
        if faces and bool((ds.cell_types == CellType.TRIANGLE).all()):
            _, conn = ds.cells_of_type(CellType.TRIANGLE)
            return TriangleMesh(ds.points, conn, point_data=ds.point_data, cell_data=ds.cell_data)
        kinds = repr(ds).split(": ", 1)[-1].rstrip(")")
        raise DatasetError(f"{path}: {fmt} cannot store the cells of this UnstructuredGrid ({kinds}); "
                           f"write .vtu to keep them")
    raise DatasetError(f"{path}: {fmt} cannot store a {type(ds).__name__}")


MAX_NAME_BYTES = 255  # the usual file-system limit on one file name

_PATTERN_CONV = re.compile(r"%([-+ #0]*)(\d*)(?:\.(\d*))?([diouxX])")


def expand_pattern(path, where: str, fmt: str, lo: int, hi: int, step: int, max_files: int) -> list[str]:
    """The data-file names of a NRRD ``data file: fmt min max step`` / MetaImage ``ElementDataFile = fmt min
    max step`` header, checked before anything is formatted.

    Parameters
    ----------
    path : the header file (named in errors).
    where : the header location for errors, e.g. ``"line 7: data file"``.
    fmt : a printf pattern with exactly one integer conversion (``%d``, ``%03i``, ``%x`` ...); ``%%`` is a
        literal percent sign.
    lo, hi, step : the index range, ``hi`` included.
    max_files : the most files the header's sizes allow (each file holds at least one element).

    Returns
    -------
    list of str : ``len == (hi - lo) // step + 1`` file names, none longer than :data:`MAX_NAME_BYTES`.
    """
    if step == 0:
        raise DatasetError(f"{path}: {where}: step 0")
    if (hi - lo) * step < 0:
        raise DatasetError(f"{path}: {where}: bad range {lo} {hi} {step} (the step goes away from the end)")
    n = (hi - lo) // step + 1
    if n > max_files:
        raise DatasetError(f"{path}: {where}: the range {lo} {hi} {step} names {n} files but the sizes in the "
                           f"header allow at most {max_files}")
    convs = [m for m in _PATTERN_CONV.finditer(fmt)]
    rest = _PATTERN_CONV.sub("", fmt).replace("%%", "")
    if len(convs) != 1 or "%" in rest:
        raise DatasetError(f"{path}: {where}: bad file-name pattern {fmt[:60]!r} (expected one integer conversion "
                           "such as %d or %03d)")
    width, prec = convs[0].group(2), convs[0].group(3)
    if len(fmt) > MAX_NAME_BYTES or (width and int(width) > MAX_NAME_BYTES) or (prec and int(prec) > MAX_NAME_BYTES):
        raise DatasetError(f"{path}: {where}: file-name pattern {fmt[:60]!r} makes names longer than "
                           f"{MAX_NAME_BYTES} characters")
    names = [fmt % i for i in range(lo, hi + (1 if step > 0 else -1), step)]
    long = next((s for s in names if len(s) > MAX_NAME_BYTES), None)
    if long is not None:
        raise DatasetError(f"{path}: {where}: file name {long[:60]!r}... longer than {MAX_NAME_BYTES} characters")
    return names

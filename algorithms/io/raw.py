"""Headerless raw volumes (``.raw``) and the binary helpers shared by the volume formats.

``read(path, format=".raw", dims=(nx, ny, nz), dtype="<u2", spacing=(1, 1, 1), origin=(0, 0, 0),
offset=0, components=1, name="scalars")``. The file holds x fastest, then y, then z (then the
components fastest of all when ``components > 1``). Without an offset the file size must match the
data size exactly; with ``offset > 0`` trailing bytes are allowed; ``offset=-1`` takes the data from
the end of the file.

The helpers below (bounded decompression, guarded reads, file-order to grid-order conversion) are
used by the NRRD, MetaImage, NIfTI and VTK XML modules: every size claimed by a header is checked
against what the file can hold *before* anything is allocated.
"""
from __future__ import annotations

import bz2
import lzma
import zlib
from pathlib import Path

import numpy as np

from ..core.datasets import DatasetError, ImageData
from . import MAX_ALLOC_BYTES, atomic_write, check_alloc, register_reader, register_writer

# deflate cannot expand more than ~1032:1; a header claiming more than this from a compressed
# stream of a given size is lying, and we refuse before decompressing anything.
MAX_DEFLATE_RATIO = 1100
_CHUNK = 1 << 20


# ----------------------------------------------------------------------------- errors / dtypes


def fail(path, msg: str) -> DatasetError:
    """The error a reader or writer raises: ``"<path>: <msg>"``.

    Parameters
    ----------
    path : str or Path
        The file being read or written; it prefixes the error message.
    msg : str
        What is wrong, with the line or byte offset where known.

    Returns
    -------
    DatasetError
        The exception, for the caller to ``raise``.
    """
    return DatasetError(f"{path}: {msg}")


def parse_dtype(path, spec) -> np.dtype:
    """A numeric dtype from a user or header spec.

    Parameters
    ----------
    path : str or Path
        The file being read or written; it prefixes the error message.
    spec : str or numpy.dtype or type
        Anything :class:`numpy.dtype` accepts, e.g. ``"<u2"``.

    Returns
    -------
    numpy.dtype
        A bool, integer or float dtype of at most 8 bytes, byte order as given.

    Raises
    ------
    DatasetError
        For an unknown spec or a non-numeric or wider dtype.
    """
    try:
        dt = np.dtype(spec)
    except TypeError:
        raise fail(path, f"unknown dtype {spec!r}") from None
    if dt.kind not in "biuf" or dt.itemsize > 8:
        raise fail(path, f"unsupported dtype {spec!r} (numeric up to 8 bytes only)")
    return dt


def _ints(path, what, seq, n=None, minimum=1) -> tuple[int, ...]:
    try:
        vals = tuple(int(v) for v in seq)
        if any(float(v) != int(v) for v in seq):
            raise ValueError
    except (TypeError, ValueError):
        raise fail(path, f"{what} must be integers, got {seq!r}") from None
    if n is not None and len(vals) != n:
        raise fail(path, f"{what} needs {n} values, got {len(vals)}")
    for v in vals:
        if v < minimum:
            raise fail(path, f"{what} must be >= {minimum}, got {vals}")
    return vals


def element_count(path, what, shape) -> int:
    """Product of ``shape`` with an early refusal once it exceeds anything allocatable.

    Parameters
    ----------
    path : str or Path
        The file being read or written; it prefixes the error message.
    what : str
        What the shape belongs to, for the error message.
    shape : sequence of int
        The claimed extent per axis.

    Returns
    -------
    int
        The number of elements.

    Raises
    ------
    DatasetError
        When a partial product exceeds ``MAX_ALLOC_BYTES``.
    """
    n = 1
    for s in shape:
        n *= int(s)
        if n > MAX_ALLOC_BYTES:
            raise fail(path, f"{what}: header claims {tuple(shape)} elements, over the limit")
    return n


# ----------------------------------------------------------------------------- bounded reads


def read_exact(path, f, nbytes: int, where: int) -> bytes:
    """Read exactly ``nbytes`` from ``f`` (already positioned at byte ``where``).

    Parameters
    ----------
    path : str or Path
        The file being read or written; it prefixes the error message.
    f : binary file object
        Positioned at ``where``.
    nbytes : int
        How many bytes to read.
    where : int
        The byte offset of the read, for the error message.

    Returns
    -------
    bytes
        Exactly ``nbytes`` bytes.

    Raises
    ------
    DatasetError
        When the file ends sooner.
    """
    data = f.read(nbytes)
    if len(data) != nbytes:
        raise fail(path, f"truncated data at byte offset {where}: expected {nbytes} bytes, found {len(data)}")
    return data


def decompress_bounded(path, f, need: int, method: str, where: int,
                       available: int | None = None) -> bytearray:
    """Decompress from file object ``f`` until ``need`` bytes came out; never more.

    ``method``: "gzip" (also accepts zlib streams), "zlib", "bzip2" or "lzma". Memory grows only with
    data actually produced, so a lying header costs nothing and a bomb stops at ``need`` bytes.

    Parameters
    ----------
    path : str or Path
        The file being read or written; it prefixes the error message.
    f : binary file object
        Positioned at the start of the compressed stream.
    need : int
        Decompressed bytes wanted.
    method : str
        ``"gzip"``, ``"zlib"``, ``"bzip2"`` or ``"lzma"``.
    where : int
        Byte offset of the stream in the file, for error messages.
    available : int, optional
        Compressed bytes left in the file; with gzip/zlib a ``need`` beyond what deflate can expand them
        to is refused before anything is decompressed.

    Returns
    -------
    bytearray
        Exactly ``need`` bytes (concatenated streams are followed; output beyond ``need`` is dropped).

    Raises
    ------
    DatasetError
        For corrupt or truncated data, an impossible ratio, or an unsupported method.
    """
    if available is not None and method in ("gzip", "zlib") and need > available * MAX_DEFLATE_RATIO + 4096:
        raise fail(path, f"compressed data at byte offset {where}: header claims {need} bytes from "
                         f"{available} compressed bytes, impossible for {method}")
    check_alloc(path, "decompressed data", need, 1)

    def new():
        if method in ("gzip", "zlib"):
            return zlib.decompressobj(47)  # auto-detect gzip or zlib header
        if method == "bzip2":
            return bz2.BZ2Decompressor()
        if method == "lzma":
            return lzma.LZMADecompressor()
        raise fail(path, f"unsupported compression {method!r}")

    out = bytearray()
    d = new()
    consumed = 0
    pending = b""
    try:
        while len(out) < need:
            if pending:
                buf, pending = pending, b""
            else:
                buf = f.read(_CHUNK)
                if not buf:
                    break
                consumed += len(buf)
            if method in ("gzip", "zlib"):
                chunk = d.decompress(buf, need - len(out))
                out += chunk
                if d.unconsumed_tail:
                    pending = d.unconsumed_tail
                elif d.eof and d.unused_data:
                    rest = d.unused_data
                    if len(out) >= need:
                        break
                    d = new()  # concatenated gzip members
                    pending = rest
            else:
                chunk = d.decompress(buf, need - len(out))
                out += chunk
                # bz2/lzma keep unconsumed input internally; feed b"" until they need more
                while len(out) < need and not d.eof and not d.needs_input:
                    out += d.decompress(b"", need - len(out))
                if d.eof and d.unused_data and len(out) < need:
                    pending = d.unused_data
                    d = new()
    except (zlib.error, OSError, EOFError, lzma.LZMAError) as exc:
        raise fail(path, f"corrupt {method} data starting at byte offset {where} "
                         f"(after {consumed} compressed bytes): {exc}") from None
    if len(out) < need:
        raise fail(path, f"{method} data starting at byte offset {where} is truncated: "
                         f"expected {need} bytes uncompressed, got {len(out)}")
    del out[need:]
    return out


def read_block(path, fname, start: int, need: int, encoding: str = "raw", *, skip: int = 0,
               line_skip: int = 0, exact: bool = False) -> bytes | bytearray:
    """Read ``need`` data bytes of ``fname``: from byte ``start``, skip ``line_skip`` lines, then
    ``skip`` bytes (of the file for raw, of the decompressed stream otherwise; ``-1`` with raw: the
    data sit at the end of the file). ``exact``: no trailing bytes allowed (raw).

    Parameters
    ----------
    path : str or Path
        The file being read or written; it prefixes the error message.
    fname : str or Path
        The file holding the data (``path`` itself or a detached data file).
    start : int
        Byte offset where the data section begins.
    need : int
        Data bytes wanted.
    encoding : str
        ``"raw"`` or a compression method of :func:`decompress_bounded`.
    skip : int
        Bytes to skip after the lines; ``-1`` (raw only): take the last ``need`` bytes of the file.
    line_skip : int
        Lines to skip after ``start``.
    exact : bool
        Raw only: refuse trailing bytes after the data.

    Returns
    -------
    bytes or bytearray
        Exactly ``need`` bytes.

    Raises
    ------
    DatasetError
        For a missing or non-regular data file, an offset beyond its end, or too few (or, with ``exact``,
        too many) bytes.
    """
    fname = Path(fname)
    if not fname.exists():
        raise fail(path, f"data file {fname} does not exist")
    if fname.is_dir():
        raise fail(path, f"data file {fname} is a directory")
    if not fname.is_file():
        raise fail(path, f"data file {fname} is not a regular file")
    size = fname.stat().st_size
    with open(fname, "rb") as f:
        if start > size:
            raise fail(path, f"data offset {start} lies beyond the end of {fname.name} ({size} bytes)")
        f.seek(start)
        pos = start
        for i in range(line_skip):
            line = f.readline(1 << 20)
            if not line.endswith(b"\n"):
                raise fail(path, f"data file {fname.name}: cannot skip line {i + 1} of {line_skip} "
                                 f"(byte offset {pos})")
            pos += len(line)
        if encoding == "raw":
            if skip == -1:
                skip = size - pos - need
                if skip < 0:
                    raise fail(path, f"data file {fname.name} has {size - pos} bytes after offset {pos}, "
                                     f"fewer than the {need} data bytes")
            elif skip < 0:
                raise fail(path, f"negative byte skip {skip}")
            pos += skip
            avail = size - pos
            if need > avail:
                raise fail(path, f"truncated data in {fname.name}: expected {need} bytes at byte offset "
                                 f"{pos}, only {max(avail, 0)} remain")
            if exact and need != avail:
                raise fail(path, f"{fname.name} has {avail} data bytes after byte offset {pos}, "
                                 f"expected exactly {need}")
            f.seek(pos)
            return read_exact(path, f, need, pos)
        if skip < 0:
            raise fail(path, f"byte skip {skip} is only allowed with raw encoding")
        out = decompress_bounded(path, f, need + skip, encoding, pos, available=size - pos)
        if skip:
            del out[:skip]
        return out


def to_array(path, buf, dtype: np.dtype, count: int, where: str = "data") -> np.ndarray:
    """The first ``count`` values of ``buf`` as a 1-D array in native byte order.

    Parameters
    ----------
    path : str or Path
        The file being read or written; it prefixes the error message.
    buf : bytes or bytearray
        The raw data.
    dtype : numpy.dtype
        The values' dtype in the file (any byte order).
    count : int
        How many values.
    where : str
        What the data are, for the error message.

    Returns
    -------
    numpy.ndarray
        ``(count,)`` of ``dtype`` in native byte order (a view of ``buf`` when already native).

    Raises
    ------
    DatasetError
        When ``buf`` holds fewer than ``count`` values.
    """
    if len(buf) < count * dtype.itemsize:
        raise fail(path, f"{where}: expected {count * dtype.itemsize} bytes, got {len(buf)}")
    a = np.frombuffer(buf, dtype=dtype, count=count)
    if not dtype.isnative:
        a = a.astype(dtype.newbyteorder("="))
    return a


def parse_ascii_numbers(path, text: bytes, dtype: np.dtype, count: int, where: int = 0) -> np.ndarray:
    """Whitespace-separated numbers; exactly ``count`` must be present (extra ones are ignored).

    Parameters
    ----------
    path : str or Path
        The file being read or written; it prefixes the error message.
    text : bytes
        The ASCII data section.
    dtype : numpy.dtype
        Target dtype; integers are parsed exactly and range-checked.
    count : int
        How many values.
    where : int
        Byte offset of ``text`` in the file, for error messages.

    Returns
    -------
    numpy.ndarray
        ``(count,)`` of ``dtype`` in native byte order.

    Raises
    ------
    DatasetError
        For too few values, a token that is not a number, or an integer outside the dtype's range.
    """
    if count and len(text) < 2 * count - 1:
        raise fail(path, f"ascii data at byte offset {where}: {len(text)} bytes cannot hold {count} values")
    toks = text.split(None, count)[:count] if count else []
    if len(toks) < count:
        raise fail(path, f"ascii data at byte offset {where}: expected {count} values, found {len(toks)}")
    try:
        if dtype.kind == "f":
            a = np.array(toks, dtype=np.float64)
        else:
            a = np.array([int(t) for t in toks], dtype=np.int64)
    except (ValueError, UnicodeDecodeError) as exc:
        raise fail(path, f"ascii data at byte offset {where}: not a number ({exc})") from None
    if dtype.kind in "iu":
        info = np.iinfo(dtype)
        if a.size and (a.min() < info.min or a.max() > info.max):
            raise fail(path, f"ascii data at byte offset {where}: value outside the {dtype.name} range")
    return a.astype(dtype.newbyteorder("="))


# ----------------------------------------------------------------------------- grid layout


def file_to_grid(flat: np.ndarray, dims, ncomp: int = 1, ntimes: int | None = None,
                 comp_first: bool = True) -> np.ndarray:
    """File order (components fastest when ``comp_first`` else slowest, then x, y, z, t) to the grid
    layout ``dims [+ (nt,)] [+ (c,)]``.

    Parameters
    ----------
    flat : numpy.ndarray
        ``(prod(dims) * ntimes * ncomp,)``, any dtype, in file order.
    dims : sequence of int
        ``(nx, ny, nz)``.
    ncomp : int
        Components per value.
    ntimes : int, optional
        Time steps (an axis after z), or None for none.
    comp_first : bool
        Components vary fastest in the file (True) or slowest (False).

    Returns
    -------
    numpy.ndarray
        ``(nx, ny, nz[, nt][, ncomp])``, ``flat``'s dtype; a view where possible.
    """
    tshape = () if ntimes is None else (ntimes,)
    if ncomp == 1:
        return flat.reshape(tuple(dims) + tshape, order="F")
    if comp_first:
        a = flat.reshape((ncomp,) + tuple(dims) + tshape, order="F")
        return np.moveaxis(a, 0, -1)
    return flat.reshape(tuple(dims) + tshape + (ncomp,), order="F")


def grid_to_flat(a: np.ndarray, ncomp: int, comp_first: bool = True) -> np.ndarray:
    """Inverse of :func:`file_to_grid`: a 1-D array in file order.

    Parameters
    ----------
    a : numpy.ndarray
        ``(nx, ny, nz[, nt][, ncomp])``, any dtype.
    ncomp : int
        Components per value (the last axis when > 1).
    comp_first : bool
        Components fastest in the file (True) or slowest (False).

    Returns
    -------
    numpy.ndarray
        ``(a.size,)``, ``a``'s dtype, x fastest.
    """
    if ncomp > 1 and comp_first:
        a = np.moveaxis(a, -1, 0)
    return a.reshape(-1, order="F")


def split_attr(ds: ImageData, a: np.ndarray) -> tuple[int, int | None]:
    """(components, time steps or None) of a point attribute of ``ds``.

    Parameters
    ----------
    ds : ImageData
        The volume the array belongs to.
    a : numpy.ndarray
        ``(nx, ny, nz[, nt][, ncomp])``, a point array of ``ds``.

    Returns
    -------
    tuple of (int, int or None)
        Components (1 for scalars) and the number of time steps, None when ``ds`` has no time axis.
    """
    nt = ds.n_times if ds.times is not None else None
    extra = a.ndim - 3 - (1 if nt is not None else 0)
    return (1 if extra == 0 else a.shape[-1]), nt


def pick_array(path, ds, scalar: str | None) -> tuple[str, np.ndarray]:
    """The point array to write into a single-array volume format: ``scalar`` or the only one.

    Parameters
    ----------
    path : str or Path
        The file being read or written; it prefixes the error message.
    ds : Dataset
        Must be an ImageData.
    scalar : str or None
        Name of the point array; None when ``ds`` has exactly one.

    Returns
    -------
    tuple of (str, numpy.ndarray)
        The name and the array, ``(nx, ny, nz[, nt][, ncomp])``.

    Raises
    ------
    DatasetError
        For a dataset that is not ImageData, an unknown name, or no name with zero or several arrays.
    """
    if not isinstance(ds, ImageData):
        raise fail(path, f"this format stores ImageData volumes, got {type(ds).__name__}")
    if scalar is not None:
        if scalar not in ds.point_data:
            raise fail(path, f"no point array {scalar!r} (have: {', '.join(ds.point_data) or 'none'})")
        return scalar, ds.point_data[scalar]
    if len(ds.point_data) != 1:
        raise fail(path, "this format stores exactly one point array; choose one with scalar=... "
                         f"(have: {', '.join(ds.point_data) or 'none'})")
    return next(iter(ds.point_data.items()))


def writable(path, a: np.ndarray) -> np.ndarray:
    """``a`` in a dtype the volume formats store: bool becomes uint8, float16 becomes float32.

    Parameters
    ----------
    path : str or Path
        The file being read or written; it prefixes the error message.
    a : numpy.ndarray
        Any shape.

    Returns
    -------
    numpy.ndarray
        ``a`` (same shape) unchanged, or converted as above.

    Raises
    ------
    DatasetError
        For a non-numeric dtype or one wider than 8 bytes.
    """
    if a.dtype == np.bool_:
        return a.astype(np.uint8)
    if a.dtype.kind not in "iuf" or a.dtype.itemsize > 8 or a.dtype == np.float16:
        if a.dtype == np.float16:
            return a.astype(np.float32)
        raise fail(path, f"cannot write dtype {a.dtype}")
    return a


def make_image(path, dims, origin, spacing, point_data=None, times=None, cell_data=None) -> ImageData:
    """An :class:`ImageData`, its validation errors prefixed with ``path``.

    Parameters
    ----------
    path : str or Path
        The file being read or written; it prefixes the error message.
    dims : sequence of int
        ``(nx, ny, nz)`` points.
    origin, spacing : sequence of float
        3 values each.
    point_data : dict of str to numpy.ndarray, optional
        ``(nx, ny, nz[, nt][, ncomp])`` arrays.
    times : numpy.ndarray, optional
        ``(nt,)`` float time values.
    cell_data : dict of str to numpy.ndarray, optional
        Per-cell arrays.

    Returns
    -------
    ImageData
        The volume.
    """
    try:
        return ImageData(dims, origin, spacing, point_data=point_data, cell_data=cell_data, times=times)
    except DatasetError as exc:
        raise fail(path, str(exc)) from None


# ----------------------------------------------------------------------------- .raw


@register_reader(".raw")
def read_raw(path, dims=None, dtype=None, spacing=(1.0, 1.0, 1.0), origin=(0.0, 0.0, 0.0), offset: int = 0,
             components: int = 1, name: str = "scalars", **_ignored) -> ImageData:
    """Read a headerless raw volume; the layout comes from the arguments (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The file.
    dims : sequence of 3 int
        ``(nx, ny, nz)``; required.
    dtype : str or numpy.dtype
        The values' dtype in the file, e.g. ``"<u2"``; required.
    spacing, origin : sequence of 3 float
        Grid geometry.
    offset : int
        Header bytes to skip; 0: the file size must match the data exactly; -1: data at the end.
    components : int
        Components per point, stored fastest.
    name : str
        Name of the point array.

    Returns
    -------
    ImageData
        One point array ``name``, ``(nx, ny, nz)`` (``(nx, ny, nz, components)`` when components > 1),
        of ``dtype`` in native byte order.
    """
    path = Path(path)
    if dims is None or dtype is None:
        raise fail(path, "a headerless .raw volume needs dims=(nx, ny, nz) and dtype=... (e.g. '<u2')")
    dims = _ints(path, "dims", dims, 3)
    components = _ints(path, "components", [components], 1)[0]
    dt = parse_dtype(path, dtype)
    count = element_count(path, "raw volume", dims + (components,))
    need = count * dt.itemsize
    size = path.stat().st_size
    off = int(offset)
    if off == 0 and size != need:
        raise fail(path, f"file has {size} bytes but dims {dims} x {components} component(s) of {dt.str} "
                         f"need exactly {need}")
    check_alloc(path, "raw volume", count, dt.itemsize, None if off == -1 else max(size - max(off, 0), 0))
    buf = read_block(path, path, 0, need, "raw", skip=off)
    flat = to_array(path, buf, dt, count)
    arr = file_to_grid(flat, dims, components)
    return make_image(path, dims, origin, spacing, {name: arr})


@register_writer(".raw")
def write_raw(path, ds, scalar: str | None = None, dtype=None, **_ignored) -> None:
    """Write one point array as headerless raw (x fastest; components fastest). ``dtype`` converts,
    e.g. ``"<u2"``; default: the array's dtype in little-endian order.

    Parameters
    ----------
    path : str or Path
        The file.
    ds : ImageData
        Without a time axis.
    scalar : str, optional
        The point array; may be omitted when ``ds`` has exactly one.
    dtype : str or numpy.dtype, optional
        The dtype to write.
    """
    path = Path(path)
    _, a = pick_array(path, ds, scalar)
    if ds.times is not None:
        raise fail(path, "headerless raw cannot hold a time axis")
    a = writable(path, np.asarray(a))
    dt = parse_dtype(path, dtype) if dtype is not None else a.dtype.newbyteorder("<")
    ncomp, _ = split_attr(ds, a)
    flat = grid_to_flat(a, ncomp).astype(dt, copy=False)
    with atomic_write(path) as f:
        f.write(flat.tobytes())

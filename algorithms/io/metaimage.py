"""MetaImage (ITK) volumes: ``.mhd`` (header + separate data file) and ``.mha`` (``ElementDataFile =
LOCAL``), read and write.

Fields: NDims (1-4), DimSize, ElementSpacing (or ElementSize), Offset (or Position / Origin),
ElementType (MET_CHAR, MET_UCHAR, MET_SHORT, MET_USHORT, MET_INT, MET_UINT, MET_LONG, MET_ULONG,
MET_LONG_LONG, MET_ULONG_LONG, MET_FLOAT, MET_DOUBLE), ElementNumberOfChannels, BinaryData,
BinaryDataByteOrderMSB / ElementByteOrderMSB, CompressedData (zlib), HeaderSize (-1: data at the
end), ElementDataFile (LOCAL, a file, ``LIST [subdim]`` or ``pattern min max step [subdim]``).
A 4th dimension becomes the time axis (ElementSpacing / Offset give the step and start). A
non-identity TransformMatrix is ignored with a :class:`UserWarning`. The attribute is named after
``Name`` when present, else ``"scalars"``.
"""
from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np

from ..core.datasets import ImageData
from . import atomic_write, register_reader, register_writer
from ._util import expand_pattern, warn
from .raw import (
    element_count,
    fail,
    file_to_grid,
    grid_to_flat,
    make_image,
    parse_ascii_numbers,
    pick_array,
    read_block,
    split_attr,
    to_array,
    writable,
)

HEADER_MAX = 16 << 20
_TYPES = {"MET_CHAR": "i1", "MET_UCHAR": "u1", "MET_SHORT": "i2", "MET_USHORT": "u2", "MET_INT": "i4",
          "MET_UINT": "u4", "MET_LONG": "i4", "MET_ULONG": "u4", "MET_LONG_LONG": "i8",
          "MET_ULONG_LONG": "u8", "MET_FLOAT": "f4", "MET_DOUBLE": "f8"}
_WRITE = {"i1": "MET_CHAR", "u1": "MET_UCHAR", "i2": "MET_SHORT", "u2": "MET_USHORT", "i4": "MET_INT",
          "u4": "MET_UINT", "i8": "MET_LONG_LONG", "u8": "MET_ULONG_LONG", "f4": "MET_FLOAT", "f8": "MET_DOUBLE"}


def _parse_header(path: Path):
    size = path.stat().st_size
    if size == 0:
        raise fail(path, "empty file (expected a MetaImage header)")
    with open(path, "rb") as f:
        head = f.read(HEADER_MAX)
    fields: dict[str, tuple[str, int]] = {}
    pos = 0
    lineno = 0
    list_files: list[str] = []
    data_start = None
    while pos < len(head):
        nl = head.find(b"\n", pos)
        end = len(head) if nl < 0 else nl
        raw = head[pos:end].rstrip(b"\r")
        lineno += 1
        try:
            line = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise fail(path, f"line {lineno} (byte offset {pos + exc.start}): header is not valid text") from None
        start_of_line = pos
        pos = end + 1
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        if "ElementDataFile" in fields:  # LIST: file names follow
            list_files.append(line.strip())
            continue
        if "=" not in line:
            raise fail(path, f"line {lineno} (byte offset {start_of_line}): expected 'Key = Value', "
                             f"got {line[:60]!r}")
        k, _, v = line.partition("=")
        k = k.strip()
        if not k or "\x00" in line:
            raise fail(path, f"line {lineno}: bad header line {line[:60]!r}")
        canon = {x.lower(): x for x in _KNOWN}.get(k.lower(), k)
        fields[canon] = (v.strip(), lineno)
        if canon == "ElementDataFile":
            data_start = pos
            if not v.strip().upper().startswith("LIST"):
                break
    if "ElementDataFile" not in fields:
        if len(head) >= HEADER_MAX:
            raise fail(path, f"header longer than {HEADER_MAX} bytes without ElementDataFile")
        raise fail(path, "header lacks 'ElementDataFile' (it must be the last header line)")
    return fields, list_files, min(data_start, size)


_KNOWN = ["ObjectType", "NDims", "DimSize", "ElementSpacing", "ElementSize", "Offset", "Position", "Origin",
          "ElementType", "ElementNumberOfChannels", "BinaryData", "BinaryDataByteOrderMSB",
          "ElementByteOrderMSB", "CompressedData", "CompressedDataSize", "HeaderSize", "ElementDataFile",
          "TransformMatrix", "Rotation", "Orientation", "Name", "CenterOfRotation", "AnatomicalOrientation"]


def _get(path, fields, key, required=False):
    if key in fields:
        return fields[key]
    if required:
        raise fail(path, f"header lacks the required field '{key}'")
    return None, 0


def _nums(path, fields, key, n, kind=float, default=None):
    v, ln = _get(path, fields, key)
    if v is None:
        return default
    try:
        vals = [kind(t) if kind is float else int(t) for t in v.split()]
    except ValueError:
        raise fail(path, f"line {ln}: {key}: expected numbers, got {v[:60]!r}") from None
    if n is not None and len(vals) != n:
        raise fail(path, f"line {ln}: {key}: expected {n} values, got {len(vals)}")
    return vals


def _bool(path, fields, key, default=False):
    v, ln = _get(path, fields, key)
    if v is None:
        return default
    if v.lower() in ("true", "1", "yes"):
        return True
    if v.lower() in ("false", "0", "no"):
        return False
    raise fail(path, f"line {ln}: {key}: expected True or False, got {v!r}")


@register_reader(".mhd", ".mha")
def read_metaimage(path, **_ignored) -> ImageData:
    """Read a MetaImage volume (fields and data-file forms as in the module docstring).

    Parameters
    ----------
    path : str or Path
        The ``.mhd`` or ``.mha`` header file; a detached data file is resolved next to it.
    **_ignored
        Options of other readers; ignored.

    Returns
    -------
    ImageData
        One point array named after ``Name`` (else ``"scalars"``), ``(nx, ny, nz[, nt][, channels])``
        (missing dimensions padded with 1) of the ElementType in native byte order; a 4th dimension
        becomes ``times``.
    """
    path = Path(path)
    fields, list_files, data_start = _parse_header(path)
    v, ln = _get(path, fields, "ObjectType")
    if v is not None and v.lower() != "image":
        raise fail(path, f"line {ln}: ObjectType {v!r} is not an Image")
    nd = _nums(path, fields, "NDims", 1, int)
    if nd is None:
        raise fail(path, "header lacks the required field 'NDims'")
    nd = nd[0]
    if not 1 <= nd <= 4:
        raise fail(path, f"line {fields['NDims'][1]}: NDims {nd} not supported (1 to 4)")
    dims = _nums(path, fields, "DimSize", nd, int)
    if dims is None:
        raise fail(path, "header lacks the required field 'DimSize'")
    if min(dims) < 1:
        raise fail(path, f"line {fields['DimSize'][1]}: DimSize must be >= 1, got {dims}")
    v, ln = _get(path, fields, "ElementType", True)
    if v.upper() not in _TYPES:
        raise fail(path, f"line {ln}: unknown ElementType {v!r} (known: {', '.join(_TYPES)})")
    msb = _bool(path, fields, "BinaryDataByteOrderMSB", _bool(path, fields, "ElementByteOrderMSB", False))
    dt = np.dtype(_TYPES[v.upper()]).newbyteorder(">" if msb else "<")
    nch = _nums(path, fields, "ElementNumberOfChannels", 1, int, [1])[0]
    if nch < 1:
        raise fail(path, f"line {fields['ElementNumberOfChannels'][1]}: ElementNumberOfChannels must be >= 1")
    spacing = _nums(path, fields, "ElementSpacing", nd) or _nums(path, fields, "ElementSize", nd) or [1.0] * nd
    offset = (_nums(path, fields, "Offset", nd) or _nums(path, fields, "Position", nd)
              or _nums(path, fields, "Origin", nd) or [0.0] * nd)
    for key in ("TransformMatrix", "Rotation", "Orientation"):
        m = _nums(path, fields, key, nd * nd)
        if m is not None and not np.allclose(np.array(m).reshape(nd, nd), np.eye(nd)):
            warn(f"{path}: {key} is not the identity; the rotation is ignored")
            break
    binary = _bool(path, fields, "BinaryData", True)
    compressed = _bool(path, fields, "CompressedData", False)
    hs = _nums(path, fields, "HeaderSize", 1, int, [0])[0]
    if hs < -1:
        raise fail(path, f"line {fields['HeaderSize'][1]}: HeaderSize {hs} out of range")

    sdims = (list(dims[:3]) + [1, 1])[:3]
    nt = dims[3] if nd == 4 else None
    count = element_count(path, f"line {fields['DimSize'][1]}: DimSize", list(dims) + [nch])

    # data files
    v, ln = fields["ElementDataFile"]
    toks = v.split()
    if not toks:
        raise fail(path, f"line {ln}: empty ElementDataFile")
    if toks[0].upper() == "LOCAL":
        files = [(path, data_start)]
    elif toks[0].upper() == "LIST":
        if not list_files:
            raise fail(path, f"line {ln}: ElementDataFile = LIST without file names")
        files = [(path.parent / n, 0) for n in list_files]
    elif len(toks) >= 4 and "%" in toks[0]:
        try:
            lo, hi, step = int(toks[1]), int(toks[2]), int(toks[3])
        except ValueError:
            raise fail(path, f"line {ln}: bad ElementDataFile pattern {v[:80]!r} (expected 'pattern min max step "
                             "[subdim]')") from None
        names = expand_pattern(path, f"line {ln}: ElementDataFile", toks[0], lo, hi, step, max(count, 1))
        files = [(path.parent / nm, 0) for nm in names]
    else:
        files = [(path.parent / v, 0)]
    for fname, _ in files:
        if not fname.is_file():
            what = "is not a regular file" if fname.exists() else "does not exist"
            raise fail(path, f"data file {fname} (ElementDataFile on line {ln}) {what}")
    if count % len(files):
        raise fail(path, f"{count} elements cannot be split evenly over {len(files)} data files")
    per = count // len(files)
    parts = []
    for fname, start in files:
        if not binary:
            with open(fname, "rb") as f:
                f.seek(start)
                text = f.read()
            parts.append(parse_ascii_numbers(path, text, dt, per, start))
            continue
        enc = "zlib" if compressed else "raw"
        if compressed and hs == -1:
            raise fail(path, "HeaderSize = -1 cannot be used with compressed data")
        buf = read_block(path, fname, start, per * dt.itemsize, enc, skip=hs)
        parts.append(to_array(path, buf, dt, per, f"data file {fname.name}"))
    flat = parts[0] if len(parts) == 1 else np.concatenate(parts)
    arr = file_to_grid(flat, sdims, nch, nt, comp_first=True)
    origin = (list(offset[:3]) + [0, 0])[:3]
    sp = (list(spacing[:3]) + [1, 1])[:3]
    if any(not np.isfinite(s) or s <= 0 for s in sp):
        raise fail(path, f"ElementSpacing must be > 0, got {spacing}")
    times = None
    if nt is not None:
        step = spacing[3] if np.isfinite(spacing[3]) and spacing[3] > 0 else 1.0
        times = offset[3] + np.arange(nt) * step
    name = (_get(path, fields, "Name")[0] or "").strip() or "scalars"
    return make_image(path, sdims, origin, sp, {name: arr}, times=times)


def _g(x) -> str:
    return repr(float(x))


@register_writer(".mhd", ".mha")
def write_metaimage(path, ds, scalar: str | None = None, compress: bool = False, **_ignored) -> None:
    """Write one point array. ``.mhd`` also writes ``<stem>.raw`` (``.zraw`` when ``compress``) next to
    it; ``.mha`` keeps the data in the same file. Little-endian.

    Parameters
    ----------
    path : str or Path
        The ``.mhd`` or ``.mha`` file.
    ds : ImageData
        The volume; a time axis becomes the 4th dimension.
    scalar : str, optional
        The point array; may be omitted when ``ds`` has exactly one.
    compress : bool
        zlib-compress the data (``CompressedData = True``).
    """
    path = Path(path)
    name, a = pick_array(path, ds, scalar)
    a = writable(path, np.asarray(a))
    ncomp, nt = split_attr(ds, a)
    dt = a.dtype.newbyteorder("<")
    nd = 4 if nt else 3
    dims = list(ds.dims) + ([nt] if nt else [])
    spacing = list(ds.spacing) + ([float(ds.times[1] - ds.times[0]) if nt > 1 else 1.0] if nt else [])
    offset = list(ds.origin) + ([float(ds.times[0])] if nt else [])
    data = grid_to_flat(a, ncomp).astype(dt, copy=False).tobytes()
    if compress:
        data = zlib.compress(data, 6)
    local = path.suffix.lower() == ".mha"
    datafile = "LOCAL" if local else path.stem + (".zraw" if compress else ".raw")
    lines = ["ObjectType = Image", f"NDims = {nd}", "BinaryData = True", "BinaryDataByteOrderMSB = False",
             f"CompressedData = {'True' if compress else 'False'}"]
    if compress:
        lines.append(f"CompressedDataSize = {len(data)}")
    lines += ["TransformMatrix = " + " ".join("1" if i == j else "0" for i in range(nd) for j in range(nd)),
              "Offset = " + " ".join(_g(o) for o in offset),
              "ElementSpacing = " + " ".join(_g(s) for s in spacing),
              "DimSize = " + " ".join(str(d) for d in dims)]
    if ncomp > 1:
        lines.append(f"ElementNumberOfChannels = {ncomp}")
    nm = " ".join(str(name).split())
    if nm and nm != "scalars":
        lines.append(f"Name = {nm}")
    lines += [f"ElementType = {_WRITE[dt.str[1:]]}", f"ElementDataFile = {datafile}"]
    header = ("\n".join(lines) + "\n").encode("utf-8")
    if local:
        with atomic_write(path) as f:
            f.write(header)
            f.write(data)
    else:
        with atomic_write(path.with_name(datafile)) as f:
            f.write(data)
        with atomic_write(path) as f:
            f.write(header)

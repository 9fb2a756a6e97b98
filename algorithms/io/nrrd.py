"""NRRD volumes: ``.nrrd`` (attached header) and ``.nhdr`` (detached header) reading, ``.nrrd`` writing.

Supported: NRRD0001-0005 headers; encodings raw, gzip, bzip2, ascii (text/txt) and hex; all scalar
types and their aliases; ``endian``; ``sizes``; ``spacings`` / ``space directions`` / ``space origin``;
``kinds``; ``axis mins``; ``byte skip`` (also -1) and ``line skip``; ``data file`` in its three forms
(a single file, ``fmt min max step [subdim]`` and ``LIST [subdim]``).

Axes: up to three spatial axes (padded to 3), optionally a leading component axis (kind vector /
color / list..., a ``none`` space direction, or a first axis of size <= 4 in 4-D) and a trailing
time axis (kind time, or the 4th axis otherwise) that becomes :attr:`ImageData.times`.
Axis-aligned space directions become spacing (negative or permuted axes are flipped / transposed
into place); oblique directions raise unless ``oblique="norms"`` (the default), which keeps the
vector lengths as spacing and emits a :class:`UserWarning` naming the file.

The attribute is named after the ``content:`` field, else ``"scalars"``.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..core.datasets import ImageData
from . import atomic_write, register_reader, register_writer
from ._util import expand_pattern, warn
from .raw import (
    element_count,
    fail,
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

_TYPES = {}
for _names, _dt in [
    (("signed char", "int8", "int8_t", "char"), "i1"),
    (("uchar", "unsigned char", "uint8", "uint8_t"), "u1"),
    (("short", "short int", "signed short", "signed short int", "int16", "int16_t"), "i2"),
    (("ushort", "unsigned short", "unsigned short int", "uint16", "uint16_t"), "u2"),
    (("int", "signed int", "int32", "int32_t"), "i4"),
    (("uint", "unsigned int", "uint32", "uint32_t"), "u4"),
    (("longlong", "long long", "long long int", "signed long long", "signed long long int", "int64",
      "int64_t"), "i8"),
    (("ulonglong", "unsigned long long", "unsigned long long int", "uint64", "uint64_t"), "u8"),
    (("float",), "f4"),
    (("double",), "f8"),
]:
    for _n in _names:
        _TYPES[_n] = _dt
_WRITE_TYPES = {"i1": "signed char", "u1": "uchar", "i2": "short", "u2": "ushort", "i4": "int", "u4": "uint",
                "i8": "longlong", "u8": "ulonglong", "f4": "float", "f8": "double"}
_ENCODINGS = {"raw": "raw", "gzip": "gzip", "gz": "gzip", "bzip2": "bzip2", "bz2": "bzip2",
              "ascii": "ascii", "text": "ascii", "txt": "ascii", "hex": "hex"}
_ALIASES = {"datafile": "data file", "lineskip": "line skip", "byteskip": "byte skip",
            "centerings": "centers", "axismins": "axis mins", "axismaxs": "axis maxs",
            "spacedirections": "space directions", "spaceorigin": "space origin",
            "spacedimension": "space dimension", "spaceunits": "space units", "oldmin": "old min",
            "oldmax": "old max", "min": "min", "max": "max"}
_SPACES = {"right-anterior-superior": 3, "ras": 3, "left-anterior-superior": 3, "las": 3,
           "left-posterior-superior": 3, "lps": 3, "right-anterior-superior-time": 4, "rast": 4,
           "left-anterior-superior-time": 4, "last": 4, "left-posterior-superior-time": 4, "lpst": 4,
           "scanner-xyz": 3, "scanner-xyz-time": 4, "3d-right-handed": 3, "3d-left-handed": 3,
           "3d-right-handed-time": 4, "3d-left-handed-time": 4}
_COMP_KINDS = {"vector", "covariant-vector", "normal", "stub", "scalar", "complex", "2-vector", "3-color",
               "rgb-color", "hsv-color", "xyz-color", "4-color", "rgba-color", "3-vector", "3-gradient",
               "3-normal", "4-vector", "quaternion", "2d-symmetric-matrix", "2d-masked-symmetric-matrix",
               "2d-matrix", "2d-masked-matrix", "3d-symmetric-matrix", "3d-masked-symmetric-matrix",
               "3d-matrix", "3d-masked-matrix", "list", "point"}


# ----------------------------------------------------------------------------- header


class _Header:
    def __init__(self):
        self.fields: dict[str, tuple[str, int]] = {}  # name -> (value, line number)
        self.keys: dict[str, str] = {}
        self.data_start: int | None = None  # byte offset of attached data
        self.list_files: list[str] = []
        self.version = 0


def _parse_header(path: Path) -> _Header:
    size = path.stat().st_size
    if size == 0:
        raise fail(path, "empty file (expected a NRRD header)")
    with open(path, "rb") as f:
        head = f.read(HEADER_MAX)
    if not head.startswith(b"NRRD"):
        raise fail(path, f"line 1: not a NRRD file (magic {head[:8]!r}, expected b'NRRD000x')")
    h = _Header()
    pos = 0
    lineno = 0
    in_list = False
    while True:
        nl = head.find(b"\n", pos)
        if nl < 0:
            if len(head) >= HEADER_MAX and size > HEADER_MAX:
                raise fail(path, f"line {lineno + 1}: header longer than {HEADER_MAX} bytes without end")
            raw_line, nxt = head[pos:], len(head)
        else:
            raw_line, nxt = head[pos:nl], nl + 1
        lineno += 1
        if nl < 0 and not raw_line:
            break  # EOF: a detached header ends here
        raw_line = raw_line.rstrip(b"\r")
        if not raw_line:
            h.data_start = nxt
            break
        try:
            line = raw_line.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise fail(path, f"line {lineno} (byte offset {pos + exc.start}): header is not valid "
                             f"ASCII/UTF-8 text") from None
        if "\x00" in line:
            raise fail(path, f"line {lineno} (byte offset {pos}): NUL byte in the header")
        pos = nxt
        if lineno == 1:
            m = re.fullmatch(r"NRRD(\d{4})\s*", line)
            if not m:
                raise fail(path, f"line 1: bad NRRD magic {line[:20]!r} (expected NRRD000x)")
            h.version = int(m.group(1))
            continue
        if line.startswith("#"):
            continue
        if in_list:
            h.list_files.append(line.strip())
            if nl < 0:
                break
            continue
        if ":=" in line and (": " not in line or line.index(":=") < line.index(": ")):
            k, _, v = line.partition(":=")
            h.keys[k.strip()] = v
        elif ":" in line:
            k, _, v = line.partition(":")
            k = k.strip().lower()
            k = _ALIASES.get(k.replace(" ", ""), k)
            h.fields[k] = (v.strip(), lineno)
            if k == "data file" and v.strip().split()[:1] == ["LIST"]:
                in_list = True
        else:
            raise fail(path, f"line {lineno}: expected 'field: value', got {line[:60]!r}")
        if nl < 0:
            break
    return h


def _field(path, h, name, required=False, default=None):
    if name in h.fields:
        return h.fields[name]
    if required:
        raise fail(path, f"header lacks the required field '{name}:'")
    return default, 0


def _floats(path, text, lineno, what, n=None):
    try:
        vals = [float(t) for t in text.split()]
    except ValueError:
        raise fail(path, f"line {lineno}: {what}: expected numbers, got {text[:60]!r}") from None
    if n is not None and len(vals) != n:
        raise fail(path, f"line {lineno}: {what}: expected {n} values, got {len(vals)}")
    return vals


def _vectors(path, text, lineno, what):
    """``(a,b,c) none (d,e,f)`` -> [vector or None]."""
    out = []
    rest = text.strip()
    for m in re.finditer(r"\(([^()]*)\)|none|\S+", rest):
        tok = m.group(0)
        if tok == "none":
            out.append(None)
        elif m.group(1) is not None:
            try:
                out.append([float(t) for t in m.group(1).split(",")])
            except ValueError:
                raise fail(path, f"line {lineno}: {what}: bad vector {tok!r}") from None
        else:
            raise fail(path, f"line {lineno}: {what}: expected '(x,y,z)' or 'none', got {tok!r}")
    return out


# ----------------------------------------------------------------------------- reader


@register_reader(".nrrd", ".nhdr")
def read_nrrd(path, oblique: str = "norms", **_ignored) -> ImageData:
    """Read a NRRD volume (the header forms, encodings and axis rules of the module docstring).

    Parameters
    ----------
    path : str or Path
        The ``.nrrd`` or ``.nhdr`` file; detached data files are resolved next to it.
    oblique : str
        ``"error"``: oblique space directions raise; any other value (``"norms"``) keeps their lengths as
        spacing and ignores the rotation, with a warning.
    **_ignored
        Options of other readers; ignored.

    Returns
    -------
    ImageData
        One point array named after ``content:`` (else ``"scalars"``), ``(nx, ny, nz[, nt][, ncomp])`` of
        the file's type in native byte order; a time axis becomes ``times``.
    """
    path = Path(path)
    h = _parse_header(path)

    v, ln = _field(path, h, "dimension", True)
    try:
        d = int(v)
    except ValueError:
        raise fail(path, f"line {ln}: dimension: expected an integer, got {v[:80]!r}") from None
    if not 1 <= d <= 5:
        raise fail(path, f"line {ln}: dimension {d} not supported (1 to 5)")

    v, ln = _field(path, h, "type", True)
    tname = " ".join(v.lower().split())
    if tname not in _TYPES:
        raise fail(path, f"line {ln}: unknown type {v!r} (known: {', '.join(sorted(set(_WRITE_TYPES.values())))})")
    dt = np.dtype(_TYPES[tname])

    v, ln = _field(path, h, "sizes", True)
    try:
        sizes = [int(t) for t in v.split()]
    except ValueError:
        raise fail(path, f"line {ln}: sizes: expected integers, got {v[:80]!r}") from None
    if len(sizes) != d:
        raise fail(path, f"line {ln}: sizes: {len(sizes)} values for dimension {d}")
    if min(sizes) < 1:
        raise fail(path, f"line {ln}: sizes must be >= 1, got {sizes}")
    count = element_count(path, f"line {ln}: sizes", sizes)

    v, ln = _field(path, h, "encoding", True)
    enc = _ENCODINGS.get(v.lower())
    if enc is None:
        raise fail(path, f"line {ln}: unknown encoding {v!r} (known: raw, gzip, bzip2, ascii, hex)")

    v, ln = _field(path, h, "endian")
    if v is None:
        if dt.itemsize > 1 and enc not in ("ascii",):
            raise fail(path, "header lacks the 'endian:' field required for multi-byte types")
        bo = "<"
    elif v.lower() in ("little", "big"):
        bo = "<" if v.lower() == "little" else ">"
    else:
        raise fail(path, f"line {ln}: endian must be 'little' or 'big', got {v!r}")
    dt = dt.newbyteorder(bo)

    def _int_field(name, default):
        v, ln = _field(path, h, name, default=None)
        if v is None:
            return default
        try:
            return int(v)
        except ValueError:
            raise fail(path, f"line {ln}: {name}: expected an integer, got {v[:80]!r}") from None

    byte_skip = _int_field("byte skip", 0)
    line_skip = _int_field("line skip", 0)
    if line_skip < 0 or byte_skip < -1:
        raise fail(path, f"byte skip {byte_skip} / line skip {line_skip} out of range")

    # ---- axes
    kinds = None
    v, ln = _field(path, h, "kinds")
    if v is not None:
        kinds = v.lower().split()
        if len(kinds) != d:
            raise fail(path, f"line {ln}: kinds: {len(kinds)} values for dimension {d}")
    sdirs = None
    v, ln = _field(path, h, "space directions")
    if v is not None:
        sdirs = _vectors(path, v, ln, "space directions")
        if len(sdirs) != d:
            raise fail(path, f"line {ln}: space directions: {len(sdirs)} entries for dimension {d}")
        lens = {len(x) for x in sdirs if x is not None}
        if len(lens) > 1:
            raise fail(path, f"line {ln}: space directions of different lengths")
    spacings = None
    v, ln = _field(path, h, "spacings")
    if v is not None:
        spacings = _floats(path, v, ln, "spacings", d)
    amins = None
    v, ln = _field(path, h, "axis mins")
    if v is not None:
        amins = _floats(path, v, ln, "axis mins", d)

    roles = [None] * d
    for i in range(d):
        if kinds:
            k = kinds[i]
            if k in ("domain", "space"):
                roles[i] = "space"
            elif k == "time":
                roles[i] = "time"
            elif k in _COMP_KINDS:
                roles[i] = "comp"
        if sdirs is not None:
            if sdirs[i] is not None:
                roles[i] = "space"
            elif roles[i] is None:
                roles[i] = "nonspace"
    comp_ax = time_ax = None
    if d == 5:
        comp_ax, time_ax = 0, 4
    elif d == 4:
        if roles[0] == "comp" or (roles[0] == "nonspace" and roles[3] != "nonspace"):
            comp_ax = 0
        elif roles[3] == "comp":
            comp_ax = 3
        elif roles[3] in ("time", "nonspace"):
            time_ax = 3
        elif roles[0] is None and sizes[0] <= 4:
            comp_ax = 0
        else:
            time_ax = 3
    elif d in (2, 3):
        if roles[0] in ("comp", "nonspace"):
            comp_ax = 0
    spatial = [i for i in range(d) if i not in (comp_ax, time_ax)]
    if len(spatial) > 3:
        raise fail(path, f"{len(spatial)} spatial axes; at most 3 supported")
    if len(spatial) == 0:
        raise fail(path, "no spatial axis")

    # space / origin
    sdim = None
    v, ln = _field(path, h, "space")
    if v is not None:
        sdim = _SPACES.get(v.lower())
        if sdim is None:
            raise fail(path, f"line {ln}: unknown space {v!r}")
    v, ln = _field(path, h, "space dimension")
    if v is not None:
        try:
            sdim = int(v)
        except ValueError:
            raise fail(path, f"line {ln}: space dimension: expected an integer, got {v[:80]!r}") from None
        if not 1 <= sdim <= 3 and sdim != 4:
            raise fail(path, f"line {ln}: space dimension {sdim} not supported")
    origin = np.zeros(3)
    v, ln = _field(path, h, "space origin")
    if v is not None:
        vec = _vectors(path, v, ln, "space origin")
        if len(vec) != 1 or vec[0] is None:
            raise fail(path, f"line {ln}: space origin: expected one '(x,y,z)' vector")
        o = np.array(vec[0][:3], float)
        if np.isinf(o).any():
            raise fail(path, f"line {ln}: space origin: infinite component in {v.strip()!r}")
        if not np.isfinite(o).all():
            origin[:len(o)] = np.nan_to_num(o)   # nan = unknown component: 0
        else:
            origin[:len(o)] = o
    elif amins is not None:
        for w, a in enumerate(spatial):
            if np.isfinite(amins[a]):
                origin[w] = amins[a]

    nsp = len(spatial)
    if sdirs is not None and any(sdirs[a] is not None for a in spatial):
        if any(sdirs[a] is None for a in spatial):
            raise fail(path, "space directions: a spatial axis has direction 'none'")
        m = np.zeros((3, 3))
        for w, a in enumerate(spatial):
            vec = np.array(sdirs[a][:3], float)
            if not np.isfinite(vec).all() or not np.any(vec):
                raise fail(path, f"space directions: axis {a} has a zero or non-finite direction {sdirs[a]}")
            m[w, :len(vec)] = vec
        for w in range(nsp, 3):  # a missing axis: the unused world axis
            free = [c for c in range(3) if not np.any(np.abs(m[:nsp, c]) > 0)] or [w]
            m[w, free[0]] = 1.0
        perm, signed = _axis_aligned(m)
        if perm is None:
            if oblique == "error":
                raise fail(path, "space directions are not axis-aligned (oblique volume)")
            warn(f"{path}: space directions are not axis-aligned; using their lengths as "
                 f"spacing and ignoring the rotation")
            perm, signed = [0, 1, 2], np.linalg.norm(m, axis=1)
    else:
        perm, signed = [0, 1, 2], np.ones(3)
        if spacings is not None:
            for w, a in enumerate(spatial):
                s = spacings[a]
                if np.isfinite(s):
                    if s == 0:
                        raise fail(path, f"spacings: axis {a} has spacing 0")
                    signed[w] = s

    # time values
    times = None
    if time_ax is not None:
        nt = sizes[time_ax]
        dtv = spacings[time_ax] if spacings is not None and np.isfinite(spacings[time_ax]) else 1.0
        t0 = amins[time_ax] if amins is not None and np.isfinite(amins[time_ax]) else 0.0
        times = t0 + np.arange(nt) * dtv
        if "times" in h.keys:
            try:
                tv = np.array([float(t) for t in h.keys["times"].split()])
                if len(tv) == nt and np.isfinite(tv).all():
                    times = tv
            except ValueError:
                pass

    # ---- data
    files = _data_files(path, h, count)
    nfiles = len(files)
    if count % nfiles:
        raise fail(path, f"{count} elements cannot be split evenly over {nfiles} data files")
    per = count // nfiles
    parts = []
    for fname, start in files:
        if enc == "ascii":
            parts.append(_read_ascii(path, fname, start, per, dt, line_skip, byte_skip))
        elif enc == "hex":
            parts.append(_read_hex(path, fname, start, per, dt, line_skip, byte_skip))
        else:
            buf = read_block(path, fname, start, per * dt.itemsize, enc, skip=byte_skip, line_skip=line_skip)
            parts.append(to_array(path, buf, dt, per, f"data file {fname.name}"))
    flat = parts[0] if nfiles == 1 else np.concatenate(parts)
    del parts

    arr = flat.reshape(sizes, order="F")
    order = spatial + ([time_ax] if time_ax is not None else []) + ([comp_ax] if comp_ax is not None else [])
    arr = np.transpose(arr, order)
    shp = list(arr.shape)
    sp_shape = shp[:nsp] + [1] * (3 - nsp)
    arr = arr.reshape(sp_shape + shp[nsp:])
    # bring spatial axes into world order and flip negative ones
    inv = [perm.index(w) for w in range(3)]
    arr = np.transpose(arr, inv + list(range(3, arr.ndim)))
    spacing = np.zeros(3)
    for w in range(3):
        s = signed[inv[w]]
        if s < 0:
            arr = np.flip(arr, axis=w)
            origin[w] += (arr.shape[w] - 1) * s
        spacing[w] = abs(s)
    name = _field(path, h, "content")[0] or "scalars"
    return make_image(path, arr.shape[:3], origin, spacing, {name: arr}, times=times)


def _axis_aligned(m: np.ndarray):
    """(perm, signed spacing) when each row of ``m`` has one non-zero in distinct columns."""
    perm, signed = [], []
    for row in m:
        big = np.abs(row) > 1e-9 * np.abs(row).max()
        if big.sum() != 1:
            return None, None
        c = int(np.flatnonzero(big)[0])
        perm.append(c)
        signed.append(row[c])
    if sorted(perm) != [0, 1, 2]:
        return None, None
    return perm, np.array(signed)


def _data_files(path: Path, h: _Header, max_files: int) -> list[tuple[Path, int]]:
    v, ln = _field(path, h, "data file")
    if v is None:
        if h.data_start is None:
            raise fail(path, "no data: the header has neither a blank line before attached data nor a "
                             "'data file:' field")
        return [(path, h.data_start)]
    base = path.parent
    toks = v.split()
    if not toks:
        raise fail(path, f"line {ln}: empty 'data file:' field")
    if toks[0] == "LIST":
        if not h.list_files:
            raise fail(path, f"line {ln}: 'data file: LIST' without file names")
        names = h.list_files
    elif len(toks) >= 4 and "%" in toks[0]:
        try:
            lo, hi, step = int(toks[1]), int(toks[2]), int(toks[3])
        except ValueError:
            raise fail(path, f"line {ln}: data file: expected 'format min max step [subdim]', got {v[:80]!r}") from None
        names = expand_pattern(path, f"line {ln}: data file", toks[0], lo, hi, step, max(max_files, 1))
    else:
        names = [v]
    out = []
    for nm in names:
        p = Path(nm)
        p = p if p.is_absolute() else base / p
        if not p.is_file():
            what = "is not a regular file" if p.exists() else "does not exist"
            raise fail(path, f"data file {p} (named on line {ln}) {what}")
        out.append((p, 0))
    return out


def _read_text(path, fname: Path, start: int, line_skip: int, byte_skip: int) -> tuple[bytes, int]:
    size = fname.stat().st_size
    if size - start > 64 * 2**30:
        raise fail(path, f"ascii data file {fname.name} is too large")
    with open(fname, "rb") as f:
        f.seek(start)
        pos = start
        for i in range(line_skip):
            line = f.readline(1 << 20)
            if not line.endswith(b"\n"):
                raise fail(path, f"{fname.name}: cannot skip line {i + 1} of {line_skip}")
            pos += len(line)
        if byte_skip > 0:
            f.seek(pos + byte_skip)
            pos += byte_skip
        return f.read(), pos


def _read_ascii(path, fname, start, count, dt, line_skip, byte_skip):
    text, pos = _read_text(path, fname, start, line_skip, byte_skip)
    return parse_ascii_numbers(path, text, dt, count, pos)


def _read_hex(path, fname, start, count, dt, line_skip, byte_skip):
    text, pos = _read_text(path, fname, start, line_skip, byte_skip)
    need = count * dt.itemsize
    if len(text) < 2 * need:
        raise fail(path, f"hex data at byte offset {pos}: {len(text)} bytes cannot hold {need} data bytes")
    try:
        buf = bytes.fromhex("".join(text.decode("ascii").split()))
    except (ValueError, UnicodeDecodeError) as exc:
        raise fail(path, f"hex data at byte offset {pos}: {exc}") from None
    return to_array(path, buf, dt, count, "hex data")


# ----------------------------------------------------------------------------- writer


def _g(x: float) -> str:
    return repr(float(x)) if np.isfinite(x) else "nan"


@register_writer(".nrrd")
def write_nrrd(path, ds, scalar: str | None = None, encoding: str = "raw", **_ignored) -> None:
    """Write one point array of an ImageData (``scalar`` or the only one) with an attached header.
    ``encoding``: "raw", "gzip" or "ascii". Components become a leading vector axis, a time axis a
    trailing time axis; the array name goes into ``content:``.

    Parameters
    ----------
    path : str or Path
        The ``.nrrd`` file.
    ds : ImageData
        The volume.
    scalar : str, optional
        The point array; may be omitted when ``ds`` has exactly one.
    encoding : str
        ``"raw"``, ``"gzip"`` or ``"ascii"``.
    """
    import gzip

    path = Path(path)
    name, a = pick_array(path, ds, scalar)
    enc = _ENCODINGS.get(str(encoding).lower())
    if enc not in ("raw", "gzip", "ascii"):
        raise fail(path, f"NRRD writer encoding must be raw, gzip or ascii, got {encoding!r}")
    a = writable(path, np.asarray(a))
    ncomp, nt = split_attr(ds, a)
    dt = a.dtype.newbyteorder("<")
    sizes = list(ds.dims)
    dirs = [f"({_g(ds.spacing[0])},0,0)", f"(0,{_g(ds.spacing[1])},0)", f"(0,0,{_g(ds.spacing[2])})"]
    kinds = ["domain"] * 3
    spac = ["nan"] * 3
    mins = ["nan"] * 3
    if ncomp > 1:
        sizes = [ncomp] + sizes
        dirs = ["none"] + dirs
        kinds = ["vector"] + kinds
        spac = ["nan"] + spac
        mins = ["nan"] + mins
    extra = []
    if nt is not None:
        sizes.append(nt)
        dirs.append("none")
        kinds.append("time")
        t = ds.times
        step = float(t[1] - t[0]) if nt > 1 else 1.0
        uniform = nt < 2 or (step > 0 and np.allclose(np.diff(t), step, rtol=1e-9, atol=0))
        spac.append(_g(step))
        mins.append(_g(t[0]))
        if not uniform:
            extra.append("times:=" + " ".join(_g(x) for x in t))
    content = " ".join(str(name).split()) or "scalars"
    lines = [
        "NRRD0004",
        "# written by splatview",
        f"content: {content}",
        f"type: {_WRITE_TYPES[dt.str[1:]]}",
        f"dimension: {len(sizes)}",
        "space dimension: 3",
        "sizes: " + " ".join(str(s) for s in sizes),
        "space directions: " + " ".join(dirs),
        "kinds: " + " ".join(kinds),
    ]
    if nt is not None:
        lines += ["spacings: " + " ".join(spac), "axis mins: " + " ".join(mins)]
    lines += [
        "endian: little",
        f"encoding: {enc}",
        "space origin: (" + ",".join(_g(o) for o in ds.origin) + ")",
    ] + extra
    header = ("\n".join(lines) + "\n\n").encode("utf-8")
    flat = grid_to_flat(a, ncomp).astype(dt, copy=False)
    with atomic_write(path) as f:
        f.write(header)
        if enc == "raw":
            f.write(flat.tobytes())
        elif enc == "gzip":
            with gzip.GzipFile(fileobj=f, mode="wb", mtime=0, compresslevel=6) as gz:
                gz.write(flat.tobytes())
        else:
            fmt = "%.17g" if dt.kind == "f" else "%d"
            per_line = ncomp * ds.dims[0]
            vals = flat.reshape(-1, per_line)
            for row in vals:
                f.write((" ".join(fmt % x for x in row) + "\n").encode("ascii"))

"""VTK XML files: ``.vti`` (ImageData), ``.vtu`` (UnstructuredGrid), ``.vtp`` (PolyData ->
TriangleMesh / PointCloud), ``.vtr`` (RectilinearGrid) and ``.vts`` (StructuredGrid), read and write.

Reading follows the VTK XML file format: ``byte_order`` LittleEndian / BigEndian, ``header_type``
UInt32 / UInt64, ``compressor`` vtkZLibDataCompressor / vtkLZMADataCompressor, DataArray formats
ascii, binary (base64, header and data encoded together or separately) and appended (raw or
base64), several Pieces. Sizes in headers are checked against what the file holds before anything
is allocated; compressed blocks are inflated with a bound.

Writing: ``write(path, ds, encoding="appended" | "base64" | "ascii", compress=False)``; the files
use ``version="1.0"``, ``header_type="UInt64"``, little-endian, raw appended data by default.
"""
from __future__ import annotations

import base64
import binascii
import lzma
import re
import zlib
from pathlib import Path
from xml.etree import ElementTree as ET
from xml.sax.saxutils import quoteattr

import numpy as np

from ..core.datasets import (
    CELL_NAMES,
    DatasetError,
    ImageData,
    PointCloud,
    RectilinearGrid,
    StructuredGrid,
    TriangleMesh,
    UnstructuredGrid,
    to_unstructured,
)
from . import MAX_ALLOC_BYTES, atomic_write, register_reader, register_writer
from ._util import warn
from .raw import fail

_VTK_TYPES = {"Int8": "i1", "UInt8": "u1", "Int16": "i2", "UInt16": "u2", "Int32": "i4", "UInt32": "u4",
              "Int64": "i8", "UInt64": "u8", "Float32": "f4", "Float64": "f8",
              "Char": "i1", "UnsignedChar": "u1", "Short": "i2", "UnsignedShort": "u2", "Int": "i4",
              "UnsignedInt": "u4", "Long": "i8", "UnsignedLong": "u8", "Float": "f4", "Double": "f8"}
_NP_TO_VTK = {"i1": "Int8", "u1": "UInt8", "i2": "Int16", "u2": "UInt16", "i4": "Int32", "u4": "UInt32",
              "i8": "Int64", "u8": "UInt64", "f4": "Float32", "f8": "Float64"}


# ----------------------------------------------------------------------------- reading


class _File:
    def __init__(self, path: Path):
        self.path = path
        size = path.stat().st_size
        if size == 0:
            raise fail(path, "empty file (expected a VTK XML file)")
        if size > MAX_ALLOC_BYTES:
            raise fail(path, f"file of {size} bytes is over the size limit")
        if size > 1 << 20:      # a huge file that is not one VTK XML document: refused before it is read
            with open(path, "rb") as f:
                f.seek(size - 4096)
                if b"</VTKFile>" not in f.read():
                    raise fail(path, f"file of {size} bytes does not end with </VTKFile> (truncated, or data "
                                     "after the document)")
        raw = path.read_bytes()
        self.appended: bytes | None = None
        self.app_encoding = "raw"
        self.app_start = 0
        idx = raw.find(b"<AppendedData")
        if idx >= 0:
            gt = raw.find(b">", idx)
            if gt < 0:
                raise fail(path, f"byte offset {idx}: unterminated <AppendedData> tag")
            tag = raw[idx:gt + 1]
            m = re.search(rb'encoding\s*=\s*["\'](\w+)["\']', tag)
            self.app_encoding = m.group(1).decode("ascii") if m else "raw"
            if self.app_encoding not in ("raw", "base64"):
                raise fail(path, f"byte offset {idx}: AppendedData encoding {self.app_encoding!r} not supported")
            us = raw.find(b"_", gt)
            if us < 0:
                raise fail(path, f"byte offset {gt}: AppendedData lacks the '_' marker before the data")
            end = raw.rfind(b"</AppendedData>")
            self.app_start = us + 1
            self.appended = raw[us + 1: end if end > us else len(raw)]
            head = raw[:idx] + b"</VTKFile>"
        else:
            head = raw
        if b"<!DOCTYPE" in head or b"<!ENTITY" in head:
            raise fail(path, "XML with DOCTYPE/ENTITY declarations is not accepted")
        try:
            self.root = ET.fromstring(head)
        except ET.ParseError as exc:
            line, col = getattr(exc, "position", (0, 0))
            raise fail(path, f"line {line}, column {col}: malformed XML ({exc})") from None
        except (LookupError, ValueError) as exc:  # encoding="foo", or a codec that is not a text encoding
            m = re.search(rb'<\?xml[^>]*encoding\s*=\s*["\']([^"\']{0,40})', head[:200])
            enc = m.group(1).decode("latin-1") if m else "?"
            raise fail(path, f"line 1: unsupported XML encoding {enc!r} ({type(exc).__name__}: {exc})") from None
        if self.root.tag != "VTKFile":
            raise fail(path, f"root element is <{self.root.tag}>, expected <VTKFile>")
        bo = self.root.get("byte_order", "LittleEndian")
        if bo not in ("LittleEndian", "BigEndian"):
            raise fail(path, f"VTKFile byte_order {bo!r} is invalid")
        self.bo = "<" if bo == "LittleEndian" else ">"
        ht = self.root.get("header_type", "UInt32")
        if ht not in ("UInt32", "UInt64"):
            raise fail(path, f"VTKFile header_type {ht!r} is invalid")
        self.ht = np.dtype(self.bo + ("u4" if ht == "UInt32" else "u8"))
        comp = self.root.get("compressor")
        self.compressor = None
        if comp:
            if comp == "vtkZLibDataCompressor":
                self.compressor = "zlib"
            elif comp == "vtkLZMADataCompressor":
                self.compressor = "lzma"
            else:
                raise fail(path, f"compressor {comp!r} not supported (zlib and lzma are)")
        self.type = self.root.get("type")
        self.offsets = []
        for el in self.root.iter("DataArray"):
            try:
                self.offsets.append(int(el.get("offset", "-1")))
            except ValueError:
                pass

    # -- arrays

    def array(self, el, n: int | None, what: str, ncomp: int | None = None) -> np.ndarray:
        """Decode a <DataArray>: (n,) or (n, c). ``n``: expected tuples (None: any)."""
        path = self.path
        name = el.get("Name", what)
        where = f"DataArray {name!r}"
        t = el.get("type")
        if t not in _VTK_TYPES:
            raise fail(path, f"{where}: unsupported type {t!r}")
        dt = np.dtype(_VTK_TYPES[t]).newbyteorder(self.bo)
        try:
            nc = int(el.get("NumberOfComponents", "1"))
        except ValueError:
            raise fail(path, f"{where}: bad NumberOfComponents {el.get('NumberOfComponents')!r}") from None
        if nc < 1 or nc > 1024:
            raise fail(path, f"{where}: NumberOfComponents {nc} out of range")
        if ncomp is not None and nc != ncomp:
            raise fail(path, f"{where}: expected {ncomp} components, got {nc}")
        expect = None if n is None else n * nc
        if expect is not None and expect * dt.itemsize > MAX_ALLOC_BYTES:
            raise fail(path, f"{where}: {expect} values is over the size limit")
        fmt = el.get("format", "ascii")
        if fmt == "ascii":
            text = (el.text or "").split()
            if expect is not None and len(text) != expect:
                raise fail(path, f"{where}: expected {expect} ascii values, found {len(text)}")
            try:
                vals = np.array(text, dtype=np.float64 if dt.kind == "f" else np.int64)
            except (ValueError, OverflowError) as exc:
                raise fail(path, f"{where}: bad ascii value ({exc})") from None
            if dt.kind in "iu" and vals.size:
                info = np.iinfo(dt)
                bad = (vals < info.min) | (vals > info.max)
                if bad.any():
                    raise fail(path, f"{where}: ascii value {int(vals[bad][0])} does not fit {dt.name} "
                                     f"[{info.min}, {info.max}]")
            a = vals.astype(dt.newbyteorder("="))
        elif fmt == "binary":
            a = self._decode_base64(where, (el.text or ""), dt, expect)
        elif fmt == "appended":
            if self.appended is None:
                raise fail(path, f"{where}: format 'appended' but the file has no <AppendedData>")
            try:
                off = int(el.get("offset", ""))
            except ValueError:
                raise fail(path, f"{where}: bad appended offset {el.get('offset')!r}") from None
            if off < 0 or off >= max(len(self.appended), 1):
                raise fail(path, f"{where}: appended offset {off} lies outside the {len(self.appended)} "
                                 f"bytes of appended data")
            if self.app_encoding == "base64":
                end = min([o for o in self.offsets if o > off], default=len(self.appended))
                try:
                    chunk = self.appended[off:end].decode("ascii")
                except UnicodeDecodeError:
                    raise fail(path, f"{where}: appended base64 data is not ASCII") from None
                a = self._decode_base64(where, chunk, dt, expect)
            else:
                a = self._decode_raw(where, off, dt, expect)
        else:
            raise fail(path, f"{where}: unknown format {fmt!r}")
        if a.size % nc:
            raise fail(path, f"{where}: {a.size} values is not a multiple of {nc} components")
        if not a.dtype.isnative:
            a = a.astype(a.dtype.newbyteorder("="))
        return a if nc == 1 else a.reshape(-1, nc)

    def _inflate(self, where, data: bytes, sizes: list[int], bs: int, lbs: int, total: int, pos: int) -> bytes:
        out = bytearray()
        off = 0
        for i, cs in enumerate(sizes):
            want = lbs if i == len(sizes) - 1 else bs
            chunk = data[off:off + cs]
            if len(chunk) < cs:
                raise fail(self.path, f"{where}: compressed block {i} truncated (byte offset {pos + off})")
            try:
                if self.compressor == "zlib":
                    d = zlib.decompressobj()
                    block = d.decompress(chunk, want)
                else:
                    d = lzma.LZMADecompressor()
                    block = d.decompress(chunk, want)
            except (zlib.error, lzma.LZMAError) as exc:
                raise fail(self.path, f"{where}: corrupt compressed block {i} at byte offset {pos + off} "
                                      f"({exc})") from None
            if len(block) != want:
                raise fail(self.path, f"{where}: compressed block {i} gave {len(block)} bytes, expected {want}")
            out += block
            off += cs
        return bytes(out)

    def _check_total(self, where, total, dt, expect, avail_hint=None):
        if total % dt.itemsize:
            raise fail(self.path, f"{where}: {total} bytes is not a multiple of the {dt.itemsize}-byte type")
        if expect is not None and total != expect * dt.itemsize:
            raise fail(self.path, f"{where}: header claims {total} bytes, expected {expect * dt.itemsize}")
        if total > MAX_ALLOC_BYTES:
            raise fail(self.path, f"{where}: header claims {total} bytes, over the limit")

    def _decode_raw(self, where, off, dt, expect) -> np.ndarray:
        app = self.appended
        hs = self.ht.itemsize
        pos = self.app_start + off
        if self.compressor is None:
            if off + hs > len(app):
                raise fail(self.path, f"{where}: truncated appended data at byte offset {pos}")
            nbytes = int(np.frombuffer(app, self.ht, 1, off)[0])
            self._check_total(where, nbytes, dt, expect)
            if off + hs + nbytes > len(app):
                raise fail(self.path, f"{where}: header at byte offset {pos} claims {nbytes} bytes, only "
                                      f"{len(app) - off - hs} remain")
            return np.frombuffer(app, dt, nbytes // dt.itemsize, off + hs)
        if off + 3 * hs > len(app):
            raise fail(self.path, f"{where}: truncated compression header at byte offset {pos}")
        nb, bs, lbs = (int(x) for x in np.frombuffer(app, self.ht, 3, off))
        if nb > len(app) // hs:
            raise fail(self.path, f"{where}: compression header at byte offset {pos} claims {nb} blocks")
        if nb and lbs == 0:
            lbs = bs
        total = 0 if nb == 0 else (nb - 1) * bs + lbs
        self._check_total(where, total, dt, expect)
        if off + (3 + nb) * hs > len(app):
            raise fail(self.path, f"{where}: truncated compression header at byte offset {pos}")
        sizes = [int(x) for x in np.frombuffer(app, self.ht, nb, off + 3 * hs)]
        start = off + (3 + nb) * hs
        if sum(sizes) > len(app) - start:
            raise fail(self.path, f"{where}: compressed blocks at byte offset {pos} run past the end of the file")
        data = self._inflate(where, app[start:start + sum(sizes)], sizes, bs, lbs, total, self.app_start + start)
        return np.frombuffer(data, dt)

    def _decode_base64(self, where, text: str, dt, expect) -> np.ndarray:
        text = "".join(text.split())
        hs = self.ht.itemsize

        def dec(s):
            try:
                return base64.b64decode(s, validate=True)
            except (binascii.Error, ValueError) as exc:
                raise fail(self.path, f"{where}: bad base64 data ({exc})") from None

        def split(hbytes):
            """(header, data bytes) for header and data encoded separately or together."""
            hc = -(-hbytes // 3) * 4
            if len(text) < hc:
                raise fail(self.path, f"{where}: truncated base64 header")
            if hbytes % 3 and text[hc - 1] == "=":
                return dec(text[:hc]), dec(text[hc:])
            allb = dec(text)
            return allb[:hbytes], allb[hbytes:]

        if self.compressor is None:
            if len(text) < 8:
                raise fail(self.path, f"{where}: truncated base64 data")
            h = dec(text[:-(-hs // 3) * 4])[:hs]
            if len(h) < hs:
                raise fail(self.path, f"{where}: truncated base64 header")
            nbytes = int(np.frombuffer(h, self.ht, 1)[0])
            self._check_total(where, nbytes, dt, expect)
            if nbytes > len(text) * 3 // 4:
                raise fail(self.path, f"{where}: header claims {nbytes} bytes, the base64 text holds fewer")
            _, data = split(hs)
            if len(data) < nbytes:
                raise fail(self.path, f"{where}: base64 data truncated: {len(data)} of {nbytes} bytes")
            return np.frombuffer(data, dt, nbytes // dt.itemsize)
        first = dec(text[:hs * 4])  # 3 header ints = 3*hs bytes = 4*hs chars, always aligned
        if len(first) < 3 * hs:
            raise fail(self.path, f"{where}: truncated compression header")
        nb, bs, lbs = (int(x) for x in np.frombuffer(first, self.ht, 3))
        if nb > len(text):
            raise fail(self.path, f"{where}: compression header claims {nb} blocks")
        if nb and lbs == 0:
            lbs = bs
        total = 0 if nb == 0 else (nb - 1) * bs + lbs
        self._check_total(where, total, dt, expect)
        hdr, data = split((3 + nb) * hs)
        if len(hdr) < (3 + nb) * hs:
            raise fail(self.path, f"{where}: truncated compression header")
        sizes = [int(x) for x in np.frombuffer(hdr, self.ht, nb, 3 * hs)]
        if sum(sizes) > len(data):
            raise fail(self.path, f"{where}: compressed blocks truncated")
        return np.frombuffer(self._inflate(where, data, sizes, bs, lbs, total, 0), dt)

    def attrs(self, parent, n: int) -> dict[str, np.ndarray]:
        out = {}
        if parent is None:
            return out
        for i, el in enumerate(parent.findall("DataArray")):
            name = el.get("Name") or f"array{i}"
            if el.get("type") not in _VTK_TYPES:
                warn(f"{self.path}: skipping DataArray {name!r} of type {el.get('type')!r}")
                continue
            out[name] = self.array(el, n, name)
        return out


def _int_attr(f: _File, el, key, what) -> int:
    v = el.get(key)
    try:
        x = int(v)
    except (TypeError, ValueError):
        raise fail(f.path, f"{what}: bad or missing {key}={v!r}") from None
    if x < 0:
        raise fail(f.path, f"{what}: negative {key}={x}")
    return x


def _floats_attr(f: _File, el, key, n, default):
    v = el.get(key)
    if v is None:
        return default
    try:
        vals = [float(t) for t in v.split()]
    except ValueError:
        raise fail(f.path, f"<{el.tag}> {key}={v!r}: expected numbers") from None
    if len(vals) != n or not np.isfinite(vals).all():
        raise fail(f.path, f"<{el.tag}> {key}={v!r}: expected {n} finite numbers")
    return vals


def _extent(f: _File, el, key="WholeExtent"):
    v = el.get(key)
    try:
        e = [int(t) for t in (v or "").split()]
    except ValueError:
        e = []
    if len(e) != 6 or any(e[2 * i + 1] < e[2 * i] for i in range(3)):
        raise fail(f.path, f"<{el.tag}> {key}={v!r}: expected 6 integers x0 x1 y0 y1 z0 z1 with x0 <= x1 ...")
    dims = [e[2 * i + 1] - e[2 * i] + 1 for i in range(3)]
    if np.prod(dims, dtype=np.float64) > 2**34:
        raise fail(f.path, f"<{el.tag}> {key}={v!r}: grid too large")
    return e, dims


def _check_cover(f: _File, tag: str, pieces, whole, dims) -> None:
    """Before anything of the whole extent's size is allocated: the pieces lie inside it and hold at
    least as many points as it has (an extent no piece backs would be invented, zero-filled data)."""
    total = int(np.prod(dims, dtype=np.int64))
    have = 0
    for p in pieces:
        e, pd = _extent(f, p, "Extent")
        if any(e[2 * i] < whole[2 * i] or e[2 * i + 1] > whole[2 * i + 1] for i in range(3)):
            raise fail(f.path, f"Piece Extent {e} lies outside WholeExtent {whole}")
        have += int(np.prod(pd, dtype=np.int64))
    if have < total:
        raise fail(f.path, f"<{tag}> WholeExtent {whole} has {total} points but its pieces cover only {have}")


def _dataset_el(f: _File, tag: str):
    if f.type != tag:
        raise fail(f.path, f"VTKFile type {f.type!r}, expected {tag!r}")
    el = f.root.find(tag)
    if el is None:
        raise fail(f.path, f"missing <{tag}> element")
    pieces = el.findall("Piece")
    if not pieces:
        raise fail(f.path, f"<{tag}> has no <Piece>")
    return el, pieces


def _wrap(path, fn, *a, **kw):
    try:
        return fn(*a, **kw)
    except DatasetError as exc:
        msg = str(exc)
        raise DatasetError(msg if msg.startswith(str(path)) else f"{path}: {msg}") from None


def _grid_fill(f: _File, pieces, whole, dims, times_none=True):
    """Point and cell arrays of structured pieces placed into the whole extent."""
    cdims = [max(d - 1, 1) for d in dims]
    pdata: dict[str, np.ndarray] = {}
    cdata: dict[str, np.ndarray] = {}
    for p in pieces:
        e, pd = _extent(f, p, "Extent")
        if any(e[2 * i] < whole[2 * i] or e[2 * i + 1] > whole[2 * i + 1] for i in range(3)):
            raise fail(f.path, f"Piece Extent {e} lies outside WholeExtent {whole}")
        pc = [max(d - 1, 1) for d in pd]
        ps = tuple(slice(e[2 * i] - whole[2 * i], e[2 * i] - whole[2 * i] + pd[i]) for i in range(3))
        cs = tuple(slice(e[2 * i] - whole[2 * i], e[2 * i] - whole[2 * i] + pc[i]) if dims[i] > 1 else slice(0, 1)
                   for i in range(3))
        for target, parent, shp, sl, full in ((pdata, p.find("PointData"), pd, ps, dims),
                                              (cdata, p.find("CellData"), pc, cs, cdims)):
            for k, a in f.attrs(parent, int(np.prod(shp))).items():
                g = a.reshape(tuple(shp) + a.shape[1:], order="F")
                if len(pieces) == 1:
                    target[k] = g
                    continue
                if k not in target:
                    target[k] = np.zeros(tuple(full) + a.shape[1:], a.dtype)
                if target[k].shape[3:] != a.shape[1:]:
                    raise fail(f.path, f"DataArray {k!r}: component count differs between pieces")
                target[k][sl] = g
    return pdata, cdata


@register_reader(".vti")
def read_vti(path, **_ignored) -> ImageData:
    """Read a VTK XML ImageData file (encodings and compressors as in the module docstring).

    Parameters
    ----------
    path : str or Path
        The file.
    **_ignored
        Options of other readers; ignored.

    Returns
    -------
    ImageData
        The grid with its point and cell arrays, pieces assembled into the WholeExtent.
    """
    path = Path(path)
    f = _File(path)
    el, pieces = _dataset_el(f, "ImageData")
    whole, dims = _extent(f, el)
    _check_cover(f, "ImageData", pieces, whole, dims)
    origin = np.array(_floats_attr(f, el, "Origin", 3, [0, 0, 0]), float)
    spacing = np.array(_floats_attr(f, el, "Spacing", 3, [1, 1, 1]), float)
    direction = _floats_attr(f, el, "Direction", 9, None)
    if direction is not None and not np.allclose(np.reshape(direction, (3, 3)), np.eye(3)):
        warn(f"{path}: ImageData Direction is not the identity; the rotation is ignored")
    if (spacing <= 0).any():
        raise fail(path, f"ImageData Spacing must be > 0, got {spacing.tolist()}")
    origin = origin + np.array(whole[0::2]) * spacing
    pdata, cdata = _grid_fill(f, pieces, whole, dims)
    return _wrap(path, ImageData, dims, origin, spacing, point_data=pdata, cell_data=cdata)


@register_reader(".vtr")
def read_vtr(path, **_ignored) -> RectilinearGrid:
    """Read a VTK XML RectilinearGrid file (encodings and compressors as in the module docstring).

    Parameters
    ----------
    path : str or Path
        The file.
    **_ignored
        Options of other readers; ignored.

    Returns
    -------
    RectilinearGrid
        The grid with its ``(nx,)``, ``(ny,)``, ``(nz,)`` coordinates and its point and cell
        arrays, pieces assembled into the WholeExtent.
    """
    path = Path(path)
    f = _File(path)
    el, pieces = _dataset_el(f, "RectilinearGrid")
    whole, dims = _extent(f, el)
    _check_cover(f, "RectilinearGrid", pieces, whole, dims)
    coords = [np.zeros(d) for d in dims]
    for p in pieces:
        e, pd = _extent(f, p, "Extent")
        c = p.find("Coordinates")
        arrs = [] if c is None else c.findall("DataArray")
        if len(arrs) != 3:
            raise fail(path, "Piece needs <Coordinates> with 3 DataArrays")
        for i in range(3):
            coords[i][e[2 * i] - whole[2 * i]: e[2 * i] - whole[2 * i] + pd[i]] = f.array(arrs[i], pd[i], "xyz"[i], 1)
    pdata, cdata = _grid_fill(f, pieces, whole, dims)
    return _wrap(path, RectilinearGrid, *coords, point_data=pdata, cell_data=cdata)


def _points(f: _File, piece, n: int) -> np.ndarray:
    pts = piece.find("Points")
    arr = None if pts is None else pts.find("DataArray")
    if arr is None:
        if n == 0:
            return np.zeros((0, 3), np.float32)
        raise fail(f.path, "Piece lacks <Points><DataArray>")
    p = f.array(arr, n, "Points", 3)
    if p.size and not np.isfinite(p).all():
        bad = int(np.flatnonzero(~np.isfinite(p).all(axis=1))[0])
        raise fail(f.path, f"Points: non-finite coordinate (NaN or inf) at point {bad}")
    return p


@register_reader(".vts")
def read_vts(path, **_ignored) -> StructuredGrid:
    """Read a VTK XML StructuredGrid file (encodings and compressors as in the module docstring).

    Parameters
    ----------
    path : str or Path
        The file.
    **_ignored
        Options of other readers; ignored.

    Returns
    -------
    StructuredGrid
        The grid with its ``(nx, ny, nz, 3)`` points and its point and cell arrays, pieces assembled
        into the WholeExtent.
    """
    path = Path(path)
    f = _File(path)
    el, pieces = _dataset_el(f, "StructuredGrid")
    whole, dims = _extent(f, el)
    _check_cover(f, "StructuredGrid", pieces, whole, dims)
    gp = np.zeros(tuple(dims) + (3,))
    for p in pieces:
        e, pd = _extent(f, p, "Extent")
        sl = tuple(slice(e[2 * i] - whole[2 * i], e[2 * i] - whole[2 * i] + pd[i]) for i in range(3))
        gp[sl] = _points(f, p, int(np.prod(pd))).reshape(tuple(pd) + (3,), order="F")
    pdata, cdata = _grid_fill(f, pieces, whole, dims)
    return _wrap(path, StructuredGrid, gp, point_data=pdata, cell_data=cdata)


def _cells(f: _File, piece, tag: str, ncells: int | None, npts: int, with_types: bool):
    """(connectivity, offsets with leading 0, types or None) of a <Cells>/<Polys>... element."""
    el = piece.find(tag)
    if el is None:
        if ncells:
            raise fail(f.path, f"Piece claims {ncells} cells but has no <{tag}>")
        return np.zeros(0, np.int64), np.zeros(1, np.int64), np.zeros(0, np.uint8)
    arrays = {a.get("Name"): a for a in el.findall("DataArray")}
    for need in ("connectivity", "offsets") + (("types",) if with_types else ()):
        if need not in arrays:
            raise fail(f.path, f"<{tag}> lacks the DataArray {need!r}")
    offs = f.array(arrays["offsets"], ncells, f"{tag}/offsets", 1).astype(np.int64)
    conn = f.array(arrays["connectivity"], None, f"{tag}/connectivity", 1).astype(np.int64)
    if len(offs) and offs[0] == 0 and len(offs) == (ncells or 0) + 1:  # some writers store a leading 0
        offs = offs[1:]
    offs = np.concatenate([[0], offs])
    if np.any(np.diff(offs) < 0) or offs[-1] != len(conn):
        raise fail(f.path, f"<{tag}> offsets must increase and end at the connectivity length {len(conn)}, "
                           f"got last offset {offs[-1]}")
    if conn.size and (conn.min() < 0 or conn.max() >= npts):
        bad = int(np.flatnonzero((conn < 0) | (conn >= npts))[0])
        raise fail(f.path, f"<{tag}> connectivity entry {bad} = {conn[bad]} is out of range [0, {npts})")
    types = None
    if with_types:
        types = f.array(arrays["types"], ncells, f"{tag}/types", 1)
        if types.dtype.kind not in "iu":
            raise fail(f.path, f"<{tag}> types must be integers")
        unknown = sorted(set(np.unique(types).tolist()) - set(CELL_NAMES))
        if unknown:
            raise fail(f.path, f"<{tag}> unsupported VTK cell types {unknown} (supported: vertex 1, line 3, "
                               f"triangle 5, polygon 7, quad 9, tetra 10, hexahedron 12)")
    return conn, offs, types


@register_reader(".vtu")
def read_vtu(path, **_ignored) -> UnstructuredGrid:
    """Read a VTK XML UnstructuredGrid file (encodings and compressors as in the module docstring).

    Parameters
    ----------
    path : str or Path
        The file.
    **_ignored
        Options of other readers; ignored.

    Returns
    -------
    UnstructuredGrid
        Points, cells and their arrays, the pieces concatenated.
    """
    path = Path(path)
    f = _File(path)
    _, pieces = _dataset_el(f, "UnstructuredGrid")
    P, T, C, O, PD, CD = [], [], [], [], [], []
    base = 0
    cbase = 0
    for p in pieces:
        n = _int_attr(f, p, "NumberOfPoints", "Piece")
        m = _int_attr(f, p, "NumberOfCells", "Piece")
        pts = _points(f, p, n)
        conn, offs, types = _cells(f, p, "Cells", m, n, True)
        P.append(pts)
        T.append(types.astype(np.uint8))
        C.append(conn + base)
        O.append(offs[1:] + cbase)
        PD.append(f.attrs(p.find("PointData"), n))
        CD.append(f.attrs(p.find("CellData"), m))
        base += n
        cbase += len(conn)
    def merge(ds):
        keys = [k for k in ds[0] if all(k in d for d in ds)]
        return {k: ds[0][k] if len(ds) == 1 else np.concatenate([d[k] for d in ds]) for k in keys}
    return _wrap(path, UnstructuredGrid, np.concatenate(P), np.concatenate(T), np.concatenate(C),
                 np.concatenate([[0]] + O), merge(PD), merge(CD))


_NORMALS = ("Normals", "normals", "Normal", "normal")
_COLORS = ("colors", "Colors", "RGB", "RGBA", "rgb", "rgba")
_RADII = ("radii", "radius", "Radius", "Radii")


@register_reader(".vtp")
def read_vtp(path, **_ignored) -> TriangleMesh | PointCloud:
    """PolyData -> TriangleMesh (polygons and strips triangulated) or PointCloud (no polygons).

    Parameters
    ----------
    path : str or Path
        The file; one Piece only.
    **_ignored
        Options of other readers; ignored.

    Returns
    -------
    TriangleMesh or PointCloud
        Point arrays named like normals / colors (and, for a cloud, radii) become those attributes, the
        others stay point arrays; a mesh carries the cell arrays repeated per triangle of each cell.
    """
    path = Path(path)
    f = _File(path)
    _, pieces = _dataset_el(f, "PolyData")
    if len(pieces) != 1:
        raise fail(path, f"PolyData with {len(pieces)} pieces not supported (one piece only)")
    p = pieces[0]
    n = _int_attr(f, p, "NumberOfPoints", "Piece")
    counts = {tag: int(p.get(f"NumberOf{tag}", "0") or 0) for tag in ("Verts", "Lines", "Strips", "Polys")}
    if min(counts.values()) < 0:
        raise fail(path, f"negative cell counts {counts}")
    pts = _points(f, p, n)
    cells = {tag: _cells(f, p, tag, counts[tag], n, False) for tag in counts}
    pdata = f.attrs(p.find("PointData"), n)
    total = sum(counts.values())
    cdata = f.attrs(p.find("CellData"), total)
    pd_el = p.find("PointData")
    nname = pd_el.get("Normals") if pd_el is not None else None

    def take(names, ok):
        for k in ([nname] if nname else []) + list(names):
            if k in pdata and ok(pdata[k]):
                return pdata.pop(k)
        return None

    normals = take(_NORMALS, lambda a: a.ndim == 2 and a.shape[1] == 3)
    colors = take(_COLORS, lambda a: a.ndim == 2 and a.shape[1] in (3, 4))
    if counts["Polys"] == 0 and counts["Strips"] == 0:
        radii = take(_RADII, lambda a: a.ndim == 1)
        return _wrap(path, PointCloud, pts, normals, radii, colors, pdata)
    # VTK cell order: verts, lines, polys, strips
    start = {"Verts": 0, "Lines": counts["Verts"], "Polys": counts["Verts"] + counts["Lines"],
             "Strips": counts["Verts"] + counts["Lines"] + counts["Polys"]}
    tris, src = [], []
    for tag in ("Polys", "Strips"):
        conn, offs, _ = cells[tag]
        if tag == "Polys" and counts[tag] and np.all(np.diff(offs) == 3):
            tris.append(conn.reshape(-1, 3))
            src.append(start[tag] + np.arange(counts[tag]))
            continue
        for c in range(counts[tag]):
            ids = conn[offs[c]:offs[c + 1]]
            k = len(ids)
            if k < 3:
                continue
            if tag == "Polys":
                t = np.stack([np.full(k - 2, ids[0]), ids[1:-1], ids[2:]], axis=1)
            else:
                t = np.stack([ids[:-2], ids[1:-1], ids[2:]], axis=1)
                t[1::2] = t[1::2][:, [1, 0, 2]]
            tris.append(t)
            src.append(np.full(k - 2, start[tag] + c))
    faces = np.concatenate(tris) if tris else np.zeros((0, 3), np.int64)
    src = np.concatenate(src) if src else np.zeros(0, np.int64)
    cd = {k: v[src] for k, v in cdata.items()}
    return _wrap(path, TriangleMesh, pts, faces, normals, colors, pdata, cd)


# ----------------------------------------------------------------------------- writing


class _Writer:
    def __init__(self, path, encoding: str, compress: bool):
        if encoding not in ("appended", "base64", "ascii", "binary"):
            raise fail(path, f"VTK XML encoding must be 'appended', 'base64' or 'ascii', got {encoding!r}")
        self.path = path
        self.encoding = "base64" if encoding == "binary" else encoding
        self.compress = bool(compress) and self.encoding != "ascii"
        self.blob = bytearray()

    def _payload(self, raw: bytes) -> bytes:
        """header + data (uncompressed) or the compression header + blocks, UInt64."""
        if not self.compress:
            return np.array([len(raw)], "<u8").tobytes(), raw
        bs = 1 << 15
        blocks = [raw[i:i + bs] for i in range(0, len(raw), bs)] or []
        comp = [zlib.compress(b, 6) for b in blocks]
        lbs = len(blocks[-1]) if blocks else 0
        hdr = np.array([len(blocks), bs, lbs] + [len(c) for c in comp], "<u8").tobytes()
        return hdr, b"".join(comp)

    def array(self, name: str | None, a: np.ndarray, indent: str = "        ") -> str:
        a = np.asarray(a)
        if a.dtype == np.bool_:
            a = a.astype(np.uint8)
        if a.dtype == np.float16:
            a = a.astype(np.float32)
        if a.dtype.kind not in "iuf" or a.dtype.itemsize > 8:
            raise fail(self.path, f"array {name!r}: cannot write dtype {a.dtype}")
        a = a.astype(a.dtype.newbyteorder("<"), copy=False)
        nc = 1 if a.ndim == 1 else int(np.prod(a.shape[1:]))
        flat = np.ascontiguousarray(a).reshape(-1)
        t = _NP_TO_VTK[a.dtype.str[1:]]
        attrs = f'type="{t}"' + (f" Name={quoteattr(name)}" if name is not None else "") + \
            f' NumberOfComponents="{nc}"'
        if self.encoding == "ascii":
            if a.dtype.kind == "f":
                fmt = "%.9g" if a.dtype.itemsize == 4 else "%.17g"
                body = " ".join(fmt % x for x in flat.tolist())
            else:
                body = " ".join(str(x) for x in flat.tolist())
            return f'{indent}<DataArray {attrs} format="ascii">\n{indent}  {body}\n{indent}</DataArray>\n'
        hdr, data = self._payload(flat.tobytes())
        if self.encoding == "base64":
            text = (base64.b64encode(hdr) + base64.b64encode(data)).decode("ascii")
            return f'{indent}<DataArray {attrs} format="binary">\n{indent}  {text}\n{indent}</DataArray>\n'
        off = len(self.blob)
        self.blob += hdr + data
        return f'{indent}<DataArray {attrs} format="appended" offset="{off}"/>\n'

    def document(self, vtype: str, body: str) -> bytes:
        comp = ' compressor="vtkZLibDataCompressor"' if self.compress else ""
        head = (f'<?xml version="1.0"?>\n<VTKFile type="{vtype}" version="1.0" byte_order="LittleEndian" '
                f'header_type="UInt64"{comp}>\n')
        out = head.encode() + body.encode("utf-8")
        if self.encoding == "appended":
            out += b'  <AppendedData encoding="raw">\n   _' + bytes(self.blob) + b"\n  </AppendedData>\n"
        return out + b"</VTKFile>\n"

    def attrs_block(self, tag: str, data: dict, flat, indent="      ") -> str:
        if not data:
            return f"{indent}<{tag}>\n{indent}</{tag}>\n"
        sc = next((k for k, v in data.items() if flat(v).ndim == 1), None)
        vec = next((k for k, v in data.items() if flat(v).ndim == 2 and flat(v).shape[1] == 3), None)
        extra = (f" Scalars={quoteattr(sc)}" if sc else "") + (f" Vectors={quoteattr(vec)}" if vec else "")
        s = f"{indent}<{tag}{extra}>\n"
        for k, v in data.items():
            s += self.array(k, flat(v), indent + "  ")
        return s + f"{indent}</{tag}>\n"


def _fmt(v) -> str:
    return " ".join(repr(float(x)) for x in v)


def _grid_writer_prelude(path, ds, encoding, compress):
    if ds.times is not None:
        raise fail(path, "VTK XML grids have no time axis; write .nrrd, .nii, .mhd or one file per time step")
    return _Writer(path, encoding, compress)


def _grid_pieces(w: _Writer, ds, ext: str, inner: str = "") -> str:
    return (f'    <Piece Extent="{ext}">\n' + inner
            + w.attrs_block("PointData", ds.point_data, ds.flat)
            + w.attrs_block("CellData", ds.cell_data, ds.flat)
            + "    </Piece>\n")


def _extent_str(dims) -> str:
    return " ".join(f"0 {d - 1}" for d in dims)


@register_writer(".vti")
def write_vti(path, ds, encoding: str = "appended", compress: bool = False, **_ignored) -> None:
    """Write a ImageData as VTK XML.

    Parameters
    ----------
    path : str or Path
        The file.
    ds : ImageData
        Without a time axis; its point and cell arrays are written too.
    encoding : str
        ``"appended"`` (raw appended data), ``"base64"`` (also ``"binary"``) or ``"ascii"``.
    compress : bool
        zlib-compress the binary blocks (ignored with ascii).
    **_ignored
        Options of other writers; ignored.
    """
    path = Path(path)
    if not isinstance(ds, ImageData):
        raise fail(path, f".vti stores ImageData, got {type(ds).__name__}")
    w = _grid_writer_prelude(path, ds, encoding, compress)
    ext = _extent_str(ds.dims)
    body = (f'  <ImageData WholeExtent="{ext}" Origin="{_fmt(ds.origin)}" Spacing="{_fmt(ds.spacing)}" '
            f'Direction="1 0 0 0 1 0 0 0 1">\n' + _grid_pieces(w, ds, ext) + "  </ImageData>\n")
    data = w.document("ImageData", body)
    with atomic_write(path) as f:
        f.write(data)


@register_writer(".vtr")
def write_vtr(path, ds, encoding: str = "appended", compress: bool = False, **_ignored) -> None:
    """Write a RectilinearGrid as VTK XML.

    Parameters
    ----------
    path : str or Path
        The file.
    ds : RectilinearGrid
        Without a time axis; its point and cell arrays are written too.
    encoding : str
        ``"appended"`` (raw appended data), ``"base64"`` (also ``"binary"``) or ``"ascii"``.
    compress : bool
        zlib-compress the binary blocks (ignored with ascii).
    **_ignored
        Options of other writers; ignored.
    """
    path = Path(path)
    if not isinstance(ds, RectilinearGrid):
        raise fail(path, f".vtr stores RectilinearGrid, got {type(ds).__name__}")
    w = _grid_writer_prelude(path, ds, encoding, compress)
    ext = _extent_str(ds.dims)
    coords = "      <Coordinates>\n" + "".join(w.array(n, c, "        ") for n, c in zip("xyz", ds.coords)) \
        + "      </Coordinates>\n"
    body = f'  <RectilinearGrid WholeExtent="{ext}">\n' + _grid_pieces(w, ds, ext, coords) + "  </RectilinearGrid>\n"
    data = w.document("RectilinearGrid", body)
    with atomic_write(path) as f:
        f.write(data)


@register_writer(".vts")
def write_vts(path, ds, encoding: str = "appended", compress: bool = False, **_ignored) -> None:
    """Write a StructuredGrid as VTK XML.

    Parameters
    ----------
    path : str or Path
        The file.
    ds : StructuredGrid
        Without a time axis; its point and cell arrays are written too.
    encoding : str
        ``"appended"`` (raw appended data), ``"base64"`` (also ``"binary"``) or ``"ascii"``.
    compress : bool
        zlib-compress the binary blocks (ignored with ascii).
    **_ignored
        Options of other writers; ignored.
    """
    path = Path(path)
    if not isinstance(ds, StructuredGrid):
        raise fail(path, f".vts stores StructuredGrid, got {type(ds).__name__}")
    w = _grid_writer_prelude(path, ds, encoding, compress)
    ext = _extent_str(ds.dims)
    pts = "      <Points>\n" + w.array("Points", ds.grid_points.reshape(-1, 3, order="F"), "        ") + \
        "      </Points>\n"
    body = f'  <StructuredGrid WholeExtent="{ext}">\n' + _grid_pieces(w, ds, ext, pts) + "  </StructuredGrid>\n"
    data = w.document("StructuredGrid", body)
    with atomic_write(path) as f:
        f.write(data)


def _ident(a):
    return a


@register_writer(".vtu")
def write_vtu(path, ds, encoding: str = "appended", compress: bool = False, **_ignored) -> None:
    """Write an UnstructuredGrid as VTK XML; a TriangleMesh or PointCloud is written as one with triangle
    or vertex cells.

    Parameters
    ----------
    path : str or Path
        The file.
    ds : UnstructuredGrid, TriangleMesh or PointCloud
        Its point and cell arrays are written too.
    encoding : str
        ``"appended"`` (raw appended data), ``"base64"`` (also ``"binary"``) or ``"ascii"``.
    compress : bool
        zlib-compress the binary blocks (ignored with ascii).
    **_ignored
        Options of other writers; ignored.
    """
    path = Path(path)
    if isinstance(ds, (TriangleMesh, PointCloud)):
        ds = to_unstructured(ds)           # triangles / vertex cells, so meshes and clouds open in ParaView
    if not isinstance(ds, UnstructuredGrid):
        raise fail(path, f".vtu stores UnstructuredGrid, TriangleMesh or PointCloud, got {type(ds).__name__}")
    w = _Writer(path, encoding, compress)
    body = (f'  <UnstructuredGrid>\n    <Piece NumberOfPoints="{ds.n_points}" NumberOfCells="{ds.n_cells}">\n'
            + w.attrs_block("PointData", ds.point_data, _ident)
            + w.attrs_block("CellData", ds.cell_data, _ident)
            + "      <Points>\n" + w.array("Points", ds.points) + "      </Points>\n"
            + "      <Cells>\n"
            + w.array("connectivity", ds.connectivity.astype(np.int64))
            + w.array("offsets", ds.offsets[1:].astype(np.int64))
            + w.array("types", ds.cell_types.astype(np.uint8))
            + "      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n")
    data = w.document("UnstructuredGrid", body)
    with atomic_write(path) as f:
        f.write(data)


@register_writer(".vtp")
def write_vtp(path, ds, encoding: str = "appended", compress: bool = False, **_ignored) -> None:
    """TriangleMesh -> Polys; PointCloud -> one vertex cell per point. Normals, colors and radii become
    point arrays "Normals", "colors" and "radii".

    Parameters
    ----------
    path : str or Path
        The file.
    ds : TriangleMesh or PointCloud
        Its point and cell arrays are written too.
    encoding : str
        ``"appended"`` (raw appended data), ``"base64"`` (also ``"binary"``) or ``"ascii"``.
    compress : bool
        zlib-compress the binary blocks (ignored with ascii).
    **_ignored
        Options of other writers; ignored.
    """
    path = Path(path)
    if not isinstance(ds, (TriangleMesh, PointCloud)):
        raise fail(path, f".vtp stores TriangleMesh or PointCloud, got {type(ds).__name__}")
    w = _Writer(path, encoding, compress)
    pdata = dict(ds.point_data)
    if ds.normals is not None:
        pdata["Normals"] = ds.normals
    if ds.colors is not None:
        pdata["colors"] = ds.colors
    if isinstance(ds, PointCloud) and ds.radii is not None:
        pdata["radii"] = ds.radii
    n = ds.n_points
    if isinstance(ds, TriangleMesh):
        m = ds.n_faces
        counts = f'NumberOfVerts="0" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="{m}"'
        cells = ("      <Polys>\n" + w.array("connectivity", ds.faces.reshape(-1).astype(np.int64))
                 + w.array("offsets", np.arange(1, m + 1, dtype=np.int64) * 3) + "      </Polys>\n")
        cdata = ds.cell_data
    else:
        counts = f'NumberOfVerts="{n}" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="0"'
        cells = ("      <Verts>\n" + w.array("connectivity", np.arange(n, dtype=np.int64))
                 + w.array("offsets", np.arange(1, n + 1, dtype=np.int64)) + "      </Verts>\n")
        cdata = {}
    pd = w.attrs_block("PointData", pdata, _ident)
    if ds.normals is not None:
        pd = pd.replace("<PointData", '<PointData Normals="Normals"', 1)
    body = (f'  <PolyData>\n    <Piece NumberOfPoints="{n}" {counts}>\n' + pd
            + w.attrs_block("CellData", cdata, _ident)
            + "      <Points>\n" + w.array("Points", ds.points) + "      </Points>\n"
            + cells + "    </Piece>\n  </PolyData>\n")
    data = w.document("PolyData", body)
    with atomic_write(path) as f:
        f.write(data)

"""PLY (Stanford polygon format): ascii, binary_little_endian and binary_big_endian, read and write.

Reading: element ``vertex`` gives positions (``x y z``), normals (``nx ny nz``), colors
(``red green blue [alpha]``), radii (``radius``, else ``scale``) and every other scalar property as a
point attribute; properties ``name_0 .. name_{k-1}`` (k >= 2, same type) become one (N, k) attribute
``name``. Element ``face`` with a list property ``vertex_indices`` (or ``vertex_index``) gives triangles
(polygons fan-triangulated; face scalar properties become cell attributes, repeated for each triangle
of a polygon). With faces the result is a :class:`TriangleMesh`, otherwise a :class:`PointCloud`.
Other elements are skipped.

The header is validated before any data is touched: every element's count times its smallest
possible item size must fit in the remaining bytes (binary), or its count in the remaining lines (ascii).
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np

from ..core.datasets import DatasetError, PointCloud, TriangleMesh
from . import atomic_write, check_alloc, register_reader, register_writer
from ._util import points_or_surface
from .xyz import TextTable, finite32, float_fmt, format_rows, read_bytes, wrap_dataset

_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
_WRITE_TYPES = {"i1": "char", "u1": "uchar", "i2": "short", "u2": "ushort", "i4": "int", "u4": "uint",
                "f4": "float", "f8": "double"}
_FORMATS = {"ascii": None, "binary_little_endian": "<", "binary_big_endian": ">"}
_FACE_LISTS = ("vertex_indices", "vertex_index")


class _Prop:
    __slots__ = ("name", "dtype", "count_dtype", "line")

    def __init__(self, name, dtype, count_dtype=None, line=0):
        self.name, self.dtype, self.count_dtype, self.line = name, dtype, count_dtype, line

    @property
    def is_list(self):
        return self.count_dtype is not None


class _Element:
    def __init__(self, name, count, line):
        self.name, self.count, self.line = name, count, line
        self.props: list[_Prop] = []


def _parse_header(path, data: bytes):
    if not data:
        raise DatasetError(f"{path}: empty file")
    if not (data.startswith(b"ply\n") or data.startswith(b"ply\r")):
        raise DatasetError(f"{path}: line 1: not a PLY file (expected 'ply' magic, got {data[:16]!r})")
    m = re.search(rb"(^|[\r\n])end_header[ \t]*(\r\n|\n|\r)", data)
    if m is None:
        if re.search(rb"(^|[\r\n])end_header[ \t]*$", data):
            end = len(data)
        else:
            raise DatasetError(f"{path}: no 'end_header' line: header incomplete or file truncated")
    else:
        end = m.end()
    header = data[:end]
    try:
        text = header.decode("ascii")
    except UnicodeDecodeError as exc:
        line = 1 + header.count(b"\n", 0, exc.start)
        raise DatasetError(f"{path}: line {line}: non-ASCII byte in the header") from None
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    fmt = None
    elements: list[_Element] = []
    for i, raw in enumerate(lines[1:], start=2):
        parts = raw.split()
        if not parts:
            continue
        key = parts[0]
        if key in ("comment", "obj_info"):
            continue
        if key == "end_header":
            break
        if key == "format":
            if len(parts) != 3 or parts[1] not in _FORMATS:
                raise DatasetError(f"{path}: line {i}: bad format line {raw.strip()!r} "
                                   f"(expected 'format ascii|binary_little_endian|binary_big_endian 1.0')")
            if parts[2] not in ("1.0", "1"):
                raise DatasetError(f"{path}: line {i}: unsupported PLY version {parts[2]!r}")
            fmt = parts[1]
        elif key == "element":
            if len(parts) != 3:
                raise DatasetError(f"{path}: line {i}: bad element line {raw.strip()!r} (expected 'element NAME "
                                   f"COUNT')")
            try:
                count = int(parts[2])
            except ValueError:
                raise DatasetError(f"{path}: line {i}: element {parts[1]!r}: count {parts[2]!r} is not an "
                                   f"integer") from None
            if count < 0:
                raise DatasetError(f"{path}: line {i}: element {parts[1]!r}: negative count {count}")
            if any(e.name == parts[1] for e in elements):
                raise DatasetError(f"{path}: line {i}: element {parts[1]!r} declared twice")
            elements.append(_Element(parts[1], count, i))
        elif key == "property":
            if not elements:
                raise DatasetError(f"{path}: line {i}: property before any element")
            el = elements[-1]
            if len(parts) == 3 and parts[1] != "list":
                if parts[1] not in _TYPES:
                    raise DatasetError(f"{path}: line {i}: unknown property type {parts[1]!r} "
                                       f"(known: {', '.join(_TYPES)})")
                prop = _Prop(parts[2], np.dtype(_TYPES[parts[1]]), None, i)
            elif len(parts) == 5 and parts[1] == "list":
                if parts[2] not in _TYPES or parts[3] not in _TYPES:
                    bad = parts[2] if parts[2] not in _TYPES else parts[3]
                    raise DatasetError(f"{path}: line {i}: unknown property type {bad!r} (known: {', '.join(_TYPES)})")
                ct = np.dtype(_TYPES[parts[2]])
                if ct.kind == "f":
                    raise DatasetError(f"{path}: line {i}: list count type must be an integer type, got {parts[2]!r}")
                prop = _Prop(parts[4], np.dtype(_TYPES[parts[3]]), ct, i)
            else:
                raise DatasetError(f"{path}: line {i}: bad property line {raw.strip()!r}")
            if any(p.name == prop.name for p in el.props):
                raise DatasetError(f"{path}: line {i}: element {el.name!r}: property {prop.name!r} declared twice")
            el.props.append(prop)
        else:
            raise DatasetError(f"{path}: line {i}: unknown header keyword {key!r}")
    if fmt is None:
        raise DatasetError(f"{path}: header has no 'format' line")
    n_header_lines = text.count("\n") + (0 if text.endswith("\n") else 1)
    return fmt, elements, end, n_header_lines


# ----------------------------------------------------------------------------- binary


def _binary_elements(path, data: bytes, start: int, elements, order: str, needed: set):
    """{element name: {prop name: array}} plus item byte offsets for error messages."""
    out, offsets = {}, {}
    pos = start
    last = max((k for k, e in enumerate(elements) if e.name in needed), default=-1)
    # fast feasibility check for the whole file before reading anything
    remaining = len(data) - start
    for e in elements[:last + 1]:
        minsize = sum(p.count_dtype.itemsize if p.is_list else p.dtype.itemsize for p in e.props)
        check_alloc(path, f"element {e.name!r} (header line {e.line})", e.count, max(minsize, 1) if e.props else 0,
                    remaining)
        remaining -= e.count * minsize
    for k, e in enumerate(elements[:last + 1]):
        keep = e.name in needed
        if not e.props:
            out[e.name], offsets[e.name] = {}, (lambda i, _p=pos: _p)
            continue
        if not any(p.is_list for p in e.props):
            dt = np.dtype([(p.name, p.dtype.newbyteorder(order)) for p in e.props])
            check_alloc(path, f"element {e.name!r} at byte offset {pos}", e.count, dt.itemsize, len(data) - pos)
            if keep:
                arr = np.frombuffer(data, dt, e.count, pos)
                out[e.name] = {p.name: arr[p.name].astype(p.dtype) for p in e.props}
                offsets[e.name] = (lambda i, _p=pos, _s=dt.itemsize: _p + i * _s)
            pos += e.count * dt.itemsize
            continue
        cols, pos, loc = _binary_list_element(path, data, pos, e, order, keep)
        if keep:
            out[e.name], offsets[e.name] = cols, loc
    return out, offsets


def _binary_list_element(path, data, pos, e, order, keep):
    """An element with list properties: try the uniform-length layout first, else walk item by item."""
    n = e.count
    if n == 0:
        return {p.name: (np.zeros(0, p.dtype) if not p.is_list else (np.zeros(0, p.dtype), np.zeros(0, np.int64)))
                for p in e.props}, pos, (lambda i: pos)
    # lengths of the first item's lists
    lens, q = [], pos
    for p in e.props:
        if p.is_list:
            cs = p.count_dtype.itemsize
            if q + cs > len(data):
                raise DatasetError(f"{path}: byte offset {q}: element {e.name!r} item 0: file ends inside the item")
            c = int(np.frombuffer(data, p.count_dtype.newbyteorder(order), 1, q)[0])
            if c < 0:
                raise DatasetError(f"{path}: byte offset {q}: element {e.name!r} item 0: negative list length {c}")
            if q + cs + c * p.dtype.itemsize > len(data):
                raise DatasetError(f"{path}: byte offset {q}: element {e.name!r} item 0: list length {c} runs "
                                   f"past the end of the file ({len(data)} bytes)")
            lens.append(c)
            q += cs + c * p.dtype.itemsize
        else:
            lens.append(None)
            q += p.dtype.itemsize
    fields = []
    for p, c in zip(e.props, lens):
        if p.is_list:
            fields.append((p.name + "\0n", p.count_dtype.newbyteorder(order)))
            if c:
                fields.append((p.name, p.dtype.newbyteorder(order), (c,)))
        else:
            fields.append((p.name, p.dtype.newbyteorder(order)))
    dt = np.dtype(fields)
    if n * dt.itemsize <= len(data) - pos:
        arr = np.frombuffer(data, dt, n, pos)
        if all(np.all(arr[p.name + "\0n"] == c) for p, c in zip(e.props, lens) if p.is_list):
            end = pos + n * dt.itemsize
            if not keep:
                return None, end, None
            cols = {}
            for p, c in zip(e.props, lens):
                if p.is_list:
                    v = arr[p.name].astype(p.dtype).reshape(-1) if c else np.zeros(0, p.dtype)
                    cols[p.name] = (v, np.full(n, c, np.int64))
                else:
                    cols[p.name] = arr[p.name].astype(p.dtype)
            return cols, end, (lambda i, _s=dt.itemsize: pos + i * _s)
    # general layout: walk the items (one Python step per item)
    u = np.frombuffer(data, np.uint8)
    nprop = len(e.props)
    starts = np.empty((n, nprop), np.int64)
    counts = np.zeros((n, nprop), np.int64)
    specs = []
    codes = {("i", 1): "b", ("u", 1): "B", ("i", 2): "h", ("u", 2): "H", ("i", 4): "i", ("u", 4): "I"}
    for p in e.props:
        if p.is_list:
            code = ("<" if order == "<" else ">") + codes[(p.count_dtype.kind, p.count_dtype.itemsize)]
            specs.append((True, p.count_dtype.itemsize, p.dtype.itemsize, code))
        else:
            specs.append((False, p.dtype.itemsize, 0, None))
    import struct
    total = len(data)
    q = pos
    unpackers = [struct.Struct(s[3]).unpack_from if s[0] else None for s in specs]
    lists = [j for j, sp in enumerate(specs) if sp[0]]
    if len(lists) == 1:  # the common case (faces): one list among fixed-size scalars, a tight loop
        L = lists[0]
        pre = sum(sp[1] for sp in specs[:L])
        cs, isz = specs[L][1], specs[L][2]
        fixed = sum(sp[1] for sp in specs)
        item = [0] * n
        cl = [0] * n
        unpack = unpackers[L]
        direct = cs == 1 and e.props[L].count_dtype.kind == "u"
        for i in range(n):
            if q + pre + cs > total:
                raise DatasetError(f"{path}: byte offset {q}: element {e.name!r} item {i}: file ends inside the item")
            c = data[q + pre] if direct else unpack(data, q + pre)[0]
            if c < 0:
                raise DatasetError(f"{path}: byte offset {q + pre}: element {e.name!r} item {i}: negative list "
                                   f"length {c}")
            item[i] = q
            cl[i] = c
            q += fixed + c * isz
        if q > total:
            it = np.asarray(item, np.int64)
            ends = it + fixed + np.asarray(cl, np.int64) * isz
            i = int(np.flatnonzero(ends > total)[0])
            raise DatasetError(f"{path}: byte offset {total}: element {e.name!r} item {i} (at byte offset {item[i]}): "
                               f"file ends inside the item (needs bytes up to offset {int(ends[i])})")
        it = np.asarray(item, np.int64)
        cnt = np.asarray(cl, np.int64)
        off = 0
        for j, sp in enumerate(specs):
            if j == L:
                starts[:, j] = it + pre + cs
                counts[:, j] = cnt
                off = pre + cs
            elif j < L:
                starts[:, j] = it + sum(x[1] for x in specs[:j])
            else:
                starts[:, j] = it + off + cnt * isz + sum(x[1] for x in specs[L + 1:j])
    else:
        for i in range(n):
            for j, (is_list, size, isz, _) in enumerate(specs):
                if is_list:
                    if q + size > total:
                        raise DatasetError(f"{path}: byte offset {q}: element {e.name!r} item {i}: file ends "
                                           f"inside the item")
                    c = unpackers[j](data, q)[0]
                    if c < 0:
                        raise DatasetError(f"{path}: byte offset {q}: element {e.name!r} item {i}: negative "
                                           f"list length {c}")
                    q += size
                    starts[i, j] = q
                    counts[i, j] = c
                    q += c * isz
                else:
                    starts[i, j] = q
                    q += size
            if q > total:
                raise DatasetError(f"{path}: byte offset {total}: element {e.name!r} item {i}: file ends inside "
                                   f"the item "
                                   f"(item needs bytes up to offset {q})")
    if not keep:
        return None, q, None
    cols = {}
    for j, p in enumerate(e.props):
        isz = p.dtype.itemsize
        bdt = p.dtype.newbyteorder(order)
        if p.is_list:
            cnt = counts[:, j]
            tot = int(cnt.sum())
            first = np.repeat(starts[:, j], cnt)
            local = np.arange(tot) - np.repeat(np.cumsum(cnt) - cnt, cnt)
            idx = (first + local * isz)[:, None] + np.arange(isz)
            v = u[idx].reshape(-1).view(bdt).astype(p.dtype) if tot else np.zeros(0, p.dtype)
            cols[p.name] = (v, cnt)
        else:
            idx = starts[:, j][:, None] + np.arange(isz)
            cols[p.name] = u[idx].reshape(-1).view(bdt).astype(p.dtype)
    return cols, q, (lambda i: int(starts[i, 0]) - (e.props[0].count_dtype.itemsize if e.props[0].is_list else 0))


# ----------------------------------------------------------------------------- ascii


def _ascii_elements(path, data: bytes, start: int, elements, n_header_lines: int, needed: set):
    last = max((k for k, e in enumerate(elements) if e.name in needed), default=-1)
    body = data[start:]
    t = TextTable(path, body, first_line=n_header_lines + 1, comment=None)
    lines = t.nonempty()
    avail = len(lines)
    need = 0
    for e in elements[:last + 1]:
        need += e.count
        if need > avail:
            raise DatasetError(f"{path}: element {e.name!r} (header line {e.line}) claims {e.count} lines but only "
                               f"{max(avail - (need - e.count), 0)} data lines remain in the file")
    out, where = {}, {}
    p = 0
    for e in elements[:last + 1]:
        el_lines = lines[p:p + e.count]
        p += e.count
        if e.name not in needed:
            continue
        where[e.name] = el_lines
        out[e.name] = _ascii_element(t, e, el_lines)
    return out, where, t


def _ascii_element(t: TextTable, e: _Element, el_lines: np.ndarray):
    n = len(el_lines)
    if n == 0:
        return {p.name: (np.zeros(0, p.dtype) if not p.is_list else (np.zeros(0, p.dtype), np.zeros(0, np.int64)))
                for p in e.props}
    nt = t.ntok[el_lines]
    l0 = int(el_lines[0])
    l1 = int(el_lines[-1]) + 1
    vals = t.values(l0, l1)

    def cast(name, at, dtype, rows_lines):
        if dtype.kind != "f":
            t.check_ints(l0, at, f"element {e.name!r} property {name!r}", l1)
        return _ascii_cast(t, e, rows_lines, name, vals[at], dtype)

    line_off = np.concatenate([[0], np.cumsum(nt)[:-1]])
    line_end = line_off + nt
    if not any(p.is_list for p in e.props):
        bad = np.flatnonzero(nt != len(e.props))
        if len(bad):
            i = bad[0]
            raise t.error(el_lines[i], f"element {e.name!r} item {i}: expected {len(e.props)} values, found {nt[i]}")
        k = len(e.props)   # a table of n rows and k columns: each property is a strided view
        return {p.name: cast(p.name, slice(j, None, k), p.dtype, el_lines) for j, p in enumerate(e.props)}
    cur = line_off.copy()
    cols = {}
    for p in e.props:
        short = np.flatnonzero(cur >= line_end)
        if len(short):
            i = short[0]
            raise t.error(el_lines[i], f"element {e.name!r} item {i}: too few values (missing {p.name!r})")
        if p.is_list:
            cnt = cast(p.name + " (list length)", cur, p.count_dtype, el_lines).astype(np.int64)
            neg = np.flatnonzero(cnt < 0)
            if len(neg):
                raise t.error(el_lines[neg[0]], f"element {e.name!r} item {neg[0]}: negative list length")
            cur = cur + 1
            over = np.flatnonzero(cur + cnt > line_end)
            if len(over):
                i = over[0]
                raise t.error(el_lines[i], f"element {e.name!r} item {i}: list {p.name!r} claims {cnt[i]} values "
                                           f"but the line has only {line_end[i] - cur[i]} left")
            tot = int(cnt.sum())
            idx = np.repeat(cur, cnt) + (np.arange(tot) - np.repeat(np.cumsum(cnt) - cnt, cnt))
            li = np.repeat(np.arange(n), cnt)
            v = cast(p.name, idx, p.dtype, el_lines[li]) if tot else np.zeros(0, p.dtype)
            cols[p.name] = (v, cnt)
            cur = cur + cnt
        else:
            cols[p.name] = cast(p.name, cur, p.dtype, el_lines)
            cur = cur + 1
    extra = np.flatnonzero(cur != line_end)
    if len(extra):
        i = extra[0]
        raise t.error(el_lines[i], f"element {e.name!r} item {i}: {line_end[i] - cur[i]} values too many")
    return cols


def _ascii_cast(t, e, rows_lines, name, v, dtype):
    if dtype.kind == "f":
        with np.errstate(over="ignore"):
            return v.astype(dtype)
    info = np.iinfo(dtype)
    if v.size and info.min <= v.min() and v.max() <= info.max:   # NaN fails both comparisons
        return v.astype(dtype)   # written as integers (checked by the caller) and within range
    bad = ~np.isfinite(v) | (v != np.round(v)) | (v < info.min) | (v > info.max)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise t.error(rows_lines[i], f"element {e.name!r} property {name!r}: {v[i]!r} is not a valid {dtype.name}")
    return v.astype(dtype)


# ----------------------------------------------------------------------------- reader


def _group_components(cols: dict) -> dict:
    """``foo_0 .. foo_{k-1}`` (k >= 2, one dtype, consecutive) -> ``foo`` (N, k)."""
    out: dict = {}
    names = list(cols)
    used = set()
    for nm in names:
        if nm in used:
            continue
        m = re.fullmatch(r"(.+)_0", nm)
        if m:
            base = m.group(1)
            k = 0
            while f"{base}_{k}" in cols and cols[f"{base}_{k}"].dtype == cols[nm].dtype:
                k += 1
            if k >= 2 and base not in cols:
                out[base] = np.stack([cols[f"{base}_{i}"] for i in range(k)], axis=1)
                used.update(f"{base}_{i}" for i in range(k))
                continue
        out[nm] = cols[nm]
    return out


def _colors(cols: dict):
    for names in (("red", "green", "blue"), ("r", "g", "b"), ("diffuse_red", "diffuse_green", "diffuse_blue")):
        if all(n in cols for n in names):
            alpha = {"red": "alpha", "r": "a", "diffuse_red": "diffuse_alpha"}[names[0]]
            names = names + ((alpha,) if alpha in cols else ())
            arrs = [cols.pop(n) for n in names]
            if all(a.dtype == np.uint8 for a in arrs):
                return np.stack(arrs, axis=1)
            if all(a.dtype.kind == "f" for a in arrs):
                return np.stack(arrs, axis=1).astype(np.float32)
            c = np.stack([a.astype(np.float64) / (np.iinfo(a.dtype).max if a.dtype.kind in "iu" else 1.0)
                          for a in arrs], axis=1)
            return c.astype(np.float32)
    return None


@register_reader(".ply")
def read_ply(path, **options) -> PointCloud | TriangleMesh:
    """Read a PLY file, ascii or binary (see the module docstring for which properties are kept).

    Parameters
    ----------
    path : str or Path
        The ``.ply`` file.

    Returns
    -------
    TriangleMesh or PointCloud
        Points (N, 3) float32, optional normals (N, 3), colors (N, 3|4), radii (N,), other vertex
        properties as point attributes; faces (M, 3) when the file has a ``face`` element. Errors name
        the line (ascii) or byte offset (binary).
    """
    path = Path(path)
    with open(path, "rb") as f:
        head = f.read(4096)
    data = read_bytes(path, text=b"\nformat ascii " in head)
    fmt, elements, start, nhl = _parse_header(path, data)
    vert = next((e for e in elements if e.name == "vertex"), None)
    if vert is None:
        raise DatasetError(f"{path}: no 'vertex' element in the header")
    vnames = [p.name for p in vert.props]
    for c in "xyz":
        if c not in vnames:
            raise DatasetError(f"{path}: line {vert.line}: element 'vertex' has no property {c!r}")
    for p in vert.props:
        if p.name in ("x", "y", "z") and p.is_list:
            raise DatasetError(f"{path}: line {p.line}: vertex property {p.name!r} must be a scalar, not a list")
    face = next((e for e in elements if e.name == "face"), None)
    flist = None
    if face is not None:
        flist = next((p for p in face.props if p.name in _FACE_LISTS and p.is_list), None)
        if flist is None:
            raise DatasetError(f"{path}: line {face.line}: element 'face' has no list property "
                               "'vertex_indices' or 'vertex_index'")
        if flist.dtype.kind == "f":
            raise DatasetError(f"{path}: line {flist.line}: face indices must be integers, got {flist.dtype.name}")
    needed = {"vertex"} | ({"face"} if face is not None else set())
    if fmt == "ascii":
        out, where, table = _ascii_elements(path, data, start, elements, nhl, needed)
        def vloc(i):
            return f"line {table.lineno(where['vertex'][i])}: vertex {i}"
        def floc(i):
            return f"line {table.lineno(where['face'][i])}: face {i}"
    else:
        out, offs = _binary_elements(path, data, start, elements, _FORMATS[fmt], needed)
        def vloc(i):
            return f"byte offset {offs['vertex'](i)}: vertex {i}"
        def floc(i):
            return f"byte offset {offs['face'](i)}: face {i}"
    cols = out["vertex"]
    cols = {k: v for k, v in cols.items() if not isinstance(v, tuple)}  # list properties of vertices are dropped
    pos = np.stack([cols.pop("x"), cols.pop("y"), cols.pop("z")], axis=1)
    _finite(path, pos, vloc, "coordinate")
    normals = None
    if all(k in cols for k in ("nx", "ny", "nz")):
        normals = np.stack([cols.pop("nx"), cols.pop("ny"), cols.pop("nz")], axis=1)
        _finite(path, normals, vloc, "normal")
    colors = _colors(cols)
    radii = None
    for rn in ("radius", "scale"):
        if rn in cols and cols[rn].dtype.kind in "fiu":
            radii = cols.pop(rn)
            break
    point_data = _group_components(cols)
    nv = len(pos)
    if face is not None:
        fcols = out["face"]
        idx, cnt = fcols.pop(flist.name)
        fcols = {k: v for k, v in fcols.items() if not isinstance(v, tuple)}
        small = np.flatnonzero(cnt < 3)
        if len(small):
            raise DatasetError(f"{path}: {floc(int(small[0]))}: a face needs at least 3 vertices, has {cnt[small[0]]}")
        idx = idx.astype(np.int64)
        badi = np.flatnonzero((idx < 0) | (idx >= nv))
        if len(badi):
            fi = int(np.searchsorted(np.cumsum(cnt), badi[0], side="right"))
            raise DatasetError(f"{path}: {floc(fi)}: vertex index {idx[badi[0]]} out of range [0, {nv})")
        tris, owner = fan_triangulate(idx, cnt)
        cell_data = {k: v[owner] for k, v in _group_components(fcols).items()}
        if radii is not None:
            point_data["radius"] = radii
        return wrap_dataset(path, TriangleMesh, pos, tris, normals=normals, colors=colors,
                            point_data=point_data, cell_data=cell_data)
    return wrap_dataset(path, PointCloud, pos, normals=normals, radii=radii, colors=colors, point_data=point_data)


def _finite(path, a, loc, what):
    ok = finite32(a)
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0])
        raise DatasetError(f"{path}: {loc(i)}: non-finite {what} (NaN or inf) or beyond the float32 range: "
                           f"{a[i].tolist()}")


def fan_triangulate(idx: np.ndarray, cnt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flat polygon indices ``idx`` with ``cnt`` corners each -> (triangles (T,3), owner polygon (T,)).

    Polygon ``p`` with corners ``c0 .. ck`` becomes the fan ``(c0, ci, ci+1)``; polygons with fewer than
    3 corners give no triangle.

    Parameters
    ----------
    idx : numpy.ndarray
        ``(cnt.sum(),)`` integer vertex indices, the polygons' corners one polygon after the other.
    cnt : numpy.ndarray
        ``(P,)`` integer corner count per polygon.

    Returns
    -------
    triangles : numpy.ndarray
        ``(T, 3)``, ``idx``'s dtype; ``T = sum(max(cnt - 2, 0))``.
    owner : numpy.ndarray
        ``(T,)`` int64 index of the polygon each triangle came from.
    """
    cnt = np.asarray(cnt, np.int64)
    if len(cnt) and np.all(cnt == 3):
        return idx.reshape(-1, 3), np.arange(len(cnt))
    ntri = np.maximum(cnt - 2, 0)
    start = np.cumsum(cnt) - cnt
    owner = np.repeat(np.arange(len(cnt)), ntri)
    k = np.arange(int(ntri.sum())) - np.repeat(np.cumsum(ntri) - ntri, ntri) + 1
    s = start[owner]
    tris = np.stack([idx[s], idx[s + k], idx[s + k + 1]], axis=1)
    return tris, owner


# ----------------------------------------------------------------------------- writer


def _ply_array(path, what: str, name: str, a: np.ndarray) -> np.ndarray:
    """A column in a PLY-storable dtype (bool -> uchar, 64-bit ints -> 32-bit when in range)."""
    if a.dtype == np.bool_:
        return a.astype(np.uint8)
    if a.dtype.kind == "f" and a.dtype.itemsize == 2:
        return a.astype(np.float32)
    if a.dtype.kind in "iu" and a.dtype.itemsize == 8:
        t = np.int32 if a.dtype.kind == "i" else np.uint32
        if a.size and (a.min() < np.iinfo(t).min or a.max() > np.iinfo(t).max):
            raise DatasetError(f"{path}: {what} {name!r}: values exceed the 32-bit range PLY can store")
        return a.astype(t)
    if a.dtype.str[1:] not in _WRITE_TYPES:
        raise DatasetError(f"{path}: {what} {name!r}: dtype {a.dtype} cannot be stored in PLY")
    return a


def _attr_columns(path, what, attrs: dict, taken: set) -> list[tuple[str, np.ndarray]]:
    cols = []
    for k, v in attrs.items():
        if not re.fullmatch(r"[^\s]+", k):
            raise DatasetError(f"{path}: {what} {k!r}: PLY property names cannot contain whitespace")
        names = [k] if v.ndim == 1 else [f"{k}_{i}" for i in range(v.shape[1])]
        for i, nm in enumerate(names):
            if nm in taken:
                raise DatasetError(f"{path}: {what} {k!r}: property name {nm!r} clashes with another property")
            taken.add(nm)
            cols.append((nm, _ply_array(path, what, k, v if v.ndim == 1 else v[:, i])))
    return cols


@register_writer(".ply")
def write_ply(path, ds, ascii: bool = False, byte_order: str = "<", **options) -> None:
    """Write a PointCloud or TriangleMesh (an UnstructuredGrid of triangles as a mesh, one without
    cells as points; other datasets raise). Binary little-endian by default; ``ascii=True`` for text,
    ``byte_order=">"`` for big-endian.

    Parameters
    ----------
    path : str or Path
        The file.
    ds : PointCloud or TriangleMesh
        Also an UnstructuredGrid of triangles only or without cells. Normals, colors, radii and the
        point/cell attributes become vertex/face properties.
    ascii : bool
        Write ``format ascii``.
    byte_order : str
        Binary byte order: ``"<"``/``"little"``, ``">"``/``"big"`` or ``"="`` (the machine's).
    **options
        Options of other writers; ignored.
    """
    path = Path(path)
    ds = points_or_surface(path, ds, "PLY")
    if byte_order not in ("<", ">", "=", "little", "big"):
        raise DatasetError(f"{path}: byte_order must be '<' or '>', got {byte_order!r}")
    order = {"little": "<", "big": ">", "=": "<" if sys.byteorder == "little" else ">"}.get(byte_order, byte_order)
    with atomic_write(path, "wb") as f:
        _write_body(f, path, ds, ascii, order)


def _write_body(f, path, ds, ascii: bool, order: str) -> None:
    pts = ds.points
    vcols = [("x", pts[:, 0]), ("y", pts[:, 1]), ("z", pts[:, 2])]
    normals = getattr(ds, "normals", None)
    colors = getattr(ds, "colors", None)
    radii = getattr(ds, "radii", None)
    if normals is not None:
        vcols += [("nx", normals[:, 0]), ("ny", normals[:, 1]), ("nz", normals[:, 2])]
    if colors is not None:
        vcols += [(n, colors[:, i]) for i, n in enumerate(("red", "green", "blue", "alpha")[:colors.shape[1]])]
    if radii is not None:
        vcols.append(("radius", radii))
    vcols += _attr_columns(path, "point attribute", ds.point_data, {n for n, _ in vcols})
    faces = ds.faces if isinstance(ds, TriangleMesh) else None
    fcols = []
    if faces is not None:
        fcols = _attr_columns(path, "cell attribute", ds.cell_data, {"vertex_indices"})
    fmt = "ascii" if ascii else ("binary_little_endian" if order == "<" else "binary_big_endian")
    head = ["ply", f"format {fmt} 1.0", "comment written by splatview", f"element vertex {len(pts)}"]
    head += [f"property {_WRITE_TYPES[a.dtype.str[1:]]} {n}" for n, a in vcols]
    if faces is not None:
        head += [f"element face {len(faces)}", "property list uchar int vertex_indices"]
        head += [f"property {_WRITE_TYPES[a.dtype.str[1:]]} {n}" for n, a in fcols]
    head.append("end_header")
    f.write(("\n".join(head) + "\n").encode("ascii"))
    if ascii:
        for chunk in format_rows([a for _, a in vcols], [float_fmt(a) for _, a in vcols]):
            f.write(chunk.encode("ascii"))
        if faces is not None and len(faces):
            cols = [faces[:, 0], faces[:, 1], faces[:, 2]] + [a for _, a in fcols]
            for chunk in format_rows(cols, ["%d"] * 3 + [float_fmt(a) for _, a in fcols], prefix="3 "):
                f.write(chunk.encode("ascii"))
        return
    dt = np.dtype([(n, a.dtype.newbyteorder(order)) for n, a in vcols])
    rec = np.empty(len(pts), dt)
    for n, a in vcols:
        rec[n] = a
    f.write(rec.tobytes())
    if faces is not None and len(faces):
        dt = np.dtype([("n", "u1"), ("v", np.dtype("i4").newbyteorder(order), (3,))]
                      + [(n, a.dtype.newbyteorder(order)) for n, a in fcols])
        rec = np.empty(len(faces), dt)
        rec["n"] = 3
        rec["v"] = faces
        for n, a in fcols:
            rec[n] = a
        f.write(rec.tobytes())

"""XYZ / PTS text point clouds, plus the vectorized text-table helpers shared by the ASCII mesh readers.

Columns per line (``.xyz``): ``x y z`` (3), ``x y z nx ny nz`` (6), ``x y z i r g b`` (7),
``x y z nx ny nz r g b`` (9), ``x y z v`` (4, a scalar kept as point attribute ``"value"``).
``.pts`` (Leica): an optional first line holding the point count, then ``x y z`` (3),
``x y z intensity`` (4), ``x y z r g b`` (6) or ``x y z intensity r g b`` (7).
Commas count as separators and ``#`` starts a comment. Colors that are all integers (with a value
above 1) are read as uint8, otherwise as floats in [0, 1].
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.datasets import DatasetError, PointCloud
from ._util import points_or_surface
from . import atomic_write, register_reader, register_writer

# ----------------------------------------------------------------------------- shared text helpers

_SPACE = np.zeros(256, bool)
_SPACE[[9, 10, 11, 12, 13, 32]] = True


def read_bytes(path: Path) -> bytes:
    data = Path(path).read_bytes()
    if not data:
        raise DatasetError(f"{path}: empty file")
    return data


def check_text(path, data: bytes, first_line: int = 1) -> None:
    """Refuse NUL bytes (binary data) in a text file."""
    i = data.find(b"\x00")
    if i >= 0:
        line = first_line + data.count(b"\n", 0, i)
        raise DatasetError(f"{path}: line {line} (byte offset {i}): binary data (NUL byte) in a text file")


def format_rows(columns: list[np.ndarray], fmts: list[str], prefix: str = "", chunk: int = 200_000):
    """Yield text chunks, one line per row: ``prefix`` then the columns formatted with ``fmts``."""
    n = len(columns[0]) if columns else 0
    k = len(columns)
    row = (prefix + " ".join(fmts)).strip(" ") + "\n" if k else prefix.rstrip() + "\n"
    for s in range(0, n, chunk):
        e = min(n, s + chunk)
        flat: list = [None] * ((e - s) * k)
        for j, c in enumerate(columns):
            flat[j::k] = c[s:e].tolist()
        yield (row * (e - s)) % tuple(flat)


def float_fmt(a: np.ndarray) -> str:
    """A printf format that round-trips ``a``'s dtype exactly."""
    if a.dtype.kind == "f":
        return "%.17g" if a.dtype.itemsize > 4 else "%.9g"
    if a.dtype.kind == "b":
        return "%d"
    return "%d"


class TextTable:
    """Whitespace-separated numbers in a byte block, one record per line, parsed with numpy.

    ``ntok[i]`` is the number of tokens on line ``i`` (0-based within the block; the file line number is
    ``first_line + i``); :meth:`values` parses the tokens of a range of lines into float64.
    """

    def __init__(self, path, data: bytes, first_line: int = 1, comment: bytes | None = b"#", commas: bool = False,
                 offset: int = 0):
        self.path = path
        self.first_line = first_line
        self.offset = offset
        check_text(path, data, first_line)
        if commas and b"," in data:
            data = data.replace(b",", b" ")
        u = np.frombuffer(data, np.uint8)
        nl = np.flatnonzero(u == 10)
        self.line_start = np.concatenate([[0], nl + 1])
        self.line_end = np.concatenate([nl, [len(u)]])
        if comment is not None and comment in data:
            u = u.copy()
            h = np.flatnonzero(u == comment[0])
            hl = np.searchsorted(nl, h)
            first = np.concatenate([[True], hl[1:] != hl[:-1]])
            h, hl = h[first], hl[first]
            ln = self.line_end[hl] - h  # blank from each line's first '#' to its end
            tot = int(ln.sum())
            if tot:
                u[np.repeat(h, ln) + (np.arange(tot) - np.repeat(np.cumsum(ln) - ln, ln))] = 32
            data = u.tobytes()
        self.data = data
        self.u = u
        sp = _SPACE[u]
        start = ~sp
        start[1:] &= sp[:-1]
        tok = np.flatnonzero(start)
        self.tok_line = np.searchsorted(nl, tok)
        self.ntok = np.bincount(self.tok_line, minlength=len(self.line_start)).astype(np.int64)
        self.n_lines = len(self.line_start)

    def lineno(self, i) -> int:
        return self.first_line + int(i)

    def nonempty(self) -> np.ndarray:
        return np.flatnonzero(self.ntok > 0)

    def line_text(self, i) -> str:
        s = self.data[self.line_start[i]:self.line_end[i]]
        return s.decode("latin-1").strip()[:60]

    def error(self, i, msg) -> DatasetError:
        return DatasetError(f"{self.path}: line {self.lineno(i)}: {msg}")

    def values(self, l0: int, l1: int) -> np.ndarray:
        """All tokens of lines ``l0 .. l1-1`` as float64 (errors name the offending line)."""
        if l1 <= l0:
            return np.zeros(0)
        a, b = int(self.line_start[l0]), int(self.line_end[l1 - 1])
        want = int(self.ntok[l0:l1].sum())
        seg = self.u[a:b]
        hi = np.flatnonzero(seg >= 128)
        if len(hi):
            i = int(np.searchsorted(self.line_end, a + hi[0]))
            raise self.error(i, f"non-ASCII byte 0x{int(seg[hi[0]]):02x} where a number was expected")
        text = self.data[a:b].decode("ascii")
        try:
            vals = np.fromstring(text, sep=" ") if want else np.zeros(0)
        except ValueError:
            vals = None
        if vals is None or len(vals) != want:
            self._locate_bad(l0, l1)
            raise DatasetError(f"{self.path}: lines {self.lineno(l0)}-{self.lineno(l1 - 1)}: could not parse numbers")
        return vals

    def _locate_bad(self, l0, l1):
        for i in range(l0, l1):
            if not self.ntok[i]:
                continue
            for t in self.data[self.line_start[i]:self.line_end[i]].split():
                try:
                    float(t)
                except ValueError:
                    raise self.error(i, f"not a number: {t.decode('latin-1')[:40]!r}") from None

    def rows(self, lines: np.ndarray, ncols: int, what: str) -> np.ndarray:
        """The tokens of consecutive non-empty ``lines`` as an (n, ncols) array; every line must hold
        exactly ``ncols`` numbers."""
        if len(lines) == 0:
            return np.zeros((0, ncols))
        nt = self.ntok[lines]
        bad = np.flatnonzero(nt != ncols)
        if len(bad):
            i = lines[bad[0]]
            raise self.error(i, f"{what}: expected {ncols} values, found {int(nt[bad[0]])}")
        return self.values(int(lines[0]), int(lines[-1]) + 1).reshape(len(lines), ncols)


def check_finite(path, where: str, a: np.ndarray, lineno_of=None) -> None:
    """Raise naming the first row of ``a`` with NaN or inf (``lineno_of(row)`` gives its line)."""
    if a.size == 0:
        return
    ok = finite32(a)
    if not ok.all():
        r = int(np.flatnonzero(~ok)[0])
        loc = f"line {lineno_of(r)}: " if lineno_of is not None else ""
        raise DatasetError(f"{path}: {loc}{where} {r}: non-finite value (NaN or inf) or beyond the float32 range")


def finite32(a: np.ndarray) -> np.ndarray:
    """Per row: every value finite and representable as float32."""
    a = a.reshape(len(a), -1) if len(a) else a.reshape(0, 1)
    with np.errstate(invalid="ignore"):
        return (np.isfinite(a) & (np.abs(a) <= F32MAX)).all(axis=1)


F32MAX = float(np.finfo(np.float32).max)


def as_int(path, what: str, vals: np.ndarray, where=None) -> np.ndarray:
    """float64 tokens that must be integers -> int64 (``where(i)`` names the i-th value's location)."""
    if vals.size:
        bad = ~np.isfinite(vals) | (vals != np.round(vals)) | (np.abs(vals) > 2**62)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            loc = where(i) if where else f"value {i}"
            raise DatasetError(f"{path}: {loc}: {what}: expected an integer, got {vals[i]!r}")
    return vals.astype(np.int64)


def colors_from_values(c: np.ndarray) -> np.ndarray:
    """Integer-valued colors with a value above 1 -> uint8 (clipped check by the dataset), else float."""
    if c.size and np.all(c == np.round(c)) and c.max() > 1:
        if c.min() < 0 or c.max() > 255:
            raise DatasetError("colors: integer colors must lie in [0, 255]")
        return c.astype(np.uint8)
    return c.astype(np.float32)


def wrap_dataset(path, fn, *args, **kw):
    """Construct a dataset; its validation errors are prefixed with the file name."""
    try:
        return fn(*args, **kw)
    except DatasetError as exc:
        raise DatasetError(f"{path}: {exc}") from None


# ----------------------------------------------------------------------------- XYZ / PTS

_LAYOUT_XYZ = {3: (None, None, None), 4: (None, 3, None), 6: (3, None, None), 7: (None, 3, 4), 9: (3, None, 6)}
_LAYOUT_PTS = {3: (None, None, None), 4: (None, 3, None), 6: (None, None, 3), 7: (None, 3, 4)}


_COLUMN_ALIASES = {"red": "r", "green": "g", "blue": "b", "i": "intensity", "radii": "radius"}


def _header_columns(data: bytes) -> list[str] | None:
    """Column names from a leading ``# x y z ...`` comment (as written by :func:`write_xyz`)."""
    first = data.split(b"\n", 1)[0].strip()
    if not first.startswith(b"#"):
        return None
    try:
        names = first[1:].decode("ascii").replace(",", " ").split()
    except UnicodeDecodeError:
        return None
    known = {"x", "y", "z", "nx", "ny", "nz", "r", "g", "b", "intensity", "radius"}
    out = []
    for n in names:
        low = _COLUMN_ALIASES.get(n.lower(), n.lower())
        out.append(low if low in known else n)
    names = out
    if names[:3] != ["x", "y", "z"] or len(set(names)) != len(names):
        return None
    return names


@register_reader(".xyz", ".pts")
def read_xyz(path, **options) -> PointCloud:
    path = Path(path)
    pts = path.suffix.lower() == ".pts"
    data = read_bytes(path)
    t = TextTable(path, data, commas=True)
    lines = t.nonempty()
    if len(lines) == 0:
        raise DatasetError(f"{path}: no data (only blank lines or comments)")
    names = _header_columns(data)
    count = None
    if t.ntok[lines[0]] == 1:
        v = t.values(int(lines[0]), int(lines[0]) + 1)[0]
        if not (v == np.round(v) and v >= 0):
            raise t.error(lines[0], f"expected a point count, got {t.line_text(lines[0])!r}")
        count = int(v)
        lines = lines[1:]
        if count != len(lines):
            raise t.error(lines[0] if len(lines) else t.n_lines - 1,
                          f"the count line says {count} points but the file has {len(lines)} data lines")
    if len(lines) == 0:
        return PointCloud(np.zeros((0, 3)))
    ncol = int(t.ntok[lines[0]])
    if names is not None:
        if ncol != len(names):
            raise t.error(lines[0], f"the column header names {len(names)} columns, found {ncol} values")
    else:
        layouts = _LAYOUT_PTS if pts else _LAYOUT_XYZ
        if ncol not in layouts:
            raise t.error(lines[0], f"expected {', '.join(map(str, layouts))} columns, found {ncol}")
        ni, ii, ci = layouts[ncol]
        names = ["x", "y", "z"] + ["?"] * (ncol - 3)
        if ni is not None:
            names[ni:ni + 3] = ["nx", "ny", "nz"]
        if ii is not None:
            names[ii] = "intensity" if (pts or ncol == 7) else "value"
        if ci is not None:
            names[ci:ci + 3] = ["r", "g", "b"]
    a = t.rows(lines, ncol, "point")
    check_finite(path, "point", a[:, :3], lambda r: t.lineno(lines[r]))
    col = {n: a[:, i] for i, n in enumerate(names)}
    normals = np.stack([col.pop(k) for k in ("nx", "ny", "nz")], 1) if all(k in col for k in ("nx", "ny", "nz")) else None
    if normals is not None:
        check_finite(path, "normal of point", normals, lambda r: t.lineno(lines[r]))
    colors = None
    if all(k in col for k in "rgb"):
        c = np.stack([col.pop(k) for k in "rgb"], 1)
        try:
            colors = colors_from_values(c)
        except DatasetError as exc:
            raise DatasetError(f"{path}: {exc}") from None
    radii = col.pop("radius", None)
    if radii is not None:
        check_finite(path, "radius of point", radii, lambda r: t.lineno(lines[r]))
    for k in ("x", "y", "z"):
        col.pop(k)
    point_data = {k: v.astype(np.float32) if k in ("intensity", "value") else v for k, v in col.items()}
    return wrap_dataset(path, PointCloud, a[:, :3], normals=normals, radii=radii, colors=colors,
                        point_data=point_data)


@register_writer(".xyz")
def write_xyz(path, ds, **options) -> None:
    """A ``# x y z [nx ny nz] [r g b] [radius] [scalars...]`` header comment naming the columns, then one
    line per point (the vertices of a mesh). Multi-component attributes are not stored; grids and
    UnstructuredGrids with cells are refused (see :func:`~algorithms.io._util.points_or_surface`)."""
    path = Path(path)
    ds = points_or_surface(path, ds, "XYZ", faces=False)
    if ds.n_points == 0:
        raise DatasetError(f"{path}: the dataset is empty (0 points), which XYZ cannot represent so that it "
                           "reads back; write .ply or .vtp")
    pos = ds.points
    names = ["x", "y", "z"]
    cols = [pos[:, 0], pos[:, 1], pos[:, 2]]
    normals = getattr(ds, "normals", None)
    colors = getattr(ds, "colors", None)
    radii = getattr(ds, "radii", None)
    if normals is not None:
        names += ["nx", "ny", "nz"]
        cols += [normals[:, i] for i in range(3)]
    if colors is not None:
        names += ["r", "g", "b"]
        cols += [colors[:, i] for i in range(3)]
    if radii is not None:
        names.append("radius")
        cols.append(radii)
    with atomic_write(path, "w") as f:
        for k, v in ds.point_data.items():
            if v.ndim != 1 or not k.isidentifier() or k in names:
                raise DatasetError(f"{path}: point attribute {k!r} cannot be stored in XYZ "
                                   "(only scalar attributes with identifier names)")
            names.append(k)
            cols.append(v)
        f.write("# " + " ".join(names) + "\n")
        for chunk in format_rows(cols, [float_fmt(c) for c in cols]):
            f.write(chunk)

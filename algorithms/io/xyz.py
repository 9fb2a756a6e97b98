"""XYZ / PTS text point clouds, plus the vectorized text-table helpers shared by the ASCII mesh readers.

Columns per line (``.xyz``): ``x y z`` (3), ``x y z nx ny nz`` (6), ``x y z i r g b`` (7),
``x y z nx ny nz r g b`` (9), ``x y z v`` (4, a scalar kept as point attribute ``"value"``).
``.pts`` (Leica): an optional first line holding the point count, then ``x y z`` (3),
``x y z intensity`` (4), ``x y z r g b`` (6) or ``x y z intensity r g b`` (7).
Commas count as separators and ``#`` starts a comment. Colors that are all integers (with a value
above 1) are read as uint8, otherwise as floats in [0, 1].
"""
from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from ..core.datasets import Dataset, DatasetError, PointCloud
from . import atomic_write, register_reader, register_writer
from ._text import INT, scan
from ._util import points_or_surface

# ----------------------------------------------------------------------------- shared text helpers

_SNIFF = 65536


def read_bytes(path: Path, text: bool = False) -> bytes:
    """The file's bytes.

    Parameters
    ----------
    path : Path
        The file.
    text : bool
        First look for NUL bytes in its first and last 64 KiB, so that a huge binary or sparse file given
        as text is refused before it is read whole.

    Returns
    -------
    bytes
        The whole file (never empty: an empty file raises DatasetError).
    """
    path = Path(path)
    if text:
        size = path.stat().st_size
        with open(path, "rb") as f:
            head = f.read(_SNIFF)
            i = head.find(b"\x00")
            if i >= 0:
                line = 1 + head.count(b"\n", 0, i)
                raise DatasetError(f"{path}: line {line} (byte offset {i}): binary data (NUL byte) in a text file")
            if size > 2 * _SNIFF:
                f.seek(size - _SNIFF)
                j = f.read(_SNIFF).find(b"\x00")
                if j >= 0:
                    raise DatasetError(f"{path}: byte offset {size - _SNIFF + j}: binary data (NUL byte) in a "
                                       "text file")
    data = path.read_bytes()
    if not data:
        raise DatasetError(f"{path}: empty file")
    return data


def check_text(path, data: bytes, first_line: int = 1) -> None:
    """Refuse NUL bytes (binary data) in a text file.

    Parameters
    ----------
    path : str or Path
        The file; it prefixes the error message.
    data : bytes
        The text.
    first_line : int
        The file line number of ``data``'s first line, for the error message.

    Raises
    ------
    DatasetError
        Naming the line and byte offset of the first NUL byte.
    """
    i = data.find(b"\x00")
    if i >= 0:
        line = first_line + data.count(b"\n", 0, i)
        raise DatasetError(f"{path}: line {line} (byte offset {i}): binary data (NUL byte) in a text file")


def format_rows(columns: list[np.ndarray], fmts: list[str], prefix: str = "",
                chunk: int = 200_000) -> Iterator[str]:
    """Yield text chunks, one line per row: ``prefix`` then the columns formatted with ``fmts``.

    Parameters
    ----------
    columns : list of numpy.ndarray
        Each ``(N,)``, any numeric dtype; all of the same length.
    fmts : list of str
        One printf format per column (see :func:`float_fmt`).
    prefix : str
        Text starting every line (e.g. ``"v "``).
    chunk : int
        Rows per yielded chunk.

    Returns
    -------
    iterator of str
        Chunks of at most ``chunk`` newline-terminated lines.
    """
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
    """A printf format that round-trips ``a``'s dtype exactly.

    Parameters
    ----------
    a : numpy.ndarray
        Any shape.

    Returns
    -------
    str
        ``"%.17g"`` for float64, ``"%.9g"`` for float32 and narrower, ``"%d"`` otherwise.
    """
    if a.dtype.kind == "f":
        return "%.17g" if a.dtype.itemsize > 4 else "%.9g"
    if a.dtype.kind == "b":
        return "%d"
    return "%d"


class TextTable:
    """Whitespace-separated numbers in a byte block, one record per line, converted in one pass
    (:func:`~splatview.algorithms.io._text.scan`).

    ``ntok[i]`` is the number of tokens on line ``i`` (0-based within the block; the file line number is
    ``first_line + i``); :meth:`values` gives the tokens of a range of lines as float64 and
    :meth:`int_syntax` tells which of them are written as integers.
    """

    def __init__(self, path, data: bytes, first_line: int = 1, comment: bytes | None = b"#", commas: bool = False,
                 offset: int = 0):
        self.path = path
        self.first_line = first_line
        self.offset = offset
        self.data = data
        self.comment = comment
        self.commas = commas
        self.ntok, self.vals, self.flags, self.nbad, nul = scan(data, comment, commas)
        if nul >= 0:
            line = first_line + data.count(b"\n", 0, nul)
            raise DatasetError(f"{path}: line {line} (byte offset {nul}): binary data (NUL byte) in a text file")
        self.tok_off = np.zeros(len(self.ntok) + 1, np.int64)
        np.cumsum(self.ntok, out=self.tok_off[1:])
        self.n_lines = len(self.ntok)
        self._starts = None

    def lineno(self, i) -> int:
        """The file line number of block line ``i``.

        Parameters
        ----------
        i : int
            0-based line within the block.

        Returns
        -------
        int
            ``first_line + i``.
        """
        return self.first_line + int(i)

    def nonempty(self) -> np.ndarray:
        """The lines holding at least one token.

        Returns
        -------
        numpy.ndarray
            ``(L,)`` int64 block line indices, ascending.
        """
        return np.flatnonzero(self.ntok > 0)

    def _line_bytes(self, i) -> bytes:
        i = int(i)
        if i < 64:                     # header lines: no index of the whole text needed
            a = 0
            for _ in range(i):
                a = self.data.find(b"\n", a) + 1
                if a == 0:
                    return b""
            b = self.data.find(b"\n", a)
            return self.data[a:b if b >= 0 else len(self.data)]
        if self._starts is None:
            nl = np.flatnonzero(np.frombuffer(self.data, np.uint8) == 10)
            self._starts = np.concatenate([[0], nl + 1, [len(self.data) + 1]])
        return self.data[self._starts[i]:self._starts[i + 1] - 1]

    def line_tokens(self, i) -> list[bytes]:
        """The tokens of line ``i`` as bytes (comment removed, commas as separators when so configured).

        Parameters
        ----------
        i : int
            0-based line within the block.

        Returns
        -------
        list of bytes
            The tokens.
        """
        s = self._line_bytes(i)
        if self.comment:
            s = s.split(self.comment, 1)[0]
        if self.commas:
            s = s.replace(b",", b" ")
        return s.split()

    def line_text(self, i) -> str:
        """Line ``i`` for an error message.

        Parameters
        ----------
        i : int
            0-based line within the block.

        Returns
        -------
        str
            Its first 60 characters after stripping, decoded as latin-1.
        """
        return self._line_bytes(i).decode("latin-1").strip()[:60]

    def error(self, i, msg) -> DatasetError:
        """The error naming the file and line ``i``.

        Parameters
        ----------
        i : int
            0-based line within the block.
        msg : str
            What is wrong.

        Returns
        -------
        DatasetError
            ``"<path>: line <n>: <msg>"``, for the caller to raise.
        """
        return DatasetError(f"{self.path}: line {self.lineno(i)}: {msg}")

    def token_line(self, k: int) -> tuple[int, int]:
        """(line, position on that line) of token ``k`` (counted over the whole block).

        Parameters
        ----------
        k : int
            Token index over the whole block.

        Returns
        -------
        tuple of (int, int)
            0-based block line and 0-based token position on it.
        """
        line = int(np.searchsorted(self.tok_off, k, side="right")) - 1
        return line, int(k - self.tok_off[line])

    def token_text(self, k: int) -> str:
        """Token ``k`` as text for an error message.

        Parameters
        ----------
        k : int
            Token index over the whole block.

        Returns
        -------
        str
            Its first 40 characters (latin-1), ``"?"`` when it cannot be found on its line.
        """
        line, j = self.token_line(k)
        toks = self.line_tokens(line)
        return toks[j].decode("latin-1")[:40] if j < len(toks) else "?"

    def _bad_token(self, k: int) -> DatasetError:
        line, j = self.token_line(k)
        toks = self.line_tokens(line)
        tok = toks[j] if j < len(toks) else b"?"
        hi = next((b for b in tok if b >= 128), None)
        if hi is not None:
            return self.error(line, f"non-ASCII byte 0x{hi:02x} where a number was expected")
        return self.error(line, f"not a number: {tok.decode('latin-1')[:40]!r}")

    def values(self, l0: int, l1: int) -> np.ndarray:
        """All tokens of lines ``l0 .. l1-1`` as float64 (errors name the offending line).

        Parameters
        ----------
        l0, l1 : int
            Block line range, ``l1`` exclusive.

        Returns
        -------
        numpy.ndarray
            ``(K,)`` float64, ``K`` the number of tokens on those lines (a view into the scanned values).

        Raises
        ------
        DatasetError
            For the first token that is not a number.
        """
        if l1 <= l0:
            return np.zeros(0)
        a, b = int(self.tok_off[l0]), int(self.tok_off[l1])
        if self.nbad:
            bad = np.flatnonzero((self.flags[a:b] & 3) != 0)
            if len(bad):
                raise self._bad_token(a + int(bad[0]))
        return self.vals[a:b]

    def int_syntax(self, l0: int, l1: int) -> np.ndarray:
        """For the tokens of lines ``l0 .. l1-1`` (as :meth:`values` gives them): written as an integer.

        Parameters
        ----------
        l0, l1 : int
            Block line range, ``l1`` exclusive.

        Returns
        -------
        numpy.ndarray
            ``(K,)`` bool, aligned with :meth:`values`.
        """
        if l1 <= l0:
            return np.zeros(0, bool)
        return (self.flags[int(self.tok_off[l0]):int(self.tok_off[l1])] & INT) != 0

    def check_ints(self, l0: int, idx, what: str, l1: int | None = None) -> None:
        """Refuse tokens ``idx`` (indices into :meth:`values` of lines from ``l0``) not written as integers
        (``1e2``, ``3.0``, ``+3``), naming the line. ``idx`` may be a slice of the tokens of lines ``l0 .. l1-1``.

        Parameters
        ----------
        l0 : int
            First block line; token indices count from its first token.
        idx : numpy.ndarray or slice
            ``(M,)`` integer token indices, or a slice.
        what : str
            What the tokens are, for the error message.
        l1 : int, optional
            End of the line range (exclusive); None: to the end of the block.

        Raises
        ------
        DatasetError
            Naming the line and the first token not written as an integer.
        """
        base = int(self.tok_off[l0])
        sub = self.flags[base:] if l1 is None else self.flags[base:int(self.tok_off[l1])]
        ok = (sub[idx] & INT) != 0
        if ok.size and not ok.all():
            pos = np.arange(len(sub))[idx] if isinstance(idx, slice) else idx
            k = base + int(pos[int(np.flatnonzero(~ok)[0])])
            line, _ = self.token_line(k)
            raise self.error(line, f"{what}: {self.token_text(k)!r} is not an integer")

    def rows(self, lines: np.ndarray, ncols: int, what: str) -> np.ndarray:
        """The tokens of consecutive non-empty ``lines`` as an (n, ncols) array; every line must hold
        exactly ``ncols`` numbers.

        Parameters
        ----------
        lines : numpy.ndarray
            ``(n,)`` integer block line indices, consecutive apart from empty lines between them.
        ncols : int
            Numbers per line.
        what : str
            What the rows are, for the error message.

        Returns
        -------
        numpy.ndarray
            ``(n, ncols)`` float64.

        Raises
        ------
        DatasetError
            Naming the first line with another number of values, or a token that is not a number.
        """
        if len(lines) == 0:
            return np.zeros((0, ncols))
        nt = self.ntok[lines]
        bad = np.flatnonzero(nt != ncols)
        if len(bad):
            i = lines[bad[0]]
            raise self.error(i, f"{what}: expected {ncols} values, found {int(nt[bad[0]])}")
        return self.values(int(lines[0]), int(lines[-1]) + 1).reshape(len(lines), ncols)


def check_finite(path, where: str, a: np.ndarray, lineno_of=None) -> None:
    """Raise naming the first row of ``a`` with NaN or inf (``lineno_of(row)`` gives its line).

    Values beyond the float32 range count as non-finite too.

    Parameters
    ----------
    path : str or Path
        The file; it prefixes the error message.
    where : str
        What a row is (``"vertex"``), for the message.
    a : numpy.ndarray
        ``(N, ...)`` numbers.
    lineno_of : callable, optional
        Row index -> file line number.

    Raises
    ------
    DatasetError
        Naming the row (and its line).
    """
    if a.size == 0 or all_finite32(a):
        return
    ok = finite32(a)
    if not ok.all():
        r = int(np.flatnonzero(~ok)[0])
        loc = f"line {lineno_of(r)}: " if lineno_of is not None else ""
        raise DatasetError(f"{path}: {loc}{where} {r}: non-finite value (NaN or inf) or beyond the float32 range")


def all_finite32(a: np.ndarray) -> bool:
    """Whether every value of ``a`` is finite and representable as float32.

    Parameters
    ----------
    a : ndarray, any shape
        Numbers.

    Returns
    -------
    bool
        Two reductions and no temporary array: NaN propagates through max and min and fails the comparison.
    """
    if a.size == 0:
        return True
    with np.errstate(invalid="ignore"):
        return bool(a.max() <= F32MAX and a.min() >= -F32MAX)


def finite32(a: np.ndarray) -> np.ndarray:
    """Per row: every value finite and representable as float32.

    Parameters
    ----------
    a : ndarray, (N, ...)
        Rows of numbers.

    Returns
    -------
    ndarray, (N,) bool
    """
    a = a.reshape(len(a), -1) if len(a) else a.reshape(0, 1)
    if all_finite32(a):
        return np.ones(len(a), bool)
    with np.errstate(invalid="ignore"):
        return (np.abs(a) <= F32MAX).all(axis=1)      # False for NaN and inf too


F32MAX = float(np.finfo(np.float32).max)


def as_int(path, what: str, vals: np.ndarray, where=None) -> np.ndarray:
    """float64 tokens that must be integers -> int64 (``where(i)`` names the i-th value's location).

    Parameters
    ----------
    path : str or Path
        The file; it prefixes the error message.
    what : str
        What the values are, for the message.
    vals : numpy.ndarray
        Any shape, float64.
    where : callable, optional
        Value index -> location text (``"line 7"``); default ``"value <i>"``.

    Returns
    -------
    numpy.ndarray
        ``vals.shape`` int64.

    Raises
    ------
    DatasetError
        For a non-finite or fractional value, or one beyond 2**62.
    """
    if vals.size:
        bad = ~np.isfinite(vals) | (vals != np.round(vals)) | (np.abs(vals) > 2**62)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            loc = where(i) if where else f"value {i}"
            raise DatasetError(f"{path}: {loc}: {what}: expected an integer, got {vals[i]!r}")
    return vals.astype(np.int64)


def colors_from_values(c: np.ndarray) -> np.ndarray:
    """Integer-valued colors with a value above 1 -> uint8 (clipped check by the dataset), else float.

    Parameters
    ----------
    c : numpy.ndarray
        ``(N, 3)`` or ``(N, 4)`` color values as read.

    Returns
    -------
    numpy.ndarray
        ``c.shape``: uint8 when every value is an integer and one exceeds 1, else float32.

    Raises
    ------
    DatasetError
        For integer colors outside [0, 255].
    """
    if c.size and np.all(c == np.round(c)) and c.max() > 1:
        if c.min() < 0 or c.max() > 255:
            raise DatasetError("colors: integer colors must lie in [0, 255]")
        return c.astype(np.uint8)
    return c.astype(np.float32)


def wrap_dataset(path, fn: Callable[..., Dataset], *args, **kw) -> Dataset:
    """Construct a dataset; its validation errors are prefixed with the file name.

    Parameters
    ----------
    path : str or Path
        The file; it prefixes the error message.
    fn : callable
        A dataset class or constructor.
    *args, **kw
        Its arguments.

    Returns
    -------
    Dataset
        ``fn(*args, **kw)``.
    """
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
    end = data.find(b"\n")
    first = data[:end if end >= 0 else len(data)].strip()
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


def _columns(a: np.ndarray, names: list[str], col: dict, keys) -> np.ndarray:
    """Columns ``keys`` of the row table ``a`` as one (N, len(keys)) array, removed from ``col``: a slice
    (no copy) when they are adjacent and in order, as in every layout of the module docstring.

    Parameters
    ----------
    a : (N, C) float64 array
        The rows.
    names : list of str
        The C column names.
    col : dict
        Column name -> (N,) view of ``a``; the keys taken are removed.
    keys : iterable of str
        The columns wanted, in order.

    Returns
    -------
    (N, len(keys)) float64 array
    """
    keys = list(keys)
    idx = [names.index(k) for k in keys]
    for k in keys:
        col.pop(k)
    if idx == list(range(idx[0], idx[0] + len(idx))):
        return a[:, idx[0]:idx[0] + len(idx)]
    return a[:, idx]


@register_reader(".xyz", ".pts")
def read_xyz(path, **options) -> PointCloud:
    """Read an XYZ or PTS text point cloud (column layouts in the module docstring).

    Parameters
    ----------
    path : str or Path
        The ``.xyz`` or ``.pts`` file.

    Returns
    -------
    PointCloud
        Points (N, 3) float32 with optional normals (N, 3), colors (N, 3), radii (N,) and scalar
        attributes (N,). Malformed rows raise DatasetError naming the line.
    """
    path = Path(path)
    pts = path.suffix.lower() == ".pts"
    data = read_bytes(path, text=True)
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
    nxyz = ("nx", "ny", "nz")
    normals = _columns(a, names, col, nxyz) if all(k in col for k in nxyz) else None
    if normals is not None:
        check_finite(path, "normal of point", normals, lambda r: t.lineno(lines[r]))
    colors = None
    if all(k in col for k in "rgb"):
        c = _columns(a, names, col, "rgb")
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
    UnstructuredGrids with cells are refused (see :func:`~algorithms.io._util.points_or_surface`).

    Parameters
    ----------
    path : str or Path
        The file.
    ds : PointCloud or TriangleMesh
        Or an UnstructuredGrid without cells; at least one point.
    **options
        Options of other writers; ignored.
    """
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

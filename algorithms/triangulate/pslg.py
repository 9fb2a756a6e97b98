"""Planar straight-line graphs (PSLG): the domains of quality triangulation, read from Triangle's ``.poly``
format or from a PLY file with ``vertex`` and ``edge`` elements, written as ``.poly``, or taken from a
dataset (line cells become segments).

``.poly`` (Triangle's format; ``#`` starts a comment, blank lines are skipped, numbering starts at 0 or
1 as the first node says)::

    <#vertices> <dimension 2> <#attributes> <#boundary markers 0|1>
    <vertex #> <x> <y> [attributes] [marker]          (one line per vertex)
    <#segments> <#boundary markers 0|1>
    <segment #> <endpoint> <endpoint> [marker]         (one line per segment)
    <#holes>
    <hole #> <x> <y>                                   (one line per hole)
    [<#regions>
    <region #> <x> <y> <attribute> <max area>]         (optional)

A ``.poly`` with zero vertices refers to a ``.node`` file of the same name, which is read for the
vertices.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from splatview.algorithms.core.datasets import CellType, Dataset, DatasetError, UnstructuredGrid
from splatview.algorithms.io import atomic_write
from splatview.algorithms.io.ply import _FORMATS, _ascii_elements, _binary_elements, _parse_header
from splatview.algorithms.io.xyz import read_bytes

__all__ = ["PSLG", "read_pslg", "write_poly", "pslg_from_dataset"]


def _f64(a, shape1: int) -> np.ndarray:
    v = np.asarray(a, dtype=np.float64).reshape(-1, shape1) if a is not None else np.zeros((0, shape1))
    return np.ascontiguousarray(v)


@dataclass(frozen=True)
class PSLG:
    """A planar straight-line graph.

    Attributes
    ----------
    vertices : ndarray, shape (N, 2) float64
    segments : ndarray, shape (S, 2) int64
        Vertex index pairs.
    holes : ndarray, shape (H, 2) float64
        A point inside each hole.
    regions : ndarray, shape (R, 4) float64
        ``x, y, attribute, max_area`` (``max_area <= 0``: no area bound).
    vertex_markers : ndarray, shape (N,) int64
        Boundary markers of the vertices (0 when the source had none).
    segment_markers : ndarray, shape (S,) int64
        Boundary markers of the segments (0 when the source had none).
    """

    vertices: np.ndarray
    segments: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    holes: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    regions: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    vertex_markers: np.ndarray | None = None
    segment_markers: np.ndarray | None = None

    def __post_init__(self):
        v = _f64(self.vertices, 2)
        s = np.asarray(self.segments if self.segments is not None else np.zeros((0, 2)), dtype=np.int64)
        s = s.reshape(-1, 2)
        r = np.asarray(self.regions if self.regions is not None else np.zeros((0, 4)), dtype=np.float64)
        if r.size and r.ndim == 2 and r.shape[1] == 3:
            r = np.c_[r, np.zeros(len(r))]
        r = r.reshape(-1, 4)
        vm = np.zeros(len(v), np.int64) if self.vertex_markers is None else \
            np.asarray(self.vertex_markers, np.int64).reshape(-1)
        sm = np.zeros(len(s), np.int64) if self.segment_markers is None else \
            np.asarray(self.segment_markers, np.int64).reshape(-1)
        if len(vm) != len(v) or len(sm) != len(s):
            raise DatasetError("PSLG: one marker per vertex and per segment expected")
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "segments", s)
        object.__setattr__(self, "holes", _f64(self.holes, 2))
        object.__setattr__(self, "regions", r)
        object.__setattr__(self, "vertex_markers", vm)
        object.__setattr__(self, "segment_markers", sm)
        for a in (self.vertices, self.segments, self.holes, self.regions, self.vertex_markers,
                  self.segment_markers):
            a.flags.writeable = False


# ----------------------------------------------------------------------------- .poly


class _Lines:
    """The data lines of a text file: (line number, tokens), comments and blank lines dropped."""

    def __init__(self, path: Path, text: str):
        self.path = path
        self.rows: list[tuple[int, list[str]]] = []
        for i, raw in enumerate(text.splitlines(), start=1):
            tok = raw.split("#", 1)[0].split()
            if tok:
                self.rows.append((i, tok))
        self.k = 0

    def next(self, what: str) -> tuple[int, list[str]]:
        if self.k >= len(self.rows):
            last = self.rows[-1][0] if self.rows else 0
            raise DatasetError(f"{self.path}: line {last + 1}: unexpected end of file (expected {what})")
        row = self.rows[self.k]
        self.k += 1
        return row

    def done(self) -> bool:
        return self.k >= len(self.rows)

    def error(self, line: int, msg: str) -> DatasetError:
        return DatasetError(f"{self.path}: line {line}: {msg}")

    def ints(self, line: int, tok: list[str], what: str) -> list[int]:
        try:
            return [int(t) for t in tok]
        except ValueError:
            raise self.error(line, f"{what}: expected integers, got {' '.join(tok)!r}") from None

    def floats(self, line: int, tok: list[str], what: str) -> list[float]:
        try:
            v = [float(t) for t in tok]
        except ValueError:
            raise self.error(line, f"{what}: expected numbers, got {' '.join(tok)!r}") from None
        if not all(np.isfinite(v)):
            raise self.error(line, f"{what}: non-finite value (NaN or inf)")
        return v


def _count(lines: _Lines, line: int, tok: str, what: str) -> int:
    n = lines.ints(line, [tok], what)[0]
    if n < 0:
        raise lines.error(line, f"{what}: negative count {n}")
    if n > 4 * len(lines.rows) + 16:
        raise lines.error(line, f"{what}: count {n} exceeds what the file can hold")
    return n


def _read_nodes(lines: _Lines, header_line: int, head: list[str]):
    """The vertex section after its header tokens: (vertices (N, 2), markers (N,), first index)."""
    if len(head) < 1:
        raise lines.error(header_line, "vertex header: expected '<#vertices> 2 <#attributes> <#markers>'")
    n = _count(lines, header_line, head[0], "number of vertices")
    dim = lines.ints(header_line, head[1:2], "dimension")[0] if len(head) > 1 else 2
    if dim != 2:
        raise lines.error(header_line, f"dimension must be 2, got {dim}")
    nattr = _count(lines, header_line, head[2], "number of attributes") if len(head) > 2 else 0
    nmark = lines.ints(header_line, head[3:4], "number of boundary markers")[0] if len(head) > 3 else 0
    if nmark not in (0, 1):
        raise lines.error(header_line, f"number of boundary markers must be 0 or 1, got {nmark}")
    v = np.zeros((n, 2))
    mk = np.zeros(n, np.int64)
    ids = np.zeros(n, np.int64)
    for i in range(n):
        ln, tok = lines.next(f"vertex {i}")
        want = 3 + nattr + nmark
        if len(tok) != want:
            raise lines.error(ln, f"vertex {i}: expected {want} values (number, x, y, {nattr} attributes, "
                                  f"{nmark} marker), found {len(tok)}")
        ids[i] = lines.ints(ln, tok[:1], f"vertex {i} number")[0]
        v[i] = lines.floats(ln, tok[1:3], f"vertex {i} coordinates")
        lines.floats(ln, tok[3:3 + nattr], f"vertex {i} attributes")
        if nmark:
            mk[i] = lines.ints(ln, tok[3 + nattr:], f"vertex {i} marker")[0]
    base = int(ids[0]) if n else 0
    if n and (base not in (0, 1) or not np.array_equal(ids, np.arange(base, base + n))):
        bad = int(np.flatnonzero(ids != np.arange(base, base + n))[0]) if base in (0, 1) else 0
        raise DatasetError(f"{lines.path}: vertex {bad}: vertices must be numbered consecutively from 0 or 1, "
                           f"got {ids[bad]}")
    return v, mk, base


def read_pslg(path) -> PSLG:
    """Read a PSLG from Triangle's ``.poly`` (or ``.node``) format or from a PLY file with an ``edge`` element.

    Parameters
    ----------
    path : str or Path
        ``.poly`` / ``.node``, or ``.ply`` with elements ``vertex`` (``x``, ``y``) and optionally ``edge``
        (``vertex1``, ``vertex2``).

    Returns
    -------
    PSLG
        Vertices, segments (0-based), holes, regions and markers.

    Raises
    ------
    DatasetError
        A malformed file, naming the file and the line.
    """
    path = Path(path)
    if path.suffix.lower() == ".ply":
        return _read_ply_pslg(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise DatasetError(f"{path}: no such file") from None
    except UnicodeDecodeError as exc:
        raise DatasetError(f"{path}: not a text file (byte {exc.start} is not UTF-8)") from None
    except OSError as exc:
        raise DatasetError(f"{path}: cannot read ({exc.strerror or exc})") from None
    lines = _Lines(path, text)
    ln, head = lines.next("the vertex header")
    if path.suffix.lower() == ".node":
        v, vm, base = _read_nodes(lines, ln, head)
        return PSLG(v, vertex_markers=vm)
    n = _count(lines, ln, head[0], "number of vertices")
    if n == 0:
        node = path.with_suffix(".node")
        if not node.exists():
            raise lines.error(ln, f"zero vertices here and no {node.name} beside the file")
        nl = _Lines(node, node.read_text())
        nln, nhead = nl.next("the vertex header")
        v, vm, base = _read_nodes(nl, nln, nhead)
    else:
        v, vm, base = _read_nodes(lines, ln, head)
    segs = np.zeros((0, 2), np.int64)
    sm = np.zeros(0, np.int64)
    holes = np.zeros((0, 2))
    regions = np.zeros((0, 4))
    if not lines.done():
        ln, head = lines.next("the segment header")
        ns = _count(lines, ln, head[0], "number of segments")
        nmark = lines.ints(ln, head[1:2], "number of boundary markers")[0] if len(head) > 1 else 0
        if nmark not in (0, 1):
            raise lines.error(ln, f"number of boundary markers must be 0 or 1, got {nmark}")
        segs = np.zeros((ns, 2), np.int64)
        sm = np.zeros(ns, np.int64)
        for i in range(ns):
            ln, tok = lines.next(f"segment {i}")
            if len(tok) not in (3, 4) or (len(tok) == 3 and nmark):
                raise lines.error(ln, f"segment {i}: expected number, two end points{' and a marker' * nmark}, "
                                      f"found {len(tok)} values")
            vals = lines.ints(ln, tok, f"segment {i}")
            a, b = vals[1] - base, vals[2] - base
            for e in (a, b):
                if not 0 <= e < len(v):
                    raise lines.error(ln, f"segment {i}: end point {e + base} is not a vertex "
                                          f"(numbered {base}..{len(v) - 1 + base})")
            segs[i] = (a, b)
            if len(vals) == 4:
                sm[i] = vals[3]
    if not lines.done():
        ln, head = lines.next("the hole header")
        nh = _count(lines, ln, head[0], "number of holes")
        holes = np.zeros((nh, 2))
        for i in range(nh):
            ln, tok = lines.next(f"hole {i}")
            if len(tok) != 3:
                raise lines.error(ln, f"hole {i}: expected number, x, y; found {len(tok)} values")
            holes[i] = lines.floats(ln, tok[1:], f"hole {i}")
    if not lines.done():
        ln, head = lines.next("the region header")
        nr = _count(lines, ln, head[0], "number of regions")
        regions = np.zeros((nr, 4))
        for i in range(nr):
            ln, tok = lines.next(f"region {i}")
            if len(tok) not in (4, 5):
                raise lines.error(ln, f"region {i}: expected number, x, y, attribute[, max area]; found {len(tok)} "
                                      "values")
            vals = lines.floats(ln, tok[1:], f"region {i}")
            regions[i, :len(vals)] = vals
    if not lines.done():
        ln, _tok = lines.next("")
        raise lines.error(ln, "unexpected data after the last section")
    return PSLG(v, segs, holes, regions, vertex_markers=vm, segment_markers=sm)


def _fmt(x: float) -> str:
    return repr(float(x))


def write_poly(path, pslg: PSLG) -> None:
    """Write a PSLG as Triangle's ``.poly`` (0-based numbering, markers kept), atomically.

    Parameters
    ----------
    path : str or Path
        Target file.
    pslg : PSLG
        What to write.

    Returns
    -------
    None
    """
    if not isinstance(pslg, PSLG):
        raise DatasetError(f"write_poly: expected a PSLG, got {type(pslg).__name__}")
    out = [f"{len(pslg.vertices)} 2 0 1"]
    out += [f"{i} {_fmt(x)} {_fmt(y)} {m}" for i, ((x, y), m) in enumerate(zip(pslg.vertices, pslg.vertex_markers))]
    out.append(f"{len(pslg.segments)} 1")
    out += [f"{i} {a} {b} {m}" for i, ((a, b), m) in enumerate(zip(pslg.segments, pslg.segment_markers))]
    out.append(f"{len(pslg.holes)}")
    out += [f"{i} {_fmt(x)} {_fmt(y)}" for i, (x, y) in enumerate(pslg.holes)]
    if len(pslg.regions):
        out.append(f"{len(pslg.regions)}")
        out += [f"{i} {' '.join(_fmt(c) for c in r)}" for i, r in enumerate(pslg.regions)]
    with atomic_write(Path(path), "w") as f:
        f.write("\n".join(out) + "\n")


# ----------------------------------------------------------------------------- PLY with edges


def _read_ply_pslg(path: Path) -> PSLG:
    with open(path, "rb") as f:
        head = f.read(4096)
    data = read_bytes(path, text=b"\nformat ascii " in head)
    fmt, elements, start, nhl = _parse_header(path, data)
    names = {e.name: e for e in elements}
    if "vertex" not in names:
        raise DatasetError(f"{path}: no 'vertex' element in the header")
    vert = names["vertex"]
    for c in "xy":
        if c not in [p.name for p in vert.props if not p.is_list]:
            raise DatasetError(f"{path}: line {vert.line}: element 'vertex' has no scalar property {c!r}")
    needed = {"vertex"}
    edge = names.get("edge")
    if edge is not None:
        en = [p.name for p in edge.props if not p.is_list]
        for c in ("vertex1", "vertex2"):
            if c not in en:
                raise DatasetError(f"{path}: line {edge.line}: element 'edge' has no scalar property {c!r}")
        needed.add("edge")
    if fmt == "ascii":
        out, _where, _t = _ascii_elements(path, data, start, elements, nhl, needed)
    else:
        out, _offs = _binary_elements(path, data, start, elements, _FORMATS[fmt], needed)
    v = np.c_[out["vertex"]["x"].astype(np.float64), out["vertex"]["y"].astype(np.float64)]
    bad = np.flatnonzero(~np.isfinite(v).all(axis=1))
    if len(bad):
        raise DatasetError(f"{path}: vertex {bad[0]}: non-finite coordinate (NaN or inf)")
    segs = np.zeros((0, 2), np.int64)
    if edge is not None:
        a, b = out["edge"]["vertex1"], out["edge"]["vertex2"]
        if a.dtype.kind == "f" or b.dtype.kind == "f":
            raise DatasetError(f"{path}: line {edge.line}: edge vertex indices must be integers")
        segs = np.c_[a.astype(np.int64), b.astype(np.int64)]
        badi = np.flatnonzero(((segs < 0) | (segs >= len(v))).any(axis=1))
        if len(badi):
            raise DatasetError(f"{path}: edge {badi[0]}: vertex index out of range [0, {len(v)})")
    return PSLG(v, segs)


# ----------------------------------------------------------------------------- datasets


def pslg_from_dataset(ds: Dataset) -> PSLG:
    """A PSLG from a dataset: its points' x, y as vertices, its line cells (UnstructuredGrid) as segments.

    Parameters
    ----------
    ds : Dataset
        Any dataset with points; line cells of an UnstructuredGrid become segments, other cells are ignored.

    Returns
    -------
    PSLG
        No holes and no regions.
    """
    if not isinstance(ds, Dataset):
        raise DatasetError(f"pslg_from_dataset: expected a Dataset, got {type(ds).__name__}")
    pts = np.asarray(ds.points, np.float64)
    segs = np.zeros((0, 2), np.int64)
    if isinstance(ds, UnstructuredGrid) and len(ds.cell_types):
        sel = np.flatnonzero(ds.cell_types == CellType.LINE)
        if len(sel):
            off = np.asarray(ds.offsets)[sel]
            conn = np.asarray(ds.connectivity)
            segs = np.c_[conn[off], conn[off + 1]].astype(np.int64)
    return PSLG(pts[:, :2], segs)

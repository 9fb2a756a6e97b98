"""Geomview OFF, with the ``[ST][C][N]OFF`` header variants (normals, vertex colors, texture coordinates)
and ``#`` comments anywhere. Vertex lines are ``x y z [nx ny nz] [r g b [a]] [s t]``; face lines
``n i1 .. in [color]`` (polygons fan-triangulated, face colors ignored). Without faces: a PointCloud.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..core.datasets import DatasetError, PointCloud, TriangleMesh
from . import atomic_write, register_reader, register_writer
from ._util import points_or_surface
from .ply import fan_triangulate
from .xyz import TextTable, as_int, check_finite, colors_from_values, float_fmt, format_rows, read_bytes, wrap_dataset

_HEAD = re.compile(r"(ST)?(C)?(N)?(4)?(n)?OFF")


@register_reader(".off")
def read_off(path, **options) -> PointCloud | TriangleMesh:
    """Read a Geomview OFF file (``[ST][C][N]OFF`` variants).

    Parameters
    ----------
    path : str or Path
        The ``.off`` file.

    Returns
    -------
    TriangleMesh or PointCloud
        Vertices (N, 3) float32 with optional normals (N, 3) and colors (N, 3|4); faces (M, 3), polygons
        fan-triangulated. Counts and indices must be written as integers; errors name the line.
    """
    path = Path(path)
    data = read_bytes(path, text=True)
    t = TextTable(path, data, comment=b"#")
    lines = list(t.nonempty())
    if not lines:
        raise DatasetError(f"{path}: no data (only blank lines or comments)")
    h = int(lines[0])
    htoks = t.line_tokens(h)
    try:
        key = htoks[0].decode("ascii")
    except UnicodeDecodeError:
        key = "?"
    m = _HEAD.fullmatch(key)
    if m is None:
        raise t.error(h, f"not an OFF file: expected an 'OFF' header (or COFF, NOFF, CNOFF, STOFF), got "
                         f"{t.line_text(h)!r}")
    st, col, nrm, four, ndim = m.groups()
    if four or ndim:
        raise t.error(h, f"{key}: only 3-D OFF files are supported")
    if len(htoks) > 1 and htoks[1].upper() == b"BINARY":
        raise t.error(h, "binary OFF is not supported")
    p = 1
    if len(htoks) > 1:  # counts on the header line
        counts = _counts(path, t, h, htoks[1:])
    else:
        if len(lines) < 2:
            raise t.error(h, "missing the 'vertices faces edges' count line")
        c = int(lines[1])
        counts = _counts(path, t, c, t.line_tokens(c))
        p = 2
    nv, nf = counts
    rest = len(lines) - p
    if nv + nf > rest:
        raise DatasetError(f"{path}: line {t.lineno(lines[p - 1])}: header claims {nv} vertices and {nf} faces "
                           f"({nv + nf} lines) but only {rest} data lines remain")
    lines = np.asarray(lines, np.int64)
    vl = lines[p:p + nv]
    fl = lines[p + nv:p + nv + nf]
    if nv == 0:
        if nf == 0:  # an explicit empty file ("OFF 0 0 0"), as written for an empty dataset
            return PointCloud(np.zeros((0, 3), np.float32))
        raise DatasetError(f"{path}: no vertices")
    ncol = int(t.ntok[vl[0]])
    base = 3 + (3 if nrm else 0) + (2 if st else 0)
    if col:
        if ncol not in (base + 3, base + 4):
            raise t.error(vl[0], f"{key} vertex: expected {base + 3} or {base + 4} values, found {ncol}")
    elif ncol != base:
        raise t.error(vl[0], f"{key} vertex: expected {base} values, found {ncol}")
    a = t.rows(vl, ncol, "vertex")
    check_finite(path, "vertex", a[:, :3], lambda r: t.lineno(vl[r]))
    k = 3
    normals = None
    if nrm:
        normals = a[:, 3:6]
        check_finite(path, "normal of vertex", normals, lambda r: t.lineno(vl[r]))
        k = 6
    colors = None
    if col:
        nc = ncol - base
        c = a[:, k:k + nc]
        check_finite(path, "color of vertex", c, lambda r: t.lineno(vl[r]))
        try:
            colors = colors_from_values(c)
        except DatasetError as exc:
            raise DatasetError(f"{path}: vertex {exc}") from None
    verts = a[:, :3]
    if nf == 0:
        return wrap_dataset(path, PointCloud, verts, normals=normals, colors=colors)
    nt = t.ntok[fl]
    vals = t.values(int(fl[0]), int(fl[-1]) + 1)
    off = np.concatenate([[0], np.cumsum(nt)[:-1]])
    t.check_ints(int(fl[0]), off, "face vertex count")
    cnt = as_int(path, "face vertex count", vals[off], lambda i: f"line {t.lineno(fl[i])}: face {i}")
    small = np.flatnonzero(cnt < 3)
    if len(small):
        i = small[0]
        raise t.error(fl[i], f"face {i}: a face needs at least 3 vertices, has {cnt[i]}")
    extra = nt - 1 - cnt
    bad = np.flatnonzero((extra < 0) | (extra > 4))
    if len(bad):
        i = bad[0]
        raise t.error(fl[i], f"face {i}: says {cnt[i]} vertices but the line has {nt[i] - 1} values after the count")
    tot = int(cnt.sum())
    owner = np.repeat(np.arange(len(cnt)), cnt)
    idx = np.repeat(off + 1, cnt) + (np.arange(tot) - np.repeat(np.cumsum(cnt) - cnt, cnt))
    t.check_ints(int(fl[0]), idx, "vertex index")
    vi = as_int(path, "vertex index", vals[idx], lambda j: f"line {t.lineno(fl[owner[j]])}: face {owner[j]}")
    bad = np.flatnonzero((vi < 0) | (vi >= nv))
    if len(bad):
        j = bad[0]
        raise t.error(fl[owner[j]], f"face {owner[j]}: vertex index {vi[j]} out of range [0, {nv})")
    tris, _ = fan_triangulate(vi, cnt)
    return wrap_dataset(path, TriangleMesh, verts, tris, normals=normals, colors=colors)


def _counts(path, t, line, toks):
    if len(toks) not in (2, 3):
        raise t.error(line, f"expected 'vertices faces edges' counts, got {b' '.join(toks).decode('latin-1')[:60]!r}")
    out = []
    for tok in toks[:2]:
        try:
            v = int(tok)
        except ValueError:
            raise t.error(line, f"count {tok.decode('latin-1')[:20]!r} is not an integer") from None
        if v < 0:
            raise t.error(line, f"negative count {v}")
        out.append(v)
    return out


@register_writer(".off")
def write_off(path, ds, **options) -> None:
    """``[C][N]OFF`` with per-vertex normals and colors (uint8 colors as 0-255 integers).
    Point clouds and triangle meshes only (see :func:`~algorithms.io._util.points_or_surface`).

    Parameters
    ----------
    path : str or Path
        The file.
    ds : PointCloud or TriangleMesh
        Also an UnstructuredGrid of triangles only (written as a mesh) or without cells (as points).
    **options
        Options of other writers; ignored.
    """
    path = Path(path)
    ds = points_or_surface(path, ds, "OFF")
    pts = ds.points
    normals = getattr(ds, "normals", None)
    colors = getattr(ds, "colors", None)
    faces = ds.faces if isinstance(ds, TriangleMesh) else np.zeros((0, 3), np.int32)
    key = ("C" if colors is not None else "") + ("N" if normals is not None else "") + "OFF"
    cols = [pts[:, 0], pts[:, 1], pts[:, 2]]
    if normals is not None:
        cols += [normals[:, i] for i in range(3)]
    if colors is not None:
        cols += [colors[:, i] for i in range(colors.shape[1])]
    with atomic_write(path, "w") as f:
        f.write(f"{key}\n# written by splatview\n{len(pts)} {len(faces)} 0\n")
        for chunk in format_rows(cols, [float_fmt(c) for c in cols]):
            f.write(chunk)
        if len(faces):
            for chunk in format_rows([faces[:, 0], faces[:, 1], faces[:, 2]], ["%d"] * 3, prefix="3 "):
                f.write(chunk)

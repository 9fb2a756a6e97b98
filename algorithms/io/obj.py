"""Wavefront OBJ: ``v`` (optionally ``v x y z r g b`` vertex colors), ``vn`` and ``f`` lines.

Face corners may be ``v``, ``v/vt``, ``v//vn`` or ``v/vt/vn``; indices are 1-based, negative ones count
back from the last vertex defined so far. Polygons are fan-triangulated. Normals become per-vertex
normals when every face corner names one and all corners of a vertex agree (or, without faces, when
there is one ``vn`` per ``v``). ``vt``, ``g``, ``o``, ``s``, ``usemtl``, ``mtllib``, comments and other
statements are ignored. A file without faces reads as a :class:`PointCloud`.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..core.datasets import DatasetError, PointCloud, TriangleMesh, colors_to_float
from . import atomic_write, register_reader, register_writer
from ._util import points_or_surface
from .ply import fan_triangulate
from .xyz import check_text, finite32, float_fmt, format_rows, read_bytes, wrap_dataset


def _floats(path, rows, linenos, what, ncols, strict=False):
    """A list of token lists -> (n, ncols) float64; errors name the line. ``strict``: check every token's
    syntax (Python's float() also takes ``1_0``)."""
    try:
        a = np.array(rows, dtype=np.float64)
        if a.ndim == 2 and a.shape[1] == ncols and not strict:
            return a
    except (ValueError, TypeError):
        pass
    for r, ln in zip(rows, linenos):
        if len(r) != ncols:
            raise DatasetError(f"{path}: line {ln}: {what}: expected {ncols} numbers, found {len(r)}")
        for tok in r:
            if _FLOAT.fullmatch(tok) is None:
                raise DatasetError(f"{path}: line {ln}: {what}: not a number: {tok.decode('latin-1')[:40]!r}") from None
    if strict:
        return np.array(rows, dtype=np.float64)
    raise DatasetError(f"{path}: {what}: could not parse numbers")  # pragma: no cover


@register_reader(".obj")
def read_obj(path, **options) -> PointCloud | TriangleMesh:
    """Read a Wavefront OBJ file (see the module docstring for what is kept).

    Parameters
    ----------
    path : str or Path
        The ``.obj`` file.

    Returns
    -------
    TriangleMesh or PointCloud
        Points (N, 3) float32 with optional normals (N, 3) and colors (N, 3); faces (M, 3) when the file
        has ``f`` lines. Malformed numbers and indices raise DatasetError naming the line.
    """
    path = Path(path)
    data = read_bytes(path, text=True)
    check_text(path, data)
    v_rows, v_lines, v6 = [], [], []
    vn_rows, vn_lines = [], []
    f_tok, f_cnt, f_lines, f_nv, f_nn = [], [], [], [], []  # corner tokens, corners per face, line, #v/#vn so far
    slash = False
    for ln, raw in enumerate(data.split(b"\n"), 1):
        if not raw or raw[0] == 35:  # '#'
            continue
        parts = raw.split()
        if not parts:
            continue
        key = parts[0]
        if key == b"v":
            if len(parts) == 4:
                v_rows.append(parts[1:4])
            elif len(parts) in (5, 7, 8):  # w, or r g b (and w)
                v_rows.append(parts[1:4])
                if len(parts) >= 7:
                    v6.append((len(v_rows) - 1, parts[4:7], ln))
            else:
                raise DatasetError(f"{path}: line {ln}: 'v' needs 3 coordinates, found {len(parts) - 1} values")
            v_lines.append(ln)
        elif key == b"vn":
            vn_rows.append(parts[1:])
            vn_lines.append(ln)
        elif key == b"f":
            if len(parts) < 4:
                raise DatasetError(f"{path}: line {ln}: a face needs at least 3 vertices, found {len(parts) - 1}")
            f_tok.extend(parts[1:])
            f_cnt.append(len(parts) - 1)
            f_lines.append(ln)
            f_nv.append(len(v_rows))
            f_nn.append(len(vn_rows))
            if not slash and b"/" in raw:
                slash = True
    if not v_rows:
        raise DatasetError(f"{path}: no vertices ('v' lines) found")
    strict = b"_" in data
    verts = _floats(path, v_rows, v_lines, "vertex", 3, strict)
    nv = len(verts)
    bad = np.flatnonzero(~finite32(verts))
    if len(bad):
        raise DatasetError(f"{path}: line {v_lines[bad[0]]}: vertex {bad[0]}: non-finite coordinate (NaN or inf)")
    normals_src = None
    if vn_rows:
        normals_src = _floats(path, vn_rows, vn_lines, "normal", 3, strict)
        bad = np.flatnonzero(~finite32(normals_src))
        if len(bad):
            raise DatasetError(f"{path}: line {vn_lines[bad[0]]}: normal {bad[0]}: non-finite value (NaN or inf)")
    colors = None
    if v6 and len(v6) == nv:
        colors = _floats(path, [c for _, c, _ in v6], [ln for _, _, ln in v6], "vertex color", 3, strict)
        if not np.isfinite(colors).all() or colors.min() < 0 or colors.max() > 1:
            colors = None  # not colors after all
        else:
            colors = colors.astype(np.float32)
    if not f_cnt:
        normals = normals_src if normals_src is not None and len(normals_src) == nv else None
        return wrap_dataset(path, PointCloud, verts, normals=normals, colors=colors)
    cnt = np.asarray(f_cnt, np.int64)
    corner_face = np.repeat(np.arange(len(cnt)), cnt)
    if slash:
        vi, ni = _split_corners(path, f_tok, f_lines, corner_face)
    else:
        vi, ni = _ints(path, f_tok, f_lines, corner_face, "vertex index"), None
    nv_at = np.asarray(f_nv, np.int64)[corner_face]
    vi = _resolve(path, vi, nv_at, f_lines, corner_face, "vertex", nv)
    normals = None
    if ni is not None and normals_src is not None and np.all(ni != 0):
        nn_at = np.asarray(f_nn, np.int64)[corner_face]
        ni = _resolve(path, ni, nn_at, f_lines, corner_face, "normal", len(normals_src))
        vec = normals_src[ni]
        normals = np.zeros((nv, 3))
        normals[vi] = vec
        if not np.array_equal(normals[vi], vec):
            normals = None  # vertices with several normals: keep face geometry, drop normals
    tris, _ = fan_triangulate(vi, cnt)
    return wrap_dataset(path, TriangleMesh, verts, tris, normals=normals, colors=colors)


_INT = re.compile(rb"-?[0-9]{1,18}")
_INTS = re.compile(rb"(?:-?[0-9]{1,18}\n)*")
_FLOAT = re.compile(rb"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|[+-]?(?:nan|inf|infinity)", re.I)


def _ints(path, toks, f_lines, corner_face, what):
    """Index tokens written as integers (``-?[0-9]+``; ``+3``, ``1e2``, ``1_0`` are refused) -> int64."""
    if _INTS.fullmatch(b"\n".join(toks) + b"\n" if toks else b""):
        return np.array(toks, dtype=np.int64)
    for k, t in enumerate(toks):
        ok = _INT.fullmatch(t) is not None
        if not ok:
            ln = f_lines[corner_face[k]]
            raise DatasetError(f"{path}: line {ln}: face {corner_face[k]}: bad {what} {t.decode('latin-1')[:40]!r}")
    raise DatasetError(f"{path}: bad face indices")  # pragma: no cover


def _split_corners(path, toks, f_lines, corner_face):
    vs, ns = [], []
    for k, t in enumerate(toks):
        p = t.split(b"/")
        if len(p) > 3 or not p[0]:
            ln = f_lines[corner_face[k]]
            raise DatasetError(f"{path}: line {ln}: face {corner_face[k]}: bad corner {t.decode('latin-1')[:40]!r} "
                               "(expected v, v/vt, v//vn or v/vt/vn)")
        vs.append(p[0])
        ns.append(p[2] if len(p) == 3 and p[2] else b"0")
    return _ints(path, vs, f_lines, corner_face, "vertex index"), _ints(path, ns, f_lines, corner_face, "normal index")


def _resolve(path, idx, n_at, f_lines, corner_face, what, n_total):
    """1-based / negative OBJ indices -> 0-based. Negative ones count back from the entries defined so far;
    positive ones may refer to any entry of the file."""
    out = np.where(idx < 0, idx + n_at, idx - 1)
    bad = np.flatnonzero((idx == 0) | (out < 0) | (out >= np.where(idx < 0, n_at, n_total)))
    if len(bad):
        k = bad[0]
        ln = f_lines[corner_face[k]]
        raise DatasetError(f"{path}: line {ln}: face {corner_face[k]}: {what} index {idx[k]} out of range "
                           f"(1..{n_total}, or -1..-{n_at[k]} at that line)")
    return out


@register_writer(".obj")
def write_obj(path, ds, **options) -> None:
    """``v`` (with float colors when present), ``vn`` when normals, ``f`` (``a//a`` with normals).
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
    ds = points_or_surface(path, ds, "OBJ")
    if ds.n_points == 0:
        raise DatasetError(f"{path}: the dataset is empty (0 points), which OBJ cannot represent so that it "
                           "reads back; write .ply or .vtp")
    pts = ds.points
    normals = getattr(ds, "normals", None)
    colors = getattr(ds, "colors", None)
    faces = ds.faces if isinstance(ds, TriangleMesh) else None
    with atomic_write(path, "w") as f:
        f.write("# written by splatview\n")
        cols = [pts[:, 0], pts[:, 1], pts[:, 2]]
        if colors is not None:
            c = colors_to_float(colors)
            cols += [c[:, 0], c[:, 1], c[:, 2]]
        for chunk in format_rows(cols, [float_fmt(a) for a in cols], prefix="v "):
            f.write(chunk)
        if normals is not None:
            for chunk in format_rows([normals[:, i] for i in range(3)], [float_fmt(normals)] * 3, prefix="vn "):
                f.write(chunk)
        if faces is not None and len(faces):
            fc = faces.astype(np.int64) + 1
            if normals is not None:
                cols = [fc[:, 0], fc[:, 0], fc[:, 1], fc[:, 1], fc[:, 2], fc[:, 2]]
                for chunk in _pairs(cols):
                    f.write(chunk)
            else:
                for chunk in format_rows([fc[:, 0], fc[:, 1], fc[:, 2]], ["%d"] * 3, prefix="f "):
                    f.write(chunk)


def _pairs(cols, chunk=200_000):
    n = len(cols[0])
    row = "f %d//%d %d//%d %d//%d\n"
    for s in range(0, n, chunk):
        e = min(n, s + chunk)
        flat: list = [None] * ((e - s) * 6)
        for j, c in enumerate(cols):
            flat[j::6] = c[s:e].tolist()
        yield (row * (e - s)) % tuple(flat)

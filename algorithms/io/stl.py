"""STL, binary and ascii, read and write (binary by default).

Binary is recognised by its size (84 + 50 * n bytes for the n triangles its header states), ascii by
a leading ``solid``. Reading merges exactly equal vertices so the mesh is indexed (vertices in order of
first use). The stored facet normals are dropped unless ``face_normals=True`` (then kept as cell
attribute ``"normal"``); the writer computes them from the geometry.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.datasets import DatasetError, TriangleMesh
from . import atomic_write, register_reader, register_writer
from .xyz import check_text, finite32, read_bytes, wrap_dataset

_REC = np.dtype([("normal", "<f4", (3,)), ("v", "<f4", (3, 3)), ("attr", "<u2")])


def merge_vertices(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(T*3, 3) corner positions -> (unique vertices in order of first use, faces (T, 3)).

    Vertices are merged when their float32 coordinates are bit-identical (``-0.0`` counts as ``0.0``).

    Parameters
    ----------
    corners : numpy.ndarray
        ``(T*3, 3)`` float, the triangles' corners three by three.

    Returns
    -------
    vertices : numpy.ndarray
        ``(V, 3)`` float32, in order of first use.
    faces : numpy.ndarray
        ``(T, 3)`` integer indices into ``vertices`` (int64; int32 when there are no corners).
    """
    c = np.ascontiguousarray(corners, dtype=np.float32) + np.float32(0.0)  # -0.0 -> 0.0
    if len(c) == 0:
        return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.int32)
    key = c.view(np.dtype((np.void, 12))).reshape(-1)
    _, first, inv = np.unique(key, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty(len(order), np.int64)
    rank[order] = np.arange(len(order))
    return c[first[order]], rank[inv.reshape(-1)].reshape(-1, 3)


@register_reader(".stl")
def read_stl(path, face_normals: bool = False, **options) -> TriangleMesh:
    """Read a binary or ascii STL file (told apart as in the module docstring).

    Parameters
    ----------
    path : str or Path
        The file.
    face_normals : bool
        Keep the stored facet normals as cell attribute ``"normal"``, ``(T, 3)`` float32 (non-finite
        components become 0).
    **options
        Options of other readers; ignored.

    Returns
    -------
    TriangleMesh
        ``(V, 3)`` float32 vertices merged by :func:`merge_vertices`, ``(T, 3)`` faces.
    """
    path = Path(path)
    data = read_bytes(path)
    size = len(data)
    if size >= 84:
        n = int(np.frombuffer(data, "<u4", 1, 80)[0])
        if 84 + 50 * n == size:
            return _read_binary(path, data, n, face_normals)
    if data.lstrip()[:5].lower() == b"solid":
        return _read_ascii(path, data, face_normals)
    if size < 84:
        raise DatasetError(f"{path}: byte offset 0: not an STL file ({size} bytes: too short for binary STL "
                           "and no 'solid' keyword)")
    raise DatasetError(f"{path}: byte offset 80: binary STL header claims {n} triangles "
                       f"({84 + 50 * n} bytes) but the file has {size} bytes")


def _read_binary(path, data, n, keep_normals):
    rec = np.frombuffer(data, _REC, n, 84)
    v = rec["v"].reshape(-1, 3)
    ok = np.isfinite(rec["v"].reshape(n, 9)).all(axis=1)
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0])
        raise DatasetError(f"{path}: byte offset {84 + 50 * i + 12}: triangle {i}: non-finite vertex coordinate "
                           f"(NaN or inf)")
    verts, faces = merge_vertices(v)
    cell = {}
    if keep_normals:
        nrm = rec["normal"].astype(np.float32)
        cell["normal"] = np.where(np.isfinite(nrm), nrm, 0)
    return wrap_dataset(path, TriangleMesh, verts, faces, cell_data=cell)


def _read_ascii(path, data, keep_normals):
    check_text(path, data)
    corners, normals = [], []
    state = "solid"  # expecting: solid | facet | outer | vertex | endloop | endfacet
    nvert = 0
    for ln, raw in enumerate(data.split(b"\n"), 1):
        parts = raw.split()
        if not parts:
            continue
        key = parts[0].lower()
        if state == "solid":
            if key != b"solid":
                raise DatasetError(f"{path}: line {ln}: expected 'solid', got {parts[0].decode('latin-1')[:30]!r}")
            state = "facet"
        elif state == "facet":
            if key == b"endsolid":
                state = "solid"
                continue
            if key != b"facet" or len(parts) != 5 or parts[1].lower() != b"normal":
                raise DatasetError(f"{path}: line {ln}: expected 'facet normal nx ny nz' or 'endsolid'")
            normals.append(parts[2:5])
            state = "outer"
        elif state == "outer":
            if key != b"outer" or len(parts) != 2 or parts[1].lower() != b"loop":
                raise DatasetError(f"{path}: line {ln}: expected 'outer loop'")
            state, nvert = "vertex", 0
        elif state == "vertex":
            if key == b"endloop":
                if nvert != 3:
                    raise DatasetError(f"{path}: line {ln}: facet {len(normals) - 1} has {nvert} vertices, expected 3")
                state = "endfacet"
                continue
            if key != b"vertex" or len(parts) != 4:
                raise DatasetError(f"{path}: line {ln}: expected 'vertex x y z' or 'endloop'")
            if nvert == 3:
                raise DatasetError(f"{path}: line {ln}: facet {len(normals) - 1} has more than 3 vertices")
            corners.append((ln, parts[1:4]))
            nvert += 1
        elif state == "endfacet":
            if key != b"endfacet":
                raise DatasetError(f"{path}: line {ln}: expected 'endfacet'")
            state = "facet"
    if state not in ("solid", "facet"):
        raise DatasetError(f"{path}: line {ln}: file ends inside a facet")
    try:
        v = np.array([c for _, c in corners], dtype=np.float64).reshape(-1, 3)
    except ValueError:
        for ln, c in corners:
            for tok in c:
                try:
                    float(tok)
                except ValueError:
                    raise DatasetError(f"{path}: line {ln}: not a number: {tok.decode('latin-1')[:40]!r}") from None
        raise
    ok = finite32(v)
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0])
        raise DatasetError(f"{path}: line {corners[i][0]}: facet {i // 3}: non-finite vertex coordinate (NaN or inf)")
    verts, faces = merge_vertices(v)
    cell = {}
    if keep_normals:
        try:
            nrm = np.array(normals, dtype=np.float64).reshape(-1, 3)
        except ValueError:
            raise DatasetError(f"{path}: a facet normal is not numeric") from None
        cell["normal"] = np.where(np.isfinite(nrm), nrm, 0).astype(np.float32)
    return wrap_dataset(path, TriangleMesh, verts, faces, cell_data=cell)


@register_writer(".stl")
def write_stl(path, ds, ascii: bool = False, **options) -> None:
    """Binary STL (``ascii=True`` for text); facet normals computed from the triangles.

    Parameters
    ----------
    path : str or Path
        The file.
    ds : TriangleMesh
        Anything else raises DatasetError.
    ascii : bool
        Write ascii STL.
    **options
        Options of other writers; ignored.
    """
    path = Path(path)
    if not isinstance(ds, TriangleMesh):
        raise DatasetError(f"{path}: STL stores triangles; cannot write a {type(ds).__name__}")
    tri = ds.points[ds.faces]  # (M, 3, 3)
    nrm = ds.face_normals().astype(np.float32)
    with atomic_write(path, "w" if ascii else "wb") as f:
        if ascii:
            f.write("solid splatview\n")
            flat = np.concatenate([nrm, tri.reshape(-1, 9)], axis=1)
            row = ("facet normal %.9g %.9g %.9g\n outer loop\n  vertex %.9g %.9g %.9g\n"
                   "  vertex %.9g %.9g %.9g\n  vertex %.9g %.9g %.9g\n endloop\nendfacet\n")
            for s in range(0, len(flat), 100_000):
                blk = flat[s:s + 100_000]
                f.write((row * len(blk)) % tuple(blk.reshape(-1).tolist()))
            f.write("endsolid splatview\n")
        else:
            rec = np.zeros(len(tri), _REC)
            rec["normal"] = nrm
            rec["v"] = tri
            head = b"binary STL written by splatview".ljust(80, b" ")
            f.write(head + np.uint32(len(tri)).astype("<u4").tobytes() + rec.tobytes())

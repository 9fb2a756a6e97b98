"""Progressive meshes (Hoppe 1996): a coarse base mesh and an ordered list of vertex splits that refine it,
one vertex at a time, back to the input; any level in between, reached incrementally in either direction.

:func:`progressive_mesh` simplifies the input with the quadric edge collapse of
:mod:`~splatview.algorithms.mesh.qem` as far as it goes (the collapses are recorded) and returns a
:class:`ProgressiveMesh`; :meth:`ProgressiveMesh.from_collapses` builds one from any collapse sequence;
:func:`load_progressive` reads a ``.pmesh`` file written by :meth:`ProgressiveMesh.save`.

**Levels.** The collapse sequence ``(kept, removed)`` with the kept vertex's position after each collapse
defines the meshes it passes through: replaying the first ``k`` collapses on the input (replace
``removed`` by ``kept`` in every face, drop the faces with a repeated corner, move ``kept``) gives a mesh of
``N - k`` vertices. The level of ``n`` vertices is that mesh; the vertex split that goes from level ``n``
to ``n + 1`` undoes one collapse (Hoppe's vsplit: vertex ``vs`` = kept, new vertex ``vt`` = removed, the
positions of both, the faces it adds). The input's unreferenced vertices, which no collapse touches, are
left out of the levels below the top ones and come back one per level at the end, so that the base mesh
holds only vertices of its faces.

**Layout.** Vertices are renumbered by level: the base vertices (ascending input index), then the removed
vertices in split order (the reverse of the collapse order), then the unreferenced ones; so at level n
the active vertices are exactly ``0 .. n-1`` and every vertex's parent (the vertex it collapses into)
comes before it. Faces are sorted by the level at which they appear (the fewest active vertices at which
their corners, each mapped to its first active ancestor, are distinct), so the active faces of any level
are a prefix. A split records, as corner indices, which corners of the active faces switch from the
parent to the new vertex, and the parent's position after the split and after the collapse; a face
that appears is already in place (its row at its appearance, which the switches restore on the way
down). Moving between levels (:class:`LodCursor`) applies only the splits or collapses in between, in a
numba loop over those records, on vertex and face arrays updated in place: a full sweep of the 69k-face
bunny takes about a millisecond.

**What is exact.** ``level(n)`` returns bit for bit what the replay of the first ``N - n`` collapses
returns: its vertices are the active ones in ascending input index (float64 positions, the recorded ones),
its faces the surviving input faces in input order with each corner's vertex at that level. In
particular the full level is the input: the same float64 vertices in the same order and the same faces,
rows and corner order included (faces with a repeated input corner exist only at the full level). A
cursor walked to any level and back reaches the same arrays (its rows in level order:
``vertex_ids[:n]`` names the input vertex of each). Point attributes and colors belong to a vertex and do
not change across levels (an output vertex takes its input vertex's values); vertex normals, when the
input had them, are recomputed on each extracted mesh.

**File** (``.pmesh``): one numpy ``.npz`` archive (no pickles), written atomically: a format tag and
version, the level order of the vertices, their parents, their positions when they appear, the parents'
positions per split, the faces (level numbering, appearance order) with their input index, the point
attributes, colors and whether the input had normals. Loading checks every array (shapes, types,
finite positions, parents before their children, permutations, index ranges) and raises a
:class:`DatasetError` naming the file and the problem; a truncated or foreign file is refused the same way.

Input handling: non-finite vertices, out-of-range indices and no faces (``progressive_mesh``); collapses
with out-of-range or equal vertices, a vertex removed twice or kept after its removal, positions of the
wrong shape or non-finite (``from_collapses``); level or face counts that are not integers, levels out of
range: a :class:`DatasetError`.
"""
from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from splatview.algorithms.core.datasets import DatasetError, TriangleMesh
from splatview.algorithms.core.progress import CancelToken, ProgressFn, Stepper, report
from splatview.algorithms.core.validate import integer
from splatview.algorithms.io._atomic import atomic_write
from splatview.algorithms.mesh import _progressive as _k
from splatview.algorithms.mesh.common import mesh_arrays, vertex_normals
from splatview.algorithms.mesh.qem import PLACEMENTS, qem_arrays

__all__ = ["ProgressiveMesh", "LodCursor", "progressive_mesh", "load_progressive", "FORMAT", "FORMAT_VERSION",
           "MAX_SWITCHES"]

#: the format tag of a ``.pmesh`` file
FORMAT = "splatview.pmesh"
#: the version this module writes (and the newest it reads)
FORMAT_VERSION = 1
#: a collapse forest whose corner switches exceed this many is refused (memory)
MAX_SWITCHES = 1 << 30
_PD = "point_data."


class ProgressiveMesh:
    """A base mesh and the ordered vertex splits that refine it back to the input.

    Build one with :func:`progressive_mesh`, :meth:`from_collapses` or :func:`load_progressive`.

    Attributes
    ----------
    vertex_ids : (N,) int64
        The input index of each vertex in level order (rows of a :class:`LodCursor`).
    face_ids : (M,) int64
        The input index of each face in appearance order (rows of a :class:`LodCursor`).
    face_counts : (n_vertices_max - n_vertices_min + 1,) int64
        Faces of each level, from the base to the full level (non-decreasing).
    point_data : dict of str to ndarray
        Point attributes of the input vertices (input order).
    colors : ndarray or None
        Vertex colors of the input (input order).
    has_normals : bool
        Whether extracted meshes get vertex normals.
    """

    def __init__(self, *, n_base: int, parent, vertex_ids, appear, before, after, faces, face_ids,
                 point_data=None, colors=None, has_normals: bool = False, who: str = "progressive mesh"):
        n = len(vertex_ids)
        k = len(before)
        self._n_base = int(n_base)
        self._n_split = int(k)
        self.vertex_ids = _readonly(np.asarray(vertex_ids, np.int64))
        self._parent = np.asarray(parent, np.int64)
        self._appear = np.asarray(appear, np.float64)
        pad_b = np.zeros((n, 3))
        pad_a = np.zeros((n, 3))
        pad_b[n_base:n_base + k] = before
        pad_a[n_base:n_base + k] = after
        self._before, self._after = pad_b, pad_a
        fr = np.asarray(faces, np.int64).reshape(-1, 3)
        fid = np.asarray(face_ids, np.int64)
        level = _k.appear_levels(fr, self._parent, self._n_base, n)
        order = np.argsort(level, kind="stable")
        fr, fid, level = fr[order], fid[order], level[order]
        self._faces = fr
        self.face_ids = _readonly(fid)
        self.face_counts = _readonly(np.searchsorted(level, np.arange(self._n_base, n + 1), side="right")
                                     .astype(np.int64))
        offsets, rows = _k.count_events(fr, level, self._parent, n)
        if offsets[-1] > MAX_SWITCHES:
            raise DatasetError(f"{who}: the collapse forest needs {int(offsets[-1])} corner switches, more than "
                               f"{MAX_SWITCHES}")
        self._offsets = offsets
        self._events = _k.fill_events(fr, level, self._parent, offsets)
        self._rows = rows
        self.point_data = {name: _readonly(np.asarray(a)) for name, a in (point_data or {}).items()}
        self.colors = None if colors is None else _readonly(np.asarray(colors))
        self.has_normals = bool(has_normals)

    # ----------------------------------------------------------------- construction

    @classmethod
    def from_collapses(cls, vertices, faces, collapses, positions, *, point_data=None, colors=None,
                       normals: bool = False) -> "ProgressiveMesh":
        """The progressive mesh of a collapse sequence on a mesh.

        Parameters
        ----------
        vertices : (N, 3) float array
            The input.
        faces : (M, 3) int array
        collapses : (K, 2) int array
            ``[kept, removed]`` input vertex indices in collapse order; each vertex is removed at most once
            and never kept after its removal.
        positions : (K, 3) float array
            The kept vertex's position after each collapse.
        point_data : mapping of str to (N, ...) arrays, optional
            Point attributes carried by the vertices.
        colors : (N, 3) or (N, 4) array, optional
        normals : bool
            Whether extracted meshes get vertex normals.

        Returns
        -------
        ProgressiveMesh
        """
        who = "progressive mesh"
        v, f = mesh_arrays((vertices, faces), who=who)
        n = len(v)
        c = np.asarray(collapses)
        if c.size == 0:
            c = np.zeros((0, 2), np.int64)
        if c.ndim != 2 or c.shape[1] != 2 or not np.issubdtype(c.dtype, np.integer):
            raise DatasetError(f"{who}: collapses must be a (K, 2) integer array, got {c.dtype} {c.shape}")
        c = c.astype(np.int64)
        k = len(c)
        p = np.asarray(positions, np.float64).reshape(-1, 3) if k else np.zeros((0, 3))
        if p.shape != (k, 3):
            raise DatasetError(f"{who}: positions must have shape ({k}, 3) like the collapses, got {p.shape}")
        if not np.isfinite(p).all():
            raise DatasetError(f"{who}: collapse positions must be finite")
        kept, removed = c[:, 0], c[:, 1]
        if k and (int(c.min()) < 0 or int(c.max()) >= n):
            raise DatasetError(f"{who}: collapse vertices must lie in [0, {n}); found {int(c.min())}..{int(c.max())}")
        if (kept == removed).any():
            i = int(np.flatnonzero(kept == removed)[0])
            raise DatasetError(f"{who}: collapse {i} keeps and removes the same vertex {int(kept[i])}")
        when = np.full(n, k, np.int64)                 # the collapse that removes each vertex (k: none)
        when[removed] = np.arange(k)
        if len(np.unique(removed)) != k:
            raise DatasetError(f"{who}: a vertex is removed by two collapses")
        late = when[kept] <= np.arange(k)
        if late.any():
            i = int(np.flatnonzero(late)[0])
            raise DatasetError(f"{who}: collapse {i} keeps vertex {int(kept[i])}, removed by collapse "
                               f"{int(when[kept[i]])}")
        involved = np.zeros(n, bool)
        involved[f.ravel()] = True
        involved[kept] = True
        involved[removed] = True
        alive = when == k
        base = np.flatnonzero(alive & involved)
        top = np.flatnonzero(alive & ~involved)
        order = np.concatenate([base, removed[::-1], top])
        new = np.empty(n, np.int64)
        new[order] = np.arange(n)
        nb = len(base)
        parent = np.full(n, -1, np.int64)
        parent[nb:nb + k] = new[kept[::-1]]
        cur = v.copy()
        before, gone = _k.replay_positions(cur, kept, removed, p)
        appear = np.concatenate([cur[base], gone[::-1], v[top]])
        pd = {name: np.asarray(a) for name, a in (point_data or {}).items()}
        for name, a in pd.items():
            if len(a) != n:
                raise DatasetError(f"{who}: point attribute {name!r} has {len(a)} rows for {n} vertices")
        if colors is not None and len(colors) != n:
            raise DatasetError(f"{who}: colors have {len(colors)} rows for {n} vertices")
        return cls(n_base=nb, parent=parent, vertex_ids=order, appear=appear, before=before[::-1],
                   after=p[::-1], faces=new[f], face_ids=np.arange(len(f)), point_data=pd, colors=colors,
                   has_normals=normals)

    # ----------------------------------------------------------------- sizes

    @property
    def n_vertices_min(self) -> int:
        """int: vertices of the base mesh (the coarsest level)."""
        return self._n_base

    @property
    def n_vertices_max(self) -> int:
        """int: vertices of the full level (the input's)."""
        return len(self.vertex_ids)

    @property
    def n_faces_min(self) -> int:
        """int: faces of the base mesh."""
        return int(self.face_counts[0])

    @property
    def n_faces_max(self) -> int:
        """int: faces of the full level (the input's)."""
        return int(self.face_counts[-1])

    @property
    def n_splits(self) -> int:
        """int: vertex splits between the base and the full level (collapses recorded)."""
        return self._n_split

    def faces_at(self, n_vertices: int) -> int:
        """The number of faces of a level.

        Parameters
        ----------
        n_vertices : int
            The level, in [n_vertices_min, n_vertices_max].

        Returns
        -------
        int
        """
        return int(self.face_counts[self._check_level(n_vertices) - self._n_base])

    def level_for_faces(self, n_faces: int) -> int:
        """The level whose face count is nearest ``n_faces`` (of equal counts, the one with most vertices;
        of two counts equally near, the larger).

        Parameters
        ----------
        n_faces : int
            >= 0; counts beyond the range give the base or the full level.

        Returns
        -------
        int
            The number of vertices of that level.
        """
        t = integer("n_faces", n_faces, lo=0)
        fc = self.face_counts
        i = int(np.searchsorted(fc, t, side="left"))
        if i == len(fc):
            value = fc[-1]
        elif i == 0:
            value = fc[0]
        else:
            value = fc[i] if fc[i] - t <= t - fc[i - 1] else fc[i - 1]
        return self._n_base + int(np.searchsorted(fc, value, side="right")) - 1

    def _check_level(self, n_vertices) -> int:
        return integer("n_vertices", n_vertices, lo=self.n_vertices_min, hi=self.n_vertices_max)

    # ----------------------------------------------------------------- levels

    def cursor(self, n_faces: int | None = None, *, dtype=np.float64) -> "LodCursor":
        """A cursor over the levels, for moving between them incrementally (an LOD slider).

        Parameters
        ----------
        n_faces : int, optional
            Where it starts (the nearest level); default the full level.
        dtype : numpy float dtype
            Of its vertex array (float32 for direct upload; float64 keeps the positions exact).

        Returns
        -------
        LodCursor
        """
        c = LodCursor(self, dtype)
        c.move_to_level(self.n_vertices_max if n_faces is None else self.level_for_faces(n_faces))
        return c

    def level(self, n_vertices: int, *, return_map: bool = False) -> tuple[np.ndarray, ...]:
        """The mesh of a level: the active vertices in ascending input index, the active faces in input order.

        Parameters
        ----------
        n_vertices : int
            In [n_vertices_min, n_vertices_max].
        return_map : bool
            Also return the input index of each output vertex.

        Returns
        -------
        vertices : (n_vertices, 3) float64
        faces : (F, 3) int64
        vertex_map : (n_vertices,) int64
            Only with ``return_map``.
        """
        n = self._check_level(n_vertices)
        c = LodCursor(self, np.float64)
        vc, fc = c.move_to_level(n)
        ids = self.vertex_ids[:n]
        s = np.argsort(ids, kind="stable")
        out = np.empty(n, np.int64)
        out[s] = np.arange(n)
        fo = np.argsort(self.face_ids[:len(fc)], kind="stable")
        v = vc[s].copy()
        f = out[fc[fo]]
        return (v, f, ids[s].copy()) if return_map else (v, f)

    def at_faces(self, n_faces: int, *, return_map: bool = False) -> tuple[np.ndarray, ...]:
        """The level whose face count is nearest ``n_faces`` (see :meth:`level_for_faces`).

        Parameters
        ----------
        n_faces : int
            >= 0.
        return_map : bool
            Also return the input index of each output vertex.

        Returns
        -------
        vertices : (K, 3) float64
        faces : (F, 3) int64
        vertex_map : (K,) int64
            Only with ``return_map``.
        """
        return self.level(self.level_for_faces(n_faces), return_map=return_map)

    def mesh(self, faces: int | None = None, vertices: int | None = None,
             source: TriangleMesh | None = None) -> TriangleMesh:
        """A level as a TriangleMesh with the point attributes (and colors) of its vertices.

        Parameters
        ----------
        faces : int, optional
            The level nearest this face count.
        vertices : int, optional
            The level of this many vertices (give at most one of the two; neither: the full level).
        source : TriangleMesh, optional
            Take point attributes, colors and whether to compute normals from this mesh (the input, of
            ``n_vertices_max`` vertices) instead of those stored.

        Returns
        -------
        TriangleMesh
        """
        if faces is not None and vertices is not None:
            raise DatasetError("progressive mesh: give a face count or a vertex count, not both")
        if faces is not None:
            n = self.level_for_faces(faces)
        elif vertices is not None:
            n = self._check_level(vertices)
        else:
            n = self.n_vertices_max
        v, f, ids = self.level(n, return_map=True)
        if source is not None:
            if not isinstance(source, TriangleMesh) or source.n_points != self.n_vertices_max:
                raise DatasetError(f"progressive mesh: source must be the input TriangleMesh of "
                                   f"{self.n_vertices_max} vertices")
            pd, colors, has_normals = source.point_data, source.colors, source.normals is not None
        else:
            pd, colors, has_normals = self.point_data, self.colors, self.has_normals
        normals = vertex_normals(v, f) if has_normals and len(f) else None
        return TriangleMesh(v.astype(np.float32), f.astype(np.int32), normals=normals,
                            colors=None if colors is None else np.asarray(colors)[ids],
                            point_data={name: np.asarray(a)[ids] for name, a in pd.items()})

    # ----------------------------------------------------------------- file

    def save(self, path) -> Path:
        """Write the progressive mesh to a ``.pmesh`` file (atomically: a failed write leaves the target).

        Parameters
        ----------
        path : str or Path

        Returns
        -------
        Path
            The file written.
        """
        path = Path(path)
        n, nb, k = self.n_vertices_max, self._n_base, self._n_split
        idx = np.int32 if n < 2**31 else np.int64
        arrays = {"format": np.array(FORMAT), "version": np.array(FORMAT_VERSION, np.int64),
                  "n_base": np.array(nb, np.int64), "vertex_ids": self.vertex_ids.astype(idx),
                  "parent": self._parent[nb:nb + k].astype(idx), "appear": self._appear,
                  "before": self._before[nb:nb + k], "after": self._after[nb:nb + k],
                  "faces": self._faces.astype(idx), "face_ids": self.face_ids.astype(idx),
                  "has_normals": np.array(self.has_normals)}
        if self.colors is not None:
            arrays["colors"] = self.colors
        for name, a in self.point_data.items():
            arrays[_PD + name] = a
        with atomic_write(path) as fh:
            np.savez(fh, **arrays)
        return path


class LodCursor:
    """A position among the levels of a :class:`ProgressiveMesh` that moves incrementally.

    Its vertex and face arrays are updated in place; :meth:`move_to` and :meth:`move_to_level` return views
    of their active parts (valid until the next move; copy to keep). Rows are in level order:
    ``pm.vertex_ids[:n]`` and ``pm.face_ids[:m]`` name the input vertex and face of each.

    Parameters
    ----------
    pm : ProgressiveMesh
    dtype : numpy float dtype
        Of the vertex array.
    """

    def __init__(self, pm: ProgressiveMesh, dtype=np.float64):
        dt = np.dtype(dtype)
        if dt not in (np.dtype(np.float32), np.dtype(np.float64)):
            raise DatasetError(f"cursor dtype must be float32 or float64, got {dt}")
        self._pm = pm
        self._V = pm._appear.astype(dt, copy=True)
        self._F = pm._rows.copy()
        self._flat = self._F.reshape(-1)
        self._before = pm._before.astype(dt, copy=False)
        self._after = pm._after.astype(dt, copy=False)
        self._appear = pm._appear.astype(dt, copy=False)
        self._level = pm.n_vertices_min

    @property
    def n_vertices(self) -> int:
        """int: vertices of the current level (its level)."""
        return self._level

    @property
    def n_faces(self) -> int:
        """int: faces of the current level."""
        return int(self._pm.face_counts[self._level - self._pm.n_vertices_min])

    @property
    def vertices(self) -> np.ndarray:
        """(n_vertices, 3) ndarray: a view of the current level's vertices."""
        return self._V[:self._level]

    @property
    def faces(self) -> np.ndarray:
        """(n_faces, 3) int32 ndarray: a view of the current level's faces."""
        return self._F[:self.n_faces]

    def move_to_level(self, n_vertices: int) -> tuple[np.ndarray, np.ndarray]:
        """Move to the level of ``n_vertices`` vertices, applying the splits or collapses in between.

        Parameters
        ----------
        n_vertices : int
            In [n_vertices_min, n_vertices_max].

        Returns
        -------
        vertices : (n_vertices, 3) view
        faces : (F, 3) int32 view
        """
        n = self._pm._check_level(n_vertices)
        if n != self._level:
            pm = self._pm
            _k.move(self._V, self._flat, self._level, n, pm._parent, self._before, self._after, self._appear,
                    pm._offsets, pm._events)
            self._level = n
        return self.vertices, self.faces

    def move_to(self, n_faces: int) -> tuple[np.ndarray, np.ndarray]:
        """Move to the level whose face count is nearest ``n_faces``.

        Parameters
        ----------
        n_faces : int
            >= 0.

        Returns
        -------
        vertices : (K, 3) view
        faces : (F, 3) int32 view
        """
        return self.move_to_level(self._pm.level_for_faces(n_faces))


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a)
    if a.flags.writeable and a.flags.owndata:
        a.flags.writeable = False
        return a
    a = a.copy()
    a.flags.writeable = False
    return a


def progressive_mesh(source, *, faces: int | None = None, placement: str = "optimal",
                     progress: ProgressFn | None = None, cancel: CancelToken | None = None) -> ProgressiveMesh:
    """The progressive mesh of a triangle mesh: quadric edge collapses (recorded) down to a small base.

    Parameters
    ----------
    source : TriangleMesh or (vertices, faces)
        The input; a TriangleMesh's point attributes and colors are carried by the vertices, and extracted
        meshes get vertex normals when it has them.
    faces : int, optional
        Stop simplifying at this many faces (the base's face count); default: as far as the collapses go
        (until no collapse passes the topology and shape checks of :func:`~splatview.algorithms.mesh.qem.
        qem_arrays`).
    placement : {"optimal", "endpoint"}
        Where each collapse puts the kept vertex (``"endpoint"``: every level's vertices are input
        positions).
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    ProgressiveMesh
    """
    who = "progressive mesh"
    v, f = mesh_arrays(source, who=who)
    if placement not in PLACEMENTS:
        raise DatasetError(f"{who}: placement must be one of {', '.join(PLACEMENTS)}, got {placement!r}")
    goal = 1 if faces is None else integer("faces", faces, lo=1)
    step = Stepper(progress, cancel)
    res = qem_arrays(v, f, faces=min(goal, len(f)), placement=placement, record=True, progress=step.sub(0.0, 0.9),
                     cancel=cancel)
    report(progress, cancel, 0.9, "vertex splits")
    if isinstance(source, TriangleMesh):
        pd, colors, normals = source.point_data, source.colors, source.normals is not None
    else:
        pd, colors, normals = None, None, False
    pm = ProgressiveMesh.from_collapses(v, f, res.collapses, res.positions, point_data=pd, colors=colors,
                                        normals=normals)
    report(progress, cancel, 1.0, "done")
    return pm


def load_progressive(path) -> ProgressiveMesh:
    """Read a ``.pmesh`` file written by :meth:`ProgressiveMesh.save`.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    ProgressiveMesh

    Raises
    ------
    DatasetError
        For a missing, truncated, foreign or inconsistent file, naming the file and the problem.
    """
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"{path}: no such file")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {name: z[name] for name in z.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        raise DatasetError(f"{path}: not a readable progressive mesh file ({exc})") from None
    return _from_arrays(data, str(path))


def _from_arrays(data: dict, who: str) -> ProgressiveMesh:
    def need(name, kind, ndim, cols=None):
        if name not in data:
            raise DatasetError(f"{who}: progressive mesh file lacks the array {name!r}")
        a = data[name]
        if a.dtype.kind not in kind or a.ndim != ndim or (cols is not None and a.shape[1] != cols):
            raise DatasetError(f"{who}: array {name!r} has type {a.dtype} and shape {a.shape}, not as expected")
        return a

    tag = data.get("format")
    if tag is None or tag.dtype.kind != "U" or tag.ndim != 0 or str(tag) != FORMAT:
        raise DatasetError(f"{who}: not a progressive mesh file (no {FORMAT!r} format tag)")
    version = int(need("version", "iu", 0))
    if version < 1 or version > FORMAT_VERSION:
        raise DatasetError(f"{who}: progressive mesh format version {version} is not supported "
                           f"(this version reads 1..{FORMAT_VERSION})")
    nb = int(need("n_base", "iu", 0))
    ids = need("vertex_ids", "iu", 1).astype(np.int64)
    n = len(ids)
    par = need("parent", "iu", 1).astype(np.int64)
    k = len(par)
    appear = need("appear", "f", 2, 3).astype(np.float64)
    before = need("before", "f", 2, 3).astype(np.float64)
    after = need("after", "f", 2, 3).astype(np.float64)
    faces = need("faces", "iu", 2, 3).astype(np.int64)
    fids = need("face_ids", "iu", 1).astype(np.int64)
    has_normals = bool(need("has_normals", "b", 0))
    if not 0 <= nb <= n or nb + k > n:
        raise DatasetError(f"{who}: {nb} base vertices and {k} splits do not fit {n} vertices")
    if len(appear) != n or len(before) != k or len(after) != k:
        raise DatasetError(f"{who}: position arrays have {len(appear)}, {len(before)}, {len(after)} rows; "
                           f"expected {n}, {k}, {k}")
    if not (np.isfinite(appear).all() and np.isfinite(before).all() and np.isfinite(after).all()):
        raise DatasetError(f"{who}: non-finite vertex positions")
    if n and (ids.min() < 0 or ids.max() >= n or len(np.unique(ids)) != n):
        raise DatasetError(f"{who}: vertex_ids is not a permutation of 0..{n - 1}")
    if k and ((par < 0).any() or (par >= np.arange(nb, nb + k)).any()):
        bad = int(np.flatnonzero((par < 0) | (par >= np.arange(nb, nb + k)))[0])
        raise DatasetError(f"{who}: split {bad} has parent {int(par[bad])}, not a vertex before {nb + bad}")
    if len(faces) == 0 or len(fids) != len(faces):
        raise DatasetError(f"{who}: {len(faces)} faces with {len(fids)} face ids")
    if faces.min() < 0 or faces.max() >= nb + k:
        raise DatasetError(f"{who}: face indices outside [0, {nb + k}) (the base and split vertices)")
    if fids.min() < 0 or fids.max() >= len(fids) or len(np.unique(fids)) != len(fids):
        raise DatasetError(f"{who}: face_ids is not a permutation of 0..{len(fids) - 1}")
    parent = np.full(n, -1, np.int64)
    parent[nb:nb + k] = par
    colors = data.get("colors")
    if colors is not None and (len(colors) != n or colors.ndim != 2 or colors.shape[1] not in (3, 4)):
        raise DatasetError(f"{who}: colors of shape {colors.shape} for {n} vertices")
    pd = {}
    for name, a in data.items():
        if name.startswith(_PD):
            if a.ndim < 1 or len(a) != n or a.dtype.kind not in "biuf":
                raise DatasetError(f"{who}: point attribute {name[len(_PD):]!r} of type {a.dtype} and shape "
                                   f"{a.shape} for {n} vertices")
            pd[name[len(_PD):]] = a
    return ProgressiveMesh(n_base=nb, parent=parent, vertex_ids=ids, appear=appear, before=before, after=after,
                           faces=faces, face_ids=fids, point_data=pd, colors=colors, has_normals=has_normals,
                           who=who)

"""Loop subdivision (Loop 1987; Telea 8.4), adaptive red-green refinement driven by curvature or a point
scalar, and transfer of point attributes onto a refined or remeshed surface by closest point.

:func:`loop_arrays` splits every triangle into four per level: a new vertex on each edge, the old vertices
moved, all by the four rules of the text (``n`` the valence of an old vertex):

* new vertex on an interior edge (two faces): 3/8 of each end and 1/8 of the two opposite vertices;
* new vertex on a boundary edge: the midpoint (1/2, 1/2);
* old interior vertex: ``(1 - n beta) v + beta * sum(ring)`` with Loop's
  ``beta(n) = (1/n) (5/8 - (3/8 + cos(2 pi / n) / 4)^2)``;
* old boundary vertex: 3/4 of itself and 1/8 of each of its two neighbours along the boundary.

Non-manifold input is handled as creases, never refused: an edge on more than two faces takes the
boundary (midpoint) rule like a boundary edge; a vertex on exactly two such crease edges (boundary or
non-manifold) takes the boundary rule along them; a vertex on one or more than two crease edges, a pinched
vertex (two or more fans of faces meeting only there) and an unreferenced vertex stay where they are.
Degenerate faces (a repeated corner) and duplicated faces are split like the others.

Sharp features (optional, after Hoppe et al. 1994): with ``crease_angle`` the manifold edges whose dihedral
angle exceeds it are creases too: their new vertices are midpoints, a vertex on two of them takes the
boundary rule along them, a corner (three or more) stays, and a dart (one sharp edge ending at a vertex)
keeps the interior rule. The halves of a sharp edge stay sharp at every level, so a cube stays a cube.

New faces keep the orientation of their parent and the output is conforming: ``V' = V + E``,
``F' = 4 F``, ``E' = 2 E + 3 F`` per level. The edge table is built once; each later level's table, face
edges and vertex rules follow from the parent's (rebuilt only for faces with a repeated corner).

All rules are linear, so each level is a sparse matrix and the composed ``stencil`` (N', N) maps any point
attribute ``a`` of the input onto the output as ``stencil @ a`` (rows sum to 1, every weight >= 0).
Without the stencil (``stencil=False``, and :func:`loop_subdivide`, which carries the point attributes as
extra columns level by level) a numba kernel applies the rules directly. More than :data:`MAX_FACES`
output faces, or a stencil estimated above :data:`MAX_STENCIL_ENTRIES` weights, is refused up front.

:func:`adaptive_refine_arrays` refines only where a per-vertex value, averaged over each face, exceeds a
threshold, by red-green refinement (Bank, Sherman and Weiser 1983): marked faces split 1-to-4 (red); a
face with two or three split edges is split red too, repeated until no face has two split edges; a face
with exactly one split edge is bisected from that edge's midpoint to its opposite corner (green). No
hanging nodes or T-junctions are left. ``smooth=True`` uses Loop's edge rule for every new vertex (the
boundary rule on crease edges) and Loop's vertex rules for the old vertices whose faces are all split red
(their one-ring fully refined); the other old vertices, those on the transition to the unrefined part,
stay where they are so that the coarse faces they share keep their shape. Where the whole mesh is marked
this is exactly one level of Loop subdivision. ``smooth=False`` places every new vertex at its edge's
midpoint and moves nothing, so the output lies on the input's faces. ``levels`` repeats the refinement on
the result, with the values interpolated by the level's stencil; a green half, and every red quarter of
one, is split red instead of being bisected when a later level splits one of its edges (the closure goes
on from it), so no triangle is bisected twice and (with ``smooth=False``) the smallest angle stays that of one
green bisection of the input's faces (red quarters are similar to their parent).

:func:`transfer_attributes` gives each vertex of a target mesh the point attributes of the source at its
closest point on the source surface, interpolated barycentrically in the source triangle there.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from splatview.algorithms.core.datasets import DatasetError, TriangleMesh
from splatview.algorithms.core.progress import CancelToken, ProgressFn, report
from splatview.algorithms.core.validate import integer
from splatview.algorithms.core.validate import threshold as threshold_value
from splatview.algorithms.mesh import _subdivide as _k
from splatview.algorithms.mesh.common import barycentric_weights, dihedral_angles, edge_table, mesh_arrays, result_mesh
from splatview.algorithms.mesh.curvature import curvature_arrays
from splatview.algorithms.reconstruct.metrics import TriangleBvh

__all__ = ["loop_arrays", "loop_subdivide", "adaptive_refine_arrays", "adaptive_refine", "transfer_attributes",
           "loop_beta", "curvature_magnitude", "MAX_FACES", "MAX_LEVELS", "MAX_STENCIL_ENTRIES"]

#: the most faces a subdivision may produce; more is refused before anything is allocated
MAX_FACES = 50_000_000
#: the most levels one call may ask for
MAX_LEVELS = 12
#: a composed Loop stencil of more (estimated) entries is refused; ``stencil=False`` still subdivides
MAX_STENCIL_ENTRIES = 200_000_000

_INTERIOR, _CREASE, _FIXED = 0, 1, 2


def loop_beta(n: np.ndarray) -> np.ndarray:
    """Loop's weight of each ring neighbour of an interior vertex of valence ``n``.

    Parameters
    ----------
    n : (K,) int array
        Valences (>= 1).

    Returns
    -------
    (K,) float64
        ``(1/n) (5/8 - (3/8 + cos(2 pi / n) / 4)^2)``; the vertex keeps ``1 - n beta``.
    """
    n = np.maximum(np.asarray(n, np.float64), 1.0)
    return (0.625 - (0.375 + 0.25 * np.cos(2.0 * np.pi / n)) ** 2) / n


# ----------------------------------------------------------------------------------------------------------
# topology of one level


class _Topology:
    """Faces with their edges (any order), each edge's face count, and what rule each vertex takes."""

    __slots__ = ("n", "faces", "edges", "face_edges", "count", "vclass", "valence")

    def __init__(self, n, faces, edges, face_edges, count, vclass, valence):
        self.n, self.faces, self.edges, self.face_edges, self.count = n, faces, edges, face_edges, count
        self.vclass, self.valence = vclass, valence

    @classmethod
    def build(cls, faces: np.ndarray, n: int, *, vertices=None, crease_angle=None, sharp_pairs=None) -> "_Topology":
        """From the edge table; manifold edges whose dihedral angle exceeds ``crease_angle`` (or listed in
        ``sharp_pairs``) are sharp: their ``count`` is set to 0 so that every rule treats them as creases."""
        t = edge_table(faces, n)
        edges, fe, count = t.edges, t.face_edges, t.face_count.copy()
        fans = _fans(faces, n, fe, count)
        if crease_angle is not None:
            count[np.nan_to_num(dihedral_angles(vertices, faces, t), nan=0.0) > crease_angle] = 0
        if sharp_pairs is not None and len(sharp_pairs):
            lo, hi = sharp_pairs.min(axis=1), sharp_pairs.max(axis=1)
            keys = lo * n + hi
            count[np.isin(edges[:, 0] * n + edges[:, 1], keys) & (count == 2)] = 0
        crease = count != 2
        crease_count = np.bincount(edges[crease].ravel(), minlength=n)
        sharp_count = np.bincount(edges[count == 0].ravel(), minlength=n)
        valence = np.bincount(edges.ravel(), minlength=n)
        vclass = np.full(n, _FIXED, np.int8)
        vclass[crease_count == 2] = _CREASE
        # smooth: no crease edge, or one sharp edge ending here (a dart); one fan of faces
        smooth = ((crease_count == 0) | ((crease_count == 1) & (sharp_count == 1))) & (valence > 0) & (fans == 1)
        vclass[smooth] = _INTERIOR
        return cls(n, faces, edges, fe, count, vclass, valence)

    def sharp_halves(self) -> np.ndarray:
        """(K, 2) the ends of the halves of the sharp edges after a split (for rebuilding the next table)."""
        e = np.flatnonzero(self.count == 0)
        mid = self.n + e
        return np.concatenate([np.stack([self.edges[e, 0], mid], 1), np.stack([mid, self.edges[e, 1]], 1)])

    def refined(self, faces_only: bool = False) -> "_Topology":
        """The topology after one 1-to-4 split of every face (no edge table rebuilt); with ``faces_only``
        just the faces."""
        n, f, e, fe, count = self.n, self.faces, self.edges, self.face_edges, self.count
        m, ne = len(f), len(e)
        faces = _quarters(f, n + fe)
        if faces_only:
            return _Topology(n + ne, faces, None, None, None, None, None)
        # without repeated corners: every child's edges follow from its parent's
        new_v = n + np.arange(ne, dtype=np.int64)
        edges = np.empty((2 * ne + 3 * m, 2), np.int64)
        edges[0:2 * ne:2, 0], edges[0:2 * ne:2, 1] = e[:, 0], new_v
        edges[1:2 * ne:2, 0], edges[1:2 * ne:2, 1] = new_v, e[:, 1]
        inner = edges[2 * ne:].reshape(m, 3, 2)                       # (m0, m1), (m1, m2), (m2, m0)
        inner[:, :, 0] = n + fe
        inner[:, :, 1] = n + fe[:, [1, 2, 0]]
        # the half of edge fe[:, k] at corner j: 2 e + (e's high end is that corner)
        hi_end = e[fe, 1] == f                                        # (M, 3): corner c is the high end of edge c
        lo_half = 2 * fe + hi_end                                     # half of edge c at corner c
        hi_end2 = e[fe, 1] == f[:, [1, 2, 0]]
        hi_half = 2 * fe + hi_end2                                    # half of edge c at corner c + 1
        i0 = 2 * ne + 3 * np.arange(m, dtype=np.int64)
        fe2 = np.empty((m, 4, 3), np.int64)
        fe2[:, 0, 0], fe2[:, 0, 1], fe2[:, 0, 2] = lo_half[:, 0], i0 + 2, hi_half[:, 2]
        fe2[:, 1, 0], fe2[:, 1, 1], fe2[:, 1, 2] = lo_half[:, 1], i0, hi_half[:, 0]
        fe2[:, 2, 0], fe2[:, 2, 1], fe2[:, 2, 2] = lo_half[:, 2], i0 + 1, hi_half[:, 1]
        fe2[:, 3, 0], fe2[:, 3, 1], fe2[:, 3, 2] = i0, i0 + 1, i0 + 2
        count2 = np.empty(2 * ne + 3 * m, np.int64)
        count2[0:2 * ne:2] = count
        count2[1:2 * ne:2] = count
        count2[2 * ne:] = 2
        crease = count != 2
        vclass = np.concatenate([self.vclass, np.where(crease, _CREASE, _INTERIOR).astype(np.int8)])
        valence = np.concatenate([self.valence, np.where(crease, 2 + 2 * count, 6)])
        return _Topology(n + ne, faces, edges, fe2.reshape(-1, 3), count2, vclass, valence)


def _quarters(f: np.ndarray, mid: np.ndarray) -> np.ndarray:
    """The four children of each face (a, b, c) with midpoints (m0, m1, m2) of edges ab, bc, ca:
    (a, m0, m2), (b, m1, m0), (c, m2, m1), (m0, m1, m2)."""
    out = np.empty((len(f), 4, 3), np.int64)
    out[:, :3, 0] = f
    out[:, :3, 1] = mid
    out[:, :3, 2] = mid[:, [2, 0, 1]]
    out[:, 3] = mid
    return out.reshape(-1, 3)


def _fans(faces: np.ndarray, n: int, fe: np.ndarray, count: np.ndarray) -> np.ndarray:
    """How many fans of faces (connected through the edges at the vertex) meet at each vertex."""
    m = len(faces)
    if m == 0:
        return np.zeros(n, np.int64)
    flat = faces.ravel()
    half = fe.ravel()
    order = np.argsort(half, kind="stable")
    starts = np.searchsorted(half[order], np.flatnonzero(count == 2))
    h1, h2 = order[starts], order[starts + 1]                        # the two corner-edges of each manifold edge
    nxt1 = 3 * (h1 // 3) + (h1 % 3 + 1) % 3
    nxt2 = 3 * (h2 // 3) + (h2 % 3 + 1) % 3
    same = flat[h1] == flat[h2]                                       # the two faces disagree in orientation
    p = np.concatenate([h1, nxt1])
    q = np.concatenate([np.where(same, h2, nxt2), np.where(same, nxt2, h2)])
    g = sp.coo_matrix((np.ones(len(p), np.int8), (p, q)), shape=(3 * m, 3 * m))
    _, labels = connected_components(g, directed=False)
    _, first = np.unique(labels, return_index=True)
    return np.bincount(flat[first], minlength=n)


def _vertex_rows(topo: _Topology, active: np.ndarray | None):
    """COO triplets of the vertex rules; ``active`` (None: all) marks the vertices that move."""
    n, e, count, vclass = topo.n, topo.edges, topo.count, topo.vclass
    if active is not None:
        vclass = np.where(active, vclass, _FIXED).astype(np.int8)
    beta = np.where(vclass == _INTERIOR, loop_beta(topo.valence), 0.0)
    self_w = np.where(vclass == _INTERIOR, 1.0 - topo.valence * beta, np.where(vclass == _CREASE, 0.75, 1.0))
    r = np.concatenate([e[:, 0], e[:, 1]])
    c = np.concatenate([e[:, 1], e[:, 0]])
    ec = np.concatenate([count, count])
    cr = vclass[r]
    w = np.where(cr == _INTERIOR, beta[r], np.where((cr == _CREASE) & (ec != 2), 0.125, 0.0))
    keep = w != 0.0
    idx = np.arange(n, dtype=np.int64)
    return (np.concatenate([idx, r[keep]]), np.concatenate([idx, c[keep]]), np.concatenate([self_w, w[keep]]))


def _edge_rows(topo: _Topology, row_of_edge: np.ndarray, smooth: bool = True):
    """COO triplets of the edge rules for the edges with ``row_of_edge >= 0``."""
    e, count, f, fe = topo.edges, topo.count, topo.faces, topo.face_edges
    sel = np.flatnonzero(row_of_edge >= 0)
    rows = row_of_edge[sel]
    inner = count[sel] == 2
    wend = np.where(inner, 0.375, 0.5) if smooth else np.full(len(sel), 0.5)
    r = [rows, rows]
    c = [e[sel, 0], e[sel, 1]]
    w = [wend, wend]
    if smooth:
        half = fe.ravel()
        hr = row_of_edge[half]
        opp = f[:, [2, 0, 1]].ravel()                                # the corner opposite edge c -> c+1
        ok = (hr >= 0) & (count[half] == 2)
        r.append(hr[ok])
        c.append(opp[ok])
        w.append(np.full(int(ok.sum()), 0.125))
    return np.concatenate(r), np.concatenate(c), np.concatenate(w)


def _csr(rows, cols, w, shape) -> sp.csr_matrix:
    s = sp.csr_matrix((w, (rows, cols)), shape=shape)
    s.sum_duplicates()
    return s


def _loop_level(topo: _Topology) -> sp.csr_matrix:
    """The (N + E, N) matrix of one Loop level."""
    n, ne = topo.n, len(topo.edges)
    beta = np.where(topo.vclass == _INTERIOR, loop_beta(topo.valence), 0.0)
    indptr, indices, data = _k.loop_level_csr(n, topo.edges, topo.count, topo.faces, topo.face_edges, topo.vclass,
                                              beta)
    return sp.csr_matrix((data, indices, indptr), shape=(n + ne, n))


def _crease_angle(angle, who: str) -> float | None:
    if angle is None:
        return None
    a = threshold_value(f"{who}: crease_angle", angle)
    if not 0.0 <= a < 180.0:
        raise DatasetError(f"{who}: crease_angle must be in [0, 180) degrees, got {angle!r}")
    return a


def _check_levels(levels, n_faces: int, who: str, factor: int = 4) -> int:
    k = integer(f"{who}: levels", levels, lo=0, hi=MAX_LEVELS)
    if n_faces * factor ** k > MAX_FACES:
        raise DatasetError(f"{who}: {k} levels would make {n_faces * factor ** k:,} faces from {n_faces:,}; "
                           f"at most {MAX_FACES:,} are allowed")
    return k


def _loop(V, F, levels, columns, want_stencil, crease_angle, progress, cancel):
    """Loop levels on (V, F): positions and extra float columns level by level (by the sparse level
    matrices when the stencil is composed, else by the kernel), the stencil composed when asked; also each
    output face's input face."""
    report(progress, cancel, 0.0, "Loop subdivision: edges")
    topo = _Topology.build(F, len(V), vertices=V, crease_angle=crease_angle)
    degenerate = bool(((F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0])).any())
    data = np.ascontiguousarray(np.hstack([V] + columns) if columns else V)
    stencil = sp.identity(len(V), format="csr") if want_stencil else None
    parent = np.arange(len(F), dtype=np.int64)
    for lev in range(levels):
        step = 1.0 / levels
        report(progress, cancel, lev * step, f"Loop level {lev + 1} of {levels}")
        if want_stencil:
            s = _loop_level(topo)
            report(progress, cancel, (lev + 0.3) * step, f"Loop level {lev + 1} of {levels}: stencil")
            data = s @ data
            stencil = s @ stencil
            report(progress, cancel, (lev + 0.5) * step, f"Loop level {lev + 1} of {levels}: stencil")
        else:
            beta = np.where(topo.vclass == _INTERIOR, loop_beta(topo.valence), 0.0)
            data = _k.loop_apply(topo.edges, topo.count, topo.faces, topo.face_edges, topo.vclass, beta, data)
        report(progress, cancel, (lev + 0.6) * step, f"Loop level {lev + 1} of {levels}: faces")
        parent = np.repeat(parent, 4)
        last = lev == levels - 1
        sharp = topo.sharp_halves() if degenerate and not last else None
        topo = topo.refined(faces_only=last or degenerate)
        if degenerate and not last:                                   # the derived edge table assumes 3 corners
            topo = _Topology.build(topo.faces, topo.n, sharp_pairs=sharp)
    if want_stencil:
        stencil.sum_duplicates()
    report(progress, cancel, 1.0, "Loop subdivision done")
    return data, topo.faces, stencil, parent


def loop_arrays(V, F, levels: int = 1, *, crease_angle: float | None = None, stencil: bool = True,
                progress: ProgressFn | None = None, cancel: CancelToken | None = None
                ) -> tuple[np.ndarray, np.ndarray, sp.csr_matrix | None]:
    """Loop subdivision of a triangle mesh, ``levels`` times.

    Parameters
    ----------
    V : (N, 3) float array
        Vertices (finite).
    F : (M, 3) int array
        Triangles (M >= 1); any orientation is kept face by face.
    levels : int
        Subdivision levels in [0, :data:`MAX_LEVELS`]; ``M * 4**levels`` may not exceed :data:`MAX_FACES`.
    crease_angle : float, optional
        Degrees in [0, 180): manifold edges of the input whose dihedral angle exceeds it are kept sharp
        (boundary rules along them, see the module notes). None: the four rules only.
    stencil : bool
        Whether to compose and return the stencil (False returns None and saves its time and memory; an
        estimate over :data:`MAX_STENCIL_ENTRIES` weights is refused).
    progress, cancel
        Progress callback and cancel token (checked once per level).

    Returns
    -------
    vertices : (N', 3) float64
        The N input vertices (moved) first, then one per edge of each level.
    faces : (4**levels * M, 3) int64
        Face f of a level becomes faces 4f..4f+3 of the next (three corner triangles, then the middle one).
    stencil : scipy.sparse.csr_matrix (N', N) float64 or None
        ``vertices = stencil @ V``; any point attribute ``a`` of the input maps to ``stencil @ a``.

    Raises
    ------
    DatasetError
        Non-finite vertices, bad indices, no faces, ``levels`` not an integer in range or too many faces.
    """
    V, F = mesh_arrays((V, F), who="loop_arrays")
    k = _check_levels(levels, len(F), "loop_arrays")
    entries = 6 * len(F) * 4 ** k                  # about 12 per output vertex, half a vertex per output face
    if stencil and k > 0 and entries > MAX_STENCIL_ENTRIES:
        raise DatasetError(f"loop_arrays: the stencil of {k} levels on {len(F):,} faces would hold about "
                           f"{entries:,} weights (at most {MAX_STENCIL_ENTRIES:,}); pass stencil=False")
    ca = _crease_angle(crease_angle, "loop_arrays")
    out, faces, s, _ = _loop(V, F, k, [], bool(stencil), ca, progress, cancel)
    return out, faces, s


def _attribute_columns(mesh: TriangleMesh, names=None):
    """The point attributes (and colors) of a mesh as float64 column blocks, and how to cast them back."""
    items = [(name, np.asarray(a)) for name, a in mesh.point_data.items() if names is None or name in names]
    if mesh.colors is not None and (names is None or "colors" in names):
        items.append((None, np.asarray(mesh.colors)))
    cols, specs = [], []
    for name, a in items:
        flat = a.reshape(len(a), -1).astype(np.float64)
        specs.append((name, a.dtype, a.shape[1:], flat.shape[1]))
        cols.append(flat)
    return cols, specs


def _cast_back(block: np.ndarray, specs) -> tuple[dict, np.ndarray | None]:
    pd, colors, at = {}, None, 0
    for name, dtype, tail, width in specs:
        v = block[:, at:at + width]
        at += width
        if np.issubdtype(dtype, np.integer) or np.issubdtype(dtype, np.bool_):
            info = np.iinfo(dtype) if np.issubdtype(dtype, np.integer) else None
            v = np.rint(v)
            if info is not None:
                v = np.clip(v, info.min, info.max)
        v = v.astype(dtype).reshape((len(v),) + tuple(tail))
        if name is None:
            colors = v
        else:
            pd[name] = v
    return pd, colors


def _result(mesh: TriangleMesh, V, F, block, specs, parent) -> TriangleMesh:
    pd, colors = _cast_back(block, specs)
    cd = {name: np.asarray(a)[parent] for name, a in mesh.cell_data.items()}
    return result_mesh(mesh, V, F, attributes={"point_data": pd, "colors": colors}, cell_data=cd)


def loop_subdivide(mesh: TriangleMesh, levels: int = 1, *, crease_angle: float | None = None,
                   progress: ProgressFn | None = None, cancel: CancelToken | None = None) -> TriangleMesh:
    """Loop subdivision of a TriangleMesh with its attributes.

    Parameters
    ----------
    mesh : TriangleMesh
        The input (open, closed or non-manifold; see the module notes).
    levels : int
        Subdivision levels in [0, :data:`MAX_LEVELS`], at most :data:`MAX_FACES` faces in the result.
    crease_angle : float, optional
        Sharp edges above this dihedral angle in degrees (as :func:`loop_arrays`).
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    TriangleMesh
        ``4**levels`` times the faces; point attributes and colors interpolated with the subdivision
        stencil (integers rounded), cell attributes copied from the parent face, vertex normals recomputed
        when the input had normals.

    Raises
    ------
    DatasetError
        As :func:`loop_arrays`.
    """
    if not isinstance(mesh, TriangleMesh):
        raise DatasetError(f"loop_subdivide: expected a TriangleMesh, got {type(mesh).__name__}")
    V, F = mesh_arrays(mesh, who="loop_subdivide")
    k = _check_levels(levels, len(F), "loop_subdivide")
    cols, specs = _attribute_columns(mesh)
    ca = _crease_angle(crease_angle, "loop_subdivide")
    data, faces, _, parent = _loop(V, F, k, cols, False, ca, progress, cancel)
    return _result(mesh, data[:, :3], faces, data[:, 3:], specs, parent)


# ----------------------------------------------------------------------------------------------------------
# adaptive refinement


def _closure(red: np.ndarray, fe: np.ndarray, n_edges: int, green: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Red faces and split edges after the red closure: no face is left with two split edges, and no face
    of a green lineage (``green``) with one (it is split red rather than bisected again)."""
    marked = np.zeros(n_edges, bool)
    marked[fe[red].ravel()] = True
    half = fe.ravel()
    order = np.argsort(half, kind="stable")
    starts = np.zeros(n_edges + 1, np.int64)
    np.cumsum(np.bincount(half, minlength=n_edges), out=starts[1:])
    fresh = np.flatnonzero(marked)
    while len(fresh):
        # faces on the edges marked last round
        lens = starts[fresh + 1] - starts[fresh]
        pos = np.repeat(starts[fresh] - np.cumsum(np.concatenate([[0], lens[:-1]])), lens) + np.arange(lens.sum())
        cand = np.unique(order[pos] // 3)
        cand = cand[~red[cand]]
        k = marked[fe[cand]].sum(axis=1)
        grow = cand[(k >= 2) | (green[cand] & (k >= 1))]
        if not len(grow):
            break
        red[grow] = True
        ge = fe[grow].ravel()
        fresh = np.unique(ge[~marked[ge]])
        marked[fresh] = True
    return red, marked


def _adaptive_level(V, F, values, thr, smooth, green_in, who, tick, crease_angle=None, sharp_pairs=None):
    n = len(V)
    topo = _Topology.build(F, n, vertices=V, crease_angle=crease_angle, sharp_pairs=sharp_pairs)
    tick(0.2, "red-green closure")
    fe = topo.face_edges
    red = values[F].mean(axis=1) > thr
    red, marked = _closure(red, fe, len(topo.edges), green_in)
    tick(0.5, "splitting")
    k = marked[fe].sum(axis=1)
    red = k == 3
    green = k == 1
    n_red, n_green = int(red.sum()), int(green.sum())
    m_out = len(F) + 3 * n_red + n_green
    if m_out > MAX_FACES:
        raise DatasetError(f"{who}: the refinement would make {m_out:,} faces; at most {MAX_FACES:,} are allowed")
    row = np.full(len(topo.edges), -1, np.int64)
    row[marked] = n + np.arange(int(marked.sum()), dtype=np.int64)
    n_out = n + int(marked.sum())
    # old vertices move (smooth) only where all their faces split red
    if smooth:
        unsplit = np.zeros(n, bool)
        unsplit[F[~red].ravel()] = True
        vr, vc, vw = _vertex_rows(topo, ~unsplit)
    else:
        idx = np.arange(n, dtype=np.int64)
        vr, vc, vw = idx, idx, np.ones(n)
    er, ec, ew = _edge_rows(topo, row, smooth)
    s = _csr(np.concatenate([vr, er]), np.concatenate([vc, ec]), np.concatenate([vw, ew]), (n_out, n))
    # faces: unsplit, green halves, red quarters
    keep = np.flatnonzero(k == 0)
    g = np.flatnonzero(green)
    c0 = np.argmax(marked[fe[g]], axis=1)                             # the split edge c0 -> c0+1
    a = F[g, c0]
    b = F[g, (c0 + 1) % 3]
    c = F[g, (c0 + 2) % 3]
    mg = row[fe[g, c0]]
    r = np.flatnonzero(red)
    mid = row[fe[r]]
    quarters = _quarters(F[r], mid)
    halves = np.stack([np.stack([a, mg, c], 1), np.stack([mg, b, c], 1)], 1).reshape(-1, 3)
    faces = np.concatenate([F[keep], halves, quarters])
    parent = np.concatenate([keep, np.repeat(g, 2), np.repeat(r, 4)])
    # green halves and everything red-split from them are never bisected (only split red)
    green_out = np.concatenate([green_in[keep], np.ones(2 * len(g), bool), np.repeat(green_in[r], 4)])
    # sharp edges of the result: the halves of the split ones, the others as they are
    se = np.flatnonzero(topo.count == 0)
    split = marked[se]
    a, b, mid = topo.edges[se, 0], topo.edges[se, 1], row[se]
    sharp_out = np.concatenate([np.stack([a[~split], b[~split]], 1), np.stack([a[split], mid[split]], 1),
                                np.stack([mid[split], b[split]], 1)])
    return s, faces, parent, green_out, sharp_out


def _adaptive(V, F, values, thr, levels, smooth, columns, want_stencil, who, progress, cancel, crease_angle=None):
    data = np.hstack([V, values[:, None]] + columns)
    stencil = sp.identity(len(V), format="csr") if want_stencil else None
    parent = np.arange(len(F), dtype=np.int64)
    faces = F
    green = np.zeros(len(F), bool)
    sharp = None
    for lev in range(levels):
        def tick(frac, msg, lev=lev):
            report(progress, cancel, (lev + frac) / levels, f"refinement level {lev + 1} of {levels}: {msg}")

        tick(0.0, "edges")
        s, faces_new, par, green_new, sharp = _adaptive_level(data[:, :3], faces, data[:, 3], thr, smooth, green,
                                                              who, tick, crease_angle if lev == 0 else None, sharp)
        if len(faces_new) == len(faces):
            break                                                     # nothing above the threshold
        data = s @ data
        if want_stencil:
            stencil = s @ stencil
        parent = parent[par]
        faces, green = faces_new, green_new
    report(progress, cancel, 1.0, "refinement done")
    return data, faces, stencil, parent


def _check_values(values, n: int, who: str) -> np.ndarray:
    try:
        v = np.asarray(values, np.float64)
    except (TypeError, ValueError):
        raise DatasetError(f"{who}: values must be a numeric array") from None
    if v.ndim == 2 and v.shape[1] == 1:
        v = v[:, 0]
    if v.shape != (n,):
        raise DatasetError(f"{who}: values must have one number per vertex, shape ({n},), got {v.shape}")
    if not np.isfinite(v).all():
        raise DatasetError(f"{who}: values must be finite (vertex {int(np.flatnonzero(~np.isfinite(v))[0])} is not)")
    return v


def adaptive_refine_arrays(V, F, values, threshold: float, *, levels: int = 1, smooth: bool = True,
                           crease_angle: float | None = None, progress: ProgressFn | None = None,
                           cancel: CancelToken | None = None
                           ) -> tuple[np.ndarray, np.ndarray, sp.csr_matrix]:
    """Red-green refinement of the faces whose value exceeds a threshold, kept conforming.

    Parameters
    ----------
    V : (N, 3) float array
        Vertices (finite).
    F : (M, 3) int array
        Triangles (M >= 1).
    values : (N,) float array
        A value per vertex; a face's value is the mean of its three corners'.
    threshold : float
        Faces whose value is above it are split (with the red closure and green bisections that keep
        the mesh conforming); ±inf allowed, NaN refused.
    levels : int
        Repetitions in [0, :data:`MAX_LEVELS`], the values interpolated onto each result; stops early
        when nothing is above the threshold.
    smooth : bool
        Loop's rules for the new vertices and for the old vertices whose one-ring is fully refined
        (True), or midpoints with the old vertices fixed (False).
    crease_angle : float, optional
        With ``smooth``: input edges above this dihedral angle (degrees) stay sharp, as in
        :func:`loop_arrays`.
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    vertices : (N', 3) float64
        The input vertices first (moved where smoothed), then the new ones.
    faces : (M', 3) int64
        Unsplit faces keep their orientation, as do the halves and quarters of split ones.
    stencil : scipy.sparse.csr_matrix (N', N) float64
        ``vertices = stencil @ V``; a point attribute ``a`` maps to ``stencil @ a``.

    Raises
    ------
    DatasetError
        Bad arrays, values not one finite number per vertex, NaN threshold, bad ``levels``, or a result
        over :data:`MAX_FACES` faces.
    """
    who = "adaptive_refine_arrays"
    V, F = mesh_arrays((V, F), who=who)
    v = _check_values(values, len(V), who)
    thr = threshold_value(f"{who}: threshold", threshold)
    if thr is None:
        raise DatasetError(f"{who}: threshold must be a number, got None")
    k = integer(f"{who}: levels", levels, lo=0, hi=MAX_LEVELS)
    ca = _crease_angle(crease_angle, who)
    data, faces, s, _ = _adaptive(V, F, v, thr, k, bool(smooth), [], True, who, progress, cancel, ca)
    return data[:, :3], faces, s


def curvature_magnitude(V, F) -> np.ndarray:
    """The larger absolute principal curvature at each vertex, from the mean and Gaussian curvature of
    :func:`~splatview.algorithms.mesh.curvature.curvature_arrays` (Meyer et al.: cotangent Laplacian,
    angle defect over mixed areas; boundary vertices take their interior neighbours' values).

    Parameters
    ----------
    V : (N, 3) float array
    F : (M, 3) int array

    Returns
    -------
    (N,) float64
        ``|H| + sqrt(max(H^2 - K, 0))`` (1 / radius on a sphere, 1 / r on a cylinder of radius r).
    """
    H, K = curvature_arrays(V, F)
    return np.abs(H) + np.sqrt(np.maximum(H * H - K, 0.0))


def adaptive_refine(mesh: TriangleMesh, by: str = "curvature", threshold: float | None = None, levels: int = 1, *,
                    smooth: bool = True, crease_angle: float | None = None, progress: ProgressFn | None = None,
                    cancel: CancelToken | None = None) -> TriangleMesh:
    """Refine a TriangleMesh where its curvature or a point scalar is above a threshold.

    Parameters
    ----------
    mesh : TriangleMesh
        The input.
    by : str
        ``"curvature"`` (the larger absolute principal curvature, :func:`curvature_magnitude`, in 1 / the
        mesh's length unit) or the name of a point attribute (a vector attribute by its length).
    threshold : float
        Faces whose mean corner value is above it are split.
    levels : int
        Repetitions in [0, :data:`MAX_LEVELS`].
    smooth : bool
        Loop's rules (True) or midpoints on the input's faces (False); see :func:`adaptive_refine_arrays`.
    crease_angle : float, optional
        Sharp edges above this dihedral angle in degrees (with ``smooth``).
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    TriangleMesh
        Point attributes and colors interpolated with the refinement stencil (integers rounded), cell
        attributes copied from the parent face, normals recomputed when the input had normals.

    Raises
    ------
    DatasetError
        An unknown attribute, a missing or NaN threshold, and as
        :func:`adaptive_refine_arrays`.
    """
    who = "adaptive_refine"
    if not isinstance(mesh, TriangleMesh):
        raise DatasetError(f"{who}: expected a TriangleMesh, got {type(mesh).__name__}")
    V, F = mesh_arrays(mesh, who=who)
    if by == "curvature":
        values = curvature_magnitude(V, F)
    elif isinstance(by, str) and by in mesh.point_data:
        a = np.asarray(mesh.point_data[by], np.float64)
        values = a if a.ndim == 1 else np.linalg.norm(a.reshape(len(a), -1), axis=1)
    else:
        names = ", ".join(sorted(mesh.point_data)) or "none"
        raise DatasetError(f"{who}: by must be 'curvature' or a point attribute (the mesh has: {names}), got {by!r}")
    if threshold is None:
        raise DatasetError(f"{who}: a threshold is needed")
    thr = threshold_value(f"{who}: threshold", threshold)
    v = _check_values(values, len(V), who)
    k = integer(f"{who}: levels", levels, lo=0, hi=MAX_LEVELS)
    cols, specs = _attribute_columns(mesh)
    ca = _crease_angle(crease_angle, who)
    data, faces, _, parent = _adaptive(V, F, v, thr, k, bool(smooth), cols, False, who, progress, cancel, ca)
    return _result(mesh, data[:, :3], faces, data[:, 4:], specs, parent)


# ----------------------------------------------------------------------------------------------------------
# attribute transfer


def transfer_attributes(source_mesh: TriangleMesh, target_mesh: TriangleMesh, names=None, *,
                        progress: ProgressFn | None = None, cancel: CancelToken | None = None) -> TriangleMesh:
    """The target mesh with the source's point attributes at its vertices, each interpolated barycentrically
    at the vertex's closest point on the source surface.

    Parameters
    ----------
    source_mesh : TriangleMesh
        Holds the attributes (at least one face).
    target_mesh : TriangleMesh
        Receives them (a refined or remeshed version of the source, or any mesh near it).
    names : str or sequence of str, optional
        Point attributes to transfer; ``"colors"`` names the source's colors. None: every point attribute
        and the colors.
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    TriangleMesh
        The target's points, faces, normals and cell attributes; its point attributes with the transferred
        ones added (replacing those of the same name); the source's colors when transferred. Integer
        attributes are rounded.

    Raises
    ------
    DatasetError
        Not TriangleMeshes, a source without faces, or a name the source does not hold.
    """
    who = "transfer_attributes"
    if not isinstance(source_mesh, TriangleMesh) or not isinstance(target_mesh, TriangleMesh):
        raise DatasetError(f"{who}: expected two TriangleMeshes, got {type(source_mesh).__name__} and "
                           f"{type(target_mesh).__name__}")
    Vs, Fs = mesh_arrays(source_mesh, who=f"{who}: source")
    if names is not None:
        names = [names] if isinstance(names, str) else list(names)
        for name in names:
            if name == "colors":
                if source_mesh.colors is None:
                    raise DatasetError(f"{who}: the source mesh has no colors")
            elif name not in source_mesh.point_data:
                have = ", ".join(sorted(source_mesh.point_data)) or "none"
                raise DatasetError(f"{who}: the source mesh has no point attribute {name!r} (it has: {have})")
    cols, specs = _attribute_columns(source_mesh, names)
    pd = dict(target_mesh.point_data)
    colors = target_mesh.colors
    if cols:
        P = np.asarray(target_mesh.points, np.float64)
        _, face, closest = TriangleBvh(Vs, Fs).query(P, progress, cancel)
        tri = Fs[face]
        w = barycentric_weights(closest, Vs[tri[:, 0]], Vs[tri[:, 1]], Vs[tri[:, 2]])
        src = np.hstack(cols)
        block = np.einsum("kc,kcj->kj", w, src[tri])
        got, got_colors = _cast_back(block, specs)
        pd.update(got)
        if got_colors is not None:
            colors = got_colors
    return TriangleMesh(target_mesh.points, target_mesh.faces, normals=target_mesh.normals, colors=colors,
                        point_data=pd, cell_data=target_mesh.cell_data)

"""Vertex-removal decimation (Schroeder, Zarge and Lorensen 1992): vertices are removed one at a time in
order of a local error and the hole each leaves is re-triangulated; the output's vertices are a subset of
the input's, so point attributes are carried through the vertex map.

**Classification.** A vertex whose faces do not form one disk (a closed fan) or one half-disk (a fan on
the boundary) is *complex* and never removed (non-manifold edges, pinched fans, degenerate faces, more
than :data:`~splatview.algorithms.mesh._decimate.CAP` faces, and the neighbours of such a crowded
vertex). Interior edges whose dihedral angle exceeds ``feature_angle`` are *feature edges*, judged on the
current mesh each time a vertex is evaluated (as VTK's ``vtkDecimatePro`` does), so creases the input
has stay sharp and edges that only look sharp on a coarse mesh are judged again. A vertex on no feature
edge is *simple*; one on exactly two is an *interior edge* vertex; one on one or more than two is a
*corner* and is kept; a boundary vertex on a feature edge is a corner too. On meshes with many sharp
edges (low-polygon models) the corners can stop the removals before the target: a larger
``feature_angle`` lets more vertices go.

**Error.** Simple: the distance to the average plane of its faces (area-weighted normal through the
area-weighted centroid). Boundary and interior edge: the distance to the line through its two boundary
(resp. feature) neighbours. The errors are not accumulated (as in the paper): ``max_error`` bounds each
removal's local error, in the mesh's units.

**Removal.** Vertices are taken from a priority queue (a binary heap with lazy deletion); after each
removal the errors of the loop's vertices are recomputed and pushed again. The loop around the vertex is
re-triangulated by recursive loop splitting: among the split lines through two non-adjacent loop
vertices, those whose plane (through the line and the average plane's normal) leaves the two halves of the
loop strictly on opposite sides; the best by aspect (least distance of a loop vertex to the split plane
over the split's length, at least :data:`ASPECT_MIN`); then each half recursively. An interior edge
vertex's loop is split first along its two feature neighbours, so the feature line stays an edge, and
each half is split on its own average plane. A boundary vertex's chain is closed by the edge between its
boundary neighbours. A removal is refused when some loop cannot be split, when a new triangle's normal
does not agree with the (half's) average plane normal (no flips), when a new edge exists already or a new
triangle duplicates a face (no non-manifold edges: the topology is kept, a closed manifold keeps its Euler
characteristic), or when a vertex would get more than ``CAP`` faces. A refused vertex is tried again when
its neighbourhood changes.

The removals stop at the face target (each removal takes away two faces, one on the boundary, so the
target is met to within two faces unless no admissible removal remains: then the result has more faces
than asked for) or when the least error in the queue exceeds ``max_error``.

Input handling: non-finite vertices, out-of-range indices, no faces, a target fraction outside (0, 1],
a face count below 1, a negative or non-finite ``max_error``, a ``feature_angle`` outside [0, 180]: a
:class:`DatasetError`. Vertices that no face uses are dropped from the output.
"""
from __future__ import annotations

import math

import numpy as np

from splatview.algorithms.core.datasets import DatasetError, TriangleMesh
from splatview.algorithms.core.progress import CancelToken, ProgressFn, report
from splatview.algorithms.core.validate import nonnegative_number
from splatview.algorithms.mesh import _decimate as _k
from splatview.algorithms.mesh.common import carry_attributes, edge_table, mesh_arrays, result_mesh, target_face_count

__all__ = ["decimate_arrays", "decimate", "ASPECT_MIN"]

#: the least aspect (distance of a loop vertex to the split plane over the split length) of a split
ASPECT_MIN = 0.01
_CHUNK = 4096           # removals between two progress reports


class _State:
    """The dynamic mesh of the removal kernels."""

    def __init__(self, v: np.ndarray, f: np.ndarray, feature_angle: float, envelope: bool):
        n, m = len(v), len(f)
        self.v = np.ascontiguousarray(v, np.float64)
        self.f = np.ascontiguousarray(f, np.int64).copy()
        self.falive = np.ones(m, bool)
        cap = _k.CAP
        fixed = np.zeros(n, bool)
        deg = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])
        fixed[f[deg].ravel()] = True
        counts = np.bincount(f.ravel(), minlength=n)
        over = counts > cap
        corner = f.ravel()
        order = np.argsort(corner, kind="stable")
        offs = np.zeros(n + 1, np.int64)
        np.cumsum(counts, out=offs[1:])
        rank = np.arange(3 * m) - offs[corner[order]]
        keep = rank < cap
        self.vf = np.full((n, cap), -1, np.int64)
        self.vf[corner[order][keep], rank[keep]] = (order // 3)[keep]
        self.vfn = np.minimum(counts, cap).astype(np.int64)
        table = edge_table(f, n)
        e = table.edges
        fixed[e[table.nonmanifold].ravel()] = True
        if over.any():                      # too many faces to track: the vertex and its neighbours stay
            fixed[over] = True
            hit = over[e[:, 0]] | over[e[:, 1]]
            fixed[e[hit].ravel()] = True
        self.cosf = math.cos(math.radians(feature_angle))
        self.fixed = fixed
        self.valive = counts > 0
        self.version = np.zeros(n, np.int64)
        hcap = 8 * n + 64
        self.hk = np.empty(hcap)
        self.hv = np.empty(hcap, np.int64)
        self.hver = np.empty(hcap, np.int64)
        self.st = np.zeros(6, np.int64)
        self.st[1] = m
        self.envelope = envelope
        _k.init_queue(self.v, self.f, self.vf, self.vfn, self.cosf, self.fixed, self.valive,
                      self.version, self.hk, self.hv, self.hver, self.st, envelope)

    def run(self, target_faces, max_error, budget, env=None) -> int:
        if env is None:
            z1 = np.zeros(1, np.int64)
            args = (np.zeros((1, 9)), np.zeros((1, 6)), z1, z1, z1, z1, np.zeros((1, 9)), z1, z1, z1, z1, z1, 1.0,
                    z1, np.zeros((1, 3), np.int64), np.zeros((1, 3)), z1, z1)
        else:
            args = env.args()
        return int(_k.run(self.v, self.f, self.falive, self.vf, self.vfn, self.cosf, self.fixed,
                          self.valive, self.version, self.hk, self.hv, self.hver, self.st, int(target_faces),
                          float(max_error), ASPECT_MIN, int(budget), self.envelope, *args))

    @property
    def n_faces(self) -> int:
        return int(self.st[1])

    def result(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        f = self.f[self.falive]
        used = np.zeros(len(self.v), bool)
        used[f.ravel()] = True
        kept = np.flatnonzero(used)
        remap = np.full(len(self.v), -1, np.int64)
        remap[kept] = np.arange(len(kept))
        return self.v[kept], remap[f], kept


def _drive(state: _State, target: int, max_error: float, progress, cancel, what: str, chunk: int, env=None):
    start = state.n_faces
    span = max(1, start - target)
    while True:
        report(progress, cancel, (start - state.n_faces) / span, what)
        r = state.run(target, max_error, chunk, env)
        if r == 1 or (r == 2 and not env.grow(state.st[5])):
            break
    report(progress, cancel, 1.0, what)


def _check_angle(feature_angle) -> float:
    try:
        a = float(feature_angle)
    except (TypeError, ValueError):
        raise DatasetError(f"decimate: feature_angle must be a number of degrees, got {feature_angle!r}") from None
    if not (0.0 <= a <= 180.0):
        raise DatasetError(f"decimate: feature_angle must lie in [0, 180] degrees, got {feature_angle!r}")
    return a


def decimate_arrays(vertices: np.ndarray, triangles: np.ndarray, *, target: float | None = None,
                    faces: int | None = None, max_error: float | None = None, feature_angle: float = 30.0,
                    progress: ProgressFn | None = None,
                    cancel: CancelToken | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Decimate a triangle mesh by vertex removal (see the module notes).

    Parameters
    ----------
    vertices : (N, 3) float array
    triangles : (M, 3) int array
    target : float, optional
        Fraction of the faces to keep, in (0, 1].
    faces : int, optional
        Face count to reach. Neither this nor ``target``: half the faces, or
        as many removals as ``max_error`` allows when it is given.
    max_error : float, optional
        Largest local error (distance to the average plane or feature line) of a removal, in the mesh's
        units.
    feature_angle : float
        Dihedral angle in degrees above which an edge is a feature edge.
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    vertices : (K, 3) float64
        A subset of the input vertices.
    faces : (L, 3) int64
    vertex_map : (K,) int64
        The input index of each output vertex (ascending).
    """
    v, f = mesh_arrays((vertices, triangles), who="decimate")
    angle = _check_angle(feature_angle)
    me = math.inf if max_error is None else nonnegative_number("decimate: max_error", max_error)
    if max_error is not None and target is None and faces is None:
        goal = 1
    else:
        goal = target_face_count(len(f), target=target, faces=faces, who="decimate")
    report(progress, cancel, 0.0, "classifying vertices")
    state = _State(v, f, angle, False)
    _drive(state, goal, me, progress, cancel, "removing vertices", _CHUNK)
    return state.result()


def decimate(mesh: TriangleMesh, target: float | None = None, faces: int | None = None, *,
             max_error: float | None = None, feature_angle: float = 30.0, progress: ProgressFn | None = None,
             cancel: CancelToken | None = None) -> TriangleMesh:
    """Vertex-removal decimation of a mesh; point attributes and colors follow the kept vertices.

    Parameters
    ----------
    mesh : TriangleMesh
    target : float, optional
        Fraction of the faces to keep, in (0, 1].
    faces : int, optional
        Face count to reach.
    max_error : float, optional
        Largest local error of a removal, in the mesh's units.
    feature_angle : float
        Dihedral angle in degrees above which an edge is a feature edge.
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    TriangleMesh
        Vertices a subset of the input's, with their attributes.
    """
    if not isinstance(mesh, TriangleMesh):
        raise DatasetError(f"decimate: expected a TriangleMesh, got {type(mesh).__name__}")
    v, f, kept = decimate_arrays(mesh.points, mesh.faces, target=target, faces=faces, max_error=max_error,
                                 feature_angle=feature_angle, progress=progress, cancel=cancel)
    return result_mesh(mesh, v, f, attributes=carry_attributes(mesh, kept))

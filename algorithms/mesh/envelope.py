"""Simplification envelopes (Cohen, Varshney, Manocha, Turk, Weber, Agarwal, Brooks and Wright 1996):
vertex removal under the guarantee that the output stays within a distance ``epsilon`` of the input,
both ways (the Hausdorff distance between the two surfaces is at most ``epsilon``).

Cohen et al. bound the output between an inner and an outer offset surface at -/+ epsilon / 2 along the
vertex normals and accept a vertex removal only when the new triangles do not cross them. Offsets along
normals are not an exact envelope where the curvature radius is below epsilon / 2 (they fold), and the
offset test alone does not bound the distance from the input to the output, so here a removal is accepted
only when three tests pass:

1. **envelope**: the new triangles' edge midpoints and centroids lie between the offsets: in the prism
   of an input triangle spanned by its corners moved by -/+ epsilon / 2 along their (area-weighted) vertex
   normals (some t in [-1, 1] puts the point in the triangle of corners ``V_i + t eps/2 n_i``: the roots
   of a cubic in t), tried on the nearest input triangle and those around its corners. A point in such
   a prism is within epsilon / 2 of the input. This is Cohen's test on sample points of the new triangles,
   not on whole triangles; the next two tests carry the guarantee;
2. **output to input**: each new triangle is cut into pieces (midpoint subdivision, at most
   :data:`~splatview.algorithms.mesh._envelope.MAX_DEPTH` levels) until all three corners of each piece
   are within epsilon of one input triangle (the distance to a triangle is a convex function, so the whole
   piece is then within epsilon of it) or the largest corner distance plus the longest side over sqrt 3
   (the farthest a point of a triangle is from its nearest corner) is at most epsilon (the distance to
   the surface is 1-Lipschitz). This bounds every point of the output, not only samples;
3. **input to output**, exact by the same convexity: the input's triangles are kept as *pieces*, each
   owned by one output face within epsilon of all three of its corners (so of the whole piece). The
   pieces owned by the removed faces must each find a new triangle or a face on the patch's border within
   epsilon of its corners, which becomes its owner; a piece no single triangle covers (it straddles a new
   edge) is split in four, up to :data:`~splatview.algorithms.mesh._envelope.MAX_INPUT_DEPTH` times.

Tests 1 and 2 query the input through its bounding-volume hierarchy
(:class:`~splatview.algorithms.reconstruct.metrics.TriangleBvh`, built once). Vertices are tried in the
order of the decimation error (:mod:`~splatview.algorithms.mesh.decimate`; corners may go too when the
envelope allows it), neighbours re-queued after each removal, until no removal is admissible, the face
target is met or the piece pool (:data:`MAX_PIECES`) is full. The topology checks of the decimation apply
(no flips, no new non-manifold edges, a closed manifold keeps its Euler characteristic), and the vertices
are a subset of the input's. Both bounds are conservative: a removal the tests cannot prove admissible
(too many pieces, a split too deep) is refused.

Input handling: non-finite vertices, out-of-range indices, no faces, an ``epsilon`` that is not a finite
number > 0, a target outside (0, 1] or a face count below 1: a :class:`DatasetError`.
"""
from __future__ import annotations

import math

import numpy as np

from splatview.algorithms.core.datasets import DatasetError, TriangleMesh
from splatview.algorithms.core.progress import CancelToken, ProgressFn, report
from splatview.algorithms.core.validate import positive_number
from splatview.algorithms.mesh.common import (
    carry_attributes,
    mesh_arrays,
    result_mesh,
    target_face_count,
    vertex_normals,
)
from splatview.algorithms.mesh.decimate import _drive, _State
from splatview.algorithms.reconstruct.metrics import TriangleBvh

__all__ = ["envelope_arrays", "simplify_envelope", "MAX_PIECES", "FEATURE_ANGLE"]

#: at most this many input pieces (the simplification stops when the pool is full)
MAX_PIECES = 1 << 21
_ATTEMPT = 1 << 15      # input pieces one removal may gather and split (at least; an eighth of the faces)
#: creases above this dihedral angle are split along (as in the decimation); the envelope decides the rest
FEATURE_ANGLE = 30.0
_CHUNK = 256


class _Pieces:
    """The input's triangles as pieces (split where needed), each owned by one output face within epsilon of
    all its corners, in lists per output face; the pool grows on demand up to :data:`MAX_PIECES`."""

    def __init__(self, v: np.ndarray, f: np.ndarray, eps: float):
        m = len(f)
        self.order, self.tri, self.box, self.left, self.right, self.start, self.count = TriangleBvh(v, f).nodes
        self.fin = np.ascontiguousarray(f, np.int64)
        self.nh = vertex_normals(v, f) * (0.5 * eps)           # the offsets at -/+ epsilon / 2
        counts = np.bincount(f.ravel(), minlength=len(v))
        self.in_off = np.zeros(len(v) + 1, np.int64)
        np.cumsum(counts, out=self.in_off[1:])
        self.in_ids = (np.argsort(f.ravel(), kind="stable") // 3).astype(np.int64)
        attempt = max(_ATTEMPT, m // 8)
        cap = m + 2 * attempt
        self.pc = np.zeros((cap, 9))
        self.pc[:m] = v[f].reshape(m, 9)
        self.depth = np.zeros(cap, np.int64)
        self.owner = np.full(cap, -1, np.int64)
        self.owner[:m] = np.arange(m)
        self.next = np.full(cap, -1, np.int64)
        self.head = np.arange(m, dtype=np.int64)
        self.gs = np.empty(attempt, np.int64)
        self.eps = eps

    def args(self) -> tuple:
        return (self.tri, self.box, self.left, self.right, self.start, self.count, self.pc, self.depth, self.owner,
                self.head, self.next, self.gs, self.eps, self.order, self.fin, self.nh, self.in_off, self.in_ids)

    def grow(self, used: int) -> bool:
        cap = len(self.pc)
        if cap >= MAX_PIECES:
            return False
        new = min(MAX_PIECES, 2 * cap)
        self.pc = np.concatenate([self.pc, np.zeros((new - cap, 9))])
        self.depth = np.concatenate([self.depth, np.zeros(new - cap, np.int64)])
        self.owner = np.concatenate([self.owner, np.full(new - cap, -1, np.int64)])
        self.next = np.concatenate([self.next, np.full(new - cap, -1, np.int64)])
        return True


def envelope_arrays(vertices: np.ndarray, triangles: np.ndarray, epsilon: float, *, target: float | None = None,
                    faces: int | None = None, progress: ProgressFn | None = None,
                    cancel: CancelToken | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Simplify a mesh by vertex removal while its Hausdorff distance to the input stays within ``epsilon``
    (see the module notes).

    Parameters
    ----------
    vertices : (N, 3) float array
    triangles : (M, 3) int array
    epsilon : float
        Largest distance between the output and the input surface, in the mesh's units (> 0).
    target : float, optional
        Fraction of the faces to stop at, in (0, 1].
    faces : int, optional
        Face count to stop at. Neither: simplify until no removal is admissible.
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
    v, f = mesh_arrays((vertices, triangles), who="simplify_envelope")
    eps = positive_number("simplify_envelope: epsilon", epsilon)
    if target is None and faces is None:
        goal = 1
    else:
        goal = target_face_count(len(f), target=target, faces=faces, who="simplify_envelope")
    report(progress, cancel, 0.0, "input pieces")
    env = _Pieces(v, f, eps * (1.0 - 1e-7))
    report(progress, cancel, 0.02, "classifying vertices")
    state = _State(v, f, FEATURE_ANGLE, True)
    state.st[5] = len(f)                    # pieces in use: the input triangles
    _drive(state, goal, math.inf, progress, cancel, "removing vertices inside the envelope", _CHUNK, env)
    return state.result()


def simplify_envelope(mesh: TriangleMesh, epsilon: float, *, target: float | None = None, faces: int | None = None,
                      progress: ProgressFn | None = None, cancel: CancelToken | None = None) -> TriangleMesh:
    """Simplification envelopes of a mesh: the output is within ``epsilon`` of the input both ways; point
    attributes and colors follow the kept vertices.

    Parameters
    ----------
    mesh : TriangleMesh
    epsilon : float
        Largest distance between the output and the input, in the mesh's units (> 0).
    target : float, optional
        Fraction of the faces to stop at, in (0, 1].
    faces : int, optional
        Face count to stop at.
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    TriangleMesh
        Vertices a subset of the input's, with their attributes.
    """
    if not isinstance(mesh, TriangleMesh):
        raise DatasetError(f"simplify_envelope: expected a TriangleMesh, got {type(mesh).__name__}")
    v, f, kept = envelope_arrays(mesh.points, mesh.faces, epsilon, target=target, faces=faces, progress=progress,
                                 cancel=cancel)
    return result_mesh(mesh, v, f, attributes=carry_attributes(mesh, kept))

"""Simplification envelopes (Cohen, Varshney, Manocha, Turk, Weber, Agarwal, Brooks and Wright 1996):
vertex removal under the guarantee that the output stays within a distance ``epsilon`` of the input,
both ways (the Hausdorff distance between the two surfaces is at most ``epsilon``).

Cohen et al. bound the output between an inner and an outer offset surface at -/+ epsilon / 2 along the
vertex normals and accept a vertex removal only when the new triangles do not cross them. Offsets along
normals are not an exact envelope where the curvature radius is below epsilon / 2 (they fold) and the
offset test alone does not bound the distance from the input to the output, so here a removal is accepted
only when three tests pass, each exact or conservative:

1. **envelope**: the new triangles' edge midpoints and centroids are within epsilon / 2 of the input
   surface (the region the -/+ epsilon / 2 offsets bound, measured as exact distances to the input
   triangles, so without the folds);
2. **output to input**: each new triangle is cut into pieces (midpoint subdivision, at most
   :data:`~splatview.algorithms.mesh._envelope.MAX_DEPTH` levels) until all three corners of each piece
   are within epsilon of one input triangle; the distance to a triangle is a convex function, so the whole
   piece is then within epsilon of it. This bounds every point of the output, not only samples;
3. **input to output**: the input surface carries samples (its vertices and, on each triangle, a
   barycentric lattice fine enough that every point of the triangle is within ``h <= epsilon / 4`` of a
   sample: a triangle of longest side ``l`` has every point within ``l / sqrt 3`` of a corner), each owned
   by one output face within ``epsilon - h`` of it. The samples owned by the removed faces must each find
   a new triangle or a face on the patch's border within ``epsilon - h``, which becomes their owner. By the
   triangle inequality every input point is then within epsilon of the output.

The input triangles tests 1 and 2 look at are those near the patch: the input triangles of the samples the
removed faces own and of the loop's vertices, and their neighbours in the input (a nearer triangle outside
that set would only make a refused removal admissible). Vertices are tried in the order of the
decimation error (:mod:`~splatview.algorithms.mesh.decimate`; corners may go too when the envelope allows
it), neighbours re-queued after each removal, until no removal is admissible or the face target is met.
The topology checks of the decimation apply (no flips, no new non-manifold edges, a closed manifold keeps
its Euler characteristic), and the vertices are a subset of the input's.

Input handling: non-finite vertices, out-of-range indices, no faces, an ``epsilon`` that is not a finite
number > 0, a target outside (0, 1] or a face count below 1, or an ``epsilon`` so small against the
input's edges that the samples would exceed :data:`MAX_SAMPLES`: a :class:`DatasetError`.
"""
from __future__ import annotations

import math

import numpy as np

from splatview.algorithms.core.datasets import DatasetError, TriangleMesh
from splatview.algorithms.core.progress import CancelToken, ProgressFn, report
from splatview.algorithms.mesh.common import carry_attributes, mesh_arrays, result_mesh, target_face_count
from splatview.algorithms.mesh.decimate import _drive, _State
from splatview.algorithms.reconstruct.metrics import TriangleBvh

__all__ = ["envelope_arrays", "simplify_envelope", "MAX_SAMPLES", "FEATURE_ANGLE"]

#: at most this many samples of the input surface
MAX_SAMPLES = 20_000_000
#: creases above this dihedral angle are split along (as in the decimation); the envelope decides the rest
FEATURE_ANGLE = 30.0
_CHUNK = 1024


def _samples(v: np.ndarray, f: np.ndarray, spacing: float):
    """Surface samples (vertices once, lattice points of each triangle) covering every input point within
    the returned radius, each with its input triangle."""
    e = np.stack([np.linalg.norm(v[f[:, 1]] - v[f[:, 0]], axis=1), np.linalg.norm(v[f[:, 2]] - v[f[:, 1]], axis=1),
                  np.linalg.norm(v[f[:, 0]] - v[f[:, 2]], axis=1)], axis=1)
    longest = e.max(axis=1)
    k = np.maximum(1, np.ceil(longest / (math.sqrt(3.0) * spacing))).astype(np.int64)
    extra = (k + 1) * (k + 2) // 2 - 3
    if int(extra.sum()) + len(v) > MAX_SAMPLES:
        return None
    used = np.zeros(len(v), bool)
    used[f.ravel()] = True
    vid = np.flatnonzero(used)
    first_face = np.full(len(v), -1, np.int64)
    first_face[f[::-1].ravel()] = np.repeat(np.arange(len(f))[::-1], 3)
    pts = [v[vid]]
    owner = [first_face[vid]]
    for kk in np.unique(k[k > 1]):
        faces = np.flatnonzero(k == kk)
        ij = [(i, j) for i in range(kk + 1) for j in range(kk + 1 - i) if (i, j) not in ((0, 0), (kk, 0), (0, kk))]
        b = np.array(ij, np.float64) / kk                       # weights of corners 1 and 2
        w0 = 1.0 - b.sum(axis=1)
        tri = f[faces]
        p = (w0[None, :, None] * v[tri[:, 0]][:, None, :] + b[None, :, 0, None] * v[tri[:, 1]][:, None, :]
             + b[None, :, 1, None] * v[tri[:, 2]][:, None, :])
        pts.append(p.reshape(-1, 3))
        owner.append(np.repeat(faces, len(ij)))
    radius = float((longest / (k * math.sqrt(3.0))).max())
    return np.ascontiguousarray(np.concatenate(pts)), np.concatenate(owner).astype(np.int64), radius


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
    try:
        eps = float(epsilon)
    except (TypeError, ValueError):
        raise DatasetError(f"simplify_envelope: epsilon must be a number, got {epsilon!r}") from None
    if not (eps > 0.0 and math.isfinite(eps)):
        raise DatasetError(f"simplify_envelope: epsilon must be a finite distance > 0, got {epsilon!r}")
    if target is None and faces is None:
        goal = 1
    else:
        goal = target_face_count(len(f), target=target, faces=faces, who="simplify_envelope")
    report(progress, cancel, 0.0, "sampling the input")
    got = _samples(v, f, eps / 4.0)
    if got is None:
        raise DatasetError(f"simplify_envelope: epsilon {eps:g} is too small for this mesh's edges (the input "
                           f"would need more than {MAX_SAMPLES} samples)")
    s, sface, h = got
    eps_in = eps * (1.0 - 1e-7)
    tol_a = eps_in - h
    m = len(f)
    order = np.argsort(sface, kind="stable")
    snext = np.full(len(s), -1, np.int64)
    same = sface[order[1:]] == sface[order[:-1]]
    snext[order[:-1][same]] = order[1:][same]
    shead = np.full(m, -1, np.int64)
    starts = np.ones(len(order), bool)
    starts[1:] = ~same
    shead[sface[order[starts]]] = order[starts]
    _, tri, box, left, right, start, count = TriangleBvh(v, f).nodes
    env = (tri, box, left, right, start, count, s, shead, snext, np.empty(len(s), np.int64), eps_in, tol_a)
    report(progress, cancel, 0.02, "classifying vertices")
    state = _State(v, f, FEATURE_ANGLE, True)
    if tol_a > 0:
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

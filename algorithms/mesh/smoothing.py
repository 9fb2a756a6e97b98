"""Mesh smoothing by explicit diffusion of the vertex positions (Telea 8.4): uniform and cotangent
Laplacian, Taubin's lambda|mu filter, and curvature-weighted diffusion that keeps creases.

Every method runs passes ``x_i <- x_i + s_i (sum_j w_ij x_j - x_i)`` (Jacobi: all vertices from the previous
pass) with weights ``w_ij`` over the ring of vertex i that sum to 1, precomputed once from the input in
compressed rows; the passes run in a numba kernel, in chunks between progress reports.

Methods
-------
``"laplacian"``
    Uniform weights ``1 / valence``, step ``s_i = k`` (the diffusivity). Shrinks the mesh.
``"cotan"``
    Cotangent weights ``(cot a_ij + cot b_ij) / 2`` of the input (Desbrun et al. 1999), negative ones (opposite
    angles summing to more than 180 degrees) clamped to zero, each row normalised to sum 1 (a row with no
    positive weight falls back to uniform weights); step ``k``. Moves vertices along the normal more than
    within the surface, so the sampling is kept better than by the uniform Laplacian.
``"taubin"``
    Taubin's (1995) non-shrinking filter: each iteration is a pass with ``lambda = k`` followed by a pass
    with ``mu < -lambda``; by default ``mu = 1 / (k_PB - 1 / lambda)`` with the pass-band frequency
    ``k_PB = 0.03`` (:data:`TAUBIN_PASS_BAND`; ``k = 0.5`` gives ``mu = -0.508``). Uniform weights. Taubin
    recommends k_PB in [0.01, 0.1]; the frequencies below k_PB are amplified slightly by every iteration
    (at most by ``1 + (lambda + mu)^2 / (4 lambda |mu|)``), so with k_PB = 0.1 (Open3D's default is 0.11)
    a coarse closed mesh inflates by 1.4-2.2% of its volume over 100 iterations; 0.03 keeps that under
    1% (fandisk +0.3%, a noisy 5k-face sphere +0.6%).
``"curvature"``
    Curvature-weighted diffusion: uniform weights, and the step of vertex i is ``k / (1 + (c_i / c_0)^2)``
    with ``c_i = |H_i| * l`` the magnitude of the low-pass-filtered mean curvature made dimensionless by the
    mean edge length ``l`` and ``c_0 =`` :data:`CURVATURE_SCALE`. ``H`` is the cotangent mean curvature of
    the input (:func:`~splatview.algorithms.mesh.curvature.curvature_arrays`) averaged over the ring
    :data:`CURVATURE_FILTER` times (signed, so that noise averages out while creases, whose curvature has one
    sign along them, stay). Flat and noisy regions diffuse at nearly ``k``; creases and corners of CAD parts
    hardly move. The diffusivities are computed once, from the input: re-estimating them from the smoothed
    surface lets the creases erode faster (their curvature drops, so their diffusivity rises). Like the
    uniform Laplacian it shrinks curved regions over many iterations.

Boundary
--------
``"fixed"``: vertices on boundary edges do not move. ``"smooth"``: a vertex on exactly two boundary edges
moves by the 1-D Laplacian of the boundary curve (the mean of its two boundary neighbours, same step), so
the boundary is smoothed along itself and a planar boundary stays in its plane; other boundary vertices
(where boundary loops touch) stay fixed. Vertices on non-manifold edges and vertices on no face never
move. One iteration of ``"taubin"`` is two passes (lambda then mu), as in Open3D and VTK.
"""
from __future__ import annotations

import numpy as np

from splatview.algorithms.core.datasets import DatasetError, TriangleMesh
from splatview.algorithms.core.progress import CancelToken, ProgressFn, report
from splatview.algorithms.core.validate import finite_number, integer
from splatview.algorithms.mesh import _smoothing as _k
from splatview.algorithms.mesh.common import carry_attributes, mesh_arrays, result_mesh
from splatview.algorithms.mesh.curvature import corner_cotangents, curvature_arrays

__all__ = ["smooth_arrays", "smooth", "SMOOTHING_METHODS", "BOUNDARY_MODES", "TAUBIN_PASS_BAND", "MAX_ITERATIONS",
           "CURVATURE_SCALE", "CURVATURE_FILTER", "smoothing_weights"]

#: the smoothing methods
SMOOTHING_METHODS = ("laplacian", "cotan", "taubin", "curvature")
#: what happens at boundary vertices
BOUNDARY_MODES = ("fixed", "smooth")
#: Taubin's pass-band frequency k_PB, giving the default mu = 1 / (k_PB - 1 / lambda)
TAUBIN_PASS_BAND = 0.03
#: more iterations than this are refused
MAX_ITERATIONS = 100_000
#: dimensionless curvature |H| * mean edge length at which the curvature method halves the diffusivity
CURVATURE_SCALE = 0.05
#: ring averages of the signed mean curvature before its magnitude weighs the diffusivity
CURVATURE_FILTER = 2
_WORK_PER_CHUNK = 20_000_000     # weight entries visited between two progress reports (about 20 ms)


def _check(method, boundary, iterations, k, mu) -> tuple[str, str, int, float, float | None]:
    if not isinstance(method, str) or method not in SMOOTHING_METHODS:
        raise DatasetError(f"smooth: method must be one of {', '.join(SMOOTHING_METHODS)}, got {method!r}")
    if not isinstance(boundary, str) or boundary not in BOUNDARY_MODES:
        raise DatasetError(f"smooth: boundary must be one of {', '.join(BOUNDARY_MODES)}, got {boundary!r}")
    n_it = integer("smooth: iterations", iterations, lo=0, hi=MAX_ITERATIONS)
    kk = finite_number("smooth: k", k)
    if not 0.0 < kk <= 1.0:
        raise DatasetError(f"smooth: k (the diffusivity) must lie in (0, 1], got {k!r}")
    m = None
    if mu is not None:
        if method != "taubin":
            raise DatasetError(f"smooth: mu is a parameter of the taubin method, not of {method}")
        m = finite_number("smooth: mu", mu)
        if not -2.0 < m < 0.0:
            raise DatasetError(f"smooth: mu must lie in (-2, 0) (a negative, inflating step), got {mu!r}")
    return method, boundary, n_it, kk, m


def smoothing_weights(vertices: np.ndarray, faces: np.ndarray, *, method: str = "laplacian",
                      boundary: str = "fixed") -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The weights the smoothing passes use, in compressed rows, and which vertices move.

    Built from one sort of the directed keys ``i * N + j`` of every face edge in both directions: each
    distinct key is an entry (i, j) of the matrix and the length of its run is the number of faces on the
    edge (1 on the boundary, more than 2 where non-manifold).

    Parameters
    ----------
    vertices : (N, 3) float array
    faces : (M, 3) int array
    method : str
        ``"cotan"`` for clamped, normalised cotangent weights; any other method uses uniform weights.
    boundary : {"fixed", "smooth"}
        Boundary rule (module notes).

    Returns
    -------
    indptr : (N + 1,) int64
    indices : (nnz,) int64
        Ascending within each row.
    weights : (nnz,) float64
        Row i (``indices[indptr[i]:indptr[i + 1]]``) sums to 1; empty for vertices that do not move.
    movable : (N,) bool
        The vertices that move.
    """
    v, f = mesh_arrays((vertices, faces), who="smooth")
    n = len(v)
    a = f.ravel()
    b = f[:, [1, 2, 0]].ravel()
    keys = np.concatenate([a * n + b, b * n + a])
    if method == "cotan":
        half = 0.5 * corner_cotangents(v, f)[:, [2, 0, 1]].ravel()     # edge c -> c+1 is opposite corner c+2
        order = np.argsort(keys)
        keys = keys[order]
        vals = np.concatenate([half, half])[order]
    else:
        keys = np.sort(keys)
    first = np.empty(len(keys), bool)
    first[0] = True
    np.not_equal(keys[1:], keys[:-1], out=first[1:])
    starts = np.flatnonzero(first)
    count = np.diff(np.append(starts, len(keys)))
    uk = keys[starts]
    rows, cols = uk // n, uk % n
    if method == "cotan":
        w = np.maximum(np.add.reduceat(vals, starts), 0.0)
        flat = np.bincount(rows, weights=w, minlength=n) <= 1e-300   # no positive weight: uniform instead
        w[flat[rows]] = 1.0
    else:
        w = np.ones(len(uk))
    rim = np.zeros(n, bool)
    rim[rows[count == 1]] = True
    pinned = np.zeros(n, bool)
    pinned[rows[count > 2]] = True
    movable = np.zeros(n, bool)
    movable[a] = True
    movable &= ~pinned & ~rim
    sel = movable[rows] & (w > 0)
    if boundary == "smooth" and rim.any():
        curve = rim & ~pinned & (np.bincount(rows[count == 1], minlength=n) == 2)
        along = curve[rows] & (count == 1)
        w = np.where(along, 1.0, w)
        sel |= along
        movable |= curve
    rows, cols, w = rows[sel], cols[sel], w[sel]
    per_row = np.bincount(rows, minlength=n)
    movable &= per_row > 0
    indptr = np.zeros(n + 1, np.int64)
    np.cumsum(per_row, out=indptr[1:])
    w = w / np.bincount(rows, weights=w, minlength=n)[rows]
    return indptr, cols.astype(np.int64), w, movable


def _curvature_steps(v, f, indptr, indices, weights, movable, k, edge_len) -> np.ndarray:
    mean, _ = curvature_arrays(v, f)
    rows = np.repeat(np.arange(len(v)), np.diff(indptr))
    h = mean
    for _ in range(CURVATURE_FILTER):       # low-pass: ring averages of the signed curvature
        ring = np.bincount(rows, weights=weights * h[indices], minlength=len(v))
        h = np.where(np.diff(indptr) > 0, 0.5 * (h + ring), h)
    c = np.abs(h) * edge_len / CURVATURE_SCALE
    return np.where(movable, k / (1.0 + c * c), 0.0)


def smooth_arrays(vertices: np.ndarray, faces: np.ndarray, *, method: str = "laplacian", iterations: int = 10,
                  k: float = 0.5, mu: float | None = None, boundary: str = "fixed", progress: ProgressFn | None = None,
                  cancel: CancelToken | None = None) -> np.ndarray:
    """Smoothed vertex positions (see the module notes for the methods and the boundary rules).

    Parameters
    ----------
    vertices : (N, 3) float array
        Not modified.
    faces : (M, 3) int array
        M >= 1; the connectivity is not changed.
    method : {"laplacian", "cotan", "taubin", "curvature"}
    iterations : int
        In [0, :data:`MAX_ITERATIONS`] (a Taubin iteration is a lambda and a mu pass).
    k : float
        Diffusivity (Taubin's lambda), in (0, 1].
    mu : float, optional
        Taubin's inflating step, in (-2, 0); default from the pass band (:data:`TAUBIN_PASS_BAND`).
    boundary : {"fixed", "smooth"}
    progress, cancel
        Progress callback and cancel token (checked between chunks of passes).

    Returns
    -------
    (N, 3) float64
        The new positions; vertices that do not move keep their input coordinates exactly.

    Raises
    ------
    DatasetError
        Unknown method or boundary rule, iterations not an integer in range, k or mu out of range,
        non-finite vertices, bad faces.
    """
    method, boundary, n_it, kk, m = _check(method, boundary, iterations, k, mu)
    v, f = mesh_arrays((vertices, faces), who="smooth")
    x = np.array(v, np.float64, order="C", copy=True)
    if n_it == 0:
        return x
    report(progress, cancel, 0.0, "smoothing: weights")
    indptr, indices, weights, movable = smoothing_weights(v, f, method=method, boundary=boundary)
    if method == "taubin":
        if m is None:
            m = 1.0 / (TAUBIN_PASS_BAND - 1.0 / kk)
        steps = np.stack([np.where(movable, kk, 0.0), np.where(movable, m, 0.0)])
    else:
        steps = np.where(movable, kk, 0.0)[None, :]
    per_it = len(steps)
    chunk = max(1, _WORK_PER_CHUNK // max(1, len(indices) * per_it))
    if method == "curvature":
        edge_len = float(np.linalg.norm(v[f] - v[f[:, [1, 2, 0]]], axis=2).mean())
        steps = _curvature_steps(v, f, indptr, indices, weights, movable, kk, edge_len)[None, :]
    kernel_weights = weights if method == "cotan" else np.empty(0)     # uniform rows: the kernel takes the mean
    y = np.empty_like(x)
    done = 0
    while done < n_it:
        todo = min(chunk, n_it - done)
        where = _k.diffuse(indptr, indices, kernel_weights, steps, x, y, todo * per_it, 0)
        if where == 1:
            x, y = y, x
        done += todo
        report(progress, cancel, done / n_it, f"smoothing: {done} of {n_it} iterations")
    return x


def smooth(mesh: TriangleMesh, *, method: str = "laplacian", iterations: int = 10, k: float = 0.5,
           mu: float | None = None, boundary: str = "fixed", progress: ProgressFn | None = None,
           cancel: CancelToken | None = None) -> TriangleMesh:
    """A smoothed copy of a mesh: new positions (:func:`smooth_arrays`), the same faces, point attributes,
    colors and cell attributes unchanged, vertex normals recomputed when the input had normals.

    Parameters
    ----------
    mesh : TriangleMesh
    method, iterations, k, mu, boundary, progress, cancel
        As :func:`smooth_arrays`.

    Returns
    -------
    TriangleMesh

    Raises
    ------
    DatasetError
        As :func:`smooth_arrays`; not a TriangleMesh.
    """
    if not isinstance(mesh, TriangleMesh):
        raise DatasetError(f"smooth: expected a TriangleMesh, got {type(mesh).__name__}")
    v, f = mesh_arrays(mesh, who="smooth")
    x = smooth_arrays(v, f, method=method, iterations=iterations, k=k, mu=mu, boundary=boundary, progress=progress,
                      cancel=cancel)
    return result_mesh(mesh, x, f, attributes=carry_attributes(mesh), cell_data=mesh.cell_data)

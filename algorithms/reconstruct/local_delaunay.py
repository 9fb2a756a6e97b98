"""Local Delaunay fans (Linsen & Prautzsch 2001): a triangle mesh over the input points from per-point 2-D
Delaunay triangulations on tangent planes.

For every point: its ``k`` nearest neighbours are projected onto its tangent plane (PCA plane of the same
neighbourhood, :func:`~splatview.algorithms.points.normals.pca_tangent_planes`, or the given normals), and its
Delaunay fan among them is read off its Voronoi cell in that plane (the cell is the intersection of the
half-planes towards each projected neighbour, clipped to a square of half-size 0.9 times the distance to the
6th neighbour (at most the k-th); every cell edge is a Delaunay neighbour, consecutive edges a fan triangle,
and a triangle whose circumcentre lies outside the square — so that its empty circle is not known to be
empty — is not made).

Merging the fans (the documented rule for fans that disagree):

1. **Votes**: a triangle is kept when it is in the fans of at least ``MIN_VOTES`` = 2 of its 3 vertices.
2. **Non-manifold edges**: on an edge shared by more than two kept triangles, the two with the most votes
   (then the shortest longest edge) stay, the others go; repeated until no edge has more than two.
3. **Folds**: of two triangles on one edge that lie on the same side of it (overlapping), the one with fewer
   votes (then the longer) goes.
4. **Orientation**: breadth-first over the edges shared by exactly two triangles, each neighbour made to
   traverse the shared edge opposite to its parent.
5. **Outward per component**: with oriented input normals, the orientation that agrees with most of them
   (face normal against the mean normal of its corners); without, the one whose signed volume about the
   component's centroid is positive (outward on closed surfaces and on most open patches of them).
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from splatview.algorithms.core.datasets import Dataset, DatasetError, TriangleMesh
from splatview.algorithms.core.progress import CancelToken, ProgressFn, report
from splatview.algorithms.points.normals import fit_planes, knn_chunks
from splatview.algorithms.reconstruct._local_delaunay import local_fans, orient_bfs
from splatview.algorithms.reconstruct.common import cloud_arrays

__all__ = ["local_delaunay_arrays", "local_delaunay", "MIN_VOTES", "K_RANGE"]

#: a triangle is kept when the fans of at least this many of its vertices contain it
MIN_VOTES = 2
#: points per call of the fan kernel (progress and cancel are checked between calls)
FAN_CHUNK = 65536
#: rounds of adding single-vote triangles into holes
FILL_ROUNDS = 2
#: neighbours per fan accepted by :func:`local_delaunay_arrays`
K_RANGE = (4, 100)
#: the Voronoi cell is clipped to a square of half-size this many 6th-neighbour distances (at most the k-th
#: neighbour's distance), so the fans do not depend on k beyond the neighbours they can see
BOX_FACTOR = 0.9


def _check_k(k) -> int:
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)):
        raise DatasetError(f"local_delaunay: k must be an integer in [{K_RANGE[0]}, {K_RANGE[1]}], got {k!r}")
    if not K_RANGE[0] <= int(k) <= K_RANGE[1]:
        raise DatasetError(f"local_delaunay: k must be in [{K_RANGE[0]}, {K_RANGE[1]}], got {k}")
    return int(k)


def _edges(faces: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Undirected edge key (3F,) int64 of every face edge (edge c joins corners c and c + 1) and its direction
    (True when the lower-numbered vertex comes first)."""
    a = faces.astype(np.int64)
    u = a[:, [0, 1, 2]].reshape(-1)
    v = a[:, [1, 2, 0]].reshape(-1)
    return np.minimum(u, v) * n + np.maximum(u, v), u < v


def _resolve_nonmanifold(faces: np.ndarray, votes: np.ndarray, longest: np.ndarray, n: int) -> np.ndarray:
    """Mask of the faces kept after leaving at most two per edge (most votes, then shortest longest edge)."""
    keep = np.ones(len(faces), bool)
    for _ in range(10):
        idx = np.flatnonzero(keep)
        key, _ = _edges(faces[idx], n)
        order = np.argsort(key)
        ks = key[order]
        start = np.r_[0, np.flatnonzero(ks[1:] != ks[:-1]) + 1]
        cnt = np.diff(np.r_[start, len(ks)])
        crowded = np.repeat(cnt > 2, cnt)
        if not crowded.any():
            break
        sub = order[crowded]                      # the face edges on crowded edges
        fid = idx[sub // 3]
        o = np.lexsort((longest[fid], -votes[fid], key[sub]))
        ks2 = key[sub][o]
        st = np.r_[0, np.flatnonzero(ks2[1:] != ks2[:-1]) + 1]
        rank = np.arange(len(ks2)) - np.repeat(st, np.diff(np.r_[st, len(ks2)]))
        keep[fid[o][rank >= 2]] = False
    return keep


def _folds(points: np.ndarray, faces: np.ndarray, votes: np.ndarray, longest: np.ndarray) -> np.ndarray:
    """Mask of the faces to drop because they fold back over a neighbour: two faces on one edge whose third
    vertices lie on the same side of the edge (the triangles overlap); the one with fewer votes (then the
    longer longest edge) goes."""
    n = len(points)
    key, _ = _edges(faces, n)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    start = np.r_[0, np.flatnonzero(ks[1:] != ks[:-1]) + 1]
    cnt = np.diff(np.r_[start, len(ks)])
    pair = start[cnt == 2]
    e1, e2 = order[pair], order[pair + 1]
    f1, f2 = e1 // 3, e2 // 3
    a = faces.reshape(-1)[e1]
    b = faces.reshape(-1)[3 * f1 + (e1 % 3 + 1) % 3]
    c1 = faces.reshape(-1)[3 * f1 + (e1 % 3 + 2) % 3]
    fb = faces[f2]
    c2 = fb.sum(axis=1) - a - b           # the vertex of the second face off the edge
    pa, pb = points[a], points[b]
    t = pb - pa
    t /= np.maximum(np.linalg.norm(t, axis=1), 1e-300)[:, None]
    d1 = points[c1] - pa
    d2 = points[c2] - pa
    d1 -= np.einsum("ij,ij->i", d1, t)[:, None] * t
    d2 -= np.einsum("ij,ij->i", d2, t)[:, None] * t
    fold = np.einsum("ij,ij->i", d1, d2) > 0
    worse = np.where((votes[f1] < votes[f2]) | ((votes[f1] == votes[f2]) & (longest[f1] > longest[f2])), f1, f2)
    drop = np.zeros(len(faces), bool)
    drop[worse[fold]] = True
    return drop


def _orient(points: np.ndarray, faces: np.ndarray, normals: np.ndarray | None) -> tuple[np.ndarray, int]:
    """Consistently oriented faces, outward per component; and the number of pairs left inconsistent."""
    n = len(points)
    f = len(faces)
    key, fwd = _edges(faces, n)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    same = ks[1:] == ks[:-1]
    # edge keys occurring exactly twice pair their two faces
    cnt = np.diff(np.r_[0, np.flatnonzero(ks[1:] != ks[:-1]) + 1, len(ks)])
    single = np.repeat(cnt == 2, cnt)
    pair = np.flatnonzero(same & single[:-1])
    e1, e2 = order[pair], order[pair + 1]
    nbr = np.full(3 * f, -1, np.int64)
    rel = np.zeros(3 * f, bool)
    nbr[e1], nbr[e2] = e2 // 3, e1 // 3
    rel[e1] = rel[e2] = fwd[e1] == fwd[e2]     # same direction along the edge: one of them must flip
    flip, comp, conflicts = orient_bfs(nbr.reshape(f, 3), rel.reshape(f, 3))
    faces = np.where(flip[:, None], faces[:, [0, 2, 1]], faces)
    a, b, c = points[faces[:, 0]], points[faces[:, 1]], points[faces[:, 2]]
    fn = np.cross(b - a, c - a)
    nc = int(comp.max()) + 1 if f else 0
    if normals is not None:
        score = np.einsum("ij,ij->i", fn, normals[faces].sum(axis=1))
        score = np.sign(score)
    else:
        centre = np.stack([np.bincount(comp, (a + b + c)[:, i] / 3.0, nc) for i in range(3)], axis=1)
        centre /= np.maximum(np.bincount(comp, minlength=nc), 1)[:, None]
        a0, b0, c0 = a - centre[comp], b - centre[comp], c - centre[comp]
        score = np.einsum("ij,ij->i", a0, np.cross(b0, c0))
    inward = np.bincount(comp, score, nc) < 0
    faces = np.where(inward[comp][:, None], faces[:, [0, 2, 1]], faces)
    return faces, int(conflicts)


def local_delaunay_arrays(points, normals=None, *, k: int = 20, progress: ProgressFn | None = None,
                          cancel: CancelToken | None = None) -> np.ndarray:
    """Triangles over the input points from merged local Delaunay fans (see the module docstring).

    Parameters
    ----------
    points : (N, 3) array
        Finite samples, N >= 4 (exact duplicates get no triangles of their own).
    normals : (N, 3) array, optional
        Tangent-plane normals; oriented ones also orient the result (default: PCA of the k neighbours,
        unoriented, and components oriented by signed volume).
    k : int
        Neighbours projected onto each tangent plane, in :data:`K_RANGE` (10–50 is the useful range).
    progress : callable (fraction, message) -> None, optional
        Progress callback.
    cancel : CancelToken, optional
        Cancellation token.

    Returns
    -------
    (F, 3) int32
        Vertex indices into ``points``, consistently oriented per component.

    Raises
    ------
    DatasetError
        Wrong shape, NaN/inf points or normals, zero normals, fewer than 4 points, k out of range.
    """
    k = _check_k(k)
    p, nrm = cloud_arrays(points, normals, min_points=4, who="local_delaunay")
    n = len(p)
    kk = min(k, n - 1)
    tree = cKDTree(p)
    dist = np.empty((n, kk + 1))
    idx = np.empty((n, kk + 1), np.int64)
    for rows, d, i in knn_chunks(tree, p, kk, progress=progress, cancel=cancel, span=(0.0, 0.25)):
        dist[rows], idx[rows] = d, i
    report(progress, cancel, 0.25, "tangent planes")
    if nrm is None:     # the PCA tangent planes of the same neighbourhoods (the point included)
        _, plane, _ = fit_planes(p, idx)
    else:
        plane = nrm
    # drop the point itself (and exact duplicates, which would project onto it)
    idx = np.where(dist > 0, idx, -1)
    own = np.argsort(dist <= 0, axis=1, kind="stable")        # positive distances first, order kept
    idx = np.take_along_axis(idx, own, axis=1)[:, :kk]
    report(progress, cancel, 0.35, "local Delaunay fans")
    box = np.minimum(dist[:, -1], BOX_FACTOR * dist[:, min(6, kk)])
    plane = np.ascontiguousarray(plane, np.float64)
    idx = np.ascontiguousarray(idx, np.int64)
    box = np.ascontiguousarray(box, np.float64)
    parts = []
    for s0 in range(0, n, FAN_CHUNK):
        report(progress, cancel, 0.35 + 0.25 * s0 / n, "local Delaunay fans")
        parts.append(local_fans(p, plane, idx, box, s0, min(n, s0 + FAN_CHUNK)))
    tris = np.concatenate(parts)
    report(progress, cancel, 0.6, "merging fans")
    if len(tris) == 0:
        return np.zeros((0, 3), np.int32)
    srt = np.sort(tris, axis=1)
    if n < 2_000_000:
        key = (srt[:, 0] * n + srt[:, 1]) * n + srt[:, 2]
        _, first, inv, votes = np.unique(key, return_index=True, return_inverse=True, return_counts=True)
    else:
        _, first, inv, votes = np.unique(srt, axis=0, return_index=True, return_inverse=True, return_counts=True)
    cand = tris[first]
    e0 = np.linalg.norm(p[cand[:, 1]] - p[cand[:, 0]], axis=1)
    e1 = np.linalg.norm(p[cand[:, 2]] - p[cand[:, 1]], axis=1)
    e2 = np.linalg.norm(p[cand[:, 0]] - p[cand[:, 2]], axis=1)
    longest = np.maximum(np.maximum(e0, e1), e2)
    report(progress, cancel, 0.75, "resolving non-manifold edges")
    ok = np.flatnonzero(votes >= MIN_VOTES)
    ok = ok[_resolve_nonmanifold(cand[ok], votes[ok], longest[ok], n)]
    # holes: a single-vote triangle whose edges are all still open (in at most one kept triangle, at least one
    # in exactly one) is added; repeated while that closes more
    one = np.flatnonzero(votes == 1)
    k1, _ = _edges(cand[one], n)
    both = ok
    added = np.zeros(len(one), bool)
    for _ in range(FILL_ROUNDS):
        key, _ = _edges(cand[both], n)
        ukey, ucount = np.unique(key, return_counts=True)
        pos = np.minimum(np.searchsorted(ukey, k1), len(ukey) - 1)
        used = np.where(ukey[pos] == k1, ucount[pos], 0).reshape(-1, 3)
        fill = (used <= 1).all(axis=1) & (used == 1).any(axis=1) & ~added
        if not fill.any():
            break
        added |= fill
        both = np.concatenate([both, one[fill]])
        both = both[_resolve_nonmanifold(cand[both], votes[both], longest[both], n)]
    for _ in range(3):
        drop = _folds(p, cand[both], votes[both], longest[both])
        if not drop.any():
            break
        both = both[~drop]
    faces = cand[both]
    report(progress, cancel, 0.85, "orienting")
    faces, _ = _orient(p, faces, nrm)
    report(progress, cancel, 1.0, "done")
    return np.ascontiguousarray(faces, np.int32)


def local_delaunay(ds: Dataset, *, k: int = 20, progress: ProgressFn | None = None,
                   cancel: CancelToken | None = None) -> TriangleMesh:
    """A mesh over a cloud's points from merged local Delaunay fans.

    Parameters
    ----------
    ds : PointCloud (or any dataset with points)
        The samples; their normals (if any) give the tangent planes and the outward side.
    k : int
        Neighbours per fan, as :func:`local_delaunay_arrays`.
    progress : callable (fraction, message) -> None, optional
        Progress callback.
    cancel : CancelToken, optional
        Cancellation token.

    Returns
    -------
    TriangleMesh
        Vertices = the input points (their point attributes carried over), faces as
        :func:`local_delaunay_arrays`.

    Raises
    ------
    DatasetError
        As :func:`local_delaunay_arrays`.
    """
    pts, nrm = cloud_arrays(ds, min_points=4, who="local_delaunay")
    faces = local_delaunay_arrays(pts, nrm, k=k, progress=progress, cancel=cancel)
    pd = {name: v for name, v in ds.point_data.items() if name != "normals"}
    normals = None if nrm is None else nrm.astype(np.float32)
    return TriangleMesh(np.asarray(ds.points, np.float32), faces, normals=normals, point_data=pd)

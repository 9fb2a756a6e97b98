"""Segmentation and denoising of noisy, intersecting surfaces (Telea 8.6): triangles through each point's
neighbours give its local plane(s), the planes are clustered bottom-up into patches, points that only
belong to small patches are outliers, overlapping patches are flood-filled into surfaces, and every
surface is meshed on its own.

The steps of :func:`surface_patches_arrays`:

1. **Local planes from triangles.** For each point, its ``k`` nearest neighbours (the point itself left
   out) span ``PLANE_TRIANGLES`` triangles (fixed, seeded triples of neighbours; slivers skipped). Each
   triangle's plane is scored by the number of neighbours within ``tau`` of it; the best one is refitted
   by PCA of those inliers (twice). This is a RANSAC-like vote of the triangles' normals: unlike the PCA
   plane of the whole neighbourhood it ignores outliers and, where two surfaces cross, mostly picks one of
   them. A **second plane** is sought among the neighbours the first does not explain (near an
   intersection line, the other surface); it is kept when it has as many inliers as a plane needs
   (``k // 3``, at least 5) and differs from the first by more than ``angle``. A point *belongs* to each
   plane that passes within ``MEMBER_FACTOR * tau`` of it (the plane is fitted without the point, so an
   outlier off the surface belongs to none); each such plane is a graph node.
2. **Patches.** Nodes of neighbouring points are joined when their normals agree within ``angle`` and
   each point lies within ``tau`` of the other's plane. A node is *core* when its plane agrees within
   the core angle (``CORE_FACTOR`` times the median angle between neighbouring normals, clamped to
   [``CORE_MIN``, ``angle``]) with the planes of at least ``CORE_AGREE`` of its neighbours; near a crossing
   under noise, the planes fitted to a blend of both surfaces turn from one to the other and are not core.
   The core nodes are clustered bottom-up, joins taken in order of similarity (``1 - |n_a . n_b|``,
   Kruskal with union-find: single-linkage agglomerative clustering cut at ``angle``). The other nodes
   then join, most similar first and in up to ``ATTACH_PASSES`` rounds, the patch of a neighbour already
   in one, taking its *anchor* (core) plane; they never merge two patches, so a band of blended planes
   cannot bridge two surfaces.
3. **Surfaces.** Patches that touch (a join between their nodes) are flood-filled into one surface when
   their anchor planes at the contact agree within ``angle``, most similar contacts first: the two halves
   of a plane cut by a crossing surface become one surface again, while the crossing surface (60 degrees
   away) stays separate. Surfaces of fewer than ``min_patch`` points are dropped. Then every point is
   given the surfaces whose planes (its neighbours' anchor planes) pass within ``MEMBER_FACTOR * tau`` of
   it, by the votes of at least ``max(3, k // 5)`` neighbours: a point on an intersection line belongs to
   both surfaces; a point left on none is an **outlier**.
4. **Meshes.** Each point is projected onto the plane of each of its surfaces (its anchor plane, or its
   own where the anchor plane is farther than the tolerance: the denoised vertex). Vertex normals are
   oriented consistently by a breadth-first walk over the neighbours. Per vertex, the Delaunay fan among
   its ``MESH_NEIGHBOURS`` nearest points of the same surface, projected onto its plane, is the part of
   its Voronoi cell cut by their bisectors out of a square of half-side ``FAN_RADIUS`` times the distance
   to its ``FAN_RANK``-th neighbour (no triangle has a larger circumradius, so holes are not bridged).
   Triangles are kept greedily, those in all three of their vertices' fans first (Linsen & Prautzsch's
   consistency rule), then those in two, then those in one that close a notch (two of their edges already
   on kept triangles), never using a directed edge twice: every edge has at most two triangles, wound
   oppositely. Each connected piece is turned so its normals point away from its centroid where that is
   clear (closed surfaces outward), else along the dominant axis of its mean normal.

Defaults derived from the data. ``tau = TAU_FACTOR * sigma`` where ``sigma`` is the median RMS distance of
the ``k`` neighbours from their PCA plane (the noise level; at least ``TAU_FLOOR`` times the median
nearest-neighbour spacing, so a clean surface still has a tolerance), and locally up to ``LOCAL_MAX`` times
that where the neighbourhood's own residual is larger (curvature). ``angle`` is ``ANGLE_FACTOR`` times the
``ANGLE_QUANTILE`` quantile of the angles between the first-plane normals of neighbouring points, clamped to
[``ANGLE_MIN``, ``ANGLE_MAX``] degrees. ``min_patch`` is ``max(MIN_PATCH_FACTOR * k, N / 1000)`` points.

Sharp edges: a dihedral angle beyond ``angle`` separates surfaces (the planes along a box's edge belong to
one face or the other, never a blend), so a box comes out as **six faces**, each point within the
tolerance of an edge on both of its faces. A smooth closed surface (sphere, torus) is one surface.

Noise: two surfaces crossing at 60 degrees are separated while the k-neighbourhood radius is about
``NOISE_RATIO`` noise stds or more; with ``auto_k`` (default) ``k`` is raised to reach that (at most
``K_MAX``): 1 % noise (of the side of two 2 x 2 squares) keeps k = 16 at 5,000 points and gets k = 23 at
12,000; 2 % at 5,000 points gets k = 27. Smaller crossing angles need more (45 degrees at 1 % with 5,000
points needs k = 32, which auto_k does not choose). The bunny sampled to 10^5 points with 0.5 % noise (of
the bounding-box diagonal) gets a larger k and comes out as one surface (k = 16: a few small pieces split off
at the most curved places). The noise level is read from the data, so a cloud that is all noise reads as a
very noisy surface. On a clean curved surface the projection onto the local planes moves the points inward
by up to the sag of a neighbourhood (about 0.2 spacings on a sphere of 10^4 points).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from splatview.algorithms.core.datasets import Dataset, DatasetError, PointCloud, TriangleMesh
from splatview.algorithms.core.progress import CancelToken, ProgressFn, report
from splatview.algorithms.core.validate import integer, positive_number
from splatview.algorithms.reconstruct import _patches as _k
from splatview.algorithms.reconstruct.common import cloud_arrays, mesh_from_arrays, spacing

__all__ = ["PatchResult", "surface_patches_arrays", "surface_patches", "patch_defaults", "TAU_FACTOR",
           "TAU_FLOOR", "NOISE_RATIO", "K_MAX", "LOCAL_MAX", "MEMBER_FACTOR", "CORE_FACTOR", "CORE_MIN",
           "CORE_AGREE", "ANGLE_FACTOR", "ANGLE_QUANTILE", "ANGLE_MIN", "ANGLE_MAX", "MIN_PATCH_FACTOR",
           "FAN_RADIUS", "FAN_RANK", "MESH_NEIGHBOURS", "ATTACH_PASSES", "PLANE_TRIANGLES"]

#: a point belongs to a plane within this many noise levels (``sigma``) of it
TAU_FACTOR = 3.0
#: the plane tolerance is at least this fraction of the median nearest-neighbour spacing
TAU_FLOOR = 0.1
#: with auto_k, k is raised until the median k-th-neighbour distance is NOISE_RATIO noise levels (the
#: planes of two crossing surfaces stay apart up to about that noise), at most to K_MAX
NOISE_RATIO = 5.0
K_MAX = 96
#: the local tolerance is at most LOCAL_MAX times the global one
LOCAL_MAX = 3.0
#: a point belongs to a plane within MEMBER_FACTOR * tau of it (the plane is fitted to its neighbours,
#: so on a curved surface the point itself lies off it by about the sag of its neighbourhood)
MEMBER_FACTOR = 1.5
#: a core plane agrees within the core angle with the planes of at least CORE_AGREE of its neighbours; the
#: core angle is CORE_FACTOR times the median angle between neighbouring normals (the noise of the normals),
#: clamped to [CORE_MIN, angle]
CORE_FACTOR = 1.5
CORE_MIN = 12.0
CORE_AGREE = 0.75
#: the default angle is ANGLE_FACTOR times the ANGLE_QUANTILE quantile of the angles between the normals
#: of neighbouring points ...
ANGLE_FACTOR = 2.0
ANGLE_QUANTILE = 0.9
#: ... clamped to [ANGLE_MIN, ANGLE_MAX] degrees
ANGLE_MIN = 20.0
ANGLE_MAX = 30.0
#: clusters smaller than max(MIN_PATCH_FACTOR * k, N / 1000) points are dropped (their points are outliers)
MIN_PATCH_FACTOR = 3
#: a fan triangle's circumradius is at most about FAN_RADIUS times the distance from its vertex to the
#: FAN_RANK-th nearest point (about 2.3 median spacings on a uniform sampling) ...
FAN_RADIUS = 1.0
FAN_RANK = 16
#: ... among the vertex's MESH_NEIGHBOURS nearest points of the same surface
MESH_NEIGHBOURS = 32
#: the planes outside the core join an attached neighbour's patch in at most this many rounds
ATTACH_PASSES = 24
#: candidate triangles per point and plane
PLANE_TRIANGLES = 48

_CHUNK = 8192


@dataclass(frozen=True)
class PatchResult:
    """Surfaces of a segmented cloud.

    Attributes
    ----------
    labels : ndarray, shape (N,) int32
        Surface of each point (0 = the largest surface), -1 for an outlier. A point on two surfaces (an
        intersection line) is labelled with the one of its first plane; ``member`` has both.
    outlier : ndarray, shape (N,) bool
        Points on no surface.
    faces : ndarray, shape (F, 3) int32
        Triangles over the input points, ``face_surface`` tells whose.
    face_surface : ndarray, shape (F,) int32
        Surface of each triangle.
    n_surfaces : int
        Number of surfaces.
    member : ndarray, shape (N, 2) int32
        Surfaces of the point's first and second plane (-1: none).
    projected : ndarray, shape (N, 2, 3) float64
        The point projected onto each of its planes (the denoised vertex on that surface; undefined
        where ``member`` is -1).
    plane_normals : ndarray, shape (N, 2, 3) float64
        Unit normals of the planes (unoriented; undefined where ``member`` is -1).
    tau : float
        Global distance tolerance (per point it is up to ``LOCAL_MAX`` times larger where the local fit
        residual is).
    angle : float
        Angle threshold used (degrees).
    min_patch : int
        Smallest surface kept (points).
    k : int
        Neighbours per point used (``k`` raised for noisy data, see ``auto_k``).
    """

    labels: np.ndarray
    outlier: np.ndarray
    faces: np.ndarray
    face_surface: np.ndarray
    n_surfaces: int
    member: np.ndarray
    projected: np.ndarray
    plane_normals: np.ndarray
    tau: float
    angle: float
    min_patch: int
    k: int


def _check_args(n, k, angle, min_patch):
    k = integer("surface_patches: k", k, lo=6, hi=128)
    if n < k + 1:
        raise DatasetError(f"surface_patches: need more than k = {k} points, got {n}")
    if angle is not None:
        angle = positive_number("surface_patches: angle", angle)
        if angle >= 90.0:
            raise DatasetError(f"surface_patches: angle must be in (0, 90) degrees, got {angle}")
    if min_patch is not None:
        min_patch = integer("surface_patches: min_patch", min_patch, lo=1)
    return k, angle, min_patch


def patch_defaults(points, k: int = 16) -> dict:
    """The data-derived tolerances of :func:`surface_patches_arrays` (``angle`` needs the planes and is
    derived inside).

    Parameters
    ----------
    points : (N, 3) array or PointCloud
        The samples.
    k : int
        Neighbours per point.

    Returns
    -------
    dict
        ``k``, ``tau`` (distance tolerance), ``sigma`` (noise level), ``spacing`` and ``min_patch``.
    """
    pts, _ = cloud_arrays(points, min_points=8, who="surface_patches")
    k, _, _ = _check_args(len(pts), k, None, None)
    tree = cKDTree(pts)
    _, nbr = tree.query(pts, k=k + 1, workers=-1)
    return _defaults(pts, nbr, k, tree)[0]


def _defaults(pts, nbr, k, tree):
    """The global tolerances and the per-point fit residuals (RMS distance of the point's k-neighbourhood
    from its PCA plane; their median is the noise level)."""
    h = spacing(pts, tree=tree)
    sig = np.empty(len(pts))
    _k.local_sigma(pts, nbr, k, sig)
    sigma = float(np.median(sig))
    tau = max(TAU_FACTOR * sigma, TAU_FLOOR * h)
    return {"k": k, "tau": tau, "sigma": sigma, "spacing": h,
            "min_patch": int(max(MIN_PATCH_FACTOR * k, len(pts) // 1000))}, sig


def surface_patches_arrays(points, *, k: int = 16, angle: float | None = None, min_patch: int | None = None,
                           auto_k: bool = True, progress: ProgressFn | None = None,
                           cancel: CancelToken | None = None) -> PatchResult:
    """Segment a noisy cloud into surfaces (crossing surfaces separated), flag outliers and mesh each surface
    (see the module docstring for the method and its defaults).

    Parameters
    ----------
    points : (N, 3) array or PointCloud
        The samples (normals are not needed and not used).
    k : int
        Neighbours per point, in [6, 128].
    angle : float, optional
        Largest angle in degrees between the normals of neighbouring points of one surface, in (0, 90)
        (default: derived from the data).
    min_patch : int, optional
        Fewest points of a surface; smaller clusters are outliers (default ``max(3 k, N / 1000)``).
    auto_k : bool
        Raise ``k`` (up to ``K_MAX``) where the data is too noisy for it: until the median k-th-neighbour
        distance is ``NOISE_RATIO`` noise levels (``PatchResult.k`` tells the k used).
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    PatchResult
        Labels, outlier mask, faces over the input points with their surface, and the per-point planes.

    Raises
    ------
    DatasetError
        For non-finite points, fewer than k + 1 points or an argument out of range.
    Cancelled
        When ``cancel`` is set.
    """
    pts, _ = cloud_arrays(points, min_points=8, who="surface_patches")
    n = len(pts)
    k, angle, min_patch = _check_args(n, k, angle, min_patch)
    report(progress, cancel, 0.0, "neighbours")
    tree = cKDTree(pts)
    kq = min(n - 1, max(k, MESH_NEIGHBOURS))
    dnb, nbr = tree.query(pts, k=kq + 1, workers=-1)
    nbr = np.ascontiguousarray(nbr, dtype=np.int64)
    d, sig = _defaults(pts, nbr, k, tree)
    if auto_k:
        # noisy data: the planes need neighbourhoods of NOISE_RATIO noise levels in radius (r_k ~ sqrt(k))
        r_k = float(np.median(dnb[:, k]))
        if d["sigma"] > 0 and r_k < NOISE_RATIO * d["sigma"]:
            k2 = int(min(K_MAX, n - 1, np.ceil(k * (NOISE_RATIO * d["sigma"] / max(r_k, 1e-300)) ** 2)))
            if k2 > k:
                k = k2
                kq = min(n - 1, max(k, MESH_NEIGHBOURS))
                report(progress, cancel, 0.05, "neighbours")
                _, nbr = tree.query(pts, k=kq + 1, workers=-1)
                nbr = np.ascontiguousarray(nbr, dtype=np.int64)
                d, sig = _defaults(pts, nbr, k, tree)
    del dnb
    tau0 = d["tau"]
    # the tolerance follows the local fit residual (curvature of a clean surface, uneven noise) within
    # [1, LOCAL_MAX] times the global one; the median over the neighbourhood ignores a point's own oddity
    tau = np.clip(TAU_FACTOR * np.median(sig[nbr[:, : k + 1]], axis=1), tau0, LOCAL_MAX * tau0)
    if min_patch is None:
        min_patch = d["min_patch"]
    report(progress, cancel, 0.1, "local planes")

    # 1. local planes from triangles of the neighbours
    tri_u = np.random.default_rng(12345).random((PLANE_TRIANGLES, 3))
    centers = np.zeros((n, 2, 3))
    normals = np.zeros((n, 2, 3))
    counts = np.zeros((n, 2), np.int64)
    dist = np.full((n, 2), np.inf)
    rms = np.full((n, 2), np.inf)
    min_inl = max(5, k // 3)
    sep_cos = np.cos(np.radians(angle if angle is not None else ANGLE_MIN))
    for lo in range(0, n, _CHUNK):
        _k.fit_planes(pts, nbr, k, tau, tri_u, min_inl, sep_cos, lo, min(n, lo + _CHUNK), centers, normals,
                      counts, dist, rms)
        report(progress, cancel, 0.1 + 0.4 * min(n, lo + _CHUNK) / n, "local planes")
    valid = (counts > 0) & (dist < MEMBER_FACTOR * tau[:, None])

    if angle is None:
        angle = _default_angle(nbr, k, valid, normals)
    core_angle = float(np.clip(CORE_FACTOR * _neighbour_angle(nbr, k, valid, normals, 0.5), CORE_MIN, angle))
    cos_max = float(np.cos(np.radians(angle)))
    # a second plane that turned out within the final angle of the first is not a second surface
    second_ok = np.abs(np.einsum("ni,ni->n", normals[:, 0], normals[:, 1])) < cos_max
    valid[:, 1] &= second_ok
    # core planes agree with the planes of most of their neighbours; where two surfaces cross, the planes
    # fitted to a blend of both turn from one to the other and disagree with their neighbours
    core = valid & (_agreement(nbr, k, valid, normals, np.cos(np.radians(core_angle))) >= CORE_AGREE)

    # 2. patches: single linkage over the core planes, most similar first
    ea, eb, ew = _edges(pts, nbr, k, valid, centers, normals, cos_max, tau, progress, cancel)
    vflat, cflat = valid.ravel(), core.ravel()
    parent = np.arange(2 * n, dtype=np.int64)
    size = np.ones(2 * n, np.int64)
    cc = cflat[ea] & cflat[eb]
    _k.union_in_order(parent, size, ea[cc], eb[cc], np.argsort(ew[cc], kind="stable"))
    report(progress, cancel, 0.6, "patches")
    # the other planes join (never merge) the patch of their most similar core neighbour, then of an
    # attached neighbour
    anchor = np.where(cflat, np.arange(2 * n), -1)
    for _ in range(ATTACH_PASSES):
        ok = (anchor[ea] < 0) & (anchor[eb] >= 0) & vflat[ea]
        u, w, wt = ea[ok], eb[ok], ew[ok]
        o = np.lexsort((wt, u))
        u, w = u[o], w[o]
        if len(u) == 0:
            break
        report(progress, cancel, 0.65, "patches")
        first = np.r_[True, u[1:] != u[:-1]]
        anchor[u[first]] = anchor[w[first]]
    # 3. surfaces: patches in contact merge when their anchor planes agree, most similar first
    att = anchor >= 0
    rt = _k.roots(parent)
    patch = np.where(att, rt[np.maximum(anchor, 0)], -1)
    ok = att[ea] & att[eb] & (patch[ea] != patch[eb])
    na, nb_ = normals.reshape(-1, 3)[anchor[ea[ok]]], normals.reshape(-1, 3)[anchor[eb[ok]]]
    dot = np.abs(np.einsum("ni,ni->n", na, nb_))
    agree = dot >= cos_max
    pa, pb = patch[ea[ok]][agree], patch[eb[ok]][agree]
    _k.union_in_order(parent, size, pa, pb, np.argsort(1.0 - dot[agree], kind="stable"))
    rt = _k.roots(parent)
    root = np.where(att, rt[np.maximum(patch, 0)], -1).reshape(n, 2)
    report(progress, cancel, 0.7, "surfaces")

    # surfaces of at least min_patch distinct points, largest first
    flat = root.ravel()
    pid = np.repeat(np.arange(n), 2)
    okn = flat >= 0
    pairs = np.unique(np.stack([flat[okn], pid[okn]], 1), axis=0)
    uroots, npts = np.unique(pairs[:, 0], return_counts=True)
    big = npts >= min_patch
    order = np.argsort(-npts[big], kind="stable")
    surf_of_root = np.full(len(uroots), -1, np.int64)
    surf_of_root[np.flatnonzero(big)[order]] = np.arange(int(big.sum()))
    node_surf = np.full(2 * n, -1, np.int64)
    node_surf[okn] = surf_of_root[np.searchsorted(uroots, flat[okn])]
    n_surf = int(big.sum())
    # each node's plane is its anchor's (a core plane); a point with two nodes on one surface keeps one
    anc = np.where(node_surf >= 0, anchor, -1)
    member = node_surf.reshape(n, 2).astype(np.int32)
    dup = (member[:, 0] >= 0) & (member[:, 0] == member[:, 1])
    member[dup, 1] = -1
    only2 = (member[:, 0] < 0) & (member[:, 1] >= 0)
    member[only2] = member[only2][:, ::-1]
    anc = anc.reshape(n, 2)
    anc[only2] = anc[only2][:, ::-1]
    anc[member < 0] = -1
    own = np.arange(2 * n).reshape(n, 2)
    own[only2] = own[only2][:, ::-1]
    # votes of the neighbours' planes: a point on an intersection line also belongs to the other surface,
    # and a point without a core plane of its own goes to the surfaces whose planes pass through it
    cflat3, nflat3 = centers.reshape(-1, 3), normals.reshape(-1, 3)
    a_c = np.ascontiguousarray(cflat3[np.maximum(anchor, 0)])
    a_n = np.ascontiguousarray(nflat3[np.maximum(anchor, 0)])
    fixed = (core & (member >= 0)).any(axis=1)
    vote_anchor = np.full((n, 2), -1, np.int64)
    _k.vote_members(pts, nbr, k, node_surf, a_c, a_n, MEMBER_FACTOR * tau, max(3, k // 5), fixed, member,
                    vote_anchor)
    dup = (member[:, 0] >= 0) & (member[:, 0] == member[:, 1])
    member[dup, 1] = -1
    anc = np.where(vote_anchor >= 0, vote_anchor, anc)
    anc[member < 0] = -1
    labels = member[:, 0].copy()
    outlier = labels < 0
    # the denoised vertex: the point projected onto its anchor plane; where that plane is far (an anchor
    # reached over several hops on a curved surface) onto the node's own plane, else not moved
    pc_ = a_c[np.maximum(anc, 0)]
    pn_ = a_n[np.maximum(anc, 0)]
    off = np.einsum("npi,npi->np", pts[:, None, :] - pc_, pn_)
    far = np.abs(off) >= MEMBER_FACTOR * tau[:, None]
    own_ok = far & (node_surf[own] == member) & valid.ravel()[own]
    pc_[own_ok] = cflat3[own[own_ok]]
    pn_[own_ok] = nflat3[own[own_ok]]
    off = np.einsum("npi,npi->np", pts[:, None, :] - pc_, pn_)
    off[far & ~own_ok] = 0.0
    projected = pts[:, None, :] - off[..., None] * pn_
    plane_normals = pn_
    report(progress, cancel, 0.75, "meshes")

    # 4. meshes
    faces, face_surface = _mesh(pts, nbr, k, member, projected, plane_normals, progress, cancel)
    report(progress, cancel, 1.0, "done")
    return PatchResult(labels=labels, outlier=outlier, faces=faces, face_surface=face_surface, n_surfaces=n_surf,
                       member=member, projected=projected, plane_normals=plane_normals, tau=float(tau0),
                       angle=float(angle), min_patch=int(min_patch), k=int(k))


def _agreement(nbr, k, valid, normals, cos_core):
    """Per node, the fraction of the k neighbours with a valid plane within the core angle of the node's."""
    n = len(nbr)
    j = nbr[:, 1: k + 1]
    miss = j >= n
    j = np.where(miss, 0, j)
    out = np.zeros((n, 2))
    for p in range(2):
        best = np.zeros(j.shape)
        for q in range(2):
            dq = np.abs(np.einsum("nd,nkd->nk", normals[:, p], normals[j, q]))
            best = np.maximum(best, np.where(valid[j, q], dq, 0.0))
        out[:, p] = ((best >= cos_core) & ~miss).sum(1) / k
    return out


def _neighbour_angle(nbr, k, valid, normals, quantile):
    """The ``quantile`` quantile of the angles (degrees) between the first planes of neighbouring points."""
    i = np.repeat(np.arange(len(nbr)), k)
    j = nbr[:, 1: k + 1].ravel()
    ok = valid[i, 0] & valid[j, 0]
    if not ok.any():
        return 0.0
    dot = np.abs(np.einsum("ni,ni->n", normals[i[ok], 0], normals[j[ok], 0]))
    return float(np.degrees(np.arccos(np.clip(np.quantile(dot, 1.0 - quantile), 0.0, 1.0))))


def _default_angle(nbr, k, valid, normals):
    return float(np.clip(ANGLE_FACTOR * _neighbour_angle(nbr, k, valid, normals, ANGLE_QUANTILE), ANGLE_MIN,
                         ANGLE_MAX))


def _edges(pts, nbr, k, valid, centers, normals, cos_max, tau, progress, cancel):
    n = len(pts)
    parts_a, parts_b, parts_w = [], [], []
    cap = _CHUNK * k * 4
    for lo in range(0, n, _CHUNK):
        hi = min(n, lo + _CHUNK)
        ea = np.empty(cap, np.int64)
        eb = np.empty(cap, np.int64)
        ew = np.empty(cap)
        m = _k.node_edges(pts, nbr, k, valid, centers, normals, cos_max, tau, lo, hi, ea, eb, ew)
        parts_a.append(ea[:m])
        parts_b.append(eb[:m])
        parts_w.append(ew[:m])
        report(progress, cancel, 0.5 + 0.05 * hi / n, "plane graph")
    return np.concatenate(parts_a), np.concatenate(parts_b), np.concatenate(parts_w)


def _mesh(pts, nbr, k, member, projected, normals, progress, cancel):
    """Fans of every node among its neighbours of the same surface, kept where all three fans agree."""
    n = len(pts)
    node_ok = (member >= 0).ravel()
    nodes = np.flatnonzero(node_ok)                     # node id = 2 i + p
    if len(nodes) == 0:
        return np.zeros((0, 3), np.int32), np.zeros(0, np.int32)
    vert_of_node = np.full(2 * n, -1, np.int64)
    vert_of_node[nodes] = np.arange(len(nodes))
    vpt = nodes // 2
    vsurf = member.ravel()[nodes].astype(np.int64)
    vpos = np.ascontiguousarray(projected.reshape(-1, 3)[nodes])
    vnrm = np.ascontiguousarray(normals.reshape(-1, 3)[nodes])
    # candidates: each neighbour's node on the same surface
    nb = nbr[vpt, 1: MESH_NEIGHBOURS + 1]               # (V, <= MESH_NEIGHBOURS)
    miss = nb >= n
    nb = np.where(miss, 0, nb)
    m0 = member[nb, 0]
    m1 = member[nb, 1]
    s = vsurf[:, None]
    cand = np.where(m0 == s, vert_of_node[2 * nb], np.where(m1 == s, vert_of_node[2 * nb + 1], -1))
    cand[miss] = -1
    cand = np.ascontiguousarray(cand, dtype=np.int32)
    kth = np.linalg.norm(pts[nbr[vpt, min(FAN_RANK, nbr.shape[1] - 1)]] - pts[vpt], axis=1)
    vrad = FAN_RADIUS * np.maximum(kth, 1e-12 * (1.0 + np.abs(pts).max()))
    V = len(nodes)
    _k.orient_vertex_normals(vnrm, cand)
    out = np.full((V, cand.shape[1] + 4, 2), -1, np.int32)
    nout = np.zeros(V, np.int64)
    for lo in range(0, V, _CHUNK):
        hi = min(V, lo + _CHUNK)
        _k.fans(vpos, vnrm, vrad, cand, lo, hi, out, nout)
        report(progress, cancel, 0.75 + 0.15 * hi / V, "meshes")
    cols = np.arange(out.shape[1])[None, :] < nout[:, None]
    v = np.broadcast_to(np.arange(V)[:, None], cols.shape)[cols]
    tri = np.stack([v, out[..., 0][cols], out[..., 1][cols]], 1).astype(np.int64)
    if len(tri) == 0:
        return np.zeros((0, 3), np.int32), np.zeros(0, np.int32)
    # the same oriented triangle from the fans of its vertices: rotate the smallest vertex first
    r = np.argmin(tri, axis=1)
    rows = np.arange(len(tri))[:, None]
    tri = tri[rows, (r[:, None] + np.arange(3)[None, :]) % 3]
    if V < (1 << 21):
        key = (tri[:, 0] << 42) | (tri[:, 1] << 21) | tri[:, 2]
        _, first, cnt = np.unique(key, return_index=True, return_counts=True)
    else:
        _, first, cnt = np.unique(tri, axis=0, return_index=True, return_counts=True)
    cand_faces = tri[first]
    # kept greedily, most agreed first (all three fans, then two, then one where it closes a notch), no
    # directed edge used twice
    order = np.argsort(-cnt, kind="stable")
    cand_faces, cnt = np.ascontiguousarray(cand_faces[order]), cnt[order]
    keep = _k.select_faces(cand_faces, V, np.where(cnt >= 2, 0, 2).astype(np.int64))
    faces_v = np.ascontiguousarray(cand_faces[keep])
    faces_v = _orient(faces_v, vpos)
    face_surface = vsurf[faces_v[:, 0]].astype(np.int32)
    order = np.argsort(face_surface, kind="stable")
    return vpt[faces_v[order]].astype(np.int32), face_surface[order]


def _orient(faces, vpos):
    """Consistent winding per edge-connected component; closed components outward, open ones towards
    the dominant axis of their mean normal."""
    nf = len(faces)
    if nf == 0:
        return faces
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    e.sort(axis=1)
    fid = np.tile(np.arange(nf), 3)
    key = e[:, 0] * (int(e.max()) + 1) + e[:, 1]
    o = np.argsort(key, kind="stable")
    ks, fs = key[o], fid[o]
    starts = np.flatnonzero(np.r_[True, ks[1:] != ks[:-1]])
    runs = np.diff(np.r_[starts, len(ks)])
    two = starts[runs == 2]
    fa, fb = fs[two], fs[two + 1]
    a = np.concatenate([fa, fb])
    b = np.concatenate([fb, fa])
    oa = np.argsort(a, kind="stable")
    adj = np.ascontiguousarray(b[oa])
    start_of = np.searchsorted(a[oa], np.arange(nf + 1))
    faces = faces.copy()
    comp = _k.orient_faces(faces, start_of.astype(np.int64), adj)
    # per component: normals away from the component's centroid where that is clear (closed or nearly
    # closed surfaces come out outward), else the mean normal's dominant axis positive
    p0, p1, p2 = vpos[faces[:, 0]], vpos[faces[:, 1]], vpos[faces[:, 2]]
    cr = np.cross(p1 - p0, p2 - p0)
    ctr = (p0 + p1 + p2) / 3.0
    ncomp = int(comp.max()) + 1
    area = np.linalg.norm(cr, axis=1)
    w = np.bincount(comp, area, minlength=ncomp)
    cen = np.stack([np.bincount(comp, ctr[:, d] * area, minlength=ncomp) for d in range(3)], 1) / np.maximum(
        w, 1e-300)[:, None]
    rel = ctr - cen[comp]
    out = np.einsum("ni,ni->n", rel, cr)
    score = np.bincount(comp, out, minlength=ncomp)
    scale = np.bincount(comp, np.abs(out), minlength=ncomp)
    mean = np.stack([np.bincount(comp, cr[:, d], minlength=ncomp) for d in range(3)], 1)
    dom = mean[np.arange(ncomp), np.abs(mean).argmax(1)]
    flip = np.where(np.abs(score) > 0.5 * scale, score < 0, dom < 0)
    f = flip[comp]
    faces[f] = faces[f][:, [0, 2, 1]]
    return faces


def surface_patches(ds: Dataset, *, k: int = 16, angle: float | None = None, min_patch: int | None = None,
                    auto_k: bool = True, progress: ProgressFn | None = None,
                    cancel: CancelToken | None = None) -> tuple[list[TriangleMesh], PointCloud]:
    """Segment a cloud into surfaces and mesh each (:func:`surface_patches_arrays`).

    Parameters
    ----------
    ds : PointCloud or TriangleMesh
        The samples (a mesh gives its vertices).
    k : int
        Neighbours per point, in [6, 128].
    angle : float, optional
        Largest normal angle in degrees within a surface (default: derived from the data).
    min_patch : int, optional
        Fewest points of a surface (default ``max(3 k, N / 1000)``).
    auto_k : bool
        Raise ``k`` for noisy data (see :func:`surface_patches_arrays`).
    progress, cancel
        Progress callback and cancel token.

    Returns
    -------
    meshes : list of TriangleMesh
        One per surface, largest first: the surface's points projected onto their planes (denoised), its
        triangles, point attributes ``source_index`` (input point) and unit ``normals`` of the planes
        (unoriented).
    cloud : PointCloud
        The input cloud with point attributes ``surface`` (int32, -1 = outlier) and ``outlier`` (uint8).

    Raises
    ------
    DatasetError
        For a dataset without points or bad arguments.
    Cancelled
        When ``cancel`` is set.
    """
    if not isinstance(ds, Dataset) or not hasattr(ds, "points"):
        raise DatasetError(f"surface_patches: expected a point cloud, got {type(ds).__name__}")
    res = surface_patches_arrays(ds, k=k, angle=angle, min_patch=min_patch, auto_k=auto_k, progress=progress,
                                 cancel=cancel)
    meshes = []
    for s in range(res.n_surfaces):
        sel = res.face_surface == s
        f = res.faces[sel]
        slot = np.where(res.member[:, 0] == s, 0, 1)
        onit = (res.member == s).any(axis=1)
        ids = np.flatnonzero(onit)
        remap = np.full(len(res.labels), -1, np.int64)
        remap[ids] = np.arange(len(ids))
        V = res.projected[ids, slot[ids]]
        nrm = res.plane_normals[ids, slot[ids]]
        meshes.append(mesh_from_arrays(V, remap[f], normals=nrm.astype(np.float32),
                                       point_data={"source_index": ids.astype(np.int64)}))
    if isinstance(ds, PointCloud):
        cloud = ds.replace(point_data={**dict(ds.point_data), "surface": res.labels,
                                       "outlier": res.outlier.astype(np.uint8)})
    else:
        cloud = PointCloud(ds.points, point_data={"surface": res.labels, "outlier": res.outlier.astype(np.uint8)})
    return meshes, cloud

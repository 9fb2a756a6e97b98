"""Vertex clustering on a uniform grid and floating-cell clustering: the clusters checked against cells and
balls computed here, the triangles against the input's triangles relabelled here, distances to the true
sphere, attributes against their cluster, corners of a box, and bad input."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from splatview.algorithms.core.datasets import DatasetError, TriangleMesh
from splatview.algorithms.core.progress import Cancelled, CancelToken
from splatview.algorithms.io import read
from splatview.algorithms.mesh.cluster import (
    cluster_arrays,
    floating_cluster,
    floating_cluster_arrays,
    vertex_cluster,
    vertex_importance,
)
from splatview.assets.surfaces import sphere_mesh, torus_mesh


def _arrays(mesh):
    return np.asarray(mesh.points, np.float64), np.asarray(mesh.faces, np.int64)


def _grid_box(n: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """A closed cube [-1, 1]^3, each side an n x n grid of squares split in two, vertices shared."""
    t = np.linspace(-1.0, 1.0, n + 1)
    pts, faces = [], []
    for axis in range(3):
        for side in (-1.0, 1.0):
            a1, a2 = (axis + 1) % 3, (axis + 2) % 3
            u, w = np.meshgrid(t, t, indexing="ij")
            p = np.zeros((n + 1, n + 1, 3))
            p[..., axis] = side
            p[..., a1] = u
            p[..., a2] = w
            base = sum(len(q) for q in pts)
            pts.append(p.reshape(-1, 3))
            i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
            q00 = base + i * (n + 1) + j
            q10, q01, q11 = q00 + (n + 1), q00 + 1, q00 + n + 2
            quad = [np.stack([q00, q10, q11], -1), np.stack([q00, q11, q01], -1)]
            if side < 0:
                quad = [q[..., ::-1] for q in quad]
            faces += [q.reshape(-1, 3) for q in quad]
    v = np.concatenate(pts)
    f = np.concatenate(faces)
    uniq, inv = np.unique(np.round(v, 9), axis=0, return_inverse=True)
    return uniq, inv.reshape(-1)[f]


def _expected_faces(labels, f):
    """The sorted label triples of the input faces whose three labels differ, as a set."""
    lf = np.sort(labels[f], axis=1)
    keep = (lf[:, 0] != lf[:, 1]) & (lf[:, 1] != lf[:, 2])
    return {tuple(r) for r in lf[keep].tolist()}


def _check_faces(nv, nf, labels, f):
    assert nf.dtype == np.int64 and nf.ndim == 2 and nf.shape[1] == 3
    assert ((nf >= 0) & (nf < nv)).all()
    srt = np.sort(nf, axis=1)
    assert ((srt[:, 0] != srt[:, 1]) & (srt[:, 1] != srt[:, 2])).all(), "degenerate face"
    assert len(np.unique(srt, axis=0)) == len(nf), "duplicate face"
    assert {tuple(r) for r in srt.tolist()} == _expected_faces(labels, f)


# ----------------------------------------------------------------------------- uniform grid


@pytest.mark.parametrize("placement", ["mean", "quadric"])
def test_uniform_clusters_are_the_occupied_cells_and_each_vertex_is_within_a_cell_diagonal(placement):
    v, f = _arrays(torus_mesh(nu=96, nv=48))
    cell = 0.13
    out, nf, labels = cluster_arrays(v, f, cell=cell, placement=placement)
    # the cells, computed here: a grid of edge `cell` anchored at the minimum corner of the box
    ijk = np.floor((v - v.min(axis=0)) / cell).astype(np.int64)
    cells, cell_of = np.unique(ijk, axis=0, return_inverse=True)
    assert len(out) == len(cells)
    # the partition into clusters is the partition into cells
    assert len(np.unique(np.stack([cell_of.reshape(-1), labels], 1), axis=0)) == len(cells)
    d = np.linalg.norm(out[labels] - v, axis=1)
    assert d.max() <= cell * np.sqrt(3) * (1 + 1e-9)
    # the representative lies in its cell (a weighted mean of points inside the cell's box, or clamped to it)
    lo = v.min(axis=0) + cells[cell_of.reshape(-1)] * cell
    assert (out[labels] >= lo - 1e-9).all() and (out[labels] <= lo + cell + 1e-9).all()
    _check_faces(len(out), nf, labels, f)


def test_quadric_placement_puts_every_vertex_of_a_box_on_its_faces_edges_and_corners():
    v, f = _grid_box(10)
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    out, nf, _ = cluster_arrays(v, f, cell=0.3, placement="quadric")
    # the planes of a cell's faces meet in the box's corner, run along its edge, or are its face
    assert np.abs(np.abs(out).max(axis=1) - 1.0).max() < 1e-9
    assert cKDTree(out).query(corners)[0].max() < 1e-9
    mean, _, _ = cluster_arrays(v, f, cell=0.3)
    assert np.abs(np.abs(mean).max(axis=1) - 1.0).max() > 0.01          # the means cut the corners
    assert cKDTree(mean).query(corners)[0].max() > 0.01
    _check_faces(len(out), nf, cluster_arrays(v, f, cell=0.3)[2], f)


def test_divisions_count_cells_along_the_longest_side():
    v, f = _arrays(torus_mesh())                       # extent 2.7 x 2.7 x 0.7
    out, nf, labels = cluster_arrays(v, f, divisions=8)
    ext = v.max(axis=0) - v.min(axis=0)
    cell = ext.max() / 8
    ijk = np.floor((v - v.min(axis=0)) / cell * (1 - 1e-9)).astype(np.int64)
    assert ijk.max(axis=0)[:2].tolist() == [7, 7]
    assert len(out) == len(np.unique(ijk, axis=0))
    _check_faces(len(out), nf, labels, f)


def test_uniform_clustering_of_a_sphere_stays_on_the_sphere():
    v, f = _arrays(sphere_mesh(5))                     # 20480 faces, radius 1
    cell = 0.08
    out, nf, _ = cluster_arrays(v, f, cell=cell)
    diag = cell * np.sqrt(3)
    # a mean of points on the unit sphere within a cell is inside the sphere by at most the sagitta of a
    # chord of the cell's diagonal
    r = np.linalg.norm(out, axis=1)
    assert r.max() <= 1.0 + 1e-6
    assert (1.0 - r).max() <= 1.0 - np.sqrt(1.0 - (diag / 2) ** 2) + 1e-6
    assert 0.05 * len(f) < len(nf) < 0.5 * len(f)
    # the output's face centroids, too, stay within a cell diagonal's sagitta of the sphere
    c = out[nf].mean(axis=1)
    assert (1.0 - np.linalg.norm(c, axis=1)).max() < diag ** 2


def test_a_cell_of_zero_area_vertices_takes_their_plain_mean():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0],              # a triangle of area 1/2
                  [10, 0, 0], [10.2, 0, 0], [10.6, 0, 0],       # a degenerate one (collinear)
                  [0, 10, 0], [0.5, 10, 0], [0, 10.5, 0]], float)
    f = np.array([[0, 1, 2], [3, 4, 5], [6, 7, 8]])
    out, nf, labels = cluster_arrays(v, f, cell=2.0)
    assert np.allclose(out[labels[3]], v[3:6].mean(axis=0))
    assert len(nf) == 0 and len(out) == 3


def test_clustering_the_whole_mesh_into_one_cell_leaves_one_vertex_and_no_face():
    v, f = _arrays(sphere_mesh(2))
    out, nf, labels = cluster_arrays(v, f, cell=10.0)
    assert len(out) == 1 and len(nf) == 0 and (labels == 0).all()
    m = vertex_cluster(sphere_mesh(2), cell=10.0)
    assert m.n_points == 1 and m.n_faces == 0


def test_blended_attributes_use_the_clustering_weights_and_stay_in_their_cluster_range():
    src = torus_mesh()
    v, f = _arrays(src)
    rng = np.random.default_rng(3)
    noise = rng.random(len(v)).astype(np.float32)
    colors = rng.integers(0, 256, (len(v), 3)).astype(np.uint8)
    mesh = TriangleMesh(src.points, src.faces, normals=src.normals, colors=colors,
                        point_data={"x": src.points[:, 0], "noise": noise,
                                    "id": np.arange(len(v), dtype=np.int32)})
    out = vertex_cluster(mesh, cell=0.2)
    _, _, labels = cluster_arrays(v, f, cell=0.2)
    # the x coordinate as an attribute is blended with the weights that placed the vertex: it is its x
    assert np.allclose(out.point_data["x"], out.points[:, 0], atol=1e-5)
    lo = np.full(out.n_points, np.inf)
    hi = np.full(out.n_points, -np.inf)
    np.minimum.at(lo, labels, noise)
    np.maximum.at(hi, labels, noise)
    s = out.point_data["noise"]
    assert s.dtype == np.float32
    assert ((s >= lo - 1e-6) & (s <= hi + 1e-6)).all()
    assert out.point_data["id"].dtype == np.int32 and out.colors.dtype == np.uint8
    assert out.normals is not None and out.normals.shape == (out.n_points, 3)
    assert out.n_faces > 0


def test_progress_reaches_one_and_cancel_stops_clustering():
    v, f = _arrays(sphere_mesh(3))
    seen = []
    cluster_arrays(v, f, cell=0.2, progress=lambda x, msg: seen.append(x))
    floating_cluster_arrays(v, f, radius=0.2, progress=lambda x, msg: seen.append(x))
    assert seen[-1] == 1.0 and seen.count(1.0) == 2
    tok = CancelToken()
    tok.cancel()
    with pytest.raises(Cancelled):
        cluster_arrays(v, f, cell=0.2, cancel=tok)
    with pytest.raises(Cancelled):
        floating_cluster_arrays(v, f, radius=0.2, cancel=tok)


def test_the_bunny_leaves_out_only_its_unreferenced_vertices(shared_data):
    v, f = _arrays(read(shared_data / "stanford-bunny.obj"))
    out, nf, labels = cluster_arrays(v, f)
    used = np.zeros(len(v), bool)
    used[f.ravel()] = True
    assert (labels < 0).sum() == (~used).sum() == 1113
    assert (labels[used] >= 0).all()
    p = v[used]
    cell = np.linalg.norm(p.max(axis=0) - p.min(axis=0)) / 64
    cells = np.unique(np.floor((p - p.min(axis=0)) / cell).astype(np.int64), axis=0)
    assert len(out) == len(cells)
    _check_faces(len(out), nf, labels, f)


# ----------------------------------------------------------------------------- floating cells


def test_floating_cells_claim_each_vertex_for_the_first_centre_within_the_radius():
    v, f = _arrays(torus_mesh(nu=96, nv=48))
    radius = 0.11
    out, nf, labels = floating_cluster_arrays(v, f, radius=radius)
    # centres are input vertices; each centre is its own cluster
    tree = cKDTree(v)
    d0, centre = tree.query(out)
    assert d0.max() == 0.0
    assert (labels[centre] == np.arange(len(out))).all()
    assert np.linalg.norm(out[labels] - v, axis=1).max() <= radius * (1 + 1e-12)
    # no centre lies within the radius of an earlier one (it would have been claimed)
    assert len(cKDTree(out).query_pairs(radius * (1 - 1e-9))) == 0
    # each vertex belongs to the earliest centre within the radius
    near = cKDTree(out).query_ball_point(v, radius * (1 + 1e-12))
    assert all(labels[i] == min(near[i]) for i in range(len(v)))
    # centres were taken in decreasing importance, and a vertex never outranks its centre
    w = vertex_importance(v, f)
    assert (np.diff(w[centre]) <= 0).all()
    assert (w <= w[centre[labels]]).all()
    _check_faces(len(out), nf, labels, f)


def test_floating_cells_keep_the_corners_of_a_box():
    v, f = _grid_box(10)                               # spacing 0.2
    out, nf, labels = floating_cluster_arrays(v, f, radius=0.45)
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    d, _ = cKDTree(out).query(corners)
    assert d.max() == 0.0
    assert len(out) < len(v) / 4
    _check_faces(len(out), nf, labels, f)


def test_floating_cluster_carries_the_centres_attributes():
    src = sphere_mesh(3)
    s = np.asarray(src.points[:, 2] * 3 + 1, np.float32)
    mesh = TriangleMesh(src.points, src.faces, normals=src.normals, point_data={"s": s})
    out = floating_cluster(mesh, radius=0.25)
    _, idx = cKDTree(np.asarray(src.points)).query(np.asarray(out.points))
    assert np.array_equal(out.point_data["s"], s[idx])
    assert out.normals is not None and out.n_faces > 0


def test_floating_clustering_of_a_sphere_stays_on_the_sphere():
    v, f = _arrays(sphere_mesh(5))
    out, nf, _ = floating_cluster_arrays(v, f, radius=0.1)
    assert np.abs(np.linalg.norm(out, axis=1) - 1).max() < 1e-6     # centres are input vertices
    c = out[nf].mean(axis=1)
    assert (1.0 - np.linalg.norm(c, axis=1)).max() < 0.1 ** 2


# ----------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("kw", [{"cell": 0}, {"cell": -1.0}, {"cell": np.nan}, {"cell": np.inf}, {"cell": "a"},
                                {"divisions": 0}, {"divisions": 2.5}, {"divisions": -3},
                                {"divisions": 2**21}, {"cell": 1e-9}, {"cell": 0.1, "divisions": 4},
                                {"placement": "median"}])
def test_bad_cell_or_divisions_raise(kw):
    v, f = _arrays(sphere_mesh(1))
    with pytest.raises(DatasetError):
        cluster_arrays(v, f, **kw)


@pytest.mark.parametrize("radius", [np.nan, 0.0, -0.5, np.inf, None, 1e-9])
def test_bad_radius_raises(radius):
    v, f = _arrays(sphere_mesh(1))
    with pytest.raises(DatasetError):
        floating_cluster_arrays(v, f, radius=radius)


@pytest.mark.parametrize("fn", [lambda v, f: cluster_arrays(v, f),
                                lambda v, f: floating_cluster_arrays(v, f, radius=0.1)])
def test_bad_meshes_raise(fn):
    v, f = _arrays(sphere_mesh(1))
    bad_v = v.copy()
    bad_v[3, 1] = np.nan
    for args in ((bad_v, f), (v, np.zeros((0, 3), np.int64)), (v, f + len(v)), (v[:, :2], f)):
        with pytest.raises(DatasetError):
            fn(*args)

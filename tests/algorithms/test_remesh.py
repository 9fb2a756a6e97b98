"""Isotropic remeshing: edge lengths near the target, near-equilateral triangles, closeness to the input,
topology kept (closed stays closed and manifold, Euler characteristic, boundary on the input's boundary),
creases kept, size fields followed, attributes transferred, bad input refused."""
from __future__ import annotations

import numpy as np
import pytest

from splatview.algorithms.core.datasets import DatasetError, TriangleMesh
from splatview.algorithms.core.progress import Cancelled, CancelToken
from splatview.algorithms.io import read
from splatview.algorithms.mesh.remesh import remesh, remesh_arrays
from splatview.algorithms.reconstruct.metrics import compare
from splatview.assets.surfaces import sphere_mesh, torus_mesh


def _arrays(mesh):
    return np.asarray(mesh.points, np.float64), np.asarray(mesh.faces, np.int64)


def _edges(faces):
    """Undirected edges (E, 2) and how many faces use each."""
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    u, count = np.unique(e, axis=0, return_counts=True)
    return u, count


def _euler(faces):
    e, _ = _edges(faces)
    return len(np.unique(faces)) - len(e) + len(faces)


def _min_angles(v, f):
    """Smallest interior angle of each triangle, degrees."""
    out = np.full(len(f), 180.0)
    for k in range(3):
        p, q, r = v[f[:, k]], v[f[:, (k + 1) % 3]], v[f[:, (k + 2) % 3]]
        a, b = q - p, r - p
        c = np.einsum("ij,ij->i", a, b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
        out = np.minimum(out, np.degrees(np.arccos(np.clip(c, -1, 1))))
    return out


def _mean_edge(v, f):
    e, _ = _edges(f)
    return float(np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1).mean())


def _segment_distance(points, a, b):
    """Distance from each point to the nearest of the segments a-b (brute force)."""
    best = np.full(len(points), np.inf)
    d = b - a
    dd = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
    for s in range(0, len(points), 256):
        p = points[s:s + 256, None, :]
        t = np.clip(np.einsum("nki,ki->nk", p - a[None], d) / dd, 0, 1)
        c = a[None] + t[..., None] * d[None]
        best[s:s + 256] = np.sqrt(((c - p) ** 2).sum(axis=2).min(axis=1))
    return best


def _dihedral(v, f):
    """Edges (E, 2) with exactly two faces and their dihedral angles in degrees."""
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    fid = np.tile(np.arange(len(f)), 3)
    key = np.sort(e, axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    key, fid = key[order], fid[order]
    same = (key[1:] == key[:-1]).all(axis=1)
    i = np.flatnonzero(same)
    ang = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", n[fid[i]], n[fid[i + 1]]), -1, 1)))
    return key[i], ang


def _check_quality(v, f, L):
    assert 0.9 * L <= _mean_edge(v, f) <= 1.1 * L
    assert (_min_angles(v, f) >= 30.0).mean() >= 0.98


def test_sphere_edges_near_target_equilateral_closed_and_on_the_surface():
    v, f = _arrays(sphere_mesh(4))                          # mean edge ~0.075
    L = 0.12
    vo, fo = remesh_arrays(v, f, edge_length=L)
    _check_quality(vo, fo, L)
    _, count = _edges(fo)
    assert (count == 2).all()                               # closed, edge-manifold
    assert _euler(fo) == 2
    r = np.linalg.norm(vo, axis=1)
    assert np.abs(r - 1).max() < 2e-3                       # on the input (a fine icosphere)
    # the face count follows the area: ~ area / (sqrt(3)/4 L^2)
    assert 0.7 < len(fo) / (4 * np.pi / (0.433 * L * L)) < 1.3


def test_a_target_larger_than_the_shape_leaves_a_closed_tetrahedron():
    v, f = _arrays(sphere_mesh(3))
    vo, fo = remesh_arrays(v, f, edge_length=3.0)
    _, count = _edges(fo)
    assert (count == 2).all() and _euler(fo) == 2
    assert len(vo) == 4 and len(fo) == 4


def test_refining_a_torus_keeps_genus_one():
    v, f = _arrays(torus_mesh(1.0, 0.35, 48, 24))
    L = 0.05                                                # finer than the input: mostly splits
    vo, fo = remesh_arrays(v, f, edge_length=L)
    _check_quality(vo, fo, L)
    _, count = _edges(fo)
    assert (count == 2).all()
    assert _euler(fo) == 0
    # distance to the true torus stays within the input's chord error (sagitta of the two grid steps)
    rho = np.hypot(vo[:, 0], vo[:, 1])
    d = np.abs(np.hypot(rho - 1.0, vo[:, 2]) - 0.35)
    sag = 0.35 * (1 - np.cos(np.pi / 24)) + 1.35 * (1 - np.cos(np.pi / 48))
    assert d.max() <= sag


def test_open_hemisphere_keeps_its_boundary_on_the_input_boundary():
    v, f = _arrays(sphere_mesh(4))
    f = f[v[f].mean(axis=1)[:, 2] > 0.05]                 # a jagged boundary loop
    e, count = _edges(f)
    bnd = e[count == 1]
    L = 0.1
    vo, fo = remesh_arrays(v, f, edge_length=L)
    eo, co = _edges(fo)
    assert (co <= 2).all()
    assert _euler(fo) == _euler(f) == 1
    ob = np.unique(eo[co == 1])
    assert len(ob) >= 10
    dist = _segment_distance(vo[ob], v[bnd[:, 0]], v[bnd[:, 1]])
    assert dist.max() < 1e-9
    # interior vertices stay on the sphere
    assert np.abs(np.linalg.norm(vo, axis=1) - 1).max() < 2e-3
    assert (_min_angles(vo, fo) >= 30.0).mean() >= 0.95


def test_size_field_gives_shorter_edges_where_it_is_smaller():
    v, f = _arrays(sphere_mesh(4))
    field = 0.06 + 0.12 * (v[:, 0] + 1) / 2                # 0.06 at x = -1 to 0.18 at x = 1
    vo, fo = remesh_arrays(v, f, size_field=field)
    vi, fi = remesh_arrays(10 * v, f, size_field=np.ones(len(v), np.int32))   # integer lengths are lengths
    assert 0.9 < _mean_edge(vi, fi) < 1.1
    e, _ = _edges(fo)
    length = np.linalg.norm(vo[e[:, 0]] - vo[e[:, 1]], axis=1)
    x = 0.5 * (vo[e[:, 0], 0] + vo[e[:, 1], 0])
    target = 0.06 + 0.12 * (x + 1) / 2
    assert np.corrcoef(length, target)[0, 1] > 0.8
    assert 0.8 < np.median(length / target) < 1.2
    assert _euler(fo) == 2


def test_curvature_and_scalar_size_fields():
    base = sphere_mesh(4)
    v, f = _arrays(base)
    # a spheroid: largest principal curvature 3 at the tips x = +-3, 1 around the middle; the target
    # sqrt(1 / k) there is 0.58 of the middle's
    stretched = v * np.array([3.0, 1.0, 1.0])
    mesh = TriangleMesh(stretched.astype(np.float32), f.astype(np.int32))
    out = remesh(mesh, edge_length=0.15, size_field="curvature")
    vo, fo = _arrays(out)
    e, _ = _edges(fo)
    length = np.linalg.norm(vo[e[:, 0]] - vo[e[:, 1]], axis=1)
    x = np.abs(0.5 * (vo[e[:, 0], 0] + vo[e[:, 1], 0]))
    assert length[x > 2.5].mean() < 0.8 * length[x < 0.8].mean()
    # a scalar: small values -> short edges
    mesh = TriangleMesh(v.astype(np.float32), f.astype(np.int32), point_data={"s": v[:, 2].astype(np.float32)})
    out = remesh(mesh, edge_length=0.12, size_field="s")
    vo, fo = _arrays(out)
    e, _ = _edges(fo)
    length = np.linalg.norm(vo[e[:, 0]] - vo[e[:, 1]], axis=1)
    z = 0.5 * (vo[e[:, 0], 2] + vo[e[:, 1], 2])
    assert np.corrcoef(length, z)[0, 1] > 0.7


def test_linear_attribute_is_reproduced_and_colors_carried():
    v, f = _arrays(sphere_mesh(4))
    lin = (2.0 * v[:, 0] - 3.0 * v[:, 1] + 0.5 * v[:, 2] + 1.0)
    colors = np.clip((v + 1) * 127.5, 0, 255).astype(np.uint8)
    mesh = TriangleMesh(v.astype(np.float32), f.astype(np.int32), colors=colors,
                        point_data={"lin": lin.astype(np.float32)}, normals=v.astype(np.float32))
    out = remesh(mesh, edge_length=0.12)
    p = np.asarray(out.points, np.float64)
    want = 2.0 * p[:, 0] - 3.0 * p[:, 1] + 0.5 * p[:, 2] + 1.0
    assert np.abs(np.asarray(out.point_data["lin"]) - want).max() < 1e-4
    assert out.colors is not None and len(out.colors) == len(p)
    assert np.abs(out.colors.astype(float) - (p + 1) * 127.5).max() < 8
    assert out.normals is not None
    assert (np.einsum("ij,ij->i", np.asarray(out.normals), p) > 0.99).all()


def test_fandisk_creases_are_kept(shared_data):
    v, f = _arrays(read(shared_data / "fandisk.obj"))
    diag = np.linalg.norm(v.max(0) - v.min(0))
    L = 0.01 * diag
    vo, fo = remesh_arrays(v, f, edge_length=L, feature_angle=45.0)
    _check_quality(vo, fo, L)
    _, count = _edges(fo)
    assert (count == 2).all() and _euler(fo) == 2
    e_in, a_in = _dihedral(v, f)
    crease = e_in[a_in > 60.0]                             # the clearly sharp creases of the input
    a, b = v[crease[:, 0]], v[crease[:, 1]]
    t = np.linspace(0.1, 0.9, 4)
    samples = (a[:, None] + t[None, :, None] * (b - a)[:, None]).reshape(-1, 3)
    e_out, a_out = _dihedral(vo, fo)
    sharp = e_out[a_out > 45.0]
    d = _segment_distance(samples, vo[sharp[:, 0]], vo[sharp[:, 1]])
    assert np.quantile(d, 0.99) < 1e-3 * diag              # every crease is traced by sharp output edges
    c = compare((vo, fo), (v, f), samples=50_000)
    assert c["hausdorff"] < 0.005


def test_stanford_bunny_meets_the_quality_goal(shared_data):
    v, f = _arrays(read(shared_data / "stanford-bunny.obj"))
    used = np.unique(f)
    diag = np.linalg.norm(v[used].max(0) - v[used].min(0))
    L = 0.01 * diag
    vo, fo = remesh_arrays(v, f, edge_length=L)             # unused input vertices are ignored
    _check_quality(vo, fo, L)
    e, count = _edges(fo)
    assert (count <= 2).all()
    assert _euler(fo) == _euler(f) == -3
    c = compare((vo, fo), (v, f), samples=100_000)
    assert c["hausdorff"] < 0.005
    # the boundary stays on the input's boundary
    e_in, c_in = _edges(f)
    bnd = e_in[c_in == 1]
    ob = np.unique(e[count == 1])
    assert len(ob) > 20
    d = _segment_distance(vo[ob], v[bnd[:, 0]], v[bnd[:, 1]])
    assert d.max() < 1e-6 * diag


def test_pinched_vertex_and_iterations_zero():
    # two squares touching at one corner (a non-manifold vertex)
    g = np.linspace(0, 1, 6)
    x, y = np.meshgrid(g, g)
    sq = np.stack([x.ravel(), y.ravel(), np.zeros(36)], axis=1)
    quads = np.array([[i * 6 + j, i * 6 + j + 1, (i + 1) * 6 + j + 1, (i + 1) * 6 + j]
                      for i in range(5) for j in range(5)])
    tri = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    v = np.concatenate([sq, sq * np.array([-1.0, -1.0, 1.0])])   # the second turned half a turn about z
    f = np.concatenate([tri, tri + 36])
    f[f == 36] = 0                                         # both share the corner at the origin
    vo, fo = remesh_arrays(v, f, edge_length=0.15)
    assert np.isfinite(vo).all()
    at_origin = np.flatnonzero(np.linalg.norm(vo, axis=1) < 1e-12)
    assert len(at_origin) == 1                             # the pinch is welded back
    assert (_edges(fo)[1] <= 2).all()
    v0, f0 = remesh_arrays(v, f, iterations=0)
    assert len(f0) == len(f)


def test_non_manifold_edge_is_remeshed_per_sheet_and_shared_again():
    # three fins on the z axis from (0, 0, 0) to (0, 0, 1)
    v = [[0, 0, 0], [0, 0, 1]]
    f = []
    for d in [(1, 0), (0, 1), (-1, -1)]:
        k = len(v)
        v += [[d[0], d[1], 0], [d[0], d[1], 1]]
        f += [[0, k, k + 1], [0, k + 1, 1]]
    v, f = np.array(v, float), np.array(f)
    vo, fo = remesh_arrays(v, f, edge_length=0.25)
    e, count = _edges(fo)
    on_axis = (np.abs(vo[:, 0]) < 1e-12) & (np.abs(vo[:, 1]) < 1e-12)
    z = np.sort(vo[on_axis, 2])
    assert z[0] == 0 and z[-1] == 1 and len(np.unique(z)) == len(z)       # one vertex per point of the axis
    assert np.diff(z).max() <= 0.25 * 4 / 3 + 1e-9
    axis_edge = on_axis[e[:, 0]] & on_axis[e[:, 1]]
    assert axis_edge.sum() == len(z) - 1 and (count[axis_edge] == 3).all()  # the three fins meet again
    assert (count[~axis_edge] <= 2).all()


def test_progress_and_cancel():
    v, f = _arrays(sphere_mesh(3))
    seen = []
    remesh_arrays(v, f, edge_length=0.2, iterations=3, progress=lambda fr, msg: seen.append(fr))
    assert seen[0] == 0.0 and seen[-1] == 1.0 and all(b >= a for a, b in zip(seen, seen[1:]))
    token = CancelToken()
    token.cancel()
    with pytest.raises(Cancelled):
        remesh_arrays(v, f, edge_length=0.2, cancel=token)


@pytest.mark.parametrize("kwargs, match", [
    ({"edge_length": 0.0}, "edge_length"),
    ({"edge_length": -1.0}, "edge_length"),
    ({"edge_length": float("nan")}, "edge_length"),
    ({"edge_length": "x"}, "edge_length"),
    ({"edge_length": 1e-6}, "too small"),
    ({"iterations": -1}, "iterations"),
    ({"iterations": 2.5}, "iterations"),
    ({"feature_angle": 0.0}, "feature_angle"),
    ({"feature_angle": 200.0}, "feature_angle"),
    ({"size_field": np.ones(3)}, "size_field"),
    ({"size_field": "field"}, "size_field"),
])
def test_bad_parameters(kwargs, match):
    v, f = _arrays(sphere_mesh(2))
    if isinstance(kwargs.get("size_field"), str):
        with pytest.raises(DatasetError, match="no point scalar"):
            remesh(sphere_mesh(2), size_field="field")
        return
    with pytest.raises(DatasetError, match=match):
        remesh_arrays(v, f, **kwargs)


def test_bad_meshes():
    v, f = _arrays(sphere_mesh(2))
    bad = v.copy()
    bad[3, 1] = np.nan
    with pytest.raises(DatasetError, match="non-finite"):
        remesh_arrays(bad, f)
    with pytest.raises(DatasetError):
        remesh_arrays(v, np.zeros((0, 3), np.int64))
    with pytest.raises(DatasetError, match="indices"):
        remesh_arrays(v, f + len(v))
    with pytest.raises(DatasetError, match="size_field"):
        remesh_arrays(v, f, size_field=-np.ones(len(v)))
    with pytest.raises(DatasetError, match="TriangleMesh"):
        remesh((v, f))
    with pytest.raises(DatasetError, match="repeated"):
        remesh_arrays(v, np.array([[0, 0, 1]]))

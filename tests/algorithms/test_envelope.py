"""Simplification envelopes: the Hausdorff distance between output and input at most epsilon, measured
densely in both directions (surface samples and vertices of each, exact distances to the other's
triangles) for several epsilon on smooth, bumpy (curvature radius below epsilon) and sharp-edged closed
meshes and an open one; topology kept (manifold edges, orientation, Euler characteristic counted here);
output vertices a subset; no flipped faces; fewer faces for larger epsilon; face targets; a scalar
attribute carried by the vertex map; bad input."""
from __future__ import annotations

import numpy as np
import pytest

from splatview.algorithms import io
from splatview.algorithms.core.datasets import DatasetError, TriangleMesh
from splatview.algorithms.core.progress import Cancelled, CancelToken
from splatview.algorithms.mesh.envelope import envelope_arrays, simplify_envelope
from splatview.algorithms.reconstruct.metrics import compare, point_mesh_distance
from splatview.assets.surfaces import box_mesh, sphere_mesh, torus_mesh
from tests.algorithms.surface_helpers import face_normals


def _arrays(mesh):
    return np.asarray(mesh.points, np.float64), np.asarray(mesh.faces, np.int64)


def _edges(f):
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    und, count = np.unique(np.sort(directed, axis=1), axis=0, return_counts=True)
    _, dcount = np.unique(directed, axis=0, return_counts=True)
    return und, count, int((dcount > 1).sum())


def _euler(f):
    und, _, _ = _edges(f)
    return len(np.unique(f)) - len(und) + len(f)


def _diag(v):
    return float(np.linalg.norm(v.max(0) - v.min(0)))


def _bumpy_sphere():
    v, f = _arrays(sphere_mesh(4))
    u = v / np.linalg.norm(v, axis=1, keepdims=True)
    bump = 0.03 * np.sin(9 * u[:, 0]) * np.sin(9 * u[:, 1]) * np.sin(9 * u[:, 2])
    return v * (1.0 + bump)[:, None], f


def _cube(levels=3):
    """A closed cube (shared corners), each face split into 2 * 4**levels triangles."""
    m = box_mesh()
    v, f = _arrays(m)
    for _ in range(levels):
        e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
        uniq, inv = np.unique(e, axis=0, return_inverse=True)
        inv = inv.reshape(-1)
        base = len(v)
        v = np.concatenate([v, 0.5 * (v[uniq[:, 0]] + v[uniq[:, 1]])])
        k = len(f)
        a, b, c = inv[:k] + base, inv[k:2 * k] + base, inv[2 * k:] + base
        f = np.concatenate([np.stack([f[:, 0], a, c], 1), np.stack([f[:, 1], b, a], 1),
                            np.stack([f[:, 2], c, b], 1), np.stack([a, b, c], 1)])
    key, first, inv = np.unique(np.round(v, 9), axis=0, return_index=True, return_inverse=True)
    return v[first], inv.reshape(-1)[f]


def _check(v, f, v2, f2, vmap, eps, chi):
    assert np.array_equal(v2, v[vmap]) and len(np.unique(vmap)) == len(vmap)
    _, count, repeated = _edges(f2)
    assert count.max() == 2 and repeated == 0
    assert _euler(f2) == chi
    c = compare((v2, f2), (v, f), samples=100_000, seed=1)
    assert c["max_to_reference"] <= eps and c["max_from_reference"] <= eps     # Hausdorff <= epsilon
    centroid = v2[f2].mean(axis=1)
    mids = np.concatenate([centroid, 0.5 * (v2[f2] + v2[f2[:, [1, 2, 0]]]).reshape(-1, 3)])
    assert point_mesh_distance(mids, v, f)[0].max() <= 0.5 * eps          # between the -/+ eps/2 offsets
    _, face, _ = point_mesh_distance(centroid, v, f)
    assert (np.einsum("ij,ij->i", face_normals(v2, f2), face_normals(v, f)[face]) > 0).all()   # no flips
    return c


@pytest.mark.parametrize("shape", ["torus", "bumpy", "cube"])
def test_hausdorff_within_epsilon_both_ways_for_several_epsilon(shape):
    if shape == "torus":
        v, f = _arrays(torus_mesh(nu=72, nv=36))
        chi = 0
    elif shape == "bumpy":
        v, f = _bumpy_sphere()
        chi = 2
    else:
        v, f = _cube()
        chi = 2
    counts = []
    for rel in ((0.005, 0.01, 0.03) if shape == "cube" else (0.002, 0.01, 0.03)):
        eps = rel * _diag(v)
        v2, f2, vmap = envelope_arrays(v, f, eps)
        _check(v, f, v2, f2, vmap, eps, chi)
        counts.append(len(f2))
    if shape == "cube":
        assert counts[0] >= counts[1] >= counts[2] == 12     # two triangles per flat side: the least a cube has
    else:
        assert len(f) > counts[0] > counts[1] > counts[2]


def test_flat_cube_faces_reduce_to_few_triangles():
    v, f = _cube()
    v2, f2, vmap = envelope_arrays(v, f, 0.01 * _diag(v))
    corners = np.flatnonzero((np.abs(np.abs(v) - 1.0) < 1e-9).all(axis=1))
    assert np.isin(corners, vmap).all()               # a corner cannot move: it is on the surface's extremes
    assert len(f2) <= 0.25 * len(f)


def test_open_mesh_keeps_its_boundary_within_epsilon():
    x, y = np.meshgrid(np.linspace(0, 1, 41), np.linspace(0, 1, 41), indexing="ij")
    v = np.stack([x.ravel(), y.ravel(), 0.1 * np.sin(3 * x.ravel()) * np.cos(2 * y.ravel())], 1)
    n = 41
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij")
    a = (i * n + j).ravel()
    f = np.concatenate([np.stack([a, a + n, a + n + 1], 1), np.stack([a, a + n + 1, a + 1], 1)])
    eps = 0.005 * _diag(v)
    v2, f2, vmap = envelope_arrays(v, f, eps)
    _check(v, f, v2, f2, vmap, eps, 1)
    assert len(f2) < 0.5 * len(f)


def test_fandisk_within_epsilon_with_its_creases(shared_data):
    v, f = _arrays(io.read(shared_data / "fandisk.obj"))
    eps = 0.02 * _diag(v)
    v2, f2, vmap = envelope_arrays(v, f, eps)
    _check(v, f, v2, f2, vmap, eps, 2)
    assert len(f2) < 0.05 * len(f)


def test_non_manifold_input_stays_within_epsilon():
    x, y = np.meshgrid(np.linspace(0, 1, 21), np.linspace(0, 1, 21), indexing="ij")
    v = np.stack([x.ravel(), y.ravel(), 0.05 * np.sin(4 * x.ravel())], 1)
    n = 21
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij")
    a = (i * n + j).ravel()
    f = np.concatenate([np.stack([a, a + n, a + n + 1], 1), np.stack([a, a + n + 1, a + 1], 1)])
    p, q = f[210, 0], f[210, 1]                       # a fin on an interior edge: three faces there
    v = np.concatenate([v, [[0.5, 0.5, 0.5]]])
    f = np.concatenate([f, [[p, q, len(v) - 1]]])
    eps = 0.01 * _diag(v)
    v2, f2, vmap = envelope_arrays(v, f, eps)
    assert len(f2) < len(f)
    _, count, _ = _edges(f2)
    assert (count == 3).sum() == 1
    c = compare((v2, f2), (v, f), samples=50_000)
    assert c["max_to_reference"] <= eps and c["max_from_reference"] <= eps


def test_face_target_stops_early_within_one_percent():
    v, f = _arrays(torus_mesh(nu=72, nv=36))
    eps = 0.03 * _diag(v)
    free = len(envelope_arrays(v, f, eps)[1])
    goal = (len(f) + free) // 2
    v2, f2, vmap = envelope_arrays(v, f, eps, faces=goal)
    assert abs(len(f2) - goal) <= 0.01 * goal
    v3, f3, _ = envelope_arrays(v, f, eps, target=0.5)
    assert abs(len(f3) - 0.5 * len(f)) <= 0.005 * len(f)


def test_scalar_attribute_follows_the_vertex_map():
    m = sphere_mesh(3)
    s = np.asarray(m.points[:, 1] - 2.0 * m.points[:, 0], np.float32)
    mesh = TriangleMesh(m.points, m.faces, normals=m.normals, point_data={"s": s})
    out = simplify_envelope(mesh, 0.02)
    p = np.asarray(out.points)
    assert len(out.faces) < len(m.faces)
    assert np.allclose(out.point_data["s"], p[:, 1] - 2.0 * p[:, 0], atol=1e-6)


def test_bad_input_is_refused():
    v, f = _arrays(sphere_mesh(2))
    for eps in (0.0, -1.0, np.nan, np.inf, "a"):
        with pytest.raises(DatasetError, match="epsilon"):
            envelope_arrays(v, f, eps)
    for kw in ({"target": 0.0}, {"target": 1.5}, {"faces": 0}):
        with pytest.raises(DatasetError):
            envelope_arrays(v, f, 0.01, **kw)
    bad = v.copy()
    bad[0, 0] = np.nan
    with pytest.raises(DatasetError, match="non-finite"):
        envelope_arrays(bad, f, 0.01)
    with pytest.raises(DatasetError, match="TriangleMesh"):
        simplify_envelope((v, f), 0.01)
    token = CancelToken()
    token.cancel()
    with pytest.raises(Cancelled):
        envelope_arrays(v, f, 0.01, cancel=token)


def test_cancel_during_the_removals():
    v, f = _arrays(torus_mesh(nu=72, nv=36))
    token = CancelToken()
    calls = []

    def progress(x, msg):
        calls.append(msg)
        if "removing" in msg:
            token.cancel()

    with pytest.raises(Cancelled):
        envelope_arrays(v, f, 0.01 * _diag(v), progress=progress, cancel=token)
    assert any("removing" in m for m in calls)

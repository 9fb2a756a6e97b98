"""Vertex-removal decimation: topology kept on closed meshes (manifold edges, consistent orientation, the
Euler characteristic counted here), face targets within 1%, output vertices a subset of the input, no
flipped faces against the analytic or input normals, a flat grid reduced to its two corner triangles by a
zero error bound, fandisk's creases and corners kept, the open bunny's Euler characteristic, a scalar
attribute carried by the vertex map, non-manifold input, bad input, progress and cancel."""
from __future__ import annotations

import numpy as np
import pytest

from splatview.algorithms import io
from splatview.algorithms.core.datasets import DatasetError, TriangleMesh
from splatview.algorithms.core.progress import Cancelled, CancelToken
from splatview.algorithms.mesh.decimate import decimate, decimate_arrays
from splatview.algorithms.reconstruct.metrics import compare, point_mesh_distance
from splatview.assets.surfaces import sphere_mesh, torus_mesh
from tests.algorithms.surface_helpers import face_normals, sphere_distance, torus_distance


def _arrays(mesh):
    return np.asarray(mesh.points, np.float64), np.asarray(mesh.faces, np.int64)


def _edges(f):
    """Undirected edges with their face counts, and how many directed edges repeat (orientation clashes)."""
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    und, count = np.unique(np.sort(directed, axis=1), axis=0, return_counts=True)
    _, dcount = np.unique(directed, axis=0, return_counts=True)
    return und, count, int((dcount > 1).sum())


def _euler(f):
    und, _, _ = _edges(f)
    return len(np.unique(f)) - len(und) + len(f)


def _closed_manifold(f):
    _, count, repeated = _edges(f)
    return bool((count == 2).all()) and repeated == 0


def _dihedral(v, f):
    """Edges on two faces with their dihedral angles in degrees (computed here from the winding)."""
    n = face_normals(v, f)
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    fid = np.tile(np.arange(len(f)), 3)
    key = np.sort(directed, axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    key, fid = key[order], fid[order]
    same = (key[1:] == key[:-1]).all(axis=1)
    i = np.flatnonzero(same)
    ang = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", n[fid[i]], n[fid[i + 1]]), -1, 1)))
    return key[i], ang


def _segment_distance(p, a, b):
    """Distance of each point p to its nearest segment among (a, b)."""
    d = b - a
    t = np.clip(np.einsum("pkj,kj->pk", p[:, None, :] - a[None], d) / np.maximum((d * d).sum(1), 1e-300), 0, 1)
    q = a[None] + t[..., None] * d[None]
    return np.sqrt(((p[:, None, :] - q) ** 2).sum(-1)).min(axis=1)


@pytest.mark.parametrize("shape", ["sphere", "torus"])
@pytest.mark.parametrize("fraction", [0.5, 0.1])
def test_closed_mesh_keeps_topology_target_subset_and_orientation(shape, fraction):
    mesh = sphere_mesh(4) if shape == "sphere" else torus_mesh(nu=64, nv=32)
    v, f = _arrays(mesh)
    v2, f2, vmap = decimate_arrays(v, f, target=fraction)
    goal = fraction * len(f)
    assert abs(len(f2) - goal) <= 0.01 * goal
    assert _closed_manifold(f2)
    assert _euler(f2) == (2 if shape == "sphere" else 0)
    assert np.array_equal(v2, v[vmap]) and len(np.unique(vmap)) == len(vmap)
    assert np.array_equal(np.unique(f2), np.arange(len(v2)))
    centroid = v2[f2].mean(axis=1)
    if shape == "sphere":
        outward = centroid
        dist = sphere_distance(centroid)
    else:
        ring = centroid.copy()
        ring[:, 2] = 0
        ring *= 1.0 / np.maximum(np.linalg.norm(ring, axis=1, keepdims=True), 1e-300)
        outward = centroid - ring
        dist = torus_distance(centroid)
    assert (np.einsum("ij,ij->i", face_normals(v2, f2), outward) > 0).all()     # no flipped face
    assert dist.max() < (0.02 if fraction == 0.5 else 0.08)


def test_face_targets_within_one_percent_and_counts():
    v, f = _arrays(torus_mesh(nu=96, nv=48))
    for fraction in (0.7, 0.25, 0.05):
        _, f2, _ = decimate_arrays(v, f, target=fraction)
        assert abs(len(f2) - fraction * len(f)) <= 0.01 * fraction * len(f)
    _, f2, _ = decimate_arrays(v, f, faces=1000)
    assert abs(len(f2) - 1000) <= 10


def _grid(n):
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 2, n), indexing="ij")
    v = np.stack([x.ravel(), y.ravel(), np.zeros(n * n)], 1)
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij")
    a = (i * n + j).ravel()
    f = np.concatenate([np.stack([a, a + n, a + n + 1], 1), np.stack([a, a + n + 1, a + 1], 1)])
    return v, f


def test_zero_error_bound_reduces_a_flat_grid_to_its_corners():
    v, f = _grid(21)
    v2, f2, vmap = decimate_arrays(v, f, max_error=1e-12)
    assert len(f2) == 2
    corners = {0, 20, 21 * 20, 21 * 21 - 1}
    assert set(vmap.tolist()) == corners
    area = 0.5 * np.linalg.norm(np.cross(v2[f2[:, 1]] - v2[f2[:, 0]], v2[f2[:, 2]] - v2[f2[:, 0]]), axis=1)
    assert np.isclose(area.sum(), 2.0)
    assert (face_normals(v2, f2)[:, 2] > 0.999).all()
    # a curved sheet keeps more under a small bound than under a large one
    bumpy = v.copy()
    bumpy[:, 2] = 0.05 * np.sin(6 * v[:, 0]) * np.cos(4 * v[:, 1])
    few = decimate_arrays(bumpy, f, max_error=1e-3)[1]
    fewer = decimate_arrays(bumpy, f, max_error=1e-2)[1]
    assert len(f) > len(few) > len(fewer)


def test_fandisk_creases_and_corners_are_kept(shared_data):
    m = io.read(shared_data / "fandisk.obj")
    v, f = _arrays(m)
    diag = np.linalg.norm(v.max(0) - v.min(0))
    edges, ang = _dihedral(v, f)
    crease = edges[ang > 30.0]
    deg = np.bincount(crease.ravel(), minlength=len(v))
    corners = np.flatnonzero((deg == 1) | (deg >= 3))
    v2, f2, vmap = decimate_arrays(v, f, target=0.2)
    assert abs(len(f2) - 0.2 * len(f)) <= 0.01 * 0.2 * len(f)
    assert _closed_manifold(f2) and _euler(f2) == 2
    assert np.isin(corners, vmap).all()                               # corners kept
    e2, a2 = _dihedral(v2, f2)
    sharp = e2[a2 > 30.0]
    # every input crease point is near an output sharp edge, and every output sharp edge near an input crease
    mids_in = 0.5 * (v[crease[:, 0]] + v[crease[:, 1]])
    to_out = _segment_distance(mids_in, v2[sharp[:, 0]], v2[sharp[:, 1]])
    mids_out = 0.5 * (v2[sharp[:, 0]] + v2[sharp[:, 1]])
    to_in = _segment_distance(mids_out, v[crease[:, 0]], v[crease[:, 1]])
    assert to_out.max() < 0.01 * diag and to_in.max() < 0.01 * diag
    # no flipped face: output normals agree with the input's at the closest points
    c = v2[f2].mean(axis=1)
    _, face, _ = point_mesh_distance(c, v, f)
    assert (np.einsum("ij,ij->i", face_normals(v2, f2), face_normals(v, f)[face]) > 0).all()


def test_fandisk_as_close_as_vtk_decimate_pro(shared_data):
    pv = pytest.importorskip("pyvista")
    v, f = _arrays(io.read(shared_data / "fandisk.obj"))
    v2, f2, _ = decimate_arrays(v, f, target=0.1)
    ours = compare((v2, f2), (v, f), samples=50_000)["hausdorff"]
    pm = pv.PolyData(v, np.hstack([np.full((len(f), 1), 3), f]).ravel())
    d = pm.decimate_pro(0.9, preserve_topology=True, feature_angle=30.0)
    vtk = compare((np.asarray(d.points, float), d.faces.reshape(-1, 4)[:, 1:]), (v, f), samples=50_000)["hausdorff"]
    assert abs(d.n_cells - len(f2)) <= 0.01 * len(f2)
    assert ours <= 1.25 * vtk


def test_open_bunny_keeps_euler_characteristic_and_target(shared_data):
    m = io.read(shared_data / "stanford-bunny.obj")
    v, f = _arrays(m)
    chi = _euler(f)
    v2, f2, vmap = decimate_arrays(v, f, target=0.1)
    assert abs(len(f2) - 0.1 * len(f)) <= 0.01 * 0.1 * len(f)
    assert _euler(f2) == chi
    _, count, repeated = _edges(f2)
    assert count.max() == 2 and repeated == 0
    assert np.array_equal(v2, v[vmap])


def test_scalar_attribute_follows_the_vertex_map():
    m = sphere_mesh(3)
    s = np.asarray(m.points[:, 0] * 3.0 + m.points[:, 2], np.float32)
    mesh = TriangleMesh(m.points, m.faces, normals=m.normals, point_data={"s": s})
    out = decimate(mesh, target=0.3)
    p = np.asarray(out.points)
    assert np.allclose(out.point_data["s"], p[:, 0] * 3.0 + p[:, 2], atol=1e-6)
    assert out.normals is not None and len(out.normals) == len(p)
    assert abs(len(out.faces) - 0.3 * len(m.faces)) <= 0.01 * 0.3 * len(m.faces)


def test_non_manifold_input_is_decimated_around_the_complex_edge():
    v, f = _grid(11)
    # a fin: a third face on an interior edge of the grid makes that edge non-manifold
    a, b = f[55, 0], f[55, 1]           # an interior edge (grid cell 5, 5)
    v = np.concatenate([v, [[0.5, 1.0, 0.5]]])
    f = np.concatenate([f, [[a, b, len(v) - 1]]])
    v2, f2, vmap = decimate_arrays(v, f, target=0.3)
    assert len(f2) < len(f)
    assert {a, b, len(v) - 1} <= set(vmap.tolist())
    _, count, _ = _edges(f2)
    assert (count == 3).sum() == 1


def test_bad_input_is_refused():
    v, f = _arrays(sphere_mesh(2))
    bad = v.copy()
    bad[3, 1] = np.nan
    with pytest.raises(DatasetError, match="non-finite"):
        decimate_arrays(bad, f)
    for kw in ({"target": 0.0}, {"target": 2.0}, {"faces": 0}, {"max_error": -1.0}, {"max_error": np.inf},
               {"feature_angle": 200.0}, {"target": 0.5, "faces": 10}):
        with pytest.raises(DatasetError):
            decimate_arrays(v, f, **kw)
    with pytest.raises(DatasetError, match="indices"):
        decimate_arrays(v, f + len(v))
    with pytest.raises(DatasetError):
        decimate_arrays(v, f[:0])
    with pytest.raises(DatasetError, match="TriangleMesh"):
        decimate((v, f))


def test_progress_and_cancel():
    v, f = _arrays(sphere_mesh(4))
    seen = []
    decimate_arrays(v, f, target=0.2, progress=lambda x, msg: seen.append(x))
    assert seen[0] == 0.0 and seen[-1] == 1.0 and seen == sorted(seen)
    token = CancelToken()
    token.cancel()
    with pytest.raises(Cancelled):
        decimate_arrays(v, f, target=0.2, cancel=token)


def test_a_vertex_with_more_faces_than_tracked_is_kept():
    k = 60                                             # a disk fanned around its centre, then refined outside
    t = np.linspace(0, 2 * np.pi, k, endpoint=False)
    rim = np.stack([np.cos(t), np.sin(t), np.zeros(k)], 1)
    outer = 2.0 * rim
    v = np.concatenate([[[0.0, 0.0, 0.0]], rim, outer])
    i = np.arange(k)
    j = (i + 1) % k
    f = np.concatenate([np.stack([np.zeros(k, np.int64), 1 + i, 1 + j], 1),
                        np.stack([1 + i, 1 + k + i, 1 + k + j], 1), np.stack([1 + i, 1 + k + j, 1 + j], 1)])
    v2, f2, vmap = decimate_arrays(v, f, target=0.5)
    assert 0 in vmap and len(f2) < len(f)
    assert _euler(f2) == _euler(f) == 1
    assert (face_normals(v2, f2)[:, 2] > 0).all()

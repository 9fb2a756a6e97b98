"""Quadric edge collapse: topology kept on closed meshes (Euler characteristic counted here, edge-manifold,
consistently oriented), face targets, distance to the analytic sphere, the boundary of an open grid, attribute-
aware quadrics against plain carrying, the collapse record replayed on the input faces, endpoint placement,
awkward inputs, bad parameters, progress and cancel, the Dataset wrapper, and the bunny against
fast-simplification."""
from __future__ import annotations

import numpy as np
import pytest

from splatview.algorithms import io
from splatview.algorithms.core.datasets import DatasetError, TriangleMesh
from splatview.algorithms.core.progress import Cancelled, CancelToken
from splatview.algorithms.mesh.qem import QemResult, qem_arrays, simplify_qem
from splatview.algorithms.reconstruct.metrics import TriangleBvh, compare
from splatview.assets.surfaces import sphere_mesh, torus_mesh


def _arrays(mesh):
    return np.asarray(mesh.points, np.float64), np.asarray(mesh.faces, np.int64)


def _topology(faces):
    """(Euler characteristic V - E + F over the used vertices, faces per edge, repeated directed edges)."""
    f = np.asarray(faces, np.int64)
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    und, count = np.unique(np.sort(directed, axis=1), axis=0, return_counts=True)
    _, dcount = np.unique(directed, axis=0, return_counts=True)
    return len(np.unique(f)) - len(und) + len(f), count, int((dcount > 1).sum())


def _replay(n_vertices, faces, collapses):
    """The input faces after replacing each removed vertex by its kept one, degenerate faces dropped."""
    label = np.arange(n_vertices)
    for kept, removed in collapses:
        label[removed] = kept
    for _ in range(len(collapses) + 1):          # follow chains to their end
        nxt = label[label]
        if (nxt == label).all():
            break
        label = nxt
    g = label[np.asarray(faces, np.int64)]
    return g[(g[:, 0] != g[:, 1]) & (g[:, 1] != g[:, 2]) & (g[:, 2] != g[:, 0])]


@pytest.fixture(scope="module")
def fandisk(shared_data):
    return _arrays(io.read(shared_data / "fandisk.obj"))


@pytest.mark.parametrize("name", ["sphere", "torus", "fandisk"])
@pytest.mark.parametrize("placement", ["optimal", "endpoint"])
def test_closed_meshes_keep_euler_characteristic_and_manifoldness(name, placement, request):
    if name == "sphere":
        v, f = _arrays(sphere_mesh(4))
    elif name == "torus":
        v, f = _arrays(torus_mesh(nu=64, nv=32))
    else:
        v, f = request.getfixturevalue("fandisk")
    chi0, count0, _ = _topology(f)
    assert (count0 == 2).all()
    for target in (0.1, 0.02):
        r = qem_arrays(v, f, target=target, placement=placement)
        chi, count, repeated = _topology(r.faces)
        assert chi == chi0 == (0 if name == "torus" else 2)
        assert (count == 2).all() and repeated == 0      # closed, edge-manifold, consistently oriented
        goal = round(target * len(f))
        assert abs(len(r.faces) - goal) <= max(1, 0.01 * goal)
        assert len(np.unique(r.faces)) == len(r.vertices)


def test_face_count_met_exactly_on_an_open_mesh_and_within_one_on_a_closed_one():
    v, f = _grid(40)
    for k in (1000, 777):
        assert len(qem_arrays(v, f, faces=k).faces) == k
    # with a few faces left every boundary collapse may be refused (slivers): then one below
    assert abs(len(qem_arrays(v, f, faces=101).faces) - 101) <= 1
    vs, fs = _arrays(sphere_mesh(4))
    for k in (2000, 1001):
        assert abs(len(qem_arrays(vs, fs, faces=k).faces) - k) <= 1
    assert len(qem_arrays(vs, fs, target=1.0).faces) == len(fs)


def test_sphere_stays_close_to_the_analytic_sphere():
    v, f = _arrays(sphere_mesh(5))                  # 20480 faces, edge ~0.03
    r = qem_arrays(v, f, target=0.05)
    radial = np.linalg.norm(r.vertices, axis=1)
    assert np.abs(radial - 1).max() < 0.01
    tri = r.vertices[r.faces]
    centroid = np.linalg.norm(tri.mean(axis=1), axis=1)
    assert (1 - centroid).max() < 0.03             # the sagitta of 1024 faces over the unit sphere
    edge = np.linalg.norm(tri[:, 1] - tri[:, 0], axis=1)
    assert edge.max() < 4 * np.median(edge)         # evenly simplified, no long spikes


def _grid(n, bump=0.3):
    """A square [-1, 1]^2 grid of n x n cells with a smooth bump, open along the square."""
    t = np.linspace(-1, 1, n + 1)
    x, y = np.meshgrid(t, t, indexing="ij")
    z = bump * np.exp(-4 * (x**2 + y**2)) * (1 - x**2) * (1 - y**2)
    v = np.stack([x.ravel(), y.ravel(), z.ravel()], 1)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (i * (n + 1) + j).ravel()
    f = np.concatenate([np.stack([a, a + n + 1, a + n + 2], 1), np.stack([a, a + n + 2, a + 1], 1)])
    return v, f


def test_open_grid_keeps_its_square_boundary_and_corners():
    v, f = _grid(40)
    r = qem_arrays(v, f, target=0.05)
    chi, count, repeated = _topology(r.faces)
    assert chi == 1 and (count <= 2).all() and repeated == 0       # still a disc
    und, cnt = np.unique(np.sort(np.concatenate([r.faces[:, [0, 1]], r.faces[:, [1, 2]], r.faces[:, [2, 0]]]), 1),
                         axis=0, return_counts=True)
    bverts = np.unique(und[cnt == 1])
    p = r.vertices[bverts]
    # on the square (the faces' planes near it are tilted a little by the bump: a least-squares compromise)
    assert np.abs(np.maximum(np.abs(p[:, 0]), np.abs(p[:, 1])) - 1).max() < 1e-4
    assert np.abs(p[:, 2]).max() < 5e-3                                 # 0.25% of the size
    for corner in ([-1, -1], [-1, 1], [1, -1], [1, 1]):
        assert np.abs(p[:, :2] - corner).sum(axis=1).min() < 1e-4
    # the boundary loop is the square's perimeter: one loop of boundary edges, total length 8
    bedges = und[cnt == 1]
    length = np.linalg.norm(r.vertices[bedges[:, 0]] - r.vertices[bedges[:, 1]], axis=1).sum()
    assert length == pytest.approx(8.0, abs=1e-4)


def _field_error(r, values, v, truth):
    """Mean |interpolated output value - input value| at the input vertices' closest output points."""
    _, fi, cp = TriangleBvh(r.vertices, r.faces).query(v)
    tri = r.vertices[r.faces[fi]]
    e0, e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0], cp - tri[:, 0]
    d00, d01, d11 = (e0 * e0).sum(1), (e0 * e1).sum(1), (e1 * e1).sum(1)
    d20, d21 = (e2 * e0).sum(1), (e2 * e1).sum(1)
    den = d00 * d11 - d01 * d01
    wb = (d11 * d20 - d01 * d21) / den
    wc = (d00 * d21 - d01 * d20) / den
    val = (1 - wb - wc) * values[r.faces[fi, 0]] + wb * values[r.faces[fi, 1]] + wc * values[r.faces[fi, 2]]
    return float(np.abs(val - truth).mean())


def test_attribute_aware_quadrics_keep_a_scalar_step_better_than_carrying():
    v, f = _arrays(sphere_mesh(5))
    s = (v[:, 0] + 0.3 * v[:, 1] > 0.2).astype(np.float64)     # a sharp step across the triangles
    plain = qem_arrays(v, f, target=0.1)
    aware = qem_arrays(v, f, target=0.1, attributes=s[:, None], attribute_weight=0.1)
    assert aware.attributes.shape == (len(aware.vertices), 1)
    e_plain = _field_error(plain, s[plain.vertex_map], v, s)
    e_aware = _field_error(aware, aware.attributes[:, 0], v, s)
    assert e_aware < 0.1 * e_plain
    assert np.abs(aware.attributes[:, 0] - np.clip(aware.attributes[:, 0], 0, 1)).max() < 0.05
    chi, count, _ = _topology(aware.faces)
    assert chi == 2 and (count == 2).all()
    # weight 0: the attribute rides along, carried by the kept vertices
    zero = qem_arrays(v, f, target=0.1, attributes=s, attribute_weight=0.0)
    assert np.array_equal(zero.faces, plain.faces) and np.array_equal(zero.vertices, plain.vertices)
    assert np.array_equal(zero.attributes[:, 0], s[zero.vertex_map])


@pytest.mark.parametrize("placement", ["optimal", "endpoint"])
def test_record_replayed_on_the_input_faces_gives_the_output(placement):
    v, f = _arrays(torus_mesh(nu=48, nv=24))
    v2, f2 = _grid(20)
    for vv, ff in ((v, f), (v2, f2)):
        r = qem_arrays(vv, ff, target=0.1, placement=placement, record=True)
        assert r.collapses.dtype == np.int64 and r.collapses.shape == (len(vv) - len(r.vertices), 2)
        assert r.positions.shape == (len(r.collapses), 3)
        assert np.array_equal(_replay(len(vv), ff, r.collapses), r.vertex_map[r.faces])
        removed = set(r.collapses[:, 1].tolist())
        assert len(removed) == len(r.collapses) and not removed & set(r.vertex_map.tolist())
        # the last recorded position of each kept vertex is its output position
        last = {}
        for (kept, _), p in zip(r.collapses, r.positions):
            last[int(kept)] = p
        for i, kept in enumerate(r.vertex_map):
            if int(kept) in last:
                assert np.allclose(last[int(kept)], r.vertices[i], atol=1e-12)


def test_record_replayed_with_attribute_aware_quadrics():
    # the attribute (d > 3) path of the collapse loop keeps the same record contract
    v, f = _arrays(sphere_mesh(4))
    s = np.stack([v[:, 0] > 0.1, v[:, 2]], axis=1).astype(np.float64)
    r = qem_arrays(v, f, target=0.1, attributes=s, attribute_weight=0.2, record=True)
    assert r.attributes.shape == (len(r.vertices), 2)
    assert np.array_equal(_replay(len(v), f, r.collapses), r.vertex_map[r.faces])
    chi, count, repeated = _topology(r.faces)
    assert chi == 2 and (count == 2).all() and repeated == 0
    last = {}
    for (kept, _), p in zip(r.collapses, r.positions):
        last[int(kept)] = p
    moved = [i for i, kept in enumerate(r.vertex_map) if int(kept) in last]
    assert moved and np.allclose([last[int(r.vertex_map[i])] for i in moved], r.vertices[moved], atol=1e-12)


def test_endpoint_placement_keeps_input_vertices_unmoved():
    v, f = _arrays(sphere_mesh(4))
    r = qem_arrays(v, f, target=0.1, placement="endpoint")
    assert np.array_equal(r.vertices, v[r.vertex_map])


def test_awkward_inputs_do_not_crash():
    # a lone triangle, two triangles, duplicate faces, a non-manifold fin, degenerate faces, unused vertices
    tri = (np.eye(3), np.array([[0, 1, 2]]))
    r = qem_arrays(*tri, faces=1)
    assert len(r.faces) == 1
    r = qem_arrays(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.]]), np.array([[0, 1, 2], [1, 3, 2]]), faces=1)
    assert len(r.faces) >= 1
    v, f = _grid(10)
    fin = np.array([[0, 1, len(v)]])                 # a third face on boundary edge (0, 1)
    vv = np.concatenate([v, [[-0.9, -1.0, 0.5]], [[5.0, 5.0, 5.0]]])   # and one vertex no face uses
    ff = np.concatenate([f, f[:5], fin, [[3, 3, 4]]])                   # duplicates and a degenerate face
    r = qem_arrays(vv, ff, target=0.2, record=True)
    assert len(r.faces) < len(ff) and len(vv) - 1 not in r.vertex_map
    assert np.array_equal(_replay(len(vv), ff, r.collapses), r.vertex_map[r.faces])
    # the duplicated and fin edges' vertices are never moved or removed
    locked = np.unique(np.concatenate([f[:5].ravel(), fin.ravel()]))
    assert set(locked.tolist()) <= set(r.vertex_map.tolist())
    assert np.allclose(r.vertices[np.searchsorted(r.vertex_map, locked)], vv[locked])
    # a tetrahedron cannot be simplified further
    tet_v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.]])
    tet_f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    assert len(qem_arrays(tet_v, tet_f, faces=1).faces) == 4


def test_bad_parameters_raise_dataset_error():
    v, f = _arrays(sphere_mesh(2))
    bad_v = v.copy()
    bad_v[3, 1] = np.nan
    cases = [
        lambda: qem_arrays(bad_v, f),
        lambda: qem_arrays(v, f, target=0.0),
        lambda: qem_arrays(v, f, target=2.0),
        lambda: qem_arrays(v, f, faces=0),
        lambda: qem_arrays(v, f, target=0.5, faces=10),
        lambda: qem_arrays(v, f, max_error=-1.0),
        lambda: qem_arrays(v, f, boundary_weight=np.inf),
        lambda: qem_arrays(v, f, placement="middle"),
        lambda: qem_arrays(v, f, attributes=np.ones((3, 2))),
        lambda: qem_arrays(v, f, attributes=np.full((len(v), 1), np.inf)),
        lambda: qem_arrays(v, f, attributes=np.ones((len(v), 2)), attribute_weight=-1),
        lambda: qem_arrays(v, f, attributes=np.ones((len(v), 40))),
        lambda: qem_arrays(v, np.array([[0, 1, len(v)]])),
        lambda: qem_arrays(v, np.zeros((0, 3), np.int64)),
        lambda: qem_arrays(v, np.array([[0, 0, 1]])),
        lambda: simplify_qem(TriangleMesh(v, f), attributes=("nope",)),
        lambda: simplify_qem((v, f)),
    ]
    for case in cases:
        with pytest.raises(DatasetError):
            case()


def test_max_error_bounds_the_collapses():
    v, f = _arrays(sphere_mesh(5))
    loose = qem_arrays(v, f, max_error=1e-2)
    tight = qem_arrays(v, f, max_error=2e-4)
    assert len(tight.faces) > len(loose.faces)
    assert np.abs(np.linalg.norm(tight.vertices, axis=1) - 1).max() < 2e-3
    assert np.abs(np.linalg.norm(loose.vertices, axis=1) - 1).max() < 0.05
    assert len(qem_arrays(v, f, max_error=0.0).faces) == len(f)      # nothing is exactly flat on a sphere
    capped = qem_arrays(v, f, max_error=1.0, target=0.5)             # the target stops it first
    assert len(capped.faces) == len(f) // 2


def test_progress_reports_and_cancel_stops():
    v, f = _arrays(sphere_mesh(4))
    seen = []
    qem_arrays(v, f, target=0.1, progress=lambda fr, msg: seen.append(fr))
    assert seen[-1] == 1.0 and seen == sorted(seen)
    token = CancelToken()
    token.cancel()
    with pytest.raises(Cancelled):
        qem_arrays(v, f, target=0.1, cancel=token)


def test_simplify_qem_keeps_point_attributes():
    m = sphere_mesh(4)
    v, f = _arrays(m)
    height = v[:, 2].astype(np.float32)
    label = (v[:, 0] > 0).astype(np.int32)
    colors = np.clip((v * 0.5 + 0.5) * 255, 0, 255).astype(np.uint8)
    mesh = TriangleMesh(v, f, normals=m.normals, colors=colors, point_data={"height": height, "label": label})
    out = simplify_qem(mesh, target=0.1)
    assert isinstance(out, TriangleMesh) and abs(out.n_faces - round(0.1 * len(f))) <= 1
    assert out.point_data["height"].dtype == np.float32 and out.point_data["label"].dtype == np.int32
    assert out.colors.dtype == np.uint8 and out.normals is not None
    # carried: each output vertex has an input vertex's values, near its position
    res = qem_arrays(v, f, target=0.1)
    assert np.array_equal(out.point_data["label"], label[res.vertex_map])
    assert np.array_equal(out.point_data["height"], height[res.vertex_map])
    aware = simplify_qem(mesh, target=0.1, attributes=("height", "normals", "colors"))
    assert np.abs(aware.point_data["height"] - aware.points[:, 2]).max() < 0.02     # optimised with the points
    n = np.asarray(aware.normals, np.float64)
    p = np.asarray(aware.points, np.float64)
    assert (np.einsum("ij,ij->i", n, p / np.linalg.norm(p, axis=1, keepdims=True)) > 0.99).all()
    assert np.array_equal(aware.point_data["label"].dtype, np.int32)


def test_bunny_beats_fast_simplification_hausdorff_and_keeps_topology(shared_data):
    v, f = _arrays(io.read(shared_data / "stanford-bunny.obj"))
    chi0, _, _ = _topology(f)
    r = qem_arrays(v, f, target=0.1, record=True)
    chi, count, _ = _topology(r.faces)
    assert chi == chi0 == -3 and (count <= 2).all()
    assert len(r.faces) == round(0.1 * len(f))
    assert np.array_equal(_replay(len(v), f, r.collapses), r.vertex_map[r.faces])
    ours = compare((r.vertices, r.faces), (v, f), samples=20_000)
    assert ours["hausdorff"] < 0.006 and ours["chamfer"] < 0.0005
    fast_simplification = pytest.importorskip("fast_simplification")
    v2, f2 = fast_simplification.simplify(v, f.astype(np.int32), target_reduction=0.9)
    theirs = compare((v2, f2), (v, f), samples=20_000)
    assert ours["hausdorff"] <= theirs["hausdorff"] and ours["chamfer"] <= theirs["chamfer"]


def test_result_is_a_frozen_dataclass():
    v, f = _arrays(sphere_mesh(2))
    r = qem_arrays(v, f)
    assert isinstance(r, QemResult) and r.collapses is None and r.positions is None and r.attributes is None
    with pytest.raises(AttributeError):
        r.faces = None

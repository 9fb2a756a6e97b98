"""Progressive meshes: every level equals the replay of the collapse sequence (computed here, one collapse at a
time), the full level is the input bit for bit, a cursor walked down to the base and back up (and jumping
around) returns the same arrays, every level of a closed input is edge-manifold with its Euler characteristic,
face counts are monotone, face targets hit the nearest level, point attributes follow their vertex, files
round-trip and malformed files are refused."""
from __future__ import annotations

import heapq

import numpy as np
import pytest

from splatview.algorithms.core.datasets import DatasetError, TriangleMesh
from splatview.algorithms.core.progress import Cancelled, CancelToken
from splatview.algorithms.io import read
from splatview.algorithms.mesh.progressive import LodCursor, ProgressiveMesh, load_progressive, progressive_mesh
from splatview.assets.surfaces import sphere_mesh, torus_mesh

# ----------------------------------------------------------------------------- an independent collapse generator

def _collapse_sequence(V, F, *, min_vertices=4, midpoint=True):
    """Shortest-edge collapses with the link condition (closed or open manifold input): removed into kept,
    the kept vertex moves to the edge's midpoint (or stays). Returns collapses (K, 2) and positions (K, 3)."""
    V = np.array(V, np.float64)
    F = np.array(F, np.int64)
    vf = [set() for _ in range(len(V))]
    for f, row in enumerate(F):
        for x in row:
            vf[x].add(f)
    alive = np.ones(len(F), bool)
    removed = np.zeros(len(V), bool)

    def nbrs(a):
        return {int(x) for f in vf[a] for x in F[f]} - {a}

    def length(a, b):
        return float(np.linalg.norm(V[a] - V[b]))

    def boundary(a):
        return any(len(vf[a] & vf[x]) == 1 for x in nbrs(a))

    def all_edges():
        heap = []
        for row in F[alive]:
            for i in range(3):
                a, b = int(row[i]), int(row[(i + 1) % 3])
                heap.append((length(a, b), min(a, b), max(a, b)))
        heapq.heapify(heap)
        return heap

    heap = all_edges()
    n_alive = int(np.unique(F).size)
    out, pos = [], []
    last = -1
    while n_alive > min_vertices:
        if not heap:                                         # refused edges may be valid now: try all again
            if last == len(out):
                break
            last = len(out)
            heap = all_edges()
            continue
        d, a, b = heapq.heappop(heap)
        if removed[a] or removed[b] or b not in nbrs(a) or d != length(a, b):
            continue
        shared = vf[a] & vf[b]
        opp = {int(x) for f in shared for x in F[f]} - {a, b}
        if nbrs(a) & nbrs(b) != opp or len(shared) not in (1, 2):
            continue
        if len(shared) == 2 and boundary(a) and boundary(b):
            continue                                         # an interior edge between two boundary vertices
        if len(opp) == 2:                                    # the edge of the link: a tetrahedron
            c, e = opp
            ce = vf[c] & vf[e]
            if any(a in F[f] for f in ce) and any(b in F[f] for f in ce):
                continue
        if boundary(b) and not boundary(a):
            a, b = b, a                                      # keep the boundary vertex
        for f in list(vf[b]):
            if f in shared:
                alive[f] = False
                for x in F[f]:
                    vf[x].discard(f)
            else:
                F[f][F[f] == b] = a
                vf[a].add(f)
        vf[b] = set()
        removed[b] = True
        n_alive -= 1
        if midpoint and not (len(shared) == 1) and not boundary(a):
            V[a] = 0.5 * (V[a] + V[b])
        out.append((a, b))
        pos.append(V[a].copy())
        for x in nbrs(a):
            heapq.heappush(heap, (length(a, x), min(a, x), max(a, x)))
    return np.array(out, np.int64).reshape(-1, 2), np.array(pos).reshape(-1, 3)


class _Replay:
    """The collapses replayed on the input one at a time: faces with removed -> kept, degenerate dropped."""

    def __init__(self, V, F, collapses, positions):
        self.V = np.array(V, np.float64)
        self.F = np.array(F, np.int64)
        self.c, self.p = collapses, positions
        self.k = 0
        self.removed = np.zeros(len(V), bool)
        self.alive = (self.F[:, 0] != self.F[:, 1]) & (self.F[:, 1] != self.F[:, 2]) & (self.F[:, 2] != self.F[:, 0])
        involved = np.zeros(len(V), bool)
        involved[self.F.ravel()] = True
        involved[collapses.ravel()] = True
        self.isolated = ~involved                 # unreferenced and never collapsed: only at the top levels

    def step(self):
        a, b = self.c[self.k]
        self.F[self.F == b] = a
        self.V[a] = self.p[self.k]
        self.removed[b] = True
        f = self.F
        self.alive &= (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 2] != f[:, 0])
        self.k += 1

    def mesh(self):
        """(vertices ascending input index, faces in input order, their input vertex ids)."""
        keep = ~self.removed & (~self.isolated if self.k else True)
        ids = np.flatnonzero(keep)
        remap = np.full(len(self.V), -1, np.int64)
        remap[ids] = np.arange(len(ids))
        return self.V[ids], remap[self.F[self.alive]], ids


def _cursor_in_input_terms(pm, cur):
    """A cursor's arrays in input numbering: positions of each input vertex id, faces in input order."""
    v, f = cur.vertices, cur.faces
    ids = pm.vertex_ids[:len(v)]
    s = np.argsort(ids)
    return ids[s], np.asarray(v)[s], ids[f.astype(np.int64)][np.argsort(pm.face_ids[:len(f)])]


def _edge_counts(faces):
    a, b = faces.ravel(), faces[:, [1, 2, 0]].ravel()
    n = int(faces.max()) + 1
    return np.unique(np.minimum(a, b) * n + np.maximum(a, b), return_counts=True)[1]


def _euler(faces):
    return len(np.unique(faces)) - len(_edge_counts(faces)) + len(faces)


@pytest.fixture(scope="module")
def sphere():
    m = sphere_mesh(3)                                     # 1280 faces, closed, genus 0
    V, F = np.asarray(m.points, np.float64), np.asarray(m.faces, np.int64)
    c, p = _collapse_sequence(V, F)
    return V, F, c, p


@pytest.fixture(scope="module")
def torus():
    m = torus_mesh(nu=32, nv=16)                           # 1024 faces, closed, genus 1
    V, F = np.asarray(m.points, np.float64), np.asarray(m.faces, np.int64)
    c, p = _collapse_sequence(V, F, min_vertices=9)
    return V, F, c, p


# ----------------------------------------------------------------------------- exactness

@pytest.mark.parametrize("name", ["sphere", "torus"])
def test_every_level_is_the_replay_and_closed_manifold_with_its_euler_characteristic(name, request):
    V, F, c, p = request.getfixturevalue(name)
    chi = _euler(F)
    assert chi == (2 if name == "sphere" else 0)
    pm = ProgressiveMesh.from_collapses(V, F, c, p)
    assert pm.n_vertices_max == len(V) and pm.n_faces_max == len(F)
    assert pm.n_vertices_min == len(V) - len(c) and pm.n_splits == len(c)
    rep = _Replay(V, F, c, p)
    cur = pm.cursor()
    counts = []
    for k in range(len(c) + 1):
        n = len(V) - k
        rv, rf, rids = rep.mesh()
        cv, cf = cur.move_to_level(n)                      # one collapse per step, downwards
        assert len(cv) == n and cur.n_faces == len(rf) == pm.faces_at(n)
        ids, pos, faces = _cursor_in_input_terms(pm, cur)
        np.testing.assert_array_equal(ids, rids)
        np.testing.assert_array_equal(pos, rv)             # bit for bit
        np.testing.assert_array_equal(faces, rids[rf])
        assert (_edge_counts(rf) == 2).all()               # closed, edge-manifold
        assert _euler(rf) == chi
        counts.append(len(rf))
        if k < len(c):
            rep.step()
    assert (np.diff(counts[::-1]) >= 0).all()              # face counts grow with the level
    np.testing.assert_array_equal(pm.face_counts, counts[::-1])
    assert pm.n_faces_min == counts[-1] <= 20


def test_level_returns_the_replayed_arrays_exactly(sphere):
    V, F, c, p = sphere
    pm = ProgressiveMesh.from_collapses(V, F, c, p)
    rep = _Replay(V, F, c, p)
    wanted = {0, 1, 7, 100, len(c) // 2, len(c) - 1, len(c)}
    for k in range(len(c) + 1):
        if k in wanted:
            rv, rf, rids = rep.mesh()
            v, f, vmap = pm.level(len(V) - k, return_map=True)
            assert v.dtype == np.float64 and f.dtype == np.int64
            np.testing.assert_array_equal(v, rv)
            np.testing.assert_array_equal(f, rf)           # same faces, same order, same corner order
            np.testing.assert_array_equal(vmap, rids)
        if k < len(c):
            rep.step()


def test_full_level_and_cursor_round_trip_are_the_input_bit_for_bit(sphere):
    V, F, c, p = sphere
    pm = ProgressiveMesh.from_collapses(V, F, c, p)
    v, f = pm.level(pm.n_vertices_max)
    assert np.array_equal(v, V) and np.array_equal(f, F)
    v, f = pm.at_faces(len(F))
    assert np.array_equal(v, V) and np.array_equal(f, F)
    cur = pm.cursor()
    cur.move_to(0)
    assert cur.n_vertices == pm.n_vertices_min and cur.n_faces == pm.n_faces_min
    cur.move_to(10**9)
    _, pos, faces = _cursor_in_input_terms(pm, cur)
    assert np.array_equal(pos, V) and np.array_equal(faces, F)
    # float32 cursor: the input's float32 values exactly
    cur32 = pm.cursor(0, dtype=np.float32)
    cur32.move_to(len(F))
    _, pos, faces = _cursor_in_input_terms(pm, cur32)
    assert pos.dtype == np.float32 and np.array_equal(pos, V.astype(np.float32)) and np.array_equal(faces, F)


def test_cursor_jumps_in_both_directions_agree_with_the_replay(torus):
    V, F, c, p = torus
    pm = ProgressiveMesh.from_collapses(V, F, c, p)
    rep = _Replay(V, F, c, p)
    snap = {}
    for k in range(len(c) + 1):
        if k % 37 == 0 or k == len(c):
            rv, rf, rids = rep.mesh()
            snap[len(V) - k] = (rids, rv.copy(), rids[rf])
        if k < len(c):
            rep.step()
    rng = np.random.default_rng(3)
    cur = pm.cursor(0)
    levels = list(snap)
    for n in rng.choice(levels, 60):
        cur.move_to_level(int(n))
        ids, pos, faces = _cursor_in_input_terms(pm, cur)
        want = snap[int(n)]
        assert np.array_equal(ids, want[0]) and np.array_equal(pos, want[1]) and np.array_equal(faces, want[2])


def test_move_to_and_at_faces_pick_the_nearest_level(sphere):
    V, F, c, p = sphere
    pm = ProgressiveMesh.from_collapses(V, F, c, p)
    counts = np.asarray(pm.face_counts)
    cur = pm.cursor()
    for target in [0, 3, 10, 99, 100, 101, 333, 640, 1000, 1279, 1280, 5000]:
        _, f = pm.at_faces(target)
        best = np.abs(counts - target).min()
        assert abs(len(f) - target) == best
        if pm.n_faces_min <= target <= pm.n_faces_max:
            assert abs(len(f) - target) <= max(1, 0.01 * target)     # a closed mesh: every even count
        _, cf = cur.move_to(target)
        assert len(cf) == len(f)


# ----------------------------------------------------------------------------- attributes, unreferenced vertices

def test_point_attributes_and_colors_follow_their_vertex(sphere):
    V, F, c, p = sphere
    s = np.sin(7 * V[:, 0]) + V[:, 2] ** 2                  # a scalar field of the input positions
    colors = (np.abs(V) * 255).astype(np.uint8)
    pm = ProgressiveMesh.from_collapses(V, F, c, p, point_data={"s": s.astype(np.float32)}, colors=colors,
                                        normals=True)
    rep = _Replay(V, F, c, p)
    for _ in range(200):
        rep.step()
    _, rf, rids = rep.mesh()
    m = pm.mesh(vertices=len(V) - 200)
    assert isinstance(m, TriangleMesh) and m.n_points == len(rids)
    np.testing.assert_array_equal(m.point_data["s"], s.astype(np.float32)[rids])
    np.testing.assert_array_equal(m.colors, colors[rids])
    np.testing.assert_array_equal(m.faces, rf)
    assert m.normals is not None
    full = pm.mesh()
    np.testing.assert_array_equal(full.points, V.astype(np.float32))
    np.testing.assert_array_equal(full.point_data["s"], s.astype(np.float32))
    src = TriangleMesh(V, F, point_data={"t": np.arange(len(V), dtype=np.int32)})
    m = pm.mesh(faces=100, source=src)
    _, _, ids = pm.at_faces(100, return_map=True)
    np.testing.assert_array_equal(m.point_data["t"], ids)
    assert "s" not in m.point_data and m.normals is None


def test_unreferenced_vertices_only_at_the_top_levels(sphere):
    V, F, c, p = sphere
    extra = np.array([[5.0, 5.0, 5.0], [6.0, 6.0, 6.0]])
    V2 = np.concatenate([V[:10], extra, V[10:]])             # two unreferenced vertices at 10 and 11
    shift = lambda a: np.where(a >= 10, a + 2, a)
    F2, c2 = shift(F), shift(c)
    pm = ProgressiveMesh.from_collapses(V2, F2, c2, p)
    assert pm.n_vertices_min == len(V) - len(c)
    assert pm.n_vertices_max == len(V2)
    v, f = pm.level(pm.n_vertices_max)
    assert np.array_equal(v, V2) and np.array_equal(f, F2)
    _, _, ids = pm.level(pm.n_vertices_max - 2, return_map=True)
    assert 10 not in ids and 11 not in ids and len(ids) == len(V)
    v, f = pm.at_faces(len(F2))                               # equal face counts: the level with most vertices
    assert len(v) == len(V2)
    v, f, ids = pm.level(pm.n_vertices_min, return_map=True)
    assert np.isin(np.arange(len(ids)), f).all()              # the base has only vertices of its faces


def test_degenerate_input_faces_exist_only_at_the_full_level(sphere):
    V, F, c, p = sphere
    F2 = np.concatenate([F, [[0, 0, 1]]])
    pm = ProgressiveMesh.from_collapses(V, F2, c, p)
    assert pm.n_faces_max == len(F2)
    v, f = pm.level(pm.n_vertices_max)
    assert np.array_equal(f, F2)
    assert pm.faces_at(pm.n_vertices_max - 1) == len(F) - 2


# ----------------------------------------------------------------------------- files

def test_save_load_round_trip(sphere, tmp_path):
    V, F, c, p = sphere
    pm = ProgressiveMesh.from_collapses(V, F, c, p, point_data={"s": V[:, 0].copy(), "v": V * 2}, normals=True)
    path = pm.save(tmp_path / "sphere.pmesh")
    assert path.is_file() and [q.name for q in tmp_path.iterdir()] == ["sphere.pmesh"]
    pm2 = load_progressive(path)
    np.testing.assert_array_equal(pm2.face_counts, pm.face_counts)
    for n in [pm.n_vertices_min, pm.n_vertices_min + 5, 300, pm.n_vertices_max]:
        for a, b in zip(pm.level(n), pm2.level(n)):
            np.testing.assert_array_equal(a, b)
    m = pm2.mesh(faces=500)
    assert abs(m.n_faces - 500) <= 5 and m.normals is not None
    _, _, ids = pm2.at_faces(500, return_map=True)
    np.testing.assert_array_equal(m.point_data["s"], V[ids, 0])
    np.testing.assert_array_equal(m.point_data["v"], 2 * V[ids])
    cur = pm2.cursor(0)
    cur.move_to(len(F))
    _, pos, faces = _cursor_in_input_terms(pm2, cur)
    assert np.array_equal(pos, V) and np.array_equal(faces, F)


def _saved(pm, tmp_path):
    path = pm.save(tmp_path / "m.pmesh")
    with np.load(path) as z:
        return path, {k: z[k] for k in z.files}


@pytest.mark.parametrize("change, message", [
    (lambda d: d.pop("parent"), "lacks the array 'parent'"),
    (lambda d: d.update(format=np.array("something.else")), "format tag"),
    (lambda d: d.update(version=np.array(99)), "version 99"),
    (lambda d: d.update(parent=d["parent"] + 10**6), "parent"),
    (lambda d: d.update(faces=d["faces"] + 10**6), "face indices"),
    (lambda d: d.update(vertex_ids=np.zeros_like(d["vertex_ids"])), "permutation"),
    (lambda d: d.update(face_ids=d["face_ids"][:-1]), "face ids"),
    (lambda d: d.update(appear=np.full_like(d["appear"], np.nan)), "non-finite"),
    (lambda d: d.update(before=d["before"][:-1]), "rows"),
    (lambda d: d.update(faces=d["faces"].astype(np.float64)), "type"),
    (lambda d: d.update({"point_data.s": np.zeros(3)}), "point attribute 's'"),
])
def test_malformed_files_are_refused_naming_the_problem(sphere, tmp_path, change, message):
    V, F, c, p = sphere
    path, d = _saved(ProgressiveMesh.from_collapses(V, F, c, p), tmp_path)
    change(d)
    with open(path, "wb") as fh:
        np.savez(fh, **d)
    with pytest.raises(DatasetError, match=message.replace("(", r"\(")):
        load_progressive(path)


def test_truncated_foreign_and_missing_files_are_refused(sphere, tmp_path):
    V, F, c, p = sphere
    path = ProgressiveMesh.from_collapses(V, F, c, p).save(tmp_path / "m.pmesh")
    data = path.read_bytes()
    for cut in [len(data) // 2, len(data) - 30, 10]:
        (tmp_path / "t.pmesh").write_bytes(data[:cut])
        with pytest.raises(DatasetError, match="t.pmesh"):
            load_progressive(tmp_path / "t.pmesh")
    (tmp_path / "x.pmesh").write_text("solid nothing\n")
    with pytest.raises(DatasetError, match="x.pmesh"):
        load_progressive(tmp_path / "x.pmesh")
    with pytest.raises(DatasetError, match="no such file"):
        load_progressive(tmp_path / "absent.pmesh")


# ----------------------------------------------------------------------------- bad arguments

def test_bad_collapse_sequences_and_levels_are_refused(sphere):
    V, F, c, p = sphere
    with pytest.raises(DatasetError, match="removed by two"):
        ProgressiveMesh.from_collapses(V, F, np.concatenate([c[:3], c[:1]]), p[:4])
    bad = c[:5].copy()
    bad[4, 0] = c[0, 1]                                      # keeps a vertex removed earlier
    with pytest.raises(DatasetError, match="keeps vertex"):
        ProgressiveMesh.from_collapses(V, F, bad, p[:5])
    with pytest.raises(DatasetError, match="same vertex"):
        ProgressiveMesh.from_collapses(V, F, [[3, 3]], p[:1])
    with pytest.raises(DatasetError, match="shape"):
        ProgressiveMesh.from_collapses(V, F, c, p[:-1])
    with pytest.raises(DatasetError, match="lie in"):
        ProgressiveMesh.from_collapses(V, F, [[0, len(V)]], p[:1])
    with pytest.raises(DatasetError, match="finite"):
        ProgressiveMesh.from_collapses(V, F, c[:1], [[np.nan, 0, 0]])
    pm = ProgressiveMesh.from_collapses(V, F, c, p)
    with pytest.raises(DatasetError, match="n_vertices"):
        pm.level(pm.n_vertices_min - 1)
    with pytest.raises(DatasetError, match="n_vertices"):
        pm.cursor().move_to_level(pm.n_vertices_max + 1)
    with pytest.raises(DatasetError, match="n_faces"):
        pm.at_faces(-1)
    with pytest.raises(DatasetError, match="n_faces"):
        pm.cursor().move_to(12.5)
    with pytest.raises(DatasetError, match="not both"):
        pm.mesh(faces=10, vertices=10)
    with pytest.raises(DatasetError, match="dtype"):
        LodCursor(pm, np.int32)


def test_no_collapses_is_a_single_level(sphere):
    V, F, _, _ = sphere
    pm = ProgressiveMesh.from_collapses(V, F, np.zeros((0, 2), np.int64), np.zeros((0, 3)))
    assert pm.n_vertices_min == pm.n_vertices_max == len(V) and pm.n_faces_min == len(F)
    v, f = pm.at_faces(3)
    assert np.array_equal(v, V) and np.array_equal(f, F)


# ----------------------------------------------------------------------------- built by quadric collapses

@pytest.mark.parametrize("mesh, chi", [(sphere_mesh(3), 2), (torus_mesh(nu=32, nv=16), 0)])
def test_quadric_progressive_mesh_of_a_closed_input_is_manifold_at_every_level(mesh, chi):
    pm = progressive_mesh(mesh)
    assert pm.n_faces_min <= 20 and pm.n_faces_max == mesh.n_faces
    cur = pm.cursor(0)
    previous = -1
    for n in range(pm.n_vertices_min, pm.n_vertices_max + 1):
        _, f = cur.move_to_level(n)
        f = f.astype(np.int64)
        assert (_edge_counts(f) == 2).all() and _euler(f) == chi and len(np.unique(f)) == n
        assert len(f) >= previous
        previous = len(f)
    _, pos, faces = _cursor_in_input_terms(pm, cur)
    assert np.array_equal(pos, mesh.points.astype(np.float64)) and np.array_equal(faces, mesh.faces)


def test_quadric_progressive_mesh_carries_attributes_reports_progress_and_cancels():
    m = sphere_mesh(3)
    s = np.asarray(m.points[:, 2], np.float32) * 3
    src = TriangleMesh(m.points, m.faces, normals=m.normals, colors=np.full((m.n_points, 3), 200, np.uint8),
                       point_data={"s": s})
    seen = []
    pm = progressive_mesh(src, progress=lambda f, msg: seen.append(f))
    assert seen[-1] == 1.0 and all(b >= a for a, b in zip(seen, seen[1:]))
    out = pm.mesh(faces=300)
    _, _, ids = pm.at_faces(300, return_map=True)
    assert abs(out.n_faces - 300) <= 3 and out.normals is not None
    np.testing.assert_array_equal(out.point_data["s"], s[ids])
    assert out.colors.shape == (len(ids), 3)
    pm_endpoint = progressive_mesh(src, placement="endpoint", faces=200)
    assert pm_endpoint.n_faces_min == 200
    v, _, ids = pm_endpoint.at_faces(400, return_map=True)
    np.testing.assert_array_equal(v, np.asarray(m.points, np.float64)[ids])     # endpoint: input positions
    token = CancelToken()
    token.cancel()
    with pytest.raises(Cancelled):
        progressive_mesh(src, cancel=token)
    with pytest.raises(DatasetError, match="placement"):
        progressive_mesh(src, placement="middle")
    with pytest.raises(DatasetError, match="faces"):
        progressive_mesh(src, faces=0)


def test_bunny_levels_keep_its_topology_and_the_full_level_is_the_scan(shared_data):
    m = read(shared_data / "stanford-bunny.obj")
    pm = progressive_mesh(m)
    assert pm.n_faces_max == m.n_faces == 69_451
    assert pm.n_faces_min < 200
    # its 1,113 unreferenced vertices come back only in the top levels
    assert pm.n_vertices_max - pm.n_vertices_min - pm.n_splits == 1_113
    full = pm.mesh()
    assert np.array_equal(full.points, m.points) and np.array_equal(full.faces, m.faces)
    cur = pm.cursor(dtype=np.float32)
    for target in [50_000, 20_000, 6_945, 1_000, 0, 35_000, 69_451]:
        _, f = cur.move_to(target)
        if target >= pm.n_faces_min:
            assert abs(len(f) - target) <= 0.01 * target
        f = f.astype(np.int64)
        counts = _edge_counts(f)
        assert (counts <= 2).all() and _euler(f) == -3       # the scan's Euler characteristic at every level
    _, pos, faces = _cursor_in_input_terms(pm, cur)
    assert np.array_equal(pos, m.points) and np.array_equal(faces, m.faces)

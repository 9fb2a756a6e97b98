"""Loop subdivision, red-green adaptive refinement and attribute transfer: counts per level (faces x4,
V + E vertices, 2E + 3F edges, counted here), closed meshes stay closed, manifold and oriented with the
same Euler characteristic, boundaries stay on the boundary curve, the Loop weights of the text, the limit
of an icosahedron approaching a sphere, stencils, conforming adaptive refinement (no T-junctions, counted
here), attribute transfer exact on linear fields, non-manifold input, bad input."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from splatview.algorithms.core.datasets import DatasetError, TriangleMesh
from splatview.algorithms.core.progress import Cancelled, CancelToken
from splatview.algorithms.mesh.subdivide import (
    MAX_FACES,
    adaptive_refine,
    adaptive_refine_arrays,
    curvature_magnitude,
    loop_arrays,
    loop_subdivide,
    transfer_attributes,
)
from splatview.algorithms.reconstruct.metrics import point_mesh_distance
from splatview.assets.surfaces import sphere_mesh, torus_mesh

# ---------------------------------------------------------------------------------------------- helpers

def _edges(faces):
    """Undirected edges, their face counts, and how many directed edges repeat (0: consistently oriented)."""
    f = np.asarray(faces, np.int64)
    n = int(f.max()) + 1
    a = f.ravel()
    b = f[:, [1, 2, 0]].ravel()
    ukey, count = np.unique(np.minimum(a, b) * n + np.maximum(a, b), return_counts=True)
    _, dcount = np.unique(a * n + b, return_counts=True)
    return np.stack([ukey // n, ukey % n], axis=1), count, int((dcount > 1).sum())


def _euler(n_vertices, faces):
    """V - E + F over the vertices some face uses (``n_vertices`` only checks that none is out of range)."""
    und, _, _ = _edges(faces)
    assert int(np.max(faces)) < n_vertices
    return len(np.unique(faces)) - len(und) + len(faces)


def _boundary_loops(faces):
    """Number of boundary loops (components of the boundary edges) and the boundary edges."""
    und, count, _ = _edges(faces)
    b = und[count == 1]
    parent = {int(v): int(v) for v in np.unique(b)}

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for a, c in b:
        ra, rc = find(int(a)), find(int(c))
        if ra != rc:
            parent[ra] = rc
    return len({find(v) for v in parent}), b


def _grid(n=12, size=1.0, jitter=0.0, seed=0):
    """A flat n x n square grid in z = 0 over [0, size]^2 (2 n^2 triangles, counter-clockwise from +z)."""
    x = np.linspace(0.0, size, n + 1)
    gx, gy = np.meshgrid(x, x, indexing="ij")
    v = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=1)
    if jitter:
        inner = (gx.ravel() > 0) & (gx.ravel() < size) & (gy.ravel() > 0) & (gy.ravel() < size)
        rng = np.random.default_rng(seed)
        v[inner, :2] += rng.uniform(-jitter, jitter, (int(inner.sum()), 2)) * size / n
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    f = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return v, f


def _hemisphere(nu=24, nv=6):
    """The upper unit hemisphere on a latitude-longitude grid: nv rings from the equator (z = 0, the
    boundary) up to a pole vertex, outward winding."""
    lat = np.linspace(0.0, np.pi / 2, nv + 1)[:-1]
    lon = np.linspace(0.0, 2 * np.pi, nu, endpoint=False)
    la, lo = np.meshgrid(lat, lon, indexing="ij")
    v = np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)], axis=-1).reshape(-1, 3)
    v = np.concatenate([v, [[0.0, 0.0, 1.0]]])
    idx = np.arange(nv * nu).reshape(nv, nu)
    a, b = idx[:-1], np.roll(idx[:-1], -1, axis=1)
    c, d = np.roll(idx[1:], -1, axis=1), idx[1:]
    f = np.concatenate([np.stack([a.ravel(), b.ravel(), c.ravel()], 1), np.stack([a.ravel(), c.ravel(), d.ravel()], 1)])
    top = idx[-1]
    f = np.concatenate([f, np.stack([top, np.roll(top, -1), np.full(nu, nv * nu)], 1)])
    return v, f


def _segment_distance(p, a, b):
    """Distance of each point p (K, 3) to the nearest of the segments a-b (S, 3)."""
    d = b - a
    t = np.clip(np.einsum("ksj,sj->ks", p[:, None, :] - a[None], d) / np.einsum("sj,sj->s", d, d), 0.0, 1.0)
    q = a[None] + t[..., None] * d[None]
    return np.linalg.norm(p[:, None, :] - q, axis=2).min(axis=1)


def _t_junctions(v, faces):
    """Vertices lying strictly inside an edge they are not an end of (collinear within 1e-9)."""
    und, _, _ = _edges(faces)
    a, b = v[und[:, 0]], v[und[:, 1]]
    used = np.unique(faces)
    tree = cKDTree(v[used])
    d = b - a
    L = np.linalg.norm(d, axis=1)
    bad = 0
    for e, near in enumerate(tree.query_ball_point(0.5 * (a + b), 0.5 * L * (1 + 1e-9))):
        w = v[used[near]] - a[e]
        t = w @ d[e] / L[e] ** 2
        off = np.linalg.norm(w - t[:, None] * d[e], axis=1)
        bad += int(((t > 1e-6) & (t < 1 - 1e-6) & (off < 1e-9 * L[e])).sum())
    return bad


# ---------------------------------------------------------------------------------------------- Loop

@pytest.mark.parametrize("make", ["sphere", "grid", "torus"])
def test_loop_counts_faces_times_four_vertices_plus_edges_edges_2e_plus_3f(make):
    if make == "sphere":
        s = sphere_mesh(1)
        v, f = np.asarray(s.points, np.float64), np.asarray(s.faces, np.int64)
    elif make == "torus":
        t = torus_mesh(nu=16, nv=8)
        v, f = np.asarray(t.points, np.float64), np.asarray(t.faces, np.int64)
    else:
        v, f = _grid(6)
    for level in (1, 2, 3):
        v2, f2, st = loop_arrays(v, f, level)
        prev_v, prev_f = (v, f) if level == 1 else loop_arrays(v, f, level - 1)[:2]
        e_prev = len(_edges(prev_f)[0])
        assert len(f2) == 4 * len(prev_f) == 4 ** level * len(f)
        assert len(v2) == len(prev_v) + e_prev
        assert len(_edges(f2)[0]) == 2 * e_prev + 3 * len(prev_f)
        assert st.shape == (len(v2), len(v))


@pytest.mark.parametrize("mesh,chi", [(sphere_mesh(1), 2), (torus_mesh(nu=16, nv=8), 0)])
def test_loop_keeps_a_closed_mesh_closed_manifold_oriented_with_its_euler_characteristic(mesh, chi):
    v, f = np.asarray(mesh.points, np.float64), np.asarray(mesh.faces, np.int64)
    assert _euler(len(v), f) == chi
    v2, f2, _ = loop_arrays(v, f, 2)
    _, count, repeated = _edges(f2)
    assert (count == 2).all()
    assert repeated == 0
    assert _euler(len(v2), f2) == chi
    # the orientation follows the input: outward normals stay outward (positive signed volume)
    p = v2[f2]
    assert np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() > 0


def test_loop_weights_are_those_of_the_text_on_the_icosahedron():
    s = sphere_mesh(0)                                              # every vertex of valence 5
    v, f = np.asarray(s.points, np.float64), np.asarray(s.faces, np.int64)
    _, _, st = loop_arrays(v, f, 1)
    st = st.toarray()
    und, _, _ = _edges(f)
    n = 5
    beta = (5 / 8 - (3 / 8 + np.cos(2 * np.pi / n) / 4) ** 2) / n
    for i in range(len(v)):
        ring = np.unique(und[(und == i).any(axis=1)])
        ring = ring[ring != i]
        assert st[i, i] == pytest.approx(1 - n * beta)
        np.testing.assert_allclose(st[i, ring], beta)
        assert np.count_nonzero(st[i]) == 1 + n
    # each edge's new vertex: 3/8 of its ends, 1/8 of the two opposite corners; find it by its ends
    for a, b in und[:5]:
        rows = np.flatnonzero((np.abs(st[len(v):, a] - 3 / 8) < 1e-12) & (np.abs(st[len(v):, b] - 3 / 8) < 1e-12))
        assert len(rows) == 1
        row = st[len(v) + rows[0]]
        opp = [int(x) for t in f if a in t and b in t for x in t if x not in (a, b)]
        assert sorted(np.flatnonzero(row)) == sorted([a, b] + opp)
        np.testing.assert_allclose(row[opp], 1 / 8)


def test_loop_matches_trimesh_on_a_closed_mesh():
    trimesh = pytest.importorskip("trimesh")
    t = torus_mesh(nu=12, nv=8)
    v, f = np.asarray(t.points, np.float64), np.asarray(t.faces, np.int64)
    v2, f2, _ = loop_arrays(v, f, 2)
    tv, tf = trimesh.remesh.subdivide_loop(v, f, iterations=2)
    assert len(tf) == len(f2) and len(tv) == len(v2)
    ours = v2[np.lexsort(np.round(v2, 9).T)]
    theirs = tv[np.lexsort(np.round(tv, 9).T)]
    np.testing.assert_allclose(ours, theirs, atol=1e-9)


def _max_dihedral(v, f):
    """The largest angle between the normals of two faces on an edge, in degrees (closed mesh)."""
    p = v[f]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    face = np.tile(np.arange(len(f)), 3)
    key = np.sort(directed, axis=1)
    order = np.lexsort(key.T[::-1])
    pairs = face[order].reshape(-1, 2)
    return np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", n[pairs[:, 0]], n[pairs[:, 1]]), -1, 1))).max()


def test_loop_limit_of_an_icosahedron_approaches_a_smooth_round_surface():
    s = sphere_mesh(0)
    v, f = np.asarray(s.points, np.float64), np.asarray(s.faces, np.int64)
    spreads, means, creases = [], [], [_max_dihedral(v, f)]
    for level in range(1, 6):
        v2, f2, _ = loop_arrays(v, f, level)
        r = np.linalg.norm(v2, axis=1)
        spreads.append((r.max() - r.min()) / r.mean())
        means.append(r.mean())
        creases.append(_max_dihedral(v2, f2))
    # the surface gets smoother: the largest dihedral angle falls by about half per level
    assert all(b < 0.7 * a for a, b in zip(creases, creases[1:]))
    assert creases[-1] < 2.0
    # the radii converge (the mean radius changes by about a quarter as much each level) to a near-round limit
    steps = np.abs(np.diff(means))
    assert all(b < 0.5 * a for a, b in zip(steps, steps[1:]))
    assert spreads[-1] < 0.02


def test_stencil_rows_sum_to_one_and_map_the_positions():
    v, f = _grid(8, jitter=0.3)
    v[:, 2] = np.sin(3 * v[:, 0]) * v[:, 1]
    v2, f2, st = loop_arrays(v, f, 2)
    np.testing.assert_allclose(np.asarray(st.sum(axis=1)).ravel(), 1.0, atol=1e-12)
    assert st.data.min() >= 0
    np.testing.assert_allclose(st @ v, v2, atol=1e-12)
    # the same as stepping one level twice, and as the stencil-free path
    va, fa, sa = loop_arrays(v, f, 1)
    vb, fb, sb = loop_arrays(va, fa, 1)
    np.testing.assert_allclose(np.sort(vb, axis=0), np.sort(v2, axis=0), atol=1e-12)
    v3, f3, none = loop_arrays(v, f, 2, stencil=False)
    assert none is None
    np.testing.assert_array_equal(f3, f2)
    np.testing.assert_allclose(v3, v2, atol=1e-12)


def test_loop_subdivide_interpolates_point_attributes_with_the_stencil():
    v, f = _grid(8, jitter=0.3)
    labels = np.where(v[:, 0] < 0.5, 3, 7).astype(np.int32)
    colors = np.tile(np.array([[10, 200, 30]], np.uint8), (len(v), 1))
    mesh = TriangleMesh(v, f, normals=np.tile([0, 0, 1.0], (len(v), 1)), colors=colors,
                        point_data={"x": v[:, 0].copy(), "label": labels, "vec": v[:, :2].copy()},
                        cell_data={"id": np.arange(len(f), dtype=np.int32)})
    out = loop_subdivide(mesh, 2)
    assert len(out.faces) == 16 * len(f)
    # a linear attribute follows the (affine-invariant) rules as the positions do
    np.testing.assert_allclose(out.point_data["x"], out.points[:, 0], atol=1e-6)
    np.testing.assert_allclose(out.point_data["vec"], out.points[:, :2], atol=1e-6)
    assert out.point_data["label"].dtype == np.int32
    assert set(np.unique(out.point_data["label"])) <= set(range(3, 8))
    assert (out.colors == colors[0]).all()
    np.testing.assert_array_equal(out.cell_data["id"], np.repeat(np.arange(len(f)), 16))
    np.testing.assert_allclose(out.normals, np.tile([0, 0, 1.0], (len(out.points), 1)), atol=1e-6)


def test_flat_grid_boundary_stays_one_loop_on_the_input_boundary():
    v, f = _grid(10, jitter=0.3)
    loops0, b0 = _boundary_loops(f)
    v2, f2, st = loop_arrays(v, f, 2)
    loops2, b2 = _boundary_loops(f2)
    assert loops0 == loops2 == 1
    assert len(b2) == 4 * len(b0)
    bv = np.unique(b2)
    # boundary vertices depend on boundary vertices only, and lie on the input square's sides up to the four
    # corners, which the 3/4, 1/8, 1/8 rule cuts inward by an eighth of an edge
    cols = np.unique(st[bv].tocoo().col)
    assert set(cols.tolist()) <= set(np.unique(b0).tolist())
    d = _segment_distance(v2[bv], v[b0[:, 0]], v[b0[:, 1]])
    h = 1.0 / 10
    corners = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], float)
    near_corner = np.linalg.norm(v2[bv, None, :2] - corners[None], axis=2).min(axis=1) < h
    assert d.max() < h / 4
    assert d[~near_corner].max() < 1e-12                             # on the sides away from the corners
    assert np.abs(v2[:, 2]).max() == 0.0


def test_new_boundary_vertices_are_midpoints_and_old_ones_take_three_quarters():
    v, f = _hemisphere(12, 3)
    _, b0 = _boundary_loops(f)
    v1, f1, st = loop_arrays(v, f, 1)
    st = st.toarray()
    for a, c in b0:
        rows = np.flatnonzero((st[len(v):, a] == 0.5) & (st[len(v):, c] == 0.5))
        assert len(rows) == 1
        assert np.count_nonzero(st[len(v) + rows[0]]) == 2
    for i in np.unique(b0):
        along = np.unique(b0[(b0 == i).any(axis=1)])
        along = along[along != i]
        assert st[i, i] == 0.75
        np.testing.assert_allclose(st[i, along], 0.125)
        assert np.count_nonzero(st[i]) == 3


def test_hemisphere_boundary_stays_in_its_plane_and_near_its_circle():
    v, f = _hemisphere()
    _, b0 = _boundary_loops(f)
    v2, f2, _ = loop_arrays(v, f, 2)
    loops, b2 = _boundary_loops(f2)
    assert loops == 1 and len(b2) == 4 * len(b0)
    bv = np.unique(b2)
    np.testing.assert_allclose(v2[bv, 2], 0.0, atol=1e-12)
    d = _segment_distance(v2[bv], v[b0[:, 0]], v[b0[:, 1]])
    h = np.linalg.norm(v[b0[:, 0]] - v[b0[:, 1]], axis=1).max()
    assert d.max() < 0.1 * h
    assert _euler(len(v2), f2) == _euler(len(v), f) == 1


def test_non_manifold_edges_and_pinched_vertices_take_crease_rules():
    # three triangles on the edge 0-1, plus a second fan touching vertex 5 at a single point (a bowtie)
    v = np.array([[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0], [0.5, 0, 1], [2, 0, 0], [3, 1, 0], [3, -1, 0],
                  [1.5, 1, 0], [1.5, -1, 0]], float)
    f = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4], [5, 6, 7], [5, 8, 9]])
    v2, f2, st = loop_arrays(v, f, 1)
    st = st.toarray()
    assert len(f2) == 20
    np.testing.assert_allclose(loop_arrays(v, f, 1, stencil=False)[0], v2, atol=1e-15)   # kernel path
    assert np.isfinite(v2).all()
    np.testing.assert_allclose(st.sum(axis=1), 1.0)
    # the new vertex of the non-manifold edge is its midpoint
    rows = np.flatnonzero((st[:, 0] == 0.5) & (st[:, 1] == 0.5))
    assert len(rows) == 1
    np.testing.assert_allclose(v2[rows[0]], [0.5, 0, 0])
    # the pinched vertex stays; its fans keep their own boundary
    assert st[5, 5] == 1.0
    _, count, _ = _edges(f2)
    assert count.max() == 3


@pytest.mark.parametrize("faces", [[[0, 1, 2], [0, 2, 2], [2, 1, 3]],         # a face with a repeated corner
                                   [[0, 1, 2], [0, 1, 2], [1, 3, 2]],         # the same face twice
                                   [[0, 1, 2], [0, 2, 1], [1, 3, 2]]])        # and once reversed
def test_degenerate_and_duplicate_faces_subdivide_with_weights_summing_to_one(faces):
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.5]], float)
    f = np.array(faces)
    v2, f2, st = loop_arrays(v, f, 3)
    assert len(f2) == 64 * len(f)
    np.testing.assert_allclose(np.asarray(st.sum(axis=1)).ravel(), 1.0, atol=1e-12)
    np.testing.assert_allclose(loop_arrays(v, f, 3, stencil=False)[0], v2, atol=1e-12)
    v3, f3, s3 = adaptive_refine_arrays(v, f, v[:, 0], 0.4, levels=2)
    np.testing.assert_allclose(np.asarray(s3.sum(axis=1)).ravel(), 1.0, atol=1e-12)


def _cube():
    """The closed cube [-1, 1]^3: 8 vertices, 12 outward triangles."""
    v = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    f = np.array([t for a, b, c, d in quads for t in ([a, b, c], [a, c, d])])
    return v, f


def test_sharp_creases_keep_a_cube_a_cube():
    v, f = _cube()
    p = v[f]
    assert np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])).min() > 0
    v2, f2, st = loop_arrays(v, f, 3, crease_angle=45.0)
    # every vertex on the cube's surface, the corners fixed, the edges straight
    np.testing.assert_allclose(np.abs(v2).max(axis=1), 1.0, atol=1e-12)
    np.testing.assert_array_equal(v2[:8], v)
    on_edges = (np.abs(np.abs(v2) - 1) < 1e-12).sum(axis=1) >= 2
    assert on_edges.sum() == 8 + 12 * (2 ** 3 - 1)                 # corners, and 7 points along each edge
    np.testing.assert_allclose(np.asarray(st.sum(axis=1)).ravel(), 1.0, atol=1e-12)
    np.testing.assert_allclose(loop_arrays(v, f, 3, crease_angle=45.0, stencil=False)[0], v2, atol=1e-12)
    # without creases it rounds off inside the cube
    v3, _, _ = loop_arrays(v, f, 3)
    assert np.abs(v3).max(axis=1).min() < 0.8


def test_fandisk_creases_survive_subdivision_with_a_crease_angle(shared_data):
    from splatview.algorithms import io

    fan = io.read(shared_data / "fandisk.obj")
    v, f = np.asarray(fan.points, np.float64), np.asarray(fan.faces, np.int64)
    n = len(v)
    und, count, _ = _edges(f)
    assert (count == 2).all()

    def normal_angles(vv, ff, pairs):
        """Dihedral angle (degrees) on each listed edge of a closed mesh."""
        p = vv[ff]
        nrm = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        directed = np.concatenate([ff[:, [0, 1]], ff[:, [1, 2]], ff[:, [2, 0]]])
        face = np.tile(np.arange(len(ff)), 3)
        m = len(vv)
        key = directed.min(axis=1) * m + directed.max(axis=1)
        order = np.argsort(key, kind="stable")
        two = face[order].reshape(-1, 2)
        ukey = key[order][::2]
        want = pairs.min(axis=1) * m + pairs.max(axis=1)
        i = np.searchsorted(ukey, want)
        assert (ukey[i] == want).all()
        c = np.einsum("ij,ij->i", nrm[two[i, 0]], nrm[two[i, 1]])
        return np.degrees(np.arccos(np.clip(c, -1, 1)))

    d_in = normal_angles(v, f, und)
    sharp = np.flatnonzero(d_in > 60)
    assert len(sharp) > 300
    # the new vertex of input edge e is vertex n + e (edges numbered in (low, high) order, as here); measure
    # the dihedral angle on the half from the edge's low end to it
    halves = np.stack([und[sharp, 0], n + sharp], axis=1)
    ratios = {}
    for angle in (None, 30.0):
        out = loop_subdivide(fan, 1, crease_angle=angle)
        ratios[angle] = normal_angles(np.asarray(out.points, np.float64), np.asarray(out.faces, np.int64),
                                      halves) / d_in[sharp]
        _, c2, repeated = _edges(out.faces)
        assert (c2 == 2).all() and repeated == 0
    assert np.median(ratios[30.0]) > 0.99 and np.percentile(ratios[30.0], 5) > 0.95
    assert np.median(ratios[None]) < 0.7


def test_adaptive_refinement_keeps_sharp_creases_over_levels():
    v, f = _cube()
    full, _, _ = adaptive_refine_arrays(v, f, np.ones(8), 0.0, crease_angle=45.0)
    loop1, _, _ = loop_arrays(v, f, 1, crease_angle=45.0)
    np.testing.assert_allclose(full[np.lexsort(np.round(full, 9).T)], loop1[np.lexsort(np.round(loop1, 9).T)],
                               atol=1e-12)
    # refine around one corner three times: every vertex stays on the cube, which stays closed and oriented
    values = -np.linalg.norm(v - 1.0, axis=1)
    v3, f3, _ = adaptive_refine_arrays(v, f, values, -2.5, levels=3, crease_angle=45.0)
    assert len(f3) > 4 * len(f)
    np.testing.assert_allclose(np.abs(v3).max(axis=1), 1.0, atol=1e-12)
    _, count, repeated = _edges(f3)
    assert (count == 2).all() and repeated == 0
    assert _t_junctions(v3, f3) == 0
    soft, _, _ = adaptive_refine_arrays(v, f, values, -2.5, levels=3)
    assert np.abs(soft).max(axis=1).min() < 0.95


def test_bad_crease_angle():
    v, f = _cube()
    for bad in (float("nan"), -1.0, 180.0, "sharp"):
        with pytest.raises(DatasetError, match="crease_angle"):
            loop_arrays(v, f, 1, crease_angle=bad)
        with pytest.raises(DatasetError, match="crease_angle"):
            adaptive_refine_arrays(v, f, np.ones(8), 0.0, crease_angle=bad)


def test_bunny_one_level_doubles_the_boundary_and_keeps_euler(shared_data):
    from splatview.algorithms import io

    bunny = io.read(shared_data / "stanford-bunny.obj")
    f = np.asarray(bunny.faces, np.int64)
    out = loop_subdivide(bunny, 1)
    _, count, _ = _edges(f)
    _, count2, _ = _edges(out.faces)
    assert len(out.faces) == 4 * len(f)
    assert int((count2 == 1).sum()) == 2 * int((count == 1).sum()) == 2 * 223
    assert _euler(out.n_points, out.faces) == _euler(bunny.n_points, f) == -3
    assert np.isfinite(out.points).all()


@pytest.mark.parametrize("levels,words", [(-1, "levels"), (1.5, "levels"), (True, "levels"), (13, "levels"),
                                          (9, "faces")])
def test_loop_refuses_bad_levels_before_allocating(levels, words):
    s = sphere_mesh(2)                                              # 320 faces: 9 levels would make 84M
    assert 320 * 4 ** 9 > MAX_FACES
    with pytest.raises(DatasetError, match=words):
        loop_arrays(s.points, s.faces, levels)
    with pytest.raises(DatasetError, match=words):
        loop_subdivide(s, levels)


def test_loop_refuses_a_stencil_too_large_for_memory_before_allocating():
    v, f = _grid(70)                                                 # 9,800 faces: 6 levels make 40M (allowed)
    assert 9_800 * 4 ** 6 <= MAX_FACES
    with pytest.raises(DatasetError, match="stencil=False"):
        loop_arrays(v, f, 6)


def test_loop_refuses_bad_arrays_and_zero_levels_is_the_identity():
    v, f = _grid(3)
    bad = v.copy()
    bad[2, 1] = np.nan
    with pytest.raises(DatasetError, match="non-finite"):
        loop_arrays(bad, f)
    with pytest.raises(DatasetError, match="face indices"):
        loop_arrays(v, f + 100)
    with pytest.raises(DatasetError, match="TriangleMesh"):
        loop_subdivide((v, f))
    v0, f0, s0 = loop_arrays(v, f, 0)
    np.testing.assert_array_equal(v0, v)
    np.testing.assert_array_equal(f0, f)
    np.testing.assert_array_equal(s0.toarray(), np.eye(len(v)))


def test_loop_can_be_cancelled():
    tok = CancelToken()
    tok.cancel()
    s = sphere_mesh(2)
    with pytest.raises(Cancelled):
        loop_arrays(s.points, s.faces, 2, cancel=tok)


# ---------------------------------------------------------------------------------------------- adaptive

def _closure_in_test(f, marked_faces):
    """Red-green closure written out plainly: faces with >= 2 split edges turn red until none is left."""
    und, _, _ = _edges(f)
    key = {tuple(e): i for i, e in enumerate(und.tolist())}
    fe = np.array([[key[tuple(sorted((int(t[c]), int(t[(c + 1) % 3]))))] for c in range(3)] for t in f])
    red = marked_faces.copy()
    while True:
        split = np.zeros(len(und), bool)
        split[fe[red].ravel()] = True
        k = split[fe].sum(axis=1)
        grow = (k >= 2) & ~red
        if not grow.any():
            return red, k
        red |= grow


def test_adaptive_splits_only_faces_above_threshold_and_their_closure():
    v, f = _grid(12)
    values = v[:, 0] + 0.3 * v[:, 1]
    thr = 0.8
    v2, f2, st = adaptive_refine_arrays(v, f, values, thr, smooth=False)
    red, k = _closure_in_test(f, values[f].mean(axis=1) > thr)
    assert red.sum() > 0 and (~red).sum() > 0
    n_green = int(((k == 1) & ~red).sum())
    assert len(f2) == len(f) + 3 * int(red.sum()) + n_green
    # faces with no split edge are kept as they are
    kept = {tuple(t) for t in f[k == 0].tolist()}
    assert kept <= {tuple(t) for t in f2.tolist()}
    assert len(v2) == len(v) + len(np.unique(_edges(f[red])[0], axis=0))
    # conforming: every edge on <= 2 faces, the boundary is the square's, no vertex inside another edge
    _, count, repeated = _edges(f2)
    assert count.max() == 2 and repeated == 0
    loops, b2 = _boundary_loops(f2)
    assert loops == 1
    assert _t_junctions(v2, f2) == 0
    assert _euler(len(v2), f2) == 1
    # flat: all new vertices on the input's faces, the old ones unmoved, total area unchanged
    np.testing.assert_array_equal(v2[:len(v)], v)
    assert np.abs(v2[:, 2]).max() == 0
    p = v2[f2]
    area = 0.5 * np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2]
    assert (area > 0).all() and area.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(np.asarray(st.sum(axis=1)).ravel(), 1.0)


def test_adaptive_on_a_closed_mesh_stays_closed_oriented_without_t_junctions():
    s = sphere_mesh(2)
    v, f = np.asarray(s.points, np.float64), np.asarray(s.faces, np.int64)
    values = v[:, 2]
    for smooth in (False, True):
        v2, f2, st = adaptive_refine_arrays(v, f, values, 0.2, levels=2, smooth=smooth)
        _, count, repeated = _edges(f2)
        assert (count == 2).all() and repeated == 0
        assert _euler(len(v2), f2) == 2
        assert _t_junctions(v2, f2) == 0
        assert len(v) < len(v2) < len(loop_arrays(v, f, 2)[0])
        np.testing.assert_allclose(st @ v, v2, atol=1e-12)
    # refinement happened where z is high only: the southern faces are untouched
    south = {tuple(t) for t in f[(v[f, 2] < -0.1).all(axis=1)].tolist()}
    assert south <= {tuple(t) for t in f2.tolist()}


def test_adaptive_without_smoothing_keeps_new_vertices_on_the_input_faces():
    s = sphere_mesh(2)
    v, f = np.asarray(s.points, np.float64), np.asarray(s.faces, np.int64)
    v2, f2, _ = adaptive_refine_arrays(v, f, v[:, 0], 0.0, levels=3, smooth=False)
    assert len(v2) > len(v)
    d2, _, _ = point_mesh_distance(v2, v, f)
    assert np.sqrt(d2).max() < 1e-7
    np.testing.assert_array_equal(v2[:len(v)], v)


def test_adaptive_smoothing_moves_only_fully_refined_vertices_by_loops_rules():
    v, f = _grid(10, jitter=0.2)
    v[:, 2] = 0.3 * np.sin(3 * v[:, 0]) * np.cos(2 * v[:, 1])
    v2, f2, _ = adaptive_refine_arrays(v, f, v[:, 0], 0.5, smooth=True)
    loop1, _, _ = loop_arrays(v, f, 1)
    red, k = _closure_in_test(f, v[f].mean(axis=1)[:, 0] > 0.5)
    split = np.zeros(len(f), bool)
    split[red] = True
    unsplit_vertex = np.zeros(len(v), bool)
    unsplit_vertex[f[~split].ravel()] = True
    moved = ~unsplit_vertex
    assert moved.sum() > 10 and (~moved).sum() > 10
    np.testing.assert_allclose(v2[:len(v)][moved], loop1[:len(v)][moved], atol=1e-12)   # Loop's vertex rules
    np.testing.assert_array_equal(v2[:len(v)][~moved], v[~moved])                       # the transition stays
    # every new vertex is Loop's edge point of its edge (both faces of a split edge are input faces)
    edge_points = {tuple(p) for p in np.round(loop1[len(v):], 10).tolist()}
    assert all(tuple(p) in edge_points for p in np.round(v2[len(v):], 10).tolist())
    assert _t_junctions(v2, f2) == 0


def test_adaptive_with_everything_marked_is_one_loop_level():
    t = torus_mesh(nu=12, nv=8)
    v, f = np.asarray(t.points, np.float64), np.asarray(t.faces, np.int64)
    v2, f2, _ = adaptive_refine_arrays(v, f, np.ones(len(v)), 0.0, smooth=True)
    v1, f1, _ = loop_arrays(v, f, 1)
    assert len(f2) == len(f1)
    np.testing.assert_allclose(v2[np.lexsort(np.round(v2, 9).T)], v1[np.lexsort(np.round(v1, 9).T)], atol=1e-12)


def test_adaptive_threshold_above_all_values_changes_nothing():
    v, f = _grid(5)
    values = v[:, 0]
    v2, f2, st = adaptive_refine_arrays(v, f, values, values.max() + 1e-9, levels=3)
    np.testing.assert_array_equal(v2, v)
    np.testing.assert_array_equal(f2, f)
    assert st.shape == (len(v), len(v))
    np.testing.assert_allclose(st.toarray(), np.eye(len(v)))
    mesh = TriangleMesh(v, f, point_data={"s": values})
    out = adaptive_refine(mesh, by="s", threshold=float(np.inf))
    assert len(out.faces) == len(f)


def test_adaptive_levels_refine_further_inside_the_region():
    v, f = _grid(8)
    values = v[:, 0]
    counts = [len(adaptive_refine_arrays(v, f, values, 0.7, levels=k, smooth=False)[1]) for k in (1, 2, 3)]
    assert counts[0] < counts[1] < counts[2]
    v3, f3, _ = adaptive_refine_arrays(v, f, values, 0.7, levels=3, smooth=False)
    assert _t_junctions(v3, f3) == 0
    # refinement stays on the side where x is high
    p = v3[f3]
    area = 0.5 * np.abs(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2])
    cx = p[:, :, 0].mean(axis=1)
    h2 = (1 / 8) ** 2 / 2
    assert area[cx < 0.4].min() == pytest.approx(h2)               # untouched faces there
    assert area[cx > 0.8].max() < h2 / 16 + 1e-12                   # split three times there


def _min_angle(v, f):
    p = v[f]
    out = []
    for c in range(3):
        u = p[:, (c + 1) % 3] - p[:, c]
        w = p[:, (c + 2) % 3] - p[:, c]
        out.append(np.degrees(np.arctan2(np.linalg.norm(np.cross(u, w), axis=1), np.einsum("ij,ij->i", u, w))))
    return np.min(out)


def test_adaptive_levels_never_bisect_a_triangle_twice():
    # right isosceles grid triangles: a green bisection of a leg leaves 18.43 degrees (atan 1/3); bisecting
    # such a half again would leave less
    v, f = _grid(8)
    values = np.hypot(v[:, 0] - 0.5, v[:, 1] - 0.5)                  # refine a ring-shaped front outward
    first = _min_angle(*adaptive_refine_arrays(v, f, values, 0.3, smooth=False)[:2])
    assert first == pytest.approx(np.degrees(np.arctan(1 / 3)), abs=1e-6)
    for levels in (2, 3, 4):
        v2, f2, _ = adaptive_refine_arrays(v, f, values, 0.3, levels=levels, smooth=False)
        assert _min_angle(v2, f2) >= first - 1e-9
        if levels == 3:
            assert _t_junctions(v2, f2) == 0


def test_curvature_magnitude_is_one_over_the_radius_on_a_sphere():
    s = sphere_mesh(4, radius=2.0)
    k = curvature_magnitude(s.points, s.faces)
    assert np.median(k) == pytest.approx(0.5, rel=0.02)


def test_adaptive_by_curvature_refines_the_tips_of_an_ellipsoid():
    s = sphere_mesh(3)
    v = np.asarray(s.points, np.float64) * [3.0, 1.0, 1.0]         # curvature 3 at x = +-3, 1/3..1 elsewhere
    mesh = TriangleMesh(v, s.faces, point_data={"x": v[:, 0].copy()})
    out = adaptive_refine(mesh, by="curvature", threshold=1.5, smooth=False)
    new = np.asarray(out.points[mesh.n_points:], np.float64)
    assert len(new) > 0
    assert np.abs(new[:, 0]).min() > 2.0
    _, count, repeated = _edges(out.faces)
    assert (count == 2).all() and repeated == 0
    np.testing.assert_allclose(out.point_data["x"], out.points[:, 0], atol=1e-5)


def test_adaptive_by_a_vector_attribute_uses_its_length():
    v, f = _grid(6)
    mesh = TriangleMesh(v, f, point_data={"vec": np.stack([v[:, 0], np.zeros(len(v))], 1), "s": v[:, 0].copy()})
    by_vec = adaptive_refine(mesh, by="vec", threshold=0.6)
    by_scalar = adaptive_refine(mesh, by="s", threshold=0.6)
    assert len(f) < len(by_vec.faces) == len(by_scalar.faces)
    np.testing.assert_array_equal(by_vec.faces, by_scalar.faces)


def test_adaptive_and_transfer_report_progress_and_can_be_cancelled():
    s = sphere_mesh(2)
    seen = []
    adaptive_refine_arrays(s.points, s.faces, np.asarray(s.points[:, 2], float), 0.0, levels=2,
                           progress=lambda f, m: seen.append(f))
    assert seen[-1] == 1.0 and all(b >= a for a, b in zip(seen, seen[1:])) and len(seen) >= 4
    tok = CancelToken()
    tok.cancel()
    with pytest.raises(Cancelled):
        adaptive_refine_arrays(s.points, s.faces, np.asarray(s.points[:, 2], float), 0.0, cancel=tok)
    src = TriangleMesh(s.points, s.faces, point_data={"a": np.zeros(s.n_points)})
    with pytest.raises(Cancelled):
        transfer_attributes(src, src, cancel=tok)


def test_adaptive_bad_input():
    v, f = _grid(3)
    mesh = TriangleMesh(v, f, point_data={"s": v[:, 0].copy(), "vec": v[:, :2].copy()})
    with pytest.raises(DatasetError, match="NaN"):
        adaptive_refine_arrays(v, f, v[:, 0], float("nan"))
    with pytest.raises(DatasetError, match="per vertex"):
        adaptive_refine_arrays(v, f, v[:5, 0], 0.5)
    with pytest.raises(DatasetError, match="finite"):
        adaptive_refine_arrays(v, f, np.full(len(v), np.nan), 0.5)
    with pytest.raises(DatasetError, match="levels"):
        adaptive_refine_arrays(v, f, v[:, 0], 0.5, levels=-1)
    with pytest.raises(DatasetError, match="nope"):
        adaptive_refine(mesh, by="nope", threshold=0.5)
    with pytest.raises(DatasetError, match="threshold"):
        adaptive_refine(mesh, by="s")
    with pytest.raises(DatasetError, match="NaN"):
        adaptive_refine(mesh, by="s", threshold=float("nan"))


# ---------------------------------------------------------------------------------------------- transfer

def test_transfer_reproduces_a_linear_field_on_a_flat_mesh():
    v, f = _grid(10, jitter=0.3, seed=1)
    field = 2.0 * v[:, 0] - 3.0 * v[:, 1] + 1.0
    colors = np.tile(np.array([[0.2, 0.4, 0.6]], np.float32), (len(v), 1))
    source = TriangleMesh(v, f, colors=colors, point_data={"f": field, "uv": v[:, :2].copy()})
    # a different triangulation of the same square, inside it
    tv, tf = _grid(7, jitter=0.4, seed=2)
    tv = tv * 0.9 + 0.05
    target = TriangleMesh(tv, tf, point_data={"keep": np.arange(len(tv), dtype=np.int64)})
    out = transfer_attributes(source, target)
    t = np.asarray(out.points, np.float64)
    np.testing.assert_allclose(out.point_data["f"], 2.0 * t[:, 0] - 3.0 * t[:, 1] + 1.0, atol=1e-5)
    np.testing.assert_allclose(out.point_data["uv"], t[:, :2], atol=1e-6)
    np.testing.assert_allclose(out.colors, colors[: len(t)], atol=1e-6)
    np.testing.assert_array_equal(out.point_data["keep"], np.arange(len(tv)))
    np.testing.assert_array_equal(out.faces, target.faces)
    only = transfer_attributes(source, target, names="f")
    assert set(only.point_data) == {"keep", "f"} and only.colors is None


def test_transfer_onto_a_refined_sphere_follows_the_field():
    s = sphere_mesh(2)
    src = TriangleMesh(s.points, s.faces, point_data={"z": np.asarray(s.points[:, 2], np.float64)})
    refined = loop_subdivide(TriangleMesh(s.points, s.faces), 1)
    out = transfer_attributes(src, refined, names=["z"])
    assert np.abs(out.point_data["z"] - out.points[:, 2]).max() < 0.05


def test_transfer_bad_names():
    v, f = _grid(3)
    src = TriangleMesh(v, f, point_data={"a": v[:, 0].copy()})
    with pytest.raises(DatasetError, match="'b'"):
        transfer_attributes(src, src, names=["b"])
    with pytest.raises(DatasetError, match="colors"):
        transfer_attributes(src, src, names=["colors"])
    with pytest.raises(DatasetError, match="TriangleMesh"):
        transfer_attributes(src, (v, f))


def test_t_junction_count_of_the_tests_sees_a_hanging_node():
    # two triangles on the edge 0-1; splitting only one of them at the edge's midpoint leaves vertex 4 inside
    # the other's edge
    v = np.array([[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0], [0.5, 0, 0]], float)
    conforming = np.array([[0, 4, 2], [4, 1, 2], [4, 0, 3], [1, 4, 3]])
    hanging = np.array([[0, 4, 2], [4, 1, 2], [1, 0, 3]])
    assert _t_junctions(v, conforming) == 0
    assert _t_junctions(v, hanging) == 1

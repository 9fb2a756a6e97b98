"""Marching hexahedra on unstructured hexahedra: closed, crack-free surfaces whatever the cells' numbering,
with marching cubes' triangle count on structured data."""
import itertools

import numpy as np
import pytest

from splatview.algorithms.core.datasets import ImageData, UnstructuredGrid
from splatview.algorithms.extract.contour import isosurface, marching_cubes, marching_hexahedra
from splatview.algorithms.extract.cutting import cut
from splatview.algorithms.extract.implicit import Plane

#: VTK hexahedron corner offsets (bottom quad counter-clockwise, then the top one)
_CORNERS = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]])


def _renumberings(proper=True):
    """The 24 rotations (proper) or 24 reflections of the unit cube as permutations of VTK corners: a hex
    numbered ``h[perm]`` is the same hex numbered from another corner (mirrored for reflections)."""
    lut = {tuple(c): i for i, c in enumerate(_CORNERS)}
    out = []
    for axes in itertools.permutations(range(3)):
        for signs in itertools.product((1, -1), repeat=3):
            m = np.zeros((3, 3), int)
            for r, c in enumerate(axes):
                m[r, c] = signs[r]
            if (round(np.linalg.det(m)) == 1) == proper:
                out.append([lut[tuple(((m @ (c - 0.5)) + 0.5).round().astype(int))] for c in _CORNERS])
    return np.array(out)


def _grid_hexes(n):
    """VTK-ordered hexes of an n³-point grid (flat point ids x fastest)."""
    ids = np.arange(n ** 3).reshape((n, n, n), order="F")
    c = [ids[:-1, :-1, :-1], ids[1:, :-1, :-1], ids[1:, 1:, :-1], ids[:-1, 1:, :-1],
         ids[:-1, :-1, 1:], ids[1:, :-1, 1:], ids[1:, 1:, 1:], ids[:-1, 1:, 1:]]
    return np.stack([x.reshape(-1, order="F") for x in c], axis=1)


def _curvilinear(n, seed, proper=True):
    """A warped, jittered n³-point grid's hexes, points shuffled, every hex numbered from a random corner,
    cells shuffled; f = distance to the centre."""
    rng = np.random.default_rng(seed)
    ax = np.linspace(-1, 1, n)
    X = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), -1).reshape(-1, 3, order="F")
    P = X + 0.08 * np.sin(2.5 * X[:, [1, 2, 0]]) + rng.uniform(-0.25, 0.25, X.shape) * (2 / (n - 1))
    hexes = _grid_hexes(n)
    perm = rng.permutation(len(P))
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(P))
    P, hexes = P[perm], inv[hexes]
    sym = _renumberings(proper)
    hexes = np.take_along_axis(hexes, sym[rng.integers(0, 24, len(hexes))], axis=1)
    hexes = hexes[rng.permutation(len(hexes))]
    c = np.array([0.05, -0.03, 0.02])
    return UnstructuredGrid.from_cells(P, {"hexahedron": hexes}, {"f": np.linalg.norm(P - c, axis=1)}), c


def _edge_counts(faces):
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    keys, cnt = np.unique(e, axis=0, return_counts=True)
    return keys, cnt


@pytest.mark.parametrize("seed, iso", [(0, 0.5), (1, 0.73), (2, 0.42)])
def test_closed_level_sets_of_renumbered_curvilinear_hexes_are_closed_spheres(seed, iso):
    ug, c = _curvilinear(14, seed)
    m = isosurface(ug, "f", iso)
    _, cnt = _edge_counts(m.faces)
    assert m.n_faces > 100 and np.all(cnt == 2)                          # every edge in two triangles
    assert m.n_points - len(cnt) + m.n_faces == 2                        # Euler characteristic of a sphere
    v = m.points.astype(np.float64)
    assert np.abs(np.linalg.norm(v - c, axis=1) - iso).max() < 0.1 * iso   # near the level set (linear along edges)
    ctr = v[m.faces].mean(axis=1) - c
    assert (np.einsum("ij,ij->i", m.face_normals(), ctr) > 0).mean() > 0.99   # outwards (increasing f)
    vol = np.einsum("ij,ij->i", v[m.faces[:, 0]] - c, np.cross(v[m.faces[:, 1]] - c, v[m.faces[:, 2]] - c)).sum() / 6
    assert 0.8 < vol / (4 / 3 * np.pi * iso ** 3) < 1.0       # a polyhedron inside the (convex) ball, h ~ 0.15


def test_mirrored_hexes_still_face_increasing_values():
    ug, c = _curvilinear(10, 5, proper=False)
    m = isosurface(ug, "f", 0.6)
    _, cnt = _edge_counts(m.faces)
    assert np.all(cnt == 2)
    ctr = m.points[m.faces].mean(axis=1) - c
    assert (np.einsum("ij,ij->i", m.face_normals(), ctr) > 0).mean() > 0.99


def _open_edges(faces, p0, p1):
    """Edges used by one triangle, as sorted pairs of (source edge) keys: comparable across meshes."""
    keys, cnt = _edge_counts(faces)
    vk = p0.astype(np.int64) * (1 << 31) + p1
    a, b = vk[keys[cnt == 1, 0]], vk[keys[cnt == 1, 1]]
    return {tuple(x) for x in np.sort(np.stack([a, b], 1), axis=1).tolist()}, cnt


@pytest.mark.parametrize("seed", range(4))
def test_no_cracks_across_differently_numbered_neighbours(seed):
    """Random values on a 6³ grid make many ambiguous faces; whatever corner each hex is numbered from,
    the surface is open only where marching cubes' is (the domain boundary) and has its triangle count."""
    rng = np.random.default_rng(seed)
    n = 6
    vals = rng.standard_normal((n, n, n))
    flat = vals.reshape(-1, order="F")
    f_mc, q0, q1, _, _, _ = marching_cubes(vals, 0.1)
    ref_open, ref_cnt = _open_edges(f_mc, q0, q1)
    assert ref_cnt.max() == 2 and len(ref_open) > 0
    P = ImageData((n, n, n)).points
    hexes = _grid_hexes(n)
    for proper in (True, False):
        sym = _renumberings(proper)
        turned = np.take_along_axis(hexes, sym[rng.integers(0, 24, len(hexes))], axis=1)
        faces, p0, p1, t, src = marching_hexahedra(P, turned, flat, 0.1)
        got_open, cnt = _open_edges(faces, p0, p1)
        assert cnt.max() == 2                       # no edge in three or more triangles
        assert got_open == ref_open                 # no crack: open edges only on the domain boundary
        assert len(faces) == len(f_mc)


@pytest.mark.parametrize("iso", [0.0, 0.35, -0.6])
def test_triangle_count_and_vertices_equal_marching_cubes_on_structured_data(iso):
    n = 17
    ax = np.linspace(-1, 1, n)
    X, Y, Z = np.meshgrid(ax, ax, ax, indexing="ij")
    f = np.sin(3 * X) * np.cos(2.2 * Y) + Z ** 2 - 0.3 * X * Y
    f = np.asfortranarray(f + np.random.default_rng(9).normal(0, 0.05, f.shape))   # x fastest: no transposed run
    img = ImageData((n, n, n), (-1, -1, -1), (2 / (n - 1),) * 3, {"f": f})
    ref = isosurface(img, "f", iso)
    ug = UnstructuredGrid.from_cells(img.points, {"hexahedron": _grid_hexes(n)}, {"f": f.reshape(-1, order="F")})
    m = isosurface(ug, "f", iso)
    assert m.n_faces == ref.n_faces > 100 and m.n_points == ref.n_points
    a = np.unique(np.round(ref.points.astype(np.float64), 5), axis=0)
    b = np.unique(np.round(m.points.astype(np.float64), 5), axis=0)
    assert a.shape == b.shape and np.abs(a - b).max() < 1e-4
    assert np.isclose(m.face_areas().sum(), ref.face_areas().sum(), rtol=1e-5)
    # every triangle comes from a hex whose corners bracket the iso value
    _, hexes = ug.cells_of_type(12)
    fv = f.reshape(-1, order="F")[hexes[m.cell_data["source_cell"]]]
    assert np.all((fv.min(axis=1) <= iso) & (fv.max(axis=1) > iso))


def test_plane_cut_of_renumbered_hexes_is_flat_and_interpolates():
    ug, _ = _curvilinear(9, 3)
    P = ug.points.astype(np.float64)
    from splatview.algorithms.extract.probe import with_attributes
    ug = with_attributes(ug, point_data={"g": P @ [0.5, -1.0, 2.0]})
    m = cut(ug, Plane(0.2, 0.4, 0.9, -0.1))
    v = m.points.astype(np.float64)
    assert m.n_faces > 50
    assert np.abs(v @ [0.2, 0.4, 0.9] - 0.1).max() < 1e-5
    assert np.allclose(m.point_data["g"], v @ [0.5, -1.0, 2.0], atol=1e-4)
    _, cnt = _edge_counts(m.faces)
    assert cnt.max() == 2


def test_marching_hexahedra_rejects_bad_cells():
    with pytest.raises(ValueError, match=r"hex indices must lie in \[0, 8\)"):
        marching_hexahedra(np.zeros((8, 3)), [[0, 1, 2, 3, 4, 5, 6, 8]], np.zeros(8))
    with pytest.raises(ValueError, match=r"shape \(M, 8\)"):
        marching_hexahedra(np.zeros((8, 3)), [[0, 1, 2, 3]], np.zeros(8))

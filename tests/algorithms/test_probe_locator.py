"""The cell locator behind probing: trilinear interpolation in (curvilinear, independently numbered)
hexahedra, barycentric in tets, an index built once per source and bounded per bin."""
import numpy as np
import pytest

from splatview.algorithms.core.datasets import PointCloud, StructuredGrid, UnstructuredGrid
from splatview.algorithms.core.locator import CellLocator, cell_locator
from splatview.algorithms.extract.probe import probe, with_attributes

#: VTK hexahedron corner offsets
_CORNERS = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]])


def _trilinear_weights(rst):
    """(n, 8) trilinear shape functions of VTK corners at parametric points (n, 3)."""
    c = _CORNERS[None, :, :]
    r = rst[:, None, :]
    return np.prod(np.where(c == 1, r, 1 - r), axis=2)


def _warped_hexes(n, seed):
    """Hexes of a warped, jittered n³-point grid, points shuffled, each hex numbered from one of its 4
    corners turned about z (a proper renumbering)."""
    rng = np.random.default_rng(seed)
    ax = np.linspace(0, 1, n)
    X = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), -1).reshape(-1, 3, order="F")
    P = X + 0.06 * np.sin(3 * X[:, [1, 2, 0]]) + rng.uniform(-0.2, 0.2, X.shape) / (n - 1)
    ids = np.arange(n ** 3).reshape((n, n, n), order="F")
    c = [ids[:-1, :-1, :-1], ids[1:, :-1, :-1], ids[1:, 1:, :-1], ids[:-1, 1:, :-1],
         ids[:-1, :-1, 1:], ids[1:, :-1, 1:], ids[1:, 1:, 1:], ids[:-1, 1:, 1:]]
    hexes = np.stack([x.reshape(-1, order="F") for x in c], axis=1)
    perm = rng.permutation(len(P))
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(P))
    P, hexes = P[perm], inv[hexes]
    turn = rng.integers(0, 4, len(hexes))                       # quarter turns about the hex's own z axis
    rot = np.array([[0, 1, 2, 3, 4, 5, 6, 7], [1, 2, 3, 0, 5, 6, 7, 4], [2, 3, 0, 1, 6, 7, 4, 5],
                    [3, 0, 1, 2, 7, 4, 5, 6]])
    hexes = np.take_along_axis(hexes, rot[turn], axis=1)
    return P.astype(np.float32).astype(np.float64), hexes


def test_probe_interpolates_curvilinear_hexes_trilinearly():
    """Query points made by the forward trilinear map of known parametric coordinates in known cells:
    probing gives back the trilinear interpolant of the corner values (any point values, not just linear
    fields), and the containing cell's attribute."""
    P, hexes = _warped_hexes(9, 0)
    rng = np.random.default_rng(1)
    f = rng.standard_normal(len(P))
    ug = UnstructuredGrid.from_cells(P, {"hexahedron": hexes}, {"f": f}, {"cid": np.arange(len(hexes), dtype=float)})
    cells = rng.integers(0, len(hexes), 400)
    rst = rng.uniform(0.02, 0.98, (400, 3))
    N = _trilinear_weights(rst)
    q = np.einsum("nc,ncd->nd", N, P[hexes[cells]])
    out = probe(ug, PointCloud(q))
    assert out.point_data["valid"].all()
    expect = (N * f[hexes[cells]]).sum(axis=1)
    qq = out.points.astype(np.float64)                            # PointCloud rounds to float32
    assert np.abs(out.point_data["f"] - expect).max() < 1e-4 * np.abs(f).max() + 20 * np.abs(qq - q).max()
    assert np.array_equal(out.point_data["cid"], cells)


def test_locator_weights_reproduce_the_point_and_outside_is_flagged():
    P, hexes = _warped_hexes(7, 2)
    ug = UnstructuredGrid.from_cells(P, {"hexahedron": hexes})
    loc = cell_locator(ug)
    rng = np.random.default_rng(3)
    q = np.concatenate([rng.uniform(0.1, 0.9, (300, 3)), [[2.0, 0.5, 0.5], [0.5, -1.0, 0.5], [0.5, 0.5, 9.0]]])
    cell, w = loc.locate(q)
    assert (cell[:300] >= 0).all() and (cell[300:] == -1).all()
    X = P[loc.cells[cell[:300]]]                                  # (n, 8, 3)
    assert np.abs(np.einsum("nc,ncd->nd", w[:300], X) - q[:300]).max() < 1e-9
    assert np.allclose(w[:300].sum(axis=1), 1) and w[:300].min() > -1e-7


def test_the_index_is_built_once_per_source_and_bounded_per_bin():
    P, hexes = _warped_hexes(21, 4)                               # 8,000 cells
    ug = UnstructuredGrid.from_cells(P, {"hexahedron": hexes}, {"f": P[:, 0]})
    probe(ug, PointCloud(np.full((1, 3), 0.5)))
    loc = cell_locator(ug)
    assert cell_locator(ug) is loc                                # cached on the (immutable) dataset
    probe(ug, PointCloud(np.full((1, 3), 0.4)))
    assert cell_locator(ug) is loc
    per_bin = np.diff(loc.starts)
    assert per_bin.max() <= 64                                    # a query tests a few cells, not all 8,000
    assert len(loc.items) <= 8 * len(hexes)
    # every cell is listed in the bin of each of its corners
    lo, inv, nb = loc.origin, loc.inverse_bin, loc.bins
    for h in range(0, len(hexes), 97):
        b = np.clip(np.floor((P[hexes[h]] - lo) * inv).astype(int), 0, nb - 1)
        for i, j, k in b:
            s = i + nb[0] * (j + nb[1] * k)
            assert h in loc.items[loc.starts[s]:loc.starts[s + 1]]


def test_mixed_tets_and_hexes_and_structured_sources():
    # a unit cube as one hex next to a unit cube as 5 tets
    P = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
    P = np.concatenate([P, P + [1, 0, 0]])
    tets = np.array([[8, 9, 11, 12], [9, 10, 11, 14], [9, 12, 13, 14], [11, 14, 15, 12], [9, 11, 12, 14]])
    ug = UnstructuredGrid.from_cells(P, {"tetra": tets, "hexahedron": [np.arange(8)]},
                                     {"g": 2 * P[:, 0] - P[:, 1] + 3 * P[:, 2]}, {"cid": np.arange(6.0)})
    q = np.array([[0.5, 0.5, 0.5], [1.5, 0.2, 0.7], [1.9, 0.9, 0.1], [2.5, 0.5, 0.5]])
    out = probe(ug, PointCloud(q))
    assert out.point_data["valid"].tolist() == [1, 1, 1, 0]
    assert np.allclose(out.point_data["g"][:3], q[:3] @ [2, -1, 3], atol=1e-5)
    assert out.point_data["cid"][0] == 5 and set(out.point_data["cid"][1:3].tolist()) <= {0, 1, 2, 3, 4}
    # a StructuredGrid: trilinear in its cells, x*y*z exact on an axis-aligned grid
    ax = np.linspace(0, 2, 5)
    G = np.stack(np.meshgrid(ax, ax ** 1.5, ax, indexing="ij"), -1)
    sg = StructuredGrid(G, {"h": G[..., 0] * G[..., 1] * G[..., 2]})
    q = np.random.default_rng(5).uniform(0.05, 1.95, (100, 3))
    res = probe(sg, PointCloud(q))
    qq = res.points.astype(np.float64)
    assert res.point_data["valid"].all()
    # on an axis-aligned (rectilinear) cell, trilinear interpolation of x*y*z is exact
    assert np.allclose(res.point_data["h"], qq.prod(axis=1), atol=1e-4)


def test_locator_rejects_bad_cells():
    with pytest.raises(ValueError, match=r"shape \(C, 8\)"):
        CellLocator(np.zeros((4, 3)), np.zeros((1, 4), int), [4])
    with pytest.raises(ValueError, match="4 or 8"):
        CellLocator(np.zeros((8, 3)), np.zeros((1, 8), int), [6])
    with pytest.raises(ValueError, match="StructuredGrid or UnstructuredGrid"):
        cell_locator(PointCloud(np.zeros((2, 3))))


def test_probe_of_sliver_hexes_near_their_faces():
    """Points just inside the faces of flat, strongly warped hexes are found (Newton converges from the
    centre) and interpolate a linear field exactly."""
    P, hexes = _warped_hexes(6, 7)
    P = P * [1.0, 1.0, 0.01]                                      # cells 100x flatter than wide
    g = P @ [1.0, -2.0, 300.0]
    ug = with_attributes(UnstructuredGrid.from_cells(P, {"hexahedron": hexes}), point_data={"g": g})
    rng = np.random.default_rng(8)
    cells = rng.integers(0, len(hexes), 300)
    rst = rng.uniform(0, 1, (300, 3))
    rst[np.arange(300), rng.integers(0, 3, 300)] = rng.choice([1e-6, 1 - 1e-6], 300)
    q = np.einsum("nc,ncd->nd", _trilinear_weights(rst), P[hexes[cells]])
    cell, w = cell_locator(ug).locate(q)
    assert (cell >= 0).all()
    X = P[cell_locator(ug).cells[cell]]
    assert np.abs(np.einsum("nc,ncd->nd", w, X) - q).max() < 1e-9

"""Cell selection and connected components of cells measured against independent counts: numpy on the
point mask (the 8 corners of every cell by slicing), scipy.ndimage.label on the cell mask, and a sparse
graph over the cells' shared entities."""
import numpy as np
import pytest
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components as graph_components

from splatview.algorithms.core import cells
from splatview.algorithms.core.datasets import (
    CellType,
    ImageData,
    RectilinearGrid,
    StructuredGrid,
    TriangleMesh,
    UnstructuredGrid,
)
from splatview.algorithms.extract.selection import connected_components, select_cells, subset_cells


def _field(dims, seed=0, nan=True):
    """Smooth random blobs on a grid, with a few NaN points."""
    rng = np.random.default_rng(seed)
    f = ndimage.gaussian_filter(rng.standard_normal(dims), 2.0).astype(np.float32)
    if nan:
        f.reshape(-1)[rng.choice(f.size, 20, replace=False)] = np.nan
    return f


def _corners(f):
    """The values at the corners of every cell of a 3-D point array: a list of 8 arrays of the cell dims."""
    n = [s - 1 for s in f.shape]
    return [f[a:a + n[0], b:b + n[1], c:c + n[2]] for a in (0, 1) for b in (0, 1) for c in (0, 1)]


def _numpy_counts(f, lo, hi):
    inr = [(v >= lo) & (v <= hi) for v in _corners(f)]
    mean = sum(v.astype(np.float64) for v in _corners(f)) / 8
    return {"any": int(np.logical_or.reduce(inr).sum()), "all": int(np.logical_and.reduce(inr).sum()),
            "center": int(((mean >= lo) & (mean <= hi)).sum())}


def _grids(f):
    dims = f.shape
    rng = np.random.default_rng(1)
    axes = [np.cumsum(rng.uniform(0.5, 1.5, d)) for d in dims]
    gp = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    gp = gp + rng.uniform(-0.1, 0.1, gp.shape)
    return [ImageData(dims, origin=(1, 2, 3), spacing=(0.5, 1, 2), point_data={"f": np.asfortranarray(f)}),
            ImageData(dims, point_data={"f": np.ascontiguousarray(f)}),          # C-ordered attribute
            RectilinearGrid(*axes, point_data={"f": f}),
            StructuredGrid(gp, point_data={"f": f})]


@pytest.mark.parametrize("lo,hi", [(0.05, np.inf), (-np.inf, -0.1), (-0.05, 0.08)])
def test_cell_counts_match_numpy_on_the_mask(lo, hi):
    f = _field((23, 17, 14))
    want = _numpy_counts(f, lo, hi)
    for g in _grids(f):
        for crit, n in want.items():
            out = select_cells(g, "f", lo, hi, crit)
            assert out.n_cells == n, (type(g).__name__, crit)


def test_selected_cells_are_the_grid_cells_over_the_source_points():
    f = _field((19, 13, 11), seed=3)
    for g in _grids(f):
        out = select_cells(g, "f", lo=0.02, criterion="any")
        src = out.cell_data["source_cell"]
        assert np.all(np.diff(src) > 0)
        _, conn = cells.grid_cells(g.dims, src)           # source point ids of the kept cells' corners
        _, hexes = out.cells_of_type(CellType.HEXAHEDRON)
        assert len(hexes) == len(src)
        # the output points are the source points, and each output hex has the source hex's corners
        assert np.array_equal(out.points[hexes], g.points[conn])
        flat = g.point_data["f"].reshape(-1, order="F")
        assert np.array_equal(out.point_data["f"][hexes], flat[conn], equal_nan=True)
        # compacted: every output point is used, once
        assert np.array_equal(np.unique(hexes), np.arange(out.n_points))


def test_cell_attributes_time_steps_and_strided_inputs():
    f = _field((15, 12, 10), seed=4, nan=False)
    steps = np.stack([f, -f], axis=3)                         # two time steps
    g = np.arange(14 * 11 * 9, dtype=np.float32).reshape((14, 11, 9), order="F")
    img = ImageData(f.shape, point_data={"f": steps}, cell_data={"g": np.stack([g, g + 1], axis=3)},
                    times=[0.0, 1.0])
    for t, sign in ((0, 1), (1, -1)):
        out = select_cells(img, "f", lo=0.03, criterion="all", time_index=t)
        assert out.n_cells == _numpy_counts(sign * f, 0.03, np.inf)["all"]
        assert np.array_equal(out.cell_data["g"], out.cell_data["source_cell"] + t)
    # a strided view of a bigger array as the attribute
    big = _field((30, 24, 20), seed=5, nan=False)
    view = big[::2, ::2, ::2]
    sel = select_cells(ImageData(view.shape, point_data={"f": view}), "f", lo=0.0, criterion="any")
    assert sel.n_cells == _numpy_counts(view, 0.0, np.inf)["any"]


def test_two_dimensional_and_one_dimensional_grids():
    f2 = _field((20, 1, 15), seed=6, nan=False)
    out = select_cells(ImageData(f2.shape, point_data={"f": f2}), "f", lo=0.0, criterion="all")
    v = f2[:, 0, :] >= 0
    want = int((v[:-1, :-1] & v[1:, :-1] & v[:-1, 1:] & v[1:, 1:]).sum())
    assert out.n_cells == want and np.all(out.cell_types == CellType.QUAD)
    f1 = np.array([0, 2, 0, 3, 3, 0], np.float32).reshape(1, 1, 6)
    line = select_cells(ImageData(f1.shape, point_data={"f": f1}), "f", lo=1, criterion="any")
    assert np.all(line.cell_types == CellType.LINE) and line.cell_data["source_cell"].tolist() == [0, 1, 2, 3, 4]


def _mixed_grid(seed=0):
    """Hexahedra of a 6x5x4 grid, every other one split into 5 tetrahedra, plus triangles on top."""
    rng = np.random.default_rng(seed)
    dims = (7, 6, 5)
    _, hexes = cells.grid_cells(dims)
    pts = np.stack(np.meshgrid(*[np.arange(d, dtype=np.float32) for d in dims], indexing="ij"), -1)
    pts = pts.reshape(-1, 3, order="F")
    split = rng.random(len(hexes)) < 0.5
    five = np.array([[0, 1, 3, 4], [1, 2, 3, 6], [1, 4, 5, 6], [3, 4, 6, 7], [1, 3, 4, 6]])
    tets = hexes[split][:, five].reshape(-1, 4)
    top = np.flatnonzero(pts[:, 2] == dims[2] - 1)
    tri = np.stack([top[:-1 - dims[0]], top[1:-dims[0]], top[1 + dims[0]:]], axis=1)[:10]
    ug = UnstructuredGrid.from_cells(pts, {"hexahedron": hexes[~split], "tetra": tets, "triangle": tri},
                                     point_data={"s": rng.standard_normal(len(pts)).astype(np.float32)})
    return ug


def test_unstructured_counts_match_numpy_on_the_mask():
    ug = _mixed_grid()
    s = ug.point_data["s"]
    inr = s >= 0.3
    want = {"any": 0, "all": 0, "center": 0}
    for _, _, conn in ug.cell_blocks():
        want["any"] += int(inr[conn].any(axis=1).sum())
        want["all"] += int(inr[conn].all(axis=1).sum())
        want["center"] += int((s[conn].astype(np.float64).mean(axis=1) >= 0.3).sum())
    for crit, n in want.items():
        out = select_cells(ug, "s", lo=0.3, criterion=crit)
        assert out.n_cells == n, crit
        src = out.cell_data["source_cell"]
        assert np.array_equal(out.cell_types, ug.cell_types[src])
        # every kept cell has the source cell's corner positions
        for ct in (CellType.HEXAHEDRON, CellType.TETRA, CellType.TRIANGLE):
            ids, conn = out.cells_of_type(ct)
            sids = np.searchsorted(np.flatnonzero(ug.cell_types == ct), src[ids])
            assert np.array_equal(out.points[conn], ug.points[ug.cells_of_type(ct)[1][sids]])


@pytest.mark.parametrize("conn,structure", [("face", 1), ("edge", 2), ("vertex", 3)])
def test_components_of_a_grid_selection_match_ndimage_label(conn, structure):
    rng = np.random.default_rng(7)
    m = ndimage.gaussian_filter(rng.standard_normal((30, 26, 22)), 1.2) > 0.12        # cell mask
    img = ImageData((31, 27, 23), cell_data={"m": m.astype(np.float32)})
    sel = select_cells(img, "m", lo=0.5)
    assert sel.n_cells == int(m.sum())
    lab, n = ndimage.label(m, structure=ndimage.generate_binary_structure(3, structure))
    assert n > 3
    comp = connected_components(sel, conn).cell_data["component"]
    assert int(comp.max()) + 1 == n
    ref = lab.reshape(-1, order="F")[sel.cell_data["source_cell"]]
    # the same partition: each of ours is exactly one of ndimage's
    pairs = np.unique(np.stack([comp, ref], axis=1), axis=0)
    assert len(pairs) == n
    sizes = np.bincount(comp)
    assert np.all(np.diff(sizes) <= 0)                                     # 0 = largest
    assert sorted(sizes.tolist()) == sorted(np.bincount(lab.reshape(-1))[1:].tolist())


def _reference_components(n_cells, blocks, connectivity):
    """Components through shared entities as a sparse graph: cell -> entity edges, labelled by scipy."""
    cid, keys = cells.cell_entity_keys(blocks, connectivity)
    _, kid = np.unique(keys, axis=0, return_inverse=True)
    kid = kid.reshape(-1)
    nk = int(kid.max()) + 1
    g = coo_matrix((np.ones(len(cid)), (cid, n_cells + kid)), shape=(n_cells + nk,) * 2)
    return graph_components(g, directed=False)[1][:n_cells]


@pytest.mark.parametrize("connectivity,fraction", [("vertex", 0.12), ("edge", 0.3), ("face", 0.6)])
def test_cell_components_of_mixed_cells_match_a_sparse_graph(connectivity, fraction):
    ug = _mixed_grid(seed=2)
    keep = np.random.default_rng(3).random(ug.n_cells) < fraction            # break it into pieces
    sub = subset_cells(ug, np.flatnonzero(keep))
    blocks = [(int(sub.cell_types[ids[0]]), ids, c) for _, ids, c in sub.cell_blocks()]
    ours = cells.cell_components(sub.n_cells, blocks, connectivity)
    ref = _reference_components(sub.n_cells, blocks, connectivity)
    assert sub.n_cells > len(np.unique(ours)) == len(np.unique(ref)) > 1
    assert len(np.unique(np.stack([ours, ref], axis=1), axis=0)) == len(np.unique(ref))
    # labels in order of each component's lowest cell id
    first = np.array([np.flatnonzero(ours == c)[0] for c in range(int(ours.max()) + 1)])
    assert np.all(np.diff(first) > 0)


def test_components_of_triangles_sharing_vertices_only():
    # a fan of 6 triangles around point 0 sharing only that vertex, and one far away
    ring = np.array([[np.cos(a), np.sin(a), 0] for a in np.linspace(0, 2 * np.pi, 13)[:-1]])
    pts = np.vstack([[0, 0, 0], ring, [[9, 9, 0], [10, 9, 0], [9, 10, 0]]])
    faces = [[0, 1 + 2 * q, 2 + 2 * q] for q in range(6)] + [[13, 14, 15]]
    mesh = TriangleMesh(pts, faces)
    assert np.bincount(connected_components(mesh, "vertex").cell_data["component"]).tolist() == [6, 1]
    assert connected_components(mesh, "edge").cell_data["component"].max() == 6


def test_seeded_component_of_mixed_cells_is_the_one_nearest_the_seed():
    ug = _mixed_grid(seed=4)
    keep = np.random.default_rng(5).random(ug.n_cells) < 0.12
    sub = subset_cells(ug, np.flatnonzero(keep))
    comp = connected_components(sub, "vertex").cell_data["component"]
    # centres by hand: the mean of each cell's corner positions
    centres = np.array([sub.points[sub.connectivity[sub.offsets[c]:sub.offsets[c + 1]]].astype(np.float64).mean(0)
                        for c in range(sub.n_cells)])
    seed = centres[7] + 0.01
    nearest = int(np.argmin(np.linalg.norm(centres - seed, axis=1)))
    out = connected_components(sub, "vertex", "seed", seed_point=seed)
    assert out.n_cells == int((comp == comp[nearest]).sum())
    want = sub.cell_data["source_cell"][comp == comp[nearest]]
    assert set(out.cell_data["source_cell"].tolist()) == set(want.tolist())


def test_compact_and_subset_connectivity_renumber_like_unique():
    rng = np.random.default_rng(8)
    for hi in (50, 10**7):                          # dense ids (mark and count) and sparse ones (sort)
        c = rng.integers(0, hi, (40, 4))
        used, conn = cells.compact(c)
        want_used, inv = np.unique(c, return_inverse=True)
        assert np.array_equal(used, want_used) and np.array_equal(conn, inv.reshape(c.shape))
    ug = _mixed_grid(seed=6)
    ids = np.sort(rng.choice(ug.n_cells, 30, replace=False))[::-1]           # any order is kept
    conn, off, used = cells.subset_connectivity(ug.connectivity, ug.offsets, ids, ug.n_points)
    assert len(off) == 31 and np.array_equal(np.diff(off), np.diff(ug.offsets)[ids])
    runs = np.concatenate([ug.connectivity[ug.offsets[c]:ug.offsets[c + 1]] for c in ids])
    assert np.array_equal(used, np.unique(runs)) and np.array_equal(used[conn], runs)
    with pytest.raises(ValueError, match="cell ids"):
        cells.subset_connectivity(ug.connectivity, ug.offsets, [ug.n_cells], ug.n_points)

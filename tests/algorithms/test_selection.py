"""Point / cell selection and connected components against counts worked out by hand."""
import time

import numpy as np
import pytest

from splatview.algorithms.core.datasets import CellType, ImageData, PointCloud, TriangleMesh, UnstructuredGrid
from splatview.algorithms.extract.selection import (
    connected_components,
    grid_cell_connectivity,
    select_by_gradient,
    select_cells,
    select_points,
)


def _ramp(dims=(10, 4, 3)):
    """f = i (the x index) at every point; cell attribute g = i of the cell."""
    i = np.meshgrid(*[np.arange(d) for d in dims], indexing="ij")[0].astype(np.float32)
    ci = np.meshgrid(*[np.arange(d - 1) for d in dims], indexing="ij")[0].astype(np.float32)
    return ImageData(dims, point_data={"f": i, "v": np.stack([i, i, i], -1)}, cell_data={"g": ci})


# ----------------------------------------------------------------------------- points


def test_select_points_ops():
    img = _ramp()  # 10 x 4 x 3 points, 12 per x layer
    ge = select_points(img, "f", ">=", 5.5)
    assert isinstance(ge, PointCloud) and ge.n_points == 4 * 12  # i = 6..9
    assert np.all(ge.point_data["f"] >= 6) and ge.point_data["v"].shape == (48, 3)
    assert np.array_equal(img.points[ge.point_data["source_index"]], ge.points)
    assert select_points(img, "f", "<=", 2).n_points == 3 * 12
    assert select_points(img, "f", "range", lo=2, hi=4).n_points == 3 * 12
    assert select_points(img, "f", "approx", 3.0, tol=0.01).n_points == 12
    assert select_points(img, "f", "range", hi=0).n_points == 12
    with pytest.raises(ValueError):
        select_points(img, "f", "range", lo=5, hi=1)
    with pytest.raises(ValueError):
        select_points(img, "f", "==", 1)
    with pytest.raises(Exception):
        select_points(img, "g", ">=", 1)  # a cell attribute


def test_select_points_from_cloud_keeps_extras():
    pc = PointCloud(np.arange(30.0).reshape(10, 3), radii=np.arange(10.0), point_data={"s": np.arange(10.0)})
    out = select_points(pc, None, ">=", 7)
    assert out.n_points == 3 and np.array_equal(out.radii, [7, 8, 9])
    assert np.array_equal(out.point_data["source_index"], [7, 8, 9])


def test_select_by_gradient():
    img = ImageData((6, 5, 4), spacing=(0.5, 2.0, 1.0))
    p = img.points.astype(np.float64)
    lin = (3 * p[:, 0] + 4 * p[:, 1]).reshape(img.dims, order="F")  # |grad| = 5 everywhere
    step = (p[:, 0] >= 1.2).astype(np.float64).reshape(img.dims, order="F")  # jumps between i = 2 and 3
    img = img.replace(point_data={"lin": lin, "step": step})
    assert select_by_gradient(img, "lin", 4.99).n_points == img.n_points
    assert select_by_gradient(img, "lin", 5.01).n_points == 0
    out = select_by_gradient(img, "step", 0.1)
    assert out.n_points == 2 * 5 * 4  # central differences see the jump at i = 2 and i = 3
    assert np.allclose(out.point_data["gradient_magnitude"], 1.0 / (2 * 0.5))
    assert set(np.unique(np.round(out.points[:, 0], 3)).tolist()) == {1.0, 1.5}


# ----------------------------------------------------------------------------- cells


def test_select_cells_ramp_counts_per_criterion():
    img = _ramp()  # cells: 9 x 3 x 2; cell i spans f = i .. i+1
    lo, hi = 3.5, 6.2
    # any: i or i+1 in [3.5, 6.2] -> i in {3,4,5,6};  all: i >= 4 and i+1 <= 6 -> {4,5};  center i+.5 -> {3,4,5}
    expected = {"any": 4 * 6, "all": 2 * 6, "center": 3 * 6}
    for crit, n in expected.items():
        ug = select_cells(img, "f", lo, hi, crit)
        assert isinstance(ug, UnstructuredGrid) and ug.n_cells == n, crit
        assert np.all(ug.cell_types == CellType.HEXAHEDRON)
        src = ug.cell_data["source_cell"]
        ci = src % 9
        want = {"any": {3, 4, 5, 6}, "all": {4, 5}, "center": {3, 4, 5}}[crit]
        assert set(ci.tolist()) == want
        assert np.array_equal(ug.cell_data["g"], ci.astype(np.float32))  # cell attributes travel
    # a cell scalar: all criteria test the cell's own value
    for crit in ("any", "all", "center"):
        assert select_cells(img, "g", 2, 4, crit).n_cells == 3 * 6
    # only lo / only hi
    assert select_cells(img, "f", lo=8.5, criterion="any").n_cells == 1 * 6
    assert select_cells(img, "f", hi=0.5, criterion="all").n_cells == 0


def test_selected_hexes_are_vtk_ordered_unit_cubes():
    img = _ramp((4, 4, 4))
    ug = select_cells(img, "f", lo=-1)
    _, conn = ug.cells_of_type(CellType.HEXAHEDRON)
    p = ug.points.astype(np.float64)[conn]
    rel = p - p[:, :1]
    want = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]])
    assert np.allclose(rel, want[None])
    assert ug.n_points == 64 and np.allclose(ug.point_data["f"], p.reshape(-1, 3)[:0].sum() + ug.points[:, 0])


def test_select_cells_mesh_and_ug():
    # two triangles sharing an edge, scalar at vertices 0..3
    mesh = TriangleMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], [[0, 1, 2], [1, 3, 2]],
                        point_data={"s": np.array([0.0, 1.0, 2.0, 3.0])}, cell_data={"c": np.array([10, 20])})
    out = select_cells(mesh, "s", lo=2.5, criterion="any")
    assert isinstance(out, TriangleMesh) and out.n_faces == 1 and out.cell_data["c"].tolist() == [20]
    assert out.n_points == 3 and sorted(out.point_data["s"].tolist()) == [1.0, 2.0, 3.0]
    assert select_cells(mesh, "s", lo=0.5, criterion="all").n_faces == 1
    assert select_cells(mesh, "s", lo=1.0, criterion="center").n_faces == 2  # means 1.0 and 2.0
    ug = select_cells(_ramp(), "f", 3.5, 6.2, "any")
    again = select_cells(ug, "f", 3.5, 6.2, "all")
    assert again.n_cells == 2 * 6 and np.all(again.cell_data["g"] >= 4)


def test_select_cells_2d_grid_gives_quads():
    img = ImageData((5, 4, 1), point_data={"f": np.arange(20.0)})
    out = select_cells(img, "f", lo=-1)
    assert out.n_cells == 4 * 3 and np.all(out.cell_types == CellType.QUAD)


def test_threshold_128_cubed_is_fast():
    n = 128
    x = np.arange(n, dtype=np.float32)
    f = np.asfortranarray(np.broadcast_to(x[:, None, None] + x[None, :, None] * 0 + x[None, None, :] * 0, (n, n, n)))
    img = ImageData((n, n, n), point_data={"f": f})
    select_cells(img, "f", 100.0, None, "any")  # warm-up
    t = time.perf_counter()
    ug = select_cells(img, "f", 100.0, None, "any")
    dt = time.perf_counter() - t
    assert ug.n_cells == (n - 1 - 99) * (n - 1) ** 2  # i + 1 >= 100 -> i >= 99
    assert dt < 1.0, dt


# ----------------------------------------------------------------------------- components


def _blocks_volume():
    """Cells of two separated boxes set to 1 (cell attribute 'm') and the point indicator 'p'."""
    dims = (16, 14, 12)
    m = np.zeros(tuple(d - 1 for d in dims), np.float32)
    m[1:4, 1:4, 1:4] = 1  # 27 cells
    m[8:10, 7:11, 5:8] = 1  # 2*4*3 = 24 cells
    p = np.zeros(dims, np.float32)
    p[2:6, 2:6, 2:6] = 1  # 64 points
    p[9:12, 9:12, 8:11] = 1  # 27 points
    return ImageData(dims, cell_data={"m": m}, point_data={"p": p})


def test_components_of_two_boxes():
    img = _blocks_volume()
    sel = select_cells(img, "m", lo=0.5)
    assert sel.n_cells == 27 + 24
    lab = connected_components(sel, "face")
    comp = lab.cell_data["component"]
    assert sorted(np.bincount(comp).tolist()) == [24, 27] and np.bincount(comp)[0] == 27  # 0 = largest
    assert connected_components(sel, "vertex", "largest").n_cells == 27
    big = connected_components(sel, "edge", "min_size", min_size=25)
    assert big.n_cells == 27
    seeded = connected_components(sel, "face", "seed", seed_point=(9.0, 9.0, 6.5))
    assert seeded.n_cells == 24 and np.all(seeded.cell_data["source_cell"] >= 0)
    # point-indicator selection with the all-vertex criterion: (4-1)^3 + (3-1)^3 hexes
    selp = select_cells(img, "p", lo=0.5, criterion="all")
    assert sorted(np.bincount(connected_components(selp).cell_data["component"]).tolist()) == [8, 27]


def test_component_connectivity_kinds():
    # three cell blocks: A and B share only a vertex, B and C share an edge
    dims = (7, 7, 4)
    m = np.zeros((6, 6, 3), np.float32)
    m[0, 0, 0] = 1  # A
    m[1, 1, 1] = 1  # B: touches A at point (1,1,1)
    m[2, 2, 1] = 1  # C: touches B along the z-edge at (2,2)
    m[4, 4, 0] = m[4, 5, 0] = 1  # D: two face neighbours, isolated
    img = ImageData(dims, cell_data={"m": m})
    sel = select_cells(img, "m", lo=0.5)
    n = lambda conn: int(connected_components(sel, conn).cell_data["component"].max()) + 1
    assert n("vertex") == 2 and n("edge") == 3 and n("face") == 4


def test_components_on_triangles():
    # two separate triangles + one sharing a vertex with the first
    mesh = TriangleMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 0], [6, 5, 0], [5, 6, 0], [-1, -1, 0], [-1, 0, 0]],
                        [[0, 1, 2], [3, 4, 5], [0, 6, 7]])
    c = connected_components(mesh, "vertex").cell_data["component"]
    assert c[0] == c[2] != c[1]
    assert len(set(connected_components(mesh, "edge").cell_data["component"].tolist())) == 3


def test_image_mask_components():
    img = _blocks_volume()
    out = connected_components(img, 6, mask="p")
    comp = out.point_data["component"]
    assert comp.max() == 2 and (comp == 1).sum() == 64 and (comp == 2).sum() == 27
    lg = connected_components(img, "vertex", "largest", mask=img.point_data["p"] > 0)
    assert (lg.point_data["component"] > 0).sum() == 64
    sd = connected_components(img, 26, "seed", mask="p", seed_point=(10, 10, 9))
    assert (sd.point_data["component"] > 0).sum() == 27
    ms = connected_components(img, 18, "min_size", mask="p", min_size=30)
    assert (ms.point_data["component"] > 0).sum() == 64
    # diagonal neighbours: 6 → 2 components, 26 → 1
    m = np.zeros((4, 4, 4), bool)
    m[1, 1, 1] = m[2, 2, 2] = True
    im = ImageData((4, 4, 4))
    assert connected_components(im, 6, mask=m).point_data["component"].max() == 2
    assert connected_components(im, 18, mask=m).point_data["component"].max() == 2
    assert connected_components(im, 26, mask=m).point_data["component"].max() == 1
    with pytest.raises(ValueError):
        connected_components(im, 6)


def test_grid_cell_connectivity_ids():
    img = ImageData((3, 3, 3))
    kind, conn = grid_cell_connectivity(img, [7])  # cell (1, 1, 1)
    assert kind == "hexahedron"
    assert conn[0].tolist() == [13, 14, 17, 16, 22, 23, 26, 25]


# ----------------------------------------------------------------------------- real data


def _read(path):
    io = pytest.importorskip("splatview.algorithms.io")
    try:
        return io.read(path)
    except Exception as exc:  # noqa: BLE001 - readers written by others
        pytest.skip(f"splatview.algorithms.io cannot read {path.name} yet: {exc}")


def test_mri_cells_ge_50_count_matches_numpy(shared_data):
    import gzip

    img = _read(shared_data / "avg152T1_RL_nifti.nii.gz")
    name = img.default_scalar()
    # independent decode: big-endian NIfTI-1, uint8 data at offset 352, 91 x 109 x 91, x fastest
    raw = np.frombuffer(gzip.open(shared_data / "avg152T1_RL_nifti.nii.gz").read()[352:], np.uint8)
    vol = raw[:91 * 109 * 91].reshape((91, 109, 91), order="F").astype(np.int32)
    assert img.dims == (91, 109, 91)
    corners = [vol[a:a + 90, b:b + 108, c:c + 90] >= 50 for a in (0, 1) for b in (0, 1) for c in (0, 1)]
    any_n = int(np.logical_or.reduce(corners).sum())
    all_n = int(np.logical_and.reduce(corners).sum())
    assert select_cells(img, name, lo=50, criterion="any").n_cells == any_n
    assert select_cells(img, name, lo=50, criterion="all").n_cells == all_n
    assert select_points(img, name, ">=", 50).n_points == int((vol >= 50).sum())


def test_ct_isosurface_500(shared_data):
    from splatview.algorithms.extract.contour import isosurface

    img = _read(shared_data / "headsq" / "quarter.nhdr")
    m = isosurface(img, img.default_scalar(), 500.0)
    assert m.n_faces > 10000
    e = np.sort(np.concatenate([m.faces[:, [0, 1]], m.faces[:, [1, 2]], m.faces[:, [2, 0]]]), axis=1)
    _, cnt = np.unique(e, axis=0, return_counts=True)
    assert cnt.max() <= 2  # manifold edges
    assert (cnt == 1).mean() < 0.02  # closed except where the skin meets the volume border
    assert np.abs(m.point_data[img.default_scalar()] - 500).max() < 1e-2


def test_index_maps_compose_through_chained_selections():
    """Components of a cell selection, and a point selection of a point selection, map back to the first
    source: every kept cell's ``source_cell`` is a source cell whose centre is inside the kept box, and
    every point's ``source_index`` points at the same position in the original cloud."""
    img = _blocks_volume()
    sel = select_cells(img, "m", lo=0.5)
    seeded = connected_components(sel, "face", "seed", seed_point=(9.0, 9.0, 6.5))
    src = seeded.cell_data["source_cell"]
    box2 = np.zeros(tuple(d - 1 for d in img.dims), bool)
    box2[8:10, 7:11, 5:8] = True
    expected = np.flatnonzero(box2.reshape(-1, order="F"))          # flat cell ids, x fastest
    assert np.array_equal(np.sort(src), expected)

    rng = np.random.default_rng(2)
    pos = rng.random((500, 3)).astype(np.float32)
    cloud = PointCloud(pos, point_data={"h": pos[:, 2].astype(np.float32)})
    once = select_points(cloud, "h", ">=", 0.5)
    twice = select_points(once, "h", "<=", 0.75)
    assert np.array_equal(pos[twice.point_data["source_index"]], twice.points)
    z = pos[twice.point_data["source_index"], 2]
    assert np.all((z >= 0.5) & (z <= 0.75))

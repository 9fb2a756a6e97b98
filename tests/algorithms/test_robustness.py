"""Hostile inputs to the algorithms API: each absurd parameter gets a ValueError / DatasetError naming
the parameter and the value (never a raw IndexError / TypeError from deep inside), and the edge
cases that have a well-defined answer give it (checked against values worked out by hand)."""
import numpy as np
import pytest

from splatview.algorithms import io
from splatview.algorithms.core.datasets import DatasetError, ImageData, PointCloud, TriangleMesh, UnstructuredGrid
from splatview.algorithms.extract import cutting, implicit
from splatview.algorithms.extract.contour import isosurface, marching_cubes, marching_tetrahedra
from splatview.algorithms.extract.probe import probe
from splatview.algorithms.extract.selection import connected_components, select_by_gradient, select_cells, select_points
from splatview.algorithms.points import sampling, splats


def _ball(n=6, times=False):
    x = np.linspace(-1, 1, n)
    r = np.sqrt(sum(g ** 2 for g in np.meshgrid(x, x, x, indexing="ij")))
    if times:
        return ImageData((n,) * 3, (-1, -1, -1), (2 / (n - 1),) * 3, point_data={"r": np.stack([r, r + 1], -1)},
                         times=[0.0, 1.0])
    return ImageData((n,) * 3, (-1, -1, -1), (2 / (n - 1),) * 3, point_data={"r": r.astype(np.float32)})


TRI = TriangleMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], point_data={"s": np.array([0.0, 1, 2])})


# ----------------------------------------------------------------------------- bricks and slices


@pytest.mark.parametrize("stride", [1.5, float("nan"), "a", (1, 2), 0, -2, True])
def test_brick_bad_stride_names_it(stride):
    with pytest.raises(ValueError, match="stride must be a positive integer"):
        cutting.extract_brick(_ball(), stride=stride)


def test_brick_huge_stride_keeps_the_first_point_with_sane_spacing():
    out = cutting.extract_brick(_ball(), i=(1, 5), stride=2 ** 70)
    assert out.dims == (1, 1, 1)
    assert np.allclose(out.origin, [-1 + 0.4, -1, -1])   # point (1, 0, 0)
    assert np.isfinite(out.spacing).all() and out.spacing.max() <= 0.4 * 6 + 1e-12


def test_brick_fractional_extent_is_refused():
    with pytest.raises(ValueError, match=r"extent i must be a pair \(lo, hi\) of integers, got \(0.5, 2\)"):
        cutting.extract_brick(_ball(), i=(0.5, 2))


def test_slice_duplicate_axis_and_non_mapping():
    with pytest.raises(ValueError, match="axis 'x' given twice"):
        cutting.slice_axes(_ball(), {"x": 1, "i": 2})
    with pytest.raises(ValueError, match="must be a mapping"):
        cutting.slice_axes(_ball(), ["x"])


def test_grid_surface_time_index_out_of_range():
    sl = cutting.slice_axis(_ball(times=True), "z", 0)
    with pytest.raises(ValueError, match=r"grid_surface: time_index 5 out of range \[0, 2\)"):
        cutting.grid_surface(sl, time_index=5)


def test_point_to_cell_wrong_shape():
    with pytest.raises(DatasetError, match="point_to_cell: expected a point attribute of shape"):
        cutting.point_to_cell(_ball(), np.zeros(5))


# ----------------------------------------------------------------------------- implicit functions and cuts


@pytest.mark.parametrize("make, msg", [
    (lambda: implicit.Sphere((0, 0, 0), float("inf")), "radius must be a finite number > 0, got inf"),
    (lambda: implicit.Sphere((0, 0, 0), "a"), "radius must be a number"),
    (lambda: implicit.Cylinder((0, 0, 0), (0, 0, 1), float("inf")), "radius must be a finite number > 0"),
    (lambda: implicit.Plane(1, 0, 0, float("inf")), "Plane offset D must be a finite number"),
    (lambda: implicit.Plane("a", 0, 0), r"Plane normal \(A, B, C\)"),
    (lambda: implicit.Quadric(*[0] * 10), "a0..a8 are all zero"),
    (lambda: implicit.Quadric(*([0] * 9 + [1])), "constant 1"),
    (lambda: implicit.Box((1, 1, 1), (0, 0, 0)), r"max \(0, 0, 0\) must exceed min \(1, 1, 1\)"),
])
def test_implicit_absurd_parameters(make, msg):
    with pytest.raises(ValueError, match=msg):
        make()


def test_plane_with_huge_coefficients_is_the_unit_plane():
    p = implicit.Plane(1e300, 0, 0, -2e300)     # x = 2: the norm must not overflow
    assert np.allclose(p(np.array([[2.0, 0, 0], [5.0, 1, 1]])), [0.0, 3.0])


def test_cut_refuses_nan_phi_nan_value_and_non_callables():
    img = _ball()
    with pytest.raises(DatasetError, match="NaN or infinite at 216 of 216 points"):
        cutting.cut(img, lambda p: np.full(len(p), np.nan))
    with pytest.raises(ValueError, match="cut: value must be a finite number"):
        cutting.cut(img, implicit.Plane(0, 0, 1, 0), value=float("nan"))
    with pytest.raises(ValueError, match="phi must be a callable"):
        cutting.cut(img, 5)


def test_time_index_on_data_without_time_axis():
    img = _ball()
    with pytest.raises(ValueError, match="time_index 3 given, but the ImageData has no time axis"):
        cutting.cut(img, implicit.Plane(0, 0, 1, 0), time_index=3)
    with pytest.raises(ValueError, match="time_index must be an integer, got 1.5"):
        cutting.cut(_ball(times=True), implicit.Plane(0, 0, 1, 0), time_index=1.5)
    # 0 is the only step of data without time: accepted, same result as None
    a = cutting.cut(img, implicit.Plane(0, 0, 1, 0), time_index=0)
    b = cutting.cut(img, implicit.Plane(0, 0, 1, 0))
    assert a.n_faces == b.n_faces > 0


def test_plane_outside_the_volume_gives_an_empty_mesh():
    out = cutting.cut(_ball(), implicit.Plane(0, 0, 1, 100))
    assert isinstance(out, TriangleMesh) and out.n_points == 0 and out.n_faces == 0


# ----------------------------------------------------------------------------- contouring


def test_isosurface_refuses_nan_scalars_and_nan_iso():
    img = _ball()
    r = img.point_data["r"].copy()
    r[2, 2, 2] = np.nan
    with pytest.raises(DatasetError, match=r"scalar 'r': 1 of 216 values are NaN"):
        isosurface(img.replace(point_data={"r": r}), None, 0.5)
    with pytest.raises(ValueError, match="isosurface: value must be a finite number"):
        isosurface(img, None, float("nan"))
    # NaN in a *time step not contoured* does not matter
    t = _ball(times=True)
    a = t.point_data["r"].copy()
    a[1, 1, 1, 1] = np.nan
    out = isosurface(t.replace(point_data={"r": a}), None, 0.5, time_index=0)
    assert out.n_faces > 0


def test_marching_cubes_rejects_complex_and_object_arrays():
    with pytest.raises(DatasetError, match="real numeric array, got dtype complex128"):
        marching_cubes(np.zeros((3, 3, 3), complex), 0)
    with pytest.raises(DatasetError, match="got dtype object"):
        marching_cubes(np.zeros((3, 3, 3), object), 0)


def test_marching_tetrahedra_index_out_of_range():
    with pytest.raises(DatasetError, match=r"tet indices must lie in \[0, 4\)"):
        marching_tetrahedra(np.zeros((4, 3)), [[0, 1, 2, 9]], np.zeros(4))


# ----------------------------------------------------------------------------- probe


def test_probe_target_must_be_a_dataset_and_time_checked():
    with pytest.raises(DatasetError, match="the target must be a dataset, got ndarray"):
        probe(_ball(), np.zeros((3, 3)))
    pc = PointCloud(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="probe: time_index 5 given, but the ImageData has no time axis"):
        probe(_ball(), pc, time_index=5)


def test_probe_empty_target_and_flat_source():
    out = probe(_ball(), PointCloud(np.zeros((0, 3))))
    assert out.n_points == 0 and out.point_data["valid"].shape == (0,)
    # a 5x5x1 grid of f = x + 2y: inside its plane bilinear, off the plane invalid (NaN)
    x = np.arange(5.0)
    X, Y = np.meshgrid(x, x, indexing="ij")
    g = ImageData((5, 5, 1), point_data={"f": (X + 2 * Y)[:, :, None]})
    r = probe(g, PointCloud([[1.5, 2.25, 0], [1.5, 2.25, 0.5], [4, 4, 0]]))
    assert np.allclose(r.point_data["f"][[0, 2]], [6.0, 12.0]) and np.isnan(r.point_data["f"][1])
    assert r.point_data["valid"].tolist() == [1, 0, 1]


# ----------------------------------------------------------------------------- selection


@pytest.mark.parametrize("call, msg", [
    (lambda img: select_points(img, None, ">=", float("nan")), "value is NaN"),
    (lambda img: select_points(img, None, ">=", "a"), "value must be a number, got 'a'"),
    (lambda img: select_points(img, None, "approx", 0.5, tol=float("nan")), "tol is NaN"),
    (lambda img: select_cells(img, None, float("nan"), None), "select_cells: lo is NaN"),
    (lambda img: select_cells(img, None, None, "x"), "hi must be a number"),
    (lambda img: select_cells(img, None, 0.5, None, time_index=2), "no time axis"),
    (lambda img: select_by_gradient(img, None, float("nan")), "min_magnitude is NaN"),
])
def test_selection_bad_thresholds(call, msg):
    with pytest.raises(ValueError, match=msg):
        call(_ball())


def test_selection_nan_values_are_never_selected():
    # 2x2x2 cells of values: one NaN corner; 'all' and 'center' drop the cell, 'any' keeps it via others
    v = np.arange(8, dtype=np.float64).reshape(2, 2, 2, order="F")
    v[0, 0, 0] = np.nan
    img = ImageData((2, 2, 2), point_data={"v": v})
    assert select_cells(img, None, 0, None, "all").n_cells == 0
    assert select_cells(img, None, 0, None, "center").n_cells == 0
    assert select_cells(img, None, 0, None, "any").n_cells == 1
    assert select_points(img, None, ">=", 0).n_points == 7
    assert select_points(img, None, "<=", 100).n_points == 7


def test_components_bad_seed_and_min_size():
    sel = select_cells(_ball(), None, 0.9, None)
    with pytest.raises(ValueError, match=r"seed_point must be 3 finite numbers"):
        connected_components(sel, mode="seed", seed_point=(np.nan, 0, 0))
    with pytest.raises(ValueError, match=r"seed_point must be 3 finite numbers"):
        connected_components(sel, mode="seed", seed_point=(0, 0))
    for bad in (1.5, "a", 0, True):
        with pytest.raises(ValueError, match="integer min_size >= 1"):
            connected_components(sel, mode="min_size", min_size=bad)


def test_components_of_an_empty_selection_are_empty():
    empty = select_cells(_ball(), None, 100, None)
    assert empty.n_cells == 0
    for mode, kw in (("all", {}), ("largest", {}), ("min_size", {"min_size": 2})):
        assert connected_components(empty, mode=mode, **kw).n_cells == 0
    with pytest.raises(DatasetError, match="no cells to seed from"):
        connected_components(empty, mode="seed", seed_point=(0, 0, 0))


# ----------------------------------------------------------------------------- sampling and splats


@pytest.mark.parametrize("seed", ["a", -1, 1.5, True])
def test_sample_bad_seed(seed):
    with pytest.raises(DatasetError, match="seed: expected an integer >= 0"):
        sampling.sample_surface(TRI, 5, seed=seed)


def test_splat_parameters_checked():
    p = np.random.default_rng(0).random((6, 3))
    with pytest.raises(ValueError, match="scale must be a number > 0, got 'a'"):
        splats.knn_radii(p, scale="a")
    with pytest.raises(ValueError, match="k must be an integer >= 1, got True"):
        splats.knn_radii(p, k=True)
    with pytest.raises(ValueError, match="k must be an integer >= 1, got 0"):
        splats.pca_normals(p, k=0)
    with pytest.raises(ValueError, match="viewpoint must be 3 finite numbers"):
        splats.pca_normals(p, viewpoint=(0, 0))
    with pytest.raises(ValueError, match="viewpoint must be 3 finite numbers"):
        splats.pca_normals(p, viewpoint=(np.nan, 0, 0))
    with pytest.raises(ValueError, match="factor must be a finite number > 0"):
        splats.mesh_vertex_radii(TRI, -1)


def test_tiny_clouds_get_finite_radii_and_normals():
    assert splats.knn_radii(np.zeros((1, 3))).tolist() == [1.0]
    assert np.allclose(splats.knn_radii(np.array([[0, 0, 0], [2.0, 0, 0]]), k=8), [2.0, 2.0])
    # all points identical: no zero-size splat, and unit normals
    assert (splats.knn_radii(np.zeros((5, 3))) > 0).all()
    n = splats.pca_normals(np.zeros((5, 3)))
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    # points on the plane z = 0: normals along ±z
    q = np.c_[np.random.default_rng(1).random((30, 2)), np.zeros(30)]
    assert np.allclose(np.abs(splats.pca_normals(q)[:, 2]), 1.0, atol=1e-5)


# ----------------------------------------------------------------------------- writers keep what they are given


def test_point_formats_refuse_grids_and_cells(tmp_path):
    img = _ball()
    lines = UnstructuredGrid.from_cells(np.eye(3), {"line": [[0, 1], [1, 2]]})
    for ext in (".ply", ".obj", ".off", ".xyz"):
        with pytest.raises(DatasetError, match="would lose its grid"):
            io.write(tmp_path / f"g{ext}", img)
        with pytest.raises(DatasetError, match=r"cannot store the cells of this UnstructuredGrid \(2 line\)"):
            io.write(tmp_path / f"l{ext}", lines)
        assert not (tmp_path / f"g{ext}").exists() and not (tmp_path / f"l{ext}").exists()


def test_unstructured_triangles_written_as_a_mesh(tmp_path):
    ug = UnstructuredGrid.from_cells([[0, 0, 0], [1, 0, 0], [0, 1, 0]], {"triangle": [[0, 1, 2]]},
                                     cell_data={"c": np.array([7])})
    back = io.read(io.write(tmp_path / "t.ply", ug))
    assert isinstance(back, TriangleMesh) and back.faces.tolist() == [[0, 1, 2]]
    assert back.cell_data["c"].tolist() == [7]


def test_empty_datasets_round_trip_or_are_refused(tmp_path):
    pc0 = PointCloud(np.zeros((0, 3)))
    m0 = TriangleMesh(np.zeros((0, 3)), np.zeros((0, 3), int))
    assert io.read(io.write(tmp_path / "p.ply", pc0)).n_points == 0
    back = io.read(io.write(tmp_path / "m.ply", m0))
    assert isinstance(back, TriangleMesh) and back.n_points == 0 and back.n_faces == 0
    assert io.read(io.write(tmp_path / "p.off", pc0)).n_points == 0
    for ext in (".obj", ".xyz"):
        with pytest.raises(DatasetError, match="the dataset is empty"):
            io.write(tmp_path / f"e{ext}", pc0)


def test_write_errors_name_the_target(tmp_path):
    with pytest.raises(DatasetError, match="folder .* does not exist"):
        io.write(tmp_path / "nope" / "a.ply", TRI)
    with pytest.raises(DatasetError, match="no file extension"):
        io.write(tmp_path / "noext", TRI)
    with pytest.raises(DatasetError, match="is a directory"):
        io.read(tmp_path)


def test_probe_valid_name_must_not_hide_a_source_attribute():
    from splatview.algorithms.core.datasets import ImageData
    from splatview.algorithms.extract.probe import probe
    src = ImageData((3, 3, 3), point_data={"valid": np.ones(27)})
    tgt = ImageData((2, 2, 2), spacing=(0.5, 0.5, 0.5))
    with pytest.raises(ValueError, match="already has an attribute 'valid'"):
        probe(src, tgt)
    out = probe(src, tgt, valid_name="inside")
    assert np.all(out.point_data["valid"] == 1) and np.all(out.point_data["inside"] == 1)


def test_normals_and_radii_match_the_separate_estimates():
    """The fused estimate (one KD-tree query) gives the same normals and radii as pca_normals and
    knn_radii run separately."""
    from splatview.assets.surfaces import torus_cloud
    p = torus_cloud(5000, seed=4).points
    n1, r1 = splats.normals_and_radii(p, 10, 8)
    n2, r2 = splats.pca_normals(p, k=10), splats.knn_radii(p, k=8)
    assert np.allclose(r1, r2)
    assert np.allclose(np.abs(np.einsum("ij,ij->i", n1, n2)), 1.0, atol=1e-5)
    assert (np.einsum("ij,ij->i", n1, n2) > 0).mean() > 0.999          # same orientation rule

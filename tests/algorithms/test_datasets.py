"""The data model validates on construction and names the array and the fault."""
import subprocess
import sys

import numpy as np
import pytest

from splatview.algorithms.core.datasets import (
    DatasetError,
    ImageData,
    PointCloud,
    RectilinearGrid,
    StructuredGrid,
    TriangleMesh,
    UnstructuredGrid,
    describe,
)


def test_pointcloud_shapes_and_dtypes():
    pc = PointCloud(np.zeros((5, 3), np.float64), normals=np.ones((5, 3)), radii=np.ones(5), colors=np.zeros((5, 4)))
    assert pc.points.dtype == np.float32 and pc.n_points == 5
    with pytest.raises(DatasetError, match=r"PointCloud.points: expected shape \(N, 3\), got \(5, 2\)"):
        PointCloud(np.zeros((5, 2)))
    with pytest.raises(DatasetError, match=r"PointCloud.normals: expected shape \(5, 3\)"):
        PointCloud(np.zeros((5, 3)), normals=np.zeros((4, 3)))
    with pytest.raises(DatasetError, match="non-finite value.*row 2"):
        PointCloud([[0, 0, 0], [1, 1, 1], [np.nan, 0, 0]])
    with pytest.raises(DatasetError, match="radii must be >= 0"):
        PointCloud(np.zeros((2, 3)), radii=[1, -1])
    with pytest.raises(DatasetError, match=r"colors: integer colors must lie in \[0, 255\]"):
        PointCloud(np.zeros((1, 3)), colors=[[300, 0, 0]])
    with pytest.raises(DatasetError, match=r"point_data\['t'\]: expected shape \(2,\)"):
        PointCloud(np.zeros((2, 3)), point_data={"t": np.zeros(3)})
    with pytest.raises(DatasetError, match="numeric array"):
        PointCloud(np.zeros((2, 3)), point_data={"t": np.array(["a", "b"])})


def test_mesh_index_validation():
    v = np.eye(3)
    m = TriangleMesh(v, [[0, 1, 2]], cell_data={"id": [7]})
    assert m.faces.dtype == np.int32 and m.n_faces == 1
    assert np.isclose(m.face_areas()[0], np.sqrt(3) / 2)
    with pytest.raises(DatasetError, match=r"faces: index 3 at row 1 is out of range \[0, 3\)"):
        TriangleMesh(v, [[0, 1, 2], [0, 1, 3]])
    with pytest.raises(DatasetError, match="faces: index -1"):
        TriangleMesh(v, [[0, 1, -1]])
    with pytest.raises(DatasetError, match="non-integer"):
        TriangleMesh(v, [[0, 1, 1.5]])
    with pytest.raises(DatasetError, match=r"cell_data\['id'\]: expected shape \(1,\)"):
        TriangleMesh(v, [[0, 1, 2]], cell_data={"id": [1, 2]})


def test_mesh_vertex_normals_area_weighted():
    # a unit square in z=0 made of two triangles: every normal is +z
    m = TriangleMesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]])
    assert np.allclose(m.vertex_normals(), [0, 0, 1])


def test_imagedata_layout_and_time_axis():
    nx, ny, nz = 4, 3, 2
    flat = np.arange(nx * ny * nz, dtype=np.float32)       # file order: x fastest
    im = ImageData((nx, ny, nz), origin=(1, 2, 3), spacing=(0.5, 1, 2), point_data={"f": flat})
    a = im.point_data["f"]
    assert a.shape == (nx, ny, nz) and a[1, 0, 0] == 1 and a[0, 1, 0] == nx and a[0, 0, 1] == nx * ny
    assert np.array_equal(im.flat(a), flat)
    assert np.allclose(im.bounds, [[1, 2, 3], [2.5, 4, 5]])
    assert im.n_cells == 3 * 2 * 1
    assert np.allclose(im.points[5], [1 + 0.5 * 1, 2 + 1, 3])       # index 5 = (1, 1, 0)
    t = ImageData((2, 2, 2), point_data={"f": np.zeros((2, 2, 2, 5))}, times=np.arange(5))
    assert t.n_times == 5 and describe(t)["dims"] == [2, 2, 2, 5]
    with pytest.raises(DatasetError, match="spacing: must be > 0"):
        ImageData((2, 2, 2), spacing=(1, 0, 1))
    with pytest.raises(DatasetError, match="dims must be 3 integers >= 1"):
        ImageData((2, 0, 2))
    with pytest.raises(DatasetError, match=r"point_data\['f'\]: expected shape \(2, 2, 2\)"):
        ImageData((2, 2, 2), point_data={"f": np.zeros(7)})


def test_rectilinear_and_structured():
    g = RectilinearGrid([0, 1, 3], [0, 2], [5])
    assert g.dims == (3, 2, 1) and np.allclose(g.bounds, [[0, 0, 5], [3, 2, 5]])
    with pytest.raises(DatasetError, match="strictly increasing"):
        RectilinearGrid([0, 0], [0], [0])
    s = StructuredGrid(np.zeros((2, 3, 4, 3)))
    assert s.n_points == 24
    with pytest.raises(DatasetError, match=r"expected shape \(nx, ny, nz, 3\)"):
        StructuredGrid(np.zeros((2, 3, 3)))


def test_unstructured_grid_cells():
    pts = np.random.default_rng(0).random((9, 3))
    ug = UnstructuredGrid.from_cells(pts, {"tetra": [[0, 1, 2, 3]], "hexahedron": [list(range(8))],
                                           "line": [[0, 8]], "vertex": [[4]], "triangle": [[0, 1, 2]],
                                           "quad": [[0, 1, 2, 3]]})
    assert ug.n_cells == 6
    ids, conn = ug.cells_of_type(12)
    assert conn.shape == (1, 8)
    with pytest.raises(DatasetError, match="connectivity: index 9"):
        UnstructuredGrid.from_cells(pts, {"tetra": [[0, 1, 2, 9]]})
    with pytest.raises(DatasetError, match="unknown cell type 'pyramid'"):
        UnstructuredGrid.from_cells(pts, {"pyramid": [[0, 1, 2, 3, 4]]})
    with pytest.raises(DatasetError, match="has 3 points, expected 4"):
        UnstructuredGrid(pts, [10], [0, 1, 2], [0, 3])
    with pytest.raises(DatasetError, match="unsupported VTK cell types"):
        UnstructuredGrid(pts, [42], [0], [0, 1])


def test_describe_reports_counts_and_ranges():
    pc = PointCloud(np.arange(12, dtype=float).reshape(4, 3), point_data={"s": [1.0, 2, 3, np.nan]})
    d = describe(pc)
    assert d["type"] == "PointCloud" and d["points"] == 4
    assert d["bounds"] == [[0, 1, 2], [9, 10, 11]]
    (s,) = [a for a in d["attributes"] if a["name"] == "s"]
    assert s["range"] == [1.0, 3.0]


def test_algorithms_never_imports_gl():
    code = ("import sys, pkgutil, importlib, splatview.algorithms as A\n"
            "for m in pkgutil.walk_packages(A.__path__, 'splatview.algorithms.'):\n"
            "    importlib.import_module(m.name)\n"
            "bad = [m for m in ('moderngl', 'glfw', 'imgui_bundle', 'splatview.app') if m in sys.modules]\n"
            "print(','.join(bad))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "", f"algorithms imported {out.stdout.strip()}"


# ----------------------------------------------------------------------------- read-only arrays, cached derived data

def _every_dataset():
    rng = np.random.default_rng(7)
    pts = rng.normal(size=(50, 3)) * [1, 2, 3] + [5, -1, 0]
    yield PointCloud(pts, normals=rng.normal(size=(50, 3)), radii=rng.random(50), colors=rng.random((50, 3)),
                     point_data={"s": rng.random(50)})
    yield TriangleMesh(pts, rng.integers(0, 50, (20, 3)), point_data={"s": rng.random(50)},
                       cell_data={"c": rng.random(20)})
    yield ImageData((4, 3, 2), origin=(1, 2, 3), spacing=(0.5, 1, 2), point_data={"f": rng.random((4, 3, 2, 5))},
                    times=np.arange(5.0))
    yield RectilinearGrid([0, 1, 3], [-2, 2], [5, 6, 9], cell_data={"c": rng.random((2, 1, 2))})
    yield StructuredGrid(rng.random((3, 2, 4, 3)) * 10 - 4, point_data={"f": rng.random((3, 2, 4))})
    yield UnstructuredGrid.from_cells(pts, {"tetra": [[0, 1, 2, 3], [4, 5, 6, 7]], "line": [[8, 9]]},
                                      point_data={"s": rng.random(50)}, cell_data={"c": [1.0, 2.0, 3.0]})


def _stored_arrays(ds):
    for key, val in vars(ds).items():
        if key.startswith("_"):
            continue
        if isinstance(val, np.ndarray):
            yield key, val
        elif isinstance(val, dict):
            yield from ((f"{key}[{k!r}]", a) for k, a in val.items())
        elif isinstance(val, list):
            yield from ((f"{key}[{i}]", a) for i, a in enumerate(val) if isinstance(a, np.ndarray))


@pytest.mark.parametrize("ds", list(_every_dataset()), ids=lambda d: type(d).__name__)
def test_every_stored_array_is_read_only(ds):
    arrays = dict(_stored_arrays(ds))
    assert len(arrays) >= 2
    for name, a in arrays.items():
        assert not a.flags.writeable, name
    name, a = next(iter(arrays.items()))
    with pytest.raises(ValueError, match="read-only"):
        a[...] = 0
    with pytest.raises(ValueError, match="read-only"):
        ds.bounds[0, 0] = 1


@pytest.mark.parametrize("ds", list(_every_dataset()), ids=lambda d: type(d).__name__)
def test_bounds_match_the_points_and_are_computed_once(ds):
    p = np.asarray(ds.points, np.float64)
    want = np.stack([p.min(axis=0), p.max(axis=0)])
    b = ds.bounds
    assert b.shape == (2, 3) and b.dtype == np.float64
    assert np.allclose(b, want, rtol=1e-6, atol=1e-6)
    assert ds.bounds is b


def test_structured_grid_bounds_equal_those_of_its_float32_points():
    gp = np.random.default_rng(3).random((5, 4, 3, 3)) * 1e3
    g = StructuredGrid(gp)
    p = gp.reshape(-1, 3).astype(np.float32).astype(np.float64)
    assert np.array_equal(g.bounds, [p.min(axis=0), p.max(axis=0)])


def test_bounds_with_radii_cover_the_spheres():
    rng = np.random.default_rng(1)
    p, r = rng.random((30, 3)), rng.random(30)
    pc = PointCloud(p, radii=r)
    p32, r32 = p.astype(np.float32).astype(np.float64), r.astype(np.float32).astype(np.float64)[:, None]
    assert np.allclose(pc.bounds_with_radii, [(p32 - r32).min(axis=0), (p32 + r32).max(axis=0)])
    assert pc.bounds_with_radii is pc.bounds_with_radii
    assert np.all(pc.bounds_with_radii[0] < pc.bounds[0]) and np.all(pc.bounds_with_radii[1] > pc.bounds[1])
    no_radii = PointCloud(p)
    assert np.array_equal(no_radii.bounds_with_radii, no_radii.bounds)


def test_a_dataset_keeps_a_read_only_view_without_copying_and_leaves_the_callers_array_writable():
    pts = np.random.default_rng(0).random((1000, 3)).astype(np.float32)
    s = np.arange(1000.0)
    flat = np.arange(24.0)
    pc = PointCloud(pts, point_data={"s": s})
    im = ImageData((4, 3, 2), point_data={"f": flat})
    assert np.shares_memory(pc.points, pts) and np.shares_memory(pc.point_data["s"], s)
    assert np.shares_memory(im.point_data["f"], flat)
    assert pts.flags.writeable and s.flags.writeable and flat.flags.writeable
    assert not pc.points.flags.writeable and not im.point_data["f"].flags.writeable
    # converted arrays (float64 points -> float32) are the dataset's own copies, read-only as well
    pc64 = PointCloud(pts.astype(np.float64))
    assert not pc64.points.flags.writeable


def test_value_range_matches_numpy_on_the_raw_arrays():
    rng = np.random.default_rng(5)
    s, v, c = rng.normal(size=40), rng.normal(size=(40, 3)), rng.integers(-5, 9, 12)
    m = TriangleMesh(rng.random((40, 3)), rng.integers(0, 40, (12, 3)), point_data={"s": s, "v": v},
                     cell_data={"c": c})
    assert m.value_range("s") == (s.min(), s.max())
    mag = np.linalg.norm(v, axis=1)
    assert np.allclose(m.value_range("v"), (mag.min(), mag.max()))
    assert m.value_range("v", component=2) == (v[:, 2].min(), v[:, 2].max())
    assert m.value_range("c") == (float(c.min()), float(c.max()))
    assert m.value_range("s") is m.value_range("s")           # cached


def test_value_range_of_a_time_dependent_grid_per_step_and_over_all_steps():
    rng = np.random.default_rng(2)
    f = rng.random((3, 4, 2, 6)) + np.arange(6)                  # step t lies in [t, t + 1)
    w = rng.normal(size=(3, 4, 2, 6, 3))
    g = ImageData((3, 4, 2), point_data={"f": f, "w": w}, times=np.linspace(0, 1, 6))
    assert g.value_range("f") == (f.min(), f.max())
    for t in (0, 3, 5):
        assert g.value_range("f", time_step=t) == (f[:, :, :, t].min(), f[:, :, :, t].max())
        mag = np.linalg.norm(w[:, :, :, t], axis=-1)
        assert np.allclose(g.value_range("w", time_step=t), (mag.min(), mag.max()))
        assert g.value_range("w", 1, t) == (w[:, :, :, t, 1].min(), w[:, :, :, t, 1].max())
    assert 0 <= g.value_range("f", time_step=0)[0] and g.value_range("f", time_step=5)[1] < 6


def test_value_range_ignores_nan_and_inf():
    s = np.array([np.nan, 2.0, -np.inf, 7.0, np.inf, 3.0])
    pc = PointCloud(np.zeros((6, 3)), point_data={"s": s, "v": [[1, 0, 0], [np.nan, 0, 0], [0, 3, 4],
                                                                 [0, 0, 0], [2, 0, 0], [0, 0, np.inf]]})
    assert pc.value_range("s") == (2.0, 7.0)
    assert pc.value_range("v") == (0.0, 5.0)


def test_value_range_without_a_finite_value_is_none():
    pc = PointCloud(np.zeros((3, 3)), point_data={"s": [np.nan, np.inf, np.nan]})
    assert pc.value_range("s") is None
    empty = PointCloud(np.zeros((0, 3)), point_data={"s": np.zeros(0)})
    assert empty.value_range("s") is None
    assert np.array_equal(empty.bounds, np.zeros((2, 3)))


def test_value_range_refuses_what_does_not_exist():
    pc = PointCloud(np.zeros((3, 3)), point_data={"v": np.ones((3, 2))})
    with pytest.raises(DatasetError, match="no attribute 'w'"):
        pc.value_range("w")
    with pytest.raises(DatasetError, match=r"component 2 out of range \[0, 2\)"):
        pc.value_range("v", component=2)
    with pytest.raises(DatasetError, match="no time axis"):
        pc.value_range("v", time_step=0)
    g = ImageData((2, 2, 2), point_data={"f": np.zeros((2, 2, 2, 3))}, times=[0, 1, 2])
    with pytest.raises(DatasetError, match=r"time_step 3 out of range \[0, 3\)"):
        g.value_range("f", time_step=3)


def test_replace_and_subset_start_with_fresh_caches():
    rng = np.random.default_rng(4)
    p, s = rng.random((20, 3)), rng.random(20)
    pc = PointCloud(p, point_data={"s": s})
    b, r = pc.bounds, pc.value_range("s")
    moved = pc.replace(points=p + 10, point_data={"s": s * 2})
    assert np.allclose(moved.bounds, b + 10) and np.allclose(moved.value_range("s"), (2 * r[0], 2 * r[1]))
    idx = np.array([0, 3, 5])
    sub = pc.subset(idx)
    q = p[idx].astype(np.float32)
    assert np.allclose(sub.bounds, [q.min(axis=0), q.max(axis=0)])
    assert sub.value_range("s") == (s[idx].min(), s[idx].max())
    assert np.allclose(pc.bounds, b) and pc.value_range("s") == r              # the original is unchanged
    im = ImageData((2, 2, 2), point_data={"f": np.arange(8.0)})
    im2 = im.replace(spacing=(2, 2, 2), point_data={"f": -np.arange(8.0)})
    assert np.allclose(im.bounds[1], 1) and np.allclose(im2.bounds[1], 2)
    assert im.value_range("f") == (0.0, 7.0) and im2.value_range("f") == (-7.0, 0.0)


def test_a_replaced_attribute_array_is_ranged_again():
    pc = PointCloud(np.zeros((3, 3)), point_data={"s": [1.0, 2, 3]})
    assert pc.value_range("s") == (1.0, 3.0)
    pc.point_data["s"] = np.array([-1.0, 0, 1])
    assert pc.value_range("s") == (-1.0, 1.0)

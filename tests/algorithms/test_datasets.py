"""The data model validates on construction and names the array and the fault."""
import subprocess
import sys

import numpy as np
import pytest

from splatview.algorithms.core.datasets import (DatasetError, ImageData, PointCloud, RectilinearGrid, StructuredGrid, TriangleMesh,
                                 UnstructuredGrid, describe)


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

"""Review regressions of contouring, probing and grid surfaces: orientation on mirrored curvilinear
grids, degenerate contours (iso equal to data values, phi zero at grid points), wide integer data,
tiny length scales, attribute name clashes, slice winding."""
import numpy as np
import pytest

from algorithms.contour import isosurface
from algorithms.cutting import cut, grid_surface, slice_axes
from algorithms.datasets import ImageData, PointCloud, StructuredGrid
from algorithms.implicit import Plane
from algorithms.probe import probe


def _grid(mirror=None):
    ax = np.linspace(-1, 1, 9)
    X = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), -1)
    if mirror is not None:
        X = np.flip(X, axis=mirror).copy()
    return StructuredGrid(X, {"r": np.linalg.norm(X, axis=-1)})


@pytest.mark.parametrize("mirror", [None, 0, 1, 2])
def test_normals_point_to_increasing_values_on_mirrored_grids(mirror):
    sg = _grid(mirror)
    m = isosurface(sg, "r", 0.6)
    c = m.vertices[m.faces].mean(axis=1)
    assert (np.einsum("ij,ij->i", m.face_normals(), c) > 0).all()      # outward: r grows outward
    pc = cut(sg, Plane(1, 2, 3, 0.1))
    assert (pc.face_normals() @ np.array([1.0, 2, 3]) > 0).all()


def test_plane_through_grid_points_leaves_no_degenerate_triangles():
    m = cut(ImageData((7, 7, 7)), Plane(0.3, -0.7, 0.5, 0.1))
    assert m.n_faces > 50 and (m.face_areas() > 1e-12).all()
    m = cut(_grid(), Plane(1, 1, 1, 0))        # passes exactly through grid points
    assert (m.face_areas() > 1e-12).all()
    assert (m.face_normals() @ np.ones(3) > 0).all()


def test_iso_equal_to_data_has_no_coincident_faces():
    """A contour running along a shared cell face is emitted by both cells with opposite orientation;
    the pair is dropped instead of leaving a zero-width fin."""
    f = np.array([[[1, 2], [2, 1]], [[1, 1], [2, 1]], [[1, 2], [1, 2]]], float)
    m = isosurface(ImageData(f.shape, point_data={"f": f}), "f", 1.0)
    keys = np.sort(m.faces, axis=1)
    assert len(np.unique(keys, axis=0)) == len(keys)
    rng = np.random.default_rng(0)
    v = rng.integers(0, 3, (12, 12, 12)).astype(float)
    m = isosurface(ImageData(v.shape, point_data={"f": v}), "f", 1.0)
    keys = np.sort(m.faces, axis=1)
    assert len(np.unique(keys, axis=0)) == len(keys)
    assert (m.face_areas() > 0).all()


def test_wide_integers_are_contoured_exactly():
    f = np.full((4, 4, 4), 2 ** 24, np.int64)
    f[1:3, 1:3, 1:3] = 2 ** 24 + 1                   # not representable apart in float32
    m = isosurface(ImageData((4, 4, 4), point_data={"f": f}), "f", 2 ** 24 + 0.5)
    ref = isosurface(ImageData((4, 4, 4), point_data={"f": (f - 2 ** 24).astype(np.float64)}), "f", 0.5)
    assert m.n_faces == ref.n_faces > 0


@pytest.mark.parametrize("scale", [1.0, 1e-9, 1e-12])
def test_probe_of_tiny_grids(scale):
    ax = np.arange(4.0)
    X = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), -1) * scale
    src = StructuredGrid(X, {"f": X[..., 0] / scale})
    out = probe(src, PointCloud(np.array([[1.5, 1.5, 1.5], [0.2, 2.9, 1.0]]) * scale))
    assert out.point_data["valid"].tolist() == [1, 1]
    assert np.allclose(out.point_data["f"], [1.5, 0.2], atol=1e-6)


def test_probe_refuses_a_cell_attribute_named_like_the_mask():
    s = ImageData((5, 5, 5)).replace(cell_data={"valid": np.full((4, 4, 4), 7.0)})
    with pytest.raises(ValueError, match="already has an attribute 'valid'"):
        probe(s, PointCloud([[1.5, 1.5, 1.5]]))


@pytest.mark.parametrize("axis, normal", [("x", (1, 0, 0)), ("y", (0, 1, 0)), ("z", (0, 0, 1))])
def test_slice_surfaces_face_the_positive_axis(axis, normal):
    g = ImageData((4, 5, 6))
    n = grid_surface(slice_axes(g, {axis: 2})).face_normals()
    assert np.allclose(n, normal)

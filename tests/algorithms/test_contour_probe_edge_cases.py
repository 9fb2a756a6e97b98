"""Edge cases of contouring, probing and grid surfaces: orientation on mirrored curvilinear
grids, degenerate contours (iso equal to data values, phi zero at grid points), wide integer data,
tiny length scales, attribute name clashes, slice winding."""
import numpy as np
import pytest

from splatview.algorithms.core.datasets import ImageData, PointCloud, StructuredGrid
from splatview.algorithms.extract.contour import isosurface
from splatview.algorithms.extract.cutting import cut, grid_surface, slice_axes
from splatview.algorithms.extract.implicit import Plane
from splatview.algorithms.extract.probe import probe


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
    c = m.points[m.faces].mean(axis=1)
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


def _hex_ball(renumber: bool, n=9):
    """Hexes of an n³-point grid over [-1, 1]³ with f = |x|; optionally each hex's numbering turned by
    180 degrees about z or x at random (still valid, positively oriented VTK hexahedra)."""
    from splatview.algorithms.core.datasets import UnstructuredGrid
    ax = np.linspace(-1, 1, n)
    P = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), -1).reshape(-1, 3, order="F")
    I = lambda i, j, k: i + n * (j + n * k)
    hexes = []
    rng = np.random.default_rng(3)
    for k in range(n - 1):
        for j in range(n - 1):
            for i in range(n - 1):
                h = [I(i, j, k), I(i + 1, j, k), I(i + 1, j + 1, k), I(i, j + 1, k),
                     I(i, j, k + 1), I(i + 1, j, k + 1), I(i + 1, j + 1, k + 1), I(i, j + 1, k + 1)]
                r = rng.integers(0, 3) if renumber else 0
                if r == 1:                      # 180 degrees about z
                    h = h[2:4] + h[:2] + h[6:8] + h[4:6]
                elif r == 2:                    # 180 degrees about x: bottom/top and front/back swap
                    h = [h[7], h[6], h[5], h[4], h[3], h[2], h[1], h[0]]
                hexes.append(h)
    return UnstructuredGrid.from_cells(P, {"hexahedron": np.array(hexes)}, {"f": np.linalg.norm(P, axis=1)})


@pytest.mark.parametrize("renumber", [False, True])
def test_hex_contours_are_closed_whatever_the_numbering(renumber):
    """Hexes numbered independently cut shared faces along different diagonals under the 0-6 split;
    the contour must still be closed and manifold, oriented outward, with the right area."""
    from splatview.algorithms.core.tets import hex_split_conforms
    ug = _hex_ball(renumber)
    _, hexes = ug.cells_of_type(12)
    assert hex_split_conforms(np.asarray(hexes, np.int64)) is (not renumber)
    m = isosurface(ug, "f", 0.7)
    e = np.sort(np.concatenate([m.faces[:, [0, 1]], m.faces[:, [1, 2]], m.faces[:, [2, 0]]]), axis=1)
    _, cnt = np.unique(e, axis=0, return_counts=True)
    assert np.all(cnt == 2)                                   # closed 2-manifold: no cracks
    V, E, F = m.n_points, len(cnt), m.n_faces
    assert V - E + F == 2
    c = m.points[m.faces].mean(axis=1)
    assert (np.einsum("ij,ij->i", m.face_normals(), c) > 0).all()
    assert abs(m.face_areas().sum() / (4 * np.pi * 0.49) - 1) < 0.05      # h = 0.25 at R = 0.7: ~3.4% low


def test_probe_of_renumbered_hexes_is_exact_for_linear_fields():
    """A linear field is reproduced by any conforming tet split: probing hexes whose numbering was turned
    (the 24-tet split is used then) still gives exact values everywhere inside."""
    ug = _hex_ball(True)
    P = ug.points
    from splatview.algorithms.extract.probe import with_attributes
    ug = with_attributes(ug, point_data={"g": 2 * P[:, 0] - P[:, 1] + 0.5 * P[:, 2]})
    q = np.random.default_rng(1).uniform(-0.95, 0.95, (500, 3))
    out = probe(ug, PointCloud(q))
    assert out.point_data["valid"].all()
    assert np.allclose(out.point_data["g"], 2 * q[:, 0] - q[:, 1] + 0.5 * q[:, 2], atol=1e-5)


def test_probe_of_renumbered_hexes_is_continuous_across_faces():
    """f = x*y*z is not linear, so how a shared face is split into triangles shows: just left and right
    of interior faces x, y or z = const the probed values agree (the 0-6 split of turned hexes differed by up
    to ~h^2/4 there)."""
    from splatview.algorithms.extract.probe import with_attributes
    ug = _hex_ball(True)
    P = ug.points
    ug = with_attributes(ug, point_data={"g": P[:, 0] * P[:, 1] * P[:, 2]})
    rng = np.random.default_rng(2)
    for axis in range(3):
        q = rng.uniform(-0.95, 0.95, (400, 3))
        q[:, axis] = rng.choice(np.linspace(-1, 1, 9)[1:-1], 400)
        d = np.zeros(3)
        d[axis] = 1e-4              # PointCloud positions are float32: a visible step, |grad f| * 2e-4 < 2e-4
        left = probe(ug, PointCloud(q - d)).point_data["g"]
        right = probe(ug, PointCloud(q + d)).point_data["g"]
        assert np.abs(left - right).max() < 1e-3, axis


def test_c_ordered_grids_contour_like_fortran_ordered_ones():
    """A C-ordered array (numpy's default) is contoured through its transpose: the same edge crossings, a
    closed surface of the same area, the same interpolated attributes (scalar and vector), outward orientation."""
    n = 20
    ax = np.linspace(-1, 1, n)
    X = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), -1)
    r = np.linalg.norm(X, axis=-1).astype(np.float32)
    vec = np.ascontiguousarray(X.astype(np.float32))
    out = {}
    for order in ("C", "F"):
        arr = np.ascontiguousarray(r) if order == "C" else np.asfortranarray(r)
        v = vec if order == "C" else np.asfortranarray(vec)
        im = ImageData((n, n, n), (-1, -1, -1), (2 / (n - 1),) * 3, point_data={"r": arr, "x": v})
        out[order] = isosurface(im, "r", 0.6)
    a, b = out["C"], out["F"]
    assert a.n_faces == b.n_faces and a.n_points == b.n_points
    def verts(m):       # the same edge crossings (the in-cell fans may differ: the axes are swapped)
        g = np.round(m.points.astype(np.float64), 5)
        return g[np.lexsort(g.T[::-1])]
    assert np.allclose(verts(a), verts(b), atol=1e-5)
    e = np.sort(np.concatenate([a.faces[:, [0, 1]], a.faces[:, [1, 2]], a.faces[:, [2, 0]]]), axis=1)
    assert np.all(np.unique(e, axis=0, return_counts=True)[1] == 2)       # closed
    c = a.points[a.faces].mean(axis=1)
    assert (np.einsum("ij,ij->i", a.face_normals(), c) > 0).all()
    assert abs(a.face_areas().sum() / b.face_areas().sum() - 1) < 1e-3
    assert np.allclose(a.point_data["x"], a.points, atol=1e-5)      # the vector field is the position


@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_slices_contour_into_lines(axis):
    """A slice (a 2-D grid) contours into line cells: a circle of the right length and radius, each
    segment inside the grid cell its source_cell names."""
    n = 41
    ax = np.linspace(-1, 1, n)
    X = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), -1)
    im = ImageData((n, n, n), (-1, -1, -1), (2 / (n - 1),) * 3,
                   point_data={"r": np.asfortranarray(np.linalg.norm(X, axis=-1).astype(np.float32))})
    s = slice_axes(im, {axis: 20})                       # through the centre
    c = isosurface(s, "r", 0.5)
    seg = c.connectivity.reshape(-1, 2)
    length = np.linalg.norm(c.points[seg[:, 0]] - c.points[seg[:, 1]], axis=1).sum()
    assert abs(length / (np.pi) - 1) < 2e-3
    assert np.abs(np.linalg.norm(c.points, axis=1) - 0.5).max() < 2e-3
    mid = (c.points[seg[:, 0]] + c.points[seg[:, 1]]) / 2
    cell_dims = tuple(max(d - 1, 1) for d in s.dims)
    cc = np.stack(np.unravel_index(c.cell_data["source_cell"], cell_dims, order="F"), 1)
    lo = np.asarray(s.origin) + cc * np.asarray(s.spacing)
    inplane = [i for i in range(3) if s.dims[i] > 1]
    assert np.all((mid >= lo - 1e-6)[:, inplane] & (mid <= lo + np.asarray(s.spacing) + 1e-6)[:, inplane])
    pc = cut(s, Plane(0, 0, 1, -0.3) if axis != "z" else Plane(1, 0, 0, -0.3))
    assert pc.n_cells == 40

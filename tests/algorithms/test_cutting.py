"""Bricks, slices, implicit cuts and probing against analytic truth."""
import numpy as np
import pytest

from splatview.algorithms.core.datasets import (
    ImageData,
    PointCloud,
    RectilinearGrid,
    StructuredGrid,
    TriangleMesh,
    UnstructuredGrid,
)
from splatview.algorithms.core.tets import HEX_TETS
from splatview.algorithms.extract.cutting import (
    brick_outline,
    cut,
    extract_brick,
    grid_surface,
    outer_faces,
    point_to_cell,
    slice_axes,
    slice_axis,
)
from splatview.algorithms.extract.implicit import Box, Cylinder, Plane, Quadric, Sphere
from splatview.algorithms.extract.probe import probe


def _index_image(dims=(7, 6, 5), origin=(1.0, 2.0, 3.0), spacing=(0.5, 1.0, 2.0), times=None):
    i, j, k = np.meshgrid(*[np.arange(d) for d in dims], indexing="ij")
    code = (i + 100 * j + 10000 * k).astype(np.float64)
    cdims = tuple(d - 1 for d in dims)
    ci, cj, ck = np.meshgrid(*[np.arange(d) for d in cdims], indexing="ij")
    ccode = (ci + 100 * cj + 10000 * ck).astype(np.float64)
    pd = {"code": code, "vec": np.stack([i, j, k], axis=-1).astype(np.float32)}
    cd = {"ccode": ccode}
    if times is not None:
        pd = {"code": np.stack([code + 1e6 * t for t in range(times)], axis=3)}
        cd = {"ccode": np.stack([ccode + 1e6 * t for t in range(times)], axis=3)}
        return ImageData(dims, origin, spacing, pd, cd, times=np.arange(times, dtype=float))
    return ImageData(dims, origin, spacing, pd, cd)


def _linear_image(n=12, coef=(0.3, -0.7, 1.1), origin=(0.0, 0.0, 0.0), spacing=(1.0, 1.0, 1.0)):
    img = ImageData((n, n, n), origin, spacing)
    p = img.points.astype(np.float64)
    f = p @ np.array(coef)
    return ImageData((n, n, n), origin, spacing, {"f": f.reshape(img.dims, order="F")})


def _tet_grid(n=16, h=1.0, field=None):
    """Hexes of a regular grid split into 6 tets each (consistent diagonals)."""
    img = ImageData((n, n, n), spacing=(h, h, h))
    pts = img.points.astype(np.float64)
    ids = np.arange(n ** 3).reshape((n, n, n), order="F")
    c = [ids[:-1, :-1, :-1], ids[1:, :-1, :-1], ids[1:, 1:, :-1], ids[:-1, 1:, :-1],
         ids[:-1, :-1, 1:], ids[1:, :-1, 1:], ids[1:, 1:, 1:], ids[:-1, 1:, 1:]]
    hexes = np.stack([x.reshape(-1, order="F") for x in c], axis=1)
    tets = hexes[:, HEX_TETS].reshape(-1, 4)
    pd = {} if field is None else {"f": field(pts)}
    return UnstructuredGrid.from_cells(pts, {"tetra": tets}, point_data=pd), hexes, pts


# ----------------------------------------------------------------------------- brick


def test_brick_index_arithmetic_with_stride():
    img = _index_image()
    b = extract_brick(img, (1, 5), (0, 5), (2, 4), stride=(2, 3, 1))
    assert b.dims == (3, 2, 3)  # i: 1,3,5  j: 0,3  k: 2,3,4
    assert np.allclose(b.origin, [1.0 + 1 * 0.5, 2.0, 3.0 + 2 * 2.0])
    assert np.allclose(b.spacing, [1.0, 3.0, 2.0])
    ii, jj, kk = np.meshgrid([1, 3, 5], [0, 3], [2, 3, 4], indexing="ij")
    assert np.array_equal(b.point_data["code"], ii + 100 * jj + 10000 * kk)
    assert np.array_equal(b.point_data["vec"][..., 0], ii)
    # cell a spans points idx[a]..idx[a+1] and keeps the first source cell of the span
    ci, cj, ck = np.meshgrid([1, 3], [0], [2, 3], indexing="ij")
    assert np.array_equal(b.cell_data["ccode"], ci + 100 * cj + 10000 * ck)
    # world positions of the brick's points are the source's
    src = img.points.reshape(img.dims + (3,), order="F")
    assert np.allclose(b.points.reshape(b.dims + (3,), order="F"), src[np.ix_([1, 3, 5], [0, 3], [2, 3, 4])])


def test_brick_edges_full_and_single_point():
    img = _index_image()
    full = extract_brick(img)
    assert full.dims == img.dims and np.array_equal(full.point_data["code"], img.point_data["code"])
    one = extract_brick(img, (6, 6), None, None)  # the last x layer
    assert one.dims == (1, 6, 5)
    assert np.all(one.point_data["code"] % 100 == 6)
    assert np.all(one.cell_data["ccode"] % 100 == 5)  # cell layer min(6, ncells-1) = 5
    stride_big = extract_brick(img, (0, 6), (0, 5), (0, 4), stride=10)
    assert stride_big.dims == (1, 1, 1)


@pytest.mark.parametrize("ext", [((3, 2), None, None), ((0, 7), None, None), (None, (-1, 2), None)])
def test_brick_invalid_extents(ext):
    with pytest.raises(ValueError):
        extract_brick(_index_image(), *ext)


def test_brick_clamp_and_bad_stride():
    img = _index_image()
    b = extract_brick(img, (-3, 100), None, None, clamp=True)
    assert b.dims == img.dims
    with pytest.raises(ValueError):
        extract_brick(img, stride=0)


def test_brick_rectilinear_structured_time():
    x, y, z = np.array([0, 1, 3, 6.0]), np.array([0, 2, 5.0]), np.array([1, 2.0])
    rg = RectilinearGrid(x, y, z, {"a": np.arange(24.0)})
    b = extract_brick(rg, (1, 3), (0, 2), None, stride=(2, 2, 1))
    assert np.array_equal(b.coords[0], [1, 6]) and np.array_equal(b.coords[1], [0, 5])
    gp = np.stack(np.meshgrid(x, y, z, indexing="ij"), axis=-1) * 2.0
    sg = StructuredGrid(gp, {"a": np.arange(24.0)})
    bs = extract_brick(sg, (0, 1), (1, 2), (1, 1))
    assert bs.dims == (2, 2, 1) and np.allclose(bs.grid_points, gp[0:2, 1:3, 1:2])
    ti = _index_image(times=3)
    bt = extract_brick(ti, (2, 3), (1, 1), (0, 4))
    assert bt.n_times == 3 and bt.point_data["code"].shape == (2, 1, 5, 3)
    assert bt.point_data["code"][1, 0, 2, 2] == 3 + 100 + 20000 + 2e6


# ----------------------------------------------------------------------------- slices


def test_slice_axis_middle_and_cells_from_points():
    img = _index_image()
    s = slice_axis(img, "y")  # middle of 6 → index 2
    assert s.dims == (7, 1, 5) and np.all(s.point_data["code"] // 100 % 100 == 2)
    assert s.origin[1] == pytest.approx(2.0 + 2 * 1.0)
    c = s.cell_data["code"]  # point→cell averaging of the slice: mean of the 4 corners
    assert c.shape == (6, 1, 4)
    i, k = np.meshgrid(np.arange(6), np.arange(4), indexing="ij")
    assert np.allclose(c[:, 0, :], (i + 0.5) + 200 + 10000 * (k + 0.5))
    assert np.allclose(s.cell_data["vec"][:, 0, :, 1], 2.0)
    assert "ccode" in s.cell_data and np.all(s.cell_data["ccode"] // 100 % 100 == 2)
    s2 = slice_axis(img, "x", 6)
    assert s2.dims == (1, 6, 5) and np.all(s2.point_data["code"] % 100 == 6)
    with pytest.raises(ValueError):
        slice_axis(img, "z", 5)
    with pytest.raises(ValueError):
        slice_axis(img, "w", 0)
    with pytest.raises(ValueError, match="integer"):
        slice_axis(img, "z", True)          # a bool is not an index


def test_slice_two_axes_is_curve_and_time():
    img = _index_image()
    c = slice_axes(img, {"x": 3, "z": 1})
    assert c.dims == (1, 6, 1) and np.array_equal(c.point_data["code"][0, :, 0], 3 + 100 * np.arange(6) + 10000)
    assert np.allclose(c.cell_data["code"][0, :, 0], 3 + 100 * (np.arange(5) + 0.5) + 10000)
    ti = _index_image(times=4)
    st = slice_axis(ti, "t", 2)
    assert st.times is None and st.dims == ti.dims
    assert np.array_equal(st.point_data["code"], ti.point_data["code"][..., 2])
    sm = slice_axis(ti, "t")  # middle of 4 → 1
    assert np.array_equal(sm.point_data["code"], ti.point_data["code"][..., 1])
    with pytest.raises(ValueError):
        slice_axis(img, "t", 0)


def test_point_to_cell_integer():
    img = ImageData((3, 2, 1), point_data={"a": np.arange(6, dtype=np.int16)})
    c = point_to_cell(img, img.point_data["a"])
    assert c.dtype == np.float32 and c.shape == (2, 1, 1)
    a = img.point_data["a"]
    assert np.allclose(c[:, 0, 0], [(a[0, 0, 0] + a[1, 0, 0] + a[0, 1, 0] + a[1, 1, 0]) / 4,
                                    (a[1, 0, 0] + a[2, 0, 0] + a[1, 1, 0] + a[2, 1, 0]) / 4])


def test_grid_surface_and_outline():
    img = _index_image()
    s = slice_axis(img, "z", 3)
    m = grid_surface(s)
    assert m.n_points == 7 * 6 and m.n_faces == 2 * 6 * 5
    assert np.allclose(m.face_areas().sum(), (6 * 0.5) * (5 * 1.0))
    assert np.allclose(m.points[:, 2], 3.0 + 3 * 2.0)
    assert np.array_equal(m.point_data["code"], s.flat(s.point_data["code"]))
    assert len(m.cell_data["code"]) == m.n_faces
    with pytest.raises(Exception):
        grid_surface(img)
    o = brick_outline(img)
    assert o.n_cells == 12 and o.n_points == 8
    p = o.points.astype(float)
    seg = p[o.connectivity.reshape(-1, 2)]
    lengths = np.sort(np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1))
    assert np.allclose(lengths, [3.0] * 4 + [5.0] * 4 + [8.0] * 4)
    sub = brick_outline(img, (1, 2), (0, 5), (0, 4))
    assert np.allclose(sub.bounds[0, 0], 1.5) and np.allclose(sub.bounds[1, 0], 2.0)


def test_outer_faces_of_hex_block():
    from splatview.algorithms.extract.selection import select_cells

    img = _linear_image(n=5)
    ug = select_cells(img, "f", lo=-1e9, criterion="any")  # all 4x4x4 hexes
    of = outer_faces(ug)
    assert of.n_faces == 6 * 16 * 2  # 16 quads per side, 2 triangles each
    assert np.allclose(of.face_areas().sum(), 6 * 16.0)
    # outward: the enclosed volume is +64
    v = of.points.astype(float)
    f = of.faces
    vol = np.einsum("ij,ij->i", v[f[:, 0]], np.cross(v[f[:, 1]], v[f[:, 2]])).sum() / 6
    assert vol == pytest.approx(64.0)
    assert len(of.cell_data["source_cell"]) == of.n_faces and len(of.point_data["f"]) == of.n_points
    tg, _, _ = _tet_grid(3)
    oft = outer_faces(tg)
    assert np.allclose(oft.face_areas().sum(), 6 * 4.0)


# ----------------------------------------------------------------------------- implicit functions


def test_implicit_functions_values():
    p = np.array([[0.0, 0, 0], [1, 2, 2], [3, 0, 4]])
    assert np.allclose(Plane(0, 0, 2, -2)(p), [-1, 1, 3])
    assert np.allclose(Sphere((0, 0, 0), 3)(p), [-3, 0, 2])
    assert np.allclose(Cylinder((0, 0, 0), (0, 0, 5), 1)(p), [-1, np.sqrt(5) - 1, 2])
    q = Quadric(1, 2, 3, 4, 5, 6, 7, 8, 9, 10)
    x, y, z = p.T
    assert np.allclose(q(p), x * x + 2 * y * y + 3 * z * z + 4 * x * y + 5 * y * z + 6 * x * z
                       + 7 * x + 8 * y + 9 * z + 10)
    assert np.allclose(Box((-1, -1, -1), (1, 1, 1))(p), [-1, np.sqrt(0 + 1 + 1), np.sqrt(4 + 9)])
    # the grid fast path equals the point path
    img = ImageData((4, 5, 6), (0.5, -1, 2), (0.3, 0.7, 1.1))
    for fn in (Plane(1, 2, 3, 4), Sphere((1, 1, 3), 1.5), Cylinder((0, 0, 0), (1, 1, 0), 1), q,
               Box((0, 0, 2), (1, 1, 4))):
        on = fn.on_axes(*(img.axis_coords(a) for a in range(3)))
        assert np.allclose(on.reshape(-1, order="F"), fn(img.points.astype(np.float64)), atol=1e-5)
    with pytest.raises(ValueError):
        Plane(0, 0, 0, 1)
    with pytest.raises(ValueError):
        Sphere((0, 0, 0), -1)


# ----------------------------------------------------------------------------- cuts


@pytest.mark.parametrize("plane", [(1, 0, 0, -4.3), (1, 2, 3, -30.1), (-0.2, 0.9, 0.4, -5.05)])
def test_plane_cut_reproduces_linear_field(plane):
    coef = np.array([0.3, -0.7, 1.1])
    img = _linear_image(coef=coef, origin=(0.5, -1.0, 0.25), spacing=(1.0, 0.8, 1.2))
    m = cut(img, Plane(*plane))
    assert isinstance(m, TriangleMesh) and m.n_faces > 0
    v = m.points.astype(np.float64)
    assert np.allclose(v @ coef, m.point_data["f"], atol=1e-4)  # the field at the contour vertices
    a, b, c, d = plane
    assert np.abs(v @ np.array([a, b, c]) + d).max() / np.linalg.norm([a, b, c]) < 1e-4  # on the plane


def test_plane_cut_through_grid_points_merges_vertices():
    img = _linear_image(n=6)
    m = cut(img, Plane(1, 0, 0, -2))  # x = 2 passes exactly through a grid layer
    assert np.allclose(m.points[:, 0], 2.0)
    assert np.allclose(m.face_areas().sum(), 25.0)
    assert len(np.unique(m.points, axis=0)) == m.n_points  # no duplicated vertices


def test_sphere_cut_image_area_and_radius():
    c, r = np.array([10.2, 9.7, 10.4]), 6.5
    img = _linear_image(n=22)
    m = cut(img, Sphere(c, r))
    dist = np.linalg.norm(m.points - c, axis=1)
    assert np.abs(dist - r).max() < 0.05  # signed distance: exact up to linear interpolation along edges
    assert abs(m.face_areas().sum() - 4 * np.pi * r * r) / (4 * np.pi * r * r) < 0.02
    assert np.allclose(m.points.astype(float) @ [0.3, -0.7, 1.1], m.point_data["f"], atol=1e-4)


def test_sphere_cut_tetrahedral_grid():
    c, r = np.array([7.6, 7.4, 7.3]), 5.0
    ug, _, _ = _tet_grid(16, field=lambda p: p @ np.array([1.0, 2.0, -1.0]))
    m = cut(ug, Sphere(c, r))
    assert isinstance(m, TriangleMesh) and m.n_faces > 0
    dist = np.linalg.norm(m.points - c, axis=1)
    assert np.abs(dist - r).max() < 0.1
    area = m.face_areas().sum()
    assert abs(area - 4 * np.pi * r * r) / (4 * np.pi * r * r) < 0.03
    assert np.allclose(m.points.astype(float) @ [1.0, 2.0, -1.0], m.point_data["f"], atol=1e-4)
    e = np.sort(np.concatenate([m.faces[:, [0, 1]], m.faces[:, [1, 2]], m.faces[:, [2, 0]]]), axis=1)
    _, cnt = np.unique(e, axis=0, return_counts=True)
    assert set(cnt.tolist()) == {2}  # consistent diagonals → closed surface
    v = m.points.astype(np.float64)
    f = m.faces
    vol = np.einsum("ij,ij->i", v[f[:, 0]], np.cross(v[f[:, 1]], v[f[:, 2]])).sum() / 6
    assert vol > 0  # oriented outwards (towards increasing φ)


def test_hexahedral_ug_cut_and_cell_attr():
    from splatview.algorithms.extract.selection import select_cells

    img = _linear_image(n=8)
    ug = select_cells(img, "f", lo=-1e9)  # all hexes, VTK order
    ug = UnstructuredGrid(ug.points, ug.cell_types, ug.connectivity, ug.offsets, ug.point_data,
                          {"cid": np.arange(ug.n_cells, dtype=np.int32)})
    m = cut(ug, Plane(1, 1, 0, -7.3))
    v = m.points.astype(float)
    assert np.abs(v[:, 0] + v[:, 1] - 7.3).max() < 1e-4
    assert np.allclose(v @ [0.3, -0.7, 1.1], m.point_data["f"], atol=1e-4)
    assert np.array_equal(m.cell_data["cid"], m.cell_data["source_cell"])


def test_mesh_cut_gives_curves_on_plane():
    # a closed octahedron-ish mesh: the unit sphere tessellated by a UV grid
    th, ph = np.meshgrid(np.linspace(0, np.pi, 20), np.linspace(0, 2 * np.pi, 40, endpoint=False), indexing="ij")
    pts = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=-1).reshape(-1, 3)
    ids = np.arange(20 * 40).reshape(20, 40)
    a, b = ids[:-1], ids[1:]
    a1, b1 = np.roll(a, -1, axis=1), np.roll(b, -1, axis=1)
    faces = np.concatenate([np.stack([a, b, b1], -1).reshape(-1, 3), np.stack([a, b1, a1], -1).reshape(-1, 3)])
    mesh = TriangleMesh(pts, faces, point_data={"z": pts[:, 2].astype(np.float32)})
    out = cut(mesh, Plane(0.3, 0.2, 1.0, -0.25))
    assert isinstance(out, UnstructuredGrid) and out.n_cells > 0
    assert set(np.unique(out.cell_types).tolist()) == {3}  # lines
    p = out.points.astype(float)
    assert np.abs(p @ [0.3, 0.2, 1.0] - 0.25).max() < 1e-5
    assert np.allclose(out.point_data["z"], p[:, 2], atol=1e-5)
    # a closed curve: every vertex used by exactly two segments
    cnt = np.bincount(out.connectivity, minlength=out.n_points)
    assert set(cnt.tolist()) == {2}


def test_cut_quadric_cylinder_box_run():
    img = _linear_image(n=16)
    for fn in (Quadric(1, 1, 0, 0, 0, 0, -15, -15, 0, 100), Cylinder((7.5, 7.5, 0), (0, 0, 1), 4.0),
               Box((3.3, 3.3, 3.3), (11.6, 11.7, 10.2))):
        m = cut(img, fn)
        assert m.n_faces > 0
        # quadric: raw polynomial (error ~ h²|φ''|/8 per axis); box: the edges/corners get chamfered
        tol = {Quadric: 0.3, Box: 0.25}.get(type(fn), 0.1)
        assert np.abs(fn(m.points.astype(np.float64))).max() < tol
    b = cut(img, Box((3.3, 3.3, 3.3), (11.6, 11.7, 10.2)))
    assert np.allclose(b.bounds, [[3.3, 3.3, 3.3], [11.6, 11.7, 10.2]], atol=1e-4)


def test_cut_rectilinear_and_structured():
    x = np.array([0, 1, 2.5, 3, 4.5, 6, 7, 9.0])
    rg = RectilinearGrid(x, x, x, {"f": np.zeros((8, 8, 8))})
    m = cut(rg, Plane(1, 0, 0, -2.7))
    assert np.allclose(m.points[:, 0], 2.7, atol=1e-5) and np.allclose(m.face_areas().sum(), 81.0)
    gp = np.stack(np.meshgrid(x, x, x, indexing="ij"), axis=-1)
    sg = StructuredGrid(gp)
    ms = cut(sg, Plane(0, 1, 0, -4.0))
    assert np.allclose(ms.points[:, 1], 4.0, atol=1e-5) and np.allclose(ms.face_areas().sum(), 81.0)


def test_cut_pointcloud_rejected():
    with pytest.raises(Exception):
        cut(PointCloud(np.zeros((3, 3))), Plane(1, 0, 0, 0))


# ----------------------------------------------------------------------------- probe


def test_probe_linear_field_exact_and_outside_flagged():
    coef = np.array([0.3, -0.7, 1.1])
    img = _linear_image(n=10, coef=coef, origin=(1.0, 2.0, -1.0), spacing=(0.5, 0.7, 0.9))
    rng = np.random.default_rng(1)
    lo, hi = img.bounds
    inside = lo + rng.random((200, 3)) * (hi - lo)
    outside = np.array([[lo[0] - 0.3, lo[1] + 1, lo[2] + 1], [hi[0] + 1, hi[1], hi[2]], [lo[0], lo[1], hi[2] + 0.01]])
    pc = PointCloud(np.concatenate([inside, outside, [lo, hi]]))
    out = probe(img, pc)
    f, valid = out.point_data["f"], out.point_data["valid"]
    assert valid.dtype == np.uint8
    assert np.array_equal(valid, np.r_[np.ones(200), np.zeros(3), np.ones(2)].astype(np.uint8))
    assert np.allclose(f[valid == 1], out.points[valid == 1].astype(float) @ coef, atol=1e-4)
    assert np.isnan(f[valid == 0]).all()


def test_probe_onto_grid_cells_and_tet_source():
    coef = np.array([1.0, 2.0, -1.0])
    ug, _, pts = _tet_grid(6, field=lambda p: p @ coef)
    ug = UnstructuredGrid(ug.points, ug.cell_types, ug.connectivity, ug.offsets, ug.point_data,
                          {"cid": np.arange(ug.n_cells)})
    target = ImageData((4, 4, 4), origin=(0.3, 0.6, 0.9), spacing=(1.3, 1.2, 1.4))
    out = probe(ug, target)
    valid = out.point_data["valid"]
    p = target.points.astype(float)
    exp_valid = np.all((p >= -1e-9) & (p <= 5 + 1e-9), axis=1)
    assert np.array_equal(valid.reshape(-1, order="F").astype(bool), exp_valid)
    f = out.point_data["f"].reshape(-1, order="F")
    assert np.allclose(f[exp_valid], p[exp_valid] @ coef, atol=1e-4)
    assert np.isnan(f[~exp_valid]).all()
    # cells: value at the cell center
    oc = probe(ug, target, at="cells")
    cc = oc.cell_data["f"].reshape(-1, order="F")
    from splatview.algorithms.extract.probe import cell_centers

    centers = cell_centers(target)
    ok = oc.cell_data["valid"].reshape(-1, order="F") == 1
    assert ok.sum() > 0 and np.allclose(cc[ok], centers[ok] @ coef, atol=1e-4)
    # cell attributes of the source: the containing cell (6 tets per hex, any of them is in the hex)
    cid = oc.cell_data["cid"].reshape(-1, order="F")[ok].astype(int)
    tet_pts = ug.points.astype(float)[ug.connectivity.reshape(-1, 4)[cid]]
    assert np.all(tet_pts.min(axis=1) <= centers[ok] + 1e-6) and np.all(tet_pts.max(axis=1) >= centers[ok] - 1e-6)


def test_probe_rectilinear_and_mesh_target():
    x = np.array([0, 0.5, 2, 3.0])
    y = np.array([0, 1.0, 4.0])
    z = np.array([-1, 1.0])
    X, Y, Z = np.meshgrid(x, y, z, indexing="ij")
    rg = RectilinearGrid(x, y, z, {"f": 2 * X - Y + 3 * Z})
    mesh = TriangleMesh([[0.2, 0.3, 0.0], [2.9, 3.9, 0.9], [1.0, 2.0, -1.0], [8, 0, 0]], [[0, 1, 2], [1, 2, 3]])
    out = probe(rg, mesh)
    v = out.points.astype(float)
    assert np.array_equal(out.point_data["valid"], [1, 1, 1, 0])
    assert np.allclose(out.point_data["f"][:3], 2 * v[:3, 0] - v[:3, 1] + 3 * v[:3, 2], atol=1e-5)
    oc = probe(rg, mesh, at="cells")
    assert np.array_equal(oc.cell_data["valid"], [1, 0])
    with pytest.raises(ValueError):
        probe(rg, mesh, at="edges")


def test_probe_structured_source():
    x = np.linspace(0, 4, 5)
    gp = np.stack(np.meshgrid(x, x, x, indexing="ij"), axis=-1)
    gp[..., 0] += 0.1 * gp[..., 1]  # sheared, still linear
    f = gp @ np.array([1.0, -1.0, 0.5])
    sg = StructuredGrid(gp, {"f": f})
    q = PointCloud([[1.0, 1.0, 1.0], [2.5, 3.1, 0.2], [-1, 0, 0]])
    out = probe(sg, q)
    assert np.array_equal(out.point_data["valid"], [1, 1, 0])
    assert np.allclose(out.point_data["f"][:2], q.points[:2].astype(float) @ [1, -1, 0.5], atol=1e-4)


def test_locate_in_tets_overlapping_slivers_bounded_and_correct():
    """Tets whose boxes each span most of the domain (here 60k overlapping random tets) would put ~2·10^8
    entries into a fine bin grid; the locator coarsens its bins instead and still returns, for every
    query, a tet that contains it (barycentric weights >= 0 reproducing the point)."""
    import resource

    from splatview.algorithms.extract.probe import locate_in_tets
    rng = np.random.default_rng(4)
    T = 60_000
    pts = rng.random((4 * T, 3))
    tets = np.arange(4 * T).reshape(T, 4)
    q = rng.random((100, 3))
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    tet, w = locate_in_tets(pts, tets, q)
    grown_mb = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024
    assert grown_mb < 300, grown_mb
    found = tet >= 0
    tv = pts[tets]                                                   # brute force: is q in any tet?
    minv = np.linalg.inv(np.stack([tv[:, 1] - tv[:, 0], tv[:, 2] - tv[:, 0], tv[:, 3] - tv[:, 0]], axis=2))
    lam = np.einsum("tij,qtj->qti", minv, q[:, None, :] - tv[None, :, 0])
    inside = (np.minimum(1 - lam.sum(-1), lam.min(-1)) >= 1e-9).any(axis=1)
    assert inside.mean() > 0.8
    assert np.array_equal(found[inside], inside[inside])             # every covered point is found
    assert np.all(w[found] >= -1e-7)
    recon = np.einsum("nk,nkd->nd", w[found], pts[tets[tet[found]]])
    assert np.allclose(recon, q[found], atol=1e-9)

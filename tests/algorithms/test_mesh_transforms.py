"""Transforms of dataset points: affine matrices, taper, twist, bend and warp, checked on analytic points
(axes, cylinders, arcs), on every dataset type (cells and attributes untouched, grids kept or turned into
structured grids), and against bad input."""
from __future__ import annotations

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
)
from splatview.algorithms.mesh.transforms import (
    affine_matrix,
    affine_points,
    bend,
    bend_points,
    taper,
    taper_points,
    transform,
    twist,
    twist_points,
    warp,
    warp_points,
)
from splatview.assets.surfaces import sphere_mesh


def _cylinder(n_around=24, n_up=11, radius=0.5, height=2.0, z0=-1.0):
    t = np.linspace(0, 2 * np.pi, n_around, endpoint=False)
    z = np.linspace(z0, z0 + height, n_up)
    T, Z = np.meshgrid(t, z, indexing="ij")
    return np.stack([radius * np.cos(T).ravel(), radius * np.sin(T).ravel(), Z.ravel()], 1)


# ----------------------------------------------------------------------------- affine


def test_rotation_by_90_degrees_maps_axes_to_axes():
    m = affine_matrix(rotate=(0, 0, 1, 90))
    out = affine_points(np.eye(3), m)
    np.testing.assert_allclose(out, [[0, 1, 0], [-1, 0, 0], [0, 0, 1]], atol=1e-15)
    out = affine_points(np.eye(3), affine_matrix(rotate=(1, 0, 0, 90)))
    np.testing.assert_allclose(out, [[1, 0, 0], [0, 0, 1], [0, -1, 0]], atol=1e-15)


def test_scale_and_rotation_about_a_centre_keep_the_centre_and_translate_adds():
    c = np.array([1.0, -2.0, 0.5])
    m = affine_matrix(scale=(2, 3, 4), rotate=(1, 1, 1, 50), center=c, translate=(0.25, 0, -1))
    np.testing.assert_allclose(affine_points(c[None], m)[0], c + [0.25, 0, -1], atol=1e-14)
    s = affine_matrix(scale=(2, 3, 4))
    np.testing.assert_allclose(affine_points(np.array([[1.0, 1, 1]]), s), [[2, 3, 4]])
    # a 3x3 rotation gives the same matrix as its axis-angle form
    r = affine_matrix(rotate=(0, 1, 0, 30))[:3, :3]
    np.testing.assert_allclose(affine_matrix(rotate=r), affine_matrix(rotate=(0, 1, 0, 30)), atol=1e-15)
    a = np.radians(30)
    np.testing.assert_allclose(r, [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]], atol=1e-15)


def test_composition_with_the_inverse_is_the_identity():
    p = np.random.default_rng(0).normal(size=(500, 3)) * 10
    m = affine_matrix(translate=(1, 2, 3), rotate=(0.3, -1, 2, 77), scale=(2, -0.5, 3), center=(4, 5, 6))
    back = affine_points(affine_points(p, m), np.linalg.inv(m))
    assert np.abs(back - p).max() < 1e-12
    # the same axis line both ways (the default, the bounding-box centre, moves with the twist)
    tw = twist_points(twist_points(p, "y", 123.0, center=(1, 0, 2)), "y", -123.0, center=(1, 0, 2))
    assert np.abs(tw - p).max() < 1e-12


# ----------------------------------------------------------------------------- deformations


def test_twist_rotates_each_point_by_the_angle_at_its_height():
    p = _cylinder()
    out = twist_points(p, "z", 90.0)
    t = (p[:, 2] - p[:, 2].min()) / np.ptp(p[:, 2])
    want = np.arctan2(p[:, 1], p[:, 0]) + np.radians(90.0) * t
    got = np.arctan2(out[:, 1], out[:, 0])
    assert np.abs(np.angle(np.exp(1j * (got - want)))).max() < 1e-12
    np.testing.assert_allclose(np.hypot(out[:, 0], out[:, 1]), 0.5, atol=1e-14)
    np.testing.assert_array_equal(out[:, 2], p[:, 2])


def test_taper_scales_the_radius_by_the_linear_factor():
    p = _cylinder()
    out = taper_points(p, "z", 0.25)
    t = (p[:, 2] + 1.0) / 2.0
    np.testing.assert_allclose(np.hypot(out[:, 0], out[:, 1]), 0.5 * (1 + (0.25 - 1) * t), atol=1e-14)
    np.testing.assert_array_equal(out[:, 2], p[:, 2])
    # directions from the axis are kept
    np.testing.assert_allclose(np.arctan2(out[:, 1], out[:, 0]), np.arctan2(p[:, 1], p[:, 0]), atol=1e-14)


def test_bend_keeps_the_arc_length_of_the_axis():
    length = 3.0
    z = np.linspace(0.0, length, 2001)
    axis_pts = np.stack([np.zeros_like(z), np.zeros_like(z), z], 1)
    out = bend_points(axis_pts, "z", 90.0, center=(0, 0, 0))
    seg = np.linalg.norm(np.diff(out, axis=0), axis=1)
    assert abs(seg.sum() - length) < 1e-6 * length          # chords of a fine sampling
    r = length / (np.pi / 2)
    # the axis lies on the circle of radius R about (R, 0, 0) in the x-z plane and ends a quarter turn later
    np.testing.assert_allclose(np.hypot(out[:, 0] - r, out[:, 2]), r, atol=1e-12)
    np.testing.assert_allclose(out[-1], [r, 0, r], atol=1e-12)
    np.testing.assert_array_equal(out[:, 1], 0.0)
    # a point offset toward +x by u sits at radius R - u: the cross-section keeps its width
    off = bend_points(np.array([[0.2, 0, 0.0], [0.2, 0, length], [0, 0, 0], [0, 0, length]]), "z", 90.0)
    assert abs(np.linalg.norm(off[1] - off[3]) - 0.2) < 1e-12


def test_bend_toward_another_axis_and_negative_angles():
    p = np.array([[0.0, 0, 0], [0, 0, 1], [0, 0, 2]])
    out = bend_points(p, "z", -180.0, toward="y")
    r = 2.0 / np.pi
    np.testing.assert_allclose(out[-1], [0, -2 * r, 0], atol=1e-12)
    np.testing.assert_array_equal(out[:, 0], 0.0)


def test_warp_points_adds_the_scaled_displacement():
    p = np.random.default_rng(1).normal(size=(10, 3))
    d = np.random.default_rng(2).normal(size=(10, 3))
    np.testing.assert_allclose(warp_points(p, d, -0.5), p - 0.5 * d)


# ----------------------------------------------------------------------------- datasets


def _image():
    dims = (3, 4, 5)
    n = int(np.prod(dims))
    return ImageData(dims, origin=(1, 2, 3), spacing=(0.5, 1, 2),
                     point_data={"s": np.arange(n, dtype=np.float32), "v": np.ones(dims + (3,), np.float32)},
                     cell_data={"c": np.arange(2 * 3 * 4, dtype=np.int32)})


def test_image_data_stays_uniform_under_translation_and_positive_scaling():
    img = _image()
    out = transform(img, affine_matrix(scale=(2, 1, 0.5), translate=(1, 0, -1)))
    assert isinstance(out, ImageData)
    np.testing.assert_allclose(out.origin, [3, 2, 0.5])
    np.testing.assert_allclose(out.spacing, [1, 1, 1])
    np.testing.assert_allclose(out.points, affine_points(img.points, affine_matrix(scale=(2, 1, 0.5),
                                                                                     translate=(1, 0, -1))), atol=1e-6)
    assert out.point_data["s"] is img.point_data["s"] or np.array_equal(out.point_data["s"], img.point_data["s"])


def test_image_data_becomes_a_structured_grid_under_rotation_and_deformations():
    img = _image()
    m = affine_matrix(rotate=(0, 0, 1, 30))
    out = transform(img, m)
    assert isinstance(out, StructuredGrid) and out.dims == img.dims
    np.testing.assert_allclose(out.points, affine_points(img.points.astype(np.float64), m), atol=1e-5)
    np.testing.assert_array_equal(out.point_data["s"], img.point_data["s"])
    np.testing.assert_array_equal(out.cell_data["c"], img.cell_data["c"])
    rot = transform(img, affine_matrix(rotate=(0, 0, 1, 90)), vectors="v")
    np.testing.assert_allclose(rot.point_data["v"], np.broadcast_to([-1.0, 1, 1], img.dims + (3,)), atol=1e-6)
    for out in (twist(img, "z", 45), bend(img, "x", 60), taper(img, "y", 2.0)):
        assert isinstance(out, StructuredGrid) and out.n_cells == img.n_cells
        np.testing.assert_array_equal(out.point_data["s"], img.point_data["s"])
    # a mirror is not a positive scaling: a structured grid, points mirrored
    out = transform(img, affine_matrix(scale=(-1, 1, 1)))
    assert isinstance(out, StructuredGrid)
    np.testing.assert_allclose(out.points[:, 0], -img.points[:, 0])


def test_rectilinear_and_unstructured_grids_and_clouds_keep_their_cells_and_attributes():
    rg = RectilinearGrid([0, 1, 3], [0, 2], [0, 1, 2, 4], point_data={"s": np.arange(24.0)})
    out = transform(rg, affine_matrix(scale=2, translate=(1, 1, 1)))
    assert isinstance(out, RectilinearGrid)
    np.testing.assert_allclose(out.axis_coords(0), [1, 3, 7])
    assert isinstance(transform(rg, affine_matrix(rotate=(1, 0, 0, 10))), StructuredGrid)
    pts = np.random.default_rng(0).random((8, 3))
    ug = UnstructuredGrid.from_cells(pts, {"hexahedron": np.arange(8)[None]}, point_data={"s": np.arange(8.0)})
    m = affine_matrix(rotate=(0, 1, 0, 90))
    out = transform(ug, m)
    assert isinstance(out, UnstructuredGrid)
    np.testing.assert_array_equal(out.connectivity, ug.connectivity)
    np.testing.assert_array_equal(out.cell_types, ug.cell_types)
    np.testing.assert_allclose(out.points, affine_points(ug.points, m), atol=1e-6)
    pc = PointCloud(pts, normals=np.tile([1.0, 0, 0], (8, 1)), radii=np.ones(8), point_data={"s": np.arange(8.0)})
    out = transform(pc, affine_matrix(rotate=(0, 0, 1, 90), scale=2))
    np.testing.assert_allclose(out.normals, np.tile([0.0, 1, 0], (8, 1)), atol=1e-6)
    np.testing.assert_allclose(out.radii, 2.0, rtol=1e-6)
    np.testing.assert_array_equal(out.point_data["s"], pc.point_data["s"])


def test_mesh_normals_follow_the_inverse_transpose_and_faces_are_unchanged():
    sph = sphere_mesh(2)
    m = affine_matrix(scale=(3, 1, 0.5))
    out = transform(sph, m)
    np.testing.assert_array_equal(out.faces, sph.faces)
    # the image of the unit sphere is the ellipsoid x^2/9 + y^2 + z^2/0.25 = 1; its normal is the gradient
    p = out.points.astype(np.float64)
    grad = p / np.array([9.0, 1.0, 0.25])
    grad /= np.linalg.norm(grad, axis=1, keepdims=True)
    np.testing.assert_allclose(out.normals, grad, atol=1e-5)
    tw = twist(sph, "z", 90)
    np.testing.assert_array_equal(tw.faces, sph.faces)
    assert np.allclose(np.linalg.norm(tw.normals, axis=1), 1.0, atol=1e-5)


def test_vector_attributes_are_mapped_when_named():
    pc = PointCloud(np.random.default_rng(0).random((5, 3)), point_data={"vel": np.tile([1.0, 0, 0], (5, 1))})
    out = transform(pc, affine_matrix(rotate=(0, 0, 1, 90)), vectors=["vel"])
    np.testing.assert_allclose(out.point_data["vel"], np.tile([0.0, 1, 0], (5, 1)), atol=1e-7)
    np.testing.assert_array_equal(transform(pc, affine_matrix(scale=2)).point_data["vel"], pc.point_data["vel"])
    tw = twist(pc, "z", 90, vectors="vel")
    assert np.allclose(np.linalg.norm(tw.point_data["vel"], axis=1), 1.0, atol=1e-6)


def test_warp_by_a_scalar_along_the_normals_and_by_a_vector():
    sph = sphere_mesh(2, radius=1.0)
    n = sph.n_points
    s = np.linspace(0.0, 1.0, n)
    mesh = sph.replace(point_data={"h": s, "d": np.tile([0.0, 0, 1], (n, 1))})
    out = warp(mesh, scalar="h", factor=0.5)
    np.testing.assert_allclose(np.linalg.norm(out.points, axis=1), 1.0 + 0.5 * s, atol=1e-6)
    np.testing.assert_array_equal(out.faces, sph.faces)
    out = warp(mesh, vector="d", factor=2.0)
    np.testing.assert_allclose(out.points - mesh.points, np.tile([0, 0, 2.0], (n, 1)), atol=1e-6)
    img = ImageData((4, 4, 1), point_data={"h": np.arange(16.0)})
    out = warp(img, scalar="h", factor=0.1, normal=(0, 0, 1))
    assert isinstance(out, StructuredGrid)
    np.testing.assert_allclose(out.points[:, 2], 0.1 * np.arange(16.0), atol=1e-6)


# ----------------------------------------------------------------------------- bad input


def test_bad_input_is_refused_with_one_dataset_error():
    p = np.zeros((3, 3))
    sph = sphere_mesh(1)
    with pytest.raises(DatasetError, match="singular"):
        transform(sph, affine_matrix(scale=(1, 1, 1)) * np.diag([1, 1, 0, 1]))
    # a singular map of data without normals needs no inverse: it flattens the points
    flat = transform(PointCloud(np.random.default_rng(0).random((4, 3))), np.diag([1.0, 1, 0, 1]))
    np.testing.assert_array_equal(flat.points[:, 2], 0.0)
    bad = np.eye(4)
    bad[0, 0] = np.nan
    cases = [
        lambda: affine_points(p, bad),
        lambda: affine_points(np.array([[np.nan, 0, 0]]), np.eye(4)),
        lambda: affine_points(p, np.ones((4, 4))),                    # projective last row
        lambda: affine_points(p, np.eye(3)),
        lambda: affine_matrix(scale=0),
        lambda: affine_matrix(scale=(1, np.nan, 1)),
        lambda: affine_matrix(rotate=(0, 0, 0, 10)),
        lambda: affine_matrix(rotate=np.diag([1.0, 1, 2])),
        lambda: affine_matrix(rotate=(1, 0, 0)),
        lambda: twist_points(p, "w", 10),
        lambda: twist_points(p, 3, 10),
        lambda: twist_points(p, "z", np.nan),
        lambda: taper_points(p, "z", 0.0),
        lambda: bend_points(p, "z", 400.0),
        lambda: bend_points(p, "z", 30.0, toward="z"),
        lambda: warp_points(p, np.zeros((2, 3)), 1.0),
        lambda: warp(sph, factor=1.0),
        lambda: warp(sph.replace(point_data={"h": np.zeros(sph.n_points)}), scalar="nope"),
        lambda: warp(ImageData((2, 2, 2), point_data={"h": np.zeros(8)}), scalar="h"),
        lambda: transform(sph, np.eye(4), vectors=["missing"]),
        lambda: transform("not a dataset", np.eye(4)),
        lambda: taper(sph, "q", 2.0),
    ]
    for case in cases:
        with pytest.raises(DatasetError):
            case()


def test_flat_data_along_the_axis_is_left_unchanged():
    p = np.array([[0.0, 0, 1], [1, 0, 1], [0, 1, 1]])
    np.testing.assert_array_equal(twist_points(p, "z", 90), p)
    np.testing.assert_array_equal(bend_points(p, "z", 90), p)
    mesh = TriangleMesh(p, [[0, 1, 2]])
    np.testing.assert_array_equal(taper(mesh, "z", 3.0).points, mesh.points)


def test_point_normals_follow_the_jacobian_of_a_deformation():
    p = _cylinder()
    radial = p * [1.0, 1.0, 0.0] / 0.5
    cloud = PointCloud(p, normals=radial)
    # a twist maps the cylinder onto itself: the normals stay radial at the moved points
    out = twist(cloud, "z", 120.0)
    q = out.points.astype(np.float64)
    np.testing.assert_allclose(out.normals, q * [1.0, 1.0, 0.0] / 0.5, atol=1e-5)
    # a taper makes a cone: the normal tilts toward the axis end that widens, by atan of the radius slope
    out = taper(cloud, "z", 3.0)
    slope = 0.5 * (3.0 - 1.0) / 2.0                                 # d radius / d z
    np.testing.assert_allclose(out.normals[:, 2], -slope / np.hypot(1.0, slope), atol=1e-5)


def test_a_time_axis_travels_with_the_grid():
    img = ImageData((2, 3, 4), times=[0.0, 1.0, 2.5], point_data={"s": np.arange(72.0).reshape(2, 3, 4, 3)})
    out = transform(img, affine_matrix(rotate=(1, 1, 0, 45)))
    assert isinstance(out, StructuredGrid)
    np.testing.assert_array_equal(out.times, img.times)
    np.testing.assert_array_equal(out.point_data["s"], img.point_data["s"])
    with pytest.raises(DatasetError):
        warp(img, scalar="s", normal=(0, 0, 1))            # a scalar with a time axis: which step is ambiguous

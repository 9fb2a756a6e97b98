"""The shared mesh helpers: checked arrays, normals, the edge table, rings, dihedral angles and carrying
attributes, checked against counts and geometry worked out by hand."""
from __future__ import annotations

import numpy as np
import pytest

from splatview.algorithms.core.datasets import DatasetError, TriangleMesh
from splatview.algorithms.mesh.common import (
    boundary_vertices,
    carry_attributes,
    compact,
    dihedral_angles,
    edge_table,
    face_normals,
    feature_edges,
    mesh_arrays,
    target_face_count,
    vertex_faces,
    vertex_normals,
    vertex_rings,
)
from splatview.assets.surfaces import box_mesh, sphere_mesh

# two triangles sharing edge (0, 2) of a unit square in z = 0, folded by 90 degrees when vertex 3 is lifted
SQUARE_V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
SQUARE_F = np.array([[0, 1, 2], [0, 2, 3]])


def test_edge_table_of_a_square_counts_one_interior_and_four_boundary_edges():
    t = edge_table(SQUARE_F, 4)
    assert t.edges.tolist() == [[0, 1], [0, 2], [0, 3], [1, 2], [2, 3]]
    assert t.face_count.tolist() == [1, 2, 1, 1, 1]
    # corner edges of face 0: (0,1), (1,2), (2,0)
    assert [tuple(t.edges[e]) for e in t.face_edges[0]] == [(0, 1), (1, 2), (0, 2)]
    assert boundary_vertices(SQUARE_F, 4).all()


def test_closed_sphere_has_euler_characteristic_two_and_no_boundary():
    m = sphere_mesh(2)
    v, f = mesh_arrays(m)
    t = edge_table(f, len(v))
    assert len(v) - len(t.edges) + len(f) == 2
    assert not t.boundary.any() and not t.nonmanifold.any()
    off, nb = vertex_rings(f, len(v))
    assert off[-1] == 2 * len(t.edges)
    # a ring is symmetric: j in ring(i) iff i in ring(j)
    pairs = {(i, int(j)) for i in range(len(v)) for j in nb[off[i]:off[i + 1]]}
    assert all((j, i) in pairs for i, j in pairs)
    foff, fid = vertex_faces(f, len(v))
    assert all(i in f[fid[foff[i]:foff[i + 1]]] for i in range(0, len(v), 7))


def test_normals_of_a_sphere_point_outwards_and_areas_sum_near_four_pi():
    v, f = mesh_arrays(sphere_mesh(4))
    n, a = face_normals(v, f)
    centres = v[f].mean(axis=1)
    assert (np.einsum("ij,ij->i", n, centres / np.linalg.norm(centres, axis=1)[:, None]) > 0.99).all()
    assert abs(a.sum() - 4 * np.pi) / (4 * np.pi) < 0.01
    vn = vertex_normals(v, f)
    assert np.allclose(np.linalg.norm(vn, axis=1), 1.0)
    assert (np.einsum("ij,ij->i", vn, v / np.linalg.norm(v, axis=1)[:, None]) > 0.999).all()


def test_dihedral_angle_of_a_folded_square_is_ninety_degrees():
    v = SQUARE_V.copy()
    v[3] = [0.5, 0.5, np.sqrt(0.5)]      # face 1 turned up about the diagonal by 90 degrees
    t = edge_table(SQUARE_F, 4)
    d = dihedral_angles(v, SQUARE_F, t)
    assert np.isnan(d[t.boundary]).all()
    assert d[1] == pytest.approx(90.0, abs=1e-9)
    assert feature_edges(v, SQUARE_F, 60.0, t)[1] and not feature_edges(SQUARE_V, SQUARE_F, 60.0, t)[1]


def test_box_feature_edges_are_its_twelve_sides():
    v, f = mesh_arrays(box_mesh())          # 4 vertices per side: weld them into a closed cube
    v, inv = np.unique(np.round(v, 9), axis=0, return_inverse=True)
    f = inv.reshape(-1)[f]
    t = edge_table(f, len(v))
    assert len(v) == 8 and not t.boundary.any()
    feat = feature_edges(v, f, 30.0, t)
    # every feature edge lies on two faces of the cube: both endpoints share two extreme coordinates
    ends = v[t.edges[feat]]
    on_side = ((np.abs(np.abs(ends) - 1.0) < 1e-6).all(axis=1)).sum(axis=1) >= 2
    assert on_side.all()
    lengths = np.linalg.norm(ends[:, 0] - ends[:, 1], axis=1)
    assert lengths.sum() == pytest.approx(12 * 2.0, rel=1e-6)


def test_compact_drops_unreferenced_vertices_and_keeps_geometry():
    v = np.vstack([SQUARE_V, [[5, 5, 5]]])
    f = np.array([[0, 1, 2]])
    v2, f2, kept = compact(v, f)
    assert kept.tolist() == [0, 1, 2]
    assert np.array_equal(v2[f2], v[f])


def test_carry_attributes_copies_and_blends():
    m = TriangleMesh(SQUARE_V, SQUARE_F, point_data={"s": np.array([0.0, 1.0, 2.0, 3.0]),
                                                     "label": np.array([1, 2, 3, 4], np.int32)},
                     colors=np.array([[0, 0, 0], [1, 1, 1], [1, 0, 0], [0, 1, 0]], np.float32))
    c = carry_attributes(m, np.array([3, 0]))
    assert c["point_data"]["s"].tolist() == [3.0, 0.0]
    b = carry_attributes(m, np.array([[0, 1], [2, 3]]), np.array([[0.5, 0.5], [0.25, 0.75]]))
    assert b["point_data"]["s"].tolist() == [0.5, 2.75]
    assert b["point_data"]["label"].dtype == np.int32 and b["point_data"]["label"].tolist() == [2, 4]
    assert np.allclose(b["colors"][1], [0.25, 0.75, 0.0])


def test_mesh_arrays_and_targets_reject_bad_input():
    with pytest.raises(DatasetError, match="non-finite"):
        mesh_arrays((np.array([[0, 0, np.nan], [1, 0, 0], [0, 1, 0]]), [[0, 1, 2]]))
    with pytest.raises(DatasetError, match="lie in"):
        mesh_arrays((SQUARE_V, [[0, 1, 4]]))
    with pytest.raises(DatasetError, match="integers"):
        mesh_arrays((SQUARE_V, [[0, 1, 2.5]]))
    with pytest.raises(DatasetError, match="TriangleMesh"):
        mesh_arrays(SQUARE_V)
    with pytest.raises(DatasetError, match="at least 1 face"):
        mesh_arrays((SQUARE_V, np.zeros((0, 3), int)))
    assert target_face_count(1000, target=0.1) == 100
    assert target_face_count(1000, faces=5000) == 1000
    for bad in ({"target": 0.0}, {"target": 2.0}, {"faces": 0}, {"faces": 2.5}, {"target": 0.5, "faces": 3}):
        with pytest.raises(DatasetError):
            target_face_count(1000, **bad)

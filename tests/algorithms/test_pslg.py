"""PSLG input: Triangle's .poly/.node format (numbering, markers, attributes, holes, regions, comments),
PLY with an edge element, the .poly writer's round trip, datasets with line cells, malformed files."""
from __future__ import annotations

import numpy as np
import pytest

from splatview.algorithms.core.datasets import DatasetError, PointCloud, UnstructuredGrid
from splatview.algorithms.triangulate.pslg import PSLG, pslg_from_dataset, read_pslg, write_poly
from splatview.algorithms.triangulate.quality import quality_triangulate
from splatview.assets.sites import polygon_with_holes

SQUARE_1BASED = """# a unit square with a square hole, 1-based, one attribute and markers
8 2 1 1
1 0 0 0.5 1
2 1 0 0.5 1
3 1 1 0.5 1   # trailing comment
4 0 1 0.5 1

5 0.25 0.25 0 2
6 0.75 0.25 0 2
7 0.75 0.75 0 2
8 0.25 0.75 0 2
8 1
1 1 2 1
2 2 3 1
3 3 4 1
4 4 1 1
5 5 6 2
6 6 7 2
7 7 8 2
8 8 5 2
1
1 0.5 0.5
1
1 0.1 0.1 4.0 0.01
"""


def test_read_poly_one_based_with_markers_holes_regions(tmp_path):
    f = tmp_path / "sq.poly"
    f.write_text(SQUARE_1BASED)
    g = read_pslg(f)
    assert g.vertices.shape == (8, 2) and np.array_equal(g.vertices[2], [1, 1])
    assert g.segments.tolist()[:2] == [[0, 1], [1, 2]] and g.segments.tolist()[-1] == [7, 4]
    assert g.vertex_markers.tolist() == [1] * 4 + [2] * 4
    assert g.segment_markers.tolist() == [1] * 4 + [2] * 4
    assert g.holes.tolist() == [[0.5, 0.5]]
    assert g.regions.tolist() == [[0.1, 0.1, 4.0, 0.01]]
    mesh, r = quality_triangulate(g, min_angle=25.0)
    P, T = r.points, r.triangles
    area = 0.5 * ((P[T[:, 1], 0] - P[T[:, 0], 0]) * (P[T[:, 2], 1] - P[T[:, 0], 1])
                  - (P[T[:, 1], 1] - P[T[:, 0], 1]) * (P[T[:, 2], 0] - P[T[:, 0], 0]))
    assert area.sum() == pytest.approx(1.0 - 0.25, rel=1e-12)
    assert area.max() <= 0.01 and (r.region == 4.0).all()
    assert np.array_equal(mesh.cell_data["region"], r.region)


def test_read_poly_zero_based_without_markers(tmp_path):
    f = tmp_path / "t.poly"
    f.write_text("3 2 0 0\n0 0 0\n1 1 0\n2 0 1\n3 0\n0 0 1\n1 1 2\n2 2 0\n0\n")
    g = read_pslg(f)
    assert g.segments.tolist() == [[0, 1], [1, 2], [2, 0]]
    assert len(g.holes) == 0 and len(g.regions) == 0
    assert (g.vertex_markers == 0).all()


def test_poly_with_separate_node_file(tmp_path):
    (tmp_path / "a.node").write_text("3 2 0 0\n1 0 0\n2 2 0\n3 0 2\n")
    (tmp_path / "a.poly").write_text("0 2 0 0\n3 0\n1 1 2\n2 2 3\n3 3 1\n0\n")
    g = read_pslg(tmp_path / "a.poly")
    assert g.vertices.tolist() == [[0, 0], [2, 0], [0, 2]]
    assert g.segments.tolist() == [[0, 1], [1, 2], [2, 0]]
    assert read_pslg(tmp_path / "a.node").vertices.shape == (3, 2)


def test_write_poly_round_trip(tmp_path):
    v, s, h = polygon_with_holes()
    g = PSLG(v + 1e-17 * np.pi, s, h, [[0.9, 0.1, 2.5, 0.003]], vertex_markers=np.arange(len(v)),
             segment_markers=np.arange(len(s)) % 3)
    f = tmp_path / "out.poly"
    write_poly(f, g)
    back = read_pslg(f)
    assert np.array_equal(back.vertices, g.vertices)           # repr keeps every bit
    assert np.array_equal(back.segments, g.segments)
    assert np.array_equal(back.holes, g.holes) and np.array_equal(back.regions, g.regions)
    assert np.array_equal(back.vertex_markers, g.vertex_markers)
    assert np.array_equal(back.segment_markers, g.segment_markers)
    assert not list(tmp_path.glob(".*tmp"))


def test_write_poly_missing_folder(tmp_path):
    v, s, h = polygon_with_holes()
    with pytest.raises(DatasetError, match="does not exist"):
        write_poly(tmp_path / "nope" / "x.poly", PSLG(v, s, h))


@pytest.mark.parametrize("text, match", [
    ("", r"line 1: unexpected end of file"),
    ("3 2 0 0\n0 0 0\n1 1 0\n", r"line 4: unexpected end of file \(expected vertex 2\)"),
    ("3 2 0 0\n0 0 0\n1 1 0\n2 0 x\n", r"line 4: vertex 2 coordinates: expected numbers"),
    ("3 3 0 0\n", r"line 1: dimension must be 2"),
    ("3 2 0 0\n0 0 0\n1 1 0 7\n2 0 1\n", r"line 3: vertex 1: expected 3 values"),
    ("3 2 0 0\n0 0 0\n1 1 0\n2 0 nan\n", r"line 4: vertex 2 coordinates: non-finite"),
    ("3 2 0 0\n0 0 0\n2 1 0\n3 0 1\n", r"vertex 1: vertices must be numbered consecutively"),
    ("3 2 0 0\n0 0 0\n1 1 0\n2 0 1\n1 0\n0 0 3\n", r"line 6: segment 0: end point 3 is not a vertex"),
    ("3 2 0 0\n0 0 0\n1 1 0\n2 0 1\n1 1\n0 0 1\n", r"line 6: segment 0: expected number, two end points and a"),
    ("3 2 0 0\n0 0 0\n1 1 0\n2 0 1\n-1 0\n", r"line 5: number of segments: negative count"),
    ("3 2 0 0\n0 0 0\n1 1 0\n2 0 1\n99999999 0\n", r"line 5: number of segments: count 99999999 exceeds"),
    ("3 2 0 0\n0 0 0\n1 1 0\n2 0 1\n0 0\n1\n0 0.5\n", r"line 7: hole 0: expected number, x, y"),
    ("3 2 0 0\n0 0 0\n1 1 0\n2 0 1\n0 0\n0\n1\n0 0.5 0.5\n", r"line 8: region 0: expected number"),
    ("3 2 0 0\n0 0 0\n1 1 0\n2 0 1\n0 0\n0\n0\n5 5\n", r"line 8: unexpected data after the last section"),
    ("0 2 0 0\n0 0\n0\n", r"line 1: zero vertices here and no t.node"),
])
def test_malformed_poly_names_file_and_line(tmp_path, text, match):
    f = tmp_path / "t.poly"
    f.write_text(text)
    with pytest.raises(DatasetError, match=match) as err:
        read_pslg(f)
    assert str(f) in str(err.value)


def test_missing_and_binary_files(tmp_path):
    with pytest.raises(DatasetError, match="no such file"):
        read_pslg(tmp_path / "none.poly")
    f = tmp_path / "b.poly"
    f.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(DatasetError, match="not a text file"):
        read_pslg(f)


PLY_EDGES = """ply
format ascii 1.0
comment a square with one diagonal constraint
element vertex 4
property float x
property float y
property float z
element edge 5
property int vertex1
property int vertex2
end_header
0 0 0
2 0 0
2 1 0
0 1 0
0 1
1 2
2 3
3 0
0 2
"""


def test_read_ply_with_edges(tmp_path):
    f = tmp_path / "g.ply"
    f.write_text(PLY_EDGES)
    g = read_pslg(f)
    assert g.vertices.tolist() == [[0, 0], [2, 0], [2, 1], [0, 1]]
    assert g.segments.tolist() == [[0, 1], [1, 2], [2, 3], [3, 0], [0, 2]]
    mesh, r = quality_triangulate(g, min_angle=25.0)   # the diagonal makes 26.6 degree corners
    edges = {tuple(sorted(e)) for t in r.triangles for e in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))}
    # the diagonal 0-2 is a chain of edges through points on the line y = x / 2
    on = np.flatnonzero(np.abs(r.points[:, 1] - r.points[:, 0] / 2) < 1e-12)
    chain = on[np.argsort(r.points[on, 0])]
    assert chain[0] == 0 and chain[-1] == 2
    assert all(tuple(sorted((a, b))) in edges for a, b in zip(chain[:-1], chain[1:]))


def test_read_ply_binary_with_edges(tmp_path):
    head = ("ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty double x\nproperty double y\n"
            "element edge 3\nproperty int vertex1\nproperty int vertex2\nend_header\n").encode()
    body = np.array([[0, 0], [1, 0], [0, 1]], "<f8").tobytes() + np.array([[0, 1], [1, 2], [2, 0]], "<i4").tobytes()
    f = tmp_path / "b.ply"
    f.write_bytes(head + body)
    g = read_pslg(f)
    assert g.vertices.tolist() == [[0, 0], [1, 0], [0, 1]] and g.segments.tolist() == [[0, 1], [1, 2], [2, 0]]


def test_read_ply_edge_errors(tmp_path):
    f = tmp_path / "bad.ply"
    f.write_text(PLY_EDGES.replace("0 2\n", "0 9\n"))
    with pytest.raises(DatasetError, match=r"edge 4: vertex index out of range"):
        read_pslg(f)
    f.write_text(PLY_EDGES.replace("property int vertex2", "property int v2"))
    with pytest.raises(DatasetError, match=r"line 8: element 'edge' has no scalar property 'vertex2'"):
        read_pslg(f)
    f.write_text(PLY_EDGES.replace("2 3\n", "2\n"))
    with pytest.raises(DatasetError, match=str(f)):
        read_pslg(f)


def test_pslg_from_dataset():
    v, s, _h = polygon_with_holes()
    grid = UnstructuredGrid.from_cells(np.c_[v, np.zeros(len(v))], {"line": s})
    g = pslg_from_dataset(grid)
    assert np.allclose(g.vertices, v, atol=1e-7) and np.array_equal(g.segments, s)
    pc = PointCloud(np.c_[v, np.ones(len(v))])
    g2 = pslg_from_dataset(pc)
    assert g2.vertices.shape == (len(v), 2) and g2.segments.shape == (0, 2)
    with pytest.raises(DatasetError, match="expected a Dataset"):
        pslg_from_dataset(v)


def test_pslg_arrays_are_read_only():
    v, s, h = polygon_with_holes()
    g = PSLG(v, s, h)
    with pytest.raises(ValueError):
        g.vertices[0, 0] = 5.0
    assert g.regions.shape == (0, 4)


def test_mutated_poly_files_parse_or_raise_dataset_error(tmp_path):
    """Random byte edits of a valid .poly either read or raise DatasetError (never another exception)."""
    rng = np.random.default_rng(7)
    base = SQUARE_1BASED.encode()
    f = tmp_path / "m.poly"
    alphabet = np.frombuffer(b"0123456789 .-#\nxe+", np.uint8)
    outcomes = {"ok": 0, "error": 0}
    for _ in range(300):
        b = bytearray(base)
        for _ in range(int(rng.integers(1, 4))):
            i = int(rng.integers(0, len(b)))
            op = rng.integers(0, 3)
            if op == 0:
                b[i] = int(rng.choice(alphabet))
            elif op == 1:
                del b[i]
            else:
                b.insert(i, int(rng.choice(alphabet)))
        f.write_bytes(bytes(b))
        try:
            g = read_pslg(f)
        except DatasetError as exc:
            assert str(f) in str(exc)
            outcomes["error"] += 1
        else:
            assert g.vertices.ndim == 2 and g.segments.ndim == 2
            assert ((g.segments >= 0) & (g.segments < len(g.vertices))).all()
            outcomes["ok"] += 1
    assert outcomes["ok"] > 0 and outcomes["error"] > 0

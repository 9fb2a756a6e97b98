"""Malformed mesh / point-cloud files: every one must raise DatasetError naming the file (and the line or
byte offset where one applies), quickly and without large allocations. The corpus is generated here
into tmp_path; nothing binary is committed."""
from __future__ import annotations

import time
import tracemalloc

import numpy as np
import pytest

from splatview.algorithms import io
from splatview.algorithms.core.datasets import DatasetError, PointCloud, TriangleMesh
from splatview.algorithms.io._text import scan


@pytest.fixture(autouse=True, scope="module")
def _compiled_text_scanner():
    """The time limits below are for reading; the text scanner's one-off compilation is not timed."""
    scan(b"1 2\n")

_PLY_V = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
_PLY_F = "element face 1\nproperty list uchar int vertex_indices\n"
_TRI = "0 0 0\n1 0 0\n0 1 0\n"


def _bin_ply(nv=3, order="<", body=None, extra_head=""):
    fmt = "binary_little_endian" if order == "<" else "binary_big_endian"
    head = (f"ply\nformat {fmt} 1.0\nelement vertex {nv}\nproperty float x\nproperty float y\nproperty float z\n"
            f"{extra_head}end_header\n").encode()
    if body is None:
        body = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], order + "f4").tobytes()
    return head + body


def _garbage(n, seed):
    return np.random.default_rng(seed).integers(0, 256, n, dtype=np.uint8).tobytes()


def _stl_ascii(body):
    return ("solid t\n" + body + "endsolid t\n").encode()


_FACET = "facet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 1 0 0\n  vertex 0 1 0\n endloop\nendfacet\n"

# (file name, contents, a substring the message must contain besides the file name)
CORPUS = [
    # ---- PLY
    ("empty.ply", b"", "empty"),
    ("not_ply.ply", b"hello world\n1 2 3\n", "not a PLY"),
    ("no_end_header.ply", (_PLY_V + _TRI).encode(), "end_header"),
    ("lying_vertex_count_binary.ply", _bin_ply(nv=999999999999), "999999999999"),
    ("lying_vertex_count_ascii.ply",
     (_PLY_V.replace("vertex 3", "vertex 999999999999") + "end_header\n" + _TRI).encode(),
     "999999999999"),
    ("lying_face_count_binary.ply",
     _bin_ply(extra_head="element face 4000000000\nproperty list uchar int vertex_indices\n"), "4000000000"),
    ("truncated_binary_vertices.ply", _bin_ply()[:-5], "bytes"),
    ("truncated_binary_faces.ply",
     _bin_ply(extra_head="element face 2\nproperty list uchar int vertex_indices\n")
     + b"\x03" + np.array([0, 1, 2], "<i4").tobytes() + b"\x09" + np.array([0, 1], "<i4").tobytes(),
     "byte offset"),
    ("bad_property_type.ply", (_PLY_V.replace("float z", "float128 z") + "end_header\n" + _TRI).encode(),
     "line 6"),
    ("bad_list_count_type.ply", (_PLY_V + "element face 1\nproperty list float int vertex_indices\nend_header\n"
                                 + _TRI + "3 0 1 2\n").encode(), "line 8"),
    ("missing_vertex_element.ply", b"ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\n"
                                   b"end_header\n3 0 1 2\n", "vertex"),
    ("missing_z.ply", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n",
     "'z'"),
    ("nan_ascii.ply", (_PLY_V + "end_header\n0 0 0\n1 nan 0\n0 1 0\n").encode(), "line 9"),
    ("inf_binary.ply", _bin_ply(body=np.array([[0, 0, 0], [1, 0, 0], [0, np.inf, 0]], "<f4").tobytes()),
     "byte offset"),
    ("face_index_out_of_range.ply", (_PLY_V + _PLY_F + "end_header\n" + _TRI + "3 0 1 7\n").encode(), "line 13"),
    ("face_index_negative_be.ply",
     _bin_ply(order=">", extra_head="element face 1\nproperty list uchar int vertex_indices\n",
              body=np.zeros(9, ">f4").tobytes() + b"\x03" + np.array([0, -1, 2], ">i4").tobytes()), "-1"),
    ("float32_overflow.ply", (_PLY_V + "end_header\n0 0 0\n1e39 0 0\n0 1 0\n").encode(), "line 9"),
    ("wrong_value_count.ply", (_PLY_V + "end_header\n0 0 0\n1 0\n0 1 0\n").encode(), "line 9"),
    ("non_utf8_ascii_data.ply", (_PLY_V + "end_header\n").encode() + b"0 0 0\n1 \xff\xfe 0\n0 1 0\n", "line 9"),
    ("non_ascii_header.ply",
     b"ply\nformat ascii 1.0\ncomment caf\xe9\n" + (_PLY_V[20:] + "end_header\n" + _TRI).encode(),
     "line 3"),
    ("garbage_after_magic.ply", b"ply\n" + _garbage(1000, 1), "PLY"),
    ("float_for_uchar.ply", (_PLY_V + "property uchar red\nend_header\n0 0 0 1.5\n1 0 0 2\n0 1 0 3\n").encode(),
     "line 9"),
    ("lying_list_length_ascii.ply", (_PLY_V + _PLY_F + "end_header\n" + _TRI + "9 0 1 2\n").encode(), "line 13"),
    ("two_vertex_face.ply", (_PLY_V + _PLY_F + "end_header\n" + _TRI + "2 0 1\n").encode(), "line 13"),
    ("bad_format.ply", (_PLY_V.replace("ascii", "binary_middle_endian") + "end_header\n").encode(), "line 2"),
    ("bad_element_count.ply", (_PLY_V.replace("vertex 3", "vertex three") + "end_header\n" + _TRI).encode(), "line 3"),
    ("negative_element_count.ply", (_PLY_V.replace("vertex 3", "vertex -3") + "end_header\n").encode(), "line 3"),
    ("lying_list_length_binary.ply",
     _bin_ply(extra_head="element face 2\nproperty list uchar int vertex_indices\n")
     + b"\x03" + np.array([0, 1, 2], "<i4").tobytes() + b"\xff" + np.array([0, 1, 2], "<i4").tobytes(), "byte offset"),
    ("unknown_keyword.ply", (_PLY_V + "banana split\nend_header\n" + _TRI).encode(), "line 7"),
    # ---- OBJ
    ("empty.obj", b"", "empty"),
    ("comments_only.obj", b"# nothing here\n# at all\n", "no vertices"),
    ("two_coords.obj", b"v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n", "line 2"),
    ("not_a_number.obj", b"v 0 0 0\nv 1 0 0\nv 0 abc 0\nf 1 2 3\n", "line 3"),
    ("face_out_of_range.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99\n", "line 4"),
    ("face_index_zero.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "line 4"),
    ("negative_too_far.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n", "line 4"),
    ("forward_negative.obj", b"v 0 0 0\nv 1 0 0\nf -1 -2 -3\nv 0 1 0\n", "line 3"),
    ("nan_vertex.obj", b"v 0 0 0\nv 1 NaN 0\nv 0 1 0\nf 1 2 3\n", "line 2"),
    ("float32_overflow.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 -1e300\nf 1 2 3\n", "line 3"),
    ("inf_vertex.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 -inf\nf 1 2 3\n", "line 3"),
    ("binary_garbage.obj", _garbage(4096, 2) + b"\x00", "binary"),
    ("non_utf8.obj", b"v 0 0 0\nv 1 0 0\nv 0 \xe9 0\nf 1 2 3\n", "line 3"),
    ("bad_corner.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1/1/1 2 3\n", "line 4"),
    ("short_face.obj", b"v 0 0 0\nv 1 0 0\nf 1 2\n", "line 3"),
    ("bad_normal_index.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//2 3//1\n", "line 5"),
    # ---- OFF
    ("empty.off", b"", "empty"),
    ("no_header.off", b"3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "OFF"),
    ("lying_counts.off", b"OFF\n999999999999 1 0\n0 0 0\n", "999999999999"),
    ("bad_counts.off", b"OFF\nthree one zero\n", "line 2"),
    ("face_out_of_range.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", "line 6"),
    ("nan.off", b"OFF\n# c\n3 1 0\n0 0 0\n1 0 nan\n0 1 0\n3 0 1 2\n", "line 5"),
    ("short_face_line.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n", "line 6"),
    ("vertex_columns.off", b"OFF\n3 1 0\n0 0 0\n1 0\n0 1 0\n3 0 1 2\n", "line 4"),
    ("binary_garbage.off", b"OFF\n" + _garbage(2000, 3), "OFF"),
    ("fractional_index.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1.5 2\n", "line 6"),
    # ---- STL
    ("empty.stl", b"", "empty"),
    ("short_garbage.stl", _garbage(50, 4), "not an STL"),
    ("truncated_binary.stl", (b"\0" * 80 + np.uint32(2).tobytes() + b"\0" * 60), "byte offset 80"),
    ("lying_count_binary.stl", (b"\0" * 80 + np.uint32(4000000000).tobytes() + b"\0" * 100), "4000000000"),
    ("nan_binary.stl", b"\0" * 80 + np.uint32(1).tobytes()
     + np.array([0, 0, 1, 0, 0, 0, 1, 0, 0, np.nan, 1, 0], "<f4").tobytes() + b"\0\0", "byte offset"),
    ("ascii_missing_endloop.stl", _stl_ascii(_FACET.replace(" endloop\n", "")), "line 7"),
    ("ascii_four_vertices.stl", _stl_ascii(_FACET.replace("  vertex 0 1 0\n", "  vertex 0 1 0\n  vertex 1 1 0\n")),
     "line 7"),
    ("ascii_not_a_number.stl", _stl_ascii(_FACET.replace("vertex 1 0 0", "vertex 1 zero 0")), "line 5"),
    ("ascii_truncated.stl", _stl_ascii(_FACET)[:60], "line 5"),
    ("ascii_ends_inside_facet.stl", b"solid t\nfacet normal 0 0 1\n outer loop\n  vertex 0 0 0\n", "inside a facet"),
    ("ascii_nan.stl", _stl_ascii(_FACET.replace("vertex 0 1 0", "vertex 0 inf 0")), "line 6"),
    # ---- XYZ / PTS
    ("empty.xyz", b"", "empty"),
    ("blank.xyz", b"\n\n  \n", "no data"),
    ("ragged.xyz", b"0 0 0\n1 2 3\n4 5\n", "line 3"),
    ("nan.xyz", b"0 0 0\n1 nan 3\n", "line 2"),
    ("not_a_number.xyz", b"0 0 0\n1 2 x3\n", "line 2"),
    ("five_columns.xyz", b"0 0 0 0 0\n", "line 1"),
    ("lying_count.pts", b"1000000000\n1 2 3\n", "1000000000"),
    ("binary_garbage.xyz", _garbage(3000, 5), "xyz"),
    ("non_utf8.xyz", b"0 0 0\n1 \xff 3\n", "line 2"),
    ("bad_color.xyz", b"0 0 0 0 0 1 300 0 0\n", "color"),
    # ---- integers written as something else: refused, not rounded
    ("plus_index.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 +3\n", "line 4"),
    ("exponent_index.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3e0\n", "line 4"),
    ("underscore_coordinate.obj", b"v 0 0 0\nv 1 0 0\nv 0 1_0 0\nf 1 2 3\n", "line 3"),
    ("exponent_index.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2e0\n", "line 6: vertex index: '2e0' is not"),
    ("decimal_count.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3.0 0 1 2\n", "'3.0' is not an integer"),
    ("exponent_index_ascii.ply", (_PLY_V + _PLY_F + "end_header\n" + _TRI + "3 0 1 2e0\n").encode(),
     "line 13: element 'face' property 'vertex_indices': '2e0' is not an integer"),
    ("plus_count_ascii.ply", (_PLY_V + _PLY_F + "end_header\n" + _TRI + "+3 0 1 2\n").encode(), "'+3'"),
    ("exponent_color_ascii.ply", (_PLY_V + "property uchar red\nend_header\n0 0 0 7\n1 0 0 2e0\n0 1 0 9\n").encode(),
     "line 10: element 'vertex' property 'red': '2e0' is not an integer"),
]


@pytest.mark.parametrize("name,content,needle", CORPUS, ids=[c[0] for c in CORPUS])
def test_malformed_raises_dataset_error(tmp_path, name, content, needle):
    p = tmp_path / name
    p.write_bytes(content)
    lying = "lying" in name or "garbage" in name
    if lying:
        tracemalloc.start()
    t0 = time.perf_counter()
    try:
        with pytest.raises(DatasetError) as ei:
            io.read(p)
    finally:
        dt = time.perf_counter() - t0
        if lying:
            _, peak = tracemalloc.get_traced_memory()
            tracemalloc.stop()
    msg = str(ei.value)
    assert name in msg, msg
    assert needle.lower() in msg.lower(), msg
    assert dt < 2.0, dt
    if lying:
        assert peak < 100 * 1024**2, peak


def test_corpus_size():
    assert len(CORPUS) >= 20
    assert {n.rsplit(".", 1)[1] for n, _, _ in CORPUS} == {"ply", "obj", "off", "stl", "xyz", "pts"}


# ----------------------------------------------------------------------------- fuzzing valid files


def _valid_files(tmp_path):
    rng = np.random.default_rng(7)
    m = TriangleMesh(rng.normal(size=(30, 3)), np.array([rng.choice(30, 3, replace=False) for _ in range(40)]),
                     normals=rng.normal(size=(30, 3)), colors=rng.integers(0, 256, (30, 3)).astype(np.uint8),
                     cell_data={"c": rng.random(40)})
    pc = PointCloud(rng.normal(size=(30, 3)), radii=rng.random(30), point_data={"s": rng.random(30)})
    out = []
    for name, ds, opts in [("a.ply", m, {}), ("b.ply", m, {"ascii": True}), ("c.ply", pc, {"byte_order": ">"}),
                           ("d.obj", m, {}), ("e.off", m, {}), ("f.stl", m, {}), ("g.stl", m, {"ascii": True}),
                           ("h.xyz", pc, {})]:
        out.append(io.write(tmp_path / name, ds, **opts))
    return out


def test_truncated_and_corrupted_valid_files(tmp_path):
    """Every truncation or random byte corruption of a valid file either reads or raises DatasetError
    naming the file: never another exception type."""
    rng = np.random.default_rng(11)
    for src in _valid_files(tmp_path):
        data = src.read_bytes()
        variants = [data[:k] for k in sorted(set(rng.integers(1, len(data), 25).tolist()))]
        for _ in range(25):
            b = bytearray(data)
            for pos in rng.integers(0, len(b), 3):
                b[pos] = int(rng.integers(0, 256))
            variants.append(bytes(b))
        for i, v in enumerate(variants):
            p = tmp_path / f"fuzz{i}_{src.name}"
            p.write_bytes(v)
            t0 = time.perf_counter()
            try:
                io.read(p)
            except DatasetError as exc:
                assert p.name in str(exc), str(exc)
            assert time.perf_counter() - t0 < 2.0
            p.unlink()


def test_binary_ply_list_length_past_the_end(tmp_path):
    """A face list claiming 4e9 indices in a 216-byte file: a DatasetError with the byte offset, fast."""
    import time

    from splatview.algorithms import io
    from splatview.algorithms.core.datasets import DatasetError
    head = (b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            b"property float z\nelement face 1\nproperty list uint int vertex_indices\nend_header\n")
    body = np.zeros(9, "<f4").tobytes() + np.array([4_000_000_000], "<u4").tobytes() + b"\0" * 8
    p = tmp_path / "hugelist.ply"
    p.write_bytes(head + body)
    t = time.perf_counter()
    with pytest.raises(DatasetError, match=r"hugelist.ply: byte offset \d+: .*list length 4000000000 runs past"):
        io.read(p)
    assert time.perf_counter() - t < 1.0

"""Mesh and point-cloud formats (PLY, OBJ, OFF, STL, XYZ/PTS): round trips, hand-written files with
known contents, atomic writes and the real data sets from ../shared/data."""
from __future__ import annotations

import os
import re
import time

import numpy as np
import pytest

from splatview.algorithms import io
from splatview.algorithms.core.datasets import DatasetError, PointCloud, TriangleMesh, colors_to_float
from splatview.algorithms.io import ply as ply_mod

RNG = np.random.default_rng(1234)


def _cloud(n=500, extras=True):
    pd = {}
    if extras:
        pd = {"confidence": RNG.random(n), "label": RNG.integers(-5, 100, n).astype(np.int32),
              "sh": RNG.random((n, 3)).astype(np.float32), "flag": RNG.integers(0, 2, n).astype(np.uint8)}
    return PointCloud(RNG.normal(size=(n, 3)), normals=RNG.normal(size=(n, 3)), radii=RNG.random(n),
                      colors=RNG.integers(0, 256, (n, 4)).astype(np.uint8), point_data=pd)


def _mesh(nv=60, nf=100, normals=True):
    faces = np.array([RNG.choice(nv, 3, replace=False) for _ in range(nf)], np.int32)
    return TriangleMesh(RNG.normal(size=(nv, 3)), faces,
                        normals=RNG.normal(size=(nv, 3)) if normals else None,
                        colors=RNG.integers(0, 256, (nv, 3)).astype(np.uint8),
                        point_data={"temp": RNG.random(nv).astype(np.float32)},
                        cell_data={"region": RNG.integers(0, 7, nf).astype(np.int32), "q": RNG.random(nf),
                                   "uv": RNG.random((nf, 2)).astype(np.float32)})


def _eq(a, b):
    assert a is not None and b is not None
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


# ----------------------------------------------------------------------------- PLY


@pytest.mark.parametrize("opts", [{}, {"byte_order": ">"}, {"ascii": True}], ids=["binary_le", "binary_be", "ascii"])
def test_ply_cloud_round_trip(tmp_path, opts):
    pc = _cloud()
    p = io.write(tmp_path / "c.ply", pc, **opts)
    head = p.read_bytes()[:80]
    want = {"": b"binary_little_endian", ">": b"binary_big_endian"}.get(opts.get("byte_order", ""), b"")
    assert (b"format ascii" if opts.get("ascii") else want) in head
    q = io.read(p)
    assert isinstance(q, PointCloud)
    for k in ("points", "normals", "radii", "colors"):
        _eq(getattr(q, k), getattr(pc, k))
    assert q.colors.dtype == np.uint8
    assert set(q.point_data) == set(pc.point_data)
    for k, v in pc.point_data.items():
        _eq(q.point_data[k], v)
    assert q.point_data["sh"].shape == (500, 3)


@pytest.mark.parametrize("opts", [{}, {"byte_order": ">"}, {"ascii": True}], ids=["binary_le", "binary_be", "ascii"])
def test_ply_mesh_round_trip(tmp_path, opts):
    m = _mesh()
    q = io.read(io.write(tmp_path / "m.ply", m, **opts))
    assert isinstance(q, TriangleMesh)
    for k in ("points", "faces", "normals", "colors"):
        _eq(getattr(q, k), getattr(m, k))
    for k in ("region", "q", "uv"):
        _eq(q.cell_data[k], m.cell_data[k])
    _eq(q.point_data["temp"], m.point_data["temp"])


def test_ply_hand_written_ascii_polygons_and_skipped_element(tmp_path):
    text = """ply
format ascii 1.0
comment a quad and a pentagon, an unknown element in between
element vertex 6
property float x
property float y
property float z
property uchar red
property uchar green
property uchar blue
property float radius
property float intensity
element edge 2
property int vertex1
property int vertex2
element face 2
property list uchar int vertex_indices
property int material
end_header
0 0 0 255 0 0 0.5 1
1 0 0 0 255 0 0.5 2
1 1 0 0 0 255 0.5 3
0 1 0 10 20 30 0.5 4
2 0 0 1 2 3 0.25 5
2 1 0 4 5 6 0.25 6
0 1
1 2
4 0 1 2 3 7
5 1 4 5 2 3 9
"""
    p = tmp_path / "poly.ply"
    p.write_text(text)
    m = io.read(p)
    assert isinstance(m, TriangleMesh)
    _eq(m.faces, [[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2], [1, 2, 3]])
    _eq(m.cell_data["material"], [7, 7, 9, 9, 9])
    _eq(m.colors[3], [10, 20, 30])
    _eq(m.point_data["intensity"], [1, 2, 3, 4, 5, 6])
    _eq(m.point_data["radius"], [0.5] * 4 + [0.25] * 2)


def test_ply_binary_variable_polygons(tmp_path):
    # binary file with mixed polygon sizes built by hand: triangle + quad, big-endian, ushort count
    head = (b"ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty double x\nproperty double y\n"
            b"property double z\nelement face 2\nproperty list ushort uint vertex_index\nproperty float w\n"
            b"end_header\n")
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], ">f8").tobytes()
    f = (np.array([3], ">u2").tobytes() + np.array([0, 1, 2], ">u4").tobytes() + np.array([1.5], ">f4").tobytes()
         + np.array([4], ">u2").tobytes() + np.array([0, 1, 2, 3], ">u4").tobytes() + np.array([2.5], ">f4").tobytes())
    p = tmp_path / "b.ply"
    p.write_bytes(head + v + f)
    m = io.read(p)
    _eq(m.faces, [[0, 1, 2], [0, 1, 2], [0, 2, 3]])
    _eq(m.cell_data["w"], [1.5, 2.5, 2.5])


def test_ply_1m_points_speed(tmp_path):
    n = 1_000_000
    pc = PointCloud(RNG.random((n, 3)), normals=RNG.random((n, 3)),
                    colors=RNG.integers(0, 256, (n, 3)).astype(np.uint8))
    t0 = time.perf_counter()
    p = io.write(tmp_path / "big.ply", pc)
    t1 = time.perf_counter()
    q = io.read(p)
    t2 = time.perf_counter()
    _eq(q.points, pc.points)
    _eq(q.colors, pc.colors)
    assert t1 - t0 < 5 and t2 - t1 < 5, (t1 - t0, t2 - t1)  # ~0.2 s each on a quiet machine


def test_ply_options(tmp_path):
    with pytest.raises(DatasetError, match="byte_order"):
        io.write(tmp_path / "x.ply", _cloud(5, False), byte_order="middle")


# ----------------------------------------------------------------------------- OBJ


def test_obj_negative_indices_polygons_and_normals(tmp_path):
    text = """# comment
mtllib x.mtl
o thing
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vt 0 0
vn 0 0 1
g group
usemtl red
s 1
f -4/1/1 -3/1/1 -2/1/1 -1/1/1
v 2 0 0
f 2//1 5//1 3//1
"""
    p = tmp_path / "q.obj"
    p.write_text(text)
    m = io.read(p)
    _eq(m.points, [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0]])
    _eq(m.faces, [[0, 1, 2], [0, 2, 3], [1, 4, 2]])
    _eq(m.normals, [[0, 0, 1]] * 5)


def test_obj_inconsistent_normals_dropped(tmp_path):
    p = tmp_path / "n.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvn 0 0 1\nvn 0 0 -1\nf 1//1 2//1 3//1\nf 2//2 4//2 3//2\n")
    m = io.read(p)
    assert m.normals is None and m.n_faces == 2


def test_obj_round_trip(tmp_path):
    m = _mesh()
    q = io.read(io.write(tmp_path / "m.obj", m))
    for k in ("points", "faces", "normals"):
        _eq(getattr(q, k), getattr(m, k))
    np.testing.assert_allclose(q.colors, colors_to_float(m.colors), atol=1e-7)
    pc = PointCloud(RNG.random((40, 3)))
    q = io.read(io.write(tmp_path / "p.obj", pc))
    assert isinstance(q, PointCloud)
    _eq(q.points, pc.points)


# ----------------------------------------------------------------------------- OFF


def test_off_variants(tmp_path):
    p = tmp_path / "c.off"
    p.write_text("# leading comment\nCOFF\n# counts follow\n4 2 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255 # c\n"
                 "1 1 0 0 0 255 255\n0 1 0 9 9 9 128\n\n4 0 1 2 3 1 0 0\n3 0 1 3\n")
    m = io.read(p)
    _eq(m.faces, [[0, 1, 2], [0, 2, 3], [0, 1, 3]])
    _eq(m.colors[3], [9, 9, 9, 128])
    assert m.colors.dtype == np.uint8
    p2 = tmp_path / "n.off"
    p2.write_text("NOFF 3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n")
    m2 = io.read(p2)
    _eq(m2.normals, [[0, 0, 1]] * 3)


@pytest.mark.parametrize("normals", [False, True])
def test_off_round_trip(tmp_path, normals):
    m = _mesh(normals=normals)
    q = io.read(io.write(tmp_path / "m.off", m))
    for k in ("points", "faces", "colors"):
        _eq(getattr(q, k), getattr(m, k))
    if normals:
        _eq(q.normals, m.normals)


# ----------------------------------------------------------------------------- STL


@pytest.mark.parametrize("ascii", [False, True])
def test_stl_round_trip(tmp_path, ascii):
    m = _mesh(normals=False)
    used = np.unique(m.faces)
    p = io.write(tmp_path / "m.stl", m, ascii=ascii)
    size = p.stat().st_size
    if not ascii:
        assert size == 84 + 50 * m.n_faces
    else:
        assert p.read_bytes().startswith(b"solid")
    q = io.read(p, face_normals=True)
    assert q.n_faces == m.n_faces and q.n_points == len(used)  # duplicates merged, unused vertices gone
    _eq(q.points[q.faces], m.points[m.faces])
    np.testing.assert_allclose(q.cell_data["normal"], m.face_normals(), atol=1e-6)


def test_stl_binary_starting_with_solid(tmp_path):
    m = TriangleMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], [[0, 1, 2], [1, 3, 2]])
    p = io.write(tmp_path / "s.stl", m)
    data = bytearray(p.read_bytes())
    data[:10] = b"solid fake"
    p.write_bytes(bytes(data))
    q = io.read(p)
    _eq(q.points, m.points)
    _eq(q.faces, m.faces)


# ----------------------------------------------------------------------------- XYZ / PTS


def test_xyz_round_trip(tmp_path):
    pc = PointCloud(RNG.normal(size=(300, 3)), normals=RNG.normal(size=(300, 3)),
                    colors=RNG.integers(0, 256, (300, 3)).astype(np.uint8), radii=RNG.random(300),
                    point_data={"v": RNG.random(300)})
    q = io.read(io.write(tmp_path / "c.xyz", pc))
    for k in ("points", "normals", "colors", "radii"):
        _eq(getattr(q, k), getattr(pc, k))
    _eq(q.point_data["v"], pc.point_data["v"])
    pc2 = PointCloud(RNG.normal(size=(10, 3)), colors=RNG.integers(0, 256, (10, 3)).astype(np.uint8))
    q2 = io.read(io.write(tmp_path / "d.xyz", pc2))
    assert q2.normals is None
    _eq(q2.colors, pc2.colors)


def test_xyz_plain_columns(tmp_path):
    p = tmp_path / "a.xyz"
    p.write_text("0 0 0\n1,2,3\n\n4 5 6  # tail comment\n")
    _eq(io.read(p).points, [[0, 0, 0], [1, 2, 3], [4, 5, 6]])
    p9 = tmp_path / "b.xyz"
    p9.write_text("0 0 0 0 0 1 255 0 0\n1 1 1 0 1 0 0 128 0\n")
    q = io.read(p9)
    _eq(q.normals, [[0, 0, 1], [0, 1, 0]])
    _eq(q.colors, [[255, 0, 0], [0, 128, 0]])
    pts = tmp_path / "c.pts"
    pts.write_text("2\n0 0 0 -5 10 20 30\n1 1 1 7 40 50 60\n")
    q = io.read(pts)
    _eq(q.colors, [[10, 20, 30], [40, 50, 60]])
    _eq(q.point_data["intensity"], [-5, 7])


# ----------------------------------------------------------------------------- atomic writes


class _FailingFile:
    """Writes the first few bytes it is given, then fails like a full disk."""

    def __init__(self, f):
        self.f = f

    def write(self, data):
        self.f.write(data[:10])
        raise OSError("No space left on device")

    def __getattr__(self, name):
        return getattr(self.f, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.f.close()


@pytest.mark.parametrize("ext,opts", [(".ply", {}), (".ply", {"ascii": True}), (".obj", {}), (".off", {}),
                                      (".stl", {}), (".stl", {"ascii": True}), (".xyz", {})])
def test_failed_write_leaves_target_untouched(tmp_path, ext, opts, monkeypatch):
    target = tmp_path / f"keep{ext}"
    target.write_bytes(b"old contents")
    m = _mesh(normals=True)
    import splatview.algorithms.io._atomic as atomic_mod
    real = os.fdopen
    monkeypatch.setattr(atomic_mod.os, "fdopen", lambda *a, **k: _FailingFile(real(*a, **k)))
    with pytest.raises(DatasetError, match=f"keep{re.escape(ext)}: write failed .No space"):
        io.write(target, m, **opts)
    monkeypatch.undo()
    assert target.read_bytes() == b"old contents"
    assert sorted(os.listdir(tmp_path)) == [target.name]  # no temp file left behind
    io.write(target, m, **opts)  # and a good write replaces it
    assert io.read(target).n_points > 0


def test_unstorable_attribute_fails_atomically(tmp_path, monkeypatch):
    target = tmp_path / "keep.ply"
    target.write_bytes(b"old")
    pc = PointCloud(np.zeros((3, 3)), point_data={"big": np.array([0, 1, 2**40], np.int64)})
    with pytest.raises(DatasetError, match="32-bit"):
        io.write(target, pc)
    assert target.read_bytes() == b"old"

    def half(f, *a, **k):  # the header and part of the body are written, then it fails
        f.write(b"ply\nformat ascii 1.0\n")
        raise OSError("no space left on device")

    monkeypatch.setattr(ply_mod, "_write_body", half)
    with pytest.raises(DatasetError, match="keep.ply: write failed"):
        io.write(target, _cloud(10))
    assert target.read_bytes() == b"old"
    assert sorted(os.listdir(tmp_path)) == ["keep.ply"]


# ----------------------------------------------------------------------------- real data


@pytest.mark.parametrize("name,nv,nf,lo,hi", [
    ("stanford-bunny.obj", 35947, 69451, (-0.09469, 0.032987, -0.061874), (0.061009, 0.187321, 0.0588)),
    ("fandisk.obj", 6475, 12946, (0, 12.6055, -2.68026), (4.8279, 17.85, 0)),
    ("spot.obj", 2930, 5856, (-0.471552, -0.736784, -0.668909), (0.471552, 0.953646, 1.049)),
    ("rocker-arm.obj", 10044, 20088, (-0.151733, -0.257456, -0.5), (0.151733, 0.257456, 0.5)),
    ("cow.obj", 2903, 5804, (-4.445835, -3.637036, -1.701405), (5.998088, 2.75972, 1.701405)),
])
def test_real_obj(shared_data, name, nv, nf, lo, hi):
    t0 = time.perf_counter()
    m = io.read(shared_data / name)
    dt = time.perf_counter() - t0
    assert isinstance(m, TriangleMesh)
    assert (m.n_points, m.n_faces) == (nv, nf)
    np.testing.assert_allclose(m.bounds, [lo, hi], atol=1e-6)
    assert m.normals is None
    assert dt < 3.0, dt  # bunny ~0.1 s here


def test_real_bunny_unreferenced_vertices_via_stl(shared_data, tmp_path):
    m = io.read(shared_data / "stanford-bunny.obj")
    q = io.read(io.write(tmp_path / "b.stl", m))
    assert q.n_points == 35947 - 1113  # README: 1,113 vertices are not referenced by any face
    assert q.n_faces == 69451


def test_real_bun045_ply(shared_data):
    t0 = time.perf_counter()
    pc = io.read(shared_data / "bun045.ply")
    dt = time.perf_counter() - t0
    assert isinstance(pc, PointCloud)
    assert pc.n_points == 40097
    assert pc.normals is None and pc.colors is None and pc.radii is None and not pc.point_data
    np.testing.assert_allclose(pc.bounds, [(-0.06325, 0.0342091, -0.0451653), (0.084, 0.187639, 0.0935233)], atol=1e-6)
    assert dt < 3.0, dt


def test_real_bun045_binary_round_trip_with_range_grid(shared_data, tmp_path):
    """A binary copy of bun045 (including its range_grid element of 0/1-length lists, before the
    vertices) reads back the same points: the skipped list element is walked correctly."""
    pc = io.read(shared_data / "bun045.ply")
    grid = np.zeros(204800, np.int64)
    grid[RNG.choice(204800, pc.n_points, replace=False)] = 1
    head = (b"ply\nformat binary_little_endian 1.0\nelement range_grid 204800\n"
            b"property list uchar int vertex_indices\nelement vertex %d\nproperty float x\nproperty float y\n"
            b"property float z\nend_header\n" % pc.n_points)
    parts = bytearray()
    k = 0
    for g in grid:
        if g:
            parts += b"\x01" + np.int32(k).tobytes()
            k += 1
        else:
            parts += b"\x00"
    p = tmp_path / "bun_bin.ply"
    p.write_bytes(head + bytes(parts) + pc.points.astype("<f4").tobytes())
    q = io.read(p)
    _eq(q.points, pc.points)


# ----------------------------------------------------------------------------- cross-check with plyfile


@pytest.mark.parametrize("text,order", [(True, "="), (False, "<"), (False, ">")], ids=["ascii", "le", "be"])
def test_ply_against_plyfile(tmp_path, text, order):
    plyfile = pytest.importorskip("plyfile")
    n = 50
    v = np.zeros(n, [("x", "f4"), ("y", "f4"), ("z", "f4"), ("nx", "f4"), ("ny", "f4"), ("nz", "f4"),
                     ("red", "u1"), ("green", "u1"), ("blue", "u1"), ("quality", "f8"), ("scale", "f4")])
    for k in ("x", "y", "z", "nx", "ny", "nz", "quality", "scale"):
        v[k] = RNG.random(n)
    for k in ("red", "green", "blue"):
        v[k] = RNG.integers(0, 256, n)
    polys = [RNG.choice(n, int(RNG.integers(3, 7)), replace=False).astype(np.int32) for _ in range(30)]
    f = np.empty(30, [("vertex_indices", object), ("mat", "i2")])
    f["vertex_indices"] = polys
    f["mat"] = np.arange(30)
    p = tmp_path / "pf.ply"
    plyfile.PlyData([plyfile.PlyElement.describe(v, "vertex"), plyfile.PlyElement.describe(f, "face")],
                    text=text, byte_order=order).write(str(p))
    m = io.read(p)
    _eq(m.points, np.stack([v["x"], v["y"], v["z"]], 1))
    _eq(m.normals, np.stack([v["nx"], v["ny"], v["nz"]], 1))
    _eq(m.colors, np.stack([v["red"], v["green"], v["blue"]], 1))
    _eq(m.point_data["quality"], v["quality"])
    _eq(m.point_data["radius"], v["scale"])
    tris = [(q[0], q[i], q[i + 1]) for q in polys for i in range(1, len(q) - 1)]
    _eq(m.faces, tris)
    if order != ">":  # plyfile writes scalars of list elements in native order even in big-endian files
        _eq(m.cell_data["mat"], [k for k, q in enumerate(polys) for _ in range(len(q) - 2)])
    # and plyfile reads what we write
    out = io.write(tmp_path / "ours.ply", m, ascii=text, byte_order=">" if order == ">" else "<")
    d = plyfile.PlyData.read(str(out))
    _eq(d["vertex"]["x"], v["x"])
    _eq(d["vertex"]["quality"], v["quality"])
    _eq(np.stack(d["face"]["vertex_indices"]), tris)


def test_atomic_write_gives_normal_permissions(tmp_path):
    """Written files get 0666 minus the umask (not mkstemp's 0600); an existing file keeps its mode."""
    import os

    from splatview.algorithms import io
    from splatview.algorithms.core.datasets import PointCloud
    pc = PointCloud(np.zeros((3, 3)))
    mask = os.umask(0o022)
    try:
        p = io.write(tmp_path / "a.ply", pc)
        assert (p.stat().st_mode & 0o777) == 0o644
        os.chmod(p, 0o640)
        io.write(p, pc)
        assert (p.stat().st_mode & 0o777) == 0o640
    finally:
        os.umask(mask)

"""Round trips and real data for the volume / VTK XML formats (NRRD, MetaImage, NIfTI, raw, VTK XML).

Truth comes from the constructed arrays (round trips) or from independent decoding with plain numpy /
struct / gzip of the files (real data), never from the readers under test.
"""
from __future__ import annotations

import gzip
import struct
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from splatview.algorithms import io
from splatview.algorithms.core.datasets import (
    DatasetError,
    ImageData,
    PointCloud,
    RectilinearGrid,
    StructuredGrid,
    TriangleMesh,
    UnstructuredGrid,
)
from splatview.algorithms.io import nifti

RNG = np.random.default_rng(42)
DIMS = (5, 6, 7)


def _image(dtype=np.int16, comps=None, times=None, name="density"):
    shape = DIMS + ((len(times),) if times is not None else ()) + ((comps,) if comps else ())
    if np.dtype(dtype).kind == "f":
        a = RNG.normal(size=shape).astype(dtype)
    else:
        info = np.iinfo(dtype)
        a = RNG.integers(max(info.min, -30000), min(info.max, 30000), size=shape, endpoint=True).astype(dtype)
    return ImageData(DIMS, (1.5, -2.0, 3.25), (0.5, 0.25, 2.0), point_data={name: a}, times=times), a


def _same_geometry(a: ImageData, b: ImageData):
    assert b.dims == a.dims
    np.testing.assert_allclose(b.spacing, a.spacing, rtol=1e-6)
    np.testing.assert_allclose(b.origin, a.origin, rtol=1e-6)


# ----------------------------------------------------------------------------- NRRD


@pytest.mark.parametrize("encoding", ["raw", "gzip", "ascii"])
@pytest.mark.parametrize("dtype", [np.uint8, np.int16, np.uint16, np.int32, np.float32, np.float64])
def test_nrrd_round_trip(tmp_path, encoding, dtype):
    ds, a = _image(dtype)
    p = tmp_path / "v.nrrd"
    io.write(p, ds, encoding=encoding)
    assert p.read_bytes().startswith(b"NRRD000")
    assert f"encoding: {encoding}".encode() in p.read_bytes()[:1000]
    back = io.read(p)
    _same_geometry(ds, back)
    assert list(back.point_data) == ["density"]  # content: keeps the name
    got = back.point_data["density"]
    assert got.dtype == np.dtype(dtype)
    np.testing.assert_array_equal(got, a)


def test_nrrd_vector_and_time_round_trip(tmp_path):
    times = [0.0, 0.5, 1.0, 1.5]
    ds, a = _image(np.float32, comps=3, times=times, name="velocity")
    p = tmp_path / "vt.nrrd"
    io.write(p, ds, encoding="gzip")
    back = io.read(p)
    _same_geometry(ds, back)
    np.testing.assert_allclose(back.times, times)
    np.testing.assert_array_equal(back.point_data["velocity"], a)


def test_nrrd_time_axis_round_trip(tmp_path):
    times = [10.0, 12.5, 15.0]
    ds, a = _image(np.int16, times=times)
    p = tmp_path / "t.nrrd"
    io.write(p, ds)
    back = io.read(p)
    assert back.times is not None and back.n_times == 3
    np.testing.assert_allclose(back.times, times)
    assert back.point_data["density"].shape == DIMS + (3,)
    np.testing.assert_array_equal(back.point_data["density"], a)
    np.testing.assert_array_equal(back.point_data["density"][2, 3, 4, 1], a[2, 3, 4, 1])


def _write_nhdr(tmp_path, header: str, files: dict[str, bytes]):
    for n, b in files.items():
        (tmp_path / n).write_bytes(b)
    p = tmp_path / "h.nhdr"
    p.write_text(header)
    return p


def test_nhdr_detached_big_endian_and_spacing(tmp_path):
    a = np.arange(4 * 3 * 2, dtype=">u2").reshape((4, 3, 2), order="F")
    p = _write_nhdr(tmp_path, "NRRD0004\ntype: unsigned short\ndimension: 3\nsizes: 4 3 2\n"
                    "spacings: 0.5 2 3\nendian: big\nencoding: raw\ndata file: d.raw\n",
                    {"d.raw": a.reshape(-1, order="F").tobytes()})
    back = io.read(p)
    assert back.dims == (4, 3, 2)
    np.testing.assert_allclose(back.spacing, [0.5, 2, 3])
    np.testing.assert_array_equal(back.point_data["scalars"], a.astype(np.uint16))


def test_nhdr_list_and_space_directions(tmp_path):
    a = RNG.integers(0, 255, (3, 4, 2)).astype(np.uint8)
    files = {f"s{k}.bin": a[:, :, k].reshape(-1, order="F").tobytes() for k in range(2)}
    p = _write_nhdr(tmp_path, "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 3 4 2\nspace: RAS\n"
                    "space directions: (0.5,0,0) (0,-2,0) (0,0,3)\nspace origin: (10,20,30)\n"
                    "encoding: raw\ndata file: LIST\ns0.bin\ns1.bin\n", files)
    back = io.read(p)
    # a negative direction is flipped into place: same world points, positive spacing
    np.testing.assert_allclose(back.spacing, [0.5, 2, 3])
    np.testing.assert_allclose(back.origin, [10, 20 - 3 * 2, 30])
    np.testing.assert_array_equal(back.point_data["scalars"], a[:, ::-1, :])


def test_nrrd_oblique_directions(tmp_path):
    c = np.sqrt(0.5)
    p = tmp_path / "o.nrrd"
    p.write_bytes(f"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nspace dimension: 3\n"
                  f"space directions: ({c},{c},0) (-{c},{c},0) (0,0,2)\nencoding: raw\n\n".encode() + bytes(8))
    with pytest.warns(UserWarning, match="not axis-aligned"):
        back = io.read(p)
    np.testing.assert_allclose(back.spacing, [1, 1, 2])
    with pytest.raises(DatasetError, match="o.nrrd"):
        io.read(p, oblique="error")


def test_nrrd_leading_vector_axis_by_size(tmp_path):
    a = RNG.random((3, 4, 5, 6)).astype("<f4")  # file order: component fastest
    p = tmp_path / "vec.nrrd"
    p.write_bytes(b"NRRD0004\ntype: float\ndimension: 4\nsizes: 3 4 5 6\nendian: little\nencoding: raw\n\n"
                  + a.reshape(-1, order="F").tobytes())
    back = io.read(p)
    assert back.dims == (4, 5, 6) and back.times is None
    np.testing.assert_array_equal(back.point_data["scalars"], np.moveaxis(a, 0, -1))


# ----------------------------------------------------------------------------- NIfTI


@pytest.mark.parametrize("ext", [".nii", ".nii.gz"])
@pytest.mark.parametrize("order", ["<", ">"])
@pytest.mark.parametrize("dtype", [np.uint8, np.int8, np.int16, np.uint16, np.int32, np.float32, np.float64])
def test_nifti_round_trip_byte_orders(tmp_path, ext, order, dtype):
    ds, a = _image(dtype)
    p = tmp_path / f"v{ext}"
    io.write(p, ds, byte_order=order)
    raw = p.read_bytes()
    if ext == ".nii.gz":
        assert raw[:2] == b"\x1f\x8b"
        raw = gzip.decompress(raw)
    other = ">" if order == "<" else "<"
    assert struct.unpack(order + "i", raw[:4])[0] == 348
    assert struct.unpack(other + "i", raw[:4])[0] != 348
    assert raw[344:348] == b"n+1\x00"
    # independent decode of the data block
    vox = int(struct.unpack(order + "f", raw[108:112])[0])
    flat = np.frombuffer(raw, np.dtype(dtype).newbyteorder(order), a.size, vox)
    np.testing.assert_array_equal(flat.reshape(DIMS, order="F"), a)
    back = io.read(p)
    _same_geometry(ds, back)
    assert nifti.header_info(p)["byte_order"] == order
    got = back.point_data["density"]
    assert got.dtype == np.dtype(dtype)
    np.testing.assert_array_equal(got, a)


def test_nifti_time_and_vectors(tmp_path):
    ds, a = _image(np.float32, comps=3, times=[0.0, 2.0])
    p = tmp_path / "tv.nii.gz"
    io.write(p, ds)
    back = io.read(p)
    np.testing.assert_allclose(back.times, [0, 2])
    np.testing.assert_array_equal(back.point_data["density"], a)


def test_nifti_scaling_applied(tmp_path):
    ds, a = _image(np.int16)
    p = tmp_path / "s.nii"
    io.write(p, ds)
    b = bytearray(p.read_bytes())
    struct.pack_into("<2f", b, 112, 0.5, -3.0)
    p.write_bytes(bytes(b))
    back = io.read(p)
    got = back.point_data[next(iter(back.point_data))]
    assert got.dtype.kind == "f"
    np.testing.assert_allclose(got, a * 0.5 - 3.0, rtol=1e-6)


# ----------------------------------------------------------------------------- MetaImage


@pytest.mark.parametrize("ext", [".mhd", ".mha"])
@pytest.mark.parametrize("compress", [False, True])
def test_metaimage_round_trip(tmp_path, ext, compress):
    ds, a = _image(np.uint16)
    p = tmp_path / f"v{ext}"
    io.write(p, ds, compress=compress)
    if ext == ".mhd":
        data = tmp_path / ("v.zraw" if compress else "v.raw")
        assert data.exists()
        if not compress:
            np.testing.assert_array_equal(np.fromfile(data, "<u2").reshape(DIMS, order="F"), a)
    back = io.read(p)
    _same_geometry(ds, back)
    np.testing.assert_array_equal(back.point_data["density"], a)


def test_metaimage_hand_written_msb(tmp_path):
    a = RNG.integers(-500, 500, (3, 4, 5)).astype(">i2")
    (tmp_path / "d.raw").write_bytes(a.reshape(-1, order="F").tobytes())
    p = tmp_path / "h.mhd"
    p.write_text("ObjectType = Image\nNDims = 3\nDimSize = 3 4 5\nElementSpacing = 1 2 3\nOffset = -1 0 1\n"
                 "ElementType = MET_SHORT\nBinaryDataByteOrderMSB = True\nElementDataFile = d.raw\n")
    back = io.read(p)
    np.testing.assert_allclose(back.spacing, [1, 2, 3])
    np.testing.assert_allclose(back.origin, [-1, 0, 1])
    np.testing.assert_array_equal(back.point_data["scalars"], a.astype(np.int16))


def test_metaimage_vectors_and_time(tmp_path):
    ds, a = _image(np.float32, comps=2, times=[1.0, 2.0, 3.0])
    p = tmp_path / "vt.mha"
    io.write(p, ds)
    back = io.read(p)
    np.testing.assert_allclose(back.times, [1, 2, 3])
    np.testing.assert_array_equal(back.point_data["density"], a)


# ----------------------------------------------------------------------------- raw


def test_raw_explicit_dims(tmp_path):
    a = RNG.integers(0, 65535, DIMS).astype("<u2")
    p = tmp_path / "v.raw"
    p.write_bytes(a.reshape(-1, order="F").tobytes())
    back = io.read(p, dims=DIMS, dtype="<u2", spacing=(1, 2, 3), origin=(4, 5, 6))
    np.testing.assert_allclose(back.spacing, [1, 2, 3])
    np.testing.assert_allclose(back.origin, [4, 5, 6])
    np.testing.assert_array_equal(back.point_data["scalars"], a)
    # with an offset: a 16-byte header before the data
    q = tmp_path / "h.bin"
    q.write_bytes(b"H" * 16 + a.reshape(-1, order="F").tobytes())
    back = io.read(q, format=".raw", dims=DIMS, dtype="<u2", offset=16)
    np.testing.assert_array_equal(back.point_data["scalars"], a)
    # write and read back
    io.write(tmp_path / "w.raw", ImageData(DIMS, point_data={"x": a}))
    assert (tmp_path / "w.raw").read_bytes() == a.reshape(-1, order="F").tobytes()


# ----------------------------------------------------------------------------- VTK XML


def _vti_image():
    pd = {"s": RNG.random(DIMS).astype(np.float32), "vel": RNG.random(DIMS + (3,)),
          "label": RNG.integers(0, 9, DIMS).astype(np.int16)}
    cd = {"c": RNG.random((4, 5, 6)), "cv": RNG.integers(0, 5, (4, 5, 6, 2)).astype(np.uint8)}
    return ImageData(DIMS, (1, 2, 3), (0.5, 0.5, 2), point_data=pd, cell_data=cd)


def _assert_attrs_equal(a, b):
    assert set(a.point_data) == set(b.point_data) and set(a.cell_data) == set(b.cell_data)
    for k in a.point_data:
        np.testing.assert_array_equal(b.point_data[k], a.point_data[k], err_msg=k)
    for k in a.cell_data:
        np.testing.assert_array_equal(b.cell_data[k], a.cell_data[k], err_msg=k)


@pytest.mark.parametrize("encoding,compress", [("appended", False), ("appended", True), ("base64", False),
                                               ("base64", True), ("ascii", False)])
def test_vti_round_trip(tmp_path, encoding, compress):
    ds = _vti_image()
    p = tmp_path / "v.vti"
    io.write(p, ds, encoding=encoding, compress=compress)
    back = io.read(p)
    _same_geometry(ds, back)
    _assert_attrs_equal(ds, back)
    # the XML part follows the spec: header_type UInt64, extents, array names and sizes
    text = p.read_bytes()
    head = text[:text.find(b"<AppendedData")] + b"</VTKFile>" if b"<AppendedData" in text else text
    root = ET.fromstring(head)
    assert root.get("type") == "ImageData" and root.get("header_type") == "UInt64"
    img = root.find("ImageData")
    assert img.get("WholeExtent") == "0 4 0 5 0 6"
    names = {a.get("Name"): a for a in img.iter("DataArray")}
    assert names["vel"].get("NumberOfComponents") == "3" and names["vel"].get("type") == "Float64"
    assert root.find("ImageData/Piece/PointData").get("Vectors") == "vel"


def test_vti_point_order_is_x_fastest(tmp_path):
    a = np.arange(24, dtype=np.int32).reshape((2, 3, 4), order="F")  # value = i + 2j + 6k
    p = tmp_path / "o.vti"
    io.write(p, ImageData((2, 3, 4), point_data={"v": a}), encoding="ascii")
    vals = [int(x) for x in ET.parse(p).getroot().find(".//DataArray").text.split()]
    assert vals == list(range(24))


def _ugrid():
    pts = RNG.random((20, 3)).astype(np.float32)
    cells = [("vertex", [[0], [19]]), ("line", [[1, 2]]), ("triangle", [[0, 1, 2], [3, 4, 5]]),
             ("quad", [[0, 1, 2, 3]]), ("tetra", [[4, 5, 6, 7]]), ("hexahedron", [list(range(8, 16))])]
    # interleave types so that the file's cell order is mixed, not blocked
    ug = UnstructuredGrid.from_cells(pts, cells)
    perm = np.array([5, 0, 3, 7, 1, 4, 2, 6])
    conn = [ug.connectivity[ug.offsets[i]:ug.offsets[i + 1]] for i in perm]
    offs = np.concatenate([[0], np.cumsum([len(c) for c in conn])])
    return UnstructuredGrid(pts, ug.cell_types[perm], np.concatenate(conn), offs,
                            point_data={"p": RNG.random(20), "pv": RNG.random((20, 3)).astype(np.float32)},
                            cell_data={"cid": np.arange(8, dtype=np.int32), "cv": RNG.random((8, 3))})


@pytest.mark.parametrize("encoding,compress", [("appended", False), ("appended", True), ("base64", False),
                                               ("base64", True), ("ascii", False)])
def test_vtu_round_trip_all_cell_types(tmp_path, encoding, compress):
    ug = _ugrid()
    assert sorted(set(ug.cell_types.tolist())) == [1, 3, 5, 9, 10, 12]
    p = tmp_path / "u.vtu"
    io.write(p, ug, encoding=encoding, compress=compress)
    back = io.read(p)
    assert isinstance(back, UnstructuredGrid)
    np.testing.assert_array_equal(back.points, ug.points)
    np.testing.assert_array_equal(back.cell_types, ug.cell_types)
    np.testing.assert_array_equal(back.connectivity, ug.connectivity)
    np.testing.assert_array_equal(back.offsets, ug.offsets)
    _assert_attrs_equal(ug, back)


def test_vtu_readable_by_meshio(tmp_path):
    meshio = pytest.importorskip("meshio")
    ug = _ugrid()
    p = tmp_path / "u.vtu"
    io.write(p, ug)
    m = meshio.read(p)
    np.testing.assert_allclose(m.points, ug.points)
    assert sum(len(c.data) for c in m.cells) == 8
    np.testing.assert_allclose(m.point_data["pv"], ug.point_data["pv"])
    # and meshio's files (UInt32 headers, zlib) are readable by us
    q = tmp_path / "m.vtu"
    blocks = [(n, c) for n, _, c in ug.cell_blocks()]
    meshio.Mesh(ug.points, blocks, point_data={"p": ug.point_data["p"]}).write(q, compression="zlib")
    back = io.read(q)
    assert back.n_cells == 8
    np.testing.assert_allclose(back.point_data["p"], ug.point_data["p"])


def test_vtp_vtr_vts_round_trip(tmp_path):
    pts = RNG.random((10, 3)).astype(np.float32)
    tm = TriangleMesh(pts, [[0, 1, 2], [2, 3, 4]], normals=RNG.random((10, 3)),
                      colors=RNG.integers(0, 255, (10, 3)), point_data={"q": RNG.random(10)},
                      cell_data={"f": np.array([1.0, 2.0])})
    io.write(tmp_path / "m.vtp", tm)
    b = io.read(tmp_path / "m.vtp")
    assert isinstance(b, TriangleMesh)
    np.testing.assert_array_equal(b.faces, tm.faces)
    np.testing.assert_array_equal(b.normals, tm.normals)
    np.testing.assert_array_equal(b.colors, tm.colors)
    _assert_attrs_equal(tm, b)
    pc = PointCloud(pts, radii=RNG.random(10), point_data={"i": np.arange(10)})
    io.write(tmp_path / "c.vtp", pc, encoding="base64")
    b = io.read(tmp_path / "c.vtp")
    assert isinstance(b, PointCloud)
    np.testing.assert_array_equal(b.radii, pc.radii)
    np.testing.assert_array_equal(b.point_data["i"], pc.point_data["i"])
    rg = RectilinearGrid([0, 1, 3], [0, 2], [0, 1, 2, 5], point_data={"a": RNG.random((3, 2, 4))})
    io.write(tmp_path / "r.vtr", rg)
    b = io.read(tmp_path / "r.vtr")
    np.testing.assert_array_equal(b.coords[2], [0, 1, 2, 5])
    _assert_attrs_equal(rg, b)
    sg = StructuredGrid(RNG.random((3, 2, 4, 3)), cell_data={"b": RNG.random((2, 1, 3))})
    io.write(tmp_path / "s.vts", sg, compress=True)
    b = io.read(tmp_path / "s.vts")
    np.testing.assert_allclose(b.grid_points, sg.grid_points)
    _assert_attrs_equal(sg, b)


def test_vti_refuses_time_axis(tmp_path):
    ds, _ = _image(np.float32, times=[0.0, 1.0])
    with pytest.raises(DatasetError, match="t.vti"):
        io.write(tmp_path / "t.vti", ds)
    assert not (tmp_path / "t.vti").exists()


# ----------------------------------------------------------------------------- real data


def test_headsq_quarter_nhdr(shared_data):
    hdr = shared_data / "headsq" / "quarter.nhdr"
    ds = io.read(hdr)
    assert isinstance(ds, ImageData)
    assert ds.dims == (64, 64, 93)
    np.testing.assert_allclose(ds.spacing, [3.2, 3.2, 1.5])
    a = ds.point_data["scalars"]
    # independent truth: the slices decoded with plain numpy (README: little-endian int16, x fastest)
    ref = np.stack([np.fromfile(shared_data / "headsq" / f"quarter.{i}", "<i2") for i in range(1, 94)])
    ref = ref.reshape(93, 64, 64).transpose(2, 1, 0)  # (z, y, x) -> [i, j, k]
    np.testing.assert_array_equal(a, ref)
    assert int(a.min()) == 0 and int(a.max()) == 3926
    assert abs(float(a.mean()) - 507.7) < 0.05
    n500, n1150 = int((a > 500).sum()), int((a > 1150).sum())
    assert n500 == int((ref > 500).sum()) and abs(n500 - 145_000) < 1_000
    assert n1150 == int((ref > 1150).sum()) and abs(n1150 - 34_000) < 500


def test_headsq_converts_to_every_volume_format(shared_data, tmp_path):
    ds = io.read(shared_data / "headsq" / "quarter.nhdr")
    a = ds.point_data["scalars"]
    for name in ("h.nrrd", "h.nii.gz", "h.mha", "h.mhd", "h.vti"):
        io.write(tmp_path / name, ds)
        back = io.read(tmp_path / name)
        assert back.dims == (64, 64, 93), name
        np.testing.assert_allclose(back.spacing, [3.2, 3.2, 1.5], err_msg=name)
        np.testing.assert_array_equal(back.point_data["scalars"], a, err_msg=name)


def test_avg152_nifti(shared_data):
    p = shared_data / "avg152T1_RL_nifti.nii.gz"
    ds = io.read(p)
    assert ds.dims == (91, 109, 91)
    np.testing.assert_allclose(ds.spacing, [2, 2, 2])
    a = ds.point_data["scalars"]
    assert a.dtype == np.uint8
    assert abs(float(a.mean()) - 82.9) < 0.05
    info = nifti.header_info(p)
    assert info["byte_order"] == ">" and info["datatype"] == 2
    raw = gzip.decompress(p.read_bytes())
    assert struct.unpack(">i", raw[:4])[0] == 348 and struct.unpack("<i", raw[:4])[0] != 348
    ref = np.frombuffer(raw, np.uint8, 91 * 109 * 91, 352).reshape((91, 109, 91), order="F")
    np.testing.assert_array_equal(a, ref)

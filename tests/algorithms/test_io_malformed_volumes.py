"""Malformed volume / VTK XML files: each must raise DatasetError naming the file, quickly, without
allocating what a lying header claims."""
from __future__ import annotations

import base64
import gzip
import struct
import time
import tracemalloc
import warnings
import zlib

import numpy as np
import pytest

from splatview.algorithms import io
from splatview.algorithms.core.datasets import (
    DatasetError,
    ImageData,
    RectilinearGrid,
    StructuredGrid,
    UnstructuredGrid,
)


def _nrrd(tmp, name, header: str, data: bytes = b"", ext=".nrrd"):
    p = tmp / f"{name}{ext}"
    p.write_bytes(header.encode("latin-1") + data)
    return p


H = "NRRD0004\ntype: {t}\ndimension: 3\nsizes: {s}\nendian: little\nencoding: {e}\n"


def _h(t="short", s="4 4 4", e="raw", extra=""):
    return H.format(t=t, s=s, e=e) + extra + "\n"


def _nifti(tmp, name, *, dims=(3, 4, 4, 4), datatype=4, bitpix=16, vox=352.0, data=None, sizeof=348,
           magic=b"n+1\x00", gz=False):
    h = bytearray(352)
    struct.pack_into("<i", h, 0, sizeof)
    struct.pack_into("<8h", h, 40, *(list(dims) + [1] * (8 - len(dims))))
    struct.pack_into("<2h", h, 70, datatype, bitpix)
    struct.pack_into("<8f", h, 76, 1, 1, 1, 1, 1, 1, 1, 1)
    struct.pack_into("<f", h, 108, vox)
    h[344:348] = magic
    payload = bytes(h) + (bytes(2 * 64) if data is None else data)
    p = tmp / (name + (".nii.gz" if gz else ".nii"))
    p.write_bytes(gzip.compress(payload) if gz else payload)
    return p


def _vtu_text(points="0 0 0 1 0 0 0 1 0", conn="0 1 2", offs="3", types="5", npts=3, ncells=1, extra=""):
    return f"""<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">
  <UnstructuredGrid>
    <Piece NumberOfPoints="{npts}" NumberOfCells="{ncells}">
      <Points><DataArray type="Float32" NumberOfComponents="3" format="ascii">{points}</DataArray></Points>
      <Cells>
        <DataArray type="Int64" Name="connectivity" format="ascii">{conn}</DataArray>
        <DataArray type="Int64" Name="offsets" format="ascii">{offs}</DataArray>
        <DataArray type="UInt8" Name="types" format="ascii">{types}</DataArray>
      </Cells>{extra}
    </Piece>
  </UnstructuredGrid>
</VTKFile>
"""


def _write(tmp, name, data):
    p = tmp / name
    p.write_bytes(data if isinstance(data, bytes) else data.encode())
    return p


def _good_vti(tmp, name, **kw):
    p = tmp / name
    io.write(p, ImageData((8, 8, 8), point_data={"a": np.arange(512, dtype=np.float32)}), **kw)
    return p


CASES = {}


def case(fn):
    CASES[fn.__name__] = fn
    return fn


# ----------------------------------------------------------------------------- NRRD


@case
def nrrd_truncated_raw(t):
    return _nrrd(t, "trunc", _h(), bytes(100)), {}


@case
def nrrd_bad_type(t):
    return _nrrd(t, "badtype", _h(t="quaternion"), bytes(128)), {}


@case
def nrrd_zero_size(t):
    return _nrrd(t, "zero", _h(s="0 4 4"), bytes(128)), {}


@case
def nrrd_negative_size(t):
    return _nrrd(t, "neg", _h(s="-5 4 4"), bytes(128)), {}


@case
def nrrd_size_count_mismatch(t):
    return _nrrd(t, "count", _h(s="4 4"), bytes(128)), {}


@case
def nrrd_lying_sizes_raw(t):
    return _nrrd(t, "lying", _h(s="100000 100000 100000"), bytes(1024)), {}


@case
def nrrd_lying_sizes_gzip(t):  # 90 MB claimed from a 1 KB gzip stream: impossible for deflate
    return _nrrd(t, "lyinggz", _h(t="uchar", s="3000 3000 10", e="gzip"), gzip.compress(bytes(1000))[:1024]), {}


@case
def nrrd_huge_gzip(t):
    return _nrrd(t, "hugegz", _h(t="uchar", s="4000 4000 4000", e="gzip"), gzip.compress(bytes(1000))), {}


@case
def nrrd_bad_gzip(t):
    return _nrrd(t, "badgz", _h(e="gzip"), b"\x1f\x8b\x08\x00garbage" * 20), {}


@case
def nrrd_truncated_gzip(t):
    z = gzip.compress(np.arange(64, dtype="<i2").tobytes() * 4)
    return _nrrd(t, "truncgz", _h(s="8 8 8", e="gzip"), z[: len(z) // 2]), {}


@case
def nrrd_empty(t):
    return _write(t, "empty.nrrd", b""), {}


@case
def nrrd_bad_magic(t):
    return _write(t, "magic.nrrd", "NRRX0004\ntype: short\n\n"), {}


@case
def nrrd_non_utf8_header(t):
    return _nrrd(t, "latin", "NRRD0004\ntype: short\ncontent: caf\xe9\xff\nsizes: 2 2 2\n\n", bytes(16)), {}


@case
def nrrd_missing_sizes(t):
    return _nrrd(t, "nosizes", "NRRD0004\ntype: short\ndimension: 3\nendian: little\nencoding: raw\n\n", bytes(16)), {}


@case
def nrrd_bad_endian(t):
    return _nrrd(t, "endian", _h().replace("little", "middle"), bytes(128)), {}


@case
def nrrd_bad_encoding(t):
    return _nrrd(t, "enc", _h(e="zstd"), bytes(128)), {}


@case
def nrrd_ascii_not_numbers(t):
    return _nrrd(t, "ascii", _h(s="2 2 2", e="ascii"), b"1 2 3 4 x 6 7 8\n"), {}


@case
def nrrd_garbage_line(t):
    return _nrrd(t, "garbage", "NRRD0004\nthis line has no colon\n\n"), {}


@case
def nrrd_bad_spacing(t):
    return _nrrd(t, "spacing", _h(extra="spacings: 1 abc 1\n"), bytes(128)), {}


@case
def nhdr_missing_data_file(t):
    return _nrrd(t, "detached", H.format(t="short", s="4 4 4", e="raw") + "data file: nothere.raw\n",
                 ext=".nhdr"), {"must_name": "nothere.raw"}


@case
def nhdr_missing_slice(t):
    for i in (1, 2, 4):
        (t / f"sl.{i}").write_bytes(bytes(32))
    return _nrrd(t, "slices", H.format(t="short", s="4 4 4", e="raw") + "data file: sl.%d 1 4 1\n",
                 ext=".nhdr"), {"must_name": "sl.3"}


@case
def nhdr_no_data(t):
    return _nrrd(t, "nodata", H.format(t="short", s="4 4 4", e="raw"), ext=".nhdr"), {}


@case
def nrrd_oblique_error(t):
    return _nrrd(t, "oblique", _h(t="uchar", s="2 2 2", extra="space dimension: 3\nspace directions: "
                 "(1,1,0) (-1,1,0) (0,0,1)\n"), bytes(8)), {"oblique": "error"}


# ----------------------------------------------------------------------------- MetaImage


MHD = "ObjectType = Image\nNDims = 3\nDimSize = {d}\nElementType = {t}\nElementDataFile = {f}\n"


@case
def mhd_missing_raw(t):
    return _write(t, "m.mhd", MHD.format(d="4 4 4", t="MET_SHORT", f="absent.raw")), {"must_name": "absent.raw"}


@case
def mhd_bad_element_type(t):
    (t / "b.raw").write_bytes(bytes(128))
    return _write(t, "b.mhd", MHD.format(d="4 4 4", t="MET_QUATERNION", f="b.raw")), {}


@case
def mhd_truncated_raw(t):
    (t / "c.raw").write_bytes(bytes(100))
    return _write(t, "c.mhd", MHD.format(d="4 4 4", t="MET_SHORT", f="c.raw")), {}


@case
def mha_lying_dims(t):
    return _write(t, "l.mha", MHD.format(d="100000 100000 100000", t="MET_FLOAT", f="LOCAL").encode()
                  + bytes(1024)), {}


@case
def mha_lying_compressed(t):
    hdr = MHD.format(d="4000 4000 50", t="MET_UCHAR", f="LOCAL").replace("ElementData",
                                                                           "CompressedData = True\nElementData")
    return _write(t, "lz.mha", hdr.encode() + zlib.compress(bytes(1000))), {}


@case
def mhd_negative_dim(t):
    (t / "n.raw").write_bytes(bytes(128))
    return _write(t, "n.mhd", MHD.format(d="4 -4 4", t="MET_SHORT", f="n.raw")), {}


@case
def mha_bad_zlib(t):
    hdr = MHD.format(d="4 4 4", t="MET_SHORT", f="LOCAL").replace("ElementData", "CompressedData = True\nElementData")
    return _write(t, "z.mha", hdr.encode() + b"\x78\x9cnot really zlib" * 4), {}


@case
def mhd_no_element_data_file(t):
    return _write(t, "nodf.mhd", "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\n"), {}


@case
def mhd_non_utf8(t):
    return _write(t, "u8.mhd", b"ObjectType = Image\nNDims = \xff\xfe3\nElementDataFile = LOCAL\n"), {}


# ----------------------------------------------------------------------------- NIfTI


@case
def nii_truncated_header(t):
    return _write(t, "short.nii", bytes(_nifti(t, "tmp").read_bytes()[:100])), {}


@case
def nii_bad_sizeof_hdr(t):
    return _nifti(t, "sizeof", sizeof=540), {}


@case
def nii_lying_dims(t):
    return _nifti(t, "lyingdims", dims=(3, 32767, 32767, 32767), datatype=64, bitpix=64, data=bytes(600)), {}


@case
def nii_bad_datatype(t):
    return _nifti(t, "dtype", datatype=9999), {}


@case
def nii_complex_datatype(t):
    return _nifti(t, "complex", datatype=32, bitpix=64), {}


@case
def nii_bitpix_mismatch(t):
    return _nifti(t, "bitpix", bitpix=8), {}


@case
def nii_truncated_data(t):
    return _nifti(t, "truncdata", data=bytes(50)), {}


@case
def nii_zero_dim(t):
    return _nifti(t, "zerodim", dims=(3, 4, 0, 4)), {}


@case
def nii_bad_vox_offset(t):
    return _nifti(t, "vox", vox=-5.0), {}


@case
def nii_bad_magic(t):
    return _nifti(t, "nmagic", magic=b"xyz\x00"), {}


@case
def niigz_bad_gzip(t):
    return _write(t, "bad.nii.gz", b"\x1f\x8b\x08\x00" + b"\x00garbage" * 100), {}


@case
def niigz_truncated(t):
    p = _nifti(t, "truncgz", data=bytes(range(128)) * 10, dims=(3, 8, 8, 10), gz=True)
    b = p.read_bytes()
    p.write_bytes(b[: len(b) - 40])
    return p, {}


@case
def nii_empty(t):
    return _write(t, "empty.nii", b""), {}


# ----------------------------------------------------------------------------- raw


@case
def raw_wrong_size(t):
    return _write(t, "w.raw", bytes(1000)), {"dims": (10, 10, 10), "dtype": "<u2"}


@case
def raw_missing_dims(t):
    return _write(t, "nd.raw", bytes(1000)), {}


@case
def raw_negative_dims(t):
    return _write(t, "neg.raw", bytes(1000)), {"dims": (10, -10, 10), "dtype": "u1"}


@case
def raw_lying_dims(t):
    return _write(t, "lie.raw", bytes(1000)), {"dims": (100000, 100000, 100000), "dtype": "<f8"}


@case
def raw_bad_dtype(t):
    return _write(t, "dt.raw", bytes(1000)), {"dims": (10, 10, 10), "dtype": "U8"}


# ----------------------------------------------------------------------------- VTK XML


@case
def vti_garbage_xml(t):
    return _write(t, "garbage.vti", b"<VTKFile type='ImageData'><ImageData <<< not xml"), {}


@case
def vti_empty(t):
    return _write(t, "empty.vti", b""), {}


@case
def vti_non_utf8(t):
    text = b'<?xml version="1.0" encoding="utf-8"?>\n<VTKFile type="ImageData">\xff\xfe</VTKFile>'
    return _write(t, "enc.vti", text), {}


@case
def vti_truncated_appended(t):
    p = _good_vti(t, "cut.vti")
    b = p.read_bytes()
    p.write_bytes(b[: len(b) - 1000])
    return p, {}


@case
def vti_lying_appended_header(t):
    p = _good_vti(t, "lyinghdr.vti")
    b = bytearray(p.read_bytes())
    i = b.index(b"_", b.index(b"<AppendedData")) + 1
    struct.pack_into("<Q", b, i, 10**12)
    p.write_bytes(bytes(b))
    return p, {}


@case
def vti_bad_zlib_block(t):
    p = _good_vti(t, "zbad.vti", compress=True)
    b = bytearray(p.read_bytes())
    i = b.index(b"_", b.index(b"<AppendedData")) + 1 + 4 * 8
    b[i:i + 10] = b"0123456789"
    p.write_bytes(bytes(b))
    return p, {}


@case
def vti_short_ascii_array(t):
    return _write(t, "short.vti", """<VTKFile type="ImageData" version="1.0"><ImageData WholeExtent="0 1 0 1 0 1"
        Origin="0 0 0" Spacing="1 1 1"><Piece Extent="0 1 0 1 0 1"><PointData>
        <DataArray type="Float32" Name="a" format="ascii">1 2 3</DataArray></PointData></Piece></ImageData>
        </VTKFile>"""), {}


@case
def vti_bad_extent(t):
    return _write(t, "ext.vti", '<VTKFile type="ImageData"><ImageData WholeExtent="0 -5 0 1 0 1">'
                  '<Piece Extent="0 -5 0 1 0 1"/></ImageData></VTKFile>'), {}


@case
def vti_entity_expansion(t):
    bomb = ('<?xml version="1.0"?><!DOCTYPE l [<!ENTITY a "aaaaaaaaaa">' +
            "".join(f'<!ENTITY {chr(98 + i)} "{("&" + chr(97 + i) + ";") * 10}">' for i in range(8)) +
            ']><VTKFile type="ImageData">&i;</VTKFile>')
    return _write(t, "bomb.vti", bomb), {}


@case
def vti_bad_base64(t):
    return _write(t, "b64.vti", """<VTKFile type="ImageData" version="1.0" header_type="UInt64"><ImageData
        WholeExtent="0 1 0 1 0 1"><Piece Extent="0 1 0 1 0 1"><PointData>
        <DataArray type="Float32" Name="a" format="binary">!!!!not*base64$$$</DataArray></PointData></Piece>
        </ImageData></VTKFile>"""), {}


@case
def vtu_out_of_range_connectivity(t):
    return _write(t, "conn.vtu", _vtu_text(conn="0 1 7")), {}


@case
def vtu_negative_connectivity(t):
    return _write(t, "negconn.vtu", _vtu_text(conn="0 -1 2")), {}


@case
def vtu_nan_points(t):
    return _write(t, "nan.vtu", _vtu_text(points="0 0 0 nan 0 0 0 1 0")), {}


@case
def vtu_unknown_cell_type(t):
    return _write(t, "ctype.vtu", _vtu_text(types="42")), {}


@case
def vtu_bad_offsets(t):
    return _write(t, "offs.vtu", _vtu_text(offs="5")), {}


@case
def vtu_wrong_points_count(t):
    return _write(t, "npts.vtu", _vtu_text(npts=5)), {}


@case
def vtu_missing_types(t):
    return _write(t, "notypes.vtu", _vtu_text().replace('Name="types"', 'Name="other"')), {}


@case
def vtu_wrong_vtkfile_type(t):
    return _write(t, "kind.vtu", _vtu_text().replace('type="UnstructuredGrid"', 'type="PolyData"', 1)), {}


@case
def vtu_bad_base64_header(t):
    blob = base64.b64encode(struct.pack("<Q", 10**15)).decode() + base64.b64encode(bytes(36)).decode()
    txt = _vtu_text().replace('<DataArray type="Float32" NumberOfComponents="3" format="ascii">0 0 0 1 0 0 0 1 0',
                              f'<DataArray type="Float32" NumberOfComponents="3" format="binary">{blob}')
    return _write(t, "b64hdr.vtu", txt), {}


def _reader(path):
    ext = ".nii.gz" if path.name.endswith(".nii.gz") else path.suffix
    return io.READERS[ext]


@pytest.mark.parametrize("name", sorted(CASES))
def test_malformed_raises_dataset_error(tmp_path, name):
    path, opts = CASES[name](tmp_path)
    must_name = opts.pop("must_name", None)
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        with pytest.raises(DatasetError) as info:
            _reader(path)(path, **opts)  # the format reader itself, not io.read's fallback wrapper
    finally:
        elapsed = time.perf_counter() - t0
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    msg = str(info.value)
    assert path.name in msg, msg
    if must_name:
        assert must_name in msg, msg
    assert elapsed < 2.0, f"{name} took {elapsed:.2f} s"
    assert peak < 100 * 2**20, f"{name} allocated {peak / 2**20:.0f} MB"
    # one line, no traceback-ish noise: and the cause is named, not just the file
    assert len(msg) > len(str(path)) + 5


def test_corpus_size():
    assert len(CASES) >= 15


def test_gzip_bomb_is_bounded(tmp_path):
    """A header claiming 1000 bytes followed by a 200 MB gzip bomb: only 1000 bytes are inflated."""
    c = zlib.compressobj(9, zlib.DEFLATED, 31)
    mb = bytes(1 << 20)
    bomb = b"".join(c.compress(mb) for _ in range(200)) + c.flush()
    assert len(bomb) < 400_000
    p = _nrrd(tmp_path, "bomb", _h(t="uchar", s="10 10 10", e="gzip"), bomb)
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        ds = io.read(p)
    finally:
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    assert ds.dims == (10, 10, 10)
    assert peak < 20 * 2**20
    assert time.perf_counter() - t0 < 2.0


def test_failed_write_keeps_the_old_file(tmp_path):
    p = tmp_path / "keep.nrrd"
    p.write_bytes(b"old")
    ug = UnstructuredGrid.from_cells(np.zeros((1, 3)), {"vertex": [[0]]})
    with pytest.raises(DatasetError):
        io.write(p, ug)  # NRRD stores ImageData only
    assert p.read_bytes() == b"old"


def _fuzz_sources(tmp):
    rng = np.random.default_rng(7)
    im = ImageData((6, 5, 4), (1, 2, 3), (1, 1, 2), point_data={"a": rng.random((6, 5, 4)).astype(np.float32)})
    ug = UnstructuredGrid.from_cells(rng.random((9, 3)), {"triangle": [[0, 1, 2]], "hexahedron": [list(range(1, 9))]},
                                     point_data={"p": rng.random(9)}, cell_data={"c": np.arange(2)})
    out = []
    for name, ds, kw in [("f.nrrd", im, {}), ("g.nrrd", im, {"encoding": "gzip"}), ("f.nii", im, {}),
                         ("f.nii.gz", im, {"byte_order": ">"}), ("f.mha", im, {}), ("z.mha", im, {"compress": True}),
                         ("f.vti", im, {}), ("b.vti", im, {"encoding": "base64", "compress": True}),
                         ("f.vtu", ug, {}), ("a.vtu", ug, {"encoding": "ascii"}), ("z.vtu", ug, {"compress": True})]:
        p = tmp / name
        io.write(p, ds, **kw)
        out.append(p)
    return out


def test_fuzzed_files_raise_only_dataset_error(tmp_path):
    """Truncations and byte flips of valid files either read or raise DatasetError naming the file
    (straight from the format reader, not via io.read's fallback wrapper)."""
    rng = np.random.default_rng(3)
    for src in _fuzz_sources(tmp_path):
        good = src.read_bytes()
        variants = [good[:n] for n in sorted(set(rng.integers(0, len(good), 25).tolist()))]
        for _ in range(40):
            b = bytearray(good)
            for i in rng.integers(0, len(b), rng.integers(1, 4)):
                b[i] = int(rng.integers(0, 256))
            variants.append(bytes(b))
        bad = src.with_name("fuzz_" + src.name)
        reader = _reader(src)  # the reader itself: io.read's generic wrapper must not be needed
        for v in variants:
            bad.write_bytes(v)
            t0 = time.perf_counter()
            try:
                reader(bad)
            except DatasetError as exc:
                assert bad.name in str(exc), str(exc)
            except UserWarning:
                pass
            assert time.perf_counter() - t0 < 2.0


@pytest.mark.parametrize("encoding", ["foo", "base64", "hex", "rot13", "zlib", "bz2", "uu", "quopri"])
def test_xml_declaration_with_an_unknown_encoding(tmp_path, encoding):
    """Codecs that are not text encodings (or no codec at all) are a DatasetError, not a LookupError."""
    text = _vtu_text().replace('<?xml version="1.0"?>', f'<?xml version="1.0" encoding="{encoding}"?>')
    if text == _vtu_text():
        text = f'<?xml version="1.0" encoding="{encoding}"?>\n' + text
    p = _write(tmp_path, "enc.vtu", text)
    with pytest.raises(DatasetError, match="enc.vtu.*encoding"):
        io.read(p)


@pytest.mark.parametrize("name,header", [
    ("wide.nhdr", b"NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n"
                  b"data file: x%.900000000d 1 2 1\n\n"),
    ("wide.mha", b"ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\n"
                 b"ElementDataFile = v%.900000000d.raw 1 2 1\n"),
    ("many.mha", b"ObjectType = Image\nNDims = 3\nDimSize = 10 10 10\nElementType = MET_UCHAR\n"
                 b"ElementDataFile = vol%d.raw 1 1000000 1\n"),
    ("many.nhdr", b"NRRD0004\ntype: uint8\ndimension: 3\nsizes: 10 10 10\nencoding: raw\n"
                  b"data file: s%03d.raw 1 1000000 1\n\n"),
    ("two_conversions.mha", b"ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\n"
                            b"ElementDataFile = v%d%s.raw 1 2 1\n"),
])
def test_data_file_patterns_are_bounded_before_expansion(tmp_path, name, header):
    """A file-name pattern's count is limited by the header's sizes and its names by 255 characters,
    checked before any name is formatted (these took gigabytes and tens of seconds)."""
    p = _write(tmp_path, name, header)
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        with pytest.raises(DatasetError) as info:
            io.read(p)
    finally:
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    assert name in str(info.value)
    assert time.perf_counter() - t0 < 1.0
    assert peak < 20 * 2**20


def test_data_file_pattern_still_reads_slices(tmp_path):
    for k in range(3):
        (tmp_path / f"s{k:02d}.raw").write_bytes(bytes([k]) * 4)
    p = _write(tmp_path, "slices.nhdr", b"NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 3\nencoding: raw\n"
                                        b"data file: s%02d.raw 0 2 1 2\n\n")
    ds = io.read(p)
    a = next(iter(ds.point_data.values()))
    assert a.shape[:3] == (2, 2, 3)
    assert [int(a[0, 0, k]) for k in range(3)] == [0, 1, 2]


def test_a_failing_read_emits_no_warning(tmp_path):
    """Oblique space directions warn, then a zero spacing fails: the caller sees the error alone."""
    (tmp_path / "d.raw").write_bytes(bytes(8))
    p = _write(tmp_path, "obl.nhdr", b"NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nspace dimension: 3\n"
                                     b"space directions: (1e-300,0,0) (1,1,0) (1e39,0,0)\nencoding: raw\n"
                                     b"data file: d.raw\n\n")
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        with pytest.raises(DatasetError, match="obl.nhdr"):
            io.read(p)
    assert [str(w.message) for w in seen] == []


def test_a_successful_read_still_warns(tmp_path):
    (tmp_path / "d.raw").write_bytes(bytes(8))
    p = _write(tmp_path, "obl.nhdr", b"NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nspace dimension: 3\n"
                                     b"space directions: (1,1,0) (-1,1,0) (0,0,1)\nencoding: raw\n"
                                     b"data file: d.raw\n\n")
    with pytest.warns(UserWarning, match="obl.nhdr: space directions are not axis-aligned"):
        ds = io.read(p)
    assert ds.dims == (2, 2, 2)


def test_overflowing_normal_fails_without_a_numpy_warning(tmp_path):
    text = _vtp_normals_text("0 0 -1e39 0 0 1 0 0 1")
    p = _write(tmp_path, "n.vtp", text)
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        with pytest.raises(DatasetError, match="n.vtp"):
            io.read(p)
    assert [str(w.message) for w in seen] == []


def _vtp_normals_text(normals: str) -> str:
    return f"""<?xml version="1.0"?>
<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">
  <PolyData>
    <Piece NumberOfPoints="3" NumberOfVerts="0" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="1">
      <PointData Normals="Normals">
        <DataArray type="Float32" Name="Normals" NumberOfComponents="3" format="ascii">{normals}</DataArray>
      </PointData>
      <Points>
        <DataArray type="Float32" Name="Points" NumberOfComponents="3" format="ascii">0 0 0 1 0 0 0 1 0</DataArray>
      </Points>
      <Polys>
        <DataArray type="Int64" Name="connectivity" format="ascii">0 1 2</DataArray>
        <DataArray type="Int64" Name="offsets" format="ascii">3</DataArray>
      </Polys>
    </Piece>
  </PolyData>
</VTKFile>
"""


@pytest.mark.parametrize("ext", ["vti", "vtr", "vts"])
def test_whole_extent_beyond_its_pieces(tmp_path, ext):
    """A WholeExtent of 2**31 x 2 x 3 points around one 3 x 2 x 3 piece: refused before the whole extent is
    allocated (a rectilinear grid spent minutes on its 2**31 zero coordinates)."""
    x, y, z = np.array([0.0, 1.0, 3.0]), np.array([0.0, 2.0]), np.array([0.0, 0.5, 1.0])
    s = {"s": np.arange(18, dtype=np.float32).reshape(3, 2, 3)}
    ds = {"vti": ImageData((3, 2, 3), point_data=s), "vtr": RectilinearGrid(x, y, z, point_data=s),
          "vts": StructuredGrid(np.stack(np.meshgrid(x, y, z, indexing="ij"), axis=-1), point_data=s)}[ext]
    p = tmp_path / f"wide.{ext}"
    io.write(p, ds)
    text = p.read_bytes()
    assert b'WholeExtent="0 2 0 1 0 2"' in text
    p.write_bytes(text.replace(b'WholeExtent="0 2 0 1 0 2"', b'WholeExtent="0 2147483648 0 1 0 2"'))
    t0 = time.perf_counter()
    with pytest.raises(DatasetError, match="wide.*WholeExtent.*pieces cover only 18"):
        io.read(p)
    assert time.perf_counter() - t0 < 1.0

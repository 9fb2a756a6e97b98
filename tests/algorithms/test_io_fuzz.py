"""Readers under seeded mutation: every format's small valid file (made with our writers), mutated by
truncation, byte flips, insertions and deletions, header numbers edited to huge / negative / NaN values,
odd encodings and duplicated or dropped lines. Each read returns a dataset that passes validation again
(rebuilt through its constructor) or raises ``DatasetError`` naming the file; never another exception,
never a hang. ``bench/fuzz.py`` runs the long version (many more cases, multi-GB sparse files, gzip bombs)
in a child process with a memory cap and a per-case timeout.
"""
from __future__ import annotations

import gzip
import re
import shutil
import signal
import time
import tracemalloc
from pathlib import Path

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

CASES_PER_FORMAT = 200
pytestmark = pytest.mark.filterwarnings("ignore:.*:UserWarning")  # readers say what they ignored
CASE_SECONDS = 10.0          # a case slower than this counts as a hang


# ----------------------------------------------------------------------------- valid samples


def _mesh() -> TriangleMesh:
    rng = np.random.default_rng(7)
    pts = rng.random((6, 3)).astype(np.float32)
    faces = np.array([[0, 1, 2], [0, 2, 3], [3, 4, 5], [1, 4, 5]], np.int32)
    nrm = rng.normal(size=(6, 3)).astype(np.float32)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    col = rng.integers(0, 256, (6, 3)).astype(np.uint8)
    return TriangleMesh(pts, faces, normals=nrm, colors=col, point_data={"t": np.arange(6, dtype=np.float32)})


def _cloud() -> PointCloud:
    rng = np.random.default_rng(8)
    pts = rng.random((8, 3)).astype(np.float32)
    nrm = rng.normal(size=(8, 3)).astype(np.float32)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    return PointCloud(pts, normals=nrm, colors=rng.integers(0, 256, (8, 3)).astype(np.uint8))


def _image() -> ImageData:
    a = np.arange(4 * 3 * 2, dtype=np.int16).reshape(4, 3, 2)
    return ImageData((4, 3, 2), (1.0, -2.0, 0.5), (0.5, 0.25, 2.0), point_data={"density": a})


def _grids():
    x, y, z = np.array([0.0, 1.0, 3.0]), np.array([0.0, 2.0]), np.array([0.0, 0.5, 1.0])
    rect = RectilinearGrid(x, y, z, point_data={"s": np.arange(18, dtype=np.float32).reshape(3, 2, 3)})
    gp = np.stack(np.meshgrid(x, y, z, indexing="ij"), axis=-1)
    gp[..., 2] += 0.1 * gp[..., 0]
    struct = StructuredGrid(gp, point_data={"s": np.arange(18, dtype=np.float64).reshape(3, 2, 3)})
    return rect, struct


def _tets() -> UnstructuredGrid:
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], np.float32)
    conn = np.array([0, 1, 2, 3, 1, 2, 3, 4])
    return UnstructuredGrid(pts, np.array([10, 10]), conn, np.array([0, 4, 8]),
                            point_data={"p": np.arange(5, dtype=np.float32)}, cell_data={"c": np.array([1, 2])})


def _polygons() -> UnstructuredGrid:
    pts = np.array([[0, 0, 0], [1, 0, 0], [1.5, 1, 0], [0.5, 1.5, 0], [-0.5, 1, 0], [2, 0, 0]], np.float32)
    return UnstructuredGrid.from_cells(pts, [("polygon", [[0, 1, 2, 3, 4], [1, 5, 2]]), ("triangle", [[0, 1, 3]])],
                                       cell_data={"c": np.array([1.0, 2.0, 3.0])})


def make_samples(folder: Path) -> dict[str, list[Path]]:
    """{format label: [main file, companion files ...]} of small valid files written by our writers."""
    folder.mkdir(parents=True, exist_ok=True)
    mesh, cloud, img, (rect, struct), tets = _mesh(), _cloud(), _image(), _grids(), _tets()
    out: dict[str, list[Path]] = {}

    def w(label, name, ds, **kw):
        p = folder / name
        io.write(p, ds, **kw)
        out[label] = [p]

    w("ply-ascii", "m_ascii.ply", mesh, ascii=True)
    w("ply-le", "m_le.ply", mesh)
    w("ply-be", "m_be.ply", mesh, byte_order=">")
    w("obj", "m.obj", mesh)
    w("off", "m.off", mesh)
    w("stl-ascii", "m_ascii.stl", mesh, ascii=True)
    w("stl-binary", "m_bin.stl", mesh)
    w("xyz", "c.xyz", cloud)
    pts = folder / "c.pts"
    rows = [f"{x:.6g} {y:.6g} {z:.6g} {i} {r} {g} {b}" for (x, y, z), i, (r, g, b)
            in zip(cloud.points.tolist(), range(8), cloud.colors.tolist())]
    pts.write_text(f"{len(rows)}\n" + "\n".join(rows) + "\n")
    out["pts"] = [pts]
    w("nrrd", "v.nrrd", img)
    w("nrrd-gzip", "v_gz.nrrd", img, encoding="gzip")
    # detached NRRD: the attached file's header with 'data file:', the data in a .raw beside it
    data = (folder / "v.nrrd").read_bytes()
    head, _, body = data.partition(b"\n\n")
    (folder / "v.nhdr").write_bytes(head + b"\ndata file: v_nhdr.raw\n\n")
    (folder / "v_nhdr.raw").write_bytes(body)
    out["nhdr+raw"] = [folder / "v.nhdr", folder / "v_nhdr.raw"]
    w("mha", "v.mha", img)
    io.write(folder / "v.mhd", img)
    out["mhd+raw"] = [folder / "v.mhd", folder / "v.raw"]
    w("nii", "v.nii", img)
    w("nii.gz", "v.nii.gz", img)
    w("vti", "v.vti", img)
    w("vti-base64-zlib", "v_b64.vti", img, encoding="base64", compress=True)
    w("vtr", "r.vtr", rect)
    w("vts", "s.vts", struct, encoding="ascii")
    w("vtu", "u.vtu", tets)
    w("vtu-ascii", "u_ascii.vtu", tets, encoding="ascii")
    w("vtu-polygons", "p_ascii.vtu", _polygons(), encoding="ascii")
    w("vtp", "m.vtp", mesh)
    w("vtp-ascii", "m_ascii.vtp", mesh, encoding="ascii")
    return out


# ----------------------------------------------------------------------------- mutations

_NUM = re.compile(rb"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")
_ODD_VALUES = [b"0", b"-1", b"-7", b"1e308", b"-1e308", b"1e39", b"nan", b"NaN", b"inf", b"-inf", b"1e-300",
               b"99999999999999999999", b"2147483648", b"4294967296", b"9223372036854775808", b"1e2", b"+3",
               b"3.5", b"0x10", b"", b" ", b"%.900000000d", b"\xff\xfe"]
_ODD_ENCODINGS = [b"foo", b"base64", b"hex", b"rot13", b"zlib", b"bz2", b"utf-16", b"gzip", b"bzip2", b"ascii",
                  b"raw", b"txt", b"binary", b"appended", b"lzma"]
_INSERTS = [b"\x00", b"\n", b"\r", b"\t", b"#", b"-", b"e", b".", b"9999999999", b"<", b">", b"\"", b"&amp;",
            b"<!DOCTYPE x>", b"%d", b"\xc3\xa9", b"\xff"]


def _header_len(data: bytes) -> int:
    for marker in (b"\n\n", b"end_header", b"<AppendedData", b"ElementDataFile"):
        i = data.find(marker)
        if 0 <= i < 4096:
            return i + len(marker) + 1
    return min(len(data), 1024)


def mutate(data: bytes, rng: np.random.Generator) -> tuple[str, bytes]:
    """One seeded mutation of ``data``: (what was done, new bytes)."""
    n = len(data)
    kind = int(rng.integers(0, 11))
    if kind == 0 and n:                                   # truncation
        k = int(rng.integers(0, n))
        return f"truncate at {k}", data[:k]
    if kind == 1 and n:                                   # byte flips
        b = bytearray(data)
        for _ in range(int(rng.integers(1, 9))):
            b[int(rng.integers(0, n))] ^= 1 << int(rng.integers(0, 8))
        return "flip bits", bytes(b)
    if kind == 2:                                         # insertion
        k = int(rng.integers(0, n + 1))
        ins = _INSERTS[int(rng.integers(0, len(_INSERTS)))] if rng.random() < 0.6 else \
            rng.integers(0, 256, int(rng.integers(1, 16))).astype(np.uint8).tobytes()
        return f"insert {ins[:12]!r} at {k}", data[:k] + ins + data[k:]
    if kind == 3 and n:                                   # deletion
        k = int(rng.integers(0, n))
        m = int(rng.integers(1, 32))
        return f"delete {m} at {k}", data[:k] + data[k + m:]
    if kind in (4, 5, 6):                                 # a header number edited
        h = _header_len(data)
        nums = list(_NUM.finditer(data[:h] if kind != 6 else data))
        if nums:
            m = nums[int(rng.integers(0, len(nums)))]
            v = _ODD_VALUES[int(rng.integers(0, len(_ODD_VALUES)))] if rng.random() < 0.7 else \
                str(int(rng.integers(-3, 3)) * 10 ** int(rng.integers(0, 19))).encode()
            return f"number {m.group()!r} -> {v!r}", data[:m.start()] + v + data[m.end():]
    if kind == 7:                                         # odd encodings
        enc = _ODD_ENCODINGS[int(rng.integers(0, len(_ODD_ENCODINGS)))]
        if data.startswith(b"<?xml") and rng.random() < 0.5:
            return f"xml declaration encoding {enc!r}", data.replace(
                b"<?xml version=\"1.0\"?>", b"<?xml version=\"1.0\" encoding=\"" + enc + b"\"?>", 1)
        for pat in (rb'encoding="[^"]*"', rb"encoding: *\S+", rb"format=\"[^\"]*\"", rb"format [a-z_]+ 1\.0",
                    rb"ElementType = \S+", rb"CompressedData = \S+"):
            ms = list(re.finditer(pat, data[:_header_len(data) + 4096]))
            if ms:
                m = ms[int(rng.integers(0, len(ms)))]
                key = m.group().split(b"=")[0].split(b":")[0].split(b" ")[0]
                sep = b"=" if b"=" in m.group() else (b": " if b":" in m.group() else b" ")
                val = b'"' + enc + b'"' if b'"' in m.group() else enc
                if pat.startswith(rb"format ["):
                    val = enc + b" 1.0"
                return f"encoding -> {enc!r}", data[:m.start()] + key + sep + val + data[m.end():]
        if data.startswith(b"<?xml"):
            return "xml declaration", data.replace(b"<?xml version=\"1.0\"?>",
                                                   b"<?xml version=\"1.0\" encoding=\"" + enc + b"\"?>", 1)
        return "as utf-16", data.decode("latin-1").encode("utf-16")
    if kind in (8, 9):                                    # lines duplicated, dropped or swapped
        lines = data.split(b"\n")
        if len(lines) > 1:
            i = int(rng.integers(0, len(lines)))
            j = int(rng.integers(0, len(lines)))
            op = int(rng.integers(0, 3))
            if op == 0:
                lines.insert(i, lines[j])
            elif op == 1:
                del lines[i]
            else:
                lines[i], lines[j] = lines[j], lines[i]
            return f"lines {('duplicate', 'drop', 'swap')[op]} {i} {j}", b"\n".join(lines)
    k = int(rng.integers(0, n + 1))                       # garbage tail / splice
    return "garbage tail", data[:k] + rng.integers(0, 256, int(rng.integers(1, 200))).astype(np.uint8).tobytes()


# ----------------------------------------------------------------------------- checking a read


def revalidate(ds) -> None:
    """Rebuild ``ds`` through its constructor (which validates) and check its bounds are finite; raises
    AssertionError when the reader returned something the data model would refuse."""
    try:
        if isinstance(ds, PointCloud):
            PointCloud(ds.points, normals=ds.normals, radii=ds.radii, colors=ds.colors, point_data=ds.point_data)
        elif isinstance(ds, TriangleMesh):
            TriangleMesh(ds.points, ds.faces, normals=ds.normals, colors=ds.colors, point_data=ds.point_data,
                         cell_data=ds.cell_data)
        elif isinstance(ds, ImageData):
            ImageData(ds.dims, ds.origin, ds.spacing, point_data=ds.point_data, cell_data=ds.cell_data,
                      times=ds.times)
        elif isinstance(ds, RectilinearGrid):
            RectilinearGrid(*ds.coords, point_data=ds.point_data, cell_data=ds.cell_data, times=ds.times)
        elif isinstance(ds, StructuredGrid):
            StructuredGrid(ds.grid_points, point_data=ds.point_data, cell_data=ds.cell_data, times=ds.times)
        elif isinstance(ds, UnstructuredGrid):
            UnstructuredGrid(ds.points, ds.cell_types, ds.connectivity, ds.offsets, point_data=ds.point_data,
                             cell_data=ds.cell_data)
        else:
            raise AssertionError(f"a reader returned {type(ds).__name__}")
    except DatasetError as exc:
        raise AssertionError(f"the reader returned an invalid dataset: {exc}") from None
    if ds.n_points:
        assert np.isfinite(np.asarray(ds.bounds, float)).all(), ds.bounds


class _Hang(Exception):
    pass


def _alarm(signum, frame):
    raise _Hang()


def read_case(path: Path, seconds: float = CASE_SECONDS) -> str:
    """Read ``path``: ``"ok"`` (a valid dataset) or ``"DatasetError"`` (naming the file). Anything else
    raises AssertionError saying what escaped."""
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        ds = io.read(path)
    except DatasetError as exc:
        assert path.name in str(exc), f"the error does not name the file: {exc}"
        return "DatasetError"
    except _Hang:
        raise AssertionError(f"no answer within {seconds} s") from None
    except Exception as exc:  # noqa: BLE001 - any other exception is the bug this test looks for
        raise AssertionError(f"{type(exc).__name__} escaped: {exc}") from None
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    revalidate(ds)
    return "ok"


def fuzz_format(label: str, files: list[Path], work: Path, cases: int, seed: int):
    """Yield (case number, what was mutated, outcome) for ``cases`` mutations of ``files`` (the main file,
    or a companion data file in a third of the cases)."""
    rng = np.random.default_rng([seed, sum(label.encode())])
    work.mkdir(parents=True, exist_ok=True)
    originals = [f.read_bytes() for f in files]
    copies = [work / f.name for f in files]
    for i in range(cases):
        for c, data in zip(copies, originals):
            c.write_bytes(data)
        target = 1 if len(files) > 1 and rng.random() < 0.33 else 0
        data = originals[target]
        what = []
        for _ in range(1 if rng.random() < 0.6 else int(rng.integers(2, 4))):
            w, data = mutate(data, rng)
            what.append(w)
        copies[target].write_bytes(data)
        yield i, f"{copies[target].name}: {'; '.join(what)}", copies[0]


@pytest.fixture(scope="module")
def samples(tmp_path_factory):
    return make_samples(tmp_path_factory.mktemp("valid"))


FORMATS = ["ply-ascii", "ply-le", "ply-be", "obj", "off", "stl-ascii", "stl-binary", "xyz", "pts", "nrrd",
           "nrrd-gzip", "nhdr+raw", "mha", "mhd+raw", "nii", "nii.gz", "vti", "vti-base64-zlib", "vtr", "vts",
           "vtu", "vtu-ascii", "vtu-polygons", "vtp", "vtp-ascii"]


def test_samples_read_back(samples):
    assert sorted(samples) == sorted(FORMATS)
    for label, files in samples.items():
        assert read_case(files[0]) == "ok", label


@pytest.mark.parametrize("label", FORMATS)
def test_mutated_files_read_or_raise_dataset_error(samples, tmp_path, label):
    t0 = time.perf_counter()
    outcomes = {"ok": 0, "DatasetError": 0}
    for i, what, main in fuzz_format(label, samples[label], tmp_path / label, CASES_PER_FORMAT, seed=8):
        try:
            outcomes[read_case(main)] += 1
        except AssertionError as exc:
            raise AssertionError(f"{label} case {i} ({what}): {exc}") from None
    # the mutations reach the readers' checks: most cases are refused, and the run stays short
    assert outcomes["DatasetError"] >= CASES_PER_FORMAT // 4, outcomes
    assert time.perf_counter() - t0 < 60


def test_nifti_gzip_bomb_inflates_only_what_the_header_claims(tmp_path):
    """A .nii.gz whose stream goes on for 128 MiB of zeros past the image: the image is read, the rest is
    never inflated into memory."""
    p = tmp_path / "samples"
    files = make_samples(p)
    raw = gzip.decompress(files["nii.gz"][0].read_bytes())
    bomb = tmp_path / "bomb.nii.gz"
    with gzip.open(bomb, "wb", compresslevel=9) as f:
        f.write(raw)
        f.write(b"\0" * (128 * 1024**2))
    assert bomb.stat().st_size < 1024**2
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        assert read_case(bomb) == "ok"
    finally:
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    assert time.perf_counter() - t0 < 5
    assert peak < 16 * 1024**2, peak
    shutil.rmtree(p)

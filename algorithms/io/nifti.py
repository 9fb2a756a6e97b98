"""NIfTI-1 single-file volumes: ``.nii`` and ``.nii.gz``, read and write, both byte orders.

Reading: the byte order is detected from ``sizeof_hdr == 348``; datatypes uint8, int8, int16, uint16,
int32, uint32, int64, uint64, float32, float64 and RGB24/RGBA32 (as 3/4 components); ``pixdim`` ->
spacing (absolute values); ``scl_slope``/``scl_inter`` applied when the slope is neither 0 nor an
identity (result float32, float64 for float64 data); ``vox_offset``; dim[4] > 1 -> time axis
(``toffset + i * pixdim[4]``); dim[5] > 1 -> components. Origin: the sform translation when the sform
is diagonal with positive entries, else the qform offset when the quaternion is the identity, else 0
(the volume is then shown in index space times spacing, as VTK does). The attribute is named after
``intent_name`` when set, else ``"scalars"``.

Writing: ``write(path, image, scalar=None, byte_order="<")`` stores one point array; ``byte_order``
``">"`` writes a big-endian file. The sform and qform (code 1) carry the origin and spacing.
"""
from __future__ import annotations

import gzip
import struct
from pathlib import Path

import numpy as np

from ..core.datasets import ImageData
from . import atomic_write, register_reader, register_writer
from .raw import (
    decompress_bounded,
    element_count,
    fail,
    file_to_grid,
    grid_to_flat,
    make_image,
    pick_array,
    read_exact,
    split_attr,
    to_array,
    writable,
)

_DTYPES = {2: ("u1", 1), 4: ("i2", 1), 8: ("i4", 1), 16: ("f4", 1), 64: ("f8", 1), 256: ("i1", 1),
           512: ("u2", 1), 768: ("u4", 1), 1024: ("i8", 1), 1280: ("u8", 1), 128: ("u1", 3), 2304: ("u1", 4)}
_UNSUPPORTED = {1: "binary", 32: "complex64", 1536: "float128", 1792: "complex128", 2048: "complex256"}
_CODES = {"u1": 2, "i2": 4, "i4": 8, "f4": 16, "f8": 64, "i1": 256, "u2": 512, "u4": 768, "i8": 1024, "u8": 1280}


def _open_header(path: Path) -> tuple[bytes, bool, int]:
    """(first bytes incl. header, gzipped, compressed file size)."""
    size = path.stat().st_size
    if size == 0:
        raise fail(path, "empty file (expected a 348-byte NIfTI-1 header)")
    with open(path, "rb") as f:
        magic = f.read(2)
        f.seek(0)
        if magic == b"\x1f\x8b":
            head = bytes(decompress_bounded(path, f, 348, "gzip", 0, available=size))
            return head, True, size
        head = f.read(348)
    if len(head) < 348:
        raise fail(path, f"truncated header: {len(head)} bytes, a NIfTI-1 header has 348")
    return head, False, size


@register_reader(".nii", ".nii.gz")
def read_nifti(path, **_ignored) -> ImageData:
    """Read a NIfTI-1 volume (datatypes, scaling and origin as in the module docstring).

    Parameters
    ----------
    path : str or Path
        The ``.nii`` or ``.nii.gz`` file.
    **_ignored
        Options of other readers; ignored.

    Returns
    -------
    ImageData
        One point array named after ``intent_name`` (else ``"scalars"``), ``(nx, ny, nz[, nt][, ncomp])``
        of the file's datatype in native byte order (float32 or float64 after a slope/intercept
        scaling); dim[4] > 1 becomes ``times``.
    """
    path = Path(path)
    head, gz, fsize = _open_header(path)
    bo = None
    for cand in ("<", ">"):
        if struct.unpack(cand + "i", head[:4])[0] == 348:
            bo = cand
    if bo is None:
        raise fail(path, f"byte offset 0: sizeof_hdr is {struct.unpack('<i', head[:4])[0]} "
                         f"(little) / {struct.unpack('>i', head[:4])[0]} (big), expected 348: not NIfTI-1")
    magic = head[344:348]
    if magic not in (b"n+1\x00", b"ni1\x00"):
        raise fail(path, f"byte offset 344: bad magic {magic!r} (expected b'n+1\\x00')")
    if magic == b"ni1\x00":
        raise fail(path, "byte offset 344: magic 'ni1' means a .hdr/.img pair; only single-file .nii is supported")
    u = lambda fmt, off: struct.unpack_from(bo + fmt, head, off)
    dim = u("8h", 40)
    ndim = dim[0]
    if not 1 <= ndim <= 7:
        raise fail(path, f"byte offset 40: dim[0] = {ndim}, expected 1..7")
    shape = list(dim[1:1 + ndim])
    if min(shape) < 1:
        raise fail(path, f"byte offset 42: dimensions must be >= 1, got {shape}")
    if ndim > 5 and any(s != 1 for s in shape[5:]):
        raise fail(path, f"byte offset 40: {ndim}-D data with dims {shape} not supported (at most 5-D)")
    shape = (shape + [1] * 5)[:5]
    datatype, bitpix = u("2h", 70)
    if datatype in _UNSUPPORTED:
        raise fail(path, f"byte offset 70: datatype {datatype} ({_UNSUPPORTED[datatype]}) not supported")
    if datatype not in _DTYPES:
        raise fail(path, f"byte offset 70: unknown datatype code {datatype}")
    code, ncomp_t = _DTYPES[datatype]
    dt = np.dtype(code).newbyteorder(bo)
    if bitpix != dt.itemsize * 8 * ncomp_t:
        raise fail(path, f"byte offset 72: bitpix {bitpix} does not match datatype {datatype} "
                         f"({dt.itemsize * 8 * ncomp_t} bits)")
    pixdim = u("8f", 76)
    vox_offset = u("f", 108)[0]
    slope, inter = u("2f", 112)
    toffset = u("f", 132)[0]
    if not np.isfinite(vox_offset) or vox_offset < 348 or vox_offset != int(vox_offset):
        raise fail(path, f"byte offset 108: bad vox_offset {vox_offset}")
    vox_offset = int(vox_offset)
    qform_code, sform_code = u("2h", 252)
    quat = u("3f", 256)
    qoff = u("3f", 268)
    srow = np.array(u("12f", 280), float).reshape(3, 4)
    name = head[328:344].split(b"\x00")[0].decode("latin-1").strip() or "scalars"

    nx, ny, nz, nt, nc = shape
    ncomp = nc * ncomp_t
    count = element_count(path, "byte offset 40: dims", [nx, ny, nz, nt, ncomp])
    need = count * dt.itemsize
    with open(path, "rb") as f:
        if gz:
            buf = decompress_bounded(path, f, vox_offset + need, "gzip", 0, available=fsize)
            buf = memoryview(buf)[vox_offset:]
        else:
            if vox_offset + need > fsize:
                raise fail(path, f"truncated data: header claims {need} data bytes at byte offset "
                                 f"{vox_offset}, file has {max(fsize - vox_offset, 0)}")
            f.seek(vox_offset)
            buf = read_exact(path, f, need, vox_offset)
    flat = to_array(path, buf, dt, count)
    if nc > 1 and ncomp_t > 1:
        raise fail(path, "RGB data with a 5th dimension not supported")
    if ncomp_t > 1:  # RGB triplets are interleaved per voxel
        arr = file_to_grid(flat, (nx, ny, nz), ncomp_t, nt if nt > 1 else None, comp_first=True)
    else:
        arr = file_to_grid(flat, (nx, ny, nz), nc, nt if nt > 1 else None, comp_first=False)
    if np.isfinite(slope) and np.isfinite(inter) and slope != 0 and not (slope == 1 and inter == 0):
        ft = np.float64 if dt.itemsize == 8 and dt.kind == "f" else np.float32
        fin_before = np.isfinite(arr).sum() if arr.dtype.kind == "f" else arr.size
        with np.errstate(over="ignore", invalid="ignore"):
            arr = arr.astype(ft) * ft(slope) + ft(inter)
        if np.isfinite(arr).sum() < fin_before:
            raise fail(path, f"scl_slope {slope:g} / scl_inter {inter:g} (bytes 112-119) overflow {np.dtype(ft).name} "
                             f"for some voxels")

    spacing = []
    for i in range(3):
        s = abs(float(pixdim[i + 1])) if i < ndim else 1.0
        spacing.append(s if np.isfinite(s) and s > 0 else 1.0)
    origin = np.zeros(3)
    lin = srow[:, :3]
    if sform_code > 0 and np.isfinite(srow).all() and np.allclose(lin, np.diag(np.diag(lin))) \
            and (np.diag(lin) > 0).all():
        origin = srow[:, 3].copy()
    elif qform_code > 0 and np.allclose(quat, 0) and pixdim[0] >= 0 and np.isfinite(qoff).all():
        origin = np.array(qoff, float)
    times = None
    if nt > 1:
        step = float(pixdim[4]) if np.isfinite(pixdim[4]) and pixdim[4] > 0 else 1.0
        t0 = float(toffset) if np.isfinite(toffset) else 0.0
        times = t0 + np.arange(nt) * step
    return make_image(path, (nx, ny, nz), origin, spacing, {name: arr}, times=times)


@register_writer(".nii", ".nii.gz")
def write_nifti(path, ds, scalar: str | None = None, byte_order: str = "<", **_ignored) -> None:
    """Write one point array as a single-file NIfTI-1 volume (gzip-compressed for ``.nii.gz``).

    Parameters
    ----------
    path : str or Path
        The ``.nii`` or ``.nii.gz`` file.
    ds : ImageData
        The volume; a time axis becomes dim[4], components dim[5]. No dimension may exceed 32767.
    scalar : str, optional
        The point array; may be omitted when ``ds`` has exactly one.
    byte_order : str
        ``"<"`` (little-endian) or ``">"`` (big-endian).
    """
    path = Path(path)
    if byte_order not in ("<", ">"):
        raise fail(path, f"byte_order must be '<' or '>', got {byte_order!r}")
    name, a = pick_array(path, ds, scalar)
    a = writable(path, np.asarray(a))
    ncomp, nt = split_attr(ds, a)
    dt = a.dtype.newbyteorder(byte_order)
    code = _CODES[dt.str[1:]]
    nx, ny, nz = ds.dims
    dims = [nx, ny, nz, nt or 1, ncomp]
    ndim = 5 if ncomp > 1 else 4 if nt else 3
    if max(dims) > 32767:
        raise fail(path, f"dimension {max(dims)} exceeds the NIfTI-1 limit of 32767")
    bo = byte_order
    hdr = bytearray(352)
    struct.pack_into(bo + "i", hdr, 0, 348)
    struct.pack_into(bo + "8h", hdr, 40, ndim, *dims, 1, 1)
    struct.pack_into(bo + "3f", hdr, 56, 0, 0, 0)  # intent_p1..3
    struct.pack_into(bo + "h", hdr, 68, 1007 if ncomp > 1 else 0)  # NIFTI_INTENT_VECTOR
    struct.pack_into(bo + "2h", hdr, 70, code, dt.itemsize * 8)
    t = ds.times
    dt_step = float(t[1] - t[0]) if t is not None and len(t) > 1 else 1.0
    struct.pack_into(bo + "8f", hdr, 76, 1.0, *[float(s) for s in ds.spacing], dt_step if nt else 1.0, 1, 1, 1)
    struct.pack_into(bo + "f", hdr, 108, 352.0)
    struct.pack_into(bo + "2f", hdr, 112, 1.0, 0.0)
    hdr[123] = 2 | (8 if nt else 0)  # xyzt_units: mm, s
    struct.pack_into(bo + "f", hdr, 132, float(t[0]) if nt else 0.0)
    hdr[148:148 + 16] = b"splatview".ljust(16, b"\x00")
    struct.pack_into(bo + "2h", hdr, 252, 1, 1)
    struct.pack_into(bo + "6f", hdr, 256, 0, 0, 0, *[float(o) for o in ds.origin])
    sx, sy, sz = (float(s) for s in ds.spacing)
    ox, oy, oz = (float(o) for o in ds.origin)
    struct.pack_into(bo + "12f", hdr, 280, sx, 0, 0, ox, 0, sy, 0, oy, 0, 0, sz, oz)
    nm = str(name).encode("utf-8")
    if name != "scalars" and len(nm) <= 16:
        hdr[328:328 + len(nm)] = nm
    hdr[344:348] = b"n+1\x00"
    flat = grid_to_flat(a, ncomp, comp_first=False).astype(dt, copy=False)
    payload = bytes(hdr) + flat.tobytes()
    with atomic_write(path) as f:
        if path.name.lower().endswith(".gz"):
            with gzip.GzipFile(fileobj=f, mode="wb", mtime=0, compresslevel=6) as g:
                g.write(payload)
        else:
            f.write(payload)


def header_info(path) -> dict:
    """The main header fields of a NIfTI-1 file, decoded: ``byte_order`` ("<" or ">"), ``dim``,
    ``datatype``, ``bitpix``, ``pixdim``, ``vox_offset``, ``scl_slope``, ``scl_inter``,
    ``qform_code``, ``sform_code``, ``gzipped``.

    Parameters
    ----------
    path : str or Path
        A ``.nii`` or ``.nii.gz`` file.

    Returns
    -------
    dict
        The fields above; ``dim`` (8 ints) and ``pixdim`` (8 floats) are tuples, ``gzipped`` a bool.
    """
    path = Path(path)
    head, gz, _ = _open_header(path)
    bo = next((c for c in "<>" if struct.unpack(c + "i", head[:4])[0] == 348), None)
    if bo is None:
        raise fail(path, "byte offset 0: sizeof_hdr is not 348 in either byte order: not NIfTI-1")
    u = lambda fmt, off: struct.unpack_from(bo + fmt, head, off)
    return {"byte_order": bo, "dim": u("8h", 40), "datatype": u("h", 70)[0], "bitpix": u("h", 72)[0],
            "pixdim": u("8f", 76), "vox_offset": u("f", 108)[0], "scl_slope": u("f", 112)[0],
            "scl_inter": u("f", 116)[0], "qform_code": u("h", 252)[0], "sform_code": u("h", 254)[0],
            "gzipped": gz}

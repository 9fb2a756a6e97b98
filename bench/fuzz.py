"""Readers under fuzzing, the long run: seeded mutations of every format's valid file (the same mutations as
tests/algorithms/test_io_fuzz.py, many more cases), plus sparse multi-GB files and gzip / zlib bombs.

Each case is read in a child process with an address-space cap (RLIMIT_AS) and a wall-clock timeout, and
counts as ok (a dataset that passes validation), DatasetError (naming the file), other-exception (a bug),
timeout or over-memory. Prints a markdown table per format and lists the first failing cases.

    python bench/fuzz.py [--cases 2000] [--seed 1] [--memory-gb 4] [--timeout 20] [--formats ply-le,nrrd]
"""
from __future__ import annotations

import argparse
import collections
import gzip
import importlib.util
import multiprocessing as mp
import os
import resource
import sys
import tempfile
import time
import traceback
import zlib
from pathlib import Path

_HERE = Path(__file__).resolve().parent
_CASES = _HERE.parent / "tests" / "algorithms" / "test_io_fuzz.py"   # the suite's samples and mutations
_spec = importlib.util.spec_from_file_location("io_fuzz_cases", _CASES)
cases = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(cases)

OUTCOMES = ("ok", "DatasetError", "other-exception", "timeout", "over-memory")


def _child(path: str, memory: int, conn) -> None:
    resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
    import warnings
    warnings.simplefilter("ignore")
    try:
        out = cases.read_case(Path(path), seconds=10**6)   # the parent keeps the time
        conn.send((out, ""))
    except MemoryError:
        conn.send(("over-memory", "MemoryError"))
    except AssertionError as exc:
        msg = str(exc)
        conn.send(("over-memory" if "MemoryError" in msg else "other-exception", msg[:400]))
    except BaseException as exc:  # noqa: BLE001 - report whatever escaped
        conn.send(("other-exception", "".join(traceback.format_exception_only(type(exc), exc))[:400]))


def run_case(path: Path, memory: int, timeout: float) -> tuple[str, str, float]:
    ctx = mp.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    p = ctx.Process(target=_child, args=(str(path), memory, send))
    t0 = time.perf_counter()
    p.start()
    send.close()
    got = recv.poll(timeout)
    dt = time.perf_counter() - t0
    if not got:
        p.kill()
        p.join()
        return "timeout", f"no answer within {timeout} s", dt
    try:
        out, msg = recv.recv()
    except EOFError:             # the child died (killed by the memory cap)
        out, msg = "over-memory", f"child exited with {p.exitcode}"
    p.join()
    return out, msg, dt


def big_cases(folder: Path, samples: dict) -> list[tuple[str, str, Path]]:
    """Sparse multi-GB files and decompression bombs: (format, what, main file)."""
    out = []
    folder.mkdir(parents=True, exist_ok=True)

    def sparse(name, head: bytes, size: int):
        p = folder / name
        with open(p, "wb") as f:
            f.write(head)
            f.truncate(size)
        return p

    ply = samples["ply-le"][0].read_bytes()
    hdr = ply[:ply.index(b"end_header\n") + 11].replace(b"element vertex 6", b"element vertex 400000000")
    out.append(("ply-le", "sparse 6 GB, 4e8 vertices claimed", sparse("big.ply", hdr, 6 * 1024**3)))
    asc = samples["ply-ascii"][0].read_bytes()
    hdr = asc[:asc.index(b"end_header\n") + 11]
    out.append(("ply-ascii", "sparse 3 GB of NULs after the header", sparse("big_ascii.ply", hdr, 3 * 1024**3)))
    out.append(("stl-binary", "sparse 5 GB, 1e8 triangles claimed",
                sparse("big.stl", b"\0" * 80 + (100_000_000).to_bytes(4, "little"), 5 * 1024**3)))
    out.append(("xyz", "sparse 3 GB text of NULs", sparse("big.xyz", b"0 0 0\n", 3 * 1024**3)))
    nrrd = b"NRRD0004\ntype: float\ndimension: 3\nsizes: 1024 1024 1024\nencoding: raw\n\n"
    out.append(("nrrd", "sparse 4 GB raw volume", sparse("big.nrrd", nrrd, 4 * 1024**3 + len(nrrd))))
    nii = samples["nii"][0].read_bytes()
    out.append(("nii", "sparse 5 GB past a small header", sparse("big.nii", nii, 5 * 1024**3)))
    # bombs: tiny compressed files that inflate to GBs
    z = zlib.compressobj(9)
    bomb = b"".join(z.compress(b"\0" * (64 * 1024**2)) for _ in range(64)) + z.flush()       # 4 GiB of zeros
    p = folder / "bomb.nii.gz"
    raw = gzip.decompress(samples["nii.gz"][0].read_bytes())
    with gzip.open(p, "wb", compresslevel=9) as f:
        f.write(raw)
        for _ in range(64):
            f.write(b"\0" * (64 * 1024**2))
    out.append(("nii.gz", "gzip bomb, 4 GiB of zeros after the image", p))
    g = gzip.compress(b"\0" * (1024**3), compresslevel=9)
    nh = b"NRRD0004\ntype: uint8\ndimension: 3\nsizes: 512 512 512\nencoding: gzip\n\n"
    (folder / "big_gz.nrrd").write_bytes(nh + gzip.compress(b"\0" * (512**3), compresslevel=9))
    out.append(("nrrd-gzip", "a valid 128 MiB volume in a 130 KB file", folder / "big_gz.nrrd"))
    nh2 = nh.replace(b"sizes: 512 512 512", b"sizes: 4 4 4")
    (folder / "bomb_small.nrrd").write_bytes(nh2 + g)
    out.append(("nrrd-gzip", "gzip bomb, 64 bytes claimed, 1 GiB inflated", folder / "bomb_small.nrrd"))
    mha = (b"ObjectType = Image\nNDims = 3\nDimSize = 4 4 4\nElementType = MET_UCHAR\nCompressedData = True\n"
           b"CompressedDataSize = %d\nElementDataFile = LOCAL\n" % len(bomb))
    (folder / "bomb.mha").write_bytes(mha + bomb)
    out.append(("mha", "zlib bomb, 64 bytes claimed, 4 GiB inflated", folder / "bomb.mha"))
    vti = samples["vti-base64-zlib"][0].read_bytes()
    out.append(("vti", "sparse 3 GB after the XML", sparse("big.vti", vti, 3 * 1024**3)))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=2000, help="mutations per format (default 2000)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--memory-gb", type=float, default=4.0, help="address-space cap of each read (default 4)")
    ap.add_argument("--timeout", type=float, default=20.0, help="seconds per case (default 20)")
    ap.add_argument("--formats", default="", help="comma list of format labels (default: all)")
    ap.add_argument("--no-big", action="store_true", help="skip the sparse multi-GB files and bombs")
    a = ap.parse_args(argv)
    memory = int(a.memory_gb * 1024**3)
    labels = [f for f in a.formats.split(",") if f] or cases.FORMATS
    with tempfile.TemporaryDirectory(prefix="splatview-fuzz-") as tmp:
        tmp = Path(tmp)
        samples = cases.make_samples(tmp / "valid")
        table = {lab: collections.Counter() for lab in labels}
        slow = {lab: 0.0 for lab in labels}
        failures = []
        t_start = time.perf_counter()
        from splatview.algorithms.io._text import scan
        scan(b"1\n")                       # compile once, before the children fork
        for lab in labels:
            for i, what, main in cases.fuzz_format(lab, samples[lab], tmp / lab, a.cases, a.seed):
                out, msg, dt = run_case(main, memory, a.timeout)
                table[lab][out] += 1
                slow[lab] = max(slow[lab], dt)
                if out not in ("ok", "DatasetError"):
                    failures.append((lab, f"case {i} ({what})", out, msg))
            print(f"{lab}: {dict(table[lab])}", file=sys.stderr, flush=True)
        if not a.no_big:
            for lab, what, path in big_cases(tmp / "big", samples):
                out, msg, dt = run_case(path, memory, a.timeout)
                key = f"{lab} (large)"
                table.setdefault(key, collections.Counter())[out] += 1
                slow[key] = max(slow.get(key, 0.0), dt)
                if out not in ("ok", "DatasetError"):
                    failures.append((key, what, out, msg))
                print(f"{key}: {what}: {out} in {dt:.1f} s {msg[:120]}", file=sys.stderr, flush=True)
                path.unlink()
        total = time.perf_counter() - t_start
    print(f"\nseed {a.seed}, {a.cases} mutations per format, memory cap {a.memory_gb:g} GB, "
          f"timeout {a.timeout:g} s, {total:.0f} s in all\n")
    print("| format | cases | ok | DatasetError | other-exception | timeout | over-memory | slowest (s) |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for lab, c in table.items():
        if not c:
            continue
        print(f"| {lab} | {sum(c.values())} | " + " | ".join(str(c[o]) for o in OUTCOMES) + f" | {slow[lab]:.2f} |")
    if failures:
        print(f"\n{len(failures)} failing cases (first 30):")
        for lab, what, out, msg in failures[:30]:
            print(f"- {lab} {what}: {out}: {msg}")
    return 1 if failures else 0


if __name__ == "__main__":
    os.environ.setdefault("PYTHONWARNINGS", "ignore")
    sys.exit(main())

"""ASCII point-cloud loading, splatview vs Open3D, on the same generated files in the same run.

One million points with normals and uint8 colors, written as ASCII PLY with 7 significant digits, ASCII
PLY at full float32 precision (9 digits, as splatview writes it) and XYZ (``x y z nx ny nz r g b``; Open3D's
``.xyz`` reader keeps the first three columns, splatview reads all nine).
Each reader runs ``--repeat`` times per file; the best time is reported. Prints a markdown table.

    python bench/io.py [--points 1000000] [--repeat 3]
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

import splatview
from splatview.algorithms.core.datasets import PointCloud


def _rows(cols, fmts) -> bytes:
    n = len(cols[0])
    flat: list = [None] * (n * len(cols))
    for j, c in enumerate(cols):
        flat[j::len(cols)] = c.tolist()
    return ((" ".join(fmts) + "\n") * n % tuple(flat)).encode("ascii")


def make_files(folder: Path, n: int) -> dict[str, Path]:
    rng = np.random.default_rng(0)
    p = rng.random((n, 3)).astype(np.float32)
    nrm = rng.normal(size=(n, 3)).astype(np.float32)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    col = rng.integers(0, 256, (n, 3)).astype(np.uint8)
    pc = PointCloud(p, normals=nrm, colors=col)
    full = folder / "full.ply"
    splatview.write(full, pc, ascii=True)
    data = full.read_bytes()
    head = data[:data.index(b"end_header\n") + 11]
    s7 = folder / "digits7.ply"
    cols = [p[:, 0], p[:, 1], p[:, 2], nrm[:, 0], nrm[:, 1], nrm[:, 2], col[:, 0], col[:, 1], col[:, 2]]
    s7.write_bytes(head + _rows([c.astype(np.float64) if c.dtype.kind == "f" else c for c in cols],
                                ["%.7g"] * 6 + ["%d"] * 3))
    xyz = folder / "points.xyz"
    xyz.write_bytes(_rows(cols, ["%.9g"] * 6 + ["%d"] * 3))      # no header line: what Open3D expects
    return {"ASCII PLY, 7 significant digits": s7, "ASCII PLY, full float32 precision": full, "XYZ": xyz}


def best(fn, repeat: int) -> float:
    t = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        t.append(time.perf_counter() - t0)
    return min(t)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args(argv)
    try:
        import open3d as o3d
        o3d_note = f"Open3D {o3d.__version__}"
    except Exception as exc:  # noqa: BLE001 - not installable for every Python, or missing system libraries
        o3d, o3d_note = None, f"Open3D not available ({type(exc).__name__}: {str(exc)[:80]})"
    from splatview.algorithms.io._text import scan
    scan(b"1\n")                           # the scanner's one-off compilation is not timed
    with tempfile.TemporaryDirectory(prefix="splatview-io-") as tmp:
        files = make_files(Path(tmp), a.points)
        print(f"{a.points} points with normals and colors; best of {a.repeat}; {o3d_note}\n")
        print("| file | size (MB) | splatview (s) | Open3D (s) | splatview / Open3D |")
        print("|---|---:|---:|---:|---:|")
        for label, path in files.items():
            ds = splatview.read(path)
            assert ds.n_points == a.points and ds.normals is not None and ds.colors is not None
            ours = best(lambda: splatview.read(path), a.repeat)
            if o3d is not None:
                pc = o3d.io.read_point_cloud(str(path))
                assert len(pc.points) == a.points
                assert np.allclose(np.asarray(pc.points), ds.points, atol=1e-6)
                theirs = best(lambda: o3d.io.read_point_cloud(str(path)), a.repeat)
                cmp = f"{theirs:.3f} | {ours / theirs:.2f}"
            else:
                cmp = "n/a | n/a"
            print(f"| {label} | {path.stat().st_size / 1e6:.0f} | {ours:.3f} | {cmp} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

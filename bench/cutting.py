"""Benchmark: implicit-plane cut and iso-contour of a 256³ float32 distance field, ours next to
scikit-image's marching cubes and PyVista (VTK) in the same run, same data.

    .venv/bin/python bench/cutting.py [--n 256] [--repeat 3] [--markdown docs/bench-cutting.md]

Times are the best of ``--repeat`` runs after one warm-up run (so numba compilation / cache loading
is excluded). Quality columns for the sphere: triangle count, surface area (exact 4πR²), max |
|v − c| − R | over the vertices.
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from splatview.algorithms.core.datasets import ImageData
from splatview.algorithms.extract.contour import isosurface, marching_cubes
from splatview.algorithms.extract.cutting import cut
from splatview.algorithms.extract.implicit import Plane


def best_of(fn, repeat):
    fn()  # warm-up (numba compile / cache load, VTK pipeline setup)
    ts = []
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return min(ts), out


def mesh_quality(verts, faces, center, radius):
    v = np.asarray(verts, np.float64)
    f = np.asarray(faces)
    area = 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1).sum()
    err = np.abs(np.linalg.norm(v - center, axis=1) - radius).max() if len(v) else float("nan")
    return len(f), area, err


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=256)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--markdown", help="also write the table (with machine info) to this file")
    args = ap.parse_args(argv)
    n = args.n
    center = np.array([n / 2 - 0.7, n / 2 + 0.1, n / 2 - 1.3])
    radius = 0.39 * n
    x = np.arange(n, dtype=np.float32)
    d = np.sqrt((x[:, None, None] - center[0]) ** 2 + (x[None, :, None] - center[1]) ** 2
                + (x[None, None, :] - center[2]) ** 2) - radius
    d = np.asfortranarray(d.astype(np.float32))
    img = ImageData((n, n, n), point_data={"d": d})
    plane = (0.3, 0.5, 0.81, -0.3 * center[0] - 0.5 * center[1] - 0.81 * center[2])
    rows = []

    def add(name, task, t, verts=None, faces=None, quality=True, note=""):
        q = mesh_quality(verts, faces, center, radius) if quality and verts is not None else None
        ntri = len(faces) if faces is not None else None
        rows.append((name, task, t, ntri, q, note))

    # ours
    t, m = best_of(lambda: isosurface(img, "d", 0.0), args.repeat)
    add("splatview isosurface (TriangleMesh + attribute)", "iso-contour", t, m.points, m.faces)
    t, r = best_of(lambda: marching_cubes(d, 0.0), args.repeat)
    add("splatview marching_cubes kernel (index space)", "iso-contour", t, None, r[0], quality=False)
    t, m = best_of(lambda: cut(img, Plane(*plane)), args.repeat)
    add("splatview cut(Plane) (φ eval + contour + attribute)", "plane cut", t, m.points, m.faces, quality=False)

    # scikit-image
    try:
        from skimage.measure import marching_cubes as skmc

        t, (vv, ff, _, _) = best_of(lambda: skmc(d, 0.0), args.repeat)
        add("scikit-image marching_cubes (lewiner)", "iso-contour", t, vv, ff)
    except ImportError:
        rows.append(("scikit-image", "iso-contour", None, None, None, "not installed"))

    # PyVista / VTK
    try:
        import pyvista as pv

        g = pv.ImageData(dimensions=(n, n, n))
        g.point_data["d"] = d.reshape(-1, order="F")
        for method in ("flying_edges", "contour", "marching_cubes"):
            t, s = best_of(lambda: g.contour([0.0], scalars="d", method=method), args.repeat)
            fz = s.faces.reshape(-1, 4)[:, 1:] if s.n_cells else np.zeros((0, 3), int)
            add(f"PyVista contour(method={method!r})", "iso-contour", t, np.asarray(s.points), fz)
        nrm = np.array(plane[:3])
        t, s = best_of(lambda: g.slice(normal=nrm, origin=center), args.repeat)
        add("PyVista slice (vtkCutter, plane)", "plane cut", t, None, np.zeros((s.n_cells, 3)), quality=False)
        pvnote = f"pyvista {pv.__version__}, vtk {pv.vtk_version_info}"
    except ImportError as exc:
        rows.append(("PyVista", "—", None, None, None, f"not installed ({exc})"))
        pvnote = "pyvista not installed"

    import numba
    import skimage

    hdr = ("| implementation | task | time (s) | triangles | area / 4πR² − 1 | max ‖v−c‖−R |\n"
           "|---|---|---:|---:|---:|---:|")
    lines = [hdr]
    for name, task, t, ntri, q, note in rows:
        ts = "—" if t is None else f"{t:.4f}"
        tri = "—" if ntri is None else f"{ntri}"
        if q:
            a = f"{q[1] / (4 * np.pi * radius ** 2) - 1:+.2e}"
            e = f"{q[2]:.4f}"
        else:
            a = e = "—"
        lines.append(f"| {name}{' (' + note + ')' if note else ''} | {task} | {ts} | {tri} | {a} | {e} |")
    table = "\n".join(lines)
    cpu = "unknown"
    try:
        for ln in open("/proc/cpuinfo"):
            if ln.startswith("model name"):
                cpu = ln.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    machine = (f"{n}³ float32 sphere distance field (R = {radius:g}, off-grid center), best of {args.repeat} "
               f"after one warm-up (numba compile excluded).\n"
               f"Machine: {cpu}, {os.cpu_count()} logical cores (shared), Python {platform.python_version()}, "
               f"numpy {np.__version__}, numba {numba.__version__}, scikit-image {skimage.__version__}, {pvnote}.")
    print(machine)
    print()
    print(table)
    if args.markdown:
        Path(args.markdown).write_text(
            f"# Cutting / contouring benchmark\n\n`bench/cutting.py`\n\n{machine}\n\n{table}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

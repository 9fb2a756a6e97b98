"""Benchmark: surface skeletons by shrinking balls, and the sphere-splat frame rate of the results.

    .venv/bin/python bench/skeleton.py [--quick] [--counts 100000,1000000] [--seconds 2] [--markdown OUT.md]

The Stanford bunny (``stanford-bunny.obj`` of the shared data folder; the script says so and stops when it
is absent) is sampled area-uniformly with
:func:`splatview.algorithms.points.sampling.sample_surface` (exact face normals) to 100k and 1M points
(``--quick``: 20k and 100k); one more row takes the mesh-input path (the bunny's vertices with area-weighted
normals, :func:`~splatview.algorithms.skeleton.medial.oriented_cloud`). Per row: the time of
:func:`~splatview.algorithms.skeleton.medial.medial_arrays` (best of ``--repeat``; a small cloud is run
first so one-time costs such as numba compilation are not counted), the centres kept by the stability
guard (default minimum angle 10 degrees), their radii (min / median / max as fractions of the bounding-box
diagonal), and the frame rate of the skeleton at ``--size`` (1280x720) in sphere mode (analytic ray-cast
impostors, the union of spheres) next to GL_POINTS of the same count in the same run, and in sphere mode
with the 10% most important centres kept (:func:`~splatview.algorithms.skeleton.medial.simplify_indices`),
timed as
``bench/render.py`` does: one warm-up frame that uploads the buffers, then frames with ``ctx.finish()``
after each until ``--seconds`` have passed (at least 3 frames; a cell whose frame, estimated from one frame
of an evenly spaced subset of 5,000 balls, would take longer than ``--max-frame`` seconds prints
``n/a (est. ... s/frame)`` instead). The GL renderer string is printed in the
header: on a machine without a GPU that is Mesa llvmpipe (software rasterising on the CPU).
"""
from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
BUNNY = REPO.parent / "shared" / "data" / "stanford-bunny.obj"
sys.path.insert(0, str(REPO))

from splatview.algorithms import io  # noqa: E402
from splatview.algorithms.core.datasets import PointCloud  # noqa: E402
from splatview.algorithms.points.sampling import sample_surface  # noqa: E402
from splatview.algorithms.skeleton.medial import medial_arrays, oriented_cloud, simplify_indices  # noqa: E402
from splatview.app.api import headless_renderer, make_camera  # noqa: E402
from splatview.app.gpu.context import gl_info  # noqa: E402
from splatview.app.scene import Layer, RenderSettings  # noqa: E402

COLUMNS = ("input", "points", "skeleton s", "centres kept", "kept %", "radius min / median / max (diag)",
           "sphere fps", "GL_POINTS fps", "sphere / points", "sphere fps, 10% kept")
PROBE = 5_000     # balls drawn once to estimate a frame's time before timing frame rates


def fps(renderer, layer, mode, size, seconds):
    """Frames per second of ``layer`` in ``mode`` at its default framing (bench/render.py's timing)."""
    st = RenderSettings(mode=mode)
    cam = make_camera(None, [layer], size, up="y", settings=st)
    renderer.render([layer], cam, st, size)
    renderer.ctx.finish()
    frames, t0 = 0, time.perf_counter()
    while True:
        renderer.render([layer], cam, st, size)
        renderer.ctx.finish()
        frames += 1
        el = time.perf_counter() - t0
        if (el >= seconds and frames >= 3) or el > 4 * seconds:
            return frames / el


def frame_estimate(renderer, cloud, mode, size, probe=PROBE):
    """Seconds one frame of ``cloud`` in ``mode`` would take, from one frame of an evenly spaced subset of
    ``probe`` points scaled by the count (the fragment work grows with the number of balls at equal radii)."""
    n = len(cloud.points)
    if n <= probe:
        return 0.0
    rows = np.linspace(0, n - 1, probe).astype(np.int64)
    sub = Layer("probe", PointCloud(np.asarray(cloud.points)[rows], radii=np.asarray(cloud.radii)[rows]))
    st = RenderSettings(mode=mode)
    cam = make_camera(None, [Layer("all", cloud)], size, up="y", settings=st)
    renderer.render([sub], cam, st, size)
    renderer.ctx.finish()
    t = time.perf_counter()
    renderer.render([sub], cam, st, size)
    renderer.ctx.finish()
    renderer.forget([])
    return (time.perf_counter() - t) * n / probe


def rate(renderer, layer, mode, size, seconds, max_frame):
    """The frame rate, or a string saying it was not measured because a frame would take too long."""
    est = frame_estimate(renderer, layer.dataset, mode, size)
    if est > max_frame:
        return f"n/a (est. {est:.0f} s/frame)"
    return f"{fps(renderer, layer, mode, size, seconds):.2f}"


def row(renderer, name, points, normals, size, seconds, repeat, max_frame):
    """One table row: the skeleton of (points, normals), timed, and its frame rates."""
    best, res = np.inf, None
    for _ in range(repeat):
        t = time.perf_counter()
        res = medial_arrays(points, normals)
        best = min(best, time.perf_counter() - t)
    diag = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    k = len(res.radius)
    cells = {"input": name, "points": f"{len(points):,}", "skeleton s": f"{best:.2f}", "centres kept": f"{k:,}",
             "kept %": f"{100.0 * k / len(points):.1f}"}
    if k == 0:
        cells.update({c: "n/a (no centres)" for c in COLUMNS[5:]})
        return cells
    q = np.quantile(res.radius, [0.0, 0.5, 1.0]) / diag
    cells["radius min / median / max (diag)"] = f"{q[0]:.2e} / {q[1]:.2e} / {q[2]:.2e}"
    layer = Layer(name, PointCloud(res.centers, radii=res.radius))
    sphere = rate(renderer, layer, "sphere", size, seconds, max_frame)
    pts = rate(renderer, layer, "points", size, seconds, max_frame)
    renderer.forget([])
    ratio = f"{float(sphere) / float(pts):.4f}" if not (sphere + pts).count("n/a") else "n/a"
    rows = simplify_indices(res, 0.1)
    simple = Layer(f"{name} 10%", PointCloud(res.centers[rows], radii=res.radius[rows]))
    cells.update({"sphere fps": sphere, "GL_POINTS fps": pts, "sphere / points": ratio,
                  "sphere fps, 10% kept": rate(renderer, simple, "sphere", size, seconds, max_frame)})
    renderer.forget([])
    return cells


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="20k and 100k points instead of 100k and 1M")
    ap.add_argument("--counts", help="comma-separated sample counts (overrides --quick)")
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--seconds", type=float, default=2.0, help="rendering time per frame-rate cell")
    ap.add_argument("--repeat", type=int, default=1, help="skeleton runs per row (best time is shown)")
    ap.add_argument("--max-frame", type=float, default=30.0,
                    help="skip a frame-rate cell whose frame is estimated to take longer (seconds)")
    ap.add_argument("--markdown", help="also write the table to this file")
    a = ap.parse_args(argv)
    if not BUNNY.exists():
        print(f"stanford-bunny.obj not found in the shared data folder ({BUNNY.parent.name}); nothing to measure")
        return 1
    counts = [int(x) for x in a.counts.split(",")] if a.counts else ([20_000, 100_000] if a.quick
                                                                      else [100_000, 1_000_000])
    size = tuple(int(x) for x in a.size.split("x"))
    renderer = headless_renderer()
    mesh = io.read(BUNNY)
    warm = sample_surface(mesh, 2_000, seed=1)
    medial_arrays(np.asarray(warm.points, np.float64), np.asarray(warm.normals, np.float64))
    rows = []
    p, n = oriented_cloud(mesh)
    rows.append(row(renderer, "bunny mesh vertices", p, n, size, a.seconds, a.repeat, a.max_frame))
    print(" ".join(f"{c}={v}" for c, v in rows[-1].items()), flush=True)
    for count in counts:
        cloud = sample_surface(mesh, count, seed=0)
        rows.append(row(renderer, "bunny sampled", np.asarray(cloud.points, np.float64),
                        np.asarray(cloud.normals, np.float64), size, a.seconds, a.repeat, a.max_frame))
        print(" ".join(f"{c}={v}" for c, v in rows[-1].items()), flush=True)
    gl = gl_info(renderer.ctx)
    if "llvmpipe" in gl:
        gl += " (software rasteriser on the CPU, no GPU)"
    head = (f"Skeleton (shrinking balls, min angle 10 deg) on the Stanford bunny; Python {platform.python_version()}, "
            f"{platform.machine()}; frame rates at {size[0]}x{size[1]} on GL: {gl}")
    lines = [head, "", "| " + " | ".join(COLUMNS) + " |", "|---|" + "---:|" * (len(COLUMNS) - 1)]
    lines += ["| " + " | ".join(r.get(c, "") for c in COLUMNS) + " |" for r in rows]
    out = "\n".join(lines)
    print("\n" + out)
    if a.markdown:
        Path(a.markdown).write_text(out + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

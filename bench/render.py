"""Rendering benchmark: frames per second of each render mode at 1280x720, next to GL_POINTS of the
same count in the same run.

    python bench/render.py [--counts 100000,1000000,10000000] [--size 1280x720] [--seconds 3]

Data: a unit sphere sampled uniformly (normals exact, splat radii set to 1.5x the mean spacing so no
KD-tree is needed at 10M), default camera framing. Each cell renders frames until ``--seconds`` have
passed (at least 3 frames, after one warm-up frame that uploads the buffers) and calls ctx.finish()
after every frame. Prints a markdown table with the GL renderer string.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from splatview.algorithms.core.datasets import PointCloud
from splatview.app.api import headless_renderer, make_camera
from splatview.app.gpu.context import gl_info
from splatview.app.scene import Layer, RenderSettings

MODES = ["points", "disc", "gaussian", "sphere"]


def sphere(n: int, seed: int = 0) -> PointCloud:
    rng = np.random.default_rng(seed)
    p = rng.standard_normal((n, 3)).astype(np.float32)
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    r = np.full(n, 1.5 * np.sqrt(4 * np.pi / n / np.pi), np.float32)
    return PointCloud(p, normals=p, radii=r)


def fps(renderer, layer, mode, size, seconds, primitive="quads"):
    st = RenderSettings(mode=mode, splat_primitive=primitive)
    cam = make_camera((-60, 25, 2.6), [layer], size)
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--counts", default="100000,1000000,10000000")
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--primitive", choices=("auto", "points", "quads"), default="quads",
                    help="disc/Gaussian splats as instanced quads (the default), point sprites, or auto "
                         "(sprites when they fit)")
    a = ap.parse_args(argv)
    size = tuple(int(x) for x in a.size.split("x"))
    counts = [int(x) for x in a.counts.split(",")]
    r = headless_renderer()
    print(f"GL: {gl_info(r.ctx)}; size {size[0]}x{size[1]}; splat primitive {a.primitive}\n")
    print("| splats | " + " | ".join(f"{m} fps" for m in MODES) + " | disc / points | gaussian / points |")
    print("|---:|" + "---:|" * (len(MODES) + 2))
    for n in counts:
        try:
            layer = Layer(f"sphere {n}", sphere(n))
            res = {m: fps(r, layer, m, size, a.seconds, a.primitive) for m in MODES}
        except MemoryError:
            print(f"| {n:,} | out of memory |")
            continue
        r.forget([])
        row = " | ".join(f"{res[m]:.2f}" for m in MODES)
        print(f"| {n:,} | {row} | {res['disc'] / res['points']:.2f} | {res['gaussian'] / res['points']:.2f} |",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""``splatview render``: headless rendering to PNG, numbered frames, MP4/GIF, or thumbnails.

    splatview render FILE [FILE...] -o OUT.png [--mode points|disc|gaussian|sphere|mesh] [--size WxH]
                     [--camera AZ,EL,DIST] [--fov DEG] [--ortho] [--radius-scale S] [--color R,G,B]
                     [--lighting on|off] [--background R,G,B] [--scalar NAME --colormap NAME] [--edl]
    splatview render FILE --camera-path PATH.json -o DIR/ | OUT.mp4 | OUT.gif
    splatview render A.ply B.ply --thumbnails DIR/
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from splatview.algorithms.core.datasets import PointCloud

from ..cli import CLIError
from ..scene import MODES, Layer, RenderSettings
from ._common import TerminalProgress, on_off, parse_color, parse_floats, parse_size, read_dataset


def add_render_options(p) -> None:
    """Add the options that map onto :class:`~splatview.app.scene.RenderSettings` and the camera
    (shared by ``render`` and ``view``).

    Parameters
    ----------
    p : argparse.ArgumentParser
    """
    p.add_argument("--mode", choices=MODES, help="render mode (default: by dataset type)")
    p.add_argument("--size", type=parse_size, help="image size WxH (default 800x600, or the camera path's)")
    p.add_argument("--camera", type=parse_floats(3, "camera"), metavar="AZ,EL,DIST",
                   help="azimuth and elevation in degrees, distance in bounding-sphere radii (default: azimuth "
                        "-60, elevation 25, the data filling 90%% of the image's width or height)")
    p.add_argument("--fov", type=float, default=45.0, help="vertical field of view in degrees")
    p.add_argument("--ortho", action="store_true", help="orthographic projection")
    p.add_argument("--up", choices=("x", "-x", "y", "-y", "z", "-z"), default="z",
                   help="world axis shown upward (y for the Stanford scans)")
    p.add_argument("--radius-scale", type=float, default=1.0)
    p.add_argument("--px-clamp", type=parse_floats(2, "px-clamp"), metavar="MIN,MAX",
                   help="splat radius limits in pixels")
    p.add_argument("--splat-k", type=int, default=10, help="neighbours for splat radii (k-th nearest)")
    p.add_argument("--cutoff", type=float, default=2.0, help="Gaussian cutoff (standard deviations at the disc border)")
    p.add_argument("--eps", type=float, default=1.0, help="Gaussian visibility offset in median splat radii")
    p.add_argument("--color", type=parse_color, help="uniform color R,G,B (0-1 or 0-255)")
    p.add_argument("--lighting", type=on_off, default=True, metavar="on|off")
    p.add_argument("--two-sided", type=on_off, default=True, metavar="on|off", help="off: back-face culling")
    p.add_argument("--background", type=parse_color, default=(0.12, 0.12, 0.14))
    p.add_argument("--scalar", help="color by this attribute")
    p.add_argument("--colormap", default="viridis")
    p.add_argument("--range", type=parse_floats(2, "range"), metavar="LO,HI", help="scalar range of the colormap")
    p.add_argument("--edl", action="store_true", help="eye-dome lighting post pass")
    p.add_argument("--bbox", action="store_true", help="draw the bounding box")
    p.add_argument("--wireframe", action="store_true", help="mesh edges over the surface")
    p.add_argument("--shading", choices=("flat", "gouraud", "phong"), default="phong")
    p.add_argument("--sphere-variant", choices=("analytic", "texture"), default="analytic")
    p.add_argument("--point-size", type=float, default=2.0)
    p.add_argument("--time", type=int, default=0, metavar="T", help="time step drawn for grids with a time axis")
    p.add_argument("--volume", choices=("slices", "surface"), default="slices",
                   help="grids: three axis slices or the boundary surface")
    p.add_argument("--no-legend", action="store_true")


def settings_from_args(args) -> RenderSettings:
    """The render settings the options of :func:`add_render_options` ask for.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed with :func:`add_render_options`'s options.

    Returns
    -------
    RenderSettings
        Validated.

    Raises
    ------
    CLIError
        When ``--splat-k`` is outside [1, 256].
    ValueError
        When a setting is out of its range (from :meth:`RenderSettings.validate`).
    """
    kw = dict(mode=args.mode, radius_scale=args.radius_scale, splat_k=args.splat_k, gauss_cutoff=args.cutoff,
              gauss_eps=args.eps, color=args.color, lighting=args.lighting, two_sided=args.two_sided,
              background=args.background, scalar=args.scalar, colormap=args.colormap, scalar_range=args.range,
              edl=args.edl, bbox=args.bbox, wireframe=args.wireframe, shading=args.shading,
              sphere_variant=args.sphere_variant, point_size=args.point_size,
              volume_style=args.volume, legend=not args.no_legend)
    if args.px_clamp:
        kw["px_clamp"] = args.px_clamp
    if args.splat_k < 1 or args.splat_k > 256:
        raise CLIError(f"--splat-k must be in [1, 256], got {args.splat_k}")
    return RenderSettings(**kw)


def load_layers(files, settings: RenderSettings, time_index: int = 0) -> list[Layer]:
    """Read each file into a layer named after the file; in sphere mode a cloud with radii is drawn as
    spheres.

    Parameters
    ----------
    files : iterable of str or path-like
    settings : RenderSettings
        Its ``mode``, ``scalar`` and ``colormap`` are checked against the data.
    time_index : int
        Time step drawn for grids with a time axis.

    Returns
    -------
    list of Layer
        In the order of ``files``.

    Raises
    ------
    CLIError
        When ``settings.scalar`` is set and no input has a point or cell attribute of that name.
    ValueError
        For an unknown colormap name.
    """
    from .. import colormaps
    layers = []
    for f in files:
        ds = read_dataset(f)
        spheres = settings.mode == "sphere" and isinstance(ds, PointCloud) and ds.radii is not None
        layers.append(Layer(Path(f).name, ds, as_spheres=spheres, time_index=time_index))
    if settings.scalar:
        if not any(settings.scalar in {**ly.dataset.point_data, **ly.dataset.cell_data} for ly in layers):
            have = sorted({k for ly in layers for k in list(ly.dataset.point_data) + list(ly.dataset.cell_data)})
            raise CLIError(f"no attribute {settings.scalar!r} in the input (have: {', '.join(have) or 'none'})")
        colormaps.table(settings.colormap)  # validates the name
    return layers


def register(sub) -> None:
    """Add the ``render`` subcommand.

    Parameters
    ----------
    sub : argparse subparsers action
        What ``ArgumentParser.add_subparsers()`` returned.
    """
    p = sub.add_parser("render", help="render headless to PNG, frames, video or thumbnails")
    p.add_argument("files", nargs="+")
    p.add_argument("-o", "--output", help="OUT.png, DIR/ (camera path frames), OUT.mp4 or OUT.gif")
    p.add_argument("--camera-path", help="nerfstudio camera_path.json or keyframe JSON")
    p.add_argument("--thumbnails", metavar="DIR", help="one thumbnail per input file")
    add_render_options(p)
    p.set_defaults(func=run)


def run(args) -> int:
    """Render the inputs: one PNG, a camera path's frames (a folder of PNGs, MP4 or GIF), or one thumbnail
    per input file.

    Parameters
    ----------
    args : argparse.Namespace
        ``files``, ``output``, ``camera_path``, ``thumbnails`` and the render options.

    Returns
    -------
    int
        0; with ``--thumbnails`` 1 when some file failed (each failure printed, the rest rendered).

    Raises
    ------
    CLIError
        Without ``-o`` (and no ``--thumbnails``), for a ``--time`` a layer does not have, an output that is
        not a ``.png`` (a folder, ``.mp4`` or ``.gif`` with a camera path), or an empty camera path.
    """
    from ..api import draw_legend, headless_renderer, make_camera

    settings = settings_from_args(args)
    if args.thumbnails:
        return _thumbnails(args, settings)
    if not args.output:
        raise CLIError("render needs -o OUT.png (or --thumbnails DIR)")
    layers = load_layers(args.files, settings, args.time)
    for ly in layers:
        n_t = getattr(ly.dataset, "n_times", 0)
        if args.time and not 0 <= args.time < max(n_t, 1):
            raise CLIError(f"--time {args.time}: {ly.name} has {n_t or 'no'} time steps")
    renderer = headless_renderer()
    if args.camera_path:
        return _render_path(args, layers, settings, renderer)
    size = args.size or (800, 600)
    cam = make_camera(args.camera, layers, size, fov=args.fov, ortho=args.ortho, up=args.up, settings=settings)
    frame = renderer.render(layers, cam, settings, size)
    img = frame.rgb()
    if frame.legend is not None:
        img = draw_legend(img, *frame.legend)
    out = Path(args.output)
    _save_png(out, img)
    print(f"wrote {out} ({size[0]}x{size[1]}, {renderer.last_stats.get('splats', 0)} splats, "
          f"{renderer.last_stats.get('triangles', 0)} triangles)")
    return 0


def _save_png(path: Path, img: np.ndarray) -> None:
    from PIL import Image

    from splatview.algorithms.io import atomic_write
    if path.suffix.lower() != ".png":
        raise CLIError(f"{path}: output image must be a .png")
    with atomic_write(path) as f:
        Image.fromarray(img).save(f, format="PNG")


def _render_path(args, layers, settings, renderer) -> int:
    from ..camera_path import read_camera_path

    cp = read_camera_path(args.camera_path)
    n = cp.frame_count
    if n == 0:
        raise CLIError(f"{args.camera_path}: the camera path has no frames")
    size = args.size or (cp.render_width, cp.render_height)
    out = Path(args.output)
    video = out.suffix.lower() in (".mp4", ".gif")
    if not video and out.suffix and not out.is_dir():
        raise CLIError(f"{out}: a camera path renders to a folder (no extension), OUT.mp4 or OUT.gif; "
                       f"{out.suffix!r} is none of these")
    if not video:
        out.mkdir(parents=True, exist_ok=True)
    bar = TerminalProgress("render")
    writer, tmp = None, None
    if video:
        import imageio.v2 as imageio
        if not out.parent.exists():
            raise CLIError(f"{out}: folder {out.parent} does not exist")
        tmp = out.with_name(f".{out.stem}.partial{out.suffix}")
        kw = {"fps": cp.fps}
        if out.suffix.lower() == ".mp4":
            kw.update(codec="libx264", quality=8, macro_block_size=1, pixelformat="yuv420p")
            if size[0] % 2 or size[1] % 2:
                raise CLIError(f"MP4 needs an even width and height, got {size[0]}x{size[1]}")
        else:
            kw = {"duration": 1.0 / cp.fps, "loop": 0}
        writer = imageio.get_writer(tmp, **kw)
    try:
        for i in range(n):
            cam = cp.camera_at(i)             # time = frame index / fps: reproducible
            frame = renderer.render(layers, cam, settings, size)
            img = frame.rgb()
            if writer is not None:
                writer.append_data(img)
            else:
                _save_png(out / f"frame_{i:05d}.png", img)
            bar((i + 1) / n, f"frame {i + 1}/{n}")
        if writer is not None:
            writer.close()
            writer = None
            os.replace(tmp, out)
    finally:
        if writer is not None:
            writer.close()
        if tmp is not None and tmp.exists():
            tmp.unlink()
        bar.done()
    print(f"wrote {n} frames to {out} ({size[0]}x{size[1]})")
    return 0


def _thumbnails(args, settings) -> int:
    from ..api import headless_renderer, make_camera

    out = Path(args.thumbnails)
    out.mkdir(parents=True, exist_ok=True)
    size = args.size or (256, 256)
    renderer = headless_renderer()
    failed = 0
    for f in args.files:
        try:
            layers = load_layers([f], settings)
            cam = make_camera(args.camera, layers, size, fov=args.fov, ortho=args.ortho, up=args.up,
                              settings=settings)
            img = renderer.render(layers, cam, settings, size).rgb()
            target = out / (Path(f).name + ".png")
            _save_png(target, img)
            print(f"wrote {target}")
        except Exception as exc:  # noqa: BLE001 - one bad file must not stop the batch
            failed += 1
            msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            print(f"splatview: error: {msg if msg.startswith(str(f)) else f'{f}: {msg}'}",
                  file=__import__("sys").stderr)
    return 1 if failed else 0

"""The renderer: draws layers into its own offscreen framebuffer through the passes of
:mod:`splatview.app.gpu.passes`.

A frame: each visible layer's render geometry (:func:`~splatview.app.render_geometry.render_geometry`,
built again only when its key changes) is uploaded by the pass of its mode; then the layers are drawn in
order by their passes (meshes, volume slices, GL points, disc splats, sphere impostors), and every pass
finishes in :data:`~splatview.app.gpu.passes.PASSES` order (Gaussian splatting — visibility, accumulation,
normalization, sharing the depth buffer with the opaque passes —, overlays, eye-dome lighting). The window,
screenshots and headless output all read the same framebuffer.
"""
from __future__ import annotations

import moderngl
import numpy as np

from .. import colormaps
from ..render_geometry import Mode, draw_mode, geometry_key, legend, render_geometry, shared_scalar_ranges
from ..scene import Layer, RenderSettings, scene_bounds
from .layers import GpuLayer
from .passes import PASSES, FrameState, LayerItem, Pass
from .programs import ProgramSpec, ShaderProgram
from .resources import Tracker


class _Target:
    """Color (RGBA8) + depth textures, the Gaussian accumulation targets and the post-pass target."""

    def __init__(self, t: Tracker, size: tuple[int, int]):
        self.size = size
        self.t = t
        self.color = t.texture(size, 4, dtype="f1")
        self.depth = t.depth_texture(size)
        self.depth.compare_func = ""      # sampled as plain depth values (EDL), not as a shadow map
        self.fbo = t.framebuffer(color_attachments=[self.color], depth_attachment=self.depth)
        self._accum = None
        self._post = None

    @property
    def accum(self):
        if self._accum is None:
            c = self.t.texture(self.size, 4, dtype="f4")
            n = self.t.texture(self.size, 4, dtype="f4")
            for tex in (c, n):
                tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            fbo = self.t.framebuffer(color_attachments=[c, n], depth_attachment=self.depth)
            self._accum = (c, n, fbo)
        return self._accum

    @property
    def post(self):
        if self._post is None:
            c = self.t.texture(self.size, 4, dtype="f1")
            self._post = (c, self.t.framebuffer(color_attachments=[c]))
        return self._post

    def release(self):
        for o in (self.fbo, self.color, self.depth):
            self.t.release(o)
        if self._accum:
            for o in self._accum:
                self.t.release(o)
        if self._post:
            for o in self._post:
                self.t.release(o)


class Frame:
    """The result of one render: read back as numpy arrays (origin at the top-left).

    A Frame reads the renderer's framebuffer, which the next render overwrites: read what you need
    (``rgb()``, ``depth()``) before rendering again; a stale Frame raises instead of returning another
    image."""

    def __init__(self, renderer: "Renderer", target: _Target, view, proj, near, far, ortho, legend=None,
                 serial: int = 0):
        self.renderer, self.target = renderer, target
        self.view, self.proj, self.near, self.far, self.ortho = view, proj, near, far, ortho
        self.legend = legend
        self.serial = serial

    @property
    def size(self) -> tuple[int, int]:
        """(int, int): width and height of the frame in pixels."""
        return self.target.size

    @property
    def stale(self) -> bool:
        """bool: a later render overwrote this frame's pixels (reading them raises)."""
        return self.serial != self.renderer.render_serial

    def _check(self) -> None:
        if self.stale:
            raise RuntimeError("this Frame was overwritten by a later render: read its pixels (rgb(), depth()) "
                               "before rendering again, or use render_image(), which returns an array")

    def rgba(self) -> np.ndarray:
        """The color buffer with its coverage alpha (0 where nothing was drawn), top row first.

        Returns
        -------
        ndarray, shape (H, W, 4), uint8
            A copy.

        Raises
        ------
        RuntimeError
            When the frame is stale.
        """
        self._check()
        w, h = self.target.size
        data = self.target.fbo.read(components=4, alignment=1)
        return np.frombuffer(data, np.uint8).reshape(h, w, 4)[::-1].copy()

    def rgb(self) -> np.ndarray:
        """The color buffer without alpha, top row first.

        Returns
        -------
        ndarray, shape (H, W, 3), uint8
            A copy.

        Raises
        ------
        RuntimeError
            When the frame is stale.
        """
        return self.rgba()[:, :, :3].copy()

    def depth(self) -> np.ndarray:
        """Window depth in [0, 1] (1 = background), (H, W) float32, top row first.

        Returns
        -------
        ndarray, shape (H, W), float32
            A copy.

        Raises
        ------
        RuntimeError
            When the frame is stale.
        """
        self._check()
        w, h = self.target.size
        data = self.target.depth.read(alignment=1)
        return np.frombuffer(data, np.float32).reshape(h, w)[::-1].copy()

    def unproject(self, x: float, y: float, depth: float) -> np.ndarray:
        """World position of pixel (x, y) (top-left origin) at window depth ``depth``.

        Uses the frame's own view and projection, so it works on a stale frame too.

        Parameters
        ----------
        x, y : float
            Pixel column and row; the pixel's center is taken.
        depth : float
            Window depth in [0, 1], as :meth:`depth` returns it.

        Returns
        -------
        ndarray, shape (3,), float64
        """
        w, h = self.target.size
        ndc = np.array([(x + 0.5) / w * 2 - 1, 1 - (y + 0.5) / h * 2, depth * 2 - 1, 1.0])
        p = np.linalg.inv(self.proj @ self.view) @ ndc
        return p[:3] / p[3]


class Renderer:
    """Owns the passes, their programs, textures and per-layer GPU data for one moderngl context."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self.t = Tracker(ctx)
        self._programs: dict[tuple, ShaderProgram] = {}
        self._layers: dict[tuple[int, str], GpuLayer] = {}
        self._target: _Target | None = None
        self._colormaps: dict[str, moderngl.Texture] = {}
        self.quad = self.t.buffer(np.array([-1, -1, 1, -1, -1, 1, 1, 1], np.float32))   # instanced quad corners
        self._fs_vaos: dict[int, moderngl.VertexArray] = {}
        self.passes: list[Pass] = [cls(self) for cls in PASSES]
        self._pass_of: dict[Mode, Pass] = {m: p for p in self.passes for m in p.modes}
        self.last_stats: dict = {}
        self.render_serial = 0              # counts renders: a Frame of an earlier one is stale
        self._bounds: dict[int, tuple] = {}      # uid -> (version, dataset, bounds): O(N) once per change
        self.layer_errors: dict[int, str] = {}   # uid -> why the layer was skipped (isolate_errors)
        self.last_primitive: dict[int, str] = {}  # uid -> "points" | "quads" used for its splats last frame
        self.max_point_size = float(ctx.info.get("GL_POINT_SIZE_RANGE", (1.0, 1.0))[1])

    def layer_bounds(self, layer: Layer) -> np.ndarray:
        """``layer.bounds()``, cached per layer version and dataset (not recomputed every frame).

        Parameters
        ----------
        layer : Layer

        Returns
        -------
        ndarray, shape (2, 3), float64
            Rows min and max corner; the cached array itself (do not modify).
        """
        hit = self._bounds.get(layer.uid)
        if hit is not None and hit[0] == layer.version and hit[1] is layer.dataset:
            return hit[2]
        b = layer.bounds()
        self._bounds[layer.uid] = (layer.version, layer.dataset, b)
        return b

    def scene_bounds(self, layers) -> np.ndarray:
        """:func:`~splatview.app.scene.scene_bounds` from the cached per-layer bounds.

        Parameters
        ----------
        layers : iterable of Layer

        Returns
        -------
        ndarray, shape (2, 3), float64
            Min and max corner of the visible, non-empty, non-overlay layers.
        """
        return scene_bounds(layers, self.layer_bounds)

    # ------------------------------------------------------------------ resources
    def program(self, spec: ProgramSpec, defines: dict | None = None) -> ShaderProgram:
        """The compiled program of ``spec`` with ``defines`` (compiled once per variant).

        Parameters
        ----------
        spec : ProgramSpec
        defines : dict, optional
            ``#define`` name -> value of the variant.

        Returns
        -------
        ShaderProgram
        """
        key = (spec, tuple(sorted((defines or {}).items())))
        p = self._programs.get(key)
        if p is None:
            p = self._programs[key] = ShaderProgram(self.t, spec, defines)
        return p

    def colormap_texture(self, name: str) -> moderngl.Texture:
        """The 256x1 RGB float texture of colormap ``name`` (created once).

        Parameters
        ----------
        name : str
            A colormap name of :mod:`splatview.app.colormaps`.

        Returns
        -------
        moderngl.Texture
            One row of the colormap's table, 3 float32 components, linear filtering, clamped.
        """
        tex = self._colormaps.get(name)
        if tex is None:
            tab = np.ascontiguousarray(colormaps.table(name), np.float32)
            tex = self.t.texture((len(tab), 1), 3, tab.tobytes(), dtype="f4")
            tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
            tex.repeat_x = tex.repeat_y = False
            self._colormaps[name] = tex
        return tex

    def fullscreen(self, prog: ShaderProgram) -> None:
        """Draw one triangle covering the viewport with ``prog``.

        Parameters
        ----------
        prog : ShaderProgram
            A program over ``fullscreen.vert`` (no vertex attributes), its uniforms already set.
        """
        vao = self._fs_vaos.get(id(prog.gl))
        if vao is None:
            vao = self._fs_vaos[id(prog.gl)] = self.t.add(self.ctx.vertex_array(prog.gl, []))
        vao.render(moderngl.TRIANGLES, vertices=3)

    def _item(self, layer: Layer, settings: RenderSettings) -> LayerItem:
        """The layer's mode, geometry and GPU data (uploaded by its pass), rebuilt when the key changed."""
        mode = draw_mode(layer, settings)
        draws = self._pass_of[mode]
        slot = (layer.uid, "splats" if mode.splats else mode.value)
        key = geometry_key(layer, settings, mode)
        g = self._layers.get(slot)
        if g is not None and g.key != key:
            self._layers.pop(slot).release()
            g = None
        if g is None:
            g = GpuLayer(self.t, render_geometry(layer, settings, mode), key)
            try:
                draws.upload(g)
            except BaseException:
                g.release()
                raise
            self._layers[slot] = g
        return LayerItem(layer, mode, g.geometry, g, draws)

    def forget(self, keep_uids) -> None:
        """Release GPU data of layers not in ``keep_uids``.

        Parameters
        ----------
        keep_uids : iterable of int
            ``Layer.uid`` of the layers whose GPU data and cached bounds are kept.
        """
        keep = set(keep_uids)
        for slot in [s for s in self._layers if s[0] not in keep]:
            self._layers.pop(slot).release()
        for uid in [u for u in self._bounds if u not in keep]:
            del self._bounds[uid]

    def _get_target(self, size) -> _Target:
        size = (int(size[0]), int(size[1]))
        if self._target is None or self._target.size != size:
            if self._target is not None:
                self._target.release()
            self._target = _Target(self.t, size)
        return self._target

    def release(self) -> None:
        """Free every GL object created through the renderer's tracker (layer data, targets, programs,
        colormap textures, the instanced quad) and what the passes cached."""
        for g in self._layers.values():

            g.release()
        self._layers.clear()
        self._bounds.clear()
        if self._target:
            self._target.release()
        self._target = None
        for p in self.passes:
            p.release()
        self.t.release_all()
        self._programs.clear()
        self._colormaps.clear()
        self._fs_vaos.clear()

    # ------------------------------------------------------------------ frame
    def _isolated(self, frame: FrameState, layer: Layer, isolate: bool, fn, *args):
        """``fn(*args)``; with ``isolate`` an exception skips the layer (its message kept in layer_errors)."""
        try:
            return fn(*args)
        except Exception as exc:
            if not isolate:
                raise
            text = str(exc).strip()
            self.layer_errors[layer.uid] = f"{type(exc).__name__}: {text.splitlines()[0] if text else ''}"
            self.ctx.disable(moderngl.BLEND)
            self.ctx.depth_func = "<"
            frame.target.fbo.use()
            return None

    def render(self, layers: list[Layer], camera, settings: RenderSettings, size: tuple[int, int],
               isolate_errors: bool = False) -> Frame:
        """Draw ``layers``. With ``isolate_errors`` (the viewer) a layer whose data cannot be drawn is skipped
        and its error kept in ``layer_errors[uid]``; otherwise the error propagates (scripts, CLI).

        Parameters
        ----------
        layers : list of Layer
            Drawn in order (hidden and empty ones skipped); their list position picks the default color.
        camera : Camera
        settings : RenderSettings
        size : (int, int)
            Width and height in pixels, each in [1, 8192].
        isolate_errors : bool

        Returns
        -------
        Frame
            Reads this render's pixels (``rgb()`` (H, W, 3) uint8, ``depth()`` (H, W) float32) until the next.
        """
        settings.validate()
        self.render_serial += 1
        self.layer_errors = {}
        w, h = int(size[0]), int(size[1])
        if not (1 <= w <= 8192 and 1 <= h <= 8192):
            raise ValueError(f"image size must be between 1x1 and 8192x8192, got {w}x{h}")
        ctx = self.ctx
        target = self._get_target((w, h))
        visible = [ly for ly in layers if ly.visible and ly.dataset.n_points]
        self.forget([ly.uid for ly in layers])
        bounds = self.scene_bounds(visible)
        cam = camera.copy()
        cam.scene_bounds = bounds          # clip range from what is drawn now
        near, far = cam.near_far()
        frame = FrameState(self, target, settings, cam, np.asarray(cam.view_matrix(), np.float64),
                           np.asarray(cam.projection_matrix(w / h), np.float64), (w, h), near, far, bounds, visible,
                           palette={ly.uid: i for i, ly in enumerate(layers)},   # default colors by list position
                           stats={"splats": 0, "triangles": 0, "layers": len(visible)})
        target.fbo.use()
        ctx.viewport = (0, 0, w, h)
        bg = tuple(settings.background)
        target.fbo.clear(bg[0], bg[1], bg[2], 0.0, depth=1.0)     # alpha = coverage (every pass writes 1)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.BLEND | moderngl.CULL_FACE)
        ctx.depth_func = "<"
        items = [self._isolated(frame, ly, isolate_errors, self._item, ly, settings) for ly in visible]
        frame.items = [it for it in items if it is not None]
        pairs = [(it.layer, it.geometry) for it in frame.items]
        frame.shared_ranges = shared_scalar_ranges(pairs, settings)
        for it in frame.items:
            self._isolated(frame, it.layer, isolate_errors, it.draws.draw, frame, it)
        for p in self.passes:
            p.finish(frame)
        ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND)
        self.last_stats = frame.stats
        return Frame(self, target, frame.view, frame.proj, near, far, bool(camera.ortho),
                     legend(pairs, settings, frame.shared_ranges) if settings.legend else None,
                     serial=self.render_serial)

"""The renderer: draws layers into its own offscreen framebuffer through a fixed sequence of passes.

Order of a frame: clear → opaque passes (meshes, volume slices, GL points, disc splats, sphere
impostors) → Gaussian splatting (visibility → accumulation → normalization, sharing the depth
buffer with the opaque passes) → overlays (bounding boxes, wireframes) → eye-dome lighting (optional
post pass). The window, screenshots and headless output all read the same framebuffer.
"""
from __future__ import annotations

import numpy as np
import moderngl

from splatview import shaders
from splatview.algorithms.core.datasets import PointCloud

from .. import colormaps
from ..scene import PALETTE, Layer, RenderSettings, scene_bounds
from .layers import GpuLayer
from .resources import Tracker

SPLAT_MODES = ("points", "disc", "gaussian", "sphere")


def _mat(m: np.ndarray) -> bytes:
    """Row-major numpy matrix (M @ p) → GLSL column-major bytes."""
    return np.ascontiguousarray(np.asarray(m, np.float32).T).tobytes()


def _set(prog: moderngl.Program, name: str, value) -> None:
    if name not in prog:
        return
    u = prog[name]
    if isinstance(value, np.ndarray) and value.shape == (4, 4):
        u.write(_mat(value))
    elif isinstance(value, bool):
        u.value = value
    else:
        u.value = value


def _slices_show(ly: Layer, settings: RenderSettings) -> bool:
    """Whether volume slices can show the layer's scalar: they sample a point attribute (a cell attribute,
    or none at all, is shown on the boundary surface instead)."""
    ds = ly.dataset
    scalar = ly.scalar or settings.scalar
    return bool(ds.point_data) and not (scalar and scalar not in ds.point_data and scalar in ds.cell_data)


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
    def size(self):
        return self.target.size

    @property
    def stale(self) -> bool:
        return self.serial != self.renderer.render_serial

    def _check(self) -> None:
        if self.stale:
            raise RuntimeError("this Frame was overwritten by a later render: read its pixels (rgb(), depth()) "
                               "before rendering again, or use render_image(), which returns an array")

    def rgba(self) -> np.ndarray:
        self._check()
        w, h = self.target.size
        data = self.target.fbo.read(components=4, alignment=1)
        return np.frombuffer(data, np.uint8).reshape(h, w, 4)[::-1].copy()

    def rgb(self) -> np.ndarray:
        return self.rgba()[:, :, :3].copy()

    def depth(self) -> np.ndarray:
        """Window depth in [0, 1] (1 = background), (H, W) float32, top row first."""
        self._check()
        w, h = self.target.size
        data = self.target.depth.read(alignment=1)
        return np.frombuffer(data, np.float32).reshape(h, w)[::-1].copy()

    def unproject(self, x: float, y: float, depth: float) -> np.ndarray:
        """World position of pixel (x, y) (top-left origin) at window depth ``depth``."""
        w, h = self.target.size
        ndc = np.array([(x + 0.5) / w * 2 - 1, 1 - (y + 0.5) / h * 2, depth * 2 - 1, 1.0])
        p = np.linalg.inv(self.proj @ self.view) @ ndc
        return p[:3] / p[3]


class Renderer:
    """Owns programs, textures and per-layer GPU data for one moderngl context."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self.t = Tracker(ctx)
        self._programs: dict[tuple, moderngl.Program] = {}
        self._layers: dict[tuple[int, str], GpuLayer] = {}
        self._target: _Target | None = None
        self._colormaps: dict[str, moderngl.Texture] = {}
        self._sphere_tex: dict[tuple, moderngl.Texture] = {}
        self._quad = self.t.buffer(np.array([-1, -1, 1, -1, -1, 1, 1, 1], np.float32))
        self._fs_vaos: dict[int, moderngl.VertexArray] = {}
        self._bbox_buf = None
        self.last_stats: dict = {}
        self.render_serial = 0              # counts renders: a Frame of an earlier one is stale
        self._shared_ranges: dict = {}      # this frame's auto scalar range per attribute (all layers)
        self._palette_index: dict[int, int] = {}
        self._bounds: dict[int, tuple] = {}      # uid -> (version, dataset, bounds): O(N) once per change
        self.layer_errors: dict[int, str] = {}   # uid -> why the layer was skipped (isolate_errors)
        self.last_primitive: dict[int, str] = {}  # uid -> "points" | "quads" used for its splats last frame
        self._max_point_size = float(ctx.info.get("GL_POINT_SIZE_RANGE", (1.0, 1.0))[1])

    def layer_bounds(self, layer: Layer) -> np.ndarray:
        """``layer.bounds()``, cached per layer version and dataset (not recomputed every frame)."""
        hit = self._bounds.get(layer.uid)
        if hit is not None and hit[0] == layer.version and hit[1] is layer.dataset:
            return hit[2]
        b = layer.bounds()
        self._bounds[layer.uid] = (layer.version, layer.dataset, b)
        return b

    def scene_bounds(self, layers) -> np.ndarray:
        """:func:`app.scene.scene_bounds` from the cached per-layer bounds."""
        return scene_bounds(layers, self.layer_bounds)

    # ------------------------------------------------------------------ resources
    def program(self, vert: str, frag: str, defines: dict | None = None) -> moderngl.Program:
        key = (vert, frag, tuple(sorted((defines or {}).items())))
        p = self._programs.get(key)
        if p is None:
            p = self.t.program(shaders.load(vert, defines), shaders.load(frag, defines))
            self._programs[key] = p
        return p

    def colormap_texture(self, name: str) -> moderngl.Texture:
        tex = self._colormaps.get(name)
        if tex is None:
            tab = np.ascontiguousarray(colormaps.table(name), np.float32)
            tex = self.t.texture((len(tab), 1), 3, tab.tobytes(), dtype="f4")
            tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
            tex.repeat_x = tex.repeat_y = False
            self._colormaps[name] = tex
        return tex

    def sphere_texture(self, size: int, settings: RenderSettings) -> moderngl.Texture:
        """The text's D×D half-sphere texture: (height, diffuse, specular, inside) per texel."""
        key = (size, tuple(settings.light_dir), tuple(settings.material))
        tex = self._sphere_tex.get(key)
        if tex is None:
            u = (np.arange(size) + 0.5) / size * 2 - 1
            x, y = np.meshgrid(u, u)                      # row = y, column = x
            r2 = x * x + y * y
            inside = r2 <= 1.0
            z = np.sqrt(np.clip(1 - r2, 0, 1))
            n = np.stack([x, y, z], axis=-1)
            ld = np.asarray(settings.light_dir, np.float64)
            ld = ld / np.linalg.norm(ld)
            ndl = np.clip(n @ ld, 0, None)
            h = ld + np.array([0.0, 0.0, 1.0])           # orthographic view direction
            h /= np.linalg.norm(h)
            spec = np.where(ndl > 0, np.clip(n @ h, 0, None) ** settings.material[3], 0.0)
            data = np.stack([z, ndl, spec, inside.astype(float)], axis=-1).astype(np.float32)
            tex = self.t.texture((size, size), 4, np.ascontiguousarray(data).tobytes(), dtype="f4")
            tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
            tex.repeat_x = tex.repeat_y = False
            while len(self._sphere_tex) >= 4:          # a light or material being dragged: keep the last few
                self.t.release(self._sphere_tex.pop(next(iter(self._sphere_tex))))
            self._sphere_tex[key] = tex
        return tex

    def _gpu_layer(self, layer: Layer, family: str, settings: RenderSettings) -> GpuLayer:
        """The layer's GPU data for ``family`` (splats | spheres | mesh | slices | surface), rebuilt when stale."""
        slot = (layer.uid, family)
        g = self._layers.get(slot)
        key = GpuLayer.make_key(layer, family, settings)
        if g is not None and g.key != key:
            g.release()
            g = None
        if g is None:
            g = GpuLayer(self.t, layer, family, settings)
            self._layers[slot] = g
        return g

    def forget(self, keep_uids) -> None:
        """Release GPU data of layers not in ``keep_uids``."""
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
        for g in self._layers.values():
            g.release()
        self._layers.clear()
        self._bounds.clear()
        if self._target:
            self._target.release()
        self._target = None
        self.t.release_all()
        self._programs.clear()
        self._colormaps.clear()
        self._sphere_tex.clear()
        self._fs_vaos.clear()
        self._bbox_buf = None

    # ------------------------------------------------------------------ frame
    def render(self, layers: list[Layer], camera, settings: RenderSettings, size: tuple[int, int],
               isolate_errors: bool = False) -> Frame:
        """Draw ``layers``. With ``isolate_errors`` (the viewer) a layer whose data cannot be drawn is skipped
        and its error kept in ``layer_errors[uid]``; otherwise the error propagates (scripts, CLI)."""
        settings.validate()
        self.render_serial += 1
        self.layer_errors: dict[int, str] = {}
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
        view = np.asarray(cam.view_matrix(), np.float64)
        near, far = cam.near_far()
        proj = np.asarray(cam.projection_matrix(w / h), np.float64)
        self._frame_cam, self._frame_proj, self._frame_size = cam, proj, (w, h)
        common = {
            "u_view": view, "u_proj": proj, "u_inv_proj": np.linalg.inv(proj), "u_inv_view": np.linalg.inv(view),
            "u_viewport": (float(w), float(h)), "u_ortho": bool(camera.ortho),
            "u_lighting": bool(settings.lighting),
            "u_light_dir": tuple(np.asarray(settings.light_dir) / np.linalg.norm(settings.light_dir)),
            "u_material": tuple(float(x) for x in settings.material),
            "u_n_clip": len(settings.clip_planes),
            "u_nan_color": (0.5, 0.5, 0.5, 1.0),
        }
        target.fbo.use()
        ctx.viewport = (0, 0, w, h)
        bg = tuple(settings.background)
        target.fbo.clear(bg[0], bg[1], bg[2], 0.0, depth=1.0)     # alpha = coverage (every pass writes 1)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.BLEND | moderngl.CULL_FACE)
        ctx.depth_func = "<"
        stats = {"splats": 0, "triangles": 0, "layers": len(visible)}
        legend = None
        gaussians = []
        self._palette_index = {ly.uid: i for i, ly in enumerate(layers)}   # default colors by list position
        items = []
        for ly in visible:
            try:
                mode = ly.effective_mode(settings)
                if mode == "slices" and not _slices_show(ly, settings):
                    mode = "surface"           # no point scalar to put in a 3D texture: the colored boundary
                family = mode if mode in ("mesh", "slices", "surface") else "splats"
                if mode == "sphere" and ly.as_spheres and isinstance(ly.dataset, PointCloud):
                    family = "spheres"         # other modes of such a layer splat surfels (with normals)
                items.append((ly, mode, self._gpu_layer(ly, family, settings)))
            except Exception as exc:  # noqa: BLE001 - see below
                if not isolate_errors:
                    raise
                text = str(exc).strip()
                self.layer_errors[ly.uid] = f"{type(exc).__name__}: {text.splitlines()[0] if text else ''}"
        self._shared_ranges = self._scalar_ranges(items, settings)
        for ly, mode, g in items:
            try:
                if g.has_scalar and legend is None and ly.color is None and settings.color is None:
                    legend = (ly.colormap or settings.colormap, self._range(ly, g, settings), g.scalar_name)
                if mode == "gaussian":
                    gaussians.append((ly, g))
                    continue
                if mode in ("mesh", "surface"):
                    self._draw_mesh(ly, g, settings, common)
                    stats["triangles"] += g.count
                    stats["splats"] += g.n_verts
                elif mode == "slices":
                    self._draw_slices(ly, g, settings, common)
                elif mode == "points":
                    self._draw_points(ly, g, settings, common)
                    stats["splats"] += g.count
                elif mode == "disc":
                    self._draw_splats(ly, g, settings, common, "PASS_DISC")
                    stats["splats"] += g.count
                elif mode == "sphere":
                    self._draw_spheres(ly, g, settings, common)
                    stats["splats"] += g.count
            except Exception as exc:  # noqa: BLE001 - only when isolating: one bad layer must not blank the frame
                if not isolate_errors:
                    raise
                text = str(exc).strip()
                self.layer_errors[ly.uid] = f"{type(exc).__name__}: {text.splitlines()[0] if text else ''}"
                self.ctx.disable(moderngl.BLEND)
                self.ctx.depth_func = "<"
                target.fbo.use()
        if gaussians:
            self._draw_gaussians(gaussians, target, settings, common)
            stats["splats"] += sum(g.count for _, g in gaussians)
        if settings.bbox or settings.wireframe:
            self._draw_overlays(visible, settings, common, bounds)
        if settings.edl:
            self._edl(target, settings, common, near, far)
        ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND)
        self.last_stats = stats
        return Frame(self, target, view, proj, near, far, bool(camera.ortho), legend if settings.legend else None,
                     serial=self.render_serial)

    # ------------------------------------------------------------------ passes
    def _scalar_ranges(self, items, settings) -> dict:
        """Auto scalar range per scalar name, the union over every layer colored by it, so that one
        legend holds for all of them (layers with their own range, or a uniform color, keep out)."""
        out: dict = {}
        if settings.scalar_range is not None or settings.color is not None:
            return out
        for ly, _, g in items:
            if not g.has_scalar or ly.scalar_range is not None or ly.color is not None or g.scalar_range is None:
                continue
            name = g.scalar_name
            lo, hi = (float(x) for x in g.scalar_range)
            if name in out:
                lo, hi = min(lo, out[name][0]), max(hi, out[name][1])
            out[name] = (lo, hi)
        return out

    def _range(self, ly, g, settings):
        if ly.scalar_range or settings.scalar_range:
            return ly.scalar_range or settings.scalar_range
        return self._shared_ranges.get(g.scalar_name) or g.scalar_range

    def _color_uniforms(self, prog, ly: Layer, g: GpuLayer, settings: RenderSettings):
        if settings.color is not None or ly.color is not None:
            mode, color = 1, tuple(ly.color if ly.color is not None else settings.color)
        elif g.has_scalar:
            mode, color = 2, (1.0, 1.0, 1.0)
        elif g.has_colors:
            mode, color = 0, (1.0, 1.0, 1.0)
        else:
            mode, color = 1, PALETTE[self._palette_index.get(ly.uid, 0) % len(PALETTE)]
        _set(prog, "u_color_mode", mode)
        _set(prog, "u_color", (*[float(c) for c in color[:3]], 1.0))
        if mode == 2 and "t_colormap" in prog:
            self.colormap_texture(ly.colormap or settings.colormap).use(location=0)
            _set(prog, "t_colormap", 0)
            _set(prog, "u_scalar_range", tuple(float(x) for x in self._range(ly, g, settings)))

    def _common(self, prog, common, settings):
        for k, v in common.items():
            _set(prog, k, v)
        if settings.clip_planes and "u_clip" in prog:
            planes = np.zeros((6, 4), np.float32)
            planes[: len(settings.clip_planes)] = np.asarray(settings.clip_planes, np.float32)
            prog["u_clip"].write(planes.tobytes())

    def _draw_mesh(self, ly, g, settings, common):
        shading = {"flat": 0, "gouraud": 1, "phong": 2}[settings.shading]
        prog = self.program("mesh.vert", "mesh.frag", {"SHADING": shading})
        self._common(prog, common, settings)
        self._color_uniforms(prog, ly, g, settings)
        if g.n_indices:
            g.vao(prog, kind="mesh").render(moderngl.TRIANGLES, vertices=g.n_indices)
        if g.n_lines or g.n_verts:   # line and vertex cells (curves, outlines, point sets): unlit, same coloring
            lp = self.program("mesh.vert", "mesh.frag", {"SHADING": shading, "UNLIT": 1})
            self._common(lp, common, settings)
            self._color_uniforms(lp, ly, g, settings)
            vao = g.vao(lp, kind="extra")
            if g.n_lines:
                vao.render(moderngl.LINES, vertices=g.n_lines)
            if g.n_verts:
                self.ctx.point_size = float(settings.point_size)
                vao.render(moderngl.POINTS, vertices=g.n_verts, first=g.n_lines)

    def _draw_slices(self, ly, g, settings, common):
        prog = self.program("volume_slice.vert", "volume_slice.frag")
        self._common(prog, common, settings)
        _set(prog, "u_color_mode", 2)
        self.colormap_texture(ly.colormap or settings.colormap or "gray").use(location=0)
        _set(prog, "t_colormap", 0)
        _set(prog, "u_scalar_range", tuple(float(x) for x in self._range(ly, g, settings)))
        g.texture.use(location=1)
        _set(prog, "t_volume", 1)
        g.update_slices(ly.slice_position, ly.slice_show)
        if g.count:
            g.vao(prog, kind="slices").render(moderngl.TRIANGLES, vertices=g.count)

    def _splat_uniforms(self, prog, settings):
        _set(prog, "u_radius_scale", float(settings.radius_scale))
        _set(prog, "u_px_clamp", tuple(float(x) for x in settings.px_clamp))
        _set(prog, "u_backface_cull", not settings.two_sided)

    def _draw_points(self, ly, g, settings, common):
        prog = self.program("points.vert", "points.frag")
        self._common(prog, common, settings)
        self._color_uniforms(prog, ly, g, settings)
        self._splat_uniforms(prog, settings)
        _set(prog, "u_point_size", float(settings.point_size))
        _set(prog, "u_attenuate", bool(settings.attenuate_points))
        _set(prog, "u_round", bool(settings.round_points))
        _set(prog, "u_has_normals", bool(g.has_normals))
        self.ctx.enable(moderngl.PROGRAM_POINT_SIZE)
        g.vao(prog, kind="points").render(moderngl.POINTS, vertices=g.count)
        self.ctx.disable(moderngl.PROGRAM_POINT_SIZE)

    def _sprites_fit(self, ly, g, settings) -> bool:
        """Whether every splat of the layer fits a GL point sprite this frame: its largest possible size
        in pixels (largest radius, at the layer's nearest distance, clamped, off-axis margin) within the
        driver's point-size range. Small splats — the usual overview — then cost one vertex each."""
        if settings.splat_primitive == "quads":
            return False
        if settings.splat_primitive == "points":
            return True
        cam, proj, h = self._frame_cam, self._frame_proj, self._frame_size[1]
        r = g.max_radius * settings.radius_scale
        scale = proj[1, 1] * h / 2.0
        if cam.ortho:
            px, corner = r * scale, 0.0
        else:
            lo, hi = self.layer_bounds(ly)
            nearest = np.clip(cam.position, lo, hi)
            dist = float(np.linalg.norm(cam.position - nearest)) - r
            if dist <= 1e-9:
                return False
            px = r * scale / dist
            corner = float(np.hypot(1.0 / proj[0, 0], 1.0 / proj[1, 1]))   # |xy / -z| at the view's corners
        px = min(max(px, settings.px_clamp[0]), settings.px_clamp[1])
        return 2.0 * px * (1.0 + corner) + 2.0 <= self._max_point_size

    def _draw_splats(self, ly, g, settings, common, pass_define):
        sprites = self._sprites_fit(ly, g, settings)
        defines = {pass_define: 1, "POINT_SPRITE": 1} if sprites else {pass_define: 1}
        prog = self.program("splat.vert", "splat.frag", defines)
        self._common(prog, common, settings)
        self._color_uniforms(prog, ly, g, settings)
        self._splat_uniforms(prog, settings)
        _set(prog, "u_eps", float(settings.gauss_eps * g.median_radius * settings.radius_scale))
        _set(prog, "u_cutoff", float(settings.gauss_cutoff))
        if sprites:
            self.ctx.enable(moderngl.PROGRAM_POINT_SIZE)
            g.vao(prog, kind="points").render(moderngl.POINTS, vertices=g.count)
            self.ctx.disable(moderngl.PROGRAM_POINT_SIZE)
        else:
            g.vao(prog, self._quad).render(moderngl.TRIANGLE_STRIP, vertices=4, instances=g.count)
        self.last_primitive[ly.uid] = "points" if sprites else "quads"

    def _draw_spheres(self, ly, g, settings, common):
        tex = settings.sphere_variant == "texture"
        prog = self.program("sphere.vert", "sphere.frag", {"SPHERE_TEXTURE": 1} if tex else None)
        self._common(prog, common, settings)
        self._color_uniforms(prog, ly, g, settings)
        _set(prog, "u_radius_scale", float(settings.radius_scale))
        if tex:
            self.sphere_texture(settings.sphere_texture_size, settings).use(location=2)
            _set(prog, "t_sphere", 2)
        g.vao(prog, self._quad).render(moderngl.TRIANGLE_STRIP, vertices=4, instances=g.count)

    def _draw_gaussians(self, items, target, settings, common):
        ctx = self.ctx
        # pass 1: visibility — depth only, pushed back by eps, into the shared depth buffer
        ctx.color_mask = (False, False, False, False)
        for ly, g in items:
            self._draw_splats(ly, g, settings, common, "PASS_VIS")
        ctx.color_mask = (True, True, True, True)
        # pass 2: accumulation — additive, depth-tested against pass 1, no depth writes
        c_tex, n_tex, fbo = target.accum
        fbo.depth_mask = False           # the depth buffer is shared: keep pass 1's depths
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 0.0)
        ctx.depth_func = "<="
        ctx.enable(moderngl.BLEND)
        ctx.blend_func = (moderngl.ONE, moderngl.ONE)
        ctx.blend_equation = moderngl.FUNC_ADD
        for ly, g in items:
            self._draw_splats(ly, g, settings, common, "PASS_ACCUM")
        ctx.disable(moderngl.BLEND)
        # pass 3: normalization + deferred shading into the main target
        target.fbo.use()
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = "1"             # always: write the splats' mean depth where they were accumulated
        prog = self.program("fullscreen.vert", "gauss_normalize.frag")
        self._common(prog, common, settings)
        c_tex.use(location=3)
        n_tex.use(location=4)
        _set(prog, "t_accum_color", 3)
        _set(prog, "t_accum_normal", 4)
        _set(prog, "u_min_weight", 1e-6)
        self._fullscreen(prog)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = "<"

    def _fullscreen(self, prog):
        vao = self._fs_vaos.get(id(prog))
        if vao is None:
            vao = self.t.add(self.ctx.vertex_array(prog, []))
            self._fs_vaos[id(prog)] = vao
        vao.render(moderngl.TRIANGLES, vertices=3)

    def _draw_overlays(self, layers, settings, common, bounds):
        prog = self.program("lines.vert", "lines.frag")
        self._common(prog, common, settings)
        _set(prog, "u_clip_lines", False)
        if settings.wireframe:
            _set(prog, "u_depth_bias", 2e-4)
            _set(prog, "u_line_color", (0.05, 0.05, 0.05, 1.0))
            for ly in layers:
                if ly.effective_mode(settings) == "mesh":
                    g = self._gpu_layer(ly, "mesh", settings)
                    g.vao(prog, kind="edges").render(moderngl.LINES, vertices=g.n_edges)
        if settings.bbox:
            lo, hi = bounds
            c = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])], np.float32)
            idx = [0, 1, 2, 3, 4, 5, 6, 7, 0, 2, 1, 3, 4, 6, 5, 7, 0, 4, 1, 5, 2, 6, 3, 7]
            data = c[idx]
            if self._bbox_buf is None:
                self._bbox_buf = self.t.buffer(reserve=24 * 12)
                self._bbox_vao = self.t.vertex_array(prog, [(self._bbox_buf, "3f", "a_pos")])
            self._bbox_buf.write(data.tobytes())
            _set(prog, "u_depth_bias", 0.0)
            bgl = float(np.mean(settings.background))
            _set(prog, "u_line_color", (0.1, 0.1, 0.1, 1.0) if bgl > 0.5 else (0.85, 0.85, 0.85, 1.0))
            self._bbox_vao.render(moderngl.LINES, vertices=24)

    def _edl(self, target, settings, common, near, far):
        ctx = self.ctx
        post_tex, post_fbo = target.post
        post_fbo.use()
        ctx.disable(moderngl.DEPTH_TEST)
        prog = self.program("fullscreen.vert", "edl.frag")
        self._common(prog, common, settings)
        target.color.use(location=5)
        target.depth.use(location=6)
        _set(prog, "t_color", 5)
        _set(prog, "t_depth", 6)
        _set(prog, "u_edl_strength", float(settings.edl_strength))
        _set(prog, "u_edl_radius", float(settings.edl_radius))
        _set(prog, "u_near", float(near))
        _set(prog, "u_far", float(far))
        # ortho: depth differences relative to the visible extent (what the eye distance is in perspective
        # at the default framing), so the shading follows the zoom and not where the view origin sits
        _set(prog, "u_ortho_ref", float(1.2 * self._frame_cam.ortho_height))
        self._fullscreen(prog)
        ctx.copy_framebuffer(target.fbo, post_fbo)
        target.fbo.use()
        ctx.enable(moderngl.DEPTH_TEST)

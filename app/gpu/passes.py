"""Render passes: one class per family, each owning its programs, uniforms, uploads and draws.

A pass draws the layers whose :class:`~splatview.app.render_geometry.Mode` it lists in ``modes``:
``upload(g)`` puts a layer's render geometry into GPU buffers (once per geometry), ``draw(frame, item)``
draws one layer (called in layer order), ``finish(frame)`` runs after every layer was drawn (the Gaussian
pass's three phases, overlays, eye-dome lighting). The renderer keeps the passes in :data:`PASSES` order.

To add a pass: subclass :class:`Pass`, list its programs as :class:`ProgramSpec` (with every uniform the
pass sets on each: setting another name is an error) and the modes it draws, and append it to
:data:`PASSES`. ``tests/render/test_passes.py`` compiles every program variant and checks the names.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import moderngl
import numpy as np

from splatview.shaders import ColorMode, Shading

from ..render_geometry import Mode, RenderGeometry, coloring, slice_quads
from ..scene import DIAGRAM_METRICS, Layer, RenderSettings
from .layers import GpuLayer
from .programs import ProgramSpec, ShaderProgram

# uniforms of the shared includes: every program including the file declares them
CAMERA = frozenset({"u_view", "u_proj", "u_inv_proj", "u_inv_view", "u_viewport", "u_ortho"})   # common.glsl
LIGHTING = frozenset({"u_lighting", "u_light_dir", "u_material"})                                # lighting.glsl
CLIP = frozenset({"u_n_clip", "u_clip"})                                                         # clip.glsl
COLOR = frozenset({"u_color_mode", "u_color", "t_colormap", "u_scalar_range", "u_nan_color"})    # colormap.glsl
NAN_COLOR = (0.5, 0.5, 0.5, 1.0)

# texture units: one per sampler kind, so passes never rebind each other's
UNIT_COLORMAP, UNIT_VOLUME, UNIT_SPHERE, UNIT_ACCUM_COLOR, UNIT_ACCUM_NORMAL, UNIT_COLOR, UNIT_DEPTH = range(7)
UNIT_SITES = 7


@dataclass(eq=False)
class LayerItem:
    """One layer in this frame: its mode, render geometry, GPU data and the pass that draws it."""

    layer: Layer
    mode: Mode
    geometry: RenderGeometry
    gpu: GpuLayer
    draws: "Pass"


@dataclass(eq=False)
class FrameState:
    """What every pass of one frame reads: camera, settings, targets, shared ranges, statistics."""

    renderer: object
    target: object
    settings: RenderSettings
    camera: object
    view: np.ndarray
    proj: np.ndarray
    size: tuple[int, int]
    near: float
    far: float
    bounds: np.ndarray
    visible: list
    items: list = field(default_factory=list)
    shared_ranges: dict = field(default_factory=dict)
    palette: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict)

    @property
    def camera_uniforms(self) -> dict:
        """dict of str to value: the camera uniforms of ``common.glsl`` (view, projection, their inverses as
        (4, 4) float arrays, viewport size in pixels, orthographic flag)."""
        w, h = self.size
        return {"u_view": self.view, "u_proj": self.proj, "u_inv_proj": np.linalg.inv(self.proj),
                "u_inv_view": np.linalg.inv(self.view), "u_viewport": (float(w), float(h)),
                "u_ortho": bool(self.camera.ortho)}

    @property
    def lighting_uniforms(self) -> dict:
        """dict of str to value: the uniforms of ``lighting.glsl`` (on/off, unit light direction, material)."""
        st = self.settings
        return {"u_lighting": bool(st.lighting),
                "u_light_dir": tuple(np.asarray(st.light_dir) / np.linalg.norm(st.light_dir)),
                "u_material": tuple(float(x) for x in st.material)}

    @property
    def clip_uniforms(self) -> dict:
        """dict of str to value: the uniforms of ``clip.glsl`` (plane count, the (6, 4) float32 planes as
        bytes, unused rows zero)."""
        planes = np.zeros((6, 4), np.float32)
        if self.settings.clip_planes:
            planes[: len(self.settings.clip_planes)] = np.asarray(self.settings.clip_planes, np.float32)
        return {"u_n_clip": len(self.settings.clip_planes), "u_clip": planes.tobytes()}


class Pass:
    """Base of the render passes (see the module docstring)."""

    name = ""
    modes: tuple[Mode, ...] = ()                  # the layer modes this pass draws
    programs: dict[str, ProgramSpec] = {}

    def __init__(self, renderer):
        self.r = renderer
        self.t = renderer.t
        self.ctx: moderngl.Context = renderer.ctx

    def program(self, key: str = "main", defines: dict | None = None) -> ShaderProgram:
        """The renderer's compiled variant of one of this pass's programs.

        Parameters
        ----------
        key : str
            Key in :attr:`programs`.
        defines : dict, optional
            The variant's defines (one of the spec's ``variants``); None is the plain program.

        Returns
        -------
        ShaderProgram
            Compiled once per renderer and variant.
        """
        return self.r.program(self.programs[key], defines)

    def upload(self, g: GpuLayer) -> None:
        """Upload what the draws read from ``g.geometry`` (called once per geometry).

        Parameters
        ----------
        g : GpuLayer
            The layer's GPU data; its ``geometry`` is what is uploaded.
        """

    def draw(self, frame: FrameState, item: LayerItem) -> None:
        """Draw one layer.

        Parameters
        ----------
        frame : FrameState
        item : LayerItem
            A layer in one of this pass's :attr:`modes`, already uploaded.
        """

    def finish(self, frame: FrameState) -> None:
        """Run after every layer of the frame was drawn.

        Parameters
        ----------
        frame : FrameState
        """

    def release(self) -> None:
        """Free GL objects the pass owns (not the layers')."""

    # shared uniform groups ------------------------------------------------------------------
    def set_scene(self, prog: ShaderProgram, frame: FrameState, lighting: bool = True, clip: bool = True) -> None:
        """Set the frame's camera uniforms on ``prog`` and, if asked, its lighting and clip-plane uniforms.

        Parameters
        ----------
        prog : ShaderProgram
        frame : FrameState
        lighting : bool
            Also set the ``lighting.glsl`` uniforms.
        clip : bool
            Also set the ``clip.glsl`` uniforms.
        """
        prog.update(frame.camera_uniforms)
        if lighting:
            prog.update(frame.lighting_uniforms)
        if clip:
            prog.update(frame.clip_uniforms)

    def set_color(self, prog: ShaderProgram, frame: FrameState, item: LayerItem) -> None:
        """Set the ``colormap.glsl`` uniforms for the layer's coloring (see
        :func:`~splatview.app.render_geometry.coloring`); in scalar mode also bind the colormap texture and
        set the scalar range.

        Parameters
        ----------
        prog : ShaderProgram
        frame : FrameState
            Its shared ranges and palette index decide the coloring.
        item : LayerItem
        """
        c = coloring(item.layer, item.geometry, frame.settings, frame.shared_ranges,
                     frame.palette.get(item.layer.uid, 0))
        prog.set("u_color_mode", int(c.mode))
        prog.set("u_color", c.color)
        prog.set("u_nan_color", NAN_COLOR)
        if c.mode is ColorMode.SCALAR:
            self.r.colormap_texture(c.colormap).use(location=UNIT_COLORMAP)
            prog.set("t_colormap", UNIT_COLORMAP)
            prog.set("u_scalar_range", c.scalar_range)


# ----------------------------------------------------------------------------- splats
_SPLAT_ATTRS = (("pos", "points", "3f", "a_pos"), ("nrm", "normals", "3f", "a_normal"),
                ("rad", "radii", "f", "a_radius"), ("col", "colors", "4f1", "a_color"),
                ("scal", "scalars", "f", "a_scalar"))


class _SplatPass(Pass):
    """Uploads a layer's splats; attributes the geometry leaves out (None) are not bound."""

    def upload(self, g: GpuLayer) -> None:
        s = g.geometry.splats
        for name, attr, _, _ in _SPLAT_ATTRS:
            a = getattr(s, attr)
            if a is not None:
                g.buffer(name, a)

    def content(self, g: GpuLayer, instanced: bool) -> list:
        """The vertex-array content of the layer's uploaded splat attributes.

        Parameters
        ----------
        g : GpuLayer
        instanced : bool
            One instance per splat over the renderer's quad corners (``a_corner``), else one vertex each.

        Returns
        -------
        list of tuple
            ``(buffer, format, attribute)`` entries as moderngl takes them.
        """
        step = "/i" if instanced else ""
        out = [(self.r.quad, "2f", "a_corner")] if instanced else []
        return out + [(g.buffers[name], fmt + step, attr) for name, _, fmt, attr in _SPLAT_ATTRS if name in g.buffers]


class PointsPass(_SplatPass):
    """Plain GL_POINTS: fixed pixel size or twice the projected radius, lit when normals exist."""

    name = "points"
    modes = (Mode.POINTS,)
    programs = {"main": ProgramSpec("points.vert", "points.frag", CAMERA | LIGHTING | CLIP | COLOR | {
        "u_point_size", "u_attenuate", "u_round", "u_has_normals", "u_radius_scale", "u_px_clamp"})}

    def draw(self, frame: FrameState, item: LayerItem) -> None:
        """Draw the layer's splats as GL points (one vertex each) and count them in ``frame.stats``.

        Parameters
        ----------
        frame : FrameState
        item : LayerItem
        """
        st, g = frame.settings, item.gpu
        prog = self.program()
        self.set_scene(prog, frame)
        self.set_color(prog, frame, item)
        prog.update({"u_radius_scale": float(st.radius_scale), "u_px_clamp": tuple(float(x) for x in st.px_clamp),
                     "u_point_size": float(st.point_size), "u_attenuate": bool(st.attenuate_points),
                     "u_round": bool(st.round_points), "u_has_normals": g.geometry.splats.normals is not None})
        self.ctx.enable(moderngl.PROGRAM_POINT_SIZE)
        g.vao(prog, "points", lambda: self.content(g, False)).render(moderngl.POINTS, vertices=g.geometry.splats.count)
        self.ctx.disable(moderngl.PROGRAM_POINT_SIZE)
        frame.stats["splats"] += g.geometry.splats.count


_SURFEL_UNIFORMS = CAMERA | LIGHTING | CLIP | COLOR | {"u_radius_scale", "u_px_clamp", "u_backface_cull", "u_eps",
                                                       "u_cutoff"}


class _SurfelPass(_SplatPass):
    """Disc-shaped surfels ray-cast in splat.frag, as instanced quads or point sprites."""

    def sprites_fit(self, frame: FrameState, item: LayerItem) -> bool:
        """Whether every splat of the layer fits a GL point sprite this frame: its largest possible size
        in pixels (largest radius, at the layer's nearest distance, clamped, off-axis margin) within the
        driver's point-size range. Small splats — the usual overview — then cost one vertex each.

        ``settings.splat_primitive`` ``"quads"`` answers False and ``"points"`` True without measuring.

        Parameters
        ----------
        frame : FrameState
        item : LayerItem

        Returns
        -------
        bool
        """
        st = frame.settings
        if st.splat_primitive == "quads":
            return False
        if st.splat_primitive == "points":
            return True
        cam, proj, h = frame.camera, frame.proj, frame.size[1]
        r = item.geometry.splats.max_radius * st.radius_scale
        scale = proj[1, 1] * h / 2.0
        if cam.ortho:
            px, corner = r * scale, 0.0
        else:
            lo, hi = self.r.layer_bounds(item.layer)
            nearest = np.clip(cam.position, lo, hi)
            dist = float(np.linalg.norm(cam.position - nearest)) - r
            if dist <= 1e-9:
                return False
            px = r * scale / dist
            corner = float(np.hypot(1.0 / proj[0, 0], 1.0 / proj[1, 1]))   # |xy / -z| at the view's corners
        px = min(max(px, st.px_clamp[0]), st.px_clamp[1])
        return 2.0 * px * (1.0 + corner) + 2.0 <= self.r.max_point_size

    def draw_surfels(self, frame: FrameState, item: LayerItem, pass_define: str) -> None:
        """Draw the layer's surfels with the program variant of ``pass_define``, as point sprites when
        :meth:`sprites_fit`, else as instanced quads, and note which in ``renderer.last_primitive``.

        Parameters
        ----------
        frame : FrameState
        item : LayerItem
        pass_define : str
            ``"PASS_DISC"``, ``"PASS_VIS"`` or ``"PASS_ACCUM"``.
        """
        st, g = frame.settings, item.gpu
        s = g.geometry.splats
        sprites = self.sprites_fit(frame, item)
        prog = self.program("main", {pass_define: 1, "POINT_SPRITE": 1} if sprites else {pass_define: 1})
        self.set_scene(prog, frame)
        self.set_color(prog, frame, item)
        prog.update({"u_radius_scale": float(st.radius_scale), "u_px_clamp": tuple(float(x) for x in st.px_clamp),
                     "u_backface_cull": not st.two_sided, "u_cutoff": float(st.gauss_cutoff),
                     "u_eps": float(st.gauss_eps * s.median_radius * st.radius_scale)})
        if sprites:
            self.ctx.enable(moderngl.PROGRAM_POINT_SIZE)
            g.vao(prog, "points", lambda: self.content(g, False)).render(moderngl.POINTS, vertices=s.count)
            self.ctx.disable(moderngl.PROGRAM_POINT_SIZE)
        else:
            g.vao(prog, "instanced", lambda: self.content(g, True)).render(moderngl.TRIANGLE_STRIP, vertices=4,
                                                                           instances=s.count)
        self.r.last_primitive[item.layer.uid] = "points" if sprites else "quads"


class DiscPass(_SurfelPass):
    """Opaque Phong-lit discs with the true depth of the ray-disc hit."""

    name = "disc"
    modes = (Mode.DISC,)
    programs = {"main": ProgramSpec("splat.vert", "splat.frag", _SURFEL_UNIFORMS,
                                    ({"PASS_DISC": 1}, {"PASS_DISC": 1, "POINT_SPRITE": 1}))}

    def draw(self, frame: FrameState, item: LayerItem) -> None:
        """Draw the layer's discs (point sprites when they fit, else instanced quads) and count them.

        Parameters
        ----------
        frame : FrameState
        item : LayerItem
        """
        self.draw_surfels(frame, item, "PASS_DISC")
        frame.stats["splats"] += item.geometry.splats.count


class GaussianPass(_SurfelPass):
    """Gaussian splatting of every Gaussian layer together: visibility (depth pushed back by epsilon) ->
    accumulation (additive, weighted attributes) -> normalization with deferred shading, sharing the depth
    buffer with the opaque passes."""

    name = "gaussian"
    modes = (Mode.GAUSSIAN,)
    programs = {
        "main": ProgramSpec("splat.vert", "splat.frag", _SURFEL_UNIFORMS,
                            tuple({p: 1, **s} for p in ("PASS_VIS", "PASS_ACCUM") for s in ({}, {"POINT_SPRITE": 1}))),
        "normalize": ProgramSpec("fullscreen.vert", "gauss_normalize.frag", CAMERA | LIGHTING | {
            "t_accum_color", "t_accum_normal", "u_min_weight"}),
    }

    def __init__(self, renderer):
        super().__init__(renderer)
        self.queue: list[LayerItem] = []
        self._frame: FrameState | None = None

    def draw(self, frame: FrameState, item: LayerItem) -> None:
        """Queue the layer: every Gaussian layer of the frame is drawn together in :meth:`finish`.

        Parameters
        ----------
        frame : FrameState
        item : LayerItem
        """
        if self._frame is not frame:         # a frame that failed before finish() leaves nothing behind
            self.queue, self._frame = [], frame
        self.queue.append(item)              # drawn together in finish()

    def finish(self, frame: FrameState) -> None:
        """Draw the queued layers of ``frame`` in the three phases (visibility, accumulation,
        normalization with deferred shading) and count their splats; a queue left by another frame is dropped.

        Parameters
        ----------
        frame : FrameState
        """
        items = self.queue if self._frame is frame else []
        self.queue, self._frame = [], None
        if not items:
            return
        ctx, target = self.ctx, frame.target
        # pass 1: visibility — depth only, pushed back by eps, into the shared depth buffer
        ctx.color_mask = (False, False, False, False)
        for it in items:
            self.draw_surfels(frame, it, "PASS_VIS")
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
        for it in items:
            self.draw_surfels(frame, it, "PASS_ACCUM")
        ctx.disable(moderngl.BLEND)
        # pass 3: normalization + deferred shading into the main target
        target.fbo.use()
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = "1"             # always: write the splats' mean depth where they were accumulated
        prog = self.program("normalize")
        self.set_scene(prog, frame, clip=False)
        c_tex.use(location=UNIT_ACCUM_COLOR)
        n_tex.use(location=UNIT_ACCUM_NORMAL)
        prog.update({"t_accum_color": UNIT_ACCUM_COLOR, "t_accum_normal": UNIT_ACCUM_NORMAL, "u_min_weight": 1e-6})
        self.r.fullscreen(prog)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = "<"
        frame.stats["splats"] += sum(it.geometry.splats.count for it in items)


class SpherePass(_SplatPass):
    """Sphere impostors: analytic ray-sphere hits, or the half-sphere texture variant."""

    name = "sphere"
    modes = (Mode.SPHERE,)
    programs = {"main": ProgramSpec("sphere.vert", "sphere.frag", CAMERA | LIGHTING | CLIP | COLOR | {
        "u_radius_scale", "t_sphere"}, ({}, {"SPHERE_TEXTURE": 1}))}

    def __init__(self, renderer):
        super().__init__(renderer)
        self._textures: dict[tuple, moderngl.Texture] = {}

    def sphere_texture(self, size: int, settings: RenderSettings) -> moderngl.Texture:
        """The D×D half-sphere texture: (height, diffuse, specular, inside) per texel.

        Parameters
        ----------
        size : int
            D, texels per side.
        settings : RenderSettings
            Its ``light_dir`` and ``material`` are baked into the diffuse and specular channels.

        Returns
        -------
        moderngl.Texture
            (D, D) texels of 4 float32 components, linear filtering; cached per size, light and material
            (the last four kept).
        """
        key = (size, tuple(settings.light_dir), tuple(settings.material))
        tex = self._textures.get(key)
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
            while len(self._textures) >= 4:          # a light or material being dragged: keep the last few
                self.t.release(self._textures.pop(next(iter(self._textures))))
            self._textures[key] = tex
        return tex

    def draw(self, frame: FrameState, item: LayerItem) -> None:
        """Draw one instanced quad per sphere (analytic, or the half-sphere texture variant when
        ``settings.sphere_variant == "texture"``) and count them.

        Parameters
        ----------
        frame : FrameState
        item : LayerItem
        """
        st, g = frame.settings, item.gpu
        tex = st.sphere_variant == "texture"
        prog = self.program("main", {"SPHERE_TEXTURE": 1} if tex else None)
        self.set_scene(prog, frame)
        self.set_color(prog, frame, item)
        prog.set("u_radius_scale", float(st.radius_scale))
        if tex:
            self.sphere_texture(st.sphere_texture_size, st).use(location=UNIT_SPHERE)
            prog.set("t_sphere", UNIT_SPHERE)
        n = g.geometry.splats.count
        g.vao(prog, "instanced", lambda: self.content(g, True)).render(moderngl.TRIANGLE_STRIP, vertices=4, instances=n)
        frame.stats["splats"] += n

    def release(self) -> None:
        """Forget the cached sphere textures (the tracker frees them)."""
        self._textures.clear()                       # the tracker frees them


# ----------------------------------------------------------------------------- meshes, volumes
class MeshPass(Pass):
    """Triangle meshes (flat, Gouraud or Phong) and, unlit, their line and vertex cells; also a grid's
    boundary surface."""

    name = "mesh"
    modes = (Mode.MESH, Mode.SURFACE)
    programs = {"main": ProgramSpec("mesh.vert", "mesh.frag", CAMERA | LIGHTING | CLIP | COLOR,
                                    tuple({"SHADING": int(s), **u} for s in Shading for u in ({}, {"UNLIT": 1})))}

    def upload(self, g: GpuLayer) -> None:
        """Upload the triangles (points, normals, colors or scalars, face indices) and, when the geometry has
        them, the line and vertex cells.

        Parameters
        ----------
        g : GpuLayer
        """
        tri, lines = g.geometry.triangles, g.geometry.lines
        g.buffer("pos", tri.points)
        g.buffer("nrm", tri.normals)
        for name, a in (("col", tri.colors), ("scal", tri.scalars)):
            if a is not None:
                g.buffer(name, a)
        g.buffer("index", tri.faces)
        if lines is not None:
            g.buffer("epos", lines.points)
            for name, a in (("ecol", lines.colors), ("escal", lines.scalars)):
                if a is not None:
                    g.buffer(name, a)

    @staticmethod
    def _content(g, prefix):
        fmts = (("pos", "3f", "a_pos"), ("nrm", "3f", "a_normal"), ("col", "4f1", "a_color"), ("scal", "f", "a_scalar"))
        return [(g.buffers[prefix + n], f, a) for n, f, a in fmts if prefix + n in g.buffers]

    def draw(self, frame: FrameState, item: LayerItem) -> None:
        """Draw the triangles with the settings' shading, then the line and vertex cells unlit; count
        triangles and vertex cells in ``frame.stats``.

        Parameters
        ----------
        frame : FrameState
        item : LayerItem
        """
        st, g = frame.settings, item.gpu
        tri, lines = g.geometry.triangles, g.geometry.lines
        shading = int(Shading[st.shading.upper()])
        if tri.count:
            prog = self.program("main", {"SHADING": shading})
            self.set_scene(prog, frame)
            self.set_color(prog, frame, item)
            g.vao(prog, "mesh", lambda: self._content(g, ""), index="index").render(moderngl.TRIANGLES,
                                                                                  vertices=tri.faces.size)
        if lines is not None:   # line and vertex cells (curves, outlines, point sets): unlit, same coloring
            lp = self.program("main", {"SHADING": shading, "UNLIT": 1})
            self.set_scene(lp, frame)
            self.set_color(lp, frame, item)
            vao = g.vao(lp, "extra", lambda: self._content(g, "e"))
            if lines.n_line_vertices:
                vao.render(moderngl.LINES, vertices=lines.n_line_vertices)
            if lines.n_vertices:
                self.ctx.point_size = float(st.point_size)
                vao.render(moderngl.POINTS, vertices=lines.n_vertices, first=lines.n_line_vertices)
        frame.stats["triangles"] += tri.count
        frame.stats["splats"] += lines.n_vertices if lines is not None else 0


class VolumeSlicePass(Pass):
    """Three axis-aligned slices through a 3D scalar texture, placed by the layer's slice options."""

    name = "slices"
    modes = (Mode.SLICES,)
    programs = {"main": ProgramSpec("volume_slice.vert", "volume_slice.frag", CAMERA | CLIP | COLOR | {"t_volume"})}

    def upload(self, g: GpuLayer) -> None:
        """Upload the volume as a 3-D float32 texture (x fastest, linear filtering) and reserve the buffer
        of the slice quads.

        Parameters
        ----------
        g : GpuLayer
        """
        vol = g.geometry.volume

        def make(t):
            tex = t.texture3d(vol.dims, 1, vol.volume.tobytes(order="F"), dtype="f4")   # x fastest
            tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
            tex.repeat_x = tex.repeat_y = tex.repeat_z = False
            return tex
        g.texture("volume", make)
        g.buffer("quad", reserve=18 * 6 * 4)

    def draw(self, frame: FrameState, item: LayerItem) -> None:
        """Draw the shown slices at the layer's slice positions; the quads are rebuilt only when the
        positions or the shown axes changed.

        Parameters
        ----------
        frame : FrameState
        item : LayerItem
        """
        ly, g = item.layer, item.gpu
        prog = self.program()
        self.set_scene(prog, frame, lighting=False)
        self.set_color(prog, frame, item)
        g.textures["volume"].use(location=UNIT_VOLUME)
        prog.set("t_volume", UNIT_VOLUME)
        state = (tuple(float(f) for f in ly.slice_position), tuple(bool(x) for x in ly.slice_show))
        if g.state.get("slices") != state:
            quads, count = slice_quads(g.geometry.volume, *state)
            g.buffers["quad"].write(quads.tobytes())
            g.state["slices"], g.state["count"] = state, count
        if g.state["count"]:
            g.vao(prog, "slices", lambda: [(g.buffers["quad"], "3f 3f", "a_pos", "a_tex")]).render(
                moderngl.TRIANGLES, vertices=g.state["count"])


# ----------------------------------------------------------------------------- diagrams
_DIAGRAM_UNIFORMS = frozenset({"u_origin", "u_size", "u_z", "t_sites", "u_n_sites", "u_metric", "u_dims",
                               "u_edge_px", "u_site_px"})


def sites_texture(t, diagram) -> moderngl.Texture:
    """The diagram's sites as a float texture (nearest filtering), 1024 texels a row.

    Parameters
    ----------
    t : Tracker
        Creates (and later frees) the texture.
    diagram : DiagramSites

    Returns
    -------
    moderngl.Texture
        RGBA float32, texel k at (k % 1024, k // 1024): (x, y, additive weight, multiplicative weight).
    """
    data = diagram.texels()
    tex = t.texture((data.shape[1], data.shape[0]), 4, np.ascontiguousarray(data).tobytes(), dtype="f4")
    tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
    return tex


class DiagramPass(Pass):
    """Diagram mode: a quad over a point layer's (padded) box whose fragments find their winning site under
    the layer's metric (``diagram.frag``), colored per site with darkened boundaries (about 2 px wide) and
    dots at the sites.
    The ``labels`` program writes the winning indices into an integer target (``render_diagram_labels``)."""

    name = "diagram"
    modes = (Mode.DIAGRAM,)
    programs = {"main": ProgramSpec("diagram.vert", "diagram.frag", CAMERA | CLIP | _DIAGRAM_UNIFORMS),
                "labels": ProgramSpec("diagram.vert", "diagram.frag", CAMERA | CLIP | _DIAGRAM_UNIFORMS,
                                      ({"LABELS": 1},))}

    def upload(self, g: GpuLayer) -> None:
        """Upload the sites texture.

        Parameters
        ----------
        g : GpuLayer
        """
        g.texture("sites", lambda t: sites_texture(t, g.geometry.diagram))

    @staticmethod
    def uniforms(diagram) -> dict:
        """The uniforms of both programs that describe the sites and the box.

        Parameters
        ----------
        diagram : DiagramSites

        Returns
        -------
        dict of str to value
        """
        return {"u_origin": tuple(float(x) for x in diagram.origin), "u_size": tuple(float(x) for x in diagram.size),
                "u_z": float(diagram.z), "t_sites": UNIT_SITES, "u_n_sites": int(diagram.count),
                "u_metric": DIAGRAM_METRICS.index(diagram.metric)}

    def draw(self, frame: FrameState, item: LayerItem) -> None:
        """Draw the layer's diagram quad (its sites as dots in it) and count the sites in ``frame.stats``.

        Parameters
        ----------
        frame : FrameState
        item : LayerItem
        """
        g, d = item.gpu, item.geometry.diagram
        prog = self.program()
        self.set_scene(prog, frame, lighting=False)
        g.textures["sites"].use(location=UNIT_SITES)
        prog.update(self.uniforms(d))
        prog.update({"u_dims": (2.0, 2.0), "u_edge_px": 1.0, "u_site_px": max(1.5, float(frame.settings.point_size))})
        g.vao(prog, "diagram", lambda: [(self.r.quad, "2f", "a_corner")]).render(moderngl.TRIANGLE_STRIP, vertices=4)
        frame.stats["splats"] += d.count


# ----------------------------------------------------------------------------- overlays, post
class OverlayPass(Pass):
    """Bounding box of the scene and wireframes of the layers drawn as meshes, as lines over the surface."""

    name = "overlays"
    programs = {"main": ProgramSpec("lines.vert", "lines.frag", CAMERA | CLIP | {
        "u_clip_lines", "u_depth_bias", "u_line_color"})}

    def __init__(self, renderer):
        super().__init__(renderer)
        self._box = None

    def finish(self, frame: FrameState) -> None:
        """Draw the wireframes of the mesh-mode layers and the scene's bounding box, as the settings ask.

        Parameters
        ----------
        frame : FrameState
        """
        st = frame.settings
        if not (st.bbox or st.wireframe):
            return
        prog = self.program()
        self.set_scene(prog, frame, lighting=False)
        prog.set("u_clip_lines", False)
        if st.wireframe:
            prog.set("u_depth_bias", 2e-4)
            prog.set("u_line_color", (0.05, 0.05, 0.05, 1.0))
            for it in frame.items:
                if it.mode is Mode.MESH:
                    self.draw_edges(prog, it.gpu)
        if st.bbox:
            lo, hi = frame.bounds
            c = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])],
                         np.float32)
            idx = [0, 1, 2, 3, 4, 5, 6, 7, 0, 2, 1, 3, 4, 6, 5, 7, 0, 4, 1, 5, 2, 6, 3, 7]
            if self._box is None:
                buf = self.t.buffer(reserve=24 * 12)
                self._box = (buf, self.t.vertex_array(prog.gl, [(buf, "3f", "a_pos")]))
            self._box[0].write(c[idx].tobytes())
            prog.set("u_depth_bias", 0.0)
            bgl = float(np.mean(st.background))
            prog.set("u_line_color", (0.1, 0.1, 0.1, 1.0) if bgl > 0.5 else (0.85, 0.85, 0.85, 1.0))
            self._box[1].render(moderngl.LINES, vertices=24)

    @staticmethod
    def draw_edges(prog: ShaderProgram, g: GpuLayer) -> None:
        """Draw the unique edges of a layer's triangles as lines (uploaded on the first wireframe frame).

        Parameters
        ----------
        prog : ShaderProgram
            The line program, its uniforms already set.
        g : GpuLayer
        """
        tri = g.geometry.triangles
        g.buffer("edge_pos", tri.edge_points)          # the edges are computed on the first wireframe frame
        g.buffer("edges", tri.edges)
        g.vao(prog, "edges", lambda: [(g.buffers["edge_pos"], "3f", "a_pos")], index="edges").render(
            moderngl.LINES, vertices=tri.edges.size)

    def release(self) -> None:
        """Forget the bounding-box buffer and vertex array (the tracker frees them)."""
        self._box = None                             # the tracker frees it


class EDLPass(Pass):
    """Eye-dome lighting post pass: darkens pixels whose neighbours are nearer (optional)."""

    name = "edl"
    programs = {"main": ProgramSpec("fullscreen.vert", "edl.frag", CAMERA | {
        "t_color", "t_depth", "u_edl_strength", "u_edl_radius", "u_near", "u_far", "u_ortho_ref"})}

    def finish(self, frame: FrameState) -> None:
        """Shade the frame's color by its depth (when ``settings.edl``), through the target's post
        framebuffer, and copy the result back.

        Parameters
        ----------
        frame : FrameState
        """
        st, target, ctx = frame.settings, frame.target, self.ctx
        if not st.edl:
            return
        post_tex, post_fbo = target.post
        post_fbo.use()
        ctx.disable(moderngl.DEPTH_TEST)
        prog = self.program()
        prog.update(frame.camera_uniforms)
        target.color.use(location=UNIT_COLOR)
        target.depth.use(location=UNIT_DEPTH)
        # ortho: depth differences relative to the visible extent (what the eye distance is in perspective
        # at the default framing), so the shading follows the zoom and not where the view origin sits
        prog.update({"t_color": UNIT_COLOR, "t_depth": UNIT_DEPTH, "u_edl_strength": float(st.edl_strength),
                     "u_edl_radius": float(st.edl_radius), "u_near": float(frame.near), "u_far": float(frame.far),
                     "u_ortho_ref": float(1.2 * frame.camera.ortho_height)})
        self.r.fullscreen(prog)
        ctx.copy_framebuffer(target.fbo, post_fbo)
        target.fbo.use()
        ctx.enable(moderngl.DEPTH_TEST)


# the order passes finish in: opaque layer passes (drawn in layer order), Gaussian splatting, overlays, EDL
PASSES: tuple[type[Pass], ...] = (PointsPass, DiscPass, SpherePass, MeshPass, VolumeSlicePass, DiagramPass,
                                  GaussianPass, OverlayPass, EDLPass)

"""Render panel: global render settings, and the scalar legend drawn with imgui over the scene."""
from __future__ import annotations

from imgui_bundle import imgui

from ... import colormaps
from ...scene import MODES, SHADINGS
from .. import commands
from ._util import combo_value

SPLAT_PRIMITIVES = ("quads", "points", "auto")
SPHERE_VARIANTS = ("analytic", "texture")


def _mode_label(mode: str | None) -> str:
    return "auto" if mode is None else mode


def _scalars(state) -> list[str]:
    out = set()
    for ly in state.layers:
        out |= set(ly.dataset.point_data) | set(ly.dataset.cell_data)
    return sorted(out)


def _draw_modes(state) -> None:
    st = state.settings
    imgui.text("mode")
    for i, m in enumerate((None,) + MODES):
        if i % 3:
            imgui.same_line()
        if imgui.radio_button(f"{_mode_label(m)}##mode", st.mode == m):
            commands.set_render_mode(state, m)


def _draw_splat_settings(st) -> None:
    _, st.radius_scale = imgui.slider_float("radius scale", st.radius_scale, 0.05, 10.0, "%.2f",
                                            imgui.SliderFlags_.logarithmic)
    changed, clamp = imgui.drag_float2("px clamp", list(st.px_clamp), 0.1, 0.0, 512.0, "%.1f")
    if changed:
        lo, hi = max(0.0, clamp[0]), max(0.0, clamp[1])
        st.px_clamp = (min(lo, hi), max(lo, hi))
    if imgui.tree_node("Gaussian"):
        _, st.gauss_cutoff = imgui.slider_float("cutoff (sigma)", st.gauss_cutoff, 0.5, 4.0)
        _, st.gauss_eps = imgui.slider_float("epsilon", st.gauss_eps, 0.0, 10.0)
        imgui.tree_pop()
    _, st.splat_primitive = combo_value("splat primitive", st.splat_primitive, SPLAT_PRIMITIVES)
    if imgui.is_item_hovered():
        imgui.set_tooltip("disc/Gaussian splats as instanced quads, GL point sprites, or sprites when they fit")
    _, st.point_size = imgui.slider_float("point size", st.point_size, 1.0, 16.0)


def _draw_shading(st) -> None:
    _, st.lighting = imgui.checkbox("lighting", st.lighting)
    imgui.same_line()
    _, st.two_sided = imgui.checkbox("two-sided", st.two_sided)
    _, st.shading = combo_value("shading", st.shading, SHADINGS)
    _, st.sphere_variant = combo_value("sphere variant", st.sphere_variant, SPHERE_VARIANTS)
    _, st.wireframe = imgui.checkbox("wireframe", st.wireframe)
    imgui.same_line()
    _, st.bbox = imgui.checkbox("bounding box", st.bbox)
    _, st.edl = imgui.checkbox("eye-dome lighting", st.edl)
    if st.edl:
        _, st.edl_strength = imgui.slider_float("EDL strength", st.edl_strength, 0.1, 5.0)
        _, st.edl_radius = imgui.slider_float("EDL radius", st.edl_radius, 0.5, 4.0)
    changed, bg = imgui.color_edit3("background", list(st.background))
    if changed:
        st.background = tuple(bg)


def _draw_color_mapping(state, view) -> None:
    st = state.settings
    names = [None] + _scalars(state)
    changed, scalar = combo_value("scalar", st.scalar if st.scalar in names else None, names,
                                  ["(none)"] + names[1:])
    if changed:
        st.scalar, st.scalar_range = scalar, None
    cms = colormaps.names()
    _, st.colormap = combo_value("colormap", st.colormap, cms)
    auto = st.scalar_range is None
    changed, auto = imgui.checkbox("auto range", auto)
    if changed:
        if auto:
            st.scalar_range = None
        else:
            leg = view.frame.legend if view.frame is not None else None
            st.scalar_range = tuple(leg[1]) if leg else (0.0, 1.0)
    if st.scalar_range is not None:
        lo, hi = st.scalar_range
        speed = max(abs(hi - lo), 1e-6) / 200.0
        changed, rng = imgui.drag_float2("range", [float(lo), float(hi)], speed, 0.0, 0.0, "%.4g")
        if changed and rng[1] > rng[0]:
            st.scalar_range = (rng[0], rng[1])
    _, st.legend = imgui.checkbox("legend", st.legend)


def draw_render_panel(state, view) -> None:
    """The Render panel: mode, splat and shading settings, color mapping.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    view : ViewRuntime
        The window's runtime.
    """
    _draw_modes(state)
    _draw_splat_settings(state.settings)
    _draw_shading(state.settings)
    imgui.separator()
    _draw_color_mapping(state, view)


def draw_legend_overlay(state, view) -> None:
    """A colorbar at the right edge of the scene area (background draw list: under the panels).

    Parameters
    ----------
    state : AppState
        The viewer's model.
    view : ViewRuntime
        The window's runtime.
    """
    fr = view.frame
    if fr is None or fr.legend is None or not state.settings.legend:
        return
    cmap, rng, title = fr.legend
    s = view.fb_scale or 1.0
    vx, vy, vw, vh = (v / s for v in state.viewport)
    if vw < 120 or vh < 120:
        return
    dl = imgui.get_background_draw_list()
    bar_w, bar_h = 16.0, vh * 0.5
    x0, y0 = vx + vw - bar_w - 70.0, vy + (vh - bar_h) / 2
    tab = colormaps.table(cmap, 64)
    n = len(tab)
    for i in range(n):       # top = high values
        c0 = tab[n - 1 - i]
        col = imgui.color_convert_float4_to_u32(imgui.ImVec4(float(c0[0]), float(c0[1]), float(c0[2]), 1.0))
        ya, yb = y0 + bar_h * i / n, y0 + bar_h * (i + 1) / n
        dl.add_rect_filled(imgui.ImVec2(x0, ya), imgui.ImVec2(x0 + bar_w, yb + 0.5), col)
    white = imgui.color_convert_float4_to_u32(imgui.ImVec4(0.95, 0.95, 0.95, 1.0))
    dl.add_rect(imgui.ImVec2(x0 - 1, y0 - 1), imgui.ImVec2(x0 + bar_w + 1, y0 + bar_h + 1), white)
    dl.add_text(imgui.ImVec2(x0 + bar_w + 4, y0 - 7), white, f"{rng[1]:.4g}")
    dl.add_text(imgui.ImVec2(x0 + bar_w + 4, y0 + bar_h - 7), white, f"{rng[0]:.4g}")
    if title:
        dl.add_text(imgui.ImVec2(x0 - 10, y0 - 26), white, str(title)[:20])

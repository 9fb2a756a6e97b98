// colormap.glsl — the base color of an element: per-element color, a uniform color, or a scalar
// mapped through a colormap texture (256x1, from matplotlib's maintained colormaps).
uniform int u_color_mode;       // COLOR_MODE_ELEMENT, _UNIFORM or _SCALAR (splatview.shaders.ColorMode)
uniform vec4 u_color;
uniform sampler2D t_colormap;
uniform vec2 u_scalar_range;
uniform vec4 u_nan_color;

vec4 base_color(vec4 c, float s) {
    if (u_color_mode == COLOR_MODE_UNIFORM) return u_color;
    if (u_color_mode == COLOR_MODE_SCALAR) {
        if (isnan(s)) return u_nan_color;
        float span = u_scalar_range.y - u_scalar_range.x;
        float t = span > 0.0 ? clamp((s - u_scalar_range.x) / span, 0.0, 1.0) : 0.5;
        return vec4(texture(t_colormap, vec2(t * (255.0 / 256.0) + 0.5 / 256.0, 0.5)).rgb, 1.0);
    }
    return c;
}

// mesh.frag — flat (normal from screen-space derivatives), Gouraud (interpolated lit color) or
// Phong (per-fragment lighting from the interpolated normal) shading of triangle meshes;
// UNLIT: plain colors (line cells).
#include "common.glsl"
#include "lighting.glsl"
#include "clip.glsl"

in vec3 v_eye;
in vec3 v_normal;
in vec4 v_color;
layout(location = 0) out vec4 f_color;

void main() {
    if (u_n_clip > 0 && is_clipped((u_inv_view * vec4(v_eye, 1.0)).xyz)) discard;
    vec3 v = u_ortho ? vec3(0.0, 0.0, 1.0) : normalize(-v_eye);
#if defined(UNLIT)
    f_color = vec4(v_color.rgb, 1.0);
#elif SHADING == SHADING_GOURAUD
    f_color = vec4(v_color.rgb, 1.0);
#else
#if SHADING == SHADING_FLAT
    vec3 n = normalize(cross(dFdx(v_eye), dFdy(v_eye)));
#else
    vec3 n = safe_normal(v_normal, v);
#endif
    if (dot(n, v) < 0.0) n = -n;
    f_color = vec4(shade(v_color.rgb, n, v), 1.0);
#endif
}

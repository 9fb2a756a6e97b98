// points.frag — square GL_POINTS (round when u_round), lit per point when normals exist.
#include "common.glsl"
#include "lighting.glsl"
#include "clip.glsl"

in vec4 v_color;
in vec3 v_normal;
in vec3 v_eye;
uniform bool u_round;
uniform bool u_has_normals;
layout(location = 0) out vec4 f_color;

void main() {
    if (u_round && length(gl_PointCoord - 0.5) > 0.5) discard;
    if (u_n_clip > 0 && is_clipped((u_inv_view * vec4(v_eye, 1.0)).xyz)) discard;
    vec3 col = v_color.rgb;
    if (u_has_normals) {
        vec3 v = u_ortho ? vec3(0.0, 0.0, 1.0) : normalize(-v_eye);
        vec3 n = safe_normal(v_normal, v);
        if (dot(n, v) < 0.0) n = -n;
        col = shade(col, n, v);
    }
    f_color = vec4(col, 1.0);
}

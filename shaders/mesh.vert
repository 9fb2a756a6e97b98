// mesh.vert — triangle meshes; SHADING is SHADING_FLAT, SHADING_GOURAUD (lit per vertex) or SHADING_PHONG
// (splatview.shaders.Shading).
#include "common.glsl"
#include "colormap.glsl"
#include "lighting.glsl"

in vec3 a_pos;
in vec3 a_normal;
in vec4 a_color;
in float a_scalar;

out vec3 v_eye;
out vec3 v_normal;
out vec4 v_color;

void main() {
    vec4 e = u_view * vec4(a_pos, 1.0);
    gl_Position = u_proj * e;
    v_eye = e.xyz;
    v_normal = mat3(u_view) * a_normal;
    vec4 c = base_color(a_color, a_scalar);
#if SHADING == SHADING_GOURAUD && !defined(UNLIT)
    vec3 v = u_ortho ? vec3(0.0, 0.0, 1.0) : normalize(-e.xyz);
    vec3 n = safe_normal(v_normal, v);
    if (dot(n, v) < 0.0) n = -n;
    c.rgb = shade(c.rgb, n, v);
#endif
    v_color = c;
}

// sphere.vert — view-aligned billboards for sphere splatting. Analytic variant: the quad lies in
// the plane tangent to the sphere's front and is sized to cover its perspective silhouette.
// SPHERE_TEXTURE variant: a quad of half-size R through the center (the texture holds the
// half-sphere's height and shading).
#include "common.glsl"
#include "colormap.glsl"

in vec2 a_corner;
in vec3 a_pos;
in float a_radius;
in vec4 a_color;
in float a_scalar;

uniform float u_radius_scale;

flat out vec3 v_center;
flat out float v_radius;
flat out vec4 v_color;
out vec2 v_uv;

void main() {
    vec3 c = (u_view * vec4(a_pos, 1.0)).xyz;
    float r = a_radius * u_radius_scale;
    vec3 p;
#ifdef SPHERE_TEXTURE
    p = c + vec3(a_corner * r, 0.0);
#else
    if (u_ortho) {
        p = vec3(c.xy + a_corner * r, c.z + r);
    } else {
        float zf = min(c.z + r, -1e-4);             // front tangent plane (clamped before the eye)
        float half_size = r * (1.0 + length(c.xy) / max(-c.z - r, 1e-4)) * 1.05;
        half_size = min(half_size, 1e3 * r);
        p = vec3(c.xy * (zf / c.z) + a_corner * half_size, zf);
    }
#endif
    gl_Position = u_proj * vec4(p, 1.0);
    v_center = c;
    v_radius = r;
    v_color = base_color(a_color, a_scalar);
    v_uv = a_corner;
}

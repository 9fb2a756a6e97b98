// points.vert — plain GL_POINTS: the fast preview and the speed baseline. Fixed pixel size, or
// attenuated: twice the splat radius projected to pixels, clamped.
#include "common.glsl"
#include "colormap.glsl"

in vec3 a_pos;
in vec3 a_normal;
in float a_radius;
in vec4 a_color;
in float a_scalar;

uniform float u_point_size;
uniform bool u_attenuate;
uniform float u_radius_scale;
uniform vec2 u_px_clamp;

out vec4 v_color;
out vec3 v_normal;
out vec3 v_eye;

void main() {
    vec4 e = u_view * vec4(a_pos, 1.0);
    gl_Position = u_proj * e;
    float size = u_point_size;
    if (u_attenuate) {
        size = clamp(a_radius * u_radius_scale * pixels_per_unit(e.z), u_px_clamp.x, u_px_clamp.y) * 2.0;
    }
    gl_PointSize = max(size, 1.0);
    v_color = base_color(a_color, a_scalar);
    v_normal = mat3(u_view) * a_normal;
    v_eye = e.xyz;
}

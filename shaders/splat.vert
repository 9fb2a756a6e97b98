// splat.vert — instanced quads for disc and Gaussian surfel splats (disc, visibility and
// accumulation passes). Each instance is one surfel: center, normal, radius; the quad spans the
// disc in its tangent plane so the fragment shader can ray-cast it perspective-correctly.
#include "common.glsl"
#include "colormap.glsl"

in vec2 a_corner;      // per vertex: quad corner in [-1, 1]^2
in vec3 a_pos;         // per instance
in vec3 a_normal;
in float a_radius;
in vec4 a_color;
in float a_scalar;

uniform float u_radius_scale;
uniform vec2 u_px_clamp;      // min, max splat radius in pixels
uniform bool u_backface_cull;

flat out vec3 v_center;       // eye space
flat out vec3 v_normal;       // eye space, unit
flat out float v_radius;
flat out vec4 v_color;

void main() {
    vec3 c = (u_view * vec4(a_pos, 1.0)).xyz;
    vec3 n = normalize(mat3(u_view) * a_normal);
    float r = a_radius * u_radius_scale;
    float ppu = pixels_per_unit(c.z);
    float rpx = r * ppu;
    r *= clamp(rpx, u_px_clamp.x, u_px_clamp.y) / max(rpx, 1e-12);
    vec3 to_eye = u_ortho ? vec3(0.0, 0.0, 1.0) : -c;
    if (u_backface_cull && dot(n, to_eye) < 0.0) {
        gl_Position = vec4(2.0, 2.0, 2.0, 1.0);   // outside the clip volume: culled
        return;
    }
    vec3 t = abs(n.x) > 0.9 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 u = normalize(cross(n, t));
    vec3 w = cross(n, u);
    vec3 p = c + r * (a_corner.x * u + a_corner.y * w);
    gl_Position = u_proj * vec4(p, 1.0);
    v_center = c;
    v_normal = n;
    v_radius = r;
    v_color = base_color(a_color, a_scalar);
}

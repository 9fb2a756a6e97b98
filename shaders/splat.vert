// splat.vert — disc and Gaussian surfel splats (disc, visibility and accumulation passes). Each
// surfel (center, normal, radius) is an instanced quad spanning the disc in its tangent plane, or with
// POINT_SPRITE one GL point whose square covers the disc's projection (one vertex per splat instead of
// four; used when the driver's point-size range allows). Either way the fragment shader ray-casts the
// disc perspective-correctly from gl_FragCoord, so both give the same pixels.
#include "common.glsl"
#include "colormap.glsl"

#ifndef POINT_SPRITE
in vec2 a_corner;      // per vertex: quad corner in [-1, 1]^2
#endif
in vec3 a_pos;         // per instance (per vertex for point sprites)
in vec3 a_normal;
in float a_radius;
in vec4 a_color;
in float a_scalar;

uniform float u_radius_scale;
uniform vec2 u_px_clamp;      // min, max splat radius in pixels
uniform bool u_backface_cull;
uniform float u_eps;          // Gaussian visibility offset (eye-space units)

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
#ifdef POINT_SPRITE
    // every point c + d (|d| <= r) projects within r * (1 + |c.xy| / -z_near) * (pixels per unit at
    // z_near = c.z + r) of the center's projection (perspective); exactly r pixels-per-unit (ortho)
    gl_Position = u_proj * vec4(c, 1.0);
    float near_z = min(c.z + r, -1e-6);
    float half_px = u_ortho ? r * pixels_per_unit(c.z)
                            : r * pixels_per_unit(near_z) * (1.0 + length(c.xy) / max(-near_z, 1e-6));
    gl_PointSize = 2.0 * half_px + 2.0;
#else
    vec3 t = abs(n.x) > 0.9 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 u = normalize(cross(n, t));
    vec3 w = cross(n, u);
    vec3 p = c + r * (a_corner.x * u + a_corner.y * w);
#ifdef PASS_VIS
    // pushed back by u_eps in eye space along each corner's view ray (same screen footprint)
    p = u_ortho ? p - vec3(0.0, 0.0, u_eps) : p * ((-p.z + u_eps) / max(-p.z, 1e-9));
#endif
    gl_Position = u_proj * vec4(p, 1.0);
#endif
    v_center = c;
    v_normal = n;
    v_radius = r;
    v_color = base_color(a_color, a_scalar);
}

// splat.frag — ray–disc intersection for surfel splats. Defines select the pass:
//   PASS_DISC   opaque Phong-lit disc writing the true depth of the ray–disc hit
//   PASS_VIS    Gaussian visibility pass: depth only, pushed back by u_eps in eye space
//   PASS_ACCUM  Gaussian accumulation: (w*color, w) and (w*normal, w*z_eye) under a truncated Gaussian
#include "common.glsl"
#include "lighting.glsl"
#include "clip.glsl"

flat in vec3 v_center;
flat in vec3 v_normal;
flat in float v_radius;
flat in vec4 v_color;

uniform float u_eps;          // visibility offset (eye-space units)
uniform float u_cutoff;       // the disc border lies at u_cutoff standard deviations

layout(location = 0) out vec4 f_color;
#ifdef PASS_ACCUM
layout(location = 1) out vec4 f_normal;
#endif

void main() {
    vec3 ro, rd;
    view_ray(gl_FragCoord.xy, ro, rd);
    float denom = dot(rd, v_normal);
    if (abs(denom) < 1e-7) discard;
    float t = dot(v_center - ro, v_normal) / denom;
    vec3 hit = ro + t * rd;
    vec3 d = hit - v_center;
    float r2 = dot(d, d) / (v_radius * v_radius);
    if (r2 > 1.0) discard;
    if (u_n_clip > 0 && is_clipped((u_inv_view * vec4(hit, 1.0)).xyz)) discard;
    vec3 n = denom > 0.0 ? -v_normal : v_normal;   // face the viewer (two-sided)
    // Quads lie in the disc's plane, so their rasterized depth already is the hit's depth (and the
    // visibility offset is applied in the vertex shader): no gl_FragDepth write, which keeps the early
    // depth test. Point sprites sit at the center's depth and write the hit's depth.
#if defined(PASS_VIS)
#ifdef POINT_SPRITE
    gl_FragDepth = eye_to_depth(hit - vec3(0.0, 0.0, u_eps));
#endif
    f_color = vec4(0.0);
#elif defined(PASS_ACCUM)
#ifdef POINT_SPRITE
    gl_FragDepth = eye_to_depth(hit);
#endif
    float w = exp(-0.5 * u_cutoff * u_cutoff * r2);
    f_color = vec4(v_color.rgb * w, w);
    f_normal = vec4(n * w, w * hit.z);             // alpha: w * eye depth, for the unbiased depth of pass 3
#else
#ifdef POINT_SPRITE
    gl_FragDepth = eye_to_depth(hit);
#endif
    f_color = vec4(shade(v_color.rgb, n, -rd), 1.0);
#endif
}

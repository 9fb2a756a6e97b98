// sphere.frag — sphere impostors. Analytic: ray–sphere intersection, gl_FragDepth of the hit,
// Phong from the exact normal, so intersecting spheres meet on their true intersection curve.
// SPHERE_TEXTURE: the text's variant — a DxD RGBA texture holds (height, diffuse, specular, mask)
// of a unit half-sphere; depth = depth of q_i + R * height, color from the stored shading.
#include "common.glsl"
#include "lighting.glsl"
#include "clip.glsl"

flat in vec3 v_center;
flat in float v_radius;
flat in vec4 v_color;
in vec2 v_uv;

uniform sampler2D t_sphere;

layout(location = 0) out vec4 f_color;

void main() {
#ifdef SPHERE_TEXTURE
    vec4 s = texture(t_sphere, v_uv * 0.5 + 0.5);
    if (s.a < 0.5) discard;
    vec3 hit = vec3(v_center.xy + v_uv * v_radius, v_center.z + v_radius * s.r);
    if (u_n_clip > 0 && is_clipped((u_inv_view * vec4(hit, 1.0)).xyz)) discard;
    gl_FragDepth = eye_to_depth(hit);
    vec3 col = u_lighting ? v_color.rgb * (u_material.x + u_material.y * s.g) + vec3(u_material.z * s.b)
                          : v_color.rgb;
    f_color = vec4(col, 1.0);
#else
    vec3 ro, rd;
    view_ray(gl_FragCoord.xy, ro, rd);
    // intersect from the ray's closest approach to the center: |oc|^2 - R^2 from a far origin would
    // cancel catastrophically in float (small spheres seen from far, and ortho views from far back)
    float t0 = dot(v_center - ro, rd);
    vec3 oc = ro + t0 * rd - v_center;              // perpendicular offset of the ray from the center
    float disc = v_radius * v_radius - dot(oc, oc);
    if (disc < 0.0) discard;
    vec3 hit = ro + (t0 - sqrt(disc)) * rd;
    if (u_n_clip > 0 && is_clipped((u_inv_view * vec4(hit, 1.0)).xyz)) discard;
    vec3 n = (hit - v_center) / v_radius;
    gl_FragDepth = eye_to_depth(hit);
    f_color = vec4(shade(v_color.rgb, n, -rd), 1.0);
#endif
}

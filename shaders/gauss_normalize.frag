// gauss_normalize.frag — Gaussian splatting pass 3: divides the accumulated attributes by the
// accumulated weight (partition of unity per pixel) and applies deferred Phong shading with the
// normalized normal. Pixels no splat reached are discarded (background or other layers stay).
// The depth written is the weighted mean eye depth of the splats, replacing the visibility pass's
// depth (pushed back by epsilon), so picking, EDL and later overlays see the surface itself.
#include "common.glsl"
#include "lighting.glsl"

uniform sampler2D t_accum_color;
uniform sampler2D t_accum_normal;
uniform float u_min_weight;

in vec2 v_uv;
layout(location = 0) out vec4 f_color;

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    vec4 a = texelFetch(t_accum_color, p, 0);
    if (a.a <= u_min_weight) discard;
    vec3 col = a.rgb / a.a;
    vec4 na = texelFetch(t_accum_normal, p, 0);
    vec3 n = na.xyz;
    gl_FragDepth = eye_to_depth(vec3(0.0, 0.0, na.a / a.a));
    float ln = length(n);
    n = ln > 0.0 ? n / ln : vec3(0.0, 0.0, 1.0);
    vec3 ro, rd;
    view_ray(gl_FragCoord.xy, ro, rd);
    f_color = vec4(shade(col, n, -rd), 1.0);
}

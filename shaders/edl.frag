// edl.frag — eye-dome lighting post pass: darkens each pixel by how much nearer its neighbours
// are (in log depth), which reveals shape in unlit clouds without normals.
#include "common.glsl"
uniform sampler2D t_color;
uniform sampler2D t_depth;
uniform float u_edl_strength;
uniform float u_edl_radius;
uniform float u_near;
uniform float u_far;
uniform float u_ortho_ref;    // ortho: the depth scale (about the visible extent)
in vec2 v_uv;
layout(location = 0) out vec4 f_color;

// Perspective: log2 of the eye distance (differences ~ relative depth). Ortho: linear depth over a fixed
// scale, so moving the view origin back (ortho distance is only a zoom) leaves the shading unchanged.
float log_depth(float d) {
    if (u_ortho) return (u_near + d * (u_far - u_near)) / (max(u_ortho_ref, 1e-12) * 0.693147);
    float z = (2.0 * u_near * u_far) / (u_far + u_near - (d * 2.0 - 1.0) * (u_far - u_near));
    return log2(max(z, 1e-12));
}

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    vec4 c = texelFetch(t_color, p, 0);
    float d = texelFetch(t_depth, p, 0).r;
    if (d >= 1.0) { f_color = c; return; }          // background stays as it is
    float ld = log_depth(d);
    ivec2 size = textureSize(t_depth, 0);
    float sum = 0.0;
    for (int i = 0; i < 8; ++i) {
        float a = float(i) * 0.785398163;
        ivec2 q = clamp(p + ivec2(round(vec2(cos(a), sin(a)) * u_edl_radius)), ivec2(0), size - 1);
        float dq = texelFetch(t_depth, q, 0).r;
        // background neighbours count as far away: silhouettes stay unshaded, inner edges darken
        if (dq < 1.0) sum += max(0.0, ld - log_depth(dq));
    }
    float shade = exp(-sum / 8.0 * 300.0 * u_edl_strength);
    f_color = vec4(c.rgb * shade, c.a);
}

// volume_slice.frag — samples the volume's scalar (trilinear) and maps it through the colormap.
#include "common.glsl"
#include "colormap.glsl"
#include "clip.glsl"
uniform sampler3D t_volume;
in vec3 v_tex;
in vec3 v_eye;
layout(location = 0) out vec4 f_color;
void main() {
    if (u_n_clip > 0 && is_clipped((u_inv_view * vec4(v_eye, 1.0)).xyz)) discard;
    float s = texture(t_volume, v_tex).r;
    f_color = vec4(base_color(vec4(0.7), s).rgb, 1.0);
}

// lines.frag — uniform-colored overlay lines.
#include "common.glsl"
#include "clip.glsl"
in vec3 v_eye;
uniform vec4 u_line_color;
uniform bool u_clip_lines;
layout(location = 0) out vec4 f_color;
void main() {
    if (u_clip_lines && u_n_clip > 0 && is_clipped((u_inv_view * vec4(v_eye, 1.0)).xyz)) discard;
    f_color = u_line_color;
}

// lines.vert — overlay lines (bounding boxes, wireframes, slice outlines) with a small depth
// bias toward the viewer so that edges drawn over their own surface stay visible.
#include "common.glsl"
in vec3 a_pos;
uniform float u_depth_bias;
out vec3 v_eye;
void main() {
    vec4 e = u_view * vec4(a_pos, 1.0);
    vec4 c = u_proj * e;
    c.z -= u_depth_bias * c.w;
    gl_Position = c;
    v_eye = e.xyz;
}

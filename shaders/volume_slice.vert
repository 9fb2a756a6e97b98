// volume_slice.vert — axis-aligned slice quads through a 3D scalar texture (volume slices pass).
#include "common.glsl"
in vec3 a_pos;      // world position of the quad corner
in vec3 a_tex;      // 3D texture coordinate
out vec3 v_tex;
out vec3 v_eye;
void main() {
    vec4 e = u_view * vec4(a_pos, 1.0);
    gl_Position = u_proj * e;
    v_tex = a_tex;
    v_eye = e.xyz;
}

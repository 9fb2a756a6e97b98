// diagram.vert — the quad over a diagram layer's (padded) site box, drawn by the diagram pass; with LABELS a
// quad over the whole viewport, each fragment one grid point of render_diagram_labels.
#include "common.glsl"
uniform vec2 u_origin;      // world xy of the box's lower-left corner (sites are stored relative to it)
uniform vec2 u_size;        // box width and height, world units
uniform float u_z;          // the plane of the sites
in vec2 a_corner;           // quad corner in [-1, 1]^2
out vec2 v_rel;             // position relative to u_origin
out vec3 v_world;
void main() {
    vec2 t = a_corner * 0.5 + 0.5;
    v_rel = t * u_size;
    v_world = vec3(u_origin + v_rel, u_z);
#ifdef LABELS
    gl_Position = vec4(a_corner, 0.0, 1.0);
#else
    gl_Position = u_proj * (u_view * vec4(v_world, 1.0));
#endif
}

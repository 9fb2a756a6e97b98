// clip.glsl — up to 6 world-space clip planes (keep p where dot(n, p) + d >= 0); shared by all passes.
uniform int u_n_clip;
uniform vec4 u_clip[6];

bool is_clipped(vec3 p_world) {
    for (int i = 0; i < u_n_clip; ++i) {
        if (dot(u_clip[i].xyz, p_world) + u_clip[i].w < 0.0) return true;
    }
    return false;
}

// common.glsl — camera uniforms, eye-space view rays and depth from eye-space points.
// Used by every pass that ray-casts (disc/Gaussian splats, sphere impostors) or shades.
uniform mat4 u_view;
uniform mat4 u_proj;
uniform mat4 u_inv_proj;
uniform mat4 u_inv_view;
uniform vec2 u_viewport;      // framebuffer size in pixels
uniform bool u_ortho;

// Eye-space ray through window position frag_xy (pixels): origin ro, unit direction rd.
// Uses the projection's diagonal (symmetric frustum / centered ortho volume, as Camera builds them).
void view_ray(vec2 frag_xy, out vec3 ro, out vec3 rd) {
    vec2 ndc = frag_xy / u_viewport * 2.0 - 1.0;
    vec2 q = vec2(ndc.x / u_proj[0][0], ndc.y / u_proj[1][1]);
    if (u_ortho) {
        ro = vec3(q, 0.0);
        rd = vec3(0.0, 0.0, -1.0);
    } else {
        ro = vec3(0.0);
        rd = normalize(vec3(q, -1.0));
    }
}

// Window depth in [0, 1] of an eye-space point (default depth range).
float eye_to_depth(vec3 p_eye) {
    vec4 c = u_proj * vec4(p_eye, 1.0);
    return clamp((c.z / c.w) * 0.5 + 0.5, 0.0, 1.0);
}

// Pixels per world unit at eye-space depth z (negative in front of the camera).
float pixels_per_unit(float z) {
    float s = u_proj[1][1] * u_viewport.y * 0.5;
    return u_ortho ? s : s / max(-z, 1e-6);
}

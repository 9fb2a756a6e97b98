// lighting.glsl — Phong lighting in eye space with a headlight; shared by every lit pass.
uniform bool u_lighting;
uniform vec3 u_light_dir;     // eye space, unit, pointing toward the light
uniform vec4 u_material;      // ambient, diffuse, specular, shininess

// base: albedo; n: unit normal facing the viewer; v: unit vector toward the viewer (eye space)
vec3 shade(vec3 base, vec3 n, vec3 v) {
    if (!u_lighting) return base;
    float ndl = max(dot(n, u_light_dir), 0.0);
    vec3 h = normalize(u_light_dir + v);
    float spec = ndl > 0.0 ? pow(max(dot(n, h), 0.0), u_material.w) : 0.0;
    return base * (u_material.x + u_material.y * ndl) + vec3(u_material.z * spec);
}

// Unit normal, or the direction toward the viewer when n has no length (degenerate vertices).
vec3 safe_normal(vec3 n, vec3 v) {
    float l = length(n);
    return l > 1e-20 ? n / l : v;
}

// diagram.frag — the region of every site under a metric (diagram pass): per fragment the site of least
// distance, looping over the sites in index order (strict <, so ties go to the lower index), colored by a
// hash of its index, darkened within u_edge_px pixels of where the best and second-best distances are
// equal, with a dot of u_site_px pixels at each site. With LABELS it writes the winning index into an
// integer target instead (render_diagram_labels: fragment (i, j) is grid point (i, j) of the box).
#include "common.glsl"
#include "clip.glsl"
// metric codes: the order of splatview.algorithms.triangulate.metric.METRICS
#define METRIC_EUCLIDEAN 0
#define METRIC_MANHATTAN 1
#define METRIC_ADDITIVE 2
#define METRIC_MULTIPLICATIVE 3
#define SITES_PER_ROW 1024
uniform sampler2D t_sites;  // texel k (row k / 1024): (x - origin.x, y - origin.y, additive w, multiplicative w)
uniform int u_n_sites;
uniform int u_metric;
uniform vec2 u_size;        // box size (as the vertex shader's)
uniform vec2 u_dims;        // LABELS: grid points (nx, ny) spanning u_size
uniform float u_edge_px;    // boundary half-width in pixels (0: none)
uniform float u_site_px;    // site dot radius in pixels (0: none)
in vec2 v_rel;
in vec3 v_world;
#ifdef LABELS
layout(location = 0) out int f_label;
#else
layout(location = 0) out vec4 f_color;
#endif

float site_distance(vec2 p, vec4 s) {
    vec2 d = p - s.xy;
    if (u_metric == METRIC_MANHATTAN) return abs(d.x) + abs(d.y);
    float e = sqrt(d.x * d.x + d.y * d.y);
    if (u_metric == METRIC_ADDITIVE) return e - s.z;
    if (u_metric == METRIC_MULTIPLICATIVE) return e / s.w;
    return e;
}

// The winning site at p (relative to the origin), the best and second-best distances and the Euclidean
// distance to the nearest site (for the dots).
int winner(vec2 p, out float best, out float second, out float nearest) {
    int label = 0;
    best = 3.4e38;
    second = 3.4e38;
    nearest = 3.4e38;
    for (int k = 0; k < u_n_sites; ++k) {
        vec4 s = texelFetch(t_sites, ivec2(k % SITES_PER_ROW, k / SITES_PER_ROW), 0);
        float d = site_distance(p, s);
        if (d < best) {
            second = best;
            best = d;
            label = k;
        } else if (d < second) {
            second = d;
        }
        nearest = min(nearest, length(p - s.xy));
    }
    return label;
}

vec3 label_color(int k) {
    uint h = uint(k) * 747796405u + 2891336453u;            // PCG hash: neighbouring indices differ
    h = ((h >> ((h >> 28u) + 4u)) ^ h) * 277803737u;
    h = (h >> 22u) ^ h;
    return 0.3 + 0.65 * vec3(float(h & 255u), float((h >> 8u) & 255u), float((h >> 16u) & 255u)) / 255.0;
}

void main() {
    float best, second, nearest;
#ifdef LABELS
    vec2 p = floor(gl_FragCoord.xy) * (u_size / (u_dims - 1.0));
    f_label = winner(p, best, second, nearest);
#else
    int label = winner(v_rel, best, second, nearest);
    vec3 c = label_color(label);
    float px = max(fwidth(v_rel.x), fwidth(v_rel.y));          // world units per pixel
    float gap = second - best;                                   // grows away from the boundary
    if (gap < u_edge_px * fwidth(gap)) c *= 0.35;               // so this is a line u_edge_px wide
    if (nearest < u_site_px * px) c = vec3(0.05);
    if (u_n_clip > 0 && is_clipped(v_world)) discard;           // after the derivatives
    f_color = vec4(c, 1.0);
#endif
}

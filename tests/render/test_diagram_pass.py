"""Diagram mode: the GPU labels of the diagram pass's fragment program (rendered into an integer target, one
fragment per grid point) equal the CPU's metric_labels for the four metrics except where the best two
distances are within float32 rounding; ties go to the lower index on the GPU too; a point layer drawn in
diagram mode shows one hashed color per visible region, darkened boundaries and dark site dots; the render
geometry refuses what the pass cannot draw."""
import numpy as np
import pytest

from splatview.algorithms.core.datasets import DatasetError, PointCloud, TriangleMesh
from splatview.algorithms.triangulate.metric import METRICS, metric_labels

BOUNDS = (-0.2, -0.1, 1.3, 1.05)
DIMS = (181, 143)


def _cpu_margin(sites, w, metric):
    """Gap between the best and second-best float64 distance at every grid point (written out here)."""
    x0, y0, x1, y1 = BOUNDS
    X, Y = np.meshgrid(x0 + np.arange(DIMS[0]) * (x1 - x0) / (DIMS[0] - 1),
                       y0 + np.arange(DIMS[1]) * (y1 - y0) / (DIMS[1] - 1), indexing="ij")
    dx, dy = X[..., None] - sites[:, 0], Y[..., None] - sites[:, 1]
    d = np.abs(dx) + np.abs(dy) if metric == "manhattan" else np.sqrt(dx * dx + dy * dy)
    if metric == "additive":
        d = d - w
    elif metric == "multiplicative":
        d = d / w
    d = np.sort(d, axis=-1)
    return d[..., 1] - d[..., 0]


@pytest.mark.parametrize("metric", METRICS)
def test_gpu_labels_equal_cpu_labels_away_from_float32_ties(renderer, metric):
    from splatview.app.gpu.diagram import render_diagram_labels
    rng = np.random.default_rng(10 + METRICS.index(metric))
    sites = rng.random((150, 2))
    w = rng.uniform(0.05, 0.25, 150) if metric == "additive" else rng.uniform(0.5, 2.0, 150)
    gpu = render_diagram_labels(sites, w, metric, BOUNDS, DIMS, renderer=renderer)
    cpu = metric_labels(sites, BOUNDS, DIMS, metric, w)
    assert gpu.shape == DIMS and gpu.dtype == np.int32
    clear = _cpu_margin(sites, w, metric) > 1e-5
    mismatch = gpu != cpu
    print(f"{metric}: mismatch {mismatch.mean():.2e} of all grid points, {clear.mean():.4f} clear of float32 ties")
    assert clear.mean() > 0.99
    assert not mismatch[clear].any()
    assert mismatch.mean() < 1e-3


def test_gpu_ties_go_to_the_lower_index(renderer):
    from splatview.app.gpu.diagram import render_diagram_labels
    # grid points at multiples of 0.5 (exact in float32); x = 1 is equidistant from both sites of each pair
    sites = np.array([[1.5, 1.0], [0.5, 1.0], [1.5, 0.25], [0.5, 0.25]])
    for metric in METRICS:
        lab = render_diagram_labels(sites, np.full(4, 0.5), metric, (0, 0, 2, 2), (5, 9), renderer=renderer)
        assert np.array_equal(lab, metric_labels(sites, (0, 0, 2, 2), (5, 9), metric, np.full(4, 0.5))), metric
        assert set(lab[2].tolist()) <= {0, 2} and (lab[2] == 0).any()


def test_diagram_layer_shows_one_color_per_region_boundaries_and_site_dots(renderer):
    from splatview.app.api import make_camera
    from splatview.app.render_geometry import diagram_sites
    from splatview.app.scene import Layer, RenderSettings
    rng = np.random.default_rng(3)
    xy = rng.random((12, 2))
    ly = Layer("sites", PointCloud(np.column_stack([xy, np.zeros(12)])), mode="diagram")
    size = (160, 160)
    cam = make_camera((0.0, 90.0, 3.0), [ly], size, ortho=True)
    img = renderer.render([ly], cam, RenderSettings(lighting=False, legend=False, background=(0, 0, 0)), size).rgb()
    flat = img.reshape(-1, 3).astype(int)
    colors, counts = np.unique(flat, axis=0, return_counts=True)
    region = colors[(counts > 40) & (colors.max(axis=1) > 0.3 * 255 - 1) & (colors.min(axis=1) >= 0.3 * 255 - 1)]
    d = diagram_sites(ly)
    assert len(region) == 12                             # every site's region, one hashed color each
    dots = (flat.max(axis=1) <= 14) & (flat.max(axis=1) > 0)
    assert dots.sum() >= 12                              # site dots (0.05 gray), not the black background
    dark = (flat.max(axis=1) > 14) & (flat.max(axis=1) < 0.35 * 255)
    assert dark.sum() > 100                              # darkened boundary pixels
    assert renderer.last_stats["splats"] == d.count


def test_diagram_geometry_refuses_what_the_pass_cannot_draw():
    from splatview.app.render_geometry import MAX_DIAGRAM_SITES, Mode, diagram_sites, geometry_key
    from splatview.app.scene import Layer, RenderSettings
    pts = np.random.default_rng(0).random((20, 3))
    with pytest.raises(DatasetError, match="4,096"):
        diagram_sites(Layer("big", PointCloud(np.random.default_rng(1).random((MAX_DIAGRAM_SITES + 1, 3)))))
    with pytest.raises(DatasetError, match="needs a weight"):
        diagram_sites(Layer("a", PointCloud(pts), diagram_metric="additive"))
    with pytest.raises(DatasetError, match="no point attribute"):
        diagram_sites(Layer("a", PointCloud(pts), diagram_metric="additive", diagram_weight="w"))
    w = np.linspace(-1, 1, 20)
    with pytest.raises(DatasetError, match="> 0"):
        diagram_sites(Layer("m", PointCloud(pts, point_data={"w": w}), diagram_metric="multiplicative",
                            diagram_weight="w"))
    ok = diagram_sites(Layer("a", PointCloud(pts, point_data={"w": w}), diagram_metric="additive", diagram_weight="w"))
    assert np.allclose(ok.texels()[0, :20, 2], w) and np.allclose(ok.sites + ok.origin, pts[:, :2], atol=1e-6)
    assert np.all(ok.texels()[0, :20, 3] == w.astype(np.float32))
    with pytest.raises(ValueError, match="diagram metric"):
        Layer("x", PointCloud(pts), diagram_metric="chebyshev")
    mesh = TriangleMesh(pts[:3], [[0, 1, 2]])
    assert Layer("m", mesh, mode="diagram").effective_mode(RenderSettings()) == "mesh"
    a = Layer("a", PointCloud(pts), mode="diagram")
    k1 = geometry_key(a, RenderSettings(), Mode.DIAGRAM)
    a.diagram_metric = "manhattan"
    assert geometry_key(a, RenderSettings(), Mode.DIAGRAM) != k1
    big = diagram_sites(Layer("t", PointCloud(np.random.default_rng(2).random((2500, 3)))))
    tex = big.texels()
    assert tex.shape == (3, 1024, 4) and np.allclose(tex.reshape(-1, 4)[:2500, :2], big.sites)

"""Diagrams under other metrics on a raster: labels equal a brute force written here for the four metrics
and both CPU paths, ties go to the lower index, the multiplicative boundary is the analytic Apollonius
circle, the additive one the hyperbola branch, grid point (i, j) lands at ImageData point (i, j), the
boundary polylines separate differently labelled pixels and have the length of the pixel edges between
them, and bad weights, dims, bounds and metrics raise."""
import numpy as np
import pytest

from splatview.algorithms.core.datasets import DatasetError, PointCloud
from splatview.algorithms.triangulate.metric import METRICS, label_boundaries, metric_diagram, metric_labels

BOUNDS = (-0.1, -0.2, 1.1, 1.05)


def _brute(sites, weights, bounds, dims, metric):
    """Grid point (i, j) at (x0 + i (x1 - x0) / (nx - 1), ...); strict < keeps the lower index on ties."""
    x0, y0, x1, y1 = bounds
    nx, ny = dims
    X, Y = np.meshgrid(x0 + np.arange(nx) * (x1 - x0) / (nx - 1), y0 + np.arange(ny) * (y1 - y0) / (ny - 1),
                       indexing="ij")
    best = np.full((nx, ny), np.inf)
    lab = np.zeros((nx, ny), np.int32)
    for k, (sx, sy) in enumerate(sites):
        if metric == "manhattan":
            d = np.abs(X - sx) + np.abs(Y - sy)
        else:
            d = np.sqrt((X - sx) ** 2 + (Y - sy) ** 2)
            if metric == "additive":
                d = d - weights[k]
            elif metric == "multiplicative":
                d = d / weights[k]
        better = d < best
        lab[better], best[better] = k, d[better]
    return lab


@pytest.mark.parametrize("metric", METRICS)
def test_labels_equal_brute_force(metric):
    rng = np.random.default_rng(METRICS.index(metric))
    for n in (1, 7, 60):
        sites = rng.random((n, 2))
        w = rng.uniform(0.02, 0.3, n) if metric != "additive" else rng.uniform(-0.1, 0.2, n)
        truth = _brute(sites, w, BOUNDS, (83, 61), metric)
        methods = ("auto", "brute", "loop") + (("tree",) if metric in ("euclidean", "manhattan") else ())
        for method in methods:
            got = metric_labels(sites, BOUNDS, (83, 61), metric, w, method=method)
            assert got.shape == (83, 61) and got.dtype == np.int32
            assert np.array_equal(got, truth), (metric, n, method, (got != truth).mean())


@pytest.mark.parametrize("metric", METRICS)
def test_ties_go_to_the_lower_index(metric):
    # grid points at 0, 0.5, ..., 2 (exact); sites mirrored about x = 1 with equal weights: the column x = 1
    # is tied and takes the lower index, whichever side that site is on
    sites = np.array([[0.5, 1.0], [1.5, 1.0], [0.5, 0.25], [1.5, 0.25]])
    w = np.full(4, 0.25)
    methods = ("brute", "loop", "tree") if metric in ("euclidean", "manhattan") else ("brute", "loop")
    for order in ([0, 1, 2, 3], [1, 0, 3, 2]):
        for method in methods:
            lab = metric_labels(sites[order], (0, 0, 2, 2), (5, 9), metric, w, method=method)
            assert np.array_equal(lab, _brute(sites[order], w, (0, 0, 2, 2), (5, 9), metric))
            mid = lab[2]                                           # x = 1
            assert set(mid.tolist()) <= {0, 2} and (mid == 0).sum() >= 2
    # more tied sites than the KD-tree's candidates: twelve sites at L1 distance 1 from the origin, shuffled
    # among far ones; the origin takes the lowest index among the twelve
    ring = np.array([[1, 0], [-1, 0], [0, 1], [0, -1], [0.5, 0.5], [-0.5, 0.5], [0.5, -0.5], [-0.5, -0.5],
                     [0.25, 0.75], [-0.25, 0.75], [0.25, -0.75], [-0.25, -0.75]])
    far = np.random.default_rng(1).uniform(3, 6, (40, 2))
    allsites = np.concatenate([far, ring])[np.random.default_rng(2).permutation(52)]
    is_ring = np.abs(allsites).sum(axis=1) == 1
    for method in ("tree", "brute", "loop"):
        lab = metric_labels(allsites, (-1, -1, 1, 1), (3, 3), "manhattan", method=method)
        assert lab[1, 1] == np.flatnonzero(is_ring).min()
    # Manhattan: sites on a diagonal tie on whole regions (|dx| + |dy| equal), which go to site 0
    lab = metric_labels([[2.0, 2.0], [0.0, 0.0]], (0, 0, 2, 2), (3, 3), "manhattan")
    assert lab[0, 2] == 0 and lab[2, 0] == 0 and lab[0, 0] == 1 and lab[2, 2] == 0


def test_multiplicative_boundary_is_the_apollonius_circle():
    s1, s2 = np.array([0.4, 0.45]), np.array([0.7, 0.6])
    w1, w2 = 0.5, 1.0                          # site 0 wins where |x - s1| / |x - s2| < k = w1 / w2
    k = w1 / w2
    c = (s1 - k * k * s2) / (1 - k * k)
    r = k * np.linalg.norm(s1 - s2) / (1 - k * k)
    dims = (201, 181)
    lab = metric_labels([s1, s2], (0, 0, 1, 1), dims, "multiplicative", [w1, w2])
    X, Y = np.meshgrid(np.linspace(0, 1, dims[0]), np.linspace(0, 1, dims[1]), indexing="ij")
    rho = np.hypot(X - c[0], Y - c[1])
    px = np.hypot(1 / (dims[0] - 1), 1 / (dims[1] - 1))
    assert np.all(rho[lab == 0] <= r + px)                  # labelled 0 only inside the circle (within a pixel)
    assert np.all(rho[lab == 1] >= r - px)
    assert (lab == 0).sum() == pytest.approx(np.pi * r * r * (dims[0] - 1) * (dims[1] - 1), rel=0.02)


def test_additive_boundary_is_a_hyperbola_branch():
    s1, s2 = np.array([0.3, 0.5]), np.array([0.7, 0.5])
    w = np.array([0.1, 0.0])                   # |x - s1| - |x - s2| = 0.1: the branch nearer s2
    lab = metric_labels([s1, s2], (0, 0, 1, 1), (301, 301), "additive", w)
    X, Y = np.meshgrid(np.linspace(0, 1, 301), np.linspace(0, 1, 301), indexing="ij")
    g = np.hypot(X - s1[0], Y - s1[1]) - np.hypot(X - s2[0], Y - s2[1]) - 0.1
    edge = np.zeros_like(lab, bool)
    edge[:-1] |= lab[:-1] != lab[1:]
    assert edge.sum() > 250                     # the boundary crosses the whole box
    assert np.abs(g[edge]).max() < 2 * 1.0 / 300    # it follows g = 0 within two pixels
    # on the line through the sites the vertex of the branch is at x = 0.55
    row = lab[:, 150]
    assert np.isclose(np.flatnonzero(row == 1)[0] / 300, 0.55, atol=1 / 300)


def test_image_point_i_j_holds_the_label_of_grid_point_i_j():
    rng = np.random.default_rng(3)
    sites = rng.random((25, 2))
    ds = PointCloud(np.column_stack([sites, np.full(25, 0.75)]), point_data={"w": rng.uniform(0.5, 2, 25)})
    for metric in METRICS:
        image, lines = metric_diagram(ds, metric=metric, weight=None if metric in ("euclidean", "manhattan")
                                      else "w", bounds=(0, 0, 1, 1), dims=(40, 30))
        assert image.dims == (40, 30, 1)
        site = np.asarray(image.point_data["site"]).reshape(-1, order="F")   # x fastest, as image.points
        pts = image.points.astype(np.float64)
        assert np.allclose(pts[:, 2], 0.75) and np.isclose(pts[:, 0].max(), 1) and np.isclose(pts[:, 1].max(), 1)
        w = np.asarray(ds.point_data["w"])
        d = np.sqrt(((pts[:, None, :2] - sites[None]) ** 2).sum(2)) if metric != "manhattan" \
            else np.abs(pts[:, None, :2] - sites[None]).sum(2)
        d = d - w if metric == "additive" else d / w if metric == "multiplicative" else d
        ok = np.sort(d, axis=1)
        clear = ok[:, 1] - ok[:, 0] > 1e-5          # float32 image points: skip near-ties
        assert np.array_equal(site[clear], np.argmin(d, axis=1)[clear])


def test_boundaries_separate_different_labels_and_have_the_pixel_edge_length():
    rng = np.random.default_rng(4)
    sites = rng.random((12, 2))
    bounds, dims = (0.0, 0.0, 1.0, 0.8), (50, 41)
    lab = metric_labels(sites, bounds, dims, "manhattan")
    pts, seg, sides = label_boundaries(lab, bounds)
    hx, hy = 1.0 / 49, 0.8 / 40
    # expected length: each differing neighbour pair contributes its dual edge (half at the border)
    vert = lab[1:] != lab[:-1]
    wv = np.full(dims[1], hy)
    wv[[0, -1]] = hy / 2
    horiz = lab[:, 1:] != lab[:, :-1]
    wh = np.full(dims[0], hx)
    wh[[0, -1]] = hx / 2
    expected = (vert * wv[None, :]).sum() + (horiz * wh[:, None]).sum()
    length = np.linalg.norm(pts[seg[:, 1]] - pts[seg[:, 0]], axis=1)
    assert np.isclose(length.sum(), expected)
    assert len(seg) < vert.sum() + horiz.sum()                  # straight runs were merged
    # a point just either side of each segment's midpoint falls in pixels with the segment's two labels
    mid = pts[seg].mean(axis=1)
    d = pts[seg[:, 1]] - pts[seg[:, 0]]
    nrm = np.column_stack([-d[:, 1], d[:, 0]]) / length[:, None]
    for sgn in (-1, 1):
        q = mid + sgn * 0.25 * min(hx, hy) * nrm
        i = np.clip(np.round((q[:, 0] - bounds[0]) / hx).astype(int), 0, dims[0] - 1)
        j = np.clip(np.round((q[:, 1] - bounds[1]) / hy).astype(int), 0, dims[1] - 1)
        assert np.all((lab[i, j] == sides[:, 0]) | (lab[i, j] == sides[:, 1]))
    assert np.all(sides[:, 0] != sides[:, 1])


def test_metric_diagram_boundary_grid_has_line_cells_at_the_sites_z():
    sites = np.array([[0.2, 0.2, 1.0], [0.8, 0.7, 1.0]])
    image, lines = metric_diagram(PointCloud(sites), bounds=(0, 0, 1, 1), dims=(11, 11))
    assert lines.n_cells >= 1 and np.all(lines.cell_types == 3) and np.allclose(lines.points[:, 2], 1.0)
    assert set(map(tuple, lines.cell_data["sites"].tolist())) <= {(0, 1), (1, 0)}


def test_bad_input_raises():
    s = np.random.default_rng(0).random((5, 2))
    with pytest.raises(DatasetError, match="> 0"):
        metric_labels(s, BOUNDS, (10, 10), "multiplicative", [1, 1, 0, 1, 1])
    with pytest.raises(DatasetError, match="> 0"):
        metric_labels(s, BOUNDS, (10, 10), "multiplicative", [1, 1, -2, 1, 1])
    with pytest.raises(DatasetError, match="needs weights"):
        metric_labels(s, BOUNDS, (10, 10), "additive")
    with pytest.raises(DatasetError, match="5 weights"):
        metric_labels(s, BOUNDS, (10, 10), "additive", [1, 2])
    with pytest.raises(DatasetError, match="finite"):
        metric_labels(s, BOUNDS, (10, 10), "additive", [1, 2, np.nan, 0, 0])
    for dims in ((1, 10), (10,), (10, 2.5), (10, 10, 10), "ab", (0, 5)):
        with pytest.raises(DatasetError, match="dims"):
            metric_labels(s, BOUNDS, dims)
    for bounds in ((0, 0, 0, 1), (0, 1, 1, 0), (0, 0, np.nan, 1), (0, 0, 1), "x"):
        with pytest.raises(DatasetError, match="bounds"):
            metric_labels(s, bounds, (10, 10))
    with pytest.raises(DatasetError, match="metric must be"):
        metric_labels(s, BOUNDS, (10, 10), "chebyshev")
    with pytest.raises(DatasetError, match="at least 1"):
        metric_labels(np.zeros((0, 2)), BOUNDS, (10, 10))
    with pytest.raises(DatasetError, match="non-finite"):
        metric_labels([[0, 0], [np.inf, 1]], BOUNDS, (10, 10))
    with pytest.raises(DatasetError, match="exceed"):
        metric_labels(s, BOUNDS, (100000, 100000))
    with pytest.raises(DatasetError, match="weight attribute"):
        metric_diagram(PointCloud(np.zeros((3, 3)) + np.arange(3)[:, None]), metric="additive")
    with pytest.raises(DatasetError, match="no point attribute"):
        metric_diagram(PointCloud(np.zeros((3, 3)) + np.arange(3)[:, None]), metric="additive", weight="w")

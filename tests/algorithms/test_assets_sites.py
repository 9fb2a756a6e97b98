"""Procedural sites: uniform sites fill their box evenly, centre-dense sites follow the documented radial law,
the polygon with holes is a valid planar straight-line graph, Franke's function has its known value."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from splatview.algorithms.core.datasets import DatasetError, PointCloud
from splatview.assets.sites import (
    centre_dense_sites,
    franke,
    polygon_with_holes,
    polygon_with_holes_pslg,
    sites_cloud,
    uniform_sites,
)

P_MIN = 1e-4


def _chi2_ok(counts, frac):
    counts = np.asarray(counts, float)
    exp = np.asarray(frac, float) * counts.sum()
    return ((counts - exp) ** 2 / exp).sum() < stats.chi2.ppf(1 - P_MIN, len(counts) - 1)


def test_uniform_sites_fill_their_box_evenly_and_repeat_with_the_seed():
    p = uniform_sites(40_000, seed=3, bounds=(-2.0, 1.0, 2.0, 3.0))
    assert p.shape == (40_000, 2)
    assert p[:, 0].min() >= -2 and p[:, 0].max() <= 2 and p[:, 1].min() >= 1 and p[:, 1].max() <= 3
    h = np.histogram2d(p[:, 0], p[:, 1], bins=5, range=[[-2, 2], [1, 3]])[0]
    assert _chi2_ok(h.ravel(), np.full(25, 1 / 25))
    assert np.array_equal(p, uniform_sites(40_000, seed=3, bounds=(-2.0, 1.0, 2.0, 3.0)))
    assert not np.array_equal(p, uniform_sites(40_000, seed=4, bounds=(-2.0, 1.0, 2.0, 3.0)))


@pytest.mark.parametrize("bounds", [(0, 0, 0, 1), (1, 0, 0, 1), (0, 0, np.nan, 1), (0, 0, 1)])
def test_uniform_sites_refuse_bad_bounds(bounds):
    with pytest.raises(DatasetError, match="bounds"):
        uniform_sites(10, bounds=bounds)


@pytest.mark.parametrize("n", [0, -5, 2.5])
def test_site_counts_must_be_positive_integers(n):
    with pytest.raises(DatasetError):
        centre_dense_sites(n)


def test_centre_dense_sites_follow_the_square_law_of_their_radius():
    p = centre_dense_sites(60_000, seed=1)
    assert p.shape == (60_000, 2) and p.min() >= 0 and p.max() <= 1
    r = np.linalg.norm(p - 0.5, axis=1)
    inner = r[r < 0.5]                         # the disc inside the square: no rejection there
    # r = R u^2 -> P(r < rho | r < 0.5) = sqrt(rho / 0.5)
    edges = np.linspace(0, 0.5, 11)
    frac = np.diff(np.sqrt(edges / 0.5))
    assert _chi2_ok(np.histogram(inner, bins=edges)[0], frac)
    # density increases toward the centre: points per area in r < 0.1 vs in 0.3 <= r < 0.5
    d_in = (r < 0.1).sum() / (np.pi * 0.1 ** 2)
    d_out = ((r >= 0.3) & (r < 0.5)).sum() / (np.pi * (0.5 ** 2 - 0.3 ** 2))
    assert d_in > 10 * d_out
    assert (r > 0.6).any()                     # the corners are reached


def test_centre_dense_600_is_reproducible_and_distinct():
    a, b = centre_dense_sites(600, seed=0), centre_dense_sites(600, seed=0)
    assert np.array_equal(a, b) and len(np.unique(a, axis=0)) == 600


def _cross(o, a, b):
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (b[..., 0] - o[..., 0])


def _inside(poly, q):
    """Even-odd point in polygon."""
    x, y = q
    c = False
    for i in range(len(poly)):
        (x0, y0), (x1, y1) = poly[i], poly[(i + 1) % len(poly)]
        if (y0 > y) != (y1 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
            c = not c
    return c


def test_polygon_with_holes_is_a_valid_planar_straight_line_graph():
    v, s, h = polygon_with_holes()
    assert v.shape == (16, 2) and s.shape == (15, 2) and h.shape == (2, 2)
    outline, square, tri = v[0:7], v[7:11], v[11:14]
    area = 0.5 * np.sum(outline[:, 0] * np.roll(outline[:, 1], -1) - outline[:, 1] * np.roll(outline[:, 0], -1))
    assert area > 0                            # counter-clockwise
    turns = _cross(outline, np.roll(outline, -1, axis=0), np.roll(outline, -2, axis=0))
    assert (turns < 0).any() and (turns > 0).any()    # concave: a reflex corner
    assert _inside(square, h[0]) and _inside(tri, h[1])
    assert all(_inside(outline, q) for q in h)
    for q in v[7:]:                            # holes and the constraint segment lie inside the outline
        assert _inside(outline, q)
    for q in v[14:]:
        assert not _inside(square, q) and not _inside(tri, q)
    # no two segments cross or touch except at a shared endpoint
    a, b = v[s[:, 0]], v[s[:, 1]]
    for i in range(len(s)):
        for j in range(i + 1, len(s)):
            if set(s[i]) & set(s[j]):
                continue
            d1, d2 = _cross(a[i], b[i], a[j]), _cross(a[i], b[i], b[j])
            d3, d4 = _cross(a[j], b[j], a[i]), _cross(a[j], b[j], b[i])
            if d1 == d2 == d3 == d4 == 0:        # collinear: their extents along the line must be disjoint
                t = b[i] - a[i]
                lo_i, hi_i = sorted([0.0, float(t @ t)])
                lo_j, hi_j = sorted([float((a[j] - a[i]) @ t), float((b[j] - a[i]) @ t)])
                assert hi_j < lo_i or lo_j > hi_i, (i, j)
                continue
            assert not (d1 * d2 <= 0 and d3 * d4 <= 0), (i, j)
    assert sorted(np.bincount(s.ravel()).tolist()) == [1, 1] + [2] * 14   # rings, plus the open segment


def test_polygon_with_holes_pslg_holds_the_same_arrays():
    v, s, h = polygon_with_holes()
    g = polygon_with_holes_pslg()
    assert np.array_equal(g.vertices, v) and np.array_equal(g.segments, s) and np.array_equal(g.holes, h)
    assert g.regions.shape == (0, 4)


def test_franke_has_its_known_value_near_its_peak():
    # 0.75 + 0.75 exp(-9/49 - 0.3) + 0.5 exp(-6.5) - 0.2 exp(-29) at (2/9, 2/9)
    assert franke([[2 / 9, 2 / 9]])[0] == pytest.approx(1.21313, abs=1e-4)
    assert franke(np.zeros((0, 2))).shape == (0,)


def test_sites_cloud_lies_in_its_plane_with_franke_and_positive_weights():
    p = uniform_sites(100, seed=2)
    pc = sites_cloud(p, seed=5, z=1.5)
    assert isinstance(pc, PointCloud) and np.allclose(pc.points[:, 2], 1.5)
    assert np.allclose(pc.point_data["franke"], franke(p), atol=1e-6)
    w = pc.point_data["weight"]
    assert w.min() >= 0.5 and w.max() < 1.5
    with pytest.raises(DatasetError, match="sites_cloud"):
        sites_cloud(np.zeros((3, 3)))

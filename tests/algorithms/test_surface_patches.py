"""Segmentation of noisy, intersecting surfaces into patches (surface_patches): outliers flagged against the
truth mask, one surface per true plane continuing through the intersection line, mesh vertices near the
true planes; the crossing-planes asset itself."""
from __future__ import annotations

import numpy as np
import pytest

from splatview.algorithms.core.datasets import DatasetError
from splatview.assets.surfaces import crossing_planes_cloud


def _plane_normals(angle_deg):
    a = np.radians(angle_deg)
    return np.array([[0.0, 0.0, 1.0], [-np.sin(a), 0.0, np.cos(a)]])


# ----------------------------------------------------------------------------- the asset


def test_crossing_planes_clean_points_lie_on_their_planes_inside_the_squares():
    angle = 50.0
    pc = crossing_planes_cloud(20_000, seed=3, angle=angle, size=3.0)
    p = pc.points.astype(np.float64)
    lab = pc.point_data["plane"]
    nt = _plane_normals(angle)
    assert set(np.unique(lab)) == {0, 1}
    assert not pc.point_data["is_outlier"].any()
    for k in (0, 1):
        q = p[lab == k]
        assert np.abs(q @ nt[k]).max() < 1e-5
        assert np.abs(pc.normals[lab == k] - nt[k]).max() < 1e-6
        assert np.abs(q[:, 1]).max() <= 1.5 + 1e-6
        u = np.array([1.0, 0, 0]) if k == 0 else np.array([np.cos(np.radians(angle)), 0, np.sin(np.radians(angle))])
        assert np.abs(q @ u).max() <= 1.5 + 1e-6 and (q @ u).min() < -1.45 and (q @ u).max() > 1.45
    # equal areas: a fair coin per point (binomial std of the count is sqrt(n)/2 = 71)
    assert abs(int((lab == 0).sum()) - 10_000) < 400


def test_crossing_planes_noise_is_a_fraction_of_the_side_and_outliers_are_marked():
    pc = crossing_planes_cloud(40_000, seed=1, noise=0.02, outliers=0.05, size=2.0)
    lab, out = pc.point_data["plane"], pc.point_data["is_outlier"].astype(bool)
    assert out.sum() == 2000 and (lab[out] == -1).all() and (lab[~out] >= 0).all()
    p = pc.points.astype(np.float64)
    nt = _plane_normals(60.0)
    for k in (0, 1):
        d = p[lab == k] @ nt[k]
        assert abs(d.std() / 2.0 - 0.02) < 0.001 and abs(d.mean()) < 0.002
    # outliers fill the bounding box (enlarged by 10 % of its diagonal)
    q = p[out]
    assert q[:, 0].min() < -1.0 and q[:, 0].max() > 1.0 and np.abs(q).max() < 1.0 + 0.1 * np.sqrt(4 + 4 + 3) + 1e-6


@pytest.mark.parametrize("kwargs", [{"angle": 0.0}, {"angle": 95.0}, {"angle": float("nan")}, {"noise": -0.1},
                                    {"outliers": 1.0}, {"size": 0.0}, {"n": 0}])
def test_crossing_planes_rejects_bad_arguments(kwargs):
    args = {"n": 100} | kwargs
    with pytest.raises(DatasetError):
        crossing_planes_cloud(**args)

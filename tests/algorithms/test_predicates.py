"""Adaptive exact predicates and expansion arithmetic against exact rational arithmetic (Fraction)."""
from __future__ import annotations

from fractions import Fraction as F

import numpy as np
import pytest

from splatview.algorithms.triangulate import _predicates as P


def _sign(v) -> int:
    return int(v > 0) - int(v < 0)


def orient_ref(a, b, c) -> F:
    ax, ay, bx, by, cx, cy = map(F, (*a, *b, *c))
    return (ax - cx) * (by - cy) - (ay - cy) * (bx - cx)


def incircle_ref(a, b, c, d) -> F:
    ax, ay, bx, by, cx, cy, dx, dy = map(F, (*a, *b, *c, *d))
    adx, ady, bdx, bdy, cdx, cdy = ax - dx, ay - dy, bx - dx, by - dy, cx - dx, cy - dy
    return ((adx * adx + ady * ady) * (bdx * cdy - cdx * bdy) + (bdx * bdx + bdy * bdy) * (cdx * ady - adx * cdy)
            + (cdx * cdx + cdy * cdy) * (adx * bdy - bdx * ady))


def _check_orient(pts: np.ndarray) -> int:
    """Assert orient2d and orient2d_exact agree in sign with the rational determinant on each row
    (a, b, c); returns how many rows are exactly collinear."""
    zeros = 0
    for a, b, c in pts:
        want = _sign(orient_ref(a, b, c))
        zeros += want == 0
        assert _sign(P.orient2d(*a, *b, *c)) == want, (a, b, c)
        assert _sign(P.orient2d_exact(*a, *b, *c)) == want, (a, b, c)
    return zeros


def _check_incircle(pts: np.ndarray) -> int:
    zeros = 0
    for a, b, c, d in pts:
        want = _sign(incircle_ref(a, b, c, d))
        zeros += want == 0
        assert _sign(P.incircle(*a, *b, *c, *d)) == want, (a, b, c, d)
        assert _sign(P.incircle_exact(*a, *b, *c, *d)) == want, (a, b, c, d)
    return zeros


def _naive_orient(a, b, c) -> float:
    return (a[0] - c[0]) * (b[1] - c[1]) - (a[1] - c[1]) * (b[0] - c[0])


# ----------------------------------------------------------------------------- primitives


def test_two_sum_two_diff_two_product_are_error_free():
    rng = np.random.default_rng(0)
    vals = rng.standard_normal(600) * 10.0 ** rng.integers(-20, 20, 600)
    for a, b in vals.reshape(-1, 2):
        x, y = P.two_sum(a, b)
        assert F(x) + F(y) == F(a) + F(b) and x == a + b
        x, y = P.fast_two_sum(max(a, b, key=abs), min(a, b, key=abs))
        assert F(x) + F(y) == F(a) + F(b)
        x, y = P.two_diff(a, b)
        assert F(x) + F(y) == F(a) - F(b) and x == a - b
        x, y = P.two_product(a, b)
        assert F(x) + F(y) == F(a) * F(b) and x == a * b
        hi, lo = P.split(a)
        assert F(hi) + F(lo) == F(a)
        x0, x1, x2, x3 = P.two_two_diff(a, b * 1e-17, b, a * 1e-18)
        assert F(x0) + F(x1) + F(x2) + F(x3) == F(a) + F(b * 1e-17) - F(b) - F(a * 1e-18)


def _expansion(rng, n: int) -> np.ndarray:
    """A non-overlapping expansion: the error-free sum of n random doubles of wildly different scales."""
    e = np.empty(2 * n + 2)
    m = 1
    e[0] = rng.standard_normal()
    for v in rng.standard_normal(n) * 10.0 ** rng.integers(-30, 30, n):
        h = np.empty(m + 1)
        m = P.expansion_sum(e, m, np.array([v]), 1, h)
        e[:m] = h[:m]
    return e[:m].copy()


def _is_nonoverlapping(e: np.ndarray) -> bool:
    """Components increase strictly in magnitude and none is zero (unless the expansion is [0])."""
    if len(e) == 1:
        return True
    a = np.abs(e)
    return bool((a > 0).all() and (a[1:] > a[:-1]).all())


def test_expansion_sum_and_scale_are_exact_and_nonoverlapping():
    rng = np.random.default_rng(1)
    for _ in range(100):
        e, f = _expansion(rng, int(rng.integers(1, 8))), _expansion(rng, int(rng.integers(1, 8)))
        h = np.empty(len(e) + len(f))
        n = P.expansion_sum(e, len(e), f, len(f), h)
        assert sum(map(F, h[:n])) == sum(map(F, e)) + sum(map(F, f))
        assert _is_nonoverlapping(h[:n])
        b = float(rng.standard_normal() * 10.0 ** rng.integers(-10, 10))
        g = np.empty(2 * len(e))
        m = P.scale_expansion(e, len(e), b, g)
        assert sum(map(F, g[:m])) == sum(map(F, e)) * F(b)
        assert _is_nonoverlapping(g[:m])
        assert P.expansion_sign(g, m) == _sign(sum(map(F, g[:m])))
        assert abs(P.expansion_estimate(g, m) - float(sum(map(F, g[:m])))) <= 1e-15 * abs(g[m - 1])
        P.negate_expansion(g, m)
        assert sum(map(F, g[:m])) == -sum(map(F, e)) * F(b)


def test_expansion_sum_of_opposites_is_a_single_zero():
    e = np.array([1e-20, 3.0])
    f = -e
    h = np.empty(4)
    n = P.expansion_sum(e, 2, f, 2, h)
    assert n == 1 and h[0] == 0.0 and P.expansion_sign(h, n) == 0.0


# ----------------------------------------------------------------------------- orient2d


def test_orient2d_random_points():
    rng = np.random.default_rng(2)
    _check_orient(rng.random((500, 3, 2)) * 2 - 1)
    _check_orient(rng.standard_normal((300, 3, 2)) * 10.0 ** rng.integers(-8, 8, (300, 1, 1)))


def test_orient2d_points_on_a_line_perturbed_by_one_ulp():
    rng = np.random.default_rng(3)
    rows = []
    for _ in range(400):
        a, b = rng.random(2) * 10 - 5, rng.random(2) * 10 - 5
        c = a + (b - a) * rng.random()
        d = np.nextafter(c, c + rng.choice([-1.0, 1.0], 2))
        rows += [(a, b, c), (a, b, d)]
    pts = np.array(rows)
    _check_orient(pts)
    # the data is adversarial: plain floating point gets some of these signs wrong
    wrong = sum(_sign(_naive_orient(a, b, c)) != _sign(orient_ref(a, b, c)) for a, b, c in pts)
    assert wrong > 0


def test_orient2d_shewchuk_ulp_grid_near_a_line():
    """The classic picture: c on a 64 x 64 grid of ulps around (0.5, 0.5) against the line (12,12)-(24,24)."""
    base = 0.5
    ulp = np.spacing(base)
    rows = [((base + i * ulp, base + j * ulp), (12.0, 12.0), (24.0, 24.0)) for i in range(64) for j in range(64)]
    pts = np.array(rows)
    zeros = _check_orient(pts)
    assert zeros == 64                      # exactly the diagonal i == j is collinear
    wrong = sum(_sign(_naive_orient(a, b, c)) != _sign(orient_ref(a, b, c)) for a, b, c in pts)
    assert wrong > 100


def test_orient2d_tiny_separations_and_large_offsets():
    rng = np.random.default_rng(4)
    # coordinates 1e-12 apart around an arbitrary point
    base = rng.random((300, 1, 2))
    _check_orient(base + rng.integers(-3, 4, (300, 3, 2)) * 1e-12)
    # 1e8 plus small offsets (only a few bits of the offsets survive)
    zeros = _check_orient(1e8 + rng.integers(-2, 3, (300, 3, 2)) * rng.choice([1e-8, 0.25, 3e-9], (300, 1, 1)))
    assert zeros > 0
    # exactly collinear integer points far from the origin
    t = rng.integers(-1000, 1000, (200, 3, 1)).astype(float)
    pts = np.array([1e9, -3e9]) + t * np.array([7.0, 3.0])
    assert _check_orient(pts) == 200


# ----------------------------------------------------------------------------- incircle


def test_incircle_random_points():
    rng = np.random.default_rng(5)
    _check_incircle(rng.random((500, 4, 2)) * 2 - 1)
    _check_incircle(rng.standard_normal((200, 4, 2)) * 10.0 ** rng.integers(-8, 8, (200, 1, 1)) + [[1e-3, 7.0]])


def test_incircle_cocircular_lattice_points_are_exactly_zero():
    # integer points on the circle x^2 + y^2 = 25 and 65^2, also shifted far from the origin
    circ5 = [(5, 0), (4, 3), (3, 4), (0, 5), (-3, 4), (-4, 3), (-5, 0), (-4, -3), (-3, -4), (0, -5), (3, -4),
             (4, -3)]
    circ65 = [(65, 0), (63, 16), (60, 25), (56, 33), (52, 39), (39, 52), (33, 56), (25, 60), (16, 63), (0, 65)]
    rng = np.random.default_rng(6)
    for circ, shift in ((circ5, 0.0), (circ5, 1e8), (circ65, 0.0), (circ65, 123456.0), (circ65, 0.5)):
        c = np.array(circ, float) + shift
        rows = []
        for _ in range(60):
            i = rng.choice(len(c), 4, replace=False)
            a, b, cc, d = c[i]
            if _sign(orient_ref(a, b, cc)) < 0:
                a, b = b, a
            rows.append((a, b, cc, d))
        assert _check_incircle(np.array(rows)) == 60


def test_incircle_integer_grid_squares_and_perturbed_cocircular_points():
    rng = np.random.default_rng(7)
    # the four corners of lattice squares (cocircular) and a corner moved by one ulp
    rows = []
    for _ in range(200):
        x, y = rng.integers(-300, 300, 2).astype(float)
        s = float(rng.integers(1, 4))
        a, b, c, d = (x, y), (x + s, y), (x + s, y + s), (x, y + s)
        rows.append((a, b, c, d))
        dd = np.nextafter(np.array(d), np.array(d) + rng.choice([-1.0, 1.0], 2) * 1e300)
        rows.append((a, b, c, dd))
    pts = np.array(rows)
    assert _check_incircle(pts) >= 200
    # points on the unit circle (not exactly cocircular in floating point)
    th = rng.random((400, 4)) * 2 * np.pi
    pts = np.stack([np.cos(th), np.sin(th)], axis=-1)
    for r in pts:
        if _sign(orient_ref(*r[:3])) < 0:
            r[[0, 1]] = r[[1, 0]]
    _check_incircle(pts)


def test_incircle_tiny_separations_and_large_offsets():
    rng = np.random.default_rng(8)
    base = rng.random((300, 1, 2))
    _check_incircle(base + rng.integers(-3, 4, (300, 4, 2)) * 1e-12)
    _check_incircle(1e8 + rng.integers(-2, 3, (300, 4, 2)) * rng.choice([1e-8, 0.25, 3e-9], (300, 1, 1)))
    _check_incircle(np.array([1e8, -1e8]) + rng.random((300, 4, 2)) * 1e-6)


@pytest.mark.parametrize("func", [P.orient2d, P.incircle])
def test_predicates_agree_under_point_permutation(func):
    """orient2d flips sign under a swap of two points; incircle flips under a swap of two of a, b, c."""
    rng = np.random.default_rng(9)
    pts = 1e8 + rng.integers(-2, 3, (300, 4, 2)) * 1e-8
    for p in pts:
        if func is P.orient2d:
            a, b, c = p[:3]
            assert _sign(func(*a, *b, *c)) == -_sign(func(*b, *a, *c)) == _sign(func(*b, *c, *a))
        else:
            a, b, c, d = p
            assert _sign(func(*a, *b, *c, *d)) == -_sign(func(*b, *a, *c, *d)) == _sign(func(*b, *c, *a, *d))

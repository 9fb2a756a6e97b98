"""The registry of reconstruction methods (reconstruct.methods): its parameters are the wrappers' keyword
arguments with the wrappers' own defaults, data-derived defaults are valid values that scale with the data,
run_method fills in what is not given and estimates missing normals once, and unknown names or bad values
raise one DatasetError naming the choices."""
from __future__ import annotations

import inspect
import math

import numpy as np
import pytest

from splatview.algorithms.core.datasets import DatasetError, ImageData, PointCloud, TriangleMesh
from splatview.algorithms.core.progress import Cancelled, CancelToken
from splatview.algorithms.reconstruct.methods import (
    METHODS,
    check_params,
    default_source,
    input_cloud,
    method_defaults,
    run_method,
    summarize,
)
from splatview.assets.surfaces import sphere_cloud, sphere_mesh

NAMES = ("hoppe", "rbf", "local-delaunay", "patches", "alpha", "ball-pivot", "poisson")


def test_every_method_of_the_cli_is_registered_in_order():
    assert tuple(METHODS) == NAMES


@pytest.mark.parametrize("name", NAMES)
def test_parameters_are_the_wrappers_keywords_with_their_defaults(name):
    spec = METHODS[name]
    sig = inspect.signature(spec.wrapper).parameters
    for p in spec.params:
        assert p.name in sig, f"{spec.wrapper.__name__} takes no {p.name!r}"
        if p.fixed is not None:
            assert sig[p.name].default == p.fixed, (name, p.name)
        elif not p.optional:
            assert sig[p.name].default is None, (name, p.name)      # None: the wrapper derives it too


@pytest.mark.parametrize("name", NAMES)
def test_derived_defaults_are_valid_and_scale_with_the_cloud(name):
    small, big = sphere_cloud(2000, seed=1), sphere_cloud(2000, radius=10.0, seed=1)
    d1, d10 = method_defaults(small, name), method_defaults(big, name)
    spec = METHODS[name]
    assert list(d1) == [p.name for p in spec.params]
    for p in spec.params:
        v = d1[p.name]
        assert v is not None or p.optional
        if v is not None:
            assert p.check(v, name) == v                         # a default passes its own check
        if default_source(spec, p.name, v) == "data" and p.kind == "float":
            assert d10[p.name] == pytest.approx(10 * v, rel=0.05)    # lengths follow the spacing
        if p.kind == "floats" and v is not None:
            assert np.allclose(d10[p.name], 10 * np.asarray(v), rtol=0.05)
    assert method_defaults(small, name) == d1


def test_run_method_uses_the_given_values_and_derives_the_rest():
    c = sphere_cloud(1500, seed=2)
    ((label, hull),) = run_method(c, "alpha", {"alpha": math.inf})
    assert label == "alpha inf" and isinstance(hull, TriangleMesh)
    from scipy.spatial import ConvexHull
    assert hull.n_faces == len(ConvexHull(c.points.astype(np.float64)).simplices)
    ((label, mesh),) = run_method(c, "poisson", {"depth": 5, "trim": None})
    assert label == "poisson depth 5" and mesh.n_faces > 100


def test_missing_normals_are_estimated_once_and_outward():
    c = sphere_cloud(3000, seed=3)
    seen = []
    ((_, mesh),) = run_method(PointCloud(c.points), "poisson", {"depth": 5},
                              progress=lambda f, m: seen.append((f, m)))
    p = mesh.points.astype(np.float64)[mesh.faces]
    vol = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6
    assert vol == pytest.approx(4 / 3 * np.pi, rel=0.1)           # outward: positive enclosed volume
    fr = [f for f, _ in seen]
    assert fr == sorted(fr) and fr[-1] <= 1.0 + 1e-12             # one monotone progress over both steps


def test_a_mesh_gives_its_vertices():
    m = sphere_mesh(2)
    assert input_cloud(m).n_points == m.n_points
    ((_, hull),) = run_method(m, "alpha", {"alpha": math.inf})
    assert hull.n_faces == 2 * m.n_points - 4


@pytest.mark.parametrize("name, params, words", [
    ("nope", None, ["nope", "hoppe", "poisson"]),
    ("alpha", {"beta": 1.0}, ["beta", "alpha"]),
    ("alpha", {"alpha": -1}, ["alpha", "> 0"]),
    ("alpha", {"alpha": float("nan")}, ["alpha", "finite"]),
    ("poisson", {"depth": 2.5}, ["depth", "integer"]),
    ("poisson", {"depth": 40}, ["depth", "40"]),
    ("poisson", {"screening": -1}, ["screening", ">= 0"]),
    ("ball-pivot", {"radii": (0.2, 0.1)}, ["radii", "increase"]),
    ("ball-pivot", {"radii": "0.1,x"}, ["radii", "numbers"]),
    ("ball-pivot", {"radii": ()}, ["radii", "at least one"]),
    ("hoppe", {"cell": "0.1"}, ["cell", "number"]),
])
def test_bad_names_and_values_raise_one_dataset_error(name, params, words):
    with pytest.raises(DatasetError) as e:
        run_method(sphere_cloud(200, seed=0), name, params)
    for w in words:
        assert w in str(e.value), str(e.value)
    assert "\n" not in str(e.value)


def test_check_params_converts_strings_of_radii_and_drops_nones():
    assert check_params("ball-pivot", {"radii": "0.1, 0.2", "k": None}) == {"radii": (0.1, 0.2)}
    with pytest.raises(DatasetError, match="ImageData"):
        method_defaults(ImageData((2, 2, 2)), "alpha")


def test_cancel_stops_a_run():
    tok = CancelToken()
    tok.cancel()
    with pytest.raises(Cancelled):
        run_method(sphere_cloud(2000, seed=0), "poisson", {"depth": 6}, cancel=tok)


def test_summarize_names_counts_topology_and_distance():
    m = sphere_mesh(3)
    words = summarize(m, sphere_cloud(5000, seed=0))
    text = ", ".join(words)
    assert f"{m.n_faces:,} triangles" in text and "0 boundary edges" in text and "watertight" in text
    assert "genus 0" in text and "of the diagonal" in text
    assert summarize(TriangleMesh(np.zeros((3, 3)), np.zeros((0, 3), int))) == ["no triangles"]

"""The mesh operations registry (what the CLI and the Mesh processing panel run): parameters are the wrappers'
keywords with their defaults, data-derived defaults measured here (the diagonal, the mean edge length),
the clusterings' face-target search, the three simplification aims and their conflicts, before/after summaries
against counts and distances computed here, transforms by name, bad names and values as one DatasetError, and
cancel."""
from __future__ import annotations

import inspect

import numpy as np
import pytest

from splatview.algorithms.core.datasets import DatasetError, PointCloud, TriangleMesh
from splatview.algorithms.core.progress import Cancelled, CancelToken
from splatview.algorithms.mesh import operations as ops
from splatview.assets.surfaces import box_mesh, sphere_mesh, torus_mesh

SPECS = [(f"smooth:{n}" if d is ops.SMOOTH_METHODS else n, s) for d in (ops.SIMPLIFY_METHODS, ops.SMOOTH_METHODS,
                                                                       ops.OPERATIONS) for n, s in d.items()]


def _diag(m) -> float:
    p = np.asarray(m.points, np.float64)
    return float(np.linalg.norm(p.max(0) - p.min(0)))


def test_the_cli_methods_are_registered():
    assert tuple(ops.SIMPLIFY_METHODS) == ("decimate", "cluster", "floating", "qem", "envelope", "progressive")
    assert tuple(ops.SMOOTH_METHODS) == ("laplacian", "cotan", "taubin", "curvature")
    assert {"curvature", "subdivide", "adaptive"} <= set(ops.OPERATIONS)


WRAPPED = [(n, s) for n, s in SPECS if s.wrapper is not None]     # progressive: the runner maps its parameters


@pytest.mark.parametrize("name, spec", WRAPPED, ids=[n for n, _ in WRAPPED])
def test_parameters_are_the_wrappers_keywords_with_their_defaults(name, spec):
    sig = inspect.signature(spec.wrapper).parameters
    for p in spec.params:
        assert p.name in sig, f"{spec.wrapper.__name__} takes no {p.name!r}"
        if p.fixed is not None:
            assert sig[p.name].default == p.fixed, (name, p.name)


def test_derived_defaults_come_from_the_mesh():
    m = torus_mesh(nu=48, nv=24)
    d = _diag(m)
    values, sources = ops.operation_defaults("cluster", m)
    assert values["cell"] == pytest.approx(d / 64) and sources["cell"] == "data"
    values, sources = ops.operation_defaults("envelope", m)
    assert values["epsilon"] == pytest.approx(0.005 * d) and sources["epsilon"] == "data"
    values, sources = ops.operation_defaults("smooth:taubin", m, {"k": 0.3})
    assert values == {"iterations": 10, "k": 0.3, "boundary": "fixed"}
    assert sources == {"k": "given", "iterations": "default", "boundary": "default"}
    if "remesh" in ops.OPERATIONS:
        f = np.asarray(m.faces)
        e = np.unique(np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1), axis=0)
        p = m.points.astype(np.float64)
        mean = np.linalg.norm(p[e[:, 0]] - p[e[:, 1]], axis=1).mean()
        assert ops.operation_defaults("remesh", m)[0]["edge_length"] == pytest.approx(mean)


@pytest.mark.parametrize("method", ["cluster", "floating"])
@pytest.mark.parametrize("fraction", [0.5, 0.2, 0.05])
def test_clusterings_search_the_scale_that_meets_a_face_target(method, fraction):
    m = sphere_mesh(4)                                       # 5120 faces
    res = ops.run_simplify(method, m, target=fraction)
    want = fraction * m.n_faces
    # the counts step with the scale (on this uniform sphere floating cells jump 2816 -> 1976 faces around a
    # half): the target is met as closely as one scale allows
    tol = 0.05 if method == "cluster" else 0.12
    assert abs(res.mesh.n_faces - want) <= tol * want, res.mesh.n_faces
    key = "cell" if method == "cluster" else "radius"
    assert res.sources == {key: "target"} and res.used[key] > 0
    again = ops.run_simplify(method, m, epsilon=res.used[key])     # the same scale given: the same result
    assert again.mesh.n_faces == res.mesh.n_faces and again.sources[key] == "given"


@pytest.mark.parametrize("method", ["decimate", "qem", "envelope", "progressive"])
def test_face_counts_and_fractions_reach_the_subset_methods(method):
    m = torus_mesh(nu=40, nv=20)                             # 1600 faces
    res = ops.run_simplify(method, m, faces=800) if method != "envelope" else \
        ops.run_simplify(method, m, epsilon=0.05 * _diag(m), faces=800)
    assert abs(res.mesh.n_faces - 800) <= 8 or (method == "envelope" and res.mesh.n_faces >= 800)
    if method == "progressive":
        pm = res.progressive
        assert pm.n_faces_max == m.n_faces and pm.n_faces_min < 800
    res = ops.run_simplify(method, m, target=0.25) if method != "envelope" else None
    if res is not None:
        assert abs(res.mesh.n_faces - 400) <= 4


@pytest.mark.parametrize("kwargs, words", [
    ({"target": 0.5, "faces": 10}, ["target", "face count", "not"]),
    ({"target": 0.5, "epsilon": 0.1}, ["epsilon", "not"]),
    ({"target": 0.0}, ["target"]),
    ({"target": 1.5}, ["target"]),
    ({"faces": 0}, ["face count"]),
    ({"epsilon": -1.0}, ["epsilon", "> 0"]),
    ({"epsilon": float("nan")}, ["epsilon", "finite"]),
])
def test_bad_aims_raise_one_dataset_error(kwargs, words):
    with pytest.raises(DatasetError) as e:
        ops.run_simplify("qem", sphere_mesh(2), **kwargs)
    assert "\n" not in str(e.value)
    for w in words:
        assert w in str(e.value), str(e.value)


def test_bad_names_inputs_and_values_raise_one_dataset_error():
    m = sphere_mesh(2)
    for call, words in [
        (lambda: ops.run_simplify("nope", m), ["nope", "qem"]),
        (lambda: ops.run_simplify("progressive", m, epsilon=0.1), ["epsilon"]),
        (lambda: ops.run_simplify("qem", PointCloud(m.points)), ["triangle mesh", "PointCloud"]),
        (lambda: ops.run_simplify("qem", TriangleMesh(m.points, np.zeros((0, 3), int))), ["no triangles"]),
        (lambda: ops.run_operation("blur", m), ["blur", "smooth:taubin"]),
        (lambda: ops.run_operation("smooth:taubin", m, {"iterations": -1}), ["iterations"]),
        (lambda: ops.run_operation("smooth:taubin", m, {"speed": 2}), ["speed", "iterations"]),
        (lambda: ops.run_operation("smooth:taubin", m, {"boundary": "loose"}), ["boundary", "fixed"]),
        (lambda: ops.run_operation("adaptive", m, {"by": "missing"}), ["missing"]),
        (lambda: ops.run_operation("subdivide", m, {"levels": 0}), ["levels"]),
        (lambda: ops.run_transform(m, "shear"), ["shear", "translate"]),
        (lambda: ops.run_transform(m, "translate"), ["translate"]),
        (lambda: ops.run_transform(m, "matrix", matrix=[1, 2, 3]), ["16"]),
        (lambda: ops.run_transform(m, "warp", attribute="nothing"), ["nothing"]),
        (lambda: ops.run_transform(m, "twist", axis="w", angle=10), ["axis"]),
    ]:
        with pytest.raises(DatasetError) as e:
            call()
        assert "\n" not in str(e.value)
        for w in words:
            assert w in str(e.value), str(e.value)


def test_transforms_by_name_are_exact_on_the_points():
    m = box_mesh()
    p = m.points.astype(np.float64)
    assert np.allclose(ops.run_transform(m, "translate", translate=[1, 2, 3]).mesh.points, p + [1, 2, 3])
    r = ops.run_transform(m, "rotate", rotate=[0, 0, 1, 90]).mesh.points
    assert np.allclose(r, np.stack([-p[:, 1], p[:, 0], p[:, 2]], 1), atol=1e-6)
    assert np.allclose(ops.run_transform(m, "scale", scale=[2]).mesh.points, 2 * p)
    res = ops.run_transform(m, "scale", scale=[2, 1, 1], center=[1, 0, 0])
    assert np.allclose(res.mesh.points, np.stack([2 * p[:, 0] - 1, p[:, 1], p[:, 2]], 1), atol=1e-6)
    assert res.used == {"scale": [2.0, 1.0, 1.0]} and np.array_equal(res.mesh.faces, m.faces)


def test_summarize_counts_topology_and_distance():
    m = sphere_mesh(3)
    s = ops.summarize(m, m)
    assert s["before"] == s["after"] and s["after"]["faces"] == 1280 and s["after"]["vertices"] == 642
    assert s["after"]["boundary_edges"] == 0 and s["after"]["watertight"] and s["after"]["manifold"]
    assert s["hausdorff"] == pytest.approx(0.0, abs=1e-9)
    shifted = TriangleMesh(m.points + np.float32([0.0, 0.0, 0.1]), m.faces)
    s = ops.summarize(m, shifted)
    assert s["hausdorff_abs"] == pytest.approx(0.1, rel=0.05)          # the sphere moved by 0.1
    assert s["hausdorff"] == pytest.approx(0.1 / _diag(m), rel=0.05)
    opened = TriangleMesh(m.points, m.faces[1:])                       # one face removed: a triangular hole
    s = ops.summarize(m, opened, hausdorff=False)
    assert s["after"]["boundary_edges"] == 3 and not s["after"]["watertight"] and s["hausdorff"] is None
    lines = ops.summary_lines(s)
    assert lines[0] == "faces 1,280 -> 1,279" and "boundary edges 0 -> 3" in lines
    s = ops.summarize(m, PointCloud(m.points))
    assert s["after"]["faces"] == 0 and s["after"]["boundary_edges"] is None and s["hausdorff"] is None


def test_describe_values_marks_what_was_not_given():
    res = ops.run_simplify("cluster", sphere_mesh(3))
    assert ops.describe_values(res).endswith("(from the data)") and res.used["cell"] > 0
    res = ops.run_operation("smooth:laplacian", sphere_mesh(2), {"iterations": 3})
    text = ops.describe_values(res)
    assert "iterations=3," in text and "k=0.5 (default)" in text and "boundary=fixed (default)" in text


def test_cancel_stops_an_operation():
    token = CancelToken()
    token.cancel()
    with pytest.raises(Cancelled):
        ops.run_simplify("qem", sphere_mesh(3), target=0.5, cancel=token)
    with pytest.raises(Cancelled):
        ops.run_operation("smooth:taubin", sphere_mesh(3), cancel=token)

"""The Reconstruct panel's commands on a headless AppState: normals with their orientation against the
sphere's analytic normals, the data-derived defaults filled into the panel's values, each method's result
layer beside the cloud (vertices against the true sphere, boundary edges counted here), patches' surfaces
against the true planes, the metrics report, bad requests in the Log and cancelling; then the panel itself
driven through the imgui test engine."""
from __future__ import annotations

import time

import numpy as np
import pytest

from splatview.algorithms.core.datasets import ImageData, PointCloud, TriangleMesh
from splatview.algorithms.reconstruct.methods import METHODS
from splatview.app.viewer import commands
from splatview.app.viewer.state import AppState
from splatview.assets.surfaces import crossing_planes_cloud, sphere_cloud


def _deliver(st, job, timeout=120.0):
    assert job is not None
    end = time.monotonic() + timeout
    while job not in st.jobs.history and time.monotonic() < end:
        st.jobs.poll()
        time.sleep(0.01)
    assert job in st.jobs.history, f"{job.name} did not finish"
    return job.state


def _registered(method, *rest):
    return pytest.param(method, *rest, marks=pytest.mark.skipif(method not in METHODS,
                                                                reason=f"{method} is not registered yet"))


def _boundary_edges(faces) -> int:
    f = np.asarray(faces)
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return int(np.count_nonzero(counts == 1))


def _ball(st, n=3000, normals=True, seed=1):
    c = sphere_cloud(n, seed=seed)
    return commands.add_layer(st, "ball", c if normals else PointCloud(c.points))


def _run(st, method, layer=None, **values):
    o = st.options.reconstruct
    o.method = method
    if values:
        ly = layer or st.current
        o.for_uid = ly.uid
        o.values.setdefault(method, {}).update(values)
    return commands.reconstruct(st, layer)


def test_estimate_normals_orients_them_outward_with_flatness():
    st = AppState()
    ball = _ball(st, normals=False)
    assert _deliver(st, commands.estimate_normals(st, ball, 12, "mst")) == "done"
    out = st.layers[-1]
    assert out.name == "ball normals k=12" and ball.dataset.normals is None      # the input is kept
    p = out.dataset.points.astype(np.float64)
    cos = np.einsum("ij,ij->i", out.dataset.normals, p / np.linalg.norm(p, axis=1, keepdims=True))
    assert np.mean(cos > 0.9) > 0.99
    f = np.asarray(out.dataset.point_data["flatness"])
    assert f.min() >= 0 and f.max() <= 1


def test_defaults_from_data_fill_the_panel_values_for_that_layer():
    from splatview.algorithms.reconstruct.methods import METHODS, method_defaults
    st = AppState()
    ball = _ball(st)
    assert _deliver(st, commands.reconstruct_defaults(st, ball, "ball-pivot")) == "done"
    o = st.options.reconstruct
    radii = o.values["ball-pivot"]["radii"]
    assert o.for_uid == ball.uid and o.values["ball-pivot"] == method_defaults(ball.dataset, "ball-pivot")
    assert set(o.values["ball-pivot"]) == {p.name for p in METHODS["ball-pivot"].params}
    from scipy.spatial import cKDTree
    d, _ = cKDTree(ball.dataset.points).query(ball.dataset.points, k=2)
    h = np.median(d[:, 1])                                   # the sampling spacing, measured here
    assert all(b > a for a, b in zip(radii, radii[1:])) and h / 2 < radii[0] < 10 * h
    other = _ball(st, n=500, seed=2)                          # another layer: its own defaults
    assert _deliver(st, commands.reconstruct_defaults(st, other, "ball-pivot")) == "done"
    assert o.for_uid == other.uid and o.values["ball-pivot"]["radii"][0] > radii[0]


# method, panel values, tolerance of | |v| - 1 | for the vertices, closed
CASES = [
    ("poisson", {"depth": 6}, 0.03, True),
    ("ball-pivot", {}, 1e-5, False),
    ("alpha", {"alpha": float("inf")}, 1e-5, True),
    ("hoppe", {}, 0.03, False),
    ("rbf", {}, 0.03, False),
    ("local-delaunay", {}, 1e-5, False),
]


@pytest.mark.parametrize("method, values, tol, closed", [_registered(*c) for c in CASES], ids=[c[0] for c in CASES])
def test_each_method_adds_a_mesh_beside_the_cloud_with_its_metrics(method, values, tol, closed):
    st = AppState()
    ball = _ball(st)
    assert _deliver(st, _run(st, method, ball, **values)) == "done"
    assert st.layers[0] is ball and len(st.layers) == 2 and st.current is ball      # the input stays selected
    res = st.layers[1]
    m = res.dataset
    assert isinstance(m, TriangleMesh) and m.n_faces > 1000 and res.name.startswith(f"ball {method.split('-')[0]}")
    r = np.linalg.norm(m.points.astype(np.float64), axis=1)
    assert np.abs(r - 1).max() < tol
    if closed:
        assert _boundary_edges(m.faces) == 0
    o = st.options.reconstruct
    assert f"{m.n_faces:,} triangles" in o.report and "of the diagonal" in o.report
    assert o.report in st.messages[-1][2]
    used = o.values[method]
    assert all(used[k] == v for k, v in values.items())       # the panel's values were used
    assert used == {**o.suggested[method], **values}          # the rest came from the data and is shown


@pytest.mark.skipif("patches" not in METHODS, reason="patches is not registered yet")
def test_patches_give_a_mesh_per_plane_and_the_cloud_coloured_by_surface():
    st = AppState()
    cloud = crossing_planes_cloud(5000, seed=2, outliers=0.02, angle=60.0)
    commands.add_layer(st, "planes", cloud)
    assert _deliver(st, _run(st, "patches")) == "done"
    added = st.layers[1:]
    meshes = [ly for ly in added if isinstance(ly.dataset, TriangleMesh)]
    (labelled,) = [ly for ly in added if isinstance(ly.dataset, PointCloud)]
    assert len(meshes) == 2 and labelled.scalar == "surface"
    a = np.radians(60.0)
    normals = np.array([[0, 0, 1.0], [-np.sin(a), 0, np.cos(a)]])
    planes = []
    for ly in meshes:
        on = np.abs(ly.dataset.points.astype(np.float64) @ normals.T) < 1e-4
        planes.append(int(np.argmax(on.mean(axis=0))))
        assert on[:, planes[-1]].mean() > 0.95 and on.any(axis=1).mean() > 0.97   # a few unflagged outliers
    assert sorted(planes) == [0, 1]                            # one mesh on each true plane
    truth = np.asarray(cloud.point_data["is_outlier"]).astype(bool)
    assert np.mean(np.asarray(labelled.dataset.point_data["surface"])[truth] < 0) > 0.8
    assert "2 surfaces" in st.options.reconstruct.report


def test_a_mesh_layer_is_reconstructed_from_its_vertices():
    from splatview.assets.surfaces import sphere_mesh
    st = AppState()
    commands.add_layer(st, "ico", sphere_mesh(3))
    assert _deliver(st, _run(st, "alpha", alpha=float("inf"))) == "done"
    m = st.layers[-1].dataset
    assert m.n_faces == 2 * 642 - 4 and _boundary_edges(m.faces) == 0      # the hull of the icosphere


def test_bad_requests_are_reported_in_the_log_and_start_nothing():
    st = AppState()
    assert commands.reconstruct(st) is None and "select a point cloud" in st.messages[-1][2]
    commands.add_layer(st, "vol", ImageData((3, 3, 3), point_data={"f": np.zeros(27)}))
    assert commands.reconstruct(st) is None and "not a point cloud" in st.messages[-1][2]
    assert commands.reconstruct_defaults(st) is None
    ball = _ball(st, n=200)
    assert _run(st, "made up") is None and "unknown method" in st.messages[-1][2]
    assert _run(st, "alpha", ball, alpha=-1.0) is None and "alpha" in st.messages[-1][2]
    assert _run(st, "ball-pivot", ball, radii=(0.2, 0.1)) is None and "increase" in st.messages[-1][2]
    assert commands.estimate_normals(st, st.layers[0], 10) is None
    assert len(st.layers) == 2 and not st.jobs.busy


def test_a_cancelled_run_adds_no_layer():
    st = AppState()
    commands.add_layer(st, "big", sphere_cloud(200_000, seed=0))
    n = len(st.layers)
    job = _run(st, "poisson", depth=9)
    job.cancel()
    assert _deliver(st, job) == "cancelled"
    assert len(st.layers) == n and st.options.reconstruct.report == ""


# ----------------------------------------------------------------------------- the panel in the window

def test_reconstruct_panel_through_the_imgui_test_engine(viewer_script):
    """``--test-script reconstruct``: normals, then Defaults from data and Run for four methods, then Cancel."""
    doc, shot = viewer_script("reconstruct")
    r = doc["reconstruct"]
    (nl,) = r["normals"]
    assert nl["type"] == "PointCloud" and nl["points"] == 3000 and r["normals_inputs"]["outward"] > 0.99
    for method in ("poisson", "ball-pivot", "alpha"):
        (mesh,) = r[method]["added"]
        assert mesh["type"] == "TriangleMesh" and mesh["cells"] > 500, (method, r[method])
        assert f"{mesh['cells']:,} triangles" in r[method]["report"]
        assert r[method]["triangles_drawn"] >= mesh["cells"]
        assert all(v is not None for k, v in r[method]["derived"].items() if k != "trim"), r[method]["derived"]
    assert r["poisson"]["used"]["depth"] == 6 and r["poisson"]["used"]["trim"] == 0.2      # typed and "set"
    assert r["alpha"]["used"]["alpha"] == pytest.approx(r["alpha"]["derived"]["alpha"])
    if "patches" not in METHODS:
        return
    types = [a["type"] for a in r["patches"]["added"]]
    assert types == ["TriangleMesh", "TriangleMesh", "PointCloud"] and r["patches"]["scalar"] == "surface"
    c = r["cancel"]
    assert c["started"] and c["running_at_click"] and c["state"] == "cancelled" and c["new_layers"] == []
    assert shot.exists()


def test_panel_reconstructs_the_raw_range_scan_without_balloons(shared_data):
    """bun045 (a raw scan, no normals): normals estimated and MST-oriented, Poisson with density trimming;
    the surface stays within the scan's box (no balloon closing the open back) and near its points."""
    from scipy.spatial import cKDTree

    from splatview.algorithms import io
    st = AppState()
    scan = commands.add_layer(st, "bun045", io.read(shared_data / "bun045.ply"))
    assert scan.dataset.normals is None
    assert _deliver(st, _run(st, "poisson", scan, depth=8, trim=0.2), timeout=300) == "done"
    m = st.layers[-1].dataset
    p = scan.dataset.points.astype(np.float64)
    lo, hi = p.min(axis=0), p.max(axis=0)
    diag = float(np.linalg.norm(hi - lo))
    v = m.points.astype(np.float64)
    assert m.n_faces > 10_000
    assert (v >= lo - 0.03 * diag).all() and (v <= hi + 0.03 * diag).all()
    d, _ = cKDTree(p).query(v)
    assert np.quantile(d, 0.99) < 0.01 * diag
    assert "trim" in st.options.reconstruct.values["poisson"] and "of the diagonal" in st.options.reconstruct.report

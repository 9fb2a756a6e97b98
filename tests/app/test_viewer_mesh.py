"""The Mesh processing panel's commands on a headless AppState: each operation's result layer beside the input
(face counts against the target and Loop's x4, counted here), curvature as a symmetric colormap, the LOD
slider's command moving a progressive mesh through levels in both directions (face counts, closedness counted
here, the full level equal to the input), bad requests in the Log and cancelling; then the panel itself driven
through the imgui test engine."""
from __future__ import annotations

import time

import numpy as np
import pytest

from splatview.algorithms.core.datasets import ImageData, PointCloud, TriangleMesh
from splatview.app.viewer import commands
from splatview.app.viewer.state import AppState
from splatview.assets.surfaces import sphere_mesh, torus_mesh


def _deliver(st, job, timeout=120.0):
    assert job is not None
    end = time.monotonic() + timeout
    while job not in st.jobs.history and time.monotonic() < end:
        st.jobs.poll()
        time.sleep(0.01)
    assert job in st.jobs.history, f"{job.name} did not finish"
    return job.state


def _boundary_edges(faces) -> int:
    f = np.asarray(faces, np.int64)
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return int(np.count_nonzero(counts == 1))


def _torus(st):
    t = torus_mesh(nu=48, nv=24)
    return commands.add_layer(st, "torus", TriangleMesh(t.points, t.faces, point_data={"h": t.points[:, 2].copy()}))


def _run(st, layer, operation, **opts):
    o = st.options.mesh
    for k, v in opts.items():
        setattr(o, k, v)
    return commands.mesh_process(st, layer, operation)


@pytest.mark.parametrize("method", ["qem", "decimate", "cluster", "floating", "envelope"])
def test_each_simplifier_adds_a_layer_beside_the_input_with_metrics(method):
    st = AppState()
    src = _torus(st)
    n = src.dataset.n_faces
    aim = {"aim": "epsilon", "epsilon": 0.03} if method == "envelope" else {"aim": "target", "target": 0.25}
    assert _deliver(st, _run(st, src, "simplify", simplify_method=method, **aim)) == "done"
    assert len(st.layers) == 2 and st.current is src and st.layers[0].dataset is src.dataset   # input kept
    res = st.layers[1]
    m = res.dataset
    assert res.name == f"torus {method}" and m.n_faces < n
    if method != "envelope":
        tol = 0.01 if method in ("qem", "decimate") else 0.08
        assert abs(m.n_faces - n / 4) <= tol * n / 4, m.n_faces
    o = st.options.mesh
    assert f"faces {n:,} -> {m.n_faces:,}" in o.report and "Hausdorff" in o.report and "min angle" in o.report
    assert o.summary["after"]["faces"] == m.n_faces and o.summary["before"]["faces"] == n
    assert o.report in st.messages[-1][2]


def test_smoothing_subdivision_and_transform_layers():
    st = AppState()
    src = _torus(st)
    p = src.dataset.points.astype(np.float64)
    assert _deliver(st, _run(st, src, "smooth", smooth_method="taubin")) == "done"
    m = st.layers[-1].dataset
    assert np.array_equal(m.faces, src.dataset.faces) and not np.allclose(m.points, p)
    st.options.mesh.values["subdivide"] = {"levels": 2}
    assert _deliver(st, _run(st, src, "subdivide", adaptive=False)) == "done"
    m = st.layers[-1].dataset
    assert m.n_faces == 16 * src.dataset.n_faces and _boundary_edges(m.faces) == 0 and "h" in m.point_data
    assert _deliver(st, _run(st, src, "transform", transform="translate", translate=[1.0, -2.0, 0.5])) == "done"
    m = st.layers[-1].dataset
    assert np.allclose(m.points, p + [1.0, -2.0, 0.5], atol=1e-6)
    vol = commands.add_layer(st, "vol", ImageData((3, 3, 3), point_data={"f": np.zeros(27)}))
    assert _deliver(st, _run(st, vol, "transform", transform="scale", scale=[2.0, 2.0, 2.0])) == "done"
    assert st.layers[-1].dataset.n_points == 27                       # any dataset
    st.options.mesh.values["remesh"] = {"edge_length": 0.1}
    assert _deliver(st, _run(st, src, "remesh")) == "done"
    m = st.layers[-1].dataset
    f = np.asarray(m.faces)
    e = np.unique(np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1), axis=0)
    q = m.points.astype(np.float64)
    assert abs(np.linalg.norm(q[e[:, 0]] - q[e[:, 1]], axis=1).mean() / 0.1 - 1) < 0.2
    assert _boundary_edges(m.faces) == 0 and "edge_length=0.1" in st.options.mesh.report
    assert st.layers[0] is src and st.current is not None


def test_curvature_is_shown_as_a_symmetric_colormap():
    st = AppState()
    src = _torus(st)
    assert _deliver(st, _run(st, src, "curvature", curvature="gaussian")) == "done"
    ly = st.layers[-1]
    k = np.asarray(ly.dataset.point_data["gaussian_curvature"])
    assert ly.scalar == "gaussian_curvature" and ly.colormap == "coolwarm"
    lo, hi = ly.scalar_range
    assert lo == -hi and hi > 0 and k.min() < 0 < k.max()     # a torus: saddles inside, elliptic outside
    assert commands.color_by_curvature(st, ly, "mean") and ly.scalar == "mean_curvature"
    assert ly.scalar_range[0] == -ly.scalar_range[1]
    assert not commands.color_by_curvature(st, src, "mean") and "no mean_curvature" in st.messages[-1][2]


def test_lod_slider_moves_a_progressive_mesh_through_levels():
    st = AppState()
    src = _torus(st)
    assert _deliver(st, _run(st, src, "simplify", simplify_method="progressive", aim="target", target=1.0)) == "done"
    ly = st.current
    assert ly is not src and ly.uid in st.options.mesh.lod            # the level is selected for its slider
    pm = st.options.mesh.lod[ly.uid]["pm"]
    assert pm.n_faces_max == src.dataset.n_faces and pm.n_faces_min < 100
    for n in (pm.n_faces_max // 3, pm.n_faces_min, 2 * pm.n_faces_max // 3, pm.n_faces_max // 5,
              pm.n_faces_max):
        version = ly.version
        got = commands.set_lod(st, ly, n)
        assert got == ly.dataset.n_faces and abs(got - n) <= 2 and ly.version > version
        assert _boundary_edges(ly.dataset.faces) == 0               # every level of the closed torus is closed
        p = ly.dataset.points.astype(np.float64)
        on_input = np.isin(p[:, 2], src.dataset.points[:, 2])      # the height scalar follows the vertices
        assert np.array_equal(ly.dataset.point_data["h"][on_input], ly.dataset.points[on_input, 2])
    v = ly.dataset.points[ly.dataset.faces].reshape(-1, 9)
    w = src.dataset.points[src.dataset.faces].reshape(-1, 9)
    assert np.array_equal(np.sort(v, axis=0), np.sort(w, axis=0))   # the full level is the input
    assert commands.set_lod(st, src, 100) is None and "no progressive mesh" in st.messages[-1][2]


def test_bad_requests_are_reported_in_the_log_and_start_nothing():
    st = AppState()
    assert commands.mesh_process(st, None, "smooth") is None and "select" in st.messages[-1][2]
    commands.add_layer(st, "cloud", PointCloud(np.random.default_rng(0).random((50, 3))))
    assert commands.mesh_process(st, None, "simplify") is None and "not a triangle mesh" in st.messages[-1][2]
    src = _torus(st)
    o = st.options.mesh
    o.simplify_method = "made up"
    assert commands.mesh_process(st, src, "simplify") is None and "unknown" in st.messages[-1][2]
    o.smooth_method, o.values["smooth:taubin"] = "taubin", {"iterations": -3}
    assert commands.mesh_process(st, src, "smooth") is None and "iterations" in st.messages[-1][2]
    assert len(st.layers) == 2 and not st.jobs.busy


def test_a_failed_operation_goes_to_the_log_and_a_cancelled_one_adds_no_layer():
    st = AppState()
    src = _torus(st)
    st.options.mesh.transform, st.options.mesh.warp_attribute = "warp", "missing"
    assert _deliver(st, commands.mesh_process(st, src, "transform")) == "error"
    assert "missing" in st.messages[-1][2] and len(st.layers) == 1
    big = commands.add_layer(st, "big", sphere_mesh(6))
    st.options.mesh.smooth_method, st.options.mesh.values["smooth:cotan"] = "cotan", {"iterations": 100_000}
    job = commands.mesh_process(st, big, "smooth")
    time.sleep(0.3)
    t0 = time.monotonic()
    job.cancel()
    assert _deliver(st, job) == "cancelled" and time.monotonic() - t0 < 5.0
    assert len(st.layers) == 2 and st.options.mesh.report == ""


# ----------------------------------------------------------------------------- the panel in the window

def test_mesh_panel_through_the_imgui_test_engine(viewer_script):
    """``--test-script mesh``: curvature, smoothing, Loop, clustering and a rotation from the panel's Run, the
    LOD slider of a progressive mesh typed and dragged, then Cancel."""
    doc, shot = viewer_script("mesh", size="640x480")
    r = doc["mesh"]
    if "curvature" in r:
        (k,) = r["curvature"]["added"]
        assert r["curvature"]["scalar"] == "mean_curvature"
        lo, hi = r["curvature"]["scalar_range"]
        assert lo == -hi and hi > 0
        lo, hi = r["recolour"]["range"]
        assert r["recolour"]["scalar"] == "gaussian_curvature" and lo == -hi and hi > 0
    for key in ("smooth", "transform"):
        if key in r:
            (m,) = r[key]["added"]
            assert m["cells"] == 96 * 48 * 2 and f"faces 9,216 -> {m['cells']:,}" in r[key]["report"]
    if "subdivide" in r:
        assert r["subdivide"]["added"][0]["cells"] == 4 * 9216
    if "remesh" in r:
        (m,) = r["remesh"]["added"]
        assert m["type"] == "TriangleMesh" and "edge_length=" in r["remesh"]["report"] and "(from the data)" in \
            r["remesh"]["report"]
    if "cluster" in r:
        assert abs(r["cluster"]["added"][0]["cells"] - 0.2 * 9216) <= 0.08 * 0.2 * 9216
    if "progressive" in r:
        lod = r["lod"]
        lo, hi = lod["range"]
        assert hi == 9216 and lo < 100
        for level in lod["levels"]:
            assert abs(level["faces"] - level["asked"]) <= 2, level
        assert lod["drag"][1] < lod["drag"][0]                 # dragged left: fewer faces
    c = r["cancel"]
    assert c["started"] and c["running_at_click"] and c["state"] == "cancelled" and c["new_layers"] == []
    assert shot.exists()

"""The Triangulate panel's commands on a headless AppState: generated sites, each method's result layers and
report, the diagram mode on the sites layer, the clip of 3-D results, errors in the Log and cancelling.
Truth: Euler counts from scipy's convex hull, angles recomputed here, brute-force nearest sites, exact
linear data."""
from __future__ import annotations

import time

import numpy as np
from scipy.spatial import ConvexHull

from splatview.algorithms.core.datasets import CellType, ImageData, PointCloud, TriangleMesh, UnstructuredGrid
from splatview.app.viewer import commands
from splatview.app.viewer.state import AppState


def _deliver(st, job, timeout=120.0):
    assert job is not None
    end = time.monotonic() + timeout
    while job not in st.jobs.history and time.monotonic() < end:
        st.jobs.poll()
        time.sleep(0.01)
    assert job in st.jobs.history, f"{job.name} did not finish"
    return job.state


def _run(st, **opts):
    o = st.options.triangulate
    for k, v in opts.items():
        setattr(o, k, v)
    return commands.triangulate(st)


def _min_angle(p, f):
    p = np.asarray(p, np.float64)
    out = []
    for i in range(3):
        u, v, w = p[f[:, i]], p[f[:, (i + 1) % 3]], p[f[:, (i + 2) % 3]]
        x, y = v - u, w - u
        c = (x * y).sum(1) / np.linalg.norm(x, axis=1) / np.linalg.norm(y, axis=1)
        out.append(np.degrees(np.arccos(np.clip(c, -1, 1))))
    return np.concatenate(out).min()


def test_generated_sites_are_a_layer_reused_by_later_runs():
    st = AppState()
    ly = commands.generate_sites(st, "uniform", 300, seed=2)
    assert isinstance(ly.dataset, PointCloud) and ly.dataset.n_points == 300
    assert np.all(ly.dataset.points[:, 2] == 0) and {"franke", "weight"} <= set(ly.dataset.point_data)
    assert commands.generate_sites(st, "uniform", 300, seed=2) is ly and len(st.layers) == 1
    assert commands.generate_sites(st, "uniform", 300, seed=3) is not ly
    poly = commands.generate_sites(st, "polygon")
    assert set(poly.dataset.cell_types.tolist()) == {CellType.LINE} and poly.dataset.n_cells == 15
    assert commands.generate_sites(st, "nowhere") is None and "unknown source" in st.messages[-1][2]


def test_delaunay_2d_of_generated_sites_is_drawn_over_them_with_a_report():
    st = AppState()
    job = _run(st, source="uniform", n=400, seed=1, method="delaunay_2d")
    assert _deliver(st, job) == "done"
    sites, tri = st.layers
    assert sites.name == "uniform sites 400 seed 1" and isinstance(tri.dataset, TriangleMesh)
    xy = sites.dataset.points[:, :2].astype(np.float64)
    assert tri.dataset.n_faces == 2 * 400 - 2 - len(ConvexHull(xy).vertices)
    rep = st.options.triangulate.report
    assert "Steiner points 0" in rep and "duplicates 0" in rep
    assert f"{_min_angle(tri.dataset.points, tri.dataset.faces):.2f}°" in rep


def test_delaunay_2d_of_a_terrain_keeps_the_sites_heights():
    st = AppState()
    rng = np.random.default_rng(4)
    xy = rng.random((200, 2))
    z = np.sin(3 * xy[:, 0]) * xy[:, 1]
    commands.add_layer(st, "terrain", PointCloud(np.c_[xy, z]))
    assert _deliver(st, _run(st, source="layer", method="delaunay_2d", lift=True)) == "done"
    m = st.layers[-1].dataset
    p = m.points.astype(np.float64)
    assert m.n_points == 200 and np.allclose(p[:, 2], np.sin(3 * p[:, 0]) * p[:, 1], atol=1e-5)


def test_quality_of_centre_dense_sites_meets_the_angle_bound_and_counts_steiner_points():
    st = AppState()
    job = _run(st, source="centre_dense", n=200, seed=0, method="quality", min_angle=25.0, max_area=0.0)
    assert _deliver(st, job) == "done"
    m = st.layers[-1].dataset
    assert _min_angle(m.points, m.faces) >= 25 - 1e-3
    assert f"Steiner points {m.n_points - 200:,}" in st.options.triangulate.report


def test_quality_of_the_polygon_with_holes_leaves_the_holes_empty():
    st = AppState()
    assert _deliver(st, _run(st, source="polygon", method="quality", min_angle=20.0, max_area=0.01)) == "done"
    m = st.layers[-1].dataset
    c = m.points.astype(np.float64)[m.faces].mean(axis=1)
    in_square = (c[:, 0] > 0.15) & (c[:, 0] < 0.35) & (c[:, 1] > 0.2) & (c[:, 1] < 0.4)
    assert m.n_faces > 50 and not in_square.any()
    assert m.face_areas().max() <= 0.01 * (1 + 1e-6)


def test_voronoi_2d_cells_and_3d_cells_with_the_clip_plane():
    st = AppState()
    assert _deliver(st, _run(st, source="uniform", n=100, seed=0, method="voronoi")) == "done"
    ug = st.layers[-1].dataset
    assert set(ug.cell_types.tolist()) == {CellType.POLYGON} and ug.n_cells == 100
    assert not st.settings.clip_planes                       # 2-D cells get no clip
    cube = PointCloud(np.random.default_rng(1).random((300, 3)))
    commands.add_layer(st, "cube", cube)
    assert _deliver(st, _run(st, source="layer", method="voronoi", clip=True)) == "done"
    res = st.layers[-1]
    assert set(res.dataset.cell_types.tolist()) == {CellType.TETRA}
    assert len(st.settings.clip_planes) == 1 and st.options.cutting.live_clip
    n, d = np.asarray(st.settings.clip_planes[0][:3]), st.settings.clip_planes[0][3]
    mid = res.dataset.bounds.mean(axis=0)
    assert abs(float(np.dot(n, mid) + d)) < 1e-6 * np.linalg.norm(n) + 1e-6    # through the middle


def test_tetra_result_cut_by_the_clip_plane_gives_its_cross_section():
    st = AppState()
    commands.add_layer(st, "cube", PointCloud(np.random.default_rng(3).random((300, 3))))
    assert _deliver(st, _run(st, source="layer", method="delaunay_3d", clip=True)) == "done"
    tets = st.layers[-1]
    w = st.plane_widget
    assert _deliver(st, commands.cut_with_options(st, tets)) == "done"
    cs = st.layers[-1].dataset
    assert isinstance(cs, TriangleMesh) and cs.n_faces > 20
    d = (cs.points.astype(np.float64) - w.point) @ w.normal
    assert np.abs(d).max() < 1e-5
    # the tetrahedra fill the hull, so the cut is the hull's section: the hull of the crossings of all segments
    # between points on either side of the plane (normal +z by default)
    assert np.allclose(w.normal, [0, 0, 1])
    p = tets.dataset.points.astype(np.float64)
    lo, hi = p[p[:, 2] < w.point[2]], p[p[:, 2] >= w.point[2]]
    t = (w.point[2] - lo[:, None, 2]) / (hi[None, :, 2] - lo[:, None, 2])
    x = lo[:, None, :2] + t[..., None] * (hi[None, :, :2] - lo[:, None, :2])
    assert np.isclose(cs.face_areas().sum(), ConvexHull(x.reshape(-1, 2)).volume, rtol=1e-4)


def test_delaunay_3d_of_a_cloud_is_a_tetra_grid_with_its_report():
    st = AppState()
    commands.add_layer(st, "cube", PointCloud(np.random.default_rng(2).random((250, 3))))
    assert _deliver(st, _run(st, source="layer", method="delaunay_3d", clip=False)) == "done"
    ug = st.layers[-1].dataset
    assert isinstance(ug, UnstructuredGrid) and ug.n_cells > 250
    assert f"{ug.n_cells:,} tetrahedra" in st.options.triangulate.report
    assert not st.settings.clip_planes


def test_metric_diagram_draws_the_sites_layer_in_diagram_mode_and_labels_match_brute_force():
    st = AppState()
    job = _run(st, source="uniform", n=40, seed=3, method="diagram", metric="multiplicative", weight="weight",
               dims=[33, 29])
    assert _deliver(st, job) == "done"
    sites = st.layers[0]
    assert sites.mode == "diagram" and sites.diagram_metric == "multiplicative" and sites.diagram_weight == "weight"
    img = next(ly.dataset for ly in st.layers if isinstance(ly.dataset, ImageData))
    assert img.dims == (33, 29, 1)
    g = img.points.astype(np.float64)[:, :2]
    s = sites.dataset.points[:, :2].astype(np.float64)
    w = sites.dataset.point_data["weight"].astype(np.float64)
    d = np.linalg.norm(g[:, None] - s[None], axis=2) / w
    srt = np.sort(d, axis=1)
    clear = srt[:, 1] - srt[:, 0] > 1e-5
    lab = img.flat(np.asarray(img.point_data["site"]))
    assert np.array_equal(lab[clear], np.argmin(d, axis=1)[clear])
    assert any(isinstance(ly.dataset, UnstructuredGrid) and ly.dataset.n_cells for ly in st.layers)


def test_linear_interpolation_is_exact_on_linear_data_and_drawn_as_a_height_field():
    st = AppState()
    xy = np.random.default_rng(5).random((150, 2))
    commands.add_layer(st, "lin", PointCloud(np.c_[xy, np.zeros(150)], point_data={"f": 1 + xy[:, 0] - 2 * xy[:, 1]}))
    assert _deliver(st, _run(st, source="layer", method="interpolate", scalar="f", interpolation="linear",
                             dims=[21, 21])) == "done"
    img, height = st.layers[-2], st.layers[-1]
    assert not img.visible and height.scalar == "f"
    v = img.dataset.flat(np.asarray(img.dataset.point_data["f"]))
    ok = np.isfinite(v)
    q = img.dataset.points.astype(np.float64)
    assert ok.sum() > 200 and np.allclose(v[ok], (1 + q[:, 0] - 2 * q[:, 1])[ok], atol=1e-5)
    hp = height.dataset.points.astype(np.float64)
    val = 1 + hp[:, 0] - 2 * hp[:, 1]
    scale = hp[:, 2] / np.where(np.abs(val) > 1e-3, val, np.nan)
    assert np.nanstd(scale) < 1e-4 * np.nanmean(np.abs(scale))          # z = one scale x value


def test_bad_requests_are_reported_in_the_log_and_start_nothing():
    st = AppState()
    assert _run(st, source="layer", method="delaunay_2d") is None
    assert "select a layer" in st.messages[-1][2]
    assert _run(st, source="uniform", n=50, method="diagram", metric="additive", weight="") is None
    assert "needs a weight" in st.messages[-1][2]
    assert _run(st, source="uniform", n=50, method="interpolate", scalar="nope") is None
    assert "nope" in st.messages[-1][2]
    assert _run(st, source="uniform", n=50, method="made up") is None
    n = len(st.layers)
    job = _run(st, source="uniform", n=50, method="delaunay_3d")        # planar sites: the engine refuses
    assert _deliver(st, job) == "error"
    assert len(st.layers) == n and st.messages[-1][1] == "error" and "coplanar" in st.messages[-1][2]


def test_a_cancelled_run_adds_no_layer():
    st = AppState()
    commands.add_layer(st, "big", PointCloud(np.random.default_rng(6).random((200_000, 3)) * [1, 1, 0]))
    n = len(st.layers)
    job = _run(st, source="layer", method="delaunay_2d")
    job.cancel()
    assert _deliver(st, job) == "cancelled"
    assert len(st.layers) == n and st.options.triangulate.report == ""


# ----------------------------------------------------------------------------- the panel in the window

def test_triangulate_panel_through_the_imgui_test_engine(viewer_script):
    """``--test-script triangulate``: Run clicked in the panel for four methods, then Cancel on a slow run."""
    doc, shot = viewer_script("triangulate")
    t = doc["triangulate"]
    d2 = t["delaunay_2d"]["added"]
    assert [a["type"] for a in d2] == ["PointCloud", "TriangleMesh"] and d2[0]["points"] == 300
    assert d2[1]["cells"] > 500 and "Steiner points 0" in t["delaunay_2d"]["report"]
    assert t["delaunay_2d"]["triangles_drawn"] >= d2[1]["cells"]
    assert {a["type"] for a in t["diagram"]["added"]} == {"ImageData", "UnstructuredGrid"}
    assert t["diagram_mode"] == "diagram"
    rep = t["quality"]["report"]
    lo = float(rep.split("| angles ")[1].split("°")[0])
    assert lo >= 25.0 and "Steiner points 0" not in rep
    (tets,) = t["delaunay_3d"]["added"]
    assert tets["type"] == "UnstructuredGrid" and tets["points"] == 400 and t["clip_planes"] == 1
    c = t["cancel"]
    assert c["started"] and c["running_at_click"] and c["state"] == "cancelled"
    assert c["new_layers"] == ["uniform sites 2000 seed 1"]          # the sites, no result
    assert shot.exists()


def test_panel_runs_on_the_range_scan_and_the_bunny(shared_data):
    from splatview.algorithms import io
    st = AppState()
    scan = commands.add_layer(st, "bun045", io.read(shared_data / "bun045.ply"))
    assert _deliver(st, _run(st, source="layer", method="delaunay_2d", lift=True)) == "done"
    m = st.layers[-1].dataset
    z = {tuple(r[:2]): r[2] for r in scan.dataset.points.tolist()}
    assert m.n_faces > m.n_points and all(z[tuple(r[:2])] == r[2] for r in m.points.tolist()[:300])
    st.selected = 0
    assert _deliver(st, _run(st, source="layer", method="interpolate", scalar="z", interpolation="natural",
                             dims=[40, 40])) == "done"
    img = st.layers[-2].dataset
    assert st.layers[-1].scalar in st.layers[-1].dataset.point_data         # the height field is colored
    v = img.flat(np.asarray(img.point_data["z"]))
    zs = scan.dataset.points[:, 2]
    assert np.isfinite(v).mean() > 0.5 and np.nanmin(v) >= zs.min() - 1e-6 and np.nanmax(v) <= zs.max() + 1e-6
    bunny = commands.add_layer(st, "bunny", io.read(shared_data / "stanford-bunny.obj"))
    assert _deliver(st, _run(st, source="layer", method="delaunay_3d", clip=True)) == "done"
    ug = st.layers[-1].dataset
    assert set(ug.cell_types.tolist()) == {CellType.TETRA} and ug.n_points == len(np.unique(bunny.dataset.points,
                                                                                         axis=0))
    assert len(st.settings.clip_planes) == 1


def test_diagram_of_more_sites_than_the_gpu_pass_draws_shows_the_raster_labels():
    from splatview.app.render_geometry import MAX_DIAGRAM_SITES
    st = AppState()
    job = _run(st, source="uniform", n=MAX_DIAGRAM_SITES + 1, seed=0, method="diagram", metric="euclidean",
               weight="", dims=[16, 16])
    assert _deliver(st, job) == "done"
    assert st.layers[0].mode == "points"
    labels = next(ly for ly in st.layers if isinstance(ly.dataset, ImageData))
    assert labels.visible and "raster labels" in st.messages[-1][2]

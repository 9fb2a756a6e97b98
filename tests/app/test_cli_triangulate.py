"""``splatview triangulate``, ``splatview voronoi`` and ``splatview interpolate`` end to end on procedural sites
(written with the project's own writers); results read back and checked against brute force (nearest sites,
convex-hull volume, exact linear data, angles recomputed here)."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from splatview.algorithms import io
from splatview.algorithms.core.datasets import CellType, PointCloud
from splatview.app.cli import main
from splatview.assets.sites import polygon_with_holes, sites_cloud, uniform_sites


def _cloud(tmp_path, pts, name="s.ply", **pd):
    path = tmp_path / name
    io.write(path, PointCloud(pts, point_data=pd or None))
    return path


def _sites_file(tmp_path, n=150, seed=1, name="s.ply"):
    path = tmp_path / name
    io.write(path, sites_cloud(uniform_sites(n, seed=seed), seed=seed))
    return path


def _one_line_error(capsys, *words):
    lines = capsys.readouterr().err.strip().splitlines()     # progress lines may come first
    err = lines[-1] if lines else ""
    assert [ln for ln in lines if ln.startswith("splatview:")] == [err] and err.startswith("splatview: error:"), lines
    for w in words:
        assert w in err, err


def _angles(p, tris):
    a, b, c = (p[tris[:, i]].astype(np.float64) for i in range(3))
    def ang(u, v, w):
        x, y = v - u, w - u
        cosv = (x * y).sum(1) / np.linalg.norm(x, axis=1) / np.linalg.norm(y, axis=1)
        return np.degrees(np.arccos(np.clip(cosv, -1, 1)))
    return np.concatenate([ang(a, b, c), ang(b, c, a), ang(c, a, b)])


# ----------------------------------------------------------------------------- triangulate


def test_delaunay_3d_fills_the_convex_hull_and_reports(tmp_path, capsys):
    pts = np.random.default_rng(3).random((200, 3))
    src = _cloud(tmp_path, pts)
    out = tmp_path / "t.vtu"
    assert main(["triangulate", str(src), "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "Steiner points: 0" in text and "duplicates merged: 0" in text and "°" in text
    ug = io.read(out)
    assert set(ug.cell_types.tolist()) == {CellType.TETRA}
    t = ug.connectivity.reshape(-1, 4)
    p = ug.points.astype(np.float64)
    vol = np.einsum("ij,ij->i", p[t[:, 1]] - p[t[:, 0]], np.cross(p[t[:, 2]] - p[t[:, 0]], p[t[:, 3]] - p[t[:, 0]]))
    assert np.all(vol > 0)
    assert np.isclose(vol.sum() / 6, ConvexHull(pts.astype(np.float32).astype(np.float64)).volume, rtol=1e-5)


def test_voronoi_2d_cells_hold_the_points_nearest_their_site(tmp_path, capsys):
    pts = uniform_sites(80, seed=5)
    src = tmp_path / "s.xyz"
    io.write(src, PointCloud(np.c_[pts, np.full(80, 2.0)]))
    out = tmp_path / "v.vtu"
    assert main(["triangulate", str(src), "-o", str(out), "--method", "voronoi"]) == 0
    assert "unbounded cells" in capsys.readouterr().out
    ug = io.read(out)
    assert set(ug.cell_types.tolist()) == {CellType.POLYGON} and ug.n_cells == 80
    assert np.allclose(ug.points[:, 2], 2.0)
    site = ug.cell_data["site"]
    s32 = pts.astype(np.float32).astype(np.float64)
    for c in range(ug.n_cells):
        ring = ug.points[ug.connectivity[ug.offsets[c]:ug.offsets[c + 1]], :2].astype(np.float64)
        q = ring.mean(axis=0)                  # inside the convex cell
        assert np.argmin(np.linalg.norm(s32 - q, axis=1)) == site[c]


def test_voronoi_3d_cells_are_tet_fans_nearest_their_site(tmp_path, capsys):
    pts = np.random.default_rng(8).random((60, 3))
    src = _cloud(tmp_path, pts)
    out = tmp_path / "v3.vtu"
    assert main(["triangulate", str(src), "-o", str(out), "--method", "voronoi"]) == 0
    assert "bounded cells" in capsys.readouterr().out
    ug = io.read(out)
    assert set(ug.cell_types.tolist()) == {CellType.TETRA}
    t = ug.connectivity.reshape(-1, 4)
    p = ug.points.astype(np.float64)
    vol = np.einsum("ij,ij->i", p[t[:, 1]] - p[t[:, 0]], np.cross(p[t[:, 2]] - p[t[:, 0]], p[t[:, 3]] - p[t[:, 0]])) / 6
    site = ug.cell_data["site"]
    assert np.all(vol > 0)
    for k in np.unique(site):                  # the fans add up to the cell volume
        assert np.isclose(vol[site == k].sum(), ug.cell_data["volume"][site == k][0], rtol=1e-4)
    q = p[t].mean(axis=1)                      # tet centroids lie in their (convex) cell
    s32 = pts.astype(np.float32).astype(np.float64)
    d = np.linalg.norm(q[:, None] - s32[None], axis=2)
    assert np.array_equal(np.argmin(d, axis=1), site)


def test_voronoi_2d_cells_fill_the_given_box(tmp_path, capsys):
    pts = uniform_sites(50, seed=9)
    src = _cloud(tmp_path, np.c_[pts, np.zeros(50)])
    out = tmp_path / "v.vtu"
    assert main(["triangulate", str(src), "-o", str(out), "--method", "voronoi", "--bounds", "-1,-0.5,2,1.5"]) == 0
    ug = io.read(out)
    p = ug.points.astype(np.float64)
    assert np.allclose(p[:, :2].min(axis=0), [-1, -0.5], atol=1e-6) and np.allclose(p[:, :2].max(axis=0), [2, 1.5])
    area = 0.0
    for c in range(ug.n_cells):
        r = p[ug.connectivity[ug.offsets[c]:ug.offsets[c + 1]], :2]
        area += 0.5 * abs(np.dot(r[:, 0], np.roll(r[:, 1], -1)) - np.dot(r[:, 1], np.roll(r[:, 0], -1)))
    assert np.isclose(area, 3 * 2, rtol=1e-5)                 # the cells tile the box
    assert main(["triangulate", str(src), "-o", str(out), "--bounds", "0,0,1,1"]) == 1
    _one_line_error(capsys, "--bounds")


def test_voronoi_cells_are_refused_by_a_mesh_format_before_the_work(tmp_path, capsys):
    src = _cloud(tmp_path, np.random.default_rng(1).random((50, 3)))
    assert main(["triangulate", str(src), "-o", str(tmp_path / "v.ply"), "--method", "voronoi"]) == 1
    _one_line_error(capsys, ".vtu")


def test_duplicates_are_merged_and_counted(tmp_path, capsys):
    pts = np.random.default_rng(2).random((60, 3))
    pts = np.concatenate([pts, pts[:3]])
    src = _cloud(tmp_path, pts)
    assert main(["triangulate", str(src), "-o", str(tmp_path / "t.vtu")]) == 0
    assert "duplicates merged: 3" in capsys.readouterr().out
    assert io.read(tmp_path / "t.vtu").n_points == 60


def test_delaunay_2d_of_constant_z_and_of_dropped_z(tmp_path, capsys):
    pts = uniform_sites(300, seed=4)
    src = _cloud(tmp_path, np.c_[pts, np.zeros(300)])
    out = tmp_path / "t.ply"
    assert main(["triangulate", str(src), "-o", str(out)]) == 0
    text = capsys.readouterr().out
    m = io.read(out)
    hull = ConvexHull(pts)
    assert m.n_faces == 2 * 300 - 2 - len(hull.vertices)          # Euler: 2n - 2 - h triangles
    lo, hi = _angles(m.points, m.faces).min(), _angles(m.points, m.faces).max()
    assert f"{lo:.2f}°..{hi:.2f}°" in text
    bumpy = _cloud(tmp_path, np.c_[pts, np.random.default_rng(0).random(300)], name="b.ply")
    assert main(["triangulate", str(bumpy), "-o", str(tmp_path / "t2.ply"), "--dims", "2"]) == 0
    assert io.read(tmp_path / "t2.ply").n_faces == m.n_faces


def _write_poly(path, v, s, h):
    lines = [f"{len(v)} 2 0 0"] + [f"{i + 1} {float(x)!r} {float(y)!r}" for i, (x, y) in enumerate(v)]
    lines += [f"{len(s)} 0"] + [f"{i + 1} {a + 1} {b + 1}" for i, (a, b) in enumerate(s)]
    lines += [f"{len(h)}"] + [f"{i + 1} {float(x)!r} {float(y)!r}" for i, (x, y) in enumerate(h)]
    path.write_text("\n".join(lines) + "\n")


def test_quality_mesh_of_the_polygon_with_holes_meets_its_bounds(tmp_path, capsys):
    poly = tmp_path / "d.poly"
    v, s, h = polygon_with_holes()
    _write_poly(poly, v, s, h)
    out = tmp_path / "q.ply"
    assert main(["triangulate", str(poly), "-o", str(out), "--method", "quality", "--min-angle", "28",
                 "--max-area", "0.002"]) == 0
    text = capsys.readouterr().out
    assert "Steiner points:" in text and "Steiner points: 0;" not in text
    m = io.read(out)
    assert _angles(m.points, m.faces).min() >= 28 - 1e-3
    p = m.points.astype(np.float64)
    e1, e2 = p[m.faces[:, 1]] - p[m.faces[:, 0]], p[m.faces[:, 2]] - p[m.faces[:, 0]]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    assert area.max() <= 0.002 * (1 + 1e-6)
    # no triangle inside a hole: the hole markers lie in no triangle
    for q in h:
        bary = []
        for f in m.faces:
            a, b, c = p[f, :2]
            d = (b[1] - c[1]) * (a[0] - c[0]) + (c[0] - b[0]) * (a[1] - c[1])
            l1 = ((b[1] - c[1]) * (q[0] - c[0]) + (c[0] - b[0]) * (q[1] - c[1])) / d
            l2 = ((c[1] - a[1]) * (q[0] - c[0]) + (a[0] - c[0]) * (q[1] - c[1])) / d
            bary.append(min(l1, l2, 1 - l1 - l2))
        assert max(bary) < 0


def _inside(poly, q):
    x, y = q
    c = False
    for i in range(len(poly)):
        (x0, y0), (x1, y1) = poly[i], poly[(i + 1) % len(poly)]
        if (y0 > y) != (y1 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
            c = not c
    return c


def test_quality_mesh_of_points_inside_a_boundary_file(tmp_path, capsys):
    v, s, h = polygon_with_holes()
    poly = tmp_path / "b.poly"
    _write_poly(poly, v, s, h)
    outline, square, tri = v[0:7], v[7:11], v[11:14]
    pts = uniform_sites(400, seed=3)
    domain = np.array([_inside(outline, q) and not _inside(square, q) and not _inside(tri, q) for q in pts])
    src = _cloud(tmp_path, np.c_[pts, np.zeros(400)])
    out = tmp_path / "q.ply"
    assert main(["triangulate", str(src), "-o", str(out), "--method", "quality", "--boundary", str(poly),
                 "--min-angle", "20"]) == 0
    assert "Steiner points:" in capsys.readouterr().out
    m = io.read(out)
    p = m.points.astype(np.float64)
    used = np.unique(m.faces)
    cen = p[m.faces].mean(axis=1)[:, :2]
    assert all(_inside(outline, q) and not _inside(square, q) and not _inside(tri, q) for q in cen)
    have = {tuple(np.round(r, 5)) for r in p[used, :2]}
    want = {tuple(np.round(r, 5)) for r in pts.astype(np.float32).astype(np.float64)[domain]}
    assert want <= have                        # every site inside the domain is a vertex of the mesh
    assert _angles(m.points, m.faces).min() >= 20 - 1e-3


@pytest.mark.parametrize("argv, words", [
    (["--min-angle", "30"], ["--min-angle", "quality"]),
    (["--method", "quality", "--min-angle", "40"], ["[0, 33]"]),
    (["--method", "quality", "--dims", "3"], ["2-D"]),
    (["--max-area", "-1"], ["--max-area"]),
])
def test_triangulate_option_errors_are_one_line(tmp_path, capsys, argv, words):
    src = _sites_file(tmp_path)
    code = main(["triangulate", str(src), "-o", str(tmp_path / "x.vtu")] + argv)
    assert code in (1, 2)
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and all(w in err for w in words), err    # before any work


def test_triangulate_bad_points_are_one_line_errors(tmp_path, capsys):
    src = _cloud(tmp_path, np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.5]], float))
    assert main(["triangulate", str(src), "-o", str(tmp_path / "x.vtu"), "--dims", "3"]) == 1
    _one_line_error(capsys)
    flat = _cloud(tmp_path, np.c_[np.random.default_rng(0).random((20, 2)), np.zeros(20)], name="f.ply")
    assert main(["triangulate", str(flat), "-o", str(tmp_path / "x.vtu"), "--dims", "3"]) == 1
    _one_line_error(capsys)


# ----------------------------------------------------------------------------- voronoi raster


def _grid_xy(bounds, dims):
    x0, y0, x1, y1 = bounds
    nx, ny = dims
    gx, gy = np.meshgrid(x0 + np.arange(nx) * (x1 - x0) / (nx - 1), y0 + np.arange(ny) * (y1 - y0) / (ny - 1),
                         indexing="ij")
    return gx, gy


@pytest.mark.parametrize("metric", ["euclidean", "manhattan", "additive", "multiplicative"])
def test_voronoi_raster_labels_equal_brute_force(tmp_path, capsys, metric):
    rng = np.random.default_rng(7)
    s = rng.uniform(-1, 1, (12, 2))
    w = rng.uniform(0.5, 1.5, 12)
    src = _cloud(tmp_path, np.c_[s, np.zeros(12)], w=w.astype(np.float32))
    out = tmp_path / "l.vti"
    bounds, dims = (-1.0, -1.0, 1.0, 1.0), (41, 31)
    argv = ["voronoi", str(src), "-o", str(out), "--metric", metric, "--bounds", "-1,-1,1,1", "--dims", "41,31"]
    if metric in ("additive", "multiplicative"):
        argv += ["--weight", "w"]
    assert main(argv + ["--boundaries", str(tmp_path / "b.vtu")]) == 0
    img = io.read(out)
    lab = np.asarray(img.point_data["site"]).reshape(dims)
    gx, gy = _grid_xy(bounds, dims)
    s32 = s.astype(np.float32).astype(np.float64)
    dx, dy = gx[..., None] - s32[:, 0], gy[..., None] - s32[:, 1]
    w32 = w.astype(np.float32)
    d = {"euclidean": np.hypot(dx, dy), "manhattan": np.abs(dx) + np.abs(dy),
         "additive": np.hypot(dx, dy) - w32, "multiplicative": np.hypot(dx, dy) / w32}[metric]
    want = np.argmin(d, axis=-1)
    srt = np.sort(d, axis=-1)
    clear = srt[..., 1] - srt[..., 0] > 1e-6          # away from ties, where rounding may pick either
    assert np.array_equal(lab[clear], want[clear])
    assert io.read(tmp_path / "b.vtu").n_cells > 0


def test_voronoi_raster_option_errors(tmp_path, capsys):
    src = _sites_file(tmp_path)
    base = ["voronoi", str(src), "-o", str(tmp_path / "l.vti"), "--bounds", "-1,-1,1,1", "--dims", "10,10"]
    assert main(base + ["--metric", "additive"]) == 1
    _one_line_error(capsys, "--weight")
    assert main(base + ["--metric", "euclidean", "--weight", "weight"]) == 1
    _one_line_error(capsys, "--weight")
    assert main(base + ["--metric", "additive", "--weight", "nope"]) == 1
    _one_line_error(capsys, "nope")
    assert main(["voronoi", str(src), "-o", str(tmp_path / "l.ply"), "--bounds", "0,0,1,1", "--dims", "4,4"]) == 1
    _one_line_error(capsys, ".ply")
    assert main(["voronoi", str(src), "-o", str(tmp_path / "l.vti"), "--bounds", "1,0,0,1", "--dims", "4,4"]) == 2
    assert main(["voronoi", str(src), "-o", str(tmp_path / "l.vti"), "--bounds", "0,0,1,1", "--dims", "1,4"]) == 2


# ----------------------------------------------------------------------------- interpolate


def test_linear_interpolation_reproduces_linear_data_inside_the_hull(tmp_path, capsys):
    s = np.random.default_rng(11).uniform(-2, 2, (200, 2))
    f = 2 * s[:, 0] - 3 * s[:, 1] + 1
    src = _cloud(tmp_path, np.c_[s, np.zeros(200)], f=f.astype(np.float64))
    out, hf = tmp_path / "g.vti", tmp_path / "h.ply"
    assert main(["interpolate", str(src), "--scalar", "f", "--method", "linear", "-o", str(out),
                 "--bounds", "-2.5,-2.5,2.5,2.5", "--dims", "26,21", "--height-field", str(hf)]) == 0
    assert "grid points defined" in capsys.readouterr().out
    img = io.read(out)
    v = np.asarray(img.point_data["f"]).reshape(26, 21)
    ok = np.asarray(img.point_data["valid"]).reshape(26, 21).astype(bool)
    gx, gy = _grid_xy((-2.5, -2.5, 2.5, 2.5), (26, 21))
    assert ok.any() and not ok.all()           # the corners lie outside the points' hull
    assert np.allclose(v[ok], (2 * gx - 3 * gy + 1)[ok], atol=1e-4)
    assert np.all(np.isnan(v[~ok]))
    m = io.read(hf)
    p = m.points.astype(np.float64)
    assert np.allclose(p[:, 2], 2 * p[:, 0] - 3 * p[:, 1] + 1, atol=1e-3)


def test_nearest_interpolation_takes_the_nearest_site_everywhere(tmp_path, capsys):
    s = np.random.default_rng(12).random((30, 2))
    f = np.arange(30, dtype=np.float64)
    src = _cloud(tmp_path, np.c_[s, np.zeros(30)], f=f)
    out = tmp_path / "g.vti"
    assert main(["interpolate", str(src), "--scalar", "f", "--method", "nearest", "-o", str(out),
                 "--bounds", "0,0,1,1", "--dims", "17,17"]) == 0
    v = np.asarray(io.read(out).point_data["f"]).reshape(17, 17)
    gx, gy = _grid_xy((0, 0, 1, 1), (17, 17))
    s32 = s.astype(np.float32).astype(np.float64)
    d = np.hypot(gx[..., None] - s32[:, 0], gy[..., None] - s32[:, 1])
    srt = np.sort(d, axis=-1)
    clear = srt[..., 1] - srt[..., 0] > 1e-6
    assert np.array_equal(v[clear], np.argmin(d, axis=-1)[clear].astype(float))


def test_interpolate_option_errors(tmp_path, capsys):
    src = _sites_file(tmp_path)
    base = ["interpolate", str(src), "-o", str(tmp_path / "g.vti"), "--dims", "8,8"]
    assert main(base + ["--scalar", "franke", "--method", "linear", "--kernel", "gaussian"]) == 1
    _one_line_error(capsys, "--kernel", "rbf")
    assert main(base + ["--scalar", "nope"]) == 1
    _one_line_error(capsys, "nope")
    assert main(["interpolate", str(src), "-o", str(tmp_path / "g.ply"), "--dims", "8,8", "--scalar", "franke"]) == 1
    _one_line_error(capsys, ".ply")


# ----------------------------------------------------------------------------- real data


def test_range_scan_as_a_2_5d_surface_and_a_height_map(tmp_path, capsys, shared_data):
    scan = shared_data / "bun045.ply"
    src = io.read(scan)
    p = src.points.astype(np.float64)
    out = tmp_path / "scan.ply"
    assert main(["triangulate", str(scan), "-o", str(out), "--dims", "2", "--keep-z"]) == 0
    m = io.read(out)
    n = len(np.unique(p[:, :2], axis=0))
    assert m.n_points == n and m.n_faces == 2 * n - 2 - len(ConvexHull(np.unique(p[:, :2], axis=0)).vertices)
    key = {tuple(r[:2]): r[2] for r in p}
    q = m.points.astype(np.float64)
    assert all(key[tuple(r[:2])] == r[2] for r in q[:500])     # vertices keep their scan depth
    grid, hf = tmp_path / "z.vti", tmp_path / "z.ply"
    assert main(["interpolate", str(scan), "--scalar", "z", "--method", "linear", "-o", str(grid), "--dims", "60,60",
                 "--height-field", str(hf)]) == 0
    img = io.read(grid)
    v = img.flat(np.asarray(img.point_data["z"]))
    ok = np.isfinite(v)
    assert ok.mean() > 0.5 and v[ok].min() >= p[:, 2].min() - 1e-6 and v[ok].max() <= p[:, 2].max() + 1e-6
    assert "z_value" in io.read(hf).point_data


def test_keep_z_needs_delaunay_with_dims_2(tmp_path, capsys):
    src = _sites_file(tmp_path)
    assert main(["triangulate", str(src), "-o", str(tmp_path / "x.ply"), "--keep-z"]) == 1
    _one_line_error(capsys, "--keep-z")

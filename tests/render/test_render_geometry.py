"""Render geometry without GL: what each mode draws (splats, triangles, line cells, volume slices), only
the estimates a mode needs, estimates computed once per dataset, grid boundaries, cell scalars on points,
edges, time steps, slice quads and coloring. This module imports no GL."""
import gc
import subprocess
import sys
import weakref

import numpy as np
import pytest
from scipy.spatial import cKDTree

from splatview.algorithms.core.datasets import ImageData, PointCloud, TriangleMesh, UnstructuredGrid
from splatview.app import render_geometry as rg
from splatview.app.scene import Layer, RenderSettings
from splatview.assets.surfaces import sphere_cloud
from splatview.shaders import ColorMode, load


def _bare_cloud(n=2000, seed=0):
    return sphere_cloud(n, seed=seed).replace(normals=None)


@pytest.fixture
def calls(monkeypatch):
    """Counts calls of the k-NN estimators render_geometry uses (they still run)."""
    counts = {"pca_normals": 0, "knn_radii": 0, "normals_and_radii": 0}
    for name in counts:
        real = getattr(rg, name)

        def wrap(*a, _real=real, _name=name, **kw):
            counts[_name] += 1
            return _real(*a, **kw)
        monkeypatch.setattr(rg, name, wrap)
    return counts


def test_module_imports_no_gl():
    code = "import sys, splatview.app.render_geometry; print('moderngl' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"


def test_unlit_points_estimate_nothing(calls):
    """A cloud without normals or radii in points mode, unlit: drawn from its points at once."""
    ds = _bare_cloud()
    geo = rg.render_geometry(Layer("c", ds), RenderSettings(mode="points", lighting=False))
    s = geo.splats
    assert s.normals is None and s.radii is None
    assert np.array_equal(s.points, ds.points)
    assert calls == {"pca_normals": 0, "knn_radii": 0, "normals_and_radii": 0}


def test_lit_points_estimate_normals_only_and_disc_reuses_them(calls):
    ds = _bare_cloud(seed=1)
    lit = rg.render_geometry(Layer("c", ds), RenderSettings(mode="points", lighting=True)).splats
    assert lit.radii is None and calls["pca_normals"] == 1 and calls["knn_radii"] == 0
    # estimated normals of a unit sphere point along the position
    assert np.median(np.abs(np.einsum("ij,ij->i", lit.normals, ds.points))) > 0.99
    disc = rg.render_geometry(Layer("c", ds), RenderSettings(mode="disc")).splats
    assert calls == {"pca_normals": 1, "knn_radii": 1, "normals_and_radii": 0}
    assert disc.normals is lit.normals


def test_splat_estimate_runs_once_for_redraws_and_mode_switches(calls):
    """Disc, Gaussian, sphere and lit points of one cloud, twice each: one KD-tree estimate in all; the
    radii are the distance to the k-th nearest neighbour (checked with an independent KD-tree)."""
    ds = _bare_cloud(seed=2)
    ly = Layer("c", ds)
    k = 7
    out = []
    for _ in range(2):
        for mode in ("disc", "gaussian", "sphere", "points"):
            out.append(rg.render_geometry(ly, RenderSettings(mode=mode, splat_k=k)).splats)
    assert calls == {"pca_normals": 0, "knn_radii": 0, "normals_and_radii": 1}
    d, _ = cKDTree(ds.points.astype(np.float64)).query(ds.points.astype(np.float64), k=k + 1)
    assert np.allclose(out[0].radii, d[:, k], rtol=1e-5)
    assert out[2].normals is None                     # sphere mode uses no normals
    # another k: radii again, normals kept
    rg.render_geometry(ly, RenderSettings(mode="disc", splat_k=k + 3))
    assert calls == {"pca_normals": 0, "knn_radii": 1, "normals_and_radii": 1}


def test_estimates_live_with_the_dataset_and_are_freed_with_it():
    ds = _bare_cloud(500, seed=3)
    ly = Layer("c", ds)
    rg.render_geometry(ly, RenderSettings(mode="disc"))
    est = ds.cached("render_estimates", dict)
    assert "normals" in est and any(isinstance(k, tuple) and k[0] == "radii" for k in est)
    probe = weakref.ref(est["normals"])
    del ds, ly, est
    gc.collect()
    assert probe() is None


def test_stored_normals_and_radii_are_kept(calls):
    ds = sphere_cloud(800, seed=4)
    ds = ds.replace(radii=np.full(ds.n_points, 0.02, np.float32))
    s = rg.render_geometry(Layer("c", ds), RenderSettings(mode="gaussian")).splats
    assert np.array_equal(s.normals, ds.normals) and np.all(s.radii == np.float32(0.02))
    assert sum(calls.values()) == 0
    assert s.median_radius == pytest.approx(0.02) and s.max_radius == pytest.approx(0.02)


def test_geometry_key_follows_what_the_mode_needs():
    """The key changes when a mode needs another estimate, not for a lighting toggle that needs none."""
    ly = Layer("c", _bare_cloud(100))
    key = lambda **kw: rg.geometry_key(ly, RenderSettings(**kw), rg.draw_mode(ly, RenderSettings(**kw)))
    assert key(mode="points", lighting=False) != key(mode="points", lighting=True)
    assert key(mode="disc") == key(mode="gaussian")
    stored = Layer("s", sphere_cloud(100))
    skey = lambda **kw: rg.geometry_key(stored, RenderSettings(**kw), rg.Mode(kw["mode"]))
    assert skey(mode="points", lighting=False) == skey(mode="points", lighting=True)


def test_grid_boundary_surface_covers_the_six_faces_with_the_scalar():
    """A 3x4x5 brick: 2*(3*4 + 2*4 + 2*3) quads = 52 quads = 104 triangles, every vertex on the
    boundary, the point scalar f = x + 2y + 3z carried to the surface's points."""
    im = ImageData((3, 4, 5), origin=(0, 0, 0), spacing=(1, 1, 1))
    x, y, z = np.meshgrid(np.arange(3), np.arange(4), np.arange(5), indexing="ij")
    im = im.replace(point_data={"f": (x + 2 * y + 3 * z).astype(np.float32)})
    surf = rg.grid_boundary_surface(im)
    assert surf.n_faces == 104
    p = surf.points
    on = (p == 0).any(axis=1) | (p[:, 0] == 2) | (p[:, 1] == 3) | (p[:, 2] == 4)
    assert on.all()
    assert np.allclose(surf.point_data["f"], p[:, 0] + 2 * p[:, 1] + 3 * p[:, 2])
    geo = rg.render_geometry(Layer("g", im, volume_style="surface"), RenderSettings())
    assert geo.mode is rg.Mode.SURFACE and geo.triangles.count == 104 and geo.scalar_name == "f"
    assert geo.scalar_range == (0.0, 2 + 6 + 12.0)


def test_cell_scalar_is_averaged_onto_the_points():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], float)
    ug = UnstructuredGrid.from_cells(pts, {"tetra": [[0, 1, 2, 3], [1, 2, 3, 4]]},
                                     cell_data={"c": np.array([0.0, 10.0])})
    assert rg.cell_to_point(ug, "c").tolist() == [0.0, 5.0, 5.0, 5.0, 10.0]
    s = rg.render_geometry(Layer("u", ug), RenderSettings(mode="points", lighting=False, scalar="c")).splats
    assert s.scalars.tolist() == [0.0, 5.0, 5.0, 5.0, 10.0]


def test_mesh_edges_of_a_cube_satisfy_euler():
    v = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    faces = [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
             [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]
    e = rg.mesh_edges(np.array(faces))
    assert e.shape == (18, 2) and (e[:, 0] < e[:, 1]).all()
    assert len(v) - len(e) + len(faces) == 2
    geo = rg.render_geometry(Layer("m", TriangleMesh(v, faces)), RenderSettings())
    assert np.array_equal(geo.triangles.edges, e)


def test_cell_scalar_mesh_is_unindexed_with_smooth_normals():
    from splatview.assets.surfaces import sphere_mesh
    m = sphere_mesh(1)
    vals = np.arange(m.n_faces, dtype=np.float32)
    geo = rg.render_geometry(Layer("m", m.replace(cell_data={"v": vals})), RenderSettings(scalar="v"))
    t = geo.triangles
    assert len(t.points) == 3 * m.n_faces and t.faces.tolist() == np.arange(3 * m.n_faces).reshape(-1, 3).tolist()
    assert np.array_equal(t.scalars, np.repeat(vals, 3))
    assert np.allclose(t.normals, m.vertex_normals()[m.faces.reshape(-1)])
    assert geo.scalar_range == (0.0, m.n_faces - 1.0)


def test_line_and_vertex_cells_become_unlit_line_cells():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], float)
    ug = UnstructuredGrid.from_cells(pts, {"line": [[0, 1], [1, 2]], "vertex": [[3], [4]]},
                                     cell_data={"c": np.arange(4.0)})
    geo = rg.render_geometry(Layer("u", ug, scalar="c"), RenderSettings())
    ln = geo.lines
    assert (ln.n_line_vertices, ln.n_vertices) == (4, 2)
    assert np.array_equal(ln.points, pts[[0, 1, 1, 2, 3, 4]])
    assert ln.scalars.tolist() == [0, 0, 1, 1, 2, 3]
    assert geo.triangles.count == 0


def test_time_step_is_drawn():
    im = ImageData((4, 4, 4), point_data={"f": np.stack([np.zeros((4, 4, 4)), np.ones((4, 4, 4))], axis=3)},
                   times=[0.0, 1.0])
    for t in (0, 1):
        vol = rg.render_geometry(Layer("v", im, time_index=t), RenderSettings()).volume.volume
        assert vol.shape == (4, 4, 4) and np.all(vol == t)
        surf = rg.render_geometry(Layer("v", im, time_index=t), RenderSettings(volume_style="surface"))
        assert np.all(surf.triangles.scalars == t)


def test_slice_quads_sit_at_their_fractions():
    im = ImageData((5, 5, 9), origin=(-1, -2, 0), spacing=(0.5, 1.0, 0.25), point_data={"f": np.zeros((5, 5, 9))})
    vol = rg.render_geometry(Layer("v", im), RenderSettings()).volume
    quads, n = rg.slice_quads(vol, (0.25, 0.5, 1.5), (True, False, True))
    assert n == 12 and not quads[12:].any()
    assert np.allclose(quads[:6, 0], -1 + 0.25 * 2.0)          # the x slice at a quarter of [-1, 1]
    assert np.allclose(quads[6:12, 2], 2.0)                     # z clamped to the far end
    tex = quads[:12, 3:]
    assert (tex > 0).all() and (tex < 1).all()                  # texel centres, never the texture's border


def test_coloring_precedence():
    cloud = sphere_cloud(50).replace(colors=np.full((50, 3), 200, np.uint8), point_data={"s": np.arange(50.0)})
    st = RenderSettings(scalar="s")
    ly = Layer("c", cloud)
    geo = rg.render_geometry(ly, st, rg.Mode.POINTS)
    shared = rg.shared_scalar_ranges([(ly, geo)], st)
    assert rg.coloring(ly, geo, st, shared).mode is ColorMode.SCALAR
    assert rg.coloring(ly, geo, st.copy(color=(1, 0, 0)), {}).color == (1.0, 0.0, 0.0, 1.0)
    plain = rg.render_geometry(ly, RenderSettings(), rg.Mode.POINTS)
    assert rg.coloring(ly, plain, RenderSettings(), {}).mode is ColorMode.ELEMENT
    bare = Layer("b", sphere_cloud(50))
    c = rg.coloring(bare, rg.render_geometry(bare, RenderSettings(), rg.Mode.POINTS), RenderSettings(), {}, 1)
    assert c.mode is ColorMode.UNIFORM and c.color[:3] == pytest.approx(rg.PALETTE[1])


def test_shared_ranges_union_layers_colored_by_one_scalar():
    a = PointCloud(np.zeros((2, 3)), point_data={"s": np.array([0.0, 1.0])})
    b = PointCloud(np.ones((2, 3)), point_data={"s": np.array([5.0, 10.0])})
    st = RenderSettings(scalar="s", mode="points")
    la, lb, own = Layer("a", a), Layer("b", b), Layer("o", b, scalar_range=(6.0, 7.0))
    items = [(ly, rg.render_geometry(ly, st)) for ly in (la, lb, own)]
    shared = rg.shared_scalar_ranges(items, st)
    assert shared == {"s": (0.0, 10.0)}
    assert rg.color_range(own, items[2][1], st, shared) == (6.0, 7.0)
    assert rg.legend(items, st, shared) == ("viridis", (0.0, 10.0), "s")


def test_color_modes_reach_glsl_by_name():
    """The shaders compare u_color_mode with the injected names only, whose values are the enum's."""
    import re
    src = load("points.vert")
    for m in ColorMode:
        assert f"#define COLOR_MODE_{m.name} {int(m)}\n" in src
    assert "u_color_mode ==" in src and not re.search(r"u_color_mode\s*==\s*\d", src)

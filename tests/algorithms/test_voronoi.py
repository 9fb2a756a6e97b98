"""Voronoi diagrams: duality with the Delaunay triangulation (vertices are circumcentres, edges are
perpendicular to Delaunay edges), cells as convex counter-clockwise polygons tiling the box, each cell
holding exactly the points nearest to its site (brute force), degenerate sites (duplicates, collinear,
1-2 sites, cocircular lattices), nearest-site ties, 3-D cells and their volumes."""
import numpy as np
import pytest
from scipy.spatial import Delaunay

from splatview.algorithms.core.datasets import DatasetError
from splatview.algorithms.triangulate.voronoi import circumcenters, nearest_site, voronoi_2d_arrays, voronoi_edges


def _sites(n, seed=0):
    return np.random.default_rng(seed).random((n, 2))


def _box_area(b):
    return (b[2] - b[0]) * (b[3] - b[1])


def _on_box(xy, b, tol):
    return ((np.abs(xy[:, 0] - b[0]) < tol) | (np.abs(xy[:, 0] - b[2]) < tol) | (np.abs(xy[:, 1] - b[1]) < tol)
            | (np.abs(xy[:, 1] - b[3]) < tol))


def _brute_dists(sites, q):
    return np.sqrt(((q[:, None, :] - sites[None, :, :]) ** 2).sum(axis=2))


def test_circumcenters_are_equidistant_from_the_simplex_vertices_in_2d_and_3d():
    rng = np.random.default_rng(1)
    for d in (2, 3):
        p = rng.random((40, d))
        s = Delaunay(p).simplices
        c = circumcenters(p, s)
        r = np.linalg.norm(p[s] - c[:, None, :], axis=2)
        assert np.allclose(r, r[:, :1], rtol=1e-9, atol=1e-12)
        # against a linear solve written out here: 2 (p_k - p_0) . c = |p_k|^2 - |p_0|^2
        a = 2 * (p[s[:, 1:]] - p[s[:, :1]])
        rhs = (p[s[:, 1:]] ** 2).sum(axis=2) - (p[s[:, :1]] ** 2).sum(axis=2)
        assert np.allclose(c, np.linalg.solve(a, rhs[..., None])[..., 0], atol=1e-9)


def test_voronoi_vertices_inside_the_box_are_delaunay_circumcentres():
    p = _sites(200)
    v = voronoi_2d_arrays(p, bounds=(-1, -1, 2, 2))
    inner = v.vertices[~_on_box(v.vertices, v.bounds, 1e-9)]
    cc = circumcenters(p, Delaunay(p).simplices)
    cc = cc[(cc > -1).all(axis=1) & (cc < 2).all(axis=1)]
    d = np.linalg.norm(inner[:, None] - cc[None], axis=2).min(axis=1)
    assert len(inner) > 300 and d.max() < 1e-9
    # and every circumcentre inside the box is a vertex of the diagram (shared, once)
    d2 = np.linalg.norm(cc[:, None] - inner[None], axis=2).min(axis=1)
    assert d2.max() < 1e-9 and len(inner) == len(cc)


def test_every_polygon_vertex_is_equidistant_from_three_sites_or_two_on_the_box():
    p = _sites(150, seed=2)
    v = voronoi_2d_arrays(p)
    d = np.sort(_brute_dists(p, v.vertices), axis=1)
    on_box = _on_box(v.vertices, v.bounds, 1e-12)
    corner = on_box & (np.abs(v.vertices[:, 0] - v.bounds[[0, 2]][:, None]).min(axis=0) < 1e-12) \
        & (np.abs(v.vertices[:, 1] - v.bounds[[1, 3]][:, None]).min(axis=0) < 1e-12)
    assert np.all(d[~on_box, 2] - d[~on_box, 0] < 1e-9)
    assert np.all(d[on_box & ~corner, 1] - d[on_box & ~corner, 0] < 1e-9)
    assert corner.sum() == 4


def test_voronoi_edges_are_perpendicular_to_delaunay_edges_and_rays_point_outward():
    p = _sites(100, seed=3)
    tri = Delaunay(p)
    ve = voronoi_edges(tri)
    e = p[ve.edges[:, 1]] - p[ve.edges[:, 0]]
    inner = ~ve.hull
    seg = ve.end[inner] - ve.start[inner]
    cos = np.abs((seg * e[inner]).sum(1)) / (np.linalg.norm(seg, axis=1) * np.linalg.norm(e[inner], axis=1) + 1e-300)
    assert np.all((cos < 1e-7) | (np.linalg.norm(seg, axis=1) < 1e-12))
    assert np.allclose((ve.ray[ve.hull] * e[ve.hull]).sum(1), 0, atol=1e-12)
    # hull rays leave the hull: points far along them are outside the convex hull
    far = ve.start[ve.hull] + 10 * ve.ray[ve.hull]
    assert np.all(tri.find_simplex(far) < 0)
    # both ends of each edge are equidistant from the edge's two sites
    for pt in (ve.start, ve.end[inner]):
        idx = ve.edges if pt is ve.start else ve.edges[inner]
        assert np.allclose(np.linalg.norm(pt - p[idx[:, 0]], axis=1), np.linalg.norm(pt - p[idx[:, 1]], axis=1))
    # Euler: E = 3 V - 3 - h edges for V sites with h on the hull
    assert len(ve.edges) == 3 * len(p) - 3 - ve.hull.sum()


def test_cells_are_convex_counter_clockwise_and_tile_the_box():
    p = _sites(300, seed=4)
    for bounds in (None, (0.2, 0.1, 0.9, 0.7)):
        v = voronoi_2d_arrays(p, bounds)
        for k in range(len(v.sites)):
            c = v.cell(k)
            if len(c) == 0:
                continue
            a, b = np.roll(c, -1, axis=0) - c, np.roll(c, -2, axis=0) - np.roll(c, -1, axis=0)
            cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
            assert np.all(cross > -1e-12), k
            assert v.area[k] > 0
        assert np.isclose(v.area.sum(), _box_area(v.bounds), rtol=1e-12)
        if bounds is not None:
            assert (np.diff(v.offsets) == 0).sum() > 100       # sites outside the small box: empty cells


def _inside_convex(poly, q):
    a = poly
    b = np.roll(poly, -1, axis=0)
    cross = (b[:, 0] - a[:, 0]) * (q[:, None, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (q[:, None, 0] - a[:, 0])
    return (cross > 0).all(axis=1)


def test_a_random_point_inside_cell_i_has_nearest_site_i():
    p = _sites(120, seed=5)
    v = voronoi_2d_arrays(p)
    rng = np.random.default_rng(6)
    b = v.bounds
    q = np.column_stack([rng.uniform(b[0], b[2], 20000), rng.uniform(b[1], b[3], 20000)])
    truth = np.argmin(_brute_dists(p, q), axis=1)
    cell = np.full(len(q), -1)
    for k in range(len(v.sites)):
        inside = _inside_convex(v.cell(k), q)
        assert not (inside & (cell >= 0)).any()           # cells do not overlap
        cell[inside] = k
    found = cell >= 0
    assert found.mean() > 0.999                           # only points on an edge (measure zero) are missed
    assert np.array_equal(v.point_index[cell[found]], truth[found])


def test_nearest_site_equals_brute_force_and_ties_go_to_the_lower_index():
    p = _sites(500, seed=7)
    q = np.random.default_rng(8).random((3000, 2))
    idx, dist = nearest_site(p, q)
    d = _brute_dists(p, q)
    assert np.array_equal(idx, np.argmin(d, axis=1))
    assert np.allclose(dist, d.min(axis=1))
    # a symmetric configuration: the square's centre is equidistant from all four corners, edge
    # midpoints from two; the lower index wins whatever order the sites come in
    sq = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0], [5.0, 5.0]])
    idx, dist = nearest_site(sq, [[0.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
    assert idx.tolist() == [0, 0, 1, 2] and np.allclose(dist, [np.sqrt(2), 1, 1, 1])
    many = np.column_stack([np.cos(np.arange(12) * np.pi / 6), np.sin(np.arange(12) * np.pi / 6)]) * 4.0
    perm = np.random.default_rng(9).permutation(12)
    idx, _ = nearest_site(np.round(many[perm], 12), [[0.0, 0.0]])     # 12 (nearly) tied sites, more than k
    d = np.sqrt((np.round(many[perm], 12) ** 2).sum(axis=1))
    assert idx[0] == np.flatnonzero(d == d.min()).min()


def test_duplicates_are_merged_and_reported():
    p = _sites(30, seed=10)
    dup = np.concatenate([p, p[[3, 7, 7]]])
    v = voronoi_2d_arrays(dup)
    assert v.n_duplicates == 3 and len(v.sites) == 30
    assert v.inverse[30] == v.inverse[3] and v.inverse[31] == v.inverse[32] == v.inverse[7]
    assert np.allclose(v.area, voronoi_2d_arrays(p, v.bounds).area)


def test_one_two_and_collinear_sites_give_the_box_halves_and_strips():
    v = voronoi_2d_arrays([[0.5, 0.5]], bounds=(0, 0, 1, 1))
    assert np.allclose(v.area, [1.0]) and v.unbounded.all()
    v = voronoi_2d_arrays([[0.25, 0.5], [0.5, 0.5]], bounds=(0, 0, 1, 1))
    assert np.allclose(v.area, [0.375, 0.625]) and v.unbounded.all()           # bisector x = 0.375
    x = np.array([0.0, 1.0, 3.0, 6.0])
    v = voronoi_2d_arrays(np.column_stack([x, 2 * x]), bounds=(-10, -10, 20, 20))   # on the line y = 2 x
    assert v.unbounded.all() and np.isclose(v.area.sum(), 900)
    rng = np.random.default_rng(11)
    q = np.column_stack([rng.uniform(-10, 20, 5000), rng.uniform(-10, 20, 5000)])
    truth = np.argmin(_brute_dists(np.column_stack([x, 2 * x]), q), axis=1)
    for k in range(4):
        assert np.array_equal(_inside_convex(v.cell(k), q), truth == k) or \
            (_inside_convex(v.cell(k), q) != (truth == k)).sum() <= 2


def test_cocircular_lattice_gives_unit_squares_with_shared_vertices():
    g = np.stack(np.meshgrid(np.arange(6.0), np.arange(6.0), indexing="ij"), -1).reshape(-1, 2)
    v = voronoi_2d_arrays(g, bounds=(-0.5, -0.5, 5.5, 5.5))
    assert np.allclose(v.area, 1.0)
    assert np.all(np.diff(v.offsets) == 4)                 # no duplicated corners left in a cell
    assert len(np.unique(np.round(v.vertices, 9), axis=0)) == 49 == len(v.vertices)


def test_bad_input_raises_one_line_errors():
    with pytest.raises(DatasetError, match="at least 1"):
        voronoi_2d_arrays(np.zeros((0, 2)))
    with pytest.raises(DatasetError, match="non-finite"):
        voronoi_2d_arrays([[0, 0], [1, np.nan], [0, 1]])
    with pytest.raises(DatasetError, match="x0 < x1"):
        voronoi_2d_arrays(_sites(5), bounds=(1, 0, 0, 1))
    with pytest.raises(DatasetError, match="four"):
        voronoi_2d_arrays(_sites(5), bounds=(0, 0, 1))
    with pytest.raises(DatasetError, match="shape"):
        voronoi_2d_arrays(np.zeros((4, 4)))


def test_voronoi_2d_dataset_has_polygon_cells_with_site_area_and_unbounded():
    from splatview.algorithms.core.datasets import CellType, PointCloud
    from splatview.algorithms.triangulate.voronoi import voronoi_2d
    if not hasattr(CellType, "POLYGON"):
        pytest.skip("the data model has no polygon cells yet")
    p = _sites(40, seed=12)
    pts = np.column_stack([p, np.full(40, 2.5)])
    ds = PointCloud(np.concatenate([pts, pts[:1]]), point_data={"h": np.arange(41.0)})
    g = voronoi_2d(ds, bounds=(0, 0, 1, 1))
    assert g.n_cells == 40 and np.all(g.cell_types == CellType.POLYGON)
    assert np.allclose(g.points[:, 2], 2.5)
    assert sorted(g.cell_data["site"].tolist()) == list(range(40))
    assert np.allclose(g.cell_data["h"], g.cell_data["site"])          # the site's attribute on its cell
    assert np.isclose(g.cell_data["area"].sum(), 1.0)
    # a polygon's shoelace area from the grid's own connectivity equals its area attribute
    for c in range(g.n_cells):
        xy = g.points[g.connectivity[g.offsets[c]:g.offsets[c + 1]], :2].astype(np.float64)
        a = 0.5 * np.sum(xy[:, 0] * np.roll(xy[:, 1], -1) - np.roll(xy[:, 0], -1) * xy[:, 1])
        assert np.isclose(a, g.cell_data["area"][c], rtol=1e-5, atol=1e-7)
    hull = set(Delaunay(p).convex_hull.ravel().tolist())
    assert set(np.flatnonzero(g.cell_data["unbounded"]).tolist()) == \
        {i for i, s in enumerate(g.cell_data["site"]) if s in hull}
    with pytest.raises(DatasetError, match="dims=2"):
        voronoi_2d(PointCloud(np.random.default_rng(0).random((10, 3))))


# ----------------------------------------------------------------------------- 3-D
def _jittered_lattice(n=6, jitter=0.15, seed=13):
    g = np.stack(np.meshgrid(*[np.arange(float(n))] * 3, indexing="ij"), -1).reshape(-1, 3)
    return g + np.random.default_rng(seed).uniform(-jitter, jitter, g.shape)


def test_3d_cells_are_those_of_interior_sites_with_vertices_equidistant_from_four_sites():
    from splatview.algorithms.triangulate.voronoi import voronoi_3d_arrays
    p = _jittered_lattice()
    v = voronoi_3d_arrays(p)
    hull = set(Delaunay(p).convex_hull.ravel().tolist())
    assert set(v.point_index[v.cells].tolist()) == set(range(len(p))) - hull
    d = np.sort(np.sqrt(((v.vertices[:, None] - p[None]) ** 2).sum(2)), axis=1)
    assert np.all(d[:, 3] - d[:, 0] < 1e-9)                 # a circumcentre: 4 sites at the same, least distance
    # each face lies on the bisector of its cell's site and the neighbour across it, normal pointing there
    for f in range(0, len(v.face_cell), 7):
        poly = v.vertices[v.face_indices[v.face_offsets[f]:v.face_offsets[f + 1]]]
        si, sj = p[v.point_index[v.cells[v.face_cell[f]]]], p[v.point_index[v.face_site[f]]]
        assert np.allclose(np.linalg.norm(poly - si, axis=1), np.linalg.norm(poly - sj, axis=1))
        n = np.cross(poly[1] - poly[0], poly[2] - poly[0])
        assert np.dot(n, sj - si) > 0


def _cube_in_sphere(n=150, m=300, seed=14):
    """Random sites in the unit cube inside a shell of sites on a sphere (the hull): bounded, compact cells."""
    k = np.arange(m) + 0.5
    phi, theta = np.arccos(1 - 2 * k / m), np.pi * (1 + 5 ** 0.5) * k
    shell = 0.5 + 1.2 * np.column_stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)])
    return np.concatenate([np.random.default_rng(seed).random((n, 3)), shell])


def test_3d_interior_cell_volumes_sum_to_the_volume_of_their_union():
    from splatview.algorithms.triangulate.voronoi import voronoi_3d_arrays
    p = _cube_in_sphere()
    v = voronoi_3d_arrays(p)
    assert set(v.point_index[v.cells].tolist()) == set(range(150))
    assert np.all(v.volume > 0)
    # the union of the bounded cells is where the nearest site is one of theirs: Monte Carlo over the box
    lo, hi = v.vertices.min(axis=0), v.vertices.max(axis=0)
    q = np.random.default_rng(14).uniform(lo, hi, (300000, 3))
    idx, _ = nearest_site(p, q)
    inner = np.zeros(len(p), bool)
    inner[v.point_index[v.cells]] = True
    frac = inner[idx].mean()
    union = frac * np.prod(hi - lo)
    sigma = np.sqrt(frac * (1 - frac) / len(q)) * np.prod(hi - lo)
    assert abs(v.volume.sum() - union) < 4 * sigma
    # per cell too, for a few cells
    for c in range(0, len(v.cells), 9):
        share = (idx == v.point_index[v.cells[c]]).mean() * np.prod(hi - lo)
        assert abs(share - v.volume[c]) < 5 * np.sqrt(v.volume[c] / np.prod(hi - lo) / len(q)) * np.prod(hi - lo)


def test_3d_lattice_gives_unit_cube_cells():
    from splatview.algorithms.triangulate.voronoi import voronoi_3d_arrays
    g = np.stack(np.meshgrid(*[np.arange(5.0)] * 3, indexing="ij"), -1).reshape(-1, 3)
    v = voronoi_3d_arrays(g)
    assert len(v.cells) == 27 and np.allclose(v.volume, 1.0)
    assert np.all(np.diff(v.cell_faces) == 6) and np.all(np.diff(v.face_offsets) == 4)
    for c in range(27):
        f0, f1 = v.cell_faces[c], v.cell_faces[c + 1]
        corners = v.vertices[np.unique(v.face_indices[v.face_offsets[f0]:v.face_offsets[f1]])]
        assert len(corners) == 8
        assert np.allclose(np.abs(corners - g[v.cells[c]]), 0.5)


def test_voronoi_3d_grid_tetrahedra_fill_each_cell_with_its_volume():
    from splatview.algorithms.core.datasets import CellType, PointCloud
    from splatview.algorithms.triangulate.voronoi import voronoi_3d, voronoi_3d_arrays
    p = _jittered_lattice(5, seed=15)
    ds = PointCloud(p, point_data={"id": np.arange(len(p), dtype=np.float64)})
    ug = voronoi_3d(ds)
    assert np.all(ug.cell_types == CellType.TETRA)
    t = ug.connectivity.reshape(-1, 4)
    x = ug.points.astype(np.float64)
    a, b, c = (x[t[:, j]] - x[t[:, 0]] for j in (1, 2, 3))
    vol = np.einsum("ij,ij->i", np.cross(a, b), c) / 6
    assert np.all(vol > 0)                                         # positively oriented
    site = ug.cell_data["site"]
    assert np.allclose(ug.cell_data["id"], site)
    assert np.allclose(x[t[:, 0]], p[site], atol=1e-5)            # the fan's apex is the cell's site
    sums = np.bincount(site, weights=vol, minlength=len(p))
    ref = voronoi_3d_arrays(ds.points)          # the dataset keeps float32 sites
    assert np.allclose(sums[ref.point_index[ref.cells]], ref.volume, rtol=1e-4)
    per = np.zeros(len(p))
    per[site] = ug.cell_data["volume"]
    assert np.allclose(per[ref.point_index[ref.cells]], ref.volume, rtol=1e-5)     # stored as float32


def test_3d_bad_input():
    from splatview.algorithms.triangulate.voronoi import voronoi_3d_arrays
    with pytest.raises(DatasetError, match="at least 4"):
        voronoi_3d_arrays(np.eye(3))
    with pytest.raises(DatasetError, match="coplanar"):
        voronoi_3d_arrays(np.column_stack([np.random.default_rng(0).random((20, 2)), np.zeros(20)]))
    with pytest.raises(DatasetError, match="non-finite"):
        voronoi_3d_arrays([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, np.nan]])
    with pytest.raises(DatasetError, match="bounds"):
        voronoi_3d_arrays(_jittered_lattice(3), bounds=[[0, 0, 0], [1, 1]])
    v = voronoi_3d_arrays(_jittered_lattice(), bounds=[[0.5] * 3, [4.5] * 3])
    assert len(v.cells) > 0 and np.all((v.vertices[v.face_indices] >= 0.5) & (v.vertices[v.face_indices] <= 4.5))


def test_hull_cells_close_outside_large_boxes_for_sharp_and_flat_hull_corners():
    # a sliver (hull corners of ~0.1 degree: rays almost opposite), points on a circle (rays almost
    # parallel), each in a box far larger than the sites: cells tile the box and hold their nearest points
    rng = np.random.default_rng(16)
    sliver = np.column_stack([rng.random(40), rng.uniform(-1, 1, 40) * 1e-3])
    sliver[:, 1] *= sliver[:, 0]
    t = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    circle = np.column_stack([np.cos(t), np.sin(t)])
    for p, box in ((sliver, (-50, -40, 60, 45)), (circle, (-300, -200, 250, 310))):
        v = voronoi_2d_arrays(p, box)
        assert np.isclose(v.area.sum(), _box_area(v.bounds), rtol=1e-9)
        q = np.column_stack([rng.uniform(box[0], box[2], 4000), rng.uniform(box[1], box[3], 4000)])
        truth = np.argmin(_brute_dists(p, q), axis=1)
        for k in range(len(v.sites)):
            inside = _inside_convex(v.cell(k), q)
            assert np.all(truth[inside] == v.point_index[k])


def test_progress_reaches_one_and_cancel_stops_the_work():
    from splatview.algorithms.core.progress import Cancelled, CancelToken
    from splatview.algorithms.triangulate.voronoi import voronoi_3d_arrays
    for fn, p in ((voronoi_2d_arrays, _sites(300, seed=17)), (voronoi_3d_arrays, _cube_in_sphere())):
        seen = []
        fn(p, progress=lambda f, msg: seen.append(f))
        assert seen and seen[-1] == 1.0
        assert all(b >= a for a, b in zip(seen, seen[1:]))
        token = CancelToken()
        token.cancel()
        with pytest.raises(Cancelled):
            fn(p, cancel=token)


def test_range_scan_cells_tile_its_box_and_bunny_cells_are_bounded(shared_data):
    from scipy.spatial.distance import cdist

    import splatview
    from splatview.algorithms.triangulate.voronoi import voronoi_2d, voronoi_3d_arrays
    cloud = splatview.read(shared_data / "bun045.ply")
    g = voronoi_2d(cloud, dims=2)                           # the scan seen from its viewing direction
    xy = np.asarray(cloud.points, np.float64)[:, :2]
    b = np.concatenate([xy.min(0), xy.max(0)])
    size = b[2:] - b[:2]
    assert np.isclose(g.cell_data["area"].sum(), np.prod(1.2 * size), rtol=1e-9)
    n_dup = cloud.n_points - len(np.unique(xy, axis=0))
    assert g.n_cells == cloud.n_points - n_dup
    # a sample of cells: the query points inside hold their site as nearest (brute force over all sites)
    rng = np.random.default_rng(18)
    for c in rng.choice(g.n_cells, 25, replace=False):
        poly = g.points[g.connectivity[g.offsets[c]:g.offsets[c + 1]], :2].astype(np.float64)
        lo, hi = poly.min(0), poly.max(0)
        q = rng.uniform(lo, hi, (60, 2))
        q = q[_inside_convex(poly, q)]
        if len(q):
            d = cdist(q, xy)
            site = g.cell_data["site"][c]
            assert np.all(d[:, site] <= d.min(axis=1) * (1 + 1e-4) + 1e-7)   # float32 vertices
    mesh = splatview.read(shared_data / "stanford-bunny.obj")
    v = voronoi_3d_arrays(mesh.points)
    assert len(v.cells) > 0.5 * len(v.sites) and np.all(v.volume > 0)

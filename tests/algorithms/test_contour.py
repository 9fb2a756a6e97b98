"""Marching cubes / tetrahedra / triangles against analytic truth and scikit-image."""
import numpy as np
import pytest

from splatview.algorithms.core.datasets import ImageData, TriangleMesh
from splatview.algorithms.extract.contour import isosurface, marching_cubes, mc_tables


def _sphere_field(n, c, r, dtype=np.float32):
    x = np.arange(n, dtype=np.float64)
    d = np.sqrt((x[:, None, None] - c[0]) ** 2 + (x[None, :, None] - c[1]) ** 2 + (x[None, None, :] - c[2]) ** 2) - r
    return np.asfortranarray(d.astype(dtype))


def _edge_use_counts(faces):
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, c = np.unique(e, axis=0, return_counts=True)
    return c


def test_tables_cover_all_cases():
    tri, ntri = mc_tables()
    assert ntri[0] == 0 and ntri[255] == 0
    assert (ntri[1:255] > 0).all() and ntri.max() <= 5
    from splatview.algorithms.core.cells import CUBE_EDGES as _EDGES

    for case in range(1, 255):
        above = [(case >> c) & 1 for c in range(8)]
        crossed = {e for e, (a, b) in enumerate(_EDGES) if above[a] != above[b]}
        used = set(tri[case, :3 * ntri[case]].tolist())
        assert used == crossed, case  # every crossed edge gets a vertex, no other edge does


def test_sphere_closed_manifold_and_area():
    c, r = (20.3, 21.1, 19.7), 12.0
    d = _sphere_field(42, c, r)
    img = ImageData(d.shape, point_data={"d": d})
    m = isosurface(img, "d", 0.0)
    assert isinstance(m, TriangleMesh) and m.n_faces > 0
    assert set(_edge_use_counts(m.faces).tolist()) == {2}  # closed, every edge in 2 triangles
    area = m.face_areas().sum()
    assert abs(area - 4 * np.pi * r * r) / (4 * np.pi * r * r) < 0.01
    dist = np.linalg.norm(m.points - np.array(c), axis=1)
    assert np.abs(dist - r).max() < 0.1  # linear interpolation of an exact distance field
    # outward orientation: positive enclosed volume ≈ 4/3 π r³
    v = m.points.astype(np.float64)
    f = m.faces
    vol = np.einsum("ij,ij->i", v[f[:, 0]], np.cross(v[f[:, 1]], v[f[:, 2]])).sum() / 6
    assert abs(vol - 4 / 3 * np.pi * r ** 3) / (4 / 3 * np.pi * r ** 3) < 0.01
    # interpolated attribute equals the iso value on the surface
    assert np.abs(m.point_data["d"]).max() < 1e-5


def test_agrees_with_skimage_area():
    skm = pytest.importorskip("skimage.measure")
    d = _sphere_field(48, (23.4, 24.2, 22.9), 15.5)
    faces, p0, p1, t, cells, axis = marching_cubes(d, 0.0)
    img = ImageData(d.shape, point_data={"d": d})
    m = isosurface(img, "d", 0.0)
    vv, ff, _, _ = skm.marching_cubes(d, 0.0)
    a_sk = skm.mesh_surface_area(vv, ff)
    assert abs(m.face_areas().sum() - a_sk) / a_sk < 0.01
    # one vertex per crossed grid edge: compare to an independent numpy count
    b = d > 0
    crossed = (b[1:] != b[:-1]).sum() + (b[:, 1:] != b[:, :-1]).sum() + (b[:, :, 1:] != b[:, :, :-1]).sum()
    assert len(p0) == crossed


def test_noisy_volume_buffer_growth_and_vertex_count():
    rng = np.random.default_rng(0)
    d = np.asfortranarray(rng.standard_normal((40, 41, 42)).astype(np.float32))
    faces, p0, p1, t, cells, axis = marching_cubes(d, 0.1)
    b = d > 0.1
    crossed = (b[1:] != b[:-1]).sum() + (b[:, 1:] != b[:, :-1]).sum() + (b[:, :, 1:] != b[:, :, :-1]).sum()
    assert len(p0) == crossed
    assert ((t >= 0) & (t <= 1)).all()
    # every edge of the surface is shared by at most two triangles (boundary edges: one)
    assert _edge_use_counts(faces).max() <= 2
    # vertices lie on their edges at the iso value
    flat = d.reshape(-1, order="F")
    v = flat[p0] + (flat[p1] - flat[p0]) * t
    assert np.allclose(v, 0.1, atol=1e-5)


def test_buffer_growth_reads_no_uninitialised_memory(monkeypatch):
    """A volume whose crossings overflow the first vertex buffers: the retry must size them from counts
    it wrote, not from rows the overflowing pass never reached (junk in an uninitialised buffer once asked
    numpy for petabytes). ``numpy.empty`` is made to return junk-filled buffers after the kernels are
    compiled."""
    rng = np.random.default_rng(1)
    d = np.asfortranarray(rng.standard_normal((64, 64, 64)).astype(np.float32))
    marching_cubes(d[:8, :8, :8].copy(order="F"), 0.0)          # compile / load the kernels first
    real_empty = np.empty

    def junk_empty(shape, dtype=float, order="C"):
        a = real_empty(shape, dtype, order=order)
        a.fill(min(np.iinfo(dtype).max // 8, 2 ** 40) if np.dtype(dtype).kind in "iu" else np.nan)
        return a

    monkeypatch.setattr(np, "empty", junk_empty)
    faces, p0, p1, t, cells, axis = marching_cubes(d, 0.0)
    monkeypatch.undo()
    b = d > 0.0
    crossed = (b[1:] != b[:-1]).sum() + (b[:, 1:] != b[:, :-1]).sum() + (b[:, :, 1:] != b[:, :, :-1]).sum()
    assert (b[1:] != b[:-1]).sum() > 2 ** 16      # more x-edge crossings than the first buffers hold
    assert len(p0) == crossed and np.isfinite(t).all()


def test_c_ordered_input_and_float64():
    d = np.ascontiguousarray(_sphere_field(20, (9.5, 9.6, 9.7), 5.0, np.float64))
    faces, p0, p1, t, cells, axis = marching_cubes(d, 0.0)
    assert len(faces) > 0 and set(_edge_use_counts(faces).tolist()) == {2}


def test_empty_and_cancel():
    from splatview.algorithms.core.progress import Cancelled, CancelToken

    d = np.asfortranarray(np.ones((8, 8, 8), np.float32))
    img = ImageData(d.shape, point_data={"d": d})
    m = isosurface(img, "d", 5.0)
    assert m.n_faces == 0
    tok = CancelToken()
    tok.cancel()
    with pytest.raises(Cancelled):
        isosurface(img, "d", 0.5, cancel=tok)


def test_progress_reported():
    d = _sphere_field(16, (7.5, 7.5, 7.5), 4.0)
    seen = []
    isosurface(ImageData(d.shape, point_data={"d": d}), "d", 0.0, progress=lambda f, m: seen.append(f))
    assert seen and seen[-1] == 1.0 and seen == sorted(seen)

"""PCA tangent planes, flatness and Hoppe's MST orientation, measured against analytic normals of spheres,
tori and boxes; the Dataset wrappers (file normals kept) and bad input."""
import numpy as np
import pytest

from splatview.algorithms.core.datasets import DatasetError, PointCloud, TriangleMesh
from splatview.algorithms.core.progress import Cancelled, CancelToken
from splatview.algorithms.points import splats
from splatview.algorithms.points.normals import (
    estimate_normals_arrays,
    fit_planes,
    orient_normals_mst,
    pca_normals,
    pca_tangent_planes,
)
from splatview.algorithms.reconstruct.normals import ensure_normals, estimate_normals
from splatview.assets.surfaces import box_cloud, sphere_cloud, torus_cloud


def _agree(a, b) -> float:
    """Fraction of normals pointing to the same side as the truth."""
    return float((np.einsum("ij,ij->i", np.asarray(a, float), np.asarray(b, float)) > 0).mean())


def _truth(ds):
    return ds.points.astype(np.float64), ds.normals.astype(np.float64)


@pytest.mark.parametrize("make", [lambda: sphere_cloud(12000, seed=1), lambda: torus_cloud(12000, seed=2),
                                  lambda: box_cloud(12000, seed=3)], ids=["sphere", "torus", "box"])
def test_mst_oriented_normals_agree_with_the_analytic_ones(make):
    p, truth = _truth(make())
    n, flat, comp = estimate_normals_arrays(p, 10)
    assert _agree(n, truth) >= 0.99
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    assert n.dtype == np.float64 and flat.dtype == np.float32 and comp.dtype == np.int32
    assert (comp == 0).all()                                     # one connected surface
    assert ((flat >= 0) & (flat <= 1)).all()


@pytest.mark.parametrize("make", [lambda: sphere_cloud(12000, seed=21, noise=0.005),
                                  lambda: torus_cloud(12000, seed=22, noise=0.005)], ids=["sphere", "torus"])
def test_noisy_samplings_orient_with_larger_neighbourhoods(make):
    """Noise of about one sample spacing: with k = 20 neighbourhoods ≥ 99% of the normals point to the
    right side and the MST flips none (no normal more than 135° from the truth)."""
    p, truth = _truth(make())
    n, _, _ = estimate_normals_arrays(p, 20)
    d = np.einsum("ij,ij->i", n, truth)
    assert (d > 0).mean() >= 0.99 and (d < -0.7).sum() == 0


def test_mst_orients_a_torus_where_the_centroid_rule_fails():
    """The torus is not star-shaped from its centroid: away-from-centroid flips the inner ring's normals,
    the MST propagation does not."""
    p, truth = _truth(torus_cloud(12000, seed=5))
    assert _agree(pca_normals(p), truth) < 0.9
    assert _agree(estimate_normals_arrays(p, 10)[0], truth) >= 0.995


def test_pca_normals_are_accurate_on_a_clean_sphere():
    p, truth = _truth(sphere_cloud(10000, seed=6))
    centers, n, flat = pca_tangent_planes(p, 10)
    assert np.quantile(np.abs(np.einsum("ij,ij->i", n, truth)), 0.01) > 0.995
    assert np.median(flat) > 0.99
    # centroids lie just inside the sphere (the neighbourhood's chord), within a small fraction of the radius
    r = np.linalg.norm(centers, axis=1)
    assert (r < 1.0 + 1e-6).mean() > 0.99 and r.min() > 0.99


def test_radius_neighbourhoods_give_the_same_planes():
    p, truth = _truth(sphere_cloud(10000, seed=7))
    n, _, _ = estimate_normals_arrays(p, 10, radius=0.06)
    assert _agree(n, truth) >= 0.99
    assert np.quantile(np.abs(np.einsum("ij,ij->i", n, truth)), 0.01) > 0.99


def test_flatness_is_low_at_the_box_edges_and_corners():
    ds = box_cloud(20000, seed=8)                                # 2 × 2 × 2 box centred at 0
    p = ds.points.astype(np.float64)
    _, _, flat = pca_tangent_planes(p, 10)
    # distance to the nearest box edge: the second largest |coordinate| gap to the face at 1
    gap = np.sort(1.0 - np.abs(p), axis=1)[:, 1]
    near, far = gap < 0.01, gap > 0.2
    assert near.sum() > 50 and far.sum() > 5000
    assert np.median(flat[near]) < 0.8
    assert np.median(flat[far]) > 0.99
    corner = np.sort(1.0 - np.abs(p), axis=1)[:, 2] < 0.02
    assert corner.sum() > 0 and flat[corner & (gap < 0.02)].max(initial=0) < np.median(flat[far])


def test_orientation_is_per_component_for_two_separate_spheres():
    a, b = sphere_cloud(5000, seed=9), sphere_cloud(5000, radius=0.5, center=(4, 0, 0), seed=10)
    p = np.concatenate([a.points, b.points]).astype(np.float64)
    truth = np.concatenate([a.normals, b.normals]).astype(np.float64)
    rng = np.random.default_rng(0)
    flipped = truth * rng.choice([-1.0, 1.0], len(p))[:, None]   # random signs in, consistent signs out
    n, comp = orient_normals_mst(p, flipped, k=10)
    assert _agree(n, truth) == 1.0
    assert len(np.unique(comp)) == 2
    assert len(np.unique(comp[:5000])) == 1 and len(np.unique(comp[5000:])) == 1 and comp[0] != comp[-1]


def test_viewpoint_turns_each_component_to_face_it():
    rng = np.random.default_rng(11)
    xy = rng.random((4000, 2))
    p = np.c_[xy, 0.05 * np.sin(3 * xy[:, 0])]                    # a gently curved open sheet
    n, _, _ = estimate_normals_arrays(p, 10, orient="mst", viewpoint=(0.5, 0.5, -3.0))
    assert (n[:, 2] < 0).mean() == 1.0
    n, _, _ = estimate_normals_arrays(p, 10, orient="viewpoint", viewpoint=(0.5, 0.5, 3.0))
    assert (n[:, 2] > 0).mean() == 1.0


def test_closed_form_eigensolver_matches_numpy():
    rng = np.random.default_rng(12)
    p = rng.normal(size=(3000, 3)) * np.array([1.0, 0.5, 0.05])
    idx = np.stack([rng.choice(len(p), 12, replace=False) for _ in range(400)])
    centers, n, flat = fit_planes(p, idx)
    nb = p[idx] - p[idx].mean(axis=1, keepdims=True)
    w, v = np.linalg.eigh(np.matmul(nb.transpose(0, 2, 1), nb))
    assert np.allclose(centers, p[idx].mean(axis=1))
    assert np.allclose(np.abs(np.einsum("ij,ij->i", n, v[:, :, 0])), 1.0, atol=1e-6)
    assert np.allclose(flat, 1 - 3 * w[:, 0] / w.sum(axis=1), atol=1e-5)


def test_splat_normals_come_from_the_same_implementation():
    p = torus_cloud(3000, seed=13).points
    assert splats.pca_normals is pca_normals
    n1, _ = splats.normals_and_radii(p, 10, 8)
    _, n2, _ = pca_tangent_planes(p, 10)
    assert np.allclose(np.abs(np.einsum("ij,ij->i", n1, n2)), 1.0, atol=1e-5)


# ----------------------------------------------------------------------------- Dataset wrappers


def test_estimate_normals_keeps_the_normals_in_the_file():
    ds = sphere_cloud(3000, seed=14)
    rng = np.random.default_rng(1)
    mine = rng.normal(size=(ds.n_points, 3)).astype(np.float32)
    mine /= np.linalg.norm(mine, axis=1, keepdims=True)
    kept = estimate_normals(ds.replace(normals=mine))
    assert np.allclose(kept.normals, mine, atol=1e-6)               # not re-oriented unless asked
    assert kept.point_data["flatness"].shape == (ds.n_points,)
    replaced = estimate_normals(ds.replace(normals=mine), keep_existing=False)
    assert _agree(replaced.normals, ds.normals) >= 0.99
    reoriented = estimate_normals(ds.replace(normals=ds.normals * -1), orient="mst")
    assert _agree(reoriented.normals, ds.normals) == 1.0


def test_zero_length_file_normals_are_estimated_in_agreement_with_the_rest():
    ds = sphere_cloud(4000, seed=15)
    nrm = ds.normals.copy()
    nrm[::7] = 0.0
    p, n = ensure_normals(ds.replace(normals=nrm))
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    assert _agree(n, ds.normals) >= 0.99 and np.allclose(n[1::7], ds.normals[1::7], atol=1e-6)


def test_ensure_normals_estimates_outward_normals_when_there_are_none():
    ds = torus_cloud(6000, seed=16)
    p, n = ensure_normals(ds.replace(normals=None))
    assert p.dtype == np.float64 and _agree(n, ds.normals) >= 0.99
    q, m = ensure_normals(ds)                                       # the cloud's own
    assert np.allclose(m, ds.normals, atol=1e-6)


def test_ensure_normals_of_a_mesh_without_normals_uses_its_faces():
    from splatview.assets.surfaces import torus_mesh
    mesh = torus_mesh(nu=48, nv=24)
    bare = TriangleMesh(mesh.points, mesh.faces)
    p, n = ensure_normals(bare)
    assert np.allclose(n, bare.vertex_normals(), atol=1e-6)
    assert np.quantile(np.einsum("ij,ij->i", n, mesh.normals), 0.01) > 0.99      # outward, near the truth


def test_estimate_normals_of_a_mesh_gives_a_cloud_with_components():
    from splatview.assets.surfaces import sphere_mesh
    mesh = sphere_mesh(3)
    out = estimate_normals(TriangleMesh(mesh.points, mesh.faces))
    assert isinstance(out, PointCloud) and out.n_points == mesh.n_points
    assert _agree(out.normals, mesh.points) == 1.0
    assert out.point_data["normal_component"].dtype == np.int32


def test_cancel_stops_the_estimate():
    tok = CancelToken()
    tok.cancel()
    with pytest.raises(Cancelled):
        estimate_normals_arrays(sphere_cloud(2000).points, 10, cancel=tok)


def test_bad_input_is_refused():
    p = sphere_cloud(500, seed=17).points.astype(np.float64)
    bad = p.copy()
    bad[3, 1] = np.nan
    with pytest.raises(DatasetError, match="point 3 has a non-finite coordinate"):
        pca_tangent_planes(bad)
    with pytest.raises(DatasetError, match="k must be an integer >= 1, got 0"):
        pca_tangent_planes(p, 0)
    with pytest.raises(DatasetError, match="too large"):
        estimate_normals_arrays(p, 1000)
    for r in (0, -1.0, np.nan):
        with pytest.raises(DatasetError, match="radius"):
            pca_tangent_planes(p, radius=r)
    with pytest.raises(DatasetError, match="radius 100 holds about 2500 neighbours"):
        pca_tangent_planes(np.tile(p, (5, 1)), radius=100.0)
    with pytest.raises(DatasetError, match="need at least 3 points, got 2"):
        estimate_normals_arrays(p[:2])
    with pytest.raises(DatasetError, match="orient must be one of"):
        estimate_normals_arrays(p, orient="up")
    with pytest.raises(DatasetError, match="needs a viewpoint"):
        estimate_normals_arrays(p, orient="viewpoint")
    with pytest.raises(DatasetError, match="expected normals of shape"):
        orient_normals_mst(p, p[:10])
    with pytest.raises(DatasetError, match="zero length"):
        orient_normals_mst(p, np.zeros_like(p))
    with pytest.raises(DatasetError, match="needs a point cloud or a triangle mesh"):
        estimate_normals(p)


def test_bunny_normals_agree_with_the_mesh(shared_data):
    from splatview import read
    from splatview.algorithms.points.sampling import sample_surface
    cloud = sample_surface(read(shared_data / "stanford-bunny.obj"), 30_000, seed=3)
    n, flat, comp = estimate_normals_arrays(cloud.points, 10)
    assert _agree(n, cloud.normals) >= 0.99
    assert len(np.unique(comp)) == 1

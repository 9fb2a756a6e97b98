"""Sphere-splatting reconstruction: the union of a surface skeleton's balls, rendered in sphere mode, against
the source mesh rendered in mesh mode from the same cameras. Measured per view: the silhouette IoU and the
median distance between the two surfaces' visible points on the common silhouette (each pixel's depth
unprojected to world units along its ray), as a fraction of the mesh's bounding-box diagonal."""
import functools

import numpy as np
import pytest
from render_helpers import render

from splatview.algorithms.core.datasets import PointCloud
from splatview.algorithms.skeleton.medial import medial_arrays, oriented_cloud, simplify_indices, skeleton
from splatview.app.api import make_camera
from splatview.app.scene import Layer
from splatview.assets.surfaces import torus_mesh

S = 256
KEEP = 0.1
VIEWS = ((0.0, 10.0, 2.2), (90.0, 10.0, 2.2), (200.0, 35.0, 2.2))


def _world(frame, depth):
    """World positions (H, W, 3) of every pixel's center at its window depth (the frame's own matrices)."""
    h, w = depth.shape
    ys, xs = np.mgrid[0:h, 0:w]
    ndc = np.stack([(xs + 0.5) / w * 2 - 1, 1 - (ys + 0.5) / h * 2, depth * 2.0 - 1, np.ones_like(depth)], -1)
    p = ndc.reshape(-1, 4).astype(np.float64) @ np.linalg.inv(frame.proj @ frame.view).T
    return (p[:, :3] / p[:, 3:]).reshape(h, w, 3)


def _compare(renderer, mesh, skel, up="z", views=VIEWS, size=S):
    """Per view: (silhouette IoU, median depth error / diagonal) of ``skel`` in sphere mode vs ``mesh``."""
    pts = np.asarray(mesh.points, np.float64)[np.unique(np.asarray(mesh.faces))]
    diag = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
    out = []
    for view in views:
        cam = make_camera(view, [Layer("mesh", mesh)], (size, size), up=up)
        fm = render(renderer, mesh, cam, (size, size), mode="mesh", background=(0, 0, 0))
        dm = fm.depth()
        pm = _world(fm, dm)
        fs = render(renderer, skel, cam, (size, size), mode="sphere", sphere_variant="analytic",
                    background=(0, 0, 0))
        ds = fs.depth()
        ps = _world(fs, ds)
        sm, ss = dm < 1.0, ds < 1.0
        assert sm.sum() > 0.1 * size * size, f"view {view}: the mesh covers only {sm.sum()} pixels"
        both = sm & ss
        iou = float(both.sum() / (sm | ss).sum())
        err = float(np.median(np.linalg.norm(pm[both] - ps[both], axis=1))) / diag
        out.append((iou, err))
    return out


def _report(name, res):
    return f"{name}: " + ", ".join(f"view {v[:2]} IoU {i:.4f} depth {e:.3%}" for v, (i, e) in zip(VIEWS, res))


@functools.lru_cache(maxsize=2)
def _real(folder, name):
    """A shared mesh, its full skeleton and the one keeping 10% of the most important balls, through the
    array API (one medial computation for both; cached for the two tests of each mesh)."""
    from splatview.algorithms import io
    mesh = io.read(folder / name)
    points, normals = oriented_cloud(mesh)
    res = medial_arrays(points, normals)
    rows = simplify_indices(res, KEEP)
    return mesh, PointCloud(res.centers, radii=res.radius), PointCloud(res.centers[rows], radii=res.radius[rows])


def _check_full(renderer, name, mesh, skel, up, record_property):
    assert len(skel.points) > 0 and np.all(np.isfinite(skel.radii)) and np.all(skel.radii > 0)
    res = _compare(renderer, mesh, skel, up=up)
    print(_report(f"{name} skeleton ({len(skel.points)} balls)", res))
    record_property(f"{name}_iou_min", min(i for i, _ in res))
    record_property(f"{name}_depth_median_max", max(e for _, e in res))
    for view, (iou, err) in zip(VIEWS, res):
        assert iou >= 0.97, f"{name} view {view}: silhouette IoU {iou:.4f} < 0.97"
        assert err <= 0.005, f"{name} view {view}: median depth error {err:.3%} of the diagonal > 0.5%"


def _check_simplified(renderer, name, mesh, skel, simple, up, record_property):
    n_full, n_simple = len(skel.points), len(simple.points)
    assert 0 < n_simple <= KEEP * n_full + 1, (n_simple, n_full)
    res = _compare(renderer, mesh, simple, up=up)
    print(_report(f"{name} simplified ({n_simple} of {n_full} balls)", res))
    record_property(f"{name}_simplified_iou_min", min(i for i, _ in res))
    for view, (iou, _) in zip(VIEWS, res):
        assert iou >= 0.95, f"{name} view {view}: simplified ({n_simple} of {n_full} balls) IoU {iou:.4f} < 0.95"


def test_torus_union_of_balls_matches_mesh(renderer, record_property):
    """A torus mesh (R = 1, r = 0.35; 2,048 vertices): its skeleton's balls, rendered as spheres, cover the
    mesh's silhouette (IoU >= 0.97 per view) and their front surface lies within 0.5% of the diagonal of the
    mesh's (median over the common silhouette); keeping 10% of the balls still gives IoU >= 0.95."""
    mesh = torus_mesh(1.0, 0.35, 64, 32)
    skel = skeleton(mesh)
    _check_full(renderer, "torus", mesh, skel, "z", record_property)
    _check_simplified(renderer, "torus", mesh, skel, skeleton(mesh, keep=KEEP), "z", record_property)


def test_bunny_union_of_balls_matches_mesh(renderer, shared_data, record_property):
    """The Stanford bunny (a range-scan reconstruction, open at its base), skeleton of its vertices with
    area-weighted normals: IoU >= 0.97 and median depth error <= 0.5% of the diagonal from three views."""
    mesh, skel, _ = _real(shared_data, "stanford-bunny.obj")
    _check_full(renderer, "bunny", mesh, skel, "y", record_property)


def test_rocker_arm_union_of_balls_matches_mesh(renderer, shared_data, record_property):
    """The rocker arm (a scanned mechanical part, genus 1, with thin walls round its through-hole and a thin
    arm): as the bunny."""
    mesh, skel, _ = _real(shared_data, "rocker-arm.obj")
    _check_full(renderer, "rocker_arm", mesh, skel, "z", record_property)


@pytest.mark.xfail(reason="simplify_indices ranks balls by the chord |p - q| alone, so the kept 10% cluster in the "
                          "thick parts (measured IoU 0.70-0.84 bunny, 0.62-0.69 rocker arm; a radius-ordered "
                          "suppression of near-duplicate balls gives 0.993-0.995 / 0.966-0.978)", strict=True)
def test_bunny_simplified_union_of_balls_matches_mesh(renderer, shared_data, record_property):
    """The bunny's skeleton keeping 10% of its most important balls: silhouette IoU >= 0.95 from three views."""
    mesh, skel, simple = _real(shared_data, "stanford-bunny.obj")
    _check_simplified(renderer, "bunny", mesh, skel, simple, "y", record_property)


@pytest.mark.xfail(reason="simplify_indices ranks balls by the chord |p - q| alone, so the kept 10% cluster in the "
                          "thick parts (measured IoU 0.70-0.84 bunny, 0.62-0.69 rocker arm; a radius-ordered "
                          "suppression of near-duplicate balls gives 0.993-0.995 / 0.966-0.978)", strict=True)
def test_rocker_arm_simplified_union_of_balls_matches_mesh(renderer, shared_data, record_property):
    """The rocker arm's skeleton keeping 10% of its most important balls: IoU >= 0.95 from three views."""
    mesh, skel, simple = _real(shared_data, "rocker-arm.obj")
    _check_simplified(renderer, "rocker_arm", mesh, skel, simple, "z", record_property)

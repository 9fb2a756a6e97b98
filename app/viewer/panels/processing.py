"""Processing panel (scattered points): PCA normals, k-NN splat radii, surface sampling of meshes.
Each runs as a background job; its result is a new layer (the input layer is kept)."""
from __future__ import annotations

from imgui_bundle import imgui

from splatview.algorithms.core.datasets import PointCloud, TriangleMesh


class _Opts:
    normals_k = 10
    radii_k = 8
    radii_scale = 1.0
    sample_n = 100_000
    sample_noise = 0.0


OPTS = _Opts()


def _cloud_of(ds):
    if isinstance(ds, PointCloud):
        return ds
    if isinstance(ds, TriangleMesh):
        return PointCloud(ds.points, colors=ds.colors, point_data=ds.point_data)
    return None


def estimate_normals(state, layer, k: int):
    from splatview.algorithms.points.splats import pca_normals
    src = _cloud_of(layer.dataset)
    if src is None:
        state.error(f"normals: {layer.name} is not a point cloud or mesh")
        return None
    name = f"{layer.name} normals k={k}"

    def job(progress, cancel):
        n = pca_normals(src.points, k=k, progress=progress, cancel=cancel)
        return src.replace(normals=n)

    return state.run_job(f"normals k={k}", job, layer_name=name)


def estimate_radii(state, layer, k: int, scale: float):
    from splatview.algorithms.points.splats import knn_radii
    src = _cloud_of(layer.dataset)
    if src is None:
        state.error(f"radii: {layer.name} is not a point cloud or mesh")
        return None

    def job(progress, cancel):
        r = knn_radii(src.points, k=k, scale=scale, progress=progress, cancel=cancel)
        return src.replace(radii=r)

    return state.run_job(f"radii k={k}", job, layer_name=f"{layer.name} radii k={k}")


def sample_mesh(state, layer, n: int, noise: float):
    from splatview.algorithms.points.sampling import sample_surface
    if not isinstance(layer.dataset, TriangleMesh):
        state.error(f"sampling: {layer.name} is not a triangle mesh")
        return None
    mesh = layer.dataset

    def job(progress, cancel):
        return sample_surface(mesh, n, seed=0, noise=noise, progress=progress, cancel=cancel)

    return state.run_job(f"sample {n}", job, layer_name=f"{layer.name} samples {n}")


def draw_processing_panel(state) -> None:
    ly = state.current
    if ly is None:
        imgui.text_disabled("select a layer in the Scene panel")
        return
    imgui.text(f"input: {ly.name}")
    ds = ly.dataset
    pointy = isinstance(ds, (PointCloud, TriangleMesh))
    imgui.separator()
    imgui.text("PCA normals")
    _, OPTS.normals_k = imgui.slider_int("k##normals", OPTS.normals_k, 3, 256)
    imgui.begin_disabled(not pointy)
    if imgui.button("Estimate normals"):
        estimate_normals(state, ly, OPTS.normals_k)
    imgui.end_disabled()
    imgui.separator()
    imgui.text("Splat radii (k-th neighbour)")
    _, OPTS.radii_k = imgui.slider_int("k##radii", OPTS.radii_k, 1, 64)
    _, OPTS.radii_scale = imgui.slider_float("scale##radii", OPTS.radii_scale, 0.1, 4.0)
    imgui.begin_disabled(not pointy)
    if imgui.button("Estimate radii"):
        estimate_radii(state, ly, OPTS.radii_k, OPTS.radii_scale)
    imgui.end_disabled()
    imgui.separator()
    imgui.text("Sample mesh surface")
    _, OPTS.sample_n = imgui.drag_int("points##sample", OPTS.sample_n, 1000, 1, 50_000_000)
    _, OPTS.sample_noise = imgui.slider_float("noise##sample", OPTS.sample_noise, 0.0, 0.05, "%.4f")
    imgui.begin_disabled(not isinstance(ds, TriangleMesh))
    if imgui.button("Sample surface"):
        sample_mesh(state, ly, max(1, OPTS.sample_n), OPTS.sample_noise)
    imgui.end_disabled()

"""Processing panel (scattered points): PCA normals, k-NN splat radii, surface sampling of meshes.
Each runs as a background job (commands.py); its result is a new layer (the input layer is kept)."""
from __future__ import annotations

from imgui_bundle import imgui

from splatview.algorithms.core.datasets import PointCloud, TriangleMesh

from .. import commands


def draw_processing_panel(state, view) -> None:
    """The Processing panel on the selected layer.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    view : ViewRuntime
        The window's runtime.
    """
    ly = state.current
    if ly is None:
        imgui.text_disabled("select a layer in the Scene panel")
        return
    o = state.options.processing
    imgui.text(f"input: {ly.name}")
    ds = ly.dataset
    pointy = isinstance(ds, (PointCloud, TriangleMesh))
    imgui.separator()
    imgui.text("PCA normals")
    _, o.normals_k = imgui.slider_int("k##normals", o.normals_k, 3, 256)
    imgui.begin_disabled(not pointy)
    if imgui.button("Estimate normals"):
        commands.estimate_normals(state, ly, o.normals_k)
    imgui.end_disabled()
    imgui.separator()
    imgui.text("Splat radii (k-th neighbour)")
    _, o.radii_k = imgui.slider_int("k##radii", o.radii_k, 1, 64)
    _, o.radii_scale = imgui.slider_float("scale##radii", o.radii_scale, 0.1, 4.0)
    imgui.begin_disabled(not pointy)
    if imgui.button("Estimate radii"):
        commands.estimate_radii(state, ly, o.radii_k, o.radii_scale)
    imgui.end_disabled()
    imgui.separator()
    imgui.text("Sample mesh surface")
    _, o.sample_n = imgui.drag_int("points##sample", o.sample_n, 1000, 1, 50_000_000)
    _, o.sample_noise = imgui.slider_float("noise##sample", o.sample_noise, 0.0, 0.05, "%.4f")
    imgui.begin_disabled(not isinstance(ds, TriangleMesh))
    if imgui.button("Sample surface"):
        commands.sample_surface(state, ly, max(1, o.sample_n), o.sample_noise)
    imgui.end_disabled()

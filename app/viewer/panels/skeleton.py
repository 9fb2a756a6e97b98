"""Skeleton panel (Telea ch. 8, sphere splatting): on the selected layer (a point cloud with normals or a
triangle mesh), the inner or outer surface skeleton by the shrinking-ball method with its stability angle; Run /
Cancel is a background job (commands.py) whose kept centres arrive as a new layer drawn as the union of their
spheres (or as points), the source drawn over it as its samples (the renderer has no layer transparency). The
simplification slider keeps a fraction of the most important centres of the computed skeleton without
recomputing it. The choices live in ``state.options.skeleton``."""
from __future__ import annotations

from imgui_bundle import imgui

from splatview.algorithms.core.datasets import PointCloud, TriangleMesh

from .. import commands
from ..options import SKELETON_SHOW
from ._util import combo_value, run_controls


def _input(state):
    ly = state.current
    if ly is None:
        imgui.text_disabled("select a point cloud with normals or a triangle mesh")
        return None, False
    ds = ly.dataset
    if ly.uid in state.options.skeleton.results:
        imgui.text(f"skeleton: {ly.name} ({ds.n_points:,} centres)")
        return ly, False
    if isinstance(ds, TriangleMesh) and ds.n_faces:
        imgui.text(f"input: {ly.name} ({ds.n_points:,} vertices, {ds.n_faces:,} faces)")
        return ly, True
    if isinstance(ds, PointCloud) and ds.normals is not None:
        imgui.text(f"input: {ly.name} ({ds.n_points:,} points with normals)")
        return ly, True
    why = "has no normals (Reconstruct panel: Estimate normals)" if isinstance(ds, PointCloud) \
        else f"is a {type(ds).__name__}"
    imgui.text_disabled(f"{ly.name} {why}")
    return ly, False


def _draw_result(state, o, ly) -> None:
    """The selected skeleton layer's simplification slider and display."""
    entry = o.results.get(ly.uid) if ly is not None else None
    if entry is None:
        return
    imgui.separator_text("Skeleton layer")
    changed, keep = imgui.slider_float("kept fraction##skeleton", float(entry["keep"]), 0.001, 1.0, "%.3f",
                                       int(imgui.SliderFlags_.logarithmic))
    if imgui.is_item_hovered():
        imgui.set_tooltip("fraction of the centres kept, the most important first (no recomputation)")
    if changed:
        o.keep = float(keep)
        commands.set_skeleton_keep(state, ly, o.keep)
    changed, o.show = combo_value("show##skeleton", o.show, SKELETON_SHOW, ("union of spheres", "centres as points"))
    if changed:
        commands.show_skeleton(state, ly, o.show)
    changed, o.overlay = imgui.checkbox("source over it (as points)##skeleton", o.overlay)
    if changed:
        commands.overlay_source(state, ly, o.overlay)


def draw_skeleton_panel(state, view) -> None:
    """The Skeleton panel: input, inner/outer, stability angle, kept fraction, Run / Cancel, and for a selected
    skeleton layer its simplification slider, spheres or points, the source over it; the last report.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    view : ViewRuntime
        The window's runtime.
    """
    o = state.options.skeleton
    ly, usable = _input(state)
    _, o.outer = imgui.checkbox("outer skeleton##skeleton", o.outer)
    _, o.min_angle = imgui.slider_float("stability angle##skeleton", float(o.min_angle), 0.0, 90.0, "%.1f°")
    if imgui.is_item_hovered():
        imgui.set_tooltip("balls whose two touching samples are closer than this, seen from the centre, are dropped")
    _, o.keep = imgui.slider_float("keep##skeleton", float(o.keep), 0.001, 1.0, "%.3f",
                                   int(imgui.SliderFlags_.logarithmic))
    running = [j for j in state.jobs.running if j.name.startswith("skeleton ")]
    if run_controls("skeleton", running, usable):
        commands.skeleton(state, ly)
    if o.report:
        imgui.text_wrapped(o.report)
    _draw_result(state, o, ly)

"""The viewer's panels: one ``draw_x_panel(state, view)`` function each, drawing widgets from the model
(:class:`~splatview.app.viewer.state.AppState`) and the window's runtime (GL info, the last frame, cached
ranges) and calling commands (commands.py). :func:`panel_specs` lists the dockable windows (label, draw
function, dock space). A new panel: a module here with its ``draw_x_panel`` and an entry in
:func:`panel_specs`; its options, if any, a dataclass in options.py held by ``AppState.options``."""
from __future__ import annotations

from .camera_path import draw_camera_path_panel
from .cutting import draw_cutting_panel
from .help import draw_help_panel, draw_log_panel
from .mesh import draw_mesh_panel
from .processing import draw_processing_panel
from .reconstruct import draw_reconstruct_panel
from .render import draw_legend_overlay, draw_render_panel
from .scene import draw_scene_panel
from .selection import draw_selection_panel
from .skeleton import draw_skeleton_panel
from .status import draw_status_bar
from .triangulate import draw_triangulate_panel

__all__ = ["panel_specs", "draw_scene_panel", "draw_render_panel", "draw_camera_path_panel",
           "draw_processing_panel", "draw_cutting_panel", "draw_selection_panel", "draw_help_panel",
           "draw_log_panel", "draw_status_bar", "draw_legend_overlay", "draw_triangulate_panel",
           "draw_reconstruct_panel", "draw_mesh_panel", "draw_skeleton_panel"]

TOP, BOTTOM = "LeftTop", "LeftBottom"


def panel_specs() -> list[tuple[str, object, str]]:
    """The dockable panel windows, in the order they are docked.

    Returns
    -------
    list of (str, callable, str)
        Window label, its ``draw_x_panel(state, view)`` function, and the dock space (``"LeftTop"`` or
        ``"LeftBottom"``).
    """
    return [("Scene", draw_scene_panel, TOP), ("Camera path", draw_camera_path_panel, TOP),
            ("Help", draw_help_panel, TOP),
            ("Render", draw_render_panel, BOTTOM), ("Processing", draw_processing_panel, BOTTOM),
            ("Cutting", draw_cutting_panel, BOTTOM), ("Selection", draw_selection_panel, BOTTOM),
            ("Triangulate", draw_triangulate_panel, BOTTOM),
            ("Reconstruct", draw_reconstruct_panel, BOTTOM), ("Mesh processing", draw_mesh_panel, BOTTOM),
            ("Skeleton", draw_skeleton_panel, BOTTOM), ("Log", draw_log_panel, BOTTOM)]

"""Procedural sample data: analytic surfaces (clouds and meshes), a head phantom and the demo scene.

Plain numpy (and ``algorithms``); nothing here touches GL.
"""
from .demo import demo_scene, scalar_colors
from .phantom import head_phantom
from .surfaces import (
                       box_cloud,
                       box_mesh,
                       knot_cloud,
                       sphere_cloud,
                       sphere_mesh,
                       torus_cloud,
                       torus_mesh,
                       trefoil,
                       trefoil_frame,
)

__all__ = ["sphere_cloud", "torus_cloud", "knot_cloud", "box_cloud", "sphere_mesh", "torus_mesh", "box_mesh",
           "trefoil", "trefoil_frame", "head_phantom", "demo_scene", "scalar_colors"]

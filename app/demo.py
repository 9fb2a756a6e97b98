"""The demo scene as viewer layers: assets.demo's datasets with display options that suit them
(Gaussian splats for the torus, disc splats for the knot, a bone colormap on the CT-like phantom)."""
from __future__ import annotations

from types import MappingProxyType

from splatview.assets.demo import demo_scene

from .scene import Layer

#: display options per demo layer name (read-only)
OPTIONS = MappingProxyType({
    "torus": MappingProxyType({"mode": "gaussian"}),
    "trefoil knot": MappingProxyType({"mode": "disc"}),
    "head phantom": MappingProxyType({"colormap": "bone"}),
})


def demo_layers() -> list[Layer]:
    """The demo scene's layers with their display options.

    Returns
    -------
    list of Layer
        ``torus`` (PointCloud, Gaussian splats), ``trefoil knot`` (PointCloud, disc splats) and
        ``head phantom`` (ImageData, bone colormap).
    """
    return [Layer(name, ds, **OPTIONS.get(name, {})) for name, ds in demo_scene()]

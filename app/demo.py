"""The demo scene as viewer layers: assets.demo's datasets with display options that suit them
(Gaussian splats for the torus, disc splats for the knot, a bone colormap on the CT-like phantom)."""
from __future__ import annotations

from .scene import Layer

OPTIONS = {
    "torus": {"mode": "gaussian"},
    "trefoil knot": {"mode": "disc"},
    "head phantom": {"colormap": "bone"},
}


def demo_layers() -> list[Layer]:
    from splatview.assets.demo import demo_scene
    return [Layer(name, ds, **OPTIONS.get(name, {})) for name, ds in demo_scene()]

"""Colormap ranges: every layer colored by the same scalar shares one automatic range (and legend),
a layer's own range wins, and explicit ranges are validated."""
import numpy as np
import pytest
from render_helpers import framed, render

from splatview.app.scene import Layer, RenderSettings
from splatview.assets.surfaces import sphere_cloud


def test_layers_colored_by_one_scalar_share_its_range(renderer):
    """Layer A holds s in {0, 1}, layer B s in {5, 10}: with the automatic range both are mapped over
    0..10 (the legend's range), so B is brighter than all of A under the gray map."""
    a = sphere_cloud(3000, seed=1)
    b = sphere_cloud(3000, seed=2)
    a = a.replace(points=a.points - np.float32([1.3, 0, 0]),
                  point_data={"s": (a.points[:, 2] > 0).astype(np.float32)})
    b = b.replace(points=b.points + np.float32([1.3, 0, 0]),
                  point_data={"s": np.where(b.points[:, 2] > 0, 10, 5).astype(np.float32)})
    layers = [Layer("a", a), Layer("b", b)]
    cam = framed(layers, (-90, 0, 1.6), size=(192, 96))
    fr = render(renderer, layers, cam, (192, 96), mode="disc", scalar="s", colormap="gray", lighting=False,
                background=(1.0, 0.0, 0.0))
    assert tuple(fr.legend[1]) == (0.0, 10.0)
    img = fr.rgb().astype(int)
    obj = ~((img[:, :, 0] > 200) & (img[:, :, 1] < 60))
    left, right = img[:, :96, 1][obj[:, :96]], img[:, 96:, 1][obj[:, 96:]]
    assert left.size > 500 and right.size > 500
    assert left.max() < 40                        # 0 and 1 of 0..10: near black
    assert right.min() > 110                      # 5 and 10: mid gray to white
    # a layer with its own range keeps it
    layers[1].scalar_range = (5.0, 10.0)
    img2 = render(renderer, layers, cam, (192, 96), mode="disc", scalar="s", colormap="gray", lighting=False,
                  background=(1.0, 0.0, 0.0)).rgb().astype(int)
    assert img2[:, 96:, 1][obj[:, 96:]].min() < 20


@pytest.mark.parametrize("rng", [(1.5, -1.5), (0.0, 0.0), (0.0, float("inf")), (float("nan"), 1.0), ("a", 1)])
def test_explicit_scalar_ranges_are_validated(rng):
    with pytest.raises(ValueError, match="range"):
        RenderSettings(scalar_range=rng)
    with pytest.raises(ValueError, match="range"):
        Layer("x", sphere_cloud(10), scalar_range=rng)

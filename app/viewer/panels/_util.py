"""Widgets shared by the panels."""
from __future__ import annotations

from imgui_bundle import imgui


def combo_value(label: str, value, choices, labels=None):
    """A combo box over ``choices`` that edits the chosen value itself (not its index); ``labels`` are
    shown instead of the values when given. A value not among the choices shows as the first and is
    returned unchanged until the user picks one.

    Returns
    -------
    changed : bool
        Whether the user picked an entry this frame.
    value : the picked element of ``choices``, else ``value``
    """
    choices = list(choices)
    cur = choices.index(value) if value in choices else 0
    changed, cur = imgui.combo(label, cur, [str(x) for x in (labels if labels is not None else choices)])
    return changed, choices[cur] if changed else value


def run_controls(tag: str, running: list, enabled: bool) -> bool:
    """A Run button (disabled while one of ``running`` runs or when not ``enabled``) and, while a job runs, its
    Cancel button and progress bar; ``tag`` keeps the widgets' ids apart between panels.

    Returns
    -------
    bool
        Whether Run was pressed this frame.
    """
    imgui.begin_disabled(bool(running) or not enabled)
    pressed = imgui.button(f"Run##{tag}")
    imgui.end_disabled()
    if running:
        imgui.same_line()
        if imgui.small_button(f"Cancel##{tag}"):
            running[0].cancel()
        imgui.progress_bar(running[0].fraction, imgui.ImVec2(-1, 0), running[0].message[:40])
    return pressed


def float3(label: str, values, speed: float):
    """``drag_float3`` over a list of three floats; returns (changed, [x, y, z])."""
    changed, v = imgui.drag_float3(label, list(values), speed, 0.0, 0.0, "%.4g")
    return changed, [float(x) for x in v]


def value_range(ds, name: str) -> tuple[float, float]:
    """The finite (min, max) of attribute ``name`` (a vector's magnitude), cached on the dataset
    (:meth:`~splatview.algorithms.core.datasets.Dataset.value_range`); (0, 1) when no value is finite.

    Parameters
    ----------
    ds : Dataset
    name : str

    Returns
    -------
    (float, float)
    """
    return ds.value_range(name) or (0.0, 1.0)

"""Mesh processing panel (Telea ch. 8, grid processing): on the selected triangle mesh, one of the operations of
:mod:`splatview.algorithms.mesh.operations` with its parameters: simplification (quadric edge collapse,
vertex-removal decimation, vertex and floating-cell clustering, simplification envelopes, progressive meshes)
toward a face fraction, a face count or an error bound; smoothing (Laplacian, cotangent, Taubin,
curvature-weighted); curvature shown as a colormap; Loop subdivision or adaptive refinement; remeshing; and
transforms of any dataset (affine, taper, twist, bend, warp). Run / Cancel is a background job (commands.py);
the result arrives as a new layer beside the input and the before/after metrics (faces, vertices, boundary and
non-manifold edges, minimum angle, Hausdorff distance) show here and in the Log. A progressive mesh's layer
gets an LOD slider that moves between its levels on the render thread. The choices live in
``state.options.mesh``."""
from __future__ import annotations

from imgui_bundle import imgui

from splatview.algorithms.core.datasets import DatasetError, TriangleMesh
from splatview.algorithms.mesh import operations as ops

from .. import commands
from ..options import (
    AXES,
    CURVATURE_KINDS,
    MESH_OPERATION_LABELS,
    MESH_OPERATIONS,
    SIMPLIFY_AIMS,
    SIMPLIFY_METHODS,
    SMOOTH_METHODS,
    TRANSFORM_KINDS,
)
from ._util import combo_value, float3, run_controls

_AIM_PARAMS = ("target", "faces", "epsilon")


def _input(state, o):
    ly = state.current
    if ly is None:
        imgui.text_disabled("select a triangle mesh in the Scene panel")
        return None
    ds = ly.dataset
    if isinstance(ds, TriangleMesh):
        imgui.text(f"input: {ly.name} ({ds.n_faces:,} faces, {ds.n_points:,} vertices)")
    elif o.operation == "transform":
        imgui.text(f"input: {ly.name} ({type(ds).__name__}, {ds.n_points:,} points)")
    else:
        imgui.text_disabled(f"{ly.name} is a {type(ds).__name__}: only transforms apply (select a mesh)")
    return ly


def _typical(name: str, p, ds):
    """A starting value for an optional parameter ("set"): the data-derived one, else a typical one."""
    if p.kind == "choice":
        return p.choices[0] if p.choices else None
    if p.kind == "names":
        return tuple(getattr(ds, "point_data", {}))[:1] or ("normals",)
    try:
        derived = ops.operation_defaults(name, ds)[0].get(p.name)
    except DatasetError:
        derived = None
    if derived is not None:
        return derived
    if p.hi is not None and p.hi <= 0:
        return -0.53                        # Taubin's mu for k = 0.5
    return 0.005 * ops.diagonal(ds) if p.kind == "float" else 64


def _draw_params(name: str, spec, values: dict, ds, skip=()) -> None:
    """The widgets of a spec's parameters; a value not set shows as "from the data" with a "set" button."""
    for p in spec.params:
        if p.name in skip:
            continue
        v = values.get(p.name, p.fixed)
        label = f"{p.name}##{name}"
        changed, new = False, v
        if v is None:
            imgui.text_disabled(f"{p.name}: from the data" if p.kind in ("int", "float") else f"{p.name}: none")
            imgui.same_line()
            if imgui.small_button(f"set##{name}.{p.name}"):
                values[p.name] = _typical(name, p, ds)
        elif p.kind == "int":
            changed, new = imgui.input_int(label, int(v))
        elif p.kind == "names":
            changed, text = imgui.input_text(label, ",".join(v))
            new = tuple(x.strip() for x in text.split(",") if x.strip()) or None
        elif p.kind == "choice":
            names = list(p.choices) + ([k for k in getattr(ds, "point_data", {}) if k not in p.choices] if p.free
                                       else [])
            changed, new = combo_value(label, v, names)
        else:
            changed, new = imgui.input_float(label, float(v), 0.0, 0.0, "%.5g")
        if changed:
            values[p.name] = new
        if imgui.is_item_hovered() and p.help:
            imgui.set_tooltip(p.help)
        if v is not None and p.optional:
            imgui.same_line()
            if imgui.small_button(f"auto##{name}.{p.name}"):
                values[p.name] = None


def _draw_simplify(o, ds) -> None:
    _, o.simplify_method = combo_value("method##simplify", o.simplify_method,
                                       [m for m in SIMPLIFY_METHODS if m in ops.SIMPLIFY_METHODS])
    spec = ops.SIMPLIFY_METHODS.get(o.simplify_method)
    if spec is None:
        return
    imgui.text_wrapped(spec.summary)
    _, o.aim = combo_value("aim", o.aim, SIMPLIFY_AIMS, ("fraction of the faces", "face count", "error bound"))
    if o.aim == "target":
        _, o.target = imgui.slider_float("fraction##simplify", float(o.target), 0.001, 1.0, "%.3f",
                                         int(imgui.SliderFlags_.logarithmic))
    elif o.aim == "faces":
        _, o.faces = imgui.input_int("faces##simplify", int(o.faces))
    elif o.epsilon is None:
        imgui.text_disabled("epsilon: 0.5% of the diagonal")
        imgui.same_line()
        if imgui.small_button("set##simplify.epsilon"):
            o.epsilon = ops.ENVELOPE_FRACTION * ops.diagonal(ds)
    else:
        _, o.epsilon = imgui.input_float("epsilon##simplify", float(o.epsilon), 0.0, 0.0, "%.5g")
    _draw_params(o.simplify_method, spec, o.values.setdefault(o.simplify_method, {}), ds, skip=_AIM_PARAMS)


def _draw_operation(o, ds) -> None:
    """The parameters of the chosen operation (its spec's widgets; transform and simplify have their own)."""
    if o.operation == "simplify":
        _draw_simplify(o, ds)
        return
    if o.operation == "transform":
        _draw_transform(o, ds)
        return
    if o.operation == "smooth":
        _, o.smooth_method = combo_value("method##smooth", o.smooth_method,
                                         [m for m in SMOOTH_METHODS if m in ops.SMOOTH_METHODS])
        name = f"smooth:{o.smooth_method}"
    elif o.operation == "subdivide":
        _, o.adaptive = imgui.checkbox("adaptive (where curvature or a scalar is high)", o.adaptive)
        name = "adaptive" if o.adaptive else "subdivide"
    else:
        name = o.operation
    if o.operation == "curvature":
        _, o.curvature = combo_value("colour by", o.curvature, CURVATURE_KINDS)
    try:
        spec = ops.operation_spec(name)
    except DatasetError:
        imgui.text_disabled(f"{name}: not available in this installation")
        return
    imgui.text_wrapped(spec.summary)
    _draw_params(name, spec, o.values.setdefault(name, {}), ds)


def _draw_transform(o, ds) -> None:
    _, o.transform = combo_value("transform", o.transform, TRANSFORM_KINDS)
    k = o.transform
    if k == "translate":
        _, o.translate = float3("offset", o.translate, 0.01 * max(ops.diagonal(ds), 1e-9))
    elif k == "rotate":
        _, axis = float3("axis", o.rotate[:3], 0.01)
        _, deg = imgui.slider_float("degrees", float(o.rotate[3]), -180.0, 180.0)
        o.rotate = [*axis, float(deg)]
    elif k == "scale":
        _, o.scale = float3("factors", o.scale, 0.01)
    elif k == "matrix":
        for r in range(4):
            _, row = imgui.input_float4(f"row {r}", o.matrix[4 * r:4 * r + 4])
            o.matrix[4 * r:4 * r + 4] = [float(x) for x in row]
    elif k == "warp":
        _, o.warp_attribute = combo_value("attribute", o.warp_attribute, list(getattr(ds, "point_data", {})) or [""])
        _, o.warp_factor = imgui.input_float("factor##warp", float(o.warp_factor), 0.0, 0.0, "%.4g")
    else:
        _, o.axis = combo_value("axis", o.axis, AXES)
        if k == "taper":
            _, o.factor = imgui.input_float("factor##taper", float(o.factor), 0.0, 0.0, "%.4g")
        else:
            _, o.angle = imgui.slider_float(f"degrees##{k}", float(o.angle), -360.0, 360.0)


def _draw_lod(state, o, ly) -> None:
    entry = o.lod.get(ly.uid) if ly is not None else None
    if entry is None:
        return
    pm = entry["pm"]
    imgui.separator_text("Level of detail")
    changed, n = imgui.slider_int("faces##lod", int(entry["faces"]), int(pm.n_faces_min), int(pm.n_faces_max))
    if changed:
        commands.set_lod(state, ly, n)
    imgui.text(f"{ly.dataset.n_faces:,} faces, {ly.dataset.n_points:,} vertices "
               f"({pm.n_faces_min:,}..{pm.n_faces_max:,})")


def _draw_colour(state, o, ly) -> None:
    """A layer with curvature attributes: which one colours it (symmetric range about zero)."""
    if ly is None or "mean_curvature" not in getattr(ly.dataset, "point_data", {}):
        return
    imgui.separator_text("Curvature colormap")
    changed, o.curvature = combo_value("shown##curvature", o.curvature, CURVATURE_KINDS)
    if changed or imgui.small_button("colour by it##curvature"):
        commands.color_by_curvature(state, ly, o.curvature)


def _draw_run(state, o, ly) -> None:
    imgui.separator()
    _, o.hausdorff = imgui.checkbox("Hausdorff distance to the input", o.hausdorff)
    running = [j for j in state.jobs.running if j.name.startswith("mesh ")]
    usable = ly is not None and (isinstance(ly.dataset, TriangleMesh) or o.operation == "transform")
    if run_controls("mesh", running, usable):
        commands.mesh_process(state, ly)
    if o.report:
        imgui.text_wrapped(o.report.split(" | ")[0])
        _draw_summary(o.summary)


_ROWS = (("faces", "faces"), ("vertices", "vertices"), ("boundary edges", "boundary_edges"),
         ("non-manifold edges", "nonmanifold_edges"), ("watertight", "watertight"), ("manifold", "manifold"),
         ("min angle", "min_angle"))


def _cell(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return f"{v:.1f}°" if isinstance(v, float) else f"{v:,}"


def _draw_summary(summary: dict) -> None:
    """The last run's before/after metrics as a table, and the Hausdorff distance."""
    if not summary or not imgui.begin_table("##mesh metrics", 3, int(imgui.TableFlags_.borders_inner_h)):
        return
    for head in ("", "before", "after"):
        imgui.table_setup_column(head)
    imgui.table_headers_row()
    for label, key in _ROWS:
        imgui.table_next_row()
        for col, text in enumerate((label, _cell(summary["before"].get(key)), _cell(summary["after"].get(key)))):
            imgui.table_set_column_index(col)
            imgui.text(text)
    imgui.end_table()
    if summary.get("hausdorff") is not None:
        imgui.text(f"Hausdorff {summary['hausdorff']:.3%} of the diagonal ({summary['hausdorff_abs']:.4g})")


def draw_mesh_panel(state, view) -> None:
    """The Mesh processing panel: input, operation and its parameters, Run / Cancel, the LOD slider of a
    progressive mesh and the last before/after metrics.

    Parameters
    ----------
    state : AppState
        The viewer's model.
    view : ViewRuntime
        The window's runtime.
    """
    o = state.options.mesh
    ly = _input(state, o)
    _, o.operation = combo_value("operation", o.operation, MESH_OPERATIONS, MESH_OPERATION_LABELS)
    if ly is not None and (isinstance(ly.dataset, TriangleMesh) or o.operation == "transform"):
        _draw_operation(o, ly.dataset)
    _draw_run(state, o, ly)
    _draw_lod(state, o, ly)
    _draw_colour(state, o, ly)

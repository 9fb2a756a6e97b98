"""The mesh operations by name, with their parameters and the defaults derived from the data: what the
``splatview simplify / smooth / subdivide / remesh / transform / lod`` commands and the viewer's Mesh
processing panel offer.

:data:`SIMPLIFY_METHODS` (``decimate``, ``cluster``, ``floating``, ``qem``, ``envelope``, ``progressive``),
:data:`SMOOTH_METHODS` (``laplacian``, ``cotan``, ``taubin``, ``curvature``) and :data:`OPERATIONS`
(``curvature``, ``subdivide``, ``adaptive``, ``remesh``) map each name to an :class:`OperationSpec`: a
one-line summary, its parameters (:class:`Param`: name, type, help, range, fixed default) and the runner.
Parameters left out are derived from the data where the operation has a natural scale (a clustering cell of
1/64 of the bounding-box diagonal, an envelope of 0.5% of it, the input's mean edge length for remeshing, the
75th percentile of the refinement value as the adaptive threshold) and otherwise take their fixed default;
:class:`OperationResult` says which (``"given"``, ``"default"``, ``"data"``, ``"target"``: searched to meet
a face target).

Simplification takes one of three aims: a fraction of the input's faces (``target``), a face count
(``faces``) or an error bound (``epsilon``, a distance in the mesh's units): the maximum distance of
decimation, the quadric error bound of QEM (an RMS distance to the merged planes), the envelope width, or
the cell size / radius of the clusterings. :func:`run_simplify` runs one, :func:`run_operation`
any operation, :func:`run_transform` the transforms of any dataset, :func:`summarize` compares the input
and the result (counts, boundary and non-manifold edges, watertightness, minimum angle, Hausdorff distance).
"""
from __future__ import annotations

import inspect
import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from splatview.algorithms.core.datasets import Dataset, DatasetError, TriangleMesh
from splatview.algorithms.core.params import Param, find_param
from splatview.algorithms.core.progress import CancelToken, ProgressFn, Stepper, report
from splatview.algorithms.mesh import cluster as _cluster
from splatview.algorithms.mesh import curvature as _curvature
from splatview.algorithms.mesh import decimate as _decimate
from splatview.algorithms.mesh import envelope as _envelope
from splatview.algorithms.mesh import progressive as _progressive
from splatview.algorithms.mesh import qem as _qem
from splatview.algorithms.mesh import remesh as _remesh
from splatview.algorithms.mesh import smoothing as _smoothing
from splatview.algorithms.mesh import subdivide as _subdivide
from splatview.algorithms.mesh import transforms as _transforms
from splatview.algorithms.mesh.common import mesh_arrays, target_face_count
from splatview.algorithms.reconstruct.metrics import compare, mesh_metrics

__all__ = ["Param", "OperationSpec", "OperationResult", "SIMPLIFY_METHODS", "SMOOTH_METHODS", "OPERATIONS",
           "TRANSFORMS", "operation_spec", "operation_defaults", "run_operation", "run_simplify", "run_transform",
           "summarize", "summary_lines", "describe_values", "diagonal", "mean_edge_length", "load_progressive"]

#: fraction of the bounding-box diagonal of the default clustering cell / floating radius
CLUSTER_CELL_FRACTION = 1.0 / 64.0
#: fraction of the bounding-box diagonal of the default envelope width
ENVELOPE_FRACTION = 0.005


@dataclass(frozen=True)
class OperationSpec:
    """A mesh operation: its name, a one-line summary, its parameters, the function deriving defaults from the
    mesh (``derive(mesh) -> dict``, a subset of the parameter names; may be slow, e.g. curvature), the
    runner ``run(mesh, values, progress, cancel) -> TriangleMesh`` and the Dataset wrapper it calls (whose
    keyword arguments the parameters are; None where the runner maps them, as for progressive meshes)."""

    name: str
    summary: str
    params: tuple[Param, ...]
    run: Callable[..., Any]
    derive: Callable[[TriangleMesh], dict] | None = None
    wrapper: Callable[..., Any] | None = None

    def param(self, name: str) -> Param:
        """The parameter called ``name``.

        Parameters
        ----------
        name : str

        Returns
        -------
        Param

        Raises
        ------
        DatasetError
            For a name the operation does not take, naming the ones it does.
        """
        return find_param(self.params, name, self.name)


@dataclass
class OperationResult:
    """What an operation made: the result mesh (or dataset, for transforms), the values it used with where
    each came from (``"given"``, ``"default"``, ``"data"``, ``"target"``), the seconds it took, and for
    ``progressive`` the :class:`~splatview.algorithms.mesh.progressive.ProgressiveMesh` (else None)."""

    name: str
    mesh: Dataset
    used: dict = field(default_factory=dict)
    sources: dict = field(default_factory=dict)
    seconds: float = 0.0
    progressive: Any = None


# ----------------------------------------------------------------------------- helpers

def diagonal(mesh) -> float:
    """The bounding-box diagonal of a mesh's vertices.

    Parameters
    ----------
    mesh : Dataset
        Any dataset with points.

    Returns
    -------
    float
        0.0 for no points.
    """
    p = np.asarray(mesh.points, np.float64)
    return float(np.linalg.norm(p.max(axis=0) - p.min(axis=0))) if len(p) else 0.0


def mean_edge_length(mesh: TriangleMesh) -> float:
    """The mean length of a mesh's distinct edges.

    Parameters
    ----------
    mesh : TriangleMesh

    Returns
    -------
    float
    """
    v, f = mesh_arrays(mesh, who="mean edge length")
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    e = np.unique(e, axis=0)
    return float(np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1).mean())


def _call(fn: Callable, *args, progress=None, cancel=None, **kw):
    """``fn(*args, **kw)`` with ``progress`` / ``cancel`` passed when it takes them."""
    try:
        names = inspect.signature(fn).parameters
    except (TypeError, ValueError):
        names = {}
    if "progress" in names:
        kw["progress"] = progress
    if "cancel" in names:
        kw["cancel"] = cancel
    report(None, cancel, 0.0)
    return fn(*args, **kw)


def _triangles(mesh, who: str) -> TriangleMesh:
    if not isinstance(mesh, TriangleMesh):
        raise DatasetError(f"{who}: needs a triangle mesh, got {type(mesh).__name__}")
    if mesh.n_faces == 0:
        raise DatasetError(f"{who}: the mesh has no triangles")
    return mesh


def _count_of(mesh: TriangleMesh, values: dict, who: str) -> int | None:
    """The face count a target fraction or count of ``values`` asks for (None when neither is given)."""
    if values.get("target") is None and values.get("faces") is None:
        return None
    return target_face_count(mesh.n_faces, target=values.get("target"), faces=values.get("faces"), who=who)


# ----------------------------------------------------------------------------- simplification runners

_TARGET = Param("target", "float", "fraction of the input's faces to keep, in (0, 1]", optional=True, lo=0.0,
                hi=1.0, positive=True)
_FACES = Param("faces", "int", "number of faces to keep", optional=True, lo=1)
_PLACEMENT = Param("placement", "choice", "where a collapse puts the kept vertex: optimal (the quadric's minimum) "
                   "or endpoint (an input position)", "optimal", choices=("optimal", "endpoint"))


def _run_decimate(mesh, values, progress, cancel) -> TriangleMesh:
    return _call(_decimate.decimate, mesh, target=values.get("target"), faces=values.get("faces"),
                 max_error=values.get("max_error"), feature_angle=values["feature_angle"], progress=progress,
                 cancel=cancel)


def _run_qem(mesh, values, progress, cancel) -> TriangleMesh:
    return _call(_qem.simplify_qem, mesh, target=values.get("target"), faces=values.get("faces"),
                 max_error=values.get("max_error"), attributes=values.get("attributes") or (),
                 attribute_weight=values["attribute_weight"], placement=values["placement"], progress=progress,
                 cancel=cancel)


def _run_envelope(mesh, values, progress, cancel) -> TriangleMesh:
    return _call(_envelope.simplify_envelope, mesh, values["epsilon"], target=values.get("target"),
                 faces=values.get("faces"), progress=progress, cancel=cancel)


def _run_cluster(mesh, values, progress, cancel) -> TriangleMesh:
    if values.get("divisions") is not None:
        return _call(_cluster.vertex_cluster, mesh, divisions=values["divisions"], progress=progress, cancel=cancel)
    return _call(_cluster.vertex_cluster, mesh, cell=values["cell"], progress=progress, cancel=cancel)


def _run_floating(mesh, values, progress, cancel) -> TriangleMesh:
    return _call(_cluster.floating_cluster, mesh, radius=values["radius"], progress=progress, cancel=cancel)


def _run_progressive(mesh, values, progress, cancel):
    pm = _call(_progressive.progressive_mesh, mesh, placement=values["placement"], progress=progress, cancel=cancel)
    n = _count_of(mesh, values, "progressive")
    level = pm.mesh(faces=pm.n_faces_min if n is None else n, source=mesh)
    return level, pm


def _cluster_defaults(mesh) -> dict:
    return {"cell": diagonal(mesh) * CLUSTER_CELL_FRACTION}


def _floating_defaults(mesh) -> dict:
    return {"radius": diagonal(mesh) * CLUSTER_CELL_FRACTION}


def _envelope_defaults(mesh) -> dict:
    return {"epsilon": diagonal(mesh) * ENVELOPE_FRACTION}


SIMPLIFY_METHODS: dict[str, OperationSpec] = {}
SIMPLIFY_METHODS["decimate"] = OperationSpec(
    "decimate", "Schroeder's vertex removal (distance to plane / edge), feature edges and topology kept; "
    "the kept vertices are a subset of the input",
    (_TARGET, _FACES,
     Param("max_error", "float", "largest distance of a removed vertex to the re-triangulated surface",
           optional=True, positive=True),
     Param("feature_angle", "float", "dihedral angle (degrees) above which an edge is a kept feature", 30.0,
           lo=0.0, hi=180.0)),
    _run_decimate, wrapper=_decimate.decimate)
SIMPLIFY_METHODS["cluster"] = OperationSpec(
    "cluster", "Rossignac-Borrel vertex clustering on a uniform grid (one representative per cell by "
    "importance)",
    (Param("cell", "float", "grid cell size (default: 1/64 of the diagonal, or searched for a face target)",
           optional=True, positive=True),
     Param("divisions", "int", "grid cells along the longest side (instead of a cell size)", optional=True,
           lo=1, hi=4096)),
    _run_cluster, _cluster_defaults, _cluster.vertex_cluster)
SIMPLIFY_METHODS["floating"] = OperationSpec(
    "floating", "Low-Tan floating-cell clustering: cells centred on vertices in order of importance",
    (Param("radius", "float", "cell radius (default: 1/64 of the diagonal, or searched for a face target)",
           optional=True, positive=True),),
    _run_floating, _floating_defaults, _cluster.floating_cluster)
SIMPLIFY_METHODS["qem"] = OperationSpec(
    "qem", "Garland-Heckbert quadric error edge collapse (boundary quadrics, link and flip checks)",
    (_TARGET, _FACES,
     Param("max_error", "float", "skip collapses whose quadric error (an RMS distance to the merged planes) "
           "exceeds this", optional=True, positive=True),
     Param("attributes", "names", "point attributes (or normals, colors) the quadrics also preserve",
           optional=True),
     Param("attribute_weight", "float", "weight of those attributes (their range counts as this many "
           "diagonals)", 1.0, lo=0.0),
     _PLACEMENT),
    _run_qem, wrapper=_qem.simplify_qem)
SIMPLIFY_METHODS["envelope"] = OperationSpec(
    "envelope", "Cohen's simplification envelopes: the result stays within epsilon/2 offsets of the input "
    "(Hausdorff distance <= epsilon)",
    (Param("epsilon", "float", "envelope width (default: 0.5% of the diagonal)", optional=True, positive=True),
     _TARGET, _FACES),
    _run_envelope, _envelope_defaults, _envelope.simplify_envelope)
SIMPLIFY_METHODS["progressive"] = OperationSpec(
    "progressive", "Hoppe's progressive mesh: base mesh plus vertex splits; the level at the target (default "
    "the base mesh)",
    (_TARGET, _FACES, _PLACEMENT),
    _run_progressive)


# ----------------------------------------------------------------------------- smoothing, curvature, refinement

def _smoother(method: str) -> Callable:
    def run(mesh, values, progress, cancel) -> TriangleMesh:
        kw = {k: values[k] for k in ("iterations", "k", "mu", "boundary") if values.get(k) is not None}
        return _call(_smoothing.smooth, mesh, method=method, progress=progress, cancel=cancel, **kw)
    return run


_SMOOTH_SUMMARIES = {
    "laplacian": "Laplacian smoothing with uniform weights",
    "cotan": "Laplacian smoothing with cotangent weights",
    "taubin": "Taubin lambda|mu smoothing (does not shrink)",
    "curvature": "curvature-weighted diffusion: little smoothing where the curvature is high (creases kept)",
}

SMOOTH_METHODS: dict[str, OperationSpec] = {}
for _name, _summary in _SMOOTH_SUMMARIES.items():
    _params = [Param("iterations", "int", "smoothing steps", 10, lo=0, hi=_smoothing.MAX_ITERATIONS),
               Param("k", "float", "diffusivity (lambda) per step", 0.5, positive=True, hi=1.0)]
    if _name == "taubin":
        _params.append(Param("mu", "float", "the negative (inflating) step; default from k and the pass-band",
                             optional=True, hi=0.0))
    _params.append(Param("boundary", "choice", "boundary vertices: fixed or smoothed along the boundary",
                         "fixed", choices=("fixed", "smooth")))
    SMOOTH_METHODS[_name] = OperationSpec(_name, _SMOOTH_SUMMARIES[_name], tuple(_params), _smoother(_name),
                                          wrapper=_smoothing.smooth)


def _run_curvature(mesh, values, progress, cancel) -> TriangleMesh:
    return _call(_curvature.curvature, mesh, progress=progress, cancel=cancel)


def _run_subdivide(mesh, values, progress, cancel) -> TriangleMesh:
    return _call(_subdivide.loop_subdivide, mesh, levels=values["levels"], progress=progress, cancel=cancel)


def _refine_values(mesh, by: str) -> np.ndarray:
    if by == "curvature":
        return np.asarray(_subdivide.curvature_magnitude(*mesh_arrays(mesh, who="adaptive")), np.float64)
    if by not in mesh.point_data:
        have = ", ".join(mesh.point_data) or "none"
        raise DatasetError(f"adaptive: the mesh has no point attribute {by!r} (it has: {have})")
    a = np.asarray(mesh.point_data[by], np.float64)
    return a if a.ndim == 1 else np.linalg.norm(a.reshape(len(a), -1), axis=1)


def _adaptive_defaults(mesh, values: dict) -> dict:
    vals = _refine_values(mesh, values.get("by") or "curvature")
    return {"threshold": float(np.percentile(vals, 75))}


def _run_adaptive(mesh, values, progress, cancel) -> TriangleMesh:
    return _call(_subdivide.adaptive_refine, mesh, by=values["by"], threshold=values["threshold"],
                 levels=values["levels"], progress=progress, cancel=cancel)


def _remesh_defaults(mesh) -> dict:
    return {"edge_length": mean_edge_length(mesh)}


def _run_remesh(mesh, values, progress, cancel) -> TriangleMesh:
    return _call(_remesh.remesh, mesh, edge_length=values.get("edge_length"), size_field=values.get("size_field"),
                 iterations=values["iterations"], feature_angle=values["feature_angle"],
                 progress=progress, cancel=cancel)


OPERATIONS: dict[str, OperationSpec] = {}
OPERATIONS["curvature"] = OperationSpec(
    "curvature", "mean and Gaussian curvature as point attributes", (), _run_curvature,
    wrapper=_curvature.curvature)
OPERATIONS["subdivide"] = OperationSpec(
    "subdivide", "Loop subdivision (x4 faces per level), attributes interpolated",
    (Param("levels", "int", "subdivision levels (the face count is capped)", 1, lo=1, hi=_subdivide.MAX_LEVELS),),
    _run_subdivide, wrapper=_subdivide.loop_subdivide)
OPERATIONS["adaptive"] = OperationSpec(
    "adaptive", "adaptive refinement where the curvature (largest |principal curvature|) or a "
    "scalar exceeds a threshold (conforming)",
    (Param("by", "choice", "what drives the refinement: curvature or a point attribute", "curvature",
           choices=("curvature",), free=True),
     Param("threshold", "float", "split faces whose value exceeds this (default: the value's 75th percentile)",
           optional=True),
     Param("levels", "int", "refinement levels", 1, lo=1, hi=_subdivide.MAX_LEVELS)),
    _run_adaptive, wrapper=_subdivide.adaptive_refine)
OPERATIONS["remesh"] = OperationSpec(
    "remesh", "isotropic remeshing: split, collapse, flip, relax, project (feature edges kept)",
    (Param("edge_length", "float", "target edge length (default: the input's mean edge length; with a size "
           "field the length at the median curvature or the middle of the scalar's range)",
           optional=True, positive=True),
     Param("size_field", "choice", "target lengths from the curvature or a point attribute instead",
           optional=True, choices=("curvature",), free=True),
     Param("iterations", "int", "remeshing rounds", 10, lo=1, hi=1000),
     Param("feature_angle", "float", "dihedral angle (degrees) above which an edge is kept as a feature", 45.0,
           lo=0.0, hi=180.0)),
    _run_remesh, _remesh_defaults, _remesh.remesh)


def operation_spec(name: str) -> OperationSpec:
    """The spec of operation ``name``: a simplification method, a smoothing method (``smooth:laplacian``, or
    the bare name where it is not also another operation's) or one of :data:`OPERATIONS`.

    Parameters
    ----------
    name : str
        ``"qem"``, ``"smooth:taubin"``, ``"subdivide"``, ...

    Returns
    -------
    OperationSpec

    Raises
    ------
    DatasetError
        For an unknown name, naming the choices.
    """
    if name.startswith("smooth:"):
        spec = SMOOTH_METHODS.get(name[len("smooth:"):])
    else:
        spec = SIMPLIFY_METHODS.get(name) or OPERATIONS.get(name) or SMOOTH_METHODS.get(name)
    if spec is None:
        have = [*SIMPLIFY_METHODS, *(f"smooth:{m}" for m in SMOOTH_METHODS), *OPERATIONS]
        raise DatasetError(f"unknown mesh operation {name!r} (choices: {', '.join(have) or 'none installed'})")
    return spec


def _fill(spec: OperationSpec, mesh: TriangleMesh, given: dict) -> tuple[dict, dict]:
    values, sources = {}, {}
    for k, v in given.items():
        if v is not None:
            values[k] = spec.param(k).check(v, spec.name)
            sources[k] = "given"
    derived = {}
    missing = [p.name for p in spec.params if values.get(p.name) is None]
    if spec is OPERATIONS.get("adaptive"):
        values.setdefault("by", "curvature")
        sources.setdefault("by", "default")
        if values.get("threshold") is None:
            derived = _adaptive_defaults(mesh, values)
    elif spec.derive is not None and missing:
        derived = spec.derive(mesh)
    for p in spec.params:
        if values.get(p.name) is not None:
            continue
        if derived.get(p.name) is not None:
            values[p.name], sources[p.name] = p.check(derived[p.name], spec.name), "data"
        elif p.fixed is not None:
            values[p.name], sources[p.name] = p.fixed, "default"
        elif not p.optional:
            raise DatasetError(f"{spec.name}: {p.name} needs a value")
    return values, sources


def operation_defaults(name: str, mesh: TriangleMesh, params: dict | None = None) -> tuple[dict, dict]:
    """The values operation ``name`` would use on ``mesh``: the given ones checked, the others derived from the
    data or their fixed defaults (what a panel shows before Run).

    Parameters
    ----------
    name : str
        As :func:`operation_spec` takes.
    mesh : TriangleMesh
    params : dict, optional
        Parameter name -> value (``None``: from the data / the default).

    Returns
    -------
    values : dict
        Parameter name -> value (None where the operation chooses).
    sources : dict
        Parameter name -> ``"given"``, ``"data"`` or ``"default"``.

    Raises
    ------
    DatasetError
        As :func:`run_operation`.
    """
    spec = operation_spec(name)
    return _fill(spec, _triangles(mesh, spec.name), dict(params or {}))


def run_operation(name: str, mesh: TriangleMesh, params: dict | None = None, *, progress: ProgressFn | None = None,
                  cancel: CancelToken | None = None) -> OperationResult:
    """Run operation ``name`` (see :func:`operation_spec`) on ``mesh``: the given parameters, the others from
    the data or their fixed defaults.

    Parameters
    ----------
    name : str
        A simplification or smoothing method, or one of :data:`OPERATIONS`.
    mesh : TriangleMesh
        The input (at least one triangle).
    params : dict, optional
        Parameter name -> value (``None``: from the data / the default).
    progress : callable (fraction, message), optional
    cancel : CancelToken, optional

    Returns
    -------
    OperationResult

    Raises
    ------
    DatasetError
        For an unknown operation or parameter, a bad value, an input that is not a triangle mesh, or the
        operation's own refusal.
    Cancelled
        When ``cancel`` is set.
    """
    spec = operation_spec(name)
    mesh = _triangles(mesh, spec.name)
    t0 = time.perf_counter()
    values, sources = _fill(spec, mesh, dict(params or {}))
    out = spec.run(mesh, values, Stepper(progress, cancel), cancel)
    pm = None
    if isinstance(out, tuple):
        out, pm = out
    return OperationResult(spec.name, out, values, sources, time.perf_counter() - t0, pm)


def _search_scale(mesh, spec: OperationSpec, key: str, n_target: int, progress, cancel, rounds: int = 10):
    """A clustering cell (or radius) giving about ``n_target`` faces: faces scale about as the scale^-2, so a
    guess rescales by the square root of the ratio until the target is bracketed, then the power law through
    the bracket's ends (or its geometric middle) is followed; the closest result is kept."""
    h = diagonal(mesh) * CLUSTER_CELL_FRACTION
    best, lo, hi = None, None, None        # lo: a scale giving too many faces, hi: too few
    step = Stepper(progress, cancel)
    for i in range(rounds):
        res = spec.run(mesh, {key: h}, step.sub(i / rounds, (i + 1) / rounds), cancel)
        m = res.n_faces
        if m and (best is None or abs(m - n_target) < abs(best[1].n_faces - n_target)):
            best = (h, res)
        if m and abs(m - n_target) <= 0.01 * n_target:
            break
        if m > n_target:
            lo = (h, m)
        else:
            hi = (h, max(m, 1))
        if lo is None or hi is None:
            h *= float(np.clip(math.sqrt(max(m, 1) / n_target), 0.25, 4.0))
            continue
        (h0, m0), (h1, m1) = lo, hi
        slope = math.log(m1 / m0) / math.log(h1 / h0) if m1 != m0 else 0.0
        h = h0 * math.exp(math.log(n_target / m0) / slope) if slope < 0 else math.sqrt(h0 * h1)
        if not (min(h0, h1) < h < max(h0, h1)):
            h = math.sqrt(h0 * h1)
    if best is None:
        raise DatasetError(f"{spec.name}: no cell size gives triangles for {n_target:,} faces")
    return best


def run_simplify(name: str, mesh: TriangleMesh, *, target: float | None = None, faces: int | None = None,
                 epsilon: float | None = None, progress: ProgressFn | None = None, cancel: CancelToken | None = None,
                 **params) -> OperationResult:
    """Simplify ``mesh`` by method ``name`` of :data:`SIMPLIFY_METHODS` toward one aim: a fraction of its faces
    (``target``), a face count (``faces``) or an error bound (``epsilon``, a distance: decimation's maximum
    error, QEM's error bound, the envelope width, the clustering cell or radius).

    Without an aim the subset methods keep half the faces, the clusterings use a cell of 1/64 of the diagonal,
    the envelope a width of 0.5% of it and progressive meshes write their base mesh. Clusterings given a face
    target search the cell size that meets it (up to ten clusterings); their face counts change in steps with
    the scale, so the target is met only as closely as one scale allows (a few percent on a grid, about 10%
    for floating cells on a uniform mesh).

    Parameters
    ----------
    name : str
        A key of :data:`SIMPLIFY_METHODS`.
    mesh : TriangleMesh
        The input.
    target : float, optional
        Fraction of the faces to keep, in (0, 1].
    faces : int, optional
        Number of faces to keep.
    epsilon : float, optional
        Error bound (> 0, the mesh's units).
    progress, cancel
        Progress callback and cancel token.
    **params
        The method's other parameters (``feature_angle``, ``divisions``, ...).

    Returns
    -------
    OperationResult
        ``progressive`` holds the progressive mesh for that method.

    Raises
    ------
    DatasetError
        For an unknown method, two aims at once, an aim the method cannot take, bad values, an input that is
        not a triangle mesh.
    Cancelled
        When ``cancel`` is set.
    """
    spec = SIMPLIFY_METHODS.get(name)
    if spec is None:
        raise DatasetError(f"unknown simplification method {name!r} (choices: {', '.join(SIMPLIFY_METHODS)})")
    mesh = _triangles(mesh, name)
    aims = [k for k, v in (("target", target), ("faces", faces), ("epsilon", epsilon)) if v is not None]
    if len(aims) > 1 and not (name == "envelope" and "epsilon" in aims and len(aims) == 2):
        raise DatasetError(f"{name}: give one of a target fraction, a face count or an epsilon, not "
                           f"{' and '.join(aims)}")
    if epsilon is not None:
        epsilon = Param("epsilon", "float", "", positive=True).check(epsilon, name)
    n_target = None if target is None and faces is None else target_face_count(
        mesh.n_faces, target=target, faces=faces, who=name)
    given = dict(params)
    if name in ("cluster", "floating"):
        key = "cell" if name == "cluster" else "radius"
        if epsilon is not None:
            given[key] = epsilon
        elif n_target is not None and given.get(key) is None and given.get("divisions") is None:
            t0 = time.perf_counter()
            h, res = _search_scale(mesh, spec, key, n_target, progress, cancel)
            return OperationResult(name, res, {key: h}, {key: "target"}, time.perf_counter() - t0)
    elif epsilon is not None:
        if name in ("decimate", "qem"):
            given["max_error"] = epsilon
        elif name == "envelope":
            given["epsilon"] = epsilon
        else:
            raise DatasetError(f"{name}: takes a target fraction or a face count, not an epsilon")
    if name in ("decimate", "qem", "envelope", "progressive"):
        if target is not None:
            given["target"] = target
        if faces is not None:
            given["faces"] = faces
    return run_operation(name, mesh, given, progress=progress, cancel=cancel)


def load_progressive(path) -> Any:
    """Read a progressive mesh written by ``ProgressiveMesh.save``.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    ProgressiveMesh

    Raises
    ------
    DatasetError
        When the file is not a progressive mesh.
    """
    return _progressive.load_progressive(path)


# ----------------------------------------------------------------------------- transforms

#: the transforms of :func:`run_transform` with the values each takes
TRANSFORMS = {
    "matrix": "16 numbers, row-major 4x4",
    "translate": "X Y Z",
    "rotate": "axis X Y Z and degrees",
    "scale": "one factor, or SX SY SZ",
    "taper": "axis and factor",
    "twist": "axis and degrees over the extent",
    "bend": "axis and degrees over the extent",
    "warp": "a scalar (along the normals) or vector point attribute, and a factor",
}


def run_transform(ds: Dataset, kind: str, *, matrix=None, translate=None, rotate=None, scale=None, axis: str = "z",
                  factor: float | None = None, angle: float | None = None, attribute: str | None = None,
                  center=None) -> OperationResult:
    """Move the points of any dataset by one of :data:`TRANSFORMS` (cells and attributes untouched).

    Parameters
    ----------
    ds : Dataset
        Any dataset.
    kind : str
        ``"matrix"``, ``"translate"``, ``"rotate"``, ``"scale"``, ``"taper"``, ``"twist"``, ``"bend"`` or
        ``"warp"``.
    matrix : (4, 4) or 16 numbers, optional
        For ``"matrix"``.
    translate : 3 numbers, optional
    rotate : 4 numbers, optional
        Axis and degrees.
    scale : 1 or 3 numbers, optional
    axis : str
        ``"x"``, ``"y"`` or ``"z"`` for taper, twist and bend.
    factor : float, optional
        Taper factor or warp factor (warp default 1).
    angle : float, optional
        Twist or bend angle in degrees.
    attribute : str, optional
        Warp: a point attribute, scalar (along the vertex normals) or 3-vector.
    center : 3 numbers, optional
        Centre of rotation and scaling (default the origin).

    Returns
    -------
    OperationResult
        ``mesh`` is the transformed dataset (an ImageData under a rotation becomes a StructuredGrid).

    Raises
    ------
    DatasetError
        For an unknown kind, missing or bad values, an unknown attribute.
    """
    t0 = time.perf_counter()
    if kind not in TRANSFORMS:
        raise DatasetError(f"transform: unknown kind {kind!r} (choices: {', '.join(TRANSFORMS)})")
    used: dict = {}
    if kind in ("matrix", "translate", "rotate", "scale"):
        if kind == "matrix":
            if matrix is None:
                raise DatasetError("transform: matrix needs 16 numbers")
            m = np.asarray(matrix, np.float64)
            if m.size != 16:
                raise DatasetError(f"transform: matrix needs 16 numbers, got {m.size}")
            m = m.reshape(4, 4)
            used["matrix"] = m.ravel().tolist()
        else:
            value = {"translate": translate, "rotate": rotate, "scale": scale}[kind]
            if value is None:
                raise DatasetError(f"transform: {kind} needs {TRANSFORMS[kind]}")
            value = np.atleast_1d(np.asarray(value, np.float64))
            if kind == "scale" and value.size == 1:
                value = np.repeat(value, 3)
            used[kind] = value.tolist()
            m = _transforms.affine_matrix(**{kind: value}, center=center)
        out = _transforms.transform(ds, m)
    elif kind == "warp":
        if attribute is None:
            raise DatasetError("transform: warp needs a point attribute (a scalar or a 3-vector)")
        pd = getattr(ds, "point_data", {})
        if attribute not in pd:
            raise DatasetError(f"transform: no point attribute {attribute!r} (have: {', '.join(pd) or 'none'})")
        a = np.asarray(pd[attribute])
        f = 1.0 if factor is None else float(factor)
        vector = a.ndim == 2 and a.shape[1] == 3
        out = _transforms.warp(ds, **({"vector": attribute} if vector else {"scalar": attribute}), factor=f)
        used.update(attribute=attribute, factor=f)
    else:
        if axis not in ("x", "y", "z"):
            raise DatasetError(f"transform: axis must be x, y or z, got {axis!r}")
        if kind == "taper":
            if factor is None:
                raise DatasetError("transform: taper needs a factor")
            out = _transforms.taper(ds, axis=axis, factor=float(factor))
            used.update(axis=axis, factor=float(factor))
        else:
            if angle is None:
                raise DatasetError(f"transform: {kind} needs an angle in degrees")
            out = getattr(_transforms, kind)(ds, axis=axis, angle=float(angle))
            used.update(axis=axis, angle=float(angle))
    return OperationResult(kind, out, used, dict.fromkeys(used, "given"), time.perf_counter() - t0)


# ----------------------------------------------------------------------------- reports

def _side(mesh) -> dict:
    if not isinstance(mesh, TriangleMesh) or mesh.n_faces == 0:
        return {"faces": getattr(mesh, "n_cells", 0), "vertices": mesh.n_points, "boundary_edges": None,
                "nonmanifold_edges": None, "watertight": None, "manifold": None, "min_angle": None}
    m = mesh_metrics(mesh)
    return {"faces": m["triangles"], "vertices": m["vertices"], "boundary_edges": m["boundary_edges"],
            "nonmanifold_edges": m["nonmanifold_edges"], "watertight": bool(m["watertight"]),
            "manifold": m["nonmanifold_edges"] == 0 and m["nonmanifold_vertices"] == 0,
            "min_angle": m.get("min_angle")}


def summarize(before: Dataset, after: Dataset, *, hausdorff: bool = True, samples: int = 20_000,
              progress: ProgressFn | None = None, cancel: CancelToken | None = None) -> dict:
    """Compare an operation's input and result: counts, topology, triangle quality and the Hausdorff distance
    between the two surfaces (:func:`~splatview.algorithms.reconstruct.metrics.compare`).

    Parameters
    ----------
    before, after : Dataset
        The input and the result (metrics beyond the counts only for triangle meshes).
    hausdorff : bool
        Whether to measure the distance (both must be meshes with triangles; skipped otherwise).
    samples : int
        Samples per surface of the distance.
    progress, cancel
        Progress callback and cancel token (of the distance).

    Returns
    -------
    dict
        ``before`` and ``after``: dicts of ``faces``, ``vertices``, ``boundary_edges``, ``nonmanifold_edges``,
        ``watertight``, ``manifold`` (no non-manifold edge or vertex) and ``min_angle`` (degrees; None where
        not a mesh); ``hausdorff`` (fraction of the input's bounding-box diagonal) and ``hausdorff_abs``
        (None when not measured).
    """
    out = {"before": _side(before), "after": _side(after), "hausdorff": None, "hausdorff_abs": None}
    if hausdorff and all(isinstance(m, TriangleMesh) and m.n_faces for m in (before, after)):
        c = compare(after, before, samples=samples, progress=progress, cancel=cancel)
        out["hausdorff"], out["hausdorff_abs"] = float(c["hausdorff"]), float(c["hausdorff_abs"])
    return out


def summary_lines(summary: dict) -> list[str]:
    """The phrases of a :func:`summarize` result: ``"faces 69,451 -> 6,945"``, ``"vertices ..."``,
    ``"boundary edges 223 -> 40"``, ``"non-manifold edges 0 -> 0"``, ``"watertight -> watertight"``,
    ``"min angle 0.1° -> 12.3°"``, ``"Hausdorff 0.41% of the diagonal"``.

    Parameters
    ----------
    summary : dict
        What :func:`summarize` returned.

    Returns
    -------
    list of str
    """
    b, a = summary["before"], summary["after"]

    def num(x):
        return "-" if x is None else f"{x:,}"
    out = [f"faces {num(b['faces'])} -> {num(a['faces'])}", f"vertices {num(b['vertices'])} -> {num(a['vertices'])}"]
    if a["boundary_edges"] is not None:
        out.append(f"boundary edges {num(b['boundary_edges'])} -> {num(a['boundary_edges'])}")
        out.append(f"non-manifold edges {num(b['nonmanifold_edges'])} -> {num(a['nonmanifold_edges'])}")

        def tight(s):
            return "-" if s["watertight"] is None else ("watertight" if s["watertight"] else "open")
        out.append(f"{tight(b)} -> {tight(a)}")
        if a["min_angle"] is not None:
            ba = "-" if b["min_angle"] is None else f"{b['min_angle']:.1f}°"
            out.append(f"min angle {ba} -> {a['min_angle']:.1f}°")
    if summary.get("hausdorff") is not None:
        out.append(f"Hausdorff {summary['hausdorff']:.3%} of the diagonal")
    return out


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)):
        return " ".join(_fmt(x) for x in v)
    return str(v)


def describe_values(result: OperationResult) -> str:
    """The values an operation used, each marked where it did not come from the user: ``"cell=0.031 (from the
    data), divisions=None"`` becomes ``"cell=0.031 (from the data)"``.

    Parameters
    ----------
    result : OperationResult

    Returns
    -------
    str
        ``name=value`` pairs joined by ``", "`` (``"no parameters"`` when there are none).
    """
    words = {"data": " (from the data)", "default": " (default)", "target": " (searched for the target)"}
    parts = [f"{k}={_fmt(v)}{words.get(result.sources.get(k, 'given'), '')}" for k, v in result.used.items()
             if v is not None]
    return ", ".join(parts) or "no parameters"

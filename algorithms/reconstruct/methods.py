"""The reconstruction methods by name, with their parameters and the defaults derived from the data: what the
``splatview reconstruct`` command and the viewer's Reconstruct panel offer.

:data:`METHODS` maps each name (``hoppe``, ``rbf``, ``local-delaunay``, ``patches``, ``alpha``,
``ball-pivot``, ``poisson``) to a :class:`MethodSpec`: its Dataset wrapper, its parameters (:class:`Param`:
name, type, help, range) and a function deriving their defaults from the points (the sampling spacing of
:func:`~splatview.algorithms.reconstruct.common.spacing` and the methods' own ``suggest_*`` / ``*_defaults``).
:func:`method_defaults` gives those values for a dataset (cached with it), :func:`run_method` runs a method
with the given parameters (the others from the data) and returns the named result datasets: one mesh, or for
``patches`` one mesh per surface and the labelled cloud.

Parameters whose default is ``None`` after derivation are chosen by the method itself (documented there).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from splatview.algorithms.core.datasets import Dataset, DatasetError, PointCloud, TriangleMesh
from splatview.algorithms.core.params import Param, find_param
from splatview.algorithms.core.progress import CancelToken, ProgressFn, Stepper
from splatview.algorithms.reconstruct import alpha as _alpha
from splatview.algorithms.reconstruct import ball_pivot as _ball_pivot
from splatview.algorithms.reconstruct import hoppe as _hoppe
from splatview.algorithms.reconstruct import local_delaunay as _local_delaunay
from splatview.algorithms.reconstruct import patches as _patches
from splatview.algorithms.reconstruct import poisson as _poisson
from splatview.algorithms.reconstruct import rbf as _rbf
from splatview.algorithms.reconstruct.common import cloud_arrays
from splatview.algorithms.reconstruct.metrics import compare, mesh_metrics
from splatview.algorithms.reconstruct.normals import ensure_normals

__all__ = ["Param", "MethodSpec", "METHODS", "method_names", "method_defaults", "check_params", "run_method",
           "input_cloud", "summarize", "default_source"]


@dataclass(frozen=True)
class MethodSpec:
    """A reconstruction method: its name, a one-line summary, whether it needs normals (estimated and
    MST-oriented when the cloud has none), its parameters, the function deriving defaults from the points
    (``derive(points) -> dict``, a subset of the parameter names), the runner
    ``run(cloud, values, progress, cancel) -> list of (name, Dataset)`` and the Dataset wrapper it calls (whose
    keyword arguments the parameters are)."""

    name: str
    summary: str
    needs_normals: bool
    params: tuple[Param, ...]
    derive: Callable[[np.ndarray], dict]
    run: Callable[..., list]
    wrapper: Callable[..., object]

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
            For a name the method does not take, naming the ones it does.
        """
        return find_param(self.params, name, self.name)


# ----------------------------------------------------------------------------- the runners

def _g(v: float) -> str:
    return "inf" if v == math.inf else f"{v:.3g}"


def _run_hoppe(cloud, values, progress, cancel) -> list:
    mesh = _hoppe.hoppe_surface(cloud, progress=progress, cancel=cancel, **values)
    return [("hoppe", mesh)]


def _run_rbf(cloud, values, progress, cancel) -> list:
    return [("rbf", _rbf.rbf_surface(cloud, progress=progress, cancel=cancel, **values))]


def _run_local_delaunay(cloud, values, progress, cancel) -> list:
    return [(f"local delaunay k={values['k']}",
             _local_delaunay.local_delaunay(cloud, progress=progress, cancel=cancel, **values))]


def _run_patches(cloud, values, progress, cancel) -> list:
    meshes, labelled = _patches.surface_patches(cloud, progress=progress, cancel=cancel, **values)
    return [(f"surface {i}", m) for i, m in enumerate(meshes)] + [("surfaces", labelled)]


def _run_alpha(cloud, values, progress, cancel) -> list:
    return [(f"alpha {_g(values['alpha'])}", _alpha.alpha_shape(cloud, progress=progress, cancel=cancel, **values))]


def _run_ball_pivot(cloud, values, progress, cancel) -> list:
    return [("ball pivot", _ball_pivot.ball_pivot(cloud, progress=progress, cancel=cancel, **values))]


def _run_poisson(cloud, values, progress, cancel) -> list:
    return [(f"poisson depth {values['depth']}",
             _poisson.poisson_surface(cloud, progress=progress, cancel=cancel, **values))]


def _pick(fn: Callable[[np.ndarray], dict], *names: str) -> Callable[[np.ndarray], dict]:
    def derive(points: np.ndarray) -> dict:
        d = fn(points)
        return {k: d[k] for k in names if k in d}
    return derive


def _none(points: np.ndarray) -> dict:
    return {}


_K_NORMALS = Param("k", "int", "neighbours of the normal estimate when the cloud has no normals", 10, lo=3, hi=256)

METHODS: dict[str, MethodSpec] = {
    "hoppe": MethodSpec(
        "hoppe", "Hoppe's signed distance to the nearest tangent plane, zero set by marching cubes", True,
        (Param("cell", "float", "grid cell size", positive=True),
         Param("max_distance", "float", "the distance undefined beyond this from the data", positive=True),
         _K_NORMALS),
        _pick(lambda p: _hoppe.hoppe_defaults(p), "cell", "max_distance"), _run_hoppe,
        _hoppe.hoppe_surface),
    "rbf": MethodSpec(
        "rbf", "compactly supported (Wendland) RBF implicit surface with off-surface constraints", True,
        (Param("support", "float", "radius of the basis functions", positive=True),
         Param("offset", "float", "distance of the off-surface constraints along the normals", positive=True),
         Param("cell", "float", "grid cell size", positive=True),
         Param("smoothing", "float", "regularisation added to the diagonal (0: interpolate)", 0.0, lo=0.0),
         _K_NORMALS),
        _pick(lambda p: _rbf.rbf_defaults(p), "support", "offset", "cell", "smoothing"), _run_rbf,
        _rbf.rbf_surface),
    "local-delaunay": MethodSpec(
        "local-delaunay", "Linsen-Prautzsch fans: 2-D Delaunay of each point's neighbours on its tangent plane",
        False, (Param("k", "int", "neighbours projected onto each tangent plane", 20, lo=_local_delaunay.K_RANGE[0],
                      hi=_local_delaunay.K_RANGE[1]),),
        _none, _run_local_delaunay,
        _local_delaunay.local_delaunay),
    "patches": MethodSpec(
        "patches", "noisy / intersecting surfaces: normal clustering into patches, outliers removed", False,
        (Param("k", "int", "neighbours of each point's triangles", 16, lo=6, hi=128),
         Param("angle", "float", "largest normal angle within a patch (degrees; default: from the data)",
               positive=True, hi=89.9, optional=True, hint=float(_patches.ANGLE_MIN)),
         Param("min_patch", "int", "points of the smallest kept patch (default: from the data)", lo=1,
               optional=True)),
        _pick(lambda p: _patches.patch_defaults(p), "min_patch"), _run_patches,
        _patches.surface_patches),
    "alpha": MethodSpec(
        "alpha", "alpha shape: boundary of the Delaunay simplices of circumradius < alpha (inf: convex hull)",
        False, (Param("alpha", "float", "the alpha radius (inf: the convex hull)", positive=True, allow_inf=True),),
        lambda points: {"alpha": float(_alpha.suggest_alpha(points))}, _run_alpha,
        _alpha.alpha_shape),
    "ball-pivot": MethodSpec(
        "ball-pivot", "Bernardini's ball pivoting with several radii in increasing order", True,
        (Param("radii", "floats", "ball radii, increasing", positive=True), _K_NORMALS),
        lambda points: {"radii": tuple(float(r) for r in _ball_pivot.suggest_radii(points))}, _run_ball_pivot,
        _ball_pivot.ball_pivot),
    "poisson": MethodSpec(
        "poisson", "screened Poisson: indicator function on an octree, its level set at the samples", True,
        (Param("depth", "int", "octree depth (the memory it needs is checked first)", 8, lo=1, hi=_poisson.MAX_DEPTH),
         Param("screening", "float", "weight of the screening term at the samples (0: plain Poisson)", 4.0,
               lo=0.0),
         Param("trim", "float", "remove triangles with a vertex of relative sample density below this (about "
               "0.1-0.3 for open scans; default: keep the closed surface)", lo=0.0, optional=True,
               none="none", hint=0.2),
         _K_NORMALS),
        _none, _run_poisson,
        _poisson.poisson_surface),
}


def method_names() -> tuple[str, ...]:
    """The method names in the order the CLI and the panel list them.

    Returns
    -------
    tuple of str
    """
    return tuple(METHODS)


def _spec(name: str) -> MethodSpec:
    spec = METHODS.get(name)
    if spec is None:
        raise DatasetError(f"unknown reconstruction method {name!r} (choices: {', '.join(METHODS)})")
    return spec


def input_cloud(ds) -> PointCloud:
    """The point cloud a method reconstructs from: the cloud itself, or a mesh's vertices and vertex normals.

    Parameters
    ----------
    ds : PointCloud or TriangleMesh

    Returns
    -------
    PointCloud

    Raises
    ------
    DatasetError
        For another dataset type.
    """
    if isinstance(ds, PointCloud):
        return ds
    if isinstance(ds, TriangleMesh):
        return ds.cached("reconstruct_input", lambda: PointCloud(ds.points, normals=ds.normals, colors=ds.colors))
    raise DatasetError(f"reconstruct: needs a point cloud or a triangle mesh, got {type(ds).__name__}")


def default_source(spec: MethodSpec, name: str, value) -> str:
    """Where a default value of :func:`method_defaults` comes from.

    Parameters
    ----------
    spec : MethodSpec
    name : str
        One of its parameters.
    value : object
        Its default.

    Returns
    -------
    str
        ``"auto"`` (None: the method chooses), ``"default"`` (the method's fixed default) or ``"data"``
        (derived from the points).
    """
    p = spec.param(name)
    if value is None:
        return "auto"
    return "default" if p.fixed is not None and value == p.fixed else "data"


def method_defaults(ds, name: str) -> dict:
    """Every parameter of method ``name`` with its default for ``ds``: derived from the data where the method
    derives one (spacing-based cell sizes, radii, alpha), else the method's fixed default (``None``: the
    method chooses). Cached with the dataset.

    Parameters
    ----------
    ds : PointCloud or TriangleMesh
        The samples (a mesh gives its vertices).
    name : str
        A key of :data:`METHODS`.

    Returns
    -------
    dict
        Parameter name -> value, in the order of the method's parameters.

    Raises
    ------
    DatasetError
        For an unknown method, a dataset that is not a cloud or mesh, too few points or non-finite points.
    """
    spec = _spec(name)
    cloud = input_cloud(ds)

    def compute() -> dict:
        points, _ = cloud_arrays(cloud, who=name)
        derived = spec.derive(points) if len(points) else {}
        return {p.name: p.check(derived.get(p.name, p.fixed), name) if derived.get(p.name, p.fixed) is not None
                else None for p in spec.params}
    return dict(ds.cached(("reconstruct_defaults", name), compute))


def check_params(name: str, params: dict | None) -> dict:
    """The given parameters of method ``name`` checked and converted (no defaults filled in).

    Parameters
    ----------
    name : str
        A key of :data:`METHODS`.
    params : dict, optional
        Parameter name -> value; ``None`` values mean "from the data".

    Returns
    -------
    dict
        The non-None parameters, converted.

    Raises
    ------
    DatasetError
        For an unknown method or parameter (naming the choices) or a value out of range.
    """
    spec = _spec(name)
    out = {}
    for key, value in (params or {}).items():
        p = spec.param(key)
        if value is not None:
            out[key] = p.check(value, name)
    return out


def run_method(ds, name: str, params: dict | None = None, *, progress: ProgressFn | None = None,
               cancel: CancelToken | None = None) -> list[tuple[str, Dataset]]:
    """Run reconstruction method ``name`` on ``ds``: the given parameters, the others from
    :func:`method_defaults`.

    Parameters
    ----------
    ds : PointCloud or TriangleMesh
        The samples (a mesh gives its vertices and vertex normals). Methods that need normals estimate
        and orient them when there are none.
    name : str
        A key of :data:`METHODS`.
    params : dict, optional
        Parameter name -> value (``None``: from the data).
    progress : callable (fraction, message), optional
    cancel : CancelToken, optional

    Returns
    -------
    list of (str, Dataset)
        The results, named: one TriangleMesh; for ``patches`` one TriangleMesh per surface
        (``"surface 0"``, ...) then the cloud with point attributes ``surface`` and ``outlier``.

    Raises
    ------
    DatasetError
        For an unknown method or parameter, a bad value, or the method's own refusal of the input.
    Cancelled
        When ``cancel`` is set.
    """
    spec = _spec(name)
    given = check_params(name, params)
    values = {**method_defaults(ds, name), **given}
    values = {k: v for k, v in values.items() if v is not None or spec.param(k).optional}
    cloud = input_cloud(ds)
    step = Stepper(progress, cancel)
    if spec.needs_normals and cloud.normals is None:       # estimated once here, MST-oriented
        _, nrm = ensure_normals(cloud, k=values.get("k", 10), progress=step.sub(0.0, 0.3), cancel=cancel)
        cloud, step = cloud.replace(normals=nrm), step.sub(0.3, 1.0)
    return spec.run(cloud, values, step, cancel)


def summarize(mesh: TriangleMesh, reference: PointCloud | TriangleMesh | None = None, *, samples: int = 50_000,
              progress: ProgressFn | None = None, cancel: CancelToken | None = None) -> list[str]:
    """A short description of a result mesh: its metrics
    (:func:`~splatview.algorithms.reconstruct.metrics.mesh_metrics`) and, with ``reference``, its distance to
    it (:func:`~splatview.algorithms.reconstruct.metrics.compare`: Chamfer and Hausdorff as fractions of the
    reference's bounding-box diagonal).

    Parameters
    ----------
    mesh : TriangleMesh
        The result.
    reference : PointCloud or TriangleMesh, optional
        The input points (or a true surface).
    samples : int
        Samples per surface of the comparison.
    progress, cancel
        Progress callback and cancel token (of the comparison).

    Returns
    -------
    list of str
        Phrases such as ``"12,288 triangles"``, ``"0 boundary edges"``, ``"watertight"``, ``"genus 0"``,
        ``"min angle 21.3°"``, ``"Chamfer 0.21% / Hausdorff 1.4% of the diagonal"``.
    """
    if mesh.n_faces == 0:
        return ["no triangles"]
    m = mesh_metrics(mesh)
    out = [f"{m['triangles']:,} triangles", f"{m['vertices']:,} vertices", f"{m['boundary_edges']:,} boundary edges",
           f"{m['nonmanifold_edges']:,} non-manifold edges", f"{m['nonmanifold_vertices']:,} non-manifold vertices",
           "watertight" if m["watertight"] else "not watertight"]
    if m.get("genus") is not None:
        out.append(f"genus {m['genus']}")
    out.append(f"{m['components']:,} component{'s' if m['components'] != 1 else ''}")
    out.append("consistently oriented" if m["oriented"] else f"{m.get('misoriented_edges', 0):,} misoriented edges")
    if m.get("min_angle") is not None:
        out.append(f"min angle {m['min_angle']:.1f}°")
    if reference is not None:
        c = compare(mesh, reference, samples=samples, progress=progress, cancel=cancel)
        out.append(f"Chamfer {c['chamfer']:.3%} / Hausdorff {c['hausdorff']:.3%} of the diagonal")
    return out

"""The panels' options: plain dataclasses holding the values the user chose (a predicate is ``"range"``, a
function ``"plane"``, a probe target a layer uid), never combo-box indices. They live in
:attr:`AppState.options <splatview.app.viewer.state.AppState.options>`; the panels edit them, the commands
read them, and a scripted scenario sets them like a user would."""
from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["AXES", "FUNCTIONS", "CRITERIA", "CRITERIA_LABELS", "PREDICATES", "CONNECTIVITY", "KEEP", "PROBE_AT",
           "CuttingOptions", "SelectionOptions", "ProcessingOptions", "PanelOptions", "SITE_SOURCES",
           "TRIANGULATE_METHODS", "TRIANGULATE_LABELS", "DIAGRAM_METRICS", "INTERPOLATION_METHODS", "RBF_KERNELS",
           "TriangulateOptions", "RECONSTRUCT_METHODS", "NORMAL_ORIENTATIONS", "ReconstructOptions",
           "MESH_OPERATIONS", "MESH_OPERATION_LABELS", "SIMPLIFY_METHODS", "SMOOTH_METHODS", "SIMPLIFY_AIMS",
           "TRANSFORM_KINDS", "CURVATURE_KINDS", "MeshOptions", "SKELETON_SHOW", "SkeletonOptions"]

AXES = ("x", "y", "z")
FUNCTIONS = ("plane", "sphere", "cylinder", "quadric", "box")
CRITERIA = ("any", "all", "center")
CRITERIA_LABELS = ("one vertex (any)", "all vertices", "cell center")
PREDICATES = (">=", "<=", "range", "approx")
CONNECTIVITY = ("vertex", "edge", "face")
KEEP = ("all", "largest", "min_size", "seed")
PROBE_AT = ("points", "cells")


def _z() -> list[float]:
    return [0.0, 0.0, 1.0]


@dataclass
class CuttingOptions:
    """Cutting panel: the implicit function and its parameters, iso-surface, brick, slices, probe."""

    function: str = "plane"                 # one of FUNCTIONS
    normal: list[float] = field(default_factory=_z)
    offset: float = 0.5                     # plane position: fraction of the bounds along the normal
    live_clip: bool = False                 # the renderer clips the scene by the plane
    center: list[float] | None = None       # sphere / cylinder (defaults from the layer's bounds)
    radius: float | None = None
    axis: list[float] = field(default_factory=_z)
    quadric: list[float] = field(default_factory=lambda: [1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0])
    box_min: list[float] | None = None
    box_max: list[float] | None = None
    for_uid: int = -1                       # the layer the defaults above were taken from
    iso_scalar: str = ""
    iso_value: float = 0.0
    brick: list[list[int]] | None = None    # [[i0, i1], [j0, j1], [k0, k1]], inclusive
    stride: int = 1
    slice_idx: list[int] | None = None      # per axis
    slice_on: list[bool] = field(default_factory=lambda: [True, True, True])
    slice_time: int = 0
    probe_target: int | None = None         # uid of the layer probed onto
    probe_at: str = "points"                # one of PROBE_AT


@dataclass
class SelectionOptions:
    """Selection panel: the attribute, the point predicate, the cell criterion, connected components."""

    scalar: str = ""
    for_uid: int = -1                       # the layer the attribute and range were taken from
    op: str = "range"                       # one of PREDICATES
    value: float = 0.0
    lo: float = 0.0
    hi: float = 1.0
    tol: float = 0.0
    criterion: str = "any"                  # one of CRITERIA
    grad_min: float = 0.0
    connectivity: str = "vertex"            # one of CONNECTIVITY
    mode: str = "all"                       # which components to keep: one of KEEP
    min_size: int = 10


@dataclass
class ProcessingOptions:
    """Processing panel: PCA normals, k-NN radii, surface sampling."""

    normals_k: int = 10
    radii_k: int = 8
    radii_scale: float = 1.0
    sample_n: int = 100_000
    sample_noise: float = 0.0


SITE_SOURCES = ("layer", "uniform", "centre_dense", "polygon")
TRIANGULATE_METHODS = ("delaunay_2d", "delaunay_3d", "voronoi", "quality", "diagram", "interpolate")
TRIANGULATE_LABELS = ("Delaunay 2D", "Delaunay 3D", "Voronoi cells", "quality (Steiner points)",
                      "metric diagram", "interpolation")
DIAGRAM_METRICS = ("euclidean", "manhattan", "additive", "multiplicative")
INTERPOLATION_METHODS = ("linear", "nearest", "natural", "rbf")
RBF_KERNELS = ("thin_plate", "gaussian", "wendland")


@dataclass
class TriangulateOptions:
    """Triangulate panel: where the sites come from, the method and its parameters, the last report."""

    source: str = "layer"                   # one of SITE_SOURCES: the selected layer or a generator
    n: int = 600                            # generated sites
    seed: int = 0
    method: str = "delaunay_2d"             # one of TRIANGULATE_METHODS
    lift: bool = True                       # Delaunay 2D of sites with varying z: vertices keep their z
    min_angle: float = 20.0                 # quality: degrees, at most 33
    max_area: float = 0.0                   # quality: <= 0 for no area bound
    metric: str = "euclidean"               # diagram: one of DIAGRAM_METRICS
    weight: str = ""                        # diagram: the weights' point attribute ("" for none)
    scalar: str = ""                        # interpolation: the interpolated point attribute
    interpolation: str = "linear"           # one of INTERPOLATION_METHODS
    kernel: str = "thin_plate"              # rbf: one of RBF_KERNELS
    dims: list[int] = field(default_factory=lambda: [128, 128])   # diagram / interpolation raster
    clip: bool = True                       # 3-D results: clip the view by the Cutting panel's plane
    report: str = ""                        # the last run's report (Steiner points, angle range, ...)


RECONSTRUCT_METHODS = ("poisson", "ball-pivot", "alpha", "hoppe", "rbf", "local-delaunay", "patches")
NORMAL_ORIENTATIONS = ("mst", "centroid", "none")


@dataclass
class ReconstructOptions:
    """Reconstruct panel: the normals' estimate, the method, its parameters (per method; None: from the
    data), the data-derived defaults of the layer ``for_uid`` and the last report."""

    normals_k: int = 10
    orient: str = "mst"                     # one of NORMAL_ORIENTATIONS
    method: str = "poisson"                 # one of RECONSTRUCT_METHODS
    values: dict = field(default_factory=dict)      # method -> parameter -> value (None: from the data)
    suggested: dict = field(default_factory=dict)   # method -> parameter -> the data-derived default
    for_uid: int = -1                       # the layer ``values`` and ``suggested`` belong to
    compare: bool = True                    # report the result's distance to the input points
    report: str = ""                        # the last run's metrics


MESH_OPERATIONS = ("simplify", "smooth", "curvature", "subdivide", "remesh", "transform")
MESH_OPERATION_LABELS = ("simplify", "smooth", "curvature (colormap)", "subdivide / adaptive refinement",
                         "remesh", "transform")
SIMPLIFY_METHODS = ("qem", "decimate", "cluster", "floating", "envelope", "progressive")
SMOOTH_METHODS = ("laplacian", "cotan", "taubin", "curvature")
SIMPLIFY_AIMS = ("target", "faces", "epsilon")
TRANSFORM_KINDS = ("translate", "rotate", "scale", "matrix", "taper", "twist", "bend", "warp")
CURVATURE_KINDS = ("mean", "gaussian")


def _identity16() -> list[float]:
    return [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]


@dataclass
class MeshOptions:
    """Mesh processing panel: the operation and its parameters (per operation name of the registry,
    ``splatview.algorithms.mesh.operations``; None: from the data), the simplification aim, the transform,
    the last report and summary, and the progressive meshes behind the LOD slider (layer uid -> ``{"pm",
    "cursor", "faces"}``)."""

    operation: str = "simplify"             # one of MESH_OPERATIONS
    simplify_method: str = "qem"            # one of SIMPLIFY_METHODS
    aim: str = "target"                     # one of SIMPLIFY_AIMS
    target: float = 0.1                     # fraction of the faces kept
    faces: int = 1000
    epsilon: float | None = None            # error bound (None: 0.5% of the diagonal)
    smooth_method: str = "taubin"           # one of SMOOTH_METHODS
    values: dict = field(default_factory=dict)      # operation spec name -> parameter -> value
    adaptive: bool = False                  # subdivide: adaptive refinement instead of Loop everywhere
    transform: str = "rotate"               # one of TRANSFORM_KINDS
    translate: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    rotate: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0, 30.0])    # axis and degrees
    scale: list[float] = field(default_factory=lambda: [1.0, 1.0, 1.0])
    matrix: list[float] = field(default_factory=_identity16)                    # row-major 4x4
    axis: str = "z"                         # taper / twist / bend, one of AXES
    factor: float = 0.5                     # taper factor
    angle: float = 45.0                     # twist / bend degrees
    warp_attribute: str = ""
    warp_factor: float = 1.0
    curvature: str = "mean"                 # the colormapped curvature, one of CURVATURE_KINDS
    hausdorff: bool = True                  # measure the distance between input and result
    report: str = ""                        # the last run's values and before/after metrics
    summary: dict = field(default_factory=dict)     # the last run's summarize() result
    lod: dict = field(default_factory=dict)         # layer uid -> {"pm", "cursor", "faces"}


SKELETON_SHOW = ("spheres", "points")


@dataclass
class SkeletonOptions:
    """Skeleton panel: inner or outer skeleton, the stability angle, the fraction of centres kept (applied to the
    computed skeleton without recomputing), how the skeleton is shown, whether the source is drawn over it, the
    last report, and the full results behind the simplification slider (skeleton layer uid -> ``{"result",
    "full", "samples", "source"}``)."""

    outer: bool = False
    min_angle: float = 10.0                 # degrees: balls whose touching samples are closer are dropped
    keep: float = 1.0                       # fraction of the centres kept, in (0, 1]
    show: str = "spheres"                   # one of SKELETON_SHOW: the union of spheres or the centres as points
    overlay: bool = True                    # the source drawn over the skeleton (as points / wireframe)
    report: str = ""                        # the last run's counts, radius range and time
    results: dict = field(default_factory=dict)     # skeleton layer uid -> {"result", "full", "samples", ...}


@dataclass
class PanelOptions:
    cutting: CuttingOptions = field(default_factory=CuttingOptions)
    selection: SelectionOptions = field(default_factory=SelectionOptions)
    processing: ProcessingOptions = field(default_factory=ProcessingOptions)
    triangulate: TriangulateOptions = field(default_factory=TriangulateOptions)
    reconstruct: ReconstructOptions = field(default_factory=ReconstructOptions)
    mesh: MeshOptions = field(default_factory=MeshOptions)
    skeleton: SkeletonOptions = field(default_factory=SkeletonOptions)

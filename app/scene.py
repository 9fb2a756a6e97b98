"""Layers and render settings: the CPU-side description of what is drawn and how.

A :class:`Layer` wraps one dataset (loaded or computed) with its display options. Its render geometry
(:mod:`splatview.app.render_geometry`) is built and uploaded lazily, and again only when ``layer.version``,
the chosen scalar, the time step or what the mode needs (:func:`~splatview.app.render_geometry.geometry_key`)
changes.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field, replace

import numpy as np

from splatview.algorithms.core.datasets import (
    Dataset,
    ImageData,
    PointCloud,
    RectilinearGrid,
    StructuredGrid,
    TriangleMesh,
    UnstructuredGrid,
)

MODES = ("points", "disc", "gaussian", "sphere", "mesh", "diagram")   # diagram: a 2-D cloud's sites' regions
SHADINGS = ("flat", "gouraud", "phong")
DIAGRAM_METRICS = ("euclidean", "manhattan", "additive", "multiplicative")   # as triangulate.metric.METRICS
_uid = itertools.count(1)

PALETTE = [(0.85, 0.55, 0.30), (0.35, 0.60, 0.85), (0.55, 0.80, 0.45), (0.85, 0.45, 0.60), (0.70, 0.65, 0.90)]


@dataclass
class RenderSettings:
    """Global render options (a layer's own ``mode``/``color``/``scalar`` override these)."""

    mode: str | None = None               # None: per dataset type (clouds → disc, meshes → mesh)
    radius_scale: float = 1.0
    px_clamp: tuple[float, float] = (0.75, 64.0)   # splat radius limits in pixels
    splat_k: int = 10                     # neighbours for radii from the k-th nearest neighbour
    gauss_cutoff: float = 2.0             # disc border at this many standard deviations
    gauss_eps: float = 1.0                # visibility offset in multiples of the median splat radius
    lighting: bool = True
    two_sided: bool = True                # False: back-face culling of splats
    shading: str = "phong"                # meshes: flat | gouraud | phong
    wireframe: bool = False
    bbox: bool = False
    background: tuple[float, float, float] = (0.12, 0.12, 0.14)
    color: tuple[float, float, float] | None = None   # uniform color for every element
    scalar: str | None = None
    colormap: str = "viridis"
    scalar_range: tuple[float, float] | None = None
    legend: bool = True
    edl: bool = False
    edl_strength: float = 1.0
    edl_radius: float = 1.5
    point_size: float = 2.0
    attenuate_points: bool = False
    round_points: bool = False
    sphere_variant: str = "analytic"      # analytic | texture
    splat_primitive: str = "quads"        # disc/Gaussian splats as instanced quads, GL point sprites ("points")
                                          # or "auto" (sprites whenever every splat fits the driver's point-size
                                          # range). Quads are the default: they keep the raster depth (early z)
                                          # and measured faster on llvmpipe at 1e5..1e7 splats (README)
    volume_style: str = "slices"          # grids: slices (three axis planes) | surface (boundary faces)
    sphere_texture_size: int = 128
    light_dir: tuple[float, float, float] = (0.35, 0.45, 1.0)
    material: tuple[float, float, float, float] = (0.25, 0.75, 0.25, 32.0)
    clip_planes: tuple = ()               # world planes (a, b, c, d): keep a x + b y + c z + d >= 0

    def __post_init__(self):
        self.validate()

    def validate(self) -> "RenderSettings":
        """Check every option's value (also run on construction).

        Returns
        -------
        RenderSettings
            ``self``.

        Raises
        ------
        ValueError
            Naming the first option out of its range or set of names.
        """
        if self.mode is not None and self.mode not in MODES:
            raise ValueError(f"render mode must be one of {', '.join(MODES)}, got {self.mode!r}")
        if self.shading not in SHADINGS:
            raise ValueError(f"shading must be one of {', '.join(SHADINGS)}, got {self.shading!r}")
        if self.splat_primitive not in ("auto", "points", "quads"):
            raise ValueError(f"splat_primitive must be auto, points or quads, got {self.splat_primitive!r}")
        if self.volume_style not in ("slices", "surface"):
            raise ValueError(f"volume_style must be slices or surface, got {self.volume_style!r}")
        if self.sphere_variant not in ("analytic", "texture"):
            raise ValueError(f"sphere_variant must be analytic or texture, got {self.sphere_variant!r}")
        if not (np.isfinite(self.radius_scale) and 0 < self.radius_scale <= 1e3):
            raise ValueError(f"radius scale must be in (0, 1000], got {self.radius_scale}")
        lo, hi = self.px_clamp
        if not (0 <= lo <= hi):
            raise ValueError(f"pixel clamp must satisfy 0 <= min <= max, got {self.px_clamp}")
        if not (0 < self.gauss_cutoff <= 10):
            raise ValueError(f"Gaussian cutoff must be in (0, 10], got {self.gauss_cutoff}")
        if not (0 <= self.gauss_eps <= 100):
            raise ValueError(f"Gaussian epsilon must be in [0, 100], got {self.gauss_eps}")
        if not (0 < self.point_size <= 256):
            raise ValueError(f"point size must be in (0, 256] pixels, got {self.point_size}")
        if not (0 < self.edl_radius <= 32 and 0 <= self.edl_strength <= 100):
            raise ValueError(f"EDL radius must be in (0, 32] px and strength in [0, 100], got "
                             f"{self.edl_radius}, {self.edl_strength}")
        if len(self.clip_planes) > 6:
            raise ValueError("at most 6 clip planes")
        check_scalar_range(self.scalar_range)
        return self

    def copy(self, **kw) -> "RenderSettings":
        """A copy with some options replaced (validated like a new instance).

        Parameters
        ----------
        **kw
            Option name -> new value.

        Returns
        -------
        RenderSettings
        """
        return replace(self, **kw)


def check_scalar_range(rng, what: str = "scalar range") -> None:
    """An explicit color-map range: two finite numbers lo < hi (None = automatic).

    Parameters
    ----------
    rng : (float, float) or None
    what : str
        How the error message names the range.

    Raises
    ------
    ValueError
        When ``rng`` is not two numbers, not finite or not increasing.
    """
    if rng is None:
        return
    try:
        lo, hi = (float(x) for x in rng)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be two numbers lo,hi, got {rng!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi)):
        raise ValueError(f"{what} must be finite, got {lo}, {hi}")
    if not lo < hi:
        raise ValueError(f"{what} needs lo < hi, got {lo}, {hi} (for a reversed color map use its '_r' "
                         f"variant, e.g. viridis_r)")


@dataclass(eq=False)
class Layer:
    """One dataset in the scene with its display options."""

    name: str
    dataset: Dataset
    visible: bool = True
    mode: str | None = None
    color: tuple[float, float, float] | None = None
    scalar: str | None = None
    colormap: str | None = None
    scalar_range: tuple[float, float] | None = None
    as_spheres: bool = False              # point cloud with radii read as sphere centers
    volume_style: str | None = None       # grids: slices | surface (None: the render settings')
    slice_position: tuple[float, float, float] = (0.5, 0.5, 0.5)   # slices style: fractions of the bounds
    slice_show: tuple[bool, bool, bool] = (True, True, True)       # which axis slices are drawn
    splat_attrs: tuple | None = field(default=None, repr=False)   # (positions, normals, radii, index) if precomputed
    splats_pending: bool = False          # splat attributes being estimated in the background
    overlay: bool = False                 # a 3D widget: drawn, but not part of the scene's bounds
    time_index: int = 0                   # time step drawn for grids with a time axis
    diagram_metric: str = "euclidean"     # diagram mode: euclidean | manhattan | additive | multiplicative
    diagram_weight: str | None = None     # diagram mode: the point attribute holding the site weights
    uid: int = field(default_factory=lambda: next(_uid))
    version: int = 0

    def __post_init__(self):
        if not isinstance(self.dataset, Dataset):
            raise TypeError(f"Layer {self.name!r}: expected a dataset, got {type(self.dataset).__name__}")
        if self.mode is not None and self.mode not in MODES:
            raise ValueError(f"render mode must be one of {', '.join(MODES)}, got {self.mode!r}")
        check_scalar_range(self.scalar_range, f"layer {self.name!r}: scalar range")
        if self.diagram_metric not in DIAGRAM_METRICS:
            raise ValueError(f"diagram metric must be one of {', '.join(DIAGRAM_METRICS)}, got "
                             f"{self.diagram_metric!r}")

    def touch(self) -> None:
        """Mark the dataset or its display arrays as changed (GPU buffers are rebuilt)."""
        self.version += 1

    def effective_mode(self, settings: RenderSettings) -> str:
        """The mode the layer is drawn in: for grids their volume style (``"surface"`` unless a 3-D
        ImageData), else the layer's mode, the settings' mode or the dataset type's default (clouds
        ``"disc"`` or ``"sphere"`` with ``as_spheres``, meshes and unstructured grids ``"mesh"``); a cloud
        asked for ``"mesh"`` is drawn as discs, anything but a cloud asked for ``"diagram"`` as a mesh or
        points, and ``"points"`` while its splat attributes are pending.

        Parameters
        ----------
        settings : RenderSettings

        Returns
        -------
        str
            One of :data:`MODES`, ``"slices"`` or ``"surface"``.
        """
        ds = self.dataset
        if isinstance(ds, (ImageData, RectilinearGrid, StructuredGrid)):
            style = self.volume_style or settings.volume_style
            if not isinstance(ds, ImageData) or min(ds.dims) == 1:
                style = "surface"         # 3D textures need a uniform grid; slices are surfaces already
            return style
        mode = self.mode or settings.mode
        if mode is None:
            if isinstance(ds, PointCloud):
                mode = "sphere" if self.as_spheres else "disc"
            elif isinstance(ds, (TriangleMesh, UnstructuredGrid)):
                mode = "mesh"
            else:
                mode = "points"
        if mode == "diagram" and not isinstance(ds, PointCloud):
            mode = "mesh" if isinstance(ds, (TriangleMesh, UnstructuredGrid)) else "points"   # diagrams: sites only
        if mode == "mesh" and isinstance(ds, PointCloud):
            mode = "disc"                 # a cloud has no faces: show it as splats
        if self.splats_pending and mode in ("disc", "gaussian"):
            mode = "points"               # until normals and radii are estimated
        return mode

    def bounds(self) -> np.ndarray:
        """World bounds; a cloud with radii includes them (sphere centers with radii, or surfels), so the
        default framing is the same in every render mode.

        Returns
        -------
        ndarray, shape (2, 3), float64
            Min and max corner.
        """
        ds = self.dataset          # both cached on the dataset (computed once)
        return (ds.bounds_with_radii if isinstance(ds, PointCloud) else ds.bounds).astype(np.float64)


def combine_bounds(bounds_list) -> np.ndarray:
    """The box around several (2,3) bounds; (-1..1)³ for none; a box of (almost) zero size — one point,
    or all points equal — is widened to a unit box around it so a camera can frame it.

    Parameters
    ----------
    bounds_list : sequence of ndarray, each shape (2, 3)
        Min and max corners.

    Returns
    -------
    ndarray, shape (2, 3), float64
    """
    if not bounds_list:
        return np.array([[-1.0, -1, -1], [1, 1, 1]])
    b = np.stack(bounds_list)
    out = np.stack([b[:, 0].min(axis=0), b[:, 1].max(axis=0)])
    diag = float(np.linalg.norm(out[1] - out[0]))
    if diag <= 1e-9 * max(1.0, float(np.abs(out).max())):
        c = out.mean(axis=0)
        out = np.stack([c - 0.5, c + 0.5])
    return out


def scene_bounds(layers, bounds_of=None) -> np.ndarray:
    """Bounds of the visible, non-empty layers (overlays such as 3D widgets excluded).

    Parameters
    ----------
    layers : iterable of Layer
    bounds_of : callable, optional
        ``bounds_of(layer)`` -> (2, 3) bounds; default ``layer.bounds()``.

    Returns
    -------
    ndarray, shape (2, 3), float64
        As :func:`combine_bounds` of those layers' bounds.
    """
    bounds_of = bounds_of or (lambda ly: ly.bounds())
    return combine_bounds([bounds_of(ly) for ly in layers if ly.visible and not ly.overlay and ly.dataset.n_points])


def as_layers(items) -> list[Layer]:
    """Accept a dataset, a layer, or a list of them (or (name, dataset) pairs).

    Parameters
    ----------
    items : Dataset, Layer or iterable of Dataset, Layer or (str, Dataset)
        A bare dataset becomes ``Layer("layer <i>", dataset)`` (i counted from 1 in the list).

    Returns
    -------
    list of Layer
        Given layers are passed through, not copied.

    Raises
    ------
    TypeError
        For an item of another type.
    """
    if isinstance(items, (Dataset, Layer)):
        items = [items]
    out = []
    for i, it in enumerate(items):
        if isinstance(it, Layer):
            out.append(it)
        elif isinstance(it, Dataset):
            out.append(Layer(f"layer {i + 1}", it))
        elif isinstance(it, tuple) and len(it) == 2 and isinstance(it[1], Dataset):
            out.append(Layer(str(it[0]), it[1]))
        else:
            raise TypeError(f"cannot render {type(it).__name__}: expected datasets or layers")
    return out

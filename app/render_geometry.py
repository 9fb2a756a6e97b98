"""Render geometry: what a layer draws, as plain arrays, with no GL.

:func:`render_geometry` turns a layer (dataset + display options) and the render settings into drawable
primitives — :class:`Splats` (points, normals, radii, colors, scalars), :class:`Triangles` (with the
wireframe's edges), :class:`LineCells` (unlit line and vertex cells), :class:`VolumeSlices` (a scalar volume
and its axis-slice quads) or :class:`DiagramSites` (a point layer's sites for the diagram pass) — doing
every CPU step on the way: the time step of a grid, a grid's boundary surface, an unstructured grid's outer
faces, cell scalars averaged onto points, splat normals and radii, colors and scalar ranges. ``app/gpu``
only uploads these arrays and draws them, so data flows file -> dataset -> render geometry -> GPU buffers ->
pass.

Only what the chosen mode needs is computed: points mode estimates normals only when it is lit and radii
only when the point size follows them, so a big cloud without normals draws at once. The k-NN estimates
the splat modes need are cached with the dataset (:func:`estimated_normals`, :func:`estimated_radii`):
a redraw or a mode switch never recomputes them.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from splatview.algorithms.core.datasets import (
    CellType,
    Dataset,
    DatasetError,
    Grid,
    ImageData,
    PointCloud,
    TriangleMesh,
    UnstructuredGrid,
    colors_to_float,
)
from splatview.algorithms.extract.cutting import grid_surface, outer_faces, slice_axes, slice_axis
from splatview.algorithms.points.normals import pca_normals
from splatview.algorithms.points.splats import knn_radii, mesh_vertex_radii, normals_and_radii
from splatview.algorithms.triangulate.voronoi import default_bounds
from splatview.shaders import ColorMode

from .scene import PALETTE, Layer, RenderSettings

__all__ = ["Mode", "Splats", "Triangles", "LineCells", "VolumeSlices", "DiagramSites", "RenderGeometry",
           "render_geometry", "diagram_sites", "MAX_DIAGRAM_SITES",
           "draw_mode", "splat_estimates", "geometry_key", "estimated_normals", "estimated_radii",
           "grid_boundary_surface", "cell_to_point", "mesh_edges", "slice_quads", "finite_range", "Coloring",
           "coloring", "shared_scalar_ranges", "color_range", "legend"]

K_NORMALS = 10          # neighbours of the PCA normal estimate (as splat_attributes)


class Mode(str, enum.Enum):
    """How a layer is drawn this frame; each mode has one pass (surface: the mesh pass on a grid's boundary)."""

    POINTS = "points"
    DISC = "disc"
    GAUSSIAN = "gaussian"
    SPHERE = "sphere"
    MESH = "mesh"
    SLICES = "slices"
    SURFACE = "surface"
    DIAGRAM = "diagram"

    @property
    def splats(self) -> bool:
        """bool: whether the mode draws splats (points, discs, Gaussians or spheres)."""
        return self in (Mode.POINTS, Mode.DISC, Mode.GAUSSIAN, Mode.SPHERE)


# ----------------------------------------------------------------------------- primitives
@dataclass(eq=False)
class Splats:
    """N splats or GL points. Arrays the mode does not need (and the data does not store) are None.

    Attributes
    ----------
    points : (N, 3) float32
    normals : (N, 3) float32 or None
        Stored, from the faces, or estimated; None when the mode needs none and the data has none.
    radii : (N,) float32 or None
        Splat (or sphere) radii; None when the mode needs none and the data has none.
    colors : (N, 4) uint8 or None
    scalars : (N,) float32 or None
        The colored-by scalar per splat (cell scalars averaged onto the points).
    index : (N,) int64
        The source point of each splat (a mesh's unreferenced vertices are left out).
    """

    points: np.ndarray
    normals: np.ndarray | None
    radii: np.ndarray | None
    colors: np.ndarray | None
    scalars: np.ndarray | None
    index: np.ndarray

    @property
    def count(self) -> int:
        """int: N, the number of splats."""
        return len(self.points)

    @cached_property
    def median_radius(self) -> float:
        """float: median of :attr:`radii` (0.0 without radii or splats), computed once."""
        return float(np.median(self.radii)) if self.radii is not None and len(self.radii) else 0.0

    @cached_property
    def max_radius(self) -> float:
        """float: largest of :attr:`radii` (0.0 without radii or splats), computed once."""
        return float(np.max(self.radii)) if self.radii is not None and len(self.radii) else 0.0


@dataclass(eq=False)
class Triangles:
    """An indexed triangle list; with a cell scalar it is un-indexed (three vertices per face) so the color
    is constant per face while the smooth vertex normals stay.

    Attributes
    ----------
    points : (V, 3) float32
    normals : (V, 3) float32
    colors : (V, 4) uint8 or None
    scalars : (V,) float32 or None
    faces : (F, 3) int32
    edge_points : (P, 3) float32
        The points the wireframe's edges index (the mesh's own, also when the triangles are un-indexed).
    edge_faces : (F, 3) int32
        The faces the edges come from (see :attr:`edges`).
    side_edges : (E, 2) int32 or None
        The wireframe's edges when they are not all the faces' edges (polygon cells: their sides, without
        the inner diagonals of their triangulation).
    """

    points: np.ndarray
    normals: np.ndarray
    colors: np.ndarray | None
    scalars: np.ndarray | None
    faces: np.ndarray
    edge_points: np.ndarray
    edge_faces: np.ndarray
    side_edges: np.ndarray | None = None

    @property
    def count(self) -> int:
        """int: F, the number of triangles."""
        return len(self.faces)

    @cached_property
    def edges(self) -> np.ndarray:
        """(E, 2) int32 unique edges into :attr:`edge_points`, computed on first use (wireframe only)."""
        return mesh_edges(self.edge_faces) if self.side_edges is None else self.side_edges


@dataclass(eq=False)
class LineCells:
    """Line and vertex cells drawn unlit from the dataset's own points, un-indexed so that a cell attribute
    stays constant per cell: the first ``n_line_vertices`` entries are segment ends (pairs), the next
    ``n_vertices`` single points.

    Attributes
    ----------
    points : (n_line_vertices + n_vertices, 3) float32
    colors : (M, 4) uint8 or None
    scalars : (M,) float32 or None
    """

    points: np.ndarray
    colors: np.ndarray | None
    scalars: np.ndarray | None
    n_line_vertices: int
    n_vertices: int


@dataclass(eq=False)
class VolumeSlices:
    """A scalar volume for axis-slice quads through a 3D texture.

    Attributes
    ----------
    volume : (nx, ny, nz) float32, Fortran-ordered
        Point values, x fastest in memory (the texture's layout).
    bounds : (2, 3) float64
    dims : (3,) int
    """

    volume: np.ndarray
    bounds: np.ndarray
    dims: tuple[int, int, int]


#: most sites the diagram pass draws (it loops over every site at every pixel)
MAX_DIAGRAM_SITES = 4096


@dataclass(eq=False)
class DiagramSites:
    """The sites of a layer drawn in diagram mode: the pass colors each pixel of the box by its winning site.

    Attributes
    ----------
    sites : (N, 2) float32
        Site xy relative to ``origin`` (precision for data far from 0).
    weights : (N,) float32 or None
        The layer's ``diagram_weight`` attribute; None without one (additive 0, multiplicative 1).
    origin : (2,) float64
        World xy of the box's lower-left corner.
    size : (2,) float64
        Box width and height: the sites' box padded by 10%.
    z : float
        The plane drawn in (the sites' mean z).
    metric : str
        One of :data:`~splatview.app.scene.DIAGRAM_METRICS`.
    """

    sites: np.ndarray
    weights: np.ndarray | None
    origin: np.ndarray
    size: np.ndarray
    z: float
    metric: str

    @property
    def count(self) -> int:
        """int: N, the number of sites."""
        return len(self.sites)

    def texels(self) -> np.ndarray:
        """The sites as the pass's texture rows: 1024 texels a row, each (x, y, additive w, multiplicative w).

        Returns
        -------
        ndarray, shape (rows, min(N, 1024), 4) float32
            Unused texels of the last row are zero.
        """
        n = self.count
        width = max(1, min(n, 1024))
        rows = max(1, -(-n // width))
        t = np.zeros((rows * width, 4), np.float32)
        t[:n, :2] = self.sites
        t[:n, 2] = 0.0 if self.weights is None else self.weights
        t[:n, 3] = 1.0 if self.weights is None else self.weights
        return t.reshape(rows, width, 4)


@dataclass(eq=False)
class RenderGeometry:
    """Everything one layer draws in one mode, and how it is colored.

    Attributes
    ----------
    mode : Mode
    splats, triangles, lines, volume
        The primitives of the mode (None where the mode has none of that kind).
    scalar_name : str or None
        The attribute actually colored by (legend, shared ranges); None without one.
    scalar_range : (float, float)
        Its finite range over what is drawn (widened when constant).
    has_colors : bool
        Per-element colors are present.
    """

    mode: Mode
    splats: Splats | None = None
    triangles: Triangles | None = None
    lines: LineCells | None = None
    volume: VolumeSlices | None = None
    diagram: DiagramSites | None = None
    scalar_name: str | None = None
    scalar_range: tuple[float, float] = (0.0, 1.0)
    has_colors: bool = False

    @property
    def has_scalar(self) -> bool:
        """bool: the geometry is colored by a scalar attribute (``scalar_name`` is set)."""
        return self.scalar_name is not None


# ----------------------------------------------------------------------------- modes and keys
def _slices_can_show(layer: Layer, settings: RenderSettings) -> bool:
    """Volume slices sample a point attribute: a cell attribute, or none at all, shows on the boundary."""
    ds = layer.dataset
    scalar = layer.scalar or settings.scalar
    return bool(ds.point_data) and not (scalar and scalar not in ds.point_data and scalar in ds.cell_data)


def draw_mode(layer: Layer, settings: RenderSettings) -> Mode:
    """The mode a layer is drawn in: its effective mode, with volume slices that cannot show the scalar
    replaced by the boundary surface.

    Parameters
    ----------
    layer : Layer
    settings : RenderSettings

    Returns
    -------
    Mode
    """
    mode = Mode(layer.effective_mode(settings))
    if mode is Mode.SLICES and not _slices_can_show(layer, settings):
        mode = Mode.SURFACE
    return mode


def _sphere_centers(layer: Layer, mode: Mode) -> bool:
    """A cloud flagged as spheres in sphere mode: its points are sphere centers (radii, no normals)."""
    return mode is Mode.SPHERE and layer.as_spheres and isinstance(layer.dataset, PointCloud)


def splat_estimates(layer: Layer, settings: RenderSettings, mode: Mode) -> frozenset[str]:
    """Which k-NN estimates (``"normals"``, ``"radii"``) drawing ``layer`` in ``mode`` needs: those the mode
    uses and the data does not store. Points mode uses normals only when lit and radii only when the
    point size follows them; sphere mode uses no normals.

    Parameters
    ----------
    layer : Layer
    settings : RenderSettings
    mode : Mode

    Returns
    -------
    frozenset of str
    """
    if not mode.splats or layer.splat_attrs is not None or layer.splats_pending:
        return frozenset()
    ds = layer.dataset
    if isinstance(ds, TriangleMesh) and ds.n_faces:
        return frozenset()                  # normals from the faces, radii from the edges: no k-NN
    if mode is Mode.POINTS:
        uses = {"normals"} if settings.lighting else set()
        uses |= {"radii"} if settings.attenuate_points else set()
    elif mode is Mode.SPHERE:
        uses = {"radii"}
    else:
        uses = {"normals", "radii"}
    out = set()
    if "normals" in uses and not _normals_complete(ds):
        out.add("normals")
    if "radii" in uses and getattr(ds, "radii", None) is None:
        out.add("radii")
    return frozenset(out)


def geometry_key(layer: Layer, settings: RenderSettings, mode: Mode) -> tuple:
    """What the geometry of ``layer`` in ``mode`` depends on: built again only when this changes.

    Parameters
    ----------
    layer : Layer
    settings : RenderSettings
    mode : Mode

    Returns
    -------
    tuple
        Hashable; equal keys give equal geometry.
    """
    kind = "spheres" if _sphere_centers(layer, mode) else ("splats" if mode.splats else mode.value)
    return (layer.uid, layer.version, kind, layer.scalar or settings.scalar, settings.splat_k, layer.as_spheres,
            layer.splats_pending, layer.splat_attrs is not None, layer.time_index,
            splat_estimates(layer, settings, mode),
            (layer.diagram_metric, layer.diagram_weight) if mode is Mode.DIAGRAM else None)


# ----------------------------------------------------------------------------- cached estimates
def _cache(ds: Dataset) -> dict:
    """The render estimates kept with the dataset (its derived-data cache: freed with it)."""
    return ds.cached("render_estimates", dict)


def estimated_normals(ds: Dataset, points: np.ndarray | None = None) -> np.ndarray:
    """PCA normals of a dataset's points (10 neighbours, oriented away from the centroid), computed once
    per dataset and kept while the dataset lives.

    Parameters
    ----------
    ds : Dataset
        The dataset the estimate belongs to (the cache key).
    points : (N, 3) array, optional
        Its points (default ``ds.points``).

    Returns
    -------
    (N, 3) float32
    """
    c = _cache(ds)
    if "normals" not in c:
        p = ds.points if points is None else points
        c["normals"] = pca_normals(p, k=K_NORMALS) if len(p) >= 3 else np.tile(np.float32([0, 0, 1]), (len(p), 1))
    return c["normals"]


def estimated_radii(ds: Dataset, k: int, points: np.ndarray | None = None) -> np.ndarray:
    """Distance of each point to its k-th nearest neighbour, computed once per dataset and k.

    Parameters
    ----------
    ds : Dataset
        The dataset the estimate belongs to (the cache key).
    k : int
    points : (N, 3) array, optional
        Its points (default ``ds.points``).

    Returns
    -------
    (N,) float32
    """
    c = _cache(ds)
    key = ("radii", int(k))
    if key not in c:
        c[key] = knn_radii(ds.points if points is None else points, k=k)
    return c[key]


def _normals_complete(ds: Dataset) -> bool:
    """Whether ``ds`` stores a normal of nonzero length for every point (checked once per normals array)."""
    nrm = getattr(ds, "normals", None)
    if nrm is None:
        return False
    c = _cache(ds)
    hit = c.get("normals_complete")
    if hit is None or hit[0] is not nrm:
        hit = c["normals_complete"] = (nrm, bool((np.linalg.norm(nrm, axis=1) > 1e-12).all()))
    return hit[1]


def _estimate_both(ds: Dataset, k: int, points: np.ndarray) -> None:
    """Normals and radii from one KD-tree query when neither is cached yet."""
    c = _cache(ds)
    if "normals" not in c and ("radii", int(k)) not in c and len(points) >= 3:
        c["normals"], c[("radii", int(k))] = normals_and_radii(points, K_NORMALS, k)


# ----------------------------------------------------------------------------- helpers
def finite_range(v: np.ndarray) -> tuple[float, float]:
    """(lo, hi) of the finite values, widened by 0.5 each way when constant; (0, 1) when there are none.

    Parameters
    ----------
    v : array
        Values of any shape.

    Returns
    -------
    (float, float)
    """
    f = v[np.isfinite(v)]
    if f.size == 0:
        return 0.0, 1.0
    lo, hi = float(f.min()), float(f.max())
    return (lo, hi) if hi > lo else (lo - 0.5, hi + 0.5)


def _scalar_values(ds: Dataset, name: str) -> tuple[str, np.ndarray]:
    """(association, float32 values) of an attribute; vectors give their magnitude, a grid's time axis
    its step 0."""
    assoc, a = ds.attribute(name)
    a = np.asarray(a, np.float32)
    if isinstance(ds, Grid):
        if ds.times is not None:
            a = a[:, :, :, 0] if a.ndim >= 4 else a
        if a.ndim == 4:
            a = np.linalg.norm(a, axis=-1)
        return assoc, a
    if a.ndim == 2:
        a = np.linalg.norm(a, axis=1) if a.shape[1] > 1 else a[:, 0]
    return assoc, a


def _has_attr(ds: Dataset, name: str | None) -> bool:
    return bool(name) and (name in ds.point_data or name in ds.cell_data)


def _colors_u8(ds: Dataset, idx: np.ndarray | None = None) -> np.ndarray | None:
    """Per-point colors as (N, 4) uint8 (alpha 255 when absent), or None without colors."""
    c = getattr(ds, "colors", None)
    if c is None:
        return None
    c = colors_to_float(c if idx is None else c[idx])
    if c.shape[1] == 3:
        c = np.concatenate([c, np.ones((len(c), 1), np.float32)], axis=1)
    return (np.clip(c, 0, 1) * 255 + 0.5).astype(np.uint8)


def cell_to_point(ds: TriangleMesh | UnstructuredGrid, scalar: str) -> np.ndarray:
    """A cell scalar averaged onto the points (faces of a mesh, cells of an unstructured grid); points in
    no cell get 0.

    Parameters
    ----------
    ds : TriangleMesh or UnstructuredGrid
    scalar : str
        A cell attribute of ``ds``.

    Returns
    -------
    (N,) float32
    """
    _, v = _scalar_values(ds, scalar)
    if isinstance(ds, UnstructuredGrid):
        conn = ds.connectivity.astype(np.int64)
        owner = np.repeat(np.arange(ds.n_cells), np.diff(ds.offsets))
    else:
        conn = ds.faces.reshape(-1).astype(np.int64)
        owner = np.repeat(np.arange(len(ds.faces)), 3)
    acc = np.bincount(conn, weights=np.asarray(v, np.float64)[owner], minlength=ds.n_points)
    cnt = np.bincount(conn, minlength=ds.n_points)
    return (acc / np.maximum(cnt, 1)).astype(np.float32)


def mesh_edges(faces: np.ndarray) -> np.ndarray:
    """Unique undirected edges of a triangle list.

    Parameters
    ----------
    faces : (F, 3) int

    Returns
    -------
    (E, 2) int32
        Each edge once, smaller index first, sorted.
    """
    f = np.asarray(faces).reshape(-1, 3)
    if not len(f):
        return np.zeros((0, 2), np.int32)
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    return np.unique(np.sort(e, axis=1), axis=0).astype(np.int32)


def _grid_flat_attrs(grid: Grid, attrs) -> dict:
    """Grid attributes flattened (x fastest), time-dependent ones at step 0."""
    out = {}
    for k, v in attrs.items():
        v = np.asarray(v)
        if grid.times is not None:
            v = v[:, :, :, 0]
        out[k] = grid.flat(v)
    return out


def grid_boundary_surface(grid: Grid) -> TriangleMesh | UnstructuredGrid:
    """The six boundary faces of a structured grid as one TriangleMesh with the point and cell attributes
    (the color-mapped surface of a brick).

    Parameters
    ----------
    grid : Grid
        ImageData, RectilinearGrid or StructuredGrid.

    Returns
    -------
    TriangleMesh or UnstructuredGrid
        The boundary triangles; a grid with one non-flat axis (a curve through two slice axes) gives an
        UnstructuredGrid of line cells, a single-point grid one vertex cell.
    """
    if sum(d > 1 for d in grid.dims) <= 1:
        n = grid.n_points
        cells = {"line": np.stack([np.arange(n - 1), np.arange(1, n)], axis=1)} if n > 1 else {"vertex": [[0]]}
        return UnstructuredGrid.from_cells(grid.points, cells, point_data=_grid_flat_attrs(grid, grid.point_data),
                                           cell_data=_grid_flat_attrs(grid, grid.cell_data))
    parts = []
    for ax in "xyz":
        n = grid.dims["xyz".index(ax)]
        for idx in sorted({0, n - 1}):
            sl = slice_axis(grid, ax, idx)
            if sum(d == 1 for d in sl.dims) == 1:
                parts.append(grid_surface(sl))
    if not parts:
        return grid_surface(grid)
    off = np.cumsum([0] + [p.n_points for p in parts[:-1]])
    names = set.intersection(*[set(p.point_data) for p in parts])
    cnames = set.intersection(*[set(p.cell_data) for p in parts])
    return TriangleMesh(np.concatenate([p.points for p in parts]),
                        np.concatenate([p.faces + o for p, o in zip(parts, off)]),
                        point_data={k: np.concatenate([p.point_data[k] for p in parts]) for k in names},
                        cell_data={k: np.concatenate([p.cell_data[k] for p in parts]) for k in cnames})


def _preview_radius(ds: Dataset) -> float:
    """A splat radius for previews before the k-NN radii exist: the mean spacing of points spread over the
    bounding box's largest face."""
    ext = np.sort(ds.bounds[1] - ds.bounds[0])[::-1]
    area = max(float(ext[0] * ext[1]), float(ext[0]) ** 2 * 1e-6, 1e-30)
    return float(np.sqrt(area / max(ds.n_points, 1)))


def slice_quads(volume: VolumeSlices, fractions, show) -> tuple[np.ndarray, int]:
    """Vertices of the three axis-slice quads (two triangles each) at ``fractions`` of the bounds.

    Parameters
    ----------
    volume : VolumeSlices
    fractions : 3 floats
        Slice positions in [0, 1] along x, y, z (clamped).
    show : 3 bools
        Which of the three slices are drawn.

    Returns
    -------
    vertices : (18, 6) float32
        World position and 3D texture coordinate (texel centres) per vertex; unused rows zero.
    count : int
        Vertices used (6 per shown slice).
    """
    lo, hi = volume.bounds
    dims = np.asarray(volume.dims, np.float64)
    rows = []
    for axis in range(3):
        if not show[axis]:
            continue
        a, b = [i for i in range(3) if i != axis]
        for ua, ub in ((0, 0), (1, 0), (0, 1), (1, 0), (1, 1), (0, 1)):
            tc = np.zeros(3)
            tc[axis], tc[a], tc[b] = min(max(float(fractions[axis]), 0.0), 1.0), ua, ub
            tex = (tc * (dims - 1) + 0.5) / dims      # [0, 1] of the bounds -> texel centers
            rows.append(np.concatenate([lo + tc * (hi - lo), tex]))
    out = np.zeros((18, 6), np.float32)
    if rows:
        out[: len(rows)] = np.asarray(rows, np.float32)
    return out, len(rows)


# ----------------------------------------------------------------------------- builders
def _splat_arrays(layer: Layer, ds: Dataset, k: int, estimate: frozenset[str]):
    """(points, normals, radii, index) of the splats of ``ds`` (a PointCloud or a TriangleMesh with faces),
    estimating only what ``estimate`` names; the estimates are cached with ``layer.dataset``."""
    if isinstance(ds, TriangleMesh):
        used = np.zeros(ds.n_points, bool)
        used[ds.faces.reshape(-1)] = True
        index = np.flatnonzero(used)
        pos, nrm = ds.points[index], ds.vertex_normals()[index]
        bad = ~(np.linalg.norm(nrm, axis=1) > 1e-12)          # degenerate vertices: PCA of the neighbours
        if bad.any() and len(pos) >= 3:
            nrm = np.array(nrm, np.float32)
            nrm[bad] = pca_normals(pos, k=K_NORMALS)[bad]
        return pos, nrm, mesh_vertex_radii(ds)[index], index
    owner, pos = layer.dataset, ds.points
    nrm, rad = ds.normals, ds.radii
    if estimate == {"normals", "radii"}:
        _estimate_both(owner, k, pos)
    if "normals" in estimate:
        if nrm is None:
            nrm = estimated_normals(owner, pos)
        elif len(pos) >= 3:                                   # zero-length stored normals: estimate those
            bad = ~(np.linalg.norm(nrm, axis=1) > 1e-12)
            nrm = nrm.copy()
            nrm[bad] = estimated_normals(owner, pos)[bad]
    if "radii" in estimate:
        rad = estimated_radii(owner, k, pos)
    return pos, nrm, rad, np.arange(len(pos))


def _build_splats(layer: Layer, ds: Dataset, scalar: str | None, settings: RenderSettings, mode: Mode,
                  geo: RenderGeometry) -> None:
    src = ds                                   # cell attributes live on the source's cells
    if isinstance(ds, UnstructuredGrid):
        ds = PointCloud(ds.points, point_data=ds.point_data)
    elif isinstance(ds, TriangleMesh) and ds.n_faces == 0:   # no faces: every vertex is a splat
        ds = PointCloud(ds.points, normals=ds.normals, colors=ds.colors, point_data=ds.point_data)
    elif not isinstance(ds, (PointCloud, TriangleMesh)):
        raise DatasetError(f"cannot splat a {type(ds).__name__}")
    k = settings.splat_k
    if _sphere_centers(layer, mode):           # sphere centers with radii: no surfel normals needed
        pos, idx, nrm = ds.points, np.arange(ds.n_points), None
        rad = ds.radii if ds.radii is not None else 0.5 * estimated_radii(layer.dataset, k, pos)
    elif layer.splat_attrs is not None:        # estimated off the render thread (viewer jobs)
        pos, nrm, rad, idx = layer.splat_attrs
    elif layer.splats_pending:                 # estimation still running: a plain preview
        pos, idx, nrm = ds.points, np.arange(ds.n_points), ds.normals
        rad = ds.radii if ds.radii is not None else np.full(len(pos), _preview_radius(ds), np.float32)
    else:
        pos, nrm, rad, idx = _splat_arrays(layer, ds, k, splat_estimates(layer, settings, mode))
    sc = None
    if _has_attr(src, scalar):
        assoc, v = _scalar_values(src, scalar)
        sc = v[idx] if assoc == "point" else cell_to_point(src, scalar)[idx]
        sc = np.ascontiguousarray(sc, np.float32)
        geo.scalar_name, geo.scalar_range = scalar, finite_range(sc)
    col = _colors_u8(ds, idx)
    geo.has_colors = col is not None
    f32 = (lambda a: None if a is None else np.ascontiguousarray(a, np.float32))
    geo.splats = Splats(f32(pos), f32(nrm), f32(rad), col, sc, np.asarray(idx))


def _polygon_sides(ds: Dataset, mesh: TriangleMesh) -> np.ndarray | None:
    """The wireframe edges of a boundary mesh with triangulated polygon cells: every edge of the faces
    except the polygons' inner diagonals (an edge two triangles of the same polygon share); None when ``ds``
    has no polygons."""
    if not isinstance(ds, UnstructuredGrid) or not (ds.cell_types == CellType.POLYGON).any() or not mesh.n_faces:
        return None
    f = np.asarray(mesh.faces, np.int64)
    own = np.asarray(mesh.cell_data["source_cell"], np.int64)
    poly = ds.cell_types[own] == CellType.POLYGON
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    eo = np.tile(np.where(poly, own, -1), 3)          # polygon edges keyed by their polygon
    key = np.c_[eo, e]
    _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    keep = (eo < 0) | (cnt[inv.reshape(-1)] == 1)
    return np.unique(e[keep], axis=0).astype(np.int32)


def _build_mesh(ds: Dataset, scalar: str | None, geo: RenderGeometry) -> None:
    lines = np.zeros((0, 2), np.int64)
    verts = np.zeros(0, np.int64)
    line_cells = vert_cells = np.zeros(0, np.int64)
    if isinstance(ds, UnstructuredGrid):
        line_cells, lines = ds.cells_of_type(CellType.LINE)
        vert_cells, vc = ds.cells_of_type(CellType.VERTEX)
        verts = vc[:, 0]
        mesh = outer_faces(ds)
    elif isinstance(ds, TriangleMesh):
        mesh = ds
    else:
        raise DatasetError(f"cannot draw a {type(ds).__name__} as a mesh")
    if mesh.n_faces == 0 and not len(lines) and not len(verts):
        verts = np.arange(ds.n_points)            # nothing else to draw: the points themselves
        vert_cells = None
    v, f = mesh.points, mesh.faces
    nrm = np.asarray(mesh.vertex_normals(), np.float32)
    col = _colors_u8(mesh)
    geo.has_colors = col is not None
    sc = None
    ranges = []
    colored = _has_attr(mesh, scalar)
    if colored:
        assoc, vals = _scalar_values(mesh, scalar)
        if len(f):
            ranges.append(vals)
        if assoc == "point":
            sc = vals.astype(np.float32)
        elif len(f):                               # un-index: one constant value per face
            fv = f.reshape(-1)
            v, nrm = v[fv], nrm[fv]                # smooth (vertex) normals stay: only the color is per face
            col = None if col is None else col[fv]
            sc = np.repeat(np.asarray(vals, np.float32), 3)
            f = np.arange(len(v), dtype=np.int32).reshape(-1, 3)
        else:
            sc = np.zeros(len(v), np.float32)
    geo.triangles = Triangles(np.ascontiguousarray(v, np.float32), np.ascontiguousarray(nrm, np.float32), col,
                              sc, np.ascontiguousarray(f, np.int32), np.ascontiguousarray(mesh.points, np.float32),
                              mesh.faces, _polygon_sides(ds, mesh))
    extra = np.concatenate([lines.reshape(-1), verts]).astype(np.int64)
    if len(extra):
        esc = None
        if _has_attr(ds, scalar):
            colored = True
            assoc, vals = _scalar_values(ds, scalar)
            esc = np.zeros(len(extra), np.float32)
            if assoc == "point":
                esc = np.asarray(vals, np.float32)[extra]
            elif vert_cells is not None:
                esc = np.asarray(vals, np.float32)[np.concatenate([np.repeat(line_cells, 2), vert_cells])]
            ranges.append(esc)
        ecol = _colors_u8(ds)
        if ecol is not None:
            geo.has_colors = True
        geo.lines = LineCells(np.ascontiguousarray(np.asarray(ds.points, np.float32)[extra]),
                              None if ecol is None else ecol[extra], esc, lines.size, len(verts))
    if colored:
        geo.scalar_name = scalar
        geo.scalar_range = finite_range(np.concatenate([np.asarray(r, np.float32).reshape(-1) for r in ranges])) \
            if ranges else (0.0, 1.0)


def _build_slices(ds: Dataset, scalar: str | None, geo: RenderGeometry) -> None:
    if not isinstance(ds, ImageData):
        raise DatasetError(f"volume slices need ImageData, got {type(ds).__name__}")
    if not ds.point_data:
        raise DatasetError("ImageData has no point attribute to show")
    name = scalar if scalar in ds.point_data else next(iter(ds.point_data))
    _, vol = _scalar_values(ds, name)
    geo.scalar_name, geo.scalar_range = name, finite_range(vol)
    geo.volume = VolumeSlices(np.asfortranarray(vol.astype(np.float32)), np.asarray(ds.bounds, np.float64),
                              tuple(int(d) for d in ds.dims))


def diagram_sites(layer: Layer) -> DiagramSites:
    """The sites, weights and box of a point layer drawn in diagram mode.

    Parameters
    ----------
    layer : Layer
        A point cloud with its ``diagram_metric`` and ``diagram_weight``.

    Returns
    -------
    DiagramSites

    Raises
    ------
    DatasetError
        Not a point cloud, more than :data:`MAX_DIAGRAM_SITES` sites, a missing or non-scalar weight
        attribute, no weights for a weighted metric, a weight <= 0 for the multiplicative one.
    """
    ds, metric = layer.dataset, layer.diagram_metric
    if not isinstance(ds, PointCloud):
        raise DatasetError(f"diagram mode draws point clouds (sites), not {type(ds).__name__}")
    n = ds.n_points
    if not 1 <= n <= MAX_DIAGRAM_SITES:
        raise DatasetError(f"diagram mode draws 1 to {MAX_DIAGRAM_SITES:,} sites (one loop over them per pixel); "
                           f"this layer has {n:,}: use splatview voronoi / metric_diagram for more")
    w = None
    if layer.diagram_weight is not None:
        if layer.diagram_weight not in ds.point_data:
            raise DatasetError(f"diagram weight: no point attribute {layer.diagram_weight!r}")
        w = np.asarray(ds.point_data[layer.diagram_weight], np.float64)
        if w.ndim != 1 or not np.isfinite(w).all():
            raise DatasetError(f"diagram weight {layer.diagram_weight!r} must be a finite scalar attribute")
    elif metric in ("additive", "multiplicative"):
        raise DatasetError(f"the {metric} diagram needs a weight attribute (layer.diagram_weight)")
    if metric == "multiplicative" and w is not None and (w <= 0).any():
        raise DatasetError(f"multiplicative diagram weights must be > 0 (attribute {layer.diagram_weight!r})")
    if metric not in ("additive", "multiplicative"):
        w = None
    p = np.asarray(ds.points, np.float64)
    box = default_bounds(p[:, :2])
    origin, size = box[:2], box[2:] - box[:2]
    return DiagramSites((p[:, :2] - origin).astype(np.float32), None if w is None else w.astype(np.float32),
                        origin, size, float(p[:, 2].mean()), metric)


def render_geometry(layer: Layer, settings: RenderSettings, mode: Mode | None = None) -> RenderGeometry:
    """The drawable primitives of ``layer`` in ``mode`` (default :func:`draw_mode`), computed on the CPU.

    Parameters
    ----------
    layer : Layer
        The dataset and its display options (scalar, time step, precomputed splat attributes ...).
    settings : RenderSettings
        Global options (the scalar when the layer has none, ``splat_k``, lighting ...).
    mode : Mode, optional

    Returns
    -------
    RenderGeometry
        Splats for points/disc/gaussian/sphere, triangles (and line cells) for mesh and surface, a volume
        for slices, with the coloring's scalar name and range.

    Raises
    ------
    DatasetError
        The dataset cannot be drawn in that mode (a grid as a mesh, slices of a non-uniform grid ...).
    """
    mode = draw_mode(layer, settings) if mode is None else Mode(mode)
    ds = layer.dataset
    if isinstance(ds, Grid) and ds.times is not None:      # one time step: a static grid
        ds = slice_axes(ds, {"t": min(max(int(layer.time_index), 0), ds.n_times - 1)})
    scalar = layer.scalar or settings.scalar
    geo = RenderGeometry(mode)
    if mode.splats:
        _build_splats(layer, ds, scalar, settings, mode, geo)
    elif mode is Mode.MESH:
        _build_mesh(ds, scalar, geo)
    elif mode is Mode.SLICES:
        _build_slices(ds, scalar, geo)
    elif mode is Mode.DIAGRAM:
        geo.diagram = diagram_sites(layer)
    else:                                                  # SURFACE: a grid's colored boundary
        mesh = grid_boundary_surface(ds) if isinstance(ds, Grid) else ds
        if scalar is None and (mesh.point_data or mesh.cell_data):
            scalar = next(iter(mesh.point_data or mesh.cell_data))
        _build_mesh(mesh, scalar, geo)
    return geo


# ----------------------------------------------------------------------------- coloring
@dataclass(frozen=True)
class Coloring:
    """How a layer's elements get their base color this frame (``u_color_mode`` and friends)."""

    mode: ColorMode
    color: tuple[float, float, float, float]
    colormap: str | None = None
    scalar_range: tuple[float, float] | None = None


def shared_scalar_ranges(items, settings: RenderSettings) -> dict:
    """Automatic scalar range per scalar name, the union over every layer colored by it, so that one
    legend holds for all of them (layers with their own range, or a uniform color, keep out).

    Parameters
    ----------
    items : iterable of (Layer, RenderGeometry)
    settings : RenderSettings

    Returns
    -------
    dict
        scalar name -> (lo, hi).
    """
    out: dict = {}
    if settings.scalar_range is not None or settings.color is not None:
        return out
    for ly, g in items:
        if not g.has_scalar or ly.scalar_range is not None or ly.color is not None:
            continue
        lo, hi = (float(x) for x in g.scalar_range)
        if g.scalar_name in out:
            lo, hi = min(lo, out[g.scalar_name][0]), max(hi, out[g.scalar_name][1])
        out[g.scalar_name] = (lo, hi)
    return out


def color_range(layer: Layer, geo: RenderGeometry, settings: RenderSettings, shared: dict) -> tuple[float, float]:
    """The colormap range of a layer: its own, the settings', the shared automatic one, or its data's.

    Parameters
    ----------
    layer : Layer
    geo : RenderGeometry
    settings : RenderSettings
    shared : dict
        :func:`shared_scalar_ranges` of this frame.

    Returns
    -------
    (float, float)
    """
    rng = layer.scalar_range or settings.scalar_range
    if rng:
        return tuple(float(x) for x in rng)
    return tuple(float(x) for x in (shared.get(geo.scalar_name) or geo.scalar_range))


def coloring(layer: Layer, geo: RenderGeometry, settings: RenderSettings, shared: dict,
             palette_index: int = 0) -> Coloring:
    """A uniform color (the layer's, the settings' or the palette's by list position), a scalar through the
    colormap, or the per-element colors — in that order of precedence; volume slices always map the scalar.

    Parameters
    ----------
    layer : Layer
    geo : RenderGeometry
    settings : RenderSettings
    shared : dict
        :func:`shared_scalar_ranges` of this frame.
    palette_index : int
        The layer's position in the scene (its default color).

    Returns
    -------
    Coloring
    """
    if geo.mode is Mode.SLICES:
        return Coloring(ColorMode.SCALAR, (1.0, 1.0, 1.0, 1.0), layer.colormap or settings.colormap or "gray",
                        color_range(layer, geo, settings, shared))
    if settings.color is not None or layer.color is not None:
        c = layer.color if layer.color is not None else settings.color
        return Coloring(ColorMode.UNIFORM, (*[float(x) for x in c[:3]], 1.0))
    if geo.has_scalar:
        return Coloring(ColorMode.SCALAR, (1.0, 1.0, 1.0, 1.0), layer.colormap or settings.colormap,
                        color_range(layer, geo, settings, shared))
    if geo.has_colors:
        return Coloring(ColorMode.ELEMENT, (1.0, 1.0, 1.0, 1.0))
    c = PALETTE[palette_index % len(PALETTE)]
    return Coloring(ColorMode.UNIFORM, (*[float(x) for x in c[:3]], 1.0))


def legend(items, settings: RenderSettings, shared: dict) -> tuple | None:
    """(colormap, range, scalar name) of the first layer colored by a scalar, or None.

    Parameters
    ----------
    items : iterable of (Layer, RenderGeometry)
    settings : RenderSettings
    shared : dict
        :func:`shared_scalar_ranges` of this frame.

    Returns
    -------
    tuple or None
    """
    if settings.color is not None:
        return None
    for ly, g in items:
        if g.has_scalar and ly.color is None:
            return (ly.colormap or settings.colormap, color_range(ly, g, settings, shared), g.scalar_name)
    return None

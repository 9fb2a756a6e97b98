"""GPU data of one layer: buffers built lazily from the layer's arrays, rebuilt only when the layer's
version or the attribute it is colored by changes. One owner per object, freed by ``release()``."""
from __future__ import annotations

import numpy as np

from splatview.algorithms.core.datasets import (CellType, DatasetError, ImageData, PointCloud, RectilinearGrid, StructuredGrid, TriangleMesh,
                                 UnstructuredGrid, colors_to_float)
from splatview.algorithms.points.splats import knn_radii, splat_attributes

from ..scene import Layer, RenderSettings
from .resources import Tracker


def _scalar_values(ds, name: str) -> tuple[str, np.ndarray]:
    """(association, float32 values) of a scalar; vectors give their magnitude."""
    assoc, a = ds.attribute(name)
    a = np.asarray(a, np.float32)
    if isinstance(ds, (ImageData, RectilinearGrid, StructuredGrid)):
        if ds.times is not None:
            a = a[:, :, :, 0] if a.ndim >= 4 else a
        if a.ndim == 4:
            a = np.linalg.norm(a, axis=-1)
        return assoc, a
    if a.ndim == 2:
        a = np.linalg.norm(a, axis=1) if a.shape[1] > 1 else a[:, 0]
    return assoc, a


def finite_range(v: np.ndarray) -> tuple[float, float]:
    f = v[np.isfinite(v)]
    if f.size == 0:
        return 0.0, 1.0
    lo, hi = float(f.min()), float(f.max())
    return (lo, hi) if hi > lo else (lo - 0.5, hi + 0.5)


def _outer_faces(ug: UnstructuredGrid) -> TriangleMesh:
    """Boundary triangles of an unstructured grid, carrying point and cell attributes."""
    from splatview.algorithms.extract.cutting import outer_faces
    return outer_faces(ug)


def _grid_flat_attrs(grid, attrs) -> dict:
    """Grid attributes flattened (x fastest), time-dependent ones at step 0."""
    out = {}
    for k, v in attrs.items():
        v = np.asarray(v)
        if grid.times is not None:
            v = v[:, :, :, 0]
        out[k] = grid.flat(v)
    return out


def grid_boundary_surface(grid):
    """The six boundary faces of a structured grid as one TriangleMesh with the point and cell attributes
    (the color-mapped surface of a brick). A grid with one non-flat axis (a curve through two slice axes)
    gives an UnstructuredGrid of line cells, a single-point grid one vertex cell."""
    from splatview.algorithms.extract.cutting import grid_surface, slice_axis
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


def _preview_radius(ds) -> float:
    """A splat radius for previews before the k-NN radii exist: the mean spacing of points spread
    over the bounding box's largest face."""
    ext = np.sort(ds.bounds[1] - ds.bounds[0])[::-1]
    area = max(float(ext[0] * ext[1]), float(ext[0]) ** 2 * 1e-6, 1e-30)
    return float(np.sqrt(area / max(ds.n_points, 1)))


class GpuLayer:
    """Buffers for one layer in one render family (splats, spheres — a cloud's radii read as sphere
    centers —, mesh, volume slices or a grid's surface)."""

    def __init__(self, tracker: Tracker, layer: Layer, family: str, settings: RenderSettings):
        self.t = tracker
        self.family = family
        self.key = self.make_key(layer, family, settings)
        self.vaos: dict[int, object] = {}
        self.buffers: dict[str, object] = {}
        self.index = None
        self.edges = None
        self.n_lines = 0
        self.n_verts = 0
        self.count = 0
        self.n_indices = 0
        self.n_edges = 0
        self.scalar_range = (0.0, 1.0)
        self.has_scalar = False
        self.scalar_name: str | None = None        # the attribute actually colored by (legend, shared ranges)
        self.has_colors = False
        self.has_normals = False
        self.median_radius = 0.0
        self.max_radius = 0.0
        self.texture = None
        self.volume_box = None
        ds = layer.dataset
        if isinstance(ds, (ImageData, RectilinearGrid, StructuredGrid)) and ds.times is not None:
            from splatview.algorithms.extract.cutting import slice_axes      # draw one time step: a static grid
            ds = slice_axes(ds, {"t": min(max(int(layer.time_index), 0), ds.n_times - 1)})
        scalar = layer.scalar or settings.scalar
        if family in ("splats", "spheres"):
            self._build_splats(layer, ds, scalar, settings, spheres=family == "spheres")
        elif family == "mesh":
            self._build_mesh(ds, scalar)
        elif family == "slices":
            self._build_slices(ds, scalar)
        elif family == "surface":
            mesh = grid_boundary_surface(ds)
            if scalar is None and (mesh.point_data or mesh.cell_data):
                scalar = next(iter(mesh.point_data or mesh.cell_data))
            self._build_mesh(mesh, scalar)
        else:  # pragma: no cover
            raise ValueError(family)
        if self.has_scalar and self.scalar_name is None:
            self.scalar_name = scalar

    @staticmethod
    def make_key(layer: Layer, family: str, settings: RenderSettings):
        return (layer.uid, layer.version, family, layer.scalar or settings.scalar, settings.splat_k, layer.as_spheres,
                layer.splats_pending, layer.splat_attrs is not None, layer.time_index)

    # ------------------------------------------------------------------ builders
    def _colors(self, ds, n, idx=None):
        c = getattr(ds, "colors", None)
        if c is None:
            return np.zeros((n, 4), np.uint8)
        self.has_colors = True
        c = c if idx is None else c[idx]
        c = colors_to_float(c)
        if c.shape[1] == 3:
            c = np.concatenate([c, np.ones((len(c), 1), np.float32)], axis=1)
        return (np.clip(c, 0, 1) * 255 + 0.5).astype(np.uint8)

    def _scalars(self, ds, scalar, n, idx=None, assoc_wanted="point"):
        if not scalar or (scalar not in ds.point_data and scalar not in ds.cell_data):
            return np.zeros(n, np.float32)
        assoc, v = _scalar_values(ds, scalar)
        if assoc != assoc_wanted:
            return None
        v = v if idx is None else v[idx]
        self.has_scalar = True
        self.scalar_range = finite_range(v)
        return np.ascontiguousarray(v, np.float32)

    def _build_splats(self, layer, ds, scalar, settings, spheres: bool = False):
        src = ds                                   # cell attributes live on the source's cells
        if isinstance(ds, UnstructuredGrid):
            ds = PointCloud(ds.points, point_data=ds.point_data)
        elif isinstance(ds, TriangleMesh) and ds.n_faces == 0:   # no faces: every vertex is a splat
            ds = PointCloud(ds.points, normals=ds.normals, colors=ds.colors, point_data=ds.point_data)
        if spheres:                                # sphere centers with radii: no surfel normals needed
            pos = ds.points
            idx = np.arange(len(pos))
            rad = ds.radii if ds.radii is not None else 0.5 * knn_radii(pos, k=settings.splat_k)
            nrm = np.zeros_like(pos)
        elif layer.splat_attrs is not None:        # estimated off the render thread (viewer jobs)
            pos, nrm, rad, idx = layer.splat_attrs
            self.has_normals = True
        elif layer.splats_pending:                 # estimation still running: a plain preview
            pos, idx = ds.points, np.arange(ds.n_points)
            nrm = ds.normals if ds.normals is not None else np.zeros_like(pos)
            rad = ds.radii if ds.radii is not None else np.full(len(pos), _preview_radius(ds), np.float32)
            self.has_normals = ds.normals is not None
        else:
            pos, nrm, rad, idx = splat_attributes(ds, k=settings.splat_k)
            self.has_normals = True               # stored, from the faces, or estimated by PCA
        n = len(pos)
        self.count = n
        self.median_radius = float(np.median(rad)) if n else 0.0
        self.max_radius = float(np.max(rad)) if n else 0.0
        col = self._colors(ds, n, idx)
        sc = self._scalars(src, scalar, n, idx)
        if sc is None:  # a cell scalar on the points: average the incident cells
            sc = self._cell_to_point(src, scalar)[idx]
            self.has_scalar = True
            self.scalar_range = finite_range(sc)
        t = self.t
        self.buffers = {
            "pos": t.buffer(np.ascontiguousarray(pos, np.float32)),
            "nrm": t.buffer(np.ascontiguousarray(nrm, np.float32)),
            "rad": t.buffer(np.ascontiguousarray(rad, np.float32)),
            "col": t.buffer(np.ascontiguousarray(col)),
            "scal": t.buffer(np.ascontiguousarray(sc, np.float32)),
        }

    @staticmethod
    def _cell_to_point(ds, scalar):
        """A cell scalar averaged onto the points (faces of a mesh, cells of an unstructured grid)."""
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

    def _build_mesh(self, ds, scalar):
        lines = np.zeros((0, 2), np.int64)
        verts = np.zeros(0, np.int64)
        line_cells = vert_cells = np.zeros(0, np.int64)
        if isinstance(ds, UnstructuredGrid):
            line_cells, lines = ds.cells_of_type(CellType.LINE)
            vert_cells, vc = ds.cells_of_type(CellType.VERTEX)
            verts = vc[:, 0]
            mesh = _outer_faces(ds)
        elif isinstance(ds, TriangleMesh):
            mesh = ds
        else:
            raise DatasetError(f"cannot draw a {type(ds).__name__} as a mesh")
        if mesh.n_faces == 0 and not len(lines) and not len(verts):
            verts = np.arange(ds.n_points)            # nothing else to draw: the points themselves
            vert_cells = None
        v = mesh.points
        f = mesh.faces
        nrm = mesh.vertex_normals()
        col = self._colors(mesh, len(v))
        sc = np.zeros(len(v), np.float32)
        cell_scalar = None
        ranges = []
        if scalar and (scalar in mesh.point_data or scalar in mesh.cell_data):
            assoc, vals = _scalar_values(mesh, scalar)
            if assoc == "point":
                sc = vals.astype(np.float32)
            else:
                cell_scalar = vals
            self.has_scalar = True
            if len(f):
                ranges.append(vals)
        if cell_scalar is not None and len(f):      # un-index: one constant value per face
            fv = f.reshape(-1)
            v = v[fv]
            nrm = np.asarray(nrm, np.float32)[fv]    # smooth (vertex) normals stay: only the color is per face
            col = col[fv]
            sc = np.repeat(np.asarray(cell_scalar, np.float32), 3)
            f = np.arange(len(v), dtype=np.int32).reshape(-1, 3)
        e = np.concatenate([mesh.faces[:, [0, 1]], mesh.faces[:, [1, 2]], mesh.faces[:, [2, 0]]])
        e = np.unique(np.sort(e, axis=1), axis=0).astype(np.int32) if len(e) else np.zeros((0, 2), np.int32)
        t = self.t
        self.count = len(f)
        self.n_indices = f.size
        self.n_edges = e.size
        self.buffers = {
            "pos": t.buffer(np.ascontiguousarray(v, np.float32)),
            "nrm": t.buffer(np.ascontiguousarray(nrm, np.float32)),
            "col": t.buffer(np.ascontiguousarray(col)),
            "scal": t.buffer(np.ascontiguousarray(sc, np.float32)),
            "edge_pos": t.buffer(np.ascontiguousarray(mesh.points, np.float32)),
        }
        self.index = t.buffer(np.ascontiguousarray(f, np.int32))
        self.edges = t.buffer(np.ascontiguousarray(e, np.int32))
        # line and vertex cells (curves from cutting a surface, outlines, point sets): drawn unlit from the
        # dataset's own points, un-indexed so that cell attributes stay constant per cell
        extra = np.concatenate([lines.reshape(-1), verts]).astype(np.int64)
        self.n_lines, self.n_verts = lines.size, len(verts)
        if len(extra):
            esc = np.zeros(len(extra), np.float32)
            if scalar and (scalar in ds.point_data or scalar in ds.cell_data):
                assoc, vals = _scalar_values(ds, scalar)
                if assoc == "point":
                    esc = np.asarray(vals, np.float32)[extra]
                elif vert_cells is not None:
                    esc = np.asarray(vals, np.float32)[np.concatenate([np.repeat(line_cells, 2), vert_cells])]
                self.has_scalar = True
                ranges.append(esc)
            ecol = self._colors(ds, ds.n_points)[extra] if getattr(ds, "colors", None) is not None \
                else np.zeros((len(extra), 4), np.uint8)
            self.buffers.update({
                "epos": t.buffer(np.ascontiguousarray(np.asarray(ds.points, np.float32)[extra])),
                "enrm": t.buffer(np.zeros((len(extra), 3), np.float32)),
                "ecol": t.buffer(np.ascontiguousarray(ecol)),
                "escal": t.buffer(np.ascontiguousarray(esc, np.float32)),
            })
        if self.has_scalar:
            self.scalar_range = finite_range(np.concatenate([np.asarray(r, np.float32).reshape(-1) for r in ranges])) \
                if ranges else (0.0, 1.0)

    def _build_slices(self, ds, scalar):
        if not isinstance(ds, ImageData):
            raise DatasetError(f"volume slices need ImageData, got {type(ds).__name__}")
        if not ds.point_data:
            raise DatasetError("ImageData has no point attribute to show")
        name = scalar if scalar in ds.point_data else next(iter(ds.point_data))
        _, vol = _scalar_values(ds, name)
        self.has_scalar = True
        self.scalar_name = name
        self.scalar_range = finite_range(vol)
        data = np.asfortranarray(vol.astype(np.float32))
        nx, ny, nz = ds.dims
        # texture layout: x fastest → bytes of a Fortran-ordered array
        self.texture = self.t.texture3d((nx, ny, nz), 1, data.tobytes(order="F"), dtype="f4")
        self.texture.filter = (0x2601, 0x2601)  # LINEAR
        self.texture.repeat_x = self.texture.repeat_y = self.texture.repeat_z = False
        self.volume_box = ds.bounds
        self.volume_dims = np.array(ds.dims, np.float64)
        self.slice_state = None
        self.buffers = {"quad": self.t.buffer(reserve=18 * 6 * 4)}

    def update_slices(self, fractions, show) -> None:
        """Place the three axis slices at ``fractions`` of the bounds (only those in ``show``)."""
        state = (tuple(float(f) for f in fractions), tuple(bool(x) for x in show))
        if state == self.slice_state:
            return
        self.slice_state = state
        lo, hi = self.volume_box
        dims = self.volume_dims
        quads = []
        for axis in range(3):
            if not state[1][axis]:
                continue
            a, b = [i for i in range(3) if i != axis]
            for ua, ub in ((0, 0), (1, 0), (0, 1), (1, 0), (1, 1), (0, 1)):
                tc = np.zeros(3)
                tc[axis], tc[a], tc[b] = min(max(state[0][axis], 0.0), 1.0), ua, ub
                tex = (tc * (dims - 1) + 0.5) / dims      # [0, 1] of the bounds -> texel centers
                quads.append(np.concatenate([lo + tc * (hi - lo), tex]))
        arr = np.zeros((18, 6), np.float32)
        if quads:
            arr[: len(quads)] = np.asarray(quads, np.float32)
        self.count = len(quads)
        self.buffers["quad"].write(arr.tobytes())

    # ------------------------------------------------------------------ vertex arrays
    def vao(self, program, quad_buffer=None, kind: str = "instanced"):
        key = (id(program), kind)
        if key in self.vaos:
            return self.vaos[key]
        b = self.buffers
        if kind == "instanced":
            content = [(quad_buffer, "2f", "a_corner"), (b["pos"], "3f/i", "a_pos"), (b["nrm"], "3f/i", "a_normal"),
                       (b["rad"], "f/i", "a_radius"), (b["col"], "4f1/i", "a_color"), (b["scal"], "f/i", "a_scalar")]
            vao = self.t.vertex_array(program, content)
        elif kind == "points":
            content = [(b["pos"], "3f", "a_pos"), (b["nrm"], "3f", "a_normal"), (b["rad"], "f", "a_radius"),
                       (b["col"], "4f1", "a_color"), (b["scal"], "f", "a_scalar")]
            vao = self.t.vertex_array(program, content)
        elif kind == "mesh":
            content = [(b["pos"], "3f", "a_pos"), (b["nrm"], "3f", "a_normal"), (b["col"], "4f1", "a_color"),
                       (b["scal"], "f", "a_scalar")]
            vao = self.t.vertex_array(program, content, index_buffer=self.index)
        elif kind == "extra":
            content = [(b["epos"], "3f", "a_pos"), (b["enrm"], "3f", "a_normal"), (b["ecol"], "4f1", "a_color"),
                       (b["escal"], "f", "a_scalar")]
            vao = self.t.vertex_array(program, content)
        elif kind == "edges":
            vao = self.t.vertex_array(program, [(b["edge_pos"], "3f", "a_pos")], index_buffer=self.edges)
        elif kind == "slices":
            vao = self.t.vertex_array(program, [(b["quad"], "3f 3f", "a_pos", "a_tex")])
        else:  # pragma: no cover
            raise ValueError(kind)
        self.vaos[key] = vao
        return vao

    def release(self) -> None:
        for v in self.vaos.values():
            self.t.release(v)
        for b in self.buffers.values():
            self.t.release(b)
        self.t.release(self.index)
        self.t.release(self.edges)
        self.t.release(self.texture)
        self.vaos.clear()
        self.buffers.clear()
        self.index = self.edges = self.texture = None

"""Shared helpers for readers: allocation guards against lying headers."""
from __future__ import annotations

from ..core.datasets import DatasetError

MAX_ALLOC_BYTES = 8 * 1024**3  # never allocate more than this for one array from a header's claim


def check_alloc(path, what: str, count: int, itemsize: int, available: int | None = None) -> None:
    """Refuse a header's element count that cannot be backed by the file (``available`` bytes)
    or would exceed :data:`MAX_ALLOC_BYTES`."""
    if count < 0:
        raise DatasetError(f"{path}: {what}: negative count {count}")
    need = count * itemsize
    if need > MAX_ALLOC_BYTES:
        raise DatasetError(f"{path}: {what}: header claims {count} elements ({need} bytes), over the limit")
    if available is not None and need > available:
        raise DatasetError(f"{path}: {what}: header claims {count} elements ({need} bytes) "
                           f"but only {available} bytes remain in the file")


def _grid_formats(ds) -> str:
    from ..core.datasets import ImageData, RectilinearGrid
    if isinstance(ds, ImageData):
        return ".vti, .nrrd, .nii or .mhd"
    if isinstance(ds, RectilinearGrid):
        return ".vtr"
    return ".vts"


def points_or_surface(path, ds, fmt: str, *, faces: bool = True):
    """The dataset as the writer of a point / surface format ``fmt`` can store it, or a
    :class:`DatasetError` when writing would silently drop structure: a PointCloud or TriangleMesh
    as is; an UnstructuredGrid without cells as a PointCloud, one of only triangle cells as a
    TriangleMesh (``faces=True``); structured grids and other cells are refused, naming formats
    that keep them."""
    from ..core.datasets import (CELL_NAMES, CellType, Grid, PointCloud, TriangleMesh, UnstructuredGrid)

    if isinstance(ds, (PointCloud, TriangleMesh)):
        return ds
    if isinstance(ds, Grid):
        raise DatasetError(f"{path}: {fmt} stores {'point clouds and triangle meshes' if faces else 'points'}; this {type(ds).__name__} "
                           f"with dims {ds.dims} would lose its grid (write {_grid_formats(ds)})")
    if isinstance(ds, UnstructuredGrid):
        if ds.n_cells == 0:
            return PointCloud(ds.points, point_data=ds.point_data)
        if faces and bool((ds.cell_types == CellType.TRIANGLE).all()):
            _, conn = ds.cells_of_type(CellType.TRIANGLE)
            return TriangleMesh(ds.points, conn, point_data=ds.point_data, cell_data=ds.cell_data)
        kinds = ", ".join(f"{len(ids)} {nm}" for nm, ids, _ in ds.cell_blocks())
        raise DatasetError(f"{path}: {fmt} cannot store the cells of this UnstructuredGrid ({kinds}); "
                           f"write .vtu to keep them")
    raise DatasetError(f"{path}: {fmt} cannot store a {type(ds).__name__}")

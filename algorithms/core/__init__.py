"""What every technique family shares.

* :mod:`.datasets` — the data model (PointCloud, TriangleMesh, the grids, UnstructuredGrid) and
  :class:`DatasetError`, the one exception for bad data and bad arguments (a ``ValueError``);
* :mod:`.cells` — cell tables and topology (corner/edge/face tables, grid cells, shared-face pairing,
  boundary facets, edges, adjacency, polygon triangulation);
* :mod:`.tets` — tetrahedra from volume cells (hexahedron splits, conformity), cached cell blocks;
* :mod:`.locator` — the cell locator (bins over cell boxes, parametric inverses), cached per source;
* :mod:`.attributes` — time steps, interpolation along edges, point → cell, cell centres, index maps;
* :mod:`.validate` — argument checks, each raising :class:`DatasetError` naming the argument;
* :mod:`.params` — parameter specs of the technique registries (type, range, default, checked values);
* :mod:`.progress` — progress callbacks and cancellation.
"""
from .datasets import (  # noqa: F401 - re-exported data model
    CellType,
    Dataset,
    DatasetError,
    Grid,
    ImageData,
    PointCloud,
    RectilinearGrid,
    StructuredGrid,
    TriangleMesh,
    UnstructuredGrid,
)
from .progress import Cancelled, CancelToken  # noqa: F401 - re-exported progress API

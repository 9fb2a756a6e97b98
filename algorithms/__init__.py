"""splatview's algorithm library: plain numpy/scipy, no GL, window or app imports.

Everything a viewer panel can do, a script can do with ``algorithms`` alone.
"""
from .datasets import (  # noqa: F401
    CellType, Dataset, DatasetError, ImageData, PointCloud, RectilinearGrid, StructuredGrid,
    TriangleMesh, UnstructuredGrid,
)
from .progress import CancelToken, Cancelled  # noqa: F401

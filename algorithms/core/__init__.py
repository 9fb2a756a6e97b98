"""What every technique family shares: the data model, progress and cancellation."""
from .datasets import (  # noqa: F401
    CellType, Dataset, DatasetError, Grid, ImageData, PointCloud, RectilinearGrid, StructuredGrid,
    TriangleMesh, UnstructuredGrid,
)
from .progress import CancelToken, Cancelled  # noqa: F401

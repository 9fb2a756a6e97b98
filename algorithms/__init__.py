"""splatview's algorithm library: plain numpy/scipy/numba, no GL, window or app imports.

Layout: ``core`` (data model, progress/cancel), ``io`` (readers and writers), and one folder per
technique family — ``extract`` (cutting, contouring, implicit functions, probing, selection) and
``points`` (splat attributes, surface sampling). Everything a viewer panel can do, a script can do
with ``splatview.algorithms`` alone.
"""
from .core import (  # noqa: F401
    CancelToken, Cancelled, CellType, Dataset, DatasetError, Grid, ImageData, PointCloud, RectilinearGrid,
    StructuredGrid, TriangleMesh, UnstructuredGrid,
)

"""splatview's algorithm library: plain numpy/scipy/numba, no GL, window or app imports.

Layout: ``core`` (data model, cell tables and topology, tetrahedra, attribute helpers, validation,
progress/cancel), ``io`` (readers and writers), and one folder per technique family — ``points``
(splat attributes, surface sampling) and ``extract`` (cutting, contouring, implicit functions, probing,
selection). A family imports only ``core``, ``io`` and the families before it in the order
core < io < points < extract (< triangulate < reconstruct < mesh < skeleton), never a sibling after it;
``tests/test_architecture.py`` checks this. Every technique has an array-level function (arrays in,
arrays and index maps out) and a Dataset wrapper. Everything a viewer panel can do, a script can do
with ``splatview.algorithms`` alone.
"""
from .core import (  # noqa: F401 - re-exported data model
    Cancelled,
    CancelToken,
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

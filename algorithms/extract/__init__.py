"""Extraction (Telea ch. 8.1-8.2): cutting, contouring, implicit functions, probing and selection.

Each technique has an array-level function (arrays in, arrays and index maps out) and a Dataset wrapper:

========================  ==========================================================================
Dataset wrapper           array level
========================  ==========================================================================
``contour.isosurface``    ``marching_cubes``, ``marching_hexahedra``, ``marching_tetrahedra``, ``marching_triangles``
``contour.contour``       (the one dispatch from a dataset type to its contouring algorithm)
``cutting.cut``           ``phi(points)`` + the marching functions
``cutting.extract_brick`` ``cutting.brick_indices``
``cutting.grid_surface``  ``core.cells.grid_triangles``
``cutting.outer_faces``   ``core.cells.boundary_faces``
``probe.probe``           ``probe.locate_on_axes``, ``probe.locate_in_tets``, ``core.locator.CellLocator``
``selection.select_*``    ``selection.point_mask``, ``selection.cell_mask``, ``selection.gradient_magnitude``
``connected_components``  ``core.cells.cell_components``
========================  ==========================================================================

Imports only ``core``, ``io`` and ``points``; within the family, ``cutting`` imports ``contour``.
"""

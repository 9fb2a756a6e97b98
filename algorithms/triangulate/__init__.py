"""Grids from scattered points (Telea ch. 8): Delaunay triangulations in 2-D and 3-D, Voronoi diagrams,
quality triangulation of planar straight-line graphs with Steiner points, diagrams under other metrics,
and scattered-data interpolation.

Each technique has an array-level function (points in, arrays out) and a Dataset wrapper.
"""

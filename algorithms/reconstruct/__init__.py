"""Surface reconstruction from point clouds (Telea ch. 8): consistently oriented PCA normals, Hoppe's
signed distance, local Delaunay fans, RBF implicit surfaces, segmentation of noisy and intersecting
surfaces into patches, alpha shapes, ball pivoting and screened Poisson, plus the metrics that compare a
result with the truth.

Each method has an array-level function (points and normals in, vertices and faces out) and a Dataset
wrapper that takes a :class:`~splatview.algorithms.core.datasets.PointCloud` and returns a
:class:`~splatview.algorithms.core.datasets.TriangleMesh`. Long work takes ``progress`` and ``cancel``.
"""

"""Grid processing on triangle meshes (Telea ch. 8): affine and non-affine transforms of any dataset,
Laplacian, Taubin and curvature-weighted smoothing with curvature attributes, vertex-removal decimation,
vertex and floating-cell clustering, quadric edge collapse, simplification envelopes, progressive meshes,
Loop subdivision with adaptive refinement, and isotropic remeshing.

Each operation has an array-level function on ``(V, F)`` that returns arrays and index maps, and a Dataset
wrapper that takes a :class:`~splatview.algorithms.core.datasets.TriangleMesh` and returns a new one with
its point attributes carried over (subset, blended or transferred). Long work takes ``progress`` and
``cancel``.
"""

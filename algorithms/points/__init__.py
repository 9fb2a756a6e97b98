"""Point-cloud techniques: splat attributes (k-NN radii, PCA normals) and surface sampling.

Array level: ``splats.knn_radii``, ``splats.pca_normals``, ``splats.normals_and_radii``,
``splats.edge_radii``, ``sampling.sample_triangles``; Dataset wrappers: ``splats.splat_attributes``,
``splats.mesh_vertex_radii``, ``sampling.sample_surface``. Imports only ``core`` and ``io``.
"""

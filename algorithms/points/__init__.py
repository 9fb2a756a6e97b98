"""Point-cloud techniques: PCA tangent planes and normals with their consistent orientation, splat
attributes (k-NN radii) and surface sampling.

Array level: ``normals.pca_tangent_planes``, ``normals.pca_normals``, ``normals.orient_normals_mst``,
``normals.estimate_normals_arrays``, ``splats.knn_radii``, ``splats.normals_and_radii``,
``splats.edge_radii``, ``sampling.sample_triangles``; Dataset wrappers: ``splats.splat_attributes``,
``splats.mesh_vertex_radii``, ``sampling.sample_surface``. Imports only ``core`` and ``io``.
"""

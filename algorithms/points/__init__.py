"""Point-cloud techniques: splat attributes (k-NN radii, PCA normals) and surface sampling."""

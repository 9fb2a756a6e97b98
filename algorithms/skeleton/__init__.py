"""Surface skeletons (Telea ch. 8): the medial point cloud of an oriented cloud or mesh by shrinking balls,
with a stability guard and an importance measure for simplification; its union of spheres, rendered as
sphere splats, reconstructs the surface without a mesh.
"""

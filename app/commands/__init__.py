"""CLI subcommands. Each module defines ``register(subparsers)`` adding one or more parsers whose
``func(args) -> int`` runs the command. :data:`MODULES` lists them in help order."""
MODULES = ["info", "sample", "convert", "render", "view", "path", "cut", "select", "triangulate", "voronoi",
           "interpolate", "metrics", "normals", "reconstruct",
           "simplify", "lod", "subdivide", "smooth", "transform", "remesh", "curvature", "skeleton"]

"""Independent checks of reconstructed surfaces against analytic truth, shared by the implicit-surface tests:
topology counted from the edge table, distances to the unit sphere and the standard torus, face normals."""
import numpy as np


def topology(v, f):
    """(Euler characteristic, boundary edges, edges with more than two faces)."""
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, c = np.unique(e, axis=0, return_counts=True)
    return len(v) - len(c) + len(f), int((c == 1).sum()), int((c > 2).sum())


def sphere_distance(v):
    """Distance of each point to the unit sphere about the origin."""
    return np.abs(np.linalg.norm(v, axis=1) - 1.0)


def torus_distance(v, R=1.0, r=0.35):
    """Distance of each point to the torus of radii R, r about the z axis."""
    return np.abs(np.hypot(np.hypot(v[:, 0], v[:, 1]) - R, v[:, 2]) - r)


def face_normals(v, f):
    """Unit normals of the triangles, by their winding."""
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)

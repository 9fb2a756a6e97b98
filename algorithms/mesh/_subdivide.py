"""Numba kernel of Loop subdivision: one level of the rules applied to point data without building the
sparse matrix (the stencil-free path of :mod:`splatview.algorithms.mesh.subdivide`)."""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def loop_apply(edges, count, faces, face_edges, vclass, beta, data):
    """One Loop level on data (N, C): the N moved vertices, then one row per edge.

    vclass: 0 interior (beta rule), 1 crease (3/4, 1/8, 1/8 along the crease edges), 2 fixed.
    beta: Loop's weight per vertex (used for interior vertices).
    """
    n, c = data.shape
    ne = edges.shape[0]
    out = np.zeros((n + ne, c))
    deg = np.zeros(n)
    for e in range(ne):
        a = edges[e, 0]
        b = edges[e, 1]
        crease = count[e] != 2
        wa = 0.0
        if vclass[a] == 0:
            wa = beta[a]
        elif vclass[a] == 1 and crease:
            wa = 0.125
        wb = 0.0
        if vclass[b] == 0:
            wb = beta[b]
        elif vclass[b] == 1 and crease:
            wb = 0.125
        we = 0.5 if crease else 0.375
        r = n + e
        for k in range(c):
            out[a, k] += wa * data[b, k]
            out[b, k] += wb * data[a, k]
            out[r, k] = we * (data[a, k] + data[b, k])
        deg[a] += wa
        deg[b] += wb
    for i in range(n):
        w = 1.0 - deg[i]
        for k in range(c):
            out[i, k] += w * data[i, k]
    m = faces.shape[0]
    for f in range(m):
        for j in range(3):
            e = face_edges[f, j]
            if count[e] == 2:
                o = faces[f, (j + 2) % 3]
                r = n + e
                for k in range(c):
                    out[r, k] += 0.125 * data[o, k]
    return out

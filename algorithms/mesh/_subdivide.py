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


@njit(cache=True)
def loop_level_csr(n, edges, count, faces, face_edges, vclass, beta):
    """The (N + E, N) matrix of one Loop level as CSR arrays (indptr, indices, data); the same rules as
    :func:`loop_apply`. Rows may hold a column twice where a face repeats a corner (scipy sums them)."""
    ne = edges.shape[0]
    m = faces.shape[0]
    # entries per vertex row: itself and the ring neighbours its rule uses
    vlen = np.ones(n, np.int64)
    for e in range(ne):
        crease = count[e] != 2
        for s in range(2):
            a = edges[e, s]
            if vclass[a] == 0 or (vclass[a] == 1 and crease):
                vlen[a] += 1
    indptr = np.empty(n + ne + 1, np.int64)
    indptr[0] = 0
    for i in range(n):
        indptr[i + 1] = indptr[i] + vlen[i]
    for e in range(ne):
        indptr[n + e + 1] = indptr[n + e] + (4 if count[e] == 2 else 2)
    nnz = indptr[n + ne]
    indices = np.empty(nnz, np.int64)
    data = np.empty(nnz)
    fill = np.empty(n + ne, np.int64)
    deg = np.zeros(n)
    for i in range(n):
        fill[i] = indptr[i] + 1                                       # slot 0: the vertex itself
    for e in range(ne):
        crease = count[e] != 2
        a = edges[e, 0]
        b = edges[e, 1]
        for s in range(2):
            p = a if s == 0 else b
            q = b if s == 0 else a
            w = 0.0
            if vclass[p] == 0:
                w = beta[p]
            elif vclass[p] == 1 and crease:
                w = 0.125
            if w != 0.0:
                indices[fill[p]] = q
                data[fill[p]] = w
                fill[p] += 1
                deg[p] += w
        r = indptr[n + e]
        we = 0.5 if crease else 0.375
        indices[r] = a
        data[r] = we
        indices[r + 1] = b
        data[r + 1] = we
        fill[n + e] = r + 2
    for i in range(n):
        indices[indptr[i]] = i
        data[indptr[i]] = 1.0 - deg[i]
    for f in range(m):
        for j in range(3):
            e = face_edges[f, j]
            if count[e] == 2:
                r = fill[n + e]
                if r < indptr[n + e + 1]:
                    indices[r] = faces[f, (j + 2) % 3]
                    data[r] = 0.125
                    fill[n + e] = r + 1
    return indptr, indices, data

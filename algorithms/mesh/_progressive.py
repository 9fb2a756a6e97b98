"""numba kernels of progressive meshes (:mod:`splatview.algorithms.mesh.progressive`).

Vertices are numbered by level: the base vertices first, then one vertex per split in split order, then
the input's unreferenced vertices. ``parent[v]`` is the vertex that v was collapsed into (``parent[v] < v``),
-1 for a base or unreferenced vertex. At level n (vertices 0..n-1 active) a face corner shows the first
vertex below n on the chain ``c, parent[c], parent[parent[c]], ...`` of its input vertex c.
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def replay_positions(V, kept, removed, positions):
    """Replay the collapses on the positions ``V`` (modified: it ends as the last level's positions).

    Returns the kept vertex's position before each collapse and the removed vertex's position when it goes.
    """
    k_all = len(kept)
    before = np.empty((k_all, 3))
    gone = np.empty((k_all, 3))
    for k in range(k_all):
        a = kept[k]
        b = removed[k]
        for j in range(3):
            before[k, j] = V[a, j]
            gone[k, j] = V[b, j]
            V[a, j] = positions[k, j]
    return before, gone


@njit(cache=True)
def _pair_level(x, y, parent):
    """The fewest active vertices at which corners x and y show different vertices (-1: never)."""
    if x == y:
        return -1
    px = np.int64(1) << 62
    py = np.int64(1) << 62
    while x != y:
        if x > y:
            if parent[x] < 0:          # a root above every vertex of y's chain: different trees
                return 0
            px = x
            x = parent[x]
        else:
            if parent[y] < 0:
                return 0
            py = y
            y = parent[y]
    return min(px, py) + 1


@njit(cache=True)
def appear_levels(F, parent, n_base, n_all):
    """The level (number of active vertices) at which each face first has three distinct corners.

    A face with a repeated input corner appears only at the full level ``n_all``.
    """
    m = F.shape[0]
    out = np.empty(m, np.int64)
    for f in range(m):
        a = F[f, 0]
        b = F[f, 1]
        c = F[f, 2]
        lab = _pair_level(a, b, parent)
        lbc = _pair_level(b, c, parent)
        lca = _pair_level(c, a, parent)
        if lab < 0 or lbc < 0 or lca < 0:
            out[f] = n_all
        else:
            out[f] = max(n_base, max(lab, max(lbc, lca)))
    return out


@njit(cache=True)
def count_events(F, L, parent, n_all):
    """Corner switches per split vertex (offsets, length n_all + 1) and the faces' rows when they appear."""
    m = F.shape[0]
    offsets = np.zeros(n_all + 1, np.int64)
    rows = np.empty((m, 3), np.int32)
    for f in range(m):
        lf = L[f]
        for s in range(3):
            a = F[f, s]
            while a >= lf:
                offsets[a + 1] += 1
                a = parent[a]
            rows[f, s] = a
    for v in range(n_all):
        offsets[v + 1] += offsets[v]
    return offsets, rows


@njit(cache=True)
def fill_events(F, L, parent, offsets):
    """The corners (face * 3 + slot) each split switches from its parent to the new vertex."""
    m = F.shape[0]
    fill = offsets[:-1].copy()
    ev = np.empty(offsets[-1], np.int32)
    for f in range(m):
        lf = L[f]
        for s in range(3):
            a = F[f, s]
            while a >= lf:
                ev[fill[a]] = f * 3 + s
                fill[a] += 1
                a = parent[a]
    return ev


@njit(cache=True)
def move(V, Fflat, start, stop, parent, before, after, appear, offsets, ev):
    """Move the level from ``start`` to ``stop`` active vertices, in place: splits up, collapses down."""
    if stop > start:
        for v in range(start, stop):
            p = parent[v]
            if p >= 0:
                for j in range(3):
                    V[p, j] = before[v, j]
            for j in range(3):
                V[v, j] = appear[v, j]
            for e in range(offsets[v], offsets[v + 1]):
                Fflat[ev[e]] = v
    else:
        for v in range(start - 1, stop - 1, -1):
            p = parent[v]
            if p >= 0:
                for e in range(offsets[v], offsets[v + 1]):
                    Fflat[ev[e]] = p
                for j in range(3):
                    V[p, j] = after[v, j]

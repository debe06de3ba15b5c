"""A front's trial set: the heap of (distance, vertex), the touched list, the seeding and the
clean-up, shared by the surface march and by Dijkstra along edges (:func:`dijkstra`)."""

from __future__ import annotations

import heapq

import numpy as np
from numba import njit

_INF = np.inf


@njit(cache=True, inline="always")
def touch(touched, n_touched, state, u):
    """Make ``u`` a trial vertex, listing it in ``touched`` (grown as needed) the first time."""
    if state[u] == 0:
        state[u] = 1
        if n_touched == len(touched):
            touched = np.concatenate((touched, np.empty(len(touched), dtype=np.int64)))
        touched[n_touched] = u
        n_touched += 1
    return touched, n_touched


@njit(cache=True)
def settled(touched, n_touched, state, dist, limit):
    """The settled vertices among ``touched`` (within ``limit``); the others are reset."""
    out = 0
    for i in range(n_touched):
        v = touched[i]
        if state[v] >= 2 and dist[v] <= limit:
            touched[out] = v
            out += 1
        else:
            dist[v] = _INF
            state[v] = 0
    return touched[:out]


@njit(cache=True)
def seed(sources, source_d, dist, state):
    """Start a front: the sources as trial vertices, in a heap of (distance, vertex).

    numba's typed heapq with lazy deletion: faster here than an indexed heap with decrease-key
    (measured: 43 vs 67 ms for Dijkstra over 164k vertices). Returns (heap, touched, n_touched).
    """
    heap = [(0.0, np.int64(0))]
    heap.pop()
    touched = np.empty(max(64, 2 * len(sources)), dtype=np.int64)
    n_touched = 0
    for s in range(len(sources)):
        v = sources[s]
        d = source_d[s]
        if d < dist[v]:
            touched, n_touched = touch(touched, n_touched, state, v)
            dist[v] = d
            heapq.heappush(heap, (d, v))
    return heap, touched, n_touched



@njit(cache=True, nogil=True)
def dijkstra(indptr, indices, weights, sources, source_d, dist, state, target, n_targets, limit, code, blocked):
    """Multi-source Dijkstra over a CSR graph with the same stop rules and workspace as ``march``."""
    n = len(indptr) - 1
    heap, touched, n_touched = seed(sources, source_d, dist, state)
    remaining = n_targets
    while len(heap) > 0:
        d, v = heapq.heappop(heap)
        if state[v] == 2 or d > dist[v]:
            continue  # a stale entry (the vertex was queued again with a smaller distance)
        if d > limit:
            break
        state[v] = 2
        if target[v]:
            remaining -= 1
            if n_targets > 0 and remaining == 0:
                break
        for j in range(indptr[v], indptr[v + 1]):
            u = indices[j]
            if state[u] == 2 or (state[u] == 0 and code[u] == blocked):
                continue
            cand = d + weights[j]
            if cand < dist[u]:
                touched, n_touched = touch(touched, n_touched, state, u)
                dist[u] = cand
                heapq.heappush(heap, (cand, u))
    return settled(touched, n_touched, state, dist, limit), n

"""Compiled inner loops of the explorers' planning and scan matching (numba).

The planners' per-decision work is a few graph searches and small-array steps over grids
of some ten thousand cells; as numpy calls it was dominated by building edge lists of the
8-neighbour lattice (a dozen arrays of eight entries per cell) and by per-call overhead.
Each kernel here does one such step in a loop over the cells or points. Every kernel is
written to give the same numbers, bit for bit, as the numpy code it replaces (same
operations in the same order, no fast-math), so that the explorers' decisions do not change;
``tests/test_planning_kernels.py`` checks each against that code. ``cache=True`` keeps the
compiled code beside this file (or in numba's user cache).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "lattice_csr",
    "multi_source_dijkstra",
]

# The 8 neighbour offsets (drow, dcol), in the order of ``agents.cost_map._NEIGHBOURS``.
_DR = np.array([-1, -1, -1, 0, 0, 1, 1, 1], dtype=np.int64)
_DC = np.array([-1, 0, 1, -1, 1, -1, 0, 1], dtype=np.int64)


@njit(cache=True, nogil=True)
def lattice_csr(
    traversable: np.ndarray,
    extra: np.ndarray,
    rows: int,
    cols: int,
    resolution: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The CSR arrays of the 8-neighbour graph over ``traversable`` cells.

    An edge joins every traversable cell to each traversable neighbour, listed by tail cell
    (row-major) and, within a cell, in the neighbour order ``(-1, -1), (-1, 0), ... (1, 1)``
    (so the heads of each row are sorted). Its weight is the step's length (``resolution``,
    or ``sqrt(2)`` times it diagonally) times ``1 + extra`` of the head cell when ``extra``
    holds one value per cell (an empty ``extra`` adds nothing).

    Args:
        traversable: Flat bool mask, ``rows * cols``.
        extra: Flat float64 extra relative cost per cell, or an empty array.
        rows: Grid rows.
        cols: Grid columns.
        resolution: Cell side (m).

    Returns:
        ``indptr`` (int64, ``n + 1``), ``indices`` (int64) and ``weights`` (float64).
    """
    n = rows * cols
    straight = resolution
    diagonal = math.sqrt(2.0) * resolution
    has_extra = extra.size == n
    indptr = np.zeros(n + 1, dtype=np.int64)
    indices = np.empty(8 * n, dtype=np.int64)
    weights = np.empty(8 * n, dtype=np.float64)
    m = 0
    for r in range(rows):
        for c in range(cols):
            tail = r * cols + c
            if traversable[tail]:
                for k in range(8):
                    rr = r + _DR[k]
                    cc = c + _DC[k]
                    if 0 <= rr < rows and 0 <= cc < cols:
                        head = rr * cols + cc
                        if traversable[head]:
                            w = diagonal if _DR[k] != 0 and _DC[k] != 0 else straight
                            if has_extra:
                                w = w * (1.0 + extra[head])
                            indices[m] = head
                            weights[m] = w
                            m += 1
            indptr[tail + 1] = m
    return indptr, indices[:m].copy(), weights[:m].copy()


@njit(cache=True, nogil=True)
def _sift_down(keys: np.ndarray, items: np.ndarray, size: int) -> None:
    i = 0
    key, item = keys[size], items[size]
    while True:
        child = 2 * i + 1
        if child >= size:
            break
        if child + 1 < size and keys[child + 1] < keys[child]:
            child += 1
        if keys[child] < key:
            keys[i], items[i] = keys[child], items[child]
            i = child
        else:
            break
    keys[i], items[i] = key, item


@njit(cache=True, nogil=True)
def multi_source_dijkstra(
    values: np.ndarray,
    cost: np.ndarray,
    update: np.ndarray,
    rows: int,
    cols: int,
) -> None:
    """Shortest-path costs from the cells of finite ``values``, in place, on the 8-lattice.

    Stepping from a cell ``u`` into a neighbour ``c`` costs ``cost[u]``; only cells with
    ``update`` set are entered (and so changed); every cell of finite value relays. The
    result is the least ``values[source] + sum of costs`` over paths into each updated
    cell (``inf`` where none leads).

    With positive costs the fixed point ``v[c] = min_u (v[u] + cost[u])`` (each sum rounded
    as float64) is unique, so any correct Dijkstra search gives it bit for bit, whatever
    the order it settles equal keys in: this one (a binary heap with lazy deletion) gives
    the same array as ``scipy.sparse.csgraph.dijkstra(..., min_only=True)`` on the same
    graph (``agents.cost_map.dijkstra_values``).

    Args:
        values: Flat float64 initial values: the sources' own (0 for goals), ``inf``
            elsewhere; overwritten with the result.
        cost: Flat float64 cost of stepping out of each cell (> 0).
        update: Flat bool mask of the cells the search may enter.
        rows: Grid rows.
        cols: Grid columns.
    """
    n = rows * cols
    capacity = 9 * n + 1
    keys = np.empty(capacity, dtype=np.float64)
    items = np.empty(capacity, dtype=np.int64)
    done = np.zeros(n, dtype=np.bool_)
    size = 0
    for cell in range(n):
        if values[cell] < math.inf:
            # Push with a sift up.
            i = size
            size += 1
            key = values[cell]
            while i > 0:
                parent = (i - 1) // 2
                if key < keys[parent]:
                    keys[i], items[i] = keys[parent], items[parent]
                    i = parent
                else:
                    break
            keys[i], items[i] = key, cell
    while size > 0:
        key, u = keys[0], items[0]
        size -= 1
        if size > 0:
            _sift_down(keys, items, size)
        if done[u] or key > values[u]:
            continue
        done[u] = True
        r, c = u // cols, u % cols
        through = key + cost[u]
        for k in range(8):
            rr = r + _DR[k]
            cc = c + _DC[k]
            if 0 <= rr < rows and 0 <= cc < cols:
                v = rr * cols + cc
                if update[v] and not done[v] and through < values[v]:
                    values[v] = through
                    i = size
                    size += 1
                    while i > 0:
                        parent = (i - 1) // 2
                        if through < keys[parent]:
                            keys[i], items[i] = keys[parent], items[parent]
                            i = parent
                        else:
                            break
                    keys[i], items[i] = through, v

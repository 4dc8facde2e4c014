"""Compiled inner loops of the explorers' planning and scan matching (numba).

The planners' per-decision work is a few graph searches and small-array steps over grids
of some ten thousand cells; as numpy calls it was dominated by building edge lists of the
8-neighbour lattice (a dozen arrays of eight entries per cell) and by per-call overhead.
Each kernel here does one such step in a loop over the cells or points. Every kernel is
written to give the same numbers, bit for bit, as the numpy code it replaces (same
operations in the same order, no fast-math), so that the explorers' decisions do not change;
``tests/test_agent_kernels.py`` checks each against that code. ``cache=True`` keeps the
compiled code beside this file (or in numba's user cache).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "MAX_SUMMED",
    "add_echo_counts",
    "choose_heading",
    "descend",
    "echo_cells",
    "first_in_sight",
    "match_pass",
    "match_passes",
    "lattice_csr",
    "lattice_dijkstra",
    "multi_source_dijkstra",
    "repair_multi_source",
    "near_distances",
    "near_in_box",
    "refresh_obstacle_costs",
    "scan_scores",
    "stamp_near",
    "stamp_near_cell",
    "travel_ahead",
    "travel_per_direction",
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


#: The most points :func:`scan_scores` sums: numpy adds up to 128 values of a row in eight
#: interleaved partial sums and splits longer rows in halves (a recursion that numba's
#: cache does not load back safely), so longer scans are left to numpy.
MAX_SUMMED = 128


@njit(cache=True, nogil=True)
def _pairwise_sum(a: np.ndarray, n: int) -> float:
    """``np.sum`` of ``a[:n]`` (``n <= MAX_SUMMED``) as numpy adds a contiguous row."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[0], a[1], a[2], a[3]
    r4, r5, r6, r7 = a[4], a[5], a[6], a[7]
    i = 8
    while i < n - (n % 8):
        r0 += a[i]
        r1 += a[i + 1]
        r2 += a[i + 2]
        r3 += a[i + 3]
        r4 += a[i + 4]
        r5 += a[i + 5]
        r6 += a[i + 6]
        r7 += a[i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[i]
        i += 1
    return res


@njit(cache=True, nogil=True)
def _linear_at(field: np.ndarray, v: float, u: float) -> float:
    """``scipy.ndimage.map_coordinates(field, [[v], [u]], order=1, cval=0.0)[0]``.

    The same arithmetic: outside ``[0, len - 1]`` on either axis (or NaN) the value is 0;
    weights ``1 - f`` and ``1 - (1 - f)`` of the fraction ``f``; the four corner terms
    ``(value * row weight) * column weight`` added to 0 in C order. At the last row or
    column the second corner (weight 0) is the mirrored one, as scipy takes it.
    """
    rows, cols = field.shape
    if not (v >= 0.0 and v <= rows - 1 and u >= 0.0 and u <= cols - 1):
        return 0.0
    fv = math.floor(v)
    fu = math.floor(u)
    r0, c0 = int(fv), int(fu)
    wr0 = 1.0 - (v - fv)
    wr1 = 1.0 - wr0
    wc0 = 1.0 - (u - fu)
    wc1 = 1.0 - wc0
    r1 = r0 + 1 if r0 + 1 < rows else max(0, rows - 2)
    c1 = c0 + 1 if c0 + 1 < cols else max(0, cols - 2)
    t = 0.0
    t += field[r0, c0] * wr0 * wc0
    t += field[r0, c1] * wr0 * wc1
    t += field[r1, c0] * wr1 * wc0
    t += field[r1, c1] * wr1 * wc1
    return t


@njit(cache=True, nogil=True)
def scan_scores(
    field: np.ndarray,
    x0: float,
    y0: float,
    resolution: float,
    points: np.ndarray,
    poses: np.ndarray,
    cos_theta: np.ndarray,
    sin_theta: np.ndarray,
) -> np.ndarray:
    """Summed field (bilinear, 0 outside) at robot-frame points seen from each pose.

    The loop form of ``agents.localization.ScanMatchingMapper._scores`` as it was written
    with numpy and ``map_coordinates``, the same numbers bit for bit: the heading's cosine
    and sine come in computed by numpy (``np.cos`` need not round like a compiled
    ``cos``), each point is placed with the same operations in the same order, looked up
    as :func:`_linear_at` and the points summed pairwise like ``np.sum`` along a row.

    Args:
        field: The field (float64, rows x cols).
        x0: Grid origin x (m).
        y0: Grid origin y (m).
        resolution: Cell side (m).
        points: Robot-frame points, ``(n, 2)``, at most :data:`MAX_SUMMED`.
        poses: Candidate poses, ``(k, 3)``.
        cos_theta: ``np.cos(poses[:, 2])``.
        sin_theta: ``np.sin(poses[:, 2])``.

    Returns:
        ``(k,)`` scores.
    """
    k_poses = poses.shape[0]
    n = points.shape[0]
    out = np.empty(k_poses)
    values = np.empty(n)
    for k in range(k_poses):
        c, s = cos_theta[k], sin_theta[k]
        px, py = poses[k, 0], poses[k, 1]
        for i in range(n):
            x = (px + c * points[i, 0]) - s * points[i, 1]
            y = (py + s * points[i, 0]) + c * points[i, 1]
            v = (y - y0) / resolution - 0.5
            u = (x - x0) / resolution - 0.5
            values[i] = _linear_at(field, v, u)
        out[k] = _pairwise_sum(values, n)
    return out


@njit(cache=True, nogil=True)
def add_echo_counts(
    flat: np.ndarray,
    hits: np.ndarray,
    field: np.ndarray,
    dr: np.ndarray,
    dc: np.ndarray,
    weight: np.ndarray,
    hit_cap: float,
) -> None:
    """Count echo points per cell and add a blurred unit per point below the cap, in place.

    ``hits`` (flat float32) gains 1 per point of ``flat``; each distinct cell, in ascending
    order, stamps ``min(points there, cap - hits before)`` times the stamp ``weight`` at
    ``(dr, dc)`` around it into ``field`` (clipped to the grid), adding in the order
    ``np.add.at`` would: the numbers of ``agents.localization.ScanMatchingMapper`` as it
    was written with ``np.unique`` and ``np.add.at``.
    """
    rows, cols = field.shape
    cells = np.sort(flat)
    cap = np.float32(hit_cap)
    n = cells.size
    units = np.zeros(n, dtype=np.float64)
    i = 0
    while i < n:
        j = i
        while j < n and cells[j] == cells[i]:
            j += 1
        room = cap - hits[cells[i]]
        if room < 0:
            room = np.float32(0.0)
        units[i] = min(float(j - i), float(room))
        i = j
    for k in range(flat.size):
        hits[flat[k]] += np.float32(1.0)
    for i in range(n):
        if units[i] <= 0.0:
            continue
        r, c = cells[i] // cols, cells[i] % cols
        for m in range(dr.size):
            rr, cc = r + dr[m], c + dc[m]
            if 0 <= rr < rows and 0 <= cc < cols:
                field[rr, cc] += units[i] * weight[m]


@njit(cache=True, nogil=True)
def near_distances(occupied: np.ndarray, reach: int) -> np.ndarray:
    """Distance (in cells) from each cell to the nearest ``occupied`` cell, up to ``reach``.

    Cells whose nearest occupied cell is more than ``reach`` cells away get ``inf``;
    every other cell gets ``sqrt(dr^2 + dc^2)`` of its nearest one, the number
    ``scipy.ndimage.distance_transform_edt(~occupied)`` gives it, bit for bit. Only
    occupied cells with a free 4-neighbour are stamped: the nearest occupied cell of a free
    cell always has one (its neighbour towards the free cell along the longer axis is
    nearer still, so it cannot be occupied).

    Args:
        occupied: 2-D bool mask.
        reach: Largest distance computed (cells).

    Returns:
        float64 distances of the mask's shape (0 on occupied cells).
    """
    rows, cols = occupied.shape
    best = np.full((rows, cols), np.iinfo(np.int64).max, dtype=np.int64)
    limit = reach * reach
    for r in range(rows):
        for c in range(cols):
            if not occupied[r, c]:
                continue
            best[r, c] = 0
            edge = (
                (r > 0 and not occupied[r - 1, c])
                or (r + 1 < rows and not occupied[r + 1, c])
                or (c > 0 and not occupied[r, c - 1])
                or (c + 1 < cols and not occupied[r, c + 1])
            )
            if not edge:
                continue
            for rr in range(max(0, r - reach), min(rows, r + reach + 1)):
                dr2 = (rr - r) * (rr - r)
                for cc in range(max(0, c - reach), min(cols, c + reach + 1)):
                    d2 = dr2 + (cc - c) * (cc - c)
                    if d2 <= limit and d2 < best[rr, cc]:
                        best[rr, cc] = d2
    out = np.empty((rows, cols), dtype=np.float64)
    for r in range(rows):
        for c in range(cols):
            d2 = best[r, c]
            out[r, c] = math.sqrt(float(d2)) if d2 <= limit else math.inf
    return out


@njit(cache=True, nogil=True)
def travel_ahead(
    ranges: np.ndarray,
    cos_a: np.ndarray,
    sin_a: np.ndarray,
    body_radius: float,
    max_range: float,
    half: float,
    half2: float,
) -> float:
    """``agents.steering.free_travel`` from the beams' cosines and sines, the same number.

    ``half`` is the corridor's half width, ``half2`` its square (as Python squares it).
    """
    best = math.inf
    seen = False
    for i in range(ranges.size):
        if ranges[i] < max_range:
            d = ranges[i] + body_radius
            x = d * cos_a[i]
            y = d * sin_a[i]
            if x > 0 and abs(y) < half:
                t = x - math.sqrt(half2 - y * y)
                if t < best:
                    best = t
                seen = True
    if not seen:
        return max_range
    return best if best > 0.0 else 0.0


@njit(cache=True, nogil=True)
def travel_per_direction(
    ranges: np.ndarray,
    cos_rel: np.ndarray,
    sin_rel: np.ndarray,
    body_radius: float,
    max_range: float,
    half: float,
    half2: float,
) -> np.ndarray:
    """Free travel along each candidate direction (``agents.steering.free_heading``'s).

    ``cos_rel[k, i]`` and ``sin_rel[k, i]`` are of beam ``i``'s bearing seen from
    direction ``k``; beams without an echo are skipped. Each direction's travel is clipped
    to ``[0, max_range]`` as numpy's ``minimum(maximum(min(...), 0), max_range)`` does.
    """
    n_dir, n_beams = cos_rel.shape
    out = np.empty(n_dir)
    for k in range(n_dir):
        best = math.inf
        for i in range(n_beams):
            if ranges[i] < max_range:
                d = ranges[i] + body_radius
                x = d * cos_rel[k, i]
                y = d * sin_rel[k, i]
                if x > 0 and abs(y) < half:
                    room = half2 - y * y
                    t = x - math.sqrt(room if room >= 0.0 else 0.0)
                    if t < best:
                        best = t
        best = best if best >= 0.0 else 0.0
        out[k] = best if best <= max_range else max_range
    return out


@njit(cache=True, nogil=True)
def match_pass(
    best: np.ndarray,
    predicted: np.ndarray,
    c: float,
    s: float,
    along: np.ndarray,
    across: np.ndarray,
    turn: np.ndarray,
    cos_heading: np.ndarray,
    sin_heading: np.ndarray,
    sigmas: np.ndarray,
    weight: float,
    field: np.ndarray,
    x0: float,
    y0: float,
    resolution: float,
    points: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One pass of ``ScanMatchingMapper.match``: candidates, and score minus prior of each.

    Candidate ``k`` is ``best`` moved by ``along[k]`` and ``across[k]`` in the frame of
    the predicted heading (cosine ``c``, sine ``s``) and turned by ``turn[k]``; its prior
    is the squared offset from ``predicted`` along, across (``sigmas`` 0 and 1) and in
    heading (``sigmas[2]``), times ``weight``; its score is :func:`scan_scores`'s. The
    same operations in the same order as the numpy code of ``match``; ``cos_heading`` and
    ``sin_heading`` are numpy's of ``best[2] + turn``.

    Returns:
        Candidates ``(k, 3)``, their scores ``(k,)`` and totals ``score - weight * prior``.
    """
    k_all = along.size
    n = points.shape[0]
    candidates = np.empty((k_all, 3))
    scores = np.empty(k_all)
    totals = np.empty(k_all)
    values = np.empty(n)
    for k in range(k_all):
        cx = (best[0] + c * along[k]) - s * across[k]
        cy = (best[1] + s * along[k]) + c * across[k]
        ch = best[2] + turn[k]
        candidates[k, 0] = cx
        candidates[k, 1] = cy
        candidates[k, 2] = ch
        o0 = cx - predicted[0]
        o1 = cy - predicted[1]
        o2 = ch - predicted[2]
        o_along = c * o0 + s * o1
        o_across = -s * o0 + c * o1
        a = o_along / sigmas[0]
        b = o_across / sigmas[1]
        t = o2 / sigmas[2]
        penalty = (a * a + b * b) + t * t
        ck, sk = cos_heading[k], sin_heading[k]
        for i in range(n):
            x = (cx + ck * points[i, 0]) - sk * points[i, 1]
            y = (cy + sk * points[i, 0]) + ck * points[i, 1]
            v = (y - y0) / resolution - 0.5
            u = (x - x0) / resolution - 0.5
            values[i] = _linear_at(field, v, u)
        scores[k] = _pairwise_sum(values, n)
        totals[k] = scores[k] - weight * penalty
    return candidates, scores, totals


@njit(cache=True, nogil=True)
def descend(
    values: np.ndarray,
    cost: np.ndarray,
    row: int,
    col: int,
    heading: float,
    angles: np.ndarray,
    weight: float,
    n_steps: int,
) -> np.ndarray:
    """Cells along the descent of ``values`` (``ValueIterationExplorer._descend``'s loop).

    Each step goes to the downhill 8-neighbour of least ``values + cost`` plus ``weight``
    per radian of turn from the direction so far (``angles[k]`` is neighbour ``k``'s, in
    ``_DR``/``_DC`` order; the first strictly best wins), until ``n_steps`` steps, a cell
    of value 0 or no downhill neighbour.

    Returns:
        ``(m, 2)`` int64 cells, the start first.
    """
    rows, cols = values.shape
    cells = np.empty((n_steps + 1, 2), dtype=np.int64)
    cells[0, 0], cells[0, 1] = row, col
    m = 1
    current = values[row, col]
    two_pi = 2.0 * math.pi
    for _ in range(n_steps):
        if current == 0.0:
            break
        best = math.inf
        best_r, best_c, best_angle = -1, -1, heading
        for k in range(8):
            r, c = row + _DR[k], col + _DC[k]
            if 0 <= r < rows and 0 <= c < cols and values[r, c] < current:
                turn = abs((angles[k] - heading + math.pi) % two_pi - math.pi)
                through = values[r, c] + cost[r, c] + weight * turn
                if through < best:
                    best, best_r, best_c, best_angle = through, r, c, angles[k]
        if best_r < 0:
            break
        row, col = best_r, best_c
        heading = best_angle
        current = values[row, col]
        cells[m, 0], cells[m, 1] = row, col
        m += 1
    return cells[:m].copy()


@njit(cache=True, nogil=True)
def _before(key_a: float, item_a: int, key_b: float, item_b: int) -> bool:
    """Whether entry a leaves the queue before entry b: smaller key, then larger index."""
    return key_a < key_b or (key_a == key_b and item_a > item_b)


@njit(cache=True, nogil=True)
def lattice_dijkstra(
    traversable: np.ndarray,
    extra: np.ndarray,
    rows: int,
    cols: int,
    resolution: float,
    start: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Path costs and predecessors from ``start`` over the graph of :func:`lattice_csr`.

    The search ``scipy.sparse.csgraph.dijkstra(graph, indices=start,
    return_predecessors=True)`` makes on that graph (scipy 1.17: a binary heap of
    ``(-distance, index)`` pairs with lazy deletion), step for step: entries leave the
    queue by distance and, between equal distances, by the larger index first (every
    entry is a distinct pair, so that order is the same in any heap); each settled cell
    relaxes its neighbours in the graph's order, a predecessor changing only on a strict
    improvement. So the distances and the predecessors (which decide between equally
    short paths) are scipy's.

    Returns:
        Distances (float64, ``inf`` where unreachable) and predecessors (int64, -9999 for
        none), flat.
    """
    n = rows * cols
    straight = resolution
    diagonal = math.sqrt(2.0) * resolution
    has_extra = extra.size == n
    dist = np.full(n, math.inf)
    pred = np.full(n, -9999, dtype=np.int64)
    capacity = 8 * n + 1
    keys = np.empty(capacity, dtype=np.float64)
    items = np.empty(capacity, dtype=np.int64)
    dist[start] = 0.0
    keys[0], items[0] = 0.0, start
    size = 1
    while size > 0:
        key, u = keys[0], items[0]
        size -= 1
        if size > 0:
            # Sift the last entry down from the root.
            last_key, last_item = keys[size], items[size]
            i = 0
            while True:
                child = 2 * i + 1
                if child >= size:
                    break
                if child + 1 < size and _before(
                    keys[child + 1], items[child + 1], keys[child], items[child]
                ):
                    child += 1
                if _before(keys[child], items[child], last_key, last_item):
                    keys[i], items[i] = keys[child], items[child]
                    i = child
                else:
                    break
            keys[i], items[i] = last_key, last_item
        if dist[u] < key:
            continue
        r, c = u // cols, u % cols
        for k in range(8):
            rr = r + _DR[k]
            cc = c + _DC[k]
            if not (0 <= rr < rows and 0 <= cc < cols):
                continue
            v = rr * cols + cc
            if not traversable[v]:
                continue
            w = diagonal if _DR[k] != 0 and _DC[k] != 0 else straight
            if has_extra:
                w = w * (1.0 + extra[v])
            through = key + w
            if dist[v] > through:
                dist[v] = through
                pred[v] = u
                i = size
                size += 1
                while i > 0:
                    parent = (i - 1) // 2
                    if _before(through, v, keys[parent], items[parent]):
                        keys[i], items[i] = keys[parent], items[parent]
                        i = parent
                    else:
                        break
                keys[i], items[i] = through, v
    return dist, pred


@njit(cache=True, nogil=True)
def first_in_sight(
    blocking: np.ndarray,
    clearance: np.ndarray,
    min_clearance: float,
    start_row: int,
    start_col: int,
    rows: np.ndarray,
    cols: np.ndarray,
) -> int:
    """Index of the first end cell whose straight line from the start is clear, or -1.

    The test of :func:`agents.planning.lines_of_sight` (the same samples: step ``k`` of
    ``n = max(|drow|, |dcol|)`` at ``rint(start + d * (k / n))``; samples outside the grid
    block nothing; a cell blocks when ``blocking`` or, with a non-empty ``clearance`` and
    ``min_clearance`` > 0, when its clearance is below ``min_clearance``), run over the ends
    in order and stopping at the first clear one: a best-first search tests only the
    candidates before its answer, and each line only up to its first blocked sample.
    """
    n_rows, n_cols = blocking.shape
    use_clearance = clearance.size > 0 and min_clearance > 0
    for i in range(rows.size):
        drow = rows[i] - start_row
        dcol = cols[i] - start_col
        n = max(abs(drow), abs(dcol))
        denominator = max(n, 1)
        clear = True
        for k in range(1, n + 1):
            fraction = k / denominator
            r = int(np.rint(start_row + drow * fraction))
            c = int(np.rint(start_col + dcol * fraction))
            if 0 <= r < n_rows and 0 <= c < n_cols:
                if blocking[r, c] or (use_clearance and clearance[r, c] < min_clearance):
                    clear = False
                    break
        if clear:
            return i
    return -1


@njit(cache=True, nogil=True)
def choose_heading(
    ranges: np.ndarray,
    cos_rel: np.ndarray,
    sin_rel: np.ndarray,
    candidates: np.ndarray,
    desired: float,
    body_radius: float,
    max_range: float,
    half: float,
    half2: float,
    min_travel: float,
) -> tuple[int, int, float]:
    """The candidate direction ``agents.steering.free_heading`` takes, in one pass.

    :func:`travel_per_direction` along every candidate, then the numpy steps that followed
    it: the offset ``|wrap(candidate - desired)|`` (``(x + pi) % 2 pi - pi``, the
    project's wrap, which numba's float ``%`` computes as numpy and Python do), the first
    candidate of least offset among those with ``min_travel`` (``argmin`` of ``where``),
    else the first of most ``travel - 1e-3 * offset`` (``argmax``).

    Returns:
        ``(status, k, travel[k])``: status 0 when no beam has an echo (``k`` is -1), 1 when
        candidate ``k`` is free and within half a candidate step of ``desired`` (the caller
        then tests ``desired`` itself), 2 when ``k`` is free, 3 when none is (``k`` has the
        most room).
    """
    n_beams = ranges.size
    seen = False
    for i in range(n_beams):
        if ranges[i] < max_range:
            seen = True
            break
    if not seen:
        return 0, -1, max_range
    travel = travel_per_direction(ranges, cos_rel, sin_rel, body_radius, max_range, half, half2)
    n = candidates.size
    two_pi = 2.0 * math.pi
    best_k = -1
    best_offset = math.inf
    for k in range(n):
        if travel[k] >= min_travel:
            offset = abs((candidates[k] - desired + math.pi) % two_pi - math.pi)
            if offset < best_offset:
                best_offset, best_k = offset, k
    if best_k >= 0:
        status = 1 if best_offset <= math.pi / n else 2
        return status, best_k, travel[best_k]
    best_room = -math.inf
    for k in range(n):
        offset = abs((candidates[k] - desired + math.pi) % two_pi - math.pi)
        room = travel[k] - 1e-3 * offset
        if room > best_room or best_k < 0:
            best_room, best_k = room, k
    return 3, best_k, travel[best_k]


@njit(cache=True, nogil=True)
def stamp_near(flat: np.ndarray, near: np.ndarray, reach: int) -> None:
    """Set ``near`` (2-D bool) within ``reach`` cells (a square) of each flat cell, in place.

    With ``near`` all false and every cell holding an echo stamped, ``near`` is
    ``scipy.ndimage.maximum_filter(hits, size=2 * reach + 1) > 0`` of the whole grid (for
    counts >= 0; the filter's ``reflect`` border adds no other cell).
    """
    cols = near.shape[1]
    for i in range(flat.size):
        stamp_near_cell(near, flat[i] // cols, flat[i] % cols, reach)


@njit(cache=True, nogil=True)
def stamp_near_cell(near: np.ndarray, r: int, c: int, reach: int) -> None:
    """Set ``near`` (2-D bool) within ``reach`` cells (a square) of cell ``(r, c)``."""
    rows, cols = near.shape
    for rr in range(max(0, r - reach), min(rows, r + reach + 1)):
        for cc in range(max(0, c - reach), min(cols, c + reach + 1)):
            near[rr, cc] = True


@njit(cache=True, nogil=True)
def near_in_box(hits: np.ndarray, out: np.ndarray, r0: int, c0: int, reach: int) -> None:
    """Redo the cells of ``out`` within ``reach`` of its border from the hits in the box only.

    ``out`` holds the whole grid's near mask cut to the box at ``(r0, c0)``; the filter run
    on the box alone sees no echo outside it, which only the border cells can tell.
    """
    h, w = out.shape
    for r in range(h):
        edge_row = r < reach or r >= h - reach
        for c in range(w):
            if not (edge_row or c < reach or c >= w - reach):
                continue
            found = False
            for rr in range(max(0, r - reach), min(h, r + reach + 1)):
                for cc in range(max(0, c - reach), min(w, c + reach + 1)):
                    if hits[r0 + rr, c0 + cc] > 0:
                        found = True
                        break
                if found:
                    break
            out[r, c] = found


@njit(cache=True, nogil=True)
def refresh_obstacle_costs(
    occupied: np.ndarray,
    previous: np.ndarray,
    squares: np.ndarray,
    blocked: np.ndarray,
    extra: np.ndarray,
    reach: int,
    tile: int,
    resolution: float,
    inflation: float,
    clearance: float,
    clearance_cost: float,
) -> int:
    """Bring :func:`near_distances`' results up to date where ``occupied`` changed, in place.

    ``previous`` is the mask the arrays were last computed for; ``squares`` holds each
    cell's squared distance (cells) to its nearest occupied cell up to ``reach``
    (``int64`` max beyond), ``blocked`` and ``extra`` the two arrays
    ``agents.planning.obstacle_costs`` derives from the distance. A cell's distance depends
    only on the occupied cells within ``reach`` of it, so only the tiles (``tile`` cells a
    side) within ``reach`` of a changed cell are recomputed, each from the occupied cells
    around it, with the arithmetic of the whole-grid functions: the same numbers bit for
    bit. ``previous`` becomes ``occupied``.

    Returns:
        The number of tiles recomputed.
    """
    rows, cols = occupied.shape
    n_tr = (rows + tile - 1) // tile
    n_tc = (cols + tile - 1) // tile
    dirty = np.zeros((n_tr, n_tc), dtype=np.bool_)
    any_dirty = False
    for r in range(rows):
        for c in range(cols):
            if occupied[r, c] != previous[r, c]:
                previous[r, c] = occupied[r, c]
                any_dirty = True
                for tr in range(max(0, r - reach) // tile, min(rows - 1, r + reach) // tile + 1):
                    for tc in range(
                        max(0, c - reach) // tile, min(cols - 1, c + reach) // tile + 1
                    ):
                        dirty[tr, tc] = True
    if not any_dirty:
        return 0
    limit = reach * reach
    far = np.iinfo(np.int64).max
    span = clearance - inflation
    n_done = 0
    for tr in range(n_tr):
        for tc in range(n_tc):
            if not dirty[tr, tc]:
                continue
            n_done += 1
            r0, r1 = tr * tile, min(rows, (tr + 1) * tile)
            c0, c1 = tc * tile, min(cols, (tc + 1) * tile)
            for r in range(r0, r1):
                for c in range(c0, c1):
                    squares[r, c] = far
            for r in range(max(0, r0 - reach), min(rows, r1 + reach)):
                for c in range(max(0, c0 - reach), min(cols, c1 + reach)):
                    if not occupied[r, c]:
                        continue
                    if r0 <= r < r1 and c0 <= c < c1:
                        squares[r, c] = 0
                    edge = (
                        (r > 0 and not occupied[r - 1, c])
                        or (r + 1 < rows and not occupied[r + 1, c])
                        or (c > 0 and not occupied[r, c - 1])
                        or (c + 1 < cols and not occupied[r, c + 1])
                    )
                    if not edge:
                        continue
                    for rr in range(max(r0, r - reach), min(r1, r + reach + 1)):
                        dr2 = (rr - r) * (rr - r)
                        for cc in range(max(c0, c - reach), min(c1, c + reach + 1)):
                            d2 = dr2 + (cc - c) * (cc - c)
                            if d2 <= limit and d2 < squares[rr, cc]:
                                squares[rr, cc] = d2
            for r in range(r0, r1):
                for c in range(c0, c1):
                    d2 = squares[r, c]
                    cells = math.sqrt(float(d2)) if d2 <= limit else math.inf
                    distance = cells * resolution
                    blocked[r, c] = distance < inflation
                    if extra.size > 0:
                        ramp = (clearance - distance) / span
                        ramp = min(max(ramp, 0.0), 1.0)
                        extra[r, c] = clearance_cost * ramp
    return n_done


@njit(cache=True, nogil=True)
def match_passes(
    predicted: np.ndarray,
    c: float,
    s: float,
    along: np.ndarray,
    across: np.ndarray,
    turn: np.ndarray,
    cos_heading: np.ndarray,
    sin_heading: np.ndarray,
    fine_along: np.ndarray,
    fine_across: np.ndarray,
    fine_turn: np.ndarray,
    fine_cos: np.ndarray,
    fine_sin: np.ndarray,
    heading_of: np.ndarray,
    zero: int,
    sigmas: np.ndarray,
    weight: float,
    field: np.ndarray,
    x0: float,
    y0: float,
    resolution: float,
    points: np.ndarray,
) -> tuple[np.ndarray, float, float]:
    """Both passes of ``ScanMatchingMapper.match`` (coarse, then fine around the best).

    :func:`match_pass` from ``predicted``, then from the best candidate if its total beats
    the prediction's own score (candidate ``zero``), the first of the largest total
    winning each pass as ``np.argmax`` picks it. The fine pass's heading cosines and sines
    come in for every heading the coarse pass can pick: row ``heading_of[k]`` of
    ``fine_cos`` and ``fine_sin`` is numpy's of coarse candidate ``k``'s heading plus
    ``fine_turn`` (row ``heading_of[zero]`` for the prediction itself).

    Returns:
        The best pose, its total and the prediction's score.
    """
    best = predicted.copy()
    row = heading_of[zero]
    candidates, scores, total = match_pass(
        best,
        predicted,
        c,
        s,
        along,
        across,
        turn,
        cos_heading,
        sin_heading,
        sigmas,
        weight,
        field,
        x0,
        y0,
        resolution,
        points,
    )
    base_score = scores[zero]
    best_total = base_score
    k = np.argmax(total)
    if total[k] > best_total:
        best = candidates[k].copy()
        best_total = total[k]
        row = heading_of[k]
    candidates, scores, total = match_pass(
        best,
        predicted,
        c,
        s,
        fine_along,
        fine_across,
        fine_turn,
        fine_cos[row],
        fine_sin[row],
        sigmas,
        weight,
        field,
        x0,
        y0,
        resolution,
        points,
    )
    k = np.argmax(total)
    if total[k] > best_total:
        best = candidates[k].copy()
        best_total = total[k]
    return best, best_total, base_score


@njit(cache=True, nogil=True)
def _heap_push(keys: np.ndarray, items: np.ndarray, size: int, key: float, item: int) -> int:
    """Push onto a binary min-heap of ``size`` entries (growing the arrays is the
    caller's: they hold ``9 n + 1`` entries); returns the new size."""
    i = size
    while i > 0:
        parent = (i - 1) // 2
        if key < keys[parent]:
            keys[i], items[i] = keys[parent], items[parent]
            i = parent
        else:
            break
    keys[i], items[i] = key, item
    return size + 1


@njit(cache=True, nogil=True)
def _heap_pop(keys: np.ndarray, items: np.ndarray, size: int) -> tuple[float, int, int]:
    """The least entry of the heap and the new size."""
    key, item = keys[0], items[0]
    size -= 1
    if size > 0:
        _sift_down(keys, items, size)
    return key, item, size


@njit(cache=True, nogil=True)
def repair_multi_source(
    values: np.ndarray,
    old_start: np.ndarray,
    start: np.ndarray,
    old_cost: np.ndarray,
    cost: np.ndarray,
    old_update: np.ndarray,
    update: np.ndarray,
    rows: int,
    cols: int,
) -> int:
    """Turn :func:`multi_source_dijkstra`'s result for old inputs into the new one, in place.

    ``values`` holds the search's result for the initial values ``old_start``, the costs
    ``old_cost`` and the mask ``old_update``; on return it holds the result for
    ``start``, ``cost`` and ``update``, the same array bit for bit, recomputing only the
    cells whose value depends on a changed cell. With positive costs the result is the
    unique fixed point ``v[c] = min_u (v[u] + cost[u])`` of the updated cells (sources
    keeping their start value), so any procedure that reaches it gives the same array:

    1. Invalidation, in increasing order of the old values: a cell whose start value or
       update flag changed is invalid; so is an updated cell that got its value from an
       invalid neighbour or one whose cost changed (``v[c] == v[u] + old_cost[u]``) and has
       no other valid neighbour giving exactly its value with the new costs.
    2. Every valid value is still the cost of a path; invalid cells restart (sources at
       their start value, updated cells from their valid neighbours, others ``inf``), and a
       Dijkstra search from them and from the cells whose cost changed lowers every value
       that a cheaper path now reaches.

    Returns:
        The number of cells invalidated.
    """
    n = rows * cols
    # Each cell is pushed at most once per neighbour in either phase, and once more.
    capacity = 17 * n + 1
    keys = np.empty(capacity, dtype=np.float64)
    items = np.empty(capacity, dtype=np.int64)
    invalid = np.zeros(n, dtype=np.bool_)
    checked = np.zeros(n, dtype=np.bool_)
    restart = np.empty(n, dtype=np.int64)  # the invalid cells, then those of changed cost
    n_invalid = 0
    costed = np.empty(n, dtype=np.int64)
    n_costed = 0
    size = 0
    # Cells whose own definition changed are invalid; they and the cells whose cost
    # changed may have given their old value to neighbours: those are suspects.
    for x in range(n):
        redefined = old_start[x] != start[x] or old_update[x] != update[x]
        recosted = old_cost[x] != cost[x]
        if redefined:
            invalid[x] = True
            restart[n_invalid] = x
            n_invalid += 1
        elif recosted:
            costed[n_costed] = x
            n_costed += 1
        if (redefined or recosted) and values[x] < math.inf:
            through = values[x] + old_cost[x]
            r, c = x // cols, x % cols
            for k in range(8):
                rr, cc = r + _DR[k], c + _DC[k]
                if 0 <= rr < rows and 0 <= cc < cols:
                    y = rr * cols + cc
                    if old_update[y] and values[y] == through:
                        size = _heap_push(keys, items, size, values[y], y)
    while size > 0:
        key, y, size = _heap_pop(keys, items, size)
        if checked[y]:
            continue
        checked[y] = True
        if not invalid[y]:
            r, c = y // cols, y % cols
            supported = False
            for k in range(8):
                rr, cc = r + _DR[k], c + _DC[k]
                if 0 <= rr < rows and 0 <= cc < cols:
                    z = rr * cols + cc
                    if not invalid[z] and values[z] < math.inf and values[z] + cost[z] == key:
                        supported = True
                        break
            if supported:
                continue
            invalid[y] = True
            restart[n_invalid] = y
            n_invalid += 1
        # An invalid cell: its dependents are suspects in turn.
        through = key + old_cost[y]
        r, c = y // cols, y % cols
        for k in range(8):
            rr, cc = r + _DR[k], c + _DC[k]
            if 0 <= rr < rows and 0 <= cc < cols:
                v = rr * cols + cc
                if old_update[v] and not checked[v] and values[v] == through:
                    size = _heap_push(keys, items, size, values[v], v)
    # Restart the invalid cells (first all of them, so none restarts from another).
    for i in range(n_invalid):
        values[restart[i]] = start[restart[i]]
    size = 0
    for i in range(n_invalid):
        x = restart[i]
        if update[x]:
            r, c = x // cols, x % cols
            best = math.inf
            for k in range(8):
                rr, cc = r + _DR[k], c + _DC[k]
                if 0 <= rr < rows and 0 <= cc < cols:
                    z = rr * cols + cc
                    if not invalid[z] and values[z] < math.inf:
                        through = values[z] + cost[z]
                        if through < best:
                            best = through
            values[x] = best
        if values[x] < math.inf:
            size = _heap_push(keys, items, size, values[x], x)
    for i in range(n_costed):
        x = costed[i]
        if not invalid[x] and values[x] < math.inf:
            size = _heap_push(keys, items, size, values[x], x)
    # Lower what the new paths reach.
    while size > 0:
        key, u, size = _heap_pop(keys, items, size)
        if key > values[u]:
            continue
        through = key + cost[u]
        r, c = u // cols, u % cols
        for k in range(8):
            rr, cc = r + _DR[k], c + _DC[k]
            if 0 <= rr < rows and 0 <= cc < cols:
                v = rr * cols + cc
                if update[v] and through < values[v]:
                    values[v] = through
                    size = _heap_push(keys, items, size, through, v)
    return n_invalid


@njit(cache=True, nogil=True)
def echo_cells(
    points: np.ndarray,
    x: float,
    y: float,
    c: float,
    s: float,
    x0: float,
    y0: float,
    inverse_resolution: float,
    rows: int,
    cols: int,
) -> np.ndarray:
    """Flat grid cells of robot-frame points seen from a pose, those inside the grid.

    The numbers of ``ScanMatchingMapper._add_hits``' numpy code and
    ``OccupancyGrid.flat_cells``: each point moved by the heading's cosine ``c`` and sine
    ``s`` as ``(x + c px) - s py``, ``(y + s px) + c py``, its cell the floor of
    ``(coordinate - origin) * inverse_resolution``, in the points' order.
    """
    out = np.empty(points.shape[0], dtype=np.int64)
    m = 0
    for i in range(points.shape[0]):
        px = (x + c * points[i, 0]) - s * points[i, 1]
        py = (y + s * points[i, 0]) + c * points[i, 1]
        col = math.floor((px - x0) * inverse_resolution)
        row = math.floor((py - y0) * inverse_resolution)
        if 0 <= col < cols and 0 <= row < rows:
            out[m] = int(row) * cols + int(col)
            m += 1
    return out[:m].copy()

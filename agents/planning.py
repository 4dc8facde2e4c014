"""Path planning on a belief grid: obstacle inflation, shortest paths and their extraction.

Shared by the frontier explorer (which plans from the robot to a frontier) and the
value-iteration explorer (which uses the inflation and clearance costs). Everything works on
the robot's own belief: cells it has not sensed as free are never planned through.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from agents.kernels import lattice_dijkstra, near_distances, refresh_obstacle_costs

__all__ = [
    "ObstacleCosts",
    "bounding_box",
    "distance_map",
    "extract_path",
    "far_from_walls_cost",
    "four_dilation",
    "in_line_of_sight",
    "lines_of_sight",
    "nearest_cell",
    "obstacle_costs",
    "small_patches",
]


def bounding_box(mask: np.ndarray, margin: int) -> tuple[slice, slice] | None:
    """Slices of the smallest box holding ``mask``, grown by ``margin`` cells (clipped)."""
    rows = np.flatnonzero(np.any(mask, axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(np.any(mask, axis=0))
    r0, r1 = max(0, rows[0] - margin), min(mask.shape[0], rows[-1] + margin + 1)
    c0, c1 = max(0, cols[0] - margin), min(mask.shape[1], cols[-1] + margin + 1)
    return slice(int(r0), int(r1)), slice(int(c0), int(c1))


def four_dilation(mask: np.ndarray) -> np.ndarray:
    """The cells of ``mask`` and their 4-neighbours: ``scipy.ndimage.binary_dilation``
    with the cross, outside the grid empty, in five slice operations."""
    out = np.array(mask, dtype=bool, copy=True)
    out[1:] |= mask[:-1]
    out[:-1] |= mask[1:]
    out[:, 1:] |= mask[:, :-1]
    out[:, :-1] |= mask[:, 1:]
    return out


def small_patches(mask: np.ndarray, min_cells: float) -> np.ndarray:
    """The cells of ``mask`` in 4-connected patches of fewer than ``min_cells`` cells."""
    labels, n = ndimage.label(mask)
    if n == 0:
        return np.zeros_like(mask)
    sizes = np.bincount(labels.reshape(-1), minlength=n + 1)
    small = sizes < min_cells
    small[0] = False
    return small[labels]


def obstacle_costs(
    occupied: np.ndarray,
    resolution: float,
    inflation: float,
    clearance: float = 0.0,
    clearance_cost: float = 0.0,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Cells blocked by inflated obstacles, and an extra step cost near them.

    Args:
        occupied: Obstacle cells.
        resolution: Cell side (m).
        inflation: Cells whose centre is closer than this to an obstacle cell are blocked.
        clearance: Cells closer than this cost extra, from 0 here rising linearly to
            ``clearance_cost`` at ``inflation``.
        clearance_cost: The extra cost at the inflation boundary.

    Returns:
        The blocked mask and the extra cost (``None`` when there is none).
    """
    if not np.any(occupied):
        return np.zeros_like(occupied, dtype=bool), None
    # Only distances below the inflation (or the clearance, when it costs) matter: a
    # bounded search gives those exactly and inf beyond, which blocks nothing and costs 0
    # as the whole-grid transform's larger distances did.
    limit = clearance if clearance > inflation and clearance_cost > 0 else inflation
    reach = int(math.ceil(limit / resolution)) + 1
    occupied = np.ascontiguousarray(occupied, dtype=bool)
    distance = near_distances(occupied, reach) * resolution
    blocked = distance < inflation
    extra = None
    if clearance > inflation and clearance_cost > 0:
        ramp = (clearance - distance) / (clearance - inflation)
        extra = clearance_cost * np.clip(ramp, 0.0, 1.0)
    return blocked, extra


def far_from_walls_cost(
    occupied: np.ndarray, resolution: float, reach: float, cost: float
) -> np.ndarray | None:
    """An extra step cost on cells farther than ``reach`` from every obstacle cell.

    Coastal navigation (Roy, Burgard, Fox and Thrun, ICRA 1999): a robot whose sensors
    reach a few centimetres localises only near walls, so paths that keep a wall in reach
    are worth a detour. ``reach`` is the distance within which the sensors still see a wall
    (m, between cell centres), ``cost`` the extra cost of a step beyond it. ``None`` where
    there is no obstacle (nothing to keep in reach).
    """
    if not np.any(occupied):
        return None
    # Only whether a cell is within ``reach`` matters: the bounded search gives those
    # distances exactly (as the whole-grid transform would) and inf beyond.
    cells = int(math.ceil(reach / resolution)) + 1
    distance = near_distances(np.ascontiguousarray(occupied, dtype=bool), cells) * resolution
    return np.where(distance > reach, cost, 0.0)


class ObstacleCosts:
    """:func:`obstacle_costs` of one grid's successive maps, updated where they changed.

    A planner asks for the costs of nearly the same obstacles again and again: between two
    plans a few scans change a few cells. This keeps the squared distances, the blocked
    mask and the extra cost over the whole grid, and recomputes them only in the tiles
    within the reach of the distances (the inflation, or the clearance when it costs) of
    a cell whose occupancy changed (:func:`agents.kernels.refresh_obstacle_costs`): the
    arrays :func:`obstacle_costs` gives, bit for bit (tested).

    Args:
        shape: The grid's ``(rows, cols)``.
        resolution: Cell side (m).
        inflation: As for :func:`obstacle_costs`.
        clearance: As for :func:`obstacle_costs`.
        clearance_cost: As for :func:`obstacle_costs`.
    """

    #: Side of the tiles recomputed (cells).
    TILE = 16

    def __init__(
        self,
        shape: tuple[int, int],
        resolution: float,
        inflation: float,
        clearance: float = 0.0,
        clearance_cost: float = 0.0,
    ) -> None:
        self.shape = (int(shape[0]), int(shape[1]))
        self.resolution = float(resolution)
        self.inflation = float(inflation)
        self.clearance = float(clearance)
        self.clearance_cost = float(clearance_cost)
        self.has_extra = clearance > inflation and clearance_cost > 0
        limit = clearance if self.has_extra else inflation
        self.reach = int(math.ceil(limit / resolution)) + 1
        self._occupied = np.zeros(self.shape, dtype=bool)
        self._squares = np.full(self.shape, np.iinfo(np.int64).max, dtype=np.int64)
        self._blocked = np.zeros(self.shape, dtype=bool)
        self._extra = np.zeros(self.shape if self.has_extra else (0, 0))
        #: Tiles recomputed by the last call.
        self.last_tiles = 0

    def __call__(
        self, occupied: np.ndarray, box: tuple[slice, slice] | None = None
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """``obstacle_costs(occupied, ...)`` for a map of ``box`` of the grid (or all of it).

        Args:
            occupied: Obstacle cells of the box (every obstacle of the grid lies in it).
            box: Where ``occupied`` lies in the grid (``None``: the whole grid).

        Returns:
            The blocked mask and the extra cost (``None`` when there is none), of the box.
        """
        box = box or (slice(0, self.shape[0]), slice(0, self.shape[1]))
        whole = np.zeros(self.shape, dtype=bool)
        whole[box] = occupied
        self.last_tiles = refresh_obstacle_costs(
            whole,
            self._occupied,
            self._squares,
            self._blocked,
            self._extra,
            self.reach,
            self.TILE,
            self.resolution,
            self.inflation,
            self.clearance,
            self.clearance_cost,
        )
        if not np.any(occupied):
            return np.zeros_like(occupied, dtype=bool), None
        extra = self._extra[box].copy() if self.has_extra else None
        return self._blocked[box].copy(), extra


def distance_map(
    traversable: np.ndarray,
    start: tuple[int, int],
    resolution: float,
    extra_cost: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Shortest 8-connected path lengths from ``start`` over traversable cells (Dijkstra).

    A step between neighbouring cells costs its length (``resolution``, or ``sqrt(2)`` times
    it diagonally) times ``1 + extra_cost`` of the cell stepped into. Compiled
    (:func:`agents.kernels.lattice_dijkstra`): the distances and predecessors
    ``scipy.sparse.csgraph.dijkstra`` 1.17 gives on that graph, equal paths included.

    Returns:
        Path cost per cell (m, inf where unreachable) and the predecessor of each cell on
        its shortest path (flat index, -9999 for none), both of the grid's shape.
    """
    rows, cols = traversable.shape
    n = rows * cols
    dist = np.full(n, np.inf)
    pred = np.full(n, -9999, dtype=np.int64)
    r, c = start
    if not (0 <= r < rows and 0 <= c < cols and traversable[r, c]):
        return dist.reshape(rows, cols), pred.reshape(rows, cols)
    extra = np.zeros(0) if extra_cost is None else np.asarray(extra_cost, dtype=np.float64)
    d, p = lattice_dijkstra(
        np.ascontiguousarray(traversable, dtype=bool).reshape(-1),
        np.ascontiguousarray(extra).reshape(-1),
        rows,
        cols,
        float(resolution),
        r * cols + c,
    )
    return d.reshape(rows, cols), p.reshape(rows, cols)


def extract_path(predecessors: np.ndarray, goal: tuple[int, int]) -> list[tuple[int, int]]:
    """The cells from the start to ``goal`` along the predecessors of :func:`distance_map`."""
    cols = predecessors.shape[1]
    flat = predecessors.reshape(-1)
    cell = goal[0] * cols + goal[1]
    path = [goal]
    for _ in range(flat.size):
        cell = int(flat[cell])
        if cell < 0:
            break
        path.append(divmod(cell, cols))
    path.reverse()
    return path


def nearest_cell(mask: np.ndarray, cell: tuple[int, int], max_cells: int) -> tuple[int, int] | None:
    """The cell of ``mask`` nearest to ``cell`` within ``max_cells`` (``cell`` itself if set)."""
    rows, cols = mask.shape
    row, col = cell
    r0, r1 = max(0, row - max_cells), min(rows, row + max_cells + 1)
    c0, c1 = max(0, col - max_cells), min(cols, col + max_cells + 1)
    if r0 >= r1 or c0 >= c1:
        return None
    window = mask[r0:r1, c0:c1]
    if not np.any(window):
        return None
    rr, cc = np.nonzero(window)
    d = (rr + r0 - row) ** 2 + (cc + c0 - col) ** 2
    k = int(np.argmin(d))
    if d[k] > max_cells**2:
        return None
    return int(rr[k] + r0), int(cc[k] + c0)


def lines_of_sight(
    blocking: np.ndarray,
    start: tuple[int, int],
    rows: np.ndarray,
    cols: np.ndarray,
    clearance: np.ndarray | None = None,
    min_clearance: float = 0.0,
) -> np.ndarray:
    """Whether the straight line from ``start`` to each cell crosses no ``blocking`` cell.

    The line is sampled once per cell along its longer axis (a digital differential
    analyser: the cells a Bresenham line visits); the start cell is not tested, the end cell
    is. With ``clearance`` (each cell's distance to the nearest obstacle), a cell closer to
    an obstacle than ``min_clearance`` blocks the line too: a line that keeps that far from
    every obstacle is one a body of that radius can follow.

    Args:
        blocking: Mask of cells that block the line.
        start: ``(row, col)`` the lines start from.
        rows: Row of each end cell.
        cols: Column of each end cell (same shape as ``rows``).
        clearance: Optional distance of each cell to the nearest obstacle.
        min_clearance: Cells with less ``clearance`` than this block the line.

    Returns:
        A bool array of the ends' shape.
    """
    rows = np.asarray(rows, dtype=np.int64)
    cols = np.asarray(cols, dtype=np.int64)
    shape = rows.shape
    dr = (rows - start[0]).reshape(-1)
    dc = (cols - start[1]).reshape(-1)
    n = np.maximum(np.abs(dr), np.abs(dc))
    if n.size == 0:
        return np.ones(shape, dtype=bool)
    steps = np.arange(1, int(n.max()) + 1)
    fraction = steps[None, :] / np.maximum(n, 1)[:, None]
    valid = steps[None, :] <= n[:, None]
    r = np.rint(start[0] + dr[:, None] * fraction).astype(np.int64)
    c = np.rint(start[1] + dc[:, None] * fraction).astype(np.int64)
    inside = valid & (r >= 0) & (r < blocking.shape[0]) & (c >= 0) & (c < blocking.shape[1])
    hit = np.zeros(r.shape, dtype=bool)
    hit[inside] = blocking[r[inside], c[inside]]
    if clearance is not None and min_clearance > 0:
        hit[inside] |= clearance[r[inside], c[inside]] < min_clearance
    return ~np.any(hit, axis=1).reshape(shape)


def in_line_of_sight(blocking: np.ndarray, start: tuple[int, int], end: tuple[int, int]) -> bool:
    """Whether the straight line from ``start`` to ``end`` crosses no ``blocking`` cell."""
    return bool(lines_of_sight(blocking, start, np.array([end[0]]), np.array([end[1]]))[0])

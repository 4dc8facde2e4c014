"""The cost matrix of the paper's section 4.5 and two solvers that give the same converged V.

The paper initialises V to 0 on unexplored cells and infinity on explored ones, then updates
every explored cell until nothing changes::

    V[c] = occupied_value      if p(occ)[c + (i, j)] > 1 - delta for some i, j in {-1, 0, 1}
    V[c] = min(cap, min over the 8 neighbours n of (V[n] + p(occ)[n]) + eps)   otherwise

The paper's obstacle test is indexed over the neighbourhood, ``p(occ_{x+i,y+j}) > 1 - delta``:
a free cell beside an occupied one costs ``occupied_value`` too, an obstacle margin.
:attr:`CostRule.neighbourhood` sets how far that test reaches (in cells, Euclidean between
cell centres): ``sqrt(2)`` is the paper's 3 x 3 neighbourhood, 0 the cell alone. (The paper's
minimum also lists the cell itself among the "neighbours"; that term is never the minimum of
a converged V, since it exceeds V[c] by at least eps.) The paper takes
``occupied_value = cap = 1``. Unexplored cells stay at 0: they are the goals.

The converged V is a shortest-path cost to the nearest goal: entering cell ``n`` costs
``p(occ)[n] + eps``, an occupied cell is a goal of cost ``occupied_value``, and the result
is capped. So it can be solved in two ways that agree cell by cell:

* :func:`sweep_values`: the paper's synchronous value iteration, vectorised with numpy,
  sweeping the whole grid until no value changes (hundreds of sweeps in a maze);
* :func:`dijkstra_values`: one multi-source Dijkstra search on the same graph, compiled
  (:func:`agents.kernels.multi_source_dijkstra`, about a millisecond; it gives the array
  ``scipy.sparse.csgraph.dijkstra(..., min_only=True)`` gives, bit for bit).

Both accept a ``blocked`` mask of cells that can neither be entered nor be goals (V = inf);
the paper has none, our default explorer blocks obstacles inflated by the robot's radius.
``cap=None`` removes the cap, and ``occupied_value=inf`` turns occupied cells into walls
rather than goals of cost 1.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from agents.kernels import multi_source_dijkstra, repair_multi_source

__all__ = [
    "SOLVERS",
    "CostRule",
    "RepairedValues",
    "dijkstra_values",
    "grid_graph",
    "initial_values",
    "neighbourhood_occupied",
    "solve",
    "sweep_values",
]

# The 8 neighbour offsets (drow, dcol).
_NEIGHBOURS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))


@dataclass(frozen=True)
class CostRule:
    """The parameters of the update rule.

    Attributes:
        delta: Cells with ``p(occ) > 1 - delta`` are occupied.
        eps: Cost added per step, punishing path length.
        cap: Upper bound of V (the paper: 1); ``None`` for no cap.
        occupied_value: V of an occupied cell (the paper: 1); ``inf`` makes it a wall.
        neighbourhood: Reach of the obstacle test in cells: an explored cell with an
            occupied cell whose centre is at most this far from its own counts as occupied.
            ``sqrt(2)`` is the paper's 3 x 3 neighbourhood (i, j in {-1, 0, 1}); 0 tests the
            cell alone.
    """

    delta: float = 0.2
    eps: float = 0.01
    cap: float | None = 1.0
    occupied_value: float = 1.0
    neighbourhood: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 < self.delta < 1.0:
            raise ValueError(f"delta must be in (0, 1), got {self.delta}")
        if not (math.isfinite(self.eps) and self.eps > 0.0):
            raise ValueError(f"eps must be a finite number > 0, got {self.eps}")
        if self.cap is not None and not self.cap > 0.0:
            raise ValueError(f"cap must be > 0 or None, got {self.cap}")
        if not self.occupied_value >= 0.0:
            raise ValueError(f"occupied_value must be >= 0 or inf, got {self.occupied_value}")
        if not (math.isfinite(self.neighbourhood) and self.neighbourhood >= 0.0):
            raise ValueError(
                f"neighbourhood must be a finite number >= 0, got {self.neighbourhood}"
            )


def neighbourhood_occupied(occupied: np.ndarray, radius: float) -> np.ndarray:
    """Cells with an ``occupied`` cell at most ``radius`` cells away (centre to centre).

    Args:
        occupied: Mask of occupied cells.
        radius: Reach in cells; 0 returns ``occupied`` itself, ``sqrt(2)`` the 3 x 3
            neighbourhood of every occupied cell.
    """
    occupied = np.asarray(occupied, dtype=bool)
    if radius <= 0.0 or not np.any(occupied):
        return occupied.copy()
    reach = int(math.floor(radius + 1e-9))
    rr, cc = np.mgrid[-reach : reach + 1, -reach : reach + 1]
    disc = rr**2 + cc**2 <= radius**2 + 1e-9
    return ndimage.binary_dilation(occupied, structure=disc)


def _masks(
    p: np.ndarray, explored: np.ndarray, rule: CostRule, blocked: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Goal (unexplored), occupied and updated (explored free) masks, blocked cells removed."""
    p = np.asarray(p)
    explored = np.asarray(explored, dtype=bool)
    if p.shape != explored.shape or p.ndim != 2:
        raise ValueError(f"p {p.shape} and explored {explored.shape} must be the same 2-D shape")
    # The test reads p(occ) of explored cells only: an unexplored cell has the prior.
    occupied = explored & neighbourhood_occupied(
        explored & (p > 1.0 - rule.delta), rule.neighbourhood
    )
    unexplored = ~explored
    free = explored & ~occupied
    if blocked is not None:
        if blocked.shape != p.shape:
            raise ValueError(f"blocked {blocked.shape} must have the grid's shape {p.shape}")
        keep = ~np.asarray(blocked, dtype=bool)
        unexplored &= keep
        occupied &= keep
        free &= keep
    if not math.isfinite(rule.occupied_value):
        occupied = np.zeros_like(occupied)
    return unexplored, occupied, free


def _step_cost(p: np.ndarray, rule: CostRule, extra_cost: np.ndarray | None) -> np.ndarray:
    """The cost of stepping into each cell: ``p(occ) + eps`` (+ ``extra_cost``)."""
    cost = np.asarray(p, dtype=np.float64) + rule.eps
    if extra_cost is not None:
        if extra_cost.shape != cost.shape or not np.all(extra_cost >= 0):
            raise ValueError(f"extra_cost must be >= 0 with the grid's shape {cost.shape}")
        cost = cost + extra_cost
    return cost


def initial_values(
    p: np.ndarray, explored: np.ndarray, rule: CostRule, blocked: np.ndarray | None = None
) -> np.ndarray:
    """The paper's initial V: 0 unexplored, inf explored, ``occupied_value`` on occupied cells.

    Returns:
        float64 array of the grid's shape; blocked cells are inf.
    """
    unexplored, occupied, _ = _masks(p, explored, rule, blocked)
    values = np.full(np.shape(p), np.inf)
    values[unexplored] = 0.0
    values[occupied] = rule.occupied_value
    return values


def sweep_values(
    p: np.ndarray,
    explored: np.ndarray,
    rule: CostRule,
    blocked: np.ndarray | None = None,
    max_sweeps: int | None = None,
    values: np.ndarray | None = None,
    extra_cost: np.ndarray | None = None,
) -> tuple[np.ndarray, int]:
    """The paper's value iteration: synchronous sweeps of every explored cell to convergence.

    Args:
        p: Occupancy probability per cell.
        explored: Explored mask.
        rule: Update-rule parameters.
        blocked: Cells that are neither entered nor goals.
        max_sweeps: Stop after this many sweeps even if not converged (``None``: converge).
        values: Start from these values instead of :func:`initial_values` (goals and occupied
            cells are reset to their fixed values).
        extra_cost: Added to the cost of entering each cell (>= 0), e.g. for clearance.

    Returns:
        V (float64) and the number of sweeps made.
    """
    unexplored, occupied, free = _masks(p, explored, rule, blocked)
    v = initial_values(p, explored, rule, blocked) if values is None else values.astype(np.float64)
    v[unexplored] = 0.0
    v[occupied] = rule.occupied_value
    if blocked is not None:
        v[np.asarray(blocked, dtype=bool)] = np.inf
    rows, cols = v.shape
    step_cost = _step_cost(p, rule, extra_cost)
    cap = np.inf if rule.cap is None else rule.cap
    padded = np.full((rows + 2, cols + 2), np.inf)
    cost_padded = np.full((rows + 2, cols + 2), np.inf)
    cost_padded[1:-1, 1:-1] = step_cost
    best = np.empty_like(v)
    term = np.empty_like(v)
    sweeps = 0
    limit = max_sweeps if max_sweeps is not None else rows * cols + 1
    while sweeps < limit:
        padded[1:-1, 1:-1] = v
        best.fill(np.inf)
        for dr, dc in _NEIGHBOURS:
            window = (slice(1 + dr, rows + 1 + dr), slice(1 + dc, cols + 1 + dc))
            np.add(padded[window], cost_padded[window], out=term)
            np.minimum(best, term, out=best)
        np.minimum(best, cap, out=best)
        sweeps += 1
        new = np.where(free, best, v)
        if np.array_equal(new, v):
            break
        v = new
    return v, sweeps


@functools.lru_cache(maxsize=8)
def grid_graph(rows: int, cols: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The 8-neighbour lattice of a grid shape: tail, head of every directed step, row counts.

    Steps are listed row by row of the tail cell (so they are already in CSR order).
    """
    index = np.arange(rows * cols).reshape(rows, cols)
    heads = np.full((rows, cols, len(_NEIGHBOURS)), -1, dtype=np.int64)
    for k, (dr, dc) in enumerate(_NEIGHBOURS):
        r0, r1 = max(0, -dr), rows - max(0, dr)
        c0, c1 = max(0, -dc), cols - max(0, dc)
        heads[r0:r1, c0:c1, k] = index[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
    valid = heads >= 0
    tails = np.broadcast_to(index[:, :, None], heads.shape)[valid]
    return tails, heads[valid], valid.reshape(rows * cols, -1).sum(axis=1)


def dijkstra_values(
    p: np.ndarray,
    explored: np.ndarray,
    rule: CostRule,
    blocked: np.ndarray | None = None,
    extra_cost: np.ndarray | None = None,
) -> np.ndarray:
    """The converged V of :func:`sweep_values` in one multi-source Dijkstra solve.

    Graph: an edge from every usable cell ``n`` to each explored free 8-neighbour ``c`` of
    weight ``p[n] + eps`` (the cost of stepping from ``c`` into ``n``); sources are the
    unexplored cells (distance 0) and a virtual node joined to every occupied cell by
    ``occupied_value``. ``extra_cost`` is added to each cell's step cost, as in
    :func:`sweep_values`.

    Returns:
        V (float64), capped as the rule says.
    """
    unexplored, occupied, free = _masks(p, explored, rule, blocked)
    rows, cols = free.shape
    cost = _step_cost(p, rule, extra_cost).reshape(-1)
    # Goals start at 0, occupied cells at occupied_value (the virtual node's edge); the
    # search enters only free cells, stepping out of a cell costs that cell's step cost.
    values = np.full(rows * cols, np.inf)
    values[unexplored.reshape(-1)] = 0.0
    values[occupied.reshape(-1)] = rule.occupied_value
    multi_source_dijkstra(values, cost, free.reshape(-1), rows, cols)
    values = values.reshape(rows, cols)
    values[unexplored] = 0.0
    values[occupied] = rule.occupied_value
    if rule.cap is not None:
        values[free] = np.minimum(values[free], rule.cap)
    return values


class RepairedValues:
    """:func:`dijkstra_values` of successive maps of one grid, repaired where they changed.

    The first call solves the whole grid; each later one compares the search's inputs
    (start values, step costs, the cells it updates) with the last call's and repairs
    the last V where they changed (:func:`agents.kernels.repair_multi_source`): only the
    cells whose shortest path ran through a changed cell are recomputed. The result is
    :func:`dijkstra_values`' array bit for bit (the converged V is the unique fixed point
    of the update, tested).

    Attributes:
        last_invalidated: Cells the last repair recomputed from scratch (-1: a full solve).
    """

    def __init__(self) -> None:
        self._values: np.ndarray | None = None
        self._start = np.zeros(0)
        self._cost = np.zeros(0)
        self._update = np.zeros(0, dtype=bool)
        self.last_invalidated = -1

    def solve(
        self,
        p: np.ndarray,
        explored: np.ndarray,
        rule: CostRule,
        blocked: np.ndarray | None = None,
        extra_cost: np.ndarray | None = None,
    ) -> np.ndarray:
        """:func:`dijkstra_values` of these arguments (a new array)."""
        unexplored, occupied, free = _masks(p, explored, rule, blocked)
        rows, cols = free.shape
        cost = _step_cost(p, rule, extra_cost).reshape(-1)
        start = np.full(rows * cols, np.inf)
        start[unexplored.reshape(-1)] = 0.0
        start[occupied.reshape(-1)] = rule.occupied_value
        update = free.reshape(-1)
        if self._values is None or self._values.size != rows * cols:
            values = start.copy()
            multi_source_dijkstra(values, cost, update, rows, cols)
            self.last_invalidated = -1
        else:
            values = self._values
            self.last_invalidated = repair_multi_source(
                values, self._start, start, self._cost, cost, self._update, update, rows, cols
            )
        self._values, self._start, self._cost, self._update = values, start, cost, update
        out = values.reshape(rows, cols).copy()
        out[unexplored] = 0.0
        out[occupied] = rule.occupied_value
        if rule.cap is not None:
            out[free] = np.minimum(out[free], rule.cap)
        return out


SOLVERS = ("dijkstra", "sweep")


def solve(
    p: np.ndarray,
    explored: np.ndarray,
    rule: CostRule,
    blocked: np.ndarray | None = None,
    solver: str = "dijkstra",
    extra_cost: np.ndarray | None = None,
) -> np.ndarray:
    """The converged cost matrix V by the named solver (``"dijkstra"`` or ``"sweep"``)."""
    if solver == "dijkstra":
        return dijkstra_values(p, explored, rule, blocked, extra_cost)
    if solver == "sweep":
        return sweep_values(p, explored, rule, blocked, extra_cost=extra_cost)[0]
    raise ValueError(f"unknown solver {solver!r}; valid: {', '.join(SOLVERS)}")

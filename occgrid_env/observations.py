"""Map observations: the whole belief grid and egocentric crops, as uint8 images.

Each is channel-first uint8 in 0..255 (what SB3's CNN takes): channel 0 is the occupancy
probability (unexplored cells read 0.5, i.e. 127), channel 1 the explored mask. The whole map
has a third channel marking the estimated robot position. An egocentric crop is either at the
grid's resolution (``local_map``) or coarser (``ego_map``: each pixel shows the most occupied
cell under it, explored if any is), so one image can span the whole world around the robot.
``ego_map`` can have a third channel (``ego_map_frontier``): how far the nearest frontier is
along known free space from each pixel (:func:`frontier_distance_bytes`), a map of where to go
read off the belief only, which a memoryless policy cannot work out from the two images in a
maze whose unexplored part lies around several corners.
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from occgrid_env import kernels
from occgrid_env.config import EnvConfig
from occgrid_env.mapping import ChangeLog, OccupancyGrid, decay_toward

__all__ = [
    "FRONTIER_METRES_PER_LEVEL",
    "FRONTIER_ROBOT_LEVEL",
    "BlockMaxView",
    "GlobalMapObservation",
    "LocalMapObservation",
    "frontier_distance_bytes",
    "map_observers",
]

#: Above this many decays since the last update a whole new max-pool is cheaper (and equal).
_MAX_PENDING_DECAYS = 8

#: Path length to the nearest frontier per level of the ``ego_map_frontier`` channel (m).
FRONTIER_METRES_PER_LEVEL = 0.02
#: The level of a cell as far from a frontier as the robot: nearer cells read less.
FRONTIER_ROBOT_LEVEL = 128


def frontier_distance_bytes(
    log_odds: np.ndarray,
    explored: np.ndarray,
    pitch: float,
    origin: tuple[float, float],
    position: tuple[float, float],
) -> np.ndarray:
    """How much nearer to a frontier each cell of a grid is than the robot, as uint8.

    A frontier is an unexplored cell beside an explored free one (log-odds <= 0); paths step
    between 4-neighbouring explored free cells, ``pitch`` metres a step
    (:func:`~occgrid_env.kernels.frontier_distances`). Each cell reads
    ``FRONTIER_ROBOT_LEVEL + (d_cell - d_robot) / FRONTIER_METRES_PER_LEVEL`` rounded down
    and clipped to 0..254 (``d_robot``: the path length from the robot's cell, or the least
    of its 8 neighbours' where the robot's own cell is not free, else 0), so the robot's
    cell reads 128, cells up to 2.5 m nearer a frontier down to 0 and the descent to the
    nearest frontier is steep wherever the robot is. 255 marks cells with no frontier in
    reach: walls, unexplored cells off the frontier, free space walled off from every
    frontier, everything once nothing is left to explore. It is computed from the belief
    only: no ground truth.

    Args:
        log_odds: The (pooled) belief's log-odds, float32 (rows, cols).
        explored: Its explored mask, bool, same shape.
        pitch: The side of a cell of these arrays (m).
        origin: World (x, y) of the grid's lower left corner (m).
        position: The robot's (x, y) (m).
    """
    steps = np.empty(log_odds.shape, dtype=np.int32)
    kernels.frontier_distances(log_odds, explored, steps)
    row = math.floor((position[1] - origin[1]) / pitch)
    col = math.floor((position[0] - origin[0]) / pitch)
    rows, cols = log_odds.shape[0], log_odds.shape[1]
    if 0 <= row < rows and 0 <= col < cols and steps[row, col] >= 0:
        reference = float(steps[row, col])
    else:
        around = steps[max(row - 1, 0) : max(row + 2, 0), max(col - 1, 0) : max(col + 2, 0)]
        reachable = around[around >= 0]
        reference = float(reachable.min()) if reachable.size else 0.0
    levels = np.floor(
        FRONTIER_ROBOT_LEVEL + (steps - reference) * (pitch / FRONTIER_METRES_PER_LEVEL)
    )
    out = np.clip(levels, 0, 254).astype(np.uint8)
    out[steps < 0] = 255
    return out


class BlockMaxView:
    """A grid max-pooled in ``k`` x ``k`` blocks, updated over the cells that changed.

    Each pooled cell is the highest log-odds of the block (at least the prior: blocks past
    the grid's edge are padded with it) and explored if any cell of the block is, exactly
    :func:`~occgrid_env.kernels.block_max` of the whole grid. Instead of pooling every cell
    each time, :meth:`update` recomputes only the blocks holding cells the grid's
    :class:`~occgrid_env.mapping.ChangeLog` lists (a scan touches a few dozen of them).
    With a decay factor gamma < 1 every cell changes every step, but by one monotone map
    that leaves the prior fixed, so the decayed maximum is the maximum of the decayed cells
    bit for bit: the pooled grid is decayed with the same float32 operations, once per
    grid decay, before the changed blocks are recomputed.

    Args:
        grid: The grid to view.
        k: Block side in cells (>= 1).
    """

    def __init__(self, grid: OccupancyGrid, k: int) -> None:
        self.grid = grid
        self.k = k
        shape = (-(-grid.shape[0] // k), -(-grid.shape[1] // k))
        self.log_odds = np.full(shape, grid.prior_log_odds, dtype=np.float32)
        self.explored = np.zeros(shape, dtype=bool)
        self._block_done = np.zeros(shape[0] * shape[1], dtype=bool)
        self._log: ChangeLog = grid.track_changes()

    def update(self) -> tuple[np.ndarray, np.ndarray]:
        """Bring the view up to date; returns the pooled log-odds and explored mask."""
        grid, log = self.grid, self._log
        if log.everything or log.decays > _MAX_PENDING_DECAYS:
            self.log_odds.fill(grid.prior_log_odds)
            self.explored.fill(False)
            kernels.block_max(grid.log_odds, grid.explored, self.k, self.log_odds, self.explored)
        else:
            for _ in range(log.decays):
                decay_toward(self.log_odds, grid.prior_log_odds, grid.config.gamma)
            kernels.block_max_update(
                grid.log_odds,
                grid.explored,
                self.k,
                grid._prior32,
                log.cells,
                log._touched,
                self._block_done,
                self.log_odds,
                self.explored,
            )
        log.clear()
        return self.log_odds, self.explored

    def close(self) -> None:
        """Stop following the grid."""
        self.grid.untrack(self._log)


class LocalMapObservation:
    """An egocentric crop of the belief grid: robot at the centre, heading up.

    Args:
        size: Side of the crop in pixels.
        cells_per_pixel: Pixel side in grid cells; above 1 the grid is max-pooled in blocks
            of that many cells first (walls thinner than a pixel stay visible).
        incremental: Keep the max-pooled grid up to date over the cells the grid reports
            changed (:class:`BlockMaxView`) instead of pooling it whole on every call; the
            image is the same bit for bit. Writes to ``grid.log_odds`` that bypass the
            grid's methods need ``grid.changed_everywhere()`` then.
        frontier: Add channel 2, :func:`frontier_distance_bytes` of the (pooled) grid,
            computed anew at each call; pixels off the grid read 255.
    """

    def __init__(
        self,
        size: int,
        cells_per_pixel: int = 1,
        incremental: bool = True,
        frontier: bool = False,
    ) -> None:
        if cells_per_pixel < 1:
            raise ValueError(f"cells_per_pixel must be an integer >= 1, got {cells_per_pixel}")
        self.size = size
        self.cells_per_pixel = cells_per_pixel
        self.incremental = incremental
        self.frontier = frontier
        self.channels = 3 if frontier else 2
        self._view: BlockMaxView | None = None
        # Pixel centres in pixels from the robot: rows ahead (at the top), columns left.
        self._offsets = size / 2 - np.arange(size) - 0.5

    def __getstate__(self) -> dict[str, object]:
        # The pooled view follows one live grid; a copy starts without one.
        state = self.__dict__.copy()
        state["_view"] = None
        return state

    def space(self) -> spaces.Box:
        """The observation space of the crop."""
        return spaces.Box(0, 255, (self.channels, self.size, self.size), dtype=np.uint8)

    def observe(self, grid: OccupancyGrid, pose: np.ndarray) -> np.ndarray:
        """The crop around ``pose`` (x, y, theta); image row 0 is ahead of the robot."""
        log_odds, explored, pitch = grid.log_odds, grid.explored, grid.resolution
        k = self.cells_per_pixel
        if k > 1 and self.incremental:
            if self._view is None or self._view.grid is not grid:
                if self._view is not None:
                    self._view.close()
                self._view = BlockMaxView(grid, k)
            log_odds, explored = self._view.update()
            pitch *= k
        elif k > 1:
            shape = (-(-grid.shape[0] // k), -(-grid.shape[1] // k))
            pooled = np.full(shape, grid.prior_log_odds, dtype=np.float32)
            pooled_explored = np.zeros(shape, dtype=bool)
            kernels.block_max(log_odds, explored, k, pooled, pooled_explored)
            log_odds, explored, pitch = pooled, pooled_explored, pitch * k
        n = self.size
        gathered = np.empty((n, n), dtype=np.float32)
        out = np.empty((self.channels, n, n), dtype=np.uint8)
        theta = float(pose[2])
        frame = (
            grid.origin[0],
            grid.origin[1],
            1.0 / pitch,
            float(pose[0]),
            float(pose[1]),
            math.cos(theta) * pitch,
            math.sin(theta) * pitch,
            self._offsets,
        )
        kernels.egocentric_gather(log_odds, explored, *frame, gathered, out[1])
        if self.frontier:
            distances = frontier_distance_bytes(
                log_odds, explored, pitch, grid.origin, (float(pose[0]), float(pose[1]))
            )
            kernels.egocentric_gather_bytes(distances, *frame, 255, out[2])
        # p = 1 / (1 + exp(-L)) through one vectorised tanh (outside the grid L = 0: 127).
        np.tanh(np.multiply(gathered, 0.5, out=gathered), out=gathered)
        kernels.occupancy_bytes(gathered, out[0])
        return out


class GlobalMapObservation:
    """The whole belief grid resampled to a square image, north up.

    Each pixel shows the most occupied cell under it (and explored if any cell under it is),
    so walls thinner than a pixel do not vanish when the grid is larger than the image.

    Args:
        size: Side of the image in pixels.
    """

    channels = 3

    def __init__(self, size: int) -> None:
        self.size = size
        self._lattice: tuple[tuple[object, ...], np.ndarray, np.ndarray] | None = None
        self._all_inside = True

    def space(self) -> spaces.Box:
        """The observation space of the map image."""
        return spaces.Box(0, 255, (self.channels, self.size, self.size), dtype=np.uint8)

    def _pixels(self, grid: OccupancyGrid) -> tuple[np.ndarray, np.ndarray]:
        """Flat grid cell of every pixel (fixed for a grid geometry, so computed once)."""
        key = (grid.shape, grid.origin, grid.resolution)
        if self._lattice is None or self._lattice[0] != key:
            xmin, ymin, xmax, ymax = grid.bounds
            side = max(xmax - xmin, ymax - ymin)
            pitch = side / self.size
            k = max(1, math.ceil(pitch / grid.resolution - 1e-9))  # samples per pixel side
            sub = (np.arange(k) + 0.5) * (pitch / k)
            starts = np.arange(self.size) * pitch - 0.5 * side
            along = (starts[:, None] + sub[None, :]).reshape(-1)  # (size * k,)
            x = 0.5 * (xmin + xmax) + along[None, :] + np.zeros((along.size, 1))
            y = 0.5 * (ymin + ymax) - along[:, None] + np.zeros((1, along.size))
            flat, inside = grid.flat_cells(x, y)  # image row 0 is north
            # (k * k, size, size): every sample under each pixel, window axis first so the
            # reduction is an elementwise max of k * k images (a short last axis is slow).
            n = self.size

            def windows(a: np.ndarray) -> np.ndarray:
                return np.ascontiguousarray(
                    a.reshape(n, k, n, k).transpose(1, 3, 0, 2).reshape(k * k, n, n)
                )

            inside = windows(inside)
            self._all_inside = bool(inside.all())
            self._lattice = (key, np.where(inside, windows(flat), 0), inside)
        return self._lattice[1], self._lattice[2]

    def observe(self, grid: OccupancyGrid, pose: np.ndarray) -> np.ndarray:
        """The map image with the robot at its estimated position (channel 2)."""
        flat, inside = self._pixels(grid)
        # Max of log-odds first (the map is monotonic in it): one tanh per pixel, not per sample.
        log_odds = grid.log_odds.reshape(-1)[flat]
        if not self._all_inside:
            log_odds = np.where(inside, log_odds, grid.prior_log_odds)
        occupancy = ((0.5 + 0.5 * np.tanh(0.5 * log_odds.max(axis=0))) * 255.0).astype(np.uint8)
        explored = grid.explored.reshape(-1)[flat]
        if not self._all_inside:
            explored &= inside
        explored = explored.any(axis=0).astype(np.uint8) * 255
        xmin, ymin, xmax, ymax = grid.bounds
        side = max(xmax - xmin, ymax - ymin)
        pitch = side / self.size
        robot = np.zeros_like(occupancy)
        col = int((float(pose[0]) - (0.5 * (xmin + xmax) - 0.5 * side)) / pitch)
        row = int(((0.5 * (ymin + ymax) + 0.5 * side) - float(pose[1])) / pitch)
        if 0 <= row < self.size and 0 <= col < self.size:
            robot[max(row - 1, 0) : row + 2, max(col - 1, 0) : col + 2] = 255
        return np.stack([occupancy, explored, robot])


def map_observers(config: EnvConfig) -> dict[str, LocalMapObservation | GlobalMapObservation]:
    """New observers of the map observation keys (``map``, ``local_map``, ``ego_map``).

    They are the env's own (sizes and pitch from ``config``); an explorer that keeps its own
    map draws the same images of it with a set of its own.
    """
    pitch = max(1, round(config.ego_map_pitch / config.grid.resolution))
    return {
        "map": GlobalMapObservation(config.map_obs_size),
        "local_map": LocalMapObservation(config.local_map_size),
        "ego_map": LocalMapObservation(
            config.ego_map_size, pitch, frontier=config.ego_map_frontier
        ),
    }

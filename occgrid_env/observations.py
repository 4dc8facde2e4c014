"""Map observations: the whole belief grid and an egocentric crop, as uint8 images.

Each is channel-first uint8 in 0..255 (what SB3's CNN takes): channel 0 is the occupancy
probability (unexplored cells read 0.5, i.e. 127), channel 1 the explored mask. The whole map
has a third channel marking the estimated robot position.
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from occgrid_env.mapping import OccupancyGrid

__all__ = ["GlobalMapObservation", "LocalMapObservation"]


def _gather(
    grid: OccupancyGrid, flat: np.ndarray, inside: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Occupancy (uint8) and explored (uint8) at flat cells; outside reads unexplored."""
    flat = np.where(inside, flat, 0)
    log_odds = grid.log_odds.reshape(-1)[flat]
    occupancy = np.where(inside, 0.5 + 0.5 * np.tanh(0.5 * log_odds), 0.5)
    explored = grid.explored.reshape(-1)[flat] & inside
    return (occupancy * 255.0).astype(np.uint8), explored.astype(np.uint8) * 255


class LocalMapObservation:
    """An egocentric crop of the belief grid: robot at the centre, heading up.

    Args:
        size: Side of the crop in cells of the grid's resolution.
    """

    channels = 2

    def __init__(self, size: int) -> None:
        self.size = size
        offsets = size / 2 - np.arange(size) - 0.5
        self._ahead = np.repeat(offsets[:, None], size, axis=1)  # rows: ahead at the top
        self._left = np.repeat(offsets[None, :], size, axis=0)  # columns: left on the left

    def space(self) -> spaces.Box:
        """The observation space of the crop."""
        return spaces.Box(0, 255, (self.channels, self.size, self.size), dtype=np.uint8)

    def observe(self, grid: OccupancyGrid, pose: np.ndarray) -> np.ndarray:
        """The crop around ``pose`` (x, y, theta); image row 0 is ahead of the robot."""
        res = grid.resolution
        c, s = math.cos(float(pose[2])) * res, math.sin(float(pose[2])) * res
        x = float(pose[0]) + c * self._ahead - s * self._left
        y = float(pose[1]) + s * self._ahead + c * self._left
        flat, inside = grid.flat_cells(x, y)
        occupancy, explored = _gather(grid, flat, inside)
        return np.stack([occupancy, explored])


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

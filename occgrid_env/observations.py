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


def _gather(grid: OccupancyGrid, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Occupancy (uint8) and explored (uint8) at world points; outside reads unexplored."""
    flat, inside = grid.flat_cells(x, y)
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

    def space(self) -> spaces.Box:
        """The observation space of the crop."""
        return spaces.Box(0, 255, (self.channels, self.size, self.size), dtype=np.uint8)

    def observe(self, grid: OccupancyGrid, pose: np.ndarray) -> np.ndarray:
        """The crop around ``pose`` (x, y, theta); image row 0 is ahead of the robot."""
        n, res = self.size, grid.resolution
        offsets = (n / 2 - np.arange(n) - 0.5) * res
        ahead = offsets[:, None]  # rows: ahead of the robot at the top
        left = offsets[None, :]  # columns: left of the robot on the left
        c, s = math.cos(float(pose[2])), math.sin(float(pose[2]))
        x = float(pose[0]) + c * ahead - s * left
        y = float(pose[1]) + s * ahead + c * left
        occupancy, explored = _gather(grid, x, y)
        return np.stack([occupancy, explored])


class GlobalMapObservation:
    """The whole belief grid resampled to a square image, north up.

    Args:
        size: Side of the image in pixels.
    """

    channels = 3

    def __init__(self, size: int) -> None:
        self.size = size

    def space(self) -> spaces.Box:
        """The observation space of the map image."""
        return spaces.Box(0, 255, (self.channels, self.size, self.size), dtype=np.uint8)

    def observe(self, grid: OccupancyGrid, pose: np.ndarray) -> np.ndarray:
        """The map image with the robot at its estimated position (channel 2)."""
        xmin, ymin, xmax, ymax = grid.bounds
        side = max(xmax - xmin, ymax - ymin)
        pitch = side / self.size
        cx, cy = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
        centres = (np.arange(self.size) + 0.5) * pitch - 0.5 * side
        x = cx + centres[None, :]
        y = cy - centres[:, None]  # image row 0 is north
        occupancy, explored = _gather(grid, x, y)
        robot = np.zeros_like(occupancy)
        col = int((float(pose[0]) - (cx - 0.5 * side)) / pitch)
        row = int(((cy + 0.5 * side) - float(pose[1])) / pitch)
        if 0 <= row < self.size and 0 <= col < self.size:
            robot[max(row - 1, 0) : row + 2, max(col - 1, 0) : col + 2] = 255
        return np.stack([occupancy, explored, robot])

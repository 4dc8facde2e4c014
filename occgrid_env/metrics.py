"""Ground-truth metrics: reachable free space, coverage, map accuracy, pose error.

These use the true world and exist for scoring only; no explorer ever sees them.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from occgrid_env.mapping import OccupancyGrid
from occgrid_env.worlds import World

__all__ = ["GroundTruth", "map_iou", "pose_error"]

OCCUPIED_THRESHOLD = 0.65
FREE_THRESHOLD = 0.35


class GroundTruth:
    """The true world resampled onto a grid's lattice, for scoring that grid.

    Args:
        world: The true world.
        grid: The lattice to score on (the belief grid's shape, resolution and origin).
        robot_radius: Radius used to decide which free space the robot can reach (m).
        start_xy: Where the robot starts; reachability is measured from here.

    Attributes:
        occupied: True obstacles on the grid lattice (outside the world counts as occupied).
        reachable: Free cells the robot's body can cover from the start (the denominator of
            coverage).
        visible_occupied: Obstacle cells bordering the reachable space (what a sensor can see).
    """

    def __init__(
        self,
        world: World,
        grid: OccupancyGrid,
        robot_radius: float,
        start_xy: tuple[float, float],
    ) -> None:
        rows, cols = grid.shape
        ys = grid.origin[1] + (np.arange(rows) + 0.5) * grid.resolution
        xs = grid.origin[0] + (np.arange(cols) + 0.5) * grid.resolution
        wr = np.floor((ys - world.origin[1]) / world.resolution).astype(np.intp)
        wc = np.floor((xs - world.origin[0]) / world.resolution).astype(np.intp)
        in_r = (wr >= 0) & (wr < world.shape[0])
        in_c = (wc >= 0) & (wc < world.shape[1])
        wr_c = np.clip(wr, 0, world.shape[0] - 1)
        wc_c = np.clip(wc, 0, world.shape[1] - 1)
        inside = in_r[:, None] & in_c[None, :]
        world_reachable = world.reachable_free(start_xy, robot_radius)
        self.occupied = np.where(inside, world.occupied[np.ix_(wr_c, wc_c)], True)
        self.reachable = inside & world_reachable[np.ix_(wr_c, wc_c)] & ~self.occupied
        near = ndimage.binary_dilation(self.reachable, structure=np.ones((3, 3), bool))
        self.visible_occupied = self.occupied & near
        self.n_reachable = int(np.count_nonzero(self.reachable))
        if self.n_reachable == 0:
            raise ValueError(f"world {world.name!r}: no free space is reachable from {start_xy}")

    def coverage(self, explored: np.ndarray) -> float:
        """Fraction of the reachable free space that is explored."""
        return float(np.count_nonzero(explored & self.reachable)) / self.n_reachable

    def count_reachable(self, flat_cells: np.ndarray) -> int:
        """How many of these (distinct) flat cell indices are reachable free space."""
        return int(np.count_nonzero(self.reachable.reshape(-1)[flat_cells]))


def map_iou(grid: OccupancyGrid, truth: GroundTruth) -> dict[str, float]:
    """Intersection over union of the belief's occupied and free cells against the truth.

    A belief cell is occupied when explored with p >= 0.65, free when explored with
    p <= 0.35. Occupied cells are scored against the obstacle cells bordering reachable
    space, free cells against the reachable free space.
    """
    p = grid.probabilities
    occupied = grid.explored & (p >= OCCUPIED_THRESHOLD)
    free = grid.explored & (p <= FREE_THRESHOLD)

    def iou(a: np.ndarray, b: np.ndarray) -> float:
        union = np.count_nonzero(a | b)
        return float(np.count_nonzero(a & b)) / union if union else 1.0

    return {"occupied": iou(occupied, truth.visible_occupied), "free": iou(free, truth.reachable)}


def pose_error(
    true_pose: tuple[float, float, float] | np.ndarray,
    estimate: tuple[float, float, float] | np.ndarray,
) -> tuple[float, float]:
    """Position error (m) and absolute heading error (rad) of an estimate."""
    dx = float(estimate[0]) - float(true_pose[0])
    dy = float(estimate[1]) - float(true_pose[1])
    dtheta = (float(estimate[2]) - float(true_pose[2]) + math.pi) % (2 * math.pi) - math.pi
    return math.hypot(dx, dy), abs(dtheta)

"""Ground-truth metrics: reachable free space, coverage, map accuracy, pose error.

These use the true world and exist for scoring only; no explorer ever sees them.

Map accuracy (:func:`map_accuracy`) scores a belief grid against the true obstacles with a
distance tolerance rather than cell by cell: a belief wall one cell off the true boundary is
a good map, and a belief wall is drawn several cells thick (the sensor model's tail behind
the echo and its sideways broadening) where the true boundary is one cell. Cell-by-cell
intersection over union (:func:`map_iou`) punishes both and reads 0.05-0.10 for maps that are
right to a centimetre, so it is kept for comparison only.

With moving obstacles (``world.movers``) the truth changes under the map: a box's echo is
right while the box is there and stale once it has left, and a door is a wall half the time.
A :class:`GroundTruth` built with the movers' swept areas (``excluded``: every cell a mover
ever covers, :attr:`occgrid_env.movers.MoverSet.swept`) therefore scores a belief-occupied
cell within the tolerance of a static obstacle *or of a swept cell* as on an obstacle (the
occupied precision and the 95th percentile distance use the distance to either), and a
belief-free cell in a swept area as rightly free (the cell is free whenever the mover is
elsewhere). The recall keeps to the static boundary: a mover's outline is not a wall the
map must hold. So a map is not marked down for what a mover left behind in it, nor given
credit for it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from occgrid_env.mapping import OccupancyGrid
from occgrid_env.robot import wrap_angle
from occgrid_env.worlds import World

__all__ = [
    "MAP_ACCURACY_KEYS",
    "GroundTruth",
    "MapAccuracy",
    "lattice_occupancy",
    "map_accuracy",
    "map_iou",
    "pose_error",
    "unsensed_patches",
]

OCCUPIED_THRESHOLD = 0.65
FREE_THRESHOLD = 0.35

#: Default distance tolerance of :func:`map_accuracy` (m): two cells of the default grid.
MAP_TOLERANCE = 0.02

#: The scores of a :class:`MapAccuracy`, in the order of a benchmark record.
MAP_ACCURACY_KEYS: tuple[str, ...] = (
    "occ_precision",
    "occ_recall",
    "occ_f1",
    "free_precision",
    "wall_p95_m",
)


def lattice_occupancy(world: World, grid: OccupancyGrid) -> tuple[np.ndarray, np.ndarray]:
    """The world's obstacles sampled at the centres of a grid's cells.

    Args:
        world: The true world.
        grid: The lattice (shape, resolution, origin) to sample on.

    Returns:
        ``(occupied, inside)``: bool arrays of the grid's shape; cells whose centre lies
        outside the world count as occupied (nothing outside it is free space).
    """
    occupied = _sample(world, grid, world.occupied, outside=True)
    inside = _sample(world, grid, np.ones(world.shape, dtype=bool), outside=False)
    return occupied, inside


class GroundTruth:
    """The true world resampled onto a grid's lattice, for scoring that grid.

    Args:
        world: The true world.
        grid: The lattice to score on (the belief grid's shape, resolution and origin).
        robot_radius: Radius used to decide which free space the robot can reach (m).
        start_xy: Where the robot starts; reachability is measured from here.
        excluded: Cells of the world's lattice whose true state changes (the swept areas
            of moving obstacles), or None: they are left out of the reachable space, and
            :func:`map_accuracy` counts belief walls on or near them, and belief-free cells
            on them, as right (see the module notes).

    Attributes:
        occupied: True obstacles on the grid lattice (outside the world counts as occupied).
        reachable: Free cells the robot's body can cover from the start (the denominator of
            coverage).
        visible_occupied: Obstacle cells bordering the reachable space (what a sensor can see).
        changing: Cells a moving obstacle covers at some time (``excluded`` on the grid
            lattice; all False without it).
    """

    def __init__(
        self,
        world: World,
        grid: OccupancyGrid,
        robot_radius: float,
        start_xy: tuple[float, float],
        excluded: np.ndarray | None = None,
    ) -> None:
        self.shape: tuple[int, int] = grid.shape
        self.resolution = float(grid.resolution)
        self.origin = (float(grid.origin[0]), float(grid.origin[1]))
        self.occupied, inside = lattice_occupancy(world, grid)
        reachable = world.reachable_free(start_xy, robot_radius)
        if excluded is not None:
            excluded = np.asarray(excluded, dtype=bool)
            if excluded.shape != world.shape:
                raise ValueError(
                    f"excluded must be a bool mask of the world's lattice {world.shape}, got "
                    f"{excluded.shape}"
                )
            reachable &= ~excluded
            self.changing = _sample(world, grid, excluded, outside=False)
        else:
            self.changing = np.zeros(grid.shape, dtype=bool)
        world_reachable = _sample(world, grid, reachable, outside=False)
        self.reachable = inside & world_reachable & ~self.occupied
        near = ndimage.binary_dilation(self.reachable, structure=np.ones((3, 3), bool))
        self.visible_occupied = self.occupied & near
        self.n_reachable = int(np.count_nonzero(self.reachable))
        if self.n_reachable == 0:
            raise ValueError(f"world {world.name!r}: no free space is reachable from {start_xy}")
        self._obstacle_distance: np.ndarray | None = None
        self._obstacle_or_changing_distance: np.ndarray | None = None

    @property
    def obstacle_distance(self) -> np.ndarray:
        """Distance (m) from each cell centre to the nearest true obstacle cell's centre."""
        if self._obstacle_distance is None:
            self._obstacle_distance = _distance_to(self.occupied, self.resolution)
        return self._obstacle_distance

    @property
    def obstacle_or_changing_distance(self) -> np.ndarray:
        """Distance (m) to the nearest true obstacle or :attr:`changing` cell's centre."""
        if not np.any(self.changing):
            return self.obstacle_distance
        if self._obstacle_or_changing_distance is None:
            self._obstacle_or_changing_distance = _distance_to(
                self.occupied | self.changing, self.resolution
            )
        return self._obstacle_or_changing_distance

    def coverage(self, explored: np.ndarray) -> float:
        """Fraction of the reachable free space that is explored."""
        return float(np.count_nonzero(explored & self.reachable)) / self.n_reachable

    def count_reachable(self, flat_cells: np.ndarray) -> int:
        """How many of these (distinct) flat cell indices are reachable free space."""
        return int(np.count_nonzero(self.reachable.reshape(-1)[flat_cells]))


def map_iou(grid: OccupancyGrid, truth: GroundTruth) -> dict[str, float]:
    """Intersection over union of the belief's occupied and free cells against the truth.

    Kept for comparison; :func:`map_accuracy` is the score to read (see the module notes).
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


def _sample(world: World, grid: OccupancyGrid, mask: np.ndarray, outside: bool) -> np.ndarray:
    """A mask on the world's lattice sampled at the grid's cell centres (``outside`` beyond)."""
    rows, cols = grid.shape
    ys = grid.origin[1] + (np.arange(rows) + 0.5) * grid.resolution
    xs = grid.origin[0] + (np.arange(cols) + 0.5) * grid.resolution
    wr = np.floor((ys - world.origin[1]) / world.resolution).astype(np.intp)
    wc = np.floor((xs - world.origin[0]) / world.resolution).astype(np.intp)
    in_r = (wr >= 0) & (wr < world.shape[0])
    in_c = (wc >= 0) & (wc < world.shape[1])
    sampled = mask[np.ix_(np.clip(wr, 0, world.shape[0] - 1), np.clip(wc, 0, world.shape[1] - 1))]
    inside = in_r[:, None] & in_c[None, :]
    return np.asarray(np.where(inside, sampled, outside), dtype=bool)


def _distance_to(mask: np.ndarray, resolution: float) -> np.ndarray:
    """Euclidean distance (m) from every cell centre to the nearest ``True`` cell's centre."""
    if not mask.any():
        return np.full(mask.shape, math.inf)
    return np.asarray(ndimage.distance_transform_edt(~mask, sampling=resolution))


@dataclass(frozen=True)
class MapAccuracy:
    """How right a belief grid is, scored against the true obstacles within a tolerance.

    A belief cell is *occupied* when explored with p >= 0.65 and *free* when explored with
    p <= 0.35. Distances are between cell centres. A score is ``None`` where it is
    undefined (no belief-occupied cell for the precision and the 95th percentile, no sensed
    true boundary for the recall, no belief-free cell for the free precision).

    Attributes:
        occ_precision: Fraction of belief-occupied cells within ``tolerance_m`` of a true
            obstacle (or of a cell a moving obstacle covers at some time, when the truth
            knows the movers: see the module notes).
        occ_recall: Fraction of the sensed true boundary cells (obstacle cells bordering
            free space that the sonar covered) with a belief-occupied cell within
            ``tolerance_m``.
        occ_f1: Harmonic mean of the two.
        free_precision: Fraction of belief-free cells that are truly free (a cell outside the
            world is not; one a mover covers only at times is).
        wall_p95_m: 95th percentile of the distance from belief-occupied cells to the nearest
            true obstacle (m).
        n_occupied: Belief-occupied cells scored.
        n_boundary: Sensed true boundary cells scored.
        n_free: Belief-free cells scored.
        tolerance_m: The tolerance used (m).
    """

    occ_precision: float | None
    occ_recall: float | None
    occ_f1: float | None
    free_precision: float | None
    wall_p95_m: float | None
    n_occupied: int
    n_boundary: int
    n_free: int
    tolerance_m: float

    def record(self, prefix: str = "map_", decimals: int = 6) -> dict[str, float | None]:
        """The scores keyed ``prefix + name`` (:data:`MAP_ACCURACY_KEYS`), rounded."""
        out: dict[str, float | None] = {}
        for key in MAP_ACCURACY_KEYS:
            value = getattr(self, key)
            out[prefix + key] = None if value is None else round(float(value), decimals)
        return out


def map_accuracy(
    grid: OccupancyGrid,
    truth: GroundTruth | World,
    tolerance: float = MAP_TOLERANCE,
    sensed: np.ndarray | None = None,
) -> MapAccuracy:
    """Score a belief grid against the true world within a distance tolerance.

    Args:
        grid: The belief grid (any :class:`~occgrid_env.mapping.OccupancyGrid`: the env's,
            or a map an explorer built itself).
        truth: The truth on the grid's lattice (a :class:`GroundTruth`, e.g. the env's
            ``truth``), or a :class:`~occgrid_env.worlds.World`, sampled at the grid's cell
            centres. With a ``GroundTruth`` the true boundary is the obstacle cells bordering
            the free space reachable from the start; with a ``World``, every obstacle cell
            with a free 8-neighbour.
        tolerance: Distance (m) within which a belief wall counts as on a true one.
        sensed: Optional bool mask on the grid's lattice of the cells the sonar covered at
            the *true* pose (the env's ``true_pose_explored.explored``): the recall then
            counts only true boundary cells the sensor could have mapped. Without it, the
            whole true boundary counts.

    Returns:
        The scores.

    Raises:
        ValueError: If the tolerance is negative or not finite, or if the truth or
            ``sensed`` is on another lattice than the grid.
    """
    if not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance) and tolerance >= 0):
        raise ValueError(f"tolerance must be a finite distance >= 0 (m), got {tolerance!r}")
    res = float(grid.resolution)
    if isinstance(truth, GroundTruth):
        same = (
            truth.shape == grid.shape
            and math.isclose(truth.resolution, res, rel_tol=1e-9)
            and all(
                math.isclose(a, float(b), abs_tol=1e-9 * res)
                for a, b in zip(truth.origin, grid.origin, strict=True)
            )
        )
        if not same:
            raise ValueError(
                f"truth is on lattice shape={truth.shape} resolution={truth.resolution} "
                f"origin={truth.origin}, the grid on shape={grid.shape} resolution={res} "
                f"origin={tuple(grid.origin)}: score a grid against a GroundTruth built on "
                "its own lattice, or pass the World"
            )
        # Moving obstacles: a wall on or near a mover's swept area, or a free cell on it,
        # is right at some time (see the module notes); the recall keeps the static walls.
        boundary = truth.visible_occupied
        distance = truth.obstacle_or_changing_distance
        may_be_free = ~truth.occupied | truth.changing
    elif isinstance(truth, World):
        occupied, _ = lattice_occupancy(truth, grid)
        free_near = ndimage.binary_dilation(~occupied, structure=np.ones((3, 3), bool))
        boundary = occupied & free_near
        distance = _distance_to(occupied, res)
        may_be_free = ~occupied
    else:
        raise TypeError(f"truth must be a GroundTruth or a World, got {type(truth).__name__}")
    if sensed is not None:
        sensed = np.asarray(sensed)
        if sensed.shape != grid.shape or sensed.dtype != np.bool_:
            raise ValueError(
                f"sensed must be a bool mask of the grid's shape {grid.shape}, got "
                f"{sensed.dtype} {sensed.shape}"
            )
        boundary = boundary & sensed

    p = grid.probabilities
    belief_occupied = grid.explored & (p >= OCCUPIED_THRESHOLD)
    belief_free = grid.explored & (p <= FREE_THRESHOLD)
    # A hair of slack so that a distance of exactly k cells counts at a tolerance of k cells.
    limit = tolerance + 1e-9 * res

    occ_distance = distance[belief_occupied]
    n_occupied = int(occ_distance.size)
    precision = float(np.mean(occ_distance <= limit)) if n_occupied else None
    wall_p95 = float(np.percentile(occ_distance, 95)) if n_occupied else None

    n_boundary = int(np.count_nonzero(boundary))
    recall: float | None = None
    if n_boundary:
        to_belief = _distance_to(belief_occupied, res)
        recall = float(np.mean(to_belief[boundary] <= limit))
    f1: float | None = None
    if precision is not None and recall is not None:
        f1 = 2 * precision * recall / (precision + recall) if precision + recall > 0 else 0.0

    n_free = int(np.count_nonzero(belief_free))
    free_precision = float(np.count_nonzero(belief_free & may_be_free)) / n_free if n_free else None
    return MapAccuracy(
        occ_precision=precision,
        occ_recall=recall,
        occ_f1=f1,
        free_precision=free_precision,
        wall_p95_m=wall_p95,
        n_occupied=n_occupied,
        n_boundary=n_boundary,
        n_free=n_free,
        tolerance_m=float(tolerance),
    )


def unsensed_patches(reachable: np.ndarray, sensed: np.ndarray, resolution: float) -> np.ndarray:
    """Areas (m^2, largest first) of the patches of reachable free space never sensed.

    Coverage says how much is left; this says whether it is scattered specks (the corners of
    sonar cones that never fitted) or one place the explorer never went: the rest of a run
    that stopped at 98 % can be a single room-side strip. A patch is a set of 8-connected
    cells of ``reachable & ~sensed``.

    Args:
        reachable: The reachable free cells (bool).
        sensed: The cells the sonar covered from the true pose (bool, same shape).
        resolution: The cells' side (m).

    Raises:
        ValueError: If the masks' shapes differ or the resolution is not positive.
    """
    if reachable.shape != sensed.shape:
        raise ValueError(
            f"reachable and sensed masks must have one shape, got {reachable.shape} and "
            f"{sensed.shape}"
        )
    if not resolution > 0:
        raise ValueError(f"resolution must be > 0 m, got {resolution}")
    missed = np.asarray(reachable, dtype=bool) & ~np.asarray(sensed, dtype=bool)
    labels, n = ndimage.label(missed, structure=np.ones((3, 3), dtype=bool))
    if n == 0:
        return np.zeros(0)
    cells = np.bincount(labels.ravel(), minlength=n + 1)[1:]
    return np.sort(cells)[::-1] * resolution**2


def pose_error(
    true_pose: tuple[float, float, float] | np.ndarray,
    estimate: tuple[float, float, float] | np.ndarray,
) -> tuple[float, float]:
    """Position error (m) and absolute heading error (rad) of an estimate."""
    dx = float(estimate[0]) - float(true_pose[0])
    dy = float(estimate[1]) - float(true_pose[1])
    dtheta = wrap_angle(float(estimate[2]) - float(true_pose[2]))
    return math.hypot(dx, dy), abs(dtheta)

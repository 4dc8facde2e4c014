"""A frontier explorer in the manner of Yamauchi (1997) and ROS explore_lite.

Every ``replan_interval`` steps (and whenever its goal is gone) the explorer

1. runs Dijkstra from the robot's cell over the cells it has sensed and not found occupied
   (clearly free ones cheap, uncertain ones dear), with obstacles inflated by the robot's
   radius (:mod:`agents.planning`);
2. finds the frontier: unexplored cells with a reachable 4-neighbour, grouped
   8-connected; groups smaller than ``min_frontier_size`` are dropped;
3. scores each group by ``distance_weight * distance - size_weight * size`` (both in
   metres, explore_lite's ``potential_scale`` and ``gain_scale``, 3 and 1 as in its launch
   files) and heads for the best one's nearest reachable cell along the shortest path;
4. blacklists a goal after ``progress_timeout`` seconds without getting closer to it;
5. with no frontier in reach (``revisit_interval``): forgets blacklist entries older than
   that, and otherwise drives to look again at what stands between the reachable space and
   unexplored space big enough for the robot (:mod:`agents.revisit`: a door that was shut
   when the robot passed), else wanders.

The path is followed by aiming ``lookahead`` metres along it with the shared sonar
steering (:func:`agents.steering.drive`). Like the value-iteration explorer it plans by
default on its own scan-matched map (:mod:`agents.localization`); ``localize=False`` plans on
the env's belief grid.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from scipy import ndimage

from agents.calibration import check_calibration
from agents.localization import MappingExplorer, check_mapper_kind
from agents.planning import (
    bounding_box,
    distance_map,
    extract_path,
    four_dilation,
    nearest_cell,
    small_patches,
)
from agents.revisit import check_revisit_settings
from agents.steering import Wander, drive, wrap_angle

__all__ = ["FrontierConfig", "FrontierExplorer", "FrontierGroups", "frontier_config"]

_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True)
class FrontierGroups:
    """The frontier groups of one replan, indexed by label (label 0 is no group).

    Attributes:
        origin: Grid cell of the planning window's corner (row, col).
        width: The window's width in cells (cell indices below are flat within it).
        cost: ``distance_weight * distance - size_weight * size`` (inf: not a candidate).
        distance: Path length from the robot to the group's nearest reachable cell (m).
        size: The group's size (its cells times the resolution, m).
        cell: That nearest reachable cell, a flat index into the window.
        pred: Dijkstra's predecessors over the window (for the path).
    """

    origin: tuple[int, int]
    width: int
    cost: np.ndarray
    distance: np.ndarray
    size: np.ndarray
    cell: np.ndarray
    pred: np.ndarray

    @property
    def candidates(self) -> np.ndarray:
        """The labels one may head for, cheapest first (ties by label)."""
        labels = np.flatnonzero(np.isfinite(self.cost))
        return labels[np.argsort(self.cost[labels], kind="stable")]


@dataclass(frozen=True)
class FrontierConfig:
    """Settings of the frontier explorer (distances in m, times in s).

    Attributes:
        free_threshold: Explored cells with ``p(occ)`` below this are free.
        occupied_threshold: Explored cells with ``p(occ)`` above this are obstacles.
        uncertain_cost: Relative extra cost of a step into an explored cell between free
            and occupied (at the occupied threshold; 0 at the free one).
        inflation: Cells closer than this to an obstacle are not planned through.
        clearance: Cells closer than this to an obstacle cost extra (see
            :func:`agents.planning.obstacle_costs`).
        clearance_cost: Relative extra cost of a step at the inflation boundary.
        min_frontier_size: Frontier groups smaller than this (cells times resolution) are
            ignored while bigger ones are left (explore_lite: ``min_frontier_size``); when
            none is, the small ones are taken too rather than giving up.
        min_hole_area: Unexplored patches smaller than this (m^2) are not frontiers: the
            holes a sparse scan leaves inside explored space.
        distance_weight: Cost per metre of path to a frontier (``potential_scale``; the
            shipped launch files use 3, the code's default is 0.001).
        size_weight: Gain per metre of frontier size (``gain_scale``; 1 in both).
        replan_interval: Control steps between replans.
        progress_timeout: Seconds without getting 1 cm closer before a goal is blacklisted.
        blacklist_radius: Frontier cells this close to a blacklisted goal are ignored.
        goal_tolerance: A goal this close is reached (a replan follows).
        lookahead: How far along the path the explorer aims.
        speed: Forward speed when aligned, as a fraction of the maximum.
        turn_gain: Turn command per radian of heading error.
        free_travel_min: Free distance a direction needs before the robot takes it.
        walls_from_echoes: With ``localize``, occupied cells with no echo point within a
            cell are not obstacles (the sensor model's sideways spill, which narrows doors).
        when_done: With no frontier in reach, ``"wander"`` (random directions, replanning as
            the map changes) or ``"stop"`` (explore_lite's way).
        localize: Plan on the explorer's own scan-matched map instead of the env's grid.
        mapper_kind: With ``localize``, which own mapper: ``"correlative"`` (scan-to-map
            matching with odometry calibration, :mod:`agents.scan_matching`),
            ``"scan_matching"`` (the older, cheaper matcher of :mod:`agents.localization`)
            or ``"graph"`` (the correlative one with loop closure; experimental).
        odometry_calibration: With ``mapper_kind="correlative"`` (or the ``"graph"``
            mapper's correlative front end), ``"bench"``: the own mapper's filter starts
            from the robot's odometry factors measured on a calibration bench before the
            first run (:mod:`agents.calibration`; the paper's compensation of systematic
            errors), or ``"none"``: from 1, the scan matching alone calibrating them.
        revisit_interval: With no frontier in reach, look again at the obstacles in front of
            unexplored space, each once per round, a round starting at most every this many
            seconds, and forget blacklist entries this old (``None``: wander instead).
        view_distance: How close the robot comes to such a place to look at it (m, robot
            centre to cell); ``None``: its radius plus the sonar range.
    """

    free_threshold: float = 0.45
    occupied_threshold: float = 0.7
    uncertain_cost: float = 3.0
    inflation: float = 0.025
    clearance: float = 0.055
    clearance_cost: float = 2.0
    min_frontier_size: float = 0.1
    min_hole_area: float = 0.002
    distance_weight: float = 3.0
    size_weight: float = 1.0
    replan_interval: int = 10
    progress_timeout: float = 30.0
    blacklist_radius: float = 0.05
    goal_tolerance: float = 0.02
    lookahead: float = 0.08
    speed: float = 0.8
    turn_gain: float = 1.5
    free_travel_min: float = 0.03
    walls_from_echoes: bool = True
    when_done: str = "wander"
    localize: bool = True
    mapper_kind: str = "correlative"
    odometry_calibration: str = "bench"
    revisit_interval: float | None = 30.0
    view_distance: float | None = None

    def __post_init__(self) -> None:
        if not 0.0 < self.free_threshold <= 0.5 <= self.occupied_threshold < 1.0:
            raise ValueError(
                "need 0 < free_threshold <= 0.5 <= occupied_threshold < 1, got "
                f"{self.free_threshold}, {self.occupied_threshold}"
            )
        if self.replan_interval < 1:
            raise ValueError(f"replan_interval must be >= 1, got {self.replan_interval}")
        for name in ("inflation", "clearance", "clearance_cost", "min_frontier_size"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        for name in ("progress_timeout", "blacklist_radius", "goal_tolerance", "lookahead"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if not 0 < self.speed <= 1:
            raise ValueError(f"speed must be in (0, 1], got {self.speed}")
        if self.when_done not in ("wander", "stop"):
            raise ValueError(f"when_done must be 'wander' or 'stop', got {self.when_done!r}")
        check_revisit_settings(self.revisit_interval, self.view_distance)
        check_mapper_kind(self.mapper_kind)
        check_calibration(self.odometry_calibration)


def frontier_config(**overrides: Any) -> FrontierConfig:
    """A :class:`FrontierConfig` with these settings, checked.

    Raises:
        TypeError: for a setting it does not have (the message lists the valid ones).
        ValueError: for an impossible value.
    """
    fields = {f.name for f in dataclasses.fields(FrontierConfig)}
    unknown = sorted(set(overrides) - fields)
    if unknown:
        raise TypeError(f"unknown setting(s) {unknown}; valid: {', '.join(sorted(fields))}")
    return FrontierConfig(**overrides)


class FrontierExplorer(MappingExplorer):
    """Go to the best frontier by the shortest path on the belief grid.

    Args:
        env: The env to act in.
        **overrides: Fields of :class:`FrontierConfig` (unknown names raise ``TypeError``).

    Attributes:
        distances: Path cost from the robot to every cell at the last replan (m, inf where
            unreachable), or ``None``.
        frontiers: Labels of the frontier groups kept at the last replan (0: none).
        goal: The goal cell, or ``None``.
        path: World points of the path to the goal.
        target: The world point the explorer aims at.
        blacklist: Goals given up on, as world points.
    """

    name = "frontier"

    def __init__(self, env: gym.Env[Any, Any], **overrides: Any) -> None:
        super().__init__(env)
        self.config = frontier_config(**overrides)
        self.distances: np.ndarray | None = None
        self.frontiers: np.ndarray | None = None
        self.goal: tuple[int, int] | None = None
        self.path: list[tuple[float, float]] = []
        self.target: tuple[float, float] | None = None
        self.pose: np.ndarray | None = None
        self.blacklist: list[tuple[float, float]] = []
        self.revisiting = False
        self._blacklisted_at: list[int] = []
        self._revisits = None
        self._cells: list[tuple[int, int]] = []
        self._steps = 0
        self._since_plan = self.config.replan_interval  # plan at the first step
        self._best_distance = math.inf
        self._last_progress = 0
        self._wander = Wander(self.config.free_travel_min)
        self._path_xy = np.zeros((0, 2))
        self._path_xy_of: list[tuple[float, float]] | None = None
        self._nearest_of: tuple[Any, ...] | None = None

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode: forget the map, the goal and the blacklist."""
        super().reset(seed)
        self.reset_mapper(self.config.localize)
        self.distances = None
        self.frontiers = None
        self.goal = None
        self.path = []
        self.target = None
        self.pose = None
        self.blacklist = []
        self.revisiting = False
        self._blacklisted_at = []
        self._revisits = None
        self._cells = []
        self._steps = 0
        self._since_plan = self.config.replan_interval
        self._best_distance = math.inf
        self._last_progress = 0
        self._wander.reset()

    # ------------------------------------------------------------ planning

    def plan(self, pose: np.ndarray) -> tuple[int, int] | None:
        """Choose the best frontier from ``pose`` and the path to it; returns the goal cell."""
        groups = self.frontier_groups(pose)
        if groups is not None:
            self.head_for(groups, self.choose_group(groups))
        return self.goal

    def frontier_groups(self, pose: np.ndarray) -> FrontierGroups | None:
        """The frontier groups in reach of ``pose``, scored, for :meth:`choose_group`.

        Clears the goal and path first. Returns None when there is none to choose from: the
        goal is then whatever :meth:`_look_again` chose (a viewpoint, or ``None``).
        """
        cfg = self.config
        grid = self.belief
        res = grid.resolution
        self._since_plan = 0
        self.goal, self._cells, self.path = None, [], []
        self.distances = np.full(grid.shape, np.inf)
        self.frontiers = np.zeros(grid.shape, dtype=np.int32)
        box = bounding_box(grid.explored, margin=2)
        if box is None:
            return None
        p = grid.probabilities[box]
        explored = grid.explored[box]
        unknown = ~explored
        if cfg.min_hole_area > 0:
            # Small holes are not frontiers; being unsensed, they are not passable either.
            unknown &= ~small_patches(unknown, cfg.min_hole_area / res**2)
        occupied = explored & (p > cfg.occupied_threshold)
        if cfg.walls_from_echoes and self.mapper is not None:
            # Occupied cells far from every echo point are the broadened sensor model's
            # sideways spill: passable (at the clearance cost), not walls.
            occupied &= self.mapper.near_echoes(box)
        blocked, extra = self.obstacle_costs(
            occupied, box, cfg.inflation, cfg.clearance, cfg.clearance_cost
        )
        # Sensed cells that are not obstacles are passable; those not clearly free (a wall
        # smeared by a small pose error, a spill) cost extra, rising with p(occ).
        traversable = explored & ~occupied & ~blocked
        if cfg.uncertain_cost > 0:
            span = max(cfg.occupied_threshold - cfg.free_threshold, 1e-6)
            doubt = cfg.uncertain_cost * np.clip((p - cfg.free_threshold) / span, 0.0, 1.0)
            extra = doubt if extra is None else extra + doubt
        r0, c0 = box[0].start, box[1].start
        row, col = grid.world_to_cell(float(pose[0]), float(pose[1]))
        start = nearest_cell(traversable, (row - r0, col - c0), max_cells=int(0.05 / res) + 1)
        if start is None:
            return None
        dist, pred = distance_map(traversable, start, res, extra)
        self.distances[box] = dist
        reachable = np.isfinite(dist)

        # Frontier: unexplored cells with a reachable 4-neighbour, grouped 8-connected.
        frontier = unknown & four_dilation(reachable)
        for bx, by in self.blacklist:
            br, bc = grid.world_to_cell(bx, by)
            rr, cc = np.ogrid[r0 : r0 + frontier.shape[0], c0 : c0 + frontier.shape[1]]
            frontier &= (rr - br) ** 2 + (cc - bc) ** 2 > (cfg.blacklist_radius / res) ** 2
        labels, n = ndimage.label(frontier, structure=_EIGHT)
        if n == 0:
            return self._look_again(pose, box, explored, reachable, pred)
        sizes = np.bincount(labels.reshape(-1), minlength=n + 1).astype(np.float64)
        # Each group's nearest reachable cell: the reachable 4-neighbours of its cells.
        best_dist = np.full(n + 1, np.inf)
        best_cell = np.full(n + 1, -1, dtype=np.int64)
        flat_dist = dist.reshape(-1)
        h, w = frontier.shape
        # The frontier cells in row-major order (as a mask over the grid lists them).
        frontier_cells = np.flatnonzero(labels)
        cell_rows, cell_cols = np.divmod(frontier_cells, w)
        flat_labels = labels.reshape(-1)
        flat_reachable = reachable.reshape(-1)
        for dr, dc in ((0, 1), (0, -1), (1, 0), (-1, 0)):
            # Each frontier cell with its neighbour at (-dr, -dc), if that is reachable.
            inside = (
                (cell_rows >= dr) & (cell_rows - dr < h) & (cell_cols >= dc) & (cell_cols - dc < w)
            )
            src = frontier_cells[inside]
            cand = src - (dr * w + dc)
            ok = flat_reachable[cand]
            lab, cand = flat_labels[src[ok]], cand[ok]
            d = flat_dist[cand]
            order = np.argsort(d)[::-1]  # the smallest distance is written last and wins
            lab, cand, d = lab[order], cand[order], d[order]
            better = d < best_dist[lab]
            best_dist[lab[better]] = d[better]
            best_cell[lab[better]] = cand[better]
        reachable_groups = np.isfinite(best_dist)
        reachable_groups[0] = False
        keep = reachable_groups & (sizes * res >= cfg.min_frontier_size)
        if not np.any(keep):
            # Only small frontiers left: a door the map shows ajar can hide a whole room.
            keep = reachable_groups
        if not np.any(keep):
            return self._look_again(pose, box, explored, reachable, pred)
        cost = cfg.distance_weight * best_dist - cfg.size_weight * sizes * res
        cost[~keep] = np.inf
        self.frontiers[box] = np.where(keep[labels], labels, 0)
        return FrontierGroups(
            origin=(r0, c0),
            width=w,
            cost=cost,
            distance=best_dist,
            size=sizes * res,
            cell=best_cell,
            pred=pred,
        )

    def choose_group(self, groups: FrontierGroups) -> int:
        """The label of the group to head for: the cheapest (explore_lite's choice)."""
        return int(np.argmin(groups.cost))

    def head_for(self, groups: FrontierGroups, label: int) -> None:
        """Make group ``label``'s nearest reachable cell the goal, with the path to it."""
        r0, c0 = groups.origin
        goal_local = divmod(int(groups.cell[label]), groups.width)
        cells = extract_path(groups.pred, goal_local)
        self._cells = [(r + r0, c + c0) for r, c in cells]
        self.goal = self._cells[-1]
        self.path = [self.belief.cell_to_world(r, c) for r, c in self._cells]
        self.revisiting = False

    def _look_again(
        self,
        pose: np.ndarray,
        box: tuple[slice, slice],
        explored: np.ndarray,
        reachable: np.ndarray,
        pred: np.ndarray,
    ) -> FrontierGroups | None:
        """No frontier in reach: retry old blacklist entries, or go and look again.

        The goal is the nearest (by path) viewpoint of :class:`agents.revisit.Revisits`.
        Returns the groups found with the old blacklist entries forgotten, if any.
        """
        self.revisiting = False
        interval = self.config.revisit_interval
        if interval is None or self._revisits is None:
            return None
        old = self._steps - int(round(interval / self.control_dt))
        if any(step <= old for step in self._blacklisted_at):
            # A goal given up on long ago may be in reach now (a door has opened).
            keep = [i for i, step in enumerate(self._blacklisted_at) if step > old]
            self.blacklist = [self.blacklist[i] for i in keep]
            self._blacklisted_at = [self._blacklisted_at[i] for i in keep]
            return self.frontier_groups(pose)
        points = self._revisits.viewpoints(explored, reachable, self._steps, box)
        if points is None or self.distances is None:
            return None
        dist = self.distances[box]
        k = int(np.argmin(np.where(points, dist, np.inf)))
        w = points.shape[1]
        cells = extract_path(pred, divmod(k, w))
        r0, c0 = box[0].start, box[1].start
        self._cells = [(r + r0, c + c0) for r, c in cells]
        self.goal = self._cells[-1]
        self.path = [self.belief.cell_to_world(r, c) for r, c in self._cells]
        self.revisiting = True
        return None

    def _path_array(self) -> np.ndarray:
        """:attr:`path` as an ``(n, 2)`` array, converted once per new path list."""
        if self._path_xy_of is not self.path:
            self._path_xy = np.asarray(self.path)
            self._path_xy_of = self.path
        return self._path_xy

    def _aim(self, pose: np.ndarray) -> tuple[float, float] | None:
        """The point ``lookahead`` along the path past the path point nearest the robot."""
        if not self.path:
            return None
        xy = self._path_array()
        i, _, steps = self._nearest_on_path(pose)
        along = np.concatenate([[0.0], np.cumsum(steps)])
        j = i + int(np.searchsorted(along, self.config.lookahead))
        j = min(j, len(xy) - 1)
        return float(xy[j, 0]), float(xy[j, 1])

    # ----------------------------------------------------------------- act

    def act(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        """Wheel speeds along the path to the chosen frontier."""
        pose, reached = self._sense(observation)
        if self._plan_due(reached):
            previous = self.goal
            self.plan(pose)
            self._note_new_goal(previous)
        return self._drive(observation, pose)

    def _sense(self, observation: dict[str, np.ndarray]) -> tuple[np.ndarray, bool]:
        """The step's pose (mapping the scan) and whether the goal is reached."""
        cfg = self.config
        pose = self.localized_pose(observation, cfg.localize)
        self.pose = pose
        self._note_view(pose)
        reached = False
        if self.goal is not None:
            gx, gy = self.belief.cell_to_world(*self.goal)
            gap = math.hypot(gx - pose[0], gy - pose[1])
            reached = gap < cfg.goal_tolerance
            if self.revisiting and self._revisits is not None and gap < self.robot_radius:
                # Near enough: what the viewpoint was for counts as looked at (the sonar
                # steering may keep the robot a little off a viewpoint near a wall).
                self._revisits.note(*self.goal, self._steps)
                reached = True
        return pose, reached

    def _plan_due(self, reached: bool) -> bool:
        """Replan now: every ``replan_interval`` steps, and when the goal is reached."""
        due = self._since_plan >= self.config.replan_interval
        return due or (self.goal is not None and reached)

    def _note_new_goal(self, previous: tuple[int, int] | None) -> None:
        """After a replan: a goal that moved by more than the blacklist radius is a new goal."""
        if (
            self.goal is None
            or previous is None
            or (
                math.hypot(self.goal[0] - previous[0], self.goal[1] - previous[1])
                * self.belief.resolution
                > self.config.blacklist_radius
            )
        ):
            self._best_distance = math.inf
            self._last_progress = self._steps

    def _drive(self, observation: dict[str, np.ndarray], pose: np.ndarray) -> np.ndarray:
        """The wheel speeds towards the current target (or wandering without one)."""
        cfg = self.config
        self._steps += 1
        self._since_plan += 1
        self._check_progress(pose)
        self.target = self._aim(pose)
        sonar = observation["sonar"]
        theta = float(pose[2])
        if self.target is None:
            if cfg.when_done == "stop":
                return np.zeros(2, dtype=np.float32)
            # No frontier in reach: wander, a new random direction now and then or when the
            # way is shut, until a frontier turns up again.
            error = self._wander.heading_error(
                sonar, self.sonar_angles, self.robot_radius, self.max_range, theta, self.rng
            )
        else:
            self._wander.reset()
            bearing = math.atan2(self.target[1] - pose[1], self.target[0] - pose[0])
            error = wrap_angle(bearing - theta)
        return drive(
            sonar,
            self.sonar_angles,
            self.robot_radius,
            self.max_range,
            error,
            speed=cfg.speed,
            turn_gain=cfg.turn_gain,
            free_travel_min=cfg.free_travel_min,
        )

    def _check_progress(self, pose: np.ndarray) -> None:
        """Blacklist the goal after ``progress_timeout`` without getting closer."""
        if self.goal is None or self.distances is None:
            return
        grid = self.belief
        gx, gy = grid.cell_to_world(*self.goal)
        remaining = self._path_remaining(pose)
        if remaining < self._best_distance - 0.01:
            self._best_distance = remaining
            self._last_progress = self._steps
        elif (self._steps - self._last_progress) * self.control_dt > self.config.progress_timeout:
            if self.revisiting and self._revisits is not None:
                # A viewpoint out of reach: give up on what it was for until the next round.
                self._revisits.note(*self.goal, self._steps)
            else:
                self.blacklist.append((gx, gy))
                self._blacklisted_at.append(self._steps)
            self.goal = None
            self.path = []
            self._best_distance = math.inf
            self._last_progress = self._steps

    def _path_remaining(self, pose: np.ndarray) -> float:
        """Length of the path from its point nearest the robot to the goal."""
        if not self.path:
            return math.inf
        _, distance, steps = self._nearest_on_path(pose)
        rest = steps.sum() if steps.size else 0.0
        return float(rest + distance)

    def _nearest_on_path(self, pose: np.ndarray) -> tuple[int, float, np.ndarray]:
        """The path point nearest ``pose``: its index, its distance and the steps after it.

        Kept for the pose and path it was computed for: a step asks twice (for the progress
        check and the aim).
        """
        cached = self._nearest_of
        if cached is not None and cached[0] is pose and cached[1] is self.path:
            return cached[2]
        xy = self._path_array()
        d = np.hypot(xy[:, 0] - pose[0], xy[:, 1] - pose[1])
        i = int(np.argmin(d))
        steps = np.hypot(*np.diff(xy[i:], axis=0).T) if len(xy) - i > 1 else np.zeros(0)
        result = (i, d[i], steps)
        self._nearest_of = (pose, self.path, result)
        return result

"""The paper's explorer (section 4.5): a cost matrix V over the belief grid, solved by value
iteration, steers the robot to the nearest unexplored cells; the front sonars keep it off
obstacles.

Each step the explorer

1. every ``update_interval`` steps recomputes V over the whole belief grid to convergence
   (the paper's "occasional total updates"), by the faithful sweep or the exact Dijkstra
   solver (:mod:`agents.cost_map`), which give the same V;
2. picks a direction from V around its estimated pose: the paper's rule is the minimum of
   V inside a bounding box, traded off against turning away from the current heading; the
   default instead follows the descent of V (the shortest path to the nearest unexplored
   cell) for ``lookahead`` metres, preferring the way it already faces;
3. turns away from close front sonar echoes and converts the direction into wheel speeds
   (:func:`agents.steering.drive`).

Two presets (:data:`PRESETS`):

* ``"paper"``: section 4.5 as published, on the env's belief grid at the raw odometry pose
  (the paper corrects no odometry). What the paper states, and how it is implemented:

  - initialisation: V = 0 on unexplored cells ("where occupancy value has not been
    changed"), infinity on explored ones;
  - the update of every explored cell: 1 "if p(occ_{x+i,y+j}) > 1 - delta", otherwise
    ``min(1, min_{i,j} {V_{x+i,y+j} + p(occ_{x+i,y+j})} + eps)``. The obstacle test is
    indexed over the neighbourhood, so a free cell beside an occupied one costs 1: an
    obstacle margin. Solved to convergence (the exact Dijkstra solver gives the same V as
    the sweep, :mod:`agents.cost_map`);
  - "occasional total updates" (section 7) instead of a total update every step: one every
    ``update_interval`` = 10 control steps (1 s);
  - the direction: "a minimum search ... in the interior of a bounding box to avoid the
    discovery of a cell which has no linear connection with the actual robot position", a
    5 cm half-side box searched only along straight lines from the robot's cell; the
    "actual orientation of the robot is also taken into account": ``heading_weight`` per
    radian of turn added to V;
  - "front sonar sensors ... close objects force the robot to turn away": echoes within
    5 cm in the front half turn it away (``avoid_gain``), and the robot advances no faster
    than its free travel ahead allows (full speed from 5 cm, none at contact), so a close
    object makes it turn rather than push on (see *Speed and wheels* below for why).

  What the paper does not state and the method needs, with why:

  - *Cell size of the cost matrix.* The paper gives none. V stays on the occupancy grid's
    own cells (the paper: "for every occupancy grid cell the cost ... is given"); the
    neighbourhood of the obstacle test is sized to the robot instead of 3 x 3 cells: an
    explored cell with an occupied cell within the robot's radius (2.75 cm) costs 1. On our
    1 cm cells a 3 x 3 test is a 1 cm margin, so the box minimum sits on cells where the
    body grazes a wall; a coarser cost matrix would blur the 1 cm doorways and wall ends
    the belief resolves, and would need a rule for mixing cells the paper does not give.
  - *eps and the log-odds clamp.* eps = 5e-4, and the grid unclamped (the paper's eq. (1)
    has no clamp; ``configs/env/paper.yaml``, and :meth:`env_kwargs` for the benchmark).
    V's range: 0 on unexplored cells, 1 on the margin, and on other explored cells
    ``0.5 + eps`` (the step into an unexplored cell costs its prior p = 0.5) plus the p(occ)
    and eps of every cell along the way, capped at 1. A well-seen free cell costs about eps,
    so V reaches the cap only after about 1,000 such steps (10 m on 1 cm cells), beyond any
    built-in world's longest path; with the default clamp (p >= 0.018) it would be flat
    after about 27. The heading weight is eps per radian: a half turn weighs as much as
    three cells of path, so V, not the heading, decides.
  - *Line of sight* as "no linear connection" made concrete: the straight line from the
    robot's cell to a candidate may cross no occupied cell, nor pass closer to one than the
    margin (the robot's radius), or than the robot already is when it stands inside the
    margin: a line its body can follow. This is our answer to the pocket stall. With lines
    tested against occupied cells only, the box minimum often lay just past a wall end or a
    box corner, with the line to it grazing the margin: the robot turned towards it, the
    front sonars turned it away, the minimum pulled it back, and it rocked in place for
    good while V around it was not flat at all (maze, seed 1: with a slow-down near walls,
    41 % after 8 simulated min, the last minute spent within 1.4 cm; without one, 92 % after
    10 min, pushing against walls having bent the map by 40 cm). With the clearance
    condition the minimum lies along a line that clears the corner, and the same seed
    reaches 99 % in 5.4 min.
  - *Cells that can never be sensed* (obstacle interiors behind the sensor model's 2 cm
    tail, the space outside the outer wall): they stay unexplored, as the paper defines
    it, and so stay goals; they pull only where V can reach them, and their margin (which
    the obstacle test gives every sensed wall) and the line-of-sight condition keep the
    search from taking them through a wall.
  - *The cells under the robot* count as explored when V is updated (``footprint_free``):
    the robot stands on them, so they are free, but its sonars, which start at the body's
    surface, never see them. Left unexplored they are goals (V = 0) a centimetre away, and
    a robot that starts facing an obstacle, slowed to a stop by it, spins in place for good
    around a box minimum inside its own body (held-out ring map, seed 104: 9 % in 30 min).
  - *Recovery when nothing is in the box.* When the box holds no cell of V below 1 in line
    of sight (the robot stands where V is flat, e.g. on the margin), the search box is
    doubled until one does, up to the whole grid; with none anywhere (nothing reachable is
    left unexplored), the robot wanders (:class:`~agents.steering.Wander`).
  - *An extra total update* when the box search finds nothing before the next one is due
    (what it was heading for got explored in between), rather than waiting for it.
  - *Speed and wheels.* 80 % of the maximum speed, slower with the heading error and on the
    spot beyond 90 degrees (:func:`agents.steering.drive`); the paper gives no speed. Forward
    speed also falls linearly with the free travel ahead below ``slow_distance`` = 5 cm (the
    avoidance turn's own ``safe_distance``) to 0 at contact. The paper's "force the robot to
    turn away" is our reading of why: with the turn alone the planned direction and the
    turn-away can cancel while the wheels still drive forward, and a robot pushing against a
    wall spins its wheels, so the encoders (and the raw-odometry pose the map is drawn at)
    run on while the body stands still. Measured on the maze with the turn alone: seed 0
    stalled at 92 % from 5 to 8 simulated min, the estimate sliding 15 cm along a wall the
    robot stood pressed against (0.9 m of position error after 20 m of route) and the map
    smeared with it until it held no unexplored cell the robot could reach; seed 2 stalled
    at 96.5 % from 9 to 11 min (when stopped). With the slow-down seeds 0 and 2 reached 99 %
    in 9.4 and 8.3 min.

* ``"default"``: what works better. V uncapped, so it stays informative anywhere; occupied
  cells inflated by the robot's radius are walls, with a clearance cost near them; small
  unexplored holes (between beams, inside obstacles) are neither goals nor ways through; the
  path is followed with a free-direction search on the sonars; a spot the plan keeps pushing
  into while the sonars say it is shut is marked as blocked; with nothing reachable left it
  wanders. And it plans on its own map drawn at scan-matched poses
  (:mod:`agents.localization`): dead reckoning alone bends the env's belief grid within a
  minute or two (position error near 10 % of the route, as in the paper's Fig. 9).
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
from agents.cost_map import SOLVERS, CostRule, RepairedValues, solve
from agents.kernels import descend, first_in_sight
from agents.localization import MappingExplorer, check_mapper_kind
from agents.planning import bounding_box, far_from_walls_cost, nearest_cell, small_patches
from agents.revisit import check_revisit_settings
from agents.steering import Wander, drive, free_travel, wrap_angle

__all__ = ["PRESETS", "ValueIterationConfig", "ValueIterationExplorer", "preset_config"]

_NEIGHBOURS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))
_ANGLES = {(dr, dc): math.atan2(dr, dc) for dr, dc in _NEIGHBOURS}  # row is y, column is x
_NO_CLEARANCE = np.empty((0, 0))
_ANGLE_TABLE = np.array([_ANGLES[n] for n in _NEIGHBOURS])  # in agents.kernels' order


def _in_grid(
    part: np.ndarray | None, box: tuple[slice, slice], shape: tuple[int, ...]
) -> np.ndarray | None:
    """An array of the grid's ``shape``, zero but for ``part`` in ``box`` (None for None)."""
    if part is None:
        return None
    out = np.zeros(shape, dtype=part.dtype)
    out[box] = part
    return out


@dataclass(frozen=True)
class ValueIterationConfig:
    """Every setting of the value-iteration explorer (distances in m, angles in rad).

    Attributes:
        delta: Cells with ``p(occ) > 1 - delta`` are occupied.
        eps: Cost per step of a path (the paper's epsilon).
        cap: Upper bound of V (the paper: 1); ``None`` for none.
        occupied_value: V of occupied cells (the paper: 1); ``inf`` makes them walls.
        inflation: Cells closer than this to an occupied cell are blocked (0: none).
        clearance: Cells closer than this to an occupied cell cost extra, rising linearly
            from 0 here to ``clearance_cost`` at ``inflation`` (keeps paths off walls).
        clearance_cost: The extra step cost at the inflation boundary.
        coastal_cost: Extra step cost of cells farther than ``coastal_range`` from every
            occupied cell (0: none): paths keep a wall within the sonars' reach where they
            can, so the scan matching and the walls' heading keep the pose (coastal
            navigation, :func:`agents.planning.far_from_walls_cost`). Not the paper's.
        coastal_range: The distance within which a wall counts as in reach (m).
        min_goal_area: Unexplored patches smaller than this (m^2, 4-connected) are blocked,
            neither goals nor ways through: the holes a sparse scan leaves inside explored
            space, or the inside of an obstacle, are not worth a detour (0: none).
        neighbourhood: Reach of the rule's obstacle test (m): an explored cell with an
            occupied cell this close (centre to centre) costs ``occupied_value``, the paper's
            ``p(occ_{x+i,y+j}) > 1 - delta`` over a neighbourhood sized in metres rather than
            cells (0: the cell alone; ``None``: the robot's radius).
        line_of_sight: The bounding-box search takes only cells the straight line from the
            robot's cell reaches without crossing an occupied cell or passing closer to one
            than the neighbourhood (or than the robot stands, inside it): the paper's "linear
            connection with the actual robot position".
        grow_box: When the box holds no cell of V below ``cap`` in line of sight (V is flat
            there), search boxes of twice the size, and so on up to the whole grid, before
            falling back to wandering.
        solver: ``"dijkstra"`` (exact, fast) or ``"sweep"`` (the faithful value iteration).
        update_interval: Control steps between total updates of V.
        box_size: Half side of the bounding box searched around the robot.
        heading_weight: Cost (in units of V) per radian between heading and direction: in
            the bounding-box search (the paper's rule) and along the descent of V.
        lookahead: How far along the descent of V to aim; 0 aims at the bounding-box
            minimum, the paper's rule.
        speed: Forward speed when aligned, as a fraction of the maximum.
        turn_gain: Turn command per radian of heading error.
        safe_distance: Front echoes closer than this turn the robot away.
        stop_distance: Free travel ahead (body to echo) below which forward motion stops.
        slow_distance: Free travel ahead below which forward motion slows down (with
            ``stop_distance``, 0 for neither: the speed then depends on the heading only).
        avoid_gain: Weight of the sonar avoidance turn against the planned turn (0: none).
        free_travel_min: Free distance a direction needs before the robot takes it; the
            nearest free direction to the planned one is taken (0: the paper's avoidance
            turn only).
        stuck_steps: Steps blocked ahead while facing the target before the spot ahead is
            marked as an obstacle the plan must avoid (0: never).
        no_go_radius: Radius of that mark.
        walls_from_echoes: With ``localize``, occupied cells of the map with no echo point
            within a cell count as uncertain (p = 0.5), not as walls: the sideways spill of
            the broadened sensor model, which narrows doorways.
        footprint_free: Cells within the robot's radius of its estimated pose count as
            explored for V's update (the robot stands on them; its sonars never see them),
            so they are no goals.
        localize: Plan on the explorer's own map, drawn at scan-matched poses
            (:mod:`agents.localization`), instead of the env's belief grid drawn at the raw
            odometry (the paper's way).
        mapper_kind: With ``localize``, which own mapper: ``"correlative"`` (scan-to-map
            matching with odometry calibration, :mod:`agents.scan_matching`),
            ``"scan_matching"`` (the older, cheaper matcher of :mod:`agents.localization`)
            or ``"graph"`` (the correlative one with loop closure; experimental).
        odometry_calibration: With ``mapper_kind="correlative"`` (or the ``"graph"``
            mapper's correlative front end), ``"bench"``: the own mapper's filter starts
            from the robot's odometry factors measured on a calibration bench before the
            first run (:mod:`agents.calibration`; the paper's compensation of systematic
            errors), or ``"none"``: from 1, the scan matching alone calibrating them.
        revisit_interval: With nothing reachable left unexplored, drive to look again at
            what stands between the reachable space and unexplored space big enough for the
            robot (a door shut when the robot passed), each such place once per round, a
            round starting at most every this many seconds (:mod:`agents.revisit`);
            ``None``: wander instead.
        view_distance: How close the robot comes to such a place to look at it (m, robot
            centre to cell); ``None``: its radius plus the sonar range.
    """

    delta: float = 0.2
    eps: float = 0.01
    cap: float | None = 1.0
    occupied_value: float = 1.0
    inflation: float = 0.0
    clearance: float = 0.0
    clearance_cost: float = 0.0
    coastal_cost: float = 0.0
    coastal_range: float = 0.15
    min_goal_area: float = 0.0
    neighbourhood: float | None = 0.0
    line_of_sight: bool = False
    grow_box: bool = False
    solver: str = "dijkstra"
    update_interval: int = 10
    box_size: float = 0.05
    heading_weight: float = 0.05
    lookahead: float = 0.0
    speed: float = 0.8
    turn_gain: float = 1.5
    safe_distance: float = 0.05
    stop_distance: float = 0.01
    slow_distance: float = 0.04
    avoid_gain: float = 1.5
    free_travel_min: float = 0.0
    stuck_steps: int = 0
    no_go_radius: float = 0.03
    walls_from_echoes: bool = False
    footprint_free: bool = False
    localize: bool = False
    mapper_kind: str = "correlative"
    odometry_calibration: str = "bench"
    revisit_interval: float | None = None
    view_distance: float | None = None

    def __post_init__(self) -> None:
        CostRule(self.delta, self.eps, self.cap, self.occupied_value)  # validates those four
        if self.solver not in SOLVERS:
            raise ValueError(f"solver must be one of {SOLVERS}, got {self.solver!r}")
        if self.update_interval < 1:
            raise ValueError(f"update_interval must be >= 1, got {self.update_interval}")
        non_negative = (
            "inflation",
            "clearance",
            "clearance_cost",
            "coastal_cost",
            "coastal_range",
            "min_goal_area",
            "box_size",
        )
        for name in (*non_negative, "heading_weight", "lookahead", "stop_distance"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.neighbourhood is not None and not self.neighbourhood >= 0:
            raise ValueError(f"neighbourhood must be >= 0 or None, got {self.neighbourhood}")
        if not 0 < self.speed <= 1:
            raise ValueError(f"speed must be in (0, 1], got {self.speed}")
        if not (self.slow_distance > self.stop_distance or self.slow_distance == 0):
            raise ValueError(
                f"slow_distance ({self.slow_distance}) must exceed stop_distance "
                f"({self.stop_distance})"
            )
        if self.safe_distance <= 0 or self.stuck_steps < 0 or self.no_go_radius <= 0:
            raise ValueError("safe_distance and no_go_radius must be > 0, stuck_steps >= 0")
        check_revisit_settings(self.revisit_interval, self.view_distance)
        check_mapper_kind(self.mapper_kind)
        check_calibration(self.odometry_calibration)

    def rule(self, resolution: float, robot_radius: float) -> CostRule:
        """The cost-matrix update rule these settings describe, on cells of ``resolution``."""
        reach = robot_radius if self.neighbourhood is None else self.neighbourhood
        return CostRule(self.delta, self.eps, self.cap, self.occupied_value, reach / resolution)


PRESETS: dict[str, ValueIterationConfig] = {
    # Section 4.5 (see the module docstring for each setting the paper does not give).
    "paper": ValueIterationConfig(
        eps=5e-4,
        neighbourhood=None,
        line_of_sight=True,
        grow_box=True,
        footprint_free=True,
        heading_weight=5e-4,
        stop_distance=0.0,
        slow_distance=0.05,
    ),
    # Uncapped V through inflated walls, followed along its descent.
    "default": ValueIterationConfig(
        delta=0.3,
        eps=0.05,
        cap=None,
        occupied_value=math.inf,
        inflation=0.025,
        clearance=0.055,
        clearance_cost=0.5,
        min_goal_area=0.002,
        update_interval=20,
        box_size=0.05,
        lookahead=0.08,
        avoid_gain=0.0,
        free_travel_min=0.03,
        stuck_steps=8,
        walls_from_echoes=True,
        localize=True,
        revisit_interval=30.0,
    ),
}


def preset_config(preset: str = "default", **overrides: Any) -> ValueIterationConfig:
    """A preset's settings with ``overrides`` in place of some of them.

    Raises:
        ValueError: For an unknown preset, or a value the settings refuse.
        TypeError: For an override that is not a setting (the valid ones named).
    """
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r}; valid: {', '.join(PRESETS)}")
    fields = {f.name for f in dataclasses.fields(ValueIterationConfig)}
    unknown = sorted(set(overrides) - fields)
    if unknown:
        raise TypeError(f"unknown setting(s) {unknown}; valid: {', '.join(sorted(fields))}")
    return dataclasses.replace(PRESETS[preset], **overrides)


class ValueIterationExplorer(MappingExplorer):
    """The paper's value-iteration explorer.

    Args:
        env: The env to act in.
        preset: ``"default"`` or ``"paper"`` (see :data:`PRESETS`).
        **overrides: Any field of :class:`ValueIterationConfig`, replacing the preset's
            value (``solver="sweep"``, ``update_interval=5``). Unknown names raise
            ``TypeError``.

    Attributes:
        values: The current cost matrix V (float64, the belief grid's shape), or ``None``
            before the first step.
        target: World ``(x, y)`` the explorer is heading for, or ``None``.
        path: World points of the planned descent of V (empty in the paper's mode).
    """

    name = "value_iteration"
    #: Repair V where the map changed at each total update (the dijkstra solver; the same
    #: V as solving it anew, :class:`agents.cost_map.RepairedValues`) rather than solve it.
    repair_values: bool = True

    def __init__(self, env: gym.Env[Any, Any], preset: str = "default", **overrides: Any) -> None:
        super().__init__(env)
        self.preset = preset
        self.config = preset_config(preset, **overrides)
        self.values: np.ndarray | None = None
        self.blocked: np.ndarray | None = None
        self.target: tuple[float, float] | None = None
        self.path: list[tuple[float, float]] = []
        self.pose: np.ndarray | None = None
        self.no_go = np.zeros((0, 0), dtype=bool)  # sized to the grid at the first update
        self._steps = 0
        self._since_update = 0
        self._cost: np.ndarray | None = None
        self._repair = RepairedValues()
        self._occupied: np.ndarray | None = None
        self._clearance: np.ndarray | None = None
        self._stuck = 0
        self._anchor = (0.0, 0.0, 0)
        self._wander = Wander(self.config.free_travel_min)
        self._had_target = False
        self._revisits = None
        self._revisit_goals: np.ndarray | None = None
        self._values_with_goals = False

    @staticmethod
    def env_kwargs(preset: str = "default", **_: Any) -> dict[str, Any]:
        """The env options a preset needs: the paper's preset reads an unclamped grid.

        The benchmark builds its envs with these. With the log-odds clamped (the default env
        clamps at +-4, p(occ) >= 0.018), every step of a path would cost at least 0.018 and
        V would reach its cap of 1 within about 27 cells; the paper's eq. (1) has no clamp.

        Args:
            preset: As for the constructor.
            **_: The constructor's other arguments, which need nothing from the env.
        """
        if preset == "paper":
            return {"grid": {"clamp_min": None, "clamp_max": None}}
        return {}

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode: forget V, the map and the spots marked as blocked."""
        super().reset(seed)
        self.reset_mapper(self.config.localize)
        self.values = None
        self.blocked = None
        self.pose = None
        self.no_go = np.zeros((0, 0), dtype=bool)
        self.target = None
        self.path = []
        self._steps = 0
        self._since_update = 0
        self._cost = None
        self._repair = RepairedValues()
        self._stuck = 0
        self._anchor = (0.0, 0.0, 0)
        self._wander.reset()
        self._had_target = False
        self._revisits = None
        self._revisit_goals = None
        self._values_with_goals = False

    # ------------------------------------------------------------------ V

    def update_values(self) -> np.ndarray:
        """A total update: V over the whole belief grid, solved to convergence.

        Only the bounding box of the explored cells (plus a ring of unexplored ones) is
        solved: outside it every cell is unexplored, V = 0, and the ring carries that in.
        """
        cfg = self.config
        grid = self.belief
        if self.no_go.shape != grid.shape:
            self.no_go = np.zeros(grid.shape, dtype=bool)
        p_full = grid.probabilities.astype(np.float64)
        values = np.zeros(grid.shape)
        cost = p_full + cfg.eps
        blocked_full = np.zeros(grid.shape, dtype=bool)
        explored_full = grid.explored
        if cfg.footprint_free and self.pose is not None:
            explored_full = explored_full | self._footprint(grid.shape)
        box = bounding_box(explored_full | self.no_go, margin=2)
        if box is not None:
            p = p_full[box]
            explored = explored_full[box]
            no_go = self.no_go[box]
            if cfg.walls_from_echoes and self.mapper is not None:
                # Occupied cells without an echo point near are the sensor model's sideways
                # spill (a doorway drawn narrower than it is): uncertain, not walls.
                spill = explored & (p > 1.0 - cfg.delta) & ~self.mapper.near_echoes(box)
                p = np.where(spill, 0.5, p)
                cost[box] = p + cfg.eps
            blocked = None
            extra = None
            occupied = (explored & (p > 1.0 - cfg.delta)) | no_go
            if cfg.inflation > 0 or cfg.clearance > 0:
                blocked, extra = self.obstacle_costs(
                    occupied, box, cfg.inflation, cfg.clearance, cfg.clearance_cost
                )
            elif np.any(no_go):
                blocked = no_go.copy()
            if cfg.coastal_cost > 0:
                coastal = far_from_walls_cost(
                    occupied, grid.resolution, cfg.coastal_range, cfg.coastal_cost
                )
                if coastal is not None:
                    extra = coastal if extra is None else extra + coastal
            if cfg.min_goal_area > 0:
                # Small unexplored holes are neither goals nor ways through.
                holes = small_patches(~explored, cfg.min_goal_area / grid.resolution**2)
                blocked = holes if blocked is None else blocked | holes
            rule = cfg.rule(grid.resolution, self.robot_radius)
            # Looking again (agents.revisit): the viewpoints are goals, as unexplored cells.
            goals = self._revisit_goals
            solve_explored = explored_full if goals is None else explored_full & ~goals
            if cfg.solver == "dijkstra" and self.repair_values:
                # The whole grid's V, repaired where the map changed since the last total
                # update (the same V, agents.cost_map.RepairedValues); outside the box
                # every cell is unexplored, V = 0, as the box's solve assumes.
                p_whole = p_full.copy()
                p_whole[box] = p
                shape = grid.shape
                values[box] = self._repair.solve(
                    p_whole,
                    solve_explored,
                    rule,
                    _in_grid(blocked, box, shape),
                    _in_grid(extra, box, shape),
                )[box]
            else:
                values[box] = solve(p, solve_explored[box], rule, blocked, cfg.solver, extra)
            if blocked is not None:
                blocked_full[box] = blocked
            if extra is not None:
                cost[box] += extra
        self._occupied = grid.explored & (p_full > 1.0 - cfg.delta)
        self._clearance = (
            ndimage.distance_transform_edt(~self._occupied) * grid.resolution
            if cfg.line_of_sight and np.any(self._occupied)
            else None
        )
        self.values = values
        self.blocked = blocked_full
        self._cost = cost
        self._since_update = 0
        self._values_with_goals = self._revisit_goals is not None
        return self.values

    def _footprint(self, shape: tuple[int, ...]) -> np.ndarray:
        """The cells whose centres lie within the robot's radius of its estimated pose."""
        assert self.pose is not None
        grid = self.belief
        mask = np.zeros(shape, dtype=bool)
        row, col = grid.world_to_cell(float(self.pose[0]), float(self.pose[1]))
        half = int(math.ceil(self.robot_radius / grid.resolution)) + 1
        r0, r1 = max(0, row - half), min(shape[0], row + half + 1)
        c0, c1 = max(0, col - half), min(shape[1], col + half + 1)
        if r0 >= r1 or c0 >= c1:
            return mask
        ys = grid.origin[1] + (np.arange(r0, r1) + 0.5) * grid.resolution - float(self.pose[1])
        xs = grid.origin[0] + (np.arange(c0, c1) + 0.5) * grid.resolution - float(self.pose[0])
        mask[r0:r1, c0:c1] = np.hypot(xs[None, :], ys[:, None]) <= self.robot_radius
        return mask

    # ---------------------------------------------------------- direction

    def _box_minimum(self, row: int, col: int, theta: float) -> tuple[int, int] | None:
        """The paper's rule: the cell of least V plus heading cost in the bounding box.

        With ``line_of_sight`` only cells the straight line from the robot reaches without
        crossing an occupied cell count; with ``grow_box`` a box with no such cell of V below
        ``cap`` (V flat around the robot) is doubled until one holds one.
        """
        cfg = self.config
        assert self.values is not None
        half = max(1, int(round(cfg.box_size / self.belief.resolution)))
        rows, cols = self.values.shape
        cap = math.inf if cfg.cap is None else cfg.cap
        # Growing, only cells below the cap can end the search: test only those.
        below = cap if cfg.grow_box else math.inf
        while True:
            cell, value = self._search_box(row, col, theta, half, below)
            if not cfg.grow_box or (cell is not None and value < cap):
                return cell
            if half >= max(rows, cols):
                return None
            half *= 2

    def _search_box(
        self, row: int, col: int, theta: float, half: int, below: float = math.inf
    ) -> tuple[tuple[int, int] | None, float]:
        """The best cell of one box with V below ``below`` (and its V), or ``(None, inf)``."""
        cfg = self.config
        values = self.values
        assert values is not None
        rows, cols = values.shape
        r0, r1 = max(0, row - half), min(rows, row + half + 1)
        c0, c1 = max(0, col - half), min(cols, col + half + 1)
        if r0 >= r1 or c0 >= c1:
            return None, math.inf
        window = values[r0:r1, c0:c1]
        rr, cc = np.mgrid[r0:r1, c0:c1]
        bearing = np.arctan2(rr - row, cc - col)
        turn = np.abs(wrap_angle(bearing - theta))
        score = window + cfg.heading_weight * turn
        score[(rr == row) & (cc == col)] = np.inf
        score[~(window < below)] = np.inf
        finite = np.flatnonzero(np.isfinite(score))
        if finite.size == 0:
            return None, math.inf
        order = finite[np.argsort(score.flat[finite], kind="stable")]
        if not cfg.line_of_sight:
            k = int(order[0])
            return (int(rr.flat[k]), int(cc.flat[k])), float(window.flat[k])
        occupied = self._occupied
        assert occupied is not None
        # The line may not take the robot closer to an obstacle than the margin, or than it
        # stands already when it is inside the margin.
        reach = cfg.rule(self.belief.resolution, self.robot_radius).neighbourhood
        reach *= self.belief.resolution
        clearance = self._clearance
        min_clearance = 0.0
        if clearance is not None and reach > 0:
            inside = 0 <= row < rows and 0 <= col < cols
            own = float(clearance[row, col]) if inside else reach
            min_clearance = min(own, reach) - 1e-9
        # Best first: the first candidate in line of sight (agents.planning.lines_of_sight's
        # test, compiled, stopping at the first clear line).
        first = first_in_sight(
            occupied,
            _NO_CLEARANCE if clearance is None else clearance,
            min_clearance,
            row,
            col,
            rr.flat[order],
            cc.flat[order],
        )
        if first < 0:
            return None, math.inf
        k = int(order[first])
        return (int(rr.flat[k]), int(cc.flat[k])), float(window.flat[k])

    def _descend(self, row: int, col: int, heading: float) -> list[tuple[int, int]]:
        """Cells along the descent of V from a cell, up to ``lookahead``.

        Each step goes to the downhill neighbour of least ``V + step cost``, plus
        ``heading_weight`` per radian of turn from the direction so far (the robot's
        heading at the start): near-ties, as between two equally near openings, go the way
        the robot already faces instead of flipping from one update to the next.
        """
        values, cost = self.values, self._cost
        assert values is not None and cost is not None
        n_steps = max(1, int(round(self.config.lookahead / self.belief.resolution)))
        # The loop below as compiled code (agents.kernels.descend), the same cells.
        cells = descend(
            values,
            cost,
            int(row),
            int(col),
            float(heading),
            _ANGLE_TABLE,
            float(self.config.heading_weight),
            n_steps,
        )
        return [(int(r), int(c)) for r, c in cells]

    def _descend_python(self, row: int, col: int, heading: float) -> list[tuple[int, int]]:
        """:meth:`_descend` in plain Python (the reference the compiled loop follows)."""
        values, cost = self.values, self._cost
        assert values is not None and cost is not None
        rows, cols = values.shape
        weight = self.config.heading_weight
        n_steps = max(1, int(round(self.config.lookahead / self.belief.resolution)))
        cells = [(row, col)]
        current = values[row, col]
        for _ in range(n_steps):
            if current == 0.0:
                break
            best, best_cell, best_angle = math.inf, None, heading
            for dr, dc in _NEIGHBOURS:
                r, c = row + dr, col + dc
                if 0 <= r < rows and 0 <= c < cols and values[r, c] < current:
                    angle = _ANGLES[(dr, dc)]
                    turn = abs(wrap_angle(angle - heading))
                    through = values[r, c] + cost[r, c] + weight * turn
                    if through < best:
                        best, best_cell, best_angle = through, (r, c), angle
            if best_cell is None:
                break
            row, col = best_cell
            heading = best_angle
            current = values[row, col]
            cells.append(best_cell)
        return cells

    def _start_cell(self, row: int, col: int) -> tuple[int, int] | None:
        """The robot's cell, or the nearest cell of finite V in the box when it has none."""
        values = self.values
        assert values is not None
        rows, cols = values.shape
        if 0 <= row < rows and 0 <= col < cols and np.isfinite(values[row, col]):
            return row, col
        half = max(1, int(round(self.config.box_size / self.belief.resolution)))
        r0, r1 = max(0, row - half), min(rows, row + half + 1)
        c0, c1 = max(0, col - half), min(cols, col + half + 1)
        if r0 >= r1 or c0 >= c1:
            return None
        window = values[r0:r1, c0:c1]
        rr, cc = np.mgrid[r0:r1, c0:c1]
        score = np.where(np.isfinite(window), np.hypot(rr - row, cc - col), np.inf)
        if not np.any(np.isfinite(score)):
            return None
        k = int(np.argmin(score))
        return int(rr.flat[k]), int(cc.flat[k])

    def choose_target(self, pose: np.ndarray) -> tuple[float, float] | None:
        """The world point to head for from ``pose`` under the current V (None: no idea)."""
        grid = self.belief
        row, col = grid.world_to_cell(float(pose[0]), float(pose[1]))
        self.path = []
        if self.config.lookahead <= 0:
            cell = self._box_minimum(row, col, float(pose[2]))
            return None if cell is None else grid.cell_to_world(*cell)
        start = self._start_cell(row, col)
        if start is None:
            return None
        cells = self._descend(start[0], start[1], float(pose[2]))
        self.path = [grid.cell_to_world(r, c) for r, c in cells]
        if len(cells) < 2:
            return None
        return self.path[-1]

    # ---------------------------------------------------------------- act

    def act(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        """Wheel speeds towards the chosen direction, turned away from close echoes."""
        cfg = self.config
        pose = self.localized_pose(observation, cfg.localize)
        self.pose = pose
        if cfg.revisit_interval is not None:
            self._note_view(pose)
        if self.values is None or self._since_update >= cfg.update_interval:
            # Looking again only while nothing else is left: each total update first asks
            # whether something is (a door found open makes the room behind it a goal).
            self._revisit_goals = None
            self.update_values()
        self.target = self.choose_target(pose)
        if self.target is None and self._had_target and self._since_update > 0:
            # The plan ran out before the next total update (its goal got explored): redo it.
            self.update_values()
            self.target = self.choose_target(pose)
        if self.target is None and np.any(self.no_go) and self._since_update == 0:
            # Nothing reachable: the spots marked as blocked may be what shuts the way.
            marked = self.no_go.copy()
            self.no_go[:] = False
            self._revisit_goals = None
            self.update_values()
            self.target = self.choose_target(pose)
            if self.target is None and self._revisits is not None:
                # They were not: kept, they keep the robot off the spots it could not get
                # to on its way to look again (below).
                self.no_go = marked
                self.update_values()
        if self.target is None and self._revisits is not None:
            self.target = self._look_again(pose)
        self._had_target = self.target is not None
        self._steps += 1
        self._since_update += 1
        theta = float(pose[2])
        sonar = observation["sonar"]
        if self.target is None:
            # No direction from V (nothing reachable is left unexplored): wander, in a
            # random new direction now and then and whenever the way ahead is shut.
            error = self._wander.heading_error(
                sonar, self.sonar_angles, self.robot_radius, self.max_range, theta, self.rng
            )
        else:
            self._wander.reset()
            bearing = math.atan2(self.target[1] - pose[1], self.target[0] - pose[0])
            error = wrap_angle(bearing - theta)
        self._note_stuck(pose, sonar, error)
        return self._steer(sonar, error)

    def _look_again(self, pose: np.ndarray) -> tuple[float, float] | None:
        """With no goal left in reach, head for the nearest place to look at again.

        Goals are the viewpoints of :class:`agents.revisit.Revisits`, solved for as V's
        goals (V = 0) in place of unexplored cells; None when there are none this round.
        """
        if self._values_with_goals or self._since_update > 0:
            # First the plain V on today's map: something may have come in reach.
            self._revisit_goals = None
            self.update_values()
            target = self.choose_target(pose)
            if target is not None:
                return target
        goals = self._viewpoints(pose)
        if goals is None:
            return None
        self._revisit_goals = goals
        self.update_values()
        return self.choose_target(pose)

    def _viewpoints(self, pose: np.ndarray) -> np.ndarray | None:
        """The viewpoints reachable from ``pose`` through the cells V passes (full grid)."""
        revisits = self._revisits
        grid = self.belief
        if revisits is None or self.blocked is None or self._occupied is None:
            return None
        reach = revisits.view_distance + revisits.body_radius
        box = bounding_box(grid.explored, margin=int(math.ceil(reach / grid.resolution)) + 2)
        if box is None:
            return None
        explored = grid.explored[box]
        passable = explored & ~self.blocked[box] & ~self._occupied[box]
        row, col = grid.world_to_cell(float(pose[0]), float(pose[1]))
        r0, c0 = box[0].start, box[1].start
        start = nearest_cell(
            passable, (row - r0, col - c0), max_cells=int(0.05 / grid.resolution) + 1
        )
        if start is None:
            return None
        labels, _ = ndimage.label(passable, structure=np.ones((3, 3), dtype=bool))
        reachable = labels == labels[start]
        points = revisits.viewpoints(explored, reachable, self._steps, box)
        if points is None:
            return None
        goals = np.zeros(grid.shape, dtype=bool)
        goals[box] = points
        return goals

    def _note_stuck(self, pose: np.ndarray, sonar: np.ndarray, error: float) -> None:
        """Mark the spot the plan keeps pushing into as an obstacle, and replan.

        Two signs of a plan at odds with the sonars (a belief wall with a gap, an obstacle
        drawn in the wrong place by odometry drift): the planned direction stays shut for
        ``stuck_steps`` steps, or the robot makes no headway for ``5 * stuck_steps``.
        """
        cfg = self.config
        if cfg.stuck_steps <= 0:
            return
        x, y, theta = (float(v) for v in pose)
        if self.target is None:
            self._stuck = 0
            self._anchor = (x, y, self._steps)
            return
        travel = free_travel(sonar, self.sonar_angles - error, self.robot_radius, self.max_range)
        self._stuck = self._stuck + 1 if travel < cfg.free_travel_min else 0
        ax, ay, since = self._anchor
        if math.hypot(x - ax, y - ay) > 0.015:
            self._anchor = (x, y, self._steps)
        direction = theta + error
        if self._stuck >= cfg.stuck_steps:
            reach = self.robot_radius + travel + 0.5 * cfg.no_go_radius
        elif self._steps - since >= 5 * cfg.stuck_steps:
            reach = self.robot_radius + min(travel, 0.03) + 0.5 * cfg.no_go_radius
        else:
            return
        self._stuck = 0
        self._anchor = (x, y, self._steps)
        spot_x, spot_y = x + reach * math.cos(direction), y + reach * math.sin(direction)
        self.mark_no_go(spot_x, spot_y)
        if self._revisit_goals is not None and self._revisits is not None:
            # A viewpoint the robot cannot get to (the sonars keep it off a wall nearby):
            # what it was for counts as looked at until the next round. (The spot itself
            # stops blocking once nothing else is left in reach, as every such spot does.)
            self._revisits.note(*self.belief.world_to_cell(spot_x, spot_y), self._steps)
        self.update_values()

    def mark_no_go(self, x: float, y: float, radius: float | None = None) -> None:
        """Treat a disc of the belief grid (``no_go_radius`` by default) as an obstacle."""
        radius = self.config.no_go_radius if radius is None else radius
        grid = self.belief
        row, col = grid.world_to_cell(x, y)
        half = int(math.ceil(radius / grid.resolution))
        rows, cols = self.no_go.shape
        r0, r1 = max(0, row - half), min(rows, row + half + 1)
        c0, c1 = max(0, col - half), min(cols, col + half + 1)
        if r0 >= r1 or c0 >= c1:
            return
        rr, cc = np.mgrid[r0:r1, c0:c1]
        disc = np.hypot(rr - row, cc - col) * grid.resolution <= radius
        self.no_go[r0:r1, c0:c1] |= disc

    def _steer(self, sonar: np.ndarray, error: float) -> np.ndarray:
        """Wheel speeds for a heading error, kept off the obstacles the sonars see.

        With ``free_travel_min`` > 0 the robot heads for the free direction nearest the
        wanted one (:func:`~agents.steering.free_heading`); the paper's way is a turn away
        from close front echoes (``avoid_gain``). Forward speed falls with the free travel
        straight ahead and with the heading error.
        """
        cfg = self.config
        return drive(
            sonar,
            self.sonar_angles,
            self.robot_radius,
            self.max_range,
            error,
            speed=cfg.speed,
            turn_gain=cfg.turn_gain,
            free_travel_min=cfg.free_travel_min,
            stop_distance=cfg.stop_distance,
            slow_distance=cfg.slow_distance,
            avoid_gain=cfg.avoid_gain,
            safe_distance=cfg.safe_distance,
        )

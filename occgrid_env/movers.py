"""Things that move: boxes along paths and doors that open and close (the paper's section 6).

Section 6 of the paper: "General robot-working environments change over time. Some objects
are so-called 'semi-dynamic', they do not change their location only their position like
doors, windows. All other objects like people, chairs, desks move in the environment every
now and then." Its answer is the decay factor: "cell probabilities may be influenced more by
recent sensor readings than by earlier ones. Introducing a 0 <= gamma <= 1 decay factor in
equation (1) serves this need" (``grid.gamma``, :meth:`occgrid_env.OccupancyGrid.decay`).
This module supplies the changing world to try it on, added to any world (built-in,
generated or a ROS map) by the ``world.movers`` config:

* **boxes** (the chairs and people): squares of ``box_size`` that slide at ``box_speed``
  back and forth along a path of up to ``path_legs`` axis-parallel straight legs, up to
  ``path_length`` long;
* **doors** (the semi-dynamic objects): a panel across one of the world's doorways (a gap
  in a wall between two jambs, as wide as the robot can pass and at most ``door_width_max``;
  where a world has too few, a corridor), which slides shut from one jamb at ``door_speed``,
  stays shut, slides open and stays open, each stay lasting ``door_period`` on average.

The layout (paths, doorways, which jamb, the first phases) and every stay are drawn from a
generator spawned from the env's RNG at reset, so one seed gives one history, whatever the
sonar noise draws. Swept areas (every cell a mover ever covers) are disjoint from each other
and keep ``clearance`` from static obstacles and from the robot's start.

**Never through the robot.** A mover advances only if the rectangle hull of where it is and
where it would be is farther from the robot's centre than the robot's radius plus a margin:
the contact skin plus the most the robot can travel in one control step (with 50 % spare
for wheel and slip errors) plus 1 mm. Otherwise it waits, and tries again the next step
(doors that open too: a panel shrinking under a robot that touches it would move the contact
to its new corner and nudge the robot).
During a step the robot's collision disc (radius plus skin) thus never reaches a box that
moved in that step, so a mover never pushes the robot: the robot only ever touches a mover
standing still, as it would touch a wall. The movers are kinematic boxes in the physics'
wall category (:meth:`occgrid_env.physics.PhysicsWorld.add_kinematic_boxes`), so the
sonar's rays see exactly what the robot collides with, movers included.

**Coverage.** A cell a mover ever covers is sometimes an obstacle and sometimes free, so it
has no fixed true state for the map to get right, and whether it can be seen depends on
when the robot comes by. Coverage therefore counts the free space reachable from the start
in the *static* layout (doors open, boxes absent, the robot's radius inflated) minus every
mover's swept area (:attr:`MoverSet.swept`): every cell counted is free at all times and
reachable whenever the doors are open, so full coverage stays attainable however the
movers are placed, and an explorer gains nothing by mapping a box that will leave. (The
union of the states would instead count cells that are only sometimes free; the
intersection of reachable sets would drop whole rooms behind a door that closes.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from occgrid_env.config import MoversConfig
from occgrid_env.physics import PhysicsWorld
from occgrid_env.worlds import World

__all__ = ["MoverSet", "door_candidates", "robot_margin"]

BoolArray = npt.NDArray[np.bool_]
Rect = tuple[float, float, float, float]

_MARGIN_SPARE = 1.5  # travel allowance over the nominal top speed (wheel scale, slip)
_MARGIN_EXTRA = 1e-3  # m
_PLACEMENT_TRIES = 200


def robot_margin(max_speed: float, control_dt: float, contact_skin: float) -> float:
    """How much farther than the robot's radius a mover must stay from its centre to move (m).

    The contact skin plus what the robot can travel in one control step (50 % spare) plus 1 mm.
    """
    return contact_skin + _MARGIN_SPARE * max_speed * control_dt + _MARGIN_EXTRA


def _rect_distance(rect: Rect, x: float, y: float) -> float:
    """Distance from a point to an axis-aligned rectangle (0 inside)."""
    dx = max(rect[0] - x, 0.0, x - rect[2])
    dy = max(rect[1] - y, 0.0, y - rect[3])
    return math.hypot(dx, dy)


def _hull(a: Rect, b: Rect) -> Rect:
    return (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))


def _chebyshev_reach(half: float, resolution: float) -> int:
    """Largest cell offset k whose cell square meets the open interval (-half, half)."""
    return max(0, math.ceil(half / resolution + 0.5 - 1e-9) - 1)


def _dilate(mask: BoolArray, k: int, outside: bool) -> BoolArray:
    """Chebyshev dilation by k cells; the outside of the map counts as ``outside``."""
    if k == 0:
        return mask.copy()
    grown = ndimage.maximum_filter(
        mask.astype(np.uint8), size=2 * k + 1, mode="constant", cval=int(outside)
    )
    return np.asarray(grown, dtype=bool)


def _disc_cells(world: World, x: float, y: float, radius: float) -> BoolArray:
    """Cells whose square comes within ``radius`` of the point (x, y)."""
    rows, cols = world.shape
    res = world.resolution
    left = world.origin[0] + np.arange(cols) * res
    bottom = world.origin[1] + np.arange(rows) * res
    dx = np.maximum(np.maximum(left - x, x - (left + res)), 0.0)
    dy = np.maximum(np.maximum(bottom - y, y - (bottom + res)), 0.0)
    return np.asarray(dy[:, None] ** 2 + dx[None, :] ** 2 < radius * radius)


# ------------------------------------------------------------------------------- doors


@dataclass(frozen=True)
class DoorSite:
    """A gap that a door can close: cells ``rows x cols`` between two occupied jambs.

    Attributes:
        rows: Half-open row range of the panel.
        cols: Half-open column range of the panel.
        horizontal: Whether the panel spans along x (jambs left and right).
        doorway: A gap in a wall (walls end at the jambs), not a corridor.
    """

    rows: tuple[int, int]
    cols: tuple[int, int]
    horizontal: bool
    doorway: bool


def door_candidates(
    occupied: BoolArray, resolution: float, min_width: float, max_width: float, thickness: int
) -> list[DoorSite]:
    """Every place a door panel fits: a straight free run between two occupied jambs.

    A horizontal site is ``thickness`` rows with the same free run ``[c0, c1)``, occupied
    at ``c0 - 1`` and ``c1`` (the outside of the map counts as occupied), its width within
    ``[min_width, max_width]``, with free cells over the whole run in the row below and the
    row above (a passage, not a niche). It is a doorway when, in both of those rows, a jamb
    is free (the walls end there); otherwise it crosses a corridor. Vertical sites are the
    same on the transposed grid.
    """
    sites: list[DoorSite] = []
    lo = math.ceil(min_width / resolution - 1e-9)
    hi = math.floor(max_width / resolution + 1e-9)
    for horizontal, grid in ((True, occupied), (False, occupied.T)):
        rows, cols = grid.shape
        padded = np.pad(grid, ((0, 0), (1, 1)), constant_values=True)
        runs: list[dict[tuple[int, int], None]] = []
        for r in range(rows):
            edges = np.flatnonzero(np.diff(padded[r].astype(np.int8)))
            # free runs: a fall (occupied -> free) then a rise, in padded coordinates
            pairs = zip(edges[0::2].tolist(), edges[1::2].tolist(), strict=True)
            runs.append({(a, b): None for a, b in pairs if lo <= b - a <= hi})
        for r in range(1, rows - thickness):
            for c0, c1 in runs[r]:
                if not all((c0, c1) in runs[r + j] for j in range(1, thickness)):
                    continue
                below, above = padded[r - 1], padded[r + thickness]
                if below[c0 + 1 : c1 + 1].any() or above[c0 + 1 : c1 + 1].any():
                    continue
                doorway = (not below[c0] or not below[c1 + 1]) and (
                    not above[c0] or not above[c1 + 1]
                )
                span = (r, r + thickness)
                if horizontal:
                    sites.append(DoorSite(span, (c0, c1), True, doorway))
                else:
                    sites.append(DoorSite((c0, c1), span, False, doorway))
    return sites


# ------------------------------------------------------------------------------ movers


class _Box:
    """A box sliding back and forth along a polyline of its centre."""

    def __init__(self, points: np.ndarray, half: float, speed: float) -> None:
        self.points = [(float(x), float(y)) for x, y in points]
        legs = np.linalg.norm(np.diff(points, axis=0), axis=1)
        self.arc = [0.0, *np.cumsum(legs).tolist()]
        self.half = half
        self.speed = speed
        self.s = 0.0
        self.direction = 1.0

    def rect_at(self, s: float) -> Rect:
        i = 0
        while i < len(self.arc) - 2 and s > self.arc[i + 1]:
            i += 1
        span = self.arc[i + 1] - self.arc[i]
        t = 0.0 if span <= 0 else min(max((s - self.arc[i]) / span, 0.0), 1.0)
        (xa, ya), (xb, yb) = self.points[i], self.points[i + 1]
        x, y, h = xa + t * (xb - xa), ya + t * (yb - ya), self.half
        return (x - h, y - h, x + h, y + h)

    def propose(self, dt: float, rng: np.random.Generator) -> tuple[float, float]:
        total = self.arc[-1]
        s = self.s + self.direction * self.speed * dt
        direction = self.direction
        if s >= total:
            s, direction = 2 * total - s, -1.0
        elif s <= 0.0:
            s, direction = -s, 1.0
        return min(max(s, 0.0), total), direction

    def commit(self, state: tuple[float, float]) -> None:
        self.s, self.direction = state


class _Door:
    """A panel that slides shut from one jamb, stays, slides open, stays (in turn)."""

    def __init__(
        self,
        rect: Rect,
        horizontal: bool,
        from_low_end: bool,
        sliver: float,
        speed: float,
        period: float,
        closed: float,
        closing: bool,
        wait: float,
    ) -> None:
        self.rect = rect
        self.horizontal = horizontal
        self.from_low_end = from_low_end
        self.sliver = sliver
        self.width = (rect[2] - rect[0]) if horizontal else (rect[3] - rect[1])
        self.speed = speed
        self.period = period
        self.closed = closed  # closed length (m), 0 = open, width = shut
        self.closing = closing  # the next motion
        self.wait = wait  # seconds until the next motion starts

    def rect_at(self, closed: float) -> Rect:
        # Open, the panel is a sliver inside its jamb, where the rays cannot tell it apart.
        x0, y0, x1, y1 = self.rect
        a, b = (x0, x1) if self.horizontal else (y0, y1)
        if self.from_low_end:
            lo, hi = a - self.sliver, a + closed
        else:
            lo, hi = b - closed, b + self.sliver
        return (lo, y0, hi, y1) if self.horizontal else (x0, lo, x1, hi)

    def propose(self, dt: float, rng: np.random.Generator) -> tuple[float, bool, float]:
        if self.wait > 0.0:
            return self.closed, self.closing, max(self.wait - dt, 0.0)
        step = self.speed * dt
        if self.closing:
            closed = min(self.closed + step, self.width)
        else:
            closed = max(self.closed - step, 0.0)
        if closed in (0.0, self.width):  # a stay begins
            return closed, not self.closing, float(rng.uniform(0.5, 1.5)) * self.period
        return closed, self.closing, 0.0

    def commit(self, state: tuple[float, bool, float]) -> None:
        self.closed, self.closing, self.wait = state


class MoverSet:
    """The moving boxes and doors of one episode, laid out on a world at reset.

    Args:
        world: The static world.
        config: How many movers, their sizes, speeds and periods.
        rng: The generator that lays them out and drives them (spawned from the env's RNG).
        start_xy: The robot's start; swept areas keep clear of it.
        robot_radius: The robot's radius (m).
        margin: How much farther than ``robot_radius`` a mover stays from the robot's centre
            to move (m); see :func:`robot_margin`.

    Raises:
        ValueError: If the world has no room for the movers asked for (the message says how
            many fit and what to change).

    Attributes:
        swept: Bool array on the world's lattice: every cell a mover ever covers.
        swept_each: The same per mover, in the order of :attr:`boxes`.
        kinds: ``"box"`` or ``"door"`` per mover, in the order of :attr:`boxes`.
        moved: Per mover, whether it moved in the last :meth:`step`.
        waits: Per mover, how many steps it waited for the robot so far.
    """

    def __init__(
        self,
        world: World,
        config: MoversConfig,
        rng: np.random.Generator,
        start_xy: tuple[float, float],
        robot_radius: float,
        margin: float,
    ) -> None:
        self.config = config
        self.rng = rng
        self.robot_radius = robot_radius
        self.margin = margin
        res = world.resolution
        keep_out = _disc_cells(world, start_xy[0], start_xy[1], robot_radius + margin)
        self.swept = np.zeros(world.shape, dtype=bool)
        self.swept_each: list[BoolArray] = []
        self._movers: list[_Box | _Door] = []
        self.kinds: list[str] = []
        clear_k = _chebyshev_reach(config.clearance + 0.5 * res, res) if config.clearance else 0

        n_doors = self._place_doors(world, config, keep_out, clear_k)
        if n_doors < config.doors:
            raise ValueError(
                f"world {world.name!r} has room for {n_doors} of the {config.doors} doors asked "
                f"for (world.movers.doors): doors go across gaps between two jambs from "
                f"{2 * (robot_radius + margin):.3f} m (what the robot passes) to "
                f"world.movers.door_width_max={config.door_width_max} m, kept "
                f"world.movers.clearance={config.clearance} m apart and off the start; ask "
                f"for fewer doors or allow wider ones"
            )
        n_boxes = self._place_boxes(world, config, keep_out, clear_k)
        if n_boxes < config.boxes:
            raise ValueError(
                f"world {world.name!r} has room for {n_boxes} of the {config.boxes} moving "
                f"boxes asked for (world.movers.boxes) of world.movers.box_size="
                f"{config.box_size} m with world.movers.clearance={config.clearance} m to "
                f"walls, other movers and the start; ask for fewer or smaller boxes"
            )
        for mask in (self.swept, *self.swept_each):
            mask.flags.writeable = False
        self._current: list[Rect] = [
            m.rect_at(m.closed if isinstance(m, _Door) else m.s) for m in self._movers
        ]
        self._rects = np.array(self._current, dtype=np.float64).reshape(-1, 4)
        self.moved = np.zeros(len(self._movers), dtype=bool)
        self.waits = np.zeros(len(self._movers), dtype=np.int64)
        self._physics: PhysicsWorld | None = None

    # -- layout -----------------------------------------------------------------------------

    def _place_doors(
        self, world: World, config: MoversConfig, keep_out: BoolArray, clear_k: int
    ) -> int:
        if config.doors == 0:
            return 0
        res = world.resolution
        thickness = max(1, round(config.door_thickness / res))
        min_width = 2.0 * (self.robot_radius + self.margin)
        sites = door_candidates(world.occupied, res, min_width, config.door_width_max, thickness)
        order = self.rng.permutation(len(sites)).tolist()
        # Doorways first, corridors only where the doorways run out.
        order.sort(key=lambda i: not sites[i].doorway)
        spacing = _chebyshev_reach(2.0 * self.robot_radius + config.clearance, res)
        blocked = _dilate(keep_out, clear_k, outside=False)
        placed = 0
        x0, y0 = world.origin
        for i in order:
            if placed == config.doors:
                break
            site = sites[i]
            (r0, r1), (c0, c1) = site.rows, site.cols
            if blocked[r0:r1, c0:c1].any():
                continue
            rect = (x0 + c0 * res, y0 + r0 * res, x0 + c1 * res, y0 + r1 * res)
            width = (rect[2] - rect[0]) if site.horizontal else (rect[3] - rect[1])
            closed_now = bool(self.rng.random() < 0.5)
            door = _Door(
                rect,
                site.horizontal,
                from_low_end=bool(self.rng.random() < 0.5),
                sliver=min(0.5 * res, 0.005),
                speed=config.door_speed,
                period=config.door_period,
                closed=width if closed_now else 0.0,
                closing=not closed_now,
                wait=float(self.rng.uniform(0.0, 1.0)) * config.door_period,
            )
            footprint = np.zeros(world.shape, dtype=bool)
            footprint[r0:r1, c0:c1] = True
            self.swept |= footprint
            self.swept_each.append(footprint)
            blocked |= _dilate(footprint, max(spacing, clear_k), outside=False)
            self._movers.append(door)
            self.kinds.append("door")
            placed += 1
        return placed

    def _place_boxes(
        self, world: World, config: MoversConfig, keep_out: BoolArray, clear_k: int
    ) -> int:
        res = world.resolution
        half = 0.5 * config.box_size
        touch_k = _chebyshev_reach(half, res)  # cells the box's square meets
        reach_k = _chebyshev_reach(half + config.clearance, res)
        max_cells = max(1, int(config.path_length / res))
        x0, y0 = world.origin
        placed = 0
        for _ in range(config.boxes):
            others = _dilate(self.swept | keep_out, clear_k, outside=False)
            allowed = ~_dilate(world.occupied, reach_k, outside=True) & ~_dilate(
                others, touch_k, outside=False
            )
            cells = np.flatnonzero(allowed)
            if cells.size == 0:
                break
            path = None
            for _try in range(_PLACEMENT_TRIES):
                start = divmod(int(cells[int(self.rng.integers(cells.size))]), world.shape[1])
                path = self._box_path(allowed, start, max_cells, config.path_legs)
                if len(path) > 1:
                    break
            if path is None or len(path) < 2:
                break
            points = np.array(
                [(x0 + (c + 0.5) * res, y0 + (r + 0.5) * res) for r, c in path], dtype=np.float64
            )
            box = _Box(points, half, config.box_speed)
            box.s = float(self.rng.uniform(0.0, box.arc[-1]))
            box.direction = 1.0 if self.rng.random() < 0.5 else -1.0
            centres = np.zeros(world.shape, dtype=bool)
            for (ra, ca), (rb, cb) in zip(path[:-1], path[1:], strict=True):
                centres[min(ra, rb) : max(ra, rb) + 1, min(ca, cb) : max(ca, cb) + 1] = True
            area = _dilate(centres, touch_k, outside=False)
            self.swept |= area
            self.swept_each.append(area)
            self._movers.append(box)
            self.kinds.append("box")
            placed += 1
        return placed

    def _box_path(
        self, allowed: BoolArray, start: tuple[int, int], max_cells: int, legs: int
    ) -> list[tuple[int, int]]:
        """Waypoints (cells) of up to ``legs`` axis-parallel legs through allowed cells."""
        rows, cols = allowed.shape
        path = [start]
        budget = max_cells
        previous: tuple[int, int] | None = None
        for _ in range(legs):
            if budget <= 0:
                break
            r, c = path[-1]
            options = []
            for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                if previous is not None and (dr, dc) in (previous, (-previous[0], -previous[1])):
                    continue  # a turn, not a straight extension or a reversal
                n = 0
                while (
                    n < budget
                    and 0 <= r + (n + 1) * dr < rows
                    and 0 <= c + (n + 1) * dc < cols
                    and allowed[r + (n + 1) * dr, c + (n + 1) * dc]
                ):
                    n += 1
                if n > 0:
                    options.append((dr, dc, n))
            if not options:
                break
            dr, dc, n = options[int(self.rng.integers(len(options)))]
            length = int(self.rng.integers(max(1, n // 2), n + 1))
            path.append((r + length * dr, c + length * dc))
            budget -= length
            previous = (dr, dc)
        return path

    # -- running ----------------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self._movers)

    @property
    def boxes(self) -> np.ndarray:
        """Every mover's rectangle now, ``(n, 4)`` rows of ``(xmin, ymin, xmax, ymax)``."""
        view = self._rects.view()
        view.flags.writeable = False
        return view

    def attach(self, physics: PhysicsWorld) -> None:
        """Add the movers to a fresh physics world (before its first step)."""
        physics.add_kinematic_boxes(self._rects)
        self._physics = physics

    def step(self, robot_xy: tuple[float, float], dt: float) -> None:
        """Advance every mover by ``dt`` seconds, or let it wait where the robot is too close.

        Call before the physics step: the new rectangles are in place for the whole step.
        """
        limit = self.robot_radius + self.margin
        x, y = robot_xy
        current = self._current
        changed = False
        for i, mover in enumerate(self._movers):
            state = mover.propose(dt, self.rng)
            old, new = current[i], mover.rect_at(state[0])
            self.moved[i] = False
            if new == old:
                mover.commit(state)  # type: ignore[arg-type]
                continue
            # Doors that open wait too: a panel shrinking under a robot touching it would
            # shift the contact to its new corner and nudge the robot.
            if _rect_distance(_hull(old, new), x, y) > limit:
                mover.commit(state)  # type: ignore[arg-type]
                current[i] = new
                self.moved[i] = changed = True
            else:
                self.waits[i] += 1
        if changed:
            self._rects = np.array(current, dtype=np.float64).reshape(-1, 4)
            if self._physics is not None:
                self._physics.set_kinematic_boxes(self._rects)

    def distances(self, robot_xy: tuple[float, float]) -> np.ndarray:
        """Distance from a point (the robot's centre) to each mover's rectangle now (m)."""
        return np.array([_rect_distance(r, robot_xy[0], robot_xy[1]) for r in self._current])

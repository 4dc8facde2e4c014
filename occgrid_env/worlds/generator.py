"""Random worlds: :func:`generate_world` builds mazes and room layouts, deterministic given the
generator."""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from occgrid_env.khepera import ROBOT_RADIUS
from occgrid_env.worlds.world import (
    MAX_WORLD_CELLS,
    BoolArray,
    World,
    _finite_float,
    _lattice_clearance,
)

#: Margin (m) added to the robot's body radius in the generator's guarantees: the start pose's
#: clearance and the connectivity of the free space are checked for a disc of
#: ``robot_radius + GENERATOR_MARGIN`` (28.5 mm for the default 27.5 mm body), so a generated
#: world keeps 1 mm to spare beyond what the cell-based checks (distances on the world's grid)
#: promise. It is not the physics' contact skin (``RobotConfig.contact_skin``, 2.1 mm at the
#: defaults), which the :data:`MIN_CORRIDOR_WIDTH` of 70 mm leaves room for anyway. The value
#: is the one the generator has always used (as a 28.5 mm radius), so its layouts are unchanged.
GENERATOR_MARGIN = 0.001
#: Extra clearance around the start pose of generated worlds.
START_CLEARANCE = 0.005
#: Narrowest corridor the generator accepts (the robot is a 55 mm disc).
MIN_CORRIDOR_WIDTH = 0.07

_GENERATOR_KINDS = ("maze", "rooms", "mixed")

# --------------------------------------------------------------------------------------------
# Random world generation
# --------------------------------------------------------------------------------------------


def generate_world(
    rng: np.random.Generator,
    kind: str = "mixed",
    size: float = 1.0,
    corridor_width: float = 0.15,
    clutter: float = 0.3,
    resolution: float = 0.01,
    wall_thickness: float = 0.02,
    robot_radius: float = ROBOT_RADIUS,
) -> World:
    """Generates a random square world, deterministic given the generator's state.

    * ``"maze"``: a perfect maze (randomised depth-first search) on a lattice of pitch
      ``corridor_width + wall_thickness``; then each remaining inner wall is removed with
      probability ``clutter * 0.3`` to make loops. Leftover cells widen the corridors.
    * ``"rooms"``: recursive division into rooms at least ``2 * corridor_width`` wide, each
      dividing wall with a door at least ``corridor_width`` wide, plus furniture blocks of
      4-8 cm placed at least ``corridor_width`` away from everything else (so the free space
      stays connected and every passage stays at least ``corridor_width`` wide); the number of
      blocks is proportional to ``clutter``.
    * ``"mixed"``: one of the two, drawn from ``rng``.

    Every world has a closed outer wall of ``wall_thickness``, a start pose with at least
    :data:`START_CLEARANCE` extra clearance for a disc of radius ``robot_radius +``
    :data:`GENERATOR_MARGIN`, and all its free space connected for that disc.

    Args:
        rng: Random generator, the only source of randomness.
        kind: ``"maze"``, ``"rooms"`` or ``"mixed"``.
        size: Side of the square world in metres (> 0), at most
            ``sqrt(MAX_WORLD_CELLS) * resolution`` (20.48 m at 1 cm).
        corridor_width: Corridor and door width in metres, in [0.07, size / 2].
        clutter: Amount of clutter in [0, 1] (loops for mazes, furniture for rooms).
        resolution: Cell size in metres, in (0, corridor_width / 4].
        wall_thickness: Wall thickness in metres, in [resolution, corridor_width] (rounded to
            whole cells, at least one).
        robot_radius: Body radius of the robot the world is for (m), > 0 and such that the
            disc of the guarantees fits the corridors: ``2 * (robot_radius +
            GENERATOR_MARGIN) < corridor_width``. The env passes its ``robot.radius``.

    Returns:
        A world named ``f"{kind}-{size}m"`` with the resolved kind.

    Raises:
        ValueError: For impossible parameters (naming the parameter and its valid range).
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    if kind not in _GENERATOR_KINDS:
        raise ValueError(
            f"kind must be one of {', '.join(map(repr, _GENERATOR_KINDS))}; got {kind!r}"
        )
    size = _finite_float(size, "size")
    if size <= 0.0:
        raise ValueError(f"size must be > 0 (metres), got {size!r}")
    corridor_width = _finite_float(corridor_width, "corridor_width")
    if not MIN_CORRIDOR_WIDTH <= corridor_width <= size / 2:
        raise ValueError(
            f"corridor_width must be in [{MIN_CORRIDOR_WIDTH}, size/2 = {size / 2:g}] m (the "
            f"robot is a 55 mm disc), got {corridor_width!r}"
        )
    robot_radius = _finite_float(robot_radius, "robot_radius")
    disc = robot_radius + GENERATOR_MARGIN
    if not (0.0 < robot_radius and 2.0 * disc < corridor_width):
        raise ValueError(
            f"robot_radius must be > 0 and leave 2 * (robot_radius + GENERATOR_MARGIN) < "
            f"corridor_width = {corridor_width:g} m, i.e. be in (0, "
            f"{corridor_width / 2 - GENERATOR_MARGIN:g}) m; got {robot_radius!r}"
        )
    clutter = _finite_float(clutter, "clutter")
    if not 0.0 <= clutter <= 1.0:
        raise ValueError(f"clutter must be in [0, 1], got {clutter!r}")
    resolution = _finite_float(resolution, "resolution")
    if not 0.0 < resolution <= corridor_width / 4:
        raise ValueError(
            f"resolution must be in (0, corridor_width/4 = {corridor_width / 4:g}] m, "
            f"got {resolution!r}"
        )
    wall_thickness = _finite_float(wall_thickness, "wall_thickness")
    if not resolution <= wall_thickness <= corridor_width:
        raise ValueError(
            f"wall_thickness must be in [resolution, corridor_width] = [{resolution:g}, "
            f"{corridor_width:g}] m, got {wall_thickness!r}"
        )

    n = int(round(size / resolution))
    if n * n > MAX_WORLD_CELLS:
        side = math.isqrt(MAX_WORLD_CELLS)
        raise ValueError(
            f"size {size:g} m at resolution {resolution:g} m is {n} x {n} cells; at most "
            f"{side} x {side} = {MAX_WORLD_CELLS:,} are supported, so size <= "
            f"{side * resolution:g} m at this resolution"
        )
    if kind == "mixed":
        kind = ("maze", "rooms")[int(rng.integers(2))]
    wall = max(1, int(round(wall_thickness / resolution)))
    corridor = int(math.ceil(corridor_width / resolution - 1e-9))
    if n < corridor + 2 * wall:
        raise ValueError(
            f"size {size:g} m is too small for one corridor of {corridor_width:g} m between walls "
            f"of {wall_thickness:g} m"
        )
    if kind == "maze":
        occ = _generate_maze(rng, n, corridor, wall, clutter)
    else:
        occ = _generate_rooms(rng, n, corridor, wall, clutter, resolution)

    need = disc + START_CLEARANCE
    lattice = _lattice_clearance(occ, resolution)
    centres = lattice[1::2, 1::2]
    candidates = np.flatnonzero(centres > need)
    if candidates.size > 0:
        index = int(candidates[int(rng.integers(candidates.size))])
        row, col = divmod(index, n)
        x, y = (col + 0.5) * resolution, (row + 0.5) * resolution
    else:  # only possible for corridors of an even cell count close to the minimum width
        points = np.flatnonzero(lattice > need)
        if points.size == 0:
            raise ValueError(
                f"corridor_width {corridor_width:g} m at resolution {resolution:g} m leaves no "
                f"start pose with {START_CLEARANCE} m clearance for a robot of radius "
                f"{robot_radius} m (+ {GENERATOR_MARGIN} m); use a wider corridor or a finer "
                "resolution"
            )
        index = int(points[int(rng.integers(points.size))])
        prow, pcol = divmod(index, lattice.shape[1])
        x, y = 0.5 * pcol * resolution, 0.5 * prow * resolution
    theta = float(rng.uniform(-math.pi, math.pi))
    world = World(f"{kind}-{size}m", occ, resolution, (0.0, 0.0), (x, y, theta))
    _check_generated(world, disc)
    return world


def _check_generated(world: World, disc: float) -> None:
    """Verifies the generator's guarantees for a disc of radius ``disc``; a failure here is a
    bug in the generator."""
    occ = world.occupied
    assert world.start_pose is not None
    x, y, _ = world.start_pose
    closed = bool(occ[0].all() and occ[-1].all() and occ[:, 0].all() and occ[:, -1].all())
    fits = world.is_pose_free(x, y, disc + START_CLEARANCE)
    reach = world.reachable_free((x, y), disc)
    cfree = world._config_free(disc)
    dist = ndimage.distance_transform_edt(~cfree) * world.resolution
    coverable = (dist <= disc + world.resolution * (1.0 + 1e-9)) & ~occ
    ratio = reach.sum() / max(int(coverable.sum()), 1)
    if not (closed and fits and ratio >= 0.9):
        raise RuntimeError(
            f"generated world {world.name!r} violates its guarantees (closed wall {closed}, "
            f"start fits {fits}, reachable share {ratio:.3f}); please report this as a bug"
        )


def _generate_maze(
    rng: np.random.Generator, n: int, corridor: int, wall: int, clutter: float
) -> BoolArray:
    """Perfect maze plus random loops; sizes in cells."""
    count = (n - wall) // (corridor + wall)
    extra = n - (count * (corridor + wall) + wall)
    widths = [corridor + extra // count + (1 if i < extra % count else 0) for i in range(count)]
    starts = [wall]
    for w in widths[:-1]:
        starts.append(starts[-1] + w + wall)

    occ = np.ones((n, n), dtype=bool)
    for i in range(count):
        for j in range(count):
            occ[starts[i] : starts[i] + widths[i], starts[j] : starts[j] + widths[j]] = False

    def carve(a: tuple[int, int], b: tuple[int, int]) -> None:
        (i0, j0), (i1, j1) = sorted((a, b))
        if i0 == i1:  # horizontal neighbours: the wall strip between columns j0 and j1
            occ[starts[i0] : starts[i0] + widths[i0], starts[j0] + widths[j0] : starts[j1]] = False
        else:
            occ[starts[i0] + widths[i0] : starts[i1], starts[j0] : starts[j0] + widths[j0]] = False

    visited = np.zeros((count, count), dtype=bool)
    first = (int(rng.integers(count)), int(rng.integers(count)))
    visited[first] = True
    stack = [first]
    opened: set[tuple[tuple[int, int], tuple[int, int]]] = set()
    while stack:
        i, j = stack[-1]
        options = [
            (i + di, j + dj)
            for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))
            if 0 <= i + di < count and 0 <= j + dj < count and not visited[i + di, j + dj]
        ]
        if not options:
            stack.pop()
            continue
        nxt = options[int(rng.integers(len(options)))]
        visited[nxt] = True
        carve((i, j), nxt)
        opened.add((min((i, j), nxt), max((i, j), nxt)))
        stack.append(nxt)

    p_loop = clutter * 0.3
    for i in range(count):
        for j in range(count):
            for nxt in ((i + 1, j), (i, j + 1)):
                if nxt[0] < count and nxt[1] < count and ((i, j), nxt) not in opened:
                    if rng.random() < p_loop:
                        carve((i, j), nxt)

    # Drop wall posts left standing alone once all four walls around them are gone.
    for i in range(count - 1):
        for j in range(count - 1):
            r0, r1 = starts[i] + widths[i], starts[i + 1]
            c0, c1 = starts[j] + widths[j], starts[j + 1]
            if not (occ[r0, c0 - 1] or occ[r0, c1] or occ[r0 - 1, c0] or occ[r1, c0]):
                occ[r0:r1, c0:c1] = False
    return occ


def _door_offset(rng: np.random.Generator, length: int, door: int, min_stub: int) -> int:
    """Door start along a wall of ``length`` cells; the wall pieces left are 0 or >= min_stub."""
    options = [
        a
        for a in range(length - door + 1)
        if (a == 0 or a >= min_stub) and (length - door - a == 0 or length - door - a >= min_stub)
    ]
    return options[int(rng.integers(len(options)))]


def _generate_rooms(
    rng: np.random.Generator, n: int, corridor: int, wall: int, clutter: float, resolution: float
) -> BoolArray:
    """Recursive division into rooms with doors, plus furniture; sizes in cells."""
    occ = np.zeros((n, n), dtype=bool)
    occ[:wall, :] = occ[-wall:, :] = True
    occ[:, :wall] = occ[:, -wall:] = True
    doors = np.zeros((n, n), dtype=bool)
    min_room = 2 * corridor

    def door_free(rows: slice, cols: slice) -> bool:
        return not doors[rows, cols].any()

    regions = [(wall, n - wall, wall, n - wall)]  # (r0, r1, c0, c1), free interior, half-open
    while regions:
        r0, r1, c0, c1 = regions.pop()
        h, w = r1 - r0, c1 - c0
        if max(h, w) < 3 * min_room and rng.random() < 0.25:
            continue  # leave some rooms larger than strictly needed
        # Candidate split positions for a vertical wall (columns) and a horizontal one (rows);
        # a wall must not end in a door of the walls around the region.
        vertical = [
            p
            for p in range(c0 + min_room, c1 - min_room - wall + 1)
            if door_free(slice(r0 - wall, r0), slice(p, p + wall))
            and door_free(slice(r1, r1 + wall), slice(p, p + wall))
        ]
        horizontal = [
            p
            for p in range(r0 + min_room, r1 - min_room - wall + 1)
            if door_free(slice(p, p + wall), slice(c0 - wall, c0))
            and door_free(slice(p, p + wall), slice(c1, c1 + wall))
        ]
        if not vertical and not horizontal:
            continue
        if vertical and horizontal:
            split_vertical = w > h if w != h else bool(rng.integers(2))
        else:
            split_vertical = bool(vertical)
        door = corridor + int(rng.integers(corridor // 2 + 1))
        if split_vertical:
            p = vertical[int(rng.integers(len(vertical)))]
            occ[r0:r1, p : p + wall] = True
            door = min(door, h)
            d = r0 + _door_offset(rng, h, door, corridor // 2)
            occ[d : d + door, p : p + wall] = False
            doors[d : d + door, p : p + wall] = True
            regions += [(r0, r1, c0, p), (r0, r1, p + wall, c1)]
        else:
            p = horizontal[int(rng.integers(len(horizontal)))]
            occ[p : p + wall, c0:c1] = True
            door = min(door, w)
            d = c0 + _door_offset(rng, w, door, corridor // 2)
            occ[p : p + wall, d : d + door] = False
            doors[p : p + wall, d : d + door] = True
            regions += [(r0, p, c0, c1), (p + wall, r1, c0, c1)]

    # Furniture: free-standing blocks with at least one corridor width of free space around.
    side_min = max(1, int(round(0.04 / resolution)))
    side_max = max(side_min, int(round(0.08 / resolution)))
    area = (n * resolution) ** 2
    blocks = int(round(clutter * 20.0 * area))
    for _ in range(blocks):
        for _attempt in range(30):
            bh = int(rng.integers(side_min, side_max + 1))
            bw = int(rng.integers(side_min, side_max + 1))
            lo = wall + corridor
            hi_r = n - wall - corridor - bh
            hi_c = n - wall - corridor - bw
            if hi_r < lo or hi_c < lo:
                break
            r = int(rng.integers(lo, hi_r + 1))
            c = int(rng.integers(lo, hi_c + 1))
            if not occ[r - corridor : r + bh + corridor, c - corridor : c + bw + corridor].any():
                occ[r : r + bh, c : c + bw] = True
                break
    return occ

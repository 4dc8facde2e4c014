"""Ground-truth worlds for the exploration environment.

A :class:`World` is a boolean occupancy grid in metres (row 0 at the bottom, ``True`` = obstacle)
with helpers the simulator needs: merged obstacle rectangles for the physics engine, the
configuration space of a disc robot, the free space the robot's body can reach, and collision-free
pose sampling.

Worlds come from three sources:

* the built-ins :data:`BUILTIN_WORLDS` (``open``, ``maze``, ``office``, ``tiny``), modelled on the
  paper's test environments (1 m x 1 m open area, 1.5 m x 1.5 m maze and office);
* :func:`generate_world`, random mazes and room layouts, deterministic given the generator;
* ROS ``map_server`` maps (a YAML file plus a PGM/PNG image), read by :func:`load_ros_map` and
  written by :func:`save_ros_map`.

Distances are exact for the grid geometry: each occupied cell is a closed square of side
``resolution``, and the outside of the map counts as occupied.
"""

from __future__ import annotations

import functools
import math
import os
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np
import numpy.typing as npt
import yaml
from scipy import ndimage

__all__ = [
    "BUILTIN_WORLDS",
    "World",
    "builtin_world",
    "generate_world",
    "load_ros_map",
    "load_world",
    "read_ros_map",
    "save_ros_map",
]

BoolArray = npt.NDArray[np.bool_]
FloatArray = npt.NDArray[np.float64]

BUILTIN_WORLDS: tuple[str, ...] = ("open", "maze", "office", "tiny")
"""Names accepted by :func:`builtin_world` and :func:`load_world`."""

#: Radius of the simulated robot's bounding disc (Webots Khepera1), used for generator guarantees.
ROBOT_RADIUS = 0.0285
#: Extra clearance around the start pose of generated worlds.
START_CLEARANCE = 0.005
#: Narrowest corridor the generator accepts (the robot is a 55 mm disc).
MIN_CORRIDOR_WIDTH = 0.07

_GENERATOR_KINDS = ("maze", "rooms", "mixed")
_ROS_MODES = ("trinary", "scale", "raw")
_PIXEL_OCCUPIED = 0
_PIXEL_FREE = 254
_PIXEL_UNKNOWN = 205
_CACHE_LIMIT = 32


# --------------------------------------------------------------------------------------------
# Small validation helpers
# --------------------------------------------------------------------------------------------


def _is_real(value: object) -> bool:
    """Whether ``value`` is a real number (bools excluded)."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
    )


def _finite_float(value: object, what: str) -> float:
    """Returns ``value`` as a finite float or raises ValueError naming ``what``."""
    if not _is_real(value) or not math.isfinite(float(value)):  # type: ignore[arg-type]
        raise ValueError(f"{what} must be a finite number, got {value!r}")
    return float(value)  # type: ignore[arg-type]


def _check_radius(radius: float, what: str = "radius") -> float:
    """Validates a robot radius or clearance (finite, >= 0) and returns it as float."""
    value = _finite_float(radius, what)
    if value < 0.0:
        raise ValueError(f"{what} must be >= 0 (metres), got {value!r}")
    return value


# --------------------------------------------------------------------------------------------
# Exact clearance on the grid
# --------------------------------------------------------------------------------------------


def _lattice_clearance(occupied: BoolArray, resolution: float) -> FloatArray:
    """Exact distance from half-cell lattice points to the nearest obstacle.

    Obstacles are the closed squares of the occupied cells plus everything outside the map. The
    nearest obstacle point seen from a cell centre, corner or edge midpoint is itself a corner or
    an edge midpoint of an occupied square, so a Euclidean distance transform on the lattice of
    half-cell points is exact there.

    Args:
        occupied: Bool grid (rows, cols), row 0 at the bottom.
        resolution: Cell size in metres.

    Returns:
        Array (2 * rows + 1, 2 * cols + 1); entry (2 * i + 1, 2 * j + 1) is the clearance of the
        centre of cell (i, j), even indices are cell corners and edges. Metres.
    """
    padded = np.pad(occupied, 1, constant_values=True)
    lattice = np.zeros((2 * padded.shape[0] + 1, 2 * padded.shape[1] + 1), dtype=bool)
    lattice[1::2, 1::2] = padded
    lattice = ndimage.binary_dilation(lattice, structure=np.ones((3, 3), dtype=bool))
    dist = ndimage.distance_transform_edt(~lattice)
    return np.asarray(dist[2:-2, 2:-2], dtype=np.float64) * (0.5 * resolution)


def _readonly(array: npt.NDArray[Any]) -> npt.NDArray[Any]:
    array.flags.writeable = False
    return array


# --------------------------------------------------------------------------------------------
# World
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class World:
    """A static 2-D world: an occupancy grid in metres.

    Attributes:
        name: Human-readable name.
        occupied: Bool array (rows, cols); row 0 is the bottom (y = ``origin[1]``), ``True`` is
            an obstacle. Unknown pixels of a ROS map count as occupied. Stored as a read-only copy.
        resolution: Cell size in metres.
        origin: World (x, y) of the lower-left corner of cell (0, 0), metres.
        start_pose: Fixed start pose (x, y, theta) in metres / radians, or ``None`` to draw one.

    Raises:
        ValueError: If a field is invalid (the message names the field and what is valid).
    """

    name: str
    occupied: BoolArray
    resolution: float
    origin: tuple[float, float]
    start_pose: tuple[float, float, float] | None = None
    _cache: dict[Any, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise ValueError(f"World.name must be a str, got {self.name!r}")
        occ = np.asarray(self.occupied)
        if occ.dtype != np.bool_:
            raise ValueError(f"World.occupied must be a bool array, got dtype {occ.dtype}")
        if occ.ndim != 2 or min(occ.shape) < 3:
            raise ValueError(
                f"World.occupied must be 2-D with both sides >= 3 cells, got shape {occ.shape}"
            )
        object.__setattr__(self, "occupied", _readonly(occ.copy()))
        res = self.resolution
        if not _is_real(res) or not math.isfinite(float(res)) or float(res) <= 0.0:
            raise ValueError(f"World.resolution must be a finite number > 0 (m/cell), got {res!r}")
        object.__setattr__(self, "resolution", float(res))
        origin = self.origin
        if (
            not isinstance(origin, (Sequence, np.ndarray))
            or len(origin) != 2
            or not all(_is_real(v) and math.isfinite(float(v)) for v in origin)
        ):
            raise ValueError(f"World.origin must be two finite numbers (x, y), got {origin!r}")
        object.__setattr__(self, "origin", (float(origin[0]), float(origin[1])))
        pose = self.start_pose
        if pose is not None:
            if (
                not isinstance(pose, (Sequence, np.ndarray))
                or len(pose) != 3
                or not all(_is_real(v) and math.isfinite(float(v)) for v in pose)
            ):
                raise ValueError(
                    f"World.start_pose must be None or three finite numbers (x, y, theta), "
                    f"got {pose!r}"
                )
            object.__setattr__(self, "start_pose", (float(pose[0]), float(pose[1]), float(pose[2])))

    # -- identity --------------------------------------------------------------------------

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, World):
            return NotImplemented
        return (
            self.name == other.name
            and self.resolution == other.resolution
            and self.origin == other.origin
            and self.start_pose == other.start_pose
            and np.array_equal(self.occupied, other.occupied)
        )

    def __hash__(self) -> int:
        return hash((self.name, self.occupied.shape, self.resolution, self.origin, self.start_pose))

    def __reduce__(self) -> tuple[Any, ...]:
        # Rebuild through __init__ so the array is read-only again and caches start empty.
        return (World, (self.name, self.occupied, self.resolution, self.origin, self.start_pose))

    # -- geometry --------------------------------------------------------------------------

    @property
    def shape(self) -> tuple[int, int]:
        """Grid shape (rows, cols)."""
        rows, cols = self.occupied.shape
        return int(rows), int(cols)

    @property
    def width(self) -> float:
        """Extent along x in metres."""
        return self.shape[1] * self.resolution

    @property
    def height(self) -> float:
        """Extent along y in metres."""
        return self.shape[0] * self.resolution

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """Map extent (xmin, ymin, xmax, ymax) in metres."""
        x0, y0 = self.origin
        return x0, y0, x0 + self.width, y0 + self.height

    def world_to_cell(self, x: float, y: float) -> tuple[int, int]:
        """Cell (row, col) containing the point (x, y); may be out of range.

        Args:
            x: World x in metres.
            y: World y in metres.

        Returns:
            (row, col) indices.
        """
        row = math.floor((y - self.origin[1]) / self.resolution)
        col = math.floor((x - self.origin[0]) / self.resolution)
        return int(row), int(col)

    def cell_to_world(self, row: int, col: int) -> tuple[float, float]:
        """World (x, y) of the centre of cell (row, col), metres."""
        return (
            self.origin[0] + (col + 0.5) * self.resolution,
            self.origin[1] + (row + 0.5) * self.resolution,
        )

    def rectangles(self) -> list[tuple[float, float, float, float]]:
        """Occupied cells merged into axis-aligned rectangles.

        Greedy maximal rectangles: rows are scanned bottom-up; each maximal run of not yet covered
        occupied cells grows upward while the row above holds exactly the same run. The rectangles
        are disjoint and their union is exactly the occupied mask, so a straight wall is one
        rectangle. Computed once per world.

        Returns:
            List of (xmin, ymin, xmax, ymax) in metres.
        """
        if "rectangles" not in self._cache:
            x0, y0 = self.origin
            res = self.resolution
            self._cache["rectangles"] = tuple(
                (x0 + c0 * res, y0 + r0 * res, x0 + c1 * res, y0 + r1 * res)
                for r0, r1, c0, c1 in _merge_rectangles(self.occupied)
            )
        return list(self._cache["rectangles"])

    def clearance_map(self) -> FloatArray:
        """Distance from each cell centre to the nearest obstacle, metres.

        Obstacles are the occupied cells' squares and the outside of the map; occupied cells get 0.
        The values are exact for the grid geometry (not centre-to-centre distances).

        Returns:
            Float array (rows, cols), a fresh copy.
        """
        return self._clearance().copy()

    def _clearance(self) -> FloatArray:
        if "clearance" not in self._cache:
            lattice = _lattice_clearance(self.occupied, self.resolution)
            self._cache["clearance"] = _readonly(np.ascontiguousarray(lattice[1::2, 1::2]))
        result: FloatArray = self._cache["clearance"]
        return result

    def _cached(self, key: tuple[Any, ...], compute: Callable[[], Any]) -> Any:
        cache = self._cache.setdefault("lru", {})
        if key not in cache:
            if len(cache) >= _CACHE_LIMIT:
                cache.pop(next(iter(cache)))
            cache[key] = compute()
        return cache[key]

    def _config_free(self, radius: float) -> BoolArray:
        result: BoolArray = self._cached(
            ("cfree", radius), lambda: _readonly(self._clearance() > radius)
        )
        return result

    def configuration_free(self, radius: float) -> BoolArray:
        """Cells where a disc robot of ``radius`` centred on the cell centre touches nothing.

        A cell is configuration-free when its centre is at a distance > ``radius`` from every
        occupied cell (its square) and from the outside of the map.

        Args:
            radius: Robot radius in metres (>= 0).

        Returns:
            Bool array (rows, cols), a fresh copy.
        """
        return self._config_free(_check_radius(radius)).copy()

    def reachable_free(self, start_xy: tuple[float, float], radius: float) -> BoolArray:
        """Free cells that the robot's body can cover starting from ``start_xy``.

        Takes the 8-connected component of :meth:`configuration_free` containing the start cell
        and dilates it by ``radius`` plus one cell (the configuration space is sampled at cell
        centres only, so without the extra cell the cells along a wall would never count even
        though the body reaches them), then keeps only free cells. If the start cell's centre is
        not configuration-free but the exact start point is (it lies near a cell edge), the
        nearest configuration-free neighbouring cell is used.

        Args:
            start_xy: Robot centre (x, y) in metres.
            radius: Robot radius in metres.

        Returns:
            Bool array (rows, cols), a fresh copy.

        Raises:
            ValueError: If the robot does not fit at the start point.
        """
        radius = _check_radius(radius)
        x, y = float(start_xy[0]), float(start_xy[1])
        cfree = self._config_free(radius)
        labels: npt.NDArray[np.int32] = self._cached(("labels", radius), lambda: _label8(cfree))
        row, col = self.world_to_cell(x, y)
        rows, cols = self.shape
        label = 0
        if 0 <= row < rows and 0 <= col < cols and cfree[row, col]:
            label = int(labels[row, col])
        elif self.is_pose_free(x, y, radius):
            best = math.inf
            for r in range(max(row - 1, 0), min(row + 2, rows)):
                for c in range(max(col - 1, 0), min(col + 2, cols)):
                    cx, cy = self.cell_to_world(r, c)
                    d = math.hypot(cx - x, cy - y)
                    if cfree[r, c] and d < best:
                        best, label = d, int(labels[r, c])
        if label == 0:
            raise ValueError(
                f"start point ({x:g}, {y:g}) in world {self.name!r} is not collision free for a "
                f"robot of radius {radius:g} m (clearance there "
                f"{self._point_clearance(x, y, radius + self.resolution):.4f} m)"
            )

        def compute() -> BoolArray:
            component = labels == label
            dist = ndimage.distance_transform_edt(~component) * self.resolution
            return _readonly((dist <= radius + self.resolution * (1.0 + 1e-9)) & ~self.occupied)

        result: BoolArray = self._cached(("reach", radius, label), compute)
        return result.copy()

    def _point_clearance(self, x: float, y: float, search: float) -> float:
        """Exact distance from (x, y) to the nearest obstacle, capped near ``search``.

        Returns the true clearance when it is <= ``search``; otherwise a value > ``search``.
        """
        xmin, ymin, xmax, ymax = self.bounds
        best = min(x - xmin, xmax - x, y - ymin, ymax - y)
        if best <= 0.0:
            return 0.0
        reach = min(best, search)
        res = self.resolution
        rows, cols = self.shape
        r0 = max(math.floor((y - reach - self.origin[1]) / res), 0)
        r1 = min(math.floor((y + reach - self.origin[1]) / res), rows - 1)
        c0 = max(math.floor((x - reach - self.origin[0]) / res), 0)
        c1 = min(math.floor((x + reach - self.origin[0]) / res), cols - 1)
        if r0 > r1 or c0 > c1:
            return best
        rr, cc = np.nonzero(self.occupied[r0 : r1 + 1, c0 : c1 + 1])
        if rr.size == 0:
            return best
        left = self.origin[0] + (cc + c0) * res
        bottom = self.origin[1] + (rr + r0) * res
        dx = np.maximum(np.maximum(left - x, x - (left + res)), 0.0)
        dy = np.maximum(np.maximum(bottom - y, y - (bottom + res)), 0.0)
        return min(best, float(np.sqrt(dx * dx + dy * dy).min()))

    def is_pose_free(self, x: float, y: float, radius: float) -> bool:
        """Whether a disc of ``radius`` centred at (x, y) overlaps no obstacle and no map edge.

        Exact for the grid geometry: free means the distance to every occupied square and to the
        outside of the map is > ``radius``.

        Args:
            x: Centre x in metres.
            y: Centre y in metres.
            radius: Disc radius in metres (>= 0).
        """
        radius = _check_radius(radius)
        if not (math.isfinite(x) and math.isfinite(y)):
            return False
        return self._point_clearance(float(x), float(y), radius) > radius

    def validate_start(self, radius: float) -> None:
        """Checks that the fixed start pose (if any) is collision free.

        Args:
            radius: Robot radius in metres.

        Raises:
            ValueError: If ``start_pose`` is set and a disc of ``radius`` there overlaps an
                obstacle or the map edge.
        """
        radius = _check_radius(radius)
        if self.start_pose is None:
            return
        x, y, theta = self.start_pose
        if not self.is_pose_free(x, y, radius):
            clearance = self._point_clearance(x, y, radius)
            raise ValueError(
                f"start pose ({x:g}, {y:g}, {theta:g}) of world {self.name!r} is not collision "
                f"free for a robot of radius {radius:g} m: it overlaps an obstacle or the map "
                f"edge (clearance {clearance:.4f} m)"
            )

    def sample_free_pose(
        self, rng: np.random.Generator, radius: float, clearance: float = 0.0
    ) -> tuple[float, float, float]:
        """Draws a collision-free pose uniformly over the configuration-free cells.

        A cell of ``configuration_free(radius + clearance)`` is drawn uniformly, the position is
        jittered uniformly within the cell (kept only if still free, else the cell centre is used),
        and theta is uniform in [-pi, pi).

        Args:
            rng: Random generator (the only source of randomness).
            radius: Robot radius in metres.
            clearance: Extra free margin around the robot in metres.

        Returns:
            (x, y, theta).

        Raises:
            ValueError: If no cell has enough clearance.
        """
        radius = _check_radius(radius)
        clearance = _check_radius(clearance, "clearance")
        need = radius + clearance
        cells = self._cached(
            ("cells", need), lambda: _readonly(np.flatnonzero(self._config_free(need)))
        )
        if cells.size == 0:
            extra = f" with {clearance:g} m extra clearance" if clearance > 0 else ""
            raise ValueError(
                f"robot of radius {radius:g} m{extra} does not fit anywhere in world "
                f"{self.name!r} (largest free clearance {float(self._clearance().max()):.3f} m)"
            )
        index = int(cells[int(rng.integers(cells.size))])
        row, col = divmod(index, self.shape[1])
        cx, cy = self.cell_to_world(row, col)
        half = 0.5 * self.resolution
        jx = cx + float(rng.uniform(-half, half))
        jy = cy + float(rng.uniform(-half, half))
        x, y = (jx, jy) if self.is_pose_free(jx, jy, need) else (cx, cy)
        theta = float(rng.uniform(-math.pi, math.pi))
        return x, y, theta


def _label8(mask: BoolArray) -> npt.NDArray[np.int32]:
    labels, _ = ndimage.label(mask, structure=np.ones((3, 3), dtype=bool))
    return _readonly(np.asarray(labels, dtype=np.int32))


def _merge_rectangles(occupied: BoolArray) -> list[tuple[int, int, int, int]]:
    """Greedy rectangle cover of a bool mask.

    Returns:
        Disjoint (row0, row1, col0, col1) half-open cell ranges whose union is the mask.
    """
    rows, cols = occupied.shape
    avail = np.array(occupied, dtype=bool)
    rects: list[tuple[int, int, int, int]] = []
    for r in range(rows):
        line = avail[r]
        if not line.any():
            continue
        edges = np.flatnonzero(np.diff(np.concatenate(([0], line.astype(np.int8), [0]))))
        for c0, c1 in zip(edges[0::2].tolist(), edges[1::2].tolist(), strict=True):
            r1 = r + 1
            while (
                r1 < rows
                and avail[r1, c0:c1].all()
                and (c0 == 0 or not avail[r1, c0 - 1])
                and (c1 == cols or not avail[r1, c1])
            ):
                r1 += 1
            avail[r:r1, c0:c1] = False
            rects.append((r, r1, c0, c1))
    return rects


# --------------------------------------------------------------------------------------------
# Built-in worlds
# --------------------------------------------------------------------------------------------

_RES = 0.01
_WALL = 2  # cells (2 cm)

# Maze: 8 x 8 lattice, drawn top row first. Odd rows/columns are corridors, even ones walls.
_MAZE_ASCII = (
    "#################",
    "# #     #       #",
    "# ### # # ##### #",
    "# #   # # #   # #",
    "# # ### # # # # #",
    "#   # # #   #   #",
    "##### # ### ### #",
    "#     #     #   #",
    "##### ####### ###",
    "#           #   #",
    "# ### ##### ### #",
    "# #   #     #   #",
    "# # # ####### ###",
    "#   # #     # # #",
    "# ### # ### # # #",
    "#   #     #     #",
    "#################",
)
# Corridor widths (cells), left to right and bottom to top: 8 corridors + 9 walls of 2 = 150.
_MAZE_CORRIDORS = (17, 16, 17, 16, 17, 16, 17, 16)


def _box_world(n: int) -> BoolArray:
    occ = np.zeros((n, n), dtype=bool)
    occ[:_WALL, :] = occ[-_WALL:, :] = True
    occ[:, :_WALL] = occ[:, -_WALL:] = True
    return occ


def _fill(occ: BoolArray, boxes: Sequence[tuple[int, int, int, int]]) -> None:
    """Marks boxes given as (x0, y0, x1, y1) in cells (half-open)."""
    for x0, y0, x1, y1 in boxes:
        occ[y0:y1, x0:x1] = True


def _ascii_grid(lines: Sequence[str], corridors: Sequence[int]) -> BoolArray:
    """Rasterises a '#'/' ' lattice drawing (top line first) with 2-cell walls."""
    spans = []
    for k in range(len(lines)):
        spans.append(_WALL if k % 2 == 0 else corridors[k // 2])
    edges = np.concatenate(([0], np.cumsum(spans)))
    n = int(edges[-1])
    occ = np.zeros((n, n), dtype=bool)
    for k, line in enumerate(reversed(lines)):  # reversed: row 0 is the bottom
        for j, ch in enumerate(line):
            if ch == "#":
                occ[edges[k] : edges[k + 1], edges[j] : edges[j + 1]] = True
    return occ


def _builtin_open() -> World:
    occ = _box_world(100)
    _fill(
        occ,
        [
            (20, 22, 32, 30),  # box 12 x 8 cm
            (62, 18, 70, 26),  # pillar 8 x 8 cm
            (40, 48, 55, 58),  # box 15 x 10 cm
            (20, 70, 27, 77),  # pillar 7 x 7 cm
            (70, 66, 80, 80),  # box 10 x 14 cm
        ],
    )
    return World("open", occ, _RES, (0.0, 0.0), (0.15, 0.50, 0.0))


def _builtin_maze() -> World:
    occ = _ascii_grid(_MAZE_ASCII, _MAZE_CORRIDORS)
    # Start in the centre of the bottom-left corridor cell (2..19 cm), heading up (+y).
    return World("maze", occ, _RES, (0.0, 0.0), (0.105, 0.105, math.pi / 2))


def _builtin_office() -> World:
    occ = _box_world(150)
    # Corridor y 64..86 cm across the whole width; two rooms below, three above.
    walls = [
        (2, 62, 148, 64),  # lower corridor wall
        (2, 86, 148, 88),  # upper corridor wall
        (74, 2, 76, 62),  # between lower rooms
        (50, 88, 52, 148),  # between upper rooms 1 and 2
        (98, 88, 100, 148),  # between upper rooms 2 and 3
    ]
    _fill(occ, walls)
    doors = [
        (30, 62, 44, 64),  # lower-left room, 14 cm
        (100, 62, 114, 64),  # lower-right room, 14 cm
        (18, 86, 32, 88),  # upper-left room, 14 cm
        (68, 86, 82, 88),  # upper-middle room, 14 cm
        (120, 86, 134, 88),  # upper-right room, 14 cm
        (98, 120, 100, 133),  # upper-middle <-> upper-right, 13 cm (a loop)
    ]
    for x0, y0, x1, y1 in doors:
        occ[y0:y1, x0:x1] = False
    furniture = [
        # lower-left room (x 2..74, y 2..62)
        (10, 2, 30, 12),  # desk against the bottom wall
        (2, 35, 10, 50),  # cabinet against the left wall
        (45, 25, 51, 31),  # chair
        (59, 20, 74, 28),  # desk against the right wall
        # lower-right room (x 76..148, y 2..62)
        (100, 24, 118, 36),  # table
        (134, 2, 148, 10),  # cabinet in the corner
        (76, 30, 81, 48),  # bookshelf against the left wall
        # upper-left room (x 2..50, y 88..148)
        (10, 140, 30, 148),  # desk against the top wall
        (2, 100, 8, 112),  # cabinet against the left wall
        (30, 110, 38, 118),  # box
        # upper-middle room (x 52..98, y 88..148)
        (60, 138, 76, 148),  # desk against the top wall
        (70, 108, 80, 118),  # table
        # upper-right room (x 100..148, y 88..148)
        (142, 100, 148, 120),  # cabinet against the right wall
        (112, 140, 130, 148),  # desk against the top wall
        (112, 110, 118, 116),  # chair
        # corridor end
        (142, 78, 148, 86),  # plant in the corner
    ]
    _fill(occ, furniture)
    return World("office", occ, _RES, (0.0, 0.0), (0.10, 0.75, 0.0))


def _builtin_tiny() -> World:
    occ = _box_world(50)
    _fill(occ, [(14, 26, 22, 34), (32, 12, 38, 18)])
    return World("tiny", occ, _RES, (0.0, 0.0), (0.12, 0.12, 0.0))


_BUILDERS: dict[str, Callable[[], World]] = {
    "open": _builtin_open,
    "maze": _builtin_maze,
    "office": _builtin_office,
    "tiny": _builtin_tiny,
}


@functools.lru_cache(maxsize=8)
def builtin_world(name: str) -> World:
    """Returns a built-in world (cached; the grid is read-only).

    Args:
        name: One of :data:`BUILTIN_WORLDS`.

    Raises:
        ValueError: For an unknown name (the message lists the valid ones).
    """
    if name not in _BUILDERS:
        raise ValueError(
            f"unknown built-in world {name!r}; valid names: {', '.join(BUILTIN_WORLDS)}"
        )
    return _BUILDERS[name]()


def load_world(spec: str | os.PathLike[str]) -> World:
    """Loads a built-in world by name or a ROS map from its YAML file.

    Args:
        spec: A name from :data:`BUILTIN_WORLDS` or a path to a ROS map ``.yaml``.

    Raises:
        FileNotFoundError: If ``spec`` looks like a path and does not exist.
        ValueError: If ``spec`` is neither a built-in name nor a YAML path, or the map is bad.
    """
    if isinstance(spec, str) and spec in _BUILDERS:
        return builtin_world(spec)
    if not isinstance(spec, (str, os.PathLike)):
        raise TypeError(f"world spec must be a str or a path, got {type(spec).__name__}")
    path = Path(spec)
    valid = ", ".join(BUILTIN_WORLDS)
    if path.suffix.lower() in (".yaml", ".yml"):
        if not path.is_file():
            raise FileNotFoundError(
                f"map file {str(path)!r} not found (or not a file); give a ROS map .yaml path "
                f"or a built-in world name: {valid}"
            )
        return load_ros_map(path)
    if path.exists():
        raise ValueError(
            f"world spec {str(path)!r} is not a ROS map .yaml file; give a .yaml path or a "
            f"built-in world name: {valid}"
        )
    if len(path.parts) > 1 or path.suffix:
        raise FileNotFoundError(
            f"map file {str(path)!r} not found; give a ROS map .yaml path or a built-in world "
            f"name: {valid}"
        )
    raise ValueError(
        f"unknown world {str(spec)!r}: expected a built-in world name ({valid}) or a path to a "
        f"ROS map .yaml file"
    )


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
    :data:`START_CLEARANCE` extra clearance for a robot of radius :data:`ROBOT_RADIUS`, and all
    its free space connected for that robot.

    Args:
        rng: Random generator, the only source of randomness.
        kind: ``"maze"``, ``"rooms"`` or ``"mixed"``.
        size: Side of the square world in metres (> 0).
        corridor_width: Corridor and door width in metres, in [0.07, size / 2].
        clutter: Amount of clutter in [0, 1] (loops for mazes, furniture for rooms).
        resolution: Cell size in metres, in (0, corridor_width / 4].
        wall_thickness: Wall thickness in metres, in [resolution, corridor_width] (rounded to
            whole cells, at least one).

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

    if kind == "mixed":
        kind = ("maze", "rooms")[int(rng.integers(2))]
    n = int(round(size / resolution))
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

    need = ROBOT_RADIUS + START_CLEARANCE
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
                f"{ROBOT_RADIUS} m; use a wider corridor or a finer resolution"
            )
        index = int(points[int(rng.integers(points.size))])
        prow, pcol = divmod(index, lattice.shape[1])
        x, y = 0.5 * pcol * resolution, 0.5 * prow * resolution
    theta = float(rng.uniform(-math.pi, math.pi))
    world = World(f"{kind}-{size}m", occ, resolution, (0.0, 0.0), (x, y, theta))
    _check_generated(world)
    return world


def _check_generated(world: World) -> None:
    """Verifies the generator's guarantees; a failure here is a bug in the generator."""
    occ = world.occupied
    assert world.start_pose is not None
    x, y, _ = world.start_pose
    closed = bool(occ[0].all() and occ[-1].all() and occ[:, 0].all() and occ[:, -1].all())
    fits = world.is_pose_free(x, y, ROBOT_RADIUS + START_CLEARANCE)
    reach = world.reachable_free((x, y), ROBOT_RADIUS)
    cfree = world._config_free(ROBOT_RADIUS)
    dist = ndimage.distance_transform_edt(~cfree) * world.resolution
    coverable = (dist <= ROBOT_RADIUS + world.resolution * (1.0 + 1e-9)) & ~occ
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


# --------------------------------------------------------------------------------------------
# ROS map_server files
# --------------------------------------------------------------------------------------------


def _parse_pgm(data: bytes, name: str) -> npt.NDArray[np.uint8]:
    """Strict reader for binary (P5) and ASCII (P2) 8-bit PGM images.

    Args:
        data: File contents.
        name: Name used in error messages.

    Returns:
        uint8 array (height, width), image row 0 at the top, scaled to 0..255.

    Raises:
        ValueError: For a bad header or truncated / bad pixel data.
    """
    magic = data[:2]
    if magic not in (b"P5", b"P2"):
        got = magic.decode("latin-1")
        raise ValueError(f"map image {name}: bad PGM header: expected 'P5' or 'P2', got {got!r}")
    pos = 2
    fields: list[int] = []
    labels = ("width", "height", "maxval")
    while len(fields) < 3:
        start = pos
        while pos < len(data):  # skip whitespace and comments
            ch = data[pos : pos + 1]
            if ch.isspace():
                pos += 1
            elif ch == b"#":
                while pos < len(data) and data[pos : pos + 1] not in (b"\n", b"\r"):
                    pos += 1
            else:
                break
        if pos == start and pos < len(data):
            raise ValueError(
                f"map image {name}: bad PGM header: expected whitespace before the "
                f"{labels[len(fields)]}"
            )
        end = pos
        while end < len(data) and not data[end : end + 1].isspace() and data[end] != ord("#"):
            end += 1
        token = data[pos:end]
        if not token.isdigit():
            shown = token[:16].decode("latin-1") if token else "end of file"
            raise ValueError(
                f"map image {name}: bad PGM header: expected an integer {labels[len(fields)]}, "
                f"got {shown!r}"
            )
        fields.append(int(token))
        pos = end
    width, height, maxval = fields
    if width < 1 or height < 1:
        raise ValueError(f"map image {name}: bad PGM header: size {width} x {height}")
    if not 1 <= maxval <= 255:
        raise ValueError(
            f"map image {name}: bad PGM header: maxval {maxval} not supported (must be 1..255; "
            f"16-bit PGM is not supported)"
        )
    expected = width * height
    if magic == b"P5":
        if pos >= len(data) or not data[pos : pos + 1].isspace():
            raise ValueError(f"map image {name}: bad PGM header: no whitespace after maxval")
        raster = data[pos + 1 : pos + 1 + expected]
        if len(raster) < expected:
            raise ValueError(
                f"map image {name}: truncated PGM: expected {expected} pixels, got {len(raster)}"
            )
        values = np.frombuffer(raster, dtype=np.uint8).astype(np.int64)
    else:
        lines = data[pos:].decode("ascii", errors="replace").splitlines()
        tokens = " ".join(line.split("#", 1)[0] for line in lines).split()
        if len(tokens) < expected:
            raise ValueError(
                f"map image {name}: truncated PGM: expected {expected} pixels, got {len(tokens)}"
            )
        try:
            values = np.array([int(t) for t in tokens[:expected]], dtype=np.int64)
        except ValueError:
            raise ValueError(f"map image {name}: bad P2 pixel data (not integers)") from None
    if values.size and (values.max() > maxval or values.min() < 0):
        raise ValueError(f"map image {name}: pixel value {values.max()} exceeds maxval {maxval}")
    if maxval != 255:
        values = np.rint(values * (255.0 / maxval)).astype(np.int64)
    return values.astype(np.uint8).reshape(height, width)


def _read_image(path: Path) -> npt.NDArray[np.uint8]:
    """Reads a map image as 8-bit grey levels (row 0 = top)."""
    if not path.is_file():
        raise FileNotFoundError(f"map image {str(path)!r} not found")
    if path.suffix.lower() == ".pgm":
        return _parse_pgm(path.read_bytes(), path.name)
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as img:
            grey = img.convert("L")
            return np.array(grey, dtype=np.uint8)
    except (UnidentifiedImageError, OSError) as exc:
        raise ValueError(f"map image {path.name}: cannot read image ({exc})") from exc


def _yaml_number(meta: dict[str, Any], key: str, default: float | None, where: str) -> float:
    if key not in meta:
        if default is None:
            raise ValueError(f"{where}: missing required key {key!r}")
        return default
    value = meta[key]
    if not _is_real(value) or not math.isfinite(float(value)):
        raise ValueError(f"{where}: key {key!r} must be a finite number, got {value!r}")
    return float(value)


def read_ros_map(
    yaml_path: str | os.PathLike[str],
) -> tuple[npt.NDArray[np.int8], float, tuple[float, float]]:
    """Reads a ROS ``map_server`` map into nav_msgs/OccupancyGrid classes.

    Args:
        yaml_path: Path to the map's YAML file.

    Returns:
        (classes, resolution, origin): classes is int8 (rows, cols) with -1 unknown, 0 free and
        100 occupied, row 0 at the bottom; resolution in m/cell; origin (x, y) of the lower-left
        corner in metres.

    Raises:
        FileNotFoundError: If the YAML or the image file does not exist.
        ValueError: For malformed YAML, keys or image (the message starts with the YAML path).
    """
    path = Path(yaml_path)
    where = str(path)
    if not path.is_file():
        raise FileNotFoundError(f"map file {where!r} not found")
    try:
        meta = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ValueError(f"{where}: invalid YAML: {exc}") from exc
    except UnicodeDecodeError as exc:
        raise ValueError(f"{where}: not a text YAML file ({exc})") from exc
    if not isinstance(meta, dict):
        raise ValueError(
            f"{where}: expected a mapping with keys image, resolution, origin, ...; got "
            f"{type(meta).__name__}"
        )
    image = meta.get("image")
    if "image" not in meta:
        raise ValueError(f"{where}: missing required key 'image'")
    if not isinstance(image, str) or not image.strip():
        raise ValueError(f"{where}: key 'image' must be a non-empty file name, got {image!r}")
    resolution = _yaml_number(meta, "resolution", None, where)
    if resolution <= 0.0:
        raise ValueError(f"{where}: key 'resolution' must be > 0 (m/pixel), got {resolution!r}")
    if "origin" not in meta:
        raise ValueError(f"{where}: missing required key 'origin'")
    origin = meta["origin"]
    if (
        not isinstance(origin, (list, tuple))
        or len(origin) not in (2, 3)
        or not all(_is_real(v) and math.isfinite(float(v)) for v in origin)
    ):
        raise ValueError(
            f"{where}: key 'origin' must be a list [x, y, yaw] of finite numbers, got {origin!r}"
        )
    if len(origin) == 3 and float(origin[2]) != 0.0:
        raise ValueError(
            f"{where}: rotated maps not supported (origin yaw={float(origin[2])!r}); yaw must be 0"
        )
    negate = meta.get("negate", 0)
    if negate not in (0, 1) or not isinstance(negate, (int, bool)):
        raise ValueError(f"{where}: key 'negate' must be 0 or 1, got {negate!r}")
    occ_th = _yaml_number(meta, "occupied_thresh", 0.65, where)
    free_th = _yaml_number(meta, "free_thresh", 0.196, where)
    if not 0.0 <= free_th <= occ_th <= 1.0:
        raise ValueError(
            f"{where}: keys 'free_thresh' ({free_th!r}) and 'occupied_thresh' ({occ_th!r}) must "
            f"satisfy 0 <= free_thresh <= occupied_thresh <= 1"
        )
    mode = meta.get("mode", "trinary")
    if not isinstance(mode, str) or mode.lower() not in _ROS_MODES:
        raise ValueError(
            f"{where}: key 'mode' must be one of {', '.join(_ROS_MODES)}, got {mode!r}"
        )
    mode = mode.lower()

    image_path = Path(image)
    if not image_path.is_absolute():
        image_path = path.parent / image_path
    if not image_path.is_file():
        raise FileNotFoundError(f"{where}: map image {str(image_path)!r} not found")
    try:
        pixels = _read_image(image_path).astype(np.float64)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from exc

    if negate:
        pixels = 255.0 - pixels
    classes = np.full(pixels.shape, -1, dtype=np.int8)
    if mode == "raw":
        occupancy = pixels / 100.0
        valid = pixels <= 100.0
    else:
        occupancy = (255.0 - pixels) / 255.0
        valid = np.ones(pixels.shape, dtype=bool)
    classes[valid & (occupancy > occ_th)] = 100
    classes[valid & (occupancy < free_th)] = 0
    return classes[::-1].copy(), resolution, (float(origin[0]), float(origin[1]))


def load_ros_map(yaml_path: str | os.PathLike[str]) -> World:
    """Loads a ROS ``map_server`` map as a world (unknown cells count as occupied).

    Args:
        yaml_path: Path to the map's YAML file.

    Returns:
        A world named after the YAML file's stem, without a fixed start pose.

    Raises:
        FileNotFoundError: If the YAML or the image does not exist.
        ValueError: For a malformed map.
    """
    classes, resolution, origin = read_ros_map(yaml_path)
    if min(classes.shape) < 3:
        raise ValueError(
            f"{yaml_path}: map image must be at least 3 x 3 pixels, got {classes.shape}"
        )
    return World(Path(yaml_path).stem, classes != 0, resolution, origin)


def _write_pgm(fh: IO[bytes], pixels: npt.NDArray[np.uint8]) -> None:
    """Writes an 8-bit binary PGM (P5)."""
    height, width = pixels.shape
    fh.write(f"P5\n# occgrid_env map\n{width} {height}\n255\n".encode("ascii"))
    fh.write(np.ascontiguousarray(pixels, dtype=np.uint8).tobytes())


def _write_png(fh: IO[bytes], pixels: npt.NDArray[np.uint8]) -> None:
    """Writes an 8-bit grey PNG."""
    from PIL import Image

    Image.fromarray(np.ascontiguousarray(pixels, dtype=np.uint8)).save(fh, format="PNG")


def save_ros_map(
    yaml_path: str | os.PathLike[str],
    occupancy: npt.ArrayLike,
    resolution: float,
    origin: tuple[float, float],
    *,
    free_thresh: float = 0.25,
    occupied_thresh: float = 0.65,
    image_format: str = "pgm",
) -> None:
    """Writes a trinary ROS ``map_server`` map (YAML plus image) atomically.

    Occupancy probabilities p are classified with the given thresholds: p >= occupied_thresh is
    occupied (pixel 0), p <= free_thresh is free (254), anything else or NaN is unknown (205).
    The image goes next to the YAML with the same stem; row 0 of ``occupancy`` (the bottom) is the
    last image row. Both files are written to temporary files in the same folder and then renamed,
    so a failure never destroys an existing map.

    The YAML records thresholds that decode the written pixels back to the same classes: the
    given ones when they do, otherwise 0.196 / 0.65 (for example nav2's ``free_thresh`` of 0.25
    would read the unknown grey 205, occupancy 0.196, back as free).

    Args:
        yaml_path: Output YAML path (``.yaml`` or ``.yml``).
        occupancy: Float array (rows, cols) of probabilities in [0, 1] or NaN for unknown, or a
            bool array (True = occupied); row 0 is the bottom.
        resolution: Cell size in metres (> 0).
        origin: World (x, y) of the lower-left corner in metres.
        free_thresh: Probabilities at or below this are free.
        occupied_thresh: Probabilities at or above this are occupied.
        image_format: ``"pgm"`` (binary P5) or ``"png"``.

    Raises:
        ValueError: For invalid arguments.
        FileNotFoundError: If the target folder does not exist.
    """
    path = Path(yaml_path)
    if path.suffix.lower() not in (".yaml", ".yml"):
        raise ValueError(f"yaml_path must end in .yaml or .yml, got {str(path)!r}")
    writers = {"pgm": _write_pgm, "png": _write_png}
    if image_format not in writers:
        raise ValueError(f"image_format must be 'pgm' or 'png', got {image_format!r}")
    res = _finite_float(resolution, "resolution")
    if res <= 0.0:
        raise ValueError(f"resolution must be > 0 (m/cell), got {resolution!r}")
    if len(origin) != 2:
        raise ValueError(f"origin must be (x, y), got {origin!r}")
    ox, oy = _finite_float(origin[0], "origin x"), _finite_float(origin[1], "origin y")
    free_t = _finite_float(free_thresh, "free_thresh")
    occ_t = _finite_float(occupied_thresh, "occupied_thresh")
    if not 0.0 <= free_t < occ_t <= 1.0:
        raise ValueError(
            f"thresholds must satisfy 0 <= free_thresh < occupied_thresh <= 1, got "
            f"free_thresh={free_t!r}, occupied_thresh={occ_t!r}"
        )
    grid = np.asarray(occupancy)
    if grid.ndim != 2 or min(grid.shape) < 1:
        raise ValueError(f"occupancy must be a non-empty 2-D array, got shape {grid.shape}")
    if grid.dtype == np.bool_:
        pixels = np.where(grid, _PIXEL_OCCUPIED, _PIXEL_FREE).astype(np.uint8)
    elif np.issubdtype(grid.dtype, np.number):
        prob = grid.astype(np.float64)
        known = ~np.isnan(prob)
        if known.any() and not (
            np.isfinite(prob[known]).all() and prob[known].min() >= 0 and prob[known].max() <= 1
        ):
            raise ValueError(
                "occupancy values must be probabilities in [0, 1] or NaN (unknown); got range "
                f"[{np.nanmin(prob)!r}, {np.nanmax(prob)!r}] (for a nav_msgs-style int8 grid "
                "pass grid / 100 with -1 replaced by NaN)"
            )
        pixels = np.full(prob.shape, _PIXEL_UNKNOWN, dtype=np.uint8)
        with np.errstate(invalid="ignore"):
            pixels[prob >= occ_t] = _PIXEL_OCCUPIED
            pixels[prob <= free_t] = _PIXEL_FREE
    else:
        raise ValueError(f"occupancy must be a float or bool array, got dtype {grid.dtype}")
    pixels = np.ascontiguousarray(pixels[::-1])

    unknown_occ = (255 - _PIXEL_UNKNOWN) / 255.0
    free_occ = (255 - _PIXEL_FREE) / 255.0
    yaml_free = free_t if free_occ < free_t <= unknown_occ else 0.196
    yaml_occ = occ_t if unknown_occ <= occ_t < 1.0 else 0.65
    image_path = path.with_name(f"{path.stem}.{image_format}")
    meta = {
        "image": image_path.name,
        "mode": "trinary",
        "resolution": res,
        "origin": [ox, oy, 0.0],
        "negate": 0,
        "occupied_thresh": yaml_occ,
        "free_thresh": yaml_free,
    }
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise FileNotFoundError(f"folder {str(folder)!r} for map {str(path)!r} does not exist")

    temps: list[str] = []
    try:
        fd, tmp_image = tempfile.mkstemp(dir=folder, prefix=f".{image_path.name}.", suffix=".tmp")
        temps.append(tmp_image)
        with os.fdopen(fd, "wb") as fh:
            writers[image_format](fh, pixels)
        fd, tmp_yaml = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=".tmp")
        temps.append(tmp_yaml)
        with os.fdopen(fd, "w", encoding="utf-8") as fh_text:
            yaml.safe_dump(meta, fh_text, sort_keys=False, default_flow_style=None)
        for tmp in temps:
            os.chmod(tmp, 0o644)
        os.replace(tmp_image, image_path)
        temps.remove(tmp_image)
        os.replace(tmp_yaml, path)
        temps.remove(tmp_yaml)
    finally:
        for tmp in temps:
            try:
                os.unlink(tmp)
            except OSError:
                pass

"""The :class:`World` type: a ground-truth occupancy grid in metres and its geometry.

A :class:`World` is a boolean occupancy grid in metres (row 0 at the bottom, ``True`` = obstacle)
with helpers the simulator needs: merged obstacle rectangles for the physics engine, the
configuration space of a disc robot, the free space the robot's body can reach, and collision-free
pose sampling.

Distances are exact for the grid geometry: each occupied cell is a closed square of side
``resolution``, and the outside of the map counts as occupied.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import ndimage

BoolArray = npt.NDArray[np.bool_]
FloatArray = npt.NDArray[np.float64]

_CACHE_LIMIT = 32

#: Most cells a world may have: 2048 x 2048 (a 20.48 m square at 1 cm, a 102 m one at 5 cm).
#: The world's geometry (exact clearance on a lattice of 4x the cells, reachable space,
#: labels) takes about 200 bytes per cell: generating a 20 m maze peaked at 0.8 GB. Beyond
#: the cap, maps, worlds and generated layouts are refused at once, not after memory runs out.
MAX_WORLD_CELLS = 2048 * 2048
_CAP_HINT = "use a coarser resolution or a smaller area (see worlds.MAX_WORLD_CELLS)"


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
        if occ.size > MAX_WORLD_CELLS:
            raise ValueError(
                f"World.occupied has {occ.shape[0]} x {occ.shape[1]} = {occ.size:,} cells; at "
                f"most {MAX_WORLD_CELLS:,} (2048 x 2048) are supported: {_CAP_HINT}"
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

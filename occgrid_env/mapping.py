"""The occupancy grid: the paper's inverse sensor model, Bayes rule eq. (1) and decay gamma.

:class:`OccupancyGrid` keeps log-odds ``L`` per cell. A reading with inverse-model
probability ``p = p(occ | s)`` updates a cell by eq. (1) in log-odds form::

    L_T = L_(T-1) + logit(p) - logit(prior),     L_0 = logit(prior)

which is eq. (1) exactly (its product of odds, divided by the prior odds once per reading
after the first). With the decay factor gamma of section 6, the evidence accumulated so far
is first shrunk towards the prior every step, ``L <- logit(prior) + gamma * (L - logit(prior))``,
so older readings weigh less (for a 0.5 prior: ``L_T = gamma * L_(T-1) + logit(p_T)``).

:class:`BeamModel` is the paper's inverse sensor model for a ring of sonars: along a beam
``p = eps`` before the echo, ``1 - eps`` at the echo and a linear fall back to 0.5 over
``tail_length`` behind it; the beam is broadened sideways at ``beam_half_angle``, capped at
``beam_max_half_width`` (the paper: at most the robot's size). A beam with no echo clears
free space only. Within one scan every cell is updated at most once, with the reading of
highest occupancy among the beams that touch it (a hit outranks a pass-through, as OctoMap
does), so the result does not depend on how densely the beam is sampled.

Both classes know nothing of the env and can be used on their own.
"""

from __future__ import annotations

import dataclasses
import math
import os
import threading
from collections.abc import Sequence
from typing import Any

import numpy as np

from occgrid_env import kernels
from occgrid_env.config import GridConfig

__all__ = ["MAX_GRID_CELLS", "BeamModel", "ChangeLog", "OccupancyGrid", "ScanBatch", "logit"]

#: Most cells a grid may have: 4096 x 4096 (a 40.96 m square at 1 cm). A cell costs about
#: 30 bytes over the env's two grids and their scoring masks: about 0.6 GB at the cap.
MAX_GRID_CELLS = 4096 * 4096


def logit(p: float | np.ndarray) -> np.ndarray:
    """Log-odds ``log(p / (1 - p))``, elementwise."""
    p = np.asarray(p, dtype=np.float64)
    return np.log(p / (1.0 - p))


def decay_toward(log_odds: np.ndarray, prior_log_odds: float, gamma: float) -> None:
    """``L <- l0 + gamma * (L - l0)`` in place, as three float32 operations.

    Each rounded operation is monotone non-decreasing and maps ``l0`` to itself, so the
    maximum of decayed values is the decayed maximum, bit for bit: a max-pooled view can
    be decayed in place of pooling the decayed grid again (:class:`ChangeLog`).
    """
    log_odds -= prior_log_odds
    log_odds *= gamma
    log_odds += prior_log_odds


class ChangeLog:
    """Which cells of an :class:`OccupancyGrid` changed since the log was last read.

    For views of the grid kept up to date incrementally (the pooled ``ego_map``): the grid
    notes in every log it has handed out (:meth:`OccupancyGrid.track_changes`) the cells
    that ``integrate``, ``mark_explored`` and ``BeamModel.scan_into`` touch, counts the
    decays (which change every cell by the same monotone map) and flags ``everything``
    on ``reset``. Writing ``log_odds`` or ``explored`` directly bypasses the logs; call
    :meth:`OccupancyGrid.changed_everywhere` after doing so.

    Attributes:
        everything: True when every cell must be taken as changed (a new log, a reset).
        decays: Decay steps (gamma < 1) since the log was last read.
    """

    def __init__(self, size: int) -> None:
        self.everything = True
        self.decays = 0
        self._touched = np.zeros(size, dtype=bool)
        self._listed = np.empty(size, dtype=np.intp)
        self._count = np.zeros(1, dtype=np.intp)

    def note(self, cells: np.ndarray) -> None:
        """Record flat cell indices as changed (each is listed once)."""
        if not self.everything:
            kernels.track_cells(self._touched, self._listed, self._count, cells)

    @property
    def cells(self) -> np.ndarray:
        """The distinct flat indices changed since the log was last read (a view)."""
        return self._listed[: self._count[0]]

    def clear(self) -> None:
        """Forget what was recorded (after the view has caught up)."""
        if self.everything:
            self._touched.fill(False)
        else:
            self._touched[self.cells] = False
        self._count[0] = 0
        self.decays = 0
        self.everything = False


class OccupancyGrid:
    """A 2-D occupancy grid in log-odds, with its explored mask.

    Cell ``(row, col)`` covers ``x in origin_x + [col, col + 1) * resolution`` and
    ``y in origin_y + [row, row + 1) * resolution``; row 0 is the bottom (ROS convention
    after the image flip).

    Args:
        shape: ``(rows, cols)``.
        resolution: Cell side (m).
        origin: World ``(x, y)`` of the lower-left corner of cell (0, 0).
        config: Prior, clamping and decay; the sensor-model fields are used by
            :class:`BeamModel`.
    """

    def __init__(
        self,
        shape: tuple[int, int],
        resolution: float,
        origin: tuple[float, float],
        config: GridConfig | None = None,
    ) -> None:
        rows, cols = int(shape[0]), int(shape[1])
        if rows < 1 or cols < 1:
            raise ValueError(f"grid shape must be positive, got {shape}")
        if rows * cols > MAX_GRID_CELLS:
            raise ValueError(
                f"grid of {rows} x {cols} = {rows * cols:,} cells at resolution {resolution} m; "
                f"at most {MAX_GRID_CELLS:,} (4096 x 4096) are supported: use a coarser "
                f"resolution, a smaller margin or a smaller world"
            )
        if not (math.isfinite(resolution) and resolution > 0):
            raise ValueError(f"grid resolution must be a finite number > 0 m, got {resolution}")
        self.config = config or GridConfig(resolution=resolution)
        self.shape = (rows, cols)
        self.resolution = float(resolution)
        self.origin = (float(origin[0]), float(origin[1]))
        self.prior_log_odds = float(logit(self.config.prior))
        self.log_odds = np.full(self.shape, self.prior_log_odds, dtype=np.float32)
        self.explored = np.zeros(self.shape, dtype=bool)
        self.n_explored = 0
        self.last_new_cells = np.zeros(0, dtype=np.intp)
        # The kernels' float32 constants (None: no clamp).
        cfg = self.config
        self._prior32 = np.float32(self.prior_log_odds)
        self._clamp_min32 = np.float32(-np.inf if cfg.clamp_min is None else cfg.clamp_min)
        self._clamp_max32 = np.float32(np.inf if cfg.clamp_max is None else cfg.clamp_max)
        # Scratch for the per-scan maximum; -inf everywhere between scans.
        self._scan_max = np.full(rows * cols, -np.inf, dtype=np.float32)
        self._change_logs: list[ChangeLog] = []

    @classmethod
    def covering(
        cls, bounds: tuple[float, float, float, float], config: GridConfig
    ) -> OccupancyGrid:
        """A grid over ``(xmin, ymin, xmax, ymax)`` plus ``config.margin`` on every side.

        Raises:
            ValueError: If it would have more than :data:`MAX_GRID_CELLS` cells.
        """
        shape, origin = cls.covering_shape(bounds, config)
        return cls(shape, config.resolution, origin, config)

    @staticmethod
    def covering_shape(
        bounds: tuple[float, float, float, float], config: GridConfig
    ) -> tuple[tuple[int, int], tuple[float, float]]:
        """``((rows, cols), origin)`` of :meth:`covering`'s grid, without allocating it."""
        res, margin = config.resolution, config.margin
        xmin, ymin = bounds[0] - margin, bounds[1] - margin
        cols = int(math.ceil((bounds[2] + margin - xmin) / res - 1e-9))
        rows = int(math.ceil((bounds[3] + margin - ymin) / res - 1e-9))
        return (rows, cols), (xmin, ymin)

    def reset(self) -> None:
        """Back to the prior everywhere, nothing explored."""
        self.log_odds.fill(self.prior_log_odds)
        self.explored.fill(False)
        self.n_explored = 0
        self.last_new_cells = np.zeros(0, dtype=np.intp)
        self.changed_everywhere()

    def track_changes(self) -> ChangeLog:
        """A new :class:`ChangeLog` that this grid keeps informed (see there)."""
        log = ChangeLog(self.shape[0] * self.shape[1])
        self._change_logs.append(log)
        return log

    def untrack(self, log: ChangeLog) -> None:
        """Stop informing a log from :meth:`track_changes`."""
        self._change_logs = [other for other in self._change_logs if other is not log]

    def changed_everywhere(self) -> None:
        """Tell the change logs that any cell may have changed (after direct writes)."""
        for log in self._change_logs:
            log.everything = True

    def _note_changes(self, cells: np.ndarray) -> None:
        for log in self._change_logs:
            log.note(cells)

    def __getstate__(self) -> dict[str, Any]:
        # Change logs belong to live views of this grid, not to a copy of it.
        state = self.__dict__.copy()
        state["_change_logs"] = []
        return state

    @property
    def probabilities(self) -> np.ndarray:
        """Occupancy probability per cell, float32 ``(rows, cols)``."""
        # 1 / (1 + exp(-L)) through tanh: cheaper than exp and never overflows.
        return (0.5 + 0.5 * np.tanh(0.5 * self.log_odds)).astype(np.float32)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` covered by the grid (m)."""
        x0, y0 = self.origin
        return x0, y0, x0 + self.shape[1] * self.resolution, y0 + self.shape[0] * self.resolution

    def world_to_cell(self, x: float, y: float) -> tuple[int, int]:
        """``(row, col)`` of the cell containing a world point (may be out of range)."""
        return (
            int(math.floor((y - self.origin[1]) / self.resolution)),
            int(math.floor((x - self.origin[0]) / self.resolution)),
        )

    def cell_to_world(self, row: int, col: int) -> tuple[float, float]:
        """World ``(x, y)`` of a cell's centre."""
        return (
            self.origin[0] + (col + 0.5) * self.resolution,
            self.origin[1] + (row + 0.5) * self.resolution,
        )

    def flat_cells(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Flat cell indices of world points and the mask of those inside the grid."""
        col = np.floor((x - self.origin[0]) * (1.0 / self.resolution)).astype(np.intp)
        row = np.floor((y - self.origin[1]) * (1.0 / self.resolution)).astype(np.intp)
        # One unsigned comparison per axis also rejects negative indices.
        inside = (col.view(np.uintp) < self.shape[1]) & (row.view(np.uintp) < self.shape[0])
        return row * self.shape[1] + col, inside

    def decay(self) -> None:
        """Shrink all evidence towards the prior by gamma (section 6); a no-op for gamma 1."""
        gamma = self.config.gamma
        if gamma < 1.0:
            decay_toward(self.log_odds, self.prior_log_odds, gamma)
            for log in self._change_logs:
                log.decays += 1

    def integrate(self, cells: np.ndarray, readings: np.ndarray) -> int:
        """Fuse one scan by eq. (1): each listed cell once, with its highest reading.

        Args:
            cells: Flat cell indices (may repeat within the scan).
            readings: ``logit(p(occ | s))`` for each entry of ``cells``.

        Returns:
            The number of cells explored for the first time.
        """
        cells = np.ascontiguousarray(cells, dtype=np.intp)
        readings = np.ascontiguousarray(readings, dtype=np.float32)
        kernels.fuse_scan(
            self.log_odds.reshape(-1),
            self._scan_max,
            cells,
            readings,
            self._prior32,
            self._clamp_min32,
            self._clamp_max32,
        )
        self._note_changes(cells)
        return self._mark_explored(cells)

    def mark_explored(self, cells: np.ndarray) -> int:
        """Mark cells as explored; returns how many were not explored before.

        The flat indices of those cells (each once) are kept in :attr:`last_new_cells`.
        """
        cells = np.ascontiguousarray(cells, dtype=np.intp)
        self._note_changes(cells)
        return self._mark_explored(cells)

    def _mark_explored(self, cells: np.ndarray) -> int:
        new = np.empty(cells.size, dtype=np.intp)
        n = kernels.mark_explored(self.explored.reshape(-1), cells, new)
        self.n_explored += n
        self.last_new_cells = new[:n]
        return n

    def save_ros_map(self, yaml_path: str | os.PathLike[str], **kwargs: Any) -> None:
        """Write the belief as a ROS map_server map (unexplored cells as unknown)."""
        from occgrid_env.worlds import save_ros_map

        occupancy = np.where(self.explored, self.probabilities, np.nan)
        save_ros_map(yaml_path, occupancy, self.resolution, self.origin, **kwargs)


class _SampleBlocks:
    """Each beam's samples for each tabulated range, built on first use, kept in one pool.

    Block ``key = beam * n_ranges + range_row`` is ``pool[:, start : start + length]``
    (rows x, y, logit(p)); a block never moves in the pool once built (the pool grows by
    copying), so its offsets stay valid. The blocks depend only on the sensor ring and the
    sensor model, so every :class:`BeamModel` of one geometry in a process shares one set
    (:func:`_shared_blocks`): an env built for the next benchmark run, or an explorer's own
    map beside the env's, finds the blocks already built.
    """

    def __init__(self, geometry: tuple[Any, ...], n_keys: int) -> None:
        self.geometry = geometry
        self.start = np.full(n_keys, -1, dtype=np.intp)
        self.length = np.zeros(n_keys, dtype=np.intp)
        self.pool = np.empty((3, 4096))
        self.used = 0
        self.widest = 0  # the longest block's length
        self.lock = threading.Lock()

    def __reduce__(self) -> tuple[Any, ...]:
        # A pickled model joins the receiving process's blocks of its geometry (built
        # again there on first use): blocks are a cache, and the lock does not pickle.
        return (_shared_blocks, (self.geometry, self.start.size))

    def store(self, key: int, block: np.ndarray) -> None:
        """Append a block to the pool (which doubles when full); the caller holds the lock."""
        size = block.shape[1]
        if self.used + size > self.pool.shape[1]:
            grown = np.empty((3, max(2 * self.pool.shape[1], self.used + size)))
            grown[:, : self.used] = self.pool[:, : self.used]
            self.pool = grown
        self.pool[:, self.used : self.used + size] = block
        self.start[key] = self.used
        self.length[key] = size
        self.used += size
        self.widest = max(self.widest, size)


#: The sample blocks of each sensor geometry seen in this process (a handful at most).
_SHARED_BLOCKS: dict[tuple[Any, ...], _SampleBlocks] = {}
_SHARED_BLOCKS_LOCK = threading.Lock()


def _shared_blocks(geometry: tuple[Any, ...], n_keys: int) -> _SampleBlocks:
    with _SHARED_BLOCKS_LOCK:
        blocks = _SHARED_BLOCKS.get(geometry)
        if blocks is None:
            blocks = _SHARED_BLOCKS[geometry] = _SampleBlocks(geometry, n_keys)
        return blocks


class BeamModel:
    """The paper's inverse sensor model for a ring of range sensors.

    The sample pattern (points along and across every beam, in the robot frame) is built
    once; each scan only moves it to the pose and looks up the reading of every sample.

    Args:
        beam_angles: Beam directions relative to the robot heading (rad).
        sensor_radius: Distance of the sensors from the robot centre (m).
        max_range: Sensor range from the sensor (m); a reading of ``max_range`` is no echo.
        config: eps, tail length and beam broadening; ``config.resolution`` sets the
            sampling pitch.
    """

    def __init__(
        self,
        beam_angles: np.ndarray,
        sensor_radius: float,
        max_range: float,
        config: GridConfig,
    ) -> None:
        self.config = config
        self.max_range = float(max_range)
        self.n_beams = len(beam_angles)
        step = config.resolution
        reach = max_range + config.tail_length
        self.along = np.arange(0.0, reach + 1e-9, step)  # (K,) distance from the sensor
        n_along = self.along.size
        half_width = np.minimum(
            config.beam_max_half_width, self.along * math.tan(config.beam_half_angle)
        )
        m_max = int(math.floor(config.beam_max_half_width / step + 1e-9))
        lateral = np.arange(-m_max, m_max + 1) * step
        k_idx, m_idx = np.nonzero(np.abs(lateral)[None, :] <= half_width[:, None] + 1e-9)
        d = self.along[k_idx] + sensor_radius
        w = lateral[m_idx]
        angles = np.asarray(beam_angles, dtype=np.float64)
        ca, sa = np.cos(angles)[:, None], np.sin(angles)[:, None]
        # Robot-frame coordinates of every (beam, sample), flattened: (2, n_beams * n).
        self._local = np.stack(
            [
                (d[None, :] * ca - w[None, :] * sa).ravel(),
                (d[None, :] * sa + w[None, :] * ca).ravel(),
            ]
        )
        self._table_index = (np.arange(self.n_beams)[:, None] * n_along + k_idx[None, :]).ravel()
        self.l_free = float(logit(config.eps))
        self.l_hit = float(logit(1.0 - config.eps))
        # Profiles for every echo range on a 1/8-cell lattice, then one row for "no echo".
        self._lut_scale = 8.0 / config.resolution
        echo_ranges = np.arange(int(math.ceil(max_range * self._lut_scale)) + 1) / self._lut_scale
        echo_ranges = np.minimum(echo_ranges, np.nextafter(max_range, 0.0))
        self._lut = self.exact_profile(np.append(echo_ranges, max_range))
        # The echo itself is not a lattice sample: it is placed at the reflecting surface,
        # a quarter cell deep so a surface on a cell boundary marks the obstacle's cell.
        # Tabulated per beam and quantised range: (n_beams, n_ranges, 2 * m_max + 1).
        echo_along = echo_ranges + 0.25 * step
        echo_half_width = np.minimum(
            config.beam_max_half_width, echo_ranges * math.tan(config.beam_half_angle)
        )
        self._echo_valid = np.abs(lateral)[None, :] <= echo_half_width[:, None] + 1e-9
        d_echo = (echo_along + sensor_radius)[None, :, None]
        w_echo = lateral[None, None, :]
        ca3, sa3 = ca[:, :, None], sa[:, :, None]
        self._echo_x = d_echo * ca3 - w_echo * sa3
        self._echo_y = d_echo * sa3 + w_echo * ca3
        self._row_offset = np.arange(self.n_beams) * self._lut.shape[0]
        # Each beam's samples for each tabulated range (shared with every model of the same
        # ring and sensor model in this process).
        geometry = (
            angles.tobytes(),
            float(sensor_radius),
            self.max_range,
            dataclasses.astuple(config),
        )
        self._blocks = _shared_blocks(geometry, self.n_beams * self._lut.shape[0])
        self._keys = np.empty(self.n_beams, dtype=np.intp)
        self._last_scan: tuple[str, bytes] | None = None
        self._starts = np.empty(self.n_beams, dtype=np.intp)
        self._lengths = np.empty(self.n_beams, dtype=np.intp)
        self._unreachable: dict[tuple[int, int], np.ndarray] = {}
        # Placement scratch, as long as the longest possible scan (grown with the blocks).
        self._cells = np.empty(0, dtype=np.intp)
        self._values = np.empty(0)
        # scan_into_batch's scratch per number of robots.
        self._batch: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}
        self._batch_cell_scratch: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def __getstate__(self) -> dict[str, Any]:
        # The last scan's block offsets belong to this process's pool: look them up again.
        state = self.__dict__.copy()
        state["_last_scan"] = None
        # scan_into_batch's scratch (megabytes at 64 robots) is made again when needed.
        state["_batch"], state["_batch_cell_scratch"] = {}, {}
        return state

    def exact_profile(self, ranges: np.ndarray) -> np.ndarray:
        """``logit(p(occ|s))`` per beam and along-beam sample, NaN where a beam says nothing.

        Args:
            ranges: One reading per beam (m); ``max_range`` means no echo.

        Returns:
            Array ``(n_beams, K)`` over the sample distances :attr:`along`.
        """
        cfg = self.config
        half = 0.5 * cfg.resolution
        r = np.asarray(ranges, dtype=np.float64)[:, None]
        behind = self.along[None, :] - r  # distance past the echo (negative: before it)
        # Free up to the echo; from it to half a cell behind, the lattice says nothing: the
        # echo samples of readings() mark the hit at the surface itself (and outrank a free
        # sample that shares their cell).
        profile = np.where(behind < 0.0, self.l_free, np.nan)
        if cfg.tail_length > 0:
            # Linear fall from 1 - eps at the echo to 0.5 at tail_length behind it.
            p_tail = (1.0 - cfg.eps) - (0.5 - cfg.eps) * (behind / cfg.tail_length)
            with np.errstate(invalid="ignore", divide="ignore"):
                tail = np.log(p_tail / (1.0 - p_tail))
            tail = np.where(behind < cfg.tail_length, tail, np.nan)
            profile = np.where(behind > half, tail, profile)
        else:
            profile = np.where(behind > half, np.nan, profile)
        no_echo = r[:, 0] >= self.max_range
        profile[no_echo] = np.where(self.along <= self.max_range, self.l_free, np.nan)
        return profile

    def _quantise(self, ranges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r = np.asarray(ranges, dtype=np.float64)
        q = np.minimum(np.rint(r * self._lut_scale).astype(np.intp), self._lut.shape[0] - 2)
        return q, r < self.max_range

    def beam_profile(self, ranges: np.ndarray) -> np.ndarray:
        """:meth:`exact_profile` from a table over ranges quantised to 1/8 of a cell."""
        q, echo = self._quantise(ranges)
        return self._lut[np.where(echo, q, self._lut.shape[0] - 1)]

    def _block_keys(self, ranges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pool offsets and lengths of each beam's block for this scan (built if new).

        The arrays are scratch of this model, valid until its next scan.
        """
        ranges = np.ascontiguousarray(ranges)
        if ranges.shape != (self.n_beams,):
            raise ValueError(f"ranges must have shape ({self.n_beams},), got {ranges.shape}")
        keys, starts, lengths = self._keys, self._starts, self._lengths
        # The same scan placed from several poses (the env: estimate and truth) is looked
        # up once; blocks never move in the pool once built, so the offsets stay valid.
        same = (ranges.dtype.str, ranges.tobytes())
        if same == self._last_scan:
            return starts, lengths
        self._look_up_blocks(kernels.block_keys, ranges, keys, starts, lengths)
        self._last_scan = same
        return starts, lengths

    def _look_up_blocks(
        self,
        kernel: Any,
        ranges: np.ndarray,
        keys: np.ndarray,
        starts: np.ndarray,
        lengths: np.ndarray,
    ) -> None:
        """Fill ``keys``, ``starts``, ``lengths`` for ``ranges`` with ``kernel``
        (:func:`~occgrid_env.kernels.block_keys` for one scan, ``block_keys_rows`` for one
        per row), building the blocks not built yet; grow the placement scratch to the
        longest possible scan."""
        blocks = self._blocks
        args = (
            self._lut_scale,
            self._lut.shape[0],
            self.max_range,
            blocks.start,
            blocks.length,
            keys,
            starts,
            lengths,
        )
        if kernel(ranges, *args):
            with blocks.lock:
                for key in np.unique(keys[starts < 0]).tolist():
                    if blocks.start[key] < 0:  # another model may have built it meanwhile
                        blocks.store(key, self._build_block(key))
            kernel(ranges, *args)
        if self._cells.size < self.n_beams * blocks.widest:
            # Placement scratch, as long as the longest possible scan of the blocks so far.
            self._cells = np.empty(self.n_beams * blocks.widest, dtype=np.intp)
            self._values = np.empty(self.n_beams * blocks.widest)

    def readings(self, ranges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The informed samples of one scan: robot-frame points ``(2, n)`` and ``logit(p)``.

        Per beam: lattice samples along it (free space and the tail), then the echo samples
        (``1 - eps``) across it at the echo. Each beam's block depends only on its quantised
        range, so blocks are built once and reused.
        """
        starts, lengths = self._block_keys(ranges)
        pool = self._blocks.pool
        stacked = np.concatenate(
            [pool[:, a : a + n] for a, n in zip(starts.tolist(), lengths.tolist(), strict=True)],
            axis=1,
        )
        return stacked[:2], stacked[2]

    def _build_block(self, key: int) -> np.ndarray:
        """Rows x, y, logit(p) of one beam's samples for one tabulated range."""
        beam, row = divmod(key, self._lut.shape[0])
        per_beam = self._local.shape[1] // self.n_beams
        lattice = slice(beam * per_beam, (beam + 1) * per_beam)
        values = self._lut[row].reshape(-1)[self._table_index[lattice] - beam * self.along.size]
        informed = ~np.isnan(values)
        xs, ys = self._local[0, lattice][informed], self._local[1, lattice][informed]
        vs = values[informed]
        if row < self._lut.shape[0] - 1:  # an echo
            valid = self._echo_valid[row]
            ex, ey = self._echo_x[beam, row][valid], self._echo_y[beam, row][valid]
            xs, ys = np.concatenate([xs, ex]), np.concatenate([ys, ey])
            vs = np.concatenate([vs, np.full(ex.size, self.l_hit)])
        return np.stack([xs, ys, vs])

    def scan_cells(
        self,
        grid: OccupancyGrid,
        poses: Sequence[tuple[float, float, float]],
        ranges: np.ndarray,
    ) -> list[tuple[np.ndarray, np.ndarray]]:
        """One scan's informed cells seen from several poses (the same readings each).

        Equal to :meth:`place_many` of :meth:`readings`, without building the samples: the
        compiled pass reads each beam's block straight from the pool.

        Returns:
            Per pose: flat cell indices (repeating where samples share a cell) and
            ``logit(p)`` for each sample inside the grid.
        """
        starts, lengths = self._block_keys(ranges)
        pool = self._blocks.pool
        return self._place(grid, poses, pool[0], pool[1], pool[2], starts, lengths)

    def scan_into(
        self,
        grid: OccupancyGrid,
        pose: tuple[float, float, float],
        ranges: np.ndarray,
        fuse: bool = True,
        reachable: np.ndarray | None = None,
    ) -> tuple[int, int]:
        """One scan from ``pose`` into ``grid`` in one compiled pass (no decay).

        The same as ``grid.integrate(*self.cells(grid, pose, ranges))`` (or, with
        ``fuse=False``, ``grid.mark_explored`` of those cells), and counting the newly
        explored cells that ``reachable`` marks, without the intermediate arrays.

        Args:
            grid: The grid to update.
            pose: ``(x, y, theta)`` of the robot.
            ranges: One reading per beam (m).
            fuse: Apply eq. (1); False only marks the cells explored.
            reachable: A bool mask of the grid's shape, or None (the count is then 0).

        Returns:
            The number of newly explored cells, and how many of them ``reachable`` marks.
        """
        starts, lengths = self._block_keys(ranges)
        if reachable is None:
            # Nothing counts as reachable: one all-False mask per grid shape, only read.
            reachable = self._unreachable.get(grid.shape)
            if reachable is None:
                reachable = self._unreachable[grid.shape] = np.zeros(grid.shape, dtype=bool)
        elif reachable.shape != grid.shape or reachable.dtype != np.bool_:
            raise ValueError(f"reachable must be a bool mask of shape {grid.shape}")
        reachable = np.ascontiguousarray(reachable)
        x, y, theta = pose
        inv = 1.0 / grid.resolution
        pool = self._blocks.pool
        n, new_cells, n_reachable = kernels.integrate_scan(
            pool[0],
            pool[1],
            pool[2],
            starts,
            lengths,
            math.cos(theta) * inv,
            math.sin(theta) * inv,
            (x - grid.origin[0]) * inv,
            (y - grid.origin[1]) * inv,
            grid.log_odds,
            grid._scan_max,
            grid.explored,
            reachable,
            fuse,
            grid._prior32,
            grid._clamp_min32,
            grid._clamp_max32,
            self._cells,
            self._values,
        )
        if grid._change_logs:
            grid._note_changes(self._cells[:n])
        grid.n_explored += new_cells.size
        grid.last_new_cells = new_cells
        return int(new_cells.size), int(n_reachable)

    def scan_into_batch(
        self,
        batch: ScanBatch,
        which: Sequence[int],
        poses: Sequence[tuple[float, float, float]],
        true_poses: Sequence[tuple[float, float, float]],
        ranges: np.ndarray,
    ) -> list[list[int]]:
        """:meth:`scan_into` for several robots in one compiled pass: each robot's scan into
        its belief grid (``fuse``) from ``poses[i]`` and into its true-pose mask (not fused)
        from ``true_poses[i]``, counting reachable new cells, as two calls of
        :meth:`scan_into` per robot would (the grids end bit for bit the same).

        Change logs (:meth:`OccupancyGrid.track_changes`) learn of the cells each scan
        touched, as after :meth:`scan_into`.

        Args:
            batch: The robots' grids; row ``i`` is robot ``which[i]`` of it.
            which: Robots of ``batch``, each at most once.
            poses: Estimated pose per row.
            true_poses: True pose per row.
            ranges: ``(len(which), n_beams)`` readings (m).

        Returns:
            Per row: newly explored cells of the belief grid, how many of them are
            reachable, how many reachable ones the mask newly marks.
        """
        ranges = np.ascontiguousarray(ranges)
        rows = len(which)
        if ranges.shape != (rows, self.n_beams):
            raise ValueError(f"ranges must have shape ({rows}, {self.n_beams}), got {ranges.shape}")
        keys, starts, lengths, counts = self._batch_scratch(rows)
        self._look_up_blocks(kernels.block_keys_rows, ranges, keys, starts, lengths)
        blocks = self._blocks
        new_belief, new_truth, placed_cells = self._batch_cells(rows)
        # What scan_into computes for its kernel, per robot and grid, in the same float ops.
        placed: list[float] = []
        grids, masks = batch.grids, batch.masks
        for k, pose, true_pose in zip(which, poses, true_poses, strict=True):
            for grid, (x, y, theta) in ((grids[k], pose), (masks[k], true_pose)):
                inv = 1.0 / grid.resolution
                placed += (
                    math.cos(theta) * inv,
                    math.sin(theta) * inv,
                    (x - grid.origin[0]) * inv,
                    (y - grid.origin[1]) * inv,
                )
        if rows:
            first = grids[which[0]]
            pool = blocks.pool
            kernels.integrate_scans(
                pool[0],
                pool[1],
                pool[2],
                np.array(which, dtype=np.intp),
                starts,
                lengths,
                np.array(placed).reshape(rows, 8),
                batch.arrays,
                first._prior32,
                first._clamp_min32,
                first._clamp_max32,
                self._cells,
                self._values,
                placed_cells,
                new_belief,
                new_truth,
                counts,
            )
        at_belief = at_truth = 0
        out = counts.tolist()
        for k, (n_belief, reachable_belief, n_truth, reachable_truth, n_in, n_in_mask), row in zip(
            which, out, range(rows), strict=True
        ):
            grid, mask = grids[k], masks[k]
            if grid._change_logs:
                grid._note_changes(placed_cells[2 * row, :n_in])
            if mask._change_logs:
                mask._note_changes(placed_cells[2 * row + 1, :n_in_mask])
            grid.n_explored += n_belief
            grid.last_new_cells = new_belief[at_belief : at_belief + n_belief].copy()
            mask.n_explored += n_truth
            mask.last_new_cells = new_truth[at_truth : at_truth + n_truth].copy()
            at_belief += n_belief
            at_truth += n_truth
            out[row] = [n_belief, reachable_belief, reachable_truth]
        return out

    def _batch_cells(self, rows: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Scratch for ``rows`` scans' cells, each as long as the longest possible scan:
        the new cells of the belief grids and of the masks one after the other, and the
        placed cells per robot and grid ``(2 * rows, longest)``. Kept between calls (a few MB
        at 64 robots, which a fresh allocation per step would fault in anew)."""
        longest = self.n_beams * self._blocks.widest
        cells = self._batch_cell_scratch.get(rows)
        if cells is None or cells[2].shape[1] < longest:
            cells = self._batch_cell_scratch[rows] = (
                np.empty(rows * longest, dtype=np.intp),
                np.empty(rows * longest, dtype=np.intp),
                np.empty((2 * rows, longest), dtype=np.intp),
            )
        return cells

    def _batch_scratch(self, rows: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Block keys, offsets, lengths ``(rows, n_beams)`` and counts ``(rows, 6)`` scratch."""
        scratch = self._batch.get(rows)
        if scratch is None:
            shape = (rows, self.n_beams)
            scratch = self._batch[rows] = (
                np.empty(shape, dtype=np.intp),
                np.empty(shape, dtype=np.intp),
                np.empty(shape, dtype=np.intp),
                np.empty((rows, 6), dtype=np.int64),
            )
        return scratch

    def place_many(
        self,
        grid: OccupancyGrid,
        poses: Sequence[tuple[float, float, float]] | np.ndarray,
        readings: tuple[np.ndarray, np.ndarray],
    ) -> list[tuple[np.ndarray, np.ndarray]]:
        """Move one scan's readings to several poses (one compiled pass per pose).

        Args:
            grid: Gives the lattice (every grid with the same geometry gets the same cells).
            poses: A sequence of ``(x, y, theta)``.
            readings: From :meth:`readings`.

        Returns:
            Per pose: flat cell indices and ``logit(p)`` for each sample inside the grid.
        """
        local, values = readings
        values = np.ascontiguousarray(values, dtype=np.float64)
        whole = (np.zeros(1, np.intp), np.full(1, values.size, np.intp))
        return self._place(
            grid,
            poses,
            np.ascontiguousarray(local[0], dtype=np.float64),
            np.ascontiguousarray(local[1], dtype=np.float64),
            values,
            *whole,
        )

    @staticmethod
    def _place(
        grid: OccupancyGrid,
        poses: Sequence[tuple[float, float, float]] | np.ndarray,
        xs: np.ndarray,
        ys: np.ndarray,
        vs: np.ndarray,
        starts: np.ndarray,
        lengths: np.ndarray,
    ) -> list[tuple[np.ndarray, np.ndarray]]:
        inv = 1.0 / grid.resolution
        ox, oy = grid.origin
        rows, cols = grid.shape
        total = int(lengths.sum())
        out = []
        for x, y, theta in poses:
            cells = np.empty(total, dtype=np.intp)
            values = np.empty(total, dtype=np.float64)
            n = kernels.place_blocks(
                xs,
                ys,
                vs,
                starts,
                lengths,
                math.cos(theta) * inv,
                math.sin(theta) * inv,
                (x - ox) * inv,
                (y - oy) * inv,
                rows,
                cols,
                cells,
                values,
            )
            out.append((cells[:n], values[:n]))
        return out

    def place(
        self,
        grid: OccupancyGrid,
        pose: tuple[float, float, float] | np.ndarray,
        readings: tuple[np.ndarray, np.ndarray],
    ) -> tuple[np.ndarray, np.ndarray]:
        """Move one scan's readings to ``pose``: flat cell indices and ``logit(p)`` each."""
        return self.place_many(grid, [(float(pose[0]), float(pose[1]), float(pose[2]))], readings)[
            0
        ]

    def cells(
        self, grid: OccupancyGrid, pose: tuple[float, float, float] | np.ndarray, ranges: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The grid cells one scan from ``pose`` informs, with their readings.

        Returns:
            Flat cell indices (repeating where samples share a cell) and ``logit(p)`` for each.
        """
        return self.scan_cells(grid, [(float(pose[0]), float(pose[1]), float(pose[2]))], ranges)[0]

    def update(
        self, grid: OccupancyGrid, pose: tuple[float, float, float] | np.ndarray, ranges: np.ndarray
    ) -> int:
        """Integrate one scan into ``grid`` (decay first); returns newly explored cells.

        ``grid.integrate(*self.cells(grid, pose, ranges))`` after the decay, in one compiled
        pass (:meth:`scan_into`).
        """
        grid.decay()
        return self.scan_into(grid, (float(pose[0]), float(pose[1]), float(pose[2])), ranges)[0]


class ScanBatch:
    """The grids of several robots, held where one compiled pass can reach them all.

    For :meth:`BeamModel.scan_into_batch`: robot ``k`` has a belief grid, a true-pose mask
    (a grid only marked explored) and a reachable mask of the mask's shape. :meth:`set`
    (re)binds robot ``k``'s; the arrays are held by reference, so updates of the grids are
    seen, and a robot's new grids (after a reset) must be set again. The arrays sit in one
    numba typed list of tuples (one list costs the compiled call less to receive than one
    per kind of array).

    Args:
        n: Number of robots.
    """

    def __init__(self, n: int) -> None:
        from numba.typed import List

        self.n = int(n)
        self.grids: list[OccupancyGrid] = []
        self.masks: list[OccupancyGrid] = []
        self._reachable: list[np.ndarray] = []
        self.arrays: Any = List()

    def __getstate__(self) -> dict[str, Any]:
        # A typed list does not pickle, and a copy's robots have grids of their own: a
        # copy starts empty, to be bound again (the vector env binds every robot then).
        return {"n": self.n}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state["n"])  # type: ignore[misc]

    def holds(
        self, k: int, grid: OccupancyGrid, mask: OccupancyGrid, reachable: np.ndarray
    ) -> bool:
        """Whether robot ``k``'s entry is these grids."""
        return (
            k < len(self.grids)
            and self.grids[k] is grid
            and self.masks[k] is mask
            and self._reachable[k] is reachable
        )

    def set(self, k: int, grid: OccupancyGrid, mask: OccupancyGrid, reachable: np.ndarray) -> None:
        """Bind robot ``k`` (robot ``k`` may be new only once robots ``0 .. k - 1`` are).

        Raises:
            ValueError: If ``k`` is out of range or comes before a lower robot, the grid,
                the mask and ``reachable`` (C-contiguous bool) differ in shape, or the grid's
                settings differ from robot 0's (one pass uses one prior and clamp).
        """
        if not 0 <= k < self.n:
            raise ValueError(f"robot {k} is not one of this batch's {self.n}")
        if k > len(self.grids):
            raise ValueError(f"set robot {len(self.grids)} before robot {k}")
        if grid.shape != mask.shape:
            raise ValueError(f"the mask's shape {mask.shape} must be the grid's {grid.shape}")
        if not (
            reachable.dtype == np.bool_
            and reachable.shape == grid.shape
            and reachable.flags.c_contiguous
        ):
            raise ValueError(f"reachable must be a C-contiguous bool mask of shape {grid.shape}")
        if self.grids and grid.config != self.grids[0].config:
            raise ValueError("every robot's belief grid must have the same grid settings")
        arrays = (grid.log_odds, grid._scan_max, grid.explored, mask.explored, reachable)
        if k == len(self.grids):
            self.grids.append(grid)
            self.masks.append(mask)
            self._reachable.append(reachable)
            self.arrays.append(arrays)
        else:
            self.grids[k], self.masks[k], self._reachable[k] = grid, mask, reachable
            self.arrays[k] = arrays

"""The explorer's own map, built at an odometry pose corrected by matching scans to it.

Dead reckoning drifts (the paper's Fig. 9: position error near 10 % of the route), so the
env's belief grid, drawn at the raw estimate, bends and doubles its walls within minutes;
a plan on it leads into walls or finds no way out of a corridor that is really open. The
paper names error correction as the next step (its sections 5 and 8). This module is a
small correlative scan matcher in that spirit, using only what a real robot has: the sonar
ranges, the odometry and the map it built itself.

Each step the odometry increment moves the corrected pose; the scan's echo points are then
matched against a blurred map of earlier echo points by a small grid search over position
and heading around that prediction; the best pose is kept and the scan is drawn into an
:class:`~occgrid_env.mapping.OccupancyGrid` with the paper's sensor model at that pose.
The grid has the env grid's lattice and settings, so planners use it exactly like the env's.
"""

from __future__ import annotations

import collections
import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from scipy import ndimage

from agents.base import Explorer
from agents.calibration import calibrated_mapper_settings
from agents.kernels import (
    MAX_SUMMED,
    add_echo_counts,
    echo_cells,
    match_pass,
    match_passes,
    scan_scores,
    stamp_near,
)
from agents.planning import ObstacleCosts
from agents.revisit import Revisits, note_view
from agents.scan_matching import (
    CorrelativeConfig,
    CorrelativeMapper,
    EchoMapper,
    compose,
    relative,
)
from occgrid_env.mapping import BeamModel, OccupancyGrid
from occgrid_env.robot import wrap_angle

__all__ = [
    "MAPPER_KINDS",
    "MappingExplorer",
    "MatcherConfig",
    "OwnMapper",
    "ScanMatchingMapper",
    "compose",
    "relative",
]


@dataclass(frozen=True)
class MatcherConfig:
    """Settings of the scan matcher.

    Attributes:
        search_along: Half width of the search along the heading (m).
        search_across: Half width of the search across the heading (m).
        step_xy: Position step of the coarse search (m); a second pass refines the best
            candidate by half steps, as it does with ``step_theta``.
        search_theta: Half width of the heading search (rad).
        step_theta: Heading step of the coarse search (rad).
        min_echoes: Scans with fewer echoes are not matched (the prediction is kept).
        min_support: Matching starts once the map holds this many echo points.
        blur: Standard deviation of the Gaussian blur of the echo counts (cells), the field
            the scans are matched against. Echo points sample a wall sparsely (beams 15
            degrees apart); a blur much under their spacing leaves bumps along the wall
            that hold each new scan back on the last one, so the match lags the motion.
        hit_cap: Echo counts are capped at this before blurring.
        field_delay: Steps an echo waits before it joins the field.
        sigma_along: Scale of the motion prior along the heading (m).
        sigma_across: Scale of the motion prior across the heading (m).
        sigma_theta: Scale of the motion prior on the heading (rad).
        scale_error: Largest relative odometry error expected per step: the along-track and
            heading searches cover at least this fraction of the step's motion.
        calibration_rate: Forgetting rate of the learned odometry factors per sample
            (0: no forgetting).
        scale_bounds: Range of the learned turn factor.
        prior_weight: Score lost per echo point and squared unit of the prior.
        min_gain: Score gain per echo point a correction must bring.
    """

    search_along: float = 0.002
    search_across: float = 0.004
    step_xy: float = 0.002
    search_theta: float = math.radians(0.5)
    step_theta: float = math.radians(0.25)
    min_echoes: int = 4
    min_support: int = 10
    blur: float = 1.5
    hit_cap: float = 4.0
    field_delay: int = 0
    sigma_along: float = 0.001
    sigma_across: float = 0.004
    sigma_theta: float = math.radians(0.5)
    scale_error: float = 0.15
    calibration_rate: float = 0.002
    scale_bounds: tuple[float, float] = (0.7, 1.3)
    prior_weight: float = 0.01
    min_gain: float = 0.002

    def __post_init__(self) -> None:
        positive = ("search_along", "search_across", "step_xy", "search_theta", "step_theta")
        for name in (*positive, "blur", "hit_cap", "sigma_along", "sigma_across", "sigma_theta"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.min_echoes < 1 or self.min_support < 0:
            raise ValueError("min_echoes must be >= 1 and min_support >= 0")


class ScanMatchingMapper(EchoMapper):
    """A belief grid drawn at scan-matched poses.

    Args:
        like: A grid whose lattice and settings the map copies (the env's belief grid).
        beam_angles: Sonar directions relative to the heading (rad).
        body_radius: Radius at which the sonars sit (m).
        max_range: Sonar range; a reading of it is no echo (m).
        config: Matcher settings.

    Attributes:
        grid: The map (an :class:`OccupancyGrid`).
        pose: The corrected pose, or ``None`` before the first scan.
        scale: The learned odometry factors (distance, turn) applied to each increment.
        correction: Corrected minus odometry pose of the last step (dx, dy, dtheta).
        use_kernels: Match with the compiled loops of :mod:`agents.kernels` (the default)
            rather than the numpy code they repeat; both give the same poses.
    """

    use_kernels: bool = True

    def __init__(
        self,
        like: OccupancyGrid,
        beam_angles: np.ndarray,
        body_radius: float,
        max_range: float,
        config: MatcherConfig | None = None,
    ) -> None:
        self.config = config or MatcherConfig()
        self.grid = OccupancyGrid(like.shape, like.resolution, like.origin, like.config)
        self.beams = BeamModel(beam_angles, body_radius, max_range, like.config)
        self.angles = np.asarray(beam_angles, dtype=np.float64)
        self.body_radius = float(body_radius)
        self.max_range = float(max_range)
        self.hits = np.zeros(like.shape, dtype=np.float32)
        self.n_hits = 0
        # Cells within one cell of an echo, kept up to date echo by echo (near_echoes).
        self._near = np.zeros(like.shape, dtype=bool)
        # The blurred, capped echo counts, kept up to date point by point.
        self.field = np.zeros(like.shape, dtype=np.float64)
        self._stamp = _gaussian_stamp(self.config.blur)
        self.pose: np.ndarray | None = None
        self.correction = np.zeros(3)
        self._odometry: np.ndarray | None = None
        # Learned odometry factors (distance, turn) and the least-squares sums of the turn.
        self.scale = [1.0, 1.0]
        self._turn_sums = np.zeros(2)
        self._matched = False
        self._pending: collections.deque[np.ndarray] = collections.deque()
        self._points_key: tuple[str, tuple[int, ...], bytes] = ("", (), b"")
        self._points = np.zeros((0, 2))
        cfg = self.config
        coarse = np.meshgrid(
            _steps(cfg.search_along, cfg.step_xy),
            _steps(cfg.search_across, cfg.step_xy),
            _steps(cfg.search_theta, cfg.step_theta),
            indexing="ij",
        )
        unit = np.array([-0.5, 0.0, 0.5])
        fine = np.meshgrid(unit * cfg.step_xy, unit * cfg.step_xy, unit * cfg.step_theta)
        # (along, across, heading) offsets of the coarse search and of its refinement.
        self._passes = [np.stack([g.ravel() for g in coarse]), np.stack([g.ravel() for g in fine])]
        self._zero = int(np.argmin(np.abs(self._passes[0]).sum(axis=0)))
        # The coarse pass's distinct heading offsets, and which one each candidate has.
        self._turn_values, self._heading_of = np.unique(self._passes[0][2], return_inverse=True)

    def reset(self) -> None:
        """Forget the map and the pose."""
        self.grid.reset()
        self.hits.fill(0.0)
        self._near.fill(False)
        self.field.fill(0.0)
        self.n_hits = 0
        self.pose = None
        self.correction = np.zeros(3)
        self._odometry = None
        self.scale = [1.0, 1.0]
        self._turn_sums = np.zeros(2)
        self._matched = False
        self._pending.clear()

    def update(self, odometry_pose: np.ndarray, ranges: np.ndarray) -> np.ndarray:
        """Move by the odometry increment, match the scan, draw it; returns the pose."""
        odometry_pose = np.asarray(odometry_pose, dtype=np.float64)[:3]
        ranges = np.asarray(ranges, dtype=np.float64)
        if self.pose is None or self._odometry is None:
            pose = odometry_pose.copy()  # the robot knows where it starts
        else:
            raw = relative(self._odometry, odometry_pose)
            step = raw * np.array([self.scale[0], self.scale[0], self.scale[1]])
            predicted = compose(self.pose, step)
            pose = self.match(predicted, ranges, step)
            self._calibrate(raw, relative(self.pose, pose))
        self._odometry = odometry_pose
        self.pose = pose
        self.correction = pose - odometry_pose
        self.correction[2] = wrap_angle(float(self.correction[2]))
        self.beams.update(self.grid, pose, ranges)
        self._add_hits(pose, ranges)
        return pose

    def _calibrate(self, raw: np.ndarray, matched: np.ndarray) -> None:
        """Learn the odometry's turn factor from the matched motion.

        Odometry errs systematically (wheel scale, wheelbase): its turns are off by a
        near-constant factor (here about 10 %), and the heading is matched well wherever
        walls are in view, so every matched turn measures it: a least-squares ratio with
        forgetting. The factor then predicts the heading in open space, where no wall is in
        view. (The distance is left unscaled, and so is the slight curve of a straight
        drive: along a corridor the match lags the motion, and learning from it would feed
        that back.)
        """
        cfg = self.config
        if not self._matched or abs(raw[2]) < 1e-3:
            return
        keep = 1.0 - cfg.calibration_rate
        # Scalar float64 arithmetic, the numbers of the two-element array sums.
        sums = self._turn_sums
        turn = raw[2]
        sums[0] = keep * sums[0] + matched[2] * turn
        sums[1] = keep * sums[1] + turn**2
        low, high = cfg.scale_bounds
        self.scale[1] = float(min(max(sums[0] / sums[1], low), high))

    # ------------------------------------------------------------ matching

    def _echo_points(self, ranges: np.ndarray) -> np.ndarray:
        """Echo points in the robot frame, ``(n, 2)``; the last scan's are kept.

        A step asks twice for the same scan's points (to match it, then to add its echoes).
        """
        ranges = np.asarray(ranges)
        key = (ranges.dtype.str, ranges.shape, ranges.tobytes())
        if key != self._points_key:
            self._points = super()._echo_points(ranges)
            self._points.flags.writeable = False
            self._points_key = key
        return self._points

    def _add_hits(self, pose: np.ndarray, ranges: np.ndarray) -> None:
        points = self._echo_points(ranges)
        if points.size == 0:
            return
        c, s = math.cos(pose[2]), math.sin(pose[2])
        grid = self.grid
        # The points' cells (agents.kernels.echo_cells: the arithmetic of moving them with
        # numpy and grid.flat_cells, those inside the grid, in order).
        cells = echo_cells(
            points,
            float(pose[0]),
            float(pose[1]),
            c,
            s,
            float(grid.origin[0]),
            float(grid.origin[1]),
            1.0 / grid.resolution,
            grid.shape[0],
            grid.shape[1],
        )
        # Echoes join the match field only after ``field_delay`` steps: the newest wall
        # points sit at the edge of what is mapped, and matching against them would pull
        # every pose back along the track, towards where the wall is already drawn.
        self._pending.append(cells)
        if len(self._pending) <= self.config.field_delay:
            return
        flat = self._pending.popleft()
        self.n_hits += int(flat.size)
        stamp_near(flat, self._near, self._NEAR_REACH)
        # Below the cap each echo adds one blurred unit to the field.
        dr, dc, weight = self._stamp
        add_echo_counts(
            flat.astype(np.int64),
            self.hits.reshape(-1),
            self.field,
            dr,
            dc,
            weight,
            float(self.config.hit_cap),
        )

    def match(
        self, predicted: np.ndarray, ranges: np.ndarray, step: np.ndarray | None = None
    ) -> np.ndarray:
        """The pose near ``predicted`` whose echo points best fit the echo map.

        Args:
            predicted: The pose odometry predicts.
            ranges: The scan.
            step: The odometry increment behind the prediction, in the robot frame; the
                search (and the motion prior) widen with it by ``scale_error``, since the
                odometry's error grows with the motion (a fast turn on the spot is off by
                degrees).
        """
        cfg = self.config
        self._matched = False
        points = self._echo_points(ranges)
        if len(points) < cfg.min_echoes or self.n_hits < cfg.min_support:
            return predicted
        grid = self.grid
        field, origin, res = self.field, grid.origin, grid.resolution
        n = len(points)
        c, s = math.cos(predicted[2]), math.sin(predicted[2])
        # Widen the search (and the prior) with the motion: odometry errs in proportion.
        grow_xy = grow_theta = 1.0
        if step is not None:
            moved = math.hypot(float(step[0]), float(step[1]))
            grow_xy = max(1.0, cfg.scale_error * moved / cfg.search_along)
            grow_theta = max(1.0, cfg.scale_error * abs(float(step[2])) / cfg.search_theta)
        sigma_along = cfg.sigma_along * grow_xy
        sigma_theta = cfg.sigma_theta * grow_theta
        compiled = self.use_kernels and n <= MAX_SUMMED
        sigmas = np.array([sigma_along, cfg.sigma_across, sigma_theta])
        if compiled and len(self._passes) == 2:
            # Both passes in one compiled call (agents.kernels.match_passes, the loops of the
            # numpy code below). The headings' cosines and sines stay numpy's: the coarse
            # pass's, and the fine pass's around each heading the coarse pass can pick.
            (along, across, turn), (fine_along, fine_across, fine_turn) = self._passes
            turn, fine_turn = turn * grow_theta, fine_turn * grow_theta
            headings = predicted[2] + turn
            picked = predicted[2] + self._turn_values * grow_theta
            fine_headings = picked[:, None] + fine_turn[None, :]
            best, best_total, base_score = match_passes(
                np.asarray(predicted, dtype=np.float64),
                c,
                s,
                along * grow_xy,
                across,
                turn,
                np.cos(headings),
                np.sin(headings),
                fine_along * grow_xy,
                fine_across,
                fine_turn,
                np.cos(fine_headings),
                np.sin(fine_headings),
                self._heading_of,
                self._zero,
                sigmas,
                cfg.prior_weight * n,
                field,
                float(origin[0]),
                float(origin[1]),
                float(res),
                points,
            )
        else:
            best, best_total, base_score = self._match_passes(
                predicted, c, s, grow_xy, grow_theta, sigmas, n, points, compiled
            )
        self._matched = True
        if best_total < base_score + cfg.min_gain * n:
            return predicted
        best = best.copy()
        best[2] = wrap_angle(float(best[2]))
        return best

    def _match_passes(
        self,
        predicted: np.ndarray,
        c: float,
        s: float,
        grow_xy: float,
        grow_theta: float,
        sigmas: np.ndarray,
        n: int,
        points: np.ndarray,
        compiled: bool,
    ) -> tuple[np.ndarray, float, float]:
        """:meth:`match`'s passes one at a time: the best pose, its total, the base score."""
        cfg = self.config
        grid = self.grid
        field, origin, res = self.field, grid.origin, grid.resolution
        best, best_total = predicted, -math.inf
        base_score = 0.0
        for k_pass, (along_unit, across, turn_unit) in enumerate(self._passes):
            along, turn = along_unit * grow_xy, turn_unit * grow_theta
            if compiled:
                # The loops of the numpy code below (agents.kernels.match_pass).
                headings = best[2] + turn
                candidates, scores, total = match_pass(
                    np.asarray(best, dtype=np.float64),
                    predicted,
                    c,
                    s,
                    along,
                    across,
                    turn,
                    np.cos(headings),
                    np.sin(headings),
                    sigmas,
                    cfg.prior_weight * n,
                    field,
                    float(origin[0]),
                    float(origin[1]),
                    float(res),
                    points,
                )
            else:
                candidates, scores, total = self._pass_numpy(
                    best, predicted, c, s, along, across, turn, sigmas, n, points
                )
            if k_pass == 0:
                base_score = float(scores[self._zero])  # the prediction itself
                best_total = base_score
            k = int(np.argmax(total))
            if total[k] > best_total:
                best, best_total = candidates[k], float(total[k])
        return best, best_total, base_score

    def _pass_numpy(
        self,
        best: np.ndarray,
        predicted: np.ndarray,
        c: float,
        s: float,
        along: np.ndarray,
        across: np.ndarray,
        turn: np.ndarray,
        sigmas: np.ndarray,
        n: int,
        points: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One pass of :meth:`match` with numpy: candidates, scores, scores minus prior."""
        cfg = self.config
        sigma_along, _, sigma_theta = (float(v) for v in sigmas)
        # Offsets along and across the heading, and of the heading itself.
        candidates = np.stack(
            [
                best[0] + c * along - s * across,
                best[1] + s * along + c * across,
                best[2] + turn,
            ],
            axis=1,
        )
        offset = candidates - predicted
        o_along = c * offset[:, 0] + s * offset[:, 1]
        o_across = -s * offset[:, 0] + c * offset[:, 1]
        # The motion prior: each correction costs, along the track most (odometry is
        # least wrong there per step, and the scan least informative in a corridor).
        penalty = (
            (o_along / sigma_along) ** 2
            + (o_across / cfg.sigma_across) ** 2
            + (offset[:, 2] / sigma_theta) ** 2
        )
        grid = self.grid
        score = self._scores if self.use_kernels else self._scores_numpy
        scores = score(self.field, grid.origin, grid.resolution, points, candidates)
        total = scores - cfg.prior_weight * n * penalty
        return candidates, scores, total

    @staticmethod
    def _scores(
        field: np.ndarray,
        origin: tuple[float, float],
        res: float,
        points: np.ndarray,
        poses: np.ndarray,
    ) -> np.ndarray:
        """Summed field (bilinear) at the robot-frame points seen from each pose: ``(k,)``.

        Zero outside the grid. Compiled (:func:`agents.kernels.scan_scores`, the numbers of
        :meth:`_scores_numpy`, bit for bit) for scans of up to ``MAX_SUMMED`` points.
        """
        if len(points) > MAX_SUMMED:
            return ScanMatchingMapper._scores_numpy(field, origin, res, points, poses)
        headings = poses[:, 2]
        return scan_scores(
            field,
            float(origin[0]),
            float(origin[1]),
            float(res),
            np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2),
            np.ascontiguousarray(poses, dtype=np.float64),
            np.cos(headings),
            np.sin(headings),
        )

    @staticmethod
    def _scores_numpy(
        field: np.ndarray,
        origin: tuple[float, float],
        res: float,
        points: np.ndarray,
        poses: np.ndarray,
    ) -> np.ndarray:
        """:meth:`_scores` with numpy and ``scipy.ndimage.map_coordinates``."""
        c, s = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
        x = poses[:, 0:1] + c * points[:, 0] - s * points[:, 1]  # (k, n)
        y = poses[:, 1:2] + s * points[:, 0] + c * points[:, 1]
        # Bilinear interpolation between cell centres (zero outside the grid).
        coords = np.stack([(y - origin[1]) / res - 0.5, (x - origin[0]) / res - 0.5])
        value = ndimage.map_coordinates(field, coords.reshape(2, -1), order=1, cval=0.0)
        value = value.reshape(x.shape)
        return np.sum(value, axis=1)


def _gaussian_stamp(sigma: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row and column offsets and weights (summing to 1) of a truncated Gaussian."""
    half = max(1, int(math.ceil(3.0 * sigma)))
    dr, dc = np.mgrid[-half : half + 1, -half : half + 1]
    weight = np.exp(-(dr**2 + dc**2) / (2.0 * sigma**2))
    return dr.ravel(), dc.ravel(), (weight / weight.sum()).ravel()


def _steps(half_width: float, step: float) -> np.ndarray:
    n = int(round(half_width / step))
    return np.arange(-n, n + 1) * step


class OwnMapper(Protocol):
    """What an explorer's own mapper offers (:class:`ScanMatchingMapper` and
    :class:`~agents.scan_matching.CorrelativeMapper` both do)."""

    grid: OccupancyGrid
    pose: np.ndarray | None

    def reset(self) -> None:
        """Forget the map and the pose."""

    def update(self, odometry_pose: np.ndarray, ranges: np.ndarray) -> np.ndarray:
        """Take one odometry pose and scan; returns the corrected pose."""

    def near_echoes(self, box: tuple[slice, slice] | None = None, reach: int = 1) -> np.ndarray:
        """Cells within ``reach`` cells of an echo point."""


#: The own mappers an explorer can keep, by :attr:`MappingExplorer.mapper_kind`.
MAPPER_KINDS = ("scan_matching", "correlative", "graph")


def check_mapper_kind(kind: object) -> None:
    """Raise a ValueError naming ``kind`` and the valid ones unless it is in MAPPER_KINDS."""
    if kind not in MAPPER_KINDS:
        raise ValueError(f"unknown mapper_kind {kind!r}; valid: {', '.join(MAPPER_KINDS)}")


def build_own_mapper(
    kind: str,
    explorer: Explorer,
    matcher: CorrelativeConfig | None = None,
    calibration: str = "none",
) -> OwnMapper:
    """A new own mapper of ``kind`` (see :data:`MAPPER_KINDS`) for ``explorer``'s robot.

    The mapper's grid has the shape, resolution and sensor model of the env's grid; it is
    built only from what the robot knows (its sonar geometry, its own size).

    Args:
        kind: The mapper kind.
        explorer: The explorer whose robot the mapper serves.
        matcher: Settings of the correlative matcher: the ``"correlative"`` mapper's, or the
            front end of the ``"graph"`` one (``LoopClosingConfig.front``; its back end keeps
            its defaults). None: the defaults.
        calibration: The explorer's ``odometry_calibration``: with ``"bench"`` the
            correlative matcher's filter starts from the robot's bench calibration, over
            ``matcher`` (:func:`agents.calibration.calibrated_mapper_settings`).

    Raises:
        ValueError: for an unknown kind, naming the valid ones, ``matcher`` with
            ``"scan_matching"``, or an unknown calibration.
    """
    check_mapper_kind(kind)
    matcher = calibrated_mapper_settings(kind, calibration, explorer._env.config, matcher)
    args = (explorer.grid, explorer.sonar_angles, explorer.robot_radius, explorer.max_range)
    if kind == "correlative":
        return CorrelativeMapper(*args, matcher)
    if kind == "graph":
        from agents.slam import LoopClosingConfig, LoopClosingMapper

        return LoopClosingMapper(
            *args, None if matcher is None else LoopClosingConfig(front=matcher)
        )
    if matcher is not None:
        raise ValueError(
            f"matcher settings are for mapper_kind 'correlative' or 'graph', not {kind!r}"
        )
    return ScanMatchingMapper(*args)


class MappingExplorer(Explorer):
    """An explorer that may plan on its own scan-matched map instead of the env's grid.

    Subclasses call :meth:`reset_mapper` in ``reset`` and :meth:`localized_pose` at the top
    of ``act``; :attr:`belief` is the grid to plan on.

    A subclass's ``config`` (a dataclass) has the field ``mapper_kind``: which own mapper
    :meth:`reset_mapper` builds (see :attr:`mapper_kind`).

    Attributes:
        matcher_settings: Settings of the correlative matcher (the ``"graph"`` mapper's
            front end) that :meth:`reset_mapper` builds the own map with, under the bench
            calibration of ``config.odometry_calibration``; None (the default): the
            defaults. Set it before ``reset``.
    """

    mapper: OwnMapper | None = None
    matcher_settings: CorrelativeConfig | None = None
    config: Any
    _obstacle_costs: ObstacleCosts | None = None
    _revisits: Revisits | None = None
    _steps: int = 0

    @property
    def mapper_kind(self) -> str:
        """The own mapper :meth:`reset_mapper` builds (``config.mapper_kind``).

        ``"correlative"`` (:class:`~agents.scan_matching.CorrelativeMapper`, the default),
        ``"scan_matching"`` (:class:`ScanMatchingMapper`: cheaper, but it loses the robot
        more) or ``"graph"`` (experimental, :class:`~agents.slam.LoopClosingMapper`).
        Setting it replaces the config (a bad kind raises at once); set it before ``reset``.
        """
        return str(self.config.mapper_kind)

    @mapper_kind.setter
    def mapper_kind(self, kind: str) -> None:
        self.config = dataclasses.replace(self.config, mapper_kind=kind)

    @property
    def belief(self) -> OccupancyGrid:
        """The grid the explorer plans on: its own scan-matched map, or the env's grid."""
        return self.mapper.grid if self.mapper is not None else self.grid

    def _note_view(self, pose: np.ndarray) -> None:
        """Note what the robot stands close enough to to re-sense (:mod:`agents.revisit`).

        Both explorers' configs have ``revisit_interval`` (None: never look again, nothing
        to note) and ``view_distance``; ``_steps`` counts the explorer's steps.
        """
        cfg = self.config
        if cfg.revisit_interval is None:
            return
        self._revisits = note_view(
            self._revisits,
            self.belief,
            pose,
            self._steps,
            view_distance=cfg.view_distance,
            body_radius=self.robot_radius,
            max_range=self.max_range,
            interval=cfg.revisit_interval,
            control_dt=self.control_dt,
        )

    def reset_mapper(self, localize: bool) -> None:
        """Forget the own map and the obstacle costs kept for it; a new map if ``localize``."""
        self.mapper = None
        self._obstacle_costs = None
        if localize:
            self.mapper = build_own_mapper(
                self.mapper_kind,
                self,
                self.matcher_settings,
                calibration=self.config.odometry_calibration,
            )

    def obstacle_costs(
        self,
        occupied: np.ndarray,
        box: tuple[slice, slice],
        inflation: float,
        clearance: float = 0.0,
        clearance_cost: float = 0.0,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """:func:`agents.planning.obstacle_costs` of the obstacles in ``box`` of :attr:`belief`.

        The same arrays, kept from one plan to the next over the whole grid and recomputed
        only near the cells whose occupancy changed (:class:`agents.planning.ObstacleCosts`).
        """
        grid = self.belief
        key = (grid.shape, grid.resolution, inflation, clearance, clearance_cost)
        costs = self._obstacle_costs
        if costs is None or key != (
            costs.shape,
            costs.resolution,
            costs.inflation,
            costs.clearance,
            costs.clearance_cost,
        ):
            costs = ObstacleCosts(grid.shape, grid.resolution, inflation, clearance, clearance_cost)
            self._obstacle_costs = costs
        return costs(occupied, box)

    def localized_pose(self, observation: dict[str, np.ndarray], localize: bool) -> np.ndarray:
        """The odometry pose, corrected by scan matching if ``localize``."""
        pose = np.asarray(observation["odometry"][:3], dtype=np.float64)
        if localize:
            if self.mapper is None:
                raise RuntimeError("call reset(seed) after env.reset() before act()")
            pose = self.mapper.update(pose, observation["sonar"])
        return pose

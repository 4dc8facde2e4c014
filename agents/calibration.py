"""Odometry calibration on a bench: the robot's systematic errors measured before it explores.

The paper separates odometry errors into systematic and non-systematic ones (section 4.3,
Table 2) and notes that "Systematic errors can be compensated after a deep investigation
of the working robot, but non-systematic errors cannot be eliminated." Borenstein and
Feng's UMBmark (1996) is the classic such investigation: the robot drives a square path
clockwise and counter-clockwise on a bench, its end position is measured by hand, and the
differences give its wheel-diameter and wheelbase errors.

:func:`calibrate_odometry` does that for a simulated robot. It builds a bench: an empty
arena driven by the same robot (body, wheels, encoders and odometry errors: the explorer's
env config with only its world replaced), drives it around squares in both directions
steering by its own odometry, and measures its true pose at each corner (the bench's tape
measure: the only use of the true pose, on the bench and never while exploring). A least
squares fit then finds the three factors of the pose filter's odometry model
(:class:`agents.scan_matching.CalibratingFilter`): the distance factor, the turn factor and
the turn per metre, such that the odometry's increments, corrected by them and integrated
as the filter does, reach the measured corners. Several squares average out the wheels'
random travel error; the spread of the factors fitted to each pair of squares says how well
they are known, and the changes of the heading residual from corner to corner how large the
heading's random error is.

The explorers' correlative own mapper then starts from the calibrated factors with priors
as wide as their uncertainty (:meth:`OdometryCalibration.filter_config`) instead of from 1
with 15 % priors; the scan matching still refines them. The value-iteration and frontier
explorers do this by default (``odometry_calibration="bench"``, cached per robot in the
process); ``"none"`` leaves the calibration to the scan matching alone.

Measured with ``scripts/eval_localization.py`` (docs/localization.md, "Calibrated on a bench").
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.scan_matching import CorrelativeConfig, FilterConfig, odometry_increment, relative
from occgrid_env.config import EnvConfig, WorldConfig
from occgrid_env.worlds.world import World

__all__ = [
    "CALIBRATIONS",
    "OdometryCalibration",
    "bench_calibration",
    "calibrate_odometry",
    "calibrated_mapper_settings",
    "check_calibration",
]

#: The values of the explorers' ``odometry_calibration`` setting.
CALIBRATIONS = ("bench", "none")


def check_calibration(value: object) -> None:
    """Raise ValueError unless ``value`` is one of :data:`CALIBRATIONS`."""
    if value not in CALIBRATIONS:
        raise ValueError(
            f"odometry_calibration must be one of {', '.join(map(repr, CALIBRATIONS))}, "
            f"got {value!r}"
        )


#: Length over which a heading residual weighs like a position residual (m per rad).
_HEADING_WEIGHT = 0.1


@dataclass(frozen=True)
class OdometryCalibration:
    """The odometry model's factors found on the bench, with their standard errors.

    Attributes:
        distance: Distance factor (true distance per odometry distance).
        turn: Turn factor (true turn per odometry turn).
        turn_per_metre: Turn per metre driven that the odometry misses (rad/m).
        distance_sd, turn_sd, turn_per_metre_sd: Their standard errors: the spread of
            the factors fitted to each pair of squares over the square root of the pairs.
        heading_noise_per_metre: The heading's random error, as a variance per metre
            driven (rad^2/m), measured from the fit's heading residuals at the corners
            (the squares of their changes over each leg and turn regressed on its distance
            and turn, non-negative).
        heading_noise_per_radian: Likewise per radian turned (rad^2/rad).
        squares: Squares driven.
        residual_m: Root mean square of the fit's position residuals at the corners (m).
    """

    distance: float
    turn: float
    turn_per_metre: float
    distance_sd: float
    turn_sd: float
    turn_per_metre_sd: float
    heading_noise_per_metre: float
    heading_noise_per_radian: float
    squares: int
    residual_m: float

    @property
    def factors(self) -> tuple[float, float, float]:
        """``(distance, turn, turn_per_metre)``, as ``FilterConfig.start_factors`` takes them."""
        return (self.distance, self.turn, self.turn_per_metre)

    def filter_config(
        self, base: FilterConfig | None = None, widen: float = 3.0, floor: float = 0.002
    ) -> FilterConfig:
        """``base`` starting from these factors, its priors ``widen`` standard errors wide.

        The distance and turn factors share one prior (``scale_sigma``): the wider of the
        two, at least ``floor``; the turn per metre's (``curve_sigma``) is at least
        ``floor`` rad/m. The heading's noise per metre and per radian (``drift_noise``,
        ``turn_noise``) become the bench's measurement where that is larger than
        ``base``'s.
        """
        base = base or FilterConfig()
        return dataclasses.replace(
            base,
            start_factors=self.factors,
            scale_sigma=max(widen * max(self.distance_sd, self.turn_sd), floor),
            curve_sigma=max(widen * self.turn_per_metre_sd, floor),
            drift_noise=max(base.drift_noise, self.heading_noise_per_metre),
            turn_noise=max(base.turn_noise, self.heading_noise_per_radian),
        )


def _bench_world(config: EnvConfig, side: float) -> World:
    """An empty arena for squares of ``side`` m either way from the start, which faces +x
    at the middle of its left side: counter-clockwise squares lie above it, clockwise
    ones below."""
    res = config.grid.resolution
    margin = 0.3  # from the squares to the walls: beyond the sonar, room for the body
    n = int(math.ceil((2 * side + 2 * margin) / res))
    wall = 2
    occupied = np.zeros((n, n), dtype=bool)
    occupied[:wall, :] = occupied[-wall:, :] = True
    occupied[:, :wall] = occupied[:, -wall:] = True
    return World("calibration bench", occupied, res, (0.0, 0.0), (margin, 0.5 * n * res, 0.0))


def _bench_env(config: EnvConfig, side: float) -> Any:
    """The bench: ``config``'s robot, wheels and odometry in :func:`_bench_world`."""
    from occgrid_env.env import OccGridEnv

    bench = dataclasses.replace(
        config,
        world=WorldConfig(name="calibration bench"),
        coverage_target=1.0,
        observe_map=False,
        observe_local_map=False,
        observe_ego_map=False,
        ego_map_frontier=False,
    )
    return OccGridEnv(bench, world=_bench_world(config, side))


def _increments(poses: np.ndarray) -> np.ndarray:
    """The odometry's per-step ``(distance, turn)``, as the correlative mapper takes them
    (:func:`agents.scan_matching.odometry_increment`)."""
    return np.array([odometry_increment(a, b) for a, b in zip(poses[:-1], poses[1:], strict=True)])


def _integrate(start: np.ndarray, steps: np.ndarray, factors: np.ndarray) -> np.ndarray:
    """Poses after each increment, corrected as the filter predicts (midpoint heading)."""
    kd, kt, curve = factors
    d = kd * steps[:, 0]
    dtheta = kt * steps[:, 1] + curve * steps[:, 0]
    theta = start[2] + np.concatenate(([0.0], np.cumsum(dtheta)))
    mid = theta[:-1] + 0.5 * dtheta
    x = start[0] + np.concatenate(([0.0], np.cumsum(d * np.cos(mid))))
    y = start[1] + np.concatenate(([0.0], np.cumsum(d * np.sin(mid))))
    return np.stack([x, y, theta], axis=1)


def _drive_square(
    env: Any, side: float, direction: int, speed: float, seed: int
) -> tuple[np.ndarray, np.ndarray, list[int], np.ndarray]:
    """Drive one square (``direction`` +1 counter-clockwise, -1 clockwise) by odometry.

    Returns the odometry poses of every step, the true start pose, the step indices of the
    corners (after each leg and each turn) and the true poses there.
    """
    obs, info = env.reset(seed=seed)
    odometry = [np.asarray(info["estimated_pose"], dtype=np.float64)[:3].copy()]
    start = np.asarray(info["true_pose"], dtype=np.float64)[:3].copy()
    marks: list[int] = []
    truths: list[np.ndarray] = []

    def step(action: tuple[float, float]) -> None:
        nonlocal info
        _, _, terminated, truncated, info = env.step(np.asarray(action, dtype=np.float32))
        if terminated or truncated:
            raise RuntimeError("the calibration bench's episode ended inside a square")
        odometry.append(np.asarray(info["estimated_pose"], dtype=np.float64)[:3].copy())

    def mark() -> None:
        marks.append(len(odometry) - 1)
        truths.append(np.asarray(info["true_pose"], dtype=np.float64)[:3].copy())

    for _ in range(4):
        origin = odometry[-1]
        while math.hypot(*(odometry[-1][:2] - origin[:2])) < side:
            step((speed, speed))
        mark()
        heading = odometry[-1][2]
        turned = 0.0
        while turned < 0.5 * math.pi:
            step((-0.5 * speed * direction, 0.5 * speed * direction))
            turned = abs(relative(np.array([0.0, 0.0, heading]), odometry[-1])[2])
        mark()
    return np.asarray(odometry), start, marks, np.asarray(truths)


def _fit(runs: list[tuple[np.ndarray, np.ndarray, list[int], np.ndarray]]) -> np.ndarray:
    """The factors whose corrected odometry best reaches the measured corners (least
    squares over the corners' positions, and headings at ``_HEADING_WEIGHT`` m per rad)."""
    from scipy.optimize import least_squares

    def residuals(factors: np.ndarray) -> np.ndarray:
        out = []
        for steps, start, marks, truths in runs:
            poses = _integrate(start, steps, factors)[marks]
            out.append(poses[:, 0] - truths[:, 0])
            out.append(poses[:, 1] - truths[:, 1])
            dtheta = (poses[:, 2] - truths[:, 2] + math.pi) % (2 * math.pi) - math.pi
            out.append(_HEADING_WEIGHT * dtheta)
        return np.concatenate(out)

    fit = least_squares(residuals, np.array([1.0, 1.0, 0.0]), x_scale=[0.01, 0.01, 0.01])
    return np.asarray(fit.x, dtype=np.float64)


def calibrate_odometry(
    config: EnvConfig,
    squares: int = 4,
    side: float = 0.5,
    speed: float = 0.5,
    seed: int = 0,
) -> OdometryCalibration:
    """Measure the robot's odometry factors on a bench (see the module docstring).

    Args:
        config: The env config whose robot, wheels and odometry errors are calibrated (its
            world, sensors' use and rewards do not matter: the bench replaces the world).
        squares: Squares driven in each direction (with one, the factors' spread cannot
            be measured and their standard errors are taken as 0.01).
        side: Side of a square (m).
        speed: Wheel command on the legs (the turns use half of it).
        seed: Seed of the bench's first episode (each square gets the next one).

    Raises:
        ValueError: for ``squares < 1`` or a side or speed out of range.
    """
    if not (isinstance(squares, int) and squares >= 1):
        raise ValueError(f"squares must be an integer >= 1, got {squares!r}")
    if not (math.isfinite(side) and 0.05 <= side <= 5.0):
        raise ValueError(f"side must be in [0.05, 5] m, got {side!r}")
    if not (math.isfinite(speed) and 0 < speed <= 1):
        raise ValueError(f"speed must be in (0, 1] (a wheel command), got {speed!r}")
    from scipy.optimize import nnls

    env = _bench_env(config, side)
    runs = []
    try:
        for k in range(2 * squares):
            direction = 1 if k % 2 == 0 else -1
            runs.append(_drive_square(env, side, direction, speed, seed + k))
    finally:
        env.close()
    prepared = [(_increments(odo), start, marks, truths) for odo, start, marks, truths in runs]
    factors = _fit(prepared)
    # Standard errors from the spread of the factors fitted to each pair of squares (one
    # each way): a square's residuals are a random walk, correlated from corner to corner,
    # so the fit's own covariance would claim too much.
    pairs = np.array([_fit(prepared[k : k + 2]) for k in range(0, len(prepared), 2)])
    sd = pairs.std(axis=0, ddof=1) / math.sqrt(len(pairs)) if len(pairs) > 1 else np.full(3, 0.01)
    # The heading's random walk: each leg's and turn's change of the heading residual is
    # independent of the others', of variance q_d * distance + q_t * turn over it.
    design, squared, position = [], [], []
    for steps, start, marks, truths in prepared:
        poses = _integrate(start, steps, factors)
        ends = [0, *marks]
        driven = np.concatenate(([0.0], np.cumsum(np.abs(steps[:, 0]))))[ends]
        turned = np.concatenate(([0.0], np.cumsum(np.abs(steps[:, 1]))))[ends]
        error = np.concatenate(([0.0], poses[marks, 2] - truths[:, 2]))
        change = (np.diff(error) + math.pi) % (2 * math.pi) - math.pi
        design.append(np.stack([np.diff(driven), np.diff(turned)], axis=1))
        squared.append(change**2)
        position.append(np.hypot(*(poses[marks, :2] - truths[:, :2]).T))
    noise, _ = nnls(np.concatenate(design), np.concatenate(squared))
    return OdometryCalibration(
        distance=float(factors[0]),
        turn=float(factors[1]),
        turn_per_metre=float(factors[2]),
        distance_sd=float(sd[0]),
        turn_sd=float(sd[1]),
        turn_per_metre_sd=float(sd[2]),
        heading_noise_per_metre=float(noise[0]),
        heading_noise_per_radian=float(noise[1]),
        squares=2 * squares,
        residual_m=float(np.sqrt(np.mean(np.concatenate(position) ** 2))),
    )


_BENCH: dict[tuple[Any, ...], OdometryCalibration] = {}


def bench_calibration(config: EnvConfig) -> OdometryCalibration:
    """:func:`calibrate_odometry` with its defaults, once per robot in the process.

    Keyed by the config's robot and odometry sections (and the grid's cell size, which
    sizes the bench), so envs that differ in world, sensors' use or rewards share one
    calibration, as one robot would.
    """
    key = (config.robot, config.odometry, config.grid.resolution)
    if key not in _BENCH:
        _BENCH[key] = calibrate_odometry(config)
    return _BENCH[key]


def calibrated_mapper_settings(
    mapper_kind: str | None,
    calibration: str,
    config: EnvConfig,
    base: CorrelativeConfig | None = None,
) -> CorrelativeConfig | None:
    """The own mapper's settings for an explorer's ``odometry_calibration``.

    With ``"bench"`` and a mapper with a correlative matcher (``"correlative"``, or the
    ``"graph"`` mapper's front end), ``base`` (None: the default :class:`CorrelativeConfig`)
    with its filter started from :func:`bench_calibration` of ``config``'s robot
    (:meth:`OdometryCalibration.filter_config` over ``base``'s filter); ``base`` as it is
    otherwise (None: the mapper's defaults). The bench drives a copy of
    this robot in a world of its own; the explorer never reads the config's odometry
    settings.
    """
    check_calibration(calibration)
    if mapper_kind not in ("correlative", "graph") or calibration != "bench":
        return base
    base = base or CorrelativeConfig()
    return dataclasses.replace(base, filter=bench_calibration(config).filter_config(base.filter))

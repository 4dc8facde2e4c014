"""Differential drive: wheel commands, the actual (imperfect) wheels and their encoders.

The commanded wheel speeds turn the motors; the encoders count motor rotation (quantised);
the ground moves by what the *actual* wheels roll, which differs from the nominal geometry by
the systematic errors of the paper's Table 2 (unequal wheel diameters, wheelbase error, a
scale error of both wheels) and by non-systematic ones (its "uneven floor, slippage of
wheels"): a random error of each wheel's travel whose variance grows with the distance the
wheel rolled (Borenstein's and Siegwart's model, Sigma = diag(k |ds_r|, k |ds_l|)), and an
optional relative slip per step. All randomness comes from the env's RNG, so a seed fixes
the drift and different seeds drift differently. Dead reckoning from the encoder counts with
the nominal geometry lives in :mod:`occgrid_env.odometry`.
"""

from __future__ import annotations

import math
from typing import TypeVar

import numpy as np

from occgrid_env.config import OdometryConfig, RobotConfig

__all__ = ["DifferentialDrive"]


class DifferentialDrive:
    """The wheels of the robot, with the actual geometry hidden from the estimator.

    Args:
        robot: Nominal geometry and speed limit.
        errors: Encoder resolution and odometry error model.
    """

    def __init__(self, robot: RobotConfig, errors: OdometryConfig) -> None:
        self.robot = robot
        self.errors = errors
        # Borenstein: E_d = D_R / D_L with the mean diameter scaled by wheel_scale.
        mean_radius = robot.wheel_radius * errors.wheel_scale
        e_d = errors.wheel_diameter_ratio
        self.actual_left_radius = 2.0 * mean_radius / (1.0 + e_d)
        self.actual_right_radius = e_d * self.actual_left_radius
        self.actual_axle = robot.axle_length * errors.wheelbase_ratio
        # k of the non-systematic travel error: variance (m^2) per metre a wheel rolls.
        self._travel_variance = errors.travel_noise_std**2
        # Plain floats, not 2-element arrays: numpy's per-call overhead would cost more than
        # the arithmetic (this runs every control step).
        self._angle = (0.0, 0.0)  # motor angles left, right (rad), exact
        self._ticks = (0, 0)  # encoder counts left, right
        self._previous_rate = (0.0, 0.0)

    @property
    def motor_angle(self) -> np.ndarray:
        """Exact motor angles (left, right) in rad since the last reset (a copy)."""
        return np.array(self._angle)

    @property
    def encoder_ticks(self) -> np.ndarray:
        """Encoder counts (left, right) since the last reset (a copy)."""
        return np.array(self._ticks, dtype=np.int64)

    def reset(self) -> None:
        """Zero the motor angles and encoder counts; the wheels stand still."""
        self._angle = (0.0, 0.0)
        self._ticks = (0, 0)
        self._previous_rate = (0.0, 0.0)

    def command(
        self, action: np.ndarray | tuple[float, float], rng: np.random.Generator
    ) -> tuple[float, float, tuple[float, float]]:
        """Turn the wheels for one control step.

        Args:
            action: Wheel speeds (left, right) as fractions of the maximum, in [-1, 1].
            rng: Source of the non-systematic wheel errors (the env's RNG).

        Returns:
            The body's forward speed (m/s), turn rate (rad/s) over the step, and the encoder
            increments (left, right) in rad of wheel rotation (quantised).
        """
        robot, errors = self.robot, self.errors
        dt = robot.control_dt
        # Plain floats: numpy on two-element arrays costs more than the arithmetic.
        scale = robot.max_speed / robot.wheel_radius
        rate_left, rate_right = float(action[0]) * scale, float(action[1]) * scale
        # Pymunk applies a new velocity from the second physics substep on (velocities are
        # solved after positions are integrated), so the motors turn at the previous rate
        # for one substep: the actuation latency the encoders see too.
        latency = dt / robot.physics_substeps
        prev_left, prev_right = self._previous_rate
        self._previous_rate = (rate_left, rate_right)
        old_left, old_right = self._angle
        angle_left = old_left + (prev_left * latency + rate_left * (dt - latency))
        angle_right = old_right + (prev_right * latency + rate_right * (dt - latency))
        self._angle = (angle_left, angle_right)

        resolution = errors.encoder_resolution
        if resolution > 0:
            ticks_left = math.floor(angle_left / resolution)
            ticks_right = math.floor(angle_right / resolution)
            old_ticks_left, old_ticks_right = self._ticks
            increment = (
                (ticks_left - old_ticks_left) * resolution,
                (ticks_right - old_ticks_right) * resolution,
            )
            self._ticks = (ticks_left, ticks_right)
        else:
            increment = (angle_left - old_left, angle_right - old_right)

        travel_left = rate_left * dt * self.actual_left_radius
        travel_right = rate_right * dt * self.actual_right_radius
        if errors.slip_std > 0:
            slip_left, slip_right = rng.normal(0.0, errors.slip_std, size=2).tolist()
            travel_left *= 1.0 + slip_left
            travel_right *= 1.0 + slip_right
        if self._travel_variance > 0:
            # Each wheel's travel errs with a variance proportional to the distance it rolled
            # (Sigma = diag(k |ds_r|, k |ds_l|)): independent per step, so the errors of a
            # route add up like a random walk in the distance driven, not in time or steps.
            noise_left, noise_right = rng.standard_normal(2).tolist()
            travel_left += math.sqrt(self._travel_variance * abs(travel_left)) * noise_left
            travel_right += math.sqrt(self._travel_variance * abs(travel_right)) * noise_right
        forward_speed = 0.5 * (travel_left + travel_right) / dt
        turn_rate = (travel_right - travel_left) / (self.actual_axle * dt)
        return forward_speed, turn_rate, increment

    @property
    def max_turn_rate(self) -> float:
        """Nominal turn rate when spinning in place at full speed (rad/s)."""
        return 2.0 * self.robot.max_speed / self.robot.axle_length


AngleT = TypeVar("AngleT", float, np.ndarray)


def wrap_angle(angle: AngleT) -> AngleT:
    """Wrap an angle (rad), or each of an array of angles, to [-pi, pi).

    The project's one angle wrap: the env, the metrics and the explorers all use it.
    """
    return (angle + math.pi) % (2.0 * math.pi) - math.pi

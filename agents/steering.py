"""Sonar and steering helpers shared by the classic explorers.

Angles are in radians, relative to the robot's heading and counter-clockwise; ranges are the
env's sonar readings in metres from the body surface (``max_range`` means no echo). Wheel
speeds are fractions of the maximum in [-1, 1], ordered (left, right).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "angle_difference",
    "avoidance_turn",
    "heading_to_wheels",
    "sector_min",
    "wheels",
    "wrap_angle",
]


def wrap_angle(angle: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def angle_difference(a: float, b: float) -> float:
    """The signed angle from ``b`` to ``a``, in [-pi, pi)."""
    return wrap_angle(a - b)


def _offsets(angles: np.ndarray, center: float) -> np.ndarray:
    return (np.asarray(angles) - center + math.pi) % (2.0 * math.pi) - math.pi


def sector_min(
    ranges: np.ndarray, angles: np.ndarray, center: float, half_width: float, default: float
) -> float:
    """The smallest reading among the beams within ``half_width`` of ``center``.

    Args:
        ranges: One reading per beam (m).
        angles: Beam directions relative to the heading (rad).
        center: Direction of the sector's middle (rad, relative to the heading).
        half_width: Half the sector's opening (rad); beams on its edge count.
        default: Returned when no beam lies in the sector (e.g. ``max_range``).
    """
    inside = np.abs(_offsets(angles, center)) <= half_width + 1e-9
    if not np.any(inside):
        return float(default)
    return float(np.min(np.asarray(ranges)[inside]))


def avoidance_turn(
    ranges: np.ndarray, angles: np.ndarray, safe_distance: float, half_width: float = math.pi / 2
) -> float:
    """A turn away from close objects in front, as a fraction of a full turn in [-1, 1].

    Every beam within ``half_width`` of the heading that reads closer than ``safe_distance``
    pushes the robot away from its side, harder the closer the echo and the nearer the beam
    is to straight ahead. Positive means turn left (counter-clockwise). An object dead ahead
    with nothing else to break the tie turns the robot left.

    Args:
        ranges: One reading per beam (m).
        angles: Beam directions relative to the heading (rad).
        safe_distance: Readings at or beyond this distance are ignored (m).
        half_width: Only beams within this angle of the heading count (rad).

    Returns:
        0 when nothing is close; otherwise the signed turn command.
    """
    if safe_distance <= 0:
        return 0.0
    r = np.asarray(ranges, dtype=np.float64)
    offsets = _offsets(angles, 0.0)
    front = (np.abs(offsets) <= half_width + 1e-9) & (r < safe_distance)
    if not np.any(front):
        return 0.0
    closeness = 1.0 - r[front] / safe_distance  # (0, 1]
    weight = closeness * np.cos(offsets[front] * (0.5 * math.pi / max(half_width, 1e-9)))
    # An echo on the right (negative offset) pushes left, and vice versa.
    side = -np.sign(offsets[front])
    push = float(np.sum(weight * side))
    ahead = float(np.sum(weight[side == 0]))
    if ahead > 0 and abs(push) < 1e-9:
        push = ahead
    elif ahead > 0:
        push += math.copysign(ahead, push)
    return float(np.clip(push, -1.0, 1.0))


def heading_to_wheels(
    heading_error: float,
    speed: float = 1.0,
    turn_gain: float = 1.5,
    turn_in_place: float = math.pi / 2,
) -> np.ndarray:
    """Wheel speeds that turn the robot towards a direction while driving.

    The forward speed falls with ``cos`` of the heading error and is zero beyond
    ``turn_in_place``, so the robot turns on the spot towards a direction behind it.

    Args:
        heading_error: Desired direction minus the current heading (rad; positive is left).
        speed: Forward speed when aligned, as a fraction of the maximum in [0, 1].
        turn_gain: Turn command per radian of error.
        turn_in_place: Errors beyond this (rad) turn on the spot.

    Returns:
        ``float32`` (left, right) wheel speeds in [-1, 1].
    """
    err = wrap_angle(heading_error)
    turn = float(np.clip(turn_gain * err, -1.0, 1.0))
    if abs(err) >= turn_in_place:
        forward = 0.0
    else:
        forward = speed * max(0.0, math.cos(err * (0.5 * math.pi / turn_in_place)))
    return wheels(forward, turn)


def wheels(forward: float, turn: float) -> np.ndarray:
    """(left, right) wheel speeds for a forward and a turn command, scaled into [-1, 1].

    Args:
        forward: Forward command in [-1, 1].
        turn: Turn command in [-1, 1]; positive turns left.
    """
    left, right = forward - turn, forward + turn
    scale = max(1.0, abs(left), abs(right))
    return np.array([left / scale, right / scale], dtype=np.float32)

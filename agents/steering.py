"""Sonar and steering helpers shared by the classic explorers.

Angles are in radians, relative to the robot's heading and counter-clockwise; ranges are the
env's sonar readings in metres from the body surface (``max_range`` means no echo). Wheel
speeds are fractions of the maximum in [-1, 1], ordered (left, right).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from agents.kernels import choose_heading, travel_ahead
from occgrid_env.robot import wrap_angle

__all__ = [
    "avoidance_turn",
    "clip",
    "drive",
    "free_heading",
    "free_travel",
    "heading_to_wheels",
    "sector_min",
    "Wander",
    "wheels",
    "wrap_angle",
]


def _offsets(angles: np.ndarray, center: float) -> np.ndarray:
    return wrap_angle(np.asarray(angles) - center)


def clip(value: float, low: float, high: float) -> float:
    """``float(np.clip(value, low, high))`` for one number, without numpy's call (about
    10 us a call): the same value, NaN and the sign of zero included."""
    return min(max(value, low), high)


@functools.lru_cache(maxsize=64)
def _sector(
    angles: bytes, dtype: str, center: float, center_type: str, half_width: float
) -> tuple[np.ndarray, np.ndarray]:
    """The beams' offsets from ``center`` and which lie within ``half_width`` of it.

    Read-only, computed once per beam layout and sector (an explorer asks for the same ones
    every step) exactly as :func:`sector_min` and :func:`avoidance_turn` computed them on
    every call. ``center_type`` (its type's name) keeps a numpy scalar centre, whose
    arithmetic may differ, apart from an equal float.
    """
    offsets = _offsets(np.frombuffer(angles, dtype=dtype), center)
    inside = np.abs(offsets) <= half_width + 1e-9
    offsets.flags.writeable = False
    inside.flags.writeable = False
    return offsets, inside


def _cached_sector(
    angles: np.ndarray, center: float, half_width: float
) -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(angles)
    return _sector(a.tobytes(), a.dtype.str, center, type(center).__name__, half_width)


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
    _, inside = _cached_sector(angles, center, half_width)
    if not inside.any():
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
    offsets, inside = _cached_sector(angles, 0.0, half_width)
    front = inside & (r < safe_distance)
    if not front.any():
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
    return clip(push, -1.0, 1.0)


def free_travel(
    ranges: np.ndarray,
    angles: np.ndarray,
    body_radius: float,
    max_range: float,
    margin: float = 0.005,
) -> float:
    """How far the robot can drive straight ahead before its body meets an echo (m).

    An echo at bearing ``a`` and range ``r`` lies at ``d = r + body_radius`` from the centre;
    it is in the way when its distance from the line of travel is under
    ``body_radius + margin``, and then it is met after ``d cos a - sqrt((R + m)^2 - y^2)``.

    Args:
        ranges: One reading per beam (m from the body surface).
        angles: Beam directions relative to the heading (rad).
        body_radius: The robot's radius (m).
        max_range: Readings at or beyond this are no echo.
        margin: Extra half width of the swept corridor (m).

    Returns:
        The free distance, ``max_range`` when nothing is in the way (0 if already touching).
    """
    r = np.asarray(ranges, dtype=np.float64)
    cos_a, sin_a = _trig(np.asarray(angles, dtype=np.float64).tobytes())
    half = body_radius + margin
    return travel_ahead(r, cos_a, sin_a, body_radius, max_range, half, half**2)


@functools.lru_cache(maxsize=32)
def _trig(angles: bytes) -> tuple[np.ndarray, np.ndarray]:
    """Cosines and sines of float64 angles (given as bytes), by numpy, kept for reuse.

    Explorers ask for the same beam directions every step; numpy computes them (a compiled
    ``cos`` need not round the same way), the loops in :mod:`agents.kernels` use them.
    """
    a = np.frombuffer(angles, dtype=np.float64)
    cos_a, sin_a = np.cos(a), np.sin(a)
    cos_a.flags.writeable = False
    sin_a.flags.writeable = False
    return cos_a, sin_a


@functools.lru_cache(maxsize=8)
def _bearings(angles: bytes, n_candidates: int) -> tuple[np.ndarray, np.ndarray]:
    """Cosines and sines of each beam's bearing seen from each candidate direction."""
    a = np.frombuffer(angles, dtype=np.float64)
    rel = a[None, :] - _candidates(n_candidates)[:, None]
    cos_rel, sin_rel = np.cos(rel), np.sin(rel)
    cos_rel.flags.writeable = False
    sin_rel.flags.writeable = False
    return cos_rel, sin_rel


@functools.lru_cache(maxsize=8)
def _candidates(n: int) -> np.ndarray:
    """``n`` directions evenly around the circle from -pi (read-only, built once per n)."""
    candidates = np.linspace(-math.pi, math.pi, n, endpoint=False)
    candidates.flags.writeable = False
    return candidates


def free_heading(
    ranges: np.ndarray,
    angles: np.ndarray,
    body_radius: float,
    max_range: float,
    desired: float,
    min_travel: float,
    margin: float = 0.005,
    n_candidates: int = 72,
) -> tuple[float, float]:
    """The direction nearest ``desired`` in which the robot can drive ``min_travel`` freely.

    A small vector-field-histogram: every candidate direction (``n_candidates`` around the
    robot) is scored by :func:`free_travel` along it; the one closest to ``desired`` with
    at least ``min_travel`` wins, else the one with the most room.

    Args:
        ranges: One reading per beam (m from the body surface).
        angles: Beam directions relative to the heading (rad).
        body_radius: The robot's radius (m).
        max_range: Readings at or beyond this are no echo.
        desired: Wanted direction relative to the heading (rad).
        min_travel: Free distance a direction needs (m).
        margin: Extra half width of the swept corridor (m).
        n_candidates: How many directions to try.

    Returns:
        The chosen direction relative to the heading (rad) and its free travel (m).
    """
    r = np.asarray(ranges, dtype=np.float64)
    a = np.asarray(angles, dtype=np.float64)
    candidates = _candidates(n_candidates)
    cos_rel, sin_rel = _bearings(a.tobytes(), n_candidates)
    half = body_radius + margin
    # The travel per candidate and the choice among them in one compiled pass
    # (agents.kernels.choose_heading, the numbers of the numpy steps it replaced).
    status, k, travel = choose_heading(
        r, cos_rel, sin_rel, candidates, desired, body_radius, max_range, half, half**2, min_travel
    )
    if status == 0:
        return wrap_angle(desired), float(max_range)
    if status == 1:
        # The desired direction itself when it is free (the candidates are coarse).
        own = free_travel(ranges, angles - desired, body_radius, max_range, margin)
        if own >= min_travel:
            return wrap_angle(desired), own
    return float(candidates[k]), float(travel)


class Wander:
    """A random walk for an explorer with nowhere to go: a new direction now and then.

    The frontier and value-iteration explorers both wander when their plan names no goal
    (nothing reachable left unexplored, or a plan that cannot be followed): they keep a
    world-frame direction, and draw a new one uniformly at random with probability
    ``change_prob`` per step and whenever the way along it is shut (less than ``min_travel``
    of free travel, at least :attr:`MIN_TRAVEL`).

    Args:
        min_travel: Free travel (m) the direction needs to stay.
        change_prob: Chance per step of a new direction anyway.
    """

    #: The least free travel that keeps a direction (m): without a floor, an explorer that
    #: needs no free travel on its path (the paper's way) would push into a wall for good.
    MIN_TRAVEL = 0.02

    def __init__(self, min_travel: float, change_prob: float = 0.02) -> None:
        self.min_travel = max(float(min_travel), self.MIN_TRAVEL)
        self.change_prob = float(change_prob)
        self.direction: float | None = None

    def reset(self) -> None:
        """Forget the direction (the explorer has a goal again)."""
        self.direction = None

    def heading_error(
        self,
        ranges: np.ndarray,
        angles: np.ndarray,
        body_radius: float,
        max_range: float,
        theta: float,
        rng: np.random.Generator,
    ) -> float:
        """The heading error towards the wandering direction, drawn anew when due.

        Args:
            ranges: One reading per beam (m from the body surface).
            angles: Beam directions relative to the heading (rad).
            body_radius: The robot's radius (m).
            max_range: Readings at or beyond this are no echo.
            theta: The robot's heading (rad).
            rng: The explorer's random generator (one draw per step, two on a change).
        """
        shut = self.direction is not None and (
            free_travel(ranges, angles - (self.direction - theta), body_radius, max_range)
            < self.min_travel
        )
        if self.direction is None or shut or rng.random() < self.change_prob:
            self.direction = theta + float(rng.uniform(-math.pi, math.pi))
        return wrap_angle(self.direction - theta)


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
    turn = float(clip(turn_gain * err, -1.0, 1.0))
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


def drive(
    ranges: np.ndarray,
    angles: np.ndarray,
    body_radius: float,
    max_range: float,
    heading_error: float,
    *,
    speed: float = 0.8,
    turn_gain: float = 1.5,
    free_travel_min: float = 0.03,
    stop_distance: float = 0.01,
    slow_distance: float = 0.04,
    avoid_gain: float = 0.0,
    safe_distance: float = 0.05,
) -> np.ndarray:
    """Wheel speeds towards a direction, kept off the obstacles the sonars see.

    With ``free_travel_min`` > 0 the robot heads for the free direction nearest the wanted
    one (:func:`free_heading`); with ``avoid_gain`` > 0 close echoes in front add a turn
    away from them (:func:`avoidance_turn`, the paper's way). Forward speed falls with the
    free travel straight ahead (:func:`free_travel`) and with the heading error; beyond 90
    degrees of error the robot turns on the spot.

    Args:
        ranges: One reading per beam (m from the body surface).
        angles: Beam directions relative to the heading (rad).
        body_radius: The robot's radius (m).
        max_range: Readings at or beyond this are no echo.
        heading_error: Wanted direction relative to the heading (rad; positive is left).
        speed: Forward speed when aligned and free, as a fraction of the maximum.
        turn_gain: Turn command per radian of error.
        free_travel_min: Free distance a direction needs (m); 0 disables the search.
        stop_distance: Free travel ahead below which the robot does not advance (m).
        slow_distance: Free travel ahead below which it slows down (m); 0 (with
            ``stop_distance`` 0) keeps the speed whatever the sonars read.
        avoid_gain: Weight of the avoidance turn (0: none).
        safe_distance: Echoes closer than this count for the avoidance turn (m).

    Returns:
        ``float32`` (left, right) wheel speeds in [-1, 1].
    """
    error = wrap_angle(heading_error)
    if free_travel_min > 0:
        error, _ = free_heading(
            ranges, angles, body_radius, max_range, error, free_travel_min, n_candidates=48
        )
    away = 0.0
    if avoid_gain > 0:
        away = avoidance_turn(ranges, angles, safe_distance, half_width=math.pi / 2)
    travel = free_travel(ranges, angles, body_radius, max_range)
    if slow_distance > 0:
        span = max(slow_distance - stop_distance, 1e-9)
        slow = min(1.0, max(0.0, (travel - stop_distance) / span))
    else:
        slow = 1.0
    aligned = math.cos(error) if abs(error) < math.pi / 2 else 0.0
    turn = min(1.0, max(-1.0, turn_gain * error + avoid_gain * away))
    return wheels(speed * slow * aligned, turn)

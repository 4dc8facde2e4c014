"""Reactive explorers that map nothing themselves: a random walk and a wall follower.

Both act on the sonar ring alone (the random walk also reads the estimated heading to hold
a randomly chosen direction). They are the floor the planning explorers are measured against.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import gymnasium as gym
import numpy as np

from agents.base import Explorer
from agents.steering import avoidance_turn, clip, sector_min, wheels, wrap_angle

__all__ = ["RandomWalkExplorer", "WallFollowerExplorer"]


@functools.lru_cache(maxsize=16)
def _side_beams(angles: bytes, dtype: str, sign: float) -> tuple[np.ndarray, np.ndarray]:
    """The beams' offsets from the side ``sign`` and which of them see its wall.

    Read-only, computed once per beam layout and side (as :mod:`agents.steering` keeps its
    sectors): from 60 degrees behind the side to 45 degrees ahead of it, towards the front.
    """
    offsets = wrap_angle(np.frombuffer(angles, dtype=dtype) - sign * math.pi / 2)
    ahead = -sign * offsets  # positive: towards the front
    near = (ahead >= -math.pi / 6 - 1e-9) & (ahead <= math.pi / 4 + 1e-9)
    offsets.flags.writeable = False
    near.flags.writeable = False
    return offsets, near


class RandomWalkExplorer(Explorer):
    """Drive straight, turn away from close objects, change direction at random.

    Each step, with probability ``turn_prob``, the explorer picks a new direction within
    ``max_turn`` of its current heading (from ``self.rng``) and steers towards it. Beams in
    front closer than ``safe_distance`` turn it away and slow it down; closer than
    ``stop_distance`` in front it turns on the spot, holding the chosen side until clear.

    Args:
        env: The env to act in.
        speed: Forward speed on open ground, as a fraction of the maximum.
        turn_prob: Probability per step of choosing a new random direction.
        max_turn: Largest random change of direction (rad).
        safe_distance: Front readings closer than this steer the robot away (m).
        stop_distance: Front readings closer than this stop it and turn it on the spot (m).
        turn_gain: Turn command per radian of heading error.
    """

    name = "random"
    relative_cost = 0.25

    def __init__(
        self,
        env: gym.Env[Any, Any],
        speed: float = 0.8,
        turn_prob: float = 0.03,
        max_turn: float = math.pi,
        safe_distance: float = 0.06,
        stop_distance: float = 0.025,
        turn_gain: float = 1.5,
    ) -> None:
        super().__init__(env)
        if not 0.0 <= turn_prob <= 1.0:
            raise ValueError(f"turn_prob must be in [0, 1], got {turn_prob}")
        if not 0.0 < stop_distance < safe_distance:
            raise ValueError(
                f"need 0 < stop_distance < safe_distance, got {stop_distance}, {safe_distance}"
            )
        self.speed = float(speed)
        self.turn_prob = float(turn_prob)
        self.max_turn = float(max_turn)
        self.safe_distance = float(safe_distance)
        self.stop_distance = float(stop_distance)
        self.turn_gain = float(turn_gain)
        self._target: float | None = None
        self._escape = 0.0

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode; seeds the random turns."""
        super().reset(seed)
        self._target = None
        self._escape = 0.0

    def act(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        """Wheel speeds for one step of the random walk."""
        sonar = observation["sonar"]
        theta = float(observation["odometry"][2])
        angles = self.sonar_angles
        if self._target is None or self.rng.random() < self.turn_prob:
            self._target = theta + float(self.rng.uniform(-self.max_turn, self.max_turn))
        front = sector_min(sonar, angles, 0.0, math.pi / 6, self.max_range)
        if front < self.stop_distance:
            if self._escape == 0.0:
                away = avoidance_turn(sonar, angles, self.safe_distance)
                self._escape = math.copysign(1.0, away) if away != 0 else 1.0
            self._target = None
            return wheels(0.0, self._escape)
        self._escape = 0.0
        away = avoidance_turn(sonar, angles, self.safe_distance)
        if away != 0.0:
            self._target = theta  # follow where avoidance takes us rather than fight it
        error = wrap_angle(self._target - theta)
        slow = clip(
            (front - self.stop_distance) / (self.safe_distance - self.stop_distance), 0.0, 1.0
        )
        forward = self.speed * float(slow) * max(0.0, math.cos(error))
        turn = float(clip(self.turn_gain * error + 2.0 * away, -1.0, 1.0))
        return wheels(forward, turn)


class WallFollowerExplorer(Explorer):
    """Keep a wall on one side at a set distance, using the side sonars.

    The distance to the wall is the nearest echo among the beams between the side and the
    front-side diagonal (corrected to a perpendicular distance). A proportional-derivative
    law holds it at ``distance``; an object in front turns the robot away from the wall;
    with no wall in range it arcs towards the wall's side until it finds one.

    Args:
        env: The env to act in.
        side: ``"left"`` or ``"right"``: where the wall is kept.
        distance: Wall distance to hold, from the body surface (m).
        speed: Forward speed when following, as a fraction of the maximum.
        front_distance: Objects in front closer than this make the robot turn away (m).
        gain: Turn command per metre of distance error.
        damping: Turn command per metre per step of the error's change.
        search_turn: Turn command while arcing to find a wall, in [0, 1].
    """

    name = "wall_follower"
    relative_cost = 0.25

    def __init__(
        self,
        env: gym.Env[Any, Any],
        side: str = "left",
        distance: float = 0.04,
        speed: float = 0.8,
        front_distance: float = 0.045,
        gain: float = 25.0,
        damping: float = 60.0,
        search_turn: float = 0.45,
    ) -> None:
        super().__init__(env)
        if side not in ("left", "right"):
            raise ValueError(f"side must be 'left' or 'right', got {side!r}")
        if not 0.0 < distance < self.max_range:
            raise ValueError(f"distance must be in (0, max_range={self.max_range}), got {distance}")
        self.side = side
        self.sign = 1.0 if side == "left" else -1.0
        self.distance = float(distance)
        self.speed = float(speed)
        self.front_distance = float(front_distance)
        self.gain = float(gain)
        self.damping = float(damping)
        self.search_turn = float(search_turn)
        self._last_error: float | None = None

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode."""
        super().reset(seed)
        self._last_error = None

    def wall_distance(self, sonar: np.ndarray) -> float:
        """Perpendicular distance to the wall on the followed side (``max_range`` if none)."""
        angles = self.sonar_angles
        offsets, near = _side_beams(angles.tobytes(), angles.dtype.str, self.sign)
        r = np.asarray(sonar, dtype=np.float64)[near]
        echo = r < self.max_range
        if not np.any(echo):
            return self.max_range
        # The perpendicular distance from the robot centre, back to the body surface.
        rad = self.robot_radius
        perpendicular = (r[echo] + rad) * np.abs(np.cos(offsets[near][echo])) - rad
        return float(np.min(np.maximum(perpendicular, 0.0)))

    def act(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        """Wheel speeds for one step of wall following."""
        sonar = observation["sonar"]
        angles = self.sonar_angles
        front = sector_min(sonar, angles, 0.0, math.pi / 8, self.max_range)
        diagonal = sector_min(sonar, angles, self.sign * math.pi / 4, 0.01, self.max_range)
        if front < self.front_distance or diagonal < 0.6 * self.distance:
            self._last_error = None
            slow = 0.3 * self.speed if front > 0.5 * self.front_distance else 0.0
            return wheels(slow, -self.sign)
        wall = self.wall_distance(sonar)
        if wall >= self.max_range:
            self._last_error = None
            return wheels(0.7 * self.speed, self.sign * self.search_turn)
        error = wall - self.distance  # positive: too far from the wall, turn towards it
        change = 0.0 if self._last_error is None else error - self._last_error
        self._last_error = error
        turn = float(clip(self.sign * (self.gain * error + self.damping * change), -0.8, 0.8))
        return wheels(self.speed * (1.0 - 0.5 * abs(turn)), turn)

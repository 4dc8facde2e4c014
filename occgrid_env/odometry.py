"""Dead reckoning: the pose estimate integrated from wheel-encoder increments."""

from __future__ import annotations

import math

import numpy as np

from occgrid_env.robot import wrap_angle

__all__ = ["DeadReckoning"]


class DeadReckoning:
    """Integrates encoder increments with the *nominal* wheel radius and axle length.

    Args:
        wheel_radius: Nominal wheel radius (m).
        axle_length: Nominal distance between the wheels (m).
    """

    def __init__(self, wheel_radius: float, axle_length: float) -> None:
        self.wheel_radius = wheel_radius
        self.axle_length = axle_length
        self.pose = np.zeros(3)
        self.last_increment = np.zeros(3)

    def reset(self, pose: tuple[float, float, float]) -> None:
        """Start from a known pose (the robot knows where it starts, as in the paper)."""
        self.pose = np.array(pose, dtype=np.float64)
        self.pose[2] = wrap_angle(self.pose[2])
        self.last_increment = np.zeros(3)

    def update(self, encoder_increment: np.ndarray | tuple[float, float]) -> np.ndarray:
        """Advance the estimate by one step of encoder increments (left, right) in rad.

        Returns:
            The pose increment ``(dx, dy, dtheta)`` in the world frame.
        """
        left = float(encoder_increment[0]) * self.wheel_radius
        right = float(encoder_increment[1]) * self.wheel_radius
        distance = 0.5 * (left + right)
        dtheta = (right - left) / self.axle_length
        # Plain floats (the same float64 operations as on the array, without numpy's
        # per-element overhead), written back once.
        x, y, theta = self.pose.tolist()
        mid = theta + 0.5 * dtheta  # midpoint rule: exact for a constant-curvature arc
        dx = distance * math.cos(mid)
        dy = distance * math.sin(mid)
        self.pose[:] = (x + dx, y + dy, wrap_angle(theta + dtheta))
        self.last_increment = np.array([dx, dy, dtheta])
        return self.last_increment

"""Frames for ``rgb_array`` and ``human``: the true world beside the belief grid.

Drawing is the only place with pixel units. Pillow draws the frame; a window (matplotlib)
is opened only on the first ``human`` render, never at import.
"""

from __future__ import annotations

import math
import os
import sys
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from PIL import Image, ImageDraw

if TYPE_CHECKING:
    from occgrid_env.env import OccGridEnv

__all__ = ["Renderer", "belief_image"]

PANEL = 360  # pixels per panel side
TRUE_PATH = (30, 160, 60)
ESTIMATED_PATH = (210, 40, 40)
RAY = (60, 120, 230)
MOVER = (200, 140, 40)


def belief_image(probabilities: np.ndarray, explored: np.ndarray) -> np.ndarray:
    """Grey-level RGB of a belief grid, north up: white free, black occupied, tan unknown."""
    grey = ((1.0 - probabilities) * 255).astype(np.uint8)
    rgb = np.repeat(grey[:, :, None], 3, axis=2)
    rgb[~explored] = (200, 190, 160)
    return rgb[::-1]


def _has_display() -> bool:
    """Whether a window can open: always on macOS and Windows, else with an X/Wayland display."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class Renderer:
    """Draws an :class:`OccGridEnv` state.

    Args:
        mode: ``"rgb_array"`` or ``"human"``.
    """

    def __init__(self, mode: str) -> None:
        self.mode = mode
        self._figure: Any = None
        self._image: Any = None
        self._warned = False

    def draw(self, env: OccGridEnv) -> np.ndarray:
        """One frame ``(PANEL, 2 * PANEL, 3)`` uint8; shows it too in human mode."""
        grid = env.grid
        xmin, ymin, xmax, ymax = grid.bounds
        scale = PANEL / max(xmax - xmin, ymax - ymin)

        def px(x: float, y: float) -> tuple[float, float]:
            return (x - xmin) * scale, (ymax - y) * scale

        truth = np.where(env.truth.occupied, 40, 255).astype(np.uint8)[::-1]
        truth = np.where(env.truth.reachable[::-1], 255, truth)
        left = (
            Image.fromarray(truth).convert("RGB").resize((PANEL, PANEL), Image.Resampling.NEAREST)
        )
        right = Image.fromarray(belief_image(grid.probabilities, grid.explored)).resize(
            (PANEL, PANEL), Image.Resampling.NEAREST
        )
        radius = env.config.robot.radius * scale
        x, y, theta = env.physics.pose
        draw = ImageDraw.Draw(left)
        for bx0, by0, bx1, by1 in env.physics.kinematic_boxes.tolist():  # movers, where now
            draw.rectangle([px(bx0, by1), px(bx1, by0)], fill=MOVER)
        max_range = env.config.sonar.max_range
        for angle, rng in zip(env.sonar.angles, env.last_ranges, strict=True):
            c, s = math.cos(theta + angle), math.sin(theta + angle)
            r0 = env.config.robot.radius
            draw.line(
                [px(x + r0 * c, y + r0 * s), px(x + (r0 + rng) * c, y + (r0 + rng) * s)],
                fill=RAY if rng < max_range else (170, 200, 240),
                width=1,
            )
        for path, colour in (
            (env.true_trajectory, TRUE_PATH),
            (env.estimated_trajectory, ESTIMATED_PATH),
        ):
            if len(path) > 1:
                draw.line([px(*p) for p in path[-4000:]], fill=colour, width=1)
        self._robot(draw, px(x, y), radius, theta, TRUE_PATH)
        ex, ey, etheta = (float(v) for v in env.odometry.pose)
        self._robot(draw, px(ex, ey), radius, etheta, ESTIMATED_PATH)
        draw_right = ImageDraw.Draw(right)
        self._robot(draw_right, px(ex, ey), radius, etheta, ESTIMATED_PATH)

        frame = Image.new("RGB", (2 * PANEL + 4, PANEL), (90, 90, 90))
        frame.paste(left, (0, 0))
        frame.paste(right, (PANEL + 4, 0))
        array = np.asarray(frame)
        if self.mode == "human":
            self._show(array)
        return array

    @staticmethod
    def _robot(
        draw: ImageDraw.ImageDraw,
        centre: tuple[float, float],
        radius: float,
        theta: float,
        colour: tuple[int, int, int],
    ) -> None:
        cx, cy = centre
        draw.ellipse([cx - radius, cy - radius, cx + radius, cy + radius], outline=colour, width=2)
        draw.line(
            [(cx, cy), (cx + radius * math.cos(theta), cy - radius * math.sin(theta))],
            fill=colour,
            width=2,
        )

    def _show(self, frame: np.ndarray) -> None:
        if not _has_display():
            if not self._warned:
                self._warned = True
                gym.logger.warn(
                    "render_mode='human' but no display was found (DISPLAY is unset); "
                    "frames are drawn but not shown. Use render_mode='rgb_array' instead."
                )
            return
        import matplotlib.pyplot as plt

        if self._figure is None:
            plt.ion()
            self._figure, ax = plt.subplots(figsize=(8, 4))
            ax.set_axis_off()
            self._image = ax.imshow(frame)
        else:
            self._image.set_data(frame)
        self._figure.canvas.draw_idle()
        plt.pause(0.001)

    def close(self) -> None:
        """Close the window."""
        if self._figure is not None:
            import matplotlib.pyplot as plt

            plt.close(self._figure)
            self._figure = None

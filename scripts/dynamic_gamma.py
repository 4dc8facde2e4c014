"""What the decay factor gamma of section 6 does when the world changes under the robot.

The paper (section 6): "cell probabilities may be influenced more by recent sensor readings
than by earlier ones. Introducing a 0 <= gamma <= 1 decay factor in equation (1) serves this
need." It gives no value; ``configs/env/dynamic.yaml`` sets 0.999 per step (0.1 s).

A robot stands still (ideal odometry, so its belief frame is the true frame) 8 cm in front
of a 4 cm x 10 cm box, a kinematic box of the physics, as the env's movers are. The script
measures, per gamma and per log-odds clamp:

* **vacated**: the box stays 30 s, then leaves; the time until the cells that read occupied
  (p >= 0.65) read free (p <= 0.35);
* **blocked**: the place stays empty for 30 s of sensing, the box comes back; the time until
  those cells read occupied again.

Each either in sight all along (``away 0 s``) or after an absence: a screen hides the place
from the sonar for ``--away`` seconds, the change happens behind it, and the time counts from
the screen's removal. Times are the median and the maximum, in simulated seconds, over the
cells that crossed within ``--window`` (``k of n`` says how many did). The script also prints
the median belief of those cells at the moment the robot can see the place again.

Usage: python scripts/dynamic_gamma.py [--gammas 1 0.999 0.99] [--away 0 120] [--window 60]
"""

from __future__ import annotations

import argparse

import numpy as np

from occgrid_env import OccGridEnv, World
from occgrid_env.config import OdometryConfig
from occgrid_env.metrics import FREE_THRESHOLD, OCCUPIED_THRESHOLD

ROBOT = (0.5, 0.25, 0.0)
BOX = (0.61, 0.20, 0.65, 0.30)  # its face 8 cm ahead of the robot's body
SCREEN = (0.555, 0.12, 0.565, 0.38)  # hides the box's place from every beam
PARKED = (0.004, 0.004, 0.016, 0.016)  # inside the corner wall: out of every ray's reach
OBSERVE_S = 30.0


def room() -> World:
    """A walled 1.0 m x 0.5 m room with nothing in it."""
    occupied = np.zeros((50, 100), dtype=bool)
    occupied[:2, :] = occupied[-2:, :] = occupied[:, :2] = occupied[:, -2:] = True
    return World("gamma-room", occupied, 0.01, (0.0, 0.0), start_pose=ROBOT)


class Scene:
    """The standing robot, the box and the screen, stepped 0.1 s at a time."""

    def __init__(self, gamma: float, clamp: float | None, seed: int) -> None:
        grid = {"gamma": gamma, "clamp_min": None, "clamp_max": None}
        if clamp is not None:
            grid.update(clamp_min=-clamp, clamp_max=clamp)
        self.env = OccGridEnv(default_world="tiny", odometry=OdometryConfig.ideal(), grid=grid)
        self.env._fixed_world = room()  # a scripted room, not a registered world
        self.env.reset(seed=seed)
        self.env.physics.add_kinematic_boxes(np.array([PARKED, PARKED]))
        self.box: tuple[float, ...] = PARKED
        self.screen: tuple[float, ...] = PARKED
        self.dt = self.env.config.robot.control_dt

    def place(
        self, box: tuple[float, ...] | None = None, screen: tuple[float, ...] | None = None
    ) -> None:
        if box is not None:
            self.box = box
        if screen is not None:
            self.screen = screen
        self.env.physics.set_kinematic_boxes(np.array([self.box, self.screen]))

    def run(self, seconds: float) -> None:
        for _ in range(int(round(seconds / self.dt))):
            self.env.step(np.zeros(2))

    def p(self) -> np.ndarray:
        return self.env.grid.probabilities

    def until(self, cells: np.ndarray, test: str, window: float) -> np.ndarray:
        """Per cell, seconds until it reads free (``"free"``) or occupied; inf if not yet."""
        times = np.full(cells.sum(), np.inf)
        for k in range(1, int(round(window / self.dt)) + 1):
            self.env.step(np.zeros(2))
            values = self.p()[cells]
            hit = values <= FREE_THRESHOLD if test == "free" else values >= OCCUPIED_THRESHOLD
            times = np.where(np.isinf(times) & hit, k * self.dt, times)
            if np.isfinite(times).all():
                break
        return times


def box_cells(env: OccGridEnv) -> np.ndarray:
    """Grid cells within 2 cm of the box that read occupied now."""
    grid = env.grid
    rows, cols = grid.shape
    xs = grid.origin[0] + (np.arange(cols) + 0.5) * grid.resolution
    ys = grid.origin[1] + (np.arange(rows) + 0.5) * grid.resolution
    near_x = (xs >= BOX[0] - 0.02) & (xs <= BOX[2] + 0.02)
    near_y = (ys >= BOX[1] - 0.02) & (ys <= BOX[3] + 0.02)
    near = near_y[:, None] & near_x[None, :]
    return near & (grid.probabilities >= OCCUPIED_THRESHOLD)


def move_box(scene: Scene, cells: np.ndarray, to: tuple[float, ...], away: float) -> float:
    """Move the box to ``to``, behind the screen for ``away`` s when ``away`` > 0.

    Returns:
        The median p(occ) of ``cells`` when the robot sees the place again (at once when
        nothing hides it).
    """
    if away > 0:
        scene.place(screen=SCREEN)
    scene.place(box=to)
    if away > 0:
        scene.run(away)
    median = float(np.median(scene.p()[cells]))
    if away > 0:
        scene.place(screen=PARKED)
    return median


def measure(gamma: float, clamp: float | None, away: float, window: float, seed: int) -> dict:
    scene = Scene(gamma, clamp, seed)
    scene.place(box=BOX)
    scene.run(OBSERVE_S)
    cells = box_cells(scene.env)
    hidden_p = move_box(scene, cells, PARKED, away)
    vacated = scene.until(cells, "free", window)
    # Sense the empty place for OBSERVE_S in all (the wait above counts), then the box returns.
    spent = float(np.max(np.where(np.isfinite(vacated), vacated, window)))
    scene.run(max(OBSERVE_S - spent, 0.0))
    hidden_q = move_box(scene, cells, BOX, away)
    blocked = scene.until(cells, "occupied", window)
    return {
        "cells": int(cells.sum()),
        "vacated": vacated,
        "blocked": blocked,
        "p_vacated": hidden_p,
        "p_blocked": hidden_q,
        "collisions": scene.env.collisions,
    }


def fmt(times: np.ndarray) -> str:
    """``median / max (k of n)``: over the k of n cells that crossed within the window."""
    finite = times[np.isfinite(times)]
    if finite.size == 0:
        return f"none of {times.size}"
    return f"{np.median(finite):.1f} / {finite.max():.1f} ({finite.size} of {times.size})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gammas", type=float, nargs="+", default=[1.0, 0.999, 0.99])
    parser.add_argument(
        "--clamps",
        nargs="+",
        default=["4", "none"],
        help="log-odds clamps to try (4: the default +-4; none: unclamped)",
    )
    parser.add_argument("--away", type=float, nargs="+", default=[0.0, 120.0])
    parser.add_argument("--window", type=float, default=60.0)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    print(
        "gamma | clamp | away s | cells | vacated: p when seen | -> free: median / max s"
        " | blocked: p when seen | -> occupied: median / max s"
    )
    print("---|---|---|---|---|---|---|---")
    for clamp_text in args.clamps:
        clamp = None if clamp_text == "none" else float(clamp_text)
        for away in args.away:
            for gamma in args.gammas:
                r = measure(gamma, clamp, away, args.window, args.seed)
                assert r["collisions"] == 0
                print(
                    f"{gamma:g} | {clamp_text} | {away:g} | {r['cells']} | {r['p_vacated']:.3f} | "
                    f"{fmt(r['vacated'])} | {r['p_blocked']:.3f} | "
                    f"{fmt(r['blocked'])}",
                    flush=True,
                )


if __name__ == "__main__":
    main()

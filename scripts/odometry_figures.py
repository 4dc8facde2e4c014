"""Reproduce the paper's Fig. 8 (true vs estimated trajectory) and Fig. 9 (error by coordinate).

The robot drives a long scripted route (straight legs and turns of both signs) in an empty
4 m x 4 m room with the env's default odometry errors, once per seed; the script prints the
heading error and the position error as a share of the route per seed, their mean and
standard deviation over seeds, and writes two PNGs with every seed drawn.

Usage: python scripts/odometry_figures.py [--out out/odometry] [--seeds 10] [--config FILE]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from occgrid_env import OccGridEnv, World
from occgrid_env.metrics import pose_error
from occgrid_env.robot import wrap_angle


def empty_room(side: float = 4.0, resolution: float = 0.02) -> World:
    """A walled square with nothing inside, start at the middle of the left side facing +x."""
    n = int(round(side / resolution))
    occupied = np.zeros((n, n), dtype=bool)
    occupied[:1, :] = occupied[-1:, :] = occupied[:, :1] = occupied[:, -1:] = True
    return World("empty", occupied, resolution, (0.0, 0.0), start_pose=(0.3, side / 2, 0.0))


def route() -> list[tuple[float, float, int]]:
    """(left, right, steps): a 3 m drive forward, weaving left and right like the paper's."""
    legs: list[tuple[float, float, int]] = [(1.0, 1.0, 30)]
    for _ in range(5):
        legs += [(0.85, 1.0, 30), (1.0, 1.0, 10), (1.0, 0.85, 30), (1.0, 1.0, 10)]
    return legs


def drive(seed: int, config: str | None) -> dict[str, np.ndarray]:
    """Drive the route; returns time, true and estimated poses per step and the distance."""
    env = OccGridEnv(config, default_world="tiny", grid={"resolution": 0.02})
    env._fixed_world = empty_room()  # a scripted room, not a registered world
    _, info = env.reset(seed=seed)
    times, true, est, dist = [0.0], [info["true_pose"]], [info["estimated_pose"]], [0.0]
    for left, right, steps in route():
        for _ in range(steps):
            _, _, _, _, info = env.step(np.array([left, right]))
            dist.append(dist[-1] + float(np.hypot(*(info["true_pose"][:2] - true[-1][:2]))))
            times.append(info["sim_time"])
            true.append(info["true_pose"])
            est.append(info["estimated_pose"])
    return {
        "t": np.array(times),
        "true": np.array(true),
        "est": np.array(est),
        "distance": np.array(dist),
        "collisions": np.array(info["collisions"]),
    }


def summary(run: dict[str, np.ndarray]) -> dict[str, float]:
    """Heading error (max, deg), final position error and its share of the route."""
    errors = [pose_error(t, e) for t, e in zip(run["true"], run["est"], strict=True)]
    position = np.array([p for p, _ in errors])
    heading = np.degrees([h for _, h in errors])
    route_m = float(run["distance"][-1])
    return {
        "route_m": route_m,
        "heading_error_max_deg": float(heading.max()),
        "position_error_final_m": float(position[-1]),
        "position_error_final_pct": 100 * float(position[-1]) / route_m,
        "position_error_max_pct": 100
        * float(np.max(position[1:] / np.maximum(run["distance"][1:], 1e-9)[:])),
    }


def plot(runs: list[dict[str, np.ndarray]], out: Path) -> None:
    """Write fig8_trajectories.png (every seed) and fig9_errors.png (per-seed lines, mean)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(5, 5))
    for k, run in enumerate(runs):  # the wheels' random error moves both, seed by seed
        first = k == 0
        ax.plot(
            *run["true"][:, :2].T,
            color="tab:green",
            lw=0.8,
            alpha=0.6,
            label=f"real, {len(runs)} seeds" if first else None,
        )
        ax.plot(
            *run["est"][:, :2].T,
            color="tab:red",
            lw=0.8,
            alpha=0.6,
            label="calculated (odometry)" if first else None,
        )
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("Fig. 8: real and calculated trajectories")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "fig8_trajectories.png", dpi=120)
    plt.close(fig)

    fig, axes = plt.subplots(3, 1, figsize=(7, 6.5), sharex=True)
    labels = ("x error (cm)", "y error (cm)", "heading error (deg)")
    curves: list[list[np.ndarray]] = [[], [], []]
    for run in runs:
        err = run["est"] - run["true"]
        heading = wrap_angle(err[:, 2])
        for k, values in enumerate((err[:, 0] * 100, err[:, 1] * 100, np.degrees(heading))):
            axes[k].plot(run["t"], values, color="tab:blue", lw=0.6, alpha=0.35)
            curves[k].append(values)
    for k, ax in enumerate(axes):
        ax.plot(runs[0]["t"], np.mean(curves[k], axis=0), color="black", lw=1.2, label="mean")
        ax.set_ylabel(labels[k])
        ax.grid(alpha=0.3)
    axes[2].set_xlabel("simulated time (s)")
    axes[0].legend(loc="upper left", fontsize=8)
    axes[0].set_title(f"Fig. 9: odometry errors by coordinate, {len(runs)} seeds (thin: each)")
    fig.tight_layout()
    fig.savefig(out / "fig9_errors.png", dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/odometry")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--config", default=None, help="env YAML config (default odometry)")
    args = parser.parse_args()
    runs = [drive(seed, args.config) for seed in range(args.seeds)]
    rows = [summary(run) for run in runs]
    plot(runs, Path(args.out))
    print(f"{'seed':>4} {'route m':>8} {'heading max deg':>16} {'pos err final %':>16}")
    for seed, row in enumerate(rows):
        print(
            f"{seed:>4} {row['route_m']:8.2f} {row['heading_error_max_deg']:16.2f} "
            f"{row['position_error_final_pct']:16.1f}"
        )
    for name, stat in (("mean", np.mean), ("std", lambda v: np.std(v, ddof=1))):
        values = {k: float(stat([r[k] for r in rows])) for k in rows[0]}
        print(
            f"{name:>4} {values['route_m']:8.2f} {values['heading_error_max_deg']:16.2f} "
            f"{values['position_error_final_pct']:16.1f}"
        )
    print(
        "paper (Fig. 9): heading error alternates, reaching about 3 deg; position error "
        "approaches 10 % of the route"
    )
    print(f"figures: {args.out}/fig8_trajectories.png, {args.out}/fig9_errors.png")


if __name__ == "__main__":
    main()

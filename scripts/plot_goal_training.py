"""Training curves of frontier-choosing policies (configs/ppo_goal.yaml): time per episode.

Their training episodes all end at 99 % coverage early on, so the coverage curve that
``occgrid-train --seeds`` draws is flat; what training improves is how soon they end. This
plots each seed's simulated minutes per episode (a running mean over 20 episodes) against the
decisions trained, with the band from the lowest to the highest seed, beside the frontier
explorer (action 0 at every choice) on ``--reference`` layouts of the same training
distribution (seeds 100, 101, ..., which training draws none of by construction: its layouts
come from the env's own RNG). Prints the figures it draws.

    python scripts/plot_goal_training.py runs/ppo_goal/seed_0 runs/ppo_goal/seed_1 \
        runs/ppo_goal/seed_2 --out assets/ppo_goal/training_time.png --reference 20
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path
from typing import Any

import gymnasium as gym
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from agents.training.plots import read_episodes  # noqa: E402

WINDOW = 20


def episodes(folder: Path) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Choices trained at each episode's end, the episode's control steps, the run's config."""
    log = read_episodes(folder)
    if not log.rows:
        raise SystemExit(f"{folder}/episodes.csv has no episodes")
    return log.steps, np.array([int(r["env_steps"]) for r in log.rows]), log.config


def frontier_reference(env: gym.Env[Any, Any], n: int) -> list[int]:
    """Control steps of the frontier explorer's episodes (action 0 every time) on n layouts."""
    lengths = []
    for seed in range(100, 100 + n):
        env.reset(seed=seed)
        steps, done = 0, False
        while not done:
            _, _, terminated, truncated, info = env.step(0)
            steps += info["env_steps"]
            done = terminated or truncated
        lengths.append(steps)
    return lengths


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run folders (seed_K)")
    parser.add_argument("--out", type=Path, required=True, help="the PNG to write")
    parser.add_argument("--reference", type=int, default=20, help="frontier layouts (0: none)")
    args = parser.parse_args()
    logs = [episodes(folder) for folder in args.runs]
    config = logs[0][2]
    import agents.goal_policy  # noqa: F401  (registers FrontierChoice-v0)

    env = gym.make(config["env_id"], **config["env_kwargs"])
    dt = float(env.unwrapped.explorer.control_dt)  # type: ignore[attr-defined]
    # A common grid of choices trained, up to where the shortest run ends.
    grid = np.linspace(logs[0][0][WINDOW - 1], min(steps[-1] for steps, _, _ in logs), 50)
    curves = []
    for folder, (steps, lengths, _) in zip(args.runs, logs, strict=True):
        minutes = lengths * dt / 60
        smooth = np.convolve(minutes, np.ones(WINDOW) / WINDOW, mode="valid")
        curves.append(np.interp(grid, steps[WINDOW - 1 :], smooth))
        first, last = minutes[:WINDOW].mean(), minutes[-WINDOW:].mean()
        print(f"{folder}: first {WINDOW} episodes {first:.2f} min, last {WINDOW} {last:.2f} min")
    stack = np.array(curves)
    fig, ax = plt.subplots(figsize=(7, 4))
    for folder, curve in zip(args.runs, stack, strict=True):
        ax.plot(grid, curve, lw=0.8, label=folder.name)
    ax.fill_between(grid, stack.min(0), stack.max(0), color="0.85")
    ax.plot(grid, stack.mean(0), color="k", lw=2, label=f"mean of {len(args.runs)}")
    if args.reference > 0:
        ref = frontier_reference(env, args.reference)
        ref_min = statistics.fmean(ref) * dt / 60
        print(f"frontier (action 0) on {args.reference} layouts: {ref_min:.2f} min")
        ax.axhline(ref_min, color="tab:red", ls="--", label="frontier explorer")
    ax.set_xlabel("decisions trained")
    ax.set_ylabel(f"simulated minutes per episode (mean of {WINDOW})")
    ax.set_title("Frontier-choosing policy in training: time to 99 % coverage")
    ax.legend(fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")
    env.close()


if __name__ == "__main__":
    main()

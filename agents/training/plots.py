"""The training curve of a run: coverage and return against env steps, as a PNG."""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np
import yaml

__all__ = ["plot_training_curve"]


def plot_training_curve(out_dir: str | os.PathLike[str], path: str | os.PathLike[str]) -> Path:
    """Plot a run's ``episodes.csv`` and evaluations to a PNG: coverage and return vs steps.

    Args:
        out_dir: The run's folder.
        path: The PNG to write.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    with open(out / "episodes.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    config = yaml.safe_load((out / "config.yaml").read_text())
    repeat = int(config.get("action_repeat", 1))  # num_timesteps counts decisions
    steps = np.array([int(r["timesteps"]) for r in rows]) * repeat
    coverage = np.array([float(r["coverage"]) for r in rows])
    reward = np.array([float(r["reward"]) for r in rows])
    window = max(1, min(50, len(rows) // 10))
    kernel = np.ones(window) / window

    def smooth(values: np.ndarray) -> np.ndarray:
        return np.convolve(values, kernel, mode="valid") if len(values) >= window else values

    fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
    ax.plot(steps, coverage, ".", color="tab:blue", alpha=0.15, markersize=3)
    ax.plot(steps[window - 1 :], smooth(coverage), color="tab:blue", label="coverage (train)")
    ax.plot(steps[window - 1 :], smooth(reward), color="tab:orange", label="return (train)")
    evaluations = out / "eval" / "evaluations.npz"
    if evaluations.exists():
        data = np.load(evaluations)
        ax.errorbar(
            data["timesteps"] * repeat,
            data["results"].mean(axis=1),
            yerr=data["results"].std(axis=1),
            fmt="o-",
            color="tab:green",
            markersize=3,
            label="return (eval, deterministic)",
        )
    lengths = {int(r.get("env_steps") or r["length"]) for r in rows}
    ax.set_xlabel("env steps")
    ax.set_ylabel(f"per episode ({'/'.join(str(n) for n in sorted(lengths)[-1:])} steps)")
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    ax.set_title(f"PPO on {config['env_id']} (a decision every {repeat} env steps)")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)

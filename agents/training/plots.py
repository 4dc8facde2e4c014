"""The training curve of a run: coverage and return against env steps, as a PNG."""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from occgrid_env.yaml_text import parse_yaml

__all__ = ["EpisodeLog", "plot_training_curve", "read_episodes"]


@dataclass(frozen=True)
class EpisodeLog:
    """A run's ``episodes.csv`` with what reading it needs from the run's ``config.yaml``.

    Attributes:
        rows: The CSV's rows as written.
        config: The run's config.
        repeat: Its action repeat (the logged timesteps count decisions).
        steps: Env steps at each episode's end.
        coverage: Each episode's final coverage.
        reward: Each episode's return.
    """

    rows: list[dict[str, str]]
    config: dict[str, Any]
    repeat: int
    steps: np.ndarray
    coverage: np.ndarray
    reward: np.ndarray


def read_episodes(out_dir: str | os.PathLike[str]) -> EpisodeLog:
    """Read a run's ``episodes.csv`` and ``config.yaml`` (:class:`EpisodeLog`)."""
    out = Path(out_dir)
    with open(out / "episodes.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    config = parse_yaml((out / "config.yaml").read_text(encoding="utf-8"))
    repeat = int(config.get("action_repeat", 1))
    return EpisodeLog(
        rows,
        config,
        repeat,
        np.array([int(r["timesteps"]) for r in rows], dtype=np.int64) * repeat,
        np.array([float(r["coverage"]) for r in rows]),
        np.array([float(r["reward"]) for r in rows]),
    )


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
    log = read_episodes(out)
    rows, config, repeat = log.rows, log.config, log.repeat
    steps, coverage, reward = log.steps, log.coverage, log.reward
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

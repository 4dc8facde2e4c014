"""Training callbacks: the episode log, evaluation on fixed worlds, curriculum stage ends.

:class:`InfoLoggerCallback` writes the env's own episode figures to TensorBoard and to
``episodes.csv`` as each episode ends (:func:`trim_episode_log` drops the rows a resumed run
did not keep); :class:`FixedSeedEvalCallback` evaluates on the same worlds every time
(:func:`load_evaluations` carries the history into a resumed run); :class:`StageEndCallback`
ends ``learn`` at a curriculum stage's end; :class:`EntropyScheduleCallback` decays the
entropy bonus (``ppo.ent_schedule: linear``). The checkpoint callbacks are in
:mod:`agents.training.checkpoints`.
"""

from __future__ import annotations

import csv
import os
import signal
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

__all__ = [
    "EntropyScheduleCallback",
    "FixedSeedEvalCallback",
    "InfoLoggerCallback",
    "StageEndCallback",
    "load_evaluations",
    "trim_episode_log",
]


class InfoLoggerCallback(BaseCallback):
    """Logs the env's own episode figures to TensorBoard and to ``episodes.csv``.

    At each episode end it records ``occgrid/coverage``, ``occgrid/new_cells`` (summed over
    the episode), ``occgrid/collisions`` and ``occgrid/episode_length`` (in env steps; means
    over the episodes finished since the last log dump), beside SB3's own
    ``rollout/ep_rew_mean`` and ``rollout/ep_len_mean`` (in decisions).

    Args:
        csv_path: The per-episode CSV (appended to, so a resumed run keeps its history).
    """

    FIELDS = (
        "timesteps",
        "env",
        "reward",
        "length",
        "env_steps",
        "coverage",
        "new_cells",
        "collisions",
    )

    def __init__(self, csv_path: Path, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.csv_path = csv_path
        self._new_cells: np.ndarray | None = None
        self._env_steps: np.ndarray | None = None
        self._rows: list[dict[str, Any]] = []

    def _on_training_start(self) -> None:
        self._new_cells = np.zeros(self.training_env.num_envs)
        self._env_steps = np.zeros(self.training_env.num_envs)

    def _on_step(self) -> bool:
        assert self._new_cells is not None and self._env_steps is not None
        infos: list[dict[str, Any]] = self.locals["infos"]
        dones = self.locals["dones"]
        for i, info in enumerate(infos):
            self._new_cells[i] += info.get("new_cells", 0)
            self._env_steps[i] += info.get("env_steps", 1)
            if not dones[i]:
                continue
            episode = info.get("episode", {})
            row = {
                "timesteps": self.num_timesteps,
                "env": i,
                "reward": float(episode.get("r", np.nan)),
                "length": int(episode.get("l", 0)),
                "env_steps": int(self._env_steps[i]),
                "coverage": float(info.get("coverage", np.nan)),
                "new_cells": int(self._new_cells[i]),
                "collisions": int(info.get("collisions", 0)),
            }
            self._new_cells[i] = 0
            self._env_steps[i] = 0
            self._rows.append(row)
            for key in ("coverage", "new_cells", "collisions"):
                self.logger.record_mean(f"occgrid/{key}", row[key])
            self.logger.record_mean("occgrid/episode_length", row["env_steps"])
        # Written as each episode ends (episodes are thousands of steps), so a run killed
        # with SIGKILL, which no handler sees, loses no finished episode.
        self.flush()
        return True

    def _on_rollout_end(self) -> None:
        self.flush()

    def flush(self) -> None:
        """Append the finished episodes to the CSV (at once: a killed run keeps them)."""
        if not self._rows:
            return
        # SIGTERM (which stops training with an exception) waits until the rows are written,
        # so it never leaves half a row or a file without its header.
        masked = hasattr(signal, "pthread_sigmask")
        if masked:
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})
        try:
            new = not self.csv_path.exists() or self.csv_path.stat().st_size == 0
            with open(self.csv_path, "a", newline="", encoding="utf-8") as fh:
                writer = csv.DictWriter(fh, fieldnames=self.FIELDS)
                if new:
                    writer.writeheader()
                writer.writerows(self._rows)
                fh.flush()
                os.fsync(fh.fileno())
            self._rows = []
        finally:
            if masked:
                signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM})


def trim_episode_log(path: Path, max_steps: int) -> None:
    """Drop episodes logged after the checkpoint a run resumes from (they were not kept)."""
    if not path.exists():
        return
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    # A row cut short by a kill (or a file without its header yet) is dropped, not an error.
    kept = [
        r
        for r in rows
        if str(r.get("timesteps", "")).isdigit() and int(r["timesteps"]) <= max_steps
    ]
    if len(kept) != len(rows):
        with open(path, "w", newline="", encoding="utf-8") as fh:
            writer = csv.DictWriter(fh, fieldnames=InfoLoggerCallback.FIELDS)
            writer.writeheader()
            writer.writerows(kept)


class FixedSeedEvalCallback(EvalCallback):
    """EvalCallback that reseeds the eval env before each evaluation: the same worlds each time.

    Args:
        eval_seed: Seed of the evaluation worlds.
        **kwargs: EvalCallback's arguments.
    """

    def __init__(self, *args: Any, eval_seed: int, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.eval_seed = eval_seed

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            self.eval_env.seed(self.eval_seed)
        return super()._on_step()


def load_evaluations(callback: EvalCallback, path: Path) -> None:
    """Carry an earlier run's evaluation history (and best reward) into a resumed run."""
    if not path.exists():
        return
    data = np.load(path)
    callback.evaluations_timesteps = [int(t) for t in data["timesteps"]]
    callback.evaluations_results = [list(r) for r in data["results"]]
    callback.evaluations_length = [list(n) for n in data["ep_lengths"]]
    if len(callback.evaluations_results):
        callback.best_mean_reward = float(max(np.mean(r) for r in callback.evaluations_results))


class StageEndCallback(BaseCallback):
    """Stops ``learn`` at the end of a curriculum stage (the next stage rebuilds the envs)."""

    def __init__(self, until: int | None) -> None:
        super().__init__()
        self.until = until

    def _on_step(self) -> bool:
        return self.until is None or self.num_timesteps < self.until


class EntropyScheduleCallback(BaseCallback):
    """Sets the entropy bonus before each update: ``start`` decaying linearly to 0.

    SB3's PPO reads ``ent_coef`` as a constant; this sets it at the end of each rollout,
    just before the update, from the same progress SB3 then gives the learning rate's
    schedule (``1 - num_timesteps / total``, the run's total across resumes and curriculum
    stages), and logs it as ``train/ent_coef``.
    """

    def __init__(self, start: float) -> None:
        super().__init__()
        self.start = start

    def _on_rollout_end(self) -> None:
        total = self.model._total_timesteps  # learn's target in steps, carried across resumes
        remaining = max(1.0 - self.model.num_timesteps / total, 0.0)
        self.model.ent_coef = self.start * remaining  # type: ignore[attr-defined]
        self.logger.record("train/ent_coef", self.model.ent_coef)  # type: ignore[attr-defined]

    def _on_step(self) -> bool:
        return True

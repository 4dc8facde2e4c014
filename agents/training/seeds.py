"""Several training seeds of one config, side by side, and their learning curves with spread.

``occgrid-train CONFIG --seeds 0 1 2 --jobs 2`` trains one run per seed into
``OUT/seed_<k>/`` (each an ordinary :func:`agents.training.train.train` run: its checkpoints,
``episodes.csv``, best and final models; an interrupted seed resumes from its checkpoints
when the command is repeated) on the benchmark's backends (:func:`agents.bench.sweep.execute`:
local worker processes with one torch thread each, or Ray with ``--backend ray``), then
writes ``OUT/learning_curves.png`` (per seed, and their mean with the band from the lowest
to the highest seed) and ``OUT/seeds.md`` (per seed: steps trained, the final coverage of the
last episodes, wall time; across seeds: mean, sample standard deviation and the IQM with a
bootstrap interval, :mod:`agents.bench.stats`).
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.bench.stats import stratified_bootstrap
from agents.training.plots import read_episodes

__all__ = ["SeedJob", "curves", "learning_curves_png", "seeds_markdown", "train_seeds"]

#: Episodes at the end of a run whose coverage is its final score.
LAST_EPISODES = 20


@dataclass(frozen=True)
class SeedJob:
    """One seed's run: the config file, its overrides and the seed (picklable)."""

    config: str
    overrides: Mapping[str, Any]
    seed: int
    out_dir: str


def _train_job(job: SeedJob) -> dict[str, Any]:
    """Train one seed (in a worker); returns what the report needs."""
    from agents.training.config import load_train_config
    from agents.training.train import train

    overrides = {
        **dict(job.overrides),
        "seed": job.seed,
        "out_dir": job.out_dir,
        "progress_bar": False,
    }
    config = load_train_config(job.config, overrides)
    start = time.perf_counter()
    model = train(config)
    return {
        "seed": job.seed,
        "timesteps": int(model.num_timesteps),
        "wall_s": time.perf_counter() - start,
    }


def train_seeds(
    config: str | os.PathLike[str],
    seeds: Sequence[int],
    out: str | os.PathLike[str],
    overrides: Mapping[str, Any] | None = None,
    backend: str = "local",
    jobs: int = 1,
    ray_address: str | None = None,
) -> list[dict[str, Any]]:
    """Train ``config`` once per seed into ``out/seed_<k>``, then write the seeds' report.

    Args:
        config: The training YAML.
        seeds: The seeds (distinct).
        out: Output folder of the whole set.
        overrides: Config overrides for every seed (as ``--set``); ``seed``, ``out_dir``
            and ``progress_bar`` are set per seed.
        backend: ``"local"`` or ``"ray"`` (:func:`agents.bench.sweep.execute`).
        jobs: Seeds trained at once.
        ray_address: A running Ray cluster's address, else a local instance.

    Returns:
        Per seed that finished: its seed, steps trained and wall seconds.

    Raises:
        ConfigError: For a bad config, before any seed runs.
        ValueError: For no seeds or a repeated one.
        RuntimeError: If a seed failed (after the others finished and the report is written).
    """
    from agents.bench.sweep import check_backend, execute
    from agents.training.config import load_train_config

    seeds = [int(s) for s in seeds]
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be distinct integers, at least one, got {seeds}")
    check_backend(backend, jobs)
    load_train_config(config, dict(overrides or {}))  # a bad config fails here, not in a worker
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    jobs_list = [
        SeedJob(os.fspath(config), dict(overrides or {}), s, os.fspath(root / f"seed_{s}"))
        for s in seeds
    ]
    finished: list[dict[str, Any]] = []
    failures: list[str] = []
    for job, outcome in execute(_train_job, jobs_list, backend, jobs, ray_address):
        if isinstance(outcome, BaseException):
            failures.append(f"seed {job.seed}: {type(outcome).__name__}: {outcome}")
        else:
            finished.append(outcome)
    finished.sort(key=lambda r: r["seed"])
    folders = [root / f"seed_{r['seed']}" for r in finished]
    if folders:
        (root / "seeds.md").write_text(seeds_markdown(folders, finished), encoding="utf-8")
        learning_curves_png(folders, root / "learning_curves.png")
    if failures:
        raise RuntimeError("training failed for " + "; ".join(failures))
    return finished


def _episodes(folder: Path) -> tuple[np.ndarray, np.ndarray]:
    """Env steps at each episode's end and its final coverage."""
    log = read_episodes(folder)
    return log.steps, log.coverage


def curves(folders: Sequence[Path], points: int = 50) -> tuple[np.ndarray, np.ndarray]:
    """Every seed's coverage curve on a common grid of env steps.

    Each seed's episode coverages are averaged over a running window (a tenth of its
    episodes, at most 50) and read at ``points`` steps up to the fewest steps any seed
    trained, so the seeds are compared where all of them have data.

    Returns:
        The env steps ``(points,)`` and the coverage per seed ``(seeds, points)``.
    """
    series = [_episodes(Path(f)) for f in folders]
    series = [(s, c) for s, c in series if s.size]
    if not series:
        raise ValueError(f"no episodes logged in {[os.fspath(f) for f in folders]}")
    end = min(int(s[-1]) for s, _ in series)
    start = max(int(s[0]) for s, _ in series)
    grid = np.linspace(start, max(end, start), points)
    out = []
    for steps, coverage in series:
        window = max(1, min(50, coverage.size // 10))
        smooth = np.convolve(coverage, np.ones(window) / window, mode="full")[: coverage.size]
        smooth[: window - 1] /= np.arange(1, window) / window  # the first, shorter windows
        out.append(np.interp(grid, steps, smooth))
    return grid, np.asarray(out)


def learning_curves_png(folders: Sequence[Path], path: Path) -> Path:
    """Coverage against env steps: each seed thin, their mean thick, min-max band shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps, per_seed = curves(folders)
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for folder, curve in zip(folders, per_seed, strict=True):
        ax.plot(steps, 100 * curve, lw=0.8, alpha=0.6, label=Path(folder).name)
    ax.fill_between(steps, 100 * per_seed.min(0), 100 * per_seed.max(0), color="0.8", alpha=0.5)
    ax.plot(steps, 100 * per_seed.mean(0), color="k", lw=2.0, label=f"mean of {len(folders)}")
    ax.set_xlabel("env steps")
    ax.set_ylabel("episode coverage (%)")
    ax.set_title("Training coverage per seed (band: lowest to highest seed)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def seeds_markdown(folders: Sequence[Path], finished: Sequence[dict[str, Any]]) -> str:
    """The seeds' table and their spread."""
    lines = [
        "# Training seeds",
        "",
        f"Final coverage: mean of the last {LAST_EPISODES} training episodes of each seed.",
        "",
        "| seed | env steps | final coverage % | wall (min) |",
        "|---:|---:|---:|---:|",
    ]
    finals = []
    for folder, result in zip(folders, finished, strict=True):
        steps, coverage = _episodes(Path(folder))
        final = float(coverage[-LAST_EPISODES:].mean()) if coverage.size else float("nan")
        finals.append(final)
        env_steps = int(steps[-1]) if steps.size else 0
        lines.append(
            f"| {result['seed']} | {env_steps:,} | {100 * final:.1f} | "
            f"{result['wall_s'] / 60:.1f} |"
        )
    values = np.array([f for f in finals if np.isfinite(f)])
    lines.append("")
    if values.size:
        spread = f" ± {100 * values.std(ddof=1):.1f}" if values.size > 1 else ""
        interval = stratified_bootstrap([values])
        lines.append(
            f"Across {values.size} seeds: mean {100 * values.mean():.1f}{spread} %, IQM "
            f"{interval.text(100.0, 1)} % (95 % bootstrap interval over seeds)."
        )
        lines.append("")
    return "\n".join(lines)

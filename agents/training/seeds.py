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

With ``--variant "NAME KEY=VALUE ..."`` (repeatable) every variant, an override set on top of
the config, trains every seed, all runs side by side on the same backends, into
``OUT/<NAME>/seed_<k>/``; each variant gets its own ``seeds.md`` and ``learning_curves.png``,
and ``OUT/variants.md`` sets the variants side by side (final training coverage across seeds,
mean, standard deviation and IQM with a bootstrap interval).
"""

from __future__ import annotations

import os
import re
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.bench.stats import stratified_bootstrap
from agents.training.plots import read_episodes
from occgrid_env.config import ConfigError, merge_mappings

__all__ = [
    "SeedJob",
    "curves",
    "learning_curves_png",
    "parse_variant",
    "seeds_markdown",
    "train_seeds",
    "variants_markdown",
]

#: What a variant's name may be (it names a folder).
_VARIANT_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")

#: Episodes at the end of a run whose coverage is its final score.
LAST_EPISODES = 20


@dataclass(frozen=True)
class SeedJob:
    """One seed's run: the config file, its overrides and the seed (picklable)."""

    config: str
    overrides: Mapping[str, Any]
    seed: int
    out_dir: str
    variant: str | None = None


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
        "variant": job.variant,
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
    variants: Mapping[str, Mapping[str, Any]] | None = None,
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
        variants: Named override sets (merged over ``overrides``, see :func:`parse_variant`):
            each trains every seed into ``out/<name>/seed_<k>`` (its own report there), all
            runs side by side, and ``out/variants.md`` compares them. None: one set.

    Returns:
        Per run that finished: its seed, variant (None without variants), steps trained and
        wall seconds.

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
    base = dict(overrides or {})
    sets: dict[str | None, dict[str, Any]] = {None: base}
    if variants is not None:
        if not variants:
            raise ValueError("variants must name at least one variant")
        for given in variants:
            if not _VARIANT_NAME.match(given):
                raise ValueError(
                    f"variant name {given!r} must be letters, digits, '_', '.' or '-' (a folder)"
                )
        sets = {name: _merged(base, extra) for name, extra in variants.items()}
    for label, values in sets.items():  # a bad config fails here, not in a worker
        try:
            load_train_config(config, values)
        except ConfigError as exc:
            raise ConfigError(f"variant {label}: {exc}" if label else str(exc)) from None
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    jobs_list = [
        SeedJob(
            os.fspath(config),
            values,
            s,
            os.fspath((root / name if name else root) / f"seed_{s}"),
            name,
        )
        for name, values in sets.items()
        for s in seeds
    ]
    finished: list[dict[str, Any]] = []
    failures: list[str] = []
    for job, outcome in execute(_train_job, jobs_list, backend, jobs, ray_address):
        if isinstance(outcome, BaseException):
            where = f"variant {job.variant} seed {job.seed}" if job.variant else f"seed {job.seed}"
            failures.append(f"{where}: {type(outcome).__name__}: {outcome}")
        else:
            finished.append(outcome)
    finished.sort(key=lambda r: (list(sets).index(r["variant"]), r["seed"]))
    rows = []
    for name in sets:
        mine = [r for r in finished if r["variant"] == name]
        folder = root / name if name else root
        folders = [folder / f"seed_{r['seed']}" for r in mine]
        if folders:
            (folder / "seeds.md").write_text(seeds_markdown(folders, mine), encoding="utf-8")
            learning_curves_png(folders, folder / "learning_curves.png")
        if name is not None:
            extra = dict(variants[name]) if variants else {}
            rows.append((name, extra, folders, mine))
    if rows:
        (root / "variants.md").write_text(variants_markdown(rows), encoding="utf-8")
    if failures:
        raise RuntimeError("training failed for " + "; ".join(failures))
    return finished


def _merged(base: Mapping[str, Any], extra: Mapping[str, Any]) -> dict[str, Any]:
    return dict(merge_mappings(base, extra))


def parse_variant(text: str) -> tuple[str, dict[str, Any]]:
    """``"NAME KEY=VALUE ..."`` -> ``(NAME, nested overrides)``, as ``--set`` reads them.

    Raises:
        ConfigError: for a missing name or a malformed assignment.
    """
    from agents.training.config import parse_set

    tokens = text.split()
    if not tokens or "=" in tokens[0]:
        raise ConfigError(
            f"--variant {text!r}: give a name first, then KEY=VALUE overrides, e.g. "
            "--variant 'ent0 ppo.ent_coef=0'"
        )
    return tokens[0], parse_set(tokens[1:])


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


def final_coverages(folders: Sequence[Path]) -> list[float]:
    """Each run's final coverage: the mean of its last LAST_EPISODES training episodes."""
    finals = []
    for folder in folders:
        _, coverage = _episodes(Path(folder))
        finals.append(float(coverage[-LAST_EPISODES:].mean()) if coverage.size else float("nan"))
    return finals


def _spread(finals: Sequence[float]) -> tuple[str, str]:
    """(mean ± standard deviation, IQM [95 % interval]) of final coverages, in %."""
    values = np.array([f for f in finals if np.isfinite(f)])
    if not values.size:
        return "-", "-"
    spread = f" ± {100 * values.std(ddof=1):.1f}" if values.size > 1 else ""
    return f"{100 * values.mean():.1f}{spread}", stratified_bootstrap([values]).text(100.0, 1)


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
    finals = final_coverages(folders)
    for folder, result, final in zip(folders, finished, finals, strict=True):
        steps, _ = _episodes(Path(folder))
        env_steps = int(steps[-1]) if steps.size else 0
        lines.append(
            f"| {result['seed']} | {env_steps:,} | {100 * final:.1f} | "
            f"{result['wall_s'] / 60:.1f} |"
        )
    n = int(np.isfinite(finals).sum())
    lines.append("")
    if n:
        mean, iqm = _spread(finals)
        lines.append(
            f"Across {n} seeds: mean {mean} %, IQM {iqm} % (95 % bootstrap interval over seeds)."
        )
        lines.append("")
    return "\n".join(lines)


def variants_markdown(
    rows: Sequence[tuple[str, Mapping[str, Any], Sequence[Path], Sequence[dict[str, Any]]]],
) -> str:
    """The variants side by side: (name, overrides, seed folders, finished runs) each."""
    lines = [
        "# Training variants",
        "",
        f"Final coverage: mean of the last {LAST_EPISODES} training episodes of each seed; "
        "across seeds the mean ± sample standard deviation and the IQM [95 % bootstrap "
        "interval]. Each variant's seeds: NAME/seeds.md, NAME/learning_curves.png.",
        "",
        "| variant | overrides | seeds | final coverage % | IQM % | wall (min, mean) |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for name, extra, folders, finished in rows:
        mean, iqm = _spread(final_coverages(folders))
        wall = np.mean([r["wall_s"] for r in finished]) / 60 if finished else float("nan")
        text = ", ".join(f"`{k}={v}`" for k, v in _flat(extra)) or "(none)"
        lines.append(f"| {name} | {text} | {len(finished)} | {mean} | {iqm} | {wall:.1f} |")
    lines.append("")
    return "\n".join(lines)


def _flat(values: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = []
    for key, value in values.items():
        if isinstance(value, Mapping):
            out.extend(_flat(value, f"{prefix}{key}."))
        else:
            out.append((f"{prefix}{key}", value))
    return out

"""Choosing a training run's checkpoint by deterministic runs on validation layouts.

A run's own evaluations during training (``best_model.zip``: a few episodes of training
layouts) are too few to choose by: for the shipped recipe's three seeds they chose worse
checkpoints than the last one. This runs every candidate of every run through the benchmark
(:func:`agents.bench.sweep.run_sweep`: resumable, side by side on its backends), acting
deterministically and without the stall recovery, on the layouts of a validation spec
(``configs/bench/ppo_selection.yaml``: procedural mazes and mixed layouts of seeds that the
held-out specs do not use), and keeps for each run the candidate with the lowest mean time
to 95 % coverage (a run that never gets there counts at its time limit, so a candidate that
stalls pays for it), ties broken by the higher mean final coverage::

    python -m agents.training.selection runs/ppo_own_map/seed_0 runs/ppo_own_map/seed_1 \\
        --from 300000 --every 50000 --jobs 2 --out out/selection

The candidates of a run are its checkpoints (``checkpoints/ppo_<N>_steps.zip``) at multiples
of ``--every`` decisions from ``--from`` on, and its ``final_model.zip``. ``OUT/selection.md``
lists every candidate's figures; each run gets ``selected_model.zip`` and its statistics
(copies of the chosen files; nothing else in the run is touched) and ``selected_model.json``
(which candidate, its figures, the spec). Judge the chosen models on other layouts (the
held-out specs): the validation figures of the winner are biased upwards by the choice.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import sys
import zipfile
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.bench.cli import load_spec_file
from agents.bench.runs import BenchSpecError, ExplorerSpec
from agents.bench.stats import time_to_level
from agents.bench.sweep import DEFAULT_COVERAGE_TARGET, DEFAULT_MAX_SIM_TIME_S, run_sweep
from agents.ppo import STATS_SUFFIX

__all__ = ["Candidate", "Choice", "candidates", "main", "select_checkpoints"]

DEFAULT_SPEC = Path(__file__).resolve().parents[2] / "configs" / "bench" / "ppo_selection.yaml"
SELECTED = "selected_model"
#: Runs per world where a spec names none: more than the benchmark's default, to choose by.
DEFAULT_SEEDS = 5
_CHECKPOINT = re.compile(r"ppo_(\d+)_steps\.zip")


@dataclass(frozen=True)
class Candidate:
    """One model of a training run: a checkpoint or the final model."""

    run: Path
    path: Path
    steps: int

    @property
    def label(self) -> str:
        """Its name in the benchmark's outputs: ``<run folder>@<decisions>``."""
        return f"{self.run.name}@{self.steps}"


@dataclass(frozen=True)
class Choice:
    """A candidate's validation figures (means over the spec's runs)."""

    label: str
    path: str
    steps: int
    coverage_mean: float
    reached_95: int
    runs: int
    t95_mean_s: float


def _saved_steps(model: Path) -> int:
    """The decisions a saved SB3 model had trained for (its ``data`` entry)."""
    try:
        with zipfile.ZipFile(model) as archive:
            data = json.loads(archive.read("data"))
        return int(data["num_timesteps"])
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as exc:
        raise BenchSpecError(f"{model} is not a stable-baselines3 model: {exc}") from exc


def _stats_of(model: Path) -> Path:
    return model.with_name(model.stem + STATS_SUFFIX)


def candidates(run: Path, start: int = 0, every: int = 1) -> list[Candidate]:
    """The run's checkpoints at multiples of ``every`` decisions from ``start`` on, and its
    final model (left out where a checkpoint of the same step count is listed).

    Raises:
        BenchSpecError: If ``start`` or ``every`` is impossible, the run has no candidate,
            or a candidate lacks its VecNormalize statistics.
    """
    if start < 0 or every < 1:
        raise BenchSpecError(f"--from must be >= 0 and --every >= 1, got {start} and {every}")
    if not run.is_dir():
        raise BenchSpecError(f"{run} is not a training run's folder")
    found: list[Candidate] = []
    for path in sorted((run / "checkpoints").glob("ppo_*_steps.zip")):
        match = _CHECKPOINT.fullmatch(path.name)
        if match is None:
            continue
        steps = int(match.group(1))
        if steps >= start and steps % every == 0:
            found.append(Candidate(run, path, steps))
    final = run / "final_model.zip"
    if final.is_file():
        steps = _saved_steps(final)
        if steps not in {c.steps for c in found}:
            found.append(Candidate(run, final, steps))
    if not found:
        raise BenchSpecError(
            f"{run} has no final_model.zip and no checkpoint at a multiple of {every} "
            f"decisions from {start} on"
        )
    for candidate in found:
        if not _stats_of(candidate.path).is_file():
            raise BenchSpecError(
                f"{candidate.path} has no VecNormalize statistics beside it "
                f"({_stats_of(candidate.path).name})"
            )
    return sorted(found, key=lambda c: c.steps)


def _figures(records: Sequence[dict[str, Any]], candidate: Candidate) -> Choice:
    mine = [r for r in records if r["explorer"] == candidate.label]
    if not mine:
        raise RuntimeError(f"no finished validation run of {candidate.label}")
    return Choice(
        label=candidate.label,
        path=str(candidate.path),
        steps=candidate.steps,
        coverage_mean=float(np.mean([r["coverage_final"] for r in mine])),
        reached_95=sum(r.get("t95_s") is not None for r in mine),
        runs=len(mine),
        t95_mean_s=float(np.mean([time_to_level(r, 95) for r in mine])),
    )


def _shown(path: Path) -> str:
    """``path`` relative to the working folder where it lies below it (the default spec)."""
    try:
        return str(Path(path).resolve().relative_to(Path.cwd()))
    except ValueError:
        return str(path)


def _best(choices: Sequence[Choice]) -> Choice:
    # Rounded so that a difference below what the runs can tell apart goes to the tie-break.
    return min(choices, key=lambda c: (round(c.t95_mean_s, 1), -round(c.coverage_mean, 4)))


def select_checkpoints(
    runs: Sequence[Path],
    out: Path,
    spec: Path = DEFAULT_SPEC,
    start: int = 0,
    every: int = 1,
    jobs: int = 1,
    backend: str = "local",
    progress: bool = True,
    copy: bool = True,
) -> dict[Path, Choice]:
    """Run every candidate of ``runs`` on ``spec``'s layouts and choose one per run.

    Returns:
        Per run, the chosen candidate's figures; ``out/selection.md`` lists all of them.

    Raises:
        BenchSpecError: For a bad spec, run folder or candidate, before anything runs.
    """
    values = load_spec_file(spec)
    if "explorers" in values:
        raise BenchSpecError(
            f"spec file {str(spec)!r}: a selection spec names no explorers (the candidates are)"
        )
    if "worlds" not in values:
        raise BenchSpecError(f"spec file {str(spec)!r} must list the validation 'worlds'")
    runs = [Path(r) for r in runs]
    names = [r.name for r in runs]
    if len(set(names)) != len(names):
        raise BenchSpecError(f"the runs' folder names must differ (they label them): {names}")
    per_run = {run: candidates(run, start, every) for run in runs}
    explorers = [
        ExplorerSpec(c.label, f"ppo:{c.path}", {"stall_recovery": False, "deterministic": True})
        for found in per_run.values()
        for c in found
    ]
    seeds, seed_start = values.get("seeds", DEFAULT_SEEDS), values.get("seed_start", 0)
    result = run_sweep(
        explorers,
        values["worlds"],
        seeds=seeds,
        max_sim_time_s=values.get("max_sim_time_s", DEFAULT_MAX_SIM_TIME_S),
        out=out,
        jobs=jobs,
        backend=backend,
        coverage_target=values.get("coverage_target", DEFAULT_COVERAGE_TARGET),
        plots=False,
        progress=progress,
        title="Checkpoint selection",
        world_times={str(k): v for k, v in values.get("world_times", {}).items()},
        seed_start=seed_start,
        env=values.get("env"),
    )
    if result.failed:
        raise RuntimeError(f"validation runs failed: {result.failed}")
    chosen: dict[Path, Choice] = {}
    lines = [
        "# Checkpoint selection",
        "",
        f"Validation spec `{_shown(spec)}`: worlds {', '.join(values['worlds'])}, "
        f"{seeds} seeds from {seed_start}, deterministic "
        "actions, no stall recovery. Chosen (**bold**): the lowest mean time to 95 % (unreached "
        "runs at their limit), ties by the higher mean coverage.",
        "",
        "| run | decisions | coverage mean (%) | reached 95 % | t95 mean (s) |",
        "|---|---:|---:|---:|---:|",
    ]
    for run, found in per_run.items():
        figures = [_figures(result.records, c) for c in found]
        best = _best(figures)
        chosen[run] = best
        for f in figures:
            mark = "**" if f is best else ""
            lines.append(
                f"| {mark}{run.name}{mark} | {mark}{f.steps}{mark} | {100 * f.coverage_mean:.1f} "
                f"| {f.reached_95}/{f.runs} | {f.t95_mean_s:.0f} |"
            )
        if copy:
            source = Path(best.path)
            shutil.copyfile(source, run / f"{SELECTED}.zip")
            shutil.copyfile(_stats_of(source), run / f"{SELECTED}{STATS_SUFFIX}")
            record = {**asdict(best), "spec": _shown(spec), "validation_out": str(out)}
            (run / f"{SELECTED}.json").write_text(json.dumps(record, indent=1) + "\n")
    (out / "selection.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return chosen


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m agents.training.selection RUN [RUN ...]``."""
    parser = argparse.ArgumentParser(
        prog="python -m agents.training.selection",
        description="Choose each training run's checkpoint by deterministic runs on "
        "validation layouts (writes RUN/selected_model.zip).",
    )
    parser.add_argument("runs", nargs="+", type=Path, help="training run folders")
    parser.add_argument("--spec", type=Path, default=DEFAULT_SPEC, help="validation spec file")
    parser.add_argument("--from", dest="start", type=int, default=0, help="first decisions")
    parser.add_argument("--every", type=int, default=1, help="checkpoints at multiples of this")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes")
    parser.add_argument("--backend", choices=("local", "ray"), default="local")
    parser.add_argument("--out", type=Path, required=True, help="the validation runs' folder")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    try:
        chosen = select_checkpoints(
            args.runs,
            args.out,
            args.spec,
            args.start,
            args.every,
            args.jobs,
            args.backend,
            progress=not args.quiet,
        )
    except BenchSpecError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for run, choice in chosen.items():
        print(
            f"{run}: {choice.label} (coverage {100 * choice.coverage_mean:.1f} %, "
            f"{choice.reached_95}/{choice.runs} to 95 %, t95 mean {choice.t95_mean_s:.0f} s)"
        )
    print(f"wrote {args.out / 'selection.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

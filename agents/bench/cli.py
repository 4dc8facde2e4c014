"""``occgrid-bench``: explorers x worlds x seeds, with tables and figures.

Usage::

    occgrid-bench                                   # short default: built-in worlds, 2 seeds
    occgrid-bench --explorers value_iteration,frontier,random,wall_follower,ppo \\
                  --worlds open,maze,office,gen:maze:1,gen:rooms:2,random:3 \\
                  --seeds 5 --max-sim-time 1800 --out out/bench --jobs 2
    occgrid-bench --paper                           # the paper's table (see agents.bench.paper)

Explorer specs are ``NAME[:PATH][@KEY=VALUE]...`` and world specs are built-in names, ROS map
YAML paths or procedural ``gen:KIND[:LAYOUT_SEED][:size=M][:corridor=M][:clutter=X]`` (and
``random[:SEED]``); :mod:`agents.bench.runs` documents both. Every input is checked before the
first run starts (each explorer is built and asked for one action, each world is built and
reset), so a typo fails in seconds, naming what is wrong.

Each finished run is written at once to ``OUT/runs/<explorer>__<world>__<seed>.json`` (plus an
``.npz`` of its final maps and trajectories); a rerun with the same ``--out`` skips the runs
already there, and ``results.json``, ``results.csv``, ``summary.md`` and the PNGs are
regenerated from those files. Runs are seeded from their seed only, so the same command gives
the same ``results.json`` except for ``decision_ms_mean`` (wall clock).

Backends: ``local`` (default) runs ``--jobs`` worker processes on this machine; ``ray`` sends
each run to a Ray cluster (``pip install "occgrid[ray]"``; ``--ray-address auto`` joins a
running cluster, no address starts a local instance with ``--jobs`` CPUs). Workers only compute;
the driver writes every file.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import math
import multiprocessing
import os
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from agents.base import EXPLORERS
from agents.bench.report import write_report
from agents.bench.runs import (
    BenchSpecError,
    ExplorerSpec,
    RunResult,
    RunSpec,
    WorldSpec,
    parse_explorer,
    parse_world,
    run_one,
    validate_explorer,
    validate_world,
)

__all__ = [
    "DEFAULT_WORLDS",
    "SweepResult",
    "default_explorers",
    "load_records",
    "main",
    "plan_sweep",
    "run_sweep",
]

#: The built-in paper worlds of the default run.
DEFAULT_WORLDS: tuple[str, ...] = ("open", "maze", "office")
DEFAULT_SEEDS = 2
DEFAULT_MAX_SIM_TIME_S = 600.0
DEFAULT_COVERAGE_TARGET = 0.99
DEFAULT_OUT = "out/bench"
#: Parallel runs by default: this machine's cores, at most 2.
DEFAULT_JOBS = max(1, min(2, os.cpu_count() or 1))
_CLASSIC = ("value_iteration", "frontier", "random", "wall_follower")
BACKENDS = ("local", "ray")


def _module_available(name: str) -> bool:
    module_name = EXPLORERS[name].partition(":")[0]
    try:
        __import__(module_name)
    except ImportError:
        return False
    return True


def default_explorers() -> list[str]:
    """The classic explorers that exist, plus ``ppo`` when the shipped policy is there.

    ``ppo`` needs the ``rl`` extra (torch, stable-baselines3) and the shipped
    ``agents/policies/ppo_random.zip``; without either it is left out of the default.
    """
    names = [name for name in _CLASSIC if name in EXPLORERS and _module_available(name)]
    policy = Path(__file__).resolve().parent / "policies" / "ppo_random.zip"
    if "ppo" in EXPLORERS and policy.is_file() and _module_available("ppo"):
        names.append("ppo")
    return names


def _split(values: Sequence[str] | str | None) -> list[str]:
    """Comma-separated lists, possibly given several times."""
    if values is None:
        return []
    if isinstance(values, str):
        values = [values]
    return [item.strip() for value in values for item in value.split(",") if item.strip()]


def plan_sweep(
    explorers: Sequence[str],
    worlds: Sequence[str],
    seeds: int,
    max_sim_time_s: float,
    coverage_target: float = DEFAULT_COVERAGE_TARGET,
    *,
    validate: bool = True,
) -> list[RunSpec]:
    """Parse and check every input, and list the runs (explorer-major, then world, then seed).

    Raises:
        BenchSpecError: For any bad input, before anything runs.
    """
    if not explorers:
        raise BenchSpecError("no explorers given (--explorers)")
    if not worlds:
        raise BenchSpecError("no worlds given (--worlds)")
    if not (isinstance(seeds, int) and seeds >= 1):
        raise BenchSpecError(f"--seeds {seeds!r} must be an integer >= 1")
    if not (math.isfinite(max_sim_time_s) and max_sim_time_s > 0):
        raise BenchSpecError(f"--max-sim-time {max_sim_time_s!r} must be a number of seconds > 0")
    if not (math.isfinite(coverage_target) and 0 < coverage_target <= 1):
        raise BenchSpecError(f"--coverage-target {coverage_target!r} must be in (0, 1]")
    explorer_specs: list[ExplorerSpec] = _unique([parse_explorer(e) for e in explorers])
    world_specs: list[WorldSpec] = _unique([parse_world(w) for w in worlds])
    if validate:
        for explorer in explorer_specs:
            validate_explorer(explorer)
        for world in world_specs:
            validate_world(world, range(seeds))
    return [
        RunSpec(explorer, world, seed, float(max_sim_time_s), float(coverage_target))
        for explorer in explorer_specs
        for world in world_specs
        for seed in range(seeds)
    ]


def _unique(specs: list[Any]) -> list[Any]:
    seen: dict[str, Any] = {}
    for spec in specs:
        seen.setdefault(spec.label, spec)
    return list(seen.values())


# ------------------------------------------------------------------------------ run files


def _run_paths(out: Path, spec: RunSpec) -> tuple[Path, Path]:
    runs = out / "runs"
    return runs / f"{spec.key}.json", runs / f"{spec.key}.npz"


def _load_finished(out: Path, spec: RunSpec) -> dict[str, Any] | None:
    """The stored record of ``spec`` if there is one for exactly this run, else None."""
    path, _ = _run_paths(out, spec)
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict):
        return None
    identity = spec.identity()
    if any(record.get(key) != value for key, value in identity.items()):
        return None
    return record


def _save(out: Path, spec: RunSpec, result: RunResult) -> None:
    """Write a run's arrays, then its record (the record's presence marks the run done)."""
    json_path, npz_path = _run_paths(out, spec)
    json_path.parent.mkdir(parents=True, exist_ok=True)
    tmp_npz = npz_path.with_name(npz_path.stem + ".tmp.npz")
    arrays: dict[str, Any] = dict(result.arrays)
    np.savez_compressed(tmp_npz, **arrays)
    os.replace(tmp_npz, npz_path)
    tmp_json = json_path.with_name(json_path.name + ".tmp")
    tmp_json.write_text(json.dumps(result.record, indent=1) + "\n", encoding="utf-8")
    os.replace(tmp_json, json_path)


def load_records(
    out: str | os.PathLike[str], specs: Sequence[RunSpec]
) -> tuple[list[dict[str, Any]], list[dict[str, np.ndarray] | None]]:
    """The stored records (and arrays, None if missing) of the finished runs among ``specs``."""
    records: list[dict[str, Any]] = []
    arrays: list[dict[str, np.ndarray] | None] = []
    for spec in specs:
        record = _load_finished(Path(out), spec)
        if record is None:
            continue
        records.append(record)
        _, npz_path = _run_paths(Path(out), spec)
        try:
            with np.load(npz_path) as data:
                arrays.append({key: data[key] for key in data.files})
        except (OSError, ValueError):
            arrays.append(None)
    return records, arrays


# -------------------------------------------------------------------------------- backends


def _worker_init() -> None:
    """One thread per worker process: parallel torch or BLAS threads thrash on few cores."""
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = "1"


def _run_in_worker(spec: RunSpec, map_dir: str | None) -> RunResult:
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)
    return run_one(spec, map_dir)


_RAY_MAP_DIR: str | None = None


def _run_on_ray(spec: RunSpec) -> RunResult:
    """A Ray task: maps go to a folder on the worker's own host."""
    global _RAY_MAP_DIR
    if _RAY_MAP_DIR is None:
        _RAY_MAP_DIR = tempfile.mkdtemp(prefix="occgrid-bench-maps-")
    return _run_in_worker(spec, _RAY_MAP_DIR)


def _local_results(
    specs: Sequence[RunSpec], jobs: int, map_dir: Path
) -> Iterator[tuple[RunSpec, RunResult | BaseException]]:
    if jobs == 1:
        for spec in specs:
            try:
                yield spec, run_one(spec, map_dir)
            except Exception as exc:  # reported per run; the sweep goes on
                yield spec, exc
        return
    context = multiprocessing.get_context("spawn")
    pool = cf.ProcessPoolExecutor(jobs, mp_context=context, initializer=_worker_init)
    try:
        futures = {pool.submit(_run_in_worker, spec, str(map_dir)): spec for spec in specs}
        for future in cf.as_completed(futures):
            error = future.exception()
            yield futures[future], error if error is not None else future.result()
    finally:
        # On an interrupt, do not wait for the runs in flight: what is saved is saved.
        pool.shutdown(wait=False, cancel_futures=True)


def _ray_results(
    specs: Sequence[RunSpec], jobs: int, address: str | None
) -> Iterator[tuple[RunSpec, RunResult | BaseException]]:
    try:
        import ray
    except ImportError as exc:
        raise BenchSpecError(
            '--backend ray needs Ray: pip install "occgrid[ray]" (or "ray[default]")'
        ) from exc
    started = False
    if not ray.is_initialized():
        if address:
            ray.init(address=address, include_dashboard=False, log_to_driver=False)
        else:
            ray.init(num_cpus=jobs, include_dashboard=False, log_to_driver=False)
        started = True
    try:
        task = ray.remote(num_cpus=1)(_run_on_ray)
        pending = {task.remote(spec): spec for spec in specs}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                spec = pending.pop(ref)
                try:
                    yield spec, ray.get(ref)
                except Exception as exc:  # a failed task: report it, keep the others
                    yield spec, exc
    finally:
        if started:
            ray.shutdown()


# ----------------------------------------------------------------------------------- sweep


@dataclass
class SweepResult:
    """What a sweep did.

    Attributes:
        out: The output folder.
        records: Records of every finished run of the sweep, in sweep order.
        ran: Keys of the runs executed now.
        skipped: Keys of the runs found finished in ``out/runs`` and not rerun.
        failed: Key and error message of each run that raised.
        wall_s: Wall-clock seconds of the sweep (not stored in any output file).
        files: The result files written.
    """

    out: Path
    records: list[dict[str, Any]]
    ran: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    failed: list[tuple[str, str]] = field(default_factory=list)
    wall_s: float = 0.0
    files: list[Path] = field(default_factory=list)


def run_sweep(
    explorers: Sequence[str] | None = None,
    worlds: Sequence[str] | None = None,
    seeds: int = DEFAULT_SEEDS,
    max_sim_time_s: float = DEFAULT_MAX_SIM_TIME_S,
    out: str | os.PathLike[str] = DEFAULT_OUT,
    *,
    jobs: int = 1,
    backend: str = "local",
    coverage_target: float = DEFAULT_COVERAGE_TARGET,
    ray_address: str | None = None,
    rerun: bool = False,
    plots: bool = True,
    progress: bool = True,
    title: str = "Benchmark",
    on_result: Callable[[RunSpec, RunResult], None] | None = None,
) -> SweepResult:
    """Run (or resume) a sweep and write its outputs into ``out``.

    Args:
        explorers: Explorer specs; None for :func:`default_explorers`.
        worlds: World specs; None for :data:`DEFAULT_WORLDS`.
        seeds: Seeds 0 .. seeds - 1 per explorer and world.
        max_sim_time_s: Simulated seconds per run at most.
        out: Output folder (created).
        jobs: Worker processes (local) or CPUs of a new local Ray instance.
        backend: ``"local"`` or ``"ray"``.
        coverage_target: A run ends when its coverage reaches this.
        ray_address: Address of a running Ray cluster (``"auto"``), else a local instance.
        rerun: Run everything again, ignoring finished run files.
        plots: Draw the PNGs.
        progress: Show a tqdm progress bar.
        title: Heading of ``summary.md``.
        on_result: Called after each finished run is saved.

    Raises:
        BenchSpecError: For any bad input, before anything runs.
    """
    started = time.perf_counter()
    if backend not in BACKENDS:
        raise BenchSpecError(f"--backend {backend!r} must be one of {', '.join(BACKENDS)}")
    if not (isinstance(jobs, int) and jobs >= 1):
        raise BenchSpecError(f"--jobs {jobs!r} must be an integer >= 1")
    if backend == "ray":
        try:
            import ray  # noqa: F401
        except ImportError as exc:
            raise BenchSpecError(
                '--backend ray needs Ray: pip install "occgrid[ray]" (or "ray[default]")'
            ) from exc
    specs = plan_sweep(
        default_explorers() if explorers is None else explorers,
        list(DEFAULT_WORLDS) if worlds is None else worlds,
        seeds,
        max_sim_time_s,
        coverage_target,
    )
    out_dir = Path(out)
    (out_dir / "runs").mkdir(parents=True, exist_ok=True)
    explorer_labels = list(dict.fromkeys(s.explorer.label for s in specs))
    world_labels = list(dict.fromkeys(s.world.label for s in specs))
    sweep = {
        "explorers": explorer_labels,
        "worlds": world_labels,
        "seeds": seeds,
        "max_sim_time_s": float(max_sim_time_s),
        "coverage_target": float(coverage_target),
    }
    (out_dir / "sweep.json").write_text(json.dumps(sweep, indent=1) + "\n", encoding="utf-8")
    result = SweepResult(out_dir, [])
    todo: list[RunSpec] = []
    for spec in specs:
        if not rerun and _load_finished(out_dir, spec) is not None:
            result.skipped.append(spec.key)
        else:
            todo.append(spec)

    bar = _progress(len(specs), len(result.skipped), progress)
    try:
        if todo:
            results = (
                _ray_results(todo, jobs, ray_address)
                if backend == "ray"
                else _local_results(todo, jobs, out_dir / "worlds")
            )
            for spec, outcome in results:
                if isinstance(outcome, BaseException):
                    result.failed.append((spec.key, f"{type(outcome).__name__}: {outcome}"))
                    bar.write(f"run {spec.key} failed: {type(outcome).__name__}: {outcome}")
                else:
                    _save(out_dir, spec, outcome)
                    result.ran.append(spec.key)
                    if on_result is not None:
                        on_result(spec, outcome)
                    cov = outcome.record["coverage_final"]
                    bar.set_postfix_str(f"{spec.key} {100 * cov:.0f}%", refresh=False)
                bar.update(1)
    finally:
        bar.close()
    records, arrays = load_records(out_dir, specs)
    result.records = records
    command = (
        f"occgrid-bench --explorers {','.join(explorer_labels)} "
        f"--worlds {','.join(world_labels)} --seeds {seeds} --max-sim-time {max_sim_time_s:g}"
    )
    if coverage_target != DEFAULT_COVERAGE_TARGET:
        command += f" --coverage-target {coverage_target:g}"
    result.files = write_report(out_dir, records, arrays, plots=plots, title=title, command=command)
    result.wall_s = time.perf_counter() - started
    return result


class _NoBar:
    def update(self, n: int = 1) -> None:
        pass

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
        pass

    def write(self, s: str) -> None:
        print(s, file=sys.stderr)

    def close(self) -> None:
        pass


def _progress(total: int, done: int, enabled: bool) -> Any:
    if not enabled:
        return _NoBar()
    try:
        from tqdm import tqdm
    except ImportError:
        return _NoBar()
    return tqdm(total=total, initial=done, unit="run", desc="occgrid-bench", dynamic_ncols=True)


# ------------------------------------------------------------------------------------- CLI


def build_parser() -> argparse.ArgumentParser:
    """The ``occgrid-bench`` argument parser."""
    parser = argparse.ArgumentParser(
        prog="occgrid-bench",
        description="Benchmark explorers x worlds x seeds; all times in simulated seconds.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=(
            "explorer specs: NAME[:PATH][@KEY=VALUE]... with NAME one of "
            f"{', '.join(sorted(EXPLORERS))} (e.g. ppo:model.zip, value_iteration@preset=paper)\n"
            "world specs: a built-in name (open, maze, office, tiny), a ROS map .yaml path, or\n"
            "  gen:KIND[:LAYOUT_SEED][:size=M][:corridor=M][:clutter=X], KIND maze|rooms|mixed\n"
            "  (no layout seed: a new layout per run seed); random[:SEED] = gen:mixed[:SEED]"
        ),
    )
    parser.add_argument(
        "--explorers",
        action="append",
        help="comma-separated explorer specs (default: the classic explorers available, plus "
        "ppo when its shipped policy exists)",
    )
    parser.add_argument(
        "--worlds",
        action="append",
        help=f"comma-separated world specs (default: {','.join(DEFAULT_WORLDS)})",
    )
    parser.add_argument("--seeds", type=int, default=DEFAULT_SEEDS, help="seeds 0..N-1 per pair")
    parser.add_argument(
        "--max-sim-time",
        type=float,
        default=DEFAULT_MAX_SIM_TIME_S,
        metavar="SECONDS",
        help=f"simulated seconds per run at most (default {DEFAULT_MAX_SIM_TIME_S:g})",
    )
    parser.add_argument(
        "--coverage-target",
        type=float,
        default=DEFAULT_COVERAGE_TARGET,
        help=f"a run ends at this coverage (default {DEFAULT_COVERAGE_TARGET})",
    )
    parser.add_argument("--out", default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT})")
    parser.add_argument(
        "--jobs",
        type=int,
        default=DEFAULT_JOBS,
        help=f"parallel runs (default {DEFAULT_JOBS}: the cores here, at most 2)",
    )
    parser.add_argument("--backend", choices=BACKENDS, default="local", help="where runs execute")
    parser.add_argument(
        "--ray-address", default=None, help="Ray cluster address (e.g. auto); default: local"
    )
    parser.add_argument("--rerun", action="store_true", help="ignore finished run files")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNGs")
    parser.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    parser.add_argument(
        "--paper",
        action="store_true",
        help=(
            "run the paper's setting and print its table (see python -m agents.bench.paper --help)"
        ),
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``occgrid-bench``; returns the exit status."""
    args = build_parser().parse_args(argv)
    if args.paper:
        from agents.bench import paper

        forwarded = ["--seeds", str(args.seeds)] if args.seeds != DEFAULT_SEEDS else []
        if args.max_sim_time != DEFAULT_MAX_SIM_TIME_S:
            forwarded += ["--max-sim-time", str(args.max_sim_time)]
        if args.out != DEFAULT_OUT:
            forwarded += ["--out", args.out]
        forwarded += ["--jobs", str(args.jobs), "--backend", args.backend]
        return paper.main(forwarded)
    try:
        result = run_sweep(
            _split(args.explorers) if args.explorers else None,
            _split(args.worlds) if args.worlds else None,
            seeds=args.seeds,
            max_sim_time_s=args.max_sim_time,
            out=args.out,
            jobs=args.jobs,
            backend=args.backend,
            coverage_target=args.coverage_target,
            ray_address=args.ray_address,
            rerun=args.rerun,
            plots=not args.no_plots,
            progress=not args.quiet,
        )
    except BenchSpecError as exc:
        print(f"occgrid-bench: error: {exc}", file=sys.stderr)
        return 2
    if not args.quiet:
        print((result.out / "summary.md").read_text(encoding="utf-8"))
        print(
            f"{len(result.ran)} runs done, {len(result.skipped)} already finished, "
            f"{len(result.failed)} failed; {result.wall_s:.0f} s wall clock; outputs in "
            f"{result.out}/"
        )
    for key, message in result.failed:
        print(f"failed: {key}: {message}", file=sys.stderr)
    return 1 if result.failed else 0


if __name__ == "__main__":
    sys.exit(main())

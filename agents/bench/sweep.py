"""The sweep driver: explorers x worlds x seeds, resumable, on local workers or Ray.

:func:`run_sweep` checks every input before the first run starts (each explorer is built and
asked for one action, each world is built and reset), so a typo fails in seconds, naming what
is wrong. ``occgrid-bench`` (:mod:`agents.bench.cli`) is its command line. The checks, the
runs and the report's figures all go to the same :class:`Workers`: with ``jobs > 1`` the
driver never imports torch (seconds), and a worker that checked the PPO explorer has it
loaded for its runs.

Each finished run is written at once to ``OUT/runs/<explorer>__<world>__<seed>.json`` (plus an
``.npz`` of its final maps and trajectories); a rerun with the same ``out`` skips the runs
already there (a run whose ``.npz`` cannot be read counts as missing and runs again, with a
warning), and ``results.json``, ``results.csv``, ``summary.md`` and the PNGs are regenerated
from those files. Runs are seeded from their seed only, so the same command gives the same
``results.json`` except for ``decision_ms_mean`` (wall clock).

Backends: ``local`` runs ``jobs`` worker processes on this machine (they exit when the driver
dies, however it dies); ``ray`` sends each run to a Ray cluster (``pip install
"occgrid[ray]"``; ``ray_address="auto"`` joins a running cluster, no address starts a local
instance with ``jobs`` CPUs). Workers only compute; the driver writes every file.
"""

from __future__ import annotations

import concurrent.futures as cf
import importlib.util
import json
import math
import multiprocessing
import os
import sys
import threading
import time
import warnings
import zipfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from agents.base import EXPLORERS
from agents.bench.provenance import provenance
from agents.bench.report import write_report
from agents.bench.runs import (
    BenchSpecError,
    ExplorerSpec,
    RunResult,
    RunSpec,
    WorldSpec,
    check_env_overrides,
    parse_explorer,
    parse_world,
    run_one,
    validate_explorer,
    validate_world,
)

__all__ = [
    "BACKENDS",
    "DEFAULT_WORLDS",
    "SweepResult",
    "Workers",
    "check_backend",
    "check_groups",
    "default_explorers",
    "execute",
    "load_records",
    "plan_sweep",
    "run_sweep",
    "split_specs",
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

SpecT = TypeVar("SpecT")
ResultT = TypeVar("ResultT")


#: What a built-in explorer's module imports beyond the core dependencies.
_EXTRA_MODULES = {
    "ppo": ("torch", "stable_baselines3"),
    "ppo_goal": ("torch", "stable_baselines3"),
}


def _module_available(name: str) -> bool:
    """Whether the explorer's module and what it needs are installed (none is imported:
    torch alone takes seconds)."""
    needed = (EXPLORERS[name].partition(":")[0], *_EXTRA_MODULES.get(name, ()))
    try:
        return all(importlib.util.find_spec(module) is not None for module in needed)
    except (ImportError, ValueError):
        return False


def default_explorers() -> list[str]:
    """The classic explorers that exist, plus ``ppo`` when the shipped policy is there.

    ``ppo`` needs the ``rl`` extra (torch, stable-baselines3) and the shipped
    ``agents/policies/ppo_random.zip``; without either it is left out of the default.
    """
    names = [name for name in _CLASSIC if name in EXPLORERS and _module_available(name)]
    # agents/policies/, beside agents/bench/ (agents.ppo imports torch, so not imported here).
    policy = Path(__file__).resolve().parents[1] / "policies" / "ppo_random.zip"
    if "ppo" in EXPLORERS and policy.is_file() and _module_available("ppo"):
        names.append("ppo")
    return names


def split_specs(values: Sequence[str] | str | None) -> list[str]:
    """Comma-separated spec lists, possibly given several times.

    Commas inside brackets or braces belong to the spec, so a list-valued option stays whole:
    ``ppo:m.zip@wheel_actions=[[1,1],[1,-1]],random`` is two specs.

    Raises:
        BenchSpecError: For unbalanced brackets, naming the text.
    """
    if values is None:
        return []
    if isinstance(values, str):
        values = [values]
    items: list[str] = []
    for value in values:
        depth, start = 0, 0
        for i, char in enumerate(value):
            if char in "[{(":
                depth += 1
            elif char in "]})":
                depth -= 1
                if depth < 0:
                    raise BenchSpecError(f"unbalanced {char!r} in {value!r}")
            elif char == "," and depth == 0:
                items.append(value[start:i])
                start = i + 1
        if depth != 0:
            raise BenchSpecError(f"unbalanced brackets in {value!r}")
        items.append(value[start:])
    return [item.strip() for item in items if item.strip()]


def _check_seconds(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise BenchSpecError(f"{what} {value!r} must be a number of seconds > 0")
    if not (math.isfinite(value) and value > 0):
        raise BenchSpecError(f"{what} {value!r} must be a number of seconds > 0")
    return float(value)


def plan_sweep(
    explorers: Sequence[str | ExplorerSpec],
    worlds: Sequence[str],
    seeds: int,
    max_sim_time_s: float,
    coverage_target: float = DEFAULT_COVERAGE_TARGET,
    *,
    world_times: Mapping[str, float] | None = None,
    seed_start: int = 0,
    validate: bool = True,
    env: Mapping[str, Any] | None = None,
    workers: Workers | None = None,
) -> list[RunSpec]:
    """Parse and check every input, and list the runs (explorer-major, then world, then seed).

    Args:
        explorers: Explorer specs (strings, or specs read from a YAML file).
        worlds: World specs.
        seeds: Runs per explorer and world: seeds ``seed_start .. seed_start + seeds - 1``.
        max_sim_time_s: Simulated seconds per run at most.
        coverage_target: A run ends when its coverage reaches this.
        world_times: Per-world time limits (s) overriding ``max_sim_time_s``, keyed by the
            world spec as given or its canonical label.
        seed_start: The first seed (a held-out range, e.g. for validation layouts).
        validate: Build each explorer and world once to check it (which also reads each
            explorer's ``relative_cost`` into its runs' specs; 1.0 without).
        env: Env config overrides for every run (``{"sonar": {"noise_std": 0.0}}``),
            checked by the env config's loader.
        workers: Where the checks run (all at once; the sweep's runs then find what they
            imported); None: in this process.

    Raises:
        BenchSpecError: For any bad input, before anything runs.
    """
    if not explorers:
        raise BenchSpecError("no explorers given (--explorers)")
    if not worlds:
        raise BenchSpecError("no worlds given (--worlds)")
    if not (isinstance(seeds, int) and seeds >= 1):
        raise BenchSpecError(f"--seeds {seeds!r} must be an integer >= 1")
    if not (isinstance(seed_start, int) and seed_start >= 0):
        raise BenchSpecError(f"--seed-start {seed_start!r} must be an integer >= 0")
    max_sim_time_s = _check_seconds(max_sim_time_s, "--max-sim-time")
    if not (math.isfinite(coverage_target) and 0 < coverage_target <= 1):
        raise BenchSpecError(f"--coverage-target {coverage_target!r} must be in (0, 1]")
    explorer_specs: list[ExplorerSpec] = _unique(
        [e if isinstance(e, ExplorerSpec) else parse_explorer(e) for e in explorers]
    )
    parsed = [(w, parse_world(w)) for w in worlds]
    world_specs: list[WorldSpec] = _unique([spec for _, spec in parsed])
    times: dict[str, float] = {}
    for key, value in (world_times or {}).items():
        matches = {spec.label for given, spec in parsed if key in (given.strip(), spec.label)}
        if not matches:
            raise BenchSpecError(
                f"--world-time {key}={value}: {key!r} is none of the sweep's worlds "
                f"({', '.join(s.label for s in world_specs)})"
            )
        for label in matches:
            times[label] = _check_seconds(value, f"--world-time {key}=")
    env_overrides = check_env_overrides(env or {})
    seed_range = range(seed_start, seed_start + seeds)
    costs: dict[str, float] = {}  # explorer label -> its relative cost, read by its check
    if validate:
        checks = [
            _InputCheck(explorer, None, seed_range, env_overrides) for explorer in explorer_specs
        ]
        checks += [_InputCheck(None, world, seed_range, env_overrides) for world in world_specs]
        checked = (workers or Workers()).run_all(_check_input, checks)  # the first failure
        for explorer, cost in zip(explorer_specs, checked, strict=False):  # explorers first
            assert cost is not None
            costs[explorer.label] = cost
    return [
        RunSpec(
            explorer,
            world,
            seed,
            times.get(world.label, max_sim_time_s),
            float(coverage_target),
            env_overrides,
            costs.get(explorer.label, 1.0),
        )
        for explorer in explorer_specs
        for world in world_specs
        for seed in seed_range
    ]


@dataclass(frozen=True)
class _InputCheck:
    """One explorer or one world to check before a sweep runs (picklable, for workers)."""

    explorer: ExplorerSpec | None
    world: WorldSpec | None
    seeds: range
    env: Mapping[str, Any]


def _check_input(check: _InputCheck) -> float | None:
    """Check one explorer (returning its relative cost) or one world (None)."""
    if check.explorer is not None:
        return validate_explorer(check.explorer, check.env)
    assert check.world is not None
    validate_world(check.world, check.seeds, check.env)
    return None


def _unique(specs: list[Any]) -> list[Any]:
    seen: dict[str, Any] = {}
    for spec in specs:
        seen.setdefault(spec.label, spec)
    return list(seen.values())


# ------------------------------------------------------------------------------ run files


def check_groups(
    groups: Mapping[str, Sequence[str]], explorers: Sequence[str]
) -> dict[str, list[str]]:
    """``groups`` as plain lists, checked against the sweep's explorer labels.

    Raises:
        BenchSpecError: For an empty or repeated name, a name that is an explorer's label, a
            group with no explorers or one listed twice, or a label that is none of the
            sweep's explorers (naming the valid ones).
    """
    out: dict[str, list[str]] = {}
    for name, members in groups.items():
        where = f"--group {name!r}"
        if not isinstance(name, str) or not name.strip():
            raise BenchSpecError(f"--group needs a name: NAME=LABEL,LABEL (got {name!r})")
        if name in explorers:
            raise BenchSpecError(f"{where}: the name is an explorer's label; choose another")
        if isinstance(members, str) or not all(isinstance(m, str) for m in members):
            raise BenchSpecError(f"{where} must list explorer labels, got {members!r}")
        labels = list(members)
        if not labels:
            raise BenchSpecError(f"{where} lists no explorers")
        if len(set(labels)) != len(labels):
            raise BenchSpecError(f"{where} lists an explorer twice: {labels}")
        unknown = [m for m in labels if m not in explorers]
        if unknown:
            raise BenchSpecError(
                f"{where}: {unknown[0]!r} is none of the sweep's explorers ({', '.join(explorers)})"
            )
        out[name] = labels
    return out


def _run_paths(out: Path, spec: RunSpec) -> tuple[Path, Path]:
    runs = out / "runs"
    return runs / f"{spec.key}.json", runs / f"{spec.key}.npz"


#: What reading a damaged ``.npz`` raises (a truncated zip, a cut member, bad contents).
_NPZ_ERRORS = (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile)


def _read_npz(path: Path) -> dict[str, np.ndarray]:
    """All arrays of a run's ``.npz``, read in full (so a damaged member raises here)."""
    with np.load(path, allow_pickle=False) as data:
        return {key: data[key] for key in data.files}


def _load_finished(out: Path, spec: RunSpec) -> dict[str, Any] | None:
    """The stored record of ``spec`` if there is one for exactly this run, else None.

    A run whose ``.npz`` is missing or cannot be read (e.g. cut short by a full disk or a
    kill) is not finished: a warning names the file, and the run goes again.
    """
    path, npz_path = _run_paths(out, spec)
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict):
        return None
    identity = spec.identity()
    if any(record.get(key) != value for key, value in identity.items()):
        return None
    try:
        _read_npz(npz_path)
    except _NPZ_ERRORS as exc:
        warnings.warn(
            f"occgrid-bench: {npz_path} cannot be read ({type(exc).__name__}: {exc}); "
            f"running {spec.key} again",
            RuntimeWarning,
            stacklevel=2,
        )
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
            arrays.append(_read_npz(npz_path))
        except _NPZ_ERRORS:
            arrays.append(None)
    return records, arrays


# -------------------------------------------------------------------------------- backends


#: Seconds between a worker's checks that its driver is still alive.
PARENT_CHECK_S = 0.5


def _exit_with_parent(parent: int) -> None:
    """Leave at once when the driver is gone (then this process was re-parented).

    A driver killed by SIGKILL cannot tell its pool to stop, and the pool's workers would
    wait on its queue forever; polling the parent id is the portable way to notice.
    """
    while True:
        if os.getppid() != parent:
            os._exit(1)
        time.sleep(PARENT_CHECK_S)


def _worker_init(parent: int) -> None:
    """One thread per worker process (parallel torch or BLAS threads thrash on few cores),
    and a watchdog that ends the worker with its driver."""
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = "1"
    threading.Thread(target=_exit_with_parent, args=(parent,), daemon=True).start()


def _run_in_worker(task: Callable[[SpecT], ResultT], spec: SpecT) -> ResultT:
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)
    return task(spec)


class Workers:
    """Where a sweep's tasks run: this process (``jobs == 1``), worker processes, or Ray.

    One set of workers serves several batches of tasks (a sweep's checks, its runs, its
    figures), so what a worker imported for one batch (torch, for a PPO explorer) is there
    for the next. Use it as a context manager; the workers start with the first batch.

    Args:
        backend: ``"local"`` (worker processes, one thread each) or ``"ray"``.
        jobs: Worker processes (local) or CPUs of a new local Ray instance.
        ray_address: Address of a running Ray cluster (``"auto"``), else a local instance.

    Raises:
        BenchSpecError: For an unknown backend, a bad ``jobs`` or Ray missing.
    """

    def __init__(self, backend: str = "local", jobs: int = 1, ray_address: str | None = None):
        check_backend(backend, jobs)
        self.backend = backend
        self.jobs = jobs
        self.ray_address = ray_address
        self._pool: cf.ProcessPoolExecutor | None = None
        self._ray_started = False

    @property
    def parallel(self) -> bool:
        """Whether tasks leave this process."""
        return self.backend == "ray" or self.jobs > 1

    def __enter__(self) -> Workers:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop the workers; runs in flight are not waited for (what is saved is saved)."""
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
        if self._ray_started:
            import ray

            ray.shutdown()
            self._ray_started = False

    def results(
        self, task: Callable[[SpecT], ResultT], specs: Sequence[SpecT]
    ) -> Iterator[tuple[SpecT, ResultT | BaseException]]:
        """Run ``task`` on every spec; yields each spec with its result or error, as they end.

        ``task`` and the specs must pickle (a module-level function and plain data) unless
        the tasks run in this process.
        """
        if not self.parallel:
            for spec in specs:
                try:
                    yield spec, task(spec)
                except Exception as exc:  # reported per task; the others go on
                    yield spec, exc
        elif self.backend == "ray":
            yield from self._ray_results(task, specs)
        else:
            yield from self._local_results(task, specs)

    def _local_results(
        self, task: Callable[[SpecT], ResultT], specs: Sequence[SpecT]
    ) -> Iterator[tuple[SpecT, ResultT | BaseException]]:
        if self._pool is None:
            context = multiprocessing.get_context("spawn")
            self._pool = cf.ProcessPoolExecutor(
                self.jobs, mp_context=context, initializer=_worker_init, initargs=(os.getpid(),)
            )
        futures = {self._pool.submit(_run_in_worker, task, spec): spec for spec in specs}
        try:
            for future in cf.as_completed(futures):
                error = future.exception()
                yield futures[future], error if error is not None else future.result()
        finally:
            for future in futures:  # an interrupt, or a caller that stopped reading
                future.cancel()

    def _ray_results(
        self, task: Callable[[SpecT], ResultT], specs: Sequence[SpecT]
    ) -> Iterator[tuple[SpecT, ResultT | BaseException]]:
        import ray

        if not ray.is_initialized():
            if self.ray_address:
                ray.init(address=self.ray_address, include_dashboard=False, log_to_driver=False)
            else:
                ray.init(num_cpus=self.jobs, include_dashboard=False, log_to_driver=False)
            self._ray_started = True
        remote: Any = ray.remote(num_cpus=1)(_run_in_worker)
        pending = {remote.remote(task, spec): spec for spec in specs}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                spec = pending.pop(ref)
                try:
                    yield spec, ray.get(ref)
                except Exception as exc:  # a failed task: report it, keep the others
                    yield spec, exc

    def run_all(self, task: Callable[[SpecT], ResultT], specs: Sequence[SpecT]) -> list[ResultT]:
        """Every spec's result in the order of ``specs``, or the first failure in that order:
        raised once all have ended on workers, at once in this process."""
        if not self.parallel:  # stop at the first failure
            return [task(spec) for spec in specs]
        outcomes: dict[int, Any] = {}
        for (k, _), outcome in self.results(partial(_indexed, task), list(enumerate(specs))):
            outcomes[k] = outcome
        ordered = [outcomes[k] for k in range(len(specs))]
        for outcome in ordered:
            if isinstance(outcome, BaseException):
                raise outcome
        return ordered  # type: ignore[return-value]


def _indexed(task: Callable[[SpecT], ResultT], item: tuple[int, SpecT]) -> ResultT:
    return task(item[1])


def execute(
    task: Callable[[SpecT], ResultT],
    specs: Sequence[SpecT],
    backend: str = "local",
    jobs: int = 1,
    ray_address: str | None = None,
) -> Iterator[tuple[SpecT, ResultT | BaseException]]:
    """Run ``task`` on every spec on a backend; yields each spec with its result or error.

    One batch on fresh :class:`Workers`, closed at the end; training seeds
    (:mod:`agents.training.seeds`) run through this. ``task`` and the specs must pickle (a
    module-level function and plain data) for ``jobs > 1`` and for Ray. Results arrive as
    they finish.

    Raises:
        BenchSpecError: For an unknown backend, a bad ``jobs`` or Ray missing.
    """
    workers = Workers(backend, jobs, ray_address)  # checks the backend now, not when read

    def batch() -> Iterator[tuple[SpecT, ResultT | BaseException]]:
        with workers:
            yield from workers.results(task, specs)

    return batch()


def check_backend(backend: str, jobs: int) -> None:
    """Raise :class:`BenchSpecError` unless ``backend`` and ``jobs`` can run (Ray installed)."""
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
    explorers: Sequence[str | ExplorerSpec] | None = None,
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
    world_times: Mapping[str, float] | None = None,
    seed_start: int = 0,
    command: str | None = None,
    env: Mapping[str, Any] | None = None,
    groups: Mapping[str, Sequence[str]] | None = None,
) -> SweepResult:
    """Run (or resume) a sweep and write its outputs into ``out``.

    Args:
        explorers: Explorer specs; None for :func:`default_explorers`.
        worlds: World specs; None for :data:`DEFAULT_WORLDS`.
        seeds: Runs per explorer and world (seeds ``seed_start ..``).
        max_sim_time_s: Simulated seconds per run at most (see ``world_times``).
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
        world_times: Per-world time limits (s), keyed by world spec or label.
        seed_start: The first seed.
        command: The command line recorded in the provenance (default: the equivalent
            ``occgrid-bench run`` command).
        env: Env config overrides for every run (``--env``), e.g. ``{"sonar": {"noise_std":
            0.0}}``; an unknown key or a bad value fails before anything runs.
        groups: Explorers whose runs ``summary.md`` also aggregates as one (``--group``):
            group name -> explorer labels, e.g. the policies of one recipe's training seeds
            (:func:`check_groups`).

    Raises:
        BenchSpecError: For any bad input, before anything runs.
    """
    started = time.perf_counter()
    with Workers(backend, jobs, ray_address) as workers:
        specs = plan_sweep(
            default_explorers() if explorers is None else explorers,
            list(DEFAULT_WORLDS) if worlds is None else worlds,
            seeds,
            max_sim_time_s,
            coverage_target,
            world_times=world_times,
            seed_start=seed_start,
            env=env,
            workers=workers,
        )
        env_overrides = dict(specs[0].env)  # checked by plan_sweep; every run has them
        explorer_labels = list(dict.fromkeys(s.explorer.label for s in specs))
        pools = check_groups(groups or {}, explorer_labels)
        out_dir = Path(out)
        (out_dir / "runs").mkdir(parents=True, exist_ok=True)
        world_labels = list(dict.fromkeys(s.world.label for s in specs))
        times = {s.world.label: s.max_sim_time_s for s in specs}
        if command is None:
            command = _equivalent_command(
                explorer_labels,
                world_labels,
                seeds,
                seed_start,
                max_sim_time_s,
                times,
                coverage_target,
                env_overrides,
            )
        origin = provenance(command)
        sweep = {
            "explorers": explorer_labels,
            "worlds": world_labels,
            "seeds": seeds,
            "seed_start": seed_start,
            "max_sim_time_s": float(max_sim_time_s),
            "max_sim_time_s_per_world": times,
            "coverage_target": float(coverage_target),
            "env": dict(env_overrides),
            "groups": pools,
            "provenance": origin,
        }
        (out_dir / "sweep.json").write_text(json.dumps(sweep, indent=1) + "\n", encoding="utf-8")
        result = SweepResult(out_dir, [])
        todo: list[RunSpec] = []
        for spec in specs:
            if not rerun and _load_finished(out_dir, spec) is not None:
                result.skipped.append(spec.key)
            else:
                todo.append(spec)

        # Costliest first (stable otherwise), so the workers end about together; the
        # outputs do not depend on the order (each run is seeded by its spec alone).
        todo.sort(key=lambda spec: -spec.expected_cost)
        bar = _progress(len(specs), len(result.skipped), progress)
        try:
            if todo:
                for spec, outcome in workers.results(run_one, todo):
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
        result.files = write_report(
            out_dir,
            records,
            arrays,
            plots=plots,
            title=title,
            provenance=origin,
            draw=workers.run_all,
            groups=pools,
        )
        result.wall_s = time.perf_counter() - started
        return result


def _equivalent_command(
    explorers: Sequence[str],
    worlds: Sequence[str],
    seeds: int,
    seed_start: int,
    max_sim_time_s: float,
    times: Mapping[str, float],
    coverage_target: float,
    env: Mapping[str, Any] | None = None,
) -> str:
    """The ``occgrid-bench run`` command of a sweep started from Python."""
    import shlex

    parts = [
        "occgrid-bench run",
        "--explorers " + shlex.quote(",".join(explorers)),
        "--worlds " + shlex.quote(",".join(worlds)),
        f"--seeds {seeds}",
        f"--max-sim-time {max_sim_time_s:g}",
    ]
    if seed_start:
        parts.append(f"--seed-start {seed_start}")
    parts += [
        "--world-time " + shlex.quote(f"{w}={s:g}")
        for w, s in times.items()
        if s != float(max_sim_time_s)
    ]
    if coverage_target != DEFAULT_COVERAGE_TARGET:
        parts.append(f"--coverage-target {coverage_target:g}")
    parts += ["--env " + shlex.quote(item) for item in _assignments(env or {})]
    return " ".join(parts)


def _assignments(env: Mapping[str, Any], prefix: str = "") -> list[str]:
    """Nested overrides back to ``KEY=VALUE`` arguments (values as JSON, which YAML reads)."""
    items: list[str] = []
    for key, value in env.items():
        if isinstance(value, Mapping) and value:
            items += _assignments(value, f"{prefix}{key}.")
        else:
            items.append(f"{prefix}{key}={json.dumps(value)}")
    return items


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

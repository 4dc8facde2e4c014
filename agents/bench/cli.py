"""``occgrid-bench``: explorers x worlds x seeds, with tables and figures.

Usage::

    occgrid-bench --out out/bench                   # = occgrid-bench run: the default sweep
    occgrid-bench run --explorers value_iteration,frontier,random,wall_follower,ppo \\
                  --worlds open,maze,office,gen:maze:1,gen:rooms:2,random:3 \\
                  --seeds 5 --max-sim-time 1800 --world-time maze=1320 --jobs 2
    occgrid-bench run --spec bench.yaml              # explorers, worlds, budgets from YAML
    occgrid-bench paper                              # the paper's table (agents.bench.paper)
    occgrid-bench run --compare baseline/results.json --tolerance 0.02   # exit 1 if worse

Explorer specs are ``NAME[:PATH][@KEY=VALUE]...`` (``NAME`` registered, an entry point or
``module:Class``) and world specs are built-in names, ROS map YAML paths or procedural
``gen:KIND[:LAYOUT_SEED][:size=M][:corridor=M][:clutter=X]`` (and ``random[:SEED]``);
:mod:`agents.bench.runs` documents both. A spec file (``--spec``, :func:`load_spec_file`)
names the same in YAML, where list-valued options stay lists. :mod:`agents.bench.sweep`
documents resuming and the backends; :mod:`agents.bench.compare` the regression check.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from agents.base import EXPLORERS
from agents.bench import paper
from agents.bench.compare import DEFAULT_TOLERANCE, compare_results
from agents.bench.provenance import command_line
from agents.bench.runs import BenchSpecError, ExplorerSpec, explorer_from_mapping
from agents.bench.sweep import (
    BACKENDS,
    DEFAULT_COVERAGE_TARGET,
    DEFAULT_JOBS,
    DEFAULT_MAX_SIM_TIME_S,
    DEFAULT_OUT,
    DEFAULT_SEEDS,
    DEFAULT_WORLDS,
    SweepResult,
    run_sweep,
    split_specs,
)
from occgrid_env.config import ConfigError, merge_mappings, parse_assignments
from occgrid_env.yaml_text import parse_yaml

__all__ = ["SPEC_KEYS", "build_parser", "load_spec_file", "main"]

COMMANDS = ("run", "paper")

#: Keys of a ``--spec`` YAML file (each optional; the command line wins over the file).
SPEC_KEYS = (
    "explorers",
    "worlds",
    "world_times",
    "seeds",
    "seed_start",
    "max_sim_time_s",
    "coverage_target",
    "env",
    "groups",
)


def load_spec_file(path: str | Path) -> dict[str, Any]:
    """Read a sweep spec file, strictly.

    Example::

        explorers:
          - value_iteration@preset=paper          # a spec string, as on the command line
          - name: ppo                              # or a mapping: list-valued options stay lists
            path: runs/zoo/ppo/best_model.zip
            label: ppo-zoo
            options: {wheel_actions: [[1, 1], [0.5, -0.5], [-0.5, 0.5]], deterministic: true}
        worlds: [maze, office, "gen:mixed:size=1.5"]
        world_times: {maze: 1320, office: 1200}  # simulated seconds per world
        seeds: 3
        max_sim_time_s: 600
        env: {sonar: {noise_std: 0.0}}            # env config overrides for every run
        groups: {recipe: [ppo-s0, ppo-s1]}        # explorer labels aggregated as one too

    Returns:
        The values, with ``explorers`` parsed into explorer specs.

    Raises:
        BenchSpecError: For a missing or malformed file, an unknown key or a bad value,
            naming the file and the key.
    """
    where = f"spec file {str(path)!r}"
    try:
        data = parse_yaml(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise BenchSpecError(f"{where} cannot be read: {exc}") from exc
    except yaml.YAMLError as exc:
        raise BenchSpecError(f"{where} is not valid YAML: {exc}") from exc
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise BenchSpecError(f"{where} must hold a mapping at the top level")
    unknown = sorted(set(data) - set(SPEC_KEYS))
    if unknown:
        raise BenchSpecError(
            f"{where}: unknown key {unknown[0]!r}; valid keys: {', '.join(SPEC_KEYS)}"
        )
    values = dict(data)
    for key in ("explorers", "worlds"):
        if key in values and not (
            isinstance(values[key], list) and values[key] and not isinstance(values[key], str)
        ):
            raise BenchSpecError(f"{where}: {key!r} must be a non-empty list")
    if "explorers" in values:
        values["explorers"] = [
            explorer_from_mapping(entry, f"{where}, explorers[{i}]")
            for i, entry in enumerate(values["explorers"])
        ]
    if "worlds" in values and not all(isinstance(w, str) for w in values["worlds"]):
        raise BenchSpecError(f"{where}: 'worlds' must list world spec strings")
    if "env" in values and not isinstance(values["env"], dict):
        raise BenchSpecError(f"{where}: 'env' must map env config sections to their keys")
    groups = values.get("groups", {})
    if not (
        isinstance(groups, dict)
        and all(isinstance(v, list) and all(isinstance(m, str) for m in v) for v in groups.values())
    ):
        raise BenchSpecError(f"{where}: 'groups' must map group names to lists of explorer labels")
    times = values.get("world_times", {})
    if not isinstance(times, dict):
        raise BenchSpecError(f"{where}: 'world_times' must map world specs to seconds")
    for key in ("seeds", "seed_start"):
        if key in values and (isinstance(values[key], bool) or not isinstance(values[key], int)):
            raise BenchSpecError(f"{where}: {key!r} must be an integer, got {values[key]!r}")
    for key in ("max_sim_time_s", "coverage_target"):
        value = values.get(key)
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
            raise BenchSpecError(f"{where}: {key!r} must be a number, got {value!r}")
    return values


def _world_times(items: Sequence[str] | None) -> dict[str, float]:
    times: dict[str, float] = {}
    for item in items or []:
        world, eq, seconds = item.rpartition("=")
        try:
            times[world.strip()] = float(seconds)
        except ValueError:
            world = ""
        if not eq or not world.strip():
            raise BenchSpecError(
                f"--world-time {item!r} must be WORLD=SECONDS (e.g. maze=1320)"
            ) from None
    return times


def _groups(items: Sequence[str] | None) -> dict[str, list[str]]:
    groups: dict[str, list[str]] = {}
    for item in items or []:
        name, eq, labels = item.partition("=")
        members = [m.strip() for m in labels.split(",") if m.strip()]
        if not eq or not name.strip() or not members:
            raise BenchSpecError(
                f"--group {item!r} must be NAME=LABEL,LABEL,... (explorer labels of the sweep)"
            )
        if name.strip() in groups:
            raise BenchSpecError(f"--group {name.strip()!r} is given twice")
        groups[name.strip()] = members
    return groups


def _options(parser: argparse.ArgumentParser, defaults: dict[str, Any]) -> None:
    """The options both subcommands take; ``defaults`` are the subcommand's own."""
    parser.add_argument(
        "--explorers",
        action="append",
        help=f"comma-separated explorer specs, repeatable (default: {defaults['explorers_help']})",
    )
    parser.add_argument(
        "--worlds",
        action="append",
        help=f"comma-separated world specs, repeatable (default: {','.join(defaults['worlds'])})",
    )
    parser.add_argument(
        "--spec",
        metavar="YAML",
        help="a spec file with explorers, worlds, world_times, seeds, ... (see "
        "agents.bench.cli.load_spec_file); the command line wins over it",
    )
    parser.add_argument(
        "--seeds", type=int, help=f"runs per explorer and world (default {defaults['seeds']})"
    )
    parser.add_argument(
        "--seed-start", type=int, help="first seed (default 0; e.g. a held-out range)"
    )
    parser.add_argument(
        "--max-sim-time",
        type=float,
        metavar="SECONDS",
        help=f"simulated seconds per run at most (default {defaults['max_sim_time_s']:g})",
    )
    parser.add_argument(
        "--world-time",
        action="append",
        metavar="WORLD=SECONDS",
        help="a world's own time limit, repeatable (e.g. maze=1320)",
    )
    parser.add_argument(
        "--coverage-target",
        type=float,
        help=f"a run ends at this coverage (default {DEFAULT_COVERAGE_TARGET})",
    )
    parser.add_argument(
        "--group",
        action="append",
        metavar="NAME=LABEL,LABEL",
        help="also aggregate these explorers' runs as one in summary.md, repeatable (e.g. "
        "the policies of one recipe's training seeds; labels as the explorers are written)",
    )
    parser.add_argument(
        "--env",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override an env config key for every run, repeatable (e.g. --env "
        "sonar.noise_std=0 --env robot.radius=0.03); checked like a config file",
    )
    parser.add_argument(
        "--out", default=defaults["out"], help=f"output folder (default {defaults['out']})"
    )
    parser.add_argument(
        "--jobs",
        type=int,
        default=defaults["jobs"],
        help=f"parallel runs (default {defaults['jobs']})",
    )
    parser.add_argument("--backend", choices=BACKENDS, default="local", help="where runs execute")
    parser.add_argument(
        "--ray-address", default=None, help="Ray cluster address (e.g. auto); default: local"
    )
    parser.add_argument("--rerun", action="store_true", help="ignore finished run files")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNGs")
    parser.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    parser.add_argument(
        "--compare",
        metavar="BASELINE",
        help="a baseline results.json (or its folder): exit 1 if a mean over seeds got worse "
        "by more than --tolerance",
    )
    parser.add_argument(
        "--tolerance",
        type=float,
        default=DEFAULT_TOLERANCE,
        help=f"allowed worsening for --compare, absolute on coverage and AUC, relative on "
        f"times (default {DEFAULT_TOLERANCE})",
    )


_EPILOG = (
    "explorer specs: NAME[:PATH][@KEY=VALUE]... with NAME one of "
    f"{', '.join(sorted(EXPLORERS))}, an entry point or module:Class (e.g. ppo:model.zip, "
    "value_iteration@preset=paper, ppo@deterministic=false)\n"
    "world specs: a built-in name (open, maze, office, tiny), a ROS map .yaml path, or\n"
    "  gen:KIND[:LAYOUT_SEED][:size=M][:corridor=M][:clutter=X], KIND maze|rooms|mixed\n"
    "  (no layout seed: a new layout per run seed); random[:SEED] = gen:mixed[:SEED]"
)


def build_parser() -> argparse.ArgumentParser:
    """The ``occgrid-bench`` argument parser (subcommands ``run`` and ``paper``)."""
    parser = argparse.ArgumentParser(
        prog="occgrid-bench",
        description="Benchmark explorers x worlds x seeds; all times in simulated seconds. "
        "Without a subcommand, 'run' is meant (occgrid-bench --out X = occgrid-bench run "
        "--out X); --paper is short for the 'paper' subcommand.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=_EPILOG,
    )
    commands = parser.add_subparsers(dest="command", metavar="{run,paper}")
    run = commands.add_parser(
        "run",
        help="a sweep: explorers x worlds x seeds",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=_EPILOG,
    )
    _options(
        run,
        {
            "explorers_help": "the classic explorers available, plus ppo when its shipped "
            "policy exists",
            "worlds": DEFAULT_WORLDS,
            "seeds": DEFAULT_SEEDS,
            "max_sim_time_s": DEFAULT_MAX_SIM_TIME_S,
            "out": DEFAULT_OUT,
            "jobs": DEFAULT_JOBS,
        },
    )
    paper_parser = commands.add_parser(
        "paper",
        help="the paper's setting, and its table (paper_table.md)",
        description=(paper.__doc__ or "").split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=_EPILOG,
    )
    _options(
        paper_parser,
        {
            "explorers_help": ",".join(paper.PAPER_EXPLORERS),
            "worlds": paper.PAPER_WORLDS,
            "seeds": paper.DEFAULT_SEEDS,
            "max_sim_time_s": paper.DEFAULT_MAX_SIM_TIME_S,
            "out": paper.DEFAULT_OUT,
            "jobs": DEFAULT_JOBS,
        },
    )
    return parser


def _normalise_argv(argv: Sequence[str]) -> list[str]:
    """``run`` when no subcommand is named; ``--paper`` anywhere means ``paper``."""
    args = list(argv)
    if "--paper" in args:
        args = ["paper", *[a for a in args if a != "--paper"]]
    if not args or args[0] not in (*COMMANDS, "-h", "--help"):
        args = ["run", *args]
    return args


def _sweep(args: argparse.Namespace, command: str) -> SweepResult:
    spec: dict[str, Any] = load_spec_file(args.spec) if args.spec else {}
    is_paper = args.command == "paper"
    explorers: list[str | ExplorerSpec] | None
    if args.explorers:
        explorers = list(split_specs(args.explorers))
    elif "explorers" in spec:
        explorers = spec["explorers"]
    else:
        explorers = list(paper.PAPER_EXPLORERS) if is_paper else None
    if args.worlds:
        worlds: list[str] | None = split_specs(args.worlds)
    else:
        worlds = spec.get("worlds", list(paper.PAPER_WORLDS) if is_paper else None)
    times = {str(k): v for k, v in spec.get("world_times", {}).items()}
    times.update(_world_times(args.world_time))
    groups = {str(k): v for k, v in spec.get("groups", {}).items()}
    groups.update(_groups(args.group))
    try:
        env = merge_mappings(
            spec.get("env", {}), parse_assignments(args.env, "--env", "sonar.noise_std=0")
        )
    except ConfigError as exc:
        raise BenchSpecError(str(exc)) from exc

    def pick(name: str, key: str, default: Any) -> Any:
        value = getattr(args, name)
        return value if value is not None else spec.get(key, default)

    return run_sweep(
        explorers,
        worlds,
        seeds=pick("seeds", "seeds", paper.DEFAULT_SEEDS if is_paper else DEFAULT_SEEDS),
        max_sim_time_s=pick(
            "max_sim_time",
            "max_sim_time_s",
            paper.DEFAULT_MAX_SIM_TIME_S if is_paper else DEFAULT_MAX_SIM_TIME_S,
        ),
        out=args.out,
        jobs=args.jobs,
        backend=args.backend,
        coverage_target=pick("coverage_target", "coverage_target", DEFAULT_COVERAGE_TARGET),
        ray_address=args.ray_address,
        rerun=args.rerun,
        plots=not args.no_plots,
        progress=not args.quiet,
        title="The paper's setting" if is_paper else "Benchmark",
        world_times=times,
        seed_start=pick("seed_start", "seed_start", 0),
        command=command,
        env=env,
        groups=groups,
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``occgrid-bench``; returns the exit status.

    Exit status: 0 when every run finished (and ``--compare`` found no regression), 1 when a
    run failed or ``--compare`` found a regression, 2 for bad input (nothing ran).
    """
    raw = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(_normalise_argv(raw))
    command = command_line(raw)
    try:
        result = _sweep(args, command)
    except BenchSpecError as exc:
        print(f"occgrid-bench: error: {exc}", file=sys.stderr)
        return 2
    if args.command == "paper":
        explorers = list(dict.fromkeys(r["explorer"] for r in result.records))
        text = (
            f"# The paper's table, reproduced\n\n`{command}`: {len(result.records)} runs.\n\n"
            + paper.paper_tables(result.records, explorers)
        )
        (result.out / "paper_table.md").write_text(text, encoding="utf-8")
        print(text)
    elif not args.quiet:
        print((result.out / "summary.md").read_text(encoding="utf-8"))
    if not args.quiet:
        print(
            f"{len(result.ran)} runs done, {len(result.skipped)} already finished, "
            f"{len(result.failed)} failed; {result.wall_s:.0f} s wall clock; outputs in "
            f"{result.out}/"
        )
    for key, message in result.failed:
        print(f"failed: {key}: {message}", file=sys.stderr)
    status = 1 if result.failed else 0
    if args.compare:
        try:
            report = compare_results(args.compare, result.records, args.tolerance)
        except BenchSpecError as exc:
            print(f"occgrid-bench: error: --compare: {exc}", file=sys.stderr)
            return 2
        (result.out / "compare.md").write_text(report.markdown(), encoding="utf-8")
        print(report.markdown())
        if report.regressions:
            status = 1
    return status


if __name__ == "__main__":
    sys.exit(main())

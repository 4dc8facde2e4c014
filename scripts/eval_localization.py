"""Own-map accuracy and pose error of the value-iteration explorer's scan-matched map.

Runs the value-iteration explorer (default preset, planning on its own map) for a fixed
simulated time on each world and seed, with the env's default odometry, and prints for the
env's grid (drawn at raw odometry) and for the explorer's own map the scores of
:func:`occgrid_env.metrics.map_accuracy` (``env.map_accuracy``): occupied precision,
occupied recall over the true boundary the sonar covered from the true pose, their F1 (2 cm
tolerance) and the 95th percentile wall distance; and the position error of raw odometry
and of the matched pose (at the end and the largest along the run), and the matched
heading's error over the run (its mean, and its mean size: near each other where the error
is a bias held all along).

``--mapper correlative`` (the default here) gives the explorer
:class:`agents.scan_matching.CorrelativeMapper` as its own mapper, ``--mapper
scan_matching`` the older :class:`agents.localization.ScanMatchingMapper`, ``--mapper graph``
:class:`agents.slam.LoopClosingMapper` (experimental); the explorer plans on that map.

``--matcher KEY=VALUE`` (repeatable; dotted keys, the value read as YAML) sets a field of
the correlative matcher's :class:`agents.scan_matching.CorrelativeConfig` (the ``graph``
mapper's front end too), e.g. ``--matcher wall_heading.enabled=false`` leaves out the
heading from rectilinear walls (:mod:`agents.wall_heading`); ``--filter KEY=VALUE`` is
``--matcher filter.KEY=VALUE``, e.g. ``--filter start_factors=[0.915,0.99457,0.0057]
--filter scale_sigma=0.002 --filter curve_sigma=0.002`` starts the odometry calibration at
the default odometry's true factors and holds it there (a probe of what a perfect
calibration would give, not something the
explorers know). ``--env SECTION.KEY=VALUE`` overrides the env's config for every run (e.g.
``--env odometry.travel_noise_std=0``: the odometry's systematic errors only, a probe).
``--calibration none`` starts the own mapper's filter from factors of 1 instead of the
robot's bench calibration (:mod:`agents.calibration`, the explorers' default); the
``--filter`` keys ``start_factors``, ``scale_sigma`` and ``curve_sigma`` need it.
``--true-heading`` is a probe of what the heading costs: after every step the correlative
matcher's heading (``--mapper correlative`` or ``graph``) is set to the true heading (as a
perfect compass would; no explorer has one), so the position error left is that of the
distance and of the matching. ``--held-heading`` is the probe of what the heading's drift
*after the first walls* costs: from the first scan whose pieces of wall set the walls'
direction (:class:`agents.wall_heading.WallHeading`, in any world), the matcher's heading
is set after every step to the true heading plus the error its own heading had at that
scan, so that error is kept all along and no other; ``--held-heading SECONDS`` keeps it
for that long after the first walls only, then lets the matcher's heading run free.
``--explorer KEY=VALUE`` (repeatable, the value read as YAML) sets a field of the
value-iteration explorer's :class:`agents.value_iteration.ValueIterationConfig` over its
default preset, e.g. ``--explorer coastal_cost=0.2``.
``--jobs N`` runs N episodes side by side (one process each); the runs and
their figures do not depend on it. The last line sums up: the mean and least own-map F1,
how many runs reach F1 >= 0.85, the mean and largest own position errors and the heading
error's mean size.

Usage:
    python scripts/eval_localization.py --worlds maze,office,gen:maze:11:size=1.5 \\
        --seeds 0 --seconds 300 --mapper correlative [--matcher KEY=VALUE ...] [--jobs 2]
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from contextlib import nullcontext
from typing import Any

from agents import make_explorer
from agents.bench.runs import _make_env, parse_world
from agents.calibration import CALIBRATIONS
from agents.localization import MAPPER_KINDS
from agents.scan_matching import CorrelativeConfig
from agents.value_iteration import preset_config
from occgrid_env.config import ConfigError, build_dataclass, make_config, parse_assignments
from occgrid_env.metrics import MapAccuracy
from occgrid_env.robot import wrap_angle

#: Simulated seconds per env step (the robot's default control step, ``control_dt``).
_STEP_S = 0.1


def _scores(accuracy: MapAccuracy) -> str:
    """Occupied precision, recall, F1 and the wall p95 (cm) of one map."""
    values = (accuracy.occ_precision, accuracy.occ_recall, accuracy.occ_f1)
    text = " ".join("-" if v is None else f"{v:.2f}" for v in values)
    p95 = accuracy.wall_p95_m
    return text + (" -" if p95 is None else f" {100 * p95:.1f}")


def matcher_config(matcher: list[str], filters: list[str]) -> CorrelativeConfig | None:
    """``KEY=VALUE`` assignments (YAML values; ``--filter`` ones under ``filter.``) over the
    default :class:`CorrelativeConfig`, through the configs' strict loader
    (``occgrid_env.config.build_dataclass``).

    Raises:
        SystemExit: naming an unknown key or a bad value, and the valid keys.
    """
    if not matcher and not filters:
        return None
    try:
        changes = parse_assignments(
            [*matcher, *(f"filter.{item}" for item in filters)],
            "--matcher",
            "wall_heading.enabled=false",
        )
        return build_dataclass(CorrelativeConfig, changes, label="matcher config")
    except (ConfigError, ValueError) as exc:  # the configs' own checks raise ValueError
        raise SystemExit(f"--matcher/--filter: {exc}") from exc


def run(
    world: str,
    seed: int,
    seconds: float,
    mapper: str,
    matcher: CorrelativeConfig | None = None,
    env_overrides: dict[str, Any] | None = None,
    calibration: str = "bench",
    true_heading: bool = False,
    held_heading: float | None = None,
    explorer_settings: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """One episode; returns the figures (``env_overrides``: nested env config keys;
    ``calibration``: the explorer's ``odometry_calibration``, applied to ``matcher``'s
    filter too; ``true_heading``: the probe that sets the mapper's heading to the truth
    after every step; ``held_heading``: the probe that holds the heading's error at what it
    was when the first walls were seen, for that many simulated seconds from then;
    ``explorer_settings``: value-iteration settings over the default preset)."""
    steps = int(round(seconds / _STEP_S))
    env = _make_env(parse_world(world), seed, 1.0, steps, env_overrides or {})
    explorer: Any = make_explorer(
        "value_iteration",
        env,
        **{**(explorer_settings or {}), "odometry_calibration": calibration},
    )
    explorer.mapper_kind = mapper
    explorer.matcher_settings = matcher
    obs, info = env.reset(seed=seed)
    explorer.reset(seed=seed)
    u: Any = env.unwrapped
    err_odo, err_own, err_heading = [], [], []
    held: float | None = None  # the heading error the held-heading probe keeps
    held_from = 0  # the step it was taken at (steps counted by the errors recorded)
    start = time.process_time()
    done = False
    while not done:
        action = explorer.act(obs)
        # The mapper's pose is that of the scan it just took: compare it with the true
        # pose of the same step, before the env moves on.
        true = info["true_pose"]
        err_odo.append(math.hypot(*(info["estimated_pose"][:2] - true[:2])))
        err_own.append(math.hypot(*(explorer.mapper.pose[:2] - true[:2])))
        err_heading.append(wrap_angle(float(explorer.mapper.pose[2] - true[2])))
        if true_heading:  # the probe: the next step predicts from the true heading
            explorer.mapper.filter.state[2] = true[2]
        if held_heading is not None:
            if held is None and explorer.mapper.wall_heading.direction is not None:
                held, held_from = err_heading[-1], len(err_heading)
            if held is not None and (len(err_heading) - held_from) * _STEP_S <= held_heading:
                explorer.mapper.filter.state[2] = wrap_angle(float(true[2]) + held)
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    cpu = time.process_time() - start
    result = {
        "env": u.map_accuracy(),
        "own": u.map_accuracy(explorer.own_map),
        "odo_end": err_odo[-1],
        "odo_max": max(err_odo),
        "own_end": err_own[-1],
        "own_max": max(err_own),
        "heading_mean": statistics.fmean(err_heading),
        "heading_abs_mean": statistics.fmean(abs(e) for e in err_heading),
        "coverage": float(info["coverage"]),
        "cpu_s": cpu,
    }
    env.close()
    return result


def explorer_config(assignments: list[str]) -> dict[str, Any]:
    """``--explorer KEY=VALUE`` items as value-iteration settings, checked against
    :class:`agents.value_iteration.ValueIterationConfig` (its default preset's values for
    the rest).

    Raises:
        ConfigError: For an item that is not ``KEY=VALUE``, a dotted key, or a setting
            this script's own options set (``--calibration``, ``--mapper``).
        TypeError: For a key that is not a setting (the valid ones named).
        ValueError: For a value the settings refuse.
    """
    settings = parse_assignments(assignments, "--explorer", "coastal_cost=0.2")
    nested = sorted(key for key, value in settings.items() if isinstance(value, dict))
    if nested:
        raise ConfigError(f"--explorer takes plain setting names, got dotted {nested}")
    own = sorted(set(settings) & {"odometry_calibration", "mapper_kind"})
    if own:
        raise ConfigError(f"--explorer {own}: set them with --calibration and --mapper")
    try:
        preset_config("default", **settings)  # the explorer's own checks
    except (TypeError, ValueError) as exc:
        raise type(exc)(f"--explorer: {exc}") from exc
    return settings


def _run_job(
    job: tuple[
        str,
        int,
        float,
        str,
        CorrelativeConfig | None,
        dict[str, Any],
        str,
        bool,
        float | None,
        dict[str, Any],
    ],
) -> dict[str, Any]:
    return run(*job)


def main() -> None:
    """Parse arguments, run, print one line per run and a summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--worlds", default="maze,office,gen:maze:11:size=1.5,gen:rooms:12:size=1.5"
    )
    parser.add_argument("--seeds", default="0", help="comma-separated run seeds")
    parser.add_argument("--seconds", type=float, default=300.0, help="simulated time per run")
    parser.add_argument("--mapper", choices=MAPPER_KINDS, default="correlative")
    parser.add_argument(
        "--matcher",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a CorrelativeConfig field of the correlative mapper (repeatable, dotted keys)",
    )
    parser.add_argument(
        "--filter",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a FilterConfig field of the correlative matcher (repeatable)",
    )
    parser.add_argument(
        "--env",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="an env config key for every run (repeatable), e.g. odometry.travel_noise_std=0",
    )
    parser.add_argument(
        "--calibration",
        choices=CALIBRATIONS,
        default="bench",
        help="the explorer's odometry_calibration: the filter starts from the bench's "
        "factors (bench, the default) or from 1 (none)",
    )
    parser.add_argument(
        "--true-heading",
        action="store_true",
        help="a probe: set the correlative matcher's heading to the true heading after every "
        "step (no explorer knows it)",
    )
    parser.add_argument(
        "--held-heading",
        type=float,
        nargs="?",
        const=math.inf,
        default=None,
        metavar="SECONDS",
        help="a probe: from the first scan that shows walls, keep the correlative matcher's "
        "heading error at what it was then (the heading set to the true one plus it), for "
        "SECONDS (default: to the end)",
    )
    parser.add_argument(
        "--explorer",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a ValueIterationConfig field over the default preset (repeatable), e.g. "
        "coastal_cost=0.2",
    )
    parser.add_argument("--jobs", type=int, default=1, help="episodes run side by side")
    args = parser.parse_args()
    if args.jobs < 1:
        parser.error(f"--jobs must be >= 1, got {args.jobs}")
    calibrated = {"start_factors", "scale_sigma", "curve_sigma"}
    if args.calibration == "bench" and calibrated & {f.split("=")[0] for f in args.filter}:
        parser.error(
            "--filter start_factors, scale_sigma and curve_sigma are the bench "
            "calibration's: add --calibration none to set them"
        )
    matcher = matcher_config(args.matcher, args.filter)
    try:
        env_overrides = parse_assignments(args.env, "--env", "odometry.travel_noise_std=0")
        make_config(**env_overrides)  # checked before any run
    except (ConfigError, ValueError) as exc:
        parser.error(str(exc))
    try:
        explorer_settings = explorer_config(args.explorer)
    except (ConfigError, TypeError, ValueError) as exc:
        parser.error(str(exc))
    if args.held_heading is not None and not args.held_heading >= 0:
        parser.error(f"--held-heading takes seconds >= 0, got {args.held_heading}")
    if args.true_heading and args.held_heading is not None:
        parser.error("--true-heading and --held-heading are two probes: choose one")
    for probe, given in (
        ("--true-heading", args.true_heading),
        ("--held-heading", args.held_heading is not None),
    ):
        if given and args.mapper == "scan_matching":
            parser.error(
                f"{probe} sets the correlative matcher's heading: use --mapper correlative or graph"
            )
    if matcher is not None and args.mapper == "scan_matching":
        parser.error(
            "--matcher and --filter set the correlative matcher's: use --mapper correlative "
            "or graph (its front end)"
        )
    jobs = [
        (
            world,
            int(seed),
            args.seconds,
            args.mapper,
            matcher,
            env_overrides,
            args.calibration,
            args.true_heading,
            args.held_heading,
            explorer_settings,
        )
        for world in args.worlds.split(",")
        for seed in args.seeds.split(",")
    ]
    print(
        "world seed | env grid P R F1 p95cm | own map P R F1 p95cm | odometry error end/max cm"
        " | own pose error end/max cm | own heading error mean/mean abs deg | coverage | cpu s"
    )
    with ProcessPoolExecutor(args.jobs) if args.jobs > 1 else nullcontext() as pool:
        results = pool.map(_run_job, jobs) if pool is not None else map(_run_job, jobs)
        rows = []
        for (world, seed, *_), r in zip(jobs, results, strict=True):
            rows.append(r)
            print(
                f"{world} {seed} | {_scores(r['env'])} | {_scores(r['own'])} | "
                f"{100 * r['odo_end']:.1f}/{100 * r['odo_max']:.1f} | "
                f"{100 * r['own_end']:.1f}/{100 * r['own_max']:.1f} | "
                f"{math.degrees(r['heading_mean']):+.2f}/"
                f"{math.degrees(r['heading_abs_mean']):.2f} | "
                f"{r['coverage']:.2f} | {r['cpu_s']:.1f}",
                flush=True,
            )
    f1 = [r["own"].occ_f1 or 0.0 for r in rows]
    end = [100 * r["own_end"] for r in rows]
    most = [100 * r["own_max"] for r in rows]
    print(
        f"{len(rows)} runs | own map F1 mean {statistics.fmean(f1):.3f}, least {min(f1):.2f}, "
        f"{sum(v >= 0.85 for v in f1)} >= 0.85 | own position error at the end: mean "
        f"{statistics.fmean(end):.2f} cm, largest {max(end):.1f}, {sum(v < 2 for v in end)} "
        f"< 2 cm | largest along the run: mean {statistics.fmean(most):.2f} cm, largest "
        f"{max(most):.1f}, {sum(v < 2 for v in most)} < 2 cm | heading error mean size "
        f"{statistics.fmean(math.degrees(r['heading_abs_mean']) for r in rows):.2f} deg"
    )


if __name__ == "__main__":
    main()

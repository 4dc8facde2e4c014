"""One benchmark run: what to run (specs), running it, and the metrics of its episode.

The benchmark names its inputs with short strings so they fit on a command line:

**Explorer spec**: ``NAME[:PATH][@KEY=VALUE]...``. ``NAME`` is a name registered in
:data:`agents.base.EXPLORERS` (``value_iteration``, ``frontier``, ``random``,
``wall_follower``, ``ppo``), an entry point of the group ``occgrid.explorers``, or
``module:Class`` (see :mod:`agents.base`); ``:PATH`` is passed to the explorer as ``path=``
(``ppo:model.zip``); each ``@KEY=VALUE`` is a keyword argument of the explorer, the value read
as YAML (``value_iteration@preset=paper``, ``frontier@min_size=5``,
``ppo:zoo.zip@wheel_actions=[[1,1],[0.5,-0.5]]``, ``ppo@deterministic=false``). A YAML spec
file (:func:`explorer_from_mapping`) says the same with one key per option.

**World spec**, one of:

* a built-in world name: ``open``, ``maze``, ``office``, ``tiny``;
* a path to a ROS ``map_server`` YAML file (``maps/lab.yaml``); without a start pose in the
  map, each seed draws its own collision-free start;
* a procedural world ``gen:KIND[:LAYOUT_SEED][:size=M][:corridor=M][:clutter=X]`` with
  ``KIND`` one of ``maze``, ``rooms``, ``mixed`` (see :func:`occgrid_env.generate_world`).
  With a layout seed the layout is fixed (``gen:maze:3`` is the same maze for every run
  seed, only the noise and the explorer's randomness change); without one each run seed gets
  its own layout (``gen:rooms`` over 5 seeds is 5 different houses). ``random:SEED`` is short
  for ``gen:mixed:SEED`` and ``random`` for ``gen:mixed``.

All times are simulated seconds; the only wall-clock figure is ``decision_ms_mean``, the
mean time of the explorer's ``act`` per step.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

import occgrid_env  # noqa: F401  (registers the env ids)
from agents.base import explorer_class, make_explorer, split_explorer_name
from occgrid_env.config import ConfigError, make_config, merge_mappings
from occgrid_env.khepera import ROBOT_RADIUS
from occgrid_env.metrics import MAP_ACCURACY_KEYS, map_iou, pose_error, unsensed_patches
from occgrid_env.robot import wrap_angle
from occgrid_env.worlds import BUILTIN_WORLDS, World, generate_world, load_world
from occgrid_env.yaml_text import parse_yaml

__all__ = [
    "COVERAGE_LEVELS",
    "RECORD_KEYS",
    "BenchSpecError",
    "ExplorerSpec",
    "RunResult",
    "RunSpec",
    "WorldSpec",
    "check_env_overrides",
    "explorer_from_mapping",
    "parse_explorer",
    "parse_world",
    "run_one",
    "slug",
    "validate_explorer",
    "validate_world",
]

#: Coverage levels whose first-passage times are reported as ``t50_s`` ... ``t99_s``.
COVERAGE_LEVELS: tuple[int, ...] = (50, 90, 95, 99)

#: Scalar keys of every run record, in the order of ``results.csv``.
RECORD_KEYS: tuple[str, ...] = (
    "explorer",
    "world",
    "seed",
    "max_sim_time_s",
    "coverage_target",
    "coverage_final",
    "coverage_belief_final",
    "t50_s",
    "t90_s",
    "t95_s",
    "t99_s",
    "auc",
    "unsensed_patch_max_m2",
    "sim_time_s",
    "steps",
    "terminated",
    "path_length_m",
    "rotations",
    "collisions",
    "contact_steps",
    *(f"map_{key}" for key in MAP_ACCURACY_KEYS),
    *(f"own_map_{key}" for key in MAP_ACCURACY_KEYS),
    "map_iou",
    "map_iou_occupied",
    "map_iou_free",
    "pose_error_m",
    "heading_error_deg",
    "heading_error_max_deg",
    "position_error_max_m",
    "position_error_pct_route",
    "own_pose_error_m",
    "own_position_error_max_m",
    "own_heading_error_deg",
    "own_heading_error_max_deg",
    "decision_ms_mean",
)

#: Keys that hold wall-clock measurements (the only ones allowed to differ between reruns).
WALL_CLOCK_KEYS: tuple[str, ...] = ("decision_ms_mean",)

#: Samples per simulated second in the stored coverage curve.
CURVE_DT_S = 1.0

GENERATOR_KINDS = ("maze", "rooms", "mixed")
_GEN_DEFAULTS: dict[str, float] = {"size": 1.0, "corridor": 0.15, "clutter": 0.3}


class BenchSpecError(ValueError):
    """A benchmark input (explorer, world, option) is invalid; the message names it."""


def slug(label: str) -> str:
    """A file-name-safe form of a label, unique per label.

    Safe labels (letters, digits, ``.``, ``_``, ``-``) are kept as they are; anything else is
    replaced by ``-`` and a short hash of the label is appended, so ``ppo:a/b.zip`` and
    ``ppo:a_b.zip`` never share a file.
    """
    safe = re.sub(r"[^A-Za-z0-9._-]+", "-", label).strip("-.") or "x"
    if safe == label:
        return label
    digest = hashlib.sha1(label.encode("utf-8")).hexdigest()[:6]
    return f"{safe[:60]}-{digest}"


# ------------------------------------------------------------------------------ explorers


@dataclass(frozen=True)
class ExplorerSpec:
    """A parsed explorer spec.

    Attributes:
        label: The spec as written; names the explorer in every output.
        name: What :func:`agents.base.make_explorer` gets (``NAME`` or ``NAME:PATH``, ``NAME``
            possibly ``module:Class``).
        kwargs: Keyword arguments from ``@KEY=VALUE`` parts.
    """

    label: str
    name: str
    kwargs: dict[str, Any] = field(default_factory=dict)

    @property
    def path(self) -> str:
        """The ``:PATH`` part, or ``""``."""
        return split_explorer_name(self.name)[1]


def parse_explorer(text: str) -> ExplorerSpec:
    """Parse ``NAME[:PATH][@KEY=VALUE]...`` (see the module docstring).

    Raises:
        BenchSpecError: For an empty spec, an unknown name or a malformed option.
    """
    label = text.strip()
    if not label:
        raise BenchSpecError("empty explorer spec in --explorers")
    name, *options = label.split("@")
    kwargs: dict[str, Any] = {}
    for option in options:
        key, eq, value = option.partition("=")
        if not eq or not key.isidentifier():
            raise BenchSpecError(
                f"explorer {label!r}: option {option!r} must be KEY=VALUE with KEY a Python "
                "identifier (e.g. value_iteration@preset=paper)"
            )
        try:
            kwargs[key] = parse_yaml(value) if value else ""
        except yaml.YAMLError as exc:
            raise BenchSpecError(f"explorer {label!r}: option {option!r}: {exc}") from exc
    try:
        split_explorer_name(name)
    except ValueError as exc:
        raise BenchSpecError(f"{exc} (spec {label!r}; @KEY=VALUE options may follow)") from None
    return ExplorerSpec(label, name, kwargs)


_MAPPING_KEYS = ("name", "path", "label", "options")


def explorer_from_mapping(entry: Any, where: str = "explorer") -> ExplorerSpec:
    """An explorer spec from a YAML mapping (or a spec string), for spec files.

    The mapping has ``name`` (as in a spec string, without ``:PATH``), and optionally
    ``path``, ``options`` (keyword arguments, any YAML value: lists stay lists) and ``label``
    (the name in every output; default: the equivalent spec string).

    Raises:
        BenchSpecError: For an unknown key, a missing name or options that are not a mapping,
            naming ``where``.
    """
    if isinstance(entry, str):
        return parse_explorer(entry)
    if not isinstance(entry, dict):
        raise BenchSpecError(f"{where}: expected a spec string or a mapping, got {entry!r}")
    unknown = sorted(set(entry) - set(_MAPPING_KEYS))
    if unknown:
        raise BenchSpecError(
            f"{where}: unknown key {unknown[0]!r}; valid keys: {', '.join(_MAPPING_KEYS)}"
        )
    name, path = entry.get("name"), entry.get("path")
    options = entry.get("options") or {}
    if not isinstance(name, str) or not name.strip():
        raise BenchSpecError(f"{where}: 'name' must be an explorer name, got {name!r}")
    if path is not None and not isinstance(path, str):
        raise BenchSpecError(f"{where}: 'path' must be a string, got {path!r}")
    if not isinstance(options, dict) or not all(
        isinstance(k, str) and k.isidentifier() for k in options
    ):
        raise BenchSpecError(f"{where}: 'options' must map keyword names to values")
    full = name.strip() + (f":{path}" if path else "")
    try:
        split_explorer_name(full)
    except ValueError as exc:
        raise BenchSpecError(f"{where}: {exc}") from None
    label = entry.get("label")
    if label is None:
        label = full + "".join(
            f"@{k}={json.dumps(v, separators=(',', ':'))}" for k, v in options.items()
        )
    if not isinstance(label, str) or not label.strip():
        raise BenchSpecError(f"{where}: 'label' must be a non-empty string, got {label!r}")
    return ExplorerSpec(label.strip(), full, dict(options))


def _explorer_class(spec: ExplorerSpec) -> type:
    try:
        return explorer_class(spec.name)
    except ValueError as exc:
        raise BenchSpecError(f"explorer {spec.label!r}: {exc}") from exc


def explorer_env_kwargs(spec: ExplorerSpec) -> dict[str, Any]:
    """Env options an explorer needs (e.g. a learned policy's observation keys).

    An explorer class may define ``env_kwargs(**explorer_kwargs) -> dict`` (a static or class
    method); the benchmark then builds the env with those options. Most explorers need none.
    """
    hook = getattr(_explorer_class(spec), "env_kwargs", None)
    if hook is None:
        return {}
    kwargs = dict(spec.kwargs)
    if spec.path:
        kwargs.setdefault("path", spec.path)
    return dict(hook(**kwargs))


def validate_explorer(spec: ExplorerSpec, env_overrides: Mapping[str, Any] | None = None) -> float:
    """Build the explorer on a tiny env and take one decision, so bad inputs fail early.

    Args:
        spec: The explorer.
        env_overrides: The sweep's env config overrides (:func:`check_env_overrides`), merged
            over what the explorer asks for, as its runs will have them: an explorer that
            cannot act in the env the sweep configures (a policy trained on 24 sonars, with
            ``--env sonar.n_beams=12``) fails here rather than in every run.

    Returns:
        The explorer's :attr:`~agents.base.Explorer.relative_cost` (how the sweep orders
        its runs).

    Raises:
        BenchSpecError: Naming the explorer: a missing module, a missing or malformed policy
            file, a bad keyword argument, or an explorer that fails on its first step.
    """
    if spec.path and not Path(spec.path).is_file():
        raise BenchSpecError(f"explorer {spec.label!r}: file {spec.path!r} does not exist")
    env: gym.Env[Any, Any] | None = None
    try:
        env_kwargs = merge_mappings(explorer_env_kwargs(spec), dict(env_overrides or {}))
        # Movers are the worlds' business (the tiny world has no room for doors); the
        # explorer check is about what the robot senses and how it drives.
        env_kwargs.pop("world", None)
        env = gym.make("OccGrid-Tiny-v0", disable_env_checker=True, **env_kwargs)
        explorer = make_explorer(spec.name, env, **spec.kwargs)
        obs, _ = env.reset(seed=0)
        explorer.reset(seed=0)
        action = np.asarray(explorer.act(obs), dtype=np.float64)
        if action.shape != (2,) or not np.all(np.isfinite(action)):
            raise ValueError(f"act() returned {action!r}, expected 2 finite wheel speeds")
        given = getattr(explorer, "relative_cost", 1.0)
        try:
            cost = float(given)
        except (TypeError, ValueError):
            cost = math.nan
        if isinstance(given, bool) or not (math.isfinite(cost) and cost > 0):
            raise ValueError(f"relative_cost must be a finite number > 0, got {given!r}")
        return cost
    except BenchSpecError:
        raise
    except Exception as exc:  # any failure here is the explorer's input, reported by name
        raise BenchSpecError(f"explorer {spec.label!r}: {type(exc).__name__}: {exc}") from exc
    finally:
        if env is not None:
            env.close()


# --------------------------------------------------------------------------------- worlds


@dataclass(frozen=True)
class WorldSpec:
    """A parsed world spec.

    Attributes:
        label: Canonical spec string; names the world in every output.
        kind: ``"builtin"``, ``"yaml"`` or ``"gen"``.
        name: Built-in name, YAML path, or generator kind.
        layout_seed: For ``gen``: the layout's seed, or None for one layout per run seed.
        params: For ``gen``: ``size``, ``corridor`` and ``clutter``.
        world: For ``yaml``: the map, loaded once by the driver so that remote workers need
            no copy of the file; the env gets the World itself.
    """

    label: str
    kind: str
    name: str
    layout_seed: int | None = None
    params: dict[str, float] = field(default_factory=dict)
    world: World | None = field(default=None, compare=False, repr=False)

    def resolve(self, run_seed: int, robot_radius: float = ROBOT_RADIUS) -> World | None:
        """The world of a run, handed to the env as it is (None for a built-in: by name).

        Args:
            run_seed: The run's seed (the layout's, unless ``layout_seed`` is set).
            robot_radius: The body radius a generated layout guarantees room for (m).
        """
        if self.kind == "builtin":
            return None
        if self.kind == "yaml":
            assert self.world is not None
            return self.world
        seed = run_seed if self.layout_seed is None else self.layout_seed
        return generate_world(
            np.random.default_rng(seed),
            kind=self.name,
            size=self.params["size"],
            corridor_width=self.params["corridor"],
            clutter=self.params["clutter"],
            robot_radius=robot_radius,
        )


def _parse_gen(label: str, kind: str, parts: list[str]) -> WorldSpec:
    if kind not in GENERATOR_KINDS:
        raise BenchSpecError(
            f"world {label!r}: generator kind {kind!r} must be one of {', '.join(GENERATOR_KINDS)}"
        )
    layout_seed: int | None = None
    params = dict(_GEN_DEFAULTS)
    for part in parts:
        key, eq, value = part.partition("=")
        if not eq:
            if not part.isdigit() or layout_seed is not None:
                raise BenchSpecError(
                    f"world {label!r}: {part!r} must be a layout seed (a non-negative integer, "
                    f"once) or one of {', '.join(k + '=VALUE' for k in _GEN_DEFAULTS)}"
                )
            layout_seed = int(part)
            continue
        if key == "seed" and value.isdigit():
            layout_seed = int(value)
            continue
        if key not in params:
            raise BenchSpecError(
                f"world {label!r}: unknown option {key!r}; valid: seed, {', '.join(_GEN_DEFAULTS)}"
            )
        try:
            params[key] = float(value)
        except ValueError:
            raise BenchSpecError(f"world {label!r}: {key}={value!r} is not a number") from None
    canonical = f"gen:{kind}" + ("" if layout_seed is None else f":{layout_seed}")
    for key, default in _GEN_DEFAULTS.items():
        if params[key] != default:
            canonical += f":{key}={params[key]:g}"
    return WorldSpec(canonical, "gen", kind, layout_seed, params)


def parse_world(text: str) -> WorldSpec:
    """Parse a world spec (see the module docstring); loads YAML maps.

    Raises:
        BenchSpecError: For an unknown name, a missing or malformed map file or a bad
            generator spec, naming the spec.
    """
    label = text.strip()
    if not label:
        raise BenchSpecError("empty world spec in --worlds")
    if label in BUILTIN_WORLDS:
        return WorldSpec(label, "builtin", label)
    head, _, rest = label.partition(":")
    if head in ("gen", "random") and Path(label).suffix.lower() not in (".yaml", ".yml"):
        parts = rest.split(":") if rest else []
        if head == "random":
            return _parse_gen(label, "mixed", parts)
        if not parts:
            raise BenchSpecError(
                f"world {label!r}: expected gen:KIND[:LAYOUT_SEED][:size=M][:corridor=M]"
                f"[:clutter=X] with KIND one of {', '.join(GENERATOR_KINDS)}"
            )
        return _parse_gen(label, parts[0], parts[1:])
    try:
        world = load_world(label)
    except (OSError, ValueError, TypeError) as exc:
        raise BenchSpecError(
            f"world {label!r}: {exc} (or a procedural world gen:KIND[:SEED], random[:SEED])"
        ) from exc
    return WorldSpec(label, "yaml", label, world=world)


def validate_world(spec: WorldSpec, seeds: range, env: Mapping[str, Any] | None = None) -> None:
    """Build the env for the world and reset it once per distinct layout, so bad maps fail early.

    Args:
        spec: The world.
        seeds: The sweep's seeds (each one's layout is checked where layouts differ by seed).
        env: The sweep's env config overrides (a wider robot may not fit a map).

    Raises:
        BenchSpecError: Naming the world, e.g. a map with no room for the robot.
    """
    check_seeds = list(seeds) if spec.kind == "gen" and spec.layout_seed is None else [seeds[0]]
    for seed in check_seeds:
        try:
            made = _make_env(spec, seed, 0.99, 10, dict(env or {}))
            made.reset(seed=seed)
            made.close()
        except Exception as exc:  # reported by world name before any run starts
            raise BenchSpecError(f"world {spec.label!r}: {type(exc).__name__}: {exc}") from exc


#: Env config keys a sweep sets itself, so ``--env`` may not: what to use instead.
_SWEEP_OWNED = {
    "world": "the worlds come from --worlds",
    "coverage_target": "use --coverage-target",
}

#: Keys of the ``world`` section ``--env`` may set: what is added to every world of the
#: sweep (``--env world.movers.boxes=3 --env world.movers.doors=2``).
ENV_WORLD_KEYS = ("movers",)


def check_env_overrides(env: Mapping[str, Any]) -> dict[str, Any]:
    """Check env config overrides (``--env``, a spec file's ``env:``) with the env's loader.

    Args:
        env: Nested env config keys and values (``{"sonar": {"noise_std": 0.0}}``).

    Returns:
        A plain copy of ``env``.

    Raises:
        BenchSpecError: For a key the sweep owns (``world``, ``coverage_target``), or the
            env config's own error: an unknown key (named by its dotted path, with the valid
            keys) or a value of the wrong type or impossible.
    """
    if not isinstance(env, Mapping):
        raise BenchSpecError(f"--env must be a mapping of env config keys, got {env!r}")
    for key, instead in _SWEEP_OWNED.items():
        if key == "world" and isinstance(env.get(key), Mapping):
            others = sorted(set(env[key]) - set(ENV_WORLD_KEYS))
            if others:
                raise BenchSpecError(
                    f"--env world.{others[0]}: set by the sweep itself ({instead}); of the "
                    f"world section only {', '.join('world.' + k for k in ENV_WORLD_KEYS)} "
                    "may be set, for every world"
                )
            continue
        if key in env:
            raise BenchSpecError(f"--env {key}: set by the sweep itself ({instead})")
    try:
        make_config(**env)
    except ConfigError as exc:
        raise BenchSpecError(f"--env: {exc}") from exc
    plain: dict[str, Any] = json.loads(json.dumps(dict(env)))
    return plain


def _make_env(
    spec: WorldSpec,
    seed: int,
    coverage_target: float,
    max_steps: int,
    env_kwargs: Mapping[str, Any],
) -> gym.Env[Any, Any]:
    world = spec.resolve(seed, make_config(**env_kwargs).robot.radius)
    env_kwargs = dict(env_kwargs)
    # ``--env world.movers...``: added to whichever world the spec names (a default under
    # the world given here, as OccGrid-Dynamic-v0 adds its movers to any world).
    added = env_kwargs.pop("world", None)
    defaults = {"world": dict(added)} if added else None
    return gym.make(
        "OccGrid-v0",
        world=spec.name if world is None else world,
        coverage_target=coverage_target,
        max_episode_steps=max_steps,
        disable_env_checker=True,
        defaults=defaults,
        **env_kwargs,
    )


# ----------------------------------------------------------------------------------- runs


@dataclass(frozen=True)
class RunSpec:
    """Everything that defines one run; picklable, so it can go to another process or host.

    Attributes:
        explorer: The explorer.
        world: The world.
        seed: Seeds the env (noise, random starts, per-seed layouts) and the explorer.
        max_sim_time_s: Simulated time limit (s).
        coverage_target: The episode ends when the coverage reaches this.
        env: Env config overrides (nested, as :func:`check_env_overrides` returns them),
            merged over what the explorer asks for; empty for the defaults.
        relative_cost: The explorer's :attr:`~agents.base.Explorer.relative_cost`, as its
            check before the sweep read it (1.0 when unchecked). Not part of the run: only
            the order a sweep starts its runs in depends on it (:attr:`expected_cost`).
    """

    explorer: ExplorerSpec
    world: WorldSpec
    seed: int
    max_sim_time_s: float
    coverage_target: float
    env: Mapping[str, Any] = field(default_factory=dict, hash=False)
    relative_cost: float = field(default=1.0, compare=False)

    @property
    def expected_cost(self) -> float:
        """A guess at the run's CPU time, in the value-iteration explorer's seconds of
        simulated time: its explorer's relative cost times its time limit."""
        return self.relative_cost * self.max_sim_time_s

    @property
    def key(self) -> str:
        """``<explorer>__<world>__<seed>``: the run's file name stem."""
        return f"{slug(self.explorer.label)}__{slug(self.world.label)}__{self.seed}"

    def identity(self) -> dict[str, Any]:
        """The fields a stored result must match to count as this run.

        ``env`` is one of them only when set, so results stored before it existed (or
        without overrides) still count for a sweep without overrides.
        """
        identity: dict[str, Any] = {
            "explorer": self.explorer.label,
            "world": self.world.label,
            "seed": self.seed,
            "max_sim_time_s": self.max_sim_time_s,
            "coverage_target": self.coverage_target,
        }
        if self.env:
            identity["env"] = dict(self.env)
        return identity


@dataclass
class RunResult:
    """A finished run.

    Attributes:
        record: The JSON record: :data:`RECORD_KEYS` plus ``coverage_curve``.
        arrays: Final maps and trajectories for the plots (saved as ``.npz``).
    """

    record: dict[str, Any]
    arrays: dict[str, np.ndarray]


def _first_passage(coverage: np.ndarray, times: np.ndarray, level: float) -> float | None:
    hits = np.flatnonzero(coverage >= level - 1e-12)
    return float(times[hits[0]]) if hits.size else None


def run_one(spec: RunSpec) -> RunResult:
    """Run one episode and measure it.

    Args:
        spec: What to run.

    Returns:
        The record and the arrays of the run. Everything but ``decision_ms_mean`` is a
        deterministic function of ``spec``.
    """
    env_kwargs = merge_mappings(explorer_env_kwargs(spec.explorer), spec.env)
    dt = make_config(**env_kwargs).robot.control_dt
    max_steps = max(1, int(round(spec.max_sim_time_s / dt)))
    env = _make_env(spec.world, spec.seed, spec.coverage_target, max_steps, env_kwargs)
    try:
        return _episode(spec, env, max_steps, dt)
    finally:
        env.close()


def _episode(spec: RunSpec, env: gym.Env[Any, Any], max_steps: int, dt: float) -> RunResult:
    explorer = make_explorer(spec.explorer.name, env, **spec.explorer.kwargs)
    obs, info = env.reset(seed=spec.seed)
    env.action_space.seed(spec.seed)
    explorer.reset(seed=spec.seed)
    unwrapped: Any = env.unwrapped

    coverage = [float(info["coverage"])]
    true_poses = [np.asarray(info["true_pose"], dtype=np.float64)]
    est_poses = [np.asarray(info["estimated_pose"], dtype=np.float64)]
    path_length = 0.0
    turned = 0.0
    heading_max = 0.0
    position_max = 0.0
    contact_steps = 0
    own_error: float | None = None  # the own map's position error at its last scan
    own_max = 0.0
    own_heading = own_heading_max = 0.0  # its heading error (rad), the same way
    decision_s = 0.0
    steps = 0
    terminated = truncated = False
    while not (terminated or truncated):
        start = time.perf_counter()
        action = explorer.act(obs)
        decision_s += time.perf_counter() - start
        own_pose = explorer.own_pose  # placed the scan of the true pose before this step
        if own_pose is not None:
            own_error, own_heading = pose_error(true_poses[-1], own_pose)
            own_max = max(own_max, own_error)
            own_heading_max = max(own_heading_max, own_heading)
        unused = explorer.unused_observation_keys()
        if unused:  # this env's wrappers pass observations through untouched
            unwrapped.skip_next_observation(unused)
        obs, _, terminated, truncated, info = env.step(action)
        steps += 1
        true_pose = np.asarray(info["true_pose"], dtype=np.float64)
        est_pose = np.asarray(info["estimated_pose"], dtype=np.float64)
        prev = true_poses[-1]
        path_length += math.hypot(true_pose[0] - prev[0], true_pose[1] - prev[1])
        turned += abs(wrap_angle(float(true_pose[2] - prev[2])))
        pos_err, head_err = pose_error(true_pose, est_pose)
        heading_max = max(heading_max, head_err)
        position_max = max(position_max, pos_err)
        contact_steps += bool(info["in_contact"])
        coverage.append(float(info["coverage"]))
        true_poses.append(true_pose)
        est_poses.append(est_pose)

    cov = np.asarray(coverage)
    times = np.arange(cov.size) * dt
    sim_time = steps * dt
    # Area under the coverage curve over the whole budget, holding the final coverage after
    # an early end, divided by the budget: 1.0 = everything seen at once.
    budget = max_steps * dt
    auc = float((np.sum(cov[:-1]) * dt + cov[-1] * (budget - sim_time)) / budget)
    iou = map_iou(unwrapped.grid, unwrapped.truth)
    # Map accuracy (2 cm tolerance) of the env's grid and of the explorer's own map, if any.
    accuracy = unwrapped.map_accuracy().record("map_")
    own_map = explorer.own_map
    if own_map is not None:
        accuracy.update(unwrapped.map_accuracy(own_map).record("own_map_"))
    else:
        accuracy.update({f"own_map_{key}": None for key in MAP_ACCURACY_KEYS})
    pos_err, head_err = pose_error(true_poses[-1], est_poses[-1])
    patches = unsensed_patches(
        unwrapped.truth.reachable,
        unwrapped.true_pose_explored.explored,
        unwrapped.true_pose_explored.resolution,
    )
    every = max(1, int(round(CURVE_DT_S / dt)))
    record: dict[str, Any] = {
        **spec.identity(),
        "coverage_final": round(float(cov[-1]), 6),
        "coverage_belief_final": round(float(info["coverage_belief"]), 6),
        **{
            f"t{level}_s": _round(_first_passage(cov, times, level / 100.0))
            for level in COVERAGE_LEVELS
        },
        "auc": round(auc, 6),
        "unsensed_patch_max_m2": round(float(patches[0]) if patches.size else 0.0, 8),
        "sim_time_s": round(sim_time, 6),
        "steps": steps,
        "terminated": bool(terminated),
        "path_length_m": round(path_length, 6),
        "rotations": round(turned / (2.0 * math.pi), 6),
        "collisions": int(info["collisions"]),
        "contact_steps": contact_steps,
        **accuracy,
        "map_iou": round(0.5 * (iou["occupied"] + iou["free"]), 6),
        "map_iou_occupied": round(iou["occupied"], 6),
        "map_iou_free": round(iou["free"], 6),
        "pose_error_m": round(pos_err, 6),
        "heading_error_deg": round(math.degrees(head_err), 6),
        "heading_error_max_deg": round(math.degrees(heading_max), 6),
        "position_error_max_m": round(position_max, 6),
        "position_error_pct_route": (
            round(100.0 * pos_err / path_length, 6) if path_length > 0 else None
        ),
        "own_pose_error_m": None if own_error is None else round(own_error, 6),
        "own_position_error_max_m": None if own_error is None else round(own_max, 6),
        "own_heading_error_deg": (
            None if own_error is None else round(math.degrees(own_heading), 6)
        ),
        "own_heading_error_max_deg": (
            None if own_error is None else round(math.degrees(own_heading_max), 6)
        ),
        "decision_ms_mean": round(1000.0 * decision_s / max(steps, 1), 4),
        "coverage_curve": {
            "dt_s": every * dt,
            "coverage": [round(float(c), 5) for c in cov[::every]],
        },
    }
    grid = unwrapped.grid
    truth = unwrapped.truth
    arrays = {
        "belief": np.round(grid.probabilities * 255).astype(np.uint8),
        "explored": grid.explored.copy(),
        "true_occupied": truth.occupied.copy(),
        "true_reachable": truth.reachable.copy(),
        "grid_origin": np.asarray(grid.origin, dtype=np.float64),
        "grid_resolution": np.asarray(grid.resolution, dtype=np.float64),
        "true_trajectory": np.asarray(true_poses, dtype=np.float32),
        "estimated_trajectory": np.asarray(est_poses, dtype=np.float32),
    }
    return RunResult(record, arrays)


def _round(value: float | None) -> float | None:
    return None if value is None else round(value, 6)

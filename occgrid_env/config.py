"""Configuration: one frozen dataclass per part of the simulation, and strict YAML loading.

Every value is in SI units (m, s, rad). Each dataclass checks its own values in
``__post_init__``; :func:`make_config` builds an :class:`EnvConfig` from nested mappings
(a YAML file, env keyword arguments, or both) and rejects unknown keys by name, so a
misspelt option never passes silently. The loader under it, :func:`build_dataclass`, is
generic (no torch here): the training config (:mod:`agents.training`) is read by it too, so
both configs report errors in the same words.
"""

from __future__ import annotations

import dataclasses
import math
import os
import types
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from numbers import Integral, Real
from typing import Any, TypeVar, Union, get_args, get_origin, get_type_hints

import yaml

from occgrid_env.khepera import ROBOT_RADIUS
from occgrid_env.worlds import MAX_WORLD_CELLS
from occgrid_env.yaml_text import parse_yaml

__all__ = [
    "ConfigError",
    "EnvConfig",
    "GridConfig",
    "MoversConfig",
    "OdometryConfig",
    "RewardConfig",
    "RobotConfig",
    "SonarConfig",
    "WorldConfig",
    "build_dataclass",
    "check_value",
    "is_integer",
    "is_real",
    "load_yaml",
    "make_config",
    "merge_mappings",
    "parse_assignments",
]


class ConfigError(ValueError):
    """A configuration key is unknown or a value is impossible."""


def check_value(ok: bool, key: str, value: object, valid: str) -> None:
    """Raise a :class:`ConfigError` saying ``key=value is invalid: must be VALID`` unless ``ok``.

    The one wording of every config check (env and training): the key by its full dotted
    path, the value, what would be valid and, for a value that is not a plain number, its type.
    """
    if not ok:
        got = "" if type(value) in (int, float) else f" (got {type(value).__name__})"
        raise ConfigError(f"{key}={value!r} is invalid: must be {valid}{got}")


def is_real(value: object) -> bool:
    """A real number; bools are not numbers here, though Python counts them as ints."""
    return isinstance(value, Real) and not isinstance(value, bool)


def is_integer(value: object) -> bool:
    """An integer (Python's or numpy's); bools are not integers here."""
    return isinstance(value, Integral) and not isinstance(value, bool)


def _finite(value: object) -> bool:
    return is_real(value) and math.isfinite(value)  # type: ignore[arg-type]


def _finite_positive(key: str, value: float) -> None:
    check_value(_finite(value) and value > 0, key, value, "a finite number > 0")


def _finite_nonneg(key: str, value: float) -> None:
    check_value(_finite(value) and value >= 0, key, value, "a finite number >= 0")


def _probability(key: str, value: float, lo: float = 0.0, hi: float = 1.0) -> None:
    check_value(_finite(value) and lo <= value <= hi, key, value, f"a number in [{lo}, {hi}]")


def _integer(key: str, value: int, lo: int, hi: int) -> None:
    check_value(is_integer(value) and lo <= value <= hi, key, value, f"an integer in [{lo}, {hi}]")


def _flag(key: str, value: bool) -> None:
    check_value(isinstance(value, bool), key, value, "true or false")


@dataclass(frozen=True)
class RobotConfig:
    """The differential-drive robot (defaults: a Khepera-like 55 mm disc).

    Attributes:
        radius: Body radius (m).
        wheel_radius: Nominal wheel radius (m).
        axle_length: Nominal distance between the wheels (m).
        max_speed: Ground speed of a wheel at action 1.0 (m/s); a typical Khepera controller
            speed, well below the robot's 1 m/s maximum.
        mass: Body mass (kg).
        control_dt: Simulated seconds per env step.
        physics_substeps: Pymunk steps per env step.
    """

    @property
    def contact_skin(self) -> float:
        """Collision margin around the body: the largest travel in one physics substep (m).

        Pymunk reports a contact only once the shapes overlap, by up to one substep's travel,
        so the collision disc is ``radius + contact_skin`` (29.6 mm at the defaults) and the
        55 mm body itself never enters a wall.
        """
        return self.max_speed * self.control_dt / self.physics_substeps + 1e-4

    radius: float = ROBOT_RADIUS
    wheel_radius: float = 0.0075
    axle_length: float = 0.052
    max_speed: float = 0.08
    mass: float = 0.08
    control_dt: float = 0.1
    physics_substeps: int = 4

    def __post_init__(self) -> None:
        for name in ("radius", "wheel_radius", "axle_length", "max_speed", "mass", "control_dt"):
            _finite_positive(f"robot.{name}", getattr(self, name))
        check_value(
            self.axle_length <= 2 * self.radius,
            "robot.axle_length",
            self.axle_length,
            f"<= the body diameter 2 * robot.radius = {2 * self.radius}",
        )
        _integer("robot.physics_substeps", self.physics_substeps, 1, 100)
        # Keep one physics step's travel well under the body radius so contacts resolve.
        step_travel = self.max_speed * self.control_dt / self.physics_substeps
        check_value(
            step_travel < 0.5 * self.radius,
            "robot.max_speed",
            self.max_speed,
            f"such that max_speed * control_dt / physics_substeps < radius / 2 "
            f"(now {step_travel:.4f} m per physics step; raise physics_substeps)",
        )


@dataclass(frozen=True)
class SonarConfig:
    """The sonar ring.

    Attributes:
        n_beams: Number of sonars, evenly spaced around the body, the first facing forward.
        max_range: Range of a sonar measured from the body surface (m); beyond it, no echo.
        noise_std: Standard deviation of the Gaussian range noise (m).
        dropout_prob: Probability that a reading is lost (reported as no echo).
        cone_angle: Full opening angle of each beam (rad); 0 casts one ray per beam.
        rays_per_beam: Rays cast across the cone when ``cone_angle > 0``; the beam reports
            the nearest echo.
    """

    n_beams: int = 24
    max_range: float = 0.15
    noise_std: float = 0.002
    dropout_prob: float = 0.0
    cone_angle: float = 0.0
    rays_per_beam: int = 3

    def __post_init__(self) -> None:
        _integer("sonar.n_beams", self.n_beams, 1, 360)
        _finite_positive("sonar.max_range", self.max_range)
        _finite_nonneg("sonar.noise_std", self.noise_std)
        _probability("sonar.dropout_prob", self.dropout_prob, 0.0, 1.0)
        check_value(
            _finite(self.cone_angle) and 0 <= self.cone_angle < math.pi,
            "sonar.cone_angle",
            self.cone_angle,
            "in [0, pi) rad",
        )
        _integer("sonar.rays_per_beam", self.rays_per_beam, 1, 32)


@dataclass(frozen=True)
class OdometryConfig:
    """Wheel encoders and the errors of the paper's Table 2.

    The physics moves the robot with the *actual* wheels; dead reckoning uses the *nominal*
    ones, so the two diverge as on a real robot.

    Attributes:
        encoder_resolution: Encoder tick (rad of wheel rotation); 0 means exact encoders.
        wheel_scale: Actual mean wheel diameter / nominal (systematic scale error).
        wheel_diameter_ratio: Borenstein's E_d = D_right / D_left (systematic).
        wheelbase_ratio: Borenstein's E_b = actual axle / nominal axle (systematic).
        slip_std: Relative Gaussian slip of each wheel's travel per control step
            (non-systematic; its variance per metre shrinks with the step, so it averages
            out over a route: use ``travel_noise_std`` for drift that differs by seed).
        travel_noise_std: Standard deviation (m) of a wheel's travel error after it has
            rolled 1 m (non-systematic: uneven floor, slippage). The error of each step is
            Gaussian with variance ``travel_noise_std**2 * |ds|`` for a wheel that rolled
            ``ds`` m, independently per wheel (Sigma = diag(k |ds_r|, k |ds_l|)), so after
            d metres a wheel's error has std ``travel_noise_std * sqrt(d)``.
    """

    # Calibrated with scripts/odometry_figures.py to the paper's Fig. 9 ("Error in orientation
    # alternates frequently and it reaches 3 degrees. Error in position increases faster in
    # the direction of the movement and it approaches 10% of the route travelled."): over 10
    # seeds of a 3 m weaving drive the largest heading error is 3.2 deg on average (2.1 to
    # 4.1) and the final position error 9.2 % of the route, mostly along the direction of
    # travel (the 8.5 % wheel scale error). The wheelbase error nearly matches the wheel scale
    # error, so the scale error stays in translation; the heading error comes from the
    # random travel error of the wheels (travel_noise_std), which differs by seed. (With the
    # wheelbase ratio at 1.0 the wheel scale alone would overstate every turn by 8 %.)
    encoder_resolution: float = 0.0314
    wheel_scale: float = 0.915
    wheel_diameter_ratio: float = 1.0003
    wheelbase_ratio: float = 0.92
    slip_std: float = 0.003
    travel_noise_std: float = 0.001

    def __post_init__(self) -> None:
        _finite_nonneg("odometry.encoder_resolution", self.encoder_resolution)
        for name in ("wheel_scale", "wheel_diameter_ratio", "wheelbase_ratio"):
            value = getattr(self, name)
            check_value(
                _finite(value) and 0.5 <= value <= 1.5,
                f"odometry.{name}",
                value,
                "in [0.5, 1.5] (1.0 = no error)",
            )
        check_value(
            _finite(self.slip_std) and 0 <= self.slip_std <= 0.5,
            "odometry.slip_std",
            self.slip_std,
            "in [0, 0.5]",
        )
        check_value(
            math.isfinite(self.travel_noise_std) and 0 <= self.travel_noise_std <= 0.1,
            "odometry.travel_noise_std",
            self.travel_noise_std,
            "in [0, 0.1] m (error std after 1 m rolled)",
        )

    @classmethod
    def ideal(cls) -> OdometryConfig:
        """Perfect odometry: exact encoders, no systematic or non-systematic error."""
        return cls(
            encoder_resolution=0.0,
            wheel_scale=1.0,
            wheel_diameter_ratio=1.0,
            wheelbase_ratio=1.0,
            slip_std=0.0,
            travel_noise_std=0.0,
        )


@dataclass(frozen=True)
class GridConfig:
    """The occupancy grid and the paper's inverse sensor model.

    Attributes:
        resolution: Cell side (m), at least :data:`MIN_GRID_RESOLUTION` (1 mm); the grid over
            the world and its margins has at most
            :data:`~occgrid_env.mapping.MAX_GRID_CELLS` (4096 x 4096) cells.
        margin: Extra belief grid around the world's bounds (m), room for odometry drift.
        prior: Prior occupancy probability p(occ) of eq. (1).
        eps: The paper's epsilon: p = eps before the echo, 1 - eps at the echo.
        tail_length: Distance behind the echo over which p falls linearly to 0.5 (m).
        beam_half_angle: Half-angle of the beam's sideways broadening (rad).
        beam_max_half_width: Cap of the broadening (m); the paper: at most the robot's size.
        clamp_min: Lower log-odds clamp, or None for no clamping.
        clamp_max: Upper log-odds clamp, or None for no clamping.
        gamma: The decay factor of section 6 (1 = no decay), applied every step.
    """

    resolution: float = 0.01
    margin: float = 0.25
    prior: float = 0.5
    eps: float = 0.25
    tail_length: float = 0.02
    beam_half_angle: float = math.pi / 24
    beam_max_half_width: float = ROBOT_RADIUS
    clamp_min: float | None = -4.0
    clamp_max: float | None = 4.0
    gamma: float = 1.0

    def __post_init__(self) -> None:
        check_value(
            _finite(self.resolution) and self.resolution >= MIN_GRID_RESOLUTION,
            "grid.resolution",
            self.resolution,
            f"a cell side in m >= {MIN_GRID_RESOLUTION} (finer cells resolve nothing more of "
            f"a sonar with mm noise and cost memory as 1 / resolution^2)",
        )
        _finite_nonneg("grid.margin", self.margin)
        check_value(
            _finite(self.prior) and 0 < self.prior < 1, "grid.prior", self.prior, "in (0, 1)"
        )
        check_value(_finite(self.eps) and 0 < self.eps < 0.5, "grid.eps", self.eps, "in (0, 0.5)")
        _finite_nonneg("grid.tail_length", self.tail_length)
        check_value(
            _finite(self.beam_half_angle) and 0 <= self.beam_half_angle < math.pi / 2,
            "grid.beam_half_angle",
            self.beam_half_angle,
            "in [0, pi/2) rad",
        )
        _finite_nonneg("grid.beam_max_half_width", self.beam_max_half_width)
        _probability("grid.gamma", self.gamma, 0.0, 1.0)
        if self.clamp_min is not None:
            check_value(
                _finite(self.clamp_min) and self.clamp_min < 0,
                "grid.clamp_min",
                self.clamp_min,
                "a finite log-odds < 0, or null",
            )
        if self.clamp_max is not None:
            check_value(
                _finite(self.clamp_max) and self.clamp_max > 0,
                "grid.clamp_max",
                self.clamp_max,
                "a finite log-odds > 0, or null",
            )


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the named reward terms (each reported in ``info["rewards"]``).

    Attributes:
        explore: Weight of newly explored cells, scaled so a whole world sums to about 1.
        collision: Reward per new contact with an obstacle (usually <= 0).
        time: Reward per env step (usually <= 0).
    """

    explore: float = 1.0
    collision: float = -0.01
    time: float = 0.0

    def __post_init__(self) -> None:
        for name in ("explore", "collision", "time"):
            value = getattr(self, name)
            check_value(_finite(value), f"reward.{name}", value, "a finite number")


GENERATOR_KINDS = ("maze", "rooms", "mixed")
#: Finest grid cell (m).
MIN_GRID_RESOLUTION = 0.001
#: Largest generated world side (m): :data:`~occgrid_env.worlds.MAX_WORLD_CELLS` cells of
#: the generator's 1 cm.
MAX_GENERATED_SIZE = math.isqrt(MAX_WORLD_CELLS) * 0.01


@dataclass(frozen=True)
class MoversConfig:
    """Things that move in the world (the paper's section 6); none by default.

    Boxes slide back and forth along paths of straight legs; doors are panels that close
    the world's doorways (and, where it has none, corridors) and open again. Both are laid
    out and driven by the env's RNG, so one seed gives one history; a mover whose next pose
    would come too close to the robot waits. See :mod:`occgrid_env.movers`.

    Attributes:
        boxes: Number of moving boxes.
        doors: Number of doors that open and close.
        box_size: Side of a moving (square, axis-aligned) box (m).
        box_speed: Speed of a box along its path (m/s).
        path_length: Length of a box's path, end to end, at most (m).
        path_legs: Straight legs of a box's path, at most.
        door_width_max: Widest gap a door spans (m); the narrowest is what the robot passes.
        door_thickness: Thickness of a door panel (m), at most the wall's around it.
        door_speed: Speed of a door's closing or opening edge (m/s).
        door_period: Mean time a door stays open, and stays closed (s).
        clearance: Gap kept between a mover's swept area and static obstacles, other
            movers and the robot's start (m).
    """

    boxes: int = 0
    doors: int = 0
    box_size: float = 0.05
    box_speed: float = 0.02
    path_length: float = 0.4
    path_legs: int = 2
    door_width_max: float = 0.3
    door_thickness: float = 0.02
    door_speed: float = 0.05
    door_period: float = 20.0
    clearance: float = 0.01

    def __post_init__(self) -> None:
        for name in ("boxes", "doors"):
            value = getattr(self, name)
            check_value(
                isinstance(value, int) and not isinstance(value, bool) and 0 <= value <= 100,
                f"world.movers.{name}",
                value,
                "an integer in [0, 100]",
            )
        check_value(
            isinstance(self.path_legs, int) and 1 <= self.path_legs <= 20,
            "world.movers.path_legs",
            self.path_legs,
            "an integer in [1, 20]",
        )
        for name in (
            "box_size",
            "box_speed",
            "path_length",
            "door_width_max",
            "door_thickness",
            "door_speed",
            "door_period",
        ):
            _finite_positive(f"world.movers.{name}", getattr(self, name))
        _finite_nonneg("world.movers.clearance", self.clearance)

    @property
    def any(self) -> bool:
        """Whether anything moves."""
        return self.boxes > 0 or self.doors > 0


@dataclass(frozen=True)
class WorldConfig:
    """Which world to load, or how to generate one.

    Attributes:
        name: A built-in world name, a path to a ROS map YAML, or ``"random"`` for a new
            procedural layout at every seeded reset.
        start_pose: ``[x, y, theta]`` or None to use the world's own start, else one drawn
            collision-free from the env's RNG.
        random_start: Draw the start pose from the env's RNG even if the world has one.
        kind: Generator kind for ``"random"``: maze, rooms or mixed.
        size: Side of a generated square world (m), at most :data:`MAX_GENERATED_SIZE`
            (20.48 m: 2048 x 2048 cells of 1 cm).
        corridor_width: Corridor / door width of a generated world (m).
        clutter: Amount of furniture and extra openings of a generated world, in [0, 1].
        movers: Moving boxes and doors added to the world, whichever it is.
    """

    name: str = "maze"
    start_pose: tuple[float, float, float] | None = None
    random_start: bool = False
    kind: str = "mixed"
    size: float = 1.0
    corridor_width: float = 0.15
    clutter: float = 0.3
    movers: MoversConfig = field(default_factory=MoversConfig)

    def __post_init__(self) -> None:
        check_value(
            isinstance(self.name, (str, os.PathLike)) and str(self.name) != "",
            "world.name",
            self.name,
            "a built-in world name, 'random' or a path to a ROS map YAML",
        )
        # A path is kept as its string, so the config stays plain YAML-ready data.
        object.__setattr__(self, "name", os.fspath(self.name))
        if self.start_pose is not None:
            pose = self.start_pose
            check_value(
                isinstance(pose, (tuple, list))
                and len(pose) == 3
                and all(_finite(v) for v in pose),
                "world.start_pose",
                pose,
                "[x, y, theta] of finite numbers, or null",
            )
            object.__setattr__(self, "start_pose", tuple(float(v) for v in pose))
        _flag("world.random_start", self.random_start)
        check_value(
            isinstance(self.kind, str) and self.kind in GENERATOR_KINDS,
            "world.kind",
            self.kind,
            f"one of {GENERATOR_KINDS}",
        )
        check_value(
            _finite(self.size) and 0 < self.size <= MAX_GENERATED_SIZE,
            "world.size",
            self.size,
            f"a side in m in (0, {MAX_GENERATED_SIZE:g}] (at most {MAX_WORLD_CELLS:,} cells "
            f"of 1 cm)",
        )
        _finite_positive("world.corridor_width", self.corridor_width)
        _probability("world.clutter", self.clutter)


@dataclass(frozen=True)
class EnvConfig:
    """Everything that defines an env instance.

    Attributes:
        world: World selection or generation.
        robot: Robot body, wheels and control rate.
        sonar: Sonar ring.
        odometry: Encoders and odometry errors.
        grid: Occupancy grid and inverse sensor model.
        reward: Reward term weights.
        coverage_target: Episode terminates when coverage reaches this fraction.
        observe_map: Add the whole belief grid as observation key ``map``.
        observe_local_map: Add an egocentric crop as observation key ``local_map``.
        local_map_size: Side of the ``local_map`` crop in cells (>= 36 for SB3's CNN).
        map_obs_size: Side of the ``map`` observation (the belief grid resampled to it).
        observe_ego_map: Add a coarse egocentric view as observation key ``ego_map``.
        ego_map_size: Side of the ``ego_map`` view in pixels (>= 36 for SB3's CNN).
        ego_map_pitch: Pixel side of ``ego_map`` (m), rounded to a whole number of grid cells;
            the default 64 x 5 cm view spans 3.2 m, so a 1.5 m world is in sight from anywhere.
        ego_map_frontier: Give ``ego_map`` a third channel: how much nearer to the belief's
            nearest frontier, along known free pixels, each pixel is than the robot (128 at
            the robot, 255 where no frontier is in reach; see
            :func:`occgrid_env.observations.frontier_distance_bytes`); needs
            ``observe_ego_map``.
    """

    world: WorldConfig = field(default_factory=WorldConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    sonar: SonarConfig = field(default_factory=SonarConfig)
    odometry: OdometryConfig = field(default_factory=OdometryConfig)
    grid: GridConfig = field(default_factory=GridConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    coverage_target: float = 0.99
    observe_map: bool = False
    observe_local_map: bool = False
    local_map_size: int = 64
    map_obs_size: int = 64
    observe_ego_map: bool = False
    ego_map_size: int = 64
    ego_map_pitch: float = 0.05
    ego_map_frontier: bool = False

    def __post_init__(self) -> None:
        for name, section in _SECTIONS.items():
            value = getattr(self, name)
            check_value(isinstance(value, section), name, value, f"a {section.__name__}")
        check_value(
            _finite(self.coverage_target) and 0 < self.coverage_target <= 1,
            "coverage_target",
            self.coverage_target,
            "in (0, 1]",
        )
        for name in ("observe_map", "observe_local_map", "observe_ego_map", "ego_map_frontier"):
            _flag(name, getattr(self, name))
        check_value(
            self.observe_ego_map or not self.ego_map_frontier,
            "ego_map_frontier",
            self.ego_map_frontier,
            "false unless observe_ego_map is true (it is a channel of ego_map)",
        )
        for name in ("local_map_size", "map_obs_size", "ego_map_size"):
            value = getattr(self, name)
            check_value(
                is_integer(value) and 36 <= value <= 512,
                name,
                value,
                "an integer in [36, 512] (SB3's CNN needs at least 36 x 36)",
            )
        check_value(
            _finite(self.ego_map_pitch) and self.ego_map_pitch >= 0.5 * self.grid.resolution,
            "ego_map_pitch",
            self.ego_map_pitch,
            f"a finite pixel side in m >= half the grid resolution ({0.5 * self.grid.resolution})",
        )
        check_value(
            self.grid.beam_max_half_width <= 2 * self.robot.radius,
            "grid.beam_max_half_width",
            self.grid.beam_max_half_width,
            f"<= the robot's width {2 * self.robot.radius} (the paper's bound)",
        )

    def to_dict(self) -> dict[str, Any]:
        """The configuration as plain nested dicts (YAML-ready)."""
        return dataclasses.asdict(self)


_T = TypeVar("_T")
_SECTIONS: dict[str, type] = {
    "world": WorldConfig,
    "robot": RobotConfig,
    "sonar": SonarConfig,
    "odometry": OdometryConfig,
    "grid": GridConfig,
    "reward": RewardConfig,
}

_PLURALS = {bool: "booleans", int: "integers", float: "numbers", str: "strings"}


def _is_dataclass_type(hint: Any) -> bool:
    return isinstance(hint, type) and dataclasses.is_dataclass(hint)


def _describe(hint: Any) -> str:
    """What a field annotation accepts, in words (for error messages)."""
    origin, args = get_origin(hint), get_args(hint)
    if hint is bool:
        return "true or false"
    if hint is int:
        return "an integer"
    if hint is float:
        return "a number"
    if hint is str:
        return "a string"
    if hint is type(None):
        return "null"
    if origin in (Union, types.UnionType):
        return " or ".join(_describe(a) for a in args)
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            if _is_dataclass_type(args[0]):
                return f"a list of {args[0].__name__} mappings"
            return f"a list of {_PLURALS.get(args[0]) or 'items: ' + _describe(args[0])}"
        return f"a list of {len(args)} {_PLURALS.get(args[0], 'items')}"
    if origin is not None and isinstance(origin, type) and issubclass(origin, Mapping):
        return "a mapping"
    if _is_dataclass_type(hint):
        return f"a mapping of {hint.__name__} keys"
    return str(hint)


def _matches(hint: Any, value: object) -> bool:
    """Whether ``value`` has the annotated type (a bool is never a number here)."""
    origin, args = get_origin(hint), get_args(hint)
    if hint is Any:
        return True
    if hint is bool:
        return isinstance(value, bool)
    if hint is int:
        return is_integer(value)
    if hint is float:
        return is_real(value)
    if hint is str:
        return isinstance(value, str)
    if hint is type(None):
        return value is None
    if origin in (Union, types.UnionType):
        return any(_matches(a, value) for a in args)
    if origin is tuple:
        if not isinstance(value, tuple):
            return False
        if len(args) == 2 and args[1] is Ellipsis:
            return all(_matches(args[0], v) for v in value)
        return len(value) == len(args) and all(
            _matches(a, v) for a, v in zip(args, value, strict=True)
        )
    if origin is not None and isinstance(origin, type) and issubclass(origin, Mapping):
        return isinstance(value, Mapping)
    if isinstance(hint, type):
        return isinstance(value, hint)
    return True  # an annotation this loader does not know: the dataclass's checks decide


def _strip_none(hint: Any) -> Any:
    """``X | None`` -> ``X``; anything else unchanged."""
    if get_origin(hint) in (Union, types.UnionType):
        rest = [a for a in get_args(hint) if a is not type(None)]
        if len(rest) == 1:
            return rest[0]
    return hint


def _coerce(hint: Any, value: Any) -> Any:
    """Convert YAML or numpy scalars to the field's plain type (int to float; list to tuple).

    Anything else passes unchanged to the dataclass, whose checks name the key and what is
    valid (a bool is never taken for a number).
    """
    plain = _strip_none(hint)
    if plain is float and is_real(value):
        return float(value)
    if plain is int and is_integer(value):
        return int(value)
    if isinstance(value, list):
        return tuple(value)
    return value


def _dataclass_item(hint: Any) -> type | None:
    """The element dataclass of a ``tuple[SomeDataclass, ...]`` field, else None."""
    plain = _strip_none(hint)
    args = get_args(plain)
    if get_origin(plain) is tuple and len(args) == 2 and args[1] is Ellipsis:
        if _is_dataclass_type(args[0]):
            return args[0]  # type: ignore[no-any-return]
    return None


def _check_types(
    hints: Mapping[str, Any], prefix: str, values: Mapping[str, Any], source: object = None
) -> None:
    """Raise a ConfigError naming the first field whose value has the wrong type."""
    for name in values:
        value = values[name] if source is None else getattr(source, name)
        key = f"{prefix}.{name}" if prefix else name
        check_value(_matches(hints[name], value), key, value, _describe(hints[name]))


def build_dataclass(
    cls: type[_T],
    values: Mapping[str, Any],
    *,
    prefix: str = "",
    base: _T | None = None,
    label: str = "config",
) -> _T:
    """Strictly build a (frozen) config dataclass from a nested mapping such as a YAML file.

    The one loader of the env's and the training's configs, so both report errors alike:

    - an unknown key is named by its full dotted path, with the valid keys of its section
      (``unknown config key sonar.nosie_std; valid keys in sonar: cone_angle, ...``);
    - a field that is itself a dataclass (a default dataclass value or a dataclass
      annotation) is built from a nested mapping, and a ``tuple[SomeDataclass, ...]`` field
      from a list of them, named ``key[i]``;
    - ints become floats where the field is a float, lists become tuples; a bool is never
      taken for a number;
    - the dataclass's own ``__post_init__`` checks reject impossible values (its message,
      the most specific, wins), then every given value is checked against the field's
      annotation, so a wrong type is named with the expected one even where the dataclass
      checks nothing (``ppo.ent_coef='x' is invalid: must be a number (got str)``).

    Args:
        cls: The dataclass to build.
        values: Its keys; missing ones keep their defaults (or ``base``'s values).
        prefix: The dotted path of ``values`` in the whole config ("" at the top).
        base: Values to start from instead of the defaults.
        label: What the config is called in messages (``"training config"``).

    Raises:
        ConfigError: naming the key of the first unknown key, missing required key, wrong
            type or impossible value.
    """
    where = prefix or label
    if not isinstance(values, Mapping):
        raise ConfigError(f"{where} must be a mapping, got {type(values).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(values) - set(fields), key=str)
    if unknown:
        key = f"{prefix}.{unknown[0]}" if prefix else str(unknown[0])
        section = f" in {prefix}" if prefix else ""
        raise ConfigError(
            f"unknown {label} key {key}; valid keys{section}: {', '.join(sorted(fields))}"
        )
    if base is None:
        required = [
            name
            for name, f in fields.items()
            if f.default is dataclasses.MISSING
            and f.default_factory is dataclasses.MISSING
            and name not in values
        ]
        if required:
            raise ConfigError(f"{where}: missing key {', '.join(required)}")
    hints = get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    for name, value in values.items():
        key = f"{prefix}.{name}" if prefix else name
        hint = hints[name]
        factory = fields[name].default_factory
        if base is not None:
            current = getattr(base, name)
        elif callable(factory):
            current = factory()
        else:
            current = fields[name].default
        item = _dataclass_item(hint)
        nested = type(current) if dataclasses.is_dataclass(current) else _strip_none(hint)
        if _is_dataclass_type(nested):
            if isinstance(value, nested):
                kwargs[name] = value
            else:
                start = current if dataclasses.is_dataclass(current) else None
                kwargs[name] = build_dataclass(nested, value, prefix=key, base=start, label=label)
        elif item is not None and isinstance(value, (list, tuple)):
            kwargs[name] = tuple(
                build_dataclass(item, v, prefix=f"{key}[{i}]", label=label)
                for i, v in enumerate(value)
            )
        else:
            kwargs[name] = _coerce(hint, value)
    try:
        if base is not None:
            built = dataclasses.replace(base, **kwargs)  # type: ignore[type-var]
        else:
            built = cls(**kwargs)
    except TypeError as exc:  # a value of the wrong type deep in a check
        _check_types(hints, prefix, kwargs)
        raise ConfigError(f"{where}: {exc}") from exc
    _check_types(hints, prefix, kwargs, built)
    return built


def load_yaml(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a YAML config file into a dict, with the file named in every error."""
    try:
        with open(path, encoding="utf-8") as fh:
            data = parse_yaml(fh)
    except FileNotFoundError:
        raise ConfigError(f"config file {os.fspath(path)!r} does not exist") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"config file {os.fspath(path)!r} is not valid YAML: {exc}") from exc
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"config file {os.fspath(path)!r} must hold a mapping at the top level")
    return data


def merge_mappings(base: Mapping[str, Any], override: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``override`` merged in, section by section (neither is changed).

    A mapping in ``override`` is merged into the same key's mapping in ``base``; any other
    value replaces the key's.
    """
    merged = dict(base)
    for key, value in override.items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
            merged[key] = merge_mappings(merged[key], value)
        else:
            merged[key] = value
    return merged


def parse_assignments(
    items: Sequence[str], option: str = "--set", example: str = "sonar.noise_std=0"
) -> dict[str, Any]:
    """``["sonar.noise_std=0", "grid.eps=0.3"]`` -> nested overrides, values parsed as YAML.

    The ``KEY=VALUE`` arguments of ``occgrid-train --set`` and ``occgrid-bench --env``; the
    keys are checked where the overrides are used (by :func:`build_dataclass`).

    Args:
        items: ``DOTTED.KEY=VALUE`` strings.
        option: The command-line option they came from (named in errors).
        example: An example assignment for the error message.

    Raises:
        ConfigError: For an item that is not ``KEY=VALUE`` or whose value is not YAML.
    """
    overrides: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        parts = key.split(".")
        if not sep or not all(parts):
            raise ConfigError(f"{option} {item!r} must look like KEY=VALUE (e.g. {example})")
        try:
            value = parse_yaml(raw)
        except yaml.YAMLError as exc:
            raise ConfigError(f"{option} {item!r}: the value is not valid YAML: {exc}") from exc
        node = overrides
        for part in parts[:-1]:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ConfigError(f"{option} {item!r}: {part} was set to a value before")
            node = child
        node[parts[-1]] = value
    return overrides


def make_config(
    config: EnvConfig | Mapping[str, Any] | str | os.PathLike[str] | None = None,
    *,
    default_world: str | None = None,
    defaults: Mapping[str, Any] | None = None,
    **overrides: Any,
) -> EnvConfig:
    """Build an :class:`EnvConfig` from a config object, mapping or YAML path plus overrides.

    Overrides use the same nested layout (``sonar={"noise_std": 0.0}``); a section may also be
    given as a ready dataclass (``odometry=OdometryConfig.ideal()``) and ``world`` as a
    plain name (``world="office"``).

    ``default_world`` is the world name used unless the config or overrides name one (the
    registered ids use it, so ``world={"size": 1.5}`` keeps the id's world). ``defaults``
    is a nested mapping applied the same way, under the config and overrides
    (``OccGrid-Dynamic-v0`` sets its movers with it, so ``world="maze"`` keeps them).

    Raises:
        ConfigError: on an unknown key or an impossible value, naming the key.
    """
    if isinstance(config, EnvConfig):
        base = config
    elif default_world is not None:
        base = EnvConfig(world=WorldConfig(name=default_world))
    else:
        base = EnvConfig()
    if defaults and not isinstance(config, EnvConfig):
        base = build_dataclass(EnvConfig, defaults, base=base)
    values: dict[str, Any] = {}
    if isinstance(config, (str, os.PathLike)):
        values = load_yaml(config)
    elif isinstance(config, Mapping):
        values = dict(config)
    elif config is not None and not isinstance(config, EnvConfig):
        raise ConfigError(
            f"config must be an EnvConfig, a mapping or a YAML path, got {type(config).__name__}"
        )
    plain: dict[str, Any] = {}
    for key, value in overrides.items():
        if key == "world" and isinstance(value, (str, os.PathLike)):
            value = {"name": os.fspath(value)}
        if isinstance(value, tuple(_SECTIONS.values())):
            base = dataclasses.replace(base, **{key: value})  # type: ignore[arg-type]
            continue
        plain[key] = value
    if isinstance(values.get("world"), (str, os.PathLike)):
        values["world"] = {"name": os.fspath(values["world"])}
    values = merge_mappings(values, plain)
    return build_dataclass(EnvConfig, values, base=base)

"""The Gymnasium environment: composes world, physics, wheels, sonar, odometry and the grid."""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping, Sequence
from numbers import Real
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from occgrid_env.config import ConfigError, EnvConfig, make_config
from occgrid_env.mapping import MAX_GRID_CELLS, BeamModel, OccupancyGrid
from occgrid_env.metrics import MAP_TOLERANCE, GroundTruth, MapAccuracy, map_accuracy
from occgrid_env.movers import MoverSet, robot_margin
from occgrid_env.observations import map_observers
from occgrid_env.odometry import DeadReckoning
from occgrid_env.physics import PhysicsWorld
from occgrid_env.robot import DifferentialDrive
from occgrid_env.sonar import SonarRing
from occgrid_env.worlds import World, generate_world, load_world

__all__ = ["OccGridEnv"]


def _border(
    bounds: tuple[float, float, float, float], thickness: float = 0.05
) -> list[tuple[float, float, float, float]]:
    """Four walls just outside a map's bounds (m), overlapping at the corners.

    A ROS map's free space may reach the image edge. The world's geometry (clearance,
    reachable space, start poses) counts the outside of the map as occupied, so the physics
    and the sonar must too: without these walls the robot drives off such a map.
    """
    xmin, ymin, xmax, ymax = bounds
    t = thickness
    return [
        (xmin - t, ymin - t, xmax + t, ymin),
        (xmin - t, ymax, xmax + t, ymax + t),
        (xmin - t, ymin, xmin, ymax),
        (xmax, ymin, xmax + t, ymax),
    ]


#: The keys ``reset(options=...)`` accepts.
RESET_OPTIONS: tuple[str, ...] = ("start_pose",)


def _start_pose_option(value: Any) -> tuple[float, float, float]:
    """``options["start_pose"]`` as three finite floats, or a ValueError saying what is valid."""
    what = "options['start_pose']=" + " ".join(repr(value).split())  # on one line
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise ValueError(f"{what} must be a sequence [x, y, theta] (m, m, rad)")
    values = list(value)
    if len(values) != 3 or (isinstance(value, np.ndarray) and value.ndim != 1):
        raise ValueError(f"{what} must be a flat [x, y, theta] (m, m, rad) of 3 numbers")
    if not all(
        isinstance(v, Real) and not isinstance(v, (bool, np.bool_)) and math.isfinite(v)
        for v in values
    ):
        raise ValueError(f"{what} must hold 3 finite numbers [x, y, theta] (m, m, rad)")
    return float(values[0]), float(values[1]), float(values[2])


#: The env option that adds each map image to the observation.
MAP_OBSERVATION_FLAGS: dict[str, str] = {
    "map": "observe_map",
    "local_map": "observe_local_map",
    "ego_map": "observe_ego_map",
}


class OccGridEnv(gym.Env[dict[str, np.ndarray], np.ndarray]):
    """Exploration with a Khepera-like robot that maps with sonar and dead reckoning.

    ## Description
    A 55 mm differential-drive disc with 24 sonars (15 cm range) and noisy wheel odometry
    explores a 2-D world simulated with Pymunk. The env builds the paper's occupancy grid
    (inverse sensor model, Bayes rule eq. (1), decay gamma) from the *estimated* pose, as a
    real robot must, and rewards newly explored cells. The grid is at ``env.unwrapped.grid``.

    ## Action Space
    ``Box(-1, 1, (2,), float32)``: left and right wheel speeds as fractions of
    ``robot.max_speed``. NaN or infinite actions raise ``ValueError``; finite values outside
    [-1, 1] are clipped.

    ## Observation Space
    A ``Dict``:

    | key | shape | dtype | meaning |
    |-----|-------|-------|---------|
    | ``sonar`` | (n_beams,) | float32 | range per beam from the body (m); max_range: no echo |
    | ``odometry`` | (6,) | float32 | estimated x, y, theta and its last increment dx, dy, dth |
    | ``map`` | (3, S, S) | uint8 | if ``observe_map``: occupancy, explored, robot |
    | ``local_map`` | (2, L, L) | uint8 | if ``observe_local_map``: egocentric, heading up |
    | ``ego_map`` | (2, E, E) | uint8 | if ``observe_ego_map``: the same, coarser and wider |
    |             | (3, E, E) |       | with ``ego_map_frontier``: + path to the frontier |

    ## Rewards
    Named terms, weighted by the ``reward`` config and reported in ``info["rewards"]``:
    ``explore`` (reachable free cells newly explored, divided by their number, so a whole
    episode sums to its final coverage, at most 1; counted from the sensing at the true pose,
    since belief cells would also pay for odometry drifting through a wall the robot pushes
    against), ``collision`` (per new contact), ``time`` (per step).

    ## Moving obstacles
    ``world.movers`` adds boxes that slide along paths and doors that open and close to any
    world (:mod:`occgrid_env.movers`), laid out and driven by the env's RNG; they wait rather
    than touch the robot, the sonar sees them, and coverage then counts the static reachable
    free space without any mover's swept area. ``env.unwrapped.movers`` holds them.

    ## Starting State
    The world's start pose, ``world.start_pose`` if given, else (or with
    ``world.random_start``) a collision-free pose drawn from the env's RNG;
    ``reset(options={"start_pose": [x, y, theta]})`` overrides it for one episode. The
    estimate starts at the true start pose.

    ## Episode End
    Terminated when ``info["coverage"]`` reaches ``coverage_target``; truncated by the
    registration's ``max_episode_steps``.

    ## Info
    ``true_pose``, ``estimated_pose``, ``coverage`` (of the reachable free space, from the
    grid the true pose would have built), ``coverage_belief`` (the same, from the belief
    grid), ``new_cells``, ``collisions``, ``in_contact``, ``sim_time`` (s), ``rewards``.

    ## Arguments
    ``config``: an :class:`EnvConfig`, a mapping or a YAML path; ``default_world``: the
    world used unless the config names one (set by each registered id); ``defaults``: a
    nested mapping of options under the config and overrides (``OccGrid-Dynamic-v0``'s
    movers); ``render_mode``:
    ``"rgb_array"`` or ``"human"``; any other keyword overrides a config section
    (``world="office"``, ``sonar={"noise_std": 0.0}``, ``coverage_target=0.9``). Unknown
    keys raise :class:`~occgrid_env.config.ConfigError`. ``world`` may also be a ready
    :class:`~occgrid_env.worlds.World` (a generated layout, a map built in code): the env uses
    it as it is and ``config.world.name`` records its name; ``world="random"`` (with
    ``kind``, ``size``, ``corridor_width``, ``clutter``) generates a new layout at every reset.

    ## Example
    >>> import gymnasium as gym, occgrid_env
    >>> env = gym.make("OccGrid-Tiny-v0")
    >>> obs, info = env.reset(seed=0)
    >>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

    ## Copying
    ``copy.deepcopy(env)`` and ``pickle`` work before reset, after it and mid-episode. A copy
    carries the whole state: the Pymunk space (bodies, shapes and the cached contacts with
    their accumulated impulses, through Pymunk's own pickling), the RNG, the grids, the
    odometry and the counters, and is independent of the original. Given the same actions it
    then steps exactly like the original (tested bit for bit) while the robot touches at
    most one wall at a time. Copied while touching two at once (a corner), the copy may
    differ from the original by rounding: Chipmunk solves the two contacts in an order set
    by its broad-phase history, which no copy carries (measured once: 8.5e-8 m after one
    step, back to exactly 0 within 100 steps; not guaranteed to vanish). A pickle loads only
    under the Pymunk version that wrote it (Pymunk checks this).

    ## Version History
    * v0: initial release.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(
        self,
        config: EnvConfig | Mapping[str, Any] | str | os.PathLike[str] | None = None,
        render_mode: str | None = None,
        default_world: str | None = None,
        defaults: Mapping[str, Any] | None = None,
        **overrides: Any,
    ) -> None:
        given_world: World | None = None
        if isinstance(overrides.get("world"), World):
            # A ready World (e.g. a generated layout): the config keeps only its name.
            given_world = overrides.pop("world")
            overrides["world"] = {"name": given_world.name}
        self.config = make_config(
            config, default_world=default_world, defaults=defaults, **overrides
        )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode={render_mode!r} is invalid: must be one of "
                f"{self.metadata['render_modes']} or None"
            )
        self.render_mode = render_mode
        cfg = self.config
        self._random_worlds = given_world is None and str(cfg.world.name) == "random"
        self._fixed_world: World | None = given_world
        if not self._random_worlds:
            if self._fixed_world is None:
                self._fixed_world = load_world(cfg.world.name)
            self._fixed_world.validate_start(cfg.robot.radius)
        # Fail now, naming the keys, rather than at reset for want of memory.
        size = cfg.world.size
        bounds = self._fixed_world.bounds if self._fixed_world else (0.0, 0.0, size, size)
        (rows, cols), _ = OccupancyGrid.covering_shape(bounds, cfg.grid)
        if rows * cols > MAX_GRID_CELLS:
            raise ConfigError(
                f"grid.resolution={cfg.grid.resolution} with grid.margin={cfg.grid.margin} "
                f"over this {bounds[2] - bounds[0]:g} m x {bounds[3] - bounds[1]:g} m world "
                f"makes {rows} x {cols} = {rows * cols:,} cells; at most {MAX_GRID_CELLS:,} "
                f"(4096 x 4096) are supported: use a coarser resolution or a smaller margin"
            )

        self.sonar = SonarRing(cfg.sonar, cfg.robot.radius)
        self.drive = DifferentialDrive(cfg.robot, cfg.odometry)
        self.odometry = DeadReckoning(cfg.robot.wheel_radius, cfg.robot.axle_length)
        self.beam_model = BeamModel(
            self.sonar.angles, cfg.robot.radius, cfg.sonar.max_range, cfg.grid
        )
        observers = map_observers(cfg)
        self._local_map = observers["local_map"]
        self._global_map = observers["map"]
        self._ego_map = observers["ego_map"]
        # The map images this env observes, in the observation's key order.
        wanted = {"map": cfg.observe_map, "local_map": cfg.observe_local_map}
        wanted["ego_map"] = cfg.observe_ego_map
        self._map_views = tuple((key, observers[key]) for key, on in wanted.items() if on)

        self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        obs_spaces: dict[str, spaces.Space[Any]] = {
            "sonar": spaces.Box(0.0, cfg.sonar.max_range, (cfg.sonar.n_beams,), np.float32),
            # Finite bounds (checkers reject infinite ones): 1 km, and wrapped angles.
            "odometry": spaces.Box(
                np.array([-1e3, -1e3, -math.pi, -1e3, -1e3, -math.pi], np.float32),
                np.array([1e3, 1e3, math.pi, 1e3, 1e3, math.pi], np.float32),
                dtype=np.float32,
            ),
        }
        if cfg.observe_map:
            obs_spaces["map"] = self._global_map.space()
        if cfg.observe_local_map:
            obs_spaces["local_map"] = self._local_map.space()
        if cfg.observe_ego_map:
            obs_spaces["ego_map"] = self._ego_map.space()
        self.observation_space = spaces.Dict(obs_spaces)  # type: ignore[assignment]

        # Set by reset().
        self.world: World
        self.physics: PhysicsWorld
        self.grid: OccupancyGrid
        self.true_pose_explored: OccupancyGrid
        self.truth: GroundTruth
        self.movers: MoverSet | None = None
        self._truth_key: tuple[Any, ...] | None = None
        self.last_ranges = np.zeros(cfg.sonar.n_beams, dtype=np.float32)
        self.true_trajectory: list[tuple[float, float]] = []
        self.estimated_trajectory: list[tuple[float, float]] = []
        self.sim_time = 0.0
        self.steps = 0
        self.collisions = 0
        self._renderer: Any = None
        # Shapes of what step() returns when told to skip its observation.
        self._placeholder: list[tuple[str, tuple[int, ...], np.dtype[Any]]] = [
            (key, space.shape, space.dtype)
            for key, space in obs_spaces.items()
            if isinstance(space, spaces.Box)
        ]
        self._placeholder_of = {key: (shape, dtype) for key, shape, dtype in self._placeholder}
        # The keys the next step returns as placeholders (skip_next_observation).
        self._skip_observation: frozenset[str] = frozenset()

    # ------------------------------------------------------------------ reset

    def _choose_world(self) -> World:
        if self._fixed_world is not None:
            return self._fixed_world
        w = self.config.world
        return generate_world(
            self.np_random,
            kind=w.kind,
            size=w.size,
            corridor_width=w.corridor_width,
            clutter=w.clutter,
            robot_radius=self.config.robot.radius,
        )

    def _choose_start(self, world: World) -> tuple[float, float, float]:
        w, radius = self.config.world, self.config.robot.radius
        if w.start_pose is not None:
            if not world.is_pose_free(w.start_pose[0], w.start_pose[1], radius):
                raise ValueError(
                    f"world.start_pose={list(w.start_pose)} is not collision-free in world "
                    f"{world.name!r} for a robot of radius {radius} m"
                )
            return w.start_pose
        if world.start_pose is not None and not w.random_start:
            return world.start_pose
        # A little clearance keeps the first step from starting in contact.
        return world.sample_free_pose(self.np_random, radius, clearance=0.005)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start a new episode: rebuild the physics, zero the grid, take the first scan.

        Args:
            seed: Seeds the env's RNG (world generation, start pose, noise).
            options: ``{"start_pose": [x, y, theta]}`` overrides the start for this episode
                (m, m, rad; the robot's disc must be free of obstacles and inside the map).

        Raises:
            ValueError: For an unknown option key (the valid ones are :data:`RESET_OPTIONS`)
                or a start pose that is not 3 finite numbers or not collision-free. Nothing
                of the episode under way is changed then: it can go on stepping.
        """
        if options is not None and not isinstance(options, Mapping):
            raise ValueError(
                f"reset options must be a dict with keys from {list(RESET_OPTIONS)}, "
                f"got {type(options).__name__} {options!r}"
            )
        options = dict(options or {})
        unknown = sorted(set(options) - set(RESET_OPTIONS), key=str)
        if unknown:
            raise ValueError(
                f"unknown reset option {unknown[0]!r}; valid options: {', '.join(RESET_OPTIONS)}"
            )
        requested = _start_pose_option(options["start_pose"]) if "start_pose" in options else None
        # A start that turns out impossible must leave the episode under way as it was,
        # its random stream included.
        rng_before = (self._np_random, self._np_random_seed)
        rng_state = None if self._np_random is None else self._np_random.bit_generator.state
        super().reset(seed=seed)
        self._skip_observation = frozenset()
        cfg = self.config
        try:
            world = self._choose_world()
            if requested is not None:
                if not world.is_pose_free(requested[0], requested[1], cfg.robot.radius):
                    raise ValueError(
                        f"options['start_pose']={options['start_pose']!r} must be a "
                        f"collision-free [x, y, theta] in world {world.name!r} (bounds "
                        f"{world.bounds} m) for a robot of radius {cfg.robot.radius} m"
                    )
                start_pose = requested
            else:
                start_pose = self._choose_start(world)
        except ValueError:
            self._np_random, self._np_random_seed = rng_before
            if self._np_random is not None and rng_state is not None:
                self._np_random.bit_generator.state = rng_state
            raise
        self.world = world

        # A fresh space every episode: pymunk caches contact impulses across steps.
        self.physics = PhysicsWorld(
            # The map's outside is a wall, as the world's geometry counts it: open edges stop.
            world.rectangles() + _border(world.bounds),
            cfg.robot.radius,
            cfg.robot.mass,
            start_pose,
            contact_skin=cfg.robot.contact_skin,
        )
        self.movers = None
        if cfg.world.movers.any:
            # Their own generator, spawned from the env's: the movers' history per seed does
            # not depend on how many noise draws the sonar and wheels made.
            rng = np.random.default_rng(int(self.np_random.integers(2**63)))
            margin = robot_margin(cfg.robot.max_speed, cfg.robot.control_dt, cfg.robot.contact_skin)
            self.movers = MoverSet(
                world, cfg.world.movers, rng, start_pose[:2], cfg.robot.radius, margin
            )
            self.movers.attach(self.physics)
        self.drive.reset()
        self.odometry.reset(start_pose)
        bounds = world.bounds
        self.grid = OccupancyGrid.covering(bounds, cfg.grid)
        self.true_pose_explored = OccupancyGrid.covering(bounds, cfg.grid)
        swept = None if self.movers is None else self.movers.swept
        key = (world, start_pose[:2], None if swept is None else swept.tobytes())
        if self._truth_key is None or self._truth_key[0] is not world or self._truth_key != key:
            self.truth = GroundTruth(
                world, self.grid, cfg.robot.radius, start_pose[:2], excluded=swept
            )
            self._truth_key = key
        self._explore_scale = 1.0 / self.truth.n_reachable

        self.sim_time = 0.0
        self.steps = 0
        self.collisions = 0
        self._covered = self._covered_belief = self._newly_covered = 0
        self.physics.contact_begins = 0
        self.true_trajectory = [start_pose[:2]]
        self.estimated_trajectory = [start_pose[:2]]
        new_cells = self._sense()
        info = self._info(new_cells, {"explore": 0.0, "collision": 0.0, "time": 0.0})
        if self.render_mode == "human":
            self.render()
        return self._observation(), info

    # ------------------------------------------------------------------- step

    def _sense(self, fractions: np.ndarray | None = None) -> int:
        """One sonar scan into the belief grid (estimated pose) and the true-pose mask.

        Args:
            fractions: Each ray's hit fraction when the rays were already cast (the vector
                env casts all its robots' rays in one call); None casts them here.
        """
        return self._integrate_scan(self._read_scan(fractions))

    def _integrate_scan(self, ranges: np.ndarray) -> int:
        """:meth:`_sense` after :meth:`_read_scan`: the grid updates and their counts."""
        x, y, theta = self.odometry.pose.tolist()
        reachable = self.truth.reachable
        model = self.beam_model
        new_cells, covered_belief = model.scan_into(
            self.grid, (x, y, theta), ranges, True, reachable
        )
        _, newly_covered = model.scan_into(
            self.true_pose_explored, self.physics.pose, ranges, False, reachable
        )
        return self._count_scan(new_cells, covered_belief, newly_covered)

    def _read_scan(self, fractions: np.ndarray | None) -> np.ndarray:
        """:meth:`_sense` up to the grid updates: the scan (kept as ``last_ranges``), then
        the decay of the belief grid."""
        if fractions is None:
            ranges = self.sonar.read(self.physics, self.np_random)
        else:
            ranges = self.sonar.read_fractions(fractions, self.np_random)
        self.last_ranges = ranges
        self.grid.decay()
        return ranges

    def _count_scan(self, new_cells: int, covered_belief: int, newly_covered: int) -> int:
        """:meth:`_sense` after the grid updates: coverage counted incrementally from the
        newly explored reachable cells only (belief grid and true-pose mask)."""
        self._newly_covered = newly_covered
        self._covered += newly_covered
        self._covered_belief += covered_belief
        return new_cells

    def step(
        self, action: np.ndarray
    ) -> tuple[dict[str, np.ndarray], SupportsFloat, bool, bool, dict[str, Any]]:
        """Drive the wheels for ``robot.control_dt`` seconds, sense, map and score.

        ``action`` is the wheel speeds (left, right) as fractions of the maximum; finite
        values outside [-1, 1] are clipped (as the action space's bounds), NaN, infinity or
        another shape raise ``ValueError``.
        """
        skip_observation, self._skip_observation = self._skip_observation, frozenset()
        a = np.asarray(action)
        left, right = a.tolist() if a.shape == (2,) else (math.nan, math.nan)
        if not (math.isfinite(left) and math.isfinite(right)):
            raise ValueError(
                "action must be 2 finite wheel speeds (left, right; clipped to [-1, 1]), "
                f"got {action!r}"
            )
        new_contacts = self._move(left, right)
        new_cells = self._sense()
        reward, terminated, info = self._score(new_contacts, new_cells)
        if self.render_mode == "human":
            self.render()
        obs: dict[str, np.ndarray]
        if len(skip_observation) == len(self._placeholder):
            obs = {key: self._zeros(key) for key, _, _ in self._placeholder}
        elif skip_observation:
            obs = self._observation(skip_observation)
        else:
            obs = self._observation()
        return obs, reward, terminated, False, info

    # The step in parts, shared with occgrid_env.vector (which casts the rays of all its robots
    # between _move and _sense in one call).

    def _move(self, left: float, right: float) -> int:
        """Drive the wheels (finite speeds, clipped to [-1, 1]); returns the new contacts."""
        cfg = self.config
        wheels = (min(max(left, -1.0), 1.0), min(max(right, -1.0), 1.0))
        forward, turn, encoder_increment = self.drive.command(wheels, self.np_random)
        contacts_before = self.physics.contact_begins
        if self.movers is not None:  # placed for the whole step, clear of the robot
            self.movers.step(self.physics.pose[:2], cfg.robot.control_dt)
        self.physics.step(forward, turn, cfg.robot.control_dt, cfg.robot.physics_substeps)
        new_contacts = self.physics.contact_begins - contacts_before
        self.collisions += new_contacts
        self.odometry.update(encoder_increment)
        self.steps += 1
        self.sim_time = self.steps * cfg.robot.control_dt
        return new_contacts

    def _score(self, new_contacts: int, new_cells: int) -> tuple[float, bool, dict[str, Any]]:
        """After the scan: trajectories, reward, termination and info."""
        cfg = self.config
        true_pose = self.physics.pose
        self.true_trajectory.append(true_pose[:2])
        self.estimated_trajectory.append(
            (float(self.odometry.pose[0]), float(self.odometry.pose[1]))
        )

        weights = cfg.reward
        rewards = {
            # Newly sensed reachable cells (from the true pose): the belief grid's own count
            # would also pay for odometry sliding through a wall the robot pushes against.
            "explore": weights.explore * self._newly_covered * self._explore_scale,
            "collision": weights.collision * new_contacts,
            "time": weights.time,
        }
        info = self._info(new_cells, rewards)
        terminated = bool(info["coverage"] >= cfg.coverage_target)
        return float(sum(rewards.values())), terminated, info

    # ---------------------------------------------------------- observe/info

    def skip_next_observation(self, keys: Iterable[str] | None = None) -> None:
        """Let the next :meth:`step` return placeholders instead of (part of) its observation.

        For callers that will not read the next observation, or some of its keys: wrappers
        that throw away the observations of all but the last of several steps
        (``agents.ppo.ActionRepeat``), or the benchmark for an explorer that holds its
        action (:meth:`agents.base.Explorer.unused_observation_keys`). The map images are
        the costliest part of a step. A placeholder holds zeros of the key's shape (inside
        the observation space); everything else about the step (the grid, the reward,
        ``info``) is as always, and :meth:`observe` still gives the observation of the
        current state.

        Args:
            keys: The observation keys to skip; None: all of them.

        Raises:
            ValueError: if a key is not one of this env's observation keys.
        """
        valid = [key for key, _, _ in self._placeholder]
        if keys is None:
            self._skip_observation = frozenset(valid)
            return
        chosen = frozenset(keys) if not isinstance(keys, str) else frozenset([keys])
        unknown = sorted(chosen.difference(valid))
        if unknown:
            raise ValueError(
                f"skip_next_observation: unknown observation key(s) {unknown}; this env's keys "
                f"are {valid}"
            )
        self._skip_observation = chosen

    def observe(self) -> dict[str, np.ndarray]:
        """The observation of the current state (what the last step or reset returned)."""
        return self._observation()

    def _observation(self, skip: frozenset[str] = frozenset()) -> dict[str, np.ndarray]:
        """The observation; keys in ``skip`` hold fresh zeros (nothing shared across steps)."""
        pose = self.odometry.pose
        obs: dict[str, np.ndarray] = {}
        obs["sonar"] = self.last_ranges
        increment = self.odometry.last_increment
        obs["odometry"] = np.concatenate([pose, increment]).astype(np.float32)
        for key, view in self._map_views:
            obs[key] = self._zeros(key) if key in skip else view.observe(self.grid, pose)
        for key in skip.intersection(("sonar", "odometry")):
            obs[key] = self._zeros(key)
        return obs

    def _zeros(self, key: str) -> np.ndarray:
        shape, dtype = self._placeholder_of[key]
        return np.zeros(shape, dtype)

    def _info(self, new_cells: int, rewards: dict[str, float]) -> dict[str, Any]:
        true_pose = self.physics.pose
        return {
            "true_pose": np.array(true_pose),
            "estimated_pose": self.odometry.pose.copy(),
            "coverage": self._covered / self.truth.n_reachable,
            "coverage_belief": self._covered_belief / self.truth.n_reachable,
            "new_cells": new_cells,
            "collisions": self.collisions,
            "in_contact": self.physics.in_contact(),
            "sim_time": self.sim_time,
            "rewards": rewards,
        }

    def map_accuracy(
        self, grid: OccupancyGrid | None = None, tolerance: float = MAP_TOLERANCE
    ) -> MapAccuracy:
        """Score a belief grid against this episode's true world (for evaluation only).

        Args:
            grid: The grid to score, on the env grid's lattice (an explorer's own map, say);
                the env's belief grid if None.
            tolerance: Distance (m) within which a belief wall counts as on a true one.

        Returns:
            :func:`occgrid_env.metrics.map_accuracy` with the recall over the true boundary
            cells the sonar covered from the true pose.
        """
        return map_accuracy(
            self.grid if grid is None else grid,
            self.truth,
            tolerance,
            sensed=self.true_pose_explored.explored,
        )

    # ----------------------------------------------------------------- render

    def render(self) -> np.ndarray | None:
        """An RGB frame (``rgb_array``) or a window update (``human``)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode=...")
            return None
        from occgrid_env.render import Renderer

        if self._renderer is None:
            self._renderer = Renderer(self.render_mode)
        frame = self._renderer.draw(self)
        return frame if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        """Close the window, if any."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

"""The explorer interface and the registry behind ``make_explorer``.

An explorer is built for the env it will act in, reads the observations and the robot's own
belief grid (``env.unwrapped.grid``) and never the true world. Each step it returns an action
in the env's action space: two wheel speeds in [-1, 1].

An explorer is named by a registered name (:data:`EXPLORERS`, :func:`register_explorer`), by
an entry point of the group ``occgrid.explorers`` in an installed package
(``[project.entry-points."occgrid.explorers"] mine = "mypkg.explore:MyExplorer"``), or
directly as ``module:Class`` (``mypkg.explore:MyExplorer``).
"""

from __future__ import annotations

import importlib
import importlib.metadata
import re
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from occgrid_env.env import OccGridEnv
from occgrid_env.mapping import OccupancyGrid

__all__ = [
    "ENTRY_POINT_GROUP",
    "EXPLORERS",
    "Explorer",
    "explorer_class",
    "make_explorer",
    "register_explorer",
    "split_explorer_name",
]


class Explorer:
    """Base class of all explorers.

    Args:
        env: The env the explorer acts in (any wrapper of an :class:`OccGridEnv`).

    Subclasses override :meth:`act` and, if they keep state, :meth:`reset`.
    """

    name = "explorer"

    #: Rough CPU time per env step against the value-iteration explorer's (1.0). Only the
    #: order of a benchmark sweep's runs depends on it: the costliest start first, so the
    #: workers end about together rather than one waiting for the other's long last run
    #: (longest-processing-time-first scheduling). Measured per step (env included) in the
    #: default sweep: value iteration 1.2-1.7 ms, the frontier explorer 1.4-1.8, the wheel
    #: policy 2.2-2.6, the random walk and the wall follower 0.30-0.34.
    relative_cost: float = 1.0

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        unwrapped = env.unwrapped
        if not isinstance(unwrapped, OccGridEnv):
            raise TypeError(f"explorers act in occgrid_env envs, got {type(unwrapped).__name__}")
        self._env = unwrapped
        self.action_space = env.action_space
        self.rng = np.random.default_rng()

    # What an explorer may read: the robot's own knowledge, never the true world.
    @property
    def grid(self) -> OccupancyGrid:
        """The robot's belief grid (built from the estimated pose)."""
        return self._env.grid

    #: The explorer's own mapper (:class:`agents.localization.OwnMapper`: ``grid``,
    #: ``pose``), when it draws a map of its own apart from :attr:`grid`; None here.
    mapper: Any = None

    @property
    def own_map(self) -> OccupancyGrid | None:
        """The map the explorer builds itself, if it keeps one apart from :attr:`grid`.

        Its :attr:`mapper`'s grid, None without one (the explorer plans on the env's grid).
        The benchmark scores it.
        """
        return self.mapper.grid if self.mapper is not None else None

    @property
    def own_pose(self) -> np.ndarray | None:
        """The pose ``(x, y, theta)`` the explorer's own map placed its last scan at, if it
        keeps one (None otherwise); the benchmark compares it with the true pose."""
        if self.mapper is None or self.mapper.pose is None:
            return None
        return np.array(self.mapper.pose[:3], dtype=np.float64)

    @property
    def robot_radius(self) -> float:
        """The robot's own radius (m), a known design parameter."""
        return self._env.config.robot.radius

    @property
    def sonar_angles(self) -> np.ndarray:
        """Directions of the sonars relative to the heading (rad)."""
        return self._env.sonar.angles

    @property
    def max_range(self) -> float:
        """Sonar range (m); a reading of it means no echo."""
        return self._env.config.sonar.max_range

    @property
    def control_dt(self) -> float:
        """Seconds per env step."""
        return self._env.config.robot.control_dt

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode; seeds the explorer's own randomness."""
        self.rng = np.random.default_rng(seed)

    def act(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        """The wheel speeds (left, right) in [-1, 1] for this observation."""
        raise NotImplementedError

    def unused_observation_keys(self) -> tuple[str, ...]:
        """Observation keys the next :meth:`act` will not read; none here.

        Whoever steps the env may skip computing them
        (``env.unwrapped.skip_next_observation(keys)``), as the benchmark does: e.g. the map
        images of the steps a policy holds its action.
        """
        return ()


ExplorerFactory = Callable[..., Explorer]

# name -> "module:Class", imported on demand so that e.g. torch loads only for "ppo".
EXPLORERS: dict[str, str] = {}


def register_explorer(name: str, target: str) -> None:
    """Make ``make_explorer(name, ...)`` build ``target`` ("package.module:Class")."""
    EXPLORERS[name] = target


#: Entry-point group through which installed packages offer explorers.
ENTRY_POINT_GROUP = "occgrid.explorers"
_TARGET = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_]\w*$")


def _entry_points() -> dict[str, str]:
    return {ep.name: ep.value for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)}


def split_explorer_name(name: str) -> tuple[str, str]:
    """``(target, path)`` of an explorer name: ``"module:Class"`` and the ``:PATH`` part.

    ``name`` is ``NAME[:PATH]`` with ``NAME`` registered or an entry point, or
    ``module:Class[:PATH]``.

    Raises:
        ValueError: For a name that is none of these, listing the valid forms.
    """
    base, _, rest = name.partition(":")
    if base in EXPLORERS:
        return EXPLORERS[base], rest
    entry = _entry_points().get(base)
    if entry is not None:
        return entry, rest
    head, _, path = rest.partition(":")
    if _TARGET.match(f"{base}:{head}"):
        return f"{base}:{head}", path
    names = sorted({*EXPLORERS, *_entry_points()})
    raise ValueError(
        f"unknown explorer {name!r}; valid names: {', '.join(names)}, or module:Class "
        f"(an Explorer subclass), optionally followed by :PATH"
    )


def explorer_class(name: str) -> type[Explorer]:
    """The class an explorer name stands for (see :func:`split_explorer_name`).

    Raises:
        ValueError: For an unknown name, a module that cannot be imported, a missing class or
            one that is not an :class:`Explorer`.
    """
    target, _ = split_explorer_name(name)
    module_name, _, class_name = target.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ValueError(
            f"explorer {name!r}: module {module_name} cannot be imported ({exc})"
        ) from exc
    cls = getattr(module, class_name, None)
    if not (isinstance(cls, type) and issubclass(cls, Explorer)):
        raise ValueError(f"explorer {name!r}: {target} is not an Explorer subclass")
    return cls


def make_explorer(name: str, env: gym.Env[Any, Any], **kwargs: Any) -> Explorer:
    """Build the explorer called ``name`` for ``env``.

    ``name`` is a registered name, an entry point or ``module:Class``, and may carry a path
    after a colon (``"ppo:runs/model.zip"``), passed as ``path=``.

    Raises:
        ValueError: for an unknown name, listing the valid ones.
    """
    _, path = split_explorer_name(name)
    if path:
        kwargs.setdefault("path", path)
    explorer: Explorer = explorer_class(name)(env, **kwargs)
    return explorer


for _name, _target in {
    "value_iteration": "agents.value_iteration:ValueIterationExplorer",
    "frontier": "agents.frontier:FrontierExplorer",
    "random": "agents.reactive:RandomWalkExplorer",
    "wall_follower": "agents.reactive:WallFollowerExplorer",
    "ppo": "agents.ppo:PPOExplorer",
    "ppo_goal": "agents.goal_policy:GoalPolicyExplorer",
    "frontier_committed": "agents.goal_policy:CommittedFrontierExplorer",
}.items():
    register_explorer(_name, _target)

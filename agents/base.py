"""The explorer interface and the registry behind ``make_explorer``.

An explorer is built for the env it will act in, reads the observations and the robot's own
belief grid (``env.unwrapped.grid``) and never the true world. Each step it returns an action
in the env's action space: two wheel speeds in [-1, 1].
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from occgrid_env.env import OccGridEnv
from occgrid_env.mapping import OccupancyGrid

__all__ = ["EXPLORERS", "Explorer", "make_explorer", "register_explorer"]


class Explorer:
    """Base class of all explorers.

    Args:
        env: The env the explorer acts in (any wrapper of an :class:`OccGridEnv`).

    Subclasses override :meth:`act` and, if they keep state, :meth:`reset`.
    """

    name = "explorer"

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

    @property
    def own_map(self) -> OccupancyGrid | None:
        """The map the explorer builds itself, if it keeps one apart from :attr:`grid`.

        None here: the explorer plans on the env's grid. Explorers that correct their pose
        and draw their own map return it, so the benchmark can score it.
        """
        return None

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


ExplorerFactory = Callable[..., Explorer]

# name -> "module:Class", imported on demand so that e.g. torch loads only for "ppo".
EXPLORERS: dict[str, str] = {}


def register_explorer(name: str, target: str) -> None:
    """Make ``make_explorer(name, ...)`` build ``target`` ("package.module:Class")."""
    EXPLORERS[name] = target


def make_explorer(name: str, env: gym.Env[Any, Any], **kwargs: Any) -> Explorer:
    """Build the explorer called ``name`` for ``env``.

    ``name`` may carry a path after a colon (``"ppo:runs/model.zip"``), passed as ``path=``.

    Raises:
        ValueError: for an unknown name, listing the valid ones.
    """
    base, _, path = name.partition(":")
    if base not in EXPLORERS:
        raise ValueError(f"unknown explorer {name!r}; valid names: {', '.join(sorted(EXPLORERS))}")
    if path:
        kwargs.setdefault("path", path)
    module_name, _, class_name = EXPLORERS[base].partition(":")
    cls = getattr(importlib.import_module(module_name), class_name)
    explorer: Explorer = cls(env, **kwargs)
    return explorer


for _name, _target in {
    "value_iteration": "agents.value_iteration:ValueIterationExplorer",
    "frontier": "agents.frontier:FrontierExplorer",
    "random": "agents.reactive:RandomWalkExplorer",
    "wall_follower": "agents.reactive:WallFollowerExplorer",
    "ppo": "agents.ppo:PPOExplorer",
}.items():
    register_explorer(_name, _target)

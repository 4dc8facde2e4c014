"""occgrid_env: a Gymnasium testbed for robot exploration with occupancy grids.

Importing the package registers the env ids (idempotently, so SubprocVecEnv children that
import it again are fine), each with a vector entry point: ``gymnasium.make_vec(id, num_envs=N,
vectorization_mode="vector_entry_point")`` gives an :class:`OccGridVectorEnv`. It never
imports torch.
"""

from __future__ import annotations

from typing import Any

from gymnasium.envs.registration import register, registry

from occgrid_env.config import (
    ConfigError,
    EnvConfig,
    GridConfig,
    MoversConfig,
    OdometryConfig,
    RewardConfig,
    RobotConfig,
    SonarConfig,
    WorldConfig,
    make_config,
)
from occgrid_env.env import OccGridEnv
from occgrid_env.khepera import ROBOT_RADIUS
from occgrid_env.mapping import BeamModel, OccupancyGrid
from occgrid_env.vector import OccGridVectorEnv
from occgrid_env.worlds import (
    BUILTIN_WORLDS,
    World,
    builtin_world,
    generate_world,
    load_ros_map,
    load_world,
    save_ros_map,
)

__all__ = [
    "BUILTIN_WORLDS",
    "ENV_IDS",
    "BeamModel",
    "ConfigError",
    "EnvConfig",
    "GridConfig",
    "MoversConfig",
    "OccGridEnv",
    "OccGridVectorEnv",
    "OccupancyGrid",
    "OdometryConfig",
    "ROBOT_RADIUS",
    "RewardConfig",
    "RobotConfig",
    "SonarConfig",
    "World",
    "WorldConfig",
    "builtin_world",
    "generate_world",
    "load_ros_map",
    "load_world",
    "make_config",
    "save_ros_map",
]

__version__ = "0.1.0"

#: What ``OccGrid-Dynamic-v0`` adds to its world (the office unless ``world=`` names
#: another): boxes that move along paths and doors that open and close (section 6).
DYNAMIC_DEFAULTS: dict[str, Any] = {"world": {"movers": {"boxes": 3, "doors": 3}}}

# id -> (world kwargs, max_episode_steps). At 0.1 s per step: tiny 2.5 min, open 10 min,
# maze and office 30 min (the paper took 8, 22 and 20 min), random 5 min.
_REGISTRATIONS: dict[str, tuple[dict[str, object], int]] = {
    "OccGrid-Tiny-v0": ({"default_world": "tiny"}, 1500),
    "OccGrid-Open-v0": ({"default_world": "open"}, 6000),
    "OccGrid-Maze-v0": ({"default_world": "maze"}, 18000),
    "OccGrid-Office-v0": ({"default_world": "office"}, 18000),
    "OccGrid-Random-v0": ({"default_world": "random"}, 3000),
    "OccGrid-v0": ({}, 18000),
    "OccGrid-Dynamic-v0": ({"default_world": "office", "defaults": DYNAMIC_DEFAULTS}, 18000),
}
ENV_IDS: tuple[str, ...] = tuple(_REGISTRATIONS)

for _env_id, (_kwargs, _steps) in _REGISTRATIONS.items():
    if _env_id not in registry:
        register(
            id=_env_id,
            entry_point="occgrid_env.env:OccGridEnv",
            vector_entry_point="occgrid_env.vector:OccGridVectorEnv",
            kwargs=dict(_kwargs),
            max_episode_steps=_steps,
        )

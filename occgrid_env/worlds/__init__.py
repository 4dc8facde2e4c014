"""Ground-truth worlds for the exploration environment.

A :class:`World` (:mod:`occgrid_env.worlds.world`) is a boolean occupancy grid in metres
(row 0 at the bottom, ``True`` = obstacle) with the geometry the simulator needs.

Worlds come from three sources:

* the built-ins :data:`BUILTIN_WORLDS` (``open``, ``maze``, ``office``, ``tiny``), modelled on the
  paper's test environments (1 m x 1 m open area, 1.5 m x 1.5 m maze and office)
  (:mod:`occgrid_env.worlds.builtin`);
* :func:`generate_world`, random mazes and room layouts, deterministic given the generator
  (:mod:`occgrid_env.worlds.generator`);
* ROS ``map_server`` maps (a YAML file plus a PGM/PNG image), read by :func:`load_ros_map` and
  written by :func:`save_ros_map` (:mod:`occgrid_env.worlds.ros`).

:func:`load_world` picks a built-in by name or reads a ROS map from its YAML path.
"""

from __future__ import annotations

import os
from pathlib import Path

from occgrid_env.worlds.builtin import _BUILDERS, BUILTIN_WORLDS, builtin_world
from occgrid_env.worlds.generator import (
    GENERATOR_MARGIN,
    MIN_CORRIDOR_WIDTH,
    START_CLEARANCE,
    generate_world,
)
from occgrid_env.worlds.ros import load_ros_map, read_ros_map, save_ros_map
from occgrid_env.worlds.world import MAX_WORLD_CELLS, World

__all__ = [
    "BUILTIN_WORLDS",
    "MAX_WORLD_CELLS",
    "GENERATOR_MARGIN",
    "MIN_CORRIDOR_WIDTH",
    "START_CLEARANCE",
    "World",
    "builtin_world",
    "generate_world",
    "load_ros_map",
    "load_world",
    "read_ros_map",
    "save_ros_map",
]


def load_world(spec: str | os.PathLike[str]) -> World:
    """Loads a built-in world by name or a ROS map from its YAML file.

    Args:
        spec: A name from :data:`BUILTIN_WORLDS` or a path to a ROS map ``.yaml``.

    Raises:
        FileNotFoundError: If ``spec`` looks like a path and does not exist.
        ValueError: If ``spec`` is neither a built-in name nor a YAML path, or the map is bad.
    """
    if isinstance(spec, str) and spec in _BUILDERS:
        return builtin_world(spec)
    if not isinstance(spec, (str, os.PathLike)):
        raise TypeError(f"world spec must be a str or a path, got {type(spec).__name__}")
    path = Path(spec)
    valid = ", ".join(BUILTIN_WORLDS)
    if path.suffix.lower() in (".yaml", ".yml"):
        if not path.is_file():
            raise FileNotFoundError(
                f"map file {str(path)!r} not found (or not a file); give a ROS map .yaml path "
                f"or a built-in world name: {valid}"
            )
        return load_ros_map(path)
    if path.exists():
        raise ValueError(
            f"world spec {str(path)!r} is not a ROS map .yaml file; give a .yaml path or a "
            f"built-in world name: {valid}"
        )
    if len(path.parts) > 1 or path.suffix:
        raise FileNotFoundError(
            f"map file {str(path)!r} not found; give a ROS map .yaml path or a built-in world "
            f"name: {valid}"
        )
    raise ValueError(
        f"unknown world {str(spec)!r}: expected a built-in world name ({valid}) or a path to a "
        f"ROS map .yaml file"
    )

"""The ``ego_map_frontier`` channel: the path to the nearest frontier, read off the belief."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import occgrid_env  # noqa: F401  (registers the ids)
from occgrid_env import kernels
from occgrid_env.config import ConfigError
from occgrid_env.observations import (
    FRONTIER_METRES_PER_LEVEL,
    FRONTIER_ROBOT_LEVEL,
    frontier_distance_bytes,
)

FREE, WALL = -2.0, 3.0


def corridor_grid() -> tuple[np.ndarray, np.ndarray]:
    """A 5 x 9 grid: free row 2 from column 0 to 6, walls around it, unknown columns 7, 8.

    Row 2 of column 7 is a frontier (unexplored, beside the free cell at column 6); the cells
    of column 7 in rows 1 and 3 are unexplored too, but beside walls only.
    """
    log_odds = np.full((5, 9), WALL, dtype=np.float32)
    explored = np.ones((5, 9), dtype=bool)
    log_odds[2, :7] = FREE
    log_odds[:, 7:] = 0.0
    explored[:, 7:] = False
    return log_odds, explored


def test_frontier_distances_are_path_lengths_along_free_cells() -> None:
    log_odds, explored = corridor_grid()
    steps = np.empty(log_odds.shape, dtype=np.int32)
    assert kernels.frontier_distances(log_odds, explored, steps) == 1  # one frontier cell
    assert steps[2, 7] == 0
    np.testing.assert_array_equal(steps[2, :7], [7, 6, 5, 4, 3, 2, 1])
    assert (steps[[0, 1, 3, 4], :] == -1).all()  # walls; unknown cells beside walls only
    assert (steps[:, 8] == -1).all()


def test_a_wall_across_the_corridor_cuts_the_path_and_a_detour_is_longer() -> None:
    log_odds, explored = corridor_grid()
    log_odds[2, 3] = WALL  # the corridor is closed at column 3
    steps = np.empty(log_odds.shape, dtype=np.int32)
    kernels.frontier_distances(log_odds, explored, steps)
    assert (steps[2, :3] == -1).all() and steps[2, 4] == 3
    log_odds[1, 2:5] = FREE  # a detour through row 1 around the wall
    kernels.frontier_distances(log_odds, explored, steps)
    assert steps[2, 2] == steps[2, 4] + 4  # up, two across, down: 4 steps


def test_frontier_bytes_read_relative_to_the_robot() -> None:
    log_odds, explored = corridor_grid()
    pitch = 0.05
    # The robot in cell (2, 2): 5 steps from the frontier.
    image = frontier_distance_bytes(log_odds, explored, pitch, (0.0, 0.0), (0.125, 0.125))
    per_step = pitch / FRONTIER_METRES_PER_LEVEL
    assert image[2, 2] == FRONTIER_ROBOT_LEVEL
    for col in range(7):
        expected = np.floor(FRONTIER_ROBOT_LEVEL + (7 - col - 5) * per_step)
        assert image[2, col] == expected
    assert image[2, 7] < image[2, 6] < image[2, 2]  # downhill toward the frontier
    assert (image[[0, 1, 3, 4], :] == 255).all()
    # Nothing left to explore: every cell reads 255.
    explored[:] = True
    log_odds[:, 7:] = WALL
    image = frontier_distance_bytes(log_odds, explored, pitch, (0.0, 0.0), (0.125, 0.125))
    assert (image == 255).all()


def test_a_robot_on_a_wall_cell_takes_its_neighbours_least_distance_as_reference() -> None:
    log_odds, explored = corridor_grid()
    # The robot's estimate in the wall cell (1, 4); of its free neighbours (2, 3), (2, 4) and
    # (2, 5), 4, 3 and 2 steps from the frontier, the last is the reference.
    image = frontier_distance_bytes(log_odds, explored, 0.05, (0.0, 0.0), (0.225, 0.075))
    assert image[2, 5] == FRONTIER_ROBOT_LEVEL and image[2, 3] > image[2, 4] > image[2, 5]
    # Walled in: no free neighbour, and the reference falls back to 0 (the frontier's level).
    image = frontier_distance_bytes(log_odds, explored, 0.05, (0.0, 0.0), (0.225, 0.025))
    assert image[2, 7] == FRONTIER_ROBOT_LEVEL


def test_env_ego_map_gains_the_channel_and_keeps_the_other_two() -> None:
    kwargs = dict(observe_ego_map=True, max_episode_steps=400)
    plain = gym.make("OccGrid-Maze-v0", **kwargs)
    with_frontier = gym.make("OccGrid-Maze-v0", ego_map_frontier=True, **kwargs)
    assert with_frontier.observation_space["ego_map"].shape == (3, 64, 64)
    a, _ = plain.reset(seed=3)
    b, _ = with_frontier.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(200):
        action = rng.uniform(-1, 1, 2).astype(np.float32)
        a, *_ = plain.step(action)
        b, *_ = with_frontier.step(action)
        np.testing.assert_array_equal(a["ego_map"], b["ego_map"][:2])
        assert with_frontier.observation_space.contains(b)
    channel = b["ego_map"][2]
    assert channel[32, 32] <= FRONTIER_ROBOT_LEVEL + 3  # the robot's pixel (or beside it)
    assert (channel < FRONTIER_ROBOT_LEVEL).any()  # somewhere nearer a frontier
    # Pixels with nothing explored around them (off the sensed area) read 255.
    unexplored = b["ego_map"][1] == 0
    assert (channel[unexplored] <= 255).all() and (channel[:4, :4] == 255).all()


def test_the_channel_needs_the_ego_map() -> None:
    with pytest.raises(ConfigError, match="ego_map_frontier=True is invalid.*observe_ego_map"):
        gym.make("OccGrid-Maze-v0", ego_map_frontier=True)
    with pytest.raises(ConfigError, match="ego_map_frontier='yes' is invalid.*true or false"):
        gym.make("OccGrid-Maze-v0", observe_ego_map=True, ego_map_frontier="yes")

"""The pose graph and the loop-closing own mapper, against ground truth."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from agents import make_explorer
from agents.scan_matching import compose, relative
from agents.slam import LoopClosingConfig, LoopClosingMapper, PoseGraph


def _square(n_side: int = 10, step: float = 0.05) -> list[np.ndarray]:
    """True poses around a square, turning left at each corner; ends where it started."""
    poses = [np.zeros(3)]
    for k in range(4 * n_side):
        turn = math.pi / 2 if k % n_side == n_side - 1 else 0.0
        poses.append(compose(poses[-1], np.array([step, 0.0, turn])))
    return poses


def _chain(true: list[np.ndarray], seed: int) -> tuple[PoseGraph, list[np.ndarray]]:
    """A graph of noisy relative measurements along ``true``, started at the true start."""
    rng = np.random.default_rng(seed)
    sigma = np.array([0.002, 0.002, 0.01])
    graph = PoseGraph()
    graph.add_node(true[0])
    estimate = [true[0].copy()]
    for k in range(1, len(true)):
        z = relative(true[k - 1], true[k]) + rng.normal(0.0, sigma)
        estimate.append(compose(estimate[-1], z))
        graph.add_node(estimate[-1])
        graph.add_edge(k - 1, k, z, np.diag(1.0 / sigma**2))
    return graph, estimate


def _error(poses: np.ndarray, true: list[np.ndarray]) -> float:
    return float(np.hypot(*(poses[:, :2] - np.asarray(true)[:, :2]).T).max())


def test_a_loop_closure_pulls_a_drifted_loop_back_onto_the_truth() -> None:
    true = _square()
    graph, _ = _chain(true, seed=0)
    drifted = _error(graph.poses, true)
    assert drifted > 0.03  # the chained noise has bent the square by centimetres
    assert graph.optimize() < 1e-9  # a chain alone is already consistent: nothing moves
    last = len(true) - 1
    graph.add_edge(0, last, relative(true[0], true[last]), np.diag([1e6, 1e6, 1e4]))
    before = graph.cost()
    graph.optimize()
    assert graph.cost() < 0.01 * before
    assert _error(graph.poses, true) < 0.5 * drifted
    assert np.array_equal(graph.poses[0], true[0])  # the start is held


def test_a_closure_that_fixes_one_direction_moves_the_nodes_only_across_it() -> None:
    # A corridor along x: the closure says where node 2 is across it (y) and nothing
    # about x or the heading.
    graph = PoseGraph()
    for x in (0.0, 0.1, 0.2):
        graph.add_node(np.array([x, 0.0, 0.0]))
    soft = np.diag([1e2, 1e2, 1e2])
    graph.add_edge(0, 1, np.array([0.1, 0.0, 0.0]), soft)
    graph.add_edge(1, 2, np.array([0.1, 0.0, 0.0]), soft)
    graph.add_edge(0, 2, np.array([0.5, 0.01, 0.0]), np.diag([0.0, 1e6, 0.0]))
    graph.optimize()
    assert graph.poses[2, 1] == pytest.approx(0.01, abs=1e-4)
    assert graph.poses[2, 0] == pytest.approx(0.2, abs=1e-4)  # x = 0.5 is not believed


def test_pose_graph_rejects_bad_edges() -> None:
    graph = PoseGraph()
    graph.add_node(np.zeros(3))
    graph.add_node(np.ones(3))
    with pytest.raises(ValueError, match="two distinct nodes"):
        graph.add_edge(1, 1, np.zeros(3), np.eye(3))
    with pytest.raises(ValueError, match="two distinct nodes"):
        graph.add_edge(0, 2, np.zeros(3), np.eye(3))
    with pytest.raises(ValueError, match="finite 3 x 3"):
        graph.add_edge(0, 1, np.zeros(3), np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match="submap_nodes"):
        LoopClosingConfig(submap_nodes=0)


def _mapper_run(steps: int, config: LoopClosingConfig | None = None) -> LoopClosingMapper:
    env = gym.make("OccGrid-Maze-v0")
    explorer = make_explorer("wall_follower", env)
    obs, _ = env.reset(seed=3)
    explorer.reset(3)
    u: Any = env.unwrapped
    mapper = LoopClosingMapper(u.grid, explorer.sonar_angles, explorer.robot_radius, 0.15, config)
    mapper.update(obs["odometry"][:3], obs["sonar"])
    for _ in range(steps):
        obs, *_ = env.step(explorer.act(obs))
        mapper.update(obs["odometry"][:3], obs["sonar"])
    return mapper


def test_redrawing_at_unchanged_poses_gives_the_map_drawn_step_by_step() -> None:
    # No loop closure can happen this early (closure_gap submaps must pass first).
    mapper = _mapper_run(120, LoopClosingConfig(closure_gap=100))
    assert mapper.closures == [] and mapper.graph.n_nodes == 121 // 5 + 1
    drawn = (mapper.grid.log_odds.copy(), mapper.grid.explored.copy(), mapper.hits.copy())
    mapper._redraw()
    # The stored poses are node pose + offset, equal to the drawn ones up to rounding:
    # a sample on a cell boundary may fall the other way.
    assert np.mean(mapper.grid.log_odds != drawn[0]) < 1e-3
    assert np.mean(mapper.grid.explored != drawn[1]) < 1e-3
    assert np.abs(mapper.hits - drawn[2]).sum() <= 2


def test_explorers_take_the_loop_closing_mapper_by_mapper_kind() -> None:
    env = gym.make("OccGrid-Tiny-v0")
    explorer: Any = make_explorer("value_iteration", env)
    explorer.mapper_kind = "graph"
    obs, _ = env.reset(seed=0)
    explorer.reset(0)
    assert isinstance(explorer.mapper, LoopClosingMapper)
    for _ in range(20):
        obs, *_ = env.step(explorer.act(obs))
    assert explorer.mapper.graph.n_nodes == 4  # one node every 5 of the 20 scans

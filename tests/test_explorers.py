"""The classic explorers: interface, scripted-controller scores, no ground truth, determinism."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import occgrid_env  # noqa: F401  (registers the env ids)
from agents import make_explorer
from agents.base import Explorer
from occgrid_env.mapping import OccupancyGrid
from occgrid_env.worlds import save_ros_map

CLASSIC = ["value_iteration", "frontier", "random", "wall_follower"]


def run(explorer: Explorer, env: gym.Env[Any, Any], seed: int, steps: int) -> dict[str, Any]:
    """Roll an explorer out; returns the last info and the actions taken."""
    obs, info = env.reset(seed=seed)
    explorer.reset(seed)
    actions = []
    for _ in range(steps):
        action = explorer.act(obs)
        assert env.action_space.contains(action), action
        actions.append(action)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    return {"info": info, "actions": np.array(actions)}


def test_unknown_explorer_name_lists_the_valid_ones() -> None:
    env = gym.make("OccGrid-Tiny-v0")
    with pytest.raises(ValueError, match="valid names:.*frontier.*value_iteration"):
        make_explorer("value_itteration", env)


@pytest.mark.parametrize("name", ["value_iteration", "frontier"])
def test_misspelled_setting_is_an_error(name: str) -> None:
    env = gym.make("OccGrid-Tiny-v0")
    with pytest.raises(TypeError, match="update_intervall|replan_intervall"):
        make_explorer(name, env, update_intervall=3, replan_intervall=3)


def test_unknown_preset_is_an_error() -> None:
    with pytest.raises(ValueError, match="valid: paper, default"):
        make_explorer("value_iteration", gym.make("OccGrid-Tiny-v0"), preset="papers")


def test_classic_explorers_import_no_torch() -> None:
    code = (
        "import sys, agents, agents.value_iteration, agents.frontier, agents.reactive, "
        "agents.bench.pictures; assert 'torch' not in sys.modules, 'torch imported'; "
        "assert 'matplotlib' not in sys.modules, 'matplotlib imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


# In the manner of Gymnasium's lunar-lander heuristic test: a scripted controller must score.
# Measured on OccGrid-Tiny-v0 (seeds 0-3): value_iteration and frontier reach 99 % in under
# 250 steps, the wall follower in under 200; the paper's preset stalls near 55 % (it is drawn
# into the unexplored inside of the pillars), so it has no threshold here.
@pytest.mark.parametrize(
    ("name", "threshold", "budget"),
    [("value_iteration", 0.95, 600), ("frontier", 0.95, 600), ("wall_follower", 0.9, 500)],
)
@pytest.mark.parametrize("seed", [0, 3])
def test_explorer_covers_tiny_within_budget(
    name: str, threshold: float, budget: int, seed: int
) -> None:
    env = gym.make("OccGrid-Tiny-v0")
    out = run(make_explorer(name, env), env, seed, budget)
    assert out["info"]["coverage"] >= threshold
    assert out["info"]["collisions"] <= 2


def test_random_walk_keeps_moving_and_off_the_walls() -> None:
    env = gym.make("OccGrid-Tiny-v0")
    out = run(make_explorer("random", env), env, 0, 600)
    assert out["info"]["coverage"] > 0.6
    assert out["info"]["collisions"] <= 2


@pytest.mark.parametrize("name", CLASSIC + ["value_iteration:paper"])
def test_same_seed_same_actions(name: str) -> None:
    base, _, preset = name.partition(":")
    kwargs = {"preset": preset} if preset else {}

    def actions(seed: int) -> np.ndarray:
        env = gym.make("OccGrid-Tiny-v0")
        return run(make_explorer(base, env, **kwargs), env, seed, 120)["actions"]

    first, again, other = actions(5), actions(5), actions(6)
    np.testing.assert_array_equal(first, again)
    assert first.shape != other.shape or not np.array_equal(first, other)


def test_random_walk_seed_changes_only_its_turns() -> None:
    """The explorer's own RNG (seeded by reset) drives the random walk, not the env's."""
    env = gym.make("OccGrid-Tiny-v0")
    explorer = make_explorer("random", env, turn_prob=0.2)
    obs, _ = env.reset(seed=1)
    explorer.reset(10)
    a = [explorer.act(obs) for _ in range(30)]
    explorer.reset(11)
    b = [explorer.act(obs) for _ in range(30)]
    assert not np.array_equal(np.array(a), np.array(b))


@pytest.mark.parametrize("side", ["left", "right"])
def test_wall_follower_keeps_its_wall_on_the_chosen_side(side: str) -> None:
    env = gym.make("OccGrid-Open-v0")
    explorer = make_explorer("wall_follower", env, side=side, distance=0.04)
    obs, _ = env.reset(seed=0, options={"start_pose": [0.5, 0.08, 0.0]})
    explorer.reset(0)
    beam = 6 if side == "left" else 18  # 90 degrees to that side
    near = 0
    for step in range(400):
        obs, *_ = env.step(explorer.act(obs))
        if step >= 100:
            near += obs["sonar"][beam] < 0.09
    assert near > 200  # the wall stays within range on that side most of the time


def shortcut_world(tmp_path: Path) -> Path:
    """A U of two corridors joined at the far end, and a gap in the wall between them.

    The robot starts at the near end of the lower corridor. The gap (the shortcut) lies
    80 cm away, far beyond the 15 cm sonar range: only sensing can reveal it.
    """
    occ = np.zeros((40, 160), dtype=bool)  # 1 cm cells: 1.6 m x 0.4 m
    occ[:2, :] = occ[-2:, :] = occ[:, :2] = occ[:, -2:] = True
    occ[19:21, :140] = True  # the divider, open beyond x = 1.4 m
    occ[19:21, 90:102] = False  # the hidden gap at x = 0.90 .. 1.02 m
    path = tmp_path / "shortcut.yaml"
    save_ros_map(path, occ, 0.01, (0.0, 0.0))
    return path


def steps_before_the_gap_is_sensed(explorer: Explorer, env: gym.Env[Any, Any]) -> int:
    """Drive until the gap may be sensed, checking every plan on the way; returns the steps.

    Raises:
        AssertionError: if a plan treats the unsensed gap as known free space.
    """
    obs, _ = env.reset(seed=0, options={"start_pose": [0.08, 0.10, 0.0]})
    explorer.reset(0)
    belief = getattr(explorer, "belief", explorer.grid)
    rows, cols = belief.world_to_cell(0.005, 0.005)  # the world's cell (0, 0) on the belief
    gap = (slice(19 + rows, 21 + rows), slice(90 + cols, 102 + cols))
    checked = 0
    for _ in range(400):
        obs, _, _, _, info = env.step(explorer.act(obs))
        # Stop once the robot is within 30 cm of the gap: sonar reach (18 cm) plus pose error.
        if info["true_pose"][0] > 0.60 or env.unwrapped.true_pose_explored.explored[gap].any():
            break
        checked += 1
        belief = getattr(explorer, "belief", explorer.grid)
        # The gap is unknown to the planner: unexplored in its belief, a goal of V = 0 or
        # blocked (value iteration), unreachable (frontier); never on a finite-cost path.
        assert not belief.explored[gap].any()
        values = getattr(explorer, "values", None)
        if values is not None:
            assert np.all((values[gap] == 0.0) | explorer.blocked[gap])
        distances = getattr(explorer, "distances", None)
        if distances is not None:
            assert np.all(np.isinf(distances[gap]))
        # Every planned cell but the goal has been sensed.
        for x, y in getattr(explorer, "path", [])[:-1]:
            r, c = belief.world_to_cell(x, y)
            assert belief.explored[r, c], (x, y)
    return checked


@pytest.mark.parametrize("name", ["value_iteration", "value_iteration:paper", "frontier"])
def test_explorer_never_plans_through_the_unsensed_shortcut(tmp_path: Path, name: str) -> None:
    base, _, preset = name.partition(":")
    kwargs = {"preset": preset} if preset else {}
    env = gym.make("OccGrid-v0", world=str(shortcut_world(tmp_path)), max_episode_steps=None)
    checked = steps_before_the_gap_is_sensed(make_explorer(base, env, **kwargs), env)
    assert checked > 50  # the gap stayed unsensed for a while, and was checked all along


@pytest.mark.parametrize("name", ["value_iteration", "frontier"])
def test_the_shortcut_check_catches_an_explorer_that_reads_the_true_map(
    tmp_path: Path, name: str
) -> None:
    """An explorer handed the ground truth as its belief fails the check above."""
    env = gym.make("OccGrid-v0", world=str(shortcut_world(tmp_path)), max_episode_steps=None)
    explorer = make_explorer(name, env, localize=False)

    class Oracle(type(explorer)):  # type: ignore[misc]
        @property
        def belief(self) -> OccupancyGrid:
            grid, truth = self.grid, self._env.truth  # what no explorer may read
            oracle = OccupancyGrid(grid.shape, grid.resolution, grid.origin, grid.config)
            oracle.explored[:] = True
            oracle.log_odds[:] = np.where(truth.occupied, 4.0, -4.0)
            return oracle

    explorer.__class__ = Oracle
    with pytest.raises(AssertionError):
        steps_before_the_gap_is_sensed(explorer, env)


@pytest.mark.parametrize("name", ["value_iteration", "frontier"])
def test_ros_map_world_is_explored(tmp_path: Path, name: str) -> None:
    """Worlds the explorers never saw: a ROS map loads and the explorer covers it."""
    env = gym.make("OccGrid-v0", world=str(shortcut_world(tmp_path)), max_episode_steps=None)
    explorer = make_explorer(name, env)
    obs, info = env.reset(seed=1, options={"start_pose": [0.08, 0.10, 0.0]})
    explorer.reset(1)
    for _ in range(1500):
        obs, _, terminated, _, info = env.step(explorer.act(obs))
        if terminated:
            break
    assert info["coverage"] >= 0.95


def test_pictures_of_each_explorer(tmp_path: Path) -> None:
    from agents.bench.pictures import plot_explorer

    env = gym.make("OccGrid-Tiny-v0")
    for name in ("value_iteration", "frontier", "random"):
        explorer = make_explorer(name, env)
        obs, info = env.reset(seed=0)
        explorer.reset(0)
        for _ in range(30):
            obs, *_, info = env.step(explorer.act(obs))
        out = tmp_path / f"{name}.png"
        plot_explorer(explorer, out, pose=obs["odometry"][:3], true_pose=info["true_pose"])
        assert out.stat().st_size > 10_000

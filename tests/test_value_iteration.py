"""The cost matrix of section 4.5: the faithful sweep and the exact Dijkstra solver agree."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import occgrid_env  # noqa: F401
from agents import make_explorer
from agents.cost_map import CostRule, dijkstra_values, initial_values, solve, sweep_values
from agents.localization import ScanMatchingMapper, compose, relative
from agents.steering import avoidance_turn, free_heading, free_travel, heading_to_wheels, wheels
from agents.value_iteration import PRESETS
from occgrid_env.worlds import builtin_world

RULES = {
    "paper": CostRule(delta=0.2, eps=0.01, cap=1.0, occupied_value=1.0),
    "uncapped": CostRule(delta=0.2, eps=0.05, cap=None, occupied_value=1.0),
    "walls": CostRule(delta=0.3, eps=0.05, cap=None, occupied_value=math.inf),
    "cap 3": CostRule(delta=0.4, eps=0.2, cap=3.0, occupied_value=1.0),
}


def random_map(seed: int, n: int = 40) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    p = rng.uniform(0.02, 0.95, (n, n))
    explored = rng.random((n, n)) < 0.95
    return p, explored


def maze_map() -> tuple[np.ndarray, np.ndarray]:
    """The maze world at 2 cm, all explored but one dead end: long winding shortest paths."""
    occ = builtin_world("maze").occupied[::2, ::2]
    p = np.where(occ, 0.97, 0.1)
    explored = np.ones_like(occ)
    explored[70:73, 70:73] = False  # a goal in the top-right corner cell
    return p, explored


def belief_map() -> tuple[np.ndarray, np.ndarray]:
    """A real belief grid after a short drive in the office."""
    env = gym.make("OccGrid-Office-v0")
    explorer = make_explorer("wall_follower", env)
    obs, _ = env.reset(seed=0)
    explorer.reset(0)
    for _ in range(300):
        obs, *_ = env.step(explorer.act(obs))
    grid = env.unwrapped.grid
    return grid.probabilities.astype(np.float64), grid.explored.copy()


MAPS = {"random 0": lambda: random_map(0), "random 1": lambda: random_map(1), "maze": maze_map}


@pytest.mark.parametrize("map_name", list(MAPS))
@pytest.mark.parametrize("rule_name", list(RULES))
def test_sweep_and_dijkstra_agree_cell_by_cell(map_name: str, rule_name: str) -> None:
    p, explored = MAPS[map_name]()
    rule = RULES[rule_name]
    swept, sweeps = sweep_values(p, explored, rule)
    exact = dijkstra_values(p, explored, rule)
    np.testing.assert_array_equal(np.isinf(swept), np.isinf(exact))
    finite = np.isfinite(swept)
    np.testing.assert_allclose(swept[finite], exact[finite], rtol=0, atol=1e-9)
    assert sweeps >= 2


def test_solvers_agree_on_a_real_belief_with_blocked_cells_and_extra_cost() -> None:
    p, explored = belief_map()
    rng = np.random.default_rng(3)
    blocked = rng.random(p.shape) < 0.05
    extra = rng.uniform(0.0, 0.5, p.shape)
    for rule in RULES.values():
        swept = solve(p, explored, rule, blocked, "sweep", extra)
        exact = solve(p, explored, rule, blocked, "dijkstra", extra)
        np.testing.assert_array_equal(np.isinf(swept), np.isinf(exact))
        finite = np.isfinite(swept)
        np.testing.assert_allclose(swept[finite], exact[finite], rtol=0, atol=1e-9)
        assert np.all(np.isinf(exact[blocked]))


def test_the_maze_needs_many_sweeps() -> None:
    """Why the exact solver exists: value information crawls one cell per sweep."""
    p, explored = maze_map()
    rule = CostRule(delta=0.2, eps=0.05, cap=None, occupied_value=math.inf)
    _, sweeps = sweep_values(p, explored, rule)
    assert sweeps > 100


def test_the_papers_rule_on_a_corridor_by_hand() -> None:
    """A 1 x 6 strip: unexplored at the left end, a wall cell, free cells of p = 0.1."""
    p = np.array([[0.5, 0.1, 0.1, 0.1, 0.9, 0.1]])
    explored = np.array([[False, True, True, True, True, True]])
    rule = CostRule(delta=0.2, eps=0.01, cap=1.0, occupied_value=1.0)
    v0 = initial_values(p, explored, rule)
    np.testing.assert_array_equal(v0, [[0.0, np.inf, np.inf, np.inf, 1.0, np.inf]])
    v = dijkstra_values(p, explored, rule)
    # 0.5 + eps into the goal, then + 0.1 + eps per free cell; the wall stays 1 and so does
    # the cell behind it (capped: 1 + 0.9 + eps > 1).
    np.testing.assert_allclose(v, [[0.0, 0.51, 0.62, 0.73, 1.0, 1.0]])
    uncapped = dijkstra_values(p, explored, CostRule(delta=0.2, eps=0.01, cap=None))
    assert uncapped[0, 5] == pytest.approx(1.0 + 0.9 + 0.01)
    walls = dijkstra_values(p, explored, CostRule(0.2, 0.01, None, math.inf))
    assert np.isinf(walls[0, 4]) and np.isinf(walls[0, 5])


def test_rule_parameters_are_checked() -> None:
    with pytest.raises(ValueError, match="delta"):
        CostRule(delta=1.5)
    with pytest.raises(ValueError, match="eps"):
        CostRule(eps=0.0)
    with pytest.raises(ValueError, match="unknown solver"):
        solve(np.zeros((2, 2)), np.ones((2, 2), bool), CostRule(), solver="bellman")


def test_presets_differ_as_documented_and_settings_take_effect() -> None:
    paper, default = PRESETS["paper"], PRESETS["default"]
    assert paper.cap == 1.0 and paper.occupied_value == 1.0 and paper.lookahead == 0
    assert not paper.localize and paper.inflation == 0
    assert default.cap is None and math.isinf(default.occupied_value) and default.localize
    env = gym.make("OccGrid-Tiny-v0")
    explorer = make_explorer("value_iteration", env, preset="paper", update_interval=7)
    assert explorer.config.update_interval == 7 and explorer.config.cap == 1.0
    obs, _ = env.reset(seed=0)
    explorer.reset(0)
    updates = 0
    original = explorer.update_values

    def counted() -> np.ndarray:
        nonlocal updates
        updates += 1
        return original()

    explorer.update_values = counted  # type: ignore[method-assign]
    for _ in range(70):
        obs, *_ = env.step(explorer.act(obs))
    assert updates == 10  # one total update every 7 steps


def test_sweep_and_dijkstra_explorers_act_alike() -> None:
    env = gym.make("OccGrid-Tiny-v0")
    actions = {}
    for solver in ("dijkstra", "sweep"):
        explorer = make_explorer("value_iteration", env, solver=solver)
        obs, _ = env.reset(seed=2)
        explorer.reset(2)
        taken = []
        for _ in range(60):
            taken.append(explorer.act(obs))
            obs, *_ = env.step(taken[-1])
        actions[solver] = np.array(taken)
    np.testing.assert_allclose(actions["dijkstra"], actions["sweep"], atol=1e-6)


# ------------------------------------------------------------------ steering


def test_free_travel_closed_form() -> None:
    angles = np.arange(24) * (2 * math.pi / 24)
    ranges = np.full(24, 0.15)
    ranges[0] = 0.05  # dead ahead: met after 5 cm of travel
    assert free_travel(ranges, angles, 0.0275, 0.15, margin=0.0) == pytest.approx(0.05)
    ranges[:] = 0.15
    ranges[6] = 0.01  # beside the robot: not in the way
    assert free_travel(ranges, angles, 0.0275, 0.15) == 0.15
    ranges[:] = 0.15
    ranges[1] = 0.02  # 15 degrees left at 4.75 cm from the centre: y = 1.23 cm, in the way
    d = 0.02 + 0.0275
    expected = d * math.cos(math.radians(15)) - math.sqrt(
        0.0325**2 - (d * math.sin(math.radians(15))) ** 2
    )
    assert free_travel(ranges, angles, 0.0275, 0.15) == pytest.approx(expected)


def test_avoidance_turns_away_and_free_heading_goes_round() -> None:
    angles = np.arange(24) * (2 * math.pi / 24)
    ranges = np.full(24, 0.15)
    ranges[1:3] = 0.02  # an echo front-left
    assert avoidance_turn(ranges, angles, 0.05) < 0  # turn right
    ranges = np.full(24, 0.15)
    ranges[22:24] = 0.02  # front-right
    assert avoidance_turn(ranges, angles, 0.05) > 0  # turn left
    ranges = np.full(24, 0.15)
    ranges[[23, 0, 1]] = 0.02  # a wall ahead: the nearest free direction is off to the side
    heading, travel = free_heading(ranges, angles, 0.0275, 0.15, desired=0.0, min_travel=0.03)
    assert abs(heading) > math.radians(40) and travel >= 0.03


def test_wheels_and_heading_to_wheels() -> None:
    np.testing.assert_allclose(wheels(1.0, 1.0), [0.0, 1.0])
    np.testing.assert_allclose(wheels(0.0, -1.0), [1.0, -1.0])
    left, right = heading_to_wheels(math.pi)  # behind: turn on the spot
    assert left == pytest.approx(-right)
    left, right = heading_to_wheels(0.2)  # a little left: both forward, right faster
    assert 0 < left < right


# -------------------------------------------------------------- localization


def test_pose_composition_round_trip() -> None:
    a = np.array([0.3, -0.2, 2.5])
    b = np.array([0.1, 0.4, -2.9])
    np.testing.assert_allclose(compose(a, relative(a, b)), b, atol=1e-12)


def test_scan_matching_keeps_the_heading_that_odometry_loses() -> None:
    # Odometry that overstates every turn (wheel scale error without the matching wheelbase
    # error) loses its heading within 1,000 steps.
    drifting = {"wheelbase_ratio": 1.01, "wheel_diameter_ratio": 1.001, "slip_std": 0.005}
    env = gym.make("OccGrid-Maze-v0", odometry=drifting)
    explorer = make_explorer("wall_follower", env)
    obs, info = env.reset(seed=1)
    explorer.reset(1)
    u = env.unwrapped
    mapper = ScanMatchingMapper(u.grid, explorer.sonar_angles, explorer.robot_radius, 0.15)
    mapper.update(obs["odometry"][:3], obs["sonar"])
    for _ in range(1000):
        obs, _, _, _, info = env.step(explorer.act(obs))
        mapper.update(obs["odometry"][:3], obs["sonar"])

    def heading_error(pose: np.ndarray) -> float:
        return abs((pose[2] - info["true_pose"][2] + math.pi) % (2 * math.pi) - math.pi)

    assert mapper.pose is not None
    assert heading_error(info["estimated_pose"]) > math.radians(10)  # odometry has drifted
    assert heading_error(mapper.pose) < math.radians(3)
    assert np.hypot(*(mapper.pose[:2] - info["true_pose"][:2])) < np.hypot(
        *(info["estimated_pose"][:2] - info["true_pose"][:2])
    )

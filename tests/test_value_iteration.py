"""The cost matrix of section 4.5: the faithful sweep and the exact Dijkstra solver agree."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from scipy import ndimage

import occgrid_env  # noqa: F401
from agents import make_explorer
from agents.cost_map import (
    CostRule,
    dijkstra_values,
    initial_values,
    neighbourhood_occupied,
    solve,
    sweep_values,
)
from agents.localization import ScanMatchingMapper, compose, relative
from agents.planning import far_from_walls_cost, lines_of_sight
from agents.steering import (
    avoidance_turn,
    free_heading,
    free_travel,
    heading_to_wheels,
    sector_min,
    wheels,
)
from agents.value_iteration import PRESETS
from occgrid_env.config import make_config
from occgrid_env.khepera import ROBOT_RADIUS
from occgrid_env.robot import wrap_angle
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
    assert free_travel(ranges, angles, ROBOT_RADIUS, 0.15, margin=0.0) == pytest.approx(0.05)
    ranges[:] = 0.15
    ranges[6] = 0.01  # beside the robot: not in the way
    assert free_travel(ranges, angles, ROBOT_RADIUS, 0.15) == 0.15
    ranges[:] = 0.15
    ranges[1] = 0.02  # 15 degrees left at 4.75 cm from the centre: y = 1.23 cm, in the way
    d = 0.02 + ROBOT_RADIUS
    expected = d * math.cos(math.radians(15)) - math.sqrt(
        0.0325**2 - (d * math.sin(math.radians(15))) ** 2
    )
    assert free_travel(ranges, angles, ROBOT_RADIUS, 0.15) == pytest.approx(expected)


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
    heading, travel = free_heading(ranges, angles, ROBOT_RADIUS, 0.15, desired=0.0, min_travel=0.03)
    assert abs(heading) > math.radians(40) and travel >= 0.03


def _sector_min_uncached(
    ranges: np.ndarray, angles: np.ndarray, center: float, half_width: float, default: float
) -> float:
    inside = np.abs(wrap_angle(np.asarray(angles) - center)) <= half_width + 1e-9
    return float(default) if not inside.any() else float(np.min(np.asarray(ranges)[inside]))


def _avoidance_uncached(
    ranges: np.ndarray, angles: np.ndarray, safe: float, half_width: float = math.pi / 2
) -> float:
    r = np.asarray(ranges, dtype=np.float64)
    offsets = wrap_angle(np.asarray(angles) - 0.0)
    front = (np.abs(offsets) <= half_width + 1e-9) & (r < safe)
    if not front.any():
        return 0.0
    closeness = 1.0 - r[front] / safe
    weight = closeness * np.cos(offsets[front] * (0.5 * math.pi / max(half_width, 1e-9)))
    side = -np.sign(offsets[front])
    push = float(np.sum(weight * side))
    ahead = float(np.sum(weight[side == 0]))
    if ahead > 0 and abs(push) < 1e-9:
        push = ahead
    elif ahead > 0:
        push += math.copysign(ahead, push)
    return float(np.clip(push, -1.0, 1.0))


def test_sector_helpers_keep_their_beam_masks_and_give_the_same_numbers() -> None:
    # sector_min and avoidance_turn keep each beam layout's offsets and masks (computed the
    # same way as before, once): the same numbers for float64 and float32 beams, numpy or
    # float centres, on random readings; the kept arrays cannot be written to.
    rng = np.random.default_rng(0)
    for dtype in (np.float64, np.float32):
        angles = (np.arange(24) * (2 * math.pi / 24)).astype(dtype)
        for _ in range(200):
            ranges = rng.uniform(0.0, 0.15, 24)
            center = float(rng.uniform(-math.pi, math.pi))
            for c in (center, np.float64(center), np.float32(center)):
                half = float(rng.uniform(0.0, 1.5))
                assert sector_min(ranges, angles, c, half, 0.15) == _sector_min_uncached(
                    ranges, angles, c, half, 0.15
                )
            safe = float(rng.uniform(0.01, 0.1))
            assert avoidance_turn(ranges, angles, safe) == _avoidance_uncached(ranges, angles, safe)
    from agents.steering import _cached_sector

    offsets, inside = _cached_sector(angles, 0.0, 0.5)
    with pytest.raises(ValueError):
        inside[0] = not inside[0]
    with pytest.raises(ValueError):
        offsets[0] = 1.0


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
        return abs(wrap_angle(pose[2] - info["true_pose"][2]))

    assert mapper.pose is not None
    assert heading_error(info["estimated_pose"]) > math.radians(10)  # odometry has drifted
    assert heading_error(mapper.pose) < math.radians(3)
    assert np.hypot(*(mapper.pose[:2] - info["true_pose"][:2])) < np.hypot(
        *(info["estimated_pose"][:2] - info["true_pose"][:2])
    )


# ------------------------------------------------------- the paper's preset


def test_the_obstacle_test_reaches_over_the_neighbourhood() -> None:
    """p(occ_{x+i,y+j}) > 1 - delta: a free cell beside an occupied one costs 1 as well."""
    p = np.full((5, 7), 0.05)
    p[2, 3] = 0.95  # one occupied cell in the middle
    explored = np.ones_like(p, dtype=bool)
    explored[:, 0] = False  # goals along the left edge
    paper = CostRule(delta=0.2, eps=0.01, cap=1.0, occupied_value=1.0, neighbourhood=math.sqrt(2))
    v = dijkstra_values(p, explored, paper)
    np.testing.assert_array_equal(v[1:4, 2:5], np.ones((3, 3)))  # the cell and its 8 neighbours
    assert v[2, 1] < 1 and v[0, 3] < 1 and v[2, 5] < 1  # two cells away: a path cost
    cell_alone = dijkstra_values(p, explored, CostRule(0.2, 0.01, 1.0, 1.0, neighbourhood=0.0))
    assert cell_alone[2, 3] == 1.0 and cell_alone[2, 2] < 1  # only the cell itself
    np.testing.assert_allclose(sweep_values(p, explored, paper)[0], v)
    # Sized to the robot on 1 cm cells: 2.75 cells reach 2 cells straight, not 2 diagonally,
    # and across this 5-row strip the margin seals the right side off from the goals.
    wide = dijkstra_values(p, explored, CostRule(0.2, 0.01, 1.0, 1.0, neighbourhood=2.75))
    assert wide[2, 1] == 1.0 and wide[4, 3] == 1.0 and wide[4, 1] < 1
    assert np.all(wide[:, 5:] == 1.0)


def _world_belief(name: str, free_p: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A built-in world as a belief fully explored at ``free_p`` but for its farthest corner."""
    world = builtin_world(name)
    occupied = world.occupied
    p = np.where(occupied, 0.99, free_p)
    explored = np.ones_like(occupied)
    reachable = world.reachable_free(world.start_pose[:2], ROBOT_RADIUS)
    return p, explored, reachable


@pytest.mark.parametrize("name", ["open", "maze", "office"])
def test_the_papers_v_does_not_saturate_within_a_built_in_world(name: str) -> None:
    """With the paper env config (no clamp) V stays below its cap of 1 across the world.

    Every reachable cell, seen often (20 free readings) and with a single unexplored cell
    left at the far end of the world, keeps V < 1, so the bounding-box minimum always has a
    slope to follow. With the default env's clamp (p(occ) >= 0.018) V would be flat at 1 over
    most of the same world.
    """
    config = make_config("configs/env/paper.yaml")
    assert config.grid.clamp_min is None and config.grid.clamp_max is None
    seen = 20 * math.log(config.grid.eps / (1 - config.grid.eps))  # log-odds, prior 0.5
    p_free = 1.0 / (1.0 + math.exp(-seen))
    p, explored, reachable = _world_belief(name, p_free)
    world = builtin_world(name)
    rule = PRESETS["paper"].rule(world.resolution, ROBOT_RADIUS)
    margin = neighbourhood_occupied(p > 1 - rule.delta, rule.neighbourhood)
    # The goal: the cell outside the margin farthest by path from the start.
    probe = explored.copy()
    probe[world.world_to_cell(*world.start_pose[:2])] = False
    steps = dijkstra_values(p, probe, CostRule(0.2, 1.0, None, math.inf))
    far = np.where(reachable & ~margin & np.isfinite(steps), steps, -1.0)
    goal = np.unravel_index(int(np.argmax(far)), steps.shape)
    explored[goal] = False
    v = dijkstra_values(p, explored, rule)
    # The cells V can reach: joined to the goal through cells outside the margin (a gap
    # between a box and a wall narrower than the margin is sealed off, V = 1 there by design).
    labels, _ = ndimage.label(~margin, structure=np.ones((3, 3), dtype=bool))
    inside = explored & (labels == labels[goal])
    assert np.count_nonzero(inside) > 0.5 * np.count_nonzero(reachable)
    assert v[inside].max() < 1.0
    clamped = 1.0 / (1.0 + math.exp(4.0))  # the default env's floor
    v_clamped = dijkstra_values(np.where(p < 0.5, clamped, p), explored, rule)
    assert np.mean(v_clamped[inside] >= 1.0) > 0.5


def test_line_of_sight_rejects_a_cell_behind_a_wall() -> None:
    blocking = np.zeros((9, 9), dtype=bool)
    blocking[:, 6] = True  # a wall at column 6
    rows, cols = np.array([4, 4, 0, 8]), np.array([8, 5, 4, 8])
    np.testing.assert_array_equal(
        lines_of_sight(blocking, (4, 2), rows, cols), [False, True, True, False]
    )
    # The explorer's box search: the unexplored cell behind the wall (V = 0) is the box
    # minimum, yet the cell it picks is on the robot's side.
    env = gym.make("OccGrid-Tiny-v0", config="configs/env/paper.yaml")
    explorer = make_explorer("value_iteration", env, preset="paper")
    env.reset(seed=0)
    explorer.reset(0)
    grid = env.unwrapped.grid
    row, col = grid.shape[0] // 2, grid.shape[1] // 2
    grid.log_odds[:] = -20.0
    grid.explored[:] = True
    grid.log_odds[row - 10 : row + 11, col + 3] = 20.0  # a wall 3 cm east of the robot
    grid.explored[row - 2 : row + 3, col + 4 : col + 6] = False  # unexplored behind it
    grid.explored[row - 2 : row + 3, col - 30 : col - 27] = False  # and far to the west
    explorer.update_values()
    x, y = grid.cell_to_world(row, col)
    target = explorer.choose_target(np.array([x, y, 0.0]))  # facing the wall
    assert target is not None
    tr, tc = grid.world_to_cell(*target)
    assert tc < col + 3, "the box search picked a cell behind the wall"
    without = make_explorer("value_iteration", env, preset="paper", line_of_sight=False)
    without.reset(0)
    without.update_values()
    wr, wc = grid.world_to_cell(*without.choose_target(np.array([x, y, 0.0])))  # type: ignore[misc]
    assert wc > col + 3  # the same search without the condition goes through the wall


def test_the_paper_preset_leaves_its_start_on_the_tiny_world() -> None:
    env = gym.make("OccGrid-Tiny-v0", config="configs/env/paper.yaml")
    explorer = make_explorer("value_iteration", env, preset="paper")
    obs, info = env.reset(seed=0)
    explorer.reset(0)
    start = np.array(info["true_pose"][:2])
    farthest = 0.0
    for _ in range(400):
        obs, _, terminated, truncated, info = env.step(explorer.act(obs))
        farthest = max(farthest, float(np.hypot(*(np.array(info["true_pose"][:2]) - start))))
        if terminated or truncated:
            break
    assert farthest > 0.1  # 10 cm: more than the robot's diameter away
    assert info["coverage"] > 0.9


def test_the_paper_preset_turns_rather_than_pushes_against_a_close_object() -> None:
    """Front sonars at contact: the wheels turn the robot on the spot, they do not drive on."""
    env = gym.make("OccGrid-Tiny-v0", config="configs/env/paper.yaml")
    explorer = make_explorer("value_iteration", env, preset="paper")
    env.reset(seed=0)
    explorer.reset(0)
    angles = explorer.sonar_angles
    free = np.full(angles.shape, explorer.max_range, dtype=np.float32)
    left, right = explorer._steer(free, 0.0)
    assert left == right == pytest.approx(PRESETS["paper"].speed)  # nothing close: full speed
    touching = free.copy()
    touching[np.abs(wrap_angle(angles)) < 0.3] = 0.0  # a wall against the front
    left, right = explorer._steer(touching, 0.0)  # the plan still points into it
    assert left + right == pytest.approx(0.0, abs=1e-6)  # no forward push
    assert abs(right - left) > 0.5  # but a firm turn away
    half = free.copy()
    half[np.abs(wrap_angle(angles)) < 0.3] = 0.025  # half the slow-down distance
    left, right = explorer._steer(half, 0.0)
    assert 0.0 < 0.5 * (left + right) < PRESETS["paper"].speed


def test_the_grown_box_finds_the_cell_below_the_cap_in_line_of_sight() -> None:
    env = gym.make("OccGrid-Tiny-v0", config="configs/env/paper.yaml")
    explorer = make_explorer("value_iteration", env, preset="paper")
    env.reset(seed=0)
    explorer.reset(0)
    grid = env.unwrapped.grid
    grid.log_odds[:] = -20.0
    grid.explored[:] = True
    explorer.update_values()  # everything explored: V is the cap everywhere
    assert explorer.values is not None and np.all(explorer.values == 1.0)
    row, col = grid.shape[0] // 2, grid.shape[1] // 2
    explorer.values[row + 20, col - 25] = 0.7  # 32 cm away: far outside the 5 cm box
    cell = explorer._box_minimum(row, col, 0.0)
    assert cell == (row + 20, col - 25)
    # The same cell behind a wall is no target, and nothing else is below the cap.
    explorer._occupied[row + 10, :] = True  # type: ignore[index]
    explorer._clearance = None
    assert explorer._box_minimum(row, col, 0.0) is None


def test_the_cells_under_the_robot_are_no_goals_for_the_paper_preset() -> None:
    """The sonars start at the body's surface, so the cells under it stay unexplored: the
    paper preset counts them as explored (the robot stands on them), else they are V = 0
    goals a centimetre away."""
    env = gym.make("OccGrid-Tiny-v0", config="configs/env/paper.yaml")
    for footprint_free, expect_goal in ((True, False), (False, True)):
        explorer = make_explorer(
            "value_iteration", env, preset="paper", footprint_free=footprint_free
        )
        obs, info = env.reset(seed=0)
        explorer.reset(0)
        explorer.act(obs)
        grid = env.unwrapped.grid
        row, col = grid.world_to_cell(*obs["odometry"][:2].tolist())
        assert not grid.explored[row, col]  # the env's grid never saw under the body
        assert explorer.values is not None
        under = explorer.values[row - 1 : row + 2, col - 1 : col + 2]
        assert bool(np.any(under == 0.0)) == expect_goal


def test_far_from_walls_cost_by_hand() -> None:
    occupied = np.zeros((5, 9), dtype=bool)
    occupied[:, 0] = True  # a wall along the left edge; cells 1 cm wide
    extra = far_from_walls_cost(occupied, 0.01, 0.03, 0.2)
    assert extra is not None
    # Columns 1-3 are within 3 cm of the wall, 4-8 beyond; the wall itself costs nothing.
    np.testing.assert_array_equal(extra[:, :4], 0.0)
    np.testing.assert_array_equal(extra[:, 4:], 0.2)
    assert far_from_walls_cost(np.zeros((4, 4), dtype=bool), 0.01, 0.03, 0.2) is None


def test_coastal_cost_only_raises_v_and_is_checked() -> None:
    """Extra step costs can only lengthen shortest paths: on the same map, V with the
    coastal cost is at least V without it everywhere, and above it where the way to the
    unexplored runs more than ``coastal_range`` from every wall."""
    env = gym.make("OccGrid-Office-v0")
    plain = make_explorer("value_iteration", env)
    coastal = make_explorer("value_iteration", env, coastal_cost=0.2, coastal_range=0.02)
    obs, _ = env.reset(seed=3)
    plain.reset(3)
    coastal.reset(3)
    for _ in range(60):  # both see the same scans: plain drives
        action = plain.act(obs)
        coastal.act(obs)
        obs, *_ = env.step(action)
    np.testing.assert_array_equal(plain.own_map.log_odds, coastal.own_map.log_odds)
    without, with_cost = plain.update_values(), coastal.update_values()
    finite = np.isfinite(without)
    np.testing.assert_array_equal(np.isfinite(with_cost), finite)
    assert np.all(with_cost[finite] >= without[finite] - 1e-12)
    assert np.any(with_cost[finite] > without[finite] + 0.1)
    env.close()
    for bad in (-0.1, math.nan):
        with pytest.raises(ValueError, match="coastal_cost must be >= 0"):
            make_explorer("value_iteration", gym.make("OccGrid-Tiny-v0"), coastal_cost=bad)


def test_coastal_cost_keeps_the_no_go_marks_of_a_preset_without_inflation() -> None:
    env = gym.make("OccGrid-Tiny-v0")
    explorer = make_explorer("value_iteration", env, preset="paper", coastal_cost=0.2)
    obs, _ = env.reset(seed=0)
    explorer.reset(0)
    explorer.act(obs)
    x, y = float(explorer.pose[0]), float(explorer.pose[1])
    explorer.mark_no_go(x, y, radius=0.02)
    explorer.update_values()
    row, col = explorer.belief.world_to_cell(x, y)
    assert explorer.blocked[row, col]
    assert math.isinf(explorer.values[row, col])
    env.close()

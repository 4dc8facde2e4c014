"""The env through Gymnasium's and SB3's eyes: checkers, determinism, sensing, bad input."""

from __future__ import annotations

import copy
import math
import pickle
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import occgrid_env
from occgrid_env import ConfigError, OccGridEnv, World, load_ros_map, save_ros_map
from occgrid_env.config import OdometryConfig
from occgrid_env.khepera import ROBOT_RADIUS

IDS = list(occgrid_env.ENV_IDS)


def make(env_id: str = "OccGrid-Tiny-v0", **kwargs: object) -> gym.Env:
    return gym.make(env_id, **kwargs)


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env_passes_without_warnings(env_id: str) -> None:
    env = make(env_id, observe_local_map=True, observe_map=True, observe_ego_map=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym_check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env_passes_without_warnings(env_id: str) -> None:
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = make(env_id, observe_local_map=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_checker.check_env(env, warn=True)


def rollout(env_id: str, seed: int, steps: int = 60) -> list:
    env = make(env_id)
    obs, info = env.reset(seed=seed)
    env.action_space.seed(seed)
    record = [obs["sonar"].copy(), info["true_pose"].copy()]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        record += [obs["sonar"].copy(), obs["odometry"].copy(), info["true_pose"].copy(), reward]
    record.append(env.unwrapped.grid.log_odds.copy())
    return record


def same(a: list, b: list) -> bool:
    return len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


@pytest.mark.parametrize("env_id", ["OccGrid-Tiny-v0", "OccGrid-Random-v0"])
def test_same_seed_same_rollout_and_different_seeds_differ(env_id: str) -> None:
    assert same(rollout(env_id, 3), rollout(env_id, 3))
    assert not same(rollout(env_id, 3), rollout(env_id, 4))


def test_random_worlds_differ_per_seed_and_repeat_per_seed() -> None:
    env = make("OccGrid-Random-v0")
    env.reset(seed=1)
    first = env.unwrapped.world.occupied.copy()
    env.reset(seed=2)
    second = env.unwrapped.world.occupied.copy()
    env.reset(seed=1)
    assert np.array_equal(env.unwrapped.world.occupied, first)
    assert first.shape != second.shape or not np.array_equal(first, second)


def test_info_and_reward_terms() -> None:
    env = make(reward={"time": -0.5, "explore": 2.0})
    _, info = env.reset(seed=0)
    before = info["coverage"]
    for key in (
        "true_pose",
        "estimated_pose",
        "coverage",
        "new_cells",
        "collisions",
        "sim_time",
        "rewards",
        "coverage_belief",
        "in_contact",
    ):
        assert key in info
    _, reward, _, _, info = env.step(np.array([1.0, 1.0], dtype=np.float32))
    terms = info["rewards"]
    assert set(terms) == {"explore", "collision", "time"}
    assert terms["time"] == -0.5
    assert reward == pytest.approx(sum(terms.values()))
    truth = env.unwrapped.truth
    scale = 1.0 / truth.n_reachable
    assert terms["explore"] == pytest.approx(2.0 * (info["coverage"] - before))
    assert terms["explore"] > 0 and scale > 0
    assert info["sim_time"] == pytest.approx(0.1)
    # Incremental coverage equals a full recount from the masks.
    unwrapped = env.unwrapped
    assert info["coverage"] == pytest.approx(truth.coverage(unwrapped.true_pose_explored.explored))
    assert info["coverage_belief"] == pytest.approx(truth.coverage(unwrapped.grid.explored))


def test_a_whole_episode_of_exploration_rewards_sums_to_about_one() -> None:
    env = make(odometry=OdometryConfig.ideal(), reward={"collision": 0.0})
    _, info = env.reset(seed=0)
    total = info["coverage"]  # what the first scan, at reset, already explored
    rng = np.random.default_rng(0)
    for _ in range(1500):
        _, reward, terminated, truncated, info = env.step(rng.uniform(-0.2, 1.0, 2))
        total += reward
        if terminated or truncated:
            break
    # The explore term sums to the final coverage exactly.
    assert total == pytest.approx(info["coverage"])


def test_terminates_at_the_coverage_target() -> None:
    env = make(coverage_target=0.05)
    env.reset(seed=0)
    for _ in range(500):
        _, _, terminated, truncated, info = env.step(np.array([1.0, 0.6]))
        if terminated:
            break
    assert terminated and info["coverage"] >= 0.05


def test_max_episode_steps_truncates() -> None:
    env = make(max_episode_steps=5)
    env.reset(seed=0)
    for _ in range(5):
        _, _, terminated, truncated, _ = env.step(np.zeros(2))
    assert truncated and not terminated


def test_make_vec_and_subprocvecenv() -> None:
    vec = gym.make_vec("OccGrid-Tiny-v0", num_envs=2, vectorization_mode="sync")
    obs, _ = vec.reset(seed=0)
    assert obs["sonar"].shape == (2, 24)
    obs, rewards, *_ = vec.step(np.zeros((2, 2), dtype=np.float32))
    assert rewards.shape == (2,)
    vec.close()
    vec_env = pytest.importorskip("stable_baselines3.common.vec_env")
    sub = vec_env.SubprocVecEnv([lambda: gym.make("occgrid_env:OccGrid-Tiny-v0")] * 2)
    sub.seed(0)
    obs = sub.reset()
    assert obs["sonar"].shape == (2, 24)
    sub.step(np.zeros((2, 2), dtype=np.float32))
    sub.close()


def test_make_with_module_prefix_in_a_fresh_interpreter() -> None:
    code = (
        "import gymnasium as gym, sys\n"
        "env = gym.make('occgrid_env:OccGrid-Maze-v0')\n"
        "env.reset(seed=0)\n"
        "assert 'torch' not in sys.modules, 'occgrid_env imported torch'\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "ok", out.stderr


def test_pickle_round_trip_before_reset() -> None:
    env = OccGridEnv(default_world="tiny", sonar={"n_beams": 12})
    clone = pickle.loads(pickle.dumps(env))
    assert clone.config == env.config
    clone.reset(seed=0)


def continue_both(a: OccGridEnv, b: OccGridEnv, steps: int, seed: int) -> None:
    """Step two envs with the same actions and assert every output is identical."""
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        action = rng.uniform(-0.3, 1.0, 2)
        out_a, out_b = a.step(action), b.step(action)
        for key in out_a[0]:
            np.testing.assert_array_equal(out_a[0][key], out_b[0][key])
        assert out_a[1:4] == out_b[1:4]
        info_a, info_b = out_a[4], out_b[4]
        assert info_a.keys() == info_b.keys()
        for key in info_a:
            np.testing.assert_array_equal(info_a[key], info_b[key], err_msg=key)
    np.testing.assert_array_equal(a.grid.log_odds, b.grid.log_odds)
    assert a.true_trajectory == b.true_trajectory


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_a_copy_after_reset_and_mid_episode_steps_exactly_like_the_original(how: str) -> None:
    def clone(env: OccGridEnv) -> OccGridEnv:
        return pickle.loads(pickle.dumps(env)) if how == "pickle" else copy.deepcopy(env)

    env = env_in(wall_world(), observe_local_map=True)
    env.reset(seed=5)
    continue_both(env, clone(env), 30, seed=0)  # right after reset, then 30 steps
    env.reset(seed=6)
    for _ in range(80):  # drive into the wall at x = 0.40 and stay pressed against it
        env.step(np.array([1.0, 1.0]))
    assert env.physics.in_contact()  # the contact (Pymunk's cached arbiter) is copied too
    copied = clone(env)
    assert copied.physics.in_contact() and copied.collisions == env.collisions == 1
    rng = np.random.default_rng(1)
    for _ in range(60):  # keep pushing while sliding along that one wall
        action = np.array([1.0, rng.uniform(0.8, 1.0)])
        out, out_copy = env.step(action), copied.step(action)
        assert env.physics._touching == 1  # exact continuation is guaranteed for one contact
        assert out[1:4] == out_copy[1:4] and out[4]["in_contact"] == out_copy[4]["in_contact"]
        np.testing.assert_array_equal(out[4]["true_pose"], out_copy[4]["true_pose"])
        np.testing.assert_array_equal(out[0]["sonar"], out_copy[0]["sonar"])
    continue_both(env, copied, 40, seed=2)
    np.testing.assert_array_equal(
        env.true_pose_explored.explored, copied.true_pose_explored.explored
    )
    # The copy is independent: stepping it leaves the original where it was.
    pose = env.physics.pose
    copied.step(np.array([-1.0, -1.0]))
    assert env.physics.pose == pose and copied.physics.pose != pose


# ----------------------------------------------------------------- sensing


def wall_world() -> World:
    occupied = np.zeros((60, 60), dtype=bool)
    occupied[:, :2] = occupied[:, -2:] = occupied[:2, :] = occupied[-2:, :] = True
    occupied[:, 40:42] = True  # a wall at x = 0.40 m
    return World("wall", occupied, 0.01, (0.0, 0.0), start_pose=(0.30, 0.30, 0.0))


def env_in(world: World, **kwargs: object) -> OccGridEnv:
    return OccGridEnv(world=world, **kwargs)


def test_sonar_range_to_a_known_wall_within_noise() -> None:
    env = env_in(wall_world(), sonar={"noise_std": 0.002})
    obs, _ = env.reset(seed=0)
    expected = 0.40 - 0.30 - env.config.robot.radius  # from the body surface
    assert obs["sonar"][0] == pytest.approx(expected, abs=4 * 0.002)
    exact = env_in(wall_world(), sonar={"noise_std": 0.0})
    obs, _ = exact.reset(seed=0)
    assert obs["sonar"][0] == pytest.approx(expected, abs=1e-6)
    # Beam 6 looks up (90 deg): the wall at y = 0.58 is 0.28 - radius away: beyond range.
    assert obs["sonar"][6] == pytest.approx(exact.config.sonar.max_range)


def test_no_self_hits_in_open_space() -> None:
    occupied = np.zeros((80, 80), dtype=bool)
    occupied[0, :] = occupied[-1, :] = occupied[:, 0] = occupied[:, -1] = True
    env = env_in(
        World("open", occupied, 0.01, (0.0, 0.0), start_pose=(0.4, 0.4, 0.3)),
        sonar={"noise_std": 0.0},
    )
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs["sonar"], np.float32(env.config.sonar.max_range))


def test_dropouts_report_no_echo() -> None:
    env = env_in(wall_world(), sonar={"dropout_prob": 1.0})
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs["sonar"], np.float32(env.config.sonar.max_range))


def test_cone_reports_the_nearest_echo() -> None:
    narrow = env_in(wall_world(), sonar={"noise_std": 0.0})
    wide = env_in(wall_world(), sonar={"noise_std": 0.0, "cone_angle": 1.2, "rays_per_beam": 5})
    a, _ = narrow.reset(seed=0)
    b, _ = wide.reset(seed=0)
    # Beam 3 points 45 deg up: only a wide cone reaches the wall with its lower rays.
    assert b["sonar"][3] < a["sonar"][3]


def test_rays_hit_exactly_what_the_robot_collides_with() -> None:
    env = env_in(wall_world(), sonar={"noise_std": 0.0})
    env.reset(seed=0)
    for _ in range(200):
        _, _, _, _, info = env.step(np.array([1.0, 1.0]))
    # Pressed against the wall: the forward ray reads (almost) zero, never through it.
    assert info["collisions"] >= 1 and info["in_contact"]
    assert env.last_ranges[0] < env.config.robot.contact_skin + 1e-3
    assert info["true_pose"][0] + env.config.robot.radius <= 0.40


def test_belief_is_built_from_the_estimated_pose() -> None:
    drifting = OdometryConfig(
        encoder_resolution=0.0,
        wheel_scale=0.8,
        wheel_diameter_ratio=1.0,
        wheelbase_ratio=1.0,
        slip_std=0.0,
        travel_noise_std=0.0,
    )
    env = env_in(wall_world(), odometry=drifting, sonar={"noise_std": 0.0})
    env.reset(seed=0)
    for _ in range(5):
        env.step(np.array([-1.0, -1.0]))  # back off: the estimate overshoots by 1 / 0.8
    est, true = env.odometry.pose, env.physics.pose
    assert est[0] < true[0] - 0.005
    # The wall is drawn where the estimate thinks it is: (est x + range), not at 0.40.
    grid = env.grid
    row = grid.world_to_cell(0.3, 0.3)[0]
    occupied_cols = np.nonzero(grid.probabilities[row] > 0.7)[0]
    wall_x = grid.cell_to_world(row, int(occupied_cols.min()))[0]
    assert wall_x < 0.40 - 0.004


# --------------------------------------------------------------- ROS maps


def test_belief_written_as_ros_map_loads_again_with_the_same_classes(tmp_path: Path) -> None:
    env = make()
    env.reset(seed=0)
    for _ in range(100):
        env.step(np.array([0.7, 1.0]))
    grid = env.unwrapped.grid
    path = tmp_path / "belief.yaml"
    grid.save_ros_map(path)
    world = load_ros_map(path)
    assert world.resolution == pytest.approx(grid.resolution)
    assert world.origin == pytest.approx(grid.origin)
    p = grid.probabilities
    occupied = grid.explored & (p >= 0.65)
    unknown = ~grid.explored | ((p > 0.25) & (p < 0.65))
    assert np.array_equal(world.occupied, occupied | unknown)  # unknown loads as occupied
    # And the saved belief is a world an env can explore: it starts in the mapped free space.
    again = make("OccGrid-v0", world=str(path))
    _, info = again.reset(seed=0)
    x, y, _ = info["true_pose"]
    assert not world.occupied[world.world_to_cell(x, y)]
    for _ in range(20):
        _, _, _, _, info = again.step(np.array([0.5, 0.5]))
    assert 0 < info["coverage"] <= 1 and world.is_pose_free(*info["true_pose"][:2], ROBOT_RADIUS)


def test_a_map_with_free_space_at_its_edges_cannot_be_driven_off(tmp_path: Path) -> None:
    """A ROS map need not be closed: the outside of the map is a wall for physics and sonar."""
    occupied = np.zeros((50, 50), dtype=bool)  # 0.5 m, free right up to every edge
    occupied[20:26, 20:26] = True
    path = tmp_path / "open_edges.yaml"
    save_ros_map(path, occupied, 0.01, (1.0, 2.0))
    env = make("OccGrid-v0", world=str(path), sonar={"noise_std": 0.0})
    radius = env.unwrapped.config.robot.radius
    xmin, ymin, xmax, ymax = 1.0, 2.0, 1.5, 2.5
    for start in ([1.1, 2.1, -2.4], [1.4, 2.4, 0.8], [1.1, 2.4, 2.0], [1.4, 2.1, -0.5]):
        env.reset(seed=0, options={"start_pose": start})
        for step in range(400):  # 3.2 m of full-speed driving, mostly into the edge
            action = np.array([1.0, 1.0]) if step % 100 < 80 else np.array([1.0, -0.3])
            _, _, _, _, info = env.step(action)
            x, y, _ = info["true_pose"]
            assert xmin + radius - 1e-6 <= x <= xmax - radius + 1e-6, (start, step, x)
            assert ymin + radius - 1e-6 <= y <= ymax - radius + 1e-6, (start, step, y)
        assert info["collisions"] >= 1  # it did reach the edge and pushed against it
    # The sonar sees the edge too: facing it from 5 cm, the forward beam echoes.
    obs, _ = env.reset(seed=0, options={"start_pose": [xmax - 0.05, 2.1, 0.0]})
    assert obs["sonar"][0] == pytest.approx(0.05 - radius, abs=1e-6)


def test_a_ros_map_loads_as_a_world_and_runs(tmp_path: Path) -> None:
    env = make("OccGrid-v0", world=str(Path(occgrid_env.__file__).parent / "maps" / "example.yaml"))
    obs, info = env.reset(seed=0)
    for _ in range(20):
        obs, *_ = env.step(env.action_space.sample())
    assert 0 <= info["coverage"] <= 1


# -------------------------------------------------------------- bad input


def test_nan_action_is_a_clear_error() -> None:
    env = make()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite wheel speeds"):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="finite wheel speeds"):
        env.step(np.array([0.0, 0.0, 0.0]))


def test_wheel_speeds_beyond_the_bounds_are_clipped() -> None:
    # As the step's docstring says: a finite speed beyond [-1, 1] drives as the bound does.
    runs = []
    for actions in ([[3.0, -2.0], [1.5, 0.5]], [[1.0, -1.0], [1.0, 0.5]]):
        env = make()
        env.reset(seed=4)
        for action in actions * 5:
            obs, *_ = env.step(np.array(action))
        runs.append((obs["odometry"].copy(), env.unwrapped.grid.log_odds.copy()))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"start_pose": [0.12, 0.12, math.nan]}, r"options\['start_pose'\].*finite"),
        ({"start_pose": [0.12, math.inf, 0.0]}, r"options\['start_pose'\].*finite"),
        ({"start_pose": [0.12, 0.12]}, r"options\['start_pose'\].*\[x, y, theta\]"),
        ({"start_pose": [[0.12, 0.12, 0.0]]}, r"options\['start_pose'\].*\[x, y, theta\]"),
        ({"start_pose": [[0.12], 0.12, 0.0]}, r"options\['start_pose'\].*3 finite numbers"),
        ({"start_pose": np.zeros((3, 1))}, r"options\['start_pose'\].*\[x, y, theta\]"),
        ({"start_pose": "0.12 0.12 0"}, r"options\['start_pose'\].*\[x, y, theta\]"),
        ({"start_pose": [0.12, 0.12, True]}, r"options\['start_pose'\].*finite"),
        ({"start_pose": [0.18, 0.30, 0.0]}, r"options\['start_pose'\].*collision-free"),  # box
        ({"start_pose": [0.7, 0.2, 0.0]}, r"options\['start_pose'\].*collision-free"),  # off map
        ({"start_pos": [0.12, 0.12, 0.0]}, r"unknown reset option 'start_pos'.*start_pose"),
        ("start_pose", "options must be a dict"),
    ],
)
def test_bad_reset_options_are_clear_errors_and_keep_the_episode(
    options: object, message: str
) -> None:
    env, twin = OccGridEnv(default_world="tiny"), OccGridEnv(default_world="tiny")
    for e in (env, twin):
        e.reset(seed=0)
        e.step(np.array([1.0, 1.0]))
    with pytest.raises(ValueError, match=message):
        env.reset(seed=1, options=options)  # type: ignore[arg-type]
    # The episode under way goes on as if the failed reset never happened (noise included).
    continue_both(env, twin, 3, seed=0)
    # A good start pose works, given as any sequence of 3 real numbers.
    _, info = env.reset(seed=1, options={"start_pose": np.array([0.12, 0.12, 0.5])})
    np.testing.assert_allclose(info["true_pose"], [0.12, 0.12, 0.5])
    env.reset(seed=1, options={})


def test_unknown_config_keys_name_the_key(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"sonar\.nosie_std"):
        make(sonar={"nosie_std": 0.1})
    with pytest.raises(ConfigError, match="unknown config key colour"):
        make(colour="red")
    config = tmp_path / "bad.yaml"
    config.write_text("grid:\n  resolution: -1\n")
    with pytest.raises(ConfigError, match=r"grid\.resolution"):
        make(config=str(config))
    config.write_text("grid: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        make(config=str(config))


def test_robot_that_does_not_fit_is_a_clear_error() -> None:
    occupied = np.zeros((40, 40), dtype=bool)
    occupied[::5, :] = True  # corridors 4 cm wide: a 55 mm robot cannot fit
    occupied[:, 0] = occupied[:, -1] = True
    env = env_in(World("narrow", occupied, 0.01, (0.0, 0.0)))
    with pytest.raises(ValueError, match="does not fit"):
        env.reset(seed=0)
    with pytest.raises(ValueError, match="not collision-free"):
        OccGridEnv(default_world="tiny", world={"start_pose": [0.0, 0.0, 0.0]}).reset(seed=0)


def test_bad_world_name_lists_the_valid_ones() -> None:
    with pytest.raises((ValueError, FileNotFoundError), match="tiny"):
        make("OccGrid-v0", world="atlantis")


def test_every_config_section_takes_effect() -> None:
    env = make(
        sonar={"n_beams": 8, "max_range": 0.1},
        grid={"resolution": 0.02},
        robot={"max_speed": 0.05},
        local_map_size=40,
        observe_local_map=True,
    )
    obs, _ = env.reset(seed=0)
    assert obs["sonar"].shape == (8,) and obs["sonar"].max() <= 0.1
    assert obs["local_map"].shape == (2, 40, 40)
    assert env.unwrapped.grid.resolution == 0.02
    env.step(np.array([1.0, 1.0]))
    travelled = np.hypot(*(env.unwrapped.odometry.last_increment[:2]))
    assert travelled <= 0.05 * 0.1 + 1e-9


def test_render_rgb_array() -> None:
    env = make(render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.array([1.0, 1.0]))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.shape[1] > frame.shape[0]  # world and belief side by side
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 4


def test_local_map_is_egocentric() -> None:
    env = env_in(wall_world(), observe_local_map=True, sonar={"noise_std": 0.0})
    obs, _ = env.reset(seed=0)
    local = obs["local_map"]
    n = local.shape[1]
    # The wall 10 cm ahead shows above the centre (heading up), occupied and explored.
    ahead = local[0, : n // 2, n // 2 - 1 : n // 2 + 1]
    assert ahead.max() > 180
    assert local[0, n // 2 :, :].max() < 180  # nothing behind
    # In the grid, the echo marks the wall's first cell (x = 0.40 m), not the one before.
    grid = env.grid
    row, col = grid.world_to_cell(0.405, 0.30)
    assert grid.probabilities[row, col] > 0.7
    assert grid.probabilities[row, col - 1] < 0.5
    assert local[1, n // 2 - 3, n // 2] == 255
    assert math.isclose(float(local[0, n - 1, 0]), 127, abs_tol=1)


def test_human_render_without_a_display_warns_and_does_not_crash(monkeypatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = make(render_mode="human")
    with pytest.warns(UserWarning, match="no display"):
        env.reset(seed=0)
    env.step(np.zeros(2))
    env.close()


def test_import_prints_nothing() -> None:
    out = subprocess.run(
        [sys.executable, "-c", "import occgrid_env"], capture_output=True, text=True, check=True
    )
    assert out.stdout == "" and out.stderr == ""


def test_map_observation_is_the_belief_north_up_with_the_robot() -> None:
    env = env_in(wall_world(), observe_map=True, map_obs_size=40, sonar={"noise_std": 0.0})
    obs, _ = env.reset(seed=0)
    image = obs["map"]
    grid = env.grid
    xmin, ymin, xmax, ymax = grid.bounds  # square here: 1.1 m, 40 pixels
    pitch = (xmax - xmin) / 40
    row = int((ymax - 0.30) / pitch)  # north up: rows count down from ymax
    col = int((0.30 - xmin) / pitch)
    assert image[2, row, col] == 255 and image[2].sum() <= 9 * 255
    # Each pixel shows the most occupied cell under it: a pixel over explored free cells
    # only reads free, and the 2 cm wall survives the 2.75 cm pixels.
    probabilities, explored = grid.probabilities, grid.explored
    for c in range(col, 40):
        x0, y1 = xmin + c * pitch, ymax - row * pitch
        r0, c0 = grid.world_to_cell(x0 + 1e-6, y1 - pitch + 1e-6)
        r1, c1 = grid.world_to_cell(x0 + pitch - 1e-6, y1 - 1e-6)
        under = probabilities[r0 : r1 + 1, c0 : c1 + 1]
        assert abs(int(image[0, row, c]) - int(255 * under.max())) <= 1
        assert (image[1, row, c] == 255) == bool(explored[r0 : r1 + 1, c0 : c1 + 1].any())
    assert image[0, row, col:].max() > 180  # the wall ahead is in the picture


def test_ego_map_is_the_pooled_belief_around_the_robot_heading_up() -> None:
    env = env_in(wall_world(), observe_ego_map=True, ego_map_pitch=0.05, sonar={"noise_std": 0.0})
    obs, _ = env.reset(seed=0)
    image = obs["ego_map"]
    assert image.shape == (2, 64, 64) and env.observation_space["ego_map"].shape == (2, 64, 64)
    grid = env.grid
    probabilities, explored = grid.probabilities, grid.explored
    x0, y0 = grid.origin
    # Heading 0 (east): image up is +x, image left is +y. Every pixel shows the 5 x 5 cell
    # block its centre falls in: the most occupied cell, explored if any is.
    for r in range(64):
        for c in range(64):
            x = 0.30 + (32 - r - 0.5) * 0.05
            y = 0.30 + (32 - c - 0.5) * 0.05
            br, bc = math.floor((y - y0) / 0.05), math.floor((x - x0) / 0.05)
            block = np.s_[5 * br : 5 * br + 5, 5 * bc : 5 * bc + 5]
            if not (0 <= 5 * br < grid.shape[0] and 0 <= 5 * bc < grid.shape[1]):
                assert image[0, r, c] == 127 and image[1, r, c] == 0
                continue
            assert abs(int(image[0, r, c]) - int(255 * probabilities[block].max())) <= 1
            assert (image[1, r, c] == 255) == bool(explored[block].any())
    # The wall 10 cm ahead: two pixels above the centre, occupied; nothing behind.
    assert image[0, 29:32, 31:33].max() > 180
    assert image[0, 33:, :].max() < 180


@pytest.mark.parametrize("gamma", [1.0, 0.9])
def test_ego_map_kept_up_to_date_incrementally_equals_pooling_the_whole_grid(
    gamma: float,
) -> None:
    """The env's incremental ego_map against a whole-grid max-pool, every step and reset."""
    from occgrid_env.observations import LocalMapObservation

    env = gym.make("OccGrid-Maze-v0", observe_ego_map=True, grid={"gamma": gamma}).unwrapped
    cfg = env.config
    whole = LocalMapObservation(
        cfg.ego_map_size, round(cfg.ego_map_pitch / cfg.grid.resolution), incremental=False
    )
    rng = np.random.default_rng(1)
    for seed in (0, 1):
        obs, _ = env.reset(seed=seed)
        for t in range(150):
            if t % 5 == 4:  # an observation skipped, as ActionRepeat does
                env.skip_next_observation()
                obs, *_ = env.step(rng.uniform(-1, 1, 2))
                assert not obs["ego_map"].any()
                obs = env.observe()
                continue
            expected = whole.observe(env.grid, env.odometry.pose)
            np.testing.assert_array_equal(obs["ego_map"], expected)
            obs, *_ = env.step(np.array([1.0, 0.6]) if t % 40 < 20 else rng.uniform(-1, 1, 2))


def test_skipping_some_observation_keys_zeroes_them_alone_and_later_ones_are_right() -> None:
    """``skip_next_observation(keys)``: those keys are zeros, the rest as without skipping."""
    kwargs: dict = dict(observe_local_map=True, observe_ego_map=True, grid={"gamma": 0.95})
    skipping: Any = gym.make("OccGrid-Maze-v0", **kwargs).unwrapped
    plain: Any = gym.make("OccGrid-Maze-v0", **kwargs).unwrapped
    with pytest.raises(ValueError, match=r"\['wheels'\].*'sonar', 'odometry'"):
        skipping.skip_next_observation(["ego_map", "wheels"])
    skipping.reset(seed=2)
    plain.reset(seed=2)
    rng = np.random.default_rng(2)
    for t in range(120):
        action = rng.uniform(-1, 1, 2)
        skipped = ("ego_map", "local_map") if t % 4 else ("ego_map",) if t % 8 else ()
        if skipped:
            skipping.skip_next_observation(skipped)
        obs, *_ = skipping.step(action)
        expected, *_ = plain.step(action)
        assert list(obs) == list(expected)
        for key in expected:
            if key in skipped:
                assert obs[key].shape == expected[key].shape and not obs[key].any()
            else:
                np.testing.assert_array_equal(obs[key], expected[key])
    assert expected["ego_map"].any() and expected["local_map"].any()


def test_pushing_against_a_wall_earns_no_exploration_reward() -> None:
    """Encoders keep counting against a wall, so the estimate drifts through it; the reward
    must not pay for the belief cells that drift paints."""
    env = env_in(wall_world(), sonar={"noise_std": 0.0})
    env.reset(seed=0)
    for _ in range(60):  # reach the wall and settle
        env.step(np.array([1.0, 1.0]))
    total = 0.0
    new_belief = 0
    for _ in range(100):
        _, _, _, _, info = env.step(np.array([1.0, 1.0]))
        total += info["rewards"]["explore"]
        new_belief += info["new_cells"]
    assert info["in_contact"]
    assert new_belief > 0  # the drifting estimate does paint new belief cells
    assert total == pytest.approx(0.0, abs=1e-9)


def test_env_takes_a_world_object() -> None:
    """A generated layout goes to the env as it is, through gym.make too (no map files)."""
    world = occgrid_env.generate_world(np.random.default_rng(4), kind="rooms", size=0.6)
    env = gym.make("OccGrid-v0", world=world, max_episode_steps=5)
    assert env.unwrapped.config.world.name == world.name  # type: ignore[attr-defined]
    _, info = env.reset(seed=0)
    assert env.unwrapped.world is world  # type: ignore[attr-defined]
    assert world.start_pose is not None
    np.testing.assert_allclose(info["true_pose"], world.start_pose, atol=1e-9)
    # The same world given twice, the same episode.
    again = gym.make("OccGrid-v0", world=world, max_episode_steps=5)
    a = [env.step(np.array([0.5, 0.3]))[4]["true_pose"] for _ in range(3)]
    again.reset(seed=0)
    b = [again.step(np.array([0.5, 0.3]))[4]["true_pose"] for _ in range(3)]
    np.testing.assert_array_equal(a, b)
    # A World whose start pose the robot does not fit in is refused at construction.
    blocked = World("blocked", np.ones((20, 20), dtype=bool), 0.01, (0.0, 0.0), (0.1, 0.1, 0.0))
    with pytest.raises(ValueError, match="blocked"):
        OccGridEnv(world=blocked)

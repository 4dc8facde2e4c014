"""The odometry calibration bench (agents.calibration) and the explorers' use of it."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import occgrid_env  # noqa: F401  (registers the envs)
from agents import make_explorer
from agents.calibration import bench_calibration, calibrate_odometry
from agents.scan_matching import CorrelativeConfig, FilterConfig
from agents.slam import LoopClosingMapper

AXLE = 0.052  # the robot's default axle length (m)


def _config(world: str = "OccGrid-Maze-v0", **odometry: Any) -> Any:
    return gym.make(world, config={"odometry": odometry}).unwrapped.config


@pytest.mark.parametrize(
    ("scale", "diameters", "wheelbase"), [(0.95, 1.002, 0.97), (1.05, 0.997, 1.03)]
)
def test_bench_recovers_the_systematic_factors_of_noise_free_odometry(
    scale: float, diameters: float, wheelbase: float
) -> None:
    config = _config(
        travel_noise_std=0.0,
        slip_std=0.0,
        wheel_scale=scale,
        wheel_diameter_ratio=diameters,
        wheelbase_ratio=wheelbase,
    )
    found = calibrate_odometry(config, squares=1)
    # The odometry model's factors: distances scale by the wheels' scale, turns by it over
    # the wheelbase's error, and unequal wheels (Borenstein's E_d) curve the path.
    assert found.distance == pytest.approx(scale, abs=5e-4)
    assert found.turn == pytest.approx(scale / wheelbase, abs=1e-4)
    curve = (diameters - 1) / (wheelbase * AXLE) * scale
    assert found.turn_per_metre == pytest.approx(curve, rel=0.02)
    assert found.residual_m < 1e-3
    assert found.heading_noise_per_metre < 1e-5  # nothing random to measure


def test_calibrated_factors_cut_the_dead_reckoning_error_of_another_drive() -> None:
    """Integrated with the bench's factors, the odometry of squares the fit never saw (other
    seeds, the default noisy odometry) stays closer to the truth: the systematic part of
    its error is gone, the wheels' random part stays (about 1.6 cm here against 4.0)."""
    from agents import calibration as cal

    config = _config()
    found = calibrate_odometry(config, seed=0)
    raw_errors, corrected_errors = [], []
    bench = cal._bench_env(config, 0.5)
    try:
        for k in range(4):
            odo, start, marks, truths = cal._drive_square(bench, 0.5, 1 - 2 * (k % 2), 0.5, 50 + k)
            steps = cal._increments(odo)
            raw = cal._integrate(start, steps, np.array([1.0, 1.0, 0.0]))[marks]
            fixed = cal._integrate(start, steps, np.array(found.factors))[marks]
            raw_errors.extend(np.hypot(*(raw[:, :2] - truths[:, :2]).T))  # at every corner
            corrected_errors.extend(np.hypot(*(fixed[:, :2] - truths[:, :2]).T))
    finally:
        bench.close()
    assert np.mean(raw_errors) > 0.03  # the default odometry's systematic error is large
    assert np.mean(corrected_errors) < np.mean(raw_errors) / 2


def test_the_bench_tracks_the_robot_and_is_reproducible() -> None:
    first = calibrate_odometry(_config(), seed=3)
    assert calibrate_odometry(_config(), seed=3) == first  # same seed, same numbers
    other = calibrate_odometry(_config(wheel_scale=0.97), seed=3)
    assert other.distance - first.distance == pytest.approx(0.97 - 0.915, abs=3e-3)
    assert first.heading_noise_per_metre > 0  # the default wheels' random travel error
    widened = first.filter_config(FilterConfig())
    assert widened.start_factors == first.factors
    assert widened.scale_sigma >= 3 * max(first.distance_sd, first.turn_sd)
    assert widened.drift_noise == max(FilterConfig().drift_noise, first.heading_noise_per_metre)


def test_one_calibration_per_robot_whatever_the_world() -> None:
    maze = bench_calibration(_config("OccGrid-Maze-v0"))
    assert bench_calibration(_config("OccGrid-Office-v0")) is maze
    assert bench_calibration(_config("OccGrid-Office-v0", wheel_scale=0.9)) is not maze


@pytest.mark.parametrize(
    ("kwargs", "named"),
    [({"squares": 0}, "squares"), ({"side": 0.0}, "side"), ({"speed": 2.0}, "speed")],
)
def test_bad_bench_settings_raise_naming_them(kwargs: dict[str, Any], named: str) -> None:
    with pytest.raises(ValueError, match=named):
        calibrate_odometry(_config(), **kwargs)


@pytest.mark.parametrize(
    ("name", "mapper_kind"),
    [("value_iteration", "correlative"), ("frontier", "correlative"), ("frontier", "graph")],
)
def test_explorers_own_map_filter_starts_from_the_bench_unless_told_not_to(
    name: str, mapper_kind: str
) -> None:
    """The planning explorers' own map (and the graph mapper's front end) start their filter
    from the bench calibration by default, from the plain priors with ``none``."""
    env = gym.make("OccGrid-Maze-v0")
    env.reset(seed=0)
    explorer: Any = make_explorer(name, env, mapper_kind=mapper_kind)
    explorer.reset(seed=0)
    assert isinstance(explorer.mapper, LoopClosingMapper) == (mapper_kind == "graph")
    bench = bench_calibration(env.unwrapped.config)
    filter_config = explorer.mapper.config.filter
    assert filter_config.start_factors == bench.factors
    assert filter_config.scale_sigma < FilterConfig().scale_sigma
    plain: Any = make_explorer(name, env, mapper_kind=mapper_kind, odometry_calibration="none")
    plain.reset(seed=0)
    assert plain.mapper.config.filter == FilterConfig()
    # Matcher settings given to the explorer are the own map's, with the bench over them.
    tuned: Any = make_explorer(name, env, mapper_kind=mapper_kind)
    tuned.matcher_settings = CorrelativeConfig(point_sigma=0.02)
    tuned.reset(seed=0)
    assert tuned.mapper.config.point_sigma == 0.02
    assert tuned.mapper.config.filter == filter_config
    with pytest.raises(ValueError, match="odometry_calibration.*'bench', 'none'"):
        make_explorer(name, env, odometry_calibration="umbmark")


def test_the_ppo_explorers_own_map_takes_the_bench_only_when_asked() -> None:
    pytest.importorskip("stable_baselines3")
    env = gym.make("OccGrid-Maze-v0", observe_local_map=True, observe_ego_map=True)
    env.reset(seed=0)
    asked: Any = make_explorer("ppo", env, mapper_kind="correlative", odometry_calibration="bench")
    asked.reset(seed=0)
    assert (
        asked.mapper.config.filter.start_factors == bench_calibration(env.unwrapped.config).factors
    )
    default: Any = make_explorer("ppo", env, mapper_kind="correlative")
    default.reset(seed=0)  # as its own-map policies were trained
    assert default.mapper.config.filter == FilterConfig()
    # Matcher settings given to the explorer are its own map's, as the planning explorers'.
    asked.matcher_settings = CorrelativeConfig(point_sigma=0.02)
    asked.reset(seed=0)
    assert asked.mapper.config.point_sigma == 0.02
    assert (
        asked.mapper.config.filter.start_factors == bench_calibration(env.unwrapped.config).factors
    )
    assert default.mapper.config.point_sigma != 0.02
    with pytest.raises(ValueError, match="odometry_calibration"):
        make_explorer("ppo", env, odometry_calibration="x")

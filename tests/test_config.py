"""Config files in configs/env load, and the documented defaults are the real defaults."""

from __future__ import annotations

from pathlib import Path

import pytest

from occgrid_env import ConfigError, EnvConfig, OdometryConfig, make_config

CONFIGS = Path(__file__).resolve().parents[1] / "configs" / "env"


def test_default_yaml_documents_the_real_defaults() -> None:
    assert make_config(CONFIGS / "default.yaml") == EnvConfig()


@pytest.mark.parametrize("path", sorted(CONFIGS.glob("*.yaml")), ids=lambda p: p.name)
def test_every_env_config_loads(path: Path) -> None:
    make_config(path)


def test_overrides_win_over_the_file_and_sections_may_be_dataclasses() -> None:
    config = make_config(
        CONFIGS / "dynamic.yaml", grid={"eps": 0.3}, odometry=OdometryConfig.ideal(), world="office"
    )
    assert config.grid.gamma == 0.999 and config.grid.eps == 0.3
    assert config.odometry == OdometryConfig.ideal()
    assert config.world.name == "office"


def test_default_world_is_kept_unless_named() -> None:
    assert make_config(default_world="random", world={"size": 1.5}).world.name == "random"
    assert make_config(default_world="random", world="maze").world.name == "maze"


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"grid": {"eps": 0.7}}, r"grid\.eps"),
        ({"sonar": {"n_beams": 0}}, r"sonar\.n_beams"),
        ({"robot": {"max_speed": 5.0}}, r"robot\.max_speed"),
        ({"world": {"kind": "castle"}}, r"world\.kind"),
        ({"coverage_target": 1.5}, "coverage_target"),
        ({"local_map_size": 20}, "local_map_size"),
        ({"ego_map_pitch": 0.001}, "ego_map_pitch"),
        ({"ego_map_size": 600}, "ego_map_size"),
        ({"observe_map": "yes"}, "observe_map"),
        ({"grid": 3}, "grid must be a mapping"),
        ({"odometry": {"wheel_scale": float("nan")}}, r"odometry\.wheel_scale"),
    ],
)
def test_impossible_values_name_the_key(overrides: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        make_config(**overrides)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"robot": {"physics_substeps": True}}, r"robot\.physics_substeps=True .*integer in"),
        ({"robot": {"physics_substeps": 4.0}}, r"robot\.physics_substeps=4\.0 .*integer in"),
        ({"robot": {"radius": "big"}}, r"robot\.radius='big' .*finite number > 0"),
        ({"robot": {"control_dt": [0.1]}}, r"robot\.control_dt=\(0\.1,\) .*finite number"),
        ({"sonar": {"n_beams": "24"}}, r"sonar\.n_beams='24' .*integer in \[1, 360\]"),
        ({"sonar": {"noise_std": "0.1"}}, r"sonar\.noise_std='0\.1' .*finite number >= 0"),
        ({"sonar": {"dropout_prob": False}}, r"sonar\.dropout_prob=False .*in \[0\.0, 1\.0\]"),
        ({"odometry": {"wheel_scale": "1"}}, r"odometry\.wheel_scale='1' .*in \[0\.5, 1\.5\]"),
        ({"grid": {"clamp_min": "low"}}, r"grid\.clamp_min='low' .*log-odds < 0, or null"),
        ({"grid": {"prior": None}}, r"grid\.prior=None .*in \(0, 1\)"),
        ({"reward": {"time": None}}, r"reward\.time=None .*finite number"),
        ({"world": {"size": True}}, r"world\.size=True .*side in m in \(0, 20\.48\]"),
        ({"world": {"start_pose": ["a", 0, 0]}}, r"world\.start_pose=.*finite numbers"),
        ({"world": {"start_pose": [True, 0.1, 0]}}, r"world\.start_pose=.*finite numbers"),
        ({"world": {"start_pose": 0.5}}, r"world\.start_pose=0\.5 .*finite numbers"),
        ({"world": {"random_start": 1}}, r"world\.random_start=1 .*true or false"),
        ({"world": {"kind": ["maze"]}}, r"world\.kind=.*one of"),
        ({"coverage_target": "all"}, r"coverage_target='all' .*in \(0, 1\]"),
        ({"local_map_size": True}, r"local_map_size=True .*integer in \[36, 512\]"),
        ({"ego_map_pitch": "5cm"}, r"ego_map_pitch='5cm' .*finite pixel side"),
    ],
)
def test_values_of_the_wrong_type_name_the_key_and_what_is_valid(
    overrides: dict, message: str
) -> None:
    with pytest.raises(ConfigError, match=message) as info:
        make_config(**overrides)
    assert not str(info.value).startswith("config:")


def test_a_yaml_boolean_is_not_a_number(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text("robot:\n  physics_substeps: yes\n")  # YAML 1.1 reads yes as true
    with pytest.raises(ConfigError, match=r"robot\.physics_substeps=True"):
        make_config(path)


def test_the_dataclasses_check_types_when_built_directly() -> None:
    from occgrid_env import EnvConfig, RobotConfig, SonarConfig

    with pytest.raises(ConfigError, match=r"robot\.physics_substeps=True"):
        RobotConfig(physics_substeps=True)
    with pytest.raises(ConfigError, match=r"sonar\.max_range='far'"):
        SonarConfig(max_range="far")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"observe_map='yes' .*true or false"):
        EnvConfig(observe_map="yes")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"robot=\{.*\} .*RobotConfig"):
        EnvConfig(robot={"radius": 0.03})  # type: ignore[arg-type]
    # numpy scalars are numbers like any other
    import numpy as np

    config = make_config(
        robot={"physics_substeps": np.int64(8)}, sonar={"max_range": np.float32(1)}
    )
    assert type(config.robot.physics_substeps) is int and type(config.sonar.max_range) is float


def test_sizes_that_cannot_fit_in_memory_fail_at_once_naming_the_key() -> None:
    from occgrid_env import OccGridEnv

    with pytest.raises(ConfigError, match=r"grid\.resolution=0\.0001 .*>= 0\.001"):
        make_config(grid={"resolution": 1e-4})
    with pytest.raises(ConfigError, match=r"world\.size=1000\.0 .*\(0, 20\.48\]"):
        make_config(world={"size": 1000})
    # A fine grid over a large world: caught when the env is made, before any allocation.
    with pytest.raises(ConfigError, match=r"grid\.resolution.*16,777,216"):
        OccGridEnv(default_world="random", world={"size": 20.0}, grid={"resolution": 0.002})
    with pytest.raises(ConfigError, match=r"grid\.resolution.*4096 x 4096"):
        OccGridEnv(default_world="maze", grid={"resolution": 0.001, "margin": 2.0})


def test_exponents_without_a_dot_read_as_numbers(tmp_path: Path) -> None:
    # PyYAML (YAML 1.1) reads 1e-4 as a string; the configs, overrides and map files take it
    # as the number it is, as YAML 1.2 and yaml-cpp (ROS's map_server) do.
    from occgrid_env.config import load_yaml, parse_assignments
    from occgrid_env.yaml_text import parse_yaml

    assert parse_yaml("[1e-4, 2E+3, -5e0, 1.5e3, 3, 1.5, '1e-4', e5]") == [
        1e-4, 2000.0, -5.0, 1500.0, 3, 1.5, "1e-4", "e5"
    ]  # fmt: skip
    path = tmp_path / "env.yaml"
    path.write_text("odometry: {travel_noise_std: 2e-3}\n")
    assert make_config(load_yaml(path)).odometry.travel_noise_std == 2e-3
    overrides = parse_assignments(["odometry.slip_std=1e-3"], "--set", "a.b=1")
    assert make_config(overrides).odometry.slip_std == 1e-3

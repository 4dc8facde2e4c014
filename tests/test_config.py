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

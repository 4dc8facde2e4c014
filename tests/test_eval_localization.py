"""scripts/eval_localization.py's options: matcher settings through the strict loader."""

from __future__ import annotations

import math

import pytest
from script_modules import load_script  # tests/ is on sys.path (pytest's prepend import mode)

from occgrid_env.config import ConfigError


@pytest.fixture(scope="module")
def script():
    return load_script("eval_localization")


def test_matcher_and_filter_assignments_build_one_config(script) -> None:
    assert script.matcher_config([], []) is None
    config = script.matcher_config(
        ["wall_heading.enabled=false", "window_xy=[0.01, 0.06]"], ["scale_sigma=0.002"]
    )
    assert config.wall_heading.enabled is False
    assert config.window_xy == (0.01, 0.06)
    assert config.filter.scale_sigma == 0.002
    assert config.wall_heading.gate == pytest.approx(math.radians(8.0))  # the rest: defaults


@pytest.mark.parametrize(
    ("matcher", "filters", "named"),
    [
        (["wall_heading.enabld=false"], [], "wall_heading.enabld.*valid keys in wall_heading"),
        (["wall_heading.sigma=-1"], [], "sigma must be a finite angle"),
        ([], ["scale_sigma=zero"], "scale_sigma"),
        (["window_xy"], [], "KEY=VALUE"),
    ],
)
def test_bad_assignments_exit_naming_the_key(script, matcher, filters, named) -> None:
    with pytest.raises(SystemExit, match=named):
        script.matcher_config(matcher, filters)


@pytest.mark.parametrize("probe", ["--true-heading", "--held-heading"])
def test_heading_probes_need_a_correlative_matcher(script, monkeypatch, capsys, probe) -> None:
    monkeypatch.setattr("sys.argv", ["eval_localization.py", probe, "--mapper", "scan_matching"])
    with pytest.raises(SystemExit):
        script.main()
    assert f"{probe} sets the correlative matcher's heading" in capsys.readouterr().err


def test_the_two_heading_probes_are_refused_together(script, monkeypatch, capsys) -> None:
    monkeypatch.setattr("sys.argv", ["eval_localization.py", "--true-heading", "--held-heading"])
    with pytest.raises(SystemExit):
        script.main()
    assert "two probes: choose one" in capsys.readouterr().err


@pytest.mark.parametrize("seconds", ["-1", "nan"])
def test_held_heading_refuses_impossible_seconds(script, monkeypatch, capsys, seconds) -> None:
    monkeypatch.setattr("sys.argv", ["eval_localization.py", "--held-heading", seconds])
    with pytest.raises(SystemExit):
        script.main()
    assert "--held-heading takes seconds >= 0" in capsys.readouterr().err


def test_held_heading_probe_keeps_the_error_of_the_first_walls(script) -> None:
    """A short run on a procedural layout: once walls were seen the heading's error stays
    the one it had then (a fraction of a degree this early; 0.2 deg on the machine this was
    written on), where the heading left to itself drifts further (0.75 deg there)."""
    plain = script.run("gen:rooms:5:size=1.5", 5, 20.0, "correlative")
    held = script.run("gen:rooms:5:size=1.5", 5, 20.0, "correlative", held_heading=math.inf)
    assert held["heading_abs_mean"] < math.radians(0.5)
    assert held["heading_abs_mean"] < plain["heading_abs_mean"]


def test_explorer_settings_are_checked_before_any_run(script) -> None:
    assert script.explorer_config([]) == {}
    assert script.explorer_config(["coastal_cost=0.2", "coastal_range=0.1"]) == {
        "coastal_cost": 0.2,
        "coastal_range": 0.1,
    }
    unknown = r"unknown setting\(s\) \['coastal'\]; valid: .*coastal_cost"
    with pytest.raises(TypeError, match=unknown):
        script.explorer_config(["coastal=0.2"])
    with pytest.raises(ValueError, match="coastal_cost must be >= 0"):
        script.explorer_config(["coastal_cost=-1"])
    with pytest.raises(ConfigError, match="--calibration and --mapper"):
        script.explorer_config(["odometry_calibration=none"])
    with pytest.raises(ConfigError, match="KEY=VALUE"):
        script.explorer_config(["coastal_cost"])

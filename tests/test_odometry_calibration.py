"""The default odometry error shows what the paper's Fig. 9 shows on a long drive."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "odometry_figures.py"


@pytest.fixture(scope="module")
def figures():
    spec = importlib.util.spec_from_file_location("odometry_figures", SCRIPT)
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_default_drive_matches_fig9(figures, tmp_path: Path) -> None:
    run = figures.drive(seed=0, config=None)
    stats = figures.summary(run)
    assert stats["route_m"] > 2.5
    assert 0.8 < stats["heading_error_max_deg"] < 6.0  # a few degrees, alternating
    assert 5.0 < stats["position_error_final_pct"] < 12.0  # "approaches 10 % of the route"
    figures.plot(run, tmp_path)
    assert (tmp_path / "fig8_trajectories.png").stat().st_size > 1000
    assert (tmp_path / "fig9_errors.png").stat().st_size > 1000


def test_ideal_odometry_has_no_error(figures, tmp_path: Path) -> None:
    config = tmp_path / "ideal.yaml"
    config.write_text(
        "odometry: {encoder_resolution: 0.0, wheel_scale: 1.0, wheel_diameter_ratio: 1.0,"
        " wheelbase_ratio: 1.0, slip_std: 0.0}\n"
    )
    stats = figures.summary(figures.drive(seed=0, config=str(config)))
    assert stats["position_error_final_pct"] < 0.1
    assert stats["heading_error_max_deg"] < 0.01

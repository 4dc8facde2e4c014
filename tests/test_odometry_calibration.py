"""The default odometry error shows what the paper's Fig. 9 shows on a long drive."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from script_modules import load_script  # tests/ is on sys.path (pytest's prepend import mode)


@pytest.fixture(scope="module")
def figures():
    return load_script("odometry_figures")


def test_default_drive_matches_fig9_on_average_over_seeds(figures, tmp_path: Path) -> None:
    """The paper: "Error in orientation alternates frequently and it reaches 3 degrees.
    Error in position increases faster in the direction of the movement and it approaches
    10% of the route travelled." """
    runs = [figures.drive(seed=seed, config=None) for seed in range(5)]
    stats = [figures.summary(run) for run in runs]
    assert all(s["route_m"] > 2.5 for s in stats)
    heading = np.array([s["heading_error_max_deg"] for s in stats])
    position = np.array([s["position_error_final_pct"] for s in stats])
    assert 2.0 < heading.mean() < 4.5  # reaches about 3 deg
    assert 8.0 < position.mean() < 11.0  # approaches 10 % of the route
    # Non-systematic error: the seeds drift differently, in heading and in position.
    assert heading.std(ddof=1) > 0.3
    finals = np.array([run["est"][-1, :2] - run["true"][-1, :2] for run in runs])
    assert np.ptp(finals[:, 1]) > 0.02  # across the route: > 2 cm apart
    # Along the direction of travel most (the route runs along +x).
    assert np.all(np.abs(finals[:, 0]) > np.abs(finals[:, 1]))
    figures.plot(runs, tmp_path)
    assert (tmp_path / "fig8_trajectories.png").stat().st_size > 1000
    assert (tmp_path / "fig9_errors.png").stat().st_size > 1000


def test_ideal_odometry_has_no_error(figures, tmp_path: Path) -> None:
    config = tmp_path / "ideal.yaml"
    config.write_text(
        "odometry: {encoder_resolution: 0.0, wheel_scale: 1.0, wheel_diameter_ratio: 1.0,"
        " wheelbase_ratio: 1.0, slip_std: 0.0, travel_noise_std: 0.0}\n"
    )
    stats = figures.summary(figures.drive(seed=0, config=str(config)))
    assert stats["position_error_final_pct"] < 0.1
    assert stats["heading_error_max_deg"] < 0.01

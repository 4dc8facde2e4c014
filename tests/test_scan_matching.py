"""The scan matcher and the odometry-calibrating filter, against ground truth."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from agents import make_explorer
from agents.localization import ScanMatchingMapper, build_own_mapper
from agents.scan_matching import (
    CalibratingFilter,
    CorrelativeConfig,
    CorrelativeMapper,
    FilterConfig,
    LikelihoodField,
    correlative_search,
    cost_terms,
)
from agents.slam import LoopClosingConfig, LoopClosingMapper
from occgrid_env.mapping import OccupancyGrid
from occgrid_env.robot import wrap_angle


def _corner_field() -> LikelihoodField:
    """Two walls, x = 0.6 and y = 0.4, as two long segments; everything seen free."""
    field = LikelihoodField((400, 400), 0.0025, (0.0, 0.0), reach=0.03, unknown_distance=0.003)
    xs = np.array([0.6, 0.6, 0.3, 0.7])
    ys = np.array([0.3, 0.7, 0.4, 0.4])
    field.insert(xs, ys, np.array([[0, 1], [2, 3]]))
    field.set_known_free(np.ones(field.shape, dtype=bool), (slice(None), slice(None)))
    return field


def _points_seen_from(pose: np.ndarray) -> np.ndarray:
    """Robot-frame points on the two walls of :func:`_corner_field`."""
    wx = np.r_[np.full(8, 0.6), np.linspace(0.45, 0.58, 6)]
    wy = np.r_[np.linspace(0.42, 0.6, 8), np.full(6, 0.4)]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    dx, dy = wx - pose[0], wy - pose[1]
    return np.stack([c * dx + s * dy, -s * dx + c * dy], axis=1)


def test_field_holds_squared_distance_to_segments_not_to_their_ends() -> None:
    field = _corner_field()
    row, col = 200, int(0.6 / 0.0025) - 4  # 1.25 cm left of the wall x = 0.6, mid-segment
    x = field.origin[0] + (col + 0.5) * field.resolution
    assert field.hits[row, col] == pytest.approx((0.6 - x) ** 2, rel=1e-9)
    assert field.values[0, 0] == pytest.approx(field.cap)  # seen free, far from every wall


def test_field_stamps_every_cell_within_reach_of_a_segment_and_no_other() -> None:
    """The row-walk stamping against the squared distance of every cell to every segment."""
    field = LikelihoodField((90, 110), 0.0025, (0.1, 0.2), reach=0.03, unknown_distance=0.003)
    rng = np.random.default_rng(5)
    a = rng.uniform([0.1, 0.2], [0.375, 0.425], size=(40, 2))
    b = a + rng.uniform(-0.04, 0.04, size=(40, 2))
    b[:6] = a[:6]  # lone points
    b[6:12, 1] = a[6:12, 1]  # along a row
    b[12:18, 0] = a[12:18, 0]  # along a column
    a[18:20] = [[0.09, 0.21], [0.2, 0.44]]  # ends outside the field
    field.insert_segments(a[:, 0], a[:, 1], b[:, 0], b[:, 1])
    rows, cols = field.shape
    px = field.origin[0] + (np.arange(cols) + 0.5) * field.resolution
    py = field.origin[1] + (np.arange(rows) + 0.5) * field.resolution
    dx0 = px[None, :] - a[:, 0, None, None]
    dy0 = py[:, None] - a[:, 1, None, None]
    e = b - a
    length2 = (e**2).sum(axis=1)[:, None, None]
    t = np.where(length2 > 0, (dx0 * e[:, 0, None, None] + dy0 * e[:, 1, None, None]), 0.0)
    t = np.clip(np.divide(t, length2, out=np.zeros_like(t), where=length2 > 0), 0.0, 1.0)
    dx = np.where(length2 > 0, dx0 - t * e[:, 0, None, None], dx0)
    dy = np.where(length2 > 0, dy0 - t * e[:, 1, None, None], dy0)
    expected = np.minimum((dx * dx + dy * dy).min(axis=0), field.cap)
    np.testing.assert_array_equal(field.hits, expected)
    assert np.count_nonzero(field.hits < field.cap) > 1000  # the segments left their marks


def test_unknown_space_costs_the_unknown_distance_at_most() -> None:
    field = LikelihoodField((40, 40), 0.01, (0.0, 0.0), reach=0.03, unknown_distance=0.004)
    assert np.all(field.values == pytest.approx(0.004**2))
    with pytest.raises(ValueError, match="unknown_distance"):
        LikelihoodField((4, 4), 0.01, (0.0, 0.0), reach=0.03, unknown_distance=0.05)


def test_correlative_search_and_refinement_recover_an_offset_pose() -> None:
    field = _corner_field()
    true = np.array([0.5, 0.5, 0.3])
    points = _points_seen_from(true)
    predicted = true + np.array([0.012, -0.008, math.radians(2.0)])
    weak = np.diag([1.0, 1.0, 1.0])  # a prior too weak to matter
    steps = (0.0025, math.radians(0.5))
    best, _ = correlative_search(
        field, points, predicted, weak, (0.03, math.radians(6)), steps, 0.5 / 0.006**2
    )
    assert np.hypot(*(best[:2] - true[:2])) < 0.0025
    assert abs(best[2] - true[2]) < math.radians(0.75)
    # One Newton step on the differenced cost brings the position within a millimetre.
    hess, grad, _ = cost_terms(field, points, best, steps)
    refined = best - np.linalg.solve(hess, grad)
    assert np.hypot(*(refined[:2] - true[:2])) < 0.001
    assert abs(refined[2] - true[2]) < math.radians(0.75)


def _match_step_by_step(mapper: CorrelativeMapper, points: np.ndarray) -> None:
    """What ``CorrelativeMapper._match`` does, as separate calls (the compiled pass's oracle)."""
    cfg, filt = mapper.config, mapper.filter
    assert filt is not None
    cov = filt.pose_cov
    prior_info = np.linalg.inv(cov + np.diag([1e-10, 1e-10, 1e-10]))
    sd_xy = 3.0 * max(math.sqrt(cov[0, 0]), math.sqrt(cov[1, 1]))
    sd_theta = 3.0 * math.sqrt(cov[2, 2])
    (xy_low, xy_high), (t_low, t_high) = cfg.window_xy, cfg.window_theta
    window = (min(max(sd_xy, xy_low), xy_high), min(max(sd_theta, t_low), t_high))
    weight = 0.5 / cfg.point_sigma**2
    steps = (cfg.step_xy, cfg.step_theta)
    at, _ = correlative_search(
        mapper.field, points, filt.pose, prior_info, window, steps, weight, cfg.levels
    )
    state, covariance = filt.state.copy(), filt.cov.copy()
    for _ in range(cfg.iterations):
        filt.state, filt.cov = state.copy(), covariance.copy()
        hess, grad, _ = cost_terms(mapper.field, points, at, steps)
        filt.update(at, weight * hess, weight * grad)
        at = filt.pose


@pytest.mark.parametrize("sigma", [0.002, 0.02])
def test_compiled_match_equals_the_search_and_updates_called_one_by_one(sigma: float) -> None:
    true = np.array([0.45, 0.52, 0.1])
    points = _points_seen_from(true)
    config = CorrelativeConfig(min_support=0)
    mappers = []
    for _ in range(2):
        mapper = CorrelativeMapper(
            OccupancyGrid((160, 160), 0.005, (0.0, 0.0)), np.zeros(1), 0.0, 0.15, config
        )
        mapper.field = _corner_field()
        mapper.filter = CalibratingFilter(true + [0.006, -0.004, 0.02])
        mapper.filter.cov[:3, :3] += np.diag([sigma**2, sigma**2, (10 * sigma) ** 2])
        mappers.append(mapper)
    mappers[0]._match(points)
    _match_step_by_step(mappers[1], points)
    assert mappers[0].matched
    np.testing.assert_array_equal(mappers[0].filter.state, mappers[1].filter.state)
    np.testing.assert_array_equal(mappers[0].filter.cov, mappers[1].filter.cov)
    # A wide prior lets the scan put the pose right; a tight one still moves it towards it.
    error = np.hypot(*(mappers[0].filter.state[:2] - true[:2]))
    assert error < (0.003 if sigma > 0.01 else 0.9 * math.hypot(0.006, 0.004))


def test_a_strong_prior_keeps_the_prediction() -> None:
    field = _corner_field()
    true = np.array([0.5, 0.5, 0.3])
    predicted = true + np.array([0.01, 0.0, 0.0])
    strong = np.diag([1e12, 1e12, 1e12])
    best, _ = correlative_search(
        field,
        _points_seen_from(true),
        predicted,
        strong,
        (0.03, math.radians(6)),
        (0.0025, math.radians(0.5)),
        1.0,
    )
    np.testing.assert_allclose(best, predicted, atol=1e-12)


def test_filter_learns_the_distance_scale_from_pose_measurements() -> None:
    # The odometry overstates every metre by 10 %; a sensor measures the position along x.
    f = CalibratingFilter(np.zeros(3), FilterConfig())
    true_x = 0.0
    for _ in range(300):
        f.predict(0.011, 0.0)  # odometry says 11 mm
        true_x += 0.010  # the robot moved 10 mm
        info = np.diag([1.0 / 0.002**2, 0.0, 0.0])  # x only: a wall ahead
        f.update(np.array([true_x, 0.0, 0.0]), info, np.zeros(3))
    assert f.state[3] == pytest.approx(1.0 / 1.1, abs=0.005)
    assert f.pose[0] == pytest.approx(true_x, abs=0.002)


def test_filter_update_leaves_unobserved_directions_alone() -> None:
    f = CalibratingFilter(np.zeros(3))
    f.predict(0.05, 0.0)
    before = f.pose
    # A measurement that fixes y only (a wall beside a corridor running along x).
    f.update(before + np.array([0.0, 0.003, 0.0]), np.diag([0.0, 1e6, 0.0]), np.zeros(3))
    assert f.pose[0] == pytest.approx(before[0], abs=1e-9)
    assert f.pose[1] > before[1]


def test_filter_config_rejects_bad_values() -> None:
    with pytest.raises(ValueError, match="scale_bounds"):
        FilterConfig(scale_bounds=(1.1, 1.3))
    with pytest.raises(ValueError, match="turn_noise"):
        FilterConfig(turn_noise=0.0)
    with pytest.raises(ValueError, match="window_xy"):
        CorrelativeConfig(window_xy=(0.05, 0.01))
    with pytest.raises(ValueError, match="start_factors' distance and turn"):
        FilterConfig(start_factors=(1.5, 1.0, 0.0))
    with pytest.raises(ValueError, match="three finite numbers"):
        FilterConfig(start_factors=(1.0, math.nan, 0.0))
    # One number where two belong: the field is named, not Python's unpacking error.
    with pytest.raises(ValueError, match=r"scale_bounds must be two numbers \(low, high\)"):
        FilterConfig(scale_bounds=(0.5,))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"window_theta must be two numbers"):
        CorrelativeConfig(window_theta=(0.1, 0.2, 0.3))  # type: ignore[arg-type]


def test_filter_starts_from_a_calibration_and_a_tight_prior_holds_it() -> None:
    calibrated = (0.915, 0.9946, 0.0057)
    loose = CalibratingFilter(np.zeros(3), FilterConfig(start_factors=calibrated))
    np.testing.assert_array_equal(loose.state[3:], calibrated)
    tight = CalibratingFilter(
        np.zeros(3), FilterConfig(start_factors=calibrated, scale_sigma=1e-4, curve_sigma=1e-4)
    )
    for f in (loose, tight):
        for _ in range(20):
            f.predict(0.01, 0.0)  # odometry says 20 cm straight; a match says 19 cm
        f.update(np.array([0.19, 0.0, 0.0]), np.diag([1e6, 1e6, 1e4]), np.zeros(3))
    assert loose.state[3] == pytest.approx(0.19 / 0.2, abs=0.01)  # learned from the match
    assert tight.state[3] == pytest.approx(0.915, abs=1e-3)  # the calibration holds


def _drive(
    env_id: str, world: dict[str, object] | None, odometry: dict[str, float], seed: int, steps: int
) -> tuple[CorrelativeMapper, list[float], list[float], float]:
    """The wall follower drives; the mapper follows. Returns the mapper, its and dead
    reckoning's position errors per step, and the last heading error of the mapper."""
    kwargs: dict[str, Any] = {"odometry": odometry}
    if world is not None:
        kwargs["world"] = world
    env = gym.make(env_id, **kwargs)
    explorer = make_explorer("wall_follower", env)
    obs, info = env.reset(seed=seed)
    explorer.reset(seed)
    u: Any = env.unwrapped
    mapper = CorrelativeMapper(u.grid, explorer.sonar_angles, explorer.robot_radius, 0.15)
    mapper.update(obs["odometry"][:3], obs["sonar"])
    errors, odometry_errors = [], []
    for _ in range(steps):
        obs, _, _, _, info = env.step(explorer.act(obs))
        pose = mapper.update(obs["odometry"][:3], obs["sonar"])
        errors.append(float(np.hypot(*(pose[:2] - info["true_pose"][:2]))))
        odometry_errors.append(
            float(np.hypot(*(info["estimated_pose"][:2] - info["true_pose"][:2])))
        )
    heading = abs(wrap_angle(pose[2] - info["true_pose"][2]))
    return mapper, errors, odometry_errors, heading


def test_matcher_keeps_the_heading_that_a_wheelbase_error_loses() -> None:
    # The scenario of the built-in matcher's test: with the wheelbase 1 % long the
    # odometry overstates every turn by 10 % and loses its heading within 1,000 steps.
    # Systematic drift only (this test predates the travel noise of the default odometry).
    drifting = {
        "wheel_scale": 0.92,
        "wheelbase_ratio": 1.01,
        "wheel_diameter_ratio": 1.001,
        "slip_std": 0.005,
        "travel_noise_std": 0.0,
    }
    mapper, errors, odometry_errors, heading = _drive("OccGrid-Maze-v0", None, drifting, 1, 1000)
    assert odometry_errors[-1] > 0.10
    assert heading < math.radians(3)
    assert errors[-1] < 0.02
    # The turn factor learned is the true one, wheel scale over wheelbase ratio.
    assert mapper.scale[1] == pytest.approx(0.92 / 1.01, abs=0.01)


def test_matcher_bounds_the_drift_of_a_large_wheel_scale_error() -> None:
    """A scripted drive (the wall follower) in a procedural layout the matcher was not tuned on.

    The wheels are 12 % smaller than the odometry believes and the wheelbase 2 % longer:
    dead reckoning overstates every distance by 14 % and every turn by 16 %.
    """
    drifting = {
        "wheel_scale": 0.88,
        "wheelbase_ratio": 1.02,
        "slip_std": 0.005,
        "travel_noise_std": 0.0,  # systematic drift only, as the docstring says
    }
    world = {"kind": "rooms", "size": 1.0, "clutter": 0.5}
    mapper, errors, odometry_errors, _ = _drive("OccGrid-Random-v0", world, drifting, 123, 1500)
    assert max(odometry_errors) > 0.5  # dead reckoning is lost by half a metre
    assert max(errors) < 0.25 * max(odometry_errors)
    assert mapper.scale[0] == pytest.approx(0.88, abs=0.02)  # the distance factor is learned


def test_explorers_take_the_correlative_mapper_by_mapper_kind() -> None:
    env = gym.make("OccGrid-Tiny-v0")
    explorer: Any = make_explorer("value_iteration", env)
    explorer.mapper_kind = "correlative"
    obs, _ = env.reset(seed=0)
    explorer.reset(0)
    assert isinstance(explorer.mapper, CorrelativeMapper)
    for _ in range(20):
        obs, *_ = env.step(explorer.act(obs))
    assert explorer.mapper.pose is not None and explorer.belief is explorer.mapper.grid
    # A bad kind fails when it is set, by either way in, and leaves the explorer as it was.
    with pytest.raises(ValueError, match="unknown mapper_kind 'kalman'; valid: scan_matching"):
        explorer.mapper_kind = "kalman"
    assert explorer.mapper_kind == "correlative"
    with pytest.raises(ValueError, match="unknown mapper_kind 'kalman'"):
        make_explorer("frontier", env, mapper_kind="kalman")
    # The config field is what the benchmark's explorer options set.
    older = make_explorer("frontier", env, mapper_kind="scan_matching")
    older.reset(0)
    assert isinstance(older.mapper, ScanMatchingMapper)
    # Matcher settings go to a correlative mapper or the graph mapper's front end, and to no
    # other kind.
    tuned = CorrelativeConfig(filter=FilterConfig(start_factors=(0.95, 1.0, 0.0)))
    mapper = build_own_mapper("correlative", explorer, tuned)
    assert isinstance(mapper, CorrelativeMapper) and mapper.config is tuned
    graph = build_own_mapper("graph", explorer, tuned)
    assert isinstance(graph, LoopClosingMapper) and graph.config is tuned
    assert graph.back.node_interval == LoopClosingConfig().node_interval  # back end: defaults
    with pytest.raises(ValueError, match="for mapper_kind 'correlative' or 'graph', not 'scan_"):
        build_own_mapper("scan_matching", explorer, tuned)


def test_erode_square_is_scipys_binary_erosion() -> None:
    from scipy import ndimage

    from agents.scan_matching import _erode_square

    rng = np.random.default_rng(3)
    for shape, m, p in [
        ((51, 51), 2, 0.9),
        ((7, 30), 1, 0.7),
        ((3, 3), 2, 1.0),
        ((20, 9), 3, 0.95),
    ]:
        free = rng.random(shape) < p
        want = ndimage.binary_erosion(free, np.ones((2 * m + 1,) * 2, bool), border_value=0)
        np.testing.assert_array_equal(_erode_square(free, m), want)


def test_field_costs_follow_inserts_and_block_flags() -> None:
    # The costs are kept up to date as echoes arrive and free flags change, without a
    # refresh: they always equal a refresh of the whole field.
    rng = np.random.default_rng(0)
    field = LikelihoodField((80, 80), 0.0025, (0.0, 0.0), reach=0.03, unknown_distance=0.003)
    for _ in range(5):
        xs, ys = rng.uniform(0.02, 0.18, 6), rng.uniform(0.02, 0.18, 6)
        field.insert(xs, ys, np.array([[0, 1], [1, 2], [3, 4]]))
        rows, cols = np.nonzero(rng.random((20, 20)) < 0.3)
        field.set_known_free_blocks(rows, cols, rng.random(rows.size) < 0.5, 4)
        kept = field.values.copy()
        field.refresh((slice(None), slice(None)))
        np.testing.assert_array_equal(kept, field.values)
    with pytest.raises(ValueError, match="outside"):
        field.set_known_free_blocks(np.array([20]), np.array([0]), np.array([True]), 4)


def test_track_segments_join_a_beams_echoes_of_consecutive_scans() -> None:
    env = gym.make("OccGrid-Tiny-v0")
    explorer: Any = make_explorer("value_iteration", env)
    env.reset(seed=0)
    explorer.reset(0)
    grid = env.unwrapped.grid  # type: ignore[attr-defined]
    n = explorer.sonar_angles.size
    left = n // 4  # the beam at 90 degrees
    ranges = np.full(n, 0.15)
    ranges[left] = 0.05
    side = explorer.robot_radius + 0.05
    fields = {}
    for track in (False, True):
        mapper = CorrelativeMapper(
            grid,
            explorer.sonar_angles,
            explorer.robot_radius,
            0.15,
            CorrelativeConfig(track_segments=track),
        )
        mapper.update(np.array([0.2, 0.2, 0.0]), ranges)
        mapper.update(np.array([0.21, 0.2, 0.0]), ranges)  # 1 cm along the wall y = 0.2 + side
        fields[track] = mapper.field
    # Halfway between the two echoes, on the wall: 5 mm from either echo, on the track.
    f = fields[False]
    row = int((0.2 + side - f.origin[1]) / f.resolution)
    col = int((0.205 - f.origin[0]) / f.resolution)
    assert fields[False].hits[row, col] > 0.0035**2
    assert fields[True].hits[row, col] < 0.0015**2
    # Beyond the pair the two fields agree: the track adds the segment between them only.
    np.testing.assert_array_equal(
        fields[True].hits[:, : col - 10], fields[False].hits[:, : col - 10]
    )

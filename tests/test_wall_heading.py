"""The heading from rectilinear walls (agents.wall_heading), against known directions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_scan_matching import _drive  # tests/ is on sys.path (pytest's prepend import mode)

from agents.wall_heading import WallHeading, WallHeadingConfig

DEG = math.pi / 180


def wall_pieces(rng: np.random.Generator, world_angles: np.ndarray, heading: float) -> np.ndarray:
    """Robot-frame vectors 3 cm long along walls at ``world_angles``, seen at ``heading``,
    with the direction noise of two echo points 3 cm apart (2 mm range noise)."""
    noisy = world_angles + rng.normal(0.0, 5 * DEG, world_angles.size) - heading
    return 0.03 * np.stack([np.cos(noisy), np.sin(noisy)], axis=1)


def rectilinear(rng: np.random.Generator, direction: float, n: int) -> np.ndarray:
    """Directions of walls at ``direction + k * 90 deg``, one in six a corner's 45 deg."""
    angles = direction + rng.integers(0, 4, n) * 0.5 * math.pi
    corner = rng.random(n) < 1 / 6
    return np.where(corner, angles + 0.25 * math.pi, angles)


@pytest.mark.parametrize("direction_deg", [0.0, 17.0, -31.0])
def test_learns_the_walls_direction_at_a_sure_heading_then_measures_the_heading(
    direction_deg: float,
) -> None:
    rng = np.random.default_rng(4)
    wh = WallHeading(WallHeadingConfig(learn_segments=120))
    direction = direction_deg * DEG
    heading = 0.3
    while not wh.decided:  # the start: the heading is known (variance ~0)
        pieces = wall_pieces(rng, rectilinear(rng, direction, 4), heading)
        found = wh.measure(heading, 1e-8, pieces)
        assert found is None or wh.decided  # nothing measured while learning
    assert wh.rectilinear and wh.concentration > 0.6
    learnt = (wh.direction - direction + math.pi / 4) % (math.pi / 2) - math.pi / 4
    assert abs(learnt) < 1.0 * DEG
    # Later the estimate is 4 degrees too far left: the walls say so, to within a degree.
    truth = 1.2
    errors = []
    for _ in range(50):
        pieces = wall_pieces(rng, rectilinear(rng, direction, 4), truth)
        found = wh.measure(truth + 4 * DEG, (3 * DEG) ** 2, pieces)
        if found is not None:
            error, variance = found
            assert variance > 0
            errors.append(error)
    assert len(errors) > 40
    assert np.mean(errors) == pytest.approx(4 * DEG, abs=1.0 * DEG)


def test_walls_at_every_angle_are_not_rectilinear_and_nothing_is_measured() -> None:
    rng = np.random.default_rng(5)
    wh = WallHeading(WallHeadingConfig(learn_segments=200))
    results = []
    for _ in range(200):  # a world of curved walls: tangents in every direction
        angles = rng.uniform(-math.pi, math.pi, 3)
        results.append(wh.measure(0.0, 1e-6, wall_pieces(rng, angles, 0.0)))
    assert wh.decided and not wh.rectilinear and wh.direction is None
    assert wh.concentration < 0.3
    assert all(r is None for r in results)


def test_hexagonal_walls_are_not_rectilinear() -> None:
    """Walls at 0, 60 and 120 deg: four times those angles cancel out."""
    rng = np.random.default_rng(6)
    wh = WallHeading(WallHeadingConfig(learn_segments=150))
    for _ in range(100):
        angles = rng.integers(0, 3, 3) * (math.pi / 3)
        wh.measure(0.0, 1e-6, wall_pieces(rng, angles, 0.0))
    assert wh.decided and not wh.rectilinear


def doubtful(rng: np.random.Generator, n: int) -> np.ndarray:
    """Directions of walls at 0 + k * 90 deg with one piece in five at any angle (specks
    of furniture, stepped walls): a resultant length of about 0.5, between the bars."""
    angles = rectilinear(rng, 0.0, n)
    return np.where(rng.random(n) < 0.2, rng.uniform(-math.pi, math.pi, n), angles)


DEFERRING = WallHeadingConfig(learn_segments=150, defer_segments=600)


@pytest.mark.parametrize("later_walls", ["rectilinear", "curved"])
def test_a_doubtful_start_puts_the_decision_off_until_more_walls_are_seen(
    later_walls: str,
) -> None:
    """The first 150 pieces are between the bars: nothing is decided or measured, the
    direction still learnt; by 600 pieces rectilinear walls have raised the resultant
    (the heading is measured from then on) and curved ones have lowered it (never)."""
    rng = np.random.default_rng(18)
    wh = WallHeading(DEFERRING)
    found = [wh.measure(0.0, 1e-6, wall_pieces(rng, doubtful(rng, 3), 0.0)) for _ in range(60)]
    assert not wh.decided and wh.concentration is None  # 180 pieces seen
    assert wh.direction is not None and abs(wh.direction) < 2 * DEG
    later = []
    for _ in range(250):
        if later_walls == "rectilinear":
            angles = rectilinear(rng, 0.0, 3)
        else:
            angles = rng.uniform(-math.pi, math.pi, 3)
        later.append(wh.measure(0.0, 1e-6, wall_pieces(rng, angles, 0.0)))
    assert all(r is None for r in found)
    assert wh.decided and 0.0 < wh.concentration < DEFERRING.min_concentration
    if later_walls == "rectilinear":
        assert wh.rectilinear and wh.concentration >= DEFERRING.defer_concentration
        assert sum(r is not None for r in later[-100:]) > 80
    else:
        assert not wh.rectilinear and wh.direction is None
        assert all(r is None for r in later)


@pytest.mark.parametrize(
    ("defer_concentration", "decided_at_once"), [(0.45, False), (0.6, True), (0.0, False)]
)
def test_the_band_that_puts_the_decision_off(
    defer_concentration: float, decided_at_once: bool
) -> None:
    """With ``defer_concentration`` equal to ``min_concentration`` a doubtful start is
    decided (and failed) after ``learn_segments`` pieces, as with one bar."""
    rng = np.random.default_rng(12)
    wh = WallHeading(
        WallHeadingConfig(
            learn_segments=150, defer_segments=600, defer_concentration=defer_concentration
        )
    )
    for _ in range(50):  # 150 pieces
        wh.measure(0.0, 1e-6, wall_pieces(rng, doubtful(rng, 3), 0.0))
    assert wh.decided is decided_at_once
    if decided_at_once:
        assert not wh.rectilinear


def test_clear_starts_are_decided_at_once() -> None:
    rng = np.random.default_rng(13)
    clear = WallHeading(DEFERRING)
    for _ in range(50):
        clear.measure(0.0, 1e-6, wall_pieces(rng, rectilinear(rng, 0.0, 3), 0.0))
    assert clear.rectilinear and clear.concentration >= DEFERRING.min_concentration
    spread = WallHeading(DEFERRING)
    for _ in range(50):
        spread.measure(0.0, 1e-6, wall_pieces(rng, rng.uniform(-math.pi, math.pi, 3), 0.0))
    assert spread.decided and not spread.rectilinear


def test_disabled_or_without_pieces_nothing_happens() -> None:
    rng = np.random.default_rng(7)
    off = WallHeading(WallHeadingConfig(enabled=False, learn_segments=10))
    for _ in range(20):
        assert off.measure(0.0, 1e-6, wall_pieces(rng, rectilinear(rng, 0.0, 4), 0.0)) is None
    assert not off.decided and off.direction is None
    on = WallHeading()
    assert on.measure(0.0, 1e-6, np.zeros((0, 2))) is None and on.direction is None


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"sigma": 0.0}, "sigma"),
        ({"gate": 1.0}, "gate"),
        ({"min_pieces": 0}, "min_pieces"),
        ({"min_concentration": 1.5}, "min_concentration"),
        ({"defer_concentration": 0.7}, "defer_concentration"),
        ({"defer_concentration": -0.1}, "defer_concentration"),
        ({"defer_segments": 100}, "defer_segments"),
        ({"enabled": "yes"}, "enabled"),
    ],
)
def test_config_rejects_impossible_values(change: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        WallHeadingConfig(**change)  # type: ignore[arg-type]


def test_the_mapper_keeps_its_pose_with_the_default_odometry_on_a_scripted_drive() -> None:
    """The wall follower in the built-in maze with the default odometry (systematic and
    random wheel errors): dead reckoning drifts by about 15 cm; the correlative mapper,
    with the walls' heading, stays within 2 cm, and learns that the maze's walls run along
    the axes."""
    mapper, errors, odometry_errors, heading = _drive("OccGrid-Maze-v0", None, {}, 1, 3000)
    assert max(odometry_errors) > 0.10
    assert max(errors) < 0.02
    assert heading < 2 * DEG
    assert mapper.wall_heading.rectilinear and mapper.wall_heading.measurements > 500
    assert abs(mapper.wall_heading.direction) < 1 * DEG

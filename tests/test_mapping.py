"""The occupancy grid against the paper's model, eq. (1) and the decay of section 6."""

from __future__ import annotations

import math

import numpy as np
import pytest

from occgrid_env.config import GridConfig
from occgrid_env.khepera import ROBOT_RADIUS
from occgrid_env.mapping import BeamModel, OccupancyGrid, ScanBatch, logit


def narrow_config(**kwargs: float | None) -> GridConfig:
    base: dict = dict(
        resolution=0.01,
        eps=0.2,
        tail_length=0.02,
        beam_half_angle=0.0,
        beam_max_half_width=0.0,
        clamp_min=None,
        clamp_max=None,
        prior=0.5,
    )
    base.update(kwargs)
    return GridConfig(**base)


def one_beam(config: GridConfig) -> tuple[OccupancyGrid, BeamModel, tuple[float, float, float]]:
    grid = OccupancyGrid((5, 20), 0.01, (0.0, 0.0), config)
    model = BeamModel(np.array([0.0]), 0.0, 0.10, config)
    return grid, model, (0.005, 0.025, 0.0)  # sensor at the centre of cell (2, 0), facing +x


def test_one_beam_matches_the_paper_cell_by_cell() -> None:
    config = narrow_config()
    grid, model, pose = one_beam(config)
    new = model.update(grid, pose, np.array([0.05]))
    expected = np.zeros((5, 20))
    expected[2, 0:5] = math.log(0.2 / 0.8)  # eps before the echo
    expected[2, 5] = math.log(0.8 / 0.2)  # 1 - eps at the echo
    p_tail = 0.8 - (0.8 - 0.5) * 0.5  # halfway down the 2 cm linear fall to 0.5
    expected[2, 6] = math.log(p_tail / (1 - p_tail))
    np.testing.assert_allclose(grid.log_odds, expected, atol=1e-6)
    assert new == 7
    assert grid.explored.sum() == 7 and grid.explored[2, :7].all()


def test_no_echo_clears_free_space_only() -> None:
    grid, model, pose = one_beam(narrow_config())
    model.update(grid, pose, np.array([0.10]))  # max_range: no echo
    assert np.all(grid.log_odds[2, :11] < 0)
    assert np.all(grid.log_odds[2, 11:] == 0)
    assert not np.any(grid.log_odds > 0)


def eq1(readings: list[float], prior: float) -> float:
    """Eq. (1) of the paper written out with odds, as printed."""
    odds = readings[0] / (1 - readings[0])
    for p in readings[1:]:
        odds *= p / (1 - p) * (1 - prior) / prior
    return 1 - 1 / (1 + odds)


@pytest.mark.parametrize("prior", [0.5, 0.3, 0.7])
def test_readings_combine_as_eq1(prior: float) -> None:
    config = narrow_config(prior=prior)
    grid, model, pose = one_beam(config)
    ranges = [0.05, 0.03, 0.06]  # cell (2, 5): hit, then behind the echo (tail), then free
    for r in ranges:
        model.update(grid, pose, np.array([r]))
    p_tail_1 = 0.8 - 0.3 * (0.02 / 0.02)  # cell 5 behind an echo at 3 cm: 2 cm -> not informed
    assert p_tail_1 == pytest.approx(0.5)
    # Cell 5 saw: hit (0.8); nothing (beyond the tail) for r = 0.03; free (0.2) for r = 0.06.
    assert grid.probabilities[2, 5] == pytest.approx(eq1([0.8, 0.2], prior), abs=1e-5)
    # Cell 2 saw free three times.
    assert grid.probabilities[2, 2] == pytest.approx(eq1([0.2, 0.2, 0.2], prior), abs=1e-5)
    # Cell 4 saw free, tail (1 cm behind the echo at 3 cm: 0.65) and free.
    assert grid.probabilities[2, 4] == pytest.approx(eq1([0.2, 0.65, 0.2], prior), abs=1e-5)
    # Cells never reached keep the prior.
    assert grid.probabilities[2, 15] == pytest.approx(prior, abs=1e-6)


def test_gamma_decays_unobserved_cells_towards_the_prior() -> None:
    for prior in (0.5, 0.3):
        config = narrow_config(gamma=0.9, prior=prior)
        grid, model, pose = one_beam(config)
        model.update(grid, pose, np.array([0.05]))
        l0 = float(logit(prior))
        hit = float(grid.log_odds[2, 5])
        assert hit == pytest.approx(math.log(4.0), abs=1e-6)
        away = (0.005, 0.025, math.pi)  # now the beam points off the grid: cell 5 unobserved
        for _ in range(10):
            model.update(grid, away, np.array([0.05]))
        assert grid.log_odds[2, 5] == pytest.approx(l0 + 0.9**10 * (hit - l0), abs=1e-5)


def test_gamma_weights_recent_readings_more() -> None:
    """Section 6 for a 0.5 prior: L_T = gamma * L_(T-1) + l_T."""
    grid, model, pose = one_beam(narrow_config(gamma=0.5))
    model.update(grid, pose, np.array([0.05]))  # cell 5 hit
    model.update(grid, pose, np.array([0.08]))  # cell 5 free
    assert grid.log_odds[2, 5] == pytest.approx(0.5 * math.log(4) + math.log(0.25), abs=1e-6)


def test_clamping_bounds_the_log_odds() -> None:
    grid, model, pose = one_beam(narrow_config(clamp_min=-2.0, clamp_max=3.5))
    for _ in range(20):
        model.update(grid, pose, np.array([0.05]))
    assert grid.log_odds[2, 5] == pytest.approx(3.5)
    assert grid.log_odds[2, 1] == pytest.approx(-2.0)


def test_each_cell_updated_once_per_scan_with_the_hit_winning() -> None:
    """Two beams through the same cells: a hit outranks a pass-through, no double count."""
    config = narrow_config()
    grid = OccupancyGrid((5, 20), 0.01, (0.0, 0.0), config)
    model = BeamModel(np.array([0.0, 0.0]), 0.0, 0.10, config)
    model.update(grid, (0.005, 0.025, 0.0), np.array([0.05, 0.08]))
    assert grid.log_odds[2, 2] == pytest.approx(math.log(0.25))  # once, not twice
    assert grid.log_odds[2, 5] == pytest.approx(math.log(4.0))  # hit wins over free


def test_broadened_beam_widens_with_distance_up_to_the_cap() -> None:
    config = GridConfig(resolution=0.01, beam_half_angle=math.radians(20), beam_max_half_width=0.02)
    grid = OccupancyGrid((41, 41), 0.01, (-0.205, -0.205), config)
    model = BeamModel(np.array([0.0]), 0.0, 0.15, config)
    model.update(grid, (0.0, 0.0, 0.0), np.array([0.15]))
    touched_rows = grid.explored.any(axis=1)
    # Cap of 2 cm on each side: 5 rows (centre +- 2 cells), no more.
    assert touched_rows.sum() == 5
    near = grid.explored[:, 20 + 1]  # 1 cm ahead: tan(20 deg) * 1 cm < 1 cell: 1 row
    assert near.sum() == 1


def test_grid_geometry_round_trip() -> None:
    grid = OccupancyGrid.covering((0.0, 0.0, 1.0, 0.5), GridConfig(resolution=0.01, margin=0.1))
    assert grid.shape == (70, 120)
    assert grid.origin == pytest.approx((-0.1, -0.1))
    row, col = grid.world_to_cell(0.333, 0.2)
    x, y = grid.cell_to_world(row, col)
    assert abs(x - 0.333) <= 0.005 and abs(y - 0.2) <= 0.005


def test_tabulated_profile_matches_the_exact_model() -> None:
    config = GridConfig()
    model = BeamModel(np.arange(24) * (2 * np.pi / 24), ROBOT_RADIUS, 0.15, config)
    rng = np.random.default_rng(0)
    ranges = np.round(rng.uniform(0.0, 0.15, 24) * 800) / 800  # on the table's lattice
    ranges[:3] = [0.15, 0.0, 0.15 - 1 / 800]
    np.testing.assert_array_equal(
        np.isnan(model.beam_profile(ranges)), np.isnan(model.exact_profile(ranges))
    )
    np.testing.assert_allclose(
        model.beam_profile(ranges), model.exact_profile(ranges), atol=1e-9, equal_nan=True
    )
    near_max = model.beam_profile(np.full(24, 0.1499))
    assert np.nanmax(near_max) > 0  # an echo just inside the range is still an echo


def test_placing_near_and_far_from_the_grid_edge_agree() -> None:
    """Near the grid edge, placing drops exactly the samples that fall outside."""
    config = GridConfig()
    model = BeamModel(np.arange(24) * (2 * np.pi / 24), ROBOT_RADIUS, 0.15, config)
    ranges = np.random.default_rng(1).uniform(0.02, 0.15, 24)
    readings = model.readings(ranges)
    big = OccupancyGrid((200, 200), 0.01, (0.0, 0.0), config)
    small = OccupancyGrid((30, 30), 0.01, (0.85, 0.85), config)  # the pose is near its edge
    pose = (1.0, 1.0, 0.3)
    flat_big, v_big = model.place(big, pose, readings)
    flat_small, v_small = model.place(small, pose, readings)
    rb, cb = np.divmod(flat_big, 200)
    inside = (rb >= 85) & (rb < 115) & (cb >= 85) & (cb < 115)
    assert 0 < inside.sum() < flat_big.size  # some samples fall outside the small grid
    np.testing.assert_array_equal((rb[inside] - 85) * 30 + (cb[inside] - 85), flat_small)
    np.testing.assert_array_equal(v_big[inside], v_small)


def test_scan_cells_places_the_same_samples_as_readings_then_place_many() -> None:
    """The env's fused path (blocks straight from the pool) equals the two-step API."""
    config = GridConfig()
    model = BeamModel(np.arange(24) * (2 * np.pi / 24), ROBOT_RADIUS, 0.15, config)
    grid = OccupancyGrid((60, 80), 0.01, (0.1, -0.2), config)
    rng = np.random.default_rng(3)
    for _ in range(20):
        ranges = np.where(rng.random(24) < 0.3, 0.15, rng.uniform(0.0, 0.15, 24))
        poses = [(rng.uniform(0, 1), rng.uniform(-0.4, 0.6), rng.uniform(-4, 4)) for _ in range(2)]
        fused = model.scan_cells(grid, poses, ranges)
        two_step = model.place_many(grid, poses, model.readings(ranges))
        for (cells_a, values_a), (cells_b, values_b) in zip(fused, two_step, strict=True):
            np.testing.assert_array_equal(cells_a, cells_b)
            np.testing.assert_array_equal(values_a, values_b)
            assert cells_a.size == 0 or (0 <= cells_a.min() and cells_a.max() < 60 * 80)


def test_models_of_one_geometry_share_their_sample_blocks(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A model built after another finds its blocks built, and scans as a model of its own."""
    from occgrid_env import mapping

    angles = np.arange(24) * (2 * np.pi / 24)
    config = GridConfig()
    rng = np.random.default_rng(5)
    scans = [np.where(rng.random(24) < 0.3, 0.15, rng.uniform(0.0, 0.15, 24)) for _ in range(30)]
    poses = [(rng.uniform(0.3, 0.5), rng.uniform(0.2, 0.4), rng.uniform(-4, 4)) for _ in scans]
    monkeypatch.setattr(mapping, "_SHARED_BLOCKS", {})
    first = BeamModel(angles, ROBOT_RADIUS, 0.15, config)
    for ranges in scans:  # builds every block these scans need
        first.scan_into(OccupancyGrid((80, 80), 0.01, (0.0, 0.0), config), (0.4, 0.4, 0.0), ranges)
    built = first._blocks.used
    later = BeamModel(angles, ROBOT_RADIUS, 0.15, config)
    other = BeamModel(angles, ROBOT_RADIUS, 0.15, GridConfig(eps=0.2))
    assert later._blocks is first._blocks and other._blocks is not first._blocks
    monkeypatch.setattr(mapping, "_SHARED_BLOCKS", {})
    alone = BeamModel(angles, ROBOT_RADIUS, 0.15, config)  # builds its own blocks
    assert alone._blocks is not first._blocks
    shared_grid = OccupancyGrid((80, 80), 0.01, (0.0, 0.0), config)
    own_grid = OccupancyGrid((80, 80), 0.01, (0.0, 0.0), config)
    for ranges, pose in zip(scans, poses, strict=True):
        assert later.scan_into(shared_grid, pose, ranges) == alone.scan_into(own_grid, pose, ranges)
    assert first._blocks.used == built  # the later model built nothing
    np.testing.assert_array_equal(shared_grid.log_odds, own_grid.log_odds)
    np.testing.assert_array_equal(shared_grid.explored, own_grid.explored)


def test_a_batch_of_scans_equals_each_robot_scanned_alone() -> None:
    """scan_into_batch: every robot's two grids as two scan_into calls each leave them."""
    config = GridConfig(clamp_min=-3.0, clamp_max=3.0)
    model = BeamModel(np.arange(24) * (2 * np.pi / 24), ROBOT_RADIUS, 0.15, config)
    rng = np.random.default_rng(11)
    shapes = [((80, 80), (0.0, 0.0)), ((60, 90), (-0.1, 0.05)), ((80, 80), (0.0, 0.0))]

    def robots() -> list[tuple[OccupancyGrid, OccupancyGrid, np.ndarray]]:
        out = []
        for shape, origin in shapes:
            reachable = np.random.default_rng(3).random(shape) < 0.7
            grids = [OccupancyGrid(shape, 0.01, origin, config) for _ in range(2)]
            out.append((grids[0], grids[1], reachable))
        return out

    batched, alone = robots(), robots()
    batch = ScanBatch(len(shapes))
    for k, (grid, mask, reachable) in enumerate(batched):
        batch.set(k, grid, mask, reachable)
    # Change logs (an incremental view's) on robot 0's belief grid and robot 2's mask.
    logs = [(batched[0][0].track_changes(), alone[0][0].track_changes())]
    logs.append((batched[2][1].track_changes(), alone[2][1].track_changes()))
    for step in range(40):
        which = [2, 0] if step % 3 else [0, 1, 2]  # a subset, in any order
        shape = (len(which), 24)
        ranges = np.where(rng.random(shape) < 0.3, 0.15, rng.uniform(0, 0.15, shape))
        poses = [(rng.uniform(0.3, 0.5), rng.uniform(0.2, 0.4), rng.uniform(-4, 4)) for _ in which]
        true_poses = [(x + 0.01, y - 0.02, t + 0.1) for x, y, t in poses]
        if step == 20:  # robot 1 gets new grids, as after a reset
            batched[1] = robots()[1]
            alone[1] = robots()[1]
            batch.set(1, *batched[1])
        counts = model.scan_into_batch(batch, which, poses, true_poses, ranges.astype(np.float32))
        for row, k in enumerate(which):
            grid, mask, reachable = alone[k]
            r = ranges[row].astype(np.float32)
            new, covered = model.scan_into(grid, poses[row], r, True, reachable)
            _, newly = model.scan_into(mask, true_poses[row], r, False, reachable)
            assert counts[row] == [new, covered, newly]
        for a_log, b_log in logs:
            assert a_log.everything == b_log.everything
            assert a_log.cells.size > 0 or step == 0  # robots 0 and 2 scan on every step
            np.testing.assert_array_equal(np.sort(a_log.cells), np.sort(b_log.cells))
            a_log.clear()
            b_log.clear()
    for (a, am, _), (b, bm, _) in zip(batched, alone, strict=True):
        for x, y in ((a, b), (am, bm)):
            np.testing.assert_array_equal(x.log_odds, y.log_odds)
            np.testing.assert_array_equal(x.explored, y.explored)
            np.testing.assert_array_equal(x.last_new_cells, y.last_new_cells)
            assert x.n_explored == y.n_explored
    assert batched[0][0].n_explored > 0


def test_a_scan_batch_rejects_what_one_pass_cannot_update() -> None:
    grid = OccupancyGrid((10, 10), 0.01, (0.0, 0.0), GridConfig())
    mask = OccupancyGrid((10, 10), 0.01, (0.0, 0.0), GridConfig())
    free = np.ones((10, 10), dtype=bool)
    batch = ScanBatch(2)
    with pytest.raises(ValueError, match="C-contiguous bool mask of shape"):
        batch.set(0, grid, mask, np.ones((10, 10)))
    with pytest.raises(ValueError, match="C-contiguous bool mask of shape"):
        batch.set(0, grid, mask, np.ones((20, 20), dtype=bool)[::2, ::2])
    with pytest.raises(ValueError, match="must be the grid's"):
        batch.set(0, grid, OccupancyGrid((10, 11), 0.01, (0.0, 0.0), GridConfig()), free)
    with pytest.raises(ValueError, match="before robot 1"):
        batch.set(1, grid, mask, free)
    with pytest.raises(ValueError, match="not one of this batch's 2"):
        batch.set(2, grid, mask, free)
    batch.set(0, grid, mask, free)
    other = OccupancyGrid((10, 10), 0.01, (0.0, 0.0), GridConfig(eps=0.2))
    with pytest.raises(ValueError, match="same grid settings"):
        batch.set(1, other, mask, free)


def test_a_pickled_model_scans_alike_in_a_process_with_no_blocks_built(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Unpickled where no blocks exist yet (another process), a model builds them again."""
    import pickle

    from occgrid_env import mapping

    config = GridConfig()
    model = BeamModel(np.arange(24) * (2 * np.pi / 24), ROBOT_RADIUS, 0.15, config)
    ranges = np.random.default_rng(0).uniform(0.0, 0.15, 24)
    grid = OccupancyGrid((80, 80), 0.01, (0.0, 0.0), config)
    model.scan_into(grid, (0.4, 0.4, 0.3), ranges)
    data = pickle.dumps(model)
    monkeypatch.setattr(mapping, "_SHARED_BLOCKS", {})
    loaded = pickle.loads(data)
    assert loaded._blocks.used == 0
    again = OccupancyGrid((80, 80), 0.01, (0.0, 0.0), config)
    loaded.scan_into(again, (0.4, 0.4, 0.3), ranges)  # the same scan as the model's last
    np.testing.assert_array_equal(again.log_odds, grid.log_odds)


@pytest.mark.parametrize("gamma", [1.0, 0.95])
def test_update_in_one_pass_equals_decay_then_integrating_the_cells(gamma: float) -> None:
    """``BeamModel.update`` (one compiled pass) is eq. (1) over :meth:`cells`, as it was."""
    config = GridConfig(gamma=gamma)
    model = BeamModel(np.arange(24) * (2 * np.pi / 24), ROBOT_RADIUS, 0.15, config)
    fused = OccupancyGrid((60, 80), 0.01, (0.1, -0.2), config)
    stepwise = OccupancyGrid((60, 80), 0.01, (0.1, -0.2), config)
    logs = fused.track_changes(), stepwise.track_changes()
    rng = np.random.default_rng(4)
    for _ in range(40):
        ranges = np.where(rng.random(24) < 0.3, 0.15, rng.uniform(0.0, 0.15, 24))
        pose = np.array([rng.uniform(0.2, 0.8), rng.uniform(-0.1, 0.3), rng.uniform(-4, 4)])
        new = model.update(fused, pose, ranges)
        stepwise.decay()
        assert new == stepwise.integrate(*model.cells(stepwise, pose, ranges))
        assert sorted(fused.last_new_cells.tolist()) == sorted(stepwise.last_new_cells.tolist())
        np.testing.assert_array_equal(fused.log_odds, stepwise.log_odds)
        np.testing.assert_array_equal(fused.explored, stepwise.explored)
        assert fused.n_explored == stepwise.n_explored
        assert sorted(logs[0].cells.tolist()) == sorted(logs[1].cells.tolist())
        logs[0].clear()
        logs[1].clear()


def test_mark_explored_counts_each_new_cell_once() -> None:
    grid = OccupancyGrid((4, 4), 0.01, (0.0, 0.0), GridConfig())
    assert grid.mark_explored(np.array([3, 3, 5, 3, 7, 5])) == 3
    assert sorted(grid.last_new_cells.tolist()) == [3, 5, 7]
    assert grid.mark_explored(np.array([5, 7, 8, 8])) == 1
    assert grid.last_new_cells.tolist() == [8]
    assert grid.n_explored == 4 == grid.explored.sum()


@pytest.mark.parametrize("gamma", [1.0, 0.93, 0.0])
@pytest.mark.parametrize("k", [2, 5])
def test_incremental_max_pool_equals_pooling_the_whole_grid(gamma: float, k: int) -> None:
    """BlockMaxView after scans, decays, direct marks and a reset: block_max bit for bit.

    With gamma < 1 every cell changes every step; the view decays its pooled cells instead
    and recomputes only the blocks the scans touched. Shapes that are not multiples of k
    pad the last blocks with the prior. Updates after several steps at once (as when
    ActionRepeat skips observations) must agree too.
    """
    from occgrid_env import kernels
    from occgrid_env.observations import BlockMaxView

    config = GridConfig(gamma=gamma, clamp_min=-4.0, clamp_max=4.0, prior=0.4)
    grid = OccupancyGrid((53, 71), 0.01, (0.0, 0.0), config)
    model = BeamModel(np.arange(24) * (2 * np.pi / 24), ROBOT_RADIUS, 0.15, config)
    view = BlockMaxView(grid, k)
    rng = np.random.default_rng(k)
    recomputed = 0
    for step in range(120):
        if step == 70:
            grid.reset()
        pose = (rng.uniform(0.0, 0.71), rng.uniform(0.0, 0.53), rng.uniform(-4, 4))
        ranges = np.where(rng.random(24) < 0.3, 0.15, rng.uniform(0.0, 0.15, 24))
        if step % 3 == 0:
            model.update(grid, pose, ranges)
        else:
            grid.decay()
            model.scan_into(grid, pose, ranges)
        if step % 11 == 0:
            grid.mark_explored(rng.integers(0, grid.log_odds.size, 5))
        if step % 4 == 3:  # catch up after several steps at once
            continue
        full = np.full(view.log_odds.shape, grid.prior_log_odds, dtype=np.float32)
        full_explored = np.zeros(view.log_odds.shape, dtype=bool)
        kernels.block_max(grid.log_odds, grid.explored, k, full, full_explored)
        log_odds, explored = view.update()
        np.testing.assert_array_equal(log_odds.view(np.int32), full.view(np.int32))
        np.testing.assert_array_equal(explored, full_explored)
        recomputed += 1
    assert recomputed > 80 and grid.explored.any() and (grid.log_odds != grid.prior_log_odds).any()


def test_change_log_lists_each_changed_cell_once_until_cleared() -> None:
    grid = OccupancyGrid((4, 4), 0.01, (0.0, 0.0), GridConfig(gamma=0.9))
    log = grid.track_changes()
    assert log.everything  # a new log knows nothing yet
    log.clear()
    grid.integrate(np.array([3, 3, 5]), np.array([1.0, 2.0, -1.0]))
    grid.mark_explored(np.array([5, 9]))
    grid.decay()
    assert sorted(log.cells.tolist()) == [3, 5, 9] and log.decays == 1
    log.clear()
    assert log.cells.size == 0 and log.decays == 0
    grid.reset()
    assert log.everything
    grid.untrack(log)
    grid.decay()
    assert log.decays == 0

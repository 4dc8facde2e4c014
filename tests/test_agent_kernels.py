"""The explorers' compiled kernels give the arrays of the numpy/scipy code they replaced.

The reference functions below are that code as it was (graph built with numpy, searched with
``scipy.sparse.csgraph.dijkstra``). The maps are drawn with few distinct costs, so that
equal path costs (ties) are common: a kernel that settled ties differently from scipy, or
summed a path in another order, would give other predecessors or other last bits.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import scipy
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

import occgrid_env  # noqa: F401
from agents import make_explorer
from agents.cost_map import (
    CostRule,
    RepairedValues,
    _masks,
    _step_cost,
    dijkstra_values,
    grid_graph,
)
from agents.kernels import add_echo_counts
from agents.localization import ScanMatchingMapper, _gaussian_stamp
from agents.planning import (
    ObstacleCosts,
    bounding_box,
    distance_map,
    four_dilation,
    obstacle_costs,
)
from agents.steering import free_heading, free_travel, wrap_angle

RULES = {
    "paper": CostRule(delta=0.2, eps=5e-4, cap=1.0, occupied_value=1.0, neighbourhood=2.75),
    "default": CostRule(delta=0.3, eps=0.05, cap=None, occupied_value=math.inf),
    "cap 3": CostRule(delta=0.4, eps=0.2, cap=3.0, occupied_value=1.0),
}


def reference_dijkstra_values(
    p: np.ndarray,
    explored: np.ndarray,
    rule: CostRule,
    blocked: np.ndarray | None = None,
    extra_cost: np.ndarray | None = None,
) -> np.ndarray:
    """``dijkstra_values`` before the kernel: a CSR graph and scipy's multi-source search."""
    unexplored, occupied, free = _masks(p, explored, rule, blocked)
    rows, cols = free.shape
    n_cells = rows * cols
    cost = _step_cost(p, rule, extra_cost).reshape(-1)
    usable = (unexplored | occupied | free).reshape(-1)
    free_flat = free.reshape(-1)
    tails, heads, _ = grid_graph(rows, cols)
    keep = usable[tails] & free_flat[heads]
    src, dst = tails[keep], heads[keep]
    counts = np.bincount(src, minlength=n_cells + 1)
    weight = cost[src]
    sources = np.flatnonzero(unexplored.reshape(-1))
    occupied_flat = np.flatnonzero(occupied.reshape(-1))
    dst = np.concatenate([dst, occupied_flat])
    weight = np.concatenate([weight, np.full(occupied_flat.size, rule.occupied_value)])
    counts[n_cells] = occupied_flat.size
    if occupied_flat.size:
        sources = np.append(sources, n_cells)
    if sources.size == 0:
        values = np.full((rows, cols), np.inf)
    else:
        indptr = np.concatenate([[0], np.cumsum(counts)])
        graph = csr_matrix((weight, dst, indptr), shape=(n_cells + 1, n_cells + 1))
        dist = dijkstra(graph, directed=True, indices=sources, min_only=True)
        values = np.asarray(dist[:n_cells], dtype=np.float64).reshape(rows, cols)
    values[unexplored] = 0.0
    values[occupied] = rule.occupied_value
    if rule.cap is not None:
        values[free] = np.minimum(values[free], rule.cap)
    return values


def reference_distance_map(
    traversable: np.ndarray,
    start: tuple[int, int],
    resolution: float,
    extra_cost: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """``distance_map`` before the kernel: edge lists built with numpy."""
    rows, cols = traversable.shape
    n = rows * cols
    r, c = start
    tails, heads, _ = grid_graph(rows, cols)
    flat = traversable.reshape(-1)
    keep = flat[tails] & flat[heads]
    src, dst = tails[keep], heads[keep]
    diagonal = (src // cols != dst // cols) & (src % cols != dst % cols)
    weight = np.where(diagonal, math.sqrt(2.0) * resolution, resolution)
    if extra_cost is not None:
        weight = weight * (1.0 + extra_cost.reshape(-1)[dst])
    counts = np.bincount(src, minlength=n)
    indptr = np.concatenate([[0], np.cumsum(counts)])
    graph = csr_matrix((weight, dst, indptr), shape=(n, n))
    d, pred = dijkstra(graph, directed=True, indices=r * cols + c, return_predecessors=True)
    return np.asarray(d).reshape(rows, cols), np.asarray(pred, dtype=np.int64).reshape(rows, cols)


def reference_obstacle_costs(
    occupied: np.ndarray,
    resolution: float,
    inflation: float,
    clearance: float = 0.0,
    clearance_cost: float = 0.0,
) -> tuple[np.ndarray, np.ndarray | None]:
    """``obstacle_costs`` before the bounded search: scipy's whole-grid distance transform."""
    if not np.any(occupied):
        return np.zeros_like(occupied, dtype=bool), None
    distance = ndimage.distance_transform_edt(~occupied) * resolution
    blocked = distance < inflation
    extra = None
    if clearance > inflation and clearance_cost > 0:
        ramp = (clearance - distance) / (clearance - inflation)
        extra = clearance_cost * np.clip(ramp, 0.0, 1.0)
    return blocked, extra


def assert_same_costs(occupied: np.ndarray, *args: float) -> None:
    blocked, extra = obstacle_costs(occupied, *args)
    blocked_old, extra_old = reference_obstacle_costs(occupied, *args)
    assert np.array_equal(blocked, blocked_old)
    assert (extra is None) == (extra_old is None)
    if extra is not None and extra_old is not None:
        assert extra.tobytes() == extra_old.tobytes()


@pytest.mark.parametrize("seed", range(3))
def test_obstacle_costs_equal_the_whole_grid_distance_transform(seed: int) -> None:
    rng = np.random.default_rng(200 + seed)
    # Blobs and single cells, touching the grid's edges.
    occupied = ndimage.binary_dilation(rng.random((45, 61)) < 0.01, iterations=seed + 1)
    occupied |= rng.random(occupied.shape) < 0.005
    for args in (
        (0.01, 0.025, 0.055, 0.5),
        (0.01, 0.025, 0.0, 0.0),
        (0.01, 0.03, 0.02, 1.0),  # clearance inside the inflation: no extra cost
        (0.05, 0.12, 0.3, 2.0),
    ):
        assert_same_costs(occupied, *args)
    assert_same_costs(np.zeros((4, 5), dtype=bool), 0.01, 0.025, 0.055, 0.5)
    assert_same_costs(np.ones((4, 5), dtype=bool), 0.01, 0.025, 0.055, 0.5)


@pytest.mark.parametrize("args", [(0.01, 0.025, 0.055, 0.5), (0.01, 0.025, 0.0, 0.0)])
def test_obstacle_costs_kept_up_to_date_equal_the_whole_grid(args: tuple[float, ...]) -> None:
    """Maps that change a few blobs at a time, in growing and moving boxes, through
    :class:`ObstacleCosts`, against the whole-grid transform of each."""
    rng = np.random.default_rng(11)
    shape = (70, 90)
    costs = ObstacleCosts(shape, *args)
    occupied = np.zeros(shape, dtype=bool)
    recomputed = []
    for t in range(60):
        # Add or clear a few small blobs (some on the grid's edges), now and then many.
        for _ in range(int(rng.integers(0, 4)) if t % 15 else 40):
            r, c = int(rng.integers(0, shape[0])), int(rng.integers(0, shape[1]))
            h, w = int(rng.integers(1, 5)), int(rng.integers(1, 5))
            occupied[r : r + h, c : c + w] = rng.random() < 0.7
        box = bounding_box(occupied, margin=int(rng.integers(0, 3)))
        if box is None:
            box = (slice(0, shape[0]), slice(0, shape[1]))
        if t % 4 == 0:
            box = (slice(0, shape[0]), slice(0, shape[1]))
        blocked, extra = costs(occupied[box], box if t % 8 else None if t % 4 == 0 else box)
        blocked_old, extra_old = reference_obstacle_costs(occupied[box], *args)
        assert np.array_equal(blocked, blocked_old)
        assert (extra is None) == (extra_old is None)
        if extra is not None and extra_old is not None:
            assert extra.tobytes() == extra_old.tobytes()
        recomputed.append(costs.last_tiles)
    tiles = -(-shape[0] // ObstacleCosts.TILE) * -(-shape[1] // ObstacleCosts.TILE)
    assert 0 < np.median(recomputed) < tiles  # only part of the grid was redone


def test_four_dilation_equals_the_binary_dilation() -> None:
    rng = np.random.default_rng(8)
    cross = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], dtype=bool)
    for shape in ((1, 1), (1, 7), (6, 1), (23, 31)):
        for density in (0.0, 0.05, 0.5, 1.0):
            mask = rng.random(shape) < density
            assert np.array_equal(
                four_dilation(mask), ndimage.binary_dilation(mask, structure=cross)
            )


def quantised_map(seed: int, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """p(occ) from a few levels, walls as blobs, 90 % explored."""
    rng = np.random.default_rng(seed)
    p = rng.choice([0.05, 0.05, 0.05, 0.2, 0.5, 0.9], size=shape)
    explored = rng.random(shape) < 0.9
    return p, explored


@pytest.mark.parametrize("rule_name", sorted(RULES))
@pytest.mark.parametrize("seed", range(4))
def test_dijkstra_values_equal_the_scipy_search_bit_for_bit(rule_name: str, seed: int) -> None:
    rule = RULES[rule_name]
    p, explored = quantised_map(seed, (37 + seed, 53))
    occupied = explored & (p > 0.7)
    blocked, extra = obstacle_costs(occupied, 0.01, 0.02, 0.04, 0.5)
    for args in ((None, None), (blocked, None), (blocked, extra)):
        new = dijkstra_values(p, explored, rule, *args)
        old = reference_dijkstra_values(p, explored, rule, *args)
        assert new.tobytes() == old.tobytes()
    # Nothing to reach from: every explored free cell is inf, as before.
    all_free = np.full((5, 6), 0.05)
    assert np.array_equal(
        dijkstra_values(all_free, np.ones((5, 6), bool), RULES["default"]),
        reference_dijkstra_values(all_free, np.ones((5, 6), bool), RULES["default"]),
    )


@pytest.mark.parametrize("rule_name", sorted(RULES))
@pytest.mark.parametrize("seed", range(3))
def test_repaired_values_equal_a_fresh_solve_bit_for_bit(rule_name: str, seed: int) -> None:
    """A map changed a patch at a time (explored, p(occ), blocked and extra cost), repaired
    from the last V each time, against a fresh :func:`dijkstra_values` of each."""
    rule = RULES[rule_name]
    rng = np.random.default_rng(300 + seed)
    shape = (48, 57)
    p, explored = quantised_map(seed, shape)
    explored &= rng.random(shape) < 0.6
    repaired = RepairedValues()
    invalidated = []
    levels = np.array([0.02, 0.1, 0.5, 0.75, 0.95])
    for t in range(40):
        # A scan-like patch: cells explored, p(occ) moved; now and then a patch forgotten.
        r, c = int(rng.integers(0, shape[0])), int(rng.integers(0, shape[1]))
        patch = (slice(max(0, r - 4), r + 5), slice(max(0, c - 4), c + 5))
        explored[patch] = True if t % 9 else False
        p[patch] = rng.choice(levels, size=p[patch].shape)
        occupied = explored & (p > 0.7)
        blocked, extra = obstacle_costs(occupied, 0.01, 0.02, 0.04, 0.5)
        # Without blocked cells, with them, with them and the clearance cost.
        args = [(None, None), (blocked, None), (blocked, extra)][seed]
        new = repaired.solve(p, explored, rule, *args)
        old = dijkstra_values(p, explored, rule, *args)
        assert new.tobytes() == old.tobytes()
        invalidated.append(repaired.last_invalidated)
    assert invalidated[0] == -1 and min(invalidated[1:]) >= 0
    assert np.median(invalidated[1:]) < shape[0] * shape[1] / 4  # a repair, not a re-solve


#: scipy 1.17's Dijkstra settles equal distances by the larger index first (a binary heap
#: of (-distance, index) pairs), which the kernel follows; older releases used a Fibonacci
#: heap, which can choose other predecessors between equal paths (same distances).
SCIPY_PAIR_HEAP = tuple(int(v) for v in scipy.__version__.split(".")[:2]) >= (1, 17)


@pytest.mark.parametrize("seed", range(4))
def test_distance_map_equals_the_scipy_graph_with_its_predecessors(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    shape = (41, 29 + 3 * seed)
    traversable = rng.random(shape) < 0.85
    start = (20, 14)
    traversable[start] = True
    # Ties everywhere without extra cost; few distinct extra costs otherwise.
    extra = rng.choice([0.0, 0.0, 0.0, 0.5, 3.0], size=shape)
    for resolution, cost in ((0.01, None), (0.01, extra), (0.05, extra)):
        d_new, p_new = distance_map(traversable, start, resolution, cost)
        d_old, p_old = reference_distance_map(traversable, start, resolution, cost)
        assert d_new.tobytes() == d_old.tobytes()
        assert np.array_equal(p_new, p_old) or not SCIPY_PAIR_HEAP


@pytest.mark.parametrize("name", ["value_iteration", "frontier"])
def test_planning_on_a_real_belief_map_is_unchanged(name: str) -> None:
    """The explorer's own maps after a drive in the office: V and the frontier's search."""
    env = gym.make("OccGrid-Office-v0")
    explorer = make_explorer(name, env)
    obs, _ = env.reset(seed=1)
    explorer.reset(seed=1)
    checked = 0
    for step in range(600):
        obs, *_ = env.step(explorer.act(obs))
        if step % 150 != 149:
            continue
        grid = explorer.belief  # type: ignore[attr-defined]
        p = grid.probabilities.astype(np.float64)
        explored = grid.explored
        occupied = explored & (p > 0.7)
        assert_same_costs(occupied, grid.resolution, 0.025, 0.055, 2.0)
        blocked, extra = obstacle_costs(occupied, grid.resolution, 0.025, 0.055, 2.0)
        for rule in RULES.values():
            new = dijkstra_values(p, explored, rule, blocked, extra)
            old = reference_dijkstra_values(p, explored, rule, blocked, extra)
            assert new.tobytes() == old.tobytes()
        traversable = explored & ~occupied & ~blocked
        cells = np.argwhere(traversable)
        start = (int(cells[len(cells) // 2][0]), int(cells[len(cells) // 2][1]))
        d_new, p_new = distance_map(traversable, start, grid.resolution, extra)
        d_old, p_old = reference_distance_map(traversable, start, grid.resolution, extra)
        assert d_new.tobytes() == d_old.tobytes()
        assert np.array_equal(p_new, p_old) or not SCIPY_PAIR_HEAP
        checked += 1
    assert checked == 4


def test_scan_scores_equal_map_coordinates_bit_for_bit() -> None:
    """Random fields, points and poses, also on cell centres and off the grid's edges."""
    rng = np.random.default_rng(1)
    compared = 0
    for t in range(400):
        rows, cols = (int(v) for v in rng.integers(2, 40, 2))
        field = rng.random((rows, cols)) * (rng.random((rows, cols)) < 0.7)
        res = 0.01
        origin = (float(rng.uniform(-0.1, 0.1)), float(rng.uniform(-0.1, 0.1)))
        n, k = int(rng.integers(0, 25)), int(rng.integers(1, 80))
        points = rng.uniform(-0.2, 0.2, (n, 2))
        poses = np.stack(
            [
                rng.uniform(origin[0], origin[0] + cols * res, k),
                rng.uniform(origin[1], origin[1] + rows * res, k),
                rng.uniform(-4, 4, k),
            ],
            axis=1,
        )
        if t % 5 == 0:  # exactly on cell centres, the last row and column included
            poses[:, :2] = np.round(poses[:, :2] / res) * res + 0.5 * res
            points = np.round(points / res) * res
            poses[:, 2] = 0.0
        new = ScanMatchingMapper._scores(field, origin, res, points, poses)
        old = ScanMatchingMapper._scores_numpy(field, origin, res, points, poses)
        assert new.tobytes() == old.tobytes()
        compared += k
    assert compared > 10_000


def test_echo_counts_equal_unique_and_add_at() -> None:
    rng = np.random.default_rng(2)
    dr, dc, weight = _gaussian_stamp(1.5)
    rows, cols = 30, 40
    hits_new = np.zeros(rows * cols, dtype=np.float32)
    hits_old = hits_new.copy()
    field_new = np.zeros((rows, cols))
    field_old = field_new.copy()
    for _ in range(200):
        # Few cells, so that the cap of 4 per cell is reached; edge cells clip the stamp.
        flat = rng.integers(0, 60, size=int(rng.integers(0, 20))) * 20
        add_echo_counts(flat.astype(np.int64), hits_new, field_new, dr, dc, weight, 4.0)
        cells, counts = np.unique(flat, return_counts=True)
        room = np.clip(4.0 - hits_old[cells], 0.0, None)
        units = np.minimum(counts, room)
        np.add.at(hits_old, flat, 1.0)
        cells, units = cells[units > 0], units[units > 0]
        rr = (cells // cols)[:, None] + dr[None, :]
        cc = (cells % cols)[:, None] + dc[None, :]
        ok = (rr >= 0) & (rr < rows) & (cc >= 0) & (cc < cols)
        np.add.at(field_old, (rr[ok], cc[ok]), (units[:, None] * weight[None, :])[ok])
    assert hits_new.tobytes() == hits_old.tobytes()
    assert field_new.tobytes() == field_old.tobytes()
    assert hits_old.max() > 4  # the cap was reached


def reference_free_travel(
    ranges: np.ndarray, angles: np.ndarray, body_radius: float, max_range: float
) -> float:
    """``free_travel`` before the kernel (margin 5 mm)."""
    r = np.asarray(ranges, dtype=np.float64)
    a = np.asarray(angles, dtype=np.float64)
    echo = r < max_range
    d = r[echo] + body_radius
    x = d * np.cos(a[echo])
    y = d * np.sin(a[echo])
    half = body_radius + 0.005
    ahead = (x > 0) & (np.abs(y) < half)
    if not np.any(ahead):
        return float(max_range)
    travel = x[ahead] - np.sqrt(half**2 - y[ahead] ** 2)
    return float(max(0.0, np.min(travel)))


def reference_free_heading(
    ranges: np.ndarray,
    angles: np.ndarray,
    body_radius: float,
    max_range: float,
    desired: float,
    min_travel: float,
    n_candidates: int,
) -> tuple[float, float]:
    """``free_heading`` before the kernel (margin 5 mm)."""
    r = np.asarray(ranges, dtype=np.float64)
    a = np.asarray(angles, dtype=np.float64)
    echo = r < max_range
    candidates = np.linspace(-math.pi, math.pi, n_candidates, endpoint=False)
    if not np.any(echo):
        return wrap_angle(desired), float(max_range)
    d = r[echo] + body_radius
    rel = a[echo][None, :] - candidates[:, None]
    x = d[None, :] * np.cos(rel)
    y = d[None, :] * np.sin(rel)
    half = body_radius + 0.005
    ahead = (x > 0) & (np.abs(y) < half)
    travel_each = np.where(ahead, x - np.sqrt(np.maximum(half**2 - y**2, 0.0)), np.inf)
    travel = np.minimum(np.maximum(np.min(travel_each, axis=1), 0.0), max_range)
    offset = np.abs(wrap_angle(candidates - desired))
    ok = travel >= min_travel
    if np.any(ok):
        k = int(np.argmin(np.where(ok, offset, np.inf)))
        if offset[k] <= math.pi / n_candidates:
            own = reference_free_travel(ranges, angles - desired, body_radius, max_range)
            if own >= min_travel:
                return wrap_angle(desired), own
    else:
        k = int(np.argmax(travel - 1e-3 * offset))
    return float(candidates[k]), float(travel[k])


def test_free_travel_and_heading_equal_the_numpy_code() -> None:
    rng = np.random.default_rng(3)
    angles = np.arange(24) * (2 * math.pi / 24)
    for t in range(3000):
        ranges = np.where(rng.random(24) < 0.5, 0.15, rng.uniform(0, 0.15, 24))
        ranges = ranges.astype(np.float32)
        if t % 7 == 0:
            ranges[:] = 0.15
        desired = float(rng.uniform(-4, 4))
        beams = angles - float(rng.uniform(-1, 1)) if t % 2 else angles
        assert free_travel(ranges, beams, 0.0275, 0.15) == reference_free_travel(
            ranges, beams, 0.0275, 0.15
        )
        for n in (48, 72):
            new = free_heading(ranges, beams, 0.0275, 0.15, desired, 0.03, n_candidates=n)
            old = reference_free_heading(ranges, beams, 0.0275, 0.15, desired, 0.03, n)
            assert new == old


def test_scan_matching_with_kernels_replays_the_numpy_matcher() -> None:
    """The same drive through two mappers: poses, map, echo field equal bit for bit."""
    env = gym.make("OccGrid-Maze-v0")
    explorer = make_explorer("wall_follower", env)
    obs, _ = env.reset(seed=3)
    explorer.reset(3)
    grid = env.unwrapped.grid  # type: ignore[attr-defined]
    unwrapped: Any = env.unwrapped
    mappers = []
    for use_kernels in (True, False):
        mapper = ScanMatchingMapper(
            grid, unwrapped.sonar.angles, unwrapped.config.robot.radius, 0.15
        )
        mapper.use_kernels = use_kernels
        mappers.append(mapper)
    corrected = 0
    for _ in range(400):
        poses = [m.update(obs["odometry"][:3], obs["sonar"]) for m in mappers]
        assert poses[0].tobytes() == poses[1].tobytes()
        corrected += bool(np.any(mappers[0].correction != 0))
        obs, *_ = env.step(explorer.act(obs))
    assert corrected > 100  # the matcher did move the poses
    assert mappers[0].field.tobytes() == mappers[1].field.tobytes()
    assert mappers[0].grid.log_odds.tobytes() == mappers[1].grid.log_odds.tobytes()


@pytest.mark.parametrize("mapper_kind", ["correlative", "scan_matching", "graph"])
def test_near_echoes_kept_echo_by_echo_equal_the_maximum_filter(mapper_kind: str) -> None:
    """The mask each echo updates, cut to boxes (also through echoes), against the filter."""
    env = gym.make("OccGrid-Maze-v0")
    explorer: Any = make_explorer("frontier", env, mapper_kind=mapper_kind)
    obs, _ = env.reset(seed=1)
    explorer.reset(seed=1)
    mapper = explorer.mapper
    rng = np.random.default_rng(5)
    rows, cols = mapper.hits.shape
    cut = 0
    for step in range(400):
        obs, *_ = env.step(explorer.act(obs))
        if step % 20:
            continue
        boxes: list[Any] = [None, bounding_box(mapper.grid.explored, margin=2)]
        hit_rows, hit_cols = np.nonzero(mapper.hits)
        for _ in range(6):
            # A box with an echo on (or just outside) its border.
            k = int(rng.integers(0, hit_rows.size))
            r0 = int(hit_rows[k]) + int(rng.integers(-1, 2))
            c0 = max(0, int(hit_cols[k]) - int(rng.integers(0, 30)))
            boxes.append((slice(max(0, r0), rows), slice(c0, min(cols, c0 + 40))))
        for box in boxes:
            for reach in (1, 2):
                new = mapper.near_echoes(box, reach)
                hits = mapper.hits if box is None else mapper.hits[box]
                old = ndimage.maximum_filter(hits, size=2 * reach + 1) > 0
                assert new.dtype == old.dtype and np.array_equal(new, old)
            if box is not None and box[0].start > 0:
                outside = mapper.hits[box[0].start - 1, box[1]] > 0
                cut += bool(np.any(outside))
    assert cut > 5  # boxes with echoes just outside their border were tested


@pytest.mark.parametrize(
    ("world", "preset"), [("maze", "default"), ("office", "default"), ("maze", "paper")]
)
def test_value_iteration_with_repaired_v_replays_the_fresh_solves(world: str, preset: str) -> None:
    """Two explorers, V repaired at each total update or solved anew: the same V (bit for
    bit) at every step, so the same actions (the paper's preset: capped V, occupied cells
    as goals of cost 1, the cells under the robot explored only while it stands there)."""
    runs = []
    for repair in (True, False):
        env = gym.make("OccGrid-v0", world=world)
        explorer: Any = make_explorer("value_iteration", env, preset=preset)
        explorer.repair_values = repair
        obs, _ = env.reset(seed=4)
        explorer.reset(seed=4)
        runs.append((env, explorer, obs))
    repaired = 0
    for _ in range(500 if preset == "default" else 250):
        actions = []
        for k, (env, explorer, obs) in enumerate(runs):
            action = explorer.act(obs)
            actions.append(action.tobytes())
            runs[k] = (env, explorer, env.step(action)[0])
        assert actions[0] == actions[1]
        assert runs[0][1].values.tobytes() == runs[1][1].values.tobytes()
        repaired += runs[0][1]._repair.last_invalidated >= 0 and runs[0][1]._since_update == 1
    assert repaired > 10


def test_descent_of_v_equals_the_python_loop() -> None:
    """Every cell the compiled descent returns along a drive, against the Python loop."""
    env = gym.make("OccGrid-Office-v0")
    explorer: Any = make_explorer("value_iteration", env)
    obs, _ = env.reset(seed=2)
    explorer.reset(seed=2)
    rng = np.random.default_rng(0)
    compared = 0
    for _ in range(300):
        obs, *_ = env.step(explorer.act(obs))
        values = explorer.values
        finite = np.argwhere(np.isfinite(values) & (values > 0))
        for r, c in finite[rng.integers(0, len(finite), 5)]:
            heading = float(rng.uniform(-4, 4))
            cells = explorer._descend(int(r), int(c), heading)
            assert cells == explorer._descend_python(int(r), int(c), heading)
            compared += len(cells) > 1
    assert compared > 500


@pytest.mark.parametrize("with_clearance", [False, True])
def test_first_in_sight_is_the_first_clear_line_of_lines_of_sight(with_clearance: bool) -> None:
    """The compiled best-first test answers what the first True of the numpy test is,
    on cluttered random grids, for starts at the edge and ends outside the grid."""
    from agents.kernels import first_in_sight
    from agents.planning import lines_of_sight

    rng = np.random.default_rng(3)
    for trial in range(60):
        shape = (int(rng.integers(5, 60)), int(rng.integers(5, 60)))
        blocking = rng.random(shape) < rng.uniform(0.0, 0.3)
        clearance = ndimage.distance_transform_edt(~blocking) * 0.01
        min_clearance = float(rng.uniform(0.0, 0.03)) if with_clearance else 0.0
        start = (int(rng.integers(0, shape[0])), int(rng.integers(0, shape[1])))
        rows = rng.integers(-3, shape[0] + 3, size=200)
        cols = rng.integers(-3, shape[1] + 3, size=200)
        clear = lines_of_sight(
            blocking, start, rows, cols, clearance if with_clearance else None, min_clearance
        )
        expected = int(np.flatnonzero(clear)[0]) if clear.any() else -1
        got = first_in_sight(
            blocking,
            clearance if with_clearance else np.empty((0, 0)),
            min_clearance,
            start[0],
            start[1],
            rows.astype(np.int64),
            cols.astype(np.int64),
        )
        assert got == expected, trial
        # and over the ends that are blocked only, none is found
        blocked = ~clear
        if blocked.any():
            assert (
                first_in_sight(
                    blocking,
                    clearance if with_clearance else np.empty((0, 0)),
                    min_clearance,
                    start[0],
                    start[1],
                    rows[blocked].astype(np.int64),
                    cols[blocked].astype(np.int64),
                )
                == -1
            )

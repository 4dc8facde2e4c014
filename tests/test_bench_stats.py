"""IQM and stratified bootstrap intervals of the benchmark's aggregate table."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from agents.bench.report import pooled_records, summary_markdown
from agents.bench.stats import aggregate, iqm, stratified_bootstrap, time_to_level


def test_iqm_is_the_mean_of_the_middle_half() -> None:
    assert iqm([1.0, 2.0, 3.0, 4.0]) == pytest.approx(2.5)
    # One wild run out of eight moves the IQM not at all, the mean by a lot.
    runs = [0.9, 0.91, 0.92, 0.93, 0.94, 0.95, 0.96, 0.0]
    assert iqm(runs) == pytest.approx(np.mean([0.91, 0.92, 0.93, 0.94]))
    assert np.mean(runs) < 0.83
    with pytest.raises(ValueError, match="at least one value"):
        iqm([])
    with pytest.raises(ValueError, match="all finite"):
        iqm([0.5, float("nan")])


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 7, 8, 35, 105])
def test_trimmed_mean_is_scipys(n: int) -> None:
    from scipy import stats as scipy_stats

    from agents.bench.stats import _trim_mean

    rng = np.random.default_rng(n)
    values = rng.random(n)
    assert _trim_mean(values) == pytest.approx(scipy_stats.trim_mean(values, 0.25), abs=1e-12)
    resamples = rng.random((50, n))  # the bootstrap's rows
    np.testing.assert_allclose(
        _trim_mean(resamples, axis=1), scipy_stats.trim_mean(resamples, 0.25, axis=1), atol=1e-12
    )


def test_stratified_bootstrap_brackets_the_estimate_and_repeats() -> None:
    rng = np.random.default_rng(1)
    groups = [rng.normal(0.8, 0.05, 5), rng.normal(0.6, 0.05, 5)]
    interval = stratified_bootstrap(groups, np.mean)
    assert interval.low < interval.estimate < interval.high
    assert interval.estimate == pytest.approx(np.mean(np.concatenate(groups)))
    assert stratified_bootstrap(groups, np.mean) == interval  # seeded: the same every time
    # Constant groups leave nothing to resample: a zero-width interval.
    flat = stratified_bootstrap([[0.5, 0.5], [0.7, 0.7, 0.7]], np.mean)
    assert flat.low == flat.high == pytest.approx(flat.estimate)


def test_stratification_keeps_every_worlds_weight() -> None:
    # Two worlds of very different scores: an unstratified bootstrap of the 6 pooled runs
    # could draw all of them from one world; the stratified one always draws 3 of each,
    # so its mean never leaves the middle.
    groups = [[1.0, 1.0, 1.0], [0.0, 0.0, 0.0]]
    interval = stratified_bootstrap(groups, np.mean, repetitions=500)
    assert interval.low == interval.high == pytest.approx(0.5)
    with pytest.raises(ValueError, match="none of them empty"):
        stratified_bootstrap([[0.5], []])
    with pytest.raises(ValueError, match="confidence"):
        stratified_bootstrap([[0.5]], confidence=1.0)


def _record(explorer: str, world: str, seed: int, coverage: float, t95: float | None) -> dict:
    return {
        "explorer": explorer,
        "world": world,
        "seed": seed,
        "coverage_final": coverage,
        "t95_s": t95,
        "max_sim_time_s": 600.0,
    }


def _records() -> list[dict[str, Any]]:
    out = []
    for seed in range(4):
        for world in ("maze", "office"):
            out.append(_record("good", world, seed, 0.99 - 0.001 * seed, 120.0 + seed))
            out.append(_record("poor", world, seed, 0.70 + 0.01 * seed, None))
    return out


def test_aggregate_separates_explorers_and_counts_unreached_levels_at_the_budget() -> None:
    records = _records()
    assert time_to_level(records[1], 95) == 600.0
    coverage = aggregate(records, lambda r: r["coverage_final"])
    assert coverage["good"].low > coverage["poor"].high  # intervals do not overlap
    times = aggregate(records, lambda r: time_to_level(r, 95))
    assert times["poor"].estimate == 600.0 and times["good"].high < 130.0


def test_summary_has_the_aggregate_table() -> None:
    records = _records()
    for r in records:
        r.update({"coverage_target": 0.99, "auc": r["coverage_final"]})
    text = summary_markdown(records)
    table = text.split("## Aggregate over worlds and seeds: IQM [95 % CI]")[1].split("## ")[0]
    good = next(line for line in table.splitlines() if line.startswith("| `good`"))
    poor = next(line for line in table.splitlines() if line.startswith("| `poor`"))
    assert "| 8 (2) |" in good and good.endswith("| 8/8 |")
    assert poor.endswith("| 0/8 |") and "10.0 [10.0, 10.0]" in poor  # 600 s at the budget


def test_summary_gives_the_mean_time_to_95_beside_its_iqm() -> None:
    # Three runs reach 95 % after 1 min, one never does (600 s at its budget): the IQM of
    # the time trims that run, the mean ("95 % no later on average") does not.
    records = [_record("late", "maze", seed, 0.99, 60.0) for seed in range(3)]
    records.append(_record("late", "maze", 3, 0.80, None))
    for r in records:
        r.update({"coverage_target": 0.99, "auc": r["coverage_final"]})
    table = summary_markdown(records).split("## Aggregate over worlds")[1].split("## ")[0]
    header = next(line for line in table.splitlines() if line.startswith("| explorer"))
    row = next(line for line in table.splitlines() if line.startswith("| `late`"))
    cells = dict(zip(header.split(" | "), row.split(" | "), strict=True))
    assert cells["t95 (min) IQM"].startswith("1.0 [")
    assert cells["t95 (min) mean"].startswith("3.2 [")  # (3 x 60 + 600) / 4 s = 3.25 min
    assert row.endswith("| 3/4 |")


def test_summary_pools_a_groups_explorers_as_one() -> None:
    records = _records()
    for r in records:
        r.update({"coverage_target": 0.99, "auc": r["coverage_final"]})
    groups = {"recipe": ["good", "poor"]}
    pooled = pooled_records(records, groups)
    assert len(pooled) == 16 and {r["explorer"] for r in pooled} == {"recipe"}
    assert {r["explorer"] for r in records} == {"good", "poor"}  # copies, not relabelled
    text = summary_markdown(records, groups=groups)
    table = text.split("## Aggregate over worlds and seeds: IQM [95 % CI]")[1].split("## ")[0]
    row = next(line for line in table.splitlines() if line.startswith("| group `recipe`"))
    assert row.startswith("| group `recipe` (`good`, `poor`) | 16 (2) |")
    assert row.endswith("| 8/16 |")
    expected = aggregate(pooled, lambda r: r["coverage_final"])["recipe"]
    assert expected.text(100.0, 1) in row
    # Pooled, the IQM lies between the two explorers' own (half the runs are each).
    own = aggregate(records, lambda r: r["coverage_final"])
    assert own["poor"].estimate < expected.estimate < own["good"].estimate
    assert "group" not in summary_markdown(records).split("## Aggregate")[1].split("## ")[0]

"""Aggregate scores over worlds and seeds with confidence intervals, as rliable reports them.

Agarwal et al., "Deep reinforcement learning at the edge of the statistical precipice"
(NeurIPS 2021), recommend for a handful of runs per task: the interquartile mean (IQM, the
mean of the middle 50 % of all runs pooled over tasks), robust to a few outlying runs yet
less noisy than the median; and *stratified* bootstrap confidence intervals, which resample
runs with replacement within each task (here: each world), so that every resample keeps
every world's weight. This module is that recipe on the benchmark's records, with numpy
(scipy's trimmed mean, written out); the bootstrap's generator is seeded, so a report's
intervals are the same every time it is written.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "Interval",
    "aggregate",
    "iqm",
    "stratified_bootstrap",
    "time_to_level",
]


def _trim_mean(values: np.ndarray, axis: int = 0) -> Any:
    """``scipy.stats.trim_mean(values, 0.25, axis)``: the mean once ``int(0.25 n)`` values
    are cut from each end (tested against scipy's).

    Written out rather than imported: ``scipy.stats`` takes about 0.85 s to import here,
    some 4 % of the default benchmark's wall time, for four lines of numpy.
    """
    array = np.asarray(values)
    n = array.shape[axis]
    cut = int(0.25 * n)
    if cut == 0:
        return np.mean(array, axis=axis)
    kept = np.take(np.sort(array, axis=axis), np.arange(cut, n - cut), axis=axis)
    return np.mean(kept, axis=axis)


def iqm(values: np.ndarray | Sequence[float]) -> float:
    """Interquartile mean: the mean of the values between the 25th and 75th percentiles.

    Raises:
        ValueError: For no values, or a value that is not finite.
    """
    array = np.asarray(values, dtype=np.float64).ravel()
    if array.size == 0 or not np.all(np.isfinite(array)):
        raise ValueError(f"iqm needs at least one value, all finite, got {array!r}")
    return float(_trim_mean(array))


@dataclass(frozen=True)
class Interval:
    """A point estimate and its confidence interval."""

    estimate: float
    low: float
    high: float

    def text(self, scale: float = 1.0, decimals: int = 2) -> str:
        """``estimate [low, high]``, each times ``scale``."""
        f = f"{{:.{decimals}f}}"
        return (
            f"{f.format(self.estimate * scale)} "
            f"[{f.format(self.low * scale)}, {f.format(self.high * scale)}]"
        )


def stratified_bootstrap(
    groups: Sequence[np.ndarray | Sequence[float]],
    statistic: Callable[[np.ndarray], float] = iqm,
    repetitions: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
) -> Interval:
    """The statistic of all runs pooled, with a percentile interval from a stratified bootstrap.

    Args:
        groups: The runs' scores, one array per task (world); each is resampled with
            replacement to its own size, and the resampled groups are pooled.
        statistic: Of the pooled scores (:func:`iqm` by default; ``np.mean`` works too).
        repetitions: Bootstrap resamples.
        confidence: Of the interval, in (0, 1).
        seed: Of the resampling generator.

    Raises:
        ValueError: For no runs, an empty group, or settings out of range.
    """
    arrays = [np.asarray(g, dtype=np.float64).ravel() for g in groups]
    if not arrays or any(a.size == 0 for a in arrays):
        raise ValueError("stratified_bootstrap needs at least one group, none of them empty")
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    if repetitions < 1:
        raise ValueError(f"repetitions must be >= 1, got {repetitions}")
    rng = np.random.default_rng(seed)
    estimate = statistic(np.concatenate(arrays))
    # Every resample at once: row k holds resample k of each group, side by side.
    resamples = np.concatenate(
        [a[rng.integers(0, a.size, (repetitions, a.size))] for a in arrays], axis=1
    )
    if statistic is iqm:
        draws = np.asarray(_trim_mean(resamples, axis=1), dtype=np.float64)
    elif statistic is np.mean:
        draws = resamples.mean(axis=1)
    else:
        draws = np.array([statistic(row) for row in resamples])
    tail = 50.0 * (1.0 - confidence)
    low, high = np.percentile(draws, [tail, 100.0 - tail])
    return Interval(float(estimate), float(low), float(high))


def time_to_level(record: dict[str, Any], level: int) -> float:
    """A run's time to ``level`` % coverage (s), its time limit where it never got there.

    Counting an unreached level at the budget (rather than leaving the run out) keeps the
    runs that fail in the aggregate, as a score of "at least this slow".
    """
    value = record.get(f"t{level}_s")
    return float(record["max_sim_time_s"] if value is None else value)


def aggregate(
    records: Sequence[dict[str, Any]],
    score: Callable[[dict[str, Any]], float],
    statistic: Callable[[np.ndarray], float] = iqm,
    **bootstrap: Any,
) -> dict[str, Interval]:
    """Per explorer: ``statistic`` of ``score`` over all its runs, stratified by world."""
    out: dict[str, Interval] = {}
    for explorer in dict.fromkeys(r["explorer"] for r in records):
        mine = [r for r in records if r["explorer"] == explorer]
        worlds = dict.fromkeys(r["world"] for r in mine)
        groups = [[score(r) for r in mine if r["world"] == w] for w in worlds]
        out[explorer] = stratified_bootstrap(groups, statistic, **bootstrap)
    return out

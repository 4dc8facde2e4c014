"""``occgrid-bench ... --compare BASELINE``: did a sweep get worse than a stored one?

For each explorer and world in both, the means over seeds of final coverage and AUC (higher
is better; worse by more than ``tolerance``, absolute, is a regression) and of the times to
90 % and 99 % coverage (lower is better; worse by more than ``tolerance`` as a fraction of the
baseline's time, or reached by fewer runs, is a regression). Pairs only one side has are
listed, not judged. Seeds of the two sides are compared as they are: compare sweeps of the
same seeds and budgets (the table says when they differ).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from agents.bench.runs import BenchSpecError

__all__ = ["DEFAULT_TOLERANCE", "CompareReport", "compare_results", "load_baseline"]

#: Default allowed worsening: 0.01 of coverage or AUC, 1 % of a time.
DEFAULT_TOLERANCE = 0.01
_HIGHER = ("coverage_final", "auc")
_LOWER = ("t90_s", "t99_s")


def load_baseline(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The records of a baseline ``results.json`` (or of the folder holding one).

    Raises:
        BenchSpecError: For a missing or malformed file, naming it.
    """
    file = Path(path)
    if file.is_dir():
        file = file / "results.json"
    try:
        records = json.loads(file.read_text(encoding="utf-8"))
    except OSError as exc:
        raise BenchSpecError(f"baseline {str(file)!r} cannot be read: {exc}") from exc
    except ValueError as exc:
        raise BenchSpecError(f"baseline {str(file)!r} is not JSON: {exc}") from exc
    if not isinstance(records, list) or not all(
        isinstance(r, dict) and {"explorer", "world", "seed"} <= set(r) for r in records
    ):
        raise BenchSpecError(
            f"baseline {str(file)!r} is not an occgrid-bench results.json (a list of run records)"
        )
    return records


@dataclass
class CompareReport:
    """The outcome of a comparison.

    Attributes:
        rows: One row per (explorer, world, metric): baseline, current, change, verdict.
        regressions: The rows that got worse beyond the tolerance.
        only_baseline: (explorer, world) pairs the current sweep lacks.
        only_current: (explorer, world) pairs the baseline lacks.
        tolerance: The tolerance used.
    """

    rows: list[dict[str, Any]] = field(default_factory=list)
    regressions: list[dict[str, Any]] = field(default_factory=list)
    only_baseline: list[tuple[str, str]] = field(default_factory=list)
    only_current: list[tuple[str, str]] = field(default_factory=list)
    tolerance: float = DEFAULT_TOLERANCE

    def markdown(self) -> str:
        """The comparison as a Markdown section."""
        verdict = f"{len(self.regressions)} regression(s)" if self.regressions else "no regression"
        lines = [
            f"## Comparison with the baseline (tolerance {self.tolerance:g}): {verdict}",
            "",
            "| explorer | world | metric | seeds base/now | baseline | now | verdict |",
            "|---|---|---|---|---:|---:|---|",
        ]
        for row in self.rows:
            lines.append(
                f"| `{row['explorer']}` | {row['world']} | {row['metric']} | {row['seeds']} | "
                f"{row['baseline']} | {row['current']} | {row['verdict']} |"
            )
        sides = (("only in the baseline", self.only_baseline), ("new", self.only_current))
        for what, pairs in sides:
            if pairs:
                lines += ["", f"{what}: " + ", ".join(f"`{e}` on {w}" for e, w in pairs)]
        lines.append("")
        return "\n".join(lines)


def _group(records: Sequence[dict[str, Any]]) -> dict[tuple[str, str], list[dict[str, Any]]]:
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for record in records:
        groups.setdefault((record["explorer"], record["world"]), []).append(record)
    return groups


def _fmt(value: float | None, metric: str) -> str:
    if value is None:
        return "—"
    return f"{value / 60:.2f} min" if metric.endswith("_s") else f"{value:.3f}"


def compare_results(
    baseline: str | os.PathLike[str] | Sequence[dict[str, Any]],
    records: Sequence[dict[str, Any]],
    tolerance: float = DEFAULT_TOLERANCE,
) -> CompareReport:
    """Compare a sweep's records with a baseline's (see the module docstring).

    Args:
        baseline: A baseline ``results.json`` path (or folder), or its records.
        records: The current sweep's records.
        tolerance: Allowed worsening (>= 0).

    Raises:
        BenchSpecError: For a bad baseline or tolerance.
    """
    if not (math.isfinite(tolerance) and tolerance >= 0):
        raise BenchSpecError(f"--tolerance {tolerance!r} must be a number >= 0")
    base = load_baseline(baseline) if isinstance(baseline, (str, os.PathLike)) else baseline
    old, new = _group(base), _group(records)
    report = CompareReport(tolerance=tolerance)
    report.only_baseline = [pair for pair in old if pair not in new]
    report.only_current = [pair for pair in new if pair not in old]
    for pair in [p for p in old if p in new]:
        before, now = old[pair], new[pair]
        seeds = f"{len(before)}/{len(now)}"
        for metric in (*_HIGHER, *_LOWER):
            b_vals = [float(r[metric]) for r in before if r.get(metric) is not None]
            n_vals = [float(r[metric]) for r in now if r.get(metric) is not None]
            b_mean = float(np.mean(b_vals)) if b_vals else None
            n_mean = float(np.mean(n_vals)) if n_vals else None
            worse = False
            if metric in _HIGHER:
                worse = b_mean is not None and (n_mean is None or n_mean < b_mean - tolerance)
            else:
                b_share = len(b_vals) / len(before)
                n_share = len(n_vals) / len(now)
                if n_share < b_share - 1e-9:
                    worse = True
                elif b_mean is not None and n_mean is not None:
                    worse = n_mean > b_mean * (1.0 + tolerance)
            row = {
                "explorer": pair[0],
                "world": pair[1],
                "metric": metric,
                "seeds": seeds,
                "baseline": _fmt(b_mean, metric)
                + ("" if metric in _HIGHER else f" ({len(b_vals)}/{len(before)})"),
                "current": _fmt(n_mean, metric)
                + ("" if metric in _HIGHER else f" ({len(n_vals)}/{len(now)})"),
                "verdict": "**worse**" if worse else "ok",
            }
            report.rows.append(row)
            if worse:
                report.regressions.append(row)
    return report

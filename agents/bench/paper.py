"""The paper's results table, reproduced: ``occgrid-bench paper`` (or ``occgrid-bench --paper``).

Runs the paper's explorer, value iteration over the belief grid, as section 4.5 describes it
(``value_iteration@preset=paper``, on the unclamped grid of ``configs/env/paper.yaml``) and,
as a different method, this project's default explorer (``value_iteration``: its own
scan-matched map, inflated walls, path following; default env config) on the three test
worlds of the paper (open 1 m x 1 m, maze and office 1.5 m x 1.5 m), 5 seeds each, and prints

* our simulated times to 95 % and 99 % of the reachable free space beside the paper's
  section 7: "full explorations took 8 minutes on an average" (open) and "the robot was
  navigating for 22 and 20 minutes respectively on an average" (maze, office). The paper
  does not say what "full" means in cells; 99 % is our reading of it;
* our odometry error beside Fig. 9 ("Error in orientation alternates frequently and it
  reaches 3 degrees. Error in position ... approaches 10% of the route travelled"): the
  largest heading error of a run and the final position error as a share of the route.

The sweep's usual outputs (``results.json``, ``summary.md``, PNGs) go to ``--out`` as well,
with ``paper_table.md`` holding the two tables; finished runs are skipped on a rerun (and
``--rerun``, ``--seeds``, ``--explorers``, ``--worlds``, ``--backend``, ``--ray-address`` work
as for ``occgrid-bench run``). This module only holds the setting and the tables; the sweep
itself is :mod:`agents.bench.sweep`'s, driven by :mod:`agents.bench.cli`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["PAPER_EXPLORERS", "PAPER_MINUTES", "PAPER_WORLDS", "paper_tables"]

#: The paper's full-exploration times (min, means over its trials), section 7.
PAPER_MINUTES: dict[str, float] = {"open": 8.0, "maze": 22.0, "office": 20.0}
PAPER_WORLDS: tuple[str, ...] = tuple(PAPER_MINUTES)
#: Fig. 9: heading error "reaches 3 degrees"; position error "approaches 10% of the route".
PAPER_HEADING_ERROR_DEG = 3.0
PAPER_POSITION_ERROR_PCT = 10.0
PAPER_EXPLORERS: tuple[str, ...] = ("value_iteration@preset=paper", "value_iteration")
#: The spec of the paper's own method; every other explorer is marked as a different method.
PAPER_METHOD = PAPER_EXPLORERS[0]
DEFAULT_SEEDS = 5
#: Twice the paper's longest time, so a slower-than-published run still finishes.
DEFAULT_MAX_SIM_TIME_S = 2400.0
DEFAULT_OUT = "out/paper"


def _mean_std(values: list[float]) -> str:
    if not values:
        return "—"
    text = f"{np.mean(values):.1f}"
    if len(values) > 1:
        text += f" ± {np.std(values, ddof=1):.1f}"
    return text


def _time_cell(runs: list[dict[str, Any]], key: str) -> str:
    reached = [r[key] / 60.0 for r in runs if r.get(key) is not None]
    if not runs:
        return "—"
    if not reached:
        budget = max(r["max_sim_time_s"] for r in runs) / 60.0
        best = max(r["coverage_final"] for r in runs) * 100
        return f"not reached in {budget:g} min (0/{len(runs)}; best {best:.0f} %)"
    return f"{_mean_std(reached)} ({len(reached)}/{len(runs)})"


def _heading(explorer: str) -> str:
    if explorer == PAPER_METHOD:
        return f"`{explorer}` (section 4.5)"
    return f"`{explorer}` (a different method)"


def paper_tables(records: Sequence[dict[str, Any]], explorers: Sequence[str]) -> str:
    """The two Markdown tables: exploration times and odometry errors, ours beside the paper's.

    The paper's method comes first beside the paper's times; any other explorer gets its own
    columns, headed as a different method.
    """
    lines: list[str] = []
    worlds = list(dict.fromkeys(r["world"] for r in records))
    ordered = sorted(explorers, key=lambda e: e != PAPER_METHOD)
    lines += [
        "## Exploration time, simulated minutes (ours: mean ± sd over seeds, (k/n) runs "
        "that got there)",
        "",
        "| world | paper, section 7 (full exploration, mean) | "
        + " | ".join(f"{_heading(e)}: 95 % | 99 %" for e in ordered)
        + " |",
        "|---|---:|" + "---:|---:|" * len(ordered),
    ]
    for world in worlds:
        paper = PAPER_MINUTES.get(world)
        cells = []
        for e in ordered:
            runs = [r for r in records if r["world"] == world and r["explorer"] == e]
            cells += [_time_cell(runs, "t95_s"), _time_cell(runs, "t99_s")]
        lines.append(
            f"| {world} | {'—' if paper is None else f'{paper:g}'} | " + " | ".join(cells) + " |"
        )
    lines.append("")
    lines += [
        "## Odometry error (Fig. 9; ours: mean ± sd over all runs of the explorer)",
        "",
        "| figure | paper, Fig. 9 | " + " | ".join(_heading(e) for e in ordered) + " |",
        "|---|---:|" + "---:|" * len(ordered),
    ]
    rows = (
        (
            "largest heading error (deg)",
            "heading_error_max_deg",
            f"reaches {PAPER_HEADING_ERROR_DEG:g}",
        ),
        (
            "final position error (% of route)",
            "position_error_pct_route",
            f"approaches {PAPER_POSITION_ERROR_PCT:g}",
        ),
        ("final position error (cm)", "pose_error_m", "—"),
        ("route travelled (m)", "path_length_m", "—"),
    )
    for label, key, paper_value in rows:
        scale = 100.0 if key == "pose_error_m" else 1.0
        cells = [
            _mean_std(
                [scale * r[key] for r in records if r["explorer"] == e and r.get(key) is not None]
            )
            for e in ordered
        ]
        lines.append(f"| {label} | {paper_value} | " + " | ".join(cells) + " |")
    lines.append("")
    lines.append(
        "The paper's explorer plans on the env's belief grid at the raw odometry pose, so its "
        "odometry error is the error of the map it plans on; the default explorer plans on "
        "its own map at scan-matched poses, and its row is the raw odometry's error beneath "
        "that."
    )
    lines.append("")
    return "\n".join(lines)

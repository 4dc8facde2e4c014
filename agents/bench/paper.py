"""The paper's results table, reproduced: ``occgrid-bench paper`` (or ``occgrid-bench --paper``).

Runs the paper's explorer, value iteration over the belief grid, in its published form
(``value_iteration@preset=paper``) and in this project's default form (``value_iteration``) on
the three test worlds of the paper (open 1 m x 1 m, maze and office 1.5 m x 1.5 m), 5 seeds
each, and prints

* our simulated time to full exploration beside the paper's 8, 22 and 20 minutes (section 6).
  "Full" is ``t99_s``, the first time 99 % of the reachable free space is explored (the paper
  does not define it; it stopped when nothing unexplored was left in reach);
* our odometry error beside Fig. 9: the largest heading error of a run (the paper: it
  alternates and reaches about 3 degrees) and the final position error as a share of the route
  travelled (the paper: it approaches about 10 %).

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

#: The paper's full-exploration times (min), section 6.
PAPER_MINUTES: dict[str, float] = {"open": 8.0, "maze": 22.0, "office": 20.0}
PAPER_WORLDS: tuple[str, ...] = tuple(PAPER_MINUTES)
#: Fig. 9: heading error "reaches 3 degrees"; position error "approaches 10 % of the route".
PAPER_HEADING_ERROR_DEG = 3.0
PAPER_POSITION_ERROR_PCT = 10.0
PAPER_EXPLORERS: tuple[str, ...] = ("value_iteration@preset=paper", "value_iteration")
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


def paper_tables(records: Sequence[dict[str, Any]], explorers: Sequence[str]) -> str:
    """The two Markdown tables: exploration times and odometry errors, ours beside the paper's."""
    lines: list[str] = []
    worlds = list(dict.fromkeys(r["world"] for r in records))
    for key, what in (("t99_s", "full exploration (99 %)"), ("t95_s", "95 % coverage")):
        lines += [
            f"## Time to {what}, simulated minutes (ours: mean ± sd over seeds, (k/n) runs "
            "that got there)",
            "",
            "| world | paper (full) | " + " | ".join(f"`{e}`" for e in explorers) + " |",
            "|---|---:|" + "---:|" * len(explorers),
        ]
        for world in worlds:
            paper = PAPER_MINUTES.get(world)
            cells = [
                _time_cell([r for r in records if r["world"] == world and r["explorer"] == e], key)
                for e in explorers
            ]
            lines.append(
                f"| {world} | {'—' if paper is None else f'{paper:g}'} | "
                + " | ".join(cells)
                + " |"
            )
        lines.append("")
    lines += [
        "## Odometry error (Fig. 9; ours: mean ± sd over all runs of the explorer)",
        "",
        "| figure | paper | " + " | ".join(f"`{e}`" for e in explorers) + " |",
        "|---|---:|" + "---:|" * len(explorers),
    ]
    rows = (
        (
            "largest heading error (deg)",
            "heading_error_max_deg",
            f"about {PAPER_HEADING_ERROR_DEG:g}",
        ),
        (
            "final position error (% of route)",
            "position_error_pct_route",
            f"about {PAPER_POSITION_ERROR_PCT:g}",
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
            for e in explorers
        ]
        lines.append(f"| {label} | {paper_value} | " + " | ".join(cells) + " |")
    lines.append("")
    return "\n".join(lines)

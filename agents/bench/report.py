"""Benchmark outputs: ``results.json``, ``results.csv``, ``summary.md`` and the figures.

Everything here is regenerated from the per-run files in ``OUT/runs/`` (one ``.json`` record and
one ``.npz`` of final maps and trajectories per run), so a partial or resumed sweep reports
exactly the runs it has.
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.bench.runs import COVERAGE_LEVELS, RECORD_KEYS, slug
from agents.bench.stats import aggregate, time_to_level

__all__ = [
    "plot_coverage",
    "plot_coverage_grid",
    "plot_maps",
    "plot_time_to_coverage",
    "plot_trajectories",
    "summary_markdown",
    "write_report",
    "write_results",
]

Column = tuple[str, str, float, int]

#: The coverage and time table: (record key, header, scale, decimals).
COVERAGE_COLUMNS: tuple[Column, ...] = (
    ("coverage_final", "coverage", 100.0, 1),
    *((f"t{level}_s", f"t{level} (min)", 1.0 / 60.0, 1) for level in COVERAGE_LEVELS),
    ("auc", "AUC", 1.0, 3),
    ("unsensed_patch_max_m2", "largest unsensed (cm^2)", 1.0e4, 0),
    ("path_length_m", "path (m)", 1.0, 1),
    ("rotations", "rotations", 1.0, 1),
    ("collisions", "collisions", 1.0, 1),
    ("decision_ms_mean", "decision (ms)", 1.0, 2),
)
#: The map and pose table; columns whose key no record has are left out (older run files).
MAP_POSE_COLUMNS: tuple[Column, ...] = (
    ("map_occ_precision", "occ prec", 1.0, 2),
    ("map_occ_recall", "occ recall", 1.0, 2),
    ("map_occ_f1", "occ F1", 1.0, 2),
    ("map_free_precision", "free prec", 1.0, 3),
    ("map_wall_p95_m", "wall p95 (cm)", 100.0, 1),
    ("own_map_occ_f1", "own map F1", 1.0, 2),
    ("own_map_wall_p95_m", "own wall p95 (cm)", 100.0, 1),
    ("pose_error_m", "pose err (cm)", 100.0, 1),
    ("heading_error_max_deg", "max heading err (deg)", 1.0, 1),
    ("position_error_pct_route", "pose err (% route)", 1.0, 1),
    ("own_pose_error_m", "own pose err (cm)", 100.0, 1),
    ("own_position_error_max_m", "own max pose err (cm)", 100.0, 1),
    ("own_heading_error_max_deg", "own max heading err (deg)", 1.0, 1),
)

#: Okabe & Ito's colour-blind-safe palette (Color Universal Design), black last; explorers
#: keep their colour (and line style) in every figure of a sweep.
PALETTE: tuple[str, ...] = (
    "#0072B2",  # blue
    "#E69F00",  # orange
    "#009E73",  # bluish green
    "#CC79A7",  # reddish purple
    "#56B4E9",  # sky blue
    "#D55E00",  # vermillion
    "#F0E442",  # yellow
    "#000000",  # black
)
_LINESTYLES: tuple[str, ...] = ("-", "--", "-.", ":")
#: What the shaded band of a coverage curve is, said on every figure.
BAND_LABEL = "line: mean over seeds; band: min to max over seeds"


def explorer_styles(records: Sequence[dict[str, Any]]) -> dict[str, dict[str, str]]:
    """Colour and line style of each explorer, in first-seen order (stable across figures)."""
    explorers = _ordered([r["explorer"] for r in records])
    return {
        e: {
            "color": PALETTE[i % len(PALETTE)],
            "linestyle": _LINESTYLES[(i // len(PALETTE)) % len(_LINESTYLES)],
        }
        for i, e in enumerate(explorers)
    }


def _ordered(values: Sequence[str]) -> list[str]:
    """Distinct values in first-seen order."""
    return list(dict.fromkeys(values))


def write_results(out: Path, records: Sequence[dict[str, Any]]) -> None:
    """Write ``results.json`` (all records, with coverage curves) and ``results.csv`` (scalars)."""
    _atomic_text(out / "results.json", json.dumps(list(records), indent=1) + "\n")
    lines: list[list[Any]] = [list(RECORD_KEYS)]
    for record in records:
        lines.append(["" if record.get(key) is None else record.get(key) for key in RECORD_KEYS])
    tmp = out / "results.csv.tmp"
    with open(tmp, "w", newline="", encoding="utf-8") as fh:
        csv.writer(fh).writerows(lines)
    os.replace(tmp, out / "results.csv")


def _atomic_text(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def _cell(values: list[float | None], scale: float, decimals: int) -> str:
    """``mean ± std`` over the runs that have a value, with ``(k/n)`` when some have none."""
    present = [float(v) * scale for v in values if v is not None]
    if not present:
        return "—"
    mean = float(np.mean(present))
    text = f"{mean:.{decimals}f}"
    if len(present) > 1:
        text += f" ± {float(np.std(present, ddof=1)):.{decimals}f}"
    if len(present) < len(values):
        text += f" ({len(present)}/{len(values)})"
    return text


def _overview(records: Sequence[dict[str, Any]]) -> list[str]:
    """Explorer x world: final coverage (%) and AUC, means over seeds."""
    worlds = _ordered([r["world"] for r in records])
    lines = [
        "## Overview: final coverage % (AUC), mean over seeds",
        "",
        "| explorer | " + " | ".join(worlds) + " |",
        "|---|" + "---:|" * len(worlds),
    ]
    for explorer in _ordered([r["explorer"] for r in records]):
        cells = []
        for world in worlds:
            mine = [r for r in records if r["explorer"] == explorer and r["world"] == world]
            if not mine:
                cells.append("—")
                continue
            coverage = 100 * float(np.mean([r["coverage_final"] for r in mine]))
            auc = float(np.mean([r["auc"] for r in mine]))
            cells.append(f"{coverage:.0f} ({auc:.2f})")
        lines.append(f"| `{explorer}` | " + " | ".join(cells) + " |")
    lines.append("")
    return lines


#: The coverage level whose time the aggregate table reports (one of COVERAGE_LEVELS).
AGGREGATE_LEVEL = 95


def pooled_records(
    records: Sequence[dict[str, Any]], groups: Mapping[str, Sequence[str]]
) -> list[dict[str, Any]]:
    """The runs of each group's explorers, relabelled with the group's name (copies).

    A group pools several explorers, e.g. the policies of one recipe's training seeds, so
    that their runs are aggregated as one: the runs of all its explorers in a world form
    that world's stratum, as rliable pools the runs of every training seed.
    """
    pooled = []
    for name, members in groups.items():
        wanted = set(members)
        pooled += [{**r, "explorer": name} for r in records if r["explorer"] in wanted]
    return pooled


def _aggregate(
    records: Sequence[dict[str, Any]], groups: Mapping[str, Sequence[str]] | None = None
) -> list[str]:
    """Explorer (then each group): IQM and mean over all runs, with stratified bootstrap
    intervals."""
    level = AGGREGATE_LEVEL
    lines = [
        "## Aggregate over worlds and seeds: IQM [95 % CI]",
        "",
        "Interquartile mean of all runs, with 95 % intervals from a stratified bootstrap "
        "(runs resampled within each world, 2,000 resamples, seed 0; Agarwal et al. 2021). "
        f"t{level}: a run that never reached {level} % counts at its time limit."
        + (
            " A group pools the runs of its explorers (e.g. one recipe's training seeds)."
            if groups
            else ""
        ),
        "",
        f"| explorer | runs (worlds) | coverage % IQM | coverage % mean | t{level} (min) IQM "
        f"| t{level} (min) mean | reached {level} % |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    sections: list[tuple[Sequence[dict[str, Any]], Callable[[str], str]]] = [
        (records, lambda explorer: f"`{explorer}`")
    ]
    if groups:
        named = dict(groups)
        sections.append(
            (
                pooled_records(records, named),
                lambda group: f"group `{group}` ({', '.join(f'`{m}`' for m in named[group])})",
            )
        )
    for runs, label in sections:
        coverage_iqm = aggregate(runs, lambda r: float(r["coverage_final"]))
        coverage_mean = aggregate(runs, lambda r: float(r["coverage_final"]), np.mean)
        time_iqm = aggregate(runs, lambda r: time_to_level(r, level))
        time_mean = aggregate(runs, lambda r: time_to_level(r, level), np.mean)
        for explorer, interval in coverage_iqm.items():
            mine = [r for r in runs if r["explorer"] == explorer]
            worlds = len({r["world"] for r in mine})
            reached = sum(r.get(f"t{level}_s") is not None for r in mine)
            lines.append(
                f"| {label(explorer)} | {len(mine)} ({worlds}) | {interval.text(100.0, 1)} | "
                f"{coverage_mean[explorer].text(100.0, 1)} | "
                f"{time_iqm[explorer].text(1.0 / 60.0, 1)} | "
                f"{time_mean[explorer].text(1.0 / 60.0, 1)} | {reached}/{len(mine)} |"
            )
    lines.append("")
    return lines


def _provenance_lines(origin: dict[str, Any]) -> list[str]:
    commit = origin.get("git_commit")
    if commit is None:
        code = "not a git checkout"
    else:
        code = f"git {commit}" + (" (with uncommitted changes)" if origin.get("git_dirty") else "")
    packages = ", ".join(f"{k} {v}" for k, v in origin.get("packages", {}).items())
    return [
        f"`{origin.get('command', '')}`",
        "",
        f"Code: {code}; run {origin.get('date_utc', '?')}; Python {origin.get('python', '?')} "
        f"on {origin.get('platform', '?')}; {packages}.",
        "",
    ]


def _table(runs: Sequence[dict[str, Any]], columns: Sequence[Column], heading: str) -> list[str]:
    present = [c for c in columns if any(r.get(c[0]) is not None for r in runs)]
    if not present:
        return []
    lines = [heading, ""]
    lines.append("| " + " | ".join(["explorer", *(col[1] for col in present)]) + " |")
    lines.append("|" + "|".join(["---"] + ["---:"] * len(present)) + "|")
    for explorer in _ordered([r["explorer"] for r in runs]):
        mine = [r for r in runs if r["explorer"] == explorer]
        cells = [
            _cell([r.get(key) for r in mine], scale, decimals)
            for key, _, scale, decimals in present
        ]
        lines.append("| " + " | ".join([f"`{explorer}`", *cells]) + " |")
    lines.append("")
    return lines


def summary_markdown(
    records: Sequence[dict[str, Any]],
    title: str = "Benchmark",
    provenance: dict[str, Any] | None = None,
    groups: Mapping[str, Sequence[str]] | None = None,
) -> str:
    """Two Markdown tables per world (coverage and time; map and pose): mean ± sample
    standard deviation over seeds per explorer, under the sweep's provenance.

    Times to a coverage level are averaged over the runs that reached it; ``(k/n)`` says how
    many did, ``—`` that none did. ``groups`` (name -> explorer labels) adds a row per group
    to the aggregate table, over the pooled runs of its explorers (:func:`pooled_records`).
    """
    lines = [f"# {title}", ""]
    if provenance:
        lines += _provenance_lines(provenance)
    if not records:
        return "\n".join([*lines, "No finished runs.", ""])
    budget = sorted({r["max_sim_time_s"] for r in records})
    lines.append(
        f"Simulated time limit {', '.join(f'{b:g}' for b in budget)} s; episodes end at "
        f"{records[0]['coverage_target'] * 100:g} % coverage of the reachable free space. "
        "Cells: mean ± standard deviation over seeds; (k/n): runs that reached the level; "
        "coverage in %; AUC: mean coverage over the time limit; largest unsensed: the "
        "largest patch of reachable free space the sonar never covered (specks or a place "
        "never visited); decision: wall-clock ms of "
        "the explorer per step (the only wall-clock figure). Map accuracy of the env's "
        "grid, 2 cm tolerance: occ prec = belief-occupied cells within 2 cm of a true "
        "obstacle, occ recall = true boundary cells the sonar covered with a belief-occupied "
        "cell within 2 cm, F1 of the two, free prec = belief-free cells truly free, wall p95 "
        "= 95th percentile distance from belief-occupied cells to the nearest true obstacle; "
        "own map: the same for the map the explorer keeps itself (— when it keeps none); "
        "pose err: the odometry's position error at the end; own pose err: that of the "
        "pose the own map placed its last scan at, and own max: the largest along the run; "
        "own max heading err: the largest heading error of that pose along the run."
    )
    lines.append("")
    lines += _overview(records)
    lines += _aggregate(records, groups)
    for world in _ordered([r["world"] for r in records]):
        runs = [r for r in records if r["world"] == world]
        seeds = sorted({r["seed"] for r in runs})
        budgets = sorted({r["max_sim_time_s"] for r in runs})
        limit = ", ".join(f"{b:g}" for b in budgets)
        lines.append(f"## {world} ({len(seeds)} seeds, {limit} s)")
        lines.append("")
        lines += _table(runs, COVERAGE_COLUMNS, f"### {world}: coverage and time")
        lines += _table(runs, MAP_POSE_COLUMNS, f"### {world}: map and pose")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------- plots


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _curve(record: dict[str, Any], times: np.ndarray) -> np.ndarray:
    """The run's coverage at ``times`` (s), held at its final value after the episode ended."""
    curve = record["coverage_curve"]
    values = np.asarray(curve["coverage"], dtype=np.float64)
    index = np.minimum((times / curve["dt_s"]).round().astype(int), values.size - 1)
    held = values[index]
    held[times > record["sim_time_s"]] = record["coverage_final"]
    return held


def _coverage_axes(
    ax: Any,
    records: Sequence[dict[str, Any]],
    world: str,
    styles: dict[str, dict[str, str]] | None = None,
) -> None:
    runs = [r for r in records if r["world"] == world]
    styles = styles or explorer_styles(records)
    budget = max(r["max_sim_time_s"] for r in runs)
    dt = min(r["coverage_curve"]["dt_s"] for r in runs)
    times = np.arange(0.0, budget + 1e-9, dt)
    for explorer in _ordered([r["explorer"] for r in runs]):
        curves = np.stack([_curve(r, times) for r in runs if r["explorer"] == explorer]) * 100
        minutes = times / 60.0
        style = styles[explorer]
        ax.plot(minutes, curves.mean(axis=0), label=f"{explorer} (n={len(curves)})", **style)
        if len(curves) > 1:
            ax.fill_between(
                minutes, curves.min(axis=0), curves.max(axis=0), color=style["color"], alpha=0.2
            )
    ax.set_title(world)
    ax.set_xlabel("simulated time (min)")
    ax.set_ylabel("coverage of reachable free space (%)")
    ax.set_ylim(0, 100)
    ax.set_xlim(0, budget / 60.0)
    ax.grid(alpha=0.3)


def plot_coverage(records: Sequence[dict[str, Any]], world: str, path: Path) -> None:
    """Coverage over simulated time in one world: mean line per explorer, band = min..max."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    _coverage_axes(ax, records, world)
    ax.legend(fontsize=8, loc="lower right", title=BAND_LABEL, title_fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight", pad_inches=0.08)
    plt.close(fig)


def plot_coverage_grid(records: Sequence[dict[str, Any]], path: Path) -> None:
    """All worlds' coverage curves side by side (the README figure)."""
    plt = _pyplot()
    worlds = _ordered([r["world"] for r in records])
    cols = min(3, len(worlds))
    rows = math.ceil(len(worlds) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 3.6 * rows), squeeze=False)
    styles = explorer_styles(records)
    for ax, world in zip(axes.flat, worlds, strict=False):
        _coverage_axes(ax, records, world, styles)
    for ax in list(axes.flat)[len(worlds) :]:
        ax.axis("off")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(
        handles,
        [label.split(" (n=")[0] for label in labels],
        loc="lower center",
        ncol=min(6, len(labels)),
        fontsize=9,
        frameon=False,
        title=BAND_LABEL,
        title_fontsize=8,
    )
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    fig.savefig(path, dpi=100, bbox_inches="tight", pad_inches=0.08)
    plt.close(fig)


def plot_time_to_coverage(records: Sequence[dict[str, Any]], path: Path) -> None:
    """Simulated time to each coverage level (log scale), per world and explorer.

    Coverage curves of the good explorers lie on top of each other near 100 %; the time each
    takes to get to 50, 90, 95 and 99 % tells them apart. A marker is the mean over the seeds
    that got there, the bar spans their min to max, the label says how many got there
    (``k/n``); an explorer that never got to a level has no marker there.
    """
    plt = _pyplot()
    worlds = _ordered([r["world"] for r in records])
    explorers = _ordered([r["explorer"] for r in records])
    styles = explorer_styles(records)
    cols = min(3, len(worlds))
    rows = math.ceil(len(worlds) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 3.4 * rows), squeeze=False)
    markers = "osD^v<>p"
    spread = 0.6 / max(len(explorers), 1)
    for ax, world in zip(axes.flat, worlds, strict=False):
        for i, explorer in enumerate(explorers):
            mine = [r for r in records if r["world"] == world and r["explorer"] == explorer]
            if not mine:
                continue
            for j, level in enumerate(COVERAGE_LEVELS):
                reached = [r[f"t{level}_s"] / 60.0 for r in mine if r.get(f"t{level}_s")]
                y = j + (i - (len(explorers) - 1) / 2) * spread
                if not reached:
                    continue
                mean = float(np.mean(reached))
                ax.errorbar(
                    [mean],
                    [y],
                    xerr=[[mean - min(reached)], [max(reached) - mean]],
                    fmt=markers[i % len(markers)],
                    color=styles[explorer]["color"],
                    ms=5,
                    capsize=2,
                    label=explorer if j == 0 or ax.get_legend_handles_labels()[1] == [] else None,
                )
                if len(reached) < len(mine):
                    ax.annotate(
                        f"{len(reached)}/{len(mine)}",
                        (max(reached), y),
                        xytext=(4, -3),
                        textcoords="offset points",
                        fontsize=6,
                        color=styles[explorer]["color"],
                    )
        budget = max(r["max_sim_time_s"] for r in records if r["world"] == world) / 60.0
        ax.set_xscale("log")
        ax.set_xlim(right=budget * 1.3)
        ax.axvline(budget, color="0.5", lw=0.8, ls=":")
        ax.set_yticks(range(len(COVERAGE_LEVELS)), [f"{lv} %" for lv in COVERAGE_LEVELS])
        ax.set_ylim(-0.6, len(COVERAGE_LEVELS) - 0.4)
        ax.set_xlabel("simulated time to reach (min, log scale; dotted: limit)")
        ax.set_title(world)
        ax.grid(alpha=0.3, which="both", axis="x")
    for ax in list(axes.flat)[len(worlds) :]:
        ax.axis("off")
    handles: dict[str, Any] = {}
    for ax in axes.flat:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, handle)
    fig.legend(
        list(handles.values()),
        list(handles),
        loc="lower center",
        ncol=min(6, max(len(handles), 1)),
        fontsize=9,
        frameon=False,
        title="marker: mean over the seeds that got there; bar: their min to max; k/n: how many",
        title_fontsize=8,
    )
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    fig.savefig(path, dpi=100, bbox_inches="tight", pad_inches=0.08)
    plt.close(fig)


def _extent(arrays: dict[str, np.ndarray]) -> tuple[float, float, float, float]:
    ox, oy = (float(v) for v in arrays["grid_origin"])
    res = float(arrays["grid_resolution"])
    rows, cols = arrays["belief"].shape
    return (ox, ox + cols * res, oy, oy + rows * res)


def _truth_image(arrays: dict[str, np.ndarray]) -> np.ndarray:
    """Grey image of the true map: black obstacles, white reachable, grey the rest."""
    image = np.full(arrays["true_occupied"].shape, 0.75)
    image[arrays["true_reachable"]] = 1.0
    image[arrays["true_occupied"]] = 0.0
    return image


def _belief_image(arrays: dict[str, np.ndarray]) -> np.ndarray:
    """Grey image of the belief: 1 - p(occ) where explored, mid-grey where unknown."""
    image = 1.0 - arrays["belief"].astype(np.float64) / 255.0
    image[~arrays["explored"].astype(bool)] = 0.75
    return image


def _accuracy_text(record: dict[str, Any]) -> str:
    """Coverage and map accuracy of a run, two short lines for a figure title."""

    def num(key: str, scale: float = 1.0, decimals: int = 2) -> str:
        value = record.get(key)
        return "—" if value is None else f"{scale * float(value):.{decimals}f}"

    text = (
        f"coverage {100 * record['coverage_final']:.0f} %, occ P/R "
        f"{num('map_occ_precision')}/{num('map_occ_recall')}\nwall p95 "
        f"{num('map_wall_p95_m', 100.0, 1)} cm"
    )
    if record.get("own_map_occ_f1") is not None:
        text += f", own map F1 {num('own_map_occ_f1')}"
    return text


def plot_maps(
    world: str, runs: Sequence[tuple[dict[str, Any], dict[str, np.ndarray]]], path: Path
) -> None:
    """The true map beside the final belief grid of each explorer (one run each)."""
    plt = _pyplot()
    fig, axes = plt.subplots(
        1, len(runs) + 1, figsize=(3.0 * (len(runs) + 1), 3.4), layout="constrained"
    )
    truth = runs[0][1]
    axes[0].imshow(
        _truth_image(truth), cmap="gray", vmin=0, vmax=1, origin="lower", extent=_extent(truth)
    )
    axes[0].set_title(f"{world}: true map", fontsize=9)
    for ax, (record, arrays) in zip(axes[1:], runs, strict=True):
        ax.imshow(
            _belief_image(arrays),
            cmap="gray",
            vmin=0,
            vmax=1,
            origin="lower",
            extent=_extent(arrays),
        )
        ax.set_title(
            f"{record['explorer']} (seed {record['seed']})\n{_accuracy_text(record)}", fontsize=8
        )
    for ax in axes:
        ax.set_xticks([])
        ax.set_yticks([])
    fig.savefig(path, dpi=100, bbox_inches="tight", pad_inches=0.08)
    plt.close(fig)


def plot_trajectories(
    world: str, runs: Sequence[tuple[dict[str, Any], dict[str, np.ndarray]]], path: Path
) -> None:
    """True (from the simulator) vs estimated (dead reckoning) path of each explorer."""
    plt = _pyplot()
    fig, axes = plt.subplots(
        1, len(runs), figsize=(3.4 * len(runs), 3.7), squeeze=False, layout="constrained"
    )
    for ax, (record, arrays) in zip(axes[0], runs, strict=True):
        ax.imshow(
            _truth_image(arrays),
            cmap="gray",
            vmin=0,
            vmax=1,
            origin="lower",
            extent=_extent(arrays),
            alpha=0.6,
        )
        true = arrays["true_trajectory"]
        est = arrays["estimated_trajectory"]
        ax.plot(true[:, 0], true[:, 1], lw=0.8, color=PALETTE[0], label="true")
        ax.plot(est[:, 0], est[:, 1], lw=0.8, color=PALETTE[5], ls="--", label="estimated")
        ax.plot(true[0, 0], true[0, 1], "ko", ms=3)
        ax.set_title(
            f"{record['explorer']} (seed {record['seed']})\npose error "
            f"{100 * record['pose_error_m']:.1f} cm after {record['path_length_m']:.1f} m",
            fontsize=8,
        )
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
    axes[0][0].legend(fontsize=7, loc="upper right")
    fig.suptitle(f"{world}: true vs estimated trajectory", fontsize=9)
    fig.savefig(path, dpi=100, bbox_inches="tight", pad_inches=0.08)
    plt.close(fig)


#: A figure to draw: a plotting function of this module, its arguments (the PNG path last).
FigureJob = tuple[Callable[..., None], tuple[Any, ...]]


def _draw(job: FigureJob) -> None:
    function, args = job
    function(*args)


def write_report(
    out: Path,
    records: Sequence[dict[str, Any]],
    arrays: Sequence[dict[str, np.ndarray] | None],
    *,
    plots: bool = True,
    title: str = "Benchmark",
    provenance: dict[str, Any] | None = None,
    draw: Callable[[Callable[[FigureJob], None], Sequence[FigureJob]], Any] | None = None,
    groups: Mapping[str, Sequence[str]] | None = None,
) -> list[Path]:
    """Write every output of a sweep into ``out`` and return the paths written.

    Args:
        out: The sweep's output folder.
        records: One record per finished run, in sweep order.
        arrays: The matching run arrays (None where a run's ``.npz`` is missing).
        plots: Also draw the PNGs.
        title: Heading of ``summary.md``.
        provenance: What produced the sweep (:func:`agents.bench.provenance.provenance`),
            written under the heading.
        draw: Draws the figures, given a function and its jobs, raising the first failure:
            e.g. the sweep's :meth:`agents.bench.sweep.Workers.run_all`, which draws them in
            its worker processes side by side (each figure is one matplotlib job). None:
            one after the other in this process.
        groups: Explorers to pool in ``summary.md``'s aggregate table (name -> labels).
    """
    write_results(out, records)
    _atomic_text(out / "summary.md", summary_markdown(records, title, provenance, groups))
    written = [out / "results.json", out / "results.csv", out / "summary.md"]
    if not plots or not records:
        return written
    jobs: list[FigureJob] = [
        (plot_coverage_grid, (records, out / "coverage.png")),
        (plot_time_to_coverage, (records, out / "time_to_coverage.png")),
    ]
    for world in _ordered([r["world"] for r in records]):
        name = slug(world)
        jobs.append((plot_coverage, (records, world, out / f"coverage_{name}.png")))
        # One run per explorer for the pictures: the lowest seed with arrays.
        chosen: dict[str, tuple[dict[str, Any], dict[str, np.ndarray]]] = {}
        for record, data in zip(records, arrays, strict=True):
            if record["world"] == world and data is not None:
                best = chosen.get(record["explorer"])
                if best is None or record["seed"] < best[0]["seed"]:
                    chosen[record["explorer"]] = (record, data)
        if chosen:
            picked = list(chosen.values())
            for kind, plot in (("maps", plot_maps), ("trajectories", plot_trajectories)):
                jobs.append((plot, (world, picked, out / f"{kind}_{name}.png")))
    if draw is None:
        for job in jobs:
            _draw(job)
    else:
        draw(_draw, jobs)
    return written + [job[1][-1] for job in jobs]

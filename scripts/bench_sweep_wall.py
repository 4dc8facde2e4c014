"""Wall time of the default benchmark sweep, this checkout beside another, in ABBA order.

Runs ``python -m agents.bench run --out DIR --rerun [ARGS]`` (the README's default sweep:
``occgrid-bench --out out/bench``) with this checkout and with ``--baseline DIR`` (e.g. a
``git worktree`` of an older commit), in the order baseline, this, this, baseline by default
(``--rounds 2``), so a change of load during the runs hits both sides alike. Prints each
run's wall-clock and CPU seconds (the driver's and its workers'), the machine's load average
before and after, the means per side and their ratios, and whether the two sides'
``results.json`` agree in everything but the wall-clock decision times.

Usage: python scripts/bench_sweep_wall.py --baseline DIR [--rounds 2] [--out out/sweep_wall]
       [-- extra occgrid-bench arguments]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

#: Record keys that hold wall-clock measurements (they differ between any two runs).
WALL_CLOCK_KEYS = ("decision_ms_mean",)


def _children_cpu_s() -> float:
    """CPU seconds (user + system) of every finished, waited-for descendant so far."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_sweep(checkout: Path, out: Path, extra: list[str]) -> tuple[float, float]:
    """Wall-clock and CPU seconds of one sweep of ``checkout`` into ``out``.

    The CPU seconds are the driver's and its workers' (the pool's processes are joined
    before the driver exits, so their usage reaches this process when it waits for the
    driver): on a machine whose speed swings with other load they move less than the wall
    time does, though contention inflates them too.
    """
    env = dict(os.environ, PYTHONPATH=str(checkout))
    command = [sys.executable, "-m", "agents.bench", "run", "--out", str(out), "--rerun"]
    cpu = _children_cpu_s()
    start = time.perf_counter()
    subprocess.run(command + extra, cwd=checkout, env=env, check=True, capture_output=True)
    return time.perf_counter() - start, _children_cpu_s() - cpu


def records(out: Path) -> list[dict[str, Any]]:
    """The sweep's records without their wall-clock keys, in a stable order."""
    data = json.loads((out / "results.json").read_text())
    runs = data["runs"] if isinstance(data, dict) else data
    cleaned = [{k: v for k, v in run.items() if k not in WALL_CLOCK_KEYS} for run in runs]
    return sorted(cleaned, key=lambda r: (str(r["explorer"]), str(r["world"]), int(r["seed"])))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", required=True, help="the other checkout")
    parser.add_argument("--rounds", type=int, default=2, help="ABBA rounds of each side")
    parser.add_argument("--out", default="out/sweep_wall")
    parser.add_argument("extra", nargs="*", help="more occgrid-bench arguments (after --)")
    args = parser.parse_args()
    here = Path(__file__).resolve().parent.parent
    sides = {"baseline": Path(args.baseline).resolve(), "this": here}
    order = [("baseline", "this"), ("this", "baseline")]
    times: dict[str, list[float]] = {"baseline": [], "this": []}
    cpus: dict[str, list[float]] = {"baseline": [], "this": []}
    out = Path(args.out).resolve()
    for k in range(args.rounds):
        for side in order[k % 2]:
            load = os.getloadavg()[0]
            seconds, cpu = run_sweep(sides[side], out / side, args.extra)
            times[side].append(seconds)
            cpus[side].append(cpu)
            print(
                f"{side:8s} {seconds:7.1f} s wall, {cpu:7.1f} CPU s  (load average "
                f"{load:.2f} before, {os.getloadavg()[0]:.2f} after)",
                flush=True,
            )
    for name, values in (("wall", times), ("CPU", cpus)):
        mean = {side: sum(t) / len(t) for side, t in values.items()}
        print(
            f"mean {name}: baseline {mean['baseline']:.1f} s, this {mean['this']:.1f} s, ", end=""
        )
        print(f"ratio {mean['baseline'] / mean['this']:.2f}x")
    same = records(out / "baseline") == records(out / "this")
    print("results.json equal apart from decision_ms_mean:", same)


if __name__ == "__main__":
    main()

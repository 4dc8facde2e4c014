"""The benchmark: explorers x worlds x seeds, with tables and figures (``occgrid-bench``).

* :mod:`agents.bench.cli`: the ``occgrid-bench`` command (subcommands ``run`` and ``paper``);
* :mod:`agents.bench.sweep`: the sweep driver (resuming, local workers or Ray);
* :mod:`agents.bench.runs`: explorer and world specs, one seeded run;
* :mod:`agents.bench.report`: ``results.json``/``.csv``, ``summary.md`` and the figures;
* :mod:`agents.bench.compare`: ``--compare BASELINE``, the regression check;
* :mod:`agents.bench.provenance`: commit, packages, date and command of a sweep;
* :mod:`agents.bench.paper`: the paper's setting and its results table;
* :mod:`agents.bench.pictures`: an explorer's map, cost and plan drawn for one step.
"""

from agents.bench.cli import main
from agents.bench.sweep import SweepResult, default_explorers, load_records, run_sweep

__all__ = ["SweepResult", "default_explorers", "load_records", "main", "run_sweep"]

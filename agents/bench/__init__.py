"""The benchmark: explorers x worlds x seeds, with tables and figures (``occgrid-bench``).

* :mod:`agents.bench.cli`: the sweep driver and the ``occgrid-bench`` command;
* :mod:`agents.bench.runs`: explorer and world specs, one seeded run;
* :mod:`agents.bench.report`: ``results.json``/``.csv``, ``summary.md`` and the figures;
* :mod:`agents.bench.paper`: the paper's results table (``python -m agents.bench.paper``);
* :mod:`agents.bench.pictures`: an explorer's map, cost and plan drawn for one step.
"""

from agents.bench.cli import SweepResult, default_explorers, load_records, main, run_sweep

__all__ = ["SweepResult", "default_explorers", "load_records", "main", "run_sweep"]

"""Start a benchmark script's ``--worker`` in another checkout, for ``--baseline`` runs.

The benchmark scripts measure two checkouts side by side in one run: this process times the
code it imports, and a worker process (the same script, started with ``--worker``) times the
other checkout's code in the same turns, taking commands on stdin and answering on stdout.
"""

from __future__ import annotations

import os
import subprocess
import sys


def start_worker(script: str, baseline: str, worker_args: list[str]) -> subprocess.Popen[str]:
    """Run ``script --worker *worker_args`` on the code of the checkout ``baseline``.

    The worker imports ``baseline``'s packages (its folder first on ``PYTHONPATH``) and runs
    in it, so relative paths (configs, maps) are that checkout's; its stdin and stdout are
    text pipes.
    """
    env = dict(os.environ, PYTHONPATH=os.path.abspath(baseline))
    child = subprocess.Popen(
        [sys.executable, os.path.abspath(script), "--worker", *worker_args],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env=env,
        cwd=baseline,
    )
    assert child.stdin is not None and child.stdout is not None
    return child

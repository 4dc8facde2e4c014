"""Where a benchmark's numbers came from: code version, packages, date and command line."""

from __future__ import annotations

import datetime
import importlib.metadata
import platform
import shlex
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["PACKAGES", "command_line", "provenance"]

#: Distributions whose versions change the numbers (or could); absent ones are left out.
PACKAGES: tuple[str, ...] = (
    "occgrid",
    "numpy",
    "scipy",
    "numba",
    "pymunk",
    "gymnasium",
    "torch",
    "stable-baselines3",
    "ray",
)


def _git(*args: str) -> str | None:
    """``git args`` run in this source tree, or None when it is not a git checkout."""
    try:
        done = subprocess.run(
            ["git", *args],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def command_line(argv: Sequence[str] | None = None, prog: str = "occgrid-bench") -> str:
    """The command as a shell would take it: ``prog`` plus ``argv`` (default ``sys.argv[1:]``)."""
    args = list(sys.argv[1:] if argv is None else argv)
    return " ".join([prog, *(shlex.quote(a) for a in args)])


def provenance(command: str) -> dict[str, Any]:
    """A JSON-ready record of what produced a result.

    Args:
        command: The command line that reproduces the result.

    Returns:
        ``git_commit`` (None outside a git checkout), ``git_dirty`` (uncommitted changes to
        tracked files; None outside a checkout), ``packages`` (name -> version of those of
        :data:`PACKAGES` that are installed), ``python``, ``platform``, ``date_utc`` (ISO 8601)
        and ``command``.
    """
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no") if commit else None
    packages: dict[str, str] = {}
    for name in PACKAGES:
        try:
            packages[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            continue
    return {
        "git_commit": commit,
        "git_dirty": None if status is None else bool(status),
        "packages": packages,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "date_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "command": command,
    }

"""Worker processes that each step a :class:`~agents.training.rollouts.BatchedRollouts`.

``vec_env: subproc_vector`` (:class:`agents.training.vector.SubprocOccGridVecEnv`) runs W of
them. Each is a fresh interpreter (``python -m agents.training.worker FD``) started with
:mod:`subprocess`, not :mod:`multiprocessing`: a ``spawn`` or ``forkserver`` child imports
the parent's ``__main__`` (``occgrid-train``'s imports torch), and ``fork`` copies a process
whose torch threads are running. So a worker imports numpy, pymunk and the env, never torch
or stable-baselines3, and runs one thread for BLAS, OpenMP and numba (each worker is one
core's load already). Parent and worker talk over a socket pair with
:class:`multiprocessing.connection.Connection` (pickled messages, as SB3's SubprocVecEnv
pipes), so the worker needs POSIX (``pass_fds``).

Protocol: the parent sends ``(command, data)`` and the worker answers ``("ok", result)`` or
``("error", (pickled exception or None, its type and message, traceback))``; the parent
raises the worker's exception, its traceback attached as the cause
(:class:`WorkerTraceback`). A worker that dies (killed, crashed) raises
:class:`WorkerExited` in the parent. The worker ignores SIGINT (the parent, interrupted,
closes it) and exits when the parent's end of the socket closes.
"""

from __future__ import annotations

import os
import pickle
import signal
import socket
import subprocess
import sys
import traceback
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

__all__ = ["WorkerExited", "WorkerProcess", "WorkerTraceback", "main"]

#: Thread counts of the numeric libraries in a worker: one process per core already.
_THREAD_VARIABLES = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "NUMBA_NUM_THREADS",
)


class WorkerTraceback(Exception):
    """The traceback of an exception raised in a worker (the cause of the one re-raised)."""


class WorkerExited(RuntimeError):
    """A worker process ended without answering (killed, crashed, or failed to start)."""


def _package_roots() -> list[str]:
    """The folders the parent imports ``agents`` and ``occgrid_env`` from (the worker's path)."""
    import agents
    import occgrid_env

    roots: list[str] = []
    for module in (agents, occgrid_env):
        root = str(Path(module.__file__ or "").resolve().parent.parent)
        if root not in roots:
            roots.append(root)
    return roots


class WorkerProcess:
    """One worker process and its end of the socket (the parent's side of the protocol).

    Args:
        name: How errors name this worker (e.g. ``"worker 1 (sub-envs 3..4)"``).
        init: Keyword arguments of the worker's :class:`BatchedRollouts`.
    """

    def __init__(self, name: str, init: dict[str, Any]) -> None:
        self.name = name
        ours, theirs = socket.socketpair()
        env = dict(os.environ)
        env.update(dict.fromkeys(_THREAD_VARIABLES, "1"))
        path = [*_package_roots(), *filter(None, env.get("PYTHONPATH", "").split(os.pathsep))]
        env["PYTHONPATH"] = os.pathsep.join(dict.fromkeys(path))
        fd = theirs.fileno()
        try:
            self.process = subprocess.Popen(
                [sys.executable, "-m", "agents.training.worker", str(fd)],
                pass_fds=(fd,),
                env=env,
                stdin=subprocess.DEVNULL,
            )
        finally:
            theirs.close()
        self.conn = Connection(ours.detach())
        self._pending = False
        self.send("init", init)

    def send(self, command: str, data: Any = None) -> None:
        """Send a command (its answer is read by :meth:`receive`)."""
        try:
            self.conn.send((command, data))
        except OSError as exc:  # BrokenPipe, ConnectionReset: the worker is gone
            raise self._exited() from exc
        self._pending = True

    def receive(self) -> Any:
        """The answer to the last command; the worker's exception re-raised here."""
        try:
            status, payload = self.conn.recv()
        except (EOFError, OSError) as exc:
            self._pending = False
            raise self._exited() from exc
        self._pending = False
        if status == "ok":
            return payload
        pickled, described, trace = payload
        error: BaseException
        try:
            error = pickle.loads(pickled) if pickled is not None else RuntimeError(described)
        except Exception:  # an exception that does not unpickle: its type and message
            error = RuntimeError(described)
        raise error from WorkerTraceback(f"in {self.name}:\n{trace}")

    def call(self, command: str, data: Any = None) -> Any:
        """Send a command and wait for its answer."""
        self.send(command, data)
        return self.receive()

    def _exited(self) -> WorkerExited:
        try:
            code = self.process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            code = None
        return WorkerExited(
            f"{self.name} (pid {self.process.pid}) exited with code {code} without answering; "
            "its own error, if any, is printed above on stderr"
        )

    def close(self, timeout: float = 10.0) -> None:
        """Ask the worker to close its env and exit; kill it if it does not within ``timeout``."""
        if self.process.poll() is None:
            try:
                if self._pending:  # an answer is still on its way: read it first
                    self.conn.recv()
                self.conn.send(("close", None))
                self.conn.recv()
            except (EOFError, OSError):
                pass
            except Exception:  # noqa: BLE001  (an error closing the env: still end the process)
                pass
        self.conn.close()
        try:
            self.process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()


def _indexed(envs: list[Any], indices: list[int]) -> list[Any]:
    return [envs[i] for i in indices]


def _handle(rollouts: Any, command: str, data: Any) -> Any:
    """Run one command on the worker's rollouts."""
    if command == "step":
        return rollouts.step(data)
    if command == "reset":
        seeds, options = data
        return rollouts.reset(seeds, options)
    if command == "get_attr":
        name, indices = data
        return [getattr(env, name) for env in _indexed(rollouts.venv.envs, indices)]
    if command == "set_attr":
        name, value, indices = data
        envs = _indexed(rollouts.venv.envs, indices)
        for env in envs:
            setattr(env, name, value)
        return [None] * len(envs)
    if command == "env_method":
        name, args, kwargs, indices = data
        return [
            getattr(env, name)(*args, **kwargs) for env in _indexed(rollouts.venv.envs, indices)
        ]
    if command == "render":
        return rollouts.render()
    raise ValueError(f"unknown worker command {command!r}")


def _error(exc: BaseException) -> tuple[bytes | None, str, str]:
    try:
        pickled: bytes | None = pickle.dumps(exc)
    except Exception:  # noqa: BLE001  (unpicklable: the parent gets its type and message)
        pickled = None
    return pickled, f"{type(exc).__name__}: {exc}", traceback.format_exc()


def main(argv: list[str] | None = None) -> int:
    """The worker: build the rollouts from the first message, then answer commands."""
    args = sys.argv[1:] if argv is None else argv
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and closes us
    conn = Connection(int(args[0]))
    rollouts: Any = None
    while True:
        try:
            command, data = conn.recv()
        except (EOFError, OSError):  # the parent is gone
            break
        try:
            if command == "init":
                from agents.training.rollouts import BatchedRollouts

                rollouts = BatchedRollouts(**data)
                result: Any = (rollouts.observation_space, rollouts.action_space)
            elif command == "close":
                break
            elif rollouts is None:
                raise RuntimeError(f"worker command {command!r} before a successful init")
            else:
                result = _handle(rollouts, command, data)
        except Exception as exc:  # noqa: BLE001  (every error goes to the parent)
            conn.send(("error", _error(exc)))
            continue
        try:
            conn.send(("ok", result))  # pickles first: an unpicklable result sends nothing
        except (EOFError, OSError):
            break
        except Exception as exc:  # noqa: BLE001
            conn.send(("error", _error(exc)))
    if rollouts is not None:
        rollouts.close()
    try:
        conn.send(("ok", None))  # the answer to close (nobody reads it if the parent is gone)
    except OSError:
        pass
    conn.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The loop's simulations: one drop per set of inputs, cached, counted, and run in parallel
where the loop knows a batch of them in advance.

:func:`simulate_trace` runs one drop in this process (or returns the cached one).
:func:`prefetch` runs a batch on worker processes and fills the cache, so that the calls that
follow find their drops there: the loop prefetches each model effect's design points, each
verification round's tests and each base model's tests. The workers are plain interpreters
(``python -m headform_lab.loop.simulation``, not a multiprocessing pool, whose start methods
re-run the caller's main script in every worker) that answer one drop at a time over a pipe,
start at the first batch and stay for the next. A drop that fails in a worker, or whose worker
died, is left out of the cache: the caller's own :func:`simulate_trace` runs it again and raises
its error where the loop handles it.
"""

from __future__ import annotations

import atexit
import os
import subprocess
import sys
from collections import OrderedDict
from collections.abc import Iterable
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait

import numpy as np

from headform.params import DropConditions, HeadformParams
from headform.solver import simulate_drop

SIM_CACHE_SIZE = 4096

Inputs = tuple[HeadformParams, DropConditions]


@dataclass(frozen=True)
class ModelTrace:
    """Raw solver accelerometer (body frame, g) on the solver's uniform time grid."""

    time_s: np.ndarray
    accel_g: np.ndarray
    peak_g: float
    wall_s: float


_SIMULATIONS = {"count": 0, "wall_s": 0.0}
_CACHE: OrderedDict[Inputs, ModelTrace] = OrderedDict()


def _run(params: HeadformParams, conditions: DropConditions) -> tuple:
    """One drop as plain data (time_s, accel_g, peak_g, wall_s)."""
    result = simulate_drop(params, conditions)
    return result.time_s.copy(), result.accel_body_g.copy(), result.peak_g, result.wall_s


def _store(key: Inputs, data: tuple) -> ModelTrace:
    trace = ModelTrace(*data)
    trace.time_s.setflags(write=False)
    trace.accel_g.setflags(write=False)
    _SIMULATIONS["count"] += 1
    _SIMULATIONS["wall_s"] += trace.wall_s
    _CACHE[key] = trace
    while len(_CACHE) > SIM_CACHE_SIZE:
        _CACHE.popitem(last=False)
    return trace


def simulate_trace(params: HeadformParams, conditions: DropConditions) -> ModelTrace:
    """One drop (cached by its frozen inputs); the arrays are read-only."""
    key = (params, conditions)
    trace = _CACHE.get(key)
    if trace is not None:
        _CACHE.move_to_end(key)
        return trace
    return _store(key, _run(params, conditions))


def available_workers() -> int:
    """The processor count this process may use (1 where workers are not supported)."""
    if os.name != "posix":
        return 1
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


class _Worker:
    """A worker interpreter and the two pipes to it."""

    def __init__(self) -> None:
        child_in, to_child = os.pipe()
        from_child, child_out = os.pipe()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "headform_lab.loop.simulation", str(child_in), str(child_out)],
            pass_fds=(child_in, child_out), stdin=subprocess.DEVNULL,
        )  # fmt: skip
        os.close(child_in)
        os.close(child_out)
        self.outbox = Connection(to_child, readable=False)
        self.inbox = Connection(from_child, writable=False)
        self.task: Inputs | None = None

    def send(self, key: Inputs) -> bool:
        self.task = key
        try:
            self.outbox.send(key)
        except OSError:
            return False
        return True

    def close(self) -> None:
        self.outbox.close()
        self.inbox.close()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


_WORKERS: list[_Worker] = []


@atexit.register
def _stop_workers() -> None:
    while _WORKERS:
        _WORKERS.pop().close()


def prefetch(inputs: Iterable[Inputs], workers: int) -> None:
    """Simulate the drops of ``inputs`` that are not cached on ``workers`` processes (nothing
    for one worker or one drop: the caller's :func:`simulate_trace` then runs it here)."""
    pending = list(dict.fromkeys(key for key in inputs if key not in _CACHE))[::-1]
    if workers <= 1 or len(pending) < 2 or os.name != "posix":
        return
    while len(_WORKERS) < workers:
        _WORKERS.append(_Worker())
    busy: dict[Connection, _Worker] = {}

    def dispatch(worker: _Worker) -> None:
        if not pending:
            return
        if worker.send(pending.pop()):
            busy[worker.inbox] = worker
        else:  # the worker died: its drop runs in the caller
            _WORKERS.remove(worker)
            worker.close()

    for worker in _WORKERS[:workers]:
        dispatch(worker)
    while busy:
        for conn in wait(list(busy)):
            worker = busy.pop(conn)
            try:
                ok, value = conn.recv()
            except (EOFError, OSError):
                _WORKERS.remove(worker)
                worker.close()
                continue
            if ok:
                _store(worker.task, value)
            dispatch(worker)


def serve(read_fd: int, write_fd: int) -> None:
    """A worker's loop: a drop for each ``(params, conditions)`` received, until the pipe
    closes; the answer is ``(True, data)`` or ``(False, the error's message)``."""
    inbox = Connection(read_fd, writable=False)
    outbox = Connection(write_fd, readable=False)
    while True:
        try:
            key = inbox.recv()
        except EOFError:
            return
        try:
            answer = (True, _run(*key))
        except Exception as exc:  # noqa: BLE001 - reported to the caller, which re-raises it
            answer = (False, f"{type(exc).__name__}: {exc}")
        outbox.send(answer)


def simulation_count() -> int:
    """Simulations run so far in this process and its workers (cache misses)."""
    return int(_SIMULATIONS["count"])


if __name__ == "__main__":
    serve(int(sys.argv[1]), int(sys.argv[2]))

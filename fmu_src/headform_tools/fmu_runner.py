"""One worker's HeadformImpactor.fmu: extracted and instantiated once, reset between drops.

This is fmpy's efficient-loop pattern (extract once, instantiate once, ``fmi2Reset`` between
runs), used by the batch engine's local worker processes and Dask workers alike. A run sets the
FMU's parameters, steps it on the solver's own time grid (one communication step of the FMU's
``solver_time_step_s`` per solver sample) and returns the raw record: time, the three
accelerometer channels, the contact force.

The FMU's own ``peak_g``/``hic15``/``hic36`` outputs are CFC 1000 values, final only 1 ms
after the contact (``metrics_final``, see its modelDescription.xml); the batch engine records
the raw channels and scores them itself after the run (:func:`headform.metrics.impact_metrics`),
so that every run of a batch is scored the same way whatever its stop time. Recording every
solver sample makes that identical to :func:`headform.solver.simulate_drop`.

The run ends like ``simulate_drop``: ``stop_after_separation_s`` after the skin has left the
plate (checked every ``SEPARATION_CHECK_S`` of samples) or at ``duration_s``.

Only numpy and fmpy are imported here, not the ``headform`` package: the worker side stays
light and the solver a worker runs is the FMU's own copy. (The FMU bundles it under
digest-named packages, so an imported ``headform`` would not collide with it anyway.)
"""

from __future__ import annotations

import atexit
import hashlib
import math
import os
import pickle
import shutil
import struct
import sys
import tempfile
import threading
import time
from collections.abc import Mapping
from ctypes import byref
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import numpy as np
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.logging import addLoggerProxy

SEPARATION_CHECK_S = 2e-4
"""Interval at which the end of contact is checked (headform.solver.simulate_drop's chunk)."""

_RECORDED = ("solver_time_s", "ax_g", "ay_g", "az_g", "contact_force_n", "core_vz_m_per_s")


class FmuRunError(RuntimeError):
    """A run failed inside the FMU; the message carries the FMU's own error log."""


@dataclass
class RawRecord:
    """The samples of one run on the solver's grid and its wall time (reset to last step)."""

    time_s: np.ndarray
    accel_g: np.ndarray
    """(n, 3) accelerometer specific force, body frame, unfiltered."""
    contact_force_n: np.ndarray
    wall_s: float


class FmuRunner:
    """An extracted, instantiated HeadformImpactor.fmu that runs drops one after the other."""

    def __init__(self, fmu_path: str | Path, instance_name: str = "batch") -> None:
        fmu_path = Path(fmu_path)
        if not fmu_path.is_file():
            raise FileNotFoundError(f"FMU not found: {fmu_path}")
        self._unzip = tempfile.mkdtemp(prefix="headform_batch_fmu_")
        extract(str(fmu_path), unzipdir=self._unzip)
        md = read_model_description(self._unzip)
        self.variables = {v.name: v for v in md.modelVariables}
        missing = [n for n in (*_RECORDED, "solver_time_step_s") if n not in self.variables]
        if missing:
            raise FmuRunError(f"{fmu_path}: the FMU has no variable(s) {missing}")
        self._recorded_vrs = [self.variables[n].valueReference for n in _RECORDED]
        self._dt_vr = self.variables["solver_time_step_s"].valueReference
        self._log: list[str] = []
        self._callbacks = _logging_callbacks(self._log)
        self._slave = FMU2Slave(
            guid=md.guid,
            unzipDirectory=self._unzip,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=instance_name,
        )
        self._slave.instantiate(loggingOn=True, callbacks=self._callbacks)
        self._fresh = True
        self._closed = False

    def check_parameters(self, parameters: Mapping[str, float | int]) -> None:
        """Raise ValueError naming any parameter that is not a parameter of the FMU."""
        for name in parameters:
            var = self.variables.get(name)
            if var is None or var.causality != "parameter":
                known = sorted(n for n, v in self.variables.items() if v.causality == "parameter")
                raise ValueError(f"{name!r} is not a parameter of the FMU; known: {known}")

    def run(
        self,
        parameters: Mapping[str, float | int],
        duration_s: float = 0.012,
        stop_after_separation_s: float | None = 0.5e-3,
    ) -> RawRecord:
        """One drop with the given FMU parameters (the others keep their start values)."""
        self.check_parameters(parameters)
        s = self._slave
        t0 = time.perf_counter()
        self._log.clear()
        try:
            if not self._fresh:
                s.reset()
            self._fresh = False
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
            for name, value in parameters.items():
                var = self.variables[name]
                if var.type == "Integer":
                    s.setInteger([var.valueReference], [int(value)])
                else:
                    s.setReal([var.valueReference], [float(value)])
            s.exitInitializationMode()
            rows = self._step_drop(duration_s, stop_after_separation_s)
        except FMICallException as exc:
            raise FmuRunError(self._error_text(exc)) from None
        wall = time.perf_counter() - t0
        return RawRecord(
            time_s=rows[:, 0].copy(),
            accel_g=rows[:, 1:4].copy(),
            contact_force_n=rows[:, 4].copy(),
            wall_s=wall,
        )

    def _error_text(self, exc: Exception) -> str:
        log = "; ".join(self._log[-5:]) or "no log message"
        return f"{exc} FMU log: {log}"

    def _step_drop(self, duration_s: float, stop_after_separation_s: float | None) -> np.ndarray:
        s = self._slave
        vrs = self._recorded_vrs
        dt = s.getReal([self._dt_vr])[0]
        if not (math.isfinite(dt) and dt > 0.0):
            log = "; ".join(self._log[-5:]) or "no log message"
            raise FmuRunError(f"the FMU reports solver_time_step_s = {dt!r}. FMU log: {log}")
        n_total = int(math.ceil(duration_s / dt))
        chunk = max(1, int(round(SEPARATION_CHECK_S / dt)))
        rows = np.empty((n_total, len(vrs)))
        rows[0] = s.getReal(vrs)
        n = 1
        touched = False
        separated_at = None
        while n < n_total:
            s.doStep(currentCommunicationPoint=(n - 1) * dt, communicationStepSize=dt)
            rows[n] = s.getReal(vrs)
            n += 1
            if n % chunk and n < n_total:
                continue
            if rows[n - chunk : n, 4].max() > 0.0:
                touched = True
            if touched and separated_at is None and rows[n - 1, 4] == 0.0 and rows[n - 1, 5] > 0:
                separated_at = rows[n - 1, 0]
            if (
                stop_after_separation_s is not None
                and separated_at is not None
                and rows[n - 1, 0] - separated_at >= stop_after_separation_s
            ):
                break
        out = rows[:n]
        expected = dt * np.arange(n)
        if not np.allclose(out[:, 0], expected, rtol=1e-9, atol=1e-3 * dt):
            raise FmuRunError("the FMU's solver_time_s did not advance by one sample per step")
        return out

    def close(self) -> None:
        """Terminate and free the instance, remove the extracted FMU."""
        if self._closed:
            return
        self._closed = True
        try:
            if not self._fresh:
                s = self._slave
                try:
                    s.terminate()
                except Exception:  # noqa: BLE001 - a failed run leaves the FMU in error mode
                    s.reset()
            self._slave.freeInstance()
        finally:
            shutil.rmtree(self._unzip, ignore_errors=True)


def _logging_callbacks(sink: list[str]) -> object:
    """fmi2 callbacks whose logger appends ``"category: message"`` to ``sink``."""

    def logger(component: object, instance: bytes, status: int, category: bytes, message: bytes):
        sink.append(f"{(category or b'').decode()}: {message.decode(errors='replace')}")

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(callbacks))
    return callbacks


# ---------------------------------------------------------------------- local worker process
FRAME_HEADER = struct.Struct("<Q")


def write_frame(stream: BinaryIO, obj: object) -> None:
    """One length-prefixed pickle frame, flushed."""
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(FRAME_HEADER.pack(len(data)) + data)
    stream.flush()


def read_frame(stream: BinaryIO) -> object | None:
    """The next frame of :func:`write_frame`, or None at the end of the stream."""
    header = stream.read(FRAME_HEADER.size)
    if len(header) < FRAME_HEADER.size:
        return None
    (size,) = FRAME_HEADER.unpack(header)
    data = stream.read(size)
    if len(data) < size:
        return None
    return pickle.loads(data)


def serve(fmu_path: str) -> None:
    """Worker loop of ``python -m headform_tools.fmu_runner FMU``: opens the FMU once, then
    answers each frame ``(task_id, parameters, duration_s, stop_after_separation_s)`` on stdin
    with a frame ``(task_id, RawRecord or FmuRunError)`` until stdin closes. The frames use the
    original stdout; fd 1 is pointed at stderr so that nothing printed can corrupt them."""
    out = os.fdopen(os.dup(sys.stdout.fileno()), "wb")
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    runner: FmuRunner | None = None
    failure = ""
    try:
        runner = FmuRunner(fmu_path, instance_name=f"worker-{os.getpid()}")
    except Exception as exc:  # noqa: BLE001 - reported with every task
        failure = f"the worker could not open the FMU: {type(exc).__name__}: {exc}"
    try:
        while (task := read_frame(sys.stdin.buffer)) is not None:
            task_id, parameters, duration_s, stop_s = task
            try:
                if runner is None:
                    raise FmuRunError(failure)
                result: RawRecord | FmuRunError = runner.run(parameters, duration_s, stop_s)
            except Exception as exc:  # noqa: BLE001 - every failure goes back to the parent
                result = exc if isinstance(exc, FmuRunError) else FmuRunError(
                    f"{type(exc).__name__}: {exc}")  # fmt: skip
            write_frame(out, (task_id, result))
    finally:
        if runner is not None:
            runner.close()


_DASK_RUNNERS: dict[str, FmuRunner] = {}
_DASK_LOCK = threading.Lock()


def run_dask_task(
    fmu_bytes: bytes,
    digest: str,
    parameters: dict[str, float | int],
    duration_s: float,
    stop_after_separation_s: float | None,
) -> RawRecord:
    """Task of a Dask worker: the FMU arrives as bytes (scattered once to every worker) and is
    written and instantiated once per worker process; runs in one process are serialised."""
    with _DASK_LOCK:
        runner = _DASK_RUNNERS.get(digest)
        if runner is None:
            if hashlib.sha256(fmu_bytes).hexdigest() != digest:
                raise FmuRunError("the FMU bytes received do not match their digest")
            folder = Path(tempfile.mkdtemp(prefix="headform_dask_fmu_"))
            path = folder / "HeadformImpactor.fmu"
            path.write_bytes(fmu_bytes)
            runner = FmuRunner(path, instance_name=f"dask-{digest[:8]}")
            shutil.rmtree(folder, ignore_errors=True)
            _DASK_RUNNERS[digest] = runner
            atexit.register(runner.close)
        return runner.run(parameters, duration_s, stop_after_separation_s)


if __name__ == "__main__":
    from headform_tools import fmu_runner  # pickle the results under the module's real name

    fmu_runner.serve(sys.argv[1])

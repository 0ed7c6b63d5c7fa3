"""The loop's simulations: one drop per set of inputs, cached, and counted."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from headform.params import DropConditions, HeadformParams
from headform.solver import simulate_drop

SIM_CACHE_SIZE = 4096


@dataclass(frozen=True)
class ModelTrace:
    """Raw solver accelerometer (body frame, g) on the solver's uniform time grid."""

    time_s: np.ndarray
    accel_g: np.ndarray
    peak_g: float
    wall_s: float


_SIMULATIONS = {"count": 0, "wall_s": 0.0}


@lru_cache(maxsize=SIM_CACHE_SIZE)
def simulate_trace(params: HeadformParams, conditions: DropConditions) -> ModelTrace:
    """One drop (cached by its frozen inputs); the arrays are read-only."""
    result = simulate_drop(params, conditions)
    _SIMULATIONS["count"] += 1
    _SIMULATIONS["wall_s"] += result.wall_s
    t = result.time_s.copy()
    a = result.accel_body_g.copy()
    t.setflags(write=False)
    a.setflags(write=False)
    return ModelTrace(t, a, result.peak_g, result.wall_s)


def simulation_count() -> int:
    """Simulations run so far in this process (cache misses of :func:`simulate_trace`)."""
    return int(_SIMULATIONS["count"])

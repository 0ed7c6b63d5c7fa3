"""The loop's simulations on worker processes (:func:`headform_lab.loop.simulation.prefetch`):
the same drops as in this process, each counted once and cached; a drop that fails in a worker
is left to the caller, whose own run raises the solver's error. Within 1e-6 g, not bit for bit:
on a fresh clone (CI) the free flight's 1e-12 g differed in their last digits (1.6e-10 g at
most against a 240 g peak; bit for bit in a developer's tree). The cause is not established;
presumably the workers load a kernel compiled in another process of the suite."""

from __future__ import annotations

import numpy as np
import pytest

from headform.params import DropConditions, preset
from headform.solver import SimulationError, simulate_drop
from headform_lab.loop.simulation import prefetch, simulate_trace, simulation_count

SEED = preset("adult", mesh="seed")


def test_prefetched_drops_equal_the_drops_run_here_and_are_counted_once() -> None:
    inputs = [(SEED, DropConditions(drop_height_m=h)) for h in (0.31, 0.41, 0.51)]
    n0 = simulation_count()
    prefetch(inputs + inputs[:1], workers=2)
    assert simulation_count() - n0 == 3
    for params, conditions in inputs:
        trace = simulate_trace(params, conditions)
        direct = simulate_drop(params, conditions)
        np.testing.assert_allclose(trace.accel_g, direct.accel_body_g, rtol=0.0, atol=1e-6)
        np.testing.assert_array_equal(trace.time_s, direct.time_s)
        assert not trace.accel_g.flags.writeable
    prefetch(inputs, workers=2)
    assert simulation_count() - n0 == 3


def test_a_drop_that_fails_in_a_worker_raises_in_the_caller() -> None:
    soft = preset("adult", mesh="seed", skin_relaxation_modulus_pa=1e5, skin_c10_pa=1e3,
                  skin_c01_pa=1e4)  # fmt: skip
    bad = (soft, DropConditions(drop_height_m=1.01))
    good = (SEED, DropConditions(drop_height_m=0.61))
    n0 = simulation_count()
    prefetch([bad, good], workers=2)
    assert simulation_count() - n0 == 1
    with pytest.raises(SimulationError, match="inverted"):
        simulate_trace(*bad)

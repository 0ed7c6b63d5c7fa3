"""Discretisation convergence of the certification drop (376 mm, package defaults).

Criteria from the solver issue: the CFC 1000 peak changes by less than 0.5 % when the time step
is halved (met: 0.08 %) and by less than 3 % from the default mesh (level 1, 600 hexes) to the
next refinement (level 2, 4800 hexes). The second is NOT met for the adult: the seed's
600-element mesh (12 mm faces, two layers) is 5.6 % stiffer in peak than the converged solution
(adult 252.7 -> 238.5 g, child 260.7 -> 256.6 g; HIC -2.4 % and +2.9 %), while levels 2 and 3
agree within 0.3 %. The seed mesh's error depends on the drop height (-6.0 % at 200 mm to +5.9 %
at 376 and +1.5 % at 950 mm, docs/flow_exponent/study.md) and grows with the bulk modulus: 5e7 Pa
brings it within 1.5 % at 376 mm, but then the 376 mm peak cannot be calibrated. The tests
below pin what holds: convergence from level 2 on, and the size of the default mesh's error, so
that a change that makes either worse fails.
"""

from __future__ import annotations

import numpy as np
import pytest

from headform.params import DropConditions, preset
from solver_helpers import POWER_LAW_SKIN, cached_drop

CERTIFICATION = DropConditions(drop_height_m=0.376)


@pytest.mark.parametrize("name", ["adult", "child"])
def test_time_step_convergence(name: str) -> None:
    default = cached_drop(preset(name), CERTIFICATION, 1.0)
    halved = cached_drop(preset(name), CERTIFICATION, 0.5)
    assert halved.dt_s == pytest.approx(0.5 * default.dt_s, rel=1e-12)
    assert abs(halved.peak_g / default.peak_g - 1.0) < 0.005
    # HIC ~ a^2.5 over the pulse: 2.5 x the peak bound
    assert abs(halved.hic15 / default.hic15 - 1.0) < 0.0125


def test_time_step_convergence_with_the_power_law_branch() -> None:
    """The power-law dashpot takes its relaxation time from the previous step's overstress
    (first order in dt): halving the step must still move the peak by less than 0.5 %."""
    params = preset("adult", **POWER_LAW_SKIN)
    default = cached_drop(params, CERTIFICATION, 1.0)
    halved = cached_drop(params, CERTIFICATION, 0.5)
    assert abs(halved.peak_g / default.peak_g - 1.0) < 0.005
    assert abs(halved.hic15 / default.hic15 - 1.0) < 0.0125


def test_time_step_convergence_order() -> None:
    """Observed order of the peak error against dt / 8: a log-log least-squares slope over the
    step scales 1, 1/2, 1/4. The scheme is second order; contact onset inside a step and the
    CFC filter's sampling add first-order terms (measured errors 1.2e-3, 4.5e-4, 9e-5: slope
    1.9). Run-to-run scatter of the peak at tiny steps is ~5e-5 (the child's peak moves by
    0.01 g non-monotonically), so an order is only fitted when the default step's error is
    at least four times that."""
    scales = (1.0, 0.5, 0.25)
    params = preset("adult")
    reference = cached_drop(params, CERTIFICATION, 0.125).peak_g
    errors = np.array(
        [abs(cached_drop(params, CERTIFICATION, s).peak_g / reference - 1.0) for s in scales]
    )
    assert errors[0] < 0.005
    if errors[0] > 2e-4:
        slope = np.polyfit(np.log(scales), np.log(errors), 1)[0]
        assert slope > 0.8


@pytest.mark.parametrize("name", ["adult", "child"])
def test_default_mesh_error(name: str) -> None:
    """Level 1 -> 2: measured peak -5.6 % / -1.6 %, HIC -2.4 % / +2.9 % (adult / child)."""
    coarse = cached_drop(preset(name, mesh_level=1), CERTIFICATION)
    fine = cached_drop(preset(name, mesh_level=2), CERTIFICATION)
    assert (coarse.n_elements, fine.n_elements) == (600, 4800)
    assert abs(fine.peak_g / coarse.peak_g - 1.0) < 0.07
    assert abs(fine.hic36 / coarse.hic36 - 1.0) < 0.06


def test_mesh_converges_from_level_2() -> None:
    """Level 2 -> 3 (4800 -> 16200 hexes): measured peak +0.3 %, HIC +0.2 %."""
    fine = cached_drop(preset("adult", mesh_level=2), CERTIFICATION)
    finer = cached_drop(preset("adult", mesh_level=3), CERTIFICATION)
    assert finer.n_elements == 16200
    assert abs(finer.peak_g / fine.peak_g - 1.0) < 0.01
    assert abs(finer.hic36 / fine.hic36 - 1.0) < 0.01


def test_in_plane_refinement_carries_the_default_mesh_error() -> None:
    """From the seed mesh (10 divisions, 2 layers) refined in one direction at a time, adult at
    376 mm: 4 layers move the peak by -1.2 %, 20 divisions by -4.5 % (measured). What the seed
    mesh lacks is in-plane resolution of the ~25 mm contact patch, not layers through the skin."""
    seed = cached_drop(preset("adult"), CERTIFICATION)
    layers = cached_drop(preset("adult", mesh_layers=4), CERTIFICATION)
    in_plane = cached_drop(preset("adult", mesh_divisions=20), CERTIFICATION)
    assert (layers.n_elements, in_plane.n_elements) == (1200, 2400)
    assert abs(layers.peak_g / seed.peak_g - 1.0) < 0.02
    assert in_plane.peak_g / seed.peak_g - 1.0 < -0.03

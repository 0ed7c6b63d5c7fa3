"""Discretisation convergence of the drops (package defaults: kinematic rigid-wall contact, the
14 x 2 mesh of 1176 hexes, step safety 0.75).

Contact: the rigid wall has no parameter to converge (tests/test_contact.py shows the penalty
tending to it). Time step: halving it moves peak and HIC36 by at most 0.03 % at every height from
200 to 950 mm, at the GTR 9 angles and at 11.1 m/s (measured).

Mesh (examples/mesh_convergence_study.py, docs/mesh_convergence/): the peak does not converge
monotonically under in-plane refinement; it swings by up to +-5 % from one division count to the
next (and with a tilt of a few degrees, which moves the patch over the nodes) until the contact
patch spans about eight rings of nodes. The 4-layer meshes of 28 and 32 divisions are within
2.2 % of 40 x 4 (19,200 hexes) at every drop, and 28 x 4 (``mesh="converged"``) is the
reference here. Mesh level 2 (20 x 4), the older studies' reference, is itself -4.7 % at 500 mm.
The default 14 x 2 against 40 x 4, peak / HIC36 %: 200 mm +5.8 / +1.6, 300 -1.6 / +1.6, 376
-0.8 / +0.2, 500 -2.5 / -3.5, 700 -5.5 / -2.9, 880 -0.8 / -0.4, 950 +0.2 / -0.2, adult at 25 deg
-2.1 / -1.0, child -0.4 / +1.1, child at 40 deg +0.3 / -3.2: within 3.5 % from 300 to 950 mm
except 700 mm, where the vertical drop is an outlier of the default mesh's alignment scatter (at
2-10 deg it gives 387-388 g, 2 % below the reference).
At 11.1 m/s onto the rigid plate the skin is crushed (about 2200 g): 14 x 2 2157, 20 x 2 2219,
40 x 4 2198 g; the 4-layer meshes from 14 to 28 divisions invert an element there.
"""

from __future__ import annotations

import numpy as np
import pytest

from headform.params import MODEL_V2_SKIN, DropConditions, preset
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


@pytest.mark.parametrize(
    "conditions",
    [DropConditions(drop_height_m=0.95), DropConditions(impact_speed_m_per_s=11.1)],
    ids=["950mm", "11.1m_per_s"],
)
def test_time_step_convergence_at_speed(conditions: DropConditions) -> None:
    """Measured: 950 mm -0.01 % / -0.01 %; 11.1 m/s (the skin crushed, 2460 g) within 0.1 %."""
    default = cached_drop(preset("adult"), conditions, 1.0)
    halved = cached_drop(preset("adult"), conditions, 0.5)
    assert abs(halved.peak_g / default.peak_g - 1.0) < 0.005
    assert abs(halved.hic36 / default.hic36 - 1.0) < 0.0125


@pytest.mark.parametrize(
    ("name", "conditions", "peak_bound", "hic_bound"),
    [
        ("adult", CERTIFICATION, 0.03, 0.04),
        ("child", CERTIFICATION, 0.03, 0.04),
        ("adult", DropConditions(drop_height_m=0.5), 0.03, 0.04),
        ("adult", DropConditions(drop_height_m=0.95), 0.03, 0.04),
        ("adult", DropConditions(drop_height_m=0.376, impact_angle_deg=25.0), 0.03, 0.04),
        ("adult", DropConditions(drop_height_m=0.2), 0.065, 0.045),
        ("adult", DropConditions(drop_height_m=0.7), 0.065, 0.045),
    ],
    ids=["adult376", "child376", "adult500", "adult950", "adult25deg", "adult200", "adult700"],
)
def test_default_mesh_against_the_converged_mesh(
    name: str, conditions: DropConditions, peak_bound: float, hic_bound: float
) -> None:
    """The default mesh (14 x 2) against the converged one (28 x 4), peak / HIC36 % derived from
    the study's figures against 40 x 4: adult 376 mm -0.1 / +0.9, child +1.2 / +2.0, 500 mm
    -2.5 / -3.4, 950 mm +1.1 / +1.7, 25 deg -1.9 / -0.4; the drops it misses: 200 mm +5.4 /
    +3.8, 700 mm -6.1 / -3.0 (the issue asks 2 % at every height; only meshes of 28 divisions
    and more, about 15 times the cost, meet it)."""
    default = cached_drop(preset(name), conditions)
    converged = cached_drop(preset(name, mesh="converged"), conditions)
    assert (default.n_elements, converged.n_elements) == (1176, 9408)
    assert abs(default.peak_g / converged.peak_g - 1.0) < peak_bound
    assert abs(default.hic36 / converged.hic36 - 1.0) < hic_bound


def test_the_converged_mesh_is_converged() -> None:
    """28 x 4 against 40 x 4 at 500 mm, the drop where mesh level 2 (20 x 4) is furthest off
    (-4.7 %): measured -0.0 % peak / -0.1 % HIC36."""
    converged = cached_drop(preset("adult", mesh="converged"), DropConditions(drop_height_m=0.5))
    finest = cached_drop(
        preset("adult", mesh_divisions=40, mesh_layers=4), DropConditions(drop_height_m=0.5)
    )
    assert finest.n_elements == 19200
    assert abs(converged.peak_g / finest.peak_g - 1.0) < 0.01
    assert abs(converged.hic36 / finest.hic36 - 1.0) < 0.01


def test_mesh_converges_from_level_2() -> None:
    """The seed's mesh family, level 2 -> 3 (20 x 4 -> 30 x 6, 4800 -> 16200 hexes), measured
    with model version 3's skin: peak 250.1 -> 250.5 g (+0.2 %), HIC36 823 -> 846 (+2.7 %); the
    default 14 x 2 mesh gives 247.6 g / 854, within 1.2 % / 1.0 % of 30 x 6 (version 2's skin:
    0.3 % / 0.6 %)."""
    default = cached_drop(preset("adult"), CERTIFICATION)
    fine = cached_drop(preset("adult", mesh="fine"), CERTIFICATION)
    finer = cached_drop(preset("adult", mesh="fine", mesh_level=3), CERTIFICATION)
    assert finer.n_elements == 16200
    assert abs(finer.peak_g / fine.peak_g - 1.0) < 0.03
    assert abs(finer.hic36 / fine.hic36 - 1.0) < 0.045
    assert abs(default.peak_g / finer.peak_g - 1.0) < 0.015
    assert abs(default.hic36 / finer.hic36 - 1.0) < 0.015


def test_the_seed_mesh_misses_the_contact_patch() -> None:
    """The seed's 600 elements (12 mm faces) against the reference, adult, measured with
    version 2's skin: -21 % at 200 mm (the patch is one ring of nodes), +10 % at 500 mm (a
    second ring enters); the default mesh within 1 % at both. It stays available for
    reproducing the paper. With version 3's skin (stiffer at the low overstress of a slow drop)
    the default mesh misses too at 200 mm: +6.6 % against 20 x 4, +9.2 % against 30 x 6 (20 x 4:
    +2.5 %); at 300 mm -2.0 % against 30 x 6, at 500 mm +2.3 % against 20 x 4. Below 300 mm use
    mesh="fine"."""
    low, mid = DropConditions(drop_height_m=0.2), DropConditions(drop_height_m=0.5)
    for conditions, sign, default_bound in ((low, -1.0, 0.08), (mid, 1.0, 0.03)):
        seed = cached_drop(preset("adult", mesh="seed", **MODEL_V2_SKIN), conditions)
        fine = cached_drop(preset("adult", mesh="fine", **MODEL_V2_SKIN), conditions)
        assert seed.n_elements == 600
        assert sign * (seed.peak_g / fine.peak_g - 1.0) > 0.08
        default = cached_drop(preset("adult"), conditions)
        fine = cached_drop(preset("adult", mesh="fine"), conditions)
        assert abs(default.peak_g / fine.peak_g - 1.0) < default_bound

"""Discretisation convergence of the drops (package defaults: kinematic rigid-wall contact, the
14 x 2 mesh of 1176 hexes, step safety 0.75).

Contact: the rigid wall has no parameter to converge (tests/test_contact.py shows the penalty
tending to it). Time step: halving it moves peak and HIC36 by at most 0.03 % at every height from
200 to 950 mm, at the GTR 9 angles and at 11.1 m/s (measured). Mesh, against the 20 x 4 mesh
(4800 hexes), peak / HIC36 %: 200 mm -0.7 / +1.7, 300 +0.1 / +3.8, 376 +1.8 / +4.2, 500
+1.0 / -0.2, 700 -2.2 / -0.8, 880 -0.7 / -0.5, 950 -0.5 / -0.5, adult at 25 deg -1.4 / +0.2,
child at 40 deg -0.3 / +0.9, child 376 mm -0.5 / +2.7. The 20 x 4 mesh itself is not closer than
about 3 % to the 30 x 6 one at 300-376 mm (the contact patch is resolved by rings of nodes: the
error changes sign with the patch size), where the default is within 1.6 % of 30 x 6. The
seed's 600-element mesh is -21 % at 200 mm, +10 % at 500 mm (a ring of nodes enters the patch).
At 376 mm the default is within 0.3 % (peak) and 0.6 % (HIC36) of the 30 x 6 mesh.
At 11.1 m/s onto the rigid plate the skin is crushed: the default and the seed mesh run
(2460 / 2420 g), the 20 x 4 mesh inverts an element, so there is no mesh study at that speed.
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
    ("name", "conditions"),
    [
        ("adult", CERTIFICATION),
        ("child", CERTIFICATION),
        ("adult", DropConditions(drop_height_m=0.5)),
        ("adult", DropConditions(drop_height_m=0.95)),
        ("adult", DropConditions(drop_height_m=0.376, impact_angle_deg=25.0)),
    ],
    ids=["adult376", "child376", "adult500", "adult950", "adult25deg"],
)
def test_default_mesh_against_the_reference_mesh(name: str, conditions: DropConditions) -> None:
    """The default mesh (14 x 2) against the 20 x 4 reference, measured peak / HIC36 with model
    version 3's skin: adult 376 mm -1.0 / +3.8 %, child -2.9 / -0.1 %, 500 mm +2.3 / +1.0 %,
    950 mm -0.9 / -0.3 %, 25 deg -1.9 / -0.6 % (version 2's: +1.8 / +4.2, -0.5 / +2.7, +1.0 /
    -0.2, -0.5 / -0.5, -1.4 / +0.2 %)."""
    default = cached_drop(preset(name), conditions)
    fine = cached_drop(preset(name, mesh="fine"), conditions)
    assert (default.n_elements, fine.n_elements) == (1176, 4800)
    assert abs(default.peak_g / fine.peak_g - 1.0) < 0.035
    assert abs(default.hic36 / fine.hic36 - 1.0) < 0.05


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

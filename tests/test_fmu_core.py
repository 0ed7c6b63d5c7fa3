"""The FMU's behaviour behind the FMI calls (headform_fmu.core), in this process.

The built FMU is exercised through real hosts in the other test_fmu_* modules; here the same
logic runs directly, with the real solver or, to provoke solver failures, a fake one.
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest

from headform import integrator as itg
from headform.params import PRESETS, DropConditions, HeadformParams, preset
from headform.solver import Simulation, simulate_drop
from headform_fmu import state_codec
from headform_fmu.core import ERROR, STEP, ImpactorCore, fmu_variable_names
from headform_fmu.interface import (
    INPUT,
    OUTPUT,
    PARAMETER,
    PRESET_DEPENDENT,
    REAL,
    VALUE_REFERENCE,
    VARIABLES,
)

VR = VALUE_REFERENCE
OUTPUT_NAMES = [v.name for v in VARIABLES if v.causality == OUTPUT and v.type == REAL]


class Recorder:
    def __init__(self) -> None:
        self.messages: list[tuple[str, str]] = []

    def __call__(self, status: str, message: str) -> None:
        self.messages.append((status, message))

    def errors(self) -> list[str]:
        return [m for s, m in self.messages if s == "error"]


def make_core(
    reals: dict[str, float] | None = None, ints: dict[str, int] | None = None, factory=None
) -> tuple[ImpactorCore, Recorder]:
    log = Recorder()
    core = ImpactorCore(log, factory)
    core.setup_experiment(0.0, None)
    core.enter_initialization_mode()
    for name, value in (reals or {}).items():
        core.set_real([VR[name]], [value])
    for name, value in (ints or {}).items():
        core.set_integer([VR[name]], [value])
    core.exit_initialization_mode()
    return core, log


def outputs(core: ImpactorCore) -> list[float]:
    return core.get_real([VR[n] for n in OUTPUT_NAMES])


def run(core: ImpactorCore, step_s: float, stop_s: float, t0: float = 0.0) -> float:
    """Step with a constant communication step until ``stop_s``; return the end time."""
    n = int(round((stop_s - t0) / step_s))
    for k in range(n):
        assert core.do_step(t0 + k * step_s, step_s), core.error
    return t0 + n * step_s


# ---------------------------------------------------------------------- interface
def test_every_solver_parameter_is_an_fmu_variable_with_the_defaults_as_start() -> None:
    exposed = {v.name for v in VARIABLES if v.causality == PARAMETER}
    for cls, skip in ((HeadformParams, {"headform"}), (DropConditions, {"duration_s"})):
        for field in dataclasses.fields(cls):
            if field.name in skip:
                continue
            names = fmu_variable_names(field.name).split("/")
            assert set(names) <= exposed, f"{cls.__name__}.{field.name} has no FMU variable"
    core = ImpactorCore(Recorder())
    params, cond = core.drop_description()
    assert params == preset("adult")
    assert cond == DropConditions()
    assert [v.name for v in VARIABLES if v.causality == INPUT] == ["plate_z_m", "plate_vz_m_per_s"]
    assert all(v.unit for v in VARIABLES if v.type == "Real")


def test_presets_differ_only_in_the_preset_dependent_variables() -> None:
    adult, child = (HeadformParams(**PRESETS[k]) for k in ("adult", "child"))
    differing = {
        f.name for f in dataclasses.fields(HeadformParams)
        if getattr(adult, f.name) != getattr(child, f.name)
    } - {"headform"}  # fmt: skip
    assert differing
    for field in differing:
        assert set(fmu_variable_names(field).split("/")) <= set(PRESET_DEPENDENT), field


def test_every_parameter_and_input_declares_the_validation_envelope_around_its_start() -> None:
    from headform.params import RANGES
    from headform_fmu.interface import INPUT_RANGES, PARAM_FIELD_TO_VARIABLES

    field_of = {v: f for f, names in PARAM_FIELD_TO_VARIABLES.items() for v in names}
    for var in VARIABLES:
        if var.causality not in (PARAMETER, INPUT):
            assert (var.min, var.max) == (None, None), var.name
            continue
        assert var.min is not None and var.max is not None, var.name
        assert var.min <= var.start <= var.max, var.name
        if var.causality == INPUT:
            assert (var.min, var.max) == INPUT_RANGES[var.name]
        elif var.name != "headform":
            lo, hi = RANGES[field_of.get(var.name, var.name)]
            assert var.max == hi, var.name
            assert var.min == (0.0 if var.name in PRESET_DEPENDENT else lo), var.name


@pytest.mark.parametrize(
    "name", [v.name for v in VARIABLES if v.causality == PARAMETER and v.type == REAL]
)
def test_a_parameter_outside_its_declared_range_is_rejected_naming_it(name: str) -> None:
    var = VARIABLES[VR[name]]
    for value in (var.min - 1e-6 * max(1.0, abs(var.min)), var.max * (1 + 1e-6) + 1e-9):
        core, log = make_core({name: value})
        assert core.mode == ERROR
        (message,) = log.errors()
        named = re.search(r"parameter (\S+) = ", message).group(1).split("/")
        assert name in named, message
        assert "allowed" in message


def test_headform_preset_and_overrides() -> None:
    core = ImpactorCore(Recorder())
    core.set_integer([VR["headform"]], [2])
    params, _ = core.drop_description()
    assert params == preset("child")
    core.set_real([VR["mass_kg"], VR["inertia_yy_kg_m2"]], [4.0, 0.012])
    core.set_real([VR["impact_speed_m_per_s"]], [3.1])
    params, cond = core.drop_description()
    child = preset("child")
    assert params.mass_kg == 4.0
    assert params.inertia_kg_m2 == (child.inertia_kg_m2[0], 0.012, child.inertia_kg_m2[2])
    assert cond.speed_m_per_s == 3.1
    core.set_real([VR["impact_speed_m_per_s"], VR["drop_height_m"]], [0.0, 0.5])
    assert core.drop_description()[1].speed_m_per_s == pytest.approx(math.sqrt(2 * 9.81 * 0.5))


# ---------------------------------------------------------------------- errors
@pytest.mark.parametrize(
    ("reals", "ints", "named", "allowed"),
    [
        ({"mass_kg": -1.0}, {}, "mass_kg", "[1, 20]"),
        ({"cg_x_m": 0.05}, {}, "cg_x_m/cg_y_m/cg_z_m", "|offset| <="),
        ({"inertia_yy_kg_m2": 2.0}, {}, "inertia_yy_kg_m2", "[0.0001, 1]"),
        ({"impact_angle_deg": 120.0}, {}, "impact_angle_deg", "[-90, 90]"),
        ({"angular_velocity_z_rad_per_s": 900.0}, {}, "angular_velocity_z_rad_per_s", "500"),
        ({"friction_coefficient": -0.1}, {}, "friction_coefficient", "[0, 2]"),
        ({}, {"headform": 3}, "headform", "1 (adult) or 2 (child)"),
        ({}, {"mesh_level": 9}, "mesh_level", "1..4"),
    ],
)
def test_invalid_parameter_is_an_error_naming_the_variable_and_range(
    reals: dict, ints: dict, named: str, allowed: str
) -> None:
    core, log = make_core(reals, ints)
    assert core.mode == ERROR
    (message,) = log.errors()
    assert f"parameter {named} = " in message and allowed in message
    assert not core.do_step(0.0, 1e-4)
    assert all(math.isfinite(x) for x in outputs(core))


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_parameter_or_input_is_an_error(value: float) -> None:
    log = Recorder()
    core = ImpactorCore(log)
    core.set_real([VR["diameter_m"]], [value])
    assert core.mode == ERROR
    assert "parameter diameter_m" in log.errors()[0] and "finite" in log.errors()[0]

    core, log = make_core()
    core.set_real([VR["plate_z_m"]], [value])
    assert core.mode == ERROR
    assert "input plate_z_m" in log.errors()[0] and "[-1, 1]" in log.errors()[0]
    assert core.get_real([VR["plate_z_m"]]) == [0.0]
    assert not core.do_step(0.0, 1e-4)


def test_out_of_range_input_and_wrong_mode_calls_are_errors() -> None:
    core, log = make_core()
    core.set_real([VR["plate_vz_m_per_s"]], [80.0])
    assert "input plate_vz_m_per_s = 80.0 is invalid: allowed [-50, 50]" in log.errors()[0]

    log = Recorder()
    core = ImpactorCore(log)
    assert not core.do_step(0.0, 1e-4)
    assert "doStep called in mode 'instantiated'" in log.errors()[0]

    core, log = make_core()
    core.set_real([VR["mass_kg"]], [4.0])
    assert "parameter mass_kg (variability fixed) can only be set before" in log.errors()[0]

    for call, text in (
        (lambda c: c.setup_experiment(0.0, None), "setupExperiment called in mode 'step'"),
        (lambda c: c.exit_initialization_mode(), "exitInitializationMode called in mode 'step'"),
        (lambda c: c.enter_initialization_mode(), "enterInitializationMode called in mode"),
        (lambda c: c.set_real([VR["ax_g"]], [1.0]), "output ax_g cannot be set"),
        (
            lambda c: c.set_real([VR["solver_time_step_s"]], [1e-6]),
            "calculatedParameter solver_time_step_s cannot be set",
        ),
        (lambda c: c.set_real([999], [1.0]), "value reference 999 is not a Real"),
        (lambda c: c.get_real([VR["headform"]]), "value reference 0 is not a Real"),
        (lambda c: c.do_step(0.5, 1e-4), "currentCommunicationPoint = 0.5 is invalid"),
        (lambda c: c.do_step(0.0, -1e-4), "communicationStepSize = -0.0001 is invalid"),
    ):
        core, log = make_core()
        call(core)
        assert core.mode == ERROR
        assert text in log.errors()[0], log.errors()
        assert not core.do_step(0.0, 1e-4)


class FailingSimulation:
    """Stands in for the solver: fails (raises, or writes NaN) at its second step call."""

    dt_s = 1e-5

    def __init__(self, mode: str) -> None:
        self.mode = mode
        self.n_samples = 0
        self.history = np.zeros((0, itg.N_HIST))
        self.energy_error = 0.0

    def step(self, n: int, z: float, vz: float, t_ref: float) -> int:
        if self.n_samples > 0 and self.mode == "raise":
            raise RuntimeError("an element inverted")
        rows = np.zeros((n, itg.N_HIST))
        rows[:, itg.H_TIME] = (self.n_samples + np.arange(n)) * self.dt_s
        rows[:, itg.H_AZ] = 1.0
        if self.n_samples > 0:
            rows[-1, itg.H_AZ] = math.nan
        self.history = np.concatenate([self.history, rows])
        self.n_samples += n
        return n


@pytest.mark.parametrize(
    ("mode", "text"), [("raise", "an element inverted"), ("nan", "non-finite")]
)
def test_solver_failure_is_an_error_and_outputs_stay_finite(mode: str, text: str) -> None:
    core, log = make_core(factory=lambda p, c: FailingSimulation(mode))
    assert core.mode == STEP
    before = outputs(core)
    assert not core.do_step(0.0, 1e-4)
    assert core.mode == ERROR and text in log.errors()[0]
    assert outputs(core) == before
    assert all(math.isfinite(x) for x in before)


# ---------------------------------------------------------------------- solver coupling
def test_initial_outputs_are_the_state_at_t0() -> None:
    log = Recorder()
    core = ImpactorCore(log)
    core.setup_experiment(0.0, None)
    core.enter_initialization_mode()
    (z_init,) = core.get_real([VR["core_z_m"]])  # an InitialUnknown, in initialization mode
    (dt_init,) = core.get_real([VR["solver_time_step_s"]])
    core.exit_initialization_mode()
    assert dt_init == core._sim.dt_s == Simulation(preset("adult")).dt_s
    params = preset("adult")
    assert z_init == pytest.approx(0.5 * params.diameter_m + DropConditions().gap_m, abs=1e-6)
    values = dict(zip(OUTPUT_NAMES, outputs(core), strict=True))
    assert values["core_z_m"] == z_init
    assert values["core_vz_m_per_s"] == pytest.approx(-math.sqrt(2 * 9.81 * 0.376), rel=1e-6)
    assert values["solver_time_s"] == 0.0 and values["contact_force_n"] == 0.0
    assert log.errors() == []


def test_results_do_not_depend_on_the_communication_step() -> None:
    runs = {}
    for step_s in (1e-5, 1e-3):
        core, _ = make_core()
        run(core, step_s, 0.006)
        runs[step_s] = dict(zip(OUTPUT_NAMES, outputs(core), strict=True))
    fine, coarse = runs[1e-5], runs[1e-3]
    assert fine["peak_g"] > 150.0
    assert abs(coarse["peak_g"] - fine["peak_g"]) <= 1e-3 * fine["peak_g"]
    assert coarse == fine  # same internal steps, same inputs: identical to the last bit


def test_running_metrics_equal_headform_metrics_of_the_raw_signal() -> None:
    from headform.metrics import hic

    core, _ = make_core()
    run(core, 1e-3, 0.012)
    h = core._sim.history
    ar = np.linalg.norm(h[:, itg.H_AX : itg.H_AZ + 1], axis=1)
    t = h[:, itg.H_TIME]
    values = dict(zip(OUTPUT_NAMES, outputs(core), strict=True))
    assert values["peak_unfiltered_g"] == float(ar.max())
    assert values["hic15_unfiltered"] == pytest.approx(hic(t, ar, 0.015).value, rel=1e-12)
    assert values["hic36_unfiltered"] == pytest.approx(hic(t, ar, 0.036).value, rel=1e-12)
    assert values["solver_time_s"] == t[-1] <= 0.012 < t[-1] + core._sim.dt_s


@pytest.mark.parametrize("headform", ["adult", "child"])
def test_certification_outputs_are_the_direct_solvers_scoring(headform: str) -> None:
    """peak_g/hic15/hic36 score the history like simulate_drop (CFC 1000), final 1 ms after
    the contact, and then equal the direct solver's numbers (its record ends 0.5 ms after)."""
    from headform.metrics import impact_metrics
    from headform_fmu.running_metrics import RESCORE_INTERVAL_S, SETTLE_S

    core, _ = make_core(ints={"headform": 2 if headform == "child" else 1})
    names = ["peak_g", "hic15", "hic36"]
    seen = []
    for k in range(120):
        assert core.do_step(k * 1e-4, 1e-4)
        values = core.get_real([VR[n] for n in names])
        final = core.get_integer([VR["metrics_final"]])[0]
        m = core._certification.scored_samples
        h = core._sim.history
        if m:
            scored = impact_metrics(h[:m, itg.H_TIME], h[:m, itg.H_AX : itg.H_AZ + 1])
            assert values == [scored.peak_g, scored.hic15, scored.hic36]
        else:
            assert values == [0.0, 0.0, 0.0] and h.shape[0] < RESCORE_INTERVAL_S / core._sim.dt_s
        seen.append((m, final))
    contact = np.flatnonzero(core._sim.history[:, itg.H_FN] > 0.0)
    m_final = contact[-1] + 1 + round(SETTLE_S / core._sim.dt_s)
    assert seen[-1] == (m_final, 1)
    first_final = next(k for k, (_, f) in enumerate(seen) if f)
    assert all(m < m_final and not f for m, f in seen[:first_final])  # revised until final
    assert all(s == (m_final, 1) for s in seen[first_final:])  # then held
    # the contact ends at 2.8-3.1 ms (pulse 2.9 ms adult, 2.6 ms child), final 1 ms later
    assert 0.0036 < core._sim.history[m_final - 1, itg.H_TIME] < 0.0050
    direct = simulate_drop(preset(headform), DropConditions())
    for name, value in zip(names, core.get_real([VR[n] for n in names]), strict=True):
        # the same history; the CFC filter runs over records of different length (the FMU's
        # scored samples, the direct run's to its stop), which moves the metrics by ~3e-9
        assert value == pytest.approx(getattr(direct, name), rel=1e-8), name
    assert direct.peak_g < core.get_real([VR["peak_unfiltered_g"]])[0]


def test_fixed_plate_drop_matches_the_direct_solver() -> None:
    core, _ = make_core()
    run(core, 1e-3, 0.012)
    sim = Simulation(preset("adult"), DropConditions())
    sim.advance_to(0.012)
    assert np.array_equal(core._sim.history, sim.history)
    direct = simulate_drop(preset("adult"), DropConditions())
    n = direct.time_s.shape[0]
    assert np.array_equal(core._sim.history[:n], direct.history)


def test_a_surface_layer_set_through_the_fmu_is_the_solvers() -> None:
    """The surface layer's two parameters reach the solver: the FMU's drop on a damped layer is
    the direct solver's, step for step, and differs from the rigid wall's."""
    layer = {"surface_layer_stiffness_pa_per_m": 1e10, "surface_layer_damping_pa_s_per_m": 1e6}
    core, log = make_core(layer)
    run(core, 1e-3, 0.012)
    assert not log.errors()
    sim = Simulation(preset("adult", **layer), DropConditions())
    sim.advance_to(0.012)
    assert np.array_equal(core._sim.history, sim.history)
    wall = Simulation(preset("adult"), DropConditions())
    wall.advance_to(0.012)
    assert sim.history[:, itg.H_AZ].max() < 0.95 * wall.history[:, itg.H_AZ].max()


def test_an_unbonded_softening_skin_set_through_the_fmu_is_the_solvers() -> None:
    """The unbonded skin (an integer) and the stress softening (reals) reach the solver: the
    FMU's drop is the direct solver's, step for step; an integer out of 0..1 is refused."""
    reals = {"skin_core_friction_coefficient": 0.2, "skin_mullins_damage": 0.3,
             "skin_mullins_energy_pa": 3e4}  # fmt: skip
    core, log = make_core(reals, {"skin_bonded": 0})
    run(core, 1e-3, 0.012)
    assert not log.errors()
    sim = Simulation(preset("adult", skin_bonded=0, **reals), DropConditions())
    sim.advance_to(0.012)
    assert np.array_equal(core._sim.history, sim.history)
    bad, bad_log = make_core(ints={"skin_bonded": 3})
    assert bad_log.errors() and "skin_bonded" in " ".join(bad_log.errors())


def test_moving_plate_extrapolates_the_input_from_the_communication_point() -> None:
    """A plate moving at constant speed: same samples for any communication step."""
    histories = []
    for step_s in (7e-5, 1e-3):
        core, _ = make_core({"plate_vz_m_per_s": 1.0})
        t = 0.0
        for k in range(int(round(0.004 / step_s))):
            core.set_real([VR["plate_z_m"]], [t * 1.0])  # the plate's true position at t
            assert core.do_step(t, step_s)
            t = (k + 1) * step_s
        histories.append(core._sim.history[: int(0.0039 / core._sim.dt_s)])
    assert np.allclose(histories[0], histories[1], rtol=1e-9, atol=1e-9)


def test_compliant_support_deflects_and_softens_the_impact() -> None:
    peaks = {}
    for k in (0.0, 2.0e6):
        core, _ = make_core({"support_stiffness_n_per_m": k, "support_damping_n_s_per_m": 200.0})
        deflection = []
        for j in range(60):
            assert core.do_step(j * 1e-4, 1e-4)
            deflection.append(core.get_real([VR["support_deflection_m"]])[0])
        peaks[k] = core.get_real([VR["peak_g"]])[0]
        if k == 0.0:
            assert max(deflection) == 0.0
        else:
            assert 1e-4 < max(deflection) < 0.02
    assert peaks[2.0e6] < 0.9 * peaks[0.0]


# ---------------------------------------------------------------------- state
def test_state_round_trip_through_bytes_is_exact() -> None:
    core, _ = make_core()
    run(core, 1e-4, 0.002)
    data = state_codec.encode(core.get_state())
    run(core, 1e-4, 0.004, t0=0.002)
    first = outputs(core)
    other, _ = make_core({"mass_kg": 4.0})  # a different instance with other parameters
    other.set_state(state_codec.decode(data))
    assert other.mode == STEP
    run(other, 1e-4, 0.004, t0=0.002)
    assert outputs(other) == first
    assert np.array_equal(other._sim.history, core._sim.history)


def test_corrupt_state_is_an_error() -> None:
    core, log = make_core()
    core.set_state({"format": 99})
    assert core.mode == ERROR and "setFMUstate" in log.errors()[0]
    with pytest.raises(state_codec.StateFormatError):
        state_codec.decode(b"HFIMPST1" + b"\xff" * 40)

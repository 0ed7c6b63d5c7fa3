"""HeadformImpactor.fmu in fmpy (simulate_fmu and the low-level FMU2Slave loop), in subprocesses."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from fmu_helpers import fmu_env, headform_fmu, run_python  # noqa: F401 - fixtures

OUTPUTS = (
    "ax_g", "ay_g", "az_g", "ar_g", "contact_force_n", "core_x_m", "core_y_m", "core_z_m",
    "core_vx_m_per_s", "core_vy_m_per_s", "core_vz_m_per_s", "peak_g", "hic15", "hic36",
    "energy_error", "solver_time_s", "support_deflection_m", "peak_unfiltered_g",
    "hic15_unfiltered", "hic36_unfiltered",
)  # fmt: skip


@pytest.fixture(scope="module")
def simulate_runs(headform_fmu: Path, fmu_env: dict) -> dict:  # noqa: F811
    """simulate_fmu: no arguments, communication steps 1e-5 s and 1e-3 s, the child preset."""
    return run_python(
        f"""
        import numpy as np
        from fmpy import simulate_fmu
        FMU = {str(headform_fmu)!r}
        def summary(r):
            return {{n: r[n].tolist() for n in r.dtype.names}}
        result = {{
            "default": summary(simulate_fmu(FMU)),
            "fine": summary(simulate_fmu(FMU, output_interval=1e-5)),
            "coarse": summary(simulate_fmu(FMU, output_interval=1e-3)),
            "child": summary(simulate_fmu(FMU, start_values={{"headform": 2}})),
        }}
        """,
        env=fmu_env,
    )


def test_simulate_with_no_arguments_is_the_adult_certification_drop(simulate_runs: dict) -> None:
    r = simulate_runs["default"]
    assert len(r["time"]) == 121 and r["time"][-1] == pytest.approx(0.012)
    for name in OUTPUTS:
        assert all(math.isfinite(x) for x in r[name]), name
    assert r["core_z_m"][0] == pytest.approx(0.0825 + 0.0005, abs=1e-9)
    assert r["core_vz_m_per_s"][0] == pytest.approx(-math.sqrt(2 * 9.81 * 0.376), rel=1e-9)
    assert max(r["contact_force_n"]) > 5e3  # ~ m a = 4.5 kg * 250 g
    assert 200.0 < r["peak_g"][-1] < max(r["ar_g"]) <= r["peak_unfiltered_g"][-1]  # CFC 1000
    assert r["hic15"][-1] > 500.0 and r["hic36"][-1] >= r["hic15"][-1]
    assert r["hic15_unfiltered"][-1] > r["hic15"][-1]
    assert r["core_vz_m_per_s"][-1] > 0.5  # rebound: 0.71 m/s at 12 ms (restitution 0.26)
    assert 0.0 < r["energy_error"][-1] < 0.2  # the solver's own balance (core tests: bitwise)
    steps = [b - a for a, b in zip(r["solver_time_s"], r["time"], strict=True)]
    assert all(0.0 <= d < 3e-5 for d in steps)  # last internal step <= communication point
    raw = (r["peak_unfiltered_g"], r["hic15_unfiltered"], r["hic36_unfiltered"])
    assert all(x == sorted(x) for x in raw)  # running values only grow
    final = r["metrics_final"].index(1)  # then held
    # final 1 ms after the contact (which ends at 3.06 ms): at the 4.1 ms communication point
    assert 0.0040 <= r["time"][final] <= 0.0046 and set(r["metrics_final"][final:]) == {1}
    for name in ("peak_g", "hic15", "hic36"):
        assert set(r[name][final:]) == {r[name][-1]}


def test_results_are_independent_of_the_communication_step(simulate_runs: dict) -> None:
    fine, coarse = simulate_runs["fine"], simulate_runs["coarse"]
    assert len(fine["time"]) == 1201 and len(coarse["time"]) == 13
    for name in ("peak_g", "hic15", "hic36", "peak_unfiltered_g", "hic36_unfiltered"):
        assert abs(coarse[name][-1] - fine[name][-1]) <= 1e-3 * fine[name][-1], name
        assert coarse[name][-1] == fine[name][-1]  # the same internal steps, bit for bit
    for k, t in enumerate(coarse["time"]):
        j = round(t / 1e-5)
        assert fine["time"][j] == pytest.approx(t, abs=1e-12)
        for name in OUTPUTS:
            assert coarse[name][k] == fine[name][j], (name, t)


def test_child_preset_from_the_integer_parameter(simulate_runs: dict) -> None:
    adult, child = simulate_runs["default"], simulate_runs["child"]
    assert child["peak_g"][-1] != adult["peak_g"][-1]
    # lighter headform on the same skin: higher peak deceleration
    assert child["peak_g"][-1] > adult["peak_g"][-1]


def test_fmu2slave_loop_with_reset_between_runs(headform_fmu: Path, fmu_env: dict) -> None:  # noqa: F811
    """fmpy's efficient loop: one extraction and instance, fmi2Reset between the runs."""
    result = run_python(
        f"""
        unzip, md, vr = open_fmu({str(headform_fmu)!r})
        outs = [vr[n] for n in {OUTPUTS!r}]
        fmu = new_slave(md, unzip)
        runs = []
        for headform, mass in ((1, 0.0), (2, 0.0), (1, 0.0), (1, 5.0)):
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.setInteger([vr["headform"]], [headform])
            fmu.setReal([vr["mass_kg"]], [mass])
            fmu.exitInitializationMode()
            t, rows = 0.0, []
            for k in range(60):
                fmu.doStep(currentCommunicationPoint=t, communicationStepSize=1e-4)
                t = (k + 1) * 1e-4
                rows.append(fmu.getReal(outs))
            runs.append(rows)
            fmu.terminate()
            fmu.reset()
        fmu.freeInstance()
        result = {{"runs": runs, "log": LOG}}
        """,
        env=fmu_env,
        fmpy=True,
    )
    adult, child, adult_again, heavy = result["runs"]
    assert adult == adult_again  # reset returns to the initial state exactly
    assert child != adult and heavy != adult
    assert not [m for m in result["log"] if m[0] >= 2]


def test_two_instances_in_one_process_stay_independent(headform_fmu: Path, fmu_env: dict) -> None:  # noqa: F811
    result = run_python(
        f"""
        unzip, md, vr = open_fmu({str(headform_fmu)!r})
        outs = [vr[n] for n in {OUTPUTS!r}]

        def start(name, headform):
            fmu = new_slave(md, unzip, name)
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.setInteger([vr["headform"]], [headform])
            fmu.exitInitializationMode()
            return fmu

        def alone(headform, step):
            fmu = start("alone", headform)
            rows = []
            for k in range(40):
                fmu.doStep(k * step, step)
                rows.append(fmu.getReal(outs))
            fmu.terminate(); fmu.freeInstance()
            return rows

        a, b = start("adult", 1), start("child", 2)
        rows_a, rows_b = [], []
        for k in range(40):  # interleaved, different communication steps
            a.doStep(k * 1e-4, 1e-4)
            b.doStep(k * 2e-4, 2e-4)
            rows_a.append(a.getReal(outs))
            rows_b.append(b.getReal(outs))
        result = {{"a": rows_a, "b": rows_b, "alone_a": alone(1, 1e-4), "alone_b": alone(2, 2e-4)}}
        """,
        env=fmu_env,
        fmpy=True,
    )
    assert result["a"] == result["alone_a"]
    assert result["b"] == result["alone_b"]
    assert result["a"] != result["b"]

"""Headform FMU on the bonnet FMU in libcosim (API and SSP loader) and in fmpy.ssp.

Every master runs in its own subprocess (``python -m cosim_tools.bonnet_system``). The coupling
is explicit (Jacobi): each FMU steps with the other's outputs of the previous communication
point, so the results converge with the macro step, and the force the bonnet receives is the
headform's force one step late.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cosim_test_helpers import bonnet_fmu, run_bonnet_system, signals
from fmu_helpers import fmu_env, headform_fmu

__all__ = ["bonnet_fmu", "fmu_env", "headform_fmu"]

GRAVITY_M_PER_S2 = 9.81
HEAD_MASS_KG = 4.5
DROP_HEIGHT_M = 0.376
BONNET = {"mass_kg": 2.5, "stiffness_n_per_m": 3.0e5, "damping_n_s_per_m": 300.0}
STOP_S = 0.03
STEPS_S = (1e-4, 5e-5, 2.5e-5)
SSP_STEP_S = 5e-5


def _params(option: str, values: dict[str, float]) -> list[str]:
    return [arg for name, value in values.items() for arg in (option, f"{name}={value!r}")]


HEAD_ARGS = _params("--head-param", {"mass_kg": HEAD_MASS_KG, "drop_height_m": DROP_HEIGHT_M})
BONNET_ARGS = _params("--bonnet-param", BONNET)


@pytest.fixture(scope="module")
def api_runs(headform_fmu: Path, bonnet_fmu: Path, fmu_env: dict[str, str]) -> dict[float, dict]:
    """The coupled system built through libcosim's API, one run per macro step (one process)."""
    steps = [arg for step in STEPS_S for arg in ("--step", repr(step))]
    data = run_bonnet_system(
        [
            "libcosim",
            "--head",
            str(headform_fmu),
            "--bonnet",
            str(bonnet_fmu),
            "--stop",
            repr(STOP_S),
            *steps,
            *HEAD_ARGS,
            *BONNET_ARGS,
        ],
        fmu_env,
    )
    return {run["step_s"]: run for run in data["runs"]}


@pytest.fixture(scope="module")
def rigid_run(headform_fmu: Path, fmu_env: dict[str, str]) -> dict:
    """The headform alone in libcosim: its plate inputs stay at the fixed rigid plate."""
    data = run_bonnet_system(
        ["rigid", "--head", str(headform_fmu), "--stop", "0.015", "--step", "1e-4", *HEAD_ARGS],
        fmu_env,
    )
    return data["runs"][0]


def test_compliant_bonnet_lowers_peak_and_hic_against_rigid_plate(
    api_runs: dict[float, dict], rigid_run: dict
) -> None:
    rigid = signals(rigid_run)
    soft = signals(api_runs[STEPS_S[-1]])
    rigid_peak = rigid["headform.peak_g"][-1]
    soft_peak = soft["headform.peak_g"][-1]
    assert 150.0 < rigid_peak < 400.0
    assert soft_peak < 0.6 * rigid_peak
    assert soft["headform.hic15"][-1] < 0.3 * rigid["headform.hic15"][-1]
    # the plate is pushed down (force >= 0 means a downward push) and comes back up
    z = soft["bonnet.plate_z_m"]
    assert z.min() < -1e-3
    assert np.all(soft["headform.contact_force_n"] >= 0.0)


def test_plate_deflection_is_bounded_by_the_impact_energy(api_runs: dict[float, dict]) -> None:
    """k z_max^2 / 2 cannot exceed the headform's kinetic energy plus its fall over z_max."""
    s = signals(api_runs[STEPS_S[-1]])
    z_max = -s["bonnet.plate_z_m"].min()
    energy_j = HEAD_MASS_KG * GRAVITY_M_PER_S2 * (DROP_HEIGHT_M + 2.0 * z_max + 0.01)
    assert 0.5 * BONNET["stiffness_n_per_m"] * z_max**2 < energy_j
    # and a good part of it does go into the bonnet (it is far softer than the skin)
    assert 0.5 * BONNET["stiffness_n_per_m"] * z_max**2 > 0.2 * energy_j


def test_peak_converges_with_the_macro_step(api_runs: dict[float, dict]) -> None:
    peaks = [signals(api_runs[h])["headform.peak_g"][-1] for h in STEPS_S]
    d_coarse = abs(peaks[0] - peaks[1])
    d_fine = abs(peaks[1] - peaks[2])
    # the Jacobi coupling is first order in the macro step (ratio 0.5 in the limit); measured
    # 0.57 with model version 3's skin, 0.5 with version 2's
    assert d_fine < 0.65 * d_coarse
    assert d_fine < 0.03 * peaks[2]


def test_force_transfer_and_impulse_momentum_consistency(api_runs: dict[float, dict]) -> None:
    """Bonnet impulse = headform force delivered one step late; both bodies balance momentum."""
    v_impact = -math.sqrt(2.0 * GRAVITY_M_PER_S2 * DROP_HEIGHT_M)
    exchange_errors = []
    for h in STEPS_S:
        run = api_runs[h]
        s = signals(run)
        force = s["headform.contact_force_n"]
        t_end = run["time_s"][-1]
        assert force[-1] == 0.0, "contact must be over at the stop time"
        delivered = h * force[:-1].sum()
        received = s["bonnet.contact_impulse_n_s"][-1]
        assert received == pytest.approx(delivered, rel=1e-12)
        # bonnet: m dv = support impulse - contact impulse (it starts at rest)
        m_dv = BONNET["mass_kg"] * s["bonnet.plate_vz_m_per_s"][-1]
        balance = s["bonnet.support_impulse_n_s"][-1] - received
        assert m_dv == pytest.approx(balance, abs=1e-9 * received)
        # headform: the impulse it took, m dv + m g T, against what the bonnet was given
        head_impulse = HEAD_MASS_KG * (
            s["headform.core_vz_m_per_s"][-1] - v_impact + GRAVITY_M_PER_S2 * t_end
        )
        exchange_errors.append(abs(received - head_impulse) / head_impulse)
    assert exchange_errors[-1] < 2e-3
    assert exchange_errors[-1] < exchange_errors[0]


@pytest.fixture(scope="module")
def ssp_file(
    headform_fmu: Path, bonnet_fmu: Path, fmu_env: dict[str, str], tmp_path_factory
) -> Path:
    ssp = tmp_path_factory.mktemp("ssp") / "headform_on_bonnet.ssp"
    run_bonnet_system(
        [
            "write-ssp",
            "--head",
            str(headform_fmu),
            "--bonnet",
            str(bonnet_fmu),
            "--ssp",
            str(ssp),
            "--stop",
            repr(STOP_S),
            "--step",
            repr(SSP_STEP_S),
            *HEAD_ARGS,
            *BONNET_ARGS,
        ],
        fmu_env,
    )
    return ssp


def test_ssp_file_is_schema_valid_and_complete(ssp_file: Path) -> None:
    from fmpy.ssp.ssd import read_ssd

    ssd = read_ssd(str(ssp_file), validate=True)
    names = {c.name for c in ssd.system.elements}
    assert names == {"headform", "bonnet"}
    assert len(ssd.system.connections) == 3
    bonnet = next(c for c in ssd.system.elements if c.name == "bonnet")
    values = {
        p.name: float(p.value) for p in bonnet.parameterBindings[0].parameterValues[0].parameters
    }
    assert values == BONNET


def test_ssp_in_libcosim_and_fmpy_reproduce_the_api_built_system(
    ssp_file: Path, api_runs: dict[float, dict], fmu_env: dict[str, str]
) -> None:
    common = ["--ssp", str(ssp_file), "--stop", repr(STOP_S), "--step", repr(SSP_STEP_S)]
    lib = run_bonnet_system(["ssp-libcosim", *common], fmu_env)["runs"][0]
    fmpy_run = run_bonnet_system(["ssp-fmpy", *common], fmu_env)["runs"][0]
    api = signals(api_runs[SSP_STEP_S])
    lib_s, fmpy_s = signals(lib), signals(fmpy_run)
    assert len(lib["time_s"]) == len(fmpy_run["time_s"]) == len(api_runs[SSP_STEP_S]["time_s"])
    np.testing.assert_allclose(fmpy_run["time_s"], lib["time_s"], rtol=1e-9)
    # the SSP's parameter bindings reached both masters: same system as the API-built one
    for name in ("headform.contact_force_n", "headform.peak_g", "bonnet.plate_z_m"):
        scale = np.abs(api[name]).max()
        np.testing.assert_allclose(lib_s[name], api[name], atol=1e-9 * scale)
        np.testing.assert_allclose(fmpy_s[name], lib_s[name], atol=1e-6 * scale)
    assert fmpy_s["headform.peak_g"][-1] == pytest.approx(lib_s["headform.peak_g"][-1], rel=1e-9)

"""The co-simulation examples, imported and run in a subprocess (they are Python FMI hosts)."""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim_test_helpers import REPO, bonnet_fmu, run_python
from fmu_helpers import fmu_env, headform_fmu

__all__ = ["bonnet_fmu", "fmu_env", "headform_fmu"]


def test_cosim_bonnet_example_runs_all_four_variants(
    headform_fmu: Path, bonnet_fmu: Path, fmu_env: dict[str, str], tmp_path: Path
) -> None:
    result = run_python(
        f"""
        import runpy
        example = runpy.run_path({str(REPO / "examples" / "cosim_bonnet.py")!r})
        result = example["cosim_bonnet"](
            show_plot=False, step_s=1e-4, stop_s=0.03, head_fmu={str(headform_fmu)!r},
            bonnet_fmu={str(bonnet_fmu)!r}, out_dir={str(tmp_path)!r})
        """,
        env=fmu_env,
    )
    rigid = result["rigid plate (libcosim)"]
    variants = [result[name] for name in result if name.startswith("bonnet")]
    assert len(variants) == 3
    for v in variants:
        assert v["peak_g"] == pytest.approx(variants[0]["peak_g"], rel=1e-9)
        assert v["peak_g"] < 0.7 * rigid["peak_g"]  # the soft bonnet: 0.62 x the rigid plate
        assert v["contact_ms"] > 2.0 * rigid["contact_ms"]
        assert v["plate_deflection_mm"] > 1.0
    assert (tmp_path / "headform_on_bonnet.ssp").is_file()
    assert "bonnet (fmpy.ssp)" in result["_stdout"]


def test_make_bonnet_ssp_example_writes_a_valid_ssp(
    headform_fmu: Path, bonnet_fmu: Path, tmp_path: Path
) -> None:
    result = run_python(
        f"""
        import runpy
        from fmpy.ssp.ssd import read_ssd
        example = runpy.run_path({str(REPO / "examples" / "ssp" / "make_bonnet_ssp.py")!r})
        path = example["make_bonnet_ssp"]({str(tmp_path / "s.ssp")!r}, 5e-5, 0.03,
                                          {str(headform_fmu)!r}, {str(bonnet_fmu)!r})
        ssd = read_ssd(str(path), validate=True)
        result = {{"components": sorted(c.name for c in ssd.system.elements),
                   "connections": len(ssd.system.connections)}}
        """
    )
    assert result["components"] == ["bonnet", "headform"]
    assert result["connections"] == 3

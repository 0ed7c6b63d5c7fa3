"""The ``headform`` command line: drop, certify, validate."""

from __future__ import annotations

import csv
import json
import math

import pytest

from headform.params import MODEL_VERSION, DropConditions, preset
from headform.solver import simulate_drop
from headform_lab.calibration import stored_calibration
from headform_tools.cli import main


def test_drop_writes_json_and_csv_matching_the_solver(tmp_path):
    out_json, out_csv = tmp_path / "drop.json", tmp_path / "drop.csv"
    rc = main(["drop", "--headform", "child", "--height-m", "0.376", "--mass-kg", "3.45",
               "--json", str(out_json), "--csv", str(out_csv)])  # fmt: skip
    assert rc == 0
    summary = json.loads(out_json.read_text())
    for key in ("peak_g", "hic15", "hic36", "pulse_ms", "rebound_m_per_s", "energy_error",
                "wall_s", "n_elements", "n_nodes", "dt_s"):  # fmt: skip
        assert key in summary
    assert summary["model_version"] == MODEL_VERSION
    direct = simulate_drop(preset("child", mass_kg=3.45), DropConditions(drop_height_m=0.376))
    assert summary["peak_g"] == pytest.approx(direct.peak_g, rel=1e-12)
    assert summary["n_elements"] == 1176 and summary["n_nodes"] == 1851
    with open(out_csv) as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["time_s", "ax_g", "ay_g", "az_g", "ar_g", "contact_force_n"]
    ar = [float(r[4]) for r in rows[1:]]
    assert max(ar) == pytest.approx(summary["peak_g"], rel=1e-5)
    # the resultant column is the norm of the three axes
    r = rows[len(rows) // 2]
    assert math.hypot(float(r[1]), float(r[2]), float(r[3])) == pytest.approx(float(r[4]), 1e-5)


def test_drop_rejects_bad_input_with_a_named_parameter(capsys):
    assert main(["drop", "--mass-kg", "-4.5"]) == 2
    assert "mass_kg" in capsys.readouterr().err
    assert main(["drop", "--diameter-m", "0.12"]) == 2
    assert "diameter_m" in capsys.readouterr().err
    assert main(["drop", "--height-m", "nan"]) == 2
    assert "drop_height_m" in capsys.readouterr().err


def test_drop_sets_any_scalar_parameter_by_name(tmp_path, capsys):
    """``--set NAME=VALUE`` reaches every scalar parameter (here the surface layer's), the same
    as the solver's; an unknown name, a non-number or a bad value is an error naming it."""
    out = tmp_path / "layer.json"
    layer = {"surface_layer_stiffness_pa_per_m": 1e10, "surface_layer_damping_pa_s_per_m": 1e6}
    argv = ["drop", "--json", str(out)] + [f"--set={k}={v:g}" for k, v in layer.items()]
    assert main(argv) == 0
    direct = simulate_drop(preset("adult", **layer))
    assert json.loads(out.read_text())["peak_g"] == pytest.approx(direct.peak_g, rel=1e-12)
    assert direct.peak_g < simulate_drop(preset("adult")).peak_g  # the layer is in the run
    for bad, name in (("surface_layer_stiffnes=1e10", "surface_layer_stiffnes"),
                      ("mesh_divisions=ten", "mesh_divisions"),
                      ("surface_layer_damping_pa_s_per_m=1e6", "surface_layer_damping_pa_s_per_m")):
        assert main(["drop", "--set", bad]) == 2
        assert name in capsys.readouterr().err


def test_certify_passes_both_corridors(tmp_path, capsys):
    out = tmp_path / "cert.json"
    assert main(["certify", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())
    assert {r["headform"] for r in rows} == {"adult", "child"}
    for r in rows:
        lo, hi = r["corridor_g"]
        assert lo <= r["peak_g"] <= hi and r["passed"]
    assert "PASS" in capsys.readouterr().out


def test_validate_table_and_plot(tmp_path):
    out, png = tmp_path / "val.json", tmp_path / "pulse.png"
    assert main(["validate", "--json", str(out), "--plot", str(png)]) == 0
    rows = json.loads(out.read_text())
    assert [r["drop_height_m"] for r in rows] == [0.376, 0.5, 0.88, 0.95]
    # the four drops are the stored full fit's, the hand-release ones with its set-up effect
    stored = stored_calibration()["full_fit"]["drops"]
    for row, fit in zip(rows, stored, strict=True):
        with_setup = row["with_setup_effect"]
        assert with_setup["peak_error_pct"] == pytest.approx(fit["peak_error_pct"], abs=1e-4)
        if row["setup"] == "string_rig":
            assert with_setup["peak_g"] == row["peak_g"]
        else:
            assert with_setup["peak_g"] < row["peak_g"]  # the ground plate gives way
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"

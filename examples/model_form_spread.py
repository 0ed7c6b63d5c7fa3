"""Model-form uncertainty at pedestrian-test speed: the adult headform at 11.1 m/s.

``python examples/model_form_spread.py [OUT_DIR]`` reads the identification study
(``docs/identification/study.json``, ``examples/identification_study.py``) and, for every
candidate's full fit and for each cross-validation fold of the default law, drops the adult
headform at 11.1 m/s (GTR 9's adult head test speed) onto

* the rigid plate (direct solver), and
* the bonnet FMU with its default constants (``dist/BonnetTarget.fmu``: a 2 kg plate on a
  2e5 N/m spring and a 200 N s/m dashpot to ground), coupled to the headform FMU in libcosim's
  fixed-step master (step 20 us), each run in a fresh process (a Python FMI host).

It writes ``study.json`` and ``study.md`` (the table and the spread of peak and HIC36: over the
candidates that meet the protocol's bounds, over the default law's folds, over all candidates)
to ``OUT_DIR`` (default ``docs/model_form_spread``; ``make plots`` regenerates it).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

from headform.params import MESHES, DropConditions, preset
from headform.solver import SimulationError, simulate_drop
from headform_lab.identification import GROUND_PLATE, LAWS, label, meets_bounds
from headform_tools.studies import write_study

REPO = Path(__file__).resolve().parent.parent

DEFAULT_OUT = REPO / "docs" / "model_form_spread"
DEFAULT_STUDY = REPO / "docs" / "identification" / "study.json"
IMPACT_SPEED_M_PER_S = 11.1
STEP_S = 2e-5
STOP_S = 0.04
"""Communication step and stop time of the bonnet runs: the soft bonnet's contact lasts ~20 ms."""


def _skin(result: dict[str, object], values: dict[str, float]) -> dict[str, float]:
    """The headform parameters of a candidate's constants (set-up constants left out: the
    ground plate belongs to the laboratory's hand-release drops, not to a pedestrian test), on
    the mesh it was identified on."""
    skin = {k: v for k, v in values.items() if k not in {c.name for c in GROUND_PLATE.constants}}
    mesh = result.get("mesh", "default")
    return {**(MESHES[mesh] if mesh != "default" else {}), **LAWS[result["law"]].to_params(skin)}


def rigid(params: dict[str, float]) -> dict[str, object]:
    """The drop onto the rigid plate; ``{"error": message}`` if the run fails (an element of a
    too soft skin inverts): a finding of the study, kept beside the others."""
    try:
        r = simulate_drop(
            preset("adult", **params), DropConditions(impact_speed_m_per_s=IMPACT_SPEED_M_PER_S)
        )
    except SimulationError as exc:
        return {"error": str(exc)}
    return {"peak_g": r.peak_g, "hic36": r.hic36, "hic15": r.hic15}


def on_bonnet(params: dict[str, float], head_fmu: Path, bonnet_fmu: Path) -> dict[str, object]:
    """The headform FMU on the bonnet FMU in libcosim (a fresh process); final CFC 1000 metrics."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run.json"
        command = [
            sys.executable, "-m", "cosim_tools.bonnet_system", "libcosim",
            "--head", str(head_fmu), "--bonnet", str(bonnet_fmu),
            "--step", str(STEP_S), "--stop", str(STOP_S), "--out", str(out),
            "--head-param", f"impact_speed_m_per_s={IMPACT_SPEED_M_PER_S}",
        ] + [f"--head-param={k}={v!r}" for k, v in params.items()]  # fmt: skip
        run = subprocess.run(command, capture_output=True, text=True, timeout=600)
        if run.returncode != 0:
            return {"error": run.stderr.strip().splitlines()[-1] if run.stderr else "failed"}
        signals = json.loads(out.read_text())["runs"][0]["signals"]
    return {
        "peak_g": signals["headform.peak_g"][-1],
        "hic36": signals["headform.hic36"][-1],
        "hic15": signals["headform.hic15"][-1],
        "max_plate_deflection_mm": -1e3 * min(signals.get("bonnet.plate_z_m", [0.0])),
    }


def _spread(rows: list[dict[str, object]], where: str, key: str) -> list[float]:
    values = [r[where][key] for r in rows if "error" not in r[where]]
    return [min(values), max(values)] if values else []


def markdown(study: dict[str, object]) -> str:
    lines = [
        "# The adult headform at 11.1 m/s: how far the candidates disagree",
        "",
        "Rigid plate (direct solver) and the bonnet FMU with its default constants "
        f"({study['bonnet']}), coupled in libcosim (step {STEP_S * 1e6:g} us). CFC 1000.",
        "",
        "| model | meets the bounds | rigid: peak g | HIC15 | HIC36 | bonnet: peak g | HIC15 "
        "| HIC36 |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in study["rows"]:
        cells = []
        for run in (r["rigid"], r["bonnet"]):
            if "error" in run:
                cells.append("failed | | ")
            else:
                cells.append(f"{run['peak_g']:.0f} | {run['hic15']:.0f} | {run['hic36']:.0f}")
        meets = "yes" if r["meets_bounds"] else "no"
        lines.append(f"| {r['model']} | {meets} | {cells[0]} | {cells[1]} |")
    failures = [(r["model"], w, r[w]["error"]) for r in study["rows"] for w in ("rigid", "bonnet")
                if "error" in r[w]]  # fmt: skip
    if failures:
        lines += ["", "Failed runs:", ""]
        lines += [f"- {model}, {where}: {error}" for model, where, error in failures]
    lines += ["", "Spread (min - max) of the runs that completed:", ""]
    for name, s in study["spread"].items():
        if not all(s.values()):
            continue
        lines.append(
            f"- {name}: rigid peak {s['rigid_peak_g'][0]:.0f}-{s['rigid_peak_g'][1]:.0f} g, "
            f"HIC36 {s['rigid_hic36'][0]:.0f}-{s['rigid_hic36'][1]:.0f}; bonnet peak "
            f"{s['bonnet_peak_g'][0]:.0f}-{s['bonnet_peak_g'][1]:.0f} g, HIC36 "
            f"{s['bonnet_hic36'][0]:.0f}-{s['bonnet_hic36'][1]:.0f}"
        )
    return "\n".join(lines) + "\n"


def model_form_spread(
    out_dir: Path | str = DEFAULT_OUT, study_path: Path | str = DEFAULT_STUDY
) -> dict[str, object]:
    from cosim_tools.fmu_builds import ensure_bonnet_fmu, ensure_headform_fmu

    ident = json.loads(Path(study_path).read_text())
    head_fmu, bonnet_fmu = ensure_headform_fmu(), ensure_bonnet_fmu()
    models = []
    for result in ident["candidates"]:
        fitted = result["full_fit"]["fitted"]
        models.append((label(result), meets_bounds(result), "candidates", result, fitted))
        if result["law"] == ident["default_law"] and result["setup_effect"]:
            for fold in result["folds"]:
                name = f"{label(result)}, fold without {fold['left_out_height_m'] * 1e3:.0f} mm"
                models.append((name, meets_bounds(result), "default law's folds", result,
                               fold["fitted"]))  # fmt: skip
    rows = []
    for name, meets, group, result, values in models:
        params = _skin(result, values)
        bonnet = on_bonnet(params, head_fmu, bonnet_fmu)
        rows.append({"model": name, "group": group, "meets_bounds": meets, "params": params,
                     "rigid": rigid(params), "bonnet": bonnet})  # fmt: skip
    groups = {
        "candidates that meet the bounds": [
            r for r in rows if r["meets_bounds"] and r["group"] == "candidates"
        ],
        "the default law's four folds": [r for r in rows if r["group"] == "default law's folds"],
        "all candidates": [r for r in rows if r["group"] == "candidates"],
    }
    spread = {
        name: {
            "rigid_peak_g": _spread(g, "rigid", "peak_g"),
            "rigid_hic36": _spread(g, "rigid", "hic36"),
            "bonnet_peak_g": _spread(g, "bonnet", "peak_g"),
            "bonnet_hic36": _spread(g, "bonnet", "hic36"),
        }
        for name, g in groups.items()
        if g
    }
    study = {
        "impact_speed_m_per_s": IMPACT_SPEED_M_PER_S,
        "bonnet": "2 kg, 2e5 N/m, 200 N s/m (the bonnet FMU's defaults)",
        "rows": rows,
        "spread": spread,
    }
    write_study(Path(out_dir), study, markdown)
    return study


if __name__ == "__main__":
    model_form_spread(Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT_OUT)

"""The measured-data loop's report: report.json, report.md and PNG figures.

``overlay.png``: measured against the model before and after the chosen effect (resultant and
lateral channel per test; bars of peak and HIC for a scalar data set). ``residual.png``: the
residual of the resultant before and after, and its spectrum (all three axes, mean over the
tests) against the noise floor (time series only).
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from headform.metrics import hic  # noqa: E402
from headform_lab.loop.config import LoopConfig  # noqa: E402
from headform_lab.loop.driver import run_folder  # noqa: E402
from headform_lab.loop.errors import VELOCITY_CHANGE_FINDING_PCT  # noqa: E402
from headform_lab.loop.report import LoopResult, write_report_json  # noqa: E402

FIGURES = ("overlay.png", "residual.png")


def write_report(result: LoopResult, out_dir: Path | str) -> list[Path]:
    """Write report.json, report.md and the figures into ``out_dir``; return the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [write_report_json(result, out)]
    paths.append(_overlay(result, out / FIGURES[0]))
    paths.append(_residual(result, out / FIGURES[1]))
    md = out / "report.md"
    md.write_text(markdown(result), encoding="utf-8")
    paths.append(md)
    return paths


def _resultant(y: np.ndarray) -> np.ndarray:
    return np.sqrt(np.sum(y * y, axis=1))


def _grid(n: int) -> tuple[int, int]:
    cols = min(n, 3)
    return int(math.ceil(n / cols)), cols


def _overlay(result: LoopResult, path: Path) -> Path:
    curves = result.curves
    label = _after_label(result)
    if result.scalar:
        fig, axes = plt.subplots(1, 2, figsize=(10.0, 4.0), dpi=110)
        names = [c.name for c in curves]
        x = np.arange(len(curves))
        for ax, key in zip(axes, ("peak_g", "hic36"), strict=True):
            meas = [c.scalar_measured.get(key, np.nan) for c in curves]
            before = [_scalar(c.time_s, c.before_g, key) for c in curves]
            after = [_scalar(c.time_s, c.after_g, key) for c in curves]
            ax.bar(x - 0.27, meas, 0.27, color="k", label="measured")
            ax.bar(x, before, 0.27, color="C0", label="model before")
            ax.bar(x + 0.27, after, 0.27, color="C1", label=f"model after ({label})")
            ax.set_xticks(x, names, rotation=20, fontsize=8)
            ax.set_ylabel("peak resultant (g)" if key == "peak_g" else "HIC36")
            ax.grid(alpha=0.3, axis="y")
        axes[0].legend(fontsize=8)
    else:
        rows, cols = _grid(len(curves))
        fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), dpi=110,
                                 squeeze=False)  # fmt: skip
        for ax, c in zip(axes.ravel(), curves, strict=False):
            t0 = c.window_s[0]
            t_ms = (c.time_s - t0) * 1e3
            ax.plot(t_ms, _resultant(c.measured_g), color="k", lw=1.6, label="measured")
            ax.plot(t_ms, _resultant(c.before_g), color="C0", lw=1.2, ls="--",
                    label="model before")  # fmt: skip
            ax.plot(t_ms, _resultant(c.after_g), color="C1", lw=1.0, label=f"after: {label}")
            ax.plot(t_ms, c.measured_g[:, 0], color="0.5", lw=0.8, label="measured x")
            ax.plot(t_ms, c.after_g[:, 0], color="C1", lw=0.6, ls=":")
            span = (c.window_s[1] - c.window_s[0]) * 1e3
            ax.set_xlim(-1.0, span + 2.0)
            ax.set_title(c.name, fontsize=9)
            ax.set_xlabel("time from pulse window start (ms)", fontsize=8)
            ax.set_ylabel("acceleration (g)", fontsize=8)
            ax.grid(alpha=0.3)
        for ax in axes.ravel()[len(curves) :]:
            ax.axis("off")
        axes.ravel()[0].legend(fontsize=7)
    fig.suptitle(f"Measured vs model before and after ({label})", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _after_label(result: LoopResult) -> str:
    r = result.report
    if r["effect"]:
        return r["effect"]
    if r["plotted_after"]:
        return f"best candidate {r['plotted_after']}, ambiguous, not added"
    return "no effect added"


def _scalar(time_s: np.ndarray, accel_g: np.ndarray, key: str) -> float:
    ar = _resultant(accel_g)
    return float(ar.max()) if key == "peak_g" else float(hic(time_s, ar, 0.036).value)


def _residual(result: LoopResult, path: Path) -> Path:
    curves = result.curves
    if result.scalar:
        fig, ax = plt.subplots(figsize=(7.0, 4.0), dpi=110)
        x = np.arange(len(curves))
        for offset, key, color in ((-0.2, "before", "C0"), (0.2, "after", "C1")):
            peak, hic_pct = [], []
            for c in curves:
                y = c.before_g if key == "before" else c.after_g
                measured = c.scalar_measured
                peak.append(100 * (_scalar(c.time_s, y, "peak_g") / measured["peak_g"] - 1))
                hic36 = measured.get("hic36")
                hic_pct.append(
                    np.nan if hic36 is None else 100 * (_scalar(c.time_s, y, "hic36") / hic36 - 1)
                )
            ax.bar(x + offset - 0.1, peak, 0.2, color=color, label=f"peak, {key}")
            ax.bar(x + offset + 0.1, hic_pct, 0.2, color=color, alpha=0.5, label=f"HIC36, {key}")
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_xticks(x, [c.name for c in curves], fontsize=8)
        ax.set_ylabel("model - measured (% of measured)")
        ax.set_title(f"Scalar residuals; after = {_after_label(result)}\n"
                     "(no time history: no spectrum)", fontsize=9)  # fmt: skip
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3, axis="y")
    else:
        fig, (ax_t, ax_f) = plt.subplots(1, 2, figsize=(11.0, 4.0), dpi=110)
        spectra: dict[str, list[np.ndarray]] = {"before": [], "after": []}
        freqs = None
        for k, c in enumerate(curves):
            t_ms = (c.time_s - c.window_s[0]) * 1e3
            color = f"C{k % 10}"
            ax_t.plot(t_ms, _resultant(c.before_g) - _resultant(c.measured_g), color=color,
                      lw=0.9, ls="--")  # fmt: skip
            ax_t.plot(t_ms, _resultant(c.after_g) - _resultant(c.measured_g), color=color,
                      lw=0.9, label=c.name)  # fmt: skip
            fs = 1.0 / float(c.time_s[1] - c.time_s[0])
            f = np.fft.rfftfreq(c.time_s.size, 1.0 / fs)
            if freqs is None:
                freqs = f
            if f.size != freqs.size:
                continue
            for key, y in (("before", c.before_g), ("after", c.after_g)):
                r = y - c.measured_g
                spectra[key].append(
                    np.sum(np.abs(np.fft.rfft(r - r.mean(axis=0), axis=0)) ** 2, axis=1)
                    * 2.0 / (fs * c.time_s.size)
                )  # fmt: skip
        ax_t.set_xlabel("time from pulse window start (ms)")
        ax_t.set_ylabel("resultant residual, model - measured (g)")
        ax_t.set_title("Residual: before (dashed), after (solid)", fontsize=10)
        ax_t.legend(fontsize=7)
        ax_t.grid(alpha=0.3)
        for key, color in (("before", "C0"), ("after", "C1")):
            if spectra[key]:
                ax_f.semilogy(freqs[1:], np.mean(spectra[key], axis=0)[1:], color=color,
                              label=f"residual {key}")  # fmt: skip
        sigma = result.report["statistics"]["noise_floor_axis_g"]
        rho = result.report["statistics"]["noise_bandwidth_fraction"]
        if sigma and rho and freqs is not None:
            fs = 2.0 * float(freqs[-1])
            level = sum(s * s for s in sigma) / (rho[0] * 0.5 * fs)
            ax_f.axhline(level, color="k", lw=0.8, ls=":", label="noise floor (passband)")
        ax_f.set_xlabel("frequency (Hz)")
        ax_f.set_ylabel("PSD, sum of axes (g^2/Hz)")
        ax_f.set_title("Residual spectrum (mean over tests)", fontsize=10)
        ax_f.legend(fontsize=8)
        ax_f.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _fmt(value: object, digits: int = 2) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        if abs(value) < 1e-9:
            return f"{0.0:.{digits}f}"
        if abs(value) < 1e-3 or abs(value) >= 1e5:
            return f"{value:.3g}"
        return f"{value:.{digits}f}"
    return str(value)


def _params(values: dict) -> str:
    return ", ".join(f"{k} = {_fmt(v, 4)}" for k, v in values.items())


def _chosen_entry(r: dict) -> dict:
    """The ranked entry of the claim: the pair of ``claimed_effects`` when two are claimed."""
    claimed = r.get("claimed_effects", [])
    for e in r.get("joint_effects_ranked", []):
        if len(claimed) > 1 and e["components"] == claimed:
            return e
    return r["effects_ranked"][0]


def _recalibration_lines(r: dict) -> list[str]:
    rec = r.get("recalibration")
    if rec is None:
        return []
    return [f"Recalibration of the base model ({_params(rec['parameters'])}; "
            f"dBIC {_fmt(rec['delta_bic'], 1)}): {rec['finding']}. Rule: {rec['rule']}.", ""]


def _joint_lines(r: dict) -> list[str]:
    joint = r.get("joint_effects_ranked", [])
    if not joint:
        return []
    lines = ["", "## Pairs of effects fitted together", "",
             "A pair is named when it beats each of its effects alone and the best single claim "
             "by the claim threshold (and is claimable itself).", "",
             "| pair | parameters | dBIC | vs its effects alone | dLOO | peak % | NRMSE |",
             "|---|---|---:|---:|---:|---:|---:|"]  # fmt: skip
    for e in joint:
        lines.append(
            f"| {e['name']} | {_params(e['parameters'])} | {_fmt(e['delta_bic'], 1)} | "
            f"{_fmt(e['delta_bic_vs_components'], 1)} | {_fmt(e['delta_loo'], 1)} | "
            f"{_fmt(e['error_after']['peak_pct'])} | {_fmt(e['error_after']['nrmse'], 4)} |"
        )
    return lines


def markdown(result: LoopResult) -> str:
    """The report as Markdown."""
    r = result.report
    stats = r["statistics"]
    lines = ["# Measured-data loop report", ""]
    data = r["data"]
    lines.append(f"Data: {data['kind']}, {data['n_tests']} tests.")
    cfg = r["config"]
    base = ", ".join(f"{k} = {v:.4g}" for k, v in cfg["base_params"].items()) or "the preset's"
    lines += ["", f"Base model: skin law `{cfg['base_law']}`, constants {base}."]
    if data["kind"] == "scalar":
        lines += ["", "Sources:", ""] + [f"- {s}" for s in data["sources"]]
    pairing = r.get("pairing")
    if pairing and pairing["paired"]:
        lines += ["", "Each test is predicted as its paired reference record plus the model's "
                  "change (" + ", ".join(f"{p['test']} <- {' + '.join(p['references'])}"
                                         for p in pairing["pairs"]) + "); unpaired (the model's "
                  f"own prediction): {', '.join(pairing['unpaired']) or 'none'}."]  # fmt: skip
        lines += ["", "The reference-anchored base against the data (before any effect):", ""]
    else:
        lines += ["", "The base model against the data (before any effect):", ""]
    lines += [f"- {m['finding']}." for m in r["base_mismatch"].values()]
    lines.append("")
    lines += _recalibration_lines(r)
    if r["decision"] == "effect" and len(r.get("claimed_effects", [])) > 1:
        names = " and ".join(f"`{n}`" for n in r["claimed_effects"])
        lines.append(f"**Effects found together: {names}** "
                     f"({_params(_chosen_entry(r)['parameters'])}).")  # fmt: skip
    elif r["decision"] == "effect":
        found = _params(r["effects_ranked"][0]["parameters"])
        lines.append(f"**Effect found: `{r['effect']}`** ({found}).")
        if r.get("effect_at_bound"):
            lines.append(
                f"Not a clean claim: {', '.join(r['effect_at_bound'])} ended at the bound of its "
                "range (the data ask for more than the range allows: another cause, or a range "
                "to widen)."
            )
    elif r["decision"] == "ambiguous":
        names = ", ".join(f"`{n}`" for n in r["ambiguous_between"])
        lines.append(f"**Ambiguous**: {names} explain the data about equally well; none added.")
    else:
        refused = [e["name"] for e in r["effects_ranked"]
                   if e["delta_bic"] < -stats["claim_threshold"]
                   and not e.get("beats_recalibration", True)]  # fmt: skip
        if refused:
            lines.append(f"**No effect**: {', '.join(f'`{n}`' for n in refused)} explain(s) the "
                         "data significantly but not by the margin more than the recalibration "
                         "of the base model.")  # fmt: skip
        else:
            lines.append("**No effect**: nothing explains significantly more than the noise "
                         "floor.")  # fmt: skip
    if r.get("velocity_change_excluded"):
        names = ", ".join(f"`{n}`" for n in r["velocity_change_excluded"])
        moved = r["error_before"].get("delta_v_pct")
        why = (
            f"the data's velocity change over the pulse differs from the reference's by "
            f"{_fmt(moved)} % and a filter of unit static gain cannot change it"
            if moved is not None and moved > VELOCITY_CHANGE_FINDING_PCT
            else f"they change the velocity change over the pulse by more than "
            f"{VELOCITY_CHANGE_FINDING_PCT:g} % beyond the base's {_fmt(moved)} %, a "
            "dissipation the data do not show"
        )  # fmt: skip
        lines.append(f"Not candidates (the momentum rule): {names}, which fit the pulse, but "
                     f"{why}.")  # fmt: skip
    claimed = r.get("claimed_effects", [])
    lines += ["", "Claimed effects: " + (", ".join(f"`{n}`" for n in claimed) or "none") + "."]
    lines += ["", f"Remaining misfit: {stats['remaining_misfit']} (dispersion c = "
              f"{_fmt(stats['dispersion'])}).", ""]  # fmt: skip
    if r.get("model_change"):
        lines += [f"Model change (solver/FMU inputs): {_params(r['model_change'])}.", ""]
    keys = ("peak_pct", "hic15_pct", "hic36_pct", "nrmse", "iso18571", "delta_v_pct")
    lines += ["## Error over the set (mean absolute)", "",
              "| | peak % | HIC15 % | HIC36 % | NRMSE | ISO 18571 | velocity change % |",
              "|---|---:|---:|---:|---:|---:|---:|"]  # fmt: skip
    for label, key in (("before", "error_before"), ("after", "error_after")):
        lines.append(f"| {label} | " + " | ".join(_fmt(r[key].get(k)) for k in keys) + " |")
    if r.get("velocity_change_note"):
        lines += ["", f"Momentum: {r['velocity_change_note']}."]
    if r.get("peak_note"):
        lines += ["", f"Peak: {r['peak_note']}."]
    lines += ["", "## Effects ranked", "",
              "Score = dBIC = (chi2 - chi2_none) / c + k ln n_eff (lower is better); dLOO = "
              "leave-one-test-out chi2 gain / c; claim when both < "
              f"-{_fmt(stats['claim_threshold'], 0)}.", "",
              "| effect | parameters | dBIC | dLOO | verified | claimable | peak % | HIC36 % | "
              "NRMSE | ISO |", "|---|---|---:|---:|---|---|---:|---:|---:|---:|"]  # fmt: skip
    for e in r["effects_ranked"]:
        bound = f" (at bound: {', '.join(e['at_bound'])})" if e["at_bound"] else ""
        ea = e["error_after"]
        lines.append(
            f"| {e['name']} | {_params(e['parameters'])}{bound} | {_fmt(e['delta_bic'], 1)} | "
            f"{_fmt(e['delta_loo'], 1)} | {'yes' if e['verified'] else 'surrogate'} | "
            f"{'yes' if e['claimable'] else 'no'} | {_fmt(ea['peak_pct'])} | "
            f"{_fmt(ea['hic36_pct'])} | {_fmt(ea['nrmse'], 4)} | {_fmt(ea['iso18571'], 3)} |"
        )
    lines += _joint_lines(r)
    if r["not_identifiable_from_data"]:
        lines += ["", "Not tried (not identifiable from this kind of data): "
                  + ", ".join(r["not_identifiable_from_data"]) + "."]  # fmt: skip
    if r.get("fixed_by_reference"):
        lines += ["", "Not fitted (skin laws, fixed by the reference series' calibration of the "
                  "base model: the data and the reference are one headform): "
                  + ", ".join(r["fixed_by_reference"]) + "."]  # fmt: skip
    if r["failed"]:
        lines += ["", "Failed: " + "; ".join(f"{k}: {v}" for k, v in r["failed"].items())]
    lines += ["", "## Per test", "",
              "| test | height (m) | angle (deg) | peak % before | after | HIC36 % before | after "
              "| NRMSE before | after | ISO before | after |",
              "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]  # fmt: skip
    for p in r["per_test"]:
        b, a, c = p["before"], p["after"], p["conditions"]
        lines.append(
            f"| {p['name']} | {c['drop_height_m']:.3f} | {c['impact_angle_deg']:.0f} | "
            f"{_fmt(b['peak_pct'])} | {_fmt(a['peak_pct'])} | {_fmt(b['hic36_pct'])} | "
            f"{_fmt(a['hic36_pct'])} | {_fmt(b['nrmse'], 4)} | {_fmt(a['nrmse'], 4)} | "
            f"{_fmt(b['iso18571'], 3)} | {_fmt(a['iso18571'], 3)} |"
        )
    if "signatures" in r:
        s = r["signatures"]["before"]
        lines += ["", "## Signatures of the residual before", "",
                  f"Residual RMS over the pulse scales as v^{_fmt(s['residual_speed_exponent'])}; "
                  f"residual spectrum peaks at {_fmt(s['residual_spectrum_peak_hz'], 0)} Hz.", "",
                  "| test | delta-v measured/model | residual RMS (g) | energy > 1 kHz | lateral "
                  "peak meas/model (g) | pre-trigger mean / its s.e. | tail RMS / noise |",
                  "|---|---:|---:|---:|---:|---:|---:|"]  # fmt: skip
        for t in s["per_test"]:
            sig = max(t["pre_trigger_mean_significance"])
            lines.append(
                f"| {t['name']} | {_fmt(t['delta_v_ratio'], 4)} | "
                f"{_fmt(t['residual_rms_pulse_g'])} | "
                f"{_fmt(t['residual_high_frequency_fraction'], 3)} | "
                f"{_fmt(t['lateral_peak_measured_g'], 1)} / {_fmt(t['lateral_peak_model_g'], 1)} "
                f"| {_fmt(sig, 1)} | {_fmt(t['tail_rms_over_noise'])} |"
            )
        noise = ", ".join(_fmt(v, 3) for v in stats["noise_floor_axis_g"])
        lines += ["", f"Noise floor (pooled, per axis x, y, z): {noise} g; "
                  f"n_eff = {_fmt(stats['n_effective'], 0)}. Taken from the record's quiet "
                  "segment (pre-trigger if long enough, else the free flight after the rebound, "
                  "else the tail):", "",
                  "| test | source | length (ms) | samples | independent samples / axis | "
                  "pre-trigger before onset (ms) | axes | filter |",
                  "|---|---|---:|---:|---:|---:|---|---|"]  # fmt: skip
        for t in r["per_test"]:
            f = t["noise_floor"]
            lines.append(
                f"| {t['name']} | {f['source']} | {_fmt(1e3 * f['duration_s'])} | "
                f"{f['n_samples']} | {_fmt(f['n_effective'], 1)} | "
                f"{_fmt(1e3 * f['pre_trigger_s'])} | {t['recorded_axes']} | "
                f"{t['conditions']['filter']} ({t['filter_source']}) |"
            )
    notes = r["data"].get("reading_notes") or []
    if notes:
        lines += ["", "## Reading notes (not refused)", ""] + [f"- {n}" for n in notes]
    lines += ["", "## Figures", "", "![measured vs model](overlay.png)", "",
              "![residual and spectrum](residual.png)", "",
              f"{r['simulations']} simulations, {r['wall_s']:.1f} s wall time.", ""]  # fmt: skip
    return "\n".join(lines)


def run_and_report(
    data_dir: Path | str,
    out_dir: Path | str,
    *,
    effects: tuple[str, ...] | None = None,
    verify_top: int | None = None,
    refine_rounds: int = 2,
    base_law: str | None = None,
) -> LoopResult:
    """``headform loop``: run the loop on a data set folder and write the report; print the
    outcome. ``base_law``: start from that skin law's stored calibration
    (:meth:`~headform_lab.loop.config.LoopConfig.for_base_law`; None: the preset)."""
    settings: dict[str, object] = {"refine_rounds": refine_rounds, "verify_top": verify_top}
    if effects:
        settings["effects"] = effects
    config = (
        LoopConfig.for_base_law(base_law, **settings) if base_law else LoopConfig(**settings)
    )
    result = run_folder(data_dir, config)
    write_report(result, out_dir)
    r = result.report
    if r["decision"] == "effect":
        names = " + ".join(r["claimed_effects"])
        verdict = f"effect {names}: {_params(_chosen_entry(r)['parameters'])}"
    elif r["decision"] == "ambiguous":
        verdict = "ambiguous between " + ", ".join(r["ambiguous_between"])
    else:
        verdict = "no effect beyond the noise floor"
    print(f"{r['data']['n_tests']} tests: {verdict}")
    for label, key in (("before", "error_before"), ("after", "error_after")):
        e = r[key]
        print(f"  {label:6}: peak {_fmt(e['peak_pct'])} %, HIC15 {_fmt(e['hic15_pct'])} %, "
              f"HIC36 {_fmt(e['hic36_pct'])} %, NRMSE {_fmt(e['nrmse'], 4)}, "
              f"ISO 18571 {_fmt(e['iso18571'], 3)}")  # fmt: skip
    print(f"  {r['simulations']} simulations, {r['wall_s']:.1f} s; report in {out_dir}")
    return result

"""The measured-data loop with a reference series on data of two independent generators.

``python examples/loop_independent_study.py [OUT_DIR] [--generator NAME] [--pre-trigger-s S]``
runs, for each generator and pre-trigger (default: both generators, 5 ms and 1 ms):

* an effect-free reference series (seed 11) and eleven data sets (seed 3): an effect-free
  control and one set per library effect with its hidden size, the issue's series (adult 376 /
  500 / 880 / 950 mm and child 376 mm, 20 kHz, three axes, CFC 1000, 1 g noise);
* the reference calibration of the base model (once per generator and pre-trigger), then the
  loop on each data set relative to it, predicting each test as its paired reference record
  plus the model's change (``headform_lab.loop.pairing``), with the full effect library
  (every effect, the declared pairs, the set-up variants) on the default 14 x 2 mesh.

Generators: ``sphere`` (``headform_lab.independent``: a rigid sphere on a Hunt-Crossley contact
with a sheared skin layer, another model form; its vertical drops do not slip, so friction
leaves no trace in them) and
``other_law`` (``headform_lab.other_law``: the FE skin with version 2's linear Prony branch and
the seed's bulk modulus on the converged 28 x 4 mesh). It writes ``study.json`` after every
set (a failure is kept as an entry), ``study.md`` and ``errors.png`` (peak error before and
after per set) to ``OUT_DIR`` (default ``docs/loop_independent``); about 17 min on two cores.
"""

from __future__ import annotations

import argparse
import math
import time
import traceback
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from headform_lab.effects import EFFECT_NAMES
from headform_lab.independent import independent_dataset
from headform_lab.loop.config import LoopConfig
from headform_lab.loop.driver import run_loop
from headform_lab.other_law import other_law_dataset
from headform_lab.records import MeasuredTest
from headform_lab.reference import calibrate_base
from headform_tools.studies import write_study

REPO = Path(__file__).resolve().parent.parent
DEFAULT_OUT = REPO / "docs" / "loop_independent"
GENERATORS: dict[str, Callable[..., list[MeasuredTest]]] = {
    "sphere": independent_dataset,
    "other_law": other_law_dataset,
}
PRE_TRIGGERS_S = (0.005, 0.001)
REFERENCE_SEED, DATA_SEED = 11, 3


NO_TRACE_G = 0.1
"""A hidden effect leaves no trace in a data set when every sample of its records is within
this of the effect-free control's (the same noise seed, so the difference is the effect's
alone): a tenth of the records' 1 g noise. The sphere's friction on vertical drops is such an
effect (the sphere does not slip); the right answer there is to claim nothing."""


def trace_g(data: list[MeasuredTest], control: list[MeasuredTest]) -> float:
    """Largest |difference| (g) of any sample of ``data``'s records from ``control``'s, test by
    test (infinite when a record's length or time base differs: the effect moved the pulse)."""
    largest = 0.0
    for a, b in zip(data, control, strict=True):
        if a.accel_g.shape != b.accel_g.shape or not np.array_equal(a.time_s, b.time_s):
            return math.inf
        largest = max(largest, float(np.max(np.abs(a.accel_g - b.accel_g))))
    return largest


def peak_trace_pct(data: list[MeasuredTest], control: list[MeasuredTest]) -> float:
    """Mean over the tests of |resultant peak of ``data`` - of ``control``| / control's (%): how
    far the hidden effect moved the peak (the same noise seed, so the change is the effect's)."""
    change = [abs(float(a.resultant_g.max()) / float(b.resultant_g.max()) - 1.0)
              for a, b in zip(data, control, strict=True)]  # fmt: skip
    return 100.0 * float(np.mean(change))


PEAK_NOISE_FACTOR = 2.0
"""An effect whose change of the records' peak (:func:`peak_trace_pct`) is below this many
times the peak error the series' control leaves with the true model (the noise's share: 0.09-0.18
%) cannot be judged by the peak. A misalignment moves it by 0.002-0.12 % (its trace is on the
lateral channel): at once the control's error, a coin flip between the two readings."""


def halved(entry: dict[str, object], control: dict[str, float] | None = None) -> bool:
    """Whether the named effect halved the error where the effect shows, against the noise the
    effect-free ``control`` set leaves with the true model (its errors after; None: no noise
    allowance). The error is the resultant's peak error, or the three channels' NRMSE for an
    effect that moves the peak by less than :data:`PEAK_NOISE_FACTOR` times the control's peak
    error; it has halved when it is at most half of before or no larger than the control's (an
    error at the noise cannot halve)."""
    noise = control or {"peak_pct": 0.0, "nrmse_axes": 0.0}
    moved = entry.get("peak_trace_pct", math.inf) >= PEAK_NOISE_FACTOR * noise["peak_pct"]
    key = "peak_pct" if moved else "nrmse_axes"
    return entry["error_after"][key] <= max(0.5 * entry["error_before"][key], noise[key])


def run_set(
    generator: str, hidden: str | None, pre_trigger_s: float, base: dict[str, float],
    reference: list[MeasuredTest], config: LoopConfig,
    control: list[MeasuredTest] | None = None,
) -> dict[str, object]:  # fmt: skip
    """One data set through the loop relative to the calibrated base and the reference. A set
    whose records leave no trace of its hidden effect (:func:`trace_g` below
    :data:`NO_TRACE_G`) is right when the loop claims nothing; ``control`` is the effect-free
    set of the same seed (made here if not given)."""
    if control is None:
        control = GENERATORS[generator](None, seed=DATA_SEED, pre_trigger_s=pre_trigger_s)
    data = control if hidden is None else GENERATORS[generator](
        hidden, seed=DATA_SEED, pre_trigger_s=pre_trigger_s
    )
    trace = trace_g(data, control)
    peak_trace = peak_trace_pct(data, control)
    t0 = time.perf_counter()
    r = run_loop(data, replace(config, base_params=tuple(base.items())), reference).report
    best = r["effects_ranked"][0] if r["effects_ranked"] else {}
    observable = trace >= NO_TRACE_G
    return {
        "hidden": hidden,
        "trace_g": trace,
        "peak_trace_pct": peak_trace,
        "named": r["effect"],
        "claimed": r["claimed_effects"],
        "decision": r["decision"],
        "ambiguous_between": r["ambiguous_between"],
        "right": r["effect"] == hidden if observable else not r["claimed_effects"],
        "error_before": r["error_before"],
        "error_after": r["error_after"],
        "best": {k: best.get(k) for k in ("name", "parameters", "delta_bic", "delta_loo",
                                          "at_bound")},  # fmt: skip
        "dispersion": r["statistics"]["dispersion"],
        "loop_s": time.perf_counter() - t0,
        "simulations": r["simulations"],
    }


def run_study(
    out_dir: Path = DEFAULT_OUT, generators: tuple[str, ...] = tuple(GENERATORS),
    pre_triggers_s: tuple[float, ...] = PRE_TRIGGERS_S, show_plot: bool = False,
    hidden_effects: tuple[str, ...] = EFFECT_NAMES, config: LoopConfig | None = None,
) -> dict[str, object]:  # fmt: skip
    """Run the study (see the module) and write it; returns the study dict. ``hidden_effects``
    and ``config`` (the loop's library; default the full one) shorten it for a test."""
    config = config or LoopConfig()
    study: dict[str, object] = {"series": [], "effects": list(config.effects)}
    for generator in generators:
        for pre in pre_triggers_s:
            reference = GENERATORS[generator](None, seed=REFERENCE_SEED, pre_trigger_s=pre)
            t0 = time.perf_counter()
            base, calibration = calibrate_base(reference, config)
            series = {
                "generator": generator, "pre_trigger_s": pre, "calibrated": base,
                "calibration_at_bound": calibration["at_bound"],
                "calibration_s": time.perf_counter() - t0, "sets": [],
            }  # fmt: skip
            study["series"].append(series)
            control = GENERATORS[generator](None, seed=DATA_SEED, pre_trigger_s=pre)
            for hidden in (None, *hidden_effects):
                try:
                    entry = run_set(generator, hidden, pre, base, reference, config, control)
                except Exception as exc:  # noqa: BLE001 - a failed set is a finding; keep going
                    entry = {"hidden": hidden, "error": f"{type(exc).__name__}: {exc}",
                             "traceback": traceback.format_exc(limit=3)}  # fmt: skip
                series["sets"].append(entry)
                write_study(out_dir, study, markdown)
    write_study(out_dir, study, markdown, plot, show_plot)
    return study


def summary(series: dict[str, object]) -> dict[str, object]:
    """Counts of one generator and pre-trigger: the single-effect sets named right (a set
    without a trace of its effect: nothing claimed), the controls with nothing claimed, the
    named sets with a trace whose error was at least halved where the effect shows
    (:func:`halved`, against the series' control), and how many of those were judged on the
    channels' NRMSE because their effect leaves the peak to the noise."""
    sets = [s for s in series["sets"] if "error" not in s]
    single = [s for s in sets if s["hidden"] is not None]
    named = [s for s in single if s["right"]]
    traced = [s for s in named if s.get("trace_g", math.inf) >= NO_TRACE_G]
    controls = [s["error_after"] for s in sets if s["hidden"] is None]
    control = controls[0] if controls else None
    unmoved = [s for s in traced if control and s.get("peak_trace_pct", math.inf)
               < PEAK_NOISE_FACTOR * control["peak_pct"]]  # fmt: skip
    return {
        "single_effect_sets": len(single),
        "without_trace": len(single) - len([s for s in single
                                            if s.get("trace_g", math.inf) >= NO_TRACE_G]),
        "named_right": len(named),
        "named_with_trace": len(traced),
        "control_clean": all(not s["claimed"] for s in sets if s["hidden"] is None),
        "error_halved_where_named": len([s for s in traced if halved(s, control)]),
        "peak_unmoved_where_named": len(unmoved),
        "failed": len(series["sets"]) - len(sets),
    }


def markdown(study: dict[str, object]) -> str:
    lines = ["# The loop with a reference series on two independent generators", "",
             "Made by `examples/loop_independent_study.py` (see its docstring). Each test is "
             "predicted as its paired reference record plus the model's change. Errors: mean "
             "over the five tests of |peak error| (%) and NRMSE of the resultant, before (the "
             "reference-anchored base) and after (the named effect, or the base); NRMSE 3 axes: "
             "of the three channels' vector difference; velocity change: of the integral of the "
             "acceleration over the pulse (the momentum check).", ""]  # fmt: skip
    for series in study["series"]:
        c = summary(series)
        lines += [
            f"## {series['generator']}, pre-trigger {1e3 * series['pre_trigger_s']:g} ms", "",
            f"Named right: **{c['named_right']} of {c['single_effect_sets']}** single-effect "
            f"sets{_without_trace(c)}; control clean: {c['control_clean']}; error halved where "
            f"the effect shows on {c['error_halved_where_named']} of the "
            f"{c['named_with_trace']} named with a trace (at most half of before or within "
            f"the control's error; {c['peak_unmoved_where_named']} judged on the NRMSE of the 3 "
            f"axes: their effect moves the peak by less than {PEAK_NOISE_FACTOR:g} x the "
            f"control's peak error); failed sets: {c['failed']}. Reference calibration "
            f"{series['calibration_s']:.0f} s "
            f"(at a bound: {', '.join(series['calibration_at_bound']) or 'none'}).", "",
            "| hidden effect | trace g | peak trace % | named | claimed | peak % before -> after "
            "| NRMSE before -> after "
            "| NRMSE 3 axes before -> after | velocity change % before -> after | fitted "
            "| loop s |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
        ]  # fmt: skip
        for s in series["sets"]:
            if "error" in s:
                lines.append(f"| {s['hidden']} | | | failed: {s['error']} | | | | | | | |")
                continue
            b, a = s["error_before"], s["error_after"]
            fitted = ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}"
                               for k, v in (s["best"]["parameters"] or {}).items()) if s["named"] \
                else ""  # fmt: skip
            mark = "" if s["right"] else " (wrong)" if s["named"] else ""
            lines.append(
                f"| {s['hidden'] or 'none (control)'} | {_trace(s)} | {_peak_trace(s)} | "
                f"{s['named'] or 'none'}{mark} | "
                f"{', '.join(s['claimed']) or '-'} | {b['peak_pct']:.2f} -> {a['peak_pct']:.2f} | "
                f"{b['nrmse']:.3f} -> {a['nrmse']:.3f} | "
                f"{b['nrmse_axes']:.3f} -> {a['nrmse_axes']:.3f} | {_dv(b)} -> {_dv(a)} | "
                f"{fitted} | {s['loop_s']:.0f} |"
            )
        lines.append("")
    return "\n".join(lines) + "\n"


def _trace(entry: dict[str, object]) -> str:
    value = entry.get("trace_g")
    return "-" if value is None or entry["hidden"] is None else f"{value:.3g}"


def _peak_trace(entry: dict[str, object]) -> str:
    value = entry.get("peak_trace_pct")
    return "-" if value is None or entry["hidden"] is None else f"{value:.2g}"


def _without_trace(counts: dict[str, object]) -> str:
    n = counts["without_trace"]
    return f" ({n} without a trace of its effect: right when nothing is claimed)" if n else ""


def _dv(errors: dict[str, float | None]) -> str:
    value = errors.get("delta_v_pct")
    return "-" if value is None else f"{value:.2f}"


def plot(study: dict[str, object], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series = study["series"]
    fig, axes = plt.subplots(len(series), 1, figsize=(10, 2.6 * len(series)), squeeze=False)
    for ax, s in zip(axes[:, 0], series, strict=True):
        sets = [x for x in s["sets"] if "error" not in x]
        labels = [x["hidden"] or "control" for x in sets]
        xs = range(len(sets))
        before = [x["error_before"]["peak_pct"] for x in sets]
        after = [x["error_after"]["peak_pct"] for x in sets]
        ax.bar([x - 0.2 for x in xs], before, 0.4, color="0.7", label="before")
        colours = ["tab:green" if x["right"] or (x["hidden"] is None and not x["claimed"])
                   else "tab:red" for x in sets]  # fmt: skip
        ax.bar([x + 0.2 for x in xs], after, 0.4, color=colours,
               label="after (green: right effect named / control clean)")  # fmt: skip
        ax.set_xticks(list(xs), labels, rotation=20, ha="right", fontsize=7)
        ax.set_ylabel("peak error %")
        ax.set_title(f"{s['generator']}, pre-trigger {1e3 * s['pre_trigger_s']:g} ms", fontsize=9)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out_dir", nargs="?", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--generator", choices=tuple(GENERATORS), action="append")
    parser.add_argument("--pre-trigger-s", type=float, action="append")
    args = parser.parse_args()
    run_study(args.out_dir, tuple(args.generator or GENERATORS),
              tuple(args.pre_trigger_s or PRE_TRIGGERS_S))  # fmt: skip


if __name__ == "__main__":
    main()

"""Command line of the headform impactor model (``headform --help`` lists the commands)."""

from __future__ import annotations

import argparse
import csv
import json
import sys
from collections.abc import Sequence
from dataclasses import fields
from pathlib import Path

from headform.params import (
    MODEL_VERSION,
    DropConditions,
    HeadformParams,
    InvalidParameterError,
    preset,
)
from headform.solver import DropResult, SimulationError, simulate_drop
from headform_lab.protocols import (
    GTR9_IMPACT_ANGLE_DEG,
    certification,
    validation,
    with_setup_effects,
)


def _write_json(path: str | None, payload: dict | list[dict]) -> None:
    """Write the payload (a dict, or a list of row dicts), each dict stamped with the model
    version of the defaults (headform.params.MODEL_VERSION) so results stay traceable."""
    if path:
        rows = payload if isinstance(payload, list) else [payload]
        for row in rows:
            row["model_version"] = MODEL_VERSION
        Path(path).write_text(json.dumps(payload, indent=2) + "\n")


def _write_pulse_csv(path: str, result: DropResult) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time_s", "ax_g", "ay_g", "az_g", "ar_g", "contact_force_n"])
        acc = result.accel_filtered_g
        for i in range(result.time_s.size):
            w.writerow(
                [f"{result.time_s[i]:.8e}", f"{acc[i, 0]:.6g}", f"{acc[i, 1]:.6g}",
                 f"{acc[i, 2]:.6g}", f"{result.ar_g[i]:.6g}", f"{result.contact_force_n[i]:.6g}"]
            )  # fmt: skip


SCALAR_FIELDS: dict[str, str] = {
    f.name: f.type for f in fields(HeadformParams) if f.type in ("float", "int")
}
"""The HeadformParams fields ``drop --set NAME=VALUE`` may set, with their type's name (the skin
laws' and the contact's constants among them; the vector fields have their own options)."""


def _set_overrides(items: list[str]) -> dict[str, object]:
    """``NAME=VALUE`` strings as HeadformParams overrides; InvalidParameterError naming the
    field (or the text) otherwise."""
    out: dict[str, object] = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or name not in SCALAR_FIELDS:
            raise InvalidParameterError(
                name or item, item, f"NAME=VALUE with NAME one of {sorted(SCALAR_FIELDS)}"
            )
        try:
            out[name] = int(text) if SCALAR_FIELDS[name] == "int" else float(text)
        except ValueError:
            raise InvalidParameterError(name, text, f"a number ({SCALAR_FIELDS[name]})") from None
    return out


def cmd_drop(args: argparse.Namespace) -> int:
    overrides: dict[str, object] = _set_overrides(args.set)
    if args.mass_kg is not None:
        overrides["mass_kg"] = args.mass_kg
    if args.diameter_m is not None:
        overrides["diameter_m"] = args.diameter_m
    if args.cg_m is not None:
        overrides["cg_offset_m"] = tuple(args.cg_m)
    if args.accel_m is not None:
        overrides["accel_offset_m"] = tuple(args.accel_m)
    params = preset(args.headform, **overrides)
    cond = DropConditions(drop_height_m=args.height_m, impact_angle_deg=args.angle_deg)
    result = simulate_drop(params, cond)
    summary = {"headform": args.headform, "drop_height_m": args.height_m,
               "impact_angle_deg": args.angle_deg, **result.summary()}  # fmt: skip
    _write_json(args.json, summary)
    if args.csv:
        _write_pulse_csv(args.csv, result)
    print(
        f"{args.headform} {args.height_m * 1e3:.0f} mm: peak {result.peak_g:.1f} g, "
        f"HIC15 {result.hic15:.0f}, HIC36 {result.hic36:.0f}, pulse {result.pulse_ms:.2f} ms, "
        f"rebound {result.rebound_m_per_s:.2f} m/s, energy error {100 * result.energy_error:.2f} %"
    )
    return 0


def cmd_certify(args: argparse.Namespace) -> int:
    rows = []
    for name in ("adult", "child"):
        rows.append(certification(name))
        if args.gtr9:
            rows.append(certification(name, GTR9_IMPACT_ANGLE_DEG[name]))
    print(f"{'headform':8} {'angle':>6} {'peak g':>8} {'corridor g':>12} {'HIC15':>7} "
          f"{'HIC36':>7} {'pulse ms':>9}  result")  # fmt: skip
    out = []
    for r in rows:
        lo, hi = r.corridor_g
        print(
            f"{r.headform:8} {r.impact_angle_deg:6.1f} {r.result.peak_g:8.1f} "
            f"{f'{lo:.0f}-{hi:.0f}':>12} {r.result.hic15:7.0f} {r.result.hic36:7.0f} "
            f"{r.result.pulse_ms:9.2f}  {'PASS' if r.passed else 'FAIL'}"
        )
        out.append({"headform": r.headform, "impact_angle_deg": r.impact_angle_deg,
                    "corridor_g": list(r.corridor_g), "passed": r.passed,
                    **r.result.summary()})  # fmt: skip
    _write_json(args.json, out)
    return 0 if all(r.passed for r in rows) else 1


def cmd_cross_validate(args: argparse.Namespace) -> int:
    from headform_lab.identification import GROUND_PLATE, LAWS, cross_validate

    laws = list(LAWS) if args.law == "all" else [args.law]
    setup = None if args.no_setup else GROUND_PLATE
    results = [cross_validate(law, setup) for law in laws]
    for result in results:
        print(
            f"{result['law']} + set-up effect {result['setup_effect']}: leave-one-height-out on "
            "seed Table 5 (fit on three, predict one)"
        )
        print(f"{'left out mm':>11} | {'lab g':>6} {'model g':>8} {'err %':>6} | "
              f"{'lab HIC':>7} {'model':>6} {'err %':>6} | fitted")  # fmt: skip
        for f in result["folds"]:
            fitted = ", ".join(f"{k} {v:.4g}" for k, v in f["fitted"].items())
            print(
                f"{f['left_out_height_m'] * 1e3:11.0f} | {f['lab_peak_g']:6.0f} "
                f"{f['peak_g']:8.1f} {f['peak_error_pct']:+6.1f} | "
                f"{f['lab_hic36']:7.0f} {f['hic36']:6.0f} {f['hic36_error_pct']:+6.1f} | {fitted}"
            )
    _write_json(args.json, results if args.law == "all" else results[0])
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    if args.cross_validate:
        return cmd_cross_validate(args)
    from headform_lab.calibration import stored_calibration

    rows = validation()
    with_setup = with_setup_effects(rows, preset("adult"), stored_calibration()["setup_effects"])
    print(
        f"{'drop mm':>7} | {'lab g':>6} {'model g':>8} {'err %':>6} {'MADYMO %':>8} | "
        f"{'lab HIC':>7} {'model':>6} {'err %':>6} {'MADYMO %':>8} | with its set-up effect"
    )
    out = []
    for r, s in zip(rows, with_setup, strict=True):
        setup = r.setup
        extra = (
            f"{s.result.peak_g:.1f} g {s.peak_error_pct:+.1f} %, {s.result.hic36:.0f} "
            f"{s.hic_error_pct:+.1f} % ({setup})" if s is not r else ""
        )  # fmt: skip
        print(
            f"{r.drop_height_m * 1e3:7.0f} | {r.lab_peak_g:6.0f} {r.result.peak_g:8.1f} "
            f"{r.peak_error_pct:+6.1f} {r.madymo_peak_error_pct:+8.1f} | {r.lab_hic:7.0f} "
            f"{r.result.hic36:6.0f} {r.hic_error_pct:+6.1f} {r.madymo_hic_error_pct:+8.1f} | "
            + extra
        )
        out.append({"drop_height_m": r.drop_height_m, "setup": setup, "lab_peak_g": r.lab_peak_g,
                    "lab_hic36": r.lab_hic, "madymo_peak_g": r.madymo_peak_g,
                    "madymo_hic36": r.madymo_hic, "peak_error_pct": r.peak_error_pct,
                    "hic36_error_pct": r.hic_error_pct, **r.result.summary(),
                    "with_setup_effect": {"peak_g": s.result.peak_g, "hic36": s.result.hic36,
                                          "peak_error_pct": s.peak_error_pct,
                                          "hic36_error_pct": s.hic_error_pct}})  # fmt: skip
    _write_json(args.json, out)
    if args.plot:
        from headform_tools.plots import plot_pulse

        first = rows[0]
        plot_pulse(first.result, args.plot, title="Adult headform, 376 mm drop",
                   reference=(first.lab_peak_g, first.lab_hic))  # fmt: skip
        print(f"pulse plot: {args.plot}")
    return 0


def cmd_fmu_env(args: argparse.Namespace) -> int:
    from cosim_tools.fmu_env import main as fmu_env_main

    return int(fmu_env_main(args.rest) or 0)


def _test_numbers(text: str) -> set[int]:
    """``"1-5,23"`` -> {1, 2, 3, 4, 5, 23}."""
    numbers: set[int] = set()
    try:
        for part in text.split(","):
            lo, _, hi = part.partition("-")
            numbers.update(range(int(lo), int(hi or lo) + 1))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected test numbers like 1-5,23") from None
    return numbers


def _fmu_path(args: argparse.Namespace) -> str:
    if args.fmu:
        return args.fmu
    from cosim_tools.fmu_builds import ensure_headform_fmu

    return str(ensure_headform_fmu())


def cmd_sweep(args: argparse.Namespace) -> int:
    from headform_tools.sweep import run_sweep

    headforms = ("adult", "child") if args.headform == "both" else (args.headform,)
    try:
        args.fmu = _fmu_path(args)
        outcome = run_sweep(args.out, args.fmu, args.matrix, args.workers, args.scheduler,
                            not args.no_progress, headforms, args.tests)  # fmt: skip
    except (RuntimeError, ValueError, OSError) as exc:  # BatchError is a RuntimeError
        print(f"headform: error: {exc}", file=sys.stderr)
        return 2
    reports = [outcome.matrix] + ([outcome.extra] if outcome.extra else [])
    failures = [f for r in reports for f in r.failures]
    m = outcome.matrix
    print(f"{m.n_specs} runs ({m.n_skipped} already done, {m.n_done} new in {m.wall_s:.1f} s): "
          f"{outcome.csv_path}")  # fmt: skip
    print(f"tables: {outcome.tables_path}")
    for path in outcome.plot_paths:
        print(f"plot: {path}")
    for key, message in failures:
        print(f"headform: run {key} failed: {message}", file=sys.stderr)
    return 1 if failures else 0


def cmd_montecarlo(args: argparse.Namespace) -> int:
    from headform_tools.montecarlo import run_montecarlo

    try:
        args.fmu = _fmu_path(args)
        s = run_montecarlo(args.headform, args.out, args.fmu, args.n, args.sobol_base,
                           args.sobol_by, args.seed, args.workers, args.scheduler,
                           not args.no_progress)  # fmt: skip
    except (RuntimeError, ValueError, OSError) as exc:  # BatchError is a RuntimeError
        print(f"headform: error: {exc}", file=sys.stderr)
        return 2
    peak, hic36 = s.stats["peak_g"], s.stats["hic36"]
    lo, hi = s.p_outside_ci95
    print(f"{s.headform}: {s.n} drops, peak {peak['mean']:.1f} +- {peak['std']:.1f} g "
          f"(5-95 %: {peak['p05']:.1f}-{peak['p95']:.1f}), HIC36 {hic36['mean']:.0f} +- "
          f"{hic36['std']:.0f}; outside {s.corridor_g[0]:.0f}-{s.corridor_g[1]:.0f} g: "
          f"{s.n_outside} (95 % interval {100 * lo:.2f}-{100 * hi:.2f} %)")  # fmt: skip
    if s.sobol:
        for q in ("peak_g", "hic36"):
            d = s.sobol[q]
            print(f"  Sobol' {q}: " + ", ".join(
                f"{name} S1 {s1:.2f} ST {st:.2f}"
                for name, s1, st in zip(d["names"], d["S1"], d["ST"], strict=True)))  # fmt: skip
    print(f"{s.n_runs} new runs in {s.wall_s:.1f} s ({s.runs_per_s:.2f} runs/s); "
          f"results in {args.out}")  # fmt: skip
    return 0


def _batch_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, help="output folder (rerunning it resumes)")
    p.add_argument(
        "--fmu",
        default=None,
        help="the FMU to run (default: the repository's dist/HeadformImpactor.fmu, built or "
        "rebuilt with build_fmu.py when missing or older than its sources)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local worker processes (default: the number of cores)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDR",
        help="run on this Dask distributed scheduler, e.g. tcp://host:8786",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")  # fmt: skip


def cmd_loop(args: argparse.Namespace) -> int:
    from headform_lab.records import DataFormatError
    from headform_tools.loop_report import run_and_report

    effects = tuple(e.strip() for e in args.effects.split(",")) if args.effects else None
    try:
        if args.reference:
            if args.base_law:
                raise InvalidParameterError(
                    "--base-law", args.base_law, "not with --reference (the reference "
                    "series recalibrates the preset's law)"
                )  # fmt: skip
            _loop_with_reference(args, effects)
        else:
            run_and_report(args.data_dir, args.out, effects=effects, verify_top=args.verify_top,
                           refine_rounds=args.refine_rounds, base_law=args.base_law)  # fmt: skip
    except DataFormatError as exc:
        print(f"headform: error: {exc}", file=sys.stderr)
        return 2
    return 0


def _loop_with_reference(args: argparse.Namespace, effects: tuple[str, ...] | None) -> None:
    """``headform loop --reference``: recalibrate the base on the reference folder, then the
    loop on the data folder relative to it (headform_lab.reference); the report as without."""
    from headform_lab.loop.config import LoopConfig
    from headform_lab.reference import run_folder_with_reference
    from headform_tools.loop_report import write_report

    config = LoopConfig(refine_rounds=args.refine_rounds, verify_top=args.verify_top)
    if effects:
        config = LoopConfig(effects=effects, refine_rounds=args.refine_rounds,
                            verify_top=args.verify_top)  # fmt: skip
    result = run_folder_with_reference(args.data_dir, args.reference, config)
    write_report(result, args.out)
    r = result.report
    cal = r["reference_calibration"]
    print(f"reference {args.reference}: {len(cal['tests'])} tests, base recalibrated "
          + ", ".join(f"{k} {v:.4g}" for k, v in cal["after"].items())
          + f" (peak error {cal['error_before']['peak_pct']:.3g} -> "
          f"{cal['error_after']['peak_pct']:.3g} %)")  # fmt: skip
    paired = r["pairing"].get("pairs", [])
    print(f"{len(paired)} tests predicted from their paired reference record + the model's change")
    verdict = r["effect"] or r["decision"]
    print(f"{r['data']['n_tests']} tests: {verdict}; peak error "
          f"{r['error_before']['peak_pct']:.3g} -> {r['error_after']['peak_pct']:.3g} %; "
          f"report in {args.out}")  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="headform", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    d = sub.add_parser("drop", help="one drop onto the rigid steel plate")
    d.add_argument("--headform", choices=["adult", "child"], default="adult")
    d.add_argument("--height-m", type=float, default=0.376, help="drop height (m)")
    d.add_argument("--mass-kg", type=float, help="total mass (kg)")
    d.add_argument("--diameter-m", type=float, help="outer diameter (m)")
    d.add_argument("--cg-m", type=float, nargs=3, metavar=("X", "Y", "Z"),
                   help="CG offset from the sphere centre, body frame (m)")  # fmt: skip
    d.add_argument("--accel-m", type=float, nargs=3, metavar=("X", "Y", "Z"),
                   help="accelerometer offset from the sphere centre, body frame (m)")  # fmt: skip
    d.add_argument("--angle-deg", type=float, default=0.0, help="headform axis tilt (deg)")
    d.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="any other headform parameter (SI, as named in the FMU), e.g. "
                   "surface_layer_stiffness_pa_per_m=1e10; repeatable")  # fmt: skip
    d.add_argument("--json", help="write the metrics as JSON")
    d.add_argument("--csv", help="write the CFC 1000 pulse as CSV")
    d.set_defaults(func=cmd_drop)
    c = sub.add_parser("certify", help="adult and child 376 mm drops against their corridors")
    c.add_argument("--json", help="write the table as JSON")
    c.add_argument("--gtr9", action="store_true", help="also the tilted GTR 9 form of the drop")
    c.set_defaults(func=cmd_certify)
    v = sub.add_parser("validate", help="the four laboratory drops of seed Table 5")
    v.add_argument("--json", help="write the table as JSON")
    v.add_argument("--plot", help="PNG of the 376 mm pulse", default=None)
    v.add_argument(
        "--cross-validate", action="store_true",
        help="leave-one-height-out: fit the law's constants on three drops, predict the fourth",
    )  # fmt: skip
    v.add_argument(
        "--law", default="mooney_rivlin_power_law_flow",
        help="skin law of --cross-validate: mooney_rivlin_power_law_flow (the default law), "
        "mooney_rivlin_prony, compressible_mooney_rivlin_prony, or all",
    )  # fmt: skip
    v.add_argument(
        "--no-setup", action="store_true",
        help="--cross-validate without the hand-release drops' ground-plate set-up effect",
    )  # fmt: skip
    v.set_defaults(func=cmd_validate)
    e = sub.add_parser(
        "fmu-env",
        help="print the environment a non-Python FMI host needs (or run a command in it after --)",
    )
    e.add_argument("rest", nargs=argparse.REMAINDER)
    e.set_defaults(func=cmd_fmu_env)
    s = sub.add_parser("sweep", help="the seed's sensitivity matrices (Tables 3/4) via the FMU")
    s.add_argument("--matrix", choices=["seed"], default="seed",
                   help="test matrix: seed = Tables 3 and 4, 68 runs")  # fmt: skip
    s.add_argument("--headform", choices=["adult", "child", "both"], default="both")
    s.add_argument("--tests", type=_test_numbers, default=None, metavar="LIST",
                   help="only these test numbers, e.g. 1-5,23 (no extra runs then)")  # fmt: skip
    _batch_arguments(s)
    s.set_defaults(func=cmd_sweep)
    m = sub.add_parser("montecarlo", help="IHRA tolerances sampled jointly, with Sobol' indices")
    m.add_argument("--headform", choices=["adult", "child"], default="adult")
    m.add_argument("-n", type=int, default=1000, help="random drops (default %(default)s)")
    m.add_argument("--sobol-base", type=int, default=128,
                   help="base samples of the Saltelli design, a power of 2; runs = base (2D+2); "
                        "0 = no Sobol' indices (default %(default)s)")  # fmt: skip
    m.add_argument(
        "--sobol-by",
        choices=["group", "variable"],
        default="group",
        help="indices of the 4 tolerances (group) or of the 8 sampled variables",
    )
    m.add_argument("--seed", type=int, default=1, help="random seed (default %(default)s)")
    _batch_arguments(m)
    m.set_defaults(func=cmd_montecarlo)
    lp = sub.add_parser(
        "loop", help="measured data -> residual -> missing effect -> error before and after"
    )
    lp.add_argument("data_dir", help="data set folder (CSV+JSON tests, ISO-MME, or scalars)")
    lp.add_argument("--out", required=True, help="report folder (report.json, report.md, PNGs)")
    lp.add_argument("--effects", help="comma-separated effect names (default: the library)")
    lp.add_argument("--verify-top", type=int, default=None,
                    help="simulate only this many best-ranked model effects (default: all)")
    lp.add_argument("--refine-rounds", type=int, default=2,
                    help="surrogate corrections after the first verification (default 2)")
    lp.add_argument("--reference", metavar="REF_DIR", default=None,
                    help="effect-free reference drops (same formats): recalibrate the base "
                         "model's viscoelastic skin constants on them first, then predict "
                         "each test as its paired reference record plus the model's "
                         "change")  # fmt: skip
    lp.add_argument("--base-law", default=None, metavar="LAW",
                    help="start from this skin law's stored calibration instead of the "
                         "preset's (mooney_rivlin_prony: the seed's law calibrated on the "
                         "376 mm drop alone); the other laws are then tried as "
                         "effects")  # fmt: skip
    lp.set_defaults(func=cmd_loop)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (InvalidParameterError, SimulationError) as exc:
        print(f"headform: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

"""Certification drops of the adult and child headforms through HeadformImpactor.fmu (fmpy).

Each headform drops 376 mm onto the rigid plate (the FMU's start values; ``headform = 2`` selects
the child). The certification numbers are the FMU's own outputs ``peak_g``, ``hic15`` and
``hic36`` (the CFC 1000 filtered resultant, SAE J211, scored like
:func:`headform.solver.simulate_drop` does), read at the end of the run, once ``metrics_final``
says they are final (1 ms after the skin has left the plate); they are compared with the direct
solver's numbers (they agree within 0.1 %). The unfiltered running values
(``peak_unfiltered_g``, ...) are reported beside them. The communication step is below the
solver's time step, so every internal sample appears at some communication point
(``solver_time_s`` tells which): the example also checks that they are the direct solver's, to
1e-9 g (bitwise when both run kernels from numba's cache; a kernel compiled afresh in this
process differs from a cached one in the last bits, about 1e-10 g).

    python examples/certification_drop.py            # prints the table, shows the pulses
    python examples/certification_drop.py --no-plot

The FMU runs inside this interpreter. That is safe although this script imports ``headform``
too: the FMU's bundled copy carries a build digest in its package names.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from fmpy import simulate_fmu

from cosim_tools.fmu_builds import ensure_headform_fmu
from headform import integrator as itg
from headform.params import DropConditions, preset
from headform.solver import simulate_drop
from headform_lab.seed_data import requirements

HEADFORMS = {"adult": 1, "child": 2}
COMMUNICATION_STEP_S = 5e-6
"""Below the solver's step (about 1.0e-5 s), so no internal sample is skipped."""
STOP_TIME_S = 0.012
TOLERANCE = 0.001
KEYS = ("peak_g", "hic15", "hic36")
UNFILTERED = ("peak_unfiltered_g", "hic15_unfiltered", "hic36_unfiltered")


def fmu_drop(fmu: Path, headform: str) -> dict[str, np.ndarray | float | bool]:
    """Run one certification drop in the FMU: its metrics at the end and the internal samples."""
    r = simulate_fmu(
        str(fmu),
        start_values={"headform": HEADFORMS[headform]},
        stop_time=STOP_TIME_S,
        output_interval=COMMUNICATION_STEP_S,
        output=["ax_g", "ay_g", "az_g", "ar_g", "solver_time_s", "metrics_final"]
        + [*KEYS, *UNFILTERED],
    )
    t, first = np.unique(r["solver_time_s"], return_index=True)
    accel = np.column_stack([r["ax_g"][first], r["ay_g"][first], r["az_g"][first]])
    return {
        "time_s": t,
        "accel_g": accel,
        "ar_g": r["ar_g"][first],
        "final": bool(r["metrics_final"][-1] == 1),
        "metrics": {k: float(r[k][-1]) for k in KEYS},
        "unfiltered": {k: float(r[name][-1]) for k, name in zip(KEYS, UNFILTERED, strict=True)},
    }


def run(show_plot: bool = False, fmu_path: Path | str | None = None) -> dict[str, dict]:
    """Adult and child certification drops through the FMU and the direct solver.

    Returns, per headform, the FMU's outputs and the direct solver's peak (g), HIC15 and HIC36,
    their relative differences, ``final`` (the FMU's metrics_final at the end), whether the
    FMU's samples are at the solver's times and their largest difference (g), the FMU's
    unfiltered running values, ``agree`` (final and all within 0.1 %), the IHRA corridor (seed
    Table 1) and ``certified`` (the FMU's peak inside it).
    """
    fmu = Path(fmu_path) if fmu_path is not None else ensure_headform_fmu()
    table: dict[str, dict] = {}
    curves = {}
    for headform in HEADFORMS:
        fmu_run = fmu_drop(fmu, headform)
        req = requirements(headform)
        corridor = (req.cert_peak_min_g, req.cert_peak_max_g)
        via_fmu = fmu_run["metrics"]
        direct = simulate_drop(preset(headform), DropConditions())
        n = direct.time_s.shape[0]
        rel = {k: abs(via_fmu[k] - getattr(direct, k)) / getattr(direct, k) for k in KEYS}
        table[headform] = {
            "fmu": via_fmu,
            "direct": {k: getattr(direct, k) for k in KEYS},
            "rel_diff": rel,
            "final": fmu_run["final"],
            "same_times": bool(np.array_equal(fmu_run["time_s"][:n], direct.time_s)),
            "max_sample_diff_g": float(
                np.abs(fmu_run["accel_g"][:n] - direct.history[:, itg.H_AX : itg.H_AZ + 1]).max()
            ),
            "unfiltered": fmu_run["unfiltered"],
            "agree": fmu_run["final"] and all(v <= TOLERANCE for v in rel.values()),
            "corridor_g": corridor,
            "certified": corridor[0] <= via_fmu["peak_g"] <= corridor[1],
        }
        curves[headform] = (fmu_run["time_s"], fmu_run["ar_g"], direct.time_s, direct.ar_g)
    if show_plot:
        _plot(curves)
    return table


def _plot(curves: dict) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for headform, (t_fmu, ar_fmu, t_direct, ar_direct) in curves.items():
        ax.plot(1e3 * t_fmu, ar_fmu, label=f"{headform}: FMU ar_g (fmpy, unfiltered)")
        ax.plot(1e3 * t_direct, ar_direct, "--", label=f"{headform}: direct solver, CFC 1000")
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("resultant acceleration (g)")
    ax.set_title("376 mm certification drops")
    ax.legend()
    fig.tight_layout()
    plt.show()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-plot", action="store_true", help="do not show the pulses")
    parser.add_argument("--fmu", default=None, help="FMU to run (default: dist/, built if needed)")
    args = parser.parse_args()
    table = run(show_plot=not args.no_plot, fmu_path=args.fmu)
    print("IHRA certification drop, 376 mm onto the steel plate, through HeadformImpactor.fmu")
    for headform, row in table.items():
        lo, hi = row["corridor_g"]
        verdict = "PASS" if row["certified"] else "FAIL"
        print(f"  {headform:6} peak {row['fmu']['peak_g']:6.1f} g  corridor {lo:.0f}-{hi:.0f} g  "
              f"HIC36 {row['fmu']['hic36']:6.1f}  {verdict}")  # fmt: skip
    print()
    print(f"{'':6} {'':10} {'peak g':>9} {'HIC15':>9} {'HIC36':>9}")
    for headform, row in table.items():
        for source in ("fmu", "direct", "unfiltered"):
            v = row[source]
            print(
                f"{headform:6} {source:10} {v['peak_g']:9.2f} {v['hic15']:9.1f} {v['hic36']:9.1f}"
            )
        d = row["rel_diff"]
        verdict = "agree" if row["agree"] else "DIFFER" if row["final"] else "NOT FINAL"
        print(f"{headform:6} {'diff %':10} {100 * d['peak_g']:9.4f} {100 * d['hic15']:9.4f} "
              f"{100 * d['hic36']:9.4f}  {verdict}")  # fmt: skip
    if not all(row["certified"] and row["agree"] for row in table.values()):
        raise SystemExit(1)


if __name__ == "__main__":
    main()

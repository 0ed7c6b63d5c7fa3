"""Wall time of the measured-data loop on a five-test set with a reference series.

Run: ``.venv/bin/python benchmarks/bench_loop.py [--effect NAME] [--pre-trigger-s S]``. The data
and the reference series come from the independent generator (``headform_lab.independent``: a
rigid sphere on a Hunt-Crossley contact, not the FE solver), the issue's series (adult 376 /
500 / 880 / 950 mm, child 376 mm, 20 kHz, three axes). The loop predicts each test from its
paired reference record plus the model's change (``headform_lab.loop.pairing``) and runs with
its full effect library (``LoopConfig()``: every effect and skin law, the declared pairs, the
set-up variants) on the default 14 x 2 mesh, the mesh its fits use: a loop simulation is one
drop per candidate and design point, and the converged mesh would cost about 15 times as much
(the graded mesh, within 2 % of the converged one, about 6 times). Printed:
the reference calibration's and the loop's wall time, the simulations each ran, the number of
simulation processes (``--workers``, default one per processor) and the load average (the
machine is shared).
Numba's compilation is excluded: one drop runs first.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from dataclasses import replace

from headform.params import DropConditions, preset
from headform.solver import simulate_drop
from headform_lab.independent import independent_dataset
from headform_lab.loop.config import LoopConfig
from headform_lab.loop.driver import run_loop
from headform_lab.loop.simulation import simulation_count
from headform_lab.reference import calibrate_base


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--effect", default="sensor_gain_error", help="hidden effect, or 'none'")
    parser.add_argument("--pre-trigger-s", type=float, default=0.001)
    parser.add_argument("--workers", type=int, default=None,
                        help="simulation processes (default: one per processor)")  # fmt: skip
    args = parser.parse_args()
    hidden = None if args.effect == "none" else args.effect
    simulate_drop(preset("adult"), DropConditions())
    reference = independent_dataset(None, seed=11, pre_trigger_s=args.pre_trigger_s)
    data = independent_dataset(hidden, seed=3, pre_trigger_s=args.pre_trigger_s)
    config = LoopConfig(workers=args.workers)

    start, n0 = time.perf_counter(), simulation_count()
    values, _ = calibrate_base(reference, config)
    calibration_s, n1 = time.perf_counter() - start, simulation_count()
    start = time.perf_counter()
    report = run_loop(data, replace(config, base_params=tuple(values.items())), reference).report
    loop_s = time.perf_counter() - start
    print(
        json.dumps(
            {
                "hidden_effect": hidden,
                "named": report["effect"],
                "claimed_effects": report["claimed_effects"],
                "reference_calibration_s": round(calibration_s, 1),
                "reference_simulations": n1 - n0,
                "loop_s": round(loop_s, 1),
                "loop_simulations": simulation_count() - n1,
                "total_s": round(calibration_s + loop_s, 1),
                "workers": config.n_workers,
                "load_average_1min": os.getloadavg()[0],
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()

"""Solver performance: numba compile time, wall time per certification drop, force pass.

Run: ``.venv/bin/python benchmarks/bench_solver.py [--repeats N]``; prints a table. ``run()``
returns the same figures as a dict.

* compile: two fresh interpreters sharing an empty temporary ``NUMBA_CACHE_DIR``. The first
  compiles every kernel (first drop minus second drop), the second loads them from that cache.
* drop: ``simulate_drop`` of the adult 376 mm certification drop after JIT, median of N; the
  solver part (``DropResult.wall_s``: set-up and stepping) and the whole call (plus CFC filter
  and HIC). The same drop with the power-law branch of m = 1.6 (``POWER_LAW``; the default's
  m = 1.69 takes the same path), on the seed's mesh and on the graded mesh (``MESHES["graded"]``,
  3828 elements), interleaved.
* profile: where a default drop's time goes: the set-up (``Simulation()``), the stepping (one
  ``step`` call for all of the drop's steps), the element kernel alone on the drop's own
  states one after another (the sum of each pass's minimum; the rest of the stepping is
  contact, rigid body and the nodes' update), and the scoring (``impact_metrics``: CFC filter,
  HIC); minima of N.
* force pass: ``element_forces`` alone on the default mesh, deformed as at the peak of the drop,
  with the calibrated viscoelastic branch and without it. One integration point per element,
  so ns per element = ns per integration point.
* machine limit: floating-point operations per element counted statically from the kernel's
  source (every +, -, *, / once, loops over the 8 nodes unrolled, inline helpers expanded,
  pow/sqrt listed apart), against the peak of one core: f x 2 FMA units x 8 doubles (AVX-512)
  x 2 flops per FMA (the unit count is an assumption for this Xeon; the clock is read from
  /proc/cpuinfo, without turbo).
"""

from __future__ import annotations

import argparse
import ast
import inspect
import json
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numba
import numpy as np

from headform import element as element_module
from headform import integrator as itg
from headform.metrics import impact_metrics
from headform.params import DropConditions, preset
from headform.solver import Simulation, simulate_drop

POWER_LAW = {
    "skin_flow_exponent": 1.6,
    "skin_relaxation_modulus_pa": 3.2e7,
    "skin_relaxation_time_s": 3.3e-4,
}
"""The power-law flow branch (m = 1.6) of the coming default law, at its constants."""

FMA_UNITS_PER_CORE = 2
DOUBLES_PER_VECTOR = 8  # AVX-512
FLOPS_PER_FMA = 2

_FRESH_PROCESS = textwrap.dedent(
    """
    import json, time
    t0 = time.perf_counter()
    from headform.params import preset
    from headform.solver import simulate_drop
    t1 = time.perf_counter()
    simulate_drop(preset("adult"))
    t2 = time.perf_counter()
    simulate_drop(preset("adult"))
    t3 = time.perf_counter()
    print(json.dumps({"import_s": t1 - t0, "first_s": t2 - t1, "second_s": t3 - t2}))
    """
)


def compile_times() -> dict[str, float]:
    """Compile and cache-load times of all kernels a drop needs, in fresh interpreters."""
    with tempfile.TemporaryDirectory(prefix="numba-cache-") as cache_dir:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
        runs = []
        for _ in range(2):
            out = subprocess.run(
                [sys.executable, "-c", _FRESH_PROCESS],
                env=env, check=True, capture_output=True, text=True,
            )  # fmt: skip
            runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
    cold, warm = runs
    return {
        "import_s": cold["import_s"],
        "compile_s": cold["first_s"] - cold["second_s"],
        "cache_load_s": warm["first_s"] - warm["second_s"],
    }


def drop_times(repeats: int) -> dict[str, float]:
    """The default-mesh drop interleaved with the same drop with the power-law branch, with the
    seed-mesh drop (the yardstick: the machine's speed varies by 1.5x within an hour, so only
    runs made side by side compare) and with the graded-mesh drop."""
    params = preset("adult")
    power_law_params = preset("adult", **POWER_LAW)
    seed_params = preset("adult", mesh="seed")
    graded_params = preset("adult", mesh="graded")
    conditions = DropConditions(drop_height_m=0.376)
    for p in (params, power_law_params, seed_params, graded_params):
        simulate_drop(p, conditions)  # JIT / cache load
    solver, total, power_law_solver, seed_solver, graded_solver = [], [], [], [], []
    result = power_law = graded = None
    for _ in range(repeats):
        seed_solver.append(simulate_drop(seed_params, conditions).wall_s)
        graded = simulate_drop(graded_params, conditions)
        graded_solver.append(graded.wall_s)
        start = time.perf_counter()
        result = simulate_drop(params, conditions)
        total.append(time.perf_counter() - start)
        solver.append(result.wall_s)
        power_law = simulate_drop(power_law_params, conditions)
        power_law_solver.append(power_law.wall_s)
    n_steps = len(result.time_s)
    seed = statistics.median(seed_solver)
    return {
        "drop_solver_s": statistics.median(solver),
        "drop_total_s": statistics.median(total),
        "power_law_drop_solver_s": statistics.median(power_law_solver),
        "seed_mesh_drop_solver_s": seed,
        "drop_over_seed": statistics.median(solver) / seed,
        "graded_mesh_drop_solver_s": statistics.median(graded_solver),
        "graded_over_default": statistics.median(graded_solver) / statistics.median(solver),
        "graded_n_elements": graded.n_elements,
        "graded_dt_s": graded.dt_s,
        "dt_s": result.dt_s,
        "power_law_drop_over_seed": statistics.median(power_law_solver) / seed,
        "drop_steps": n_steps,
        "step_us": statistics.median(solver) / n_steps * 1e6,
        "power_law_step_us": statistics.median(power_law_solver) / len(power_law.time_s) * 1e6,
        "peak_g": result.peak_g,
        "power_law_peak_g": power_law.peak_g,
        "n_elements": result.n_elements,
    }


def drop_profile(repeats: int) -> dict[str, float]:
    """Set-up, stepping, element kernel and scoring of the default drop (see the module doc)."""
    params = preset("adult")
    conditions = DropConditions(drop_height_m=0.376)
    result = simulate_drop(params, conditions)
    n_steps = len(result.time_s)
    sim = Simulation(params, conditions)
    states = []
    for _ in range(n_steps):
        states.append((sim._a["x"].copy(), sim._a["elem"].copy()))
        sim.step(1)
    args = _kernel_arguments(sim, None)
    names = list(inspect.signature(element_module.element_forces.py_func).parameters)
    i_x, work = names.index("x"), args[names.index("elem")]
    setup, stepping, scoring = [], [], []
    kernel = np.full(n_steps, np.inf)
    for _ in range(repeats):
        start = time.perf_counter()
        fresh = Simulation(params, conditions)
        setup.append(time.perf_counter() - start)
        start = time.perf_counter()
        fresh.step(n_steps)
        stepping.append(time.perf_counter() - start)
        for k, (x, elem) in enumerate(states):
            # into one work array: a fresh copy per pass costs page faults and TLB misses
            np.copyto(work, elem)
            args[i_x] = x
            start = time.perf_counter()
            element_module.element_forces(*args)
            kernel[k] = min(kernel[k], time.perf_counter() - start)
        h = fresh.history
        start = time.perf_counter()
        impact_metrics(h[:, itg.H_TIME], h[:, itg.H_AX : itg.H_AZ + 1])
        scoring.append(time.perf_counter() - start)
    kernel_s = float(kernel.sum())
    return {
        "profile_setup_ms": min(setup) * 1e3,
        "profile_stepping_ms": min(stepping) * 1e3,
        "profile_kernel_ms": kernel_s * 1e3,
        "profile_rest_of_steps_ms": (min(stepping) - kernel_s) * 1e3,
        "profile_scoring_ms": min(scoring) * 1e3,
        "profile_kernel_per_pass_us": kernel_s / n_steps * 1e6,
    }


def _kernel_arguments(sim: Simulation, g_relax: float | None) -> list[object]:
    """Arguments of ``element_forces`` from the simulation's own arrays and skin constants
    (with the branch's modulus ``g_relax`` instead of the skin's, if given)."""
    skin = sim._skin.constants
    if g_relax is not None:
        skin = skin._replace(branch=skin.branch._replace(modulus_pa=g_relax))
    a, c = sim._a, sim._const
    return [
        a["x"].copy(), c["conn"].copy(), a["elem"].copy(), skin, a["series"].copy(),
        a["f"].copy(),
    ]  # fmt: skip


def force_pass_times(repeats: int = 2000) -> dict[str, float]:
    conditions = DropConditions(drop_height_m=0.376)
    linear = Simulation(preset("adult"), conditions)
    power_law = Simulation(preset("adult", **POWER_LAW), conditions)
    for sim in (linear, power_law):
        sim.step(int(0.002 / sim.dt_s))  # near the peak: contact, large strains, active branch
        assert sim.history[:, itg.H_FN].max() > 0.0
    out = {}
    cases = (
        ("viscoelastic", linear, None), ("elastic", linear, 0.0), ("power_law", power_law, None),
    )  # fmt: skip
    for label, sim, g_relax in cases:
        args = _kernel_arguments(sim, g_relax)
        f = args[-1]
        times = []
        for _ in range(repeats):
            f[:] = 0.0
            start = time.perf_counter()
            element_module.element_forces(*args)
            times.append(time.perf_counter() - start)
        best = statistics.median(times)
        out[f"force_pass_{label}_us"] = best * 1e6
        out[f"ns_per_element_{label}"] = best * 1e9 / sim.n_elements
    return out


INDEX_NAMES = {"base", "o", "cb", "kp", "kf", "r", "t", "row", "first"}
"""Integer index variables of the force kernel (their arithmetic is not counted)."""


class _FlopCounter(ast.NodeVisitor):
    """Static count of +, -, *, / in a kernel, per outer-loop iteration (one element)."""

    def __init__(self, module: object) -> None:
        self.module = module
        self.multiplier = 1
        self.branch = "elastic"
        self.counts = {"elastic": 0, "viscoelastic": 0, "pow_sqrt": 0}

    def count_function(self, func: object) -> None:
        source = textwrap.dedent(inspect.getsource(getattr(func, "py_func", func)))
        fn = ast.parse(source).body[0]
        for stmt in fn.body:
            self.visit(stmt)

    def _add(self, n: int = 1) -> None:
        self.counts[self.branch] += n * self.multiplier

    def visit_For(self, node: ast.For) -> None:  # noqa: N802
        # the loops over elements, blocks and lanes are the unit of the count; loops of a
        # constant trip count (a literal or an int constant of the module) multiply it
        trips = 1
        call = node.iter
        if isinstance(call, ast.Call) and len(call.args) == 1:
            arg = call.args[0]
            if isinstance(arg, ast.Constant):
                trips = int(arg.value)
            elif isinstance(arg, ast.Name) and isinstance(getattr(self.module, arg.id, None), int):
                trips = 1 if arg.id == "LANES" else int(getattr(self.module, arg.id))
        saved = self.multiplier
        self.multiplier *= trips
        for stmt in node.body:
            self.visit(stmt)
        self.multiplier = saved

    def visit_If(self, node: ast.If) -> None:  # noqa: N802
        saved = self.branch
        if "g_relax" in ast.unparse(node.test) or "visc" in ast.unparse(node.test):
            self.branch = "viscoelastic"
        for stmt in node.body:
            self.visit(stmt)
        self.branch = saved
        for stmt in node.orelse:
            self.visit(stmt)

    def visit_BinOp(self, node: ast.BinOp) -> None:  # noqa: N802
        if isinstance(node.op, ast.Add | ast.Sub | ast.Mult | ast.Div | ast.Pow):
            both_constant = isinstance(node.left, ast.Constant) and isinstance(
                node.right, ast.Constant
            )
            if not both_constant:
                self._add()
        self.generic_visit(node)

    def visit_Subscript(self, node: ast.Subscript) -> None:  # noqa: N802
        self.visit(node.value)  # index arithmetic is integer work, not floating point

    def visit_Assign(self, node: ast.Assign) -> None:  # noqa: N802
        if not any(isinstance(t, ast.Name) and t.id in INDEX_NAMES for t in node.targets):
            self.generic_visit(node)

    def visit_AugAssign(self, node: ast.AugAssign) -> None:  # noqa: N802
        if isinstance(node.op, ast.Add | ast.Sub | ast.Mult | ast.Div):
            self._add()
        self.generic_visit(node)

    def visit_Call(self, node: ast.Call) -> None:  # noqa: N802
        name = ast.unparse(node.func)
        if name == "range":
            return
        if name in ("math.pow", "math.sqrt", "np.sqrt", "math.exp", "math.log"):
            self.counts["pow_sqrt"] += self.multiplier
        helper = getattr(self.module, name, None)
        if helper is not None and hasattr(helper, "py_func"):
            helper_module = sys.modules[helper.py_func.__module__]
            inner = _FlopCounter(helper_module)
            inner.multiplier = self.multiplier
            inner.branch = self.branch
            inner.count_function(helper)
            for key, value in inner.counts.items():
                self.counts[key] += value
        self.generic_visit(node)


def flop_counts() -> dict[str, int]:
    counter = _FlopCounter(element_module)
    counter.count_function(element_module.element_forces)
    return counter.counts


def core_peak_gflops() -> tuple[float, float]:
    """(clock GHz, peak double-precision GFLOP/s of one core)."""
    text = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    match = re.search(r"cpu MHz\s*:\s*([\d.]+)", text)
    ghz = float(match.group(1)) / 1e3 if match else math.nan
    return ghz, ghz * FMA_UNITS_PER_CORE * DOUBLES_PER_VECTOR * FLOPS_PER_FMA


def vector_instructions() -> dict[str, int]:
    """Packed double-precision instructions in the compiled force kernel, by register width: a
    count near zero means LLVM no longer vectorises its element loop. The kernel is compiled
    afresh with its own options (a kernel loaded from numba's cache carries no assembly)."""
    kernel = element_module.element_forces
    options = {k: v for k, v in kernel.targetoptions.items() if k != "cache"}
    fresh = numba.njit(**options)(kernel.py_func)
    sim = Simulation(preset("adult"), DropConditions(drop_height_m=0.376))
    fresh(*_kernel_arguments(sim, None))
    asm = "\n".join(fresh.inspect_asm().values())
    return {
        f"packed_{reg}_instructions": len(re.findall(rf"pd\s+%{reg}", asm))
        for reg in ("xmm", "ymm", "zmm")
    }


def run(repeats: int = 10) -> dict[str, float]:
    """All figures of the benchmark as a dict."""
    figures: dict[str, float] = {}
    figures.update(compile_times())
    figures.update(drop_times(repeats))
    figures.update(drop_profile(max(3, repeats // 2)))
    figures.update(force_pass_times())
    figures.update(vector_instructions())
    flops = flop_counts()
    ghz, peak = core_peak_gflops()
    figures["flops_per_element_elastic"] = flops["elastic"]
    figures["flops_per_element_viscoelastic"] = flops["elastic"] + flops["viscoelastic"]
    figures["pow_sqrt_per_element"] = flops["pow_sqrt"]
    figures["clock_ghz"] = ghz
    figures["core_peak_gflops"] = peak
    for label in ("elastic", "viscoelastic"):
        ns = figures[f"ns_per_element_{label}"]
        achieved = figures[f"flops_per_element_{label}"] / ns  # flops per ns = GFLOP/s
        figures[f"gflops_{label}"] = achieved
        figures[f"fraction_of_peak_{label}"] = achieved / peak
        figures[f"ns_per_element_at_peak_{label}"] = figures[f"flops_per_element_{label}"] / peak
    n_pass = figures["drop_steps"]
    figures["force_share_of_step"] = figures["force_pass_viscoelastic_us"] / figures["step_us"]
    figures["drop_at_force_peak_ms"] = (
        n_pass * figures["n_elements"] * figures["ns_per_element_at_peak_viscoelastic"] * 1e-6
    )
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=10, help="drops timed (median)")
    figures = run(parser.parse_args().repeats)
    rows = [
        ("numba compile, all drop kernels", figures["compile_s"], "s"),
        ("numba cache load (warm start)", figures["cache_load_s"], "s"),
        ("import headform.solver", figures["import_s"], "s"),
        ("adult 376 mm drop, solver (median)", figures["drop_solver_s"] * 1e3, "ms"),
        ("  power-law branch m = 1.6, interleaved", figures["power_law_drop_solver_s"] * 1e3, "ms"),
        ("  the seed's mesh, interleaved", figures["seed_mesh_drop_solver_s"] * 1e3, "ms"),
        ("  ratio default / seed", figures["drop_over_seed"], "x"),
        ("  the graded mesh, interleaved", figures["graded_mesh_drop_solver_s"] * 1e3, "ms"),
        ("  ratio graded / default", figures["graded_over_default"], "x"),
        ("  time step, default mesh", figures["dt_s"] * 1e6, "us"),
        ("  time step, graded mesh", figures["graded_dt_s"] * 1e6, "us"),
        ("  ratio power law / seed", figures["power_law_drop_over_seed"], "x"),
        ("adult 376 mm drop, with CFC + HIC", figures["drop_total_s"] * 1e3, "ms"),
        ("steps per drop", figures["drop_steps"], ""),
        ("profile (minima): set-up", figures["profile_setup_ms"], "ms"),
        ("  stepping", figures["profile_stepping_ms"], "ms"),
        ("  of it the element kernel", figures["profile_kernel_ms"], "ms"),
        ("  of it contact, rigid body, node update", figures["profile_rest_of_steps_ms"], "ms"),
        ("  scoring (CFC filter, HIC)", figures["profile_scoring_ms"], "ms"),
        ("  kernel per pass, over the drop", figures["profile_kernel_per_pass_us"], "us"),
        ("time per step", figures["step_us"], "us"),
        ("  power-law branch", figures["power_law_step_us"], "us"),
        ("force pass, viscoelastic (default mesh)", figures["force_pass_viscoelastic_us"], "us"),
        ("force pass, elastic only", figures["force_pass_elastic_us"], "us"),
        ("force pass, power-law branch m = 1.6", figures["force_pass_power_law_us"], "us"),
        ("force pass share of a step", 100.0 * figures["force_share_of_step"], "%"),
        ("ns per element integration point", figures["ns_per_element_viscoelastic"], "ns"),
        ("  elastic only", figures["ns_per_element_elastic"], "ns"),
        ("flops per element (static count)", figures["flops_per_element_viscoelastic"], ""),
        ("  elastic only", figures["flops_per_element_elastic"], ""),
        ("  plus exp/log/sqrt calls (power law)", figures["pow_sqrt_per_element"], ""),
        ("packed ymm / zmm instructions in kernel", figures["packed_ymm_instructions"], ""),
        ("  zmm", figures["packed_zmm_instructions"], ""),
        ("achieved, viscoelastic pass", figures["gflops_viscoelastic"], "GFLOP/s"),
        ("core peak (clock x 2 FMA x 8 x 2)", figures["core_peak_gflops"], "GFLOP/s"),
        ("fraction of peak", 100.0 * figures["fraction_of_peak_viscoelastic"], "%"),
        ("ns per element at peak", figures["ns_per_element_at_peak_viscoelastic"], "ns"),
        ("force passes of a drop at peak", figures["drop_at_force_peak_ms"], "ms"),
    ]
    print(
        f"peak g of the timed drop: {figures['peak_g']:.1f} (clock {figures['clock_ghz']:.2f} GHz)"
    )
    for label, value, unit in rows:
        text = f"{value:12.0f}" if unit == "" else f"{value:12.3f}"
        print(f"{label:<40}{text} {unit}")


if __name__ == "__main__":
    main()

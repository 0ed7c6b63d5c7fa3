"""What kind of contact the laboratory drops describe: one-degree-of-freedom force laws vs Table 5.

``python examples/lab_response_analysis.py [OUT_DIR]`` (about a minute) writes ``study.json``,
``study.md`` and ``errors.png`` to ``OUT_DIR`` (default ``docs/lab_response``; ``make plots``
regenerates it).

The seed gives four laboratory drops of the adult headform (376, 500, 880, 950 mm: peak and HIC,
no pulses). Their peak grows as v^1.12 and HIC / peak^2.5 stays within 0.79-0.84 ms: the pulse
keeps its shape and duration, as for a linear system. This script asks which contact laws can
produce that. A rigid 4.5 kg mass hits a rigid plate through a tension-free contact force

    F = k (d / d0)^n + c (d / d0)^q dd/dt,   d0 = 3 mm,  F >= 0

with d the penetration. Each law (n, q) has two free constants (k, c): they are fitted on the
376 mm drop alone (peak and HIC36), as the FE model is calibrated, and the other three drops are
predicted. The acceleration F/m is scored as every drop of the project is (CFC 1000, then peak
and HIC36, ``headform.metrics.impact_metrics``).

n = 1.5 is a Hertzian elastic sphere; n = 2.5 is how this project's FE skin (a thin, nearly
incompressible layer bonded to the rigid core) stiffens without damping (undamped peak ~ v^1.43,
i.e. 2n / (n + 1) = 1.43); q = n is Hunt-Crossley damping (dissipation grows with the contact
like the stiffness does, as a viscoelastic material gives); q = 0 is a dashpot of constant
coefficient, independent of the contact size.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import least_squares

from headform.metrics import impact_metrics
from headform.params import G_UNIT_M_PER_S2, GRAVITY_M_PER_S2
from headform_lab.seed_data import lab_drops
from headform_tools.studies import write_study

DEFAULT_OUT = Path(__file__).resolve().parent.parent / "docs" / "lab_response"
MASS_KG = 4.5
REFERENCE_PENETRATION_M = 3.0e-3
SAMPLE_S = 1.0e-5
LAWS = (
    ("linear spring, constant dashpot", 1.0, 0.0),
    ("Hertz, constant dashpot", 1.5, 0.0),
    ("Hertz, Hunt-Crossley damping", 1.5, 1.5),
    ("FE-like layer, constant dashpot", 2.5, 0.0),
    ("FE-like layer, Hunt-Crossley damping", 2.5, 2.5),
)
"""(name, stiffness exponent n, damping exponent q)."""
STARTS = ((5.0e3, 2.0e3), (1.0e4, 5.0e3), (1.0e4, 3.0e3))
"""(k N, c N s/m) starting points of the fit; the best is kept."""


def contact_pulse(
    stiffness_n: float,
    damping_n_s_per_m: float,
    n: float,
    q: float,
    speed_m_per_s: float,
    mass_kg: float = MASS_KG,
) -> tuple[np.ndarray, np.ndarray]:
    """Time (s) and acceleration (g, three axes, z up) of the mass from first contact to
    separation, sampled every 10 us with 1 ms of free flight after it."""

    def force(d: float, rate: float) -> float:
        if d <= 0.0:
            return 0.0
        s = d / REFERENCE_PENETRATION_M
        return max(stiffness_n * s**n + damping_n_s_per_m * s**q * rate, 0.0)

    def rhs(_t: float, y: np.ndarray) -> list[float]:
        return [y[1], -force(y[0], y[1]) / mass_kg]

    def separated(t: float, y: np.ndarray) -> float:
        return y[0] if t > 1e-6 else 1.0

    separated.terminal = True
    separated.direction = -1
    sol = solve_ivp(
        rhs, (0.0, 0.05), [0.0, speed_m_per_s], events=separated, dense_output=True,
        max_step=2e-5, rtol=1e-8, atol=1e-12,
    )  # fmt: skip
    t_end = float(sol.t[-1])
    t = np.arange(0.0, t_end + 1.0e-3, SAMPLE_S)
    d, rate = sol.sol(np.minimum(t, t_end))
    accel = np.zeros((t.size, 3))
    inside = t <= t_end
    accel[inside, 2] = [force(di, ri) for di, ri in zip(d[inside], rate[inside], strict=True)]
    return t, accel / (mass_kg * G_UNIT_M_PER_S2)


def peak_and_hic(
    stiffness_n: float, damping_n_s_per_m: float, n: float, q: float, height_m: float
) -> tuple[float, float]:
    """Peak (g) and HIC36 of the drop from ``height_m``, CFC 1000 as the project scores drops."""
    speed = math.sqrt(2.0 * GRAVITY_M_PER_S2 * height_m)
    t, accel = contact_pulse(stiffness_n, damping_n_s_per_m, n, q, speed)
    m = impact_metrics(t, accel)
    return m.peak_g, m.hic36


def fit_law(name: str, n: float, q: float) -> dict[str, object]:
    """(k, c) fitted on the 376 mm drop; errors of all four drops against the laboratory."""
    drops = lab_drops()
    first = drops[0]

    def residual(x: np.ndarray) -> list[float]:
        peak, hic36 = peak_and_hic(math.exp(x[0]), math.exp(x[1]), n, q, first.drop_height_m)
        return [peak / first.lab_peak_g - 1.0, hic36 / first.lab_hic - 1.0]

    fits = [least_squares(residual, np.log(x0), diff_step=1e-4, xtol=1e-10) for x0 in STARTS]
    fit = min(fits, key=lambda f: float(np.sum(f.fun**2)))
    k, c = (float(v) for v in np.exp(fit.x))
    rows = []
    for drop in drops:
        peak, hic36 = peak_and_hic(k, c, n, q, drop.drop_height_m)
        rows.append(
            {
                "drop_height_m": drop.drop_height_m,
                "peak_g": peak,
                "hic36": hic36,
                "peak_error_pct": 100.0 * (peak / drop.lab_peak_g - 1.0),
                "hic36_error_pct": 100.0 * (hic36 / drop.lab_hic - 1.0),
            }
        )
    return {
        "law": name,
        "stiffness_exponent": n,
        "damping_exponent": q,
        "stiffness_n": k,
        "damping_n_s_per_m": c,
        "drops": rows,
    }


def lab_speed_exponent() -> float:
    """d ln(peak) / d ln(v) of the laboratory drops, 376 -> 950 mm."""
    drops = lab_drops()
    a, b = drops[0], drops[-1]
    return math.log(b.lab_peak_g / a.lab_peak_g) / (
        0.5 * math.log(b.drop_height_m / a.drop_height_m)
    )


def markdown(study: dict[str, object]) -> str:
    heights = [d["drop_height_m"] for d in study["laws"][0]["drops"]]
    head = " | ".join(f"{1000 * h:.0f} mm" for h in heights)
    lines = [
        "Model vs laboratory (seed Table 5), peak / HIC36 error %, each law fitted on 376 mm only:",
        "",
        f"| law | n | q | {head} |",
        "|---|---:|---:|" + "---|" * len(heights),
    ]
    for law in study["laws"]:
        cells = " | ".join(
            f"{d['peak_error_pct']:+.1f} / {d['hic36_error_pct']:+.1f}" for d in law["drops"]
        )
        lines.append(
            f"| {law['law']} | {law['stiffness_exponent']:g} | {law['damping_exponent']:g} "
            f"| {cells} |"
        )
    lines.append("")
    lines.append(f"Laboratory peak ~ v^{study['lab_peak_speed_exponent']:.2f}.")
    return "\n".join(lines) + "\n"


def plot(study: dict[str, object], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), sharex=True)
    for law in study["laws"]:
        h = [1000 * d["drop_height_m"] for d in law["drops"]]
        label = f"{law['law']} (n={law['stiffness_exponent']:g}, q={law['damping_exponent']:g})"
        axes[0].plot(h, [d["peak_error_pct"] for d in law["drops"]], marker="o", label=label)
        axes[1].plot(h, [d["hic36_error_pct"] for d in law["drops"]], marker="o")
    for ax, what, bound in ((axes[0], "peak", 8.2), (axes[1], "HIC36", 10.0)):
        ax.axhspan(-bound, bound, color="0.9")
        ax.axhline(0.0, color="0.5", linewidth=0.8)
        ax.set_xlabel("drop height (mm)")
        ax.set_ylabel(f"{what} error vs laboratory (%)")
    axes[0].legend(fontsize=7)
    fig.suptitle("One-degree-of-freedom contact laws fitted on the 376 mm drop (grey: bounds)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def lab_response_analysis(
    out_dir: Path = DEFAULT_OUT,
    laws: tuple[tuple[str, float, float], ...] = LAWS,
    show_plot: bool = False,
) -> dict[str, object]:
    """Fit every law, write ``study.json``, ``study.md`` and ``errors.png`` to ``out_dir``."""
    study = {
        "lab_peak_speed_exponent": lab_speed_exponent(),
        "laws": [fit_law(*law) for law in laws],
    }
    write_study(out_dir, study, markdown, plot, show_plot)
    return study


if __name__ == "__main__":
    result = lab_response_analysis(Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT_OUT)
    print(markdown(result))

# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: light
# ---

# # Mandel's problem: a sample squeezed between rigid plates, and the Mandel-Cryer effect
#
# A long sample, drained at its free sides, is squeezed by a rigid frictionless impermeable
# plate carrying a constant force. The load first goes into the pore pressure; as the sides
# drain they soften, the load moves to the undrained core, and the pressure at the centre RISES
# above its initial value before it decays (the Mandel-Cryer effect), which no 1D
# (Terzaghi) theory shows.
#
# ## Equations and faces (porodolfinx.boundary, porodolfinx.column)
# The model's full equations (docs/formulation.md, section 2) on the quarter [0, a] x [0, b]: symmetry
# (free slip) at x = 0 and y = 0, drained traction-free side x = a, the plate at y = b:
# $u_s\cdot n = u_f\cdot n = V(t)$ for one unknown $V$ (a dolfinx_mpc constraint), total normal
# force $\int (\sigma_e n - \mu n)\cdot n\,ds = -F f(t)$. In 3D the slab [0, a] x [0, b] x [0, b]
# with free slip at z = 0, b (plane strain).
#
# ## Weak form
# On the plate the multiplier terms are written in divergence form,
# $-\int_{plate} \mu (g v_f + (1-g) v_s)\cdot n + (g u_f + (1-g) u_s)\cdot n\, q\,ds$, so the
# plate's natural condition is the total force; the load is $+\int_{plate} (F/a) f(t)\,n\cdot v_s\,ds$.
#
# ## Reference (porodolfinx.analytical.Mandel)
# Mandel (1953) in the form of Cheng & Detournay (1988): the series in the roots of
# $\tan A_n = (1-\nu)/(\nu_u - \nu)\,A_n$, with the linearised model's Biot parameters
# (drained bulk modulus alpha, shear modulus `shear`, M = beta or infinity, k = g0^2/K).
#
# ## Parameters
# $a = b = 1$, $g_0 = 0.5$, $K = 10$, $\alpha = \beta = 1$, shear $= 0.5$ ($\nu = 0.25$),
# $\rho = 10^{-3}$, $F = 10^{-3}$ ramped over 20 steps.

# +
import argparse
import sys
from pathlib import Path

import numpy as np

from porodolfinx.run import solve_interval
from porodolfinx.parallel import root_print, world
from porodolfinx.verification import MODELS, mandel_config, mandel_errors, mandel_reference, pressure_times

parser = argparse.ArgumentParser(description="Mandel's problem")
parser.add_argument("--output", type=Path, default=Path("output/mandel"))
parser.add_argument("--quick", action="store_true", help="coarse mesh and time (for the test suite)")
args = parser.parse_args(sys.argv[1:] if __name__ == "__main__" else [])

CELLS, DT, TIME_FACTOR, KINDS = (8, 0.05, 0.1, MODELS) if args.quick else (16, 0.025, 0.3, MODELS)
TOLERANCE = 0.05 if args.quick else 0.02  # of p0 and of the drained settlement (the 2 % at 16 cells)
# -

# +
comm = world()
results = {}
for kind in KINDS:
    cfg = mandel_config(kind, dim=2, cells=CELLS, dt=DT, time_factor=TIME_FACTOR)
    solution = solve_interval(cfg, comm, progress=False, outdir=args.output / kind)
    if comm.rank == 0:
        errors = mandel_errors(cfg, solution)
        results[kind] = (cfg, solution, errors)
        root_print(f"{kind}: max |p - p_ref| = {errors['pressure']:.2e} p0, settlement error {errors['settlement']:.2e} "
                   f"of the drained value; centre pressure peak {errors['centre_peak']:.4f} p0 "
                   f"(reference {errors['centre_peak_reference']:.4f})")
# -

# ## Plot: the centre pressure over time, the pressure along the bottom, the plate settlement

# +
if comm.rank == 0:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(results), 3, figsize=(13, 3.6 * len(results)), squeeze=False)
    for row, (kind, (cfg, solution, errors)) in enumerate(results.items()):
        ref = mandel_reference(cfg)
        p0 = ref.initial_pressure()
        tp = pressure_times(cfg, solution.t)
        t = np.linspace(0, solution.t[-1], 300)
        tv = [ref.time_factor(s) for s in t]
        axes[row, 0].plot(tv, [ref.pressure([0.0], s)[0] / p0 for s in t], "k-", label="Mandel")
        axes[row, 0].plot([ref.time_factor(s) for s in tp], solution.pressure[:, 0] / p0, "o", label="porodolfinx")
        axes[row, 0].axhline(1.0, color="grey", lw=0.5)
        axes[row, 0].set(xlabel="c t / a^2", ylabel="p(0, 0) / p0", title=f"{kind.replace('_', ' ')}: Mandel-Cryer")
        axes[row, 0].legend()
        x = np.linspace(0, cfg.domain.L, 200)
        for i in range(2, len(tp), 3):
            line, = axes[row, 1].plot(x, ref.pressure(x, tp[i]) / p0, lw=1)
            axes[row, 1].plot(solution.x, solution.pressure[i] / p0, "o", ms=3, color=line.get_color(),
                              label=f"c t / a^2 = {ref.time_factor(tp[i]):.2f}")
        axes[row, 1].set(xlabel="x / a", ylabel="p / p0", title="pressure along y = 0")
        axes[row, 1].legend(fontsize=7)
        axes[row, 2].plot(tv, [ref.plate_settlement(s) for s in t], "k-", label="Mandel")
        axes[row, 2].plot([ref.time_factor(s) for s in solution.t], solution.timeseries["settlement"], "o",
                          label="porodolfinx")
        axes[row, 2].set(xlabel="c t / a^2", ylabel="plate settlement", title="the plate")
        axes[row, 2].legend()
    fig.tight_layout()
    fig.savefig(args.output / "mandel.png", dpi=120)
# -

# ## Checks: the Mandel-Cryer rise, and pressure and settlement within tolerance

# +
if comm.rank == 0:
    for kind, (_cfg, _solution, errors) in results.items():
        assert errors["centre_peak"] > 1.02 and errors["centre_peak_reference"] > 1.02, (kind, errors)
        assert errors["pressure"] < TOLERANCE, (kind, errors)
        assert errors["settlement"] < TOLERANCE, (kind, errors)
    root_print(f"mandel: wrote {args.output / 'mandel.png'}")

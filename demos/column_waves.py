# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: light
# ---

# # The column's waves: a load launches a wave that reflects at the fixed bottom
#
# With weak friction and inertia, loading the drained top of a column does not consolidate it:
# the load launches a compression wave that runs down, reflects at the fixed bottom (where the
# strain doubles) and comes back, damped by the friction.
#
# ## Equations (docs/formulation.md, section 3)
# Linearised, doubly incompressible: the telegraph equation
# $m\,\xi_{tt} + (K/g_0)\,\xi_t - g_0\alpha\,\xi_{xx} = 0$, $m = g_0\rho_s^0 + (1-g_0)^2\rho_f$,
# wave speed $\sqrt{g_0\alpha/m}$. Compressible matrix: Biot's two coupled fields (a fast and a
# slow wave). Faces: fixed bottom $u_s = u_f = 0$, $\xi = 0$; drained top loaded by $T f(t)$.
#
# ## Weak form
# The model's full nonlinear form (implicit midpoint), with the top's load and drainage terms
# (porodolfinx.boundary, porodolfinx.column).
#
# ## Reference (porodolfinx.analytical.Telegraph)
# Modal series sin((n + 1/2) pi x / L) after lifting the static strain, each mode's ODE
# integrated to rtol 1e-10.
#
# ## Parameters
# $L = 10$, $g_0 = 0.5$, $K = 0.05$, $\alpha = \beta = 1$, $\rho_f = \rho_s^0 = 1$, T = 1e-3 ramped
# over 2 time units.

# +
import argparse
import sys
from pathlib import Path

import numpy as np

from porodolfinx.run import solve_interval
from porodolfinx.parallel import root_print, world
from porodolfinx.verification import MODELS, bottom_strain, wave_config, wave_errors, wave_reference

parser = argparse.ArgumentParser(description="the column's dynamic response")
parser.add_argument("--output", type=Path, default=Path("output/column_waves"))
parser.add_argument("--quick", action="store_true", help="coarse mesh (for the test suite)")
args = parser.parse_args(sys.argv[1:] if __name__ == "__main__" else [])

CELLS, DT, T_END = (100, 0.1, 20.0) if args.quick else (400, 0.025, 30.0)
TOLERANCE = {"arrival_time": 0.01, "amplitude": 0.02, "strain_trace": 0.1 if args.quick else 0.02,
             "displacement": 0.01}
# -

# +
comm = world()
results = {}
for kind in MODELS:
    cfg = wave_config(kind, cells=CELLS, dt=DT, t_end=T_END)
    solution = solve_interval(cfg, comm, progress=False, outdir=args.output / kind)
    if comm.rank == 0:
        errors = wave_errors(cfg, solution)
        results[kind] = (cfg, solution, errors)
        root_print(f"{kind}: arrival at the bottom {errors['arrival_reference']:.3f} (error {errors['arrival_time']:.1e}), "
                   f"amplitude {errors['amplitude_reference']:.3f} T/alpha (error {errors['amplitude']:.1e}), "
                   f"strain trace error {errors['strain_trace']:.1e}, displacement error {errors['displacement']:.1e}")
# -

# +
if comm.rank == 0:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for kind, (cfg, solution, errors) in results.items():
        ref = wave_reference(cfg)
        static = cfg.load.traction / cfg.model.alpha
        line, = axes[0].plot(solution.t, ref.bottom_strain(solution.t) / static, lw=1)
        axes[0].plot(solution.t[::5], bottom_strain(solution, cfg.domain.L / cfg.domain.cells)[::5] / static, "o", ms=3,
                     color=line.get_color(), label=kind.replace("_", " "))
        i = int(np.argmin(np.abs(solution.t - 0.5 * solution.t[-1])))
        axes[1].plot(solution.x, -ref.solid_displacement(solution.x, solution.t[i:i + 1])[0] / (static * cfg.domain.L),
                     lw=1, color=line.get_color())
        axes[1].plot(solution.x[::4], solution.xi[i][::4] / (static * cfg.domain.L), "o", ms=3, color=line.get_color(),
                     label=f"{kind.replace('_', ' ')}, t = {solution.t[i]:.1f}")
    axes[0].axvline(cfg.domain.L / wave_reference(cfg).wave_speed, color="grey", lw=0.5)
    axes[0].set(xlabel="t", ylabel="strain at the bottom / (T / alpha)", title="arrival and reflection (lines: series)")
    axes[1].set(xlabel="x", ylabel="xi / (T L / alpha)", title="the wave in the column")
    for ax in axes:
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(args.output / "column_waves.png", dpi=120)
# -

# +
if comm.rank == 0:
    for kind, (_cfg, _solution, errors) in results.items():
        for key, tolerance in TOLERANCE.items():
            assert errors[key] < tolerance, (kind, key, errors)
    root_print(f"column_waves: wrote {args.output / 'column_waves.png'}")

# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: light
# ---

# # The paper's 1D figures from the reduced equations
#
# This demo regenerates the one-dimensional results of Farkhutdinov, Gay-Balmaz and
# Putkaradze with the reduced method-of-lines solver (`porodolfinx.reduced1d`).
#
# ## Equations
# On the periodic interval $[-L, L)$ the back-to-labels maps $X = x + \xi$ (solid) and
# $Y = x + \phi$ (fluid) obey, for the compressible matrix (`PDE_XY`),
#
# $$ \rho_f g_0 \Big(-Y_{tt} + \partial_x \frac{Y_t^2}{Y_x}\Big) = -g_0 Y_x \partial_x p
#    + K\Big(\frac{Y_t}{Y_x} - \frac{X_t}{X_x}\Big), $$
# $$ \rho_s^0 \Big(-X_{tt} + \partial_x \frac{X_t^2}{X_x}\Big) = g_0 Y_x \partial_x p
#    + \partial_x(\sigma_e + \bar s) + K\Big(\frac{X_t}{X_x} - \frac{Y_t}{Y_x}\Big), $$
#
# with $\sigma_e = -\tfrac\alpha2 (X_x^2 - 1) - \tfrac\beta2 (Q^2 - 1)$,
# $p = \beta (Q - 1)$, $Q = g_0 Y_x + (1-g_0) X_x$ (the pressure with the paper's
# erratum corrected, see docs/formulation.md, section 2). The doubly incompressible model
# (`PDE_XY_2_incompressible`) adds the multiplier $\mu$ of
# $(1-g_0)X_t + g_0 Y_t = C(t)$, so that $D = (1-g_0)X + g_0 Y - x$ depends on $t$ only.
# The muscle stress is a function of the solid label: the pulse
# $\bar s = S_0 e^{-t/T - X^2/W^2}$ (`s_eq_sims`) or the travelling wave
# $\bar s = S_0 e^{-(X - Ut)_{per}^2/W^2}$ (`prescribed_S`).
#
# ## Parameters
# The paper gives $S_0, W, T, g_0, K, \alpha, \beta$ but not $L$, the grid or the
# densities; we choose $L = 10$, $N = 256$ grid points (spectral derivatives) and
# $\rho_f = \rho_s^0 = 1$.
#
# The paper's travelling wave ($U = 1$) resonates with a weakly damped wave of the
# compressible model: the solution loses regularity ($X_x \to 0$). We show the paper's
# case ($S_0 = 1$) and $S_0 = 0.1$ as far as they stay regular, and a non-resonant
# case ($S_0 = 0.05$, $U = 0.5$, spectrally resolved: grids of 256 and 512 points agree
# to 2e-8) in full. The doubly incompressible model is heavily damped and runs the
# paper's case ($S_0 = 0.1$, $U = 1$) to $t = 500$.

# +
import argparse
import sys
import time
from pathlib import Path

import numpy as np

from porodolfinx import plotting
from porodolfinx.config import Config
from porodolfinx.output1d import write_1d_results
from porodolfinx.parallel import is_root, root_print, world
from porodolfinx.reduced1d import solve_reduced

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--output", type=Path, default=Path("output/paper_1d_figures"))
parser.add_argument("--quick", action="store_true", help="coarse grids and short times (for the test suite)")
args = parser.parse_args(sys.argv[1:] if __name__ == "__main__" else [])

CELLS = 64 if args.quick else 256
PULSE_T_END = 5.0 if args.quick else 20.0
WAVE_T_END = 10.0 if args.quick else 100.0
INCOMPRESSIBLE_WAVE_T_END = 10.0 if args.quick else 500.0
PAPER = Config().replace(
    model=dict(g0=0.5, K=1.0, alpha=1.0, beta=1.0, rho_f=1.0, rho_s0=1.0),
    muscle=dict(S0=0.1, W=1.0, T=1.0),
    domain=dict(L=10.0, cells=CELLS),
    reduced=dict(derivative="spectral", integrator="DOP853", rtol=1e-9, atol=1e-11),
)
RUNS = {
    "pulse_compressible": dict(model=dict(kind="compressible_matrix"), muscle=dict(kind="pulse"),
                               time=dict(t_end=PULSE_T_END), output=dict(interval=0.1)),
    "pulse_incompressible": dict(model=dict(kind="doubly_incompressible"), muscle=dict(kind="pulse"),
                                 time=dict(t_end=PULSE_T_END), output=dict(interval=0.1)),
    "wave_compressible_paper": dict(model=dict(kind="compressible_matrix"),
                                    muscle=dict(kind="travelling", S0=1.0, U=1.0),
                                    time=dict(t_end=WAVE_T_END), output=dict(interval=0.05)),
    "wave_compressible_resonant": dict(model=dict(kind="compressible_matrix"),
                                       muscle=dict(kind="travelling", S0=0.1, U=1.0),
                                       time=dict(t_end=WAVE_T_END), output=dict(interval=0.1)),
    "wave_compressible": dict(model=dict(kind="compressible_matrix"),
                              muscle=dict(kind="travelling", S0=0.05, U=0.5),
                              time=dict(t_end=WAVE_T_END), output=dict(interval=0.25)),
    "wave_incompressible": dict(model=dict(kind="doubly_incompressible"),
                                muscle=dict(kind="travelling", S0=0.1, U=1.0),
                                time=dict(t_end=INCOMPRESSIBLE_WAVE_T_END), output=dict(interval=0.5)),
}
# -

# ## Solve
# The reduced solver is serial; under MPI rank 0 computes and writes.

# +
comm = world()
results = {}
if is_root(comm):
    for name, changes in RUNS.items():
        cfg = PAPER.replace(**changes)
        start = time.perf_counter()
        results[name] = solve_reduced(cfg, progress=False)
        write_1d_results(args.output / name, cfg, results[name])
        print(f"{name}: {results[name].message} ({time.perf_counter() - start:.1f} s)", flush=True)
# -

# ## Figures
# `fig:solution` and `fig:solution_incompressible` are the `space_time.png` of the pulse
# runs; the momenta figures (`fig:momenta`, `fig:momenta_incompressible`) are drawn
# side by side below, and `fig:incompressibility(_vs_time)` is `D.png` of the
# doubly incompressible travelling-wave run.

if is_root(comm):
    for name in ("wave_compressible_paper", "wave_compressible_resonant", "wave_compressible",
                 "wave_incompressible"):
        cfg = PAPER.replace(**RUNS[name])
        status = "" if results[name].completed else f" (stopped at t = {results[name].t[-1]:.3g}: lost regularity)"
        plotting.plot_momenta(args.output / f"momenta_{name}.png", results[name].timeseries,
                              title=f"{cfg.model.kind}, S0 = {cfg.muscle.S0}, U = {cfg.muscle.U}{status}")
    root_print(f"figures written to {args.output}")

# ## Checks
# Total momentum is conserved to round-off (conservation form), D(t) is independent
# of x to round-off in the doubly incompressible model, the energy balance closes, and
# the resonant compressible cases stop with a clear reason while the others complete.

if is_root(comm):
    for name, sol in results.items():
        ts = sol.timeseries
        m, h = PAPER.replace(**RUNS[name]).model, sol.x[1] - sol.x[0]
        # gross momentum: a scale that stays meaningful when M_s vanishes by symmetry
        scale = h * np.abs(m.rho_s0 * sol.xi_t + m.rho_f * m.g0 * sol.phi_t).sum(axis=1).max()
        assert np.abs(ts["M"]).max() <= 1e-10 * scale, (name, np.abs(ts["M"]).max(), scale)
        if "D_spread" in ts:
            assert ts["D_spread"].max() < 1e-10, name
    assert not results["wave_compressible_paper"].completed
    assert "lost regularity" in results["wave_compressible_paper"].message
    for name in ("pulse_compressible", "pulse_incompressible", "wave_compressible", "wave_incompressible"):
        ts = results[name].timeseries
        assert results[name].completed, name
        # smooth runs: the energy balance closes (the resonant ones steepen into fronts)
        assert np.abs(ts["energy_residual"]).max() < 1e-6 * max(ts["E"].max(), ts["work_muscle"].max()), name
comm.Barrier()

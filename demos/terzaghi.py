# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: light
# ---

# # Terzaghi's consolidation of a loaded column, both models
#
# A column [0, L] of porous matrix and water rests on an impermeable fixed bottom (x = 0). At
# t = 0 its drained top (x = L, pore pressure 0) is loaded by the compressive traction T. The
# water cannot leave at once: the load goes into the pore pressure (Skempton's B of it), which
# then diffuses out through the top while the column settles.
#
# ## Equations (Eulerian, fixed mesh; docs/formulation.md, section 2; faces: porodolfinx.boundary, porodolfinx.column)
# Doubly incompressible: $\rho_f g\,\dot u_f = -g\,\partial_x\mu + K(u_s - u_f)$,
# $\rho_s \dot u_s = -(1-g)\,\partial_x\mu + \partial_x\sigma_e + K(u_f - u_s)$,
# $\partial_x(g u_f + (1-g) u_s) = 0$; the compressible matrix has $p = \partial V/\partial g$ in
# place of $\mu$ and $g = g_0 \det\nabla Y$.
# Faces: bottom $u_s = 0$, $\xi = 0$, $u_f = 0$; top: pore pressure 0 (mu, or the projected p)
# and $\sigma_e n = -T n$.
#
# ## Weak form
# The periodic runs' form (implicit midpoint, momenta in conservation form), plus the load
# $+\int_{top} T f(t)\, n\cdot v_s\,ds$ and the outgoing momentum flux.
#
# Bugs this demo catches (each tried): the load's sign flipped (pressure error 2.0 T); the
# traction applied to the fluid instead of the skeleton (pressure error 1.8 T).
#
# ## Reference (porodolfinx.analytical.Terzaghi)
# Linearised, $(1/M + 1/M_{oed})\,p_t = k\,p_{xx} + T'(t)/M_{oed}$ with $k = g_0^2/K$: the
# consolidation coefficient $c_v = k / (1/M + 1/M_{oed})$ (doubly incompressible: $M = \infty$,
# $c_v = g_0^2\alpha/K$, $B = 1$; compressible matrix: $M = \beta$, $B = \beta/(\alpha+\beta)$ in 1D),
# solved by Terzaghi's cosine series with Duhamel's integral for the smooth load ramp.
#
# ## Parameters
# $L = 1$, $g_0 = 0.5$, $K = 10$, $\alpha = \beta = 1$, $\rho_f = \rho_s^0 = 10^{-3}$ (quasi-static),
# $T = 10^{-3}$ (small strain) ramped over 20 steps, up to $T_v = c_v t / L^2 = 1$.

# +
import argparse
import sys
from pathlib import Path

import numpy as np

from porodolfinx.run import solve_interval
from porodolfinx.parallel import root_print, world
from porodolfinx.verification import MODELS, pressure_times, terzaghi_config, terzaghi_errors, terzaghi_reference

parser = argparse.ArgumentParser(description="Terzaghi's consolidation, both models")
parser.add_argument("--output", type=Path, default=Path("output/terzaghi"))
parser.add_argument("--quick", action="store_true", help="coarse mesh and steps (for the test suite)")
args = parser.parse_args(sys.argv[1:] if __name__ == "__main__" else [])

CELLS, DT, TIME_FACTOR = (16, 0.2, 0.5) if args.quick else (64, 0.05, 1.0)
TOLERANCE = 0.01  # of the load: the target
# -

# ## Run both models and compare

# +
comm = world()
results = {}
for kind in MODELS:
    cfg = terzaghi_config(kind, cells=CELLS, dt=DT, time_factor=TIME_FACTOR)
    solution = solve_interval(cfg, comm, progress=False, outdir=args.output / kind)
    if comm.rank == 0:
        results[kind] = (cfg, solution, terzaghi_errors(cfg, solution))
        e = results[kind][2]
        root_print(f"{kind}: c_v = {e['c_v']:.4g} (fitted to the run's settlement: {e['c_v_fitted']:.4g}), "
                   f"B = {e['skempton']:.3g}; max |p - p_ref| = {e['pressure']:.2e} T, "
                   f"max settlement error = {e['settlement']:.2e} T L / M_oed")
# -

# ## Plot: pressure isochrones and settlement against Terzaghi's series

# +
if comm.rank == 0:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10, 7))
    for column, kind in enumerate(MODELS):
        cfg, solution, errors = results[kind]
        ref = terzaghi_reference(cfg)
        load = cfg.load.traction
        tp = pressure_times(cfg, solution.t)
        x = np.linspace(0, cfg.domain.L, 200)
        for i in range(1, len(solution.t), 2):
            line, = axes[0, column].plot(ref.pressure(x, tp[i]) / load, x, lw=1)
            axes[0, column].plot(solution.pressure[i] / load, solution.x, "o", ms=3, color=line.get_color(),
                                 label=f"T_v = {ref.time_factor(tp[i]):.2f}")
        axes[0, column].set(xlabel="p / T", ylabel="x / L", title=f"{kind.replace('_', ' ')}: B = {errors['skempton']:.2g}")
        axes[0, column].legend(fontsize=7)
        t = np.linspace(0, solution.t[-1], 200)
        axes[1, column].plot([ref.time_factor(s) for s in t], [ref.settlement(s) for s in t], "k-", label="Terzaghi")
        axes[1, column].plot([ref.time_factor(s) for s in solution.t], solution.timeseries["settlement"], "o",
                             label="porodolfinx")
        axes[1, column].set(xlabel="T_v = c_v t / L^2", ylabel="settlement", title=f"c_v = {errors['c_v']:.3g}")
        axes[1, column].legend()
    fig.tight_layout()
    fig.savefig(args.output / "terzaghi.png", dpi=120)
# -

# ## Checks: within 1 % of the load; c_v, fitted to the computed settlement, as the design notes say

# +
if comm.rank == 0:
    for kind, (cfg, _solution, errors) in results.items():
        assert errors["pressure"] < TOLERANCE, (kind, errors)
        assert errors["settlement"] < TOLERANCE, (kind, errors)
    doubly = results["doubly_incompressible"][0].model
    # the design notes' c_v = g0^2 alpha / K emerges from the computed settlement
    assert abs(results["doubly_incompressible"][2]["c_v_fitted"] / (doubly.g0 ** 2 * doubly.alpha / doubly.K) - 1) < 0.03
    for kind, (_cfg, _solution, errors) in results.items():
        assert abs(errors["c_v_fitted"] / errors["c_v"] - 1) < 0.03, (kind, errors)
    assert results["compressible_matrix"][2]["skempton"] < 1.0
    root_print(f"terzaghi: wrote {args.output / 'terzaghi.png'}")

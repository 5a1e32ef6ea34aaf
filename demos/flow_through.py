# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: light
# ---

# # Steady flow through a porous layer: Darcy's law, and compaction by the drag
#
# Water is driven through a layer [0, L] by a pore pressure drop P: the upstream face x = 0 is
# drained at pressure P with its skeleton free, the downstream face x = L is a rigid permeable
# support (a filter) that holds the solid. At a small drop the flux is Darcy's,
# q = (g0^2 / K) P / L. At a large drop the drag packs the matrix against the support: the
# porosity falls downstream, the friction rises (strongly so for Kozeny-Carman) and the flux
# falls below Darcy's.
#
# ## Equations (docs/formulation.md, section 2)
# Steady: $g\,\partial_x p = -K(g)\,u_f$ (fluid, $u_s = 0$), $\partial_x(\sigma_e - \mu) = 0$
# (doubly incompressible; the compressible matrix: $\partial_x \sigma_e = 0$), $g u_f = q$.
#
# ## Weak form and faces
# The full transient model is run to its steady state: upstream $\mu = P f(t)$ (compressible
# matrix: its projected $p = P f(t)$, with the total traction $-P n$), downstream $u_s = 0$,
# $\xi = 0$, pore pressure 0.
#
# ## Reference (porodolfinx.analytical.SteadyFlow)
# The nonlinear 1D steady state integrated by quadrature, independently of the weak form:
# $q = \frac1L\int_0^P g(p)^2 / K(g(p))\,dp$, with $g(p)$ from the uniform total stress.
#
# ## Parameters
# $L = 1$, $g_0 = 0.5$, $K(g_0) = 10$, $\alpha = \beta = 1$; P = 1e-3 (small) and 0.3 (large; 0.1 for
# the compressible matrix, whose pores open under the drop).

# +
import argparse
import sys
from pathlib import Path

import numpy as np

from porodolfinx.analytical import SteadyFlow
from porodolfinx.run import solve_interval
from porodolfinx.parallel import root_print, world
from porodolfinx.verification import LARGE_DROP, MODELS, flow_config, flow_errors

parser = argparse.ArgumentParser(description="steady flow through a porous layer")
parser.add_argument("--output", type=Path, default=Path("output/flow_through"))
parser.add_argument("--quick", action="store_true", help="coarse mesh (for the test suite)")
args = parser.parse_args(sys.argv[1:] if __name__ == "__main__" else [])

CELLS, DT = (32, 1.0) if args.quick else (64, 0.5)
SMALL = 1e-3
CASES = [(kind, friction, drop) for kind in MODELS for friction in ("constant", "kozeny_carman")
         for drop in (SMALL, LARGE_DROP[kind])]
# at the large drop the profiles are steep (Kozeny-Carman, compressible matrix: the pores open 5x
# Darcy's flux upstream); the pressure and the compaction converge at second order (2.5 %, 0.5 %
# at 32, 64 cells), the flux through the support where the drag compacts the layer at first
# order (doubly incompressible, Kozeny-Carman: 10 %, 5.5 %, 2.8 % at 16, 32, 64 cells)
TOLERANCE = {"flux": 0.01, "upstream_label": 0.03 if args.quick else 0.01, "pressure": 0.03 if args.quick else 0.01}
LARGE_DROP_FLUX = 0.07 if args.quick else 0.035
# -

# +
comm = world()
results = []
for kind, friction, drop in CASES:
    cfg = flow_config(kind, friction, drop, cells=CELLS, dt=DT)
    solution = solve_interval(cfg, comm, progress=False, outdir=args.output / f"{kind}_{friction}_{drop:g}")
    if comm.rank == 0:
        errors = flow_errors(cfg, solution)
        results.append((cfg, solution, errors))
        root_print(f"{kind}, {friction}, drop {drop:g}: flux error {errors['flux']:.1e} (flux / Darcy - 1 = "
                   f"{errors['reference_flux_vs_darcy']:.3f}), X(0) error {errors['upstream_label']:.1e} of the "
                   f"compaction {errors['compaction']:.3g}, pressure error {errors['pressure']:.1e} P")
# -

# ## Plot: porosity profiles at the large drop, and the flux against Darcy's

# +
if comm.rank == 0:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for cfg, solution, errors in results:
        if cfg.load.pressure_drop == SMALL:
            continue
        ref = SteadyFlow(cfg.model, cfg.domain.L, cfg.load.pressure_drop)
        x, p, s, g = ref.profile()
        label = f"{cfg.model.kind.split('_')[0]}, {cfg.model.friction}"
        line, = axes[0].plot(x, p, lw=1)
        axes[0].plot(solution.x, solution.pressure[-1], "o", ms=3, color=line.get_color(), label=label)
        # X = L - int_x^L s: the solid label, against the computed one (X = x + xi)
        X = cfg.domain.L - np.concatenate([[0.0], np.cumsum(0.5 * (s[1:] + s[:-1]) * np.diff(x))])[-1] + \
            np.concatenate([[0.0], np.cumsum(0.5 * (s[1:] + s[:-1]) * np.diff(x))])
        axes[1].plot(x, X - x, lw=1, color=line.get_color())
        axes[1].plot(solution.x, solution.xi[-1], "o", ms=3, color=line.get_color(), label=label)
    axes[0].set(xlabel="x / L", ylabel="pore pressure", title="large drops: the steady pressure")
    axes[1].set(xlabel="x / L", ylabel="xi = X - x", title="the solid packed in by the drag")
    for ax in axes:
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(args.output / "flow_through.png", dpi=120)
# -

# ## Checks: the steady state within 1 %; Darcy's law at the small drop; compaction at the large one

# +
if comm.rank == 0:
    for cfg, _solution, errors in results:
        for key, tolerance in TOLERANCE.items():
            if key == "flux" and cfg.load.pressure_drop != SMALL:
                tolerance = LARGE_DROP_FLUX
            assert errors[key] < tolerance, (cfg.model.kind, cfg.model.friction, cfg.load.pressure_drop, key, errors)
        if cfg.load.pressure_drop == SMALL:
            assert errors["flux_vs_darcy"] < 0.01, errors
        else:
            assert errors["reference_flux_vs_darcy"] > 0.1 and errors["compaction"] > 0.01, errors
    root_print(f"flow_through: wrote {args.output / 'flow_through.png'}")

# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: light
# ---

# # Self-propulsion by a travelling muscle wave: FEniCSx interval mode vs the reduced equations
#
# A muscle stress travelling along a periodic porous body pushes the solid one way and
# the fluid the other (paper section `sec:self_propulsion`, figures `fig:momenta` and
# `fig:momenta_incompressible`): the momenta M_s and M_f become non-zero while the total
# M = M_s + M_f stays zero.
#
# ## Equations (Eulerian, fixed mesh; docs/formulation.md, section 2)
# $$ \partial_t(\rho_f g u_f) + \partial_x(\rho_f g u_f^2) = -g\,\partial_x(p + \mu) + K(u_s - u_f), $$
# $$ \partial_t(\rho_s u_s) + \partial_x(\rho_s u_s^2) = g\,\partial_x p - (1-g)\,\partial_x\mu
#    + \partial_x(\sigma_e + \bar s) + K(u_f - u_s), $$
# $$ \partial_t X + X_x u_s = 0, \quad \partial_t Y + Y_x u_f = 0, $$
# with $\rho_s = \rho_s^0 X_x$ and either $1 - g = (1-g_0) X_x$ and
# $\partial_x(g u_f + (1-g) u_s) = 0$ (doubly incompressible, multiplier $\mu$) or
# $g = g_0 Y_x$, $\mu = 0$, $p = \partial V/\partial g$ (compressible matrix).
#
# ## Weak form
# Find $(\xi, \phi, u_f, u_s, \lambda)$ in $P_2^4 \times P_1$ (periodic, dolfinx_mpc) such that,
# with the implicit midpoint rule ($m$: midpoint, momenta differenced in conservation form),
# $$ \int \frac{(\rho_f g u_f)^{n+1} - (\rho_f g u_f)^n}{\Delta t} v_f
#    - \rho_f g u_f^2 \partial_x v_f - K(u_s - u_f) v_f + g\,\partial_x\mu\, v_f \,dx = 0, $$
# and likewise for the solid, with $+\int(\sigma_e + \bar s)\partial_x v_s$, the label
# transport tested with $\eta$, and $\int (g u_f + (1-g) u_s)^{n+1} \partial_x q = 0$.
#
# ## Parameters
# $L = 10$, $\rho_f = \rho_s^0 = 1$, $g_0 = 0.5$, $K = \alpha = \beta = 1$, $W = 1$.
# Doubly incompressible: the paper's wave, $S_0 = 0.1$, $U = 1$. Compressible matrix:
# $S_0 = 0.05$, $U = 0.5$, since the paper's $U = 1$ resonates and loses regularity
# (see the README and demos/paper_1d_figures.py).

# +
import argparse
import sys
import time
from pathlib import Path

import numpy as np

from porodolfinx import plotting
from porodolfinx.config import Config
from porodolfinx.run import solve_interval
from porodolfinx.output1d import write_1d_results
from porodolfinx.parallel import root_print, world
from porodolfinx.reduced1d import solve_reduced

parser = argparse.ArgumentParser(description="self-propulsion in the FEniCSx interval mode")
parser.add_argument("--output", type=Path, default=Path("output/self_propulsion_1d"))
parser.add_argument("--quick", action="store_true", help="coarse mesh and short time (for the test suite)")
args = parser.parse_args(sys.argv[1:] if __name__ == "__main__" else [])

CELLS, DT, T_END = (32, 0.1, 5.0) if args.quick else (256, 0.025, 100.0)
BASE = Config().replace(
    model=dict(g0=0.5, K=1.0, alpha=1.0, beta=1.0, rho_f=1.0, rho_s0=1.0),
    domain=dict(L=10.0, cells=CELLS), time=dict(t_end=T_END, dt=DT), output=dict(interval=0.5),
)
CASES = {
    "doubly_incompressible": dict(model=dict(kind="doubly_incompressible"),
                                  muscle=dict(kind="travelling", S0=0.1, W=1.0, U=1.0)),
    "compressible_matrix": dict(model=dict(kind="compressible_matrix"),
                                muscle=dict(kind="travelling", S0=0.05, W=1.0, U=0.5)),
}
# -

# ## Solve
# The FEniCSx run is distributed over all MPI ranks; the reduced reference (spectral,
# 1024 points) runs on rank 0.

comm = world()
results = {}
for name, changes in CASES.items():
    cfg = BASE.replace(**changes)
    start = time.perf_counter()
    fem = solve_interval(cfg, comm, progress=not args.quick)
    reference = None
    if comm.rank == 0:
        write_1d_results(args.output / name, cfg, fem)
        reference = solve_reduced(cfg.replace(domain=dict(cells=1024), reduced=dict(rtol=1e-11, atol=1e-13)),
                                  progress=False)
    results[name] = (cfg, fem, reference)
    root_print(f"{name}: {fem.message} ({time.perf_counter() - start:.1f} s)")

# ## Momenta: FEniCSx (solid lines) against the reduced equations (dashed)

if comm.rank == 0:
    for name, (cfg, fem, reference) in results.items():
        plotting.plot_momenta(args.output / f"momenta_{name}.png", fem.timeseries, reference=reference.timeseries,
                              title=f"{name}: FEniCSx P2 ({cfg.domain.cells} cells, dt {cfg.time.dt}) vs reduced")
    root_print(f"figures written to {args.output}")

# ## Checks
# The total momentum is conserved to 1e-10 of max |M_s| (conservation form), the solid
# is really propelled, and the FEniCSx momenta follow the reduced ones.

if comm.rank == 0:
    for name, (cfg, fem, reference) in results.items():
        ts, ref = fem.timeseries, reference.timeseries
        assert fem.completed, fem.message
        scale = np.abs(ref["M_s"]).max()
        assert np.abs(ts["M"]).max() <= 1e-10 * np.abs(ts["M_s"]).max(), name
        assert scale > 1e-5, name
        deviation = np.abs(ts["M_s"] - ref["M_s"]).max() / scale
        root_print(f"{name}: max |M_s - M_s(reduced)| / max |M_s(reduced)| = {deviation:.2e}")
        assert deviation < (0.1 if args.quick else 0.02), (name, deviation)
comm.Barrier()

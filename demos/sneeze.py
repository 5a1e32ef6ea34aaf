# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: light
# ---

# # A sponge sneezes
#
# A freshwater sponge (*Ephydatia muelleri*) sits on the substrate in a water bath. Its
# muscle fibres (actin tracts along the body wall, tracts in the osculum's lip) contract in
# the phases of a sneeze (Elliott & Leys 2007): osculum contraction, inflation, canal
# contraction, recovery. The body shrinks and expels water.
#
# Model (doubly incompressible, DESIGN.md sections 2 and 5), on the fixed bath box B, for
# the solid label X = x + xi, velocities u_f, u_s and the multiplier mu:
#
# $$ d_t(\rho_f g u_f) + \nabla\cdot(\rho_f g u_f\otimes u_f) = -g\nabla\mu + K(g)(u_s-u_f) $$
# $$ d_t(\rho_s u_s) + \nabla\cdot(\rho_s u_s\otimes u_s) = -(1-g)\nabla\mu + \nabla\cdot(\sigma_e + s) + K(g)(u_f-u_s) $$
# $$ \nabla\cdot(g u_f + (1-g) u_s) = 0, \qquad d_t X + \nabla X\, u_s = 0 $$
#
# with $1-g = (1-g_0(X))\det\nabla X$, $\rho_s = \rho_{s0}(X)\det\nabla X$, tissue values
# of $g_0$, $\rho_{s0}$ and stiffness inside the body and a trace of solid in the bath
# (a smooth indicator $\chi(X)$ of the body in label space), Kozeny-Carman friction and the
# fibre stress $s = \chi(X)\sum_i T_i(t) w_i(X)\, a_i\otimes a_i$, $a_i = F a_{0,i}/|F a_{0,i}|$.
# Weak form: find $(\xi, u_f, u_s, \mu)$ (P2, P2, P2, P1) such that for all test functions,
# with the implicit midpoint rule,
#
# $$ \int \frac{(\rho_f g u_f)^{n+1} - (\rho_f g u_f)^n}{\Delta t}\cdot v_f
#    - \rho_f g u_f\otimes u_f : \nabla v_f + g\nabla\mu\cdot v_f - K(u_s-u_f)\cdot v_f \,dx
#    + \int_{top} \rho_f g (u_f\cdot n)(u_f\cdot v_f)\,ds + \dots = 0, $$
# $$ \int (g u_f + (1-g) u_s)^{n+1}\cdot\nabla q\,dx = 0 . $$
#
# Boundaries: no slip on the substrate (the sponge is attached), free slip on the bath's
# sides, the bath top open ($\mu = 0$).

# +
import argparse
from pathlib import Path

import numpy as np
from mpi4py import MPI

from porodolfinx.sneeze import run_sneeze
from porodolfinx.sneeze_config import SneezeConfig
from porodolfinx.sneeze_diagnostics import volume_check

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--quick", action="store_true", help="coarse mesh and large steps (about 15 s)")
parser.add_argument("--output", type=Path, default=Path("output") / "sneeze_demo")
args, _ = parser.parse_known_args()

cfg = SneezeConfig()  # physical defaults: a 2 mm x 2.5 mm body in a 6 mm x 5 mm bath, 600 s protocol
if args.quick:
    cfg = cfg.replace(mesh=dict(size_factor=3.0), time=dict(dt=20.0), output=dict(interval=60.0))
# -

# ## Run
# The time series (physical units, see units.json), the XDMF fields for ParaView and the
# plots are written to the output directory.

result = run_sneeze(cfg, args.output, MPI.COMM_WORLD)
series = result.series

# ## What must hold
# The run completes; the solid volume is conserved (the label map is a bijection of the
# box); the body shrinks during the canal contraction and recovers; the water that left
# the body (the seepage flux through its surface) follows the decrease of its volume; no
# net water leaves the bath (consistent flux through the open top).

assert result.completed, result.message
check = volume_check(series, cfg.protocol)  # at the end of the canal contraction
at_canal_end, shrink, solid_drift = check.index, check.shrinkage, check.solid_drift
if MPI.COMM_WORLD.rank == 0:
    print(f"sponge volume decrease at the end of the canal contraction: {shrink:.4f} mm^2 (per mm depth)")
    print(f"water left the body by then: {series['water_left_sponge'][at_canal_end]:.4f}; "
          f"through the osculum: {series['expelled_volume'][at_canal_end]:.4f}")
    print(f"solid volume drift: {solid_drift:.2e} (relative)")
assert shrink > 0.02 * series["sponge_volume"][0]
assert abs(series["water_left_sponge"][at_canal_end] - shrink) < 0.05 * shrink
assert solid_drift < 1e-8
assert np.abs(series["outflow_volume"]).max() <= 1e-12 * shrink

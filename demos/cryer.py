# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: light
# ---

# # Cryer's sphere: sudden compression of a drained poroelastic sphere
#
# A sphere of radius $a$, drained at its surface, is loaded at $t = 0^+$ by a uniform compressive
# surface traction $S_0$. At first nothing can drain: the pore pressure jumps to $p_0 = B S_0$
# everywhere ($B$ is Skempton's coefficient, 1 for incompressible constituents). The outer shell
# then drains and contracts, squeezes the still undrained core, and the centre pressure RISES
# above $p_0$ (the Mandel-Cryer effect) before it decays to zero.
#
# ## Equations and boundaries (porodolfinx.boundary)
# The model's full equations (docs/formulation.md, section 2), both models, on the octant
# $x, y, z \ge 0$ of the sphere (geometry/sphere.py): the three cut planes are mirror planes
# (`Symmetry`: $u_f\cdot n = u_s\cdot n = \xi\cdot n = 0$, tangential traction free), the
# spherical surface is drained and loaded (`Loaded`: pore pressure $0$, the compressive normal
# traction $S_0$ on the skeleton, a sudden `Ramp(0)`).
#
# ## Weak form
# The load enters as $\int_{surface} S_0\, n\cdot v_s\,ds$, the drained surface as the Dirichlet
# condition on the multiplier ($\mu = 0$, or the projected $p = 0$), with the momentum the phases
# carry across it, $\int \rho\,(u\cdot n)\,u\cdot v\,ds$. The time scheme is BDF2 (L-stable); its
# history is dropped after the load's jump, so the second step does not difference across it.
#
# ## Reference (porodolfinx.analytical.Cryer)
# Cryer's series, derived for this code from the spherically symmetric equations (the
# derivation is in the docstring; the form with compressible constituents is Verruijt's, *Theory
# and Problems of Poroelasticity*, 2016): roots of $(1+\beta)\xi^2 + 3\beta(\xi\cot\xi - 1) = 0$,
# $c = k/(1/M + 1/M_{oed})$ the 1D consolidation coefficient. It is checked against a numerical
# Laplace inversion and a radial finite-element solution (tests/test_cryer.py).
#
# ## Parameters
# $a = 1$, $g_0 = 0.5$, $K = 10$, $\alpha = \beta = 1$, shear $= 0.5$ ($\nu = 0.29$),
# $\rho = 10^{-3}$ (the elastic waves are about 1000 times faster than the consolidation),
# $S_0 = 10^{-3}$; 8 cells per radius, $\Delta t = 0.005\,a^2/c$, up to $c t/a^2 = 0.25$.

# +
import argparse
import sys
from pathlib import Path

import numpy as np

from porodolfinx.cryer import run_cryer
from porodolfinx.parallel import root_print, world
from porodolfinx.verification import MODELS, cryer_config, cryer_errors

parser = argparse.ArgumentParser(description="Cryer's sphere")
parser.add_argument("--output", type=Path, default=Path("output/cryer"))
parser.add_argument("--quick", action="store_true", help="coarse mesh and time (for the test suite)")
args = parser.parse_args(sys.argv[1:] if __name__ == "__main__" else [])

CELLS, DT, TIME_FACTOR = (4, 0.01, 0.12) if args.quick else (8, 0.005, 0.25)
# of p0 and of the drained displacement: 2 % and 1 % on the default mesh; the quick run's 4 cells per
# radius measure 5.0 % and 3.0 % (doubly incompressible)
PRESSURE_TOLERANCE, PEAK_TOLERANCE = (0.07, 0.045) if args.quick else (0.02, 0.01)
# -

# +
comm = world()
results = {}
for kind in MODELS:
    cfg = cryer_config(kind, cells=CELLS, dt=DT, time_factor=TIME_FACTOR)
    result = run_cryer(cfg, args.output / kind, comm, progress=False)
    errors = cryer_errors(cfg, result.series)
    results[kind] = errors
    root_print(f"{kind}: centre pressure within {errors['pressure']:.2e} p0 of Cryer's series (from c t/a^2 = "
               f"{errors['compared_from']:.3f}), surface displacement within {errors['displacement']:.2e} of its "
               f"drained value; peak {errors['peak']:.4f} p0 at c t/a^2 = {errors['peak_time']:.4f} (series "
               f"{errors['peak_reference']:.4f} at {errors['peak_time_reference']:.4f})")
# -

# Each run's `cryer.png` (in `output/cryer/<model>/`) shows the centre pressure and the surface
# displacement against the series; `cryer.xdmf` holds the pore pressure and the displacement for
# ParaView.

# +
for kind, errors in results.items():
    assert errors["pressure"] < PRESSURE_TOLERANCE, (kind, errors)
    assert errors["displacement"] < PRESSURE_TOLERANCE, (kind, errors)
    assert errors["peak_error"] < PEAK_TOLERANCE, (kind, errors)
    assert errors["peak"] > 1.0, (kind, "no Mandel-Cryer effect")
assert np.isfinite([e["peak_time"] for e in results.values()]).all()
# -

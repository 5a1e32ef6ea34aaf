"""Manufactured solutions whose source comes from the strong form (tests/strong_form.py), not
from the weak form: a wrong sign or factor in PorousModel.weak_form fails these, while the
weak-form manufactured solutions of test_preconditioner.py only verify the discretisation.

Mutants this catches (each tried on a broken copy of forms.py): the muscle stress flipped in 2D
only and the friction doubled (both models), the multiplier's coupling to the solid dropped and
the solid's convective term with the wrong sign (doubly incompressible; in the compressible
model's short run the convective error stays below the discretisation error).
"""

import pytest
from helpers import observed_orders
from mpi4py import MPI

from porodolfinx.config import Config, config_from_dict
from porodolfinx.manufactured import ManufacturedSolution, run_manufactured

from strong_form import StrongFormForcing

COMM = MPI.COMM_WORLD
SPEED = 2.0  # velocity amplitude: large enough for the convective terms to matter over the run


def config(kind: str, dt: float, steps: int) -> Config:
    return config_from_dict({
        "model": {"kind": kind, "K": 1.0, "g0": 0.5},
        "muscle": {"kind": "patch", "S0": 0.2, "W": 0.3, "T": 1.0, "fibre_angle": 30.0},
        "domain": {"dim": 2}, "time": {"t_end": dt * steps, "dt": dt}, "output": {"interval": dt * steps},
        "solver": {"linear_solver": "mumps", "atol": 1e-11, "rtol": 1e-11}}, Config)


@pytest.mark.parametrize("kind", ["doubly_incompressible", "compressible_matrix"])
def test_strong_form_source_converges_at_the_design_orders(kind):
    """2D, 4/8/16 cells: labels >= 2.7, multiplier >= 1.7, velocities >= 1.6 (8 to 16 cells), the
    orders of the weak-form study: the discrete equations are consistent with the strong form."""
    solution = ManufacturedSolution(omega=2.0, speed=SPEED)
    levels = (4, 8, 16)
    runs = [run_manufactured(config(kind, 0.0025, 4), n, 4, solution, COMM, forcing=StrongFormForcing)
            for n in levels]
    h = [1.0 / n for n in levels]
    errors = {field: [r.errors[field] for r in runs] for field in runs[0].errors}
    if COMM.rank == 0:
        print(kind, {field: observed_orders(h, e).round(2).tolist() for field, e in errors.items()})
    for field, least in (("xi", 2.7), ("phi", 2.7), ("lam", 1.7)):
        orders = observed_orders(h, errors[field])
        assert orders.min() >= least, (field, orders)
    for field in ("u_f", "u_s"):
        orders = observed_orders(h[1:], errors[field][1:])
        assert orders.min() >= 1.6, (field, orders)

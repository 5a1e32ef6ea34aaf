"""The potentials' Cauchy stress at large strain in 2D and 3D against closed forms derived by
hand (PaperPotential's docstring), and the small-strain moduli read off them.

The reference is numpy arithmetic on the hand-derived formulas, not UFL: a wrong factor in a
potential's energy (e.g. the shear term doubled), in the stress formula
sigma = 2 (dV/db) b + (V - g p) I, or a wrong deviatoric projection fails here. Every
potential of the registry must have its closed form in ``CLOSED_FORMS``.
"""

import numpy as np
import pytest
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI

from porodolfinx.potentials import POTENTIALS, stress_and_pressure

pytestmark = pytest.mark.fast  # the whole module is in the quick selection (pytest -m fast)

PARAMETERS = dict(alpha=1.3, beta=0.7, shear=0.4, g0=0.35)
G = 0.45  # the porosity, independent of b (compressible matrix)
TOL = 1e3 * np.finfo(float).eps


def paper_closed_form(F: np.ndarray, g: float, alpha: float, beta: float, shear: float, g0: float):
    """(sigma, p) of PaperPotential for the deformation gradient F (see its docstring)."""
    d = F.shape[0]
    b = F @ F.T
    J = np.sqrt(np.linalg.det(b))
    b_iso = b / np.linalg.det(b) ** (1.0 / d)
    Q = g + (1 - g0) / J - 1
    p = beta * Q
    energy = 0.5 * alpha * (1 / J - 1) ** 2 + 0.5 * shear * (np.trace(b_iso) - d) + 0.5 * beta * Q ** 2
    spherical = -alpha * (1 / J - 1) / J - beta * Q * (1 - g0) / J + energy - g * p
    sigma = spherical * np.eye(d) + shear * (b_iso - np.trace(b_iso) / d * np.eye(d))
    return sigma, p


CLOSED_FORMS = {"paper": paper_closed_form}


def deformation(kind: str, d: int, amount: float) -> np.ndarray:
    F = np.eye(d)
    if kind == "uniaxial":
        F[0, 0] = amount
    elif kind == "shear":
        F[0, 1] = amount
    else:  # dilation
        F = amount * np.eye(d)
    return F


def ufl_stress(potential, F: np.ndarray, g: float, msh):
    """The code's (sigma, p) at a homogeneous F, evaluated by assembly over a unit domain."""
    b = fem.Constant(msh, F @ F.T)
    sigma, p = stress_and_pressure(potential, b, fem.Constant(msh, g))
    dx = ufl.dx(domain=msh, metadata={"quadrature_degree": 0})
    d = F.shape[0]

    def value(expr):
        return msh.comm.allreduce(fem.assemble_scalar(fem.form(expr * dx)), op=MPI.SUM)

    volume = value(fem.Constant(msh, 1.0))
    return np.array([[value(sigma[i, j]) for j in range(d)] for i in range(d)]) / volume, value(p) / volume


@pytest.fixture(scope="module", params=[2, 3])
def box(request):
    d = request.param
    comm = MPI.COMM_WORLD
    return mesh.create_unit_square(comm, 2, 2) if d == 2 else mesh.create_unit_cube(comm, 1, 1, 1)


def test_every_potential_has_a_closed_form():
    assert set(CLOSED_FORMS) == set(POTENTIALS)


@pytest.mark.parametrize("name", sorted(POTENTIALS))
@pytest.mark.parametrize("kind, amount", [("uniaxial", 1.6), ("uniaxial", 0.7), ("shear", 0.8),
                                          ("dilation", 1.25), ("dilation", 0.85)])
def test_large_strain_stress_matches_the_closed_form(name, kind, amount, box):
    """Uniaxial stretch and compression, simple shear and pure dilation, far from small strain."""
    d = box.geometry.dim
    potential = POTENTIALS[name](**PARAMETERS)
    F = deformation(kind, d, amount)
    sigma, p = ufl_stress(potential, F, G, box)
    sigma_hand, p_hand = CLOSED_FORMS[name](F, G, **PARAMETERS)
    scale = np.abs(sigma_hand).max()
    assert scale > 0.05
    assert np.abs(sigma - sigma_hand).max() <= TOL * scale, (sigma, sigma_hand)
    assert abs(p - p_hand) <= TOL * max(abs(p_hand), 1.0)


@pytest.mark.parametrize("name", sorted(POTENTIALS))
def test_small_strain_moduli(name, box):
    """At g = g0 and strain eps: sigma_xy / (2 eps_xy) under simple shear is the shear modulus
    ``shear``; sigma / tr eps under dilation with the porosity held fixed is the bulk modulus
    alpha + beta (1 - g0) (the matrix, and the pore term: p = beta (g - 1 + (1 - g0) det H))."""
    d = box.geometry.dim
    potential = POTENTIALS[name](**PARAMETERS)
    eps = 1e-6
    g0 = PARAMETERS["g0"]
    sigma, _ = ufl_stress(potential, deformation("shear", d, 2 * eps), g0, box)
    assert abs(sigma[0, 1] / (2 * eps) - PARAMETERS["shear"]) <= 1e-5
    sigma, _ = ufl_stress(potential, deformation("dilation", d, 1 + eps), g0, box)
    bulk = sigma[0, 0] / (d * eps)
    assert abs(bulk - (PARAMETERS["alpha"] + PARAMETERS["beta"] * (1 - g0))) <= 1e-5 * bulk
    assert np.abs(sigma - sigma[0, 0] * np.eye(d)).max() <= 1e-10

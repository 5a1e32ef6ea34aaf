"""Friction laws and the fibre-aligned active stress."""

import numpy as np
import pytest
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI

from porodolfinx.friction import ConstantFriction, FrictionError, KozenyCarmanFriction
from porodolfinx.kinematics import LabelKinematics
from porodolfinx.muscle import fibre_stress

from test_potentials import integrate


def test_kozeny_carman_is_mu_g2_over_permeability_and_vanishes_in_free_water():
    law = KozenyCarmanFriction(mu_f=2.0, k0=0.5)
    g = np.array([0.2, 0.5, 0.9, 0.999])
    assert np.allclose(law.coefficient(g), 2.0 * g ** 2 / law.permeability(g))
    assert np.allclose(law.coefficient(g), 2.0 * (1 - g) ** 2 / (0.5 * g))
    assert law.coefficient(1.0) == 0.0
    assert np.all(np.diff(law.coefficient(g)) < 0)  # more porous, less friction
    assert ConstantFriction(3.0).coefficient(0.7) == 3.0


@pytest.mark.parametrize("law, kwargs, key", [(ConstantFriction, {"K": -1.0}, "K"),
                                              (KozenyCarmanFriction, {"mu_f": 0.0}, "mu_f"),
                                              (KozenyCarmanFriction, {"k0": -2.0}, "k0")])
def test_bad_friction_parameters(law, kwargs, key):
    with pytest.raises(FrictionError, match=rf"\[friction\] {key} = "):
        law(**kwargs)


@pytest.mark.parametrize("case", ["undeformed", "rotated", "stretched"])
def test_fibre_stress_follows_the_pushed_forward_fibre(case):
    """s = T a (x) a with a = F a0 / |F a0|: unit fibre, carried by rotations and stretches."""
    msh = mesh.create_unit_square(MPI.COMM_WORLD, 2, 2)
    angle = 0.4
    R = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    F_exact = {"undeformed": np.eye(2), "rotated": R, "stretched": np.diag([2.0, 1.0])}[case]
    H = np.linalg.inv(F_exact)  # grad X of the affine label X = H x
    displacement = fem.Function(fem.VectorFunctionSpace(msh, ("Lagrange", 1)))  # affine: exact in P1
    displacement.interpolate(lambda x: (H - np.eye(2)) @ x[:2])
    a0 = np.array([1.0, 1.0]) / np.sqrt(2.0)
    tension = 1.7
    s = fibre_stress(tension, ufl.as_vector(a0.tolist()), LabelKinematics(displacement))
    a = F_exact @ a0 / np.linalg.norm(F_exact @ a0)
    expected = tension * np.outer(a, a)
    computed = np.array([[integrate(s[i, j], msh) for j in range(2)] for i in range(2)])
    assert np.allclose(computed, expected, atol=1e-13)
    assert abs(np.trace(computed) - tension) < 1e-13


def test_fibre_array_is_normalised_and_matches_the_angle():
    import ufl
    from dolfinx import mesh as dmesh
    from dolfinx import fem
    from mpi4py import MPI

    from porodolfinx.config import MuscleConfig
    from porodolfinx.muscle import fibre_direction

    msh = dmesh.create_unit_square(MPI.COMM_SELF, 1, 1)
    by_array = fibre_direction(MuscleConfig(fibre=(2.0, 2.0)), 2)
    by_angle = fibre_direction(MuscleConfig(fibre_angle=45.0), 2)
    difference = ufl.dot(by_array - by_angle, by_array - by_angle) * ufl.dx(domain=msh)
    assert fem.assemble_scalar(fem.form(difference)) < 1e-30
    assert abs(fem.assemble_scalar(fem.form(ufl.dot(by_array, by_array) * ufl.dx(domain=msh))) - 1) < 1e-15


"""Matrices on the component blocks their forms couple (porodolfinx.sparsity), serial and on 2 ranks."""

import numpy as np
import pytest
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI
from petsc4py import PETSc

from helpers import cut_against_full

pytestmark = pytest.mark.fast  # the whole module is in the quick selection (pytest -m fast)
from porodolfinx.sparsity import component_of_dof, coupled_components

COMM = MPI.COMM_WORLD


def _mixed_space():
    msh = mesh.create_unit_square(COMM, 4, 4)
    vector = ufl.VectorElement("Lagrange", msh.ufl_cell(), 2)
    W = fem.FunctionSpace(msh, ufl.MixedElement([vector, vector, ufl.FiniteElement("Lagrange", msh.ufl_cell(), 1)]))
    collapsed = [W.sub(i).collapse() for i in range(3)]
    return msh, W, component_of_dof(W, collapsed, COMM)


def test_components_number_the_fields_in_order():
    """Components 0-1, 2-3 and 4: the two vector fields' components and the scalar, each dof once."""
    _, W, component = _mixed_space()
    counts = np.bincount(component, minlength=5)
    assert counts.sum() == W.dofmap.index_map.size_global
    assert counts[0] == counts[1] == counts[2] == counts[3] > counts[4] > 0


def test_coupled_components_of_a_form_of_known_structure():
    """A form whose couplings are known by construction: the first field's mass (each component
    with itself), one term through a coefficient that is zero in this state (test component 0,
    trial component 3), one through a zero constant (test 2, trial 4), the scalar's Laplacian.
    The sampled blocks must be exactly these. Bugs it catches: kernels called at the unperturbed
    state (the two terms at zero are missed), test and trial swapped ((3, 0) instead of (0, 3))."""
    msh, W, component = _mixed_space()
    a, b, p = ufl.split(ufl.TrialFunction(W))
    va, vb, q = ufl.split(ufl.TestFunction(W))
    at_rest = fem.Function(fem.FunctionSpace(msh, ("Lagrange", 1)))  # zero
    off = fem.Constant(msh, PETSc.ScalarType(0.0))
    form = fem.form((ufl.inner(a, va) + at_rest * b[1] * va[0] + off * p * vb[0]
                     + ufl.inner(ufl.grad(p), ufl.grad(q))) * ufl.dx)
    expected = np.zeros((5, 5), dtype=bool)
    for pair in ((0, 0), (1, 1), (0, 3), (2, 4), (4, 4)):
        expected[pair] = True
    coupled = coupled_components(form, component, COMM)
    assert np.array_equal(coupled, expected), np.argwhere(coupled != expected)


def test_jacobian_under_the_plate_constraint_holds_every_entry():
    """The Mandel column's rigid plate makes u_f . n a slave of u_s . n: the constraint moves
    the fluid label's couplings with u_f onto u_s, a block the form itself does not couple.
    Assembled after two steps, the cut Jacobian must equal the full-pattern one entry by entry,
    on fewer than 60 % of its entries, none allocated outside the cut pattern. Bug it catches:
    the constraint closure left out (PETSc then allocates the (phi, u_s) entries the constraint
    moves outside the pattern: 98 entries, serial and on 2 ranks)."""
    from porodolfinx.column import ColumnBox
    from porodolfinx.verification import mandel_config

    stepper = ColumnBox(mandel_config(cells=4, dt=0.05, time_factor=0.05)).build(COMM)
    assert stepper.mpc.num_local_slaves > 0 or COMM.size > 1
    for _ in range(2):
        stepper.step()
    scale, difference, full_nonzeros = cut_against_full(stepper, stepper.J, stepper.A)
    assert scale > 0 and difference <= 1e-14 * scale
    assert stepper.A.getInfo()["nz_used"] < 0.6 * full_nonzeros
    assert stepper.pattern_growth == 0

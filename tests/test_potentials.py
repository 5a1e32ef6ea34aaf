"""UFL kinematics and potentials: exact reduction to the paper's 1D formulas, objectivity."""

import numpy as np
import pytest
from dolfinx import fem, mesh
from mpi4py import MPI

from porodolfinx.kinematics import LabelKinematics, porosity_from_fluid_label, solid_fraction
from porodolfinx.potentials import PaperPotential, PotentialError, stress_and_pressure

from helpers import integrate

pytestmark = pytest.mark.fast  # the whole module is in the quick selection (pytest -m fast)

ALPHA, BETA, SHEAR, G0 = 1.3, 0.7, 0.4, 0.35


def test_1d_reduces_to_the_papers_stress_and_corrected_pressure():
    """sigma_e = `_sp_sigma_e_2`; p = beta (Q - 1) (`_sp_pressure_0`), not `_sp_pressure_1`."""
    L = 2.0
    msh = mesh.create_interval(MPI.COMM_WORLD, 32, [-L, L])
    V = fem.VectorFunctionSpace(msh, ("Lagrange", 2))  # dim 1: grad has shape (1, 1)
    xi, phi = fem.Function(V), fem.Function(V)
    xi.interpolate(lambda x: 0.2 * np.sin(np.pi * x[:1] / L))
    phi.interpolate(lambda x: -0.15 * np.cos(np.pi * x[:1] / L) + 0.1 * np.sin(2 * np.pi * x[:1] / L))
    solid, fluid = LabelKinematics(xi), LabelKinematics(phi)
    with pytest.raises(ValueError, match="VectorFunctionSpace"):
        LabelKinematics(fem.Function(fem.FunctionSpace(msh, ("Lagrange", 2))))
    g = porosity_from_fluid_label(fluid, G0)
    sigma, p = stress_and_pressure(PaperPotential(ALPHA, BETA, SHEAR, G0), solid.b, g)
    Xx, Yx = 1 + xi[0].dx(0), 1 + phi[0].dx(0)
    Q = G0 * Yx + (1 - G0) * Xx
    sigma_paper = -ALPHA / 2 * (Xx ** 2 - 1) - BETA / 2 * (Q ** 2 - 1)
    p_paper = BETA * (Q - 1)
    p_printed = BETA * G0 * (Q - 1)
    norm = integrate(sigma_paper ** 2, msh) ** 0.5
    assert integrate((sigma[0, 0] - sigma_paper) ** 2, msh) ** 0.5 < 1e-12 * norm
    assert integrate((p - p_paper) ** 2, msh) ** 0.5 < 1e-12 * integrate(p_paper ** 2, msh) ** 0.5
    assert integrate((p - p_printed) ** 2, msh) ** 0.5 > 0.5 * integrate(p_paper ** 2, msh) ** 0.5


def _constant_tensor(msh, array):
    return fem.Constant(msh, np.asarray(array, dtype=np.float64))


def _rotation(dim, rng):
    q, _ = np.linalg.qr(rng.standard_normal((dim, dim)))
    return q * np.sign(np.linalg.det(q))


@pytest.mark.parametrize("dim", [2, 3])
def test_objective_and_stress_free_in_the_reference_state(dim):
    rng = np.random.default_rng(7)
    comm = MPI.COMM_WORLD
    msh = mesh.create_unit_square(comm, 2, 2) if dim == 2 else mesh.create_unit_cube(comm, 1, 1, 1)
    potential = PaperPotential(ALPHA, BETA, SHEAR, G0)
    a = rng.standard_normal((dim, dim)) * 0.3 + np.eye(dim)
    a = comm.bcast(a, root=0)
    R = comm.bcast(_rotation(dim, rng), root=0)
    b = a @ a.T  # SPD Finger tensor
    g = 0.4
    volume = integrate(1.0, msh)

    def evaluate(b_array, g_value):
        sigma, p = stress_and_pressure(potential, _constant_tensor(msh, b_array), fem.Constant(msh, g_value))
        energy = potential.energy(_constant_tensor(msh, b_array), fem.Constant(msh, g_value))
        s = np.array([[integrate(sigma[i, j], msh) / volume for j in range(dim)] for i in range(dim)])
        return s, integrate(p, msh) / volume, integrate(energy, msh) / volume

    s0, p0, e0 = evaluate(np.eye(dim), G0)
    assert np.abs(s0).max() < 1e-14 and abs(p0) < 1e-14 and abs(e0) < 1e-14
    s1, p1, e1 = evaluate(b, g)
    s2, p2, e2 = evaluate(R @ b @ R.T, g)
    assert np.abs(s1).max() > 1e-2
    assert np.allclose(s1, s1.T, atol=1e-13)
    assert np.allclose(s2, R @ s1 @ R.T, atol=1e-12)
    assert abs(p2 - p1) < 1e-12 and abs(e2 - e1) < 1e-12


def test_doubly_incompressible_porosity_makes_the_beta_term_vanish():
    """With 1 - g = (1 - g0) det H the pore term and p vanish identically (2D)."""
    msh = mesh.create_unit_square(MPI.COMM_WORLD, 4, 4)
    V = fem.VectorFunctionSpace(msh, ("Lagrange", 2))
    xi = fem.Function(V)
    xi.interpolate(lambda x: np.vstack([0.1 * np.sin(np.pi * x[0]) * x[1], 0.05 * np.cos(np.pi * x[1])]))
    solid = LabelKinematics(xi)
    g = 1 - solid_fraction(solid, G0)
    _, p = stress_and_pressure(PaperPotential(ALPHA, BETA, SHEAR, G0), solid.b, g)
    assert integrate(p ** 2, msh) ** 0.5 < 1e-13
    assert integrate((solid.det_H - 1) ** 2, msh) > 1e-6


@pytest.mark.parametrize("key, value", [("alpha", 0.0), ("shear", -1.0), ("beta", -0.1), ("g0", 1.0)])
def test_bad_potential_parameters(key, value):
    with pytest.raises(PotentialError, match=rf"\[potential\] {key} = "):
        PaperPotential(**{key: value})


def test_doubly_incompressible_model_refuses_a_potential_with_pore_pressure(monkeypatch):
    """The doubly incompressible weak form drops g grad p, exact only where dV/dg vanishes on the
    solid constraint. A potential that does not declare so is refused for that model (and
    accepted for the compressible matrix); every registered potential that declares it has
    p = 0 on the constraint at a large random deformation."""
    import dataclasses

    from porodolfinx import config as config_module
    from porodolfinx import potentials as potentials_module
    from porodolfinx.config import Config
    from porodolfinx.forms import PorousModel

    @dataclasses.dataclass(frozen=True)
    class PorePressurePotential(PaperPotential):
        pressure_free_on_solid_constraint = False

        def energy(self, b, g, g0=None):
            return super().energy(b, g, g0) + 0.5 * self.beta * g ** 2

    monkeypatch.setitem(potentials_module.POTENTIALS, "pore_pressure", PorePressurePotential)
    monkeypatch.setattr(config_module, "POTENTIAL_KINDS", config_module.POTENTIAL_KINDS + ("pore_pressure",))
    msh = mesh.create_unit_square(MPI.COMM_WORLD, 2, 2)
    dt = fem.Constant(msh, 0.1)
    base = Config().replace(domain=dict(dim=2), muscle=dict(kind="none"))
    with pytest.raises(PotentialError, match=r"\[model\] potential = 'pore_pressure': its pore pressure"):
        PorousModel(base.replace(model=dict(kind="doubly_incompressible", potential="pore_pressure")), msh, dt)
    PorousModel(base.replace(model=dict(kind="compressible_matrix", potential="pore_pressure")), msh, dt)

    V = fem.VectorFunctionSpace(msh, ("Lagrange", 2))
    xi = fem.Function(V)
    xi.interpolate(lambda x: np.vstack([0.3 * np.sin(3 * x[0]) * x[1], -0.2 * np.cos(2 * x[1]) * x[0]]))
    solid = LabelKinematics(xi)
    for name, potential_class in potentials_module.POTENTIALS.items():
        if getattr(potential_class, "pressure_free_on_solid_constraint", False):
            _, p = stress_and_pressure(potential_class(ALPHA, BETA, SHEAR, G0), solid.b, 1 - solid_fraction(solid, G0))
            assert integrate(p ** 2, msh) ** 0.5 < 1e-13, name

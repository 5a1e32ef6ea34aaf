"""Friction laws and the fibre-aligned active stress."""

import numpy as np
import pytest
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI

from porodolfinx.friction import ConstantFriction, FrictionError, KozenyCarmanFriction
from porodolfinx.kinematics import LabelKinematics
from porodolfinx.muscle import fibre_stress

from helpers import integrate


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


def test_friction_law_is_K_at_g0_and_follows_kozeny_carman():
    """[model] friction = "kozeny_carman": K(g0) = [model] K, and K(g) / K(g0) is the
    Kozeny-Carman ratio of K = mu g^2 / k(g), k = k0 g^3 / (1-g)^2 (docs/formulation.md, section 5):
    (1-g)^2 g0 / ((1-g0)^2 g), written here from the formula, not from the code."""
    from porodolfinx.config import ModelConfig
    from porodolfinx.friction import friction_law

    K, g0 = 2.5, 0.4
    law = friction_law(ModelConfig(friction="kozeny_carman", K=K, g0=g0))
    eps = 10 * np.finfo(float).eps
    assert abs(law.coefficient(g0) - K) <= eps * K
    g = np.array([0.1, 0.3, 0.5, 0.8, 0.99])
    assert np.allclose(law.coefficient(g), K * (1 - g) ** 2 * g0 / ((1 - g0) ** 2 * g), rtol=eps, atol=0)
    assert friction_law(ModelConfig(friction="constant", K=K, g0=g0)).coefficient(0.9) == K


def test_kozeny_carman_run_has_the_reduced_solvers_linear_damping(comm):
    """A small standing mode (amplitude 1e-3, overdamped: K/g0 = 2 against a wave frequency 0.26)
    with Kozeny-Carman friction decays as the reduced solver's constant-friction run with the
    same K(g0): at linear order only K(g0) matters. The FEniCSx profiles stay within 0.3 % of
    the reduced ones over t = 10 (measured 0.006 %); a law off by a factor 2 at g0 differs by 10 %."""
    from porodolfinx.config import Config
    from porodolfinx.run import solve_interval
    from porodolfinx.reduced1d import solve_reduced

    cfg = Config().replace(model=dict(kind="doubly_incompressible", K=1.0, g0=0.5), muscle=dict(kind="none"),
                           domain=dict(cells=64), initial=dict(kind="mode", amplitude=1e-3, mode=1),
                           time=dict(t_end=10.0, dt=0.05), output=dict(interval=2.0))
    fem_run = solve_interval(cfg.replace(model=dict(friction="kozeny_carman")), comm, progress=False)
    reduced = comm.bcast(solve_reduced(cfg, progress=False) if comm.rank == 0 else None, root=0)
    if comm.rank == 0:
        scale = np.abs(reduced.xi).max()
        assert np.abs(fem_run.xi[-1]).max() < 0.9 * np.abs(fem_run.xi[0]).max()  # it did decay
        assert np.abs(fem_run.xi - reduced.xi).max() <= 3e-3 * scale


@pytest.mark.parametrize("kind", ["doubly_incompressible", "compressible_matrix"])
@pytest.mark.parametrize("angle", [30.0, 120.0])
def test_fibre_stress_contracts_the_tissue_along_the_fibre(kind, angle, comm):
    """The muscle patch with fibres at ``angle`` (2D periodic box): after 0.2 time units the
    solid displacement -xi, weighted around the patch, has its contracting principal direction
    (the negative eigenvalue of the symmetrised moment int w (x - c) (x) (-xi)) along the fibre
    (measured within 2 degrees), the other direction nearly free. A flipped muscle sign (in 2D
    only: 1D runs would not see it) expands instead; a fibre normal in place of the tangent turns
    the direction by 90 degrees."""
    import ufl
    from dolfinx import fem

    from porodolfinx.config import Config, config_from_dict
    from porodolfinx.forms import Fields
    from porodolfinx.interval import interval_stepper

    cfg = config_from_dict({"model": {"kind": kind},
                            "muscle": {"kind": "patch", "S0": 0.1, "W": 0.25, "T": 10.0, "fibre_angle": angle},
                            "domain": {"dim": 2, "L": 0.5, "cells": 12, "cross_cells": 12, "width": 1.0},
                            "time": {"t_end": 0.2, "dt": 0.05}, "output": {"interval": 0.2}}, Config)
    stepper = interval_stepper(cfg, comm)
    for _ in range(4):
        stepper.step()
    f = Fields.of(stepper.w)
    r = ufl.SpatialCoordinate(stepper.msh) - ufl.as_vector([0.0, 0.5])
    weight = ufl.exp(-ufl.dot(r, r) / 0.25 ** 2)
    moment = np.array([[stepper.integral(fem.form(-weight * r[i] * f.xi[j] * stepper.model.dx)) for j in range(2)]
                       for i in range(2)])
    values, vectors = np.linalg.eigh(0.5 * (moment + moment.T))
    fibre = np.array([np.cos(np.radians(angle)), np.sin(np.radians(angle))])
    assert values[0] < 0 and values[0] < -3 * abs(values[1]), values
    assert abs(vectors[:, 0] @ fibre) > np.cos(np.radians(5.0)), (vectors[:, 0], fibre)


def test_fibre_direction_is_the_tangent_of_the_analytic_fibre():
    """At points beside every fibre of the sponge (2D tracts, 3D tracts and rings), the reference
    direction a0 is the fibre's tangent computed here from its end points or centre (|a0 . t| = 1,
    a0 . n = 0), not merely a unit vector."""
    from geometry.sponge import SpongeGeometry
    from porodolfinx.fibres import HoopFibre, RingFibre, SegmentFibre, reference_direction

    rng = np.random.default_rng(3)
    eps = 1e3 * np.finfo(float).eps
    for dim in (2, 3):
        fibres = SpongeGeometry(dim=dim).fibres()
        assert fibres
        for fibre in fibres:
            if isinstance(fibre, HoopFibre):  # a ring's section: no in-plane tangent (its pull: below)
                continue
            for _ in range(5):
                s = rng.uniform(0.1, 0.9)
                if isinstance(fibre, SegmentFibre):
                    start, end = np.asarray(fibre.start, float), np.asarray(fibre.end, float)
                    tangent = (end - start) / np.linalg.norm(end - start)
                    on = start + s * (end - start)
                else:
                    assert isinstance(fibre, RingFibre)
                    theta = 2 * np.pi * s
                    centre = np.asarray(fibre.centre, float)
                    tangent = np.array([-np.sin(theta), np.cos(theta), 0.0])
                    on = centre + fibre.radius * np.array([np.cos(theta), np.sin(theta), 0.0])
                normal = rng.standard_normal(dim)
                normal -= (normal @ tangent) * tangent
                normal /= np.linalg.norm(normal)
                point = on + 0.01 * normal
                a0, _ = reference_direction([fibre], point.reshape(dim, 1), 0.15)
                a0 = a0[:, 0]
                assert abs(abs(a0 @ tangent) - 1) <= eps, (fibre, a0, tangent)
                assert abs(a0 @ normal) <= eps, (fibre, a0, normal)

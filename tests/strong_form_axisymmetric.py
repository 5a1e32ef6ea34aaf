"""The strong form of both models in cylindrical coordinates (r, z), no swirl, written out here
component by component, independently of porodolfinx.coordinates and PorousModel.weak_form: the
source of the axisymmetric manufactured solutions.

Operators (physical components, tensors in the order r, z, theta; (div T)_i = d_j T_ij):

    (div T)_r = d_r T_rr + d_z T_rz + (T_rr - T_tt) / r
    (div T)_z = d_r T_zr + d_z T_zz + T_zr / r
    div w     = (1 / r) d_r (r w_r) + d_z w_z
    grad X    = [[d_r R, d_z R, 0], [d_r Z, d_z Z, 0], [0, 0, R / r]]   for the label (R, Z)

and the source is int R . v 2 pi r dr dz with this file's own weight (not the model's measure).
The fields (:class:`AxisymmetricSolution`) are smooth bodies of revolution: radial components odd
in r (r times a function of r^2), axial ones and the multiplier even. Shared with the code are
only the potential's stress (test_constitutive.py checks it against closed forms) and the
muscle's tension field T(t, X).
"""

import math

import numpy as np
import ufl
from dolfinx import mesh

from porodolfinx.forms import Fields
from porodolfinx.manufactured import ManufacturedBox, ManufacturedForcing, ManufacturedSolution
from porodolfinx.potentials import PaperPotential, stress_and_pressure


class AxisymmetricSolution(ManufacturedSolution):
    """The shapes a, b (labels), e, f (velocities), m (multiplier) as fields of (r, z) regular
    on the axis; the time courses of :class:`ManufacturedSolution`."""

    def _shapes(self, x):
        r, z = x[0], x[1]
        pi = math.pi
        q = r ** 2
        a = ufl.as_vector([r * ufl.sin(pi * z + 1.0) * (1 - 0.4 * q), ufl.cos(0.5 * pi * q + 0.5) * ufl.sin(pi * z + 0.3)])
        b = ufl.as_vector([-r * ufl.cos(pi * z) * (0.8 + 0.3 * q), ufl.sin(0.5 * pi * q + 0.4) * ufl.cos(pi * z + 0.5)])
        e = ufl.as_vector([r * (ufl.sin(pi * z) + 0.5) * (1 - 0.3 * q), ufl.cos(0.5 * pi * q) + 0.5 * ufl.sin(pi * z)])
        f = ufl.as_vector([r * ufl.cos(pi * z) * ufl.sin(0.5 * pi * q + 0.3), ufl.cos(0.5 * pi * q + 0.2) * ufl.sin(pi * z + 0.3)])
        m = ufl.sin(0.5 * pi * q + 0.2) * ufl.cos(pi * z)
        return a, b, e, f, m


class AxisymmetricBox(ManufacturedBox):
    """The manufactured run on the meridional square (r, z) in [0, 1] x [0, 1], the axis its left side."""

    def mesh(self, comm):
        return mesh.create_rectangle(comm, [np.array([0.0, 0.0]), np.array([1.0, 1.0])], [self.cells] * 2,
                                     mesh.CellType.triangle)


def tensor_divergence(T, r):
    """(div T)_r, (div T)_z of a 3 x 3 tensor field in cylindrical components."""
    return ufl.as_vector([T[0, 0].dx(0) + T[0, 1].dx(1) + (T[0, 0] - T[2, 2]) / r,
                          T[1, 0].dx(0) + T[1, 1].dx(1) + T[1, 0] / r])


def vector_divergence(w, r):
    return (r * w[0]).dx(0) / r + w[1].dx(1)


def label_gradient(displacement, x):
    """grad X of the label (R, Z) = (r, z) + displacement, with the hoop stretch R / r."""
    r = x[0]
    R, Z = r + displacement[0], x[1] + displacement[1]
    return ufl.as_matrix([[R.dx(0), R.dx(1), 0], [Z.dx(0), Z.dx(1), 0], [0, 0, R / r]])


def momentum_flux(density_velocity, u):
    """rho u (x) u as a 3 x 3 cylindrical tensor (no swirl)."""
    return ufl.as_matrix([[density_velocity[0] * u[0], density_velocity[0] * u[1], 0],
                          [density_velocity[1] * u[0], density_velocity[1] * u[1], 0], [0, 0, 0]])


class AxisymmetricStrongForcing(ManufacturedForcing):
    """The source int R(exact) . test 2 pi r dr dz, R the cylindrical strong residual at the step's
    evaluation time (the constraint at its end). ``fibre``: the muscle's reference direction
    (a_r, a_z, a_theta), as the configuration's ``[muscle] fibre``."""

    def residual(self, model, tests):
        eta_s, eta_f, v_f, v_s, q = tests.xi, tests.phi, tests.u_f, tests.u_s, tests.lam
        cfg, x, sol = model.cfg, self.x, self.solution
        m = cfg.model
        r = x[0]
        t = ufl.variable(self.t_mid)
        mid = sol.fields(x, t)
        end = sol.fields(x, self.t_new)

        def porosity(f):
            if model.doubly:
                return 1 - (1 - m.g0) * ufl.det(label_gradient(f.xi, x))
            return m.g0 * ufl.det(label_gradient(f.phi, x))

        g = porosity(mid)
        H = label_gradient(mid.xi, x)
        rho_s = m.rho_s0 * ufl.det(H)
        fluid_momentum = m.rho_f * g * mid.u_f
        solid_momentum = rho_s * mid.u_s
        F = ufl.inv(H)
        b = F * F.T
        potential = PaperPotential(alpha=m.alpha, beta=m.beta, shear=m.shear, g0=m.g0)
        sigma, p_potential = stress_and_pressure(potential, b, g)
        a0 = np.asarray(cfg.muscle.fibre, float)
        pushed = F * ufl.as_vector((a0 / np.linalg.norm(a0)).tolist())
        tension = model.muscle.tension.expression(x + mid.xi)
        s = tension * ufl.outer(pushed, pushed) / ufl.dot(pushed, pushed)
        K = m.K
        lam = mid.lam
        grad_lam = ufl.grad(lam)

        R_f = (ufl.diff(fluid_momentum, t) + tensor_divergence(momentum_flux(fluid_momentum, mid.u_f), r)
               + g * grad_lam - K * (mid.u_s - mid.u_f))
        R_s = (ufl.diff(solid_momentum, t) + tensor_divergence(momentum_flux(solid_momentum, mid.u_s), r)
               - tensor_divergence(sigma + s, r) - K * (mid.u_f - mid.u_s))
        if model.doubly:
            R_s += (1 - g) * grad_lam
            g_end = porosity(end)
            R_q = -vector_divergence(g_end * end.u_f + (1 - g_end) * end.u_s, r)
        else:
            R_s -= g * grad_lam
            R_q = lam - p_potential
        planar = ufl.Identity(2)
        R_xi = ufl.diff(mid.xi, t) + (planar + ufl.grad(mid.xi)) * mid.u_s
        R_phi = ufl.diff(mid.phi, t) + (planar + ufl.grad(mid.phi)) * mid.u_f
        dx = ufl.dx(domain=model.msh, metadata=model.dx.measure.metadata())
        return (ufl.inner(R_f, v_f) + ufl.inner(R_s, v_s) + ufl.inner(R_xi, eta_s) + ufl.inner(R_phi, eta_f)
                + R_q * q) * 2 * math.pi * r * dx


class StaticSolution(ManufacturedSolution):
    """A state at rest: the labels ``displacement(x)`` (UFL, time-independent), no velocities, the
    multiplier ``multiplier_value`` (a constant)."""

    def __init__(self, displacement, multiplier_value: float = 0.0):
        super().__init__()
        object.__setattr__(self, "_displacement", displacement)
        object.__setattr__(self, "_multiplier", multiplier_value)

    def fields(self, x, t) -> Fields:
        xi = self._displacement(x)
        still = x[0] - x[0]  # a zero field (UFL folds a literal 0 into an expression without a domain)
        zero = ufl.as_vector([still, still])
        return Fields(xi=xi, phi=xi, u_f=zero, u_s=zero, lam=self._multiplier + still)


class TranslationSolution(ManufacturedSolution):
    """Both phases in rigid axial translation at ``speed``: u = (0, U), xi = phi = (0, -U t), mu = 0."""

    def fields(self, x, t) -> Fields:
        U = self.speed
        still = x[0] - x[0]  # a zero field (as in StaticSolution)
        return Fields(xi=ufl.as_vector([still, -U * t + still]), phi=ufl.as_vector([still, -U * t + still]),
                      u_f=ufl.as_vector([still, U + still]), u_s=ufl.as_vector([still, U + still]), lam=still)


class NoSource(ManufacturedForcing):
    """No source: the exact fields must solve the unforced equations (boundary values only)."""

    def residual(self, model, tests):
        from dolfinx import fem

        return fem.Constant(model.msh, 0.0) * tests.lam * model.dx

"""The strong form of both models (docs/formulation.md, section 2), written out here in UFL independently
of porodolfinx.forms.PorousModel.weak_form, as the source of a manufactured solution.

Time derivatives are taken by UFL differentiation of the exact fields with respect to time,
spatial ones by ufl.grad / ufl.div of the exact fields; the kinematics (g, rho_s from det grad X
or det grad Y), friction and the muscle push-forward are written again here. Shared with the
code are only the potential's stress (checked against hand-derived closed forms in
test_constitutive.py) and the muscle's tension field T(t, X) (a prescribed input). Because every
field is held at its exact value on the boundary, the test functions vanish there and
int R . v dx of the strong residual R is the weak source.
"""

import numpy as np
import ufl

from porodolfinx.manufactured import ManufacturedForcing
from porodolfinx.potentials import PaperPotential, stress_and_pressure


class StrongFormForcing(ManufacturedForcing):
    """The source int R(exact) . test dx, R the strong residual at the step midpoint (the
    constraint at the step end)."""

    def residual(self, model, tests):
        eta_s, eta_f, v_f, v_s, q = tests.xi, tests.phi, tests.u_f, tests.u_s, tests.lam
        cfg, x, sol = model.cfg, self.x, self.solution
        m = cfg.model
        d = model.dim
        I = ufl.Identity(d)
        t = ufl.variable(self.t_mid)
        mid = sol.fields(x, t)
        end = sol.fields(x, self.t_new)

        def porosity(f):
            if model.doubly:
                return 1 - (1 - m.g0) * ufl.det(I + ufl.grad(f.xi))
            return m.g0 * ufl.det(I + ufl.grad(f.phi))

        g = porosity(mid)
        rho_s = m.rho_s0 * ufl.det(I + ufl.grad(mid.xi))
        fluid_momentum = m.rho_f * g * mid.u_f
        solid_momentum = rho_s * mid.u_s
        H = I + ufl.grad(mid.xi)
        F = ufl.inv(H)
        b = F * F.T
        potential = PaperPotential(alpha=m.alpha, beta=m.beta, shear=m.shear, g0=m.g0)
        sigma, p_potential = stress_and_pressure(potential, b, g)
        angle = np.deg2rad(cfg.muscle.fibre_angle)
        a0 = ufl.as_vector([np.cos(angle), np.sin(angle)] + [0.0] * (d - 2))
        pushed = F * a0
        tension = model.muscle.tension.expression(x + mid.xi)
        s = tension * ufl.outer(pushed, pushed) / ufl.dot(pushed, pushed)
        K = m.K
        lam = mid.lam

        R_f = (ufl.diff(fluid_momentum, t) + ufl.div(ufl.outer(fluid_momentum, mid.u_f)) + g * ufl.grad(lam)
               - K * (mid.u_s - mid.u_f))
        R_s = (ufl.diff(solid_momentum, t) + ufl.div(ufl.outer(solid_momentum, mid.u_s)) - ufl.div(sigma + s)
               - K * (mid.u_f - mid.u_s))
        if model.doubly:
            R_s += (1 - g) * ufl.grad(lam)
            g_end = porosity(end)
            R_q = -ufl.div(g_end * end.u_f + (1 - g_end) * end.u_s)
        else:
            R_s -= g * ufl.grad(lam)
            R_q = lam - p_potential
        R_xi = ufl.diff(mid.xi, t) + H * mid.u_s
        R_phi = ufl.diff(mid.phi, t) + (I + ufl.grad(mid.phi)) * mid.u_f
        return (ufl.inner(R_f, v_f) + ufl.inner(R_s, v_s) + ufl.inner(R_xi, eta_s) + ufl.inner(R_phi, eta_f)
                + R_q * q) * model.dx

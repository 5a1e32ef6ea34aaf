"""Potential energies V(b, g) per current volume, and the stresses they define.

Following the paper, V is written in terms of the Finger tensor b and the porosity g
(equivalently the pore volume v, g = c(b) v with c = c0 / sqrt(det b),
`c_b_particular_neq`). Stresses are derived by UFL, never by hand:

    p       = dV/dg at fixed b                              (`_sp_pressure_0`)
    sigma_e = 2 (dV/db)|_v b + V I = 2 (dV/db)|_g b + (V - g p) I      (`sigma_e`)

The second form follows from dc/db . b = -c/2 I: at fixed v, changing b changes g.
Units: V, sigma_e and p in units of the elastic modulus (dimensionless).
"""

from __future__ import annotations

import dataclasses

import ufl

from .config import ConfigError


class PotentialError(ConfigError):
    """A potential's parameters are out of range."""


@dataclasses.dataclass(frozen=True)
class PaperPotential:
    """Frame-indifferent potential that reduces exactly to `_sp_potential_0` in 1D.

        V = alpha/2 (det H - 1)^2 + shear/2 (tr b_iso - d) + beta/2 (g + (1-g0) det H - 1)^2

    with det H = det(b)^(-1/2) (= X_x in 1D) and b_iso = b / det(b)^(1/d) the isochoric
    Finger tensor (b_iso = 1 in 1D, so the shear term vanishes there). alpha is the
    modulus of volume changes of the matrix, shear its shear modulus, beta the stiffness
    of the pore volume. For the doubly incompressible model (1-g) = (1-g0) det H holds
    identically, so the beta term and p vanish (`pot_incompressible`, `p_sigma_incompressible`).
    Under uniaxial strain in 2D/3D the shear term is shear/2 (X_x + 1/X_x - 2) (2D): such a
    body reproduces the 1D model exactly only with shear = 0.

    Closed form of the stress (derived by hand; tests/test_constitutive.py checks the UFL
    derivation against it). With J = det F = det(b)^(1/2), Q = g + (1-g0)/J - 1:

        p       = beta Q
        sigma_e = [-alpha (1/J - 1)/J - beta Q (1-g0)/J + V - g p] I + shear (b_iso - tr(b_iso)/d I)

    (d/db det(b)^(-1/2) = -1/2 det(b)^(-1/2) b^-1 gives the two 1/J terms; the shear term's
    derivative is det(b)^(-1/d) (I - tr(b)/d b^-1)). So under simple shear F = I + gamma e1 (x) e2
    (J = 1) sigma_12 = shear gamma; under dilation F = lambda I the deviator vanishes; at small
    strain the shear modulus is ``shear`` and the bulk modulus at fixed g is alpha + beta (1-g0);
    the longitudinal (P-wave) modulus of the matrix is alpha + 2 (d-1)/d shear.
    """

    alpha: float = 1.0
    beta: float = 1.0
    shear: float = 0.5
    g0: float = 0.5
    # dV/dg = beta (g + (1-g0) det H - 1) vanishes where 1 - g = (1-g0) det H: the doubly
    # incompressible model may drop its g grad p terms (see require_pressure_free)
    pressure_free_on_solid_constraint = True

    def __post_init__(self):
        if not self.alpha > 0:
            raise PotentialError(f"[potential] alpha = {self.alpha!r}: must be > 0")
        for name in ("beta", "shear"):
            if not getattr(self, name) >= 0:
                raise PotentialError(f"[potential] {name} = {getattr(self, name)!r}: must be >= 0")
        if not 0 < self.g0 < 1:
            raise PotentialError(f"[potential] g0 = {self.g0!r}: must satisfy 0 < g0 < 1")

    def energy(self, b, g, g0=None):
        """V at Finger tensor b and porosity g; ``g0`` (default: the field) may be a UFL field g0(X)."""
        g0 = self.g0 if g0 is None else g0
        d = b.ufl_shape[0]
        det_H = ufl.det(b) ** (-0.5)
        trace_iso = ufl.tr(b) * ufl.det(b) ** (-1.0 / d)
        return (0.5 * self.alpha * (det_H - 1) ** 2 + 0.5 * self.shear * (trace_iso - d)
                + 0.5 * self.beta * (g + (1 - g0) * det_H - 1) ** 2)


def stress_and_pressure(potential, b, g, g0=None, stiffness=1.0):
    """(sigma_e, p) of ``stiffness * potential`` at Finger tensor ``b`` and porosity ``g``, by ufl.diff.

    ``g0`` and ``stiffness`` are material fields (functions of the label, fixed under the
    derivative); the defaults are the potential's own g0 and 1.
    """
    b_var = ufl.variable(b)
    g_var = ufl.variable(g)
    V = stiffness * potential.energy(b_var, g_var, g0)
    p = ufl.diff(V, g_var)
    identity = ufl.Identity(b.ufl_shape[0])
    sigma = 2 * ufl.diff(V, b_var) * b_var + (V - g_var * p) * identity
    return sigma, p


def require_pressure_free(potential, name: str) -> None:
    """The doubly incompressible weak form has no g grad p terms: that is exact only for a
    potential whose pore pressure dV/dg vanishes on the solid constraint 1 - g = (1-g0) det H
    (it declares ``pressure_free_on_solid_constraint``). Any other potential is refused for that
    model rather than silently losing its pore pressure."""
    if not getattr(potential, "pressure_free_on_solid_constraint", False):
        raise PotentialError(f"[model] potential = {name!r}: its pore pressure dV/dg does not vanish on the solid "
                             "constraint 1 - g = (1 - g0) det grad X, which the doubly incompressible model assumes "
                             "(its weak form has no g grad p terms); use [model] kind = 'compressible_matrix'")


POTENTIALS = {"paper": PaperPotential}  # [model] potential; a new potential is one dataclass and one entry


def potential_from_config(model_cfg):
    """The ``[model] potential`` with the model's parameters."""
    return POTENTIALS[model_cfg.potential](alpha=model_cfg.alpha, beta=model_cfg.beta, shear=model_cfg.shear,
                                           g0=model_cfg.g0)

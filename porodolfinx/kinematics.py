"""Kinematics from the solid's back-to-labels map, as UFL expressions (any dimension).

On the fixed Eulerian mesh the solid is tracked by its label X(t, x) = x + xi(t, x)
(docs/formulation.md, section 1, paper `evolution_X`). Everything material follows from grad X:

    H = grad X = I + grad xi          (inverse deformation gradient; in axisymmetric coordinates
                                       3 x 3 with the hoop stretch R / r, porodolfinx.coordinates)
    F = H^-1,  b = F F^T              (Finger tensor, `b_def`)
    J = det F = 1 / det H
    rho_s = rho_s0(X) det H           (`cons_law_elastic`, `rho_g_1_D`)
    1 - g = (1 - g0(X)) det H         (`total_incompress`, doubly incompressible model)
    g = g0(Y) det grad Y              (`cons_law_fluid`, `g_eq`), from the fluid label Y
"""

from __future__ import annotations

import dataclasses

import ufl


def identity(u) -> ufl.core.expr.Expr:
    """The identity of the geometric dimension of ``u``'s domain (never hard-coded)."""
    return ufl.Identity(ufl.domain.extract_unique_domain(u).geometric_dimension())


@dataclasses.dataclass(frozen=True)
class LabelKinematics:
    """Kinematic quantities of a label field X = x + displacement, in the ``coordinates``
    (:mod:`porodolfinx.coordinates`; None: Cartesian)."""

    displacement: ufl.core.expr.Expr
    coordinates: object = None

    def __post_init__(self):
        dim = ufl.domain.extract_unique_domain(self.displacement).geometric_dimension()
        if self.displacement.ufl_shape != (dim,):
            raise ValueError(f"label displacement must be a vector of the geometric dimension {dim} "
                             f"(use a VectorFunctionSpace, also in 1D), got shape {self.displacement.ufl_shape}")

    @property
    def H(self):
        """grad X, the inverse deformation gradient (3 x 3 with the hoop stretch R / r in
        axisymmetric coordinates)."""
        if self.coordinates is None or not self.coordinates.axisymmetric:
            return self.transport
        return self.coordinates.identity() + self.coordinates.grad(self.displacement)

    @property
    def transport(self):
        """The gradient of the label's components in the mesh's coordinates, I + grad xi, which
        transports it: d_t X + (grad X) u = 0 (`evolution_X`; in axisymmetric coordinates the
        meridional 2 x 2 gradient of (R, Z))."""
        return identity(self.displacement) + ufl.grad(self.displacement)

    def pushed_forward(self, reference_direction):
        """F a0 for a reference direction a0 (embedded in the tensors' space: (r, z, 0) for a
        meridional direction in axisymmetric coordinates)."""
        if self.coordinates is not None:
            reference_direction = self.coordinates.vector(reference_direction)
        return self.F * reference_direction

    @property
    def det_H(self):
        return ufl.det(self.H)

    @property
    def F(self):
        return ufl.inv(self.H)

    @property
    def b(self):
        """Finger tensor b = F F^T."""
        return self.F * self.F.T

    @property
    def J(self):
        return 1 / self.det_H

    def transported(self, reference_value):
        """A material density: reference value per reference volume times det H."""
        return reference_value * self.det_H


def solid_fraction(solid: LabelKinematics, g0) -> ufl.core.expr.Expr:
    """1 - g of an incompressible matrix (`total_incompress`)."""
    return (1 - g0) * solid.det_H


def porosity_from_fluid_label(fluid: LabelKinematics, g0) -> ufl.core.expr.Expr:
    """g of an incompressible fluid (`cons_law_fluid`)."""
    return g0 * fluid.det_H

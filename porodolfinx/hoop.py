"""The hoop stiffness of an axisymmetric body, in its plane (2D) section.

A plane section has no hoop strain: a wall pulled towards the axis at its top (the osculum
ring's section, :class:`porodolfinx.fibres.HoopFibre`) bends as a cantilever from its base. In
the axisymmetric body the section stands for, the ring of material at radius R that moves to r
is stretched in the hoop direction by r / R, and its hoop stress holds the wall: a ring's pull
decays within about sqrt(R t) of it (t the wall's thickness), as in the 3D sponge.
:class:`HoopStiffness` adds that energy to the section, a potential force of the
Lagrange-d'Alembert principle whose energy enters E (its power is dE/dt, not ``muscle_power``).

It is a stand-in for the plane section only (``[sponge] coordinates = "cartesian"``): the
axisymmetric (r, z) section, the 2D default, has the hoop strain R / r in its kinematics
(:mod:`porodolfinx.coordinates`) and does not use it. How far the stand-in is from the
axisymmetric model: tests/test_sneeze.py::test_ring_constricts_the_tip_without_bending_the_whole_wall
and the README's table of the ring and the wall.
"""

from __future__ import annotations

import dataclasses
import ufl


class HoopStiffnessError(ValueError):
    """A hoop stiffness parameter outside its domain."""


def young_modulus(bulk: float, shear: float) -> float:
    """E = 9 K G / (3 K + G): the modulus of a thin ring under hoop strain alone (units of K, G)."""
    if not (bulk > 0 and shear >= 0):
        raise HoopStiffnessError(f"bulk = {bulk!r}, shear = {shear!r}: need bulk > 0 and shear >= 0")
    return 9 * bulk * shear / (3 * bulk + shear)


@dataclasses.dataclass(frozen=True)
class HoopStiffness:
    """psi = 1/2 E(X) ((x_0 - X_0) / R)^2 per label volume, the hoop strain energy of the ring at
    the label X about the axis x_0 = 0, with R = max(|X_0|, ``radius_floor``) (the floor bounds
    it at the axis, where the symmetric section does not move horizontally) and E(X) =
    ``modulus`` times the material's stiffness field (tissue 1, the bath's trace solid its
    fraction). Stored per current volume as det(grad X) psi; the force on the solid is
    -det(grad X) dpsi/dx_0 e_0 = -det(grad X) E (x_0 - X_0) / R^2 e_0 (per current volume).

    modulus: Young's modulus in the stress unit of the model (:func:`young_modulus`);
    radius_floor: in the mesh's length unit, > 0."""

    modulus: float
    radius_floor: float

    def __post_init__(self):
        if not self.modulus > 0:
            raise HoopStiffnessError(f"modulus = {self.modulus!r}: must be > 0")
        if not self.radius_floor > 0:
            raise HoopStiffnessError(f"radius_floor = {self.radius_floor!r}: must be > 0")

    def _energy(self, model, f, radial_displacement) -> ufl.core.expr.Expr:
        """psi per label volume as a function of the horizontal displacement x_0 - X_0."""
        X = model.label(f)
        radius = ufl.max_value(abs(X[0]), self.radius_floor)
        return 0.5 * self.modulus * model.stiffness(f) * (radial_displacement / radius) ** 2

    def energy_density(self, model, f) -> ufl.core.expr.Expr:
        """det(grad X) psi: the hoop energy per current volume (in E, :meth:`PorousModel.energy_form`)."""
        return model.solid(f).det_H * self._energy(model, f, -f.xi[0])

    def densities(self, model, f):
        """(on the water, on the solid) per current volume: nothing, and -det(grad X) dpsi/dx_0 e_0."""
        displacement = ufl.variable(-f.xi[0])  # x_0 - X_0, X = x + xi
        pull = ufl.diff(self._energy(model, f, displacement), displacement)
        on_solid = -model.solid(f).det_H * pull * ufl.unit_vector(0, model.dim)
        return ufl.as_vector([0.0] * model.dim), on_solid


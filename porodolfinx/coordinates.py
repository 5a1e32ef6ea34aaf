"""Coordinate systems of the model: Cartesian (1D, 2D, 3D) and axisymmetric (r, z).

Every form of the model takes its measures, vector gradients and tensor embeddings from one
:class:`Coordinates` object (:func:`coordinates_of`), so that a body of revolution is the same
code as a Cartesian body (docs/formulation.md, section 7).

Axisymmetric (``[model] coordinates = "axisymmetric"``): a 2D mesh of the meridional half-plane,
x[0] = r >= 0 (the axis at r = 0), x[1] = z; fields without swirl (u_theta = 0), vectors in the
(r, z) components. Tensors are 3 x 3 in the order (r, z, theta). With it:

    dV = 2 pi r dr dz,   dA = 2 pi r dl              (volumes in length^3: the whole body)
    grad v = [[d_r v_r, d_z v_r, 0], [d_r v_z, d_z v_z, 0], [0, 0, v_r / r]]
    div v = d_r v_r + v_r / r + d_z v_z              (the trace of grad v)

so the label's inverse deformation gradient grad X = I + grad xi carries the hoop stretch
R / r = 1 + xi_r / r of the ring at radius r whose label radius is R, and F, J, b and g take
theirs from it. The weighted integrals by parts hold as in Cartesian coordinates: for a
symmetric tensor T with T_theta_theta, int T : grad v dV = -int (div T) . v dV + int (T n) . v dA
with (div T)_r = d_r T_rr + d_z T_rz + (T_rr - T_theta_theta) / r, (div T)_z = d_r T_zr +
d_z T_zz + T_zr / r: the same weak form, with :meth:`grad` and the weighted :meth:`measure`,
is the cylindrical strong form (tests/strong_form_axisymmetric.py writes that out separately).
The labels are transported by the meridional gradient only (:meth:`LabelKinematics.transport
<porodolfinx.kinematics.LabelKinematics.transport>`): d_t X + (grad_rz X) u_s = 0 holds for the
label's (R, Z) components. On the axis u_r = 0, xi_r = 0 and phi_r = 0 for both phases
(:class:`porodolfinx.boundary.Axis` on the axis's marker); every hoop term v_r / r is then bounded.
"""

from __future__ import annotations

import math

import ufl

from .config import COORDINATE_SYSTEMS


class CoordinatesError(ValueError):
    """A coordinate system that does not fit the mesh."""


class WeightedMeasure:
    """A UFL measure times a weight: ``integrand * m`` is ``(weight * integrand) * measure``, and
    ``m(subdomain)`` restricts it as a :class:`ufl.Measure` does."""

    def __init__(self, measure: ufl.Measure, weight):
        self.measure, self.weight = measure, weight

    def __call__(self, *args, **kwargs) -> "WeightedMeasure":
        return WeightedMeasure(self.measure(*args, **kwargs), self.weight)

    def __rmul__(self, integrand):
        return (self.weight * integrand) * self.measure

    def integral_type(self) -> str:
        return self.measure.integral_type()


class Cartesian:
    """x in R^d (d = 1, 2, 3): the plain UFL operators; tensors d x d."""

    name = "cartesian"
    axisymmetric = False

    def __init__(self, msh):
        self.msh = msh
        self.dim = msh.geometry.dim
        self.tensor_dim = self.dim  # of the stress, the deformation gradient and the Finger tensor

    def measure(self, kind: str, metadata: dict, subdomain_data=None):
        return ufl.Measure(kind, domain=self.msh, subdomain_data=subdomain_data, metadata=metadata)

    def grad(self, v):
        """The gradient of a vector field (d x d)."""
        return ufl.grad(v)

    def div(self, v):
        return ufl.div(v)

    def vector(self, v):
        """A vector of the mesh's components as one of the tensors' space (the same here)."""
        return v

    def tensor(self, T):
        """A d x d tensor as one of the tensors' space (the same here)."""
        return T

    def identity(self):
        return ufl.Identity(self.dim)

    def check_mesh(self) -> None:
        """Nothing to check: any mesh is Cartesian."""

    @property
    def hoop(self):
        """The unit hoop vector e_theta, or None (no hoop direction)."""
        return None

    def momentum_components(self) -> list[int]:
        """The components of the total momentum that are not zero by symmetry."""
        return list(range(self.dim))

    def describe(self) -> str:
        return f"{self.dim}D Cartesian"


class Axisymmetric(Cartesian):
    """(r, z) on a 2D mesh of the meridional half-plane r >= 0: weight 2 pi r, tensors 3 x 3 in
    the order (r, z, theta) (module docstring)."""

    name = "axisymmetric"
    axisymmetric = True

    def __init__(self, msh):
        super().__init__(msh)
        if self.dim != 2:
            raise CoordinatesError(f"[model] coordinates = 'axisymmetric': needs a 2D mesh of the (r, z) half-plane, "
                                   f"got a {self.dim}D mesh")
        self.tensor_dim = 3
        self.r = ufl.SpatialCoordinate(msh)[0]

    def check_mesh(self) -> None:
        """Refuse a mesh that reaches r < 0 (collective)."""
        from mpi4py import MPI

        from .parallel import coordinate_scale

        r_min = self.msh.comm.allreduce(float(self.msh.geometry.x[:, 0].min(initial=math.inf)), op=MPI.MIN)
        if r_min < -1e-12 * max(1.0, coordinate_scale(self.msh)):
            raise CoordinatesError(f"[model] coordinates = 'axisymmetric': the mesh reaches r = x[0] = {r_min:.4g} "
                                   "< 0; it must lie in the half-plane r >= 0, the axis at r = 0")

    def measure(self, kind: str, metadata: dict, subdomain_data=None):
        return WeightedMeasure(super().measure(kind, metadata, subdomain_data), 2 * math.pi * self.r)

    def grad(self, v):
        g = ufl.grad(v)
        return ufl.as_matrix([[g[0, 0], g[0, 1], 0], [g[1, 0], g[1, 1], 0], [0, 0, v[0] / self.r]])

    def div(self, v):
        return ufl.tr(self.grad(v))

    def vector(self, v):
        if v.ufl_shape == (3,):
            return v
        return ufl.as_vector([v[0], v[1], 0])

    def tensor(self, T):
        if T.ufl_shape == (3, 3):
            return T
        return ufl.as_matrix([[T[0, 0], T[0, 1], 0], [T[1, 0], T[1, 1], 0], [0, 0, 0]])

    def identity(self):
        return ufl.Identity(3)

    @property
    def hoop(self):
        return ufl.as_vector([0, 0, 1])

    def momentum_components(self) -> list[int]:
        return [1]  # the radial momentum of a body of revolution vanishes: only the axial one is a vector sum

    def describe(self) -> str:
        return "axisymmetric (r, z)"


def coordinates_of(kind: str, msh) -> Cartesian:
    """The coordinate system ``kind`` (``[model] coordinates``) on ``msh``."""
    systems = {"cartesian": Cartesian, "axisymmetric": Axisymmetric}
    if kind not in systems:
        raise CoordinatesError(f"[model] coordinates = {kind!r}: must be one of {', '.join(COORDINATE_SYSTEMS)}")
    return systems[kind](msh)

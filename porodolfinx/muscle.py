"""Muscle stress protocols s(t, X): functions of time and of the solid LABEL X.

The muscle is attached to solid particles, so its stress is prescribed in terms of
the back-to-labels map X(t, x), not of the spatial point x (paper, discussion after
`PDE_XY`).  Stresses are in units of the elastic modulus; positive s pulls the
matrix together (it enters the solid momentum balance as d/dx s).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .config import MuscleConfig


def periodic_offset(z: np.ndarray, L: float) -> np.ndarray:
    """The paper's ``(z)_per := (z mod 2L) - L`` of `prescribed_S`, in [-L, L)."""
    return np.mod(z, 2.0 * L) - L


def wrap_label(X: np.ndarray, L: float) -> np.ndarray:
    """A label of the periodic interval mapped back into [-L, L)."""
    return periodic_offset(X + L, L)


@dataclasses.dataclass(frozen=True)
class PulseStress:
    """`s_eq_sims`: s = S0 exp(-t/T - X^2/W^2), centred on the label X = 0."""

    S0: float
    W: float
    T: float
    L: float

    def __call__(self, t: float, X: np.ndarray) -> np.ndarray:
        Xc = wrap_label(X, self.L)
        return self.S0 * np.exp(-t / self.T - (Xc / self.W) ** 2)


@dataclasses.dataclass(frozen=True)
class TravellingStress:
    """`prescribed_S`: s = S0 exp(-(X - U t)_per^2 / W^2).

    With the paper's definition of ``(.)_per`` the peak sits where
    X - U t = L (mod 2L), i.e. it starts at the ends of the interval at t = 0.
    """

    S0: float
    W: float
    U: float
    L: float

    def __call__(self, t: float, X: np.ndarray) -> np.ndarray:
        return self.S0 * np.exp(-(periodic_offset(X - self.U * t, self.L) / self.W) ** 2)


@dataclasses.dataclass(frozen=True)
class NoStress:
    def __call__(self, t: float, X: np.ndarray) -> np.ndarray:
        return np.zeros_like(X)


def muscle_stress_1d(cfg: MuscleConfig, L: float):
    """The callable s(t, X) configured by the ``[muscle]`` section."""
    if cfg.kind == "pulse":
        return PulseStress(cfg.S0, cfg.W, cfg.T, L)
    if cfg.kind == "travelling":
        return TravellingStress(cfg.S0, cfg.W, cfg.U, L)
    return NoStress()


def fibre_stress(tension, reference_direction, solid):
    """Active stress s = T a (x) a along the pushed-forward fibre (docs/formulation.md, section 4).

    a = F a0 / |F a0| with F = (grad X)^-1; ``tension`` T(t, X) > 0 contracts,
    ``reference_direction`` a0(X) is a unit vector field of the labels, and ``solid`` a
    :class:`porodolfinx.kinematics.LabelKinematics`. UFL in, UFL out; any dimension.
    """
    import ufl

    pushed = solid.pushed_forward(reference_direction)
    direction = pushed / ufl.sqrt(ufl.dot(pushed, pushed))
    return tension * ufl.outer(direction, direction)


class LabelTension:
    """The ``[muscle]`` protocols as UFL expressions T(t, X) of the label X (FEniCSx solvers).

    The 1D protocols act on the first label coordinate X_1 of the periodic interval
    [-L, L); "patch" is a Gaussian around the centre of the periodic box
    [-L, L] x [0, width]^(d-1). Periodicity is built from the periodic images
    k = -1, 0, 1 in each direction (the reduced solver takes the nearest image; the others
    add exp(-L^2/W^2)-small terms). Time enters through constants refreshed by :meth:`update`.
    """

    def __init__(self, cfg: MuscleConfig, domain, msh):
        from dolfinx import fem

        self.cfg, self.L = cfg, domain.L
        dim = msh.geometry.dim
        self.periods = [2 * domain.L] + [domain.width] * (dim - 1)
        self.box_centre = [0.0] + [0.5 * domain.width] * (dim - 1)
        self.amplitude = fem.Constant(msh, 0.0)
        self.centre = fem.Constant(msh, 0.0)
        self.update(0.0)

    def update(self, t: float) -> None:
        cfg = self.cfg
        if cfg.kind in ("pulse", "patch"):
            self.amplitude.value = cfg.S0 * np.exp(-t / cfg.T)
            self.centre.value = 0.0
        elif cfg.kind == "travelling":
            self.amplitude.value = cfg.S0
            # peak where X - U t = L (mod 2L), as in `prescribed_S`
            self.centre.value = wrap_label(np.array(cfg.U * t + self.L), self.L)
        else:
            self.amplitude.value = 0.0

    def expression(self, X):
        import itertools

        import ufl

        W, L = self.cfg.W, self.L
        if self.cfg.kind != "patch":
            images = sum(ufl.exp(-((X[0] - self.centre - 2 * L * k) / W) ** 2) for k in (-1, 0, 1))
            return self.amplitude * images
        total = 0
        for shift in itertools.product((-1, 0, 1), repeat=len(self.periods)):
            distance2 = sum((X[i] - self.box_centre[i] - k * p) ** 2
                            for i, (k, p) in enumerate(zip(shift, self.periods)))
            total = total + ufl.exp(-distance2 / W ** 2)
        return self.amplitude * total


def fibre_direction(cfg: MuscleConfig, dim: int):
    """The reference fibre a0 (a unit UFL vector): the axis in 1D; else ``fibre`` normalised, or
    ``fibre_angle`` in the x-y plane."""
    import ufl

    if dim == 1:
        return ufl.unit_vector(0, 1)
    if cfg.fibre:
        a = np.asarray(cfg.fibre, dtype=float)
        return ufl.as_vector((a / np.linalg.norm(a)).tolist())
    angle = np.deg2rad(cfg.fibre_angle)
    return ufl.as_vector([np.cos(angle), np.sin(angle)] + [0.0] * (dim - 2))


class NoMuscle:
    """No active stress (the passive benchmarks): s = 0, as a zero constant tensor, so that the
    muscle's terms stay in the forms with the same structure as a muscle's."""

    def __init__(self, msh, tensor_dim: int | None = None):
        from dolfinx import fem

        dim = tensor_dim or msh.geometry.dim  # 3 in axisymmetric coordinates (porodolfinx.coordinates)
        self.zero = fem.Constant(msh, np.zeros((dim, dim)))

    def update(self, t: float) -> None:
        pass

    def stress(self, X, solid):
        return self.zero


class LabelMuscle:
    """The ``[muscle]`` protocol along one uniform reference fibre: s = T(t, X) a (x) a."""

    def __init__(self, cfg: MuscleConfig, domain, msh):
        self.tension = LabelTension(cfg, domain, msh)
        self.fibre = fibre_direction(cfg, msh.geometry.dim)

    def update(self, t: float) -> None:
        self.tension.update(t)

    def stress(self, X, solid):
        return fibre_stress(self.tension.expression(X), self.fibre, solid)

"""Reference material fields of the matrix as functions of the solid label X.

Every material datum is attached to solid particles, so it is evaluated at the label,
f0(X(t, x)) (docs/formulation.md, section 1): the reference porosity g0, the matrix density per
reference mixture volume rho_s0 (`rho_s_int`) and a stiffness factor that scales the
potential V. Periodic runs use uniform fields; a sponge in its water bath blends body and
bath values with a smooth indicator of the body in label space.
"""

from __future__ import annotations

import dataclasses
import typing

from .config import ConfigError


class MaterialError(ConfigError):
    """Material parameters out of range."""


def _check_porosity(name: str, value: float) -> None:
    if not 0.0 < value < 1.0:
        raise MaterialError(f"[material] {name} = {value!r}: must satisfy 0 < {name} < 1")


@dataclasses.dataclass(frozen=True)
class UniformMaterial:
    """The same reference fields everywhere (the paper's 1D runs).

    g0: reference porosity; rho_s0: matrix mass per reference mixture volume;
    stiffness: factor multiplying the potential (1: the configured alpha, beta, shear);
    friction_field (optional): a map from the label (UFL vector) to a factor multiplying the
    friction law's coefficient (a layer or an inclusion of low permeability), else 1.
    """

    g0: float
    rho_s0: float
    stiffness: float = 1.0
    friction_field: typing.Optional[typing.Callable] = None

    def __post_init__(self):
        _check_porosity("g0", self.g0)
        if not self.rho_s0 > 0:
            raise MaterialError(f"[material] rho_s0 = {self.rho_s0!r}: must be > 0")
        if not self.stiffness > 0:
            raise MaterialError(f"[material] stiffness = {self.stiffness!r}: must be > 0")

    def reference_porosity(self, X):
        return self.g0

    def reference_solid_density(self, X):
        return self.rho_s0

    def stiffness_factor(self, X):
        return self.stiffness

    def friction_factor(self, X):
        return 1.0 if self.friction_field is None else self.friction_field(X)


@dataclasses.dataclass(frozen=True)
class BlendedMaterial:
    """Body values where ``indicator(X)`` is 1, bath values where it is 0, linear in between.

    ``indicator`` maps a label (UFL vector) to a smooth UFL scalar in [0, 1];
    ``friction_field`` (optional) maps it to a factor multiplying the friction law's coefficient
    (a permeability field: canals, a dermal layer whose pores open and close).
    """

    indicator: typing.Callable
    body: UniformMaterial
    bath: UniformMaterial
    friction_field: typing.Optional[typing.Callable] = None

    def _blend(self, X, inside, outside):
        return outside + (inside - outside) * self.indicator(X)

    def reference_porosity(self, X):
        return self._blend(X, self.body.g0, self.bath.g0)

    def reference_solid_density(self, X):
        return self._blend(X, self.body.rho_s0, self.bath.rho_s0)

    def stiffness_factor(self, X):
        return self._blend(X, self.body.stiffness, self.bath.stiffness)

    def friction_factor(self, X):
        return 1.0 if self.friction_field is None else self.friction_field(X)

"""Darcy friction laws: F_f = -F_s = K(g) (u_s - u_f) (`Darcy_law`).

K is a friction coefficient (force per volume per relative velocity), not a
permeability: K = mu_f g^2 / k(g) for a permeability k(g) (docs/formulation.md, section 5).
"""

from __future__ import annotations

import dataclasses

from .config import ConfigError


class FrictionError(ConfigError):
    """A friction law's parameters are out of range."""


@dataclasses.dataclass(frozen=True)
class ConstantFriction:
    """K(g) = K, the paper's 1D choice."""

    K: float = 1.0

    def __post_init__(self):
        if not self.K >= 0:
            raise FrictionError(f"[friction] K = {self.K!r}: must be >= 0")

    def coefficient(self, g):
        return self.K + 0 * g


@dataclasses.dataclass(frozen=True)
class KozenyCarmanFriction:
    """K(g) = mu_f g^2 / k(g) with the Kozeny-Carman permeability k(g) = k0 g^3 / (1 - g)^2.

    So K(g) = mu_f (1 - g)^2 / (k0 g): it vanishes in free water (g -> 1) and grows
    without bound as the pores close (g -> 0). mu_f: fluid viscosity; k0: permeability scale.
    """

    mu_f: float = 1.0
    k0: float = 1.0

    def __post_init__(self):
        if not self.mu_f > 0:
            raise FrictionError(f"[friction] mu_f = {self.mu_f!r}: must be > 0")
        if not self.k0 > 0:
            raise FrictionError(f"[friction] k0 = {self.k0!r}: must be > 0")

    def permeability(self, g):
        return self.k0 * g ** 3 / (1 - g) ** 2

    def coefficient(self, g):
        return self.mu_f * (1 - g) ** 2 / (self.k0 * g)


def friction_law(model_cfg):
    """The ``[model] friction`` law, scaled so that K(g0) = ``[model] K``."""
    if model_cfg.friction == "constant" or model_cfg.K == 0.0:
        return ConstantFriction(model_cfg.K)
    g0 = model_cfg.g0
    return KozenyCarmanFriction(mu_f=1.0, k0=(1 - g0) ** 2 / (model_cfg.K * g0))

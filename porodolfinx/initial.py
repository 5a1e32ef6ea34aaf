"""Initial label displacements of the 1D protocols, shared by the reduced and FEniCSx solvers."""

from __future__ import annotations

import numpy as np

from .config import Config


def initial_labels(cfg: Config, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(xi, phi) at the coordinates ``x`` (the first coordinate), both at rest.

    "gaussian": xi = amplitude exp(-x^2/width^2); "mode": xi = amplitude cos(pi mode x / L);
    "rest": xi = 0. phi = -(1-g0)/g0 xi in the doubly incompressible model, so that
    (1-g0) X + g0 Y = x (`Lagr_var_connect`), and phi = 0 otherwise.
    """
    ic, g0 = cfg.initial, cfg.model.g0
    if ic.kind == "gaussian":
        xi = ic.amplitude * np.exp(-(x / ic.width) ** 2)
    elif ic.kind == "mode":
        xi = ic.amplitude * np.cos(np.pi * ic.mode * x / cfg.domain.L)
    else:
        xi = np.zeros_like(x)
    phi = -(1.0 - g0) / g0 * xi if cfg.model.kind == "doubly_incompressible" else np.zeros_like(x)
    return xi, phi

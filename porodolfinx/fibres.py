"""Muscle fibres as analytic curves in label space, and the active stress they carry.

A fibre is a curve of the reference configuration (a straight tract or a ring). At a
label X its activation weight is exp(-d(X)^2 / width^2), d the distance to the curve,
and its reference direction a0(X) the curve's unit tangent at the nearest point. The
active stress (DESIGN.md section 4) sums over fibres:

    s = sum_i T_i(t) w_i(X) a_i (x) a_i,   a_i = F a0_i / |F a0_i|,  F = (grad X)^-1

with T_i the time course of the fibre's group ("wall", "osculum"). Stresses in units
of the tissue modulus. Every function accepts numpy arrays (shape (dim, N)) or UFL
vectors.
"""

from __future__ import annotations

import dataclasses

import numpy as np


class _Numpy:
    sqrt, exp = staticmethod(np.sqrt), staticmethod(np.exp)
    max_value, min_value = staticmethod(np.maximum), staticmethod(np.minimum)

    @staticmethod
    def vector(components):
        return np.array(components)


class _Ufl:
    def __getattr__(self, name):
        import ufl

        if name == "vector":
            return ufl.as_vector
        return getattr(ufl, name)


def _ops(X):
    return _Numpy if isinstance(X, np.ndarray) else _Ufl()


@dataclasses.dataclass(frozen=True)
class SegmentFibre:
    """A straight tract from ``start`` to ``end`` (mm)."""

    start: tuple
    end: tuple
    group: str

    def __post_init__(self):
        if np.linalg.norm(np.subtract(self.end, self.start)) == 0:
            raise ValueError(f"[fibres] {self.group} fibre from {self.start} to {self.end}: has zero length")

    def _closest(self, X, ops):
        a, b = np.asarray(self.start, float), np.asarray(self.end, float)
        t_vec = (b - a) / np.linalg.norm(b - a)
        length = np.linalg.norm(b - a)
        s = sum((X[i] - a[i]) * t_vec[i] for i in range(len(a)))
        s = ops.min_value(ops.max_value(s, 0.0), length)
        return [a[i] + s * t_vec[i] for i in range(len(a))], t_vec

    def distance2(self, X):
        ops = _ops(X)
        nearest, _ = self._closest(X, ops)
        return sum((X[i] - nearest[i]) ** 2 for i in range(len(nearest)))

    def distance_numpy(self, point) -> float:
        return float(np.sqrt(self.distance2(np.asarray(point, float).reshape(-1, 1))[0]))

    def tangent(self, X):
        ops = _ops(X)
        t_vec = np.subtract(self.end, self.start) / np.linalg.norm(np.subtract(self.end, self.start))
        if ops is _Numpy:
            return np.outer(t_vec, np.ones(np.shape(X)[1]))
        return ops.vector([float(c) for c in t_vec])


@dataclasses.dataclass(frozen=True)
class RingFibre:
    """A circle of ``radius`` around the vertical axis through ``centre`` (3D; mm)."""

    centre: tuple
    radius: float
    group: str

    def __post_init__(self):
        if not self.radius > 0:
            raise ValueError(f"[fibres] {self.group} ring radius = {self.radius!r}: must be > 0")

    def _polar(self, X):
        ops = _ops(X)
        dx, dy = X[0] - self.centre[0], X[1] - self.centre[1]
        r = ops.sqrt(dx ** 2 + dy ** 2 + 1e-30)
        return dx, dy, r

    def distance2(self, X):
        _, _, r = self._polar(X)
        return (r - self.radius) ** 2 + (X[2] - self.centre[2]) ** 2

    def distance_numpy(self, point) -> float:
        return float(np.sqrt(self.distance2(np.asarray(point, float).reshape(-1, 1))[0]))

    def tangent(self, X):
        ops = _ops(X)
        dx, dy, r = self._polar(X)
        return ops.vector([-dy / r, dx / r, 0 * dx])


def activation_weight(fibre, X, width: float):
    """exp(-d^2 / width^2): 1 on the fibre, decaying over ``width`` (mm)."""
    return _ops(X).exp(-fibre.distance2(X) / width ** 2)


def reference_direction(fibres, X, width: float) -> tuple[np.ndarray, np.ndarray]:
    """(a0, weight) at points X (numpy, shape (dim, N)): the tangent of the most active
    fibre and the summed weight (for output and checks)."""
    weights = np.array([activation_weight(f, X, width) for f in fibres])
    best = np.argmax(weights, axis=0)
    tangents = np.array([f.tangent(X) for f in fibres])  # (fibres, dim, N)
    a0 = tangents[best, :, np.arange(X.shape[1])].T
    return a0, weights.sum(axis=0)


TANGENT_FLOOR = 1e-30  # of |F a0|^2 (1 on a fibre's tract)


class FibreMuscle:
    """Active stress of fibre groups driven by their own time courses (UFL, any dimension).

    ``scale`` converts label coordinates (nondimensional) to the fibres' units (mm);
    ``time_courses`` maps a group name to a callable T(t) (units of the tissue modulus).
    """

    def __init__(self, msh, fibres, width: float, time_courses: dict, scale: float = 1.0):
        from dolfinx import fem

        self.fibres, self.width, self.scale = fibres, width, scale
        self.time_courses = time_courses
        groups = sorted({f.group for f in fibres})
        unknown = set(groups) - set(time_courses)
        if unknown:
            raise ValueError(f"no time course for fibre group(s) {sorted(unknown)}")
        self.amplitude = {g: fem.Constant(msh, 0.0) for g in groups}

    def update(self, t: float) -> None:
        for group, constant in self.amplitude.items():
            constant.value = self.time_courses[group](t)

    def tension(self, group: str, t: float) -> float:
        return self.time_courses[group](t)

    def weight(self, X):
        """Summed activation weight of all fibres at label X (UFL)."""
        Xmm = self.scale * X
        return sum(activation_weight(f, Xmm, self.width) for f in self.fibres)

    def stress(self, X, solid):
        import ufl

        Xmm = self.scale * X
        total = 0
        for fibre in self.fibres:
            pushed = solid.F * fibre.tangent(Xmm)
            # the floor keeps a ring's axis (tangent 0, weight e^-36 there) finite: 0/0 otherwise
            total = total + (self.amplitude[fibre.group] * activation_weight(fibre, Xmm, self.width)
                             * ufl.outer(pushed, pushed) / (ufl.dot(pushed, pushed) + TANGENT_FLOOR))
        return total

"""Time schemes of the FEniCSx stepper: the implicit midpoint rule and BDF2 (``[time] scheme``).

Both are second order and difference the momenta in conservation form, so testing with a
constant velocity on a periodic domain conserves the total momentum to round-off (BDF2's
coefficients sum to zero, and its first step is backward Euler, which conserves it too).

* ``midpoint``: ((rho u)^{n+1} - (rho u)^n) / dt, every other term at the midpoint of the
  step, the constraint at t^{n+1} and the multiplier a midpoint quantity. Symplectic for the
  elastic waves (energy conserved to O(dt^2) without damping), but its amplification factor
  tends to -1 for stiff modes: in the quasi-static regime (dt much larger than the elastic
  and frictional times) those modes alternate from step to step undamped.
* ``bdf2``: the variable-step backward differentiation formula,

      dy/dt (t^{n+1}) = (a0 y^{n+1} + a1 y^n + a2 y^{n-1}) / dt,
      a0 = (1 + 2 w) / (1 + w),  a1 = -(1 + w),  a2 = w^2 / (1 + w),  w = dt / dt_prev,

  every other term, the constraint and the multiplier at t^{n+1}. L-stable: its
  amplification factor tends to 0 for stiff modes, so the quasi-static regime is damped
  step by step. Zero-stable for w < 1 + sqrt(2); step doubling
  (:func:`porodolfinx.timestepping.adaptive_advance`) keeps w <= 2. It needs the state at
  t^{n-1} and dt_prev: the stepper's history, carried by snapshots and checkpoints. The
  step without history (the first, or a restart without one) is one TR-BDF2 step
  (:meth:`porodolfinx.timestepping.TimeStepper.step`): an implicit midpoint stage to
  t + gamma dt (gamma = 2 - sqrt(2)), then a BDF2 stage from t and t + gamma dt to t + dt.
  It is second order and L-stable. Step doubling needs the order from the first step on:
  a backward-Euler start has an O(dt^2) local error against a state of size O(dt) when a
  run starts at rest, so its relative error estimate never falls below a tolerance. A
  midpoint start leaves the stiff modes of the first step for the BDF2 steps to damp: the
  manufactured solutions then reach their order 2 only below dt = 0.01. The next step uses
  t and t + dt as its history. The stages share the compiled form: the coefficients and
  the weight theta of t^{n+1} in the evaluated state are constants.

Chosen over TR-BDF2 throughout (also L-stable and second order, but two nonlinear solves per step)
because the sneeze's cost is Newton solves: BDF2 makes one per step, as the midpoint rule.
"""

from __future__ import annotations

from dolfinx import fem
from petsc4py import PETSc

from .forms import Fields

BDF2_MAX_RATIO = 1.0 + 2.0 ** 0.5  # zero-stability bound of variable-step BDF2 on dt / dt_prev


class Midpoint:
    """The implicit midpoint rule (see the module docstring)."""

    name = "midpoint"
    multistep = False
    new_weight = 0.5  # theta: the weight of t^{n+1} in the state the non-rate terms are evaluated at
    multiplier_lag = 0.5  # the multiplier belongs to t^{n+1} - multiplier_lag dt
    # how a diagnostic rate integrates over a step (porodolfinx.diagnostics.RULES): rate_rule for
    # a rate assembled at rate_state, end_rate_rule for one of the end state (a constraint that
    # holds at the step ends)
    rate_rule = "midpoint"
    end_rate_rule = "trapezoid"

    def __init__(self, msh):
        self.msh = msh

    def rate(self, new, old, prev, dt):
        return (new - old) / dt

    def new_coefficient(self, dt):
        """d(rate)/d(new level): the factor of the new state in :meth:`rate`."""
        return 1 / dt

    def evaluation(self, new: Fields, old: Fields) -> Fields:
        """The state the non-rate terms of a step are evaluated at."""
        return new.midpoint(old)

    def rate_state(self, new: Fields, old: Fields) -> Fields:
        """The state diagnostic rates are assembled at, integrated by :attr:`rate_rule`."""
        return new.midpoint(old)

    def evaluation_time(self, t_old: float, dt: float) -> float:
        return t_old + 0.5 * dt


class BDF2(Midpoint):
    """Variable-step BDF2 (see the module docstring); :meth:`set_ratio` takes dt / dt_prev, or None
    without history (an implicit midpoint step)."""

    name = "bdf2"
    multistep = True
    multiplier_lag = 0.0  # after the first step
    rate_rule = end_rate_rule = "bdf2"  # its rate_state is the end state

    def __init__(self, msh):
        super().__init__(msh)
        self._constants = [fem.Constant(msh, PETSc.ScalarType(0.0)) for _ in range(4)]  # a0, a1, a2, theta
        self.new_weight = self._constants[3]
        self._key = None
        self.set_ratio(None)

    def rate(self, new, old, prev, dt):
        a0, a1, a2 = self._constants[:3]
        return (a0 * new + a1 * old + a2 * prev) / dt

    def new_coefficient(self, dt):
        return self._constants[0] / dt

    def evaluation(self, new: Fields, old: Fields) -> Fields:
        theta = self.new_weight
        return Fields(*(theta * a + (1 - theta) * b for a, b in zip(new.values(), old.values())))

    def rate_state(self, new: Fields, old: Fields) -> Fields:
        return new

    def evaluation_time(self, t_old: float, dt: float) -> float:
        return t_old + float(self.new_weight.value) * dt

    def step_coefficients(self) -> tuple[float, float]:
        """(a0, a2) of the current step."""
        return self._key[0], self._key[2]

    def set_ratio(self, ratio: float | None) -> bool:
        """Set the coefficients for dt / dt_prev = ``ratio`` (None: the start's midpoint stage);
        returns whether they changed (and with them the Jacobian)."""
        if ratio is None:
            values = (1.0, -1.0, 0.0, 0.5)  # the implicit midpoint rule
        elif 0.0 < ratio < BDF2_MAX_RATIO:
            w = ratio
            values = ((1 + 2 * w) / (1 + w), -(1 + w), w ** 2 / (1 + w), 1.0)
        else:
            raise ValueError(f"BDF2: dt / dt_prev = {ratio:.4g} is outside (0, {BDF2_MAX_RATIO:.4f}) (zero stability)")
        changed = values != self._key
        for constant, value in zip(self._constants, values):
            constant.value = value
        self._key = values
        return changed


SCHEME_TYPES = {cls.name: cls for cls in (Midpoint, BDF2)}  # the names are config.TIME_SCHEMES
MULTIPLIER_LAG = {name: cls.multiplier_lag for name, cls in SCHEME_TYPES.items()}


def multiplier_times(scheme: str, dt: float, t):
    """The times the multiplier (the pore pressure) recorded at the output times ``t`` belongs to:
    the scheme's multiplier time in the step before each (the midpoint rule's midpoint, BDF2's
    step end; t = 0 itself)."""
    import numpy as np

    t = np.asarray(t, dtype=float)
    return np.where(t > 0, t - MULTIPLIER_LAG[scheme] * dt, 0.0)


def time_scheme(name: str, msh) -> Midpoint:
    """The scheme called ``name`` (one of :data:`SCHEME_TYPES`) on the mesh ``msh``."""
    if name not in SCHEME_TYPES:
        raise ValueError(f"time scheme {name!r} is not one of {tuple(SCHEME_TYPES)}")
    return SCHEME_TYPES[name](msh)


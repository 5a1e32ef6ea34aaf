"""Derived quantities a scenario declares: named numbers the driver writes to the time series.

Each is one collective number per evaluation, computed from the time stepper:

* :class:`StateValue`: a functional of the current state (a volume, a tension), evaluated at
  every output time;
* :class:`StepIntegral`: the time integral of a rate over the steps taken (a volume through a
  section, the work of the muscles), accumulated after every accepted step by the rule the
  rate is consistent with: ``"midpoint"`` for a rate assembled at the step midpoint (forms on
  the new and previous state), ``"trapezoid"`` for a rate of the end state (constraints that
  hold at the step ends), averaged over the step's two ends.

A :class:`Column` gives an output column its scale (output unit per nondimensional unit) and
unit, for scenarios that report in physical units.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

RULES = ("midpoint", "trapezoid")


def integral(form) -> Callable:
    """The evaluation of a compiled scalar form, summed over the ranks."""
    return lambda stepper: stepper.integral(form)


@dataclasses.dataclass(frozen=True)
class StateValue:
    """``value(stepper)``: a collective functional of the current state and time."""

    name: str
    value: Callable


@dataclasses.dataclass(frozen=True)
class StepIntegral:
    """The integral over time of ``rate(stepper)`` (collective), accumulated step by step."""

    name: str
    rate: Callable
    rule: str = "midpoint"

    def __post_init__(self):
        if self.rule not in RULES:
            raise ValueError(f"StepIntegral {self.name!r}: rule {self.rule!r} must be one of {RULES}")


@dataclasses.dataclass(frozen=True)
class Column:
    """An output column: the value written is ``scale`` times the nondimensional one."""

    name: str
    scale: float = 1.0
    unit: str = ""


class StepIntegrals:
    """The running totals of a scenario's :class:`StepIntegral` s.

    ``increments(stepper, dt, ends)`` is pure: it returns the increments of one step and the end
    rates the next trapezoid step starts from, so a step that is rejected later (adaptive step
    doubling) leaves nothing behind.
    """

    def __init__(self, integrals: list[StepIntegral]):
        self.integrals = list(integrals)
        self.totals = {i.name: 0.0 for i in self.integrals}
        self.ends: dict[str, float] = {}

    def end_rates(self, stepper) -> dict[str, float]:
        """The trapezoid rates at the current state (at the start, and after a restart)."""
        return {i.name: i.rate(stepper) for i in self.integrals if i.rule == "trapezoid"}

    def increments(self, stepper, dt: float, ends: dict[str, float]) -> tuple[dict[str, float], dict[str, float]]:
        new_ends = self.end_rates(stepper)
        out = {}
        for item in self.integrals:
            if item.rule == "midpoint":
                out[item.name] = dt * item.rate(stepper)
            else:  # the constraint holds at the step ends
                out[item.name] = 0.5 * dt * (new_ends[item.name] + ends[item.name])
        return out, new_ends

    def add(self, increments: dict[str, float]) -> None:
        for name, value in increments.items():
            self.totals[name] += value

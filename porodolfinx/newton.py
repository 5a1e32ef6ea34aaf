"""Newton's method for one time step, with its policies: a Jacobian kept across iterations and
steps while it still contracts (modified Newton, ``[solver] reuse_jacobian``), the undo of a
kept-Jacobian update that made the residual worse, the divergence guard, and the round-off floor.

dolfinx_mpc 0.5 has no NonlinearProblem, so the loop is written out against a small system
interface (:class:`NewtonSystem`), which :class:`porodolfinx.timestepping.TimeStepper` implements:
assemble the residual (its norm), assemble the Jacobian, solve for the increment, apply it.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Protocol

import numpy as np

from .linear import ROUND_OFF_RESIDUAL

# a fresh Jacobian's update that multiplies the step's first residual by this has run away (a
# runaway iterate's Jacobian can take MUMPS minutes to factorise before it fails)
NEWTON_DIVERGENCE_GROWTH = 1e6


class NewtonError(RuntimeError):
    """Newton failed; the message gives the reason (raised as the stepper's SolverError)."""


class StepInterrupted(Exception):
    """A stop request (SIGINT, SIGTERM) arrived during a step: the step is abandoned, the state goes
    back to the last completed step (no failure: the step is not retried)."""


@dataclasses.dataclass
class NewtonReport:
    iterations: int
    residual: float
    linear_iterations: int


class NewtonSystem(Protocol):
    """What Newton needs of the discretised step."""

    state: np.ndarray  # the unknowns' local values (ghosts included), for undoing an update

    def assemble_residual(self) -> float:
        """Assemble F at the current state; its norm."""

    def assemble_jacobian(self, stale: bool) -> None:
        """Assemble J at the current state (``stale``: dt or the scheme changed since the last)."""

    def solve_increment(self, it: int) -> int:
        """Solve J dx = F (raising on failure); the Krylov iterations."""

    def apply_increment(self) -> tuple[float, float]:
        """x <- x - dx under the constraints; (|dx|, |x|)."""


class NewtonSolver:
    """Newton's loop under ``[solver]`` (atol, rtol, max_iterations, reuse_jacobian,
    reuse_contraction) for ``system``; counts the Jacobians it assembles."""

    def __init__(self, solver_cfg, system: NewtonSystem):
        self.cfg, self.system = solver_cfg, system
        self._current = False  # a Jacobian of the present dt and scheme has been assembled
        self.jacobian_updates = 0
        self._last_iterate = None
        # a collective check, True when a stop was requested (porodolfinx.checkpoint.StopRequest):
        # asked before each iteration, it raises StepInterrupted
        self.interrupt = None

    def invalidate(self) -> None:
        """The next iteration assembles the Jacobian afresh (dt, the scheme or the state changed)."""
        self._current = False

    def solve(self) -> NewtonReport:
        cfg, system = self.cfg, self.system
        linear_its = 0
        history = []
        refresh = not (cfg.reuse_jacobian and self._current)
        stale = not self._current  # dt or the scheme's coefficients changed
        kept_update = False  # whether the last update came from a kept (not renewed) Jacobian
        for it in range(cfg.max_iterations + 1):
            if self.interrupt is not None and self.interrupt():
                raise StepInterrupted(f"stop requested at Newton iteration {it}")
            residual = system.assemble_residual()
            if kept_update and not residual <= max(history[-1], ROUND_OFF_RESIDUAL):
                # the kept Jacobian made things worse (a valve moved, the state ran away from it):
                # undo its update, and take the next one with a new Jacobian
                system.state[:] = self._last_iterate
                residual = system.assemble_residual()
                refresh = True
            history.append(residual)
            if residual > NEWTON_DIVERGENCE_GROWTH * history[0]:
                raise NewtonError(f"Newton diverged: residual {residual:.2e} at iteration {it}, from "
                                  f"{history[0]:.2e}")
            if cfg.reuse_jacobian and it >= 1 and residual > cfg.reuse_contraction * history[-2]:
                refresh = True  # the kept Jacobian no longer contracts fast enough
            if not math.isfinite(residual):
                raise NewtonError(f"Newton: residual is {residual} at iteration {it}")
            if residual <= cfg.atol:
                return NewtonReport(it, residual, linear_its)
            if it >= 2 and residual <= ROUND_OFF_RESIDUAL and residual > 0.1 * history[-2]:
                # Newton converges quadratically: a step that no longer gains a factor 10 on
                # an already tiny residual has reached the round-off floor
                return NewtonReport(it, residual, linear_its)
            if it == cfg.max_iterations:
                break
            kept_update = cfg.reuse_jacobian and not refresh
            if not kept_update:
                system.assemble_jacobian(stale)
                self._current, refresh, stale = True, False, False
                self.jacobian_updates += 1
            else:
                if self._last_iterate is None or self._last_iterate.shape != system.state.shape:
                    self._last_iterate = np.empty_like(system.state)
                self._last_iterate[:] = system.state
            linear_its += system.solve_increment(it)
            increment, size = system.apply_increment()
            if increment <= cfg.rtol * max(size, 1.0):
                return NewtonReport(it + 1, system.assemble_residual(), linear_its)
        raise NewtonError(f"Newton did not converge in {cfg.max_iterations} iterations: residual norms "
                          + ", ".join(f"{r:.2e}" for r in history[-4:]) + f" (atol {cfg.atol})")

"""The linear solve of the Newton systems: one KSP under its own options prefix
(``[solver] prefix`` + ``newton_``), MUMPS LU or FGMRES with the field-split block
preconditioner (:mod:`porodolfinx.preconditioner`), and the policies around it: MUMPS's
workspace and its recovery after a failed factorisation, the Krylov tolerance that lets an
update end Newton, an inexact update accepted at the iteration limit, and the reuse of the block
preconditioner across Newton iterations and steps.

Options given on the command line (under the prefix) win over the defaults; the defaults are
removed from PETSc's global database once the solver has read them, so no option leaks into
another solver.
"""

from __future__ import annotations

import time

from petsc4py import PETSc

from .config import StepperConfig
from .preconditioner import InnerSolveError, block_options, reason_name

PRECONDITIONER_REFRESH_GROWTH = 2.0  # a kept block preconditioner is rebuilt beyond this many times its fresh count
ROUND_OFF_RESIDUAL = 1e-12  # below this, a residual counts as converged to round-off
INEXACT_NEWTON_FORCING = 1e-2  # a Krylov solve stopped at max_it this far below the Newton residual is used
MUMPS_WORKSPACE_PERCENT = 200
# MUMPS error codes (INFOG(1)) a Newton Jacobian can meet, from the MUMPS 5.5 users' guide
MUMPS_ERRORS = {-8: "integer workspace too small", -9: "real workspace too small (ICNTL(14))",
                -10: "numerically singular matrix", -11: "real workspace too small for the solve",
                -13: "memory allocation failed", -19: "the memory limit ICNTL(23) is too small",
                -20: "real workspace too small for the solve"}


INTERRUPT_CHECK_ITERATIONS = 5  # Krylov iterations between checks of a stop request (one allreduce each)


class LinearSolveError(RuntimeError):
    """A linear solve failed; the message gives the reason (raised as the stepper's SolverError)."""


def petsc_options(cfg: StepperConfig, dim: int) -> dict[str, str]:
    """The PETSc options of the Newton linear solver (under ``[solver] prefix``) on a mesh of
    dimension ``dim``."""
    if cfg.solver.linear_solver == "mumps":
        return {"ksp_type": "preonly", "pc_type": "lu", "pc_factor_mat_solver_type": "mumps"}
    if cfg.solver.linear_solver == "block":
        return block_options(cfg.solver.atol, dim, cfg.solver.linear_rtol)
    return {}


def mumps_failure(pc: PETSc.PC) -> str:
    """Why a MUMPS factorisation failed ("" if ``pc`` is no MUMPS LU or did not fail)."""
    if pc.getType() != "lu" or pc.getFactorSolverType() != "mumps":
        return ""
    factor = pc.getFactorMatrix()
    code, detail = factor.getMumpsInfog(1), factor.getMumpsInfog(2)
    if code >= 0:
        return ""
    meaning = MUMPS_ERRORS.get(code, "see the MUMPS users' guide")
    text = f"; MUMPS INFOG(1) = {code}: {meaning}"
    if code == -13:  # INFOG(2): the size it asked for, in entries, negative in millions
        entries = -detail * 1e6 if detail < 0 else detail
        text += f" (it asked for {entries:.3g} entries, {8 * entries / 1e9:.3g} GB of 8-byte reals)"
    else:
        text += f", INFOG(2) = {detail}"
    return text



class LinearSolver:
    """The KSP of the Newton systems J dx = F, under ``[solver] prefix`` + ``newton_``.

    ``A``: the Jacobian's matrix; ``block``: the :class:`porodolfinx.preconditioner.BlockPreconditioner`
    (``[solver] linear_solver = "block"``) or None; ``assemble(form, matrix)``: how the owner
    assembles a matrix (the block preconditioner's); ``seconds``: the owner's timing record
    ("linear", and "assembly" of the preconditioner). With ``[solver] reuse_preconditioner`` the
    block preconditioner and its set-up are kept across Newton iterations and steps, and rebuilt
    when the Jacobian's dt changed (:meth:`jacobian_renewed` with ``stale``), when a solve takes
    more than :data:`PRECONDITIONER_REFRESH_GROWTH` times its fresh count, or when a solve fails
    (then it is retried once)."""

    def __init__(self, cfg: StepperConfig, comm, dim: int, A, block=None, assemble=None, seconds=None):
        self.cfg, self.A, self.block, self.assemble = cfg, A, block, assemble
        self.seconds = seconds if seconds is not None else {"assembly": 0.0, "linear": 0.0}
        self.ksp = PETSc.KSP().create(comm)
        prefix = cfg.solver.prefix + "newton_"
        self.ksp.setOptionsPrefix(prefix)
        options = PETSc.Options()
        defaults = {prefix + key: value for key, value in petsc_options(cfg, dim).items()}
        for key, value in defaults.items():
            if not options.hasName(key):  # options given on the command line win
                options.setValue(key, value)
            else:
                defaults[key] = None
        self.ksp.setOperators(A, block.P if block else A)
        self.ksp.setFromOptions()
        self._krylov_tolerances = self.ksp.getTolerances()[:2]  # (rtol, atol) as configured
        pc = self.ksp.getPC()
        if block is not None and pc.getType() == "fieldsplit":
            # set by the user: in the database, and not one of our defaults
            block.configure(pc, prefix, lambda key: options.hasName(key) and defaults.get(key) is None)
            self.ksp.setUp()
            self.ksp.setUpOnBlocks()  # the sub-solvers read their options now, while ours are set
        for key, value in defaults.items():  # leave no options of ours in the global database
            if value is not None:
                options.delValue(key)
        if pc.getType() == "lu" and pc.getFactorSolverType() == "mumps":
            # MUMPS reads its options at the first factorisation, after ours are gone: set them on
            # the factor. ICNTL(14), the workspace margin in percent: the saddle point's delayed
            # pivots outgrow the default 20 on 2D sponge meshes (INFOG(1) = -9)
            pc.setFactorSetUpSolverType()
            pc.getFactorMatrix().setMumpsIcntl(14, MUMPS_WORKSPACE_PERCENT)
        self.reuse_preconditioner = block is not None and cfg.solver.reuse_preconditioner
        self._preconditioner_current = False
        self._fresh_iterations = None
        self.preconditioner_updates = 0
        self.iterations: list[int] = []  # Krylov iterations of every solve

    def set_interrupt(self, check) -> None:
        """Ask the collective ``check`` every :data:`INTERRUPT_CHECK_ITERATIONS` Krylov iterations
        (a KSP monitor; a direct solve has none) and raise StepInterrupted when it is True, so that
        a stop request does not wait for a long solve to end."""
        from .newton import StepInterrupted

        def monitor(ksp, iteration, residual):
            if iteration and iteration % INTERRUPT_CHECK_ITERATIONS == 0 and check():
                raise StepInterrupted(f"stop requested at Krylov iteration {iteration}")

        self.ksp.cancelMonitor()
        if check is not None:
            self.ksp.setMonitor(monitor)

    # -- the preconditioner's life --------------------------------------------------------
    def jacobian_renewed(self, stale: bool) -> None:
        """The owner assembled a new Jacobian; ``stale``: its dt or the scheme's coefficients changed
        since the last one. A kept block preconditioner survives unless it is stale."""
        if stale:
            self._preconditioner_current = False
        if not (self.reuse_preconditioner and self._preconditioner_current):
            self.renew_preconditioner()

    def renew_preconditioner(self) -> None:
        """Assemble the block preconditioner's matrices at the current state; the KSP rebuilds
        its set-up (the AMG hierarchies) at the next solve."""
        if self.block is not None:
            start = time.perf_counter()
            self.block.assemble(self.assemble)
            self.seconds["assembly"] += time.perf_counter() - start
            self.preconditioner_updates += 1
        self._preconditioner_current = True
        self._fresh_iterations = None  # the count of the first solve after this set-up

    # -- one solve --------------------------------------------------------------------------
    def solve(self, b, x, it: int) -> int:
        """Solve A x = b at Newton iteration ``it``; the Krylov iterations, or
        :class:`LinearSolveError` with the reason. A kept block preconditioner that fails is
        rebuilt before one retry."""
        kept = self.reuse_preconditioner and self._fresh_iterations is not None
        failure = self._try(b, x, it)
        if failure and kept:
            self.renew_preconditioner()
            failure = self._try(b, x, it)
        if failure:
            self._reset_failed_mumps()
            raise LinearSolveError(failure)
        iterations = self.ksp.getIterationNumber()
        if self._fresh_iterations is None:
            self._fresh_iterations = max(iterations, 1)
        elif iterations > PRECONDITIONER_REFRESH_GROWTH * self._fresh_iterations:
            self._preconditioner_current = False
        self.iterations.append(iterations)
        return iterations

    def _reset_failed_mumps(self) -> None:
        """After a failed MUMPS factorisation, a new factor: PETSc skips every later numerical
        factorisation while INFOG(1) < 0, so without this a retried step fails at once. (Its
        workspace is not grown: the Jacobians that run out of it are a runaway iterate's, and
        with more workspace MUMPS spends minutes on their delayed pivots before failing.)"""
        pc = self.ksp.getPC()
        if pc.getType() != "lu" or pc.getFactorSolverType() != "mumps" or pc.getFactorMatrix().getMumpsInfog(1) >= 0:
            return
        pc.reset()
        pc.setOperators(self.A, self.A)
        pc.setFactorSetUpSolverType()
        pc.getFactorMatrix().setMumpsIcntl(14, MUMPS_WORKSPACE_PERCENT)

    def _try(self, b, x, it: int) -> str:
        """One KSP solve; the reason of its failure, or ''."""
        start = time.perf_counter()
        if self.block is not None:
            self.block.failure = ""  # a retried step must not report an earlier inner failure
            self._set_krylov_tolerance(b)
        try:
            self.ksp.solve(b, x)
            if self.block is not None:
                self.block.check_splits()
        except (PETSc.Error, InnerSolveError) as error:  # a failure inside a preconditioner
            return (f"Newton: linear solve failed at iteration {it}: "
                    + (self.block.failure if self.block and self.block.failure else str(error)))
        finally:
            self.seconds["linear"] += time.perf_counter() - start
        reason = self.ksp.getConvergedReason()
        if (reason == PETSc.KSP.ConvergedReason.DIVERGED_MAX_IT and self.ksp.getResidualNorm()
                <= max(ROUND_OFF_RESIDUAL, self.cfg.solver.atol, INEXACT_NEWTON_FORCING * b.norm())):
            # an inexact Newton update: the Krylov residual is within Newton's own tolerance, or
            # at most INEXACT_NEWTON_FORCING of the Newton residual (a forcing term < 1 keeps
            # Newton converging; its own residual test decides)
            return ""
        if reason < 0:
            return (f"Newton: linear solve failed at iteration {it}: KSP reason {reason_name(reason)} "
                    f"after {self.ksp.getIterationNumber()} iterations (residual "
                    f"{self.ksp.getResidualNorm():.3e}, rtol {self.ksp.getTolerances()[0]:.1e})"
                    + mumps_failure(self.ksp.getPC()))
        return ""

    def _set_krylov_tolerance(self, b) -> None:
        """A Krylov solve whose relative target would land between its absolute tolerance and
        Newton's atol is taken down to the absolute one (a fraction of Newton's atol), so that
        the update ends the Newton loop instead of leaving it just above atol for one more
        iteration (a Jacobian, a preconditioner set-up and a solve). Without an absolute
        tolerance (``ksp_atol 0``: every solve to its relative one) nothing changes."""
        rtol, atol = self._krylov_tolerances
        residual = b.norm()
        if 0.0 < atol < rtol * residual < self.cfg.solver.atol:
            rtol = 0.0
        self.ksp.setTolerances(rtol=rtol)

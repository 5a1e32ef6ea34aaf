"""Time stepping: the discretised step of one configured run, in three parts with one job each.

* :class:`TimeStepper`, the discretisation: the mixed space (:mod:`porodolfinx.layout`), the
  constraints (periodic maps and the boundary's plate, through dolfinx_mpc) and Dirichlet
  conditions, the state and a multistep scheme's history, the compiled residual and Jacobian of
  the scheme (implicit midpoint or BDF2, :mod:`porodolfinx.schemes`), the diagnostics and the
  state guards; it implements the Newton system (assemble the residual and the Jacobian on the
  constrained pattern, solve, ghost-update the increment before the back-substitution: a
  slave's master can be a ghost, and update);
* :class:`porodolfinx.newton.NewtonSolver`, the nonlinear solve and its reuse policies;
* :class:`porodolfinx.linear.LinearSolver`, the linear solve (MUMPS or the block preconditioner)
  under its own options prefix.

:func:`fixed_advance` and :func:`adaptive_advance` take whole steps (retried in substeps, or
by step doubling) on top.
"""

from __future__ import annotations

import dataclasses
import math
import time

import dolfinx.fem.petsc  # noqa: F401  (registers fem.petsc)
import dolfinx_mpc
import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from .config import Config, StepperConfig, require_multiple_of_dt
from .diagnostics import StepIntegrals
from .forms import Fields, PorousModel
from .layout import LAYOUT
from .linear import LinearSolveError, LinearSolver
from .newton import NewtonError, NewtonReport, NewtonSolver, StepInterrupted
from .preconditioner import BlockPreconditioner, BlockProblem
from .parallel import root_print
from .schemes import time_scheme
from .sparsity import CutPattern, component_of_dof, constraint_closure, coupled_components, release_freed_memory

START_STAGE = 2.0 - 2.0 ** 0.5  # gamma of the TR-BDF2 step that starts a multistep scheme
MULTISTEP_MAX_GROWTH = 2.0  # dt / dt_prev of adaptive multistep steps (BDF2 is zero-stable below 2.414)


class SolverError(RuntimeError):
    """A nonlinear or linear solve failed; the message gives the reason."""


class StateError(SolverError):
    """A step produced a state outside the model's range (J <= 0, g outside (0, 1), not finite)."""


def step_counts(cfg: Config) -> tuple[int, int]:
    """(number of steps, steps between outputs); t_end and the output interval must be multiples of dt."""
    if cfg.time.adaptive:  # steps land on the output times by construction
        return 0, 0
    dt = cfg.time.dt
    for key, section, value in (("t_end", "time", cfg.time.t_end), ("interval", "output", cfg.output.interval)):
        require_multiple_of_dt(section, key, value, dt, " for the FEniCSx solver")
    return int(round(cfg.time.t_end / dt)), max(1, int(round(cfg.output.interval / dt)))


class TimeStepper:
    """State, forms and Newton solver of one configured run.

    ``periodic`` is a list of (indicator, relation) pairs for
    ``MultiPointConstraint.create_periodic_constraint_geometrical``; ``pin_point`` is a
    point where the multiplier mu (defined up to a constant when no boundary is open) is
    set to zero; ``boundary`` a :class:`porodolfinx.boundary.Boundary`: the conditions and loads on
    named facet markers (walls, open, drained and loaded faces, a plate); ``material`` and ``muscle`` are passed to the model; ``forcing``
    (e.g. :class:`porodolfinx.manufactured.ManufacturedForcing`) adds sources
    (``residual(model, tests)``) and boundary values (``boundary_conditions(V, W, doubly)``),
    refreshed by ``update(t_old, t_new)`` before every step; ``forces``: active body
    forces of the model (:class:`porodolfinx.forms.PorousModel`); ``clocks``: further time-dependent
    fields with ``update(t)`` (valves). Muscles, clocks, boundary loads and forcing are updated to the
    scheme's evaluation time of every step (the midpoint, or t^{n+1}).

    ``history`` is what a multistep scheme needs beyond the current state: (the dof values at
    t^{n-1}, dt_prev), or None (the next step starts the scheme afresh).
    """

    def __init__(self, cfg: StepperConfig, msh, periodic=(), pin_point=None, boundary=None, material=None,
                 muscle=None, forcing=None, forces=(), clocks=()):
        self.cfg = cfg
        self.clocks = tuple(clocks)
        self.forcing = forcing
        self.msh = msh
        self.comm = msh.comm
        self.boundary = boundary
        if boundary is not None:
            boundary.bind(cfg)
        # mu: Taylor-Hood with the velocities; p of the compressible model is only projected
        # (no inf-sup condition), so it takes the labels' degree (porodolfinx.layout)
        doubly = cfg.model.kind == "doubly_incompressible"
        self.W = fem.FunctionSpace(msh, LAYOUT.element(msh.ufl_cell(), cfg.fem.degree, doubly))
        # field name -> (collapsed space, its dofs in W)
        self.collapsed = {name: LAYOUT.sub(self.W, name).collapse() for name in LAYOUT.names}

        bcs_on_W = self._dirichlet(self.W, pin_point, doubly)
        self.mpc = dolfinx_mpc.MultiPointConstraint(self.W)
        for indicator, relation in periodic:
            for space in self._scalar_subspaces():
                self.mpc.create_periodic_constraint_geometrical(space, indicator, relation, bcs_on_W)
        if boundary is not None:
            boundary.add_constraints(self.mpc, self.W, bcs_on_W)
        self.mpc.finalize()

        V = self.mpc.function_space
        # the forms live on the MPC's space: so must the conditions (same dof numbers)
        self.bcs = self._dirichlet(V, pin_point, doubly)
        self.w = fem.Function(V, name="state")
        self.w_old = fem.Function(V, name="previous_state")
        self.scheme = time_scheme(cfg.time.scheme, msh)
        self.w_prev = fem.Function(V, name="state_before_previous") if self.scheme.multistep else None
        self.history = None
        self.dt = fem.Constant(msh, PETSc.ScalarType(cfg.time.dt))
        self.model = PorousModel(cfg, msh, self.dt, material=material, muscle=muscle, boundary=boundary,
                                 forces=forces)
        residual = self.model.residual(self.w, self.w_old, self.scheme, self.w_prev)
        if forcing is not None:
            residual -= forcing.residual(self.model, Fields.of(ufl.TestFunction(V)))
        self.F = fem.form(residual)
        self.jacobian = ufl.derivative(residual, self.w, ufl.TrialFunction(V))  # UFL, for the block preconditioner
        self.J = fem.form(self.jacobian)
        self._compile_diagnostics()
        self._compile_guards()

        # the Jacobian on the component blocks its form couples (porodolfinx.sparsity: 47 % of
        # the full pattern on the periodic 3D box)
        self.component = component_of_dof(self.W, list(self.collapsed.values()), self.comm)
        self._matrix_entries = {}  # PETSc handle -> global nonzeros after the last assembly
        self.pattern_growth = 0  # entries allocated outside the cut patterns (none expected)
        pattern = CutPattern(self.J, self.mpc)
        self.A = pattern.matrix(self.coupled_blocks(self.J), self.component)
        self._assemble_matrix(self.J, self.A)
        self.b = dolfinx_mpc.assemble_vector(self.F, self.mpc)
        self.dx_vec = self.b.copy()
        self.block = None
        if cfg.solver.linear_solver == "block":
            self.block = BlockPreconditioner(self.block_problem())
            self.block.create_matrices(pattern)
        del pattern
        release_freed_memory()
        # wall time in matrix assembly (the Jacobian, the preconditioner's), residual assembly, linear solves
        self.seconds = {"assembly": 0.0, "residual": 0.0, "linear": 0.0}
        self.linear = LinearSolver(cfg, self.comm, msh.geometry.dim, self.A, self.block, self._assemble_matrix,
                                   self.seconds)
        self.newton = NewtonSolver(cfg.solver, self)
        self.t = 0.0
        self.step_index = 0
        self.last_step_coefficients = None  # (a0, a2) of the last step if it was a BDF2 step

    def block_problem(self) -> BlockProblem:
        """What the block preconditioner reads of the discretisation (and nothing else)."""
        return BlockProblem(model=self.model, scheme=self.scheme, evaluation_state=self.evaluation_state(),
                            jacobian=self.jacobian, space=self.w.function_space, mixed_space=self.W,
                            collapsed=self.collapsed, bcs=self.bcs, mpc=self.mpc, comm=self.comm,
                            prefix=self.cfg.solver.prefix, owned_dofs=self.owned_dofs,
                            coupled_blocks=self.coupled_blocks, component=self.component)

    # -- the solver parts' counters (read by the driver, the benchmarks and the tests) ---------
    @property
    def ksp(self):
        return self.linear.ksp

    @property
    def linear_iterations(self) -> list[int]:
        """Krylov iterations of every linear solve."""
        return self.linear.iterations

    @property
    def jacobian_updates(self) -> int:
        return self.newton.jacobian_updates

    @property
    def preconditioner_updates(self) -> int:
        return self.linear.preconditioner_updates

    def coupled_blocks(self, form) -> np.ndarray:
        """The component pairs the bilinear ``form`` couples once assembled under the constraints."""
        coupled = coupled_components(form, self.component, self.comm)
        return constraint_closure(coupled, self.mpc, self.component, self.comm)

    def _dirichlet(self, space, pin_point, doubly: bool) -> list:
        """The multiplier pin (if any) and the boundary conditions, on ``space``."""
        bcs = []
        if pin_point is not None and doubly:
            msh = self.msh
            pin = np.asarray(pin_point, dtype=float)[:msh.geometry.dim]

            def at_pin(x):
                return np.isclose(np.linalg.norm(x[:msh.geometry.dim].T - pin, axis=1), 0.0)

            lam = LAYOUT.multiplier
            Q, _ = LAYOUT.sub(self.W, lam).collapse()  # collapsing the MPC's space crashes under MPI
            pin_dofs = fem.locate_dofs_geometrical((LAYOUT.sub(self.W, lam), Q), at_pin)
            if self.comm.allreduce(len(pin_dofs[0]), op=MPI.SUM) == 0:
                raise ValueError(f"no multiplier dof at the pin point {pin_point}")
            bcs.append(fem.dirichletbc(fem.Function(Q), pin_dofs, LAYOUT.sub(space, lam)))
        if self.boundary is not None:
            bcs += self.boundary.dirichlet(space, self.W, doubly)
        if self.forcing is not None:
            bcs += self.forcing.boundary_conditions(space, self.W, doubly)
        return bcs

    def _scalar_subspaces(self):
        """Every scalar component space (mpc 0.5 cannot tabulate blocked sub-spaces of a mixed space)."""
        for _name, _component, sub in LAYOUT.scalar_subspaces(self.W):
            yield sub

    # -- diagnostics -------------------------------------------------------------------
    def _compile_diagnostics(self):
        m = self.model
        fluid, solid = m.momentum_forms(self.w)
        self._M_f = [fem.form(a) for a in fluid]
        self._M_s = [fem.form(a) for a in solid]
        self._E = fem.form(m.energy_form(self.w))
        self._M_scale = fem.form(m.momentum_scale_form(self.w))
        self._rates = [fem.form(a) for a in m.rate_forms(Fields.of(self.w))]
        # (dissipation, muscle power) at the scheme's state of the last step, integrated over the
        # steps by the rule self.scheme.rate_rule
        self.step_rate_forms = [fem.form(a) for a in m.rate_forms(self.step_state())]

    def _compile_guards(self):
        """det grad X (= 1/J) and g at the DG_k nodes of every cell, for :meth:`check_state`."""
        f = Fields.of(self.w)
        space = fem.FunctionSpace(self.msh, ("DG", self.cfg.fem.degree))
        points = space.element.interpolation_points()
        self._guards = [("J > 0 (det grad X > 0)", fem.Expression(self.model.solid(f).det_H, points), 0.0, math.inf),
                        ("0 < g < 1", fem.Expression(self.model.porosity(f), points), 0.0, 1.0)]
        self._guard_function = fem.Function(space)
        owned = space.dofmap.index_map.size_local
        self._guard_points = space.tabulate_dof_coordinates()[:owned, :self.msh.geometry.dim]

    def check_state(self) -> None:
        """Raise :class:`StateError` naming the worst point if J <= 0, g is outside (0, 1) or a
        field is not finite (collective)."""
        finite = bool(np.isfinite(self.w.x.array).all())
        if not self.comm.allreduce(finite, op=MPI.LAND):
            raise StateError("the fields are not finite (NaN or inf)")
        owned = len(self._guard_points)
        for name, expression, lo, hi in self._guards:
            self._guard_function.interpolate(expression)
            values = self._guard_function.x.array[:owned]
            worst = (np.inf, None)
            if owned:
                margin = np.minimum(values - lo, hi - values)
                i = int(np.argmin(margin))
                worst = (float(margin[i]), (float(values[i]), self._guard_points[i].tolist()))
            margin, where = min(self.comm.allgather(worst), key=lambda item: item[0])
            if margin <= 0.0:
                value, point = where
                at = ", ".join(f"{c:.4g}" for c in point)
                raise StateError(f"{name} violated: value {value:.6g} at x = ({at})")

    def integral(self, form) -> float:
        """A compiled scalar form assembled over all ranks."""
        return self.comm.allreduce(fem.assemble_scalar(form), op=MPI.SUM)

    def diagnostics(self) -> dict[str, float]:
        M_f = np.array([self.integral(f) for f in self._M_f])
        M_s = np.array([self.integral(f) for f in self._M_s])
        dissipation, power = (self.integral(f) for f in self._rates)
        out = dict(t=self.t, M_s=M_s[0], M_f=M_f[0], M=M_s[0] + M_f[0], E=self.integral(self._E),
                   dissipation=dissipation, muscle_power=power, M_gross=self.integral(self._M_scale))
        for i in range(1, len(M_f)):  # further components: M_s_1, M_f_1, M_1 (y), ...
            out[f"M_s_{i}"], out[f"M_f_{i}"], out[f"M_{i}"] = M_s[i], M_f[i], M_s[i] + M_f[i]
        if self.cfg.model.kind == "doubly_incompressible":
            D = (1 - self.cfg.model.g0) * self.owned_values("xi") + self.cfg.model.g0 * self.owned_values("phi")
            lo = self.comm.allreduce(D.min() if D.size else np.inf, op=MPI.MIN)
            hi = self.comm.allreduce(D.max() if D.size else -np.inf, op=MPI.MAX)
            out.update(D_min=lo, D_max=hi, D_spread=hi - lo)
        return out

    def owned_dofs(self, fields) -> np.ndarray:
        """Local indices (in the mixed space, sorted) of the owned dofs of ``fields`` (names)."""
        owned = self.W.dofmap.index_map.size_local * self.W.dofmap.index_map_bs
        dofs = np.concatenate([np.asarray(self.collapsed[i][1]) for i in fields])
        return np.sort(dofs[dofs < owned])

    def owned_values(self, field: str, component: int = 0) -> np.ndarray:
        """Owned dof values of one component of the field named ``field`` (no ghosts)."""
        _, dofs = self.collapsed[field]
        bs = self.W.dofmap.index_map_bs
        owned = self.W.dofmap.index_map.size_local * bs
        dofs = np.asarray(dofs)
        dim = self.collapsed[field][0].dofmap.index_map_bs
        dofs = dofs.reshape(-1, dim)[:, component] if dim > 1 else dofs
        return self.w.x.array[dofs[dofs < owned]]

    def gathered(self, field: str) -> np.ndarray:
        """All dof values of the field named ``field`` on every rank, components one after the other, each
        sorted by dof coordinates: comparable between runs whatever the partition."""
        space = self.collapsed[field][0]
        owned = space.dofmap.index_map.size_local
        points = space.tabulate_dof_coordinates()[:owned]
        parts = []
        for component in range(max(1, space.dofmap.index_map_bs)):
            pairs = self.comm.allgather((points, self.owned_values(field, component)))
            coordinates = np.vstack([p for p, _ in pairs])
            values = np.concatenate([v for _, v in pairs])
            parts.append(values[np.lexsort(np.round(coordinates, 12).T[::-1])])
        return np.concatenate(parts)

    def step_state(self) -> Fields:
        """The state (UFL) the diagnostic rates of a step are assembled at, to be integrated by the
        rule ``self.scheme.rate_rule``: the midpoint of the last step (implicit midpoint, rule
        "midpoint"), or the end state (BDF2, rule "bdf2")."""
        return self.scheme.rate_state(Fields.of(self.w), Fields.of(self.w_old))

    def evaluation_state(self) -> Fields:
        """The state (UFL) the scheme evaluates the non-rate terms of the step at."""
        return self.scheme.evaluation(Fields.of(self.w), Fields.of(self.w_old))

    def step_rates(self) -> tuple[float, float]:
        """(dissipation, muscle power) at :meth:`step_state`."""
        return tuple(self.integral(f) for f in self.step_rate_forms)

    # -- state ---------------------------------------------------------------------
    def set_initial(self, field: str, values) -> None:
        """Interpolate ``values`` (a callable of the points) into the field named ``field``."""
        self.w.sub(LAYOUT.index(field)).interpolate(values)
        self.impose_constraints()

    def impose_constraints(self) -> None:
        """Slave dofs from their masters (dolfinx_mpc's backsubstitution adds to the slave
        entries, so they are cleared first)."""
        self.w.x.scatter_forward()
        self.w.x.array[self.mpc.slaves] = 0.0
        self.mpc.backsubstitution(self.w.vector)
        self.w.x.scatter_forward()

    # -- what a checkpoint keeps (porodolfinx.checkpoint reads only these) -------------------
    def dof_keys(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(local indices, integer keys (4 * field position + component), coordinates) of the owned
        dofs: a checkpoint matches dofs by key and place, not by their local numbers."""
        if not hasattr(self, "_dof_keys"):
            W = self.W
            owned = W.dofmap.index_map.size_local * W.dofmap.index_map_bs
            dim = self.msh.geometry.dim
            indices, keys, coords = [], [], []
            for field, c, component in LAYOUT.scalar_subspaces(W):  # scalar pieces: a blocked sub-space cannot tabulate
                c = c or 0
                space, dofs = component.collapse()
                dofs = np.asarray(dofs)
                keep = dofs < owned
                indices.append(dofs[keep])
                keys.append(np.full(int(keep.sum()), 4 * LAYOUT.index(field) + c, dtype=np.int64))
                coords.append(space.tabulate_dof_coordinates()[keep, :dim])
            self._dof_keys = tuple(np.concatenate(part) for part in (indices, keys, coords))
        return self._dof_keys

    def state_record(self) -> dict:
        """The owned dofs' values (and a multistep scheme's history) in :meth:`dof_keys`' order,
        with t, the step, dt and the global size."""
        indices, keys, coords = self.dof_keys()
        history, history_dt = self.history if self.history is not None else (np.zeros_like(self.w.x.array), 0.0)
        return dict(keys=keys, coords=coords, values=self.w.x.array[indices].copy(), history=history[indices].copy(),
                    history_dt=history_dt, t=self.t, step=self.step_index, dt=float(self.dt.value),
                    global_size=self.w.vector.getSize())

    def load_state(self, values: np.ndarray, history: np.ndarray | None, history_dt: float, t: float, step: int,
                   dt: float) -> None:
        """Set the state from owned dof values in :meth:`dof_keys`' order (and the history, if
        ``history_dt`` > 0), the time, the step and dt; the loads follow."""
        indices = self.dof_keys()[0]
        self.history = None
        if history_dt > 0.0:
            self.w.x.array[indices] = history
            self.impose_constraints()
            self.history = (self.w.x.array.copy(), history_dt)
        self.w.x.array[indices] = values
        self.impose_constraints()
        self.t, self.step_index = t, step
        self.set_dt(dt)
        self.align_loads_time()

    @property
    def global_size(self) -> int:
        return self.w.vector.getSize()

    def snapshot(self):
        return self.w.x.array.copy(), self.t, self.step_index, self.history

    def restore(self, snap) -> None:
        array, self.t, self.step_index, self.history = snap
        self.w.x.array[:] = array

    def renew_jacobian(self) -> None:
        """Assemble and factorise the Jacobian afresh at the next Newton iteration."""
        self.newton.invalidate()

    def set_interrupt(self, check) -> None:
        """A collective ``check()`` (a stop request) asked at every Newton iteration and every few
        Krylov iterations; when it is True the step raises :class:`porodolfinx.newton.StepInterrupted`
        and :func:`fixed_advance` / :func:`adaptive_advance` put the state back to the step's start."""
        self.newton.interrupt = check
        self.linear.set_interrupt(check)

    def abandon(self, snap) -> None:
        """Back to the snapshot ``snap`` of a step's start after an interrupted step: the state, its
        time and history, the loads' time; the Jacobian renewed (the kept one is the abandoned
        iterate's)."""
        self.restore(snap)
        self.align_loads_time()
        self.renew_jacobian()

    def set_dt(self, dt: float) -> None:
        if dt != float(self.dt.value):
            self.newton.invalidate()  # the Jacobian depends on dt
        self.dt.value = dt

    def differential_norm(self, array) -> float:
        """Global 2-norm over the owned dofs of the labels and velocities. The multiplier is
        left out: it is algebraic and, with the midpoint rule, lives at the step midpoint, so
        one step and two half steps place it at different times."""
        if not hasattr(self, "_differential_dofs"):
            self._differential_dofs = self.owned_dofs(LAYOUT.differential)
        local = array[self._differential_dofs]
        return math.sqrt(self.comm.allreduce(float(np.dot(local, local)), op=MPI.SUM))

    # -- one step ------------------------------------------------------------------
    def step(self) -> NewtonReport:
        """Advance by dt; raises :class:`SolverError` (state left at the last good step) when Newton
        or a linear solve fails or the new state leaves the model's range (:meth:`check_state`).

        A multistep scheme without history starts with one TR-BDF2 step (:mod:`porodolfinx.schemes`):
        an implicit midpoint stage to t + gamma dt, then a BDF2 stage to t + dt from t and that
        stage; the history is then (the state at t, dt). After a step in which a load jumps (a
        sudden load's first step) the history is dropped: the next step starts the scheme afresh
        from the loaded state (the step before the jump is no smooth history: BDF2 differenced
        across it put 5 % of p0 into Cryer's centre pressure at the second step)."""
        dt = float(self.dt.value)
        t_start = self.t
        self.last_step_coefficients = None
        if not self.scheme.multistep or self.history is not None:
            report = self._advance(dt, None if self.history is None else dt / self.history[1])
            if self.scheme.multistep:
                self.last_step_coefficients = self.scheme.step_coefficients()
            self.forget_history_across_jumps(t_start)
            return report
        start = self.snapshot()
        try:
            first = self._advance(START_STAGE * dt, None)
            second = self._advance((1 - START_STAGE) * dt, (1 - START_STAGE) / START_STAGE)
        except (SolverError, StepInterrupted):
            self.restore(start)
            raise
        finally:
            self.set_dt(dt)
        self.history = (start[0], dt)
        self.step_index = start[2] + 1
        self.forget_history_across_jumps(t_start)
        return NewtonReport(first.iterations + second.iterations, second.residual,
                            first.linear_iterations + second.linear_iterations)

    def forget_history_across_jumps(self, t_start: float) -> None:
        """Drop a multistep scheme's history if a boundary load jumped between ``t_start`` and now."""
        if self.scheme.multistep and self.boundary is not None and self.boundary.jumps_in(t_start, self.t):
            self.history = None

    def _advance(self, dt: float, ratio: float | None) -> NewtonReport:
        """One step of size ``dt`` (the scheme's ratio dt / dt_prev, or None without history)."""
        self.set_dt(dt)
        if self.scheme.multistep:
            if ratio is not None:
                self.w_prev.x.array[:] = self.history[0]
            if self.scheme.set_ratio(ratio):
                self.newton.invalidate()  # the Jacobian depends on the scheme's coefficients
        self.w_old.x.array[:] = self.w.x.array
        t_new = self.t + dt
        t_eval = self.scheme.evaluation_time(self.t, dt)
        self._set_loads_time(t_eval)
        if self.forcing is not None:
            self.forcing.update(t_eval, t_new)
        try:
            try:
                report = self.newton.solve()
            except (NewtonError, LinearSolveError) as error:
                raise SolverError(str(error)) from None
            self.check_state()
        except SolverError:
            self.w.x.array[:] = self.w_old.x.array
            raise
        if self.scheme.multistep:
            self.history = (self.w_old.x.array.copy(), dt)
        self.t = t_new
        self.step_index += 1
        self.align_loads_time()
        return report

    def _set_loads_time(self, t: float) -> None:
        self.model.muscle.update(t)
        for clock in self.clocks:
            clock.update(t)
        if self.boundary is not None:
            self.boundary.update(t)

    def align_loads_time(self) -> None:
        """Set the muscles and face loads to the time the diagnostic rates of the current state
        belong to: t itself where they are end-state rates (BDF2), the last step's midpoint
        otherwise (as that step left them). Called after every step and after a restart, so that
        a resumed run evaluates its rates as the uninterrupted one did."""
        if self.scheme.rate_rule != "midpoint":
            self._set_loads_time(self.t)
        elif self.step_index > 0:
            self._set_loads_time(self.t - 0.5 * float(self.dt.value))

    def _assemble_matrix(self, form, matrix) -> None:
        # a nonzero outside the sampled component blocks (porodolfinx.sparsity) is allocated on
        # insertion: correct, but it means the sampling missed a coupling; say so once
        known = self._matrix_entries.get(matrix.handle)
        if known is None:  # the pattern as created, before its first assembly
            known = int(matrix.getInfo(PETSc.Mat.InfoType.GLOBAL_SUM)["nz_used"])
        matrix.zeroEntries()
        dolfinx_mpc.assemble_matrix(form, self.mpc, bcs=self.bcs, A=matrix)
        entries = int(matrix.getInfo(PETSc.Mat.InfoType.GLOBAL_SUM)["nz_used"])
        self._matrix_entries[matrix.handle] = entries
        if entries > known:
            if not self.pattern_growth:
                root_print(f"porodolfinx: warning: {entries - known} matrix entries fell outside the component "
                           "blocks found by sampling the forms' kernels (porodolfinx.sparsity); PETSc allocated "
                           "them, the results are unaffected", comm=self.comm)
            self.pattern_growth += entries - known

    # -- the Newton system (porodolfinx.newton.NewtonSystem) -------------------------------
    @property
    def state(self) -> np.ndarray:
        return self.w.x.array

    def assemble_jacobian(self, stale: bool) -> None:
        start = time.perf_counter()
        self._assemble_matrix(self.J, self.A)
        self.seconds["assembly"] += time.perf_counter() - start
        self.linear.jacobian_renewed(stale)

    def solve_increment(self, it: int) -> int:
        return self.linear.solve(self.b, self.dx_vec, it)

    def apply_increment(self) -> tuple[float, float]:
        self.dx_vec.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        self.mpc.backsubstitution(self.dx_vec)
        self.w.vector.axpy(-1.0, self.dx_vec)
        self.w.x.scatter_forward()
        return self.dx_vec.norm(), self.w.vector.norm()

    def assemble_residual(self) -> float:
        start = time.perf_counter()
        with self.b.localForm() as local:
            local.set(0.0)
        dolfinx_mpc.assemble_vector(self.F, self.mpc, b=self.b)
        self.b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        fem.petsc.set_bc(self.b, self.bcs, self.w.vector, -1.0)
        norm = self.b.norm()
        self.seconds["residual"] += time.perf_counter() - start
        return norm


def substep_sizes(dt: float, level: int) -> list[float]:
    """Substeps h, h, 2h, ..., dt/2 (h = dt / 2**level) that sum to dt: each is at most twice
    the one before, so BDF2 stays zero-stable (ratio < 2.414), and the next full step dt is
    twice the last."""
    h = dt / 2 ** level
    return [h] + [h * 2 ** k for k in range(level)]


def graded_start(sizes: list[float], previous: float | None) -> list[float]:
    """``sizes`` (a step's substeps) with the first one taken as :func:`substep_sizes` of the level
    that starts at most at ``previous`` (the step before, None: no history) when it is more than
    :data:`MULTISTEP_MAX_GROWTH` times ``previous``: a multistep scheme then grows back at ratios
    of at most 2 (variable-step BDF2 is zero-stable below 2.414). Such a step follows substeps: a
    scenario's planned ones (a ramp's), or a retry's that ended below half the next step."""
    if previous is None or sizes[0] <= MULTISTEP_MAX_GROWTH * previous * (1 + 1e-9):
        return list(sizes)
    return substep_sizes(sizes[0], math.ceil(math.log2(sizes[0] / previous) - 1e-9)) + list(sizes[1:])


@dataclasses.dataclass
class FixedStep:
    report: NewtonReport  # summed over the substeps of a retried step
    increments: dict  # of the step integrals
    ends: dict
    substeps: int  # 1: the step as it stands
    retried: bool = False  # taken in finer substeps than planned, after a failure


def fixed_advance(stepper: TimeStepper, measure, ends: dict, levels: int, notify=None,
                  planned: list[float] | None = None) -> FixedStep:
    """One step of the stepper's dt, in the ``planned`` substeps if given (sizes that sum to dt,
    e.g. :meth:`porodolfinx.scenario.Scenario.planned_substeps`). A step whose Newton or linear
    solve fails, or whose state leaves the model's range, is retried from its start with each
    planned size as :func:`substep_sizes` of level 1, 2, ..., ``levels`` (the same end time, so
    outputs stay on the fixed grid); the run stops only when the finest also fails. Raises
    :class:`SolverError` with the first failure's reason. ``notify(error, substeps)``, if given,
    is told of each retry before it starts. A multistep scheme's step more than twice the one
    before starts graded (:func:`graded_start`)."""
    dt = float(stepper.dt.value)
    previous = stepper.history[1] if stepper.scheme.multistep and stepper.history is not None else None
    plan = graded_start(list(planned) if planned else [dt], previous)
    start = stepper.snapshot()
    first_failure = None
    for level in range(levels + 1):
        sizes = [part for size in plan for part in substep_sizes(size, level)] if level else plan
        reports, increments, carry = [], {}, ends
        try:
            for size in sizes:
                stepper.set_dt(size)
                reports.append(stepper.step())
                part, carry = measure(stepper, size, carry)
                increments = StepIntegrals.summed(increments, part)
        except StepInterrupted:
            stepper.abandon(start)
            raise
        except SolverError as err:
            first_failure = first_failure or err
            stepper.restore(start)
            stepper.renew_jacobian()
            if notify is not None and level < levels:
                notify(err, len(plan) * len(substep_sizes(dt, level + 1)))
            continue
        finally:
            stepper.set_dt(dt)
        stepper.step_index = start[2] + 1
        stepper.t = start[1] + dt  # on the fixed grid, not the substeps' rounded sum
        report = NewtonReport(sum(r.iterations for r in reports), reports[-1].residual,
                              sum(r.linear_iterations for r in reports))
        return FixedStep(report, increments, carry, len(sizes), retried=level > 0)
    if not levels:
        raise first_failure
    counts = ", ".join(str(len(plan) * len(substep_sizes(dt, level))) for level in range(1, levels + 1))
    raise SolverError(f"{first_failure} (retried as {counts} substeps, the smallest dt / {2 ** levels}: "
                      f"all failed)")


@dataclasses.dataclass
class AdaptiveStep:
    dt: float  # the step taken
    dt_next: float  # the proposed next step
    newton_iterations: int
    linear_iterations: int
    increments: dict  # of the step integrals, over the two half steps
    ends: dict  # the end rates the next step's trapezoid integrals start from
    rejected: int


def adaptive_advance(stepper: TimeStepper, dt: float, dt_limit: float, measure=None, ends=None) -> AdaptiveStep:
    """One accepted step by step doubling (both schemes are second order, so the Richardson
    estimate of the error of the two half steps is their difference from the full step over 3).
    Raises :class:`SolverError` after ``max_retries`` rejections. A multistep scheme continues
    from the accepted step's two ends (spacing dt): the next full step's dt / dt_prev is then at
    most 2, inside BDF2's zero-stability bound.

    ``measure(stepper, dt, ends) -> (increments, ends)`` (e.g.
    :meth:`porodolfinx.diagnostics.StepIntegrals.increments`) is called after each half step,
    starting from ``ends``; the accepted step returns the sum of the increments."""
    time_cfg = stepper.cfg.time
    start = stepper.snapshot()
    rejected = 0
    dt = min(dt, dt_limit)
    if stepper.scheme.multistep and stepper.history is not None:
        dt = min(dt, MULTISTEP_MAX_GROWTH * stepper.history[1])
    for _ in range(time_cfg.max_retries + 1):
        if dt < time_cfg.dt_min:
            break
        try:
            stepper.set_dt(dt)
            full = stepper.step()
            w_full = stepper.w.x.array.copy()
            stepper.restore(start)
            stepper.set_dt(0.5 * dt)
            halves, carry, increments = [], ends, {}
            for _half in range(2):
                halves.append(stepper.step())
                if measure is not None:
                    part, carry = measure(stepper, 0.5 * dt, carry)
                    increments = StepIntegrals.summed(increments, part)
        except StepInterrupted:
            stepper.abandon(start)
            raise
        except SolverError:
            stepper.restore(start)
            rejected += 1
            dt *= 0.25
            continue
        error = stepper.differential_norm(stepper.w.x.array - w_full) / 3.0
        scale = stepper.differential_norm(stepper.w.x.array) + np.finfo(float).eps
        ratio = error / (time_cfg.tolerance * scale)
        factor = 0.9 * max(ratio, 1e-10) ** (-1.0 / 3.0)
        if ratio <= 1.0:
            if stepper.scheme.multistep:
                stepper.history = (start[0], dt)
                stepper.forget_history_across_jumps(start[1])
                if measure is not None:
                    carry = StepIntegrals.merged(carry, increments)
            reports = [full] + halves
            return AdaptiveStep(dt=dt, dt_next=dt * min(2.0, factor),
                                newton_iterations=sum(r.iterations for r in reports),
                                linear_iterations=sum(r.linear_iterations for r in reports),
                                increments=increments, ends=carry, rejected=rejected)
        stepper.restore(start)
        rejected += 1
        dt *= max(0.2, factor)
    raise SolverError(f"adaptive step rejected or failed {rejected} times (dt = {dt:.3g}, dt_min = "
                      f"{time_cfg.dt_min:.3g}, tolerance {time_cfg.tolerance:.1e})")

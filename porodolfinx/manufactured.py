"""Manufactured solutions of both models: verification of the FEniCSx discretisation.

Smooth exact fields on the box [-1/2, 1/2] x [0, 1]^(d-1) (any dimension),

    xi = A s(t) a(x),  phi = A s(t) b(x),  u_s = U c(t) e(x),  u_f = U c(t) f(x),
    lam = P c(t) m(x),  s = 1 + sin(omega t),  c = sin(omega t),

with trigonometric a, b, e, f, m that do not vanish on the boundary. The source of every
equation is the continuous residual of the exact fields, in the same weak form as the
time step (:meth:`porodolfinx.forms.PorousModel.weak_form`): the momenta's time
derivatives exactly, every other term at the scheme's evaluation time (the step midpoint,
or BDF2's t^{n+1}), the constraint at the end of the step, the multiplier at the
evaluation time. The run starts deformed and at rest
(c(0) = 0): initial velocities that do not satisfy the discrete constraint would start
an undamped oscillation (implicit midpoint does not damp stiff modes) whose amplitude
converges erratically (measured with c = cos: u_s order 0.9 from 16 to 32 cells in 2D).
Every field is held at its exact value on
the boundary (the compressible model's projected pressure is algebraic and is left
free). With A = 0.08 the label gradient reaches 0.5, so det grad X varies by +-40%:
every nonlinear term matters. The muscle stress (`[muscle]`, e.g. the patch) is part
of the residual and so of the source.

Design orders (Taylor-Hood P2/P1, either scheme): L2 errors O(h^3) for the labels,
O(h^2) for the velocities (neither phase has viscosity: no elliptic gain) and for mu,
O(dt^2) in time.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI
from petsc4py import PETSc

from .config import Config
from .driver import Driver
from .forms import Fields, Rates, measure
from .kinematics import identity
from .materials import UniformMaterial
from .muscle import LabelMuscle
from .scenario import Scenario, Schedule
from .layout import LAYOUT
from .timestepping import SolverError, TimeStepper

FIELD_NAMES = LAYOUT.names  # the error and difference keys, in the layout's order


def _interpolated(space, exact):
    """A function on ``space`` interpolating the UFL expression ``exact``, and the compiled
    expression (to interpolate again when its time changes)."""
    expression = fem.Expression(exact, space.element.interpolation_points())
    value = fem.Function(space)
    value.interpolate(expression)
    return value, expression


@dataclasses.dataclass(frozen=True)
class ManufacturedSolution:
    """Amplitudes of the exact fields: labels A (box lengths), velocities U, multiplier P;
    angular frequency omega (per unit time)."""

    amplitude: float = 0.08
    speed: float = 0.5
    multiplier: float = 0.3
    omega: float = 2.0

    def _shapes(self, x):
        d = len(x)
        nxt = [x[(i + 1) % d] for i in range(d)]
        pi = math.pi
        a = ufl.as_vector([ufl.sin(pi * x[i] + 1.0) * ufl.cos(pi * nxt[i]) for i in range(d)])
        b = ufl.as_vector([-ufl.cos(pi * x[i]) * ufl.sin(pi * nxt[i] + 0.5) for i in range(d)])
        e = ufl.as_vector([ufl.sin(pi * nxt[i]) + 0.5 * ufl.cos(pi * x[i]) for i in range(d)])
        f = ufl.as_vector([ufl.cos(pi * nxt[i]) * ufl.sin(pi * x[i] + 0.3) for i in range(d)])
        m = ufl.sin(pi * x[0] + 0.2) * ufl.cos(pi * x[1 % d])
        return a, b, e, f, m

    def fields(self, x, t) -> Fields:
        """The exact fields at time ``t`` (a UFL scalar) and point ``x``."""
        a, b, e, f, m = self._shapes(x)
        s, c = 1 + ufl.sin(self.omega * t), ufl.sin(self.omega * t)
        A, U = self.amplitude, self.speed
        return Fields(xi=A * s * a, phi=A * s * b, u_f=U * c * f, u_s=U * c * e, lam=self.multiplier * c * m)

    def rates(self, model, x, t) -> Rates:
        """Exact time derivatives of the momenta and labels (uniform material)."""
        if not isinstance(model.material, UniformMaterial):
            raise TypeError("manufactured solutions are defined for a uniform material only")
        a, b, e, f, m = self._shapes(x)
        omega, A, U = self.omega, self.amplitude, self.speed
        s_t = omega * ufl.cos(omega * t)
        c_t = omega * ufl.cos(omega * t)
        exact = self.fields(x, t)
        xi_t, phi_t = A * s_t * a, A * s_t * b
        uf_t, us_t = U * c_t * f, U * c_t * e

        def det_rate(displacement, displacement_t):
            H = identity(x) + ufl.grad(displacement)
            return ufl.det(H) * ufl.tr(ufl.inv(H) * ufl.grad(displacement_t))

        cfg = model.cfg.model
        g = model.porosity(exact)
        if model.doubly:
            g_t = -(1 - cfg.g0) * det_rate(exact.xi, xi_t)
        else:
            g_t = cfg.g0 * det_rate(exact.phi, phi_t)
        rho_s = model.solid_density(exact)
        rho_s_t = cfg.rho_s0 * det_rate(exact.xi, xi_t)
        return Rates(fluid_momentum=model.rho_f * (g_t * exact.u_f + g * uf_t),
                     solid_momentum=rho_s_t * exact.u_s + rho_s * us_t, xi=xi_t, phi=phi_t)


class ManufacturedForcing:
    """Sources and boundary values of a :class:`ManufacturedSolution` for a
    :class:`porodolfinx.timestepping.TimeStepper` (its ``forcing``)."""

    def __init__(self, solution: ManufacturedSolution, msh):
        self.solution = solution
        self.msh = msh
        self.x = ufl.SpatialCoordinate(msh)
        self.t_mid = fem.Constant(msh, PETSc.ScalarType(0.0))
        self.t_new = fem.Constant(msh, PETSc.ScalarType(0.0))
        self._boundary_values = {}  # field -> (function, expression), shared by every call, refreshed by update()

    def residual(self, model, tests):
        """The source: the weak form of the exact fields over the step."""
        mid = self.solution.fields(self.x, self.t_mid)
        end = self.solution.fields(self.x, self.t_new)
        rates = self.solution.rates(model, self.x, self.t_mid)
        return model.weak_form(rates, mid, end, mid.lam, tests)

    def boundary_conditions(self, space, W, doubly: bool) -> list:
        """Exact values on the whole boundary for every field (but the compressible model's p)."""
        msh = self.msh
        tdim = msh.topology.dim
        msh.topology.create_connectivity(tdim - 1, tdim)
        facets = mesh.exterior_facet_indices(msh.topology)
        end = self.solution.fields(self.x, self.t_new)
        mid = self.solution.fields(self.x, self.t_mid)
        bcs = []
        for name in LAYOUT.names:
            multiplier = name == LAYOUT.multiplier
            if multiplier and not doubly:  # the projected pressure is algebraic: no boundary values
                continue
            if name not in self._boundary_values:  # the stepper asks twice (its W and the constrained space)
                exact = getattr(mid if multiplier else end, name)
                self._boundary_values[name] = _interpolated(LAYOUT.sub(W, name).collapse()[0], exact)
            value = self._boundary_values[name][0]
            dofs = fem.locate_dofs_topological((LAYOUT.sub(W, name), value.function_space), tdim - 1, facets)
            bcs.append(fem.dirichletbc(value, dofs, LAYOUT.sub(space, name)))
        return bcs

    def update(self, t_eval: float, t_new: float) -> None:
        """The times of the step's evaluated terms (the scheme's: the midpoint, or t_new) and its end."""
        self.t_mid.value = t_eval
        self.t_new.value = t_new
        for value, expression in self._boundary_values.values():
            value.interpolate(expression)


def box_mesh(dim: int, cells: int, comm: MPI.Comm):
    """[-1/2, 1/2] x [0, 1]^(d-1) with ``cells`` simplices per side (an interval in 1D)."""
    lower, upper = [-0.5] + [0.0] * (dim - 1), [0.5] + [1.0] * (dim - 1)
    if dim == 1:
        return mesh.create_interval(comm, cells, [-0.5, 0.5])
    if dim == 2:
        return mesh.create_rectangle(comm, [np.array(lower), np.array(upper)], [cells] * 2, mesh.CellType.triangle)
    return mesh.create_box(comm, [np.array(lower), np.array(upper)], [cells] * 3, mesh.CellType.tetrahedron)


@dataclasses.dataclass
class ManufacturedRun:
    """L2 errors at the end time (mu against its value at the scheme's time) and solver counts."""

    cells: int
    dt: float
    steps: int
    unknowns: int
    errors: dict[str, float]
    newton_iterations: list[int]
    linear_iterations: list[int]
    fields: dict[str, np.ndarray]  # every dof of each field at the end (TimeStepper.gathered)


class ManufacturedBox(Scenario):
    """``steps`` steps of ``cfg.time.dt`` from the exact state at t = 0 on :func:`box_mesh`
    with ``cells`` cells per side, forced by ``solution`` through ``forcing`` (a
    :class:`ManufacturedForcing` or a subclass with another source): outputs at the start and
    the end."""

    label = "manufactured"

    def __init__(self, cfg: Config, cells: int, steps: int, solution: ManufacturedSolution,
                 forcing: type = None):
        super().__init__(cfg)
        self.cells, self.steps, self.solution = cells, steps, solution
        self.forcing = forcing or ManufacturedForcing

    def schedule(self) -> Schedule:
        return Schedule(dt=self.cfg.time.dt, t_end=self.steps * self.cfg.time.dt, steps=self.steps,
                        output_every=self.steps)

    def mesh(self, comm):
        """The box of the run (:func:`box_mesh`; a subclass may take another domain)."""
        return box_mesh(self.cfg.domain.dim, self.cells, comm)

    def build(self, comm):
        msh = self.mesh(comm)
        stepper = self.stepper = TimeStepper(self.cfg, msh, forcing=self.forcing(self.solution, msh),
                                             muscle=LabelMuscle(self.cfg.muscle, self.cfg.domain, msh))
        x = ufl.SpatialCoordinate(msh)
        initial = self.solution.fields(x, fem.Constant(msh, PETSc.ScalarType(0.0)))
        for name, exact in initial.items():
            collapsed, dofs = stepper.collapsed[name]
            stepper.w.x.array[np.asarray(dofs)] = _interpolated(collapsed, exact)[0].x.array
        stepper.w.x.scatter_forward()
        return stepper

    def errors(self) -> dict[str, float]:
        """L2 errors of the final state (mu against its exact value at the scheme's multiplier time
        of the last step: the midpoint, or the end)."""
        stepper, solution = self.stepper, self.solution
        msh = stepper.msh
        x = ufl.SpatialCoordinate(msh)
        exact_end = solution.fields(x, fem.Constant(msh, PETSc.ScalarType(stepper.t)))
        t_lam = stepper.t - stepper.scheme.multiplier_lag * self.cfg.time.dt
        exact_mid = solution.fields(x, fem.Constant(msh, PETSc.ScalarType(t_lam)))
        dx = measure("dx", msh, self.cfg, degree=4 * self.cfg.fem.degree + 2)
        errors = {}
        for (name, h), e in zip(Fields.of(stepper.w).items(), exact_end.values()):
            if name == LAYOUT.multiplier:
                e = exact_mid.lam
            errors[name] = math.sqrt(stepper.integral(fem.form(ufl.inner(h - e, h - e) * dx)))
        return errors


def run_manufactured(cfg: Config, cells: int, steps: int, solution: ManufacturedSolution | None = None,
                     comm: MPI.Comm = MPI.COMM_WORLD, forcing: type = None, box: type = None) -> ManufacturedRun:
    """Run :class:`ManufacturedBox` (or its subclass ``box``); raises
    :class:`porodolfinx.timestepping.SolverError` if it stops early."""
    scenario = (box or ManufacturedBox)(cfg, cells, steps, solution or ManufacturedSolution(), forcing)
    result = Driver(scenario, comm, progress=False).run()
    if not result.completed:
        raise SolverError(result.message)
    stepper = result.stepper
    fields = {name: stepper.gathered(name) for name in FIELD_NAMES}
    return ManufacturedRun(cells=cells, dt=cfg.time.dt, steps=steps, unknowns=stepper.W.dofmap.index_map.size_global,
                           errors=scenario.errors(), newton_iterations=result.newton_per_step,
                           linear_iterations=list(stepper.linear_iterations), fields=fields)


def difference_norms(a: ManufacturedRun, b: ManufacturedRun) -> dict[str, float]:
    """max |a - b| over the dofs of each field (same mesh), for time-step orders and solver comparisons."""
    return {name: float(np.abs(a.fields[name] - b.fields[name]).max(initial=0.0)) for name in FIELD_NAMES}

"""Boundary conditions and loads: objects on named facet markers, for any mesh
(docs/formulation.md, section 5; the paper's `no_slip`, `free_slip`, `BC_general_2`).

A :class:`Boundary` holds the facet tags, the names of their markers (``{"bath_top": 3, ...}``;
never a bare integer in a form) and a tuple of conditions, each on one marker:

- :class:`NoSlip`: the phases' velocities vanish, u = 0 (for the solid also xi = 0: anchored);
- :class:`FreeSlip` (and :class:`Symmetry`, a mirror plane): no normal motion, u . n = 0 (the
  solid also xi . n = 0), the tangential traction free (natural; the muscle stress enters it);
- :class:`Axis`: the axis r = 0 of an axisymmetric body: u_r = 0, xi_r = 0 and phi_r = 0;
- :class:`Fixed`: the solid anchored (u_s = 0, xi = 0), the fluid free slip (impermeable);
- :class:`Open` (fluid, doubly incompressible model): the multiplier is prescribed, mu = 0, so
  the mixture may cross; inflowing water has its position as label (phi = 0), and the momentum
  the fluid carries out is a boundary term;
- :class:`Drained`: the pore pressure P(t) is prescribed, the effective traction free;
- :class:`Loaded`: drained, with the compressive normal traction T(t) on the skeleton;
- :class:`Support`: a rigid permeable support (a filter plate): the solid anchored, drained;
- :class:`Plate`: a rigid, frictionless, impermeable plate: u_s . n = u_f . n = V(t), one unknown
  V for the whole face (a dolfinx_mpc constraint), carrying the total force F(t).

Each load's time course is a :class:`Ramp` of its own. Where a phase has no condition on a
facet its normal velocity is left free, so the constraint's natural condition
(g u_f + (1-g) u_s) . n = 0 closes it.

How the conditions enter the weak form of :mod:`porodolfinx.forms`:

* Doubly incompressible. The momenta carry the multiplier as ``(g v_f + (1-g) v_s) . grad mu``,
  so the natural traction of the solid is the effective one, sigma_e n. A prescribed pore
  pressure P is the Dirichlet condition mu = P, which also frees the mixture flux; a load adds
  ``T n . v_s`` (total traction -(T + P) n). On the plate mu is unknown, so there the multiplier
  terms are written in divergence form, ``-mu div(g v_f + (1-g) v_s)`` and ``-div(flux) q``: the
  boundary terms ``- mu (g v_f + (1-g) v_s) . n - (flux . n) q`` make the plate's natural
  condition the TOTAL normal force, int (sigma_e n - mu n) . n ds = -F, and its constraint
  flux . n = V.
* Compressible matrix. The mixture's total stress is sigma_e (the fluid's -g grad p and the
  solid's +g grad p cancel), so a face with pore pressure P carries the total traction -P n
  (``P n . v_s``, plus ``T n . v_s`` if loaded). The pore pressure the fluid feels is the
  projection lam of p = dV/dg, and lam = P is the Dirichlet condition (its projection equation
  is dropped on the face's dofs; p itself is algebraic in the state). Imposing p = P weakly
  instead, by the fluid term in divergence form (``-lam div(g v_f) + P g v_f . n``), is stable
  in 1D but not beside a plate: on Mandel's problem an undamped in-phase mode grew from the
  drained side to 45 % of p0 by c t / a^2 = 0.15 (8 x 8 cells), faster for larger beta.

Where a phase crosses a face (open and drained faces, the plate), the momentum it carries out,
``rho (u . n) u . v``, is added (the convective terms are integrated by parts).

A fixed Eulerian face is where the boundary condition holds, although the solid moves across
it: at small strain this is the classical condition at the reference face to first order in
the displacement; at large strain it is the condition on the material that is at the face now
(the solid at a drained face is drawn in from, or pushed out to, beyond the domain).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import ufl
from dolfinx import cpp, fem
from mpi4py import MPI
from petsc4py import PETSc

from .config import ConfigError
from .layout import LABEL_OF_PHASE, LAYOUT, VELOCITY_OF_PHASE
from .parallel import coordinate_scale

PHASES = ("fluid", "solid")


class BoundaryError(ConfigError):
    """A boundary condition refers to an unknown marker or cannot be imposed."""


@dataclasses.dataclass(frozen=True)
class Ramp:
    """A load's time course: the fraction (1 - cos(pi t / duration)) / 2 of it over ``duration``,
    then all of it (``duration`` 0: all of it from t = 0+, a sudden load)."""

    duration: float = 0.0

    def __post_init__(self):
        if not (math.isfinite(self.duration) and self.duration >= 0.0):
            raise BoundaryError(f"ramp duration = {self.duration!r}: must be a finite number >= 0")

    def jumps_in(self, t0: float, t1: float) -> bool:
        """Whether the load jumps in the step from ``t0`` to ``t1``: a sudden load, at t = 0+."""
        return self.duration == 0.0 and t0 <= 0.0 < t1

    def factor(self, t: float) -> float:
        if self.duration == 0.0 or t >= self.duration:
            return 1.0
        return 0.5 * (1.0 - math.cos(math.pi * max(t, 0.0) / self.duration))


def _check_phases(marker: str, phases: tuple) -> None:
    for phase in phases:
        if phase not in PHASES:
            raise BoundaryError(f"[boundary] {marker}: phase {phase!r}: must be one of "
                                f"{', '.join(map(repr, PHASES))}")


# -- the conditions -------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Condition:
    """A condition on the facets of one named marker. ``walls``: the (phase, kind) velocity
    conditions it imposes, kind "no_slip" or "free_slip" (for the solid also on its label)."""

    marker: str
    kind = "condition"

    def walls(self) -> tuple[tuple[str, str], ...]:
        return ()


@dataclasses.dataclass(frozen=True)
class NoSlip(Condition):
    """u = 0 for each of ``phases`` (the solid also anchored, xi = 0)."""

    phases: tuple = PHASES
    kind = "no_slip"

    def __post_init__(self):
        _check_phases(self.marker, self.phases)

    def walls(self):
        return tuple((phase, "no_slip") for phase in self.phases)


@dataclasses.dataclass(frozen=True)
class FreeSlip(Condition):
    """u . n = 0 for each of ``phases`` (the solid also xi . n = 0); tangential traction free.
    Implemented for facets normal to a coordinate axis."""

    phases: tuple = ("solid", "fluid")
    kind = "free_slip"

    def __post_init__(self):
        _check_phases(self.marker, self.phases)

    def walls(self):
        return tuple((phase, "free_slip") for phase in self.phases)


@dataclasses.dataclass(frozen=True)
class Symmetry(FreeSlip):
    """A mirror plane: free slip of both phases (no flow across, no tangential traction)."""

    kind = "symmetry"


@dataclasses.dataclass(frozen=True)
class Axis(Symmetry):
    """The axis r = 0 of an axisymmetric body (``[model] coordinates = "axisymmetric"``): no radial
    motion of either phase and no radial label displacement, u_r = 0, xi_r = 0 and phi_r = 0 (the
    hoop stretches R / r and the fluid's are then regular there); the axial components free."""

    kind = "axis"


@dataclasses.dataclass(frozen=True)
class Fixed(Condition):
    """The solid anchored (u_s = 0, xi = 0), the fluid impermeable (u_f . n = 0)."""

    kind = "fixed"

    def walls(self):
        return (("solid", "no_slip"), ("fluid", "free_slip"))


@dataclasses.dataclass(frozen=True)
class Open(Condition):
    """The fluid crosses: mu = 0 (doubly incompressible model only), phi = 0 for inflowing water."""

    kind = "open"


@dataclasses.dataclass(frozen=True)
class Drained(Condition):
    """The pore pressure ``pressure`` (units of the elastic modulus) times ``course``; the
    effective traction free."""

    pressure: float = 0.0
    course: Ramp = Ramp()
    kind = "drained"

    def __post_init__(self):
        if not math.isfinite(self.pressure):
            raise BoundaryError(f"[boundary] {self.marker}: pressure = {self.pressure!r}: must be a finite number")


@dataclasses.dataclass(frozen=True)
class Loaded(Drained):
    """Drained (pore pressure ``pressure``), with the compressive normal traction ``traction`` on
    the skeleton (positive: compression), both times ``course``."""

    traction: float = 0.0
    kind = "loaded"

    def __post_init__(self):
        super().__post_init__()
        if not (math.isfinite(self.traction) and self.traction != 0.0):
            raise BoundaryError(f"[boundary] {self.marker} = 'loaded': traction = {self.traction!r}: must be a "
                                "nonzero finite number (use Drained for no load)")


@dataclasses.dataclass(frozen=True)
class Support(Drained):
    """A rigid permeable support: the solid anchored, the pore pressure ``pressure``."""

    kind = "support"

    def walls(self):
        return (("solid", "no_slip"),)


@dataclasses.dataclass(frozen=True)
class Plate(Condition):
    """A rigid, frictionless, impermeable plate on a plane face normal to a coordinate axis,
    carrying the total compressive force ``force`` (2D: per unit thickness) times ``course``."""

    force: float = 0.0
    course: Ramp = Ramp()
    kind = "plate"

    def __post_init__(self):
        if not math.isfinite(self.force):
            raise BoundaryError(f"[boundary] {self.marker} = 'plate': force = {self.force!r}: must be a finite number")


# -- helpers on facets and dofs ---------------------------------------------------------------
def facets_by_normal_axis(msh, facets, name: str) -> dict[int, np.ndarray]:
    """The facets grouped by the coordinate axis they are normal to (free slip on axis-aligned walls)."""
    fdim = msh.topology.dim - 1
    dim = msh.geometry.dim
    nodes = cpp.mesh.entities_to_geometry(msh._mesh, fdim, facets, False)  # noqa: SLF001 (Debian 0.5.2 API)
    x = msh.geometry.x[nodes][..., :dim]
    flat = np.ptp(x, axis=1) <= 1e-10 * max(1.0, float(np.abs(msh.geometry.x).max())) if len(facets) else \
        np.zeros((0, dim), dtype=bool)
    bad = int(np.sum(flat.sum(axis=1) != 1))
    if msh.comm.allreduce(bad, op=MPI.SUM):
        raise BoundaryError(f"[boundary] {name}: free_slip is implemented for facets normal to a coordinate axis; "
                            "some of these facets are not")
    axis = np.argmax(flat, axis=1) if len(facets) else np.zeros(0, dtype=int)
    return {a: facets[axis == a] for a in range(dim)}


def dirichlet_dofs(bcs) -> np.ndarray:
    """The local dofs (ghosts included) that the Dirichlet conditions ``bcs`` hold."""
    return np.concatenate([bc.dof_indices()[0] for bc in bcs] + [np.zeros(0, dtype=np.int32)])


# -- the boundary of one mesh -----------------------------------------------------------------
class Boundary:
    """The conditions on the named facet markers of one mesh: Dirichlet conditions, the plate's
    constraint, the boundary terms of the residual and the loads' time courses.

    ``markers``: name -> tag in ``facet_tags``; ``conditions``: :class:`Condition` objects, several
    on one marker where they do not conflict (an open top for the water beside free slip for the
    solid). The stepper calls :meth:`bind` with its configuration (the quadrature degree), then
    :meth:`dirichlet`, :meth:`add_constraints`, :meth:`residual`; :meth:`update` sets the loads at
    the scheme's evaluation time of each step.
    """

    def __init__(self, msh, facet_tags, markers: dict[str, int], conditions):
        self.msh, self.facet_tags = msh, facet_tags
        self.markers = dict(markers)
        self.conditions = tuple(conditions)
        for condition in self.conditions:
            if not isinstance(condition, Condition):
                raise BoundaryError(f"boundary condition {condition!r}: not a porodolfinx.boundary.Condition")
            if condition.marker not in self.markers:
                raise BoundaryError(f"[boundary] marker = {condition.marker!r}: unknown facet marker; "
                                    f"known: {', '.join(sorted(self.markers))}")
        plates = [c.marker for c in self.conditions if isinstance(c, Plate)]
        if len(plates) > 1:
            raise BoundaryError(f"[boundary] {plates[-1]} = 'plate': one plate face at most "
                                f"(given: {', '.join(plates)})")
        self.plate = next((c for c in self.conditions if isinstance(c, Plate)), None)
        self.ds = None
        # one Constant per load: the fraction of its course at the step's evaluation time
        self._fractions = {id(c): fem.Constant(msh, PETSc.ScalarType(c.course.factor(0.0)))
                           for c in self.conditions if hasattr(c, "course")}
        self._pressure_values = {}  # id(condition) -> Function of its pore pressure (shared by W and the MPC space)
        for condition in self.conditions:
            if isinstance(condition, FreeSlip | Plate):  # refuses faces not normal to an axis
                axes = facets_by_normal_axis(msh, self.facets(condition.marker), condition.marker)
                if isinstance(condition, Plate):
                    used = [a for a, f in axes.items() if msh.comm.allreduce(len(f), op=MPI.SUM)]
                    if len(used) != 1:
                        raise BoundaryError(f"[boundary] {condition.marker} = 'plate': the plate must be one plane "
                                            f"face normal to a coordinate axis (its facets are normal to axes {used})")
                    self.plate_axis = used[0]

    # -- set-up by the stepper -----------------------------------------------------------
    def bind(self, cfg) -> None:
        """The boundary measure at the model's quadrature degree; the plate's area."""
        from .forms import measure

        self.ds = measure("ds", self.msh, cfg, self.facet_tags)
        self.plate_area = self.area(self.plate.marker) if self.plate else 0.0

    def facets(self, marker: str) -> np.ndarray:
        return self.facet_tags.find(self.markers[marker])

    def check_axis(self, condition: Axis) -> None:
        """Refuse an :class:`Axis` whose facets are not on r = x[0] = 0 (collective)."""
        facets = self.facets(condition.marker)
        fdim = self.msh.topology.dim - 1
        nodes = cpp.mesh.entities_to_geometry(self.msh._mesh, fdim, facets, False)  # noqa: SLF001 (0.5.2 API)
        # the distance and the scale over every rank, so that all ranks raise or none does
        off = self.msh.comm.allreduce(float(np.abs(self.msh.geometry.x[nodes][..., 0]).max(initial=0.0)), op=MPI.MAX)
        if off > 1e-10 * max(1.0, coordinate_scale(self.msh)):
            raise BoundaryError(f"[boundary] {condition.marker} = 'axis': its facets must lie on the axis r = x[0] = 0 "
                                f"(some are {off:.3g} from it)")

    def tag(self, marker: str) -> int:
        return self.markers[marker]

    @property
    def fixes_multiplier(self) -> bool:
        """Whether a condition prescribes the multiplier somewhere (else the stepper pins it)."""
        return any(isinstance(c, Drained | Open) for c in self.conditions)

    def pressure_conditions(self) -> list[Drained]:
        return [c for c in self.conditions if isinstance(c, Drained)]

    def loaded_markers(self) -> list[str]:
        """The markers carrying a load (a traction or the plate's force)."""
        return [c.marker for c in self.conditions if isinstance(c, Loaded | Plate)]

    def jumps_in(self, t0: float, t1: float) -> bool:
        """Whether a load jumps in the step from ``t0`` to ``t1`` (a sudden load's first step)."""
        return any(c.course.jumps_in(t0, t1) for c in self.conditions if hasattr(c, "course"))

    def update(self, t: float) -> None:
        """The loads at time ``t`` (the scheme's evaluation time of the step)."""
        for condition in self.conditions:
            if hasattr(condition, "course"):
                fraction = condition.course.factor(t)
                self._fractions[id(condition)].value = fraction
                if id(condition) in self._pressure_values:
                    self._pressure_values[id(condition)].x.array[:] = fraction * condition.pressure

    def area(self, marker: str) -> float:
        one = fem.form(fem.Constant(self.msh, PETSc.ScalarType(1.0)) * self.ds(self.tag(marker)))
        return self.msh.comm.allreduce(fem.assemble_scalar(one), op=MPI.SUM)

    # -- Dirichlet conditions and the plate's constraint ---------------------------------
    def dirichlet(self, space, W, doubly: bool) -> list:
        """The conditions' Dirichlet conditions on the mixed space ``space`` (the MPC's space).

        Dofs are located on ``W`` (the mixed space the MPC was built from): collapsing sub-spaces
        of an MPC's space crashes under MPI, and the two spaces share the numbering of every dof
        that ``W`` knows.
        """
        fdim = self.msh.topology.dim - 1
        dim = self.msh.geometry.dim
        bcs = []

        def zero_on(field, component, facets):
            sub_V, sub_W = LAYOUT.sub(space, field, component), LAYOUT.sub(W, field, component)
            collapsed, _ = sub_W.collapse()
            dofs = fem.locate_dofs_topological((sub_W, collapsed), fdim, facets)
            bcs.append(fem.dirichletbc(fem.Function(collapsed), dofs, sub_V))

        for condition in self.conditions:
            facets = self.facets(condition.marker)
            if isinstance(condition, Open):
                if not doubly:
                    raise BoundaryError(f"[boundary] {condition.marker}: kind 'open' needs the doubly incompressible "
                                        "model (it prescribes the multiplier mu)")
                zero_on(LAYOUT.multiplier, None, facets)
                for c in range(dim):
                    zero_on(LABEL_OF_PHASE["fluid"], c, facets)
            if isinstance(condition, Axis):
                self.check_axis(condition)
                zero_on(LABEL_OF_PHASE["fluid"], 0, facets)
            for phase, kind in condition.walls():
                # the solid label moves as the solid does: anchored (X = x) or sliding along the wall
                fields = [VELOCITY_OF_PHASE[phase]] + ([LABEL_OF_PHASE["solid"]] if phase == "solid" else [])
                for field in fields:
                    if kind == "no_slip":
                        for c in range(dim):
                            zero_on(field, c, facets)
                    else:
                        for c, normal_facets in facets_by_normal_axis(self.msh, facets, condition.marker).items():
                            zero_on(field, c, normal_facets)
        lam = LAYOUT.multiplier
        Q, _ = LAYOUT.sub(W, lam).collapse()
        for condition in self.pressure_conditions():
            if id(condition) not in self._pressure_values:  # one Function per condition, for W and the MPC's space
                value = fem.Function(Q)
                value.x.array[:] = condition.course.factor(0.0) * condition.pressure
                self._pressure_values[id(condition)] = value
            dofs = fem.locate_dofs_topological((LAYOUT.sub(W, lam), Q), fdim, self.facets(condition.marker))
            bcs.append(fem.dirichletbc(self._pressure_values[id(condition)], dofs, LAYOUT.sub(space, lam)))
        return bcs

    def add_constraints(self, mpc, W, bcs) -> None:
        """The rigid plate: u_s . n and u_f . n at every plate dof equal one master dof (u_s . n at
        the plate's first point). Dofs with a Dirichlet condition (a corner on a free-slip face
        normal to the same axis) keep it."""
        if self.plate is None:
            return
        comm = self.msh.comm
        fdim = self.msh.topology.dim - 1
        facets = self.facets(self.plate.marker)
        fixed = dirichlet_dofs(bcs)
        bs = W.dofmap.index_map_bs
        owned_size = W.dofmap.index_map.size_local * bs
        candidates = []
        for field in ("u_s", "u_f"):
            sub = LAYOUT.sub(W, field, self.plate_axis)
            collapsed, _ = sub.collapse()
            dofs_W, dofs_space = fem.locate_dofs_topological((sub, collapsed), fdim, facets)
            points = collapsed.tabulate_dof_coordinates()[dofs_space]
            keep = ~np.isin(dofs_W, fixed)
            candidates.append((dofs_W[keep], points[keep]))
        solid_dofs, solid_points = candidates[0]
        owned = solid_dofs < owned_size
        best = None
        if owned.any():
            order = np.lexsort(np.round(solid_points[owned], 12).T[::-1])
            local = solid_dofs[owned][order[0]]
            key = tuple(np.round(solid_points[owned][order[0]], 12))
            glob = int(W.dofmap.index_map.local_to_global(np.array([local // bs], dtype=np.int32))[0]) * bs + local % bs
            best = (key, comm.rank, glob, int(local))
        found = [b for b in comm.allgather(best) if b is not None]
        if not found:
            raise BoundaryError(f"[boundary] {self.plate.marker} = 'plate': no free normal velocity dof on the plate")
        _, owner, master, local_master = min(found)
        slaves = np.concatenate([dofs for dofs, _ in candidates])
        if comm.rank == owner:
            slaves = slaves[slaves != local_master]
        slaves = np.unique(slaves).astype(np.int32)
        n = len(slaves)
        mpc.add_constraint(W, slaves, np.full(n, master, dtype=np.int64), np.ones(n, dtype=PETSc.ScalarType),
                           np.full(n, owner, dtype=np.int32), np.arange(n + 1, dtype=np.int32))

    # -- the weak form's boundary terms --------------------------------------------------
    def residual(self, model, mid, end, lam, tests):
        """The boundary terms of the conditions (see the module docstring); ``mid``/``end`` the
        fields at the scheme's evaluation state and at the step end, ``lam`` the multiplier,
        ``tests`` the test functions (:class:`porodolfinx.forms.Fields`); None if there are none."""
        v_f, v_s, q = tests.u_f, tests.u_s, tests.lam
        n = ufl.FacetNormal(self.msh)
        g = model.porosity(mid)
        rho_s = model.solid_density(mid)
        fluid_out = model.rho_f * g * ufl.dot(mid.u_f, n) * ufl.inner(mid.u_f, v_f)
        solid_out = rho_s * ufl.dot(mid.u_s, n) * ufl.inner(mid.u_s, v_s)
        terms = []
        for condition in self.conditions:
            ds = self.ds(self.tag(condition.marker))
            if isinstance(condition, Open):
                terms.append(fluid_out * ds)
                continue
            fraction = self._fractions.get(id(condition))
            if isinstance(condition, Loaded):
                terms.append(fraction * condition.traction * ufl.dot(n, v_s) * ds)
            if isinstance(condition, Drained):
                terms.append(fluid_out * ds)
                if not model.doubly:  # the total stress sigma_e carries the pore pressure: traction -P n
                    terms.append(fraction * condition.pressure * ufl.dot(n, v_s) * ds)
                if not isinstance(condition, Support):  # the solid crosses a drained face; a support holds it
                    terms.append(solid_out * ds)
            if isinstance(condition, Plate):
                terms.append((fluid_out + solid_out) * ds)
                terms.append(fraction * condition.force / self.plate_area * ufl.dot(n, v_s) * ds)
                if model.doubly:
                    g_end = model.porosity(end)
                    flux = g_end * end.u_f + (1 - g_end) * end.u_s
                    terms.append(-(lam * ufl.dot(g * v_f + (1 - g) * v_s, n) + ufl.dot(flux, n) * q) * ds)
        return sum(terms[1:], terms[0]) if terms else None

    # -- diagnostics -----------------------------------------------------------------
    def settlement_form(self, w, marker: str):
        """Mean inward displacement of the solid on ``marker``: int xi . n ds / area (the solid now
        at the face came from X = x + xi, so its displacement is -xi)."""
        from .forms import Fields

        xi = Fields.of(w).xi
        return ufl.dot(xi, ufl.FacetNormal(self.msh)) / self.area(marker) * self.ds(self.tag(marker))

    def fluid_flux_form(self, model, w, marker: str):
        """Fluid volume leaving through ``marker`` per unit time, int g u_f . n ds."""
        from .forms import Fields

        f = Fields.of(w)
        return model.porosity(f) * ufl.dot(f.u_f, ufl.FacetNormal(self.msh)) * self.ds(self.tag(marker))

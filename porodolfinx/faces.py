"""Loads, drained faces and a rigid plate on the faces of the column ([domain] periodic = false).

The column is [0, L] x [0, width]^(d-1) on a FIXED mesh. Its faces carry the kinds of
``[boundary]`` (:class:`porodolfinx.config.BoundaryConfig`):

- ``fixed``: solid no slip and anchored (u_s = 0, xi = 0), fluid u_f . n = 0;
- ``free_slip``: u_s . n = u_f . n = xi . n = 0, tangential traction free;
- ``support``: solid anchored, pore pressure prescribed (a filter plate);
- ``drained``: pore pressure prescribed, the effective traction free;
- ``loaded``: drained, and the compressive normal traction T on the skeleton;
- ``plate``: rigid, frictionless, impermeable: u_s . n = u_f . n = V(t), one unknown V for the
  whole face (a dolfinx_mpc constraint), carrying the total force F.

How each condition enters the weak form of :mod:`porodolfinx.forms`:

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

Where a phase crosses a face (drained faces, the plate), the momentum it carries out,
``rho (u . n) u . v``, is added (the convective terms are integrated by parts).

A fixed Eulerian face is where the boundary condition holds, although the solid moves across
it: at small strain this is the classical condition at the reference face to first order in
the displacement; at large strain it is the condition on the material that is at the face now
(the solid at a drained face is drawn in from, or pushed out to, beyond the domain).
"""

from __future__ import annotations

import numpy as np
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI
from petsc4py import PETSc

from .boundary import (BoundaryCondition, BoundaryError, BoundarySetup, dirichlet_conditions, dirichlet_dofs,
                       facets_by_normal_axis)
from .config import PRESSURE_FACES, Config
from .forms import Fields, measure
from .layout import LAYOUT

FACE_MARKERS = {"left": 1, "right": 2, "bottom": 3, "top": 4, "back": 5, "front": 6}
FACE_PLANES = {"left": (0, "lower"), "right": (0, "upper"), "bottom": (1, "lower"), "top": (1, "upper"),
               "back": (2, "lower"), "front": (2, "upper")}  # face -> (normal axis, side of the box)
VELOCITY_CONDITIONS = {"fixed": (("solid", "no_slip"), ("fluid", "free_slip")),
                       "free_slip": (("solid", "free_slip"), ("fluid", "free_slip")),
                       "support": (("solid", "no_slip"),)}


def column_extent(cfg: Config) -> np.ndarray:
    """The column's size along each axis: L, then width."""
    d = cfg.domain
    return np.array([d.L] + [d.width] * (d.dim - 1))


def column_mesh(cfg: Config, comm: MPI.Comm):
    """The column [0, L] x [0, width]^(dim-1) (``cells`` along x, ``cross_cells`` across) and its
    face tags (:data:`FACE_MARKERS`)."""
    d = cfg.domain
    upper = column_extent(cfg)
    tensor = d.cell == "tensor"
    if d.dim == 1:
        msh = mesh.create_interval(comm, d.cells, [0.0, d.L])
    elif d.dim == 2:
        kind = mesh.CellType.quadrilateral if tensor else mesh.CellType.triangle
        msh = mesh.create_rectangle(comm, [np.zeros(2), upper], [d.cells, d.cross_cells], kind)
    else:
        kind = mesh.CellType.hexahedron if tensor else mesh.CellType.tetrahedron
        msh = mesh.create_box(comm, [np.zeros(3), upper], [d.cells, d.cross_cells, d.cross_cells], kind)
    fdim = msh.topology.dim - 1
    indices, values = [], []
    for face, marker in FACE_MARKERS.items():
        axis, side = FACE_PLANES[face]
        if axis >= d.dim:
            continue
        at = 0.0 if side == "lower" else upper[axis]
        found = mesh.locate_entities_boundary(msh, fdim, lambda x, a=axis, c=at: np.isclose(x[a], c))
        indices.append(found)
        values.append(np.full(len(found), marker, dtype=np.int32))
    indices = np.concatenate(indices)
    order = np.argsort(indices)
    tags = mesh.meshtags(msh, fdim, indices[order], np.concatenate(values)[order])
    return msh, tags


class ColumnFaces:
    """The face conditions of one column: Dirichlet conditions, the plate constraint, the
    boundary terms of the residual and the load history.

    ``kinds``: face name -> kind; ``markers``: face name -> tag in ``facet_tags``. Loads are
    applied at the scheme's evaluation time (:meth:`update`; the step midpoint, or BDF2's t^{n+1}),
    as every other term of the step.
    """

    def __init__(self, cfg: Config, msh, facet_tags, kinds: dict[str, str], markers: dict[str, int] = FACE_MARKERS):
        self.cfg, self.msh, self.facet_tags = cfg, msh, facet_tags
        self.kinds = dict(kinds)
        self.markers = {face: markers[face] for face in self.kinds}
        self.doubly = cfg.model.kind == "doubly_incompressible"
        self.load = cfg.load
        self.ds = measure("ds", msh, cfg, facet_tags)
        self.fraction = fem.Constant(msh, PETSc.ScalarType(self.load.factor(0.0)))
        self.plate = next((face for face, kind in self.kinds.items() if kind == "plate"), None)
        for face, kind in self.kinds.items():
            if kind in ("plate", "free_slip"):
                facets = facet_tags.find(self.markers[face])
                axes = facets_by_normal_axis(msh, facets, face)  # refuses faces not normal to an axis
                if kind == "plate":
                    used = [a for a, f in axes.items() if msh.comm.allreduce(len(f), op=MPI.SUM)]
                    if len(used) != 1:
                        raise BoundaryError(f"[boundary] {face} = 'plate': the plate must be one plane face "
                                            f"normal to a coordinate axis (its facets are normal to axes {used})")
                    self.plate_axis = used[0]
        self.plate_area = self._area(self.plate) if self.plate else 0.0
        self._pressure_values = {}  # face -> (Function, full value) of its pore pressure condition

    # -- what the faces prescribe --------------------------------------------------------
    def pressure(self, face: str) -> float:
        """The full (unramped) pore pressure on a pressure face."""
        return self.load.pressure_drop if face == "left" else 0.0

    def pressure_faces(self) -> list[str]:
        return [face for face, kind in self.kinds.items() if kind in PRESSURE_FACES]

    @property
    def prescribes_pressure(self) -> bool:
        return bool(self.pressure_faces())

    def update(self, t: float) -> None:
        """The loads at time ``t`` (the scheme's evaluation time of the step)."""
        fraction = self.load.factor(t)
        self.fraction.value = fraction
        for function, value in self._pressure_values.values():
            function.x.array[:] = fraction * value

    def _area(self, face: str) -> float:
        one = fem.form(fem.Constant(self.msh, PETSc.ScalarType(1.0)) * self.ds(self.markers[face]))
        return self.msh.comm.allreduce(fem.assemble_scalar(one), op=MPI.SUM)

    def dirichlet(self, space, W) -> list:
        """Velocity and label conditions, and the pore pressure P on the pressure faces (the multiplier
        mu, or the compressible matrix's projected p)."""
        conditions = tuple(BoundaryCondition(face, phase, kind) for face, face_kind in self.kinds.items()
                           for phase, kind in VELOCITY_CONDITIONS.get(face_kind, ()))
        setup = BoundarySetup(self.facet_tags, self.markers, conditions)
        bcs = dirichlet_conditions(space, self.msh, setup, self.doubly, W=W)
        fdim = self.msh.topology.dim - 1
        lam = LAYOUT.multiplier
        Q, _ = LAYOUT.sub(W, lam).collapse()
        for face in self.pressure_faces():
            if face not in self._pressure_values:  # one Function per face, for W and the MPC's space alike
                value = fem.Function(Q)
                value.x.array[:] = self.load.factor(0.0) * self.pressure(face)
                self._pressure_values[face] = (value, self.pressure(face))
            value = self._pressure_values[face][0]
            dofs = fem.locate_dofs_topological((LAYOUT.sub(W, lam), Q), fdim,
                                               self.facet_tags.find(self.markers[face]))
            bcs.append(fem.dirichletbc(value, dofs, LAYOUT.sub(space, lam)))
        return bcs

    def add_constraints(self, mpc, W, bcs) -> None:
        """The rigid plate: u_s . n and u_f . n at every plate dof equal one master dof (u_s . n at
        the plate's first point). Dofs with a Dirichlet condition (a corner on a free-slip face
        normal to the same axis) keep it."""
        if self.plate is None:
            return
        comm = self.msh.comm
        fdim = self.msh.topology.dim - 1
        facets = self.facet_tags.find(self.markers[self.plate])
        fixed = dirichlet_dofs(bcs)
        bs = W.dofmap.index_map_bs
        owned_size = W.dofmap.index_map.size_local * bs
        candidates = []
        for field in ("u_s", "u_f"):
            sub = LAYOUT.sub(W, field, self.plate_axis)
            space, _ = sub.collapse()
            dofs_W, dofs_space = fem.locate_dofs_topological((sub, space), fdim, facets)
            points = space.tabulate_dof_coordinates()[dofs_space]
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
            raise BoundaryError(f"[boundary] {self.plate} = 'plate': no free normal velocity dof on the plate")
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
        """The boundary terms of the faces (see the module docstring); ``mid``/``end`` the fields at
        the scheme's evaluation state and at the step end, ``lam`` the multiplier, ``tests`` the test functions (:class:`porodolfinx.forms.Fields`)."""
        v_f, v_s, q = tests.u_f, tests.u_s, tests.lam
        n = ufl.FacetNormal(self.msh)
        g = model.porosity(mid)
        rho_s = model.solid_density(mid)
        terms = []
        for face, kind in self.kinds.items():
            ds = self.ds(self.markers[face])
            fluid_out = model.rho_f * g * ufl.dot(mid.u_f, n) * ufl.inner(mid.u_f, v_f)
            solid_out = rho_s * ufl.dot(mid.u_s, n) * ufl.inner(mid.u_s, v_s)
            if kind == "loaded":
                terms.append(self.fraction * self.load.traction * ufl.dot(n, v_s) * ds)
            if kind in PRESSURE_FACES:
                terms.append(fluid_out * ds)
                if not self.doubly:  # the total stress sigma_e carries the pore pressure: traction -P n
                    terms.append(self.fraction * self.pressure(face) * ufl.dot(n, v_s) * ds)
            if kind in ("loaded", "drained"):
                terms.append(solid_out * ds)
            if kind == "plate":
                terms.append((fluid_out + solid_out) * ds)
                terms.append(self.fraction * self.load.force / self.plate_area * ufl.dot(n, v_s) * ds)
                if self.doubly:
                    g_end = model.porosity(end)
                    flux = g_end * end.u_f + (1 - g_end) * end.u_s
                    terms.append(-(lam * ufl.dot(g * v_f + (1 - g) * v_s, n) + ufl.dot(flux, n) * q) * ds)
        return sum(terms[1:], terms[0]) if terms else None

    # -- diagnostics -----------------------------------------------------------------
    def loaded_faces(self) -> list[str]:
        return [face for face, kind in self.kinds.items() if kind in ("loaded", "plate")]

    def settlement_form(self, w, face: str):
        """Mean inward displacement of the solid on ``face``: int xi . n ds / area (the solid now
        at the face came from X = x + xi, so its displacement is -xi)."""
        xi = Fields.of(w).xi
        return ufl.dot(xi, ufl.FacetNormal(self.msh)) / self._area(face) * self.ds(self.markers[face])

    def fluid_flux_form(self, model, w, face: str):
        """Fluid volume leaving through ``face`` per unit time, int g u_f . n ds."""
        f = Fields.of(w)
        return model.porosity(f) * ufl.dot(f.u_f, ufl.FacetNormal(self.msh)) * self.ds(self.markers[face])

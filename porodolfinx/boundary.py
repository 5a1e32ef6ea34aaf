"""Boundary conditions on tagged facets (paper `no_slip`, `free_slip`; DESIGN.md section 5).

Each condition names a facet group (by its marker name, never a bare integer), a phase
and a kind:

- ``no_slip``: the phase's velocity vanishes, u = 0 (for the solid also xi = 0: anchored);
- ``free_slip``: its normal velocity vanishes, u . n = 0 (for the solid also xi . n = 0), and
  the tangential traction is free (natural in the weak form; the muscle stress enters that
  traction, `BC_general_2`);
- ``open`` (fluid only, doubly incompressible model): the multiplier is prescribed,
  mu = 0, so the mixture may cross; the fluid label of inflowing water is its position
  (phi = 0) and the outgoing momentum flux is part of the weak form.

Where a phase has no condition on a facet its normal velocity is left free, so the
constraint's natural condition (g u_f + (1-g) u_s) . n = 0 closes it.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from dolfinx import cpp, fem
from mpi4py import MPI

from .config import ConfigError
from .layout import LABEL_OF_PHASE, LAYOUT, VELOCITY_OF_PHASE

PHASES = ("fluid", "solid")
KINDS = ("no_slip", "free_slip", "open")


class BoundaryError(ConfigError):
    """A boundary condition refers to an unknown marker or cannot be imposed."""


@dataclasses.dataclass(frozen=True)
class BoundaryCondition:
    marker: str
    phase: str
    kind: str

    def __post_init__(self):
        if self.phase not in PHASES:
            raise BoundaryError(f"[boundary] phase = {self.phase!r}: must be one of {', '.join(map(repr, PHASES))}")
        if self.kind not in KINDS:
            raise BoundaryError(f"[boundary] kind = {self.kind!r}: must be one of {', '.join(map(repr, KINDS))}")
        if self.kind == "open" and self.phase != "fluid":
            raise BoundaryError(f"[boundary] {self.marker}: kind 'open' is for the fluid phase only")


@dataclasses.dataclass(frozen=True)
class BoundarySetup:
    """Facet tags, their names (``{"bath_top": 3, ...}``) and the conditions on them."""

    facet_tags: object
    markers: dict
    conditions: tuple

    def __post_init__(self):
        for condition in self.conditions:
            if condition.marker not in self.markers:
                raise BoundaryError(f"[boundary] marker = {condition.marker!r}: unknown facet marker; "
                                    f"known: {', '.join(sorted(self.markers))}")

    def tag(self, marker: str) -> int:
        return self.markers[marker]

    @property
    def open_tags(self) -> tuple[int, ...]:
        return tuple(self.tag(c.marker) for c in self.conditions if c.kind == "open")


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


def dirichlet_conditions(V, msh, setup: BoundarySetup, doubly: bool, W=None) -> list:
    """The Dirichlet conditions of ``setup`` on the mixed space ``V`` (the MPC's space).

    Dofs are located on ``W`` (the mixed space the MPC was built from; default ``V``):
    collapsing sub-spaces of an MPC's space crashes under MPI, and the two spaces share the
    numbering of every dof that ``W`` knows.
    """
    fdim = msh.topology.dim - 1
    dim = msh.geometry.dim
    W = V if W is None else W
    bcs = []

    def zero_on(field, component, facets):
        sub_V, sub_W = LAYOUT.sub(V, field, component), LAYOUT.sub(W, field, component)
        space, _ = sub_W.collapse()
        dofs = fem.locate_dofs_topological((sub_W, space), fdim, facets)
        bcs.append(fem.dirichletbc(fem.Function(space), dofs, sub_V))

    for condition in setup.conditions:
        tag = setup.tag(condition.marker)
        facets = setup.facet_tags.find(tag)
        if condition.kind == "open":
            if not doubly:
                raise BoundaryError(f"[boundary] {condition.marker}: kind 'open' needs the doubly incompressible "
                                    "model (it prescribes the multiplier mu)")
            zero_on(LAYOUT.multiplier, None, facets)
            for c in range(dim):
                zero_on(LABEL_OF_PHASE["fluid"], c, facets)
            continue
        # the solid label moves as the solid does: anchored (X = x) or sliding along the wall (X . n = x . n)
        fields = [VELOCITY_OF_PHASE[condition.phase]] + ([LABEL_OF_PHASE["solid"]] if condition.phase == "solid" else [])
        for field in fields:
            if condition.kind == "no_slip":
                for c in range(dim):
                    zero_on(field, c, facets)
            else:
                for c, normal_facets in facets_by_normal_axis(msh, facets, condition.marker).items():
                    zero_on(field, c, normal_facets)
    return bcs

"""The one declaration of the mixed space: its fields, their elements and their order.

Every module that needs a field of the state (the forms, the time stepper, the boundary
conditions, the preconditioner's splits, checkpoints, exports, diagnostics) asks
:data:`LAYOUT` for it by name. Adding a field (a temperature, a second fluid) is one
:class:`FieldSpec` in :data:`FIELDS` plus the physics that uses it.

The unknowns (docs/formulation.md, section 1):

- ``xi``: the solid label displacement, X = x + xi (X the back-to-labels map);
- ``phi``: the fluid label displacement, Y = x + phi;
- ``u_f``, ``u_s``: the fluid and solid velocities;
- ``lam``: the multiplier, mu of div(g u_f + (1-g) u_s) = 0 (doubly incompressible model), or
  the pressure p = dV/dg projected onto continuous functions (compressible matrix).
"""

from __future__ import annotations

import dataclasses

import ufl


@dataclasses.dataclass(frozen=True)
class FieldSpec:
    """One field of the mixed space.

    ``vector``: a vector of the mesh's dimension (else a scalar); ``multiplier``: the
    constraint's multiplier, one degree below the velocities where the model has the
    incompressibility constraint (a Taylor-Hood pair, inf-sup stable), else of their degree
    (the compressible matrix's projected pressure has no inf-sup condition); ``differential``:
    the field has a time derivative in the equations (the multiplier is algebraic, and is left
    out of step-size error norms); ``meaning``: what it is, for messages and docs.
    """

    name: str
    vector: bool
    meaning: str
    multiplier: bool = False
    differential: bool = True

    def degree(self, k: int, constrained: bool) -> int:
        """The Lagrange degree of this field when the labels and velocities are P_k."""
        return k - 1 if self.multiplier and constrained else k


FIELDS = (
    FieldSpec("xi", True, "solid label displacement X - x"),
    FieldSpec("phi", True, "fluid label displacement Y - x"),
    FieldSpec("u_f", True, "fluid velocity"),
    FieldSpec("u_s", True, "solid velocity"),
    FieldSpec("lam", False, "multiplier mu (doubly incompressible) or projected pressure p", multiplier=True,
              differential=False),
)

VELOCITY_OF_PHASE = {"fluid": "u_f", "solid": "u_s"}
LABEL_OF_PHASE = {"fluid": "phi", "solid": "xi"}


class MixedLayout:
    """The fields of the mixed space in their order (:data:`FIELDS`), looked up by name."""

    def __init__(self, fields: tuple[FieldSpec, ...]):
        self.fields = tuple(fields)
        self.names = tuple(field.name for field in self.fields)
        self._index = {name: i for i, name in enumerate(self.names)}
        if len(self._index) != len(self.names):
            raise ValueError(f"field names must be unique: {self.names}")

    def __iter__(self):
        return iter(self.fields)

    def __len__(self) -> int:
        return len(self.fields)

    def index(self, name: str) -> int:
        """The position of field ``name`` in the mixed space."""
        try:
            return self._index[name]
        except KeyError:
            raise KeyError(f"no field {name!r} in the mixed space; fields: {', '.join(self.names)}") from None

    def spec(self, name: str) -> FieldSpec:
        return self.fields[self.index(name)]

    @property
    def differential(self) -> tuple[str, ...]:
        """The fields with a time derivative (labels and velocities)."""
        return tuple(field.name for field in self.fields if field.differential)

    @property
    def multiplier(self) -> str:
        return next(field.name for field in self.fields if field.multiplier)

    def element(self, cell, k: int, constrained: bool) -> ufl.MixedElement:
        """The mixed element: labels and velocities P_k, the multiplier P_(k-1) if ``constrained``."""
        parts = []
        for field in self.fields:
            degree = field.degree(k, constrained)
            parts.append(ufl.VectorElement("Lagrange", cell, degree) if field.vector
                         else ufl.FiniteElement("Lagrange", cell, degree))
        return ufl.MixedElement(parts)

    def sub(self, space, name: str, component: int | None = None):
        """The sub-space of field ``name`` (one of its components if ``component`` is given; a
        field without sub-spaces is its own component 0)."""
        sub = space.sub(self.index(name))
        if component is None or (component == 0 and not sub.num_sub_spaces):
            return sub
        return sub.sub(component)

    def scalar_subspaces(self, space):
        """(name, component or None, sub-space) of every scalar component of every field."""
        for name in self.names:
            sub = self.sub(space, name)
            n = sub.num_sub_spaces
            if n:
                yield from ((name, c, sub.sub(c)) for c in range(n))
            else:
                yield name, None, sub

    def split(self, function) -> dict:
        """Field name -> UFL part of a mixed function, test or trial function."""
        return dict(zip(self.names, ufl.split(function)))

    def vector(self, dim: int, parts: dict) -> ufl.core.expr.Expr:
        """A mixed-space vector from some of its parts (name -> UFL; the others zero)."""
        unknown = set(parts) - set(self.names)
        if unknown:
            raise KeyError(f"no field {sorted(unknown)} in the mixed space; fields: {', '.join(self.names)}")
        values = []
        for field in self.fields:
            part = parts.get(field.name)
            size = dim if field.vector else 1
            if part is None:
                values += [0] * size
            else:
                values += [part[i] for i in range(dim)] if field.vector else [part]
        return ufl.as_vector(values)


LAYOUT = MixedLayout(FIELDS)

"""The column scenario: ``porodolfinx run`` with ``[domain] periodic = false``.

The interval [0, L] (2D/3D: the box [0, L] x [0, width]^(d-1)) with the face conditions of
``[boundary]`` and the loads of ``[load]``: a sample to load, drain and squeeze, as in the
classical poroelastic benchmarks (Terzaghi's consolidation, Mandel's problem, flow through a
layer; demos/). The column owns its mesh, the names of its faces (:data:`FACE_MARKERS`) and the
translation of ``[boundary]``/``[load]`` into the condition objects of
:mod:`porodolfinx.boundary` (:func:`column_boundary`); nothing below it knows about faces named
"left" or "top". Besides the periodic box's columns the time series holds ``settlement`` (the
mean inward displacement of the solid on the loaded face or the plate; with several such faces
``settlement_<face>``), and for every drained face the fluid flux leaving through it,
``flux_<face>`` (volume per unit time: per unit thickness in 2D), and its time integral
``drained_<face>``. ``profiles.npz`` holds the fields along the x axis (y = z = 0), the pore
pressure among them.
"""

from __future__ import annotations

import numpy as np
from dolfinx import fem, mesh
from mpi4py import MPI

from .boundary import Boundary, Drained, Fixed, FreeSlip, Loaded, Plate, Ramp, Support
from .config import Config
from .diagnostics import StateValue, StepIntegral, integral
from .exports import AxisProfiles
from .interval import PROFILE_FIELDS, PeriodicBox, set_initial_labels
from .muscle import LabelMuscle
from .timestepping import TimeStepper

FACE_MARKERS = {"left": 1, "right": 2, "bottom": 3, "top": 4, "back": 5, "front": 6}
FACE_PLANES = {"left": (0, "lower"), "right": (0, "upper"), "bottom": (1, "lower"), "top": (1, "upper"),
               "back": (2, "lower"), "front": (2, "upper")}  # face -> (normal axis, side of the box)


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


def column_conditions(cfg: Config) -> list:
    """The ``[boundary]`` kinds of the column's faces as condition objects, with the ``[load]``
    they carry: the traction on "loaded" faces, the force on the plate, ``pressure_drop`` as the
    pore pressure of the left face (the others at 0), all on the ramp ``[load] ramp``."""
    load = cfg.load
    course = Ramp(load.ramp)
    conditions = []
    for face, kind in cfg.boundary.kinds(cfg.domain.dim).items():
        pressure = load.pressure_drop if face == "left" else 0.0
        if kind == "fixed":
            conditions.append(Fixed(face))
        elif kind == "free_slip":
            conditions.append(FreeSlip(face))
        elif kind == "support":
            conditions.append(Support(face, pressure=pressure, course=course))
        elif kind == "drained":
            conditions.append(Drained(face, pressure=pressure, course=course))
        elif kind == "loaded":
            conditions.append(Loaded(face, pressure=pressure, traction=load.traction, course=course))
        elif kind == "plate":
            conditions.append(Plate(face, force=load.force, course=course))
        else:  # the configuration refuses other kinds
            raise AssertionError(f"unknown face kind {kind!r}")
    return conditions


def column_boundary(cfg: Config, msh, facet_tags) -> Boundary:
    """The column's :class:`porodolfinx.boundary.Boundary` from ``[boundary]`` and ``[load]``."""
    return Boundary(msh, facet_tags, FACE_MARKERS, column_conditions(cfg))


def column_pin_point(cfg: Config) -> list[float]:
    """A vertex inside the column where mu is pinned when no face prescribes the pore pressure."""
    d = cfg.domain
    return [d.L * (d.cells // 2) / d.cells] + [d.width * (d.cross_cells // 2) / d.cross_cells] * (d.dim - 1)


class ColumnBox(PeriodicBox):
    """The configured model in the column, with its faces' loads and drainage."""

    def __init__(self, cfg: Config, material=None):
        super().__init__(cfg, material)
        self.label = f"column {cfg.model.kind}"
        self.kinds = cfg.boundary.kinds(cfg.domain.dim)

    def build(self, comm):
        cfg = self.cfg
        msh, facet_tags = column_mesh(cfg, comm)
        self.boundary = column_boundary(cfg, msh, facet_tags)
        pin = None if self.boundary.fixes_multiplier else column_pin_point(cfg)
        self.stepper = TimeStepper(cfg, msh, pin_point=pin, boundary=self.boundary,
                                   muscle=LabelMuscle(cfg.muscle, cfg.domain, msh), material=self.material)
        set_initial_labels(self.stepper, cfg)
        w = self.stepper.w
        loaded = self.boundary.loaded_markers()
        self._settlements = {("settlement" if len(loaded) == 1 else f"settlement_{face}"):
                             fem.form(self.boundary.settlement_form(w, face)) for face in loaded}
        self._fluxes = {c.marker: fem.form(self.boundary.fluid_flux_form(self.stepper.model, w, c.marker))
                        for c in self.boundary.pressure_conditions()}
        return self.stepper

    def state_values(self):
        values = [StateValue(name, integral(form)) for name, form in self._settlements.items()]
        return values + [StateValue(f"flux_{face}", integral(form)) for face, form in self._fluxes.items()]

    def step_integrals(self):
        # the fluxes are end-state rates: the trapezoid rule (BDF2: its own) integrates them consistently
        rule = self.stepper.scheme.end_rate_rule
        return super().step_integrals() + [StepIntegral(f"drained_{face}", integral(form), rule=rule)
                                           for face, form in self._fluxes.items()]

    def exports(self, outdir):
        d = self.cfg.domain
        self.profiles = AxisProfiles(self.stepper, PROFILE_FIELDS, 0.0, d.L, d.L / d.cells, periodic=False)
        return [self.profiles]

    def describe(self) -> str:
        faces = ", ".join(f"{face} {kind}" for face, kind in self.kinds.items())
        return f"{self.cfg.domain.dim}D column [0, {self.cfg.domain.L:g}]: {faces}"

    def series(self, rows: list[dict]) -> dict[str, np.ndarray]:
        """The recorded rows as arrays (loads do work, so no energy residual is formed)."""
        series = {key: np.array([r[key] for r in rows]) for key in rows[0]}
        course = Ramp(self.cfg.load.ramp)  # the loads' time course (column_conditions)
        series["load_fraction"] = np.array([course.factor(t) for t in series["t"]])
        return series

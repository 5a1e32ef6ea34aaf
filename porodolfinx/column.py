"""The column scenario: ``porodolfinx run`` with ``[domain] periodic = false``.

The interval [0, L] (2D/3D: the box [0, L] x [0, width]^(d-1)) with the face conditions of
``[boundary]`` and the loads of ``[load]`` (:mod:`porodolfinx.faces`): a sample to load, drain
and squeeze, as in the classical poroelastic benchmarks (Terzaghi's consolidation, Mandel's
problem, flow through a layer; demos/). Besides the periodic box's columns the time series
holds ``settlement`` (the mean inward displacement of the solid on the loaded face or the
plate; with several such faces ``settlement_<face>``), and for every drained face the fluid
flux leaving through it, ``flux_<face>`` (volume per unit time: per unit thickness in 2D), and
its time integral ``drained_<face>``. ``profiles.npz`` holds the fields along the x axis
(y = z = 0), the pore pressure among them.
"""

from __future__ import annotations

import numpy as np
from dolfinx import fem

from .config import PRESSURE_FACES, Config
from .diagnostics import StateValue, StepIntegral, integral
from .exports import AxisProfiles
from .faces import ColumnFaces, column_mesh
from .interval import PROFILE_FIELDS, PeriodicBox, set_initial_labels
from .timestepping import TimeStepper


def column_pin_point(cfg: Config) -> list[float]:
    """A vertex inside the column where mu is pinned when no face prescribes the pore pressure."""
    d = cfg.domain
    return [d.L * (d.cells // 2) / d.cells] + [d.width * (d.cross_cells // 2) / d.cross_cells] * (d.dim - 1)


class ColumnBox(PeriodicBox):
    """The configured model in the column, with its faces' loads and drainage."""

    def __init__(self, cfg: Config):
        super().__init__(cfg)
        self.label = f"column {cfg.model.kind}"
        self.kinds = cfg.boundary.kinds(cfg.domain.dim)

    def build(self, comm):
        cfg = self.cfg
        msh, facet_tags = column_mesh(cfg, comm)
        self.faces = ColumnFaces(cfg, msh, facet_tags, self.kinds)
        pin = None if self.faces.prescribes_pressure else column_pin_point(cfg)
        self.stepper = TimeStepper(cfg, msh, pin_point=pin, faces=self.faces)
        set_initial_labels(self.stepper, cfg)
        w = self.stepper.w
        loaded = self.faces.loaded_faces()
        self._settlements = {("settlement" if len(loaded) == 1 else f"settlement_{face}"):
                             fem.form(self.faces.settlement_form(w, face)) for face in loaded}
        self._fluxes = {face: fem.form(self.faces.fluid_flux_form(self.stepper.model, w, face))
                        for face, kind in self.kinds.items() if kind in PRESSURE_FACES}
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
        series["load_fraction"] = np.array([self.cfg.load.factor(t) for t in series["t"]])
        return series

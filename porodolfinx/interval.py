"""The periodic box scenario: the paper's 1D setting, on the interval [-L, L) and beyond.

Reads the same configuration as the reduced solver and returns the same outputs
(profiles at the mesh vertices, which are the reduced solver's grid points, and the
shared time series), so the two can be compared directly. The same scenario runs a
periodic strip (2D) or slab (3D) with data independent of the transverse coordinates,
the dimension check of the one code path: its profiles are taken along the x axis and
its integrals are per unit transverse area. The driver (:mod:`porodolfinx.driver`) runs it.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from dolfinx import mesh
from mpi4py import MPI

from .config import Config
from .diagnostics import StepIntegral, integral
from .exports import AxisProfiles
from .initial import initial_labels
from .muscle import LabelMuscle
from .output1d import Solution1D
from .scenario import Scenario, Schedule
from .timestepping import TimeStepper, step_counts


@dataclasses.dataclass
class FemSolution1D(Solution1D):
    """Outputs of a 1D FEniCSx run, with the velocities (complete on rank 0)."""

    u_s: np.ndarray = None
    u_f: np.ndarray = None
    pressure: np.ndarray = None  # the pore pressure: mu (doubly incompressible) or p = dV/dg

    @property
    def extra_profiles(self) -> dict[str, np.ndarray]:
        return dict(u_s=self.u_s, u_f=self.u_f, pressure=self.pressure)


def periodic_box_mesh(cfg: Config, comm: MPI.Comm):
    """[-L, L] x [0, width]^(dim-1), ``cells`` along x and ``cross_cells`` across."""
    d = cfg.domain
    if d.dim == 1:
        return mesh.create_interval(comm, d.cells, [-d.L, d.L])
    tensor = d.cell == "tensor"
    if d.dim == 2:
        kind = mesh.CellType.quadrilateral if tensor else mesh.CellType.triangle
        return mesh.create_rectangle(comm, [np.array([-d.L, 0.0]), np.array([d.L, d.width])],
                                     [d.cells, d.cross_cells], kind)
    kind = mesh.CellType.hexahedron if tensor else mesh.CellType.tetrahedron
    return mesh.create_box(comm, [np.array([-d.L, 0.0, 0.0]), np.array([d.L, d.width, d.width])],
                           [d.cells, d.cross_cells, d.cross_cells], kind)


def periodic_box_map(cfg: Config):
    """(slave indicator, master relation) of the box periodic in every direction.

    One map for all directions, so a corner maps straight to the master corner, which
    is no slave itself (dolfinx_mpc does not chain constraints)."""
    d = cfg.domain
    upper = np.array([d.L] + [d.width] * (d.dim - 1))
    length = np.array([2 * d.L] + [d.width] * (d.dim - 1))

    def slave(x):
        return np.any([np.isclose(x[i], upper[i]) for i in range(d.dim)], axis=0)

    def master(x):
        out = x.copy()
        for i in range(d.dim):
            out[i] = np.where(np.isclose(x[i], upper[i]), x[i] - length[i], x[i])
        return out

    return slave, master


def interior_pin_point(cfg: Config) -> list[float]:
    """A mesh vertex off every periodic boundary, where mu is pinned. (On a boundary the pin
    would be a master of a periodic slave, whose row dolfinx_mpc folds into the pinned row
    after the condition is applied: Newton then converges only linearly.)"""
    d = cfg.domain
    along = -d.L + 2 * d.L * (d.cells // 2) / d.cells
    across = d.width * (d.cross_cells // 2) / d.cross_cells
    return [along] + [across] * (d.dim - 1)


def interval_stepper(cfg: Config, comm: MPI.Comm = MPI.COMM_WORLD, material=None) -> TimeStepper:
    """A :class:`TimeStepper` on the periodic box (an interval in 1D), with the configured initial
    state and ``material`` (:mod:`porodolfinx.materials`; None: uniform, from ``[model]``).

    The initial label displacement depends on x only: xi = (xi_1(x), 0, ...).
    """
    msh = periodic_box_mesh(cfg, comm)
    stepper = TimeStepper(cfg, msh, [periodic_box_map(cfg)], pin_point=interior_pin_point(cfg),
                          muscle=LabelMuscle(cfg.muscle, cfg.domain, msh), material=material)
    set_initial_labels(stepper, cfg)
    return stepper


def set_initial_labels(stepper: TimeStepper, cfg: Config) -> None:
    """The configured initial label displacements, functions of x only: xi = (xi_1(x), 0, ...)."""
    if cfg.initial.kind == "rest":
        return
    dim = cfg.domain.dim

    def vector(values):
        return np.vstack([values] + [np.zeros_like(values)] * (dim - 1))

    stepper.set_initial("xi", lambda x: vector(initial_labels(cfg, x[0])[0]))
    stepper.set_initial("phi", lambda x: vector(initial_labels(cfg, x[0])[1]))


# profile name -> field of the mixed space; pressure: mu, or p = dV/dg
PROFILE_FIELDS = {"xi": "xi", "phi": "phi", "u_s": "u_s", "u_f": "u_f", "pressure": "lam"}


class PeriodicBox(Scenario):
    """``porodolfinx run``: the configured model on the periodic box, with the energy balance's
    work integrals and the profiles along the x axis; ``material`` (:mod:`porodolfinx.materials`;
    None: uniform, from ``[model]``) for a study that gives the box material fields."""

    command = "run"
    restart_may_differ = (("time", "t_end"),)

    def __init__(self, cfg: Config, material=None):
        super().__init__(cfg)
        self.label = f"run {cfg.model.kind}"
        self.material = material

    def schedule(self) -> Schedule:
        steps, every = step_counts(self.cfg)
        t, out = self.cfg.time, self.cfg.output
        return Schedule(dt=t.dt, t_end=t.t_end, steps=steps, output_every=every, adaptive=t.adaptive,
                        output_interval=out.interval, checkpoint_every=out.checkpoint_every,
                        checkpoint_seconds=60.0 * out.checkpoint_minutes)

    def build(self, comm):
        self.stepper = interval_stepper(self.cfg, comm, self.material)
        return self.stepper

    def step_integrals(self):
        dissipation, power = self.stepper.step_rate_forms
        rule = self.stepper.scheme.rate_rule
        return [StepIntegral("work_dissipated", integral(dissipation), rule=rule),
                StepIntegral("work_muscle", integral(power), rule=rule)]

    def exports(self, outdir):
        d = self.cfg.domain
        self.profiles = AxisProfiles(self.stepper, PROFILE_FIELDS, -d.L, d.L, 2 * d.L / d.cells)
        return [self.profiles]

    def describe(self) -> str:
        return f"{self.cfg.domain.dim}D periodic box, muscle {self.cfg.muscle.kind}"

    def series(self, rows: list[dict]) -> dict[str, np.ndarray]:
        """The recorded rows as arrays; integrals per unit transverse area; derived columns."""
        series = super().series(rows)
        area = self.cfg.domain.width ** (self.cfg.domain.dim - 1)
        for key in series:
            if key.startswith(("M", "E", "dissipation", "muscle_power", "work_")):
                series[key] = series[key] / area
        series["energy_residual"] = series["E"] - series["E"][0] + series["work_dissipated"] - series["work_muscle"]
        if "D_min" in series:
            series["D_mean"] = 0.5 * (series["D_min"] + series["D_max"])
        return series

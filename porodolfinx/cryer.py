"""Cryer's sphere: ``porodolfinx cryer CONFIG --output DIR``.

A poroelastic sphere of radius a, drained at its surface, is loaded suddenly at t = 0+ by a
uniform compressive surface traction S0. Undrained at first, its pore pressure is p0 = B S0
throughout; the surface drains, the outer shell consolidates and squeezes the core, so the
centre pressure first RISES above p0 (the Mandel-Cryer effect) before it decays. The reference
is Cryer's series (:class:`porodolfinx.analytical.Cryer`).

The model runs on the octant x, y, z >= 0 (geometry/sphere.py; ``[sphere] coordinates =
"cartesian"``): the three cut planes are mirror planes (:class:`porodolfinx.boundary.Symmetry`);
or, with ``coordinates = "axisymmetric"``, on the quarter disc r, z >= 0 of the meridian
half-plane (:mod:`porodolfinx.coordinates`), the axis r = 0 an :class:`porodolfinx.boundary.Axis`
and the equator z = 0 a mirror line. The surface is drained and loaded
(:class:`porodolfinx.boundary.Loaded`, a sudden :class:`porodolfinx.boundary.Ramp`). Both models:
the pore pressure is the multiplier mu (doubly incompressible) or the projected p = dV/dg
(compressible matrix). The model has inertia; the default densities (1e-3) make its elastic
waves about 1000 times faster than the consolidation, and BDF2 (the default scheme, L-stable)
damps the waves the sudden load excites within the first steps.

Its configuration (:class:`CryerConfig`) is the scenario's own root, passed to the time stepper
as it is: ``[model]`` (as for ``run``, with quasi-static defaults), ``[sphere]`` (``radius``,
``coordinates``), ``[load]`` (``traction``), ``[mesh]`` (``cells_per_radius``), ``[time]``
(``dt``, ``t_end``, ``scheme``), ``[output]`` (``every``: steps between output rows, 1 by
default), ``[fem]`` and ``[solver]``. ``timeseries.csv`` holds ``t``, ``centre_pressure`` (at the
scheme's multiplier time: the step end with BDF2) and ``surface_displacement`` (radial, outward
positive), besides the stepper's diagnostics.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
from dolfinx import fem
from mpi4py import MPI

from .boundary import Axis, Boundary, Loaded, Ramp, Symmetry
from .config import (FemConfig, ModelConfig, SectionedConfig, SolverConfig, TIME_SCHEMES, _require, _require_choice,
                     _require_finite, require_multiple_of_dt)
from .diagnostics import StateValue, integral
from .driver import Driver
from .exports import VertexFields
from .forms import Fields
from .layout import LAYOUT
from .scenario import Scenario, Schedule
from .schemes import multiplier_times
from .timestepping import TimeStepper

COORDINATES = ("cartesian", "axisymmetric")  # [sphere] coordinates: the 3D octant, the (r, z) quarter disc


# -- configuration -------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class CryerModelSection(ModelConfig):
    """``[model]`` as for ``run`` (:class:`porodolfinx.config.ModelConfig`), with quasi-static
    defaults: friction K = 10 and densities 1e-3, so that the elastic wave time a sqrt(rho / M_oed)
    is about 1e-3 of the consolidation time a^2 / c; the doubly incompressible model."""

    kind: str = "doubly_incompressible"
    K: float = 10.0
    rho_f: float = 1e-3
    rho_s0: float = 1e-3


@dataclasses.dataclass(frozen=True)
class SphereSection:
    """The sphere: ``radius`` (units of the model's lengths) and the coordinate system:
    "cartesian" (the 3D octant) or "axisymmetric" (the quarter disc of the (r, z) half-plane)."""

    radius: float = 1.0
    coordinates: str = "cartesian"

    def __post_init__(self):
        _require_finite("sphere", self)
        _require(self.radius > 0.0, "sphere", "radius", self.radius, "must be > 0")
        _require_choice("sphere", "coordinates", self.coordinates, COORDINATES)


@dataclasses.dataclass(frozen=True)
class SphereLoadSection:
    """``traction``: the compressive surface traction S0 (units of the elastic modulus; positive:
    compression), applied at t = 0+. Small (the reference is linear): 1e-3 by default."""

    traction: float = 1e-3

    def __post_init__(self):
        _require_finite("load", self)
        _require(self.traction != 0.0, "load", "traction", self.traction, "must be nonzero")


@dataclasses.dataclass(frozen=True)
class SphereMeshSection:
    """``cells_per_radius``: the mesh size is radius / cells_per_radius."""

    cells_per_radius: int = 8

    def __post_init__(self):
        _require(isinstance(self.cells_per_radius, int) and 2 <= self.cells_per_radius <= 64, "mesh",
                 "cells_per_radius", self.cells_per_radius, "must be an integer from 2 to 64")


@dataclasses.dataclass(frozen=True)
class CryerTimeSection:
    """``dt`` and ``t_end`` (the model's time unit; t_end a whole number of steps), the scheme
    ("bdf2", L-stable, damps the waves of the sudden load; or "midpoint"), ``substep_levels``
    (as for ``run``). The defaults, 0.12 and 12, are 0.005 and 0.5 of a^2 / c for the default model."""

    dt: float = 0.12
    t_end: float = 12.0
    scheme: str = "bdf2"
    substep_levels: int = 3

    def __post_init__(self):
        _require_finite("time", self)
        _require_choice("time", "scheme", self.scheme, TIME_SCHEMES)
        _require(self.dt > 0.0, "time", "dt", self.dt, "must be > 0")
        _require(self.t_end >= self.dt, "time", "t_end", self.t_end, f"must be >= dt = {self.dt!r}")
        require_multiple_of_dt("time", "t_end", self.t_end, self.dt)
        _require(isinstance(self.substep_levels, int) and 0 <= self.substep_levels <= 10, "time", "substep_levels",
                 self.substep_levels, "must be an integer from 0 to 10")


@dataclasses.dataclass(frozen=True)
class CryerOutputSection:
    """``every``: steps between output rows (1: every step); ``checkpoint_every``: steps between
    checkpoints (0: only when the run stops early, and by wall time); ``checkpoint_minutes``: wall
    time between checkpoints where ``checkpoint_every`` is 0 (10; 0: none)."""

    every: int = 1
    checkpoint_every: int = 0
    checkpoint_minutes: float = 10.0

    def __post_init__(self):
        _require(isinstance(self.every, int) and self.every >= 1, "output", "every", self.every,
                 "must be an integer >= 1")
        _require(self.checkpoint_every >= 0, "output", "checkpoint_every", self.checkpoint_every,
                 "must be an integer >= 0 (0: only when the run stops early)")
        _require(math.isfinite(self.checkpoint_minutes) and self.checkpoint_minutes >= 0, "output",
                 "checkpoint_minutes", self.checkpoint_minutes, "must be >= 0 (0: no checkpoints by wall time)")


@dataclasses.dataclass(frozen=True)
class CryerSolverSection(SolverConfig):
    """``[solver]`` as for ``run``, keeping the Jacobian across steps by default (the problem is
    linear to the load's 1e-3)."""

    reuse_jacobian: bool = True


@dataclasses.dataclass(frozen=True)
class CryerConfig(SectionedConfig):
    """The configuration of ``porodolfinx cryer``."""

    model: CryerModelSection = CryerModelSection()
    sphere: SphereSection = SphereSection()
    load: SphereLoadSection = SphereLoadSection()
    mesh: SphereMeshSection = SphereMeshSection()
    time: CryerTimeSection = CryerTimeSection()
    output: CryerOutputSection = CryerOutputSection()
    fem: FemConfig = FemConfig()
    solver: CryerSolverSection = CryerSolverSection()

    def __post_init__(self):
        _require(self.model.coordinates in ("cartesian", self.sphere.coordinates), "model", "coordinates",
                 self.model.coordinates, f"is set by [sphere] coordinates (here {self.sphere.coordinates!r})")
        # the stepper reads the model's coordinates: the sphere's choice (frozen: set once, here)
        object.__setattr__(self, "model", dataclasses.replace(self.model, coordinates=self.sphere.coordinates))
        _require(self.model.K > 0.0 or self.model.friction != "constant", "model", "K", self.model.K,
                 "must be > 0 for Cryer's consolidation")
        _require(self.model.kind == "doubly_incompressible" or self.model.beta > 0.0, "model", "beta",
                 self.model.beta, "must be > 0 in the compressible matrix (it is the Biot modulus)")

    @property
    def steps(self) -> int:
        return int(round(self.time.t_end / self.time.dt))


def load_cryer_config(path) -> CryerConfig:
    from .config import load_config

    return load_config(path, CryerConfig)


def cryer_reference(cfg: CryerConfig):
    """Cryer's series for the configured model (:class:`porodolfinx.analytical.Cryer`)."""
    from .analytical import Cryer, biot_parameters

    return Cryer(biot_parameters(cfg.model, 3), cfg.sphere.radius, cfg.load.traction)


# -- the scenario ----------------------------------------------------------------------------
class CryerSphere(Scenario):
    """Cryer's sphere (the module docstring)."""

    command = "cryer"
    restart_may_differ = (("time", "t_end"),)

    def __init__(self, cfg: CryerConfig):
        super().__init__(cfg)
        self.label = f"cryer {cfg.model.kind}"

    def schedule(self) -> Schedule:
        t = self.cfg.time
        return Schedule(dt=t.dt, t_end=t.t_end, steps=self.cfg.steps, output_every=self.cfg.output.every,
                        checkpoint_every=self.cfg.output.checkpoint_every,
                        checkpoint_seconds=60.0 * self.cfg.output.checkpoint_minutes)

    def build(self, comm):
        from geometry.sphere import build_sphere_octant

        cfg = self.cfg
        axisymmetric = cfg.sphere.coordinates == "axisymmetric"
        self.say("meshing the (r, z) quarter disc" if axisymmetric else "meshing the octant")
        sphere = build_sphere_octant(comm, cfg.sphere.radius, cfg.mesh.cells_per_radius, dim=2 if axisymmetric else 3)
        msh = self.msh = sphere.msh
        conditions = [Symmetry("symmetry"), Loaded("surface", traction=cfg.load.traction, course=Ramp(0.0))]
        if axisymmetric:
            conditions.append(Axis("axis"))
        self.boundary = Boundary(msh, sphere.facet_tags, sphere.markers.facet_names(), conditions)
        self.stepper = TimeStepper(cfg, msh, boundary=self.boundary)
        self._surface = fem.form(self.boundary.settlement_form(self.stepper.w, "surface"))
        self._centre = self._centre_dof(comm)
        return self.stepper

    def _centre_dof(self, comm):
        """The owned dof of the pore pressure at the centre (a vertex of the mesh), on its rank."""
        st = self.stepper
        lam = LAYOUT.multiplier
        space, dofs = st.collapsed[lam]
        owned = st.W.dofmap.index_map.size_local * st.W.dofmap.index_map_bs
        points = space.tabulate_dof_coordinates()
        at_centre = np.flatnonzero(np.linalg.norm(points, axis=1) <= 1e-10 * self.cfg.sphere.radius)
        local = [int(np.asarray(dofs)[i]) for i in at_centre if np.asarray(dofs)[i] < owned]
        if comm.allreduce(len(local), op=MPI.SUM) != 1:
            raise RuntimeError("Cryer: the centre is not one vertex of the mesh")
        return local[0] if local else None

    def centre_pressure(self, stepper) -> float:
        value = float(stepper.w.x.array[self._centre]) if self._centre is not None else 0.0
        return stepper.comm.allreduce(value, op=MPI.SUM)

    def state_values(self):
        return [StateValue("centre_pressure", self.centre_pressure),
                StateValue("surface_displacement", lambda st: -integral(self._surface)(st))]

    def exports(self, outdir):
        if outdir is None:
            return []
        f = Fields.of(self.stepper.w)
        return [VertexFields(self.msh, outdir, "cryer", {"pore_pressure": f.lam, "displacement": -f.xi})]

    def describe(self) -> str:
        ref = cryer_reference(self.cfg)
        a2c = self.cfg.sphere.radius ** 2 / ref.consolidation
        part = "(r, z) quarter disc" if self.cfg.sphere.coordinates == "axisymmetric" else "octant"
        return (f"Cryer's sphere ({part}), {self.cfg.model.kind}, {self.cfg.mesh.cells_per_radius} cells per radius, "
                f"dt = {self.cfg.time.dt / a2c:.3g} a^2/c, up to c t/a^2 = {self.cfg.time.t_end / a2c:.3g}")

    def finish(self, outdir: Path, series: dict) -> list[Path]:
        return [cryer_plot(self.cfg, series, Path(outdir) / "cryer.png")]


def run_cryer(cfg: CryerConfig, outdir=None, comm: MPI.Comm = MPI.COMM_WORLD, progress: bool = True,
              restart=None, stop=None, stop_after_steps: int | None = None):
    """Run :class:`CryerSphere` (the driver's :class:`porodolfinx.driver.RunResult`)."""
    return Driver(CryerSphere(cfg), comm, outdir=outdir, progress=progress, restart=restart, stop=stop,
                  stop_after_steps=stop_after_steps).run()


# -- its measures against Cryer's series (the demo, the tests and benchmarks/poroelastic.py) ------
# the comparison with Cryer's series starts after CRYER_SKIP_STEPS steps (the scheme's start after
# the sudden load) and once the drained boundary layer, sqrt(c t) thick, spans a cell (c t >= h^2):
# before, no mesh of size h represents it, and the centre pressure is off by a few % of p0 for a
# time h^2 / c (the compressible matrix at 6 cells per radius: -4.5, -4.5, -2.5 % at c t / a^2 =
# 0.005, 0.010, 0.015 with densities 1e-3, -9.1, -6.6, -2.8 % with 1e-5, within 0.6 % from 0.025 in
# both: it lasts a cell's diffusion time whatever the densities)
CRYER_SKIP_STEPS = 3


def cryer_comparison_start(cfg) -> float:
    """The time from which the run is compared with Cryer's series (see :data:`CRYER_SKIP_STEPS`)."""
    h = cfg.sphere.radius / cfg.mesh.cells_per_radius
    return max(CRYER_SKIP_STEPS * cfg.time.dt, h ** 2 / cryer_reference(cfg).consolidation)


def cryer_peak(t: np.ndarray, p: np.ndarray) -> tuple[float, float]:
    """(time, value) of a sampled curve's maximum: the parabola through its largest sample and
    the two beside it (a sampled maximum alone is off by up to half a step in time)."""
    i = int(np.argmax(p))
    if i == 0 or i == len(p) - 1:
        return float(t[i]), float(p[i])
    coefficients = np.polyfit(t[i - 1:i + 2], p[i - 1:i + 2], 2)
    if coefficients[0] >= 0:
        return float(t[i]), float(p[i])
    top = -coefficients[1] / (2 * coefficients[0])
    return float(top), float(np.polyval(coefficients, top))


def cryer_errors(cfg, series: dict) -> dict:
    """The run against Cryer's series (:class:`porodolfinx.analytical.Cryer`) from
    :func:`cryer_comparison_start` on: the centre pressure's largest error over p0 (at the scheme's
    multiplier times), the surface displacement's over its drained value a S0 / (3 K_d), and the
    Mandel-Cryer peak from the second step on: its value over p0 and its time (both from
    :func:`cryer_peak`) beside the series'; ``first_pressure``: the centre pressure after the
    first step over p0."""
    ref = cryer_reference(cfg)
    p0 = ref.initial_pressure
    t = np.asarray(series["t"], dtype=float)
    tp = multiplier_times(cfg.time.scheme, cfg.time.dt, t)
    after = t >= cryer_comparison_start(cfg) * (1 - 1e-9)
    p, u = np.asarray(series["centre_pressure"]), np.asarray(series["surface_displacement"])
    drained = cfg.sphere.radius * cfg.load.traction / (3 * ref.drained_bulk)
    a2c = cfg.sphere.radius ** 2 / ref.consolidation
    # the peak from the second step on: the sudden load's first step can overshoot on its own (the
    # compressible matrix at dt = 0.0019 a^2/c, the defaults' dt: 1.29 p0 at the first step, then
    # 1.03, on the series from there), and the Mandel-Cryer peak may come before c t = h^2
    window = t >= 2 * cfg.time.dt * (1 - 1e-9)
    peak_time, peak = cryer_peak(tp[window], p[window])
    ref_time, ref_peak = ref.peak()
    return {"pressure": float(np.abs(p[after] - ref.centre_pressure(tp[after])).max() / p0),
            "displacement": float(np.abs(u[after] - ref.surface_displacement(t[after])).max() / drained),
            "peak": peak / p0, "peak_reference": ref_peak / p0, "peak_error": abs(peak - ref_peak) / p0,
            "peak_time": peak_time / a2c, "peak_time_reference": ref_time / a2c,
            "peak_time_error": abs(peak_time - ref_time) / ref_time,
            "first_pressure": float(p[1] / p0) if len(p) > 1 else float("nan"),
            "compared_from": cryer_comparison_start(cfg) / a2c,
            "skempton": ref.biot.skempton, "c": ref.consolidation}


def cryer_plot(cfg, series: dict, path):
    """Centre pressure over p0 and surface displacement over its drained value against c t / a^2,
    the run's samples beside Cryer's series (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ref = cryer_reference(cfg)
    a2c = cfg.sphere.radius ** 2 / ref.consolidation
    t = np.asarray(series["t"], dtype=float)
    tp = multiplier_times(cfg.time.scheme, cfg.time.dt, t)
    fine = np.linspace(max(ref.earliest_time_factor, 1e-4), t[-1] / a2c, 400) * a2c
    drained = cfg.sphere.radius * cfg.load.traction / (3 * ref.drained_bulk)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    axes[0].plot(fine / a2c, ref.centre_pressure(fine) / ref.initial_pressure, "-", label="Cryer's series")
    loaded = t > 0  # the state before the load is at rest
    axes[0].plot(tp[loaded] / a2c, np.asarray(series["centre_pressure"])[loaded] / ref.initial_pressure, "o", ms=3,
                 label="porodolfinx")
    axes[0].set(xlabel="c t / a$^2$", ylabel="centre pressure / p$_0$", title="the Mandel-Cryer effect")
    axes[1].plot(fine / a2c, ref.surface_displacement(fine) / drained, "-", label="Cryer's series")
    axes[1].plot(t / a2c, np.asarray(series["surface_displacement"]) / drained, "o", ms=3, label="porodolfinx")
    axes[1].set(xlabel="c t / a$^2$", ylabel="surface displacement / (a S$_0$ / 3 K$_d$)",
                title="radial, outward positive")
    for ax in axes:
        ax.legend()
        ax.grid(alpha=0.3)
    part = "axisymmetric (r, z)" if cfg.sphere.coordinates == "axisymmetric" else "3D octant"
    fig.suptitle(f"Cryer's sphere, {part}: {cfg.model.kind}, {cfg.mesh.cells_per_radius} cells per radius")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

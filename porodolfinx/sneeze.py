"""The sponge sneeze scenario: a sponge in its water bath contracts its fibres and expels water.

Physics (DESIGN.md section 5): doubly incompressible model on the fixed bath box;
solid fraction of tissue in the body and a trace outside (:class:`BlendedMaterial`
with the body indicator of :class:`geometry.sponge.SpongeGeometry` evaluated at the
solid label), Kozeny-Carman friction (vanishing in free water), solid and water
anchored to the substrate (no slip), free slip on the bath's side walls, the bath top
open to the water (mu = 0, the solid sliding along it). Its volumes and fluxes are in
:mod:`porodolfinx.sneeze_diagnostics`, its pictures in :mod:`porodolfinx.sneeze_plots`;
:class:`porodolfinx.driver.Driver` runs it.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np
import ufl
from dolfinx import fem, io
from mpi4py import MPI

from geometry.sponge import Markers, build_sponge_mesh

from .boundary import BoundaryCondition, BoundarySetup
from .config import Config
from .diagnostics import StateValue
from .driver import Driver, RunResult
from .exports import Export, VertexFields
from .fibres import FibreMuscle, reference_direction
from .forms import Fields
from .materials import BlendedMaterial, UniformMaterial
from .scenario import Scenario, Schedule
from .sneeze_config import SneezeConfig
from .sneeze_diagnostics import MM, SneezeDiagnostics, sneeze_columns
from .sneeze_plots import FlowSnapshots, plot_sneeze
from .timestepping import TimeStepper

STEP_CLAMP = 10.0  # tanh(20) = 1 - 8e-18; UFL differentiates tanh through cosh, which overflows far out


class UflSteps:
    """Smooth Heaviside for the body indicator: 1/2 (1 + tanh(2 s)), s clamped to [-10, 10]."""

    @staticmethod
    def step(s):
        return 0.5 * (1 + ufl.tanh(2 * ufl.max_value(ufl.min_value(s, STEP_CLAMP), -STEP_CLAMP)))


class NumpySteps:
    """The same step for numpy arrays (fibre output, checks)."""

    @staticmethod
    def step(s):
        return 0.5 * (1 + np.tanh(2 * np.clip(s, -STEP_CLAMP, STEP_CLAMP)))


@dataclasses.dataclass(frozen=True)
class Units:
    """Nondimensionalisation: length 1 mm, stress E_tissue, density rho_water."""

    length: float  # m
    stress: float  # Pa
    density: float  # kg/m^3

    @property
    def time(self) -> float:
        """s: the elastic wave time over 1 mm."""
        return self.length * math.sqrt(self.density / self.stress)

    def friction(self, K_si: float) -> float:
        """A friction coefficient in Pa s/m^2 in units of density / time."""
        return K_si * self.time / self.density


def smooth_ramp(levels, durations):
    """T(t): C1 ramps (smoothstep) from levels[k] to levels[k+1] over durations[k]; constant after."""
    edges = np.concatenate([[0.0], np.cumsum(durations)])

    def course(t: float) -> float:
        if t >= edges[-1]:
            return float(levels[-1])
        k = int(np.searchsorted(edges, t, side="right") - 1)
        tau = (t - edges[k]) / (edges[k + 1] - edges[k])
        return float(levels[k] + (levels[k + 1] - levels[k]) * tau * tau * (3 - 2 * tau))

    return course


def sneeze_time_courses(protocol, time_unit: float) -> dict:
    """Fibre tension (units of E) of each group as a function of nondimensional time."""
    durations = [protocol.osculum_contraction_s, protocol.inflation_s, protocol.canal_contraction_s,
                 protocol.recovery_s]
    osc = smooth_ramp([0, protocol.osculum_amplitude, protocol.osculum_amplitude, protocol.osculum_amplitude, 0],
                      durations)
    wall = smooth_ramp([0, 0, -protocol.inflation * protocol.wall_amplitude, protocol.wall_amplitude, 0], durations)
    return {"osculum": lambda t: osc(t * time_unit), "wall": lambda t: wall(t * time_unit)}


def sneeze_phase(protocol, t_seconds: float) -> str:
    edges = np.cumsum([protocol.osculum_contraction_s, protocol.inflation_s, protocol.canal_contraction_s,
                       protocol.recovery_s])
    names = ("osculum contraction", "inflation", "canal contraction", "recovery")
    k = int(np.searchsorted(edges, t_seconds, side="left"))
    return names[min(k, 3)]


class TissueMuscle(FibreMuscle):
    """Fibre tension acting only in tissue (weight times the body indicator of the label)."""

    def __init__(self, msh, fibres, width, time_courses, tissue):
        super().__init__(msh, fibres, width, time_courses)
        self.tissue = tissue

    def stress(self, X, solid):
        return self.tissue(X) * super().stress(X, solid)

    def activation(self, X):
        """Sum of tension times weight over the fibres (units of E), a scalar for output."""
        from .fibres import activation_weight

        return self.tissue(X) * sum(self.amplitude[f.group] * activation_weight(f, X, self.width) for f in self.fibres)


def core_config(cfg: SneezeConfig, units: Units) -> Config:
    """The model configuration of the time stepper, nondimensional."""
    m = cfg.material
    K_body = m.water_viscosity * m.g0_body ** 2 / m.permeability  # Pa s/m^2, K = mu g^2 / k
    degree = cfg.fem.degree
    return Config().replace(
        model=dict(kind="doubly_incompressible", g0=m.g0_body, rho_f=1.0,
                   rho_s0=m.tissue_density / m.water_density * (1 - m.g0_body), K=units.friction(K_body),
                   alpha=1.0, beta=0.0, shear=m.shear_ratio, friction="kozeny_carman"),
        muscle=dict(kind="none"),
        domain=dict(dim=cfg.sponge.dim),
        time=dict(t_end=cfg.end_time / units.time, dt=cfg.time.dt / units.time, scheme=cfg.time.scheme),
        output=dict(interval=cfg.output.interval / units.time),
        fem=dict(degree=degree, quadrature_degree=cfg.fem.quadrature_degree or 2 * degree),
        solver={f.name: getattr(cfg.solver, f.name) for f in dataclasses.fields(cfg.solver)},
    )


def sneeze_boundary(sponge, section) -> BoundarySetup:
    """The ``[boundary]`` choices: substrate and walls for both phases, the top for the water."""
    conditions = (
        BoundaryCondition("substrate", "fluid", section.substrate),
        BoundaryCondition("substrate", "solid", section.substrate),
        BoundaryCondition("bath_walls", "fluid", section.bath_walls),
        BoundaryCondition("bath_walls", "solid", section.bath_walls),
        BoundaryCondition("bath_top", "fluid", section.bath_top),
        BoundaryCondition("bath_top", "solid", "free_slip"),
    )
    if sponge.geometry.mirror:  # mirror planes: no flow across, no tangential traction
        conditions += (BoundaryCondition("symmetry", "fluid", "free_slip"),
                       BoundaryCondition("symmetry", "solid", "free_slip"))
    return BoundarySetup(sponge.facet_tags, sponge.markers.facet_names(), conditions)


class FibreFields(Export):
    """``fibres.xdmf``: the reference fibre direction and activation weight, once at the start."""

    def __init__(self, scenario, outdir: Path):
        self.scenario, self.path = scenario, Path(outdir) / "fibres.xdmf"

    def start(self, driver, resumed: bool) -> None:
        sc = self.scenario
        msh = sc.msh
        dim = msh.geometry.dim
        P1v = fem.VectorFunctionSpace(msh, ("Lagrange", 1))
        P1 = fem.FunctionSpace(msh, ("Lagrange", 1))
        a0 = fem.Function(P1v, name="fibre_direction")
        weight = fem.Function(P1, name="fibre_weight")
        coords = P1.tabulate_dof_coordinates()[:, :dim].T * 1.0  # mesh in mm: labels at t = 0
        direction, w = reference_direction(sc.fibres, coords, sc.cfg.protocol.fibre_width)
        tissue = sc.cfg.sponge.body_indicator(coords, NumpySteps)
        a0.x.array[:] = direction.T.reshape(-1)
        weight.x.array[:] = w * tissue
        with io.XDMFFile(msh.comm, str(self.path), "w") as fibre_file:
            fibre_file.write_mesh(msh)
            fibre_file.write_function(a0, 0.0)
            fibre_file.write_function(weight, 0.0)

    def close(self) -> list[Path]:
        return [self.path]


class Sneeze(Scenario):
    """``porodolfinx sneeze``: the configured sponge, its materials, fibres and boundaries, the
    sneeze's volume diagnostics, XDMF fields and pictures (``plots``)."""

    command = "sneeze"
    label = "sneeze"

    def __init__(self, cfg: SneezeConfig, markers: Markers = Markers(), plots: bool = True):
        super().__init__(cfg)
        self.markers = markers
        self.plots = plots
        self.units = Units(MM, cfg.material.tissue_modulus, cfg.material.water_density)
        self.core = core_config(cfg, self.units)

    def schedule(self) -> Schedule:
        cfg = self.cfg
        return Schedule(dt=cfg.time.dt / self.units.time, t_end=cfg.end_time / self.units.time,
                        steps=int(round(cfg.end_time / cfg.time.dt)),
                        output_every=int(round(cfg.output.interval / cfg.time.dt)),
                        checkpoint_every=cfg.output.checkpoint_every, time_unit=self.units.time, time_suffix=" s")

    def build(self, comm):
        cfg = self.cfg
        start = time.perf_counter()
        self.say("meshing the sponge (gmsh)" if not cfg.mesh.file else f"reading the mesh {cfg.mesh.file}")
        self.sponge = build_sponge_mesh(cfg.sponge, comm, self.markers, size_factor=cfg.mesh.size_factor,
                                        msh_file=cfg.mesh.file or cfg.mesh.save or None, reuse=bool(cfg.mesh.file))
        msh = self.msh = self.sponge.mesh
        cells = comm.allreduce(msh.topology.index_map(msh.topology.dim).size_local)
        self.say(f"mesh: {cells} cells in {time.perf_counter() - start:.1f} s; compiling the forms "
                 "(minutes on the first run, then cached)")
        start = time.perf_counter()
        geo, m = cfg.sponge, cfg.material
        self.tissue = lambda X: geo.body_indicator(X, UflSteps)  # noqa: E731
        rho = m.tissue_density / m.water_density
        material = BlendedMaterial(self.tissue,
                                   body=UniformMaterial(m.g0_body, rho * (1 - m.g0_body), 1.0),
                                   bath=UniformMaterial(m.g0_bath, rho * (1 - m.g0_bath), m.bath_stiffness))
        self.fibres = geo.fibres()
        self.muscle = TissueMuscle(msh, self.fibres, cfg.protocol.fibre_width,
                                   sneeze_time_courses(cfg.protocol, self.units.time), self.tissue)
        closed = cfg.boundary.bath_top != "open"  # then mu is defined up to a constant: pin it
        corner = [0.0 if geo.mirror else -0.5 * geo.bath_width] * (geo.dim - 1) + [0.0]
        self.stepper = TimeStepper(self.core, msh, pin_point=corner if closed else None,
                                   boundary=sneeze_boundary(self.sponge, cfg.boundary), material=material,
                                   muscle=self.muscle)
        self.diagnostics = SneezeDiagnostics(self.stepper, self.sponge, self.tissue, cfg.fem.degree - 1)
        self.say(f"forms compiled and matrices set up in {time.perf_counter() - start:.1f} s")
        return self.stepper

    def state_values(self):
        tensions = [StateValue(f"{group}_tension", lambda st, group=group: self.muscle.tension(group, st.t))
                    for group in ("osculum", "wall")]
        return self.diagnostics.state_values() + tensions

    def step_integrals(self):
        return self.diagnostics.step_integrals()

    def exports(self, outdir):
        if outdir is None:
            return []
        st = self.stepper
        f = Fields.of(st.w)
        label = st.model.label(f)
        fields = {"u_f": f.u_f, "u_s": f.u_s, "label_displacement": f.xi, "mu": f.lam,
                  "g": st.model.porosity(f), "activation": self.muscle.activation(label)}
        exports = [VertexFields(self.msh, outdir, "sneeze", fields, self.units.time), FibreFields(self, outdir)]
        if self.plots and self.cfg.sponge.dim == 2:
            exports.append(FlowSnapshots(self))
        return exports

    def columns(self):
        return sneeze_columns(self.units, self.cfg.sponge.dim, self.cfg.sponge.copies)

    def describe(self) -> str:
        geo = self.cfg.sponge
        part = f", modelled 1/{geo.copies} with mirror planes" if geo.mirror else ""
        return f"{geo.dim}D sponge{part}, time unit {self.units.time:.3g} s"

    def progress_note(self, t: float) -> str:
        return sneeze_phase(self.cfg.protocol, t * self.units.time)

    def finish(self, outdir: Path, series: dict) -> list[Path]:
        return plot_sneeze(series, outdir, self.cfg) if self.plots else []


def run_sneeze(cfg: SneezeConfig, outdir: str | Path, comm: MPI.Comm = MPI.COMM_WORLD, progress: bool = True,
               plots: bool = True, restart=None, stop=None, stop_after_steps: int | None = None) -> RunResult:
    """Run the sneeze, writing XDMF, timeseries.csv, units.json, plots and the resolved config
    to ``outdir``; ``restart``, ``stop``, ``stop_after_steps``: see :class:`porodolfinx.driver.Driver`
    (a restarted run's XDMF frames go to ``sneeze_restart_<step>.xdmf``)."""
    return Driver(Sneeze(cfg, plots=plots), comm, outdir=outdir, progress=progress, restart=restart, stop=stop,
                  stop_after_steps=stop_after_steps).run()

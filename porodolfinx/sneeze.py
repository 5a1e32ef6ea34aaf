"""The sponge sneeze scenario: a sponge in its water bath contracts its fibres and expels water.

Physics (docs/formulation.md, section 5): doubly incompressible model on the fixed bath box;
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

from .boundary import Axis, Boundary, FreeSlip, NoSlip, Open, Symmetry
from .config import StepperConfig
from .diagnostics import StateValue
from .driver import Driver, RunResult
from .exports import Export, VertexFields
from .fibres import FibreMuscle, reference_direction
from .forms import Fields
from .hoop import HoopStiffness, young_modulus
from .materials import BlendedMaterial, UniformMaterial
from .pump import SlipPump
from .scenario import Scenario, Schedule
from .sneeze_config import SneezeConfig
from .sneeze_diagnostics import MM, SneezeDiagnostics, sneeze_columns
from .sneeze_plots import FlowAnimation, FlowSampler, FlowSnapshots, plot_kymograph, plot_sneeze
from .sneeze_protocol import SneezeSchedule
from .sneeze_summary import FrontSampler, write_summary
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


def sneeze_time_courses(schedule: SneezeSchedule, time_unit: float) -> dict:
    """Fibre tension (units of E) of each group as a function of nondimensional time."""
    return {"osculum": lambda t: schedule.osculum_tension(t * time_unit),
            "wall": lambda t: schedule.wall_tension(t * time_unit)}


class TissueMuscle(FibreMuscle):
    """Fibre tension acting only in tissue (weight times the body indicator of the label)."""

    def __init__(self, msh, fibres, protocol, schedule: SneezeSchedule, time_unit: float, tissue):
        super().__init__(msh, fibres, protocol.fibre_width, sneeze_time_courses(schedule, time_unit),
                         fronts={"wall": lambda t: schedule.wall_front(t * time_unit)},
                         front_width=protocol.front_width)
        self.tissue = tissue

    def fibre_activation(self, fibre, Xmm):
        return self.tissue(Xmm) * super().fibre_activation(fibre, Xmm)

    def activation(self, X):
        """Sum of tension times front times weight over the fibres (units of E), a scalar for output."""
        return sum(self.fibre_activation(f, X) for f in self.fibres)


def geometric_blend(state: float, ratio: float) -> float:
    """The weight b(s) = (ratio^s - 1) / (ratio - 1) of a valve's closed friction in its blend
    1 + (ratio - 1) b (in units of the open friction) for its state s in [0, 1] (b = s for
    ratio 1): the friction ratio^s rises geometrically with the state, so the valve's conductance
    changes over the whole of its ramp. (Blended linearly in s, the friction of ostia closing over
    30 s rose 20-fold in the ramp's first 2.5 s: an event no step of seconds resolved, which left
    the coarse test's inflation changing by 10-20 % per halving of dt down to dt = 1.25 s.)"""
    if ratio == 1:
        return float(state)
    return float(np.expm1(state * np.log(ratio)) / (ratio - 1))


class SpongeValves:
    """The friction field of the tissue and its valves (:class:`porodolfinx.materials.BlendedMaterial`):
    the canals ``canal_factor`` times the tissue's friction (more permeable; canal_factor ** c(X)
    with the canals' indicator c); where the dermal layer
    d(X) is, the ostia's states s_k(t) (0 open, 1 closed), one per field of ostia F_k(X)
    (:meth:`geometry.sponge.SpongeGeometry.ostia_field_indicators`), blend that into
    ``ostia_closure`` times the tissue's friction where d sum_k b(s_k) F_k is, canals included
    (closed ostia close the canals' mouths), with the weight b of :func:`geometric_blend` (the
    friction ostia_closure^s at the dermis's core). It also keeps the osculum tip's state, which
    :class:`OsculumPlug` follows. The states are constants refreshed by
    :meth:`update`. Friction does no work, so the ostia add no power: closing them raises the
    dissipation."""

    def __init__(self, msh, geometry, protocol, schedule: SneezeSchedule, time_unit: float, canal_factor: float):
        self.geometry, self.protocol, self.canal_factor = geometry, protocol, canal_factor
        self.schedule, self.time_unit = schedule, time_unit
        self.ostia = fem.Constant(msh, np.zeros(protocol.ostia_fields))  # one state per field of ostia
        self.osculum = fem.Constant(msh, 0.0)

    def update(self, t: float) -> None:
        """The constants at time t: each field's weight :func:`geometric_blend` of its state, the
        osculum's state as it stands (the plug's law blends it itself)."""
        self.ostia.value[:] = [geometric_blend(s, self.protocol.ostia_closure) for s in self.fields_closed(t)]
        self.osculum.value = self.osculum_closed(t)

    def fields_closed(self, t: float) -> list[float]:
        """Each field's state (0 open, 1 closed), the apical one first."""
        return self.schedule.ostia_fields_closed(t * self.time_unit)

    def closed(self, t: float) -> float:
        """The ostia's state (0 open, 1 closed): the fields' mean."""
        return float(np.mean(self.fields_closed(t)))

    def osculum_closed(self, t: float) -> float:
        """The osculum tip's state: its ring's tension over the peak tension."""
        peak = self.protocol.osculum_amplitude
        return self.schedule.osculum_tension(t * self.time_unit) / peak if peak > 0 else 0.0

    def __call__(self, X):
        geo, p = self.geometry, self.protocol
        canal = geo.canal_indicator(X, UflSteps)
        fields = geo.ostia_field_indicators(X, UflSteps, p.ostia_fields)
        closing = geo.dermal_indicator(X, UflSteps) * sum(self.ostia[k] * field for k, field in enumerate(fields))
        # log-linear in the indicator: the stated ratio where it reaches 1, and at its smooth peak
        # 0.964 (a 0.2 mm canal, 0.1 mm transitions) a ratio of 100^0.964 = 85 (linear: 22)
        return self.canal_factor ** canal * (1 - closing) + p.ostia_closure * closing


class OsculumPlug:
    """The osculum tip's sphincter, closed with its ring's tension s(t) in [0, 1]
    (:meth:`SpongeValves.osculum_closed`): a porous plug anchored to the lips in the opening
    between them (the top ``lip_depth`` of the atrium, in the space coordinates x, where the
    tissue is not), the drag -D u_f on the water there, D = s c K / (c (1 - s) + s) with c =
    ``osculum_closure`` and K the tissue's friction: s times the friction whose inverse (the
    plug's permeability) blends linearly from the tissue's at s = 0 to 1/c of it at s = 1 (c K
    closed, about K half closed). (A drag s c K, linear in s, lost its last 98 % in the final 1 %
    of the release: the stored inflation vented in a spike at the release's last instant that
    no step resolved, its height growing without bound as dt fell, 8.9 to 60 um/s from dt = 20 to
    1.25 s.) An external force of the Lagrange-d'Alembert principle (the lips hold the plug; they
    are at rest on the sneeze's time scales), its power -D |u_f|^2 <= 0 in
    ``muscle_power`` and, on its own, in ``work_plug``. (As friction against the bath's trace solid the plug dragged that solid
    out of the opening: 0.28 mm up, more than the 0.25 mm lip depth, within 60 s of closing.)"""

    power_source = "plug"  # its power's part in the energy budget (Model.power_parts)

    def __init__(self, msh, geometry, tissue, state: fem.Constant, closure: float, g_tissue: float):
        self.msh, self.geometry, self.tissue, self.state = msh, geometry, tissue, state
        self.closure, self.g_tissue = closure, g_tissue

    def region(self, X):
        """The opening between the lips: 1 in its free water, 0 in tissue and elsewhere."""
        geo = self.geometry
        x = ufl.SpatialCoordinate(self.msh)
        inside = geo.interval_indicator(UflSteps)
        return (inside(geo.body_height - geo.lip_depth, geo.body_height, x[geo.dim - 1])
                * geo.atrium_footprint(x, UflSteps) * (1 - self.tissue(X)))

    def fluid_drag(self, model, f):
        """D in the drag -D u_f (a UFL scalar; the block preconditioner's Schur approximation adds it
        to the water's own coefficient)."""
        s, c = self.state, self.closure
        if c == 0:
            return 0 * s * self.region(model.label(f))
        return c * s / (c * (1 - s) + s) * model.friction.coefficient(self.g_tissue) * self.region(model.label(f))

    def densities(self, model, f):
        return -self.fluid_drag(model, f) * f.u_f, 0 * f.u_s


class ChoanocytePump(SlipPump):
    """The choanocytes' pump: their flagella drive the water through the tissue at the slip
    velocity v (``speed``, length units per time unit) towards the axis, horizontally, in the
    choanosome (tissue inside the dermal layer, outside the atrium's footprint and the canals:
    the choanocyte chambers line the choanosome, not the canals). As a
    :class:`porodolfinx.pump.SlipPump`: K v on the water and -K v on the tissue (the choanocytes
    are part of it), and nothing in free water (an unbalanced force would accelerate the inviscid
    water without bound)."""

    def __init__(self, geometry, tissue, speed: float):
        self.geometry, self.tissue, self.speed = geometry, tissue, speed

    def slip_velocity(self, X):
        geo = self.geometry
        region = (self.tissue(X) * (1 - geo.dermal_indicator(X, UflSteps))
                  * (1 - geo.atrium_footprint(X, UflSteps)) * (1 - geo.canal_indicator(X, UflSteps)))
        horizontal = [X[i] for i in range(geo.dim - 1)]
        # bounded inside half the atrium (no pump there): exact in the walls, smooth at the axis
        radius = ufl.max_value(ufl.sqrt(sum(c ** 2 for c in horizontal) + 1e-30), 0.5 * geo.atrium_half_width)
        inward = ufl.as_vector([-c / radius for c in horizontal] + [0.0])
        return self.speed * region * inward


def stepper_config(cfg: SneezeConfig, units: Units) -> StepperConfig:
    """The core tree of the time stepper (:class:`porodolfinx.config.StepperConfig`) from the
    sneeze's physical sections: their nondimensionalisation by ``units`` (length 1 mm, stress the
    tissue modulus, density water's, time the elastic wave time over 1 mm)."""
    m = cfg.material
    K_body = m.water_viscosity * m.g0_body ** 2 / m.permeability  # Pa s/m^2, K = mu g^2 / k
    degree = cfg.fem.degree
    return StepperConfig().replace(
        model=dict(kind="doubly_incompressible", g0=m.g0_body, rho_f=1.0,
                   rho_s0=m.tissue_density / m.water_density * (1 - m.g0_body), K=units.friction(K_body),
                   alpha=1.0, beta=0.0, shear=m.shear_ratio, friction="kozeny_carman", fluid_label="frozen",
                   coordinates=cfg.sponge.coordinates,
                   viscosity=m.water_viscosity / (units.stress * units.time) if m.viscous_water else 0.0),
        time=dict(t_end=cfg.end_time / units.time, dt=cfg.time.dt / units.time, scheme=cfg.time.scheme,
                  substep_levels=cfg.time.substep_levels),
        fem=dict(degree=degree, quadrature_degree=cfg.fem.quadrature_degree or 2 * degree),
        solver={f.name: getattr(cfg.solver, f.name) for f in dataclasses.fields(cfg.solver)},
    )


WALLS = {"no_slip": NoSlip, "free_slip": FreeSlip}  # the [boundary] wall kinds


def sneeze_boundary(msh, sponge, section) -> Boundary:
    """The ``[boundary]`` choices: substrate and walls for both phases, the top for the water (open,
    or a wall), the solid sliding along the top; mirror planes of a mirrored model, the axis of an
    axisymmetric one."""
    both = ("fluid", "solid")
    top = Open("bath_top") if section.bath_top == "open" else WALLS[section.bath_top]("bath_top", ("fluid",))
    conditions = [WALLS[section.substrate]("substrate", both), WALLS[section.bath_walls]("bath_walls", both),
                  top, FreeSlip("bath_top", ("solid",))]
    if sponge.geometry.axisymmetric:  # u_r = xi_r = 0 on the axis
        conditions.append(Axis("axis", both))
    elif sponge.geometry.mirror:  # mirror planes: no flow across, no tangential traction
        conditions.append(Symmetry("symmetry", both))
    return Boundary(msh, sponge.facet_tags, sponge.markers.facet_names(), conditions)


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
        self.core = stepper_config(cfg, self.units)
        self.protocol = SneezeSchedule(cfg.protocol)
        self.front_sampler = None  # with an output directory (exports)

    def schedule(self) -> Schedule:
        cfg = self.cfg
        return Schedule(dt=cfg.time.dt / self.units.time, t_end=cfg.end_time / self.units.time,
                        steps=int(round(cfg.end_time / cfg.time.dt)),
                        output_every=int(round(cfg.output.interval / cfg.time.dt)),
                        checkpoint_every=cfg.output.checkpoint_every,
                        checkpoint_seconds=60.0 * cfg.output.checkpoint_minutes, time_unit=self.units.time,
                        time_suffix=" s")

    def build(self, comm):
        cfg = self.cfg
        start = time.perf_counter()
        self.say("meshing the sponge (gmsh)" if not cfg.mesh.file else f"reading the mesh {cfg.mesh.file}")
        self.sponge = build_sponge_mesh(cfg.sponge, comm, self.markers, size_factor=cfg.mesh.size_factor,
                                        msh_file=cfg.mesh.file or cfg.mesh.save or None, reuse=bool(cfg.mesh.file))
        msh = self.msh = self.sponge.mesh
        index_map = msh.topology.index_map(msh.topology.dim)
        cells = index_map.size_global
        # distributed: after the partition no rank holds the whole mesh (gmsh's model is gone)
        held = comm.allreduce(index_map.size_local + index_map.num_ghosts, op=MPI.MAX)
        spread = f" (at most {held} on a rank, ghosts included)" if comm.size > 1 else ""
        self.say(f"mesh: {cells} cells{spread} in {time.perf_counter() - start:.1f} s; compiling the forms "
                 "(minutes on the first run, then cached)")
        start = time.perf_counter()
        geo, m = cfg.sponge, cfg.material
        self.tissue = lambda X: geo.body_indicator(X, UflSteps)  # noqa: E731
        rho = m.tissue_density / m.water_density
        material = BlendedMaterial(self.tissue,
                                   body=UniformMaterial(m.g0_body, rho * (1 - m.g0_body), 1.0),
                                   bath=UniformMaterial(m.g0_bath, rho * (1 - m.g0_bath), m.bath_stiffness))
        self.fibres = geo.fibres()
        self.muscle = TissueMuscle(msh, self.fibres, cfg.protocol, self.protocol, self.units.time, self.tissue)
        self.valves = SpongeValves(msh, geo, cfg.protocol, self.protocol, self.units.time,
                                   canal_factor=1.0 / m.canal_permeability_ratio)
        material = dataclasses.replace(material, friction_field=self.valves)
        plane = geo.dim == 2 and not geo.axisymmetric  # a plane section borrows the ring's pull and hoop stiffness
        forces = [self.muscle] if self.muscle.has_hoops and plane else []
        model = self.core.model  # the potential's small-strain moduli, in units of the tissue modulus
        young = young_modulus(model.alpha + model.beta * (1 - model.g0), model.shear)
        if plane and m.hoop_stiffness and young > 0:
            forces.append(HoopStiffness(young, radius_floor=0.5 * geo.atrium_half_width))
        if cfg.protocol.osculum_closure > 0:
            forces.append(OsculumPlug(msh, geo, self.tissue, self.valves.osculum, cfg.protocol.osculum_closure,
                                      m.g0_body))
        self.pump = None
        if cfg.pump.enabled:
            um_per_s = 1e-6 * self.units.time / self.units.length  # in the solver's velocity unit
            self.pump = ChoanocytePump(geo, self.tissue, cfg.pump.speed * um_per_s)
            forces.append(self.pump)
        closed = cfg.boundary.bath_top != "open"  # then mu is defined up to a constant: pin it
        corner = [0.0 if geo.half_only else -0.5 * geo.bath_width] * (geo.dim - 1) + [0.0]
        self.stepper = TimeStepper(self.core, msh, pin_point=corner if closed else None,
                                   boundary=sneeze_boundary(msh, self.sponge, cfg.boundary), material=material,
                                   muscle=self.muscle, forces=forces, clocks=[self.valves])
        self.diagnostics = SneezeDiagnostics(self.stepper, self.sponge, self.tissue, cfg.fem.degree - 1,
                                             enclosed=lambda X: geo.enclosed_indicator(X, UflSteps),
                                             outside_atrium=lambda X: 1 - geo.atrium_footprint(X, UflSteps))
        self.say(f"forms compiled and matrices set up in {time.perf_counter() - start:.1f} s")
        return self.stepper

    def state_values(self):
        tensions = [StateValue(f"{group}_tension", lambda st, group=group: self.muscle.tension(group, st.t))
                    for group in ("osculum", "wall")]
        front = StateValue("wall_front", lambda st: self.protocol.wall_front(st.t * self.units.time))
        ostia = [StateValue("ostia_closed", lambda st: self.valves.closed(st.t))]
        if self.cfg.protocol.ostia_fields > 1:
            ostia += [StateValue(f"ostia_closed_{k + 1}", lambda st, k=k: self.valves.fields_closed(st.t)[k])
                      for k in range(self.cfg.protocol.ostia_fields)]
        return self.diagnostics.state_values() + tensions + [front] + ostia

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
        self.front_sampler = FrontSampler(self)
        exports = [self.front_sampler,
                   VertexFields(self.msh, outdir, "sneeze", fields, self.units.time), FibreFields(self, outdir)]
        if self.plots and self.cfg.sponge.dim == 2:
            sampler = FlowSampler(self)  # the flow at the P1 nodes, for the snapshots and the animation
            exports += [FlowSnapshots(self, sampler), FlowAnimation(self, outdir, sampler)]
        return exports

    def columns(self):
        geo = self.cfg.sponge
        return sneeze_columns(self.units, geo.dim, geo.copies, self.cfg.protocol.ostia_fields, geo.volume_unit,
                              geo.axisymmetric, works=tuple(self.diagnostics.work))

    def describe(self) -> str:
        geo = self.cfg.sponge
        if geo.axisymmetric:
            return f"axisymmetric (r, z) sponge, volumes in mm^3, time unit {self.units.time:.3g} s"
        part = f", modelled 1/{geo.copies} with mirror planes" if geo.mirror else ""
        shape = f", {geo.shape}" if geo.dim == 3 else ", plane section (areas per mm of depth)"
        return f"{geo.dim}D sponge{shape}{part}, time unit {self.units.time:.3g} s"

    def planned_substeps(self, t: float, dt: float) -> list[float] | None:
        """A step that overlaps a ramp of the protocol in 2^k equal substeps of at most
        ``[time] ramp_dt`` (the step after the last one starts graded back up to dt:
        :func:`porodolfinx.timestepping.graded_start`)."""
        ramp_dt = self.cfg.time.ramp_dt / self.units.time
        if not ramp_dt > 0 or dt <= ramp_dt * (1 + 1e-9):
            return None
        if not self.protocol.in_ramp(t * self.units.time, (t + dt) * self.units.time):
            return None
        level = math.ceil(math.log2(dt / ramp_dt) - 1e-9)
        return [dt / 2 ** level] * 2 ** level

    def progress_note(self, t: float) -> str:
        return self.protocol.phase(t * self.units.time)

    def finish(self, outdir: Path, series: dict) -> list[Path]:
        outdir = Path(outdir)
        files = [write_summary(outdir / "sneeze_summary.json", series, self.cfg, self.front_sampler),
                 self.front_sampler.write_kymograph(outdir / "sneeze_kymograph.csv")]
        if self.plots:
            files += plot_sneeze(series, outdir, self.cfg) + plot_kymograph(self.front_sampler, outdir, self.cfg)
        return files


def run_sneeze(cfg: SneezeConfig, outdir: str | Path, comm: MPI.Comm = MPI.COMM_WORLD, progress: bool = True,
               plots: bool = True, restart=None, stop=None, stop_after_steps: int | None = None) -> RunResult:
    """Run the sneeze, writing XDMF, timeseries.csv, units.json, plots and the resolved config
    to ``outdir``; ``restart``, ``stop``, ``stop_after_steps``: see :class:`porodolfinx.driver.Driver`
    (a restarted run's XDMF frames go to ``sneeze_restart_<step>.xdmf``)."""
    return Driver(Sneeze(cfg, plots=plots), comm, outdir=outdir, progress=progress, restart=restart, stop=stop,
                  stop_after_steps=stop_after_steps).run()

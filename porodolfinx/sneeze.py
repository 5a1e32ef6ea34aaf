"""The sponge sneeze: a sponge in its water bath contracts its fibres and expels water.

Physics (DESIGN.md section 5): doubly incompressible model on the fixed bath box;
solid fraction of tissue in the body and a trace outside (:class:`BlendedMaterial`
with the body indicator of :class:`geometry.sponge.SpongeGeometry` evaluated at the
solid label), Kozeny-Carman friction (vanishing in free water), solid and water
anchored to the substrate (no slip), free slip on the bath's side walls, the bath top
open to the water (mu = 0, the solid sliding along it).

Volume bookkeeping. With both constituents incompressible and the solid kept in the
box, the mixture flux through the open top integrates to zero: a sponge does not
raise the water level, the water it expels fills the room its body gave up. The
checks are therefore: the solid volume int (1-g) is conserved; the sponge volume
V = int chi(X) dx (chi the body indicator of the label) decreases by the water that
leaves the body, whose rate is the seepage -int g (u_f - u_s) . grad chi_h dx through
the moving body surface (chi_h: chi(X) in the multiplier's space); the consistent flux
through the open top stays zero; and the water through the osculum section is recorded
as the expelled volume.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np
import ufl
from dolfinx import fem, io
from mpi4py import MPI

from geometry.sponge import Markers, SpongeMesh, build_sponge_mesh

from .boundary import BoundaryCondition, BoundarySetup
from .config import Config
from .fibres import FibreMuscle, reference_direction
from .forms import Fields
from .io import atomic_path, write_text, write_timeseries
from .materials import BlendedMaterial, UniformMaterial
from .sneeze_config import SneezeConfig
from .timestepping import SolverError, TimeStepper

MM = 1e-3  # the length unit, m
VOLUME_QUADRATURE_DEGREE = {2: 20, 3: 10}  # 3D: 20 would mean 1771 points per cell and a long JIT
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
        time=dict(t_end=cfg.end_time / units.time, dt=cfg.time.dt / units.time),
        output=dict(interval=cfg.output.interval / units.time),
        fem=dict(degree=degree, quadrature_degree=cfg.fem.quadrature_degree or 2 * degree),
        solver={f.name: getattr(cfg.solver, f.name) for f in dataclasses.fields(cfg.solver)},
    )


def sneeze_boundary(sponge: SpongeMesh, section) -> BoundarySetup:
    """The ``[boundary]`` choices: substrate and walls for both phases, the top for the water."""
    conditions = (
        BoundaryCondition("substrate", "fluid", section.substrate),
        BoundaryCondition("substrate", "solid", section.substrate),
        BoundaryCondition("bath_walls", "fluid", section.bath_walls),
        BoundaryCondition("bath_walls", "solid", section.bath_walls),
        BoundaryCondition("bath_top", "fluid", section.bath_top),
        BoundaryCondition("bath_top", "solid", "free_slip"),
    )
    return BoundarySetup(sponge.facet_tags, sponge.markers.facet_names(), conditions)


class SneezeRun:
    """The configured sneeze: mesh, model, stepper, diagnostics and output."""

    def __init__(self, cfg: SneezeConfig, comm: MPI.Comm = MPI.COMM_WORLD, markers: Markers = Markers()):
        self.cfg = cfg
        self.comm = comm
        self.units = Units(MM, cfg.material.tissue_modulus, cfg.material.water_density)
        self.sponge = build_sponge_mesh(cfg.sponge, comm, markers, size_factor=cfg.mesh.size_factor,
                                        msh_file=cfg.mesh.file or cfg.mesh.save or None,
                                        reuse=bool(cfg.mesh.file))
        msh = self.msh = self.sponge.mesh
        geo, m = cfg.sponge, cfg.material
        self.core = core_config(cfg, self.units)
        self.tissue = lambda X: geo.body_indicator(X, UflSteps)  # noqa: E731
        rho = m.tissue_density / m.water_density
        material = BlendedMaterial(self.tissue,
                                   body=UniformMaterial(m.g0_body, rho * (1 - m.g0_body), 1.0),
                                   bath=UniformMaterial(m.g0_bath, rho * (1 - m.g0_bath), m.bath_stiffness))
        self.fibres = geo.fibres()
        self.muscle = TissueMuscle(msh, self.fibres, cfg.protocol.fibre_width,
                                   sneeze_time_courses(cfg.protocol, self.units.time), self.tissue)
        closed = cfg.boundary.bath_top != "open"  # then mu is defined up to a constant: pin it
        corner = [-0.5 * geo.bath_width] * (geo.dim - 1) + [0.0]
        self.stepper = TimeStepper(self.core, msh, pin_point=corner if closed else None,
                                   boundary=sneeze_boundary(self.sponge, cfg.boundary), material=material,
                                   muscle=self.muscle)
        self._compile_diagnostics()

    # -- diagnostics ----------------------------------------------------------------------
    def _compile_diagnostics(self):
        st, model, msh = self.stepper, self.stepper.model, self.msh
        dx = model.dx
        # volumes: the label map is a bijection of the box (walls to walls), so int f(X) det grad X
        # is exactly int f; only the quadrature of the sharp material fields limits it
        dx_volume = ufl.dx(domain=msh, metadata={"quadrature_degree": VOLUME_QUADRATURE_DEGREE[msh.geometry.dim]})
        markers = self.sponge.markers
        dS = ufl.Measure("dS", domain=msh, subdomain_data=self.sponge.facet_tags)
        ds = ufl.Measure("ds", domain=msh, subdomain_data=self.sponge.facet_tags)
        up = ufl.unit_vector(msh.geometry.dim - 1, msh.geometry.dim)
        n = ufl.FacetNormal(msh)

        state = Fields.of(st.w)
        g = model.porosity(state)
        chi = self.tissue(model.label(state))
        self._state_forms = {
            "sponge_volume": fem.form(chi * dx_volume),
            "solid_volume": fem.form((1 - g) * dx_volume),
            "sponge_solid": fem.form(chi * (1 - g) * dx_volume),
        }
        # fluxes through the osculum section and the top's surface, at the step midpoint
        mid = state.midpoint(Fields.of(st.w_old))
        g_mid = model.porosity(mid)
        self._mid_forms = {
            "osculum_flux": fem.form(ufl.avg(g_mid * ufl.dot(mid.u_f, up)) * dS(markers.osculum)),
            "outflow_flux": fem.form(g_mid * ufl.dot(mid.u_f, n) * ds(markers.bath_top)),
        }
        # seepage out of the body, -int g (u_f - u_s) . grad chi_h with chi_h the body indicator
        # interpolated into the multiplier's space: the discrete constraint then holds for it exactly
        # (int flux . grad chi_h = 0), and its rate is the body's volume rate up to chi - chi_h
        Q = fem.FunctionSpace(msh, ("Lagrange", self.cfg.fem.degree - 1))
        self._body_h = fem.Function(Q)
        self._body_expression = fem.Expression(chi, Q.element.interpolation_points())
        self._seepage = fem.form(-g * ufl.dot(state.u_f - state.u_s, ufl.grad(self._body_h)) * dx)
        # the consistent (variational) flux through the open top: int F . grad q_top, q_top = 1 on
        # the top's nodes and 0 elsewhere, F = g u_f + (1-g) u_s (the surface integral converges at
        # first order only, the constraint being imposed weakly)
        top = fem.Function(Q)
        fdim = msh.topology.dim - 1
        top_dofs = fem.locate_dofs_topological(Q, fdim, self.sponge.facet_tags.find(markers.bath_top))
        top.x.array[top_dofs] = 1.0
        top.x.scatter_forward()
        self._consistent_outflow = fem.form(ufl.dot(g * state.u_f + (1 - g) * state.u_s, ufl.grad(top)) * dx)

    def end_state_rates(self) -> tuple[float, float]:
        """(seepage out of the body, consistent outflow through the top) at the current state,
        nondimensional volume per time."""
        self._body_h.interpolate(self._body_expression)
        return self.stepper.integral(self._seepage), self.stepper.integral(self._consistent_outflow)

    def state_integrals(self) -> dict[str, float]:
        return {k: self.stepper.integral(f) for k, f in self._state_forms.items()}

    def midpoint_fluxes(self) -> dict[str, float]:
        return {k: self.stepper.integral(f) for k, f in self._mid_forms.items()}


def _physical(row: dict, units: Units) -> dict:
    """Nondimensional diagnostics to physical units (volumes in mm^3; in 2D per mm of depth)."""
    volume_mm3 = 1.0  # lengths are in mm already
    momentum = units.density * MM ** 3 * MM / units.time  # kg m/s
    energy = units.stress * MM ** 3  # J
    out = {"t": row["t"] * units.time}
    for key in ("expelled_volume", "outflow_volume", "outflow_surface_volume", "sponge_volume", "solid_volume",
                "sponge_solid", "water_left_sponge"):
        out[key] = row[key] * volume_mm3
    for key in ("M_s", "M_f", "M", "M_s_1", "M_f_1", "M_1", "M_s_2", "M_f_2", "M_2"):
        if key in row:
            out[key] = row[key] * momentum
    out["E"] = row["E"] * energy
    out["dissipation"] = row["dissipation"] * energy / units.time
    out["muscle_power"] = row["muscle_power"] * energy / units.time
    for key in ("osculum_tension", "wall_tension", "newton_iterations", "krylov_iterations"):
        out[key] = row[key]
    return out


UNITS_NOTE = {"t": "s", "expelled_volume": "mm^3 (2D: mm^2, i.e. mm^3 per mm of depth)",
              "outflow_volume": "mm^3 (consistent flux)", "outflow_surface_volume": "mm^3 (surface integral)",
              "sponge_volume": "mm^3", "solid_volume": "mm^3", "sponge_solid": "mm^3",
              "water_left_sponge": "mm^3", "M_s": "kg m/s", "M_f": "kg m/s", "E": "J", "dissipation": "W",
              "muscle_power": "W", "osculum_tension": "tissue modulus", "wall_tension": "tissue modulus"}


@dataclasses.dataclass
class SneezeResult:
    series: dict  # physical units, complete on every rank
    completed: bool
    message: str
    steps: int
    wall_time: float
    files: list


class _Writers:
    """XDMF time series (P1 at the vertices, readable by ParaView) of the fields."""

    def __init__(self, run: SneezeRun, outdir: Path, suffix: str = ""):
        msh = run.msh
        st = run.stepper
        dim = msh.geometry.dim
        self.run = run
        P1v = fem.VectorFunctionSpace(msh, ("Lagrange", 1))
        P1 = fem.FunctionSpace(msh, ("Lagrange", 1))
        self.vectors = {name: fem.Function(P1v, name=name) for name in ("u_f", "u_s", "label_displacement")}
        self.scalars = {name: fem.Function(P1, name=name) for name in ("mu", "g", "activation")}
        f = Fields.of(st.w)
        model = st.model
        points = P1.element.interpolation_points()
        self.expressions = {
            "u_f": fem.Expression(f.u_f, P1v.element.interpolation_points()),
            "u_s": fem.Expression(f.u_s, P1v.element.interpolation_points()),
            "label_displacement": fem.Expression(f.xi, P1v.element.interpolation_points()),
            "mu": fem.Expression(f.lam, points),
            "g": fem.Expression(model.porosity(f), points),
            "activation": fem.Expression(run.muscle.activation(model.label(f)), points),
        }
        self.path = outdir / f"sneeze{suffix}.xdmf"
        self.file = io.XDMFFile(msh.comm, str(self.path), "w")
        self.file.write_mesh(msh)
        # the reference fibre field and its activation weight, once
        fibre_file = io.XDMFFile(msh.comm, str(outdir / "fibres.xdmf"), "w")
        fibre_file.write_mesh(msh)
        a0 = fem.Function(P1v, name="fibre_direction")
        weight = fem.Function(P1, name="fibre_weight")
        coords = P1.tabulate_dof_coordinates()[:, :dim].T * 1.0  # mesh in mm: labels at t = 0
        direction, w = reference_direction(run.fibres, coords, run.cfg.protocol.fibre_width)
        tissue = run.cfg.sponge.body_indicator(coords, NumpySteps)
        a0.x.array[:] = direction.T.reshape(-1)
        weight.x.array[:] = w * tissue
        fibre_file.write_function(a0, 0.0)
        fibre_file.write_function(weight, 0.0)
        fibre_file.close()
        self.fibre_path = outdir / "fibres.xdmf"

    def write(self, t_seconds: float) -> None:
        for name, function in {**self.vectors, **self.scalars}.items():
            function.interpolate(self.expressions[name])
            self.file.write_function(function, t_seconds)

    def close(self):
        self.file.close()


def run_sneeze(cfg: SneezeConfig, outdir: str | Path, comm: MPI.Comm = MPI.COMM_WORLD, progress: bool = True,
               plots: bool = True, restart=None, stop=None, stop_after_steps: int | None = None) -> SneezeResult:
    """Run the sneeze, writing XDMF, timeseries.csv, plots and the resolved config to ``outdir``.

    Checkpoints go to ``outdir`` every ``[output] checkpoint_every`` steps and when the run
    stops early (failure, SIGINT/SIGTERM through ``stop``, or ``stop_after_steps``);
    ``restart`` continues from the checkpoint in that directory (its XDMF frames then go to
    ``sneeze_restart_<step>.xdmf``). A checkpoint also renews the kept Jacobian, so that a
    restarted run repeats the uninterrupted one exactly.
    """
    from .checkpoint import check_same_config, read_meta, restore_checkpoint, write_checkpoint
    from .config import dumps_toml
    from .progress import ProgressLine

    start = time.perf_counter()
    outdir = Path(outdir)
    root = comm.rank == 0
    config_text = dumps_toml(cfg)
    meta = read_meta(restart, comm) if restart is not None else None
    if meta is not None:
        check_same_config(meta, cfg, restart)
    if root:
        outdir.mkdir(parents=True, exist_ok=True)
        write_text(outdir / "config.toml", config_text)
    run = SneezeRun(cfg, comm)
    st, units = run.stepper, run.units
    dt = st.cfg.time.dt
    steps = int(round(cfg.end_time / cfg.time.dt))
    every = int(round(cfg.output.interval / cfg.time.dt))
    totals = dict(expelled_volume=0.0, outflow_volume=0.0, outflow_surface_volume=0.0, water_left_sponge=0.0)
    rows = []
    krylov = newton = 0
    if meta is not None:
        restore_checkpoint(restart, st, meta)
        rows[:] = meta["driver"]["rows"]
        totals.update(meta["driver"]["totals"])
    writers = _Writers(run, outdir, suffix=f"_restart_{st.step_index}" if meta is not None else "")

    def checkpoint():
        where = write_checkpoint(outdir, st, config_text, {}, dict(rows=rows, totals=totals))
        st.renew_jacobian()
        return where

    def record():
        row = dict(st.diagnostics())
        row.update(run.state_integrals())
        row.update(totals, osculum_tension=run.muscle.tension("osculum", st.t),
                   wall_tension=run.muscle.tension("wall", st.t), newton_iterations=newton, krylov_iterations=krylov)
        rows.append(_physical(row, units))
        writers.write(st.t * units.time)
        if root:  # flushed every output step, atomically
            write_timeseries(outdir, {k: np.array([r[k] for r in rows]) for k in rows[0]})

    dofs = st.W.dofmap.index_map.size_global * st.W.dofmap.index_map_bs
    cells = comm.allreduce(run.msh.topology.index_map(run.msh.topology.dim).size_local, op=MPI.SUM)
    if root and progress:
        print(f"sneeze: {cfg.sponge.dim}D, {cells} cells, {dofs} unknowns, {steps} steps of {cfg.time.dt:g} s "
              f"on {comm.size} rank(s); time unit {units.time:.3g} s", flush=True)
    if meta is None:
        record()
    else:
        writers.write(st.t * units.time)
    snapshot_steps = _snapshot_steps(cfg) if plots and cfg.sponge.dim == 2 else set()
    snapshots = []
    rates = run.end_state_rates()
    line = ProgressLine("sneeze", cfg.end_time, every=5.0, enabled=progress and root)
    completed, message = True, "completed"
    taken = 0
    for n in range(st.step_index + 1, steps + 1):
        try:
            report = st.step()
        except SolverError as err:
            where = checkpoint()
            completed, message = False, (f"stopped at t = {st.t * units.time:.4g} s (step {n}): {err}; "
                                         f"outputs up to t = {rows[-1]['t']:.4g} s kept; checkpoint of the last "
                                         f"good state in {where}")
            break
        taken += 1
        rates, rates_old = run.end_state_rates(), rates
        # trapezoid rule: the constraint holds at the step ends
        totals["water_left_sponge"] += 0.5 * dt * (rates[0] + rates_old[0])
        totals["outflow_volume"] += 0.5 * dt * (rates[1] + rates_old[1])
        flux = run.midpoint_fluxes()
        totals["expelled_volume"] += dt * flux["osculum_flux"]
        totals["outflow_surface_volume"] += dt * flux["outflow_flux"]
        newton, krylov = report.iterations, report.linear_iterations
        if n % every == 0 or n == steps:
            record()
        if n in snapshot_steps:
            snapshots += snapshot_plots(run, outdir)
        t_s = st.t * units.time
        line.update(t_s, f"step {n}/{steps}, dt {cfg.time.dt:g} s, {sneeze_phase(cfg.protocol, t_s)}, "
                         f"Newton {report.iterations}, Krylov {report.linear_iterations}, "
                         f"Jacobians {st.jacobian_updates}")
        signalled = stop is not None and stop.requested(comm)
        if n < steps and (signalled or (stop_after_steps is not None and taken >= stop_after_steps)):
            where = checkpoint()
            completed, message = False, (f"interrupted at t = {t_s:.4g} s (step {n}); checkpoint in {where}; "
                                         f"resume with: porodolfinx sneeze CONFIG.toml --restart {outdir}")
            break
        if cfg.output.checkpoint_every and n % cfg.output.checkpoint_every == 0:
            checkpoint()
    writers.close()
    series = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    files = [outdir / "timeseries.csv", writers.path, writers.fibre_path, outdir / "config.toml"]
    if root:
        write_text(outdir / "units.json", json.dumps(UNITS_NOTE, indent=1) + "\n")
        files.append(outdir / "units.json")
        if plots:
            files += plot_sneeze(series, outdir, cfg)
    files += snapshots
    wall = time.perf_counter() - start
    line.update(st.t * units.time, f"{message}, wall time {wall:.1f} s", force=True)
    return SneezeResult(series, completed, message, st.step_index, wall, files)


def _snapshot_steps(cfg: SneezeConfig) -> set[int]:
    """Steps at the middle of the first ``snapshots`` phases of the protocol that the run reaches."""
    p = cfg.protocol
    durations = [p.osculum_contraction_s, p.inflation_s, p.canal_contraction_s, p.recovery_s]
    starts = np.concatenate([[0.0], np.cumsum(durations)[:-1]])
    times = [start + 0.5 * length for start, length in zip(starts, durations)][:cfg.output.snapshots]
    steps = int(round(cfg.end_time / cfg.time.dt))
    return {max(1, int(round(t / cfg.time.dt))) for t in times if t <= cfg.end_time} & set(range(1, steps + 1))


def plot_sneeze(series: dict, outdir: Path, cfg: SneezeConfig) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = series["t"]
    fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    axes[0].plot(t, series["expelled_volume"], label="through the osculum")
    axes[0].plot(t, series["water_left_sponge"], "--", label="left the body (seepage flux)")
    axes[0].plot(t, series["sponge_volume"][0] - series["sponge_volume"], ":", label="decrease of sponge volume")
    axes[0].set_ylabel("water volume [mm^3]")
    axes[0].legend()
    axes[1].plot(t, series["sponge_volume"])
    axes[1].set_ylabel("sponge volume [mm^3]")
    axes[2].plot(t, series["osculum_tension"], label="osculum fibres")
    axes[2].plot(t, series["wall_tension"], label="wall fibres")
    axes[2].set_ylabel("tension / E")
    axes[2].set_xlabel("t [s]")
    axes[2].legend()
    unit = "mm^2 (per mm depth)" if cfg.sponge.dim == 2 else "mm^3"
    fig.suptitle(f"sponge sneeze, {cfg.sponge.dim}D (volumes in {unit})")
    fig.tight_layout()
    path = outdir / "sneeze_volumes.png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return [path]


def snapshot_plots(run: SneezeRun, outdir: Path) -> list[Path]:
    """The current water speed and direction (2D), gathered on rank 0 (collective)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.tri as mtri

    st = run.stepper
    P1v = fem.VectorFunctionSpace(run.msh, ("Lagrange", 1))
    u = fem.Function(P1v)
    u.interpolate(fem.Expression(Fields.of(st.w).u_f, P1v.element.interpolation_points()))
    owned = P1v.dofmap.index_map.size_local
    xy = P1v.tabulate_dof_coordinates()[:owned, :2]
    values = u.x.array.reshape(-1, 2)[:owned]
    xy_all, v_all = run.comm.gather(xy, root=0), run.comm.gather(values, root=0)
    if run.comm.rank != 0:
        return []
    xy, values = np.concatenate(xy_all), np.concatenate(v_all)
    speed = np.linalg.norm(values, axis=1) * run.units.length / run.units.time * 1e6  # um/s
    tri = mtri.Triangulation(xy[:, 0], xy[:, 1])
    fig, ax = plt.subplots(figsize=(7, 6))
    shade = ax.tricontourf(tri, speed, levels=30, cmap="viridis")
    fig.colorbar(shade, ax=ax, label="water speed [um/s]")
    gx, gy = np.meshgrid(np.linspace(xy[:, 0].min(), xy[:, 0].max(), 90),
                         np.linspace(xy[:, 1].min(), xy[:, 1].max(), 75))
    ux = mtri.LinearTriInterpolator(tri, values[:, 0])(gx, gy)
    uy = mtri.LinearTriInterpolator(tri, values[:, 1])(gx, gy)
    if np.ma.filled(np.hypot(ux, uy), 0.0).max() > 0:
        ax.streamplot(gx, gy, np.ma.filled(ux, 0.0), np.ma.filled(uy, 0.0), color="w", density=1.2, linewidth=0.6,
                      arrowsize=0.7)
    geo = run.cfg.sponge
    w, a, h = 0.5 * geo.body_width, geo.atrium_half_width, geo.body_height
    ax.plot([-w, -w, -a, -a], [0, h, h, geo.base_thickness], "r-", lw=1)
    ax.plot([w, w, a, a], [0, h, h, geo.base_thickness], "r-", lw=1)
    ax.plot([-a, a], [geo.base_thickness] * 2, "r-", lw=1)
    ax.set_xlim(xy[:, 0].min(), xy[:, 0].max())
    ax.set_ylim(xy[:, 1].min(), xy[:, 1].max())
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    t_s = st.t * run.units.time
    ax.set_title(f"water flow at t = {t_s:.0f} s ({sneeze_phase(run.cfg.protocol, t_s)})")
    path = outdir / f"flow_t{t_s:07.1f}s.png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return [path]

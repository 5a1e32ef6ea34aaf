"""The FEniCSx solver on the periodic interval [-L, L): the paper's 1D setting.

Reads the same configuration as the reduced solver and returns the same outputs
(profiles at the mesh vertices, which are the reduced solver's grid points, and the
shared time series), so the two can be compared directly. The same driver runs a
periodic strip (2D) or slab (3D) with data independent of the transverse coordinates,
the dimension check of the one code path: its profiles are taken along the x axis and
its integrals are per unit transverse area.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from dolfinx import mesh
from mpi4py import MPI

from .config import Config
from .initial import initial_labels
from .io import write_timeseries
from .output1d import Solution1D
from .progress import ProgressLine
from .reduced1d import output_times
from .timestepping import SolverError, TimeStepper, adaptive_advance, step_counts


@dataclasses.dataclass
class FemSolution1D(Solution1D):
    """Outputs of a 1D FEniCSx run, with the velocities (complete on rank 0)."""

    u_s: np.ndarray = None
    u_f: np.ndarray = None

    @property
    def extra_profiles(self) -> dict[str, np.ndarray]:
        return dict(u_s=self.u_s, u_f=self.u_f)


class VertexSampler:
    """Values of the fields at the mesh vertices on the x axis, gathered and sorted on rank 0.

    A Lagrange field's vertex values are its dofs there, read straight from the state
    array through the sub-space dof maps (collapsing the MPC state segfaults under MPI).
    In 2D/3D the line sampled is the one through the origin (y = z = 0).
    """

    def __init__(self, stepper: TimeStepper, L: float, h: float):
        self.stepper = stepper
        W = stepper.W
        owned_W = W.dofmap.index_map.size_local * W.dofmap.index_map_bs
        self.indices, self.order = {}, {}
        for field in range(len(stepper.collapsed)):
            sub = W.sub(field)
            space, dofs = (sub.sub(0) if sub.num_sub_spaces else sub).collapse()
            coords = space.tabulate_dof_coordinates()
            x = coords[:, 0]
            dofs = np.asarray(dofs)
            at_vertex = np.isclose((x + L) / h, np.round((x + L) / h), rtol=0, atol=1e-8)
            on_axis = np.all(np.isclose(coords[:, 1:], 0.0, atol=1e-12), axis=1)
            keep = at_vertex & on_axis & (x < L - 1e-9 * L) & (dofs < owned_W)  # x = L: image of x = -L
            self.indices[field] = dofs[keep]
            gathered = stepper.comm.gather(x[keep], root=0)
            if stepper.comm.rank == 0:
                x_all = np.concatenate(gathered)
                self.order[field] = np.argsort(x_all)
                self.x = x_all[self.order[field]]

    def __call__(self, field: int) -> np.ndarray | None:
        gathered = self.stepper.comm.gather(self.stepper.w.x.array[self.indices[field]], root=0)
        if self.stepper.comm.rank == 0:
            return np.concatenate(gathered)[self.order[field]]
        return None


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


def interval_stepper(cfg: Config, comm: MPI.Comm = MPI.COMM_WORLD) -> TimeStepper:
    """A :class:`TimeStepper` on the periodic box (an interval in 1D), with the configured initial state.

    The initial label displacement depends on x only: xi = (xi_1(x), 0, ...).
    """
    dim = cfg.domain.dim
    msh = periodic_box_mesh(cfg, comm)
    stepper = TimeStepper(cfg, msh, [periodic_box_map(cfg)], pin_point=interior_pin_point(cfg))
    if cfg.initial.kind != "rest":
        def vector(values):
            return np.vstack([values] + [np.zeros_like(values)] * (dim - 1))

        stepper.set_initial(0, lambda x: vector(initial_labels(cfg, x[0])[0]))
        stepper.set_initial(1, lambda x: vector(initial_labels(cfg, x[0])[1]))
    return stepper


PROFILE_FIELDS = ((0, "xi"), (1, "phi"), (3, "u_s"), (2, "u_f"))


def solve_interval(cfg: Config, comm: MPI.Comm = MPI.COMM_WORLD, progress: bool = True, outdir=None,
                   restart=None, stop=None, stop_after_steps: int | None = None) -> FemSolution1D:
    """Run the FEniCSx interval mode for ``cfg``; on rank 0 the result holds every output.

    ``outdir``: where checkpoints go (every ``[output] checkpoint_every`` steps, and with the
    last good state when the run stops early) and where ``timeseries.csv`` is rewritten at
    every output time, so that a killed run keeps its time series; ``restart``: a directory with a
    checkpoint to continue from; ``stop``: a :class:`porodolfinx.checkpoint.StopRequest`
    (SIGINT/SIGTERM); ``stop_after_steps``: stop as if signalled after that many steps.
    """
    from .checkpoint import check_same_config, read_meta, restore_checkpoint, write_checkpoint
    from .config import dumps_toml

    steps, every = step_counts(cfg)
    config_text = dumps_toml(cfg)
    stepper = interval_stepper(cfg, comm)
    sampler = VertexSampler(stepper, cfg.domain.L, 2 * cfg.domain.L / cfg.domain.cells)
    root = comm.rank == 0
    rows, profiles = [], {name: [] for _, name in PROFILE_FIELDS}
    acc = dict(work_dissipated=0.0, work_muscle=0.0, newton_total=0, dt=cfg.time.dt, rejected=0)

    def record(newton_its: int, dt: float, rejected_steps: int = 0):
        row = stepper.diagnostics()
        row.update(work_dissipated=acc["work_dissipated"], work_muscle=acc["work_muscle"],
                   newton_iterations=newton_its, dt=dt, rejected_steps=rejected_steps)
        rows.append(row)
        for i, name in PROFILE_FIELDS:
            values = sampler(i)
            if root:
                profiles[name].append(values)
        if outdir is not None and root:
            write_timeseries(outdir, _timeseries(rows, cfg))

    def checkpoint():
        if outdir is None:
            return None
        arrays = {name: np.array(values) for name, values in profiles.items()} if root else {}
        return write_checkpoint(outdir, stepper, config_text, arrays, dict(rows=rows, acc=acc))

    if restart is not None:
        meta = read_meta(restart, comm)
        check_same_config(meta, cfg, restart, may_differ=(("time", "t_end"),))
        arrays = restore_checkpoint(restart, stepper, meta)
        rows[:] = meta["driver"]["rows"]
        acc.update(meta["driver"]["acc"])
        if root:
            profiles.update({name: list(arrays[name]) for name in profiles})
    else:
        record(0, cfg.time.dt)
    line = ProgressLine(f"run {cfg.model.kind}", cfg.time.t_end, enabled=progress and root)
    completed, message = True, "completed"
    taken = 0

    def stop_now() -> bool:
        signalled = stop is not None and stop.requested(comm)
        return signalled or (stop_after_steps is not None and taken >= stop_after_steps)

    def stopped_early(reason: str) -> str:
        where = checkpoint()
        kept = f"outputs up to t = {rows[-1]['t']:.6g} kept"
        if where is not None:
            kept += f"; checkpoint of t = {stepper.t:.6g} in {where}"
        return f"{reason}; {kept}"

    interrupted = False
    if cfg.time.adaptive:
        for target in output_times(cfg.time.t_end, cfg.output.interval)[1:]:
            if target <= stepper.t + 1e-12 * max(1.0, target):
                continue  # reached before the restart
            while stepper.t < target - 1e-12 * max(1.0, target):
                limit = target - stepper.t
                try:
                    step = adaptive_advance(stepper, acc["dt"], limit)
                except SolverError as err:
                    completed = False
                    message = stopped_early(f"stopped at t = {stepper.t:.6g}: {err}")
                    break
                if step.dt >= limit * (1 - 1e-12):
                    stepper.t = target  # land exactly on the output time; keep the proposed dt
                else:
                    acc["dt"] = step.dt_next
                acc["rejected"] += step.rejected
                acc["newton_total"] += step.newton_iterations
                acc["work_dissipated"] += step.work_dissipated
                acc["work_muscle"] += step.work_muscle
                taken += 1
                line.update(stepper.t, f"adaptive dt {step.dt:.3g}, Newton {step.newton_iterations}, "
                                       f"{acc['rejected']} rejected")
            if not completed:
                break
            record(step.newton_iterations, step.dt, acc["rejected"])
            if stop_now():
                interrupted = True
                break
            if cfg.output.checkpoint_every:
                checkpoint()
    else:
        for n in range(stepper.step_index + 1, steps + 1):
            try:
                report = stepper.step()
            except SolverError as err:
                completed = False
                message = stopped_early(f"stopped at t = {stepper.t:.6g} (step {n}): {err}")
                break
            taken += 1
            acc["newton_total"] += report.iterations
            dissipation, power = stepper.midpoint_rates()
            acc["work_dissipated"] += cfg.time.dt * dissipation
            acc["work_muscle"] += cfg.time.dt * power
            if n % every == 0 or n == steps:
                record(report.iterations, cfg.time.dt)
            line.update(stepper.t, f"step {n}/{steps}, dt {cfg.time.dt:.3g}, Newton {report.iterations} "
                                   f"(|F| {report.residual:.1e}), Krylov {report.linear_iterations}")
            if n < steps and stop_now():
                interrupted = True
                break
            if cfg.output.checkpoint_every and n % cfg.output.checkpoint_every == 0:
                checkpoint()
    if interrupted:
        completed = False
        message = stopped_early(f"interrupted at t = {stepper.t:.6g} (step {stepper.step_index})")
        if outdir is not None:
            message += f"; resume with: porodolfinx run CONFIG.toml --restart {outdir}"
    line.update(stepper.t, f"{message}, {acc['newton_total']} Newton iterations", force=True)
    series = _timeseries(rows, cfg)
    arrays = {name: np.array(values) if root else None for name, values in profiles.items()}
    return FemSolution1D(x=sampler.x if root else None, t=series["t"], timeseries=series, completed=completed,
                         message=message, steps=stepper.step_index, **arrays)


def _timeseries(rows: list[dict], cfg: Config) -> dict[str, np.ndarray]:
    """The recorded rows as arrays; integrals per unit transverse area; derived columns."""
    series = {key: np.array([r[key] for r in rows]) for key in rows[0]}
    area = cfg.domain.width ** (cfg.domain.dim - 1)
    for key in series:
        if key.startswith(("M", "E", "dissipation", "muscle_power", "work_")):
            series[key] = series[key] / area
    series["energy_residual"] = series["E"] - series["E"][0] + series["work_dissipated"] - series["work_muscle"]
    if "D_min" in series:
        series["D_mean"] = 0.5 * (series["D_min"] + series["D_max"])
    return series

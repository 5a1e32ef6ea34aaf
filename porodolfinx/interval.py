"""The FEniCSx solver on the periodic interval [-L, L): the paper's 1D setting.

Reads the same configuration as the reduced solver and returns the same outputs
(profiles at the mesh vertices, which are the reduced solver's grid points, and the
shared time series), so the two can be compared directly.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from dolfinx import fem, mesh
from mpi4py import MPI

from .config import Config
from .progress import ProgressLine
from .timestepping import SolverError, TimeStepper, step_counts


@dataclasses.dataclass
class FemSolution1D:
    """Outputs of a 1D FEniCSx run (complete on rank 0; arrays (len(t), len(x)))."""

    x: np.ndarray
    t: np.ndarray
    xi: np.ndarray
    phi: np.ndarray
    u_s: np.ndarray
    u_f: np.ndarray
    timeseries: dict[str, np.ndarray]
    completed: bool
    message: str
    steps: int

    @property
    def extra_profiles(self) -> dict[str, np.ndarray]:
        return dict(u_s=self.u_s, u_f=self.u_f)


class VertexSampler:
    """Values of the fields at the mesh vertices, gathered and sorted on rank 0.

    A Lagrange field's vertex values are its dofs there, read straight from the state
    array through the sub-space dof maps (collapsing the MPC state segfaults under MPI).
    """

    def __init__(self, stepper: TimeStepper, L: float, h: float):
        self.stepper = stepper
        W = stepper.W
        owned_W = W.dofmap.index_map.size_local * W.dofmap.index_map_bs
        self.indices, self.order = {}, {}
        for field in range(len(stepper.collapsed)):
            sub = W.sub(field)
            space, dofs = (sub.sub(0) if sub.num_sub_spaces else sub).collapse()
            x = space.tabulate_dof_coordinates()[:, 0]
            dofs = np.asarray(dofs)
            at_vertex = np.isclose((x + L) / h, np.round((x + L) / h), rtol=0, atol=1e-8)
            keep = at_vertex & (x < L - 1e-9 * L) & (dofs < owned_W)  # x = L is the image of x = -L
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


def interval_stepper(cfg: Config, comm: MPI.Comm = MPI.COMM_WORLD) -> TimeStepper:
    """A :class:`TimeStepper` on the periodic interval, with the configured initial state."""
    L, n = cfg.domain.L, cfg.domain.cells
    msh = mesh.create_interval(comm, n, [-L, L])

    def slave(x):
        return np.isclose(x[0], L)

    def master(x):
        out = x.copy()
        out[0] = x[0] - 2 * L
        return out

    stepper = TimeStepper(cfg, msh, [(slave, master)], pin_point=[0.0])
    ic, g0 = cfg.initial, cfg.model.g0
    if ic.kind != "rest":
        if ic.kind == "gaussian":
            def xi0(x):
                return ic.amplitude * np.exp(-(x[:1] / ic.width) ** 2)
        else:
            def xi0(x):
                return ic.amplitude * np.cos(np.pi * ic.mode * x[:1] / L)
        stepper.set_initial(0, xi0)
        if cfg.model.kind == "doubly_incompressible":  # (1-g0) X + g0 Y = x at t = 0
            stepper.set_initial(1, lambda x: -(1 - g0) / g0 * xi0(x))
    return stepper


def solve_interval(cfg: Config, comm: MPI.Comm = MPI.COMM_WORLD, progress: bool = True) -> FemSolution1D:
    """Run the FEniCSx interval mode for ``cfg``; on rank 0 the result holds every output."""
    steps, every = step_counts(cfg)
    stepper = interval_stepper(cfg, comm)
    sampler = VertexSampler(stepper, cfg.domain.L, 2 * cfg.domain.L / cfg.domain.cells)
    root = comm.rank == 0
    rows, profiles = [], {name: [] for name in ("xi", "phi", "u_s", "u_f")}
    work_dissipated = work_muscle = 0.0
    newton_total = 0

    def record(newton_its: int):
        row = stepper.diagnostics()
        row.update(work_dissipated=work_dissipated, work_muscle=work_muscle, newton_iterations=newton_its)
        rows.append(row)
        for i, name in ((0, "xi"), (1, "phi"), (3, "u_s"), (2, "u_f")):
            values = sampler(i)
            if root:
                profiles[name].append(values)

    record(0)
    line = ProgressLine(f"run {cfg.model.kind}", cfg.time.t_end, enabled=progress and root)
    completed, message = True, "completed"
    for n in range(1, steps + 1):
        try:
            report = stepper.step()
        except SolverError as err:
            completed = False
            message = f"stopped at t = {stepper.t:.6g} (step {n}): {err}; outputs up to t = {rows[-1]['t']:.6g} kept"
            break
        newton_total += report.iterations
        dissipation, power = stepper.midpoint_rates()
        work_dissipated += cfg.time.dt * dissipation
        work_muscle += cfg.time.dt * power
        if n % every == 0 or n == steps:
            record(report.iterations)
        line.update(stepper.t, f"step {n}/{steps}, dt {cfg.time.dt:.3g}, Newton {report.iterations} "
                               f"(|F| {report.residual:.1e})")
    line.update(stepper.t, f"{message}, {newton_total} Newton iterations", force=True)
    series = {key: np.array([r[key] for r in rows]) for key in rows[0]}
    series["energy_residual"] = series["E"] - series["E"][0] + series["work_dissipated"] - series["work_muscle"]
    if "D_min" in series:
        series["D_mean"] = 0.5 * (series["D_min"] + series["D_max"])
    arrays = {name: np.array(values) if root else None for name, values in profiles.items()}
    return FemSolution1D(x=sampler.x if root else None, t=series["t"], timeseries=series, completed=completed,
                         message=message, steps=stepper.step_index, **arrays)

"""The one simulation driver: runs any :class:`porodolfinx.scenario.Scenario`.

It owns, for every scenario: the loop of fixed or adaptive steps over the scenario's
:class:`porodolfinx.timestepping.TimeStepper`, the output times, the time series
(``timeseries.csv``, rewritten atomically at every output), the exports (XDMF frames,
profiles, pictures), checkpoints and ``--restart``, SIGINT/SIGTERM (through a
:class:`porodolfinx.checkpoint.StopRequest`), failures (the run stops with the reason, keeps
its outputs and checkpoints the last good state) and the progress line.

Faults at its edges are refused before anything is written: a restart directory whose
checkpoint is missing, partial, damaged or of another state layout
(:class:`porodolfinx.checkpoint.CheckpointError`), an output directory that cannot be
written (:class:`OutputError`); both are :class:`porodolfinx.config.ConfigError` s, so the
CLI exits with status 2.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

from mpi4py import MPI

from .blas import reference_blas_note
from .checkpoint import check_same_config, read_meta, restore_checkpoint, write_checkpoint
from .config import ConfigError
from .diagnostics import StepIntegrals
from .io import RESOLVED_CONFIG, TIMESERIES, write_text, write_timeseries
from .progress import ProgressLine
from .reduced1d import output_times
from .newton import StepInterrupted
from .timestepping import SolverError, adaptive_advance, fixed_advance

UNITS = "units.json"


class OutputError(ConfigError):
    """The output directory cannot be written."""


@dataclasses.dataclass
class RunResult:
    """What a run returns on every rank: the time series (output units), whether it completed
    (else ``message`` says why it stopped), the steps taken in all, the files written (rank 0's
    list), the stepper and exports (for what a caller evaluates afterwards), the Newton
    iterations of every step this run took (``newton_per_step``; an adaptive step counts its full
    and two half steps) and timings: ``seconds`` of set-up (mesh, forms), steps and outputs, and
    ``step_seconds``, one dict per step taken (``wall``, and of it ``assembly`` of matrices,
    ``residual`` assembly and ``linear`` solves, on this rank), so that a step's cost after the first (the first Jacobian and preconditioner set-up
    amortised over a long run) is read apart."""

    series: dict
    completed: bool
    message: str
    steps: int
    wall_time: float
    files: list
    stepper: object
    exports: list
    seconds: dict
    newton_iterations: int
    newton_per_step: list
    step_seconds: list


def prepare_output(outdir: Path, comm: MPI.Comm, config_text: str) -> None:
    """Create ``outdir`` and write the resolved configuration there, or raise :class:`OutputError`."""
    error = None
    if comm.rank == 0:
        try:
            outdir.mkdir(parents=True, exist_ok=True)
            write_text(outdir / RESOLVED_CONFIG, config_text)
        except OSError as err:
            error = f"--output {outdir}: cannot write there ({err.strerror or err})"
    error = comm.bcast(error, root=0)
    if error:
        raise OutputError(error)


class Driver:
    """Runs ``scenario`` on ``comm``.

    ``outdir``: where the time series, exports, checkpoints and config.toml go (None: nowhere,
    the results are only returned); ``restart``: a directory whose checkpoint the run
    continues; ``stop``: a :class:`porodolfinx.checkpoint.StopRequest`; ``stop_after_steps``:
    stop as if signalled after that many steps (tests).
    """

    def __init__(self, scenario, comm: MPI.Comm = MPI.COMM_WORLD, outdir=None, progress: bool = True,
                 restart=None, stop=None, stop_after_steps: int | None = None):
        self.scenario = scenario
        self.comm = comm
        self.outdir = Path(outdir) if outdir is not None else None
        self.progress = progress
        self.restart = restart
        self.stop = stop
        self.stop_after_steps = stop_after_steps
        self.root = comm.rank == 0
        self.stepper = None
        self.rows: list[dict] = []
        self.counters = dict(newton_total=0, dt=0.0, rejected=0)
        self.seconds = dict(setup=0.0, steps=0.0, outputs=0.0)
        self.newton_per_step: list[int] = []
        self.step_seconds: list[dict] = []

    # -- set-up ------------------------------------------------------------------------
    def _say(self, text: str) -> None:
        if self.progress and self.root:
            print(f"{self.scenario.label}: {text}", flush=True)

    def _set_up(self, schedule, config_text: str):
        sc = self.scenario
        meta = None
        if self.restart is not None:  # refuse a bad checkpoint before anything is written
            meta = read_meta(self.restart, self.comm)
            check_same_config(meta, config_text, self.restart, may_differ=sc.restart_may_differ)
        if self.outdir is not None:
            prepare_output(self.outdir, self.comm, config_text)
        start = time.perf_counter()
        self._say("building the mesh and compiling the forms")
        sc.say = self._say
        self.stepper = sc.build(self.comm)
        note = reference_blas_note(self.stepper.cfg.solver.linear_solver)
        if note:
            self._say(note)
        self.integrals = StepIntegrals(sc.step_integrals())
        self.values = sc.state_values()
        self.exports = sc.exports(self.outdir)
        self.counters["dt"] = schedule.dt
        if meta is not None:
            arrays = restore_checkpoint(self.restart, self.stepper, meta)
            saved = meta["driver"]
            self.rows[:] = saved["rows"]
            self.integrals.totals.update(saved["totals"])
            self.integrals.ends = saved.get("ends") or {}
            self.counters.update(saved["counters"])
            for export in self.exports:
                export.restore(arrays)
        self.seconds["setup"] = time.perf_counter() - start
        return meta is not None

    def _header(self, schedule) -> str:
        st = self.stepper
        msh = st.msh
        cells = self.comm.allreduce(msh.topology.index_map(msh.topology.dim).size_local, op=MPI.SUM)
        unknowns = st.W.dofmap.index_map.size_global * st.W.dofmap.index_map_bs
        steps = "adaptive steps" if schedule.adaptive else f"{schedule.steps} steps of {schedule.format_time(schedule.dt)}"
        about = self.scenario.describe()
        return (f"{about + ', ' if about else ''}{cells} cells, {unknowns} unknowns, {steps} on {self.comm.size} "
                f"rank(s); set up in {self.seconds['setup']:.1f} s")

    # -- outputs -----------------------------------------------------------------------
    def _record(self, newton: int, krylov: int, dt: float, rejected: int) -> None:
        start = time.perf_counter()
        st = self.stepper
        row = dict(st.diagnostics())
        row.update({v.name: v.value(st) for v in self.values})
        row.update(self.integrals.totals)
        self.integrals.output_taken()
        row.update(newton_iterations=newton, krylov_iterations=krylov, dt=dt, rejected_steps=rejected)
        self.rows.append(row)
        for export in self.exports:
            export.at_output(self)
        if self.outdir is not None and self.root:  # flushed at every output, atomically
            write_timeseries(self.outdir, self.scenario.series(self.rows))
        self.seconds["outputs"] += time.perf_counter() - start

    def _checkpoint(self, renew: bool = True):
        """Write the checkpoint of the current (completed) step. ``renew``: renew the kept Jacobian,
        so that a run restarted from it repeats the uninterrupted one exactly (the checkpoints of
        ``checkpoint_every`` and of a stop); the wall-time checkpoints leave it, so that a run does
        not depend on when they fell (a restart from one repeats the run to Newton's tolerance, and
        exactly without a kept Jacobian)."""
        if self.outdir is None:
            return None
        arrays = {}
        for export in self.exports:
            arrays.update(export.checkpoint_arrays())
        saved = dict(rows=self.rows, totals=self.integrals.totals, counters=self.counters, ends=self.integrals.ends)
        where = write_checkpoint(self.outdir, self.stepper, self.config_text, arrays, saved)
        if renew:
            self.stepper.renew_jacobian()
        self._last_checkpoint = time.perf_counter()
        return where

    def _checkpoint_by_wall_time(self, n: int) -> None:
        """The checkpoint every ``checkpoint_seconds`` of wall time (rank 0's clock decides)."""
        every = self.schedule.checkpoint_seconds
        if not every or self.outdir is None:
            return
        due = self.comm.bcast(time.perf_counter() - self._last_checkpoint >= every if self.root else None, root=0)
        if due:
            where = self._checkpoint(renew=False)
            self._say(f"checkpoint of t = {self.schedule.format_time(self.stepper.t)} (step {n}) in {where}, "
                      f"every {every / 60:g} min of wall time")

    def _stopped_early(self, reason: str) -> str:
        fmt = self.schedule.format_time
        where = self._checkpoint()
        kept = f"outputs up to t = {fmt(self.rows[-1]['t'])} kept"
        if where is not None:
            kept += f"; checkpoint of t = {fmt(self.stepper.t)} in {where}"
        return f"{reason}; {kept}"

    def _stop_requested(self, taken: int) -> bool:
        signalled = self.stop is not None and self.stop.requested(self.comm)
        return signalled or (self.stop_after_steps is not None and taken >= self.stop_after_steps)

    # -- the run -----------------------------------------------------------------------
    def run(self) -> RunResult:
        start = time.perf_counter()
        sc = self.scenario
        self.schedule = schedule = sc.schedule()
        self.config_text = sc.config_text()
        resumed = self._set_up(schedule, self.config_text)
        self._last_checkpoint = time.perf_counter()
        self.abandoned_step = None  # the step a stop request interrupted, if any
        if self.stop is not None:  # a stop request abandons the step in progress (collective check)
            self.stepper.set_interrupt(lambda: self.stop.requested(self.comm))
        for export in self.exports:
            export.start(self, resumed)
        if not resumed:
            self._record(0, 0, schedule.dt, 0)
        self._say(self._header(schedule))
        line = ProgressLine(sc.label, schedule.t_end * schedule.time_unit, every=5.0,
                            enabled=self.progress and self.root)
        loop = self._adaptive_steps if schedule.adaptive else self._fixed_steps
        completed, message, interrupted = loop(line)
        if self.stop is not None:
            self.stepper.set_interrupt(None)
        if interrupted:
            completed = False
            reason = f"interrupted at t = {schedule.format_time(self.stepper.t)} (step {self.stepper.step_index})"
            if self.stop is not None and self.stop.signal is not None:
                reason += f" by {self.stop.name}"
            if self.abandoned_step is not None:
                reason += f" during step {self.abandoned_step}, that step abandoned"
            message = self._stopped_early(reason)
            if self.outdir is not None:
                message += f"; resume with: porodolfinx {sc.command} CONFIG.toml --restart {self.outdir}"
        files = []
        for export in self.exports:
            files += export.close()
        series = sc.series(self.rows)
        if self.outdir is not None and self.root:
            files += [self.outdir / TIMESERIES, self.outdir / RESOLVED_CONFIG]
            units = {c.name: c.unit for c in (sc.columns() or []) if c.unit}
            if units:
                write_text(self.outdir / UNITS, json.dumps(units, indent=1) + "\n")
                files.append(self.outdir / UNITS)
            files += sc.finish(self.outdir, series)
        wall = time.perf_counter() - start
        line.update(self.stepper.t * schedule.time_unit,
                    f"{message}, {self.counters['newton_total']} Newton iterations, wall time {wall:.1f} s", force=True)
        return RunResult(series=series, completed=completed, message=message, steps=self.stepper.step_index,
                         wall_time=wall, files=files, stepper=self.stepper, exports=self.exports,
                         seconds=dict(self.seconds), newton_iterations=self.counters["newton_total"],
                         newton_per_step=self.newton_per_step, step_seconds=self.step_seconds)

    def _progress(self, line, text: str) -> None:
        note = self.scenario.progress_note(self.stepper.t)
        line.update(self.stepper.t * self.schedule.time_unit, text + (f", {note}" if note else ""))

    def _step_timed(self, start: float, before: dict) -> None:
        """Count a step that began at ``start`` with the stepper's timers at ``before``."""
        wall = time.perf_counter() - start
        self.seconds["steps"] += wall
        self.step_seconds.append(dict(wall=wall, **{key: self.stepper.seconds[key] - before[key]
                                                    for key in ("assembly", "residual", "linear")}))

    def _fixed_steps(self, line) -> tuple[bool, str, bool]:
        st, schedule = self.stepper, self.schedule
        steps, every = schedule.steps, schedule.output_every
        fmt = schedule.format_time
        ends = self.integrals.ends or self.integrals.end_rates(st)
        taken = 0
        for n in range(st.step_index + 1, steps + 1):
            start, before = time.perf_counter(), dict(st.seconds)
            try:
                step = fixed_advance(st, self.integrals.increments, ends, st.cfg.time.substep_levels,
                                     notify=lambda err, count: self._say(
                                         f"step {n} from t = {fmt(st.t)} failed ({err}); retrying it as {count} substeps"),
                                     planned=self.scenario.planned_substeps(st.t, float(st.dt.value)))
            except StepInterrupted:
                self.abandoned_step = n
                return False, "", True
            except SolverError as err:
                return False, self._stopped_early(f"stopped at t = {fmt(st.t)} (step {n}): {err}"), False
            self._step_timed(start, before)
            report, dt = step.report, float(st.dt.value)
            taken += 1
            self.counters["newton_total"] += report.iterations
            self.counters["rejected"] += int(step.retried)
            self.newton_per_step.append(report.iterations)
            self.integrals.add(step.increments)
            self.integrals.ends = ends = step.ends
            if n % every == 0 or n == steps:
                self._record(report.iterations, report.linear_iterations, dt, self.counters["rejected"])
            for export in self.exports:
                export.after_step(self, n)
            split = f" in {step.substeps} substeps" if step.substeps > 1 else ""
            self._progress(line, f"step {n}/{steps}{split}, dt {fmt(dt)}, Newton {report.iterations} "
                                 f"(|F| {report.residual:.1e}), Krylov {report.linear_iterations}, "
                                 f"Jacobians {st.jacobian_updates}")
            if n < steps and self._stop_requested(taken):
                return False, "", True
            if schedule.checkpoint_every and n % schedule.checkpoint_every == 0:
                self._checkpoint()
            elif n < steps:
                self._checkpoint_by_wall_time(n)
        return True, "completed", False

    def _adaptive_steps(self, line) -> tuple[bool, str, bool]:
        st, schedule = self.stepper, self.schedule
        fmt = schedule.format_time
        ends = self.integrals.ends or self.integrals.end_rates(st)
        taken = 0
        for target in output_times(schedule.t_end, schedule.output_interval)[1:]:
            tol = 1e-12 * max(1.0, target)
            if target <= st.t + tol:
                continue  # reached before the restart
            while st.t < target - tol:
                limit = target - st.t
                start, before = time.perf_counter(), dict(st.seconds)
                try:
                    step = adaptive_advance(st, self.counters["dt"], limit, self.integrals.increments, ends)
                except StepInterrupted:
                    self.abandoned_step = st.step_index + 1
                    return False, "", True
                except SolverError as err:
                    return False, self._stopped_early(f"stopped at t = {fmt(st.t)}: {err}"), False
                self._step_timed(start, before)
                if step.dt >= limit * (1 - 1e-12):
                    st.t = target  # land exactly on the output time; keep the proposed dt
                else:
                    self.counters["dt"] = step.dt_next
                self.counters["rejected"] += step.rejected
                self.counters["newton_total"] += step.newton_iterations
                self.newton_per_step.append(step.newton_iterations)
                self.integrals.add(step.increments)
                ends = self.integrals.ends = step.ends
                taken += 1
                self._progress(line, f"adaptive dt {fmt(step.dt)}, Newton {step.newton_iterations}, "
                                     f"{self.counters['rejected']} rejected")
            self._record(step.newton_iterations, step.linear_iterations, step.dt, self.counters["rejected"])
            if self._stop_requested(taken):
                return False, "", True
            if schedule.checkpoint_every:
                self._checkpoint()
            else:
                self._checkpoint_by_wall_time(st.step_index)
        return True, "completed", False

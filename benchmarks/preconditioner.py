"""Block preconditioner against MUMPS: Krylov counts, time and memory over h, dt, K and g0.

The doubly incompressible model on the periodic unit square / cube
[-1/2, 1/2] x [0, 1]^(d-1) (structured simplices, mu pinned at one interior vertex),
driven by the muscle patch (S0 = 0.3 elastic moduli along x, width 0.25, decaying over
one time unit), from rest, two implicit-midpoint steps with full Newton (stopped at
residual 1e-8), every Krylov solve to relative tolerance 1e-8. The ``dt_long`` sweep takes dt
from 1e-2 to 1e4 (the sneeze's quasi-static regime) with both time schemes (``scheme`` in the
record), the patch decaying over max(1, 2 dt); the ``dt_walls`` sweep does the same in the
unit box with fixed walls (the solid anchored, no flow through them: ``porodolfinx run``'s
column with every face "fixed"), where no common translation of the phases is left to inertia
alone (the sneeze's bath has walls); the ``viscosity`` sweep gives the water a viscosity mu_f
(0 to 1) in that box, BDF2 at dt = 1e-2 and 1e4. Times
are in units of the elastic wave time L sqrt(rho/alpha) = 1. Every case runs in its own
process (``mpirun -n RANKS``), so that the peak resident memory is that case's own.

    /usr/bin/python3 benchmarks/preconditioner.py [--quick] [--output FILE.json]
        [--repeat N] [--sweeps h dt K g0 dt_long dt_walls viscosity] [--solvers block mumps] [--levels ...]

writes a list of records (one per case) to FILE.json and a summary table next to it
(FILE.md). The full study takes about 45 minutes on 2 cores; --quick (small 2D and 3D
sweeps) about 5. Timings on a shared VM vary between runs: --repeat N runs every case N
times and keeps the fastest (the times of all runs stay in the record).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))  # runs from a checkout with the system interpreter
BASE = dict(dt=1e-2, K=1.0, g0=0.5)
# dt_long: the periodic box from dt = 1e-2 to 1e4 elastic times (the sneeze's steps are 1e3-1e4);
# dt_walls: the same in the box with fixed walls (u_s = 0, u_f . n = 0), as the sneeze's bath has.
# The periodic box's common translation of water and solid is resisted by inertia alone (its
# weight falls as 1/dt); at dt = 1e4 one AMG cycle leaves 87 % of its error
QUASI_STATIC_SWEEPS = ("dt_long", "dt_walls")
# the water's viscosity mu_f in the walled box (BDF2, dt = 1e-2 and 1e4): at large dt the free
# water is Stokes flow, whose Schur part is the viscous one of the multiplier's approximation
VISCOSITY_SWEEP = "viscosity"
# the friction contrast (benchmarks/preconditioner_contrast.py): a layer across the box and a ball
# inclusion whose friction is ``friction_contrast`` times the rest's, in the walled and the
# periodic box, BDF2 at dt = 1e4
CONTRAST_SWEEPS = ("contrast_walls", "contrast_periodic")
WALLED_SWEEPS = ("dt_walls", VISCOSITY_SWEEP, "contrast_walls")
MUSCLE = {"kind": "patch", "S0": 0.3, "W": 0.25, "T": 1.0}
# the high-friction regions, in the label X (they move with the solid), in the walled box [0, 1]^d;
# the periodic box [-1/2, 1/2) x [0, 1)^(d-1) has them shifted by -1/2 along x. The muscle patch
# sits at x = 0 (the walled box's left wall, the periodic box's centre), so the water it drives
# meets the layer and flows round the inclusion
CONTRAST_LAYER = dict(x=0.78, half_width=0.06)  # walled box: |X_0 - x| < half_width
CONTRAST_BALL = dict(centre=0.28, radius=0.12)  # at (centre, 0.75, 0.75): |X - c| < radius
CONTRAST_EDGE = 0.01  # the width of the regions' tanh edges unless the spec sets ``edge_width``


def case_config(spec: dict, fem: dict | None = None):
    """The configuration of a case ``spec`` (and its ``[fem]`` section ``fem``)."""
    from porodolfinx.config import Config, config_from_dict

    dt, steps = spec["dt"], spec["steps"]
    # the quasi-static sweep: the contraction lasts over the steps (T >= 2 dt), so that every
    # step has work to do
    quasi_static = spec["sweep"] in QUASI_STATIC_SWEEPS + (VISCOSITY_SWEEP,) + CONTRAST_SWEEPS
    muscle = dict(MUSCLE, T=max(MUSCLE["T"], 2 * dt)) if quasi_static else MUSCLE
    walls = spec["sweep"] in WALLED_SWEEPS
    return config_from_dict({
        "model": {"kind": "doubly_incompressible", "K": spec["K"], "g0": spec["g0"],
                  "viscosity": spec.get("viscosity", 0.0)},
        "muscle": muscle,
        # the walled box: the unit box [0, 1]^d (the periodic one is [-0.5, 0.5) x [0, 1)^(d-1))
        "domain": {"dim": spec["dim"], "L": 1.0 if walls else 0.5, "cells": spec["level"],
                   "cross_cells": spec["level"], "width": 1.0, "periodic": not walls},
        **({"boundary": {"left": "fixed", "right": "fixed", "sides": "fixed"}} if walls else {}),
        "time": {"t_end": steps * dt, "dt": dt, "scheme": spec.get("scheme", "midpoint")},
        "output": {"interval": steps * dt},
        "solver": {"linear_solver": spec["solver"], "atol": 1e-8, "rtol": 1e-10, "max_iterations": 12,
                   "reuse_preconditioner": spec.get("reuse_preconditioner", False),
                   "reuse_jacobian": spec.get("reuse_jacobian", False)},
        "fem": fem or {}}, Config)


def contrast_material(spec: dict, cfg):
    """The uniform material with the friction ``spec['friction_contrast']`` times higher in the
    layer and the ball (:data:`CONTRAST_LAYER`, :data:`CONTRAST_BALL`), with tanh edges
    ``spec["edge_width"]`` wide (default :data:`CONTRAST_EDGE`)."""
    import ufl

    from porodolfinx.materials import UniformMaterial

    contrast = float(spec["friction_contrast"])
    shift = 0.0 if spec["sweep"] in WALLED_SWEEPS else -0.5
    dim = spec["dim"]
    centre = [CONTRAST_BALL["centre"] + shift] + [0.75] * (dim - 1)
    radius = CONTRAST_BALL["radius"]

    edge = spec.get("edge_width", CONTRAST_EDGE)

    def inside(signed):  # 1 where the signed distance ``signed`` > 0, 0 where < 0
        return 0.5 * (1 + ufl.tanh(signed / edge))

    def field(X):
        layer = inside(CONTRAST_LAYER["half_width"] - abs(X[0] - CONTRAST_LAYER["x"] - shift))
        # (r^2 - |X - c|^2) / 2r: the signed distance near the sphere, smooth at its centre
        ball = inside((radius ** 2 - sum((X[i] - centre[i]) ** 2 for i in range(dim))) / (2 * radius))
        return 1 + (contrast - 1) * ufl.max_value(layer, ball)

    m = cfg.model
    return UniformMaterial(g0=m.g0, rho_s0=m.rho_s0, friction_field=field if contrast != 1 else None)


def run_case(spec: dict) -> dict:
    """One run in this process: the record (rank 0) or None."""
    from mpi4py import MPI
    from petsc4py import PETSc

    from porodolfinx.blas import loaded_blas
    from porodolfinx.column import ColumnBox
    from porodolfinx.driver import Driver
    from porodolfinx.interval import PeriodicBox

    comm = MPI.COMM_WORLD
    steps = spec["steps"]
    cfg = case_config(spec)
    # every Krylov solve to 1e-8 relative, without the default floor at 1% of the Newton tolerance
    PETSc.Options().setValue(cfg.solver.prefix + "newton_ksp_atol", 0.0)
    for key, value in spec.get("petsc_options", {}).items():  # more options of the Newton solver
        PETSc.Options().setValue(cfg.solver.prefix + "newton_" + key, value)
    material = contrast_material(spec, cfg) if "friction_contrast" in spec else None
    scenario = (ColumnBox if spec["sweep"] in WALLED_SWEEPS else PeriodicBox)(cfg, material)
    result = Driver(scenario, comm, progress=False).run()
    stepper = result.stepper
    newton = result.newton_iterations
    failure = "" if result.completed else result.message
    setup, wall = result.seconds["setup"], result.seconds["steps"]
    its = stepper.linear_iterations
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    record = dict(spec, unknowns=stepper.W.dofmap.index_map.size_global, ranks=comm.size,
                  newton_steps=newton, krylov_its_mean=sum(its) / max(len(its), 1), krylov_its_max=max(its, default=0), krylov_its=list(its),
                  preconditioner_updates=stepper.preconditioner_updates, jacobian_updates=stepper.jacobian_updates,
                  setup_s=comm.allreduce(setup, op=MPI.MAX), solve_s_per_step=comm.allreduce(wall, op=MPI.MAX) / steps,
                  linear_s_per_step=comm.allreduce(stepper.seconds["linear"], op=MPI.MAX) / steps,
                  assembly_s_per_step=comm.allreduce(stepper.seconds["assembly"], op=MPI.MAX) / steps,
                  residual_s_per_step=comm.allreduce(stepper.seconds["residual"], op=MPI.MAX) / steps,
                  peak_rss_mb=comm.allreduce(rss, op=MPI.SUM), peak_rss_mb_per_rank=comm.allreduce(rss, op=MPI.MAX),
                  jacobian_nonzeros=int(stepper.A.getInfo(PETSc.Mat.InfoType.GLOBAL_SUM)["nz_used"]),
                  step_seconds=slowest_rank_steps(result.step_seconds, comm),
                  blas=loaded_blas(), failure=failure)
    return record if comm.rank == 0 else None


def slowest_rank_steps(step_seconds: list[dict], comm) -> list[dict]:
    """Each step's seconds (``wall``, ``assembly``, ``residual``, ``linear``: the keys of
    :attr:`porodolfinx.driver.RunResult.step_seconds`), each the slowest rank's."""
    every = comm.allgather(step_seconds)
    return [{key: max(rank[n][key] for rank in every) for key in step_seconds[n]} for n in range(len(step_seconds))]


def launch(spec: dict, timeout: float, environment: dict | None = None) -> dict:
    """``spec`` in a fresh process on ``spec['ranks']`` ranks, with ``environment`` added."""
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""), **(environment or {}))
    command = ["mpirun", "-n", str(spec["ranks"]), sys.executable, __file__, "--case", json.dumps(spec)]
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=env)
    except subprocess.TimeoutExpired:
        return dict(spec, failure=f"timed out after {timeout:.0f} s")
    for line in done.stdout.splitlines():
        if line.startswith("RECORD "):
            return json.loads(line[len("RECORD "):])
    lines = (done.stderr + done.stdout).strip().splitlines()
    # a Python error, else mpirun's word on a rank that died (e.g. "exited on signal 9 (Killed)":
    # the kernel's out-of-memory killer), else the last line
    errors = ([line for line in lines if "Error" in line] or [line for line in lines if "on signal" in line]
              or [line for line in lines if line.strip("- ")][-1:] or [f"exit status {done.returncode}"])
    return dict(spec, failure=errors[-1].strip()[:300])


def study(quick: bool) -> list[dict]:
    """The cases: a mesh sweep per dimension (both solvers, 1 and 2 ranks) and dt, K and g0
    sweeps at one level."""
    if quick:
        levels = {2: [8, 16], 3: [3, 4]}
        sweep_level = {2: 8, 3: 3}
        values = dict(dt=[1e-3, 1e-1], K=[1e-2, 1e2], g0=[0.2, 0.9])
        mumps_levels = {2: levels[2], 3: [3]}
    else:
        levels = {2: [16, 32, 64], 3: [6, 10, 15]}
        sweep_level = {2: 16, 3: 4}
        values = dict(dt=[1e-4, 1e-3, 1e-2, 1e-1], K=[1e-2, 1.0, 1e2], g0=[0.2, 0.5, 0.9])
        # MUMPS on this 3D saddle point takes 27 s per step at 9k unknowns already (quick run):
        # the 10-cell cube (112k) is tried on 2 ranks with a time limit, the 15-cell one not
        mumps_levels = {2: levels[2], 3: [6, 10]}
    steps = 2
    cases = []
    for dim, ranks, solver in itertools.product((2, 3), (1, 2), ("block", "mumps")):
        for level in levels[dim] if solver == "block" else mumps_levels[dim]:
            if not quick and dim == 3 and ranks == 1 and level >= 10 and (solver == "mumps" or level == 15):
                continue  # the 1-to-2 rank speed-up is measured at the 2D 64 and 3D 10 levels
            cases.append(dict(BASE, dim=dim, level=level, solver=solver, ranks=ranks, steps=steps, sweep="h"))
    for dim in (2, 3):
        for name, options in values.items():
            for value in options:
                for solver in ("block", "mumps") if dim == 2 else ("block",):
                    spec = dict(BASE, dim=dim, level=sweep_level[dim], solver=solver, ranks=2, steps=steps,
                                sweep=name)
                    spec[name] = value
                    cases.append(spec)
    # the quasi-static regime of the sneeze (its steps are 10^3-10^4 elastic times), both schemes
    for sweep, dim, scheme in itertools.product(QUASI_STATIC_SWEEPS, (2, 3), ("midpoint", "bdf2")):
        for dt in ([1e-2, 1e2, 1e4] if quick else [1e-2, 1e-1, 1.0, 10.0, 1e2, 1e3, 1e4]):
            cases.append(dict(BASE, dim=dim, level=sweep_level[dim], solver="block", ranks=2, steps=steps,
                              sweep=sweep, scheme=scheme, dt=dt))
    for dim, dt, viscosity in itertools.product((2, 3), (1e-2, 1e4), (0.0, 0.01, 0.1, 1.0)):
        cases.append(dict(BASE, dim=dim, level=sweep_level[dim], solver="block", ranks=2, steps=steps,
                          sweep=VISCOSITY_SWEEP, scheme="bdf2", dt=dt, viscosity=viscosity))
    return cases


def solver_note(record: dict) -> str:
    """" (scheme, mu_f value)" of a quasi-static or viscous case, else ""."""
    notes = ([record["scheme"]] if "scheme" in record else []) + (
        [f"mu_f {record['viscosity']:g}"] if "viscosity" in record else [])
    return f" ({', '.join(notes)})" if notes else ""


def _growth(values):
    return [b / a for a, b in zip(values, values[1:])]


def summary(records: list[dict], machine: str, command: str) -> str:
    ok = [r for r in records if not r.get("failure")]
    lines = [f"Machine: {machine}. Command: `{command}`.", "",
             "| dim | level | unknowns | dt | K | g0 | solver | ranks | Newton | Krylov mean | Krylov max "
             "| setup s | step s | linear s/step | assembly s/step | peak RSS MB | failure |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    if any("runs" in r for r in records):
        lines[0] += (" Each case ran several times; its record is the run with the least linear time, the "
                     "last column lists the linear time of every run.")
        lines[2] += " linear s/step of each run |"
        lines[3] += "---|"
    for r in records:
        runs = (" " + ", ".join(f"{t:.2f}" for t in r.get("linear_s_per_step_runs", [])) + " |"
                if any("runs" in r for r in records) else "")
        lines.append(f"| {r['dim']} | {r['level']} | {r.get('unknowns', '')} | {r['dt']:g} | {r['K']:g} | {r['g0']:g} "
                     f"| {r['solver']}{solver_note(r)} | {r['ranks']} | {r.get('newton_steps', '')} | {r.get('krylov_its_mean', 0):.1f} "
                     f"| {r.get('krylov_its_max', '')} | {r.get('setup_s', 0):.1f} | {r.get('solve_s_per_step', 0):.2f} "
                     f"| {r.get('linear_s_per_step', 0):.2f} | {r.get('assembly_s_per_step', 0):.2f} "
                     f"| {r.get('peak_rss_mb', 0):.0f} | {r.get('failure', '')[:80]} |" + runs)
    lines += ["", "Targets (block solver):", ""]
    block = [r for r in ok if r["solver"] == "block"]
    if block:
        lines.append(f"- mean Krylov iterations per Newton step, worst case: "
                     f"{max(r['krylov_its_mean'] for r in block):.1f} (target <= 30)")
    for dim in (2, 3):
        for ranks in (1, 2):
            h = sorted((r for r in block if r["dim"] == dim and r["ranks"] == ranks and r["sweep"] == "h"),
                       key=lambda r: r["unknowns"])
            if len(h) >= 2:  # counts on 2 ranks vary by about 1 between runs (parallel round-off): their mean
                its = [sum(r.get("krylov_its_mean_runs") or [r["krylov_its_mean"]])
                       / len(r.get("krylov_its_mean_runs") or [1]) for r in h]
                per_unknown = [r["linear_s_per_step"] / r["unknowns"] for r in h]
                lines.append(f"- {dim}D, {ranks} rank(s), refinement: Krylov growth "
                             + ", ".join(f"{g:.2f}x" for g in _growth(its)) + " (target <= 1.2x); linear time per "
                             "unknown growth " + ", ".join(f"{g:.2f}x" for g in _growth(per_unknown))
                             + " (target <= 1.3x)")
        for name in ("dt", "K", "g0"):
            sweep = [r for r in block if r["dim"] == dim and r["sweep"] == name]
            if sweep:
                its = [r["krylov_its_mean"] for r in sweep]
                lines.append(f"- {dim}D {name} sweep: Krylov mean {min(its):.1f} to {max(its):.1f}, spread "
                             f"{max(its) / min(its):.2f}x (target <= 2x)")
        for (name, box), scheme in itertools.product((("dt_long", "periodic box"), ("dt_walls", "walled box")),
                                                     ("midpoint", "bdf2")):
            sweep = [r for r in block if r["dim"] == dim and r["sweep"] == name and r.get("scheme") == scheme]
            if sweep:
                its = [r["krylov_its_mean"] for r in sweep]
                lines.append(f"- {dim}D dt sweep {sweep[0]['dt']:g} to {sweep[-1]['dt']:g} ({box}, {scheme}): Krylov mean "
                             + ", ".join(f"{i:.1f}" for i in its) + f"; spread {max(its) / min(its):.2f}x "
                             "(target: mean <= 30, spread <= 2x)")
    for dim in (2, 3):
        h_runs = [r for r in ok if r["dim"] == dim and r["sweep"] == "h"]
        for ranks in (1, 2):
            pair = {}
            for r in h_runs:
                if r["ranks"] == ranks:
                    pair.setdefault(r["unknowns"], {})[r["solver"]] = r
            both = [n for n, runs in pair.items() if len(runs) == 2]
            if both:
                n = max(both)
                b, m = pair[n]["block"], pair[n]["mumps"]
                largest = "the largest case" if n == max(pair) else f"the largest case MUMPS finished (block alone: {max(pair)})"
                lines.append(f"- {dim}D, {ranks} rank(s), {largest}, {n} unknowns: MUMPS / block linear time "
                             f"{m['linear_s_per_step'] / b['linear_s_per_step']:.1f}x, whole step "
                             f"{m['solve_s_per_step'] / b['solve_s_per_step']:.1f}x (target >= 2x)")
    for dim in (2, 3):
        for solver in ("block", "mumps"):
            one = {r["unknowns"]: r for r in ok if r["dim"] == dim and r["solver"] == solver and r["ranks"] == 1
                   and r["sweep"] == "h"}
            two = {r["unknowns"]: r for r in ok if r["dim"] == dim and r["solver"] == solver and r["ranks"] == 2
                   and r["sweep"] == "h"}
            for n in sorted(set(one) & set(two)):
                if n >= 100_000 or n == max(set(one) & set(two)):
                    lines.append(f"- {dim}D {solver}, {n} unknowns: speed-up 1 -> 2 ranks, linear "
                                 f"{one[n]['linear_s_per_step'] / two[n]['linear_s_per_step']:.2f}, whole step "
                                 f"{one[n]['solve_s_per_step'] / two[n]['solve_s_per_step']:.2f} (target >= 1.7 "
                                 "at >= 100k unknowns)")
        for dt in (1e-2, 1e4):
            sweep = [r for r in block if r["dim"] == dim and r["sweep"] == VISCOSITY_SWEEP and r["dt"] == dt]
            if sweep:
                lines.append(f"- {dim}D walled box, BDF2, dt {dt:g}, the water's viscosity mu_f "
                             + ", ".join(f"{r['viscosity']:g}" for r in sweep) + ": Krylov mean "
                             + ", ".join(f"{r['krylov_its_mean']:.1f}" for r in sweep))
    failed = [r for r in records if r.get("failure")]
    if failed:
        lines += ["", "Runs that did not finish:", ""]
        lines += [f"- {r['dim']}D level {r['level']} {r['solver']}{solver_note(r)} "
                  f"on {r['ranks']} ranks, dt {r['dt']:g}: {r['failure']}" for r in failed]
    return "\n".join(lines) + "\n"


def render(path: Path) -> None:
    """Rewrite the markdown summary next to the records in ``path``."""
    from porodolfinx.io import write_text

    records = json.loads(path.read_text())
    machine = f"{platform.node()} ({platform.machine()}, {os.cpu_count()} cores)"
    command = "/usr/bin/python3 benchmarks/preconditioner.py"
    previous = path.with_suffix(".md")
    if previous.exists() and "Command: `" in previous.read_text():  # keep the command that made the records
        command = previous.read_text().split("Command: `", 1)[1].split("`", 1)[0]
    write_text(path.with_suffix(".md"), summary(records, machine, command))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="small 2D and 3D sweeps (a few minutes)")
    parser.add_argument("--output", type=Path, default=REPO / "benchmarks" / "results" / "preconditioner.json")
    parser.add_argument("--timeout", type=float, default=3600.0, help="seconds per run before it counts as failed")
    parser.add_argument("--case", help=argparse.SUPPRESS)  # internal: run one case in this process
    parser.add_argument("--render", action="store_true", help="only rewrite FILE.md from the records in --output")
    parser.add_argument("--repeat", type=int, default=1,
                        help="runs per case; the record is the one with the least linear time, and the times of "
                             "all runs are kept (this VM's timings vary by up to 30%% between runs)")
    parser.add_argument("--sweeps", nargs="+", choices=("h", "dt", "K", "g0") + QUASI_STATIC_SWEEPS + (VISCOSITY_SWEEP,),
                        default=["h", "dt", "K", "g0"],
                        help="dt_long, dt_walls: dt from 1e-2 to 1e4 (the quasi-static regime) with both time "
                             "schemes, in the periodic box and in the box with fixed walls; viscosity: the "
                             "water's viscosity in the walled box")
    parser.add_argument("--solvers", nargs="+", choices=("block", "mumps"), default=["block", "mumps"])
    parser.add_argument("--levels", nargs="+", type=int, help="only the cases on these mesh levels")
    args = parser.parse_args()
    if args.render:
        render(args.output)
        return
    if args.case:
        record = run_case(json.loads(args.case))
        if record is not None:
            print("RECORD " + json.dumps(record), flush=True)
        return
    from porodolfinx.io import write_text

    if args.repeat < 1:
        parser.error(f"--repeat {args.repeat}: give 1 or more runs per case")
    cases = [spec for spec in study(args.quick) if spec["sweep"] in args.sweeps and spec["solver"] in args.solvers
             and (not args.levels or spec["level"] in args.levels)]
    records = []
    start = time.perf_counter()
    for i, spec in enumerate(cases, 1):
        limit = 600.0 if spec["solver"] == "mumps" and spec["dim"] == 3 and spec["level"] >= 10 else args.timeout
        runs = [launch(spec, limit) for _ in range(args.repeat)]
        finished = [run for run in runs if not run.get("failure")]
        record = min(finished, key=lambda run: run["linear_s_per_step"]) if finished else runs[-1]
        if args.repeat > 1:
            record = dict(record, runs=len(runs), failed_runs=len(runs) - len(finished),
                          **{f"{key}_runs": [run[key] for run in finished]
                             for key in ("linear_s_per_step", "solve_s_per_step", "krylov_its_mean")})
        records.append(record)
        status = record.get("failure") or (f"{record['unknowns']} unknowns, Krylov {record['krylov_its_mean']:.1f} "
                                           f"mean, {record['linear_s_per_step']:.2f} s linear per step")
        print(f"[{i}/{len(cases)}, {time.perf_counter() - start:.0f} s] {spec['dim']}D level {spec['level']} "
              f"{spec['solver']} ranks {spec['ranks']} dt {spec['dt']:g} K {spec['K']:g} g0 {spec['g0']:g}: {status}",
              flush=True)
        write_text(args.output, json.dumps(records, indent=1) + "\n")  # kept up to date: nothing lost on a stop
    machine = f"{platform.node()} ({platform.machine()}, {os.cpu_count()} cores)"
    command = "/usr/bin/python3 benchmarks/preconditioner.py" + (" --quick" if args.quick else "") + "".join(
        f" --{name} {' '.join(map(str, value)) if isinstance(value, list) else value}"
        for name, value, default in (("repeat", args.repeat, 1), ("sweeps", args.sweeps, ["h", "dt", "K", "g0"]),
                                     ("solvers", args.solvers, ["block", "mumps"]), ("levels", args.levels, None))
        if value != default)
    write_text(args.output.with_suffix(".md"), summary(records, machine, command))
    if any(math.isnan(r.get("krylov_its_mean", 0.0)) for r in records):
        sys.exit(1)


if __name__ == "__main__":
    main()

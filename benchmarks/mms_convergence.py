"""Manufactured-solution convergence of both models in 2D and 3D (porodolfinx.manufactured).

Space: the exact fields with omega = 2 over 4 steps of dt = 0.0025 (time error below
the spatial one), label amplitude 0.08 (0.04 for the compressible model in 3D), L2 errors at the end on three mesh levels, solved with the block
preconditioner; at the coarsest level also with MUMPS, and the largest difference
between the two final states is recorded. Time: omega = 8 to t = 0.16 with dt = 0.04
... 0.005 on one mesh; the orders come from the differences of successive final
states (the spatial error cancels) and are given next to the errors against the exact
fields; label amplitude 0.04 (2D), 0.03 (3D). K = 1, g0 = 0.5, alpha = 1, shear = 0.5, muscle patch S0 = 0.2, W = 0.3.
``--scheme bdf2`` runs the studies with BDF2 instead of the implicit midpoint rule
(benchmarks/results/mms_bdf2.{json,md}: ``--scheme bdf2 --studies dt --output
benchmarks/results/mms_bdf2.json``).

    /usr/bin/python3 benchmarks/mms_convergence.py [--quick] [--kinds ...] [--dims ...] [--scheme S] [--output FILE.json]
    /usr/bin/python3 benchmarks/mms_convergence.py --merge A.json B.json --output FILE.json

(the second form joins the results of runs split by model, e.g. one per core).
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from mpi4py import MPI  # noqa: E402

from porodolfinx.config import Config, config_from_dict  # noqa: E402
from porodolfinx.io import write_text  # noqa: E402
from porodolfinx.manufactured import FIELD_NAMES, ManufacturedSolution, difference_norms, run_manufactured  # noqa: E402
from porodolfinx.timestepping import SolverError  # noqa: E402

KINDS = ("doubly_incompressible", "compressible_matrix")


SCHEME = {"name": "midpoint"}  # set from --scheme


def config(kind: str, dim: int, dt: float, steps: int, solver: str) -> Config:
    return config_from_dict({
        "model": {"kind": kind, "K": 1.0, "g0": 0.5, "alpha": 1.0, "shear": 0.5},
        "muscle": {"kind": "patch", "S0": 0.2, "W": 0.3, "T": 1.0},
        "domain": {"dim": dim}, "time": {"t_end": dt * steps, "dt": dt, "scheme": SCHEME["name"]}, "output": {"interval": dt * steps},
        "solver": {"linear_solver": solver, "atol": 1e-11, "rtol": 1e-11}}, Config)


def orders(values: list[float], ratios: list[float]) -> list[float]:
    return [math.log(a / b) / math.log(r) for a, b, r in zip(values, values[1:], ratios)]


DESIGN_ORDERS = {"xi": 3, "phi": 3, "u_f": 2, "u_s": 2, "lam": 2}


def two_term_misfits(levels: list[int], errors: list[float], order: int) -> dict[str, float]:
    """Largest relative misfit of e = a h^q + b h^(q+1) (the design order q with a
    higher-order correction: observed orders that drift towards q) and of
    e = a h^q + b h^(q-1) (a lower-order term that would take over: orders that drift away
    from q), each fitted by least squares in the relative error to four or more levels."""
    h, e = np.reciprocal(np.asarray(levels, float)), np.asarray(errors)

    def misfit(exponents):
        basis = np.column_stack([h ** k for k in exponents])
        coefficients = np.linalg.lstsq(basis / e[:, None], np.ones_like(e), rcond=None)[0]
        return float(np.max(np.abs(basis @ coefficients / e - 1.0)))

    return {"design": misfit((order, order + 1)), "lower": misfit((order, order - 1))}


# label amplitudes that keep the exact fields in range (0 < g < 1, det grad X > 0): the
# compressible model's g = g0 det grad Y reaches 1 in 3D at 0.08, and omega = 8 carries
# s = 1 + sin(omega t) to 2 by t = 0.16
SPACE_AMPLITUDE = {("doubly_incompressible", 2): 0.08, ("doubly_incompressible", 3): 0.08,
                   ("compressible_matrix", 2): 0.08, ("compressible_matrix", 3): 0.04}
TIME_AMPLITUDE = {2: 0.04, 3: 0.03}


def space_study(kind, dim, levels, comm):
    solution = ManufacturedSolution(omega=2.0, amplitude=SPACE_AMPLITUDE[(kind, dim)])
    runs = []
    for n in levels:
        start = time.perf_counter()
        run = run_manufactured(config(kind, dim, 0.0025, 4, "block"), n, 4, solution, comm)
        runs.append(run)
        if comm.rank == 0:
            print(f"{kind} {dim}D h: {n} cells, {run.unknowns} unknowns, "
                  + ", ".join(f"{k} {v:.2e}" for k, v in run.errors.items())
                  + f", Krylov {sum(run.linear_iterations) / len(run.linear_iterations):.1f}, "
                  f"{time.perf_counter() - start:.0f} s", flush=True)
    compared = levels[0] if dim == 2 or levels[0] <= 3 else 3  # 3D MUMPS is slow beyond a few thousand unknowns
    block_run = runs[0] if compared == levels[0] else run_manufactured(config(kind, dim, 0.0025, 4, "block"), compared,
                                                                         4, solution, comm)
    direct = run_manufactured(config(kind, dim, 0.0025, 4, "mumps"), compared, 4, solution, comm)
    difference = difference_norms(block_run, direct)
    scale = {name: float(abs(direct.fields[name]).max(initial=0.0)) for name in FIELD_NAMES}
    ratios = [b / a for a, b in zip(levels, levels[1:])]
    errors = {f: [r.errors[f] for r in runs] for f in FIELD_NAMES}
    misfits = ({f: two_term_misfits(levels, errors[f], DESIGN_ORDERS[f]) for f in FIELD_NAMES}
               if len(levels) >= 4 else None)
    return dict(kind=kind, dim=dim, study="h", ranks=comm.size, amplitude=solution.amplitude, levels=levels, unknowns=[r.unknowns for r in runs],
                errors=errors, orders={f: orders(errors[f], ratios) for f in FIELD_NAMES}, two_term_misfits=misfits,
                krylov_mean=[sum(r.linear_iterations) / len(r.linear_iterations) for r in runs],
                block_vs_mumps_relative={f: difference[f] / max(scale[f], 1e-300) for f in FIELD_NAMES})


def time_study(kind, dim, cells, steps_list, comm, solver="block"):
    solution = ManufacturedSolution(omega=8.0, amplitude=TIME_AMPLITUDE[dim])
    t_end = 0.16
    runs = []
    for steps in steps_list:
        runs.append(run_manufactured(config(kind, dim, t_end / steps, steps, solver), cells, steps, solution, comm))
        if comm.rank == 0:
            print(f"{kind} {dim}D dt: {t_end / steps:g}, " + ", ".join(f"{k} {v:.2e}" for k, v in runs[-1].errors.items()),
                  flush=True)
    differences = [difference_norms(a, b) for a, b in zip(runs, runs[1:])]
    return dict(kind=kind, dim=dim, study="dt", ranks=comm.size, amplitude=solution.amplitude, cells=cells, solver=solver,
                scheme=SCHEME["name"], dt=[t_end / s for s in steps_list],
                errors={f: [r.errors[f] for r in runs] for f in FIELD_NAMES},
                differences={f: [d[f] for d in differences] for f in FIELD_NAMES},
                orders={f: orders([d[f] for d in differences], [2.0] * (len(differences) - 1)) for f in FIELD_NAMES})


def ranks(record) -> str:
    return f", {record['ranks']} rank(s)" if "ranks" in record else ""


def markdown(results, machine, command):
    lines = [f"Machine: {machine}. Command: `{command}`.",
             f"Time scheme: {SCHEME['name']}. Design orders (P2/P1 Taylor-Hood): labels 3, velocities 2 (no viscosity in "
             "either phase: no elliptic gain for the velocities), mu 2, time 2.",
             "With the implicit midpoint rule the multiplier sits at t_end - dt/2, so the differences of successive dt "
             "runs carry the O(dt) shift of its time: its dt column measures that shift, not the scheme's order "
             "(BDF2's multiplier belongs to t_end).", ""]
    for r in results:
        if r["study"] == "failed":
            lines += [f"### {r['kind']}, {r['dim']}D: a study failed: {r['failure']}", ""]
        elif r["study"] == "h":
            fits = r.get("two_term_misfits")
            lines += [f"### {r['kind']}, {r['dim']}D, mesh levels {r['levels']} ({r['unknowns']} unknowns), "
                      f"label amplitude {r.get('amplitude', 0.08)}{ranks(r)}", "",
                      "| field | L2 errors | observed orders | "
                      + ("misfit of a h^q + b h^(q+1) / of a h^q + b h^(q-1), q the design order | " if fits else "")
                      + "block vs MUMPS (max rel. difference) |", "|---|---|---|" + ("---|" if fits else "") + "---|"]
            for f in FIELD_NAMES:
                lines.append(f"| {f} | " + ", ".join(f"{e:.2e}" for e in r["errors"][f]) + " | "
                             + ", ".join(f"{o:.2f}" for o in r["orders"][f]) + " | "
                             + (f"{fits[f]['design']:.1%} / {fits[f]['lower']:.1%} | " if fits else "")
                             + f"{r['block_vs_mumps_relative'][f]:.1e} |")
            lines += ["", "Krylov iterations per Newton step (mean): " + ", ".join(f"{k:.1f}" for k in r["krylov_mean"]), ""]
        else:
            lines += [f"### {r['kind']}, {r['dim']}D, {r['cells']} cells, dt = {r['dt']} ({r.get('solver', 'block')}, "
                      f"{r.get('scheme', 'midpoint')}), "
                      f"label amplitude {r.get('amplitude', 0.08)}{ranks(r)}", "",
                      "| field | L2 errors vs exact | successive differences | observed orders |", "|---|---|---|---|"]
            for f in FIELD_NAMES:
                lines.append(f"| {f} | " + ", ".join(f"{e:.2e}" for e in r["errors"][f]) + " | "
                             + ", ".join(f"{d:.2e}" for d in r["differences"][f]) + " | "
                             + ", ".join(f"{o:.2f}" for o in r["orders"][f]) + " |")
            lines.append("")
    return "\n".join(lines) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--kinds", nargs="+", choices=KINDS, default=list(KINDS))
    parser.add_argument("--dims", nargs="+", type=int, choices=(2, 3), default=[2, 3])
    parser.add_argument("--studies", nargs="+", choices=("h", "dt"), default=["h", "dt"])
    parser.add_argument("--levels-3d", nargs="+", type=int,
                        help="3D mesh levels, at least three, increasing (default 3 6 9); from four on, the "
                             "record also says how well the design order with a higher- or a lower-order "
                             "correction fits each field's errors")
    parser.add_argument("--merge", nargs="+", type=Path, help="join these result files into --output")
    parser.add_argument("--time-solver", choices=("block", "mumps"), default="block",
                        help="linear solver of the dt study (the compressible model's block preconditioner lacks the "
                             "pore-pressure stiffness and is slow at dt = 0.04)")
    parser.add_argument("--scheme", choices=("midpoint", "bdf2"), default="midpoint", help="the time scheme")
    parser.add_argument("--output", type=Path, default=REPO / "benchmarks" / "results" / "mms_convergence.json")
    args = parser.parse_args()
    SCHEME["name"] = args.scheme
    comm = MPI.COMM_WORLD
    machine = f"{platform.node()} ({platform.machine()})" + ("" if args.merge else f", {comm.size} rank(s)")
    command = " ".join(["/usr/bin/python3 benchmarks/mms_convergence.py"] + sys.argv[1:])
    if args.merge:
        results = [r for path in args.merge for r in json.loads(path.read_text())]
        results.sort(key=lambda r: (KINDS.index(r["kind"]), r["dim"], r["study"] != "h"))
        write_text(args.output, json.dumps(results, indent=1) + "\n")
        write_text(args.output.with_suffix(".md"), markdown(results, machine, command + " (one run per model, merged)"))
        return
    levels = {2: [4, 8, 16], 3: [2, 3, 4]} if args.quick else {2: [16, 32, 64], 3: [3, 6, 9]}
    if args.levels_3d:
        if len(args.levels_3d) < 3 or sorted(set(args.levels_3d)) != args.levels_3d or args.levels_3d[0] < 2:
            parser.error(f"--levels-3d {' '.join(map(str, args.levels_3d))}: give at least three increasing "
                         "levels of 2 cells or more")
        levels[3] = args.levels_3d
    time_cells = {2: 8, 3: 3} if args.quick else {2: 16, 3: 4}
    # 3D: the coarse cube leaves 0 < g < 1 at dt = 0.04 with omega = 8, so it starts at 0.02
    steps = {2: [4, 8, 16] if args.quick else [4, 8, 16, 32], 3: [8, 16, 32]}
    if args.scheme == "bdf2" and not args.quick:  # BDF2 reaches its order later (tests/test_schemes.py)
        steps[2] = [8, 16, 32, 64]
    results = []
    for kind in args.kinds:
        for dim in args.dims:
            studies = {"h": lambda: space_study(kind, dim, levels[dim], comm),
                       "dt": lambda: time_study(kind, dim, time_cells[dim], steps[dim], comm, args.time_solver)}
            for study in (studies[name] for name in args.studies):
                try:
                    results.append(study())
                except SolverError as error:  # kept with the reason; the other studies go on
                    results.append(dict(kind=kind, dim=dim, study="failed", failure=str(error)))
                if comm.rank == 0:
                    write_text(args.output, json.dumps(results, indent=1) + "\n")
    if comm.rank == 0:
        write_text(args.output.with_suffix(".md"), markdown(results, machine, command))


if __name__ == "__main__":
    main()

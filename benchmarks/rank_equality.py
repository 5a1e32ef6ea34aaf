"""The same sneezes on 1, 2 and 4 ranks: every time-series column equal to 1e-10, the mesh
distributed (no rank holds the whole of it), and the strong-scaling figures of this machine.

Cases (the commands' own defaults otherwise, pump on):

- ``2d``: ``porodolfinx sneeze`` (the main job: the axisymmetric section, MUMPS) at mesh size
  factor 2, its protocol's first cycle; every rank count meshes with gmsh on rank 0;
- ``3d``: ``porodolfinx sneeze --dim 3`` (the quarter prism, the block solver) at size factor 3,
  its first cycle (the coarse 3D cycle). The 1-rank run meshes and saves the mesh
  (``[mesh] save``); the other rank counts read that file (``[mesh] file``), so both ways in are
  distributed;
- ``3d_mumps``: the same with ``[solver] linear_solver = "mumps"`` (a direct solve: what is
  left of a difference is the partition's, not the Krylov solve's tolerance);
- ``3d_tight``: ``3d`` (the block solver) with Newton to ``atol = 1e-14`` and the Krylov solve
  to ``linear_rtol = 1e-10``;
- ``3d_roundoff``: ``3d`` with Newton's atol below any residual it can reach (``1e-18``: it stops
  at its round-off floor, a residual under 1e-12 that no longer gains a factor 10, or an
  increment under ``rtol`` of the state) and the Krylov solve to ``linear_rtol = 1e-12``.
  ``3d_tight`` stops at a residual of 1e-14, which the Jacobian's inverse amplifies into the
  velocities (its Krylov solve to 1e-12 instead of 1e-10 left the difference at 1.4e-9:
  measured, not kept: it is Newton's stopping residual, not the Krylov solve's); these three
  cases show whether the block solver's difference between partitions is its tolerances' or
  the partition's.

Each run is a separate ``mpirun -n N`` of this script (``--worker``; ``--oversubscribe``, so 4
ranks run on 2 cores: a check of correctness, not of speed). A run writes its time series
(timeseries.csv) and what it measured: per rank, the cells it holds (owned and ghosts), its
peak RSS, and the seconds of set-up and steps. The comparison: for every column of the time
series, max |a - b| <= 1e-10 max |b| + 1e-14 (b the 1-rank run's; the floor, in the column's
units, for columns that are zero but for round-off, e.g. the net outflow of the closed
incompressible bath); the solver's counters
(``newton_iterations``, ``krylov_iterations``) are shown apart: Newton's must be equal, the
Krylov count depends on the partition wherever the preconditioner does (AMG, ASM) and is shown,
not compared. Run serially (it starts the mpiruns itself):

    /usr/bin/python3 benchmarks/rank_equality.py [--cases 2d 3d 3d_mumps 3d_tight 3d_roundoff] [--ranks 1 2 4]

Writes benchmarks/results/rank_equality.{json,md} (``--output``), rewritten after every run.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tests"))

# a column is equal when max |a - b| <= TOLERANCE max |b| + FLOOR (as tests/test_interval.py):
# relative for columns of size, absolute (in their units: mm^3, s, ...) for those that are zero
# but for round-off, e.g. the net outflow of the closed incompressible bath (1e-15 mm^3)
TOLERANCE = 1e-10
FLOOR = 1e-14
COUNTERS = ("newton_iterations", "krylov_iterations")
CASES = {"2d": dict(dim=2, size_factor=2.0), "3d": dict(dim=3, size_factor=3.0),
         "3d_mumps": dict(dim=3, size_factor=3.0, solver=dict(linear_solver="mumps")),
         # the block solver with Newton to atol 1e-14 and the Krylov solve to 1e-10
         "3d_tight": dict(dim=3, size_factor=3.0, solver=dict(atol=1e-14, linear_rtol=1e-10)),
         # the block solver with Newton to its round-off floor (an atol it cannot reach)
         "3d_roundoff": dict(dim=3, size_factor=3.0, solver=dict(atol=1e-18, linear_rtol=1e-12))}


def case_config(case: str, mesh: dict):
    """The command's defaults in ``CASES[case]['dim']`` at the case's size factor, first cycle,
    with the ``[mesh]`` keys ``mesh`` (file or save)."""
    from porodolfinx.sneeze_config import SneezeConfig, sneeze_overrides

    spec = CASES[case]
    given = {"solver": spec["solver"]} if "solver" in spec else {}  # as if a file named them
    return (SneezeConfig().replace(**sneeze_overrides(spec["dim"], given)).replace(**given)
            .replace(mesh=dict(size_factor=spec["size_factor"], **mesh), protocol=dict(cycles=1)))


def worker(case: str, outdir: Path, mesh: dict) -> None:
    """One run in this process group: its outputs in ``outdir``, and ``outdir``/measured.json."""
    from mpi4py import MPI

    from porodolfinx.driver import Driver
    from porodolfinx.io import write_text
    from porodolfinx.sneeze import Sneeze

    comm = MPI.COMM_WORLD
    cfg = case_config(case, mesh)
    start = time.perf_counter()
    result = Driver(Sneeze(cfg, plots=False), comm, outdir=outdir, progress=False).run()
    wall = time.perf_counter() - start
    msh = result.stepper.msh
    cells = msh.topology.index_map(msh.topology.dim)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    W = result.stepper.W
    slowest = lambda value: comm.allreduce(value, op=MPI.MAX)  # noqa: E731
    measured = dict(case=case, ranks=comm.size, completed=result.completed, message=result.message,
                    steps=result.steps, unknowns=W.dofmap.index_map.size_global * W.dofmap.index_map_bs,
                    cells=cells.size_global, cells_owned=comm.gather(cells.size_local),
                    cells_held=comm.gather(cells.size_local + cells.num_ghosts),
                    peak_rss_mb=comm.gather(rss), setup_s=slowest(result.seconds["setup"]),
                    steps_s=slowest(result.seconds["steps"]), wall_s=slowest(wall), mesh=mesh)
    if comm.rank == 0:
        write_text(outdir / "measured.json", json.dumps(measured, indent=1) + "\n")


def launch(case: str, ranks: int, outdir: Path, mesh: dict, timeout: float) -> dict:
    """``mpirun -n ranks`` of the worker; its measured.json, or the failure."""
    from porodolfinx.io import read_timeseries

    from helpers import clean_env  # tests/helpers.py: without mpirun's variables, the repo on the path

    env = clean_env()
    command = ["mpirun", "-n", str(ranks), "--oversubscribe", sys.executable, str(Path(__file__).resolve()),
               "--worker", case, "--outdir", str(outdir), "--mesh", json.dumps(mesh)]
    start = time.perf_counter()
    proc = subprocess.run(command, env=env, capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0 or not (outdir / "measured.json").is_file():
        return dict(case=case, ranks=ranks, completed=False, mpirun_s=time.perf_counter() - start,
                    message=f"exit {proc.returncode}: {proc.stderr.strip()[-600:]}")
    measured = json.loads((outdir / "measured.json").read_text())
    measured["mpirun_s"] = time.perf_counter() - start
    measured["series"] = {k: v.tolist() for k, v in read_timeseries(outdir / "timeseries.csv").items()}
    return measured


def compare(run: dict, reference: dict) -> dict:
    """The worst column's relative difference (physical columns), and the counters."""
    ours, theirs = run["series"], reference["series"]
    if set(ours) != set(theirs) or len(ours["t"]) != len(theirs["t"]):
        return dict(worst_column="(the columns or rows differ)", worst_difference=np.inf, newton_equal=False)
    differences, absolute, ratio = {}, {}, {}
    for key in theirs:
        if key in COUNTERS:
            continue
        a, b = np.asarray(ours[key]), np.asarray(theirs[key])
        difference, size = float(np.abs(a - b).max()), float(np.abs(b).max())
        ratio[key] = difference / (TOLERANCE * size + FLOOR)
        if TOLERANCE * size > FLOOR:
            differences[key] = difference / size
        else:
            absolute[key] = difference
    worst = max(differences, key=differences.get)
    worst_zero = max(absolute, key=absolute.get) if absolute else None
    return dict(worst_column=worst, worst_difference=differences[worst],
                worst_zero_column=worst_zero, worst_zero_difference=absolute.get(worst_zero, 0.0),
                equal=max(ratio.values()) <= 1.0, columns_compared=len(ratio), differences=differences,
                absolute_differences=absolute,
                newton_equal=ours["newton_iterations"] == theirs["newton_iterations"],
                krylov_total=int(np.sum(ours["krylov_iterations"])),
                krylov_total_reference=int(np.sum(theirs["krylov_iterations"])))


def row(record: dict) -> str:
    if not record.get("completed"):
        return f"| {record['case']} | {record['ranks']} | failed: {record.get('message', '')[:200]} |" + " |" * 11
    held = max(record["cells_held"])
    equal = record.get("equal", True) and record.get("newton_equal", True)
    scaling = record.get("speed_up")
    return (f"| {record['case']} | {record['ranks']} | {record['cells']} | {record['unknowns']} | "
            f"{held} ({held / record['cells']:.0%}) | {max(record['peak_rss_mb']):.0f} / {sum(record['peak_rss_mb']):.0f} | "
            f"{record['setup_s']:.1f} | {record['steps_s']:.1f} | "
            + (f"{scaling:.2f} | " if scaling else "- | ")
            + (f"{record['worst_difference']:.1e} ({record['worst_column']}) | {record['worst_zero_difference']:.1e} "
               f"({record['worst_zero_column']}) | " if "worst_column" in record else "reference | | ")
            + (f"{record['krylov_total']} / {record['krylov_total_reference']} | " if "krylov_total" in record else "- | ")
            + ("yes" if equal else "NO") + " |")


def table(records: list[dict], meta: dict) -> str:
    lines = [f"Machine: {meta['machine']}, {meta['cores']} cores. Command: `{meta['command']}`.",
             "4 ranks run oversubscribed on the 2 cores (correctness, not speed).", "",
             "| case | ranks | cells | unknowns | most cells on a rank (ghosts incl.) | peak RSS MB max / sum | "
             "set-up s | steps s | speed-up of the steps | worst column: max diff / max | zero columns: max diff "
             f"| Krylov total (this / 1 rank) | equal to {TOLERANCE:g} |", "|---" * 13 + "|"]
    records = sorted(records, key=lambda r: (list(CASES).index(r["case"]), r["ranks"]))
    lines += [row(r) for r in records]
    lines += ["", f"Equal: every column within {TOLERANCE:g} of its largest value plus {FLOOR:g} (as "
              "tests/test_interval.py); columns smaller than "
              f"{FLOOR / TOLERANCE:g} (zero but for round-off) are shown by their absolute difference, the rest "
              "by the relative one. Newton's counts must be equal; the Krylov count depends on the partition "
              "where the preconditioner does and is shown, not compared.", "",
              "Cases (the command's defaults but for these; size factor and `[solver]` keys):", ""]
    shown = dict.fromkeys(r["case"] for r in records)
    lines += [f"- {case}: dim {CASES[case]['dim']}, size factor {CASES[case]['size_factor']:g}"
              + "".join(f", {key} = {value}" for key, value in CASES[case].get("solver", {}).items())
              for case in shown]
    return "\n".join(lines) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cases", nargs="+", choices=list(CASES), default=list(CASES))
    parser.add_argument("--append", action="store_true", help="keep the other cases' records of --output")
    parser.add_argument("--ranks", type=int, nargs="+", default=[1, 2, 4])
    parser.add_argument("--timeout", type=float, default=1800.0, help="seconds per run")
    parser.add_argument("--output", type=Path, default=REPO / "benchmarks" / "results" / "rank_equality.json")
    parser.add_argument("--worker", choices=list(CASES), help=argparse.SUPPRESS)
    parser.add_argument("--outdir", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--mesh", default="{}", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.worker, args.outdir, json.loads(args.mesh))
        return
    if min(args.ranks) < 1 or args.ranks[0] != 1:
        parser.error(f"--ranks {args.ranks}: the first must be 1 (the reference), all >= 1")
    from porodolfinx.io import write_text

    meta = dict(machine=f"{platform.node()} ({platform.machine()})", cores=os.cpu_count(),
                command="/usr/bin/python3 benchmarks/rank_equality.py --cases " + " ".join(args.cases)
                        + " --ranks " + " ".join(str(n) for n in args.ranks), tolerance=TOLERANCE)
    records = []
    if args.append and args.output.is_file():
        kept = json.loads(args.output.read_text())
        records = [r for r in kept["records"] if r["case"] not in args.cases]
        meta["command"] = kept["meta"]["command"] + "; then " + meta["command"]
    with tempfile.TemporaryDirectory() as tmp:
        for case in args.cases:
            mesh_file = Path(tmp) / f"{case}_mesh.msh"
            reference = None
            for ranks in args.ranks:
                if CASES[case]["dim"] == 3:  # the reference meshes and saves, the others read
                    mesh = dict(save=str(mesh_file)) if reference is None else dict(file=str(mesh_file))
                else:
                    mesh = {}
                record = launch(case, ranks, Path(tmp) / f"{case}_np{ranks}", mesh, args.timeout)
                if reference is None:
                    reference = record
                elif record.get("completed") and reference.get("completed"):
                    record.update(compare(record, reference))
                    if ranks <= (os.cpu_count() or 1):
                        record["speed_up"] = reference["steps_s"] / record["steps_s"]
                records.append(record)
                kept = [{k: v for k, v in r.items() if k != "series"} for r in records]
                write_text(args.output, json.dumps(dict(meta=meta, records=kept), indent=1) + "\n")
                write_text(args.output.with_suffix(".md"), table(records, meta))
                print(row(record), flush=True)
    print(table(records, meta), flush=True)
    failed = [r for r in records if not r.get("completed") or not r.get("equal", True)
              or not r.get("newton_equal", True)]
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()

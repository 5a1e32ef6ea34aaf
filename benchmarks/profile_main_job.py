"""Where the main job's time goes: ``porodolfinx sneeze`` (the defaults) under cProfile on each
rank, its largest cumulative entries per rank.

    mpirun -n 2 /usr/bin/python3 benchmarks/profile_main_job.py [--label NAME] [--stats DIR]

Each rank writes its pstats file into ``--stats`` (a temporary directory by default); rank 0
appends the table of ``--label`` (default: the commit) to benchmarks/results/main_job_profile.md
and its rows to main_job_profile.json, or, with ``--from-stats DIR`` (serial, no run), reads
the pstats files a run left there. A warm JIT cache is assumed (the first run compiles)."""

from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
RESULTS = REPO / "benchmarks" / "results"
# the entries the table shows: (label, pstats function name's suffix "file:line(function)" part)
ENTRIES = [("the run (driver.run)", "driver.py", "run"),
           ("linear solves (KSP.solve)", "", "<method 'solve' of 'petsc4py.PETSc.KSP' objects>"),
           ("Jacobians (assemble_jacobian)", "timestepping.py", "assemble_jacobian"),
           ("residuals (assemble_residual)", "timestepping.py", "assemble_residual"),
           ("diagnostics' integrals (TimeStepper.integral)", "timestepping.py", "integral"),
           ("outputs' records (Driver._record)", "driver.py", "_record"),
           ("the animation (FlowAnimation.close)", "sneeze_plots.py", "close"),
           ("the flow gathered at outputs (FlowAnimation.at_output)", "sneeze_plots.py", "at_output"),
           ("flow snapshots (FlowSnapshots.after_step)", "sneeze_plots.py", "after_step"),
           ("JIT lookups and compiles (dolfinx.jit.ffcx_jit)", "jit.py", "ffcx_jit")]


def rows(stats_dir: Path) -> list[dict]:
    """Per entry, the cumulative seconds and calls on each rank (the largest matching entry)."""
    out = []
    files = sorted(stats_dir.glob("rank*.pstats"))
    for label, filename, function in ENTRIES:
        per_rank = []
        for path in files:
            stats = pstats.Stats(str(path)).stats
            found = [(cum, calls) for (file, _, name), (_, calls, _, cum, _) in stats.items()
                     if name == function and file.endswith(filename)]
            per_rank.append(max(found) if found else (0.0, 0))
        out.append(dict(entry=label, seconds=[round(c, 2) for c, _ in per_rank], calls=[n for _, n in per_rank]))
    return out


def write(label: str, entries: list[dict], command: str) -> None:
    from porodolfinx.io import write_text

    record_path = RESULTS / "main_job_profile.json"
    records = json.loads(record_path.read_text())["records"] if record_path.is_file() else []
    records = [r for r in records if r["label"] != label] + [dict(label=label, command=command, entries=entries)]
    write_text(record_path, json.dumps(dict(records=records), indent=1) + "\n")
    lines = ["Where the main job's time goes (cumulative seconds under cProfile, per rank; warm JIT cache, "
             "2-core VM). Command per record below.", ""]
    for record in records:
        lines += [f"## {record['label']}", "", f"`{record['command']}`", "",
                  "| entry | seconds per rank | calls per rank |", "|---|---|---|"]
        lines += [f"| {e['entry']} | {' / '.join(f'{s:.1f}' for s in e['seconds'])} | "
                  f"{' / '.join(str(n) for n in e['calls'])} |" for e in record["entries"]]
        lines.append("")
    write_text(record_path.with_suffix(".md"), "\n".join(lines))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--label", help="the record's name (default: the commit)")
    parser.add_argument("--stats", type=Path, help="where each rank writes its pstats file")
    parser.add_argument("--from-stats", type=Path, help="tabulate the pstats files of an earlier run (no run)")
    parser.add_argument("--command", help="with --from-stats: how those files were made")
    args = parser.parse_args()
    label = args.label or subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"],
                                         capture_output=True, text=True).stdout.strip()
    if args.from_stats:
        write(label, rows(args.from_stats), args.command or f"--from-stats {args.from_stats}")
        return
    from mpi4py import MPI

    from porodolfinx.cli import main as cli

    comm = MPI.COMM_WORLD
    with tempfile.TemporaryDirectory() as tmp:
        # rank 0's directories for every rank (one machine): the stats and the run's output
        stats_dir = Path(comm.bcast(str(args.stats or tmp)))
        out = str(Path(comm.bcast(tmp)) / "sneeze")
        stats_dir.mkdir(parents=True, exist_ok=True)
        profile = cProfile.Profile()
        profile.enable()
        status = cli(["sneeze", "--output", out])
        profile.disable()
        profile.dump_stats(str(stats_dir / f"rank{comm.rank}.pstats"))
        comm.Barrier()
        if comm.rank == 0:
            write(label, rows(stats_dir), f"mpirun -n 2 /usr/bin/python3 benchmarks/profile_main_job.py --label {label}")
        comm.Barrier()
    sys.exit(status)


if __name__ == "__main__":
    main()

"""Time and memory of one step on the large periodic cube, with and without the kept preconditioner.

The case of benchmarks/preconditioner.py at its largest level (the doubly incompressible
model on the periodic unit cube, 15 cells a side: 361,588 unknowns, P2/P1), the block
solver on 2 ranks, ``--steps`` implicit-midpoint steps of dt = 0.01 from rest. Each
configuration runs in its own ``mpirun`` process (peak RSS is that run's own):

* ``fresh``: the preconditioner assembled and set up at every Newton iteration;
* ``kept``: ``[solver] reuse_preconditioner`` (assembled and set up once, kept while the
  Krylov counts stay within twice the fresh count);
* ``kept_jacobian``: that and ``reuse_jacobian`` (modified Newton: the Jacobian kept while
  each iteration still gains a factor 4).

    /usr/bin/python3 benchmarks/cube_step.py [--level 15] [--steps 3] [--ranks 2] [--configs ...]

``--configs`` runs only the named configurations and replaces their records in the JSON.

writes benchmarks/results/cube_step.json and .md: seconds per step (assembly, linear
solve), Newton and Krylov iterations, Jacobian and preconditioner set-ups, peak RSS summed
over ranks and per unknown. About 25 minutes on 2 cores at level 15.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "benchmarks"))
sys.path.insert(0, str(REPO))

from preconditioner import BASE, launch  # noqa: E402  (the same case and process launcher)

CONFIGS = {"fresh": {}, "kept": {"reuse_preconditioner": True},
           "kept_jacobian": {"reuse_preconditioner": True, "reuse_jacobian": True}}
TARGET_SECONDS_PER_STEP = 30.0
TARGET_KB_PER_UNKNOWN = 20.0


def render(records: list[dict], machine: str, command: str) -> str:
    lines = [f"Machine: {machine}. Command: `{command}`.", "",
             "| preconditioner | unknowns | ranks | steps | Newton | Krylov per Newton (mean, max) | "
             "Jacobians | preconditioner set-ups | s per step | assembly s per step | linear s per step | peak RSS MB (sum) | "
             "KB per unknown | failure |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in records:
        if "unknowns" not in r:
            lines.append(f"| {r['label']} | | {r['ranks']} | {r['steps']} | | | | | | | | | | {r.get('failure', '')} |")
            continue
        kb = 1024.0 * r["peak_rss_mb"] / r["unknowns"]
        lines.append(f"| {r['label']} | {r['unknowns']} | {r['ranks']} | {r['steps']} | {r['newton_steps']} | "
                     f"{r['krylov_its_mean']:.1f}, {r['krylov_its_max']} | {r.get('jacobian_updates', '')} | "
                     f"{r.get('preconditioner_updates', '')} | "
                     f"{r['solve_s_per_step']:.1f} | {r['assembly_s_per_step']:.1f} | {r['linear_s_per_step']:.1f} | "
                     f"{r['peak_rss_mb']:.0f} | {kb:.1f} | {r.get('failure', '')} |")
    lines += ["", f"Targets: at most {TARGET_SECONDS_PER_STEP:g} s per step with assembly at most half of it; "
              f"at most {TARGET_KB_PER_UNKNOWN:g} KB per unknown (peak RSS summed over ranks)."]
    return "\n".join(lines) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--level", type=int, default=15, help="cells per side of the cube")
    parser.add_argument("--steps", type=int, default=3)
    parser.add_argument("--ranks", type=int, default=2)
    parser.add_argument("--timeout", type=float, default=3600.0)
    parser.add_argument("--configs", nargs="+", choices=list(CONFIGS), default=list(CONFIGS))
    parser.add_argument("--output", type=Path, default=REPO / "benchmarks" / "results" / "cube_step.json")
    args = parser.parse_args()
    for name in ("level", "steps", "ranks"):
        if getattr(args, name) < 1:
            parser.error(f"--{name} {getattr(args, name)}: give 1 or more")
    from porodolfinx.io import write_text

    records = json.loads(args.output.read_text()) if args.configs != list(CONFIGS) and args.output.exists() else []
    for label in args.configs:
        spec = dict(BASE, dim=3, level=args.level, solver="block", ranks=args.ranks, steps=args.steps, sweep="h",
                    **CONFIGS[label])
        record = dict(launch(spec, args.timeout), label=label)
        records = [r for r in records if r.get("label") != label] + [record]
        records.sort(key=lambda r: list(CONFIGS).index(r["label"]))
        print(f"{label}: {record.get('failure') or '%.1f s per step' % record['solve_s_per_step']}", flush=True)
        write_text(args.output, json.dumps(records, indent=1) + "\n")
    machine = f"{platform.node()} ({platform.machine()}, {os.cpu_count()} cores)"
    command = "/usr/bin/python3 benchmarks/cube_step.py" + "".join(
        f" --{name} {getattr(args, name)}" for name, default in (("level", 15), ("steps", 3), ("ranks", 2))
        if getattr(args, name) != default) + (f" --configs {' '.join(args.configs)}" if args.configs != list(CONFIGS) else "")
    write_text(args.output.with_suffix(".md"), render(records, machine, command))


if __name__ == "__main__":
    main()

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

``--configs`` runs only the named configurations; a run replaces the record of its
configuration, level and number of steps in the JSON and keeps the others (``--level 22 --configs
kept_jacobian``: the 1,105,667-unknown step).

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
# issue 36: at most 12 s per step at 362k unknowns, assembly at most a third of it, 12 KB per unknown
TARGET_SECONDS_PER_STEP = 12.0
TARGET_ASSEMBLY_SHARE = 1.0 / 3.0
TARGET_KB_PER_UNKNOWN = 12.0
# deal.II/ASPECT's matrix-based Q2-Q1 Stokes solve with AMG (Clevenger & Heister 2019): ns per
# matrix nonzero per Krylov iteration, per core
ANCHOR_NS_PER_NONZERO = 9.0


def ns_per_nonzero(record: dict) -> float | None:
    """Core-nanoseconds of the linear solves per Jacobian nonzero per Krylov iteration (the
    preconditioner's set-ups included), or None without the nonzero count."""
    nonzeros = record.get("jacobian_nonzeros")
    iterations = sum(record.get("krylov_its", []))
    if not nonzeros or not iterations:
        return None
    return 1e9 * record["linear_s_per_step"] * record["steps"] * record["ranks"] / (iterations * nonzeros)


def after_first(record: dict) -> dict | None:
    """The mean ``wall``, ``assembly`` (matrices and residuals) and ``linear`` seconds of the steps
    after the first (each step its slowest rank's), or None for a record of one step or without
    per-step times: what a step costs in a long run, once the first Jacobian and preconditioner
    set-up are done."""
    steps = record.get("step_seconds", [])[1:]
    if not steps:
        return None
    mean = {key: sum(step[key] for step in steps) / len(steps) for key in ("wall", "assembly", "residual", "linear")}
    return dict(wall=mean["wall"], assembly=mean["assembly"] + mean["residual"], linear=mean["linear"],
                slowest=max(step["wall"] for step in steps), fastest=min(step["wall"] for step in steps))


def assembly_text(record: dict) -> str:
    """Seconds per step of assembly: matrices and residuals, or the matrices alone (marked) in
    records made before the residuals were timed."""
    if "residual_s_per_step" in record:
        return f"{record['assembly_s_per_step'] + record['residual_s_per_step']:.1f}"
    return f"{record['assembly_s_per_step']:.1f}*"


def render(records: list[dict], machine: str, command: str) -> str:
    lines = [f"Machine: {machine}. Command: `{command}`.", "",
             "| preconditioner | level | unknowns | ranks | steps | Newton | Krylov per Newton (mean, max) | "
             "Jacobians | preconditioner set-ups | s per step | assembly s per step | linear s per step | "
             "after the first step: s per step (assembly, linear; range) | peak RSS MB (sum) | "
             "KB per unknown | ns per nonzero per Krylov iteration (core) | failure |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in records:
        if "unknowns" not in r:
            lines.append(f"| {r['label']} | {r['level']} | | {r['ranks']} | {r['steps']} | | | | | | | | | | | | "
                         f"{r.get('failure', '')} |")
            continue
        later = after_first(r)
        later_text = (f"{later['wall']:.1f} ({later['assembly']:.1f}, {later['linear']:.1f}; steps "
                      f"{later['fastest']:.1f}-{later['slowest']:.1f})" if later else "")
        kb = 1024.0 * r["peak_rss_mb"] / r["unknowns"]
        ns = ns_per_nonzero(r)
        lines.append(f"| {r['label']} | {r['level']} | {r['unknowns']} | {r['ranks']} | {r['steps']} | {r['newton_steps']} | "
                     f"{r['krylov_its_mean']:.1f}, {r['krylov_its_max']} | {r.get('jacobian_updates', '')} | "
                     f"{r.get('preconditioner_updates', '')} | "
                     f"{r['solve_s_per_step']:.1f} | {assembly_text(r)} | {r['linear_s_per_step']:.1f} | "
                     f"{later_text} | {r['peak_rss_mb']:.0f} | {kb:.1f} | {'%.1f' % ns if ns else ''} | {r.get('failure', '')} |")
    lines += ["", f"Targets (level 15): at most {TARGET_SECONDS_PER_STEP:g} s per step with assembly at most "
              f"{TARGET_ASSEMBLY_SHARE:.0%} of it; at most {TARGET_KB_PER_UNKNOWN:g} KB per unknown (peak RSS summed over "
              f"ranks). Anchor: about {ANCHOR_NS_PER_NONZERO:g} ns per nonzero per iteration (deal.II/ASPECT, "
              "matrix-based Q2-Q1 Stokes with AMG, Clevenger & Heister 2019); ns here: the linear solves' seconds "
              "times ranks over (Krylov iterations times the Jacobian's nonzeros), set-ups included. Per step: the run's "
              "steps' mean; after the first step: the mean of the later steps, each its slowest rank's (the first carries "
              "the first Jacobian and preconditioner set-up, which a long run amortises). Assembly: matrices and residuals; "
              "marked *: the matrices alone (records made before the residuals were timed)."]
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

    # other configurations' and levels' records are kept (a run replaces its own)
    records = json.loads(args.output.read_text()) if args.output.exists() else []
    for label in args.configs:
        spec = dict(BASE, dim=3, level=args.level, solver="block", ranks=args.ranks, steps=args.steps, sweep="h",
                    **CONFIGS[label])
        record = dict(launch(spec, args.timeout), label=label)
        records = [r for r in records if (r.get("label"), r.get("level"), r.get("steps"))
                   != (label, args.level, args.steps)] + [record]
        records.sort(key=lambda r: (r["level"], list(CONFIGS).index(r["label"]), r["steps"]))
        print(f"{label}: {record.get('failure') or '%.1f s per step' % record['solve_s_per_step']}", flush=True)
        write_text(args.output, json.dumps(records, indent=1) + "\n")
    machine = f"{platform.node()} ({platform.machine()}, {os.cpu_count()} cores)"
    command = "/usr/bin/python3 benchmarks/cube_step.py" + "".join(
        f" --{name} {getattr(args, name)}" for name, default in (("level", 15), ("steps", 3), ("ranks", 2))
        if getattr(args, name) != default) + (f" --configs {' '.join(args.configs)}" if args.configs != list(CONFIGS) else "")
    write_text(args.output.with_suffix(".md"), render(records, machine, command))


if __name__ == "__main__":
    main()

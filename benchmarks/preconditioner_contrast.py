"""The block preconditioner against friction contrast: a layer and an inclusion of high friction.

The doubly incompressible model (K = 1, g0 = 0.5) in the walled unit box [0, 1]^d (solid fixed,
no flow through the walls) and in the periodic box [-1/2, 1/2) x [0, 1)^(d-1), driven by the muscle
patch of benchmarks/preconditioner.py at x = 0. A layer across the box (|X_0 - 0.78| < 0.06 in
the walled box) and a ball (radius 0.12 at (0.28, 0.75, ...)), both in the label X so that they
move with the solid, have the friction ``friction_contrast`` times the rest's, with tanh edges
of width 0.01 (benchmarks/preconditioner.py: ``contrast_material``); the periodic box has them
shifted by -1/2 along x. BDF2 at dt = 1e4 elastic times (the sneeze's quasi-static regime), two
steps, full Newton to residual 1e-8, every Krylov solve to relative tolerance 1e-8, 2 ranks.

Targets (issue 36): the mean Krylov iterations per Newton iteration at most 25 and at most 1.5
times the contrast-1 count, growing at most 10 % per refinement. ``--variants`` adds the same
cases with the velocity split's AMG replaced by LU (``exact_velocity``: what the AMG loses apart
from what the multiplier's Schur approximation loses) or with the Schur approximation as it was
before the Darcy product (``pointwise_laplacian``).

    /usr/bin/python3 benchmarks/preconditioner_contrast.py [--dims 2 3] [--boxes walls periodic]
        [--contrasts 1 1e2 1e3 1e4 1e6] [--levels2 16 32 64] [--levels3 4 6 8]
        [--variants default exact_velocity pointwise_laplacian] [--append]

writes benchmarks/results/preconditioner_contrast.json (one record per case, kept up to date as
the cases end) and its table preconditioner_contrast.md.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import platform
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import preconditioner as bench  # noqa: E402 (its run_case and launch run every case)

OUTPUT = REPO / "benchmarks" / "results" / "preconditioner_contrast.json"
CONTRASTS = (1.0, 1e2, 1e3, 1e4, 1e6)
LEVELS = {2: (16, 32, 64), 3: (4, 6, 8)}
BOXES = {"walls": "contrast_walls", "periodic": "contrast_periodic"}
# the preconditioner's variants: the default; LU on the velocity split (what is left is the
# multiplier's Schur approximation and, in 3D, the labels' elimination); the screened part's
# Laplacian weighted pointwise (the Schur approximation before the Darcy product)
VARIANTS = {"default": {},
            "exact_velocity": {"fieldsplit_velocity_nodal_pc_type": "lu",
                               "fieldsplit_velocity_nodal_pc_factor_mat_solver_type": "mumps"},
            "pointwise_laplacian": {"fieldsplit_mu_darcy_product": "false"}}
TARGET_MEAN, TARGET_RATIO, TARGET_GROWTH = 25.0, 1.5, 1.10


def case(dim: int, level: int, box: str, contrast: float, variant: str = "default", ranks: int = 2) -> dict:
    """The spec of one case (benchmarks/preconditioner.py's ``run_case`` reads it)."""
    return dict(bench.BASE, dim=dim, level=level, solver="block", ranks=ranks, steps=2, sweep=BOXES[box],
                scheme="bdf2", dt=1e4, friction_contrast=contrast, box=box, variant=variant,
                petsc_options=dict(VARIANTS[variant]))


def table(records: list[dict]) -> list[str]:
    """Krylov iterations per Newton iteration: a row per (dim, box, variant, level), a column per contrast."""
    contrasts = sorted({r["friction_contrast"] for r in records})
    lines = ["| dim | box | variant | level | unknowns | " + " | ".join(f"C = {c:g}" for c in contrasts)
             + " | worst / C = 1 |", "|---|---|---|---|---|" + "---|" * (len(contrasts) + 1)]
    groups = {}
    for r in records:
        groups.setdefault((r["dim"], r["box"], r["variant"], r["level"]), {})[r["friction_contrast"]] = r
    for (dim, box, variant, level), by_c in sorted(groups.items()):
        cells = []
        for c in contrasts:
            r = by_c.get(c)
            cells.append("" if r is None else (f"failed: {r['failure'][:40]}" if r.get("failure")
                                               else f"{r['krylov_its_mean']:.1f}"))
        ok = [r["krylov_its_mean"] for r in by_c.values() if not r.get("failure")]
        base = by_c.get(1.0)
        ratio = f"{max(ok) / base['krylov_its_mean']:.2f}" if base and not base.get("failure") and ok else ""
        unknowns = next((r["unknowns"] for r in by_c.values() if r.get("unknowns")), "")
        lines.append(f"| {dim} | {box} | {variant} | {level} | {unknowns} | "
                     + " | ".join(cells) + f" | {ratio} |")
    return lines


def targets(records: list[dict]) -> list[str]:
    """The issue's three targets, checked on the default rows."""
    amg = [r for r in records if r["variant"] == "default" and not r.get("failure")]
    lines = []
    if amg:
        worst = max(amg, key=lambda r: r["krylov_its_mean"])
        lines.append(f"- worst mean: {worst['krylov_its_mean']:.1f} ({worst['dim']}D {worst['box']}, level "
                     f"{worst['level']}, C = {worst['friction_contrast']:g}); target <= {TARGET_MEAN:g}: "
                     + ("met" if worst["krylov_its_mean"] <= TARGET_MEAN else "NOT met"))
    ratios, growths = [], []
    for key, group in itertools.groupby(sorted(amg, key=lambda r: (r["dim"], r["box"], r["level"])),
                                        key=lambda r: (r["dim"], r["box"], r["level"])):
        by_c = {r["friction_contrast"]: r["krylov_its_mean"] for r in group}
        if 1.0 in by_c:
            ratios.append((max(by_c.values()) / by_c[1.0], key))
    for key, group in itertools.groupby(sorted(amg, key=lambda r: (r["dim"], r["box"], r["friction_contrast"], r["level"])),
                                        key=lambda r: (r["dim"], r["box"], r["friction_contrast"])):
        growths += [(growth, key) for growth in bench._growth([r["krylov_its_mean"] for r in group])]
    if ratios:
        ratio, (dim, box, level) = max(ratios)
        lines.append(f"- worst ratio to the contrast-1 count: {ratio:.2f} ({dim}D {box}, level {level}); target <= "
                     f"{TARGET_RATIO:g}: " + ("met" if ratio <= TARGET_RATIO else "NOT met"))
    if growths:
        growth, (dim, box, contrast) = max(growths)
        lines.append(f"- worst growth per refinement: {growth:.2f}x ({dim}D {box}, C = {contrast:g}); target <= "
                     f"{TARGET_GROWTH:.2f}x: " + ("met" if growth <= TARGET_GROWTH else "NOT met"))
    return lines


def summary(records: list[dict], machine: str, command: str) -> str:
    """The table and the targets; the commands that made the records (each record keeps its own)."""
    commands = list(dict.fromkeys(r.get("command", command) for r in records))
    lines = [f"Machine: {machine}. Commands: " + "; ".join(f"`{c}`" for c in commands) + ".", "",
             "Mean Krylov iterations per Newton iteration (FGMRES to 1e-8 relative), BDF2 at dt = 1e4, two steps, "
             "2 ranks; C is `friction_contrast`, the friction of the layer and the inclusion over the rest's.", ""]
    target_lines = []
    for dim in sorted({r["dim"] for r in records}):
        target_lines += [f"{dim}D:", ""] + targets([r for r in records if r["dim"] == dim]) + [""]
        finest = max(r["level"] for r in records if r["dim"] == dim and r["variant"] == "default")
        target_lines[-1:-1] = [f"- on the finest level ({finest}) alone:"] + [
            "  " + line for line in targets([r for r in records if r["dim"] == dim and r["level"] == finest])
            if "growth" not in line]
    lines += table(records) + ["", "Variants: default (the tuned defaults); exact_velocity (LU on the velocity split: "
                               "what is left is the multiplier's Schur approximation, and in 3D the labels' "
                               "elimination); pointwise_laplacian (the screened Schur part's Laplacian weighted "
                               "pointwise, as before the Darcy product).", "",
                               "Targets (the default preconditioner):", ""] + target_lines
    failed = [r for r in records if r.get("failure")]
    if failed:
        lines += ["", "Runs that did not finish:", ""]
        lines += [f"- {r['dim']}D {r['box']} level {r['level']} C = {r['friction_contrast']:g}: {r['failure']}"
                  for r in failed]
    return "\n".join(lines) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--dims", nargs="+", type=int, choices=(2, 3), default=[2, 3])
    parser.add_argument("--boxes", nargs="+", choices=tuple(BOXES), default=list(BOXES))
    parser.add_argument("--contrasts", nargs="+", type=float, default=list(CONTRASTS))
    parser.add_argument("--levels2", nargs="+", type=int, default=list(LEVELS[2]))
    parser.add_argument("--levels3", nargs="+", type=int, default=list(LEVELS[3]))
    parser.add_argument("--variants", nargs="+", choices=tuple(VARIANTS), default=["default"],
                        help="exact_velocity: LU on the velocity split; pointwise_laplacian: the Schur part "
                             "before the Darcy product")
    parser.add_argument("--append", action="store_true", help="add the records to those in --output")
    parser.add_argument("--output", type=Path, default=OUTPUT)
    parser.add_argument("--timeout", type=float, default=1800.0, help="seconds per case before it counts as failed")
    parser.add_argument("--render", action="store_true", help="only rewrite FILE.md from the records in --output")
    args = parser.parse_args()
    from porodolfinx.io import write_text

    machine = f"{platform.node()} ({platform.machine()}, {os.cpu_count()} cores)"
    command = "/usr/bin/python3 benchmarks/preconditioner_contrast.py " + " ".join(sys.argv[1:])
    if args.render:
        records = json.loads(args.output.read_text())
        write_text(args.output.with_suffix(".md"), summary(records, machine, command.replace(" --render", "")))
        return
    levels = {2: args.levels2, 3: args.levels3}
    cases = [case(dim, level, box, contrast, variant) for variant in args.variants
             for dim in args.dims for box in args.boxes for level in levels[dim] for contrast in args.contrasts]
    records = json.loads(args.output.read_text()) if args.append and args.output.exists() else []
    start = time.perf_counter()
    for i, spec in enumerate(cases, 1):
        record = dict(bench.launch(spec, args.timeout), command=command)
        records.append(record)
        status = record.get("failure") or (f"{record['unknowns']} unknowns, {record['newton_steps']} Newton, "
                                           f"Krylov {record['krylov_its_mean']:.1f} per Newton iteration")
        print(f"[{i}/{len(cases)}, {time.perf_counter() - start:.0f} s] {spec['dim']}D {spec['box']} level "
              f"{spec['level']} C {spec['friction_contrast']:g} ({spec['variant']}): {status}", flush=True)
        write_text(args.output, json.dumps(records, indent=1) + "\n")  # nothing lost on a stop
    write_text(args.output.with_suffix(".md"), summary(records, machine, command))


if __name__ == "__main__":
    main()

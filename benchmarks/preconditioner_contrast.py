"""The block preconditioner against friction contrast: a layer and an inclusion of high friction.

The doubly incompressible model (K = 1, g0 = 0.5) in the walled unit box [0, 1]^d (solid fixed,
no flow through the walls) and in the periodic box [-1/2, 1/2) x [0, 1)^(d-1), driven by the muscle
patch of benchmarks/preconditioner.py at x = 0. A layer across the box (|X_0 - 0.78| < 0.06 in
the walled box) and a ball (radius 0.12 at (0.28, 0.75, ...)), both in the label X so that they
move with the solid, have the friction ``friction_contrast`` times the rest's, with tanh edges
(benchmarks/preconditioner.py: ``contrast_material``) of width 0.01 (``--edges fixed``: below the
cell size up to 100 cells a side) or one cell, 1/level (``--edges cells``: the friction resolved by
the mesh at every level); the periodic box has them shifted by -1/2 along x. BDF2 at dt = 1e4
elastic times (the sneeze's quasi-static regime), two steps, full Newton to residual 1e-8, every
Krylov solve to relative tolerance 1e-8, 2 ranks.

Targets (issue 36): the mean Krylov iterations per Newton iteration at most 25 and at most 1.5
times the contrast-1 count, growing at most 10 % per refinement. ``--variants`` adds the same
cases with the velocity split's AMG replaced by LU (``exact_velocity``: what the AMG loses apart
from what the multiplier's Schur approximation loses), with LU also on the two parts of the Schur
approximation (``exact_parts``: what the approximation itself loses), with the Schur approximation
as it was before the Darcy product (``pointwise_laplacian``) or with the velocity split's friction
transform, off in 3D by default (``friction_transform``), or with the 3D label split's GMRES to
1e-2 as before 2026-12-22 instead of 1e-5 (``loose_labels``).

Where the edges are below the cell size, the friction varies a million-fold inside the cells the
edges cut, and the water's friction mass int K u_f . v_f is ill-conditioned there: on the walled
3D box (4 cells, C = 1e6) its Jacobi-scaled condition number is 2.4e4, and GMRES with symmetric
Gauss-Seidel takes 604 iterations on it alone (scipy, serial; in the relative-velocity variables
the rest of the velocity block is the contrast-1 one to round-off). Resolved edges take that away.

    /usr/bin/python3 benchmarks/preconditioner_contrast.py [--dims 2 3] [--boxes walls periodic]
        [--contrasts 1 1e2 1e3 1e4 1e6] [--levels2 16 32 64] [--levels3 4 6 8] [--edges fixed cells]
        [--variants default exact_velocity exact_parts pointwise_laplacian friction_transform loose_labels]
        [--append]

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
EXACT_VELOCITY = {"fieldsplit_velocity_nodal_pc_type": "lu", "fieldsplit_velocity_nodal_pc_factor_mat_solver_type": "mumps"}
EXACT_SCHUR_PARTS = {f"fieldsplit_mu_{part}_{key}": value for part in ("laplace", "screened")
                     for key, value in (("pc_type", "lu"), ("pc_factor_mat_solver_type", "mumps"))}
VARIANTS = {"default": {},
            "exact_velocity": EXACT_VELOCITY,
            # LU on the velocity split and on the Schur approximation's two parts: what is left is
            # the approximation itself (and in 3D the labels' solve and elimination)
            "exact_parts": {**EXACT_VELOCITY, **EXACT_SCHUR_PARTS},
            "pointwise_laplacian": {"fieldsplit_mu_darcy_product": "false"},
            "friction_transform": {"fieldsplit_velocity_friction_transform": "true"},
            # the 3D label split's GMRES to 1e-2, the default before 2026-12-22 (now 1e-5; 2D: LU)
            "loose_labels": {"fieldsplit_labels_ksp_rtol": "1e-2"}}
# the regions' edges: CONTRAST_EDGE (0.01) wide at every level, or one cell wide (the friction
# resolved by the mesh at every level)
EDGES = ("fixed", "cells")
VARIANT_NOTES = {
    "default": "the tuned defaults",
    "exact_velocity": "LU on the velocity split: what is left is the multiplier's Schur approximation, and in 3D "
                      "the labels' elimination",
    "exact_parts": "LU on the velocity split and on both parts of the Schur approximation: what is left is the "
                   "approximation itself",
    "pointwise_laplacian": "the screened Schur part's Laplacian weighted pointwise, as before the Darcy product",
    "friction_transform": "the velocity split in the variables (u_f - beta u_s, u_s), as in 2D by default "
                          "(porodolfinx/preconditioner.py)",
    "loose_labels": "in 3D the label split's GMRES to 1e-2 relative, the default before 2026-12-22 (now 1e-5): "
                    "the 3D default records made before then are listed under it"}


def edges_of(record: dict) -> str:
    """A record's edges (records made before the option: ``fixed``)."""
    return record.get("edges", "fixed")
TARGET_MEAN, TARGET_RATIO, TARGET_GROWTH = 25.0, 1.5, 1.10


def case(dim: int, level: int, box: str, contrast: float, variant: str = "default", ranks: int = 2,
         edges: str = "fixed") -> dict:
    """The spec of one case (benchmarks/preconditioner.py's ``run_case`` reads it); ``edges``: the
    regions' edges :data:`bench.CONTRAST_EDGE` wide (``fixed``) or one cell, 1/level (``cells``)."""
    width = bench.CONTRAST_EDGE if edges == "fixed" else 1.0 / level
    return dict(bench.BASE, dim=dim, level=level, solver="block", ranks=ranks, steps=2, sweep=BOXES[box],
                scheme="bdf2", dt=1e4, friction_contrast=contrast, box=box, variant=variant, edges=edges,
                edge_width=width, petsc_options=dict(VARIANTS[variant]))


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
    titles = {"fixed": f"Edges {bench.CONTRAST_EDGE:g} wide at every level (below the cell size up to "
                       f"{1 / bench.CONTRAST_EDGE:.0f} cells a side)",
              "cells": "Edges one cell (1/level) wide: the friction resolved by the mesh at every level"}
    for edges in [e for e in EDGES if any(edges_of(r) == e for r in records)]:
        group = [r for r in records if edges_of(r) == edges]
        target_lines = []
        for dim in sorted({r["dim"] for r in group}):
            defaults = [r for r in group if r["dim"] == dim and r["variant"] == "default"]
            if not defaults:
                continue
            target_lines += [f"{dim}D:", ""] + targets([r for r in group if r["dim"] == dim]) + [""]
            finest = max(r["level"] for r in defaults)
            target_lines[-1:-1] = [f"- on the finest level ({finest}) alone:"] + [
                "  " + line for line in targets([r for r in group if r["dim"] == dim and r["level"] == finest])
                if "growth" not in line]
        lines += [f"## {titles[edges]}", ""] + table(group) + ["", "Targets (the default preconditioner):", ""] + target_lines
    used = [v for v in VARIANTS if any(r["variant"] == v for r in records)]
    lines += ["Variants: " + "; ".join(f"{v} ({VARIANT_NOTES[v]})" for v in used) + "."]
    loose = sorted({r["variant"] for r in records if r.get("labels_rtol") == "1e-2" and r["variant"] != "loose_labels"})
    if loose:
        lines += ["", "The 3D records of " + ", ".join(loose) + " were made with the label split's GMRES to 1e-2, "
                  "the default then (``labels_rtol`` in their records)."]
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
    parser.add_argument("--edges", nargs="+", choices=EDGES, default=["fixed"],
                        help=f"the regions' edges {bench.CONTRAST_EDGE:g} wide (fixed) or one cell wide (cells)")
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
    cases = [case(dim, level, box, contrast, variant, edges=edges) for edges in args.edges for variant in args.variants
             for dim in args.dims for box in args.boxes for level in levels[dim] for contrast in args.contrasts]
    records = json.loads(args.output.read_text()) if args.append and args.output.exists() else []
    start = time.perf_counter()
    for i, spec in enumerate(cases, 1):
        record = dict(bench.launch(spec, args.timeout), command=command)
        records.append(record)
        status = record.get("failure") or (f"{record['unknowns']} unknowns, {record['newton_steps']} Newton, "
                                           f"Krylov {record['krylov_its_mean']:.1f} per Newton iteration")
        print(f"[{i}/{len(cases)}, {time.perf_counter() - start:.0f} s] {spec['dim']}D {spec['box']} level "
              f"{spec['level']} C {spec['friction_contrast']:g} ({spec['variant']}, edges {spec['edges']}): {status}",
              flush=True)
        write_text(args.output, json.dumps(records, indent=1) + "\n")  # nothing lost on a stop
    write_text(args.output.with_suffix(".md"), summary(records, machine, command))


if __name__ == "__main__":
    main()

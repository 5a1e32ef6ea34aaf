"""Convergence of the classical poroelastic benchmarks against their analytical solutions.

For each benchmark (porodolfinx.verification: Terzaghi, Mandel, flow through a layer, the
column's waves, Cryer's sphere) and model, the errors under refinement in h (dt fixed small) and in dt (h fixed
fine), with the observed orders. Writes benchmarks/results/poroelastic.{json,md}.

    /usr/bin/python3 benchmarks/poroelastic.py            # serial
    /usr/bin/python3 benchmarks/poroelastic.py --quick    # a smoke run of the same tables
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))  # the package from this checkout, also for /usr/bin/python3

from porodolfinx import verification as v  # noqa: E402
from porodolfinx.cryer import run_cryer  # noqa: E402
from porodolfinx.run import solve_interval  # noqa: E402

RESULTS = Path(__file__).parent / "results"


def run(case: str, **kwargs) -> dict:
    cfg = getattr(v, f"{case}_config")(**kwargs)
    start = time.perf_counter()
    if case == "cryer":  # a scenario of its own; its errors are on every rank
        result = run_cryer(cfg, progress=False)
        errors = v.cryer_errors(cfg, result.series) if MPI.COMM_WORLD.rank == 0 else {}
        errors["unknowns"] = result.stepper.W.dofmap.index_map.size_global
        return {"case": case, **kwargs, "seconds": time.perf_counter() - start, **errors}
    solution = solve_interval(cfg, MPI.COMM_WORLD, progress=False)
    errors = getattr(v, f"{case}_errors")(cfg, solution) if MPI.COMM_WORLD.rank == 0 else {}
    return {"case": case, **kwargs, "seconds": time.perf_counter() - start, **errors}


def orders(rows: list[dict], key: str, size: str) -> list:
    """log(e_coarse / e_fine) / log(refinement factor) between successive rows."""
    out = [None]
    if size not in ("cells", "dt"):
        return out * len(rows)
    for a, b in zip(rows, rows[1:]):
        factor = b[size] / a[size] if size == "cells" else a[size] / b[size]
        out.append(float(np.log(a[key] / b[key]) / np.log(factor)) if a[key] > 0 and b[key] > 0 else None)
    return out


STUDIES = {
    # (case, fixed arguments, refined argument, values, error keys)
    "terzaghi_h": ("terzaghi", {"dt": 0.025, "time_factor": 0.5}, "cells", [8, 16, 32], ["pressure", "settlement"]),
    "terzaghi_dt": ("terzaghi", {"cells": 64, "time_factor": 0.5}, "dt", [0.4, 0.2, 0.1], ["pressure", "settlement"]),
    # small strain (load 1e-5: the geometric nonlinearity's floor is 0.37 of the strain) on a fine
    # mesh, so that the time error shows; the compressible matrix with a 16-unit ramp
    "terzaghi_dt_linear": ("terzaghi", {"cells": 128, "time_factor": 0.5, "load": 1e-5}, "dt", [0.4, 0.2, 0.1, 0.05],
                           ["pressure", "settlement"]),
    "terzaghi_dim": ("terzaghi", {"cells": 32, "dt": 0.05, "time_factor": 0.5}, "dim", [1, 2, 3],
                     ["pressure", "settlement"]),
    "mandel_h": ("mandel", {"dt": 0.025, "time_factor": 0.15}, "cells", [4, 8, 16], ["pressure", "settlement"]),
    "mandel_dt": ("mandel", {"cells": 16, "time_factor": 0.15}, "dt", [0.1, 0.05, 0.025], ["pressure", "settlement"]),
    # Mandel's fields are uniform in z and linear in y: 2 cells across hold them (the 2D 16 x 2 mesh
    # gives 2.1 % against 1.4 % on 16 x 16)
    "mandel_3d_slab_h": ("mandel", {"dim": 3, "dt": 0.025, "time_factor": 0.15, "cross_cells": 2}, "cells",
                         [8, 16, 32], ["pressure", "settlement"]),
    "flow_h": ("flow", {"friction": "kozeny_carman", "dt": 0.5}, "cells", [16, 32, 64],
               ["flux", "upstream_label", "pressure"]),
    "wave_h": ("wave", {"dt": 0.0125, "t_end": 20.0}, "cells", [50, 100, 200], ["arrival_time", "strain_trace",
                                                                               "displacement"]),
    # Cryer's sphere (the 3D octant): cells per radius, dt in a^2 / c, up to c t / a^2 = 0.25 (the
    # peak is near 0.04); errors over p0, the drained displacement, the peak's value and time
    "cryer_h": ("cryer", {"dt": 0.005, "time_factor": 0.25}, "cells", [4, 6, 8],
                ["pressure", "displacement", "peak_error", "peak_time_error"]),
    "cryer_dt": ("cryer", {"cells": 8, "time_factor": 0.25}, "dt", [0.02, 0.01, 0.005],
                 ["pressure", "displacement", "peak_error", "peak_time_error"]),
    # the same sphere in axisymmetric coordinates: the (r, z) quarter disc
    "cryer_axisymmetric_h": ("cryer", {"dt": 0.005, "time_factor": 0.25, "coordinates": "axisymmetric"}, "cells",
                             [4, 6, 8, 16], ["pressure", "displacement", "peak_error", "peak_time_error"]),
    "cryer_axisymmetric_dt": ("cryer", {"cells": 8, "time_factor": 0.25, "coordinates": "axisymmetric"}, "dt",
                              [0.02, 0.01, 0.005], ["pressure", "displacement", "peak_error", "peak_time_error"]),
}
SIDE_BY_SIDE = ("cryer_h", "cryer_axisymmetric_h", 8)  # the octant and the quarter disc at 8 cells per radius


def side_by_side(tables: dict) -> list[str]:
    """Cryer's sphere in 3D and in (r, z) beside the series, at the same mesh size and dt."""
    octant, disc, cells = SIDE_BY_SIDE
    lines = ["\n## Cryer's sphere: the 3D octant and the axisymmetric (r, z) quarter disc beside the series\n",
             f"{cells} cells per radius, dt = 0.005 a^2/c, up to c t/a^2 = 0.25. Errors over p0 (pressure, peak) "
             "and the drained displacement; the peak's value over p0 and its time in a^2/c.\n",
             "| model | run | unknowns | centre pressure error | displacement error | peak / p0 | series peak / p0 "
             "| peak error | peak time | series peak time | seconds |", "|---" * 11 + "|"]
    for kind in v.MODELS:
        for study, label in ((octant, "3D octant"), (disc, "axisymmetric (r, z)")):
            table = tables.get(f"{study} {kind}")
            row = next((r for r in table["rows"] if r["cells"] == cells), None) if table else None
            if row is None:
                continue
            lines.append(f"| {kind} | {label} | {row['unknowns']} | {row['pressure']:.3e} | {row['displacement']:.3e} "
                         f"| {row['peak']:.4f} | {row['peak_reference']:.4f} | {row['peak_error']:.3e} "
                         f"| {row['peak_time']:.4f} | {row['peak_time_reference']:.4f} | {row['seconds']:.1f} |")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--only", nargs="+", choices=list(STUDIES), default=None,
                        help="run these studies and merge them into the existing results")
    args = parser.parse_args()
    comm = MPI.COMM_WORLD
    tables = {}
    for name, (case, fixed, refined, values, keys) in STUDIES.items():
        if args.only and name not in args.only:
            continue
        for kind in v.MODELS:
            rows = []
            extra = {"drop": v.LARGE_DROP[kind]} if case == "flow" else {}
            if name == "terzaghi_dt_linear" and kind == "compressible_matrix":
                extra = {"ramp": 16.0}
            for value in values[:2] if args.quick else values:
                rows.append(run(case, kind=kind, **fixed, **extra, **{refined: value}))
                if comm.rank == 0:
                    print(f"{name} {kind} {refined}={value}: " + ", ".join(f"{k} {rows[-1][k]:.3e}" for k in keys),
                          flush=True)
            if comm.rank == 0:
                tables[f"{name} {kind}"] = {"refined": refined, "keys": keys, "rows": rows,
                                            "orders": {k: orders(rows, k, refined) for k in keys}}
    if comm.rank != 0:
        return
    RESULTS.mkdir(exist_ok=True)
    meta = {"machine": platform.node(), "processor": platform.processor() or platform.machine(), "ranks": comm.size,
            "command": "/usr/bin/python3 benchmarks/poroelastic.py" + (" --quick" if args.quick else "")}
    stem = "poroelastic_quick" if args.quick else "poroelastic"
    if args.only and (RESULTS / f"{stem}.json").exists():  # merge, in the order of STUDIES
        previous = json.loads((RESULTS / f"{stem}.json").read_text())["tables"]
        merged = {**previous, **tables}
        order = [f"{name} {kind}" for name in STUDIES for kind in v.MODELS]
        tables = {key: merged[key] for key in order if key in merged}
        meta["command"] = "/usr/bin/python3 benchmarks/poroelastic.py (" + ", ".join(args.only) + " rerun with --only)"
    (RESULTS / f"{stem}.json").write_text(json.dumps({"meta": meta, "tables": tables}, indent=1))
    lines = ["# Poroelastic benchmarks: errors against the analytical solutions\n",
             f"`{meta['command']}` on {meta['ranks']} rank(s). Errors as defined in porodolfinx/verification.py "
             "(pressure: max over nodes and outputs, relative to the load or p0; settlement: relative to the drained "
             "value; flux, label, strain: relative). Orders between successive rows.\n"]
    for title, table in tables.items():
        refined, keys = table["refined"], table["keys"]
        lines.append(f"\n## {title}\n")
        lines.append("| " + refined + " | " + " | ".join(f"{k} | order" for k in keys) + " | seconds |")
        lines.append("|---" * (2 + 2 * len(keys)) + "|")
        for i, row in enumerate(table["rows"]):
            cells = []
            for k in keys:
                order = table["orders"][k][i]
                cells += [f"{row[k]:.3e}", "" if order is None else f"{order:.2f}"]
            lines.append(f"| {row[refined]} | " + " | ".join(cells) + f" | {row['seconds']:.1f} |")
    lines += side_by_side(tables)
    (RESULTS / f"{stem}.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()

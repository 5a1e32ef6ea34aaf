"""Quadrature degree study: the degree beyond which the results stop changing, and what each costs.

For each case and quadrature degree q (``[fem] quadrature_degree``, every cell and facet form of
the model), the measured quantities and the assembly time per Jacobian:

* ``mms_2d_<model>``: manufactured solutions (porodolfinx.manufactured) on 8, 16 and 32 cells,
  omega = 2, 4 steps of dt = 0.0025 (the time error below the spatial one): L2 errors of every
  field at the finest level and the observed orders from 16 to 32 cells;
* ``mms_3d_doubly``: the same on 2 and 4 cells (label amplitude 0.04);
* ``pulse_1d_<model>``: the paper's pulse against the reduced equations (128 cells,
  dt = 0.00625): the relative L2 error of xi over all outputs, and the energy balance residual;
* ``sneeze_2d``: the coarse 2D sneeze (size_factor 3, dt = 20 s, BDF2; its default degree is
  2 k): the sponge volume at the end of the canal contraction, the water that left the body
  against the shrinkage, the solid volume drift.

    /usr/bin/python3 benchmarks/quadrature.py [--cases NAME ...] [--degrees Q ...]

writes benchmarks/results/quadrature.{json,md}. Serial; about 25 minutes on the workplace VM.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tests"))

from mpi4py import MPI  # noqa: E402

from porodolfinx.config import Config, config_from_dict  # noqa: E402
from porodolfinx.driver import Driver  # noqa: E402
from porodolfinx.io import write_text  # noqa: E402
from porodolfinx.manufactured import FIELD_NAMES, ManufacturedBox, ManufacturedSolution  # noqa: E402

RESULTS = REPO / "benchmarks" / "results"
KINDS = {"doubly": "doubly_incompressible", "compressible": "compressible_matrix"}
DEGREES = [3, 4, 5, 6, 8]
COMM = MPI.COMM_WORLD


def mms(kind: str, dim: int, levels: list[int], degree: int, amplitude: float) -> dict:
    solution = ManufacturedSolution(omega=2.0, amplitude=amplitude)
    errors, seconds = [], []
    for cells in levels:
        cfg = config_from_dict({
            "model": {"kind": kind, "K": 1.0, "g0": 0.5},
            "muscle": {"kind": "patch", "S0": 0.2, "W": 0.3, "T": 1.0},
            "domain": {"dim": dim}, "time": {"t_end": 0.01, "dt": 0.0025}, "output": {"interval": 0.01},
            "fem": {"quadrature_degree": degree}, "solver": {"atol": 1e-11, "rtol": 1e-11}}, Config)
        scenario = ManufacturedBox(cfg, cells, 4, solution)
        result = Driver(scenario, COMM, progress=False).run()
        if not result.completed:
            raise RuntimeError(result.message)
        errors.append(scenario.errors())
        st = result.stepper
        seconds.append(st.seconds["assembly"] / max(st.jacobian_updates, 1))
    h = [1.0 / n for n in levels]
    orders = {f: float(np.log(errors[-2][f] / errors[-1][f]) / np.log(h[-2] / h[-1])) for f in FIELD_NAMES}
    return {"values": errors[-1], "orders": orders, "assembly_s_per_jacobian": seconds[-1]}


def pulse(kind: str, degree: int) -> dict:
    from test_interval import PULSE, reference, xi_error

    from porodolfinx.run import solve_interval

    base = PULSE.replace(model=dict(kind=kind), domain=dict(cells=128), time=dict(dt=0.00625))
    sol = solve_interval(base.replace(fem=dict(quadrature_degree=degree)), COMM, progress=False)
    if not sol.completed:
        raise RuntimeError(sol.message)
    ts = sol.timeseries
    return {"values": {"xi_error": xi_error(sol, reference(base), COMM),
                       "energy_residual": float(np.abs(ts["energy_residual"]).max() / ts["work_muscle"].max())}}


def sneeze(degree: int) -> dict:
    import tempfile

    from porodolfinx.sneeze import run_sneeze
    from porodolfinx.sneeze_config import SneezeConfig
    from porodolfinx.sneeze_diagnostics import volume_check

    cfg = SneezeConfig().replace(mesh=dict(size_factor=3.0), time=dict(dt=20.0), output=dict(interval=60.0),
                                 fem=dict(quadrature_degree=degree))
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        result = run_sneeze(cfg, out, COMM, progress=False, plots=False)
        wall = time.perf_counter() - start
    if not result.completed:
        raise RuntimeError(result.message)
    check = volume_check(result.series, cfg.protocol)
    return {"values": {"sponge_volume_at_canal_end": float(result.series["sponge_volume"][check.index]),
                       "water_left_vs_shrinkage": check.mismatch, "solid_volume_drift": check.solid_drift},
            "wall_s": wall}


CASES = {
    "mms_2d_doubly": lambda q: mms(KINDS["doubly"], 2, [8, 16, 32], q, 0.08),
    "mms_2d_compressible": lambda q: mms(KINDS["compressible"], 2, [8, 16, 32], q, 0.08),
    "mms_3d_doubly": lambda q: mms(KINDS["doubly"], 3, [2, 4], q, 0.04),
    "pulse_1d_doubly": lambda q: pulse(KINDS["doubly"], q),
    "pulse_1d_compressible": lambda q: pulse(KINDS["compressible"], q),
    "sneeze_2d": sneeze,
}


def relative_changes(rows: list[dict]) -> None:
    """Each value's change relative to the highest degree's, in place."""
    top = next(row["values"] for row in reversed(rows) if "values" in row)
    for row in rows:
        if "values" in row:
            row["change"] = {k: abs(v - top[k]) / max(abs(top[k]), 1e-300) for k, v in row["values"].items()}


def markdown(results: dict, meta: dict) -> str:
    lines = [f"Machine: {meta['machine']}, {meta['ranks']} rank(s). Command: `{meta['command']}`.", "",
             "Each value's relative change against the highest degree (in parentheses: the value). "
             "Assembly: seconds per Jacobian (with its residual) at the finest level.", ""]
    for name, rows in results.items():
        keys = list(next(row["values"] for row in rows if "values" in row))
        extra = [k for k in ("orders",) if any(k in row for row in rows)]
        lines += [f"### {name}", "", "| degree | " + " | ".join(keys) + (" | orders (finest pair) " if extra else " ")
                  + "| assembly s / Jacobian | wall s |", "|---" * (len(keys) + 3 + bool(extra)) + "|"]
        for row in rows:
            if "values" not in row:
                lines.append(f"| {row['degree']} | failed: {row['failure'][:120]} |" + " |" * (len(keys) + 1 + bool(extra)))
                continue
            cells = [f"{row['change'][k]:.1e} ({row['values'][k]:.4g})" for k in keys]
            if extra:
                cells.append(", ".join(f"{row['orders'][f]:.2f}" for f in FIELD_NAMES))
            lines.append(f"| {row['degree']} | " + " | ".join(cells)
                         + f" | {row.get('assembly_s_per_jacobian', float('nan')):.3g} | {row['wall_s']:.1f} |")
        lines.append("")
    return "\n".join(lines) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cases", nargs="+", choices=list(CASES), default=list(CASES))
    parser.add_argument("--degrees", nargs="+", type=int, default=DEGREES)
    parser.add_argument("--output", type=Path, default=RESULTS / "quadrature.json")
    args = parser.parse_args()
    meta = {"machine": f"{platform.node()} ({platform.machine()})", "ranks": COMM.size,
            "command": " ".join(["/usr/bin/python3 benchmarks/quadrature.py"] + sys.argv[1:])}
    results = json.loads(args.output.read_text())["results"] if args.output.exists() else {}
    for name in args.cases:
        rows = []
        for degree in sorted(args.degrees):
            start = time.perf_counter()
            try:
                row = CASES[name](degree)
            except RuntimeError as error:  # kept with the reason (e.g. Newton stalls under-integrated)
                row = {"failure": str(error)}
            row.update(degree=degree, wall_s=row.get("wall_s", time.perf_counter() - start))
            rows.append(row)
            if COMM.rank == 0:
                print(f"{name} q={degree}: " + (", ".join(f"{k} {v:.4g}" for k, v in row["values"].items())
                                                if "values" in row else row["failure"])
                      + f" ({row['wall_s']:.0f} s)", flush=True)
        relative_changes(rows)
        results[name] = rows
        if COMM.rank == 0:
            write_text(args.output, json.dumps({"meta": meta, "results": results}, indent=1) + "\n")
            write_text(args.output.with_suffix(".md"), markdown(results, meta))


if __name__ == "__main__":
    main()

"""The 3D sponge sneeze: cost and volume bookkeeping at one or more mesh size factors.

Each size factor runs the first cycle of the protocol of ``porodolfinx sneeze --dim 3`` (rest
and one inflation-contraction cycle; its defaults otherwise,
porodolfinx/presets/sneeze_3d.toml: a quarter of the bath with mirror planes, dt = 60 s, the block
solver set up afresh at every Newton iteration, exact Newton; size factor 1 is the default mesh) in
this process group, e.g. on 2 ranks:

    mpirun -n 2 /usr/bin/python3 benchmarks/sneeze_3d.py [--factors 2 1.4 1] [--model pump_off] [--output FILE.json]

``--cycles 3`` runs the whole protocol instead; the record of ``porodolfinx sneeze --dim 3`` as it
runs by default (benchmarks/results/sneeze_3d_protocol.json) is

    mpirun -n 2 /usr/bin/python3 benchmarks/sneeze_3d.py --factors 1 --model default --cycles 3 \
        --output benchmarks/results/sneeze_3d_protocol.json

``--model pump_off`` (the default, the record in benchmarks/results/sneeze_3d.*) switches off the
pump, the water's viscosity and the osculum's plug, with k = 1e-10 m^2 and the ring at 0.2
(:data:`PUMP_OFF_3D`): the issue's target of 80 % of the contraction's decrease out through the
osculum is for the pump switched off (with it the pumped through-flow dominates that share).
``--model default`` runs the command's own 3D defaults.

and records cells, cells across the wall, unknowns, ranks, steps, Newton and Krylov iterations per step (mean,
max), assembly and linear-solve seconds per step, set-up and wall time, peak RSS per rank
and summed, and the volume checks: the solid volume's relative drift and the water that
left the body (seepage flux) against the shrinkage of the sponge at the end of the canal
contraction (volumes of the whole sponge: four times the quarter's); and the cycle's outcomes
of sneeze_summary.json: the inflation, the contraction's decrease, its share out through the
osculum, the contraction front's measured speed (prescribed: 4 um/s). Writes FILE.json and
FILE.md (default benchmarks/results/sneeze_3d.*); each record also carries the run's whole
sneeze_summary.json (``summary``) and its Newton and Krylov totals.
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import sys
import tempfile
from pathlib import Path

import numpy as np
from mpi4py import MPI

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from geometry.sponge import cells_across_wall  # noqa: E402
from porodolfinx.sneeze_config import sneeze_overrides  # noqa: E402  (the 3D defaults of the command line)
from porodolfinx.io import write_text  # noqa: E402
from porodolfinx.driver import Driver  # noqa: E402
from porodolfinx.sneeze import Sneeze  # noqa: E402
from porodolfinx.sneeze_config import SneezeConfig  # noqa: E402
from porodolfinx.sneeze_diagnostics import volume_check  # noqa: E402


# the 3D defaults before they took the 2D model (the record's configuration)
PUMP_OFF_3D = dict(material=dict(viscous_water=False, permeability=1e-10), pump=dict(enabled=False),
                   protocol=dict(osculum_closure=0.0, osculum_amplitude=0.2))
MODELS = {"pump_off": PUMP_OFF_3D, "default": {}}


def first_cycle_config(factor: float, model: str = "pump_off", cycles: int = 1) -> SneezeConfig:
    """``porodolfinx sneeze --dim 3`` at mesh size factor ``factor``, its protocol's first
    ``cycles`` cycles, with the overrides of ``MODELS[model]``."""
    return (SneezeConfig().replace(**sneeze_overrides(3, {})).replace(**MODELS[model])
            .replace(mesh=dict(size_factor=factor), protocol=dict(cycles=cycles)))


def run_with_options(cfg: SneezeConfig, comm, options: dict[str, str]):
    """(result, wall seconds) of the sneeze ``cfg`` in a temporary directory, with the PETSc
    ``options`` set under its Newton solver's prefix for this run only."""
    import time

    from petsc4py import PETSc

    from porodolfinx.sneeze import run_sneeze

    keys = [cfg.solver.prefix + "newton_" + key for key in options]
    database = PETSc.Options()
    for key, value in zip(keys, options.values()):
        database.setValue(key, value)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            path = comm.bcast(tmp if comm.rank == 0 else None)
            start = time.perf_counter()
            result = run_sneeze(cfg, path, comm, progress=False, plots=False)
            return result, time.perf_counter() - start
    finally:
        for key in keys:
            database.delValue(key)


def run(factor: float, comm, model: str = "pump_off", cycles: int = 1) -> dict:
    cfg = first_cycle_config(factor, model, cycles)
    with tempfile.TemporaryDirectory() as tmp:
        path = comm.bcast(tmp if comm.rank == 0 else None)
        scenario = Sneeze(cfg, plots=False)
        result = Driver(scenario, comm, outdir=path, progress=comm.rank == 0).run()
        written = Path(path) / "sneeze_summary.json"
        summary = json.loads(written.read_text()) if comm.rank == 0 and written.is_file() else {"cycles": []}
    summary = comm.bcast(summary)
    cycle = (summary["cycles"] or [{}])[0]
    st = result.stepper
    msh = st.msh
    steps = max(result.steps, 1)
    check = volume_check(result.series, cfg.protocol)
    krylov = np.asarray(result.series["krylov_iterations"][1:], dtype=float)
    newton = np.asarray(result.newton_per_step, dtype=float)
    per_newton = krylov / np.maximum(newton[:krylov.size], 1)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    slowest = lambda value: comm.allreduce(value, op=MPI.MAX)  # noqa: E731
    return dict(size_factor=factor, cycles=cycles, completed=result.completed, message=result.message, ranks=comm.size,
                cells=msh.topology.index_map(msh.topology.dim).size_global,
                cells_across_wall=cells_across_wall(scenario.sponge),
                unknowns=st.W.dofmap.index_map.size_global * st.W.dofmap.index_map_bs, steps=result.steps,
                newton_per_step_mean=float(newton.mean()), newton_per_step_max=int(newton.max()),
                krylov_per_newton_mean=float(per_newton.mean()), krylov_per_newton_max=float(per_newton.max()),
                assembly_s_per_step=slowest(st.seconds["assembly"]) / steps,
                linear_s_per_step=slowest(st.seconds["linear"]) / steps,
                setup_s=slowest(result.seconds["setup"]), wall_s=slowest(result.wall_time),
                peak_rss_mb_per_rank=comm.allreduce(rss, op=MPI.MAX), peak_rss_mb_sum=comm.allreduce(rss),
                preconditioner_setups=st.preconditioner_updates, jacobians=st.jacobian_updates,
                solid_volume_drift=check.solid_drift, shrinkage_mm3=check.shrinkage,
                water_left_mm3=check.water_left, water_left_vs_shrinkage=check.mismatch,
                inflation_mm3=cycle.get("inflation_volume_increase", np.nan),
                contraction_decrease_mm3=cycle.get("contraction_volume_decrease", np.nan),
                osculum_share=cycle.get("osculum_share", np.nan),
                front_um_s=(cycle.get("front_speed") or {}).get("measured_um_s", np.nan),
                newton_iterations=int(newton.sum()), krylov_iterations=int(krylov.sum()), summary=summary)


COLUMNS = [("size_factor", "size factor", "{:g}"), ("cells", "cells", "{}"),
           ("cells_across_wall", "cells across wall", "{:.1f}"), ("unknowns", "unknowns", "{}"),
           ("ranks", "ranks", "{}"), ("steps", "steps", "{}"),
           ("newton_per_step_mean", "Newton/step mean", "{:.1f}"), ("newton_per_step_max", "max", "{}"),
           ("krylov_per_newton_mean", "Krylov/Newton mean", "{:.1f}"), ("krylov_per_newton_max", "max", "{:.0f}"),
           ("assembly_s_per_step", "assembly s/step", "{:.1f}"), ("linear_s_per_step", "linear s/step", "{:.1f}"),
           ("setup_s", "set-up s", "{:.0f}"), ("wall_s", "wall s", "{:.0f}"),
           ("peak_rss_mb_per_rank", "peak RSS MB/rank", "{:.0f}"), ("peak_rss_mb_sum", "summed", "{:.0f}"),
           ("solid_volume_drift", "solid drift", "{:.1e}"), ("water_left_vs_shrinkage", "water left vs shrinkage", "{:+.1%}"),
           ("inflation_mm3", "inflation mm^3", "{:+.4f}"), ("contraction_decrease_mm3", "contraction decrease mm^3", "{:.4f}"),
           ("osculum_share", "out through the osculum", "{:.1%}"), ("front_um_s", "front um/s", "{:.2f}")]


def render(records: list[dict], meta: dict, columns=COLUMNS,
           name=lambda record: f"size factor {record['size_factor']:g}") -> str:
    """The markdown table of ``records`` (``columns``: key, title, format), then one line per
    run that stopped, naming it by ``name(record)``."""
    lines = [f"Machine: {meta['machine']}, {meta['ranks']} rank(s). Command: `{meta['command']}`.", "",
             "| " + " | ".join(title for _, title, _ in columns) + " |", "|---" * len(columns) + "|"]
    for r in records:
        lines.append("| " + " | ".join(fmt.format(r[key]) for key, _, fmt in columns) + " |")
    failed = [r for r in records if not r["completed"]]
    lines += [""] + [f"- {name(r)} stopped: {r['message']}" for r in failed]
    return "\n".join(lines) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--factors", type=float, nargs="+", default=[1.0])
    parser.add_argument("--model", choices=sorted(MODELS), default="pump_off")
    parser.add_argument("--cycles", type=int, default=1,
                        help="cycles of the protocol (3: the full protocol of porodolfinx sneeze --dim 3)")
    parser.add_argument("--output", type=Path, default=REPO / "benchmarks" / "results" / "sneeze_3d.json")
    args = parser.parse_args()
    if min(args.factors) <= 0:
        parser.error(f"--factors {args.factors}: size factors must be > 0")
    if args.cycles < 1:
        parser.error(f"--cycles {args.cycles}: must be at least 1")
    comm = MPI.COMM_WORLD
    records = []
    meta = dict(machine=f"{platform.node()} ({platform.machine()})", ranks=comm.size,
                command=f"mpirun -n {comm.size} /usr/bin/python3 benchmarks/sneeze_3d.py --factors "
                        + " ".join(f"{f:g}" for f in args.factors) + f" --model {args.model} --cycles {args.cycles}"
                        + (f" --output {args.output.resolve().relative_to(REPO)}"
                           if args.output.resolve().is_relative_to(REPO) else f" --output {args.output}"))
    for factor in args.factors:
        records.append(run(factor, comm, args.model, args.cycles))
        if comm.rank == 0:  # kept up to date: nothing lost if a finer level is stopped
            write_text(args.output, json.dumps(dict(meta=meta, records=records), indent=1) + "\n")
            write_text(args.output.with_suffix(".md"), render(records, meta))
            print(render(records, meta), flush=True)


if __name__ == "__main__":
    main()

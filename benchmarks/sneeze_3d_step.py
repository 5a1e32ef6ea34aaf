"""Where a step of the 3D default sneeze spends its time, and what the solver choices change.

``porodolfinx sneeze --dim 3`` (166,354 unknowns at size factor 1), its first ``--steps`` steps
(default 2: the rest and the osculum's contraction, ostia open), with each variant's PETSc
options (under the Newton solver's prefix) or ``[solver]`` keys; per run: Newton and Krylov
iterations, seconds of assembly (Jacobian, preconditioning matrices and the Schur parts) and
of the linear solves (set-ups included), both per Newton iteration, and the wall time of the
steps (slowest rank). Run in this process group:

    mpirun -n 2 /usr/bin/python3 benchmarks/sneeze_3d_step.py [--variants default ...] [--steps 2] [--append]

Writes benchmarks/results/sneeze_3d_step.{json,md} (``--output``), rewritten after every variant.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
from pathlib import Path

import numpy as np
from mpi4py import MPI

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

from porodolfinx.io import write_text  # noqa: E402
from sneeze_3d import first_cycle_config, render, run_with_options  # noqa: E402

AMG = "fieldsplit_velocity_nodal_pc_hypre_boomeramg_"
# name -> (PETSc options under the Newton prefix, [solver] keys)
VARIANTS = {
    "default": ({}, {}),
    "kept_preconditioner": ({}, {"reuse_preconditioner": True}),
    "no_darcy_product": ({"fieldsplit_mu_darcy_product": "false"}, {}),
    "velocity_amg_hmis": ({AMG + "coarsen_type": "HMIS", AMG + "interp_type": "ext+i", AMG + "P_max": "4"}, {}),
    "velocity_amg_aggressive": ({AMG + "coarsen_type": "HMIS", AMG + "interp_type": "ext+i", AMG + "P_max": "4",
                                 AMG + "agg_nl": "1"}, {}),
    "velocity_amg_one_sweep": ({AMG + "grid_sweeps_all": "1"}, {}),
    "one_sweep_kept_preconditioner": ({AMG + "grid_sweeps_all": "1"}, {"reuse_preconditioner": True}),
    "velocity_amg_threshold_0.8": ({AMG + "strong_threshold": "0.8"}, {}),
    "velocity_amg_threshold_0.8_one_sweep": ({AMG + "strong_threshold": "0.8", AMG + "grid_sweeps_all": "1"}, {}),
    "velocity_amg_hmis_threshold_0.8_one_sweep": ({AMG + "strong_threshold": "0.8", AMG + "grid_sweeps_all": "1",
                                                   AMG + "coarsen_type": "HMIS", AMG + "interp_type": "ext+i",
                                                   AMG + "P_max": "4"}, {}),
    "kept_jacobian": ({}, {"reuse_jacobian": True}),
    "kept_jacobian_one_sweep": ({AMG + "grid_sweeps_all": "1"}, {"reuse_jacobian": True}),
    "mumps": ({}, {"linear_solver": "mumps"}),  # the direct solve, a Jacobian at every iteration (the preset's)
    "mumps_kept_jacobian": ({}, {"linear_solver": "mumps", "reuse_jacobian": True}),  # as the 2D main job
}


def run(name: str, steps: int, comm) -> dict:
    options, solver = VARIANTS[name]
    cfg = first_cycle_config(1.0, "default").replace(time=dict(t_end=steps * 60.0), solver=solver)
    result, wall = run_with_options(cfg, comm, options)
    newton = int(np.sum(result.series["newton_iterations"]))
    krylov = int(np.sum(result.series["krylov_iterations"]))
    slowest = lambda value: comm.allreduce(value, op=MPI.MAX)  # noqa: E731
    st = result.stepper
    return dict(variant=name, options=options, solver=solver, completed=result.completed, message=result.message,
                ranks=comm.size, unknowns=st.W.dofmap.index_map.size_global * st.W.dofmap.index_map_bs,
                steps=result.steps, newton=newton, krylov=krylov, krylov_per_newton=krylov / max(newton, 1),
                assembly_s_per_newton=slowest(st.seconds["assembly"]) / max(newton, 1),
                linear_s_per_newton=slowest(st.seconds["linear"]) / max(newton, 1),
                linear_s_per_krylov=slowest(st.seconds["linear"]) / max(krylov, 1),
                steps_s=slowest(result.seconds["steps"]), wall_s=slowest(wall))


COLUMNS = [("variant", "variant", "{}"), ("steps", "steps", "{}"), ("newton", "Newton", "{}"),
           ("krylov", "Krylov", "{}"), ("krylov_per_newton", "Krylov/Newton", "{:.1f}"),
           ("assembly_s_per_newton", "assembly s/Newton", "{:.2f}"), ("linear_s_per_newton", "linear s/Newton", "{:.2f}"),
           ("linear_s_per_krylov", "linear s/Krylov", "{:.3f}"), ("steps_s", "steps s", "{:.1f}")]


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--variants", nargs="+", choices=list(VARIANTS), default=list(VARIANTS))
    parser.add_argument("--steps", type=int, default=2)
    parser.add_argument("--append", action="store_true", help="keep the other variants' records of --output")
    parser.add_argument("--output", type=Path, default=REPO / "benchmarks" / "results" / "sneeze_3d_step.json")
    args = parser.parse_args()
    if args.steps < 1:
        parser.error(f"--steps {args.steps}: give 1 or more")
    comm = MPI.COMM_WORLD
    meta = dict(machine=f"{platform.node()} ({platform.machine()})", ranks=comm.size,
                command=f"mpirun -n {comm.size} /usr/bin/python3 benchmarks/sneeze_3d_step.py --steps {args.steps} "
                        "--variants " + " ".join(args.variants))
    records = []
    if args.append and args.output.is_file():
        kept = json.loads(args.output.read_text())
        records = [r for r in kept["records"] if r["variant"] not in args.variants]
        meta["command"] = kept["meta"]["command"] + "; then " + meta["command"] + " --append"
    for name in args.variants:
        records.append(run(name, args.steps, comm))
        if comm.rank == 0:
            write_text(args.output, json.dumps(dict(meta=meta, records=records), indent=1) + "\n")
            write_text(args.output.with_suffix(".md"), render(records, meta, COLUMNS, name=lambda r: r["variant"]))
            print(render(records, meta, COLUMNS, name=lambda r: r["variant"]), flush=True)


if __name__ == "__main__":
    main()

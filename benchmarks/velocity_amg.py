"""The velocity split's algebraic multigrid alone: what its hypre settings cost and give on the
3D default sneeze's own velocity block.

Runs the first step of ``porodolfinx sneeze --dim 3`` (166,354 unknowns, ostia open), takes the
velocity block of the last preconditioning matrix as the AMG sees it (renumbered node by node,
block size 6: u_f and u_s at each P2 node), and for each variant of the BoomerAMG options (the
3D defaults of porodolfinx.preconditioner.block_options with the variant's changes) measures,
on a fixed random right-hand side: the set-up seconds, the seconds of one application (one
V-cycle, the velocity split's whole cost per outer Krylov iteration), GMRES iterations to a
relative 1e-6 with it, and the solve's seconds. The sneeze's outer counts with some of the same
variants are in benchmarks/results/sneeze_3d_step.md. Run in this process group:

    mpirun -n 2 /usr/bin/python3 benchmarks/velocity_amg.py

Writes benchmarks/results/velocity_amg.{json,md} (``--output``).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

from mpi4py import MPI

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

from porodolfinx.io import write_text  # noqa: E402
from porodolfinx.preconditioner import block_options  # noqa: E402
from sneeze_3d import first_cycle_config, render, run_with_options  # noqa: E402

NODAL = "fieldsplit_velocity_nodal_"
# name -> changes to the 3D defaults' BoomerAMG options
VARIANTS = {
    "default (Falgout, classical, threshold 0.5, 2 sweeps)": {},
    "one sweep": {"pc_hypre_boomeramg_grid_sweeps_all": "1"},
    "threshold 0.7": {"pc_hypre_boomeramg_strong_threshold": "0.7"},
    "threshold 0.8": {"pc_hypre_boomeramg_strong_threshold": "0.8"},
    "threshold 0.9": {"pc_hypre_boomeramg_strong_threshold": "0.9"},
    "threshold 0.8, one sweep": {"pc_hypre_boomeramg_strong_threshold": "0.8",
                                 "pc_hypre_boomeramg_grid_sweeps_all": "1"},
    "HMIS, ext+i, P_max 4": {"pc_hypre_boomeramg_coarsen_type": "HMIS", "pc_hypre_boomeramg_interp_type": "ext+i",
                             "pc_hypre_boomeramg_P_max": "4"},
    "HMIS, ext+i, P_max 4, threshold 0.8": {"pc_hypre_boomeramg_coarsen_type": "HMIS",
                                            "pc_hypre_boomeramg_interp_type": "ext+i",
                                            "pc_hypre_boomeramg_P_max": "4",
                                            "pc_hypre_boomeramg_strong_threshold": "0.8"},
    "nodal coarsening": {"pc_hypre_boomeramg_nodal_coarsen": "1"},
}


def velocity_block(comm):
    """The velocity block the AMG is set up on after the sneeze's first step, and the run's unknowns."""
    cfg = first_cycle_config(1.0, "default").replace(time=dict(t_end=60.0))
    result, _ = run_with_options(cfg, comm, {})
    st = result.stepper
    context = st.block.split_solvers["velocity"].getPC().getPythonContext()
    while not hasattr(context, "blocked"):  # through the translation / transported-label wrappers
        context = context.inner
    return context.blocked, st.W.dofmap.index_map.size_global * st.W.dofmap.index_map_bs


def measure(A, name: str, changes: dict, base: dict, index: int) -> dict:
    from petsc4py import PETSc

    options, prefix = PETSc.Options(), f"velocity_amg_{index}_"
    settings = {**base, **changes, "ksp_type": "gmres", "ksp_rtol": "1e-6", "ksp_max_it": "300",
                "ksp_gmres_restart": "300", "pc_hypre_boomeramg_print_statistics": "0"}
    for key, value in settings.items():
        options[prefix + key] = value
    ksp = PETSc.KSP().create(A.getComm())
    ksp.setOptionsPrefix(prefix)
    ksp.setFromOptions()
    ksp.setOperators(A)
    b, x = A.createVecLeft(), A.createVecRight()
    generator = PETSc.Random().create(A.getComm())
    generator.setSeed(7)
    b.setRandom(generator)
    start = time.perf_counter()
    ksp.setUp()
    setup = time.perf_counter() - start
    x.set(0.0)
    start = time.perf_counter()
    ksp.solve(b, x)
    solve = time.perf_counter() - start
    iterations, reason = ksp.getIterationNumber(), ksp.getConvergedReason()
    y = x.duplicate()
    start = time.perf_counter()
    for _ in range(5):
        ksp.getPC().apply(b, y)
    apply = (time.perf_counter() - start) / 5
    slowest = lambda value: A.getComm().tompi4py().allreduce(value, op=MPI.MAX)  # noqa: E731
    record = dict(variant=name, changes=changes, setup_s=slowest(setup), apply_s=slowest(apply),
                  iterations=iterations, completed=reason > 0, message=f"KSP reason {reason}", solve_s=slowest(solve))
    for key in settings:
        options.delValue(prefix + key)
    ksp.destroy()
    return record


COLUMNS = [("variant", "variant", "{}"), ("setup_s", "set-up s", "{:.2f}"), ("apply_s", "one V-cycle s", "{:.3f}"),
           ("iterations", "GMRES its to 1e-6", "{}"), ("solve_s", "solve s", "{:.2f}")]


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--output", type=Path, default=REPO / "benchmarks" / "results" / "velocity_amg.json")
    args = parser.parse_args()
    comm = MPI.COMM_WORLD
    A, unknowns = velocity_block(comm)
    info = A.getInfo()
    defaults = block_options(1e-11, 3)
    base = {key[len(NODAL):]: value for key, value in defaults.items() if key.startswith(NODAL)}
    base.pop("ksp_type", None)
    base["pc_hypre_boomeramg_numfunctions"] = str(A.getBlockSize())
    meta = dict(machine=f"{platform.node()} ({platform.machine()})", ranks=comm.size, unknowns=unknowns,
                velocity_rows=A.getSize()[0], velocity_nonzeros=int(info["nz_used"]),
                command=f"mpirun -n {comm.size} /usr/bin/python3 benchmarks/velocity_amg.py")
    records = []
    for index, (name, changes) in enumerate(VARIANTS.items()):
        records.append(measure(A, name, changes, base, index))
        if comm.rank == 0:
            text = render(records, meta, COLUMNS, name=lambda r: r["variant"])
            write_text(args.output, json.dumps(dict(meta=meta, records=records), indent=1) + "\n")
            write_text(args.output.with_suffix(".md"), text)
            print(text, flush=True)


if __name__ == "__main__":
    main()

"""Where the assembly time of one Newton iteration goes, on the periodic cube.

The doubly incompressible case of benchmarks/preconditioner.py (3D, ``--level`` cells a
side, P2/P1, block solver, its configuration) at each quadrature degree of ``--degrees``: seconds to assemble
the Jacobian J (dolfinx_mpc, and plain dolfinx without the periodic constraint), the block
preconditioner's matrix P and its screened Schur part, each on dolfinx_mpc's full pattern
and on the pattern cut to the component blocks their forms couple (what the solver uses,
:mod:`porodolfinx.sparsity`), and the residual; nonzeros of each matrix. Best of 2
assemblies each.

    /usr/bin/python3 benchmarks/assembly_profile.py [--level 6] [--degrees 4 6 8]
    mpirun -n 2 /usr/bin/python3 benchmarks/assembly_profile.py ...

writes benchmarks/results/assembly_profile.json and .md (rank 0).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "benchmarks"))
sys.path.insert(0, str(REPO))

from preconditioner import BASE, case_config  # noqa: E402  (the case of the preconditioner benchmark)


def profile(level: int, degree: int, comm) -> dict:
    import dolfinx_mpc
    from dolfinx import fem
    from mpi4py import MPI

    from porodolfinx.interval import PeriodicBox

    spec = dict(BASE, dim=3, level=level, solver="block", steps=2, sweep="h")
    cfg = case_config(spec, fem={"quadrature_degree": degree})
    start = time.perf_counter()
    st = PeriodicBox(cfg).build(comm)
    build = time.perf_counter() - start
    block = st.block

    def best(action, repeats=2):
        times = []
        for _ in range(repeats):
            comm.barrier()
            t0 = time.perf_counter()
            action()
            comm.barrier()
            times.append(time.perf_counter() - t0)
        return comm.allreduce(min(times), op=MPI.MAX)

    def full_pattern(form):  # dolfinx_mpc's own matrix: every component with every other
        return dolfinx_mpc.assemble_matrix(form, st.mpc, bcs=st.bcs)

    full_J, full_P, full_screened = (full_pattern(form) for form in (st.J, block.P_form, block.screened_form))
    plain = fem.petsc.create_matrix(st.J)

    def plain_assembly():
        plain.zeroEntries()
        fem.petsc.assemble_matrix(plain, st.J)
        plain.assemble()

    seconds = {
        "J, full pattern": best(lambda: st._assemble_matrix(st.J, full_J)),
        "J, cut pattern": best(lambda: st._assemble_matrix(st.J, st.A)),
        "J (dolfinx, no constraint)": best(plain_assembly),
        "P, full pattern": best(lambda: st._assemble_matrix(block.P_form, full_P)),
        "P, cut pattern": best(lambda: st._assemble_matrix(block.P_form, block.P)),
        "screened, full pattern": best(lambda: st._assemble_matrix(block.screened_form, full_screened)),
        "screened, cut pattern": best(lambda: st._assemble_matrix(block.screened_form, block.screened_full)),
        "residual": best(st.assemble_residual),
    }
    nonzeros = {name: int(matrix.getInfo()["nz_used"])  # getInfo sums over the ranks itself
                for name, matrix in (("J, full", full_J), ("J, cut", st.A), ("P, cut", block.P),
                                     ("screened, cut", block.screened_full))}
    unknowns = st.W.dofmap.index_map.size_global * st.W.dofmap.index_map_bs
    return dict(level=level, quadrature_degree=degree, unknowns=unknowns, ranks=comm.size,
                set_up_s=comm.allreduce(build, op=MPI.MAX), seconds=seconds, nonzeros=nonzeros)


def render(records: list[dict], machine: str, command: str) -> str:
    names = list(records[0]["seconds"])
    lines = [f"Machine: {machine}. Command: `{command}`.", "",
             "Seconds per assembly (best of 2, slowest rank):", "",
             "| level | unknowns | ranks | degree | " + " | ".join(names) + " |",
             "|---" * (4 + len(names)) + "|"]
    for r in records:
        lines.append(f"| {r['level']} | {r['unknowns']} | {r['ranks']} | {r['quadrature_degree']} | "
                     + " | ".join(f"{r['seconds'][name]:.3f}" for name in names) + " |")
    r = records[-1]
    lines += ["", "Nonzeros (summed over ranks): " + ", ".join(f"{k} {v:,}" for k, v in r["nonzeros"].items()) + "."]
    return "\n".join(lines) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--level", type=int, default=6)
    parser.add_argument("--degrees", type=int, nargs="+", default=[4, 6, 8])
    parser.add_argument("--output", type=Path, default=REPO / "benchmarks" / "results" / "assembly_profile.json")
    args = parser.parse_args()
    if args.level < 2 or min(args.degrees) < 1:
        parser.error(f"--level {args.level} --degrees {args.degrees}: give a level >= 2 and degrees >= 1")
    from mpi4py import MPI

    from porodolfinx.io import write_text

    comm = MPI.COMM_WORLD
    records = [profile(args.level, degree, comm) for degree in args.degrees]
    if comm.rank == 0:
        machine = f"{platform.node()} ({platform.machine()}, {os.cpu_count()} cores)"
        command = (("mpirun -n %d " % comm.size if comm.size > 1 else "") + "/usr/bin/python3 benchmarks/assembly_profile.py"
                   + (f" --level {args.level}" if args.level != 6 else "")
                   + (f" --degrees {' '.join(map(str, args.degrees))}" if args.degrees != [4, 6, 8] else ""))
        write_text(args.output, json.dumps(records, indent=1) + "\n")
        write_text(args.output.with_suffix(".md"), render(records, machine, command))
        print(render(records, machine, command))


if __name__ == "__main__":
    main()

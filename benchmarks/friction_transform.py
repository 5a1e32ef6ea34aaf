"""The velocity split's friction transform (porodolfinx.preconditioner, NodalVelocity), on and
off, where the friction is strongest: the ostia's closing.

2D: the coarse pumping sneeze of the tests (tests/test_sneeze.py COARSE with the pump on, the
block solver, size factor 3, dt = 20 s) over its first 300 s, through the ostia's closing
(1000 times the tissue's friction in the dermis) into the canal contraction. 3D (``--dims 2 3``):
the first cycle of ``porodolfinx sneeze --dim 3`` at size factor 3. Records, per run: Krylov
iterations per Newton iteration with the ostia open and closed (ratio of the sums over those
steps), Newton iterations, the seconds of the steps and of the linear solves (slowest rank),
and wall time. Run in this process group, e.g.

    mpirun -n 2 /usr/bin/python3 benchmarks/friction_transform.py [--dims 2 3]

Writes benchmarks/results/friction_transform.{json,md} (``--output``).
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
sys.path.insert(0, str(REPO / "tests"))
sys.path.insert(0, str(REPO / "benchmarks"))

from porodolfinx.io import write_text  # noqa: E402
from porodolfinx.sneeze_config import SneezeConfig  # noqa: E402
from sneeze_3d import first_cycle_config, render, run_with_options  # noqa: E402  (the 3D case, the table)

OPTION = "fieldsplit_velocity_friction_transform"


def case(dim: int) -> SneezeConfig:
    if dim == 2:
        from test_sneeze import COARSE

        return COARSE.replace(pump=dict(enabled=True), time=dict(t_end=300.0), solver=dict(linear_solver="block"))
    return first_cycle_config(3.0)


def run(dim: int, transform: bool, comm) -> dict:
    cfg = case(dim)
    result, wall = run_with_options(cfg, comm, {OPTION: "true" if transform else "false"})
    series = {name: np.asarray(result.series[name], dtype=float)
              for name in ("newton_iterations", "krylov_iterations", "ostia_closed")}
    took = series["newton_iterations"] > 0
    closed, open_ = took & (series["ostia_closed"] == 1), took & (series["ostia_closed"] == 0)

    def per_newton(mask):
        return float(series["krylov_iterations"][mask].sum() / max(series["newton_iterations"][mask].sum(), 1))

    slowest = lambda value: comm.allreduce(value, op=MPI.MAX)  # noqa: E731
    return dict(dim=dim, transform=transform, ranks=comm.size, completed=result.completed, message=result.message,
                steps=result.steps, newton=int(series["newton_iterations"].sum()),
                krylov_per_newton_open=per_newton(open_), krylov_per_newton_closed=per_newton(closed),
                closed_steps=int(closed.sum()), steps_s=slowest(result.seconds["steps"]),
                linear_s=slowest(result.stepper.seconds["linear"]), wall_s=slowest(wall))


COLUMNS = [("dim", "dim", "{}"), ("transform", "transform", "{}"), ("ranks", "ranks", "{}"),
           ("steps", "steps", "{}"), ("newton", "Newton", "{}"),
           ("krylov_per_newton_open", "Krylov/Newton, ostia open", "{:.1f}"),
           ("krylov_per_newton_closed", "closed", "{:.1f}"), ("closed_steps", "closed steps", "{}"),
           ("steps_s", "steps s", "{:.1f}"), ("linear_s", "linear s", "{:.1f}"), ("wall_s", "wall s", "{:.1f}")]


def table(records: list[dict], meta: dict) -> str:
    return render(records, meta, COLUMNS, name=lambda record: f"{record['dim']}D, transform {record['transform']}")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--dims", type=int, nargs="+", default=[2], choices=(2, 3))
    parser.add_argument("--output", type=Path, default=REPO / "benchmarks" / "results" / "friction_transform.json")
    args = parser.parse_args()
    comm = MPI.COMM_WORLD
    meta = dict(machine=f"{platform.node()} ({platform.machine()})", ranks=comm.size,
                command=f"mpirun -n {comm.size} /usr/bin/python3 benchmarks/friction_transform.py --dims "
                        + " ".join(str(d) for d in args.dims))
    records = []
    for dim in args.dims:
        for transform in (True, False):
            records.append(run(dim, transform, comm))
            if comm.rank == 0:  # kept up to date: nothing lost if a later run is stopped
                write_text(args.output, json.dumps(dict(meta=meta, records=records), indent=1) + "\n")
                write_text(args.output.with_suffix(".md"), table(records, meta))
    if comm.rank == 0:
        print(table(records, meta), flush=True)


if __name__ == "__main__":
    main()

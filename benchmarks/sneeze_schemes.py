"""The sneeze's volume check against dt, for both time schemes.

The coarse 2D sneeze (``[mesh] size_factor``, default 3), the protocol's first cycle (rest and
one inflation-contraction cycle, 1140 s; the volume check belongs to it) at each dt, with BDF2
and with the implicit midpoint rule. Measured at the end of the canal contraction (the largest
shrinkage): the water that left the body (the seepage rate's time integral)
against the decrease of the sponge volume, and the largest such mismatch over the run; the
shrinkage itself; the solid volume drift; Newton iterations per step.

At these steps (thousands of elastic times) the midpoint rule's stiff relaxation modes ring
undamped, so its check depends on dt erratically; BDF2 damps them, and its check converges
monotonically to the mesh's floor.

    /usr/bin/python3 benchmarks/sneeze_schemes.py [--size-factor F] [--dts 20 10 5 2.5]

writes benchmarks/results/sneeze_schemes.{json,md}. Serial; about 10 minutes.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from mpi4py import MPI  # noqa: E402

from porodolfinx.io import write_text  # noqa: E402
from porodolfinx.sneeze import run_sneeze  # noqa: E402
from porodolfinx.sneeze_config import SneezeConfig  # noqa: E402
from porodolfinx.sneeze_diagnostics import volume_check  # noqa: E402

RESULTS = REPO / "benchmarks" / "results"
COMM = MPI.COMM_WORLD


def run(size_factor: float, dt: float, scheme: str) -> dict:
    cfg = SneezeConfig().replace(mesh=dict(size_factor=size_factor), time=dict(dt=dt, scheme=scheme),
                                 output=dict(interval=60.0), protocol=dict(cycles=1))
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        result = run_sneeze(cfg, COMM.bcast(out), COMM, progress=False, plots=False)
        wall = time.perf_counter() - start
    record = dict(scheme=scheme, dt=dt, size_factor=size_factor, completed=result.completed,
                  newton_mean=float(np.mean(result.newton_per_step)), wall_s=wall)
    if not result.completed:  # a failure is a result: the table says where and why
        return dict(record, message=result.message.split(";")[0])
    check = volume_check(result.series, cfg.protocol)
    return dict(record, shrinkage=check.shrinkage, mismatch=check.mismatch, solid_drift=check.solid_drift,
                expelled=float(result.series["expelled_volume"][check.index]))


def markdown(records: list[dict], meta: dict) -> str:
    lines = [f"Machine: {meta['machine']}, {meta['ranks']} rank(s). Command: `{meta['command']}`.", "",
             f"2D sneeze at size factor {records[0]['size_factor']:g}, the default configuration's first cycle "
             "(rest and one inflation-contraction cycle, 1140 s). At the end of the canal contraction: (water "
             "that left the body - the sponge's shrinkage) / shrinkage, the shrinkage and the volume expelled "
             "through the osculum so far (mm^2 per mm depth), the solid volume drift, Newton iterations per "
             "step, wall time.", "",
             "| scheme | dt (s) | mismatch | shrinkage | expelled | solid drift | Newton / step | wall s |",
             "|---|---|---|---|---|---|---|---|"]
    for r in records:
        if not r["completed"]:
            lines.append(f"| {r['scheme']} | {r['dt']:g} | {r['message']} | | | | {r['newton_mean']:.1f} | "
                         f"{r['wall_s']:.0f} |")
            continue
        lines.append(f"| {r['scheme']} | {r['dt']:g} | {r['mismatch']:+.3e} | {r['shrinkage']:.5f} | "
                     f"{r['expelled']:.5f} | {r['solid_drift']:.1e} | {r['newton_mean']:.1f} | {r['wall_s']:.0f} |")
    return "\n".join(lines) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--size-factor", type=float, default=3.0)
    parser.add_argument("--dts", nargs="+", type=float, default=[20.0, 10.0, 5.0, 2.5])
    parser.add_argument("--schemes", nargs="+", choices=("bdf2", "midpoint"), default=["bdf2", "midpoint"])
    parser.add_argument("--output", type=Path, default=RESULTS / "sneeze_schemes.json")
    args = parser.parse_args()
    meta = {"machine": f"{platform.node()} ({platform.machine()})", "ranks": COMM.size,
            "command": " ".join(["/usr/bin/python3 benchmarks/sneeze_schemes.py"] + sys.argv[1:])}
    records = []
    for scheme in args.schemes:
        for dt in args.dts:
            records.append(run(args.size_factor, dt, scheme))
            if COMM.rank == 0:
                r = records[-1]
                outcome = f"mismatch {r['mismatch']:+.3e}" if r["completed"] else r["message"]
                print(f"{scheme} dt {dt:g}: {outcome} ({r['wall_s']:.0f} s)", flush=True)
                write_text(args.output, json.dumps({"meta": meta, "records": records}, indent=1) + "\n")
                write_text(args.output.with_suffix(".md"), markdown(records, meta))


if __name__ == "__main__":
    main()

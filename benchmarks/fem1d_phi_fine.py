"""The passive fluid label of the doubly incompressible model on fine interval meshes.

The paper's pulse case to t = 20 at dt = 0.00625, 1024 to 4096 cells, against the spectral
reduced solution on 4096 points: relative L2 errors of xi and phi and the spread of
D = (1-g0) X + g0 Y - x. phi (and D) converge at second order, xi faster (see
fem1d_convergence.md); this run shows where phi passes 1e-4.

    /usr/bin/python3 benchmarks/fem1d_phi_fine.py [--output FILE.json]
"""

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))  # the package from this checkout, also for /usr/bin/python3

from porodolfinx.config import Config  # noqa: E402
from porodolfinx.run import solve_interval  # noqa: E402
from porodolfinx.io import write_text  # noqa: E402
from porodolfinx.reduced1d import solve_reduced  # noqa: E402

REFERENCE_CELLS = 4096


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--cells", type=int, nargs="+", default=[1024, 2048, 4096])
    parser.add_argument("--output", type=Path, default=Path(__file__).parent / "results" / "fem1d_phi_fine.json")
    args = parser.parse_args()
    base = Config().replace(model=dict(kind="doubly_incompressible"), muscle=dict(kind="pulse"),
                            time=dict(t_end=20.0, dt=0.00625), output=dict(interval=1.0))
    start = time.perf_counter()
    ref = solve_reduced(base.replace(domain=dict(cells=REFERENCE_CELLS), reduced=dict(rtol=1e-11, atol=1e-13)),
                        progress=False)
    print(f"reference: {time.perf_counter() - start:.0f} s", flush=True)
    records = []
    for n in args.cells:
        start = time.perf_counter()
        sol = solve_interval(base.replace(domain=dict(cells=n)), progress=False)
        stride = REFERENCE_CELLS // n
        err = {f: float(np.linalg.norm(getattr(sol, f) - getattr(ref, f)[:, ::stride])
                        / np.linalg.norm(getattr(ref, f)[:, ::stride])) for f in ("xi", "phi")}
        records.append(dict(cells=n, dt=base.time.dt, error_xi=err["xi"], error_phi=err["phi"],
                            D_spread=float(sol.timeseries["D_spread"].max()), seconds=time.perf_counter() - start))
        print(records[-1], flush=True)
    for prev, rec in zip(records, records[1:]):
        rec["order_phi"] = float(np.log(prev["error_phi"] / rec["error_phi"]) / np.log(rec["cells"] / prev["cells"]))
        rec["order_D"] = float(np.log(prev["D_spread"] / rec["D_spread"]) / np.log(rec["cells"] / prev["cells"]))
    meta = dict(machine=f"{platform.node()} ({platform.machine()})",
                command="/usr/bin/python3 benchmarks/fem1d_phi_fine.py")
    write_text(args.output, json.dumps(dict(meta=meta, records=records), indent=1) + "\n")
    lines = ["| cells | dt | rel. L2 error xi | rel. L2 error phi | order phi | D spread | order D | s |",
             "|---|---|---|---|---|---|---|---|"]
    for r in records:
        lines.append(f"| {r['cells']} | {r['dt']} | {r['error_xi']:.2e} | {r['error_phi']:.2e} | "
                     f"{r.get('order_phi', float('nan')):.2f} | {r['D_spread']:.2e} | {r.get('order_D', float('nan')):.2f} "
                     f"| {r['seconds']:.0f} |")
    write_text(args.output.with_suffix(".md"), "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()

"""Convergence of the reduced 1D solver: central differences against a spectral reference.

Paper pulse case (S0 = 0.1, W = 1, T = 1, g0 = 0.5, K = 1, alpha = beta = 1, L = 10)
to t = 20, both models. Also reports momentum drift, D_spread and energy residual of the
spectral runs, and run times.

    /usr/bin/python3 benchmarks/reduced1d_convergence.py [--output benchmarks/results/reduced1d_convergence.json]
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
from porodolfinx.io import write_text  # noqa: E402
from porodolfinx.reduced1d import solve_reduced  # noqa: E402

REFERENCE_CELLS = 2048
CELLS = [64, 128, 256, 512, 1024]


def run(cfg):
    start = time.perf_counter()
    sol = solve_reduced(cfg, progress=False)
    return sol, time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--output", type=Path, default=Path(__file__).parent / "results" / "reduced1d_convergence.json")
    args = parser.parse_args()
    base = Config().replace(muscle=dict(kind="pulse"), time=dict(t_end=20.0), output=dict(interval=0.5),
                            reduced=dict(integrator="DOP853", rtol=1e-11, atol=1e-13))
    records = []
    for model in ("compressible_matrix", "doubly_incompressible"):
        ref, ref_time = run(base.replace(model=dict(kind=model), domain=dict(cells=REFERENCE_CELLS)))
        scale = np.abs(ref.xi).max()
        previous = None
        for derivative in ("central", "spectral"):
            previous = None
            for n in CELLS:
                sol, seconds = run(base.replace(model=dict(kind=model), domain=dict(cells=n),
                                                reduced=dict(derivative=derivative)))
                stride = REFERENCE_CELLS // n
                err_xi = float(np.abs(sol.xi - ref.xi[:, ::stride]).max() / scale)
                err_phi = float(np.abs(sol.phi - ref.phi[:, ::stride]).max() / np.abs(ref.phi).max())
                ts = sol.timeseries
                record = dict(model=model, derivative=derivative, cells=n, error_xi=err_xi, error_phi=err_phi,
                              order_xi=None if previous is None else float(np.log2(previous / err_xi)),
                              momentum_drift=float(np.abs(ts["M"]).max()),
                              energy_residual=float(np.abs(ts["energy_residual"]).max()),
                              D_spread=float(ts["D_spread"].max()) if "D_spread" in ts else None,
                              seconds=seconds)
                previous = err_xi
                records.append(record)
                print(record, flush=True)
    meta = dict(machine=f"{platform.node()} ({platform.processor() or platform.machine()})",
                reference_cells=REFERENCE_CELLS, case="paper pulse, t_end = 20, DOP853 rtol 1e-11")
    write_text(args.output, json.dumps(dict(meta=meta, records=records), indent=1))
    lines = ["| model | derivative | cells | rel. max error xi | order | rel. max error phi | |M| max | s |",
             "|---|---|---|---|---|---|---|---|"]
    for r in records:
        order = "" if r["order_xi"] is None else f"{r['order_xi']:.2f}"
        lines.append(f"| {r['model']} | {r['derivative']} | {r['cells']} | {r['error_xi']:.2e} | {order} | "
                     f"{r['error_phi']:.2e} | {r['momentum_drift']:.1e} | {r['seconds']:.1f} |")
    write_text(args.output.with_suffix(".md"), "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()

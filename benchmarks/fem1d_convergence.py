"""FEniCSx interval mode against the spectral reduced solution (the reference).

Both models, the paper's pulse case (to t = 20) and a non-resonant travelling wave (to
t = 100): relative L2 errors of xi and phi over all output times, for a sweep in the
number of cells at a small dt and a sweep in dt at a fine mesh, with observed orders;
invariants (momentum drift, D spread, energy residual) and run times.

    /usr/bin/python3 benchmarks/fem1d_convergence.py [--quick] [--output FILE.json]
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

REFERENCE_CELLS = 1024
WAVES = {"compressible_matrix": dict(kind="travelling", S0=0.05, U=0.5),
         "doubly_incompressible": dict(kind="travelling", S0=0.1, U=1.0)}


def rel_l2(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="short times and small sweeps (a minute)")
    parser.add_argument("--output", type=Path, default=Path(__file__).parent / "results" / "fem1d_convergence.json")
    args = parser.parse_args()
    if args.quick:
        cases = {"pulse": (dict(kind="pulse"), 4.0)}
        cells, dts, fine_cells, small_dt = [32, 64, 128], [0.2, 0.1, 0.05], 256, 0.0125
    else:
        cases = {"pulse": (dict(kind="pulse"), 20.0), "travelling": (None, 100.0)}
        cells, dts, fine_cells, small_dt = [64, 128, 256, 512], [0.1, 0.05, 0.025], 1024, 0.00625
    records = []
    for model in ("compressible_matrix", "doubly_incompressible"):
        for case, (muscle, t_end) in cases.items():
            muscle = muscle or WAVES[model]
            base = Config().replace(model=dict(kind=model), muscle=muscle, time=dict(t_end=t_end),
                                    output=dict(interval=t_end / 20))
            ref = solve_reduced(base.replace(domain=dict(cells=REFERENCE_CELLS),
                                             reduced=dict(rtol=1e-11, atol=1e-13)), progress=False)
            sweeps = [("h", n, small_dt) for n in cells] + [("dt", fine_cells, dt) for dt in dts]
            for sweep, n, dt in sweeps:
                cfg = base.replace(domain=dict(cells=n), time=dict(dt=dt))
                start = time.perf_counter()
                sol = solve_interval(cfg, progress=False)
                seconds = time.perf_counter() - start
                stride = REFERENCE_CELLS // n
                ts = sol.timeseries
                rec = dict(model=model, case=case, sweep=sweep, cells=n, dt=dt, t_end=t_end, completed=sol.completed,
                           error_xi=rel_l2(sol.xi, ref.xi[:, ::stride]), error_phi=rel_l2(sol.phi, ref.phi[:, ::stride]),
                           momentum_drift=float(np.abs(ts["M"]).max() / np.abs(ts["M_s"]).max()),
                           energy_residual=float(np.abs(ts["energy_residual"]).max()
                                                 / max(ts["work_muscle"].max(), ts["E"].max())),
                           D_spread=float(ts["D_spread"].max()) if "D_spread" in ts else None,
                           newton_mean=float(ts["newton_iterations"][1:].mean()), seconds=seconds)
                records.append(rec)
                print(rec, flush=True)
    for rec in records:  # observed orders within each sweep
        same = [r for r in records if all(r[k] == rec[k] for k in ("model", "case", "sweep"))]
        i = same.index(rec)
        if i:
            prev = same[i - 1]
            ratio = prev["cells"] / rec["cells"] if rec["sweep"] == "h" else rec["dt"] / prev["dt"]
            rec["order_xi"] = float(np.log(prev["error_xi"] / rec["error_xi"]) / np.log(1 / ratio))
    meta = dict(machine=f"{platform.node()} ({platform.machine()}, 2 cores)", reference=f"spectral reduced solver, "
                f"{REFERENCE_CELLS} points, DOP853 rtol 1e-11", degree=Config().fem.degree, quick=args.quick)
    write_text(args.output, json.dumps(dict(meta=meta, records=records), indent=1))
    lines = ["| model | case | sweep | cells | dt | rel. L2 error xi | order | rel. L2 error phi | "
             "M drift / max abs(M_s) | energy residual | D spread | s |", "|" + "---|" * 12]
    for r in records:
        order = f"{r['order_xi']:.2f}" if "order_xi" in r else ""
        spread = "" if r["D_spread"] is None else f"{r['D_spread']:.1e}"
        lines.append(f"| {r['model']} | {r['case']} | {r['sweep']} | {r['cells']} | {r['dt']} | {r['error_xi']:.2e} | "
                     f"{order} | {r['error_phi']:.2e} | {r['momentum_drift']:.1e} | {r['energy_residual']:.1e} | "
                     f"{spread} | {r['seconds']:.1f} |")
    write_text(args.output.with_suffix(".md"), "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()

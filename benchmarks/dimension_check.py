"""Dimension check of the one code path: periodic strips/slabs with data independent of
the transverse coordinates against the 1D FEniCSx solution.

* 2D quadrilaterals and 3D hexahedra (tensor-product elements contain the 1D solution):
  equal to the 1D run to round-off;
* 2D triangles (square cells, 2 across): the difference shrinks at the design rate.

Doubly incompressible model, the paper's pulse, shear = 0 (the potential of a body
strained along one axis then reduces exactly to the 1D one).

    /usr/bin/python3 benchmarks/dimension_check.py [--output FILE.json]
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

BASE = Config().replace(model=dict(kind="doubly_incompressible", shear=0.0), muscle=dict(kind="pulse"),
                        time=dict(t_end=2.0, dt=0.05), output=dict(interval=0.5))


def compare(cfg_1d, cfg_nd):
    one = solve_interval(cfg_1d, progress=False)
    start = time.perf_counter()
    other = solve_interval(cfg_nd, progress=False)
    seconds = time.perf_counter() - start
    return dict(dim=cfg_nd.domain.dim, cell=cfg_nd.domain.cell, cells=cfg_nd.domain.cells,
                cross_cells=cfg_nd.domain.cross_cells, steps=other.steps,
                max_rel_diff_xi=float(np.abs(other.xi - one.xi).max() / np.abs(one.xi).max()),
                rel_l2_diff_xi=float(np.linalg.norm(other.xi - one.xi) / np.linalg.norm(one.xi)),
                max_rel_diff_E=float(np.abs(other.timeseries["E"] - one.timeseries["E"]).max()
                                     / np.abs(one.timeseries["E"]).max()),
                momentum=float(np.abs(other.timeseries["M"]).max()), seconds=seconds)


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--output", type=Path, default=Path(__file__).parent / "results" / "dimension_check.json")
    args = parser.parse_args()
    records = [compare(BASE.replace(domain=dict(cells=32)),
                       BASE.replace(domain=dict(cells=32, dim=2, cell="tensor")))]
    print(records[-1], flush=True)
    for n in (16, 32, 64, 128):
        records.append(compare(BASE.replace(domain=dict(cells=n)),
                               BASE.replace(domain=dict(cells=n, dim=2, cell="simplex", width=2 * 20.0 / n))))
        print(records[-1], flush=True)
    short = dict(time=dict(t_end=0.3, dt=0.1), output=dict(interval=0.1))
    records.append(compare(BASE.replace(domain=dict(cells=8), **short),
                           BASE.replace(domain=dict(cells=8, dim=3, cell="tensor"), **short)))
    print(records[-1], flush=True)
    tri = [r for r in records if r["cell"] == "simplex"]
    for a, b in zip(tri, tri[1:]):
        b["order"] = float(np.log2(a["rel_l2_diff_xi"] / b["rel_l2_diff_xi"]))
    meta = dict(machine=f"{platform.node()} ({platform.machine()}, 2 cores)", case="doubly incompressible pulse")
    write_text(args.output, json.dumps(dict(meta=meta, records=records), indent=1))
    lines = ["| dim | cell | cells | steps | max rel. diff xi | rel. L2 diff xi | order | max rel. diff E | |M| | s |",
             "|" + "---|" * 10]
    for r in records:
        order = f"{r['order']:.2f}" if "order" in r else ""
        lines.append(f"| {r['dim']} | {r['cell']} | {r['cells']} x {r['cross_cells']} | {r['steps']} | "
                     f"{r['max_rel_diff_xi']:.2e} | {r['rel_l2_diff_xi']:.2e} | {order} | {r['max_rel_diff_E']:.2e} | "
                     f"{r['momentum']:.1e} | {r['seconds']:.1f} |")
    write_text(args.output.with_suffix(".md"), "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()

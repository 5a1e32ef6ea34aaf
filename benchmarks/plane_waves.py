"""Plane-wave dispersion against the linearised equations, over mesh levels, in 2D and 3D.

The test suite (tests/test_waves.py) checks one level per case: the oblique 2D wave on 16 x 16
cells and a 3D wave along x through a thin bar. This study adds the refinement of the 2D
errors and the oblique 3D wave (k = 2 pi (1, 1, 0) in [-1/2, 1/2] x [0, 1] x [0, 1/4], 12 x 12 x 2
cells, 38k unknowns), which is too slow for CI. The reference, the run and the Prony fit are
those of the test (see its docstring).

    /usr/bin/python3 benchmarks/plane_waves.py [--quick]

writes benchmarks/results/plane_waves.{json,md}. About 15 minutes on 2 cores (--quick: 2D only).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(REPO), str(REPO / "tests")]
import test_waves as waves  # noqa: E402

RESULTS = REPO / "benchmarks" / "results"
CASES = [("doubly_incompressible", "longitudinal"), ("doubly_incompressible", "transverse"),
         ("compressible_matrix", "longitudinal"), ("compressible_matrix", "transverse")]


def measure(kind: str, polarisation: str, d: int, box, wave_number) -> dict:
    from mpi4py import MPI

    waves.BOX[d], waves.WAVE_NUMBER[d] = box, np.asarray(wave_number, float)
    A = waves.modal_matrix(kind, polarisation, d)
    exact = waves.the_wave(A)
    start = time.perf_counter()
    dt, samples = waves.simulate(kind, polarisation, d, MPI.COMM_WORLD)
    fitted = waves.prony(dt, samples, len(A))
    wave = fitted[np.argmin(np.abs(fitted - exact))]
    return dict(kind=kind, polarisation=polarisation, dim=d, cells=box[2], wave_number=list(wave_number),
                omega=exact.imag, delta=-exact.real, omega_computed=wave.imag, delta_computed=-wave.real,
                omega_error=abs(wave.imag - exact.imag) / exact.imag,
                delta_error=abs(wave.real - exact.real) / abs(exact.real), seconds=time.perf_counter() - start)


def study(quick: bool) -> list[dict]:
    square = 2 * np.pi * np.array([1.0, 1.0])
    runs = []
    for n in (8, 16, 32):
        for kind, polarisation in CASES:
            runs.append(measure(kind, polarisation, 2, ([-0.5, 0.0], [0.5, 1.0], [n, n]), square))
    if not quick:
        for kind, polarisation in CASES[:3]:
            runs.append(measure(kind, polarisation, 3, ([-0.5, 0.0, 0.0], [0.5, 0.25, 0.25], [12, 2, 2]),
                                [2 * np.pi, 0.0, 0.0]))
            runs.append(measure(kind, polarisation, 3, ([-0.5, 0.0, 0.0], [0.5, 1.0, 0.25], [12, 12, 2]),
                                [2 * np.pi, 2 * np.pi, 0.0]))
    return runs


def table(runs: list[dict]) -> str:
    lines = ["| model | wave | dim | cells | k | omega | error | delta | error | s |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        k = "oblique" if np.count_nonzero(r["wave_number"]) > 1 else "along x"
        lines.append(f"| {r['kind']} | {r['polarisation']} | {r['dim']}D | {'x'.join(map(str, r['cells']))} | {k} | "
                     f"{r['omega']:.5f} | {r['omega_error']:.1e} | {r['delta']:.5f} | {r['delta_error']:.1e} | "
                     f"{r['seconds']:.0f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="2D levels only")
    args = parser.parse_args()
    from mpi4py import MPI

    runs = study(args.quick)
    if MPI.COMM_WORLD.rank == 0:
        meta = dict(machine=platform.node(), cpus=2, ranks=MPI.COMM_WORLD.size, parameters=waves.MATERIAL,
                    amplitude=waves.AMPLITUDE, command="/usr/bin/python3 benchmarks/plane_waves.py")
        RESULTS.mkdir(exist_ok=True)
        (RESULTS / "plane_waves.json").write_text(json.dumps(dict(meta=meta, runs=runs), indent=1) + "\n")
        text = ("# Plane-wave frequency and damping against the linearised equations\n\n"
                f"`{meta['command']}`; parameters {waves.MATERIAL}, amplitude {waves.AMPLITUDE}. Relative errors of the "
                "wave's frequency omega and damping rate delta (Prony fit of the mode amplitude, midpoint rule's "
                "Cayley map undone).\n\n" + table(runs) + "\n")
        (RESULTS / "plane_waves.md").write_text(text)
        print(text)


if __name__ == "__main__":
    main()

"""MUMPS under Debian's reference BLAS and under OpenBLAS, against the block solver.

Debian's default ``libblas.so.3`` is the netlib reference implementation. MUMPS spends
its factorisation in dense BLAS-3 kernels on the frontal matrices, so its speed, and so
the MUMPS column of ``benchmarks/results/preconditioner.json``, depends on which BLAS the
alternatives system points to. This study reruns cases of that benchmark (same
``run_case``, same specs) with an optimised BLAS loaded through ``LD_LIBRARY_PATH``: the
system is left as it is. Single-threaded OpenBLAS (``libopenblas0-serial``), so that two
MPI ranks do not oversubscribe the two cores:

    cd /tmp && apt-get download libopenblas0-serial && dpkg-deb -x libopenblas0-serial_*.deb openblas
    /usr/bin/python3 benchmarks/mumps_blas.py --blas-dir /tmp/openblas/usr/lib/x86_64-linux-gnu/openblas-serial

writes ``benchmarks/results/mumps_blas.json`` (the new records) and ``.md`` (each next to
the system-BLAS record of the same case from ``--reference``).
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
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

from preconditioner import BASE, launch  # noqa: E402

# (dim, level, solver, ranks, time limit in s, Newton solver options): the preconditioner
# benchmark's largest MUMPS cases, its 3D 10-cell cube that MUMPS could not finish there
# (with our workspace margin ICNTL(14) = 200 and with MUMPS's own 20), and the block
# solver at the same sizes, a control: its ILU and AMG make no dense BLAS calls, so it
# runs under both BLAS here, back to back
CASES = [(2, 64, "mumps", 1, 1800, {}), (2, 64, "mumps", 2, 1800, {}),
         (2, 64, "block", 1, 600, {}), (2, 64, "block", 2, 600, {}),
         (3, 6, "mumps", 1, 1800, {}), (3, 6, "mumps", 2, 1800, {}),
         (3, 6, "block", 1, 600, {}), (3, 6, "block", 2, 600, {}),
         (3, 10, "mumps", 2, 2400, {}), (3, 10, "mumps", 2, 2400, {"mat_mumps_icntl_14": 20}),
         (3, 10, "block", 2, 600, {})]
KEYS = ("dim", "level", "solver", "ranks", "dt", "K", "g0", "sweep", "petsc_options")


def same_case(a: dict, b: dict) -> bool:
    return all(a.get(key, {} if key == "petsc_options" else None) == b.get(key, {} if key == "petsc_options" else None)
               for key in KEYS)


def markdown(records: list[dict], reference: list[dict], machine: str, command: str) -> str:
    lines = [f"Machine: {machine}. Command: `{command}`.", "",
             "Linear solve per time step (2 Newton-Krylov steps of the preconditioner benchmark's doubly "
             "incompressible periodic box, dt = 0.01), s:", "",
             "The system-BLAS column is measured here for the block solver and taken from the preconditioner "
             "benchmark's records for MUMPS.", "",
             "| dim | level | unknowns | solver | options | ranks | system BLAS | OpenBLAS | speed-up | peak RSS MB | "
             "MUMPS / block, OpenBLAS |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    optimised = [r for r in records if r.get("environment") == "openblas"]
    block = {(r["dim"], r["level"], r["ranks"]): r for r in optimised if r["solver"] == "block" and not r.get("failure")}
    system = [r for r in records if r.get("environment") == "system"]
    for r in optimised:
        old = next((o for o in system + reference if same_case(o, r)), None)
        before = ("not run" if old is None else f"failed: {old['failure'][:50]}" if old.get("failure")
                  else f"{old['linear_s_per_step']:.2f}")
        options = " ".join(f"{k} {v}" for k, v in r.get("petsc_options", {}).items())
        head = f"| {r['dim']} | {r['level']} | {r.get('unknowns', '')} | {r['solver']} | {options} | {r['ranks']} | {before} | "
        if r.get("failure"):
            lines.append(head + f"failed: {r['failure']} | | {r.get('peak_rss_mb', 0):.0f} | |")
            continue
        control = block.get((r["dim"], r["level"], r["ranks"]))
        ratio = (f"{r['linear_s_per_step'] / control['linear_s_per_step']:.1f}x"
                 if r["solver"] == "mumps" and control else "")
        speed_up = f"{old['linear_s_per_step'] / r['linear_s_per_step']:.1f}x" if old and not old.get("failure") else ""
        lines.append(head + f"{r['linear_s_per_step']:.2f} | {speed_up} | {r['peak_rss_mb']:.0f} | {ratio} |")
    libraries = sorted({r.get("blas", "") for r in records if r.get("blas")})
    lines += ["", "BLAS loaded in these runs: " + "; ".join(libraries) + "."]
    return "\n".join(lines) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--blas-dir", type=Path, required=True,
                        help="a directory holding an optimised libblas.so.3 and liblapack.so.3")
    parser.add_argument("--reference", type=Path, default=REPO / "benchmarks" / "results" / "preconditioner.json",
                        help="records of the same cases with the system BLAS")
    parser.add_argument("--output", type=Path, default=REPO / "benchmarks" / "results" / "mumps_blas.json")
    args = parser.parse_args()
    if not (args.blas_dir / "libblas.so.3").is_file():
        parser.error(f"--blas-dir {args.blas_dir}: no libblas.so.3 there")
    from porodolfinx.io import write_text

    environment = {"LD_LIBRARY_PATH": os.pathsep.join(filter(None, [str(args.blas_dir.resolve()),
                                                                  os.environ.get("LD_LIBRARY_PATH")])),
                   "OPENBLAS_NUM_THREADS": "1"}
    reference = json.loads(args.reference.read_text())
    records = []
    start = time.perf_counter()
    runs = [(case, name) for case in CASES for name in (("system", "openblas") if case[2] == "block" else ("openblas",))]
    for i, ((dim, level, solver, ranks, limit, options), name) in enumerate(runs, 1):
        spec = dict(BASE, dim=dim, level=level, solver=solver, ranks=ranks, steps=2, sweep="h")
        if options:
            spec["petsc_options"] = options
        record = dict(launch(spec, limit, environment if name == "openblas" else None), environment=name)
        records.append(record)
        status = record.get("failure") or f"{record['linear_s_per_step']:.2f} s linear per step, blas {record['blas']}"
        print(f"[{i}/{len(runs)}, {time.perf_counter() - start:.0f} s] {dim}D level {level} {solver} {options or ''} "
              f"ranks {ranks}, {name} BLAS: {status}", flush=True)
        write_text(args.output, json.dumps(records, indent=1) + "\n")
    machine = f"{platform.node()} ({platform.machine()}, {os.cpu_count()} cores)"
    command = f"/usr/bin/python3 benchmarks/mumps_blas.py --blas-dir {args.blas_dir}"
    write_text(args.output.with_suffix(".md"), markdown(records, reference, machine, command))


if __name__ == "__main__":
    main()

"""The BLAS this process runs on.

MUMPS spends its factorisation in dense BLAS-3 kernels on the frontal matrices, so its speed
depends on which ``libblas.so.3`` Debian's alternatives select: on the netlib reference
implementation (Debian's default) it is 3-7x slower than on OpenBLAS
(benchmarks/results/mumps_blas.md). ``scripts/setup.sh`` installs ``libopenblas0-serial``.
"""

from __future__ import annotations

import os

REFERENCE_BLAS = "/blas/libblas.so"  # Debian's netlib build: /usr/lib/<arch>/blas/libblas.so.3.*


def loaded_blas() -> str:
    """The files behind the BLAS libraries mapped into this process ("unknown" if none is)."""
    with open("/proc/self/maps") as maps:
        names = {line.split()[-1] for line in maps if "/" in line}
    paths = {path for path in names if path.rsplit("/", 1)[-1].startswith(("libblas", "libopenblas", "libmkl"))}
    return ", ".join(sorted(os.path.realpath(path) for path in paths)) or "unknown"


def reference_blas_note(linear_solver: str) -> str:
    """A one-line note when MUMPS would factorise on the reference BLAS, else ""."""
    library = loaded_blas()
    if linear_solver != "mumps" or REFERENCE_BLAS not in library or "openblas" in library:
        return ""
    return (f"note: MUMPS factorises on the reference BLAS ({library}), 3-7x slower than on OpenBLAS: "
            "apt-get install libopenblas0-serial (scripts/setup.sh does)")


"""The BLAS under MUMPS: scripts/setup.sh installs OpenBLAS, and a run that would factorise on
Debian's reference BLAS (3-7x slower, benchmarks/results/mumps_blas.md) says so."""

import pytest
from petsc4py import PETSc  # noqa: F401  (maps PETSc's BLAS into this process)


pytestmark = pytest.mark.fast  # the whole module is in the quick selection (pytest -m fast)
from porodolfinx import blas

REFERENCE = "/usr/lib/x86_64-linux-gnu/blas/libblas.so.3.11.0"
OPENBLAS = ("/usr/lib/x86_64-linux-gnu/openblas-serial/libblas.so.3, "
            "/usr/lib/x86_64-linux-gnu/openblas-serial/libopenblas-r0.3.21.so")


def test_the_suite_runs_mumps_on_openblas():
    """The suite (started by scripts/test.sh, which runs scripts/setup.sh) has OpenBLAS behind
    PETSc. Bug guarded: libopenblas0-serial dropped from setup's packages, or a reference BLAS
    selected by the alternatives: the main job's MUMPS factorisations then take 3x longer."""
    library = blas.loaded_blas()
    assert "openblas" in library, f"PETSc runs on {library}"


def test_reference_blas_gets_a_note_for_mumps_only(monkeypatch):
    """The note names the library and the package, for MUMPS on the reference BLAS only. Bugs
    guarded: the note printed for OpenBLAS or for the block solver (which makes no dense BLAS
    calls), or never."""
    monkeypatch.setattr(blas, "loaded_blas", lambda: REFERENCE)
    note = blas.reference_blas_note("mumps")
    assert REFERENCE in note and "libopenblas0-serial" in note
    assert blas.reference_blas_note("block") == ""
    monkeypatch.setattr(blas, "loaded_blas", lambda: OPENBLAS)
    assert blas.reference_blas_note("mumps") == ""

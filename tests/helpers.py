"""Small helpers for the tests."""

import os

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def observed_orders(sizes, errors):
    """log(e_i / e_{i+1}) / log(h_i / h_{i+1}) for consecutive refinements."""
    sizes, errors = np.asarray(sizes, float), np.asarray(errors, float)
    return np.log(errors[:-1] / errors[1:]) / np.log(sizes[:-1] / sizes[1:])


def write_shared(comm, path, text: str) -> None:
    """Write a file on rank 0 and wait until every rank can read it."""
    if comm.rank == 0:
        path.write_text(text)
    comm.Barrier()


def clean_env() -> dict[str, str]:
    """The environment for a separate CLI process: without mpirun's variables, repo on the path."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_", "PMIX_", "PRTE_"))}
    env.update(PYTHONPATH=REPO + os.pathsep + env.get("PYTHONPATH", ""),
               OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    return env


def cut_against_full(stepper, form, cut) -> tuple[float, float, float]:
    """(|full|, |full - cut|, nonzeros of full), Frobenius norms: ``form`` assembled into the cut
    matrix (the stepper's way) and into one on dolfinx_mpc's full pattern, at the stepper's state."""
    import dolfinx_mpc
    from petsc4py import PETSc

    stepper._assemble_matrix(form, cut)
    full = dolfinx_mpc.assemble_matrix(form, stepper.mpc, bcs=stepper.bcs)
    scale = full.norm(PETSc.NormType.FROBENIUS)
    full.axpy(-1.0, cut, structure=PETSc.Mat.Structure.SUBSET_NONZERO_PATTERN)
    return scale, full.norm(PETSc.NormType.FROBENIUS), full.getInfo()["nz_used"]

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

"""Fixtures shared by the serial and the ``mpirun -n 2`` runs of the suite."""

from pathlib import Path

import pytest
from mpi4py import MPI


@pytest.fixture
def comm():
    return MPI.COMM_WORLD


@pytest.fixture
def shared_tmp_path(tmp_path, comm):
    """One temporary directory for all ranks (rank 0's ``tmp_path``)."""
    path = comm.bcast(str(tmp_path) if comm.rank == 0 else None, root=0)
    return Path(path)

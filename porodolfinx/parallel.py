"""MPI helpers: the world communicator, and rank-0-only actions."""

from __future__ import annotations

from mpi4py import MPI


def world() -> MPI.Comm:
    return MPI.COMM_WORLD


def is_root(comm: MPI.Comm | None = None) -> bool:
    return (comm or MPI.COMM_WORLD).rank == 0


def root_print(*args, comm: MPI.Comm | None = None, **kwargs) -> None:
    """print() on rank 0 only."""
    if is_root(comm):
        print(*args, **kwargs, flush=True)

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


def coordinate_scale(msh) -> float:
    """The largest |x| of any coordinate of the mesh's nodes, over every rank (collective; the
    length scale of the round-off tolerances of geometric checks)."""
    import numpy as np

    local = float(np.abs(msh.geometry.x).max(initial=0.0))
    return msh.comm.allreduce(local, op=MPI.MAX)

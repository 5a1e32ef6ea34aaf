"""A deterministic cell partitioner: the same mesh on the same number of ranks is distributed the
same way in every run.

DOLFINx 0.5.2's default partitioner, PT-Scotch 7.0 as Debian builds it, runs threaded, and its
partition depends on the threads' timing: it split the same gmsh sponge, and a box, differently
at every build on 2 ranks, its seed given or not (``dolfinx.cpp.graph.partitioner_scotch(0.025,
0)``; tests/test_partition.py fails that way). A direct solve does not notice (the runs agree to
round-off on any partition), but the block solver's AMG and ASM depend on the partition, so its
Krylov counts, and its results at the level of its tolerance, changed from run to run of the
same command: the first 2 steps of the 3D default sneeze took 217 and then 161 Krylov iterations
in one process group (benchmarks/results/sneeze_3d_step_repeats.md).

Scotch 7 reads the number of its threads from the environment variable ``SCOTCH_PTHREAD_NUMBER``
at each call; with one thread its partition is a function of the graph alone. (A graph
bisection of our own along reverse Cuthill-McKee orderings, tried first, was deterministic too
but cut far more facets than Scotch.)
"""

from __future__ import annotations

import functools
import os

from dolfinx import cpp, mesh
from mpi4py import MPI

SCOTCH_THREADS = "SCOTCH_PTHREAD_NUMBER"


def cell_partitioner():
    """A cell partitioner for ``dolfinx.mesh.create_mesh`` / ``create_box`` (``partitioner=``) that
    gives the same distribution in every run: PT-Scotch on one thread (module docstring). Sets
    ``SCOTCH_PTHREAD_NUMBER=1`` for the process (Scotch reads it when it partitions)."""
    os.environ[SCOTCH_THREADS] = "1"
    return mesh.create_cell_partitioner(cpp.graph.partitioner_scotch())


def model_to_mesh(model, comm: MPI.Comm, rank: int, gdim: int):
    """``dolfinx.io.gmshio.model_to_mesh`` distributed by :func:`cell_partitioner`: (mesh, cell
    tags, facet tags). DOLFINx 0.5.2's takes no partitioner (0.6's does), so its call of
    ``create_mesh`` is given ours for the duration of the call."""
    from dolfinx.io import gmshio

    original = gmshio.create_mesh
    gmshio.create_mesh = functools.partial(original, partitioner=cell_partitioner())
    try:
        return gmshio.model_to_mesh(model, comm, rank, gdim=gdim)
    finally:
        gmshio.create_mesh = original

"""Deterministic mesh partitions: the same mesh on the same number of ranks is distributed the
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
at each call; with one thread its partition is a function of the graph alone. Importing
porodolfinx sets it (:func:`single_threaded_scotch`), so every mesh builder, ours, the tests'
and a user script's, keeps DOLFINx's own partitioner and gets the same split in every run. (A graph
bisection of our own along reverse Cuthill-McKee orderings, tried first, was deterministic too
but cut far more facets than Scotch.)
"""

from __future__ import annotations

import os

SCOTCH_THREADS = "SCOTCH_PTHREAD_NUMBER"


def single_threaded_scotch() -> None:
    """Run PT-Scotch on one thread in this process (``SCOTCH_PTHREAD_NUMBER=1``): every mesh that
    DOLFINx partitions afterwards, with its default partitioner, is split the same way in every
    run. Called when porodolfinx is imported, before any mesh is built; a value the user set is
    replaced (more threads would bring the run-to-run differences back)."""
    os.environ[SCOTCH_THREADS] = "1"

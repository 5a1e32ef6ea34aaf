"""Deterministic mesh partitions (porodolfinx/partition.py): once porodolfinx is imported, the
same mesh is distributed the same way at every build, boxes and the gmsh sponge alike."""

import hashlib

import numpy as np
import pytest
from dolfinx import mesh

from geometry.sponge import SpongeGeometry, build_sponge_mesh

pytestmark = pytest.mark.fast


def _distribution(msh) -> tuple:
    """Per rank (gathered everywhere): owned cells, ghost cells and a digest of the owned cells'
    midpoints (the cells themselves, not their local numbering)."""
    tdim = msh.topology.dim
    index_map = msh.topology.index_map(tdim)
    midpoints = np.round(mesh.compute_midpoints(msh, tdim, np.arange(index_map.size_local, dtype=np.int32)), 9)
    digest = hashlib.sha1(midpoints[np.lexsort(midpoints.T)].tobytes()).hexdigest()
    return tuple(msh.comm.allgather((index_map.size_local, index_map.num_ghosts, digest)))


@pytest.mark.parametrize("dim", [2, 3])
def test_box_distributed_the_same_way_every_time(dim, comm):
    """Three boxes built in a row with DOLFINx's own builders are distributed identically, and
    every rank owns cells and ghosts its neighbours' interface cells. Bug it catches: Scotch left
    threaded (``_deterministic_partitions()`` not called when porodolfinx is imported): under
    mpirun -n 2 the box is split differently at each build."""
    def build():
        if dim == 2:
            return mesh.create_rectangle(comm, [np.zeros(2), np.ones(2)], [40, 41], mesh.CellType.triangle)
        return mesh.create_box(comm, [np.zeros(3), np.ones(3)], [12, 13, 14], mesh.CellType.tetrahedron)

    first = _distribution(build())
    assert all(_distribution(build()) == first for _ in range(2))
    assert min(entry[0] for entry in first) > 0
    if comm.size > 1:
        assert min(entry[1] for entry in first) > 0  # each rank ghosts its neighbours' interface cells


def test_sponge_distributed_the_same_way_every_time(comm):
    """The gmsh sponge (geometry/sponge.py, through gmshio) meshed twice is distributed the same
    way. Bug it catches: Scotch left threaded (it split the sponge differently at each build on 2
    ranks)."""
    geo = SpongeGeometry(dim=3, coordinates="cartesian")
    first, second = (_distribution(build_sponge_mesh(geo, comm, size_factor=4.0).mesh) for _ in range(2))
    assert first == second

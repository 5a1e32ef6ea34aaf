"""The deterministic cell partitioner (porodolfinx/partition.py): the same distribution in every
run, for the boxes and for the gmsh sponge, and used by every mesh builder."""

import hashlib

import numpy as np
import pytest
from dolfinx import mesh

from geometry.sponge import SpongeGeometry, build_sponge_mesh
from porodolfinx.partition import cell_partitioner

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
def test_box_distributed_the_same_way_every_time(dim, comm, monkeypatch):
    """Three boxes built in a row are distributed identically, and every rank owns cells and
    ghosts its neighbours' interface cells. Bug it catches: Scotch left threaded
    (``cell_partitioner`` without ``SCOTCH_PTHREAD_NUMBER=1``, or DOLFINx's own partitioner in a
    process that never set it): under mpirun -n 2 the box is split differently at each build."""
    monkeypatch.delenv("SCOTCH_PTHREAD_NUMBER", raising=False)
    def build():
        if dim == 2:
            return mesh.create_rectangle(comm, [np.zeros(2), np.ones(2)], [40, 41], mesh.CellType.triangle,
                                         partitioner=cell_partitioner())
        return mesh.create_box(comm, [np.zeros(3), np.ones(3)], [12, 13, 14], mesh.CellType.tetrahedron,
                               partitioner=cell_partitioner())

    first = _distribution(build())
    assert all(_distribution(build()) == first for _ in range(2))
    assert min(entry[0] for entry in first) > 0
    if comm.size > 1:
        assert min(entry[1] for entry in first) > 0  # each rank ghosts its neighbours' interface cells


def test_sponge_distributed_the_same_way_every_time(comm, monkeypatch):
    """The gmsh sponge (through :func:`porodolfinx.partition.model_to_mesh`) meshed twice is
    distributed the same way. Bug it catches: ``gmshio.model_to_mesh`` called directly in
    geometry/sponge.py in a process that never set ``SCOTCH_PTHREAD_NUMBER`` (threaded Scotch
    splits the sponge differently at each build on 2 ranks)."""
    monkeypatch.delenv("SCOTCH_PTHREAD_NUMBER", raising=False)
    geo = SpongeGeometry(dim=3, coordinates="cartesian")
    first, second = (_distribution(build_sponge_mesh(geo, comm, size_factor=4.0).mesh) for _ in range(2))
    assert first == second


def test_partitioner_used_by_every_mesh_builder():
    """Every place that builds a DOLFINx mesh passes our partitioner: the source has no
    ``create_interval/rectangle/box`` without it and no direct ``gmshio.model_to_mesh``. Bug it
    catches: a new mesh builder that forgets it (its runs on 2 ranks differ from run to run)."""
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    for path in [*root.glob("porodolfinx/*.py"), *root.glob("geometry/*.py")]:
        text = path.read_text()
        assert "gmshio.model_to_mesh(gmsh" not in text or path.name == "partition.py", path
        for builder in ("create_interval(", "create_rectangle(", "create_box("):
            for call in text.split("mesh." + builder)[1:]:
                assert "partitioner=cell_partitioner()" in call.split(")\n")[0] + ")", (path, builder)

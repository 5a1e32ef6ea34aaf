"""Point values on a distributed mesh (:class:`porodolfinx.probes.PointProbe`), serial and on 2 ranks."""

import numpy as np
import pytest
from dolfinx import fem, mesh
from mpi4py import MPI

from porodolfinx.probes import PointProbe

pytestmark = pytest.mark.fast  # the whole module is in the quick selection (pytest -m fast)


def test_probe_returns_each_point_once_on_every_rank():
    """A P1 function that is linear, f = 1 + 2x - 3y, is exact at any point, on the points of
    every rank's cells, including the partition interface at x = 0.5 and the box's corners. Bug
    it catches: a rank's values placed at other indices than its points' (checked: reversed)."""
    msh = mesh.create_unit_square(MPI.COMM_WORLD, 8, 8)
    V = fem.FunctionSpace(msh, ("Lagrange", 1))
    f = fem.Function(V)
    f.interpolate(lambda x: 1 + 2 * x[0] - 3 * x[1])
    rng = np.random.default_rng(1)
    points = np.vstack([rng.random((20, 2)), [[0.5, 0.3], [0.0, 0.0], [1.0, 1.0]]])
    values = PointProbe(msh, points).values(f)[:, 0]
    assert np.allclose(values, 1 + 2 * points[:, 0] - 3 * points[:, 1], rtol=0, atol=1e2 * np.finfo(float).eps)
    gathered = PointProbe(msh, points).gather(f)
    if msh.comm.rank == 0:
        assert np.array_equal(gathered[:, 0], values)
    else:
        assert gathered is None


def test_probe_names_a_point_outside_the_mesh():
    msh = mesh.create_unit_square(MPI.COMM_WORLD, 4, 4)
    with pytest.raises(ValueError, match=r"\[\[1.5, 0.5\]\].*outside the mesh"):
        PointProbe(msh, [[0.5, 0.5], [1.5, 0.5]])

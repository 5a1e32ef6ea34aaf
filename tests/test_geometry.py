"""gmsh sponge builders: marker groups, volumes against the CAD model, fibres embedded and unit."""

import numpy as np
import pytest
import ufl
from dolfinx import fem
from mpi4py import MPI

from geometry.sponge import GeometryError, SpongeGeometry, build_sponge_mesh
from porodolfinx.fibres import reference_direction

COARSE = {2: 3.0, 3: 4.0}


def _volume(msh, measure):
    return msh.comm.allreduce(fem.assemble_scalar(fem.form(fem.Constant(msh, 1.0) * measure)), op=MPI.SUM)


@pytest.mark.parametrize("dim", [2, 3])
def test_markers_volumes_and_fibres(dim, comm, shared_tmp_path):
    geo = SpongeGeometry(dim=dim)
    sponge = build_sponge_mesh(geo, comm, size_factor=COARSE[dim], msh_file=shared_tmp_path / f"sponge{dim}.msh")
    msh, markers = sponge.mesh, sponge.markers
    dx = ufl.Measure("dx", domain=msh, subdomain_data=sponge.cell_tags)
    eps = 1e3 * np.finfo(float).eps
    assert abs(_volume(msh, dx) - geo.volume) <= 1e-6 * geo.volume
    assert abs(_volume(msh, dx(markers.body)) - geo.body_volume) <= 1e-6 * geo.body_volume
    assert abs(_volume(msh, dx(markers.bath)) - (geo.volume - geo.body_volume)) <= 1e-6 * geo.volume
    names = ["substrate", "bath_walls", "bath_top", "osculum"] + (["wall_fibres", "osculum_fibres"] if dim == 2 else [])
    for name in names:
        count = comm.allreduce(len(sponge.facet_tags.find(getattr(markers, name))), op=MPI.SUM)
        assert count > 0, name
    if comm.rank == 0:  # the fibre edges (gmsh's own data; in 3D they are not facets) lie on the analytic fibres
        fibres = geo.fibres()
        for group, edges in sponge.fibre_edges.items():
            assert len(edges) > 0, group
            points = edges.reshape(-1, dim)
            distance = [min(f.distance_numpy(p) for f in fibres if f.group == group) for p in points]
            assert max(distance) <= 1e-6, group
    # reference fibre directions are unit vectors
    V = fem.FunctionSpace(msh, ("Lagrange", 1))
    points = V.tabulate_dof_coordinates()[:, :dim].T
    a0, weight = reference_direction(geo.fibres(), points, 0.15)
    near = weight > 1e-3
    assert comm.allreduce(int(near.sum()), op=MPI.SUM) > 0
    assert np.all(np.abs(np.linalg.norm(a0[:, near], axis=0) - 1) <= eps)
    # the .msh file is read back instead of rebuilding, to the same mesh
    again = build_sponge_mesh(geo, comm, size_factor=COARSE[dim], msh_file=shared_tmp_path / f"sponge{dim}.msh")
    cells = [comm.allreduce(m.topology.index_map(dim).size_local, op=MPI.SUM) for m in (msh, again.mesh)]
    assert cells[0] == cells[1]
    assert abs(_volume(again.mesh, ufl.Measure("dx", domain=again.mesh, subdomain_data=again.cell_tags)(
        markers.body)) - geo.body_volume) <= 1e-6 * geo.body_volume


@pytest.mark.parametrize("key, value", [("wall_thickness", 1.0), ("base_thickness", 3.0), ("bath_width", 1.0),
                                        ("ostia", -1), ("h_fibre", 0.0), ("dim", 4)])
def test_bad_dimensions_are_refused(key, value):
    with pytest.raises(GeometryError, match=rf"\[geometry\] {key} = "):
        SpongeGeometry(**{key: value})

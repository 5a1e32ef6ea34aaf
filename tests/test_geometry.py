"""gmsh sponge builders: marker groups, volumes against the CAD model, fibres embedded and unit."""

import numpy as np
import pytest
import ufl
from dolfinx import fem
from mpi4py import MPI

from geometry.sponge import GeometryError, SpongeGeometry, build_sponge_mesh, cells_across_wall
from porodolfinx.fibres import reference_direction

pytestmark = pytest.mark.fast  # the whole module is in the quick selection (pytest -m fast)

COARSE = {2: 3.0, 3: 4.0}


def _volume(msh, measure, axisymmetric: bool = False):
    """The volume of a measure's domain; of the body of revolution (weight 2 pi r) if ``axisymmetric``."""
    one = 2 * np.pi * ufl.SpatialCoordinate(msh)[0] if axisymmetric else fem.Constant(msh, 1.0)
    return msh.comm.allreduce(fem.assemble_scalar(fem.form(one * measure)), op=MPI.SUM)


@pytest.mark.parametrize("dim, coordinates", [(2, "axisymmetric"), (2, "cartesian"), (3, "cartesian")])
def test_markers_volumes_and_fibres(dim, coordinates, comm, shared_tmp_path):
    """Each region's volume against its CAD volume (the axisymmetric section's revolved, 2 pi r dA:
    mm^3 of the whole body), every marker present, the fibres' mesh entities on the analytic fibres,
    unit reference directions, the .msh file read back to the same mesh."""
    geo = SpongeGeometry(dim=dim, coordinates=coordinates)
    path = shared_tmp_path / f"sponge{dim}{coordinates}.msh"
    sponge = build_sponge_mesh(geo, comm, size_factor=COARSE[dim], msh_file=path)
    msh, markers = sponge.mesh, sponge.markers
    dx = ufl.Measure("dx", domain=msh, subdomain_data=sponge.cell_tags)
    eps = 1e3 * np.finfo(float).eps
    revolved = geo.axisymmetric
    assert abs(_volume(msh, dx, revolved) - geo.volume) <= 1e-6 * geo.volume
    assert abs(_volume(msh, dx(markers.body), revolved) - geo.body_volume) <= 1e-6 * geo.body_volume
    assert abs(_volume(msh, dx(markers.bath), revolved) - (geo.volume - geo.body_volume)) <= 1e-6 * geo.volume
    # in 2D the wall tracts are facets; the osculum ring's section is a point in each lip (fibre_edges)
    names = (["substrate", "bath_walls", "bath_top", "osculum"] + (["wall_fibres"] if dim == 2 else [])
             + (["axis"] if revolved else []))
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
    again = build_sponge_mesh(geo, comm, size_factor=COARSE[dim], msh_file=path)
    cells = [comm.allreduce(m.topology.index_map(dim).size_local, op=MPI.SUM) for m in (msh, again.mesh)]
    assert cells[0] == cells[1]
    assert abs(_volume(again.mesh, ufl.Measure("dx", domain=again.mesh, subdomain_data=again.cell_tags)(
        markers.body), revolved) - geo.body_volume) <= 1e-6 * geo.body_volume


@pytest.mark.parametrize("key, value", [("wall_thickness", 1.0), ("base_thickness", 3.0), ("bath_width", 1.0),
                                        ("ostia", -1), ("h_fibre", 0.0), ("dim", 4), ("body_layer", -0.1)])
def test_bad_dimensions_are_refused(key, value):
    with pytest.raises(GeometryError, match=rf"\[sponge\] {key} = "):
        SpongeGeometry(**{key: value})


@pytest.mark.parametrize("kwargs, key", [(dict(dim=3, coordinates="axisymmetric"), "coordinates"),
                                         (dict(coordinates="polar"), "coordinates"),
                                         (dict(dim=2, shape="cylinder"), "shape"), (dict(dim=3, shape="dome"), "shape")])
def test_bad_coordinates_and_shapes_are_refused(kwargs, key):
    with pytest.raises(GeometryError, match=rf"\[sponge\] {key} = "):
        SpongeGeometry(**kwargs)


def test_axisymmetric_section_is_the_half_plane_with_its_axis(comm):
    """The default 2D sponge is the (r, z) half-plane: the mesh lies in x >= 0, its edge on x = 0
    is marked ``axis`` (no ``symmetry`` facets), one wall tract and the ring's section in the lip;
    the whole body's volumes (copies 1). Bug it catches: the cut edge tagged as a mirror plane (its
    condition would leave phi_r free on the axis)."""
    geo = SpongeGeometry()
    assert geo.axisymmetric and geo.copies == 1 and len([f for f in geo.fibres() if f.group == "wall"]) == 1
    sponge = build_sponge_mesh(geo, comm, size_factor=COARSE[2])
    msh, markers = sponge.mesh, sponge.markers
    assert comm.allreduce(float(msh.geometry.x[:, 0].min()), op=MPI.MIN) >= -1e-12
    axis = sponge.facet_tags.find(markers.axis)
    assert comm.allreduce(len(axis), op=MPI.SUM) > 0
    assert comm.allreduce(len(sponge.facet_tags.find(markers.symmetry)), op=MPI.SUM) == 0
    from dolfinx import cpp

    nodes = cpp.mesh.entities_to_geometry(msh._mesh, 1, axis, False)  # noqa: SLF001 (0.5.2 API)
    assert np.all(np.abs(msh.geometry.x[nodes][..., 0]) <= 1e-12)


def test_cylinder_is_the_body_of_revolution_of_the_section(comm):
    """The 3D cylinder (a quarter, mirror planes): its tissue's volume is the axisymmetric section's
    revolved volume to the faceting of the round surfaces (within 2 % at this coarse mesh; 0.1 % at
    the default size), its fibre edges lie on the sheet of tracts and the ring, the sheet's
    reference direction is vertical. Bugs it catches: the cylinder's atrium left square (the
    quarter's tissue 1.464 mm^3 against 1.571 mm^3, 6.8 % less), the sheet's lines off its radius."""
    geo = SpongeGeometry(dim=3, shape="cylinder", mirror=True)
    section = SpongeGeometry()
    assert abs(geo.body_volume * geo.copies - section.body_volume) <= 1e-12 * section.body_volume
    sponge = build_sponge_mesh(geo, comm, size_factor=COARSE[3])
    msh, markers = sponge.mesh, sponge.markers
    dx = ufl.Measure("dx", domain=msh, subdomain_data=sponge.cell_tags)
    assert abs(_volume(msh, dx(markers.body)) - geo.body_volume) <= 0.02 * geo.body_volume
    assert abs(_volume(msh, dx) - geo.volume) <= 1e-9 * geo.volume  # the bath is a box
    if comm.rank == 0:
        for group, edges in sponge.fibre_edges.items():
            points = edges.reshape(-1, 3)
            assert len(points) > 0, group
            distance = [min(f.distance_numpy(p) for f in geo.fibres() if f.group == group) for p in points]
            assert max(distance) <= 1e-6, group
    (sheet,) = [f for f in geo.fibres() if f.group == "wall"]
    a0, weight = reference_direction(geo.fibres(), np.array([[sheet.radius], [0.0], [1.0]]), 0.15)
    assert np.allclose(a0[:, 0], [0.0, 0.0, 1.0]) and weight[0] > 0.99


@pytest.mark.parametrize("dim", [2, 3])
def test_mirror_model_is_the_part_of_the_whole(dim, comm):
    """``mirror``: the mesh covers x_i >= 0 horizontally, its regions have 1/2 (2D) or 1/4 (3D) of
    the whole CAD volumes, the cut planes are marked ``symmetry`` and lie on x_i = 0, and the
    meshed fibres are the modelled part of the analytic ones. Bugs it catches: a body box not cut
    at the plane (volume 2x or 4x), the plane's facets tagged as bath walls (their condition would
    differ), a full ring meshed outside the quarter."""
    geo = SpongeGeometry(dim=dim, mirror=True, coordinates="cartesian")
    whole = SpongeGeometry(dim=dim, coordinates="cartesian")
    assert geo.copies == 2 ** (dim - 1) and abs(geo.body_volume * geo.copies - whole.body_volume) <= 1e-12
    sponge = build_sponge_mesh(geo, comm, size_factor=COARSE[dim])
    msh, markers = sponge.mesh, sponge.markers
    dx = ufl.Measure("dx", domain=msh, subdomain_data=sponge.cell_tags)
    assert abs(_volume(msh, dx) - whole.volume / geo.copies) <= 1e-6 * geo.volume
    assert abs(_volume(msh, dx(markers.body)) - whole.body_volume / geo.copies) <= 1e-6 * geo.body_volume
    horizontal = msh.geometry.x[:, :dim - 1]
    assert comm.allreduce(float(horizontal.min()), op=MPI.MIN) >= -1e-12
    plane = sponge.facet_tags.find(markers.symmetry)
    assert comm.allreduce(len(plane), op=MPI.SUM) > 0
    from dolfinx import cpp

    nodes = cpp.mesh.entities_to_geometry(msh._mesh, dim - 1, plane, False)  # noqa: SLF001 (0.5.2 API)
    on_plane = np.abs(msh.geometry.x[nodes][..., :dim - 1]).max(axis=1).min(axis=1) if len(plane) else np.zeros(0)
    assert np.all(on_plane <= 1e-12)  # each facet lies on one plane x_i = 0
    walls = sponge.facet_tags.find(markers.bath_walls)
    wall_nodes = cpp.mesh.entities_to_geometry(msh._mesh, dim - 1, walls, False)  # noqa: SLF001
    assert np.all(np.abs(msh.geometry.x[wall_nodes][..., :dim - 1]).max(axis=(1, 2)) >= 0.5 * geo.bath_width - 1e-9)
    if comm.rank == 0:
        for group, edges in sponge.fibre_edges.items():
            points = edges.reshape(-1, dim)
            assert len(points) > 0 and points[:, :dim - 1].min() >= -1e-9, group
            distance = [min(f.distance_numpy(p) for f in geo.fibres() if f.group == group) for p in points]
            assert max(distance) <= 1e-6, group


def test_3d_default_mesh_resolves_the_wall(comm):
    """The mesh of ``sneeze --dim 3`` (porodolfinx/presets/sneeze_3d.toml, size factor 1) has at least
    3 cells across the 0.5 mm wall (measured 3.3; the 2D default 5.3), in a quarter of the bath.
    Bug it catches: 3D defaults that leave the wall one or two cells thick (size factor 6: 1.2)."""
    from porodolfinx.sneeze_config import preset_3d

    geo = SpongeGeometry(dim=3, **preset_3d()["sponge"])
    assert geo.mirror
    sponge = build_sponge_mesh(geo, comm)
    assert cells_across_wall(sponge) >= 3.0


@pytest.mark.parametrize("dim", [2, 3])
def test_distributed_mesh_leaves_no_rank_the_whole_mesh(dim, comm):
    """Once distributed, each rank holds its own cells and one layer of ghosts, and gmsh's model
    (the whole mesh, built on rank 0) is gone from every rank. Serial: the one rank owns every cell
    and has no ghost. Under mpirun -n 2: every cell owned once, each rank holding less than 70 % of
    them (measured: 0.53 in 2D, 0.53 in 3D). Bugs it catches: the model meshed and kept on
    every rank (``model_to_mesh`` from each rank's own model: cells counted twice), the gmsh model
    not removed after the distribution (rank 0 keeps the whole mesh for the run)."""
    import gmsh

    geo = SpongeGeometry(dim=dim, coordinates="cartesian")
    sponge = build_sponge_mesh(geo, comm, size_factor=COARSE[dim])
    index_map = sponge.mesh.topology.index_map(dim)
    held = index_map.size_local + index_map.num_ghosts
    assert comm.allreduce(index_map.size_local, op=MPI.SUM) == index_map.size_global
    if comm.size == 1:
        assert held == index_map.size_global and index_map.num_ghosts == 0
    else:
        assert comm.allreduce(held, op=MPI.MAX) <= 0.7 * index_map.size_global
        assert comm.allreduce(index_map.num_ghosts, op=MPI.MIN) > 0  # the ranks share an interface
    assert "sponge" not in gmsh.model.list() and gmsh.model.getEntities() == []

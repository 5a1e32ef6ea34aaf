"""gmsh builder of the sphere of Cryer's problem: its octant x, y, z >= 0 (3D), or its quarter
section r, z >= 0 (2D: the meridian half-plane of a body of revolution).

The octant's spherical face is marked ``surface``, its three cut planes ``symmetry`` (mirror
planes, normal to the coordinate axes); in 2D the arc is ``surface``, the edge on r = x = 0
``axis`` (the axis of revolution) and the one on z = y = 0 ``symmetry`` (the equator). Markers are named constants (:class:`SphereMarkers`); sizes and ids are arguments;
the model is built on rank 0 and distributed to all ranks.
"""

from __future__ import annotations

import dataclasses

from mpi4py import MPI

from porodolfinx.config import ConfigError

try:  # the C library may be missing where only other parts are used
    import gmsh
except ImportError:  # pragma: no cover
    gmsh = None


@dataclasses.dataclass(frozen=True)
class SphereMarkers:
    """Physical-group ids: the body (cells), its drained surface and its symmetry planes (facets)."""

    body: int = 1
    surface: int = 11
    symmetry: int = 12
    axis: int = 13

    def facet_names(self) -> dict[str, int]:
        return {"surface": self.surface, "symmetry": self.symmetry, "axis": self.axis}


@dataclasses.dataclass(frozen=True)
class SphereMesh:
    msh: object
    cell_tags: object
    facet_tags: object
    markers: SphereMarkers
    radius: float


def build_sphere_octant(comm: MPI.Comm, radius: float, cells_per_radius: int, dim: int = 3,
                        markers: SphereMarkers = SphereMarkers()) -> SphereMesh:
    """The octant (``dim`` 3) or quarter disc (``dim`` 2) of the sphere of ``radius``, meshed with
    simplices of size ``radius / cells_per_radius`` (affine: the curved surface is facetted)."""
    if gmsh is None:
        raise ConfigError("gmsh is not available (install python3-gmsh)")
    if dim not in (2, 3):
        raise ConfigError(f"[sphere] dim = {dim!r}: must be 2 or 3")
    if not radius > 0:
        raise ConfigError(f"[sphere] radius = {radius!r}: must be > 0")
    if not (isinstance(cells_per_radius, int) and cells_per_radius >= 1):
        raise ConfigError(f"[mesh] cells_per_radius = {cells_per_radius!r}: must be an integer >= 1")
    from dolfinx.io import gmshio

    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("sphere")
    if comm.rank == 0:
        occ = gmsh.model.occ
        if dim == 3:
            ball = occ.addSphere(0.0, 0.0, 0.0, radius)
            box = occ.addBox(0.0, 0.0, 0.0, radius, radius, radius)
        else:
            ball = occ.addDisk(0.0, 0.0, 0.0, radius, radius)
            box = occ.addRectangle(0.0, 0.0, 0.0, radius, radius)
        body, _ = occ.intersect([(dim, ball)], [(dim, box)])
        occ.synchronize()
        surface, symmetry, axis = [], [], []
        for _, tag in gmsh.model.getBoundary(body, oriented=False):
            centre = gmsh.model.occ.getCenterOfMass(dim - 1, tag)
            on_plane = min(abs(c) for c in centre[:dim]) < 1e-10 * radius
            on_axis = dim == 2 and abs(centre[0]) < 1e-10 * radius
            (axis if on_axis else symmetry if on_plane else surface).append(tag)
        gmsh.model.addPhysicalGroup(dim, [tag for _, tag in body], markers.body)
        gmsh.model.addPhysicalGroup(dim - 1, surface, markers.surface)
        gmsh.model.addPhysicalGroup(dim - 1, symmetry, markers.symmetry)
        if axis:
            gmsh.model.addPhysicalGroup(dim - 1, axis, markers.axis)
        # the size on the model's own points, not gmsh's global options: those outlive the model
        # and would coarsen the next mesh built in the process (a sponge meshed after this sphere
        # had 1.5 cells across its wall instead of 3.3)
        gmsh.model.mesh.setSize(gmsh.model.getEntities(0), radius / cells_per_radius)
        gmsh.model.mesh.generate(dim)
        gmsh.model.mesh.setOrder(1)
    msh, cell_tags, facet_tags = gmshio.model_to_mesh(gmsh.model, comm, 0, gdim=dim)
    gmsh.model.remove()
    cell_tags.name, facet_tags.name = "cell_tags", "facet_tags"
    return SphereMesh(msh, cell_tags, facet_tags, markers, radius)

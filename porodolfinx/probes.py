"""Point values of finite element functions on a distributed mesh."""

from __future__ import annotations

import numpy as np
from dolfinx import geometry


class PointProbe:
    """Evaluates functions at fixed points (mesh coordinates, shape (N, dim)), each point by the
    lowest-ranked process that owns a cell containing it (collective). A point outside the mesh
    is a ValueError naming it."""

    def __init__(self, msh, points):
        points = np.asarray(points, float)
        self.comm, self.count = msh.comm, len(points)
        padded = np.zeros((self.count, 3))
        padded[:, :msh.geometry.dim] = points
        tree = geometry.BoundingBoxTree(msh, msh.topology.dim)
        colliding = geometry.compute_colliding_cells(msh, geometry.compute_collisions(tree, padded), padded)
        owned = msh.topology.index_map(msh.topology.dim).size_local
        local = {}
        for i in range(self.count):
            cells = [c for c in colliding.links(i) if c < owned]
            if cells:
                local[i] = cells[0]
        first = {}
        for rank, indices in enumerate(self.comm.allgather(sorted(local))):
            for i in indices:
                first.setdefault(i, rank)
        missing = sorted(set(range(self.count)) - set(first))
        if missing:
            raise ValueError(f"points {points[missing].tolist()} lie outside the mesh")
        self.local = [i for i in sorted(local) if first[i] == self.comm.rank]
        self.cells = np.array([local[i] for i in self.local], dtype=np.int32)
        self.points = padded[self.local]

    def _own(self, function):
        if not self.local:
            return self.local, None
        return self.local, function.eval(self.points, self.cells).reshape(len(self.local), -1)

    def _assemble(self, gathered) -> np.ndarray:
        size = next(vals.shape[1] for indices, vals in gathered if indices)
        result = np.empty((self.count, size))
        for indices, vals in gathered:
            if indices:
                result[indices] = vals
        return result

    def values(self, function) -> np.ndarray:
        """(N, value size) on every rank."""
        return self._assemble(self.comm.allgather(self._own(function)))

    def gather(self, function, root: int = 0) -> np.ndarray | None:
        """(N, value size) on ``root``, None on the other ranks."""
        gathered = self.comm.gather(self._own(function), root=root)
        return self._assemble(gathered) if self.comm.rank == root else None

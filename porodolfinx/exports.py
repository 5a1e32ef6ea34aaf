"""Things a run writes besides its time series, as small objects the driver calls.

An export is told when the run starts or resumes (:meth:`Export.start`), at every output
time (:meth:`Export.at_output`) and after every accepted step (:meth:`Export.after_step`);
it may keep rank-0 arrays in checkpoints (:meth:`Export.checkpoint_arrays`,
:meth:`Export.restore`) and returns its finished files from :meth:`Export.close`. Every
method is collective.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from dolfinx import fem, io

from .layout import LAYOUT


class Export:
    """The do-nothing base: override what the export needs."""

    def start(self, driver, resumed: bool) -> None:
        pass

    def at_output(self, driver) -> None:
        pass

    def after_step(self, driver, step: int) -> None:
        pass

    def checkpoint_arrays(self) -> dict[str, np.ndarray]:
        return {}

    def restore(self, arrays: dict[str, np.ndarray]) -> None:
        pass

    def close(self) -> list[Path]:
        return []


class VertexFields(Export):
    """An XDMF time series (ParaView) of UFL expressions interpolated into P1 at the vertices.

    ``expressions``: name -> UFL expression (scalar or vector), ``scale``: physical time per
    unit of the stepper's time. A resumed run writes to ``<stem>_restart_<step>.xdmf``, starting
    with the restored state, so the frames of the first run are kept.
    """

    def __init__(self, msh, outdir: Path, stem: str, expressions: dict, time_scale: float = 1.0):
        self.msh, self.outdir, self.stem, self.time_scale = msh, Path(outdir), stem, time_scale
        spaces = {0: fem.FunctionSpace(msh, ("Lagrange", 1)), 1: fem.VectorFunctionSpace(msh, ("Lagrange", 1))}
        self.functions, self.expressions = {}, {}
        for name, expression in expressions.items():
            space = spaces[len(expression.ufl_shape)]
            self.functions[name] = fem.Function(space, name=name)
            self.expressions[name] = fem.Expression(expression, space.element.interpolation_points())
        self.file = None
        self.path = None

    def start(self, driver, resumed: bool) -> None:
        suffix = f"_restart_{driver.stepper.step_index}" if resumed else ""
        self.path = self.outdir / f"{self.stem}{suffix}.xdmf"
        self.file = io.XDMFFile(self.msh.comm, str(self.path), "w")
        self.file.write_mesh(self.msh)
        if resumed:
            self.at_output(driver)

    def at_output(self, driver) -> None:
        for name, function in self.functions.items():
            function.interpolate(self.expressions[name])
            self.file.write_function(function, driver.stepper.t * self.time_scale)

    def close(self) -> list[Path]:
        self.file.close()
        return [self.path]


class AxisProfiles(Export):
    """The fields at the mesh vertices on the x axis (y = z = 0) at every output, gathered and
    sorted on rank 0 (the 1D profiles of the periodic runs); kept in checkpoints.

    A Lagrange field's vertex values are its dofs there, read straight from the state array
    through the sub-space dof maps (collapsing the MPC state segfaults under MPI).
    ``fields``: profile name -> field name of the mixed space (:data:`porodolfinx.layout.LAYOUT`); the axis runs from ``start`` to ``stop`` with
    vertices every ``h``; ``periodic``: ``stop`` is the image of ``start`` and left out.
    """

    def __init__(self, stepper, fields: dict[str, int], start: float, stop: float, h: float, periodic: bool = True):
        self.stepper = stepper
        self.fields = dict(fields)
        W = stepper.W
        owned_W = W.dofmap.index_map.size_local * W.dofmap.index_map_bs
        self.indices, self.order = {}, {}
        self.x = None
        # in the fields' order, the same on every rank (collapse is collective; a set of names
        # iterates in an order that depends on each process's hash seed)
        for field in dict.fromkeys(self.fields.values()):
            space, dofs = LAYOUT.sub(W, field, 0).collapse()
            coords = space.tabulate_dof_coordinates()
            x = coords[:, 0]
            dofs = np.asarray(dofs)
            at_vertex = np.isclose((x - start) / h, np.round((x - start) / h), rtol=0, atol=1e-8)
            on_axis = np.all(np.isclose(coords[:, 1:], 0.0, atol=1e-12), axis=1)
            inside = x < stop - 1e-9 * abs(stop - start) if periodic else np.ones_like(x, dtype=bool)
            keep = at_vertex & on_axis & inside & (dofs < owned_W)
            self.indices[field] = dofs[keep]
            gathered = stepper.comm.gather(x[keep], root=0)
            if stepper.comm.rank == 0:
                x_all = np.concatenate(gathered)
                self.order[field] = np.argsort(x_all)
                self.x = x_all[self.order[field]]
        self.profiles = {name: [] for name in self.fields}

    def sample(self, field: int) -> np.ndarray | None:
        """One field's values along the axis (rank 0; None elsewhere)."""
        gathered = self.stepper.comm.gather(self.stepper.w.x.array[self.indices[field]], root=0)
        if self.stepper.comm.rank == 0:
            return np.concatenate(gathered)[self.order[field]]
        return None

    def at_output(self, driver) -> None:
        for name, field in self.fields.items():
            values = self.sample(field)
            if self.stepper.comm.rank == 0:
                self.profiles[name].append(values)

    def arrays(self) -> dict[str, np.ndarray | None]:
        """name -> (outputs, vertices) array on rank 0 (None elsewhere)."""
        root = self.stepper.comm.rank == 0
        return {name: np.array(values) if root else None for name, values in self.profiles.items()}

    def checkpoint_arrays(self) -> dict[str, np.ndarray]:
        return {name: np.array(values) for name, values in self.profiles.items()} if self.stepper.comm.rank == 0 else {}

    def restore(self, arrays: dict[str, np.ndarray]) -> None:
        if self.stepper.comm.rank == 0:
            self.profiles.update({name: list(arrays[name]) for name in self.profiles})

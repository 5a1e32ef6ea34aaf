"""``porodolfinx run``: the configured model on the periodic box (:class:`porodolfinx.interval.PeriodicBox`)
or, with ``[domain] periodic = false``, in the column (:class:`porodolfinx.column.ColumnBox`), run by
the driver; the shared 1D outputs of both. It sits above both scenarios, so neither imports the other's
caller.
"""

from __future__ import annotations

from mpi4py import MPI

from .column import ColumnBox
from .config import Config, ConfigError
from .driver import Driver
from .interval import FemSolution1D, PeriodicBox


def solve_interval(cfg: Config, comm: MPI.Comm = MPI.COMM_WORLD, progress: bool = True, outdir=None,
                   restart=None, stop=None, stop_after_steps: int | None = None) -> FemSolution1D:
    """Run :class:`PeriodicBox` for ``cfg`` (:class:`porodolfinx.column.ColumnBox` with
    ``[domain] periodic = false``); on rank 0 the result holds every output.

    ``outdir``: where config.toml, checkpoints (every ``[output] checkpoint_every`` steps, and
    with the last good state when the run stops early) and ``timeseries.csv`` (rewritten at every
    output time) go; ``restart``, ``stop``, ``stop_after_steps``: see :class:`porodolfinx.driver.Driver`.
    """
    if cfg.model.coordinates != "cartesian":
        raise ConfigError(f"[model] coordinates = {cfg.model.coordinates!r}: the box of `porodolfinx run` (periodic, or a "
                          "column on x in [-L, L]) has no axis; it is Cartesian. Bodies of revolution: `porodolfinx "
                          "sneeze` ([sponge] coordinates) and `porodolfinx cryer` ([sphere] coordinates)")
    scenario = PeriodicBox(cfg) if cfg.domain.periodic else ColumnBox(cfg)
    result = Driver(scenario, comm, outdir=outdir, progress=progress, restart=restart, stop=stop,
                    stop_after_steps=stop_after_steps).run()
    return FemSolution1D(x=scenario.profiles.x, t=result.series["t"], timeseries=result.series,
                         completed=result.completed, message=result.message, steps=result.steps,
                         **scenario.profiles.arrays())

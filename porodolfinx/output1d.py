"""Write the outputs every 1D run shares: profiles.npz, timeseries.csv, config.toml, PNGs."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from . import plotting
from .config import Config
from .io import write_profiles, write_resolved_config, write_timeseries


@dataclasses.dataclass
class Solution1D:
    """What every 1D solver returns: profiles (len(t), len(x)) on sorted nodes x, time series,
    and whether the run completed (else ``message`` says why it stopped)."""

    x: np.ndarray
    t: np.ndarray
    xi: np.ndarray
    phi: np.ndarray
    timeseries: dict[str, np.ndarray]
    completed: bool
    message: str
    steps: int

    @property
    def extra_profiles(self) -> dict[str, np.ndarray]:
        """Solver-specific arrays written to profiles.npz besides x, t, xi, phi."""
        return {}


def write_1d_results(outdir: str | Path, cfg: Config, solution) -> list[Path]:
    """Write the files of a 1D run (``solution`` as returned by a 1D solver); rank 0 only."""
    outdir = Path(outdir)
    label = cfg.model.kind.replace("_", " ")
    written = [
        write_resolved_config(outdir, cfg),
        write_profiles(outdir, x=solution.x, t=solution.t, xi=solution.xi, phi=solution.phi,
                       **solution.extra_profiles),
        write_timeseries(outdir, solution.timeseries),
        plotting.plot_space_time(outdir / "space_time.png", solution.x, solution.t, solution.xi, solution.phi,
                                 title=f"{label}, muscle {cfg.muscle.kind}"),
        plotting.plot_momenta(outdir / "momenta.png", solution.timeseries, title=f"{label}: momenta"),
    ]
    if cfg.model.kind == "doubly_incompressible" and cfg.domain.periodic:  # D(t) is uniform on the periodic interval
        D = (1.0 - cfg.model.g0) * solution.xi + cfg.model.g0 * solution.phi
        written.append(plotting.plot_D(outdir / "D.png", solution.x, solution.t, D,
                                       title="doubly incompressible: (1-g0) X + g0 Y - x"))
    return written

"""The sneeze's pictures: the volumes over the protocol, and flow snapshots in the middle of
each phase (2D), written on rank 0 under temporary names and renamed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from dolfinx import fem

from .exports import Export
from .forms import Fields
from .io import atomic_path


class FlowSnapshots(Export):
    """:func:`snapshot_plots` after the steps at the middle of the first ``[output] snapshots``
    phases of the protocol (2D)."""

    def __init__(self, scenario):
        self.scenario = scenario
        self.steps = _snapshot_steps(scenario.cfg)
        self.files: list[Path] = []

    def after_step(self, driver, step: int) -> None:
        if step in self.steps:
            self.files += snapshot_plots(self.scenario, driver.outdir)

    def close(self) -> list[Path]:
        return self.files


def _snapshot_steps(cfg) -> set[int]:
    """Steps at the middle of the first ``snapshots`` phases of the protocol that the run reaches."""
    p = cfg.protocol
    durations = [p.osculum_contraction_s, p.inflation_s, p.canal_contraction_s, p.recovery_s]
    starts = np.concatenate([[0.0], np.cumsum(durations)[:-1]])
    times = [start + 0.5 * length for start, length in zip(starts, durations)][:cfg.output.snapshots]
    steps = int(round(cfg.end_time / cfg.time.dt))
    return {max(1, int(round(t / cfg.time.dt))) for t in times if t <= cfg.end_time} & set(range(1, steps + 1))


def plot_sneeze(series: dict, outdir: Path, cfg) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = series["t"]
    unit = "mm^2" if cfg.sponge.dim == 2 else "mm^3"  # 2D: per mm of depth
    fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    axes[0].plot(t, series["expelled_volume"], label="through the osculum")
    axes[0].plot(t, series["water_left_sponge"], "--", label="left the body (seepage flux)")
    axes[0].plot(t, series["sponge_volume"][0] - series["sponge_volume"], ":", label="decrease of sponge volume")
    axes[0].set_ylabel(f"water volume [{unit}]")
    axes[0].legend()
    axes[1].plot(t, series["sponge_volume"])
    axes[1].set_ylabel(f"sponge volume [{unit}]")
    axes[2].plot(t, series["osculum_tension"], label="osculum fibres")
    axes[2].plot(t, series["wall_tension"], label="wall fibres")
    axes[2].set_ylabel("tension / E")
    axes[2].set_xlabel("t [s]")
    axes[2].legend()
    depth = " per mm of depth" if cfg.sponge.dim == 2 else ""
    fig.suptitle(f"sponge sneeze, {cfg.sponge.dim}D (volumes in {unit}{depth})")
    fig.tight_layout()
    path = outdir / "sneeze_volumes.png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return [path]


def snapshot_plots(scenario, outdir: Path) -> list[Path]:
    """The current water speed and direction (2D), gathered on rank 0 (collective)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.tri as mtri

    from .sneeze import sneeze_phase

    run = scenario
    st = run.stepper
    P1v = fem.VectorFunctionSpace(run.msh, ("Lagrange", 1))
    u = fem.Function(P1v)
    u.interpolate(fem.Expression(Fields.of(st.w).u_f, P1v.element.interpolation_points()))
    owned = P1v.dofmap.index_map.size_local
    xy = P1v.tabulate_dof_coordinates()[:owned, :2]
    values = u.x.array.reshape(-1, 2)[:owned]
    xy_all, v_all = st.comm.gather(xy, root=0), st.comm.gather(values, root=0)
    if st.comm.rank != 0:
        return []
    xy, values = np.concatenate(xy_all), np.concatenate(v_all)
    speed = np.linalg.norm(values, axis=1) * run.units.length / run.units.time * 1e6  # um/s
    tri = mtri.Triangulation(xy[:, 0], xy[:, 1])
    fig, ax = plt.subplots(figsize=(7, 6))
    shade = ax.tricontourf(tri, speed, levels=30, cmap="viridis")
    fig.colorbar(shade, ax=ax, label="water speed [um/s]")
    gx, gy = np.meshgrid(np.linspace(xy[:, 0].min(), xy[:, 0].max(), 90),
                         np.linspace(xy[:, 1].min(), xy[:, 1].max(), 75))
    ux = mtri.LinearTriInterpolator(tri, values[:, 0])(gx, gy)
    uy = mtri.LinearTriInterpolator(tri, values[:, 1])(gx, gy)
    if np.ma.filled(np.hypot(ux, uy), 0.0).max() > 0:
        ax.streamplot(gx, gy, np.ma.filled(ux, 0.0), np.ma.filled(uy, 0.0), color="w", density=1.2, linewidth=0.6,
                      arrowsize=0.7)
    geo = run.cfg.sponge
    w, a, h = 0.5 * geo.body_width, geo.atrium_half_width, geo.body_height
    ax.plot([-w, -w, -a, -a], [0, h, h, geo.base_thickness], "r-", lw=1)
    ax.plot([w, w, a, a], [0, h, h, geo.base_thickness], "r-", lw=1)
    ax.plot([-a, a], [geo.base_thickness] * 2, "r-", lw=1)
    ax.set_xlim(xy[:, 0].min(), xy[:, 0].max())
    ax.set_ylim(xy[:, 1].min(), xy[:, 1].max())
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    t_s = st.t * run.units.time
    ax.set_title(f"water flow at t = {t_s:.0f} s ({sneeze_phase(run.cfg.protocol, t_s)})")
    path = outdir / f"flow_t{t_s:07.1f}s.png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return [path]

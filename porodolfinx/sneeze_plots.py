"""The sneeze's pictures: the volumes over the protocol, the kymograph of the contraction along
the wall, and flow snapshots in the middle of each phase and an animation (2D), each with the
protocol's phases shaded or named; written on rank 0 under temporary names and renamed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from dolfinx import fem

from .exports import Export
from .forms import Fields
from .io import atomic_path
from .sneeze_protocol import SneezeSchedule

PHASE_COLOURS = {"rest": "0.6", "osculum contraction": "tab:orange", "inflation": "tab:blue",
                 "canal contraction": "tab:red", "recovery": "tab:green"}
PHASE_SHORT = {"rest": "rest", "osculum contraction": "constrict", "inflation": "inflate",
               "canal contraction": "contract", "recovery": "recover"}


def _kind(cfg) -> str:
    """The sponge's coordinates for a title: "axisymmetric (r, z)", "2D" or "3D"."""
    return "axisymmetric (r, z)" if cfg.sponge.axisymmetric else f"{cfg.sponge.dim}D"


def _phases(protocol):
    """(name, start, end) of the rest and of every phase of the protocol, in order (s)."""
    windows = [(name, lo, hi) for _, name, lo, hi in SneezeSchedule(protocol).phase_windows()]
    rest = [("rest", 0.0, windows[0][1])] if windows[0][1] > 0 else []
    return rest + windows


def _shade_phases(ax, protocol, legend: bool = False, alpha: float = 0.08) -> None:
    """The protocol's phases as coloured spans over the time axis (the rest unshaded), their
    names in the legend once if ``legend``."""
    named = set()
    for name, lo, hi in _phases(protocol):
        if name != "rest":
            ax.axvspan(lo, hi, color=PHASE_COLOURS[name], alpha=alpha, lw=0,
                       label=name if legend and name not in named else None)
            named.add(name)


def _phase_strip(ax, protocol, t_now: float | None = None) -> None:
    """A timeline of the whole protocol on ``ax``: each phase a coloured bar named inside it (where
    it is wide enough), the time ``t_now`` [s] marked."""
    phases = _phases(protocol)
    total = phases[-1][2]
    for name, lo, hi in phases:
        ax.axvspan(lo, hi, color=PHASE_COLOURS[name], alpha=0.35, lw=0)
        if (hi - lo) > 0.08 * total:
            ax.text(0.5 * (lo + hi), 0.5, PHASE_SHORT[name], ha="center", va="center", fontsize=7)
    if t_now is not None:
        ax.axvline(t_now, color="k", lw=2)
    ax.set_xlim(0.0, total)
    ax.set_ylim(0.0, 1.0)
    ax.set_yticks([])
    ax.tick_params(axis="x", labelsize=7)
    ax.set_xlabel("t [s]", fontsize=7, labelpad=1)


class FlowSnapshots(Export):
    """:func:`snapshot_plots` after the steps at the middle of the first ``[output] snapshots``
    phases of the protocol (2D), from ``sampler`` (:class:`FlowSampler`)."""

    def __init__(self, scenario, sampler):
        self.scenario, self.sampler = scenario, sampler
        self.steps = _snapshot_steps(scenario.cfg)
        self.files: list[Path] = []

    def after_step(self, driver, step: int) -> None:
        if step in self.steps:
            self.files += snapshot_plots(self.scenario, driver.outdir, self.sampler)

    def close(self) -> list[Path]:
        return self.files


def _snapshot_steps(cfg) -> set[int]:
    """Steps at the middle of the first ``snapshots`` phases of the protocol that the run reaches."""
    windows = list(SneezeSchedule(cfg.protocol).phase_windows())[:cfg.output.snapshots]
    times = [0.5 * (lo + hi) for _, _, lo, hi in windows]
    steps = int(round(cfg.end_time / cfg.time.dt))
    return {max(1, int(round(t / cfg.time.dt))) for t in times if t <= cfg.end_time} & set(range(1, steps + 1))


def plot_sneeze(series: dict, outdir: Path, cfg) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = series["t"]
    unit = "mm^2" if cfg.sponge.volume_unit != "mm^3" else "mm^3"  # a plane section: per mm of depth
    fig, axes = plt.subplots(5, 1, figsize=(7, 12), sharex=True)
    axes[0].plot(t, series["expelled_volume"], label="out through the osculum")
    axes[0].plot(t, series["dermal_outflow"], "--", label="out through the dermis (ostia)")
    axes[0].plot(t, series["sponge_volume"][0] - series["sponge_volume"], ":", label="decrease of the sponge volume")
    axes[0].set_ylabel(f"water volume [{unit}]")
    axes[1].plot(t, series["osculum_outflow_rate"], label="out through the osculum (< 0: back in)")
    axes[1].axhline(0.0, color="0.5", lw=0.5)
    axes[1].set_ylabel(f"outflow rate [{unit}/s]")
    speed = axes[1].secondary_yaxis("right", functions=(lambda q: 1e3 * q / cfg.sponge.opening_area,
                                                        lambda v: 1e-3 * v * cfg.sponge.opening_area))
    speed.set_ylabel("mean speed [um/s]")
    axes[1].legend(fontsize=8)
    axes[2].plot(t, series["osculum_aperture"], label="osculum aperture (width at the ring / at rest)")
    axes[2].set_ylabel("aperture")
    axes[2].legend(fontsize=8)
    axes[3].plot(t, series["sponge_volume"] - series["sponge_volume"][0], label="sponge (tissue and atrium)")
    axes[3].plot(t, series["tissue_volume"] - series["tissue_volume"][0], "--", label="tissue")
    axes[3].set_ylabel(f"volume change [{unit}]")
    axes[3].legend(fontsize=8)
    axes[4].plot(t, series["osculum_tension"], label="osculum ring")
    axes[4].plot(t, series["wall_tension"], label="wall fibres (behind the front)")
    axes[4].plot(t, series["ostia_closed"] * max(series["wall_tension"].max(), 1e-12), ":",
                 label="ostia closed (scaled)")
    axes[4].set_ylabel("tension / tissue modulus")
    axes[4].set_xlabel("t [s]")
    axes[4].legend(fontsize=8)
    for ax in axes:
        _shade_phases(ax, cfg.protocol, legend=ax is axes[0])
    axes[0].legend(fontsize=8)  # after the shading: the phases' names are in it
    depth = " per mm of depth" if unit == "mm^2" else ""
    fig.suptitle(f"sponge sneeze, {_kind(cfg)} (volumes in {unit}{depth})")
    fig.tight_layout()
    path = outdir / "sneeze_volumes.png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return [path]


def plot_kymograph(sampler, outdir: Path, cfg) -> list[Path]:
    """``sneeze_kymograph.png`` (rank 0): the tissue's compression rate along the wall tract
    (arclength from the base) against time, from the samples of
    :class:`porodolfinx.sneeze_summary.FrontSampler` (``sneeze_kymograph.csv``), with the
    prescribed front, the measured arrivals the front's speed is fitted to, and the phases on a
    timeline above. The colours are symmetric about 0 and span the largest rate after each
    cycle's reopening (the release at the reopening compresses the whole tract at once and
    would wash the front out)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, rates, arclength = np.array(sampler.times), np.array(sampler.rates), sampler.arclength
    if t.size < 2:
        return []
    schedule = SneezeSchedule(cfg.protocol)
    after = np.zeros(t.size, bool)
    for c in schedule.cycles:
        after |= (t > c.reopened + 1e-6) & (t <= c.recovery + 1e-9)
    limit = float(np.nanmax(np.abs(rates[after] if after.any() else rates)))
    limit = limit if limit > 0 else 1.0
    fig, (strip, ax) = plt.subplots(2, 1, figsize=(9, 5.2), sharex=True, gridspec_kw=dict(height_ratios=[1, 10]))
    image = ax.pcolormesh(t, arclength, rates.T, shading="nearest", cmap="RdBu_r", vmin=-limit, vmax=limit)
    fig.colorbar(image, ax=[strip, ax], label="compression rate -div u_s [1/s] (> 0: contracting)")
    speeds = sampler.front_speeds(cfg.protocol)
    for k, (c, found) in enumerate(zip(schedule.cycles, sampler.arrivals(cfg.protocol))):
        tt = np.linspace(c.contraction, c.recovery, 200)
        front = np.array([schedule.wall_front(x) for x in tt])
        inside = (front >= 0) & (front <= arclength[-1])
        ax.plot(tt[inside], front[inside], "k--", lw=1,
                label=f"prescribed front, {cfg.protocol.wall_wave_speed:g} um/s" if k == 0 else None)
        if found is not None:
            s, arrival, clear = found
            measured = speeds[k].get("measured_um_s")
            ax.plot(arrival[clear], s[clear], "ko", ms=3, label=(
                "arrival of the largest rate" + (f", fitted {measured:.2f} um/s" if measured is not None else "")
                if k == 0 else None))
    ax.set_ylim(arclength[0], arclength[-1])
    ax.set_xlabel("t [s]")
    ax.set_ylabel("along the wall tract from the base [mm]")
    ax.legend(fontsize=8, loc="upper left")
    _phase_strip(strip, cfg.protocol)
    strip.set_xlabel("")
    strip.set_title(f"the contraction along the wall, {_kind(cfg)} sponge", fontsize=10)
    path = outdir / "sneeze_kymograph.png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return [path]


class FlowSampler:
    """The water's velocity and the body indicator of the label at the P1 nodes, gathered on rank 0
    (collective): the spaces and the compiled expressions made once for the run (made at every
    output, as they were, they took 8.6 s of the main job's 111 outputs, most of it the JIT's
    lookups: benchmarks/results/main_job_profile.md)."""

    def __init__(self, scenario):
        st = scenario.stepper
        self.comm = st.comm
        P1v = fem.VectorFunctionSpace(scenario.msh, ("Lagrange", 1))
        P1 = fem.FunctionSpace(scenario.msh, ("Lagrange", 1))
        self.velocity, self.body = fem.Function(P1v), fem.Function(P1)
        state = Fields.of(st.w)
        self._velocity = fem.Expression(state.u_f, P1v.element.interpolation_points())
        self._body = fem.Expression(scenario.tissue(st.model.label(state)), P1.element.interpolation_points())
        self.owned = P1.dofmap.index_map.size_local
        self.xy = P1.tabulate_dof_coordinates()[:self.owned, :2]

    def __call__(self):
        """(positions, water velocities, body indicator) at the P1 nodes on rank 0, None elsewhere."""
        self.velocity.interpolate(self._velocity)
        self.body.interpolate(self._body)
        parts = self.comm.gather((self.xy, self.velocity.x.array.reshape(-1, 2)[:self.owned],
                                  self.body.x.array[:self.owned]), root=0)
        if self.comm.rank != 0:
            return None
        return tuple(np.concatenate([p[i] for p in parts]) for i in range(3))


def _speed_um_s(scenario, values) -> np.ndarray:
    return np.linalg.norm(values, axis=1) * scenario.units.length / scenario.units.time * 1e6


def speed_colour_range(speeds, fastest: float | None = None, decades: float = 3) -> tuple[float, float]:
    """The colour range (um/s, log scale) of a flow picture: ``decades`` below the fastest speed
    (the frame's own, or ``fastest``), so that the pumped flow in the canals (tens of um/s at rest)
    shows beside the osculum's jet (linear colours from 0 to the jet's speed left the canals dark)."""
    top = float(np.max(speeds)) if fastest is None else float(fastest)
    if not top > 0:  # no flow at all (a run at rest): any range shows it as the slowest colour
        top = 1.0
    return top * 10.0 ** -decades, top


def _whole_section(scenario, flow):
    """(positions, velocities, body indicator) of the whole section: the modelled half and its
    mirror image (u_r -> -u_r) where the model is a half."""
    xy, values, body = flow
    geo = scenario.cfg.sponge
    if geo.half_only:
        mirrored = xy[:, 0] > 1e-9 * geo.bath_width
        xy = np.vstack([xy, xy[mirrored] * [-1.0, 1.0]])
        values = np.vstack([values, values[mirrored] * [-1.0, 1.0]])
        body = np.concatenate([body, body[mirrored]])
    return xy, values, body


class FlowPicture:
    """The water speed and direction with the tissue's current outline (the body indicator's 1/2
    contour) and the initial one at time ``t_s`` [s], the phase named above and the protocol's
    timeline below with the time marked, as a matplotlib figure (rank 0). The speed's colours are
    on a log scale over ``speed_range`` (um/s; by default :func:`speed_colour_range` of the
    flow); the water's direction as streamlines, or (``streamlines`` False, the animation's
    frames) as arrows of one length.

    The figure's fixed parts (axes, colour bar, the outline at rest, the timeline) are built once;
    :meth:`frame` draws another flow's layers (colours, arrows, outline, title, time mark) over
    them without redrawing the rest (built and drawn whole, a rank's 56 frames of the main job's
    animation took 21.0 s, most of it the axes and the colour bar; now 6.6 s:
    benchmarks/results/main_job_profile.md)."""

    def __init__(self, scenario, flow, dpi: int, t_s: float, speed_range=None, streamlines: bool = True):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        import matplotlib.tri as mtri

        self.scenario, self.streamlines = scenario, streamlines
        xy, values, body = _whole_section(scenario, flow)
        geo = scenario.cfg.sponge
        self.tri = mtri.Triangulation(xy[:, 0], xy[:, 1])
        speed = _speed_um_s(scenario, values)
        low, high = speed_colour_range(speed) if speed_range is None else speed_range
        self.levels = np.geomspace(low, high, 31)
        self.fig, (ax, strip) = plt.subplots(2, 1, figsize=(7, 6.8), dpi=dpi, gridspec_kw=dict(height_ratios=[14, 1]))
        self.ax, self.strip = ax, strip
        self.layers = self._draw_layers(values, body, speed)
        ticks = list(10.0 ** np.arange(np.ceil(np.log10(low)), np.floor(np.log10(high)) + 1)) + [high]
        bar = self.fig.colorbar(self.layers[0], ax=[ax, strip], label="water speed [um/s] (log scale)", ticks=ticks)
        bar.ax.set_yticklabels([f"{v:.3g}" for v in ticks])
        w, a, h = 0.5 * geo.body_width, geo.atrium_half_width, geo.body_height
        for side in (1, -1):
            ax.plot([side * w, side * w, side * a, side * a], [0, h, h, geo.base_thickness], "r:", lw=0.8)
        ax.plot([-a, a], [geo.base_thickness] * 2, "r:", lw=0.8)
        ax.set_xlim(xy[:, 0].min(), xy[:, 0].max())
        ax.set_ylim(xy[:, 1].min(), xy[:, 1].max())
        ax.set_aspect("equal")
        if geo.axisymmetric:
            ax.axvline(0.0, color="0.7", lw=0.6, ls="--")
            ax.set_xlabel("r [mm] (the (r, z) half mirrored about the axis, dashed)")
            ax.set_ylabel("z [mm]")
        else:
            ax.set_xlabel("x [mm]" + (" (the modelled half mirrored)" if geo.mirror else ""))
            ax.set_ylabel("y [mm]")
        self.title = self.fig.suptitle("", fontsize=13)
        ax.set_title("tissue outline red (dotted: at rest); white: the water's " + ("streamlines" if streamlines
                     else "direction"), fontsize=8)
        _phase_strip(strip, scenario.cfg.protocol)
        self.marker = strip.axvline(t_s, color="k", lw=2)
        self._name(t_s)
        self._background = None

    def _name(self, t_s: float) -> None:
        protocol = self.scenario.protocol
        self.title.set_text(f"t = {t_s:.0f} s: {protocol.phase(t_s)}")
        self.title.set_color(PHASE_COLOURS[protocol.phase_name(t_s)])
        self.marker.set_xdata([t_s, t_s])

    def _draw_layers(self, values, body, speed) -> list:
        """The flow's own artists on the axes: the speed's colours (first: the colour bar's), the
        water's direction, the tissue's outline."""
        import matplotlib.tri as mtri
        from matplotlib.colors import LogNorm

        ax, tri, levels = self.ax, self.tri, self.levels
        low, high = levels[0], levels[-1]
        shade = ax.tricontourf(tri, np.clip(speed, low, high), levels=levels, cmap="viridis", norm=LogNorm(low, high))
        layers = [shade]
        x, y = tri.x, tri.y
        if self.streamlines:
            gx, gy = np.meshgrid(np.linspace(x.min(), x.max(), 90), np.linspace(y.min(), y.max(), 75))
        else:  # arrows on a coarse grid: streamlines took 85 % of an animation frame's drawing
            gx, gy = np.meshgrid(np.linspace(x.min(), x.max(), 31), np.linspace(y.min(), y.max(), 26))
        ux = np.ma.filled(mtri.LinearTriInterpolator(tri, values[:, 0])(gx, gy), 0.0)
        uy = np.ma.filled(mtri.LinearTriInterpolator(tri, values[:, 1])(gx, gy), 0.0)
        norm = np.hypot(ux, uy)
        if norm.max() > 0 and self.streamlines:
            ax.streamplot(gx, gy, ux, uy, color="w", density=1.2, linewidth=0.6, arrowsize=0.7)
        elif norm.max() > 0:  # the direction only (the colours give the speed)
            moving = norm > 0
            layers.append(ax.quiver(gx[moving], gy[moving], ux[moving] / norm[moving], uy[moving] / norm[moving],
                                    color="w", scale=45, width=0.002, headwidth=4))
        # over the outline at rest (zorder 2), whichever was drawn first
        layers.append(ax.tricontour(tri, body, levels=[0.5], colors="r", linewidths=1.2, zorder=2.1))
        return layers

    @staticmethod
    def _artists(layer) -> list:
        return list(getattr(layer, "collections", [layer]))  # a contour set (matplotlib 3.6) is its collections

    def frame(self, flow, t_s: float) -> np.ndarray:
        """The picture of another flow on the same positions at ``t_s`` [s], as RGB pixels: the
        fixed parts drawn once (the first call), then only this flow's layers over them, with the
        fixed lines and the frame on top as in the whole figure."""
        if self.streamlines:
            raise ValueError("FlowPicture.frame redraws arrows only (streamlines=False)")
        canvas, ax = self.fig.canvas, self.ax
        overlays = list(ax.lines) + list(ax.spines.values()) + list(self.strip.texts)
        dynamic = [self.title, self.marker]
        if self._background is None:
            for artist in [a for layer in self.layers for a in self._artists(layer)] + overlays + dynamic:
                artist.set_visible(False)
            canvas.draw()
            self._background = canvas.copy_from_bbox(self.fig.bbox)
            for artist in overlays + dynamic:
                artist.set_visible(True)
        for layer in self.layers:
            for artist in self._artists(layer):
                artist.remove()
        _, values, body = _whole_section(self.scenario, flow)
        self.layers = self._draw_layers(values, body, _speed_um_s(self.scenario, values))
        self._name(t_s)
        canvas.restore_region(self._background)
        on_axes = [a for layer in self.layers for a in self._artists(layer)] + list(ax.lines)
        for artist in sorted(on_axes, key=lambda a: a.get_zorder()) + list(ax.spines.values()):
            ax.draw_artist(artist)
        for artist in sorted([self.marker] + list(self.strip.texts), key=lambda a: a.get_zorder()):
            self.strip.draw_artist(artist)  # the phases' names over the time mark, as in the whole figure
        self.fig.draw_artist(self.title)
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        import matplotlib.pyplot as plt

        plt.close(self.fig)


def snapshot_plots(scenario, outdir: Path, sampler) -> list[Path]:
    """The current water speed and direction with the tissue's outline (2D; collective), from
    ``sampler`` (:class:`FlowSampler`)."""
    flow = sampler()
    if flow is None:
        return []
    t_s = scenario.stepper.t * scenario.units.time
    picture = FlowPicture(scenario, flow, dpi=110, t_s=t_s)
    path = outdir / f"flow_t{t_s:07.1f}s.png"
    with atomic_path(path) as tmp:
        picture.fig.savefig(tmp, format="png")
    picture.close()
    return [path]


class FlowAnimation(Export):
    """``sneeze_flow.gif``: the water flow and the tissue's outline at every output of the run
    (2D), from ``sampler`` (:class:`FlowSampler`). The flows are kept on rank 0 and drawn at the
    end, by all ranks, on one log colour scale for the whole run (``SPEED_DECADES`` below its
    fastest speed), so that the jet and the resting flow compare across frames; a restarted run
    animates its own outputs."""

    FRAME_DPI = 72
    FRAME_MS = 120
    SPEED_DECADES = 3

    def __init__(self, scenario, outdir: Path, sampler):
        self.scenario, self.sampler, self.path = scenario, sampler, Path(outdir) / "sneeze_flow.gif"
        self.flows = []

    def start(self, driver, resumed: bool) -> None:
        if resumed:  # a fresh run records its first output itself
            self.at_output(driver)

    def at_output(self, driver) -> None:
        flow = self.sampler()
        if flow is not None:
            self.flows.append((self.scenario.stepper.t * self.scenario.units.time, flow))

    def close(self) -> list[Path]:
        """Draw the frames (collective: dealt round-robin to the ranks, which draw them in
        parallel; rank 0 writes the GIF)."""
        comm = self.scenario.stepper.comm
        root = comm.rank == 0
        if not comm.bcast(bool(self.flows) if root else None, root=0):
            return []
        fastest = comm.bcast(max(_speed_um_s(self.scenario, flow[1]).max() for _, flow in self.flows)
                             if root else None, root=0)
        speed_range = speed_colour_range(None, fastest, self.SPEED_DECADES)
        dealt = comm.scatter([self.flows[rank::comm.size] for rank in range(comm.size)] if root else None, root=0)
        drawn = comm.gather(self._frames(dealt, speed_range), root=0)
        if not root:
            return []
        frames = [None] * len(self.flows)
        for rank, part in enumerate(drawn):
            frames[rank::comm.size] = part
        with atomic_path(self.path) as tmp:
            frames[0].save(tmp, format="GIF", save_all=True, append_images=frames[1:], duration=self.FRAME_MS, loop=0)
        return [self.path]

    def _frames(self, dealt, speed_range) -> list:
        """This rank's frames as palette images, on one picture."""
        from PIL import Image

        if not dealt:
            return []
        picture = FlowPicture(self.scenario, dealt[0][1], dpi=self.FRAME_DPI, t_s=dealt[0][0],
                              speed_range=speed_range, streamlines=False)
        try:
            return [Image.fromarray(picture.frame(flow, t_s)).convert("P", palette=Image.ADAPTIVE)
                    for t_s, flow in dealt]
        finally:
            picture.close()

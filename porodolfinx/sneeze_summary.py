"""The measured outcomes of a sneeze, per inflation-contraction cycle (``sneeze_summary.json``).

Read from the time series (physical units; volumes in mm^3, in a plane section mm^2 per mm of
depth) and
from the contraction front's arrival along a wall tract (:class:`FrontSampler`):

- inflation: the sponge volume's growth while the osculum is constricted, from the start of the
  constriction to the end of the inflation phase (positive: the pump inflated the sponge against
  the constricted osculum; negative: the ring's pull on the lips narrowed it more), and its peak
  growth over that time;
- contraction: from the sponge volume's largest value in the contraction phase to its smallest
  after it (within the phase), the decrease, the water that left through the osculum and through
  the dermis meanwhile, and the osculum's share of the decrease;
- the peak excurrent speed: the largest mean speed through the osculum's opening (its flux over
  its area) over the cycle;
- the resting pumped flow: the mean osculum flux over the second half of the rest (or the whole
  rest, if its second half holds one output), also in body (tissue) volumes per hour;
- the contraction front's speed: the arrival times of the largest compression rate of the tissue
  along a wall tract, fitted by a straight line against the arclength, beside the prescribed one.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from dolfinx import fem

from .exports import Export
from .forms import Fields
from .io import atomic_path
from .probes import PointProbe
from .sneeze_protocol import SneezeSchedule

FRONT_SAMPLES = 24  # points along the wall tract
FRONT_FIT_RANGE = (0.15, 0.85)  # fraction of the tract used for the front's speed (away from its ends)
# a point's largest compression rate in the contraction marks the front's arrival only if it stands
# out: at least this fraction of the median peak along the fitted part of the tract (where the
# front does not get within the contraction, the largest rate is another event's, e.g. the
# osculum's reopening)
FRONT_PEAK_FRACTION = 0.3


def _window(t, lo, hi):
    return np.flatnonzero((t >= lo - 1e-9) & (t <= hi + 1e-9))


def _rate(t, y):
    """dy/dt between successive rows, at the later row (the first row: 0)."""
    rate = np.zeros_like(y)
    rate[1:] = np.diff(y) / np.maximum(np.diff(t), 1e-300)
    return rate


def cycle_outcomes(series: dict, protocol, opening_area: float) -> list[dict]:
    """The per-cycle outcomes of :mod:`porodolfinx.sneeze_summary` from the time series."""
    t, V = series["t"], series["sponge_volume"]
    out, derm = series["expelled_volume"], series["dermal_outflow"]
    speed = _rate(t, out) / opening_area  # mm/s
    cycles = []
    for k, c in enumerate(SneezeSchedule(protocol).cycles):
        record = {"cycle": k + 1, "start_s": c.start}
        constricted = _window(t, c.start, c.contraction)
        if constricted.size >= 2:
            record["inflation_volume_increase"] = float(V[constricted[-1]] - V[constricted[0]])
            record["inflation_peak_increase"] = float(V[constricted].max() - V[constricted[0]])
        contraction = _window(t, c.contraction, c.recovery)
        if contraction.size >= 2:
            top = contraction[np.argmax(V[contraction])]
            after = contraction[contraction >= top]
            bottom = after[np.argmin(V[after])]
            decrease = float(V[top] - V[bottom])
            through = float(out[bottom] - out[top])
            record.update(contraction_volume_decrease=decrease, contraction_from_s=float(t[top]),
                          contraction_to_s=float(t[bottom]), osculum_outflow=through,
                          dermal_outflow=float(derm[bottom] - derm[top]),
                          osculum_share=through / decrease if decrease > 0 else None)
        whole = _window(t, c.start, c.end)
        if whole.size:
            record["peak_excurrent_speed_um_s"] = float(1e3 * speed[whole].max())
        cycles.append(record)
    return cycles


def resting_flow(series: dict, protocol) -> dict | None:
    """The mean osculum flux (mm^3/s) over the second half of the rest (the whole rest if it holds
    one output, as the 3D default's 60 s steps do), and in tissue volumes/h."""
    if protocol.rest_s <= 0:
        return None
    t = series["t"]
    rows = _window(t, 0.5 * protocol.rest_s, protocol.rest_s)
    if rows.size < 2:
        rows = _window(t, 0.0, protocol.rest_s)
    if rows.size < 2:
        return None
    flux = float((series["expelled_volume"][rows[-1]] - series["expelled_volume"][rows[0]]) / (t[rows[-1]] - t[rows[0]]))
    return {"osculum_flux": flux, "body_volumes_per_hour": 3600.0 * flux / float(series["tissue_volume"][0])}


class FrontSampler(Export):
    """The tissue's compression rate -div u_s (1/s) along the first modelled wall tract at every
    output, sampled at :data:`FRONT_SAMPLES` labels of it, and the front's arrival times: at each
    point the time of the largest rate in each cycle's contraction after the osculum's reopening
    (collective; rank 0 keeps the samples)."""

    def __init__(self, scenario):
        self.scenario = scenario
        self.times: list[float] = []
        self.rates: list[np.ndarray] = []

    def start(self, driver, resumed: bool) -> None:
        sc = self.scenario
        msh = sc.msh
        dim = msh.geometry.dim
        tracts = [f for f in sc.fibres if f.group == "wall" and all(c >= 0 for c in f.start[:dim - 1])]
        self.tract = tracts[0]
        start, end = np.asarray(self.tract.start, float), np.asarray(self.tract.end, float)
        self.arclength = np.linspace(0, np.linalg.norm(end - start), FRONT_SAMPLES)
        points = start + np.outer(self.arclength / self.arclength[-1], end - start)  # labels = positions at t = 0
        self.probe = PointProbe(msh, points)
        Q = fem.FunctionSpace(msh, ("DG", 1))
        self.rate = fem.Function(Q)
        self.expression = fem.Expression(-sc.stepper.model.coords.div(Fields.of(sc.stepper.w).u_s), Q.element.interpolation_points())

    def at_output(self, driver) -> None:
        sc = self.scenario
        self.rate.interpolate(self.expression)
        row = self.probe.gather(self.rate)
        if sc.msh.comm.rank == 0:
            self.times.append(sc.stepper.t * sc.units.time)
            self.rates.append(row[:, 0] / sc.units.time)

    def checkpoint_arrays(self) -> dict[str, np.ndarray]:
        return {"front_times": np.array(self.times), "front_rates": np.array(self.rates).reshape(-1, FRONT_SAMPLES)}

    def restore(self, arrays: dict[str, np.ndarray]) -> None:
        if "front_times" in arrays:
            self.times, self.rates = list(arrays["front_times"]), list(arrays["front_rates"])

    def front_speeds(self, protocol) -> list[dict]:
        """Per cycle: the fitted speed of the compression front (um/s), the number of points it
        was fitted to (where the front's arrival stands out) and the prescribed speed (rank 0)."""
        t, rates = np.array(self.times), np.array(self.rates)
        results = []
        lo, hi = (int(f * (FRONT_SAMPLES - 1)) for f in FRONT_FIT_RANGE)
        for k, c in enumerate(SneezeSchedule(protocol).cycles):
            # after the osculum's reopening: the inflated sponge's release through the jet
            # compresses the whole tract at once (pump on: the largest rate at every point)
            rows = _window(t, c.reopened + 1e-6, c.recovery)
            record = {"cycle": k + 1, "prescribed_um_s": protocol.wall_wave_speed}
            if rows.size >= 3:
                window = rates[rows][:, lo:hi + 1]
                arrival = t[rows][np.nanargmax(window, axis=0)]
                peak = np.nanmax(window, axis=0)
                clear = peak >= FRONT_PEAK_FRACTION * np.nanmedian(peak)
                record["fitted_points"] = int(clear.sum())
                # a slope needs arrivals at 3 different outputs (a front that crosses the fitted
                # range between two outputs has none: the output interval is too coarse)
                if np.unique(arrival[clear]).size >= 3:
                    slope = np.polyfit(arrival[clear], self.arclength[lo:hi + 1][clear], 1)[0]  # mm/s
                    record["measured_um_s"] = float(1e3 * slope)
            results.append(record)
        return results


def write_summary(path: Path, series: dict, cfg, sampler: FrontSampler | None) -> Path:
    """``sneeze_summary.json`` (rank 0)."""
    geo = cfg.sponge
    summary = {"dim": geo.dim, "coordinates": geo.coordinates, "shape": geo.shape if geo.dim == 3 else "section",
               "pump": cfg.pump.enabled, "units": f"{geo.volume_unit}, s, um/s",
               "resting_flow": resting_flow(series, cfg.protocol) if cfg.pump.enabled else None,
               "cycles": cycle_outcomes(series, cfg.protocol, geo.opening_area)}
    if sampler is not None:
        for record, front in zip(summary["cycles"], sampler.front_speeds(cfg.protocol)):
            record["front_speed"] = front
    with atomic_path(path) as tmp:
        Path(tmp).write_text(json.dumps(summary, indent=2) + "\n")
    return path

"""The classical poroelastic benchmarks as column runs, and their errors against the analytical
solutions of :mod:`porodolfinx.analytical` (used by the demos, the tests and
benchmarks/poroelastic.py, so that all three measure the same thing).

Each ``*_config`` returns the :class:`porodolfinx.config.Config` of one case; each ``*_errors``
takes the case's config and the :class:`porodolfinx.interval.FemSolution1D` of the run (rank 0)
and returns the errors as a dict. Quasi-static cases use small densities (inertia negligible:
the relaxation time m g0 / K is 1e-4 of the consolidation time) and a smooth load ramp resolved
by 20 steps at the default dt: the implicit midpoint rule does not damp the stiff modes a load
step would excite (an alternating error of about f'' dt^2 / 8 of the load history f), and the
compressible matrix's in-phase wave has no friction to damp it (the cases use the default
scheme, the midpoint rule; BDF2 damps both). The pore pressure is the multiplier: with the
midpoint rule it belongs to the step midpoint and is compared with the reference at t - dt/2.
"""

from __future__ import annotations

import numpy as np

from .analytical import Mandel, SteadyFlow, Telegraph, Terzaghi, biot_parameters
from .config import Config
# Cryer's sphere has its measures with its scenario; they are named here beside the other benchmarks'
from .cryer import (CRYER_SKIP_STEPS, CryerConfig, cryer_comparison_start, cryer_errors,  # noqa: F401
                    cryer_peak, cryer_plot, cryer_reference)

MODELS = ("doubly_incompressible", "compressible_matrix")
QUASI_STATIC = {"K": 10.0, "rho_f": 1e-3, "rho_s0": 1e-3, "alpha": 1.0, "beta": 1.0, "shear": 0.5, "g0": 0.5}


def _base(kind: str, dim: int, cells: int, cross_cells: int, dt: float, t_end: float, interval: float,
          model: dict, boundary: dict, load: dict, L: float = 1.0, width: float = 1.0) -> Config:
    return Config().replace(
        model={"kind": kind, **model}, muscle={"kind": "none"},
        domain={"periodic": False, "dim": dim, "L": L, "width": width, "cells": cells, "cross_cells": cross_cells},
        time={"dt": dt, "t_end": t_end}, output={"interval": interval},
        boundary=boundary, load=load, solver={"reuse_jacobian": True})


def pressure_times(cfg: Config, t: np.ndarray) -> np.ndarray:
    """The times the recorded pore pressures belong to (:func:`porodolfinx.schemes.multiplier_times`)."""
    from .schemes import multiplier_times

    return multiplier_times(cfg.time.scheme, cfg.time.dt, t)


# -- 1. Terzaghi ---------------------------------------------------------------------------
# the load ramps of Terzaghi's column: the compressible matrix's in-phase wave has no friction to
# damp it, and a 2-unit ramp leaves it at 8e-4 of the load (1.7e-4 with 8 units; 64 cells, dt 0.1)
TERZAGHI_RAMP = {"doubly_incompressible": 2.0, "compressible_matrix": 8.0}


def terzaghi_config(kind: str = MODELS[0], dim: int = 1, cells: int = 32, dt: float = 0.1,
                    time_factor: float = 1.0, load: float = 1e-3, ramp: float | None = None) -> Config:
    """Fixed impermeable bottom (left, x = 0), loaded drained top (right, x = L = 1), free-slip
    sides; up to T_v = c_v t / L^2 = ``time_factor``; ``ramp`` default :data:`TERZAGHI_RAMP`."""
    ramp = TERZAGHI_RAMP[kind] if ramp is None else ramp
    cfg = _base(kind, dim, cells, 2, dt, 1.0, 1.0, QUASI_STATIC,
                {"left": "fixed", "right": "loaded", "sides": "free_slip" if dim > 1 else ""},
                {"traction": load, "ramp": ramp})
    c_v = biot_parameters(cfg.model, dim).consolidation_1d
    steps = int(np.ceil(time_factor / c_v / dt / 10)) * 10
    return cfg.replace(time={"t_end": steps * dt}, output={"interval": steps * dt / 10})


def terzaghi_reference(cfg: Config) -> Terzaghi:
    return Terzaghi(biot_parameters(cfg.model, cfg.domain.dim), cfg.domain.L, cfg.load.traction, cfg.load.ramp)


def terzaghi_errors(cfg: Config, solution) -> dict:
    """Pore pressure (max over nodes and output times) and settlement errors, relative to the load."""
    ref = terzaghi_reference(cfg)
    load = cfg.load.traction
    tp = pressure_times(cfg, solution.t)
    pressure = max(float(np.abs(solution.pressure[i] - ref.pressure(solution.x, tp[i])).max())
                   for i in range(len(tp)))
    settlement = max(abs(s - ref.settlement(t)) for s, t in zip(solution.timeseries["settlement"], solution.t))
    # c_v from the run alone: late in the consolidation the settlement approaches its drained value
    # T L / M_oed as exp(-pi^2 c_v t / (4 L^2)) (the first mode)
    t = solution.t
    gap = load * cfg.domain.L / ref.biot.oedometric - solution.timeseries["settlement"]
    late = np.flatnonzero(np.array([ref.time_factor(s) for s in t]) >= 0.3)
    c_v_fitted = float(-4 * cfg.domain.L ** 2 / np.pi ** 2 * np.polyfit(t[late], np.log(gap[late]), 1)[0]) \
        if len(late) >= 2 else float("nan")
    return {"pressure": pressure / load, "settlement": settlement * ref.biot.oedometric / (load * cfg.domain.L),
            "c_v": ref.biot.consolidation_1d, "c_v_fitted": c_v_fitted, "skempton": ref.biot.skempton}


# -- 2. Mandel ------------------------------------------------------------------------------
def mandel_config(kind: str = MODELS[0], dim: int = 2, cells: int = 8, dt: float = 0.05, time_factor: float = 0.15,
                  force: float = 1e-3, ramp: float = 1.0, cross_cells: int | None = None) -> Config:
    """The quarter [0, 1]^2 (3D: the slab [0, 1]^3, free slip at z = 0 and 1): symmetry planes
    left and bottom (free slip), drained right side, rigid plate on top carrying ``force`` (3D:
    per unit thickness), up to c t / a^2 = ``time_factor``. ``cells`` along x, ``cross_cells``
    (default ``cells``) across: Mandel's pressure does not depend on y and his displacements are
    linear in y, so the P2 space holds them exactly across and 2 cells there suffice."""
    boundary = {"left": "free_slip", "right": "drained", "bottom": "free_slip", "top": "plate"}
    if dim == 3:
        boundary.update(back="free_slip", front="free_slip")
    cfg = _base(kind, dim, cells, cells if cross_cells is None else cross_cells, dt, 1.0, 1.0, QUASI_STATIC,
                boundary, {"force": force, "ramp": ramp})
    c = mandel_reference(cfg).consolidation
    steps = int(np.ceil(time_factor / c / dt / 10)) * 10
    return cfg.replace(time={"t_end": steps * dt}, output={"interval": steps * dt / 10})


def mandel_reference(cfg: Config) -> Mandel:
    thickness = cfg.domain.width if cfg.domain.dim == 3 else 1.0
    return Mandel(biot_parameters(cfg.model, cfg.domain.dim), cfg.domain.L, cfg.domain.width,
                  cfg.load.force / thickness, cfg.load.ramp)


def mandel_errors(cfg: Config, solution) -> dict:
    """Pore pressure along the bottom (max over nodes and outputs, relative to the undrained
    pressure p0) and plate settlement (relative to its drained value); the centre pressure's
    peak over p0 (above 1: the Mandel-Cryer effect)."""
    ref = mandel_reference(cfg)
    p0 = ref.initial_pressure()
    tp = pressure_times(cfg, solution.t)
    pressure = max(float(np.abs(solution.pressure[i] - ref.pressure(solution.x, tp[i])).max())
                   for i in range(len(tp)))
    drained = abs(ref.plate_settlement(1e9))
    settlement = max(abs(s - ref.plate_settlement(t)) for s, t in zip(solution.timeseries["settlement"], solution.t))
    reference_peak = max(float(ref.pressure([0.0], t)[0]) for t in np.linspace(0, tp[-1], 200)) / p0
    return {"pressure": pressure / p0, "settlement": settlement / drained,
            "centre_peak": float(np.max(solution.pressure[:, 0])) / p0, "centre_peak_reference": reference_peak}


# -- 3. steady flow through a layer -----------------------------------------------------------
# the large drops (units of alpha): under the compressible matrix's drop the pores open upstream
# (Kozeny-Carman: 1.4x Darcy's flux at 0.1); at 0.2 the friction there falls toward free water's
# and Newton stalls during the ramp (step 17 of the default case, linear convergence)
LARGE_DROP = {"doubly_incompressible": 0.3, "compressible_matrix": 0.1}

def flow_config(kind: str = MODELS[0], friction: str = "constant", drop: float = 1e-3, cells: int = 32,
                dt: float = 0.5, time_factor: float = 8.0, ramp: float = 10.0) -> Config:
    """Pressure ``drop`` at the drained upstream face (left), permeable support downstream (right),
    until c_v t / L^2 = ``time_factor`` (steady)."""
    cfg = _base(kind, 1, cells, 2, dt, 1.0, 1.0, {**QUASI_STATIC, "friction": friction},
                {"left": "drained", "right": "support"}, {"pressure_drop": drop, "ramp": ramp})
    c_v = biot_parameters(cfg.model, 1).consolidation_1d
    steps = int(np.ceil(time_factor / c_v / dt / 10)) * 10
    return cfg.replace(time={"t_end": steps * dt}, output={"interval": steps * dt / 10})


def flow_errors(cfg: Config, solution) -> dict:
    """The steady flux through the support, and at the last output the upstream solid label X(0)
    and the pore pressure profile, against the steady state; Darcy's flux g0^2 / K dP / L for
    comparison."""
    ref = SteadyFlow(cfg.model, cfg.domain.L, cfg.load.pressure_drop)
    # the volume drained through the support over the last 30 % of the run, over that time: the
    # compressible matrix's in-phase (frictionless) wave, left by the ramp at the 1e-4 level, would
    # show in the flux of one output
    t, drained = solution.t, solution.timeseries["drained_right"]
    start = int(np.argmin(np.abs(t - 0.7 * t[-1])))
    flux = float((drained[-1] - drained[start]) / (t[-1] - t[start]))
    profile = ref.profile()
    x, p, _, _ = profile
    darcy = cfg.model.g0 ** 2 / cfg.model.K * cfg.load.pressure_drop / cfg.domain.L
    X0 = ref.upstream_label(profile)
    fem_X0 = float(solution.xi[-1][0])
    compaction = -X0  # the reference length of solid the drag packed into the layer
    return {"flux": abs(flux - ref.flux) / ref.flux, "flux_vs_darcy": abs(flux - darcy) / darcy,
            "reference_flux_vs_darcy": abs(ref.flux - darcy) / darcy,
            "upstream_label": abs(fem_X0 - X0) / max(abs(compaction), 1e-300),
            "pressure": float(np.abs(solution.pressure[-1] - np.interp(solution.x, x, p)).max()) / ref.drop,
            "compaction": compaction}


# -- 4. the column's waves ---------------------------------------------------------------------
def wave_config(kind: str = MODELS[0], cells: int = 200, dt: float = 0.05, t_end: float = 25.0,
                load: float = 1e-3) -> Config:
    """The column [0, 10] at weak friction (K = 0.05, unit densities): fixed bottom (left), loaded
    drained top (right), the load ramped over 2 time units; an output every step."""
    model = {"K": 0.05, "rho_f": 1.0, "rho_s0": 1.0, "alpha": 1.0, "beta": 1.0, "g0": 0.5}
    return _base(kind, 1, cells, 2, dt, t_end, dt, model, {"left": "fixed", "right": "loaded"},
                 {"traction": load, "ramp": 2.0}, L=10.0)


def wave_reference(cfg: Config) -> Telegraph:
    return Telegraph(cfg.model, cfg.domain.L, cfg.load.traction, cfg.load.ramp)


def arrival(t: np.ndarray, signal: np.ndarray, level: float) -> float:
    """The time ``|signal|`` first reaches ``level`` (linear interpolation between outputs)."""
    magnitude = np.abs(signal)
    i = int(np.argmax(magnitude >= level))
    if magnitude[i] < level or i == 0:
        raise ValueError(f"the signal never reaches {level:.3g} after t = 0 (max {magnitude.max():.3g})")
    return float(t[i - 1] + (level - magnitude[i - 1]) / (magnitude[i] - magnitude[i - 1]) * (t[i] - t[i - 1]))


def bottom_strain(solution, h: float) -> np.ndarray:
    """The solid's strain at x = 0 from the label profile: u = -xi, one-sided second-order difference."""
    xi = solution.xi
    return -(-3 * xi[:, 0] + 4 * xi[:, 1] - xi[:, 2]) / (2 * h)


def wave_errors(cfg: Config, solution) -> dict:
    """Against the series solution, relative to the static strain T / alpha: the arrival time of
    the strain at the fixed bottom (when it first reaches half the static strain), the amplitude
    just behind the front (one ramp time after the reference arrival), the whole bottom strain
    trace, and the solid label displacement over the column and all outputs (relative to T L / alpha)."""
    ref = wave_reference(cfg)
    static_strain = cfg.load.traction / cfg.model.alpha
    strain_fem = bottom_strain(solution, cfg.domain.L / cfg.domain.cells)
    amplitudes = ref.solve(solution.t)  # the modal ODEs, integrated once for both comparisons
    strain_ref = ref.bottom_strain(solution.t, amplitudes)
    t_fem, t_ref = (arrival(solution.t, s, 0.5 * static_strain) for s in (strain_fem, strain_ref))
    behind = t_ref + cfg.load.ramp
    amplitude_fem, amplitude_ref = (float(np.interp(behind, solution.t, s)) for s in (strain_fem, strain_ref))
    xi_ref = -ref.solid_displacement(solution.x, solution.t, amplitudes)
    return {"arrival_time": abs(t_fem - t_ref) / t_ref, "amplitude": abs(amplitude_fem - amplitude_ref) / static_strain,
            "strain_trace": float(np.abs(strain_fem - strain_ref).max()) / static_strain,
            "displacement": float(np.abs(solution.xi - xi_ref).max()) / (static_strain * cfg.domain.L),
            "arrival_reference": t_ref, "amplitude_reference": amplitude_ref / static_strain,
            "travel_time": cfg.domain.L / ref.wave_speed}


# -- 5. Cryer's sphere (its measures live with the scenario, porodolfinx.cryer) --------------------
def cryer_config(kind: str = MODELS[0], cells: int = 8, dt: float = 0.005, time_factor: float = 0.5,
                 load: float = 1e-3, coordinates: str = "cartesian"):
    """Cryer's sphere (:class:`porodolfinx.cryer.CryerConfig`, its quasi-static model) with ``cells``
    per radius, steps of ``dt`` a^2 / c up to c t / a^2 = ``time_factor``, in the ``coordinates``
    ("cartesian": the octant; "axisymmetric": the (r, z) quarter disc)."""
    cfg = CryerConfig().replace(model={"kind": kind}, mesh={"cells_per_radius": cells}, load={"traction": load},
                                sphere={"coordinates": coordinates})
    a2c = cfg.sphere.radius ** 2 / cryer_reference(cfg).consolidation
    steps = int(round(time_factor / dt))
    return cfg.replace(time={"dt": dt * a2c, "t_end": steps * dt * a2c})

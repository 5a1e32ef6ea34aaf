"""Physics checks of the reduced 1D solver (paper: `PDE_XY`, `PDE_XY_2_incompressible`).

The solver is serial numpy; under ``mpirun -n 2`` each rank runs these checks on its own.
"""

import numpy as np
import pytest
from scipy.optimize import curve_fit

from porodolfinx.config import Config
from porodolfinx.reduced1d import PeriodicDerivative, output_times, solve_reduced

from helpers import observed_orders

pytestmark = pytest.mark.fast  # the whole module is in the quick selection (pytest -m fast)

MODELS = ["compressible_matrix", "doubly_incompressible"]
BASE = Config().replace(reduced=dict(derivative="spectral", integrator="DOP853", rtol=1e-10, atol=1e-12))
# smooth, non-resonant travelling waves (see demos/paper_1d_figures.py)
WAVES = {"compressible_matrix": dict(kind="travelling", S0=0.05, U=0.5),
         "doubly_incompressible": dict(kind="travelling", S0=0.1, U=1.0)}


def gross_momentum(cfg, sol):
    """max_t int rho_s0 |X_t| + rho_f g0 |Y_t| dx: the momentum scale of the motion."""
    h = sol.x[1] - sol.x[0]
    m = cfg.model
    return h * (m.rho_s0 * np.abs(sol.xi_t) + m.rho_f * m.g0 * np.abs(sol.phi_t)).sum(axis=1).max()


@pytest.mark.parametrize("kind", ["central", "spectral"])
def test_periodic_derivative_is_accurate_and_sums_to_zero(kind):
    L = 10.0
    errors = []
    for n in (64, 128):
        h = 2 * L / n
        x = -L + h * np.arange(n)
        f = np.exp(np.sin(np.pi * x / L))
        exact = np.pi / L * np.cos(np.pi * x / L) * f
        d = PeriodicDerivative(n, h, kind)(f)
        errors.append(np.abs(d - exact).max())
        assert abs(d.sum()) < 1e3 * np.finfo(float).eps * np.abs(d).sum()
    if kind == "spectral":
        assert max(errors) < 1e-12
    else:
        assert 3.8 < errors[0] / errors[1] < 4.2


def test_output_times_include_both_ends():
    times = output_times(1.0, 0.3)
    assert times[0] == 0.0 and times[-1] == 1.0
    assert np.allclose(np.diff(times)[:-1], 0.3)
    assert np.allclose(output_times(1.0, 0.1), np.linspace(0, 1, 11))


@pytest.mark.parametrize("model", MODELS)
def test_energy_conserved_without_friction_or_muscle(model):
    """K = 0, no muscle, smooth small disturbance: E constant to 1e-8 relative (`diss_energy`)."""
    cfg = BASE.replace(model=dict(kind=model, K=0.0), muscle=dict(kind="none"),
                       initial=dict(kind="gaussian", amplitude=0.01, width=1.0),
                       time=dict(t_end=20.0), output=dict(interval=0.5))
    sol = solve_reduced(cfg, progress=False)
    E = sol.timeseries["E"]
    assert sol.completed
    assert E[0] > 0
    assert np.abs(E - E[0]).max() / E[0] < 1e-8


@pytest.mark.parametrize("model", MODELS)
def test_energy_balance_with_friction_and_muscle(model):
    """E(t) - E(0) + int dissipation - int muscle power -> 0.

    With the work integrals carried by the ODE the balance closes to solver tolerance;
    with the trapezoidal rule on the output rates it converges at second order in
    the output interval.
    """
    residuals = []
    intervals = [0.2, 0.1, 0.05]
    for interval in intervals:
        cfg = BASE.replace(model=dict(kind=model), muscle=dict(kind="pulse", S0=0.1, T=1.0),
                           time=dict(t_end=8.0), output=dict(interval=interval))
        sol = solve_reduced(cfg, progress=False)
        ts = sol.timeseries
        scale = ts["work_muscle"][-1]
        assert scale > 0
        assert np.abs(ts["energy_residual"]).max() < 1e-8 * scale
        rate = ts["dissipation"] - ts["muscle_power"]
        integrated = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(ts["t"]) * (rate[1:] + rate[:-1]))])
        residuals.append(np.abs(ts["E"] - ts["E"][0] + integrated).max() / scale)
    orders = observed_orders(intervals, residuals)
    assert residuals[-1] < 1e-2
    print("trapezoid energy residuals", residuals, "orders", orders)
    assert np.all(orders > 1.8), (residuals, orders)


@pytest.mark.parametrize("model", MODELS)
def test_total_momentum_conserved(model):
    """Periodic: M = M_s + M_f conserved to 1e-10 of max |M_s| (`fluid_solid_momentum`)."""
    cfg = BASE.replace(model=dict(kind=model), muscle=WAVES[model], time=dict(t_end=50.0),
                       output=dict(interval=0.5))
    sol = solve_reduced(cfg, progress=False)
    ts = sol.timeseries
    assert sol.completed
    max_Ms = np.abs(ts["M_s"]).max()
    assert max_Ms > 1e-3 * gross_momentum(cfg, sol)  # the wave really propels the solid
    assert np.abs(ts["M"]).max() <= 1e-10 * max_Ms


def test_D_independent_of_x_doubly_incompressible():
    """(1-g0) X + g0 Y - x = D(t) (`Lagr_var_connect`): spread <= 1e-10, while D itself moves."""
    cfg = BASE.replace(model=dict(kind="doubly_incompressible"), muscle=WAVES["doubly_incompressible"],
                       time=dict(t_end=50.0), output=dict(interval=0.5))
    sol = solve_reduced(cfg, progress=False)
    ts = sol.timeseries
    D = (1 - cfg.model.g0) * sol.xi + cfg.model.g0 * sol.phi
    assert np.abs(D.max(axis=1) - D.min(axis=1) - ts["D_spread"]).max() < 1e-14
    assert ts["D_spread"].max() <= 1e-10
    assert np.abs(ts["D_mean"]).max() > 1e3 * ts["D_spread"].max()


@pytest.mark.parametrize("model", MODELS)
def test_central_differences_converge_at_second_order(model):
    reference_cells = 1024
    changes = dict(model=dict(kind=model), muscle=dict(kind="pulse"), time=dict(t_end=5.0),
                   output=dict(interval=0.5))
    ref = solve_reduced(BASE.replace(domain=dict(cells=reference_cells), **changes), progress=False)
    cells = [128, 256, 512]
    errors = []
    for n in cells:
        sol = solve_reduced(BASE.replace(domain=dict(cells=n), reduced=dict(derivative="central"), **changes),
                            progress=False)
        stride = reference_cells // n
        errors.append(np.abs(sol.xi - ref.xi[:, ::stride]).max() / np.abs(ref.xi).max())
    orders = observed_orders([1 / n for n in cells], errors)
    assert np.all((orders > 1.8) & (orders < 2.3)), (errors, orders)


def test_linearised_doubly_incompressible_is_a_damped_wave():
    """Small amplitude: m xi_tt + (K/g0) xi_t - g0 alpha xi_xx = 0, m = g0 rho_s0 + (1-g0)^2 rho_f.

    A cosine mode decays as A e^{-gamma t} (cos w t + gamma/w sin w t) with
    gamma = K / (2 g0 m) and w^2 + gamma^2 = (g0 alpha / m) k^2.
    """
    g0, rho_f, rho_s0, K, alpha, L, mode = 0.3, 1.0, 2.0, 0.2, 1.5, 10.0, 3
    cfg = BASE.replace(model=dict(kind="doubly_incompressible", g0=g0, rho_f=rho_f, rho_s0=rho_s0, K=K,
                                  alpha=alpha), muscle=dict(kind="none"), domain=dict(L=L, cells=64),
                       initial=dict(kind="mode", amplitude=1e-5, mode=mode),
                       time=dict(t_end=20.0), output=dict(interval=0.05))
    sol = solve_reduced(cfg, progress=False)
    k = np.pi * mode / L
    basis = np.cos(k * sol.x)
    amplitude = sol.xi @ basis / (basis @ basis)

    def damped(t, w, gamma):
        return 1e-5 * np.exp(-gamma * t) * (np.cos(w * t) + gamma / w * np.sin(w * t))

    (w, gamma), _ = curve_fit(damped, sol.t, amplitude, p0=(0.8, 0.1))
    m = g0 * rho_s0 + (1 - g0) ** 2 * rho_f
    speed = np.sqrt(w ** 2 + gamma ** 2) / k
    assert abs(speed / np.sqrt(g0 * alpha / m) - 1) < 0.01
    assert abs(gamma / (K / (2 * g0 * m)) - 1) < 0.01


@pytest.mark.parametrize("model", MODELS)
def test_integrators_agree(model):
    """LSODA (the paper's integrator) and DOP853 give the same solution."""
    changes = dict(model=dict(kind=model), muscle=dict(kind="pulse"), time=dict(t_end=3.0),
                   output=dict(interval=0.5), domain=dict(cells=64))
    a = solve_reduced(BASE.replace(**changes), progress=False)
    b = solve_reduced(BASE.replace(reduced=dict(integrator="LSODA", rtol=1e-10, atol=1e-12), **changes),
                      progress=False)
    assert np.abs(a.xi - b.xi).max() < 1e-6 * np.abs(a.xi).max()


def test_resonant_wave_stops_with_reason_and_keeps_results():
    """The paper's compressible travelling wave (S0 = 1, U = 1) loses regularity (X_x -> 0)."""
    cfg = BASE.replace(model=dict(kind="compressible_matrix"), muscle=dict(kind="travelling", S0=1.0, U=1.0),
                       time=dict(t_end=20.0), output=dict(interval=0.1), domain=dict(cells=128))
    sol = solve_reduced(cfg, progress=False)
    assert not sol.completed
    assert "lost regularity" in sol.message and "min_stretch" in sol.message
    assert 1.0 < sol.t[-1] < 5.0
    assert sol.xi.shape == (len(sol.t), 128)
    assert sol.timeseries["min_stretch"][-1] >= cfg.reduced.min_stretch

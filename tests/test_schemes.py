"""The time schemes (porodolfinx.schemes): BDF2 against the implicit midpoint rule.

BDF2 must be second order in dt (against the reduced 1D equations, and by manufactured solutions
in 2D and 3D, multiplier included), conserve the total momentum to round-off, close the energy
balance at order 2, damp the stiff modes a sudden load excites (L-stability: the quasi-static
regime), and carry its history through step doubling and checkpoints. Serial and under
``mpirun -n 2``.
"""

import numpy as np
import pytest
from helpers import observed_orders
from mpi4py import MPI

from porodolfinx.config import Config, ConfigError, config_from_dict
from porodolfinx.run import solve_interval
from porodolfinx.manufactured import ManufacturedSolution, difference_norms, run_manufactured
from porodolfinx.verification import terzaghi_config

from helpers import WAVES, pulse_config, xi_error
from helpers import reduced_reference as reference

PULSE = pulse_config()

COMM = MPI.COMM_WORLD
BDF2 = {"scheme": "bdf2"}


@pytest.mark.parametrize("model", ["compressible_matrix", "doubly_incompressible"])
def test_bdf2_second_order_against_the_reduced_solution(model, comm):
    """Relative L2 error of xi over all outputs against the reduced equations. Measured orders
    1.90, 1.93 (compressible), 2.0, 2.0 (doubly) at 256 cells. BDF2's error constant is about
    4 times the midpoint rule's (7 % at dt = 0.2), so the study starts at dt = 0.1. Guards the
    coefficients: backward Euler throughout (a0 = 1, a2 = 0) gives orders 0.96, 0.98."""
    base = PULSE.replace(model=dict(kind=model), domain=dict(cells=256), time=BDF2)
    ref = reference(base)
    dts = [0.1, 0.05, 0.025]
    errors = [xi_error(solve_interval(base.replace(time=dict(dt=dt)), comm, progress=False), ref, comm) for dt in dts]
    orders = observed_orders(dts, errors)
    assert np.all((orders > 1.8) & (orders < 2.3)), (errors, orders)


@pytest.mark.fast
@pytest.mark.parametrize("model", ["compressible_matrix", "doubly_incompressible"])
def test_bdf2_conserves_the_total_momentum(model, comm):
    """Conservation form: the coefficients sum to zero and the first step is backward Euler, so
    M = M_s + M_f stays at round-off (1e-10 of max |M_s|) under travelling contraction waves.
    Guards the conservation form: the momenta of every level weighted with the new level's
    rho g and rho_s (differencing u alone) leave M at 0.2 of max |M_s|."""
    cfg = Config().replace(model=dict(kind=model), muscle=WAVES[model], domain=dict(cells=32),
                           time=dict(t_end=5.0, dt=0.1, scheme="bdf2"), output=dict(interval=0.5))
    ts = solve_interval(cfg, comm, progress=False).timeseries
    assert np.abs(ts["M_s"]).max() > 1e-5
    assert np.abs(ts["M"]).max() <= 1e-10 * np.abs(ts["M_s"]).max()


def test_bdf2_energy_balance_residual_second_order_in_dt(comm):
    """E(t) - E(0) + int dissipation - int muscle power (doubly incompressible, 256 cells), the
    rates of the end states integrated by BDF2 itself (rule "bdf2"). BDF2 damps the elastic waves
    numerically (the midpoint rule does not: 1e-5 at dt = 0.2), so the residual is 0.13 of the
    muscle work at dt = 0.2; measured 1.1e-2, 3.0e-3, 7.6e-4 at dt = 0.05, 0.025, 0.0125, orders
    1.91, 1.96 (1.68, 1.83 from dt = 0.2). Guards the rule: the one-point (midpoint) sum of
    end-state rates leaves an O(dt) residual (orders 0.77, 0.90)."""
    residuals = []
    dts = [0.05, 0.025, 0.0125]
    for dt in dts:
        cfg = Config().replace(model=dict(kind="doubly_incompressible"), domain=dict(cells=256),
                               time=dict(t_end=4.0, dt=dt, scheme="bdf2"), output=dict(interval=0.4))
        ts = solve_interval(cfg, comm, progress=False).timeseries
        residuals.append(np.abs(ts["energy_residual"]).max() / ts["work_muscle"].max())
    orders = observed_orders(dts, residuals)
    assert np.all(orders > 1.8), (residuals, orders)
    assert residuals[-1] < 1e-3


def late_alternation(scheme: str, dt: float) -> float:
    """max |p^{n+1} - 2 p^n + p^{n-1}| over the nodes and the second half of the steps of a sudden
    Terzaghi load (32 cells, up to T_v = 0.5), relative to the load (on every rank)."""
    cfg = terzaghi_config(cells=32, dt=dt, ramp=0.0, time_factor=0.5)
    sol = solve_interval(cfg.replace(time={"scheme": scheme}, output={"interval": dt}), COMM, progress=False)
    value = None
    if COMM.rank == 0:
        p = sol.pressure / cfg.load.traction
        second = np.abs(p[2:] - 2 * p[1:-1] + p[:-2]).max(axis=1)
        value = float(second[len(second) // 2:].max())
    return COMM.bcast(value, root=0)


def test_bdf2_damps_the_stiff_modes_of_a_sudden_load():
    """L-stability. A load applied at once excites consolidation modes much faster than the step
    (dt c_v / h^2 = 26 at dt = 1): the midpoint rule's amplification factor tends to -1 and those
    modes alternate from step to step, BDF2's tends to 0 and they are gone within a few steps.
    What is left of the second difference is then the smooth solution's dt^2 p_tt. Measured
    (second half of the steps): midpoint 4.6e-2 (dt = 1) and 2.4e-2 (dt = 0.5), order 1; BDF2
    2.3e-3 and 5.5e-4, order 2. Guards the L-stability: BDF2's rates with the terms at the step
    midpoint (the midpoint rule's evaluation state) keep the alternation."""
    midpoint = late_alternation("midpoint", 1.0)
    bdf2, finer = late_alternation("bdf2", 1.0), late_alternation("bdf2", 0.5)
    assert bdf2 < 5e-3 and midpoint > 10 * bdf2, (midpoint, bdf2)
    assert np.log2(bdf2 / finer) > 1.8, (bdf2, finer)


@pytest.mark.parametrize("kind, dim, cells, t_end, steps, amplitude", [
    pytest.param("doubly_incompressible", 2, 6, 0.16, (8, 16, 32), 0.08, marks=pytest.mark.fast),
    ("compressible_matrix", 2, 6, 0.16, (8, 16, 32), 0.04),
])
def test_bdf2_manufactured_solution_second_order_in_dt(kind, dim, cells, t_end, steps, amplitude):
    """Differences of successive final states (the spatial error cancels), every field: BDF2's
    multiplier belongs to the step end, so unlike the midpoint rule's its order is 2 too.
    BDF2 damps the mesh's elastic modes at a rate that depends on dt, so the order is reached late:
    measured (2D doubly, 6 cells, from 8 to 32 steps) xi 1.70, phi 1.78, u_f 1.82, u_s 1.76,
    mu 1.62, and 1.8-1.94 from 16 to 64 steps. 3D, and finer meshes: benchmarks/results/mms_bdf2.md
    (a 3D case here would take minutes: 1.4 s per step at 2 cells). Guards the manufactured
    source's time: evaluated at the step midpoint instead of t^{n+1}, xi's order falls to 0.7 (2D)."""
    solution = ManufacturedSolution(omega=8.0, amplitude=amplitude)
    runs = []
    for n in steps:
        cfg = config_from_dict({
            "model": {"kind": kind, "K": 1.0, "g0": 0.5},
            "muscle": {"kind": "patch", "S0": 0.2, "W": 0.3, "T": 1.0},
            "domain": {"dim": dim}, "time": {"t_end": t_end, "dt": t_end / n, "scheme": "bdf2"},
            "output": {"interval": t_end}, "solver": {"atol": 1e-11, "rtol": 1e-11}}, Config)
        runs.append(run_manufactured(cfg, cells, n, solution, COMM))
    differences = [difference_norms(a, b) for a, b in zip(runs, runs[1:])]
    for field in differences[0]:
        if kind == "compressible_matrix" and field == "lam":
            continue  # the projected pressure is algebraic: it follows the labels
        order = np.log2(differences[0][field] / differences[1][field])
        assert order >= 1.6, (field, order, differences)


def test_scheme_registry_matches_the_config_choices():
    from porodolfinx.config import TIME_SCHEMES
    from porodolfinx.schemes import SCHEME_TYPES

    assert tuple(SCHEME_TYPES) == TIME_SCHEMES


def test_unknown_scheme_is_refused():
    with pytest.raises(ConfigError, match=r"\[time\] scheme = 'rk4'.*midpoint.*bdf2"):
        Config().replace(time={"scheme": "rk4"})


@pytest.mark.fast
def test_bdf2_restarts_after_a_sudden_load():
    """A load applied at once jumps the state at t = 0+: the unloaded state before it is no history
    to difference across. BDF2 drops its history after the step where a boundary load jumps and
    starts afresh (TR-BDF2) from the loaded state. Sudden Terzaghi load, doubly incompressible,
    32 cells, dt = 0.05: the largest pressure error over the nodes at the second step is 1.2 % of
    the load (the drained face's unresolved layer), and 8.5 % with the history kept across the jump,
    the bug this catches (BDF2's second step then takes the jump as a rate: Cryer's compressible
    sphere was 9 % of p0 off there)."""
    from porodolfinx.verification import pressure_times, terzaghi_reference

    cfg = terzaghi_config("doubly_incompressible", cells=32, dt=0.05, ramp=0.0, time_factor=0.2)
    cfg = cfg.replace(time={"scheme": "bdf2"}, output={"interval": cfg.time.dt})
    sol = solve_interval(cfg, COMM, progress=False)
    if COMM.rank == 0:
        ref = terzaghi_reference(cfg)
        tp = pressure_times(cfg, sol.t)
        second = float(np.abs(sol.pressure[2] - ref.pressure(sol.x, tp[2])).max()) / cfg.load.traction
        assert second < 0.03, second

"""FEniCSx interval mode against the reduced equations (the independent reference).

Collective: under ``mpirun -n 2`` the mesh is distributed over both ranks.
"""

import subprocess
import sys
import tomllib

import numpy as np
import pytest
from mpi4py import MPI

from porodolfinx.cli import main
from porodolfinx.config import Config
from porodolfinx.run import solve_interval

from helpers import MODELS, WAVES, clean_env, observed_orders, pulse_config, write_shared, xi_error
from helpers import reduced_reference as reference

PULSE = pulse_config()


@pytest.mark.fast
@pytest.mark.parametrize("model", MODELS)
def test_total_momentum_exact_and_D_consistent(model, comm):
    """Conservation form: M = M_s + M_f conserved to 1e-10 of max |M_s| (periodic)."""
    cfg = Config().replace(model=dict(kind=model), muscle=WAVES[model], domain=dict(cells=32),
                           time=dict(t_end=5.0, dt=0.1), output=dict(interval=0.5))
    sol = solve_interval(cfg, comm, progress=False)
    ts = sol.timeseries
    assert sol.completed
    assert np.abs(ts["M_s"]).max() > 1e-5
    assert np.abs(ts["M"]).max() <= 1e-10 * np.abs(ts["M_s"]).max()


def test_D_spread_shrinks_at_second_order(comm):
    """(1-g0) X + g0 Y - x = D(t) (`Lagr_var_connect`): with the passive fluid label and a weakly
    imposed constraint its spread is a discretisation error, O(h^2) (not round-off: see README)."""
    spreads = []
    cells = [64, 128, 256]
    for n in cells:
        cfg = PULSE.replace(model=dict(kind="doubly_incompressible"), domain=dict(cells=n), time=dict(dt=0.05))
        spreads.append(solve_interval(cfg, comm, progress=False).timeseries["D_spread"].max())
    orders = observed_orders([1 / n for n in cells], spreads)
    assert np.all(orders > 1.7), (spreads, orders)


@pytest.mark.parametrize("model, min_order", [("compressible_matrix", 1.8), ("doubly_incompressible", 3.0)])
def test_converges_in_h_to_the_reduced_solution(model, min_order, comm):
    """P2 labels and velocities: measured orders 2.06, 2.01 (compressible), 3.8, 4.1 (doubly)."""
    base = PULSE.replace(model=dict(kind=model))
    ref = reference(base)
    cells = [32, 64, 128]
    errors = [xi_error(solve_interval(base.replace(domain=dict(cells=n), time=dict(dt=0.00625)), comm,
                                      progress=False), ref, comm) for n in cells]
    orders = observed_orders([1 / n for n in cells], errors)
    assert errors[-1] < 1e-3
    assert np.all(orders > min_order), (errors, orders)


@pytest.mark.parametrize("model", MODELS)
def test_second_order_in_time(model, comm):
    """Implicit midpoint: measured orders 1.96, 1.90 (compressible), 2.05, 2.05 (doubly)."""
    base = PULSE.replace(model=dict(kind=model), domain=dict(cells=128))
    ref = reference(base)
    dts = [0.2, 0.1, 0.05]
    errors = [xi_error(solve_interval(base.replace(time=dict(dt=dt)), comm, progress=False), ref, comm)
              for dt in dts]
    orders = observed_orders(dts, errors)
    assert np.all((orders > 1.8) & (orders < 2.3)), (errors, orders)


def test_energy_balance_residual_second_order_in_dt(comm):
    """E(t) - E(0) + int dissipation - int muscle power, doubly incompressible, 256 cells."""
    residuals = []
    dts = [0.2, 0.1, 0.05]
    for dt in dts:
        cfg = Config().replace(model=dict(kind="doubly_incompressible"), domain=dict(cells=256),
                               time=dict(t_end=4.0, dt=dt), output=dict(interval=0.4))
        ts = solve_interval(cfg, comm, progress=False).timeseries
        residuals.append(np.abs(ts["energy_residual"]).max() / ts["work_muscle"].max())
    orders = observed_orders(dts, residuals)
    assert residuals[-1] < 1e-6
    assert np.all(orders > 1.7), (residuals, orders)


def test_compressible_energy_residual_shrinks_with_refinement(comm):
    residuals = []
    for n, dt in [(64, 0.1), (128, 0.05), (256, 0.025)]:
        cfg = Config().replace(model=dict(kind="compressible_matrix"), domain=dict(cells=n),
                               time=dict(t_end=4.0, dt=dt), output=dict(interval=0.4))
        ts = solve_interval(cfg, comm, progress=False).timeseries
        residuals.append(np.abs(ts["energy_residual"]).max() / ts["work_muscle"].max())
    assert np.all(np.diff(np.log(residuals)) < np.log(0.35)), residuals  # at least ~1.5 orders per halving




TWO_RANK_CASES = {
    "1D travelling wave": ('[model]\nkind = "doubly_incompressible"\n[muscle]\nkind = "travelling"\nS0 = 0.1\n'
                           'U = 1.0\n[domain]\ncells = 48\n[time]\nt_end = 2.0\ndt = 0.1\n[output]\ninterval = 0.5\n'),
    "2D muscle patch": ('[model]\nkind = "compressible_matrix"\n[muscle]\nkind = "patch"\nS0 = 0.2\nW = 0.3\n'
                        'fibre_angle = 30.0\n[domain]\ndim = 2\nL = 0.5\ncells = 8\ncross_cells = 8\n'
                        '[time]\nt_end = 0.4\ndt = 0.1\n[output]\ninterval = 0.2\n'),
    # the column's faces: a rigid plate (an MPC across the ranks), drained and free-slip faces, a load ramp
    "2D Mandel plate": ('[model]\nkind = "doubly_incompressible"\nK = 10.0\nrho_f = 0.001\nrho_s0 = 0.001\n'
                        '[muscle]\nkind = "none"\n[domain]\nperiodic = false\ndim = 2\nL = 1.0\ncells = 6\n'
                        'cross_cells = 6\n[boundary]\nleft = "free_slip"\nright = "drained"\nbottom = "free_slip"\n'
                        'top = "plate"\n[load]\nforce = 0.001\nramp = 0.2\n'
                        '[time]\nt_end = 0.4\ndt = 0.1\n[output]\ninterval = 0.2\n'),
    "1D compressible Terzaghi": ('[model]\nkind = "compressible_matrix"\nK = 10.0\n[muscle]\nkind = "none"\n'
                                 '[domain]\nperiodic = false\ncells = 16\nL = 1.0\n[boundary]\nright = "loaded"\n'
                                 '[load]\ntraction = 0.001\nramp = 0.2\n'
                                 '[time]\nt_end = 0.4\ndt = 0.1\n[output]\ninterval = 0.2\n'),
}


@pytest.mark.parametrize("case", TWO_RANK_CASES)
def test_two_ranks_equal_serial(case, shared_tmp_path, comm):
    """Distributed over 2 ranks, the run equals the serial one to 1e-10 (relative): the profiles
    and every column of the time series (so a diagnostic that misses its allreduce fails)."""
    from porodolfinx.config import config_from_dict
    from porodolfinx.io import read_timeseries

    text = TWO_RANK_CASES[case]
    cfg = config_from_dict(tomllib.loads(text), Config)
    if comm.size > 1:  # under mpirun: the same run on COMM_SELF is the serial one
        serial = solve_interval(cfg, MPI.COMM_SELF, progress=False)
        parallel = solve_interval(cfg, comm, progress=False)
        series = parallel.timeseries
        if comm.rank == 0:
            pairs = [(parallel.xi, serial.xi), (parallel.phi, serial.phi), (parallel.u_s, serial.u_s),
                     (parallel.pressure, serial.pressure)]
    else:  # serial suite: run the CLI under mpirun -n 2 and compare with this process
        serial = solve_interval(cfg, comm, progress=False)
        cfg_path = shared_tmp_path / "run.toml"
        cfg_path.write_text(text)
        out = shared_tmp_path / "np2"
        proc = subprocess.run(["mpirun", "-n", "2", sys.executable, "-m", "porodolfinx", "run", str(cfg_path),
                               "--output", str(out), "--quiet"], env=clean_env(), capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr[-2000:]
        profiles = np.load(out / "profiles.npz")
        # the same points to round-off (OpenBLAS's dgemm in the push-forward rounds by block shape)
        assert np.abs(profiles["x"] - serial.x).max() <= 8 * np.finfo(float).eps * np.abs(serial.x).max()
        pairs = [(profiles["xi"], serial.xi), (profiles["phi"], serial.phi), (profiles["u_s"], serial.u_s),
                 (profiles["pressure"], serial.pressure)]
        series = read_timeseries(out / "timeseries.csv")
    assert set(series) == set(serial.timeseries)
    for key, expected in serial.timeseries.items():
        assert np.abs(series[key] - expected).max() <= 1e-10 * np.abs(expected).max() + 1e-14, key
    if comm.rank == 0:
        for a, b in pairs:
            assert np.abs(a - b).max() <= 1e-10 * np.abs(b).max()


@pytest.mark.fast
def test_failed_newton_stops_with_reason_and_keeps_outputs(shared_tmp_path, comm, capsys):
    cfg_path = shared_tmp_path / "fail.toml"
    # one Newton iteration cannot reach atol = 1e-30
    write_shared(comm, cfg_path, "[domain]\ncells = 16\n[time]\nt_end = 1.0\ndt = 0.1\n[output]\ninterval = 0.1\n"
                 "[solver]\natol = 1e-30\nrtol = 1e-30\nmax_iterations = 1\n")
    out = shared_tmp_path / "fail"
    assert main(["run", str(cfg_path), "--output", str(out), "--quiet"]) == 1
    comm.Barrier()
    series = np.load(out / "profiles.npz")
    assert series["t"].tolist() == [0.0]  # the state before the failed step is kept
    if comm.rank == 0:
        printed = capsys.readouterr().out
        assert "Newton did not converge in 1 iterations" in printed and "stopped at t = 0" in printed


@pytest.mark.parametrize("text, words", [
    ("[time]\ndt = 0.03", ["[time] t_end", "multiple of [time] dt"]),
    ("[time]\ndt = 0.04\nt_end = 2.0\n[output]\ninterval = 0.1", ["[output] interval", "multiple"]),
    ("[fem]\ndegree = 1", ["[fem] degree", "from 2 to 4"]),
    ("[solver]\nlinear_solver = 'umfpack'", ["[solver] linear_solver", "mumps"]),
    ("[model]\nfriction = 'darcy'", ["[model] friction", "kozeny_carman"]),
    ("[solver]\nprefix = 'bad prefix'", ["[solver] prefix", "ending in '_'"]),
    ("[time]\nadaptive = 'yes'", ["[time] adaptive", "true or false"]),
    ("[time]\nadaptive = true\ntolerance = 0.0", ["[time] tolerance", "0 < tolerance < 1"]),
    ("[time]\ndt_min = 0.5", ["[time] dt_min", "dt_min <= dt"]),
])
def test_bad_fem_config(text, words, shared_tmp_path, comm, capsys):
    path = shared_tmp_path / "bad.toml"
    write_shared(comm, path, text)
    out = shared_tmp_path / "out"
    assert main(["run", str(path), "--output", str(out), "--quiet"]) == 2
    if comm.rank == 0:
        err = capsys.readouterr().err
        assert all(word in err for word in words), err
    assert not out.exists()


@pytest.mark.parametrize("scheme", ["midpoint", "bdf2"])
def test_adaptive_steps_meet_the_tolerance_and_retry_rejected_steps(scheme, comm):
    """Step doubling: the error against the reduced solution falls with the tolerance; a first
    step far too large is rejected and retried, and the run still lands on every output time.
    BDF2 continues from the accepted step's two ends (dt / dt_prev <= 2)."""
    base = PULSE.replace(model=dict(kind="doubly_incompressible"), domain=dict(cells=128),
                         time=dict(t_end=2.0, dt=0.4, adaptive=True, scheme=scheme))
    ref = reference(base)
    errors = []
    for tolerance in (1e-3, 1e-4):
        sol = solve_interval(base.replace(time=dict(tolerance=tolerance)), comm, progress=False)
        ts = sol.timeseries
        assert sol.completed
        assert np.allclose(ts["t"], [0.0, 0.4, 0.8, 1.2, 1.6, 2.0], rtol=0, atol=1e-12)
        assert ts["rejected_steps"][-1] >= 1
        assert np.abs(ts["M"]).max() <= 1e-10 * ts["M_gross"].max()
        errors.append(xi_error(sol, ref, comm))
    assert errors[1] < 0.5 * errors[0], errors
    # measured 7.2e-4 for BDF2: its local error estimates accumulate without the midpoint
    # rule's cancellations
    assert errors[1] < {"midpoint": 5e-4, "bdf2": 1e-3}[scheme], errors

"""Cryer's sphere: the reference checked two independent ways, the 3D octant against it, and
``porodolfinx cryer`` (serial and under ``mpirun -n 2``)."""

import math

import numpy as np
import pytest

from porodolfinx.analytical import BiotParameters, Cryer, cryer_radial_fe, talbot_inversion
from porodolfinx.io import read_timeseries

from helpers import assert_refused, write_shared

# the default model's parameters (porodolfinx.cryer.CryerModelSection): K_d = alpha = 1, G = 0.5,
# k = g0^2 / K = 0.025; M = beta = 1 for the compressible matrix, infinity for the doubly
# incompressible model
BIOT = {"doubly_incompressible": BiotParameters(bulk=1.0, shear=0.5, biot_modulus=math.inf, mobility=0.025, dim=3),
        "compressible_matrix": BiotParameters(bulk=1.0, shear=0.5, biot_modulus=1.0, mobility=0.025, dim=3)}
TIME_FACTORS = np.array([2e-3, 0.01, 0.03, 0.05, 0.1, 0.3, 1.0])


@pytest.mark.fast
@pytest.mark.parametrize("kind", BIOT)
def test_cryer_series_is_the_inverse_of_its_laplace_transform(kind):
    """The residue series against a numerical inversion (fixed Talbot) of the transformed solution
    it was derived from: the centre pressure within 1e-8 p0 at c t / a^2 from 2e-3 to 1 (measured
    2e-11); the series starts from the undrained state (the mean pressure's deficit grows as
    sqrt(c t), a drained surface layer); its peak lies above p0 (the Mandel-Cryer effect). Bug it catches: a wrong residue weight
    (3 beta / 2 written as 3 beta: the series is then half the inversion), or a root lost between
    0 and pi (the first interval's search starting at 0, where the characteristic function
    cancels to round-off)."""
    ref = Cryer(BIOT[kind], 1.0, 1e-3)
    times = TIME_FACTORS / ref.consolidation
    series = ref.centre_pressure(times)
    inverted = np.array([talbot_inversion(ref.centre_pressure_laplace, t) for t in times])
    assert np.abs(series - inverted).max() < 1e-8 * ref.initial_pressure, series - inverted
    # undrained at t = 0+: the mean pressure's deficit is the drained surface layer's, ~ sqrt(c t)
    deficit = 1 - ref.mean_pressure(np.array([1e-4, 4e-4]) / ref.consolidation) / ref.initial_pressure
    assert 1.8 < deficit[1] / deficit[0] < 2.2, deficit
    peak_time, peak = ref.peak()
    assert peak > 1.1 * ref.initial_pressure and 0.02 < peak_time * ref.consolidation < 0.06


@pytest.mark.fast
@pytest.mark.parametrize("kind", BIOT)
def test_cryer_series_agrees_with_a_radial_finite_element_solution(kind):
    """The series against cryer_radial_fe, a finite-element solution of the same linear problem in
    (r, t), written separately (P2 displacement, P1 pressure, implicit Euler with Richardson
    extrapolation): the centre pressure within 1e-3 of p0 and the surface displacement within 1e-3
    of its drained value a S0 / (3 K_d), at every sampled time (measured at most 2.7e-4 and 5.4e-5). Bug it
    catches: the surface displacement with the 1D-strain modulus M_oed in place of K_d (13 % of the
    drained value), or Skempton's B left out of p0 for compressible constituents (a factor 2)."""
    ref = Cryer(BIOT[kind], 1.0, 1e-3)
    a2c = 1.0 / ref.consolidation
    steps_per_unit = 2000
    times = np.round(TIME_FACTORS * steps_per_unit) / steps_per_unit * a2c
    fe = cryer_radial_fe(BIOT[kind], 1.0, 1e-3, times, elements=100, steps_per_unit=steps_per_unit)
    drained = 1e-3 / (3 * BIOT[kind].bulk)
    assert np.abs(fe["centre_pressure"] - ref.centre_pressure(times)).max() < 1e-3 * ref.initial_pressure
    assert np.abs(fe["surface_displacement"] - ref.surface_displacement(times)).max() < 1e-3 * drained


@pytest.mark.parametrize("kind", BIOT)
def test_the_octant_follows_cryers_series(kind, comm):
    """The 3D octant (6 cells per radius, dt = 0.01 a^2 / c, up to c t / a^2 = 0.15, past the peak)
    against Cryer's series from the third step on and from c t = h^2 (porodolfinx.cryer.cryer_comparison_start):
    the centre pressure within 3.5 % of p0, the
    surface displacement within 2 % of its drained value, the Mandel-Cryer peak within 1.5 % of p0
    and its time within 12 % (this coarse run's bounds; the default mesh's are in
    benchmarks/results/poroelastic.md). Bugs it catches (each tried): a symmetry plane left free
    (the octant is then no sphere: surface displacement 35 % of its drained value off), the load
    applied as a pore pressure instead of a traction (74 % off). The multistep history kept across
    the load's jump shows in the first steps, before the comparison starts:
    tests/test_schemes.py::test_bdf2_restarts_after_a_sudden_load catches it."""
    from porodolfinx.cryer import run_cryer
    from porodolfinx.verification import cryer_config, cryer_errors

    cfg = cryer_config(kind, cells=6, dt=0.01, time_factor=0.15)
    result = run_cryer(cfg, comm=comm, progress=False)
    assert result.completed, result.message
    errors = cryer_errors(cfg, result.series)
    assert errors["pressure"] < 0.035, errors
    assert errors["displacement"] < 0.02, errors
    assert errors["peak_error"] < 0.015 and errors["peak_time_error"] < 0.12, errors
    assert errors["peak"] > 1.05, errors  # the Mandel-Cryer effect itself


@pytest.mark.fast
def test_cryer_command_writes_its_series_and_refuses_bad_input(shared_tmp_path, comm, capsys):
    """``porodolfinx cryer CONFIG --output DIR`` writes timeseries.csv with t, centre_pressure and
    surface_displacement (a row per step), the XDMF fields and the picture against the series; a bad
    value is refused by ``cryer`` and by ``validate --for cryer`` (exit 2, one line, nothing written)."""
    from porodolfinx.cli import main

    config = shared_tmp_path / "cryer.toml"
    write_shared(comm, config, "[mesh]\ncells_per_radius = 3\n[time]\ndt = 0.24\nt_end = 0.96\n")
    out = shared_tmp_path / "out"
    assert main(["cryer", str(config), "--output", str(out), "--quiet"]) == 0
    comm.Barrier()
    series = read_timeseries(out / "timeseries.csv")
    assert np.allclose(series["t"], 0.24 * np.arange(5))
    assert series["centre_pressure"][0] == 0.0 and series["centre_pressure"][1] > 0.9e-3  # undrained: p0 = S0
    assert np.all(series["surface_displacement"][1:] < 0)  # the sphere shrinks
    for name in ("cryer.xdmf", "cryer.png", "config.toml"):
        assert (out / name).exists(), name
    bad = shared_tmp_path / "bad.toml"
    write_shared(comm, bad, "[load]\ntraction = 0.0\n")
    refused = shared_tmp_path / "refused"
    assert_refused([["cryer", bad, "--output", refused], ["validate", bad, "--for", "cryer"]],
                   ["[load] traction", "0.0", "nonzero"], comm, capsys, refused)


@pytest.mark.fast
@pytest.mark.parametrize("kind", BIOT)
def test_the_axisymmetric_quarter_disc_follows_cryers_series(kind, comm):
    """The same sphere in axisymmetric coordinates (the (r, z) quarter disc, [sphere] coordinates =
    "axisymmetric"; 8 cells per radius, dt = 0.005 a^2 / c, up to c t / a^2 = 0.15): the centre
    pressure within 2 % of p0 from the comparison's start, the Mandel-Cryer peak within 1 % of p0,
    the surface displacement within 0.5 % of its drained value (measured 0.93 / 0.90 %, 0.23 /
    0.75 %, 0.16 / 0.17 %, doubly incompressible / compressible matrix; the octant's at the same
    mesh and dt: benchmarks/results/poroelastic.md). Bug it catches (tried): the boundary measure
    weighted r instead of 2 pi r (the load is then 1 / (2 pi) of its value: the displacement 62 %
    and 76 % off). Leaving the Axis condition out passes: the hoop energy int (u_r / r)^2 r dr
    holds u_r near 0 on the axis by itself (test_axisymmetric.py checks the condition itself)."""
    from porodolfinx.cryer import run_cryer
    from porodolfinx.verification import cryer_config, cryer_errors

    cfg = cryer_config(kind, cells=8, dt=0.005, time_factor=0.15, coordinates="axisymmetric")
    result = run_cryer(cfg, comm=comm, progress=False)
    assert result.completed, result.message
    errors = cryer_errors(cfg, result.series)
    assert errors["pressure"] < 0.02, errors
    assert errors["peak_error"] < 0.01, errors
    assert errors["displacement"] < 0.005, errors
    assert errors["peak"] > 1.05, errors


@pytest.mark.fast
def test_cryer_command_takes_the_coordinates_from_the_sphere_section(shared_tmp_path, comm, capsys):
    """The same TOML as the octant's plus ``[sphere] coordinates = "axisymmetric"`` runs the (r, z)
    quarter disc (its XDMF is 2D, its undrained pressure p0 = S0); a [model] coordinates that
    contradicts the sphere's is refused (exit 2, naming both)."""
    from porodolfinx.cli import main

    config = shared_tmp_path / "cryer_rz.toml"
    write_shared(comm, config, '[sphere]\ncoordinates = "axisymmetric"\n[mesh]\ncells_per_radius = 4\n'
                 '[time]\ndt = 0.24\nt_end = 0.48\n')
    out = shared_tmp_path / "out_rz"
    assert main(["cryer", str(config), "--output", str(out), "--quiet"]) == 0
    comm.Barrier()
    series = read_timeseries(out / "timeseries.csv")
    assert 0.9e-3 < series["centre_pressure"][1] < 1.3e-3
    assert 'coordinates = "axisymmetric"' in (out / "config.toml").read_text()
    bad = shared_tmp_path / "bad_rz.toml"
    write_shared(comm, bad, '[model]\ncoordinates = "axisymmetric"\n')
    refused = shared_tmp_path / "refused_rz"
    assert_refused([["cryer", bad, "--output", refused]], ["[model] coordinates", "[sphere] coordinates"], comm,
                   capsys, refused)

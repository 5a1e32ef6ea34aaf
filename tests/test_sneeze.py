"""The coarse sneeze (size_factor 3, dt 20 s, the whole 600 s protocol): invariants,
physics and a regression against stored time series."""

import numpy as np
import pytest

from porodolfinx.sneeze import run_sneeze
from porodolfinx.sneeze_config import SneezeConfig
from porodolfinx.sneeze_diagnostics import volume_check
from conftest import REPO

COARSE = SneezeConfig().replace(mesh=dict(size_factor=3.0), time=dict(dt=20.0), output=dict(interval=60.0))
REFERENCE = REPO / "tests" / "data" / "sneeze_coarse.npz"  # regenerate: /usr/bin/python3 tests/data/regenerate.py
PINNED = ("expelled_volume", "sponge_volume", "E", "water_left_sponge")


@pytest.fixture(scope="module")
def coarse(tmp_path_factory):
    from mpi4py import MPI

    path = MPI.COMM_WORLD.bcast(str(tmp_path_factory.mktemp("sneeze")) if MPI.COMM_WORLD.rank == 0 else None)
    return run_sneeze(COARSE, path, MPI.COMM_WORLD, progress=False, plots=False)


def test_contraction_expels_water_and_recovers(coarse):
    s = coarse.series
    assert coarse.completed, coarse.message
    k = volume_check(s, COARSE.protocol).index
    shrink = s["sponge_volume"][0] - s["sponge_volume"]
    assert shrink[k] > 0.02 * s["sponge_volume"][0]  # the body shrinks by > 2 % in the canal contraction
    assert abs(s["water_left_sponge"][k] - shrink[k]) < 0.05 * shrink[k]  # the water leaves it (2.5 %)
    # recovery: back toward the rest volume
    assert abs(shrink[-1]) < 0.1 * shrink[k]
    assert abs(s["water_left_sponge"][-1]) < 0.2 * s["water_left_sponge"][k]


def test_solid_volume_and_net_outflow(coarse):
    """The solid volume int (1-g) is conserved to 1e-8 (measured 4.7e-9 here, 3.3e-14 on the default
    mesh: the label map is a bijection of the box, so only the quadrature of the material fields
    limits it). No net water leaves through the open top (the mixture is incompressible and the
    solid stays in the box): exactly for the consistent flux (measured 2e-15 of the body's
    shrinkage); the surface integral converges to it at first order (75 % here, 34 % on the
    default mesh, whose cells at the top are coarse)."""
    s = coarse.series
    drift = np.abs(s["solid_volume"] - s["solid_volume"][0]).max() / s["solid_volume"][0]
    assert drift < 1e-8
    material = np.abs(s["sponge_solid"] - s["sponge_solid"][0]).max() / s["sponge_solid"][0]
    assert material < 1e-7  # the body's own solid (3.5e-8)
    shrink = np.abs(s["sponge_volume"][0] - s["sponge_volume"]).max()
    assert np.abs(s["outflow_volume"]).max() <= 1e-12 * shrink
    assert np.abs(s["outflow_surface_volume"]).max() < shrink


def test_water_leaving_the_body_matches_its_shrinkage_better_at_smaller_steps(coarse, tmp_path_factory):
    """Water that left the body (BDF2's own time integral of the seepage rate) against the
    decrease of its volume at the end of the canal contraction: 2.5 % apart at dt = 20 s, 1.4 %
    at 10 s, then 0.96 % and 0.84 % at 5 and 2.5 s (the mesh's floor; benchmarks/results/
    sneeze_schemes.md), monotonically. Guards the L-stable scheme: with the implicit midpoint
    rule the check is 1.8 % at 20 s and -4.8 % at 10 s (its stiff modes ring undamped)."""
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    path = comm.bcast(str(tmp_path_factory.mktemp("halved")) if comm.rank == 0 else None)
    halved = run_sneeze(COARSE.replace(time=dict(dt=10.0)), path, comm, progress=False, plots=False)
    mismatch = [volume_check(result.series, COARSE.protocol).mismatch for result in (coarse, halved)]
    assert 0 < mismatch[1] < 0.7 * mismatch[0] < 0.05, mismatch


def test_half_sponge_with_a_mirror_plane_matches_the_whole_one(coarse, tmp_path_factory):
    """The half model (``[sponge] mirror``: x >= 0, free slip for both phases on the plane x = 0),
    reported as the whole sponge, against the whole sponge on the same mesh sizes: the shrinkage
    at the end of the canal contraction agrees to 1.1e-4 (its mesh differs), the solid volume is
    conserved to 1e-8 and the water that left the body matches the shrinkage (3.0 %). Bugs it
    catches: the mirror plane as a no-slip wall (shrinkage 3.4 % off), without its condition
    (the solid leaks across it: solid volume drift 1.4e-3), the volumes not doubled."""
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    path = comm.bcast(str(tmp_path_factory.mktemp("mirror")) if comm.rank == 0 else None)
    half = run_sneeze(COARSE.replace(sponge=dict(mirror=True)), path, comm, progress=False, plots=False)
    assert half.completed, half.message
    whole, mirrored = (volume_check(result.series, COARSE.protocol) for result in (coarse, half))
    assert abs(mirrored.shrinkage - whole.shrinkage) < 2e-3 * whole.shrinkage, (mirrored, whole)
    assert mirrored.solid_drift < 1e-8
    assert abs(mirrored.mismatch) < 0.05
    assert abs(half.series["sponge_volume"][0] - coarse.series["sponge_volume"][0]) < 1e-6 * whole.shrinkage


def test_quarter_3d_sponge_takes_a_step(tmp_path_factory):
    """One step (60 s, the osculum contracting) of the 3D quarter model of ``sneeze --dim 3`` on a
    coarse mesh (size factor 6): Newton converges, the solid volume holds to 1e-3 (1.1e-4 here,
    2.8e-4 over the whole protocol on this mesh) and the sponge shrinks by more than 0.1 %
    (0.27 %: the ring squeezes the lip). Bug it catches:
    the osculum ring's stress F a0 (x) F a0 / |F a0|^2 without its floor, 0/0 on the ring's
    axis, which the quarter mesh's cells touch (the first residual was NaN)."""
    from mpi4py import MPI

    from porodolfinx.cli import sneeze_overrides

    comm = MPI.COMM_WORLD
    cfg = SneezeConfig().replace(**sneeze_overrides(3, {})).replace(mesh=dict(size_factor=6.0), time=dict(t_end=60.0))
    path = comm.bcast(str(tmp_path_factory.mktemp("quarter")) if comm.rank == 0 else None)
    result = run_sneeze(cfg, path, comm, progress=False, plots=False)
    assert result.completed, result.message
    s = result.series
    assert np.abs(s["solid_volume"] - s["solid_volume"][0]).max() < 1e-3 * s["solid_volume"][0]
    assert s["sponge_volume"][-1] < (1 - 1e-3) * s["sponge_volume"][0], s["sponge_volume"]  # 0.27 %


def test_zero_activation_stays_at_rest(tmp_path_factory):
    from mpi4py import MPI

    path = MPI.COMM_WORLD.bcast(str(tmp_path_factory.mktemp("rest")) if MPI.COMM_WORLD.rank == 0 else None)
    quiet = COARSE.replace(protocol=dict(osculum_amplitude=0.0, wall_amplitude=0.0), time=dict(t_end=120.0))
    s = run_sneeze(quiet, path, MPI.COMM_WORLD, progress=False, plots=False).series
    tiny = np.finfo(float).eps
    assert np.abs(s["E"]).max() <= tiny * 1e-6  # J; the deformed state has E ~ 1e-12 J
    assert np.abs(s["expelled_volume"]).max() <= tiny
    assert np.abs(s["sponge_volume"] - s["sponge_volume"][0]).max() <= 10 * tiny * s["sponge_volume"][0]


def test_regression_against_stored_series(coarse):
    stored = np.load(REFERENCE)
    s = coarse.series
    assert np.allclose(stored["t"], s["t"], rtol=0, atol=1e-9)
    for key in PINNED:
        scale = np.abs(stored[key]).max()
        assert np.abs(s[key] - stored[key]).max() <= 1e-6 * scale, key


def test_restart_repeats_the_uninterrupted_sneeze(coarse, tmp_path_factory):
    """Stopped after 7 steps (checkpoint) and restarted: the time series equals the uninterrupted
    run's to 1e-12 (the checkpoint renews the kept Jacobian in both)."""
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    path = comm.bcast(str(tmp_path_factory.mktemp("restart")) if comm.rank == 0 else None)
    cfg = COARSE.replace(output=dict(checkpoint_every=7))
    full = run_sneeze(cfg, path + "/full", comm, progress=False, plots=False)
    part = run_sneeze(cfg, path + "/part", comm, progress=False, plots=False, stop_after_steps=7)
    assert not part.completed and "resume with" in part.message
    again = run_sneeze(cfg, path + "/part", comm, progress=False, plots=False, restart=path + "/part")
    assert again.completed
    for key in PINNED + ("solid_volume", "sponge_solid"):  # (M_s is round-off here: the body is symmetric)
        scale = np.abs(full.series[key]).max()
        assert np.abs(again.series[key] - full.series[key]).max() <= 1e-12 * scale, key
